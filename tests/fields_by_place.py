"""Fields of two runs compared place by place: every degree of freedom is matched with the one at the
same coordinates (a DG0 value by its cell centre, a P1/P2 value by its node), so that two runs on
different partitions, numberings or rebuilt meshes compare value against value. A mirrored or
scrambled field fails, which sorted values or integrals of f^2 do not notice."""
import numpy as np
from scipy.spatial import cKDTree


def values_by_place(fn):
    """(coordinates (n, gdim), values (n, bs)) of the dofs this rank owns of a dolfinx Function."""
    V = fn.function_space
    if not V.element.interpolation_ident:
        # an H(div) field has no dof coordinates (its dofs are facet moments): its cell-centre values
        from dolfinx import fem

        W = fem.functionspace(V.mesh, ("DG", 0, V.value_shape))
        w = fem.Function(W)
        w.interpolate(fn)
        return values_by_place(w)
    gdim = V.mesh.geometry.dim
    n = V.dofmap.index_map.size_local
    bs = V.dofmap.index_map_bs
    return V.tabulate_dof_coordinates()[:n, :gdim].copy(), fn.x.array[:n * bs].reshape(n, bs).copy()


def matched(xa, xb, tol):
    """The permutation p with xb[i] == xa[p[i]] to within ``tol``; fails unless it is one-to-one."""
    assert xa.shape == xb.shape, (xa.shape, xb.shape)
    dist, p = cKDTree(xa).query(xb)
    assert dist.max(initial=0.0) <= tol, f"a dof {dist.max():.3g} away from any dof of the other run"
    assert np.unique(p).size == p.size, "two dofs matched to one"
    return p


def largest_difference(a, b):
    """{field: (max |a - b| over places and components, max |a|)} of two {field: (x, values)}."""
    assert set(a) == set(b), (sorted(a), sorted(b))
    out = {}
    for k, (xa, va) in a.items():
        xb, vb = b[k]
        scale = float(np.abs(xa).max(initial=1.0))
        p = matched(xa, xb, 1e-9 * scale)
        out[k] = (float(np.abs(vb - va[p]).max(initial=0.0)), float(np.abs(va).max(initial=0.0)))
    return out


def assert_same_fields(a, b, rtol):
    """Every value of b within rtol * (the field's largest magnitude) of a's value at the same place."""
    for k, (diff, scale) in largest_difference(a, b).items():
        assert diff <= rtol * max(scale, 1e-300), f"{k}: |difference| {diff:.3g} > {rtol:g} x {scale:.3g}"


def values_at(fn, points):
    """fn's values (len(points), components) at the given points (n, gdim) of this rank's cells (one
    rank: every point must lie in the mesh); a point on a facet takes the first cell found."""
    from dolfinx import geometry

    mesh = fn.function_space.mesh
    x = np.zeros((len(points), 3))
    x[:, :points.shape[1]] = points
    tree = geometry.bb_tree(mesh, mesh.topology.dim)
    colliding = geometry.compute_colliding_cells(mesh, geometry.compute_collisions_points(tree, x), x)
    cells = np.array([colliding.links(i)[0] for i in range(len(x))], dtype=np.int32)
    return np.reshape(fn.eval(x, cells), (len(x), -1))
