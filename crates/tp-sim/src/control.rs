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

/// One axis of a [`TpScheduler`]: its grid points, the discretised weights on them and the
/// interpolation's cached result.
#[derive(Clone, Debug)]
pub(crate) struct WeightAxis {
    pub(crate) points: Vec<f64>,
    /// Mₖ × Iₖ, row-major (the weights at grid point i are `weights[i * rank..][..rank]`).
    pub(crate) weights: Vec<f64>,
    pub(crate) rank: usize,
    /// (Mₖ − 1)/(last − first): the cell guess of an equidistant grid.
    inverse_step: f64,
    /// 1/(x_{i+1} − x_i) per cell.
    pub(crate) inverse_widths: Vec<f64>,
    /// The parameter (bits) the cached weights belong to.
    last: Option<u64>,
    /// Whether that parameter was inside the axis.
    last_inside: bool,
}

impl WeightAxis {
    /// The cell i with x_i ≤ x ≤ x_{i+1} of a clamped x: O(1) on an equidistant grid (the guess
    /// is checked), else binary search.
    pub(crate) fn cell(&self, x: f64) -> usize {
        let (ax, m) = (&self.points, self.points.len());
        let i = (((x - ax[0]) * self.inverse_step) as usize).min(m - 2);
        if ax[i] <= x && x <= ax[i + 1] { i } else { ax.partition_point(|g| *g <= x).saturating_sub(1).min(m - 2) }
    }
    /// The interpolated weights at x into `out` (`rank` values) unless x is the cached one;
    /// returns whether x was inside the axis.
    fn interpolate(&mut self, x: f64, out: &mut [f64]) -> bool {
        if self.last == Some(x.to_bits()) {
            return self.last_inside;
        }
        let (lo, hi) = (self.points[0], self.points[self.points.len() - 1]);
        let xc = x.clamp(lo, hi);
        let i = self.cell(xc);
        let t = ((xc - self.points[i]) * self.inverse_widths[i]).clamp(0.0, 1.0);
        let r = self.rank;
        let (w0, w1) = self.weights[i * r..(i + 2) * r].split_at(r);
        for ((o, a), b) in out[..r].iter_mut().zip(w0).zip(w1) {
            *o = (1.0 - t) * a + t * b;
        }
        (self.last, self.last_inside) = (Some(x.to_bits()), xc == x);
        self.last_inside
    }
}

/// Linear interpolation of a TP model's discretised weights, allocation free. A parameter outside
/// the grid's box is clamped (the weights saturate) and reported. An axis whose parameter is the
/// previous call's (a constant of the run, like the wing's airspeed) keeps its weights.
#[derive(Clone, Debug)]
pub struct TpScheduler {
    axes: Vec<WeightAxis>,
    ranks: Vec<usize>,
    vertices: usize,
    /// The per-mode weights of the last call, mode k's at Σ_{j<k} I_j.
    scratch: Vec<f64>,
}

