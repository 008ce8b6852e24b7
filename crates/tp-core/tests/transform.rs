//! HOSVD paths against each other and against known answers.

mod common;

use common::{assert_same, rel_err, three_param_model};
use tp_core::*;

fn all_paths(model: &dyn QlpvModel, grid: &Grid) -> (Hosvd, Hosvd, Hosvd, Hosvd) {
    let full = hosvd_full(&sample(model, grid, 1 << 30).unwrap(), &HosvdSettings::default()).unwrap();
    let det = hosvd(model, grid, &HosvdSettings::default()).unwrap();
    // Tiny slabs: many slabs per pass and several passes.
    let stream = hosvd(model, grid, &HosvdSettings { mask: MaskSource::None, slab_elements: 64, ..Default::default() }).unwrap();
    let one_slab = hosvd(model, grid, &HosvdSettings { mask: MaskSource::None, ..Default::default() }).unwrap();
    (full, det, stream, one_slab)
}

#[test]
fn streaming_and_masked_equal_full_array_hosvd() {
    let m = three_param_model();
    let grid = Grid::equidistant(&Domain::new(&[(-1.0, 1.0), (0.0, 1.5), (-2.0, 2.0)]).unwrap(), &[9, 11, 13]).unwrap();
    let (full, det, stream, one) = all_paths(&m, &grid);
    assert_eq!(det.mask_used(), MaskUsed::Detected);
    assert!(det.groups() > 1);
    assert_same(&det, &full, 1e-9, 1e-7);
    assert_same(&stream, &full, 1e-9, 1e-7);
    assert_same(&one, &full, 1e-9, 1e-7);
}

#[test]
fn known_separable_ranks_and_exact_off_grid_reconstruction() {
    // f = 1 + x·e^y + sin(x)·z²: mode x spans {1, x, sin x}, mode y {1, e^y}, mode z {1, z²}.
    let f = FnModel::scalar(3, |p| 1.0 + p[0] * p[1].exp() + p[0].sin() * p[2] * p[2]);
    let grid = Grid::equidistant(&Domain::new(&[(-1.0, 2.0), (0.0, 1.0), (-1.0, 1.0)]).unwrap(), &[25, 20, 15]).unwrap();
    let (tp, report) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
    assert_eq!(report.ranks, vec![3, 2, 2]);
    assert_eq!(tp.vertex_count(), 12);
    let acc = report.accuracy.unwrap();
    let rel = acc.max_abs_exact.unwrap() / acc.max_abs_model;
    assert!(rel < 1e-10, "exact-weight reconstruction error {rel:e}");
    // The interpolated weights are only piecewise linear: a real but larger error.
    assert!(acc.max_abs_interpolated > acc.max_abs_exact.unwrap());
    // Independent check at hand-picked off-grid points.
    let ex = tp.exact_weights(&f).unwrap();
    for p in [[0.123, 0.77, -0.31], [1.999, 0.001, 0.5], [-0.5, 0.5, 0.987]] {
        let mut out = [0.0];
        ex.eval_into(&p, OutOfDomain::Error, &mut out).unwrap();
        let truth = 1.0 + p[0] * p[1].exp() + p[0].sin() * p[2] * p[2];
        assert!((out[0] - truth).abs() < 1e-10 * truth.abs().max(1.0), "{p:?}: {} vs {truth}", out[0]);
    }
}

