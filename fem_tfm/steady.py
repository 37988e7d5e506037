"""When a pseudo-time march (``physics.steady``) has found a steady state, and when it has not.

Steady: the steady residual (``TwoFluidProblem.steady_residual_norm``, the residual without time
derivatives) has fallen by ``steady.tolerance`` from its value at the initial state. That scale is
fixed at the start; but every term of the residual (stresses, wall work, dissipation) shrinks with
the granular temperature, so a layer that has cooled onto the variational-inequality bound
``discretisation.theta_min`` passes that test without being a solution: a shear flow whose walls
are too smooth (wall friction mu at or below the critical mu_crit of
fem_tfm.verification.shear_flow) slides, cools and freezes there. Such a state, Theta_t within a
factor ``PINNED_FACTOR`` of theta_min on more than ``PINNED_SHARE`` of the nodes, is reported as
``no_steady_state``, for a shear flow with mu and mu_crit.
"""
import numpy as np
from mpi4py import MPI

__all__ = ["SteadyJudge", "PINNED_FACTOR", "PINNED_SHARE"]

PINNED_FACTOR = 2.0    # Theta_t <= PINNED_FACTOR * theta_min counts as pinned at the bound
PINNED_SHARE = 0.5     # pinned on more than this share of the nodes: no steady state


class SteadyJudge:
    """``check(step)`` after each accepted pseudo-time step (collective): None to go on,
    "steady", or ("no_steady_state" | "failed", message)."""

    def __init__(self, problem, residual0, log):
        self.problem, self.case, self.log = problem, problem.case, log
        self.residual0 = residual0
        self.ratio = None

    def pinned_share(self):
        """The share of Theta_t's nodes (all ranks) within PINNED_FACTOR of theta_min (0 without a
        bound). Collective."""
        theta_min = self.case.discretisation.theta_min
        if not theta_min:
            return 0.0
        fn = self.problem.fields["theta_t"]
        n_owned = fn.function_space.dofmap.index_map.size_local
        a = fn.x.array[:n_owned]
        comm = self.problem.domain.comm
        pinned = comm.allreduce(int(np.count_nonzero(a <= PINNED_FACTOR * theta_min)), op=MPI.SUM)
        return pinned / max(comm.allreduce(int(a.size), op=MPI.SUM), 1)

    def check(self, step):
        steady = self.case.steady
        self.ratio = self.problem.steady_residual_norm() / self.residual0 if self.residual0 else 0.0
        self.log(f"  steady residual {self.ratio:.3e} of the initial")
        if self.ratio <= steady.tolerance:
            return self.verdict("steady")
        if step >= steady.max_steps:
            return self.verdict(("failed", f"not steady after steady.max_steps = {steady.max_steps} steps "
                                           f"(residual {self.ratio:.3g} of the initial)"))
        return None

    def verdict(self, outcome):
        """``outcome`` ("steady", or a (status, message) failure), unless Theta_t is pinned at
        theta_min on most nodes: then ("no_steady_state", why)."""
        share = self.pinned_share()
        if share <= PINNED_SHARE:
            return outcome
        theta_min = self.case.discretisation.theta_min
        why = (f"no steady state: Theta_t is pinned at discretisation.theta_min = {theta_min:g} m^2/s^2 on "
               f"{100 * share:.0f} % of the nodes (the layer has cooled onto the bound, where every term of "
               f"the residual vanishes with Theta)")
        return "no_steady_state", why + shear_flow_reason(self.case, self.problem.domain.comm)


def shear_flow_reason(case, comm):
    """For a shear flow (a line mesh between walls.bottom and walls.top, fem_tfm.verification.shear_flow):
    '; ' and the reference's refusal naming mu and mu_crit, or '' (another case, or the reference
    finds a steady state). Rank 0 solves the reference; the text is broadcast."""
    text = ""
    if comm.rank == 0 and "gap" in (case.mesh.parameters or {}) and \
            {"top", "bottom"} <= set(case.walls or {}):
        from .verification.shear_flow import shear_flow_from_case
        from .verification.shear_flow_problem import ShearFlowError

        try:
            shear_flow_from_case(case)
        except ShearFlowError as err:
            text = f"; {err}"
        except Exception as err:  # noqa: BLE001 - an explanation, not the verdict
            text = f"; (the 1-D shear-flow reference could not be solved: {err})"
    return comm.bcast(text, root=0)
