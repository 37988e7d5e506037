"""Property-based: no wall model produces NaN or inf, in either branch of any switch, anywhere in
the parameter box or the wall state — numpy evaluates both branches of ``where`` as UFL's
``conditional`` does, and floating-point errors are raised instead of passed on."""
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fem_tfm.walls import WallParameters, exact, get_model, model_names

finite = dict(allow_nan=False, allow_infinity=False)
params = st.builds(WallParameters, mu=st.floats(0.0, 1.99, **finite), e=st.floats(1e-3, 1.0, **finite),
                   beta=st.floats(-1.0, 1.0, **finite), ep=st.one_of(st.none(), st.floats(1e-3, 1.0, **finite)),
                   omega_bar=st.sampled_from(["correlation", "zero"]), phi=st.floats(0.0, 1.0, **finite))
mag = lambda hi: st.one_of(st.just(0.0), st.floats(1e-30, hi, **finite))  # noqa: E731
states = st.tuples(mag(1e8), st.floats(0.0, 0.7, **finite), st.floats(1.0, 1e6, **finite),
                   st.floats(1.0, 2e4, **finite), mag(1e4), mag(1e4))
NATURAL = [m for m in model_names() if m != "no_slip"]


@settings(max_examples=300, deadline=None)
@given(p=params, state=states)
def test_every_model_finite_everywhere(p, state):
    with np.errstate(over="raise", invalid="raise", divide="raise", under="ignore"):
        for name in NATURAL:
            f = get_model(name, p).fluxes(*[np.float64(x) for x in state])
            vals = [f.shear_coefficient, f.heat_flux_t, f.heat_flux_r, f.dissipation, f.normal_stress]
            assert np.all(np.isfinite(vals)), (name, p, state, vals)
            assert float(f.shear_coefficient) >= 0.0


@settings(max_examples=200, deadline=None)
@given(p=params, lam=st.floats(0.0, 2.5, **finite), s=st.floats(0.0, 1e4, **finite))
def test_tables_finite_and_dissipative(p, lam, s):
    """The normalised table is finite; the exact dissipation is never negative (a wall cannot
    create fluctuation energy from nothing), nor that of the smooth model."""
    with np.errstate(over="raise", invalid="raise", divide="raise", under="ignore"):
        for name in ("yang2017", "yang2017_exact_split", "yang2017_smooth"):
            t = get_model(name, p).table(np.array([s]), lam)
            assert all(np.isfinite(v).all() for v in t.values()), (name, p, lam, s)
        ex = exact.table(p, np.array([s]), lam)
    assert all(np.isfinite(v).all() for v in ex.values())
    assert ex["dissipation"][0] >= -1e-12
    assert get_model("yang2017_smooth", p).table(np.array([s]), lam)["dissipation"][0] >= -1e-6