#[test]
fn singular_values_and_subspaces_match_direct_svd_for_two_parameters() {
    // For N = 2 and a scalar function the mode-1 unfolding is the sample matrix itself.
    let f = FnModel::scalar(2, |p| (p[0] * p[1]).cos() + p[0]);
    let grid = Grid::equidistant(&Domain::new(&[(0.0, 1.0), (0.0, 2.0)]).unwrap(), &[30, 40]).unwrap();
    let s = sample(&f, &grid, 1 << 30).unwrap();
    let a = faer::Mat::from_fn(30, 40, |i, j| s.data()[i * 40 + j]);
    let direct = a.thin_svd().unwrap();
    let h = hosvd(&f, &grid, &HosvdSettings { mask: MaskSource::None, slab_elements: 50, ..Default::default() }).unwrap();
    let r = h.ranks()[0];
    assert!(r >= 5, "cos(xy) has many significant terms; got rank {r}");
    for i in 0..r {
        let d = direct.S().column_vector()[i];
        assert!(rel_err(h.singular_values()[0][i], d) < 1e-9 || d < 1e-9 * direct.S().column_vector()[0]);
    }
    // Small singular values survive: some are far below √ε·σ₁ yet still accurate.
    let s1 = direct.S().column_vector()[0];
    let tiny: Vec<usize> = (0..r).filter(|&i| direct.S().column_vector()[i] < 1e-8 * s1).collect();
    assert!(!tiny.is_empty(), "the test needs singular values below 1e-8·σ₁");
    for &i in &tiny {
        let d = direct.S().column_vector()[i];
        assert!(rel_err(h.singular_values()[0][i], d) < 1e-3, "σ{i}: {} vs {d}", h.singular_values()[0][i]);
    }
}

#[test]
fn deterministic_signs_and_values() {
    let m = three_param_model();
    let grid = Grid::equidistant(&Domain::new(&[(-1.0, 1.0), (0.0, 1.5), (-2.0, 2.0)]).unwrap(), &[7, 8, 9]).unwrap();
    let a = hosvd(&m, &grid, &HosvdSettings::default()).unwrap();
    let b = hosvd(&m, &grid, &HosvdSettings::default()).unwrap();
    assert_eq!(a.core(), b.core());
    for n in 0..3 {
        assert_eq!(a.u(n), b.u(n));
        // Convention: the first entry within 1e-9 (relative) of the largest magnitude is positive.
        let u = a.u(n);
        for j in 0..u.ncols() {
            let best = (0..u.nrows()).map(|i| u[(i, j)].abs()).fold(0.0, f64::max);
            let v = (0..u.nrows()).map(|i| u[(i, j)]).find(|x| x.abs() >= best * (1.0 - 1e-9)).unwrap();
            assert!(v > 0.0);
        }
    }
}

#[test]
fn rank_caps_and_tolerance_report_the_discarded_values() {
    let f = FnModel::scalar(2, |p| (p[0] * p[1]).exp());
    let grid = Grid::equidistant(&Domain::new(&[(0.0, 1.0), (0.0, 1.0)]).unwrap(), &[20, 20]).unwrap();
    let exact = hosvd(&f, &grid, &HosvdSettings::default()).unwrap();
    let capped = hosvd(&f, &grid, &HosvdSettings { ranks: RankSelection::Cap(vec![2, 3]), ..Default::default() }).unwrap();
    assert_eq!(capped.ranks(), &[2, 3]);
    assert_eq!(capped.discarded()[0].len(), capped.singular_values()[0].len() - 2);
    assert!((capped.discarded()[0][0] - exact.singular_values()[0][2]).abs() < 1e-9 * exact.singular_values()[0][0]);
    // The reconstruction error on the grid obeys the HOSVD bound.
    let tp = TpModel::from_hosvd(&grid, &capped).unwrap();
    let s = sample(&f, &grid, 1 << 30).unwrap();
    let mut err2 = 0.0;
    for i in 0..20 {
        for j in 0..20 {
            let p = [grid.axis(0).points()[i], grid.axis(1).points()[j]];
            let v = tp.eval(&p, OutOfDomain::Error).unwrap()[(0, 0)];
            err2 += (v - s.data()[i * 20 + j]).powi(2);
        }
    }
    assert!(err2.sqrt() <= capped.error_bound() * (1.0 + 1e-9));
    let rel = hosvd(&f, &grid, &HosvdSettings { ranks: RankSelection::Relative(1e-3), ..Default::default() }).unwrap();
    let s0 = &exact.singular_values()[0];
    assert_eq!(rel.ranks()[0], s0.iter().filter(|&&x| x > 1e-3 * s0[0]).count());
}

