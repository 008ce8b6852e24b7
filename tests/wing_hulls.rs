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
    // all (search probes plus the final design); plain bisection from [0, 8] needs 14.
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
