"""fem-tfm study (fem_tfm.study): a tiny study on the closed box killed after its first member and
resumed without rerunning it; a failing member reported and left out of the fits; bad study
files refused before anything runs, naming the key, the value and what is allowed."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from fem_tfm.errors import InputError
from fem_tfm.study import load_study

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASE = os.path.join(ROOT, "tests", "cases", "closed_box.toml")
ENV = {**os.environ, "PYTHONPATH": ROOT, "OMP_NUM_THREADS": "1"}


def _study(tmp_path, body, name="tiny.toml"):
    path = tmp_path / name
    path.write_text(f'[study]\ncase = "{CASE}"\nfolder = "{tmp_path / "out"}"\n' + body)
    return str(path)


TINY = """reference = "richardson"
[common]
"time.end_time" = 0.02
"output.checkpoint_every" = 1
[ladder]
"mesh.parameters.cell_size" = [0.01, 0.0025, 0.005]
[observables.theta_t_min]
observable = "summary_value"
key = "theta_t_min"
"""


def _cli(*args):
    return [sys.executable, "-m", "fem_tfm.cli", *args]


def _summary(folder):
    with open(os.path.join(folder, "summary.json")) as fh:
        return json.load(fh)


def test_a_killed_study_resumes_without_rerunning_completed_members(tmp_path):
    study = _study(tmp_path, TINY)
    out = tmp_path / "out"
    first, second = out / "cell_size_0.01", out / "cell_size_0.0025"
    # its own session: the SIGTERM below and whatever its process tree does with it stay out of pytest's group
    proc = subprocess.Popen(_cli("study", study), env=ENV, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:   # kill the study once its first member has completed
        if (first / "summary.json").exists() and _summary(first).get("status") == "completed":
            break
        time.sleep(0.05)
    else:
        proc.kill()
        pytest.fail("the first member did not complete: " + proc.communicate()[0][-3000:])
    while time.monotonic() < deadline:   # ... and its second is stepping (a checkpoint every step)
        if (second / "summary.json").exists() and _summary(second).get("steps", 0) >= 2:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)
    log = proc.communicate(timeout=120)[0]
    assert proc.returncode == 130, log[-3000:]
    assert _summary(second)["status"] == "interrupted"
    with open(out / "study.json") as fh:      # written on the way out: what the study has so far
        partial = json.load(fh)
    assert not partial["complete"]
    assert [m["status"] for m in partial["members"]] == ["completed", "interrupted", "pending"]
    assert not (out / "cell_size_0.005" / "summary.json").exists(), "the study went on after SIGTERM"
    kept = {f: os.stat(first / f).st_mtime_ns for f in ("summary.json", "run.log", "case.toml")}
    run_id = _summary(first)["run_id"]
    second_id = _summary(second)["run_id"]

    r = subprocess.run(_cli("study", study), env=ENV, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "member 1/3 cell_size_0.01 (h = 0.01): completed before, not rerun" in r.stdout
    assert {f: os.stat(first / f).st_mtime_ns for f in kept} == kept      # not touched
    with open(out / "study.json") as fh:
        result = json.load(fh)
    assert result["complete"] and [m["status"] for m in result["members"]] == ["completed"] * 3
    by_name = {m["name"]: m for m in result["members"]}
    assert by_name["cell_size_0.01"]["action"] == "reused" and by_name["cell_size_0.01"]["run_id"] == run_id
    assert "member 2/3 cell_size_0.0025 (h = 0.0025): continuing from its checkpoint" in r.stdout
    assert by_name["cell_size_0.0025"]["action"] == "restarted"          # the same run, continued
    assert by_name["cell_size_0.0025"]["run_id"] == second_id and by_name["cell_size_0.0025"]["restarts"] >= 1
    for m in result["members"]:    # each member's value is its own summary.json's, and it ran to the end
        s = _summary(m["folder"])
        assert s["status"] == "completed" and s["t_reached"] == pytest.approx(0.02)
        assert m["observables"]["theta_t_min"]["value"] == s["theta_t_min"]
        assert m["dofs"] == s["dofs"] and m["wall_time_s"] == s["wall_time_s"]
    # the convergence entry is Celik's of the three values, coarse to fine by h (not file order)
    from fem_tfm.study.convergence import three_grid
    fine_to_coarse = ("cell_size_0.0025", "cell_size_0.005", "cell_size_0.01")
    f = [by_name[n]["observables"]["theta_t_min"]["value"] for n in fine_to_coarse]
    expected = three_grid((0.0025, 0.005, 0.01), f)
    got = result["observables"]["theta_t_min"]
    assert got["convergence"][0]["members"] == ["cell_size_0.0025", "cell_size_0.005", "cell_size_0.01"]
    assert got["convergence"][0]["p"] == pytest.approx(expected["p"])
    if expected["extrapolate"] is not None:
        assert got["reference"] == pytest.approx(expected["extrapolate"])
        err = by_name["cell_size_0.01"]["observables"]["theta_t_min"]["error"]
        assert err == pytest.approx(f[2] - expected["extrapolate"])
    for p in result["pictures"]:
        assert os.path.getsize(p) > 1000


def test_a_failing_member_is_reported_and_left_out_of_the_fits(tmp_path):
    body = TINY.replace('"time.end_time" = 0.02', '"time.end_time" = 0.003').replace(
        'reference = "richardson"', 'reference = "finest"')
    body += ('[members.broken]\n"mesh.parameters.cell_size" = 0.004\n"solver.snes_max_it" = 1\n'
             '"solver.snes_rtol" = 1e-30\n"solver.snes_atol" = 1e-300\n"time.dt_min" = 1e-3\n')
    study = _study(tmp_path, body)
    r = subprocess.run(_cli("study", study), env=ENV, capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stdout[-3000:] + r.stderr[-3000:]
    assert "1 of 4 members did not complete (left out of the fits): broken" in r.stderr
    with open(tmp_path / "out" / "study.json") as fh:
        result = json.load(fh)
    status = {m["name"]: m["status"] for m in result["members"]}
    assert status == {"cell_size_0.01": "completed", "cell_size_0.0025": "completed",
                      "cell_size_0.005": "completed", "broken": "failed"}
    conv = result["observables"]["theta_t_min"]["convergence"]
    assert len(conv) == 1 and "broken" not in conv[0]["members"]
    assert result["observables"]["theta_t_min"]["note"] == "the finest member, cell_size_0.0025"
    # a rerun keeps the failed member as it is (deterministic), unless --retry-failed
    r = subprocess.run(_cli("study", study), env=ENV, capture_output=True, text=True, timeout=300)
    assert r.returncode == 1 and "broken (h = 0.004): failed before, not rerun" in r.stdout
    broken = _summary(tmp_path / "out" / "broken")["run_id"]
    r = subprocess.run(_cli("study", study, "--retry-failed"), env=ENV, capture_output=True, text=True, timeout=300)
    assert r.returncode == 1 and "broken (h = 0.004): failed before: running it again" in r.stdout
    assert "cell_size_0.01 (h = 0.01): completed before, not rerun" in r.stdout
    assert _summary(tmp_path / "out" / "broken")["run_id"] != broken        # a new run in its folder


@pytest.mark.parametrize("body, key, value, allowed", [
    (TINY.replace("cell_size\" =", "cel_size\" ="), "mesh.parameters.cel_size", 0.01,
     "(in study member cel_size_0.01)"),
    (TINY.replace('"summary_value"', '"no_such"'), "observables.theta_t_min.observable", "no_such", "summary_value"),
    (TINY.replace('"richardson"', '"nearest"'), "study.reference", "nearest", "finest, richardson, external"),
    (TINY.replace("[0.01, 0.0025, 0.005]", "[0.01, 0.005]"), "ladder", 2, "at least 3 members"),
    (TINY.replace('key = "theta_t_min"', 'key = "theta_t_min"\nwhere = 1'), "observables.theta_t_min.where", 1,
     "a parameter of summary_value: key"),
    (TINY.replace('"richardson"', '"external"'), "reference_values", [], "missing: theta_t_min"),
    (TINY + "[extra]\na = 1\n", "extra", {"a": 1}, "a table of a study file"),
    (TINY.replace("[0.01, 0.0025, 0.005]", "[0.01, -0.005, 0.005]"), "mesh.parameters.cell_size", -0.005,
     "in study member cell_size_-0.005"),
    (TINY.replace("[0.01, 0.0025, 0.005]", "[0.01, 0.01, 0.005]"), "members", "cell_size_0.01", "distinct"),
])
def test_bad_study_files_are_refused_naming_key_value_and_allowed(tmp_path, body, key, value, allowed):
    with pytest.raises(InputError) as err:
        load_study(_study(tmp_path, body))
    assert err.value.key == key and allowed in err.value.allowed
    if value is not None:
        assert err.value.value == value
    assert not (tmp_path / "out").exists()           # nothing ran


def test_the_cli_prints_the_error_and_exits_2(tmp_path):
    r = subprocess.run(_cli("study", _study(tmp_path, TINY.replace('"summary_value"', '"no_such"'))), env=ENV,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.startswith("fem-tfm: error: invalid observables.theta_t_min.observable = "
                                                     "'no_such': allowed one of")


def test_the_example_study_on_two_ranks_measures_what_one_rank_does(tmp_path):
    """cases/studies/closed_box_h.toml under mpirun -n 2 and serially (each in its own working
    folder): the same members, values and observed order."""
    study = os.path.join(ROOT, "cases", "studies", "closed_box_h.toml")
    results = {}
    for ranks in (1, 2):
        cwd = tmp_path / f"ranks{ranks}"
        cwd.mkdir()
        cmd = _cli("study", study)
        if ranks > 1:
            cmd = [os.path.join(os.path.dirname(sys.executable), "mpirun"), "-n", "2", *cmd]
        r = subprocess.run(cmd, cwd=cwd, env=ENV, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
        with open(cwd / "results" / "studies" / "closed_box_h" / "study.json") as fh:
            results[ranks] = json.load(fh)
    one, two = results[1], results[2]
    assert two["ranks"] == 2 and [m["ranks"] for m in two["members"]] == [2, 2, 2]
    for a, b in zip(one["members"], two["members"]):
        assert a["name"] == b["name"] and a["dofs"] == b["dofs"] and a["steps"] == b["steps"]
        assert b["observables"]["theta_t_min"]["value"] == pytest.approx(a["observables"]["theta_t_min"]["value"],
                                                                         rel=1e-8)
    p1, p2 = (r["observables"]["theta_t_min"]["observed_order"] for r in (one, two))
    assert p1 is not None and p2 == pytest.approx(p1, rel=1e-5)
