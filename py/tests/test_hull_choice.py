"""The hull chosen by the design objective (``hull(tp, "auto")``), the hull diagnostics a user can
act on, and the seed robustness of CNO/MVS, checked through the Python API against values
recomputed here (numpy, the fixed-kind hulls, an independent decay-rate search)."""
import numpy as np
import pytest

import tpkit


def _tora(points=61):
    # The TORA's qLPV form on +-45 deg x +-0.5 (issue 19): rank 5 in the rotor angle.
    eps = 0.1

    def s(p):
        x3, x4 = p
        d = 1 - eps**2 * np.cos(x3) ** 2
        c3, s3 = np.cos(x3), np.sin(x3)
        return [[0, 1, 0, 0, 0],
                [-1 / d, 0, 0, eps * x4 * s3 / d, -eps * c3 / d],
                [0, 0, 0, 1, 0],
                [eps * c3 / d, 0, 0, -eps**2 * c3 * x4 * s3 / d, 1 / d]]

    return tpkit.transform(s, [(-np.pi / 4, np.pi / 4), (-0.5, 0.5)], points)


def _rate(model):
    A, B, _ = tpkit.vertex_systems(model, 4, 1, C=np.zeros((1, 4)))
    return tpkit.max_decay_rate(A, B, max_rate=5.0).rate


@pytest.fixture(scope="module")
def tora():
    return _tora()


def test_auto_beats_every_fixed_kind_and_reports_every_candidate(tora):
    kinds = ["snnn", "irno", "cno", "mvs"]
    best = tpkit.hull(tora, "auto", n_states=4, n_inputs=1, kinds=kinds, seeds=[0], max_rate=5.0)
    choice = best.hull_choice
    assert isinstance(choice, tpkit.HullChoice) and choice.bounds and choice.candidates
    # Recomputed independently: each fixed kind's rate through the public hull + search.
    fixed = {k: _rate(tpkit.hull(tora, k)) for k in kinds}
    assert all(r is None or r <= choice.value + 1e-9 for r in fixed.values()), (fixed, choice.value)
    assert _rate(best) == pytest.approx(choice.value, abs=1e-9)
    uniform = [c for c in choice.candidates if c.stage == "uniform"]
    assert {c.modes[0].split(" ")[0] for c in uniform} == set(kinds)
    assert choice.value == max(c.value for c in choice.candidates if c.value is not None)
    # The gridded bound: no hull's rate above the rate the bound's solver refused.
    assert all(b.refused is None or choice.value <= b.refused + 1e-9 for b in choice.bounds)
    assert best.hull_kinds == [m.split(" ")[0] for m in choice.modes]


def test_a_custom_objective_is_maximised_and_its_errors_propagate(tora):
    # Objective: the negated largest vertex entry (vertices that stay near the samples win).
    seen = []

    def score(m):
        v = -float(np.abs(m.vertices).max())
        seen.append(v)
        return v

    best = tpkit.hull(tora, "auto", objective=score, kinds=["snnn", "cno", "mvs"], seeds=[0])
    assert best.hull_choice.value == pytest.approx(max(seen))
    assert not best.hull_choice.bounds  # bounds belong to the decay-rate objective
    assert -float(np.abs(best.vertices).max()) == pytest.approx(best.hull_choice.value)

    class Boom(RuntimeError):
        pass

    def fails(m):
        raise Boom("the user's objective failed")

    with pytest.raises(Boom, match="user's objective"):
        tpkit.hull(tora, "auto", objective=fails)


def test_auto_needs_the_sizes_or_an_objective(tora):
    with pytest.raises(tpkit.InvalidInputError, match="n_states"):
        tpkit.hull(tora, "auto")
    with pytest.raises(tpkit.InvalidInputError, match="auto"):
        tpkit.hull(tora, "cno", kinds=["cno"])
    with pytest.raises(tpkit.InvalidInputError):
        tpkit.hull(tora, "auto", objective=42)


def test_diagnostics_report_objective_spread_and_vertex_spread(tora):
    cno = tpkit.hull(tora, "cno").hull_report[0]
    # CNO's objective is the 4-norm of -ln(column maxima): recomputed from the weights.
    w = tpkit.hull(tora, "cno").weights(0)
    assert cno.objective == pytest.approx(np.linalg.norm(-np.log(w.max(axis=0)), 4), rel=1e-9)
    assert cno.spread.starts >= 30 and cno.spread.near_best >= 2 and cno.spread.best == pytest.approx(cno.objective)
    mvs = tpkit.hull(tora, "mvs").hull_report[0]
    assert mvs.objective == pytest.approx(mvs.volume)
    # The vertex spread, recomputed: vertices' range over the sampled systems' range per entry.
    snnn = tpkit.hull(tora, "snnn")
    core, w = snnn.core, snnn.weights(0)
    samples = np.einsum("ij,j...->i...", w, core)
    vr, sr = np.ptp(core, axis=0), np.ptp(samples, axis=0)
    varying = sr > 1e-9 * np.abs(core).max()
    assert snnn.hull_report[0].vertex_spread == pytest.approx(max(1.0, (vr[varying] / sr[varying]).max()), rel=1e-9)
    assert any("try CNO or MVS" in m for m in snnn.hull_report[0].warnings)
    assert not tpkit.hull(tora, "cno").hull_report[0].warnings


def test_the_default_seed_is_as_good_as_the_best_of_eight(tora):
    for kind in ["cno", "mvs"]:
        vals = [tpkit.hull(tora, kind, seed=s).hull_report[0].objective for s in range(8)]
        assert vals[0] <= 1.01 * min(vals), (kind, vals)


def test_wing_study_hull_auto_asks_the_native_study_for_the_chosen_hull(monkeypatch):
    # The translation only (the study itself: tests/cli.rs runs `tpkit wing --hull auto`).
    seen = {}
    monkeypatch.setattr(tpkit.study._tpkit, "wing_study", lambda s: seen.update(s) or {"ok": True})
    assert tpkit.wing_study(hull="auto", grid_points=12) == {"ok": True}
    assert seen["hull_auto"] is True and "hull" not in seen and seen["grid_points"] == 12
    seen.clear()
    tpkit.wing_study(hull="mvs")
    assert seen["hull"] == "mvs" and "hull_auto" not in seen
