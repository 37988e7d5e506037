"""Solution strategies: how one time step's nonlinear system of a problem's terms is solved.

A strategy is built from a problem (its term registry's residual, unknowns, essential conditions,
bounds and field groups) after the problem, so that another strategy (Newton-Krylov with its own
preconditioner, a segregated sweep over the equations of the same registry) can take the same
terms. It offers ``solve(monitor)`` -> (iterations, residual norms), raising
fem_tfm.solvers.SolveError; ``linear_iterations`` of the last solve; ``residual_array()`` (the
last residual, local entries in the blocked order of the unknowns); ``residual_norm()`` at the
current unknowns; ``assembly_time_s`` and ``assembly_cpu_s`` (wall and CPU seconds of assembly).

:class:`MonolithicNewton` is Newton (SNES) on all unknowns at once, with the option presets of
fem_tfm.solvers (direct MUMPS, GAMG, a block Gauss-Seidel field split by the problem's groups, a
Schur complement on the gas pressure: ``newton_krylov``).
"""
from .solvers import blocked_problem, solve

#: the field groups of a fieldsplit preconditioner (the temperatures together, the gas with its pressure)
FIELD_GROUPS = {"eps_s": ("eps_s",), "u_s": ("u_s",), "energy": ("theta_t", "theta_r"), "gas": ("u_g", "p")}
#: the two groups of the newton_krylov preset's Schur complement: the gas pressure, and the rest
SCHUR_GROUPS = {"flow": ("eps_s", "u_s", "theta_t", "theta_r", "u_g"), "p": ("p",)}
#: the groups of each preset's field split (its option names say fieldsplit_GROUP_...)
SPLIT_GROUPS = {"newton_krylov": SCHUR_GROUPS}


class MonolithicNewton:
    """SNES Newton over the blocked system of all unknowns (fem_tfm.solvers.blocked_problem)."""

    def __init__(self, residual, unknowns, bcs, preset="direct_mumps", options=None, splits=None, lower_bounds=None,
                 name="tfm"):
        self.unknowns = list(unknowns)
        self.problem = blocked_problem(residual, self.unknowns, bcs, options=options, name=name, preset=preset,
                                       splits=splits, lower_bounds=lower_bounds)
        self.linear_iterations = 0

    @classmethod
    def of_problem(cls, pb, options=None):
        """The strategy of a TwoFluidProblem's case (``solver.preset``, then PETSc ``options``)."""
        order, preset = list(pb.unknown_of), pb.case.solver.preset
        groups = SPLIT_GROUPS.get(preset, FIELD_GROUPS)
        splits = [(g, [order.index(k) for k in ks if k in order]) for g, ks in groups.items()]
        return cls(pb.residual, pb.unknowns.values(), pb.bcs, preset=preset, options=options,
                   splits=[sp for sp in splits if sp[1]], lower_bounds=pb.lower_bounds())

    @property
    def assembly_time_s(self):
        return self.problem.assembly_clock.wall_s

    @property
    def assembly_cpu_s(self):
        return self.problem.assembly_clock.cpu_s

    def solve(self, monitor=None):
        try:
            return solve(self.problem, monitor=monitor)
        finally:
            self.linear_iterations = self.problem.solver.getLinearSolveIterations()

    def residual_array(self):
        b = self.problem.solver.getFunction()[0]
        return None if b is None else b.getArray(readonly=True)

    def residual_norm(self):
        """The l2 norm of the residual at the current unknowns (Dirichlet rows count their misfit)."""
        from dolfinx.fem.petsc import assign

        assign(self.unknowns, self.problem.x)
        self.problem.solver.computeFunction(self.problem.x, self.problem.b)
        return self.problem.b.norm()
