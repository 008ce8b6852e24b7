//! Every exported symbol against a naive implementation, with leading dimensions larger than the
//! matrices (padding filled with NaN-free garbage that must stay untouched) and every flag.

use std::os::raw::{c_char, c_int};
use tp_lapack::*;

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// Column-major storage with leading dimension `ld` ≥ rows; the padding holds 777.
fn store(rows: usize, cols: usize, ld: usize, f: impl Fn(usize, usize) -> f64) -> Vec<f64> {
    let mut v = vec![777.0; ld * cols.max(1)];
    for j in 0..cols {
        for i in 0..rows {
            v[j * ld + i] = f(i, j);
        }
    }
    v
}
fn at(v: &[f64], ld: usize, i: usize, j: usize) -> f64 {
    v[j * ld + i]
}
fn ch(c: u8) -> c_char {
    c as c_char
}
fn padding_intact(v: &[f64], rows: usize, cols: usize, ld: usize) {
    for j in 0..cols {
        for i in rows..ld {
            assert_eq!(v[j * ld + i], 777.0, "padding ({i},{j}) overwritten");
        }
    }
}

#[test]
fn dgemm_all_transposes_and_leading_dims() {
    let mut r = Lcg(1);
    // The loop kernel (m·n·k ≤ 16³) and faer's (above).
    for (m, n, k) in [(5usize, 4usize, 3usize), (20, 17, 18)] {
        for ta in [b'N', b'T', b'C'] {
            for tb in [b'N', b't'] {
                let (ar, ac) = if ta == b'N' { (m, k) } else { (k, m) };
                let (br, bc) = if tb == b'N' { (k, n) } else { (n, k) };
                let (lda, ldb, ldc) = (ar + 2, br + 1, m + 3);
                let a0: Vec<f64> = (0..ar * ac).map(|_| r.next()).collect();
                let b0: Vec<f64> = (0..br * bc).map(|_| r.next()).collect();
                let c0: Vec<f64> = (0..m * n).map(|_| r.next()).collect();
                let a = store(ar, ac, lda, |i, j| a0[i * ac + j]);
                let b = store(br, bc, ldb, |i, j| b0[i * bc + j]);
                let mut c = store(m, n, ldc, |i, j| c0[i * n + j]);
                let (alpha, beta) = (1.5, -0.5);
                let opa = |i: usize, l: usize| if ta == b'N' { at(&a, lda, i, l) } else { at(&a, lda, l, i) };
                let opb = |l: usize, j: usize| if tb == b'N' { at(&b, ldb, l, j) } else { at(&b, ldb, j, l) };
                let expect = store(m, n, ldc, |i, j| alpha * (0..k).map(|l| opa(i, l) * opb(l, j)).sum::<f64>() + beta * c0[i * n + j]);
                let (mi, ni, ki, la, lb, lc) = (m as c_int, n as c_int, k as c_int, lda as c_int, ldb as c_int, ldc as c_int);
                unsafe { dgemm_(&ch(ta), &ch(tb), &mi, &ni, &ki, &alpha, a.as_ptr(), &la, b.as_ptr(), &lb, &beta, c.as_mut_ptr(), &lc) };
                for j in 0..n {
                    for i in 0..m {
                        assert!((at(&c, ldc, i, j) - at(&expect, ldc, i, j)).abs() < 1e-13);
                    }
                }
                padding_intact(&c, m, n, ldc);
            }
        }
    }
    // beta = 0 must overwrite NaN in C.
    let a = [1.0, 2.0];
    let b = [3.0];
    let mut c = [f64::NAN, f64::NAN];
    let (m, n, k, z, one) = (2, 1, 1, 0.0, 1.0);
    unsafe { dgemm_(&ch(b'N'), &ch(b'N'), &m, &n, &k, &one, a.as_ptr(), &m, b.as_ptr(), &k, &z, c.as_mut_ptr(), &m) };
    assert_eq!(c, [3.0, 6.0]);
}

