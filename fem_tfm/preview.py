"""The checks ``fem-tfm check`` and ``fem-tfm run`` share before a run's first step, and the
preview that ``check`` prints (docs/case-files.md, "fem-tfm check").

    tagged = case_mesh(case)                        # built from the script, or read from the .msh
    report = preflight(case, tagged, end_time=None, start_time=0.0, warn=print)
    report.lines, report.warnings                   # InputError (key, value, allowed) on a problem

``load_case`` has validated every key and the keys against each other; what needs the mesh or the
command line is checked here, so that ``check`` refuses exactly what ``run`` would refuse before it
compiles anything: every boundary the case names is a boundary (facet group) of the mesh; a wall
other than no_slip is straight along a coordinate axis (``TaggedMesh.wall_axis``: its u_s.n = 0 is
imposed on that component), and so is a symmetry plane; an initial packed layer lies inside the
column; the end time (``--end-time`` or time.end_time) is after the start time. A mesh whose
dimension does not match physics.gravity is refused while it is built (``fem_tfm.mesh.build_mesh``).
Warnings: keys the case sets where the run does not read them (the schema's ``used_if``: e.g.
gas.rho_g without gas), keys of ``[walls.NAME]`` that its model does not read, and mesh boundaries
the case leaves unnamed.
"""
import math
from dataclasses import dataclass, field

import meshes

from .case import SCHEMA, check_boundaries, plates, wall_model
from .case.schema import Derived, get
from .case.tomlio import toml_value
from .case.rules import run_fields
from .conditions import inflow_patches
from .errors import InputError

__all__ = ["Preview", "preflight", "run_end_time", "wall_reads", "ignored_wall_keys", "ignored_plate_keys",
           "ignored_keys"]

@dataclass
class Preview:
    """What ``fem-tfm check`` prints (``lines``) and the warnings (``warnings``, also passed to
    ``warn`` by :func:`preflight`)."""

    lines: list = field(default_factory=list)
    warnings: list = field(default_factory=list)


def run_end_time(case, end_time=None, start_time=0.0):
    """The end time of a transient run: ``end_time`` (``--end-time``) or time.end_time, after
    ``start_time`` (0, or the checkpoint's time on a restart). A steady case takes no end time
    (its pseudo-time march ends at the steady state): None. InputError otherwise."""
    if case.physics.steady:
        if end_time is not None:
            raise InputError("--end-time", end_time, "not given with physics.steady = true (the pseudo-time "
                             "march ends at the steady state, or after steady.max_steps)")
        return None
    key, end = ("--end-time", end_time) if end_time is not None else ("time.end_time", case.time.end_time)
    if not (isinstance(end, (int, float)) and math.isfinite(end) and end > start_time):
        raise InputError(key, end, f"({start_time:g}, inf) s: after the start time t = {start_time:g} s")
    return float(end)


def wall_reads(case, name):
    """The keys of ``[walls.NAME]`` its model reads: the model's parameters (WallModel.reads) and
    the wall velocity wherever something is imposed or integrated at the wall (not at a free-slip
    wall of a dry flow)."""
    model = wall_model(case, name)
    velocity = model.natural or model.name == "no_slip" or case.gas.enabled
    return tuple(model.reads) + (("velocity",) if velocity else ())


def _set(case, dotted, key):
    """The case sets ``dotted`` (``case.given``) to another value than the key's default. A value
    equal to the default changes nothing: so a resolved case (a run's case.toml, which sets every
    key) warns only about what its author set."""
    if dotted not in case.given:
        return False
    default = key.default
    if isinstance(default, Derived):
        default = default.fn(case, {"path": case.source})
    return get(case, dotted) != default


def ignored_wall_keys(case, name):
    """The keys the case sets in ``[walls.NAME]`` (to a value other than the default) that its
    model does not read."""
    reads = wall_reads(case, name) + ("model",)
    return [f"walls.{name}.{k.name}" for k in SCHEMA.section("walls").keys
            if k.name not in reads and _set(case, f"walls.{name}.{k.name}", k)]


def ignored_keys(case):
    """(dotted key, (key, value)) of the keys the case sets (to a value other than the default)
    that the run does not read: their section's or their own ``used_if`` condition (the
    schema's) does not hold."""
    out = []
    for section in SCHEMA:
        if section.form != "fixed":
            continue
        for key in section.keys:
            dotted = f"{section.path}.{key.name}"
            if _set(case, dotted, key):
                unmet = [c for c in (section.used_if, key.used_if) if c is not None and get(case, c[0]) != c[1]]
                if unmet:
                    out.append((dotted, unmet[0]))
    return out


def _condition_text(condition):
    key, value = condition
    return f"while {key} is not set" if value is None else f"with {key} = {toml_value(value)}"


