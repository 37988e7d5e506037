"""The peer's closures as case options (issue 13 item 3): Gidaspow's viscosity and conductivity,
OpenFOAM's JohnsonJackson frictional viscosity, g0 held at alphaMinFriction, the slip production J2.

References are OpenFOAM v1912's formulas transcribed here from its source
(applications/solvers/multiphase/twoPhaseEulerFoam/phaseCompressibleTurbulenceModels/
kineticTheoryModels/, release commit f3950763 of github:openfoamdotcom/openfoam; written out in
docs/literature-notes.md §3) in OpenFOAM's own arrangement (kinematic nu times rho, expanded
squares, ThetaSmall), not by calling the library; the UFL forms are compiled and compared with
numpy, their derivatives with central differences (tests/ufl_eval.py)."""
import math
import os

import numpy as np
import pytest

from fem_tfm.case import load_case
from fem_tfm.closures import frictional, gidaspow, kinetic_theory as kt, radial_distribution as rdf
from fem_tfm.errors import InputError
from test_closures_bulk import check_against_ufl, compiled_finite

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BED = os.path.join(ROOT, "cases", "fluidised_bed.toml")
COARSE = ["mesh.parameters.cell_size=0.05", "mesh.parameters.height=0.5", "initial.bed_height=0.25"]
PEER = ["closures.viscosity=gidaspow", "closures.conductivity=gidaspow", "closures.slip_production=true",
        "closures.frictional_viscosity=johnson_jackson_openfoam", "closures.radial_distribution_hold=0.5"]
D, RHO, E = 3e-4, 2500.0, 0.8                 # the tutorial's particles
PROPS = kt.ParticleProperties(d=D, rho_s=RHO, e_p=E)
SQRT_PI = math.sqrt(math.pi)
STATES = [(a, g, t) for a, g in ((0.3, 4.65), (0.45, 9.87), (0.55, 14.5), (0.6, 92.0)) for t in (1e-4, 1e-3, 1e-2)]


# OpenFOAM v1912, transcribed (alpha1 = eps_s, da = d, rho1 = rho_s, e)

def of_gidaspow_nu(alpha1, theta, g0, da, e):
    """viscosityModels::Gidaspow::nu (kinematic)."""
    return da * math.sqrt(theta) * ((4.0 / 5.0) * alpha1 ** 2 * g0 * (1.0 + e) / SQRT_PI
                                     + (1.0 / 15.0) * SQRT_PI * g0 * (1.0 + e) * alpha1 ** 2
                                     + (1.0 / 6.0) * SQRT_PI * alpha1 + (10.0 / 96.0) * SQRT_PI / ((1.0 + e) * g0))


def of_gidaspow_kappa(alpha1, theta, g0, rho1, da, e):
    """conductivityModels::Gidaspow::kappa (dynamic)."""
    return rho1 * da * math.sqrt(theta) * (2.0 * alpha1 ** 2 * g0 * (1.0 + e) / SQRT_PI
                                           + (9.0 / 8.0) * SQRT_PI * g0 * 0.5 * (1.0 + e) * alpha1 ** 2
                                           + (15.0 / 16.0) * SQRT_PI * alpha1
                                           + (25.0 / 64.0) * SQRT_PI / ((1.0 + e) * g0))


def of_j2_source(beta, da, mag_sqr_slip, alpha, rho, theta, theta_small=1e-6):
    """kineticTheoryModel::correct: J2 (residualAlpha not reached here), entering the Theta equation
    as Sp(J2/(Theta + ThetaSmall), Theta), i.e. the source J2 Theta/(Theta + ThetaSmall)."""
    j2 = 0.25 * beta ** 2 * da * mag_sqr_slip / (alpha * rho * SQRT_PI * (math.sqrt(theta) + math.sqrt(theta_small)))
    return j2 / (theta + theta_small) * theta


def of_jj_nu(pf_by_rho, phi_deg):
    """JohnsonJacksonFrictionalStress::nu, called with pf/rho: (0.5 s) pf sin(phi)."""
    return 0.5 * pf_by_rho * math.sin(phi_deg * math.pi / 180.0)


def of_jj_pf(alpha, alpha_min=0.5, alpha_max=0.62, fr=0.05, eta=2.0, p=5.0, alpha_delta_min=0.05):
    """JohnsonJacksonFrictionalStress::frictionalPressure."""
    return fr * max(alpha - alpha_min, 0.0) ** eta / max(alpha_max - alpha, alpha_delta_min) ** p


