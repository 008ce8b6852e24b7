//! Fixtures shared by the integration tests.

use faer::Mat;
use tp_core::rng::SplitMix64;

/// A seeded random n × n matrix shifted so that its rightmost eigenvalue has real part 0.3: a
/// mildly unstable centre for test polytopes (their largest decay rates are finite and non-zero).
pub fn mildly_unstable(g: &mut SplitMix64, n: usize) -> Mat<f64> {
    let mut a0 = Mat::from_fn(n, n, |_, _| g.normal());
    let top = a0.eigenvalues().unwrap().iter().map(|z: &faer::c64| z.re).fold(f64::NEG_INFINITY, f64::max);
    for i in 0..n {
        a0[(i, i)] -= top - 0.3;
    }
    a0
}
