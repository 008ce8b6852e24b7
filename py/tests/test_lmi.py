import numpy as np
import pytest

import tpkit


def random_polytope(seed, r=4, n=3, m=1, q=2):
    g = np.random.default_rng(seed)
    a0, b0 = g.normal(size=(n, n)), g.normal(size=(n, m))
    A = np.stack([a0 + 0.1 * g.normal(size=(n, n)) for _ in range(r)])
    B = np.stack([b0 + 0.02 * g.normal(size=(n, m)) for _ in range(r)])
    C = np.stack([np.eye(q, n)] * r)
    return A, B, C


def test_closed_loop_vertex_eigenvalues(wing_design):
    A, B, C, s = wing_design
    F, K = s.controller_gains, s.observer_gains
    for r in range(A.shape[0]):
        assert np.linalg.eigvals(A[r] - B[r] @ F[r]).real.max() <= -1.5 + 1e-6
        assert np.linalg.eigvals(A[r] - K[r] @ C[r]).real.max() <= -4.5 + 1e-6
    assert s.verification["controller"].passed and s.verification["observer"].passed


def cvxpy_min_input_bound(A, B, alpha, phi, eps, solver):
    cp = pytest.importorskip("cvxpy")
    R, n, m = B.shape
    X = cp.Variable((n, n), symmetric=True)
    M = [cp.Variable((m, n)) for _ in range(R)]
    t = cp.Variable()
    I = np.eye(n)
    cons = [X - phi**2 * I >> 0]
    G = [A[r] @ X + X @ A[r].T + 2 * alpha * X for r in range(R)]
    sym = lambda E: (E + E.T) / 2
    for r in range(R):
        cons.append(-sym(G[r] - B[r] @ M[r] - M[r].T @ B[r].T) - eps * I >> 0)
        cons.append(cp.bmat([[X, M[r].T], [M[r], t * np.eye(m)]]) >> 0)
        for q in range(r + 1, R):
            pair = G[r] + G[q] - B[r] @ M[q] - M[q].T @ B[r].T - B[q] @ M[r] - M[r].T @ B[q].T
            cons.append(-sym(pair) >> 0)
    prob = cp.Problem(cp.Minimize(t), cons)
    prob.solve(solver=solver)
    assert prob.status in ("optimal", "optimal_inaccurate"), prob.status
    return float(t.value)


@pytest.mark.parametrize("seed", [0, 2])
def test_objective_agrees_with_cvxpy_clarabel(seed):
    pytest.importorskip("clarabel")
    A, B, C = random_polytope(seed)
    alpha, phi = 0.3, 1.0
    s = tpkit.state_feedback(A, B, alpha, objective="min_input", initial_state_bound=phi)
    assert s.success, s.status
    mu2 = s.input_bound**2
    # The design's LMIs are solved at alpha + rate_margin (its claimed rate is alpha).
    ref = cvxpy_min_input_bound(A, B, alpha + s.controller.rate_margin, phi, 0.0, "CLARABEL")
    assert abs(mu2 - ref) <= 1e-5 * abs(ref), (mu2, ref)


def cvxpy_feasible(A, B, alpha):
    """The decay LMIs (vertices and pairs) at alpha in cvxpy + Clarabel, normalised by X >= I."""
    cp = pytest.importorskip("cvxpy")
    R, n, m = B.shape
    X = cp.Variable((n, n), symmetric=True)
    M = [cp.Variable((m, n)) for _ in range(R)]
    sym = lambda E: (E + E.T) / 2
    G = [A[r] @ X + X @ A[r].T + 2 * alpha * X for r in range(R)]
    cons = [X - np.eye(n) >> 0]
    for r in range(R):
        cons.append(-sym(G[r] - B[r] @ M[r] - M[r].T @ B[r].T) >> 0)
        for q in range(r + 1, R):
            cons.append(-sym(G[r] + G[q] - B[r] @ M[q] - M[q].T @ B[r].T - B[q] @ M[r] - M[r].T @ B[q].T) >> 0)
    prob = cp.Problem(cp.Minimize(0), cons)
    try:
        prob.solve(solver="CLARABEL")
    except cp.error.SolverError:
        # Clarabel (through cvxpy 1.9.4, clarabel 0.11.1) can stop without a verdict right at the
        # boundary of feasibility (the wing's CNO vertices at alpha = 2.48681, inside tpkit's
        # bracket): a rate it cannot show feasible counts as infeasible, as a rate it calls
        # inaccurate-infeasible does.
        return False
    return prob.status in ("optimal", "optimal_inaccurate")


