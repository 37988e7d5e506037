"""Each stabilisation term of the residual (fem_tfm/twofluid_terms.py, the [stabilisation] keys of
docs/case-files.md), one by one: at the same non-trivial state, the residual of a case with the term
on minus the residual with it off equals the term's formula, written here from docs/case-files.md
and assembled independently (to round-off); the balance laws the term does not enter are bitwise
unchanged. (lagged_friction: tests/test_problem.py.)

The formulas, with h the cell diameter, |u| = sqrt(u.u + r^2) a norm regularised at r
(docs/case-files.md) and eps the solids fraction (>= 1e-4 in coefficients; above it here):
* grad_div c:  + c h div(eps_g u_g + eps u_s) (rho_g |u_g| div(v_g) + eps rho_s |u_s| div(v_s)), r = 1e-2 m/s
* upwind_viscosity c:  mu = c h |u_s| eps rho_s (r = 1e-3 m/s), + mu grad(u_s):grad(v_s) in the solids
  momentum and its work - mu grad(u_s):grad(u_s) w_t in the Theta_t balance
* dilute_viscosity nu_d:  mu = nu_d rho_s eps exp(-eps/0.01), the same two terms
* gradient_jump gamma (discretisation.family = hdiv_dg):  + gamma h_F^2 {eps rho_s}|u_s.n| [grad u_s] :
  [grad v_s] on interior facets, h_F = {cell area}/(facet length), n = n('+'); with
  gradient_jump_component = normal only n.[grad u_s]n n.[grad v_s]n, and with
  gradient_jump_dilute_eps e_d the coefficient times e_d/(e_d + {eps}) (gradient_jump_dilute_of = min:
  the smaller of the two cells' eps instead of {eps})
* dilute_transport_eps e_d:  the kinetic-theory mu_t, mu_r, zeta, kappa_t, kappa_r times
  chi = eps/(eps + e_d): the difference is (chi - 1) times their stress, stress work and conduction
  terms (the frictional viscosity and the pressures unchanged).
"""
import math
import os

import numpy as np
import pytest
import ufl
from dolfinx import fem, la

from fem_tfm.case import load_case, particle_properties
from fem_tfm.closures import kinetic_theory as kt
from fem_tfm.closures.radial_distribution import get_radial_distribution
from fem_tfm.mesh import case_mesh
from fem_tfm.discretisation import QUADRATURE
from fem_tfm.problem import TwoFluidProblem

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BED = os.path.join(ROOT, "cases", "fluidised_bed.toml")
BOX = os.path.join(ROOT, "tests", "cases", "closed_box.toml")
COARSE = ["mesh.parameters.cell_size=0.025", "mesh.parameters.height=0.5", "initial.bed_height=0.25"]
#: the bed with every stabilisation term off but the one under test, on the Taylor-Hood family (the
#: terms of either family; test_gradient_jump switches to hdiv_dg, the case's)
BED_OFF = COARSE + ["discretisation.family=taylor_hood", "stabilisation.upwind_viscosity=0",
                    "stabilisation.dilute_viscosity=0", "stabilisation.gradient_jump=0"]


def _state(pb):
    """A smooth state with a dense bed (eps ~ 0.55) under a dilute freeboard (eps ~ 0.005, where
    exp(-eps/0.01) is O(1)), sheared, rotating and diverging velocities and varying temperatures;
    the same for the previous time levels."""
    x = pb.domain.geometry.x
    W, H = x[:, 0].max(), x[:, 1].max()
    s = lambda q: np.sin(math.pi * q)  # noqa: E731
    c = lambda q: np.cos(math.pi * q)  # noqa: E731
    values = {
        "eps_s": lambda X, Y: 0.005 + 0.545 / (1 + np.exp((Y - 0.5) / 0.05)) * (1 + 0.05 * c(2 * X)),
        "u_s": lambda X, Y: np.vstack([0.1 * s(X) * c(Y) + 0.02 * Y, 0.2 * s(X) * s(Y)]),
        "u_g": lambda X, Y: np.vstack([0.05 * s(2 * X) * s(Y), 0.25 + 0.1 * c(X) * s(Y)]),
        "p": lambda X, Y: 2000.0 * (1 - Y) + 50.0 * c(X),
        "theta_t": lambda X, Y: 1e-4 * (1 + 0.5 * s(X) * c(Y)),
        "theta_r": lambda X, Y: 5e-5 * (1 + 0.3 * c(X + Y)),
    }
    for k, u in pb.unknown_of.items():
        fn = pb.unknowns[u]
        f = values[k]
        fn.interpolate(lambda p: np.log(f(p[0] / W, p[1] / H)) if u != k else f(p[0] / W, p[1] / H))
        fn.x.scatter_forward()
        for level in pb.previous:
            level[u].x.array[:] = fn.x.array
    pb.dt.value = 2e-4


