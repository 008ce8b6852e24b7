"""Relaxed vertex-pair conditions (Tuan et al., IEEE TFS 9(2), 2001): the same LMIs in cvxpy +
Clarabel on seeded random polytopes and on the wing's CNO vertices, and never more conservative
than the plain pairs."""
import numpy as np
import pytest

import tpkit

cp = pytest.importorskip("cvxpy")


# Clarabel's default `reduced_tol_gap_rel`: the relative gap an "almost solved" (our
# SolvedInaccurate) solve is guaranteed to.
CLARABEL_REDUCED_GAP_REL = 5e-5


def spread_polytope(seed, R=4, n=3):
    """Vertices whose input matrices differ (so that the pair conditions bind)."""
    g = np.random.default_rng(seed)
    a0, b0 = g.normal(size=(n, n)), g.normal(size=(n, 1))
    a0 -= (np.linalg.eigvals(a0).real.max() - 0.3) * np.eye(n)
    return a0 + 0.3 * g.normal(size=(R, n, n)), b0 + 0.4 * g.normal(size=(R, n, 1))


def cvx_tuan_min_input(A, B, alpha, phi, tol=None):
    """min mu^2 with X >= phi^2 I, [X M_r'; M_r mu^2 I] >= 0, Gamma_rr <= 0 and Tuan's
    (2/(R-1)) Gamma_rr + Gamma_rs + Gamma_sr <= 0 for r != s."""
    R, n, m = B.shape
    X, t = cp.Variable((n, n), symmetric=True), cp.Variable()
    M = [cp.Variable((m, n)) for _ in range(R)]
    sym = lambda E: (E + E.T) / 2  # noqa: E731

    def gamma(r, s):
        return A[r] @ X + X @ A[r].T - B[r] @ M[s] - M[s].T @ B[r].T + 2 * alpha * X

    cons = [X - phi ** 2 * np.eye(n) >> 0]
    for r in range(R):
        cons.append(sym(gamma(r, r)) << 0)
        cons.append(cp.bmat([[X, M[r].T], [M[r], t * np.eye(m)]]) >> 0)
        for s in range(R):
            if s != r:
                cons.append(sym(2 / (R - 1) * gamma(r, r) + gamma(r, s) + gamma(s, r)) << 0)
    cp.Problem(cp.Minimize(t), cons).solve(solver="CLARABEL", **(tol or {}))
    return float(t.value)


@pytest.mark.parametrize("seed", [0, 3, 4])
def test_tuans_lmis_agree_with_cvxpy_and_are_never_tighter(seed):
    A, B = spread_polytope(seed)
    alpha, phi = 0.05, 1.0
    tuan = tpkit.state_feedback(A, B, alpha, objective="min_input", initial_state_bound=phi, relaxation="tuan")
    plain = tpkit.state_feedback(A, B, alpha, objective="min_input", initial_state_bound=phi)
    assert tuan.success and plain.success, (tuan.status, plain.status)
    ref = cvx_tuan_min_input(A, B, alpha + tuan.controller.rate_margin, phi)
    np.testing.assert_allclose(tuan.input_bound ** 2, ref, rtol=1e-5)
    # A larger feasible set: the smallest input bound is no larger — to the accuracy of the two
    # solves: 1e-6 when both are solved to Clarabel's full tolerances, its reduced relative gap
    # tolerance (5e-5, `reduced_tol_gap_rel`) when one stopped there (status SolvedInaccurate).
    exact = tuan.status == "Solved" and plain.status == "Solved"
    accuracy = 1e-6 if exact else CLARABEL_REDUCED_GAP_REL
    assert tuan.input_bound <= plain.input_bound * (1 + accuracy), (tuan.status, plain.status)
    # The largest decay rate, likewise (to the search's tolerance).
    r_t = tpkit.max_decay_rate(A, B, relaxation="tuan", max_rate=20.0)
    r_p = tpkit.max_decay_rate(A, B, max_rate=20.0)
    assert r_t.success and r_p.success
    assert r_t.rate >= r_p.rate - 2e-3, (r_t.rate, r_p.rate)
    # The controller really is stabilising at every vertex at its rate.
    F = r_t.design.controller_gains
    for r in range(A.shape[0]):
        assert np.linalg.eigvals(A[r] - B[r] @ F[r]).real.max() <= -r_t.rate + 1e-6


