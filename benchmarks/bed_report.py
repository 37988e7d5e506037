"""The numbers and pictures of docs/fluidised-bed.md, from committed runs of benchmarks/bubbling_bed.py.

A bed run over 2 s takes minutes to an hour on 2 cores, so ``make docs`` does not rerun it: the
benchmark's result (``DIR/bubbling_bed.json``, with the git revision and the machine load) is
collected into ``docs/data/bed-NAME.json`` and its pictures into ``docs/figures/``, and the tables
of docs/fluidised-bed.md are drawn from every collected run.

    .venv/bin/python benchmarks/bed_report.py --collect benchmarks/results/bed_20mm --name 20mm-2ranks
    .venv/bin/python benchmarks/bed_report.py            # redraw the doc's blocks from docs/data/bed-*.json

``make bed-docs`` runs the 20 mm bed on 2 ranks and collects it (``BED_DOCS_ARGS`` picks another).
The table: status, wall time (and per simulated second), steps and rejected steps, Newton
iterations, dt, the time split, eps_s range, Theta_t minimum, the solids volume balance, the
pressure drop over the bed weight per area once fluidised, the bubbles of the second second and
the mirror asymmetry; for reference, Davidson's isolated-bubble rise velocity 0.711 sqrt(g D) at
the mean bubble diameter and the slug velocity 0.35 sqrt(g W).
"""
import json
import math
import shutil
import tomllib
from pathlib import Path

import docgen

DOC = docgen.REPO / "docs" / "fluidised-bed.md"
FIGURES = docgen.REPO / "docs" / "figures"
G = 9.81


def collect(folder, name):
    """docs/data/bed-NAME.json from a finished bubbling_bed.py folder, and its two pictures."""
    from fem_tfm.case import load_case

    folder = Path(folder)
    result = json.loads((folder / "bubbling_bed.json").read_text())
    case = load_case(str(folder / "case.toml"), check_files=False)
    summary = json.loads((folder / "summary.json").read_text())
    history = summary.get("history") or {}
    weights = history.get("bed_weight_per_area") or [None]
    result["width_m"] = case.mesh.parameters.width
    result["cells"] = [round(case.mesh.parameters.width / case.mesh.parameters.cell_size),
                       round(case.mesh.parameters.height / case.mesh.parameters.cell_size)]
    result["bed_weight_per_area_pa"] = weights[-1]
    result["theta_min"] = case.discretisation.theta_min
    result["family"] = case.discretisation.family
    result["preset"] = case.solver.preset
    result["krylov_per_newton"] = (summary["linear_iterations_total"] / summary["newton_iterations_total"]
                                   if summary.get("newton_iterations_total") else None)
    shares = summary.get("stabilisation_shares") or {}
    result["stabilisation_shares"] = _shares_from(shares, SHARES_FROM)
    with open(folder / "case.toml", "rb") as f:
        written = tomllib.load(f)
    result["overrides"] = _overrides(case, result["provenance"].get("git_revision"), written)
    result["rejected_history"] = summary.get("rejected_history")
    provenance = result.pop("provenance")
    pictures = {}
    FIGURES.mkdir(parents=True, exist_ok=True)
    for kind, picture in (("strip", "eps_s.png"), ("history", "history.png")):   # fem-tfm plot's names
        target = FIGURES / f"fluidised-bed-{kind}-{name}.png"
        shutil.copyfile(folder / picture, target)
        pictures[kind] = str(target.relative_to(DOC.parent))
    result["pictures"] = pictures
    DATA = docgen.DATA
    DATA.mkdir(parents=True, exist_ok=True)
    sets = "".join(f" --set {k}={v}" for k, v in result["overrides"].items())
    record = {"name": f"bed-{name}", "command": f"benchmarks/bubbling_bed.py --ranks {result['ranks']} "
              f"--cell-size {result['cell_size_m']:g} --end-time {result['end_time']:g}{sets}",
              "provenance": provenance, "data": result}
    (DATA / f"bed-{name}.json").write_text(json.dumps(record, indent=1) + "\n")
    return record


#: shares are averaged over the output times from here (the bubbling bed, after its start-up)
SHARES_FROM = 1.0


def _shares_from(shares, t_from):
    """{name: {part: {"mean_l2": the mean over outputs t >= t_from of the L2 share, "max_l2", "max"}}}
    of summary.json's stabilisation_shares (fem_tfm.shares)."""
    t = shares.get("t") or []
    out = {}
    for name, parts in (shares.get("history") or {}).items():
        for part, h in parts.items():
            late = [v for ti, v in zip(t, h["l2"]) if ti >= t_from and v is not None]
            top = shares["run_max"][name][part]
            out.setdefault(name, {})[part] = {"mean_l2": sum(late) / len(late) if late else None,
                                              "max_l2": top["l2"], "max": top["max"]}
    return out


