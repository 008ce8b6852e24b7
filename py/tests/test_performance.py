"""H-infinity and H2 designs: against the same LMIs written in cvxpy + Clarabel (seeded random
polytopes and the wing), against the closed loops' own norms (frequency sweeps of frozen
vertex and blended systems), and against the analytic scalar optima in the doctests."""
from types import SimpleNamespace

import numpy as np
import pytest

import tpkit

cp = pytest.importorskip("cvxpy")
DELTA = 2.5e-4  # the decay margin of the (1,1) blocks (tp_lmi::theorems::default_rate_margin(0))


def random_polytope(seed, R=3, n=3, m=1):
    """Vertices spread around a random centre (shifted to be stable, so that the optima are
    attained at finite gains), as a TP model's are."""
    rng = np.random.default_rng(seed)
    A0, B0 = rng.normal(size=(n, n)), rng.normal(size=(n, m))
    A0 -= (np.linalg.eigvals(A0).real.max() + 0.5) * np.eye(n)
    return A0 + 0.3 * rng.normal(size=(R, n, n)), B0 + 0.1 * rng.normal(size=(R, n, m))


def default_channels(A, B):
    R, n, m = A.shape[0], A.shape[1], B.shape[2]
    return B, np.vstack([np.eye(n), np.zeros((m, n))]), np.vstack([np.zeros((n, m)), np.eye(m)])


def pairs(R):
    return [(r, s) for r in range(R) for s in range(r, R)]


def double_sum(R, phi, tuan=False):
    """The blocks implying sum_rs w_r w_s phi(r, s) <= 0: phi(r, r), and phi(r, s) + phi(s, r)
    for r < s (plain) or (2/(R-1)) phi(r, r) + phi(r, s) + phi(s, r) for r != s (Tuan et al. 2001)."""
    out = [phi(r, r) for r in range(R)]
    if tuan:
        out += [2 / (R - 1) * phi(r, r) + phi(r, s) + phi(s, r) for r in range(R) for s in range(R) if s != r]
    else:
        out += [phi(r, s) + phi(s, r) for r in range(R) for s in range(r + 1, R)]
    return out


TIGHT = dict(tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11, max_iter=500)


def cvx_hinf(A, B, F=None, tuan=False, **tol):
    """The H-infinity LMIs of tp_lmi::performance in cvxpy (z = (x, u), Bw = B, Dzw = 0)."""
    R, n, m = A.shape[0], A.shape[1], B.shape[2]
    _, Cz, Dzu = default_channels(A, B)
    X, g = cp.Variable((n, n), symmetric=True), cp.Variable()
    M = [cp.Variable((m, n)) for _ in range(R)] if F is None else [F[s] @ X for s in range(R)]
    nz = n + m

    def phi(r, s):
        L = A[r] @ X - B[r] @ M[s]
        O = Cz @ X - Dzu @ M[s]
        return cp.bmat([[L + L.T + 2 * DELTA * X, B[r], O.T], [B[r].T, -g * np.eye(m), np.zeros((m, nz))],
                        [O, np.zeros((nz, m)), -g * np.eye(nz)]])

    cons = [X >> 0]
    for blk in double_sum(R, phi, tuan):
        cons.append((blk + blk.T) / 2 << 0)
    cp.Problem(cp.Minimize(g), cons).solve(solver="CLARABEL", **tol)
    return g.value


def cvx_h2(A, B, tuan=False, **tol):
    R, n, m = A.shape[0], A.shape[1], B.shape[2]
    _, Cz, Dzu = default_channels(A, B)
    X, W = cp.Variable((n, n), symmetric=True), cp.Variable((n + m, n + m), symmetric=True)
    M = [cp.Variable((m, n)) for _ in range(R)]
    cons = []
    L = lambda a, b: A[a] @ X - B[a] @ M[b]  # noqa: E731
    O = lambda a, b: Cz @ X - Dzu @ M[b]  # noqa: E731

    def phi(a, b):
        return cp.bmat([[L(a, b) + L(a, b).T + 2 * DELTA * X, B[a]], [B[a].T, -np.eye(m)]])

    for blk in double_sum(R, phi, tuan):
        cons.append((blk + blk.T) / 2 << 0)
    for r, s in pairs(R):
        o = O(r, r) if r == s else (O(r, s) + O(s, r)) / 2
        cost = cp.bmat([[W, o], [o.T, X]])
        cons.append((cost + cost.T) / 2 >> 0)
    cp.Problem(cp.Minimize(cp.trace(W)), cons).solve(solver="CLARABEL", **tol)
    return np.sqrt(np.trace(W.value))


