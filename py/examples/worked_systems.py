"""The worked systems beyond the wing from Python (the twin of `cargo run --example worked_systems`):
the inverted pendulum on a cart (Tanaka & Wang 2001) and the TORA benchmark, each transformed,
hulled (CNO), designed at the largest verified output-feedback decay rate (capped at 5 1/s) and
simulated as a nonlinear Python plant.

    python py/examples/worked_systems.py [grid points per axis] [output directory]
    python py/examples/worked_systems.py --wide-tora   # why the TORA's Omega is [-0.5, 0.5] x [-1, 1]
"""
import sys
from pathlib import Path

import numpy as np

import tpkit

G, M, MC, L = 9.8, 2.0, 8.0, 0.5
A_ = 1.0 / (M + MC)
EPS = 0.1


def pend_den(th):
    return 4 * L / 3 - A_ * M * L * np.cos(th) ** 2


def pendulum_qlpv(p):
    th, w = p
    d = pend_den(th)
    return [[0.0, 1.0, 0.0], [G * np.sinc(th / np.pi) / d, -A_ * M * L * w * np.sin(2 * th) / (2 * d), -A_ * np.cos(th) / d]]


def pendulum_plant(t, x, u):
    th, w = x
    return [w, (G * np.sin(th) - A_ * M * L * w * w * np.sin(2 * th) / 2 - A_ * np.cos(th) * u[0]) / pend_den(th)]


def tora_qlpv(p):
    x3, x4 = p
    d = 1 - EPS**2 * np.cos(x3) ** 2
    c3, s3 = np.cos(x3), np.sin(x3)
    return [[0, 1, 0, 0, 0], [-1 / d, 0, 0, EPS * x4 * s3 / d, -EPS * c3 / d], [0, 0, 0, 1, 0],
            [EPS * c3 / d, 0, 0, -EPS**2 * c3 * x4 * s3 / d, 1 / d]]


def tora_plant(t, x, u):
    x1, x2, x3, x4 = x
    d = 1 - EPS**2 * np.cos(x3) ** 2
    return [x2, (-x1 + EPS * x4 * x4 * np.sin(x3) - EPS * np.cos(x3) * u[0]) / d, x4,
            (EPS * np.cos(x3) * (x1 - EPS * x4 * x4 * np.sin(x3)) + u[0]) / d]


SYSTEMS = {
    # name: (qLPV, Omega, n, C, schedule states, plant, x0)
    "pendulum": (pendulum_qlpv, [(-np.pi / 3, np.pi / 3), (-6, 6)], 2, [[1.0, 0.0]], [0, 1], pendulum_plant, [0.6, 0.0]),
    "tora": (tora_qlpv, [(-0.5, 0.5), (-1.0, 1.0)], 4, [[1, 0, 0, 0], [0, 0, 1, 0]], [2, 3], tora_plant, [0.05, 0, 0, 0]),
}


def run(name, grid, out):
    qlpv, omega, n, C, states, plant, x0 = SYSTEMS[name]
    tp = tpkit.transform(qlpv, omega, grid, accuracy_points=0)
    cno = tp.hull("cno")
    A, B, Cs = tpkit.vertex_systems(cno, n, 1, C=C)
    best = tpkit.max_decay_rate(A, B, Cs, design="output_feedback", objective="min_input",
                                initial_state_bound=float(np.linalg.norm(x0)), tol=1e-2, max_rate=5.0, model=cno)
    if not best.success:
        print(f"{name}: no verified design ({best.message})")
        return 1
    r = tpkit.simulate(plant, cno, best.design, x0=x0, t_final=10.0, dt=1e-3, schedule_states=states)
    print(f"{name}: ranks {tp.ranks}, {cno.vertex_count} vertices, CNO min column max "
          f"{[round(float(d.column_max.min()), 4) for d in cno.hull_report]}, decay rate {best.rate:.4f} 1/s, "
          f"{r.message}, |x(T)| = {np.linalg.norm(r.states[-1]):.3e}, max |u| = {np.abs(r.inputs).max():.4g}, "
          f"time outside Omega {r.time_outside_domain:.3g} s")
    try:
        import matplotlib

        matplotlib.use("Agg")
        fig = r.plot(title=f"{name}: closed loop of the nonlinear plant")
        Path(out).mkdir(parents=True, exist_ok=True)
        fig.savefig(Path(out) / f"{name}_response.png")
    except ImportError:
        pass
    return 0 if r.success else 1


def wide_tora(grid=21):
    """The largest state-feedback decay rate of the TORA's CNO model on a wider and on the used Omega."""
    for omega in ([(-np.pi / 3, np.pi / 3), (-1.0, 1.0)], [(-0.5, 0.5), (-0.5, 0.5)], [(-0.5, 0.5), (-1.0, 1.0)]):
        cno = tpkit.transform(tora_qlpv, omega, grid, accuracy_points=0).hull("cno")
        A, B, C = tpkit.vertex_systems(cno, 4, 1, C=[[1, 0, 0, 0], [0, 0, 1, 0]])
        r = tpkit.max_decay_rate(A, B, C, design="state_feedback", max_rate=5.0)
        print(f"TORA on Omega = {[(round(a, 4), round(b, 4)) for a, b in omega]}: {r.outcome.value}, rate {r.rate}")
    return 0


if __name__ == "__main__":
    if "--wide-tora" in sys.argv:
        sys.exit(wide_tora())
    grid = int(sys.argv[1]) if len(sys.argv) > 1 else 41
    out = sys.argv[2] if len(sys.argv) > 2 else "out/worked_systems"
    sys.exit(max(run(name, grid, out) for name in SYSTEMS))
