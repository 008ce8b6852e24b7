//! Polytopic (TP) gain scheduling: the TP weights of a [`TpModel`] evaluated fast and without
//! allocation, and the vertex matrices of plant, controller and observer blended with them.

use serde::{Deserialize, Serialize};
use tp_core::{ExactWeights, OutOfDomain, QlpvModel, TpModel};

/// A source of vertex weights w_r(p) for a polytopic controller.
pub trait VertexWeights {
    /// Number of parameters N.
    fn nparams(&self) -> usize;
    /// Number of vertices R.
    fn vertex_count(&self) -> usize;
    /// Writes w_r(p) (C order over the TP multi-index) into `out`; returns whether p was inside
    /// the model's domain (false: clamped). Weights that cannot be evaluated are written as NaN
    /// and the cause is kept for [`VertexWeights::take_error`].
    fn vertex_weights(&mut self, p: &[f64], out: &mut [f64]) -> bool;
    /// The cause of the first failed evaluation since the last call (None: all succeeded). The
    /// simulator asks when the loop's state turns non-finite and reports the cause, not a
    /// divergence.
    fn take_error(&mut self) -> Option<String> {
        None
    }
    /// The ranks I₁, …, I_N when the weights are a tensor product w_r = ∏ₙ wₙ,ᵢₙ(pₙ) that
    /// [`VertexWeights::mode_weights`] can write mode by mode (the simulator then blends mode by
    /// mode and keeps the blend over a mode whose parameter does not move). Default: none.
    fn mode_ranks(&self) -> Option<&[usize]> {
        None
    }
    /// Writes the per-mode weights wₙ(pₙ) one after the other (mode n's at Σ_{k<n} I_k) into
    /// `out`; returns whether p was inside the domain, or `None` when the source has no
    /// tensor-product structure (the default).
    fn mode_weights(&mut self, _p: &[f64], _out: &mut [f64]) -> Option<bool> {
        None
    }
}

/// Tensor product of per-mode weight vectors into `out` (C order, last mode fastest), expanded
/// mode by mode in place without allocation.
fn tensor_product<'a>(modes: impl Iterator<Item = &'a [f64]>, out: &mut [f64]) {
    out[0] = 1.0;
    let mut len = 1;
    for w in modes {
        let r = w.len();
        for v in (0..len).rev() {
            let base = out[v];
            for j in (0..r).rev() {
                out[v * r + j] = base * w[j];
            }
        }
        len *= r;
    }
}

/// The exact continuous weighting functions of eq. (10), evaluated from the original model at
/// every call (slower than interpolation: a few model evaluations per mode).
pub struct ExactScheduler<'m, M: QlpvModel + ?Sized> {
    exact: ExactWeights<'m, M>,
    bounds: Vec<(f64, f64)>,
    vertices: usize,
    error: Option<String>,
}

impl<'m, M: QlpvModel + ?Sized> ExactScheduler<'m, M> {
    /// From a TP model and the model it was transformed from.
    ///
    /// # Errors
    /// Those of [`TpModel::exact_weights`].
    pub fn new(tp: &'m TpModel, model: &'m M) -> tp_core::Result<Self> {
        let bounds = (0..tp.grid().dim())
            .map(|k| {
                let p = tp.grid().axis(k).points();
                (p[0], p[p.len() - 1])
            })
            .collect();
        Ok(ExactScheduler { exact: tp.exact_weights(model)?, bounds, vertices: tp.vertex_count(), error: None })
    }
}

impl<M: QlpvModel + ?Sized> VertexWeights for ExactScheduler<'_, M> {
    fn nparams(&self) -> usize {
        self.bounds.len()
    }
    fn vertex_count(&self) -> usize {
        self.vertices
    }
    fn vertex_weights(&mut self, p: &[f64], out: &mut [f64]) -> bool {
        let inside = p.iter().zip(&self.bounds).all(|(x, (lo, hi))| x >= lo && x <= hi);
        match self.exact.at(p, OutOfDomain::Clamp) {
            Ok(ws) => tensor_product(ws.iter().map(Vec::as_slice), out),
            Err(e) => {
                out[..self.vertices].iter_mut().for_each(|v| *v = f64::NAN);
                self.error.get_or_insert_with(|| format!("the exact weights failed at p = {p:?}: {e}"));
            }
        }
        inside
    }
    fn take_error(&mut self) -> Option<String> {
        self.error.take()
    }
}

