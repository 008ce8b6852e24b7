"""The Python API as a first-class API: typed results, one vocabulary, models from data and files,
plots, designs bound to their model, and the small mismatches a new user found."""
import typing

import numpy as np
import pytest

import tpkit
from tpkit import _tpkit, options

WING_OMEGA = [(14, 25), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]


# -- 2. one vocabulary --------------------------------------------------------------------------

LITERALS = {
    "hull": options.HullKind, "mask": options.MaskSource, "objective": options.Objective,
    "observer_objective": options.ObserverObjective, "design": options.DesignKind, "method": options.SearchMethod,
    "scheduling": options.Scheduling, "sign": options.SignModel, "integrator": options.Integrator, "weight_update": options.WeightUpdate,
    "relaxation": options.Relaxation,
}
ENUMS = {"lmi_status": tpkit.LmiStatus, "search_outcome": tpkit.SearchOutcome, "sim_status": tpkit.SimStatus,
         "observed": tpkit.Observed}


def test_every_option_and_status_is_spelt_as_rust_spells_it():
    native = _tpkit.option_names()
    for key, lit in LITERALS.items():
        assert list(typing.get_args(lit)) == native[key], key
    for key, enum in ENUMS.items():
        assert [m.value for m in enum] == native[key], key
    assert set(native) == set(LITERALS) | set(ENUMS) | {"part"}


@pytest.mark.parametrize("call, option", [
    (lambda tp: tpkit.hull(tp, "cone"), "hull"),
    (lambda tp: tpkit.transform(lambda p: [[p[0]]], [(0, 1)], 5, mask="everything"), "mask"),
    (lambda tp: tpkit.state_feedback(np.eye(2)[None] * -1, np.ones((1, 2, 1)), 0.1, objective="fast"), "objective"),
    (lambda tp: tpkit.max_decay_rate(np.eye(2)[None] * -1, np.ones((1, 2, 1)), method="newton"), "method"),
    (lambda tp: tpkit.max_decay_rate(np.eye(2)[None] * -1, np.ones((1, 2, 1)), design="lqr"), "design"),
])
def test_an_unknown_option_lists_the_valid_ones(call, option):
    tp = tpkit.transform(lambda p: [[p[0] ** 2]], [(-1, 1)], 9)
    with pytest.raises(tpkit.InvalidInputError) as e:
        call(tp)
    for name in _tpkit.option_names()[option]:
        assert name in str(e.value), (name, str(e.value))


# -- 1. typed objects ---------------------------------------------------------------------------

def test_results_are_typed_objects_with_arrays_and_enum_statuses(wing_cno, wing_design):
    rep = wing_cno.report
    assert isinstance(rep, tpkit.TransformReport) and rep.ranks == [3, 2, 2, 2] and rep.mask == "given"
    assert all(isinstance(s, np.ndarray) for s in rep.singular_values)
    d = wing_cno.hull_report[0]
    assert isinstance(d, tpkit.HullDiagnostics) and d.kind == "cno" and isinstance(d.column_max, np.ndarray)
    A, B, C, s = wing_design
    assert s.status is tpkit.LmiStatus.SOLVED or s.status is tpkit.LmiStatus.SOLVED_INACCURATE
    assert s.status == s.status.value  # the string value compares equal, for printing and old code
    assert isinstance(s.controller, tpkit.DesignPart) and s.controller.gains.shape == (24, 1, 4)
    assert s.controller.lyapunov.shape == (4, 4) and s.verification["controller"].passed
    assert isinstance(tpkit.vertex_systems(wing_cno, 4, 1, C=np.eye(2, 4)).A, np.ndarray)


def test_a_diverged_trajectory_keeps_its_floats(wing_cno, wing_design):
    s = wing_design[3]
    d = tpkit.simulate_wing(wing_cno, s.with_gains(controller=-50 * s.controller_gains), t_final=3.0)
    assert d.status is tpkit.SimStatus.DIVERGED and d.states.dtype == np.float64 and d.time.dtype == np.float64
    m = tpkit.response_metrics(d)
    assert m["pitch"] is None and m["success"] is False
    with pytest.raises(tpkit.SimulationError, match="diverged"):
        d.ensure_completed()


# -- 3. models from data and files --------------------------------------------------------------

def model2(p):
    return np.array([[1.0 + p[0] * p[1], np.sin(1.3 * p[0]) * np.exp(p[1])]])


