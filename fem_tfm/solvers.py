"""Nonlinear solves with PETSc SNES: named option presets apart from the physics."""
import itertools

from dolfinx.fem.petsc import NonlinearProblem
from petsc4py import PETSc

#: Newton with a backtracking line search and a direct MUMPS solve (the default preset).
DIRECT_MUMPS = {
    "snes_type": "newtonls", "snes_linesearch_type": "bt", "snes_rtol": 1e-10, "snes_atol": 1e-12,
    "snes_max_it": 30, "ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "mumps",
    # MUMPS's workspace estimate is too small for the delayed pivots of a saddle point with a zero
    # pressure block (H(div)/DG1: the factorisation then returned inf without an error)
    "mat_mumps_icntl_14": 100,
}
_NEWTON = {k: v for k, v in DIRECT_MUMPS.items() if k.startswith("snes_")}
#: Newton-Krylov: GMRES preconditioned by algebraic multigrid on the whole system. For systems
#: without a saddle point (dry granular flows: no gas pressure); memory grows linearly.
GAMG = {**_NEWTON, "ksp_type": "gmres", "ksp_gmres_restart": 200, "ksp_rtol": 1e-9, "ksp_max_it": 1000,
        "pc_type": "gamg", "pc_gamg_agg_nsmooths": 1, "mg_levels_ksp_type": "richardson",
        "mg_levels_pc_type": "sor"}
#: Newton-Krylov: FGMRES preconditioned by a multiplicative (block Gauss-Seidel) field split, one
#: LU (MUMPS) per split (the splits are the problem's: eps_s, u_s, the temperatures, the gas
#: velocity with its pressure), i.e. several small factorisations instead of one large one.
FIELDSPLIT = {**_NEWTON, "ksp_type": "fgmres", "ksp_gmres_restart": 200, "ksp_rtol": 1e-9, "ksp_max_it": 1000,
              "pc_type": "fieldsplit", "pc_fieldsplit_type": "multiplicative",
              "fieldsplit_ksp_type": "preonly", "fieldsplit_pc_type": "lu",
              "fieldsplit_pc_factor_mat_solver_type": "mumps"}
#: Newton-Krylov for beds (gas with its pressure): FGMRES preconditioned by a Schur-complement field
#: split on the gas pressure (splits "flow": every other unknown, "p"; fem_tfm.strategies.SPLIT_GROUPS),
#: lower factorisation [A 0; C S]. The flow block A (eps_s, velocities, temperatures with their drag
#: and convection couplings) by block-Jacobi ILU(0): a step's mass matrix dominates it. The Schur
#: complement S = -C A^-1 B preconditioned by "selfp", S_p = -C diag(A)^-1 B, which PETSc forms
#: from the Jacobian itself: with BDM_1/DG0 a two-point-flux Laplacian on the cells (symmetric
#: positive definite), under one V-cycle of GAMG with SOR smoothing on S_p at every level
#: (``pc_use_amat false``: by default the finest level would smooth with the matrix-free S, one
#: ILU solve of A per product, and GAMG's Chebyshev smoother diverges on it); GAMG drops the weak
#: couplings (threshold 0.02) of S_p, whose coefficients vary 100-fold between the emulsion and the
#: freeboard: a V-cycle then does as well as an LU of S_p. Every piece costs O(cells) per
#: application; ksp_rtol 1e-4 of the true (right-preconditioned) residual is enough for Newton's own
#: tolerance. The preconditioner is rebuilt every second Newton iteration, counted across steps
#: (its set-up is a fifth of the linear solve; the Krylov iterations stay the same). Measured:
#: docs/numerics.md, "Linear solvers"; benchmarks/solver_scaling.py.
NEWTON_KRYLOV = {**_NEWTON, "snes_lag_preconditioner": 2, "snes_lag_preconditioner_persists": True,
                 "ksp_type": "fgmres", "ksp_gmres_restart": 100, "ksp_rtol": 1e-4, "ksp_max_it": 500,
                 "pc_type": "fieldsplit", "pc_fieldsplit_type": "schur", "pc_fieldsplit_schur_fact_type": "lower",
                 "pc_fieldsplit_schur_precondition": "selfp",
                 "fieldsplit_flow_ksp_type": "preonly", "fieldsplit_flow_pc_type": "bjacobi",
                 "fieldsplit_flow_sub_pc_type": "ilu",
                 "fieldsplit_p_ksp_type": "preonly", "fieldsplit_p_pc_type": "gamg", "fieldsplit_p_pc_use_amat": False,
                 "fieldsplit_p_pc_gamg_threshold": 0.02,
                 "fieldsplit_p_mg_levels_ksp_type": "richardson", "fieldsplit_p_mg_levels_pc_type": "sor"}
