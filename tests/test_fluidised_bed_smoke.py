"""CI smoke of the bubbling bed (issue 4) on the Taylor-Hood family with its upwind viscosity
(coarse_bed.TAYLOR_HOOD; the case's own H(div)/DG family: tests/test_hdiv.py):
cases/fluidised_bed.toml on a coarse mesh (6 x 20 cells over the lower 0.5 m, bed 0.25 m) for 0.05 s. It must complete with the solids volume conserved
(nothing leaves: the net inflow is zero), eps_s in [0, eps_max), Theta_t >= theta_min and finite
output, and the bed must have been fluidised (expanded, and loosened below the frictional eps_min
somewhere), which the initial state is not; 1 and 2 ranks agree value by value over the first
0.01 s. The coarse bed also runs through the window (0.15-0.25 s) where the solids' grid-scale mode
above the bed surface stopped it before the upwind viscosity (docs/numerics.md). The 2 s run is a benchmark (benchmarks/bubbling_bed.py), not a test."""
import os
import subprocess

import numpy as np
import pytest
from coarse_bed import BIN, TAYLOR_HOOD, final_state, run_bed
from fields_by_place import assert_same_fields, values_by_place

#: 1 and 2 ranks, value by value: 10 x the case's snes_rtol = 1e-6 of each field's largest magnitude,
#: the most one more Newton iteration on one side could change (tests/test_closed_box.py; measured
#: over 0.01 s, 37 steps: 6.4e-12 for ln Theta_t, below 2e-12 for the others)
RTOL_RANKS = 1e-5


def _run(out, end, ranks=1):
    return run_bed(out, end, ranks, TAYLOR_HOOD)


_final = final_state


H0, EPS_BED, EPS_MIN_FRICTION = 0.25, 0.55, 0.5    # the coarse bed's height and packing; JJ's eps_min


def _fluidised(bed_height, eps_s, expansion):
    """A fluidised bed: expanded by more than ``expansion`` (relative) and somewhere inside its
    initial height looser than the frictional eps_min (its solids no longer in enduring contact).
    ``eps_s``: (cell centres, values) of the DG0 field."""
    x, e = eps_s
    inside = x[:, 1] < H0
    return bed_height > (1 + expansion) * H0 and e[inside].min() < EPS_MIN_FRICTION


def _initial_and_final_eps_s(out):
    """eps_s at t = 0 ([initial]: eps_s_bed below bed_height, 0 above) and at the end (the
    checkpoint), at the same cell centres."""
    _, f = _final(out)
    x, e = values_by_place(f["eps_s"])
    return (x, np.where(x[:, 1] <= H0, EPS_BED, 0.0)), (x, e[:, 0])


