//! Convex hull manipulation: invariants for every hull type, and the known properties of each.

use faer::Mat;
use proptest::prelude::*;
use tp_core::hull::*;
use tp_core::*;

/// M × r weighting matrix from smooth functions of t ∈ [0, 1] (random coefficients), orthonormalised
/// like an HOSVD output when `ortho`.
fn smooth_u(m: usize, r: usize, coeffs: &[f64], with_const: bool, ortho: bool) -> Mat<f64> {
    let basis = |l: usize, t: f64| match l {
        0 => t,
        1 => t * t,
        2 => (3.0 * t).sin(),
        3 => (2.0 * t).exp(),
        4 => (5.0 * t).cos(),
        _ => t.powi(l as i32),
    };
    let u = Mat::from_fn(m, r, |i, j| {
        let t = i as f64 / (m - 1) as f64;
        if with_const && j == 0 {
            return 1.0;
        }
        (0..5).map(|l| coeffs[(j * 5 + l) % coeffs.len()] * basis(l, t)).sum::<f64>() + 0.3 * basis(j + 5, t)
    });
    if ortho { u.qr().compute_thin_Q() } else { u }
}

fn check_invariants(u: &Mat<f64>, h: &Hull, kind: &HullKind) {
    let d = &h.diagnostics;
    if *kind != HullKind::Nn {
        assert!(d.sn_error <= 1e-12, "{kind}: SN error {:e}", d.sn_error);
    }
    if *kind != HullKind::Sn {
        assert!(d.min_entry >= -1e-12, "{kind}: min entry {:e}", d.min_entry);
    }
    assert!(d.reconstruction_error <= 1e-10, "{kind}: ‖WT − U‖ = {:e}", d.reconstruction_error);
    // Independent recomputation of the reconstruction.
    let rec = &h.w * &h.t;
    let err =
        (0..u.nrows()).flat_map(|i| (0..u.ncols()).map(move |j| (i, j))).map(|(i, j)| (rec[(i, j)] - u[(i, j)]).abs()).fold(0.0, f64::max);
    assert!(err <= 1e-10);
}

/// Runs `cases` random weighting matrices through `kinds`; every result must pass the invariants,
/// typed refusals are counted, and at least `min_share` of the (case, kind) runs must succeed: a
/// property test in which every draw is refused would otherwise pass.
fn hull_property(cases: u32, ortho_random: bool, kinds: &[HullKind], settings: impl Fn(HullKind) -> HullSettings, min_share: f64) {
    use proptest::test_runner::{Config, RngSeed, TestRunner};
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    let (runs, ok) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let mut runner = TestRunner::new(Config { cases, rng_seed: RngSeed::Fixed(7), failure_persistence: None, ..Config::default() });
    let strategy = (prop::collection::vec(-2.0f64..2.0, 20), 1usize..5, 8usize..60, any::<bool>(), any::<bool>());
    runner
        .run(&strategy, |(coeffs, r, m, c, o)| {
            let u = smooth_u(m, r, &coeffs, c, o || !ortho_random);
            for kind in kinds {
                runs.fetch_add(1, Relaxed);
                match hull(u.as_ref(), &settings(kind.clone())) {
                    Ok(h) => {
                        check_invariants(&u, &h, kind);
                        ok.fetch_add(1, Relaxed);
                    }
                    Err(CoreError::NotConvexifiable { .. }) | Err(CoreError::HullNotConverged { .. }) => {}
                    Err(e) => panic!("{kind}: {e}"),
                }
            }
            Ok(())
        })
        .unwrap();
    let share = ok.load(Relaxed) as f64 / runs.load(Relaxed) as f64;
    assert!(share >= min_share, "only {:.1} % of {} hull runs succeeded", 100.0 * share, runs.load(Relaxed));
}

#[test]
fn closed_form_hulls_are_sn_nn_and_exact() {
    let kinds = [HullKind::Sn, HullKind::Nn, HullKind::Snnn, HullKind::Ino, HullKind::Box];
    hull_property(1000, true, &kinds, HullSettings::of, MIN_SHARE_CLOSED_FORM);
}

