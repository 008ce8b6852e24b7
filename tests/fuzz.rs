//! Seeded fuzz test of the transformation's and the hulls' inputs (robustness issue): random
//! shapes, grids, magnitudes 1e-300 … 1e300 (the issue asks for 1e-150 … 1e150) and NaN placements. Each case must end in a typed
//! error or in a result that passes its own checks — never a panic, never a silently wrong model.

use faer::Mat;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use tpkit::core::hull::{HullKind, HullSettings, hull};
use tpkit::core::*;

/// Basis functions of one parameter (a model is a sum of products of these: low TP rank).
fn phi(l: usize, x: f64) -> f64 {
    match l % 5 {
        0 => 1.0,
        1 => x,
        2 => x * x,
        3 => (2.0 * x).sin(),
        _ => x.exp(),
    }
}

#[derive(Clone, Debug)]
struct Case {
    n: usize,
    rows: usize,
    cols: usize,
    points: Vec<usize>,
    /// (entry, basis index per parameter, coefficient) terms.
    terms: Vec<(usize, Vec<usize>, f64)>,
    exp10: i32,
    /// A NaN in this entry where p₀ exceeds the threshold (None: no NaN).
    nan: Option<(usize, f64)>,
    no_mask: bool,
}

fn case() -> impl Strategy<Value = Case> {
    (1usize..4, 1usize..4, 1usize..4).prop_flat_map(|(n, rows, cols)| {
        let e = rows * cols;
        (
            prop::collection::vec(2usize..12, n),
            prop::collection::vec((0..e, prop::collection::vec(0usize..5, n), -3.0f64..3.0), 1..6),
            -300i32..300,
            prop::option::weighted(0.2, (0..e, -1.0f64..1.2)),
            any::<bool>(),
        )
            .prop_map(move |(points, terms, exp10, nan, no_mask)| Case { n, rows, cols, points, terms, exp10, nan, no_mask })
    })
}

fn model(c: &Case) -> FnModel<'static> {
    let c = c.clone();
    let scale = 10f64.powi(c.exp10);
    FnModel::new(c.n, c.rows, c.cols, move |p, out| {
        out.iter_mut().for_each(|x| *x = 0.0);
        for (e, basis, coef) in &c.terms {
            out[*e] += scale * coef * basis.iter().zip(p).map(|(&l, &x)| phi(l, x)).product::<f64>();
        }
        if let Some((e, t)) = c.nan
            && p[0] > t
        {
            out[e] = f64::NAN;
        }
    })
}

fn config(cases: u32, seed: u64) -> ProptestConfig {
    ProptestConfig { cases, rng_seed: RngSeed::Fixed(seed), failure_persistence: None, ..ProptestConfig::default() }
}

proptest! {
    #![proptest_config(config(160, 21))]
    #[test]
    fn transform_gives_a_typed_error_or_a_model_that_matches_its_samples(c in case()) {
        let m = model(&c);
        let omega = Domain::new(&vec![(-1.0, 1.0); c.n]).unwrap();
        let grid = Grid::equidistant(&omega, &c.points).unwrap();
        let settings = TransformSettings {
            hosvd: HosvdSettings { mask: if c.no_mask { MaskSource::None } else { MaskSource::default() }, ..Default::default() },
            accuracy_points: 0,
            ..Default::default()
        };
        match tp_transform(&m, &grid, &settings) {
            Err(CoreError::NonFiniteSample { value, .. }) => prop_assert!(c.nan.is_some() && value.is_nan()),
            Err(CoreError::GridTooCoarse { .. }) => {} // a rank that saturates a coarse axis
            Err(e) => prop_assert!(false, "unexpected error {e}"),
            Ok((tp, rep)) => {
                // Its own check: at every grid point the model is reproduced to the truncation
                // bound (exact ranks: round-off), whatever the magnitude.
                prop_assert!(rep.singular_values.iter().flatten().all(|s| s.is_finite()));
                let mut s = vec![0.0; c.rows * c.cols];
                let mut amax = 0.0f64;
                let mut worst = 0.0f64;
                let total = grid.num_points();
                for lin in (0..total).step_by((total / 50).max(1)) {
                    let mut rest = lin;
                    let p: Vec<f64> = (0..c.n).rev().map(|k| { let a = grid.axis(k); let i = rest % a.len(); rest /= a.len(); a.points()[i] }).collect::<Vec<_>>().into_iter().rev().collect();
                    m.eval(&p, &mut s).unwrap();
                    let t = tp.eval(&p, OutOfDomain::Error).unwrap();
                    for i in 0..c.rows {
                        for j in 0..c.cols {
                            amax = amax.max(s[i * c.cols + j].abs());
                            worst = worst.max((t[(i, j)] - s[i * c.cols + j]).abs());
                        }
                    }
                }
                prop_assert!(worst <= rep.error_bound + 1e-8 * amax, "error {worst:e} vs bound {:e}, max |S| {amax:e}", rep.error_bound);
            }
        }
    }
}

proptest! {
    #![proptest_config(config(160, 22))]
    #[test]
    fn hulls_give_a_typed_error_or_a_hull_that_passes_its_checks(
        m in 2usize..40, r in 1usize..5, exp10 in -300i32..300, seed in any::<u64>(),
        nan in prop::option::weighted(0.15, (0usize..40, 0usize..5)), kind in 0usize..7,
    ) {
        let mut rng = rng::SplitMix64::new(seed);
        let scale = 10f64.powi(exp10);
        let mut u = Mat::from_fn(m, r, |i, j| scale * (phi(j, i as f64 / m as f64) + 0.05 * rng.normal()));
        if let Some((i, j)) = nan
            && i < m
            && j < r
        {
            u[(i, j)] = f64::NAN;
        }
        let kind = [HullKind::Sn, HullKind::Nn, HullKind::Snnn, HullKind::Irno, HullKind::Cno, HullKind::Mvs, HullKind::Box][kind].clone();
        let s = HullSettings { random_starts: 1, max_evals: 600, ..HullSettings::of(kind.clone()) };
        match hull(u.as_ref(), &s) {
            Err(CoreError::NonFiniteInput { .. }) => prop_assert!(nan.is_some()),
            Err(CoreError::Shape { .. }) => prop_assert!(m < r + 1),
            Err(CoreError::NotConvexifiable { .. } | CoreError::HullNotConverged { .. } | CoreError::HullCheckFailed { .. }) => {}
            Err(e) => prop_assert!(false, "unexpected error {e}"),
            Ok(h) => {
                // Independent recomputation of the three checks.
                let rec = &h.w * &h.t;
                let umax = (0..m).flat_map(|i| (0..r).map(move |j| (i, j))).map(|(i, j)| u[(i, j)].abs()).fold(0.0, f64::max);
                for i in 0..m {
                    let row: f64 = (0..h.w.ncols()).map(|j| h.w[(i, j)]).sum();
                    if kind != HullKind::Nn {
                        prop_assert!((row - 1.0).abs() <= 1e-12, "{kind}: row {i} sums to {row}");
                    }
                    for j in 0..h.w.ncols() {
                        prop_assert!(kind == HullKind::Sn || h.w[(i, j)] >= -1e-12, "{kind}: w = {}", h.w[(i, j)]);
                    }
                    for j in 0..r {
                        prop_assert!((rec[(i, j)] - u[(i, j)]).abs() <= 1e-9 * umax, "{kind}: W·T ≠ U at ({i}, {j})");
                    }
                }
            }
        }
    }
}
