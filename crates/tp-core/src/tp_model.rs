//! The TP type polytopic model S(p) = 𝒮 ⊠ₙ wₙ(pₙ) (paper Definition 7, eq. 7): a core tensor of
//! vertex systems and one discretised weighting matrix per parameter.

use crate::error::{CoreError, Result};
use crate::grid::Grid;
use crate::hosvd::Hosvd;
use crate::model::QlpvModel;
use crate::tensor::multi_index;
use crate::tolerances::Tolerances;
use crate::weights::ExactWeights;
use faer::Mat;
use serde::{Deserialize, Serialize};

/// What to do with a parameter outside Ω.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum OutOfDomain {
    /// Return [`CoreError::OutOfDomain`]. (Default.)
    #[default]
    Error,
    /// Clamp each parameter to its interval (the weights saturate at the boundary).
    Clamp,
}

/// A TP model: core 𝒮 of shape (I₁, …, I_N, rows, cols) and weighting matrices Wₙ (Mₙ × Iₙ)
/// sampled on the grid.
#[derive(Clone, Debug)]
pub struct TpModel {
    pub(crate) grid: Grid,
    pub(crate) shape: (usize, usize),
    pub(crate) core: Vec<f64>,
    pub(crate) weights: Vec<Mat<f64>>,
    /// The tolerances of the transformation that made it (used by the exact weights of eq. 10).
    pub(crate) tolerances: Tolerances,
}

impl TpModel {
    /// Assembles a TP model from its parts.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when the weights do not match the grid or the core size;
    /// [`CoreError::NonFiniteInput`] for NaN/Inf.
    pub fn from_parts(grid: Grid, shape: (usize, usize), core: Vec<f64>, weights: Vec<Mat<f64>>) -> Result<Self> {
        if weights.len() != grid.dim() {
            return Err(CoreError::shape("weighting matrices (one per parameter)", grid.dim(), weights.len()));
        }
        for (n, w) in weights.iter().enumerate() {
            if w.nrows() != grid.axis(n).len() {
                return Err(CoreError::shape(format!("rows of weighting matrix {n}"), grid.axis(n).len(), w.nrows()));
            }
            for j in 0..w.ncols() {
                for i in 0..w.nrows() {
                    if !w[(i, j)].is_finite() {
                        return Err(CoreError::NonFiniteInput { what: "weighting matrix", row: i, col: j });
                    }
                }
            }
        }
        let expect = weights.iter().map(|w| w.ncols()).product::<usize>() * shape.0 * shape.1;
        if core.len() != expect {
            return Err(CoreError::shape("core length", expect, core.len()));
        }
        if let Some(i) = core.iter().position(|v| !v.is_finite()) {
            return Err(CoreError::NonFiniteInput { what: "core", row: i, col: 0 });
        }
        Ok(TpModel { grid, shape, core, weights, tolerances: Tolerances::default() })
    }
    /// The HOSVD-based canonical form as a TP model (weights = Uₙ).
    pub fn from_hosvd(grid: &Grid, h: &Hosvd) -> Result<Self> {
        Self::from_parts(grid.clone(), h.shape, h.core.clone(), h.u.clone()).map(|m| m.with_tolerances(h.tolerances))
    }
    /// The same model with `tolerances` for what it computes later (the exact weights' rank
    /// threshold). [`TpModel::from_parts`] starts from the defaults.
    pub fn with_tolerances(mut self, tolerances: Tolerances) -> Self {
        self.tolerances = tolerances;
        self
    }
    /// The tolerances the model computes with.
    pub fn tolerances(&self) -> &Tolerances {
        &self.tolerances
    }
    /// The grid the weights are sampled on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }
    /// `(rows, cols)` of S(p).
    pub fn shape(&self) -> (usize, usize) {
        self.shape
    }
    /// Number of weighting functions per mode (I₁, …, I_N).
    pub fn ranks(&self) -> Vec<usize> {
        self.weights.iter().map(|w| w.ncols()).collect()
    }
    /// Number of vertex systems ∏ Iₙ.
    pub fn vertex_count(&self) -> usize {
        self.weights.iter().map(|w| w.ncols()).product()
    }
    /// The discretised weighting matrix of mode n (Mₙ × Iₙ).
    pub fn weights(&self, n: usize) -> &Mat<f64> {
        &self.weights[n]
    }
    /// All weighting matrices.
    pub fn all_weights(&self) -> &[Mat<f64>] {
        &self.weights
    }
    /// The core tensor (C order, shape (I₁, …, I_N, rows, cols)).
    pub fn core(&self) -> &[f64] {
        &self.core
    }
    /// Vertex system number `v` (C order over (i₁, …, i_N)) as a rows × cols matrix.
    pub fn vertex(&self, v: usize) -> Mat<f64> {
        let (r, c) = self.shape;
        let e = r * c;
        Mat::from_fn(r, c, |i, j| self.core[v * e + i * c + j])
    }
    /// All vertex systems in C order over (i₁, …, i_N).
    pub fn vertices(&self) -> Vec<Mat<f64>> {
        (0..self.vertex_count()).map(|v| self.vertex(v)).collect()
    }
    /// Multi-index (i₁, …, i_N) of vertex `v`.
    pub fn vertex_index(&self, v: usize) -> Vec<usize> {
        let mut idx = vec![0; self.grid.dim()];
        multi_index(v, &self.ranks(), &mut idx);
        idx
    }

