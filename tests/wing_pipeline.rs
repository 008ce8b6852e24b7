//! The wing study end to end on a coarse grid: ranks, verified LMIs, converging closed loops.

use tpkit::study::{DecayChoice, WingStudySettings, run_wing_study};

#[test]
fn coarse_grid_pipeline_converges_in_both_scheduling_modes() {
    let s = WingStudySettings { grid_points: 22, t_final: 4.0, decay: DecayChoice::Largest { tol: 0.1, max: 20.0 }, ..Default::default() };
    let (rep, art) = run_wing_study(&s, &mut |_, _| {}).unwrap();
    assert_eq!(rep.ranks, vec![3, 2, 2, 2]);
    assert_eq!(rep.vertices, 24);
    assert!(rep.lmi.status.is_feasible());
    assert!(art.design.controller.solution.verification.passed && art.design.observer.solution.verification.passed);
    // 24 vertex + 276 pair blocks per problem, plus normalisation and bound blocks.
    assert!(rep.lmi.blocks[0] >= 301 && rep.lmi.blocks[1] >= 301);
    // The vertex closed loops decay at least at the designed rate.
    assert!(rep.lmi.vertex_abscissa[0].unwrap() <= -rep.lmi.controller_decay_rate + 1e-6);
    assert!(rep.lmi.vertex_abscissa[1].unwrap() <= -rep.lmi.observer_decay_rate + 1e-6);
    assert!(rep.lmi.controller_decay_rate > 1.0, "decay rate {}", rep.lmi.controller_decay_rate);
    for (m, r) in rep.metrics.iter().zip(&art.responses) {
        assert!(m.completed, "{:?}", m.status);
        assert!(m.pitch.settling_time.unwrap() < 2.0 && m.plunge.settling_time.unwrap() < 3.0, "{m:?}");
        let last = r.states.last().unwrap();
        assert!(last.iter().all(|v| v.abs() < 1e-6), "final state {last:?}");
        // The estimate converges to the state.
        let est = r.estimates.last().unwrap();
        assert!(last.iter().zip(est).all(|(a, b)| (a - b).abs() < 1e-6));
    }
    // The report serialises with the promised top-level fields.
    let json: serde_json::Value = serde_json::to_value(&rep).unwrap();
    for key in ["grid", "ranks", "singular_values", "vertices", "hull", "lmi", "metrics", "timings"] {
        assert!(json.get(key).is_some(), "report.json lacks `{key}`");
    }
}

#[test]
fn bad_study_settings_are_errors() {
    let s = WingStudySettings { speed: 30.0, grid_points: 6, ..Default::default() };
    assert!(run_wing_study(&s, &mut |_, _| {}).is_err());
    let s = WingStudySettings { observer_factor: -1.0, grid_points: 6, ..Default::default() };
    assert!(run_wing_study(&s, &mut |_, _| {}).is_err());
    let s = WingStudySettings { domain: [(25.0, 14.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)], grid_points: 6, ..Default::default() };
    assert!(run_wing_study(&s, &mut |_, _| {}).is_err());
}

#[test]
fn exact_weight_scheduling_converges() {
    // Exact weights (eq. 10) leave [0, 1] for |v| < 0.025, where the friction peak lies between
    // the grid nodes: no polytopic guarantee there, but the loop must still converge.
    let s = WingStudySettings { grid_points: 22, t_final: 5.0, decay: DecayChoice::Fixed(1.5), exact_weights: true, ..Default::default() };
    let (rep, art) = run_wing_study(&s, &mut |_, _| {}).unwrap();
    for (m, r) in rep.metrics.iter().zip(&art.responses) {
        assert!(m.completed, "{:?}", m.status);
        assert!(r.states.last().unwrap().iter().all(|v| v.abs() < 1e-5), "{:?}", r.states.last());
    }
}
