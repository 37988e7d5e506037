"""Independent 1-D reference for steady dry granular Couette flow (scipy ``solve_bvp``).

Two parallel walls y = 0 (moving at -U_w) and y = H (moving at +U_w), no gas, no gravity, fully
developed: u_s = (U(y), 0), every field a function of y only. The bulk closures are the project's
(``fem_tfm.closures.kinetic_theory``), the walls any ``fem_tfm.walls.models`` model. docs/shear-flow.md
derives the equations; in short, with mu = mu_t + mu_r, S the shear stress (the x-traction
tau_yx on a y = const plane, docs/physics.md's convention) and P the solids pressure:

    y-momentum   p_s(eps_s, Theta_t) = P                       (algebraic: eps_s(y) pointwise)
    x-momentum   dS/dy = 0,  S = mu dU/dy                       (S is a constant: a parameter)
    Theta_t      d/dy(kappa_t dTheta_t/dy) + S dU/dy - gamma_t = 0   (S dU/dy = (mu_t + mu_r) U'^2)
    Theta_r      d/dy(kappa_r dTheta_r/dy) - gamma_r = 0        (rough spheres only)
    mass         int_0^H eps_s dy = mean_eps_s H                (fixes P)

and at each wall (outward normal n, slip u_t = U - U_wall, docs/physics.md §4.8)

    traction     S n_y = -c u_t       i.e.  S = c (U(0) + U_w),  S = -c (U(H) - U_w)
    energy       kappa dTheta/dn = Q   i.e. -kappa_t Theta_t'(0) = Q_t(0),  kappa_t Theta_t'(H) = Q_t(H)
                                         (and the same for Theta_r with Q_r)

with c, Q_t, Q_r from ``model.fluxes`` on the wall state. The first-order system solved is
(U, Theta_t, q_t = kappa_t Theta_t', Theta_r, q_r = kappa_r Theta_r', M = int_0^y eps_s) with the
parameters (P, S), all made dimensionless with H, U_w and rho_s. The problem is exactly invariant
under U_w -> a U_w, Theta -> a^2 Theta (docs/physics.md §9.1), so the dimensionless solution does not
depend on U_w.

Existence: for a wall whose stress ratio S/N is bounded (yang2017 family: S/N <= mu) a steady
state exists only above a critical wall friction; as mu -> mu_crit the layer cools, Theta/U_w^2 -> 0,
and every wall slides fully. ``critical_wall_friction`` (``shear_flow_critical``) solves that limit
directly as an eigenvalue problem for mu (the wall speed drops out), and ``solve_shear_flow`` refuses
(ShearFlowError naming mu) a wall friction at or below it.

This module solves the problem (``solve_shear_flow`` with its continuations, ``shear_flow_from_case``);
beside it: ``shear_flow_closures`` (the closures on arrays, homogeneous shear, a wall's S/N bound),
``shear_flow_problem`` (the dimensionless BVP, the solve_bvp runs, ShearFlowResult, ShearFlowError),
``shear_flow_critical`` (mu_crit) and ``shear_flow_residuals`` (``equation_residuals``: the equations
re-evaluated by finite differences on a profile).

    from fem_tfm.closures.kinetic_theory import ParticleProperties
    from fem_tfm.walls import get_model
    from fem_tfm.walls.parameters import WallParameters
    props = ParticleProperties(d=1e-3, rho_s=2500.0, e_p=0.95)            # smooth spheres
    wall = get_model("yang2017", WallParameters(mu=0.5, e=0.9, beta=0.3))
    r = solve_shear_flow(props, wall, gap=0.04, wall_speed=1.0, mean_eps_s=0.3)
    r.profile_dict()      # {"y": [...], "eps_s": [...], "u_s": [...], "theta_t": [...], "theta_r": [...]}
    r.profile_dict(y_fem) # the same fields at the FEM's nodes (solve_bvp's interpolant)
"""
import time
from dataclasses import replace

import numpy as np

from ..closures import kinetic_theory as kt
from ..closures.radial_distribution import EPS_MAX as G0_EPS_MAX, g0_ma_ahmadi
from .shear_flow_closures import wall_stress_ratio_bound
from .shear_flow_critical import critical_wall_friction
from .shear_flow_problem import (MAX_NODES, ShearFlowError, ShearFlowProblem, acceptable, failure_text, make_result,
                                 run_bvp, thinned)

__all__ = ["solve_shear_flow", "shear_flow_from_case"]

