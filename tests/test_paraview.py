"""ParaView itself (Debian's pvpython, installed by `make peers`) opens a run's field series as one
dataset holding every field by its plain name, XDMF and VTK, a restarted series joined, and
tools/paraview_picture.py saves a picture. Skipped, with the reason, where pvpython (or a display
or xvfb-run for it) is missing."""
import json
import os
import shutil
import subprocess
import time

import fem_tfm  # noqa: F401  (dolfinx_solver before dolfinx)
import pytest
from mpi4py import MPI

from test_writer_series import write

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, "tools", "paraview_picture.py")


def pvpython_command():
    pvpython = shutil.which("pvpython")
    if pvpython is None:
        pytest.skip("pvpython (Debian's python3-paraview, `make peers`) is not on PATH: ParaView not checked")
    if os.environ.get("DISPLAY"):
        return [pvpython]
    if shutil.which("xvfb-run") is None:
        pytest.skip("pvpython needs an X display: no DISPLAY and no xvfb-run (Debian's xvfb)")
    return ["xvfb-run", "-a", pvpython]


#: what pvpython prints when the X server under xvfb-run was not ready for its window (seen on this
#: shared machine under load: about one start in three failed, the next worked)
NO_WINDOW = "vtkXOpenGLRenderWindow::CreateAWindow"


def run_pvpython(args, attempts=4):
    """pvpython (under xvfb-run where there is no display) on ``args``; a start whose X server
    could not give it a window is retried after a growing pause (the machine's, not ParaView's
    reading, fails there: with two bed runs beside the suite, three quick retries all failed)."""
    for i in range(attempts):
        r = subprocess.run(pvpython_command() + args, capture_output=True, text=True, timeout=300)
        if r.returncode == 0 or NO_WINDOW not in r.stderr or i == attempts - 1:
            return r
        time.sleep(5.0 * (i + 1))


@pytest.mark.parametrize("fmt", ["xdmf", "vtk"])
def test_paraview_sees_one_dataset_with_every_field(tmp_path, fmt):
    pvpython_command()   # skips without ParaView
    run = tmp_path / "run"
    write(MPI.COMM_WORLD, str(run), [0.0, 0.1, 0.2], fmt=fmt)
    write(MPI.COMM_WORLD, str(run), [0.2, 0.3], fmt=fmt, restart_time=0.2, offset=10.0)
    out = tmp_path / "seen.json"
    args = [SCRIPT, str(run), "--json", str(out), "--field", "eps_s"] + (["--vtk"] if fmt == "vtk" else [])
    r = run_pvpython(args)
    assert r.returncode == 0, r.stderr[-3000:]
    seen = json.load(open(out))
    assert seen["reader"] == ("Xdmf3ReaderS" if fmt == "xdmf" else "PVDReader")
    assert seen["datasets"] == 1 and seen["times"] == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert {"u_s", "theta_t"} <= set(seen["point_arrays"]) and "eps_s" in seen["cell_arrays"]
    assert not [a for a in seen["point_arrays"] + seen["cell_arrays"] if "[" in a]   # plain names
    assert os.path.getsize(seen["picture"]) > 5_000
