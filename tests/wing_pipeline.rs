//! The wing study end to end on a coarse grid: ranks, verified LMIs, converging closed loops.

use tpkit::study::{DecayChoice, WingStudySettings, run_wing_study};

#[test]
fn coarse_grid_pipeline_converges_in_both_scheduling_modes() {
    let s = WingStudySettings { grid_points: 22, t_final: 4.0, decay: DecayChoice::Largest { tol: 0.1, max: 20.0 }, ..Default::default() };
    let (rep, art) = run_wing_study(&s, &mut |_, _| {}).unwrap();
    assert_eq!(rep.transform.ranks, vec![3, 2, 2, 2]);
    assert_eq!(rep.vertices, 24);
    assert!(rep.lmi.status.is_feasible());
    assert!(art.design.controller.solution.verification.passed && art.design.observer.solution.verification.passed);
    // 24 vertex blocks, the normalisation and 24 bound blocks per problem, and the pairs that are
    // not implied by their vertices: B(p) depends on the airspeed alone, so the 3 × 8 vertices
    // form 3 classes of one B and 3 · C(8, 2) = 84 of the 276 pairs are implied (192 left); the
    // observer's C is constant, so all of its pairs are.
    assert_eq!((rep.lmi.controller.blocks, rep.lmi.observer.blocks), (24 + 192 + 1 + 24, 24 + 1 + 24));
    // The vertex closed loops decay at least at the designed rate.
    assert!(rep.lmi.controller.vertex_abscissa.unwrap() <= -rep.lmi.controller_decay_rate + 1e-6);
    assert!(rep.lmi.observer.vertex_abscissa.unwrap() <= -rep.lmi.observer_decay_rate + 1e-6);
    assert!(rep.lmi.controller_decay_rate > 1.0, "decay rate {}", rep.lmi.controller_decay_rate);
    for (m, r) in rep.metrics.iter().zip(&art.responses) {
        assert!(m.completed(), "{:?}", m.status);
        assert!(m.pitch.as_ref().unwrap().settling_time.unwrap() < 2.0 && m.plunge.as_ref().unwrap().settling_time.unwrap() < 3.0, "{m:?}");
        let last = r.states.last().unwrap();
        assert!(last.iter().all(|v| v.abs() < 1e-6), "final state {last:?}");
        // The estimate converges to the state.
        let est = r.estimates.last().unwrap();
        assert!(last.iter().zip(est).all(|(a, b)| (a - b).abs() < 1e-6));
    }
    // The report serialises with the promised top-level fields.
    let json: serde_json::Value = serde_json::to_value(&rep).unwrap();
    for key in ["settings", "vertices", "transform", "hull", "lmi", "metrics", "timings"] {
        assert!(json.get(key).is_some(), "report.json lacks `{key}`");
    }
    // Each fact once: grid, ranks and singular values live in `transform` only.
    for key in ["grid", "ranks", "singular_values"] {
        assert!(json.get(key).is_none(), "report.json repeats `{key}` at the top level");
        assert!(json["transform"].get(key).is_some(), "report.json lacks `transform.{key}`");
    }
    assert!(json["metrics"][0].get("completed").is_none(), "`completed` repeats `status`");
    assert_eq!(json["metrics"][0]["status"], serde_json::json!("Completed"));
}

#[test]
fn bad_study_settings_are_errors() {
    use tpkit::Error;
    let err = |s: &WingStudySettings| run_wing_study(s, &mut |_, _| {}).map(|_| ()).unwrap_err();
    match err(&WingStudySettings { speed: 30.0, grid_points: 6, ..Default::default() }) {
        Error::Settings(m) => assert!(m.contains("speed 30 m/s is outside"), "{m}"),
        e => panic!("speed outside Ω: {e}"),
    }
    match err(&WingStudySettings { observer_factor: -1.0, grid_points: 6, ..Default::default() }) {
        Error::Settings(m) => assert!(m.contains("observer_factor must be positive"), "{m}"),
        e => panic!("observer_factor: {e}"),
    }
    let s = WingStudySettings { domain: [(25.0, 14.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)], grid_points: 6, ..Default::default() };
    match err(&s) {
        Error::Core(tpkit::core::CoreError::InvalidInterval { axis: 0, lower, upper }) => assert_eq!((lower, upper), (25.0, 14.0)),
        e => panic!("inverted interval: {e}"),
    }
}

#[test]
fn exact_weight_scheduling_converges() {
    // Exact weights (eq. 10) leave [0, 1] for |v| < 0.025, where the friction peak lies between
    // the grid nodes: no polytopic guarantee there, but the loop must still converge.
    let s = WingStudySettings { grid_points: 22, t_final: 5.0, decay: DecayChoice::Fixed(1.5), exact_weights: true, ..Default::default() };
    let (rep, art) = run_wing_study(&s, &mut |_, _| {}).unwrap();
    for (m, r) in rep.metrics.iter().zip(&art.responses) {
        assert!(m.completed(), "{:?}", m.status);
        assert!(r.states.last().unwrap().iter().all(|v| v.abs() < 1e-5), "{:?}", r.states.last());
    }
}