def of_sinclair_jackson(alpha, alpha_min=0.5, alpha_max=0.62):
    """radialModels::SinclairJackson::g0."""
    return 1.0 / (1.0 - np.cbrt(min(alpha, alpha_min) / alpha_max))


# values against the transcription

@pytest.mark.parametrize("alpha, g0, theta", STATES)
def test_gidaspow_viscosity_and_conductivity_are_openfoams(alpha, g0, theta):
    assert gidaspow.shear_viscosity(PROPS, alpha, g0, theta) == pytest.approx(RHO * of_gidaspow_nu(alpha, theta, g0, D, E),
                                                                              rel=1e-13)
    assert gidaspow.conductivity(PROPS, alpha, g0, theta) == pytest.approx(of_gidaspow_kappa(alpha, theta, g0, RHO, D, E),
                                                                           rel=1e-13)


def test_gidaspow_differs_from_lun_but_shares_the_elastic_dilute_limit():
    """At e = 1 and eps_s -> 0 both viscosities tend to (5 sqrt(pi)/96) rho d sqrt(Theta)/g0 (docs/
    fluidised-bed.md); at the bed's e = 0.8 and eps_s = 0.45 they differ by several per cent."""
    elastic = kt.ParticleProperties(d=D, rho_s=RHO, e_p=1.0)
    dilute = 5 * SQRT_PI / 96 * RHO * D * math.sqrt(1e-3)
    assert gidaspow.shear_viscosity(elastic, 1e-9, 1.0, 1e-3) == pytest.approx(dilute, rel=1e-7)
    assert kt.shear_viscosity(elastic, 1e-9, 1.0, 1e-3) == pytest.approx(dilute * 1.2, rel=1e-7)  # Lun's (2+alpha)/3 = 1.2
    ratio = kt.shear_viscosity(PROPS, 0.45, 9.87, 1e-3) / gidaspow.shear_viscosity(PROPS, 0.45, 9.87, 1e-3)
    assert 1.03 < ratio < 1.3


@pytest.mark.parametrize("alpha, theta, slip", [(0.3, 1e-4, 0.5), (0.45, 1e-3, 0.2), (0.6, 1e-2, 1.0), (0.55, 1e-7, 0.5)])
def test_slip_production_is_openfoams_and_gidaspows(alpha, theta, slip):
    beta = 4.0e3 * alpha
    got = gidaspow.slip_production(PROPS, alpha, theta, beta, slip ** 2)
    assert got == pytest.approx(of_j2_source(beta, D, slip ** 2, alpha, RHO, theta), rel=1e-13)
    book = beta ** 2 * D * slip ** 2 / (4 * alpha * RHO * math.sqrt(math.pi * theta))   # Gidaspow's form
    assert gidaspow.slip_production(PROPS, alpha, theta, beta, slip ** 2, theta_small=0.0) == pytest.approx(book, rel=1e-13)
    assert got < book


def test_slip_production_at_and_below_zero_theta():
    """OpenFOAM's form vanishes at Theta = 0 and is bounded by C/sqrt(Theta_s); never negative."""
    c = 0.25 * 4e3 ** 2 * D * 0.25 / (0.4 * RHO * SQRT_PI)
    theta = np.array([-1e-3, 0.0, 1e-12, 1e-6, 1e-4])
    j2 = gidaspow.slip_production(PROPS, 0.4, theta, 4e3, 0.25)
    assert np.all(j2 >= 0) and np.all(j2 <= c / 1e-3) and j2[1] < 1e-4 * c   # c THETA_FLOOR/Theta_s^(3/2)
    assert j2[3] == pytest.approx(c / (4 * 1e-3), rel=1e-12)        # Theta = Theta_s: 1/(2 sqrt(Ts) 2)
    with pytest.raises(InputError) as err:
        gidaspow.slip_production(PROPS, 0.4, 1e-4, 4e3, 0.25, theta_small=-1.0)
    assert err.value.key == "theta_small"


