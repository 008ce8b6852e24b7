//! How much CNO and MVS depend on their seed, at full sizes (issue 19): for seeded random weight
//! sets (r = 2–6, M = 50–300, smooth curves and point clouds, 1 ∈ span U as after a HOSVD) and the
//! TORA and wing modes, the default's objective (CNO's ‖·‖_h, MVS's volume) against the best of
//! 32 seeds, the share of cases within 1 %, and the time per hull.
//!
//! `cargo bench --bench hull_robustness [-- --cases N --seeds S]`
use std::time::Instant;
use tpkit::core::hull::{HullKind, HullSettings, hull};
use tpkit::core::rng::SplitMix64;
use tpkit::core::{Domain, Grid, TransformSettings, tp_transform};

/// A seeded random weighting matrix: [1, f₁ … f_{r−1}] orthonormalised, with fⱼ smooth random
/// curves of t ∈ [0, 1] (`curve`) or Gaussian point clouds.
fn random_weights(rng: &mut SplitMix64, m: usize, r: usize, curve: bool) -> faer::Mat<f64> {
    let coeffs: Vec<f64> = (0..r * 8).map(|_| rng.normal()).collect();
    let cloud: Vec<f64> = (0..m * r).map(|_| rng.normal()).collect();
    faer::Mat::from_fn(m, r, |i, j| {
        if j == 0 {
            return 1.0;
        }
        if !curve {
            return cloud[i * r + j];
        }
        let t = i as f64 / (m - 1) as f64;
        (0..4).map(|l| coeffs[j * 8 + 2 * l] * ((l + 1) as f64 * t + coeffs[j * 8 + 2 * l + 1]).sin()).sum()
    })
    .qr()
    .compute_thin_Q()
}

fn objective(u: faer::MatRef<'_, f64>, kind: &HullKind, seed: u64) -> (f64, f64) {
    let t = Instant::now();
    let h = match hull(u, &HullSettings { kind: kind.clone(), seed, ..Default::default() }) {
        Ok(h) => h,
        Err(e) => {
            let s = u.singular_values().unwrap();
            panic!("seed {seed} {kind} on {}x{}: {e:?}; sv {:?}", u.nrows(), u.ncols(), s);
        }
    };
    (h.diagnostics.objective.expect("an optimised hull reports its objective"), t.elapsed().as_secs_f64())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str, default: usize| {
        args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).map(|s| s.parse().expect("a number")).unwrap_or(default)
    };
    let (cases, seeds) = (arg("--cases", 40), arg("--seeds", 32) as u64);
    // (name, weights, in the range r = 2–5 or a named model)
    let mut sets: Vec<(String, faer::Mat<f64>)> = Vec::new();
    let mut rng = SplitMix64::new(2026);
    for c in 0..cases {
        let r = 2 + c % 5;
        let m = 50 + (rng.uniform() * 250.0) as usize;
        let curve = c % 2 == 0;
        sets.push((format!("random r={r} M={m} {}", if curve { "curve" } else { "cloud" }), random_weights(&mut rng, m, r, curve)));
    }
    let tora = tpkit::studies::systems::tora();
    let omega = Domain::new(&[(-std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_4), (-0.5, 0.5)]).expect("Ω");
    let (tp, _) =
        tp_transform(&tora.qlpv, &Grid::equidistant(&omega, &[201, 201]).expect("grid"), &TransformSettings::default()).expect("TORA");
    sets.push(("TORA mode 0 (r=5, M=201)".into(), tp.weights(0).to_owned()));
    let omega = Domain::new(&[(14.0, 25.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]).expect("Ω");
    let wing = tpkit::sim::AeroelasticWing::default().qlpv();
    let (tp, _) = tp_transform(&wing, &Grid::equidistant(&omega, &[102; 4]).expect("grid"), &TransformSettings::default()).expect("wing");
    sets.push(("wing mode U (r=3, M=102)".into(), tp.weights(0).to_owned()));
    println!("{:<32} {:<4} {:>14} {:>14} {:>9} {:>10}", "weights", "hull", "default", "best of seeds", "ratio", "time [ms]");
    for kind in [HullKind::Cno, HullKind::Mvs] {
        // [issue's range (r = 2–5, TORA, wing), r = 6]: (within, total, worst ratio)
        let mut tally = [(0usize, 0usize, 1.0f64); 2];
        let mut times = Vec::new();
        for (name, u) in &sets {
            let (default, time) = objective(u.as_ref(), &kind, 0);
            times.push(time);
            let best = (1..seeds).map(|s| objective(u.as_ref(), &kind, s).0).fold(default, f64::min);
            // Both objectives are ≥ 0 and lower is better; CNO's is 0 for a normal hull.
            let ratio = if best > 0.0 {
                default / best
            } else if default == 0.0 {
                1.0
            } else {
                f64::INFINITY
            };
            let t = &mut tally[usize::from(u.ncols() == 6)];
            t.1 += 1;
            t.0 += usize::from(ratio <= 1.01 || default - best <= 1e-12);
            t.2 = t.2.max(ratio);
            println!("{name:<32} {:<4} {default:>14.6e} {best:>14.6e} {ratio:>9.5} {:>10.2}", kind.to_string(), 1e3 * time);
        }
        times.sort_by(f64::total_cmp);
        for ((within, total, worst), range) in tally.iter().zip(["r = 2–5, TORA and wing", "r = 6"]) {
            println!(
                "{kind} ({range}): default within 1 % of the best of {seeds} seeds in {within}/{total} cases ({:.1} %), worst ratio {worst:.5}",
                100.0 * *within as f64 / (*total).max(1) as f64,
            );
        }
        println!("{kind}: median time {:.2} ms", 1e3 * times[times.len() / 2]);
    }
}
