"""The cross-key rules of the case schema (fem_tfm.case.twofluid): the function ``fn(values, data,
ctx)`` of each of its Rules, which raises an InputError naming the key, its value and what is allowed,
and the choice lists and helpers that the rules and the schema's keys share (FIELDS, FAMILY_DEGREES,
the solver presets, the wall keywords).
"""
import os
import re
from dataclasses import fields as dc_fields

import meshes

from ..closures.kinetic_theory import ParticleProperties
from ..errors import InputError
from ..step_control import ERROR_ATOL
from ..walls.models import get_model, model_names
from ..walls.parameters import WallParameters
from .schema import MISSING

__all__ = ["FIELDS", "FAMILY_DEGREES", "PRESETS_WITH_GAS", "PRESETS_DRY", "run_fields", "wall_keywords",
           "plate_models", "mesh_rule", "particles_rule", "wall_rule", "plates_rule", "boundary_rule",
           "initial_rule", "noise_rule", "fields_rule", "family_rule", "grad_div_rule", "theta_floor_rule",
           "transport_rule", "preset_rule", "petsc_rule", "control_rule", "tolerance_rule"]


def mesh_rule(values, data, ctx):
    script, file = values["script"], values["file"]
    if script is None and file is None:
        raise InputError("mesh.script", MISSING, "a built-in mesh (" + ", ".join(meshes.BUILTIN) +
                         "), a gmsh geometry script, or mesh.file (a .msh file)")
    if script is not None and file is not None:
        raise InputError("mesh.file", file, "not set together with mesh.script (one mesh source)")
    if file is not None and values["parameters"]:
        raise InputError("mesh.parameters", values["parameters"], "only with mesh.script")
    key, given = ("mesh.script", script) if script is not None else ("mesh.file", file)
    if script is not None and meshes.builtin_path(script):
        found = meshes.builtin_path(script)     # a built-in mesh: the case keeps its name
    else:
        found = _find_file(given, ctx["case_dir"])
        if found is None:
            if ctx["check_files"]:
                what = ("a built-in mesh (" + ", ".join(meshes.BUILTIN) + ") or an existing gmsh geometry script"
                        if script is not None else "an existing .msh file")
                raise InputError(key, given, f"{what} (a relative path is read from the case file's folder "
                                 f"{os.path.abspath(ctx['case_dir'])}, then from the working directory)")
            return
        values[key.split(".")[1]] = found
    if script is not None and ctx["check_files"]:
        from ..mesh import check_parameters, load_script  # dolfinx is imported only here

        module = load_script(found)
        check_parameters(module, values["parameters"])
        declared = getattr(module, "PARAMETERS", {})
        params = {n: (float(v) if declared[n][0] is float else v) for n, v in values["parameters"].items()}
        values["parameters"] = {n: params.get(n, d) for n, (_, d) in declared.items()} | params
        if hasattr(module, "BOUNDARIES"):
            ctx["groups"] = tuple(module.BOUNDARIES)


def _find_file(path, case_dir):
    """The absolute path of ``path``: as given if absolute, else relative to the case file's folder,
    then to the working directory (a case copied with its mesh works from anywhere); None if it
    is nowhere."""
    bases = ("",) if os.path.isabs(path) else (case_dir or ".", ".")
    for base in bases:
        candidate = os.path.abspath(os.path.join(base, path))
        if os.path.isfile(candidate):
            return candidate
    return None


def particles_rule(values, data, ctx):
    kw = {f.name: values[f.name] for f in dc_fields(ParticleProperties)}
    _rekeyed("particles", ParticleProperties, **kw)


def _rekeyed(prefix, cls, **kw):
    """cls(**kw), with an InputError's key prefixed by the section path (``walls.left_wall.mu``)."""
    try:
        return cls(**kw)
    except InputError as err:
        raise InputError(f"{prefix}.{err.key}", err.value, err.allowed) from None


def wall_keywords(values, data):
    kw = {f.name: values[f.name] for f in dc_fields(WallParameters) if f.name in values}
    kw["q"] = data["particles"]["q"]
    return kw


def _check_wall_model(prefix, values, data):
    """The parameters at ``prefix`` are valid for every model, and for the chosen one (its own
    reason and range): the checks of ``[walls.NAME]`` and ``[plates]``."""
    params = _rekeyed(prefix, WallParameters, **wall_keywords(values, data))
    model = _rekeyed(prefix, lambda: get_model(values["model"], params))
    if model.needs_frictional_pressure and (data.get("closures") or {}).get("frictional", "none") == "none":
        raise InputError(f"{prefix}.wall_friction", params.wall_friction, "0 unless closures.frictional = "
                         "\"johnson_jackson\" (its frictional pressure is the wall's normal stress N_f)")


