"""Side-by-side comparison of tpkit with the tools users have today, on identical data.

    python benches/compare.py            # full comparison (minutes)
    python benches/compare.py --smoke    # tiny sizes, seconds (runs in CI so it cannot rot)

Stages and peers:
  * HOSVD of the wing's qLPV model: numpy full-tensor HOSVD (TP Tool's method: sample the whole
    tensor, SVD of every unfolding), tensorly's ``tucker`` with the same ranks (when installed),
    and tpkit with the dependency mask and without it (streaming).
  * Theorem 1 LMIs on the same vertex systems: cvxpy + Clarabel and cvxpy + SCS (total time =
    modelling + solve, and the solver's own time) against tpkit, objectives side by side.
  * The largest state-feedback decay rate of those vertex systems on [0, 8] to 1e-3 1/s: bisection
    in cvxpy + Clarabel (the rate a parameter, compiled once) against tpkit's certified-rate search
    and tpkit's own bisection on the verified design, with solves and rates.
  * The closed-loop wing simulation: scipy ``solve_ivp`` (RK45) and a fixed-step RK4 in numpy of
    the same closed loop against tpkit, with the final-state difference.
  * The wing as a black box (no mask): tpkit's Tucker cross (``sampling="cross"``) against
    teneva's TT-cross (when installed) — model points evaluated, time, ranks, σ error.

Every case runs in its own subprocess so that its peak memory (ru_maxrss, which includes the
interpreter and numpy, about 75 MB) is its own. Times are medians of ``--repeat`` runs; ratios are
tpkit / peer (below 1: tpkit is faster). SCS is left out of ``--smoke`` (it takes minutes here).
"""
from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time

import numpy as np

