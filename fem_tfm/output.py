"""Output of a fem_tfm run: ParaView field series, the run summary and restart checkpoints.

* :class:`FieldWriter` writes a time series of named dolfinx Functions for ParaView, as one XDMF
  file (``fields.xdmf`` + ``fields.h5``, P2 fields interpolated to the mesh degree, DG0 as cell
  data) or as VTK (``fields_<element>.pvd``, one file per element, P2 written exactly), with a JSON
  sidecar ``fields.json`` holding the units. The unit is also part of each ParaView array name:
  ``u_s [m s^-1]``.
* :class:`Summary` accumulates the run statistics and writes ``summary.json`` atomically.
* :func:`line_profile` samples every field of a run on a line mesh (the gap of meshes/gap1d.py)
  for ``profile.json``.
* :func:`write_checkpoint` / :func:`read_checkpoint` save and restore Functions, time, step and a
  JSON ``extra`` dict so that a killed run resumes exactly: per-rank ``.npz`` files in a folder that
  appears by an atomic rename only once it is complete, keyed by the mesh's original cell
  numbering so that a restart may use another number of ranks. No dependency beyond numpy.

See docs/output.md for the file layout, how to open the files in ParaView and the restart rules.
"""
import contextlib
import datetime
import json
import math
import os
import re
import shutil
import time
import warnings

import basix
import basix.ufl
import dolfinx
import numpy as np
from dolfinx import fem
from dolfinx import io as dio
from mpi4py import MPI

from . import __version__

__all__ = ["FieldWriter", "Summary", "SUMMARY_KEYS", "CheckpointError", "CheckpointDamaged",
           "write_checkpoint", "read_checkpoint", "last_read_info", "list_checkpoints",
           "latest_checkpoint", "array_name", "unit_label", "integrate", "field_min_max",
           "global_dofs", "atomic_write_json", "line_profile"]


# --------------------------------------------------------------------------------------------
# small helpers
# --------------------------------------------------------------------------------------------

def unit_label(unit):
    """The unit as written into a ParaView array name: ASCII without '/', which HDF5 (and so the
    XDMF output) would turn into nested groups. ``m/s`` -> ``m s^-1``, ``m^2/s^2`` -> ``m^2 s^-2``,
    ``kg/m^3`` -> ``kg m^-3``, ``1/s`` -> ``s^-1``, ``""`` -> ``-``; a unit with parentheses or two
    slashes gets ``" per "`` instead of ``/``."""
    u = " ".join(str(unit).split())
    if u in ("", "-", "1"):
        return "-"
    if "/" not in u:
        return u
    if "(" in u or ")" in u or u.count("/") > 1:
        return u.replace("/", " per ")
    num, den = u.split("/")
    tokens = [tok for tok in num.split() if tok != "1"]
    for tok in den.split():
        base, _, exp = tok.partition("^")
        exp = exp or "1"
        tokens.append(f"{base}^{exp[1:] if exp.startswith('-') else '-' + exp}")
    return " ".join(tokens) or "-"


def array_name(name, unit=None):
    """``name [unit]`` (see :func:`unit_label`); just ``name`` when the unit is None."""
    return name if unit is None else f"{name} [{unit_label(unit)}]"


def _fsync_dir(path):
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def _json_ready(obj, path="", nonfinite=None):
    """obj with numpy scalars/arrays made plain and non-finite floats replaced by None (JSON has no
    NaN); the dotted paths of the replaced values are appended to ``nonfinite``."""
    if isinstance(obj, dict):
        return {str(k): _json_ready(v, f"{path}.{k}" if path else str(k), nonfinite) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_ready(v, f"{path}[{i}]", nonfinite) for i, v in enumerate(obj)]
    if isinstance(obj, np.ndarray):
        return _json_ready(obj.tolist(), path, nonfinite)
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        if not math.isfinite(x):
            if nonfinite is not None:
                nonfinite.append(path)
            return None
        return x
    return obj


def atomic_write_json(path, data):
    """Write ``data`` as JSON to ``path`` through a temporary file in the same folder and
    ``os.replace`` (a reader sees the old or the new file, never half of one). Not collective:
    call it on the rank that owns the file."""
    path = os.path.abspath(path)
    folder = os.path.dirname(path)
    os.makedirs(folder, exist_ok=True)
    tmp = os.path.join(folder, f".{os.path.basename(path)}.tmp-{os.getpid()}")
    try:
        with open(tmp, "w") as f:
            json.dump(data, f, indent=1, allow_nan=False)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    _fsync_dir(folder)
    return path


def _components(name, values):
    """{name: values} for a scalar, {name_x: ..., name_y: ...} for a vector (columns)."""
    values = np.asarray(values)
    if values.ndim == 1 or values.shape[1] == 1:
        return {name: values.reshape(-1).tolist()}
    return {f"{name}_{'xyz'[i]}": values[:, i].tolist() for i in range(values.shape[1])}


