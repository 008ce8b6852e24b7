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
    with pytest.raises(tpkit.InvalidInputError):
        tpkit.wing_study(no_such_setting=1)


def test_wing_study_with_tuans_pairs_is_never_below_the_plain_rate():
    plain = tpkit.wing_study(grid_points=14, t_final=0.01, guarantee=False)
    tuan = tpkit.wing_study(grid_points=14, t_final=0.01, guarantee=False, relaxation="tuan")
    assert tuan["settings"]["relaxation"] == "Tuan" and "guarantee" not in tuan
    rates = [r["lmi"]["controller_decay_rate"] for r in (plain, tuan)]
    assert rates[1] >= rates[0] - 2e-3, rates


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
