"""The paper's 3 mm bed (cases/pseudo2d_bed_3mm.toml, docs/paper-bed.md): `fem-tfm check` of every
wall-model variant, a 0.02 s run of a coarse version with each wall model (6 x 12 cells of 25 mm, a
0.15 m bed; about 20 s each on one core), and its U_mf against a hand solution of Ergun's equation.

What the runs must show, measured and not assumed: the solids volume is conserved, eps_s stays in
[0, eps_max) and Theta_r is a positive, finite field; the yang2017 walls supply Theta_r (Q_r > 0 at
every wall point, paper Eq. 32) where the Sinclair-Jackson walls are adiabatic, and the two give
different wall shear stresses and near-wall Theta_r; johnson_jackson is sinclair_jackson's wall (the
same phi and e, neither a Q_r) plus Johnson & Jackson's frictional wall stress p_f tan(delta_w), so
its wall shear stress is larger where the bed is dense and its fields differ; no-slip walls hold
u_s near 0 (weakly: the case's H(div) family imposes the tangential part by Nitsche's method) where
the others let the solids slip."""
import json
import math
import os
import subprocess
import tomllib

import numpy as np
import pytest
from coarse_bed import BIN, ROOT, final_state, run_bed
from fields_by_place import largest_difference, values_at, values_by_place

from fem_tfm.closures.drag import minimum_fluidisation_velocity

CASE = os.path.join(ROOT, "cases", "pseudo2d_bed_3mm.toml")
MODELS = ("yang2017", "sinclair_jackson", "johnson_jackson", "no_slip")
WIDTH, H0, CELL = 0.15, 0.15, 0.025
#: the coarse bed: 25 mm cells over 0.3 m, a 0.15 m bed; a first step of 5e-4 s growing after every
#: 2 easy steps, so that 0.02 s takes about 25 steps (the case's 1e-4 s start takes 90)
COARSE = [f"mesh.parameters.cell_size={CELL}", "mesh.parameters.height=0.3", f"initial.bed_height={H0}",
          "output.interval=0.01", "time.dt=5e-4", "time.grow_after=2"]
END = 0.02


def walls(model):
    return [f"walls.{w}.model={model}" for w in ("left_wall", "right_wall")]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """{model: (folder, summary)} of the coarse bed run to END with each wall model."""
    out = {}
    for m in MODELS:
        folder = tmp_path_factory.mktemp(m)
        out[m] = folder, run_bed(folder, END, overrides=walls(m), case=CASE, coarse=COARSE)
    return out