def test_coarse_bed_runs_conserving_and_within_bounds(tmp_path):
    s = _run(tmp_path, 0.05)
    assert s["status"] == "completed" and abs(s["t_reached"] - 0.05) < 1e-9, s.get("message")
    v0, v1 = s["solids_volume_initial"], s["solids_volume_final"]
    assert abs(v1 - v0) <= 1e-10 * v0 and abs(s["solids_volume_net_inflow"]) <= 1e-10 * v0
    assert 0.0 <= s["eps_s_min"] and s["eps_s_max"] < 0.62 and s["theta_t_min"] >= 1e-8 * (1 - 1e-5)
    _, f = _final(tmp_path)
    assert all(np.isfinite(fn.x.array).all() for fn in f.values())
    assert f["u_s"].x.array.std() > 0          # the bed moves
    xdmf = (tmp_path / "fields.xdmf").read_text()
    assert xdmf.count('<Time Value="') >= 6   # one dataset with every field at t = 0, 0.01, ..., 0.05 at least
    # the bed's history: fluidised at the end (measured: expanded 3.6 %, eps_s down to 0.47), not at
    # t = 0, where the pressure drop already equals the bed weight (the initial p is hydrostatic)
    h = s["history"]
    assert h["t"][0] == 0.0 and abs(h["t"][-1] - 0.05) < 1e-9 and len(set(map(len, h.values()))) == 1
    assert h["bed_height"][0] == pytest.approx(H0, rel=1e-12)
    # the stabilisations' shares at the same times (fem_tfm.shares): zero in the bed at rest, then not
    sh = s["stabilisation_shares"]
    assert sh["t"] == h["t"] and sh["bed"] == "cells with eps_s > 0.05"
    assert set(sh["history"]) == {"upwind_viscosity", "dilute_viscosity", "eps_coefficient_floor", "lagged_friction"}
    up = sh["history"]["upwind_viscosity"]
    for part in ("solids_stress", "theta_t_source"):
        assert len(up[part]["l2"]) == len(sh["t"]) and up[part]["l2"][0] == up[part]["max"][0] == 0.0
        top = sh["run_max"]["upwind_viscosity"][part]
        assert 0 < top["l2"] <= top["max"] and top["max"] == max(up[part]["max"]) and len(top["max_at"]) == 2
    assert max(sh["history"]["eps_coefficient_floor"]["solids_stress"]["max"]) == 0.0   # never in the bed
    initial, final = _initial_and_final_eps_s(tmp_path)
    assert not _fluidised(h["bed_height"][0], initial, 0.02)
    assert _fluidised(h["bed_height"][-1], final, 0.02), (h["bed_height"][-1], final[1].min())
    # the pictures of the run
    r = subprocess.run([os.path.join(BIN, "fem-tfm"), "plot", str(tmp_path)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    for name in ("eps_s.png", "u_s.png", "u_g.png", "p.png", "theta_t.png", "history.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # a time window past the run is a clear error, not a traceback
    r = subprocess.run([os.path.join(BIN, "fem-tfm"), "plot", str(tmp_path), "--from", "1.0"], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 2 and "no output" in r.stderr and "[1, inf]" in r.stderr, r.stderr[-2000:]


def test_coarse_bed_runs_through_the_first_eruption(tmp_path):
    """Without stabilisation.upwind_viscosity this bed failed at 0.175 s (0.24 s at best with
    grad-div), the oscillation growing above the surface; with it, it passes 0.3 s."""
    s = _run(tmp_path, 0.3)
    assert s["status"] == "completed" and abs(s["t_reached"] - 0.3) < 1e-9, s.get("message")
    v0 = s["solids_volume_initial"]
    assert abs(s["solids_volume_final"] - v0) <= 1e-10 * v0
    # the bound Theta_t >= 1e-8 holds to the case's Newton tolerance (snes_rtol = 1e-6)
    assert 0.0 <= s["eps_s_min"] and s["eps_s_max"] < 0.62 and s["theta_t_min"] >= 1e-8 * (1 - 1e-5)
    assert s["rejected_steps"] <= 0.05 * s["steps"]
    # fluidised (measured: expanded 19.6 %, eps_s down to 0.34), and the drag carries the bed: the
    # pressure drop within a few per cent of its weight long after the hydrostatic start
    h = s["history"]
    assert _fluidised(h["bed_height"][-1], _initial_and_final_eps_s(tmp_path)[1], 0.1)
    late = [p / w for t, p, w in zip(h["t"], h["pressure_drop"], h["bed_weight_per_area"]) if t >= 0.1]
    assert late and max(abs(r - 1) for r in late) < 0.05


def test_coarse_bed_one_and_two_ranks_agree(tmp_path):
    """The last checkpoints of a 1- and a 2-rank run, each read back on one rank (the mesh rebuilt
    from it, numbered differently), agree value by value at the same cell centres and nodes."""
    one, two = tmp_path / "one", tmp_path / "two"
    s1, s2 = _run(one, 0.01), _run(two, 0.01, ranks=2)
    assert s1["status"] == s2["status"] == "completed" and s1["steps"] == s2["steps"] and s2["ranks"] == 2
    (t1, f1), (t2, f2) = _final(one), _final(two)
    assert t1 == t2
    assert_same_fields({k: values_by_place(f) for k, f in f1.items()},
                       {k: values_by_place(f) for k, f in f2.items()}, RTOL_RANKS)
