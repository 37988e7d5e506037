"""Cost of the linear algebra against the number of unknowns: solver presets on the bubbling bed.

    .venv/bin/python benchmarks/solver_scaling.py [--cell-sizes 0.02 0.01 0.005 0.0025] \
        [--steps 20 20 10 4] [--dt 5e-5] [--presets direct_mumps newton_krylov] [--variant NAME:KEY=VALUE,...] \
        [--ranks 1] [--out benchmarks/results/solver_scaling] [--set KEY=VALUE] [--doc | --render]

Runs ``cases/fluidised_bed.toml`` with the H(div)/DG family and no artificial viscosity
(``discretisation.family = "hdiv_dg"``, ``stabilisation.upwind_viscosity = 0``) from its packed start,
``--steps`` fixed steps of ``--dt`` (``time.adaptive = false``: every preset attempts the same
steps; one count for all cell sizes or one per size) at each cell size, each preset in its own ``fem-tfm run`` (one after another, on the same
machine), and reads each run's summary.json: unknowns, steps, Newton and Krylov iterations, the
assembly time (residuals and Jacobians, inside Newton) and the rest of Newton (the linear algebra).
A ``--variant NAME:KEY=VALUE,...`` is a preset with case overrides, e.g.
``upper:solver.preset=newton_krylov,solver.petsc.pc_fieldsplit_schur_fact_type=upper``.

Writes ``OUT/solver_scaling.json`` (per run: the counts, the times, seconds per attempted step and
per Newton iteration, Krylov iterations per Newton iteration; per preset the log-log slope of those
costs against the unknowns, least squares over the cell sizes; the machine load at the start and
end, provenance.py) and ``OUT/solver_scaling.png`` (the costs against the unknowns, log-log). The
costs are CPU seconds of rank 0's process (summary.json's ``*_cpu_time_s``, one thread per rank),
which other programs on a shared machine disturb much less than the wall clock; the wall seconds
are recorded beside them. Compare the presets' ratios at one size, the slopes and the iteration
counts. ``--doc`` also writes docs/data/solver-scaling.json, docs/figures/solver-scaling.png and the
table in docs/numerics.md ("Linear solvers"); ``--render`` redraws that table from the data.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import docgen
from provenance import provenance

REPO = Path(__file__).resolve().parent.parent
CASE = REPO / "cases" / "fluidised_bed.toml"
DOC = REPO / "docs" / "numerics.md"
NAME = "solver-scaling"
BIN = Path(sys.executable).parent
FAMILY = ["discretisation.family=hdiv_dg", "stabilisation.upwind_viscosity=0"]


def run_one(h, dt, steps, overrides, ranks, folder):
    """One fem-tfm run of ``steps`` fixed steps at cell size h; its summary's numbers."""
    sets = FAMILY + [f"mesh.parameters.cell_size={h}", "time.adaptive=false", f"time.dt={dt}",
                     f"output.interval={steps * dt}", f"output.checkpoint_every={10 * steps}"] + list(overrides)
    cmd = [str(BIN / "fem-tfm"), "run", str(CASE), "--output", str(folder), "--end-time", repr(steps * dt),
           "--overwrite"]
    for o in sets:
        cmd += ["--set", o]
    if ranks > 1:
        cmd = [str(BIN / "mpirun"), "-n", str(ranks), *cmd]
    # one thread per rank: the CPU times below are then one core's
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    summary = folder / "summary.json"
    if not summary.exists():
        raise RuntimeError(f"{' '.join(cmd)} wrote no summary:\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}")
    s = json.loads(summary.read_text())
    attempted = s["steps"] + s["rejected_steps"]
    newton = s["newton_iterations_total"]
    linear_s, assembly_s = s["solve_time_s"], s["assembly_time_s"]
    linear_cpu, assembly_cpu = s["solve_cpu_time_s"], s["assembly_cpu_time_s"]
    return {"cell_size": h, "dofs": s["dofs"], "status": s["status"], "steps": s["steps"],
            "rejected_steps": s["rejected_steps"], "newton_iterations": newton,
            "krylov_iterations": s["linear_iterations_total"], "assembly_s": assembly_s, "linear_s": linear_s,
            "s_per_attempted_step": (assembly_s + linear_s) / max(attempted, 1),
            "s_per_newton_iteration": (assembly_s + linear_s) / max(newton, 1),
            "linear_s_per_newton_iteration": linear_s / max(newton, 1),
            "krylov_per_newton_iteration": s["linear_iterations_total"] / max(newton, 1),
            "assembly_cpu_s": assembly_cpu, "linear_cpu_s": linear_cpu,
            "cpu_s_per_attempted_step": (assembly_cpu + linear_cpu) / max(attempted, 1),
            "cpu_s_per_newton_iteration": (assembly_cpu + linear_cpu) / max(newton, 1),
            "linear_cpu_s_per_newton_iteration": linear_cpu / max(newton, 1)}


