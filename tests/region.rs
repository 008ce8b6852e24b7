//! The certified-against-observed stability map on the wing: the certificate is sound (every
//! certified initial state converges, and V = zᵀX⁻¹z never grows along a loop whose plant is the
//! TP model itself), its boundary lies at level 1, and bad settings are errors.

#[allow(dead_code)]
mod common;

use faer::Mat;
use tpkit::lmi::{InvariantSettings, LmiStatus};
use tpkit::sim::{Dynamics, LoopPlant, LoopSettings, LoopSpec, Schedule, TpScheduler, VertexWeights, WingPlant};
use tpkit::studies::region::{Observed, RegionSettings, SliceAxis, certified_scale, stability_region};

fn wing_c() -> Mat<f64> {
    let c = tpkit::sim::AeroelasticWing::c_matrix();
    Mat::from_fn(c.len(), c[0].len(), |i, j| c[i][j])
}

fn slice(points: usize) -> RegionSettings {
    RegionSettings {
        axes: [SliceAxis { state: 0, range: (-0.05, 0.05), points }, SliceAxis { state: 1, range: (-1.2, 1.2), points }],
        base: None,
        convergence: 0.02,
        invariant: InvariantSettings::default(),
    }
}

/// The TP model itself as the plant: ẋ = Σ_r w_r(p) [A_r B_r] [x; u], p = (U, α, ḣ, α̇).
struct TpPlant {
    vertices: Vec<Mat<f64>>,
    scheduler: std::sync::Mutex<TpScheduler>,
    speed: f64,
}

impl Dynamics for TpPlant {
    fn n_states(&self) -> usize {
        4
    }
    fn n_inputs(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<(), tpkit::core::ModelError> {
        let mut w = vec![0.0; self.vertices.len()];
        self.scheduler.lock().unwrap().vertex_weights(&[self.speed, x[1], x[2], x[3]], &mut w);
        for (i, d) in dx.iter_mut().enumerate() {
            *d = w.iter().zip(&self.vertices).map(|(wr, v)| wr * ((0..4).map(|j| v[(i, j)] * x[j]).sum::<f64>() + v[(i, 4)] * u[0])).sum();
        }
        Ok(())
    }
}

#[test]
fn the_certified_region_is_sound_and_inside_the_observed_one() {
    let art = common::coarse_wing_design();
    let gains = art.design.gains().unwrap();
    let plant = WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    let spec = plant.loop_spec(&art.model, &gains);
    let ls = LoopSettings { t_final: 3.0, dt: 2e-4, record_every: 50, ..Default::default() };
    let map = stability_region(LoopPlant::PointWise(&plant), &spec, &ls, &slice(11)).unwrap();
    assert_eq!(map.certificate, LmiStatus::Solved);
    let c = map.counts;
    eprintln!("DBG ref {} corner {} {:?}", map.reference_scale, map.corner_scale, c);
    assert_eq!(c.points, 121);
    assert!(c.certified >= 1, "{c:?}");
    assert_eq!(c.certified_not_converged, 0, "{c:?}");
    // The observed region is far larger than the certified one, and not everything converges
    // (|α(0)| = 1.2 rad diverges).
    assert!(c.converged > 2 * c.certified && c.converged < c.points, "{c:?}");
    assert!(map.observed.contains(&Observed::Diverged));
    // The boundary is at level 1 and encloses the certified points.
    assert!(map.certified_boundary.len() > 100);
    let (lo, hi) = (0..map.observed.len()).filter(|&k| map.certified(k)).fold((f64::INFINITY, 0.0f64), |(lo, hi), k| {
        let h = map.values[0][k / 11].abs();
        (lo.min(h), hi.max(h))
    });
    let reach = map.certified_boundary.iter().fold(0.0f64, |m, p| m.max(p.0.abs()));
    assert!(lo == 0.0 && hi <= reach, "{hi} {reach}");

    // V = zᵀX⁻¹z along a run of the TP model itself from a certified state on the boundary's
    // inside: never grows (up to rounding) and ends near 0.
    let (status, beta) = certified_scale(&spec, &[0.01, 0.1, 0.0, 0.0], None, &InvariantSettings::default()).unwrap();
    assert_eq!(status, LmiStatus::Solved);
    assert!(beta > 0.05 && beta < 5.0, "{beta}");
    let faces = tpkit::studies::region::state_faces(&spec, 4).unwrap();
    // The certificate is over the slice U = 20 m/s of Ω (8 vertex systems), as simulated.
    let (at_u, at_u_gains) = tpkit::studies::region::constant_slice(&spec).unwrap();
    assert_eq!((at_u.vertex_count(), at_u_gains.vertex_count()), (8, 8));
    let sys = tpkit::lmi::PolytopicSystem::from_tp(&at_u, 4, 1, Some(&wing_c())).unwrap();
    let paper = [0.01, 0.1, 0.0, 0.0];
    let z0: Vec<f64> = paper.iter().chain(paper.iter()).copied().collect();
    let e = tpkit::lmi::invariant_ellipsoid(&sys, &at_u_gains, &faces, std::slice::from_ref(&z0), &InvariantSettings::default()).unwrap();
    assert_eq!(e.scale, beta);
    // Over the whole of Ω (every U, 24 vertex systems) the certificate is smaller, not larger.
    let whole = tpkit::lmi::PolytopicSystem::from_tp(&art.model, 4, 1, Some(&wing_c())).unwrap();
    let e_all = tpkit::lmi::invariant_ellipsoid(&whole, &gains, &faces, &[z0], &InvariantSettings::default()).unwrap();
    assert_eq!(e_all.status, LmiStatus::Solved);
    assert!(e_all.scale > 0.0 && e_all.scale <= beta * (1.0 + 1e-6), "{} vs {beta}", e_all.scale);
    let x0 = paper.map(|v| 0.99 * beta * v);
    assert!((e.level(&x0, &[0.0; 4]).unwrap() - 0.99 * 0.99).abs() < 1e-9);
    let tp_plant = TpPlant { vertices: art.model.vertices(), scheduler: TpScheduler::new(&art.model).into(), speed: 20.0 };
    let r =
        tpkit::sim::simulate_loop(&tp_plant, &spec, &x0, &LoopSettings { t_final: 3.0, dt: 1e-3, record_every: 1, ..Default::default() })
            .unwrap();
    let levels: Vec<f64> = r.states.iter().zip(&r.estimates).map(|(x, xh)| e.level(x, xh).unwrap()).collect();
    assert!(levels[0] < 1.0);
    for w in levels.windows(2) {
        assert!(w[1] <= w[0] * (1.0 + 1e-9) + 1e-14, "V grew: {} -> {}", w[0], w[1]);
    }
    assert!(*levels.last().unwrap() < 1e-3 * levels[0], "{:?}", levels.last());
    assert_eq!(r.time_outside_domain, 0.0);
}

#[test]
fn settings_the_certificate_cannot_cover_are_errors() {
    let art = common::coarse_wing_design();
    let gains = art.design.gains().unwrap();
    let plant = WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    let spec =
        |schedule| LoopSpec { model: &art.model, c: wing_c(), gains: &gains, schedule, saturation: None, disturbance: None, noise: None };
    let ls = LoopSettings { t_final: 0.01, ..Default::default() };
    let run = |spec: &LoopSpec<'_>, s: &RegionSettings| {
        stability_region(LoopPlant::PointWise(&plant), spec, &ls, s).map(|_| ()).unwrap_err().to_string()
    };
    assert!(run(&spec(Schedule::Estimated(plant.schedule())), &slice(3)).contains("true state"));
    let true_state = spec(Schedule::TrueState(plant.schedule()));
    let mut same = slice(3);
    same.axes[1].state = 0;
    assert!(run(&true_state, &same).contains("both slice axes"));
    let mut one = slice(3);
    one.axes[0].points = 1;
    assert!(run(&true_state, &one).contains("points"));
    let mut bad = slice(3);
    bad.base = Some(vec![0.0; 3]);
    assert!(run(&true_state, &bad).contains("base state"));
}