#[test]
fn dsyrk_and_dsyr2k_touch_only_their_triangle() {
    let mut r = Lcg(2);
    for (n, k) in [(4usize, 3usize), (20, 18)] {
        for uplo in [b'U', b'L'] {
            for trans in [b'N', b'T'] {
                let (ar, ac) = if trans == b'N' { (n, k) } else { (k, n) };
                let lda = ar + 1;
                let ldc = n + 2;
                let a0: Vec<f64> = (0..ar * ac).map(|_| r.next()).collect();
                let b0: Vec<f64> = (0..ar * ac).map(|_| r.next()).collect();
                let a = store(ar, ac, lda, |i, j| a0[i * ac + j]);
                let b = store(ar, ac, lda, |i, j| b0[i * ac + j]);
                let c0 = store(n, n, ldc, |i, j| (i * 10 + j) as f64);
                let op = |m: &Vec<f64>, i: usize, l: usize| if trans == b'N' { at(m, lda, i, l) } else { at(m, lda, l, i) };
                let (alpha, beta) = (0.7, 2.0);
                let (ni, ki, la, lc) = (n as c_int, k as c_int, lda as c_int, ldc as c_int);
                let mut c = c0.clone();
                unsafe { dsyrk_(&ch(uplo), &ch(trans), &ni, &ki, &alpha, a.as_ptr(), &la, &beta, c.as_mut_ptr(), &lc) };
                let mut c2 = c0.clone();
                unsafe { dsyr2k_(&ch(uplo), &ch(trans), &ni, &ki, &alpha, a.as_ptr(), &la, b.as_ptr(), &la, &beta, c2.as_mut_ptr(), &lc) };
                for j in 0..n {
                    for i in 0..n {
                        let inside = if uplo == b'L' { i >= j } else { i <= j };
                        let s1: f64 = (0..k).map(|l| op(&a, i, l) * op(&a, j, l)).sum();
                        let s2: f64 = (0..k).map(|l| op(&a, i, l) * op(&b, j, l) + op(&b, i, l) * op(&a, j, l)).sum();
                        let old = at(&c0, ldc, i, j);
                        let (e1, e2) = if inside { (alpha * s1 + beta * old, alpha * s2 + beta * old) } else { (old, old) };
                        assert!((at(&c, ldc, i, j) - e1).abs() < 1e-12, "syrk {uplo} {trans} ({i},{j})");
                        assert!((at(&c2, ldc, i, j) - e2).abs() < 1e-12, "syr2k {uplo} {trans} ({i},{j})");
                    }
                }
                padding_intact(&c, n, n, ldc);
            }
        }
    }
}

fn spd(n: usize, r: &mut Lcg) -> Vec<f64> {
    let g: Vec<f64> = (0..n * n).map(|_| r.next()).collect();
    let mut a = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            a[i * n + j] = (0..n).map(|l| g[i * n + l] * g[j * n + l]).sum::<f64>() + if i == j { n as f64 } else { 0.0 };
        }
    }
    a
}

#[test]
fn dpotrf_dpotrs_solve_and_report_indefinite_minors() {
    let mut r = Lcg(3);
    let n = 5usize;
    let a0 = spd(n, &mut r);
    for uplo in [b'L', b'U'] {
        let lda = n + 2;
        let mut a = store(n, n, lda, |i, j| a0[i * n + j]);
        let (ni, la, mut info) = (n as c_int, lda as c_int, -7 as c_int);
        unsafe { dpotrf_(&ch(uplo), &ni, a.as_mut_ptr(), &la, &mut info) };
        assert_eq!(info, 0);
        // Reconstruct A from the factor.
        let l = |i: usize, j: usize| {
            if uplo == b'L' {
                if i >= j { at(&a, lda, i, j) } else { 0.0 }
            } else if i >= j {
                at(&a, lda, j, i)
            } else {
                0.0
            }
        };
        for i in 0..n {
            for j in 0..n {
                let s: f64 = (0..n).map(|k| l(i, k) * l(j, k)).sum();
                assert!((s - a0[i * n + j]).abs() < 1e-12);
            }
        }
        let nrhs = 2usize;
        let ldb = n + 1;
        let x0: Vec<f64> = (0..n * nrhs).map(|_| r.next()).collect();
        let mut b = store(n, nrhs, ldb, |i, c| (0..n).map(|k| a0[i * n + k] * x0[k * nrhs + c]).sum());
        let (nr, lb) = (nrhs as c_int, ldb as c_int);
        unsafe { dpotrs_(&ch(uplo), &ni, &nr, a.as_ptr(), &la, b.as_mut_ptr(), &lb, &mut info) };
        assert_eq!(info, 0);
        for i in 0..n {
            for c in 0..nrhs {
                assert!((at(&b, ldb, i, c) - x0[i * nrhs + c]).abs() < 1e-11);
            }
        }
        padding_intact(&b, n, nrhs, ldb);
    }
    // An indefinite matrix: leading minor of order 2 fails.
    let mut a = [1.0, 2.0, 2.0, 1.0];
    let (n2, mut info) = (2 as c_int, 0 as c_int);
    unsafe { dpotrf_(&ch(b'L'), &n2, a.as_mut_ptr(), &n2, &mut info) };
    assert_eq!(info, 2);
}

