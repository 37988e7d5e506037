"""The dimensionless boundary-value problem of the 1-D shear-flow reference (docs/shear-flow.md; the
equations in fem_tfm.verification.shear_flow's docstring): its right-hand side, wall conditions and
initial guess, the solve_bvp runs and their verdicts, and the SI result a solution is turned into.
"""
import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_bvp
from scipy.optimize import brentq

from ..closures import kinetic_theory as kt
from .shear_flow_closures import THETA_MIN, bulk_coefficients, eps_from_pressure, homogeneous_shear, wall_fluxes

__all__ = ["MAX_NODES", "ShearFlowError", "ShearFlowResult", "ShearFlowProblem", "run_bvp", "acceptable",
           "failure_text", "thinned", "make_result"]

MAX_NODES = 20000


class ShearFlowError(ValueError):
    """No steady shear flow: the wall cannot transmit the bulk's shear stress (below the critical
    wall friction), or solve_bvp failed; the message says which."""


@dataclass
class ShearFlowResult:
    """Steady Couette-flow profiles (SI) and wall diagnostics.

    y, eps_s, u_s (x-velocity), theta_t, theta_r (zeros for smooth spheres), g0: arrays on the
    solver's final nodes (0..gap);
    pressure P (Pa), shear_stress S = tau_yx (Pa, constant), stress_ratio = {"bottom": S/N, "top": S/N}
    with N the wall model's normal stress; slip = {"bottom": U(0)+U_w, "top": U(H)-U_w} (m/s);
    heat_flux_t / heat_flux_r = {"bottom": Q, "top": Q} (W/m^2, supplied by each wall);
    mean_eps_s_achieved = int eps_s dy / H from the collocated running integral.
    """

    y: np.ndarray
    eps_s: np.ndarray
    u_s: np.ndarray
    theta_t: np.ndarray
    theta_r: np.ndarray
    g0: np.ndarray
    pressure: float
    shear_stress: float
    stress_ratio: dict
    slip: dict
    heat_flux_t: dict
    heat_flux_r: dict
    mean_eps_s_achieved: float
    gap: float
    wall_speed: float
    mean_eps_s: float
    rough: bool
    props: object = field(repr=False)
    models: tuple = field(repr=False)
    info: dict = field(default_factory=dict)
    _sol: object = field(default=None, repr=False)
    _g0fun: object = field(default=None, repr=False)
    _offset: float = 0.0

    def evaluate(self, y):
        """The fields at arbitrary y in [0, gap] from solve_bvp's C1 cubic interpolant (accurate to
        the collocation tolerance); eps_s is recomputed from the pressure constraint exactly."""
        y = np.asarray(y, dtype=float)
        z = self._sol.sol(y / self.gap)
        V = self.wall_speed
        th_t = z[1] * V * V
        th_r = z[3] * V * V if self.rough else np.zeros_like(th_t)
        eps = eps_from_pressure(self.props, self._g0fun,
                                 self.pressure / (self.props.rho_s * np.maximum(th_t, THETA_MIN * V * V)))
        return {"y": y, "eps_s": eps, "u_s": z[0] * V + self._offset, "theta_t": th_t, "theta_r": th_r}

    def profile_dict(self, y=None):
        """{"y", "eps_s", "u_s", "theta_t", "theta_r"} as lists (the profile.json format); at the
        solver's nodes, or at the given y (e.g. the FEM's nodes) through ``evaluate``."""
        if y is None:
            d = {"y": self.y, "eps_s": self.eps_s, "u_s": self.u_s, "theta_t": self.theta_t,
                 "theta_r": self.theta_r}
        else:
            d = self.evaluate(y)
        return {k: [float(v) for v in np.asarray(d[k])] for k in ("y", "eps_s", "u_s", "theta_t", "theta_r")}


