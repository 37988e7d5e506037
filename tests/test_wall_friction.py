"""Johnson & Jackson (1987)'s frictional wall stress (``walls.NAME.wall_friction`` = tan(delta_w)
of the johnson_jackson model): the wall's shear coefficient is the collisional phi k (MFiX's F2)
plus p_f tan(delta_w)/|u_t|, p_f the frictional pressure at the wall; Q_t is the collisional one
alone. Checked against the formulas written out here, through the numpy closure, through an
assembled plate term on a uniform dense state (the plates take the side walls' closures), and in
the case checks; sinclair_jackson and li_benyahia do not read it."""
import math
import os

import numpy as np
import pytest
import ufl
from test_plates import _family, _uniform, _vector

from fem_tfm.case import load_case
from fem_tfm.closures.radial_distribution import g0_ma_ahmadi
from fem_tfm.errors import InputError
from fem_tfm.plate_terms import Plates, plate_terms
from fem_tfm.problem import closures_of
from fem_tfm.terms import TermContext
from fem_tfm.walls import WallParameters, get_model

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASE = os.path.join(ROOT, "cases", "pseudo2d_bed_3mm.toml")
PHI, E, TAN_DELTA = 0.1, 0.97, 0.2
EPS, U, THETA, THETA_R, DEPTH = 0.58, (0.05, -0.12), 4e-4, 2e-4, 0.015


def _by_hand(case, eps, slip, theta, tan_delta):
    """(c, Q_t): Johnson & Jackson's collisional wall stress coefficient and heat flux in MFiX's
    consistent form, pi sqrt(3)/(6 eps_max) phi rho_s eps g0 sqrt(Theta) and c u^2 - (3/2)(1 - e^2)
    pi sqrt(3)/(6 eps_max) rho_s eps g0 Theta^(3/2), plus tan(delta) p_f/sqrt(u^2 + 1e-6 Theta), p_f =
    Fr (eps - eps_min)^n/(eps_max - eps)^p of the case's johnson_jackson closure."""
    jj, eps_max, rho_s = case.closures.johnson_jackson, case.particles.eps_max, case.particles.rho_s
    k = math.pi * math.sqrt(3) / (6 * eps_max) * rho_s * eps * g0_ma_ahmadi(eps) * math.sqrt(theta)
    p_f = jj.fr * (eps - jj.eps_min) ** jj.n / (eps_max - eps) ** jj.p
    assert eps < eps_max - jj.delta and p_f > 0        # the pole's cap is not met here
    c = PHI * k + tan_delta * p_f / math.sqrt(slip ** 2 + 1e-6 * theta)
    return c, PHI * k * slip ** 2 - 1.5 * (1 - E ** 2) * k * theta


def _model(name, tan_delta):
    return get_model(name, WallParameters(phi=PHI, e=E, eps_max=0.64356, wall_friction=tan_delta))


def test_the_numpy_closure_is_the_formula():
    case = load_case(CASE)
    cl = closures_of(case)
    slip = math.hypot(*U)
    for tan_delta in (0.0, TAN_DELTA):
        m = _model("johnson_jackson", tan_delta)
        assert m.needs_frictional_pressure == (tan_delta > 0)
        f = m.fluxes(slip ** 2, EPS, g0_ma_ahmadi(EPS), case.particles.rho_s, THETA,
                     frictional_pressure=cl.frictional_pressure(EPS) if tan_delta else None)
        c, q = _by_hand(case, EPS, slip, THETA, tan_delta)
        assert float(f.shear_coefficient) == pytest.approx(c, rel=1e-12)
        assert float(f.heat_flux_t) == pytest.approx(q, rel=1e-12)       # the frictional work is not Theta_t's
        assert float(f.dissipation) == pytest.approx(c * slip ** 2 - q, rel=1e-12)
    with pytest.raises(ValueError, match="frictional pressure"):
        _model("johnson_jackson", TAN_DELTA).fluxes(slip ** 2, EPS, 1.0, 2500.0, THETA)


@pytest.mark.parametrize("name", ["sinclair_jackson", "li_benyahia"])
def test_the_collisional_models_do_not_read_it(name):
    m = _model(name, TAN_DELTA)
    assert not m.needs_frictional_pressure and m.p.wall_friction == 0.0 and "wall_friction" not in m.reads
    assert "wall_friction" in _model("johnson_jackson", 0.0).reads


def test_an_assembled_plate_term_carries_the_frictional_wall_stress():
    """The plates' traction on a uniform state, + (2/delta) c int u_s.phi_i dx for every velocity
    basis function, with c by hand (Taylor-Hood, whose P2 u_s takes the uniform state exactly)."""
    case = load_case(CASE)
    cl = closures_of(case)
    fam = _family("taylor_hood")
    state = {"eps_s": EPS, "u_s": U, "theta_t": THETA, "theta_r": THETA_R}
    f = {k: _uniform(fam.space(k), v) for k, v in state.items()}
    v = {k: ufl.TestFunction(fam.space(k)) for k in state}
    ctx = TermContext(f, v, fc=f, closures=cl, family=fam)
    model = _model("johnson_jackson", TAN_DELTA)
    got = {t.name: _vector(t.residual(ctx)) for t in plate_terms(Plates(model, DEPTH, False), tuple(state))}
    c, _ = _by_hand(case, EPS, math.hypot(*U), THETA, TAN_DELTA)
    mass_u = _vector(ufl.dot(ufl.as_vector(U), v["u_s"]) * ufl.dx(domain=fam.domain))
    np.testing.assert_allclose(got["plates.traction"], 2.0 / DEPTH * c * mass_u, rtol=1e-9,
                               atol=1e-12 * np.abs(mass_u).max() * c / DEPTH)


def test_a_wall_friction_without_a_frictional_closure_or_below_zero_is_refused_by_name():
    jj = ["walls.left_wall.model=johnson_jackson"]
    with pytest.raises(InputError) as err:
        load_case(CASE, jj + ["walls.left_wall.wall_friction=0.1", "closures.frictional=none"])
    assert err.value.key == "walls.left_wall.wall_friction" and "closures.frictional" in str(err.value)
    with pytest.raises(InputError) as err:
        load_case(CASE, jj + ["walls.left_wall.wall_friction=-0.1"])
    assert err.value.key == "walls.left_wall.wall_friction"
    load_case(CASE, jj + ["walls.left_wall.wall_friction=0.1"])           # with the case's johnson_jackson closure
