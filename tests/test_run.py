"""fem-tfm run: output, summary.json contract, and a killed run resumed from its checkpoint."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASE = os.path.join(ROOT, "tests", "cases", "closed_box.toml")
FEM_TFM = os.path.join(os.path.dirname(sys.executable), "fem-tfm")
CONTRACT = ["status", "t_reached", "steps", "rejected_steps", "newton_iterations_mean", "newton_iterations_max",
            "dofs", "ranks", "wall_time_s", "assembly_time_s", "solve_time_s", "jit_time_s",
            "solids_volume_initial", "solids_volume_final", "solids_volume_net_inflow", "eps_s_min",
            "eps_s_max", "theta_t_min"]


def _run(*args):
    r = subprocess.run([FEM_TFM, "run", CASE, *args], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    return r


def _final_fields(folder):
    from mpi4py import MPI

    from fem_tfm.output import read_checkpoint

    functions, t, step, _ = read_checkpoint(os.path.join(folder, "checkpoints"), MPI.COMM_SELF)
    return t, step, {k: f.x.array.copy() for k, f in functions.items()}


def test_run_writes_paraview_series_and_summary(tmp_path):
    out = tmp_path / "run"
    r = _run("--output", str(out), "--set", "output.every_n_steps=2")
    assert "completed" in r.stdout
    s = json.loads((out / "summary.json").read_text())
    assert all(k in s for k in CONTRACT) and s["status"] == "completed" and s["steps"] == 10
    assert abs(s["solids_volume_final"] - s["solids_volume_initial"]) <= 1e-10 * s["solids_volume_initial"]
    assert s["eps_s_min"] >= 0 and s["theta_t_min"] > 0 and s["ranks"] == 1
    # the time split: assembly (SNES callbacks) and linear algebra, inside the stepping loop
    assert 0 < s["assembly_time_s"] and 0 < s["solve_time_s"]
    assert s["assembly_time_s"] + s["solve_time_s"] + s["output_time_s"] <= s["wall_time_s"]
    xdmf = (out / "fields.xdmf").read_text()
    assert xdmf.count('<Time Value="') >= 6 and "eps_s" in xdmf and (out / "fields.h5").exists()


@pytest.mark.parametrize("scheme", ["bdf1", "bdf2"])
def test_killed_run_resumes_and_ends_where_an_uninterrupted_run_ends(tmp_path, scheme):
    """Restart from an intermediate checkpoint (as a killed run would) with dt growing (dt_max > dt),
    so the checkpoint must also carry the step size (and for BDF2 the state before and its step)."""
    from fem_tfm.output import list_checkpoints

    full, resumed = tmp_path / "full", tmp_path / "resumed"
    grow = ("--set", "time.dt_max=4e-3", "--set", "output.checkpoint_every=4", "--set", f"time.scheme={scheme}")
    _run("--output", str(full), *grow)
    older = list_checkpoints(str(full / "checkpoints"))[-2]        # the one before the end state
    assert int(older.rsplit("_", 1)[1]) < json.loads((full / "summary.json").read_text())["steps"]
    _run("--output", str(resumed), "--restart", str(older), *grow)
    t_full, step_full, a = _final_fields(full)
    t_res, step_res, b = _final_fields(resumed)
    assert t_res == t_full and step_res == step_full
    for k in a:
        np.testing.assert_allclose(b[k], a[k], rtol=1e-12, atol=1e-300, err_msg=k)
    s_full = json.loads((full / "summary.json").read_text())
    s_res = json.loads((resumed / "summary.json").read_text())
    assert s_res["steps"] == s_full["steps"] and s_res["status"] == "completed"
    assert [dt for _, dt in s_res["dt_history"]] == [dt for _, dt in s_full["dt_history"]]
    assert len({dt for _, dt in s_full["dt_history"]}) > 1          # dt did grow
