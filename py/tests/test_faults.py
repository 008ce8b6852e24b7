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
    with pytest.raises(tpkit.InvalidInputError, match="'m_w' must be finite"):
        tpkit.models.aeroelastic_wing(m_w=float("nan"))
    # The hull is spelt as everywhere else in the API.
    rep = tpkit.wing_study(hull="box", grid_points=8, t_final=0.05, decay={"Fixed": 0.5})
    assert rep["hull"][0]["kind"] in ("Box", "box")


def test_item8_a_diverged_run_has_no_metrics_and_bad_signals_are_refused(wing14):
    cno, s = wing14
    bad = tpkit.Synthesis(status="Solved", success=True, controller_gains=-50 * s.controller_gains, observer_gains=s.observer_gains)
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
