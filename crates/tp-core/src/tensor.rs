//! Dense tensors stored in C order (last index fastest), with the matrix entries as the last,
//! fastest index: element (i₁, …, i_N, e) sits at ((i₁·s₂ + i₂)·s₃ + …)·E + e.

use crate::linalg::rowmajor;
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// Linear index of a multi-index in C order.
pub(crate) fn linear_index(idx: &[usize], shape: &[usize]) -> usize {
    idx.iter().zip(shape).fold(0, |acc, (&i, &s)| acc * s + i)
}

/// Multi-index of a linear index in C order (writes into `idx`).
pub(crate) fn multi_index(mut lin: usize, shape: &[usize], idx: &mut [usize]) {
    for k in (0..shape.len()).rev() {
        idx[k] = lin % shape[k];
        lin /= shape[k];
    }
}

/// The n-mode product along axis `pos`: out[a, :, b] = mat · in[a, :, b], where `shape` is the
/// full shape of `data` (including a trailing entry axis if any) and `mat` is r × shape[pos].
pub(crate) fn mode_product(data: &[f64], shape: &[usize], pos: usize, mat: MatRef<'_, f64>) -> Vec<f64> {
    let s = shape[pos];
    assert_eq!(mat.ncols(), s);
    let r = mat.nrows();
    let a: usize = shape[..pos].iter().product();
    let b: usize = shape[pos + 1..].iter().product();
    let mut out = vec![0.0; a * r * b];
    for ia in 0..a {
        let src = rowmajor(&data[ia * s * b..(ia + 1) * s * b], s, b);
        let dst = MatMut::from_row_major_slice_mut(&mut out[ia * r * b..(ia + 1) * r * b], r, b);
        matmul(dst, Accum::Replace, mat, src, 1.0, Par::Seq);
    }
    out
}

/// The mode-`pos` unfolding (see [`unfold`]) into `out` as a row-major shape[pos] × (rest) block (resized to fit): row i holds
/// the unfolding's row i, copied in runs of the trailing axes' length.
pub(crate) fn unfold_rows_into(data: &[f64], shape: &[usize], pos: usize, out: &mut Vec<f64>) {
    let s = shape[pos];
    let a: usize = shape[..pos].iter().product();
    let b: usize = shape[pos + 1..].iter().product();
    out.resize(data.len(), 0.0);
    if a == 1 {
        out.copy_from_slice(data);
        return;
    }
    for ia in 0..a {
        for i in 0..s {
            out[i * a * b + ia * b..i * a * b + (ia + 1) * b].copy_from_slice(&data[(ia * s + i) * b..(ia * s + i + 1) * b]);
        }
    }
}

/// The mode-`pos` unfolding: shape[pos] rows; columns run over (indices before pos) × (indices
/// after pos), the latter fastest. Any column order gives the same singular structure.
pub(crate) fn unfold(data: &[f64], shape: &[usize], pos: usize) -> Mat<f64> {
    let s = shape[pos];
    let a: usize = shape[..pos].iter().product();
    let b: usize = shape[pos + 1..].iter().product();
    Mat::from_fn(s, a * b, |i, col| {
        let (ia, ib) = (col / b, col % b);
        data[(ia * s + i) * b + ib]
    })
}
