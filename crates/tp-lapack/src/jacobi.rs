//! Jacobi kernels on column-major slices: the symmetric eigensolver and the SVD of every matrix
//! with at most [`SMALL`] rows and columns (the cone sizes Clarabel's PSD cones meet: 4 × 4 and
//! 5 × 5 on the wing), and the fallback when faer's iterative SVD or symmetric eigensolver
//! reports no convergence on a larger one (faer 0.24 does so on some small, benign matrices, e.g.
//! a 5 × 5 with a fourfold singular value). Both methods converge for every finite matrix and are
//! accurate to a few ulps relative to ‖A‖ (Demmel & Veselić, *Jacobi's method is more accurate
//! than QR*, SIAM J. Matrix Anal. Appl. 13(4), 1992), at O(n³) per sweep. On small matrices they
//! beat the general path by avoiding what it costs around the arithmetic: no allocation (the
//! buffers live on the stack, [`Scratch`]), no dispatch, no tridiagonal or bidiagonal reduction.

/// Largest dimension handled on stack buffers (and by Jacobi first, before faer).
pub(crate) const SMALL: usize = 16;
const SMALL_LEN: usize = SMALL * SMALL;

/// Sweeps before giving up (each halves the off-diagonal mass many times over; 60 is far more
/// than any finite matrix needs, typically 6–10).
const MAX_SWEEPS: usize = 60;

/// A zeroed scratch buffer of `len` entries: on the stack up to [`SMALL`]², else on the heap.
#[allow(clippy::large_enum_variant, reason = "the inline array is the point: no allocation for the small matrices")]
pub(crate) enum Scratch {
    Stack([f64; SMALL_LEN], usize),
    Heap(Vec<f64>),
}

impl Scratch {
    pub(crate) fn zeros(len: usize) -> Self {
        if len <= SMALL_LEN { Scratch::Stack([0.0; SMALL_LEN], len) } else { Scratch::Heap(vec![0.0; len]) }
    }
}

impl std::ops::Deref for Scratch {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        match self {
            Scratch::Stack(a, len) => &a[..*len],
            Scratch::Heap(v) => v,
        }
    }
}

impl std::ops::DerefMut for Scratch {
    fn deref_mut(&mut self) -> &mut [f64] {
        match self {
            Scratch::Stack(a, len) => &mut a[..*len],
            Scratch::Heap(v) => v,
        }
    }
}

fn set_identity(z: &mut [f64], n: usize) {
    z[..n * n].fill(0.0);
    for i in 0..n {
        z[i * n + i] = 1.0;
    }
}

/// Columns p, q of the column-major `x` (leading dimension `rows`) ← (c x_p − s x_q, s x_p + c x_q).
fn rotate(x: &mut [f64], rows: usize, p: usize, q: usize, c: f64, s: f64) {
    for i in 0..rows {
        let (a, b) = (x[p * rows + i], x[q * rows + i]);
        x[p * rows + i] = c * a - s * b;
        x[q * rows + i] = s * a + c * b;
    }
}

/// Swaps columns p and q of the column-major `x` (leading dimension `rows`).
fn swap_columns(x: &mut [f64], rows: usize, p: usize, q: usize) {
    if p != q {
        for i in 0..rows {
            x.swap(p * rows + i, q * rows + i);
        }
    }
}