def peak_gain(A, Bw, C, D=None, omegas=np.logspace(-3, 4, 3000)):
    """max over a frequency sweep of sigma_max(C (jw - A)^-1 Bw + D): a lower bound of the H-infinity norm."""
    n = A.shape[0]
    D = np.zeros((C.shape[0], Bw.shape[1])) if D is None else D
    return max(np.linalg.svd(C @ np.linalg.solve(1j * w * np.eye(n) - A, Bw) + D, compute_uv=False)[0] for w in omegas)


@pytest.mark.parametrize("seed", [1, 2, 4])
def test_hinf_and_h2_agree_with_cvxpy_on_random_polytopes(seed):
    A, B = random_polytope(seed)
    h = tpkit.hinf_state_feedback(A, B)
    assert h.success, h.status
    np.testing.assert_allclose(h.bound, cvx_hinf(A, B), rtol=1e-5)
    a = tpkit.hinf_analysis(A, B, h.gains)
    assert a.success and a.bound <= h.bound * (1 + 1e-5)
    np.testing.assert_allclose(a.bound, cvx_hinf(A, B, F=h.gains), rtol=1e-5)
    h2 = tpkit.h2_state_feedback(A, B)
    assert h2.success, h2.status
    np.testing.assert_allclose(h2.bound, cvx_h2(A, B), rtol=1e-5)


@pytest.mark.parametrize("seed", [1, 2])
def test_gamma_bounds_every_frozen_closed_loop(seed):
    A, B = random_polytope(seed)
    h = tpkit.hinf_state_feedback(A, B)
    F = h.gains
    _, Cz, Dzu = default_channels(A, B)
    rng = np.random.default_rng(seed + 100)
    weights = [np.eye(A.shape[0])[r] for r in range(A.shape[0])] + [rng.dirichlet(np.ones(A.shape[0])) for _ in range(20)]
    for w in weights:
        Aw, Bw, Fw = (np.tensordot(w, X, axes=1) for X in (A, B, F))
        Acl = Aw - Bw @ Fw
        assert np.linalg.eigvals(Acl).real.max() < 0
        assert peak_gain(Acl, Bw, Cz - Dzu @ Fw) <= h.bound * (1 + 1e-6)


def test_the_wing_hinf_design_and_its_observer_loop(wing_cno, wing_design):
    A, B, C, s = wing_design
    h = tpkit.hinf_state_feedback(A, B)
    assert h.success, h.status
    # The wing's infimum is approached with unbounded gains (|F| ~ 1e9 where the solver stops):
    # cvxpy on the unscaled data needs tight tolerances to get as close.
    np.testing.assert_allclose(h.bound, cvx_hinf(A, B, **TIGHT), rtol=1e-5)
    # The decay-rate design's controller has a larger gamma than the H-infinity optimum.
    a = tpkit.hinf_analysis(A, B, s.controller.gains)
    assert a.success and a.bound > h.bound
    np.testing.assert_allclose(a.bound, cvx_hinf(A, B, F=s.controller.gains, **TIGHT), rtol=1e-5)
    # The observer-based loop of the decay design: a valid gamma, checked on frozen vertex loops.
    loop = tpkit.hinf_observer_loop(A, B, C, s)
    assert loop.success, loop.status
    F, K = s.controller.gains, s.observer.gains
    n = 4
    _, Cz, Dzu = default_channels(A, B)
    for r in range(0, 24, 5):
        bf, kc = B[r] @ F[r], K[r] @ C[r]
        Acl = np.block([[A[r] - bf, bf], [np.zeros((n, n)), A[r] - kc]])
        Bcl = np.vstack([B[r], B[r]])
        Ccl = np.hstack([Cz - Dzu @ F[r], Dzu @ F[r]])
        assert peak_gain(Acl, Bcl, Ccl) <= loop.bound * (1 + 1e-6)


