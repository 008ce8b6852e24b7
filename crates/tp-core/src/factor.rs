//! A streaming, backward-stable thin factor of the column space of a wide matrix.
//!
//! The mode-n unfolding F₍ₙ₎ of a sampled qLPV model has M_n rows and up to ∏_{k≠n} M_k · rows · cols
//! columns (2·10⁷ for the wing's 102⁴ grid). [`ThinFactor`] receives those columns block by block and
//! keeps only `Q` (M × k, orthonormal) and a small `T` (k × k) with Q·T·Tᵀ·Qᵀ = F·Fᵀ, so that the
//! singular values and left singular vectors of F come out of an SVD of `T`. Unlike the Gram-matrix
//! route (eigenvalues of F·Fᵀ), nothing is squared: singular values down to the round-off floor keep
//! their relative accuracy.
//!
//! Each block C is split into its component Q·Y in the current basis (classical Gram–Schmidt
//! applied twice, which is numerically orthogonal) and a residual E. When ‖E‖_F exceeds
//! `drop`·‖C‖_F, E's dominant directions extend the basis; otherwise E is dropped and its energy
//! is recorded. The total dropped part is bounded by `drop`·√M·‖F‖_F. `T` is kept triangular by a
//! QR of [Tᵀ; Yᵀ] (a TSQR step), so its cost per block is O(c·k²) plus O(M·c·k) for the projection.

use crate::error::Result;
use crate::linalg::{mul, mul_add, sum_squares, thin_svd};
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{Mat, MatMut, MatRef};

#[derive(Clone, Debug)]
pub(crate) struct ThinFactor {
    m: usize,
    q: Mat<f64>,
    t: Mat<f64>,
    drop: f64,
    /// Sum of ‖E‖² of dropped residuals.
    pub dropped_sq: f64,
    /// The residual's buffer, kept between pushes (no allocation per block).
    work: Mat<f64>,
}

impl ThinFactor {
    pub fn new(m: usize, drop: f64) -> Self {
        ThinFactor { m, q: Mat::zeros(m, 0), t: Mat::zeros(0, 0), drop, dropped_sq: 0.0, work: Mat::zeros(0, 0) }
    }

    /// Adds the columns of `c` (M × any).
    pub fn push(&mut self, c: MatRef<'_, f64>) -> Result<()> {
        debug_assert_eq!(c.nrows(), self.m);
        if c.ncols() == 0 {
            return Ok(());
        }
        let mut e = std::mem::replace(&mut self.work, Mat::zeros(0, 0));
        if e.nrows() != self.m || e.ncols() != c.ncols() {
            e = Mat::zeros(self.m, c.ncols());
        }
        e.copy_from(c);
        let r = self.push_owned(e.as_mut(), None);
        self.work = e;
        r.map(drop)
    }

    /// [`ThinFactor::push`] of a row-major M × (len/M) block held in `rows`, which becomes the
    /// residual's buffer (its contents are destroyed; no copy of the block).
    /// `c_sq` is ‖C‖²_F, known to the caller.
    pub fn push_rows(&mut self, rows: &mut [f64], c_sq: f64) -> Result<()> {
        let cols = rows.len() / self.m;
        if cols == 0 {
            return Ok(());
        }
        self.push_owned(MatMut::from_row_major_slice_mut(rows, self.m, cols), Some(c_sq)).map(drop)
    }

    /// [`ThinFactor::push_rows`] that also returns the block's coordinates Y in the basis as it
    /// is after the push (k × len/M, k the basis's columns now): C = Q·Y + E with the dropped
    /// residual ‖E‖_F ≤ `drop`·‖C‖_F. The basis only grows (new columns are appended), so Y stays
    /// valid in every later basis, padded with zeros.
    pub fn push_rows_coords(&mut self, rows: &mut [f64], c_sq: f64) -> Result<Mat<f64>> {
        let cols = rows.len() / self.m;
        if cols == 0 {
            return Ok(Mat::zeros(self.q.ncols(), 0));
        }
        self.push_owned(MatMut::from_row_major_slice_mut(rows, self.m, cols), Some(c_sq))
    }

