"""Restart checkpoints, their format and writing: :func:`write_checkpoint` saves Functions, time, step
and a JSON ``extra`` dict so that a killed run resumes exactly: per-rank ``.npz`` files in a folder
that appears by an atomic rename only once it is complete, keyed by the mesh's original cell
numbering so that a restart may use another number of ranks. No dependency beyond numpy. Reading
them back (:func:`read_checkpoint`, :func:`restart_point`) is :mod:`.checkpoint_read`."""
import json
import os
import re
import shutil

import basix
import basix.ufl
import dolfinx
import numpy as np

from .. import __version__
from .jsonio import fsync_dir, json_ready
from .reductions import global_dofs
from .summary import now_iso
from .writer import is_sub_space

__all__ = ["CheckpointError", "CheckpointDamaged", "write_checkpoint", "list_checkpoints", "latest_checkpoint",
           "CHECKPOINT_FORMAT", "CHECKPOINT_VERSION", "META_FILE", "agree", "element_descriptor",
           "element_from_descriptor", "mesh_arrays"]


CHECKPOINT_FORMAT = "fem_tfm-checkpoint"
CHECKPOINT_VERSION = 1
META_FILE = "checkpoint.json"
_CKPT_RE = re.compile(r"^chk_(\d{6,})_step_(\d+)$")
_TMP_PREFIX = ".tmp-chk_"


class CheckpointError(RuntimeError):
    """A checkpoint could not be written or read (raised on every rank alike)."""


class CheckpointDamaged(CheckpointError):
    """A checkpoint's files are missing, truncated or unreadable (read_checkpoint then falls
    back to the one before it)."""


def agree(comm, error, cls=CheckpointError):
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


def element_descriptor(e):
    if e.is_mixed:
        return {"mixed": [element_descriptor(s) for s in e.sub_elements]}
    shape = list(e.reference_value_shape)
    return {"family": e.element_family.name, "cell": e.cell_type.name, "degree": int(e.degree),
            "lagrange_variant": e.lagrange_variant.name, "discontinuous": bool(e.discontinuous),
            "shape": shape}


def element_from_descriptor(d):
    if "mixed" in d:
        return basix.ufl.mixed_element([element_from_descriptor(s) for s in d["mixed"]])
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
        if m and os.path.isfile(os.path.join(p, META_FILE)):
            found.append((int(m.group(1)), p))
    return [p for _, p in sorted(found)]


def latest_checkpoint(folder):
    """The newest complete checkpoint folder in ``folder``, or None. Not collective."""
    found = list_checkpoints(folder)
    return found[-1] if found else None


def mesh_arrays(mesh):
    tdim = mesh.topology.dim
    imap = mesh.topology.index_map(tdim)
    ncells = imap.size_local + imap.num_ghosts
    gdofs = mesh.geometry.dofmaps[0][:ncells]
    gdim = mesh.geometry.dim
    mesh.topology.create_entity_permutations()
    return {
        # the reflections of each cell's facets, by global vertex numbers (partition-dependent): the
        # dof transformations of an H(div) element (fem_tfm/output/checkpoint_read.py, _to_this_mesh)
        "cell_perm": np.asarray(mesh.topology.get_cell_permutation_info()[:ncells], dtype=np.uint32),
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
        if is_sub_space(u.function_space):
            raise ValueError(f"checkpoint Function {name!r} is a sub-Function; checkpoint its parent "
                             f"(or a collapsed copy)")
    t, step = float(t), int(step)
    extra = {} if extra is None else extra
    extra_json = json_ready(extra)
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
        arrays = mesh_arrays(mesh)
        for i, (name, u) in enumerate(functions.items()):
            V = u.function_space
            arrays[f"f{i}_values"] = u.x.array
            arrays[f"f{i}_dofmap"] = V.dofmap.list
            info.append({"name": name, "key": f"f{i}", "element": element_descriptor(V.ufl_element()),
                         "bs": int(V.dofmap.bs), "index_map_bs": int(V.dofmap.index_map_bs),
                         "dtype": str(u.x.array.dtype),
                         "needs_dof_transformations": bool(V.element.needs_dof_transformations),
                         "num_dofs_global": global_dofs(V)})
        size = _write_npz(os.path.join(tmp, rank_file), arrays)
    except Exception as ex:  # noqa: BLE001
        err = f"writing {rank_file}: {ex!r}"
    agree(comm, err)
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
                         "num_nodes_global": int(mesh.geometry.index_map().size_global),
                         "cell_perm": True},
                "created": now_iso(), "fem_tfm_version": __version__,
                "dolfinx_version": dolfinx.__version__}
            with open(os.path.join(tmp, META_FILE), "w") as f:
                json.dump(meta, f, indent=1, allow_nan=False)
                f.flush()
                os.fsync(f.fileno())
            fsync_dir(tmp)
            final = os.path.join(folder, os.path.basename(tmp)[len(".tmp-"):])
            os.rename(tmp, final)  # the commit point
            fsync_dir(folder)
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
