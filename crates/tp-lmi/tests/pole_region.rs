//! Pole regions (Chilali & Gahinet 1996) on polytopic designs: every vertex and every sampled
//! blend of the closed loop has its poles in the region (eigenvalues computed independently of
//! the LMIs), for state feedback and the observer, with the decay rate.

use faer::Mat;
use tp_core::rng::SplitMix64;
use tp_lmi::*;

fn polytope(seed: u64, vertices: usize) -> PolytopicSystem {
    let mut g = SplitMix64::new(seed);
    let n = 3;
    let a0 = Mat::from_fn(n, n, |_, _| g.normal());
    let b0 = Mat::from_fn(n, 1, |_, _| g.normal());
    let a = (0..vertices).map(|_| &a0 + Mat::from_fn(n, n, |_, _| 0.2 * g.normal())).collect();
    let b = (0..vertices).map(|_| &b0 + Mat::from_fn(n, 1, |_, _| 0.1 * g.normal())).collect();
    let c = Mat::from_fn(1, n, |_, j| if j == 0 { 1.0 } else { 0.0 });
    PolytopicSystem::new(a, b, vec![c; vertices]).unwrap()
}

fn blends(rn: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut g = SplitMix64::new(seed);
    let mut out: Vec<Vec<f64>> = (0..rn).map(|r| (0..rn).map(|k| if k == r { 1.0 } else { 0.0 }).collect()).collect();
    for _ in 0..100 {
        let raw: Vec<f64> = (0..rn).map(|_| -(g.uniform().max(1e-12)).ln()).collect();
        let s: f64 = raw.iter().sum();
        out.push(raw.iter().map(|v| v / s).collect());
    }
    out
}

fn blend(w: &[f64], m: &[Mat<f64>]) -> Mat<f64> {
    w.iter().zip(m).fold(Mat::zeros(m[0].nrows(), m[0].ncols()), |acc, (wr, mr)| acc + faer::Scale(*wr) * mr)
}

fn assert_poles_in(region: &PoleRegion, rate: f64, m: &Mat<f64>, what: &str) {
    for z in m.eigenvalues().unwrap() {
        assert!(region.contains(z.re, z.im) && z.re < -rate, "{what}: pole {z:?} outside {region:?} or slower than {rate}");
    }
}

#[test]
fn every_frozen_closed_loop_has_its_poles_in_the_region() {
    let region = PoleRegion { disk: Some(Disk { center: -6.0, radius: 5.8 }), min_damping: Some(0.4), max_speed: Some(10.0) };
    let mut designed = 0;
    for seed in 0..6 {
        let sys = polytope(seed, 3);
        let rn = sys.len();
        let (a, b, c): (Vec<_>, Vec<_>, Vec<_>) = (0..rn).map(|r| (sys.a(r).clone(), sys.b(r).clone(), sys.c(r).clone())).collect();
        let cs = ControllerSettings { decay_rate: 0.1, pole_region: region, ..Default::default() };
        let os = ObserverSettings { decay_rate: 0.3, pole_region: region, ..Default::default() };
        let d = output_feedback(&sys, &cs, &os).unwrap();
        if !d.status.is_feasible() {
            continue;
        }
        designed += 1;
        let f: Vec<Mat<f64>> = d.controller.gains.as_ref().unwrap().iter().map(|g| from_rows(g)).collect();
        let k: Vec<Mat<f64>> = d.observer.gains.as_ref().unwrap().iter().map(|g| from_rows(g)).collect();
        for w in blends(rn, seed + 50) {
            assert_poles_in(&region, 0.1, &(blend(&w, &a) - blend(&w, &b) * blend(&w, &f)), &format!("seed {seed} controller at {w:?}"));
            assert_poles_in(&region, 0.3, &(blend(&w, &a) - blend(&w, &k) * blend(&w, &c)), &format!("seed {seed} observer at {w:?}"));
        }
    }
    assert!(designed >= 3, "only {designed} seeds had a design in the region");
}

#[test]
fn a_speed_bound_limits_the_gains_and_is_searched_by_bisection() {
    let sys = polytope(2, 3);
    let fast = ControllerSettings { decay_rate: 0.0, ..Default::default() };
    let slow = ControllerSettings { pole_region: PoleRegion { max_speed: Some(3.0), ..Default::default() }, ..fast.clone() };
    let search = DecaySearchSettings { max_rate: 20.0, ..Default::default() };
    let free = max_decay_rate(&sys, &DecayTarget::StateFeedback(fast), &search).unwrap();
    let bounded = max_decay_rate(&sys, &DecayTarget::StateFeedback(slow), &search).unwrap();
    assert_eq!(bounded.report.method, SearchMethod::Bisection);
    let (rf, rb) = (free.report.decay_rate.unwrap(), bounded.report.decay_rate.unwrap());
    // No pole faster than 3 caps the decay rate below 3, and below the free design's.
    assert!(rb < 3.0 && rb <= rf + 1e-3, "{rb} vs {rf}");
    let d = bounded.controller.unwrap();
    assert!(d.status.is_feasible());
    let region = PoleRegion { max_speed: Some(3.0), ..Default::default() };
    for (r, g) in d.gains.as_ref().unwrap().iter().enumerate() {
        assert_poles_in(&region, rb, &(sys.a(r) - sys.b(r) * from_rows(g)), &format!("vertex {r}"));
    }
    let bad = ControllerSettings { pole_region: PoleRegion { min_damping: Some(0.0), ..Default::default() }, ..Default::default() };
    assert!(matches!(decay_state_feedback(&sys, &bad), Err(LmiError::InvalidSetting { name: "pole_region.min_damping", .. })));
}