    /// The orthonormal basis Q (M × k) of what was pushed so far.
    pub fn basis(&self) -> faer::MatRef<'_, f64> {
        self.q.as_ref()
    }

    /// The push with E = the block, overwritten by the residual; returns the block's
    /// coordinates in the updated basis.
    fn push_owned(&mut self, mut e: MatMut<'_, f64>, c_sq: Option<f64>) -> Result<Mat<f64>> {
        let ncols = e.ncols();
        let c_sq = c_sq.unwrap_or_else(|| sum_squares(e.rb()));
        let norm_c = c_sq.sqrt();
        if norm_c == 0.0 {
            return Ok(Mat::zeros(self.q.ncols(), ncols));
        }
        let k = self.q.ncols();
        // Y = Qᵀ C, E = C − Q Y, twice.
        let mut y = Mat::zeros(k, ncols);
        let thresh = self.drop * norm_c;
        // ‖E‖², computed once per state of E (it is read by the drop test and the bookkeeping).
        let mut e_sq = None;
        if k > 0 {
            for pass in 0..2 {
                let dy = mul(self.q.transpose(), e.rb());
                mul_add(e.rb_mut(), self.q.as_ref(), dy.as_ref(), -1.0);
                y += &dy;
                let sq = sum_squares(e.rb());
                e_sq = Some(sq);
                // A residual already below the drop threshold is dropped: the second pass would
                // only refine Y by less than that residual, and no direction is added.
                if pass == 0 && sq.sqrt() <= thresh {
                    break;
                }
            }
        }
        let norm_e = e_sq.unwrap_or_else(|| sum_squares(e.rb())).sqrt();
        let mut new_dirs = Mat::<f64>::zeros(self.m, 0);
        if norm_e > thresh && k < self.m {
            let svd = thin_svd(e.rb(), "SVD of a streaming residual")?;
            let s = svd.S().column_vector();
            let keep = (0..s.nrows()).filter(|&i| s[i] > thresh).count().min(self.m - k);
            if keep > 0 {
                let mut p = svd.U().subcols(0, keep).to_owned();
                // Re-orthogonalise against Q and normalise (QR), then take E's coordinates.
                if k > 0 {
                    let d = mul(self.q.transpose(), p.as_ref());
                    mul_add(p.as_mut(), self.q.as_ref(), d.as_ref(), -1.0);
                }
                let p = p.qr().compute_thin_Q();
                let z = mul(p.transpose(), e.rb());
                mul_add(e.rb_mut(), p.as_ref(), z.as_ref(), -1.0);
                e_sq = None;
                let mut y2 = Mat::zeros(k + keep, ncols);
                y2.as_mut().subrows_mut(0, k).copy_from(&y);
                y2.as_mut().subrows_mut(k, keep).copy_from(&z);
                y = y2;
                new_dirs = p;
            }
        }
        self.dropped_sq += match e_sq {
            Some(sq) => sq,
            None => sum_squares(e.rb()),
        };
        let kk = k + new_dirs.ncols();
        if new_dirs.ncols() > 0 {
            let mut q2 = Mat::zeros(self.m, kk);
            q2.as_mut().subcols_mut(0, k).copy_from(&self.q);
            q2.as_mut().subcols_mut(k, kk - k).copy_from(&new_dirs);
            self.q = q2;
        }
        // TSQR: stack [Tᵀ (padded to kk columns); Yᵀ] and keep R.
        let mut s = Mat::zeros(k + ncols, kk);
        s.as_mut().submatrix_mut(0, 0, k, k).copy_from(self.t.transpose());
        s.as_mut().submatrix_mut(k, 0, ncols, kk).copy_from(y.transpose());
        let qr = s.qr();
        let r = qr.thin_R();
        // thin_R is min(rows, kk) × kk; pad to kk × kk when fewer rows than columns.
        let mut t = Mat::zeros(kk, kk);
        t.as_mut().subcols_mut(0, r.nrows()).copy_from(r.transpose());
        self.t = t;
        Ok(y)
    }

    /// Adds another factor's column space (used to reduce per-thread factors).
    pub fn merge(&mut self, other: ThinFactor) -> Result<()> {
        self.dropped_sq += other.dropped_sq;
        if other.q.ncols() > 0 {
            let l = mul(other.q.as_ref(), other.t.as_ref());
            self.push(l.as_ref())?;
        }
        Ok(())
    }

    /// Singular values (descending) and left singular vectors (M × k) of everything pushed.
    pub fn finish(self) -> Result<(Vec<f64>, Mat<f64>)> {
        let k = self.q.ncols();
        if k == 0 {
            return Ok((Vec::new(), Mat::zeros(self.m, 0)));
        }
        let svd = thin_svd(self.t.as_ref(), "SVD of the streaming factor")?;
        let s = svd.S().column_vector();
        let sigma = (0..k).map(|i| s[i]).collect();
        let u = mul(self.q.as_ref(), svd.U());
        Ok((sigma, u))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    #[test]
    fn matches_dense_svd_with_tiny_singular_values() {
        // A 12 × 300 matrix with singular values spanning 1 … 1e-9, fed in uneven blocks.
        let mut rng = SplitMix64::new(7);
        let m = 12;
        let n = 300;
        let sv: Vec<f64> = (0..6).map(|i| 10f64.powi(-i * 9 / 5)).collect();
        let qa = Mat::from_fn(m, 6, |_, _| rng.normal()).qr().compute_thin_Q();
        let qb = Mat::from_fn(n, 6, |_, _| rng.normal()).qr().compute_thin_Q();
        let a = Mat::from_fn(m, n, |i, j| (0..6).map(|l| qa[(i, l)] * sv[l] * qb[(j, l)]).sum::<f64>());
        let mut f = ThinFactor::new(m, 1e-15);
        let mut j = 0;
        for w in [1usize, 7, 50, 2, 140, 100] {
            f.push(a.as_ref().subcols(j, w)).unwrap();
            j += w;
        }
        assert_eq!(j, n);
        let (s, u) = f.finish().unwrap();
        let dense = a.thin_svd().unwrap();
        for l in 0..6 {
            let rel = (s[l] - dense.S().column_vector()[l]).abs() / sv[l];
            assert!(rel < 1e-6, "σ{l}: {} vs {} (rel {rel:e})", s[l], dense.S().column_vector()[l]);
            let dot: f64 = (0..m).map(|i| u[(i, l)] * dense.U()[(i, l)]).sum();
            if l < 4 {
                assert!((dot.abs() - 1.0).abs() < 1e-8, "subspace {l}: {dot}");
            }
        }
    }
}
