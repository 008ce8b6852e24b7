//! One 5 s closed-loop run of the wing at dt = 10⁻⁴ (the `pipeline` bench's run: the main job's
//! design at α = 2, true-state scheduling), alone in the function `run`, for an instruction count
//! that does not depend on how busy the machine is:
//!
//! ```text
//! cargo build --release --example closed_loop_run
//! valgrind --tool=callgrind --toggle-collect='closed_loop_run::run' target/release/examples/closed_loop_run
//! ```
//! (the `Collected` line). Prints the final state.
use tpkit::sim::{AeroelasticWing, ObserverController, Response, Scheduling, SimSettings, WingPlant, simulate};
use tpkit::study::{DecayChoice, WingStudySettings, run_wing_study};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let s = WingStudySettings { decay: DecayChoice::Fixed(2.0), t_final: 0.1, ..Default::default() };
    let (_, art) = run_wing_study(&s, &mut |_, _| {})?;
    let (Some(f), Some(k)) = (&art.design.controller.gains, &art.design.observer.gains) else {
        return Err("the design has no gains".into());
    };
    let c: Vec<Vec<f64>> = AeroelasticWing::c_matrix().iter().map(|r| r.to_vec()).collect();
    let mut ctrl = ObserverController::<4, 1, 2>::new(&art.model, Some(&c), f, k)?;
    let plant = WingPlant { wing: AeroelasticWing::default(), speed: 20.0 };
    let settings = SimSettings { scheduling: Scheduling::TrueState, record_every: 100, ..Default::default() };
    let r = run(&plant, &mut ctrl, &settings)?;
    println!("{:?}: final state {:?}", r.status, r.states.last());
    Ok(())
}

/// The run alone (what the instruction count covers).
#[inline(never)]
fn run(plant: &WingPlant, ctrl: &mut ObserverController<'_, 4, 1, 2>, settings: &SimSettings) -> Result<Response, tpkit::sim::SimError> {
    simulate(plant, ctrl, &[0.01, 0.1, 0.0, 0.0], settings)
}
