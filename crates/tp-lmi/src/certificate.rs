//! The decay rate that a computed Lyapunov matrix actually certifies.
//!
//! For the decay-rate conditions of Tanaka & Wang (2001, Thm. 5 and §3) with X ≻ 0,
//!
//! ```text
//! vertex r:      H_r + 2α X ⪯ 0,      H_r  = A_r X + X A_rᵀ − B_r M_r − M_rᵀ B_rᵀ
//! pair r < s:    H_rs + 4α X ⪯ 0,     H_rs = A_r X + X A_rᵀ + A_s X + X A_sᵀ
//!                                             − B_r M_s − M_sᵀ B_rᵀ − B_s M_r − M_rᵀ B_sᵀ
//! ```
//! each block holds for every α up to λ_min(L⁻¹(−H)L⁻ᵀ)/c with X = L Lᵀ and c = 2 or 4 (a
//! generalised eigenvalue of the pencil (−H, cX)). The smallest of these over all blocks is the
//! rate the pair (X, M) proves: V = xᵀX⁻¹x decays at least like e^{−2αt} along every convex
//! combination of the vertex closed loops. It is computed from the returned matrices alone, so it
//! does not depend on the solver's tolerances, and it is exact up to the rounding of a few small
//! dense factorisations. With relaxed pair conditions ([`crate::relaxation`]) each block
//! keeps this form with its own coefficient c ([`certified_decay_rate_for`]).

use crate::relaxation::{PairConditions, SlackValues, pair_index};
use crate::system::PolytopicSystem;
use faer::{Mat, MatRef, Side};

/// H = A X + X Aᵀ − B M − Mᵀ Bᵀ for one (A, B, M).
fn h_term(a: &Mat<f64>, b: &Mat<f64>, x: MatRef<'_, f64>, m: &Mat<f64>) -> Mat<f64> {
    let ax = a * x;
    let bm = b * m;
    Mat::from_fn(x.nrows(), x.nrows(), |i, j| ax[(i, j)] + ax[(j, i)] - bm[(i, j)] - bm[(j, i)])
}

/// λ_min(L⁻¹(−H)L⁻ᵀ) / c, with `linv` = L⁻¹.
fn block_rate(linv: &Mat<f64>, h: &Mat<f64>, c: f64) -> f64 {
    let s = linv * h * linv.transpose();
    let n = s.nrows();
    let sym = Mat::from_fn(n, n, |i, j| -0.5 * (s[(i, j)] + s[(j, i)]));
    sym.self_adjoint_eigenvalues(Side::Lower).map_or(f64::NEG_INFINITY, |ev| ev[0] / c)
}

/// The largest α for which (X, M_r) satisfies every vertex condition and (with `pairs`) every
/// plain pair condition above; −∞ when X is not positive definite or a factorisation fails.
pub fn certified_decay_rate(sys: &PolytopicSystem, x: MatRef<'_, f64>, m: &[Mat<f64>], pairs: bool) -> f64 {
    certified_decay_rate_for(sys, x, m, PairConditions::plain(pairs))
}

/// As [`certified_decay_rate`] for the pair conditions `pc`: every vertex block and every pair
/// block of its relaxation (Tuan's d·H_r + H_rs + c α X ⪯ 0, d = 2/(R−1), c = 4 + 2d). For
/// [`crate::Relaxation::Slack`] it checks the plain pairs (a lower bound of what the point proves
/// with its slack matrices: use [`certified_decay_rate_slack`]).
pub fn certified_decay_rate_for(sys: &PolytopicSystem, x: MatRef<'_, f64>, m: &[Mat<f64>], pc: PairConditions) -> f64 {
    let n = x.nrows();
    let xs = Mat::from_fn(n, n, |i, j| 0.5 * (x[(i, j)] + x[(j, i)]));
    let Ok(llt) = xs.llt(Side::Lower) else {
        return f64::NEG_INFINITY;
    };
    let mut linv = Mat::<f64>::identity(n, n);
    llt.L().solve_lower_triangular_in_place(linv.as_mut());
    if m.len() != sys.len() {
        return f64::NEG_INFINITY;
    }
    let h: Vec<Mat<f64>> = (0..sys.len()).map(|r| h_term(sys.a(r), sys.b(r), xs.as_ref(), &m[r])).collect();
    let mut rate = f64::INFINITY;
    for r in 0..sys.len() {
        rate = rate.min(block_rate(&linv, &h[r], 2.0));
    }
    for pb in pc.blocks(sys.len()) {
        let (r, s) = (pb.r, pb.s);
        // H_rs = (A_r + A_s) X + X (A_r + A_s)ᵀ − B_r M_s − … : the cross terms of the pair.
        let mut cross = &h_term(sys.a(r), sys.b(r), xs.as_ref(), &m[s]) + &h_term(sys.a(s), sys.b(s), xs.as_ref(), &m[r]);
        if pb.diagonal_weight != 0.0 {
            cross += faer::Scale(pb.diagonal_weight) * &h[r];
        }
        rate = rate.min(block_rate(&linv, &cross, pb.rate_coefficient));
    }
    if rate.is_nan() { f64::NEG_INFINITY } else { rate }
}

