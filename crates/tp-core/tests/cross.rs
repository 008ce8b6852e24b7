//! The cross approximation against the full-array HOSVD (exactly low ranks), on a model whose
//! ranks are only approximately low, and its inputs and failures.

mod common;

use common::{assert_same, three_param_model};
use std::sync::atomic::{AtomicU64, Ordering};
use tp_core::*;

fn cross(seed: u64) -> Sampling {
    Sampling::Cross(CrossSettings { seed, ..Default::default() })
}

#[test]
fn exactly_low_ranks_give_the_full_array_hosvd() {
    let separable = FnModel::scalar(3, |p| 1.0 + p[0] * p[1].exp() + p[0].sin() * p[2] * p[2]);
    let cases: [(&dyn QlpvModel, Grid); 2] = [
        (&three_param_model(), Grid::equidistant(&Domain::new(&[(-1.0, 1.0), (0.0, 1.5), (-2.0, 2.0)]).unwrap(), &[19, 21, 23]).unwrap()),
        (&separable, Grid::equidistant(&Domain::new(&[(-1.0, 2.0), (0.0, 1.0), (-1.0, 1.0)]).unwrap(), &[25, 20, 15]).unwrap()),
    ];
    for (model, grid) in cases {
        let full = hosvd_full(&sampling::sample(model, &grid, 1 << 30).unwrap(), &HosvdSettings::default()).unwrap();
        let (h, rep) = hosvd_cross(model, &grid, &HosvdSettings::default(), &CrossSettings::default()).unwrap();
        assert_same(&h, &full, 1e-10, 1e-8);
        assert_eq!(h.mask_used(), MaskUsed::Cross);
        assert!(rep.converged, "{rep:?}");
        assert!((rep.evaluations as f64) < rep.grid_points, "{} of {}", rep.evaluations, rep.grid_points);
        let check = rep.check.unwrap();
        assert_eq!(check.points, CrossSettings::default().check_points);
        assert!(check.max_abs_error <= 1e-11 * check.max_abs_model, "{check:?}");
        // Every fibre of a mode is Mₙ evaluations; the report counts distinct points.
        assert_eq!(rep.fibres.len(), 3);
    }
}

#[test]
fn the_transformation_with_cross_sampling_is_the_same_tp_model() {
    let m = three_param_model();
    let grid = Grid::equidistant(&Domain::new(&[(-1.0, 1.0), (0.0, 1.5), (-2.0, 2.0)]).unwrap(), &[15, 16, 17]).unwrap();
    let (a, ra) = tp_transform(&m, &grid, &TransformSettings::default()).unwrap();
    let (b, rb) = tp_transform(&m, &grid, &TransformSettings { sampling: cross(1), ..Default::default() }).unwrap();
    assert!(ra.cross.is_none());
    assert_eq!(rb.mask, MaskUsed::Cross);
    assert_eq!(a.ranks(), b.ranks());
    for p in random_points(&grid, 50, 9) {
        let (sa, sb) = (a.eval(&p, OutOfDomain::Error).unwrap(), b.eval(&p, OutOfDomain::Error).unwrap());
        for i in 0..sa.nrows() {
            for j in 0..sa.ncols() {
                let (x, y) = (sa[(i, j)], sb[(i, j)]);
                assert!((x - y).abs() <= 1e-10 * (1.0 + x.abs()), "{p:?}: {x} vs {y}");
            }
        }
    }
    // Same seed, same vertices; another seed samples other fibres and finds the same form.
    let (c, rc) = tp_transform(&m, &grid, &TransformSettings { sampling: cross(1), ..Default::default() }).unwrap();
    assert_eq!(b.core(), c.core());
    assert_eq!(rb.cross, rc.cross);
    let (d, rd) = tp_transform(&m, &grid, &TransformSettings { sampling: cross(5), ..Default::default() }).unwrap();
    assert_ne!(rb.cross.as_ref().unwrap().check, rd.cross.as_ref().unwrap().check);
    for (x, y) in b.core().iter().zip(d.core()) {
        assert!((x - y).abs() <= 1e-9 * (1.0 + x.abs()));
    }
}

