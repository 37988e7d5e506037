"""Method of manufactured solutions for the balance laws of fem-tfm, with measured L2 rates.

Each study picks smooth exact fields on the unit square, derives the source terms by applying the
strong form of the equation to them (UFL differentiates the closures symbolically), solves the
discrete weak form — the same ``forms/`` terms and ``fem_tfm`` closures a run uses — with SNES on
a sequence of meshes, and reports the L2 errors and observed rates. Wall studies impose the
nonlinear wall heat flux of a wall model on the bottom boundary y = 0 (a natural, Robin-type term),
with the data g = kappa grad(Theta_ex).n - Q(Theta_ex) that makes the exact fields satisfy it.

``run_studies(names, comm)`` returns the records of ``fem-tfm mms --json``.
"""
import math
from dataclasses import dataclass, field

import numpy as np
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from forms import continuity, gas_momentum as gm, granular_energy as ge, solids_momentum as sm
from forms.solids_momentum import solids_stress
from forms.walls import tangential, wall_heat_flux_term, wall_shear_stress_term

from ..closures import kinetic_theory as kt
from ..closures.radial_distribution import g0_ma_ahmadi
from ..walls import get_model
from ..solvers import blocked_problem, solve

MESHES = (8, 16, 32)
QUADRATURE = 6
WALL = 1


@dataclass
class Study:
    name: str
    field: str
    degree: int
    expected_rate: float
    norm: str = "L2"
    h: list = field(default_factory=list)
    error: list = field(default_factory=list)

    @property
    def rates(self):
        h, e = np.array(self.h), np.array(self.error)
        return [float(r) for r in np.log(e[1:] / e[:-1]) / np.log(h[1:] / h[:-1])]

    def record(self):
        return {"name": self.name, "field": self.field, "norm": self.norm, "degree": self.degree,
                "expected_rate": self.expected_rate, "h": self.h, "error": self.error, "rates": self.rates}


def _unit_square(comm, n):
    # crossed diagonals: on "right"-diagonal meshes the P2/P1 gas velocity superconverges (3.2-3.3
    # on 8-64 cells), which hides the asymptotic rate; crossed meshes give 3.02, 3.01
    domain = mesh.create_unit_square(comm, n, n, cell_type=mesh.CellType.triangle,
                                     diagonal=mesh.DiagonalType.crossed, ghost_mode=mesh.GhostMode.shared_facet)
    fdim = domain.topology.dim - 1
    domain.topology.create_connectivity(fdim, fdim + 1)
    bottom = mesh.locate_entities_boundary(domain, fdim, lambda x: np.isclose(x[1], 0.0))
    tags = mesh.meshtags(domain, fdim, bottom, np.full(len(bottom), WALL, dtype=np.int32))
    # every other boundary facet (a marker "y != 0" would drop the side facets at the corners)
    others = np.setdiff1d(mesh.exterior_facet_indices(domain.topology), bottom)
    return domain, tags, others


def _l2_error(uh, exact, comm):
    dx = ufl.dx(domain=uh.function_space.mesh, metadata={"quadrature_degree": QUADRATURE + 2})
    local = fem.assemble_scalar(fem.form((uh - exact) ** 2 * dx))
    return math.sqrt(comm.allreduce(local, op=MPI.SUM))


def _dirichlet(V, exact, facets):
    g = fem.Function(V)
    g.interpolate(fem.Expression(exact, V.element.interpolation_points))
    dofs = fem.locate_dofs_topological(V, V.mesh.topology.dim - 1, facets)
    return fem.dirichletbc(g, dofs)


# --- granular energy ----------------------------------------------------------------------------

PARTICLES = kt.ParticleProperties(d=0.05, rho_s=1.0, e_p=0.9, beta_p=0.3)
WALL_PARAMS = dict(mu=0.3, e=0.9, beta=0.3)


