//! # tp-lapack: Clarabel's dense kernels on faer
//!
//! Clarabel's PSD cones call eight Fortran BLAS/LAPACK routines for `f64`. This crate exports them
//! with the Fortran ABI (every argument by pointer, column-major storage with leading dimensions,
//! no hidden string-length arguments), implemented on faer, so that `cargo build` needs no system
//! BLAS: `dgemm_`, `dsyrk_`, `dsyr2k_` (BLAS 3), `dpotrf_`, `dpotrs_` (Cholesky), `dsyevr_`
//! (symmetric eigensolver, `RANGE = 'A'` only), `dgesdd_` and `dgesvd_` (SVD, jobs `N`, `S`, `A`).
//! Workspace queries (`LWORK = -1`) are honoured; no workspace is needed otherwise.
//!
//! Matrices up to 16 × 16 — the 4 × 4 and 5 × 5 blocks of the wing's LMIs, called hundreds of
//! thousands of times per solve — take a path of their own on stack buffers: products by plain
//! loops, eigenvalues by tridiagonal QR steps, eigenvectors and SVDs by Jacobi (module `jacobi`); faer
//! serves the larger ones. Both agree to 10⁻¹³ relative (the tests run every routine at both sizes).
//!
//! Link it by depending on it and naming it once (`use tp_lapack as _;`). It must not be combined
//! with another BLAS provider (duplicate symbols).
#![allow(clippy::missing_safety_doc, clippy::too_many_arguments, non_snake_case)]

mod jacobi;

use jacobi::Scratch;

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par, Side};
use std::os::raw::{c_char, c_int};

/// Which of these routines exist (for documentation and tests).
pub const SYMBOLS: [&str; 8] = ["dgemm_", "dsyrk_", "dsyr2k_", "dpotrf_", "dpotrs_", "dsyevr_", "dgesdd_", "dgesvd_"];

#[inline]
fn up(c: c_char) -> u8 {
    (c as u8).to_ascii_uppercase()
}

unsafe fn view<'a>(p: *const f64, m: usize, n: usize, ld: usize) -> MatRef<'a, f64> {
    if m == 0 || n == 0 {
        return MatRef::from_column_major_slice(&[], m, n);
    }
    unsafe { MatRef::from_column_major_slice_with_stride(std::slice::from_raw_parts(p, ld * (n - 1) + m), m, n, ld) }
}

unsafe fn view_mut<'a>(p: *mut f64, m: usize, n: usize, ld: usize) -> MatMut<'a, f64> {
    if m == 0 || n == 0 {
        return MatMut::from_column_major_slice_mut(&mut [], m, n);
    }
    unsafe { MatMut::from_column_major_slice_with_stride_mut(std::slice::from_raw_parts_mut(p, ld * (n - 1) + m), m, n, ld) }
}

/// Scales `c` by beta in place; beta = 0 overwrites (NaN in C must not survive, as in BLAS).
fn scale(mut c: MatMut<'_, f64>, beta: f64, lower: Option<bool>) {
    for j in 0..c.ncols() {
        for i in 0..c.nrows() {
            let inside = match lower {
                None => true,
                Some(true) => i >= j,
                Some(false) => i <= j,
            };
            if inside {
                c[(i, j)] = if beta == 0.0 { 0.0 } else { beta * c[(i, j)] };
            }
        }
    }
}

/// C := alpha·op(A)·op(B) + beta·C.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dgemm_(
    transa: *const c_char,
    transb: *const c_char,
    m: *const c_int,
    n: *const c_int,
    k: *const c_int,
    alpha: *const f64,
    a: *const f64,
    lda: *const c_int,
    b: *const f64,
    ldb: *const c_int,
    beta: *const f64,
    c: *mut f64,
    ldc: *const c_int,
) {
    unsafe {
        let (m, n, k) = (*m as usize, *n as usize, *k as usize);
        let ta = up(*transa) != b'N';
        let tb = up(*transb) != b'N';
        if m * n * k <= SMALL_PRODUCT {
            let d =
                SmallProduct { m, n, k, a, lda: *lda as usize, b, ldb: *ldb as usize, c, ldc: *ldc as usize, alpha: *alpha, beta: *beta };
            match (ta, tb) {
                (false, false) => d.run::<false, false>(),
                (true, false) => d.run::<true, false>(),
                (false, true) => d.run::<false, true>(),
                (true, true) => d.run::<true, true>(),
            }
            return;
        }
        let av = if ta { view(a, k, m, *lda as usize).transpose() } else { view(a, m, k, *lda as usize) };
        let bv = if tb { view(b, n, k, *ldb as usize).transpose() } else { view(b, k, n, *ldb as usize) };
        let mut cv = view_mut(c, m, n, *ldc as usize);
        scale(cv.rb_mut(), *beta, None);
        if k > 0 && *alpha != 0.0 {
            matmul(cv, Accum::Add, av, bv, *alpha, Par::Seq);
        }
    }
}

