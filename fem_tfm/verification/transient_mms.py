"""Manufactured solutions through the production residual (issue 13 item 7): all five fields of a
two-fluid case with gas (eps_s, u_s, ln Theta_t, u_g, p) unknown at once, on the unit square, for
each discretisation family and cell type, with time-dependent exact fields and sources from the
independent sympy strong forms of fem_tfm.verification.strong_forms.

What runs is what ``fem-tfm run`` assembles: a TwoFluidProblem of a case (fem_tfm.problem: the
family's spaces, ln Theta as Newton's unknown, closures_of(case) with friction on, the BDF history
of fem_tfm.time_state) whose registry terms of kind physical (interior balance laws, the family's
facet terms) and time (BDF1 on the first step, BDF2 on the second) are summed; only the boundary
terms of the case's walls and inflow are left out, and in their place the exact boundary data:

- eps_s: the upwind flux's inflow value (the context's ``eps_inflow``) where u_s.n < 0;
- u_s: given on every side (Taylor-Hood: strongly; H(div): the normal dofs strongly, the
  tangential part by the production Nitsche term with its shear heating in the Theta_t balance);
- u_g: given at y = 0, x = 0, x = 1 likewise; at the outlet y = 1 the exact viscous traction and
  (Taylor-Hood) p given strongly, (H(div)) p weakly by the production outlet-pressure term;
- Theta_t: the exact conductive flux on every side (natural, as the walls' heat flux enters);
- the mixture volume: the exact flux where the velocities are given, the discrete one at a weak
  outlet.

The exact fields are linear in t, so BDF1 and BDF2 differentiate them exactly: the measured error
is the spatial one, and a wrong time term (a factor, a density) shows as an O(1) error. eps_s lies
in (0.25, 0.45): above the lowered friction threshold eps_min = 0.2 everywhere (with Fr = 2e-3 Pa
p_f is a tenth of p_s where eps_s is largest, Schaeffer's viscosity of the kinetic one's size), and
above Gidaspow's Ergun switch at eps_s = 0.2. Schaeffer's rate floor is 0.5 1/s: with the default
0.01 1/s and a friction of this size Newton stalls (measured: Fr = 5e-4 at 16 x 16 cells), the frictional stress being
nearly independent of the strain rate's size; at the default floor only a friction too weak to
change the errors converges (a flipped p_f sign hardly moved them).
"""
import math
import os
import tempfile

import numpy as np
import sympy as sp
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from . import strong_forms as sf
from .strong_forms import T, X, Y

PARAMETERS = sf.Parameters(d=0.1, rho_s=1.0, e_p=0.9, rho_g=1.2, mu_g=0.05, gravity=(0.0, -1.0), fr=2e-3,
                           eps_min=0.2, rate_floor=0.5)
_P = PARAMETERS
#: the case, every constant the reference uses written from PARAMETERS (one source for both)
CASE = f"""
[mesh]
script = "bed2d"
[mesh.parameters]
width = 1.0
height = 1.0
cell_size = 0.1
[physics]
gravity = [{_P.gravity[0]!r}, {_P.gravity[1]!r}]
[particles]
d = {_P.d!r}
rho_s = {_P.rho_s!r}
e_p = {_P.e_p!r}
beta_p = -1.0
eps_max = {_P.eps_max!r}
[gas]
rho_g = {_P.rho_g!r}
mu_g = {_P.mu_g!r}
[closures]
drag = "gidaspow"
radial_distribution = "ma_ahmadi"
kinetic_theory = "smooth"
frictional = "johnson_jackson"
frictional_viscosity = "schaeffer"
[closures.johnson_jackson]
fr = {_P.fr!r}
n = {_P.n!r}
p = {_P.p!r}
phi = {_P.phi_deg!r}
eps_min = {_P.eps_min!r}
delta = {_P.delta!r}
rate_floor = {_P.rate_floor!r}
[walls.left_wall]
model = "no_slip"
[walls.right_wall]
model = "no_slip"
[inlet]
superficial_velocity = 0.5
[outlet]
pressure = 0.0
[initial]
eps_s = 0.3
theta_t = 1.0
[time]
scheme = "bdf2"
dt = 0.1
end_time = 0.2
adaptive = false
[stabilisation]
dilute_viscosity = 0.0
[discretisation]
granular_temperature = "log"
"""
DT, STEPS = 0.1, 2
INLET, OUTLET, LEFT, RIGHT = 1, 2, 3, 4
GROUPS = {"inlet": (1, INLET), "outlet": (1, OUTLET), "left_wall": (1, LEFT), "right_wall": (1, RIGHT)}
DATA_DEGREE = 4     # the sources' and boundary data's interpolation: O(h^5), below every design error
ERROR_DEGREE = 6    # the exact fields' in the error norms
SOURCE_QUADRATURE = 8


