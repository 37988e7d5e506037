"""Velocity and pressure conditions of a case: walls, inflows ([inlet], [jet]), the symmetry plane
and the outlet (docs/case-files.md), imposed
the discretisation family's way (fem_tfm.discretisation): essential for Taylor-Hood; for the
H(div)/DG family the normal velocity is essential and the tangential velocity and the outlet
pressure are weak terms (fem_tfm.twofluid_terms.weak_condition_terms). The walls' natural terms
are terms of the registry (fem_tfm.twofluid_terms.wall_terms)."""
from dataclasses import dataclass

import numpy as np

from .case import wall_model
from .case.boundaries import INFLOWS


@dataclass(frozen=True)
class VelocityCondition:
    """``field`` (u_s or u_g) on the facets tagged ``tag`` (boundary ``boundary``): equal to the
    constant vector ``value`` (``kind`` "velocity") or with zero normal part ("no_penetration",
    normal to ``axis`` for a Lagrange family). ``inflow``: the gas velocity of an inflow patch
    (the family imposes all of them together: :func:`essential_conditions`)."""

    field: str
    boundary: str
    tag: int
    kind: str
    value: tuple
    axis: int = None
    inflow: bool = False


def inflow_patches(case):
    """(section, its Record) of every gas inflow the case has ([inlet], [jet]), in INFLOWS' order."""
    return [(k, case[k]) for k in INFLOWS if case[k] is not None]


def velocity_conditions(case, tagged, gas, axis=True):
    """Solids at the wall velocity on a no-slip wall, no penetration on the others (with ``axis``
    the axis they are normal to: a Lagrange family needs straight, axis-aligned ones); the gas at
    the wall velocity on every wall; gas at its superficial velocity and solids at rest on each
    inflow patch; both phases without penetration on the symmetry plane (its tangential velocity
    and Theta are natural: no traction, no flux)."""
    gdim = tagged.mesh.geometry.dim
    out = []
    for name, spec in (case.walls or {}).items():
        tag = tagged.facet_tag(name, key=f"walls.{name}")
        u_wall = tuple(float(c) for c in spec.velocity)
        if wall_model(case, name).name == "no_slip":
            out.append(VelocityCondition("u_s", name, tag, "velocity", u_wall))
        else:
            out.append(VelocityCondition("u_s", name, tag, "no_penetration", u_wall,
                                           tagged.wall_axis(name) if axis else None))
        if gas:
            out.append(VelocityCondition("u_g", name, tag, "velocity", u_wall))
    for section, spec in inflow_patches(case):
        tag = tagged.facet_tag(spec.boundary, key=f"{section}.boundary")
        for k in ("u_s",) + (("u_g",) if gas else ()):
            value = np.zeros(gdim)
            if k == "u_g":
                value[gdim - 1] = spec.superficial_velocity   # against gravity, eps_s = 0 inflow
            out.append(VelocityCondition(k, spec.boundary, tag, "velocity", tuple(value), inflow=k == "u_g"))
    if case.symmetry is not None:
        name = case.symmetry.boundary
        tag = tagged.facet_tag(name, key="symmetry.boundary")
        axis = tagged.wall_axis(name, key="symmetry.boundary") if axis else None
        for k in ("u_s",) + (("u_g",) if gas else ()):
            out.append(VelocityCondition(k, name, tag, "no_penetration", (0.0,) * gdim, axis))
    return out


def essential_conditions(case, tagged, fields, family):
    """The essential conditions of velocity_conditions and the outlet pressure (the outlet is
    otherwise natural: do-nothing, upwind outflow), as the family imposes them."""
    gas = "u_g" in fields
    bcs, inflows = [], []
    for c in velocity_conditions(case, tagged, gas, axis=not family.discontinuous):
        V, facets = fields[c.field].function_space, tagged.facet_tags.find(c.tag)
        if c.inflow:
            inflows.append((np.array(c.value), c.tag))
        elif c.kind == "velocity":
            bcs.append(family.prescribed_velocity(V, np.array(c.value), facets))
        else:
            bcs.append(family.no_penetration(V, facets, c.axis))
    if inflows:      # after the walls: an inflow's value holds at the corners it shares with them
        bcs += family.prescribed_inflows(fields["u_g"].function_space, inflows, tagged.facet_tags)
    if gas:
        facets = tagged.facet_tags.find(tagged.facet_tag(case.outlet.boundary, key="outlet.boundary"))
        bcs.append(family.prescribed_scalar(fields["p"].function_space, case.outlet.pressure, facets))
    return [bc for bc in bcs if bc is not None]
