//! Every hull type on 102 × r weighting matrices (r = 2 … 6) of smooth functions.
//! `cargo bench --bench hull`
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tpkit::core::hull::{HullKind, HullSettings, hull};

fn weights(r: usize) -> faer::Mat<f64> {
    // HOSVD-like: orthonormal basis of span{1, t, e^t, sin 3t, cos 2t, t³} on 102 points.
    faer::Mat::from_fn(102, r, |i, j| {
        let t = 2.0 * i as f64 / 101.0 - 1.0;
        [1.0, t, t.exp(), (3.0 * t).sin(), (2.0 * t).cos(), t * t * t][j]
    })
    .qr()
    .compute_thin_Q()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("hull");
    g.sample_size(20);
    for r in [2usize, 3, 4, 5, 6] {
        let u = weights(r);
        let kinds = if r <= 4 {
            vec![HullKind::Snnn, HullKind::Ino, HullKind::Irno, HullKind::Cno, HullKind::Mvs, HullKind::Box]
        } else {
            vec![HullKind::Irno, HullKind::Cno, HullKind::Mvs]
        };
        for kind in kinds {
            let s = HullSettings::of(kind.clone());
            g.bench_function(format!("{kind}_102x{r}"), |b| b.iter(|| black_box(hull(u.as_ref(), &s).unwrap())));
        }
    }
    // Polygons around the plane curve of r = 3.
    let u = weights(3);
    for k in [4usize, 6] {
        let s = HullSettings::of(HullKind::Polygon(k));
        g.bench_function(format!("polygon-{k}_102x3"), |b| b.iter(|| black_box(hull(u.as_ref(), &s).unwrap())));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
