"""The certified-against-observed stability map: the certificate checked with numpy on its own
terms (every vertex-pair decrease block, the faces, the level), its optimum against cvxpy, and
the map's outcomes against single simulations."""
import numpy as np
import pytest

import tpkit

RATE_MARGIN = 2.5e-4  # tp_lmi::theorems::default_rate_margin(0)


def loop_matrices(A, B, C, F, K):
    """M_rs = [[A_r - B_r F_s, B_r F_s], [0, A_r - K_s C_r]] of the (x, e) loop."""
    R, n = A.shape[0], A.shape[1]
    M = np.zeros((R, R, 2 * n, 2 * n))
    for r in range(R):
        for s in range(R):
            bf, kc = B[r] @ F[s], K[s] @ C[r]
            M[r, s] = np.block([[A[r] - bf, bf], [np.zeros((n, n)), A[r] - kc]])
    return M


def decrease_blocks(M):
    R = M.shape[0]
    for r in range(R):
        for s in range(r, R):
            yield (M[r, r], 2.0) if r == s else (M[r, s] + M[s, r], 4.0)


def test_the_wing_certificate_holds_on_its_own_terms(wing_cno, wing_design):
    A, B, C, s = wing_design
    plant = tpkit.wing_plant(20.0, model=wing_cno)
    opts = dict(t_final=2.0, dt=5e-4, schedule_states=(1, 2, 3), fixed_params={0: 20.0}, C=np.eye(2, 4))
    r = tpkit.stability_region(plant, wing_cno, s, states=(0, 1), ranges=((-0.05, 0.05), (-1.2, 1.2)), points=7, **opts)
    assert r.certificate is tpkit.LmiStatus.SOLVED
    assert r.counts["certified"] >= 1 and r.counts["certified_not_converged"] == 0
    X = r.certificate_matrix
    assert np.linalg.eigvalsh(X).min() > 0
    # The certificate covers the loop as simulated: U fixed at 20 m/s, so the vertex systems and
    # gains of the slice U = 20 (mode 0 contracted with its weights there, 8 of the 24).
    w = wing_cno.weights_at([20.0, 0.0, 0.0, 0.0])[0]
    A, B, C, F, K = (np.tensordot(w, v.reshape(3, 8, *v.shape[1:]), axes=1) for v in
                     (A, B, C, s.controller.gains, s.observer.gains))
    for S, k in decrease_blocks(loop_matrices(A, B, C, F, K)):
        G = S @ X + X @ S.T
        assert np.linalg.eigvalsh(G).max() < 0, k
    for i, b in ((1, 0.1), (2, 2.5), (3, 2.5)):  # the faces of alpha, hdot, alphadot
        assert X[i, i] <= b * b * (1 + 1e-9)
    for i, h in enumerate(r.values0):
        for j, a in enumerate(r.values1):
            z = np.array([h, a, 0, 0, h, a, 0, 0])
            np.testing.assert_allclose(r.level[i, j], z @ np.linalg.solve(X, z), rtol=1e-7, atol=1e-12)
    # The observed outcomes are those of single runs.
    i, j = 3, 6
    one = tpkit.simulate(plant, wing_cno, s, x0=[r.values0[i], r.values1[j], 0, 0], **opts)
    assert (r.observed[i, j] is tpkit.Observed.DIVERGED) == (one.status is tpkit.SimStatus.DIVERGED)
    with pytest.raises(tpkit.InvalidInputError, match="true state"):
        tpkit.stability_region(plant, wing_cno, s, ranges=((-0.05, 0.05), (-1, 1)), points=3, scheduling="estimated",
                               **{**opts, "t_final": 0.01})


TIGHT = dict(tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11, max_iter=500)


