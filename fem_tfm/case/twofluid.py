"""The two-fluid case schema: every section and key of a fem-tfm case file, and :func:`load_case`.

``SCHEMA`` below is the only description of a case file: validation (``load_case``) and the
reference ``docs/case-files.md`` (``fem_tfm.case.markdown``) are both generated from it. Every key
has a type, a default (or "required"), an allowed range or choice list, a unit and a one-line doc.
The sections on how a case is computed and written (time, steady, discretisation, stabilisation,
solver, output) are in ``fem_tfm.case.numerics_sections``, the functions of the cross-key rules in
``fem_tfm.case.rules``, the boundary checks in ``fem_tfm.case.boundaries``.
"""
import os
from dataclasses import fields as dc_fields

import meshes

from ..closures import frictional, gidaspow
from ..closures.drag import DRAG_MODELS
from ..closures.kinetic_theory import ParticleProperties
from ..closures.radial_distribution import EPS_MAX as G0_EPS_MAX, RADIAL_DISTRIBUTIONS
from ..walls.models import model_names
from ..walls.parameters import OMEGA_BAR_CHOICES, WallParameters
from .boundaries import groups_check
from .numerics_sections import NUMERICS_SECTIONS
from .rules import (boundary_rule, initial_rule, mesh_rule, noise_rule, particles_rule, plate_models, plates_rule,
                    transport_rule, wall_rule)
from .schema import REQUIRED, Case, Derived, Key, Rule, Schema, Section, freeze, validate
from .tomlio import apply_override, read_toml

__all__ = ["SCHEMA", "load_case"]


_WALL_DEFAULTS = {f.name: f.default for f in dc_fields(WallParameters)}
_PARTICLE_DEFAULTS = {f.name: f.default for f in dc_fields(ParticleProperties)}
_GAS = ("gas.enabled", True)
_ROUGH = ("closures.kinetic_theory", "rough")


def _inflow_keys(boundary, what):
    """The keys of a gas inflow section ([inlet], [jet]): its boundary, velocity and solids."""
    return (Key("boundary", "string", boundary, doc=f"boundary (physical group) of {what}"),
            Key("superficial_velocity", "real", REQUIRED, "m/s", f"superficial gas velocity U into the domain "
                f"through {what}, upwards along the last axis (gas volume flux per area; interstitial "
                "velocity U/eps_g)", lo=0.0, used_if=_GAS),
            Key("solids", "choice", "none", doc="solids inflow (none: only gas enters)", choices=("none",)))


FRICTIONAL_VISCOSITIES = ("schaeffer", "johnson_jackson_openfoam")
TRANSPORT_CLOSURES = ("lun", "gidaspow")


#: the collision parameters of a wall model, in [walls.NAME] and [plates] alike
_WALL_PARAMETER_KEYS = (
    Key("mu", "real", _WALL_DEFAULTS["mu"], "", "particle-wall Coulomb friction", lo=0.0),
    Key("e", "real", _WALL_DEFAULTS["e"], "", "particle-wall normal restitution", lo=0.0, hi=1.0,
        lo_open=True),
    Key("beta", "real", _WALL_DEFAULTS["beta"], "", "particle-wall tangential restitution of the "
        "contact point", lo=-1.0, hi=1.0),
    Key("ep", "real", None, "", "particle-particle restitution of the Jenkins-Louge factor "
        "(2 - e ep)/(2 + e ep) in D and Q (not set: factor 1)", lo=0.0, hi=1.0, lo_open=True),
    Key("omega_bar", "choice", _WALL_DEFAULTS["omega_bar"], doc="mean particle spin at the wall: the "
        "paper's correlation (V_t = (1 - mu/2) u_t, needs mu < 2) or zero", choices=OMEGA_BAR_CHOICES),
    Key("phi", "real", _WALL_DEFAULTS["phi"], "", "specularity coefficient (Johnson-Jackson family)",
        lo=0.0, hi=1.0),
    Key("eps_max", "real", Derived("particles.eps_max", lambda d, c: d["particles"]["eps_max"]), "",
        "packing in the Johnson-Jackson prefactor", lo=0.0, hi=1.0, lo_open=True, hi_open=True),
    Key("wall_friction", "real", _WALL_DEFAULTS["wall_friction"], "", "tan(delta_w) of Johnson & Jackson "
        "(1987)'s frictional wall stress p_f tan(delta_w) along the slip, p_f the frictional pressure at "
        "the wall (`johnson_jackson`; needs closures.frictional; 0: the collisional part alone, as MFiX "
        "and OpenFOAM)", lo=0.0),
)