def cvxpy_bisection(A, B, hi, tol=2e-4):
    lo = 0.0
    assert cvxpy_feasible(A, B, lo)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cvxpy_feasible(A, B, mid) else (lo, mid)
    return lo


def stabilisable_polytopes(count):
    out = []
    for seed in range(40):
        A, B, C = random_polytope(seed)
        r = tpkit.max_decay_rate(A, B, max_rate=20.0)
        if r.success and r.outcome == "Found":
            out.append((A, B, r))
        if len(out) == count:
            return out
    raise AssertionError("fewer stabilisable seeds than asked for")


def test_max_decay_rate_agrees_with_a_cvxpy_bisection():
    pytest.importorskip("clarabel")
    for A, B, r in stabilisable_polytopes(2):
        ref = cvxpy_bisection(A, B, hi=r.bracket[1] + 0.5)
        assert abs(r.rate - ref) <= 2e-3, (r.rate, ref, r.bracket)
        F = r.design.controller_gains
        for k in range(A.shape[0]):
            assert np.linalg.eigvals(A[k] - B[k] @ F[k]).real.max() <= -r.rate + 1e-9
        assert r.solves < 14


def test_max_decay_rate_on_the_wing_cno_vertices(wing_design):
    pytest.importorskip("clarabel")
    A, B, C, _ = wing_design
    r = tpkit.max_decay_rate(A, B, max_rate=20.0)
    assert r.success and r.outcome == "Found", r.message
    ref = cvxpy_bisection(A, B, hi=r.bracket[1] + 0.2)
    assert abs(r.rate - ref) <= 2e-3, (r.rate, ref)
    of = tpkit.max_decay_rate(A, B, C, design="output_feedback", objective="min_input", initial_state_bound=0.1005, max_rate=20.0)
    assert of.success, of.message
    assert abs(of.observer_rate - 3 * of.rate) < 1e-9 and of.rate <= r.bracket[1]


def test_the_rate_stays_inside_the_search_range():
    # A double integrator reaches any rate: the search stops at max_rate, not beyond it.
    A = np.array([[[0.0, 1.0], [0.0, 0.0]]])
    B = np.array([[[0.0], [1.0]]])
    r = tpkit.max_decay_rate(A, B, max_rate=5.0)
    assert r.outcome == "AtMaxRate" and r.success and 4.9 < r.rate <= 5.0, (r.rate, r.bracket)


def test_no_stabilising_design_is_an_outcome():
    A = np.array([[[1.0, 0.0], [0.0, -1.0]]])
    B = np.array([[[0.0], [1.0]]])
    r = tpkit.max_decay_rate(A, B)
    assert not r.success and r.outcome == "NoStabilisingDesign" and r.rate is None


def test_scaling_switch_keeps_the_answer_on_well_scaled_data():
    for A, B, r in stabilisable_polytopes(1):
        off = tpkit.max_decay_rate(A, B, max_rate=20.0, scaling=False)
        assert off.success and abs(off.rate - r.rate) < 2e-3, (off.rate, r.rate)
        s_on = tpkit.state_feedback(A, B, 0.5 * r.rate)
        s_off = tpkit.state_feedback(A, B, 0.5 * r.rate, scaling=False)
        assert s_on.success and s_off.success
        assert s_off.controller.state_scaling.tolist() == [1.0] * A.shape[1]
