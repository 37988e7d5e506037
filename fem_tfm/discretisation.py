"""Discretisation families: the spaces of the fields, the measures, and the terms that depend on the
family rather than on the physics (facet fluxes, how a wall's no-penetration is imposed).

:class:`TaylorHood` (docs/numerics.md): eps_s DG0 with upwind facet fluxes, u_s and u_g P2 (vector
Lagrange), p, Theta_t, Theta_r P1. :class:`HdivDG` (docs/numerics.md, "H(div)/DG family"): u_s and
u_g H(div)-conforming (BDM_k or RT_k), eps_s, p, Theta_t, Theta_r DG_{k-1}; the normal velocity
is a facet dof (essential on walls of any shape), tangential velocity conditions and the outlet
pressure are weak, and the bulk terms get the facet terms of forms.facets. ``family_of(case)``
picks the case's (``discretisation.family``, ``discretisation.degree``).
"""
import numpy as np
import ufl
from dolfinx import fem, la

from forms import continuity

from .case.rules import FAMILY_DEGREES

QUADRATURE = 4   # fixed: UFL's estimate for the closures is in the hundreds


class _Family:
    """Measures and geometry shared by the families; subclasses give ``ELEMENTS``."""

    #: facet terms (forms.facets) are part of the family's equations
    discontinuous = False

    def __init__(self, domain, facet_tags=None, quadrature=QUADRATURE):
        self.domain = domain
        self.fdim = domain.topology.dim - 1
        #: the quadrature degree of every measure of the family's terms
        self.quadrature = quadrature
        md = {"quadrature_degree": quadrature}
        self.dx = ufl.dx(domain=domain, metadata=md)
        self.ds = ufl.Measure("ds", domain=domain, subdomain_data=facet_tags, metadata=md)
        self.dS = ufl.dS(domain=domain, metadata=md)
        self.n = ufl.FacetNormal(domain)
        self.h = ufl.CellDiameter(domain)

    def element(self, name):
        """The (family, degree[, shape]) of field ``name`` for ``fem.functionspace``."""
        family, degree, vector = self.ELEMENTS[name]
        return (family, degree, (self.domain.geometry.dim,)) if vector else (family, degree)

    def space(self, name):
        return fem.functionspace(self.domain, self.element(name))

    def boundary_value(self, eps, u, inflow_value=0.0):
        """eps on the boundary as the continuity flux sees it (upwind: inflow_value where u.n < 0)."""
        return continuity.boundary_value(eps, u, self.n, inflow_value)

    def volume_flux(self, eps, u, r, inflow_value=0.0):
        """The (upwind) flux of eps u tested with the DG r: div(eps u) of the continuity equation."""
        return continuity.upwind_flux(eps, u, r, self.n, self.dx, self.dS, self.ds, inflow_value)

    def prescribed_scalar(self, V, value, facets):
        """A scalar field (the outlet pressure) = value on facets."""
        return fem.dirichletbc(fem.Constant(self.domain, float(value)), fem.locate_dofs_topological(V, self.fdim, facets), V)


