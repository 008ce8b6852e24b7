//! Polytopic (TP) gain scheduling: the TP weights of a [`TpModel`] evaluated fast and without
//! allocation, and the vertex matrices of plant, controller and observer blended with them.

use nalgebra::SMatrix;
use serde::{Deserialize, Serialize};
use tp_core::TpModel;

/// Which state the scheduling parameters are taken from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Scheduling {
    /// The true plant state (what the paper simulates; not implementable when ḣ, α̇ are not measured).
    TrueState,
    /// The observer's estimate (what a real controller can do).
    Estimated,
}

/// Linear interpolation of a TP model's discretised weights, allocation free. A parameter outside
/// the grid's box is clamped (the weights saturate) and reported.
#[derive(Clone, Debug)]
pub struct TpScheduler {
    axes: Vec<Vec<f64>>,
    weights: Vec<Vec<f64>>,
    ranks: Vec<usize>,
    vertices: usize,
    scratch: Vec<f64>,
    offsets: Vec<usize>,
}

impl TpScheduler {
    /// From a TP model's grid and weights.
    pub fn new(tp: &TpModel) -> Self {
        let n = tp.grid().dim();
        let ranks = tp.ranks();
        let axes = (0..n).map(|k| tp.grid().axis(k).points().to_vec()).collect();
        let weights = (0..n)
            .map(|k| {
                let w = tp.weights(k);
                (0..w.nrows()).flat_map(|i| (0..w.ncols()).map(move |j| w[(i, j)])).collect()
            })
            .collect();
        let mut offsets = vec![0; n + 1];
        for k in 0..n {
            offsets[k + 1] = offsets[k] + ranks[k];
        }
        TpScheduler { axes, weights, vertices: ranks.iter().product(), scratch: vec![0.0; offsets[n]], ranks, offsets }
    }
    /// Number of parameters N.
    pub fn nparams(&self) -> usize {
        self.axes.len()
    }
    /// Number of vertices ∏ Iₙ.
    pub fn vertex_count(&self) -> usize {
        self.vertices
    }
    /// Writes the vertex weights ∏ₙ wₙ,ᵢₙ(pₙ) (C order) into `out`; returns whether p was inside
    /// the grid's box (false: clamped).
    pub fn vertex_weights(&mut self, p: &[f64], out: &mut [f64]) -> bool {
        let mut inside = true;
        for k in 0..self.axes.len() {
            let ax = &self.axes[k];
            let m = ax.len();
            let x = p[k];
            let xc = x.clamp(ax[0], ax[m - 1]);
            inside &= xc == x;
            // Equidistant grids locate in O(1); otherwise binary search.
            let h = (ax[m - 1] - ax[0]) / (m - 1) as f64;
            let mut i = (((xc - ax[0]) / h) as usize).min(m - 2);
            if !(ax[i] <= xc && xc <= ax[i + 1]) {
                i = ax.partition_point(|g| *g <= xc).saturating_sub(1).min(m - 2);
            }
            let t = ((xc - ax[i]) / (ax[i + 1] - ax[i])).clamp(0.0, 1.0);
            let r = self.ranks[k];
            let w = &self.weights[k];
            for j in 0..r {
                self.scratch[self.offsets[k] + j] = (1.0 - t) * w[i * r + j] + t * w[(i + 1) * r + j];
            }
        }
        // Tensor product in C order (last mode fastest), expanded mode by mode in place:
        // after mode k the first ∏_{j≤k} I_j entries hold the partial products.
        out[0] = 1.0;
        let mut len = 1;
        for k in 0..self.axes.len() {
            let r = self.ranks[k];
            let w = &self.scratch[self.offsets[k]..self.offsets[k] + r];
            for v in (0..len).rev() {
                let base = out[v];
                for j in (0..r).rev() {
                    out[v * r + j] = base * w[j];
                }
            }
            len *= r;
        }
        inside
    }
}

/// Σ_r w_r M_r for fixed-size matrices.
#[inline]
pub fn blend<const R: usize, const C: usize>(w: &[f64], ms: &[SMatrix<f64, R, C>]) -> SMatrix<f64, R, C> {
    let mut acc = SMatrix::<f64, R, C>::zeros();
    for (wi, m) in w.iter().zip(ms) {
        if *wi != 0.0 {
            acc += m * *wi;
        }
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;
    use tp_core::*;

    #[test]
    fn scheduler_matches_tp_model_interpolation() {
        let f = FnModel::new(2, 2, 2, |p, s| s.copy_from_slice(&[1.0, p[0], p[1] * p[0], (p[1]).sin()]));
        let grid = Grid::equidistant(&Domain::new(&[(0.0, 2.0), (-1.0, 1.0)]).unwrap(), &[15, 17]).unwrap();
        let (tp, _) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
        let mut s = TpScheduler::new(&tp);
        let mut w = vec![0.0; s.vertex_count()];
        for p in random_points(&grid, 30, 4) {
            assert!(s.vertex_weights(&p, &mut w));
            let expect = tp.vertex_weights(&tp.weights_at(&p, OutOfDomain::Error).unwrap());
            for (a, b) in w.iter().zip(&expect) {
                assert!((a - b).abs() < 1e-14);
            }
        }
        assert!(!s.vertex_weights(&[3.0, 0.0], &mut w));
        let edge = tp.vertex_weights(&tp.weights_at(&[2.0, 0.0], OutOfDomain::Error).unwrap());
        for (a, b) in w.iter().zip(&edge) {
            assert!((a - b).abs() < 1e-14);
        }
    }
}
