//! Pair blocks implied by their vertex blocks (B_r = B_s, or C_r = C_s for an observer) are not
//! handed to the solver: the optimum is the one of the full set of blocks, the certificate still
//! checks every pair, and the left-out blocks hold at the returned point.

mod common;

use faer::Mat;
use tp_core::rng::SplitMix64;
use tp_lmi::*;

/// 12 vertices, 3 states, 1 input; B_r takes one of three values (class r mod 3), A_r varies, C = I.
/// With `spread` > 0 every B_r is moved by spread·(r + 1) in its first entry: no two agree.
fn polytope(spread: f64) -> PolytopicSystem {
    let mut g = SplitMix64::new(1);
    let n = 3;
    let a0 = common::mildly_unstable(&mut g, n);
    let b0 = Mat::from_fn(n, 1, |_, _| g.normal());
    let bs: Vec<Mat<f64>> = (0..3).map(|_| &b0 + Mat::from_fn(n, 1, |_, _| 0.2 * g.normal())).collect();
    let a = (0..12).map(|_| &a0 + Mat::from_fn(n, n, |_, _| 0.1 * g.normal())).collect();
    let b = (0..12)
        .map(|r| {
            let mut b = bs[r % 3].clone();
            b[(0, 0)] += spread * (r + 1) as f64;
            b
        })
        .collect();
    PolytopicSystem::new(a, b, vec![Mat::identity(n, n); 12]).unwrap()
}

fn pair_blocks(d: &LmiSolution) -> usize {
    d.verification.blocks.iter().filter(|b| b.label.contains("pair")).count()
}

#[test]
fn input_classes_group_equal_input_matrices_to_the_tolerance() {
    assert_eq!(polytope(0.0).input_classes(), (0..12).map(|r| r % 3).collect::<Vec<_>>());
    // Rounding far below the tolerance joins; 10⁻⁹ does not.
    assert_eq!(polytope(1e-15).input_classes(), (0..12).map(|r| r % 3).collect::<Vec<_>>());
    assert_eq!(polytope(1e-9).input_classes(), (0..12).collect::<Vec<_>>());
}

#[test]
fn implied_pairs_are_left_out_with_the_same_optimum_and_a_full_certificate() {
    // Half the largest rate (the search's probes are built the same way: compare them too).
    let t = DecayTarget::StateFeedback(ControllerSettings::default());
    let search = DecaySearchSettings { max_rate: 30.0, ..Default::default() };
    let (same, apart) = (polytope(0.0), polytope(1e-9));
    let (a, b) = (max_decay_rate(&same, &t, &search).unwrap(), max_decay_rate(&apart, &t, &search).unwrap());
    let (ra, rb) = (a.report.decay_rate.unwrap(), b.report.decay_rate.unwrap());
    assert!(ra > 0.1 && (ra - rb).abs() <= 2e-3, "largest rate {ra} against {rb} with every pair");
    let cs = ControllerSettings {
        decay_rate: 0.5 * ra,
        objective: ControllerObjective::MinInputBound,
        initial_state_bound: Some(1.0),
        ..Default::default()
    };
    let d = decay_state_feedback(&same, &cs).unwrap();
    let full = decay_state_feedback(&apart, &cs).unwrap();
    assert!(d.status.is_feasible() && full.status.is_feasible(), "{:?} {:?}", d.status, full.status);
    // 66 pairs; the three classes of four hold 3 · 6 = 18 implied ones.
    assert_eq!((pair_blocks(&full.solution), pair_blocks(&d.solution)), (66, 48));
    let (mu, mu_full) = (d.input_bound.unwrap(), full.input_bound.unwrap());
    assert!((mu - mu_full).abs() <= 1e-6 * mu_full, "minimal input bound {mu} against {mu_full} with every pair");
    // The certificate checks all 66 pairs, the left-out ones included, at the returned point.
    let x = from_rows(d.x.as_ref().unwrap());
    let m: Vec<Mat<f64>> = (0..12).map(|r| &from_rows(&d.gains.as_ref().unwrap()[r]) * &x).collect();
    let rate = certified_decay_rate(&same, x.as_ref(), &m, true);
    assert!(rate >= cs.decay_rate, "certified {rate} over every pair");
    assert!((d.certified_decay_rate.unwrap() - rate).abs() < 1e-12);
}

