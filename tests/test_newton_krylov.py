"""The ``newton_krylov`` preset (fem_tfm.solvers.NEWTON_KRYLOV: FGMRES, a Schur complement on the gas
pressure): the coarse bed's steps end where direct_mumps's end, with H(div)/DG on 1 and 2 ranks and
with Taylor-Hood, cell by cell (tests/fields_by_place.py); and the presets a case cannot use are
refused by name.

Tolerance: both runs take the same 10 fixed steps, each ended by Newton at the case's snes_rtol =
1e-6 of the step's first residual F0. Two such solutions of one step differ by about J^-1 of the
difference of their residuals, of the order of 2 snes_rtol |J^-1 F0| = 2 snes_rtol times the
field's change in the step; the bed starts at rest, so a step's change is up to the field's
largest magnitude, and over 10 steps the differences add up to about RTOL = 10 x 2 x 1e-6 of it."""
import os
import subprocess
import sys

import pytest
from fields_by_place import assert_same_fields, values_by_place
from coarse_bed import TAYLOR_HOOD, final_state as _final, run_bed   # the coarse bed (25 mm cells, a 0.25 m bed)
from test_hdiv import HDIV

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BED = os.path.join(ROOT, "cases", "fluidised_bed.toml")
DRY = os.path.join(ROOT, "cases", "shear_flow.toml")
BIN = os.path.dirname(sys.executable)
FIXED = ["time.adaptive=false", "output.interval=0.002"]
RTOL = 2e-5


def _fields(out):
    t, functions = _final(out)
    return t, {k: values_by_place(f) for k, f in functions.items()}


@pytest.mark.parametrize("ranks, family", [(1, ()), (2, ()), (1, TAYLOR_HOOD)],
                         ids=["hdiv_dg", "hdiv_dg-2ranks", "taylor_hood"])
def test_newton_krylov_ends_the_steps_where_mumps_does(tmp_path, ranks, family):
    """10 fixed steps of 0.2 ms from the packed start (Newton's hardest steps): the same steps
    accepted, Krylov iterations counted (more than one per Newton iteration: an iterative solve),
    and every field at every cell centre (every node with Taylor-Hood) within RTOL of MUMPS's."""
    direct = run_bed(tmp_path / "mumps", 0.002, overrides=[*HDIV, *FIXED, *family, "solver.preset=direct_mumps"])
    krylov = run_bed(tmp_path / "nk", 0.002, ranks, [*HDIV, *FIXED, *family, "solver.preset=newton_krylov"])
    for s in (direct, krylov):
        assert s["status"] == "completed" and s["steps"] == 10 and s["rejected_steps"] == 0, s.get("message")
    assert krylov["ranks"] == ranks
    assert direct["linear_iterations_total"] == direct["newton_iterations_total"]   # preonly: one per Newton
    assert krylov["linear_iterations_total"] > 2 * krylov["newton_iterations_total"]
    (t1, f1), (t2, f2) = _fields(tmp_path / "mumps"), _fields(tmp_path / "nk")
    assert t1 == t2
    assert_same_fields(f1, f2, RTOL)


@pytest.mark.parametrize("case, preset, allowed", [
    (BED, "gamg", "direct_mumps, fieldsplit, newton_krylov with gas.enabled = true"),
    (DRY, "newton_krylov", "direct_mumps, fieldsplit, gamg with gas.enabled = false"),
], ids=["gamg-with-gas", "newton_krylov-dry"])
def test_a_preset_the_case_cannot_use_is_refused(case, preset, allowed):
    """GAMG alone cannot solve the gas's saddle point (its pressure has no diagonal), and
    newton_krylov's Schur complement needs the gas pressure: each refused by fem-tfm check, naming
    solver.preset, the value and the presets allowed."""
    r = subprocess.run([os.path.join(BIN, "fem-tfm"), "check", case, "--set", f"solver.preset={preset}"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and f"solver.preset = '{preset}'" in r.stderr and allowed in r.stderr, r.stderr[-2000:]


def test_every_preset_is_a_schema_choice():
    """The schema offers exactly the presets of fem_tfm.solvers, each allowed with or without gas."""
    from fem_tfm.case import SCHEMA
    from fem_tfm.case.rules import PRESETS_DRY, PRESETS_WITH_GAS
    from fem_tfm.solvers import PRESETS

    key = next(k for s in SCHEMA.sections if s.path == "solver" for k in s.keys if k.name == "preset")
    assert set(key.choices) == set(PRESETS) == set(PRESETS_DRY) | set(PRESETS_WITH_GAS)
