"""``fem-tfm run``: a case from its file to ParaView output, summary.json and checkpoints.

Output folder (one run per folder, fem_tfm.run_folder): ``fields.xdmf`` (+ .h5, open by absolute
path) or ``fields.pvd`` time series (``output.format``; a restart continues it), ``walls.json``
(the natural walls' slip, stresses and heat fluxes), ``summary.json`` (rewritten at every output
step and at the end, also after a failure), ``case.toml`` (the case as run: resolved, with the end time and folder used),
``run.log`` (what the run printed, fem_tfm.progress; its last line the verdict with the largest
stabilisation shares, fem_tfm.shares), ``checkpoints/`` (atomic; every
``output.checkpoint_every`` steps, every ``output.checkpoint_wall_interval`` seconds, at the end
and when interrupted; self-contained: ``fem-tfm run --restart DIR``, fem_tfm.restart) and, on a
line mesh (a gap, meshes/gap1d.py), ``profile.json``: every field across it at the end.

SIGINT/SIGTERM on any rank (fem_tfm.interrupt): the step in progress ends, a checkpoint is written,
the status is ``interrupted`` and the restart command is printed. A steady case
(``physics.steady``) marches in pseudo-time (``[steady]``) until fem_tfm.steady judges it steady
(or ``no_steady_state``); ``t_reached`` is then the pseudo-time.
"""
import math
import os
import time
import uuid

from mpi4py import MPI

from .case import load_case
from .errors import InputError
from .interrupt import StopRequests, held_signals
from .mesh import case_mesh
from .output import (CheckpointError, FieldWriter, Summary, atomic_write_json, line_profile, read_checkpoint,
                     summary_sentence, write_checkpoint)
from .output.walls import WallDiagnostics
from .preview import preflight, run_end_time
from .problem import TwoFluidProblem
from .progress import Progress
from .restart import end_time_of, find_restart, record, stored_case_toml
from .run_folder import check_folder, clear_folder
from .shares import StabilisationShares, record as record_shares
from .steady import SteadyJudge
from .strategies import MonolithicNewton
from .timestepping import PseudoTime, TimeStepper

UNITS = {"eps_s": "1", "u_s": "m/s", "theta_t": "m^2/s^2", "theta_r": "m^2/s^2", "u_g": "m/s", "p": "Pa"}
OUTPUT_NAME = {"p_g": "p"}   # case output names -> problem field names


def solver_options(case):
    """PETSc options over the preset's (solver.preset, applied by the strategy): solver.snes_*,
    then [solver.petsc]."""
    s = case.solver
    opts = {k: s[k] for k in ("snes_rtol", "snes_atol", "snes_max_it") if s.get(k) is not None}
    return {**opts, **dict(s.petsc or {})}


def _on_root(comm, fn):
    """fn() on rank 0, its result (or its error) on every rank: an error raised on rank 0 alone
    would leave the others waiting in the next collective call."""
    result = err = None
    if comm.rank == 0:
        try:
            result = fn()
        except InputError as ex:
            err = ("input", (ex.key, ex.value, ex.allowed))   # an InputError does not pickle
        except Exception as ex:
            err = ("other", f"on rank 0: {type(ex).__name__}: {ex}")
    result, err = comm.bcast((result, err), root=0)
    if err is not None:
        raise InputError(*err[1]) if err[0] == "input" else RuntimeError(err[1])
    return result


def _write_record(folder, case_toml, overwrite):
    """The run's folder (cleared first with --overwrite) and its case.toml (rank 0)."""
    if overwrite:
        clear_folder(folder)
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, "case.toml"), "w") as fh:
        fh.write(case_toml)


def restart_command(comm, folder):
    """The command that continues the run in ``folder``."""
    mpi = f"mpirun -n {comm.size} " if comm.size > 1 else ""
    return f"{mpi}fem-tfm run --restart {folder}"


def _free_earlier_runs(comm):
    """Destroy the PETSc objects of earlier runs in this process (a study's members), on every rank
    at once: Python's cycle collector hands them to PETSc's garbage (fem_tfm.solvers) at moments of
    each rank's own; here every rank collects, and PETSc destroys what all ranks hold. Collective."""
    import gc

    from petsc4py import PETSc

    gc.collect()
    PETSc.garbage_cleanup(comm)


