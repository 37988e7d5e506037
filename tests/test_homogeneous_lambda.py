"""lambda = 5 Theta_r/(2 Theta_t) of a homogeneous state (paper Table 1, derived: docs/wall-models.md)."""
import numpy as np
import pytest

from fem_tfm.errors import InputError
from fem_tfm.walls.homogeneous import homogeneous_lambda


def test_all_sticking_limit_is_constant_beta_result():
    for beta in (-0.5, 0.0, 0.35, 0.7, 1.0):
        assert homogeneous_lambda(1e9, 0.9, beta) == pytest.approx((1 + beta) / (1.8 - beta), rel=1e-6)
    assert homogeneous_lambda(1e9, 0.9, 1.0) == pytest.approx(2.5, rel=1e-6)   # equipartition


def test_no_rotation_without_friction_or_tangential_restitution():
    assert homogeneous_lambda(0.0, 0.9, 0.5) == 0.0
    assert homogeneous_lambda(0.3, 0.9, -1.0) == 0.0


def test_tabulated_values_and_monotone_in_mu():
    mu = np.array([0.1, 0.2, 0.3, 0.5, 0.75, 1.0])
    np.testing.assert_allclose(homogeneous_lambda(mu, 0.9, 0.0), [0.269, 0.408, 0.471, 0.519, 0.538, 0.546], atol=6e-4)
    np.testing.assert_allclose(homogeneous_lambda(mu, 0.9, 1.0), [0.324, 0.638, 0.913, 1.342, 1.701, 1.931], atol=6e-4)
    lam = homogeneous_lambda(np.linspace(0.01, 5, 50), 0.7, 0.35)
    assert np.all(np.diff(lam) > 0)


def test_fixed_point_satisfies_the_balance():
    from fem_tfm.walls.homogeneous import sticking_fraction_factor

    mu, e, beta, q = 0.4, 0.8, 0.2, 0.4
    lam = homogeneous_lambda(mu, e, beta)
    k = (1 + q) * mu * (1 + e) / (q * (1 + beta) * np.sqrt(1 + lam))
    assert lam / (1 + lam) == pytest.approx((1 + beta) / (2 * (1 + q)) * sticking_fraction_factor(k), rel=1e-12)


def test_bad_input():
    with pytest.raises(InputError, match="beta"):
        homogeneous_lambda(0.3, 0.9, 1.5)
