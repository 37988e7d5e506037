"""The sections of a case file on how it is computed and written: time stepping, the steady
pseudo-time continuation, the discretisation, the stabilisation terms, the solver and the output
(``NUMERICS_SECTIONS``, part of ``fem_tfm.case.twofluid.SCHEMA``, the only description of a case file).
"""
import math
import os

from ..step_control import CONTROLS, COURANT_EPS_MIN
from .rules import (FAMILY_DEGREES, FIELDS, PRESETS_DRY, PRESETS_WITH_GAS, control_rule, family_rule, fields_rule,
                    grad_div_rule, petsc_rule, preset_rule, run_fields, theta_floor_rule, tolerance_rule)
from .schema import REQUIRED, Derived, Key, Rule, Section

__all__ = ["NUMERICS_SECTIONS"]

_STEADY = ("physics.steady", False)
_STEADY_ON = ("physics.steady", True)
_GAS = ("gas.enabled", True)
_ITERATIONS = ("time.control", "iterations")
_ERROR = ("time.control", "error")


def _default_folder(data, ctx):
    stem = os.path.splitext(os.path.basename(ctx["path"]))[0] if ctx["path"] else "case"
    return os.path.join("results", stem)


def _divided(x, n):
    return None if x is None else x / n


NUMERICS_SECTIONS = (
    Section("time", "Time stepping (not needed with `physics.steady = true`).", (
        Key("scheme", "choice", "bdf1", doc="bdf1 (implicit Euler) or bdf2", choices=("bdf1", "bdf2")),
        Key("dt", "real", None, "s", "time step (the first, and the largest unless dt_max is set)",
            lo=0.0, lo_open=True, required_if=_STEADY),
        Key("dt_min", "real", Derived("dt/1000", lambda d, c: _divided(d["time"]["dt"], 1000)), "s",
            "smallest step: a failure at dt_min stops the run", lo=0.0, hi="time.dt", lo_open=True),
        Key("dt_max", "real", Derived("dt", lambda d, c: d["time"]["dt"]), "s", "largest step",
            lo="time.dt"),
        Key("end_time", "real", None, "s", "simulated time", lo=0.0, lo_open=True, required_if=_STEADY),
        Key("adaptive", "bool", True, doc="cut dt on a failed step, grow it back after converged ones"),
        Key("growth", "real", 1.5, "", "factor applied to dt after a converged step (up to dt_max); the "
            "largest growth of one step with every control",
            lo=1.0, lo_open=True),
        Key("cut", "real", 0.5, "", "factor applied to dt after a failed step (down to dt_min); the "
            "largest cut of the error control",
            lo=0.0, hi=1.0, lo_open=True, hi_open=True),
        Key("easy_iterations", "integer", 3, "", "a step is easy when Newton converged in at most this "
            "many iterations: only easy steps let dt grow", lo=1, used_if=_ITERATIONS),
        Key("grow_after", "integer", 1, "", "dt grows after this many consecutive easy steps; a failed "
            "step resets the count, so a larger value keeps dt from climbing straight back to the step "
            "that just failed", lo=1, used_if=_ITERATIONS),
        Key("control", "choice", "iterations", doc="how dt is chosen (fem_tfm/step_control.py, docs/numerics.md): "
            "iterations (grow after easy Newton solves), courant (dt follows the Courant bound "
            "`courant_max`) or error (a local truncation error estimate within `error_rtol`, "
            "`error_atol_*`); every control cuts on a failed step", choices=CONTROLS),
        Key("courant_max", "real", None, "", "largest Courant number, max over cells K of dt/(2 vol K) times "
            f"the integral of abs(u.n) over the boundary of K, of u_s (cells with eps_s >= {COURANT_EPS_MIN:g}) "
            "and u_g: with control = courant dt follows it, with the other controls it caps dt; not set: "
            "no bound", lo=0.0, lo_open=True,
            required_if=("time.control", "courant")),
        Key("error_rtol", "real", 1e-2, "", "relative tolerance of the error estimate (every field in its "
            "norm)", lo=0.0, used_if=_ERROR),
        Key("error_atol_eps_s", "real", 1e-3, "", "absolute tolerance of the error estimate of eps_s (inf: "
            "not in the norm)",
            lo=0.0, inf_ok=True, used_if=_ERROR),
        Key("error_atol_u_s", "real", 1e-2, "m/s", "absolute tolerance of the error estimate of u_s "
            "(inf: not in the norm)", lo=0.0, inf_ok=True, used_if=_ERROR),
        Key("error_atol_u_g", "real", 1e-2, "m/s", "absolute tolerance of the error estimate of u_g "
            "(inf: not in the norm)", lo=0.0, inf_ok=True, used_if=_ERROR),
        Key("error_atol_theta", "real", math.inf, "m^2/s^2", "absolute tolerance of the error estimate of "
            "Theta_t and Theta_r (inf, the default: not in the norm)", lo=0.0, inf_ok=True, used_if=_ERROR),
        Key("safety", "real", 0.9, "", "safety factor of the error controller's dt = dt safety "
            "err^(-1/(p+1))", lo=0.0, hi=1.0, lo_open=True, used_if=_ERROR),
    ), rules=(Rule("`control` other than iterations needs `adaptive = true`", control_rule),
              Rule("a field in the error norm needs error_rtol > 0 or its error_atol > 0", tolerance_rule)),
        used_if=_STEADY),
    Section("steady", "Pseudo-transient continuation to a steady state (with `physics.steady = true`): "
            "implicit Euler in a pseudo-time whose step grows geometrically (cut on a failed step) "
            "until the steady residual, the residual without time derivatives, has fallen by "
            "`tolerance` from its initial value. It conserves the solids volume exactly, which "
            "fixes the steady eps_s of a closed domain. A state reached with Theta_t pinned at "
            "`discretisation.theta_min` on most nodes is no steady state (every term of the residual "
            "shrinks with Theta): the run ends as `no_steady_state` (fem_tfm/steady.py).", (
        Key("dt", "real", REQUIRED, "s", "first pseudo-time step (a fraction of the fastest relaxation "
            "time, e.g. of the granular temperature)", lo=0.0, lo_open=True),
        Key("dt_max", "real", Derived("1e8 dt", lambda d, c: 1e8 * d["steady"]["dt"]), "s",
            "largest pseudo-time step", lo="steady.dt"),
        Key("growth", "real", 2.0, "", "factor applied to the step after a converged one", lo=1.0,
            lo_open=True),
        Key("tolerance", "real", 1e-10, "", "steady residual norm relative to the initial one at which "
            "the state is steady", lo=0.0, hi=1.0, lo_open=True, hi_open=True),
        Key("max_steps", "integer", 400, "", "pseudo-time steps before the run stops as not steady",
            lo=1),
    ), optional=True, required_if=_STEADY_ON, used_if=_STEADY_ON),
    Section("discretisation", "Choices of the discretisation that do not change the equations "
            "(docs/numerics.md): Newton's unknowns, and the bound `theta_min`, which leaves the "
            "equations as they are wherever Theta stays above it. The terms and coefficient changes "
            "that are not in the physical model are keys of `[stabilisation]`.", (
        Key("family", "choice", "taylor_hood", doc="the spaces of the fields: taylor_hood (u_s, u_g "
            "P2; p, Theta P1; eps_s DG0) or hdiv_dg (u_s, u_g H(div)-conforming of `degree` k "
            "(`velocity_element`), eps_s, p, Theta DG_{k-1}: the finite-element form of a staggered "
            "finite-volume grid; upwind and symmetric-interior-penalty facet terms, walls of any shape; "
            "docs/numerics.md)", choices=tuple(FAMILY_DEGREES)),
        Key("degree", "integer", Derived("2 for taylor_hood, 1 for hdiv_dg",
                                         lambda d, c: 2 if d["discretisation"].get("family", "taylor_hood")
                                         == "taylor_hood" else 1), "",
            "velocity degree k: taylor_hood 2; hdiv_dg 1 or 2", lo=1, hi=2),
        Key("velocity_element", "choice", "BDM", doc="the H(div) velocity of hdiv_dg: BDM (Brezzi-"
            "Douglas-Marini, all polynomials of degree k) or RT (Raviart-Thomas, degree 2 only: "
            "the lowest-order RT lacks the linear fields, and its interior-penalty stress does not "
            "converge)", choices=("BDM", "RT"), used_if=("discretisation.family", "hdiv_dg")),
        Key("quadrature_degree", "integer", 4, "", "quadrature degree of every cell and facet integral of "
            "the family's terms (UFL's own estimate for the closures is in the hundreds); 2 is exact for "
            "hdiv_dg degree 1's mass, drag and convection on affine triangles and cheaper, but less robust "
            "in a packed start (docs/numerics.md)", lo=1, hi=12),
        Key("granular_temperature", "choice", "log", doc="Newton's unknown for Theta_t, Theta_r: "
            "log (s = ln Theta in P1, Theta = exp(s) stays positive) or theta (Theta in P1)",
            choices=("log", "theta")),
        Key("theta_min", "real", 1e-8, "m^2/s^2", "lower bound of Theta_t, Theta_r, kept by the "
            "variational-inequality Newton (PETSc vinewtonssls; `solver.petsc.snes_type = "
            "\"vinewtonrsls\"` for the reduced-space one): where the "
            "dissipation would drive Theta below it (a packed, unsheared layer) it stays there, and "
            "there the solution is not that of the Theta balance (a bound, not an equation: "
            "a steady run pinned at it ends as `no_steady_state`); 0: no bound (plain Newton)",
            lo=0.0),
    ), rules=(Rule("`degree` is one the family offers (taylor_hood: 2; hdiv_dg: 1, 2; RT: 2)", family_rule),),
       moved=tuple((k, f"stabilisation.{k}", "its keys change the equations, and a run reports their share")
                   for k in ("grad_div", "dilute_transport_eps", "lagged_friction", "upwind_viscosity",
                             "dilute_viscosity"))),
    Section("stabilisation", "Terms and coefficient changes that are not in the physical model "
            "(docs/physics.md): every key here changes the equations. The share of each one that is "
            "on, artificial against physical for the solids stress and the Theta_t source over the "
            "bed (cells with eps_s > 0.05), is reported in summary.json `stabilisation_shares` at "
            "every output time (docs/numerics.md, \"Stabilisation shares\"; docs/output.md).", (
        Key("upwind_viscosity", "real", 0.0, "", "c of an artificial solids viscosity c h norm(u_s) "
            "eps_s rho_s (h the cell diameter, norm(u) = sqrt(u.u + (0.001 m/s)^2)), the viscosity a "
            "first-order upwind finite-volume scheme adds; first order in h (inconsistent); its work "
            "heats Theta_t; 0: off", lo=0.0),
        Key("dilute_viscosity", "real", 1e-3, "m^2/s", "nu_d of the freeboard's solids viscosity "
            "nu_d rho_s eps_s exp(-eps_s/0.01), which acts only where eps_s ~ 0 (there the kinetic "
            "theory leaves u_s nearly undamped); its work heats Theta_t; 0: off", lo=0.0),
        Key("grad_div", "real", 0.0, "", "c of the grad-div terms c h div(mix) (rho_g norm(u_g) div(v_g) + "
            "eps_s rho_s norm(u_s) div(v_s)), mix = eps_g u_g + eps_s u_s, h the cell diameter, "
            "norm(u) = sqrt(u.u + (0.01 m/s)^2): penalise the mixture divergence "
            "that the P1-tested constraint leaves free inside cells (consistent: zero where the "
            "mixture is divergence-free); 0: off", lo=0.0),
        Key("gradient_jump", "real", 0.0, "", "gamma of the solids momentum's continuous interior penalty "
            "gamma h^2 {eps_s rho_s} norm(u_s.n) [grad u_s] : [grad v] on interior facets (Burman-Hansbo edge "
            "stabilisation; discretisation.family = hdiv_dg only): it damps the odd-even mode of the normal "
            "velocity, whose advection along itself the upwind flux leaves central (docs/numerics.md); "
            "consistent ([grad u_s] = 0 for a smooth u_s); 0: off", lo=0.0),
        Key("gradient_jump_component", "choice", "full", doc="the jump gradient_jump penalises: full, "
            "[grad u_s] : [grad v]; normal, only that of the normal derivative of the normal component, "
            "[d(u_s.n)/dn] [d(v.n)/dn] (the odd-even mode's kink; the shear kinks are left alone)",
            choices=("full", "normal")),
        Key("gradient_jump_dilute_eps", "real", 0.0, "", "eps_d of a dilute weight of gradient_jump: its "
            "coefficient times eps_d/(eps_d + {eps_s}), ~1 in the empty freeboard where the odd-even mode "
            "grows, ~eps_d/eps_s in the bed (consistent: the jump still vanishes for a smooth u_s); 0: off",
            lo=0.0, hi=1.0),
        Key("gradient_jump_dilute_of", "choice", "mean", doc="the facet's eps_s in gradient_jump's dilute "
            "weight: mean, {eps_s}; min, the smaller of its two cells' (the weight whole on every facet next "
            "to an empty cell: the bed surface; small only between bed cells)", choices=("mean", "min")),
        Key("eps_coefficient_floor", "real", 1e-4, "", "eps_s inside the closures and the phases' "
            "inertia is max(eps_s, this): the freeboard's empty cells keep a non-degenerate solids "
            "momentum (docs/numerics-lessons.md, runs D/E); it never acts in the bed (eps_s > 0.05)",
            lo=0.0, hi=0.01, lo_open=True),
        Key("dilute_transport_eps", "real", 0.0, "", "eps_d of a freeboard regularisation: the "
            "kinetic-theory viscosities and conductivities are multiplied by eps_s/(eps_s + eps_d), so "
            "that they vanish with eps_s like the phase's inertia (as Syamlal-Rogers-O'Brien's dilute "
            "forms do); changes them by < eps_d/eps_s where the bed is; 0: off", lo=0.0, hi=0.1),
        Key("theta_floor", "real", 0.0, "m^2/s^2", "Theta_f of an equilibrium floor of the fluctuation "
            "energy: the sinks of the Theta_t (and Theta_r) balance, collisional dissipation and drag "
            "damping, are taken relative to their values at Theta_t = Theta_r = Theta_f (the same "
            "eps_s and velocities), so a packed, unsheared layer relaxes smoothly to Theta_f instead "
            "of towards zero and needs no bound (`discretisation.theta_min = 0`: plain Newton); it "
            "changes the sinks by a relative (Theta_f/Theta)^(3/2) (dissipation) and Theta_f/Theta "
            "(damping), nothing where Theta >> Theta_f; 0: off", lo=0.0),
        Key("lagged_friction", "bool", False, doc="evaluate the frictional (Schaeffer) viscosity "
            "with the strain rate of the previous step (its pressure stays implicit): first order in "
            "time like BDF1, and it takes the viscosity's 1/sqrt(I2D) out of Newton's Jacobian"),
    ), rules=(Rule("`grad_div` only with discretisation.family = taylor_hood, `gradient_jump` only with "
                   "hdiv_dg, its `gradient_jump_*` variants only with it on", grad_div_rule),
              Rule("`theta_floor` above discretisation.theta_min (else the bound acts first)", theta_floor_rule))),
    Section("solver", "Nonlinear (PETSc SNES) and linear solver. PETSc options are layered: the "
            "preset's, then the `snes_*` keys given here, then `[solver.petsc]`.", (
        Key("preset", "choice", "direct_mumps", doc="named PETSc option set (fem_tfm/solvers.py; "
            "docs/numerics.md, \"Linear algebra\"): `direct_mumps` Newton with one MUMPS LU per "
            "iteration; `newton_krylov` FGMRES with a Schur complement on the gas pressure (ILU on the "
            "rest, GAMG on the pressure: O(cells) per iteration; needs gas); `fieldsplit` block "
            "Gauss-Seidel with one LU per field group; `gamg` GMRES with algebraic multigrid (no gas)",
            choices=tuple(dict.fromkeys(PRESETS_WITH_GAS + PRESETS_DRY))),
        Key("snes_rtol", "real", None, "", "relative residual tolerance of Newton (not set: the preset's)",
            lo=0.0, hi=1.0, lo_open=True, hi_open=True),
        Key("snes_atol", "real", None, "", "absolute residual tolerance of Newton (not set: the preset's)",
            lo=0.0),
        Key("snes_max_it", "integer", None, "", "Newton iterations per step (not set: the preset's)", lo=1),
    ), rules=(Rule("with gas: direct_mumps, fieldsplit or newton_krylov; without: direct_mumps, fieldsplit "
                   "or gamg", preset_rule),)),
    Section("solver.petsc", "Free-form PETSc options applied after the preset, e.g. "
            "`ksp_type = \"gmres\"`, `mat_mumps_icntl_14 = 200`: names without the leading '-', values "
            "strings, numbers or booleans.", form="free", rules=(Rule("option names are PETSc names",
                                                                       petsc_rule),)),
    Section("output", "What is written, and how often.", (
        Key("folder", "path", Derived("results/CASE", _default_folder), doc="output folder (CASE: the case file's name without .toml)"),
        Key("every_n_steps", "integer", 10, "", "write fields every this many steps", lo=1,
            used_if=("output.interval", None)),
        Key("interval", "real", None, "s", "write fields at the first step at or after each multiple "
            "of this time instead (an adaptive run's steps vary); not set: every_n_steps", lo=0.0,
            lo_open=True),
        Key("checkpoint_every", "integer", 100, "", "write a restart checkpoint every this many steps",
            lo=1),
        Key("checkpoint_wall_interval", "real", 600.0, "s", "also write one whenever this much wall-clock "
            "time has passed since the last (a long run killed loses at most this much work)", lo=0.0,
            lo_open=True),
        Key("progress_interval", "real", 5.0, "s", "wall-clock seconds between progress lines (simulated "
            "time, % of the end time, dt, iterations, s per simulated s, time left), also inside a long "
            "Newton solve", lo=0.0, lo_open=True),
        Key("fields", "list", Derived("all fields of the run", lambda d, c: run_fields(d)), "",
            "fields to write", choices=FIELDS),
        Key("format", "choice", "xdmf", doc="field series for ParaView, one dataset per output time with "
            "every field: xdmf (fields.xdmf + .h5; P2 fields at the mesh nodes; read by fem-tfm plot), "
            "vtk (fields.pvd; P2 exact) or both", choices=("xdmf", "vtk", "both")),
    ), rules=(Rule("`fields` are fields of this run (no u_g, p_g without gas; no theta_r with smooth "
                   "kinetic theory)", fields_rule),)),
)