#[test]
fn the_study_reports_its_guarantee_by_default() {
    let s = tpkit::study::WingStudySettings {
        grid_points: 14,
        t_final: 0.01,
        decay: tpkit::study::DecayChoice::Fixed(1.0),
        ..Default::default()
    };
    let (rep, art) = tpkit::study::run_wing_study(&s, &mut |_, _| {}).unwrap();
    let g = rep.guarantee.as_ref().expect("on by default");
    assert_eq!(g.certificate, LmiStatus::Solved);
    // The same number as the region's own call on the same design.
    let gains = art.design.gains().unwrap();
    let plant = WingPlant { wing: tpkit::sim::AeroelasticWing::default(), speed: 20.0 };
    let spec = plant.loop_spec(&art.model, &gains);
    let (_, beta) = certified_scale(&spec, &s.initial_state, None, &InvariantSettings::default()).unwrap();
    assert_eq!(g.certified_scale, beta);
    assert_eq!(g.initial_state_certified, beta >= 1.0);
    assert!(g.l2_gain.is_some_and(|v| v.is_finite() && v > 1.0), "{:?}", g.l2_gain);
    let json = serde_json::to_value(&rep).unwrap();
    assert!(json["guarantee"]["certified_scale"].is_number());
    let (plain, _) = tpkit::study::run_wing_study(&tpkit::study::WingStudySettings { guarantee: false, ..s }, &mut |_, _| {}).unwrap();
    assert!(plain.guarantee.is_none() && serde_json::to_value(&plain).unwrap().get("guarantee").is_none());
}