use faer::prelude::ReborrowMut;

/// Products with m·n·k up to this (16³) are computed by plain loops: below it faer's dispatch,
/// packing and planning cost more than the arithmetic (Clarabel's PSD cones call 4 × 4 and 5 × 5).
const SMALL_PRODUCT: usize = jacobi::SMALL * jacobi::SMALL * jacobi::SMALL;

/// A small `dgemm_` call: plain loops, one copy per transpose combination (the loads then have
/// fixed strides and the sums vectorise).
struct SmallProduct {
    m: usize,
    n: usize,
    k: usize,
    a: *const f64,
    lda: usize,
    b: *const f64,
    ldb: usize,
    c: *mut f64,
    ldc: usize,
    alpha: f64,
    beta: f64,
}

impl SmallProduct {
    #[inline(always)]
    unsafe fn run<const TA: bool, const TB: bool>(&self) {
        unsafe {
            let opa = |i: usize, l: usize| if TA { *self.a.add(i * self.lda + l) } else { *self.a.add(l * self.lda + i) };
            let opb = |l: usize, j: usize| if TB { *self.b.add(l * self.ldb + j) } else { *self.b.add(j * self.ldb + l) };
            for j in 0..self.n {
                for i in 0..self.m {
                    let mut acc = 0.0;
                    for l in 0..self.k {
                        acc += opa(i, l) * opb(l, j);
                    }
                    update(self.c.add(j * self.ldc + i), self.beta, self.alpha, acc);
                }
            }
        }
    }
}

/// c ← beta·c + alpha·acc, with beta = 0 overwriting (NaN in C must not survive, as in BLAS).
#[inline]
unsafe fn update(c: *mut f64, beta: f64, alpha: f64, acc: f64) {
    unsafe {
        let old = if beta == 0.0 { 0.0 } else { beta * *c };
        *c = old + if alpha == 0.0 { 0.0 } else { alpha * acc };
    }
}

fn update_triangle(mut c: MatMut<'_, f64>, t: &Mat<f64>, lower: bool) {
    for j in 0..c.ncols() {
        for i in 0..c.nrows() {
            if (lower && i >= j) || (!lower && i <= j) {
                c[(i, j)] += t[(i, j)];
            }
        }
    }
}

/// C := alpha·A·Aᵀ + beta·C (trans = N) or alpha·Aᵀ·A + beta·C (trans = T), triangle `uplo` only.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dsyrk_(
    uplo: *const c_char,
    trans: *const c_char,
    n: *const c_int,
    k: *const c_int,
    alpha: *const f64,
    a: *const f64,
    lda: *const c_int,
    beta: *const f64,
    c: *mut f64,
    ldc: *const c_int,
) {
    unsafe {
        let (n, k) = (*n as usize, *k as usize);
        let lower = up(*uplo) == b'L';
        let notrans = up(*trans) == b'N';
        if n * n * k <= SMALL_PRODUCT {
            let (lda, ldc) = (*lda as usize, *ldc as usize);
            let op = |i: usize, l: usize| if notrans { *a.add(l * lda + i) } else { *a.add(i * lda + l) };
            for j in 0..n {
                for i in if lower { j..n } else { 0..j + 1 } {
                    let acc: f64 = (0..k).map(|l| op(i, l) * op(j, l)).sum();
                    update(c.add(j * ldc + i), *beta, *alpha, acc);
                }
            }
            return;
        }
        let av = if notrans { view(a, n, k, *lda as usize) } else { view(a, k, n, *lda as usize).transpose() };
        let mut cv = view_mut(c, n, n, *ldc as usize);
        scale(cv.rb_mut(), *beta, Some(lower));
        if k > 0 && *alpha != 0.0 {
            let mut t = Mat::zeros(n, n);
            matmul(t.as_mut(), Accum::Replace, av, av.transpose(), *alpha, Par::Seq);
            update_triangle(cv, &t, lower);
        }
    }
}

