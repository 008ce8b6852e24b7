"""The wing's design search (``tpkit.wing_design``, the CLI's ``tpkit wing --design paper``)."""
import numpy as np
import pytest

import tpkit

OMEGA = [(14, 25), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]
X0 = (0.01, 0.1, 0.0, 0.0)


@pytest.fixture(scope="module")
def search():
    return tpkit.wing_design(grid_points=10, hulls=["cno"], rate_fractions=[0.6], objectives=["feasibility", "min_input"],
                             refine=1, passes=1, t_final=1.5, guarantee=False)


def test_the_closest_common_lyapunov_run_is_reproduced_through_the_python_api(search):
    d = search["design_search"]
    assert len(d["designs"]) == 2 + 7 and len(d["ceilings"]) == 1
    common = [(k, p) for k, p in enumerate(d["frontier"]) if d["designs"][p["design"]]["levers"]["lyapunov"] == "Common"]
    k, p = min(common, key=lambda kp: kp[1]["violation"])
    lv = d["designs"][p["design"]]["levers"]
    tp = tpkit.transform(tpkit.models.aeroelastic_wing(), OMEGA, 10)
    cno = tpkit.hull(tp, "cno")
    A, B, C = tpkit.vertex_systems(cno, 4, 1, C=np.eye(2, 4))
    region = lv["pole_region"]
    pole = None
    if region["min_damping"] is not None or region["max_speed"] is not None:
        pole = tpkit.PoleRegion(min_damping=region["min_damping"], max_speed=region["max_speed"])
    objective = "min_input" if lv["objective"] == "MinInputBound" else "feasibility"
    phi = float(np.hypot(*X0[:2]))
    design = tpkit.output_feedback(A, B, C, lv["decay_rate"], lv["observer_factor"] * lv["decay_rate"], objective=objective,
                                   initial_state_bound=phi if objective == "min_input" or lv["input_bound"] else None,
                                   input_bound=lv["input_bound"], relaxation=lv["relaxation"].lower(), pole_region=pole,
                                   model=cno)
    assert design.success
    estimate = None if p["observer_start"] == "Zero" else [X0[0], X0[1], 0.0, 0.0]
    r = tpkit.simulate_wing(cno, design, x0=X0, t_final=1.5, x0_estimate=estimate)
    m = tpkit.response_metrics(r)
    for ours, theirs in ((m["pitch"].settling_time, p["pitch_settling"]), (m["plunge"].settling_time, p["plunge_settling"]),
                         (m["pitch"].overshoot_percent, p["pitch_overshoot"]),
                         (m["plunge"].overshoot_percent, p["plunge_overshoot"]), (m["peak_control"], p["peak_control"])):
        assert ours == pytest.approx(theirs, rel=1e-9, abs=1e-12), (k, p)
    # Each design is verified: its own matrices certify at least the rate it claims.
    for x in d["designs"]:
        if x["status"] in ("Solved", "SolvedInaccurate"):
            assert x["certified_decay_rate"] >= x["levers"]["decay_rate"]


def test_the_report_names_the_binding_target_and_the_paper_targets(search):
    d = search["design_search"]
    paper = {t["target"]: t["paper"] for t in d["targets"]}
    assert paper == {"PitchSettling": 0.2, "PitchOvershoot": 2.0, "PlungeSettling": 0.75, "PlungeOvershoot": 110.0,
                     "PeakControl": 52.0}
    for t in d["targets"]:
        met = sum(p["meets"][i] for p in d["frontier"] for i, name in enumerate(paper) if name == t["target"])
        assert t["met_by"] == met
        if t["met_by"] == 0:
            assert "binds" in d["conclusion"]
    best = d["frontier"][d["best"]]
    assert all(p["violation"] >= best["violation"] for p in d["frontier"])
    assert search["settings"]["observer_start"] == best["observer_start"]


def test_bad_design_settings_are_input_errors():
    with pytest.raises(tpkit.InvalidInputError):
        tpkit.wing_design(hulls=["nope"], grid_points=6)
    with pytest.raises(tpkit.InvalidInputError):
        tpkit.wing_design(observer_start="output", grid_points=6)
    with pytest.raises(tpkit.InvalidInputError, match="observer_start"):
        tpkit.wing_study(observer_start="bogus", grid_points=6)
    with pytest.raises(tpkit.InvalidInputError):
        tpkit.wing_design(pole_regions=[(0.1, 200)], grid_points=6)
    with pytest.raises(tpkit.TpkitError):
        tpkit.wing_design(rate_fractions=[1.5], grid_points=6)
    with pytest.raises(tpkit.InvalidInputError, match="decay"):
        tpkit.wing_design(decay=1.0, grid_points=6)


def test_the_study_starts_the_observer_from_the_output_when_asked():
    zero = tpkit.wing_study(grid_points=10, decay=1.0, t_final=1.0, guarantee=False)
    out = tpkit.wing_study(grid_points=10, decay=1.0, t_final=1.0, guarantee=False, observer_start="output")
    assert (zero["settings"]["observer_start"], out["settings"]["observer_start"]) == ("Zero", "FromOutput")
    # The same design; the estimate starting at x(0) (the wing starts at rest) removes the
    # observer's transient: a smaller pitch overshoot.
    assert zero["lmi"]["controller"]["certified_decay_rate"] == out["lmi"]["controller"]["certified_decay_rate"]
    assert out["metrics"][0]["pitch"]["overshoot_percent"] < zero["metrics"][0]["pitch"]["overshoot_percent"]


def test_an_infeasible_controller_bound_to_a_model_is_an_outcome_not_an_error():
    # Regression: output_feedback(..., model=m) raised "an observer-only design has no input count"
    # when the controller part failed, instead of returning the failed design.
    tp = tpkit.transform(tpkit.models.aeroelastic_wing(), OMEGA, 8)
    cno = tpkit.hull(tp, "cno")
    A, B, C = tpkit.vertex_systems(cno, 4, 1, C=np.eye(2, 4))
    d = tpkit.output_feedback(A, B, C, 50.0, 3.0, objective="feasibility", model=cno)
    assert not d.success and d.failed_part == "controller" and d.controller_gains is None
    assert d.model is cno