/// The output buffers of a `dsyevr_` call on an n × n matrix (Z with leading dimension n + 2).
struct Eigen {
    w: Vec<f64>,
    z: Vec<f64>,
    isuppz: Vec<c_int>,
    work: Vec<f64>,
    iwork: Vec<c_int>,
}

impl Eigen {
    fn new(n: usize) -> Self {
        Eigen { w: vec![0.0; n], z: vec![0.0; (n + 2) * n], isuppz: vec![0; 2 * n], work: vec![0.0; 1], iwork: vec![0; 1] }
    }
    /// One call with RANGE = 'A' and the default tolerance; workspace sizes −1 ask for them.
    /// Returns (M, INFO).
    fn call(&mut self, jobz: u8, uplo: u8, a: &mut [f64], lda: usize, lwork: c_int, liwork: c_int) -> (c_int, c_int) {
        let n = self.w.len();
        let (ni, la, ldz) = (n as c_int, lda as c_int, (n + 2) as c_int);
        let (vl, vu, il, iu, tol) = (0.0, 0.0, 0 as c_int, 0 as c_int, -1.0);
        let (mut m, mut info) = (0 as c_int, 0 as c_int);
        unsafe {
            dsyevr_(
                &ch(jobz),
                &ch(b'A'),
                &ch(uplo),
                &ni,
                a.as_mut_ptr(),
                &la,
                &vl,
                &vu,
                &il,
                &iu,
                &tol,
                &mut m,
                self.w.as_mut_ptr(),
                self.z.as_mut_ptr(),
                &ldz,
                self.isuppz.as_mut_ptr(),
                self.work.as_mut_ptr(),
                &lwork,
                self.iwork.as_mut_ptr(),
                &liwork,
                &mut info,
            )
        };
        (m, info)
    }
}

#[test]
fn dsyevr_eigenpairs_from_either_triangle_with_workspace_query() {
    let mut r = Lcg(4);
    // Jacobi on the stack (n ≤ 16) and faer's solver (above).
    for n in [6usize, 20] {
        let sym = spd(n, &mut r);
        let sym: Vec<f64> = sym.iter().enumerate().map(|(i, v)| v - if i % (n + 1) == 0 { 6.0 } else { 0.0 }).collect();
        for uplo in [b'U', b'L'] {
            let lda = n + 1;
            // Only the chosen triangle is meaningful; poison the other one.
            let mut a = store(n, n, lda, |i, j| if (uplo == b'L' && i >= j) || (uplo == b'U' && i <= j) { sym[i * n + j] } else { 1e9 });
            let mut e = Eigen::new(n);
            let (_, info) = e.call(b'V', uplo, &mut a, lda, -1, -1);
            assert_eq!(info, 0);
            assert!(e.work[0] >= 1.0 && e.iwork[0] >= 1);
            let (lw, liw) = (e.work[0] as c_int, e.iwork[0]);
            let (m, info) = e.call(b'V', uplo, &mut a, lda, lw, liw);
            assert_eq!((info, m), (0, n as c_int));
            let w = &e.w;
            for i in 1..n {
                assert!(w[i] >= w[i - 1]);
            }
            let ldz = n + 2;
            for c in 0..n {
                for i in 0..n {
                    let av: f64 = (0..n).map(|k| sym[i * n + k] * at(&e.z, ldz, k, c)).sum();
                    assert!((av - w[c] * at(&e.z, ldz, i, c)).abs() < 1e-10, "A v = λ v");
                }
            }
            // Values only.
            let mut a = store(n, n, lda, |i, j| sym[i * n + j]);
            let mut values = Eigen::new(n);
            values.call(b'N', uplo, &mut a, lda, lw, liw);
            for i in 0..n {
                assert!((w[i] - values.w[i]).abs() < 1e-10);
            }
            // Trace = sum of eigenvalues (an independent check).
            let tr: f64 = (0..n).map(|i| sym[i * n + i]).sum();
            assert!((tr - w.iter().sum::<f64>()).abs() < 1e-10);
        }
    }
}

