"""The numbers of docs/shear-flow.md: critical wall friction, the reference cases, the FEM's agreement.

What it computes (all with the project's own code; nothing is typed in):

- ``mu-crit``: ``critical_wall_friction`` for a set of particles, gaps and mean solids fractions,
  with the solve time;
- ``continuation``: the full 1-D problem warm-started at mu = mu_crit + delta towards mu_crit
  (mean Theta_t/U_w^2, slip/U_w, (S/N)/mu), and the power law Theta ~ (mu - mu_0)^p through the
  last three points, whose mu_0 must be close to the eigenvalue;
- ``reference-cases``: the four reference cases of tests/test_shear_flow_reference.py (P, S, S/N,
  slip, ranges of Theta_t and eps_s, solve time), the Theta_r/Theta_t ratio at the wall and in the
  middle and the thickness of the Theta_r boundary layer of the rough yang2017 case; a re-solve at
  tol = 1e-10 on a 4x finer start mesh against tol = 1e-8;
- ``behaviour``: Johnson-Jackson walls as phi -> 0 (S/N and 1 - slip/U_w), and Theta_r/Theta_t at
  a yang2017 wall with mu = 1;
- ``fem``: ``fem-tfm run cases/shear_flow.toml`` on five line meshes (cells, grading) against the
  reference (max |FEM - ref| / max |ref| per field, the observed rates of the velocity error from
  100 to 400 cells), the four variants of tests/test_shear_flow_fem.py on the case's mesh, the
  pseudo-time steps and Newton iterations, and 1 against 2 ranks.

Writes docs/data/shear-flow.json and the generated blocks of docs/shear-flow.md; ``--render`` only
redraws the blocks from the committed data. About 2-4 minutes on 2 cores (plus the first JIT).

    .venv/bin/python benchmarks/shear_flow_report.py [--render]
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import docgen

DOC = docgen.REPO / "docs" / "shear-flow.md"
CASE = docgen.REPO / "cases" / "shear_flow.toml"
NAME = "shear-flow"
D = 1e-3
JJ = [f"walls.{w}.{k}" for w in ("top", "bottom") for k in ("model=johnson_jackson", "phi=0.5", "e=0.9")]
FEM_VARIANTS = {"rough, yang2017": [], "rough, johnson_jackson": JJ,
                "smooth, yang2017": ["closures.kinetic_theory=smooth"],
                "smooth, johnson_jackson": ["closures.kinetic_theory=smooth"] + JJ}
FEM_MESHES = [(100, 4.0), (200, 4.0), (400, 4.0), (400, 20.0), (400, 8.0)]
FIELDS = {"eps_s": "eps_s", "u_s_x": "u_s", "theta_t": "theta_t", "theta_r": "theta_r"}


def particles(kind):
    from fem_tfm.closures.kinetic_theory import ParticleProperties

    return {"smooth 0.95": ParticleProperties(d=D, rho_s=2500.0, e_p=0.95),
            "smooth 0.9": ParticleProperties(d=D, rho_s=2500.0, e_p=0.9),
            "smooth 0.99": ParticleProperties(d=D, rho_s=2500.0, e_p=0.99),
            "case": ParticleProperties(d=D, rho_s=2500.0, e_p=0.97, beta_p=0.33, mu_p=0.1),
            "rough 0.95": ParticleProperties(d=D, rho_s=2500.0, e_p=0.95, beta_p=0.3)}[kind]


MU_CRIT = [  # particles, label, gap/d, mean eps_s, wall (e, beta)
    ("smooth 0.95", "smooth, e_p = 0.95", 40, 0.3, (0.9, 0.3)),
    ("smooth 0.9", "smooth, e_p = 0.9", 40, 0.2, (0.9, 0.3)),
    ("smooth 0.9", "smooth, e_p = 0.9", 20, 0.2, (0.9, 0.3)),
    ("smooth 0.9", "smooth, e_p = 0.9", 40, 0.4, (0.9, 0.3)),
    ("smooth 0.99", "smooth, e_p = 0.99", 40, 0.3, (0.9, 0.3)),
    ("case", "rough, e_p 0.97, β_p 0.33, μ_p 0.1 (= `cases/shear_flow.toml`)", 20, 0.2, (0.97, 0.33)),
    ("case", "the same particles", 50, 0.3, (0.97, 0.33)),
    ("rough 0.95", "rough, e_p 0.95, β_p 0.3 (constant)", 20, 0.2, (0.9, 0.3)),
]
REFERENCE = {  # as tests/test_shear_flow_reference.py
    "smooth e_p 0.95, 40 d, ε̄ 0.3, yang2017 μ 0.5, e 0.9, β 0.3": ("smooth 0.95", 40, 0.3, "yang2017",
                                                                   dict(mu=0.5, e=0.9, beta=0.3)),
    "same, johnson_jackson φ 0.1, e 0.9": ("smooth 0.95", 40, 0.3, "johnson_jackson", dict(phi=0.1, e=0.9)),
    "rough (case particles), 20 d, ε̄ 0.2, yang2017 μ 0.6, e 0.97, β 0.33": ("case", 20, 0.2, "yang2017",
                                                                          dict(mu=0.6, e=0.97, beta=0.33)),
    "same, johnson_jackson φ 0.5, e 0.9": ("case", 20, 0.2, "johnson_jackson", dict(phi=0.5, e=0.9)),
}


def wall(name, **kw):
    from fem_tfm.walls import get_model
    from fem_tfm.walls.parameters import WallParameters

    return get_model(name, WallParameters(**kw))


def solve(kind, gap_d, mean, model, **kw):
    from fem_tfm.verification.shear_flow import solve_shear_flow

    t0 = time.perf_counter()
    r = solve_shear_flow(particles(kind), model, gap_d * D, 1.0, mean, **kw)
    return r, time.perf_counter() - t0


def mu_crit_rows():
    from fem_tfm.verification.shear_flow_critical import critical_wall_friction

    rows = []
    for kind, label, gap_d, mean, (e, beta) in MU_CRIT:
        t0 = time.perf_counter()
        mu = critical_wall_friction(particles(kind), wall("yang2017", mu=0.5, e=e, beta=beta), gap_d * D, mean)
        rows.append({"particles": label, "gap_d": gap_d, "mean_eps_s": mean, "wall_e": e, "wall_beta": beta,
                     "mu_crit": mu, "time_s": time.perf_counter() - t0})
    return rows


def power_law(deltas, mu_c, thetas):
    """mu_0 and p of theta = A (mu - mu_0)^p through three points (mu_i, theta_i)."""
    from scipy.optimize import brentq

    mu = [mu_c + d for d in deltas]
    lt = np.log(thetas)

    def mismatch(m0):   # the same p from both pairs of points
        la = np.log(np.array(mu) - m0)
        return (lt[1] - lt[0]) / (la[1] - la[0]) - (lt[2] - lt[1]) / (la[2] - la[1])

    m0 = brentq(mismatch, mu_c - 0.05, min(mu) - 1e-9)
    p = (lt[1] - lt[0]) / (math.log(mu[1] - m0) - math.log(mu[0] - m0))
    return m0, p


def continuation(kind, gap_d, mean, e, beta, deltas):
    """Warm-started solves at mu_crit + delta, from the largest delta down."""
    from fem_tfm.verification.shear_flow_critical import critical_wall_friction
    from fem_tfm.verification.shear_flow_problem import ShearFlowError

    mu_c = critical_wall_friction(particles(kind), wall("yang2017", mu=0.5, e=e, beta=beta), gap_d * D, mean)
    rows, previous, failed = [], None, None
    for d in deltas:
        mu = mu_c + d
        try:
            r, _ = solve(kind, gap_d, mean, wall("yang2017", mu=mu, e=e, beta=beta), check_existence=False,
                         initial=previous)
        except ShearFlowError as err:      # closer to mu_crit the layer's boundary layers outgrow the mesh
            failed = {"delta": d, "error": str(err)[:300]}
            break
        previous = r
        theta = float(np.trapezoid(r.theta_t, r.y) / r.gap)
        rows.append({"delta": d, "mu": mu, "mean_theta_t": theta, "slip": abs(r.slip["bottom"]),
                     "stress_ratio_over_mu": r.stress_ratio["bottom"] / mu})
    m0, p = power_law([r["delta"] for r in rows[-3:]], mu_c, [r["mean_theta_t"] for r in rows[-3:]])
    return {"mu_crit": mu_c, "rows": rows, "mu_0": m0, "p": p, "failed": failed}


def reference_rows():
    rows = []
    for label, (kind, gap_d, mean, name, kw) in REFERENCE.items():
        r, t = solve(kind, gap_d, mean, wall(name, **kw), check_existence=False)
        fine, _ = solve(kind, gap_d, mean, wall(name, **kw), check_existence=False, tol=1e-10, n_points=401)
        close = {}
        for k in ("eps_s", "u_s", "theta_t") + (("theta_r",) if r.rough else ()):
            a, b = r.evaluate(fine.y)[k], getattr(fine, k)
            close[k] = float(np.max(np.abs(a - b)) / np.max(np.abs(b)))
        row = {"case": label, "P": r.pressure, "S": r.shear_stress, "stress_ratio": r.stress_ratio["bottom"],
               "slip": abs(r.slip["bottom"]), "theta_t": [float(r.theta_t.min()), float(r.theta_t.max())],
               "eps_s": [float(r.eps_s.min()), float(r.eps_s.max())], "time_s": t, "finer_tighter": close}
        if r.rough and name == "yang2017":
            ratio = r.theta_r / r.theta_t
            mid = float(r.evaluate([0.5 * r.gap])["theta_r"][0] / r.evaluate([0.5 * r.gap])["theta_t"][0])
            excess = ratio - mid
            y = np.linspace(0, 0.5 * r.gap, 20001)
            ev = r.evaluate(y)
            ex = ev["theta_r"] / ev["theta_t"] - mid
            row["theta_ratio_wall"], row["theta_ratio_middle"] = float(ratio[0]), mid
            row["theta_r_layer_d"] = float(y[np.argmax(ex < ex[0] / math.e)] / D)
            assert excess[0] > 0
        rows.append(row)
    return rows


def behaviour():
    out = {"jj_phi": []}
    for phi in (0.02, 0.005, 0.001):
        r, _ = solve("smooth 0.95", 40, 0.3, wall("johnson_jackson", phi=phi, e=0.9), check_existence=False)
        out["jj_phi"].append({"phi": phi, "stress_ratio": r.stress_ratio["bottom"],
                              "one_minus_slip": 1 - abs(r.slip["bottom"]),
                              "mean_theta_t": float(np.trapezoid(r.theta_t, r.y) / r.gap)})
    r, _ = solve("case", 20, 0.2, wall("yang2017", mu=1.0, e=0.97, beta=0.33), check_existence=False)
    out["yang_mu1_theta_ratio_wall"] = float(r.theta_r[0] / r.theta_t[0])
    return out


def fem_run(overrides, ranks=1):
    """``fem-tfm run cases/shear_flow.toml`` in a fresh folder; (summary, profile)."""
    bin_ = os.path.dirname(sys.executable)
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [os.path.join(bin_, "fem-tfm"), "run", str(CASE), "--output", tmp]
        for o in overrides:
            cmd += ["--set", o]
        if ranks > 1:
            cmd = [os.path.join(bin_, "mpirun"), "-n", str(ranks), *cmd]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
        if r.returncode != 0:
            raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stdout[-2000:]}{r.stderr[-2000:]}")
        with open(os.path.join(tmp, "summary.json")) as f, open(os.path.join(tmp, "profile.json")) as g:
            return json.load(f), json.load(g)


def fem_errors(overrides, profile):
    from fem_tfm.case import load_case
    from fem_tfm.verification.shear_flow import shear_flow_from_case

    ref = shear_flow_from_case(load_case(str(CASE), overrides, check_files=False)).profile_dict(profile["y"])
    return {k: float(np.max(np.abs(np.array(profile[k]) - ref[r])) / np.max(np.abs(ref[r])))
            for k, r in FIELDS.items() if k in profile}


def fem():
    meshes, summaries = [], []
    for cells, grading in FEM_MESHES:
        ov = [f"mesh.parameters.cells={cells}", f"mesh.parameters.grading={grading:g}"]
        s, p = fem_run(ov)
        meshes.append({"cells": cells, "grading": grading, "errors": fem_errors(ov, p)})
        summaries.append(s)
    variants = {}
    for label, ov in FEM_VARIANTS.items():
        s, p = fem_run(ov)
        variants[label] = {"errors": fem_errors(ov, p), "steps": s["steps"],
                           "newton_max": s["newton_iterations_max"], "newton_mean": s["newton_iterations_mean"],
                           "steady_residual_ratio": s.get("steady_residual_ratio")}
        if not ov:
            one = p
    _, two = fem_run([], ranks=2)
    ranks = max(float(np.max(np.abs(np.array(two[k]) - np.array(one[k]))) / np.max(np.abs(one[k])))
                for k in ("y",) + tuple(k for k in FIELDS if k in one))
    u = [m["errors"]["u_s_x"] for m in meshes[:3]]
    rates = [math.log2(u[i] / u[i + 1]) for i in range(2)]
    return {"meshes": meshes, "velocity_rates": rates, "variants": variants, "one_vs_two_ranks": ranks}


def compute(partial):
    """Every stage; the finished ones are kept in ``partial`` (a JSON file) so that a rerun with
    ``--resume`` goes on from the first unfinished stage."""
    stages = {"mu_crit": mu_crit_rows,
              "continuation": lambda: {
                  "smooth": continuation("smooth 0.95", 40, 0.3, 0.9, 0.3, [0.2, 0.05, 0.01, 0.005, 0.002, 0.001]),
                  "rough": continuation("case", 20, 0.2, 0.97, 0.33, [0.05, 0.02, 0.01, 0.0075, 0.005, 0.003])},
              "reference": reference_rows, "behaviour": behaviour, "fem": fem}
    out = json.loads(partial.read_text()) if partial.exists() else {}
    for name, stage in stages.items():
        if name in out:
            continue
        t0 = time.perf_counter()
        out[name] = stage()
        partial.write_text(json.dumps(out))
        print(f"  {name}: {time.perf_counter() - t0:.0f} s", flush=True)
    return out


def render(record):
    d, g, T = record["data"], docgen.g, docgen.table
    stamp = docgen.stamp(record)
    b = {}
    b["shear-flow-mu-crit"] = T(
        ["particles", "gap, ε̄", "walls (e, β)", "μ_crit", "time"],
        [[r["particles"], f"{r['gap_d']} d, {r['mean_eps_s']:g}", f"{r['wall_e']:g}, {r['wall_beta']:g}",
          f"{r['mu_crit']:.5f}", f"{r['time_s']:.2g} s"] for r in d["mu_crit"]]) + "\n\n" + stamp
    c, cr = d["continuation"]["smooth"], d["continuation"]["rough"]
    b["shear-flow-continuation"] = "\n".join([
        f"**Cross-check by continuation of the full problem** (smooth row 1, μ_crit = {c['mu_crit']:.5f}; "
        "warm-started solves at μ = μ_crit + Δ):", "",
        T(["Δ"] + [g(r["delta"]) for r in c["rows"]],
          [["mean Θ_t/U_w²"] + [docgen.e(r["mean_theta_t"], 3) for r in c["rows"]],
           ["slip/U_w"] + [g(r["slip"]) for r in c["rows"]],
           ["(S/N)/μ"] + [g(r["stress_ratio_over_mu"], 5) for r in c["rows"]]]), "",
        f"- A power law Θ ∝ (μ − μ_0)^p through the last three points gives μ_0 = {c['mu_0']:.5f} "
        f"(p ≈ {c['p']:.2f}), against the eigenvalue {c['mu_crit']:.5f}.",
        f"- The rough 20 d case (the shear-flow case's particles and walls) behaves the same way: "
        f"Θ/U_w² = {docgen.e(cr['rows'][-1]['mean_theta_t'])} at μ_crit + {g(cr['rows'][-1]['delta'])}, and the "
        f"power law through its last three points gives μ_0 = {cr['mu_0']:.4f} against μ_crit = {cr['mu_crit']:.4f}"
        + (f"; at μ_crit + {g(cr['failed']['delta'])} the 1-D solve ran out of mesh nodes." if cr.get("failed")
           else "."), "", stamp])
    rows = []
    for r in d["reference"]:
        rows.append([r["case"], g(r["P"], 5), g(r["S"], 5), g(r["stress_ratio"], 4), g(r["slip"]),
                     f"{docgen.e(r['theta_t'][0], 3)} … {docgen.e(r['theta_t'][1], 3)}",
                     f"{r['eps_s'][0]:.3g} … {r['eps_s'][1]:.3g}",
                     f"{r['time_s']:.2g} s"])
    rough = next(r for r in d["reference"] if "theta_ratio_wall" in r)
    close = [v for r in d["reference"] for v in r["finer_tighter"].values()]
    b["shear-flow-reference-cases"] = "\n".join([
        T(["case", "P (Pa)", "S (Pa)", "S/N wall", "slip/U_w", "Θ_t (m²/s²)", "ε_s", "solve"], rows), "",
        f"The rough yang2017 case has Θ_r/Θ_t = {rough['theta_ratio_wall']:.3g} at the wall and "
        f"{rough['theta_ratio_middle']:.2g} in the middle of the gap. The Θ_r boundary layer is thin: the excess "
        f"of Θ_r/Θ_t over its middle value falls to 1/e within **{rough['theta_r_layer_d']:.2g} d** of the wall. "
        f"A re-solve of these four cases at tol = 1e-10 on a 4× finer start mesh agrees with the tol = 1e-8 "
        f"solution to {docgen.e(min(close))} … {docgen.e(max(close))} in every field (max |Δ| / max |field|; "
        "`tests/test_shear_flow_reference.py` holds it below 1e-6).", "", stamp])
    be = d["behaviour"]
    jj = be["jj_phi"]
    b["shear-flow-behaviour"] = "\n".join([
        f"- Yang2017 walls with a large μ drive Θ_r/Θ_t at the wall past the closures' clip of 4 "
        f"({be['yang_mu1_theta_ratio_wall']:.2g} at μ = 1 in the rough 20 d case). The closures then have a kink "
        "inside the boundary layer.",
        "- Smooth Johnson–Jackson walls with φ → 0 (40 d, ε̄ 0.3, e 0.9) approach free slip:",
        f"  - S/N ∝ φ^{{1/2}}: {', '.join(g(r['stress_ratio']) for r in jj)} at φ = "
        f"{', '.join(g(r['phi']) for r in jj)};",
        f"  - 1 - slip/U_w ∝ φ: {', '.join(g(r['one_minus_slip'], 2) for r in jj)};",
        f"  - mean Θ/U_w² ∝ φ: {', '.join(docgen.e(r['mean_theta_t']) for r in jj)};",
        "  - the bulk velocity → 0.", "", stamp])
    f = d["fem"]
    rows = [[f"**{m['cells']}, {m['grading']:g} (the case)**" if (m["cells"], m["grading"]) == (400, 8.0)
             else f"{m['cells']}, {m['grading']:g}"] + [docgen.e(m["errors"][k]) for k in FIELDS] for m in f["meshes"]]
    v = f["variants"]
    worst = max(e for x in v.values() for e in x["errors"].values())
    steps = sorted({x["steps"] for x in v.values()})
    newton = max(x["newton_max"] for x in v.values())
    u = [m["errors"]["u_s_x"] for m in f["meshes"][:3]]
    b["shear-flow-fem"] = "\n".join([
        T(["cells, grading", "ε_s", "u_s", "Θ_t", "Θ_r"], rows), "",
        "Rough spheres, yang2017 walls (μ = 0.6); max |FEM − reference| / max |reference| per field. The velocity "
        f"error does not converge at a clean order: {docgen.e(u[0])} → {docgen.e(u[1])} → {docgen.e(u[2])} from 100 to 400 "
        f"cells at grading 4 (observed rates {f['velocity_rates'][0]:.2f} and {f['velocity_rates'][1]:.2f}). The "
        "wall terms see the DG0 ε_s of the wall cell, half a cell from the wall, where ε_s has its boundary layer; "
        f"grading toward the wall lowers it ({docgen.e(f['meshes'][3]['errors']['u_s_x'])} at grading 20) at the price "
        f"of coarser middle cells. With the case's mesh, all four variants of the test (smooth/rough × "
        f"yang2017/Johnson–Jackson, φ = 0.5) are within {docgen.e(worst)}, in "
        f"{'–'.join(str(s) for s in (steps[0], steps[-1])) if len(steps) > 1 else steps[0]} pseudo-time steps of "
        f"at most {newton} Newton iterations; 1 and 2 ranks give the same profile to {docgen.e(f['one_vs_two_ranks'], 1)} "
        "(relative).", "", stamp])
    return b


def blocks():
    """The doc's generated blocks, drawn from the committed data only (what tests/test_docs.py checks)."""
    return render(docgen.read_data(NAME))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--render", action="store_true", help="redraw the doc's blocks from docs/data only")
    ap.add_argument("--resume", action="store_true", help="keep the stages an interrupted run finished")
    args = ap.parse_args()
    if args.render:
        record = docgen.read_data(NAME)
    else:
        partial = docgen.REPO / "benchmarks" / "results" / "shear_flow_report.partial.json"
        partial.parent.mkdir(parents=True, exist_ok=True)
        if not args.resume and partial.exists():
            partial.unlink()
        load = os.getloadavg()
        record = docgen.write_data(NAME, compute(partial), load_start=load,
                                   command="benchmarks/shear_flow_report.py")
        partial.unlink()
    for name, body in render(record).items():
        docgen.replace_block(DOC, name, body)
    print(f"{DOC.relative_to(docgen.REPO)}: blocks {', '.join(render(record))} from docs/data/{NAME}.json")


if __name__ == "__main__":
    main()
