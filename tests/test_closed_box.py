"""A closed box of rough spheres (yang2017, Johnson-Jackson, no-slip and free-slip walls, gravity):
solids volume conserved, bounds kept, and the same run on 1 and 2 ranks."""
import json
import os
import subprocess
import sys

SCRIPT = os.path.join(os.path.dirname(__file__), "mpi", "closed_box_run.py")
MPIRUN = os.path.join(os.path.dirname(sys.executable), "mpirun")


def _run(tmp_path, ranks):
    out = tmp_path / f"box-{ranks}.json"
    cmd = [sys.executable, SCRIPT, str(out)]
    if ranks > 1:
        cmd = [MPIRUN, "-n", str(ranks), *cmd]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(out.read_text())


def test_closed_box_conserves_and_matches_on_two_ranks(tmp_path):
    one, two = _run(tmp_path, 1), _run(tmp_path, 2)
    for d in (one, two):
        assert d["status"] == "completed" and d["steps"] >= 10
        assert abs(d["volume_final"] - d["volume_initial"]) <= 1e-10 * d["volume_initial"]
        assert d["bounds"]["eps_s"][0] >= 0.0 and d["bounds"]["theta_t"][0] > 0.0
    for k, v in one["norms"].items():
        assert abs(v - two["norms"][k]) <= 1e-8 * max(abs(v), 1e-300), k
