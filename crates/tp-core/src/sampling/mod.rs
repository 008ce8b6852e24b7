//! Step 1 of the TP model transformation: discretisation of S(p) over the grid (paper §3.1),
//! either as a dense tensor (small grids, the reference path) or slab by slab without ever
//! holding the full tensor.

use crate::error::{CoreError, Result};
use crate::grid::Grid;
use crate::model::QlpvModel;
use crate::tensor::multi_index;
use rayon::prelude::*;

pub mod mask;
pub mod table;
pub use mask::{ProbeSettings, detect_dependencies};
pub use table::SampleTable;

/// Evaluates S(p) and checks that every entry is finite.
pub(crate) fn eval_checked<M: QlpvModel + ?Sized>(model: &M, p: &[f64], out: &mut [f64]) -> Result<()> {
    model.eval(p, out).map_err(|source| CoreError::Model { point: p.to_vec(), source })?;
    let cols = model.shape().1;
    if let Some((idx, &v)) = out.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(CoreError::NonFiniteSample { point: p.to_vec(), row: idx / cols, col: idx % cols, value: v });
    }
    Ok(())
}

pub(crate) fn check_model_grid<M: QlpvModel + ?Sized>(model: &M, grid: &Grid) -> Result<()> {
    if model.nparams() != grid.dim() {
        return Err(CoreError::shape("model parameters vs grid axes", grid.dim(), model.nparams()));
    }
    let (r, c) = model.shape();
    if r == 0 || c == 0 {
        return Err(CoreError::shape("model output (rows × cols)", "at least 1 × 1", format!("{r} × {c}")));
    }
    Ok(())
}

/// The discretised tensor S^{D(Ω, M)} of a model: shape (M₁, …, M_N, rows, cols) in C order.
#[derive(Clone, Debug)]
pub struct Samples {
    sizes: Vec<usize>,
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

impl Samples {
    /// Wraps existing data (for example measured samples); `data.len()` must be ∏M·rows·cols.
    pub fn from_data(sizes: Vec<usize>, rows: usize, cols: usize, data: Vec<f64>) -> Result<Self> {
        let n: usize = sizes.iter().product::<usize>() * rows * cols;
        if data.len() != n {
            return Err(CoreError::shape("sample data length", n, data.len()));
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            let e = rows * cols;
            return Err(CoreError::NonFiniteInput { what: "samples", row: (i % e) / cols, col: i % cols });
        }
        Ok(Samples { sizes, rows, cols, data })
    }
    /// Grid sizes (M₁, …, M_N).
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }
    /// `(rows, cols)` of each sample.
    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
    /// The raw C-order data.
    pub fn data(&self) -> &[f64] {
        &self.data
    }
    /// Full shape (M₁, …, M_N, rows·cols).
    pub(crate) fn full_shape(&self) -> Vec<usize> {
        let mut s = self.sizes.clone();
        s.push(self.rows * self.cols);
        s
    }
}

/// Samples the whole grid into a dense tensor (TP Tool's `sampling_lpv`). Parallel over points.
///
/// This holds ∏M·rows·cols doubles: use it for small grids and as a reference. The transformation
/// ([`crate::hosvd()`]) never needs it.
///
/// # Errors
/// [`CoreError::InvalidSetting`] when the tensor would exceed `max_bytes`; model failures and
/// non-finite values ([`CoreError::NonFiniteSample`] names the grid point).
pub fn sample<M: QlpvModel + ?Sized>(model: &M, grid: &Grid, max_bytes: usize) -> Result<Samples> {
    check_model_grid(model, grid)?;
    let (rows, cols) = model.shape();
    let e = rows * cols;
    let sizes = grid.sizes();
    let total = grid.num_points();
    let bytes = total.saturating_mul(e).saturating_mul(8);
    if bytes > max_bytes {
        return Err(CoreError::InvalidSetting {
            name: "max_bytes",
            reason: format!("the dense tensor needs {bytes} bytes (> {max_bytes}); use hosvd(), which streams"),
        });
    }
    let all: Vec<usize> = (0..grid.dim()).collect();
    let base: Vec<f64> = grid.axes().iter().map(|a| a.points()[0]).collect();
    let entries: Vec<usize> = (0..e).collect();
    let mut data = vec![0.0; total * e];
    sample_block(model, grid, &base, &all, &[], &[], &entries, &mut data, true)?;
    Ok(Samples { sizes, rows, cols, data })
}

const CHUNK: usize = 1024;

/// The error of a failed batch, at the point that fails: the batch is re-evaluated point by point
/// and the first failing point is reported with its own error (a vectorised callable cannot say
/// which point it failed on). If every point succeeds alone, the batch's error is reported at the
/// batch's first point.
pub(crate) fn batch_failure<M: QlpvModel + ?Sized>(model: &M, pts: &[f64], n: usize, batch_error: crate::ModelError) -> CoreError {
    let (r, c) = model.shape();
    let mut out = vec![0.0; r * c];
    for p in pts.chunks_exact(n.max(1)) {
        if let Err(source) = model.eval(p, &mut out) {
            return CoreError::Model { point: p.to_vec(), source };
        }
    }
    CoreError::Model { point: pts[..n.min(pts.len())].to_vec(), source: batch_error }
}

