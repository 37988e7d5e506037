"""Stress tests of the bubbling bed (issue 4, item 5), short windows on the coarse bed of
tests/test_fluidised_bed_smoke.py: a bed started uniformly close to packing, a sudden doubling of
the inlet velocity, Theta_t = 1e-10 initially, e_p = 0.5 and 1.0, yang2017 walls with mu = 0 and 1.

What each does was measured (1 rank, 0.01 s, the case's H(div)/DG family) and is asserted: every one
completes its window (exit 0, at most one rejected step, REJECTED where more were measured) with
finite fields, eps_s in [0, eps_max) (0 to -EPS_S_ROUND: the upwind flux keeps eps_s >= 0, Newton's
solution to its tolerance), Theta_t at or above theta_min
(to the Newton tolerance, also when it starts below it), the solids volume balance closed and a
readable last checkpoint; the packed column loses solids through its outlet (it has no freeboard),
and after the doubling the inlet gas velocity is the new one."""
import json
import os
import re
import subprocess

import numpy as np
import pytest

from coarse_bed import BIN, CASE, COARSE
from coarse_bed import final_state as _final

WINDOW = 0.01
WALLS = [f"walls.{w}.model=yang2017" for w in ("left_wall", "right_wall")]
VARIANTS = {
    "e_p=0.5": ["particles.e_p=0.5"],
    "e_p=1.0": ["particles.e_p=1.0"],
    "theta_t=1e-10": ["initial.theta_t=1e-10"],
    "wall_mu=0": WALLS + [f"walls.{w}.mu=0.0" for w in ("left_wall", "right_wall")],
    "wall_mu=1": WALLS + [f"walls.{w}.mu=1.0" for w in ("left_wall", "right_wall")],
}


#: the rejected steps measured where there were more than one: started at Theta_t = 1e-10, Newton
#: fails in the Theta_t balance inside the bed from t = 7.6 ms, and dt halves five times (to 1.9e-5 s)
REJECTED = {"theta_t=1e-10": 5}
#: measured: eps_s_min down to -7e-20 (round-off of the Newton solution, not a loose bound)
EPS_S_ROUND = 1e-16


def _run(case, out, *overrides, end=WINDOW, restart=None, coarse=COARSE):
    cmd = [os.path.join(BIN, "fem-tfm"), "run", str(case), "--output", str(out), "--end-time", str(end)]
    for o in list(coarse) + ["output.checkpoint_every=10", "output.every_n_steps=10"] + list(overrides):
        cmd += ["--set", o]
    if restart is not None:
        cmd += ["--restart", str(restart)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=900)


def _completed(out, r, rejected=1):
    """The window completed (exit 0) within the bounds, the solids volume balance closed (what left
    through the outlet counted), finite fields in a readable last checkpoint. Returns (summary, fields)."""
    s = json.loads((out / "summary.json").read_text())
    assert r.returncode == 0 and s["status"] == "completed", (s["status"], s["message"], r.stderr[-2000:])
    t, f = _final(out)
    assert abs(t - s["t_reached"]) < 1e-12
    assert s["rejected_steps"] <= rejected and all(np.isfinite(dt) and dt > 0 for _, dt in s["dt_history"])
    assert -EPS_S_ROUND <= s["eps_s_min"] and s["eps_s_max"] < 0.62                 # eps_max of the case
    assert s["theta_t_min"] >= 1e-8 * (1 - 1e-5)                                # theta_min, snes_rtol 1e-6
    v0 = s["solids_volume_initial"]
    assert abs(s["solids_volume_final"] - v0 - s["solids_volume_net_inflow"]) <= 1e-10 * v0
    assert all(np.isfinite(fn.x.array).all() for fn in f.values())
    assert f["eps_s"].x.array.min() >= -EPS_S_ROUND and np.exp(f["log_theta_t"].x.array).min() >= 1e-8 * (1 - 1e-5)
    return s, f


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_stress_variant_completes_within_bounds(tmp_path, name):
    s, _ = _completed(tmp_path, _run(CASE, tmp_path, *VARIANTS[name]), REJECTED.get(name, 1))
    assert abs(s["t_reached"] - WINDOW) < 1e-9
    assert s["solids_volume_net_inflow"] == 0.0      # the bed stays below the outlet


def test_bed_started_uniformly_close_to_packing(tmp_path):
    """eps_s = 0.6 everywhere (packing 0.62): the frictional pressure is 1e4 times the bed's. The
    column is full, so the gas carries solids out of the top (measured: 0.4 % of them in 0.01 s,
    eps_s 0.562-0.6001), the bed stays below packing and the balance closes."""
    text = re.sub(r"bed_height = [^\n]*\neps_s_bed = [^\n]*\neps_s_freeboard = [^\n]*\n", "eps_s = 0.6\n",
                  open(CASE).read())
    case = tmp_path / "packed.toml"
    case.write_text(text.replace('script = "meshes/bed2d.py"', f'script = "{os.path.dirname(CASE)}/../meshes/bed2d.py"'))
    out = tmp_path / "out"
    s, _ = _completed(out, _run(case, out, coarse=[o for o in COARSE if not o.startswith("initial.")]))
    v0 = s["solids_volume_initial"]
    assert v0 == pytest.approx(0.6 * 0.15 * 0.5, rel=1e-12) and abs(s["t_reached"] - WINDOW) < 1e-9
    assert -0.05 * v0 < s["solids_volume_net_inflow"] < -1e-4 * v0
    assert s["eps_s_min"] < 0.6 - 1e-3


def _inlet_misfit(u_g, speed):
    """int over the inlet (y = 0) of (u_g.n + speed)^2: zero where the gas enters at ``speed``."""
    import ufl
    from dolfinx import fem, mesh

    domain = u_g.function_space.mesh
    facets = mesh.locate_entities_boundary(domain, 1, lambda x: np.isclose(x[1], 0.0))
    assert facets.size > 3
    tags = mesh.meshtags(domain, 1, facets, np.full(facets.size, 1, dtype=np.int32))
    ds = ufl.Measure("ds", domain=domain, subdomain_data=tags)
    n = ufl.FacetNormal(domain)
    return fem.assemble_scalar(fem.form((ufl.dot(u_g, n) + speed) ** 2 * ds(1)))


def test_sudden_doubling_of_the_inlet_velocity(tmp_path):
    """Half the window at 0.25 m/s, then a restart from its last checkpoint at 0.5 m/s: it
    completes, and the gas enters at 0.5 m/s."""
    first, second = tmp_path / "first", tmp_path / "second"
    _, before = _completed(first, _run(CASE, first, end=WINDOW / 2))
    s, f = _completed(second, _run(CASE, second, "inlet.superficial_velocity=0.5", end=WINDOW,
                                   restart=first / "checkpoints"))
    assert abs(s["t_reached"] - WINDOW) < 1e-9
    for u_g, speed in ((before["u_g"], 0.25), (f["u_g"], 0.5)):
        assert _inlet_misfit(u_g, speed) < 1e-24 * 0.15      # the H(div) normal dofs are the inflow