PRESETS = {"direct_mumps": DIRECT_MUMPS, "gamg": GAMG, "fieldsplit": FIELDSPLIT, "newton_krylov": NEWTON_KRYLOV}
_prefixes = itertools.count()


class SolveError(RuntimeError):
    """SNES did not converge; the message gives the reason code and the residual history,
    ``iterations`` the Newton iterations it took (None if unknown)."""

    def __init__(self, message, iterations=None):
        super().__init__(message)
        self.iterations = iterations


class _NonlinearProblem(NonlinearProblem):
    """dolfinx's NonlinearProblem without its ``__del__``, which destroys the SNES, the matrices and
    the vectors there and then. Those are collective calls (MUMPS's destroy duplicates a
    communicator), and Python's cycle collector makes them at a moment of each rank's own: on 2 ranks
    one rank waited in SNESDestroy while the other had reached the end of the program. petsc4py's
    own deallocation of a parallel object only hands it to PETSc's garbage, which
    ``PETSc.garbage_cleanup(comm)`` empties collectively (fem_tfm.run, and PetscFinalize)."""

    def __del__(self):
        pass


def blocked_problem(residual, fields, bcs=(), options=None, name="fem_tfm", preset="direct_mumps", splits=None,
                    lower_bounds=None):
    """A NonlinearProblem over separate spaces (``ufl.MixedFunctionSpace`` + ``extract_blocks``:
    3x fewer nonzeros than a mixed element, dolfinx-0.11 notes §b), one options prefix per problem.
    PETSc options: the ``preset``'s (PRESETS), then ``options``. ``splits``: [(name, [field
    indices])] for a fieldsplit preconditioner (default: one split per field). ``lower_bounds``:
    {field index: value}; with any, Newton is the semismooth variational-inequality Newton
    ``vinewtonssls`` (unless the options name another ``vinewton*``), whose solution respects the
    bounds to its tolerance. The reduced-space ``vinewtonrsls`` takes fewer steps on the bed but
    stalls on the steady shear flow and fails with a fieldsplit preconditioner on 2 ranks
    (docs/numerics.md)."""
    import ufl

    prefix = f"{name}_{next(_prefixes)}_"  # identical on all ranks: creation order is collective
    opts = {**PRESETS[preset], **(options or {})}
    if lower_bounds and not str(opts.get("snes_type")).startswith("vinewton"):   # unless chosen in options
        opts["snes_type"] = "vinewtonssls"
    if len(fields) == 1:
        problem = _NonlinearProblem(residual, fields[0], bcs=list(bcs), petsc_options_prefix=prefix, petsc_options=opts)
    else:
        F = ufl.extract_blocks(residual)
        problem = _NonlinearProblem(F, fields, bcs=list(bcs), kind="mpi", J=_jacobian_blocks(F, fields),
                                   petsc_options_prefix=prefix, petsc_options=opts)
    if opts.get("pc_type") == "fieldsplit":
        _set_field_splits(problem, fields, splits or [(f.name, [i]) for i, f in enumerate(fields)])
    if lower_bounds:
        _set_lower_bounds(problem, fields, lower_bounds)
    _time_assembly(problem)
    return problem


class AssemblyClock:
    """Seconds spent assembling the residual and Jacobian inside SNES: ``wall_s`` (the rest of a
    solve is the linear algebra) and ``cpu_s``, this process's CPU seconds meanwhile (less sensitive
    than the wall time to other programs on a shared machine)."""

    def __init__(self):
        self.wall_s = self.cpu_s = 0.0

    def timed(self, fn):
        """``fn`` wrapped to add its duration. The wrapper refers to this clock, never to the
        problem: SNES holds its callbacks in C, out of Python's cycle collector's sight, so a
        callback that refers back to the NonlinearProblem keeps the problem, its PETSc objects and
        their MPI communicators alive for ever (16 a run, until MPICH runs out of them)."""
        import time

        def call(*a, **k):
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                return fn(*a, **k)
            finally:
                self.wall_s += time.perf_counter() - t0
                self.cpu_s += time.process_time() - c0
        return call


