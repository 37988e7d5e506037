"""The H(div)/DG family (``discretisation.family = "hdiv_dg"``, fem_tfm.discretisation.HdivDG):
the bubbling bed without artificial viscosity on a coarse mesh (conserving, within bounds,
fluidised), 1 and 2 ranks cell by cell, walls of any shape, and its input errors. Its manufactured
solutions are in tests/test_mms.py."""
import json
import math
import os
import subprocess

import numpy as np
import pytest
from coarse_bed import BIN, CASE, final_state, run_bed
from fields_by_place import assert_same_fields, values_by_place

HDIV = ["discretisation.family=hdiv_dg", "stabilisation.upwind_viscosity=0"]


def _run(out, end, ranks=1, overrides=()):
    return run_bed(out, end, ranks, HDIV + list(overrides))


_final = final_state


def test_coarse_bed_without_artificial_viscosity(tmp_path):
    """0.05 s of the coarse bed: completed, the solids volume conserved to 1e-10, eps_s in
    [0, eps_max), Theta_t at or above its bound, the bed expanded, the fields in the XDMF series
    (the H(div) velocities as cell data), and no upwind viscosity among the stabilisations."""
    s = _run(tmp_path, 0.05)
    assert s["status"] == "completed" and abs(s["t_reached"] - 0.05) < 1e-9, s.get("message")
    v0 = s["solids_volume_initial"]
    assert abs(s["solids_volume_final"] - v0) <= 1e-10 * v0 and abs(s["solids_volume_net_inflow"]) <= 1e-10 * v0
    assert 0.0 <= s["eps_s_min"] + 1e-12 and s["eps_s_max"] < 0.62 and s["theta_t_min"] >= 1e-8 * (1 - 1e-5)
    assert "upwind_viscosity" not in s["stabilisation_shares"]["history"]
    h = s["history"]
    assert h["bed_height"][-1] > 1.01 * h["bed_height"][0]
    _, f = _final(tmp_path)
    assert f["u_s"].function_space.ufl_element().family_name == "BDM"
    assert all(np.isfinite(fn.x.array).all() for fn in f.values())
    xdmf = (tmp_path / "fields.xdmf").read_text()
    assert 'Name="u_s" AttributeType="Vector" Center="Cell"' in xdmf, xdmf[:3000]
    # the pictures, the velocities' arrows at the cell centres (cell data)
    r = subprocess.run([os.path.join(BIN, "fem-tfm"), "plot", str(tmp_path)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    for name in ("eps_s.png", "u_s.png", "u_g.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_gradient_jump_carries_the_bed_past_its_surface_mode(tmp_path):
    """The case's full column on 30 mm cells to 0.1 s (dt_min 1e-4 s, so a failing run stops
    soon): without the gradient-jump penalty the odd-even mode of the normal solids velocity above
    the bed surface (central self-advection, docs/numerics.md) makes it fail before 0.1 s; with
    stabilisation.gradient_jump = 1 it completes, conserving solids, with the term's share reported."""
    sets = HDIV + ["time.dt_min=1e-4", "output.interval=0.05"]
    mesh = ["mesh.parameters.cell_size=0.03"]
    runs = {}
    for label, extra in (("off", ["stabilisation.gradient_jump=0"]), ("on", ["stabilisation.gradient_jump=1"])):
        out = tmp_path / label
        cmd = [os.path.join(BIN, "fem-tfm"), "run", CASE, "--output", str(out), "--end-time", "0.1"]
        for o in mesh + sets + extra:
            cmd += ["--set", o]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
        runs[label] = (r.returncode, json.loads((out / "summary.json").read_text()))
    code, off = runs["off"]
    assert code != 0 and off["status"] == "failed" and off["t_reached"] < 0.1, off["status"]
    code, on = runs["on"]
    assert code == 0 and on["status"] == "completed" and abs(on["t_reached"] - 0.1) < 1e-9, on.get("message")
    v0 = on["solids_volume_initial"]
    assert abs(on["solids_volume_final"] - v0) <= 1e-10 * v0 and on["eps_s_max"] < 0.62
    assert "gradient_jump" in on["stabilisation_shares"]["history"]


@pytest.mark.parametrize("solver", [[], ["solver.preset=newton_krylov", "solver.snes_rtol=1e-9"]],
                         ids=["direct_mumps", "newton_krylov"])
def test_one_and_two_ranks_agree_cell_by_cell(tmp_path, solver):
    """The last checkpoints of a 1- and a 2-rank run over the same 0.05 s window (adaptive steps,
    the case's gradient jump): every field at every cell centre (the H(div) velocities evaluated
    there) within 1e-8 of its largest magnitude (issue 13). With the case's MUMPS Newton takes the
    same path on both partitions (measured: 1e-13 apart at the case's snes_rtol); with newton_krylov
    (block ILU per rank) the partitions differ by the Krylov and Newton tolerances, so Newton is
    asked for 1e-9 (measured: 5e-10 apart; 1e-5 in ln Theta_t at the case's 1e-6)."""
    one, two = tmp_path / "one", tmp_path / "two"
    s1, s2 = _run(one, 0.05, overrides=solver), _run(two, 0.05, ranks=2, overrides=solver)
    assert s1["steps"] == s2["steps"] and s1["rejected_steps"] == s2["rejected_steps"] and s2["ranks"] == 2
    (t1, f1), (t2, f2) = _final(one), _final(two)
    assert t1 == t2 == pytest.approx(0.05, abs=1e-12)
    assert_same_fields({k: values_by_place(f) for k, f in f1.items()},
                       {k: values_by_place(f) for k, f in f2.items()}, 1e-8)


def test_no_penetration_on_a_slanted_wall():
    """On a square rotated by 30 degrees (no wall along an axis), the family's no-penetration
    condition makes u.n vanish on the wall facets for any interior field: the normal dofs."""
    from dolfinx import fem, mesh
    from mpi4py import MPI
    import ufl

    from fem_tfm.discretisation import HdivDG

    domain = mesh.create_unit_square(MPI.COMM_SELF, 6, 6, cell_type=mesh.CellType.quadrilateral)
    c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)
    x = domain.geometry.x.copy()
    domain.geometry.x[:, 0], domain.geometry.x[:, 1] = c * x[:, 0] - s * x[:, 1], s * x[:, 0] + c * x[:, 1]
    domain.topology.create_connectivity(1, 2)
    walls = mesh.exterior_facet_indices(domain.topology)
    fam = HdivDG(domain)
    V = fam.space("u_s")
    u = fem.Function(V)
    u.x.array[:] = np.random.default_rng(1).uniform(-1, 1, u.x.array.size)
    n = ufl.FacetNormal(domain)
    before = fem.assemble_scalar(fem.form(ufl.dot(u, n) ** 2 * ufl.ds))
    bc = fam.no_penetration(V, walls)
    bc.set(u.x.array)
    after = fem.assemble_scalar(fem.form(ufl.dot(u, n) ** 2 * ufl.ds))
    inside = fem.assemble_scalar(fem.form(ufl.dot(u, u) * ufl.dx))
    assert before > 1e-2 and after < 1e-24 and inside > 1e-2


@pytest.mark.parametrize("sets, key, allowed", [
    (["discretisation.family=taylor_hood", "discretisation.degree=1"], "discretisation.degree",
     "2 for family taylor_hood"),
    (["discretisation.family=hdiv_dg", "discretisation.velocity_element=RT", "discretisation.degree=1"],
     "discretisation.degree", "lowest-order RT"),
    (["discretisation.family=hdiv_dg", "discretisation.degree=3"], "discretisation.degree", "[1, 2]"),
    (["discretisation.family=hdiv", ], "discretisation.family", "taylor_hood, hdiv_dg"),
    (["discretisation.family=hdiv_dg", "stabilisation.grad_div=0.1"], "stabilisation.grad_div",
     "0 with discretisation.family = hdiv_dg"),
    (["discretisation.family=taylor_hood", "stabilisation.gradient_jump=1"], "stabilisation.gradient_jump",
     "0 with discretisation.family = taylor_hood"),
    (["stabilisation.gradient_jump=0", "stabilisation.gradient_jump_dilute_eps=0.1"],
     "stabilisation.gradient_jump_dilute_eps", "0 with stabilisation.gradient_jump = 0"),
    (["stabilisation.gradient_jump=0", "stabilisation.gradient_jump_component=normal"],
     "stabilisation.gradient_jump_component", "full with stabilisation.gradient_jump = 0"),
    (["stabilisation.gradient_jump=0", "stabilisation.gradient_jump_dilute_of=min"],
     "stabilisation.gradient_jump_dilute_of", "mean with stabilisation.gradient_jump = 0"),
])
def test_bad_family_input(sets, key, allowed):
    """An unknown family, a degree it does not offer, the lowest-order RT, grad-div (which
    penalises the divergence Taylor-Hood's constraint leaves inside cells) with hdiv_dg, and the
    H(div) family's gradient-jump penalty with Taylor-Hood, and its variants without it."""
    cmd = [os.path.join(BIN, "fem-tfm"), "check", CASE]
    for o in sets:
        cmd += ["--set", o]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and key in r.stderr and allowed in r.stderr, r.stderr[-2000:]


def _stokes_velocity_errors(element):
    """L2 errors of u for -div(mu (grad u + grad u^T)) + grad p + u = f, div u = g with a variable
    mu on n x n quadrilaterals (n = 8, 16, 32), through the production SIP facet terms
    (forms.facets.interior_penalty, Nitsche on the boundary) and DG0 pressures; exact fields smooth."""
    import ufl
    from dolfinx import fem, mesh
    from dolfinx.fem.petsc import LinearProblem
    from mpi4py import MPI

    from fem_tfm.discretisation import HdivDG
    from forms import facets as fa

    out = []
    for n in (8, 16, 32):
        domain = mesh.create_unit_square(MPI.COMM_SELF, n, n, cell_type=mesh.CellType.quadrilateral)
        fam = HdivDG(domain)
        V, Q = fem.functionspace(domain, element), fem.functionspace(domain, ("DG", 0))
        x = ufl.SpatialCoordinate(domain)
        ue = ufl.as_vector([ufl.sin(math.pi * x[0]) * ufl.cos(math.pi * x[1]) + x[1] ** 2,
                            0.3 * ufl.cos(math.pi * x[0]) * x[1] + x[0] * x[1]])
        pe = ufl.cos(math.pi * x[0]) * x[1]
        mu = 1 + 0.5 * ufl.sin(math.pi * x[0] * x[1])

        def S(w):
            return mu * (ufl.grad(w) + ufl.grad(w).T)

        u, p = ufl.TrialFunctions(ufl.MixedFunctionSpace(V, Q))
        v, q = ufl.TestFunctions(ufl.MixedFunctionSpace(V, Q))
        a = (ufl.inner(S(u), ufl.grad(v)) * fam.dx + ufl.dot(u, v) * fam.dx - p * ufl.div(v) * fam.dx
             - q * ufl.div(u) * fam.dx + fem.Constant(domain, 0.0) * p * q * fam.dx
             + fa.interior_penalty(S(u), S(v), mu, u, v, fam.n, fam.h_interior, 4.0, fam.dS)
             + fa.nitsche_velocity(S(u), S(v), mu, u, v, 0 * ue, fam.n, fam.h_boundary, 4.0, fam.ds))
        f = -ufl.div(S(ue) - pe * ufl.Identity(2)) + ue
        L = (ufl.dot(f, v) * fam.dx - q * ufl.div(ue) * fam.dx
             - fa.nitsche_velocity(0 * S(ue), S(v), mu, 0 * ue, v, ue, fam.n, fam.h_boundary, 4.0, fam.ds))
        domain.topology.create_connectivity(1, 2)
        ub = fem.Function(V)
        ub.interpolate(fem.Expression(ue, V.element.interpolation_points))
        pb = fem.Function(Q)
        pb.interpolate(fem.Expression(pe, Q.element.interpolation_points))
        bcs = [fem.dirichletbc(ub, fem.locate_dofs_topological(V, 1, mesh.exterior_facet_indices(domain.topology))),
               fem.dirichletbc(pb, np.array([0], dtype=np.int32))]
        problem = LinearProblem(ufl.extract_blocks(a), ufl.extract_blocks(L), bcs=bcs, kind="mpi",
                                petsc_options_prefix=f"stokes_{element[0]}_{n}_",
                                petsc_options={"ksp_type": "preonly", "pc_type": "lu",
                                               "pc_factor_mat_solver_type": "mumps", "mat_mumps_icntl_14": 100})
        uh, _ = problem.solve()
        out.append(math.sqrt(fem.assemble_scalar(fem.form(ufl.inner(uh - ue, uh - ue) * fam.dx))))
    return np.array(out)


def test_lowest_order_rt_stress_is_inconsistent():
    """Why the family offers BDM_1 and not RT_1 (the literal MAC grid): with a variable viscosity
    and the symmetric gradient the SIP stress on RT_1 (no linear fields) stops converging, while
    BDM_1 converges at second order (docs/numerics.md)."""
    rt, bdm = _stokes_velocity_errors(("RTCF", 1)), _stokes_velocity_errors(("BDMCF", 1))
    rate = lambda e: np.log(e[1:] / e[:-1]) / np.log(0.5)  # noqa: E731
    assert (rate(rt) < 0.5).all() and rt[-1] > 0.03, rate(rt)
    assert (abs(rate(bdm) - 2) < 0.2).all(), rate(bdm)


def test_weighted_interior_penalty_weights():
    """On the facet between a cell of viscosity 1e6 and one of 1e-6 the penalty coefficient is the
    harmonic mean (~2e-6, not the average 5e5: the empty side cannot carry the dense side's stress),
    the weights favour the small side's flux and sum to one; two zero viscosities give zero."""
    import ufl
    from dolfinx import fem, mesh
    from mpi4py import MPI

    from forms import facets as fa

    domain = mesh.create_rectangle(MPI.COMM_SELF, [[0, 0], [2, 1]], [2, 1], cell_type=mesh.CellType.quadrilateral)
    mu = fem.Function(fem.functionspace(domain, ("DG", 0)))
    mids = mesh.compute_midpoints(domain, 2, np.arange(2, dtype=np.int32))
    for values in ([1e6, 1e-6], [0.0, 0.0]):
        mu.x.array[:] = np.where(mids[:, 0] < 1, values[0], values[1])
        w = fa.weights(mu)
        got = [fem.assemble_scalar(fem.form(q * ufl.dS)) for q in (w[0] + w[1], w[2], w[0] * mu("+") + w[1] * mu("-"))]
        a, b = values
        harmonic = 2 * a * b / (a + b) if a + b else 0.0
        assert got[0] == pytest.approx(1.0, rel=1e-12) and got[1] == pytest.approx(harmonic, rel=1e-9, abs=1e-300)
        assert got[2] == pytest.approx(harmonic, rel=1e-9, abs=1e-300)   # {mu}_w is the harmonic mean too
