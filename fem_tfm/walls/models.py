"""Wall models: the dimensional wall fluxes a two-fluid model needs at a wall face.

Each model turns the wall state (tangential solids slip u_t relative to the wall, given as
slip2 = u_t.u_t, and eps_s, g0, rho_s, Theta_t, Theta_r) into
  * ``shear_coefficient`` c: the tangential traction the wall exerts on the solids is -c u_t
    (so S = c V_t/f along the contact slip, paper Eq. 33),
  * ``heat_flux_t``, ``heat_flux_r``: Q_t, Q_r supplied by the wall to the flow (Eqs. 35, 37),
  * ``dissipation`` D and ``normal_stress`` N (Eq. 20) for diagnostics.
The same code evaluates numpy arrays and UFL expressions (``fem_tfm.mathops``). Guards: Theta_t is
floored at THETA_FLOOR and v^2 capped at V2_CAP inside the closures, so no NaN or inf is produced
for any state, including Theta_t = 0, eps_s = 0 and u_t = 0.
"""
import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np

from ..errors import InputError, lookup
from ..mathops import ops_for
from . import yang2017
from .parameters import WallParameters, check_lambda

THETA_FLOOR = 1e-14   # m^2/s^2
V2_CAP = 1e30         # v^2 = V^2/(2 Theta (1+lambda)) is capped there (slip/sqrt(Theta) ~ 1e15) against overflow
SLIP_SMOOTHING = 1e-3  # |u| ~ sqrt(u.u + (SLIP_SMOOTHING)^2 Theta) where a model needs |u| itself


def _fluxes(c, qt, qr, d, n):
    return SimpleNamespace(shear_coefficient=c, heat_flux_t=qt, heat_flux_r=qr, dissipation=d,
                           normal_stress=n)


class WallModel:
    """Base: parameters, the normalised table, and what a case needs to know about the model."""

    name = ""
    summary = ""
    uses_theta_r = False   # has a nonzero rotational flux Q_r
    natural = True         # enters the weak form as ds terms (False: strong no-slip)
    #: the fluxes take the frictional pressure p_f at the wall (``fluxes(..., frictional_pressure=)``)
    needs_frictional_pressure = False
    #: the WallParameters this model's fluxes depend on (q, from particles.q, aside); a case's
    #: other wall keys are not read (``fem-tfm check`` warns about them)
    reads = ()

    def __init__(self, params=None, **kw):
        self.p = self.checked(params if params is not None else WallParameters(**kw))

    def checked(self, p):
        """The parameters this model runs with, after the checks only this model needs."""
        return p

    @property
    def contact_slip_factor(self):
        return 1.0

    def lam(self, theta_t, theta_r, ops):
        if theta_r is None:
            return 0.0
        return ops.maximum(theta_r, 0.0) / (self.p.q * ops.maximum(theta_t, THETA_FLOOR))

    def fluxes(self, slip2, eps_s, g0, rho_s, theta_t, theta_r=None):
        raise NotImplementedError

    def table(self, slip, lam):
        """The paper's normalised curves at contact slips s = V_t/sqrt(3 Theta_t) (numpy).

        Keys: slip, stress_ratio S/N, dissipation D/(N sqrt(3 Theta_t)), heat_flux, heat_flux_t,
        heat_flux_r (Q, Q_t, Q_r over N sqrt(3 Theta_t)). Evaluated through ``fluxes`` on the unit
        state Theta_t = eps_s = g0 = rho_s = 1, Theta_r = q lambda.
        """
        lam = check_lambda(lam)
        s = np.asarray(slip, dtype=float)
        if np.any(s < 0) or not np.all(np.isfinite(s)):
            raise InputError("slip", slip.tolist() if hasattr(slip, "tolist") else slip, "[0, inf)")
        u = s * math.sqrt(3.0) / self.contact_slip_factor
        f = self.fluxes(u * u, 1.0, 1.0, 1.0, 1.0, self.p.q * lam)
        scale = f.normal_stress * math.sqrt(3.0)
        bc = lambda x: np.broadcast_to(np.asarray(x, dtype=float), s.shape)  # noqa: E731
        return {
            "slip": s,
            "stress_ratio": bc(f.shear_coefficient * u / f.normal_stress),
            "dissipation": bc(f.dissipation / scale),
            "heat_flux": bc((f.heat_flux_t + f.heat_flux_r) / scale),
            "heat_flux_t": bc(f.heat_flux_t / scale),
            "heat_flux_r": bc(f.heat_flux_r / scale),
        }


def normal_stress(p, eps_s, g0, rho_s, theta_t):
    """N = (1+e) g0 n m Theta_t / 2 with n m = eps_s rho_s (paper Eq. 20)."""
    return 0.5 * (1 + p.e) * g0 * eps_s * rho_s * theta_t


