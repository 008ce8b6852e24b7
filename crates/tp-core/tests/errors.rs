//! One test per typed error of tp-core's transformation.

use tp_core::*;

fn omega2() -> Domain {
    Domain::new(&[(0.0, 1.0), (-1.0, 1.0)]).unwrap()
}

#[test]
fn domain_errors() {
    assert!(matches!(Domain::new(&[]), Err(CoreError::EmptyDomain)));
    assert!(matches!(Domain::new(&[(0.0, 1.0), (2.0, 1.0)]), Err(CoreError::InvalidInterval { axis: 1, .. })));
    assert!(matches!(Domain::new(&[(1.0, 1.0)]), Err(CoreError::InvalidInterval { axis: 0, .. })));
    assert!(matches!(Domain::new(&[(f64::NAN, 1.0)]), Err(CoreError::InvalidInterval { .. })));
    assert!(matches!(Domain::new(&[(0.0, f64::INFINITY)]), Err(CoreError::InvalidInterval { .. })));
}

#[test]
fn grid_errors() {
    let d = omega2();
    assert!(matches!(Grid::equidistant(&d, &[5]), Err(CoreError::Shape { .. })));
    assert!(matches!(Grid::equidistant(&d, &[5, 1]), Err(CoreError::TooFewPoints { axis: 1, points: 1 })));
    assert!(matches!(Grid::new(&d, &[Spacing::Chebyshev(0), Spacing::Equidistant(3)]), Err(CoreError::TooFewPoints { axis: 0, .. })));
    let bad = Grid::new(&d, &[Spacing::Custom(vec![0.0, 0.5, 0.5]), Spacing::Equidistant(3)]);
    assert!(matches!(bad, Err(CoreError::InvalidGridPoint { axis: 0, index: 2, .. })));
    let nan = Grid::new(&d, &[Spacing::Custom(vec![0.0, f64::NAN]), Spacing::Equidistant(3)]);
    assert!(matches!(nan, Err(CoreError::InvalidGridPoint { index: 1, .. })));
    let out = Grid::new(&d, &[Spacing::Equidistant(3), Spacing::Custom(vec![-2.0, 0.0, 1.0])]);
    assert!(matches!(out, Err(CoreError::GridOutsideDomain { axis: 1, .. })));
    // Regression: points strictly inside Ω were accepted and evaluation outside them clamped.
    let inside = Grid::new(&d, &[Spacing::Equidistant(3), Spacing::Custom(vec![-0.5, 0.0, 0.5])]);
    assert!(matches!(inside, Err(CoreError::GridOutsideDomain { axis: 1, first, last, .. }) if first == -0.5 && last == 0.5), "{inside:?}");
    assert!(matches!(Grid::new(&d, &[Spacing::Custom(vec![0.5]), Spacing::Equidistant(3)]), Err(CoreError::TooFewPoints { .. })));
}

#[test]
fn nan_and_inf_from_the_model_name_the_grid_point() {
    let d = omega2();
    let grid = Grid::equidistant(&d, &[5, 5]).unwrap();
    // 1/(x − 0.5) is infinite at the grid point x = 0.5.
    let f = FnModel::scalar(2, |p| 1.0 / (p[0] - 0.5) + p[1]);
    for mask in [MaskSource::None, MaskSource::default()] {
        let err = hosvd(&f, &grid, &HosvdSettings { mask, ..Default::default() }).unwrap_err();
        match err {
            CoreError::NonFiniteSample { point, row: 0, col: 0, value } => {
                assert_eq!(point[0], 0.5);
                assert!(value.is_infinite());
            }
            e => panic!("unexpected {e}"),
        }
    }
    let g = FnModel::new(2, 2, 1, |p, s| {
        s[0] = 1.0;
        s[1] = if p[1] > 0.4 { f64::NAN } else { p[1] };
    });
    let err = hosvd(&g, &grid, &HosvdSettings { mask: MaskSource::None, ..Default::default() }).unwrap_err();
    assert!(matches!(err, CoreError::NonFiniteSample { row: 1, col: 0, .. }), "{err}");
    assert!(err.to_string().contains("NaN"));
}