/// C := alpha·(A·Bᵀ + B·Aᵀ) + beta·C (trans = N) or alpha·(Aᵀ·B + Bᵀ·A) + beta·C (trans = T).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dsyr2k_(
    uplo: *const c_char,
    trans: *const c_char,
    n: *const c_int,
    k: *const c_int,
    alpha: *const f64,
    a: *const f64,
    lda: *const c_int,
    b: *const f64,
    ldb: *const c_int,
    beta: *const f64,
    c: *mut f64,
    ldc: *const c_int,
) {
    unsafe {
        let (n, k) = (*n as usize, *k as usize);
        let lower = up(*uplo) == b'L';
        let notrans = up(*trans) == b'N';
        if n * n * k <= SMALL_PRODUCT {
            let (lda, ldb, ldc) = (*lda as usize, *ldb as usize, *ldc as usize);
            let opa = |i: usize, l: usize| if notrans { *a.add(l * lda + i) } else { *a.add(i * lda + l) };
            let opb = |i: usize, l: usize| if notrans { *b.add(l * ldb + i) } else { *b.add(i * ldb + l) };
            for j in 0..n {
                for i in if lower { j..n } else { 0..j + 1 } {
                    let acc: f64 = (0..k).map(|l| opa(i, l) * opb(j, l) + opb(i, l) * opa(j, l)).sum();
                    update(c.add(j * ldc + i), *beta, *alpha, acc);
                }
            }
            return;
        }
        let av = if notrans { view(a, n, k, *lda as usize) } else { view(a, k, n, *lda as usize).transpose() };
        let bv = if notrans { view(b, n, k, *ldb as usize) } else { view(b, k, n, *ldb as usize).transpose() };
        let mut cv = view_mut(c, n, n, *ldc as usize);
        scale(cv.rb_mut(), *beta, Some(lower));
        if k > 0 && *alpha != 0.0 {
            let mut t = Mat::zeros(n, n);
            matmul(t.as_mut(), Accum::Replace, av, bv.transpose(), *alpha, Par::Seq);
            matmul(t.as_mut(), Accum::Add, bv, av.transpose(), *alpha, Par::Seq);
            update_triangle(cv, &t, lower);
        }
    }
}

/// Cholesky factorisation A = L·Lᵀ (uplo = L) or Uᵀ·U (uplo = U) in place; INFO = i > 0 when the
/// leading minor of order i is not positive definite.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dpotrf_(uplo: *const c_char, n: *const c_int, a: *mut f64, lda: *const c_int, info: *mut c_int) {
    unsafe {
        let n = *n as usize;
        let lower = up(*uplo) == b'L';
        let mut av = view_mut(a, n, n, *lda as usize);
        *info = 0;
        // Work on the lower factor; for uplo = U read/write the transpose.
        let get = |m: &MatMut<'_, f64>, i: usize, j: usize| if lower { m[(i, j)] } else { m[(j, i)] };
        for j in 0..n {
            let mut d = get(&av, j, j);
            for l in 0..j {
                let x = get(&av, j, l);
                d -= x * x;
            }
            if !(d > 0.0) || !d.is_finite() {
                *info = (j + 1) as c_int;
                return;
            }
            let d = d.sqrt();
            av[(j, j)] = d;
            for i in j + 1..n {
                let mut s = get(&av, i, j);
                for l in 0..j {
                    s -= get(&av, i, l) * get(&av, j, l);
                }
                if lower { av[(i, j)] = s / d } else { av[(j, i)] = s / d }
            }
        }
    }
}

/// Solves A·X = B with the factor from [`dpotrf_`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dpotrs_(
    uplo: *const c_char,
    n: *const c_int,
    nrhs: *const c_int,
    a: *const f64,
    lda: *const c_int,
    b: *mut f64,
    ldb: *const c_int,
    info: *mut c_int,
) {
    unsafe {
        let (n, nrhs) = (*n as usize, *nrhs as usize);
        let lower = up(*uplo) == b'L';
        let av = view(a, n, n, *lda as usize);
        let l = |i: usize, j: usize| if lower { av[(i, j)] } else { av[(j, i)] };
        let mut bv = view_mut(b, n, nrhs, *ldb as usize);
        *info = 0;
        for c in 0..nrhs {
            for i in 0..n {
                let mut s = bv[(i, c)];
                for k in 0..i {
                    s -= l(i, k) * bv[(k, c)];
                }
                bv[(i, c)] = s / l(i, i);
            }
            for i in (0..n).rev() {
                let mut s = bv[(i, c)];
                for k in i + 1..n {
                    s -= l(k, i) * bv[(k, c)];
                }
                bv[(i, c)] = s / l(i, i);
            }
        }
    }
}