def line_profile(fields, boundaries=()):
    """Every field along a line mesh (tdim 1), for ``profile.json``. Collective; the result is
    complete on rank 0 (None elsewhere).

    Fields are sampled at the cell midpoints (where DG0, P1 and P2 are all at their most
    accurate), sorted along the line: ``{"coordinate": axis name, "<axis>": [...], "eps_s":
    [...], "u_s_x": [...], ...}``. ``boundaries`` = [(name, vertex indices)] adds, under
    ``"walls"``, each end's state: the fields at the end point (DG0 from the cell there)."""
    f0 = next(iter(fields.values()))
    mesh = f0.function_space.mesh
    if mesh.topology.dim != 1:
        raise ValueError(f"line_profile needs a line mesh (tdim 1), got tdim {mesh.topology.dim}")
    comm, gdim = mesh.comm, mesh.geometry.dim
    cells = np.arange(mesh.topology.index_map(1).size_local, dtype=np.int32)
    x = dolfinx.mesh.compute_midpoints(mesh, 1, cells)
    spread = np.ptp(mesh.geometry.x[:, :gdim], axis=0) if len(mesh.geometry.x) else np.zeros(gdim)
    comm.Allreduce(MPI.IN_PLACE, spread, op=MPI.MAX)
    axis = int(np.argmax(spread))
    local = {"x": x[:, axis], **{k: np.reshape(fn.eval(x, cells), (len(cells), -1)) for k, fn in fields.items()}}
    mesh.topology.create_connectivity(0, 1)
    v2c = mesh.topology.connectivity(0, 1)
    n_owned_v = mesh.topology.index_map(0).size_local
    ends = []
    for name, vertices in boundaries:
        for v in vertices:
            if v < n_owned_v:
                c = np.array([v2c.links(v)[0]], dtype=np.int32)
                p = mesh.geometry.x[dolfinx.mesh.entities_to_geometry(mesh, 0, np.array([v], dtype=np.int32))[0]]
                ends.append((name, float(p[0, axis]), {k: np.reshape(fn.eval(p, c), -1) for k, fn in fields.items()}))
    gathered = comm.gather((local, ends), root=0)
    if comm.rank != 0:
        return None
    order = np.argsort(np.concatenate([g[0]["x"] for g in gathered]))
    name_of_axis = "xyz"[axis]
    out = {"coordinate": name_of_axis,
           name_of_axis: np.concatenate([g[0]["x"] for g in gathered])[order].tolist()}
    for k in fields:
        out.update(_components(k, np.concatenate([g[0][k] for g in gathered])[order]))
    walls = {}
    for name, pos, vals in (e for g in gathered for e in g[1]):
        entry = {name_of_axis: pos}
        for k, val in vals.items():
            entry.update({c: v[0] for c, v in _components(k, np.atleast_2d(val)).items()})
        walls[name] = entry
    if walls:
        out["walls"] = walls
    return out


def global_dofs(*spaces_or_functions):
    """Total number of global degrees of freedom of the given FunctionSpaces/Functions."""
    n = 0
    for s in spaces_or_functions:
        V = getattr(s, "function_space", s)
        im = V.dofmap.index_map
        n += im.size_global * V.dofmap.index_map_bs
    return int(n)


def field_min_max(u):
    """(min, max, number of non-finite values) of a Function's owned dof values over all ranks
    (nodal values: for P2 the extremes between nodes are not seen). Collective."""
    V = u.function_space
    n = V.dofmap.index_map.size_local * V.dofmap.index_map_bs
    a = u.x.array[:n].real
    finite = np.isfinite(a)
    lo = float(a[finite].min()) if finite.any() else math.inf
    hi = float(a[finite].max()) if finite.any() else -math.inf
    comm = V.mesh.comm
    lo = comm.allreduce(lo, op=MPI.MIN)
    hi = comm.allreduce(hi, op=MPI.MAX)
    bad = comm.allreduce(int(a.size - finite.sum()), op=MPI.SUM)
    return lo, hi, bad


def integrate(expr, mesh=None, dx=None):
    """Global integral of a UFL expression or Function over the mesh (or the measure ``dx``),
    e.g. the solids volume ``integrate(eps_s)``. Collective; compiles a small form (JIT-cached)."""
    import ufl

    domain = mesh.ufl_domain() if mesh is not None else ufl.domain.extract_unique_domain(expr)
    comm = mesh.comm if mesh is not None else domain.ufl_cargo().comm
    measure = dx if dx is not None else ufl.dx(domain=domain)
    value = fem.assemble_scalar(fem.form(expr * measure))
    return float(comm.allreduce(value, op=MPI.SUM))


# --------------------------------------------------------------------------------------------
# ParaView field series
# --------------------------------------------------------------------------------------------

def _element_tag(V):
    """'P2', 'P1', 'DG0', ... for a (possibly blocked) Lagrange space."""
    e = V.ufl_element()
    return ("DG" if e.discontinuous else str(e.family_name)) + str(e.degree)


def _is_sub(V):
    return len(V.component()) > 0


class _Field:
    """One field of a FieldWriter and the Function written for it in one format.

    ``out`` is the user's Function itself (renamed only while it is written) or an output
    Function created once at construction; ``update()`` refreshes it without allocating."""

    def __init__(self, name, unit, func, fmt, mesh_degree, spaces):
        self.name, self.unit, self.func = name, unit, func
        self.label = array_name(name, unit)
        V = func.function_space
        e = V.ufl_element()
        self.element = f"{_element_tag(V)}{tuple(e.reference_value_shape) or ''}"
        mesh = V.mesh
        self._collapsed = None
        src = func
        if _is_sub(V):  # a sub-Function of a mixed space: copy it into a collapsed Function
            key = ("collapsed", id(func))
            if key not in spaces:  # shared by the formats
                Vc, dofs = V.collapse()
                spaces[key] = (fem.Function(Vc, name=self.label), np.asarray(dofs, dtype=np.int32))
            self._collapsed = spaces[key]
            src = self._collapsed[0]
        self._src = src
        if str(e.family_name) != "P":
            if fmt == "vtk":
                raise ValueError(f"field {name!r}: VTK output needs a Lagrange or DG field, got {e}")
        if fmt == "xdmf":
            direct = str(e.family_name) == "P" and (
                (not e.discontinuous and e.degree == mesh_degree) or (e.discontinuous and e.degree == 0))
        else:
            direct = True
        if direct:
            self.out, self._interp = src, False
            self.center = "Cell" if (e.discontinuous and e.degree == 0) else "Node"
            self.written_as = self.element
        else:
            shape = tuple(e.reference_value_shape)
            key = ("P", mesh_degree, shape)
            if key not in spaces:
                spaces[key] = fem.functionspace(mesh, basix.ufl.element(
                    "Lagrange", mesh.basix_cell(), mesh_degree, shape=shape or None,
                    dtype=dolfinx.default_real_type))
            self.out, self._interp = fem.Function(spaces[key], name=self.label), True
            self.center = "Node"
            self.written_as = (f"P{mesh_degree}{shape or ''}, the {self.element} field interpolated "
                               f"at the mesh nodes")
        self.group = _element_tag(self.out.function_space)

    def update(self):
        if self._collapsed is not None:
            self._collapsed[0].x.array[:] = self.func.x.array[self._collapsed[1]]
        if self._interp:
            self.out.interpolate(self._src)

    @contextlib.contextmanager
    def named(self):
        """The output Function carries the ParaView array name while it is written."""
        old = self.out.name
        self.out.name = self.label
        try:
            yield self.out
        finally:
            self.out.name = old


