"""The paper's findings on its bed (issue 12, item 4), set against the wall-model study's averages.

What it does. Reads ``OUT/MODEL/averages.json`` (``fem-tfm average``, written by
benchmarks/paper_bed_study.py) of each wall model present and measures, per model, the quantity
behind each of the paper's qualitative findings (Yang, Padding & Kuipers 2017, Figs. 7-16), over
the bed below ``Y_BED`` = the top of the averages' height bands:

- Fig. 7, the dense zone spreading along the walls with the new walls: the area-mean eps_s in the
  near-wall strips (the averages' ``wall_strip``) less that of the rest;
- Fig. 9, a more pronounced circulation with the new walls: the area-mean |time-mean u_s|;
- Fig. 10, fewer high-Theta zones with the new walls: the area fraction with time-mean Theta_t above
  twice the median over all models' bed cells;
- Fig. 11, a homogeneous Theta_r under adiabatic walls, an inhomogeneous one with the new walls,
  lower near the walls: the coefficient of variation of the time-mean Theta_r, and the near-wall
  strip's mean Theta_r over the bulk's;
- Fig. 12, Theta rising with height: the bands' mean Theta_t, bottom to top;
- Fig. 14, Theta peaking near eps_s = 0.3: the eps_s bin of the largest mean Theta_t (eps_s >= 0.05);
- Fig. 15, the centre's upward and the walls' downward solids velocity, larger in the centre with
  the old walls: the vertical solids velocity of the horizontal profiles' centre and wall bins;
- Fig. 16, the near-wall downward solids mass flux: the mass flux of the wall bins.

Each finding's verdict compares yang2017 (the new walls) with sinclair_jackson (the old) where the
finding is a comparison, and needs only the models it names. The verdicts take the time means at
face value: whether a difference is resolved (larger than the mesh's, the time step's and the rank
count's) is item 5's, not this script's.

    .venv/bin/python benchmarks/paper_bed_findings.py [--out results/paper_bed]

prints the table and writes OUT/paper_bed_findings.json.
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
MODELS = ("yang2017", "sinclair_jackson", "johnson_jackson", "no_slip")
NEW, OLD = "yang2017", "sinclair_jackson"
DILUTE = 0.05       # eps_s below this is not the bed (Theta against eps_s)


def _bed(av):
    """(x, y, areas, inside) of the cells: centres, areas, and the mask of the bed below Y_BED."""
    c = np.asarray(av["mesh"]["cell_centres"], dtype=float)
    a = np.asarray(av["mesh"]["cell_areas"], dtype=float)
    return c[:, 0], c[:, 1], a, c[:, 1] < av["options"]["bands"][-1]


def _mean(values, areas, mask):
    return float(np.sum(values[mask] * areas[mask]) / np.sum(areas[mask]))


def measures(av, theta_threshold):
    """The per-model quantities of the findings (see the module docstring) from one averages.json."""
    x, _, a, bed = _bed(av)
    (x0, x1), _ = av["mesh"]["bounds"]
    strip = av["options"]["wall_strip"]
    near = (x < x0 + strip) | (x > x1 - strip)
    eps = np.asarray(av["maps"]["eps_s"]["mean"], dtype=float)
    u = np.asarray(av["maps"]["u_s"]["mean"], dtype=float)
    theta_t = np.asarray(av["maps"]["theta_t"]["mean"], dtype=float)
    out = {"wall_dense_excess": _mean(eps, a, bed & near) - _mean(eps, a, bed & ~near),
           "circulation_m_s": _mean(np.linalg.norm(u, axis=1), a, bed),
           "high_theta_area_fraction": float(np.sum(a[bed & (theta_t > theta_threshold)]) / np.sum(a[bed]))}
    if "theta_r" in av["maps"]:
        theta_r = np.asarray(av["maps"]["theta_r"]["mean"], dtype=float)
        m = _mean(theta_r, a, bed)
        out["theta_r_variation"] = float(np.sqrt(_mean((theta_r - m) ** 2, a, bed)) / m)
        strips = {s["strip"]: s["mean"] for s in av["theta_strips"]["theta_r"]}
        out["theta_r_wall_over_bulk"] = strips["near_wall"] / strips["bulk"]
    out["theta_t_bands"] = [b["mean"] for b in av["theta_bands"]["theta_t"]]
    tv = av["theta_vs_eps_s"]["theta_t"]
    bins = [(e, t) for e, t in zip(tv["eps_s"], tv["mean"]) if e >= DILUTE and t is not None]
    out["theta_peak_eps_s"] = max(bins, key=lambda b: b[1])[0] if bins else None
    out["v_s_centre_wall"] = [(p["height"], _centre(p), (p["mean"][0] + p["mean"][-1]) / 2)
                              for p in av["v_s_horizontal"]]
    out["mass_flux_wall"] = [(p["height"], (p["mean"][0] + p["mean"][-1]) / 2) for p in av["mass_flux_horizontal"]]
    return out


def _centre(profile):
    """The profile's value at the middle of its bins (the mean of the two middle ones if even)."""
    m = profile["mean"]
    k = len(m) // 2
    return m[k] if len(m) % 2 else (m[k - 1] + m[k]) / 2