/// Eigenvalues, ascending, into `w[..n]` and, with `z` (n × n), the eigenvectors as its columns,
/// of the symmetric n × n matrix in `b` (both triangles, column-major; overwritten) by the cyclic
/// Jacobi method: A = Z diag(w) Zᵀ. `false` only for non-finite input.
pub(crate) fn symmetric_eigen(b: &mut [f64], n: usize, mut z: Option<&mut [f64]>, w: &mut [f64]) -> bool {
    if b[..n * n].iter().any(|x| !x.is_finite()) {
        return false;
    }
    for j in 0..n {
        for i in j + 1..n {
            let v = 0.5 * (b[j * n + i] + b[i * n + j]);
            b[j * n + i] = v;
            b[i * n + j] = v;
        }
    }
    if let Some(z) = z.as_deref_mut() {
        set_identity(z, n);
    }
    for _ in 0..MAX_SWEEPS {
        let (mut off, mut diag) = (0.0, 0.0);
        for j in 0..n {
            diag += b[j * n + j] * b[j * n + j];
            for i in j + 1..n {
                off += 2.0 * b[j * n + i] * b[j * n + i];
            }
        }
        if off <= f64::EPSILON * f64::EPSILON * diag || off == 0.0 {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = b[q * n + p];
                if apq == 0.0 {
                    continue;
                }
                // The rotation J (columns p, q: (c, −s), (s, c)) with (JᵀBJ)_pq = 0:
                // t = tan θ, the smaller root of t² + 2ϑt − 1 = 0, ϑ = (b_qq − b_pp) / (2 b_pq).
                let theta = (b[q * n + q] - b[p * n + p]) / (2.0 * apq);
                let t = if theta == 0.0 {
                    1.0
                } else if theta.abs() > 1e150 {
                    0.5 / theta
                } else {
                    theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
                };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                let tau = s / (1.0 + c);
                b[p * n + p] -= t * apq;
                b[q * n + q] += t * apq;
                b[q * n + p] = 0.0;
                b[p * n + q] = 0.0;
                for k in (0..n).filter(|&k| k != p && k != q) {
                    let (g, h) = (b[p * n + k], b[q * n + k]);
                    let (gp, hq) = (g - s * (h + g * tau), h + s * (g - h * tau));
                    b[p * n + k] = gp;
                    b[k * n + p] = gp;
                    b[q * n + k] = hq;
                    b[k * n + q] = hq;
                }
                if let Some(z) = z.as_deref_mut() {
                    rotate(z, n, p, q, c, s);
                }
            }
        }
    }
    for i in 0..n {
        w[i] = b[i * n + i];
    }
    // Ascending, the vectors moved with their values (selection sort: n ≤ a few dozen).
    for i in 0..n {
        let k = (i..n).min_by(|&x, &y| w[x].total_cmp(&w[y])).unwrap_or(i);
        if k != i {
            w.swap(i, k);
            if let Some(z) = z.as_deref_mut() {
                swap_columns(z, n, i, k);
            }
        }
    }
    true
}

/// The eigenvalues alone, ascending, into `w[..n]`, of the symmetric n × n matrix in `b` (both
/// triangles, column-major; overwritten), 3 ≤ n ≤ [`SMALL`]: Householder reduction to a
/// tridiagonal T, then implicit QR steps with Wilkinson's shift on T (Golub & Van Loan, *Matrix
/// Computations*, 4th ed., Algs. 8.3.1 and 8.3.3), O(1) work per rotation where Jacobi's costs
/// O(n). `false` for non-finite input or if the steps do not converge in 30 n (then use
/// [`symmetric_eigen`] on the original matrix).
pub(crate) fn symmetric_eigenvalues(b: &mut [f64], n: usize, w: &mut [f64]) -> bool {
    debug_assert!((3..=SMALL).contains(&n));
    if b[..n * n].iter().any(|x| !x.is_finite()) {
        return false;
    }
    // To unit size by a power of two (exact, so the steps are those of the unscaled matrix): the
    // reduction's sums of squares then neither overflow nor underflow.
    let big = b[..n * n].iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if big == 0.0 {
        w[..n].fill(0.0);
        return true;
    }
    let (down, up) = power_of_two_scale(big);
    b[..n * n].iter_mut().for_each(|x| *x *= down);
    let mut e = [0.0; SMALL];
    tridiagonalise(b, n, &mut w[..n], &mut e[..n - 1]);
    if !tridiagonal_qr(&mut w[..n], &mut e[..n - 1]) {
        return false;
    }
    w[..n].iter_mut().for_each(|x| *x *= up);
    for i in 1..n {
        let mut j = i;
        while j > 0 && w[j - 1] > w[j] {
            w.swap(j - 1, j);
            j -= 1;
        }
    }
    true
}

/// (2⁻ᵏ, 2ᵏ) with 2ᵏ ≤ `big` < 2ᵏ⁺¹ for a finite positive `big` (k clamped to the normal range).
fn power_of_two_scale(big: f64) -> (f64, f64) {
    let k = (((big.to_bits() >> 52) & 0x7ff) as i32 - 1023).clamp(-1022, 1023);
    let pow = |e: i32| f64::from_bits(((e + 1023) as u64) << 52);
    (pow(-k), pow(k))
}

/// √(x² + z²): directly when the squares neither overflow nor underflow (glibc's `hypot`, careful
/// about both, costs several times more), else by `hypot`.
#[inline]
fn pythag(x: f64, z: f64) -> f64 {
    let s = x * x + z * z;
    if s.is_finite() && s > 1e-290 { s.sqrt() } else { x.hypot(z) }
}