def wall_rule(values, data, ctx):
    _check_wall_model(f"walls.{ctx['table']}", values, data)


def plate_models():
    """The models ``plates.model`` offers: none (off) and every wall model of the library."""
    return ("none",) + tuple(model_names())


def plates_rule(values, data, ctx):
    model = values["model"]
    if model == "none":
        if values["gas_friction"]:
            raise InputError("plates.gas_friction", True, "false with plates.model = \"none\" (the plates "
                             "are off; plates.model = \"free_slip\" gives the gas friction alone)")
        return
    if len(data["physics"]["gravity"]) == 3:
        raise InputError("plates.model", model, "\"none\" in a 3-D run (physics.gravity has 3 components): "
                         "there the front and back plates are meshed; give them [walls.front_wall] and "
                         "[walls.back_wall]")
    if values["depth"] is None:
        raise InputError("plates.depth", MISSING, f"the bed depth in (0, inf) m with plates.model = \"{model}\"")
    if model == "no_slip":
        raise InputError("plates.model", model, "a model with a stress-slip relation (" + ", ".join(
            m for m in plate_models() if m != "no_slip") + "): no_slip plates admit no depth-averaged slip")
    _check_wall_model("plates", values, data)


def boundary_rule(section, before):
    def fn(values, data, ctx):
        name = values["boundary"]
        if name in (data.get("walls") or {}):
            raise InputError(f"{section}.boundary", name, f"a boundary that is not also walls.{name}")
        for other in before:
            if data.get(other) is not None and data[other]["boundary"] == name:
                raise InputError(f"{section}.boundary", name, f"a boundary other than {other}.boundary")
    return fn


def initial_rule(values, data, ctx):
    if values["eps_s"] is not None and values["bed_height"] is not None:
        raise InputError("initial.bed_height", values["bed_height"],
                         "not set together with initial.eps_s (a uniform eps_s or a packed layer)")
    if values["eps_s"] is None and values["bed_height"] is None:
        raise InputError("initial.eps_s", MISSING, "a uniform value, or a packed layer "
                         "(initial.bed_height with initial.eps_s_bed)")
    if values["bed_height"] is None:
        for k in ("eps_s_bed", "eps_s_freeboard"):
            if values[k] is not None:
                raise InputError(f"initial.{k}", values[k], "only with initial.bed_height")
    elif values["eps_s_bed"] is None:
        raise InputError("initial.eps_s_bed", MISSING, "a value with initial.bed_height")


def noise_rule(values, data, ctx):
    eps = max(v for v in (values["eps_s"], values["eps_s_bed"], values["eps_s_freeboard"]) if v is not None)
    eps_max, a = data["particles"]["eps_max"], values["eps_s_noise"]
    if eps > 0 and eps * (1 + a) >= eps_max:
        raise InputError("initial.eps_s_noise", a, f"below {eps_max / eps - 1:.4g}, so that eps_s = {eps:g} "
                         f"perturbed by it stays below particles.eps_max = {eps_max:g}")


#: the primary fields of a run; u_g, p_g only with gas, theta_r only with rough kinetic theory
FIELDS = ("eps_s", "u_s", "theta_t", "theta_r", "u_g", "p_g")


def run_fields(data):
    """The primary fields of a case (a Case or the dict being validated), in FIELDS' order."""
    gas = data["gas"]["enabled"]
    rough = data["closures"]["kinetic_theory"] == "rough"
    return tuple(f for f in FIELDS if (gas or f not in ("u_g", "p_g")) and (rough or f != "theta_r"))


def fields_rule(values, data, ctx):
    have = run_fields(data)
    for f in values["fields"]:
        if f not in have:
            raise InputError("output.fields", list(values["fields"]),
                             "fields of this run: " + ", ".join(have) + " (u_g, p_g need gas.enabled; "
                             "theta_r needs closures.kinetic_theory = rough)")
    if len(set(values["fields"])) != len(values["fields"]):
        raise InputError("output.fields", list(values["fields"]), "a list without repeated names")


#: the velocity degrees each discretisation family offers (fem_tfm.discretisation)
FAMILY_DEGREES = {"taylor_hood": (2,), "hdiv_dg": (1, 2)}


