import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tpkit


def test_wing_study_report_matches_the_cli_fields():
    rep = tpkit.wing_study(grid_points=22, t_final=2.0, decay=1.5)
    for key in ("settings", "vertices", "transform", "hull", "lmi", "metrics", "timings"):
        assert key in rep
    assert rep["transform"]["ranks"] == [3, 2, 2, 2] and rep["vertices"] == 24
    assert rep["transform"]["grid"] == [22] * 4 and len(rep["transform"]["singular_values"]) == 4
    assert [m["scheduling"] for m in rep["metrics"]] == ["TrueState", "Estimated"]
    g = rep["guarantee"]  # on by default
    assert g["certificate"] == "Solved" and 0 < g["certified_scale"] < 1 and g["l2_gain"] > 0
    # Each certificate's own time, and the guarantee's: until both are done (side by side).
    halves = (g["ellipsoid_seconds"], g["l2_gain_seconds"])
    assert min(halves) > 0 and max(halves) <= g["seconds"] <= sum(halves) + 1.0
    with pytest.raises(tpkit.InvalidInputError):
        tpkit.wing_study(no_such_setting=1)


def test_wing_study_with_tuans_pairs_is_never_below_the_plain_rate():
    plain = tpkit.wing_study(grid_points=14, t_final=0.01, guarantee=False)
    tuan = tpkit.wing_study(grid_points=14, t_final=0.01, guarantee=False, relaxation="tuan")
    assert tuan["settings"]["relaxation"] == "Tuan" and "guarantee" not in tuan
    rates = [r["lmi"]["controller_decay_rate"] for r in (plain, tuan)]
    assert rates[1] >= rates[0] - 2e-3, rates


def test_wing_study_can_hold_the_weights_over_each_step():
    kw = dict(grid_points=14, t_final=1.0, decay=1.5, guarantee=False)
    every = tpkit.wing_study(**kw)
    held = tpkit.wing_study(weight_update="step", **kw)
    assert every["settings"]["weight_update"] == "EveryStage" and held["settings"]["weight_update"] == "PerStep"
    for a, b in zip(every["metrics"], held["metrics"]):
        assert a["status"] == b["status"] == "Completed"
        gap = abs(a["peak_control"] - b["peak_control"]) / abs(a["peak_control"])
        assert 0 < gap < 1e-2, (a["peak_control"], b["peak_control"])
    with pytest.raises(tpkit.InvalidInputError, match="weight_update"):
        tpkit.wing_study(weight_update="sometimes", **kw)


def test_to_control(wing_cno):
    control = pytest.importorskip("control")
    systems = tpkit.to_control(wing_cno, 4, 1, C=np.eye(2, 4))
    assert len(systems) == 24 and isinstance(systems[0], control.StateSpace)
    np.testing.assert_allclose(systems[3].A, wing_cno.vertices[3][:, :4])


def test_friction_example_runs(tmp_path):
    script = Path(__file__).resolve().parents[1] / "examples" / "friction_figures.py"
    out = subprocess.run([sys.executable, str(script), str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "vertices [2]" in out.stdout and "vertices [3, 2]" in out.stdout
    assert any(tmp_path.iterdir())


def test_worked_systems_example_runs(tmp_path):
    script = Path(__file__).resolve().parents[1] / "examples" / "worked_systems.py"
    out = subprocess.run([sys.executable, str(script), "15", str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    for name in ("pendulum", "tora"):
        line = next(l for l in out.stdout.splitlines() if l.startswith(name))
        assert "completed" in line and "decay rate" in line, line


def test_the_conservatism_ladder_reports_every_rung():
    rep = tpkit.conservatism_ladder(grid_points=12, hulls=["cno"], parameter_dependent=False, pole_regions=[(200.0, None)])
    (row,) = rep["rows"]
    assert row["hull"] == "CNO" and row["vertices"] == 24
    # The plain rung is the state-feedback search on the same vertices.
    tp = tpkit.transform(tpkit.models.aeroelastic_wing(), [(14, 25), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)], 12).hull("cno")
    A, B, _ = tpkit.vertex_systems(tp, 4, 1, C=np.eye(2, 4))
    ref = tpkit.max_decay_rate(A, B, max_rate=50.0)
    assert abs(row["plain"]["rate"] - ref.rate) <= 2e-3
    assert row["tuan"]["rate"] >= row["plain"]["rate"] - 2e-3
    # 24 vertices x 4 states: the slack block would be 96 x 96, refused with the reason.
    assert row["slack"]["rate"] is None and "96" in row["slack"]["note"]
    assert row["pdlf_speed"] is None and row["pdlf_frozen"] is None
    # On the U = 20 slice (8 vertices) the slack relaxation runs and is never below the plain pairs.
    plain8, tuan8, slack8 = row["slice"]
    assert row["slice_vertices"] == 8 and slack8["rate"] >= plain8["rate"] - 2e-3 and tuan8["rate"] >= plain8["rate"] - 2e-3
    (cand,) = [c for c in row["pole_candidates"] if c["objective"] == "MinInputBound"]
    assert cand["max_speed"] == 200.0 and len(row["pole_candidates"]) == 2
    with pytest.raises(tpkit.InvalidInputError, match="unknown ladder setting"):
        tpkit.conservatism_ladder(grid_points=12, hulls=["cno"], colour="red")
