"""A dolfinx problem with a wall model as nonlinear ds(wall) terms, solved by SNES on 1 and 2 ranks."""
import json
import os
import subprocess
import sys

import pytest

SCRIPT = os.path.join(os.path.dirname(__file__), "mpi", "wall_robin_problem.py")
MPIRUN = os.path.join(os.path.dirname(sys.executable), "mpirun")


def _run(tmp_path, ranks, model):
    out = tmp_path / f"{model}-{ranks}.json"
    cmd = [sys.executable, SCRIPT, str(out), model]
    if ranks > 1:
        cmd = [MPIRUN, "-n", str(ranks), *cmd]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(out.read_text())


@pytest.mark.parametrize("model", ["yang2017", "yang2017_smooth", "johnson_jackson"])
def test_wall_terms_same_on_one_and_two_ranks(tmp_path, model):
    one, two = _run(tmp_path, 1, model), _run(tmp_path, 2, model)
    assert one["ranks"] == 1 and two["ranks"] == 2
    for d in (one, two):
        assert d["reason"] > 0, d                      # SNES converged
        res = d["residuals"]
        assert res[-1] < 1e-10 * res[0]
    for key in ("u_wall", "theta_wall", "u_l2", "theta_l2", "shear_wall", "heat_flux_wall"):
        assert abs(one[key] - two[key]) <= 1e-10 * max(1.0, abs(one[key])), key
    assert one["iterations"] == two["iterations"]
    # the wall really acts: a partial slip between no slip (0) and free slip (1)
    assert 0.05 < one["u_wall"] < 0.99


def test_newton_converges_quadratically_with_the_exact_jacobian(tmp_path):
    """UFL's derivative of the nonlinear wall terms is the true Jacobian: the last Newton steps
    square the residual (a lagged or wrong Jacobian converges linearly)."""
    res = _run(tmp_path, 1, "yang2017")["residuals"]
    r = [x / res[0] for x in res]
    assert len(r) >= 4
    assert r[-2] < 1e-5 and r[-1] < 1e2 * r[-2] ** 1.8
