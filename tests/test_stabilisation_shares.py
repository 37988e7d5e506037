"""The shares of the stabilisations (fem_tfm.shares, docs/numerics.md "Stabilisation shares") on
states whose answer is known by hand, cell by cell.

On a 4 x 4 mesh of 1 cm squares: eps_s a different value in each cell (one cell at 0.01, outside
the bed eps_s > 0.05), Theta_t = 2e-4 m^2/s^2 uniform, a simple shear u_s = (g y, 0), g = 5 1/s,
smooth spheres without friction. Then the physical viscous stress is tau_s = mu (G + G^T) (tr G = 0),
mu = chi mu_Lun(eps, g0(eps), Theta) from the numpy path of fem_tfm.closures.kinetic_theory with
chi = eps/(eps + e_d) (dilute_transport_eps = e_d), and with G = g e_x e_y^T, per cell K:
* upwind_viscosity c: mu_up = c h eps rho_s sqrt(u.u + 1e-6), h the cell diagonal; stress mu_up G:
  int_K |mu_up G|^2 = (c h eps rho_s g)^2 int_K (g^2 y^2 + 1e-6), against int_K |tau_s|^2 = 2 mu^2 g^2 |K|;
  its work mu_up g^2 against tau_s:G = mu g^2: int_K = (c h eps rho_s)^2 g^4 int_K (g^2 y^2 + 1e-6)
  against mu^2 g^4 |K|;
* dilute_viscosity nu_d: mu_d = nu_d rho_s eps exp(-eps/0.01), uniform in K: mu_d/(sqrt(2) mu) and mu_d/mu;
* dilute_transport_eps e_d: tau_s(chi) - tau_s(1) = (chi - 1) tau_s(1): e_d/(eps + e_d) in each cell;
* the floor (1e-4) does not act in the bed: 0; grad-div, for this divergence-free mixture (u_g = -u_s,
  divergence-free too): 0 to round-off.
The L2 share is sqrt(sum a_K / sum b_K) over the bed cells, the max the largest cell ratio.
"""
import math
import os

import numpy as np
import pytest

from fem_tfm.case import load_case, particle_properties
from fem_tfm.closures import kinetic_theory as kt
from fem_tfm.closures.frictional import frictional_pressure, frictional_viscosity
from fem_tfm.closures.radial_distribution import get_radial_distribution
from fem_tfm.errors import InputError
from fem_tfm.mesh import case_mesh
from fem_tfm.problem import TwoFluidProblem
from fem_tfm.shares import StabilisationShares

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BED = os.path.join(ROOT, "cases", "fluidised_bed.toml")
#: a small piece of the bed on the Taylor-Hood family (whose stabilisations most tests here weigh;
#: test_the_gradient_jump_share_by_hand switches to the case's hdiv_dg), no stabilisation but the
#: freeboard viscosity, the coefficient floor and the lagged friction unless a test sets one
SMALL = ["mesh.parameters.width=0.04", "mesh.parameters.height=0.04", "mesh.parameters.cell_size=0.01",
         "initial.bed_height=0.02", "discretisation.family=taylor_hood", "stabilisation.gradient_jump=0"]
G_SHEAR, THETA, C_UP, NU_D, E_D = 5.0, 2e-4, 0.1, 1e-3, 0.01


def _problem(overrides):
    case = load_case(BED, overrides=SMALL + overrides)
    return TwoFluidProblem(case, case_mesh(case))


def _cells(pb):
    """(x0, x1, y0, y1) of each owned (rectangular) cell, in the order of the shares' cell arrays."""
    dom = pb.domain
    x = dom.geometry.x
    owned = dom.topology.index_map(2).size_local
    nodes = dom.geometry.dofmaps[0][:owned]
    xs, ys = x[nodes, 0], x[nodes, 1]
    return xs.min(1), xs.max(1), ys.min(1), ys.max(1)


def _eps_of_cells(pb, x0, y0):
    """eps_s in each cell: 0.1 to 0.535 across the mesh (above the frictional 0.5 in three), 0.01 in
    the cell at the origin."""
    eps = 0.1 + 13.0 * x0 + 1.5 * y0
    return np.where((x0 < 1e-9) & (y0 < 1e-9), 0.01, eps)


