//! Every hull kind completes the wing study with a verified design, and the decay-rate search
//! needs few solves (issue: synthesis that finishes).

use tpkit::core::hull::HullKind;
use tpkit::lmi::{DesignPart, StepKind};
use tpkit::study::{DecayChoice, WingStudySettings, run_wing_study};

/// Closed-loop vertex spectral abscissae may exceed −α by this much (eigenvalue rounding).
const ABSCISSA_TOL: f64 = 1e-6;

#[test]
fn every_hull_kind_completes_with_a_verified_design() {
    for hull in [HullKind::Cno, HullKind::Snnn, HullKind::Irno, HullKind::Ino, HullKind::Mvs, HullKind::Box] {
        let s = WingStudySettings { grid_points: 30, t_final: 1.0, hull: hull.clone(), ..Default::default() };
        let (rep, _) = run_wing_study(&s, &mut |_, _| {}).unwrap_or_else(|e| panic!("{hull}: {e}"));
        let l = &rep.lmi;
        assert!(l.status.is_feasible(), "{hull}: {:?} {}", l.status, l.message);
        assert!(l.failed_part.is_none());
        for (p, alpha) in [(&l.controller, l.controller_decay_rate), (&l.observer, l.observer_decay_rate)] {
            assert!(p.certified_decay_rate.unwrap() >= alpha, "{hull}: certified {:?} < {alpha}", p.certified_decay_rate);
            assert!(p.vertex_abscissa.unwrap() <= -alpha + ABSCISSA_TOL * alpha.max(1.0), "{hull}: {:?} vs −{alpha}", p.vertex_abscissa);
        }
        assert!((l.observer_decay_rate - 3.0 * l.controller_decay_rate).abs() < 1e-9);
        assert!(l.controller_decay_rate > 2.0, "{hull}: {}", l.controller_decay_rate);
        assert_eq!(rep.metrics.len(), 2);
    }
}

#[test]
fn the_paper_grid_cno_rate_is_bracketed_to_1e3_with_few_solves() {
    // The paper's 102⁴ grid, CNO: the controller's largest rate to 10⁻³ in at most six solves in
    // all (search probes plus the final design); plain bisection from [0, 8] needs 14. (Issue 19's
    // BFGS vertices took 7–10 while an estimate probe was kept 5 % of the bracket off its lower
    // end, farther than the tolerance: now at most 2/3 of it, and the probe beside the estimate
    // closes the bracket.)
    let s = WingStudySettings { t_final: 0.5, decay: DecayChoice::Largest { tol: 1e-3, max: 20.0 }, ..Default::default() };
    let (rep, _) = run_wing_study(&s, &mut |_, _| {}).unwrap();
    let search = rep.lmi.search.as_ref().unwrap();
    let (lo, hi) = (search.bracket.0, search.bracket.1.unwrap());
    assert!(hi - lo <= 1e-3 && lo > 2.0, "bracket [{lo}, {hi}]");
    let controller_solves: usize = search.steps.iter().filter(|s| s.part == DesignPart::Controller).map(|s| s.solves).sum();
    let probes = search.steps.iter().filter(|s| s.part == DesignPart::Controller && s.kind == StepKind::Margin).count();
    assert!(controller_solves <= 6, "{controller_solves} controller solves ({probes} probes): {:#?}", search.steps);
    // The design used is solved below the bracket, never on its boundary.
    assert!(rep.lmi.controller_decay_rate < lo && rep.lmi.controller_decay_rate > lo - 1e-3);
    assert!(rep.lmi.status.is_feasible());
}