@pytest.mark.parametrize("p_f", [0.0, 74.4, 1.6e3])
def test_openfoam_frictional_viscosity(p_f):
    assert frictional.frictional_viscosity_openfoam(p_f) == pytest.approx(RHO * of_jj_nu(p_f / RHO, 28.5), rel=1e-14)
    # Schaeffer's at sqrt(I2D) = 1/(2 * 0.5 s) = 1/s, floor aside
    assert frictional.frictional_viscosity(p_f, 1.0, rate_floor=1e-9) == pytest.approx(
        frictional.frictional_viscosity_openfoam(p_f), rel=1e-12)
    with pytest.raises(InputError) as err:
        frictional.frictional_viscosity_openfoam(p_f, time_scale=0.0)
    assert err.value.key == "time_scale"


@pytest.mark.parametrize("alpha", [0.3, 0.5, 0.55, 0.569, 0.571, 0.6, 0.62, 0.65])
def test_frictional_pressure_is_openfoams_with_its_cap(alpha):
    """Our p_f, the cap at eps_max - alphaDeltaMin included, is OpenFOAM's with the tutorial's values."""
    assert frictional.frictional_pressure(alpha, eps_max=0.62) == pytest.approx(of_jj_pf(alpha), rel=1e-13, abs=0)


@pytest.mark.parametrize("alpha", [0.3, 0.45, 0.5, 0.55, 0.6, 0.7])
def test_held_g0_is_openfoams_sinclair_jackson(alpha):
    held = rdf.held_above(rdf.g0_sinclair_jackson, 0.5)
    assert held(np.float64(alpha), eps_max=0.62) == pytest.approx(of_sinclair_jackson(alpha), rel=1e-13)
    with pytest.raises(InputError):
        rdf.held_above(rdf.g0_sinclair_jackson, 1.5)


# UFL against numpy

def test_peer_closures_numpy_ufl_and_derivatives():
    check_against_ufl(lambda a, g, t: gidaspow.shear_viscosity(PROPS, a, g, t), [list(s) for s in STATES[::2]])
    check_against_ufl(lambda a, g, t: gidaspow.conductivity(PROPS, a, g, t), [list(s) for s in STATES[::2]])
    j2 = lambda a, t, b, s2: gidaspow.slip_production(PROPS, a, t, b, s2)  # noqa: E731
    check_against_ufl(j2, [[0.3, 1e-4, 1.2e3, 0.25], [0.6, 1e-2, 5e4, 1.0], [0.45, 1e-7, 3e3, 0.04]])
    compiled_finite(j2, [[0.3, 0.0, 1e3, 0.25], [0.3, -1e-5, 1e3, 0.0], [1e-4, 1e-14, 1.0, 1.0]])
    check_against_ufl(lambda p: frictional.frictional_viscosity_openfoam(p), [[0.0], [74.4], [1.6e3]])
    check_against_ufl(lambda a: rdf.held_above(rdf.g0_sinclair_jackson, 0.5)(a, eps_max=0.62), [[0.3], [0.45], [0.6]])


# the case options

def test_peer_options_select_the_peer_closures():
    from fem_tfm.problem import closures_of

    ours, peer = closures_of(load_case(BED, check_files=False)), closures_of(load_case(BED, PEER, check_files=False))
    assert ours.shear_viscosity is kt.shear_viscosity and ours.conductivity_t is kt.conductivity_translational
    assert peer.shear_viscosity is gidaspow.shear_viscosity and peer.conductivity_t is gidaspow.conductivity
    assert ours.slip_production is None and peer.slip_production is not None
    assert float(peer.g0(np.float64(0.6))) == pytest.approx(of_sinclair_jackson(0.6), rel=1e-13)
    assert float(ours.g0(np.float64(0.6))) > 5 * float(peer.g0(np.float64(0.6)))
    assert peer.frictional_viscosity(1000.0, 123.0) == pytest.approx(0.5 * 1000 * math.sin(math.radians(28.5)))
    assert ours.frictional_viscosity(1000.0, 0.25) == pytest.approx(1000 * math.sin(math.radians(28.5)), rel=1e-3)


@pytest.mark.parametrize("override, key", [
    ("closures.viscosity=gidaspow", "closures.viscosity"),
    ("closures.conductivity=gidaspow", "closures.conductivity"),
])
def test_gidaspow_is_refused_with_rough_kinetic_theory(override, key):
    with pytest.raises(InputError) as err:
        load_case(BED, [override, "closures.kinetic_theory=rough", "particles.beta_p=0.3"], check_files=False)
    assert err.value.key == key and "smooth" in str(err.value)


