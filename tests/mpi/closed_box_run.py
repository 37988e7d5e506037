"""Run tests/cases/closed_box.toml for its end time and write the final fields' norms and the
solids volumes as JSON (argv[1]); run serially and under mpirun to compare."""
import json
import os
import sys

import fem_tfm  # noqa: F401
import ufl
from dolfinx import fem
from mpi4py import MPI

from fem_tfm.case import load_case
from fem_tfm.mesh import build_mesh
from fem_tfm.problem import TwoFluidProblem
from fem_tfm.timestepping import TimeStepper

case = load_case(os.path.join(os.path.dirname(__file__), "..", "cases", "closed_box.toml"), overrides=sys.argv[2:])
tagged = build_mesh(case.mesh.script, dict(case.mesh.parameters))
problem = TwoFluidProblem(case, tagged)
v0 = problem.solids_volume()
stepper = TimeStepper(problem, log=lambda *a: None)
status, t = stepper.run()
comm = MPI.COMM_WORLD
norms = {k: comm.allreduce(fem.assemble_scalar(fem.form(ufl.inner(f, f) * ufl.dx)), op=MPI.SUM)
         for k, f in problem.fields.items()}
out = {"status": status, "t": t, "steps": stepper.record.steps, "volume_initial": v0,
       "volume_final": problem.solids_volume(), "norms": norms, "bounds": problem.bounds()}
if comm.rank == 0:
    with open(sys.argv[1], "w") as fh:
        json.dump(out, fh)