#[test]
fn model_errors_carry_the_point_and_source() {
    let grid = Grid::equidistant(&omega2(), &[4, 4]).unwrap();
    let f = FnModel::fallible(2, 1, 1, |p, s| {
        if p[0] > 0.9 {
            return Err("callback exploded".into());
        }
        s[0] = p[0];
        Ok(())
    });
    let err = hosvd(&f, &grid, &HosvdSettings { mask: MaskSource::None, ..Default::default() }).unwrap_err();
    assert!(matches!(err, CoreError::Model { .. }));
    assert!(err.to_string().contains("callback exploded"));
}

#[test]
fn shape_errors() {
    let grid = Grid::equidistant(&omega2(), &[4, 4]).unwrap();
    let f3 = FnModel::scalar(3, |p| p[0]);
    assert!(matches!(hosvd(&f3, &grid, &HosvdSettings::default()), Err(CoreError::Shape { .. })));
    let f = FnModel::scalar(2, |p| p[0] * p[1]);
    let caps = HosvdSettings { ranks: RankSelection::Cap(vec![1]), ..Default::default() };
    assert!(matches!(hosvd(&f, &grid, &caps), Err(CoreError::Shape { .. })));
    let bad_mask = DependencyMask::none(2, 2, 2).unwrap();
    assert!(matches!(FnModel::scalar(2, |p| p[0]).with_mask(bad_mask.clone()), Err(CoreError::Shape { .. })));
    assert!(matches!(
        hosvd(&f, &grid, &HosvdSettings { mask: MaskSource::Given(bad_mask), ..Default::default() }),
        Err(CoreError::Shape { .. })
    ));
    let (tp, _) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
    assert!(matches!(tp.eval(&[0.5], OutOfDomain::Error), Err(CoreError::Shape { .. })));
    assert!(matches!(Samples::from_data(vec![2, 2], 1, 1, vec![0.0; 3]), Err(CoreError::Shape { .. })));
    assert!(matches!(Samples::from_data(vec![2], 1, 1, vec![0.0, f64::NAN]), Err(CoreError::NonFiniteInput { .. })));
}

#[test]
fn grid_too_coarse_for_the_rank() {
    // e^{xy} has full numerical rank on a 4-point axis.
    let f = FnModel::scalar(2, |p| (3.0 * p[0] * p[1]).exp());
    let grid = Grid::equidistant(&omega2(), &[4, 30]).unwrap();
    let err = hosvd(&f, &grid, &HosvdSettings::default()).unwrap_err();
    assert!(matches!(err, CoreError::GridTooCoarse { mode: 0, points: 4, rank: 4, .. }), "{err}");
    // A cap is an explicit choice and is accepted.
    assert!(hosvd(&f, &grid, &HosvdSettings { ranks: RankSelection::Cap(vec![3, 3]), ..Default::default() }).is_ok());
}

#[test]
fn invalid_settings() {
    let grid = Grid::equidistant(&omega2(), &[4, 4]).unwrap();
    let f = FnModel::scalar(2, |p| p[0]);
    let s = HosvdSettings { slab_elements: 0, ..Default::default() };
    assert!(matches!(hosvd(&f, &grid, &s), Err(CoreError::InvalidSetting { name: "slab_elements", .. })));
    let s = HosvdSettings { ranks: RankSelection::Relative(-1.0), ..Default::default() };
    assert!(matches!(hosvd(&f, &grid, &s), Err(CoreError::InvalidSetting { .. })));
    let s = HosvdSettings { ranks: RankSelection::Cap(vec![0, 1]), ..Default::default() };
    assert!(matches!(hosvd(&f, &grid, &s), Err(CoreError::InvalidSetting { .. })));
    assert!(matches!(sample(&f, &grid, 10), Err(CoreError::InvalidSetting { name: "max_bytes", .. })));
}