/// The wing's vertex systems for a hull on an n⁴ grid.
fn wing_vertices(hull: HullKind, points: usize) -> tpkit::lmi::PolytopicSystem {
    use tpkit::core::hull::{HullSettings, convex_hull};
    use tpkit::core::{Domain, Grid, TransformSettings, tp_transform};
    let omega = Domain::new(&[(14.0, 25.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]).unwrap();
    let grid = Grid::equidistant(&omega, &[points; 4]).unwrap();
    let (tp, _) = tp_transform(&tpkit::sim::AeroelasticWing::default().qlpv(), &grid, &TransformSettings::default()).unwrap();
    let (cvx, _) = convex_hull(&tp, &[HullSettings::of(hull)]).unwrap();
    let c = tpkit::sim::AeroelasticWing::c_matrix();
    let c = faer::Mat::from_fn(2, 4, |i, j| c[i][j]);
    tpkit::lmi::PolytopicSystem::from_tp(&cvx, 4, 1, Some(&c)).unwrap()
}

#[test]
fn the_raw_snnn_observer_is_feasible_with_the_state_scaling() {
    // Regression: on the wing's SNNN vertices (paper grid) the minimal-gain observer was
    // VerificationFailed at 30 s⁻¹ and Infeasible at 100 s⁻¹, where the feasibility objective
    // (and a diagonal similarity diag(1, 1, s, s)) solves.
    use tpkit::lmi::{ObserverObjective, ObserverSettings, decay_observer, from_rows, spectral_abscissa};
    let sys = wing_vertices(HullKind::Snnn, 102);
    for rate in [30.0, 100.0] {
        for objective in [ObserverObjective::MinGain, ObserverObjective::Feasibility] {
            let d = decay_observer(&sys, &ObserverSettings { decay_rate: rate, objective, ..Default::default() }).unwrap();
            assert!(d.status.is_feasible(), "{rate} {objective:?}: {:?}", d.status);
            assert!(!d.scaling.is_identity(), "the default scales the raw SNNN data");
            assert!(d.certified_decay_rate.unwrap() >= rate);
            for (r, k) in d.gains.as_ref().unwrap().iter().enumerate() {
                let k = from_rows(k);
                assert!(spectral_abscissa((sys.a(r) - &k * sys.c(r)).as_ref()) <= -rate * (1.0 - 1e-9));
            }
        }
    }
}

/// Feasible at α ⇒ feasible at every α' < α.
fn assert_monotone(name: &str, verdicts: &[(f64, bool)]) {
    let first_no = verdicts.iter().position(|v| !v.1).unwrap_or(verdicts.len());
    assert!(verdicts[first_no..].iter().all(|v| !v.1), "{name}: verdicts not monotone in α: {verdicts:?}");
}

#[test]
fn every_objective_is_monotone_in_the_rate_on_the_wing() {
    use tpkit::lmi::{
        ControllerObjective, ControllerSettings, DecaySearchSettings, DecayTarget, ObserverObjective, ObserverSettings, decay_observer,
        decay_state_feedback, max_decay_rate,
    };
    let sys = wing_vertices(HullKind::Cno, 30);
    let top = |t: DecayTarget| {
        max_decay_rate(&sys, &t, &DecaySearchSettings { max_rate: 40.0, ..Default::default() }).unwrap().report.decay_rate.unwrap()
    };
    let tc = top(DecayTarget::StateFeedback(ControllerSettings::default()));
    let to = top(DecayTarget::Observer(ObserverSettings::default()));
    let rates = |t: f64| (0..10).map(move |k| t * (0.1 + 0.12 * k as f64));
    let phi = (0.01f64 * 0.01 + 0.1 * 0.1).sqrt();
    for objective in [ControllerObjective::Feasibility, ControllerObjective::MinInputBound] {
        let v: Vec<(f64, bool)> = rates(tc)
            .map(|a| {
                let s = ControllerSettings { decay_rate: a, objective, initial_state_bound: Some(phi), ..Default::default() };
                (a, decay_state_feedback(&sys, &s).unwrap().status.is_feasible())
            })
            .collect();
        assert_monotone(&format!("controller {objective:?}"), &v);
        assert!(v[..8].iter().all(|x| x.1), "controller {objective:?}: every rate below the largest solves: {v:?}");
    }
    for objective in [ObserverObjective::Feasibility, ObserverObjective::MinGain] {
        let v: Vec<(f64, bool)> = rates(to)
            .map(|a| {
                (
                    a,
                    decay_observer(&sys, &ObserverSettings { decay_rate: a, objective, ..Default::default() })
                        .unwrap()
                        .status
                        .is_feasible(),
                )
            })
            .collect();
        assert_monotone(&format!("observer {objective:?}"), &v);
        assert!(v[..8].iter().all(|x| x.1), "observer {objective:?}: {v:?}");
    }
}

#[test]
fn the_main_jobs_designs_are_the_same_with_their_final_attempts_in_turn() {
    // The main job's minimal-input controller design fails in the probe's scaling and is solved
    // in the default one: on two cores that attempt runs beside the first, after the observer's
    // design on the same thread. On a rayon worker (a pool of one thread) they run in turn:
    // the same designs and search steps to the bit.
    let s = WingStudySettings { t_final: 0.05, ..Default::default() };
    let (rep, art) = run_wing_study(&s, &mut |_, _| {}).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let (rep1, art1) = pool.install(|| run_wing_study(&s, &mut |_, _| {}).unwrap());
    let search = rep.lmi.search.as_ref().unwrap();
    let key = |r: &tpkit::lmi::DecaySearchReport| {
        r.steps.iter().map(|s| (s.part, s.kind, s.rule, s.rate, s.status, s.solves)).collect::<Vec<_>>()
    };
    assert_eq!(key(search), key(rep1.lmi.search.as_ref().unwrap()));
    assert_eq!(art.design.controller.gains, art1.design.controller.gains);
    assert_eq!(art.design.observer.gains, art1.design.observer.gains);
    assert_eq!(art.design.controller.input_bound, art1.design.controller.input_bound);
    // The guarantee's two certificates side by side, one closed-loop run after each: the
    // same certificates and runs as one after the other.
    let guarantee = |r: &tpkit::study::StudyReport| r.guarantee.as_ref().map(|g| (g.certificate, g.certified_scale, g.l2_gain));
    assert!(guarantee(&rep).is_some_and(|g| g.2.is_some()), "{:?}", rep.guarantee);
    assert_eq!(guarantee(&rep), guarantee(&rep1));
    for g in [&rep.guarantee, &rep1.guarantee].map(|g| g.as_ref().unwrap()) {
        let halves = [g.ellipsoid_seconds, g.l2_gain_seconds];
        assert!(halves[0] > 0.0 && halves[1] > 0.0 && g.seconds >= halves[0].max(halves[1]), "{g:?}");
    }
    assert_eq!(art.responses.len(), 2);
    for (a, b) in art.responses.iter().zip(&art1.responses) {
        assert_eq!(a.states.as_flat(), b.states.as_flat());
    }
    // The attempt beside the first was the one used (two solves in the final design's step).
    let last = search.steps.iter().rfind(|s| s.part == DesignPart::Controller && s.kind == StepKind::Design).unwrap();
    assert_eq!(last.solves, 2, "{:#?}", search.steps);
}
