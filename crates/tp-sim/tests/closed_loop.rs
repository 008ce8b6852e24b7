//! tp-sim's public API on a system of its own (not the wing): a scalar qLPV plant
//! ẋ = (−1 + p/2)x + u, y = x, scheduled on p = x, under an observer-based TP loop.

use nalgebra::SVector;
use std::sync::atomic::{AtomicBool, Ordering};
use tp_core::hull::{HullKind, HullSettings, convex_hull};
use tp_core::{Domain, FnModel, Grid, TransformSettings, tp_transform};
use tp_sim::{ExactScheduler, ObserverController, Plant, SimError, SimSettings, SimStatus, simulate};

struct Scalar;

impl Plant<1, 1, 1> for Scalar {
    fn rhs(&self, _t: f64, x: &SVector<f64, 1>, u: &SVector<f64, 1>) -> SVector<f64, 1> {
        SVector::<f64, 1>::new((-1.0 + 0.5 * x[0]) * x[0] + u[0])
    }
    fn output(&self, x: &SVector<f64, 1>) -> SVector<f64, 1> {
        *x
    }
    fn scheduling(&self, x: &SVector<f64, 1>, p: &mut [f64]) {
        p[0] = x[0];
    }
}

fn model(broken: &AtomicBool) -> FnModel<'_> {
    FnModel::fallible(1, 1, 2, move |p, s| {
        if broken.load(Ordering::Relaxed) {
            return Err("the sensor model is offline".into());
        }
        s[0] = -1.0 + 0.5 * p[0];
        s[1] = 1.0;
        Ok(())
    })
}

/// Per-vertex gain matrices as rows (the form `ObserverController::new` takes today).
type VertexGains = Vec<Vec<Vec<f64>>>;

fn gains(r: usize) -> (VertexGains, VertexGains) {
    (vec![vec![vec![1.0]]; r], vec![vec![vec![2.0]]; r])
}

#[test]
fn the_loop_matches_the_closed_form_decay_and_a_failing_exact_scheduler_is_an_error() {
    let broken = AtomicBool::new(false);
    let m = model(&broken);
    let grid = Grid::equidistant(&Domain::new(&[(-1.0, 1.0)]).unwrap(), &[41]).unwrap();
    let (hosvd_form, _) = tp_transform(&m, &grid, &TransformSettings::default()).unwrap();
    assert_eq!(hosvd_form.ranks(), vec![2]);
    // Vertex gains blend with convex (sum-normalised) weights: the CNO hull.
    let (tp, _) = convex_hull(&hosvd_form, &[HullSettings::of(HullKind::Cno)]).unwrap();
    let (f, k) = gains(tp.vertex_count());
    let c = [vec![1.0]];
    // Observer started at the true state: x̂ = x throughout, and with u = −x the plant is
    // ẋ = (−2 + x/2)x, whose solution is x(t) = 4x₀ / (x₀ + (4 − x₀)e^{2t}).
    let x0 = 0.8;
    let settings = SimSettings { dt: 1e-3, t_final: 2.0, initial_estimate: Some(vec![x0]), ..Default::default() };
    let mut ctrl = ObserverController::<1, 1, 1>::new(&tp, Some(&c), &f, &k).unwrap();
    let r = simulate(&Scalar, &mut ctrl, &[x0], &settings).unwrap();
    assert_eq!(r.status, SimStatus::Completed);
    let exact = |t: f64| 4.0 * x0 / (x0 + (4.0 - x0) * (2.0 * t).exp());
    for (t, x) in r.time.iter().zip(&r.states) {
        assert!((x[0] - exact(*t)).abs() < 1e-9, "t = {t}: {} vs {}", x[0], exact(*t));
    }

    // The exact weights of eq. (10) come from the model at every step: when the model fails the
    // run ends with the model's own message, not as a "divergence".
    let mut ctrl = ObserverController::<1, 1, 1>::new(&tp, Some(&c), &f, &k)
        .unwrap()
        .with_weights(Box::new(ExactScheduler::new(&tp, &m).unwrap()))
        .unwrap();
    broken.store(true, Ordering::Relaxed);
    match simulate(&Scalar, &mut ctrl, &[x0], &settings) {
        Err(SimError::Weights { reason, time }) => {
            assert!(reason.contains("offline") && reason.contains("p = [0.8]"), "{reason}");
            assert!(time < 0.01, "{time}");
        }
        other => panic!("expected SimError::Weights, got {:?}", other.map(|r| r.status)),
    }
}