def _energy_fields(x):
    """Exact eps_s, u_s (tangential at y = 0), Theta_t, Theta_r of the energy studies."""
    pi = math.pi
    eps = 0.3 + 0.1 * ufl.sin(pi * x[0]) * ufl.sin(pi * x[1])
    u = ufl.as_vector([0.5 + 0.3 * x[1] + 0.2 * ufl.sin(pi * x[0]), 0.2 * x[1] * ufl.sin(pi * x[0])])
    theta_t = 1.0 + 0.4 * ufl.cos(pi * x[0]) * ufl.exp(-x[1])
    theta_r = 0.3 + 0.1 * ufl.sin(pi * (x[0] + x[1]))
    return eps, u, theta_t, theta_r


def _energy_balance(which, eps, u, theta_t, theta_r, w, dx):
    """Interior terms of the ``which`` energy balance (physics.md §1) with the rough-sphere closures,
    tested with w, and its conductivity."""
    args = (PARTICLES, eps, g0_ma_ahmadi(eps), theta_t, theta_r)
    eps_rho = eps * PARTICLES.rho_s
    if which == "theta_t":
        kappa = kt.conductivity_translational(*args)
        stress = solids_stress(kt.solids_pressure(*args), kt.shear_viscosity(*args),
                               kt.rotational_viscosity(*args), kt.bulk_viscosity(*args), u)
        F = (ge.convection(eps_rho, u, theta_t, w, dx) + ge.conduction(kappa, theta_t, w, dx)
             + ge.stress_work(stress, u, w, dx) + ge.sink(kt.dissipation_translational(*args), w, dx))
    else:
        kappa = kt.conductivity_rotational(*args)
        F = (ge.convection(eps_rho, u, theta_r, w, dx) + ge.conduction(kappa, theta_r, w, dx)
             + ge.sink(kt.dissipation_rotational(*args), w, dx))
    return F, kappa


def _strong_source(F_exact, weak_term, strong_term):
    """The source that makes the exact fields solve the interior equation: their weak residual with
    its integrated-by-parts term replaced by the strong form (so no boundary term remains)."""
    return F_exact - weak_term + strong_term


def energy_study(comm, unknown, wall_model, n, data_model=None):
    """Solve the energy balance(s) for ``unknown`` in {"theta_t", "theta_r", "both"} on an n x n mesh
    with the wall model's heat fluxes at y = 0; return {field: L2 error}. The boundary data are made
    with ``data_model`` (default: the same model); another model gives a negative control."""
    domain, tags, others = _unit_square(comm, n)
    x = ufl.SpatialCoordinate(domain)
    eps, u, th_t_ex, th_r_ex = _energy_fields(x)
    exact = {"theta_t": th_t_ex, "theta_r": th_r_ex}
    dx = ufl.dx(domain=domain, metadata={"quadrature_degree": QUADRATURE})
    ds = ufl.Measure("ds", domain=domain, subdomain_data=tags, metadata={"quadrature_degree": QUADRATURE})
    n_out = ufl.FacetNormal(domain)
    names = ["theta_t", "theta_r"] if unknown == "both" else [unknown]
    # one space per field: blocked problems match Dirichlet conditions to blocks by space
    fields = {k: fem.Function(fem.functionspace(domain, ("Lagrange", 1)), name=k) for k in names}
    for f in fields.values():
        f.x.array[:] = 0.6
    state = {k: fields.get(k, exact[k]) for k in exact}
    spaces = [f.function_space for f in fields.values()]
    tests = ufl.TestFunctions(ufl.MixedFunctionSpace(*spaces)) if len(names) > 1 else [ufl.TestFunction(spaces[0])]
    model = get_model(wall_model, **WALL_PARAMS)
    g0 = g0_ma_ahmadi(eps)
    flux = model.fluxes(ufl.dot(u, u), eps, g0, PARTICLES.rho_s, state["theta_t"], state["theta_r"])
    flux_ex = get_model(data_model or wall_model, **WALL_PARAMS).fluxes(ufl.dot(u, u), eps, g0, PARTICLES.rho_s,
                                                                         th_t_ex, th_r_ex)
    F = 0
    for k, w in zip(names, tests):
        F_h, _ = _energy_balance(k, eps, u, state["theta_t"], state["theta_r"], w, dx)
        F_ex, kappa_ex = _energy_balance(k, eps, u, th_t_ex, th_r_ex, w, dx)
        q, q_ex = (flux.heat_flux_t, flux_ex.heat_flux_t) if k == "theta_t" else (flux.heat_flux_r, flux_ex.heat_flux_r)
        data = ufl.dot(kappa_ex * ufl.grad(exact[k]), n_out) - q_ex
        source = _strong_source(F_ex, ge.conduction(kappa_ex, exact[k], w, dx),
                                -ufl.div(kappa_ex * ufl.grad(exact[k])) * w * dx)
        F += F_h - source + wall_heat_flux_term(q + data, w, ds(WALL))
    bcs = [_dirichlet(fields[k].function_space, exact[k], others) for k in names]
    solve(blocked_problem(F, list(fields.values()), bcs, name="mms_energy"))
    return {k: _l2_error(fields[k], exact[k], comm) for k in names}


