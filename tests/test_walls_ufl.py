"""The same closure source evaluated by numpy and by UFL (through a compiled dolfinx Expression),
and the UFL derivatives Newton uses against finite differences."""
import numpy as np
import pytest

from fem_tfm.walls import WallParameters, get_model, model_names
from ufl_eval import CompiledClosure, central_difference

INPUTS = ["slip2", "eps_s", "g0", "rho_s", "theta_t", "theta_r"]
OUTPUTS = ["shear_coefficient", "heat_flux_t", "heat_flux_r", "dissipation"]


def outputs(model):
    """model.fluxes as a function of the six inputs returning the four outputs."""
    return lambda *x: [getattr(model.fluxes(*x), k) for k in OUTPUTS]


def numpy_outputs(model, state):
    return np.array([float(v) for v in outputs(model)(*[np.float64(v) for v in state])])


def random_states(rng, n):
    s = np.exp(rng.uniform(np.log(0.01), np.log(20), n))
    th = np.exp(rng.uniform(np.log(1e-6), np.log(1.0), n))
    lam = rng.uniform(0, 2.5, n)
    return np.column_stack([3 * th * s * s, rng.uniform(0.01, 0.6, n), rng.uniform(1, 20, n),
                            rng.uniform(1000, 3000, n), th, 0.4 * lam * th])


NATURAL = [m for m in model_names() if m != "no_slip"]
PARAMS = [WallParameters(mu=0.3, e=0.9, beta=0.5, ep=0.85), WallParameters(mu=0.07, e=0.55, beta=-0.6, phi=0.4)]


@pytest.fixture(scope="module", params=[(m, i) for m in NATURAL for i in range(len(PARAMS))],
                ids=lambda mi: f"{mi[0]}-{mi[1]}")
def compiled(request):
    name, i = request.param
    model = get_model(name, PARAMS[i])
    return model, CompiledClosure(outputs(model), len(INPUTS))


def test_numpy_and_ufl_agree(compiled):
    model, comp = compiled
    rng = np.random.default_rng(11)
    for state in random_states(rng, 25):
        ref = numpy_outputs(model, state)
        got, _ = comp(state)
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-300)


def test_ufl_derivatives_match_finite_differences(compiled):
    model, comp = compiled
    rng = np.random.default_rng(12)
    for state in random_states(rng, 10):
        _, jac = comp(state)
        for j in range(len(INPUTS)):
            fd = central_difference(outputs(model), state, j)
            scale = np.abs(numpy_outputs(model, state)) / abs(state[j]) + np.abs(fd)
            assert np.all(np.abs(jac[:, j] - fd) <= 2e-5 * scale + 1e-300), (model.name, INPUTS[j], jac[:, j], fd)


EXTREMES = [
    [0.0, 0.3, 2.0, 2500.0, 1e-3, 1e-4],     # no slip
    [1.0, 0.3, 2.0, 2500.0, 0.0, 0.0],       # Theta = 0 (floored)
    [1e-30, 0.0, 1.0, 2500.0, 1e-20, 0.0],   # empty, cold, at rest
    [1e4, 0.64, 1e5, 2500.0, 1e-12, 1e3],    # packed, huge slip, Theta_r >> Theta_t
    [1e-3, 0.3, 2.0, 2500.0, 1e3, 0.0],      # hot, tiny slip
]


@pytest.mark.parametrize("state", EXTREMES)
def test_values_and_derivatives_finite_at_extremes(compiled, state):
    model, comp = compiled
    vals, jac = comp(np.array(state))
    assert np.all(np.isfinite(vals)) and np.all(np.isfinite(jac)), (model.name, state, vals, jac)
