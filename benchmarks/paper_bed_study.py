"""The paper's wall-model study (issue 12, item 4): its 3 mm bed with each wall model, resumable,
then the time averages and the paper's figures side by side.

What it does. For each wall model of ``--models`` (default: the study's four, yang2017,
sinclair_jackson, johnson_jackson, no_slip) it runs ``cases/pseudo2d_bed_3mm.toml`` with that model
on both side walls in ``OUT/MODEL`` on ``--ranks`` MPI ranks to ``--end-time`` (default: the case's):

- skipped when the folder's summary.json says it completed at that time;
- continued from the folder's last checkpoint when there is one (a killed study loses at most the
  steps since its last checkpoint: the case writes one every 500 steps and every 10 min of wall
  clock);
- started otherwise.

Then, for every run that got beyond ``--average-from`` (the end of the start-up), it writes the time
averages over the rest (``fem-tfm average RUN --from T0``: ``RUN/averages.xdmf`` for ParaView and
``RUN/averages.json``), draws the paper's figures with the models side by side (``fem-tfm plot``
into ``OUT/figures``) and sets the paper's findings against them (benchmarks/paper_bed_findings.py:
``OUT/paper_bed_findings.json``). ``OUT/paper_bed_study.json`` holds, per model, the run's status, the time
reached, steps, rejected steps, wall seconds, seconds per simulated second and the averaged window,
with the provenance (git revision, machine load).

    .venv/bin/python benchmarks/paper_bed_study.py [--ranks 2] [--models yang2017,sinclair_jackson]
        [--end-time 6] [--average-from 1] [--average-arg=--OPTION=VALUE ...] [--out results/paper_bed]
        [--set KEY=VALUE ...] [--report-only]
"""
import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import paper_bed_findings
from bubbling_bed import REPO, VENV_BIN, run
from provenance import git_revision, provenance

CASE = REPO / "cases" / "pseudo2d_bed_3mm.toml"
MODELS = ("yang2017", "sinclair_jackson", "johnson_jackson", "no_slip")
SIDE_WALLS = ("left_wall", "right_wall")


def wall_overrides(model):
    return [f"walls.{w}.model={model}" for w in SIDE_WALLS]


def summary_of(folder):
    path = folder / "summary.json"
    return json.loads(path.read_text()) if path.exists() else None


def finished(folder, end_time):
    s = summary_of(folder)
    return s is not None and s.get("status") == "completed" and abs(s["t_reached"] - end_time) <= 1e-9 * end_time


def cli(*args):
    """``fem-tfm ARGS`` from the repository root; its exit status."""
    command = [str(VENV_BIN / "fem-tfm"), *map(str, args)]
    print(" ".join(command), flush=True)
    return subprocess.run(command, cwd=REPO).returncode


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--models", default=",".join(MODELS), help="comma-separated wall models (default: all four)")
    ap.add_argument("--end-time", type=float, help="simulated time of each run (s; default: the case's)")
    ap.add_argument("--average-from", type=float, default=1.0, help="first time averaged (s): the start-up ends")
    ap.add_argument("--out", type=Path, default=REPO / "results" / "paper_bed")
    ap.add_argument("--average-arg", action="append", default=[], metavar="--OPTION=VALUE",
                    help="an option of fem-tfm average, e.g. --average-arg=--heights=0.1,0.2 (repeatable)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a case value")
    ap.add_argument("--report-only", action="store_true", help="average and plot the folder's runs without running")
    args = ap.parse_args()
    from fem_tfm.case import load_case

    models = [m for m in args.models.split(",") if m]
    unknown = [m for m in models if m not in MODELS]
    if unknown or not models:
        ap.error(f"--models {args.models!r}: allowed a comma-separated choice of {', '.join(MODELS)}")
    end = args.end_time if args.end_time is not None else load_case(str(CASE), args.set).time.end_time
    if args.ranks < 1 or end <= 0 or not 0 <= args.average_from < end:
        ap.error(f"--ranks must be >= 1, --end-time > 0 and --average-from in [0, end time = {end:g})")
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    load, revision = os.getloadavg(), git_revision()
    rows, averaged = {}, []
    for m in models:
        folder = out / m
        if not args.report_only and not finished(folder, end):
            t0 = time.perf_counter()
            rc = run(CASE, folder, args.ranks, None, end, args.set + wall_overrides(m), resume=True)
            print(f"{m}: exit status {rc} after {time.perf_counter() - t0:.0f} s", flush=True)
        s = summary_of(folder)
        if s is None:
            rows[m] = {"status": "not run"}
            continue
        rows[m] = {k: s.get(k) for k in ("status", "t_reached", "steps", "rejected_steps", "restarts", "ranks",
                                          "dofs", "wall_time_s", "eps_s_min", "eps_s_max", "theta_t_min")}
        rows[m]["wall_s_per_simulated_s"] = s["wall_time_s"] / max(s["t_reached"] - s.get("t_start", 0.0), 1e-300)
        if s["t_reached"] > args.average_from:
            rc = cli("average", folder, "--from", args.average_from, *args.average_arg)
            rows[m]["average_exit_status"] = rc
            if rc == 0:
                rows[m]["averaged"] = [args.average_from, s["t_reached"]]
                averaged.append((m, folder / "averages.json"))
    if averaged:
        labels = sum((["--label", m] for m, _ in averaged), [])
        cli("plot", *[p for _, p in averaged], "--out", out / "figures", *labels)
        paper_bed_findings.report(out)      # the paper's findings against the averages
    result = {"benchmark": "paper_bed_study", "case": str(CASE.relative_to(REPO)), "end_time": end,
              "average_from": args.average_from, "overrides": args.set, "models": rows,
              "provenance": provenance(load_start=load, revision=revision)}
    (out / "paper_bed_study.json").write_text(json.dumps(result, indent=1) + "\n")
    for m, r in rows.items():
        print(f"{m}: {r['status']}" + (f" at t = {r['t_reached']:.4g} s, {r['steps']} steps, "
                                      f"{r['wall_s_per_simulated_s']:.0f} s per simulated s" if "steps" in r else ""))
    print(f"written {out / 'paper_bed_study.json'}" + (f", pictures in {out / 'figures'}" if averaged else ""))
    return 0 if all(r["status"] == "completed" for r in rows.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
