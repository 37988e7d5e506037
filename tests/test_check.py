"""``fem-tfm check`` is a full preview, with the checks of ``fem-tfm run`` (fem_tfm/preview.py), and a
case copied anywhere finds its mesh: a built-in one by name (the scripts ship with the package) or
its own script next to it. Every refusal names the key, the value and the allowed range, and check
and run refuse with the same line, run before it compiles anything."""
import math
import os
import shutil
import subprocess
import sys
import zipfile

import pytest

from fem_tfm.case import load_case
from fem_tfm.cli import main
from fem_tfm.errors import InputError
from fem_tfm.mesh import case_mesh
from fem_tfm.preview import run_end_time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BED = os.path.join(ROOT, "cases", "fluidised_bed.toml")
SHEAR = os.path.join(ROOT, "cases", "shear_flow.toml")
BOX = os.path.join(ROOT, "tests", "cases", "closed_box.toml")
BOX3D = os.path.join(ROOT, "tests", "cases", "closed_box3d.toml")

# a column whose right wall leans: (0, 0), (W, 0), (0.8 W, H), (0, H)
SLANTED = '''
PARAMETERS = {"width": (float, 0.02), "height": (float, 0.04), "cell_size": (float, 0.01)}
BOUNDARIES = ("inlet", "outlet", "left_wall", "right_wall")


def build(model, width=0.02, height=0.04, cell_size=0.01):
    import gmsh
    p = [model.geo.addPoint(x, y, 0.0, cell_size) for x, y in
         ((0, 0), (width, 0), (0.8 * width, height), (0, height))]
    lines = [model.geo.addLine(p[i], p[(i + 1) % 4]) for i in range(4)]
    s = model.geo.addPlaneSurface([model.geo.addCurveLoop(lines)])
    model.geo.synchronize()
    for tag, name in zip(lines, ("inlet", "right_wall", "outlet", "left_wall")):
        model.addPhysicalGroup(1, [tag], name=name)
    model.addPhysicalGroup(2, [s], name="box")
    model.mesh.generate(2)
'''


def cli(capsys, *argv):
    """(exit code, stdout, stderr) of fem-tfm in this process."""
    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def slanted_case(tmp_path, wall_model):
    (tmp_path / "slanted.py").write_text(SLANTED)
    text = open(BOX).read().replace('script = "bed2d"', 'script = "slanted.py"')
    text = text.replace("width = 0.02\nheight = 0.04\ncell_size = 0.005\nstructured = true\n",
                        "width = 0.02\nheight = 0.04\ncell_size = 0.01\n")
    text = text.replace('[walls.right_wall]\nmodel = "johnson_jackson"', f'[walls.right_wall]\nmodel = "{wall_model}"')
    assert 'script = "slanted.py"' in text and f'model = "{wall_model}"' in text
    path = tmp_path / "slanted.toml"
    path.write_text(text)
    return str(path)


# --------------------------------------------------------------------------------------------
# the preview


def test_check_previews_the_bed(capsys):
    rc, out, err = cli(capsys, "check", BED)
    assert rc == 0 and err == "", err
    nx, ny = round(0.15 / 0.015), round(1.0 / 0.015)          # structured bed2d: round(W/h) x round(H/h)
    edges, cells = nx * (ny + 1) + ny * (nx + 1), nx * ny
    # the case's hdiv_dg family: u_s, u_g BDM_1 (two normal moments per edge), eps_s, theta_t, p DG0
    dofs = 2 * (2 * edges) + 3 * cells
    h = math.hypot(0.15 / nx, 1.0 / ny)                       # the cell diagonal
    assert f"{cells} quadrilateral cells, diameter {h:.3g} .. {h:.3g} m, x 0 .. 0.15, y 0 .. 1 m" in out, out
    assert f"unknowns  : eps_s, u_s, theta_t, u_g, p_g: {dofs} dofs (hdiv_dg: u BDM_1, p and eps_s DG0, Theta DG0)" in out
    assert "built-in mesh bed2d (width = 0.15, height = 1.0, cell_size = 0.015, structured = true)" in out
    assert "initial   : eps_s = 0.55 below y = 0.5 m, 0 above" in out
    assert ("stabilise : dilute_viscosity = 0.001, gradient_jump = 1.0, eps_coefficient_floor = 0.0001, "
            "lagged_friction = true (not in the model") in out
    assert "time      : t = 0 -> 2 s, bdf1, dt = 0.0002 s adaptive in [2e-07, 0.002] s by iterations, at least 1000 steps" in out
    assert "every 0.01 s (200 outputs); checkpoint every 500 steps" in out
    assert ("boundaries: inlet inlet (gas at U = 0.25 m/s), left_wall wall (no_slip), outlet outlet (p = 0 Pa), "
            "right_wall wall (no_slip)") in out
    assert "wall left_wall  : no_slip (no wall terms), reads velocity = [0.0, 0.0]" in out