def _set_state(pb, eps_cells, g=G_SHEAR, g_before=None):
    """The state of the module docstring; ``g_before``: the shear of the state before the last step
    (the lagged friction's), else no step was taken."""
    V = pb.fields["eps_s"].function_space
    owned = pb.domain.topology.index_map(2).size_local
    pb.unknowns["eps_s"].x.array[V.dofmap.list[:owned, 0]] = eps_cells
    pb.unknowns["log_theta_t"].x.array[:] = math.log(THETA)
    pb.unknowns["u_s"].interpolate(lambda p: np.vstack([g * p[1], 0 * p[0]]))
    pb.unknowns["u_g"].interpolate(lambda p: np.vstack([-g * p[1], 0 * p[0]]))
    pb.unknowns["p"].x.array[:] = 0.0
    for level in pb.previous:
        for u, fn in pb.unknowns.items():
            level[u].x.array[:] = fn.x.array
    if g_before is not None:
        pb.previous[1]["u_s"].interpolate(lambda p: np.vstack([g_before * p[1], 0 * p[0]]))
        pb.history.dt_previous = 2e-4
    pb._update_fields()


def _lun_viscosity(case, eps):
    props = particle_properties(case)
    props = kt.ParticleProperties(d=props.d, rho_s=props.rho_s, e_p=props.e_p, beta_p=-1.0, q=props.q)
    g0 = get_radial_distribution(case.closures.radial_distribution)(eps, eps_max=case.particles.eps_max)
    return kt.shear_viscosity(props, eps, g0, THETA * np.ones_like(eps), 0.0 * eps)


def _shares_by_hand(a, b, bed):
    """(l2 over the bed, max over bed cells, cell ratios) of cell numbers a_K, b_K."""
    ratio = np.where(bed, np.sqrt(a / b), 0.0)
    return math.sqrt(a[bed].sum() / b[bed].sum()), ratio[bed].max(), ratio


def test_shares_of_the_artificial_viscosities_and_the_transport_scale_by_hand():
    pb = _problem(["closures.frictional=none", f"stabilisation.upwind_viscosity={C_UP}",
                   f"stabilisation.dilute_viscosity={NU_D}", f"stabilisation.dilute_transport_eps={E_D}",
                   "stabilisation.grad_div=0.5"])
    x0, x1, y0, y1 = _cells(pb)
    eps = _eps_of_cells(pb, x0, y0)
    _set_state(pb, eps)
    shares = StabilisationShares(pb)
    got, cells = shares(), shares.cell_ratios()
    assert set(got) == {"upwind_viscosity", "dilute_viscosity", "grad_div", "eps_coefficient_floor",
                        "dilute_transport_eps"}

    g, rho = G_SHEAR, pb.case.particles.rho_s
    area, h = (x1 - x0) * (y1 - y0), np.hypot(x1 - x0, y1 - y0)
    chi = eps / (eps + E_D)
    mu1 = _lun_viscosity(pb.case, eps)
    mu = chi * mu1
    int_u2 = g * g * (x1 - x0) * (y1 ** 3 - y0 ** 3) / 3 + 1e-6 * area        # int_K (u.u + 1e-6)
    bed = eps > 0.05
    assert bed.sum() == bed.size - 1
    mu_d = NU_D * rho * eps * np.exp(-eps / 0.01)
    expected = {
        ("upwind_viscosity", "solids_stress"): ((C_UP * h * eps * rho * g) ** 2 * int_u2, 2 * mu ** 2 * g ** 2 * area),
        ("upwind_viscosity", "theta_t_source"): ((C_UP * h * eps * rho) ** 2 * g ** 4 * int_u2,
                                                 mu ** 2 * g ** 4 * area),
        ("dilute_viscosity", "solids_stress"): ((mu_d * g) ** 2 * area, 2 * mu ** 2 * g ** 2 * area),
        ("dilute_viscosity", "theta_t_source"): ((mu_d * g * g) ** 2 * area, (mu * g * g) ** 2 * area),
        ("dilute_transport_eps", "solids_stress"): (((1 - chi) * mu1) ** 2 * area, mu1 ** 2 * area),
        ("dilute_transport_eps", "theta_t_source"): (((1 - chi) * mu1) ** 2 * area, mu1 ** 2 * area),
    }
    for (name, part), (a, b) in expected.items():
        l2, peak, ratio = _shares_by_hand(a, b, bed)
        np.testing.assert_allclose(cells[name, part], ratio, rtol=1e-10, err_msg=f"{name} {part}")
        assert got[name][part]["l2"] == pytest.approx(l2, rel=1e-10), (name, part)
        assert got[name][part]["max"] == pytest.approx(peak, rel=1e-10), (name, part)
        k = int(np.argmax(ratio))
        assert got[name][part]["at"] == pytest.approx([(x0[k] + x1[k]) / 2, (y0[k] + y1[k]) / 2])
    # the cell outside the bed, where the freeboard's viscosity is the largest, does not count
    outside = ~bed
    assert mu_d[outside] / mu[outside] > 10 * got["dilute_viscosity"]["theta_t_source"]["max"]
    assert got["eps_coefficient_floor"] == {p: {"l2": 0.0, "max": 0.0, "at": None}
                                            for p in ("solids_stress", "theta_t_source")}
    # grad-div is consistent: zero (to round-off) for a divergence-free mixture (eps_s uniform in
    # each cell, div u_s = div u_g = 0)
    assert set(got["grad_div"]) == {"solids_stress", "gas_stress"}
    assert all(s["l2"] < 1e-10 and s["max"] < 1e-10 for s in got["grad_div"].values()), got["grad_div"]
    # ... and the ratio of the upwind viscosity's work is sqrt(2) times that of its stress, cell by cell
    np.testing.assert_allclose(cells["upwind_viscosity", "theta_t_source"],
                               math.sqrt(2) * cells["upwind_viscosity", "solids_stress"], rtol=1e-10)


