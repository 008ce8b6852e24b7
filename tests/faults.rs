//! Fault injection: inputs that used to abort, panic or answer silently wrong now give a typed
//! error or a correct result (issue: no abort, no silent wrong answer). Items are the issue's.

use tpkit::core::{CoreError, Domain, Grid, Spacing};
use tpkit::lmi::{LmiError, PolytopicSystem};
use tpkit::sim::{SimError, SimSettings};

mod common;

fn run(settings: &SimSettings) -> Result<tpkit::sim::Response, SimError> {
    common::simulate_wing_loop(&common::coarse_wing_design(), settings)
}

#[test]
fn item1_a_huge_horizon_is_refused_not_an_abort() {
    // Regression: t_final = 1e9 reserved 8·10¹² bytes up front and aborted the process.
    let e = run(&SimSettings { t_final: 1e9, record_every: 1, ..Default::default() }).unwrap_err();
    assert!(matches!(&e, SimError::TooLarge { unit: "steps", .. }), "{e}");
    let e = run(&SimSettings { t_final: 1e4, dt: 1e-4, record_every: 1, ..Default::default() }).unwrap_err();
    match &e {
        SimError::TooLarge { unit: "bytes", hint, .. } => assert!(hint.contains("record_every"), "{e}"),
        other => panic!("expected TooLarge bytes, got {other}"),
    }
    // The same horizon recording every 10⁵-th step is fine to ask for (not run here).
}

#[test]
fn item5_a_grid_that_does_not_span_the_domain_is_refused() {
    let omega = Domain::new(&[(-1.0, 1.0)]).unwrap();
    let e = Grid::new(&omega, &[Spacing::Custom(vec![-0.5, 0.0, 0.5])]).unwrap_err();
    assert!(matches!(e, CoreError::GridOutsideDomain { axis: 0, .. }), "{e}");
    // End points within rounding of the interval's are snapped onto them.
    let g = Grid::new(&omega, &[Spacing::Custom(vec![-1.0 + 1e-15, 0.0, 1.0 - 1e-15])]).unwrap();
    assert_eq!(g.axis(0).points(), &[-1.0, 0.0, 1.0]);
}

#[test]
fn item6_zero_states_are_a_shape_error() {
    let e = PolytopicSystem::new(vec![faer::Mat::zeros(0, 0)], vec![faer::Mat::zeros(0, 1)], vec![faer::Mat::zeros(1, 0)]).unwrap_err();
    assert!(matches!(e, LmiError::Shape { .. }), "{e}");
}

#[test]
fn item8_the_run_ends_exactly_at_t_final() {
    // Regression: t_final = 1.5e-4 with dt = 1e-4 stopped at 1e-4.
    let r = run(&SimSettings { t_final: 1.5e-4, dt: 1e-4, record_every: 1, ..Default::default() }).unwrap();
    assert_eq!(*r.time.last().unwrap(), 1.5e-4);
    assert_eq!(r.time.len(), 3);
    // A horizon shorter than one step is one shortened step.
    let r = run(&SimSettings { t_final: 5e-5, dt: 1e-4, record_every: 1, ..Default::default() }).unwrap();
    assert_eq!(r.time, vec![0.0, 5e-5]);
}

/// f(x, y) = [1 + x·e^y, sin(x)·y²; x·y, 2] scaled by `s`: ranks (3, 4) on 21 × 21.
fn scaled_model(s: f64) -> tpkit::core::FnModel<'static> {
    tpkit::core::FnModel::new(2, 2, 2, move |p, o| {
        let (x, y) = (p[0], p[1]);
        o.copy_from_slice(&[s * (1.0 + x * y.exp()), s * x.sin() * y * y, s * x * y, s * 2.0]);
    })
}

fn square_grid(m: usize) -> Grid {
    Grid::equidistant(&Domain::new(&[(-1.0, 1.0), (-1.0, 1.0)]).unwrap(), &[m, m]).unwrap()
}

