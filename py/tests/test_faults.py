"""Fault injection: inputs that used to abort the interpreter, panic or answer silently wrong
now raise a tpkit error or give the right answer (items are those of the robustness issue)."""
import numpy as np
import pytest

import tpkit


@pytest.fixture(scope="module")
def wing14():
    tp = tpkit.transform(tpkit.models.aeroelastic_wing(), [(14, 25), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)], 14)
    cno = tpkit.hull(tp, "cno")
    A, B, C = tpkit.vertex_systems(cno, 4, 1, C=np.eye(2, 4))
    s = tpkit.output_feedback(A, B, C, 1.0, 3.0, initial_state_bound=0.1005)
    assert s.success
    return cno, s


def test_item1_a_huge_horizon_is_an_error_not_an_abort(wing14):
    cno, s = wing14
    with pytest.raises(tpkit.TpkitError, match="steps"):
        tpkit.simulate_wing(cno, s, t_final=1e9)
    with pytest.raises(tpkit.TpkitError, match="record_every"):
        tpkit.simulate_wing(cno, s, t_final=1e4, record_every=1)


def test_item5_a_grid_that_does_not_span_the_domain_is_refused():
    f = lambda p: [[p[0] ** 2]]
    with pytest.raises(tpkit.InvalidInputError, match="end points"):
        tpkit.transform(f, [(-1.0, 1.0)], [np.linspace(-0.5, 0.5, 11)], mask="none", shape=(1, 1))


def test_item6_zero_states_are_an_input_error_with_nothing_on_stderr(capfd):
    A = np.zeros((1, 0, 0))
    B = np.zeros((1, 0, 1))
    with pytest.raises(tpkit.InvalidInputError):
        tpkit.state_feedback(A, B, 0.5)
    assert "panicked" not in capfd.readouterr().err


def test_item8_the_run_ends_exactly_at_t_final(wing14):
    cno, s = wing14
    r = tpkit.simulate_wing(cno, s, t_final=1.5e-4, dt=1e-4, record_every=1)
    assert r.time[-1] == 1.5e-4 and len(r.time) == 3


def test_item8_small_ones(wing14):
    cno, s = wing14
    with pytest.raises(tpkit.InvalidInputError, match="'a' or 'b'"):
        tpkit.models.aeroelastic_wing(set="c")
    with pytest.raises(tpkit.DomainError, match="outside"):
        tpkit.simulate_wing(cno, s, speed=-20.0)
    with pytest.raises(tpkit.InvalidInputError, match="record_every"):
        tpkit.simulate_wing(cno, s, record_every=-1)


def test_item8_parameters_and_spellings():
    with pytest.raises(tpkit.InvalidInputError, match="`m_w` must be finite"):
        tpkit.models.aeroelastic_wing(m_w=float("nan"))
    # The hull is spelt as everywhere else in the API.
    rep = tpkit.wing_study(hull="box", grid_points=8, t_final=0.05, decay=0.5)
    assert rep["hull"][0]["kind"] in ("Box", "box")


def test_item8_a_diverged_run_has_no_metrics_and_bad_signals_are_refused(wing14):
    cno, s = wing14
    bad = s.with_gains(controller=-50 * s.controller_gains)
    assert not bad.success
    d = tpkit.simulate_wing(cno, bad, t_final=3.0)
    assert not d.success
    m = tpkit.response_metrics(d)
    assert m["pitch"] is None and m["plunge"] is None and m["success"] is False
    t = np.linspace(0, 1, 11)
    with pytest.raises(tpkit.InvalidInputError, match="sample"):
        tpkit.signal_metrics(t, np.r_[1.0, np.nan, np.zeros(9)])
    with pytest.raises(tpkit.InvalidInputError, match="settling_band"):
        tpkit.signal_metrics(t, np.exp(-t), settling_band=2.0)
    with pytest.raises(tpkit.InvalidInputError, match="increasing"):
        tpkit.signal_metrics(t[::-1], np.exp(-t))


def test_item8_negative_integers_are_input_errors(wing14):
    cno, _ = wing14
    f = lambda p: [[1.0 + p[0]]]
    with pytest.raises(tpkit.InvalidInputError, match="ranks"):
        tpkit.transform(f, [(0.0, 1.0)], 5, mask="none", shape=(1, 1), ranks=[-1])
    with pytest.raises(tpkit.InvalidInputError, match="seed"):
        tpkit.transform(f, [(0.0, 1.0)], 5, mask="none", shape=(1, 1), seed=-3)
    with pytest.raises(tpkit.InvalidInputError, match="seed"):
        tpkit.hull(cno, "cno", seed=-1)
    with pytest.raises(tpkit.ShapeError, match="mode -1"):
        cno.weights(-1)