def test_transform_samples_agrees_with_the_transformation_of_the_model():
    x, y = np.linspace(-1, 1, 9), np.linspace(0, 2, 7)
    S = np.array([[model2([a, b]) for b in y] for a in x])
    ts = tpkit.transform_samples(S, [x, y])
    tm = tpkit.transform(model2, [(-1, 1), (0, 2)], [x, y], mask="none")
    assert ts.ranks == tm.ranks
    for a, b in zip(ts.singular_values, tm.singular_values):
        np.testing.assert_allclose(a, b, rtol=1e-12)
    # The model reproduces every sample; it has no original model (no exact weights).
    for i in (0, 4, 8):
        for j in (0, 3, 6):
            np.testing.assert_allclose(ts.evaluate([x[i], y[j]]), S[i, j], atol=1e-12)
    with pytest.raises(tpkit.InvalidInputError, match="original model"):
        ts.weights_at([0.0, 1.0], exact=True)
    with pytest.raises(tpkit.ShapeError, match="grid sizes"):
        tpkit.transform_samples(S[:, :-1], [x, y])
    bad = S.copy()
    bad[2, 3, 0, 1] = np.nan
    with pytest.raises(tpkit.ModelEvaluationError, match="nan|NaN"):
        tpkit.transform_samples(bad, [x, y])


def test_from_arrays_is_validated_and_evaluates_as_given():
    x = np.linspace(0.0, 1.0, 5)
    w = np.c_[1 - x, x]
    core = np.array([[[1.0, 0.0]], [[3.0, 2.0]]])
    tp = tpkit.TPModel.from_arrays(core, [w], [x])
    np.testing.assert_allclose(tp.evaluate([0.5]), [[2.0, 1.0]])
    with pytest.raises(tpkit.ShapeError):
        tpkit.TPModel.from_arrays(core[:1], [w], [x])
    with pytest.raises(tpkit.ShapeError):
        tpkit.TPModel.from_arrays(core, [w[:4]], [x])
    with pytest.raises(tpkit.DomainError):
        tpkit.TPModel.from_arrays(core, [w], [x[::-1]])
    with pytest.raises(tpkit.InvalidInputError):
        tpkit.TPModel.from_arrays(core * np.nan, [w], [x])


def test_models_and_designs_survive_a_file_to_the_bit(tmp_path, wing_cno, wing_design):
    path = tmp_path / "cno.json"
    wing_cno.save(path)
    back = tpkit.load(path)
    assert isinstance(back, tpkit.TPModel) and back.hull_kinds == ["cno"] * 4
    assert np.array_equal(back.core, wing_cno.core)
    for n in range(4):
        assert np.array_equal(back.weights(n), wing_cno.weights(n))
        assert np.array_equal(back.grid_points(n), wing_cno.grid_points(n))
    s = wing_design[3]
    s.save(tmp_path / "design.json")
    d = tpkit.load(tmp_path / "design.json")
    assert isinstance(d, tpkit.Synthesis) and d.status == s.status and d.fingerprint == s.fingerprint
    assert np.array_equal(d.controller_gains, s.controller_gains) and np.array_equal(d.observer_gains, s.observer_gains)
    assert d.controller.verification.passed and d.model_info is None and d.model is None
    # A loaded design binds to the loaded model and schedules the same gains.
    bound = d.bind(back)
    p = [20.0, 0.01, 0.3, -0.2]
    np.testing.assert_array_equal(bound.controller_gain(p), s.bind(wing_cno).controller_gain(p))
    (tmp_path / "bad.json").write_text('{"format": "tpkit.tp_model", "version": 7}')
    with pytest.raises(tpkit.TpkitError, match="newer"):
        tpkit.load(tmp_path / "bad.json")


# -- 4. plots -----------------------------------------------------------------------------------

def test_plots_return_figures_with_the_promised_axes(wing_cno, wing_design):
    mpl = pytest.importorskip("matplotlib")
    mpl.use("Agg")
    fig = wing_cno.plot_weights(names=["U", "alpha", "hdot", "alphadot"])
    assert len(fig.axes) == 4 and [a.get_xlabel() for a in fig.axes] == ["U", "alpha", "hdot", "alphadot"]
    assert [len(a.get_lines()) for a in fig.axes] == wing_cno.ranks
    r = tpkit.simulate_wing(wing_cno, wing_design[3], t_final=0.5)
    fig = r.plot(state_names=["h", "alpha", "hdot", "alphadot"])
    assert len(fig.axes) == 5 and [len(a.get_lines()) for a in fig.axes] == [2, 2, 2, 2, 1]
    assert fig.axes[-1].get_xlabel() == "t [s]"
    tp = tpkit.transform(lambda p: [[p[0] ** 2]], [(-1, 1)], 21)
    a, b = tp.hull("snnn"), tp.hull("cno")
    fig = tpkit.plot.compare_weights(a, b, labels=("SNNN", "CNO"))
    assert len(fig.axes) == 1 and len(fig.axes[0].get_lines()) == a.ranks[0] + b.ranks[0] == 4


