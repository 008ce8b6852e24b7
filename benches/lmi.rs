//! Theorem 1 (controller + observer decay-rate LMIs) on random polytopic systems of the wing's size,
//! and the wing's own controller problem as `benches/compare.py` poses it to cvxpy (CNO on 22⁴,
//! α = 1.5, minimal input bound for ‖x(0)‖ ≤ ‖(0.01, 0.1)‖).
//! `cargo bench --bench lmi`
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tpkit::core::hull::{HullKind, HullSettings, convex_hull};
use tpkit::core::{Domain, Grid, TransformSettings, tp_transform};
use tpkit::lmi::{ControllerObjective, ControllerSettings, ObserverSettings, PolytopicSystem, decay_state_feedback, output_feedback};
use tpkit::sim::AeroelasticWing;

/// The wing's CNO vertex systems on an m⁴ grid (24 vertices).
fn wing_cno(m: usize) -> PolytopicSystem {
    let omega = Domain::new(&[(14.0, 25.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]).expect("Ω");
    let grid = Grid::equidistant(&omega, &[m; 4]).expect("grid");
    let (tp, _) = tp_transform(&AeroelasticWing::default().qlpv(), &grid, &TransformSettings::default()).expect("transform");
    let (cvx, _) = convex_hull(&tp, &[HullSettings::of(HullKind::Cno)]).expect("hull");
    let c = AeroelasticWing::c_matrix();
    PolytopicSystem::from_tp(&cvx, 4, 1, Some(&faer::Mat::from_fn(2, 4, |i, j| c[i][j]))).expect("vertex systems")
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("lmi");
    g.sample_size(10);
    for r in [8usize, 24, 48] {
        let sys = PolytopicSystem::random(2, r, 4, 1, 2);
        let cs = ControllerSettings { decay_rate: 0.0, ..Default::default() };
        let os = ObserverSettings { decay_rate: 0.0, ..Default::default() };
        let d = output_feedback(&sys, &cs, &os).unwrap();
        assert!(d.status.is_feasible(), "bench system must be feasible: {:?}", d.status);
        g.bench_function(format!("theorem1_{r}_vertices"), |b| b.iter(|| black_box(output_feedback(&sys, &cs, &os).unwrap())));
    }
    let wing = wing_cno(22);
    let cs = ControllerSettings {
        decay_rate: 1.5,
        objective: ControllerObjective::MinInputBound,
        initial_state_bound: Some(0.01f64.hypot(0.1)),
        ..Default::default()
    };
    let d = decay_state_feedback(&wing, &cs).unwrap();
    assert!(d.status.is_feasible(), "the wing's controller problem must solve: {:?}", d.status);
    g.bench_function("theorem1_controller_wing_cno22_min_input", |b| b.iter(|| black_box(decay_state_feedback(&wing, &cs).unwrap())));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
