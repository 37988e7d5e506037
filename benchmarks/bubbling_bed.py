"""The bubbling bed over seconds of physical time (issue 4): run, pictures, bubbles, checks.

What it does. Runs ``cases/fluidised_bed.toml`` (``--case``) on ``--ranks`` MPI ranks to
``--end-time`` on the case's mesh (or at ``--cell-size``), resuming from the last checkpoint of
an earlier run in the same folder when ``--resume`` is given (a killed benchmark loses nothing). Then it
draws the eps_s strip over the bubbling period (``--strip-from`` to the end, or all the outputs
of a run that stopped before it: ``report_from``; the field series joined across a resume,
eps_s.png) and the bed history,
finds the bubbles in every snapshot (fem_tfm.bubbles: connected cells with eps_s < 0.2 not
connected to the freeboard) and writes ``DIR/bubbling_bed.json``:

- the run: status, time reached, wall seconds and seconds per simulated second, steps, rejected
  steps, Newton iterations, dt (min, median, max) and the time split, dofs, ranks, load;
- the acceptance checks: eps_s within [0, eps_max), Theta_t > 0, the solids volume balance (the
  net inflow is zero), and the pressure drop against the bed weight per area once fluidised
  (t >= ``--fluidised-after``: mean and largest deviation);
- the bubbles: snapshots with a bubble, the most at once, the mean equivalent diameter and the
  mean and median rise velocity over 0.03 s;
- the observables (fem_tfm.observables, docs/observables.md) over the same window with their 95 %
  confidence intervals: bed expansion, the eps_s height profile, the pressure drop's mean,
  standard deviation and dominant frequency, the bubble size and rise velocity distributions.

    .venv/bin/python benchmarks/bubbling_bed.py [--ranks 2] [--cell-size 0.015] [--end-time 2]
        [--out benchmarks/results/bubbling_bed] [--resume] [--set KEY=VALUE ...]

The summary.json of the run keeps the full dt history and the rejected steps with their reasons.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from provenance import git_revision, provenance

REPO = Path(__file__).resolve().parent.parent
VENV_BIN = REPO / ".venv" / "bin"


def run(case, out, ranks, cell_size, end_time, overrides, resume):
    """fem-tfm run under the venv's mpirun; returns the process's exit status."""
    command = [str(VENV_BIN / "fem-tfm"), "run", str(case), "--output", str(out), "--end-time", f"{end_time:g}"]
    if cell_size is not None:
        command += ["--set", f"mesh.parameters.cell_size={cell_size:g}"]
    for o in overrides:
        command += ["--set", o]
    from fem_tfm.output import latest_checkpoint

    # the run continues from its folder (the case is the checkpoint's), or replaces the folder's run
    command += ["--restart", str(out)] if resume and latest_checkpoint(str(out / "checkpoints")) else ["--overwrite"]
    if ranks > 1:
        command = [str(VENV_BIN / "mpirun"), "-n", str(ranks), *command]
    env = {**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")}
    print(" ".join(command), flush=True)
    return subprocess.run(command, cwd=REPO, env=env).returncode


def report(out, strip_from, fluidised_after, eps_max):
    """The checks and the bubble statistics of a finished (or stopped) run in ``out``."""
    from fem_tfm.bubbles import bubble_statistics
    from fem_tfm.plots import plot_run
    from fem_tfm.timestepping import EPS_TOLERANCE

    s = json.loads((out / "summary.json").read_text())
    dts = [dt for _, dt in s.get("dt_history", [])]
    h = s.get("history") or {}
    ratios = [p / w for t, p, w in zip(h.get("t", []), h.get("pressure_drop", []), h.get("bed_weight_per_area", []))
              if t >= fluidised_after and w]
    wall, t = s["wall_time_s"], s["t_reached"]
    result = {
        "status": s["status"], "message": s.get("message"), "t_reached": t, "ranks": s["ranks"], "dofs": s["dofs"],
        "wall_time_s": wall, "wall_s_per_simulated_s": wall / t if t else None, "steps": s["steps"],
        "rejected_steps": s["rejected_steps"], "restarts": s.get("restarts"),
        "newton_iterations_mean": s["newton_iterations_mean"], "newton_iterations_max": s["newton_iterations_max"],
        "dt_min": min(dts, default=None), "dt_median": statistics.median(dts) if dts else None,
        "dt_max": max(dts, default=None),
        "time_split_s": {k: s.get(f"{k}_time_s") for k in ("assembly", "solve", "output", "checkpoint", "jit")},
        "checks": {
            "eps_s_range": [s["eps_s_min"], s["eps_s_max"]],
            # round-off below 0 is allowed as the stepper allows it (timestepping.EPS_TOLERANCE)
            "eps_s_within_bounds": s["eps_s_min"] >= -EPS_TOLERANCE and s["eps_s_max"] < eps_max,
            "theta_t_min": s["theta_t_min"], "theta_t_positive": s["theta_t_min"] > 0,
            "solids_volume_balance_error_relative": s.get("solids_volume_balance_error_relative"),
            "solids_net_inflow": s.get("solids_volume_net_inflow"),
            "pressure_drop_over_weight_after": fluidised_after,
            "pressure_drop_over_weight_mean": statistics.fmean(ratios) if ratios else None,
            "pressure_drop_over_weight_max_deviation": max((abs(r - 1) for r in ratios), default=None),
        },
    }
    # a run that stopped before --strip-from (a failed one) is reported over all its outputs instead:
    # its JSON, with the reason it stopped, is the result to keep
    window = strip_from if t >= strip_from else 0.0
    result["report_from"] = window
    # fields.xdmf: the whole series, a resumed run's segments joined
    result["bubbles"] = bubble_statistics(str(out), t_min=window)
    result["observables"] = observables(out, window)
    result["mirror_asymmetry"] = mirror_asymmetry(out)
    result["pictures"] = plot_run(str(out), ["eps_s"], 10, t_range=(window, None))   # eps_s.png, history.png
    return result


#: the bed's statistical observables of fem_tfm.observables (docs/observables.md), over t >= --strip-from
BED_OBSERVABLES = ("bed_expansion", "eps_s_height_profile", "pressure_drop_mean", "pressure_drop_std",
                   "pressure_drop_frequency", "bubble_diameter", "bubble_rise_velocity")


def observables(out, t_from):
    """{name: Measurement.as_dict() with the warnings it gave} of BED_OBSERVABLES over t >= t_from,
    or {"error": why} where the run does not allow one (too few bubbles, too short a window)."""
    import warnings

    from fem_tfm.errors import InputError
    from fem_tfm.observables import get
    from fem_tfm.observables.statistics import CorrelationWarning

    found = {}
    for name in BED_OBSERVABLES:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", CorrelationWarning)   # a batch shorter than the correlation
            try:
                found[name] = get(name).evaluate(str(out), t_from=t_from).as_dict()
            except InputError as err:
                found[name] = {"error": str(err)}
        found[name]["warnings"] = [str(w.message) for w in caught if issubclass(w.category, CorrelationWarning)]
    return found


def mirror_asymmetry(out):
    """[[t, A]] over every eps_s snapshot: A = ||eps(x) - eps(W - x)|| / (2 ||eps - mean||), the norms
    over the cells (equal cells), each cell paired with its mirror image in the mid-plane by its
    centre. 0 for a symmetric bed, about 1 for uncorrelated halves."""
    import numpy as np
    from scipy.spatial import cKDTree

    from fem_tfm.output.series import FieldSeries

    result = []
    with FieldSeries(str(out)) as series:
        for i in series.indices():
            x, cells, _ = series.mesh(i)      # each output time has its own mesh (a restart may repartition)
            centres = x[cells].mean(axis=1)[:, :2]
            lo, hi = x[:, 0].min(), x[:, 0].max()
            mirrored = np.column_stack([lo + hi - centres[:, 0], centres[:, 1]])
            dist, partner = cKDTree(centres).query(mirrored)
            if dist.max() > 1e-9 * (hi - lo):
                raise ValueError("the mesh is not mirror-symmetric: no mirror cell for some cells")
            e = series.values("eps_s", i)[:, 0]
            spread = np.linalg.norm(e - e.mean())
            result.append([series.times[i], float(np.linalg.norm(e - e[partner]) / (2 * spread)) if spread else 0.0])
    return result


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", type=Path, default=REPO / "cases" / "fluidised_bed.toml")
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--cell-size", type=float, help="mesh cell size (m; default: the case's); the peer's is 0.005")
    ap.add_argument("--end-time", type=float, default=2.0)
    ap.add_argument("--strip-from", type=float, default=1.0, help="first time of the strip and the bubble count")
    ap.add_argument("--fluidised-after", type=float, default=0.5, help="pressure-drop check from this time (s)")
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results" / "bubbling_bed")
    ap.add_argument("--resume", action="store_true", help="continue from the folder's last checkpoint")
    ap.add_argument("--report-only", action="store_true", help="analyse the folder's run without running")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a case value")
    args = ap.parse_args()
    if args.ranks < 1 or (args.cell_size is not None and args.cell_size <= 0) or args.end_time <= 0:
        ap.error("--ranks must be >= 1, --cell-size and --end-time > 0")
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    load, revision = os.getloadavg(), git_revision()
    t0 = time.perf_counter()
    rc = 0 if args.report_only else run(args.case, out, args.ranks, args.cell_size, args.end_time, args.set,
                                        args.resume)
    from fem_tfm.case import load_case
    from fem_tfm.output import summary_sentence

    ran = load_case(str(out / "case.toml"))
    result = {"benchmark": "bubbling_bed", "case": str(args.case), "cell_size_m": ran.mesh.parameters.cell_size,
              "end_time": args.end_time, "exit_status": rc, "process_wall_s": time.perf_counter() - t0,
              "provenance": provenance(load_start=load, revision=revision),
              **report(out, args.strip_from, args.fluidised_after, ran.particles.eps_max)}
    (out / "bubbling_bed.json").write_text(json.dumps(result, indent=1) + "\n")
    c, b = result["checks"], result.get("bubbles") or {}
    print(f"{summary_sentence(json.loads((out / 'summary.json').read_text()))}; "
          f"pressure drop / weight after {args.fluidised_after:g} s: mean "
          f"{c['pressure_drop_over_weight_mean'] or float('nan'):.3f}, max deviation "
          f"{c['pressure_drop_over_weight_max_deviation'] or float('nan'):.3f}; bubbles in "
          f"{b.get('snapshots_with_bubbles')} of {b.get('snapshots')} snapshots (at most {b.get('max_bubbles')}); "
          f"written {out / 'bubbling_bed.json'}")
    return 0 if result["status"] == "completed" else 1


if __name__ == "__main__":
    sys.exit(main())
