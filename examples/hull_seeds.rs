//! How much the stochastic hulls (CNO, MVS) depend on their seed: on the TORA model of issue 19
//! (Ω = ±45° × ±0.5, 201² grid, ranks [5, 2]), per seed, the hull's objective (CNO's ‖·‖_h, MVS's
//! volume), the optimiser's evaluations, the wall time and the largest verified state-feedback
//! decay rate of the vertex systems.
//!
//! `cargo run --release --example hull_seeds [-- --seeds N --points M]`
use std::time::Instant;
use tpkit::core::hull::{HullKind, HullSettings, convex_hull};
use tpkit::core::{Domain, Grid, TransformSettings, tp_transform};
use tpkit::lmi::{ControllerSettings, DecaySearchSettings, DecayTarget, PolytopicSystem, max_decay_rate};

fn arg(args: &[String], name: &str, default: usize) -> usize {
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).map(|s| s.parse().expect("a number")).unwrap_or(default)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (seeds, points) = (arg(&args, "--seeds", 8) as u64, arg(&args, "--points", 201));
    let tora = tpkit::studies::systems::tora();
    let omega = Domain::new(&[(-std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_4), (-0.5, 0.5)]).expect("Ω");
    let grid = Grid::equidistant(&omega, &[points; 2]).expect("grid");
    let (tp, rep) = tp_transform(&tora.qlpv, &grid, &TransformSettings::default()).expect("transform");
    println!("TORA on ±45° × ±0.5, {points}² grid, ranks {:?}", rep.ranks);
    println!("{:<5} {:>5} {:>14} {:>10} {:>9} {:>12} {:>7}", "hull", "seed", "objective", "evals", "time [s]", "decay rate", "failed");
    for kind in [HullKind::Cno, HullKind::Mvs] {
        let mut rates = Vec::new();
        for seed in 0..seeds {
            let t = Instant::now();
            let (cvx, diags) = convex_hull(&tp, &[HullSettings { kind: kind.clone(), seed, ..Default::default() }]).expect("hull");
            let time = t.elapsed().as_secs_f64();
            let d = &diags[0];
            // Recomputed from the weights' column maxima (CNO, h = 4) and the simplex's volume (MVS).
            let objective = match kind {
                HullKind::Mvs => d.volume.unwrap_or(f64::NAN),
                _ => d.column_max.iter().map(|m| (-m.ln()).powi(4)).sum::<f64>().powf(0.25),
            };
            let sys = PolytopicSystem::from_tp(&cvx, 4, 1, Some(&tora.c)).expect("vertex systems");
            let s = DecaySearchSettings { tol: 1e-3, max_rate: 5.0, ..Default::default() };
            let rate = max_decay_rate(&sys, &DecayTarget::StateFeedback(ControllerSettings::default()), &s)
                .ok()
                .and_then(|r| r.report.decay_rate)
                .unwrap_or(f64::NAN);
            rates.push(rate);
            let failed = d.spread.as_ref().map_or(0, |s| s.failed);
            println!("{:<5} {seed:>5} {objective:>14.6e} {:>10} {time:>9.3} {rate:>12.5} {failed:>7}", kind.to_string(), d.iterations);
        }
        let best = rates.iter().copied().filter(|r| r.is_finite()).fold(f64::NEG_INFINITY, f64::max);
        let worst = rates.iter().copied().fold(f64::INFINITY, |a, r| if r.is_finite() { a.min(r) } else { f64::NEG_INFINITY });
        println!("{kind}: decay rate over {seeds} seeds: best {best:.5}, worst {worst:.5}, seed 0 {:.5}", rates[0]);
    }
}