# the schema

SCHEMA = Schema((
    Section("mesh", "Where the mesh comes from: a geometry script of `meshes/` with parameters, or a "
            ".msh file. Boundaries and regions are gmsh physical groups, addressed by name.", (
        Key("script", "path", None, doc="a built-in mesh by name (" + ", ".join(f"`{n}`: {d}" for n, d in
            meshes.BUILTIN.items()) + "; the scripts of `meshes/`, shipped with the package), or the path "
            "of a gmsh geometry script (a module with `build(model, **parameters)`, `PARAMETERS` and "
            "`BOUNDARIES`)"),
        Key("file", "path", None, doc="a gmsh .msh file with named physical groups (instead of a script)"),
    ), rules=(
        Rule("exactly one of `script` and `file`; `[mesh.parameters]` only with `script`; a relative path "
             "is read from the case file's folder, then from the working directory", mesh_rule),)),
    Section("mesh.parameters", "Parameters of the geometry script, checked against its `PARAMETERS` "
            "(name: (type, default)); the script's defaults fill in the rest. With `check_files = false` "
            "only their types (numbers, booleans, strings) are checked.", form="free"),
    Section("physics", "Global physics.", (
        Key("gravity", "vector", (0.0, -9.81), "m/s^2", "gravitational acceleration (2 components for a "
            "2-D mesh, 3 for 3-D)", length=(2, 3)),
        Key("steady", "bool", False, doc="solve for the steady state (e.g. a shear flow) by the "
            "pseudo-transient continuation of `[steady]`; `[time]` is then not needed"),
    )),
    Section("particles", "The particles (one solids phase) and their collisions.", (
        Key("d", "real", REQUIRED, "m", "particle diameter", lo=0.0, lo_open=True),
        Key("rho_s", "real", REQUIRED, "kg/m^3", "particle material density", lo=0.0, lo_open=True),
        Key("e_p", "real", REQUIRED, "", "particle-particle normal restitution coefficient", lo=0.0,
            hi=1.0, lo_open=True),
        Key("beta_p", "real", _PARTICLE_DEFAULTS["beta_p"], "", "particle-particle tangential restitution "
            "of the contact point (-1: smooth spheres, 1: perfectly rough)", lo=-1.0, hi=1.0),
        Key("mu_p", "real", None, "", "particle-particle Coulomb friction (not set or inf: every contact "
            "sticks with beta_p; 0: smooth)", lo=0.0, inf_ok=True, used_if=_ROUGH),
        Key("q", "real", _PARTICLE_DEFAULTS["q"], "", "inertia parameter 4I/(m d^2) (0.4: homogeneous "
            "sphere), also used at the walls", lo=0.0, hi=2.0 / 3.0, lo_open=True),
        Key("eps_max", "real", G0_EPS_MAX, "", "solids packing limit: pole of g0, limit of the frictional "
            "pressure and default packing of the walls", lo=0.0, hi=1.0, lo_open=True, hi_open=True),
    ), rules=(Rule("the combination is a valid `ParticleProperties`", particles_rule),)),
    Section("gas", "The gas phase (incompressible, constant properties).", (
        Key("enabled", "bool", True, doc="solve the gas phase; false gives a dry granular flow (no drag, "
            "no gas pressure, `[inlet]`/`[outlet]` gas values unused)"),
        Key("rho_g", "real", 1.2, "kg/m^3", "gas density", lo=0.0, lo_open=True, used_if=_GAS),
        Key("mu_g", "real", 1.8e-5, "Pa s", "gas dynamic viscosity", lo=0.0, lo_open=True, used_if=_GAS),
    )),
    Section("closures", "Bulk closures of the two-fluid model (`fem_tfm/closures/`).", (
        Key("drag", "choice", "huilin_gidaspow", doc="gas-solid drag law", choices=lambda: DRAG_MODELS,
            used_if=_GAS),
        Key("radial_distribution", "choice", "ma_ahmadi", doc="radial distribution function g0 at contact "
            "(pole at particles.eps_max)", choices=lambda: RADIAL_DISTRIBUTIONS),
        Key("radial_distribution_hold", "real", None, "", "eps_s above which g0 is held at its value there, "
            "g0(min(eps_s, hold)) (OpenFOAM v1912's radial models hold it at alphaMinFriction, 0.5 in its "
            "tutorial); not set: g0 grows to its pole (tangent-continued near particles.eps_max)", lo=0.0,
            hi="particles.eps_max", lo_open=True, hi_open=True),
        Key("kinetic_theory", "choice", "rough", doc="rough: slightly rough spheres, Theta_t and Theta_r; "
            "smooth: Lun et al. 1984, Theta_t only (beta_p, mu_p unused)", choices=("rough", "smooth")),
        Key("frictional", "choice", "johnson_jackson", doc="dense frictional stress: none, or "
            "Johnson-Jackson pressure with the viscosity `frictional_viscosity` (`[closures.johnson_jackson]`)",
            choices=("none", "johnson_jackson")),
        Key("frictional_viscosity", "choice", "schaeffer", doc="frictional viscosity of the Johnson-Jackson "
            "pressure p_f: schaeffer (p_f sin(phi)/(2 sqrt(I2D)), Schaeffer 1987) or johnson_jackson_openfoam "
            "(OpenFOAM v1912's `JohnsonJackson`: time_scale p_f sin(phi), no strain-rate dependence)",
            choices=FRICTIONAL_VISCOSITIES, used_if=("closures.frictional", "johnson_jackson")),
        Key("frictional_heating", "bool", True, doc="the frictional stress (p_f and its viscosity) works "
            "on Theta_t like the kinetic-theory stress; false: only the kinetic-theory stress does (OpenFOAM "
            "v1912's kineticTheoryModel, which adds friction after solving for Theta, and MFiX, whose Theta "
            "balance takes the kinetic-theory P_s_c, Mu_s_c)",
            used_if=("closures.frictional", "johnson_jackson")),
        Key("viscosity", "choice", "lun", doc="kinetic-theory shear viscosity: lun (the project's: Lun et "
            "al. 1984 for smooth spheres, its rough-sphere extension with kinetic_theory = rough; "
            "docs/bulk-closures.md) or gidaspow (Gidaspow 1994, OpenFOAM's `viscosityModel Gidaspow`; "
            "smooth spheres only)", choices=TRANSPORT_CLOSURES),
        Key("conductivity", "choice", "lun", doc="kinetic-theory conductivity of Theta_t: lun (as "
            "`viscosity`) or gidaspow (Gidaspow 1994, OpenFOAM's `conductivityModel Gidaspow`; smooth "
            "spheres only)", choices=TRANSPORT_CLOSURES),
        Key("gas_limited_transport", "bool", False, doc="the interstitial gas limits the particles' free "
            "flights: the streaming (kinetic) parts of the shear viscosity and of the conductivities times "
            "1/(1 + c beta K_dil/(rho_s^2 eps_s^2 g0 Theta_t)), c = 2 and 6/5 (Agrawal et al. 2001, MFiX's "
            "default; docs/bulk-closures.md), so that they vanish with eps_s in a nearly empty cell; needs "
            "`viscosity` and `conductivity` = lun", used_if=_GAS),
        Key("slip_production", "bool", False, doc="add the production of Theta_t by the gas-solid slip, "
            "J2 = beta^2 d norm(u_g - u_s)^2/(4 eps_s rho_s sqrt(pi Theta_t)) (Gidaspow 1994; OpenFOAM "
            "v1912's kineticTheoryModel), regularised as OpenFOAM by `slip_production_theta_small`",
            used_if=_GAS),
        Key("slip_production_theta_small", "real", gidaspow.THETA_SMALL, "m^2/s^2", "Theta_s of J2's "
            "regularisation (OpenFOAM's ThetaSmall): its 1/sqrt(Theta) becomes Theta/((sqrt(Theta) + "
            "sqrt(Theta_s))(Theta + Theta_s)), bounded and 0 at Theta_t = 0; 0: Gidaspow's own form, "
            "singular at Theta_t = 0", lo=0.0, used_if=("closures.slip_production", True)),
    ), rules=(Rule("`viscosity` and `conductivity` = gidaspow only with `kinetic_theory` = smooth and "
                   "without `gas_limited_transport`",
                   transport_rule),)),
    Section("closures.johnson_jackson", "Parameters of the Johnson-Jackson frictional stress "
            "(`fem_tfm/closures/frictional.py`; defaults of the OpenFOAM fluidisedBed tutorial); used "
            "with `closures.frictional = \"johnson_jackson\"`, its packing is particles.eps_max.", (
        Key("fr", "real", frictional.FR, "Pa", "prefactor Fr of p_f = Fr (eps_s - eps_min)^n / "
            "(eps_max - eps_s)^p", lo=0.0),
        Key("n", "real", frictional.N_EXP, "", "exponent n (OpenFOAM's eta)", lo=1.0),
        Key("p", "real", frictional.P_EXP, "", "exponent p of the packing pole", lo=0.0, lo_open=True),
        Key("phi", "real", frictional.PHI_DEG, "deg", "angle of internal friction (in either frictional "
            "viscosity)", lo=0.0, hi=90.0),
        Key("eps_min", "real", frictional.EPS_MIN, "", "eps_s above which friction acts", lo=0.0,
            hi="particles.eps_max", lo_open=True, hi_open=True),
        Key("delta", "real", frictional.DELTA, "", "the pole is evaluated at eps_s <= eps_max - delta",
            lo=0.0, hi=1.0, lo_open=True, hi_open=True),
        Key("rate_floor", "real", frictional.RATE_FLOOR, "1/s", "regularisation of sqrt(I2D) in the "
            "Schaeffer viscosity", lo=0.0, lo_open=True, used_if=("closures.frictional_viscosity", "schaeffer")),
        Key("time_scale", "real", frictional.TIME_SCALE, "s", "t_f of OpenFOAM's frictional viscosity "
            "t_f p_f sin(phi) (its constant 0.5 s: Schaeffer's at sqrt(I2D) = 1/(2 t_f))", lo=0.0, lo_open=True,
            used_if=("closures.frictional_viscosity", "johnson_jackson_openfoam")),
    ), used_if=("closures.frictional", "johnson_jackson")),
    Section("walls", "One table `[walls.NAME]` per wall boundary; NAME must be a boundary (physical "
            "group) of the mesh, straight and along a coordinate axis unless the model is `no_slip`. "
            "Keys a model does not read are ignored, and `fem-tfm check` warns about them (it lists "
            "what each wall reads; `fem-tfm walls models` lists the models). The wall's q is "
            "particles.q.", (
        Key("model", "choice", REQUIRED, doc="wall model (`fem_tfm/walls/models.py`)", choices=model_names),
        *_WALL_PARAMETER_KEYS,
        Key("velocity", "vector", Derived("zero", lambda d, c: (0.0,) * len(d["physics"]["gravity"])),
            "m/s", "wall velocity (a moving wall, e.g. Couette flow)", length="physics.gravity"),
    ), form="tables", rules=(Rule("the parameters are a valid `WallParameters` and valid for the model "
                                  "(`mu` < 2 for the models with omega_bar = \"correlation\")", wall_rule),)),
    Section("plates", "The front and back plates of a pseudo-2-D bed in a 2-D (x, y) run, depth-averaged "
            "(docs/plates.md): the solids traction -(2/depth) c u_s and the heat fluxes (2/depth) Q_t, "
            "(2/depth) Q_r of the wall model `model` at the slip u_s (plates at rest) as volume terms, "
            "signed as a side wall's, and with `gas_friction` the gas's Hele-Shaw friction. The "
            "collision parameters are those of `[walls.NAME]` (the plate's q is particles.q). Off by "
            "default; refused in a 3-D run, whose plates are meshed walls.", (
        Key("model", "choice", "none", doc="wall model of the plates (`fem_tfm/walls/models.py`, as "
            "`[walls.NAME]`; not no_slip, which admits no slip), or none: no plates", choices=plate_models),
        Key("depth", "real", None, "m", "bed depth delta between the plates (required with a model)", lo=0.0,
            lo_open=True),
        *_WALL_PARAMETER_KEYS,
        Key("gas_friction", "bool", False, doc="the gas friction of plane Poiseuille flow between the "
            "plates, -12 eps_g mu_g u_g/depth^2 per unit volume (Hele-Shaw; docs/plates.md)", used_if=_GAS),
    ), rules=(Rule("a model needs `depth`, a 2-D run and valid parameters for it (as `[walls.NAME]`); "
                   "`gas_friction` needs a model (free_slip: the gas friction alone)", plates_rule),)),
    Section("inlet", "Gas inflow boundary (pure gas enters: eps_s = 0, so the superficial velocity is "
            "also the interstitial one; the solids are at rest there).", _inflow_keys("inlet", "the inflow"),
            optional=True, rules=(Rule("`boundary` is not also a wall", boundary_rule("inlet", ())),)),
    Section("jet", "A second gas inflow with its own velocity, e.g. a nozzle patch of the distributor "
            "beside `[inlet]`'s background flow (MFiX: a second mass inflow BC; OpenFOAM: a second "
            "inlet patch). Imposed as `[inlet]` is; where the two patches share a mesh node, a "
            "continuous (Taylor-Hood) velocity there is the mean of the two weighted by the adjacent "
            "facet lengths, so that the total inflow is exact (docs/jet-bubble.md, \"Conditions\").",
            _inflow_keys("jet", "the jet"), optional=True,
            rules=(Rule("`boundary` is not a wall nor the inlet", boundary_rule("jet", ("inlet",))),)),
    Section("symmetry", "A symmetry plane (a half domain beside a mirror-symmetric flow): zero normal "
            "velocity of both phases, no tangential traction on either (free slip) and no granular-"
            "energy flux (OpenFOAM's symmetryPlane; MFiX's free-slip wall for both phases). With "
            "taylor_hood the plane must be straight along a coordinate axis (u.n = 0 is that component).", (
        Key("boundary", "string", "symmetry", doc="boundary (physical group) of the symmetry plane"),
    ), optional=True, rules=(Rule("`boundary` is not a wall, the inlet nor the jet",
                                  boundary_rule("symmetry", ("inlet", "jet"))),)),
    Section("outlet", "Pressure outlet (the gas pressure level).", (
        Key("boundary", "string", "outlet", doc="boundary (physical group) of the outflow"),
        Key("pressure", "real", 0.0, "Pa", "gas pressure imposed there", used_if=_GAS),
    ), optional=True, required_if=("gas.enabled", True),
        rules=(Rule("`boundary` is not a wall, the inlet, the jet nor the symmetry plane",
                    boundary_rule("outlet", ("inlet", "jet", "symmetry"))),)),
    Section("initial", "Initial state: a uniform solids fraction, or a packed layer at the bottom "
            "(below `bed_height` along the vertical, i.e. last, coordinate) under a freeboard.", (
        Key("eps_s", "real", None, "", "uniform solids volume fraction", lo=0.0, hi="particles.eps_max",
            hi_open=True),
        Key("bed_height", "real", None, "m", "height of the packed layer", lo=0.0, lo_open=True),
        Key("eps_s_bed", "real", None, "", "solids volume fraction in the layer", lo=0.0,
            hi="particles.eps_max", hi_open=True),
        Key("eps_s_freeboard", "real", Derived("0 with bed_height", lambda d, c: 0.0 if
            d["initial"]["bed_height"] is not None else None), "", "solids volume fraction above the "
            "layer", lo=0.0, hi="particles.eps_max", hi_open=True),
        Key("eps_s_noise", "real", 0.0, "", "relative amplitude a of a perturbation of that eps_s: "
            "eps_s (1 + a r), r in [-1, 1) a pseudo-random function of the cell centre (the same on any "
            "number of ranks); it breaks the mirror symmetry of a symmetric bed; 0: none", lo=0.0, hi=1.0,
            hi_open=True),
        Key("noise_seed", "integer", 0, "", "seed of that perturbation", lo=0),
        Key("theta_t", "real", 1e-4, "m^2/s^2", "translational granular temperature", lo=0.0, lo_open=True),
        Key("theta_r", "real", 1e-4, "m^2/s^2", "rotational granular temperature (rough kinetic theory)",
            lo=0.0, lo_open=True, used_if=_ROUGH),
    ), rules=(Rule("either `eps_s`, or `bed_height` with `eps_s_bed` (and optionally `eps_s_freeboard`)",
                   initial_rule),
              Rule("the perturbed eps_s (1 + eps_s_noise) stays below particles.eps_max", noise_rule))),
    *NUMERICS_SECTIONS,
), checks=(groups_check,))


def load_case(path, overrides=(), check_files=True):
    """The validated, frozen Case of the TOML file ``path``.

    ``overrides``: strings 'section.key=value' (e.g. 'time.dt=1e-4', 'walls.left_wall.mu=0.3',
    'closures.drag=wen_yu'), applied to the file's content before validation. ``check_files``:
    require mesh.script / mesh.file to exist, read the script's PARAMETERS (checked, defaults
    filled in) and BOUNDARIES (boundary names checked); False skips all of that (a geometry script
    still to be written). A built-in mesh (``script = "bed2d"``) stays a name; a relative path
    (the case file's folder first, then the working directory) becomes absolute, so the
    resolved case loads from any folder. Raises InputError (the first problem found) and returns nothing else.
    """
    path = os.fspath(path)
    raw = read_toml(path)
    for text in overrides:
        apply_override(raw, text)
    ctx = {"path": path, "case_dir": os.path.dirname(path), "check_files": check_files, "groups": None}
    data = validate(SCHEMA, raw, ctx)
    return Case({k: freeze(v) for k, v in data.items()}, source=path, given=ctx["given"])
