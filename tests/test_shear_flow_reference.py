"""The 1-D Couette-flow reference (fem_tfm.verification.shear_flow): it solves the equations it
claims to, conserves mass, respects the symmetry and the scale invariance of the problem, meets the
wall library's boundary conditions, has the right limits, and refuses non-existent steady states.

Parameter sets (d = 1 mm, rho_s = 2500 kg/m^3, U_w = 1 m/s):
  SMOOTH  e_p = 0.95 smooth spheres, gap 40 d, mean eps_s 0.3
  ROUGH   the particles of cases/shear_flow.toml (e_p 0.97, beta_p 0.33, mu_p 0.1), gap 20 d, mean 0.2
"""
import functools
import json
import math
import os

import numpy as np
import pytest
from scipy.integrate import quad

from fem_tfm.closures.kinetic_theory import ParticleProperties
from fem_tfm.walls import get_model
from fem_tfm.walls.parameters import WallParameters
from fem_tfm.verification.shear_flow import shear_flow_from_case, solve_shear_flow
from fem_tfm.verification.shear_flow_critical import critical_wall_friction
from fem_tfm.verification.shear_flow_problem import ShearFlowError
from fem_tfm.verification.shear_flow_residuals import equation_residuals

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
D, RHO = 1e-3, 2500.0
SMOOTH = ParticleProperties(d=D, rho_s=RHO, e_p=0.95)
ROUGH = ParticleProperties(d=D, rho_s=RHO, e_p=0.97, beta_p=0.33, mu_p=0.1)
GEOMETRY = {"smooth": (SMOOTH, 40 * D, 0.3), "rough": (ROUGH, 20 * D, 0.2)}
WALLS = {
    ("smooth", "yang2017"): ("yang2017", WallParameters(mu=0.5, e=0.9, beta=0.3)),     # mu_crit = 0.330
    ("smooth", "johnson_jackson"): ("johnson_jackson", WallParameters(phi=0.1, e=0.9)),
    ("rough", "yang2017"): ("yang2017", WallParameters(mu=0.6, e=0.97, beta=0.33)),    # mu_crit = 0.473
    ("rough", "johnson_jackson"): ("johnson_jackson", WallParameters(phi=0.5, e=0.9)),
}
CASES = sorted(WALLS)


def model(kind, wall):
    name, params = WALLS[(kind, wall)]
    return get_model(name, params)


@functools.lru_cache(maxsize=None)
def solved(kind, wall, wall_speed=1.0, tol=1e-8, n_points=101):
    props, gap, mean = GEOMETRY[kind]
    return solve_shear_flow(props, model(kind, wall), gap, wall_speed, mean, tol=tol, n_points=n_points,
                            check_existence=False)


def rel(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(np.max(np.abs(b)), 1e-300))


@pytest.mark.parametrize("kind,wall", CASES)
def test_converged_solution_agrees_with_a_tighter_finer_solve(kind, wall):
    r, fine = solved(kind, wall), solved(kind, wall, tol=1e-10, n_points=401)
    y = np.linspace(0.0, r.gap, 301)
    a, b = r.evaluate(y), fine.evaluate(y)
    for f in ("eps_s", "u_s", "theta_t") + (("theta_r",) if r.rough else ()):
        assert rel(a[f], b[f]) < 1e-6, f
    assert abs(r.pressure / fine.pressure - 1) < 1e-6
    assert abs(r.shear_stress / fine.shear_stress - 1) < 1e-6


@pytest.mark.parametrize("kind,wall", CASES)
def test_profile_satisfies_the_equations_by_finite_differences(kind, wall):
    res = equation_residuals(solved(kind, wall, tol=1e-10, n_points=401), n=16001)
    assert res["pressure"] < 1e-12          # p_s(eps_s, Theta_t) = P pointwise
    assert res["momentum"] < 1e-6           # (mu_t + mu_r) U' = S
    assert res["energy_t"] < 1e-5           # (kappa_t Theta_t')' + (mu_t + mu_r) U'^2 - gamma_t = 0
    if kind == "rough":
        assert res["energy_r"] < 1e-5       # (kappa_r Theta_r')' - gamma_r = 0
    assert res["mass"] < 1e-9


@pytest.mark.parametrize("kind,wall", CASES)
def test_mass_constraint_is_exact(kind, wall):
    r = solved(kind, wall)
    assert abs(r.mean_eps_s_achieved - r.mean_eps_s) < 1e-12
    total, _ = quad(lambda y: float(r.evaluate(np.array([y]))["eps_s"][0]), 0.0, r.gap, limit=400,
                    epsabs=1e-14, epsrel=1e-11)
    assert abs(total / r.gap - r.mean_eps_s) < 1e-8