# --- momentum -----------------------------------------------------------------------------------

GAS = dict(rho_g=1.2, mu_g=0.05)   # a viscous "gas" keeps the MMS Reynolds number O(1)
GRAVITY = ufl.as_vector([0.0, -1.0])


def _flow_fields(x):
    """Exact gas velocity and pressure of the momentum studies (u_g.n = 0 is not needed)."""
    pi = math.pi
    u_g = ufl.as_vector([1.0 + 0.3 * ufl.sin(pi * x[1]) * ufl.cos(pi * x[0]), 0.5 + 0.2 * ufl.cos(pi * x[0] * x[1])])
    p = 2.0 + ufl.cos(pi * x[0]) * (1.0 - x[1]) + 0.5 * x[1] ** 2
    return u_g, p


def _solids_momentum_terms(eps, u_s, theta_t, theta_r, u_g, p, v, dx):
    """Interior solids-momentum residual and its solids stress (physics.md §1, rough spheres)."""
    args = (PARTICLES, eps, g0_ma_ahmadi(eps), theta_t, theta_r)
    eps_rho = eps * PARTICLES.rho_s
    stress = solids_stress(kt.solids_pressure(*args), kt.shear_viscosity(*args), kt.rotational_viscosity(*args),
                           kt.bulk_viscosity(*args), u_s)
    beta = 5.0 * eps  # a smooth stand-in for beta_A: the drag closures are tested on their own
    F = (sm.convection(eps_rho, u_s, v, dx) + sm.stress_divergence(stress, v, dx)
         + sm.gas_pressure_gradient(eps, p, v, dx) + sm.drag(beta, u_s, u_g, v, dx)
         + sm.body_force(eps_rho, GRAVITY, v, dx))
    return F, stress


def solids_momentum_study(comm, wall_model, n, data_model=None):
    """Solids velocity (P2) with given eps_s, Theta_t, Theta_r, u_g, p; the wall model's traction
    -c u_t at y = 0 with u_s.n = 0 imposed strongly there. Returns {"u_s": L2 error}. The boundary
    data are made with ``data_model`` (default: the same model); another gives a negative control."""
    domain, tags, others = _unit_square(comm, n)
    x = ufl.SpatialCoordinate(domain)
    eps, u_ex, th_t, th_r = _energy_fields(x)
    u_g, p = _flow_fields(x)
    dx = ufl.dx(domain=domain, metadata={"quadrature_degree": QUADRATURE})
    ds = ufl.Measure("ds", domain=domain, subdomain_data=tags, metadata={"quadrature_degree": QUADRATURE})
    nrm = ufl.FacetNormal(domain)
    V = fem.functionspace(domain, ("Lagrange", 2, (2,)))
    u = fem.Function(V, name="u_s")
    v = ufl.TestFunction(V)
    F_h, _ = _solids_momentum_terms(eps, u, th_t, th_r, u_g, p, v, dx)
    F_ex, stress_ex = _solids_momentum_terms(eps, u_ex, th_t, th_r, u_g, p, v, dx)
    source = _strong_source(F_ex, sm.stress_divergence(stress_ex, v, dx), -ufl.dot(ufl.div(stress_ex), v) * dx)
    model = get_model(wall_model, **WALL_PARAMS)
    g0 = g0_ma_ahmadi(eps)
    c_h = model.fluxes(ufl.dot(u, u), eps, g0, PARTICLES.rho_s, th_t, th_r).shear_coefficient
    c_ex = get_model(data_model or wall_model, **WALL_PARAMS).fluxes(ufl.dot(u_ex, u_ex), eps, g0, PARTICLES.rho_s,
                                                                       th_t, th_r).shear_coefficient
    traction_ex = tangential(stress_ex * nrm, nrm) + c_ex * tangential(u_ex, nrm)  # data: stress.n = -c u_t + data
    F = F_h - source + wall_shear_stress_term(c_h, u, v, nrm, ds(WALL)) - ufl.dot(traction_ex, v) * ds(WALL)
    fdim = domain.topology.dim - 1
    wall = tags.find(WALL)
    bcs = [_dirichlet(V, u_ex, others),
           fem.dirichletbc(0.0, fem.locate_dofs_topological(V.sub(1), fdim, wall), V.sub(1))]
    solve(blocked_problem(F, [u], bcs, name="mms_solids"))
    return {"u_s": _l2_error(u, u_ex, comm)}


