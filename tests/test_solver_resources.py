"""A solved problem gives its MPI communicators back.

Each dolfinx index map, scatterer and PETSc object holds a communicator of its own, and MPICH has
about 2048 per process. If anything that SNES holds in C (a residual callback, a monitor) refers
back to the problem, Python's cycle collector cannot see the cycle and the problem lives for ever:
16 communicators a run, until, some 650 tests into one pytest process, MPICH aborts with
MPI_ERR_OTHER (exit status 15, no message under pytest's capture). The count of communicators
that can still be made is measured directly, by duplicating MPI_COMM_SELF until MPICH refuses."""
import gc
import os

from mpi4py import MPI

from fem_tfm.case import load_case
from fem_tfm.mesh import case_mesh
from fem_tfm.problem import TwoFluidProblem
from fem_tfm.timestepping import TimeStepper

CASE = os.path.join(os.path.dirname(__file__), "cases", "closed_box.toml")


def communicators_left(limit=5000):
    """How many more communicators this process can make (MPICH: about 2046 in a fresh one)."""
    made = []
    try:
        while len(made) < limit:
            made.append(MPI.COMM_SELF.Dup())
    except MPI.Exception:
        pass
    for c in made:
        c.Free()
    return len(made)


def _run(monitor_owner):
    case = load_case(CASE, ["time.dt=0.01", "time.end_time=0.02", "mesh.parameters.cell_size=0.02"])
    pb = TwoFluidProblem(case, case_mesh(case))
    # the log is a method of an object that holds the problem, as the CLI's progress reporter is
    status, _ = TimeStepper(pb, log=monitor_owner(pb).log).run(0.0, 0.02)
    assert status == "completed"


class _Holder:
    def __init__(self, pb):
        self.pb = pb

    def log(self, *a):
        pass


def test_a_run_and_its_problem_leave_no_communicator_behind():
    _run(_Holder)                      # the first run's compiles and caches are not what is measured
    gc.collect()
    before = communicators_left()
    assert before > 100, before
    for _ in range(3):
        _run(_Holder)
    gc.collect()
    assert communicators_left() == before