class ShearFlowProblem:
    """Dimensionless BVP: xi = y/H, u = U/U_w, T = Theta/U_w^2, q^ = q/(rho_s U_w^3), m = M/H,
    parameters p^ = P/(rho_s U_w^2), s^ = S/(rho_s U_w^2)."""

    def __init__(self, props, models, gap, wall_speed, mean_eps_s, g0, rough, mu_r_work):
        self.props, self.models, self.H, self.V = props, models, float(gap), float(wall_speed)
        self.mean, self.g0, self.rough, self.mu_r_work = float(mean_eps_s), g0, rough, mu_r_work
        self.rho = props.rho_s

    def state(self, z, p):
        V2 = self.V * self.V
        T = z[1]
        eps = eps_from_pressure(self.props, self.g0, max(p[0], THETA_MIN) / np.maximum(T, THETA_MIN))
        g = self.g0(eps)
        th_t = T * V2
        th_r = z[3] * V2 if self.rough else 0.0 * T
        return eps, g, th_t, th_r

    def fun(self, x, z, p):
        rho, H, V = self.rho, self.H, self.V
        eps, g, th_t, th_r = self.state(z, p)
        mu_t, mu_r, k_t, k_r, gam_t, gam_r = bulk_coefficients(self.props, eps, g, th_t, th_r)
        mu = mu_t + mu_r
        S = p[1] * rho * V * V
        dUdy = S / mu
        work_t = S * dUdy if self.mu_r_work == "translational" else mu_t * dUdy * dUdy
        work_r = 0.0 if self.mu_r_work == "translational" else mu_r * dUdy * dUdy
        out = [H / V * dUdy,
               H * rho * V * z[2] / k_t,
               H / (rho * V ** 3) * (gam_t - work_t)]
        if self.rough:
            out += [H * rho * V * z[4] / k_r, H / (rho * V ** 3) * (gam_r - work_r)]
        out.append(eps)
        return np.vstack(out)

    def wall(self, zw, p, which):
        """((c, Q_t, Q_r, N), slip) at a wall from the end state zw; u_wall/U_w = -1 (bottom), +1 (top)."""
        model = self.models[0 if which == "bottom" else 1]
        V = self.V
        eps, g, th_t, th_r = self.state(zw[:, None], p)
        slip = (zw[0] - (-1.0 if which == "bottom" else 1.0)) * V
        return wall_fluxes(model, slip, eps[0], g[0], self.rho, th_t[0], th_r[0], self.rough), slip

    def bc(self, za, zb, p):
        rho, V = self.rho, self.V
        (cb, qtb, qrb, _), slip_b = self.wall(za, p, "bottom")
        (ct, qtt, qrt, _), slip_t = self.wall(zb, p, "top")
        sc = rho * V ** 3
        res = [p[1] - cb * slip_b / (rho * V * V),       # S = c (U(0) + U_w)
               p[1] + ct * slip_t / (rho * V * V),       # S = -c (U(H) - U_w)
               za[2] + qtb / sc,                         # -kappa_t Theta_t'(0) = Q_t(0)
               zb[2] - qtt / sc]                         # +kappa_t Theta_t'(H) = Q_t(H)
        if self.rough:
            res += [za[4] + qrb / sc, zb[4] - qrt / sc]
        res += [za[-1], zb[-1] - self.mean]
        return np.array(res)

    # -- initial guess: homogeneous shear with the wall slip balancing the stress ----------------
    def guess(self, x):
        props, V, H, rho = self.props, self.V, self.H, self.rho
        hs = homogeneous_shear(props, self.mean, self.g0, 1.0)
        ratio = hs["theta_r"] / hs["theta_t"]
        g = hs["g0"]

        def theta(a):
            return hs["theta_t"] * (2 * a * V / H) ** 2

        def mismatch(a):
            th = theta(a)
            tau = hs["shear_stress"] * (th / hs["theta_t"])
            c, _, _, _ = wall_fluxes(self.models[1], (1 - a) * V, self.mean, g, rho, th, ratio * th, self.rough)
            return c * (1 - a) * V - tau

        a = 0.5
        try:
            if mismatch(1e-6) * mismatch(1 - 1e-6) < 0:
                a = brentq(mismatch, 1e-6, 1 - 1e-6, xtol=1e-10)
        except (ValueError, ZeroDivisionError):
            pass
        th = theta(a)
        T = th / V ** 2
        z = [a * (2 * x - 1), T + 0 * x, 0 * x]
        if self.rough:
            z += [ratio * T + 0 * x, 0 * x]
        z.append(self.mean * x)
        p = [kt.solids_pressure(props, self.mean, g, th) / (rho * V * V),
             hs["shear_stress"] * th / hs["theta_t"] / (rho * V * V)]
        return np.vstack(z), np.array(p, dtype=float)


def run_bvp(prob, x, z, p, tol, max_nodes):
    t0 = time.perf_counter()
    with np.errstate(all="ignore"):
        sol = solve_bvp(prob.fun, prob.bc, x, z, p=p, tol=tol, bc_tol=tol, max_nodes=max_nodes)
    return sol, time.perf_counter() - t0


def acceptable(sol, rough):
    if sol.status != 0:
        return False
    z = sol.y
    if np.any(z[1] <= 0) or (rough and np.any(z[3] < 0)) or sol.p[0] <= 0:
        return False
    return bool(np.all(np.isfinite(z)))


def failure_text(sol):
    what = {1: "the maximum number of mesh nodes was exceeded", 2: "a singular Jacobian was met",
            3: "the boundary conditions could not be satisfied to bc_tol"}.get(sol.status, sol.message)
    if sol.status == 0:
        z = sol.y
        what = ("it converged to an unphysical state (min Theta_t/U_w^2 = %.3g, P/(rho_s U_w^2) = %.3g)"
                % (float(np.min(z[1])), float(sol.p[0])))
    return what


def thinned(x, n=300):
    """Every k-th node of a mesh (ends kept) so that at most about n remain: a warm start on a mesh
    refined for a neighbouring problem would otherwise only ever gain nodes."""
    k = max(1, int(math.ceil(x.size / n)))
    return x if k == 1 else np.unique(np.concatenate([x[::k], x[-1:]]))


def make_result(prob, sol, info):
    V, H, rho = prob.V, prob.H, prob.rho
    z, p = sol.y, sol.p
    eps, g, th_t, th_r = prob.state(z, p)
    S = float(p[1] * rho * V * V)
    walls = {}
    for which, zw in (("bottom", z[:, 0]), ("top", z[:, -1])):
        (c, qt, qr, N), slip = prob.wall(zw, p, which)
        walls[which] = (c, qt, qr, N, slip)
    return ShearFlowResult(
        y=sol.x * H, eps_s=eps, u_s=z[0] * V, theta_t=th_t, theta_r=np.asarray(th_r) + 0 * th_t, g0=g,
        pressure=float(p[0] * rho * V * V), shear_stress=S,
        stress_ratio={w: S / v[3] for w, v in walls.items()},
        slip={w: v[4] for w, v in walls.items()},
        heat_flux_t={w: v[1] for w, v in walls.items()}, heat_flux_r={w: v[2] for w, v in walls.items()},
        mean_eps_s_achieved=float(z[-1, -1]), gap=H, wall_speed=V, mean_eps_s=prob.mean, rough=prob.rough,
        props=prob.props, models=prob.models, info=dict(info), _sol=sol, _g0fun=prob.g0)