def _time_assembly(problem):
    """Wrap the residual and Jacobian callbacks of SNES with an AssemblyClock, ``problem.assembly_clock``."""
    clock = problem.assembly_clock = AssemblyClock()
    snes = problem.solver
    b, (function, args, kargs) = snes.getFunction()
    snes.setFunction(clock.timed(function), b, args, kargs)
    A, P, (jacobian, args, kargs) = snes.getJacobian()
    snes.setJacobian(clock.timed(jacobian), A, P, args, kargs)


def owned_ranges(fields):
    """(start, stop) of each field's owned entries in the local part of the blocked vector."""
    import numpy as np

    sizes = [f.function_space.dofmap.index_map.size_local * f.function_space.dofmap.index_map_bs for f in fields]
    ends = np.cumsum(sizes)
    return list(zip(ends - sizes, ends))


def _set_lower_bounds(problem, fields, lower_bounds):
    lower, upper = problem.x.duplicate(), problem.x.duplicate()
    lower.set(PETSc.NINFINITY)
    upper.set(PETSc.INFINITY)
    for i, (a, b) in enumerate(owned_ranges(fields)):
        if i in lower_bounds:
            lower.array[a:b] = lower_bounds[i]
    problem.solver.setVariableBounds(lower, upper)


def _set_field_splits(problem, fields, splits):
    """Name the fieldsplit blocks by global index sets of the blocked ("mpi") layout: on each rank
    the owned dofs of field 0, then of field 1, ..., starting at the rank's ownership range."""
    import numpy as np

    start = problem.A.getOwnershipRange()[0]
    ranges = owned_ranges(fields)
    comm = problem.A.getComm()
    pc = problem.solver.getKSP().getPC()
    for name, members in splits:
        idx = np.concatenate([np.arange(start + ranges[i][0], start + ranges[i][1], dtype=PETSc.IntType)
                              for i in members])
        pc.setFieldSplitIS((name, PETSc.IS().createGeneral(idx, comm=comm)))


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


def solve(problem, monitor=None):
    """Run SNES; return the iteration count and residual norms, raise SolveError on divergence.
    ``monitor(iteration, residual norm)`` is called at every Newton iteration (progress lines)."""
    history = []

    def record(snes, it, norm):
        history.append(float(norm))
        if monitor is not None:
            monitor(it, float(norm))

    problem.solver.setMonitor(record)
    try:
        problem.solve()
    except PETSc.Error as err:   # e.g. MUMPS on a matrix with inf/NaN: a failed step, not a crash
        _recover(problem)
        raise SolveError(f"linear solver error (PETSc error {err.ierr}) after {len(history) - 1} "
                         f"Newton iterations; residuals {history}", iterations=max(len(history) - 1, 0)) from err
    finally:
        # setMonitor adds one (they would pile up, one per solve), and SNES would hold ``monitor``,
        # often a method of an object that holds this problem: a cycle through C (AssemblyClock)
        problem.solver.cancelMonitor()
    reason = problem.solver.getConvergedReason()
    if reason <= 0:
        raise SolveError(f"SNES diverged (reason {reason}) after {len(history) - 1} iterations; "
                         f"residuals {history}", iterations=max(len(history) - 1, 0))
    return problem.solver.getIterationNumber(), history


def _recover(problem):
    """Make a NonlinearProblem usable again after a PETSc error inside SNESSolve: the aborted
    KSPSolve leaves the residual vector locked read-only (petsc4py cannot pop the lock), so SNES
    gets a fresh one, and the KSP drops its failed factorisation."""
    snes = problem.solver
    _, (function, args, kargs) = snes.getFunction()
    fresh = problem.b.duplicate()
    snes.setFunction(function, fresh, args, kargs)
    problem._b = fresh            # dolfinx's NonlinearProblem.b (no setter)
    snes.getKSP().reset()