#[test]
fn optimised_hulls_are_sn_nn_and_exact() {
    let kinds = [HullKind::Irno, HullKind::Cno, HullKind::Mvs];
    let s = |kind| HullSettings { random_starts: 2, max_evals: 1500, ..HullSettings::of(kind) };
    hull_property(300, false, &kinds, s, MIN_SHARE_OPTIMISED);
}

/// Shares of successful runs the property tests require. Measured with the fixed seed: every
/// run succeeds (1.0 for both); a rank-deficient draw may be refused by every kind, so a little
/// room is left.
const MIN_SHARE_CLOSED_FORM: f64 = 0.95;
const MIN_SHARE_OPTIMISED: f64 = 0.95;

fn curve(m: usize, r: usize) -> Mat<f64> {
    // A smooth 1-D weighting set of rank r containing the constants (1 ∈ span U), orthonormal.
    smooth_u(m, r, &[0.7, -0.3, 0.5, 0.1, -0.2, 0.4, 0.9, -0.6, 0.2, 0.3, -0.8, 0.5, 0.1, 0.6, -0.4, 0.2, 0.3, 0.1, -0.5, 0.7], true, true)
}

#[test]
fn irno_has_zero_minima_and_equal_maxima() {
    for r in 2..=4 {
        let u = curve(102, r);
        let h = hull(u.as_ref(), &HullSettings::of(HullKind::Irno)).unwrap();
        let d = &h.diagnostics;
        assert_eq!(d.vertices, r);
        for &mn in &d.column_min {
            assert!(mn.abs() <= 1e-9, "r = {r}: min {mn:e}");
        }
        for &mx in &d.column_max {
            assert!((mx - d.column_max[0]).abs() <= 1e-9, "r = {r}: maxima {:?}", d.column_max);
        }
    }
}

#[test]
fn no_for_two_weights_reaches_one_in_both() {
    let u = curve(102, 2);
    let h = hull(u.as_ref(), &HullSettings::of(HullKind::No)).unwrap();
    assert_eq!(h.diagnostics.vertices, 2);
    for &mx in &h.diagnostics.column_max {
        assert!((mx - 1.0).abs() < 1e-12);
    }
}

/// Weighting sets whose point set hugs the edges of a simplex (a polyline with rounded corners,
/// softplus kinks): a near-normal hull exists, so CNO must find column maxima close to 1.
fn cornered(m: usize, r: usize) -> Mat<f64> {
    let sp = |x: f64| (1.0 + (30.0 * x).exp()).ln() / 30.0;
    Mat::from_fn(m, r, |i, j| {
        let t = 2.0 * i as f64 / (m - 1) as f64 - 1.0;
        match j {
            0 => 1.0,
            1 => t,
            2 => sp(t + if r == 4 { 0.4 } else { 0.0 }),
            _ => sp(t - 0.4),
        }
    })
    .qr()
    .compute_thin_Q()
}

#[test]
fn cno_is_close_to_normal_and_never_worse_than_snnn() {
    for r in 2..=4 {
        let u = cornered(102, r);
        let cno = hull(u.as_ref(), &HullSettings::of(HullKind::Cno)).unwrap();
        let snnn = hull(u.as_ref(), &HullSettings::of(HullKind::Snnn)).unwrap();
        for &mx in &cno.diagnostics.column_max {
            assert!(mx >= 0.9, "r = {r}: CNO maxima {:?}", cno.diagnostics.column_max);
        }
        assert!(cno.diagnostics.no_distance <= snnn.diagnostics.no_distance + 1e-12);
        // Same seed, same hull.
        let again = hull(u.as_ref(), &HullSettings::of(HullKind::Cno)).unwrap();
        assert_eq!(again.w, cno.w);
    }
}

