"""Evaluate a closure's UFL expression (and its derivatives) through a compiled dolfinx Expression.

``CompiledClosure(fn, n_inputs)`` calls ``fn(*xs)`` with UFL variables xs (dolfinx Constants on a
one-cell mesh) once, compiles the returned expression(s) and their derivatives in every input, and
then evaluates them at any numeric inputs: ``values, jacobian = compiled(inputs)``.
"""
import fem_tfm  # noqa: F401  (dolfinx_solver before dolfinx)
import numpy as np
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

DOMAIN = mesh.create_unit_square(MPI.COMM_SELF, 1, 1)
CELL = np.array([0], dtype=np.int32)


class CompiledClosure:
    def __init__(self, fn, n_inputs):
        self.consts = [fem.Constant(DOMAIN, 1.0) for _ in range(n_inputs)]
        xs = [ufl.variable(c) for c in self.consts]
        outs = fn(*xs)
        outs = [ufl.as_ufl(o) for o in (outs if isinstance(outs, (list, tuple)) else [outs])]
        self.n_out = len(outs)
        # the inputs ride along so that an identically zero output still has a mesh
        exprs = outs + [ufl.diff(o, x) for o in outs for x in xs] + xs
        self.expr = fem.Expression(ufl.as_vector(exprs), np.array([[1 / 3, 1 / 3]]), comm=MPI.COMM_SELF)

    def __call__(self, inputs):
        for c, v in zip(self.consts, inputs):
            c.value = v
        vals = self.expr.eval(DOMAIN, CELL).ravel()
        n, m = self.n_out, len(self.consts)
        return vals[:n], vals[n:n + n * m].reshape(n, m)


def central_difference(fn, inputs, j, rel_step=1e-6):
    """d fn/d inputs[j] by central differences of the numpy evaluation (fn returns a sequence)."""
    x = np.array(inputs, dtype=float)
    h = rel_step * abs(x[j]) + 1e-12
    up, dn = x.copy(), x.copy()
    up[j] += h
    dn[j] -= h
    f = lambda z: np.array([float(v) for v in np.atleast_1d(fn(*[np.float64(t) for t in z]))], dtype=float)  # noqa: E731
    return (f(up) - f(dn)) / (2 * h)
