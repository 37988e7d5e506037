"""Manufactured solutions through the production residual (fem_tfm.verification.transient_mms):
eps_s, u_s, ln Theta_t, u_g and p unknown together, BDF1 then BDF2, friction on, sources from the
sympy strong forms (fem_tfm.verification.strong_forms) -- every family variant on its cell type,
on the short meshes, each field's L2 rate within 0.2 of its design rate. A wrong sign in one
production term makes ``fem-tfm mms`` fail."""
import math

import numpy as np
import pytest
import sympy as sp
from mpi4py import MPI

from fem_tfm.verification import transient_mms as tm
from fem_tfm.verification.mms import RATE_TOLERANCE

pytestmark = pytest.mark.slow


def _rates(errors, meshes):
    return {k: [math.log(errors[i][k] / errors[i + 1][k]) / math.log(meshes[i + 1] / meshes[i])
                for i in range(len(meshes) - 1)] for k in errors[0]}


#: variants whose short-mesh rates are measured off their design (docs/numerics.md): strict, so a
#: fix that brings them within the tolerance turns the mark into a failure to be removed
_DG0 = ("with a DG0 eps_s the other fields converge faster than its first order on these meshes and the "
        "pressure's rate is not monotone (docs/numerics.md, the transient MMS)")
KNOWN_OFF = {v: _DG0 for v in ("taylor_hood_triangle", "taylor_hood_quadrilateral", "hdiv_dg1_triangle",
                               "hdiv_dg1_quadrilateral")}


@pytest.mark.parametrize("variant", [pytest.param(v, marks=pytest.mark.xfail(strict=True, reason=KNOWN_OFF[v]))
                                     if v in KNOWN_OFF else v for v in tm.VARIANTS])
def test_rates_within_design(variant):
    meshes = tm.SHORT_MESHES[variant]
    rates = _rates([tm.transient_study(MPI.COMM_WORLD, n, variant) for n in meshes], meshes)
    design = {k: r for k, _, r in tm.design_rates(variant)}
    assert set(rates) == set(design) == {"eps_s", "u_s", "u_g", "p", "theta_t"}
    off = {k: (rs, design[k]) for k, rs in rates.items() if any(abs(r - design[k]) > RATE_TOLERANCE for r in rs)}
    assert not off, off


def test_sympy_closures_match_the_code_at_a_state():
    """The reference's transcription of docs/physics.md (Lun 1984, Ma-Ahmadi, Johnson-Jackson,
    Ergun) and the code's closures agree at a state -- so a rate that is off points at a term's
    assembly (its sign, factor or argument), not at a closure formula."""
    from fem_tfm.closures import kinetic_theory as kt
    from fem_tfm.closures.drag import get_drag
    from fem_tfm.closures.frictional import frictional_pressure
    from fem_tfm.closures.radial_distribution import g0_ma_ahmadi
    from fem_tfm.verification import strong_forms as sf

    P = tm.PARAMETERS
    props = kt.ParticleProperties(d=P.d, rho_s=P.rho_s, e_p=P.e_p, beta_p=-1.0)
    eps, theta, slip = 0.4, 1.3, np.array([0.3, -0.2])
    g0 = float(g0_ma_ahmadi(np.array(eps), P.eps_max))
    assert float(sf.g0_ma_ahmadi(eps, P.eps_max)) == pytest.approx(g0, rel=1e-13)
    ref = sf.lun_smooth(P, sp.Float(eps), sp.Float(theta))
    code = {"p_s": kt.solids_pressure, "mu_t": kt.shear_viscosity, "zeta": kt.bulk_viscosity,
            "kappa": kt.conductivity_translational, "gamma": kt.dissipation_translational}
    for name, fn in code.items():
        assert float(ref[name]) == pytest.approx(float(fn(props, np.array(eps), np.array(g0), np.array(theta))),
                                                 rel=1e-12), name
    assert float(sf.frictional_pressure(P, eps)) == pytest.approx(
        float(frictional_pressure(np.array(eps), P.fr, P.n, P.p, P.eps_min, P.eps_max, P.delta)), rel=1e-13)
    assert float(sf.drag_ergun(P, eps, sp.Matrix(slip))) == pytest.approx(
        float(get_drag("gidaspow")(np.array(eps), np.array(slip @ slip), P.rho_g, P.mu_g, P.d)), rel=1e-13)


def test_a_wrong_sign_in_a_production_term_fails_the_command(monkeypatch, capsys):
    """The stress work of the Theta_t balance (forms.granular_energy.stress_work, what the
    production residual assembles) with its sign flipped: the Theta_t error stops converging,
    ``fem-tfm mms`` prints OFF for the study and exits 1."""
    from forms import granular_energy as ge

    from fem_tfm import cli
    from fem_tfm.verification import mms

    name = "transient_coupled@taylor_hood_triangle"
    run, spec, _ = mms.STUDIES[name]
    monkeypatch.setitem(mms.STUDIES, name, (run, spec, tm.SHORT_MESHES["taylor_hood_triangle"]))
    right = ge.stress_work
    monkeypatch.setattr(ge, "stress_work", lambda *a: -right(*a))
    assert cli.main(["mms", "--study", name]) == 1
    out, err = capsys.readouterr()
    assert "OFF" in out and f"{name} (theta_t)" in err, (out, err)