@pytest.mark.parametrize("model", MODELS)
def test_check_passes_with_each_wall_model(model):
    r = subprocess.run([os.path.join(BIN, "fem-tfm"), "check", CASE, *sum((["--set", s] for s in walls(model)), [])],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert f"wall left_wall  : {model}" in r.stdout and f"wall right_wall : {model}" in r.stdout
    assert "theta_r" in r.stdout and "kinetic theory rough" in r.stdout


def _fields(folder):
    """{name: (coordinates, values)} of the run's last checkpoint, Theta_t and Theta_r as Theta."""
    _, f = final_state(folder)
    out = {k: values_by_place(fn) for k, fn in f.items()}
    for k in ("theta_t", "theta_r"):
        x, s = out.pop(f"log_{k}")
        out[k] = x, np.exp(s)
    return out


def _at_walls(x):
    """The cell centres of the cells along the side walls (Theta and eps_s are cell values)."""
    return (x[:, 0] < CELL) | (x[:, 0] > WIDTH - CELL)


def _wall_velocity(folder):
    """u_s on the side walls at the facet midpoints below the bed surface (points, components): its
    tangential part is the solids' slip (H(div): u_s.n = 0 there is a dof, u_s.t is free or Nitsche's)."""
    _, f = final_state(folder)
    y = np.arange(CELL / 2, H0, CELL)
    pts = np.array([(x, yy) for x in (0.0, WIDTH) for yy in y])
    return values_at(f["u_s"], pts)


@pytest.mark.parametrize("model", MODELS)
def test_bed_runs_with_each_wall_model(runs, model):
    folder, s = runs[model]
    assert s["status"] == "completed" and abs(s["t_reached"] - END) < 1e-12, s.get("message")
    v0 = s["solids_volume_initial"]
    assert abs(s["solids_volume_final"] - v0) <= 1e-10 * v0 and s["solids_volume_net_inflow"] == 0.0
    # the DG0 eps_s may undershoot 0 by round-off in the empty freeboard (measured: -5e-26)
    eps_max = tomllib.loads(open(CASE).read())["particles"]["eps_max"]
    assert -1e-15 <= s["eps_s_min"] and s["eps_s_max"] < eps_max
    f = _fields(folder)
    x, theta_r = f["theta_r"]
    assert np.isfinite(theta_r).all() and theta_r.min() > 0
    bed = x[:, 1] < H0
    assert theta_r[bed].max() > theta_r[bed].min()          # it evolved from the uniform 1e-4 m^2/s^2
    assert np.isfinite(f["u_s"][1]).all() and np.abs(f["u_s"][1]).max() > 0


def _wall_file(folder):
    path = folder / "walls.json"
    return json.loads(path.read_text())["walls"] if path.exists() else {}


def test_wall_models_differ_at_the_wall(runs):
    yang, sj, jj, ns = (runs[m][0] for m in MODELS)
    wy, ws, wj = _wall_file(yang), _wall_file(sj), _wall_file(jj)
    assert set(wy) == set(ws) == set(wj) == {"left_wall", "right_wall"} and _wall_file(ns) == {}
    for name in wy:
        # the paper's walls are a source of Theta_r at every point (Eq. 32); the old ones are adiabatic
        assert all(min(q) > 0 for t, q in zip(wy[name]["times"], wy[name]["heat_flux_r"]) if t > 0)
        assert "heat_flux_r" not in ws[name] and "heat_flux_r" not in wj[name]
        # the wall shear stress along the wall at the end: measured 0.054 Pa (yang2017, mu = 0.1) against
        # 1.8 Pa (phi = 0.1) on the left wall
        s_yang, s_sj = np.abs(wy[name]["shear_stress"][-1]).mean(), np.abs(ws[name]["shear_stress"][-1]).mean()
        assert abs(s_yang - s_sj) > 0.5 * max(s_yang, s_sj), (name, s_yang, s_sj)
    fy, fs, fj = (_fields(r) for r in (yang, sj, jj))
    # johnson_jackson is sinclair_jackson's collisional wall plus the frictional wall stress p_f
    # tan(delta_w) (wall_friction = 0.1): a larger wall shear stress where the bed is dense (measured
    # 21 Pa against 3.4 Pa along the left wall below 0.8 H0), and other fields (u_s: by 0.005 m/s, 3 %
    # of its largest value; the equations of (b) and (c) were the same before wall_friction)
    for name in wy:
        dense = np.array(wj[name]["points"])[:, 1] < 0.8 * H0
        s_jj, s_sj = (np.abs(np.array(w[name]["shear_stress"][-1]))[dense].mean() for w in (wj, ws))
        assert s_jj > 2 * s_sj, (name, s_jj, s_sj)
    diff, scale = largest_difference(fs, fj)["u_s"]
    assert diff > 0.01 * scale, (diff, scale)
    # Theta_t and Theta_r in the cells along the walls in the bed (mean): measured 7.0e-5 and 4.2e-5
    # m^2/s^2 with yang2017, 1.2e-4 and 3.9e-5 with sinclair_jackson, whose wall supplies Theta_t (its
    # Q_t, +0.28 W/m^2 along the left wall, where yang2017's is a sink, -1.8e-4 W/m^2); the interior's
    # 6.8e-5 and 4.2e-5 with either
    x, _ = fy["theta_r"]
    wall, bed = _at_walls(x), x[:, 1] < 0.8 * H0
    for k in ("theta_t", "theta_r"):
        (xa, a), (xb, b) = fy[k], fs[k]
        assert np.allclose(xa, x) and np.allclose(xb, x)
        near = a[wall & bed].mean(), b[wall & bed].mean()
        assert abs(near[0] - near[1]) > 0.03 * max(near), (k, near)
    # the vertical solids velocity on the walls: the solids slip along the partial-slip walls; no-slip
    # holds it near zero, weakly (Nitsche's penalty on the 25 mm cells): measured max 0.16 m/s with
    # yang2017 and sinclair_jackson, 0.015 m/s with no_slip
    top = {m: np.abs(_wall_velocity(runs[m][0])[:, 1]).max() for m in MODELS}
    assert min(top["yang2017"], top["sinclair_jackson"]) > 0.05, top
    assert top["no_slip"] < 0.2 * min(top["yang2017"], top["sinclair_jackson"]), top


def test_minimum_fluidisation_velocity_against_ergun_by_hand():
    """The case's U_mf (its drag law's 1-D force balance) against Ergun's equation at eps_mf solved by
    hand, 150 (1 - e) Re/e^3 + 1.75 Re^2/e^3 = Ar (e the voidage, Re = rho_g d U/mu_g): the project's
    Ergun law gives it to the regularising slip's 1e-9, the case's blend within 1 % (its 1 - w = 3e-3 of
    Wen-Yu), and Wen & Yu's correlation Re = sqrt(33.7^2 + 0.0408 Ar) - 33.7 lies within 10 % (it
    does not know eps_mf; measured 4.7 % below); the committed docs number is what the code gives."""
    case = tomllib.loads(open(CASE).read())
    pa, gas = case["particles"], case["gas"]
    d, rho_s, rho_g, mu_g = pa["d"], pa["rho_s"], gas["rho_g"], gas["mu_g"]
    g, eps_s = math.hypot(*case["physics"]["gravity"]), case["initial"]["eps_s_bed"]
    e = 1 - eps_s
    ar = d ** 3 * rho_g * (rho_s - rho_g) * g / mu_g ** 2
    a, b = 1.75 / e ** 3, 150 * (1 - e) / e ** 3
    hand = (math.sqrt(b * b + 4 * a * ar) - b) / (2 * a) * mu_g / (rho_g * d)
    assert minimum_fluidisation_velocity("ergun", eps_s, rho_s, rho_g, mu_g, d, g) == pytest.approx(hand, rel=1e-8)
    ours = minimum_fluidisation_velocity(case["closures"]["drag"], eps_s, rho_s, rho_g, mu_g, d, g)
    assert ours == pytest.approx(hand, rel=1e-2)
    wen_yu = (math.sqrt(33.7 ** 2 + 0.0408 * ar) - 33.7) * mu_g / (rho_g * d)
    assert ours == pytest.approx(wen_yu, rel=0.1)
    data = json.loads(open(os.path.join(ROOT, "docs", "data", "paper-bed.json")).read())["data"]
    assert data["u_mf"][case["closures"]["drag"]] == pytest.approx(ours, rel=1e-12)
    assert data["superficial_velocity"] == case["inlet"]["superficial_velocity"]


def test_the_study_script_runs_resumes_and_draws_the_models_side_by_side(tmp_path):
    """benchmarks/paper_bed_study.py on the coarse bed with two wall models to 0.02 s: both runs
    complete, are averaged over [0.01, 0.02] s and drawn together; run again, it reruns nothing
    (the runs' summaries untouched) and reports the same runs."""
    script = os.path.join(ROOT, "benchmarks", "paper_bed_study.py")
    out = tmp_path / "study"
    cmd = [os.path.join(BIN, "python"), script, "--out", str(out), "--ranks", "1", "--end-time", str(END),
           "--models", "yang2017,no_slip", "--average-from", "0.01", "--average-arg=--batches=2",
           "--average-arg=--heights=0.05,0.1", "--average-arg=--bands=0,0.1,0.2",
           *sum((["--set", s] for s in COARSE + ["output.interval=0.002"]), [])]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    first = json.loads((out / "paper_bed_study.json").read_text())
    for m in ("yang2017", "no_slip"):
        row = first["models"][m]
        assert row["status"] == "completed" and row["t_reached"] == pytest.approx(END)
        assert row["averaged"] == [0.01, pytest.approx(END)] and (out / m / "averages.json").exists()
        assert tomllib.loads((out / m / "case.toml").read_text())["walls"]["left_wall"]["model"] == m
    assert (out / "figures" / "averages_theta_r_map.png").stat().st_size > 0
    findings = json.loads((out / "paper_bed_findings.json").read_text())
    assert set(findings["measures"]) == {"yang2017", "no_slip"} and len(findings["findings"]) == 9
    kept = {m: os.stat(out / m / "summary.json").st_mtime_ns for m in ("yang2017", "no_slip")}
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "fem-tfm run" not in r.stdout and {m: os.stat(out / m / "summary.json").st_mtime_ns for m in kept} == kept
    assert json.loads((out / "paper_bed_study.json").read_text())["models"] == first["models"]