#[test]
fn an_observer_with_a_constant_output_matrix_has_no_pair_blocks() {
    let sys = polytope(1e-9);
    let os = ObserverSettings { decay_rate: 0.5, ..Default::default() };
    let cs = ControllerSettings { decay_rate: 0.5, ..Default::default() };
    let d = output_feedback(&sys, &cs, &os).unwrap();
    assert!(d.observer.status.is_feasible(), "{:?}", d.observer.status);
    assert_eq!(pair_blocks(&d.observer.solution), 0);
    assert_eq!(pair_blocks(&d.controller.solution), 66);
    // Every pair of the dual system (A_rᵀ, C_rᵀ) certified at the returned point: its X is the
    // observer's P and its M_r = K_rᵀ P (K_r = P⁻¹ M_rᵀ).
    let dual = sys.dual();
    let x = from_rows(d.observer.p.as_ref().unwrap());
    let m: Vec<Mat<f64>> = (0..12).map(|r| from_rows(&d.observer.gains.as_ref().unwrap()[r]).transpose().to_owned() * &x).collect();
    let rate = certified_decay_rate(&dual, x.as_ref(), &m, true);
    assert!(rate >= os.decay_rate - 1e-9, "observer certified {rate} over every pair");
}

/// 6 vertices, 3 states, 1 input; A_r varies, B is the same for all (moved by spread·(r + 1) in
/// its first entry when spread > 0), C = I.
fn one_input_class(spread: f64) -> PolytopicSystem {
    let mut g = SplitMix64::new(7);
    let n = 3;
    let a0 = common::mildly_unstable(&mut g, n);
    let b0 = Mat::from_fn(n, 1, |_, _| g.normal());
    let a = (0..6).map(|_| &a0 + Mat::from_fn(n, n, |_, _| 0.1 * g.normal())).collect();
    let b = (0..6)
        .map(|r| {
            let mut b = b0.clone();
            b[(0, 0)] += spread * (r + 1) as f64;
            b
        })
        .collect();
    PolytopicSystem::new(a, b, vec![Mat::identity(n, n); 6]).unwrap()
}

#[test]
fn the_loop_analysis_checks_implied_pairs_at_its_point_with_the_same_gamma() {
    // One B and one C: every pair block of the (x, e) loop is the sum of its vertex blocks.
    let (same, apart) = (one_input_class(0.0), one_input_class(1e-9));
    let cs = ControllerSettings { decay_rate: 0.3, ..Default::default() };
    let d = output_feedback(&same, &cs, &ObserverSettings { decay_rate: 0.9, ..Default::default() }).unwrap();
    assert!(d.status.is_feasible(), "{:?}", d.status);
    let gains = d.gains().unwrap();
    let run = |sys: &PolytopicSystem| {
        hinf_observer_loop(sys, &PerformanceChannels::input_disturbance(sys), &gains, &PerformanceSettings::default()).unwrap()
    };
    let (a, b) = (run(&same), run(&apart));
    assert!(a.status.is_feasible() && b.status.is_feasible(), "{:?} {:?}", a.status, b.status);
    // The record of each verifies all 15 pair blocks at the returned point, the left-out ones too.
    assert_eq!((pair_blocks(&a.solution), pair_blocks(&b.solution)), (15, 15));
    assert!(a.solution.verification.passed);
    assert!((a.bound - b.bound).abs() <= 1e-6 * b.bound, "γ {} against {} with every pair", a.bound, b.bound);
}