def family_rule(values, data, ctx):
    family, degree = values["family"], values["degree"]
    offered = FAMILY_DEGREES[family]
    if degree not in offered:
        raise InputError("discretisation.degree", degree, f"{', '.join(map(str, offered))} for family {family}")
    if family == "hdiv_dg" and values["velocity_element"] == "RT" and degree < 2:
        raise InputError("discretisation.degree", degree, "2 with velocity_element = \"RT\" (the lowest-order "
                         "RT space lacks the linear fields: its interior-penalty stress is inconsistent; "
                         "use velocity_element = \"BDM\" for degree 1)")


def grad_div_rule(values, data, ctx):
    family = (data.get("discretisation") or {}).get("family", "taylor_hood")
    if values["grad_div"] and family == "hdiv_dg":
        raise InputError("stabilisation.grad_div", values["grad_div"], "0 with discretisation.family = hdiv_dg "
                         "(its mixture constraint holds cell by cell: there is no divergence inside cells to penalise)")
    if values["gradient_jump"] and family != "hdiv_dg":
        raise InputError("stabilisation.gradient_jump", values["gradient_jump"], "0 with discretisation.family = "
                         f"{family} (a facet term of the H(div)/DG family: its upwind advection leaves the "
                         "normal velocity's advection central; use upwind_viscosity with taylor_hood)")
    for key, off, text in (("gradient_jump_component", "full", "full"), ("gradient_jump_dilute_eps", 0.0, "0"),
                           ("gradient_jump_dilute_of", "mean", "mean")):
        if values[key] != off and not values["gradient_jump"]:
            raise InputError(f"stabilisation.{key}", values[key], f"{text} with stabilisation.gradient_jump = 0 "
                             "(a variant of that penalty, which is off)")


def theta_floor_rule(values, data, ctx):
    theta_min = (data.get("discretisation") or {}).get("theta_min", 1e-8)
    if values["theta_floor"] and theta_min and values["theta_floor"] <= theta_min:
        raise InputError("stabilisation.theta_floor", values["theta_floor"], f"a value above "
                         f"discretisation.theta_min = {theta_min:g} m^2/s^2, or that bound off (theta_min = 0)")


def transport_rule(values, data, ctx):
    for k in ("viscosity", "conductivity"):
        if values[k] == "gidaspow" and values["gas_limited_transport"] and data["gas"]["enabled"]:
            raise InputError(f"closures.{k}", "gidaspow", "lun with closures.gas_limited_transport = true "
                             "(the interstitial-gas factor is written for the project's kinetic theory)")
        if values[k] == "gidaspow" and values["kinetic_theory"] != "smooth":
            raise InputError(f"closures.{k}", "gidaspow", "lun with closures.kinetic_theory = "
                             f"\"{values['kinetic_theory']}\" (Gidaspow's closures are of smooth spheres: set "
                             "closures.kinetic_theory = \"smooth\" to use them)")


#: the solver presets (fem_tfm.solvers.PRESETS) for a case with gas, whose pressure has no diagonal
#: (a saddle point: GAMG alone cannot solve it), and for a dry one (newton_krylov's Schur
#: complement is on the gas pressure)
PRESETS_WITH_GAS = ("direct_mumps", "fieldsplit", "newton_krylov")
PRESETS_DRY = ("direct_mumps", "fieldsplit", "gamg")


def preset_rule(values, data, ctx):
    gas = (data.get("gas") or {}).get("enabled", True)
    offered = PRESETS_WITH_GAS if gas else PRESETS_DRY
    if values["preset"] not in offered:
        why = ("the gas pressure's saddle point needs a direct solve or a field split" if gas
               else "newton_krylov's Schur complement is on the gas pressure")
        raise InputError("solver.preset", values["preset"],
                         f"{', '.join(offered)} with gas.enabled = {str(gas).lower()} ({why})")


def petsc_rule(values, data, ctx):
    for name in values:
        if not re.fullmatch(r"[A-Za-z0-9_]+", name):
            raise InputError(f"solver.petsc.{name}", values[name],
                             "a PETSc option name without the leading '-' (letters, digits, _)")


def control_rule(values, data, ctx):
    if values["control"] != "iterations" and not values["adaptive"]:
        raise InputError("time.control", values["control"], "iterations when time.adaptive = false "
                         "(a fixed dt); courant and error change dt")


def tolerance_rule(values, data, ctx):
    if values["control"] == "error" and values["error_rtol"] == 0.0:
        for key in sorted(set(ERROR_ATOL.values())):
            if values[key] == 0.0:
                raise InputError(f"time.{key}", 0.0, "> 0 when time.error_rtol = 0 (the error weight "
                                 "atol + rtol |u| would vanish); inf leaves the field out of the norm")
