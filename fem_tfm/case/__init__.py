"""Case files: one TOML file configures a run, validated against one schema before anything is built.

    case = load_case("cases/fluidised_bed.toml", overrides=["time.dt=1e-4"])
    case.particles.d, case.walls.left_wall.model, case.time.dt      # attribute access, read-only
    case_to_dict(case)                                             # plain dict (resolved case)

Modules: ``schema`` (the engine: keys, sections, rules, validation, the read-only Case),
``twofluid`` (the case schema and ``load_case``), ``rules`` (its cross-key rules),
``boundaries`` (the boundary names of a case against the mesh), ``tomlio`` (TOML reading, overrides, writing),
``factories`` (solver objects from a Case), ``markdown`` (docs/case-files.md from the schema).
"""
from .boundaries import check_boundaries
from .factories import particle_properties, plates, wall_model, wall_parameters
from .rules import FIELDS
from .schema import MISSING, REQUIRED, Case, Record
from .tomlio import case_to_dict, case_to_toml, parse_override
from .twofluid import SCHEMA, load_case

__all__ = ["load_case", "Case", "Record", "case_to_dict", "case_to_toml", "parse_override",
           "check_boundaries", "particle_properties", "wall_parameters", "wall_model", "plates", "SCHEMA",
           "FIELDS", "REQUIRED", "MISSING"]