def exact_fields(quadratic_time=False):
    """Smooth fields, linear in t (with ``quadratic_time``: in t + t^2, which BDF1 and BDF2 do not
    differentiate exactly), not polynomial in x (no family holds them exactly)."""
    if quadratic_time:
        return {k: (sp.Matrix(v) if isinstance(v, list) else v).subs(T, T + T ** 2) for k, v in exact_fields().items()}
    pi, s = sp.pi, sp.sin
    return {
        "eps_s": 0.35 + (0.07 + 0.02 * T) * s(pi * X) * s(pi * Y) + 0.02 * sp.cos(pi * (X + 2 * Y)),
        "u_s": [0.3 + 0.5 * Y + 0.15 * s(pi * X) * (1 + T), 0.1 * sp.cos(pi * X) * Y + 0.05 * T * s(pi * Y)],
        "u_g": [0.5 + 0.2 * s(pi * Y) * sp.cos(pi * X) * (1 + 0.5 * T), 0.6 + 0.2 * sp.cos(pi * X * Y) - 0.1 * T * X],
        "p": 1.0 + sp.cos(pi * X) * (1 - Y) * (1 + 0.5 * T) + 0.5 * Y ** 2,
        "theta_t": 1.0 + 0.3 * sp.cos(2 * pi * X) * sp.exp(-Y) + 0.2 * T * Y,
    }


#: variant: (discretisation keys, cell type)
VARIANTS = {
    "taylor_hood_triangle": ({"family": "taylor_hood"}, "triangle"),
    "taylor_hood_quadrilateral": ({"family": "taylor_hood"}, "quadrilateral"),
    "hdiv_dg1_triangle": ({"family": "hdiv_dg", "degree": 1}, "triangle"),
    "hdiv_dg1_quadrilateral": ({"family": "hdiv_dg", "degree": 1}, "quadrilateral"),
    "hdiv_dg2_triangle": ({"family": "hdiv_dg", "degree": 2}, "triangle"),
    "hdiv_dg2_quadrilateral": ({"family": "hdiv_dg", "degree": 2}, "quadrilateral"),
    "hdiv_dg2_rt_quadrilateral": ({"family": "hdiv_dg", "degree": 2, "velocity_element": "RT"}, "quadrilateral"),
}


def _unit_square(comm, n, cell):
    from ..mesh import TaggedMesh

    if cell == "quadrilateral":
        domain = mesh.create_unit_square(comm, n, n, cell_type=mesh.CellType.quadrilateral,
                                         ghost_mode=mesh.GhostMode.shared_facet)
    else:   # crossed diagonals: no mesh-aligned superconvergence (fem_tfm.verification.mms)
        domain = mesh.create_unit_square(comm, n, n, diagonal=mesh.DiagonalType.crossed,
                                         ghost_mode=mesh.GhostMode.shared_facet)
    fdim = domain.topology.dim - 1
    domain.topology.create_connectivity(fdim, fdim + 1)
    facets = mesh.exterior_facet_indices(domain.topology)
    mid = mesh.compute_midpoints(domain, fdim, facets)
    marks = np.select([np.isclose(mid[:, 1], 0), np.isclose(mid[:, 1], 1), np.isclose(mid[:, 0], 0)],
                      [INLET, OUTLET, LEFT], RIGHT).astype(np.int32)
    order = np.argsort(facets)
    tags = mesh.meshtags(domain, fdim, facets[order], marks[order])
    return TaggedMesh(domain, None, tags, dict(GROUPS))


def _case(keys, scheme="bdf2", overrides=()):
    """The fixture case of a variant (its discretisation ``keys``) with further --set ``overrides``
    (e.g. a stabilisation term to verify as consistent)."""
    from ..case import load_case

    overrides = [f'discretisation.{k}="{v}"' if isinstance(v, str) else f"discretisation.{k}={v}"
                 for k, v in keys.items()] + list(overrides)
    with tempfile.TemporaryDirectory() as tmp:   # every rank its own copy of the case file
        path = os.path.join(tmp, "mms.toml")
        with open(path, "w") as fh:
            fh.write(CASE)
        return load_case(path, overrides + [f'time.scheme="{scheme}"'])


class _Data:
    """sympy expressions of (x, y, t) interpolated into a Function of a space, at a time."""

    def __init__(self, exprs, V):
        self.fn = fem.Function(V)
        self.eval = sp.lambdify((X, Y, T), list(exprs), "numpy", cse=True)

    def at(self, t):
        def values(x):
            out = self.eval(x[0], x[1], t)
            return np.array([np.broadcast_to(np.asarray(v, dtype=float), x.shape[1]) for v in out])
        self.fn.interpolate(values)
        return self.fn


