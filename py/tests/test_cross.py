"""The cross approximation (``sampling="cross"``) against numpy's SVD of the full tensor, on the
wing as a black box, and its report."""
import numpy as np
import pytest

import tpkit

DOMAIN = [(-1.0, 1.0), (0.0, 1.5), (-2.0, 2.0)]
SIZES = [16, 17, 18]
WING = [(14, 25), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]


def model3(p):
    x, y, z = p
    return np.array([[1.0, x * x, np.exp(y) * x], [np.sin(z), 2.0 - x * y * z, 0.5 * (z * z + y)]])


def full_tensor():
    axes = [np.linspace(a, b, m) for (a, b), m in zip(DOMAIN, SIZES)]
    return np.array([[[model3([x, y, z]) for z in axes[2]] for y in axes[1]] for x in axes[0]])


def test_cross_equals_numpy_svd_of_the_unfoldings_with_fewer_evaluations():
    calls = []

    def counted(P):
        calls.append(len(P))
        return np.stack([model3(p) for p in P])

    tp = tpkit.transform(counted, DOMAIN, SIZES, vectorized=True, sampling="cross", accuracy_points=0)
    t = full_tensor()
    for n in range(3):
        s = np.linalg.svd(np.moveaxis(t, n, 0).reshape(SIZES[n], -1), compute_uv=False)
        r = tp.ranks[n]
        assert r == int(np.sum(s > 1e-11 * s[0]))
        np.testing.assert_allclose(tp.singular_values[n][:r], s[:r], rtol=1e-10)
    rec = np.einsum("ia,jb,kc,abcrs->ijkrs", tp.weights(0), tp.weights(1), tp.weights(2), tp.core)
    np.testing.assert_allclose(rec, t, atol=1e-11)
    rep = tp.report.cross
    assert tp.report.mask == "cross"
    # The probe call at the centre (shape inference) is not the cross's; the rest are.
    assert rep.evaluations == sum(calls[1:]) < np.prod(SIZES)
    assert rep.converged and rep.check.points == 500
    assert rep.check.max_abs_error <= 1e-11 * rep.check.max_abs_model


def test_the_wing_as_a_black_box():
    wing = tpkit.models.aeroelastic_wing()
    masked = tpkit.transform(wing, WING, 102, accuracy_points=0)
    cross = tpkit.transform(wing, WING, 102, mask="none", sampling="cross", accuracy_points=0)
    assert cross.ranks == [3, 2, 2, 2] == masked.ranks
    for a, b in zip(cross.singular_values, masked.singular_values):
        np.testing.assert_allclose(a[: len(a)], b[: len(a)], rtol=1e-8)
    rep = cross.report.cross
    assert rep.evaluations <= 20_000 and rep.grid_points == 102.0**4
    assert len(rep.check.worst_point) == 4 and rep.check.max_abs_error <= 1e-10 * rep.check.max_abs_model
    assert masked.report.cross is None


def test_same_seed_same_model_and_a_bad_option_is_an_error():
    a = tpkit.transform(model3, DOMAIN, SIZES, sampling="cross", seed=3, accuracy_points=0)
    b = tpkit.transform(model3, DOMAIN, SIZES, sampling="cross", seed=3, accuracy_points=0)
    np.testing.assert_array_equal(a.core, b.core)
    with pytest.raises(tpkit.InvalidInputError, match="sampling"):
        tpkit.transform(model3, DOMAIN, SIZES, sampling="fibres")
    with pytest.raises(tpkit.ModelEvaluationError):
        tpkit.transform(lambda p: np.nan if p[0] > 0.5 else p[0], DOMAIN, SIZES, sampling="cross")