def _vector(form):
    b = fem.assemble_vector(form)
    b.scatter_reverse(la.InsertMode.add)
    return b.array[:b.index_map.size_local * b.block_size].copy()


def _residual(pb):
    """{field: its balance law's residual vector} as the solver assembles it (no boundary rows)."""
    _state(pb)
    return {k: _vector(F) for k, F in zip(pb.unknown_of, pb.problem.F)}


def _problems(case_file, off, on):
    """The problem of the case with the overrides ``off`` and of ``off + on``, on one mesh."""
    cases = [load_case(case_file, overrides=o) for o in (off, off + on)]
    tagged = case_mesh(cases[0])
    return [TwoFluidProblem(c, tagged) for c in cases]


def _assert_difference(pb_off, pb_on, formula):
    """R(on) - R(off) = the formula's vector in the balance laws it has, 0 (bitwise) in the others."""
    r_off, r_on = _residual(pb_off), _residual(pb_on)
    expected = {k: _vector(fem.form(term)) for k, term in formula(pb_on).items()}
    for k in r_on:
        if k not in expected:
            assert np.array_equal(r_on[k], r_off[k]), k
            continue
        scale = max(np.abs(r_on[k]).max(), np.abs(r_off[k]).max())
        assert np.abs(expected[k]).max() > 1e-6 * scale, f"{k}: the term is too small to be seen"
        np.testing.assert_allclose(r_on[k] - r_off[k], expected[k], rtol=0, atol=1e-12 * scale, err_msg=k)
        # and the term really is in the residual: without it, the two differ
        assert np.abs(r_on[k] - r_off[k]).max() > 1e3 * 1e-12 * scale, k


def _physical(pb):
    """The fields as the residual sees them: Theta = exp(s) at every quadrature point."""
    return {k: (ufl.exp(pb.unknowns[u]) if u != k else pb.unknowns[u]) for k, u in pb.unknown_of.items()}


def _tests(pb):
    return {k: ufl.TestFunction(pb.unknowns[u].function_space) for k, u in pb.unknown_of.items()}


def _norm(u, r):
    return ufl.sqrt(ufl.dot(u, u) + r * r)


def _viscosity_terms(pb, mu):
    f, v, dx = _physical(pb), _tests(pb), ufl.dx(domain=pb.domain, metadata={"quadrature_degree": QUADRATURE})
    G = ufl.grad(f["u_s"])
    return {"u_s": mu * ufl.inner(G, ufl.grad(v["u_s"])) * dx, "theta_t": -mu * ufl.inner(G, G) * v["theta_t"] * dx}


def test_grad_div():
    c = 0.7
    off, on = _problems(BED, BED_OFF, [f"stabilisation.grad_div={c}"])

    def formula(pb):
        f, v = _physical(pb), _tests(pb)
        dx = ufl.dx(domain=pb.domain, metadata={"quadrature_degree": QUADRATURE})
        h, eps, case = ufl.CellDiameter(pb.domain), f["eps_s"], pb.case
        mix = ufl.div((1 - eps) * f["u_g"] + eps * f["u_s"])
        return {"u_g": c * h * mix * case.gas.rho_g * _norm(f["u_g"], 1e-2) * ufl.div(v["u_g"]) * dx,
                "u_s": c * h * mix * eps * case.particles.rho_s * _norm(f["u_s"], 1e-2) * ufl.div(v["u_s"]) * dx}

    _assert_difference(off, on, formula)


def test_upwind_viscosity():
    c = 0.1
    off, on = _problems(BED, BED_OFF, [f"stabilisation.upwind_viscosity={c}"])

    def formula(pb):
        f = _physical(pb)
        mu = c * ufl.CellDiameter(pb.domain) * _norm(f["u_s"], 1e-3) * f["eps_s"] * pb.case.particles.rho_s
        return _viscosity_terms(pb, mu)

    _assert_difference(off, on, formula)


def test_dilute_viscosity():
    nu = 1e-3
    off, on = _problems(BED, BED_OFF, [f"stabilisation.dilute_viscosity={nu}"])

    def formula(pb):
        eps = _physical(pb)["eps_s"]
        return _viscosity_terms(pb, nu * pb.case.particles.rho_s * eps * ufl.exp(-eps / 0.01))

    _assert_difference(off, on, formula)