def _flat(expr):
    """A sympy scalar, vector or 2x2 tensor as its list of components (row-major)."""
    return list(expr) if isinstance(expr, (list, sp.MatrixBase)) else [expr]


def _space(domain, shape, degree):
    return fem.functionspace(domain, ("DG", degree, shape))


class TransientMMS:
    """One variant on an n x n mesh: the production problem, its sources and boundary data."""

    def __init__(self, comm, n, variant, params=PARAMETERS, scheme="bdf2", quadratic_time=False, overrides=()):
        keys, cell = VARIANTS[variant]
        from ..facet_terms import outlet_pressure, tangential_condition, tangential_condition_work
        from ..problem import TwoFluidProblem

        self.comm = comm
        self.tagged = tagged = _unit_square(comm, n, cell)
        self.case = _case(keys, scheme, overrides)
        self.pb = pb = TwoFluidProblem(self.case, tagged)
        domain, fam = tagged.mesh, pb.family
        self.exact = exact_fields(quadratic_time)
        strong = sf.residuals(params, self.exact)
        self.data = {}

        def data(name, expr, shape=()):
            self.data[name] = _Data(_flat(expr), _space(domain, shape, DATA_DEGREE))
            return self.data[name].fn

        ctx, v = pb.context, pb.context.v
        ctx.eps_inflow = data("eps_s", self.exact["eps_s"])
        dxs = ufl.dx(domain=domain, metadata={"quadrature_degree": SOURCE_QUADRATURE})
        # the stabilisation terms the case switches on too (none in the fixture): a consistent one
        # must keep the rates (the sources are the unstabilised strong forms')
        F = pb.equations.residual(ctx, kinds=("physical", "time", "stabilisation"))
        F -= (data("S_eps", strong["eps_s"]) * v["eps_s"] + ufl.dot(data("S_us", strong["u_s"], (2,)), v["u_s"])
              + ufl.dot(data("S_ug", strong["u_g"], (2,)), v["u_g"]) + data("S_p", strong["p"]) * v["p"]
              + data("S_theta", strong["theta_t"]) * v["theta_t"]) * dxs
        ds, nrm = fam.ds, fam.n
        traction = ufl.dot(data("gas_stress", strong["gas_stress"], (2, 2)), nrm)
        F -= ufl.dot(traction, v["u_g"]) * ds(OUTLET)
        F -= ufl.dot(data("heat_flux", strong["heat_flux"], (2,)), nrm) * v["theta_t"] * ds
        flux = ufl.dot(data("mixture_flux", strong["mixture_flux"], (2,)), nrm)
        given = ds(INLET) + ds(LEFT) + ds(RIGHT)
        # the exact velocities at the boundary, as the essential conditions are interpolated
        self.bc_data = {k: _Data(_flat(self.exact[k]), pb.fields[k].function_space) for k in ("u_s", "u_g")}
        all_sides = np.sort(np.concatenate([tagged.facet_tags.find(t) for t in (INLET, OUTLET, LEFT, RIGHT)]))
        three = np.sort(np.concatenate([tagged.facet_tags.find(t) for t in (INLET, LEFT, RIGHT)]))
        fdim = domain.topology.dim - 1
        self.bcs = [fem.dirichletbc(self.bc_data["u_s"].fn, fem.locate_dofs_topological(
                        pb.fields["u_s"].function_space, fdim, all_sides)),
                    fem.dirichletbc(self.bc_data["u_g"].fn, fem.locate_dofs_topological(
                        pb.fields["u_g"].function_space, fdim, three))]
        if fam.discontinuous:
            u_ex = {k: data("exact_" + k, self.exact[k], (2,)) for k in ("u_s", "u_g")}
            F += (tangential_condition(ctx, "u_s", u_ex["u_s"], ds)
                  + tangential_condition_work(ctx, u_ex["u_s"], ds)
                  + tangential_condition(ctx, "u_g", u_ex["u_g"], given)
                  + outlet_pressure(ctx, "u_g", data("p", self.exact["p"]), ds(OUTLET)))
            f = pb.context.f
            F += (flux * v["p"] * given
                  + ufl.dot((1 - f["eps_s"]) * f["u_g"] + f["eps_s"] * f["u_s"], nrm) * v["p"] * ds(OUTLET))
        else:
            F += flux * v["p"] * ds
            self.bc_data["p"] = _Data([self.exact["p"]], pb.fields["p"].function_space)
            self.bcs.append(fem.dirichletbc(self.bc_data["p"].fn, fem.locate_dofs_topological(
                pb.fields["p"].function_space, fdim, tagged.facet_tags.find(OUTLET))))
        self.residual = F

    def set_time(self, t):
        for d in list(self.data.values()) + list(self.bc_data.values()):
            d.at(t)

    def initialise(self, t=0.0):
        """The unknowns (ln Theta for Theta) at the exact fields' interpolants at t, accepted."""
        pb = self.pb
        for k, u in pb.unknown_of.items():
            expr = sp.log(self.exact[k]) if u != k else self.exact[k]
            pb.unknowns[u].x.array[:] = _Data(_flat(expr), pb.unknowns[u].function_space).at(t).x.array
        pb.store()

    def run(self, steps=STEPS, dt=DT):
        """``steps`` BDF steps of dt from the exact state at t = 0; the L2 errors at the end."""
        from ..solvers import blocked_problem, solve

        self.initialise()
        problem = blocked_problem(self.residual, list(self.pb.unknowns.values()), self.bcs, name="mms_transient",
                                  options={"snes_rtol": 1e-10, "snes_atol": 1e-12, "snes_max_it": 30})
        t = 0.0
        for _ in range(steps):
            t += dt
            self.set_time(t)
            self.pb.history.begin_step(dt)
            solve(problem)
            self.pb.store(dt)
        return self.errors(t)

    def errors(self, t):
        """L2 errors of the physical fields (Theta = exp(s) as the residual sees it) at time t."""
        out = {}
        f = self.pb.context.f
        domain = self.tagged.mesh
        dx = ufl.dx(domain=domain, metadata={"quadrature_degree": ERROR_DEGREE + 4})
        for k in ("eps_s", "u_s", "u_g", "p", "theta_t"):
            shape = (2,) if k in ("u_s", "u_g") else ()
            ex = _Data(_flat(self.exact[k]), _space(domain, shape, ERROR_DEGREE)).at(t)
            e = f[k] - ex
            local = fem.assemble_scalar(fem.form(ufl.inner(e, e) * dx))
            out[k] = math.sqrt(self.comm.allreduce(local, op=MPI.SUM))
        return out


