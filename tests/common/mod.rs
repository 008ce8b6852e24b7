//! Fixtures shared by the end-to-end tests.

use tpkit::sim::{Response, SimError, SimSettings};
use tpkit::study::StudyArtifacts;

/// A converged design on a coarse wing grid (14⁴, decay rate 1).
pub fn coarse_wing_design() -> StudyArtifacts {
    let s = tpkit::study::WingStudySettings {
        grid_points: 14,
        t_final: 0.01,
        decay: tpkit::study::DecayChoice::Fixed(1.0),
        ..Default::default()
    };
    tpkit::study::run_wing_study(&s, &mut |_, _| {}).unwrap().1
}

/// The wing's closed loop under `art`'s design at U = 20 m/s from the paper's initial state.
pub fn simulate_wing_loop(art: &StudyArtifacts, settings: &SimSettings) -> Result<Response, SimError> {
    let c: Vec<Vec<f64>> = tpkit::sim::AeroelasticWing::c_matrix().iter().map(|r| r.to_vec()).collect();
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