START_MAX_NODES = 5000   # a continuation's first (direct) solve gives up earlier
MU_R_WORK = ("translational", "rotational")


def _models_pair(wall_model):
    if isinstance(wall_model, (tuple, list)):
        if len(wall_model) != 2:
            raise ValueError("wall_model: one model, or a (bottom, top) pair")
        return tuple(wall_model)
    return (wall_model, wall_model)


def solve_shear_flow(props, wall_model, gap, wall_speed, mean_eps_s, g0=g0_ma_ahmadi, n_points=101,
                     tol=1e-8, max_nodes=MAX_NODES, mu_r_work="translational", check_existence=True,
                     initial=None):
    """Steady Couette flow between walls at y = 0 (velocity -wall_speed) and y = gap (+wall_speed).

    props: ParticleProperties (smooth spheres, beta_p = -1 or mu_p = 0: no Theta_r equation, and the
    wall model sees theta_r = None, i.e. lambda = 0); wall_model: a model from
    ``fem_tfm.walls.get_model`` (both walls) or a (bottom, top) pair; gap H (m); wall_speed U_w > 0
    (m/s); mean_eps_s: the prescribed mean solids fraction int eps_s dy/H; g0: the radial
    distribution function eps_s -> g0 (numpy); n_points: nodes of the initial uniform mesh (solve_bvp
    refines it); tol: solve_bvp's relative collocation tolerance (also used for the boundary
    conditions); mu_r_work: where the work of the antisymmetric stress mu_r U'^2 goes,
    "translational" (docs/physics.md §1, the default; what the FEM forms do) or "rotational" (docs/physics.md
    open question 6); check_existence: for a wall with bounded S/N (yang2017 family), compute
    mu_crit (``critical_wall_friction``) first and refuse mu <= mu_crit; initial: a ShearFlowResult
    to start from (same kind of particles).

    Strategy: a direct solve from homogeneous shear (or ``initial``); if that fails, continuation
    from a value where a direct solve works: in the wall friction mu (bounded walls), in the
    specularity phi (Johnson-Jackson family), in beta_p from -0.99 (rough spheres at walls without a
    Theta_r flux). result.info records the path.

    Raises ShearFlowError (a ValueError) when no steady state exists or solve_bvp fails, saying which.
    """
    t_start = time.perf_counter()
    if mu_r_work not in MU_R_WORK:
        raise ValueError(f"mu_r_work = {mu_r_work!r}: allowed {MU_R_WORK}")
    gap, wall_speed, mean_eps_s = float(gap), float(wall_speed), float(mean_eps_s)
    if not gap > 0 or not wall_speed > 0:
        raise ValueError(f"gap = {gap!r} and wall_speed = {wall_speed!r} must be > 0")
    if not 0 < mean_eps_s < 0.6:
        raise ValueError(f"mean_eps_s = {mean_eps_s!r}: allowed (0, 0.6)")
    models = _models_pair(wall_model)
    for m in models:
        if abs(m.p.q - props.q) > 1e-12:
            raise ValueError(f"wall q = {m.p.q} differs from the particles' q = {props.q}")
    rough = not props.smooth
    prob = ShearFlowProblem(props, models, gap, wall_speed, mean_eps_s, g0, rough, mu_r_work)
    info = {"mu_crit": {}, "warnings": []}
    bounded = [wall_stress_ratio_bound(m) is not None for m in models]
    for which, m, b in zip(("bottom", "top"), models, bounded):
        if b and m.p.mu <= 0:
            raise ShearFlowError(f"no steady shear flow: the {which} wall has mu = 0 and transmits no shear "
                                 "stress (S/N <= mu = 0)")

    def crit(which):
        m = models[0 if which == "bottom" else 1]
        if which == "top" and type(m) is type(models[0]) and m.p == models[0].p and "bottom" in info["mu_crit"]:
            info["mu_crit"]["top"] = info["mu_crit"]["bottom"]
        else:
            try:
                info["mu_crit"][which] = critical_wall_friction(props, m, gap, mean_eps_s, g0=g0, mu_r_work=mu_r_work)
            except ShearFlowError as err:
                info["mu_crit"][which] = None
                info["warnings"].append(f"{which} wall: {err}")
        return info["mu_crit"][which]

    def refuse_below_critical():
        for which, m, b in zip(("bottom", "top"), models, bounded):
            if not b:
                continue
            mu_c = info["mu_crit"][which] if which in info["mu_crit"] else crit(which)
            if mu_c is not None and m.p.mu <= mu_c:
                raise ShearFlowError(
                    f"no steady shear flow: the {which} wall's friction mu = {m.p.mu:g} is at or below the "
                    f"critical wall friction mu_crit = {mu_c:.5g} (model {m.name}, mean_eps_s = {mean_eps_s:g}, "
                    f"gap/d = {gap / props.d:g}, e_p = {props.e_p:g}): the wall can transmit at most S/N = mu, "
                    "less than the bulk shear needs, so the layer slides and cools (Theta/U_w^2 -> 0 as "
                    "mu -> mu_crit); raise mu above mu_crit")

    if check_existence:
        refuse_below_critical()

    x = np.linspace(0.0, 1.0, int(n_points))
    if initial is not None:
        if initial.rough != rough:
            raise ValueError("initial: a result for the same kind of particles (rough or smooth)")
        z0 = initial._sol.sol(x)
        p0 = np.array([initial.pressure, initial.shear_stress]) / (props.rho_s * wall_speed ** 2)
    else:
        z0, p0 = prob.guess(x)
    sol, _ = run_bvp(prob, x, z0, p0, tol, max_nodes)
    path, tried = [], []
    if not acceptable(sol, rough):
        first = failure_text(sol)
        for name, build, starts, target in _continuation_plans(prob, bounded):
            for start in starts:
                s, pth = _solve_continued(build, start, target, x, tol, max_nodes)
                tried.append(f"{name} from {start:g} (reached {pth[-1]:.4g})" if pth else f"{name} from {start:g} (no start)")
                if s is not None:
                    sol, path = s, [(name, v) for v in pth]
                    break
            if path:
                break
        if not path:
            if any(bounded) and not check_existence:
                refuse_below_critical()
            crit_txt = ", ".join(f"{w}: mu = {models[i].p.mu:g}, mu_crit = "
                                 + ("not computable" if info["mu_crit"].get(w) is None else f"{info['mu_crit'][w]:.5g}")
                                 for i, w in enumerate(("bottom", "top")) if bounded[i])
            raise ShearFlowError(
                f"solve_bvp failed for the shear flow (walls {models[0].name}/{models[1].name}, mean_eps_s = "
                f"{mean_eps_s:g}, gap/d = {gap / props.d:g}, e_p = {props.e_p:g}, beta_p = {props.beta_p:g}): "
                f"{first}; continuation: " + ("; ".join(tried) if tried else "none applicable")
                + (f" [{crit_txt}: above the critical friction, so a steady state is expected to exist]"
                   if crit_txt else ""))
    result = make_result(prob, sol, info)
    emax = _g0_cap_start(g0)
    if emax is not None and float(np.max(result.eps_s)) > emax:
        info["warnings"].append(f"max eps_s = {float(np.max(result.eps_s)):.4f} lies beyond the g0 cap "
                                f"(eps_s > {emax:.4f}, where g0 is tangent-continued): a frozen dense core")
    result.info.update(mu_r_work=mu_r_work, nodes=int(sol.x.size), niter=int(sol.niter), max_rms_residual=float(np.max(sol.rms_residuals)),
                       continuation=path, solve_time=time.perf_counter() - t_start)
    return result