def cvx_region(A, B, box, x0, input_bound=None, tuan=False):
    """tp_lmi::state_feedback_for_region in cvxpy: max t."""
    R, n, m = A.shape[0], A.shape[1], B.shape[2]
    X, t = cp.Variable((n, n), symmetric=True), cp.Variable()
    M = [cp.Variable((m, n)) for _ in range(R)]
    cons = [X >> 0]
    L = lambda a, b: A[a] @ X - B[a] @ M[b]  # noqa: E731
    for blk in double_sum(R, lambda a, b: L(a, b) + L(a, b).T + 2 * DELTA * X, tuan):
        cons.append((blk + blk.T) / 2 << 0)
    for i, lo, hi in box:
        cons.append(X[i, i] <= min(-lo, hi) ** 2)
    if input_bound is not None:
        for r in range(R):
            blk = cp.bmat([[X, M[r].T], [M[r], np.array([[input_bound[0] ** 2]])]])
            cons.append((blk + blk.T) / 2 >> 0)
    x0 = np.asarray(x0, dtype=float)[:, None]
    blk = cp.bmat([[np.eye(1), t * x0.T], [t * x0, X]])
    cons.append((blk + blk.T) / 2 >> 0)
    cp.Problem(cp.Maximize(t), cons).solve(solver="CLARABEL", **TIGHT)
    return t.value


@pytest.mark.parametrize("seed", [1, 2])
def test_the_region_design_agrees_with_cvxpy(seed):
    A, B = random_polytope(seed)
    box, x0 = [(0, -1.0, 1.0), (1, -0.5, 2.0)], [1.0, 1.0, 0.5]
    d = tpkit.state_feedback_for_region(A, B, box=box, x0=x0, input_bound=[2.0])
    assert d.success, d.status
    np.testing.assert_allclose(d.bound, cvx_region(A, B, box, x0, input_bound=[2.0]), rtol=1e-5)
    X, F = d.X, d.gains
    assert X[0, 0] <= 1 + 1e-7 and X[1, 1] <= 0.25 + 1e-7
    assert max((f @ X @ f.T)[0, 0] for f in F) <= 4.0 * (1 + 1e-6)  # |u| <= 2 on the ellipsoid
    z = d.bound * np.asarray(x0)
    assert z @ np.linalg.solve(X, z) <= 1 + 1e-6


def test_h2_and_the_region_design_agree_with_cvxpy_on_the_wing(wing_design):
    """The wing's 24 CNO vertex systems: the H2 optimum and the region design that certifies the
    largest multiple of the paper's x(0) inside the faces of alpha, hdot, alphadot with |u| <= 52."""
    A, B, _, _ = wing_design
    h2 = tpkit.h2_state_feedback(A, B)
    assert h2.success, h2.status
    np.testing.assert_allclose(h2.bound, cvx_h2(A, B, **TIGHT), rtol=1e-5)
    box, x0 = [(1, -0.1, 0.1), (2, -2.5, 2.5), (3, -2.5, 2.5)], [0.01, 0.1, 0.0, 0.0]
    d = tpkit.state_feedback_for_region(A, B, box=box, x0=x0, input_bound=[52.0])
    assert d.success, d.status
    np.testing.assert_allclose(d.bound, cvx_region(A, B, box, x0, input_bound=[52.0]), rtol=1e-5)
    # alpha(0) = 0.1 is on the face: no multiple above 1 fits.
    assert 0.9 < d.bound <= 1.0


def cvx_observer_loop(A, B, C, F, K):
    """The bounded real lemma of hinf_observer_loop over the (x, e) loop in cvxpy (z = (x, u),
    w at the input): min gamma over every vertex pair of plant and gains."""
    R, n, m = A.shape[0], A.shape[1], B.shape[2]
    _, Cz, Dzu = default_channels(A, B)
    nz = Cz.shape[0]
    X, g = cp.Variable((2 * n, 2 * n), symmetric=True), cp.Variable()

    def phi(r, s):
        bf, kc = B[r] @ F[s], K[s] @ C[r]
        Acl = np.block([[A[r] - bf, bf], [np.zeros((n, n)), A[r] - kc]])
        Bcl = np.vstack([B[r], B[r]])
        Ccl = np.hstack([Cz - Dzu @ F[s], Dzu @ F[s]])
        L = Acl @ X
        return cp.bmat([[L + L.T + 2 * DELTA * X, Bcl, (Ccl @ X).T], [Bcl.T, -g * np.eye(m), np.zeros((m, nz))],
                        [Ccl @ X, np.zeros((nz, m)), -g * np.eye(nz)]])

    cons = [X >> 0]
    for r, s in pairs(R):
        blk = phi(r, r) if r == s else phi(r, s) + phi(s, r)
        cons.append((blk + blk.T) / 2 << 0)
    cp.Problem(cp.Minimize(g), cons).solve(solver="CLARABEL", **TIGHT)
    return g.value


