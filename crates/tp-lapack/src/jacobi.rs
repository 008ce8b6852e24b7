//! Jacobi kernels: the fallback when faer's iterative SVD or symmetric eigensolver reports no
//! convergence (faer 0.24 does so on some small, benign matrices, e.g. a 5 × 5 with a
//! fourfold singular value that Clarabel's PSD cones meet). Both methods converge for every
//! finite matrix and are accurate to a few ulps relative to ‖A‖ (Demmel & Veselić, *Jacobi's
//! method is more accurate than QR*, SIAM J. Matrix Anal. Appl. 13(4), 1992), at O(n³) per sweep:
//! fine for the cone sizes (n ≤ a few dozen) where they are used.

use faer::{Mat, MatRef};

/// Sweeps before giving up (each halves the off-diagonal mass many times over; 60 is far more
/// than any finite matrix needs, typically 6–10).
const MAX_SWEEPS: usize = 60;

/// A thin SVD A = U diag(s) Vᵀ: U (m × k), s descending (k = min(m, n)), V (n × k).
pub(crate) struct Svd {
    pub(crate) u: Mat<f64>,
    pub(crate) s: Vec<f64>,
    pub(crate) v: Mat<f64>,
}

/// One-sided (Hestenes) Jacobi SVD: rotate column pairs of W = A V until they are orthogonal;
/// then σ_j = ‖W e_j‖ and U e_j = W e_j / σ_j. Columns of U for σ_j = 0 are completed to an
/// orthonormal set. `None` only for non-finite input.
pub(crate) fn svd(a: MatRef<'_, f64>) -> Option<Svd> {
    let (m, n) = (a.nrows(), a.ncols());
    if m < n {
        // A = U S Vᵀ ⇔ Aᵀ = V S Uᵀ.
        let t = svd(a.transpose())?;
        return Some(Svd { u: t.v, s: t.s, v: t.u });
    }
    if (0..n).any(|j| (0..m).any(|i| !a[(i, j)].is_finite())) {
        return None;
    }
    let mut w = a.to_owned();
    let mut v = Mat::<f64>::identity(n, n);
    for _ in 0..MAX_SWEEPS {
        let mut rotated = false;
        for p in 0..n {
            for q in p + 1..n {
                let (mut alpha, mut beta, mut gamma) = (0.0, 0.0, 0.0);
                for i in 0..m {
                    alpha += w[(i, p)] * w[(i, p)];
                    beta += w[(i, q)] * w[(i, q)];
                    gamma += w[(i, p)] * w[(i, q)];
                }
                if gamma == 0.0 || gamma.abs() <= f64::EPSILON * (alpha * beta).sqrt() {
                    continue;
                }
                rotated = true;
                let (c, s) = rotation(alpha, beta, gamma);
                rotate(&mut w, p, q, c, s);
                rotate(&mut v, p, q, c, s);
            }
        }
        if !rotated {
            break;
        }
    }
    let mut s: Vec<f64> = (0..n).map(|j| (0..m).map(|i| w[(i, j)] * w[(i, j)]).sum::<f64>().sqrt()).collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&x, &y| s[y].total_cmp(&s[x]));
    let tiny = s[order[0]] * f64::EPSILON * n as f64;
    let mut u = Mat::<f64>::zeros(m, n);
    let mut vs = Mat::<f64>::zeros(n, n);
    let mut zero = Vec::new();
    for (k, &j) in order.iter().enumerate() {
        for i in 0..n {
            vs[(i, k)] = v[(i, j)];
        }
        if s[j] > tiny && s[j] > 0.0 {
            for i in 0..m {
                u[(i, k)] = w[(i, j)] / s[j];
            }
        } else {
            zero.push(k);
        }
    }
    s = order.iter().map(|&j| if s[j] > tiny { s[j] } else { 0.0 }).collect();
    complete_columns(&mut u, &zero);
    Some(Svd { u, s, v: vs })
}