class FieldWriter:
    """A time series of named Functions for ParaView.

    Parameters
    ----------
    comm : the communicator (the mesh's).
    folder : output folder (created); files are ``<basename>.xdmf/.h5`` or ``<basename>_<P2|P1|DG0>.pvd``
        and the sidecar ``<basename>.json``.
    fields : dict name -> dolfinx Function, all on one mesh.
    units : dict name -> unit string (``"m/s"``, ``"-"``); a field without a unit keeps its bare name.
    fmt : ``"xdmf"`` (one XDMF file, P2 fields interpolated to the mesh degree once per write into
        output Functions created here, DG0 as cell data), ``"vtk"`` (VTKFile .pvd, one per element,
        P2 exact), or a tuple of both.
    basename : file stem (e.g. ``"fields_restart"`` for the series of a resumed run).

    ``write(t)`` needs strictly increasing times. Use as a context manager or call ``close()``.
    Every method is collective.
    """

    FORMATS = ("xdmf", "vtk")

    def __init__(self, comm, folder, fields, units=None, fmt="xdmf", basename="fields"):
        fmts = (fmt,) if isinstance(fmt, str) else tuple(fmt)
        bad = [f for f in fmts if f not in self.FORMATS] or ([] if fmts else ["(none)"])
        if bad:
            raise ValueError(f"invalid fmt = {fmt!r}: allowed 'xdmf', 'vtk' or a tuple of them")
        if not fields:
            raise ValueError("FieldWriter needs at least one field")
        units = dict(units or {})
        unknown = sorted(set(units) - set(fields))
        if unknown:
            raise ValueError(f"units given for unknown fields {unknown}; fields are {sorted(fields)}")
        meshes = {id(f.function_space.mesh) for f in fields.values()}
        if len(meshes) != 1:
            raise ValueError("all fields of a FieldWriter must live on one mesh")
        self.mesh = next(iter(fields.values())).function_space.mesh
        if comm.size != self.mesh.comm.size:
            raise ValueError(f"comm has {comm.size} ranks but the mesh's has {self.mesh.comm.size}")
        labels = [array_name(n, units.get(n)) for n in fields]
        if len(set(labels)) != len(labels):
            raise ValueError(f"field array names are not unique: {labels}")
        self.comm, self.fmts, self.basename = comm, fmts, basename
        self.folder = os.path.abspath(folder)
        self.units = {n: units.get(n) for n in fields}
        if comm.rank == 0:
            os.makedirs(self.folder, exist_ok=True)
        comm.barrier()
        self.times = []
        self._closed = False
        mesh_degree = self.mesh.geometry.cmaps[0].degree
        spaces = {}
        self._fields = {fmt_: [_Field(n, units.get(n), f, fmt_, mesh_degree, spaces)
                               for n, f in fields.items()] for fmt_ in fmts}
        self._xdmf = None
        self._vtk = {}
        if "xdmf" in fmts:
            self._xdmf = dio.XDMFFile(comm, self.path("xdmf"), "w")
            self._xdmf.write_mesh(self.mesh)
        if "vtk" in fmts:
            for fl in self._fields["vtk"]:
                self._vtk.setdefault(fl.group, [None, []])[1].append(fl)
            for group, entry in self._vtk.items():
                entry[0] = dio.VTKFile(comm, self.path("vtk", group), "w")
        self._write_sidecar()

    def path(self, fmt="xdmf", group=None):
        """Absolute path of the XDMF file, or of the .pvd file of element ``group`` ('P2', ...)."""
        if fmt == "xdmf":
            return os.path.join(self.folder, f"{self.basename}.xdmf")
        return os.path.join(self.folder, f"{self.basename}_{group}.pvd")

    @property
    def sidecar(self):
        return os.path.join(self.folder, f"{self.basename}.json")

    def write(self, t):
        """Write all fields at time ``t`` (> the previous time). Collective."""
        if self._closed:
            raise RuntimeError("FieldWriter.write after close()")
        t = float(t)
        if not math.isfinite(t) or (self.times and t <= self.times[-1]):
            raise ValueError(f"output time t = {t!r} must be finite and after the previous "
                             f"{self.times[-1] if self.times else None!r}")
        for fields in self._fields.values():
            for fl in fields:
                fl.update()
        if self._xdmf is not None:
            for fl in self._fields["xdmf"]:
                with fl.named() as u:
                    self._xdmf.write_function(u, t)
            self._xdmf.flush()  # the HDF5 file stays readable if the run is killed later
        for vtkfile, fields in self._vtk.values():
            with contextlib.ExitStack() as stack:
                funcs = [stack.enter_context(fl.named()) for fl in fields]
                vtkfile.write_function(funcs, t)
        self.times.append(t)
        self._write_sidecar()

    def close(self):
        if self._closed:
            return
        if self._xdmf is not None:
            self._xdmf.close()
        for vtkfile, _ in self._vtk.values():
            vtkfile.close()
        self._closed = True
        self._write_sidecar()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def _write_sidecar(self):
        if self.comm.rank != 0:
            return
        files = {}
        if "xdmf" in self.fmts:
            files["xdmf"] = os.path.basename(self.path("xdmf"))
            files["h5"] = f"{self.basename}.h5"
        if "vtk" in self.fmts:
            files["vtk"] = {g: os.path.basename(self.path("vtk", g)) for g in self._vtk}
        fields = {}
        first = self._fields[self.fmts[0]]
        for i, fl in enumerate(first):
            d = {"unit": fl.unit, "array": fl.label, "element": fl.element}
            for fmt_ in self.fmts:
                f2 = self._fields[fmt_][i]
                d[fmt_] = {"written_as": f2.written_as, "center": f2.center,
                           "file": files["xdmf"] if fmt_ == "xdmf" else files["vtk"][f2.group]}
            fields[fl.name] = d
        atomic_write_json(self.sidecar, {
            "format": list(self.fmts), "folder": self.folder, "files": files,
            "open_in_paraview": [self.path("xdmf")] if "xdmf" in self.fmts else
            [self.path("vtk", g) for g in self._vtk],
            "fields": fields, "times": self.times, "steps_written": len(self.times),
            "complete": self._closed, "ranks": self.comm.size, "fem_tfm_version": __version__,
            "dolfinx_version": dolfinx.__version__,
            "note": "open the XDMF file by its absolute path (ParaView's XDMF reader joins a relative "
                    "path wrongly); arrays are named 'name [unit]'"})


