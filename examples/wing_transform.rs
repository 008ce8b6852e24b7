//! TP model transformation of the aeroelastic wing's qLPV model on the paper's 102⁴ grid.
//!
//! `cargo run --release --example wing_transform [-- --no-mask] [-- --points N]`
//!
//! With the dependency mask (default) each entry is sampled only over its own parameters; with
//! `--no-mask` the full grid is streamed slab by slab (the black-box path).
use std::time::Instant;
use tpkit::core::{Domain, Grid, HosvdSettings, MaskSource, TransformSettings, tp_transform};
use tpkit::sim::AeroelasticWing;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let no_mask = args.iter().any(|a| a == "--no-mask");
    let points: usize =
        args.iter().position(|a| a == "--points").and_then(|i| args.get(i + 1)).map(|s| s.parse().expect("--points N")).unwrap_or(102);
    let wing = AeroelasticWing::default().qlpv();
    let omega = Domain::new(&[(14.0, 25.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]).unwrap();
    let grid = Grid::equidistant(&omega, &[points; 4]).unwrap();
    let settings = TransformSettings {
        hosvd: HosvdSettings { mask: if no_mask { MaskSource::None } else { MaskSource::Model }, ..Default::default() },
        ..Default::default()
    };
    let t = Instant::now();
    let (tp, report) = tp_transform(&wing, &grid, &settings).expect("transform");
    let dt = t.elapsed();
    println!("grid {:?}, mask {:?}, {} dependency groups", report.grid, report.mask, report.groups);
    for (n, s) in report.singular_values.iter().enumerate() {
        let kept = &s[..report.ranks[n]];
        let next = s.get(report.ranks[n]).copied().unwrap_or(0.0);
        println!("mode {n}: rank {}  σ = {:?}  (first discarded {:.3e})", report.ranks[n], kept, next);
    }
    println!("vertices: {}", tp.vertex_count());
    if let Some(a) = &report.accuracy {
        println!(
            "accuracy on {} random points: interpolated max {:.3e}, exact (eq. 10) max {:?}, max |S| {:.3e}",
            a.points, a.max_abs_interpolated, a.max_abs_exact, a.max_abs_model
        );
    }
    println!("HOSVD {:.3} s, accuracy {:.3} s, total {:.3} s", report.hosvd_seconds, report.accuracy_seconds, dt.as_secs_f64());
}
