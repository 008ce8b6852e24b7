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

/// Σ xᵢ² of a slice, with independent partial sums (so that it vectorises). No scaling against
/// overflow: the transformation's samples are at unit scale ([`crate::magnitude::SAFE_EXPONENT`]).
pub(crate) fn sum_squares_slice(v: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let chunks = v.chunks_exact(8);
    let tail: f64 = chunks.remainder().iter().map(|x| x * x).sum();
    for c in chunks {
        for i in 0..8 {
            acc[i] += c[i] * c[i];
        }
    }
    acc.iter().sum::<f64>() + tail
}

/// Σ aᵢⱼ² of a matrix (‖A‖²_F), column by column (see [`sum_squares_slice`]).
pub(crate) fn sum_squares(a: MatRef<'_, f64>) -> f64 {
    if a.col_stride() == 1 && a.row_stride() != 1 {
        // Row-major: row by row.
        return (0..a.nrows()).map(|i| a.row(i).try_as_row_major().map_or(0.0, |r| sum_squares_slice(r.as_slice()))).sum();
    }
    (0..a.ncols())
        .map(|j| {
            let col = a.col(j);
            match col.try_as_col_major() {
                Some(c) => sum_squares_slice(c.as_slice()),
                None => (0..col.nrows()).map(|i| col[i] * col[i]).sum(),
            }
        })
        .sum()
}

#[cfg(test)]
mod sum_squares_tests {
    use super::*;

    #[test]
    fn sum_squares_equals_the_plain_sum_in_every_layout() {
        let data: Vec<f64> = (0..7 * 13).map(|i| ((i as f64) * 0.37).sin() * 10f64.powi(i % 5 - 2)).collect();
        let plain: f64 = data.iter().map(|x| x * x).sum();
        let close = |a: f64| (a - plain).abs() <= 1e-14 * plain;
        assert!(close(sum_squares_slice(&data)));
        assert!(close(sum_squares(rowmajor(&data, 7, 13))));
        assert!(close(sum_squares(MatRef::from_column_major_slice(&data, 7, 13))));
        let m = Mat::from_fn(7, 13, |i, j| data[i * 13 + j]);
        assert!(close(sum_squares(m.as_ref())));
        // A strided view (every other column) and an empty one.
        let half: f64 = (0..7).flat_map(|i| (0..13).step_by(2).map(move |j| (i, j))).map(|(i, j)| data[i * 13 + j].powi(2)).sum();
        let strided = m.as_ref().subcols(0, 13);
        let every_other = Mat::from_fn(7, 7, |i, j| strided[(i, 2 * j)]);
        assert!((sum_squares(every_other.as_ref()) - half).abs() <= 1e-14 * half);
        assert_eq!(sum_squares(Mat::<f64>::zeros(0, 3).as_ref()), 0.0);
    }
}
