"""Pictures of ``fem-tfm average``'s JSON (fem_tfm.averaging; docs/averages.md §4): the figures of
Yang, Padding & Kuipers' bed study, several runs (wall models) side by side, from the JSON files
alone (``fem-tfm plot RUN/averages.json [OTHER/averages.json ...]``).

* maps, one panel per run (Figs. 7, 9-11): eps_s (cells, dense = dark), the solids circulation
  (u_s arrows over eps_s), Theta_t and Theta_r (logarithmic colours where they span decades);
* curves, one colour per run, each with its 95 % band shaded: the axial and horizontal eps_s
  profiles (Fig. 8), Theta in height bands and wall strips against time with the time mean and its
  band (Figs. 12-13), Theta against eps_s (Fig. 14), v_s and the mass flux across the width at
  each height (Figs. 15-16).

Matplotlib (Agg; tripcolor for the maps): pyvista renders off-screen only through a system OpenGL
that the venv does not bring (docs/output.md §1).
"""
import os

import numpy as np

from ..output.jsonio import read_json
from .fields import triangles, wrap

__all__ = ["plot_averages", "read_averages"]

MAX_ARROWS = 250



def _save(fig, out, plt):
    """Write the figure as PNG and release it; the path."""
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out

def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def read_averages(path):
    """The content of an averages JSON, or ValueError naming the file."""
    try:
        data = read_json(path)
    except (OSError, ValueError) as err:
        raise ValueError(f"{path}: not a readable averages JSON ({err})") from None
    if not isinstance(data, dict) or data.get("format") != "fem-tfm averages":
        raise ValueError(f"{path}: not the JSON of fem-tfm average (no \"format\": \"fem-tfm averages\")")
    return data


def _unit(text, unit):
    return f"{text} [{unit}]" if unit else text