/// The rate (X, M_r) prove under Liu & Zhang's slack conditions with the slack matrices `z`
/// ([`crate::relaxation`]): Z = (Z_rs) is first made negative semidefinite exactly — its largest
/// eigenvalue λ⁺ > 0, if any, is taken off the diagonal blocks (Z_rr − λ⁺I) — and then each
/// block H_r − Z_rr + 2αX ⪯ 0, H_rs − (Z_rs + Z_rsᵀ) + 4αX ⪯ 0 holds up to the rate of
/// [`certified_decay_rate`]'s pencil. −∞ when X is not positive definite or a count is off.
pub fn certified_decay_rate_slack(sys: &PolytopicSystem, x: MatRef<'_, f64>, m: &[Mat<f64>], z: &SlackValues) -> f64 {
    let (n, rn) = (x.nrows(), sys.len());
    if m.len() != rn || z.diag.len() != rn || z.off.len() != rn * (rn - 1) / 2 {
        return f64::NEG_INFINITY;
    }
    let xs = Mat::from_fn(n, n, |i, j| 0.5 * (x[(i, j)] + x[(j, i)]));
    let Ok(llt) = xs.llt(Side::Lower) else {
        return f64::NEG_INFINITY;
    };
    let mut linv = Mat::<f64>::identity(n, n);
    llt.L().solve_lower_triangular_in_place(linv.as_mut());
    let k = rn * n;
    let big = Mat::from_fn(k, k, |i, j| {
        let (r, s) = (i / n, j / n);
        let (a, b) = (i % n, j % n);
        match r.cmp(&s) {
            std::cmp::Ordering::Equal => 0.5 * (z.diag[r][(a, b)] + z.diag[r][(b, a)]),
            std::cmp::Ordering::Less => z.off[pair_index(r, s, rn)][(a, b)],
            std::cmp::Ordering::Greater => z.off[pair_index(s, r, rn)][(b, a)],
        }
    });
    let Ok(ev) = big.self_adjoint_eigenvalues(Side::Lower) else {
        return f64::NEG_INFINITY;
    };
    let shift = ev.last().copied().unwrap_or(0.0).max(0.0);
    let mut rate = f64::INFINITY;
    for r in 0..rn {
        let h = h_term(sys.a(r), sys.b(r), xs.as_ref(), &m[r]);
        let zr = Mat::from_fn(n, n, |i, j| 0.5 * (z.diag[r][(i, j)] + z.diag[r][(j, i)]) - if i == j { shift } else { 0.0 });
        rate = rate.min(block_rate(&linv, &(&h - &zr), 2.0));
    }
    for r in 0..rn {
        for s in r + 1..rn {
            let cross = &h_term(sys.a(r), sys.b(r), xs.as_ref(), &m[s]) + &h_term(sys.a(s), sys.b(s), xs.as_ref(), &m[r]);
            let zp = &z.off[pair_index(r, s, rn)];
            let zsym = Mat::from_fn(n, n, |i, j| zp[(i, j)] + zp[(j, i)]);
            rate = rate.min(block_rate(&linv, &(&cross - &zsym), 4.0));
        }
    }
    if rate.is_nan() { f64::NEG_INFINITY } else { rate }
}