def cvx_certificate(M, R, faces):
    """tp_lmi::invariant written out in cvxpy + Clarabel: max t, X >= t R, every vertex-pair
    decrease block at the rate margin, and the faces X[i, i] <= b_i^2 (|x_i| <= b_i)."""
    cp = pytest.importorskip("cvxpy")
    nz = R.shape[0]
    X, t = cp.Variable((nz, nz), symmetric=True), cp.Variable()
    cons = [X >> t * R] + [X[i, i] <= b * b for i, b in faces]
    for S, k in decrease_blocks(M):
        G = S @ X + X @ S.T + k * RATE_MARGIN * X
        cons.append((G + G.T) / 2 << 0)
    cp.Problem(cp.Maximize(t), cons).solve(solver="CLARABEL", **TIGHT)
    return t.value


def reference_shape(corners, half_widths):
    """R = mean of z zᵀ over the slice's corners z = (x, x) (observer from 0), + 0.01 diag r²
    (r_i: the corners' largest |x_i|, else the bound of x_i's face)."""
    zs = [np.concatenate([c, c]) for c in corners]
    r = np.concatenate([half_widths, half_widths])
    return sum(np.outer(z, z) for z in zs) / len(zs) + 1e-2 * np.diag(r ** 2)


def random_tp_polytope(seed, n=3):
    """Three vertex systems (stable centre, spread as a TP model's) blended by the degree-2
    Bernstein weights of p = x_0 on [-1, 1]; y = x_0."""
    rng = np.random.default_rng(seed)
    A0, B0 = rng.normal(size=(n, n)), rng.normal(size=(n, 1))
    A0 -= (np.linalg.eigvals(A0).real.max() + 0.5) * np.eye(n)
    A = A0 + 0.3 * rng.normal(size=(3, n, n))
    B = B0 + 0.1 * rng.normal(size=(3, n, 1))
    x = np.linspace(-1.0, 1.0, 41)
    t = (x + 1) / 2
    w = np.c_[(1 - t) ** 2, 2 * t * (1 - t), t ** 2]
    return tpkit.TPModel.from_arrays(np.concatenate([A, B], axis=2), [w], [x])


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_certificate_is_the_optimum_cvxpy_finds_on_random_polytopes(seed):
    tp = random_tp_polytope(seed)
    A, B, C = tpkit.vertex_systems(tp, 3, 1, C=[[1.0, 0.0, 0.0]])
    d = tpkit.output_feedback(A, B, C, 0.3, 0.9, model=tp)
    assert d.success, d.message
    ranges = ((-0.5, 0.5), (-1.0, 1.0))
    def plant(t, x, u):  # the TP model itself, p = x_0
        return tp.evaluate([x[0]], clamp=True) @ np.concatenate([x, u])

    r = tpkit.stability_region(plant, tp, d, states=(1, 2), ranges=ranges, points=3, t_final=0.5, dt=1e-2)
    assert r.certificate is tpkit.LmiStatus.SOLVED
    corners = [np.array([0.0, a, b]) for a in ranges[0] for b in ranges[1]]
    R = reference_shape(corners, np.array([1.0, 0.5, 1.0]))  # r_0: the face's bound
    M = loop_matrices(A, B, C, d.controller.gains, d.observer.gains)
    np.testing.assert_allclose(r.reference_scale, cvx_certificate(M, R, [(0, 1.0)]), rtol=1e-5)


def test_the_certificate_is_the_optimum_cvxpy_finds():
    tp = tpkit.transform(lambda p: [[0, 1, 0], [-1 - 0.5 * p[0], -1, 1]], [(-1, 1)], 21).hull("cno")
    A, B, C = tpkit.vertex_systems(tp, 2, 1, C=[[1.0, 0.0]])
    d = tpkit.output_feedback(A, B, C, 1.0, 3.0, model=tp)
    ranges = ((-2.0, 2.0), (-1.0, 1.0))
    r = tpkit.stability_region("qlpv", tp, d, ranges=ranges, points=3, t_final=1.0, dt=1e-2)
    assert r.certificate is tpkit.LmiStatus.SOLVED
    # The same problem written out (tp_lmi::invariant): max t, X >= t R, decrease at the rate
    # margin, the face |x0| <= 1, R from the slice's four corners (observer from 0: z = (x, x)).
    corners = [np.array([a, b]) for a in ranges[0] for b in ranges[1]]
    R = reference_shape(corners, np.array([2.0, 1.0]))
    M = loop_matrices(A, B, C, d.controller.gains, d.observer.gains)
    np.testing.assert_allclose(r.reference_scale, cvx_certificate(M, R, [(0, 1.0)]), rtol=1e-5)


