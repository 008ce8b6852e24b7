//! Theorem 1 (controller + observer decay-rate LMIs) on random polytopic systems of the wing's size.
//! `cargo bench --bench lmi`
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tpkit::lmi::{ControllerSettings, ObserverSettings, PolytopicSystem, output_feedback};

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
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
