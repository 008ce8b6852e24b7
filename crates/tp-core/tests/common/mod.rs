//! Fixtures shared by tp-core's integration tests.
#![allow(dead_code)] // each test binary uses its own subset

use tp_core::*;

/// |a − b| / |b|.
pub fn rel_err(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// Compares two canonical forms: ranks, kept singular values (relative, `tol`), weights (same
/// sign convention, so equal entrywise, to `u_tol`) and the core (1e-8 of its largest entry).
pub fn assert_same(a: &Hosvd, b: &Hosvd, tol: f64, u_tol: f64) {
    assert_eq!(a.ranks(), b.ranks());
    for n in 0..a.ranks().len() {
        for i in 0..a.ranks()[n] {
            let (x, y) = (a.singular_values()[n][i], b.singular_values()[n][i]);
            assert!(rel_err(x, y) < tol, "mode {n} σ{i}: {x} vs {y}");
        }
        let (ua, ub) = (a.u(n), b.u(n));
        for j in 0..ua.ncols() {
            for i in 0..ua.nrows() {
                assert!((ua[(i, j)] - ub[(i, j)]).abs() < u_tol, "mode {n} U[{i},{j}]: {} vs {}", ua[(i, j)], ub[(i, j)]);
            }
        }
    }
    let scale = b.core().iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (x, y) in a.core().iter().zip(b.core()) {
        assert!((x - y).abs() <= 1e-8 * scale, "core {x} vs {y}");
    }
}

/// A 3 × 2 matrix with mixed dependencies: entries on one parameter, on two, one on all three.
pub fn three_param_model() -> FnModel<'static> {
    FnModel::new(3, 3, 2, |p, s| {
        let (x, y, z) = (p[0], p[1], p[2]);
        s.copy_from_slice(&[1.0, x * x, (y).exp() * x, z.sin(), 2.0 - x * y * z, 0.5 * (z * z + y)]);
    })
}
