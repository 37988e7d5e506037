"""Bulk closures: radial distribution g0, drag beta_A and Johnson–Jackson friction.

Reference values are computed here from the formulas written out independently of the library
(different algebraic arrangement, no shared helpers); the UFL form of every closure is compiled and
compared with numpy, and its derivatives with central differences (tests/ufl_eval.py)."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fem_tfm.closures import drag, frictional, radial_distribution as rdf
from fem_tfm.errors import InputError
from ufl_eval import CompiledClosure, central_difference

G0_NAMES = list(rdf.RADIAL_DISTRIBUTIONS)
DRAG_NAMES = list(drag.DRAG_MODELS)
AIR = (1.2, 1.8e-5, 1e-3)  # rho_g, mu_g, d
STRICT = dict(over="raise", invalid="raise", divide="raise", under="ignore")


def as_list(fn):
    """fn returning one value -> fn returning a one-element list (what ufl_eval expects)."""
    return lambda *x: [fn(*x)]


def check_against_ufl(fn, states, rtol_fd=2e-5):
    """numpy vs compiled UFL to 1e-12, UFL derivatives vs central differences, at every state."""
    comp = CompiledClosure(as_list(fn), len(states[0]))
    for state in states:
        ref = float(fn(*[np.float64(v) for v in state]))
        got, jac = comp(state)
        np.testing.assert_allclose(got[0], ref, rtol=1e-12, atol=1e-300)
        for j in range(len(state)):
            fd = central_difference(as_list(fn), state, j)[0]
            scale = abs(ref) / (abs(state[j]) + 1e-12) + abs(fd)
            assert abs(jac[0, j] - fd) <= rtol_fd * scale + 1e-300, (fn.__name__, state, j, jac[0, j], fd)


def compiled_finite(fn, states):
    comp = CompiledClosure(as_list(fn), len(states[0]))
    for state in states:
        vals, jac = comp(np.array(state, dtype=float))
        assert np.all(np.isfinite(vals)) and np.all(np.isfinite(jac)), (fn.__name__, state, vals, jac)


# ----------------------------------------------------------------------------------- g0


@pytest.mark.parametrize("name", G0_NAMES)
def test_g0_is_one_at_zero(name):
    assert rdf.get_radial_distribution(name)(np.float64(0.0)) == pytest.approx(1.0, abs=1e-15)


def test_carnahan_starling_exact_value():
    # (2 - 0.3)/(2 * 0.7^3) = 1.7/0.686
    assert rdf.g0_carnahan_starling(0.3) == pytest.approx(1.7 / 0.686, rel=1e-14)


def test_ma_ahmadi_coefficients_at_a_point():
    e = 0.4
    num = 1 + 2.5 * e + 4.5904 * e ** 2 + 4.515439 * e ** 3
    den = (1 - (e / 0.64356) ** 3) ** 0.67802
    assert rdf.g0_ma_ahmadi(e) == pytest.approx(num / den, rel=1e-14)
    assert rdf.g0_ma_ahmadi(e) == pytest.approx(3.02345 / 0.83010, rel=1e-4)  # by hand: 3.6422


def test_sinclair_jackson_value_and_small_eps_regularisation():
    assert rdf.g0_sinclair_jackson(0.3) == pytest.approx(1 / (1 - (0.3 / 0.64356) ** (1 / 3)), rel=1e-14)
    # the quadratic below x = 1e-3 joins the cube root with value and slope at 6.4356e-4
    x0 = 1e-3 * 0.64356
    lo, hi = rdf.g0_sinclair_jackson(np.array([x0 * (1 - 1e-9), x0 * (1 + 1e-9)]))
    assert lo == pytest.approx(hi, rel=1e-8)
    assert rdf.g0_sinclair_jackson(-0.005) == 1.0


@pytest.mark.parametrize("name", G0_NAMES)
def test_g0_monotone_and_finite_beyond_packing(name):
    g0 = rdf.get_radial_distribution(name)
    e = np.linspace(0.0, 1.2, 4001)
    with np.errstate(**STRICT):
        g = g0(e)
    assert np.all(np.isfinite(g)) and np.all(np.diff(g) > 0)
    assert np.isfinite(g0(0.64356)) and np.isfinite(g0(1.0))


@pytest.mark.parametrize("name,cap", [("ma_ahmadi", 1e-3), ("carnahan_starling", 0.0),
                                      ("sinclair_jackson", 1e-3)])
def test_g0_cap_is_c1(name, cap):
    g0 = rdf.get_radial_distribution(name)
    eps_c, h = 0.64356 - cap, 1e-7
    left = (g0(eps_c) - g0(eps_c - h)) / h
    right = (g0(eps_c + h) - g0(eps_c)) / h
    assert g0(eps_c - 1e-12) == pytest.approx(g0(eps_c + 1e-12), rel=1e-8)
    assert left == pytest.approx(right, rel=1e-3)  # first differences: O(h f''/f') apart
    assert g0(eps_c + 0.1) == pytest.approx(g0(eps_c) + 0.1 * right, rel=1e-3)  # a straight line


@pytest.mark.parametrize("name", G0_NAMES)
def test_g0_numpy_ufl_and_derivative(name):
    g0 = rdf.get_radial_distribution(name)
    pts = [-0.005, 3e-4, 0.01, 0.1, 0.3, 0.5, 0.6, 0.64, 0.65, 0.8, 1.0]
    check_against_ufl(g0, [[p] for p in pts])
    compiled_finite(g0, [[0.0], [0.64356], [-0.01], [1.0]])


def test_g0_bad_inputs_name_the_key():
    with pytest.raises(InputError) as err:
        rdf.get_radial_distribution("lun_savage")
    assert err.value.key == "radial_distribution" and "ma_ahmadi" in str(err.value)
    with pytest.raises(InputError) as err:
        rdf.g0_ma_ahmadi(0.3, cap=0.0)  # the pole itself
    assert err.value.key == "cap"
    with pytest.raises(InputError) as err:
        rdf.g0_sinclair_jackson(0.3, eps_max=1.5)
    assert err.value.key == "eps_max"


# ----------------------------------------------------------------------------------- drag


def test_ergun_hand_value():
    # 150 * 0.4^2 * 1.8e-5 / (0.6 * 1e-6) + 1.75 * 0.4 * 1.2 * 0.5 / 1e-3 = 720 + 420
    assert drag.drag_ergun(0.4, 0.25, *AIR) == pytest.approx(1140.0, rel=1e-7)


def test_wen_yu_hand_values_both_sides_of_re_1000():
    # slip 0.5 m/s, eps_s = 0.1: Re = 0.9 * 1.2 * 1e-3 * 0.5 / 1.8e-5 = 30
    cd = 24 / 30 * (1 + 0.15 * 30 ** 0.687)
    ref = 0.75 * cd * 0.1 * 0.9 * 1.2 * 0.5 / 1e-3 * 0.9 ** -2.65
    assert drag.drag_wen_yu(0.1, 0.25, *AIR) == pytest.approx(ref, rel=1e-7)
    # slip 20 m/s: Re = 1200 > 1000, Cd = 0.44
    ref = 0.75 * 0.44 * 0.1 * 0.9 * 1.2 * 20 / 1e-3 * 0.9 ** -2.65
    assert drag.drag_wen_yu(0.1, 400.0, *AIR) == pytest.approx(ref, rel=1e-9)


def test_wen_yu_switch_at_re_1000_is_a_small_jump():
    u = 1000 * 1.8e-5 / (0.9 * 1.2 * 1e-3)  # Re = 1000 at eps_s = 0.1
    lo, hi = (drag.drag_wen_yu(0.1, (u * f) ** 2, *AIR) for f in (1 - 1e-6, 1 + 1e-6))
    assert 0 < hi / lo - 1 < 0.005  # 438.3 -> 440 in Cd Re


def test_beetstra_against_the_printed_form():
    phi, slip = 0.3, 0.5
    re = (1 - phi) * 1.2 * 1e-3 * slip / 1.8e-5
    f0 = 10 * phi / (1 - phi) ** 2 + (1 - phi) ** 2 * (1 + 1.5 * math.sqrt(phi))
    f1 = (0.413 * re / (24 * (1 - phi) ** 2) * (1 / (1 - phi) + 3 * phi * (1 - phi) + 8.4 * re ** -0.343)
          / (1 + 10 ** (3 * phi) * re ** (-(1 + 4 * phi) / 2)))
    ref = 18 * 1.8e-5 * (1 - phi) * phi * (f0 + f1) / 1e-6
    assert drag.drag_beetstra(phi, slip * slip, *AIR) == pytest.approx(ref, rel=1e-7)


def test_gidaspow_switches_at_eps_g_08_and_huilin_gidaspow_is_continuous():
    s2 = 0.25
    assert drag.drag_gidaspow(0.2, s2, *AIR) == drag.drag_wen_yu(0.2, s2, *AIR)  # eps_g = 0.8: Wen–Yu
    above = drag.drag_gidaspow(0.2 + 1e-12, s2, *AIR)
    assert above == pytest.approx(drag.drag_ergun(0.2, s2, *AIR), rel=1e-9)
    jump = drag.drag_ergun(0.2, s2, *AIR) / drag.drag_wen_yu(0.2, s2, *AIR)
    assert jump > 1.1  # the discontinuity the blend removes
    hg = drag.drag_huilin_gidaspow(np.array([0.2 - 1e-9, 0.2 + 1e-9]), s2, *AIR)
    assert hg[1] / hg[0] - 1 == pytest.approx(0, abs=1e-6)
    e = np.linspace(0.01, 0.7, 69001)
    hg = drag.drag_huilin_gidaspow(e, s2, *AIR)
    assert np.max(np.abs(np.diff(hg)) / hg[1:]) < 1.5e-3  # steps of 1e-5 in eps_s: no jump anywhere


def test_huilin_gidaspow_limits():
    s2 = 0.25
    w = drag.huilin_gidaspow_weight
    assert 1 - w(0.6) == pytest.approx(0.5 - math.atan(105.0) / math.pi, rel=1e-12)  # 3.0e-3
    assert w(0.05) == pytest.approx(0.5 - math.atan(39.375) / math.pi, rel=1e-12)   # 8.1e-3
    # the blend is within (weight x |Ergun/Wen-Yu - 1|) of its limits: measured 1.1e-3 and 1.9e-3
    hg = drag.drag_huilin_gidaspow
    assert hg(0.6, s2, *AIR) == pytest.approx(drag.drag_ergun(0.6, s2, *AIR), rel=1.5e-3)
    assert hg(0.05, s2, *AIR) == pytest.approx(drag.drag_wen_yu(0.05, s2, *AIR), rel=2.5e-3)


@pytest.mark.parametrize("name", DRAG_NAMES)
def test_drag_nonnegative_and_zero_without_particles(name):
    beta = drag.get_drag(name)
    e, s2 = np.meshgrid(np.linspace(-0.01, 1.0, 203), np.concatenate([[0.0], np.logspace(-30, 4, 35)]))
    with np.errstate(**STRICT):
        b = beta(e, s2, *AIR)
    assert np.all(np.isfinite(b)) and np.all(b >= 0)
    assert np.all(b[e <= 0] == 0)
    assert np.all(b[(e > 0) & (e < 0.79)] > 0)


@pytest.mark.parametrize("name", DRAG_NAMES)
def test_drag_numpy_ufl_and_derivatives(name):
    rng = np.random.default_rng(5)
    n = 12
    slip2 = np.exp(rng.uniform(np.log(1e-4), np.log(400), n))
    states = np.column_stack([rng.uniform(0.01, 0.7, n), slip2, rng.uniform(0.8, 1.4, n),
                              rng.uniform(1e-5, 3e-5, n), rng.uniform(1e-4, 3e-3, n)])
    states = np.vstack([states, [[0.3, 0.0, *AIR], [0.05, 0.0, *AIR]]])  # zero slip: FD across slip2 = 0
    check_against_ufl(drag.get_drag(name), [list(s) for s in states])


@pytest.mark.parametrize("name", DRAG_NAMES)
def test_drag_derivatives_finite_at_extremes(name):
    compiled_finite(drag.get_drag(name), [[0.0, 0.0, *AIR], [0.0, 1e4, *AIR], [0.3, 0.0, *AIR],
                                          [1.0, 0.0, *AIR], [-0.01, 0.25, *AIR], [0.2, 1e-30, *AIR]])


def test_drag_bad_name_names_the_key():
    with pytest.raises(InputError) as err:
        drag.get_drag("syamlal_obrien")
    assert err.value.key == "drag" and "huilin_gidaspow" in str(err.value)


# ----------------------------------------------------------------------------- friction


def test_frictional_pressure_values_and_shape():
    pf = frictional.frictional_pressure
    assert pf(0.3) == 0.0 and pf(0.5) == 0.0
    assert pf(0.5 + 1e-9) < 1e-12  # continuous at eps_min
    assert pf(0.55) == pytest.approx(0.05 * 0.05 ** 2 / 0.07 ** 5, rel=1e-12)
    assert pf(0.6) == pytest.approx(0.05 * 0.1 ** 2 / 0.05 ** 5, rel=1e-12)  # pole clipped at 0.57
    e = np.linspace(0.5, 1.0, 5001)
    with np.errstate(**STRICT):
        p = pf(e)
    assert np.all(np.isfinite(p)) and np.all(np.diff(p) > 0)
    assert p[-1] == pytest.approx(0.05 * 0.5 ** 2 / 0.05 ** 5, rel=1e-12)


def test_frictional_viscosity_simple_shear():
    g = 3.0  # du/dy: I2D = g^2/4 and the shear stress 2 mu_f (g/2) is the Coulomb stress p_f sin(phi)
    mu = frictional.frictional_viscosity(1000.0, g * g / 4)
    assert mu * g == pytest.approx(1000.0 * math.sin(math.radians(28.5)), rel=1e-4)
    at_rest = frictional.frictional_viscosity(1000.0, 0.0)  # bounded by p_f sin(phi)/(2 rate_floor)
    assert at_rest == pytest.approx(1000.0 * math.sin(math.radians(28.5)) / 0.02)


def test_frictional_numpy_ufl_and_derivatives():
    check_against_ufl(frictional.frictional_pressure, [[e] for e in (0.3, 0.52, 0.55, 0.6, 0.7, 1.0)])
    check_against_ufl(frictional.frictional_viscosity, [[10.0, 4.0], [2e3, 1e-6], [5.0, 0.0], [0.0, 1.0]])
    compiled_finite(frictional.frictional_pressure, [[0.5], [0.57], [-0.01], [1.0]])


def test_frictional_bad_parameters_name_the_key():
    with pytest.raises(InputError) as err:
        frictional.frictional_pressure(0.6, n=0.5)
    assert err.value.key == "n"
    with pytest.raises(InputError) as err:
        frictional.frictional_viscosity(1.0, 1.0, phi=120.0)
    assert err.value.key == "phi"


# ----------------------------------------------------------------------------- finiteness

EPS = st.floats(-0.01, 1.0)
SLIP2 = st.one_of(st.just(0.0), st.floats(1e-30, 1e4))


@settings(max_examples=300, deadline=None)
@given(eps=EPS, slip2=SLIP2, d=st.floats(1e-5, 1e-2))
def test_every_model_finite(eps, slip2, d):
    e = np.array([eps])
    with np.errstate(**STRICT):
        values = [g0(e) for g0 in rdf.RADIAL_DISTRIBUTIONS.values()]
        values += [beta(e, np.array([slip2]), 1.2, 1.8e-5, d) for beta in drag.DRAG_MODELS.values()]
        pf = frictional.frictional_pressure(e)
        values += [pf, frictional.frictional_viscosity(pf, np.array([slip2]))]
    assert all(np.all(np.isfinite(v)) for v in values), (eps, slip2, d, values)
