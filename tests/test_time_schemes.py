"""Time integration: BDF1 and variable-step BDF2 converge at their orders on an exact solution.

Homogeneous cooling of smooth spheres in a closed box without gravity (free-slip walls: no wall
heat flux; u_s stays 0): (3/2) eps rho_s dTheta/dt = -gamma_t = -K Theta^(3/2) (Lun 1984), so

    Theta(t) = Theta_0 / (1 + a t)^2,   a = K sqrt(Theta_0) / (3 eps rho_s)     (Haff's law).

Run with both unknowns for Theta (ln Theta and Theta), fixed steps dt, dt/2, dt/4.
"""
import math
import os

import numpy as np
import pytest

from fem_tfm.case import load_case
from fem_tfm.closures import kinetic_theory as kt
from fem_tfm.mesh import case_mesh
from fem_tfm.problem import TwoFluidProblem, closures_of
from fem_tfm.timestepping import TimeStepper


CASE = os.path.join(os.path.dirname(__file__), "cases", "closed_box.toml")
COOLING = ["physics.gravity=[0.0, 0.0]", "closures.kinetic_theory=smooth", "closures.frictional=none",
           "time.adaptive=false", "mesh.parameters.cell_size=0.01"] + [
    f"walls.{w}.model=free_slip" for w in ("left_wall", "right_wall", "inlet", "outlet")]
END = 0.1


def haff(case, t):
    cl = closures_of(case)
    eps, th0 = case.initial.eps_s, case.initial.theta_t
    K = float(kt.dissipation_translational(cl.particles, eps, float(cl.g0(eps)), th0)) / th0 ** 1.5
    a = K * math.sqrt(th0) / (3 * eps * cl.particles.rho_s)
    return th0 / (1 + a * t) ** 2, a


def final_theta(scheme, unknown, dt):
    case = load_case(CASE, COOLING + [f"time.scheme={scheme}", f"time.dt={dt}", f"time.end_time={END}",
                                      f"discretisation.granular_temperature={unknown}"])
    tm = case_mesh(case)
    pb = TwoFluidProblem(case, tm)
    status, t = TimeStepper(pb, log=lambda *a: None).run(0.0, END)
    assert status == "completed" and abs(t - END) < 1e-12
    th = pb.fields["theta_t"].x.array
    assert np.ptp(th) <= 1e-8 * th.max()       # stays homogeneous (to the Newton tolerance)
    assert np.max(np.abs(pb.fields["u_s"].x.array)) < 1e-9    # at rest (to the Newton tolerance)
    return float(th[0]), case


@pytest.mark.parametrize("unknown", ["log", "theta"])
@pytest.mark.parametrize("scheme,order", [("bdf1", 1.0), ("bdf2", 2.0)])
def test_homogeneous_cooling_converges_at_the_order_of_the_scheme(scheme, order, unknown):
    errors = []
    for dt in (0.01, 0.005, 0.0025):
        th, case = final_theta(scheme, unknown, dt)
        exact, a = haff(case, END)
        errors.append(abs(th - exact) / exact)
    assert a * END > 0.3                         # a real decay, not a flat line
    rates = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(abs(r - order) < 0.2 for r in rates), (errors, rates)


@pytest.mark.parametrize("unknown", ["log", "theta"])
def test_theta_min_is_a_bound_the_cooling_stops_at(unknown):
    """discretisation.theta_min (variational-inequality Newton): Haff cooling from 1e-3 would reach
    3.5e-4 m^2/s^2; with the bound at 5e-4 it stops there, never below."""
    case = load_case(CASE, COOLING + ["time.dt=0.005", f"time.end_time={END}", "discretisation.theta_min=5e-4",
                                      f"discretisation.granular_temperature={unknown}"])
    pb = TwoFluidProblem(case, case_mesh(case))
    lowest = []
    status, _ = TimeStepper(pb, log=lambda *a: None).run(
        0.0, END, on_accept=lambda *a: lowest.append(pb.fields["theta_t"].x.array.min()))
    assert status == "completed" and haff(case, END)[0] < 4e-4
    assert min(lowest) >= 5e-4 * (1 - 1e-9) and abs(lowest[-1] - 5e-4) < 1e-9 * 5e-4   # to the Newton tolerance
