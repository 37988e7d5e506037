"""Stress tests of the bubbling bed (issue 4, item 5), short windows on the coarse bed of
tests/test_fluidised_bed_smoke.py: a bed started uniformly close to packing, a sudden doubling of
the inlet velocity, Theta_t = 1e-10 initially, e_p = 0.5 and 1.0, yang2017 walls with mu = 0 and 1.
Each run either completes its window or stops with a message that names the field and the place;
neither writes a non-finite value nor loses its last checkpoint."""
import json
import os
import re
import subprocess

import numpy as np
import pytest

from tests.test_fluidised_bed_smoke import BIN, CASE, COARSE, _final

WINDOW = 0.01
WALLS = [f"walls.{w}.model=yang2017" for w in ("left_wall", "right_wall")]
VARIANTS = {
    "e_p=0.5": ["particles.e_p=0.5"],
    "e_p=1.0": ["particles.e_p=1.0"],
    "theta_t=1e-10": ["initial.theta_t=1e-10"],
    "wall_mu=0": WALLS + [f"walls.{w}.mu=0.0" for w in ("left_wall", "right_wall")],
    "wall_mu=1": WALLS + [f"walls.{w}.mu=1.0" for w in ("left_wall", "right_wall")],
}


def _run(case, out, *overrides, end=WINDOW, restart=None, coarse=COARSE):
    cmd = [os.path.join(BIN, "fem-tfm"), "run", str(case), "--output", str(out), "--end-time", str(end)]
    for o in list(coarse) + ["output.checkpoint_every=10", "output.every_n_steps=10"] + list(overrides):
        cmd += ["--set", o]
    if restart is not None:
        cmd += ["--restart", str(restart)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=900)


def _check(out, r):
    """Completed, or failed with a diagnosis; finite output; a readable last checkpoint."""
    s = json.loads((out / "summary.json").read_text())
    if s["status"] != "completed":
        assert r.returncode != 0 or s["message"], s
        assert re.search(r"(eps_s|u_s|theta_t|u_g|p) = .* at \(|SNES diverged|linear solver error", s["message"]), s["message"]
    assert s["rejected_steps"] >= 0 and all(np.isfinite(dt) for _, dt in s["dt_history"])
    t, f = _final(out)
    assert all(np.isfinite(fn.x.array).all() for fn in f.values())
    theta = np.exp(f["log_theta_t"].x.array) if "log_theta_t" in f else f["theta_t"].x.array   # checkpoints hold unknowns
    assert theta.min() > 0 and f["eps_s"].x.array.min() >= -1e-8
    return s, t


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_stress_variant_completes_or_stops_cleanly(tmp_path, name):
    r = _run(CASE, tmp_path, *VARIANTS[name])
    s, _ = _check(tmp_path, r)
    assert s["status"] == "completed", s["message"]     # what these windows measure today


def test_bed_started_uniformly_close_to_packing(tmp_path):
    """eps_s = 0.6 everywhere (packing 0.62): the frictional pressure is 1e4 times the bed's."""
    text = re.sub(r"bed_height = [^\n]*\neps_s_bed = [^\n]*\neps_s_freeboard = [^\n]*\n", "eps_s = 0.6\n",
                  open(CASE).read())
    case = tmp_path / "packed.toml"
    case.write_text(text.replace('script = "meshes/bed2d.py"', f'script = "{os.path.dirname(CASE)}/../meshes/bed2d.py"'))
    out = tmp_path / "out"
    s, _ = _check(out, _run(case, out, coarse=[o for o in COARSE if not o.startswith("initial.")]))
    assert s["solids_volume_initial"] == pytest.approx(0.6 * 0.15 * 0.5, rel=1e-12)


def test_sudden_doubling_of_the_inlet_velocity(tmp_path):
    """Half the window at 0.25 m/s, then a restart from its last checkpoint at 0.5 m/s."""
    first, second = tmp_path / "first", tmp_path / "second"
    _check(first, _run(CASE, first, end=WINDOW / 2))
    s, t = _check(second, _run(CASE, second, "inlet.superficial_velocity=0.5", end=WINDOW,
                               restart=first / "checkpoints"))
    assert s["status"] == "completed" and abs(t - WINDOW) < 1e-9, s["message"]