class Yang2017(WallModel):
    name = "yang2017"
    summary = ("Yang, Padding & Kuipers: sliding/sticking collisions with spin, closed forms as printed "
               "(misprints fixed), paper's Q_t/Q_r split")
    uses_theta_r = True
    split = "paper"
    reads = ("mu", "e", "beta", "ep", "omega_bar")

    def checked(self, p):
        p.check_spin_correlation(f"the {self.name} wall model")
        return p

    @property
    def contact_slip_factor(self):
        return self.p.contact_slip_factor

    def _lam_v2(self, slip2, theta_t, theta_r, ops):
        th = ops.maximum(theta_t, THETA_FLOOR)
        lam = self.lam(theta_t, theta_r, ops)
        f = self.contact_slip_factor
        v2 = ops.minimum(f * f * slip2 / (2 * th * (1 + lam)), V2_CAP)
        return th, lam, v2

    def _normalised(self, lam, v2, ops):
        return yang2017.normalised(self.p, lam, v2, ops, split=self.split)

    def fluxes(self, slip2, eps_s, g0, rho_s, theta_t, theta_r=None):
        ops = ops_for(slip2, eps_s, g0, rho_s, theta_t, theta_r)
        th, lam, v2 = self._lam_v2(slip2, theta_t, theta_r, ops)
        n = self._normalised(lam, v2, ops)
        N = normal_stress(self.p, eps_s, g0, rho_s, th)
        scale = N * ops.sqrt(3 * th)
        c = N * n.shear_over_v * self.contact_slip_factor / ops.sqrt(2 * th * (1 + lam))
        return _fluxes(c, scale * n.heat_flux_t, scale * n.heat_flux_r, scale * n.dissipation, N)


class Yang2017ExactSplit(Yang2017):
    name = "yang2017_exact_split"
    summary = ("yang2017 with the Q_t/Q_r split of the correlated Maxwellian (docs/physics.md §9): rotation "
               "takes lambda/(1+lambda) of the slip work; same S, D, Q")
    split = "exact"


class Schneiderbauer2012(Yang2017):
    name = "schneiderbauer2012"
    summary = ("stand-in for Schneiderbauer et al. 2012: yang2017 with rotation neglected "
               "(lambda = 0, omega_bar = 0), Q_r dropped")
    uses_theta_r = False
    reads = ("mu", "e", "beta", "ep")

    def checked(self, p):
        return replace(p, omega_bar="zero")

    def lam(self, theta_t, theta_r, ops):
        return 0.0

    def fluxes(self, slip2, eps_s, g0, rho_s, theta_t, theta_r=None):
        f = super().fluxes(slip2, eps_s, g0, rho_s, theta_t, None)
        f.heat_flux_r = 0.0 * f.heat_flux_t
        f.dissipation = f.shear_coefficient * slip2 - f.heat_flux_t  # D = V.S - Q with Q = Q_t
        return f


def _jj_prefactor(p, eps_s, g0, rho_s, theta_t, ops):
    """pi sqrt(3)/(6 eps_max) rho_s eps_s g0 sqrt(Theta) (MFiX calc_grbdry.f, F2 without phi)."""
    return math.pi * math.sqrt(3.0) / (6 * p.eps_max) * rho_s * eps_s * g0 * ops.sqrt(theta_t)


class JohnsonJackson(WallModel):
    name = "johnson_jackson"
    summary = ("Johnson & Jackson 1987 in MFiX's consistent units: specularity phi, wall restitution e, "
               "eps_max, and with wall_friction = tan(delta_w) > 0 their frictional wall stress "
               "p_f tan(delta_w) along the slip; no Theta_r flux")
    reads = ("phi", "e", "eps_max", "wall_friction")

    @property
    def needs_frictional_pressure(self):
        return self.p.wall_friction > 0.0

    def specularity(self, slip2, theta_t, ops):
        return self.p.phi

    def fluxes(self, slip2, eps_s, g0, rho_s, theta_t, theta_r=None, frictional_pressure=None):
        """The collisional wall stress c u_t, c = phi k (MFiX's F2), and Q_t = c u_t^2 - H_w Theta
        (Johnson & Jackson 1987, their Eqs. for the wall); with wall_friction = tan(delta_w) > 0 the
        frictional wall stress N_f tan(delta_w) u_t/|u_t| of their Coulomb contacts is added to c
        (N_f = frictional_pressure, |u_t| smoothed at SLIP_SMOOTHING sqrt(Theta)). Its work is
        dissipated at the wall, not fed to Theta_t: Q_t is the collisional part alone."""
        ops = ops_for(slip2, eps_s, g0, rho_s, theta_t, theta_r)
        th = ops.maximum(theta_t, THETA_FLOOR)
        k = _jj_prefactor(self.p, eps_s, g0, rho_s, th, ops)
        c = self.specularity(slip2, th, ops) * k                  # F2 of MFiX
        q = c * slip2 - 1.5 * (1 - self.p.e ** 2) * k * th        # C_w - H_w Theta
        if self.needs_frictional_pressure:
            if frictional_pressure is None:
                raise ValueError(f"{self.name} with wall_friction > 0 needs the frictional pressure at the wall")
            c = c + self.p.wall_friction * frictional_pressure / ops.sqrt(slip2 + SLIP_SMOOTHING ** 2 * th)
        return _fluxes(c, q, 0.0 * q, c * slip2 - q, normal_stress(self.p, eps_s, g0, rho_s, th))