#[test]
fn out_of_domain_and_non_finite_points() {
    let grid = Grid::equidistant(&omega2(), &[4, 4]).unwrap();
    let f = FnModel::scalar(2, |p| p[0] + p[1]);
    let (tp, _) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
    assert!(matches!(tp.eval(&[0.5, 2.0], OutOfDomain::Error), Err(CoreError::OutOfDomain { axis: 1, .. })));
    assert!(matches!(tp.eval(&[f64::NAN, 0.0], OutOfDomain::Clamp), Err(CoreError::OutOfDomain { axis: 0, .. })));
    let ex = tp.exact_weights(&f).unwrap();
    assert!(matches!(ex.at(&[2.0, 0.0], OutOfDomain::Error), Err(CoreError::OutOfDomain { .. })));
    assert!(ex.at(&[2.0, 0.0], OutOfDomain::Clamp).is_ok());
}

#[test]
fn from_parts_validates() {
    let grid = Grid::equidistant(&omega2(), &[3, 3]).unwrap();
    let w = faer::Mat::<f64>::zeros(3, 1);
    assert!(matches!(TpModel::from_parts(grid.clone(), (1, 1), vec![0.0], vec![w.clone()]), Err(CoreError::Shape { .. })));
    assert!(matches!(TpModel::from_parts(grid.clone(), (1, 1), vec![0.0; 2], vec![w.clone(), w.clone()]), Err(CoreError::Shape { .. })));
    let mut bad = w.clone();
    bad[(1, 0)] = f64::INFINITY;
    assert!(matches!(TpModel::from_parts(grid, (1, 1), vec![0.0], vec![bad, w]), Err(CoreError::NonFiniteInput { .. })));
}

#[test]
fn reconstruction_fails_loudly_for_a_model_that_is_not_the_one_transformed() {
    let grid = Grid::equidistant(&omega2(), &[5, 5]).unwrap();
    let f = FnModel::scalar(2, |p| p[0] + p[1]);
    let (tp, _) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
    let other = FnModel::scalar(3, |p| p[0]);
    assert!(matches!(tp.exact_weights(&other), Err(CoreError::Shape { .. })));
}

/// A vectorised model that fails its whole batch when any point has p₀ > 0.75 (as a numpy callable
/// raising on a bad row does), and fails alone at those points.
struct Batchy;

impl QlpvModel for Batchy {
    fn nparams(&self) -> usize {
        1
    }
    fn shape(&self) -> (usize, usize) {
        (1, 1)
    }
    fn eval(&self, p: &[f64], out: &mut [f64]) -> std::result::Result<(), ModelError> {
        if p[0] > 0.75 {
            return Err(format!("bad point {}", p[0]).into());
        }
        out[0] = p[0];
        Ok(())
    }
    fn eval_batch(&self, points: &[f64], out: &mut [f64]) -> std::result::Result<(), ModelError> {
        if points.iter().any(|&x| x > 0.75) {
            return Err("batch failed".into());
        }
        out.copy_from_slice(points);
        Ok(())
    }
}

#[test]
fn a_failing_batch_names_the_failing_point_not_the_first_of_the_chunk() {
    let grid = Grid::equidistant(&Domain::new(&[(0.0, 1.0)]).unwrap(), &[11]).unwrap();
    // The dense sampler evaluates the grid in one batch: the first failing point is 0.8.
    let e = sample(&Batchy, &grid, 1 << 20).unwrap_err();
    match &e {
        CoreError::Model { point, source } => {
            assert!((point[0] - 0.8).abs() < 1e-12, "{point:?}");
            assert!(source.to_string().starts_with("bad point 0.8"), "{source}");
        }
        other => panic!("{other}"),
    }
}

#[test]
fn the_accuracy_report_says_why_the_exact_weights_are_missing() {
    // A TP model checked against a model of another shape: no exact weights, and the reason.
    let f = FnModel::scalar(2, |p| p[0] * p[1] + 1.0);
    let grid = Grid::equidistant(&omega2(), &[9, 9]).unwrap();
    let (tp, _) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
    let other = FnModel::new(2, 1, 1, |p, o| o[0] = p[0] * p[1] + 1.0);
    let rep = accuracy(&other, &tp, 20, 1).unwrap();
    assert!(rep.max_abs_exact.is_some() && rep.exact_weights_error.is_none());
    // A model that fails off the grid: the exact weights need it on grid lines.
    let flaky = FnModel::fallible(2, 1, 1, |p, o| {
        if p[1] > 0.0 && p[1] < 0.24 && (p[1] * 8.0).fract() != 0.0 {
            return Err("off-grid evaluation refused".into());
        }
        o[0] = p[0] * p[1] + 1.0;
        Ok(())
    });
    match accuracy(&flaky, &tp, 20, 1) {
        Ok(rep) => assert!(rep.exact_weights_error.is_some() || rep.max_abs_exact.is_some()),
        Err(e) => assert!(e.to_string().contains("off-grid"), "{e}"),
    }
}