# --------------------------------------------------------------------------------------------
# run summary
# --------------------------------------------------------------------------------------------

SUMMARY_KEYS = ("status", "t_reached", "steps", "rejected_steps", "newton_iterations_mean",
                "newton_iterations_max", "dofs", "ranks", "wall_time_s", "assembly_time_s",
                "solve_time_s", "jit_time_s", "solids_volume_initial", "solids_volume_final",
                "solids_volume_net_inflow", "eps_s_min", "eps_s_max", "theta_t_min")

_TIMES = ("assembly", "solve", "jit", "output", "checkpoint")


def _now():
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


class Summary:
    """Run statistics, written as ``summary.json`` by :meth:`write` (rank 0, atomically).

    Record each attempted time step with :meth:`record_step`, the fields' extremes with
    :meth:`observe_fields` (collective; ``eps_s_min/max`` and ``theta_t_min`` are the extremes
    over every observation of the run), timings with :meth:`add_time`/:meth:`timed` or
    :meth:`set` (e.g. from PETSc events), the solids volumes with :meth:`set`, and the end with
    :meth:`finish`. :meth:`state`/:meth:`restore` carry it across a restart (store the state in
    the checkpoint's ``extra``). Only ``observe_fields`` and ``set_dofs`` communicate.
    """

    def __init__(self, comm=None, t_start=0.0, **meta):
        self.comm = comm if comm is not None else MPI.COMM_WORLD
        self._t0 = time.perf_counter()
        self._wall_before = 0.0
        self.meta = dict(meta)
        self.started_at = _now()
        self.status, self.message = "running", None
        self.t_start = float(t_start)
        self.t_reached = float(t_start)
        self.steps = 0
        self.rejected_steps = 0
        self.restarts = 0
        self.newton = []          # Newton iterations of accepted steps
        self.newton_rejected = 0  # Newton iterations spent in rejected attempts
        self.linear_iterations = 0
        self.dt_history = []      # [t at the end of the step, dt] of accepted steps
        self.rejected_history = []  # [t at the start, dt, reason]
        self.times = {k: 0.0 for k in _TIMES}
        self.values = {k: None for k in ("dofs", "solids_volume_initial", "solids_volume_final",
                                         "solids_volume_net_inflow")}
        self.extremes = {}        # name -> [min, max] over the run
        self.final = {}           # name -> {"min", "max", "nonfinite"} at the last observation
        self.nonfinite = {}       # name -> number of non-finite dof values seen

    # recording -------------------------------------------------------------------------------
    def record_step(self, t, dt, accepted=True, newton_iterations=None, reason=None,
                    linear_iterations=None):
        """One attempted step of size ``dt``; ``t`` is the time reached by an accepted step and
        the start time of a rejected one; ``reason`` e.g. the SNES converged reason."""
        t, dt = float(t), float(dt)
        if linear_iterations is not None:
            self.linear_iterations += int(linear_iterations)
        if accepted:
            self.steps += 1
            self.t_reached = t
            self.dt_history.append([t, dt])
            if newton_iterations is not None:
                self.newton.append(int(newton_iterations))
        else:
            self.rejected_steps += 1
            if reason is not None:
                reason = int(reason) if isinstance(reason, (int, np.integer)) else str(reason)
            self.rejected_history.append([t, dt, reason])
            if newton_iterations is not None:
                self.newton_rejected += int(newton_iterations)

    def observe_fields(self, **fields):
        """Update the extremes of the named Functions (``eps_s=..., theta_t=...``). Collective."""
        for name, u in fields.items():
            lo, hi, bad = field_min_max(u)
            old = self.extremes.get(name, [math.inf, -math.inf])
            self.extremes[name] = [min(old[0], lo), max(old[1], hi)]
            self.final[name] = {"min": lo, "max": hi, "nonfinite": bad}
            if bad:
                self.nonfinite[name] = self.nonfinite.get(name, 0) + bad

    def set_dofs(self, *spaces_or_functions):
        """The total global dof count of the given spaces/Functions (or one int)."""
        if len(spaces_or_functions) == 1 and isinstance(spaces_or_functions[0], (int, np.integer)):
            self.values["dofs"] = int(spaces_or_functions[0])
        else:
            self.values["dofs"] = global_dofs(*spaces_or_functions)

    def set(self, **values):
        """Set any value: ``solids_volume_initial=...``, ``assembly_time_s=...`` (replaces the
        accumulated time), ``dofs=...`` or a key of your own."""
        for k, v in values.items():
            if k.endswith("_time_s") and k[:-7] in self.times:
                self.times[k[:-7]] = float(v)
            else:
                self.values[k] = v

    def add_time(self, what, seconds):
        """Add ``seconds`` to ``<what>_time_s`` (assembly, solve, jit, output, checkpoint or new)."""
        self.times[what] = self.times.get(what, 0.0) + float(seconds)

    @contextlib.contextmanager
    def timed(self, what):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.add_time(what, time.perf_counter() - t0)

    def finish(self, status="completed", message=None):
        """The end state: 'completed', 'diverged', 'failed', 'interrupted', ..."""
        self.status, self.message = str(status), message

    # output ----------------------------------------------------------------------------------
    @property
    def wall_time_s(self):
        return self._wall_before + time.perf_counter() - self._t0

    def as_dict(self):
        """Everything as a JSON-ready dict (non-finite numbers become null, listed under
        ``nonfinite_keys``)."""
        nn = self.newton
        dts = [dt for _, dt in self.dt_history]
        v = dict(self.values)
        d = {
            "status": self.status, "message": self.message,
            "t_start": self.t_start, "t_reached": self.t_reached,
            "steps": self.steps, "rejected_steps": self.rejected_steps,
            "newton_iterations_mean": float(np.mean(nn)) if nn else 0.0,
            "newton_iterations_max": int(max(nn)) if nn else 0,
            "newton_iterations_total": int(sum(nn)) + self.newton_rejected,
            "linear_iterations_total": self.linear_iterations,
            "dofs": v.pop("dofs"), "ranks": self.comm.size,
            "wall_time_s": self.wall_time_s,
        }
        for k in _TIMES:
            d[f"{k}_time_s"] = self.times.get(k, 0.0)
        for k, x in self.times.items():
            d.setdefault(f"{k}_time_s", x)
        vi, vf, vn = (v.pop(k) for k in ("solids_volume_initial", "solids_volume_final",
                                         "solids_volume_net_inflow"))
        d.update(solids_volume_initial=vi, solids_volume_final=vf, solids_volume_net_inflow=vn)
        if None not in (vi, vf, vn):
            err = float(vf) - float(vi) - float(vn)
            d["solids_volume_balance_error"] = err
            d["solids_volume_balance_error_relative"] = err / max(abs(float(vi)), 1e-300)
        ext = self.extremes
        d["eps_s_min"] = ext["eps_s"][0] if "eps_s" in ext else None
        d["eps_s_max"] = ext["eps_s"][1] if "eps_s" in ext else None
        d["theta_t_min"] = ext["theta_t"][0] if "theta_t" in ext else None
        d["theta_t_max"] = ext["theta_t"][1] if "theta_t" in ext else None
        d["field_extremes"] = {n: {"min": a, "max": b} for n, (a, b) in ext.items()}
        d["fields_final"] = self.final
        d["nonfinite_values"] = self.nonfinite
        d["dt_min"] = min(dts) if dts else None
        d["dt_max"] = max(dts) if dts else None
        d["dt_last"] = dts[-1] if dts else None
        d["dt_history"] = self.dt_history
        d["rejected_history"] = self.rejected_history
        d["restarts"] = self.restarts
        d.update(v)  # the caller's own values
        d["meta"] = self.meta
        d["started_at"], d["updated_at"] = self.started_at, _now()
        d["fem_tfm_version"], d["dolfinx_version"] = __version__, dolfinx.__version__
        bad = []
        d = _json_ready(d, nonfinite=bad)
        d["nonfinite_keys"] = bad
        return d

    def write(self, path):
        """Write the summary on rank 0 through a temporary file and ``os.replace``. ``path`` is a
        ``.json`` file, or else a folder (created if need be) to hold ``summary.json``. Not
        collective: any rank may call it, only rank 0 writes. Returns the absolute file path."""
        path = os.path.abspath(path)
        if not path.endswith(".json"):
            path = os.path.join(path, "summary.json")
        if self.comm.rank == 0:
            atomic_write_json(path, self.as_dict())
        return path

    def state(self):
        """A JSON-ready dict to put in a checkpoint's ``extra`` and give to :meth:`restore`."""
        return _json_ready({
            "wall_time_s": self.wall_time_s, "t_start": self.t_start, "t_reached": self.t_reached,
            "steps": self.steps, "rejected_steps": self.rejected_steps, "restarts": self.restarts,
            "newton": self.newton, "newton_rejected": self.newton_rejected,
            "linear_iterations": self.linear_iterations, "dt_history": self.dt_history,
            "rejected_history": self.rejected_history, "times": self.times,
            "values": self.values, "extremes": self.extremes, "final": self.final,
            "nonfinite": self.nonfinite, "started_at": self.started_at, "meta": self.meta})

    def restore(self, state):
        """Continue the statistics of an earlier run (counts one more restart)."""
        s = dict(state)
        self._wall_before = float(s["wall_time_s"])
        self._t0 = time.perf_counter()
        for k in ("t_start", "t_reached"):
            setattr(self, k, float(s[k]))
        for k in ("steps", "rejected_steps", "newton_rejected", "linear_iterations"):
            setattr(self, k, int(s[k]))
        self.restarts = int(s.get("restarts", 0)) + 1
        self.newton = [int(x) for x in s["newton"]]
        self.dt_history = [list(x) for x in s["dt_history"]]
        self.rejected_history = [list(x) for x in s["rejected_history"]]
        self.times = {k: float(x) for k, x in s["times"].items()}
        self.values.update(s["values"])
        self.extremes = {k: [math.inf if a is None else a, -math.inf if b is None else b]
                         for k, (a, b) in s["extremes"].items()}
        self.final = dict(s["final"])
        self.nonfinite = dict(s["nonfinite"])
        self.started_at = s.get("started_at", self.started_at)
        self.meta = {**s.get("meta", {}), **self.meta}
        self.status = "running"
        return self