/// All eigenvalues (ascending, in W) and optionally eigenvectors (columns of Z) of a symmetric
/// matrix given by its `uplo` triangle. Only RANGE = 'A' is supported (INFO = −2 otherwise).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dsyevr_(
    jobz: *const c_char,
    range: *const c_char,
    uplo: *const c_char,
    n: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    _vl: *const f64,
    _vu: *const f64,
    _il: *const c_int,
    _iu: *const c_int,
    _abstol: *const f64,
    m: *mut c_int,
    w: *mut f64,
    z: *mut f64,
    ldz: *const c_int,
    isuppz: *mut c_int,
    work: *mut f64,
    lwork: *const c_int,
    iwork: *mut c_int,
    liwork: *const c_int,
    info: *mut c_int,
) {
    unsafe {
        *info = 0;
        if *lwork == -1 || *liwork == -1 {
            *work = 1.0;
            *iwork = 1;
            return;
        }
        if up(*range) != b'A' {
            *info = -2;
            return;
        }
        let n = *n as usize;
        let vectors = up(*jobz) == b'V';
        let lower = up(*uplo) == b'L';
        let (a, lda) = (a as *const f64, *lda as usize);
        let at = |i: usize, j: usize| if (lower && i >= j) || (!lower && i <= j) { *a.add(j * lda + i) } else { *a.add(i * lda + j) };
        *m = n as c_int;
        if n == 0 {
            return;
        }
        let ws = std::slice::from_raw_parts_mut(w, n);
        let mut full = Scratch::zeros(n * n);
        let fill = |full: &mut [f64]| {
            for j in 0..n {
                for i in 0..n {
                    full[j * n + i] = at(i, j);
                }
            }
        };
        fill(&mut full);
        let mut zb = vectors.then(|| Scratch::zeros(n * n));
        // Small matrices on the stack: eigenvalues alone by tridiagonal QR steps, with vectors by
        // Jacobi. Larger: faer. Jacobi (on the matrix as given) whenever the first choice fails.
        let first = if n > jacobi::SMALL {
            faer_eigen(&full, n, ws, zb.as_deref_mut())
        } else {
            !vectors && n >= 3 && jacobi::symmetric_eigenvalues(&mut full, n, ws)
        };
        if !first {
            fill(&mut full);
        }
        if !first && !jacobi::symmetric_eigen(&mut full, n, zb.as_deref_mut(), ws) {
            *info = 1;
            return;
        }
        if let Some(zb) = zb {
            let ldz = *ldz as usize;
            for j in 0..n {
                std::ptr::copy_nonoverlapping(zb.as_ptr().add(j * n), z.add(j * ldz), n);
            }
            let sup = std::slice::from_raw_parts_mut(isuppz, 2 * n);
            for i in 0..n {
                sup[2 * i] = 1;
                sup[2 * i + 1] = n as c_int;
            }
        }
    }
}

/// faer's symmetric eigensolver on the full n × n `a` (column-major): values ascending into `w`,
/// vectors into `z`; `false` when it does not converge.
fn faer_eigen(a: &[f64], n: usize, w: &mut [f64], z: Option<&mut [f64]>) -> bool {
    let full = MatRef::from_column_major_slice(a, n, n);
    match z {
        Some(z) => match full.self_adjoint_eigen(Side::Lower) {
            Ok(evd) => {
                let s = evd.S().column_vector();
                for i in 0..n {
                    w[i] = s[i];
                }
                MatMut::from_column_major_slice_mut(z, n, n).copy_from(evd.U());
                true
            }
            Err(_) => false,
        },
        None => match full.self_adjoint_eigenvalues(Side::Lower) {
            Ok(s) => {
                w.copy_from_slice(&s);
                true
            }
            Err(_) => false,
        },
    }
}