impl TpScheduler {
    /// From a TP model's grid and weights.
    pub fn new(tp: &TpModel) -> Self {
        let ranks = tp.ranks();
        let axes = (0..tp.grid().dim())
            .map(|k| {
                let points = tp.grid().axis(k).points().to_vec();
                let w = tp.weights(k);
                let m = points.len();
                WeightAxis {
                    weights: (0..w.nrows()).flat_map(|i| (0..w.ncols()).map(move |j| w[(i, j)])).collect(),
                    rank: ranks[k],
                    inverse_step: (m - 1) as f64 / (points[m - 1] - points[0]),
                    inverse_widths: points.windows(2).map(|c| 1.0 / (c[1] - c[0])).collect(),
                    points,
                    last: None,
                    last_inside: true,
                }
            })
            .collect();
        TpScheduler { axes, vertices: ranks.iter().product(), scratch: vec![0.0; ranks.iter().sum()], ranks }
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
    /// The axes: grids and discretised weights.
    pub(crate) fn axes(&self) -> &[WeightAxis] {
        &self.axes
    }
    /// The per-mode interpolated weights into `scratch`; false when p was clamped.
    fn interpolate(&mut self, p: &[f64]) -> bool {
        let mut inside = true;
        let mut rest = &mut self.scratch[..];
        for (axis, &x) in self.axes.iter_mut().zip(p) {
            let (here, tail) = rest.split_at_mut(axis.rank);
            inside &= axis.interpolate(x, here);
            rest = tail;
        }
        inside
    }
}

/// Entries of the stacked vertex data whose values agree over every row to this share of their
/// largest magnitude are blended as that one value times Σ_r w_r (the constant 0 and 1 entries
/// of A(p), a B(p) that depends only on a parameter already contracted): the blend then touches
/// only the entries that vary. The error this adds to such an entry is at most this share of it
/// times Σ_r |w_r| — rounding, for weights that are convex or nearly.
const FLAT_ENTRY_TOL: f64 = 1e-14;

/// Entries blended together: the accumulators of one pass over the rows stay in registers.
const LANES: usize = 4;

/// A blend out = Σ_r w_r M_r of R rows of `width` values, with the rows reduced to the entries
/// that vary over them ([`FLAT_ENTRY_TOL`]); the others are one value each.
#[derive(Clone, Debug, Default)]
struct BlendPlan {
    /// R rows of the varying entries, each padded with zeros to a multiple of [`LANES`].
    rows: Vec<f64>,
    /// The padded row length.
    padded: usize,
    /// Where each varying entry goes in `out`.
    varying: Vec<usize>,
    /// (where in `out`, the value) of the entries equal over the rows.
    flat: Vec<(usize, f64)>,
    /// Σ_r w_r M_r over the varying entries (padded).
    acc: Vec<f64>,
}

impl BlendPlan {
    /// The plan of `data` (rows of `width` values).
    fn new(data: &[f64], width: usize) -> Self {
        let mut plan = BlendPlan::default();
        plan.rebuild(data, width);
        plan
    }
    /// Re-plans for new `data` (rows of `width` values), reusing the buffers.
    fn rebuild(&mut self, data: &[f64], width: usize) {
        let rows = data.len() / width.max(1);
        self.varying.clear();
        self.flat.clear();
        for c in 0..width {
            let column = (0..rows).map(|r| data[r * width + c]);
            let (first, scale) = (data[c], column.clone().fold(0.0f64, |m, v| m.max(v.abs())));
            if column.clone().all(|v| (v - first).abs() <= FLAT_ENTRY_TOL * scale) {
                self.flat.push((c, first));
            } else {
                self.varying.push(c);
            }
        }
        self.padded = self.varying.len().div_ceil(LANES) * LANES;
        self.rows.clear();
        for row in data.chunks_exact(width.max(1)) {
            self.rows.extend(self.varying.iter().map(|&c| row[c]));
            self.rows.resize(self.rows.len() + self.padded - self.varying.len(), 0.0);
        }
        self.acc.clear();
        self.acc.resize(self.padded, 0.0);
    }
    /// out = Σ_r w_r M_r.
    fn apply(&mut self, weights: &[f64], out: &mut [f64]) {
        let padded = self.padded;
        for (ci, acc_out) in self.acc.chunks_exact_mut(LANES).enumerate() {
            let mut acc = [0.0; LANES];
            for (row, &wr) in self.rows.chunks_exact(padded).zip(weights) {
                let d = &row[ci * LANES..(ci + 1) * LANES];
                for i in 0..LANES {
                    acc[i] += wr * d[i];
                }
            }
            acc_out.copy_from_slice(&acc);
        }
        for (&c, v) in self.varying.iter().zip(&self.acc) {
            out[c] = *v;
        }
        if !self.flat.is_empty() {
            let total: f64 = weights.iter().sum();
            for &(c, v) in &self.flat {
                out[c] = v * total;
            }
        }
    }
}

/// Per-run state of a blend Σ_r w_r(p) M_r of stacked vertex data (R rows of `width` values).
///
/// With tensor-product weights ([`VertexWeights::mode_weights`]) the first mode is contracted on
/// its own, Σ_{i₁} w₁,ᵢ₁(p₁) M[i₁, …], and the contraction is kept while p₁ does not change (a
/// parameter that is a constant of the run, like the wing's airspeed): a stage then blends R/I₁
/// rows instead of R (the wing: 8 instead of 24). A p₁ that moves at every stage is blended
/// directly, as is a weight source without the structure. Either way only the entries that vary
/// over the rows are blended ([`BlendPlan`]). All are Σ_r w_r M_r up to rounding.
pub(crate) struct ModeBlend {
    ranks: Option<Vec<usize>>,
    /// The plan of the data contracted over the first mode at `lead_p`: (R/I₁) rows.
    lead: BlendPlan,
    /// (R/I₁) × width: that contraction in full, before planning.
    lead_full: Vec<f64>,
    lead_p: Option<u64>,
    /// The plan of the data itself (R rows), built on its first use.
    direct: Option<BlendPlan>,
    /// The first parameter at the previous stage (bits), to tell a constant from a moving one.
    last_p: Option<u64>,
    modes: Vec<f64>,
    weights: Vec<f64>,
}

impl ModeBlend {
    /// For `vertices` rows of `width` values and the weight source's structure.
    pub(crate) fn new(sched: &(impl VertexWeights + ?Sized), vertices: usize, width: usize) -> Self {
        let ranks = sched.mode_ranks().map(<[usize]>::to_vec).filter(|r| !r.is_empty() && r.iter().product::<usize>() == vertices);
        let modes = vec![0.0; ranks.as_ref().map_or(0, |r| r.iter().sum())];
        let lead_full = vec![0.0; ranks.as_ref().map_or(0, |r| vertices / r[0] * width)];
        ModeBlend {
            ranks,
            lead: BlendPlan::default(),
            lead_full,
            lead_p: None,
            direct: None,
            last_p: None,
            modes,
            weights: vec![0.0; vertices],
        }
    }

