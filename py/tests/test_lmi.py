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
    assert s.verification["controller"]["passed"] and s.verification["observer"]["passed"]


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
    ref = cvxpy_min_input_bound(A, B, alpha, phi, 1e-6, "CLARABEL")
    assert abs(mu2 - ref) <= 1e-5 * abs(ref), (mu2, ref)