#[test]
fn leaving_the_domain_is_its_own_status() {
    use tpkit::sim::{AeroelasticWing, ObserverController, SimSettings, SimStatus, WingPlant, simulate};
    let s = WingStudySettings { grid_points: 22, t_final: 0.5, ..Default::default() };
    let (rep, art) = run_wing_study(&s, &mut |_, _| {}).unwrap();
    assert!(rep.lmi.status.is_feasible());
    let c: Vec<Vec<f64>> = AeroelasticWing::c_matrix().iter().map(|r| r.to_vec()).collect();
    let mut ctrl = ObserverController::<4, 1, 2>::new(
        &art.model,
        Some(&c),
        art.design.controller.gains.as_ref().unwrap(),
        art.design.observer.gains.as_ref().unwrap(),
    )
    .unwrap();
    let plant = WingPlant { wing: AeroelasticWing::default(), speed: 20.0 };
    // α(0) = 0.15 rad lies beyond Ω's ±0.1: the run stops at once, with the parameters it saw.
    let x0 = [0.01, 0.15, 0.0, 0.0];
    let r = simulate(&plant, &mut ctrl, &x0, &SimSettings { t_final: 0.5, stop_outside_domain: true, ..Default::default() }).unwrap();
    match &r.status {
        SimStatus::LeftDomain { time, params } => {
            assert!(*time >= 0.0 && *time < 0.5);
            assert!((params[1] - 0.15).abs() < 1e-12, "{params:?}");
            // U, α, ḣ, α̇: one of the state parameters is outside its interval.
            let bounds = [(14.0, 25.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)];
            assert!(params.iter().zip(bounds).any(|(p, (lo, hi))| *p < lo || *p > hi), "{params:?}");
        }
        other => panic!("expected LeftDomain, got {other:?}"),
    }
    assert!(!r.success());
}

/// The fixed-size loop blends the wing's vertex data mode by mode and keeps the airspeed mode's
/// contraction (U is a constant of the run): the trajectory must be the direct Σ_r w_r M_r blend's
/// (a weight source without the tensor-product structure takes that path) to rounding.
#[test]
fn the_mode_by_mode_blend_reproduces_the_direct_blend() {
    use tpkit::sim::{AeroelasticWing, ObserverController, Scheduling, SimSettings, TpScheduler, VertexWeights, WingPlant, simulate};
    struct Direct(TpScheduler);
    impl VertexWeights for Direct {
        fn nparams(&self) -> usize {
            self.0.nparams()
        }
        fn vertex_count(&self) -> usize {
            self.0.vertex_count()
        }
        fn vertex_weights(&mut self, p: &[f64], out: &mut [f64]) -> bool {
            self.0.vertex_weights(p, out)
        }
    }
    let s = WingStudySettings { grid_points: 22, decay: DecayChoice::Fixed(2.0), t_final: 0.01, guarantee: false, ..Default::default() };
    let (_, art) = run_wing_study(&s, &mut |_, _| {}).unwrap();
    let (f, k) = (art.design.controller.gains.clone().unwrap(), art.design.observer.gains.clone().unwrap());
    let cr: Vec<Vec<f64>> = AeroelasticWing::c_matrix().iter().map(|r| r.to_vec()).collect();
    let plant = WingPlant { wing: AeroelasticWing::default(), speed: 20.0 };
    for scheduling in [Scheduling::TrueState, Scheduling::Estimated] {
        let ss = SimSettings { scheduling, t_final: 3.0, record_every: 1, ..Default::default() };
        let mut by_mode = ObserverController::<4, 1, 2>::new(&art.model, Some(&cr), &f, &k).unwrap();
        let direct = ObserverController::<4, 1, 2>::new(&art.model, Some(&cr), &f, &k).unwrap();
        let mut direct = direct.with_weights(Box::new(Direct(TpScheduler::new(&art.model)))).unwrap();
        let a = simulate(&plant, &mut by_mode, &[0.01, 0.1, 0.0, 0.0], &ss).unwrap();
        let b = simulate(&plant, &mut direct, &[0.01, 0.1, 0.0, 0.0], &ss).unwrap();
        assert!(a.success() && b.success() && a.time.len() == 30_001);
        let mut worst = 0.0f64;
        for i in 0..4 {
            let (xa, xb) = (a.state(i), b.state(i));
            let scale = xb.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            worst = worst.max(xa.iter().zip(&xb).fold(0.0f64, |m, (u, v)| m.max((u - v).abs())) / scale);
        }
        let (ua, ub) = (a.input(0), b.input(0));
        let uscale = ub.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        worst = worst.max(ua.iter().zip(&ub).fold(0.0f64, |m, (u, v)| m.max((u - v).abs())) / uscale);
        assert!(worst <= 1e-9, "{scheduling:?}: largest difference {worst:.3e} of the signal's range");
        eprintln!("{scheduling:?}: mode-by-mode vs direct blend, largest difference {worst:.3e} of the range");
    }
}
