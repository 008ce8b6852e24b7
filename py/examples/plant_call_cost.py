"""What a Python plant costs in tpkit.simulate: one scalar loop, 10^4 RK4 steps, with the plant
as a Python callable f(t, x, u) and as the model's own qLPV form (whose S(p) is here a Python
callable too). Both are dominated by the Python calls (four per step).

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
