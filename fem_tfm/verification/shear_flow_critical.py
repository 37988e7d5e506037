"""The existence boundary of steady granular Couette flow: the critical wall friction mu_crit of a
wall whose stress ratio S/N is bounded (yang2017 family), from the all-sliding limit of the 1-D
reference's boundary-value problem (docs/shear-flow.md §3).
"""
import math
from dataclasses import replace

import numpy as np
from scipy.integrate import solve_bvp

from ..closures import kinetic_theory as kt
from ..closures.radial_distribution import g0_ma_ahmadi
from .shear_flow_closures import SLIDING_V2, THETA_MIN, homogeneous_shear, wall_fluxes, wall_stress_ratio_bound
from .shear_flow_problem import MAX_NODES, ShearFlowError, ShearFlowProblem, failure_text, thinned

__all__ = ["critical_wall_friction"]


class _SlidingLimit:
    """mu -> mu_crit: Theta/U_w^2 -> 0, every wall slides (v -> inf), so S = mu N at the walls and the
    wall fluxes take their all-sliding values; the wall speed drops out and Theta's scale is free.
    Half gap xi = y/H in [0, 1/2] (symmetry at the centre), scale velocity V with P = rho_s V^2
    (p^ = 1); unknowns T, q_t, [T_r, q_r], m; parameters s^ = S/(rho_s V^2) and mu."""

    def __init__(self, props, model, gap, mean_eps_s, g0, mu_r_work):
        self.props, self.model, self.H, self.mean, self.g0 = props, model, gap, mean_eps_s, g0
        self.rough, self.mu_r_work, self.rho = not props.smooth, mu_r_work, props.rho_s
        self.fun_problem = ShearFlowProblem(props, (model, model), gap, 1.0, mean_eps_s, g0, self.rough, mu_r_work)
        self.qr_factor = 1.0   # homotopy on the wall's Theta_r flux (0: adiabatic Theta_r wall)

    def _full(self, z, s):
        """The ShearFlowProblem state vector (u unused) for V = 1."""
        rows = [0 * z[0], z[0], z[1]]
        if self.rough:
            rows += [z[2], z[3]]
        rows.append(z[-1])
        return np.vstack(rows), np.array([1.0, s])

    def fun(self, x, z, p):
        zz, pp = self._full(z, p[0])
        f = self.fun_problem.fun(x, zz, pp)
        return f[1:]

    def bc(self, za, zb, p):
        s, mu = p
        # all sliding: the contact-slip factor (1 - mu/2) no longer matters, so the mean spin is set to
        # 'zero', which lifts the mu < 2 restriction of the correlation while mu is iterated
        model = type(self.model)(replace(self.model.p, mu=max(float(mu), 1e-6), omega_bar="zero"))
        zz, pp = self._full(za[:, None], s)
        eps, g, th_t, th_r = self.fun_problem.state(zz, pp)
        th_t, th_r, eps, g = float(th_t[0]), float(np.asarray(th_r).ravel()[0]), float(eps[0]), float(g[0])
        th_t = max(th_t, THETA_MIN)
        lam = th_r / (model.p.q * th_t) if self.rough and th_r > 0 else 0.0
        slip = math.sqrt(SLIDING_V2 * 2 * th_t * (1 + lam)) / model.contact_slip_factor
        c, qt, qr, N = wall_fluxes(model, slip, eps, g, self.rho, th_t, th_r, self.rough)
        res = [za[-1], s - c * slip / self.rho, za[1] + qt / self.rho]    # m(0) = 0, S = S/N N, -q_t(0) = Q_t
        if self.rough:
            res += [za[3] + self.qr_factor * qr / self.rho]
        res += [zb[1]]
        if self.rough:
            res += [zb[3]]
        res += [zb[-1] - 0.5 * self.mean]
        return np.array(res)


