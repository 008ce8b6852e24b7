//! The decay-rate search, the state scaling, the certificate and the statuses: regression tests
//! for false verdicts found by fault injection, and monotonicity of every objective in α.

use faer::Mat;
use tp_lmi::*;

fn chain(n: usize) -> (Mat<f64>, Mat<f64>, Mat<f64>) {
    // ẋᵢ = xᵢ₊₁, ẋₙ = u, y = x₁: controllable and observable, every decay rate is achievable.
    let a = Mat::from_fn(n, n, |i, j| if j == i + 1 { 1.0 } else { 0.0 });
    let b = Mat::from_fn(n, 1, |i, _| if i == n - 1 { 1.0 } else { 0.0 });
    let c = Mat::from_fn(1, n, |_, j| if j == 0 { 1.0 } else { 0.0 });
    (a, b, c)
}

fn off() -> Scaling {
    Scaling::Off
}

/// Seeded random polytopes (4 states, 1 input, 2 outputs) with a stabilising state feedback and
/// a stable observer at α = 0: not every random draw has one.
fn stabilisable(vertices: usize, count: usize) -> Vec<PolytopicSystem> {
    let mut out = Vec::new();
    for seed in 0..50 {
        let sys = PolytopicSystem::random(seed, vertices, 4, 1, 2);
        let c = decay_state_feedback(&sys, &ControllerSettings { decay_rate: 0.05, ..Default::default() }).unwrap();
        let o = decay_observer(&sys, &ObserverSettings { decay_rate: 0.05, ..Default::default() }).unwrap();
        if c.status.is_feasible() && o.status.is_feasible() {
            out.push(sys);
        }
        if out.len() == count {
            return out;
        }
    }
    panic!("fewer than {count} stabilisable seeds");
}

#[test]
fn a_controllable_chain_at_a_high_rate_is_not_called_infeasible() {
    // Regression: unscaled, Clarabel certified this (feasible) problem PrimalInfeasible at α = 30.
    let (a, b, c) = chain(4);
    let sys = PolytopicSystem::new(vec![a.clone()], vec![b.clone()], vec![c]).unwrap();
    let unscaled = decay_state_feedback(&sys, &ControllerSettings { decay_rate: 30.0, scaling: off(), ..Default::default() }).unwrap();
    let d = decay_state_feedback(&sys, &ControllerSettings { decay_rate: 30.0, ..Default::default() }).unwrap();
    assert!(d.status.is_feasible(), "{:?} (unscaled: {:?})", d.status, unscaled.status);
    // The explicit certificate: the returned gain places every eigenvalue left of −30.
    let f = from_rows(&d.gains.unwrap()[0]);
    assert!(spectral_abscissa((&a - &b * &f).as_ref()) <= -30.0);
    assert!(d.certified_decay_rate.unwrap() >= 30.0);
}

#[test]
fn a_state_similarity_does_not_change_the_verdict() {
    // Regression: after x = T x̃ with T = diag(1, 10⁴, 1, 1) the same (feasible) problem was
    // certified PrimalInfeasible; equilibration undoes the similarity.
    let (a, b, c) = chain(4);
    let t = [1.0, 1e4, 1.0, 1.0];
    let a2 = Mat::from_fn(4, 4, |i, j| a[(i, j)] * t[j] / t[i]);
    let b2 = Mat::from_fn(4, 1, |i, _| b[(i, 0)] / t[i]);
    let c2 = Mat::from_fn(1, 4, |_, j| c[(0, j)] * t[j]);
    let sys = PolytopicSystem::new(vec![a2.clone()], vec![b2.clone()], vec![c2]).unwrap();
    let s = ControllerSettings { decay_rate: 2.0, ..Default::default() };
    let d = decay_state_feedback(&sys, &s).unwrap();
    assert!(d.status.is_feasible(), "{:?}", d.status);
    let f = from_rows(&d.gains.unwrap()[0]);
    assert!(spectral_abscissa((&a2 - &b2 * &f).as_ref()) <= -2.0);
}

