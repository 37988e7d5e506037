"""The assembled two-fluid problem on the fluidised-bed case (coarse): the gas volume entering at
the distributor is the superficial velocity, and it leaves through the outlet (mixture volume)."""
import os

import fem_tfm  # noqa: F401  (dolfinx_solver before dolfinx)
import ufl
from dolfinx import fem

from fem_tfm.case import load_case
from fem_tfm.mesh import build_mesh
from fem_tfm.problem import TwoFluidProblem

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COARSE = ["mesh.parameters.cell_size=0.025", "mesh.parameters.height=0.5", "initial.bed_height=0.25"]


def test_superficial_velocity_enters_and_leaves():
    case = load_case(os.path.join(ROOT, "cases", "fluidised_bed.toml"), overrides=COARSE)
    tagged = build_mesh(case.mesh.script, dict(case.mesh.parameters))
    pb = TwoFluidProblem(case, tagged)
    pb.step(2e-4)
    f, n = pb.fields, pb.n
    flux = (1 - f["eps_s"]) * f["u_g"] + f["eps_s"] * f["u_s"]
    width = case.mesh.parameters.width
    out = fem.assemble_scalar(fem.form(ufl.dot(flux, n) * pb.ds(tagged.facet_tag("outlet"))))
    assert abs(out / width - case.inlet.superficial_velocity) < 1e-6 * case.inlet.superficial_velocity
