//! Parameter-dependent Lyapunov functions (Mozelli, Palhares & Avellar 2009): the guarantee
//! checked independently of the LMIs on sampled weights and weight rates, never below the common
//! quadratic function's rate with constant weights, and bad input refused.

mod common;

use faer::{Mat, Side};
use tp_core::rng::SplitMix64;
use tp_lmi::*;

/// Seeded polytopes whose input matrices vary: `vertices` vertices, 2 states, 1 input, with a
/// mildly unstable centre. Seeds 1 and 3 (3 vertices) have no common quadratic design at all;
/// [`SEEDS`] are the others.
fn polytope(seed: u64, vertices: usize) -> PolytopicSystem {
    let mut g = SplitMix64::new(seed);
    let n = 2;
    let a0 = common::mildly_unstable(&mut g, n);
    let b0 = Mat::from_fn(n, 1, |_, _| g.normal());
    let a = (0..vertices).map(|_| &a0 + Mat::from_fn(n, n, |_, _| 0.6 * g.normal())).collect();
    let b = (0..vertices).map(|_| &b0 + Mat::from_fn(n, 1, |_, _| 0.3 * g.normal())).collect();
    PolytopicSystem::new(a, b, vec![Mat::identity(n, n); vertices]).unwrap()
}

/// Seeds whose 3-vertex polytopes have a common quadratic state feedback.
const SEEDS: [u64; 4] = [0, 2, 4, 5];

fn quadratic_rate(sys: &PolytopicSystem) -> f64 {
    let t = DecayTarget::StateFeedback(ControllerSettings::default());
    max_decay_rate(sys, &t, &DecaySearchSettings { max_rate: 30.0, ..Default::default() }).unwrap().report.decay_rate.unwrap_or(0.0)
}

fn search() -> ParameterDependentSearch {
    ParameterDependentSearch { finsler: vec![1e-4, 1e-2, 1e-1], max_rate: 30.0, ..Default::default() }
}