def theta_threshold(averages):
    """Twice the median of every model's time-mean Theta_t over its bed cells: one threshold for all."""
    pooled = np.concatenate([np.asarray(av["maps"]["theta_t"]["mean"], dtype=float)[_bed(av)[3]]
                             for av in averages.values()])
    return 2.0 * float(np.median(pooled))


def verdicts(m):
    """[(figure, the paper's finding, verdict or None where a model it needs is missing)] from
    {model: measures}."""
    both = NEW in m and OLD in m
    new, old = m.get(NEW, {}), m.get(OLD, {})

    def cmp(key, sign):
        return (sign * (new[key] - old[key]) > 0) if both else None

    rows = [("7", "the dense zone spreads along the walls with the new walls", cmp("wall_dense_excess", +1)),
            ("9", "a more pronounced solids circulation with the new walls", cmp("circulation_m_s", +1)),
            ("10", "fewer high-Theta zones with the new walls", cmp("high_theta_area_fraction", -1))]
    if both and "theta_r_variation" in new and "theta_r_variation" in old:
        v11 = new["theta_r_variation"] > old["theta_r_variation"] and new["theta_r_wall_over_bulk"] < 1
    else:
        v11 = None
    rows.append(("11", "Theta_r homogeneous under adiabatic walls, inhomogeneous and lower near the walls "
                       "with the new walls", v11))
    present = [k for k in (NEW, OLD) if k in m]
    rows.append(("12", "Theta rises with height", all(np.all(np.diff(m[k]["theta_t_bands"]) > 0) for k in present)
                 if present else None))
    rows.append(("14", "Theta peaks near eps_s = 0.3",
                 all(m[k]["theta_peak_eps_s"] is not None and 0.2 <= m[k]["theta_peak_eps_s"] <= 0.4 for k in present)
                 if present else None))
    updown = all(c > 0 > w for k in present for _, c, w in m[k]["v_s_centre_wall"]) if present else None
    faster = all(o[1] > n[1] for n, o in zip(new["v_s_centre_wall"], old["v_s_centre_wall"])) if both else None
    rows.append(("15", "upward solids in the centre, downward at the walls", updown))
    rows.append(("15", "the centre's upward solids velocity larger with the old walls", faster))
    rows.append(("16", "a downward solids mass flux near the walls",
                 all(f < 0 for k in present for _, f in m[k]["mass_flux_wall"]) if present else None))
    return rows


def report(out):
    """Measure the findings on OUT/MODEL/averages.json of every model present, write
    OUT/paper_bed_findings.json and print the verdicts; the result, or None without any averages."""
    averages = {m: json.loads((out / m / "averages.json").read_text())
                for m in MODELS if (out / m / "averages.json").exists()}
    if not averages:
        return None
    threshold = theta_threshold(averages)
    m = {k: measures(av, threshold) for k, av in averages.items()}
    rows = verdicts(m)
    result = {"benchmark": "paper_bed_findings", "theta_t_threshold": threshold,
              "windows": {k: [av["window"]["first"], av["window"]["last"]] for k, av in averages.items()},
              "measures": m, "findings": [{"figure": f, "finding": t, "agrees": v} for f, t, v in rows]}
    (out / "paper_bed_findings.json").write_text(json.dumps(result, indent=1) + "\n")
    for f, t, v in rows:
        print(f"Fig. {f:>2}: {t}: " + {True: "agrees", False: "does not agree", None: "not measured"}[v])
    print(f"written {out / 'paper_bed_findings.json'}")
    return result


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=REPO / "results" / "paper_bed")
    args = ap.parse_args()
    if report(args.out) is None:
        ap.error(f"--out {args.out}: no MODEL/averages.json of {', '.join(MODELS)} (run benchmarks/paper_bed_study.py)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
