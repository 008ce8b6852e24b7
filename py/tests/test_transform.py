import numpy as np
import pytest

import tpkit


def model3(p):
    x, y, z = p
    return np.array([[1.0, x * x, np.exp(y) * x], [np.sin(z), 2.0 - x * y * z, 0.5 * (z * z + y)]])


DOMAIN = [(-1.0, 1.0), (0.0, 1.5), (-2.0, 2.0)]
SIZES = [6, 7, 8]


def full_tensor():
    axes = [np.linspace(a, b, m) for (a, b), m in zip(DOMAIN, SIZES)]
    t = np.zeros(SIZES + [2, 3])
    for i, x in enumerate(axes[0]):
        for j, y in enumerate(axes[1]):
            for k, z in enumerate(axes[2]):
                t[i, j, k] = model3([x, y, z])
    return t


@pytest.mark.parametrize("mask", ["auto", "none"])
def test_hosvd_matches_numpy_svd_of_the_unfoldings(mask):
    tp = tpkit.transform(model3, DOMAIN, SIZES, mask=mask)
    t = full_tensor()
    for n in range(3):
        unf = np.moveaxis(t, n, 0).reshape(SIZES[n], -1)
        u, s, _ = np.linalg.svd(unf, full_matrices=False)
        r = tp.ranks[n]
        assert r == int(np.sum(s > 1e-11 * s[0]))
        np.testing.assert_allclose(tp.singular_values[n][:r], s[:r], rtol=1e-9)
        # Same subspace: the principal angles are zero.
        w = tp.weights(n)
        cos = np.linalg.svd(w.T @ u[:, :r], compute_uv=False)
        np.testing.assert_allclose(cos, 1.0, atol=1e-9)
        np.testing.assert_allclose(w.T @ w, np.eye(r), atol=1e-12)


def test_core_and_weights_reconstruct_the_samples():
    tp = tpkit.transform(model3, DOMAIN, SIZES)
    t = full_tensor()
    core = tp.core
    rec = np.einsum("ia,jb,kc,abcrs->ijkrs", tp.weights(0), tp.weights(1), tp.weights(2), core)
    np.testing.assert_allclose(rec, t, atol=1e-11)


def test_vectorised_and_pointwise_callables_agree():
    def vec(P):
        return np.stack([model3(p) for p in P])

    a = tpkit.transform(model3, DOMAIN, SIZES)
    b = tpkit.transform(vec, DOMAIN, SIZES, vectorized=True)
    assert a.ranks == b.ranks
    np.testing.assert_allclose(a.core, b.core, atol=1e-12)


def test_evaluation_exact_and_interpolated():
    tp = tpkit.transform(model3, DOMAIN, SIZES)
    p = [0.3, 0.7, -1.1]
    np.testing.assert_allclose(tp.evaluate(p, exact=True), model3(p), atol=1e-10)
    s = tp.evaluate(p)
    w = np.asarray(tp.vertex_weights(p))
    np.testing.assert_allclose(np.tensordot(w, tp.vertices, axes=1), s, atol=1e-12)
    acc = tp.accuracy(50, seed=3)
    assert acc.max_abs_exact < 1e-10 * acc.max_abs_model


def test_builtin_wing_ranks_and_friction_calibration_check():
    """Ranks (3, 2, 2, 2) are a fact of the model; the two friction singular values are a
    calibration check: F_h and F_alpha were fitted to give the paper's values (docs/wing-model.md),
    so this guards the calibration, it does not confirm the model."""
    tp = tpkit.transform(tpkit.models.aeroelastic_wing(), [(14, 25), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)], 102)
    assert tp.ranks == [3, 2, 2, 2] and tp.vertex_count == 24
    assert abs(tp.singular_values[2][1] - 1009.52) < 0.01
    assert abs(tp.singular_values[3][1] - 51.7953) < 1e-3
    w = tpkit.models.aeroelastic_wing(m_w=2.049)
    assert w.shape == (4, 5) and w.dependencies[2][4] == [0]
    c = tpkit.transform(tpkit.models.coulomb(fc=2.0), [(-1, 1)], 200)
    assert c.ranks == [1]
    assert tpkit.hull(c, "cno").ranks == [2]
    lg = tpkit.transform(tpkit.models.lugre(), [(-1, 1), (-1e-4, 1e-4)], [100, 21])
    assert lg.ranks == [2, 2] and tpkit.hull(lg, "cno").ranks == [3, 2]


def test_hull_of_a_bare_matrix():
    t = np.linspace(-1, 1, 60)
    u, _ = np.linalg.qr(np.column_stack([np.ones_like(t), t, t**2]))
    w, tm, d = tpkit.hull_weights(u, "irno")
    np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-12)
    assert w.min() >= -1e-12
    np.testing.assert_allclose(w @ tm, u, atol=1e-10)
    np.testing.assert_allclose(d.column_max, d.column_max[0], atol=1e-9)