def run_case(path=None, overrides=(), output=None, end_time=None, restart=None, overwrite=False, log=print):
    """Run the case file ``path``, or continue the run of ``restart`` (an output or checkpoint
    folder; ``path`` is then not read); returns the Summary. Every refusal is an InputError raised
    before the folder is touched. Collective."""
    comm = MPI.COMM_WORLD
    _free_earlier_runs(comm)
    overrides = list(overrides)
    if restart:
        r = _on_root(comm, lambda: find_restart(restart, overrides))
        case, source, run_id, end = r.case, r.case.source, r.extra.get("run_id"), end_time_of(r, end_time)
        set_folder = any(o.split("=", 1)[0].strip() == "output.folder" for o in overrides)
        folder = os.path.abspath(output or (case.output.folder if set_folder else r.folder))
    else:
        if path is None:
            raise InputError("case", None, "a case file (or --restart DIR)")
        case, source, run_id = load_case(path, overrides), os.path.abspath(path), comm.bcast(uuid.uuid4().hex)
        end = run_end_time(case, end_time)
        folder = os.path.abspath(output or case.output.folder)
    verdict = _on_root(comm, lambda: check_folder(folder, run_id if restart else None, overwrite,
                                                  r.checkpoint if restart else None))
    progress = Progress(comm, case.output.progress_interval, write=None if log is print else log)
    say = progress.say
    steady = case.physics.steady
    say(f"{case.source}: " + (f"restart from {r.checkpoint} at t = {r.t:.6g} s (step {r.step})" if restart
                              else "new run") + f", output in {folder}")
    if restart and path:
        say(f"  (the case is the checkpoint's; {path} is not read)")
    with held_signals(comm, "building the mesh"), progress.phase("building the mesh"):
        tagged = case_mesh(case)
    preflight(case, tagged, end_time=end, start_time=r.t if restart else 0.0, warn=say)   # = fem-tfm check
    with held_signals(comm, "compiling the forms"), progress.phase("compiling forms (cached after the first run)"):
        t0 = time.perf_counter()
        problem = TwoFluidProblem(case, tagged)
        problem.use(MonolithicNewton.of_problem(problem, solver_options(case)))
        shares = StabilisationShares(problem)
        jit = time.perf_counter() - t0     # forms are compiled when the strategy is built
    summary = Summary(comm, case=source, ranks=comm.size)
    pseudo = PseudoTime.of_case(case) if steady else None
    t, step, dt, control_state = 0.0, 0, (pseudo or case.time).dt, {}
    if restart:
        try:
            _, t, step, extra = read_checkpoint(r.checkpoint, tagged.mesh, problem.checkpoint_functions())
        except CheckpointError as err:
            raise InputError("--restart", restart, f"a checkpoint of this case's mesh and fields ({err})") from None
        problem.resume(extra.get("dt_previous"), extra.get("dt_older"))
        summary.restore(extra["summary"])
        # the stored next dt, within a dt_max that --set may have lowered on this restart
        dt, control_state = min(extra.get("dt", dt), (pseudo or case.time).dt_max), extra.get("dt_control", {})
    else:
        summary.set(solids_volume_initial=problem.solids_volume(), solids_volume_net_inflow=0.0)
    # the restart is possible: now the run's record
    case_toml = stored_case_toml(case, end, folder)
    _on_root(comm, lambda: _write_record(folder, case_toml, verdict == "overwrite"))
    progress.open_log(folder, append=verdict == "continue")
    summary.add_time("jit", jit)
    summary.set(run_id=run_id)
    summary.set_dofs(problem.dofs())
    names = [OUTPUT_NAME.get(k, k) for k in case.output.fields]
    writer = FieldWriter(comm, folder, {k: problem.fields[k] for k in names}, units={k: UNITS[k] for k in names},
                         fmt=("xdmf", "vtk") if case.output.format == "both" else case.output.format,
                         restart_time=t if restart else None)   # a restart continues the series
    walls = WallDiagnostics(problem, folder, restart_time=t if restart else None)   # walls.json
    writer.write(t)
    walls.write(t)
    state = {"step": step, "net_inflow": summary.values.get("solids_volume_net_inflow") or 0.0}
    residual0 = (extra["residual0"] if restart else problem.steady_residual_norm()) if steady else None
    judge = SteadyJudge(problem, residual0, say) if steady else None
    say(f"{problem.dofs()} dofs on {comm.size} rank(s), " + (f"steady state by pseudo-time stepping from dt = "
                                                             f"{dt:g} s" if steady else f"t = {t:g} -> {end:g} s"))

    def record_history(t_now):
        """summary.json's "history" (the bed's pressure drop, weight per area and height) and
        "stabilisation_shares" (fem_tfm.shares)."""
        record_shares(summary, t_now, shares())
        d = problem.bed_diagnostics()
        if d is not None:
            h = summary.values.setdefault("history", {"t": [], **{k: [] for k in d}})
            h["t"].append(t_now)
            for k, x in d.items():
                h[k].append(x)

    if not restart:
        record_history(t)
    interval = case.output.interval

    def next_output_after(t_now):
        """The first multiple of output.interval after t_now (t_now itself counts as reached)."""
        return (math.floor(t_now / interval * (1 + 1e-9)) + 1) * interval

    state["next_output"] = next_output_after(t) if interval else None

    def output_due(t_new):
        """Fields are written every output.interval of time, or every output.every_n_steps steps."""
        if not interval:
            return state["step"] % case.output.every_n_steps == 0
        if t_new < state["next_output"] * (1 - 1e-9):
            return False
        state["next_output"] = next_output_after(t_new)
        return True

    def on_accept(t_new, dt, its, residuals):
        state["step"] += 1
        state["net_inflow"] -= problem.solids_outflow_rate() * dt
        due = output_due(t_new)
        if due:
            with summary.timed("output"):
                writer.write(t_new)
                walls.write(t_new)
                summary.observe_fields(eps_s=problem.fields["eps_s"], theta_t=problem.fields["theta_t"])
                record_history(t_new)
                summary.write(folder)
        progress.step(t_new, dt, state["step"], its, problem.linear_iterations, force=due,
                      note=f"fields written; Newton residual {residuals[0]:.2e} -> {residuals[-1]:.2e}" if due else "")
        if state["step"] % case.output.checkpoint_every == 0:
            checkpoint(t_new)

    def checkpoint(t_now):
        """Everything a restart needs: the unknowns (and the older states of BDF2 and the error
        estimate), the summary so far, the next dt and the step controller's state, the steady
        residual scale, the last steps' dt and the case as run."""
        with summary.timed("checkpoint"):
            state["checkpointed"] = state["step"]
            write_checkpoint(os.path.join(folder, "checkpoints"), tagged.mesh, problem.checkpoint_functions(), t_now,
                             state["step"], extra={"summary": summary.state(), "dt": stepper.next_dt,
                                                   "dt_control": stepper.control.state(), "residual0": residual0,
                                                   "dt_previous": problem.dt_previous,
                                                   "dt_older": problem.history.dt_older,
                                                   **record(case_toml, run_id, source)})
            stop.checkpointed()

    def after_step(t_new):
        """Collective, after every accepted step: stop on a signal, checkpoint by the wall clock,
        judge a steady state."""
        stopped, due = stop.poll()
        if due and state.get("checkpointed") != state["step"]:
            checkpoint(t_new)
        if stopped:
            return "interrupted"
        if not steady:
            return None
        verdict = judge.check(state["step"])
        summary.set(steady_residual_ratio=judge.ratio)
        return verdict

    def on_reject(t_at, dt, why):
        summary.write(folder)   # a run killed while it struggles still says why
        return "interrupted" if stop.poll()[0] else None

    stepper = TimeStepper(problem, cfg=pseudo, log=say, summary=summary)
    stepper.control.restore(control_state)
    problem.newton_monitor = progress.newton
    summary.write(folder)       # "running" from the start, before the first output
    progress.start_stepping(t, end if end is not None else math.inf)
    with StopRequests(comm, case.output.checkpoint_wall_interval) as stop:
        try:
            status, t = stepper.run(t, end if end is not None else pseudo.end_time, dt=dt, on_accept=on_accept,
                                    on_reject=on_reject, stop=after_step, on_try=progress.trying)
        except BaseException as err:   # a second Ctrl-C, or a bug: the summary still says so
            summary.finish("interrupted" if isinstance(err, KeyboardInterrupt) else "failed",
                           f"aborted at t = {summary.t_reached:g} s ({type(err).__name__}): no checkpoint of "
                           f"this moment; {restart_command(comm, folder)} continues from the last one")
            summary.write(folder)
            progress.close()   # run.log (the field files are closed collectively only on the normal path)
            raise
    if steady and isinstance(status, str) and status.startswith("failed"):
        status = judge.verdict(("failed", status[len("failed"):].lstrip(": ")))
    status, message = (status, None) if isinstance(status, str) else status
    if status.startswith("failed"):
        status, message = "failed", message or status
    if t > writer.times[-1]:
        writer.write(t)        # the final state, unless just written
        walls.write(t)
        record_history(t)
    writer.close()
    if tagged.mesh.topology.dim == 1:
        walls = [(name, tagged.facet_tags.find(tagged.facet_tag(name))) for name in (case.walls or {})]
        profile = line_profile(problem.fields, walls)
        if comm.rank == 0:
            atomic_write_json(os.path.join(folder, "profile.json"), profile)
    summary.observe_fields(eps_s=problem.fields["eps_s"], theta_t=problem.fields["theta_t"])
    assembly = problem.strategy.assembly_time_s   # residual and Jacobian assembly inside Newton
    summary.add_time("assembly", assembly)       # added: a restarted run keeps the time before
    summary.add_time("solve", stepper.solve_time_s - assembly)   # the linear algebra of Newton
    # the same split in CPU seconds of rank 0's process: on a shared machine less noisy than the wall time
    summary.add_time("assembly_cpu", problem.strategy.assembly_cpu_s)
    summary.add_time("solve_cpu", stepper.solve_cpu_s - problem.strategy.assembly_cpu_s)
    summary.set(solids_volume_final=problem.solids_volume(), solids_volume_net_inflow=state["net_inflow"])
    if status == "interrupted":
        message = (f"interrupted by a signal at t = {t:.6g} s (step {state['step']}); continue with: "
                   f"{restart_command(comm, folder)}")
    summary.finish("completed" if status in ("completed", "steady") else status, message)
    if state.get("checkpointed") != state["step"]:
        checkpoint(t)   # the end state, to continue later (unless it was just written)
    summary.write(folder)
    if message:
        say(message)
    say(summary_sentence(summary.as_dict()) + f"; summary in {os.path.join(folder, 'summary.json')}")
    progress.close()
    return summary
