//! The TP model transformation of black boxes by the cross approximation (`Sampling::Cross`):
//! model evaluations, time, ranks, singular values against the full-grid HOSVD, and the
//! a-posteriori check, on the wing (mask off, 102⁴), the 3-parameter test models and e^(xyz),
//! whose ranks are only approximately low.
//!
//! `cargo run --release --example cross_transform`
use std::time::Instant;
use tpkit::core::{
    CrossSettings, Domain, FnModel, Grid, Hosvd, HosvdSettings, MaskSource, OutOfDomain, QlpvModel, RankSelection, TpModel, hosvd,
    hosvd_cross, hosvd_full, sample,
};
use tpkit::sim::AeroelasticWing;

/// Largest relative difference of the kept singular values.
fn sigma_error(a: &Hosvd, b: &Hosvd) -> f64 {
    let mut worst = 0.0f64;
    for (x, y) in a.singular_values().iter().zip(b.singular_values()) {
        for (u, v) in x.iter().zip(y) {
            worst = worst.max((u - v).abs() / v);
        }
    }
    worst
}

fn row(name: &str, model: &dyn QlpvModel, grid: &Grid, settings: &HosvdSettings, reference: &Hosvd) {
    let best = (0..5)
        .map(|_| {
            let t = Instant::now();
            let r = hosvd_cross(model, grid, settings, &CrossSettings::default()).expect("cross");
            (t.elapsed().as_secs_f64(), r)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .expect("runs");
    let (seconds, (h, rep)) = best;
    let check = rep.check.expect("check");
    println!(
        "{name:<22} {:>12.3e} {:>8} {:>9.4} {:>14} {:>6} {:>10.2e} {:>12.2e}",
        rep.grid_points,
        rep.evaluations,
        seconds,
        format!("{:?}", h.ranks()),
        rep.sweeps,
        sigma_error(&h, reference),
        check.max_abs_error / check.max_abs_model
    );
}

fn main() {
    println!(
        "{:<22} {:>12} {:>8} {:>9} {:>14} {:>6} {:>10} {:>12}",
        "model", "grid points", "evals", "time [s]", "ranks", "sweeps", "σ rel err", "check err/max"
    );
    let wing = AeroelasticWing::default().qlpv();
    let omega = Domain::new(&[(14.0, 25.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]).expect("Ω");
    let grid = Grid::equidistant(&omega, &[102; 4]).expect("grid");
    // The full-grid singular values by the model's own mask (equal to the full stream's).
    let masked = hosvd(&wing, &grid, &HosvdSettings::default()).expect("masked");
    let black_box = HosvdSettings { mask: MaskSource::None, ..Default::default() };
    row("wing 102^4 (no mask)", &wing, &grid, &black_box, &masked);
    let three = FnModel::new(3, 2, 3, |p, s| {
        let (x, y, z) = (p[0], p[1], p[2]);
        s.copy_from_slice(&[1.0, x * x, (y).exp() * x, z.sin(), 2.0 - x * y * z, 0.5 * (z * z + y)]);
    });
    let separable = FnModel::scalar(3, |p| 1.0 + p[0] * p[1].exp() + p[0].sin() * p[2] * p[2]);
    let box3 = Domain::new(&[(-1.0, 1.0), (0.0, 1.5), (-2.0, 2.0)]).expect("box");
    for (name, m) in [("3-param 2×3 model", &three), ("1 + x e^y + sin x z²", &separable)] {
        let g = Grid::equidistant(&box3, &[60, 61, 62]).expect("grid");
        let full = hosvd_full(&sample(m, &g, 1 << 31).expect("samples"), &HosvdSettings::default()).expect("full");
        row(name, m, &g, &HosvdSettings::default(), &full);
    }
    // Approximately low ranks: truncated at 1e-6 σ₁; the check against the true error.
    let f = FnModel::scalar(3, |p| (p[0] * p[1] * p[2]).exp());
    let g = Grid::equidistant(&Domain::new(&[(-1.0, 1.0); 3]).expect("box"), &[60, 60, 60]).expect("grid");
    let loose = HosvdSettings { ranks: RankSelection::Relative(1e-6), ..Default::default() };
    let full = hosvd_full(&sample(&f, &g, 1 << 31).expect("samples"), &loose).expect("full");
    row("e^(xyz), tol 1e-6", &f, &g, &loose, &full);
    let (h, rep) = hosvd_cross(&f, &g, &loose, &CrossSettings::default()).expect("cross");
    let tp = TpModel::from_hosvd(&g, &h).expect("tp");
    let samples = sample(&f, &g, 1 << 31).expect("samples");
    let mut true_max = 0.0f64;
    for (lin, v) in samples.data().iter().enumerate() {
        let p = [g.axis(0).points()[lin / 3600], g.axis(1).points()[(lin / 60) % 60], g.axis(2).points()[lin % 60]];
        true_max = true_max.max((tp.eval(&p, OutOfDomain::Error).expect("eval")[(0, 0)] - v).abs());
    }
    let check = rep.check.expect("check");
    println!(
        "e^(xyz): ranks {:?} (full-array HOSVD at the same tolerance: {:?}); check max error {:.2e} on {} points, \
         the true max error over all {} grid points {:.2e}",
        h.ranks(),
        full.ranks(),
        check.max_abs_error,
        check.points,
        rep.grid_points,
        true_max
    );
}
