"""Certified against observed stability of a wing design over h(0) x alpha(0), from Python.

    python py/examples/stability_region.py [--points 15] [--grid 22]

Designs an output-feedback controller on the wing's CNO model (Theorem 1 at the largest verified
decay rate), maps the slice h(0) in [-0.05, 0.05] m x alpha(0) in [-1.2, 1.2] rad with the
nonlinear wing as the plant, prints the counts and writes out/wing/region_py.png.
"""
import argparse
from pathlib import Path

import numpy as np

import tpkit

ap = argparse.ArgumentParser()
ap.add_argument("--points", type=int, default=15)
ap.add_argument("--grid", type=int, default=22)
args = ap.parse_args()

omega = [(14, 25), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]
cno = tpkit.transform(tpkit.models.aeroelastic_wing(), omega, args.grid).hull("cno")
A, B, C = tpkit.vertex_systems(cno, 4, 1, C=np.eye(2, 4))
best = tpkit.max_decay_rate(A, B, C, design="output_feedback", objective="min_input",
                            initial_state_bound=float(np.hypot(0.01, 0.1)), tol=1e-2)
design = best.design
print(f"design: largest verified decay rate {best.rate:.3f} 1/s")
region = tpkit.stability_region(tpkit.wing_plant(20.0, model=cno), cno, design, states=(0, 1),
                                ranges=((-0.05, 0.05), (-1.2, 1.2)), points=args.points, t_final=5.0, dt=1e-4,
                                schedule_states=(1, 2, 3), fixed_params={0: 20.0})
print(f"certificate {region.certificate.value}: {region.counts}")
out = Path("out/wing")
out.mkdir(parents=True, exist_ok=True)
try:
    import matplotlib

    matplotlib.use("Agg")
    region.plot(labels=("h(0) [m]", "alpha(0) [rad]")).savefig(out / "region_py.png", dpi=120)
    print(f"wrote {out / 'region_py.png'}")
except ImportError:
    print("matplotlib is not installed: no figure")
