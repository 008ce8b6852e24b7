"""Parameter-dependent Lyapunov functions (Mozelli, Palhares & Avellar 2009): the same LMIs in
cvxpy + Clarabel on seeded random polytopes and on the wing's CNO vertices, the rate bounds of
the weights against a hand computation, and the design in a closed loop."""
import numpy as np
import pytest

import tpkit

cp = pytest.importorskip("cvxpy")


def polytope(seed, R=3, n=2):
    """Vertices whose input matrices differ; a mildly unstable centre."""
    g = np.random.default_rng(seed)
    a0, b0 = g.normal(size=(n, n)), g.normal(size=(n, 1))
    a0 -= (np.linalg.eigvals(a0).real.max() - 0.3) * np.eye(n)
    return a0 + 0.3 * g.normal(size=(R, n, n)), b0 + 0.2 * g.normal(size=(R, n, 1))


def cvx_feasible(A, B, alpha, mu, assignment, phi, tol=None):
    """The conditions of tp_lmi::parameter_dependent: P_l >= I, G + G' >= I, P_l + X >= 0 (phi_l > 0),
    Upsilon_ii <= 0 and Upsilon_ij + Upsilon_ji <= 0 (i < j), with
    Upsilon_ij = [P_phi + 2 alpha P_(j) + N + N', P_(j) - G + mu N'; ., -mu (G + G')],
    N = A_i G - B_i K_j, P_phi = sum_l phi_l (P_l + X)."""
    R, n, m = B.shape
    L = len(phi)
    P = [cp.Variable((n, n), symmetric=True) for _ in range(L)]
    X = cp.Variable((n, n), symmetric=True)
    G = cp.Variable((n, n))
    K = [cp.Variable((m, n)) for _ in range(R)]
    pphi = sum(phi[l] * (P[l] + X) for l in range(L))
    sym = lambda E: (E + E.T) / 2  # noqa: E731

    def ups(i, j):
        N = A[i] @ G - B[i] @ K[j]
        pj = P[assignment[j]]
        return cp.bmat([[pphi + 2 * alpha * pj + N + N.T, pj - G + mu * N.T], [pj - G.T + mu * N, -mu * (G + G.T)]])

    cons = [sym(G + G.T) - np.eye(n) >> 0]
    for l in range(L):
        cons.append(P[l] - np.eye(n) >> 0)
        if phi[l] > 0:
            cons.append(P[l] + X >> 0)
    for i in range(R):
        cons.append(sym(ups(i, i)) << 0)
        for j in range(i + 1, R):
            cons.append(sym(ups(i, j) + ups(j, i)) << 0)
    prob = cp.Problem(cp.Minimize(0), cons)
    try:
        prob.solve(solver="CLARABEL", **(tol or {}))
    except cp.error.SolverError:
        return "solver_error"
    return prob.status


def feasible(status):
    return status in ("optimal", "optimal_inaccurate")


def cvx_max_rate(A, B, mu, assignment, phi, hi=30.0, tol=1e-5):
    lo = 0.0
    assert cvx_feasible(A, B, 0.0, mu, assignment, phi) == "optimal"
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if feasible(cvx_feasible(A, B, mid, mu, assignment, phi)) else (lo, mid)
    return lo


@pytest.mark.parametrize("seed", [1, 7])
def test_the_largest_rate_agrees_with_cvxpy(seed):
    A, B = polytope(seed)
    dep = tpkit.LyapunovDependence.per_vertex([0.8, 0.5, 1.2])
    mu = 0.05
    ours = tpkit.max_parameter_dependent_rate(A, B, dependence=dep, finsler=[mu], refine=False, tol=1e-6, max_rate=30.0,
                                              scaling=False)
    assert ours.success, ours.design.status
    # Our design claims alpha and solves at alpha + delta; cvxpy's bisection finds where the
    # conditions stop being feasible.
    ref = cvx_max_rate(A, B, mu, dep.assignment, dep.rate_bounds)
    delta = ours.design.controller.rate_margin
    np.testing.assert_allclose(ours.rate + delta, ref, rtol=2e-4)
    # The same verdicts away from the boundary, with the default scaling on.
    for factor, expected in ((0.9, True), (1.1, False)):
        s = tpkit.parameter_dependent_state_feedback(A, B, factor * ref, dependence=dep, finsler=mu)
        assert s.success is expected, (factor, s.status)
        assert cvx_feasible(A, B, factor * ref, mu, dep.assignment, dep.rate_bounds) == ("optimal" if expected else "infeasible")


def test_the_wing_cno_vertices_give_the_same_verdicts(wing_cno):
    A, B, _ = tpkit.vertex_systems(wing_cno, 4, 1, C=np.eye(2, 4))
    # The Lyapunov function depends on the airspeed mode (held constant in a run: rate 0) and
    # on the pitch mode with |d alpha/dt| <= 2.5 rad/s (the pitch rate's range in Omega).
    dep = tpkit.lyapunov_dependence(wing_cno, [0.0, 2.5, np.inf, np.inf], modes=[0, 1])
    assert dep.groups == 6 and dep.modes == (0, 1)
    mu = 1e-3
    solved = tpkit.parameter_dependent_state_feedback(A, B, 1.0, dependence=dep, finsler=mu)
    refused = tpkit.parameter_dependent_state_feedback(A, B, 4.0, dependence=dep, finsler=mu)
    assert solved.success and not refused.success, (solved.status, refused.status)
    # cvxpy on the same, scaled, data (the exact power-of-two similarity our LMIs are solved in).
    d = solved.controller.state_scaling
    As = A * d[None, None, :] / d[None, :, None]
    Bs = B / d[None, :, None]
    tol = dict(tol_gap_abs=1e-9, tol_gap_rel=1e-9, tol_feas=1e-9, max_iter=400)
    yes = cvx_feasible(As, Bs, 1.0 + solved.controller.rate_margin, mu, dep.assignment, dep.rate_bounds, tol)
    no = cvx_feasible(As, Bs, 4.0, mu, dep.assignment, dep.rate_bounds, tol)
    # Clarabel's infeasibility certificate on the wing's data is flagged inaccurate: the verdict
    # is the same.
    assert yes == "optimal" and no in ("infeasible", "infeasible_inaccurate"), (yes, no)