@pytest.mark.parametrize("heating", [False, True])
def test_the_lagged_friction_share_is_that_of_the_strain_rate_before_the_step(heating):
    """Friction on (eps_s > 0.5 in part of the mesh): the lagged viscosity mu_f(I2D of the state
    before the last step, shear g_b) against the current one, relative to the stress without lag:
    |mu_f(g_b) - mu_f(g)| / (mu_Lun + mu_f(g)) in each bed cell, I2D = g^2/4 for a simple shear.
    The same share of the Theta_t source with frictional heating; none without it (the case's
    default: only the kinetic-theory stress works on Theta_t, so the lag changes no source).
    At an initial state (no step yet) the lag is the state itself: share 0."""
    pb = _problem(["stabilisation.upwind_viscosity=0", "stabilisation.dilute_viscosity=0",
                   "stabilisation.lagged_friction=true", f"closures.frictional_heating={str(heating).lower()}"])
    x0, x1, y0, y1 = _cells(pb)
    eps = _eps_of_cells(pb, x0, y0)
    _set_state(pb, eps)
    shares = StabilisationShares(pb)
    assert shares()["lagged_friction"]["solids_stress"]["max"] == 0.0
    g, g_b = G_SHEAR, 2.0
    _set_state(pb, eps, g=g, g_before=g_b)
    jj = pb.case.closures.johnson_jackson
    p_f = frictional_pressure(eps, jj.fr, jj.n, jj.p, jj.eps_min, pb.case.particles.eps_max, jj.delta)
    mu_f = [frictional_viscosity(p_f, s * s / 4, jj.phi, jj.rate_floor) for s in (g_b, g)]
    bed = eps > 0.05
    expected = np.where(bed, np.abs(mu_f[0] - mu_f[1]) / (_lun_viscosity(pb.case, eps) + mu_f[1]), 0.0)
    assert (expected > 0.1).any() and (expected[bed] == 0).any()     # friction in part of the bed only
    cells = shares.cell_ratios()
    np.testing.assert_allclose(cells["lagged_friction", "solids_stress"], expected, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(cells["lagged_friction", "theta_t_source"], expected if heating else 0 * expected,
                               rtol=1e-10, atol=1e-14)
    assert shares()["lagged_friction"]["solids_stress"]["max"] == pytest.approx(expected.max(), rel=1e-10)


def test_a_stabilisation_that_is_off_has_no_share_and_one_at_rest_has_zero():
    pb = _problem(["stabilisation.upwind_viscosity=0", "stabilisation.dilute_viscosity=0",
                   "stabilisation.lagged_friction=false"])
    x0, _, y0, _ = _cells(pb)
    _set_state(pb, _eps_of_cells(pb, x0, y0))
    assert set(StabilisationShares(pb)()) == {"eps_coefficient_floor"}
    pb = _problem([f"stabilisation.upwind_viscosity={C_UP}"])      # with the bed at rest
    _set_state(pb, _eps_of_cells(pb, x0, y0), g=0.0)
    got = StabilisationShares(pb)()
    assert got["upwind_viscosity"]["solids_stress"] == {"l2": 0.0, "max": 0.0, "at": None}


def test_a_case_with_the_old_discretisation_keys_is_refused_naming_the_new_place(tmp_path):
    old = tmp_path / "old.toml"     # the case as it was: Taylor-Hood, its stabilisation under [discretisation]
    text = open(BED).read()
    start, end = text.index("[discretisation]"), text.index("[stabilisation]")
    text = text[:start] + text[end:].replace("gradient_jump = 1.0", "")
    old.write_text(text.replace("[stabilisation]", '[discretisation]\nfamily = "taylor_hood"\nupwind_viscosity = 0.1'))
    with pytest.raises(InputError) as err:
        load_case(str(old), check_files=False)
    assert err.value.key == "discretisation.upwind_viscosity" and err.value.value == 0.1
    assert "stabilisation.upwind_viscosity instead: the key moved to [stabilisation]" in str(err.value)


@pytest.mark.parametrize("key", ["upwind_viscosity", "dilute_viscosity", "grad_div", "dilute_transport_eps",
                                 "lagged_friction"])
def test_each_moved_key_given_as_an_override_is_refused(key):
    with pytest.raises(InputError, match=rf"invalid discretisation\.{key} = 0: allowed stabilisation\.{key} instead"):
        load_case(BED, overrides=[f"discretisation.{key}=0"], check_files=False)


@pytest.mark.parametrize("component,eps_d", [("full", 0.0), ("normal", 0.0), ("full", 0.02), ("normal", 0.02)])
def test_the_gradient_jump_share_by_hand(component, eps_d):
    """The facet share of stabilisation.gradient_jump = gamma (H(div)/DG): eps_s = 0.3 everywhere
    and u_s = (g x^2 + c y^2, g y^2). Its BDM_1 interpolant on the square cells of side h is the P1
    field whose normal components on the facets are the L2 projections of the exact ones onto P1:
    in the cell centred at (x_c, y_c), u_x = a + 2 g x_c x + 2 c y_c y, u_y = b + 2 g y_c y (on a
    vertical facet c y^2 projects to c(y_c^2 + h^2/12 + 2 y_c t), t = y - y_c). So on a horizontal interior facet at y_F: [du_y/dy] = 2 g h,
    [du_x/dy] = 2 c h, u.n = g y_F^2; on a vertical one at x_F: [du_x/dx] = 2 g h, no other jump,
    u.n = A + B t with A = g x_F^2 + c(y_c^2 + h^2/12), B = 2 c y_c, whose square integrates to
    h A^2 + B^2 h^3/12. The facet stress gamma chi h {eps rho}|u.n| J: J the full jump
    (|J|^2 = 4 h^2 (g^2 + c^2) on horizontal facets) or only [d(u.n)/dn] (4 g^2 h^2 on both),
    chi = eps_d/(eps_d + eps) with gradient_jump_dilute_eps = eps_d, else 1. Each cell gets half of
    int_F |S_F|^2 over each of its interior facets: its artificial number, cell by cell."""
    gamma, g, c, eps = 0.7, 2.0, 3.0, 0.3
    pb = _problem(["closures.frictional=none", "discretisation.family=hdiv_dg", "stabilisation.upwind_viscosity=0",
                   "stabilisation.dilute_viscosity=0", f"stabilisation.gradient_jump={gamma}",
                   f"stabilisation.gradient_jump_component={component}",
                   f"stabilisation.gradient_jump_dilute_eps={eps_d}"])
    x0, x1, y0, y1 = _cells(pb)
    _set_state(pb, np.full(x0.shape, eps))
    pb.unknowns["u_s"].interpolate(lambda p: np.vstack([g * p[0] ** 2 + c * p[1] ** 2, g * p[1] ** 2]))
    for level in pb.previous:
        level["u_s"].x.array[:] = pb.unknowns["u_s"].x.array
    pb._update_fields()
    shares = StabilisationShares(pb)
    (i, j), = [(i, j) for name, part, i, j in shares.pairs if name == "gradient_jump"]
    numbers = shares.cell_numbers()
    h, W, H = 0.01, 0.04, 0.04
    rho = pb.case.particles.rho_s
    chi = eps_d / (eps_d + eps) if eps_d else 1.0
    coefficient = (gamma * chi * h * eps * rho) ** 2
    shear = c ** 2 if component == "full" else 0.0
    yc = 0.5 * (y0 + y1)

    def horizontal(y_f):           # 1/2 int_F |S_F|^2 of an interior facet at y_F
        return 0.5 * coefficient * 4 * h ** 2 * (g ** 2 + shear) * h * (g * y_f ** 2) ** 2

    def vertical(x_f):
        a, b = g * x_f ** 2 + c * (yc ** 2 + h ** 2 / 12), 2 * c * yc
        return 0.5 * coefficient * 4 * g ** 2 * h ** 2 * (h * a ** 2 + b ** 2 * h ** 3 / 12)

    tol = 1e-9
    expected = sum(np.where(inner, facet(at), 0.0) for facet, at, inner in
                   ((horizontal, y0, y0 > tol), (horizontal, y1, y1 < H - tol),
                    (vertical, x0, x0 > tol), (vertical, x1, x1 < W - tol)))
    np.testing.assert_allclose(numbers[:, i], expected, rtol=1e-8)
    assert np.all(numbers[:, j] > 0)
    got = shares()["gradient_jump"]["solids_stress"]
    assert got["l2"] == pytest.approx(math.sqrt(expected.sum() / numbers[:, j].sum()), rel=1e-10)