@pytest.mark.parametrize("seed, R", [(5, 2), (6, 3)])
def test_the_observer_loop_gamma_agrees_with_cvxpy(seed, R):
    """hinf_observer_loop against the same bounded real lemma over the (x, e) loop in cvxpy."""
    A, B = random_polytope(seed, R=R, n=2, m=1)
    C = np.array([[[1.0, 0.0]]] * R)
    d = tpkit.output_feedback(A, B, C, 0.5, 1.5)
    assert d.success
    loop = tpkit.hinf_observer_loop(A, B, C, d)
    assert loop.success, loop.status
    np.testing.assert_allclose(loop.bound, cvx_observer_loop(A, B, C, d.controller.gains, d.observer.gains), rtol=1e-5)


def test_the_wing_loop_gamma_at_one_speed_agrees_with_cvxpy(wing_cno, wing_design):
    """The wing's loop at U = 20 m/s (what `tpkit wing` reports): the 8 vertex systems and gains of
    the slice U = 20 of Omega, gamma against cvxpy and above every frozen vertex loop's own peak
    gain, and below gamma over every U."""
    A, B, C, s = wing_design
    w = wing_cno.weights_at([20.0, 0.0, 0.0, 0.0])[0]
    A8, B8, C8, F8, K8 = (np.tensordot(w, v.reshape(3, 8, *v.shape[1:]), axes=1) for v in
                          (A, B, C, s.controller.gains, s.observer.gains))
    loop = tpkit.hinf_observer_loop(A8, B8, C8, SimpleNamespace(controller_gains=F8, observer_gains=K8))
    assert loop.success, loop.status
    np.testing.assert_allclose(loop.bound, cvx_observer_loop(A8, B8, C8, F8, K8), rtol=1e-5)
    n = 4
    _, Cz, Dzu = default_channels(A8, B8)
    for r in range(8):
        bf, kc = B8[r] @ F8[r], K8[r] @ C8[r]
        Acl = np.block([[A8[r] - bf, bf], [np.zeros((n, n)), A8[r] - kc]])
        Ccl = np.hstack([Cz - Dzu @ F8[r], Dzu @ F8[r]])
        assert peak_gain(Acl, np.vstack([B8[r], B8[r]]), Ccl) <= loop.bound * (1 + 1e-6)
    every_u = tpkit.hinf_observer_loop(A, B, C, s)
    assert every_u.success and loop.bound <= every_u.bound * (1 + 1e-6), (loop.bound, every_u.bound)


def cvx_state_feedback_ellipsoid(A, B, F, faces, x0, tol=None, tuan=False):
    """tp_lmi::state_feedback_ellipsoid in cvxpy: max t, X >= t R (R = x0 x0' + 0.01 diag r^2, r_i
    = |x0_i|, else the face's bound, else the largest), every pair block at the rate margin, and
    the faces X[i, i] <= b_i^2."""
    R, n = A.shape[0], A.shape[1]
    x0 = np.asarray(x0, dtype=float)
    bound = {i: min(-lo, hi) for i, lo, hi in faces}
    r = np.array([abs(x0[i]) if x0[i] != 0 else bound.get(i, 0.0) for i in range(n)])
    r[r == 0] = max(r.max(), 1.0)
    Rr = np.outer(x0, x0) + 1e-2 * np.diag(r ** 2)
    X, t = cp.Variable((n, n), symmetric=True), cp.Variable()
    cons = [X >> t * Rr] + [X[i, i] <= b * b for i, b in bound.items()]
    def gamma(a, s):
        S = A[a] - B[a] @ F[s]
        return S @ X + X @ S.T + 2 * DELTA * X

    for G in double_sum(R, gamma, tuan):
        cons.append((G + G.T) / 2 << 0)
    cp.Problem(cp.Maximize(t), cons).solve(solver="CLARABEL", **(tol or {}))
    return t.value