#[test]
fn a_tiny_output_matrix_gives_the_scaled_gain() {
    // Regression: observer(A, 10⁻⁴ C, 0.5) with the minimal-gain objective ended SolverFailed
    // although the unscaled problem is solved and K/10⁻⁴ solves the scaled one.
    let (a, b, c) = chain(4);
    let small = &c * faer::Scale(1e-4);
    let big = PolytopicSystem::new(vec![a.clone()], vec![b.clone()], vec![c.clone()]).unwrap();
    let tiny = PolytopicSystem::new(vec![a.clone()], vec![b], vec![small.clone()]).unwrap();
    let s = ObserverSettings { decay_rate: 0.5, ..Default::default() };
    let reference = decay_observer(&big, &s).unwrap();
    assert!(reference.status.is_feasible());
    let d = decay_observer(&tiny, &s).unwrap();
    assert!(d.status.is_feasible(), "{:?}", d.status);
    let k = from_rows(&d.gains.unwrap()[0]);
    assert!(spectral_abscissa((&a - &k * &small).as_ref()) <= -0.5);
    // K/10⁻⁴ of the reference solves the scaled problem as well (the same error dynamics).
    let kref = from_rows(&reference.gains.unwrap()[0]) * faer::Scale(1e4);
    assert!(spectral_abscissa((&a - &kref * &small).as_ref()) <= -0.5);
}

#[test]
fn equilibration_undoes_a_power_of_two_similarity_exactly() {
    let sys = stabilisable(3, 1).remove(0);
    let sc = StateScaling { state: vec![1.0, 1024.0, 0.5, 8.0], input: 4.0, output: 0.25 };
    // A badly scaled copy of the system, and the scaling that undoes it exactly.
    let bad = sc.apply(&sys).unwrap();
    let undo = StateScaling { state: sc.state.iter().map(|d| 1.0 / d).collect(), input: 1.0 / sc.input, output: 1.0 / sc.output };
    let round_trip = undo.apply(&bad).unwrap();
    for r in 0..sys.len() {
        assert_eq!(round_trip.a(r), sys.a(r), "powers of two scale exactly");
        assert_eq!(round_trip.b(r), sys.b(r));
    }
    // Round trip X = D X̃ D and M = s_u M̃ D.
    let x = Mat::from_fn(4, 4, |i, j| if i == j { 2.0 } else { 0.1 });
    let back = sc.unscale_lyapunov(x.as_ref());
    for i in 0..4 {
        for j in 0..4 {
            assert_eq!(back[(i, j)], sc.state[i] * x[(i, j)] * sc.state[j]);
        }
    }
    // The scaled system's design maps back to a design of the original with the same rate.
    let s = ControllerSettings { decay_rate: 0.5, ..Default::default() };
    let d_raw = decay_state_feedback(&sys, &ControllerSettings { scaling: Scaling::Off, ..s.clone() }).unwrap();
    let d_auto = decay_state_feedback(&sys, &s).unwrap();
    let d_undo = decay_state_feedback(&bad, &ControllerSettings { scaling: Scaling::Given(undo), ..s }).unwrap();
    for d in [&d_raw, &d_auto, &d_undo] {
        assert!(d.status.is_feasible(), "{:?}", d.status);
        assert!(d.certified_decay_rate.unwrap() >= 0.5);
    }
    assert!(d_raw.vertex_abscissa.unwrap() <= -0.5 + 1e-9 && d_auto.vertex_abscissa.unwrap() <= -0.5 + 1e-9);
}

#[test]
fn well_scaled_data_gives_the_same_largest_rate_with_and_without_scaling() {
    for (seed, sys) in stabilisable(4, 2).into_iter().enumerate() {
        let rate = |scaling: Scaling| {
            let t = DecayTarget::StateFeedback(ControllerSettings { scaling, ..Default::default() });
            max_decay_rate(&sys, &t, &DecaySearchSettings::default()).unwrap().report.decay_rate.unwrap()
        };
        let (a, b) = (rate(Scaling::Auto), rate(Scaling::Off));
        assert!((a - b).abs() < 2e-3, "seed {seed}: {a} vs {b}");
    }
}