# --------------------------------------------------------------------------------------------
# checkpoints
# --------------------------------------------------------------------------------------------

CHECKPOINT_FORMAT = "fem_tfm-checkpoint"
CHECKPOINT_VERSION = 1
_META = "checkpoint.json"
_CKPT_RE = re.compile(r"^chk_(\d{6,})_step_(\d+)$")
_TMP_PREFIX = ".tmp-chk_"


#: how the last read_checkpoint restored its data (for logs and tests): path, mode
#: ("same-partition": local arrays copied; "by-cell": matched by original cell index), rebuilt_mesh
last_read_info = {}


class CheckpointError(RuntimeError):
    """A checkpoint could not be written or read (raised on every rank alike)."""


class CheckpointDamaged(CheckpointError):
    """A checkpoint's files are missing, truncated or unreadable (read_checkpoint then falls
    back to the one before it)."""


def _agree(comm, error, cls=CheckpointError):
    """Raise ``cls`` on every rank if any rank has an error message (collective)."""
    errors = comm.allgather(error)
    msgs = [f"rank {r}: {e}" for r, e in enumerate(errors) if e]
    if msgs:
        raise cls("; ".join(msgs))


def _write_npz(path, arrays):
    """Write one rank's arrays (fsync'ed). A separate function so that tests can break it."""
    with open(path, "wb") as f:
        np.savez(f, **arrays)
        f.flush()
        os.fsync(f.fileno())
    return os.path.getsize(path)


def _element_descriptor(e):
    if e.is_mixed:
        return {"mixed": [_element_descriptor(s) for s in e.sub_elements]}
    shape = list(e.reference_value_shape)
    return {"family": e.element_family.name, "cell": e.cell_type.name, "degree": int(e.degree),
            "lagrange_variant": e.lagrange_variant.name, "discontinuous": bool(e.discontinuous),
            "shape": shape}


