"""The facet terms of a discontinuous family (fem_tfm.discretisation.HdivDG), as registry terms
(fem_tfm.terms.Term): what the cell integrals of fem_tfm.twofluid_terms leave out when the fields
jump across facets (forms.facets; docs/numerics.md, "H(div)/DG family").

Physical terms, one per balance law: ``<law>.facets`` -- the interior-penalty stress or
conduction, the upwind advection, the pressure jump and the volume flux; and the conditions a
family with H(div) velocities imposes weakly (boundary terms): the tangential velocity of no-slip
walls and inlets (Nitsche, with its shear heating in the Theta_t balance) and the outlet
pressure. Every one vanishes for the exact solution. Built only for families with
``discontinuous``; each needs the family's ``h_interior``, ``h_boundary`` and penalty factors.
"""
import ufl

from forms import facets as fa
from forms import gas_momentum as gm
from forms import solids_momentum as sm

from .conditions import velocity_conditions
from .terms import Term

_CF = ("fc", "family", "closures")


def _solids(c):
    """(stress S(u_s), viscous stress S'(.) at a vector, penalty coefficient) of the solids."""
    co = c.closures.solids(c.fc)
    return (c.closures.solids_stress(c.fc, co), lambda w: sm.solids_stress(0.0, co.mu_t, co.mu_r, co.zeta, w),
            co.mu_t + co.mu_r)


def _gas(c):
    eps_g = 1 - c.fc["eps_s"]
    return (gm.gas_stress(eps_g, c.closures.mu_g, c.f["u_g"]), lambda w: gm.gas_stress(eps_g, c.closures.mu_g, w),
            eps_g * c.closures.mu_g)


def _flux_n(density, u, n):
    """The facet mass flux {density} u.n('+') of an H(div) u (its normal part is continuous)."""
    return ufl.avg(density) * ufl.dot(u("+"), n("+"))


def gradient_jump_terms(disc):
    """With ``stabilisation.gradient_jump`` = gamma (an H(div)/DG family): the solids momentum's
    continuous interior penalty gamma chi h^2 {eps_s rho_s}|u_s.n| J(u_s) : J(v) on interior facets
    (forms.facets.gradient_jump), weighted like the upwind advection it completes; J the jump of the
    full gradient (``gradient_jump_component`` = full) or of d(u_s.n)/dn (normal), chi = 1 or with
    ``gradient_jump_dilute_eps`` = eps_d > 0 the switch eps_d/(eps_d + {eps_s}) (forms.facets.
    dilute_switch; with ``gradient_jump_dilute_of`` = min the smaller eps_s of the two cells). Its
    ``facet_stress`` gamma chi h {eps_s rho_s}|u_s.n| J(u_s) (Pa) is what fem_tfm.shares weighs
    against the physical viscous stress on the same facets. No work in the Theta_t balance: the
    kinetic energy it removes is O(h^2) where u_s is smooth (docs/numerics.md)."""
    if not disc.gradient_jump:
        return []
    gamma, eps_d = float(disc.gradient_jump), float(disc.gradient_jump_dilute_eps)
    normal, smaller = disc.gradient_jump_component == "normal", disc.gradient_jump_dilute_of == "min"

    def weight(c):
        w = gamma * abs(_flux_n(c.fc["eps_s"] * c.closures.particles.rho_s, c.f["u_s"], c.family.n))
        if not eps_d:
            return w
        e = c.fc["eps_s"]
        return w * fa.dilute_switch(ufl.min_value(e("+"), e("-")) if smaller else ufl.avg(e), eps_d)

    def n(c):
        return c.family.n if normal else None

    def facet_stress(c):
        return weight(c) * c.family.h_interior * fa.gradient_jump_tensor(c.f["u_s"], n(c))

    return [Term("gradient_jump.u_s", "u_s", "stabilisation", ("eps_s", "u_s"), coefficients=_CF,
                 form=lambda c: fa.gradient_jump(weight(c), c.f["u_s"], c.v["u_s"], c.family.h_interior,
                                                 c.family.dS, n(c)),
                 facet_stress=facet_stress)]


def _momentum(c, phase, u, v, eps, rho):
    fam = c.family
    stress, viscous, mu = phase(c)
    F = (fa.interior_penalty(stress, viscous(v), mu, u, v, fam.n, fam.h_interior, fam.alpha_velocity, fam.dS)
         + fa.upwind_advection(_flux_n(eps * rho, u, fam.n), u, v, fam.dS))
    if "p" in c.f:
        F += fa.pressure_jump(c.f["eps_s"] if phase is _solids else 1 - c.f["eps_s"], c.f["p"], v, fam.n, fam.dS)
    return F


def _mixture(c):
    """The mixture's facet volume flux: the solids' as their continuity equation has it (upwind
    eps_s, so the gas volume is conserved cell by cell), the gas's with the central {eps_g} of the
    gas pressure jump (fa.pressure_jump): the gas part of the saddle point is then symmetric (an
    upwind eps_g there left a spurious pressure mode with DG1 pressures)."""
    f, fam = c.f, c.family
    ug, us = (ufl.dot(f[k]("+"), fam.n("+")) for k in ("u_g", "u_s"))
    flux_n = ufl.avg(1 - f["eps_s"]) * ug + fa.upwind(f["eps_s"], us) * us
    return fa.volume_flux_jump(flux_n, c.v["p"], fam.dS)