/// Householder reduction of the symmetric n × n `a` (column-major, lower triangle used and
/// overwritten) to the tridiagonal with diagonal `d` and off-diagonal `e`.
fn tridiagonalise(a: &mut [f64], n: usize, d: &mut [f64], e: &mut [f64]) {
    let at = |i: usize, j: usize| j * n + i;
    let (mut v, mut p) = ([0.0; SMALL], [0.0; SMALL]);
    for k in 0..n - 2 {
        let m = n - k - 1;
        let x0 = a[at(k + 1, k)];
        let norm = (0..m).map(|i| a[at(k + 1 + i, k)].powi(2)).sum::<f64>().sqrt();
        d[k] = a[at(k, k)];
        if norm == 0.0 {
            e[k] = 0.0;
            continue;
        }
        // v = x − α e₁ with α = −sign(x₀)‖x‖ (no cancellation); H = I − β v vᵀ maps x to α e₁.
        let alpha = if x0 > 0.0 { -norm } else { norm };
        for i in 0..m {
            v[i] = a[at(k + 1 + i, k)];
        }
        v[0] -= alpha;
        let beta = 2.0 / v[..m].iter().map(|x| x * x).sum::<f64>();
        // A₂₂ ← H A₂₂ H = A₂₂ − v wᵀ − w vᵀ with p = β A₂₂ v, w = p − (β pᵀv / 2) v.
        for i in 0..m {
            p[i] = beta * (0..m).map(|j| a[at(k + 1 + i.max(j), k + 1 + i.min(j))] * v[j]).sum::<f64>();
        }
        let half = 0.5 * beta * (0..m).map(|i| p[i] * v[i]).sum::<f64>();
        for i in 0..m {
            p[i] -= half * v[i];
        }
        for j in 0..m {
            for i in j..m {
                a[at(k + 1 + i, k + 1 + j)] -= v[i] * p[j] + p[i] * v[j];
            }
        }
        e[k] = alpha;
    }
    d[n - 2] = a[at(n - 2, n - 2)];
    e[n - 2] = a[at(n - 1, n - 2)];
    d[n - 1] = a[at(n - 1, n - 1)];
}

/// Implicit symmetric QR steps with Wilkinson's shift on the tridiagonal (`d`, `e`) until every
/// off-diagonal entry is negligible (|e_k| ≤ ε(|d_k| + |d_k+1|)); `d` then holds the eigenvalues.
/// `false` if that takes more than 30 n steps.
fn tridiagonal_qr(d: &mut [f64], e: &mut [f64]) -> bool {
    let n = d.len();
    let small = |e: f64, a: f64, b: f64| e.abs() <= f64::EPSILON * (a.abs() + b.abs()) || e == 0.0;
    let mut hi = n - 1;
    let mut steps = 0;
    while hi > 0 {
        if small(e[hi - 1], d[hi - 1], d[hi]) {
            e[hi - 1] = 0.0;
            hi -= 1;
            continue;
        }
        steps += 1;
        if steps > 30 * n {
            return false;
        }
        let mut lo = hi - 1;
        while lo > 0 && !small(e[lo - 1], d[lo - 1], d[lo]) {
            lo -= 1;
        }
        if lo > 0 {
            e[lo - 1] = 0.0;
        }
        // Wilkinson's shift: the eigenvalue of the trailing 2 × 2 closer to d_hi.
        let (delta, f) = (0.5 * (d[hi - 1] - d[hi]), e[hi - 1]);
        let mu = d[hi] - f * f / (delta + if delta >= 0.0 { 1.0 } else { -1.0 } * pythag(delta, f));
        let (mut x, mut z) = (d[lo] - mu, e[lo]);
        for k in lo..hi {
            // Qᵀ (x, z) = (r, 0) with Qᵀ = [c s; −s c], applied as T ← Qᵀ T Q on rows/columns k, k + 1.
            let r = pythag(x, z);
            let (c, s) = if r == 0.0 { (1.0, 0.0) } else { (x / r, z / r) };
            if k > lo {
                e[k - 1] = r;
            }
            let (a, b, cc) = (d[k], e[k], d[k + 1]);
            d[k] = c * c * a + 2.0 * c * s * b + s * s * cc;
            d[k + 1] = s * s * a - 2.0 * c * s * b + c * c * cc;
            e[k] = c * s * (cc - a) + (c * c - s * s) * b;
            if k + 1 < hi {
                // The bulge at (k, k + 2) and the rotated e_k+1.
                z = s * e[k + 1];
                e[k + 1] *= c;
                x = e[k];
            }
        }
    }
    true
}