#[test]
fn the_margin_search_agrees_with_bisection_on_random_polytopes() {
    for (seed, sys) in stabilisable(6, 3).into_iter().enumerate() {
        let run = |method| {
            let t = DecayTarget::StateFeedback(ControllerSettings::default());
            max_decay_rate(&sys, &t, &DecaySearchSettings { method, max_rate: 50.0, ..Default::default() }).unwrap()
        };
        let (m, b) = (run(SearchMethod::Margin), run(SearchMethod::Bisection));
        let (rm, rb) = (m.report.decay_rate.unwrap(), b.report.decay_rate.unwrap());
        assert!(
            (rm - rb).abs() < 2e-3,
            "seed {seed}: margin {rm} ({} solves), bisection {rb} ({} solves)",
            m.report.solves,
            b.report.solves
        );
        assert!(m.report.solves <= b.report.solves, "seed {seed}: {} vs {}", m.report.solves, b.report.solves);
        // The design used is the verified solve at the reported rate.
        let d = m.controller.unwrap();
        assert!(d.status.is_feasible() && d.decay_rate == rm && d.certified_decay_rate.unwrap() >= rm);
    }
}

#[test]
fn output_feedback_search_holds_the_observer_to_its_rule() {
    let sys = stabilisable(6, 1).remove(0);
    let t = DecayTarget::OutputFeedback {
        controller: ControllerSettings::default(),
        observer: ObserverSettings::default(),
        observer_factor: 3.0,
    };
    let found = max_decay_rate(&sys, &t, &DecaySearchSettings::default()).unwrap();
    let rep = &found.report;
    assert!(rep.outcome.has_design(), "{rep:?}");
    let (c, o) = (found.controller.unwrap(), found.observer.unwrap());
    assert!(c.status.is_feasible() && o.status.is_feasible());
    assert!((o.decay_rate - 3.0 * c.decay_rate).abs() < 1e-12);
    assert!(o.vertex_abscissa.unwrap() <= -o.decay_rate + 1e-9 && c.vertex_abscissa.unwrap() <= -c.decay_rate + 1e-9);
    assert_eq!(rep.decay_rate, Some(c.decay_rate));
}

#[test]
fn no_stabilising_design_is_a_report_not_an_error() {
    // x1' = x1 (unstable, no input), x2' = −x2 + u.
    let a = Mat::from_fn(2, 2, |i, j| if i == j { [1.0, -1.0][i] } else { 0.0 });
    let b = Mat::from_fn(2, 1, |i, _| if i == 1 { 1.0 } else { 0.0 });
    let c = Mat::from_fn(1, 2, |_, j| if j == 0 { 1.0 } else { 0.0 });
    let sys = PolytopicSystem::new(vec![a], vec![b], vec![c]).unwrap();
    let found = max_decay_rate(&sys, &DecayTarget::StateFeedback(ControllerSettings::default()), &DecaySearchSettings::default()).unwrap();
    assert_eq!(found.report.outcome, SearchOutcome::NoStabilisingDesign);
    assert!(found.report.decay_rate.is_none());
    let d = found.controller.unwrap();
    assert!(!d.status.is_feasible(), "{:?}", d.status);
}

#[test]
fn an_output_feedback_failure_names_its_half_and_labels_its_blocks() {
    // The controller is fine; the observer cannot see x2 = unstable: observer infeasible.
    let a = Mat::from_fn(2, 2, |i, j| if i == j { [-1.0, 1.0][i] } else { 0.0 });
    let b = Mat::from_fn(2, 1, |_, _| 1.0);
    let c = Mat::from_fn(1, 2, |_, j| if j == 0 { 1.0 } else { 0.0 });
    let sys = PolytopicSystem::new(vec![a], vec![b], vec![c]).unwrap();
    let d = output_feedback(&sys, &ControllerSettings::default(), &ObserverSettings::default()).unwrap();
    assert!(!d.status.is_feasible());
    assert_eq!(d.failed_part, Some(DesignPart::Observer));
    assert!(d.message.starts_with("observer"), "{}", d.message);
    assert!(d.observer.solution.verification.blocks.iter().any(|b| b.label.starts_with("observer vertex")));
    assert!(d.controller.solution.verification.blocks.iter().any(|b| b.label.starts_with("controller vertex")));
}