def _check_walls(case, tagged):
    check_boundaries(case, tagged.groups)
    if case.discretisation.family == "hdiv_dg":
        return                          # u.n = 0 is the normal dofs: a wall of any shape
    for name in case.walls or {}:
        if wall_model(case, name).name != "no_slip":
            tagged.wall_axis(name)      # collective: every rank checks every wall
    if case.symmetry is not None:
        tagged.wall_axis(case.symmetry.boundary, key="symmetry.boundary")


def _check_bed(case, lo, hi):
    """An initial packed layer (initial.bed_height, along the last axis) ends inside the column."""
    h = case.initial.bed_height
    if h is None:
        return
    axis, bottom, top = "xyz"[len(lo) - 1], float(lo[-1]), float(hi[-1])
    if not bottom < h <= top:
        raise InputError("initial.bed_height", h, f"({bottom:g}, {top:g}] m: inside the column (the mesh spans "
                         f"{axis} = {bottom:g} .. {top:g} m)")


def _dofs(case, tagged):
    """Degrees of freedom of the run's unknowns (function spaces only: no forms are compiled)."""
    from .discretisation import family_of
    from .output.reductions import global_dofs
    from .run import OUTPUT_NAME

    cls, kw = family_of(case)
    family = cls(tagged.mesh, tagged.facet_tags, **kw)
    spaces = [family.space(OUTPUT_NAME.get(f, f)) for f in run_fields(case)]
    return global_dofs(*spaces)


def _family_text(case, tagged):
    """The spaces in words (fem_tfm.discretisation; docs/numerics.md)."""
    d = case.discretisation
    if d.family == "taylor_hood":
        return "taylor_hood: u P2, p and Theta P1, eps_s DG0"
    k, quad = d.degree, tagged.mesh.topology.cell_name() == "quadrilateral"
    theta = k - 1 if quad or k > 1 else 1
    return f"hdiv_dg: u {d.velocity_element}_{k}, p and eps_s DG{k - 1}, Theta DG{theta}"


def _values(case, name, keys):
    table = case.plates if name is None else case.walls[name]
    return ", ".join(f"{k} = {toml_value(table[k])}" for k in keys if table[k] is not None) or "nothing"


def ignored_plate_keys(case):
    """The keys the case sets in ``[plates]`` (to a value other than the default) that its model
    does not read (none when the plates are off: ``ignored_keys`` does not see those)."""
    p = plates(case)
    if p is None:
        return []
    reads = tuple(p.model.reads) + ("model", "depth", "gas_friction")
    return [f"plates.{k.name}" for k in SCHEMA.section("plates").keys
            if k.name not in reads and _set(case, f"plates.{k.name}", k)]