/// Which state the scheduling parameters are taken from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Scheduling {
    /// The true plant state (what the paper simulates; not implementable when ḣ, α̇ are not measured).
    TrueState,
    /// The observer's estimate (what a real controller can do).
    Estimated,
}

tp_core::option_names!(Scheduling, "scheduling", { "true_state" => TrueState, "estimated" => Estimated });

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
    /// (Mₖ − 1)/(last − first) per axis: the cell guess of an equidistant grid.
    inverse_steps: Vec<f64>,
    /// 1/(x_{i+1} − x_i) per cell of each axis.
    inverse_widths: Vec<Vec<f64>>,
    /// The parameter (bits) each axis's weights in `scratch` belong to.
    last: Vec<Option<u64>>,
    /// Whether that parameter was inside the axis.
    last_inside: Vec<bool>,
}

impl TpScheduler {
    /// From a TP model's grid and weights.
    pub fn new(tp: &TpModel) -> Self {
        let n = tp.grid().dim();
        let ranks = tp.ranks();
        let axes: Vec<Vec<f64>> = (0..n).map(|k| tp.grid().axis(k).points().to_vec()).collect();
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
        let inverse_steps = (0..n)
            .map(|k| {
                let ax = &axes[k];
                (ax.len() - 1) as f64 / (ax[ax.len() - 1] - ax[0])
            })
            .collect();
        let inverse_widths = axes.iter().map(|ax| ax.windows(2).map(|c| 1.0 / (c[1] - c[0])).collect()).collect();
        TpScheduler {
            axes,
            weights,
            vertices: ranks.iter().product(),
            scratch: vec![0.0; offsets[n]],
            ranks,
            offsets,
            inverse_steps,
            inverse_widths,
            last: vec![None; n],
            last_inside: vec![true; n],
        }
    }
}

impl VertexWeights for TpScheduler {
    fn nparams(&self) -> usize {
        self.axes.len()
    }
    fn vertex_count(&self) -> usize {
        self.vertices
    }
    /// The vertex weights ∏ₙ wₙ,ᵢₙ(pₙ) by linear interpolation; false when p was clamped.
    fn vertex_weights(&mut self, p: &[f64], out: &mut [f64]) -> bool {
        let inside = self.interpolate(p);
        tensor_product_into(&self.scratch, &self.ranks, out);
        inside
    }
    fn mode_ranks(&self) -> Option<&[usize]> {
        Some(&self.ranks)
    }
    fn mode_weights(&mut self, p: &[f64], out: &mut [f64]) -> Option<bool> {
        let inside = self.interpolate(p);
        out[..self.scratch.len()].copy_from_slice(&self.scratch);
        Some(inside)
    }
}

impl TpScheduler {
    /// The per-mode interpolated weights into `scratch` (mode k's at `offsets[k]`); false when p
    /// was clamped. An axis whose parameter is the previous call's (a constant of the run, like
    /// the wing's airspeed) keeps its weights.
    fn interpolate(&mut self, p: &[f64]) -> bool {
        let mut inside = true;
        for k in 0..self.axes.len() {
            let x = p[k];
            if self.last[k] == Some(x.to_bits()) {
                inside &= self.last_inside[k];
                continue;
            }
            let ax = &self.axes[k];
            let m = ax.len();
            let xc = x.clamp(ax[0], ax[m - 1]);
            let axis_inside = xc == x;
            // Equidistant grids locate in O(1) (the guess is checked); otherwise binary search.
            let mut i = (((xc - ax[0]) * self.inverse_steps[k]) as usize).min(m - 2);
            if !(ax[i] <= xc && xc <= ax[i + 1]) {
                i = ax.partition_point(|g| *g <= xc).saturating_sub(1).min(m - 2);
            }
            let t = ((xc - ax[i]) * self.inverse_widths[k][i]).clamp(0.0, 1.0);
            let r = self.ranks[k];
            let w = &self.weights[k];
            let o = self.offsets[k];
            for j in 0..r {
                self.scratch[o + j] = (1.0 - t) * w[i * r + j] + t * w[(i + 1) * r + j];
            }
            (self.last[k], self.last_inside[k]) = (Some(x.to_bits()), axis_inside);
            inside &= axis_inside;
        }
        inside
    }
}