def test_the_rate_bounds_of_the_weights_are_the_hand_computed_ones():
    # Two modes with weights linear in p on [0, 1] and [0, 2]: slopes 1 and 1/2, peaks 1.
    x, y = np.linspace(0, 1, 5), np.linspace(0, 2, 9)
    w0 = np.stack([1 - x, x], axis=1)
    w1 = np.stack([1 - y / 2, y / 2], axis=1)
    core = np.random.default_rng(0).normal(size=(2, 2, 1, 2))
    tp = tpkit.TPModel.from_arrays(core, [w0, w1], [x, y])
    both = tpkit.lyapunov_dependence(tp, [3.0, 4.0])
    # phi_l = 3 * 1 * 1 + 4 * (1/2) * 1 = 5 for every l; vertex (i0, i1) -> l = 2 i0 + i1.
    np.testing.assert_allclose(both.rate_bounds, [5.0] * 4)
    assert both.assignment.tolist() == [0, 1, 2, 3]
    second = tpkit.lyapunov_dependence(tp, [np.inf, 4.0], modes=[1])
    np.testing.assert_allclose(second.rate_bounds, [2.0, 2.0])
    assert second.assignment.tolist() == [0, 1, 0, 1]
    none = tpkit.lyapunov_dependence(tp, [np.inf, np.inf], modes=[])
    assert none.assignment.tolist() == [0] * 4 and none.rate_bounds.tolist() == [0.0]
    with pytest.raises(tpkit.InvalidInputError, match="parameter 0"):
        tpkit.lyapunov_dependence(tp, [-1.0, 1.0])
    with pytest.raises(tpkit.InvalidInputError, match="mode 2 does not exist"):
        tpkit.lyapunov_dependence(tp, [1.0, 1.0], modes=[2])
    with pytest.raises(tpkit.ShapeError):
        tpkit.lyapunov_dependence(tp, [1.0])
    raw = tpkit.TPModel.from_arrays(core, [w0 * 2, w1], [x, y])
    with pytest.raises(tpkit.InvalidInputError, match="sum-normalised"):
        tpkit.lyapunov_dependence(raw, [1.0, 1.0])


def test_bad_dependences_are_clear_errors():
    A, B = polytope(1)
    with pytest.raises(tpkit.InvalidInputError, match="LyapunovDependence"):
        tpkit.parameter_dependent_state_feedback(A, B, 0.5, dependence=[0, 1, 2])
    with pytest.raises(tpkit.ShapeError, match="Lyapunov assignment"):
        tpkit.parameter_dependent_state_feedback(A, B, 0.5, dependence=tpkit.LyapunovDependence.per_vertex([0.0, 0.0]))
    with pytest.raises(tpkit.InvalidInputError, match="slack"):
        tpkit.parameter_dependent_state_feedback(A, B, 0.5, dependence=tpkit.LyapunovDependence.common(3), relaxation="slack")
    with pytest.raises(tpkit.InvalidInputError, match="finsler"):
        tpkit.parameter_dependent_state_feedback(A, B, 0.5, dependence=tpkit.LyapunovDependence.common(3), finsler=-1.0)


def test_the_design_runs_in_a_closed_loop_and_is_saved(tmp_path):
    # The pendulum-like model: gains blended by the model's own weights, like every design.
    f = lambda p: np.array([[0.0, 1.0, 0.0], [9.81 * np.sinc(p[0] / np.pi), -0.1, 1.0]])  # noqa: E731
    tp = tpkit.transform(f, [(-1.0, 1.0)], 41).hull("cno")
    A, B, C = tpkit.vertex_systems(tp, 2, 1, C=np.eye(2))
    dep = tpkit.lyapunov_dependence(tp, [3.0])
    r = tpkit.max_parameter_dependent_rate(A, B, dependence=dep, max_rate=10.0, model=tp)
    assert r.success and r.rate > 0.5
    assignment, bounds, mu = r.design.controller.lyapunov_dependence
    assert assignment == dep.assignment.tolist() and np.allclose(bounds, dep.rate_bounds) and mu > 0
    assert r.design.controller.lyapunov.shape == (dep.groups, 2, 2)
    F = r.design.controller_gains
    for k in range(A.shape[0]):
        assert np.linalg.eigvals(A[k] - B[k] @ F[k]).real.max() <= -r.rate + 1e-8
    path = tmp_path / "pdlf.json"
    r.design.save(path)
    back = tpkit.load(path)
    np.testing.assert_allclose(back.controller.lyapunov, r.design.controller.lyapunov)
    assert back.controller.lyapunov_dependence == r.design.controller.lyapunov_dependence
