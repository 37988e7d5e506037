"""The balance laws of the two-fluid model as residuals of a state, with the closures of a case.

A *state* f is a dict of fields (dolfinx Functions or UFL expressions) by name: eps_s, u_s, theta_t,
theta_r and, with gas, u_g, p. ``Closures`` turns a state into the coefficients (kinetic theory,
g0, drag, friction); each ``*_interior`` function sums the steady interior terms of one balance law
(forms/), without time derivative and boundary terms, which the caller adds (a time stepper adds
``forms.*.time_derivative``; a manufactured-solution study its sources). Used by the solver
(fem_tfm.problem) and by the verification (fem_tfm.verification.mms) alike.
"""
from dataclasses import dataclass
from types import SimpleNamespace

import ufl

from forms import gas_momentum as gm
from forms import granular_energy as ge
from forms import solids_momentum as sm

from .closures import kinetic_theory as kt
from .closures.radial_distribution import g0_ma_ahmadi


@dataclass
class Closures:
    """What a case switches on: particles (rough or smooth), g0, drag (None: no gas), gas
    properties, gravity, an optional frictional pressure p_f(eps_s) added to p_s and frictional
    viscosity mu_f(p_f, I2D) added to mu_t (Johnson-Jackson-Schaeffer, docs/physics.md §2.4)."""

    particles: kt.ParticleProperties
    gravity: object
    g0: object = g0_ma_ahmadi
    drag: object = None            # beta_A(f) -> UFL, or None without gas
    rho_g: float = 1.2
    mu_g: float = 1.8e-5
    frictional_pressure: object = None
    frictional_viscosity: object = None
    transport_scale: object = None  # chi(eps_s) multiplying the kinetic-theory mu_t, mu_r, zeta, kappa
    # the kinetic-theory shear viscosity and translational conductivity, f(props, eps_s, g0, theta_t,
    # theta_r): the project's (Lun 1984 for smooth spheres), or Gidaspow's (fem_tfm.closures.gidaspow)
    shear_viscosity: object = kt.shear_viscosity
    conductivity_t: object = kt.conductivity_translational
    slip_production: object = None  # J2(f) -> UFL, the Theta_t source of the gas-solid slip, or None
    frictional_heating: bool = True  # the frictional p_f, mu_f work on Theta_t (False: as OpenFOAM v1912)
    # the interstitial gas limits the streaming viscosity and conductivities (kinetic_theory.gas_limited)
    gas_limited_transport: bool = False

    def solids(self, f):
        """Kinetic-theory coefficients at state f (docs/rough-spheres.md; Lun 1984 for smooth spheres)."""
        theta_r = f.get("theta_r", 0.0)
        args = (self.particles, f["eps_s"], self.g0(f["eps_s"]), f["theta_t"], theta_r)
        chi = 1.0 if self.transport_scale is None else self.transport_scale(f["eps_s"])
        gas = {"beta": self.drag(f)} if self.gas_limited_transport and self.drag is not None else {}
        p_s, mu_t = kt.solids_pressure(*args), chi * self.shear_viscosity(*args, **gas)
        p_kinetic, mu_kinetic = p_s, mu_t
        if self.frictional_pressure is not None:
            p_f = self.frictional_pressure(f["eps_s"])
            p_s = p_s + p_f
            if self.frictional_viscosity is not None:
                # the strain rate of the previous step where the state gives one (a lagged, Picard-
                # in-time viscosity: mu_f ~ 1/|D| is Newton's hardest nonlinearity, docs/numerics.md)
                u_rate = f.get("u_s_friction", f["u_s"])
                D = ufl.sym(ufl.grad(u_rate))
                dev = D - ufl.tr(D) / len(u_rate) * ufl.Identity(len(u_rate))
                mu_t = mu_t + self.frictional_viscosity(p_f, 0.5 * ufl.inner(dev, dev))
        return SimpleNamespace(
            p_s=p_s, mu_t=mu_t, mu_r=chi * kt.rotational_viscosity(*args),
            zeta=chi * kt.bulk_viscosity(*args), kappa_t=chi * self.conductivity_t(*args, **gas),
            kappa_r=chi * kt.conductivity_rotational(*args, **gas), gamma_t=kt.dissipation_translational(*args),
            gamma_r=kt.dissipation_rotational(*args), g0=args[2], p_kinetic=p_kinetic, mu_kinetic=mu_kinetic)

    def solids_stress(self, f, c=None):
        c = c or self.solids(f)
        return sm.solids_stress(c.p_s, c.mu_t, c.mu_r, c.zeta, f["u_s"])

    def heating_stress(self, f, c=None, pressure=True):
        """The stress whose work tau : grad(u_s) heats Theta_t: the whole solids stress, or without
        ``frictional_heating`` only the kinetic theory's, as in OpenFOAM v1912's
        kineticTheoryModel::correct (its friction is added to nu_t after the Theta solve) and MFiX
        (P_s_c, Mu_s_c). ``pressure=False``: without its pressure (the viscous part)."""
        c = c or self.solids(f)
        p, mu = (c.p_s, c.mu_t) if self.frictional_heating else (c.p_kinetic, c.mu_kinetic)
        return sm.solids_stress(p if pressure else 0.0, mu, c.mu_r, c.zeta, f["u_s"])