#[test]
fn item4_extreme_magnitudes_give_the_same_model_scaled() {
    // Regression: at 1e-200 the sums of squares underflowed (σ 7.3 for 47.5, evaluate → 0); at
    // 1e-300 a rank was lost; at 1e160 the streaming SVD "did not converge".
    use tpkit::core::{HosvdSettings, MaskSource, OutOfDomain, TransformSettings, hosvd, hosvd_full, sample, tp_transform};
    let grid = square_grid(21);
    let (base, _) = tp_transform(&scaled_model(1.0), &grid, &TransformSettings::default()).unwrap();
    let base_sv = hosvd(&scaled_model(1.0), &grid, &HosvdSettings::default()).unwrap().singular_values().to_vec();
    assert_eq!(base.ranks(), vec![3, 4]);
    let p = [0.3, -0.7];
    let want = base.eval(&p, OutOfDomain::Error).unwrap();
    for s in [1e-300, 1e-200, 1e160, 1e300] {
        for mask in [MaskSource::default(), MaskSource::None] {
            let settings = TransformSettings { hosvd: HosvdSettings { mask: mask.clone(), ..Default::default() }, ..Default::default() };
            let (tp, rep) = tp_transform(&scaled_model(s), &grid, &settings).unwrap_or_else(|e| panic!("scale {s:e}: {e}"));
            assert_eq!(tp.ranks(), vec![3, 4], "scale {s:e} {mask:?}");
            for (a, b) in rep.singular_values.iter().flatten().zip(base_sv.iter().flatten()) {
                assert!((a / s - b).abs() <= 1e-11 * base_sv[0][0], "scale {s:e}: σ {a:e} vs {b:e}·s");
            }
            let got = tp.eval(&p, OutOfDomain::Error).unwrap();
            for i in 0..2 {
                for j in 0..2 {
                    assert!((got[(i, j)] / s - want[(i, j)]).abs() < 1e-10, "scale {s:e}: S({i},{j})");
                }
            }
        }
        // The dense reference path too.
        let full = hosvd_full(&sample(&scaled_model(s), &grid, 1 << 24).unwrap(), &HosvdSettings::default()).unwrap();
        assert_eq!(full.ranks(), &[3, 4]);
        assert!((full.singular_values()[0][0] / s - base_sv[0][0]).abs() < 1e-11 * base_sv[0][0]);
    }
    // Beyond f64: an overflow is a typed error, not ∞ in the report.
    let e = hosvd(&scaled_model(1e307), &square_grid(21), &HosvdSettings::default()).unwrap_err();
    assert!(matches!(e, CoreError::MagnitudeOverflow { .. }), "{e}");
}

#[test]
fn item4_hulls_of_scaled_weights_are_the_same_hull() {
    // Regression: hull(U·1e-200, box) returned W·T ≠ U; hull(U·1e150, sn) rows summing to 1.8e134;
    // hull(U·1e300, ·) "SVD did not converge".
    use tpkit::core::hull::{HullKind, HullSettings, hull};
    let (tp, _) = tpkit::core::tp_transform(&scaled_model(1.0), &square_grid(21), &Default::default()).unwrap();
    let u = tp.weights(1).clone();
    for kind in [HullKind::Sn, HullKind::Nn, HullKind::Snnn, HullKind::Irno, HullKind::Cno, HullKind::Mvs, HullKind::Box] {
        let h1 = hull(u.as_ref(), &HullSettings::of(kind.clone())).unwrap();
        for s in [1e-300, 1e-200, 1e150, 1e300] {
            let us = faer::Mat::from_fn(u.nrows(), u.ncols(), |i, j| u[(i, j)] * s);
            let h = hull(us.as_ref(), &HullSettings::of(kind.clone())).unwrap_or_else(|e| panic!("{kind} at {s:e}: {e}"));
            assert!(h.diagnostics.reconstruction_error / s < 1e-9, "{kind} at {s:e}: {}", h.diagnostics.reconstruction_error);
            if kind != HullKind::Sn {
                assert!(h.diagnostics.min_entry >= -1e-12, "{kind} at {s:e}: NN {}", h.diagnostics.min_entry);
            }
            if kind != HullKind::Nn {
                assert!(h.diagnostics.sn_error < 1e-12, "{kind} at {s:e}: SN {}", h.diagnostics.sn_error);
            }
            // Only SN's W is a function of U's geometry alone: the other kinds start from the
            // frame's singular basis, which for orthonormal HOSVD weights has a repeated singular
            // value and so rotates with round-off (any scale, not only extreme ones).
            if kind != HullKind::Sn {
                continue;
            }
            let dw = (0..h.w.nrows()).flat_map(|i| (0..h.w.ncols()).map(move |j| (i, j))).map(|(i, j)| (h.w[(i, j)] - h1.w[(i, j)]).abs());
            assert!(dw.fold(0.0, f64::max) < 1e-9, "{kind} at {s:e}: W differs");
            assert!((h.t[(0, 0)] / s - h1.t[(0, 0)]).abs() < 1e-9 * h1.t[(0, 0)].abs().max(1.0), "{kind} at {s:e}: T");
        }
    }
}

