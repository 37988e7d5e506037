"""The assembled two-fluid problem on the fluidised-bed case (coarse): the gas volume entering at
the distributor is the superficial velocity, and it leaves through the outlet (mixture volume)."""
import os

import fem_tfm  # noqa: F401  (dolfinx_solver before dolfinx)
import ufl
from dolfinx import fem

from fem_tfm.case import load_case
from fem_tfm.mesh import case_mesh
from fem_tfm.problem import TwoFluidProblem

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COARSE = ["mesh.parameters.cell_size=0.025", "mesh.parameters.height=0.5", "initial.bed_height=0.25"]


def test_superficial_velocity_enters_and_leaves():
    case = load_case(os.path.join(ROOT, "cases", "fluidised_bed.toml"), overrides=COARSE)
    tagged = case_mesh(case)
    pb = TwoFluidProblem(case, tagged)
    pb.step(2e-4)
    f, n = pb.fields, pb.n
    flux = (1 - f["eps_s"]) * f["u_g"] + f["eps_s"] * f["u_s"]
    width = case.mesh.parameters.width
    out = fem.assemble_scalar(fem.form(ufl.dot(flux, n) * pb.ds(tagged.facet_tag("outlet"))))
    assert abs(out / width - case.inlet.superficial_velocity) < 1e-6 * case.inlet.superficial_velocity


def test_case_friction_adds_pressure_and_schaeffer_viscosity():
    """closures.frictional = johnson_jackson adds p_f to p_s and p_f sin(phi)/(2 sqrt(I2D + floor^2))
    to mu_t; in simple shear u = (G y, 0), I2D = G^2/4 (docs/bulk-closures.md)."""
    import math

    import numpy as np
    from ufl_eval import DOMAIN, CompiledClosure

    from fem_tfm.closures import kinetic_theory as kt
    from fem_tfm.closures.frictional import frictional_pressure
    from fem_tfm.problem import closures_of

    case = load_case(os.path.join(ROOT, "cases", "fluidised_bed.toml"), overrides=COARSE)
    cl = closures_of(case)
    x = ufl.SpatialCoordinate(DOMAIN)

    def coefficients(eps, theta, shear_rate):
        c = cl.solids({"eps_s": eps, "theta_t": theta, "u_s": ufl.as_vector([shear_rate * x[1], 0 * x[0]])})
        return [c.p_s, c.mu_t]

    comp = CompiledClosure(coefficients, 3)
    jj, eps_max = case.closures.johnson_jackson, case.particles.eps_max
    for eps, theta, G in ((0.58, 1e-4, 3.0), (0.45, 1e-3, 10.0)):
        (p_s, mu_t), _ = comp([eps, theta, G])
        g0 = cl.g0(np.float64(eps))
        p_f = frictional_pressure(np.float64(eps), jj.fr, jj.n, jj.p, jj.eps_min, eps_max, jj.delta)
        mu_f = p_f * math.sin(math.radians(jj.phi)) / (2 * math.sqrt(G * G / 4 + jj.rate_floor ** 2))
        props = cl.particles
        np.testing.assert_allclose(p_s, kt.solids_pressure(props, eps, g0, theta) + p_f, rtol=1e-12)
        np.testing.assert_allclose(mu_t, kt.shear_viscosity(props, eps, g0, theta) + mu_f, rtol=1e-12)
        assert (p_f > 0) == (eps > jj.eps_min)


def test_dilute_transport_scaling_multiplies_only_the_transport_coefficients():
    """stabilisation.dilute_transport_eps = e_d: mu_t, mu_r, zeta, kappa_t, kappa_r times
    eps/(eps + e_d); p_s and the dissipation unchanged (numpy state, rough spheres, no friction)."""
    import numpy as np

    from fem_tfm.problem import closures_of

    base = os.path.join(ROOT, "tests", "cases", "closed_box.toml")
    plain = closures_of(load_case(base, ["closures.frictional=none"]))
    scaled = closures_of(load_case(base, ["closures.frictional=none", "stabilisation.dilute_transport_eps=0.01"]))
    eps = np.array([1e-4, 1e-2, 0.3])
    state = {"eps_s": eps, "theta_t": np.full(3, 1e-3), "theta_r": np.full(3, 5e-4)}
    a, b = plain.solids(state), scaled.solids(state)
    chi = eps / (eps + 0.01)
    for k in ("mu_t", "mu_r", "zeta", "kappa_t", "kappa_r"):
        np.testing.assert_allclose(getattr(b, k), chi * getattr(a, k), rtol=1e-14, err_msg=k)
    for k in ("p_s", "gamma_t", "gamma_r"):
        np.testing.assert_allclose(getattr(b, k), getattr(a, k), rtol=1e-14, err_msg=k)