/// Shared SVD driver for `dgesdd_` / `dgesvd_`: job N (values only), S (thin) or A (full).
unsafe fn svd_driver(
    jobu: u8,
    jobvt: u8,
    m: usize,
    n: usize,
    a: *mut f64,
    lda: usize,
    s: *mut f64,
    u: *mut f64,
    ldu: usize,
    vt: *mut f64,
    ldvt: usize,
) -> c_int {
    unsafe {
        let k = m.min(n);
        if k == 0 {
            return 0;
        }
        for j in [jobu, jobvt] {
            if !matches!(j, b'N' | b'S' | b'A') {
                return -1;
            }
        }
        let ss = std::slice::from_raw_parts_mut(s, k);
        let ucols = if jobu == b'A' { m } else { k };
        let vrows = if jobvt == b'A' { n } else { k };
        if m.max(n) > jacobi::SMALL {
            let av = view(a, m, n, lda);
            let res = if jobu == b'A' || jobvt == b'A' { av.svd() } else { av.thin_svd() };
            if let Ok(svd) = res {
                let sv = svd.S().column_vector();
                for i in 0..k {
                    ss[i] = sv[i];
                }
                if jobu != b'N' {
                    view_mut(u, m, ucols, ldu).copy_from(svd.U().subcols(0, ucols));
                }
                if jobvt != b'N' {
                    view_mut(vt, vrows, n, ldvt).copy_from(svd.V().subcols(0, vrows).transpose());
                }
                return 0;
            }
        }
        // Small matrices, or faer found no convergence: the Jacobi SVD (always converges on
        // finite input) of A (m ≥ n) or of Aᵀ = V S Uᵀ, its W widened to a full basis if asked.
        let tall = m >= n;
        let (r, c) = if tall { (m, n) } else { (n, m) };
        let full_w = if tall { jobu == b'A' } else { jobvt == b'A' };
        let mut wb = Scratch::zeros(r * if full_w { r } else { c });
        for j in 0..c {
            for i in 0..r {
                wb[j * r + i] = if tall { *a.add(j * lda + i) } else { *a.add(i * lda + j) };
            }
        }
        let mut vb = Scratch::zeros(c * c);
        if !jacobi::svd(&mut wb[..r * c], r, c, &mut vb, ss) {
            return 1;
        }
        if full_w {
            jacobi::complete_columns(&mut wb, r, r, c);
        }
        // A = U S Vᵀ with (U, V) = (W, V) when tall, (V, W) otherwise.
        let (ub, ur, vb2, vr) = if tall { (&wb, r, &vb, c) } else { (&vb, c, &wb, r) };
        if jobu != b'N' {
            for j in 0..ucols {
                std::ptr::copy_nonoverlapping(ub.as_ptr().add(j * ur), u.add(j * ldu), m);
            }
        }
        if jobvt != b'N' {
            for j in 0..n {
                for i in 0..vrows {
                    *vt.add(j * ldvt + i) = vb2[i * vr + j];
                }
            }
        }
        0
    }
}

/// Singular value decomposition (divide-and-conquer interface). JOBZ = N, S or A.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dgesdd_(
    jobz: *const c_char,
    m: *const c_int,
    n: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    s: *mut f64,
    u: *mut f64,
    ldu: *const c_int,
    vt: *mut f64,
    ldvt: *const c_int,
    work: *mut f64,
    lwork: *const c_int,
    _iwork: *mut c_int,
    info: *mut c_int,
) {
    unsafe {
        if *lwork == -1 {
            *work = 1.0;
            *info = 0;
            return;
        }
        let j = up(*jobz);
        *info = svd_driver(j, j, *m as usize, *n as usize, a, *lda as usize, s, u, *ldu as usize, vt, *ldvt as usize);
    }
}

/// Singular value decomposition (QR interface). JOBU, JOBVT = N, S or A.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn dgesvd_(
    jobu: *const c_char,
    jobvt: *const c_char,
    m: *const c_int,
    n: *const c_int,
    a: *mut f64,
    lda: *const c_int,
    s: *mut f64,
    u: *mut f64,
    ldu: *const c_int,
    vt: *mut f64,
    ldvt: *const c_int,
    work: *mut f64,
    lwork: *const c_int,
    info: *mut c_int,
) {
    unsafe {
        if *lwork == -1 {
            *work = 1.0;
            *info = 0;
            return;
        }
        *info = svd_driver(up(*jobu), up(*jobvt), *m as usize, *n as usize, a, *lda as usize, s, u, *ldu as usize, vt, *ldvt as usize);
    }
}
