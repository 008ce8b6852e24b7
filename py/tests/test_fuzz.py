"""Seeded fuzz test (hypothesis, derandomised) of the transformation's and the hulls' inputs:
shapes, grids, magnitudes 1e-300 ... 1e300, NaN placement. Every case ends in a tpkit error or a
result that passes its own checks; never a crash, never a silently wrong model."""
import numpy as np
import pytest

import tpkit

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings, strategies as st  # noqa: E402

FUZZ = settings(max_examples=60, deadline=None, derandomize=True, database=None)
BASIS = [lambda x: np.ones_like(x), lambda x: x, lambda x: x * x, lambda x: np.sin(2 * x), np.exp]


@st.composite
def cases(draw):
    n = draw(st.integers(1, 3))
    rows, cols = draw(st.integers(1, 3)), draw(st.integers(1, 3))
    terms = draw(st.lists(st.tuples(st.integers(0, rows * cols - 1), st.lists(st.integers(0, 4), min_size=n, max_size=n),
                                    st.floats(-3, 3)), min_size=1, max_size=5))
    return dict(n=n, rows=rows, cols=cols, points=draw(st.lists(st.integers(2, 11), min_size=n, max_size=n)), terms=terms,
                exp10=draw(st.integers(-300, 300)), nan=draw(st.one_of(st.none(), st.tuples(st.integers(0, rows * cols - 1),
                                                                                          st.floats(-1, 1.2)))),
                mask=draw(st.sampled_from(["auto", "none"])))


def _model(c):
    scale = 10.0 ** c["exp10"]

    def f(P):  # vectorised: (n, N) -> (n, rows, cols)
        out = np.zeros((P.shape[0], c["rows"] * c["cols"]))
        for e, basis, coef in c["terms"]:
            out[:, e] += scale * coef * np.prod([BASIS[b](P[:, k]) for k, b in enumerate(basis)], axis=0)
        if c["nan"] is not None:
            e, t = c["nan"]
            out[P[:, 0] > t, e] = np.nan
        return out.reshape(-1, c["rows"], c["cols"])

    return f


@FUZZ
@given(cases())
def test_transform_is_a_tpkit_error_or_reproduces_its_grid(c):
    f = _model(c)
    dom = [(-1.0, 1.0)] * c["n"]
    try:
        tp = tpkit.transform(f, dom, c["points"], vectorized=True, shape=(c["rows"], c["cols"]), mask=c["mask"], accuracy_points=0)
    except tpkit.ModelEvaluationError as e:
        assert c["nan"] is not None, e
        return
    except tpkit.InvalidInputError as e:
        assert "exact rank equals the number of grid points" in str(e), e
        return
    grids = np.meshgrid(*[np.linspace(-1, 1, m) for m in c["points"]], indexing="ij")
    P = np.stack([g.ravel() for g in grids], axis=1)[:: max(1, int(np.prod(c["points"])) // 40)]
    S = f(P)
    T = np.stack([tp.evaluate(list(p)) for p in P])
    bound = tp.report.error_bound + 1e-8 * np.abs(S).max()
    assert np.abs(T - S).max() <= bound, (np.abs(T - S).max(), bound)


@FUZZ
@given(st.integers(2, 40), st.integers(1, 4), st.integers(-300, 300), st.integers(0, 2**32 - 1),
       st.sampled_from(["sn", "nn", "snnn", "irno", "cno", "mvs", "box"]), st.booleans())
def test_hull_is_a_tpkit_error_or_passes_its_checks(m, r, exp10, seed, kind, put_nan):
    rng = np.random.default_rng(seed)
    t = np.arange(m) / m
    U = 10.0 ** exp10 * (np.stack([BASIS[j](t) for j in range(r)], axis=1) + 0.05 * rng.normal(size=(m, r)))
    if put_nan:
        U[rng.integers(m), rng.integers(r)] = np.nan
    try:
        W, T, d = tpkit.hull_weights(U, kind)
    except (tpkit.HullError, tpkit.InvalidInputError) as e:
        assert put_nan or m < r + 1 or isinstance(e, tpkit.HullError), e
        return
    assert not put_nan
    if kind != "nn":
        np.testing.assert_allclose(W.sum(axis=1), 1.0, atol=1e-12)
    if kind != "sn":
        assert W.min() >= -1e-12
    assert np.abs(W @ T - U).max() <= 1e-9 * np.abs(U).max()
