"""``walls.json``: the state of every natural wall along the wall at each output time.

For each ``[walls.NAME]`` whose model enters the weak form (``model.natural``; no-slip walls have
no wall terms), at the midpoint of each wall facet (a line mesh: the end point): the solids slip
|u_s - u_wall| (m/s), the wall shear stress S = c |u_s - u_wall| (Pa), the normal stress N (Pa,
paper Eq. 20), S/N, and the heat fluxes Q_t (and Q_r where the run has Theta_r and the model a
rotational flux) supplied by the wall (W/m^2). They are the wall model's ``fluxes`` evaluated on
the same state the residual's wall terms see (fem_tfm.twofluid_terms ``wall_terms``: eps_s floored at
stabilisation.eps_coefficient_floor, g0 of it, the physical Theta), so they are what the solution felt.

File layout (rank 0, atomic)::

    {"units": {...}, "walls": {NAME: {"model": ..., "axis": "y", "position": [...],
     "points": [[x, y], ...], "times": [t0, ...], "slip": [[...at t0], ...], "shear_stress": ...,
     "normal_stress": ..., "stress_ratio": ..., "heat_flux_t": ..., "heat_flux_r": ...}}}

with the points sorted along the wall (``axis``: the coordinate of largest spread). A restarted run
keeps the entries before its start time (``restart_time``), like the field series.
"""
import os

import numpy as np
from dolfinx import mesh as dmesh

from .jsonio import atomic_write_json, read_json
from .writer import written_before

__all__ = ["WallDiagnostics", "QUANTITIES", "UNITS"]

QUANTITIES = ("slip", "shear_stress", "normal_stress", "stress_ratio", "heat_flux_t", "heat_flux_r")
UNITS = {"slip": "m/s", "shear_stress": "Pa", "normal_stress": "Pa", "stress_ratio": "1",
         "heat_flux_t": "W/m^2", "heat_flux_r": "W/m^2", "position": "m"}


def _wall_points(domain, facets):
    """Owned facets of a wall, their midpoints and one cell next to each (for Function.eval)."""
    fdim = domain.topology.dim - 1
    owned = facets[facets < domain.topology.index_map(fdim).size_local].astype(np.int32)
    domain.topology.create_connectivity(fdim, domain.topology.dim)
    f2c = domain.topology.connectivity(fdim, domain.topology.dim)
    cells = np.array([f2c.links(f)[0] for f in owned], dtype=np.int32)
    x = dmesh.compute_midpoints(domain, fdim, owned) if owned.size else np.zeros((0, 3))
    return x, cells


class WallDiagnostics:
    """Writes ``walls.json`` in ``folder`` for the natural walls of ``problem``
    (a fem_tfm.problem.TwoFluidProblem). ``write(t)`` is collective."""

    def __init__(self, problem, folder, restart_time=None, filename="walls.json"):
        from ..case import wall_model

        self.problem, self.floor = problem, problem.case.stabilisation.eps_coefficient_floor
        self.path = os.path.join(os.path.abspath(folder), filename)
        domain = problem.domain
        self.comm, self.gdim = domain.comm, domain.geometry.dim
        self.walls = {}
        for name, spec in (problem.case.walls or {}).items():
            model = wall_model(problem.case, name)
            if not model.natural:
                continue
            facets = problem.tm.facet_tags.find(problem.tm.facet_tag(name, key=f"walls.{name}"))
            x, cells = _wall_points(domain, facets)
            self.walls[name] = {"model": model, "velocity": np.array(spec.velocity, dtype=float),
                                "x": x, "cells": cells}
        self.record = {"units": UNITS, "walls": {}}
        if self.comm.rank == 0:
            old = {}
            if restart_time is not None and os.path.isfile(self.path):
                old = read_json(self.path).get("walls", {})
            for name, w in self.walls.items():
                self.record["walls"][name] = self._kept(old.get(name), restart_time) or {
                    "model": w["model"].name, "times": [], **{q: [] for q in self._quantities(w)}}

    def _quantities(self, w):
        q_r = "theta_r" in self.problem.fields and w["model"].uses_theta_r
        return [q for q in QUANTITIES if q != "heat_flux_r" or q_r]

    @staticmethod
    def _kept(old, restart_time):
        """An earlier run's record of a wall, without its entries at or after restart_time."""
        if not old:
            return None
        keep = [i for i, t in enumerate(old["times"]) if written_before(t, restart_time)]
        return {k: ([v[i] for i in keep] if k == "times" or k in QUANTITIES else v) for k, v in old.items()}

    def evaluate(self, name):
        """This rank's points of wall ``name`` and the quantities there: (x, {quantity: array})."""
        w, f, cl = self.walls[name], self.problem.fields, self.problem.cl
        x, cells = w["x"], w["cells"]
        # (points, components); a rank may hold none of the wall's points (the gap's ends on 2 ranks)
        at = lambda k: np.reshape(f[k].eval(x, cells), (len(cells), max(1, int(np.prod(f[k].ufl_shape)))))  # noqa: E731
        slip = at("u_s")[:, :self.gdim] - w["velocity"][:self.gdim]
        slip2 = np.einsum("ij,ij->i", slip, slip)
        eps = np.maximum(at("eps_s")[:, 0], self.floor)
        theta_r = at("theta_r")[:, 0] if "theta_r" in f else None
        extra = {"frictional_pressure": cl.frictional_pressure(eps)} if w["model"].needs_frictional_pressure else {}
        fl = w["model"].fluxes(slip2, eps, cl.g0(eps), cl.particles.rho_s, at("theta_t")[:, 0], theta_r, **extra)
        n = len(cells)
        full = lambda v: np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()  # noqa: E731
        shear = full(fl.shear_coefficient) * np.sqrt(slip2)
        normal = full(fl.normal_stress)
        out = {"slip": np.sqrt(slip2), "shear_stress": shear, "normal_stress": normal,
               "stress_ratio": shear / normal, "heat_flux_t": full(fl.heat_flux_t),
               "heat_flux_r": full(fl.heat_flux_r)}
        return x[:, :self.gdim], {q: out[q] for q in self._quantities(w)}

    def write(self, t):
        """Append every natural wall's state at time t to walls.json. Collective."""
        if not self.walls:
            return
        local = {name: self.evaluate(name) for name in self.walls}
        gathered = self.comm.gather(local, root=0)
        if self.comm.rank != 0:
            return
        for name in self.walls:
            x = np.concatenate([g[name][0] for g in gathered])
            values = {q: np.concatenate([g[name][1][q] for g in gathered]) for q in gathered[0][name][1]}
            axis = int(np.argmax(np.ptp(x, axis=0))) if len(x) > 1 else 0
            order = np.argsort(x[:, axis], kind="stable")
            rec = self.record["walls"][name]
            rec.update({"axis": "xyz"[axis], "position": x[order, axis].tolist(), "points": x[order].tolist()})
            rec["times"].append(float(t))
            for q, v in values.items():
                rec[q].append(v[order].tolist())
        atomic_write_json(self.path, self.record)

