"""Field maps of a run's series (fem_tfm.output.series.FieldSeries), matplotlib, headless.

* Nodal fields (P1, and P2 written at the mesh nodes) are drawn as their linear interpolant on
  each triangle (Gouraud shading; quadrilaterals split in two): :func:`nodal_interpolator` is
  that same interpolant, so a test can read the picture's values at any point.
* Cell fields (DG0: eps_s) are painted cell by cell.
* Vectors: the magnitude, with arrows of the vector at a subset of the nodes.
* Line meshes (a gap): each field along the line at the chosen times.
Colour: eps_s dense = dark (viridis reversed), every other field large = bright; the colour bar
names the field and its unit. 3-D runs are refused (open them in ParaView).
"""
import numpy as np

from ..output.series import SeriesError

__all__ = ["field_figure", "nodal_interpolator", "cell_value_at", "triangles"]

MAX_ARROWS = 300


def wrap(title, fig):
    """The title broken into lines that fit the figure's width (9-pt text)."""
    import textwrap

    width = max(30, int(fig.get_figwidth() * 13))
    return "\n".join(textwrap.fill(line, width) for line in title.split("\n"))


def triangles(cells, kind):
    """Triangles of the cells (a quadrilateral split along its 0-2 diagonal) and the cell of each."""
    if kind == "triangle":
        return cells, np.arange(len(cells))
    if kind == "quadrilateral":
        return (np.vstack([cells[:, [0, 1, 2]], cells[:, [0, 2, 3]]]),
                np.concatenate([np.arange(len(cells))] * 2))
    raise SeriesError(f"fem-tfm plot draws field maps of 2-D meshes, not of {kind} cells; open 3-D "
                      "runs in ParaView (tools/paraview_picture.py)")


def _triangulation(series, i):
    import matplotlib.tri as mtri

    x, cells, kind = series.mesh(i)
    tri, parent = triangles(cells, kind)
    return mtri.Triangulation(x[:, 0], x[:, 1], tri), parent, x


def _scalar(series, name, i):
    """The plotted scalar of field ``name`` at output i: the value, or the magnitude of a vector."""
    v = series.values(name, i)
    gdim = series.mesh(i)[0].shape[1]
    return v[:, 0] if v.shape[1] == 1 else np.linalg.norm(v[:, :gdim], axis=1)


def nodal_interpolator(series, name, i):
    """The function the picture of nodal field ``name`` at output i shows: (x, y) -> value (the
    magnitude for a vector), linear on each triangle of the plot's triangulation; NaN outside."""
    import matplotlib.tri as mtri

    if series.fields[name]["center"] != "Node":
        raise SeriesError(f"{name!r} is a cell field: use cell_value_at")
    triang, _, _ = _triangulation(series, i)
    f = mtri.LinearTriInterpolator(triang, _scalar(series, name, i))
    return lambda px, py: np.ma.filled(f(px, py).astype(float), np.nan)


def cell_value_at(series, name, i, px, py):
    """The value the picture of cell field ``name`` at output i paints at the points (px, py)."""
    if series.fields[name]["center"] != "Cell":
        raise SeriesError(f"{name!r} is a nodal field: use nodal_interpolator")
    triang, parent, _ = _triangulation(series, i)
    t = triang.get_trifinder()(np.asarray(px, float), np.asarray(py, float))
    v = _scalar(series, name, i)
    return np.where(t >= 0, v[parent[np.maximum(t, 0)]], np.nan)


def _label(series, name):
    unit = series.fields[name]["unit"]
    vector = series.values(name, 0).shape[1] > 1
    text = f"|{name}|" if vector else name
    text += f" [{unit}]" if unit else ""
    return text + (" (dark = dense)" if name == "eps_s" else "")


