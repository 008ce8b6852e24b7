//! Certified against observed stability of the wing's design over h(0) × α(0):
//! `cargo run --release --example stability_region -- [points per axis] [grid points] [h max]
//! [α max]` designs as the main job (CNO, largest decay rate), maps the slice
//! h(0) ∈ [−0.05, 0.05] m × α(0) ∈ [−1.2, 1.2] rad by default (ḣ(0) = α̇(0) = 0, observer from 0,
//! 21 × 21 initial states), prints the counts and the
//! certified scale of the paper's x(0), and writes `out/wing/region.{png,svg,json}`.

use tpkit::lmi::InvariantSettings;
use tpkit::studies::region::{RegionSettings, SliceAxis, wing_region};
use tpkit::study::{WingStudySettings, run_wing_study};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let points: usize = args.first().map_or(Ok(21), |g| g.parse())?;
    let grid: usize = args.get(1).map_or(Ok(102), |g| g.parse())?;
    let h_max: f64 = args.get(2).map_or(Ok(0.05), |g| g.parse())?;
    let alpha_max: f64 = args.get(3).map_or(Ok(1.2), |g| g.parse())?;
    let s = WingStudySettings { grid_points: grid, ..Default::default() };
    let (rep, art) = run_wing_study(&WingStudySettings { t_final: 0.01, ..s.clone() }, &mut |_, _| {})?;
    println!("design: {} hull, controller rate {:.3} 1/s ({})", s.hull, rep.lmi.controller_decay_rate, rep.lmi.status.name());
    let region = RegionSettings {
        axes: [SliceAxis { state: 0, range: (-h_max, h_max), points }, SliceAxis { state: 1, range: (-alpha_max, alpha_max), points }],
        base: None,
        convergence: s.settling_band,
        invariant: InvariantSettings::default(),
    };
    let (map, (status, beta)) = wing_region(&art, &s, &region)?;
    let c = map.counts;
    println!("certificate: {} (corner scale {:.4})", map.certificate.name(), map.corner_scale);
    println!(
        "{} initial states: {} certified, {} observed to converge, {} certified but not converged",
        c.points, c.certified, c.converged, c.certified_not_converged
    );
    println!("paper's x(0) = {:?}: certified up to {:.4} times it ({})", s.initial_state, beta, status.name());
    let out = std::path::Path::new("out").join("wing");
    std::fs::create_dir_all(&out)?;
    std::fs::write(out.join("region.json"), serde_json::to_string_pretty(&map)?)?;
    println!("wrote {}", out.join("region.json").display());
    let title = format!("Wing, {} hull: certified vs observed, h(0) x alpha(0)", s.hull);
    for f in tpkit::figures::stability_region(&map, ["h(0) [m]", "alpha(0) [rad]"], &title, &out.join("region"))? {
        println!("wrote {}", f.display());
    }
    Ok(())
}
