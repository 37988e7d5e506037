"""Nonlinear solves with PETSc SNES: named option presets apart from the physics."""
import itertools

from dolfinx.fem.petsc import NonlinearProblem

#: Newton with a backtracking line search and a direct MUMPS solve (the default preset).
DIRECT_MUMPS = {
    "snes_type": "newtonls", "snes_linesearch_type": "bt", "snes_rtol": 1e-10, "snes_atol": 1e-12,
    "snes_max_it": 30, "ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "mumps",
}
PRESETS = {"direct_mumps": DIRECT_MUMPS}
_prefixes = itertools.count()


class SolveError(RuntimeError):
    """SNES did not converge; the message gives the reason code and the residual history."""


def blocked_problem(residual, fields, bcs=(), options=None, name="fem_tfm"):
    """A NonlinearProblem over separate spaces (``ufl.MixedFunctionSpace`` + ``extract_blocks``:
    3x fewer nonzeros than a mixed element, dolfinx-0.11 notes §b), one options prefix per problem."""
    import ufl

    prefix = f"{name}_{next(_prefixes)}_"  # identical on all ranks: creation order is collective
    blocked = len(fields) > 1
    return NonlinearProblem(ufl.extract_blocks(residual) if blocked else residual,
                            fields if blocked else fields[0], bcs=list(bcs), kind="mpi" if blocked else None,
                            petsc_options_prefix=prefix, petsc_options={**DIRECT_MUMPS, **(options or {})})


def solve(problem):
    """Run SNES; return the iteration count and residual norms, raise SolveError on divergence."""
    history = []
    problem.solver.setMonitor(lambda snes, it, norm: history.append(float(norm)))
    problem.solve()
    reason = problem.solver.getConvergedReason()
    if reason <= 0:
        raise SolveError(f"SNES diverged (reason {reason}) after {len(history) - 1} iterations; "
                         f"residuals {history}")
    return problem.solver.getIterationNumber(), history