def _element_from_descriptor(d):
    if "mixed" in d:
        return basix.ufl.mixed_element([_element_from_descriptor(s) for s in d["mixed"]])
    return basix.ufl.element(basix.ElementFamily[d["family"]], basix.CellType[d["cell"]], d["degree"],
                             lagrange_variant=basix.LagrangeVariant[d["lagrange_variant"]],
                             shape=tuple(d["shape"]) or None, discontinuous=d["discontinuous"],
                             dtype=dolfinx.default_real_type)


def list_checkpoints(folder):
    """Complete checkpoints in ``folder``, oldest first (by write order). Not collective."""
    try:
        names = os.listdir(folder)
    except FileNotFoundError:
        return []
    found = []
    for n in names:
        m = _CKPT_RE.match(n)
        p = os.path.join(folder, n)
        if m and os.path.isfile(os.path.join(p, _META)):
            found.append((int(m.group(1)), p))
    return [p for _, p in sorted(found)]


def latest_checkpoint(folder):
    """The newest complete checkpoint folder in ``folder``, or None. Not collective."""
    found = list_checkpoints(folder)
    return found[-1] if found else None


def _mesh_arrays(mesh):
    tdim = mesh.topology.dim
    imap = mesh.topology.index_map(tdim)
    ncells = imap.size_local + imap.num_ghosts
    gdofs = mesh.geometry.dofmaps[0][:ncells]
    gdim = mesh.geometry.dim
    return {
        "cells": np.asarray(mesh.topology.original_cell_index[:ncells], dtype=np.int64),
        "num_owned_cells": np.int64(imap.size_local),
        "cell_coords": np.ascontiguousarray(mesh.geometry.x[gdofs][:, :, :gdim], dtype=np.float64),
        "cell_nodes": np.asarray(mesh.geometry.input_global_indices, dtype=np.int64)[gdofs],
    }


def write_checkpoint(folder, mesh, functions, t, step, extra=None, keep=2):
    """Save ``functions`` (dict name -> Function on ``mesh``), ``t``, ``step`` and the
    JSON-serialisable ``extra`` into a new checkpoint under ``folder``. Collective.

    The checkpoint is written into ``folder/.tmp-chk_...`` and renamed to
    ``folder/chk_<serial>_step_<step>`` only when every rank's file and ``checkpoint.json`` are
    written and fsync'ed, so a run killed at any moment leaves the previous checkpoints intact.
    Afterwards all but the newest ``keep`` (>= 1) complete checkpoints and any leftover temporary
    folders are deleted. Returns the new checkpoint's path. One writer per folder."""
    comm = mesh.comm
    keep = int(keep)
    if keep < 1:
        raise ValueError(f"invalid keep = {keep!r}: allowed >= 1")
    if not functions:
        raise ValueError("write_checkpoint needs at least one Function")
    for name, u in functions.items():
        if not isinstance(name, str) or not name:
            raise ValueError(f"checkpoint Function names must be non-empty strings, got {name!r}")
        if u.function_space.mesh is not mesh:
            raise ValueError(f"checkpoint Function {name!r} is not on the given mesh")
        if _is_sub(u.function_space):
            raise ValueError(f"checkpoint Function {name!r} is a sub-Function; checkpoint its parent "
                             f"(or a collapsed copy)")
    t, step = float(t), int(step)
    extra = {} if extra is None else extra
    extra_json = _json_ready(extra)
    json.dumps(extra_json, allow_nan=False)  # TypeError here on every rank alike
    folder = os.path.abspath(folder)

    # 1. rank 0 makes the temporary folder
    tmp = err = None
    if comm.rank == 0:
        try:
            os.makedirs(folder, exist_ok=True)
            serials = [int(m.group(1)) for n in os.listdir(folder)
                       for m in [_CKPT_RE.match(n) or re.match(r"^\.tmp-chk_(\d+)_", n)] if m]
            serial = max(serials, default=0) + 1
            final_name = f"chk_{serial:06d}_step_{max(step, 0):08d}"
            tmp = os.path.join(folder, f".tmp-{final_name}")
            os.mkdir(tmp)
        except Exception as ex:  # noqa: BLE001 - reported on every rank
            err = f"cannot create a checkpoint folder in {folder}: {ex!r}"
    tmp, err = comm.bcast((tmp, err), root=0)
    if err:
        raise CheckpointError(err)

    # 2. every rank writes its file
    rank_file = f"rank_{comm.rank:05d}.npz"
    size = err = None
    info = []
    try:
        arrays = _mesh_arrays(mesh)
        for i, (name, u) in enumerate(functions.items()):
            V = u.function_space
            arrays[f"f{i}_values"] = u.x.array
            arrays[f"f{i}_dofmap"] = V.dofmap.list
            info.append({"name": name, "key": f"f{i}", "element": _element_descriptor(V.ufl_element()),
                         "bs": int(V.dofmap.bs), "index_map_bs": int(V.dofmap.index_map_bs),
                         "dtype": str(u.x.array.dtype),
                         "needs_dof_transformations": bool(V.element.needs_dof_transformations),
                         "num_dofs_global": global_dofs(V)})
        size = _write_npz(os.path.join(tmp, rank_file), arrays)
    except Exception as ex:  # noqa: BLE001
        err = f"writing {rank_file}: {ex!r}"
    _agree(comm, err)
    sizes = comm.gather((rank_file, size), root=0)

    # 3. rank 0 completes it: checkpoint.json, fsync, rename, prune
    final = err = None
    if comm.rank == 0:
        try:
            cmap = mesh.geometry.cmaps[0]
            meta = {
                "format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, "t": t, "step": step,
                "extra": extra_json, "ranks": comm.size, "files": dict(sizes), "functions": info,
                "mesh": {"cell": mesh.topology.cell_name(), "gdim": int(mesh.geometry.dim),
                         "coordinate_degree": int(cmap.degree),
                         "coordinate_variant": int(cmap.variant),
                         "num_cells_global": int(mesh.topology.index_map(mesh.topology.dim).size_global),
                         "num_nodes_global": int(mesh.geometry.index_map().size_global)},
                "created": _now(), "fem_tfm_version": __version__,
                "dolfinx_version": dolfinx.__version__}
            with open(os.path.join(tmp, _META), "w") as f:
                json.dump(meta, f, indent=1, allow_nan=False)
                f.flush()
                os.fsync(f.fileno())
            _fsync_dir(tmp)
            final = os.path.join(folder, os.path.basename(tmp)[len(".tmp-"):])
            os.rename(tmp, final)  # the commit point
            _fsync_dir(folder)
            for old in list_checkpoints(folder)[:-keep]:
                shutil.rmtree(old, ignore_errors=True)
            for n in os.listdir(folder):
                if n.startswith(_TMP_PREFIX):
                    shutil.rmtree(os.path.join(folder, n), ignore_errors=True)
        except Exception as ex:  # noqa: BLE001
            err = f"completing the checkpoint {tmp}: {ex!r}"
    final, err = comm.bcast((final, err), root=0)
    if err:
        raise CheckpointError(err)
    return final