/// The orthonormal basis of ℝᵐ that extends the thin U (m × k, orthonormal columns): m × m.
pub(crate) fn full_basis(u: &Mat<f64>) -> Mat<f64> {
    let (m, k) = (u.nrows(), u.ncols());
    let mut f = Mat::<f64>::zeros(m, m);
    for j in 0..k {
        for i in 0..m {
            f[(i, j)] = u[(i, j)];
        }
    }
    complete_columns(&mut f, &(k..m).collect::<Vec<_>>());
    f
}

/// Symmetric eigendecomposition A = Z diag(w) Zᵀ by the cyclic Jacobi method, w ascending (as
/// LAPACK's dsyevr). `None` only for non-finite input.
pub(crate) fn symmetric_eigen(a: MatRef<'_, f64>) -> Option<(Vec<f64>, Mat<f64>)> {
    let n = a.nrows();
    if (0..n).any(|j| (0..n).any(|i| !a[(i, j)].is_finite())) {
        return None;
    }
    let mut b = Mat::from_fn(n, n, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]));
    let mut z = Mat::<f64>::identity(n, n);
    for _ in 0..MAX_SWEEPS {
        let off: f64 = (0..n).flat_map(|j| (0..n).filter(move |&i| i != j).map(move |i| (i, j))).map(|(i, j)| b[(i, j)] * b[(i, j)]).sum();
        let diag: f64 = (0..n).map(|i| b[(i, i)] * b[(i, i)]).sum();
        if off <= f64::EPSILON * f64::EPSILON * diag || off == 0.0 {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = b[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                // The rotation that zeroes b_pq: tan 2θ = 2 b_pq / (b_qq − b_pp).
                let theta = (b[(q, q)] - b[(p, p)]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                // B ← Jᵀ B J with J the rotation in the (p, q) plane.
                rotate(&mut b, p, q, c, s);
                for j in 0..n {
                    let (x, y) = (b[(p, j)], b[(q, j)]);
                    b[(p, j)] = c * x - s * y;
                    b[(q, j)] = s * x + c * y;
                }
                rotate(&mut z, p, q, c, s);
            }
        }
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&x, &y| b[(x, x)].total_cmp(&b[(y, y)]));
    let w = order.iter().map(|&j| b[(j, j)]).collect();
    let zs = Mat::from_fn(n, n, |i, k| z[(i, order[k])]);
    Some((w, zs))
}

/// (c, s) of the rotation that makes columns p, q of W orthogonal, from α = ‖w_p‖², β = ‖w_q‖²,
/// γ = w_pᵀw_q (Golub & Van Loan §8.6.3).
fn rotation(alpha: f64, beta: f64, gamma: f64) -> (f64, f64) {
    let zeta = (beta - alpha) / (2.0 * gamma);
    let t = if zeta == 0.0 { 1.0 } else { zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt()) };
    let c = 1.0 / (1.0 + t * t).sqrt();
    (c, c * t)
}

/// Columns p, q of `x` ← (c x_p − s x_q, s x_p + c x_q).
fn rotate(x: &mut Mat<f64>, p: usize, q: usize, c: f64, s: f64) {
    for i in 0..x.nrows() {
        let (a, b) = (x[(i, p)], x[(i, q)]);
        x[(i, p)] = c * a - s * b;
        x[(i, q)] = s * a + c * b;
    }
}

