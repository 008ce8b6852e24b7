//! Fault injection: inputs that used to abort, panic or answer silently wrong now give a typed
//! error or a correct result (issue: no abort, no silent wrong answer). Items are the issue's.

use tpkit::core::{CoreError, Domain, Grid, Spacing};
use tpkit::lmi::{LmiError, PolytopicSystem};
use tpkit::sim::{SimError, SimSettings};

/// A converged design on a coarse wing grid, with its controller, for the simulation faults.
fn wing_loop() -> (tpkit::study::StudyArtifacts, Vec<Vec<f64>>) {
    let s = tpkit::study::WingStudySettings {
        grid_points: 14,
        t_final: 0.01,
        decay: tpkit::study::DecayChoice::Fixed(1.0),
        ..Default::default()
    };
    let (_, art) = tpkit::study::run_wing_study(&s, &mut |_, _| {}).unwrap();
    let c = tpkit::sim::AeroelasticWing::c_matrix().iter().map(|r| r.to_vec()).collect();
    (art, c)
}

fn run(settings: &SimSettings) -> Result<tpkit::sim::Response, SimError> {
    let (art, c) = wing_loop();
    let mut ctrl = tpkit::sim::ObserverController::<4, 1, 2>::new(
        &art.model,
        Some(&c),
        art.design.controller.gains.as_ref().unwrap(),
        art.design.observer.gains.as_ref().unwrap(),
    )
    .unwrap();
    let plant = tpkit::sim::WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    tpkit::sim::simulate(&plant, &mut ctrl, &[0.01, 0.1, 0.0, 0.0], settings)
}

#[test]
fn item1_a_huge_horizon_is_refused_not_an_abort() {
    // Regression: t_final = 1e9 reserved 8·10¹² bytes up front and aborted the process.
    let e = run(&SimSettings { t_final: 1e9, record_every: 1, ..Default::default() }).unwrap_err();
    assert!(matches!(&e, SimError::TooLarge { unit: "steps", .. }), "{e}");
    let e = run(&SimSettings { t_final: 1e4, dt: 1e-4, record_every: 1, ..Default::default() }).unwrap_err();
    match &e {
        SimError::TooLarge { unit: "bytes", hint, .. } => assert!(hint.contains("record_every"), "{e}"),
        other => panic!("expected TooLarge bytes, got {other}"),
    }
    // The same horizon recording every 10⁵-th step is fine to ask for (not run here).
}

#[test]
fn item5_a_grid_that_does_not_span_the_domain_is_refused() {
    let omega = Domain::new(&[(-1.0, 1.0)]).unwrap();
    let e = Grid::new(&omega, &[Spacing::Custom(vec![-0.5, 0.0, 0.5])]).unwrap_err();
    assert!(matches!(e, CoreError::GridOutsideDomain { axis: 0, .. }), "{e}");
    // End points within rounding of the interval's are snapped onto them.
    let g = Grid::new(&omega, &[Spacing::Custom(vec![-1.0 + 1e-15, 0.0, 1.0 - 1e-15])]).unwrap();
    assert_eq!(g.axis(0).points(), &[-1.0, 0.0, 1.0]);
}

#[test]
fn item6_zero_states_are_a_shape_error() {
    let e = PolytopicSystem::new(vec![faer::Mat::zeros(0, 0)], vec![faer::Mat::zeros(0, 1)], vec![faer::Mat::zeros(1, 0)]).unwrap_err();
    assert!(matches!(e, LmiError::Shape { .. }), "{e}");
}

#[test]
fn item8_the_run_ends_exactly_at_t_final() {
    // Regression: t_final = 1.5e-4 with dt = 1e-4 stopped at 1e-4.
    let r = run(&SimSettings { t_final: 1.5e-4, dt: 1e-4, record_every: 1, ..Default::default() }).unwrap();
    assert_eq!(*r.time.last().unwrap(), 1.5e-4);
    assert_eq!(r.time.len(), 3);
    // A horizon shorter than one step is one shortened step.
    let r = run(&SimSettings { t_final: 5e-5, dt: 1e-4, record_every: 1, ..Default::default() }).unwrap();
    assert_eq!(r.time, vec![0.0, 5e-5]);
}