/// Feasible at α ⇒ feasible at every α' < α, for every objective.
fn assert_monotone(name: &str, verdicts: &[(f64, bool)]) {
    let first_no = verdicts.iter().position(|v| !v.1).unwrap_or(verdicts.len());
    assert!(verdicts[first_no..].iter().all(|v| !v.1), "{name}: verdicts not monotone in α: {verdicts:?}");
}

#[test]
fn every_objective_is_monotone_in_the_rate() {
    for (seed, sys) in stabilisable(4, 2).into_iter().enumerate() {
        // Rates up to 20 s⁻¹ (an observer of these systems can be made much faster; a minimal-gain
        // design at 10³ s⁻¹ is another question, see the search's backoff).
        let search = |t: DecayTarget| {
            let s = DecaySearchSettings { max_rate: 20.0, ..Default::default() };
            max_decay_rate(&sys, &t, &s).unwrap().report.decay_rate.unwrap()
        };
        let top_c = search(DecayTarget::StateFeedback(ControllerSettings::default()));
        let top_o = search(DecayTarget::Observer(ObserverSettings::default()));
        let rates = |top: f64| (0..10).map(move |k| top * (0.1 + 0.12 * k as f64)).collect::<Vec<_>>();
        for obj in [ControllerObjective::Feasibility, ControllerObjective::MinInputBound] {
            let v: Vec<(f64, bool)> = rates(top_c)
                .into_iter()
                .map(|a| {
                    let s = ControllerSettings { decay_rate: a, objective: obj, initial_state_bound: Some(1.0), ..Default::default() };
                    (a, decay_state_feedback(&sys, &s).unwrap().status.is_feasible())
                })
                .collect();
            assert_monotone(&format!("seed {seed} controller {obj:?}"), &v);
            assert!(v[..8].iter().all(|x| x.1), "seed {seed} {obj:?}: below the largest rate every design must solve: {v:?}");
        }
        for obj in [ObserverObjective::Feasibility, ObserverObjective::MinGain] {
            let v: Vec<(f64, bool)> = rates(top_o)
                .into_iter()
                .map(|a| {
                    (
                        a,
                        decay_observer(&sys, &ObserverSettings { decay_rate: a, objective: obj, ..Default::default() })
                            .unwrap()
                            .status
                            .is_feasible(),
                    )
                })
                .collect();
            assert_monotone(&format!("seed {seed} observer {obj:?}"), &v);
            assert!(v[..8].iter().all(|x| x.1), "seed {seed} {obj:?}: {v:?}");
        }
    }
}