#[test]
fn interpolated_weights_keep_sum_and_linearity_between_nodes() {
    let f = FnModel::scalar(1, |p| p[0] * p[0]);
    let grid = Grid::equidistant(&Domain::new(&[(0.0, 1.0)]).unwrap(), &[11]).unwrap();
    let (tp, _) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
    let w0 = tp.weights_at(&[0.3], OutOfDomain::Error).unwrap();
    let w1 = tp.weights_at(&[0.4], OutOfDomain::Error).unwrap();
    let wm = tp.weights_at(&[0.35], OutOfDomain::Error).unwrap();
    for j in 0..w0[0].len() {
        assert!((wm[0][j] - 0.5 * (w0[0][j] + w1[0][j])).abs() < 1e-14);
    }
    assert!(matches!(tp.weights_at(&[1.5], OutOfDomain::Error), Err(CoreError::OutOfDomain { axis: 0, .. })));
    let c = tp.weights_at(&[1.5], OutOfDomain::Clamp).unwrap();
    let e = tp.weights_at(&[1.0], OutOfDomain::Error).unwrap();
    assert_eq!(c, e);
}

#[test]
fn chebyshev_grid_transforms_the_same_function() {
    let f = FnModel::scalar(2, |p| 1.0 + p[0] * p[1]);
    let omega = Domain::new(&[(-1.0, 1.0), (0.0, 3.0)]).unwrap();
    let grid = Grid::new(&omega, &[Spacing::Chebyshev(9), Spacing::Custom(vec![0.0, 0.5, 1.7, 2.2, 3.0])]).unwrap();
    assert_eq!(grid.axis(0).points()[0], -1.0);
    assert_eq!(grid.axis(0).points()[8], 1.0);
    let (tp, rep) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
    assert_eq!(tp.ranks(), vec![2, 2]);
    assert!(rep.accuracy.unwrap().max_abs_exact.unwrap() < 1e-12);
}

#[test]
fn a_frozen_parameter_gives_the_same_model_on_its_slice_and_fewer_vertices() {
    let f = three_param_model();
    let grid = Grid::equidistant(&Domain::new(&[(-1.0, 1.0), (0.0, 1.0), (-2.0, 2.0)]).unwrap(), &[21, 17, 19]).unwrap();
    let (tp, _) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
    let tp = tp_core::hull::convex_hull(&tp, &vec![tp_core::hull::HullSettings::default(); 3]).unwrap().0;
    let (fz, w) = tp.frozen(1, 0.37).unwrap();
    let ranks = tp.ranks();
    assert_eq!(fz.ranks(), vec![ranks[0], 1, ranks[2]]);
    assert_eq!(fz.vertex_count(), ranks[0] * ranks[2]);
    assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12, "a convex hull's weights sum to 1: {w:?}");
    // S(p) agrees wherever p₁ = 0.37, whatever the frozen model's own p₁.
    for (x, z, other) in [(0.1, -1.3, 0.0), (-0.77, 1.9, 1.0), (0.95, 0.05, 0.5)] {
        let a = tp.eval(&[x, 0.37, z], OutOfDomain::Error).unwrap();
        let b = fz.eval(&[x, other, z], OutOfDomain::Error).unwrap();
        for i in 0..3 {
            for j in 0..2 {
                assert!((a[(i, j)] - b[(i, j)]).abs() < 1e-12, "S({x}, 0.37, {z})[{i},{j}]");
            }
        }
    }
    // Per-vertex data combined the same way: the vertices themselves give the frozen vertices.
    let v = tp.freeze_vertex_data(1, &w, &tp.vertices()).unwrap();
    for (k, m) in v.iter().enumerate() {
        let e = fz.vertex(k);
        for i in 0..3 {
            for j in 0..2 {
                assert!((m[(i, j)] - e[(i, j)]).abs() < 1e-13, "vertex {k}");
            }
        }
    }
    assert!(matches!(tp.frozen(1, 1.5), Err(CoreError::OutOfDomain { axis: 1, .. })));
    assert!(matches!(tp.frozen(3, 0.0), Err(CoreError::Shape { .. })));
    assert!(matches!(tp.freeze_vertex_data(1, &w[..1], &tp.vertices()), Err(CoreError::Shape { .. })));
}

