"""Pictures of a run from its output folder: a strip of snapshots of a cell field (eps_s) and the
time series of the bed (pressure drop, bed weight per area, bed height) from summary.json.

Reads what ``fem-tfm run`` wrote, fields.xdmf (the times and datasets) with fields.h5 (h5py), so
it works on any finished or killed run, serial or parallel, without dolfinx.

    fem-tfm plot results/fluidised_bed                  # strip.png and history.png there
"""
import json
import os
import xml.etree.ElementTree as ET

import numpy as np


def xdmf_series(folder, field, basename="fields"):
    """[(t, dataset path)] of the named field (its bare name, e.g. "eps_s") in BASENAME.xdmf
    (a resumed run's are fields_from_STEP), and the HDF5 paths of the mesh's geometry and topology."""
    root = ET.parse(os.path.join(folder, basename + ".xdmf")).getroot()
    mesh = root.find(".//Grid[@Name='mesh']")
    geometry = mesh.find("Geometry/DataItem").text.split(":", 1)[1]
    topology = mesh.find("Topology/DataItem").text.split(":", 1)[1]
    series = []
    for grid in root.iter("Grid"):
        attribute = grid.find("Attribute")
        if grid.get("GridType") == "Uniform" and attribute is not None and \
                attribute.get("Name").split(" [")[0] == field:
            series.append((float(grid.find("Time").get("Value")), attribute.find("DataItem").text.split(":", 1)[1]))
    if not series:
        raise ValueError(f"no field {field!r} in {folder}/{basename}.xdmf")
    return series, geometry, topology


def snapshot_strip(folder, field="eps_s", count=8, out=None, vmax=None, t_range=(None, None), basename="fields"):
    """A PNG of ``count`` snapshots of a cell field, evenly spaced over the written times (those
    within ``t_range`` = (first, last), either None for open) of the series BASENAME.xdmf/.h5."""
    import h5py
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    series, geometry, topology = xdmf_series(folder, field, basename)
    lo, hi = (-np.inf if t_range[0] is None else t_range[0]), (np.inf if t_range[1] is None else t_range[1])
    series = [(t, p) for t, p in series if lo - 1e-12 <= t <= hi + 1e-12]
    if not series:
        raise ValueError(f"no {field!r} snapshot of {folder} in t = [{lo:g}, {hi:g}] s")
    picks = [series[i] for i in np.unique(np.linspace(0, len(series) - 1, count).round().astype(int))]
    with h5py.File(os.path.join(folder, basename + ".h5"), "r") as h5:
        x, cells = h5[geometry][:, :2], h5[topology][:]
        polygons = x[cells]
        values = [h5[path][:].reshape(-1) for _, path in picks]
    width, height = np.ptp(x[:, 0]), np.ptp(x[:, 1])
    fig, axes = plt.subplots(1, len(picks), figsize=(1.0 + 1.6 * len(picks) * width / height * 4, 4.5), squeeze=False)
    top = vmax if vmax is not None else max(v.max() for v in values)
    for ax, (t, _), v in zip(axes[0], picks, values):
        pc = PolyCollection(polygons, array=v, cmap="viridis_r", edgecolors="none")
        pc.set_clim(0.0, top)
        ax.add_collection(pc)
        ax.set_xlim(x[:, 0].min(), x[:, 0].max())
        ax.set_ylim(x[:, 1].min(), x[:, 1].max())
        ax.set_aspect("equal")
        ax.set_title(f"t = {t:.3g} s", fontsize=8)
        ax.set_xticks([])
        if ax is not axes[0][0]:
            ax.set_yticks([])       # the first panel's height scale serves them all
    fig.colorbar(pc, ax=axes[0].tolist(), label=field, shrink=0.8)
    out = out or os.path.join(folder, "strip.png")
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def bed_history(folder, out=None):
    """A PNG of summary.json's history: pressure drop with the bed weight per area, and bed height."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = json.load(open(os.path.join(folder, "summary.json"))).get("history")
    if not h:
        raise ValueError(f"{folder}/summary.json has no bed history (a case with gas, inlet and outlet)")
    fig, (a, b) = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
    a.plot(h["t"], h["pressure_drop"], label="pressure drop")
    a.plot(h["t"], h["bed_weight_per_area"], "--", label="bed weight / area")
    a.set_ylabel("Pa")
    a.legend()
    b.plot(h["t"], h["bed_height"])
    b.set_ylabel("bed height (m)")
    b.set_xlabel("t (s)")
    out = out or os.path.join(folder, "history.png")
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
