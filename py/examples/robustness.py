"""What the robustness work guarantees, shown on the cases that used to fail.

Run: ``python py/examples/robustness.py`` (after installing the wheel). Prints, for each case, what
tpkit does now; the numbers quoted in the issue's closing note come from this script.
"""
import os
import signal
import threading
import time
import warnings

import numpy as np

import tpkit


def ctrl_c_latency(run, after=0.5):
    """Seconds from a SIGINT (sent `after` s into `run`) to the KeyboardInterrupt."""
    threading.Timer(after, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
    t0 = time.perf_counter()
    try:
        run()
    except KeyboardInterrupt:
        return time.perf_counter() - t0 - after
    return float("nan")


def main():
    wing = tpkit.models.aeroelastic_wing()
    omega = [(14, 25), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]
    rng = np.random.default_rng(5)
    A, B = rng.normal(size=(60, 6, 6)), rng.normal(size=(60, 6, 2))
    tp = tpkit.transform(wing, omega, 14)
    cno = tpkit.hull(tp, "cno")
    Av, Bv, Cv = tpkit.vertex_systems(cno, 4, 1, C=np.eye(2, 4))
    design = tpkit.output_feedback(Av, Bv, Cv, 1.0, 3.0, initial_state_bound=0.1005)
    cases = {
        "wing transform, 102^4 streamed (~30 s)": lambda: tpkit.transform(wing, omega, 102, mask="none"),
        "Python callable transform, 2000^2": lambda: tpkit.transform(lambda p: [[p[0] * p[1] + 1]], [(0, 1)] * 2, 2000,
                                                                     mask="none", shape=(1, 1)),
        "LMI, 60 vertices with all pairs": lambda: tpkit.state_feedback(A, B, 0.1),
        "simulation, 2e7 RK4 steps": lambda: tpkit.simulate_wing(cno, design, t_final=2000.0, record_every=100000),
    }
    print("item 2 - Ctrl-C latency (signal to KeyboardInterrupt):")
    for name, run in cases.items():
        print(f"  {name:42s} {ctrl_c_latency(run):.3f} s")
    try:
        tpkit.transform(lambda p: [[p[0]]], [(0, 1)] * 10, 50, mask="none", shape=(1, 1))
    except tpkit.InvalidInputError as e:
        print("item 2 - 50^10 grid:", e)

    f = lambda p: [[max(0.0, p[0] - 0.9) * p[1], 1.0]]
    m = tpkit.transform(f, [(0, 1), (-1, 1)], 41)
    print(f"item 3 - max(0, p0 - 0.9)*p1: evaluate([1, 1]) = {m.evaluate([1, 1])[0, 0]:.15f} (model 0.1), "
          f"mask {m.report.mask}, widened {m.report.mask_widened}")

    def g(p):
        x, y = p
        return np.array([[1 + x * np.exp(y), np.sin(x) * y * y], [x * y, 2.0]])

    base = tpkit.transform(g, [(-1, 1), (-1, 1)], 21)
    for s in (1e-300, 1e-200, 1e160, 1e300):
        t = tpkit.transform(lambda p, s=s: g(p) * s, [(-1, 1), (-1, 1)], 21)
        rel = max(np.max(np.abs(np.asarray(a) / s - b) / b[0]) for a, b in zip(t.singular_values, base.singular_values))
        err = np.abs(t.evaluate([0.3, -0.7]) / s - g([0.3, -0.7])).max()
        print(f"item 4 - S(p)*{s:.0e}: ranks {t.ranks}, max |sigma/s - sigma_1| / sigma_1 = {rel:.1e}, |S_TP/s - S| = {err:.1e}")
    U = np.asarray(base.weights(1))
    for kind, s in (("cno", 1e-200), ("sn", 1e150), ("box", 1e300)):
        W, T, _ = tpkit.hull_weights(U * s, kind)
        print(f"item 4 - hull_weights(U*{s:.0e}, {kind}): max |sum w - 1| = {np.abs(W.sum(1) - 1).max():.1e}, "
              f"max |WT - U|/max|U| = {np.abs(W @ T - U * s).max() / np.abs(U * s).max():.1e}")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        t32 = tpkit.transform(lambda p: g(p).astype(np.float32), [(-1, 1), (-1, 1)], 31)
    print(f"item 8 - float32 returns: ranks {t32.ranks} (float64: {tpkit.transform(g, [(-1, 1), (-1, 1)], 31).ranks}); "
          f"warning: {w[0].category.__name__ if w else None}")
    try:
        tpkit.transform(lambda p: g(p).astype(complex), [(-1, 1), (-1, 1)], 31)
    except tpkit.InvalidInputError as e:
        print("item 8 - complex returns:", e)

    # Noticed (for the hull issue): only SN's W is a function of U's geometry alone; the others
    # start from the frame's singular basis, which rotates with round-off for orthonormal weights.
    import itertools
    for kind in ("snnn", "irno", "box", "cno", "mvs"):
        W1 = np.asarray(tpkit.hull_weights(U, kind)[0])
        W2 = np.asarray(tpkit.hull_weights(U * 0.7, kind)[0])
        best = min(np.abs(W1 - W2[:, list(q)]).max() for q in itertools.permutations(range(W1.shape[1])))
        print(f"noticed - hull_weights(U*0.7, {kind}) vs (U, {kind}): max |dW| = {best:.3f} (best column permutation)")


if __name__ == "__main__":
    main()