def _gas_terms(eps_g, eps_s, u, p, u_s, v, dx):
    mu_g, rho_g = GAS["mu_g"], GAS["rho_g"]
    stress = gm.gas_stress(eps_g, mu_g, u)
    F = (sm.convection(eps_g * rho_g, u, v, dx) + sm.stress_divergence(stress, v, dx)
         + sm.gas_pressure_gradient(eps_g, p, v, dx) + sm.drag(5.0 * eps_s, u, u_s, v, dx)
         + sm.body_force(eps_g * rho_g, GRAVITY, v, dx))
    return F, stress


def gas_flow_study(comm, n):
    """Gas velocity (P2) and pressure (P1) with given eps_s, u_s: gas momentum and the mixture volume
    constraint div(eps_g u_g + eps_s u_s) = 0 (plus its manufactured source); p fixed on the top
    (an outlet, natural traction there), u_g given elsewhere. Returns {"u_g", "p"} L2 errors."""
    domain, _, _ = _unit_square(comm, n)
    fdim = domain.topology.dim - 1
    top = mesh.locate_entities_boundary(domain, fdim, lambda x: np.isclose(x[1], 1.0))
    rest = np.setdiff1d(mesh.exterior_facet_indices(domain.topology), top)
    facets = np.concatenate([top, rest])
    order = np.argsort(facets)
    marks = np.concatenate([np.full(len(top), 2), np.full(len(rest), 3)]).astype(np.int32)
    tags = mesh.meshtags(domain, fdim, facets[order], marks[order])
    x = ufl.SpatialCoordinate(domain)
    eps_s, u_s, _, _ = _energy_fields(x)
    eps_g = 1 - eps_s
    u_ex, p_ex = _flow_fields(x)
    dx = ufl.dx(domain=domain, metadata={"quadrature_degree": QUADRATURE})
    ds = ufl.Measure("ds", domain=domain, subdomain_data=tags, metadata={"quadrature_degree": QUADRATURE})
    nrm = ufl.FacetNormal(domain)
    V = fem.functionspace(domain, ("Lagrange", 2, (2,)))
    Q = fem.functionspace(domain, ("Lagrange", 1))
    u, p = fem.Function(V, name="u_g"), fem.Function(Q, name="p")
    v, q = ufl.TestFunctions(ufl.MixedFunctionSpace(V, Q))
    F_h, _ = _gas_terms(eps_g, eps_s, u, p, u_s, v, dx)
    F_ex, stress_ex = _gas_terms(eps_g, eps_s, u_ex, p_ex, u_s, v, dx)
    source = _strong_source(F_ex, sm.stress_divergence(stress_ex, v, dx), -ufl.dot(ufl.div(stress_ex), v) * dx)
    # weak mixture volume constraint; its boundary flux is known where u_g is given (tag 3) and
    # q = 0 where p is (the outlet, tag 2); the manufactured source is div of the exact flux
    flux_ex = eps_g * u_ex + eps_s * u_s
    F = (F_h - source - ufl.dot(stress_ex * nrm, v) * ds(2)
         + gm.mixture_volume(eps_g, u, eps_s, u_s, q, dx) + ufl.dot(flux_ex, nrm) * q * ds(3)
         - ufl.div(flux_ex) * q * dx)
    bcs = [_dirichlet(V, u_ex, rest), _dirichlet(Q, p_ex, top)]
    solve(blocked_problem(F, [u, p], bcs, name="mms_gas"))
    return {"u_g": _l2_error(u, u_ex, comm), "p": _l2_error(p, p_ex, comm)}