@pytest.mark.parametrize("overrides", [[], ["stabilisation.gradient_jump_component=normal",
                                             "stabilisation.gradient_jump_dilute_eps=0.05"]],
                         ids=["full", "normal_dilute"])
def test_gradient_jump_keeps_the_rates(overrides):
    """stabilisation.gradient_jump = 1 (the H(div)/DG bed's penalty of the velocity gradient's
    jumps; or of d(u_s.n)/dn alone, with the dilute weight) on the second-order variant, the
    sources those of the unstabilised equations: every rate within the tolerance of its design,
    and the errors within 5 % of the unstabilised run's (it is consistent: the jumps vanish for the
    smooth exact fields)."""
    variant, meshes = "hdiv_dg2_quadrilateral", tm.SHORT_MESHES["hdiv_dg2_quadrilateral"]
    on = [tm.transient_study(MPI.COMM_WORLD, n, variant, overrides=["stabilisation.gradient_jump=1"] + overrides)
          for n in meshes]
    off = [tm.transient_study(MPI.COMM_WORLD, n, variant) for n in meshes]
    design = {k: r for k, _, r in tm.design_rates(variant)}
    rates = _rates(on, meshes)
    assert not {k: rs for k, rs in rates.items() if any(abs(r - design[k]) > RATE_TOLERANCE for r in rs)}, rates
    for a, b in zip(on, off):
        assert all(abs(a[k] - b[k]) <= 0.05 * b[k] for k in b), (a, b)
        assert any(a[k] != b[k] for k in b)          # the term is really there


@pytest.mark.parametrize("variant", ["hdiv_dg1_quadrilateral", "hdiv_dg1_triangle"])
def test_the_reduced_quadrature_keeps_the_errors(variant):
    """H(div)/DG of degree 1 with discretisation.quadrature_degree = 2 (cheaper; not the default,
    docs/numerics.md): on the short meshes every field's error within 5 % of the same study with the
    default degree 4 (measured: within 2 % on quadrilaterals, the same to four digits on
    triangles, where degree 2 is exact for the mass, drag and convection)."""
    meshes = tm.SHORT_MESHES[variant]
    for n in meshes:
        low = tm.transient_study(MPI.COMM_WORLD, n, variant, overrides=["discretisation.quadrature_degree=2"])
        high = tm.transient_study(MPI.COMM_WORLD, n, variant)
        assert all(abs(low[k] - high[k]) <= 0.05 * high[k] for k in high), (n, low, high)
        assert any(low[k] != high[k] for k in high)          # another quadrature really ran


def test_friction_is_seen(monkeypatch):
    """The frictional pressure's sign flipped in the reference (its sources, not the residual: the
    forms stay compiled): on the second-order variant the errors stop converging at the rate of
    the design -- so the friction of the production residual is really tested."""
    from fem_tfm.verification import strong_forms as sf

    variant, meshes = "hdiv_dg2_triangle", tm.SHORT_MESHES["hdiv_dg2_triangle"]
    right = sf.frictional_pressure
    monkeypatch.setattr(sf, "frictional_pressure", lambda P, eps: -right(P, eps))
    rates = _rates([tm.transient_study(MPI.COMM_WORLD, n, variant) for n in meshes], meshes)
    design = {k: r for k, _, r in tm.design_rates(variant)}
    assert any(abs(r - design[k]) > RATE_TOLERANCE for k in ("u_s", "u_g", "p") for r in rates[k]), rates


def test_one_and_two_ranks_agree():
    """BDM_1 on triangles (facet terms across the ranks' boundary) on 4 x 4 cells: the same errors
    on 2 ranks as on 1 (to 1e-10)."""
    import json
    import os
    import subprocess
    import sys

    script = ("import json, sys; from mpi4py import MPI; from fem_tfm.verification.transient_mms import "
              "transient_study; e = transient_study(MPI.COMM_WORLD, 4, 'hdiv_dg1_triangle'); "
              "MPI.COMM_WORLD.rank or print('ERRORS' + json.dumps(e))")
    mpirun = os.path.join(os.path.dirname(sys.executable), "mpirun")
    r = subprocess.run([mpirun, "-n", "2", sys.executable, "-c", script], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    two = json.loads(r.stdout.split("ERRORS")[1].splitlines()[0])
    one = tm.transient_study(MPI.COMM_SELF, 4, "hdiv_dg1_triangle")
    for k, e in one.items():
        assert abs(two[k] - e) <= 1e-10 * e, (k, e, two[k])


@pytest.mark.parametrize("scheme, order", [("bdf1", 1.0), ("bdf2", 2.0)])
def test_bdf_orders(scheme, order):
    """The time derivative through the production residual: fields in t + t^2 on 8 x 8
    quadrilaterals (Taylor-Hood), dt = 0.025, 0.0125, 0.00625 to t = 0.2: every unknown's observed
    order within 0.2 of the scheme's (larger steps are pre-asymptotic: the drag relaxes the slip
    in about 0.01 s)."""
    orders = tm.temporal_orders(MPI.COMM_WORLD, 8, "taylor_hood_quadrilateral", scheme, (0.025, 0.0125, 0.00625))
    off = {u: q for u, q in orders.items() if any(abs(x - order) > RATE_TOLERANCE for x in q)}
    assert not off, off