#[test]
fn dgesdd_and_dgesvd_thin_and_full() {
    let mut r = Lcg(5);
    for (m, n) in [(5usize, 3usize), (3, 5), (20, 18), (18, 20)] {
        let a0: Vec<f64> = (0..m * n).map(|_| r.next()).collect();
        let k = m.min(n);
        for (which, job) in [(0, b'S'), (1, b'S'), (1, b'A'), (0, b'A')] {
            let lda = m + 1;
            let mut a = store(m, n, lda, |i, j| a0[i * n + j]);
            let ucols = if job == b'A' { m } else { k };
            let vrows = if job == b'A' { n } else { k };
            let (ldu, ldvt) = (m + 2, vrows + 1);
            let mut s = vec![0.0; k];
            let mut u = vec![0.0; ldu * ucols];
            let mut vt = vec![0.0; ldvt * n];
            let mut work = vec![0.0; 1];
            let mut iwork = vec![0 as c_int; 8 * k];
            let mut info = 0 as c_int;
            let (mi, ni, la, lu, lv) = (m as c_int, n as c_int, lda as c_int, ldu as c_int, ldvt as c_int);
            for lw in [-1 as c_int, 1] {
                unsafe {
                    if which == 0 {
                        dgesdd_(
                            &ch(job),
                            &mi,
                            &ni,
                            a.as_mut_ptr(),
                            &la,
                            s.as_mut_ptr(),
                            u.as_mut_ptr(),
                            &lu,
                            vt.as_mut_ptr(),
                            &lv,
                            work.as_mut_ptr(),
                            &lw,
                            iwork.as_mut_ptr(),
                            &mut info,
                        )
                    } else {
                        dgesvd_(
                            &ch(job),
                            &ch(job),
                            &mi,
                            &ni,
                            a.as_mut_ptr(),
                            &la,
                            s.as_mut_ptr(),
                            u.as_mut_ptr(),
                            &lu,
                            vt.as_mut_ptr(),
                            &lv,
                            work.as_mut_ptr(),
                            &lw,
                            &mut info,
                        )
                    }
                };
                assert_eq!(info, 0);
            }
            for i in 1..k {
                assert!(s[i] <= s[i - 1] && s[i] >= 0.0);
            }
            for i in 0..m {
                for j in 0..n {
                    let rec: f64 = (0..k).map(|l| at(&u, ldu, i, l) * s[l] * at(&vt, ldvt, l, j)).sum();
                    assert!((rec - a0[i * n + j]).abs() < 1e-12, "U S Vᵀ = A");
                }
            }
            // Orthonormal columns of U.
            for p in 0..ucols {
                for q in 0..ucols {
                    let d: f64 = (0..m).map(|i| at(&u, ldu, i, p) * at(&u, ldu, i, q)).sum();
                    assert!((d - if p == q { 1.0 } else { 0.0 }).abs() < 1e-12);
                }
            }
            // ‖A‖_F² = Σ σ².
            let f2: f64 = a0.iter().map(|x| x * x).sum();
            assert!((f2 - s.iter().map(|x| x * x).sum::<f64>()).abs() < 1e-12);
        }
    }
}

/// A matrix Clarabel's PSD cone met on the wing's L2-gain LMIs, on which faer 0.24's SVD reports
/// no convergence: the exported SVD must still factor it (regression of "SVD error: SVD(1)").
#[test]
fn dgesvd_factors_the_matrix_faers_svd_gives_up_on() {
    let d = 7.627158625771573;
    let last = [0.46492449584507584, 1.7571540276365962, 1.8596979833803033, 7.028616110546385, 1.418971631363012];
    let a0: Vec<f64> = (0..25)
        .map(|e| {
            if e / 5 == 4 {
                last[e % 5]
            } else if e / 5 == e % 5 {
                d
            } else {
                0.0
            }
        })
        .collect();
    for job in [b'A', b'S', b'N'] {
        let mut a = store(5, 5, 5, |i, j| a0[i * 5 + j]);
        let (mut s, mut u, mut vt, mut work, mut info) = (vec![0.0; 5], vec![0.0; 25], vec![0.0; 25], vec![0.0; 1], 0 as c_int);
        unsafe {
            dgesvd_(
                &ch(job),
                &ch(job),
                &5,
                &5,
                a.as_mut_ptr(),
                &5,
                s.as_mut_ptr(),
                u.as_mut_ptr(),
                &5,
                vt.as_mut_ptr(),
                &5,
                work.as_mut_ptr(),
                &1,
                &mut info,
            )
        };
        assert_eq!(info, 0, "job {}", job as char);
        let f2: f64 = a0.iter().map(|x| x * x).sum();
        assert!((f2 - s.iter().map(|x| x * x).sum::<f64>()).abs() < 1e-12 * f2);
        if job != b'N' {
            for i in 0..5 {
                for j in 0..5 {
                    let rec: f64 = (0..5).map(|l| at(&u, 5, i, l) * s[l] * at(&vt, 5, l, j)).sum();
                    assert!((rec - a0[i * 5 + j]).abs() < 1e-12 * d, "U S Vᵀ = A at ({i},{j})");
                }
            }
        }
    }
}