/// The largest eigenvalue of a symmetric matrix.
fn lmax(m: &Mat<f64>) -> f64 {
    let s = Mat::from_fn(m.nrows(), m.ncols(), |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
    *s.self_adjoint_eigenvalues(Side::Lower).unwrap().last().unwrap()
}

/// V̇ + 2αV ≤ 0 checked directly: for sampled convex w and weight rates ẇ̄ with |ẇ̄_l| ≤ φ_l and
/// Σ ẇ̄_l = 0, the matrix Ṗ + A_clᵀP + P A_cl + 2αP with P = Σ_l w̄_l P_l and A_cl = A(w) − B(w)F(w)
/// is negative semidefinite (to rounding, relative to ‖P‖).
fn check_decrease(sys: &PolytopicSystem, dep: &LyapunovDependence, d: &ControllerDesign, seed: u64) {
    let lyap = d.parameter_dependent.as_ref().expect("the Lyapunov matrices");
    let p: Vec<Mat<f64>> = lyap.matrices.iter().map(|m| from_rows(m)).collect();
    let f: Vec<Mat<f64>> = d.gains.as_ref().unwrap().iter().map(|g| from_rows(g)).collect();
    let (rn, l, n) = (sys.len(), dep.groups(), sys.nstates());
    let alpha = d.decay_rate;
    let mut g = SplitMix64::new(seed);
    for _ in 0..400 {
        let raw: Vec<f64> = (0..rn).map(|_| -(g.uniform().max(1e-12)).ln()).collect();
        let sum: f64 = raw.iter().sum();
        let w: Vec<f64> = raw.iter().map(|v| v / sum).collect();
        let blend =
            |m: &dyn Fn(usize) -> Mat<f64>| (0..rn).fold(Mat::zeros(m(0).nrows(), m(0).ncols()), |acc, r| acc + faer::Scale(w[r]) * m(r));
        let acl = blend(&|r| sys.a(r).clone()) - blend(&|r| sys.b(r).clone()) * blend(&|r| f[r].clone());
        let mut pw = Mat::zeros(n, n);
        for r in 0..rn {
            pw += faer::Scale(w[r]) * &p[dep.assignment[r]];
        }
        // A rate vector at the corners of the allowed box, projected onto Σ = 0 by moving the
        // largest-bound entry (kept within its own bound by construction below).
        let mut wd: Vec<f64> = (0..l).map(|k| if g.uniform() < 0.5 { -dep.rate_bounds[k] } else { dep.rate_bounds[k] }).collect();
        let k_big = (0..l).max_by(|&a, &b| dep.rate_bounds[a].total_cmp(&dep.rate_bounds[b])).unwrap();
        let rest: f64 = (0..l).filter(|&k| k != k_big).map(|k| wd[k]).sum();
        if rest.abs() > dep.rate_bounds[k_big] {
            let s = dep.rate_bounds[k_big] / rest.abs();
            for (k, v) in wd.iter_mut().enumerate() {
                if k != k_big {
                    *v *= s;
                }
            }
        }
        wd[k_big] = -(0..l).filter(|&k| k != k_big).map(|k| wd[k]).sum::<f64>();
        let mut pdot = Mat::zeros(n, n);
        for k in 0..l {
            pdot += faer::Scale(wd[k]) * &p[k];
        }
        let lhs = &pdot + acl.transpose() * &pw + &pw * &acl + faer::Scale(2.0 * alpha) * &pw;
        let scale = p.iter().map(|m| m.norm_l2()).fold(0.0, f64::max);
        assert!(lmax(&lhs) <= 1e-7 * scale, "V̇ + 2αV = {} > 0 at rate {alpha}", lmax(&lhs));
    }
}

#[test]
fn the_guarantee_holds_for_sampled_weights_and_rates() {
    for seed in SEEDS {
        let sys = polytope(seed, 3);
        for phi in [0.0, 0.5, 4.0] {
            let dep = LyapunovDependence::per_vertex(vec![phi; 3]);
            let found = max_parameter_dependent_rate(&sys, &dep, &ParameterDependentSettings::default(), &search()).unwrap();
            let d = found.design.expect("feasible at rate 0 on these polytopes");
            assert!(d.status.is_feasible(), "{:?}", d.status);
            assert!(d.certified_decay_rate.unwrap() >= d.decay_rate);
            check_decrease(&sys, &dep, &d, 7 + seed);
            // Each frozen vertex loop decays at the rate (V_r = xᵀP_π(r)x proves it when φ = 0,
            // and the blended condition implies it for every φ).
            assert!(d.vertex_abscissa.unwrap() <= -d.decay_rate + 1e-9, "{:?}", d.vertex_abscissa);
        }
    }
}

#[test]
fn constant_weights_are_never_worse_than_one_quadratic_function_and_faster_rates_cost() {
    let mut lifted = 0;
    for seed in SEEDS {
        let sys = polytope(seed, 3);
        let quad = quadratic_rate(&sys);
        let frozen = max_parameter_dependent_rate(&sys, &LyapunovDependence::per_vertex(vec![0.0; 3]), &Default::default(), &search())
            .unwrap()
            .rate
            .unwrap();
        let moving = max_parameter_dependent_rate(&sys, &LyapunovDependence::per_vertex(vec![5.0; 3]), &Default::default(), &search())
            .unwrap()
            .rate
            .unwrap_or(0.0);
        // Both searches stop within 1e-3 relative (of max(1, rate)); μ = 10⁻⁴ reaches the
        // quadratic conditions to that accuracy.
        let tol = 3e-3 * quad.max(1.0);
        assert!(frozen >= quad - tol, "seed {seed}: frozen {frozen} < quadratic {quad}");
        assert!(moving <= frozen + tol, "seed {seed}: φ = 5 gave {moving} > φ = 0's {frozen}");
        if frozen > quad * 1.01 + tol {
            lifted += 1;
        }
    }
    assert!(lifted >= 1, "a parameter-dependent function should lift the rate on some seed");
}

#[test]
fn the_common_dependence_matches_the_quadratic_rate() {
    let sys = polytope(2, 3);
    let quad = quadratic_rate(&sys);
    let s = ParameterDependentSearch { finsler: vec![1e-5], refine: false, max_rate: 30.0, tol: 1e-4, ..Default::default() };
    let r = max_parameter_dependent_rate(&sys, &LyapunovDependence::common(3), &Default::default(), &s).unwrap().rate.unwrap();
    // μ → 0 gives Tanaka–Wang's conditions with X = G; the quadratic search has tolerance 1e-3.
    assert!((r - quad).abs() <= 2e-3 * quad.max(1.0), "{r} vs {quad}");
}

#[test]
fn bad_settings_and_dependences_are_errors() {
    let sys = polytope(0, 3);
    let ok = ParameterDependentSettings::default();
    let err = |dep: LyapunovDependence, s: &ParameterDependentSettings| {
        parameter_dependent_state_feedback(&sys, &dep, s).unwrap_err().to_string()
    };
    assert!(err(LyapunovDependence::per_vertex(vec![0.0; 2]), &ok).contains("Lyapunov assignment"));
    assert!(
        err(LyapunovDependence { assignment: vec![0, 0, 2], rate_bounds: vec![0.0; 3] }, &ok).contains("no vertex uses Lyapunov matrix 1")
    );
    assert!(err(LyapunovDependence { assignment: vec![0, 1, 3], rate_bounds: vec![0.0; 2] }, &ok).contains("names matrix 3"));
    assert!(err(LyapunovDependence::per_vertex(vec![0.0, -1.0, 0.0]), &ok).contains("rate_bounds"));
    assert!(err(LyapunovDependence::per_vertex(vec![0.0, f64::NAN, 0.0]), &ok).contains("rate_bounds"));
    let slack = ParameterDependentSettings { relaxation: Relaxation::Slack, ..Default::default() };
    assert!(err(LyapunovDependence::common(3), &slack).contains("slack"));
    let mu0 = ParameterDependentSettings { finsler: 0.0, ..Default::default() };
    assert!(err(LyapunovDependence::common(3), &mu0).contains("finsler"));
    let bad = ParameterDependentSearch { finsler: vec![], ..Default::default() };
    assert!(max_parameter_dependent_rate(&sys, &LyapunovDependence::common(3), &ok, &bad).is_err());
}

#[test]
fn tuans_pairs_are_offered_and_never_tighter() {
    let sys = polytope(5, 3);
    let dep = LyapunovDependence::per_vertex(vec![1.0; 3]);
    let s = ParameterDependentSearch { finsler: vec![1e-2, 1e-1], refine: false, max_rate: 30.0, ..Default::default() };
    let plain = max_parameter_dependent_rate(&sys, &dep, &Default::default(), &s).unwrap().rate.unwrap();
    let tuan_s = ParameterDependentSettings { relaxation: Relaxation::Tuan, ..Default::default() };
    let found = max_parameter_dependent_rate(&sys, &dep, &tuan_s, &s).unwrap();
    let tuan = found.rate.unwrap();
    assert!(tuan >= plain - 2e-3 * plain.max(1.0), "{tuan} < {plain}");
    check_decrease(&sys, &dep, found.design.as_ref().unwrap(), 99);
}
