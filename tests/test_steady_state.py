"""A steady state that is not one (fem_tfm.steady): the smooth-sphere shear flow with yang2017 walls
of friction mu = 0.5 below its critical mu_crit (e_p = e = ep = 0.9, mean eps_s 0.4) has no steady
solution; its pseudo-time march freezes at Theta = theta_min, where the residual test alone would
pass. fem-tfm run must end as no_steady_state, exit 3, naming mu and mu_crit; mu_crit comes from
the independent 1-D reference (fem_tfm.verification.shear_flow), computed here on its own."""
import json
import os
import re

from test_interrupt import _run

from fem_tfm.case import load_case
from fem_tfm.verification.shear_flow import shear_flow_from_case
from fem_tfm.verification.shear_flow_problem import ShearFlowError

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASE = os.path.join(ROOT, "cases", "shear_flow.toml")
NO_STEADY = ["closures.kinetic_theory=smooth", "particles.e_p=0.9", "initial.eps_s=0.4",
             "mesh.parameters.cells=100"] + [f"walls.{w}.{k}=" + v for w in ("top", "bottom")
                                             for k, v in (("mu", "0.5"), ("e", "0.9"), ("ep", "0.9"))]


def test_a_shear_flow_below_the_critical_wall_friction_has_no_steady_state(tmp_path):
    try:      # the reference refuses the case, naming mu_crit > mu
        shear_flow_from_case(load_case(CASE, NO_STEADY))
        raise AssertionError("the reference found a steady state")
    except ShearFlowError as err:
        mu_crit = float(re.search(r"mu_crit = ([\d.]+)", str(err)).group(1))
    assert mu_crit > 0.5
    args = [a for o in NO_STEADY for a in ("--set", o)]
    r = _run(1, CASE, "--output", str(tmp_path), *args, rc=3)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "no_steady_state", s["message"]
    assert "pinned at discretisation.theta_min" in s["message"] and "mu = 0.5" in s["message"]
    assert f"mu_crit = {mu_crit:.5g}" in s["message"] and s["message"] in r.stdout
    profile = json.loads((tmp_path / "profile.json").read_text())   # the frozen layer itself
    assert max(profile["theta_t"]) < 2e-8