/// (c, s) of the rotation that makes columns p, q of W orthogonal, from α = ‖w_p‖², β = ‖w_q‖²,
/// γ = w_pᵀw_q (Golub & Van Loan §8.6.3).
fn rotation(alpha: f64, beta: f64, gamma: f64) -> (f64, f64) {
    let zeta = (beta - alpha) / (2.0 * gamma);
    let t = if zeta == 0.0 {
        1.0
    } else if zeta.abs() > 1e150 {
        0.5 / zeta
    } else {
        zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt())
    };
    let c = 1.0 / (1.0 + t * t).sqrt();
    (c, c * t)
}

/// One-sided (Hestenes) Jacobi SVD of the m × n matrix in `wm` (column-major, m ≥ n): columns of
/// W = A V are rotated until orthogonal; then σ_j = ‖W e_j‖ (into `s[..n]`, descending) and
/// U e_j = W e_j / σ_j overwrites `wm` (columns for σ_j = 0 completed to an orthonormal set), V
/// (n × n) into `v`. `false` only for non-finite input.
pub(crate) fn svd(wm: &mut [f64], m: usize, n: usize, v: &mut [f64], s: &mut [f64]) -> bool {
    debug_assert!(m >= n);
    if wm[..m * n].iter().any(|x| !x.is_finite()) {
        return false;
    }
    set_identity(v, n);
    for _ in 0..MAX_SWEEPS {
        let mut rotated = false;
        for p in 0..n {
            for q in p + 1..n {
                let (mut alpha, mut beta, mut gamma) = (0.0, 0.0, 0.0);
                for i in 0..m {
                    let (x, y) = (wm[p * m + i], wm[q * m + i]);
                    alpha += x * x;
                    beta += y * y;
                    gamma += x * y;
                }
                if gamma == 0.0 || gamma.abs() <= f64::EPSILON * (alpha * beta).sqrt() {
                    continue;
                }
                rotated = true;
                let (c, sn) = rotation(alpha, beta, gamma);
                rotate(wm, m, p, q, c, sn);
                rotate(v, n, p, q, c, sn);
            }
        }
        if !rotated {
            break;
        }
    }
    for j in 0..n {
        s[j] = (0..m).map(|i| wm[j * m + i] * wm[j * m + i]).sum::<f64>().sqrt();
    }
    for i in 0..n {
        let k = (i..n).max_by(|&x, &y| s[x].total_cmp(&s[y]).then(y.cmp(&x))).unwrap_or(i);
        if k != i {
            s.swap(i, k);
            swap_columns(wm, m, i, k);
            swap_columns(v, n, i, k);
        }
    }
    let tiny = s.first().copied().unwrap_or(0.0) * f64::EPSILON * n as f64;
    let mut good = n;
    for j in 0..n {
        if s[j] > tiny && s[j] > 0.0 {
            let inv = 1.0 / s[j];
            for x in &mut wm[j * m..(j + 1) * m] {
                *x *= inv;
            }
        } else {
            s[j] = 0.0;
            good = good.min(j);
        }
    }
    complete_columns(wm, m, n, good);
    true
}

/// Fills columns `first..cols` of the column-major m × `cols` matrix `u`, whose columns
/// `0..first` are orthonormal, so that all are: each the unit vector with the largest remainder
/// after projecting out the columns already set (twice, for orthogonality to working precision).
pub(crate) fn complete_columns(u: &mut [f64], m: usize, cols: usize, first: usize) {
    let mut x = Scratch::zeros(m);
    for k in first..cols {
        let mut best = (f64::NEG_INFINITY, 0);
        for e in 0..m {
            let norm = remainder(u, m, k, e, &mut x);
            if norm > best.0 {
                best = (norm, e);
            }
        }
        let norm = remainder(u, m, k, best.1, &mut x);
        for i in 0..m {
            u[k * m + i] = x[i] / norm;
        }
    }
}