#[test]
fn item4_a_hull_that_fails_its_own_check_is_an_error() {
    // With a zero SN tolerance no floating-point hull passes its sum-normalisation check: the
    // failure is an error naming the check, never a returned hull.
    use tpkit::core::hull::{HullKind, HullSettings, hull};
    let (tp, _) = tpkit::core::tp_transform(&scaled_model(1.0), &square_grid(21), &Default::default()).unwrap();
    let mut s = HullSettings::of(HullKind::Cno);
    s.tolerances.sn = 0.0;
    s.tolerances.hull_reconstruction = 0.0;
    match hull(tp.weights(1).as_ref(), &s) {
        Err(CoreError::HullCheckFailed { check, value, .. }) => assert!(value > 0.0, "{check}"),
        other => panic!("expected HullCheckFailed, got {other:?}"),
    }
}

#[test]
fn item3_a_detected_mask_that_misses_a_dependency_is_widened() {
    // Entry (0, 0) depends on p₁ only where p₀ ∈ (0.45, 0.55): a window that the probes of the
    // first seed found below miss, so the detected mask is wrong; the check on held-out grid
    // points must find that and widen the entry.
    use tpkit::core::{
        FnModel, HosvdSettings, MaskSource, OutOfDomain, ProbeSettings, TransformSettings, detect_dependencies, tp_transform,
    };
    let bump = |x: f64| (0.05 - (x - 0.5).abs()).max(0.0);
    let f = FnModel::new(2, 1, 2, move |p, o| {
        o[0] = bump(p[0]) * p[1] + p[0];
        o[1] = 1.0;
    });
    let omega = Domain::new(&[(0.0, 1.0), (-1.0, 1.0)]).unwrap();
    let probe = (0..100)
        .map(|seed| ProbeSettings { probes: 2, seed, ..Default::default() })
        .find(|p| !detect_dependencies(&f, &omega, p).unwrap().depends(0, 0, 1))
        .expect("a seed whose probes miss the window");
    let grid = Grid::equidistant(&omega, &[101, 21]).unwrap();
    let settings = TransformSettings { hosvd: HosvdSettings { mask: MaskSource::Auto(probe), ..Default::default() }, ..Default::default() };
    let (tp, rep) = tp_transform(&f, &grid, &settings).unwrap();
    assert_eq!(rep.mask_widened, vec![(0, 0)]);
    let v = tp.eval(&[0.5, 1.0], OutOfDomain::Error).unwrap()[(0, 0)];
    assert!((v - 0.55).abs() < 1e-9, "S(0.5, 1) = {v}, model 0.55");
}

#[test]
fn item3_probes_on_the_faces_find_a_dependence_that_shows_only_there() {
    // The case: max(0, p₀ − 0.9)·p₁ on [0, 1] × [−1, 1] was detected as independent of p₁
    // and evaluate([1, 1]) returned −0.1.
    use tpkit::core::{FnModel, OutOfDomain, ProbeSettings, TransformSettings, detect_dependencies, tp_transform};
    let f = FnModel::new(2, 1, 2, |p, o| {
        o[0] = (p[0] - 0.9).max(0.0) * p[1];
        o[1] = 1.0;
    });
    let omega = Domain::new(&[(0.0, 1.0), (-1.0, 1.0)]).unwrap();
    assert!(detect_dependencies(&f, &omega, &ProbeSettings::default()).unwrap().depends(0, 0, 1));
    let (tp, rep) = tp_transform(&f, &Grid::equidistant(&omega, &[41, 41]).unwrap(), &TransformSettings::default()).unwrap();
    assert!(rep.mask_widened.is_empty());
    assert!((tp.eval(&[1.0, 1.0], OutOfDomain::Error).unwrap()[(0, 0)] - 0.1).abs() < 1e-12);
}