def test_check_previews_the_shear_flow(capsys):
    rc, out, err = cli(capsys, "check", SHEAR)
    assert rc == 0 and err == "", err
    cells, vertices = 400, 401
    dofs = 2 * (vertices + cells) + 2 * vertices + cells     # u_s P2 (2 components), theta_t, theta_r P1, eps_s DG0
    assert f"{cells} interval cells" in out and f"{dofs} dofs" in out, out
    assert "steady    : pseudo-time from dt = 1e-05 s" in out and "at most 400 steps" in out
    assert ('wall top    : yang2017 (nonlinear ds terms), reads mu = 0.6, e = 0.97, beta = 0.33, '
            'omega_bar = "correlation", velocity = [1.0, 0.0]') in out


# --------------------------------------------------------------------------------------------
# a copied case


def test_a_copied_case_works_from_another_folder(tmp_path, monkeypatch):
    """cases/fluidised_bed.toml copied to a folder of its own, checked and its mesh loaded from
    another working directory (the repository root on PYTHONPATH stands in for the installed
    package; the wheel test below checks that the package ships the scripts)."""
    (tmp_path / "copy").mkdir()
    (tmp_path / "elsewhere").mkdir()
    copy = tmp_path / "copy" / "bed.toml"
    shutil.copy(BED, copy)
    env = dict(os.environ, PYTHONPATH=ROOT)
    r = subprocess.run([sys.executable, "-m", "fem_tfm", "check", str(copy)], cwd=tmp_path / "elsewhere",
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0 and f"{copy}: valid" in r.stdout, r.stderr
    monkeypatch.chdir(tmp_path / "elsewhere")
    case = load_case(copy)
    assert case.mesh.script == "bed2d"
    tagged = case_mesh(case)
    assert tagged.cells() == 10 * 67 and tagged.boundaries == ["inlet", "left_wall", "outlet", "right_wall"]


def test_the_distribution_ships_the_mesh_scripts(tmp_path):
    """A wheel built from pyproject.toml holds the package meshes with every built-in script."""
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(os.path.join(ROOT, name), src / name)
    for package in ("fem_tfm", "forms", "meshes"):
        shutil.copytree(os.path.join(ROOT, package), src / package,
                        ignore=shutil.ignore_patterns("__pycache__"))
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index",
                        "-q", "-w", str(tmp_path / "wheel"), str(src)], capture_output=True, text=True, timeout=300)
    if r.returncode != 0 and "No module named" in r.stderr:
        pytest.skip("pip or setuptools missing: " + r.stderr.strip().splitlines()[-1])
    assert r.returncode == 0, r.stderr[-2000:]
    (wheel,) = (tmp_path / "wheel").iterdir()
    names = set(zipfile.ZipFile(wheel).namelist())
    import meshes

    assert {f"meshes/{n}.py" for n in meshes.BUILTIN} | {"meshes/__init__.py"} <= names, sorted(names)


# --------------------------------------------------------------------------------------------
# check and run refuse the same cases, with the same line, before any solve