def _g0_cap_start(g0):
    """eps_s where the default radial distribution function is tangent-continued (None if unknown)."""
    from ..closures import radial_distribution as rd
    if g0 in (rd.g0_ma_ahmadi, rd.g0_sinclair_jackson):
        return rd.EPS_MAX - rd.CAP
    if g0 is rd.g0_carnahan_starling:
        return rd.EPS_MAX
    return None


def _continuation_plans(prob, bounded):
    """(name, build(t) -> ShearFlowProblem, start values, target) for the continuation strategies that apply."""
    models, props = prob.models, prob.props
    plans = []

    def problem(new_models=models, new_props=props):
        return ShearFlowProblem(new_props, new_models, prob.H, prob.V, prob.mean, prob.g0, not new_props.smooth,
                        prob.mu_r_work)

    if all(bounded):
        t = max(m.p.mu for m in models)
        hi = 1.95 if any(m.p.omega_bar == "correlation" for m in models) else 10.0
        starts = sorted({round(min(v, hi), 6) for v in (t + 0.25, t + 0.5, 1.0, 1.5) if t < min(v, hi)})
        plans.append(("mu", lambda v: problem(tuple(type(m)(replace(m.p, mu=m.p.mu + v - t)) for m in models)),
                      starts, t))
    if all(hasattr(m, "specularity") for m in models):
        t = max(m.p.phi for m in models)
        starts = [v for v in (min(1.0, 3 * t), 1.0) if v > t]
        plans.append(("phi", lambda v: problem(tuple(type(m)(replace(m.p, phi=m.p.phi + v - t)) for m in models)),
                      sorted(set(starts)), t))
    if prob.rough and not any(m.uses_theta_r for m in models) and props.beta_p > -0.99:
        plans.append(("beta_p", lambda v: problem(new_props=replace(props, beta_p=v)), [-0.99], props.beta_p))
    mean0, gap0 = 0.2, min(prob.H, 20 * props.d)
    if abs(prob.mean - mean0) > 0.02 or prob.H > 1.2 * gap0:
        # a thin, dilute layer first: v in [0, 1] takes (mean_eps_s, gap) from (0.2, 20 d) to the target
        def thin(v):
            q = problem()
            q.mean, q.H = mean0 + (prob.mean - mean0) * v, gap0 * (prob.H / gap0) ** v
            return q
        plans.append(("(mean_eps_s, gap) from (0.2, 20 d): v", thin, [0.0], 1.0))
    return plans