/// x = e_e minus its projection on columns 0..k of `u` (twice); returns ‖x‖.
fn remainder(u: &[f64], m: usize, k: usize, e: usize, x: &mut [f64]) -> f64 {
    x.fill(0.0);
    x[e] = 1.0;
    for _ in 0..2 {
        for j in 0..k {
            let col = &u[j * m..(j + 1) * m];
            let d: f64 = col.iter().zip(x.iter()).map(|(a, b)| a * b).sum();
            for (xi, ci) in x.iter_mut().zip(col) {
                *xi -= d * ci;
            }
        }
    }
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::{Mat, MatRef};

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

    /// The thin SVD of any A through the slice kernel (on Aᵀ when it is wide): (U, s, V).
    fn svd_of(a: MatRef<'_, f64>) -> Option<(Mat<f64>, Vec<f64>, Mat<f64>)> {
        let (m, n) = (a.nrows(), a.ncols());
        if m < n {
            return svd_of(a.transpose()).map(|(u, s, v)| (v, s, u));
        }
        let mut w: Vec<f64> = (0..n).flat_map(|j| (0..m).map(move |i| a[(i, j)])).collect();
        let (mut v, mut s) = (vec![0.0; n * n], vec![0.0; n]);
        svd(&mut w, m, n, &mut v, &mut s).then(|| (Mat::from_fn(m, n, |i, j| w[j * m + i]), s, Mat::from_fn(n, n, |i, j| v[j * n + i])))
    }

    #[test]
    fn svd_reconstructs_and_matches_faers_values_on_random_and_rank_deficient_matrices() {
        let mut seed = 3;
        for (m, n, rank) in [(5, 5, 5), (7, 4, 4), (4, 7, 4), (6, 6, 2), (5, 3, 0), (1, 1, 1), (9, 9, 9), (20, 17, 17), (17, 17, 3)] {
            // A = L Rᵀ with L (m × rank), R (n × rank).
            let l = Mat::from_fn(m, rank, |_, _| lcg(&mut seed));
            let r = Mat::from_fn(n, rank, |_, _| lcg(&mut seed));
            let a = &l * r.transpose();
            let (u, s, v) = svd_of(a.as_ref()).unwrap();
            let k = m.min(n);
            assert_eq!((u.nrows(), u.ncols(), s.len(), v.nrows(), v.ncols()), (m, k, k, n, k));
            orthonormal_columns(&u);
            orthonormal_columns(&v);
            let mut full = Mat::<f64>::zeros(m, m);
            full.as_mut().subcols_mut(0, k).copy_from(&u);
            let mut buf: Vec<f64> = (0..m).flat_map(|j| (0..m).map(move |i| (i, j))).map(|(i, j)| full[(i, j)]).collect();
            complete_columns(&mut buf, m, m, k);
            orthonormal_columns(&Mat::from_fn(m, m, |i, j| buf[j * m + i]));
            let rec = &u * Mat::from_fn(k, k, |i, c| if i == c { s[i] } else { 0.0 }) * v.transpose();
            let scale = s.first().copied().unwrap_or(0.0).max(1.0);
            for c in 0..n {
                for i in 0..m {
                    assert!((rec[(i, c)] - a[(i, c)]).abs() < 1e-13 * scale, "{m}×{n} rank {rank}");
                }
            }
            let f = a.thin_svd().unwrap();
            for i in 0..k {
                assert!((s[i] - f.S().column_vector()[i]).abs() < 1e-13 * scale, "σ{i}");
                assert!(i == 0 || s[i] <= s[i - 1]);
            }
            assert_eq!(s.iter().filter(|x| **x > 1e-12 * scale).count(), rank);
        }
        assert!(svd_of(Mat::from_fn(2, 2, |i, _| if i == 0 { f64::NAN } else { 1.0 }).as_ref()).is_none());
    }

    #[test]
    fn symmetric_eigen_matches_faer_with_repeated_eigenvalues() {
        let mut seed = 11;
        for n in [1usize, 2, 4, 5, 8, 13, 16, 21] {
            let q = Mat::from_fn(n, n, |_, _| lcg(&mut seed)).qr().compute_Q();
            // Eigenvalues with a threefold one.
            let lam: Vec<f64> = (0..n).map(|i| if i < 3 { 2.0 } else { i as f64 - 4.5 }).collect();
            let a = &q * Mat::from_fn(n, n, |i, j| if i == j { lam[i] } else { 0.0 }) * q.transpose();
            let mut b: Vec<f64> = (0..n).flat_map(|j| (0..n).map(move |i| (i, j))).map(|(i, j)| a[(i, j)]).collect();
            let (mut zb, mut w) = (vec![0.0; n * n], vec![0.0; n]);
            assert!(symmetric_eigen(&mut b, n, Some(&mut zb), &mut w));
            let z = Mat::from_fn(n, n, |i, j| zb[j * n + i]);
            orthonormal_columns(&z);
            let mut sorted = lam.clone();
            sorted.sort_by(f64::total_cmp);
            let faer = a.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
            for i in 0..n {
                assert!((w[i] - sorted[i]).abs() < 1e-12, "n {n} λ{i}: {} vs {}", w[i], sorted[i]);
                assert!((w[i] - faer[i]).abs() < 1e-13 * lam.iter().fold(1.0f64, |m, l| m.max(l.abs())), "n {n} λ{i} against faer");
            }
            let rec = &z * Mat::from_fn(n, n, |i, j| if i == j { w[i] } else { 0.0 }) * z.transpose();
            for j in 0..n {
                for i in 0..n {
                    assert!((rec[(i, j)] - a[(i, j)]).abs() < 1e-12);
                }
            }
            // Values only: the same values.
            let mut b2: Vec<f64> = (0..n).flat_map(|j| (0..n).map(move |i| (i, j))).map(|(i, j)| a[(i, j)]).collect();
            let mut w2 = vec![0.0; n];
            assert!(symmetric_eigen(&mut b2, n, None, &mut w2));
            assert_eq!(w, w2);
        }
        for n in [3usize, 4, 5, 9, 16] {
            // Values only through the tridiagonal QR steps: random, with a threefold eigenvalue,
            // diagonal, and graded (entries over 10 orders of magnitude).
            for case in 0..4 {
                let q = Mat::from_fn(n, n, |_, _| lcg(&mut seed)).qr().compute_Q();
                let lam: Vec<f64> = (0..n)
                    .map(|i| match case {
                        0 => lcg(&mut seed) * 3.0,
                        1 => {
                            if i < 3 {
                                -1.5
                            } else {
                                i as f64
                            }
                        }
                        _ => 10f64.powi(i as i32 * 10 / n as i32) * if i % 2 == 0 { 1.0 } else { -1.0 },
                    })
                    .collect();
                let a = if case == 2 {
                    Mat::from_fn(n, n, |i, j| if i == j { lam[i] } else { 0.0 })
                } else {
                    &q * Mat::from_fn(n, n, |i, j| if i == j { lam[i] } else { 0.0 }) * q.transpose()
                };
                let mut b: Vec<f64> = (0..n).flat_map(|j| (0..n).map(move |i| (i, j))).map(|(i, j)| a[(i, j)]).collect();
                let mut w = vec![0.0; n];
                assert!(symmetric_eigenvalues(&mut b, n, &mut w), "n {n} case {case} did not converge");
                let faer = a.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
                let scale = lam.iter().fold(1.0f64, |m, l| m.max(l.abs()));
                for i in 0..n {
                    assert!((w[i] - faer[i]).abs() < 1e-13 * scale, "n {n} case {case} λ{i}: {} vs faer {}", w[i], faer[i]);
                }
            }
        }
        // Far from unit size: the same digits (the reduction's sums of squares underflowed to 0
        // at 1e-250 before the power-of-two scaling).
        for scale in [1e-250, 1e250] {
            let n = 5;
            let q = Mat::from_fn(n, n, |_, _| lcg(&mut seed)).qr().compute_Q();
            let a = &q * Mat::from_fn(n, n, |i, j| if i == j { (i as f64 - 1.7) * scale } else { 0.0 }) * q.transpose();
            let mut b: Vec<f64> = (0..n).flat_map(|j| (0..n).map(move |i| (i, j))).map(|(i, j)| a[(i, j)]).collect();
            let mut w = vec![0.0; n];
            assert!(symmetric_eigenvalues(&mut b, n, &mut w), "scale {scale:e} did not converge");
            let faer = a.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
            for i in 0..n {
                assert!((w[i] - faer[i]).abs() < 1e-13 * 3.3 * scale, "scale {scale:e} λ{i}: {} vs faer {}", w[i], faer[i]);
            }
        }
        let mut bad = vec![f64::NAN; 4];
        assert!(!symmetric_eigen(&mut bad, 2, None, &mut [0.0; 2]));
    }
}