def test_the_wing_certificate_is_the_optimum_cvxpy_finds(wing_cno, wing_design):
    """On the wing at U = 20 m/s: the 8 vertex systems of the slice, the faces of alpha, hdot,
    alphadot, the corners of h(0) x alpha(0)."""
    A, B, C, s = wing_design
    plant = tpkit.wing_plant(20.0, model=wing_cno)
    ranges = ((-0.05, 0.05), (-0.1, 0.1))
    r = tpkit.stability_region(plant, wing_cno, s, states=(0, 1), ranges=ranges, points=3, t_final=0.01,
                               schedule_states=(1, 2, 3), fixed_params={0: 20.0}, C=np.eye(2, 4))
    assert r.certificate is tpkit.LmiStatus.SOLVED
    w = wing_cno.weights_at([20.0, 0.0, 0.0, 0.0])[0]
    A, B, C, F, K = (np.tensordot(w, v.reshape(3, 8, *v.shape[1:]), axes=1) for v in
                     (A, B, C, s.controller.gains, s.observer.gains))
    corners = [np.array([a, b, 0.0, 0.0]) for a in ranges[0] for b in ranges[1]]
    R = reference_shape(corners, np.array([0.05, 0.1, 2.5, 2.5]))  # r of hdot, alphadot: their faces
    t = cvx_certificate(loop_matrices(A, B, C, F, K), R, [(1, 0.1), (2, 2.5), (3, 2.5)])
    np.testing.assert_allclose(r.reference_scale, t, rtol=1e-5)


def test_the_stability_region_example_runs(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "examples" / "stability_region.py"
    out = subprocess.run([sys.executable, str(script), "--points", "3", "--grid", "14"], capture_output=True, text=True,
                         timeout=600, cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "certificate Solved" in out.stdout and "'certified_not_converged': 0" in out.stdout, out.stdout


def test_random_points_of_the_certified_ellipsoid_never_leave_omega(wing_cno, wing_design):
    """1000 seeded initial states inside E (observer from 0) on the nonlinear wing: none leaves
    Omega, and all converge; with an input bound, |u| stays below it."""
    A, B, C, s = wing_design
    plant = tpkit.wing_plant(20.0, model=wing_cno)
    opts = dict(schedule_states=(1, 2, 3), fixed_params={0: 20.0}, C=np.eye(2, 4))
    for bound in (None, [2.0]):
        r = tpkit.stability_region(plant, wing_cno, s, ranges=((-0.05, 0.05), (-0.1, 0.1)), points=3, t_final=0.01,
                                   input_bound=bound, **opts)
        assert r.certificate in (tpkit.LmiStatus.SOLVED, tpkit.LmiStatus.SOLVED_INACCURATE), (bound, r.certificate)
        X = r.certificate_matrix
        J = np.vstack([np.eye(4), np.eye(4)])  # z = (x, x - 0)
        L = np.linalg.cholesky(J.T @ np.linalg.solve(X, J))
        rng = np.random.default_rng(7)
        g = rng.normal(size=(1000, 4))
        u = g / np.linalg.norm(g, axis=1, keepdims=True) * rng.uniform(size=(1000, 1)) ** 0.25
        x0s = np.linalg.solve(L.T, u.T).T  # x0^T (J^T X^-1 J) x0 = |u|^2 <= 1
        b = tpkit.simulate_batch(plant, wing_cno, s, x0s, t_final=2.0, dt=2e-4, stop_outside_domain=True, record_every=1,
                                 **opts)
        assert not any(st is tpkit.SimStatus.LEFT_DOMAIN for st in b.status)
        assert b.success.all() and np.all(b.time_outside_domain == 0)
        if bound is not None:
            assert b.peak_inputs.max() <= bound[0]