#[test]
fn approximately_low_ranks_are_reported_by_the_check() {
    // e^(xyz): no finite exact rank; the ranks stop where the fibre matrices' singular values
    // reach the rank tolerance, and the check says how far the form is from the model.
    let f = FnModel::scalar(3, |p| (p[0] * p[1] * p[2]).exp());
    let grid = Grid::equidistant(&Domain::new(&[(-1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0)]).unwrap(), &[30, 30, 30]).unwrap();
    let loose = HosvdSettings { ranks: RankSelection::Relative(1e-6), ..Default::default() };
    let (h, rep) = hosvd_cross(&f, &grid, &loose, &CrossSettings::default()).unwrap();
    let check = rep.check.clone().unwrap();
    // The full array: the true error of this form over every grid point.
    let samples = sampling::sample(&f, &grid, 1 << 30).unwrap();
    let tp = TpModel::from_hosvd(&grid, &h).unwrap();
    let mut true_max = 0.0f64;
    let sizes = grid.sizes();
    for (lin, v) in samples.data().iter().enumerate() {
        let idx = [lin / (sizes[1] * sizes[2]), (lin / sizes[2]) % sizes[1], lin % sizes[2]];
        let p: Vec<f64> = (0..3).map(|k| grid.axis(k).points()[idx[k]]).collect();
        true_max = true_max.max((tp.eval(&p, OutOfDomain::Error).unwrap()[(0, 0)] - v).abs());
    }
    assert!(h.ranks().iter().all(|&r| (3..=8).contains(&r)), "{:?}", h.ranks());
    assert!(check.max_abs_error > 0.0 && check.max_abs_error <= true_max * (1.0 + 1e-9), "{check:?} vs {true_max}");
    // A truncation at 1e-6 of σ₁ leaves an error of that order, not orders above.
    assert!(true_max < 1e-4, "{true_max}");
    // The worst point is a grid point where the form is that far off.
    let at = tp.eval(&check.worst_point, OutOfDomain::Error).unwrap()[(0, 0)];
    let truth = check.worst_point.iter().product::<f64>().exp();
    assert!(((at - truth).abs() - check.max_abs_error).abs() <= 1e-12, "{at} vs {truth}");
}

#[test]
fn model_failures_and_bad_settings_are_errors() {
    let grid = Grid::equidistant(&Domain::new(&[(0.0, 1.0), (0.0, 1.0)]).unwrap(), &[12, 12]).unwrap();
    let calls = AtomicU64::new(0);
    let nan = FnModel::scalar(2, |p| if p[0] > 0.5 && p[1] > 0.5 { f64::NAN } else { p[0] + p[1] });
    let failing = FnModel::new(2, 1, 1, |p, o| {
        calls.fetch_add(1, Ordering::Relaxed);
        o[0] = p[0] * p[1];
    });
    match hosvd_cross(&nan, &grid, &HosvdSettings::default(), &CrossSettings::default()) {
        Err(CoreError::NonFiniteSample { point, .. }) => assert!(point[0] > 0.5 && point[1] > 0.5, "{point:?}"),
        other => panic!("expected NonFiniteSample, got {other:?}"),
    }
    let bad = CrossSettings { max_sweeps: 0, ..Default::default() };
    assert!(matches!(hosvd_cross(&failing, &grid, &HosvdSettings::default(), &bad), Err(CoreError::InvalidSetting { .. })));
    assert_eq!(calls.load(Ordering::Relaxed), 0, "settings are checked before the model is called");
    // A limit below what the cross needs stops it before the sweep that would exceed it.
    let limited = HosvdSettings { max_samples: 50, ..Default::default() };
    let before = calls.load(Ordering::Relaxed);
    match hosvd_cross(&failing, &grid, &limited, &CrossSettings::default()) {
        Err(CoreError::InvalidSetting { name: "max_samples", reason }) => assert!(reason.contains("limit 50"), "{reason}"),
        other => panic!("expected the max_samples refusal, got {other:?}"),
    }
    assert!(calls.load(Ordering::Relaxed) - before <= 50);
    let three = Grid::equidistant(&Domain::new(&[(0.0, 1.0), (0.0, 1.0), (0.0, 1.0)]).unwrap(), &[5, 5, 5]).unwrap();
    assert!(matches!(hosvd_cross(&failing, &three, &HosvdSettings::default(), &CrossSettings::default()), Err(CoreError::Shape { .. })));
}