# --- solids continuity --------------------------------------------------------------------------

def continuity_study(comm, n):
    """Steady solids-volume transport div(eps u) = f by DG0 with upwind fluxes; inflow data on the
    boundary where u.n < 0. Returns {"eps_s": L2 error}."""
    domain, _, _ = _unit_square(comm, n)
    x = ufl.SpatialCoordinate(domain)
    u = ufl.as_vector([1.0 + 0.25 * x[1], 0.5 + 0.25 * ufl.sin(math.pi * x[0])])
    exact = 0.3 + 0.2 * ufl.sin(math.pi * x[0]) * ufl.cos(0.5 * math.pi * x[1])
    V = fem.functionspace(domain, ("DG", 0))
    eps = fem.Function(V, name="eps_s")
    r = ufl.TestFunction(V)
    md = {"quadrature_degree": QUADRATURE}
    dx, dS, ds = (ufl.Measure(m, domain=domain, metadata=md) for m in ("dx", "dS", "ds"))
    source = ufl.div(exact * u) * r * dx
    F = continuity.upwind_flux(eps, u, r, ufl.FacetNormal(domain), dS, ds, inflow_value=exact) - source
    solve(blocked_problem(F, [eps], name="mms_continuity"))
    return {"eps_s": _l2_error(eps, exact, comm)}


# --- registry -----------------------------------------------------------------------------------

# name: (run(comm, n) -> {field: error}, [(field, degree, expected L2 rate), ...][, meshes])
STUDIES = {
    "solids_continuity_upwind": (continuity_study, [("eps_s", 0, 1.0)]),
    "solids_momentum_wall_yang2017":
        (lambda comm, n: solids_momentum_study(comm, "yang2017", n), [("u_s", 2, 3.0)]),
    "solids_momentum_wall_johnson_jackson":
        (lambda comm, n: solids_momentum_study(comm, "johnson_jackson", n), [("u_s", 2, 3.0)]),
    "gas_momentum_mixture_volume": (gas_flow_study, [("u_g", 2, 3.0), ("p", 1, 2.0)]),
    "granular_energy_translational_wall_yang2017":
        (lambda comm, n: energy_study(comm, "theta_t", "yang2017", n), [("theta_t", 1, 2.0)]),
    "granular_energy_rotational_wall_yang2017":
        (lambda comm, n: energy_study(comm, "theta_r", "yang2017", n), [("theta_r", 1, 2.0)]),
    "granular_energy_coupled_wall_yang2017_smooth":
        (lambda comm, n: energy_study(comm, "both", "yang2017_smooth", n), [("theta_t", 1, 2.0), ("theta_r", 1, 2.0)]),
}


def run_studies(names=None, comm=MPI.COMM_WORLD, meshes=MESHES):
    """Run the named studies (all by default) on n x n meshes (``meshes``, unless a study fixes its
    own); return a list of records, one per study and field."""
    out = []
    for name in names or STUDIES:
        run, spec, *own_meshes = STUDIES[name]
        studies = {f: Study(name=name, field=f, degree=deg, expected_rate=rate) for f, deg, rate in spec}
        for n in (own_meshes[0] if own_meshes else meshes):
            errors = run(comm, n)
            for f, s in studies.items():
                s.h.append(1.0 / n)
                s.error.append(errors[f])
        out.extend(s.record() for s in studies.values())
    return out
