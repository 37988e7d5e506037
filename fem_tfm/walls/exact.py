"""Exact wall-collision integrals (paper Eq. 11 under the Maxwellian of Eq. 12), no series.

Reduction (derived in docs/wall-closures.md): with the normal velocity integrated analytically and
the error function written as erf(k r)/r = (2/sqrt(pi)) int_0^k exp(-t^2 r^2) dt, the Gaussian
tangential average is closed, and the substitution sigma = X tau/sqrt(1 + X^2 tau^2) leaves
    A(X, v)  = (1/X) int_0^{sm} exp(-v^2 s^2) sqrt(1 - s^2) ds,                 (S/N = mu (2/sqrt pi) X v A)
    Pi(X, v) = (1/X) int_0^{sm} exp(-v^2 s^2) (1 - v^2 s^2) sqrt(1 - s^2) ds,  (heat-flux bracket)
with sm = X/sqrt(1+X^2); the dissipation bracket is B = v^2 A + Pi (D = V S - Q) and
F_fl = 1 - exp(-Y^2/(1+X^2))/(1+X^2) is closed. The Q_t/Q_r split is that of the correlated
Maxwellian (E[C_t | G_t] = (G_t - V)/(1+lambda)). ``monte_carlo`` samples the literal collision rule
(Eqs. 1-7) as an independent cross-check.
"""
from dataclasses import replace
from types import SimpleNamespace

import numpy as np

from ..mathops import numpy_ops
from . import yang2017
from .series import fluctuation_factor


def _panels():
    """Gauss-Legendre nodes on [0, 1] on panels graded towards 0 (narrow Gaussians at large v)
    and towards 1 (the square-root edge of sqrt(1 - sm^2 xi^2) as sm -> 1)."""
    edges = np.unique(np.concatenate([[0.0, 1.0], np.logspace(-9, 0, 46), 1 - np.logspace(-9, -0.31, 30)]))
    x, w = np.polynomial.legendre.leggauss(24)
    a, b = edges[:-1, None], edges[1:, None]
    return ((b - a) / 2 * x + (a + b) / 2).ravel(), ((b - a) / 2 * w).ravel()


_XI, _W = _panels()


def brackets(X, v2):
    """Exact A and Pi (module docstring) on broadcast arrays X >= 0, v2 >= 0."""
    X, v2 = np.broadcast_arrays(np.asarray(X, float), np.asarray(v2, float))
    sm = X / np.sqrt(1 + X * X)
    z2 = (v2 * sm * sm)[..., None] * _XI ** 2           # v^2 s^2 at s = sm xi
    root = np.sqrt(1 - (sm[..., None] * _XI) ** 2)
    g = np.exp(-z2) * root
    # (1/X) int_0^sm ds = (sm/X) int_0^1 dxi, sm/X = 1/sqrt(1+X^2)
    pref = 1 / np.sqrt(1 + X * X)
    A = pref * (g @ _W)
    Pi = pref * ((g * (1 - z2)) @ _W)
    return A, Pi


def normalised(p, lam, v2):
    """Exact S/N/v, D, Q, Q_t, Q_r (normalised as yang2017.normalised; exact split; no e_p factor)."""
    p = replace(p, ep=None)
    c = yang2017.closure_variables(p, lam, np.asarray(v2, float), numpy_ops)
    c.A, c.Pi = brackets(c.X, c.v2)
    c.B = c.v2 * c.A + c.Pi
    c.F = fluctuation_factor(numpy_ops, c.X, c.Y2)
    return yang2017.assemble(p, c, lam, split="exact")


def table(p, slip, lam):
    """The five table quantities at contact slips s = V_t/sqrt(3 Theta_t), exact."""
    s = np.asarray(slip, float)
    v2 = 1.5 * s * s / (1 + lam)
    n = normalised(p, lam, v2)
    return {"slip": s, "stress_ratio": n.shear_over_v * np.sqrt(v2), "dissipation": n.dissipation,
            "heat_flux": n.heat_flux, "heat_flux_t": n.heat_flux_t, "heat_flux_r": n.heat_flux_r}


def monte_carlo(p, slip, lam, samples=2_000_000, seed=0, chunk=500_000):
    """Sample the literal collision rule (paper Eqs. 1-7, 11, 12) at one contact slip s.

    Units: Theta_t = 1, m = d = 1, g0 n = 1, wall normal n = e_z into the flow, u along e_x.
    Returns the five table quantities and their standard errors (keys with suffix _se).
    """
    rng = np.random.default_rng(seed)
    q, mu, e, mu0 = p.q, p.mu, p.e, p.mu0
    inertia = q / 4.0
    f = p.contact_slip_factor
    V = slip * np.sqrt(3.0)
    u = np.array([V / f, 0.0, 0.0])
    nrm = np.array([0.0, 0.0, 1.0])
    wbar = -mu * np.cross(u, nrm) if p.omega_bar == "correlation" else np.zeros(3)
    theta_r = q * lam
    sums, sq, n_done = np.zeros(6), np.zeros(6), 0
    while n_done < samples:
        k = min(chunk, samples - n_done)
        C = rng.standard_normal((k, 3))
        Om = rng.standard_normal((k, 3)) * np.sqrt(theta_r / inertia)
        c = u + C
        w = wbar + Om
        G = c - 0.5 * np.cross(w, nrm)
        Gn = G[:, 2]
        Gt_vec = G.copy(); Gt_vec[:, 2] = 0.0
        Gt = np.linalg.norm(Gt_vec, axis=1)
        t = Gt_vec / np.maximum(Gt, 1e-300)[:, None]
        hit = Gn < 0
        sliding = Gt * mu0 > -Gn                     # |G_t| > |G_n|/|mu_0|
        jt = np.where(sliding, mu * (1 + e) * Gn, -(q / (1 + q)) * (1 + p.beta) * Gt)
        J = -(1 + e) * Gn[:, None] * nrm + jt[:, None] * t
        dc = J
        dw = -0.5 * np.cross(nrm, J) / inertia
        dEt = 0.5 * (np.sum((c + dc) ** 2, 1) - np.sum(c ** 2, 1))
        dEr = 0.5 * inertia * (np.sum((w + dw) ** 2, 1) - np.sum(w ** 2, 1))
        wt = np.where(hit, -Gn, 0.0)                 # |G_n| for approaching particles
        S = -(wt * J[:, 0])                          # S = -Coll(m c_x)
        Nn = wt * J[:, 2]
        Qt = wt * dEt - wt * (J @ u)                 # Q_t = -u.M - D_t
        Qr = wt * dEr - wt * inertia * (dw @ wbar)   # Q_r = -omega_bar.L - D_r
        vals = np.stack([Nn, S, Qt, Qr, Qt + Qr, S * V - (Qt + Qr)], 1)
        sums += vals.sum(0); sq += (vals ** 2).sum(0); n_done += k
    mean = sums / n_done
    se = np.sqrt(np.maximum(sq / n_done - mean ** 2, 0) / n_done)
    N = 0.5 * (1 + e)                                 # exact; the sampled N is returned as a check
    scale = N * np.sqrt(3.0)
    names = ["normal_stress", "stress_ratio", "heat_flux_t", "heat_flux_r", "heat_flux", "dissipation"]
    div = [1.0, N, scale, scale, scale, scale]
    out = {k: m / d for k, m, d in zip(names, mean, div)}
    out.update({k + "_se": s / d for k, s, d in zip(names, se, div)})
    return SimpleNamespace(**out)