    pub(crate) fn prepare_point(&self, p: &[f64], ood: OutOfDomain) -> Result<Vec<f64>> {
        if p.len() != self.grid.dim() {
            return Err(CoreError::shape("parameter vector", self.grid.dim(), p.len()));
        }
        p.iter()
            .enumerate()
            .map(|(k, &x)| {
                let iv = self.grid.axis(k).interval();
                let ax = self.grid.axis(k).points();
                let (lo, hi) = (ax[0], ax[ax.len() - 1]);
                if !x.is_finite() {
                    return Err(CoreError::OutOfDomain { axis: k, value: x, lower: iv.lower(), upper: iv.upper() });
                }
                if x < lo || x > hi {
                    match ood {
                        OutOfDomain::Clamp => Ok(x.clamp(lo, hi)),
                        OutOfDomain::Error if iv.contains(x) => Ok(x.clamp(lo, hi)),
                        OutOfDomain::Error => Err(CoreError::OutOfDomain { axis: k, value: x, lower: iv.lower(), upper: iv.upper() }),
                    }
                } else {
                    Ok(x)
                }
            })
            .collect()
    }

    /// The weights of every mode at p by linear interpolation of the discretised weights between
    /// grid points (keeps SN and NN exactly). Writes mode n's weights into `out[n]`.
    ///
    /// Points of Ω beyond the first/last grid point (custom grids) take the end values.
    ///
    /// # Errors
    /// [`CoreError::Shape`], [`CoreError::OutOfDomain`] (unless `ood` is `Clamp`).
    pub fn weights_at(&self, p: &[f64], ood: OutOfDomain) -> Result<Vec<Vec<f64>>> {
        let q = self.prepare_point(p, ood)?;
        Ok((0..q.len()).map(|n| self.interp_mode(n, q[n])).collect())
    }

    pub(crate) fn interp_mode(&self, n: usize, x: f64) -> Vec<f64> {
        let (i, t) = self.grid.axis(n).locate(x);
        let w = &self.weights[n];
        (0..w.ncols()).map(|j| (1.0 - t) * w[(i, j)] + t * w[(i + 1, j)]).collect()
    }

    /// S(p) = 𝒮 ⊠ₙ wₙ(pₙ) with interpolated weights (eq. 7), row-major into `out`.
    pub fn eval_into(&self, p: &[f64], ood: OutOfDomain, out: &mut [f64]) -> Result<()> {
        let w = self.weights_at(p, ood)?;
        self.combine(&w, out)
    }

