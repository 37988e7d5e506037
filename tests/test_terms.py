"""The term registry (fem_tfm.terms, fem_tfm.twofluid_terms): terms declare what they need and are
refused where it is missing; the case's stabilisations are labelled terms or named coefficient
modifiers; the manufactured-solution studies assemble the production terms, so a wrong sign in one
changes an MMS rate."""
import math
import os

import pytest
import ufl
from mpi4py import MPI

from fem_tfm.case import load_case
from fem_tfm.discretisation import TaylorHood
from fem_tfm.mesh import case_mesh
from fem_tfm.problem import TwoFluidProblem
from fem_tfm.terms import Equations, Term, TermContext, TermError
from fem_tfm.twofluid_terms import stabilisations, two_fluid_equations

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BED = os.path.join(ROOT, "cases", "fluidised_bed.toml")
COARSE = ["mesh.parameters.cell_size=0.025", "mesh.parameters.height=0.5", "initial.bed_height=0.25"]
#: the bed on the Taylor-Hood family with its upwind viscosity (the case's family is hdiv_dg)
TAYLOR_HOOD = ["discretisation.family=taylor_hood", "stabilisation.gradient_jump=0", "stabilisation.upwind_viscosity=0.1"]


def test_a_term_is_refused_where_its_field_or_coefficient_is_missing():
    t = Term("drag_like", "u_s", "physical", ("u_s", "u_g"), coefficients=("dt",), form=lambda c: 0)
    ctx = TermContext({"u_s": 1.0}, {"u_s": 1.0})
    with pytest.raises(TermError, match=r"'drag_like' \(physical, u_s equation\) needs field u_g, coefficient dt"):
        Equations([t]).residual(ctx)
    assert Equations([t]).residual(TermContext({"u_s": 1.0, "u_g": 2.0}, {"u_s": 1.0}, dt=0.1)) == 0
    with pytest.raises(TermError, match="kind 'artificial' is not one of"):
        Term("x", "u_s", "artificial")
    with pytest.raises(TermError, match="registered twice"):
        Equations([t, t])


def test_the_time_terms_of_a_run_need_the_history_a_steady_study_lacks():
    """A run's registry at a context without BDF history (as an MMS study has): its physical terms
    assemble, its time terms are refused naming what they lack."""
    case = load_case(BED, overrides=COARSE)
    tagged = case_mesh(case)
    eqs = two_fluid_equations(case, tagged, ["eps_s", "u_s", "theta_t", "u_g", "p"])
    fam = TaylorHood(tagged.mesh, tagged.facet_tags)
    spaces = {k: fam.space(k) for k in ("eps_s", "u_s", "theta_t", "u_g", "p")}
    f = {k: ufl.Coefficient(V) for k, V in spaces.items()}
    v = {k: ufl.TestFunction(V) for k, V in spaces.items()}
    from fem_tfm.problem import closures_of

    ctx = TermContext(f, v, fc=f, closures=closures_of(case), family=fam)
    assert not eqs.residual(ctx, kinds=("physical",)).empty()
    with pytest.raises(TermError, match=r"'continuity.time' \(time, eps_s equation\) needs coefficient old, "
                                        r"coefficient dt"):
        eqs.residual(ctx, kinds=("time",))