def _shipped_case(revision):
    """cases/fluidised_bed.toml as it was at ``revision`` (the run's), or as it is if git has no such
    revision: the recorded --set options then reproduce the run at its revision."""
    import subprocess
    import tempfile

    from fem_tfm.case import load_case

    path = docgen.REPO / "cases" / "fluidised_bed.toml"
    shown = subprocess.run(["git", "-C", str(docgen.REPO), "show", f"{revision}:cases/fluidised_bed.toml"],
                           capture_output=True, text=True) if revision else None
    if shown is None or shown.returncode != 0:
        return load_case(str(path), check_files=False)
    with tempfile.NamedTemporaryFile("w", suffix=".toml", dir=path.parent) as f:
        f.write(shown.stdout)
        f.flush()
        return load_case(f.name, check_files=False)


def _overrides(case, revision=None, written=None):
    """The run's discretisation family and stabilisation keys (and solver preset) that differ from
    the shipped case at the run's revision, as --set KEY=VALUE pairs (what makes it another variant
    of the bed). ``written``: the run's case.toml as read by tomllib; only the keys it holds are
    compared (a key added since the run has today's default in ``case``, not the run's value)."""
    shipped = _shipped_case(revision)
    out = {}
    for section in ("discretisation", "stabilisation"):
        ran, ships = getattr(case, section), getattr(shipped, section)
        keys = (written or {}).get(section, ran)
        out.update({f"{section}.{k}": v for k, v in ran.items() if k in keys and ships.get(k) != v})
    if case.solver.preset != shipped.solver.preset:
        out["solver.preset"] = case.solver.preset
    return out


def _variant(data):
    """What the header says of a run besides its mesh: its family (always: the shipped case's changed
    from taylor_hood to hdiv_dg at revision bf7fbec) and its stabilisation changes."""
    sets = {k: v for k, v in (data.get("overrides") or {}).items() if k not in ("discretisation.family", "solver.preset")}
    family, preset = data.get("family"), data.get("preset")
    words = (([f"family = {family}"] if family else []) + ([f"preset = {preset}"] if preset else [])
             + [f"{k.split('.')[1]} = {v}" for k, v in sets.items()])
    return "; " + ", ".join(words) if words else ""


def runs():
    return [json.loads(p.read_text()) for p in sorted(docgen.DATA.glob("bed-*.json"))]


def near(series, t):
    """The value of [[t, v], ...] at the time closest to t."""
    return min(series, key=lambda p: abs(p[0] - t))


