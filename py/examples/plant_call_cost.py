"""What a Python plant costs in tpkit.simulate: one scalar loop, 10^4 RK4 steps, with the plant
as a Python callable f(t, x, u) and as the model's own qLPV form (whose S(p) is here a Python
callable too). Both are dominated by the Python calls (four per step). Then a batch of 200 runs
from simulate_batch with the plant point-wise (200 calls per RK4 stage under one GIL acquisition) and vectorised
(f(t, X, U), one call per stage for all 200 runs).

    python py/examples/plant_call_cost.py
"""
import time

import tpkit

tp = tpkit.transform(lambda p: [[-1 + 0.5 * p[0], 1.0]], [(-1, 1)], 21).hull("cno")
design = tpkit.output_feedback(*tpkit.vertex_systems(tp, 1, 1, C=[[1.0]]), 1.0, 3.0, model=tp)


def plant(t, x, u):
    return (-1 + 0.5 * x) * x + u


for p, name in ((plant, "Python callable f(t, x, u)"), ("qlpv", "plant='qlpv' (S(p) a Python callable)")):
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        tpkit.simulate(p, tp, design, x0=[0.8], t_final=10.0, dt=1e-3)
        best = min(best, time.perf_counter() - t0)
    print(f"{name}: 10000 RK4 steps, 40000 plant calls, {best * 1e3:.1f} ms: {best / 40000 * 1e6:.1f} us per call")


import numpy as np  # noqa: E402


def vplant(t, X, U):
    return (-1 + 0.5 * X) * X + U


x0s = np.linspace(-0.9, 0.9, 200)[:, None]
times = {}
for p, vec, name in ((plant, False, "point-wise f(t, x, u)"), (vplant, True, "vectorised f(t, X, U)")):
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        b = tpkit.simulate_batch(p, tp, design, x0s, t_final=0.25, dt=1e-3, vectorized=vec)
        best = min(best, time.perf_counter() - t0)
    assert b.success.all()
    times[vec] = best
    print(f"batch of 200 runs x 250 RK4 steps, plant {name}: {best * 1e3:.0f} ms")
print(f"vectorised / point-wise: {times[True] / times[False]:.3f} ({times[False] / times[True]:.0f}x faster)")