def test_the_stabilisations_are_labelled():
    """The Taylor-Hood bed's artificial viscosities (dilute and upwind, each with its work in
    Theta_t) and, when on, grad-div are terms of kind stabilisation; the floor and the lagged
    friction are named coefficient modifiers; with every key off only the floor remains. The
    case's own family (hdiv_dg) has the gradient jump instead of the upwind viscosity."""
    own = load_case(BED, overrides=COARSE)
    hdiv = TwoFluidProblem(own, case_mesh(own))
    assert {(n, e) for n, k, e in hdiv.equations.describe() if k == "stabilisation"} == {
        ("dilute_viscosity", "u_s"), ("dilute_viscosity.work", "theta_t"), ("gradient_jump.u_s", "u_s")}
    case = load_case(BED, overrides=COARSE + TAYLOR_HOOD + ["stabilisation.grad_div=0.5"])
    pb = TwoFluidProblem(case, case_mesh(case))
    stab = {(n, e) for n, k, e in pb.equations.describe() if k == "stabilisation"}
    assert stab == {("dilute_viscosity", "u_s"), ("dilute_viscosity.work", "theta_t"), ("upwind_viscosity", "u_s"),
                    ("upwind_viscosity.work", "theta_t"), ("grad_div.u_g", "u_g"), ("grad_div.u_s", "u_s")}
    assert stabilisations(case, pb.equations)[-2:] == ["eps_coefficient_floor", "lagged_friction"]
    kinds = {k for _, k, _ in pb.equations.describe()}
    assert kinds == {"physical", "time", "boundary", "stabilisation"}
    off = load_case(BED, overrides=COARSE + TAYLOR_HOOD + ["stabilisation.upwind_viscosity=0",
                                                           "stabilisation.dilute_viscosity=0",
                                                           "stabilisation.lagged_friction=false"])
    eqs = two_fluid_equations(off, case_mesh(off), list(pb.unknown_of))
    assert stabilisations(off, eqs) == ["eps_coefficient_floor"]
    assert pb.strategy is None   # no solver is built until a step (or use()) asks for one


def test_a_wrong_sign_in_the_production_flux_changes_the_mms_rate(monkeypatch):
    """The continuity MMS study assembles the family's facet flux that a run uses: flipped in
    sign there, the study's error stops falling (first order when right)."""
    from fem_tfm.verification import mms

    def rate(errors):
        return math.log2(errors[0] / errors[1])

    right = [mms.continuity_study(MPI.COMM_SELF, n)["eps_s"] for n in (8, 16)]
    flux = TaylorHood.volume_flux
    monkeypatch.setattr(TaylorHood, "volume_flux", lambda self, *a, **k: -flux(self, *a, **k))
    wrong = [mms.continuity_study(MPI.COMM_SELF, n)["eps_s"] for n in (8, 16)]
    assert abs(rate(right) - 1.0) < 0.2 and abs(rate(wrong) - 1.0) > 0.5, (right, wrong)


def test_the_terms_of_an_equation_sum_to_its_residual():
    """At a moving state, the vectors of the registry's terms of the solids momentum and the
    Theta_t balance add up to the residual the solver assembles (to round-off). (The shares of the
    stabilisations: tests/test_stabilisation_shares.py.)"""
    import numpy as np
    from dolfinx import fem, la

    case = load_case(BED, overrides=COARSE)
    pb = TwoFluidProblem(case, case_mesh(case))
    for _ in range(2):
        pb.step(2e-4)
        pb.store(2e-4)
    pb.step(2e-4)                       # unknowns != previous: the time terms are not zero
    order = list(pb.unknown_of)
    for eq_name in ("u_s", "theta_t"):
        b = fem.assemble_vector(pb.problem.F[order.index(eq_name)])
        b.scatter_reverse(la.InsertMode.add)
        whole = b.array[:b.index_map.size_local * b.block_size]
        parts = [pb.term_vector(t.name) for t in pb.equations.select(equations=(eq_name,))]
        scale = max(np.abs(p).max() for p in parts)   # Newton has made the sum small: cancellation
        np.testing.assert_allclose(sum(parts), whole, rtol=0, atol=1e-12 * scale)
        assert len(parts) >= 3


def test_each_wall_term_sees_its_own_wall():
    """The shear flow's walls move at +1 and -1 m/s: at rest between them, the traction terms of the
    two walls are equal and opposite (each term built in a loop over the walls keeps its wall's
    velocity and tag)."""
    import numpy as np

    case = load_case(os.path.join(ROOT, "cases", "shear_flow.toml"), overrides=["mesh.parameters.cells=20"])
    pb = TwoFluidProblem(case, case_mesh(case))
    top, bottom = (pb.term_vector(f"wall.{w}.traction")[0::2] for w in ("top", "bottom"))
    assert top.sum() < 0 < bottom.sum()
    np.testing.assert_allclose(top.sum(), -bottom.sum(), rtol=1e-12)
