"""Pole regions (D-stability, Chilali & Gahinet 1996): eigenvalues of every vertex and sampled
blend of the closed loop inside the region (numpy, independently of the LMIs), on seeded random
polytopes and on the wing; the same LMIs in cvxpy + Clarabel."""
import numpy as np
import pytest

import tpkit

DELTA = lambda a: 2.5e-4 + 1e-4 * a  # noqa: E731  (tp_lmi::theorems::default_rate_margin)


def polytope(seed, R=3, n=3):
    g = np.random.default_rng(seed)
    a0, b0 = g.normal(size=(n, n)), g.normal(size=(n, 1))
    A = a0 + 0.2 * g.normal(size=(R, n, n))
    B = b0 + 0.1 * g.normal(size=(R, n, 1))
    C = np.tile(np.eye(1, n), (R, 1, 1))
    return A, B, C


def blends(R, seed, count=60):
    g = np.random.default_rng(seed)
    return list(np.eye(R)) + list(g.dirichlet(np.ones(R), size=count))


def assert_inside(region, rate, M, what):
    for z in np.linalg.eigvals(M):
        assert region.contains(z) and z.real < -rate, (what, z)


REGION = tpkit.PoleRegion(disk=(-6.0, 5.8), min_damping=0.4, max_speed=10.0)


@pytest.mark.parametrize("seed", [0, 3, 4])
def test_every_frozen_loop_of_a_random_polytope_has_its_poles_in_the_region(seed):
    A, B, C = polytope(seed)
    d = tpkit.output_feedback(A, B, C, 0.1, 0.3, pole_region=REGION, observer_pole_region=REGION)
    assert d.success, d.message
    F, K = d.controller_gains, d.observer_gains
    for w in blends(A.shape[0], seed):
        Aw, Bw, Cw, Fw, Kw = (np.tensordot(w, X, axes=1) for X in (A, B, C, F, K))
        assert_inside(REGION, 0.1, Aw - Bw @ Fw, ("controller", w))
        assert_inside(REGION, 0.3, Aw - Kw @ Cw, ("observer", w))
    with pytest.raises(tpkit.InvalidInputError, match="min_damping"):
        tpkit.state_feedback(A, B, 0.1, pole_region=tpkit.PoleRegion(min_damping=2.0))
    with pytest.raises(tpkit.InvalidInputError, match="PoleRegion"):
        tpkit.state_feedback(A, B, 0.1, pole_region={"max_speed": 3.0})


def cvx_region_min_input(A, B, alpha, phi, region, tol=None):
    """min mu^2: decay blocks at alpha + delta, the region's blocks with the slack delta (I kron X)
    (doubled for pairs), X >= phi^2 I, [X M'; M mu^2 I] >= 0."""
    cp = pytest.importorskip("cvxpy")
    R, n, m = B.shape
    delta = DELTA(alpha)
    X, t = cp.Variable((n, n), symmetric=True), cp.Variable()
    M = [cp.Variable((m, n)) for _ in range(R)]
    sym = lambda E: (E + E.T) / 2  # noqa: E731
    acl = lambda r, s: A[r] @ X - B[r] @ M[s]  # noqa: E731
    cons = [X - phi ** 2 * np.eye(n) >> 0]

    def region_blocks(ax, w):
        out = []
        if region.disk is not None:
            c, rho = region.disk
            d = -rho * w * X + delta * w * X
            off = -c * w * X + ax
            out.append(cp.bmat([[d, off], [off.T, d]]))
        if region.min_damping is not None:
            z = region.min_damping
            sy = np.sqrt(1 - z * z) * (ax + ax.T) + delta * w * X
            sk = z * (ax - ax.T)
            out.append(cp.bmat([[sy, sk], [sk.T, sy]]))
        if region.max_speed is not None:
            out.append(-(ax + ax.T) - 2 * region.max_speed * w * X + delta * w * X)
        return out

    for r in range(R):
        cons.append(sym(acl(r, r) + acl(r, r).T + 2 * (alpha + delta) * X) << 0)
        cons.append(cp.bmat([[X, M[r].T], [M[r], t * np.eye(m)]]) >> 0)
        cons += [sym(b) << 0 for b in region_blocks(acl(r, r), 1.0)]
        for s in range(r + 1, R):
            pair = acl(r, s) + acl(s, r)
            cons.append(sym(pair + pair.T + 4 * (alpha + delta) * X) << 0)
            cons += [sym(b) << 0 for b in region_blocks(pair, 2.0)]
    cp.Problem(cp.Minimize(t), cons).solve(solver="CLARABEL", **(tol or {}))
    return float(t.value)


@pytest.mark.parametrize("seed", [0, 3])
def test_the_region_design_agrees_with_cvxpy(seed):
    A, B, _ = polytope(seed)
    s = tpkit.state_feedback(A, B, 0.1, objective="min_input", initial_state_bound=1.0, pole_region=REGION)
    assert s.success, s.status
    np.testing.assert_allclose(s.input_bound ** 2, cvx_region_min_input(A, B, 0.1, 1.0, REGION), rtol=1e-5)


def test_a_pole_region_on_the_wing(wing_design):
    """The wing's CNO vertices at the decay rate 1: poles slower than 130 1/s with damping >= 0.05
    (the vertex systems' own open-loop poles reach +11 1/s and the minimal-input design's -107,
    so with one common Lyapunov matrix the regions cannot be much tighter: damping 0.2 is
    infeasible). Every vertex loop inside, and cvxpy agrees."""
    A, B, _, _ = wing_design
    region = tpkit.PoleRegion(min_damping=0.05, max_speed=130.0)
    phi = float(np.hypot(0.01, 0.1))
    s = tpkit.state_feedback(A, B, 1.0, objective="min_input", initial_state_bound=phi, pole_region=region)
    assert s.success, s.status
    F = s.controller_gains
    for r in range(A.shape[0]):
        assert_inside(region, 1.0, A[r] - B[r] @ F[r], r)
    ref = cvx_region_min_input(A, B, 1.0, phi, region, tol=dict(tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11,
                                                                 max_iter=500))
    np.testing.assert_allclose(s.input_bound ** 2, ref, rtol=1e-5)
    tighter = tpkit.state_feedback(A, B, 1.0, objective="min_input", initial_state_bound=phi,
                                   pole_region=tpkit.PoleRegion(min_damping=0.2))
    assert not tighter.success, tighter.status