def solids_momentum_interior(cl, f, v, dx):
    """Convection, stress, gas pressure gradient, drag and gravity of the solids (docs/physics.md §1)."""
    eps_rho = f["eps_s"] * cl.particles.rho_s
    F = (sm.convection(eps_rho, f["u_s"], v, dx) + sm.stress_divergence(cl.solids_stress(f), v, dx)
         + sm.body_force(eps_rho, cl.gravity, v, dx))
    if cl.drag is not None:
        F += sm.gas_pressure_gradient(f["eps_s"], f["p"], v, dx) + sm.drag(cl.drag(f), f["u_s"], f["u_g"], v, dx)
    return F


def gas_momentum_interior(cl, f, v, dx):
    """Convection, stress, pressure gradient, drag and gravity of the gas (docs/physics.md §1)."""
    eps_g = 1 - f["eps_s"]
    return (sm.convection(eps_g * cl.rho_g, f["u_g"], v, dx)
            + sm.stress_divergence(gm.gas_stress(eps_g, cl.mu_g, f["u_g"]), v, dx)
            + sm.gas_pressure_gradient(eps_g, f["p"], v, dx) + sm.drag(cl.drag(f), f["u_g"], f["u_s"], v, dx)
            + sm.body_force(eps_g * cl.rho_g, cl.gravity, v, dx))


def energy_interior(cl, which, f, w, dx):
    """The ``which`` ("theta_t" or "theta_r") fluctuation-energy balance: convection, conduction,
    stress work (translational), collisional sink, and the drag damping 3 beta_A Theta_t.
    Returns (form, conductivity)."""
    c = cl.solids(f)
    eps_rho = f["eps_s"] * cl.particles.rho_s
    kappa = c.kappa_t if which == "theta_t" else c.kappa_r
    F = ge.convection(eps_rho, f["u_s"], f[which], w, dx) + ge.conduction(kappa, f[which], w, dx)
    if which == "theta_t":
        F += ge.stress_work(cl.heating_stress(f, c), f["u_s"], w, dx) + ge.sink(c.gamma_t, w, dx)
        if cl.drag is not None:
            F += ge.sink(3 * cl.drag(f) * f["theta_t"], w, dx)
    else:
        F += ge.sink(c.gamma_r, w, dx)
    return F, kappa


def slip2(u):
    """|u|^2 as the wall models take it."""
    return ufl.dot(u, u)


def wall_fluxes(model, cl, f, slip):
    """The wall model's fluxes (fem_tfm.walls.models: shear_coefficient, heat_flux_t, heat_flux_r)
    at the state f with the solids slip ``slip`` relative to the wall: what a side wall
    (fem_tfm.twofluid_terms.wall_terms) and the plates (fem_tfm.plate_terms) both evaluate."""
    extra = {"frictional_pressure": cl.frictional_pressure(f["eps_s"])} if model.needs_frictional_pressure else {}
    return model.fluxes(slip2(slip), f["eps_s"], cl.g0(f["eps_s"]), cl.particles.rho_s, f["theta_t"],
                        f.get("theta_r"), **extra)