def test_grad_div_term_reduces_the_pointwise_mixture_divergence():
    """stabilisation.grad_div > 0 penalises div(eps_g u_g + eps_s u_s), which the weak P1-tested
    mixture constraint leaves free inside cells: after the same 5 steps its L2 norm is smaller."""
    import math

    norms = {}
    for c in (0.0, 1.0):
        taylor_hood = ["discretisation.family=taylor_hood", "stabilisation.gradient_jump=0"]   # grad-div's family
        case = load_case(os.path.join(ROOT, "cases", "fluidised_bed.toml"),
                         overrides=COARSE + taylor_hood + [f"stabilisation.grad_div={c}"])
        pb = TwoFluidProblem(case, case_mesh(case))
        for _ in range(5):
            pb.step(2e-4)
            pb.store(2e-4)
        f = pb.fields
        mix = ufl.div((1 - f["eps_s"]) * f["u_g"] + f["eps_s"] * f["u_s"])
        norms[c] = math.sqrt(fem.assemble_scalar(fem.form(mix * mix * ufl.dx)))
    assert norms[1.0] < 0.95 * norms[0.0], norms     # measured 1.61 against 1.75


def test_lagged_friction_takes_the_strain_rate_of_the_previous_step():
    """stabilisation.lagged_friction: Schaeffer's viscosity sees the strain rate of
    ``u_s_friction`` (the previous step's u_s), the frictional pressure and everything else the
    current state. At a state equal to the previous one the residual is unchanged; the Jacobian
    loses the viscosity's derivative."""
    import math

    import numpy as np
    from dolfinx.fem.petsc import assign
    from ufl_eval import DOMAIN, CompiledClosure

    from fem_tfm.problem import closures_of

    case = load_case(os.path.join(ROOT, "cases", "fluidised_bed.toml"), overrides=COARSE)
    cl, jj = closures_of(case), case.closures.johnson_jackson
    x = ufl.SpatialCoordinate(DOMAIN)

    def mu_t(eps, theta, now, before):
        shear = lambda G: ufl.as_vector([G * x[1], 0 * x[0]])  # noqa: E731
        return [cl.solids({"eps_s": eps, "theta_t": theta, "u_s": shear(now), "u_s_friction": shear(before)}).mu_t,
                cl.solids({"eps_s": eps, "theta_t": theta, "u_s": shear(before)}).mu_t]

    (lagged, implicit_before), _ = CompiledClosure(mu_t, 4)([0.58, 1e-4, 3.0, 10.0])
    assert lagged > 0 and math.isclose(lagged, implicit_before, rel_tol=1e-14)

    problems = {}
    for lag in (False, True):
        c = load_case(os.path.join(ROOT, "cases", "fluidised_bed.toml"),
                      overrides=COARSE + [f"stabilisation.lagged_friction={str(lag).lower()}"])
        problems[lag] = TwoFluidProblem(c, case_mesh(c))
    a, b = problems[False], problems[True]
    for _ in range(3):                       # a moving, sheared state
        a.step(2e-4)
        a.store(2e-4)
    for u, fn in a.unknowns.items():
        b.unknowns[u].x.array[:] = fn.x.array
        b.previous[0][u].x.array[:] = fn.x.array
    a.store(2e-4)                            # previous = current for both
    out = {}
    for lag, pb in problems.items():
        pb.dt.value = 2e-4
        assign(list(pb.unknowns.values()), pb.problem.x)
        pb.problem.solver.computeFunction(pb.problem.x, pb.problem.b)
        pb.problem.solver.computeJacobian(pb.problem.x, pb.problem.A, pb.problem.A)
        out[lag] = (pb.problem.b.array.copy(), pb.problem.A.norm())
    np.testing.assert_allclose(out[True][0], out[False][0], rtol=1e-12, atol=1e-12 * np.abs(out[False][0]).max())
    assert abs(out[True][1] - out[False][1]) > 1e-9 * out[False][1]
