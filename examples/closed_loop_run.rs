//! One 5 s closed-loop run of the wing at dt = 10⁻⁴ (the `pipeline` bench's run: the main job's
//! design at α = 2, true-state scheduling), alone in the function `run`, for an instruction count
//! that does not depend on how busy the machine is:
//!
//! ```text
//! cargo build --release --example closed_loop_run
//! valgrind --tool=callgrind --toggle-collect='closed_loop_run::run' target/release/examples/closed_loop_run
//! ```
//! (the `Collected` line). Prints the final state. With the argument `step` the run holds the
//! weights over each step ([`WeightUpdate::PerStep`]) and the example also prints how far that
//! run is from the every-stage one: the largest gap of each state and estimate over the recorded
//! points, relative to the signal's peak in the every-stage run (that reference run is outside
//! `run`, so it is not counted).
use tpkit::sim::{AeroelasticWing, ObserverController, Response, Scheduling, SimSettings, WeightUpdate, WingPlant, simulate};
use tpkit::study::{DecayChoice, WingStudySettings, run_wing_study};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let weight_update = match std::env::args().nth(1).as_deref() {
        None | Some("stage") => WeightUpdate::EveryStage,
        Some("step") => WeightUpdate::PerStep,
        Some(other) => return Err(format!("unknown weight update {other:?}: stage or step").into()),
    };
    let s = WingStudySettings { decay: DecayChoice::Fixed(2.0), t_final: 0.1, ..Default::default() };
    let (_, art) = run_wing_study(&s, &mut |_, _| {})?;
    let (Some(f), Some(k)) = (&art.design.controller.gains, &art.design.observer.gains) else {
        return Err("the design has no gains".into());
    };
    let c: Vec<Vec<f64>> = AeroelasticWing::c_matrix().iter().map(|r| r.to_vec()).collect();
    let mut ctrl = ObserverController::<4, 1, 2>::new(&art.model, Some(&c), f, k)?;
    let plant = WingPlant { wing: AeroelasticWing::default(), speed: 20.0 };
    let settings = SimSettings { scheduling: Scheduling::TrueState, record_every: 100, weight_update, ..Default::default() };
    let r = run(&plant, &mut ctrl, &settings)?;
    println!("{:?}: final state {:?}", r.status, r.states.last());
    if weight_update == WeightUpdate::PerStep {
        let every = SimSettings { weight_update: WeightUpdate::EveryStage, ..settings };
        let reference = simulate(&plant, &mut ctrl, &[0.01, 0.1, 0.0, 0.0], &every)?;
        let names = ["h", "alpha", "hdot", "alphadot"];
        for (what, a, b) in [("x", &r.states, &reference.states), ("x_hat", &r.estimates, &reference.estimates)] {
            let gaps: Vec<String> = (0..4)
                .map(|i| {
                    let peak = b.iter().map(|v| v[i].abs()).fold(0.0, f64::max);
                    let gap = a.iter().zip(b).map(|(x, y)| (x[i] - y[i]).abs()).fold(0.0, f64::max);
                    format!("{} {:.2e}", names[i], gap / peak)
                })
                .collect();
            println!("held weights against every stage, {what}: {} (of each peak)", gaps.join(", "));
        }
    }
    Ok(())
}

/// The run alone (what the instruction count covers).
#[inline(never)]
fn run(plant: &WingPlant, ctrl: &mut ObserverController<'_, 4, 1, 2>, settings: &SimSettings) -> Result<Response, tpkit::sim::SimError> {
    simulate(plant, ctrl, &[0.01, 0.1, 0.0, 0.0], settings)
}
