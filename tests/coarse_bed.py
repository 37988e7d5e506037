"""The coarse bubbling bed of the CI smokes (tests/test_fluidised_bed_smoke.py, tests/test_hdiv.py):
cases/fluidised_bed.toml on 6 x 20 cells over the lower 0.5 m, bed 0.25 m, run by the command line,
and its last checkpoint read back on one rank (the mesh rebuilt from it)."""
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASE = os.path.join(ROOT, "cases", "fluidised_bed.toml")
BIN = os.path.dirname(sys.executable)
COARSE = ["mesh.parameters.cell_size=0.025", "mesh.parameters.height=0.5", "initial.bed_height=0.25"]
#: the bed on the Taylor-Hood family, which runs only with its (inconsistent) upwind viscosity, with
#: MUMPS as it was measured; the case's own family is hdiv_dg with the gradient jump (docs/numerics.md)
TAYLOR_HOOD = ["discretisation.family=taylor_hood", "stabilisation.gradient_jump=0", "stabilisation.upwind_viscosity=0.1",
               "solver.preset=direct_mumps"]


def run_bed(out, end, ranks=1, overrides=(), case=CASE, coarse=COARSE):
    """``fem-tfm run`` of the coarse bed (``case`` with the ``coarse`` and then the ``overrides``
    settings) into ``out`` until ``end``; its summary."""
    cmd = [os.path.join(BIN, "fem-tfm"), "run", case, "--output", str(out), "--end-time", str(end)]
    for o in list(coarse) + list(overrides):
        cmd += ["--set", o]
    if ranks > 1:
        cmd = [os.path.join(BIN, "mpirun"), "-n", str(ranks), *cmd]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return json.loads((out / "summary.json").read_text())


def final_state(out):
    """(t, {name: Function}) of the run's last checkpoint, on one rank."""
    from mpi4py import MPI

    from fem_tfm.output import read_checkpoint

    functions, t, _, _ = read_checkpoint(os.path.join(out, "checkpoints"), MPI.COMM_SELF)
    return t, functions
