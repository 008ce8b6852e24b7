//! The affine frame of a weighting matrix and the closed-form hulls (TP Tool's SN, NN, SNNN;
//! box; prescribed vertices).

use crate::error::{CoreError, Result};
use crate::linalg::{fix_signs, mul, pinv, thin_svd};
use faer::linalg::solvers::DenseSolveCore;
use faer::{Mat, MatRef};

/// The rows of U in their affine hull: U − 1μ = Q S Zᵀ restricted to the d significant directions.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Orthonormal coordinates of the samples (M × d), 1 ⟂ span Q, signs fixed.
    pub q: Mat<f64>,
    /// Singular values of the kept directions.
    pub s: Vec<f64>,
    /// Mean row μ (1 × r).
    pub mu: Vec<f64>,
    /// Right singular vectors of the kept directions (r × d): U ≈ 1μ + Q·diag(s)·Zᵀ.
    pub z: Mat<f64>,
    /// Largest distance of a sample from the centroid in these coordinates, max ‖qₖ‖.
    pub radius: f64,
}

impl Frame {
    /// The frame of `u`, keeping directions with σᵢ > `affine_tol`·‖U‖_F.
    pub fn new(u: MatRef<'_, f64>, affine_tol: f64) -> Result<Self> {
        let (m, r) = (u.nrows(), u.ncols());
        let mu: Vec<f64> = (0..r).map(|j| (0..m).map(|i| u[(i, j)]).sum::<f64>() / m as f64).collect();
        let c = Mat::from_fn(m, r, |i, j| u[(i, j)] - mu[j]);
        let svd = thin_svd(c.as_ref(), "SVD of the centred weighting matrix")?;
        let sv = svd.S().column_vector();
        // Relative to ‖U‖_F, not to σ₁ of the centred matrix: a constant weighting function centres
        // to round-off, which must not count as a direction.
        let scale = u.norm_l2();
        let d = (0..sv.nrows()).filter(|&i| sv[i] > affine_tol * scale).count();
        let mut q = svd.U().subcols(0, d).to_owned();
        let signs = fix_signs(q.as_mut());
        let z = Mat::from_fn(r, d, |i, j| signs[j] * svd.V()[(i, j)]);
        let radius = (0..m).map(|k| (0..d).map(|j| q[(k, j)] * q[(k, j)]).sum::<f64>().sqrt()).fold(0.0, f64::max);
        Ok(Frame { q, s: (0..d).map(|i| sv[i]).collect(), mu, z, radius })
    }
    /// Affine dimension d.
    pub fn dim(&self) -> usize {
        self.q.ncols()
    }
    /// Number of samples M.
    pub fn len(&self) -> usize {
        self.q.nrows()
    }
    /// Never true.
    pub fn is_empty(&self) -> bool {
        self.q.nrows() == 0
    }

    /// TP Tool's SNNN on the reduced frame: [Q, 1 − Q·1] then the uniform shrink
    /// c·w + (1 − c)/n with the largest |c| that keeps every entry ≥ 0.
    pub fn snnn(&self) -> Mat<f64> {
        let (m, d) = (self.len(), self.dim());
        if d == 0 {
            return Mat::from_fn(m, 1, |_, _| 1.0);
        }
        let n = d + 1;
        let usn = Mat::from_fn(m, n, |i, j| if j < d { self.q[(i, j)] } else { 1.0 - (0..d).map(|l| self.q[(i, l)]).sum::<f64>() });
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for j in 0..n {
            for i in 0..m {
                lo = lo.min(usn[(i, j)]);
                hi = hi.max(usn[(i, j)]);
            }
        }
        let nf = n as f64;
        let umin = lo.min(0.0);
        let umax = hi.max(2.0 / nf);
        let c1 = 1.0 / (1.0 - nf * umin);
        let c2 = 1.0 / (1.0 - nf * umax);
        let c = if c1 < -c2 { c2 } else { c1 };
        Mat::from_fn(m, n, |i, j| (c * usn[(i, j)] + (1.0 - c) / nf).max(0.0))
    }

    /// The U coordinates (k × r) of points given in frame coordinates (k × d).
    pub fn to_u(&self, v: &Mat<f64>) -> Mat<f64> {
        let r = self.mu.len();
        let d = self.dim();
        Mat::from_fn(v.nrows(), r, |i, j| self.mu[j] + (0..d).map(|l| v[(i, l)] * self.s[l] * self.z[(j, l)]).sum::<f64>())
    }

    /// The corners of the bounding box (2^d × d), in the column order of [`Frame::boxed`].
    pub fn box_corners(&self) -> Mat<f64> {
        let (m, d) = (self.len(), self.dim());
        Mat::from_fn(1 << d, d, |corner, j| {
            let (a, b) = (0..m).map(|i| self.q[(i, j)]).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
            if corner >> j & 1 == 1 { b } else { a }
        })
    }