    /// Σ_r w_r(p) M_r of `data` into `out` (`width` values); returns whether p was inside Ω.
    pub(crate) fn blend(
        &mut self,
        sched: &mut (impl VertexWeights + ?Sized),
        p: &[f64],
        data: &[f64],
        width: usize,
        out: &mut [f64],
    ) -> bool {
        let w = width;
        let structured = match &self.ranks {
            Some(_) => sched.mode_weights(p, &mut self.modes),
            None => None,
        };
        let (Some(ranks), Some(inside)) = (&self.ranks, structured) else {
            let inside = sched.vertex_weights(p, &mut self.weights);
            self.direct.get_or_insert_with(|| BlendPlan::new(data, w)).apply(&self.weights, out);
            return inside;
        };
        let (i1, rest) = (ranks[0], data.len() / w / ranks[0]);
        let p1 = p[0].to_bits();
        let constant = self.last_p == Some(p1);
        self.last_p = Some(p1);
        if self.lead_p == Some(p1) || constant {
            if self.lead_p != Some(p1) {
                self.lead_full.iter_mut().for_each(|v| *v = 0.0);
                for (i, &wi) in self.modes[..i1].iter().enumerate() {
                    let block = &data[i * rest * w..(i + 1) * rest * w];
                    self.lead_full.iter_mut().zip(block).for_each(|(l, d)| *l += wi * d);
                }
                self.lead.rebuild(&self.lead_full, w);
                self.lead_p = Some(p1);
            }
            // The product weights of the modes after the first: one per row of the contraction.
            tensor_product_into(&self.modes[i1..], &ranks[1..], &mut self.weights[..rest]);
            self.lead.apply(&self.weights[..rest], out);
        } else {
            tensor_product_into(&self.modes, ranks, &mut self.weights);
            self.direct.get_or_insert_with(|| BlendPlan::new(data, w)).apply(&self.weights, out);
        }
        inside
    }
}

/// The tensor product of per-mode weight vectors stored one after the other (with `ranks`) into
/// `out` (C order, last mode fastest), expanded mode by mode in place.
fn tensor_product_into(modes: &[f64], ranks: &[usize], out: &mut [f64]) {
    out[0] = 1.0;
    let (mut len, mut offset) = (1, 0);
    for &r in ranks {
        let w = &modes[offset..offset + r];
        for v in (0..len).rev() {
            let base = out[v];
            for (o, wj) in out[v * r..(v + 1) * r].iter_mut().zip(w) {
                *o = base * wj;
            }
        }
        len *= r;
        offset += r;
    }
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