@pytest.mark.parametrize("seed", [1, 2])
def test_the_state_feedback_ellipsoid_agrees_with_cvxpy(seed):
    A, B = random_polytope(seed)
    F = tpkit.hinf_state_feedback(A, B).gains
    box, x0 = [(0, -1.0, 1.0), (1, -0.5, 2.0)], [1.0, 0.5, 0.25]
    e = tpkit.state_feedback_ellipsoid(A, B, F, box=box, x0=x0)
    assert e.success, e.status
    np.testing.assert_allclose(e.reference_scale, cvx_state_feedback_ellipsoid(A, B, F, box, x0, TIGHT), rtol=1e-5)
    z = e.scale * np.asarray(x0)
    assert z @ np.linalg.solve(e.X, z) <= 1 + 1e-9 and e.X[0, 0] <= 1 + 1e-9 and e.X[1, 1] <= 0.25 + 1e-9


def test_the_wing_state_feedback_ellipsoid_agrees_with_cvxpy(wing_design):
    A, B, _, s = wing_design
    box, x0 = [(1, -0.1, 0.1), (2, -2.5, 2.5), (3, -2.5, 2.5)], [0.01, 0.1, 0.0, 0.0]
    e = tpkit.state_feedback_ellipsoid(A, B, s.controller.gains, box=box, x0=x0)
    assert e.success, e.status
    np.testing.assert_allclose(e.reference_scale, cvx_state_feedback_ellipsoid(A, B, s.controller.gains, box, x0, TIGHT),
                               rtol=1e-5)
    assert 0 < e.scale < 1  # alpha(0) = 0.1 is on the face


@pytest.mark.parametrize("seed", [1, 2])
def test_tuans_pairs_in_the_performance_and_invariance_designs_agree_with_cvxpy(seed):
    A, B = random_polytope(seed, R=4)
    h = tpkit.hinf_state_feedback(A, B, relaxation="tuan")
    assert h.success, h.status
    np.testing.assert_allclose(h.bound, cvx_hinf(A, B, tuan=True), rtol=1e-5)
    # Never more conservative than the plain pairs.
    assert h.bound <= tpkit.hinf_state_feedback(A, B).bound * (1 + 1e-6)
    a = tpkit.hinf_analysis(A, B, h.gains, relaxation="tuan")
    np.testing.assert_allclose(a.bound, cvx_hinf(A, B, F=h.gains, tuan=True), rtol=1e-5)
    h2 = tpkit.h2_state_feedback(A, B, relaxation="tuan")
    np.testing.assert_allclose(h2.bound, cvx_h2(A, B, tuan=True), rtol=1e-5)
    assert h2.bound <= tpkit.h2_state_feedback(A, B).bound * (1 + 1e-6)
    box, x0 = [(0, -1.0, 1.0), (1, -0.5, 2.0)], [1.0, 1.0, 0.5]
    d = tpkit.state_feedback_for_region(A, B, box=box, x0=x0, input_bound=[2.0], relaxation="tuan")
    np.testing.assert_allclose(d.bound, cvx_region(A, B, box, x0, input_bound=[2.0], tuan=True), rtol=1e-5)
    assert d.bound >= tpkit.state_feedback_for_region(A, B, box=box, x0=x0, input_bound=[2.0]).bound * (1 - 1e-6)
    e = tpkit.state_feedback_ellipsoid(A, B, h.gains, box=box, x0=x0, relaxation="tuan")
    np.testing.assert_allclose(e.reference_scale, cvx_state_feedback_ellipsoid(A, B, h.gains, box, x0, TIGHT, tuan=True), rtol=1e-5)
    with pytest.raises(tpkit.InvalidInputError, match="slack"):
        tpkit.hinf_state_feedback(A, B, relaxation="slack")
    with pytest.raises(tpkit.InvalidInputError, match="slack"):
        tpkit.state_feedback_ellipsoid(A, B, h.gains, box=box, x0=x0, relaxation="slack")
