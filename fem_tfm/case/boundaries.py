"""The boundary checks of a case: every boundary it names (walls.NAME, inlet.boundary, jet.boundary,
symmetry.boundary, outlet.boundary) is a facet group of the mesh, checked on loading when the geometry
script declares BOUNDARIES (:func:`groups_check`, a check of the schema) and once the mesh is built or
read (:func:`check_boundaries`).
"""
from collections.abc import Mapping

from ..errors import InputError

__all__ = ["INFLOWS", "check_boundaries", "groups_check"]


#: the sections of gas inflow boundaries, in the order their conditions are imposed
INFLOWS = ("inlet", "jet")


def _boundaries(data):
    """(dotted key, boundary name) of every boundary the case refers to."""
    out = [(f"walls.{name}", name) for name in (data["walls"] or {})]
    for section in INFLOWS + ("symmetry", "outlet"):
        if data[section] is not None:
            out.append((f"{section}.boundary", data[section]["boundary"]))
    return out


def groups_check(data, ctx):
    """The boundaries the case names exist, when the geometry script declared its BOUNDARIES."""
    if ctx.get("groups") is not None:
        check_boundaries(data, ctx["groups"])


def check_boundaries(case, group_names):
    """Every boundary the case names (walls.NAME, inlet.boundary, jet.boundary, symmetry.boundary,
    outlet.boundary) is one of ``group_names``: a list of physical-group names, or ``TaggedMesh.groups``
    (name -> (dim, tag), where only facet groups count). ``load_case`` calls it (through
    :func:`groups_check`) when the geometry script declares ``BOUNDARIES``; ``fem_tfm.preview`` calls it
    once the mesh is built or read."""
    if isinstance(group_names, Mapping):  # TaggedMesh.groups: name -> (dim, tag); boundaries are facets
        top = max((dim for dim, _ in group_names.values()), default=1)
        names = [n for n, (dim, _) in group_names.items() if dim == top - 1]
    else:
        names = list(group_names)
    for key, name in _boundaries(case):
        if name not in names:
            raise InputError(key, name, "a boundary of the mesh: " + ", ".join(names))