class TaylorHood(_Family):
    """P2/P1 velocities and pressure, P1 temperatures, DG0 eps_s with upwind facet fluxes."""

    name = "taylor_hood"
    degrees = FAMILY_DEGREES["taylor_hood"]
    #: field: (family, degree, vector-valued)
    ELEMENTS = {"eps_s": ("DG", 0, False), "u_s": ("Lagrange", 2, True), "theta_t": ("Lagrange", 1, False),
                "theta_r": ("Lagrange", 1, False), "u_g": ("Lagrange", 2, True), "p": ("Lagrange", 1, False)}

    def prescribed_velocity(self, V, value, facets):
        """u = value (a constant vector) on facets."""
        return fem.dirichletbc(np.asarray(value, dtype=float), fem.locate_dofs_topological(V, self.fdim, facets), V)

    def no_penetration(self, V, facets, axis):
        """u.n = 0 on facets of a wall normal to ``axis`` (Lagrange: that component; fem_tfm.preview
        refuses other walls before a run)."""
        Vc = V.sub(axis)
        return fem.dirichletbc(0.0, fem.locate_dofs_topological(Vc, self.fdim, facets), Vc)

    def prescribed_inflows(self, V, inflows, facet_tags):
        """[one condition]: u = value_p on the facets tagged tag_p, for every (value_p, tag_p) of
        ``inflows`` (the gas inflow patches). A node two patches share takes the mean of their
        values weighted by w_p = int_p phi ds (phi its basis function: the lengths of its facets in
        each), so that the P2 velocity, which cannot jump there, still carries the exact total
        inflow: sum_k u_k sum_p w_pk = sum_p value_p |p|. A node of one patch only takes its value."""
        v = ufl.TestFunction(V)
        one = ufl.as_vector([1.0] * self.domain.geometry.dim)
        weight, weighted = fem.Function(V), fem.Function(V)
        facets = []
        for value, tag in inflows:
            w = fem.assemble_vector(fem.form(ufl.inner(one, v) * self.ds(tag)))
            w.scatter_reverse(la.InsertMode.add)
            w.scatter_forward()
            weight.x.array[:] += w.array
            weighted.x.array[:] += w.array * np.tile(np.asarray(value, dtype=float), len(w.array) // len(value))
            facets.append(facet_tags.find(tag))
        g = fem.Function(V)
        inside = weight.x.array > 0
        g.x.array[inside] = weighted.x.array[inside] / weight.x.array[inside]
        return [fem.dirichletbc(g, fem.locate_dofs_topological(V, self.fdim, np.unique(np.concatenate(facets))))]


class HdivDG(_Family):
    """H(div) velocities (``velocity`` "BDM" or "RT", degree k), DG_{k-1} scalars, SIP and upwind
    facet terms. ``h_interior``/``h_boundary``: the facet length scales of forms.facets (centre to
    centre, centre to facet: exact for the two-point flux on rectangles); ``alpha_velocity`` and
    ``alpha_scalar`` the penalty factors (1 for DG0: the two-point flux)."""

    name = "hdiv_dg"
    discontinuous = True
    degrees = FAMILY_DEGREES["hdiv_dg"]

    def __init__(self, domain, facet_tags=None, quadrature=QUADRATURE, degree=1, velocity="BDM"):
        if degree not in self.degrees:
            raise ValueError(f"hdiv_dg: degree {degree} is not one of {self.degrees}")
        # degree 2 (2k for k = 1) would be exact for the mass, drag and convection on affine triangles
        # and cost a quarter less a step, but the packed start then takes twice the steps (Newton
        # fails near the outlet: docs/numerics.md), so 4 stays the default
        super().__init__(domain, facet_tags, quadrature)
        self.degree = degree
        # the scalars' space is div(V): P_{k-1} for BDM also on quadrilaterals (DPC; DG there is
        # Q_{k-1}, whose extra xy mode the velocity cannot see: a spurious pressure mode)
        quad = domain.topology.cell_name() == "quadrilateral"
        scalar = "DPC" if velocity == "BDM" and quad and degree > 1 else "DG"
        # DG0 conduction is the two-point flux, consistent only where the line between neighbouring
        # cell centres is normal to their facet (rectangles): on triangles the temperatures are DG1
        theta = degree - 1 if quad or degree > 1 else 1
        self.ELEMENTS = {"eps_s": (scalar, degree - 1, False), "u_s": (velocity, degree, False),
                         "theta_t": (scalar, theta, False), "theta_r": (scalar, theta, False),
                         "u_g": (velocity, degree, False), "p": (scalar, degree - 1, False)}
        self.alpha_scalar = 1.0 if theta == 0 else 4.0 * (theta + 1) ** 2
        self.alpha_velocity = 4.0 * degree ** 2

    def element(self, name):
        family, degree, _ = self.ELEMENTS[name]
        return (family, degree)

    def _scales(self):
        if not hasattr(self, "_h"):   # an interpolation (compiled): only when terms are built
            domain = self.domain
            volume = fem.Function(fem.functionspace(domain, ("DG", 0)), name="cell_volume")
            ref = ufl.geometry.ReferenceCellVolume(domain)
            volume.interpolate(fem.Expression(abs(ufl.JacobianDeterminant(domain)) * ref,
                                              volume.function_space.element.interpolation_points))
            area = abs(ufl.geometry.FacetJacobianDeterminant(domain)) * ufl.geometry.ReferenceFacetVolume(domain)
            self._h = (ufl.avg(volume) / area("+"), volume / area / 2)
        return self._h

    @property
    def h_interior(self):
        return self._scales()[0]

    @property
    def h_boundary(self):
        return self._scales()[1]

    def prescribed_velocity(self, V, value, facets):
        """u.n = value.n on facets (the normal dofs); the tangential part is a Nitsche term
        (fem_tfm.twofluid_terms.weak_condition_terms)."""
        g = fem.Function(V)
        value = np.asarray(value, dtype=float)
        g.interpolate(lambda x: np.tile(value[:, None], (1, x.shape[1])))
        return fem.dirichletbc(g, fem.locate_dofs_topological(V, self.fdim, facets))

    def no_penetration(self, V, facets, axis=None):
        """u.n = 0 on facets of a wall of any shape (its normal dofs)."""
        return self.prescribed_velocity(V, np.zeros(self.domain.geometry.dim), facets)

    def prescribed_inflows(self, V, inflows, facet_tags):
        """prescribed_velocity on each inflow patch ((value, tag) of ``inflows``): the normal dofs
        are facet moments, so each patch carries its own flux exactly."""
        return [self.prescribed_velocity(V, value, facet_tags.find(tag)) for value, tag in inflows]

    def prescribed_scalar(self, V, value, facets):
        """None: a DG pressure is given weakly (forms.facets.pressure_boundary)."""
        return None


FAMILIES = {TaylorHood.name: TaylorHood, HdivDG.name: HdivDG}


def family_of(case):
    """(class, keyword arguments) of the case's discretisation family."""
    d = case.discretisation
    cls = FAMILIES[d.family]
    kw = {"degree": d.degree, "velocity": d.velocity_element} if cls is HdivDG else {}
    return cls, {**kw, "quadrature": d.quadrature_degree}
