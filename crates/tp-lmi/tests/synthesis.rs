//! Known answers and randomised checks of the LMI layer and the theorems.

use faer::Mat;
use tp_lmi::*;

fn m(rows: &[&[f64]]) -> Mat<f64> {
    Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

#[test]
fn lyapunov_of_a_stable_matrix_meets_every_margin() {
    let a = m(&[&[-1.0, 2.0], &[0.0, -3.0]]);
    let mut p = LmiProblem::new();
    let pv = p.sym_var(2);
    let pe = Expr::sym(pv);
    p.psd(pe.sub(&Expr::identity(2, 1.0)), 0.0, "P ⪰ I").unwrap();
    p.nsd(pe.lmul(a.transpose()).add(&pe.rmul(a.as_ref())), 1e-3, "AᵀP + PA ≺ 0").unwrap();
    p.minimize_trace(pv);
    let sol = solve(&p, &LmiSettings::default()).unwrap();
    assert_eq!(sol.status, LmiStatus::Solved);
    assert!(sol.verification.passed);
    // Independent check of the returned P.
    let pm = pv.value(&sol.x);
    let lyap = a.transpose() * &pm + &pm * &a;
    let ev = lyap.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
    assert!(ev[1] <= -1e-3 * (1.0 - 1e-6), "{ev:?}");
    let evp = pm.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
    assert!(evp[0] >= 1.0 - 1e-7);
}

#[test]
fn unstable_uncontrollable_mode_is_reported_infeasible() {
    // x1' = x1 (unstable, no input), x2' = −x2 + u.
    let a = m(&[&[1.0, 0.0], &[0.0, -1.0]]);
    let b = m(&[&[0.0], &[1.0]]);
    let c = m(&[&[1.0, 0.0]]);
    let sys = PolytopicSystem::new(vec![a], vec![b], vec![c]).unwrap();
    let d = decay_state_feedback(&sys, &ControllerSettings::default()).unwrap();
    assert_eq!(d.status, LmiStatus::Infeasible, "{:?}", d.solution.solver_status);
    assert!(d.gains.is_none());
    assert!(!d.status.is_feasible());
    assert!(d.solution.clone().ensure_feasible().is_err());
}

#[test]
fn two_vertex_scalar_system_has_the_hand_computed_input_bound() {
    // ẋ = a_r x + u, a = (1, 2). With u = −F x, X ⪰ φ², M_r ≥ (a_r + α) X and
    // μ² ≥ M_r² / X the smallest input bound is μ* = (max a_r + α) φ, at the rate α + δ that the
    // LMIs are solved at (δ = the design's rate margin).
    let sys = PolytopicSystem::new(vec![m(&[&[1.0]]), m(&[&[2.0]])], vec![m(&[&[1.0]]); 2], vec![m(&[&[1.0]]); 2]).unwrap();
    let (alpha, phi) = (0.5, 2.0);
    let s = ControllerSettings {
        decay_rate: alpha,
        objective: ControllerObjective::MinInputBound,
        initial_state_bound: Some(phi),
        ..Default::default()
    };
    let d = decay_state_feedback(&sys, &s).unwrap();
    assert!(d.status.is_feasible(), "{:?}", d.status);
    let mu = d.input_bound.unwrap();
    assert!(d.rate_margin > 0.0 && d.rate_margin < 1e-3);
    assert!((mu - (2.0 + alpha + d.rate_margin) * phi).abs() < 1e-5, "μ = {mu}");
    let f = d.gains.as_ref().unwrap();
    // Each closed-loop vertex a_r − F_r is at most −α.
    for (r, a) in [1.0, 2.0].iter().enumerate() {
        assert!(a - f[r][0][0] <= -alpha + 1e-6, "vertex {r}: {}", a - f[r][0][0]);
    }
    assert!(d.vertex_abscissa.unwrap() <= -alpha + 1e-6);
}

#[test]
fn random_polytopes_get_verified_gains_with_the_decay_rate() {
    let alpha = 0.3;
    let mut solved = 0;
    for seed in 0..6 {
        let sys = PolytopicSystem::random(seed, 4, 3, 1, 2);
        let d = output_feedback(
            &sys,
            &ControllerSettings { decay_rate: alpha, ..Default::default() },
            &ObserverSettings { decay_rate: alpha, ..Default::default() },
        )
        .unwrap();
        if !d.status.is_feasible() {
            // An infeasible draw is an honest outcome, but it must say so consistently.
            assert!(d.controller.gains.is_none() || d.observer.gains.is_none());
            continue;
        }
        solved += 1;
        assert!(d.controller.solution.verification.passed && d.observer.solution.verification.passed);
        let f = d.controller.gains.as_ref().unwrap();
        let k = d.observer.gains.as_ref().unwrap();
        for r in 0..sys.len() {
            let fr = from_rows(&f[r]);
            let kr = from_rows(&k[r]);
            let ac = sys.a(r) - sys.b(r) * &fr;
            let ao = sys.a(r) - &kr * sys.c(r);
            assert!(spectral_abscissa(ac.as_ref()) <= -alpha + 1e-6, "seed {seed} vertex {r} controller");
            assert!(spectral_abscissa(ao.as_ref()) <= -alpha + 1e-6, "seed {seed} vertex {r} observer");
        }
        // Pair blocks exist and were verified: R(R−1)/2 per problem.
        let pairs = d.controller.solution.verification.blocks.iter().filter(|b| b.label.contains("pair")).count();
        assert_eq!(pairs, 6);
    }
    assert!(solved >= 4, "only {solved} of 6 random systems were feasible");
}

#[test]
fn a_fixed_input_bound_is_searched_by_bisection_to_the_scalar_answer() {
    // ẋ = x + u with |F| bounded through the input bound μ = 3 at φ = 1: F ≤ 3 ⇒ α ≤ F − 1 = 2.
    let sys = PolytopicSystem::new(vec![m(&[&[1.0]])], vec![m(&[&[1.0]])], vec![m(&[&[1.0]])]).unwrap();
    let s = ControllerSettings { initial_state_bound: Some(1.0), input_bound: Some(3.0), ..Default::default() };
    let found =
        max_decay_rate(&sys, &DecayTarget::StateFeedback(s), &DecaySearchSettings { tol: 1e-3, max_rate: 10.0, ..Default::default() })
            .unwrap();
    let rep = &found.report;
    assert_eq!(rep.method, SearchMethod::Bisection, "a fixed bound is not homogeneous: bisection");
    assert_eq!(rep.outcome, SearchOutcome::Found);
    let rate = rep.decay_rate.unwrap();
    assert!((rate - 2.0).abs() < 2e-3, "{rep:?}");
    assert!(rep.bracket.1.unwrap() > rate);
    let d = found.controller.unwrap();
    assert!(d.status.is_feasible() && d.certified_decay_rate.unwrap() >= rate);
}

#[test]
fn bad_input_is_a_typed_error() {
    let a = m(&[&[1.0, 0.0], &[0.0, 1.0]]);
    assert!(matches!(PolytopicSystem::new(vec![], vec![], vec![]), Err(LmiError::NoVertices)));
    // Regression: zero states reached Clarabel and panicked there.
    let zero = PolytopicSystem::new(vec![Mat::zeros(0, 0)], vec![Mat::zeros(0, 1)], vec![Mat::zeros(1, 0)]);
    assert!(matches!(&zero, Err(LmiError::Shape { what, .. }) if what.contains("states")), "{zero:?}");
    assert!(matches!(PolytopicSystem::new(vec![a.clone()], vec![m(&[&[1.0]])], vec![m(&[&[1.0, 0.0]])]), Err(LmiError::Shape { .. })));
    let nan = m(&[&[f64::NAN, 0.0], &[0.0, 1.0]]);
    assert!(matches!(
        PolytopicSystem::new(vec![nan], vec![m(&[&[1.0], &[0.0]])], vec![m(&[&[1.0, 0.0]])]),
        Err(LmiError::NonFinite { .. })
    ));
    let sys = PolytopicSystem::new(vec![a], vec![m(&[&[1.0], &[0.0]])], vec![m(&[&[1.0, 0.0]])]).unwrap();
    let s = ControllerSettings { decay_rate: -1.0, ..Default::default() };
    assert!(matches!(decay_state_feedback(&sys, &s), Err(LmiError::InvalidSetting { name: "decay_rate", .. })));
    let s = ControllerSettings { objective: ControllerObjective::MinInputBound, ..Default::default() };
    assert!(matches!(decay_state_feedback(&sys, &s), Err(LmiError::InvalidSetting { name: "initial_state_bound", .. })));
    let mut p = LmiProblem::new();
    let v = p.mat_var(2, 2);
    assert!(matches!(p.psd(Expr::mat(v), 0.0, "asym"), Err(LmiError::NotSymmetric { .. })));
    assert!(matches!(p.psd(Expr::zeros(2, 3), 0.0, "rect"), Err(LmiError::Shape { .. })));
    assert!(matches!(solve(&LmiProblem::new(), &LmiSettings::default()), Err(LmiError::InvalidSetting { .. })));
}

#[test]
fn observer_gain_bound_holds() {
    let sys = PolytopicSystem::random(0, 6, 4, 1, 2);
    let o = decay_observer(&sys, &ObserverSettings { decay_rate: 1.0, ..Default::default() }).unwrap();
    assert!(o.status.is_feasible());
    let kappa = o.gain_bound.unwrap();
    for k in o.gains.as_ref().unwrap() {
        let km = from_rows(k);
        let s = km.singular_values().unwrap()[0];
        assert!(s <= kappa * (1.0 + 1e-6), "‖K‖ = {s} > κ = {kappa}");
    }
    assert!(o.vertex_abscissa.unwrap() <= -1.0 + 1e-6);
}

#[test]
fn the_fingerprint_tells_vertex_data_and_its_order_apart() {
    let sys = PolytopicSystem::random(3, 4, 3, 1, 2);
    let same = PolytopicSystem::random(3, 4, 3, 1, 2);
    assert_eq!(sys.fingerprint(), same.fingerprint());
    let (a, b, c): (Vec<_>, Vec<_>, Vec<_>) = (0..4).rev().map(|r| (sys.a(r).clone(), sys.b(r).clone(), sys.c(r).clone())).fold(
        (vec![], vec![], vec![]),
        |mut acc, (a, b, c)| {
            acc.0.push(a);
            acc.1.push(b);
            acc.2.push(c);
            acc
        },
    );
    let reversed = PolytopicSystem::new(a.clone(), b.clone(), c.clone()).unwrap();
    assert_ne!(sys.fingerprint(), reversed.fingerprint(), "another vertex order is other data for the gains");
    let mut a2 = a.clone();
    a2[1][(0, 0)] += 1e-15;
    assert_ne!(PolytopicSystem::new(a2, b.clone(), c.clone()).unwrap().fingerprint(), reversed.fingerprint());
    // −0 and +0 are the same number.
    let zero = |s: f64| faer::Mat::from_fn(1, 1, |_, _| s * 0.0);
    let one = faer::Mat::from_fn(1, 1, |_, _| 1.0);
    let p = PolytopicSystem::new(vec![zero(1.0)], vec![one.clone()], vec![one.clone()]).unwrap();
    let n = PolytopicSystem::new(vec![zero(-1.0)], vec![one.clone()], vec![one]).unwrap();
    assert_eq!(p.fingerprint(), n.fingerprint());
}
