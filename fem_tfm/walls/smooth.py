"""A smooth, uniformly accurate wall model for Newton: the exact integrals by a split quadrature.

The exact brackets (``fem_tfm.walls.exact``) are, with s_m^2 = X^2/(1+X^2), z^2 = v^2 s_m^2 and
h(s) = 1 - sqrt(1 - s^2) = s^2/(1 + sqrt(1 - s^2)),
    A  sqrt(1+X^2) = E(z) - int_0^1 exp(-z^2 xi^2) h(s_m xi) dxi,
    Pi sqrt(1+X^2) = (E(z) + exp(-z^2))/2 - int_0^1 exp(-z^2 xi^2) (1 - z^2 xi^2) h(s_m xi) dxi,
E(z) = sqrt(pi) erf(z)/(2z). The leading parts are closed; the remainders are small where the
Gaussian is narrow (h ~ s^2/2 there) and smooth where it is wide, so a fixed Gauss–Legendre rule
with NODES points meets the accuracy target uniformly (docs/wall-closures.md gives the errors).
The result is analytic in (X, v^2) — no branch switch, no kink, no jump — and built from exp, erf
and sqrt only, so UFL compiles and differentiates it. Physics as ``yang2017_exact_split``: same
N, the correlated-Maxwellian Q_t/Q_r split, D = V S - Q, the optional e_p factor on F_fl.
"""
import numpy as np

from . import series as sr
from . import yang2017
from .models import Yang2017ExactSplit

NODES = 8
_x, _w = np.polynomial.legendre.leggauss(NODES)
XI = [float(v) for v in (_x + 1) / 2]
W = [float(v) for v in _w / 2]


def brackets(p, lam, v2, ops):
    """A, Pi, B = v^2 A + Pi and F_fl of the smooth model (module docstring)."""
    c = yang2017.closure_variables(p, lam, v2, ops)
    X2 = c.X * c.X
    s2 = X2 / (1 + X2)
    z2 = v2 * s2
    E = sr.erf_over_y(ops, z2)
    rem_a = rem_pi = 0.0
    for xi, w in zip(XI, W):
        t2 = s2 * xi * xi
        g = w * ops.exp(-z2 * xi * xi) * t2 / (1 + ops.sqrt(1 - t2))
        rem_a = rem_a + g
        rem_pi = rem_pi + g * (1 - z2 * xi * xi)
    inv = 1 / ops.sqrt(1 + X2)
    c.A = inv * (E - rem_a)
    c.Pi = inv * (0.5 * (E + ops.exp(-z2)) - rem_pi)
    c.B = v2 * c.A + c.Pi
    c.F = sr.fluctuation_factor(ops, c.X, c.Y2)
    return c


class Yang2017Smooth(Yang2017ExactSplit):
    name = "yang2017_smooth"
    summary = ("the exact integrals of the yang2017 physics by a split 8-point quadrature: analytic in the "
               "wall state (no switches), max error 0.03 % in S/N; exact Q_t/Q_r split")

    def _normalised(self, lam, v2, ops):
        return yang2017.assemble(self.p, brackets(self.p, lam, v2, ops), lam, split="exact")
