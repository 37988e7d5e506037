"""Nonlinear solves with PETSc SNES: named option presets apart from the physics."""
import itertools

from dolfinx.fem.petsc import NonlinearProblem
from petsc4py import PETSc

#: Newton with a backtracking line search and a direct MUMPS solve (the default preset).
DIRECT_MUMPS = {
    "snes_type": "newtonls", "snes_linesearch_type": "bt", "snes_rtol": 1e-10, "snes_atol": 1e-12,
    "snes_max_it": 30, "ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "mumps",
}
PRESETS = {"direct_mumps": DIRECT_MUMPS}   # fieldsplit / GAMG presets: not implemented yet
_prefixes = itertools.count()


class SolveError(RuntimeError):
    """SNES did not converge; the message gives the reason code and the residual history."""


def blocked_problem(residual, fields, bcs=(), options=None, name="fem_tfm"):
    """A NonlinearProblem over separate spaces (``ufl.MixedFunctionSpace`` + ``extract_blocks``:
    3x fewer nonzeros than a mixed element, dolfinx-0.11 notes §b), one options prefix per problem."""
    import ufl

    prefix = f"{name}_{next(_prefixes)}_"  # identical on all ranks: creation order is collective
    opts = {**DIRECT_MUMPS, **(options or {})}
    if len(fields) == 1:
        return NonlinearProblem(residual, fields[0], bcs=list(bcs), petsc_options_prefix=prefix, petsc_options=opts)
    F = ufl.extract_blocks(residual)
    return NonlinearProblem(F, fields, bcs=list(bcs), kind="mpi", J=_jacobian_blocks(F, fields),
                            petsc_options_prefix=prefix, petsc_options=opts)


def _jacobian_blocks(F, fields):
    """UFL Jacobian blocks dF_i/du_j; an empty diagonal block (the pressure's, in a saddle point)
    gets an explicit zero mass term so that its diagonal exists in the sparsity pattern: Dirichlet
    rows need it (without it MUMPS sees empty rows, INFOG(1) = -10)."""
    import ufl
    from dolfinx import fem
    from ufl.algorithms import expand_derivatives

    J = []
    for i, Fi in enumerate(F):
        row = []
        for j, uj in enumerate(fields):
            du = ufl.TrialFunction(uj.function_space)
            Jij = expand_derivatives(ufl.derivative(Fi, uj, du))
            if Jij.empty():
                if i != j:
                    row.append(None)
                    continue
                mesh = uj.function_space.mesh
                Jij = fem.Constant(mesh, 0.0) * ufl.inner(du, ufl.TestFunction(uj.function_space)) * ufl.dx(domain=mesh)
            row.append(Jij)
        J.append(row)
    return J


def solve(problem):
    """Run SNES; return the iteration count and residual norms, raise SolveError on divergence."""
    history = []
    problem.solver.cancelMonitor()   # setMonitor adds one: without this they pile up, one per solve
    problem.solver.setMonitor(lambda snes, it, norm: history.append(float(norm)))
    try:
        problem.solve()
    except PETSc.Error as err:   # e.g. MUMPS on a matrix with inf/NaN: a failed step, not a crash
        raise SolveError(f"linear solver error (PETSc error {err.ierr}) after {len(history) - 1} "
                         f"Newton iterations; residuals {history}") from err
    reason = problem.solver.getConvergedReason()
    if reason <= 0:
        raise SolveError(f"SNES diverged (reason {reason}) after {len(history) - 1} iterations; "
                         f"residuals {history}")
    return problem.solver.getIterationNumber(), history