    /// 2^d vertices: the bounding box of the samples in the principal frame, multilinear weights.
    pub fn boxed(&self) -> Mat<f64> {
        let (m, d) = (self.len(), self.dim());
        let bounds: Vec<(f64, f64)> = (0..d)
            .map(|j| (0..m).map(|i| self.q[(i, j)]).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x))))
            .collect();
        Mat::from_fn(m, 1 << d, |i, corner| {
            (0..d)
                .map(|j| {
                    let (a, b) = bounds[j];
                    let t = ((self.q[(i, j)] - a) / (b - a)).clamp(0.0, 1.0);
                    if corner >> j & 1 == 1 { t } else { 1.0 - t }
                })
                .product()
        })
    }

    /// Barycentric coordinates with respect to the simplex whose vertices are the samples `rows`.
    pub fn prescribed(&self, rows: &[usize], nn_tol: f64) -> Result<Mat<f64>> {
        let (m, d) = (self.len(), self.dim());
        let err = |reason: String| CoreError::NotConvexifiable { kind: super::HullKind::Prescribed(rows.to_vec()), reason };
        if rows.len() != d + 1 {
            return Err(err(format!("the sample set has affine dimension {d}: give exactly {} rows, got {}", d + 1, rows.len())));
        }
        if let Some(&r) = rows.iter().find(|&&r| r >= m) {
            return Err(err(format!("row {r} is out of range (M = {m})")));
        }
        let w = self.barycentric(rows).ok_or_else(|| err("the chosen samples are affinely dependent".into()))?;
        let min = (0..w.ncols()).flat_map(|j| (0..m).map(move |i| (i, j))).map(|(i, j)| w[(i, j)]).fold(f64::INFINITY, f64::min);
        if min < -nn_tol {
            return Err(err(format!("the chosen samples do not enclose all samples (most negative weight {min:.3e})")));
        }
        Ok(w)
    }

    /// W = [Q 1]·[V 1]⁻¹ for vertices V = rows of Q, or `None` when they are affinely dependent.
    pub(crate) fn barycentric(&self, rows: &[usize]) -> Option<Mat<f64>> {
        let (m, d) = (self.len(), self.dim());
        let v = Mat::from_fn(d + 1, d + 1, |i, j| if j < d { self.q[(rows[i], j)] } else { 1.0 });
        let sv = v.singular_values().ok()?;
        if sv[d] <= DEGENERATE_SIMPLEX_RTOL * sv[0] {
            return None;
        }
        let vinv = v.partial_piv_lu().inverse();
        let qa = Mat::from_fn(m, d + 1, |i, j| if j < d { self.q[(i, j)] } else { 1.0 });
        Some(mul(qa.as_ref(), vinv.as_ref()))
    }
}

/// Singular values below this fraction of σ₁ are treated as zero in the pseudo-inverses of the
/// frame (round-off level for the well-conditioned orthonormal weighting matrices of a HOSVD).
const PINV_RTOL: f64 = 1e-12;
/// 1 ∈ span U when the least-squares fit U·c of the all-ones vector misses it by at most this
/// (absolute, on weights of order one): far above round-off, far below any real miss.
const ONES_IN_SPAN_TOL: f64 = 1e-9;
/// TP Tool's SN step treats a column sum below this as zero and mixes in a neighbouring column
/// (its `sn_lpv` constant, kept for fidelity with TP Tool's vertices).
const TPTOOL_SN_ZERO_SUM: f64 = 1e-5;
/// A simplex of prescribed sample vertices is degenerate when σ_min/σ_max of its barycentric
/// matrix is below this.
const DEGENERATE_SIMPLEX_RTOL: f64 = 1e-12;

/// c with U·c = 1 when the all-ones vector is in span U (for an orthonormal U, c = Uᵀ1: TP Tool's
/// column sums).
fn ones_coefficients(u: MatRef<'_, f64>) -> Option<Vec<f64>> {
    let m = u.nrows();
    let ones = Mat::from_fn(m, 1, |_, _| 1.0);
    let (p, _) = pinv(u, PINV_RTOL).ok()?;
    let c = mul(p.as_ref(), ones.as_ref());
    let res = mul(u, c.as_ref());
    let ok = (0..m).map(|i| (res[(i, 0)] - 1.0).abs()).fold(0.0, f64::max) <= ONES_IN_SPAN_TOL;
    ok.then(|| (0..u.ncols()).map(|j| c[(j, 0)]).collect())
}

fn ones_in_span(u: MatRef<'_, f64>) -> bool {
    ones_coefficients(u).is_some()
}

/// TP Tool's SN step.
pub(crate) fn sn(u: MatRef<'_, f64>) -> Mat<f64> {
    let (m, r) = (u.nrows(), u.ncols());
    if let Some(s) = ones_coefficients(u) {
        let mut x = Mat::from_fn(r, r, |i, j| if i == j { s[i] } else { 0.0 });
        let tol = TPTOOL_SN_ZERO_SUM;
        if r > 1 {
            for i in 0..r {
                if s[i].abs() < tol {
                    x[(i, i)] += 1.0;
                    let k = if i == 0 { 1 } else { i - 1 };
                    x[(i, k)] -= 1.0;
                }
            }
        }
        mul(u, x.as_ref())
    } else {
        Mat::from_fn(m, r + 1, |i, j| if j < r { u[(i, j)] } else { 1.0 - (0..r).map(|l| u[(i, l)]).sum::<f64>() })
    }
}

/// Non-negative weights: [U − 1·min, 1] (or the SNNN weights of `frame` when 1 ∈ span U, where
/// that matrix would be rank deficient).
pub(crate) fn nn(u: MatRef<'_, f64>, frame: &Frame) -> Mat<f64> {
    let (m, r) = (u.nrows(), u.ncols());
    if ones_in_span(u) {
        return frame.snnn();
    }
    let mins: Vec<f64> = (0..r).map(|j| (0..m).map(|i| u[(i, j)]).fold(f64::INFINITY, f64::min)).collect();
    Mat::from_fn(m, r + 1, |i, j| if j < r { u[(i, j)] - mins[j] } else { 1.0 })
}