# -- 7. a design bound to its model -------------------------------------------------------------

def permuted(tp, perm):
    """The same S(p) with the weighting functions of mode 0 in another order: other vertex order."""
    core = tp.core[list(perm)]
    weights = [tp.weights(0)[:, list(perm)]] + [tp.weights(n) for n in range(1, tp.nparams)]
    return tpkit.TPModel.from_arrays(core, weights, [tp.grid_points(n) for n in range(tp.nparams)])


def test_a_design_runs_only_on_the_vertices_it_was_designed_on(wing_cno, wing_design):
    A, B, C, s = wing_design
    other = permuted(wing_cno, [1, 2, 0])
    p = [18.0, 0.05, -1.0, 2.0]
    np.testing.assert_allclose(other.evaluate(p), wing_cno.evaluate(p), atol=1e-9)  # the same S(p)...
    with pytest.raises(tpkit.DesignMismatchError, match="vertex"):
        tpkit.simulate_wing(other, s, t_final=0.1)  # ...but gains designed for another vertex order
    with pytest.raises(tpkit.DesignMismatchError):
        s.bind(other)
    # The scheduled gain is the weighted sum of the vertex gains.
    b = s.bind(wing_cno)
    np.testing.assert_allclose(b.controller_gain(p), np.tensordot(wing_cno.vertex_weights(p), s.controller_gains, axes=1))
    assert b.observer_gain(p).shape == (4, 2)
    with pytest.raises(tpkit.InvalidInputError, match="bind"):
        s.controller_gain(p)
    # Designing with model= binds (and checks) at once.
    vs = tpkit.vertex_systems(wing_cno, 4, 1, C=np.eye(2, 4))
    assert vs.fingerprint == s.fingerprint and vs.model is wing_cno


# -- 8. smaller mismatches ----------------------------------------------------------------------

def test_a_constant_C_is_accepted_everywhere_and_the_phi_rule_is_one():
    A = np.array([[[0.0, 1.0], [-1.0, -0.2]], [[0.0, 1.0], [-2.0, -0.1]]])
    B = np.array([[[0.0], [1.0]]] * 2)
    C2 = np.array([[1.0, 0.0]])
    a = tpkit.output_feedback(A, B, C2, 0.5)
    b = tpkit.output_feedback(A, B, np.broadcast_to(C2, (2, 1, 2)), 0.5)
    assert a.success and a.fingerprint == b.fingerprint
    np.testing.assert_allclose(a.controller_gains, b.controller_gains)
    assert tpkit.observer(A, C2, 1.0).success and tpkit.max_decay_rate(A, B, C2, design="observer", max_rate=5.0).success
    # min_input without phi uses phi = 1 in every design function.
    s1 = tpkit.state_feedback(A, B, 0.5, objective="min_input")
    s2 = tpkit.state_feedback(A, B, 0.5, objective="min_input", initial_state_bound=1.0)
    assert s1.success and s1.input_bound == pytest.approx(s2.input_bound, rel=1e-9)
    o1 = tpkit.output_feedback(A, B, C2, 0.5, objective="min_input")
    assert o1.input_bound == pytest.approx(s2.input_bound, rel=1e-6)


def test_without_pairs_the_result_says_the_guarantee_does_not_hold():
    A = np.array([[[0.0, 1.0], [-1.0, -0.2]], [[0.0, 1.0], [-2.0, -0.1]]])
    B = np.array([[[0.0], [1.0]], [[0.0], [2.0]]])
    s = tpkit.state_feedback(A, B, 0.3, pairs=False)
    assert s.success and not s.guaranteed and "no guarantee" in s.message
    assert tpkit.state_feedback(A, B, 0.3).guaranteed


def test_vertex_weights_and_evaluate_return_arrays(wing_cno):
    w = wing_cno.vertex_weights([20.0, 0.0, 0.1, 0.1])
    assert isinstance(w, np.ndarray) and w.shape == (24,) and abs(w.sum() - 1) < 1e-12
    assert all(isinstance(x, np.ndarray) for x in wing_cno.weights_at([20.0, 0.0, 0.1, 0.1]))
