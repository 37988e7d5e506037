"""The solver's objects made from a validated Case: particle properties, wall parameters, wall models."""
from dataclasses import fields as dc_fields

from ..closures.kinetic_theory import ParticleProperties
from ..plate_terms import Plates
from ..walls.models import get_model
from ..walls.parameters import WallParameters
from .rules import wall_keywords

__all__ = ["particle_properties", "wall_parameters", "wall_model", "plates"]



def particle_properties(case):
    """The case's ParticleProperties."""
    p = case.particles
    return ParticleProperties(**{f.name: p[f.name] for f in dc_fields(ParticleProperties)})


def wall_parameters(case, name):
    """The WallParameters of ``[walls.NAME]`` (q from particles.q)."""
    return WallParameters(**wall_keywords(case.walls[name], case))


def wall_model(case, name):
    """The wall model of ``[walls.NAME]`` with its parameters."""
    return get_model(case.walls[name].model, wall_parameters(case, name))


def plates(case):
    """The case's front and back plates (``[plates]``, a fem_tfm.plate_terms.Plates), or None when off."""
    p = case.plates
    if p.model == "none":
        return None
    return Plates(get_model(p.model, WallParameters(**wall_keywords(p, case))), p.depth,
                  p.gas_friction and case.gas.enabled)