def field_figure(series, name, picks, title, out, vmax=None):
    """A PNG of field ``name`` at the output indices ``picks``: one panel per time on a 2-D mesh,
    one curve per time on a line mesh. Returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x0, _, kind0 = series.mesh(picks[0])
    if kind0 == "line":
        return _line_figure(series, name, picks, title, out, plt)
    if x0.shape[1] != 2:
        raise SeriesError("fem-tfm plot draws 1-D and 2-D runs; open a 3-D run in ParaView "
                          "(tools/paraview_picture.py)")
    cell = series.fields[name]["center"] == "Cell"
    vector = series.values(name, picks[0]).shape[1] > 1
    scalars = [_scalar(series, name, i) for i in picks]
    lo = 0.0 if name == "eps_s" else min(float(np.nanmin(s)) for s in scalars)
    hi = vmax if vmax is not None else max(float(np.nanmax(s)) for s in scalars)
    hi = hi if hi > lo else lo + 1.0
    cmap = "viridis_r" if name == "eps_s" else "viridis"
    width, height = np.ptp(x0[:, 0]), np.ptp(x0[:, 1])
    panel_w = float(np.clip(3.2 * width / height, 1.2, 6.0))
    fig, axes = plt.subplots(1, len(picks), figsize=(panel_w * len(picks) + 1.6, 4.4), squeeze=False,
                             layout="constrained")
    for ax, i in zip(axes[0], picks):
        triang, parent, x = _triangulation(series, i)
        v = _scalar(series, name, i)
        if cell:
            art = ax.tripcolor(triang, facecolors=v[parent], cmap=cmap, vmin=lo, vmax=hi, edgecolors="none")
        else:
            art = ax.tripcolor(triang, v, shading="gouraud", cmap=cmap, vmin=lo, vmax=hi)
        if vector and np.nanmax(v) > 0:     # arrows (none for a field at rest)
            vec = series.values(name, i)[:, :2]
            # at the nodes, or at the cell centres for cell data (an H(div) velocity's cell values)
            at = x[series.mesh(i)[1]].mean(axis=1) if cell else x
            step = max(1, len(at) // MAX_ARROWS)
            # one arrow scale for every panel: the largest speed shown is about the arrows' spacing long
            spacing = np.sqrt(width * height * step / len(at))
            ax.quiver(at[::step, 0], at[::step, 1], vec[::step, 0], vec[::step, 1], color="white",
                      edgecolor="black", linewidth=0.3, width=0.006, angles="xy", scale_units="xy",
                      scale=hi / (1.2 * spacing))
        ax.set_aspect("equal")
        ax.set_xlim(x[:, 0].min(), x[:, 0].max())
        ax.set_ylim(x[:, 1].min(), x[:, 1].max())
        ax.set_title(f"t = {series.times[i]:.4g} s", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x [m]", fontsize=7)
        if ax is axes[0][0]:
            ax.set_ylabel("y [m]", fontsize=7)
        else:
            ax.set_yticklabels([])
    fig.colorbar(art, ax=axes[0].tolist(), label=_label(series, name), shrink=0.85)
    fig.suptitle(wrap(title, fig), fontsize=9)
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out


def _line_figure(series, name, picks, title, out, plt):
    """Field ``name`` along a line mesh, one curve per output time (cells: one value per cell)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
    colours = plt.cm.viridis(np.linspace(0, 0.9, len(picks)))
    for c, i in zip(colours, picks):
        x, cells, _ = series.mesh(i)
        axis = int(np.argmax(np.ptp(x, axis=0)))
        v = series.values(name, i)
        comps = range(v.shape[1]) if v.shape[1] > 1 else [0]
        for k, style in zip(comps, ("-", "--", ":")):
            if series.fields[name]["center"] == "Cell":
                pos, val = x[cells, axis].mean(axis=1), v[:, k]
            else:
                pos, val = x[:, axis], v[:, k]
            order = np.argsort(pos)
            label = f"t = {series.times[i]:.3g} s" + (f", {name}_{'xyz'[k]}" if v.shape[1] > 1 else "")
            ax.plot(pos[order], val[order], style, color=c, label=label)
    unit = series.fields[name]["unit"]
    ax.set_xlabel(f"{'xyz'[axis]} [m]")
    ax.set_ylabel(f"{name}" + (f" [{unit}]" if unit else ""))
    ax.legend(fontsize=7)
    fig.suptitle(wrap(title, fig), fontsize=9)
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out
