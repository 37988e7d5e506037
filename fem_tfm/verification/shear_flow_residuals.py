"""The check of a 1-D shear-flow profile (the reference's own, or an FEM line-out): its equations
re-evaluated by finite differences, independently of the solver's first-order variables.
"""
import numpy as np

from ..closures import kinetic_theory as kt
from .shear_flow_closures import bulk_coefficients

__all__ = ["equation_residuals"]


def equation_residuals(result, n=4001, y=None, fields=None):
    """The 1-D equations re-evaluated by finite differences (np.gradient, second order) on a profile:
    by default the result's interpolant on n uniform points, or ``fields`` (a profile_dict-like
    mapping with y, eps_s, u_s, theta_t, theta_r, e.g. an FEM line-out) with the result's P and S.
    Independent of the solver's first-order variables (no q, no M). Returns the max relative
    residuals: pressure |p_s - P|/P, momentum |(mu_t + mu_r) U' - S|/|S|, energy_t and energy_r
    (|div(kappa grad Theta) + work - gamma|, over max |gamma_t| resp. the largest of |gamma_r|,
    |work_r| and the t-r collisional exchange G B (Theta_t - Theta_r), gamma_r being a near-cancellation),
    and mass |int eps_s dy/H - mean_eps_s| (trapezoid); the energy residuals skip two points at
    each end (one-sided nested differences). FD errors are O(h^2): use a fine grid."""
    props, S, P = result.props, result.shear_stress, result.pressure
    d = dict(fields) if fields is not None else result.evaluate(np.linspace(0.0, result.gap, n) if y is None else y)
    yy, eps, U, tt = (np.asarray(d[k], dtype=float) for k in ("y", "eps_s", "u_s", "theta_t"))
    tr = np.asarray(d["theta_r"], dtype=float) if result.rough else 0 * tt
    g = result._g0fun(eps)
    mu_t, mu_r, k_t, k_r, gam_t, gam_r = bulk_coefficients(props, eps, g, tt, tr)
    dU = np.gradient(U, yy, edge_order=2)
    if result.info.get("mu_r_work", "translational") == "translational":
        work_t, work_r = (mu_t + mu_r) * dU ** 2, 0 * dU
    else:
        work_t, work_r = mu_t * dU ** 2, mu_r * dU ** 2
    cond_t = np.gradient(k_t * np.gradient(tt, yy, edge_order=2), yy, edge_order=2)
    inner = slice(2, -2)   # the nested one-sided differences at the ends are only first order
    out = {"pressure": float(np.max(np.abs(kt.solids_pressure(props, eps, g, tt) - P)) / P),
           "momentum": float(np.max(np.abs((mu_t + mu_r) * dU - S)) / abs(S)),
           "energy_t": float(np.max(np.abs(cond_t + work_t - gam_t)[inner]) / np.max(np.abs(gam_t))),
           "mass": float(abs(np.trapezoid(eps, yy) / result.gap - result.mean_eps_s))}
    if result.rough:
        cond_r = np.gradient(k_r * np.gradient(tr, yy, edge_order=2), yy, edge_order=2)
        scale = max(np.max(np.abs(gam_r)), np.max(np.abs(work_r)),
                    np.max(np.abs(kt.collision_exchange(props, eps, g, tt, tr))), 1e-300)
        out["energy_r"] = float(np.max(np.abs(cond_r + work_r - gam_r)[inner]) / scale)
    return out