class SinclairJackson(JohnsonJackson):
    name = "sinclair_jackson"
    summary = ("Johnson-Jackson's collisional momentum and Theta_t flux with an adiabatic Theta_r wall, "
               "as the paper's 'Sinclair-Jackson' comparison (phi = 0.1); no frictional wall stress")
    uses_theta_r = False
    reads = ("phi", "e", "eps_max")

    def checked(self, p):
        return replace(p, wall_friction=0.0)      # not read: Sinclair & Jackson's walls are collisional


class LiBenyahia(JohnsonJackson):
    name = "li_benyahia"
    summary = ("Johnson-Jackson with the variable specularity of Li & Benyahia 2012 (MFiX PHIP_JJ): "
               "phi(r), r = u/sqrt(3 Theta), phi_0 = phi, friction mu")
    reads = ("phi", "mu", "e", "eps_max")

    def checked(self, p):
        return replace(p, wall_friction=0.0)      # not read: Li & Benyahia's walls are collisional

    def specularity(self, slip2, theta_t, ops):
        """phi' = phi_0 - 7 sqrt(6 pi) phi_0^2 r/(8 k) for r <= r*, else 2k/(7 sqrt(6 pi) r);
        k = (7/2) mu (1+e), r* = 4k/(7 sqrt(6 pi) phi_0) (continuous at r*, phi' = phi_0/2)."""
        p = self.p
        if p.phi == 0.0 or p.mu == 0.0:
            return 0.0 * slip2
        phi, k = max(p.phi, 1e-12), 3.5 * max(p.mu, 1e-12) * (1 + p.e)  # keep r* finite
        a = 7 * math.sqrt(6 * math.pi)
        r_star = 4 * k / (a * phi)
        r = ops.sqrt(slip2 / (3 * theta_t) + 1e-30)
        # each branch sees r clipped to its own side of r* (both stay finite)
        return ops.where(ops.lt(r, r_star), phi * (1 - 0.5 * ops.minimum(r, r_star) / r_star),
                         2 * k / (a * ops.maximum(r, r_star)))


class JenkinsSmallFriction(WallModel):
    name = "jenkins_small_friction"
    summary = ("Jenkins 1992 small-friction/all-sliding limit (as MFiX's JENKINS option, with N of Eq. 20 "
               "for the normal stress): S = mu N u/|u|, Q = (3/8) N sqrt(3 Theta)[(7/2) mu^2 (1+e) - (1-e)]")
    reads = ("mu", "e", "ep")

    def fluxes(self, slip2, eps_s, g0, rho_s, theta_t, theta_r=None):
        ops = ops_for(slip2, eps_s, g0, rho_s, theta_t, theta_r)
        p = self.p
        th = ops.maximum(theta_t, THETA_FLOOR)
        N = normal_stress(p, eps_s, g0, rho_s, th)
        c = p.mu * N / ops.sqrt(slip2 + SLIP_SMOOTHING ** 2 * th)
        q = 0.375 * N * ops.sqrt(3 * th) * (3.5 * p.mu ** 2 * (1 + p.e) * p.ep_factor - (1 - p.e))
        return _fluxes(c, q, 0.0 * q, c * slip2 - q, N)


class FreeSlip(WallModel):
    name = "free_slip"
    summary = "no tangential stress, no energy flux (adds no terms to the weak form)"
    natural = False

    def fluxes(self, slip2, eps_s, g0, rho_s, theta_t, theta_r=None):
        z = 0.0 * slip2
        return _fluxes(z, z, z, z, normal_stress(self.p, eps_s, g0, rho_s, theta_t))


class NoSlip(FreeSlip):
    name = "no_slip"
    summary = "u_s = 0 imposed strongly, zero-gradient Theta (the OpenFOAM tutorial's solids walls)"

    def table(self, slip, lam):
        raise InputError("model", self.name, "a model with a stress-slip relation (no_slip admits no slip)")


def _models():
    from .smooth import Yang2017Smooth

    classes = [Yang2017, Yang2017ExactSplit, Yang2017Smooth, Schneiderbauer2012, JohnsonJackson,
               SinclairJackson, LiBenyahia, JenkinsSmallFriction, NoSlip, FreeSlip]
    return {c.name: c for c in classes}


def model_names():
    return list(_models())


def get_model(name, params=None, **kw):
    """The wall model ``name`` with ``params`` (a WallParameters) or keyword parameters."""
    return lookup(_models(), "model", name)(params, **kw)


def describe_models():
    return {n: c.summary for n, c in _models().items()}
