"""Solids momentum balance (physics.md §1): the solids stress and its terms.

Convention: ``G = ufl.grad(u)`` has G[i, j] = du_i/dx_j (the transpose of physics.md's grad u), so
the UFL stress below is the transpose of physics.md's tau_s and div() acts on its last index; the
stress work tau:G is the same scalar in both conventions.
"""
import ufl


def solids_stress(p_s, mu_t, mu_r, zeta, u_s):
    """-p_s I + tau_s with tau_s = (zeta - 2/3 mu_t) div(u) I + mu_t (G + G^T) + mu_r (G - G^T),
    the micropolar form with omega_bar = 0 (physics.md §1; rough-spheres.md §2.3)."""
    G = ufl.grad(u_s)
    eye = ufl.Identity(len(u_s))
    return (-p_s + (zeta - 2.0 / 3.0 * mu_t) * ufl.tr(G)) * eye + mu_t * (G + G.T) + mu_r * (G - G.T)