@pytest.mark.parametrize("component,e_d,of", [("full", 0.0, "mean"), ("normal", 0.0, "mean"),
                                              ("normal", 0.05, "mean"), ("full", 0.05, "min")])
def test_gradient_jump(component, e_d, of):
    gamma = 0.8
    hdiv = ["discretisation.family=hdiv_dg"]
    off, on = _problems(BED, BED_OFF + hdiv, [f"stabilisation.gradient_jump={gamma}",
                                              f"stabilisation.gradient_jump_component={component}",
                                              f"stabilisation.gradient_jump_dilute_eps={e_d}",
                                              f"stabilisation.gradient_jump_dilute_of={of}"])

    def formula(pb):
        f, v = _physical(pb), _tests(pb)
        dS = ufl.dS(domain=pb.domain, metadata={"quadrature_degree": pb.family.quadrature})
        n = ufl.FacetNormal(pb.domain)("+")
        Q = fem.functionspace(pb.domain, ("DG", 0))
        area = fem.Function(Q)                                   # the cell areas, assembled
        area.x.array[:] = fem.assemble_vector(fem.form(ufl.TestFunction(Q) * ufl.dx)).array
        area.x.scatter_forward()
        length = abs(ufl.geometry.FacetJacobianDeterminant(pb.domain))("+")   # reference facet [0, 1]
        h = ufl.avg(area) / length
        flux = ufl.avg(f["eps_s"] * pb.case.particles.rho_s) * ufl.dot(f["u_s"]("+"), n)
        eps = f["eps_s"]
        facet_eps = ufl.avg(eps) if of == "mean" else ufl.conditional(ufl.lt(eps("+"), eps("-")), eps("+"), eps("-"))
        chi = e_d / (e_d + facet_eps) if e_d else 1.0
        Ju, Jv = ufl.jump(ufl.grad(f["u_s"])), ufl.jump(ufl.grad(v["u_s"]))
        if component == "normal":
            penalty = ufl.dot(ufl.dot(Ju, n), n) * ufl.dot(ufl.dot(Jv, n), n)
        else:
            penalty = ufl.inner(Ju, Jv)
        return {"u_s": gamma * chi * h * h * abs(flux) * penalty * dS}

    _assert_difference(off, on, formula)


@pytest.mark.parametrize("case_file,off", [(BOX, ["stabilisation.dilute_viscosity=0"]), (BED, BED_OFF)],
                         ids=["rough_box", "smooth_bed_with_friction"])
def test_dilute_transport_eps(case_file, off):
    e_d = 0.01
    pb_off, pb_on = _problems(case_file, off, [f"stabilisation.dilute_transport_eps={e_d}"])

    def formula(pb):
        f, v = _physical(pb), _tests(pb)
        dx = ufl.dx(domain=pb.domain, metadata={"quadrature_degree": QUADRATURE})
        case = pb.case
        props = particle_properties(case)
        if case.closures.kinetic_theory == "smooth":
            props = kt.ParticleProperties(d=props.d, rho_s=props.rho_s, e_p=props.e_p, beta_p=-1.0, q=props.q)
        eps, th_t = f["eps_s"], f["theta_t"]
        g0 = get_radial_distribution(case.closures.radial_distribution)(eps, eps_max=case.particles.eps_max)
        args = (props, eps, g0, th_t, f.get("theta_r", 0.0))
        mu_t, mu_r, zeta = kt.shear_viscosity(*args), kt.rotational_viscosity(*args), kt.bulk_viscosity(*args)
        less = eps / (eps + e_d) - 1                      # chi - 1
        G = ufl.grad(f["u_s"])
        tau = (zeta - 2 / 3 * mu_t) * ufl.tr(G) * ufl.Identity(2) + mu_t * (G + G.T) + mu_r * (G - G.T)
        out = {"u_s": less * ufl.inner(tau, ufl.grad(v["u_s"])) * dx,
               "theta_t": less * (kt.conductivity_translational(*args) * ufl.dot(ufl.grad(th_t), ufl.grad(v["theta_t"]))
                                  - ufl.inner(tau, G) * v["theta_t"]) * dx}
        if "theta_r" in f:
            out["theta_r"] = less * kt.conductivity_rotational(*args) * ufl.dot(ufl.grad(f["theta_r"]),
                                                                              ufl.grad(v["theta_r"])) * dx
        return out

    _assert_difference(pb_off, pb_on, formula)