#[test]
fn cno_reaches_the_provable_optimum_on_a_parabola() {
    // span{1, t, t²}: the samples lie on a parabola arc (all arcs are affinely equivalent). No
    // triangle containing it has every barycentric maximum above (2 + √2)/4 ≈ 0.8536 (the
    // symmetric triangle on the chord and the two tangents that balances the maxima), so 0.9 is
    // impossible here; CNO with a large norm h must come within 1 % of the bound.
    let u = Mat::from_fn(102, 3, |i, j| (2.0 * i as f64 / 101.0 - 1.0).powi(j as i32)).qr().compute_thin_Q();
    let s = HullSettings { cno_norm: 16.0, ..HullSettings::of(HullKind::Cno) };
    let h = hull(u.as_ref(), &s).unwrap();
    let bound = (2.0 + 2f64.sqrt()) / 4.0;
    let worst = h.diagnostics.column_max.iter().copied().fold(1.0, f64::min);
    assert!(worst >= 0.99 * bound && worst <= bound + 1e-9, "min of maxima {worst} vs bound {bound}");
}

#[test]
fn mvs_volume_is_at_most_snnn_and_irno() {
    for r in 2..=4 {
        let u = curve(102, r);
        let vol = |k: HullKind| hull(u.as_ref(), &HullSettings::of(k)).unwrap().diagnostics.volume.unwrap();
        let (mvs, snnn, irno) = (vol(HullKind::Mvs), vol(HullKind::Snnn), vol(HullKind::Irno));
        assert!(mvs <= snnn * (1.0 + 1e-9) && mvs <= irno * (1.0 + 1e-9), "r = {r}: MVS {mvs} SNNN {snnn} IRNO {irno}");
    }
}

#[test]
fn coulomb_friction_has_two_vertices_for_snnn_cno_irno() {
    // Paper eq. (12) with F_c = 1 on Ω = [−1, 1].
    let f = FnModel::scalar(1, |p| -(2.0 / (1.0 + (-1000.0 * p[0]).exp()) - 1.0));
    let grid = Grid::equidistant(&Domain::new(&[(-1.0, 1.0)]).unwrap(), &[101]).unwrap();
    let (tp, rep) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
    assert_eq!(rep.ranks, vec![1]);
    for kind in [HullKind::Snnn, HullKind::Cno, HullKind::Irno] {
        let (cvx, diags) = convex_hull(&tp, &[HullSettings::of(kind.clone())]).unwrap();
        assert_eq!(cvx.vertex_count(), 2, "{kind}");
        assert!(diags[0].min_entry >= -1e-12 && diags[0].sn_error < 1e-12);
        // The convex model still reproduces the function on the grid.
        for &v in grid.axis(0).points() {
            let y = cvx.eval(&[v], OutOfDomain::Error).unwrap()[(0, 0)];
            let truth = -(2.0 / (1.0 + (-1000.0 * v).exp()) - 1.0);
            assert!((y - truth).abs() < 1e-10, "{kind} at {v}");
        }
    }
}

#[test]
fn hulls_of_a_tp_model_keep_the_model_and_allow_a_type_per_mode() {
    let f = FnModel::scalar(2, |p| 1.0 + p[0] * p[1] + (p[0]).sin() * p[1] * p[1]);
    let grid = Grid::equidistant(&Domain::new(&[(0.0, 2.0), (-1.0, 1.0)]).unwrap(), &[40, 30]).unwrap();
    let (tp, _) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
    let (cvx, diags) = convex_hull(&tp, &[HullSettings::of(HullKind::Cno), HullSettings::of(HullKind::Irno)]).unwrap();
    assert_eq!(diags[0].kind, HullKind::Cno);
    assert_eq!(diags[1].kind, HullKind::Irno);
    let acc = accuracy(&f, &cvx, 100, 3).unwrap();
    assert!(acc.max_abs_exact.unwrap() < 1e-10, "{acc:?}");
    let (_, checked, acc2) =
        convex_hull_checked(&tp, &[HullSettings::of(HullKind::Cno), HullSettings::of(HullKind::Irno)], &f, 100, 3).unwrap();
    assert_eq!(checked[0].off_grid_error, Some(acc2.max_abs_interpolated));
    assert!(acc2.max_abs_interpolated < 1e-2 && acc2.max_abs_interpolated > 0.0);
    for p in random_points(&grid, 50, 9) {
        let a = tp.eval(&p, OutOfDomain::Error).unwrap()[(0, 0)];
        let b = cvx.eval(&p, OutOfDomain::Error).unwrap()[(0, 0)];
        assert!((a - b).abs() < 1e-10);
    }
}