@pytest.mark.parametrize("kind,wall", CASES)
def test_antisymmetry(kind, wall):
    r = solved(kind, wall)
    y = np.linspace(0.0, r.gap, 201)
    a, b = r.evaluate(y), r.evaluate(r.gap - y)
    assert np.max(np.abs(a["u_s"] + b["u_s"])) < 1e-8 * r.wall_speed          # U odd about the centre
    for f in ("eps_s", "theta_t", "theta_r"):
        assert np.max(np.abs(a[f] - b[f])) <= 1e-8 * max(np.max(np.abs(a[f])), 1e-300), f   # even
    assert abs(r.slip["bottom"] + r.slip["top"]) < 1e-8
    assert r.slip["bottom"] > 0 > r.slip["top"]          # the walls drag the layer, the layer lags
    assert abs(r.stress_ratio["bottom"] / r.stress_ratio["top"] - 1) < 1e-8
    assert r.shear_stress > 0 and np.all(np.diff(r.u_s) > 0)


@pytest.mark.parametrize("kind,wall", [("smooth", "yang2017"), ("rough", "johnson_jackson")])
def test_scale_invariance_in_the_wall_speed(kind, wall):
    r1, r2 = solved(kind, wall, 1.0), solved(kind, wall, 2.0)
    y = np.linspace(0.0, r1.gap, 201)
    a, b = r1.evaluate(y), r2.evaluate(y)
    assert rel(b["theta_t"], 4 * a["theta_t"]) < 1e-8
    if r1.rough:
        assert rel(b["theta_r"], 4 * a["theta_r"]) < 1e-8
    assert rel(b["eps_s"], a["eps_s"]) < 1e-8
    assert rel(b["u_s"], 2 * a["u_s"]) < 1e-8
    assert abs(r2.pressure / (4 * r1.pressure) - 1) < 1e-8
    assert abs(r2.shear_stress / (4 * r1.shear_stress) - 1) < 1e-8


@pytest.mark.parametrize("kind,wall", CASES)
def test_wall_conditions_match_the_wall_library(kind, wall):
    """S/N = c |slip|/N from model.fluxes on the wall state, and kappa dTheta/dn_out = Q (outward n)."""
    from fem_tfm.closures import kinetic_theory as kt

    r = solved(kind, wall)
    m = model(kind, wall)
    dz = r._sol.sol(np.array([0.0, 1.0]), 1)        # d/dxi of the dimensionless state at both walls
    V, H = r.wall_speed, r.gap
    for i, which, n_out in ((0, "bottom", -1.0), (-1, "top", 1.0)):
        eps, g, tt = r.eps_s[i], r.g0[i], r.theta_t[i]
        tr = r.theta_r[i] if r.rough else None
        f = m.fluxes(r.slip[which] ** 2, eps, g, RHO, tt, tr)
        ratio = float(f.shear_coefficient) * abs(r.slip[which]) / float(f.normal_stress)
        assert abs(r.stress_ratio[which] / ratio - 1) < 1e-7
        assert abs(r.shear_stress / (float(f.shear_coefficient) * abs(r.slip[which])) - 1) < 1e-7
        if wall == "yang2017":
            assert r.stress_ratio[which] < m.p.mu
        k_t = kt.conductivity_translational(r.props, eps, g, tt, tr if r.rough else 0.0)
        flux_t = k_t * n_out * dz[1, i] * V * V / H
        assert abs(flux_t - float(f.heat_flux_t)) < 1e-6 * abs(float(f.heat_flux_t))
        if r.rough:
            k_r = kt.conductivity_rotational(r.props, eps, g, tt, tr)
            flux_r = k_r * n_out * dz[3, i] * V * V / H
            assert abs(flux_r - float(f.heat_flux_r)) <= 1e-6 * max(abs(float(f.heat_flux_r)), 1e-3 * abs(flux_t))


@pytest.mark.parametrize("wall", ["yang2017", "johnson_jackson"])
def test_smooth_limit(wall):
    """beta_p = -1 drops Theta_r (the wall sees lambda = 0); rough spheres tend to it as beta_p -> -1
    (at a wall without a Theta_r flux, so Theta_r stays bounded)."""
    r = solved("smooth", wall)
    assert not r.rough and np.all(r.theta_r == 0.0)
    assert set(r.profile_dict()) == {"y", "eps_s", "u_s", "theta_t", "theta_r"}
    if wall == "johnson_jackson":
        props, gap, mean = GEOMETRY["smooth"]
        y = np.linspace(0.0, gap, 101)
        a = r.evaluate(y)
        errs = []
        for bp in (-0.99, -0.999):
            near = ParticleProperties(d=D, rho_s=RHO, e_p=props.e_p, beta_p=bp)
            b = solve_shear_flow(near, model("smooth", wall), gap, 1.0, mean).evaluate(y)
            errs.append(rel(b["theta_t"], a["theta_t"]))
        assert errs[1] < 0.005 and 8 < errs[0] / errs[1] < 12       # O(1 + beta_p)