def test_tuans_lmis_on_the_wing_cno_vertices(wing_design):
    A, B, _, _ = wing_design
    alpha, phi = 1.0, float(np.hypot(0.01, 0.1))
    tuan = tpkit.state_feedback(A, B, alpha, objective="min_input", initial_state_bound=phi, relaxation="tuan")
    assert tuan.success, tuan.status
    ref = cvx_tuan_min_input(A, B, alpha + tuan.controller.rate_margin, phi,
                             tol=dict(tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11, max_iter=500))
    np.testing.assert_allclose(tuan.input_bound ** 2, ref, rtol=1e-5)
    with pytest.raises(tpkit.InvalidInputError, match="plain"):
        tpkit.state_feedback(A, B, alpha, relaxation="slackish")


def cvx_slack_min_input(A, B, alpha, phi, tol=None):
    """min mu^2 with X >= phi^2 I, [X M_r'; M_r mu^2 I] >= 0 and Liu & Zhang's slack conditions:
    Gamma_rr <= Z_rr, Gamma_rs + Gamma_sr <= Z_rs + Z_rs' (r < s), [Z_rs] <= 0."""
    R, n, m = B.shape
    X, t = cp.Variable((n, n), symmetric=True), cp.Variable()
    M = [cp.Variable((m, n)) for _ in range(R)]
    Zd = [cp.Variable((n, n), symmetric=True) for _ in range(R)]
    Zo = {(r, s): cp.Variable((n, n)) for r in range(R) for s in range(r + 1, R)}
    sym = lambda E: (E + E.T) / 2  # noqa: E731

    def gamma(r, s):
        return A[r] @ X + X @ A[r].T - B[r] @ M[s] - M[s].T @ B[r].T + 2 * alpha * X

    cons = [X - phi ** 2 * np.eye(n) >> 0]
    for r in range(R):
        cons.append(sym(gamma(r, r) - Zd[r]) << 0)
        cons.append(cp.bmat([[X, M[r].T], [M[r], t * np.eye(m)]]) >> 0)
        for s in range(r + 1, R):
            cons.append(sym(gamma(r, s) + gamma(s, r) - Zo[r, s] - Zo[r, s].T) << 0)
    big = cp.bmat([[Zd[r] if r == s else (Zo[r, s] if r < s else Zo[s, r].T) for s in range(R)] for r in range(R)])
    cons.append(sym(big) << 0)
    cp.Problem(cp.Minimize(t), cons).solve(solver="CLARABEL", **(tol or {}))
    return float(t.value)


@pytest.mark.parametrize("seed", [0, 3])
def test_the_slack_relaxation_agrees_with_cvxpy_and_is_never_tighter(seed):
    A, B = spread_polytope(seed)
    alpha, phi = 0.05, 1.0
    slack = tpkit.state_feedback(A, B, alpha, objective="min_input", initial_state_bound=phi, relaxation="slack")
    plain = tpkit.state_feedback(A, B, alpha, objective="min_input", initial_state_bound=phi)
    assert slack.success and plain.success, (slack.status, plain.status)
    ref = cvx_slack_min_input(A, B, alpha + slack.controller.rate_margin, phi,
                              tol=dict(tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11, max_iter=500))
    np.testing.assert_allclose(slack.input_bound ** 2, ref, rtol=1e-5)
    assert slack.input_bound <= plain.input_bound * (1 + 1e-6)
    r_s, r_p = tpkit.max_decay_rate(A, B, relaxation="slack", max_rate=20.0), tpkit.max_decay_rate(A, B, max_rate=20.0)
    assert r_s.success and r_s.rate >= r_p.rate - 2e-3, (r_s.rate, r_p.rate)


def test_the_slack_relaxation_refuses_the_wings_size(wing_design):
    A, B, _, _ = wing_design
    with pytest.raises(tpkit.InvalidInputError, match="96 × 96"):
        tpkit.state_feedback(A, B, 1.0, relaxation="slack")
