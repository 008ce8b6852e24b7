//! Relaxed vertex-pair conditions (Tuan et al. 2001): never more conservative than the plain
//! pairs, and sufficient for the blended closed loop (checked on sampled convex weights).

mod common;

use faer::Mat;
use tp_core::rng::SplitMix64;
use tp_lmi::*;

/// Seeded polytopes whose input matrices vary (so that the pair conditions bind): 3–4 vertices,
/// 3 states, 1 input.
fn polytope(seed: u64, vertices: usize) -> PolytopicSystem {
    let mut g = SplitMix64::new(seed);
    let n = 3;
    let a0 = common::mildly_unstable(&mut g, n);
    let b0 = Mat::from_fn(n, 1, |_, _| g.normal());
    let a = (0..vertices).map(|_| &a0 + Mat::from_fn(n, n, |_, _| 0.3 * g.normal())).collect();
    let b = (0..vertices).map(|_| &b0 + Mat::from_fn(n, 1, |_, _| 0.4 * g.normal())).collect();
    PolytopicSystem::new(a, b, vec![Mat::identity(n, n); vertices]).unwrap()
}

fn largest(sys: &PolytopicSystem, relaxation: Relaxation) -> (f64, ControllerDesign) {
    let t = DecayTarget::StateFeedback(ControllerSettings { relaxation, ..Default::default() });
    let found = max_decay_rate(sys, &t, &DecaySearchSettings { max_rate: 30.0, ..Default::default() }).unwrap();
    (found.report.decay_rate.unwrap_or(0.0), found.controller.unwrap())
}

#[test]
fn relaxed_pairs_never_lower_the_largest_decay_rate_and_hold_for_blended_weights() {
    for relaxation in [Relaxation::Tuan, Relaxation::Slack] {
        let (mut raised, mut checked) = (0, 0);
        for seed in 0..8 {
            let sys = polytope(seed, 3 + (seed as usize % 2));
            let (plain, _) = largest(&sys, Relaxation::Plain);
            let (relaxed, d) = largest(&sys, relaxation);
            // The search's tolerance is 1e-3 on each.
            assert!(relaxed >= plain - 2e-3, "seed {seed}: {relaxation:?} {relaxed} < plain {plain}");
            if relaxed > plain + 2e-3 {
                raised += 1;
            }
            if !d.status.is_feasible() {
                continue;
            }
            checked += 1;
            // Sufficiency, independently of the LMIs: for sampled convex w, the blended closed
            // loop A(w) − B(w) F(w) satisfies the Lyapunov decrease at the design's rate with its X.
            let x = from_rows(d.x.as_ref().unwrap());
            let f: Vec<Mat<f64>> = d.gains.as_ref().unwrap().iter().map(|g| from_rows(g)).collect();
            let mut g = SplitMix64::new(100 + seed);
            let rn = sys.len();
            let xnorm = x.norm_l2();
            for _ in 0..200 {
                let raw: Vec<f64> = (0..rn).map(|_| -(g.uniform().max(1e-12)).ln()).collect();
                let sum: f64 = raw.iter().sum();
                let w: Vec<f64> = raw.iter().map(|v| v / sum).collect();
                let blend = |m: &dyn Fn(usize) -> Mat<f64>| {
                    (0..rn).fold(Mat::zeros(m(0).nrows(), m(0).ncols()), |acc, r| acc + faer::Scale(w[r]) * m(r))
                };
                let acl = blend(&|r| sys.a(r).clone()) - blend(&|r| sys.b(r).clone()) * blend(&|r| f[r].clone());
                let lyap = &acl * &x + &x * acl.transpose() + faer::Scale(2.0 * d.decay_rate) * &x;
                let top = lyap.self_adjoint_eigenvalues(faer::Side::Lower).unwrap().last().copied().unwrap();
                assert!(top <= 1e-9 * xnorm, "seed {seed} {relaxation:?}: blended decrease {top} at w = {w:?}");
            }
            if relaxation == Relaxation::Tuan {
                // Tuan's certificate is the rate the returned point proves under Tuan's blocks.
                let m: Vec<Mat<f64>> = f.iter().map(|fr| fr * &x).collect();
                let cert = certified_decay_rate_for(&sys, x.as_ref(), &m, PairConditions { pairs: true, relaxation });
                assert!(cert >= d.decay_rate - 1e-9, "seed {seed}: {cert} vs {}", d.decay_rate);
            }
        }
        assert!(checked >= 3, "only {checked} feasible polytopes");
        eprintln!("{relaxation:?} raised the largest rate on {raised} of {checked} feasible polytopes");
    }
}

#[test]
fn tuans_block_count_and_options() {
    let pc = PairConditions { pairs: true, relaxation: Relaxation::Tuan };
    assert_eq!(
        (pc.block_count(24), PairConditions::plain(true).block_count(24), PairConditions::plain(false).block_count(24)),
        (552, 276, 0)
    );
    assert_eq!(pc.block_count(1), 0);
    assert_eq!("tuan".parse::<Relaxation>().unwrap(), Relaxation::Tuan);
    assert_eq!(PairConditions { pairs: true, relaxation: Relaxation::Slack }.block_count(24), 277);
    assert!("slack-free".parse::<Relaxation>().unwrap_err().to_string().contains("plain, tuan, slack"));
}

#[test]
fn a_slack_block_too_large_to_factor_is_refused_with_the_reason() {
    let sys = PolytopicSystem::random(1, 13, 4, 1, 1);
    let s = ControllerSettings { decay_rate: 0.1, relaxation: Relaxation::Slack, ..Default::default() };
    let err = decay_state_feedback(&sys, &s).unwrap_err().to_string();
    assert!(err.contains("52 × 52") && err.contains("tuan"), "{err}");
    let err = max_decay_rate(&sys, &DecayTarget::StateFeedback(s), &DecaySearchSettings::default()).unwrap_err().to_string();
    assert!(err.contains("slack relaxation"), "{err}");
}