/// Samples a block of the grid: the modes `local` run over their full axes (C order, in the order
/// given), the modes `outer` are fixed at `outer_idx`, every other parameter stays at `base`.
/// Only `entries` (flat, row-major indices) are stored: out[(lin_local)·G + g].
#[allow(clippy::too_many_arguments)]
pub(crate) fn sample_block<M: QlpvModel + ?Sized>(
    model: &M,
    grid: &Grid,
    base: &[f64],
    local: &[usize],
    outer: &[usize],
    outer_idx: &[usize],
    entries: &[usize],
    out: &mut [f64],
    parallel: bool,
) -> Result<()> {
    let (_, cols) = model.shape();
    let e_all = model.shape().0 * cols;
    let g = entries.len();
    let local_sizes: Vec<usize> = local.iter().map(|&k| grid.axis(k).len()).collect();
    let npts: usize = local_sizes.iter().product();
    debug_assert_eq!(out.len(), npts * g);
    let mut p0 = base.to_vec();
    for (&k, &i) in outer.iter().zip(outer_idx) {
        p0[k] = grid.axis(k).points()[i];
    }
    // Every entry in order (the black-box stream): the model writes straight into `out`.
    let all_entries = g == e_all && entries.iter().enumerate().all(|(i, &e)| i == e);
    thread_local! {
        /// Points and values of a chunk, reused by every chunk a thread samples.
        static BUFFERS: std::cell::RefCell<(Vec<f64>, Vec<f64>)> = const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
    }
    let work = |(chunk_id, dst): (usize, &mut [f64])| -> Result<()> {
        crate::interrupt::check()?;
        BUFFERS.with(|cell| {
            let (pts, vals) = &mut *cell.borrow_mut();
            fill_chunk(model, grid, &p0, local, &local_sizes, chunk_id * CHUNK, dst, entries, all_entries, pts, vals)
        })
    };
    if parallel && npts > CHUNK {
        out.par_chunks_mut(CHUNK * g).enumerate().try_for_each(work)
    } else {
        out.chunks_mut(CHUNK * g).enumerate().try_for_each(work)
    }
}

/// One chunk of [`sample_block`]: the points from local index `start` on, evaluated into `dst`
/// (through `vals` when only some entries are kept), every value checked to be finite.
#[allow(clippy::too_many_arguments)]
fn fill_chunk<M: QlpvModel + ?Sized>(
    model: &M,
    grid: &Grid,
    p0: &[f64],
    local: &[usize],
    local_sizes: &[usize],
    start: usize,
    dst: &mut [f64],
    entries: &[usize],
    all_entries: bool,
    pts: &mut Vec<f64>,
    vals: &mut Vec<f64>,
) -> Result<()> {
    let n = p0.len();
    let (_, cols) = model.shape();
    let e_all = model.shape().0 * cols;
    let g = entries.len();
    let cnt = dst.len() / g;
    pts.resize(cnt * n, 0.0);
    let mut idx = vec![0usize; local.len()];
    for j in 0..cnt {
        multi_index(start + j, local_sizes, &mut idx);
        let p = &mut pts[j * n..(j + 1) * n];
        for (d, s) in p.iter_mut().zip(p0) {
            *d = *s;
        }
        for (&k, &i) in local.iter().zip(&idx) {
            p[k] = grid.axis(k).points()[i];
        }
    }
    if all_entries {
        if let Err(source) = model.eval_batch(pts, dst) {
            return Err(batch_failure(model, pts, n, source));
        }
        if let Some(i) = dst.iter().position(|v| !v.is_finite()) {
            let (j, ei) = (i / e_all, i % e_all);
            return Err(CoreError::NonFiniteSample {
                point: pts[j * n..(j + 1) * n].to_vec(),
                row: ei / cols,
                col: ei % cols,
                value: dst[i],
            });
        }
        return Ok(());
    }
    vals.resize(cnt * e_all, 0.0);
    if let Err(source) = model.eval_batch(pts, vals) {
        return Err(batch_failure(model, pts, n, source));
    }
    {
        for j in 0..cnt {
            for (gi, &ei) in entries.iter().enumerate() {
                let v = vals[j * e_all + ei];
                if !v.is_finite() {
                    return Err(CoreError::NonFiniteSample {
                        point: pts[j * n..(j + 1) * n].to_vec(),
                        row: ei / cols,
                        col: ei % cols,
                        value: v,
                    });
                }
                dst[j * g + gi] = v;
            }
        }
    }
    Ok(())
}