def render(records):
    g = docgen.g
    if not records:
        return {"bed-runs": "No bed run is collected yet: `make bed-docs` runs one and collects it.",
                "bed-figures": ""}
    header = [""] + [f"{r['data']['cell_size_m'] * 1e3:g} mm ({r['data']['cells'][0]} × {r['data']['cells'][1]} "
                     f"cells, {r['data']['dofs']} dofs), {r['data']['ranks']} rank{'s' if r['data']['ranks'] > 1 else ''}"
                     f"{_variant(r['data'])}" for r in records]

    def row(label, f):
        return [label] + [f(r["data"]) for r in records]

    def split(d):
        s = d["time_split_s"]
        return (f"assembly {s['assembly']:.0f} s, linear algebra {s['solve']:.0f} s, output {s['output']:.1f} s"
                if s.get("assembly") is not None else "–")

    def bubbles(d):
        b = d.get("bubbles") or {}
        if not b.get("snapshots"):
            return "–"
        return (f"in {b['snapshots_with_bubbles']} of {b['snapshots']}, at most {b['max_bubbles']} at once; mean "
                f"equivalent diameter {b['mean_diameter_m'] * 1e3:.0f} mm; rise velocity (over {b['rise_velocity_interval_s']:.2g} s) mean "
                f"{g(b['rise_velocity_mean_m_s'], 2)} m/s, median {g(b['rise_velocity_median_m_s'], 2)} m/s")

    def asym(d):
        a = d.get("mirror_asymmetry")
        if not a:
            return "–"
        return ", ".join(f"{g(near(a, t)[1], 1)} at {near(a, t)[0]:.3g} s" for t in (0.5, 1.0, 1.5, d["t_reached"]))

    def shares_text(d):
        sh = d.get("stabilisation_shares")
        if not sh:
            return "–"
        return "; ".join(f"{name} ({part}) {g(v['mean_l2'], 2) if v['mean_l2'] is not None else '–'}, "
                         f"{g(v['max_l2'], 2)}, {g(v['max'], 2)}"
                         for name, parts in sorted(sh.items()) for part, v in sorted(parts.items()))

    c = lambda d: d["checks"]  # noqa: E731
    rows = [
        row("status, t reached", lambda d: f"{d['status']}, {d['t_reached']:g} s"),
        row("wall time (time loop)", lambda d: f"{d['wall_time_s']:.0f} s ({d['wall_s_per_simulated_s']:.0f} s per "
                                               "simulated s)"),
        row("steps, rejected", lambda d: f"{d['steps']}, {d['rejected_steps']}"),
        row("Newton iterations a step (mean, max)",
            lambda d: f"{d['newton_iterations_mean']:.2f}, {d['newton_iterations_max']}"),
        row("Krylov iterations a Newton iteration (1: LU)",
            lambda d: g(d["krylov_per_newton"], 3) if d.get("krylov_per_newton") is not None else "–"),
        row("dt min, median, max", lambda d: f"{g(d['dt_min'], 2)}, {g(d['dt_median'], 3)}, {g(d['dt_max'], 2)} s"),
        row("time split", split),
        row("ε_s range", lambda d: f"[{g(c(d)['eps_s_range'][0], 2)}, {c(d)['eps_s_range'][1]:.3f}]"),
        row("Θ_t min", lambda d: f"{g(c(d)['theta_t_min'], 2)} m²/s² (the bound `theta_min` is {g(d['theta_min'])}, "
                                 "met to the Newton tolerance)"),
        row("solids volume balance (net inflow 0)",
            lambda d: f"{g(c(d)['solids_volume_balance_error_relative'], 2)} relative"),
        row(f"pressure drop / bed weight per area, t ≥ {records[0]['data']['checks']['pressure_drop_over_weight_after']:g} s",
            lambda d: f"mean {c(d)['pressure_drop_over_weight_mean']:.3f}, largest deviation "
                      f"{100 * c(d)['pressure_drop_over_weight_max_deviation']:.1f} %"),
        row("bubbles (ε_s < 0.2, ≥ 2 cells, not joined to the freeboard), snapshots from 1 s", bubbles),
        row("mirror asymmetry ‖ε_s(x) − ε_s(W − x)‖ / (2 ‖ε_s − mean‖)", asym),
        row(f"stabilisation shares, artificial/physical over the bed: mean L2 from {SHARES_FROM:g} s; largest L2; "
            "largest cell", shares_text),
    ]
    lines = [docgen.table(header, rows), ""]
    for r in records:
        d = r["data"]
        b = d.get("bubbles") or {}
        if b.get("mean_diameter_m"):
            D, W = b["mean_diameter_m"], d["width_m"]
            lines.append(f"- {header[records.index(r) + 1]}: Davidson's isolated-bubble rise velocity 0.711 √(g D) is "
                         f"{0.711 * math.sqrt(G * D):.2f} m/s at D = {D * 1e3:.0f} mm, the slug velocity 0.35 √(g W) "
                         f"{0.35 * math.sqrt(G * W):.2f} m/s in this {W:g} m wide bed; the median rise velocity is "
                         f"{g(b['rise_velocity_median_m_s'], 2)} m/s.")
        if d.get("bed_weight_per_area_pa"):
            lines.append(f"- The bed weight per area is {d['bed_weight_per_area_pa'] / 1e3:.2f} kPa: "
                         f"{d['bed_weight_per_area_pa'] / 1e3:.1f} % of the tutorial's 1e5 Pa, the change of the gas "
                         "density across the bed that the incompressible gas leaves out.")
        lines.append(f"- {docgen.stamp(r)}")
    figures = []
    for r in records:
        p = r["data"].get("pictures") or {}
        label = header[records.index(r) + 1]
        figures += [f"![ε_s snapshots from 1 s to the end, {label}]({p['strip']})",
                    f"![pressure drop and bed height, {label}]({p['history']})"] if p else []
    return {"bed-runs": "\n".join(lines), "bed-figures": "\n".join(figures) or "(no pictures collected)"}


def blocks():
    """The doc's generated blocks, drawn from the committed data only (what tests/test_docs.py checks)."""
    return render(runs())


def main():
    docgen.collect_main(__doc__.split("\n\n")[0], DOC, collect, blocks, "finished benchmarks/bubbling_bed.py folder",
                        "20mm-2ranks")


if __name__ == "__main__":
    main()
