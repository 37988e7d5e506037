"""fem-tfm: a FEniCSx two-fluid model of fluidised beds with frictional-wall boundary conditions.

The PETSc wheel ``dolfinx-solver-real`` must be imported before dolfinx; it is done once here and
tolerated when absent (a conda, Docker or Debian dolfinx >= 0.10 needs no such import).
"""
try:  # pragma: no cover - depends on how dolfinx was installed
    import dolfinx_solver  # noqa: F401
except ImportError:
    pass

__version__ = "0.1.0"