#[test]
fn bad_input_gets_typed_errors() {
    let mut u = curve(30, 3);
    u[(4, 1)] = f64::NAN;
    assert!(matches!(hull(u.as_ref(), &HullSettings::default()), Err(CoreError::NonFiniteInput { row: 4, col: 1, .. })));
    let short = curve(30, 3).as_ref().subrows(0, 3).to_owned();
    assert!(matches!(hull(short.as_ref(), &HullSettings::default()), Err(CoreError::Shape { .. })));
    let mut def = curve(30, 3);
    for i in 0..30 {
        def[(i, 2)] = 2.0 * def[(i, 1)];
    }
    assert!(matches!(hull(def.as_ref(), &HullSettings::default()), Err(CoreError::NotConvexifiable { .. })));
    // Prescribed samples that do not enclose the others: the middle samples of a convex curve.
    let u = curve(50, 3);
    let bad = HullSettings::of(HullKind::Prescribed(vec![20, 25, 30]));
    assert!(matches!(hull(u.as_ref(), &bad), Err(CoreError::NotConvexifiable { .. })));
    let wrong = HullSettings::of(HullKind::Prescribed(vec![0, 49]));
    assert!(matches!(hull(u.as_ref(), &wrong), Err(CoreError::NotConvexifiable { .. })));
    assert!("xyz".parse::<HullKind>().is_err());
    assert_eq!("cno".parse::<HullKind>().unwrap(), HullKind::Cno);
}

#[test]
fn no_that_does_not_exist_is_reported() {
    // A circle's samples: no simplex with sample vertices can enclose a circle's other samples.
    let m = 60;
    let u = Mat::from_fn(m, 3, |i, j| {
        let t = 2.0 * std::f64::consts::PI * i as f64 / m as f64;
        [1.0, t.cos(), t.sin()][j]
    });
    let err = hull(u.as_ref(), &HullSettings::of(HullKind::No)).unwrap_err();
    assert!(matches!(err, CoreError::NotConvexifiable { .. }), "{err}");
    assert!(err.to_string().contains("CNO"));
}