def critical_wall_friction(props, wall_model, gap, mean_eps_s, g0=g0_ma_ahmadi, mu_r_work="translational",
                           tol=1e-8, near=None, max_nodes=MAX_NODES):
    """The wall friction mu_crit below which no steady Couette flow exists for a wall with bounded
    stress ratio (yang2017 family), from the all-sliding limit of the BVP: an eigenvalue problem for
    mu on the half gap (symmetric solution), independent of the wall speed. The other wall parameters
    (e, beta, ...) are the model's; both walls are taken equal.

    Tried in turn: a direct solve from homogeneous shear; continuation in the mean solids fraction
    from 0.2; a start from ``near``, a ShearFlowResult close to the boundary (small Theta/U_w^2).
    Raises ShearFlowError if the model's S/N is unbounded (Johnson-Jackson: no critical friction)
    or the limit problem cannot be solved."""
    if wall_stress_ratio_bound(wall_model) is None:
        raise ShearFlowError(f"wall model {wall_model.name}: S/N is unbounded in the slip, so there is no "
                             "critical wall friction")
    gap, mean_eps_s = float(gap), float(mean_eps_s)

    def solve(mean, H, x, z, pp, t=tol, qr_factor=1.0):
        lim = _SlidingLimit(props, wall_model, H, mean, g0, mu_r_work)
        lim.qr_factor = qr_factor
        with np.errstate(all="ignore"):
            sol = solve_bvp(lim.fun, lim.bc, x, z, p=pp, tol=t, bc_tol=t, max_nodes=max_nodes)
        ok = sol.status == 0 and np.all(sol.y[0] > 0) and 0 < sol.p[1] < 1e3 and sol.p[0] > 0
        return sol if ok else None, sol

    def homogeneous_guess(mean):
        hs = homogeneous_shear(props, mean, g0, 1.0, wall_e=wall_model.p.e)
        th = props.rho_s / kt.solids_pressure(props, mean, hs["g0"], 1.0)   # P = rho_s (V = 1)
        x = np.linspace(0.0, 0.5, 51)
        z = [th + 0 * x, 0 * x]
        if not props.smooth:
            z += [hs["theta_r"] / hs["theta_t"] * th + 0 * x, 0 * x]
        z.append(mean * x)
        return x, np.vstack(z), np.array([hs["shear_stress"] / hs["theta_t"] * th / props.rho_s,
                                          min(hs["stress_ratio"], 1.5)])

    def follow(s, steps):
        """Warm-started solves along ``steps``, a list of (mean, gap, qr_factor); the last at full tol."""
        for i, (mean, H, fac) in enumerate(steps):
            if s is None:
                return None
            x = thinned(s.x)
            s, _ = solve(mean, H, x, s.sol(x), s.p, tol if i == len(steps) - 1 else max(tol, 1e-6), fac)
        return s

    def attempt(mean, H):
        """Direct; for rough spheres, else a homotopy from an adiabatic Theta_r wall (Q_r x 0 -> 1)."""
        s, last = solve(mean, H, *homogeneous_guess(mean))
        if s is None and not props.smooth:
            s0, _ = solve(mean, H, *homogeneous_guess(mean), qr_factor=0.0)
            s = follow(s0, [(mean, H, f) for f in np.linspace(0.2, 1.0, 5)])
        return s, last

    sol, last = attempt(mean_eps_s, gap)
    tried = ["direct" + ("" if props.smooth else " and Q_r homotopy") + ": " + failure_text(last)]
    mean0, gap0 = 0.2, min(gap, 20 * props.d)
    if sol is None and (abs(mean_eps_s - mean0) > 0.02 or gap > 1.2 * gap0):
        s, _ = attempt(mean0, gap0)
        n = max(2, int(max(abs(mean_eps_s - mean0) / 0.04, math.log(gap / gap0) / math.log(1.15))) + 2)
        w = np.linspace(0.0, 1.0, n)[1:]
        sol = follow(s, [(mean0 + (mean_eps_s - mean0) * v, gap0 * (gap / gap0) ** v, 1.0) for v in w])
        tried.append(f"continuation from mean_eps_s = {mean0:g}, gap/d = {gap0 / props.d:g}: "
                     + ("reached" if sol is not None else "failed"))
    if sol is None and near is not None:
        scale = props.rho_s / near.pressure
        x = near.y[near.y <= 0.5 * near.gap] / near.gap
        ev = near._sol.sol(x)
        V = near.wall_speed
        rows = [ev[1] * V * V * scale, ev[2] * props.rho_s * V ** 3 * scale ** 1.5 / props.rho_s]
        if not props.smooth:
            rows += [ev[3] * V * V * scale, ev[4] * props.rho_s * V ** 3 * scale ** 1.5 / props.rho_s]
        rows.append(ev[-1])
        sol, last = solve(mean_eps_s, gap, x, np.vstack(rows),
                          np.array([near.shear_stress * scale / props.rho_s, near.stress_ratio["bottom"]]))
        tried.append("start from the given near-critical solution: " + failure_text(last))
    if sol is None:
        raise ShearFlowError("the all-sliding limit problem for mu_crit could not be solved (" + "; ".join(tried) + ")")
    return float(sol.p[1])
