//! The design search of the wing study (`tpkit wing --design paper`): every design verified, the
//! closest run reproduced through the public API, the frontier's Pareto marks by brute force.

use tpkit::core::hull::{HullKind, HullSettings, convex_hull_checked};
use tpkit::core::{Domain, Grid, OutOfDomain, TransformSettings, tp_transform};
use tpkit::lmi::{ControllerObjective, ControllerSettings, ObserverSettings, PolytopicSystem, output_feedback, spectral_abscissa};
use tpkit::sim::{AeroelasticWing, MetricSettings, ObserverController, Scheduling, SimSettings, WingPlant, signal_metrics, simulate};
use tpkit::studies::design::{DesignSearchSettings, HullLever, LyapunovLever, Target, run_wing_design};
use tpkit::study::{ObserverStart, WingStudySettings};

fn small() -> (WingStudySettings, DesignSearchSettings) {
    let s = WingStudySettings { grid_points: 12, t_final: 2.0, ..Default::default() };
    let ds = DesignSearchSettings {
        hulls: vec![HullKind::Cno, HullKind::Box],
        auto_hull: false,
        rate_fractions: vec![0.5, 0.9],
        refine: 1,
        passes: 1,
        ..Default::default()
    };
    (s, ds)
}

#[test]
fn every_design_is_verified_and_the_closest_run_is_reproduced_through_the_public_api() {
    let (s, ds) = small();
    let (rep, art) = run_wing_design(&s, &ds, &mut |_, _| {}).unwrap();
    let d = rep.design_search.as_ref().expect("the search's report");
    // 2 hulls × 2 rates × 2 normalisations, then one design refined with its 7 variants.
    assert_eq!(d.designs.len(), 8 + 7, "{:?}", d.designs.iter().map(|x| x.levers.label()).collect::<Vec<_>>());
    assert!(d.designs.iter().any(|x| x.levers.lyapunov == LyapunovLever::Airspeed));
    for x in d.designs.iter().filter(|x| x.status.is_feasible()) {
        let c = x.certified_decay_rate.expect("a feasible design certifies its rate");
        assert!(c >= x.levers.decay_rate, "{}: certified {c} < claimed {}", x.levers.label(), x.levers.decay_rate);
        assert_eq!((x.runs.len(), x.certified_scale.len()), (2, 2));
        assert!(x.certified_scale.iter().all(|b| b.is_finite() && *b >= 0.0));
    }
    // Every completed true-state run of a feasible design is a frontier point.
    let runs: usize = d.designs.iter().map(|x| x.runs.iter().filter(|r| r.true_state.completed()).count()).sum();
    assert_eq!(d.frontier.len(), runs);
    // Pareto marks by brute force.
    for (i, p) in d.frontier.iter().enumerate() {
        let beaten = |f: &dyn Fn(&tpkit::studies::design::FrontierPoint) -> f64| {
            d.frontier.iter().enumerate().any(|(j, q)| {
                j != i && f(q) <= f(p) && q.peak_control <= p.peak_control && (f(q) < f(p) || q.peak_control < p.peak_control)
            })
        };
        assert_eq!(p.pareto_plunge, !beaten(&|q| q.plunge_settling), "point {i}");
        assert_eq!(p.pareto_pitch, !beaten(&|q| q.pitch_settling), "point {i}");
    }
    // The best point is the smallest violation; the study's report is its design's.
    let b = &d.frontier[d.best.unwrap()];
    assert!(d.frontier.iter().all(|p| p.violation >= b.violation));
    assert_eq!(d.targets_met, b.violation == 0.0);
    let m = rep.metrics.iter().find(|m| m.scheduling == Scheduling::TrueState).unwrap();
    assert_eq!(rep.settings.observer_start, b.observer_start);
    assert_eq!((m.peak_control, m.plunge.as_ref().unwrap().settling_time), (b.peak_control, Some(b.plunge_settling)));
    // A target no run meets is named as binding.
    for t in d.targets.iter().filter(|t| t.met_by == 0) {
        assert!(d.conclusion.contains(&format!("{} binds", t.target)), "{}", d.conclusion);
    }
    assert_eq!(d.targets.iter().map(|t| t.target).collect::<Vec<_>>(), Target::ALL);

    // Reproduce the closest common-Lyapunov run from scratch: transform, hull, Theorem 1 with the
    // levers' settings, the observer started as the lever says, tp_sim's simulation and metrics.
    let k = d
        .frontier
        .iter()
        .enumerate()
        .filter(|(_, p)| d.designs[p.design].levers.lyapunov == LyapunovLever::Common)
        .min_by(|a, b| a.1.violation.total_cmp(&b.1.violation))
        .map(|(k, _)| k)
        .unwrap();
    let p = &d.frontier[k];
    let l = &d.designs[p.design].levers;
    let HullLever::Kind(kind) = &l.hull else { panic!("no auto hull in this search") };
    let wing = AeroelasticWing::default();
    let qlpv = wing.qlpv();
    let grid = Grid::equidistant(&Domain::new(&s.domain).unwrap(), &[12; 4]).unwrap();
    let (tp, _) = tp_transform(&qlpv, &grid, &TransformSettings::default()).unwrap();
    let (cvx, _, _) = convex_hull_checked(&tp, &[HullSettings::of(kind.clone())], &qlpv, 200, 7).unwrap();
    let c = faer::Mat::from_fn(2, 4, |i, j| if i == j { 1.0 } else { 0.0 });
    let sys = PolytopicSystem::from_tp(&cvx, 4, 1, Some(&c)).unwrap();
    let phi = (0.01f64 * 0.01 + 0.1 * 0.1).sqrt();
    let cs = ControllerSettings {
        decay_rate: l.decay_rate,
        objective: l.objective,
        initial_state_bound: (l.objective == ControllerObjective::MinInputBound || l.input_bound.is_some()).then_some(phi),
        input_bound: l.input_bound,
        relaxation: l.relaxation,
        pole_region: l.pole_region,
        ..Default::default()
    };
    let os = ObserverSettings { decay_rate: l.observer_factor * l.decay_rate, relaxation: l.relaxation, ..Default::default() };
    let design = output_feedback(&sys, &cs, &os).unwrap();
    assert!(design.status.is_feasible());
    let (f, kk) = (design.controller.gains.as_ref().unwrap(), design.observer.gains.as_ref().unwrap());
    let rows = vec![vec![1.0, 0.0, 0.0, 0.0], vec![0.0, 1.0, 0.0, 0.0]];
    let mut ctrl = ObserverController::<4, 1, 2>::new(&cvx, Some(&rows), f, kk).unwrap();
    let x0 = [0.01, 0.1, 0.0, 0.0];
    let estimate = match p.observer_start {
        ObserverStart::Zero => None,
        ObserverStart::FromOutput => Some(vec![0.01, 0.1, 0.0, 0.0]),
    };
    let ss = SimSettings { dt: 1e-4, t_final: 2.0, scheduling: Scheduling::TrueState, initial_estimate: estimate, ..Default::default() };
    let r = simulate(&WingPlant { wing: wing.clone(), speed: 20.0 }, &mut ctrl, &x0, &ss).unwrap();
    let ms = MetricSettings { settling_band: 0.02 };
    let (pitch, plunge) = (signal_metrics(&r.time, &r.state(1), &ms).unwrap(), signal_metrics(&r.time, &r.state(0), &ms).unwrap());
    let peak = r.input(0).iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + b.abs());
    assert!(close(pitch.settling_time.unwrap(), p.pitch_settling), "{pitch:?} vs {p:?}");
    assert!(close(plunge.settling_time.unwrap(), p.plunge_settling) && close(plunge.overshoot_percent, p.plunge_overshoot));
    assert!(close(pitch.overshoot_percent, p.pitch_overshoot) && close(peak, p.peak_control), "{peak} vs {}", p.peak_control);
    // The slowest pole at the equilibrium, from S(p) evaluated through the core and F(p) blended.
    let sp = cvx.eval(&[20.0, 0.0, 0.0, 0.0], OutOfDomain::Error).unwrap();
    let w = cvx.vertex_weights(&cvx.weights_at(&[20.0, 0.0, 0.0, 0.0], OutOfDomain::Error).unwrap());
    let fp: Vec<f64> = (0..4).map(|j| w.iter().zip(f).map(|(wr, fr)| wr * fr[0][j]).sum()).collect();
    let acl = faer::Mat::from_fn(4, 4, |i, j| sp[(i, j)] - sp[(i, 4)] * fp[j]);
    let a = spectral_abscissa(acl.as_ref());
    let reported = d.designs[p.design].equilibrium_abscissa.unwrap();
    assert!((a - reported).abs() <= 1e-9 * a.abs(), "{a} vs {reported}");
    assert_eq!(art.responses.len(), 2);
}

#[test]
fn the_search_is_deterministic_and_refuses_bad_settings() {
    let (s, mut ds) = small();
    ds.hulls = vec![HullKind::Box];
    ds.rate_fractions = vec![0.8];
    ds.refine = 0;
    let one = run_wing_design(&s, &ds, &mut |_, _| {}).unwrap().0.design_search.unwrap();
    let two = run_wing_design(&s, &ds, &mut |_, _| {}).unwrap().0.design_search.unwrap();
    assert_eq!(serde_json::to_string(&one.frontier).unwrap(), serde_json::to_string(&two.frontier).unwrap());
    ds.rate_fractions = vec![0.0];
    assert!(run_wing_design(&s, &ds, &mut |_, _| {}).is_err());
}
