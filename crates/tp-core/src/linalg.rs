//! Small dense helpers on top of faer shared by the transformation and the hulls.

use crate::error::{CoreError, Result};
use faer::linalg::matmul::matmul;
use faer::prelude::Reborrow;
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// C = A·B (sequential; our matrices are small and rayon parallelises one level up).
pub(crate) fn mul(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut c = Mat::zeros(a.nrows(), b.ncols());
    matmul(c.as_mut(), Accum::Replace, a, b, 1.0, Par::Seq);
    c
}

/// C += alpha·A·B.
pub(crate) fn mul_add(c: MatMut<'_, f64>, a: MatRef<'_, f64>, b: MatRef<'_, f64>, alpha: f64) {
    matmul(c, Accum::Add, a, b, alpha, Par::Seq);
}

/// Thin SVD with the error mapped to ours.
pub(crate) fn thin_svd(a: MatRef<'_, f64>, what: &'static str) -> Result<faer::linalg::solvers::Svd<f64>> {
    a.thin_svd().map_err(|_| CoreError::NoConvergence { what })
}

/// Fixes the sign of every column of `u` so that its entry of largest magnitude is positive; on
/// near-ties (within 1e-9 relative) the first such entry decides. Returns the signs applied, so
/// the caller can flip the matching rows/columns elsewhere. This is the determinism convention of
/// the whole crate (same input → same vertices).
pub(crate) fn fix_signs(mut u: MatMut<'_, f64>) -> Vec<f64> {
    let mut signs = Vec::with_capacity(u.ncols());
    for j in 0..u.ncols() {
        let col = u.rb().col(j);
        let max = (0..col.nrows()).map(|i| col[i].abs()).fold(0.0, f64::max);
        let pick = (0..col.nrows()).find(|&i| col[i].abs() >= max * (1.0 - 1e-9)).unwrap_or(0);
        let s = if col.nrows() > 0 && col[pick] < 0.0 { -1.0 } else { 1.0 };
        if s < 0.0 {
            for i in 0..u.nrows() {
                u[(i, j)] = -u[(i, j)];
            }
        }
        signs.push(s);
    }
    signs
}

/// Moore–Penrose pseudo-inverse with singular values below `rtol`·σ₁ treated as zero; also
/// returns the numerical rank.
pub(crate) fn pinv(a: MatRef<'_, f64>, rtol: f64) -> Result<(Mat<f64>, usize)> {
    let svd = thin_svd(a, "SVD for the pseudo-inverse")?;
    let s = svd.S().column_vector();
    let k = s.nrows();
    let smax = if k > 0 { s[0] } else { 0.0 };
    let rank = (0..k).filter(|&i| s[i] > rtol * smax && s[i] > 0.0).count();
    let (u, v) = (svd.U(), svd.V());
    let p = Mat::from_fn(a.ncols(), a.nrows(), |i, j| (0..rank).map(|l| v[(i, l)] * u[(j, l)] / s[l]).sum());
    Ok((p, rank))
}

/// View of a row-major slice as an `r × c` matrix.
pub(crate) fn rowmajor(data: &[f64], r: usize, c: usize) -> MatRef<'_, f64> {
    MatRef::from_row_major_slice(data, r, c)
}