OMEGA = [(14.0, 25.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]


# ---------------------------------------------------------------- the wing in numpy (vectorised)
def wing_ab(P: np.ndarray, prm: dict) -> np.ndarray:
    """[A(p) B(p)] for points P (n, 4) -> (n, 4, 5), from the formulas of wing-model.md."""
    U, al, hd, ad = P.T
    a, b, mw, xa, it, mt, rho = prm["a"], prm["b"], prm["m_w"], prm["x_alpha"], prm["i_alpha"], prm["m_t"], prm["rho"]
    cla, cma, clb, cmb, kh, ch, cal = prm["c_l_alpha"], prm["c_m_alpha"], prm["c_l_beta"], prm["c_m_beta"], prm["k_h"], prm["c_h"], prm["c_alpha"]
    d = mt * it - mw**2 * xa**2 * b**2
    k1, k3 = it * kh / d, -mw * xa * b * kh / d
    k2 = (it * rho * b * cla + mw * xa * b**3 * rho * cma) / d
    k4 = (-mw * xa * b**2 * rho * cla - mt * rho * b**2 * cma) / d
    g3 = (-it * rho * b * clb - mw * xa * b**3 * rho * cmb) / d
    g4 = (mw * xa * b**2 * rho * clb + mt * rho * b**2 * cmb) / d
    ka = np.polyval(prm["k_alpha"][::-1], al)
    c1 = (it * (ch + rho * U * b * cla) + mw * xa * rho * U * b**3 * cma) / d
    c2 = (it * rho * U * b**2 * cla * (0.5 - a) - mw * xa * b * cal + mw * xa * rho * U * b**4 * cma * (0.5 - a)) / d
    c3 = (-mw * xa * b * ch - mw * xa * rho * U * b**2 * cla - mt * rho * U * b**2 * cma) / d
    c4 = (mt * cal - mw * xa * rho * U * b**3 * cla * (0.5 - a) - mt * rho * U * b**3 * cma * (0.5 - a)) / d
    k = prm["sign_slope"]
    sig = lambda v: np.where(np.abs(v) < 1e-9, k / 2, np.tanh(0.5 * k * v) / np.where(v == 0, 1, v))
    sh, sa = sig(hd), sig(ad)
    out = np.zeros((len(U), 4, 5))
    out[:, 0, 2] = 1.0
    out[:, 1, 3] = 1.0
    out[:, 2, 0] = -k1
    out[:, 2, 1] = -(k2 * U**2 - mw * xa * b * ka / d)
    out[:, 2, 2] = -c1 - it * prm["friction_h"] * sh / d
    out[:, 2, 3] = -c2 + mw * xa * b * prm["friction_alpha"] * sa / d
    out[:, 2, 4] = g3 * U**2
    out[:, 3, 0] = -k3
    out[:, 3, 1] = -(k4 * U**2 + mt * ka / d)
    out[:, 3, 2] = -c3 + mw * xa * b * prm["friction_h"] * sh / d
    out[:, 3, 3] = -c4 - mt * prm["friction_alpha"] * sa / d
    out[:, 3, 4] = g4 * U**2
    return out


def full_tensor(m: int, prm: dict) -> np.ndarray:
    axes = [np.linspace(lo, hi, m) for lo, hi in OMEGA]
    grids = np.meshgrid(*axes, indexing="ij")
    P = np.stack([g.ravel() for g in grids], axis=1)
    return wing_ab(P, prm).reshape(m, m, m, m, 4, 5)


RANKS = [3, 2, 2, 2]


# ---------------------------------------------------------------- cases (each in a subprocess)
def case_hosvd(peer: str, m: int) -> dict:
    import tpkit

    prm = tpkit.models.wing_params()
    t0 = time.perf_counter()
    if peer == "numpy_full":
        T = full_tensor(m, prm)
        sv = []
        for n in range(4):
            unf = np.moveaxis(T, n, 0).reshape(m, -1)
            s = np.linalg.svd(unf, compute_uv=False)
            sv.append(s[: RANKS[n]].tolist())
        out = {"sv": sv}
    elif peer == "tensorly":
        import tensorly as tl
        from tensorly.decomposition import tucker

        T = full_tensor(m, prm).reshape(m, m, m, m, 20)
        core, factors = tucker(tl.tensor(T), rank=RANKS + [20], init="svd", n_iter_max=1)
        out = {"sv": None}
    else:
        tp = tpkit.transform(tpkit.models.aeroelastic_wing(), OMEGA, m, mask="model" if peer == "tpkit_mask" else "none", accuracy_points=0)
        out = {"sv": [s[: RANKS[n]].tolist() for n, s in enumerate(tp.singular_values)]}
    out["seconds"] = time.perf_counter() - t0
    return out


def tt_mode_singular_values(cores: list, n: int) -> np.ndarray:
    """Singular values of the mode-n unfolding of a TT tensor: orthogonalised around core n
    (left of it left-orthogonal, right of it right-orthogonal), the unfolding is core n's
    (I_n x r_(n-1) r_n) matrix times orthonormal factors, so its singular values are that matrix's."""
    import teneva

    G = teneva.orthogonalize(cores, n)[n]
    return np.linalg.svd(G.transpose(1, 0, 2).reshape(G.shape[1], -1), compute_uv=False)


def case_cross(peer: str, m: int) -> dict:
    """The wing as a black box (the numpy formulas as a vectorised callable, no mask): tpkit's
    Tucker cross against teneva's TT-cross (the entry of S(p) as a fifth dimension), each counted
    in distinct points where the model was evaluated, with the mode singular values against the
    full-grid ones (tpkit with the model's own mask, which equals the full stream)."""
    import tpkit

    prm = tpkit.models.wing_params()
    axes = [np.linspace(lo, hi, m) for lo, hi in OMEGA]
    ref = tpkit.transform(tpkit.models.aeroelastic_wing(), OMEGA, m, mask="model", accuracy_points=0)
    ref_sv = [np.asarray(s[: RANKS[n]]) for n, s in enumerate(ref.singular_values)]
    points: set = set()

    def black_box(P):
        points.update(map(tuple, np.round(P, 12)))
        return wing_ab(P, prm)

    t0 = time.perf_counter()
    if peer == "tpkit_cross":
        tp = tpkit.transform(black_box, OMEGA, m, vectorized=True, shape=(4, 5), mask="none", sampling="cross", accuracy_points=0)
        seconds = time.perf_counter() - t0
        sv = [np.asarray(s[: RANKS[n]]) for n, s in enumerate(tp.singular_values)]
        ranks, requests = tp.ranks, tp.report.cross.evaluations
    else:
        import teneva

        def f(I):
            P = np.stack([axes[k][I[:, k]] for k in range(4)], axis=1)
            return black_box(P).reshape(len(P), 20)[np.arange(len(P)), I[:, 4]]

        info: dict = {}
        Y = teneva.cross(f, teneva.rand([m] * 4 + [20], r=2, seed=1), e=1e-12, nswp=20, dr_max=2, info=info, cache={})
        Y = teneva.truncate(Y, 1e-12)
        seconds = time.perf_counter() - t0
        allsv = [tt_mode_singular_values(Y, n) for n in range(4)]
        ranks = [int(np.sum(s > 1e-11 * s[0])) for s in allsv]
        sv = [s[: RANKS[n]] for n, s in enumerate(allsv)]
        requests = int(info.get("m", 0))
    err = max(float(np.max(np.abs(a - b) / b)) for a, b in zip(sv, ref_sv))
    return {"seconds": seconds, "points": len(points) - 1, "requests": requests, "ranks": list(ranks), "sv_rel_err": err,
            "grid_points": float(m) ** 4}


def design(m: int = 22):
    import tpkit

    tp = tpkit.transform(tpkit.models.aeroelastic_wing(), OMEGA, m).hull("cno")
    A, B, C = tpkit.vertex_systems(tp, 4, 1, C=np.eye(2, 4))
    return tp, A, B, C


def case_lmi(peer: str, m: int) -> dict:
    import tpkit

    tp, A, B, C = design(m)
    alpha, phi = 1.5, float(np.hypot(0.01, 0.1))
    if peer == "tpkit":
        t0 = time.perf_counter()
        s = tpkit.state_feedback(A, B, alpha, objective="min_input", initial_state_bound=phi)
        total = time.perf_counter() - t0
        return {"seconds": total, "solve_seconds": s.controller.solve_time, "objective": s.input_bound**2, "status": str(s.status)}
    import cvxpy as cp

    R, n, mm = B.shape
    t0 = time.perf_counter()
    X = cp.Variable((n, n), symmetric=True)
    M = [cp.Variable((mm, n)) for _ in range(R)]
    t = cp.Variable()
    I = np.eye(n)
    sym = lambda E: (E + E.T) / 2
    G = [A[r] @ X + X @ A[r].T + 2 * alpha * X for r in range(R)]
    cons = [X - phi**2 * I >> 0]
    for r in range(R):
        cons.append(-sym(G[r] - B[r] @ M[r] - M[r].T @ B[r].T) - 1e-6 * I >> 0)
        cons.append(cp.bmat([[X, M[r].T], [M[r], t * np.eye(mm)]]) >> 0)
        for q in range(r + 1, R):
            cons.append(-sym(G[r] + G[q] - B[r] @ M[q] - M[q].T @ B[r].T - B[q] @ M[r] - M[r].T @ B[q].T) >> 0)
    prob = cp.Problem(cp.Minimize(t), cons)
    prob.solve(solver="CLARABEL" if peer == "cvxpy_clarabel" else "SCS")
    total = time.perf_counter() - t0
    return {"seconds": total, "solve_seconds": prob.solver_stats.solve_time, "objective": float(t.value), "status": prob.status}


def case_decay(peer: str, m: int) -> dict:
    """The largest state-feedback decay rate of the wing's CNO vertex systems on [0, 8] to 1e-3 1/s:
    tpkit's certified-rate search (``tpkit``) or its bisection on the verified design
    (``tpkit_bisection``), against bisection on the same LMIs in cvxpy + Clarabel with the rate as a
    parameter (compiled once; what a cvxpy user would write)."""
    import tpkit

    tp, A, B, C = design(m)
    tol, top = 1e-3, 8.0
    if peer in ("tpkit", "tpkit_bisection"):
        t0 = time.perf_counter()
        r = tpkit.max_decay_rate(A, B, tol=tol, max_rate=top, method="margin" if peer == "tpkit" else "bisection")
        return {"seconds": time.perf_counter() - t0, "rate": r.rate, "solves": r.solves, "status": str(r.outcome)}
    import cvxpy as cp

    R, n, mm = B.shape
    t0 = time.perf_counter()
    alpha = cp.Parameter(nonneg=True)
    X = cp.Variable((n, n), symmetric=True)
    M = [cp.Variable((mm, n)) for _ in range(R)]
    I = np.eye(n)
    sym = lambda E: (E + E.T) / 2
    G = [A[r] @ X + X @ A[r].T + 2 * alpha * X for r in range(R)]
    cons = [X - I >> 0]
    for r in range(R):
        cons.append(-sym(G[r] - B[r] @ M[r] - M[r].T @ B[r].T) - 1e-6 * I >> 0)
        for q in range(r + 1, R):
            cons.append(-sym(G[r] + G[q] - B[r] @ M[q] - M[q].T @ B[r].T - B[q] @ M[r] - M[r].T @ B[q].T) >> 0)
    prob = cp.Problem(cp.Minimize(0), cons)
    lo, hi, solves = 0.0, top, 0
    while hi - lo > tol:
        alpha.value = 0.5 * (lo + hi)
        try:
            prob.solve(solver="CLARABEL")
            feasible = prob.status in ("optimal", "optimal_inaccurate")
        except cp.error.SolverError:
            feasible = False
        solves += 1
        lo, hi = (alpha.value, hi) if feasible else (lo, alpha.value)
    return {"seconds": time.perf_counter() - t0, "rate": lo, "solves": solves, "status": "bisection"}


def case_sim(peer: str, m: int, t_final: float) -> dict:
    import tpkit

    tp, A, B, C = design(m)
    s = tpkit.output_feedback(A, B, C, 1.5, 4.5, initial_state_bound=float(np.hypot(0.01, 0.1)))
    x0 = np.array([0.01, 0.1, 0, 0, 0, 0, 0, 0])
    if peer == "tpkit":
        t0 = time.perf_counter()
        r = tpkit.simulate_wing(tp, s, t_final=t_final, dt=1e-4, record_every=100000000)
        return {"seconds": time.perf_counter() - t0, "final": r.states[-1].tolist()}
    prm = tpkit.models.wing_params()
    F, K, V = s.controller_gains, s.observer_gains, tp.vertices
    axes = [tp.grid_points(n) for n in range(4)]
    W = [tp.weights(n) for n in range(4)]

    def weights(p):
        ws = []
        for n in range(4):
            x = np.clip(p[n], axes[n][0], axes[n][-1])
            ws.append(np.array([np.interp(x, axes[n], W[n][:, j]) for j in range(W[n].shape[1])]))
        return np.einsum("a,b,c,d->abcd", *ws).ravel()

    from wing_reference import wing_rhs  # py/tests/wing_reference.py, shared with the pytest suite

    def f(t, z):
        x, xh = z[:4], z[4:]
        w = weights([20.0, x[1], x[2], x[3]])
        Fp, Kp, Sp = np.tensordot(w, F, 1), np.tensordot(w, K, 1), np.tensordot(w, V, 1)
        u = -(Fp @ xh)[0]
        return np.concatenate([wing_rhs(x, u, 20.0, prm), Sp[:, :4] @ xh + Sp[:, 4] * u + Kp @ (x[:2] - xh[:2])])

    t0 = time.perf_counter()
    if peer == "solve_ivp":
        from scipy.integrate import solve_ivp

        r = solve_ivp(f, (0, t_final), x0, rtol=1e-9, atol=1e-12)
        final = r.y[:4, -1]
    else:
        dt, z = 1e-4, x0.copy()
        for k in range(int(round(t_final / dt))):
            t = k * dt
            k1 = f(t, z)
            k2 = f(t + dt / 2, z + dt / 2 * k1)
            k3 = f(t + dt / 2, z + dt / 2 * k2)
            k4 = f(t + dt, z + dt * k3)
            z = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        final = z[:4]
    return {"seconds": time.perf_counter() - t0, "final": list(map(float, final))}


def run_case(args: list[str]) -> dict:
    out = subprocess.run([sys.executable, __file__, "--case", *args], capture_output=True, text=True)
    if out.returncode != 0:
        return {"error": out.stderr.strip().splitlines()[-1] if out.stderr else "failed"}
    return json.loads(out.stdout.strip().splitlines()[-1])


def median_case(args: list[str], repeat: int) -> dict:
    runs = [run_case(args) for _ in range(repeat)]
    ok = [r for r in runs if "error" not in r]
    if not ok:
        return runs[0]
    best = dict(ok[0])
    best["seconds"] = statistics.median(r["seconds"] for r in ok)
    best["peak_mb"] = max(r["peak_mb"] for r in ok)
    return best


def available(mod: str) -> bool:
    try:
        __import__(mod)
        return True
    except ImportError:
        return False


def vertex_rows(stage: str, peers: list[str], grid: int, repeat: int, note) -> dict:
    """Runs one case on the wing's 24 vertex systems for every peer and prints its rows (ratios
    against ``tpkit``); ``note`` gives a row's closing text from its result."""
    row = {p: median_case([stage, p, str(grid)], repeat) for p in peers}
    for p in peers:
        r = row[p]
        ratio = row["tpkit"]["seconds"] / r["seconds"] if p != "tpkit" and "seconds" in r else None
        print(f"{stage:<8} {'24 v':>6} {p:<16} {r.get('seconds', float('nan')):>10.4f} {r.get('peak_mb', float('nan')):>9.1f} "
              f"{'' if ratio is None else f'{ratio:>11.4f}'}  {note(r)}")
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--smoke", action="store_true", help="tiny sizes (seconds)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--case", nargs="+", help=argparse.SUPPRESS)
    ap.add_argument("--json", help="also write the results to this file")
    a = ap.parse_args()
    if a.case:
        kind, peer, size = a.case[0], a.case[1], int(a.case[2])
        sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[1] / "py" / "tests"))
        res = {"hosvd": lambda: case_hosvd(peer, size), "lmi": lambda: case_lmi(peer, size), "cross": lambda: case_cross(peer, size),
               "sim": lambda: case_sim(peer, 22, float(a.case[3])), "decay": lambda: case_decay(peer, size)}[kind]()
        res["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(json.dumps(res))
        return 0
    repeat = 1 if a.smoke else a.repeat
    results = {"hosvd": {}, "lmi": {}, "decay": {}, "sim": {}, "cross": {}}
    sizes = [8] if a.smoke else [10, 20, 30, 40]
    print(f"{'stage':<8} {'size':>6} {'peer':<16} {'median s':>10} {'peak MB':>9} {'tpkit/peer':>11}  note")
    for m in sizes + ([] if a.smoke else [102]):
        peers = ["tpkit_mask", "tpkit_stream"] if m == 102 else ["tpkit_mask", "tpkit_stream", "numpy_full"] + (["tensorly"] if available("tensorly") else [])
        row = {p: median_case(["hosvd", p, str(m)], repeat) for p in peers}
        results["hosvd"][m] = row
        for p in peers:
            r = row[p]
            ratio = row["tpkit_mask"]["seconds"] / r["seconds"] if "seconds" in r and p not in ("tpkit_mask",) else None
            note = r.get("error", "")
            if p == "numpy_full" and "sv" in r and "sv" in row["tpkit_mask"]:
                diff = max(abs(x - y) / y for s1, s2 in zip(r["sv"], row["tpkit_mask"]["sv"]) for x, y in zip(s1, s2))
                note = f"σ rel. diff {diff:.1e}"
            print(f"{'hosvd':<8} {m:>5}⁴ {p:<16} {r.get('seconds', float('nan')):>10.4f} {r.get('peak_mb', float('nan')):>9.1f} {'' if ratio is None else f'{ratio:>11.4f}'}  {note}")
    m = 12 if a.smoke else 102
    cross_peers = ["tpkit_cross"] + (["teneva"] if available("teneva") else [])
    row = {p: median_case(["cross", p, str(m)], repeat) for p in cross_peers}
    results["cross"] = row
    for p in cross_peers:
        r = row[p]
        ratio = row["tpkit_cross"]["seconds"] / r["seconds"] if p != "tpkit_cross" and "seconds" in r else None
        note = r.get("error") or (f"{r['points']} model points of {r['grid_points']:.3g} ({r['requests']} requests), ranks {r['ranks']}, "
                                  f"σ rel. err {r['sv_rel_err']:.1e}")
        print(f"{'cross':<8} {m:>5}⁴ {p:<16} {r.get('seconds', float('nan')):>10.4f} {r.get('peak_mb', float('nan')):>9.1f} {'' if ratio is None else f'{ratio:>11.4f}'}  {note}")
    grid = 8 if a.smoke else 22
    lmi_peers = ["tpkit"] + (["cvxpy_clarabel"] + ([] if a.smoke else ["cvxpy_scs"]) if available("cvxpy") else [])
    results["lmi"] = vertex_rows("lmi", lmi_peers, grid, repeat, lambda r: (
        f"solve {r.get('solve_seconds', float('nan')):.4f} s, objective μ² = {r.get('objective', float('nan')):.8g} "
        f"({r.get('status', r.get('error'))})"))
    decay_peers = ["tpkit"] + ([] if a.smoke else ["tpkit_bisection"]) + (["cvxpy_clarabel"] if available("cvxpy") else [])
    results["decay"] = vertex_rows("decay", decay_peers, grid, repeat, lambda r: (
        f"rate {r.get('rate') or float('nan'):.5f} 1/s in {r.get('solves', '?')} solves ({r.get('status', r.get('error'))})"))
    t_final = 0.2 if a.smoke else 5.0
    missing = [m for m in ("tensorly", "cvxpy", "scipy", "teneva") if not available(m)]
    if missing:
        print(f"(peers not installed, skipped: {', '.join(missing)})")
    sim_peers = ["tpkit", "numpy_rk4"] + (["solve_ivp"] if available("scipy") else [])
    if a.smoke:
        sim_peers = ["tpkit"] + (["solve_ivp"] if available("scipy") else [])
    row = {p: median_case(["sim", p, "22", str(t_final)], 1 if p != "tpkit" else repeat) for p in sim_peers}
    results["sim"] = row
    for p in sim_peers:
        r = row[p]
        ratio = row["tpkit"]["seconds"] / r["seconds"] if p != "tpkit" and "seconds" in r else None
        diff = np.max(np.abs(np.array(r["final"]) - np.array(row["tpkit"]["final"]))) if "final" in r else float("nan")
        print(f"{'sim':<8} {t_final:>5}s {p:<16} {r.get('seconds', float('nan')):>10.4f} {r.get('peak_mb', float('nan')):>9.1f} {'' if ratio is None else f'{ratio:>11.4f}'}  final-state diff {diff:.2e}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(results, fh, indent=2)
    # A peer that is not installed was skipped above (and said so by its absence from the table);
    # a case that ran and failed fails the run, so that the comparison cannot rot unnoticed.
    failed = [f"{stage} {key} {peer}: {r['error']}" for stage, rows in results.items()
              for key, row in (rows.items() if stage == "hosvd" else [("", rows)]) for peer, r in row.items() if "error" in r]
    if failed:
        print("\nfailed cases:\n  " + "\n  ".join(failed), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