def transient_study(comm, n, variant, **kw):
    return TransientMMS(comm, n, variant, **kw).run()


#: the meshes (n x n cells) of ``fem-tfm mms`` and of the short version in tests/test_mms_transient.py
MESHES = {v: (8, 16, 32) for v in VARIANTS}
SHORT_MESHES = {v: (4, 8) for v in VARIANTS}


def own_rates(variant):
    """{field: (degree, L2 rate)} of each field in its own space: Taylor-Hood eps_s DG0 upwind 1, u
    P2 3, p and Theta P1 2; H(div)/DG of degree k: eps_s DG_{k-1} upwind k (for smooth fields), u
    k + 1 (BDM_k) or k (RT_k), p k, Theta its degree + 1 (fem_tfm.discretisation.HdivDG)."""
    keys, cell = VARIANTS[variant]
    if keys["family"] == "taylor_hood":
        return {"eps_s": (0, 1.0), "u_s": (2, 3.0), "u_g": (2, 3.0), "p": (1, 2.0), "theta_t": (1, 2.0)}
    k = keys["degree"]
    ku = k + 1.0 if keys.get("velocity_element", "BDM") == "BDM" else float(k)
    theta = k - 1 if cell == "quadrilateral" or k > 1 else 1
    return {"eps_s": (k - 1, float(k)), "u_s": (k, ku), "u_g": (k, ku), "p": (k - 1, float(k)),
            "theta_t": (theta, theta + 1.0)}


def design_rates(variant):
    """[(field, degree, design L2 rate)]: all unknown together, every field converges at the rate of
    the lowest of them (eps_s's: its error enters every balance law through the closures, the drag
    and the inertia, so it is a consistency error of that order in each), and none faster than in
    its own space."""
    own = own_rates(variant)
    low = min(r for _, r in own.values())
    return [(k, deg, min(r, low)) for k, (deg, r) in own.items()]


def temporal_orders(comm, n, variant, scheme, dts, end=0.2):
    """The observed order of ``scheme`` (bdf1, bdf2) in time, per unknown: fields in t + t^2 (not
    differentiated exactly), runs to ``end`` with each dt of ``dts`` (halving), and the log2 ratios
    of the l2 norms of the differences of successive runs' final unknowns (the spatial error, the
    same in each run, cancels)."""
    finals = []
    for dt in dts:
        m = TransientMMS(comm, n, variant, scheme=scheme, quadratic_time=True)
        m.run(steps=round(end / dt), dt=dt)
        # the owned values as numpy arrays: a PETSc vector must not outlive the run's mesh, whose
        # communicator (PETSc's inner one hangs on it) dolfinx frees with it
        finals.append({u: fn.x.petsc_vec.array.copy() for u, fn in m.pb.unknowns.items()})
    diff = [{u: math.sqrt(comm.allreduce(float(np.sum((a[u] - b[u]) ** 2)))) for u in a}
            for a, b in zip(finals, finals[1:])]
    return {u: [math.log2(d[u] / e[u]) for d, e in zip(diff, diff[1:])] for u in finals[0]}
