"""A steady two-field problem with the yang2017 wall terms as nonlinear ds(wall) terms, by SNES.

On the unit square, u (a tangential solids velocity, the x-component of a vector field) and Theta
(the translational granular temperature) solve
    -div(mu_s grad u) = 0,   -div(kappa grad Theta) = mu_s |grad u|^2 - gamma Theta^{3/2},
with u = U, Theta = Theta_top on the top, symmetric sides, and at the bottom wall the traction
-c(u^2, Theta) u and the flux Q_t(u^2, Theta) of a wall model. Writes JSON (norms, wall integrals,
Newton iterations) to the path in argv[1]; run serially and under mpirun to compare.
"""
import json
import sys

import fem_tfm  # noqa: F401  (dolfinx_solver before dolfinx)
import numpy as np
import ufl
from dolfinx import fem, mesh
from dolfinx.fem.petsc import NonlinearProblem
from mpi4py import MPI

from fem_tfm.walls import get_model
from forms.walls import wall_heat_flux_term, wall_shear_stress_term

MODEL = sys.argv[2] if len(sys.argv) > 2 else "yang2017"
comm = MPI.COMM_WORLD
domain = mesh.create_unit_square(comm, 16, 16, cell_type=mesh.CellType.triangle)
fdim = domain.topology.dim - 1
bottom = mesh.locate_entities_boundary(domain, fdim, lambda x: np.isclose(x[1], 0.0))
top = mesh.locate_entities_boundary(domain, fdim, lambda x: np.isclose(x[1], 1.0))
WALL, TOP = 1, 2
facets = np.concatenate([bottom, top])
tags = np.concatenate([np.full_like(bottom, WALL), np.full_like(top, TOP)])
order = np.argsort(facets)
ft = mesh.meshtags(domain, fdim, facets[order], tags[order])
# a fixed quadrature degree: UFL's estimate for the nonlinear wall closures is in the hundreds
ds = ufl.Measure("ds", domain=domain, subdomain_data=ft, metadata={"quadrature_degree": 4})

V = fem.functionspace(domain, ("Lagrange", 2, (2,)))
T = fem.functionspace(domain, ("Lagrange", 1))
u, theta = fem.Function(V, name="u_s"), fem.Function(T, name="theta_t")
u.interpolate(lambda x: np.vstack([0.5 + 0.5 * x[1], 0.0 * x[0]]))
theta.x.array[:] = 1.0
v, w = ufl.TestFunctions(ufl.MixedFunctionSpace(V, T))

model = get_model(MODEL, mu=0.4, e=0.9, beta=0.3)
n = ufl.FacetNormal(domain)
eps_s, g0, rho_s, theta_r = 0.3, 2.0, 1.0, 0.2 * theta
mu_s, kappa, gamma = 0.5 * ufl.sqrt(theta), 1.0 * ufl.sqrt(theta), 0.05
wall = model.fluxes(ufl.dot(u, u), eps_s, g0, rho_s, theta, theta_r)
F = (ufl.inner(mu_s * ufl.grad(u), ufl.grad(v)) * ufl.dx
     + ufl.inner(kappa * ufl.grad(theta), ufl.grad(w)) * ufl.dx
     - (mu_s * ufl.inner(ufl.grad(u), ufl.grad(u)) - gamma * theta * ufl.sqrt(theta)) * w * ufl.dx
     + wall_shear_stress_term(wall.shear_coefficient, u, v, n, ds(WALL))
     + wall_heat_flux_term(wall.heat_flux_t, w, ds(WALL)))

top_dofs_u = fem.locate_dofs_topological(V, fdim, top)
top_dofs_t = fem.locate_dofs_topological(T, fdim, top)
side = mesh.locate_entities_boundary(domain, fdim, lambda x: np.isclose(x[0], 0) | np.isclose(x[0], 1))
uy_dofs = fem.locate_dofs_topological(V.sub(1), fdim, np.concatenate([side, bottom]))
bcs = [fem.dirichletbc(np.array([1.0, 0.0]), top_dofs_u, V),
       fem.dirichletbc(0.0, uy_dofs, V.sub(1)),
       fem.dirichletbc(fem.Constant(domain, 1.0), top_dofs_t, T)]
opts = {"snes_type": "newtonls", "snes_linesearch_type": "bt", "snes_rtol": 1e-12, "snes_atol": 1e-13,
        "snes_max_it": 30, "ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "mumps"}
problem = NonlinearProblem(ufl.extract_blocks(F), [u, theta], bcs=bcs, kind="mpi",
                           petsc_options_prefix="wallrobin_", petsc_options=opts)
residuals = []
problem.solver.setMonitor(lambda snes, it, norm: residuals.append(float(norm)))
problem.solve()
reason = problem.solver.getConvergedReason()


def integral(expr, measure):
    return comm.allreduce(fem.assemble_scalar(fem.form(expr * measure)), op=MPI.SUM)


out = {
    "ranks": comm.size, "reason": int(reason), "iterations": int(problem.solver.getIterationNumber()),
    "residuals": residuals,
    "u_wall": integral(u[0], ds(WALL)), "theta_wall": integral(theta, ds(WALL)),
    "u_l2": integral(ufl.dot(u, u), ufl.dx), "theta_l2": integral(theta * theta, ufl.dx),
    "shear_wall": integral(wall.shear_coefficient * u[0], ds(WALL)),
    "heat_flux_wall": integral(wall.heat_flux_t, ds(WALL)),
}
if comm.rank == 0:
    with open(sys.argv[1], "w") as fh:
        json.dump(out, fh)