@pytest.mark.parametrize("override, key", [
    ("closures.frictional_viscosity=openfoam", "closures.frictional_viscosity"),
    ("closures.viscosity=syamlal", "closures.viscosity"),
    ("closures.slip_production_theta_small=-1e-6", "closures.slip_production_theta_small"),
    ("closures.radial_distribution_hold=0.7", "closures.radial_distribution_hold"),
    ("closures.johnson_jackson.time_scale=0", "closures.johnson_jackson.time_scale"),
])
def test_bad_peer_options_name_the_key(override, key):
    with pytest.raises(InputError) as err:
        load_case(BED, [override], check_files=False)
    assert err.value.key == key


def test_slip_production_is_a_registered_source_only_when_on():
    """Off: no such term. On: a physical term of the Theta_t balance whose assembled vector at a
    uniform state sums to - J2 x area (P1 or DG0 tests sum to one), J2 from the transcription above; and
    the lagged friction is not reported with a viscosity that has no strain rate to lag."""
    from fem_tfm.closures.drag import drag_huilin_gidaspow
    from fem_tfm.mesh import case_mesh
    from fem_tfm.problem import TwoFluidProblem
    from fem_tfm.twofluid_terms import stabilisations, two_fluid_equations

    names = ["eps_s", "u_s", "theta_t", "u_g", "p"]
    off = load_case(BED, COARSE)
    tagged = case_mesh(off)
    assert "energy.theta_t.slip_production" not in {t.name for t in two_fluid_equations(off, tagged, names).terms}
    assert "lagged_friction" in stabilisations(off, two_fluid_equations(off, tagged, names))
    case = load_case(BED, COARSE + PEER + ["discretisation.granular_temperature=theta"])
    pb = TwoFluidProblem(case, tagged)
    term = pb.equations["energy.theta_t.slip_production"]
    assert (term.kind, term.equation) == ("physical", "theta_t")
    assert "lagged_friction" not in stabilisations(case, pb.equations)
    eps, theta, slip = 0.4, 2e-4, 0.5
    pb.unknowns["eps_s"].x.array[:] = eps
    pb.unknowns["theta_t"].x.array[:] = theta
    pb.unknowns["u_s"].x.array[:] = 0.0
    pb.unknowns["u_g"].interpolate(lambda x: np.vstack([0.0 * x[0], slip + 0.0 * x[0]]))   # any family
    beta = float(drag_huilin_gidaspow(np.float64(eps), slip ** 2, 0.58, 1.84e-5, D))
    j2 = of_j2_source(beta, D, slip ** 2, eps, RHO, theta)
    assert pb.term_vector("energy.theta_t.slip_production").sum() == pytest.approx(-j2 * 0.15 * 0.5, rel=1e-10)


def test_without_frictional_heating_the_theta_balance_is_that_of_no_friction():
    """closures.frictional_heating = false (OpenFOAM's Theta production: kinetic-theory stress only):
    in a sheared, compressed packed state the Theta_t balance's interior term equals, entry by
    entry, that of the same case without friction (the bed case's setting, here its default);
    with heating (true) it does not."""
    from fem_tfm.mesh import case_mesh
    from fem_tfm.problem import TwoFluidProblem

    base = COARSE + ["discretisation.granular_temperature=theta", "stabilisation.lagged_friction=false"]
    tagged = case_mesh(load_case(BED, base))
    vectors = {}
    for label, extra in (("off", []), ("none", ["closures.frictional=none"]),
                         ("on", ["closures.frictional_heating=true"])):
        pb = TwoFluidProblem(load_case(BED, base + extra), tagged)
        pb.unknowns["eps_s"].x.array[:] = 0.56
        pb.unknowns["theta_t"].x.array[:] = 1e-4     # cool: the friction's work exceeds the dissipation
        pb.unknowns["u_s"].interpolate(lambda x: np.vstack([3.0 * x[1], -0.5 * x[1]]))  # shear and compression
        pb.unknowns["u_g"].x.array[:] = 0.0
        vectors[label] = pb.term_vector("energy.theta_t.interior")
    np.testing.assert_allclose(vectors["off"], vectors["none"], rtol=1e-13, atol=1e-13 * np.abs(vectors["none"]).max())
    assert np.abs(vectors["on"] - vectors["none"]).max() > 0.1 * np.abs(vectors["none"]).max()
