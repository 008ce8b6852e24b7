import numpy as np
import pytest

import tpkit
from wing_reference import wing_rhs


def test_closed_loop_matches_solve_ivp(wing_cno, wing_design):
    scipy = pytest.importorskip("scipy.integrate")
    A, B, C, s = wing_design
    F, K = s.controller_gains, s.observer_gains
    P = tpkit.models.wing_params()
    U = 20.0
    V = wing_cno.vertices  # (R, 4, 5): [A B] per vertex

    def f(t, z):
        x, xh = z[:4], z[4:]
        w = np.asarray(wing_cno.vertex_weights([U, x[1], x[2], x[3]], clamp=True))
        Fp, Kp, Sp = np.tensordot(w, F, 1), np.tensordot(w, K, 1), np.tensordot(w, V, 1)
        u = -(Fp @ xh)[0]
        y, yh = x[:2], xh[:2]
        dxh = Sp[:, :4] @ xh + Sp[:, 4] * u + Kp @ (y - yh)
        return np.concatenate([wing_rhs(x, u, U, P), dxh])

    T = 0.5
    ref = scipy.solve_ivp(f, (0, T), np.array([0.01, 0.1, 0, 0, 0, 0, 0, 0]), method="RK45", rtol=1e-10, atol=1e-12, dense_output=True)
    assert ref.success
    r = tpkit.simulate_wing(wing_cno, s, t_final=T, dt=1e-5, record_every=100)
    assert r.success
    want = ref.sol(r.time).T[:, :4]
    err = np.abs(r.states - want).max(axis=0)
    scale = np.abs(want).max(axis=0)
    assert np.all(err <= 1e-5 * scale + 1e-9), (err, scale)


def test_metrics_and_divergence_status(wing_cno, wing_design):
    A, B, C, s = wing_design
    r = tpkit.simulate_wing(wing_cno, s, t_final=3.0)
    m = tpkit.response_metrics(r)
    assert m["success"] and m["pitch"].settling_time < 2.0
    # A destabilising "controller" (the negated gains) diverges: a status, with the trajectory kept.
    bad = s.with_gains(controller=-50 * s.controller_gains)
    d = tpkit.simulate_wing(wing_cno, bad, t_final=3.0)
    assert not d.success and d.status is tpkit.SimStatus.DIVERGED and d.stopped_at > 0 and len(d.time) > 1
    assert d.reason and "divergence" in d.reason
    with pytest.raises(tpkit.SimulationError):
        d.ensure_completed()