REFUSED = [
    ("a region as a wall", BED, ["--set", "walls.bed.model=free_slip"],
     "invalid walls.bed = 'bed': allowed a boundary of the mesh: inlet, outlet, left_wall, right_wall"),
    ("an end time before the start", BED, ["--end-time", "-1"],
     "invalid --end-time = -1.0: allowed (0, inf) s: after the start time t = 0 s"),
    ("a bed taller than the column", BED, ["--set", "initial.bed_height=2.0", "--end-time", "0.0002"],
     "invalid initial.bed_height = 2.0: allowed (0, 1] m: inside the column (the mesh spans y = 0 .. 1 m)"),
    ("yang2017 with mu >= 2", BOX, ["--set", "walls.left_wall.mu=5", "--end-time", "0.001"],
     "invalid walls.left_wall.mu = 5.0: allowed [0, 2) for the yang2017 wall model with omega_bar = "
     "'correlation' (V_t = (1 - mu/2) u_t); any mu >= 0 with omega_bar = 'zero'"),
    ("gravity of another dimension", BOX3D, ["--set", "physics.gravity=[0, -9.81]", "--set",
                                             "walls.left_wall.velocity=[0, 0]", "--set",
                                             "walls.front_wall.velocity=[0, 0]", "--end-time", "0.001"],
     "invalid physics.gravity = [0.0, -9.81]: allowed 3 components for the 3-D mesh of mesh.script = 'bed3d'"),
    ("an end time with a steady case", SHEAR, ["--end-time", "1"],
     "invalid --end-time = 1.0: allowed not given with physics.steady = true"),
]


@pytest.mark.parametrize("case, args, message", [r[1:] for r in REFUSED], ids=[r[0] for r in REFUSED])
def test_check_and_run_refuse_alike(tmp_path, capsys, case, args, message):
    rc, out, err = cli(capsys, "check", case, *args)
    assert rc == 2 and err.startswith("fem-tfm: error: " + message), err
    out_dir = tmp_path / "run"
    rc_run, out_run, err_run = cli(capsys, "run", case, "--output", str(out_dir), *args)
    assert rc_run == 2 and err_run == err, err_run
    assert "dofs on" not in out_run and not (out_dir / "summary.json").exists()   # refused before the solver


def test_a_slip_wall_must_be_straight_along_an_axis(tmp_path, capsys):
    rc, out, err = cli(capsys, "check", slanted_case(tmp_path, "no_slip"))
    assert rc == 0 and "wall right_wall : no_slip" in out, err       # any shape takes u_s = 0
    for model in ("free_slip", "johnson_jackson"):
        path = slanted_case(tmp_path, model)
        rc, out, err = cli(capsys, "check", path)
        assert rc == 2 and err == ("fem-tfm: error: invalid walls.right_wall = 'right_wall': allowed a straight "
                                   "wall along a coordinate axis (u_s.n = 0 is imposed on that component); a "
                                   "no_slip wall may have any shape\n"), err
        rc_run, out_run, err_run = cli(capsys, "run", path, "--output", str(tmp_path / model))
        assert rc_run == 2 and err_run == err and "dofs on" not in out_run


# --------------------------------------------------------------------------------------------
# warnings: keys a wall model does not read, boundaries the case does not name


def _warnings(err):
    return sorted(line for line in err.splitlines() if line.startswith("fem-tfm: warning: "))


def test_keys_a_wall_model_does_not_read_are_warned(capsys):
    rc, out, err = cli(capsys, "check", BOX, "--set", "walls.left_wall.phi=0.3", "--set", "walls.right_wall.mu=5",
                       "--set", "walls.right_wall.phi=0.2", "--set", "walls.outlet.velocity=[1.0, 0.0]")
    assert rc == 0, err
    assert _warnings(err) == [
        "fem-tfm: warning: walls.left_wall.phi = 0.3 is not read by the yang2017 wall model (it reads mu, e, "
        "beta, ep, omega_bar, velocity)",
        "fem-tfm: warning: walls.outlet.velocity = [1.0, 0.0] is not read by the free_slip wall model (it reads "
        "no parameters)",
        "fem-tfm: warning: walls.right_wall.mu = 5.0 is not read by the johnson_jackson wall model (it reads "
        "phi, e, eps_max, wall_friction, velocity)",
    ], err
    assert "wall right_wall : johnson_jackson (nonlinear ds terms), reads phi = 0.2, e = 0.9, eps_max = 0.64356" in out
    assert "warning" not in out