/// Per-run state of a blend Σ_r w_r(p) M_r of stacked vertex data (R rows of `width` values).
///
/// With tensor-product weights ([`VertexWeights::mode_weights`]) the first mode is contracted on
/// its own, Σ_{i₁} w₁,ᵢ₁(p₁) M[i₁, …], and the contraction is kept while p₁ does not change (a
/// parameter that is a constant of the run, like the wing's airspeed): a stage then blends R/I₁
/// rows instead of R (the wing: 8 instead of 24). A p₁ that moves at every stage is blended
/// directly, as is a weight source without the structure. All are Σ_r w_r M_r up to rounding.
pub(crate) struct ModeBlend {
    ranks: Option<Vec<usize>>,
    /// (R/I₁) × width: the data contracted over the first mode at `lead_p`.
    lead: Vec<f64>,
    lead_p: Option<u64>,
    /// The first parameter at the previous stage (bits), to tell a constant from a moving one.
    last_p: Option<u64>,
    modes: Vec<f64>,
    weights: Vec<f64>,
}

impl ModeBlend {
    /// For `vertices` rows of `width` values and the weight source's structure.
    pub(crate) fn new(sched: &dyn VertexWeights, vertices: usize, width: usize) -> Self {
        let ranks = sched.mode_ranks().map(<[usize]>::to_vec).filter(|r| !r.is_empty() && r.iter().product::<usize>() == vertices);
        let modes = vec![0.0; ranks.as_ref().map_or(0, |r| r.iter().sum())];
        let lead = vec![0.0; ranks.as_ref().map_or(0, |r| vertices / r[0] * width)];
        ModeBlend { ranks, lead, lead_p: None, last_p: None, modes, weights: vec![0.0; vertices] }
    }

    /// Σ_r w_r(p) M_r of `data` into `out` (`width` values); returns whether p was inside Ω.
    pub(crate) fn blend(&mut self, sched: &mut dyn VertexWeights, p: &[f64], data: &[f64], width: usize, out: &mut [f64]) -> bool {
        let w = width;
        let structured = match &self.ranks {
            Some(_) => sched.mode_weights(p, &mut self.modes),
            None => None,
        };
        let (Some(ranks), Some(inside)) = (&self.ranks, structured) else {
            let inside = sched.vertex_weights(p, &mut self.weights);
            combine(&self.weights, data, w, out);
            return inside;
        };
        let (i1, rest) = (ranks[0], data.len() / w / ranks[0]);
        let p1 = p[0].to_bits();
        let constant = self.last_p == Some(p1);
        self.last_p = Some(p1);
        if self.lead_p == Some(p1) || constant {
            if self.lead_p != Some(p1) {
                self.lead.iter_mut().for_each(|v| *v = 0.0);
                for (i, &wi) in self.modes[..i1].iter().enumerate() {
                    let block = &data[i * rest * w..(i + 1) * rest * w];
                    self.lead.iter_mut().zip(block).for_each(|(l, d)| *l += wi * d);
                }
                self.lead_p = Some(p1);
            }
            // The product weights of the modes after the first: one per row of the contraction.
            tensor_product_into(&self.modes[i1..], &ranks[1..], &mut self.weights[..rest]);
            combine(&self.weights[..rest], &self.lead, w, out);
        } else {
            tensor_product_into(&self.modes, ranks, &mut self.weights);
            combine(&self.weights, data, w, out);
        }
        inside
    }
}

/// out = Σ_r w_r M_r over rows of `w` values (zero weights skipped).
fn combine(weights: &[f64], data: &[f64], w: usize, out: &mut [f64]) {
    out[..w].iter_mut().for_each(|v| *v = 0.0);
    for (wr, m) in weights.iter().zip(data.chunks_exact(w)) {
        if *wr != 0.0 {
            out[..w].iter_mut().zip(m).for_each(|(o, d)| *o += wr * d);
        }
    }
}

/// The tensor product of per-mode weight vectors stored one after the other (with `ranks`).
fn tensor_product_into(modes: &[f64], ranks: &[usize], out: &mut [f64]) {
    let starts = ranks.iter().scan(0, |off, &r| {
        *off += r;
        Some(*off - r)
    });
    tensor_product(starts.zip(ranks).map(|(o, &r)| &modes[o..o + r]), out);
}

#[cfg(test)]
mod tests {
    use super::*;
    use tp_core::*;

    #[test]
    fn scheduler_matches_tp_model_interpolation() {
        use super::VertexWeights;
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
