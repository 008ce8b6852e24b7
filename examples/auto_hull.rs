//! The hull chosen by the decay rate (`hull(tp, "auto")`) on the wing and on the TORA example of
//! issue 19: the vertex spread of the main kinds, every candidate scored, the choice, and the
//! gridded bound no hull can beat.
//!
//! `cargo run --release --example auto_hull [-- --points N --system wing|tora]`
use std::time::Instant;
use tpkit::core::hull::{HullChoiceSettings, HullKind, HullSettings, convex_hull};
use tpkit::core::{Domain, Grid, TransformSettings, tp_transform};
use tpkit::hull_choice::{HullObjective, auto_hull};
use tpkit::lmi::{DecayObjective, DecaySearchSettings};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let get = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned();
    let system = get("--system").unwrap_or_else(|| "wing".into());
    let (tp, max_rate) = match system.as_str() {
        "wing" => {
            let points: usize = get("--points").map_or(102, |s| s.parse().expect("--points N"));
            let omega = Domain::new(&[(14.0, 25.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]).expect("Ω");
            let grid = Grid::equidistant(&omega, &[points; 4]).expect("grid");
            (tp_transform(&tpkit::sim::AeroelasticWing::default().qlpv(), &grid, &TransformSettings::default()).expect("transform").0, 8.0)
        }
        "tora" => {
            let points: usize = get("--points").map_or(201, |s| s.parse().expect("--points N"));
            let omega = Domain::new(&[(-std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_4), (-0.5, 0.5)]).expect("Ω");
            let grid = Grid::equidistant(&omega, &[points; 2]).expect("grid");
            (tp_transform(&tpkit::studies::systems::tora().qlpv, &grid, &TransformSettings::default()).expect("transform").0, 5.0)
        }
        other => panic!("--system wing|tora, not {other}"),
    };
    println!("vertex spread per mode (vertex systems' range / sampled systems' range; warning above 3):");
    for kind in [HullKind::Snnn, HullKind::Irno, HullKind::Cno, HullKind::Mvs] {
        let (_, diags) = convex_hull(&tp, &[HullSettings::of(kind.clone())]).expect("hull");
        let spreads: Vec<String> = diags.iter().map(|d| format!("{:.2}", d.vertex_spread.unwrap_or(f64::NAN))).collect();
        println!("  {:<5} {}", kind.to_string(), spreads.join("  "));
    }
    let t = Instant::now();
    let mut d = DecayObjective::new(4, 1);
    d.search = DecaySearchSettings { tol: 1e-3, max_rate, ..Default::default() };
    let auto = auto_hull(&tp, &mut HullObjective::DecayRate(Box::new(d)), &HullChoiceSettings::default(), true).expect("auto hull");
    println!("{system}: ranks {:?}; {} candidates scored in {:.1} s", tp.ranks(), auto.choice.candidates.len(), t.elapsed().as_secs_f64());
    println!("{:<10} {:>9} {:>12}  options per mode", "stage", "vertices", "decay rate");
    for c in &auto.choice.candidates {
        let modes: Vec<String> = c.modes.iter().map(ToString::to_string).collect();
        let v = c.value.map_or("infeasible".to_string(), |v| format!("{v:.4}"));
        println!("{:<10} {:>9} {v:>12}  {}", c.stage, c.vertices, modes.join(" | "));
    }
    for r in &auto.choice.refused {
        println!("refused: mode {} {}: {}", r.mode, r.option, r.reason);
    }
    let modes: Vec<String> = auto.choice.modes.iter().map(ToString::to_string).collect();
    println!("chosen: {} → decay rate {:.4} s⁻¹", modes.join(" | "), auto.choice.value);
    for b in &auto.bounds {
        let rate = b.rate.map_or("infeasible".to_string(), |r| format!("{r:.4}"));
        let refused = b.refused.map_or("none".to_string(), |r| format!("{r:.4}"));
        println!(
            "gridded bound along mode {} ({} frozen systems, {} solves): verified {rate}, refused {refused} s⁻¹ — gap to the choice ≤ {:.4}",
            b.mode,
            b.points,
            b.solves,
            b.refused.unwrap_or(f64::NAN) - auto.choice.value
        );
    }
}
