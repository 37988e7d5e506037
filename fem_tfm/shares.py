"""The share of every stabilisation of a run: its artificial part against the physical part it
competes with, over the bed (issue 13 item 2; docs/numerics.md, "Stabilisation shares").

The bed is the cells K with eps_s > ``BED_EPS_S`` = 0.05 (eps_s is DG0: its cell value). For a pair
(X_art, X_phys) of fields, tensors or scalars, the cell numbers a_K = int_K |X_art|^2 and
b_K = int_K |X_phys|^2 (Frobenius norm) give

    l2  = sqrt(sum_bed a_K / sum_bed b_K) = ||X_art||_L2(bed) / ||X_phys||_L2(bed),
    max = max over bed cells of sqrt(a_K / b_K);

a ratio whose a is 0 is 0 (nothing artificial there, also where both vanish: a bed at rest), one
whose b alone is 0 is inf. The pairs:

* ``solids_stress``: a stabilisation term of the solids momentum declares its stress (fem_tfm.terms:
  mu grad(u_s) of an artificial viscosity, gamma div(mix) I of grad-div) against the physical viscous
  solids stress tau_s = (zeta - 2/3 mu_t) div(u_s) I + mu_t (G + G^T) + mu_r (G - G^T) with mu_t the
  kinetic-theory plus frictional viscosity (forms.solids_momentum.solids_stress without -p_s I: the
  pressure balances the weight, not the shear an artificial viscosity damps, and would make any
  viscosity look small in a dense bed at rest);
* ``gas_stress`` (grad_div.u_g): against the gas viscous stress eps_g tau_g;
* a facet term (``gradient_jump``) declares its ``facet_stress`` S_F on interior facets, weighed
  against the facet average {tau_s}: a_K, b_K are then half of int_F |S_F|^2, int_F |{tau_s}|^2
  over each facet F of K (a facet counts in the bed where either of its cells does);
* ``theta_t_source``: a stabilisation term of the Theta_t balance declares its source (the work
  mu grad(u_s):grad(u_s) of an artificial viscosity) against the viscous stress work tau_s:grad(u_s)
  of the stress that heats Theta_t (without ``closures.frictional_heating`` the kinetic theory's alone)
  (>= 0, so a cell integral does not cancel; the pressure work -p_s div(u_s) changes sign with
  compaction and is left out for the same reason as p_s above);
* ``theta_t_sink``, ``theta_r_sink``: a stabilisation of the sinks (``theta_floor``) declares the
  part of the sinks it takes away, against the physical sinks gamma_t + 3 beta Theta_t (gamma_r);
* a coefficient modifier (fem_tfm.twofluid_terms.COEFFICIENT_MODIFIERS) that is on: X_art = tau_s with
  it minus tau_s without it (the others kept), X_phys = tau_s without it, and the same for the work
  of the heating stress (so lagging the friction changes no Theta_t source without frictional
  heating). The floor never acts in the bed (its key is <= 0.01 < 0.05: the share is 0 by construction,
  computed all the same); ``dilute_transport_eps`` changes the conduction too, which is no source and
  not counted; ``lagged_friction`` compares the viscosity at the strain rate the last step used (the
  state before it) with the one at the current state (at the initial state: the same, share 0).

Every number is a component of one form with a DG0 vector test function, compiled once and assembled
once per call (collective).
"""
import dataclasses

import numpy as np
import ufl
from dolfinx import fem, la
from dolfinx import mesh as dmesh
from mpi4py import MPI

from forms import gas_momentum as gm, solids_momentum as sm

from .terms import TermContext
from .twofluid_terms import coefficient_state, stabilisations

BED_EPS_S = 0.05
#: the part of the model a stabilisation term of each equation is weighed against
PARTS = {"u_s": "solids_stress", "u_g": "gas_stress", "theta_t": "theta_t_source"}
BED_TEXT = f"cells with eps_s > {BED_EPS_S:g}"


