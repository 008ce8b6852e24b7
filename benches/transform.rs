//! Sampling + HOSVD benchmarks.
//!
//! `cargo bench --bench transform`. The black-box 102⁴ case (≈30 s per run) runs only with
//! `TPKIT_BENCH_FULL=1`; `cargo run --release --example wing_transform -- --no-mask` times it once.
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tpkit::core::{Domain, Grid, HosvdSettings, MaskSource, hosvd};
use tpkit::sim::AeroelasticWing;

fn omega() -> Domain {
    Domain::new(&[(14.0, 25.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)]).unwrap()
}

fn bench(c: &mut Criterion) {
    let wing = AeroelasticWing::default().qlpv();
    let mut g = c.benchmark_group("transform");
    g.sample_size(20);
    let grid = Grid::equidistant(&omega(), &[102; 4]).unwrap();
    g.bench_function("wing_102^4_mask", |b| b.iter(|| black_box(hosvd(&wing, &grid, &HosvdSettings::default()).unwrap())));
    let stream = HosvdSettings { mask: MaskSource::None, ..Default::default() };
    for m in [20usize, 40] {
        let grid = Grid::equidistant(&omega(), &[m; 4]).unwrap();
        g.bench_function(format!("blackbox_{m}^4_stream"), |b| b.iter(|| black_box(hosvd(&wing, &grid, &stream).unwrap())));
    }
    if std::env::var("TPKIT_BENCH_FULL").is_ok() {
        g.sample_size(10);
        g.bench_function("blackbox_102^4_stream", |b| b.iter(|| black_box(hosvd(&wing, &grid, &stream).unwrap())));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