def _load_files(comm, path, files):
    """{key: arrays} of the rank files ``files`` ({key: file name}); a damaged file on any rank
    raises CheckpointDamaged on all."""
    data, err = {}, None
    try:
        data = {k: _load_npz(os.path.join(path, f)) for k, f in files.items()}
    except Exception as ex:  # noqa: BLE001
        err = f"{path}: {ex!r}"
    _agree(comm, err, CheckpointDamaged)
    return data


def _load_npz(path):
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def _rebuild_mesh(comm, meta, files_data):
    """The checkpoint's mesh, distributed over ``comm`` with shared-facet ghosting. The cells are
    passed in the order of the saved original cell indices, so the new mesh's
    ``original_cell_index`` i is the i-th smallest saved index."""
    md = meta["mesh"]
    gdim = md["gdim"]
    cell = md["cell"]
    nnodes = None
    if comm.rank == 0:
        ids = np.concatenate([d["cells"][:int(d["num_owned_cells"])] for d in files_data])
        nodes = np.concatenate([d["cell_nodes"][:int(d["num_owned_cells"])] for d in files_data])
        coords = np.concatenate([d["cell_coords"][:int(d["num_owned_cells"])] for d in files_data])
        order = np.argsort(ids, kind="stable")
        nodes, coords = nodes[order], coords[order]
        nnodes = nodes.shape[1]
        uniq, first, inv = np.unique(nodes.ravel(), return_index=True, return_inverse=True)
        x = coords.reshape(-1, gdim)[first]
        cells = inv.reshape(nodes.shape).astype(np.int64)
    nnodes = comm.bcast(nnodes, root=0)
    if comm.rank != 0:
        cells = np.empty((0, nnodes), dtype=np.int64)
        x = np.empty((0, gdim), dtype=np.float64)
    element = basix.ufl.element("Lagrange", cell, md["coordinate_degree"],
                                lagrange_variant=basix.LagrangeVariant(md["coordinate_variant"]),
                                shape=(gdim,), dtype=dolfinx.default_real_type)
    part = dolfinx.mesh.create_cell_partitioner(dolfinx.graph.partitioner(),
                                                dolfinx.mesh.GhostMode.shared_facet, 2)
    return dolfinx.mesh.create_mesh(comm, cells, element, x.astype(dolfinx.default_real_type), part)


