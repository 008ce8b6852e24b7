//! The largest controller decay rate of the wing's vertex systems, per hull, by the certified-rate
//! search and by bisection on the verified design (both to 10⁻³ s⁻¹), with solves and wall time.
//!
//! `cargo run --release --example decay_search [-- --points N]`
use std::time::Instant;
use tpkit::core::hull::{HullKind, HullSettings, convex_hull};
use tpkit::core::{Domain, Grid, TransformSettings, tp_transform};
use tpkit::lmi::{ControllerSettings, DecaySearchSettings, DecayTarget, DesignPart, PolytopicSystem, SearchMethod, max_decay_rate};
use tpkit::sim::AeroelasticWing;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let points: usize =
        args.iter().position(|a| a == "--points").and_then(|i| args.get(i + 1)).map(|s| s.parse().expect("--points N")).unwrap_or(102);
    let omega = Domain::new(&[(14.0, 25.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]).expect("Ω");
    let grid = Grid::equidistant(&omega, &[points; 4]).expect("grid");
    let (tp, _) = tp_transform(&AeroelasticWing::default().qlpv(), &grid, &TransformSettings::default()).expect("transform");
    let c = AeroelasticWing::c_matrix();
    let c = faer::Mat::from_fn(2, 4, |i, j| c[i][j]);
    println!("wing {points}^4, controller (feasibility objective), tolerance 1e-3 1/s, search range [0, 8]");
    println!(
        "{:<6} {:>12} {:>8} {:>9}   {:>12} {:>8} {:>9}",
        "hull", "margin rate", "solves", "time [s]", "bisect rate", "solves", "time [s]"
    );
    for hull in [HullKind::Cno, HullKind::Snnn, HullKind::Irno, HullKind::Ino, HullKind::Mvs, HullKind::Box] {
        let (cvx, _) = convex_hull(&tp, &[HullSettings::of(hull.clone())]).expect("hull");
        let sys = PolytopicSystem::from_tp(&cvx, 4, 1, Some(&c)).expect("vertex systems");
        let run = |method| {
            let t = Instant::now();
            let s = DecaySearchSettings { tol: 1e-3, max_rate: 8.0, method, ..Default::default() };
            let r = max_decay_rate(&sys, &DecayTarget::StateFeedback(ControllerSettings::default()), &s).expect("search");
            let solves: usize = r.report.steps.iter().filter(|s| s.part == DesignPart::Controller).map(|s| s.solves).sum();
            (r.report.decay_rate.unwrap_or(f64::NAN), solves, t.elapsed().as_secs_f64())
        };
        let (m, b) = (run(SearchMethod::Margin), run(SearchMethod::Bisection));
        println!("{:<6} {:>12.5} {:>8} {:>9.2}   {:>12.5} {:>8} {:>9.2}", hull.to_string(), m.0, m.1, m.2, b.0, b.1, b.2);
    }
}
