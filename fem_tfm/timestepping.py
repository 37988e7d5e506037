"""Adaptive implicit time stepping: cut and retry a failed or unacceptable step; the next dt is
the step controller's (fem_tfm.step_control: Newton's iterations, a Courant bound or an error
estimate).

A step is rejected when Newton fails (SNES reason <= 0, NaN residual included) or when the new
state leaves the admissible set: a non-finite value, eps_s < -EPS_TOLERANCE or >= eps_max, or
Theta_t, Theta_r <= 0. The message says which field failed and where. Every rejection is reported
through ``log`` (with the iteration control every change of dt), and every attempt in the summary.
"""
import math
import time
from dataclasses import dataclass

import numpy as np
from mpi4py import MPI

from .diagnostics import dof_position
from .output.summary import Summary
from .solvers import SolveError
from .step_control import step_control

EPS_TOLERANCE = 1e-8


def _worst(problem, name, values, bad):
    """'name = value at (x, y)' of the first offending dof (lowest rank, lowest index)."""
    comm = problem.domain.comm
    fn = problem.fields[name]
    bs = fn.function_space.dofmap.index_map_bs
    n_owned = fn.function_space.dofmap.index_map.size_local * bs
    v = values[:n_owned]
    idx = np.flatnonzero(bad[:n_owned])
    local = (float(v[idx[0]]), tuple(dof_position(fn.function_space, idx[0]))) if idx.size else None
    found = [x for x in comm.allgather(local) if x is not None]
    if not found:
        return None
    val, xyz = found[0]
    return f"{name} = {val:.3g} at ({', '.join(f'{c:.4g}' for c in xyz[:problem.domain.geometry.dim])})"


def admissible(problem):
    """None if the state is admissible, else the reason (which field, where)."""
    eps_max = problem.case.particles.eps_max
    checks = []
    for name, fn in problem.fields.items():
        a = fn.x.array
        checks.append((name, a, ~np.isfinite(a)))
    a = problem.fields["eps_s"].x.array
    checks.append(("eps_s", a, (a < -EPS_TOLERANCE) | (a >= eps_max)))
    for name in ("theta_t", "theta_r"):
        if name in problem.fields:
            a = problem.fields[name].x.array
            checks.append((name, a, a <= 0.0))
    for name, a, bad in checks:
        comm = problem.domain.comm
        if comm.allreduce(int(bad.any()), op=MPI.MAX):
            return _worst(problem, name, a, bad) or f"{name} out of range"
    return None


@dataclass(frozen=True)
class PseudoTime:
    """The ``[time]``-like settings of a pseudo-transient continuation (``[steady]``): no end
    time, dt grows after every converged step."""

    dt: float
    dt_max: float
    growth: float
    dt_min: float = 0.0
    cut: float = 0.5
    adaptive: bool = True
    end_time: float = math.inf
    easy_iterations: int = 1000
    grow_after: int = 1
    control: str = "iterations"
    courant_max: float = None

    @classmethod
    def of_case(cls, case):
        s = case.steady
        return cls(dt=s.dt, dt_max=s.dt_max, growth=s.growth, dt_min=s.dt * 1e-3)


class TimeStepper:
    """Advance ``problem`` (a TwoFluidProblem) with the ``[time]`` settings of its case, or with
    ``cfg`` (e.g. a PseudoTime); ``control`` (fem_tfm.step_control; by default the one of
    ``cfg.control``) judges each attempt and chooses the next dt. Every attempted step is recorded
    in ``summary`` (a :class:`~fem_tfm.output.summary.Summary`, a new one if not given): steps,
    rejections and their reasons, Newton and linear iterations, error estimates, why dt changed;
    ``solve_time_s`` is the time in Newton, ``solve_cpu_s`` this process's CPU time in it."""

    def __init__(self, problem, cfg=None, log=print, summary=None, control=None):
        self.problem, self.cfg, self.log = problem, cfg or problem.case.time, log
        self.summary = summary if summary is not None else Summary(problem.domain.comm)
        self.control = control if control is not None else step_control(self.cfg, problem)
        self.solve_time_s = self.solve_cpu_s = 0.0
        self.next_dt = self.cfg.dt

    def _change(self, t, old, new, why):
        self.log(f"  t = {t:.6g} s: dt {old:.3g} -> {new:.3g} s ({why})")

    def run(self, t=0.0, end_time=None, dt=None, on_accept=None, on_reject=None, stop=None, on_try=None):
        """Step from t to end_time; returns (status, t reached). ``on_try(t, dt)`` before each
        attempt, ``on_accept(t, dt, iterations, residuals)`` after each accepted step (output,
        checkpoints, progress), ``on_reject(t, dt, reason)``; ``stop(t)`` after each accepted step
        returns None to go on or the final status. ``on_reject`` may return a final status too
        (e.g. "interrupted": the run stops at the last accepted state)."""
        cfg, pb, rec, control = self.cfg, self.problem, self.summary, self.control
        end = cfg.end_time if end_time is None else end_time
        dt = cfg.dt if dt is None else dt
        while t < end * (1 - 1e-12):
            dt_try = min(dt, end - t)
            if on_try is not None:
                on_try(t, dt_try)
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                its, residuals = pb.step(dt_try)
                why = admissible(pb)
            except SolveError as err:
                its, why = err.iterations, str(err).split(";")[0]
            self.solve_time_s += time.perf_counter() - t0
            self.solve_cpu_s += time.process_time() - c0
            decision = control.failed(dt_try, why) if why is not None else control.accepted(pb, dt_try, dt, its)
            linear = getattr(pb, "linear_iterations", None)   # a TwoFluidProblem counts them
            record = dict(newton_iterations=its, linear_iterations=linear, error=decision.error,
                          dt_next=decision.dt, dt_reason=decision.reason)
            if not decision.accept:
                why = why or decision.reason.removeprefix("rejected: ")
                pb.restore()
                rec.record_step(t, dt_try, False, reason=why, **record)
                status = on_reject(t, dt_try, why) if on_reject is not None else None
                if decision.dt is None:
                    return f"failed at t = {t:.6g} s: {why}", t
                dt = self.next_dt = decision.dt
                self._change(t, dt_try, dt, decision.reason)
                if status is not None:
                    return status, t
                continue
            pb.store(dt_try)
            t += dt_try
            rec.record_step(t, dt_try, True, **record)
            if decision.reason is not None and control.log_changes:
                self._change(t, dt, decision.dt, decision.reason)
            dt = self.next_dt = decision.dt   # what a checkpoint written now must resume with
            if on_accept is not None:
                on_accept(t, dt_try, its, residuals)
            status = stop(t) if stop is not None else None
            if status is not None:
                return status, t
        return "completed", t