/// Fills the columns `missing` of `u` so that all its columns are orthonormal: the unit vectors
/// with the largest remainder after projecting out the columns already set (twice, for
/// orthogonality to working precision).
fn complete_columns(u: &mut Mat<f64>, missing: &[usize]) {
    let m = u.nrows();
    let mut set: Vec<usize> = (0..u.ncols()).filter(|j| !missing.contains(j)).collect();
    for &k in missing {
        let mut best: Option<(f64, Vec<f64>)> = None;
        for e in 0..m {
            let mut x: Vec<f64> = (0..m).map(|i| if i == e { 1.0 } else { 0.0 }).collect();
            for _ in 0..2 {
                for &j in &set {
                    let d: f64 = (0..m).map(|i| u[(i, j)] * x[i]).sum();
                    for (i, xi) in x.iter_mut().enumerate() {
                        *xi -= d * u[(i, j)];
                    }
                }
            }
            let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
            if best.as_ref().is_none_or(|(b, _)| norm > *b) {
                best = Some((norm, x));
            }
        }
        let (norm, x) = best.expect("m ≥ 1");
        for (i, xi) in x.iter().enumerate() {
            u[(i, k)] = xi / norm;
        }
        set.push(k);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    fn orthonormal_columns(u: &Mat<f64>) {
        for p in 0..u.ncols() {
            for q in 0..u.ncols() {
                let d: f64 = (0..u.nrows()).map(|i| u[(i, p)] * u[(i, q)]).sum();
                assert!((d - if p == q { 1.0 } else { 0.0 }).abs() < 1e-13, "({p},{q}) {d}");
            }
        }
    }

    #[test]
    fn svd_reconstructs_and_matches_faers_values_on_random_and_rank_deficient_matrices() {
        let mut seed = 3;
        for (m, n, rank) in [(5, 5, 5), (7, 4, 4), (4, 7, 4), (6, 6, 2), (5, 3, 0), (1, 1, 1), (9, 9, 9)] {
            // A = L Rᵀ with L (m × rank), R (n × rank).
            let l = Mat::from_fn(m, rank, |_, _| lcg(&mut seed));
            let r = Mat::from_fn(n, rank, |_, _| lcg(&mut seed));
            let a = &l * r.transpose();
            let j = svd(a.as_ref()).unwrap();
            let k = m.min(n);
            assert_eq!((j.u.nrows(), j.u.ncols(), j.s.len(), j.v.nrows(), j.v.ncols()), (m, k, k, n, k));
            orthonormal_columns(&j.u);
            orthonormal_columns(&j.v);
            orthonormal_columns(&full_basis(&j.u));
            let rec = &j.u * Mat::from_fn(k, k, |i, c| if i == c { j.s[i] } else { 0.0 }) * j.v.transpose();
            let scale = j.s.first().copied().unwrap_or(0.0).max(1.0);
            for c in 0..n {
                for i in 0..m {
                    assert!((rec[(i, c)] - a[(i, c)]).abs() < 1e-13 * scale, "{m}×{n} rank {rank}");
                }
            }
            let f = a.thin_svd().unwrap();
            for i in 0..k {
                assert!((j.s[i] - f.S().column_vector()[i]).abs() < 1e-13 * scale, "σ{i}");
                assert!(i == 0 || j.s[i] <= j.s[i - 1]);
            }
            assert_eq!(j.s.iter().filter(|s| **s > 1e-12 * scale).count(), rank);
        }
        assert!(svd(Mat::from_fn(2, 2, |i, _| if i == 0 { f64::NAN } else { 1.0 }).as_ref()).is_none());
    }

    #[test]
    fn symmetric_eigen_matches_faer_with_repeated_eigenvalues() {
        let mut seed = 11;
        for n in [1usize, 2, 5, 8, 13] {
            let q = Mat::from_fn(n, n, |_, _| lcg(&mut seed)).qr().compute_Q();
            // Eigenvalues with a threefold one.
            let lam: Vec<f64> = (0..n).map(|i| if i < 3 { 2.0 } else { i as f64 - 4.5 }).collect();
            let a = &q * Mat::from_fn(n, n, |i, j| if i == j { lam[i] } else { 0.0 }) * q.transpose();
            let (w, z) = symmetric_eigen(a.as_ref()).unwrap();
            orthonormal_columns(&z);
            let mut sorted = lam.clone();
            sorted.sort_by(f64::total_cmp);
            for i in 0..n {
                assert!((w[i] - sorted[i]).abs() < 1e-12, "n {n} λ{i}: {} vs {}", w[i], sorted[i]);
            }
            let rec = &z * Mat::from_fn(n, n, |i, j| if i == j { w[i] } else { 0.0 }) * z.transpose();
            for j in 0..n {
                for i in 0..n {
                    assert!((rec[(i, j)] - a[(i, j)]).abs() < 1e-12);
                }
            }
        }
    }
}