def _lines(case, tagged, lo, hi, end, start_time, output):
    m, p = case.mesh, case.particles
    source = (f"built-in mesh {m.script}" if m.script in meshes.BUILTIN else
              f"script {m.script}" if m.script else f"file {m.file}")
    params = ", ".join(f"{k} = {toml_value(v)}" for k, v in (m.parameters or {}).items())
    hmin, hmax = tagged.cell_sizes()
    span = ", ".join(f"{'xyz'[i]} {lo[i]:g} .. {hi[i]:g}" for i in range(len(lo)))
    lines = [f"  mesh      : {source}" + (f" ({params})" if params else ""),
             f"              {tagged.cells()} {tagged.mesh.topology.cell_name()} cells, diameter {hmin:.3g} .. "
             f"{hmax:.3g} m, {span} m",
             f"  unknowns  : {', '.join(run_fields(case))}: {_dofs(case, tagged)} dofs ({_family_text(case, tagged)})",
             f"  particles : d = {p.d:g} m, rho_s = {p.rho_s:g} kg/m^3, kinetic theory "
             f"{case.closures.kinetic_theory}, g0 {case.closures.radial_distribution}",
             "  gas       : " + (f"drag {case.closures.drag}" if case.gas.enabled else "none (dry granular flow)")]
    # the terms that are on, and a variant's choice where the case makes one (its default said nothing)
    on = [f"{k} = {toml_value(v)}" for k, v in case.stabilisation.items()
          if v and (not isinstance(v, str) or f"stabilisation.{k}" in case.given)]
    lines.append("  stabilise : " + (", ".join(on) + " (not in the model: each one's share over the bed in "
                                     "summary.json)" if on else "none"))
    ini = case.initial
    lines.append("  initial   : " + (f"eps_s = {ini.eps_s:g}" if ini.eps_s is not None else
                                     f"eps_s = {ini.eps_s_bed:g} below {'xyz'[len(lo) - 1]} = {ini.bed_height:g} m, "
                                     f"{ini.eps_s_freeboard:g} above")
                 + (f", perturbed by {ini.eps_s_noise:g} (seed {ini.noise_seed})" if ini.eps_s_noise else ""))
    if case.physics.steady:
        s = case.steady
        lines.append(f"  steady    : pseudo-time from dt = {s.dt:g} s (x {s.growth:g} per step, up to {s.dt_max:g} s) "
                     f"until the steady residual is {s.tolerance:g} of the initial, at most {s.max_steps} steps")
    else:
        t = case.time
        cap = f", Courant number <= {t.courant_max:g}" if t.courant_max is not None else ""
        dts = (f"adaptive in [{t.dt_min:.3g}, {t.dt_max:.3g}] s by {t.control}{cap}" if t.adaptive else "fixed")
        lines.append(f"  time      : t = {start_time:g} -> {end:g} s, {t.scheme}, dt = {t.dt:g} s {dts}, "
                     f"at least {math.ceil((end - start_time) / t.dt_max * (1 - 1e-12))} steps")
    o = case.output
    if o.interval and end is not None:
        every = f"every {o.interval:g} s ({math.floor((end - start_time) / o.interval * (1 + 1e-9))} outputs)"
    else:
        every = f"every {o.every_n_steps} steps"
    lines.append(f"  output    : {output or o.folder}: {', '.join(o.fields)} {every}; checkpoint every "
                 f"{o.checkpoint_every} steps")
    roles = {n: f"wall ({wall_model(case, n).name})" for n in case.walls or {}}
    for section, spec in inflow_patches(case):
        roles[spec.boundary] = f"{section} (gas at U = {spec.superficial_velocity:g} m/s)"
    if case.symmetry is not None:
        roles[case.symmetry.boundary] = "symmetry (u.n = 0, free slip, no flux)"
    if case.outlet is not None:
        roles[case.outlet.boundary] = f"outlet (p = {case.outlet.pressure:g} Pa)"
    lines.append("  boundaries: " + ", ".join(f"{b} {roles.get(b, 'unnamed')}" for b in tagged.boundaries))
    width = max((len(n) for n in case.walls or {}), default=0)
    for name in case.walls or {}:
        model = wall_model(case, name)
        terms = "nonlinear ds terms" if model.natural else "no wall terms"
        reads = _values(case, name, wall_reads(case, name))
        lines.append(f"  wall {name:{width}s} : {model.name} ({terms}), reads {reads}")
    p = plates(case)
    if p is not None:
        gas = ", gas friction" if p.gas_friction else ""
        lines.append(f"  plates    : {p.model.name} at depth {p.depth:g} m (volume terms{gas}), reads "
                     f"{_values(case, None, p.model.reads)}")
    return lines


def preflight(case, tagged, end_time=None, start_time=0.0, output=None, warn=None):
    """Every check of a case on its mesh before a run (module docstring): InputError for the first
    problem; else the Preview, each warning also passed to ``warn`` (e.g. print). ``end_time``:
    the command line's --end-time (None: time.end_time); ``start_time``: 0, or the checkpoint's
    time of a restart; ``output``: the command line's --output (for the preview). Collective."""
    _check_walls(case, tagged)
    lo, hi = tagged.extent()
    _check_bed(case, lo, hi)
    end = run_end_time(case, end_time, start_time)
    report = Preview(lines=_lines(case, tagged, lo, hi, end, start_time, output))
    for key, condition in ignored_keys(case):
        report.warnings.append(f"{key} = {toml_value(get(case, key))} is not read: only "
                               f"{_condition_text(condition)}")
    for name in case.walls or {}:
        model = wall_model(case, name)
        reads = ", ".join(wall_reads(case, name)) or "no parameters"
        for key in ignored_wall_keys(case, name):
            value = case.walls[name][key.rsplit(".", 1)[1]]
            report.warnings.append(f"{key} = {toml_value(value)} is not read by the {model.name} wall model "
                                   f"(it reads {reads})")
    for key in ignored_plate_keys(case):
        report.warnings.append(f"{key} = {toml_value(get(case, key))} is not read by the {case.plates.model} "
                               f"plate model (it reads {', '.join(plates(case).model.reads) or 'no parameters'})")
    named = {n for n in case.walls or {}} | {spec.boundary for _, spec in inflow_patches(case)} | {
        case[k].boundary for k in ("symmetry", "outlet") if case[k] is not None}
    for b in tagged.boundaries:
        if b not in named:
            report.warnings.append(f"boundary {b} of the mesh is named by no [walls.NAME], inlet, jet, symmetry "
                                   "or outlet: "
                                   "natural conditions there (nothing imposed, no wall terms)")
    for w in report.warnings:
        if warn is not None:
            warn("warning: " + w)
    return report