    /// S(p) with interpolated weights, as a matrix.
    pub fn eval(&self, p: &[f64], ood: OutOfDomain) -> Result<Mat<f64>> {
        let (r, c) = self.shape;
        let mut out = vec![0.0; r * c];
        self.eval_into(p, ood, &mut out)?;
        Ok(Mat::from_fn(r, c, |i, j| out[i * c + j]))
    }

    /// Σ over vertices of ∏ₙ wₙ\[iₙ\] · 𝒮\[i₁…i_N\] for given per-mode weight vectors.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when a weight vector has the wrong length.
    pub fn combine(&self, w: &[Vec<f64>], out: &mut [f64]) -> Result<()> {
        let ranks = self.ranks();
        let e = self.shape.0 * self.shape.1;
        if w.len() != ranks.len() || w.iter().zip(&ranks).any(|(v, &r)| v.len() != r) {
            return Err(CoreError::shape(
                "weight vectors",
                format!("{ranks:?}"),
                format!("{:?}", w.iter().map(Vec::len).collect::<Vec<_>>()),
            ));
        }
        if out.len() != e {
            return Err(CoreError::shape("output buffer", e, out.len()));
        }
        // Contract the first mode repeatedly: buffer shape (I_k, …, I_N, e).
        let mut cur = self.core.clone();
        for (k, wk) in w.iter().enumerate() {
            let rest: usize = ranks[k + 1..].iter().product::<usize>() * e;
            let mut next = vec![0.0; rest];
            for (i, &wi) in wk.iter().enumerate() {
                if wi != 0.0 {
                    for (o, s) in next.iter_mut().zip(&cur[i * rest..(i + 1) * rest]) {
                        *o += wi * s;
                    }
                }
            }
            cur = next;
        }
        out.copy_from_slice(&cur);
        Ok(())
    }

    /// The per-vertex weights ∏ₙ wₙ\[iₙ\] (C order) for per-mode weight vectors: the convex
    /// combination coefficients a polytopic controller uses.
    pub fn vertex_weights(&self, w: &[Vec<f64>]) -> Vec<f64> {
        let ranks = self.ranks();
        let mut idx = vec![0; ranks.len()];
        (0..self.vertex_count())
            .map(|v| {
                multi_index(v, &ranks, &mut idx);
                idx.iter().zip(w).map(|(&i, wn)| wn[i]).product()
            })
            .collect()
    }

    /// Replaces the weights of mode `n` by W (Mₙ × k) given U = W·T with T (k × Iₙ): the core
    /// becomes 𝒮 ×ₙ T, so the model is unchanged wherever U = W·T holds.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when W or T do not fit.
    pub fn with_mode_factor(&self, n: usize, w_new: Mat<f64>, t: &Mat<f64>) -> Result<TpModel> {
        let r = self.weights[n].ncols();
        if t.ncols() != r || t.nrows() != w_new.ncols() || w_new.nrows() != self.weights[n].nrows() {
            return Err(CoreError::shape(
                format!("hull factors of mode {n} (W, T)"),
                format!("W {} × k, T k × {r}", self.weights[n].nrows()),
                format!("W {} × {}, T {} × {}", w_new.nrows(), w_new.ncols(), t.nrows(), t.ncols()),
            ));
        }
        let mut shape = self.ranks();
        shape.push(self.shape.0 * self.shape.1);
        let core = crate::tensor::mode_product(&self.core, &shape, n, t.as_ref());
        let mut weights = self.weights.clone();
        weights[n] = w_new;
        TpModel::from_parts(self.grid.clone(), self.shape, core, weights).map(|m| m.with_tolerances(self.tolerances))
    }