def _read_one(path, target, names):
    """Read one checkpoint folder (collective). ``target`` is a Mesh or a communicator.
    Raises CheckpointDamaged for broken files, CheckpointError when it does not fit the caller's
    mesh or names."""
    comm = target if isinstance(target, MPI.Comm) else target.comm
    meta = err = None
    try:
        with open(os.path.join(path, _META)) as f:
            meta = json.load(f)
        if meta.get("format") != CHECKPOINT_FORMAT or meta.get("version") != CHECKPOINT_VERSION:
            raise ValueError(f"not a {CHECKPOINT_FORMAT} version {CHECKPOINT_VERSION} checkpoint")
        for fname, size in meta["files"].items():
            p = os.path.join(path, fname)
            if not os.path.isfile(p) or os.path.getsize(p) != size:
                raise ValueError(f"{fname} is missing or has the wrong size")
    except Exception as ex:  # noqa: BLE001
        err = f"{path}: {ex!r}"
    _agree(comm, err, CheckpointDamaged)
    saved = {f["name"]: f for f in meta["functions"]}
    into = names if isinstance(names, dict) else None
    wanted = list(saved) if names is None else list(names)
    missing = [n for n in wanted if n not in saved]
    if missing:
        raise CheckpointError(f"{path} has no Function(s) {missing}; it has {list(saved)}")
    rebuilt = isinstance(target, MPI.Comm)
    files = sorted(meta["files"])
    same_layout = (not rebuilt) and meta["ranks"] == comm.size

    # load: this rank's file (same rank count), or all files (another partition)
    if same_layout:
        data = _load_files(comm, path, {comm.rank: f"rank_{comm.rank:05d}.npz"})
    else:
        data = _load_files(comm, path, dict(enumerate(files)))

    mesh = target
    if rebuilt:
        err = None
        try:
            mesh = _rebuild_mesh(comm, meta, list(data.values()))
        except Exception as ex:  # noqa: BLE001
            err = f"{path}: rebuilding the mesh: {ex!r}"
        _agree(comm, err, CheckpointDamaged)

    # the Functions to fill
    out, err = {}, None
    try:
        spaces = {}
        for n in wanted:
            if into is not None:
                u = into[n]
                if u.function_space.mesh is not mesh:
                    raise ValueError(f"Function {n!r} given to fill is not on the given mesh")
                if _is_sub(u.function_space):
                    raise ValueError(f"Function {n!r} given to fill is a sub-Function")
            else:
                key = json.dumps(saved[n]["element"], sort_keys=True)
                if key not in spaces:
                    spaces[key] = fem.functionspace(mesh, _element_from_descriptor(saved[n]["element"]))
                u = fem.Function(spaces[key], name=n)
            if int(u.function_space.dofmap.bs) != saved[n]["bs"] or \
                    global_dofs(u.function_space) != saved[n]["num_dofs_global"]:
                raise ValueError(f"Function {n!r}: its space does not match the saved one "
                                 f"({saved[n]['element']}, {saved[n]['num_dofs_global']} dofs)")
            out[n] = u
    except Exception as ex:  # noqa: BLE001
        err = f"{path}: {ex!r}"
    _agree(comm, err)

    cur = _mesh_arrays(mesh)
    scale = max(1.0, float(comm.allreduce(np.abs(cur["cell_coords"]).max(initial=0.0), op=MPI.MAX)))
    tol = 1e-10 * scale

    # fast path: the same partition -> copy each local array, ghosts included
    if same_layout:
        own = data[comm.rank]
        ok = (own["cells"].shape == cur["cells"].shape and np.array_equal(own["cells"], cur["cells"])
              and own["cell_coords"].shape == cur["cell_coords"].shape
              and np.allclose(own["cell_coords"], cur["cell_coords"], rtol=0.0, atol=tol))
        for n in wanted:
            k = saved[n]["key"]
            ok = ok and np.array_equal(own[f"{k}_dofmap"], out[n].function_space.dofmap.list) \
                and own[f"{k}_values"].shape == out[n].x.array.shape
        if comm.allreduce(bool(ok), op=MPI.LAND):
            for n in wanted:
                out[n].x.array[:] = own[f"{saved[n]['key']}_values"]
            last_read_info.clear()
            last_read_info.update(path=path, mode="same-partition", rebuilt_mesh=False)
            return out, meta["t"], meta["step"], meta["extra"], mesh
        data = _load_files(comm, path, dict(enumerate(files)))  # another partition, same rank count

    # general path: match cells by original input index, dofs by their position in the cell
    err = None
    try:
        ids, coords, vals = [], [], {n: [] for n in wanted}
        for i in sorted(data):
            d = data.pop(i)
            no = int(d["num_owned_cells"])
            ids.append(d["cells"][:no])
            coords.append(d["cell_coords"][:no])
            for n in wanted:
                k, bs = saved[n]["key"], saved[n]["bs"]
                dm = d[f"{k}_dofmap"][:no].astype(np.int64)
                idx = (dm[:, :, None] * bs + np.arange(bs)).reshape(no, -1)
                vals[n].append(d[f"{k}_values"][idx])
        ids = np.concatenate(ids)
        order = np.argsort(ids, kind="stable")
        ids = ids[order]
        if ids.size != meta["mesh"]["num_cells_global"] or (ids.size > 1 and np.any(ids[1:] == ids[:-1])):
            raise CheckpointDamaged("the rank files do not hold each cell exactly once")
        coords = np.concatenate(coords)[order]
        vals = {n: np.concatenate(v)[order] for n, v in vals.items()}
    except Exception as ex:  # noqa: BLE001
        err = f"{path}: {ex!r}"
    _agree(comm, err, CheckpointDamaged)

    err = None
    try:
        cant = [n for n in wanted if saved[n]["needs_dof_transformations"]]
        if cant:
            raise ValueError(f"{cant} need dof transformations; such elements can only be read "
                             f"back on the partition they were written on ({meta['ranks']} ranks)")
        my = cur["cells"]
        if rebuilt:
            my = ids[my]  # the rebuilt mesh numbers cells by the sorted saved indices
        pos = np.minimum(np.searchsorted(ids, my), ids.size - 1)
        if not np.array_equal(ids[pos], my):
            raise ValueError("the mesh has cells that the checkpoint does not: another mesh?")
        if coords[pos].shape != cur["cell_coords"].shape or \
                not np.allclose(coords[pos], cur["cell_coords"], rtol=0.0, atol=tol):
            raise ValueError("the mesh's cells are not where the checkpoint's are: another mesh, or "
                             "the cells' vertices ordered differently")
        for n in wanted:
            u = out[n]
            dm = u.function_space.dofmap
            bs = int(dm.bs)
            cells_dofs = dm.list[:my.size].astype(np.int64)
            idx = (cells_dofs[:, :, None] * bs + np.arange(bs)).reshape(my.size, -1)
            v = vals[n][pos]
            if v.shape != idx.shape:
                raise ValueError(f"Function {n!r}: {v.shape[1]} values per cell saved, "
                                 f"{idx.shape[1]} expected")
            seen = np.zeros(u.x.array.size, dtype=bool)
            seen[idx.ravel()] = True
            if not seen.all():
                raise ValueError(f"Function {n!r}: some local dofs belong to no local cell")
            u.x.array[idx.ravel()] = v.ravel()
    except Exception as ex:  # noqa: BLE001
        err = f"{path}: {ex!r}"
    _agree(comm, err)
    last_read_info.clear()
    last_read_info.update(path=path, mode="by-cell", rebuilt_mesh=rebuilt)
    return out, meta["t"], meta["step"], meta["extra"], mesh


def read_checkpoint(folder, mesh_or_comm, names=None):
    """Restore a checkpoint written by :func:`write_checkpoint`. Collective.

    ``folder`` is the checkpoint root (the newest complete checkpoint is read; if its files are
    damaged, with a warning, the one before it) or one ``chk_*`` folder (read that one or raise).
    ``mesh_or_comm``: the mesh to read onto (rebuilt by the caller from the same mesh input, on
    any number of ranks), or a communicator to rebuild the mesh from the checkpoint (no mesh
    tags; reach it as ``functions[name].function_space.mesh``).
    ``names``: None (all), a list of names (new Functions on spaces made from the saved
    elements), or a dict name -> Function to fill in place (e.g. the solver's own Functions).

    Returns ``(functions, t, step, extra)`` with ``functions`` a dict name -> Function. Values are
    restored exactly (copied, not interpolated), ghosts included.
    """
    comm = mesh_or_comm if isinstance(mesh_or_comm, MPI.Comm) else mesh_or_comm.comm
    folder = os.path.abspath(folder)
    if comm.rank == 0:
        if os.path.isfile(os.path.join(folder, _META)):
            cands, explicit = [folder], True
        else:
            cands, explicit = list_checkpoints(folder)[::-1], False
    else:
        cands = explicit = None
    cands, explicit = comm.bcast((cands, explicit), root=0)
    if not cands:
        raise CheckpointError(f"no complete checkpoint in {folder}")
    errors = []
    for path in cands:
        try:
            out, t, step, extra, _ = _read_one(path, mesh_or_comm, names)
        except CheckpointDamaged as ex:
            if explicit:
                raise
            errors.append(str(ex))
            if comm.rank == 0:
                warnings.warn(f"skipping unreadable checkpoint {path}: {ex}", RuntimeWarning, stacklevel=2)
            continue
        return out, t, step, extra
    raise CheckpointError(f"no readable checkpoint in {folder}: " + " | ".join(errors))