def test_johnson_jackson_free_slip_limit():
    """phi -> 0: no shear is transmitted (S/N ~ sqrt(phi)), the wall slip tends to U_w (1 - slip/U_w ~ phi),
    so the layer tends to the free-slip state u_s = 0; Theta/U_w^2 ~ phi."""
    props, gap, mean = GEOMETRY["smooth"]
    out = []
    for phi in (0.02, 0.005):
        r = solve_shear_flow(props, get_model("johnson_jackson", WallParameters(phi=phi, e=0.9)), gap, 1.0, mean)
        out.append((phi, r.stress_ratio["top"], 1 - r.slip["bottom"] / r.wall_speed,
                    np.max(np.abs(r.u_s)) / r.wall_speed, r.shear_stress / r.pressure))
    (p1, s1, g1, u1, t1), (p2, s2, g2, u2, t2) = out
    assert s2 < s1 and g2 < g1 and u2 < u1 and t2 < t1
    assert abs(math.log(s1 / s2) / math.log(p1 / p2) - 0.5) < 0.1     # S/N ~ phi^(1/2)
    assert abs(math.log(g1 / g2) / math.log(p1 / p2) - 1.0) < 0.15    # 1 - slip/U_w ~ phi
    assert u2 < 0.08 and t2 < 0.6 * t1


def test_no_steady_state_below_the_critical_wall_friction():
    props, gap, mean = GEOMETRY["smooth"]
    wp = WALLS[("smooth", "yang2017")][1]
    mu_c = critical_wall_friction(props, get_model("yang2017", wp), gap, mean)
    assert 0.32 < mu_c < 0.34                        # 0.33005 (docs/shear-flow.md)
    with pytest.raises(ShearFlowError, match=r"mu = 0\.3 .*mu_crit = 0\.33") as err:
        solve_shear_flow(props, get_model("yang2017", WallParameters(mu=0.3, e=0.9, beta=0.3)), gap, 1.0, mean)
    assert isinstance(err.value, ValueError)
    # just above it a steady state exists, slides strongly and is cold
    near = solve_shear_flow(props, get_model("yang2017", WallParameters(mu=mu_c + 0.01, e=0.9, beta=0.3)),
                            gap, 1.0, mean)
    far = solved("smooth", "yang2017")
    assert near.slip["bottom"] > far.slip["bottom"] and near.theta_t.mean() < far.theta_t.mean()
    assert near.stress_ratio["bottom"] < mu_c + 0.01


def test_johnson_jackson_has_no_critical_friction():
    props, gap, mean = GEOMETRY["smooth"]
    with pytest.raises(ShearFlowError, match="unbounded"):
        critical_wall_friction(props, model("smooth", "johnson_jackson"), gap, mean)


def test_profile_dict_is_the_profile_json_format():
    r = solved("rough", "yang2017")
    d = r.profile_dict()
    assert list(d) == ["y", "eps_s", "u_s", "theta_t", "theta_r"]
    assert len({len(v) for v in d.values()}) == 1 and d["y"][0] == 0.0 and abs(d["y"][-1] - r.gap) < 1e-15
    json.dumps(d)
    at = r.profile_dict(np.linspace(0.0, r.gap, 11))
    assert len(at["y"]) == 11 and abs(at["theta_r"][0] - r.theta_r[0]) < 1e-12 * r.theta_r[0]


def test_the_shear_flow_case_has_a_steady_state_and_not_below_the_critical_friction():
    """cases/shear_flow.toml (yang2017 walls, mu = 0.6, 20 d gap, mean solids fraction 0.2) is on the
    solvable side; with its walls' mu = 0.1 (below mu_crit ~ 0.47) it has no steady state."""
    from fem_tfm.case import load_case

    path = os.path.join(ROOT, "cases", "shear_flow.toml")
    case = load_case(path, check_files=False)
    r = shear_flow_from_case(case)
    assert all(0 < sn < 0.6 for sn in r.stress_ratio.values())
    low = load_case(path, overrides=["walls.top.mu=0.1", "walls.bottom.mu=0.1"], check_files=False)
    with pytest.raises(ShearFlowError, match=r"mu = 0\.1 is at or below the critical"):
        shear_flow_from_case(low)