def slope(rows, key):
    """The least-squares slope of log(key) against log(dofs)."""
    pts = [(math.log(r["dofs"]), math.log(r[key])) for r in rows if r[key] > 0]
    if len(pts) < 2:
        return None
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


#: the costs fitted against the unknowns: CPU seconds of rank 0 (time.process_time, little disturbed
#: by other programs on a shared machine) and, beside them, wall seconds
COSTS = ("cpu_s_per_attempted_step", "cpu_s_per_newton_iteration", "linear_cpu_s_per_newton_iteration")
WALL_COSTS = ("s_per_attempted_step", "s_per_newton_iteration", "linear_s_per_newton_iteration")


def figure(results, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(COSTS), figsize=(4.2 * len(COSTS), 3.8))
    for ax, key in zip(axes, COSTS):
        for name, res in results.items():
            rows = res["runs"]
            s = res["slopes"][key]
            ax.loglog([r["dofs"] for r in rows], [r[key] for r in rows], "o-",
                      label=f"{name} (slope {s:.2f})" if s is not None else name)
        ax.set_xlabel("unknowns")
        ax.set_ylabel(key.replace("_", " ").replace("s per", "s /"))
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("bubbling bed, hdiv_dg, fixed dt: CPU seconds against unknowns", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def variants(args):
    out = {p: [f"solver.preset={p}"] for p in args.presets}
    for v in args.variant:
        name, _, sets = v.partition(":")
        out[name] = [s for s in sets.split(",") if s]
    return out


def render(record):
    """The docs/numerics.md block: per preset and cell size the counts and costs, then the slopes."""
    g, d = docgen.g, record["data"]
    rows = []
    for name, res in d["results"].items():
        for r in res["runs"]:
            rows.append([name, g(1e3 * r["cell_size"], 3), r["dofs"], r["status"], r["steps"], r["newton_iterations"],
                         g(r["krylov_per_newton_iteration"], 3), g(r["cpu_s_per_attempted_step"], 3),
                         g(r["cpu_s_per_newton_iteration"], 3), g(r["linear_cpu_s_per_newton_iteration"], 3),
                         g(r["assembly_cpu_s"] / max(r["assembly_cpu_s"] + r["linear_cpu_s"], 1e-300), 2)])
    slopes = [[name, *(g(res["slopes"][k], 3) for k in COSTS), g(res["slopes"]["s_per_attempted_step"], 3)]
              for name, res in d["results"].items()]
    steps = ", ".join(f"{g(1e3 * float(h), 3)} mm: {n}" for h, n in d["steps"].items())
    lines = [docgen.table(["preset", "cell (mm)", "unknowns", "status", "steps", "Newton", "Krylov per Newton",
                           "CPU s per step", "CPU s per Newton", "linear CPU s per Newton", "assembly share"], rows),
             "",
             docgen.table(["preset", "slope: per step", "per Newton iteration", "linear per Newton",
                           "per step (wall)"], slopes),
             "",
             f"Fixed steps of {docgen.e(d['dt'])} s from the packed start ({steps}), {d['ranks']} rank(s), "
             f"`{' '.join('--set ' + o for o in d['overrides'])}`; CPU seconds of rank 0 in Newton (assembly and "
             "linear algebra), the slopes least squares of log cost against log unknowns. Picture: "
             "[figures/solver-scaling.png](figures/solver-scaling.png).", "", docgen.stamp(record)]
    return {NAME: "\n".join(lines)}


def blocks():
    """The doc's generated block, drawn from the committed data only (tests/test_docs.py)."""
    return render(docgen.read_data(NAME))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cell-sizes", type=float, nargs="+", default=[0.02, 0.01, 0.005, 0.0025])
    ap.add_argument("--steps", type=int, nargs="+", default=[20, 20, 10, 4])
    # 5e-5 s: the packed start's second step at 1e-4 s takes 23 Newton iterations on 5 mm cells
    ap.add_argument("--dt", type=float, default=5e-5)
    ap.add_argument("--presets", nargs="*", default=["direct_mumps", "newton_krylov"])
    ap.add_argument("--variant", action="append", default=[], help="NAME:KEY=VALUE,... (case overrides)")
    ap.add_argument("--ranks", type=int, default=1)
    ap.add_argument("--set", action="append", default=[], help="a case override for every run")
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "results" / "solver_scaling"))
    ap.add_argument("--doc", action="store_true", help="also write docs/data/solver-scaling.json, its figure and table")
    ap.add_argument("--render", action="store_true", help="only redraw the docs/numerics.md table from docs/data")
    args = ap.parse_args(argv)
    if args.render:
        for block, body in blocks().items():
            docgen.replace_block(DOC, block, body)
        return
    steps = args.steps * len(args.cell_sizes) if len(args.steps) == 1 else args.steps
    if len(steps) != len(args.cell_sizes):
        ap.error("--steps: one count, or one per cell size")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    load_start = os.getloadavg()
    runs = variants(args)
    results = {name: {"overrides": sets, "runs": []} for name, sets in runs.items()}
    with tempfile.TemporaryDirectory() as tmp:
        for h, n in zip(args.cell_sizes, steps):
            for name, sets in runs.items():
                row = run_one(h, args.dt, n, sets + args.set, args.ranks, Path(tmp) / f"{name}-{h}")
                row["load"] = list(os.getloadavg())
                results[name]["runs"].append(row)
                print(f"{name:>16} h = {h:g} m: {row['dofs']} unknowns, {row['status']}, "
                      f"{row['newton_iterations']} Newton, {row['krylov_per_newton_iteration']:.1f} Krylov/Newton, "
                      f"{row['cpu_s_per_attempted_step']:.3g} CPU s/step ({row['s_per_attempted_step']:.3g} wall), "
                      f"{row['linear_cpu_s_per_newton_iteration']:.3g} CPU s linear/Newton (load {row['load'][0]:.1f})",
                      flush=True)
    for res in results.values():
        res["slopes"] = {k: slope(res["runs"], k) for k in COSTS + WALL_COSTS}
    command = " ".join(["benchmarks/solver_scaling.py", *(argv if argv is not None else sys.argv[1:])])
    data = {"dt": args.dt, "steps": dict(zip(map(str, args.cell_sizes), steps)), "ranks": args.ranks,
            "case": str(CASE.relative_to(REPO)), "overrides": FAMILY + args.set, "results": results}
    (out / "solver_scaling.json").write_text(json.dumps({"command": command, **data, "provenance": provenance(load_start)},
                                                        indent=1) + "\n")
    figure(results, out / "solver_scaling.png")
    if args.doc:
        figure(results, REPO / "docs" / "figures" / "solver-scaling.png")
        record = docgen.write_data(NAME, data, load_start=load_start, command=command)
        for block, body in render(record).items():
            docgen.replace_block(DOC, block, body)
    for name, res in results.items():
        print(f"{name:>16} slopes: " + ", ".join(f"{k} {v:.2f}" for k, v in res["slopes"].items() if v is not None))
    print(f"wrote {out / 'solver_scaling.json'} and solver_scaling.png")


if __name__ == "__main__":
    main()