def _maps(runs, key, out, plt, title, arrows=False):
    """One panel per run of map ``key`` (its mean; a vector's magnitude), common colours."""
    from matplotlib.colors import LogNorm

    shown = [r for r in runs if key in r["maps"]]
    if not shown:
        return None
    values = []
    for r in shown:
        v = np.asarray(r["maps"][key]["mean"], float)
        values.append(np.linalg.norm(v, axis=1) if v.ndim == 2 else v)
    lo, hi = min(float(np.nanmin(v)) for v in values), max(float(np.nanmax(v)) for v in values)
    norm = None
    if key.startswith("theta") and lo > 0 and hi / lo > 100:
        norm = LogNorm(lo, hi)
    x0 = np.asarray(shown[0]["mesh"]["x"])
    panel_w = float(np.clip(3.2 * np.ptp(x0[:, 0]) / np.ptp(x0[:, 1]), 1.2, 6.0))
    fig, axes = plt.subplots(1, len(shown), figsize=(panel_w * len(shown) + 1.8, 4.8), squeeze=False,
                             layout="constrained")
    for ax, r, v in zip(axes[0], shown, values):
        x, cells = np.asarray(r["mesh"]["x"]), np.asarray(r["mesh"]["cells"])
        tri, parent = triangles(cells, r["mesh"]["kind"])
        cmap = "viridis_r" if key == "eps_s" else "viridis"
        limits = {} if norm else {"vmin": 0.0 if key == "eps_s" else lo, "vmax": hi if hi > lo else lo + 1}
        if r["maps"][key]["center"] == "Cell":
            art = ax.tripcolor(x[:, 0], x[:, 1], tri, facecolors=v[parent], cmap=cmap, norm=norm, **limits)
        else:
            art = ax.tripcolor(x[:, 0], x[:, 1], tri, v, shading="gouraud", cmap=cmap, norm=norm, **limits)
        if arrows:
            u = np.asarray(r["maps"]["u_s"]["mean"], float)
            # at the nodes, or at the cell centres for cell data (an H(div) velocity's cell values)
            at = x[cells].mean(axis=1) if r["maps"]["u_s"]["center"] == "Cell" else x
            step = max(1, len(at) // MAX_ARROWS)
            # the largest mean speed about one arrow spacing long, the same scale in every panel
            spacing = np.sqrt(np.ptp(x[:, 0]) * np.ptp(x[:, 1]) * step / len(at))
            top = max(float(np.linalg.norm(np.asarray(q["maps"]["u_s"]["mean"]), axis=1).max()) for q in shown)
            ax.quiver(at[::step, 0], at[::step, 1], u[::step, 0], u[::step, 1], color="white", edgecolor="black",
                      linewidth=0.3, width=0.006, angles="xy", scale_units="xy",
                      scale=(top or 1.0) / (1.2 * spacing))
        ax.set_aspect("equal")
        ax.set_xlim(x[:, 0].min(), x[:, 0].max())
        ax.set_ylim(x[:, 1].min(), x[:, 1].max())
        ax.set_title(wrap(r["label"], fig), fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x [m]", fontsize=7)
    axes[0][0].set_ylabel("y [m]", fontsize=7)
    unit = shown[0]["units"].get(key)
    label = _unit(key + " (time mean)", unit) + (" (dark = dense)" if key == "eps_s" else "")
    fig.colorbar(art, ax=axes[0].tolist(), label=label, shrink=0.85)
    fig.suptitle(wrap(title, fig), fontsize=9)
    return _save(fig, out, plt)


def _band(ax, pos, p, colour, label, vertical=False):
    """A profile with its 95 % band; vertical: the position on the y axis."""
    pos, mean, half = np.asarray(pos), np.asarray(p["mean"], float), np.asarray(p["half_width"], float)
    if vertical:
        ax.plot(mean, pos, color=colour, label=label)
        ax.fill_betweenx(pos, mean - half, mean + half, color=colour, alpha=0.25, linewidth=0)
    else:
        ax.plot(pos, mean, color=colour, label=label)
        ax.fill_between(pos, mean - half, mean + half, color=colour, alpha=0.25, linewidth=0)


def _colours(plt, n):
    return plt.cm.tab10(np.arange(n) % 10)


def _profiles(runs, key, ylabel, out, plt, title, axial=None):
    """Panels of the horizontal profiles ``key`` at each height (the runs' heights joined), and
    first the axial profile ``axial`` where given."""
    heights = sorted({round(p["height"], 12) for r in runs for p in r[key]})
    panels = ([axial] if axial else []) + heights
    fig, axes = plt.subplots(1, len(panels), figsize=(3.3 * len(panels) + 0.6, 3.8), squeeze=False,
                             layout="constrained")
    colours = _colours(plt, len(runs))
    for ax, panel in zip(axes[0], panels):
        for c, r in zip(colours, runs):
            if panel == axial:
                p = r[axial]
                _band(ax, p["position"], p, c, r["label"], vertical=True)
                ax.set_xlabel("eps_s (width average)", fontsize=8)
                ax.set_ylabel("y [m]", fontsize=8)
                ax.set_title("axial profile", fontsize=8)
                continue
            for p in r[key]:
                if abs(p["height"] - panel) < 1e-9:
                    _band(ax, p["position"], p, c, r["label"])
            ax.set_xlabel("x [m]", fontsize=8)
            ax.set_ylabel(ylabel, fontsize=8)
            ax.set_title(f"y = {panel:g} m", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0][-1].legend(fontsize=7)
    fig.suptitle(wrap(title + " (shaded: 95 % confidence, batch means)", fig), fontsize=9)
    return _save(fig, out, plt)


def _over_time(runs, key, label_of, out, plt, title):
    """Theta_t (and Theta_r) in each band or strip of ``key`` against time, one panel each, with
    each run's time mean and its 95 % band."""
    thetas = [th for th in ("theta_t", "theta_r") if any(th in r[key] for r in runs)]
    n = max(len(r[key][th]) for r in runs for th in thetas if th in r[key])
    fig, axes = plt.subplots(len(thetas), n, figsize=(3.3 * n + 0.6, 2.9 * len(thetas) + 0.6), squeeze=False,
                             layout="constrained")
    colours = _colours(plt, len(runs))
    for row, th in zip(axes, thetas):
        for c, r in zip(colours, runs):
            for ax, part in zip(row, r[key].get(th, [])):
                t = np.asarray(r[key]["t"])
                ax.plot(t, part["series"], color=c, lw=1, label=r["label"])
                if part["half_width"] is not None:
                    ax.axhspan(part["mean"] - part["half_width"], part["mean"] + part["half_width"], color=c,
                               alpha=0.2, linewidth=0)
                ax.axhline(part["mean"], color=c, ls="--", lw=0.8)
                ax.set_title(label_of(part), fontsize=8)
                ax.set_xlabel("t [s]", fontsize=8)
                ax.set_ylabel(_unit(th + " (area mean)", part["unit"]), fontsize=8)
                ax.tick_params(labelsize=7)
    axes[0][-1].legend(fontsize=7)
    fig.suptitle(wrap(title + " (dashed: time mean, shaded: its 95 % confidence)", fig), fontsize=9)
    return _save(fig, out, plt)


def _theta_vs_eps(runs, out, plt, title):
    thetas = [th for th in ("theta_t", "theta_r") if any(th in r["theta_vs_eps_s"] for r in runs)]
    fig, axes = plt.subplots(1, len(thetas), figsize=(4.2 * len(thetas) + 0.6, 3.8), squeeze=False,
                             layout="constrained")
    for ax, th in zip(axes[0], thetas):
        for c, r in zip(_colours(plt, len(runs)), runs):
            b = r["theta_vs_eps_s"].get(th)
            if not b:
                continue
            half = np.array([np.nan if h is None else h for h in b["half_width"]], float)
            ax.errorbar(b["eps_s"], b["mean"], yerr=np.where(np.isfinite(half), half, 0), color=c, marker="o",
                        ms=3, capsize=2, label=r["label"])
        ax.set_xlabel("eps_s (bin centre)", fontsize=8)
        ax.set_ylabel(_unit(th, runs[0]["units"].get(th)), fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0][-1].legend(fontsize=7)
    fig.suptitle(wrap(title + " (bars: 95 % confidence where a bin holds cells at 2 snapshots a batch)", fig),
                 fontsize=9)
    return _save(fig, out, plt)


def plot_averages(paths, out=None, labels=None):
    """Every figure of the averages JSON files ``paths`` (one per run), the runs side by side;
    PNGs ``<stem>_<figure>.png`` in ``out`` (default: the first file's folder). Returns their paths."""
    runs = [read_averages(p) for p in paths]
    if labels:
        if len(labels) != len(runs):
            raise ValueError(f"--label given {len(labels)} times for {len(runs)} averages JSON files: one per file")
        for r, label in zip(runs, labels):
            r["label"] = label
    spans = {(r["window"]["first"], r["window"]["last"]) for r in runs}
    if len(spans) > 1:      # the runs were averaged over different windows: each label says its own
        for r in runs:
            r["label"] += f" [{r['window']['first']:g}, {r['window']['last']:g}] s"
    out = out or os.path.dirname(os.path.abspath(paths[0]))
    os.makedirs(out, exist_ok=True)
    stem = os.path.splitext(os.path.basename(paths[0]))[0]
    w = runs[0]["window"]
    title = f"time averages, t = {w['first']:g} .. {w['last']:g} s ({w['snapshots']} snapshots)" + (
        "" if len(runs) == 1 else f"; {len(runs)} runs")
    plt = _pyplot()
    name = lambda key: os.path.join(out, f"{stem}_{key}.png")   # noqa: E731
    written = [_maps(runs, "eps_s", name("eps_s_map"), plt, "eps_s: " + title),
               _profiles(runs, "eps_s_horizontal", "eps_s", name("eps_s_profiles"), plt, "eps_s: " + title,
                         axial="eps_s_axial"),
               _maps(runs, "eps_s", name("circulation"), plt, "solids circulation (u_s over eps_s): " + title,
                     arrows=True),
               _maps(runs, "theta_t", name("theta_t_map"), plt, "Theta_t: " + title),
               _maps(runs, "theta_r", name("theta_r_map"), plt, "Theta_r: " + title),
               _over_time(runs, "theta_bands", lambda p: f"y in [{p['y'][0]:g}, {p['y'][1]:g}) m",
                          name("theta_bands"), plt, "Theta in height bands: " + title),
               _over_time(runs, "theta_strips", lambda p: f"{p['strip'].replace('_', '-')} (strip "
                          f"{p['wall_strip_m']:g} m), y in [{p['y'][0]:g}, {p['y'][1]:g}) m",
                          name("theta_strips"), plt, "Theta near the walls and in the bulk: " + title),
               _theta_vs_eps(runs, name("theta_vs_eps_s"), plt, "Theta against eps_s: " + title),
               _profiles(runs, "v_s_horizontal", _unit("v_s (axial)", runs[0]["units"].get("v_s")),
                         name("v_s_profiles"), plt, "axial solids velocity: " + title),
               _profiles(runs, "mass_flux_horizontal", _unit("rho_s <eps_s v_s>", "kg/(m^2 s)"),
                         name("mass_flux_profiles"), plt, "axial solids mass flux: " + title)]
    return [p for p in written if p]