/// A model that counts its evaluations.
fn counted<'a>(inner: &'a FnModel<'static>, calls: &'a std::sync::atomic::AtomicUsize) -> FnModel<'a> {
    let (rows, cols) = inner.shape();
    FnModel::new(inner.nparams(), rows, cols, move |p, s| {
        calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        inner.eval(p, s).unwrap();
    })
}

#[test]
fn the_black_box_stream_samples_the_grid_once_and_equals_the_dense_hosvd() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let m = three_param_model();
    let grid = Grid::equidistant(&Domain::new(&[(-1.0, 1.0), (0.0, 1.5), (-2.0, 2.0)]).unwrap(), &[9, 11, 13]).unwrap();
    let points = 9 * 11 * 13;
    let full = hosvd_full(&sample(&m, &grid, 1 << 30).unwrap(), &HosvdSettings::default()).unwrap();
    // Slabs of modes (0, 1) (9·11·6 = 594 doubles): two chunks, one pass.
    let calls = AtomicUsize::new(0);
    let once =
        hosvd(&counted(&m, &calls), &grid, &HosvdSettings { mask: MaskSource::None, slab_elements: 600, ..Default::default() }).unwrap();
    let n = calls.load(Ordering::Relaxed);
    assert!(n >= points && n < points + 50, "{n} evaluations for {points} points");
    assert_same(&once, &full, 1e-10, 1e-8);
    // Slabs of one mode whose projections do not fit: a pass per mode and a core pass.
    calls.store(0, Ordering::Relaxed);
    let passes =
        hosvd(&counted(&m, &calls), &grid, &HosvdSettings { mask: MaskSource::None, slab_elements: 64, ..Default::default() }).unwrap();
    let n = calls.load(Ordering::Relaxed);
    assert!(n >= 4 * points && n < 4 * points + 50, "{n} evaluations for {points} points");
    assert_same(&passes, &full, 1e-10, 1e-8);
    // Those extra passes count against the sample limit: refused once the first pass shows them.
    let limited = HosvdSettings { mask: MaskSource::None, slab_elements: 64, max_samples: 2 * points as u64, ..Default::default() };
    match hosvd(&m, &grid, &limited) {
        Err(CoreError::TooManySamples { samples, limit, seconds, .. }) => {
            assert_eq!((samples, limit), (4.0 * points as f64, 2.0 * points as f64));
            assert!(seconds > 0.0);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_single_pass_keeps_the_untruncated_spectrum_of_the_later_modes() {
    // e^(xyz) has only approximately low ranks: modes 0 and 1 are truncated at 1e-6, yet mode 2's
    // singular values are those of the sampled tensor, and the core that of the truncated form.
    let f = FnModel::scalar(3, |p| (p[0] * p[1] * p[2]).exp());
    let grid = Grid::equidistant(&Domain::new(&[(0.0, 1.0), (0.0, 1.5), (-1.0, 1.0)]).unwrap(), &[15, 16, 17]).unwrap();
    let rel = RankSelection::Relative(1e-6);
    let full = hosvd_full(&sample(&f, &grid, 1 << 30).unwrap(), &HosvdSettings { ranks: rel.clone(), ..Default::default() }).unwrap();
    let once = hosvd(&f, &grid, &HosvdSettings { ranks: rel, mask: MaskSource::None, slab_elements: 300, ..Default::default() }).unwrap();
    assert!(full.ranks().iter().all(|&r| (3..12).contains(&r)), "{:?}", full.ranks());
    assert_same(&once, &full, 1e-9, 1e-7);
    // Below the kept ones too, down to 1e-12 of σ₁.
    let (a, b) = (&once.singular_values()[2], &full.singular_values()[2]);
    for i in (0..b.len()).take_while(|&i| b[i] > 1e-12 * b[0]) {
        assert!(rel_err(a[i], b[i]) < 1e-4, "σ{i}: {} vs {}", a[i], b[i]);
    }
}
