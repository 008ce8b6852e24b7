"""Integral action: the extended systems' structure, exact tracking of a scalar plant, and the
wing's pitch-tracking example."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tpkit


def test_the_extended_model_is_the_extended_vertex_systems():
    tp = tpkit.transform(lambda p: [[-1 + 0.5 * p[0], 1.0]], [(-1, 1)], 11).hull("cno")
    aug = tpkit.with_integrators(tp, 1, [[1.0]])
    A, B, C = tpkit.vertex_systems(tp, 1, 1, C=[[1.0]])
    Aa, Ba, Ca = tpkit.vertex_systems(aug, 2, 1, C=np.eye(2))
    Ax, Bx, Cx = tpkit.integral_action(A, B, C, [[1.0]])
    np.testing.assert_allclose(Aa, Ax, atol=1e-12)
    np.testing.assert_allclose(Ba, Bx, atol=1e-12)
    np.testing.assert_allclose(Ca, Cx)
    with pytest.raises(tpkit.ShapeError):
        tpkit.with_integrators(tpkit.transform(lambda p: [[-1 + 0.5 * p[0], 1.0]], [(-1, 1)], 11), 1, [[1.0]])
    with pytest.raises(tpkit.ShapeError):
        tpkit.integral_action(A, B, C, [[1.0, 0.0]])


def test_a_scalar_plant_tracks_its_set_point_exactly():
    tp = tpkit.transform(lambda p: [[-1 + 0.5 * p[0], 1.0]], [(-1, 1)], 21).hull("cno")
    aug = tpkit.with_integrators(tp, 1, [[1.0]])
    A, B, C = tpkit.vertex_systems(aug, 2, 1, C=np.eye(2))
    d = tpkit.output_feedback(A, B, C, 1.0, 3.0, model=aug)
    assert d.success
    r = 0.3

    def plant(t, x, u):
        return np.r_[(-1 + 0.5 * x[0]) * x[0] + u[0], r - x[0]]

    out = tpkit.simulate(plant, aug, d, x0=[0.0, 0.0], t_final=20.0, dt=1e-3, schedule_states=[0], C=np.eye(2))
    assert out.success and abs(out.states[-1, 0] - r) < 1e-6, out.states[-1]
    Fx, Fi = tpkit.split_integral_gains(d.controller_gains, 1)
    assert Fx.shape == Fi.shape == (2, 1, 1)


def test_the_pitch_tracking_example_runs(tmp_path):
    script = Path(__file__).resolve().parents[1] / "examples" / "pitch_tracking.py"
    out = subprocess.run([sys.executable, str(script), "--grid", "14", "--t-final", "3"], capture_output=True, text=True,
                         timeout=600, cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    line = next(ln for ln in out.stdout.splitlines() if ln.startswith("completed"))
    err = float(line.split("final pitch error ")[1].split(" ")[0])
    assert err < 5e-3, line