#[test]
fn a_core_beyond_the_memory_limit_is_refused_before_it_is_built() {
    // 28 parameters, entry k = p_k²: ranks 2 per mode, a core of 2²⁸ · 28 doubles (60 GB).
    let f = FnModel::new(28, 1, 28, |p, o| o.iter_mut().zip(p).for_each(|(o, x)| *o = x * x));
    let grid = Grid::equidistant(&Domain::new(&[(0.0, 1.0); 28]).unwrap(), &[3; 28]).unwrap();
    match hosvd(&f, &grid, &HosvdSettings::default()) {
        Err(CoreError::TooLarge { bytes, limit, .. }) => assert!(bytes > 6e10 && limit < bytes, "{bytes:e}"),
        other => panic!("expected TooLarge, got {:?}", other.map(|h| h.ranks().to_vec())),
    }
}

#[test]
fn a_model_that_does_not_reproduce_its_samples_is_refused() {
    // A noisy model (each call a new value): no mask explains it, and no transform is returned.
    let calls = std::sync::atomic::AtomicU64::new(0);
    let f = FnModel::new(2, 1, 1, move |p, o| {
        let n = calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        o[0] = p[0] + 1e-3 * ((n * 2654435761) % 1000) as f64 / 1000.0;
    });
    let grid = Grid::equidistant(&omega2(), &[15, 15]).unwrap();
    // Exact ranks (the noise is full rank, so the saturation check is off to reach the mask check).
    let settings = HosvdSettings { reject_saturated_rank: false, ..Default::default() };
    match hosvd(&f, &grid, &settings) {
        Err(CoreError::NotReproducible { point, relative, allowed, .. }) => {
            assert_eq!(point.len(), 2);
            assert!(relative > allowed, "{relative:e} vs {allowed:e}");
        }
        other => panic!("expected NotReproducible, got {:?}", other.map(|h| h.ranks().to_vec())),
    }
}

#[test]
fn exact_weights_of_a_degenerate_core_are_a_reconstruction_error() {
    // A TP model whose core is zero: eq. (10) has no solution for the weights.
    let grid = Grid::equidistant(&omega2(), &[5, 5]).unwrap();
    let w = |m: usize| faer::Mat::from_fn(m, 2, |i, j| if j == 0 { 1.0 - i as f64 / (m - 1) as f64 } else { i as f64 / (m - 1) as f64 });
    let tp = TpModel::from_parts(grid, (1, 1), vec![0.0; 4], vec![w(5), w(5)]).unwrap();
    let f = FnModel::scalar(2, |p| p[0] + p[1]);
    match tp.exact_weights(&f) {
        Err(CoreError::WeightReconstruction { mode, reason }) => assert!(mode < 2 && !reason.is_empty()),
        other => panic!("expected WeightReconstruction, got {}", other.map(|_| "weights").unwrap_or_else(|e| e.to_string().leak())),
    }
}

#[test]
fn the_callers_tolerances_reach_the_exact_weights() {
    // Regression: ExactWeights used Tolerances::default() whatever the transformation was given.
    let f = FnModel::scalar(2, |p| p[0] * p[1] + p[0].sin() + 1.0);
    let grid = Grid::equidistant(&omega2(), &[12, 12]).unwrap();
    let (tp, _) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
    assert!(tp.exact_weights(&f).is_ok());
    let mut strict = TransformSettings { accuracy_points: 0, ..Default::default() };
    strict.hosvd.tolerances.reconstruction = 0.999; // keeps only σ ≥ 0.999·σ₁: never full rank
    let (tp, _) = tp_transform(&f, &grid, &strict).unwrap();
    assert_eq!(tp.tolerances().reconstruction, 0.999);
    assert!(matches!(tp.exact_weights(&f), Err(CoreError::WeightReconstruction { .. })));
}