#[test]
fn item2_a_grid_beyond_the_sample_limit_is_refused_with_an_estimate() {
    use tpkit::core::{FnModel, HosvdSettings, MaskSource, hosvd};
    // 50¹⁰ points: refused at once (it "never stopped" before), with the time it would take.
    let f = FnModel::scalar(10, |p| p.iter().product());
    let grid = Grid::equidistant(&Domain::new(&[(0.0, 1.0); 10]).unwrap(), &[50; 10]).unwrap();
    let t0 = std::time::Instant::now();
    let e = hosvd(&f, &grid, &HosvdSettings { mask: MaskSource::None, ..Default::default() }).unwrap_err();
    assert!(t0.elapsed().as_secs_f64() < 1.0);
    match &e {
        CoreError::TooManySamples { samples, seconds, .. } => assert!(*samples > 9.7e16 && *seconds > 0.0, "{e}"),
        other => panic!("{other}"),
    }
    assert!(e.to_string().contains("max_samples"));
    // The limit counts every pass: a small limit refuses a small grid, a larger one runs it.
    let small = Grid::equidistant(&Domain::new(&[(0.0, 1.0); 2]).unwrap(), &[30, 30]).unwrap();
    let g = FnModel::scalar(2, |p| p[0] * p[1] + 1.0);
    let none = |max_samples| HosvdSettings { mask: MaskSource::None, max_samples, ..Default::default() };
    assert!(matches!(hosvd(&g, &small, &none(1000)), Err(CoreError::TooManySamples { .. })));
    assert_eq!(hosvd(&g, &small, &none(2000)).unwrap().ranks(), &[2, 2]);
}

#[test]
fn item1_review_too_many_vertices_for_the_lmis_is_refused_before_building() {
    use tpkit::lmi::{ControllerSettings, decay_state_feedback};
    // 3000 vertices: 4.5·10⁶ pair blocks, ~10 GB of coefficients. Refused up front, not an abort.
    let a = vec![faer::Mat::<f64>::identity(4, 4); 3000];
    let b = vec![faer::Mat::<f64>::from_fn(4, 1, |i, _| i as f64); 3000];
    let c = vec![faer::Mat::<f64>::from_fn(2, 4, |i, j| (i == j) as u8 as f64); 3000];
    let sys = PolytopicSystem::new(a, b, c).unwrap();
    let t0 = std::time::Instant::now();
    let e = decay_state_feedback(&sys, &ControllerSettings::default()).unwrap_err();
    assert!(matches!(e, LmiError::TooLarge { .. }), "{e}");
    assert!(t0.elapsed().as_secs_f64() < 1.0);
}

#[test]
fn item4_a_model_whose_magnitude_spans_600_decades_is_rescaled_not_reported_as_inf() {
    // The probes see 1e-300; one interior grid point is 1e300. At the probed scale that sample
    // overflows: the transformation must redo the work at the sample's scale, not report "inf".
    use tpkit::core::{FnModel, HosvdSettings, hosvd};
    let f =
        FnModel::scalar(
            2,
            |p| if (0.8..0.85).contains(&p[0]) && (0.15..0.2).contains(&p[1]) { 1e300 } else { 1e-300 * (1.0 + p[0] * p[1]) },
        );
    let grid = Grid::equidistant(&Domain::new(&[(0.0, 1.0), (0.0, 1.0)]).unwrap(), &[7, 7]).unwrap();
    let h = hosvd(&f, &grid, &HosvdSettings { reject_saturated_rank: false, ..Default::default() }).unwrap();
    assert!((h.singular_values()[0][0] / 1e300 - 1.0).abs() < 1e-12, "{:e}", h.singular_values()[0][0]);
}