def _solve_continued(build, start, target, x, tol, max_nodes, max_solves=40):
    """Direct solve at ``start``, then adaptive steps to ``target`` (each solve starts from the last;
    a failed step is retried three times shorter). Intermediate solves use tol >= 1e-6. Returns
    (solution at target or None, parameter values reached)."""
    loose = max(tol, 1e-6)
    prob = build(start)
    z, p = prob.guess(x)
    sol, _ = run_bvp(prob, x, z, p, loose, min(max_nodes, START_MAX_NODES))
    if not acceptable(sol, prob.rough):
        return None, []
    path, t, step, n = [start], start, (target - start) / 4, 1
    while n < max_solves:
        last = abs(target - t) <= abs(step) * (1 + 1e-12)
        tn = target if last else t + step
        prob = build(tn)
        xs = thinned(sol.x)
        s, _ = run_bvp(prob, xs, sol.sol(xs), sol.p, tol if last else loose, max_nodes)
        n += 1
        if acceptable(s, prob.rough):
            t, sol = tn, s
            path.append(tn)
            if last:
                return sol, path
            step *= 1.5
        else:
            step /= 3
            if abs(step) < 1e-4 * abs(target - start):
                break
    return None, path


# ---------------------------------------------------------------------------------------------
# from a case file


def shear_flow_from_case(case, mean_eps_s=None, **kw):
    """Solve the reference for a loaded case (``fem_tfm.case.load_case(path, check_files=False)``):
    gap from mesh.parameters.gap, walls [walls.bottom] at y = 0 and [walls.top] at y = gap with
    opposite x-velocities (a common offset is added back to u_s), particles and closures from the case.
    mean_eps_s: the conserved mean solids fraction; by default initial.eps_s (a uniform initial
    state carries exactly that mass, and the FEM's pseudo-time stepping conserves it)."""
    from ..closures.radial_distribution import get_radial_distribution
    from ..walls.models import get_model
    from ..walls.parameters import WallParameters
    from dataclasses import fields

    pa = case.particles
    beta_p = pa.beta_p if case.closures.kinetic_theory == "rough" else -1.0
    props = kt.ParticleProperties(d=pa.d, rho_s=pa.rho_s, e_p=pa.e_p, beta_p=beta_p,
                                  mu_p=pa.mu_p if beta_p > -1 else None, q=pa.q)
    g0_fun = get_radial_distribution(case.closures.radial_distribution)
    eps_max = pa.eps_max

    # the registered function itself where possible (its cap is then known to the warnings)
    g0 = g0_fun if eps_max == G0_EPS_MAX else (lambda e: g0_fun(e, eps_max=eps_max))

    models, speeds = [], []
    for name in ("bottom", "top"):
        w = getattr(case.walls, name)
        kwp = {f.name: getattr(w, f.name) for f in fields(WallParameters) if f.name != "q"}
        models.append(get_model(w.model, WallParameters(q=pa.q, **kwp)))
        speeds.append(float(w.velocity[0]))
    offset = 0.5 * (speeds[0] + speeds[1])
    wall_speed = 0.5 * (speeds[1] - speeds[0])
    if mean_eps_s is None:
        mean_eps_s = case.initial.eps_s
    r = solve_shear_flow(props, tuple(models), case.mesh.parameters.gap, wall_speed, mean_eps_s, g0=g0, **kw)
    r.u_s = r.u_s + offset
    r._offset = offset
    return r
