"""Restart checkpoints read back (written by :mod:`.checkpoint`): :func:`read_checkpoint` restores the
Functions, time, step and ``extra`` of the newest intact checkpoint exactly, on the partition it was
written on (local arrays copied) or on any other (cells matched by their original index, an H(div)
element's dofs transformed to the new facet orientations), onto the caller's mesh or a mesh rebuilt
from the checkpoint; :func:`restart_point` finds that checkpoint without a mesh."""
import json
import os
import warnings

import basix
import basix.ufl
import dolfinx
import numpy as np
from dolfinx import fem
from mpi4py import MPI

from ..mesh import ghosted_partitioner
from .checkpoint import (CHECKPOINT_FORMAT, CHECKPOINT_VERSION, META_FILE, CheckpointDamaged, CheckpointError,
                         agree, element_from_descriptor, list_checkpoints, mesh_arrays)
from .reductions import global_dofs
from .writer import is_sub_space

__all__ = ["read_checkpoint", "restart_point", "last_read_info"]


#: how the last read_checkpoint restored its data (for logs and tests): path, mode
#: ("same-partition": local arrays copied; "by-cell": matched by original cell index), rebuilt_mesh
last_read_info = {}


def _to_this_mesh(element, values, saved_perm, perm, bs):
    """Per-cell coefficients (cells x dofs) of an element with dof transformations (an H(div)
    element's facet moments change sign with the facet's orientation, which follows the global
    vertex numbers of a partition), written with the cells' ``saved_perm``, for cells with ``perm``:
    to the reference basis (T^T c) and back (T^-T)."""
    v = np.ascontiguousarray(values, dtype=np.float64).copy()
    element.Tt_apply(v.reshape(-1), np.ascontiguousarray(saved_perm, dtype=np.uint32), bs)
    element.Tt_inv_apply(v.reshape(-1), np.ascontiguousarray(perm, dtype=np.uint32), bs)
    return v


def _load_files(comm, path, files):
    """{key: arrays} of the rank files ``files`` ({key: file name}); a damaged file on any rank
    raises CheckpointDamaged on all."""
    data, err = {}, None
    try:
        data = {k: _load_npz(os.path.join(path, f)) for k, f in files.items()}
    except Exception as ex:  # noqa: BLE001
        err = f"{path}: {ex!r}"
    agree(comm, err, CheckpointDamaged)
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
    return dolfinx.mesh.create_mesh(comm, cells, element, x.astype(dolfinx.default_real_type),
                                    ghosted_partitioner())


def _intact_meta(path):
    """The checkpoint.json of the checkpoint folder ``path``, once its format is known and every
    rank file is there with its recorded size (else ValueError or OSError)."""
    with open(os.path.join(path, META_FILE)) as f:
        meta = json.load(f)
    if meta.get("format") != CHECKPOINT_FORMAT or meta.get("version") != CHECKPOINT_VERSION:
        raise ValueError(f"not a {CHECKPOINT_FORMAT} version {CHECKPOINT_VERSION} checkpoint")
    for fname, size in meta["files"].items():
        p = os.path.join(path, fname)
        if not os.path.isfile(p) or os.path.getsize(p) != size:
            raise ValueError(f"{fname} is missing or has the wrong size")
    return meta


def restart_point(folder):
    """(path, checkpoint.json contents) of the checkpoint a restart from ``folder`` reads: ``folder``
    itself if it is one ``chk_*`` folder, else the newest intact one in it (a damaged newest one is
    skipped, as read_checkpoint does). Not collective (no mesh needed: for checks before meshing).
    Raises CheckpointError naming what was found."""
    folder = os.path.abspath(folder)
    explicit = os.path.isfile(os.path.join(folder, META_FILE))
    errors = []
    for path in [folder] if explicit else list_checkpoints(folder)[::-1]:
        try:
            return path, _intact_meta(path)
        except Exception as ex:  # noqa: BLE001
            errors.append(f"{path}: {ex!r}")
    raise CheckpointError(f"no readable checkpoint in {folder}" + (": " + " | ".join(errors) if errors else ""))


def _read_one(path, target, names):
    """Read one checkpoint folder (collective). ``target`` is a Mesh or a communicator.
    Raises CheckpointDamaged for broken files, CheckpointError when it does not fit the caller's
    mesh or names."""
    comm = target if isinstance(target, MPI.Comm) else target.comm
    meta = err = None
    try:
        meta = _intact_meta(path)
    except Exception as ex:  # noqa: BLE001
        err = f"{path}: {ex!r}"
    agree(comm, err, CheckpointDamaged)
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
        agree(comm, err, CheckpointDamaged)

    # the Functions to fill
    out, err = {}, None
    try:
        spaces = {}
        for n in wanted:
            if into is not None:
                u = into[n]
                if u.function_space.mesh is not mesh:
                    raise ValueError(f"Function {n!r} given to fill is not on the given mesh")
                if is_sub_space(u.function_space):
                    raise ValueError(f"Function {n!r} given to fill is a sub-Function")
            else:
                key = json.dumps(saved[n]["element"], sort_keys=True)
                if key not in spaces:
                    spaces[key] = fem.functionspace(mesh, element_from_descriptor(saved[n]["element"]))
                u = fem.Function(spaces[key], name=n)
            if int(u.function_space.dofmap.bs) != saved[n]["bs"] or \
                    global_dofs(u.function_space) != saved[n]["num_dofs_global"]:
                raise ValueError(f"Function {n!r}: its space does not match the saved one "
                                 f"({saved[n]['element']}, {saved[n]['num_dofs_global']} dofs)")
            out[n] = u
    except Exception as ex:  # noqa: BLE001
        err = f"{path}: {ex!r}"
    agree(comm, err)

    cur = mesh_arrays(mesh)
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
        ids, coords, perms, vals = [], [], [], {n: [] for n in wanted}
        for i in sorted(data):
            d = data.pop(i)
            no = int(d["num_owned_cells"])
            ids.append(d["cells"][:no])
            coords.append(d["cell_coords"][:no])
            perms.append(d["cell_perm"][:no] if "cell_perm" in d else np.zeros(no, dtype=np.uint32))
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
        perms = np.concatenate(perms)[order]
        vals = {n: np.concatenate(v)[order] for n, v in vals.items()}
    except Exception as ex:  # noqa: BLE001
        err = f"{path}: {ex!r}"
    agree(comm, err, CheckpointDamaged)

    err = None
    try:
        cant = [n for n in wanted if saved[n]["needs_dof_transformations"] and "cell_perm" not in meta["mesh"]]
        if cant:
            raise ValueError(f"{cant} need dof transformations, which this checkpoint (written before they "
                             f"were saved) lacks: it can only be read back on the partition it was written "
                             f"on ({meta['ranks']} ranks)")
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
            if saved[n]["needs_dof_transformations"]:
                v = _to_this_mesh(u.function_space.element, v, perms[pos], cur["cell_perm"][:my.size], bs)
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
    agree(comm, err)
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
        if os.path.isfile(os.path.join(folder, META_FILE)):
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