#[test]
fn a_feasibility_design_reuses_the_searchs_point_and_it_passes_the_decay_blocks() {
    let sys = stabilisable(6, 1).remove(0);
    let run = |objective, initial_state_bound| {
        let t = DecayTarget::StateFeedback(ControllerSettings { objective, initial_state_bound, ..Default::default() });
        max_decay_rate(&sys, &t, &DecaySearchSettings { max_rate: 50.0, ..Default::default() }).unwrap()
    };
    let found = run(ControllerObjective::Feasibility, None);
    let d = found.controller.unwrap();
    assert!(d.status.is_feasible(), "{:?}", d.status);
    assert_eq!((d.solution.solver_status.as_str(), d.solution.iterations, d.solves), (CANDIDATE_STATUS, 0, 0));
    // Every solve counted is a probe's.
    let probes: usize = found.report.steps.iter().filter(|s| s.kind == StepKind::Margin).map(|s| s.solves).sum();
    assert_eq!(found.report.solves, probes);
    // Independently of the search: the vertex blocks (A_r − B_r F_r) X + X (…)ᵀ + 2αX ⪯ 0 at the
    // claimed rate, and the certificate recomputed from (X, M_r = F_r X).
    let alpha = d.decay_rate;
    let x = from_rows(d.x.as_ref().unwrap());
    let f: Vec<Mat<f64>> = d.gains.as_ref().unwrap().iter().map(|g| from_rows(g)).collect();
    for r in 0..sys.len() {
        let acl = sys.a(r) - sys.b(r) * &f[r];
        let blk = &acl * &x + &x * acl.transpose() + &x * (2.0 * alpha);
        let lmax = blk.self_adjoint_eigenvalues(faer::Side::Lower).unwrap().into_iter().fold(f64::NEG_INFINITY, f64::max);
        let scale = (0..4).map(|i| blk[(i, i)].abs()).fold(1.0, f64::max);
        assert!(lmax <= 1e-9 * scale, "vertex {r}: λ_max {lmax:e}");
    }
    // (M_r comes back through the published gains F_r = M_r X⁻¹, which costs digits when X is
    // ill-conditioned: the certificate agrees to 1e-5, and proves the claim.)
    let m: Vec<Mat<f64>> = f.iter().map(|f| f * &x).collect();
    let again = certified_decay_rate_for(&sys, x.as_ref(), &m, ControllerSettings::default().pair_conditions());
    assert!(again >= alpha && (again - d.certified_decay_rate.unwrap()).abs() <= 1e-5 * again, "{again} vs {:?}", d.certified_decay_rate);
    // A design with an objective of its own is solved.
    let min_input = run(ControllerObjective::MinInputBound, Some(1.0)).controller.unwrap();
    assert!(min_input.status.is_feasible() && min_input.solution.iterations > 0 && min_input.solution.solver_status != CANDIDATE_STATUS);
}

#[test]
fn the_final_designs_are_the_same_whether_their_attempts_run_beside_each_other_or_in_turn() {
    // On two cores the final designs' default-scaling attempt runs beside the first, and the
    // observer's design beside the controller's; on a rayon worker (a pool of one thread here)
    // both run in turn. Same designs, solve counts and search steps, to the bit.
    let in_turn = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let mut final_solves = Vec::new();
    for sys in stabilisable(6, 3) {
        for objective in [ControllerObjective::MinInputBound, ControllerObjective::Feasibility] {
            let t = DecayTarget::OutputFeedback {
                controller: ControllerSettings { objective, initial_state_bound: Some(1.0), ..Default::default() },
                observer: ObserverSettings::default(),
                observer_factor: 3.0,
            };
            let s = DecaySearchSettings { max_rate: 20.0, ..Default::default() };
            let beside = max_decay_rate(&sys, &t, &s).unwrap();
            let turn = in_turn.install(|| max_decay_rate(&sys, &t, &s).unwrap());
            let (cb, ct) = (beside.controller.unwrap(), turn.controller.unwrap());
            let (ob, ot) = (beside.observer.unwrap(), turn.observer.unwrap());
            assert_eq!((cb.status, cb.decay_rate, cb.input_bound, cb.solves), (ct.status, ct.decay_rate, ct.input_bound, ct.solves));
            assert_eq!(cb.gains, ct.gains);
            assert_eq!((ob.status, ob.decay_rate, ob.gain_bound, ob.solves), (ot.status, ot.decay_rate, ot.gain_bound, ot.solves));
            assert_eq!(ob.gains, ot.gains);
            assert_eq!(beside.report.solves, turn.report.solves);
            let key =
                |r: &DecaySearchReport| r.steps.iter().map(|s| (s.part, s.kind, s.rule, s.rate, s.status, s.solves)).collect::<Vec<_>>();
            assert_eq!(key(&beside.report), key(&turn.report));
            final_solves.push(cb.solves);
        }
    }
    println!("controller final design solves: {final_solves:?}");
}