def _energy(c, which):
    f, fam = c.f, c.family
    co = c.closures.solids(c.fc)
    kappa = co.kappa_t if which == "theta_t" else co.kappa_r
    w = c.v[which]
    F = (fa.interior_penalty_scalar(kappa, f[which], w, fam.n, fam.h_interior, fam.alpha_scalar, fam.dS)
         + fa.upwind_advection(_flux_n(1.5 * c.fc["eps_s"] * c.closures.particles.rho_s, f["u_s"], fam.n),
                               f[which], w, fam.dS))
    if which == "theta_t":
        _, viscous, mu = _solids(c)
        F += fa.interior_penalty_work(viscous(f["u_s"]), mu, f["u_s"], w, fam.n, fam.h_interior,
                                      fam.alpha_velocity, fam.dS)
    return F


def viscous_facets(c, mu):
    """The SIP facet terms of an (artificial) solids stress mu grad(u_s) with a discontinuous u_s."""
    fam, u, v = c.family, c.f["u_s"], c.v["u_s"]
    return fa.interior_penalty(mu * ufl.grad(u), mu * ufl.grad(v), mu, u, v, fam.n, fam.h_interior,
                               fam.alpha_velocity, fam.dS)


def viscous_facets_work(c, mu):
    """viscous_facets' work at v = u_s, a Theta_t source."""
    fam, u = c.family, c.f["u_s"]
    return fa.interior_penalty_work(mu * ufl.grad(u), mu, u, c.v["theta_t"], fam.n, fam.h_interior,
                                    fam.alpha_velocity, fam.dS)


def facet_terms(names):
    """The ``<law>.facets`` terms of the fields ``names``."""
    solids = ("eps_s", "u_s", "theta_t")
    out = [Term("solids_momentum.facets", "u_s", "physical", solids, coefficients=_CF,
                form=lambda c: _momentum(c, _solids, c.f["u_s"], c.v["u_s"], c.fc["eps_s"], c.closures.particles.rho_s))]
    for which in [k for k in ("theta_t", "theta_r") if k in names]:
        out.append(Term(f"energy.{which}.facets", which, "physical", solids + (which,), coefficients=_CF,
                        form=lambda c, which=which: _energy(c, which)))
    if "u_g" in names:
        gas = ("eps_s", "u_s", "u_g", "p")
        out += [Term("gas_momentum.facets", "u_g", "physical", gas, coefficients=_CF,
                     form=lambda c: _momentum(c, _gas, c.f["u_g"], c.v["u_g"], 1 - c.fc["eps_s"], c.closures.rho_g)),
                Term("mixture_volume.facets", "p", "physical", gas, coefficients=("family",), form=_mixture)]
    return out


def tangential_condition(c, field, value, ds):
    """Nitsche's weak ``field`` (u_s or u_g) = value (a UFL vector) on the boundary measure ds."""
    fam, u, v = c.family, c.f[field], c.v[field]
    stress, viscous, mu = (_solids if field == "u_s" else _gas)(c)
    return fa.nitsche_velocity(stress, viscous(v), mu, u, v, value, fam.n, fam.h_boundary, fam.alpha_velocity, ds)


def tangential_condition_work(c, value, ds):
    """The shear heating of the solids' tangential_condition, in the Theta_t balance."""
    fam, u = c.family, c.f["u_s"]
    _, viscous, mu = _solids(c)
    return fa.nitsche_work(viscous(u), mu, u, value, c.v["theta_t"], fam.n, fam.h_boundary, fam.alpha_velocity, ds)


def outlet_pressure(c, field, p_out, ds):
    """The weak p = p_out in the ``field`` momentum's pressure gradient (eps of that phase)."""
    eps = c.f["eps_s"] if field == "u_s" else 1 - c.f["eps_s"]
    return fa.pressure_boundary(eps, c.f["p"], p_out, c.v[field], c.family.n, ds)


def weak_condition_terms(case, tagged, names):
    """Nitsche terms of the tangential velocity where velocity_conditions give a velocity (with the
    solids' shear heating in the Theta_t balance), and the outlet pressure in both momenta."""
    out = []
    for cond in velocity_conditions(case, tagged, "u_g" in names, axis=False):
        if cond.kind != "velocity":
            continue
        name, value = f"condition.{cond.boundary}.{cond.field}", ufl.as_vector(cond.value)
        needs = ("eps_s", "u_s", "theta_t") + (("u_g",) if cond.field == "u_g" else ())
        out.append(Term(f"{name}.tangential", cond.field, "boundary", needs, coefficients=_CF,
                        form=lambda c, cond=cond, value=value: tangential_condition(c, cond.field, value,
                                                                                    c.family.ds(cond.tag))))
        if cond.field == "u_s" and "theta_t" in names:
            out.append(Term(f"{name}.work", "theta_t", "boundary", needs, coefficients=_CF,
                            form=lambda c, cond=cond, value=value: tangential_condition_work(c, value,
                                                                                            c.family.ds(cond.tag))))
    if "p" in names:
        tag = tagged.facet_tag(case.outlet.boundary, key="outlet.boundary")
        p_out = float(case.outlet.pressure)
        gas = ("eps_s", "u_s", "u_g", "p")
        out += [Term(f"outlet.pressure.{k}", k, "boundary", gas, coefficients=("family",),
                     form=lambda c, k=k: outlet_pressure(c, k, p_out, c.family.ds(tag))) for k in ("u_s", "u_g")]
    return out
