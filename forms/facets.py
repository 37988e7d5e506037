"""Facet terms of a discontinuous (DG) or H(div)-conforming discretisation (docs/numerics.md,
"H(div)/DG family"): upwind advection, symmetric interior penalty (SIP) for stresses and
conduction (weighted by the coefficients: ``weights``), the pressure gradient and the volume flux
of discontinuous fields.

Notation on an interior facet: ``n = n('+')``, ``[a] = a('+') - a('-')`` (UFL ``jump`` without a
normal), ``{a} = (a('+') + a('-'))/2`` (``avg``). A stress ``S`` follows forms.solids_momentum's
convention (``S : grad(v)``, traction ``S n``). Integrating by parts cell by cell,

    sum_K int_K -div(S) . v = sum_K int_K S : grad(v) - sum_F int_F {S} n . [v]     (S continuous),

so the facet terms below vanish for the exact (smooth) solution: every one of them is consistent.
``h`` is a facet length scale (the distance between the neighbouring cell centres on an interior
facet, from the centre to the facet on a boundary one); ``alpha`` the penalty factor. With DG0
fields the gradients vanish inside cells, and the penalty term with ``alpha = 1`` is the two-point
flux of a finite-volume scheme. Only ``ufl`` is imported; coefficients are handed in.
"""
import ufl


def upwind(a, un):
    """The value of a on an interior facet seen from upwind: a('+') where un = u.n('+') > 0."""
    return ufl.conditional(ufl.gt(un, 0.0), a("+"), a("-"))


def upwind_advection(flux_n, u, v, dS):
    """Upwind facet term of the advection beta . grad(u) tested with v, flux_n = beta . n('+') on the
    facet: - flux_n [u] . {v} + |flux_n|/2 [u] . [v], i.e. the downwind cell gets
    flux_n (u_down - u_up) (scalar or vector u)."""
    return (-flux_n * ufl.inner(ufl.jump(u), ufl.avg(v)) + 0.5 * abs(flux_n) * ufl.inner(ufl.jump(u), ufl.jump(v))) * dS


def gradient_jump_tensor(u, n=None):
    """The jump across an interior facet that the continuous interior penalty acts on: [grad u]
    (the full velocity gradient), or with the facet normal n only the normal derivative of the
    normal component, [n . grad(u) n] n('+') n('+')^T (even in n: each side may use its own). Both
    vanish for a smooth u; the tensor form gives the facet stress and the penalty alike (|n n^T| = 1)."""
    if n is None:
        return ufl.jump(ufl.grad(u))
    return ufl.jump(ufl.dot(ufl.dot(ufl.grad(u), n), n)) * ufl.outer(n("+"), n("+"))


def gradient_jump(weight, u, v, h, dS, n=None):
    """Continuous-interior-penalty (edge) stabilisation ``weight h^2 J(u) : J(v)`` (Burman &
    Hansbo 2004, Comput. Methods Appl. Mech. Eng. 193:1437), J = gradient_jump_tensor: the jump of
    the full velocity gradient across interior facets, or with n only that of d(u.n)/dn. An H(div)
    velocity's normal component is continuous, so the upwind term above leaves its advection along
    itself central; this damps the grid-scale (odd-even) mode that central advection leaves where
    nothing else does: the normal velocity alternating between facet rows, whose kink is the jump
    of d(u.n)/dn. Consistent: J(u) = 0 for a smooth u."""
    return weight * h * h * ufl.inner(gradient_jump_tensor(u, n), gradient_jump_tensor(v, n)) * dS


def dilute_switch(eps_facet, eps_d):
    """eps_d/(eps_d + eps) of a facet's solids fraction eps: ~1 in the empty freeboard, ~eps_d/eps in
    the bed; scales a facet penalty so that it acts where the ghost phase has nothing else."""
    return eps_d / (eps_d + eps_facet)


#: added to each side's coefficient in the weights and the harmonic mean, so that two zero
#: coefficients (an artificial viscosity in empty cells) give zero, not 0/0
_TINY = 1e-300


def weights(mu):
    """The weights (w+, w-) = (mu-, mu+)/(mu+ + mu-) of the weighted average {a}_w = w+ a+ + w- a-,
    and the harmonic mean 2 mu+ mu-/(mu+ + mu-) of a coefficient mu on an interior facet: the
    symmetric weighted interior penalty (SWIP; Ern, Stephansen & Zunino 2009) for coefficients that
    jump across facets by orders of magnitude (the dense bed against an empty freeboard cell: the
    plain average would carry the bed's frictional viscosity into the empty cell's penalty)."""
    a, b = mu("+") + _TINY, mu("-") + _TINY
    return b / (a + b), a / (a + b), 2 * a * b / (a + b)