def _interrupt_after(seconds):
    """Sends SIGINT to this process after ``seconds`` (as Ctrl-C would)."""
    import os
    import signal
    import threading

    timer = threading.Timer(seconds, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    return timer


@pytest.mark.parametrize("case", ["builtin transform", "callable transform", "lmi", "simulation"])
def test_item2_ctrl_c_stops_a_native_call_within_a_second(case, wing14):
    import time

    if case == "builtin transform":  # ~30 s without its mask
        run = lambda: tpkit.transform(tpkit.models.aeroelastic_wing(), [(14, 25), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)], 102,
                                      mask="none")
    elif case == "callable transform":  # a Python callback on the worker thread, 4·10⁶ points
        run = lambda: tpkit.transform(lambda p: [[p[0] * p[1] + 1.0]], [(0, 1), (0, 1)], 2000, mask="none", shape=(1, 1))
    elif case == "lmi":  # 60 vertices with all pairs: seconds per solve
        rng = np.random.default_rng(5)
        A, B = rng.normal(size=(60, 6, 6)), rng.normal(size=(60, 6, 2))
        run = lambda: tpkit.state_feedback(A, B, 0.1)
    else:  # 2·10⁷ RK4 steps
        cno, s = wing14
        run = lambda: tpkit.simulate_wing(cno, s, t_final=2000.0, record_every=100000)
    t0 = time.perf_counter()
    timer = _interrupt_after(0.5)
    try:
        with pytest.raises(KeyboardInterrupt):
            run()
    finally:
        timer.cancel()
    elapsed = time.perf_counter() - t0
    assert elapsed < 1.5, f"{case}: KeyboardInterrupt {elapsed - 0.5:.2f} s after the signal"
    # The next call runs normally.
    assert tpkit.transform(lambda p: [[p[0] + 1.0, p[1]]], [(0, 1), (0, 1)], 5, shape=(1, 2)).ranks == [2, 2]


def test_item2_a_huge_grid_is_refused_with_an_estimate_unless_asked_for():
    f = lambda p: [[p[0] * p[1]]]
    with pytest.raises(tpkit.InvalidInputError, match="max_samples") as e:
        tpkit.transform(f, [(0, 1)] * 10, 50, mask="none", shape=(1, 1))
    assert "evaluations/s" in str(e.value)
    with pytest.raises(tpkit.InvalidInputError, match="max_samples"):
        tpkit.transform(f, [(0, 1)] * 2, 40, mask="none", shape=(1, 1), max_samples=1000)
    assert tpkit.transform(f, [(0, 1)] * 2, 40, mask="none", shape=(1, 1), max_samples=None).ranks == [1, 1]


def test_item3_auto_mask_keeps_a_dependence_seen_only_near_a_face():
    f = lambda p: [[max(0.0, p[0] - 0.9) * p[1], 1.0]]
    tp = tpkit.transform(f, [(0, 1), (-1, 1)], 41)
    assert tp.evaluate([1.0, 1.0])[0, 0] == pytest.approx(0.1, abs=1e-12)
    assert tp.report.mask == "detected" and tp.report.mask_widened == []


@pytest.mark.parametrize("scale", [1e-300, 1e-200, 1e160, 1e300])
def test_item4_extreme_magnitudes_transform_like_order_one(scale):
    def f(p):
        x, y = p
        return np.array([[1 + x * np.exp(y), np.sin(x) * y * y], [x * y, 2.0]])

    dom = [(-1, 1), (-1, 1)]
    base = tpkit.transform(f, dom, 21)
    big = tpkit.transform(lambda p: f(p) * scale, dom, 21)
    assert big.ranks == base.ranks == [3, 4]
    for a, b in zip(big.singular_values, base.singular_values):
        np.testing.assert_allclose(np.asarray(a) / scale, b, rtol=1e-10, atol=1e-12 * b[0])
    np.testing.assert_allclose(big.evaluate([0.3, -0.7]) / scale, f([0.3, -0.7]), atol=1e-10)


@pytest.mark.parametrize("scale", [1e-200, 1e150, 1e300])
@pytest.mark.parametrize("kind", ["sn", "cno", "box"])
def test_item4_hulls_of_extreme_weights_pass_their_own_checks(kind, scale):
    U = np.asarray(tpkit.transform(lambda p: [[1 + p[0] * np.exp(p[1]), p[0] * p[1]]], [(-1, 1), (-1, 1)], 21).weights(1))
    W, T, d = tpkit.hull_weights(U * scale, kind)
    np.testing.assert_allclose(W.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(W @ T / scale, U, atol=1e-12)
    if kind != "sn":
        assert W.min() >= -1e-12


def test_item8_float32_returns_keep_the_exact_ranks_and_complex_is_refused():
    def f(p):
        x, y = p
        return np.array([[1 + x * np.exp(y), np.sin(x) * y * y], [x * y, 2.0]])

    with pytest.warns(tpkit.PrecisionWarning, match="float32"):
        tp = tpkit.transform(lambda p: f(p).astype(np.float32), [(-1, 1), (-1, 1)], 31)
    assert tp.ranks == [3, 4]
    with pytest.raises(tpkit.InvalidInputError, match="complex"):
        tpkit.transform(lambda p: f(p).astype(complex), [(-1, 1), (-1, 1)], 31)
    with pytest.raises(tpkit.InvalidInputError, match="complex"):
        tpkit.transform(lambda p: f(p) + (1j if p[0] > 0.5 else 0), [(-1, 1), (-1, 1)], 31, shape=(2, 2))
