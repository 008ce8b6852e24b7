"""The wing tracking a pitch command with integral action (tpkit.integral).

    python py/examples/pitch_tracking.py [--grid 22] [--alpha-ref 0.05] [--t-final 8]

The CNO model gets an integrator of the pitch, xi' = alpha_ref - alpha (tpkit.with_integrators);
Theorem 1 is solved on the extended vertex systems at the largest verified decay rate (h, alpha
and xi measured); the nonlinear wing, extended with the same integrator, is simulated from rest
for a step of the pitch command. Prints the final pitch error and the settling time, and writes
out/wing/pitch_tracking.png when matplotlib is installed.

On the defaults the pitch enters the 2 % band of a 0.05 rad command in about 0.8 s; a residual
oscillation of about 1 mrad remains, and the observer's estimate of the integrator is biased (its
model has xi' = -alpha without the command; the integrator still forces alpha = alpha_ref at any
equilibrium). A controller that uses its own xi instead of the estimate would remove the bias; the
generic loop estimates every state of the model it is given.
"""
import argparse
from pathlib import Path

import numpy as np

import tpkit

ap = argparse.ArgumentParser()
ap.add_argument("--grid", type=int, default=22)
ap.add_argument("--alpha-ref", type=float, default=0.05)
ap.add_argument("--t-final", type=float, default=8.0)
args = ap.parse_args()

omega = [(14, 25), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]
cno = tpkit.transform(tpkit.models.aeroelastic_wing(), omega, args.grid).hull("cno")
pitch = [[0.0, 1.0, 0.0, 0.0]]
aug = tpkit.with_integrators(cno, 4, pitch)
C = np.array([[1.0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0], [0, 0, 0, 0, 1.0]])  # h, alpha and the integrator
A, B, Cs = tpkit.vertex_systems(aug, 5, 1, C=C)
best = tpkit.max_decay_rate(A, B, Cs, design="output_feedback", objective="min_input", initial_state_bound=args.alpha_ref,
                            tol=1e-2, max_rate=20.0)
design = best.design
print(f"extended design: largest verified decay rate {best.rate:.3f} 1/s ({design.status.value})")
Fx, Fi = tpkit.split_integral_gains(design.controller_gains, 4)
print(f"integral gains F_i over the vertices: [{Fi.min():.3f}, {Fi.max():.3f}]")

wing = tpkit.wing_plant(20.0, model=cno)


def plant(t, x, u):
    """The nonlinear wing and the integrator of the pitch error."""
    return np.r_[wing.rhs(t, x[:4], u), args.alpha_ref - x[1]]


r = tpkit.simulate(plant, aug, design, x0=np.zeros(5), t_final=args.t_final, dt=5e-4, schedule_states=(1, 2, 3),
                   fixed_params={0: 20.0}, C=C)
err = r.states[:, 1] - args.alpha_ref
m = tpkit.signal_metrics(r.time, err, settling_band=0.02)
print(f"{r.message}; final pitch error {abs(err[-1]):.2e} rad; settles (2 %) in {m.settling_time} s; "
      f"peak |u| {np.abs(r.inputs).max():.3f}")
try:
    import matplotlib

    matplotlib.use("Agg")
    out = Path("out/wing")
    out.mkdir(parents=True, exist_ok=True)
    fig = r.plot()
    fig.axes[1].axhline(args.alpha_ref, ls="--", color="k", lw=1)
    fig.savefig(out / "pitch_tracking.png", dpi=110)
    print(f"wrote {out / 'pitch_tracking.png'}")
except ImportError:
    print("matplotlib is not installed: no figure")
