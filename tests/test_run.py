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
    # the closed box's freeboard viscosity (its only stabilisation term), reported at each output
    assert "stabilisation shares over the bed, largest L2: dilute_viscosity solids_stress" in r.stdout
    assert len(s["stabilisation_shares"]["history"]["dilute_viscosity"]["theta_t_source"]["l2"]) == 6
    assert all(k in s for k in CONTRACT) and s["status"] == "completed" and s["steps"] == 10
    assert abs(s["solids_volume_final"] - s["solids_volume_initial"]) <= 1e-10 * s["solids_volume_initial"]
    assert s["eps_s_min"] >= 0 and s["theta_t_min"] > 0 and s["ranks"] == 1
    # the time split: assembly (SNES callbacks) and linear algebra, inside the stepping loop
    assert 0 < s["assembly_time_s"] and 0 < s["solve_time_s"]
    assert s["assembly_time_s"] + s["solve_time_s"] + s["output_time_s"] <= s["wall_time_s"]
    # the same split in CPU seconds of this (one-threaded) process: never more than its wall seconds
    assert 0 < s["assembly_cpu_time_s"] <= 1.05 * s["assembly_time_s"] + 0.01
    assert 0 < s["solve_cpu_time_s"] <= 1.05 * s["solve_time_s"] + 0.01
    xdmf = (out / "fields.xdmf").read_text()
    assert xdmf.count('<Time Value="') >= 6 and "eps_s" in xdmf and (out / "fields.h5").exists()


@pytest.mark.parametrize("scheme", ["bdf1", "bdf2"])
def test_killed_run_resumes_and_ends_where_an_uninterrupted_run_ends(tmp_path, scheme):
    """Restart from an intermediate checkpoint (as a killed run would) with dt growing (dt_max > dt)
    every third step, so the checkpoint must also carry the step size and the count of easy steps
    since dt last grew (and for BDF2 the state before and its step)."""
    from fem_tfm.output import list_checkpoints

    full, resumed = tmp_path / "full", tmp_path / "resumed"
    grow = ("--set", "time.dt_max=4e-3", "--set", "output.checkpoint_every=5", "--set", f"time.scheme={scheme}",
            "--set", "time.grow_after=3")   # the count of easy steps must travel with the checkpoint too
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


def test_output_interval_writes_at_the_first_step_past_each_multiple(tmp_path):
    """output.interval: an adaptive run writes by simulated time, not by step count, and a restart
    goes on with the same output times."""
    import re

    from fem_tfm.output import list_checkpoints

    out = tmp_path / "run"
    _run("--output", str(out), "--set", "output.interval=0.0025", "--set", "time.dt=7e-4",
         "--set", "output.checkpoint_every=5")
    def times_of(xdmf):   # one grid per output time
        return list(dict.fromkeys(float(t) for t in re.findall(r'<Time Value="([^"]+)"', xdmf.read_text())))

    times = times_of(out / "fields.xdmf")
    steps = np.arange(1, 16) * 7e-4
    expected = [0.0] + [steps[steps >= k * 0.0025 * (1 - 1e-9)][0] for k in (1, 2, 3)] + [0.01]
    np.testing.assert_allclose(times, expected, rtol=1e-9)
    part, resumed = tmp_path / "part", tmp_path / "resumed"      # a run stopped at 0.005 s, then resumed
    _run("--output", str(part), "--end-time", "0.005", "--set", "output.interval=0.0025", "--set", "time.dt=7e-4")
    last = list_checkpoints(str(part / "checkpoints"))[-1]
    _run("--output", str(resumed), "--restart", last, "--end-time", "0.01")   # the checkpoint has the rest
    later = times_of(resumed / "fields.xdmf")
    np.testing.assert_allclose(later, [0.005, 0.005 + 4 * 7e-4, 0.01], rtol=1e-9)


def _failed_newton_diagnosis(out, ranks):
    """(equation, share in %, x, y) of the message of a run whose first Newton solve fails."""
    import re

    cmd = [FEM_TFM, "run", CASE, "--output", str(out), "--set", "solver.snes_max_it=1", "--set", "time.adaptive=false"]
    if ranks > 1:
        cmd = [os.path.join(os.path.dirname(sys.executable), "mpirun"), "-n", str(ranks), *cmd]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    s = json.loads((out / "summary.json").read_text())
    assert r.returncode != 0 and s["status"] == "failed" and s["rejected_steps"] == 1, r.stdout[-2000:]
    m = re.search(r"SNES diverged \(reason -5\) after 1 iterations, largest residual in the (\w+) equation "
                  r"\((\d+) % of the norm\), at \(([-\d.e]+), ([-\d.e]+)\)", s["message"])
    assert m, s["message"]
    return m.group(1), int(m.group(2)), float(m.group(3)), float(m.group(4))


def test_a_failed_newton_solve_says_which_equation_and_where_the_same_on_one_and_two_ranks(tmp_path):
    """A step whose Newton solve fails is reported with the balance law of the largest residual
    and the place of its largest entry; 2 ranks report what 1 rank reports."""
    one = _failed_newton_diagnosis(tmp_path / "one", 1)
    equation, share, x, y = one
    assert equation in ("eps_s", "u_s", "theta_t", "theta_r") and 0 < share <= 100
    assert 0 <= x <= 0.02 and 0 <= y <= 0.04   # inside the box
    assert _failed_newton_diagnosis(tmp_path / "two", 2) == one


def test_a_run_killed_before_its_first_output_leaves_a_summary(tmp_path):
    """summary.json is written before the first step ("running") and after every rejected step,
    so a run killed early still says where it was."""
    import time

    proc = subprocess.Popen([FEM_TFM, "run", CASE, "--output", str(tmp_path), "--set", "time.end_time=10",
                             "--set", "output.every_n_steps=100000"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        while not (tmp_path / "summary.json").exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
    finally:
        proc.kill()
        proc.wait()
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "running" and s["dofs"] > 0 and s["t_reached"] < 10