#[test]
fn errors_carry_their_final_fields_and_settings_are_validated() {
    // A failing IRNO says how far it got (a finite residual, not a NaN placeholder).
    let u = curve(50, 4);
    let s = HullSettings { newton_iterations: 1, newton_tol: 0.0, ..HullSettings::of(HullKind::Irno) };
    match hull(u.as_ref(), &s) {
        Err(CoreError::HullNotConverged { kind, iterations, residual }) => {
            assert_eq!(kind, HullKind::Irno);
            assert_eq!(iterations, 1);
            assert!(residual.is_finite() && residual > 0.0, "{residual}");
        }
        other => panic!("expected HullNotConverged, got {other:?}"),
    }
    // The mode of a TP model's hull is in the error, for every kind of failure.
    let f = FnModel::new(2, 1, 2, |p, o| {
        o[0] = p[0] + p[0] * p[0] * p[1];
        o[1] = (3.0 * p[1]).sin();
    });
    let grid = Grid::equidistant(&Domain::new(&[(0.0, 1.0), (0.0, 1.0)]).unwrap(), &[30, 30]).unwrap();
    let (tp, _) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
    let e = convex_hull(&tp, &[HullSettings::of(HullKind::Cno), s.clone()]).unwrap_err();
    match &e {
        CoreError::InMode { mode: 1, source } => assert!(matches!(**source, CoreError::HullNotConverged { .. }), "{e}"),
        other => panic!("expected the error of mode 1, got {other}"),
    }
    assert!(e.to_string().starts_with("mode 1: IRNO hull did not converge"), "{e}");
    assert!(matches!(e.root(), CoreError::HullNotConverged { .. }));
    // Settings out of range are refused by name.
    for (bad, name) in [
        (HullSettings { max_evals: 0, ..Default::default() }, "max_evals"),
        (HullSettings { ftol: f64::NAN, ..Default::default() }, "ftol"),
        (HullSettings { newton_tol: 2.0, ..Default::default() }, "newton_tol"),
        (HullSettings { cno_norm: -1.0, ..Default::default() }, "cno_norm"),
    ] {
        match hull(u.as_ref(), &bad) {
            Err(CoreError::InvalidSetting { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: {other:?}"),
        }
    }
}

/// Seeded random weighting matrices as a HOSVD leaves them: [1, f₁ … f_{r−1}] orthonormalised,
/// the fⱼ smooth random curves of t ∈ [0, 1] (`curve`) or a Gaussian point cloud.
fn random_weights(rng: &mut tp_core::rng::SplitMix64, m: usize, r: usize, curve: bool) -> Mat<f64> {
    let coeffs: Vec<f64> = (0..r * 8).map(|_| rng.normal()).collect();
    let cloud: Vec<f64> = (0..m * r).map(|_| rng.normal()).collect();
    Mat::from_fn(m, r, |i, j| {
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

/// Issue 19's seed robustness at fast sizes (the full sizes: `cargo bench --bench
/// hull_robustness`): on 20 seeded random weight sets (r = 3–5, M = 50–183, curves and clouds), the
/// default seed's CNO objective and MVS volume are within 1 % of the best of 8 seeds in at least
/// 95 % of the cases; and every result reports its objective and its spread over the starts. (With the Nelder–Mead multistart this replaced, seed 0 was
/// 1.7 % (CNO) and 4.6 % (MVS) off the best of 8 seeds on the TORA's rank-5 mode: `cargo run
/// --release --example hull_seeds` against 5367e92.)
#[test]
fn cno_and_mvs_defaults_are_within_one_percent_of_the_best_seed() {
    let mut rng = tp_core::rng::SplitMix64::new(19);
    let sets: Vec<Mat<f64>> = (0..20).map(|c| random_weights(&mut rng, 50 + 7 * c, 3 + c % 3, c % 2 == 0)).collect();
    for kind in [HullKind::Cno, HullKind::Mvs] {
        let value = |u: &Mat<f64>, seed| {
            let h = hull(u.as_ref(), &HullSettings { kind: kind.clone(), seed, ..Default::default() }).unwrap();
            let d = &h.diagnostics;
            let spread = d.spread.as_ref().expect("an optimised hull reports the spread over its starts");
            assert_eq!(d.objective, Some(if kind == HullKind::Mvs { d.volume.unwrap() } else { spread.best }));
            assert!(spread.near_best >= 1 && spread.starts >= 30 && spread.best <= spread.median && spread.median <= spread.worst);
            // Recomputed from the weights: CNO's ‖(−ln maxᵢ)ᵢ‖₄ is the reported objective.
            if kind == HullKind::Cno {
                let direct = d.column_max.iter().map(|m| (-m.ln()).powi(4)).sum::<f64>().powf(0.25);
                assert!((direct - spread.best).abs() <= 1e-9 * (1.0 + direct), "{direct} vs {}", spread.best);
            }
            d.objective.unwrap()
        };
        let within = sets
            .iter()
            .filter(|u| {
                let default = value(u, 0);
                let best = (1..8).map(|s| value(u, s)).fold(default, f64::min);
                default <= 1.01 * best + 1e-12
            })
            .count();
        assert!(within >= 19, "{kind}: the default is within 1 % of the best of 8 seeds in only {within} of 20 cases");
    }
}
