"""The closures of the 1-D shear-flow reference (fem_tfm.verification.shear_flow) on numpy arrays:
eps_s from the pressure constraint p_s(eps_s, Theta_t) = P, the bulk coefficients, the wall fluxes,
and two closed-form limits: unbounded homogeneous shear and a wall's all-sliding stress ratio S/N.
"""
import math

import numpy as np
from scipy.optimize import brentq

from ..closures import kinetic_theory as kt
from ..closures.radial_distribution import g0_ma_ahmadi

__all__ = ["THETA_MIN", "SLIDING_V2", "eps_from_pressure", "bulk_coefficients", "wall_fluxes", "homogeneous_shear",
           "wall_stress_ratio_bound"]

THETA_MIN = 1e-12        # dimensionless Theta_t/U_w^2 floor inside the pressure inversion only
SLIDING_V2 = 1e12        # v^2 = V^2/(2 Theta (1+lambda)) standing in for "all sliding" (S/N = mu (1 - O(1/v^2)))


def eps_from_pressure(props, g0, ratio, tol=1e-14, max_iter=100):
    """eps_s with eps_s (1 + 4 eta1 eps_s g0(eps_s)) = ratio (= P/(rho_s Theta_t)), vectorised.

    The left side f is increasing from f(0) = 0 to infinity (g0 >= 1 grows and is tangent-continued
    beyond its pole), and f(e) >= e, f(e) >= 4 eta1 e^2, so the root lies in [0, min(r, sqrt(r/(4 eta1)))].
    Newton (forward-difference slope) with a bracket, bisecting whenever a step leaves it; stops
    when the steps fall below tol relative (the residual is then at rounding level)."""
    r = np.atleast_1d(np.asarray(ratio, dtype=float))
    c = 4.0 * props.eta1

    def f(e):
        return e * (1.0 + c * e * g0(e))

    lo = np.zeros_like(r)
    hi = np.minimum(r, np.sqrt(r / c)) * (1 + 1e-12) + 1e-300
    e = 0.5 * hi
    for _ in range(max_iter):
        fe = f(e)
        lo = np.where(fe < r, e, lo)
        hi = np.where(fe > r, e, hi)
        h = 1e-7 * e + 1e-300
        new = e - (fe - r) * h / (f(e + h) - fe)
        bad = ~np.isfinite(new) | (new <= lo) | (new >= hi)
        new = np.where(bad, 0.5 * (lo + hi), new)
        done = np.abs(new - e) <= tol * new
        e = new
        if np.all(done):
            break
    return e.reshape(np.shape(ratio)) if np.ndim(ratio) else float(e[0])


def bulk_coefficients(props, eps, g, th_t, th_r):
    """mu_t, mu_r, kappa_t, kappa_r, gamma_t, gamma_r (dimensional) at the given states."""
    args = (props, eps, g, th_t, th_r)
    return (kt.shear_viscosity(*args), kt.rotational_viscosity(*args),
            kt.conductivity_translational(*args), kt.conductivity_rotational(*args),
            kt.dissipation_translational(*args), kt.dissipation_rotational(*args))


def wall_fluxes(model, slip, eps, g, rho_s, th_t, th_r, rough):
    """model.fluxes on a wall state; a smooth-sphere flow hands the wall theta_r = None (lambda = 0)."""
    f = model.fluxes(slip * slip, eps, g, rho_s, th_t, th_r if rough else None)
    return (float(f.shear_coefficient), float(f.heat_flux_t), float(f.heat_flux_r) if rough else 0.0,
            float(f.normal_stress))


def homogeneous_shear(props, eps_s, g0=g0_ma_ahmadi, shear_rate=1.0, wall_e=None):
    """Unbounded homogeneous simple shear (production = gamma_t, gamma_r = 0) at eps_s and shear rate:
    dict with theta_t, theta_r, shear_stress, pressure, and, given a wall restitution, the stress ratio
    tau/N with N = (1+e) g0 eps_s rho_s Theta_t/2 the wall-theory normal stress (independent of the
    shear rate: what a bounded wall must be able to transmit in a thick layer)."""
    g = float(g0(np.asarray(eps_s, dtype=float)))
    ratio = 0.0
    if not props.smooth:   # Theta_r/Theta_t from gamma_r = 0 (a fixed point with Coulomb friction)
        ratio = brentq(lambda x: kt.dissipation_rotational(props, eps_s, g, 1.0, x), 1e-14,
                       kt.THETA_RATIO_CAP, xtol=1e-15, rtol=1e-15)
    mu1 = kt.shear_viscosity(props, eps_s, g, 1.0, ratio) + kt.rotational_viscosity(props, eps_s, g, 1.0, ratio)
    gam1 = kt.dissipation_translational(props, eps_s, g, 1.0, ratio)
    theta = shear_rate ** 2 * mu1 / gam1      # mu ~ sqrt(Theta), gamma ~ Theta^(3/2)
    out = {"theta_t": theta, "theta_r": ratio * theta, "shear_stress": mu1 * math.sqrt(theta) * shear_rate,
           "pressure": float(kt.solids_pressure(props, eps_s, g, theta)), "g0": g}
    if wall_e is not None:
        out["stress_ratio"] = out["shear_stress"] / (0.5 * (1 + wall_e) * g * eps_s * props.rho_s * theta)
    return out


def wall_stress_ratio_bound(model, lam=0.0):
    """sup S/N of a wall model over the slip (its all-sliding value), or None if unbounded (the
    Johnson-Jackson family: S grows linearly with the slip). Evaluated on the unit state."""
    q = model.p.q
    vals = []
    for v2 in (SLIDING_V2, 100 * SLIDING_V2):
        slip = math.sqrt(v2 * 2 * (1 + lam)) / max(model.contact_slip_factor, 1e-12)
        f = model.fluxes(slip * slip, 1.0, 1.0, 1.0, 1.0, q * lam)
        vals.append(float(f.shear_coefficient) * slip / float(f.normal_stress))
    if not all(np.isfinite(vals)) or abs(vals[1] - vals[0]) > 1e-6 * max(abs(vals[0]), 1e-30):
        return None
    return vals[1]