def viscous_stress(closures, fc):
    """tau_s of the coefficient state fc: the solids stress without its pressure."""
    c = closures.solids(fc)
    return sm.solids_stress(0.0, c.mu_t, c.mu_r, c.zeta, fc["u_s"])


def cell_ratio(a, b):
    """sqrt(a/b) elementwise, 0 where a = 0, inf where b alone is 0."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(a == 0, 0.0, np.sqrt(a / b))


class StabilisationShares:
    """The shares of a TwoFluidProblem's stabilisations at its current state: ``__call__()`` ->
    {name: {part: {"l2": ., "max": ., "at": [x, ...] of the largest cell}}} (collective)."""

    def __init__(self, pb):
        self.pb, case = pb, pb.case
        stab, cl = case.stabilisation, pb.cl
        f = pb.context.f                  # the physical state at the unknowns (Theta = exp(s))
        #: u_s of the state the last step's lagged friction saw (set by each call)
        self.lagged = fem.Function(pb.fields["u_s"].function_space, name="u_s_lagged")
        fc = coefficient_state(f, {"u_s": self.lagged}, stab.lagged_friction, stab.eps_coefficient_floor)
        ctx = TermContext(f, {}, fc=fc, closures=cl, family=pb.family)
        tau, G = viscous_stress(cl, fc), ufl.grad(f["u_s"])
        work = cl.heating_stress(fc, pressure=False)      # the stress that heats Theta_t, without p_s
        physical = {"solids_stress": tau, "theta_t_source": ufl.inner(work, G)}
        if pb.gas:
            physical["gas_stress"] = gm.gas_stress(1 - f["eps_s"], cl.mu_g, f["u_g"])
        co = cl.solids(fc)
        physical["theta_t_sink"] = co.gamma_t + (3 * cl.drag(fc) * fc["theta_t"] if cl.drag is not None else 0)
        if "theta_r" in f:
            physical["theta_r_sink"] = co.gamma_r
        pairs = []          # (name, part, X_art, X_phys); a facet pair's X are restricted to interior facets
        facet = set()       # id(X) of the facet pairs' integrands
        for t in pb.equations.select(kinds=("stabilisation",)):
            part = f"{t.equation}_sink" if t.sink else PARTS[t.equation]
            if t.facet_stress is not None:   # against the physical stress's facet average
                a, b = t.facet_stress(ctx), ufl.avg(physical[part])
                facet |= {id(a), id(b)}
                pairs.append((t.name.split(".")[0], part, a, b))
                continue
            pairs.append((t.name.split(".")[0], part, (t.stress or t.source or t.sink)(ctx), physical[part]))
        without = {"eps_coefficient_floor": ({**fc, "eps_s": f["eps_s"]}, cl),
                   "dilute_transport_eps": (fc, dataclasses.replace(cl, transport_scale=None)),
                   "lagged_friction": ({k: v for k, v in fc.items() if k != "u_s_friction"}, cl)}
        for name in stabilisations(case, pb.equations):
            if name in without:
                tau0 = viscous_stress(without[name][1], without[name][0])
                work0 = without[name][1].heating_stress(without[name][0], pressure=False)
                pairs += [(name, "solids_stress", tau - tau0, tau0),
                          (name, "theta_t_source", ufl.inner(work - work0, G), ufl.inner(work0, G))]
        numbers = []        # the distinct integrands |X|^2, by identity of X
        index = {}

        def number(X):
            if id(X) not in index:
                index[id(X)] = len(numbers)
                numbers.append(X)
            return index[id(X)]

        self.pairs = [(name, part, number(a), number(b)) for name, part, a, b in pairs]
        V = fem.functionspace(pb.domain, ("DG", 0, (len(numbers),)))
        q, bed = ufl.TestFunction(V), ufl.gt(f["eps_s"], BED_EPS_S)
        # outside the bed 0, and the closures there (eps_s unfloored: NaN possible) are not selected
        # a facet integrand is split half and half between the facet's two cells (avg(q)); the
        # facet is in the bed where either cell is
        bed_facet = ufl.gt(ufl.max_value(f["eps_s"]("+"), f["eps_s"]("-")), BED_EPS_S)
        cells = [ufl.conditional(bed, ufl.inner(X, X), 0.0) * q[i] for i, X in enumerate(numbers) if id(X) not in facet]
        facets = [ufl.conditional(bed_facet, ufl.inner(X, X), 0.0) * ufl.avg(q[i])
                  for i, X in enumerate(numbers) if id(X) in facet]
        self.form = fem.form(sum(cells) * pb.family.dx + (sum(facets) * pb.family.dS if facets else 0))
        tdim = pb.domain.topology.dim
        owned = pb.domain.topology.index_map(tdim).size_local
        #: the DG0 block of each owned cell, and the cells' midpoints
        self.blocks = V.dofmap.list[:owned, 0]
        self.midpoints = dmesh.compute_midpoints(pb.domain, tdim, np.arange(owned, dtype=np.int32))
        self.size = len(numbers)

    def cell_numbers(self):
        """(owned cells, numbers) array of the cell integrals a_K, b_K at the current state."""
        pb = self.pb
        # the state before the last accepted step (the current one at an initial state)
        before = pb.previous[1] if pb.dt_previous is not None else pb.previous[0]
        self.lagged.x.array[:] = before["u_s"].x.array
        b = fem.assemble_vector(self.form)
        b.scatter_reverse(la.InsertMode.add)
        return b.array.reshape(-1, self.size)[self.blocks]

    def cell_ratios(self):
        """{(name, part): sqrt(a_K/b_K) of each owned cell (0 outside the bed)}."""
        n = self.cell_numbers()
        return {(name, part): cell_ratio(n[:, i], n[:, j]) for name, part, i, j in self.pairs}

    def __call__(self):
        comm = self.pb.domain.comm
        n = self.cell_numbers()
        sums = comm.allreduce(n.sum(axis=0), op=MPI.SUM)
        out = {}
        for name, part, i, j in self.pairs:
            r = cell_ratio(n[:, i], n[:, j])
            k = int(np.argmax(r)) if r.size else -1
            peak, rank = comm.allreduce((float(r[k]) if r.size else -1.0, comm.rank), op=MPI.MAXLOC)
            at = comm.bcast(self.midpoints[k, :self.pb.domain.geometry.dim].tolist() if k >= 0 else None, root=rank)
            out.setdefault(name, {})[part] = {"l2": float(cell_ratio(sums[i], sums[j])), "max": max(peak, 0.0),
                                              "at": at if peak > 0 else None}
        return out


def record(summary, t, shares):
    """Append the shares at time t to summary.json's ``stabilisation_shares``: per output time the
    l2 and max of each (name, part), and over the run the largest of each with its time and place."""
    rec = summary.values.get("stabilisation_shares")
    if rec is None:
        rec = summary.values["stabilisation_shares"] = {"bed": BED_TEXT, "t": [], "history": {}, "run_max": {}}
    rec["t"].append(float(t))
    for name, parts in shares.items():
        for part, s in parts.items():
            h = rec["history"].setdefault(name, {}).setdefault(part, {"l2": [], "max": []})
            h["l2"].append(s["l2"])
            h["max"].append(s["max"])
            top = rec["run_max"].setdefault(name, {}).setdefault(part, {"l2": 0.0, "l2_t": None, "max": 0.0,
                                                                        "max_t": None, "max_at": None})
            if _above(s["l2"], top["l2"]):
                top.update(l2=s["l2"], l2_t=float(t))
            if _above(s["max"], top["max"]):
                top.update(max=s["max"], max_t=float(t), max_at=s["at"])


def _above(x, y):
    """x > y, with a null of summary.json (an inf ratio written out) as the largest."""
    return y is not None and (x is None or x > y)