def weighted_avg(value, w):
    """{value}_w = w[0] value('+') + w[1] value('-') (scalar, vector or tensor)."""
    return w[0] * value("+") + w[1] * value("-")


def interior_penalty(stress, stress_of_test, mu, u, v, n, h, alpha, dS):
    """SWIP facet terms of -div(S(u)) tested with v on interior facets:
    - {S(u)}_w n . [v] - {S'(v)}_w n . [u] + alpha mu_h/h [u] . [v], S'(v) the viscous part of the
    stress at the test function with the state's coefficients (symmetric), mu the coefficient of
    the penalty, w its weights and mu_h its harmonic mean (``weights``; for an H(div) velocity [u] is
    tangential: an isotropic part of S drops out)."""
    nn, w = n("+"), weights(mu)
    return (-ufl.inner(ufl.dot(weighted_avg(stress, w), nn), ufl.jump(v))
            - ufl.inner(ufl.dot(weighted_avg(stress_of_test, w), nn), ufl.jump(u))
            + alpha * w[2] / h * ufl.inner(ufl.jump(u), ufl.jump(v))) * dS


def interior_penalty_work(viscous_stress, mu, u, w, n, h, alpha, dS):
    """The facet part of the work of interior_penalty's stress at v = u, (alpha mu_h/h |[u]|^2 -
    2 {S'(u)}_w n . [u]), shared by the two cells: the source of a fluctuation energy tested with w
    (with sign: the residual of a production). With the cells' S : grad(u) it is the whole
    dissipation of the discrete momentum equation, so the mechanical energy it removes heats."""
    nn, wt = n("+"), weights(mu)
    work = (alpha * wt[2] / h * ufl.inner(ufl.jump(u), ufl.jump(u))
            - 2 * ufl.inner(ufl.dot(weighted_avg(viscous_stress, wt), nn), ufl.jump(u)))
    return -work * ufl.avg(w) * dS


def nitsche_velocity(stress, stress_of_test, mu, u, v, g, n, h, alpha, ds):
    """Nitsche's weak u = g on a boundary (SIP form): - S(u) n . v - S'(v) n . (u - g) +
    alpha mu/h (u - g) . v (for an H(div) u the normal part is essential: only the tangential acts)."""
    d = u - g
    return (-ufl.inner(ufl.dot(stress, n), v) - ufl.inner(ufl.dot(stress_of_test, n), d)
            + alpha * mu / h * ufl.inner(d, v)) * ds


def nitsche_work(viscous_stress, mu, u, g, w, n, h, alpha, ds):
    """The work of nitsche_velocity's terms at v = u - g, as a source tested with w: the shear
    heating between the boundary value and the adjacent cell (cf. interior_penalty_work)."""
    d = u - g
    work = alpha * mu / h * ufl.inner(d, d) - 2 * ufl.inner(ufl.dot(viscous_stress, n), d)
    return -work * w * ds


def interior_penalty_scalar(kappa, theta, w, n, h, alpha, dS):
    """SWIP facet terms of -div(kappa grad(theta)) tested with w (``weights`` of kappa):
    - {kappa grad theta}_w . n [w] - {kappa grad w}_w . n [theta] + alpha kappa_h/h [theta][w]."""
    nn, wt = n("+"), weights(kappa)
    return (-ufl.dot(weighted_avg(kappa * ufl.grad(theta), wt), nn) * ufl.jump(w)
            - ufl.dot(weighted_avg(kappa * ufl.grad(w), wt), nn) * ufl.jump(theta)
            + alpha * wt[2] / h * ufl.jump(theta) * ufl.jump(w)) * dS


def pressure_jump(eps, p, v, n, dS):
    """The facet part of eps grad(p) . v for a discontinuous p and an H(div) v (v.n continuous):
    the distributional gradient's jump, - {eps} [p] v.n('+')."""
    return -ufl.avg(eps) * ufl.jump(p) * ufl.dot(v("+"), n("+")) * dS


def pressure_boundary(eps, p, p_out, v, n, ds):
    """eps grad(p) . v's boundary part where p = p_out is given (weakly): - eps (p - p_out) v.n."""
    return -eps * (p - p_out) * ufl.dot(v, n) * ds


def volume_flux_jump(flux_n, q, dS):
    """The facet part of int q div(F) dx for a discontinuous q, flux_n the facet's F . n('+'):
    + flux_n [q] (with the cells' - F . grad(q))."""
    return flux_n * ufl.jump(q) * dS