    /// The model on the slice pₙ = `value` of Ω (a parameter that is a constant of the run, like
    /// the wing's flow speed U): mode n keeps one weighting function ≡ 1 and the core becomes
    /// 𝒮 ×ₙ wₙ(value)ᵀ, so S(p) is unchanged wherever pₙ = `value` and the vertex systems are
    /// the ∏_{k≠n} I_k convex combinations Σ_{iₙ} wₙ,ᵢₙ(value) 𝒮[…iₙ…] (eq. 7 with pₙ fixed).
    /// The weight vector wₙ(value) is returned with it, for per-vertex data designed on this
    /// model ([`TpModel::freeze_vertex_data`]).
    ///
    /// A certificate over the frozen vertices covers only that value of pₙ, and is less
    /// conservative there (a polytope of 8 instead of 24 vertex systems for the wing at one U).
    ///
    /// # Errors
    /// [`CoreError::Shape`] for a mode out of range; [`CoreError::OutOfDomain`] for a value
    /// outside the mode's interval.
    pub fn frozen(&self, n: usize, value: f64) -> Result<(TpModel, Vec<f64>)> {
        if n >= self.grid.dim() {
            return Err(CoreError::shape("mode to freeze", format!("< {}", self.grid.dim()), n));
        }
        let iv = self.grid.axis(n).interval();
        if !(value.is_finite() && iv.contains(value)) {
            return Err(CoreError::OutOfDomain { axis: n, value, lower: iv.lower(), upper: iv.upper() });
        }
        let pts = self.grid.axis(n).points();
        let w = self.interp_mode(n, value.clamp(pts[0], pts[pts.len() - 1]));
        let t = Mat::from_fn(1, w.len(), |_, j| w[j]);
        let ones = Mat::from_fn(self.weights[n].nrows(), 1, |_, _| 1.0);
        Ok((self.with_mode_factor(n, ones, &t)?, w))
    }

    /// Per-vertex matrices in this model's vertex order (gains F_r, K_r designed on it) combined
    /// over mode n with `w` as [`TpModel::frozen`] combines the vertex systems: the data in the
    /// frozen model's vertex order. With F(p) = Σ_r w_r(p) F_r this is exact on the slice.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when the counts, the matrices' shapes or `w` do not fit.
    pub fn freeze_vertex_data(&self, n: usize, w: &[f64], data: &[Mat<f64>]) -> Result<Vec<Mat<f64>>> {
        let ranks = self.ranks();
        if n >= ranks.len() || w.len() != ranks[n] {
            return Err(CoreError::shape("freezing weights", format!("{ranks:?} at mode {n}"), w.len()));
        }
        if data.len() != self.vertex_count() {
            return Err(CoreError::shape("per-vertex matrices", self.vertex_count(), data.len()));
        }
        let (r, c) = (data[0].nrows(), data[0].ncols());
        if let Some(k) = data.iter().position(|d| (d.nrows(), d.ncols()) != (r, c)) {
            return Err(CoreError::shape(
                format!("matrix of vertex {k}"),
                format!("{r} × {c}"),
                format!("{} × {}", data[k].nrows(), data[k].ncols()),
            ));
        }
        let flat: Vec<f64> = data.iter().flat_map(|d| (0..r).flat_map(move |i| (0..c).map(move |j| d[(i, j)]))).collect();
        let mut shape = ranks;
        shape.push(r * c);
        let t = Mat::from_fn(1, w.len(), |_, j| w[j]);
        let out = crate::tensor::mode_product(&flat, &shape, n, t.as_ref());
        Ok(out.chunks_exact(r * c).map(|e| Mat::from_fn(r, c, |i, j| e[i * c + j])).collect())
    }

    /// The exact continuous weighting functions of eq. (10), reconstructed from `model` itself.
    ///
    /// # Errors
    /// [`CoreError::WeightReconstruction`] when the stacked basis of eq. (10) is rank deficient.
    pub fn exact_weights<'m, M: QlpvModel + ?Sized>(&'m self, model: &'m M) -> Result<ExactWeights<'m, M>> {
        ExactWeights::new(self, model)
    }
}