def test_keys_the_run_does_not_read_are_warned(capsys):
    """The schema's used_if: gas keys without gas, [time] of a steady case, the friction parameters
    without friction, every_n_steps beside output.interval; mu_p of rough spheres is read."""
    rc, out, err = cli(capsys, "check", SHEAR, "--set", "gas.rho_g=1.0", "--set", "time.dt=1e-3", "--set",
                       "closures.johnson_jackson.phi=30", "--set", "particles.mu_p=0.2", "--set",
                       "output.every_n_steps=5", "--set", "output.interval=0.1")
    assert rc == 0, err
    assert _warnings(err) == sorted([
        "fem-tfm: warning: gas.rho_g = 1.0 is not read: only with gas.enabled = true",
        "fem-tfm: warning: closures.johnson_jackson.phi = 30.0 is not read: only with closures.frictional = "
        '"johnson_jackson"',
        "fem-tfm: warning: time.dt = 0.001 is not read: only with physics.steady = false",
        "fem-tfm: warning: output.every_n_steps = 5 is not read: only while output.interval is not set",
    ]), err
    for case in (BED, SHEAR, BOX, BOX3D):        # the shipped cases set only what their run reads
        rc, out, err = cli(capsys, "check", case)
        assert rc == 0 and err == "", (case, err)


def test_a_resolved_case_warns_only_about_what_its_author_set(tmp_path, capsys):
    """A run's case.toml sets every key (defaults included): it warns as the case it came from."""
    from fem_tfm.case import case_to_toml

    overrides = ["walls.left_wall.phi=0.3", "walls.right_wall.mu=5"]
    resolved = tmp_path / "case.toml"
    resolved.write_text(case_to_toml(load_case(BOX, overrides)))
    rc, out, err = cli(capsys, "check", BOX, *[a for o in overrides for a in ("--set", o)])
    rc_resolved, out_resolved, err_resolved = cli(capsys, "check", str(resolved))
    assert rc == rc_resolved == 0 and len(_warnings(err)) == 2 and _warnings(err_resolved) == _warnings(err), err_resolved


def test_li_benyahia_reads_mu_without_the_spin_limit(capsys):
    rc, out, err = cli(capsys, "check", BOX, "--set", "walls.right_wall.model=li_benyahia",
                       "--set", "walls.right_wall.mu=5")
    assert rc == 0 and err == "", err
    assert "wall right_wall : li_benyahia (nonlinear ds terms), reads phi = 0.1, mu = 5.0, e = 0.9" in out


def test_a_boundary_the_case_does_not_name_is_warned(tmp_path, capsys):
    text = open(BOX).read()
    path = tmp_path / "open_top.toml"
    path.write_text(text.replace('[walls.outlet]\nmodel = "free_slip"\n', ""))
    rc, out, err = cli(capsys, "check", str(path))
    assert rc == 0 and _warnings(err) == [
        "fem-tfm: warning: boundary outlet of the mesh is named by no [walls.NAME], inlet, jet, symmetry or outlet: "
        "natural conditions there (nothing imposed, no wall terms)"], err
    assert "outlet unnamed" in out


def test_end_time_after_the_start_time():
    case = load_case(BOX)
    assert run_end_time(case) == 0.01 and run_end_time(case, 0.5, start_time=0.25) == 0.5
    for end, start, key in ((0.25, 0.25, "--end-time"), (0.1, 0.25, "--end-time"), (None, 0.02, "time.end_time"),
                            (math.inf, 0.0, "--end-time"), (math.nan, 0.0, "--end-time")):
        with pytest.raises(InputError) as info:
            run_end_time(case, end, start_time=start)
        assert info.value.key == key and f"({start:g}, inf) s: after the start time t = {start:g} s" in str(info.value)
    assert run_end_time(load_case(SHEAR)) is None
