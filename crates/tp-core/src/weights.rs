//! The exact continuous weighting functions of the TP model transformation (paper eq. 10),
//! reconstructed from the original model at any point of Ω. The interpolated weights are
//! [`TpModel::weights_at`]; these are their exact counterpart, used for off-grid accuracy and
//! for scheduling a controller without interpolation error.

use crate::error::{CoreError, Result};
use crate::model::QlpvModel;
use crate::sampling::eval_checked;
use crate::tp_model::{OutOfDomain, TpModel};
use faer::Mat;

/// A mode's weights count as sum-normalised (and get the SN row in eq. 10) when every row sums to
/// 1 within this: loose enough for any hull's round-off, far tighter than a non-SN basis misses.
const SN_DETECT_TOL: f64 = 1e-9;
/// Where the fixed grid lines of eq. (10) are taken, as fractions of each axis (added one by one
/// until the stacked basis has full rank): the ends first, then ever finer interior points.
const LINE_FRACTIONS: [f64; 9] = [0.0, 1.0, 0.5, 1.0 / 3.0, 2.0 / 3.0, 0.25, 0.75, 1.0 / 6.0, 5.0 / 6.0];

/// Evaluator of the continuous weighting functions of eq. (10):
/// wₙ(pₙ) = (S(x))₍₃₎ · ((𝒮 ⊠_{k≠n} w_{k}(g_{k,iₖ}))₍ₙ₎)⁺,
/// where x has pₙ in place n and grid values elsewhere. One fixed grid line is often not enough
/// (the slice can be rank deficient), so several grid lines are stacked; when the mode's weights
/// are sum-normalised, the SN row Σwᵢ = 1 is appended, which fixes the weights even when the
/// vertex systems of that mode are linearly dependent (r + 1 vertices of an r-dimensional set).
pub struct ExactWeights<'m, M: QlpvModel + ?Sized> {
    tp: &'m TpModel,
    model: &'m M,
    /// Per mode: the grid-line points (fixed parameters) and the pseudo-inverse (K·e + sn) × Iₙ.
    lines: Vec<Vec<Vec<f64>>>,
    pinvs: Vec<Mat<f64>>,
    sn: Vec<bool>,
}

impl<'m, M: QlpvModel + ?Sized> ExactWeights<'m, M> {
    pub(crate) fn new(tp: &'m TpModel, model: &'m M) -> Result<Self> {
        let grid = &tp.grid;
        let nm = grid.dim();
        if model.nparams() != nm || model.shape() != tp.shape {
            return Err(CoreError::shape(
                "model vs TP model (N, rows, cols)",
                format!("{:?}", (nm, tp.shape)),
                format!("{:?}", (model.nparams(), model.shape())),
            ));
        }
        let e = tp.shape.0 * tp.shape.1;
        let tol = &tp.tolerances;
        let ranks = tp.ranks();
        let mut lines = Vec::with_capacity(nm);
        let mut pinvs = Vec::with_capacity(nm);
        let mut sn = Vec::with_capacity(nm);
        for n in 0..nm {
            let w = &tp.weights[n];
            let is_sn = (0..w.nrows()).all(|i| ((0..w.ncols()).map(|j| w[(i, j)]).sum::<f64>() - 1.0).abs() <= SN_DETECT_TOL);
            sn.push(is_sn);
            let fracs = LINE_FRACTIONS;
            let mut chosen: Vec<Vec<usize>> = Vec::new();
            let mut ok = None;
            for (step, f) in fracs.iter().enumerate() {
                let li: Vec<usize> = (0..nm).map(|k| ((grid.axis(k).len() - 1) as f64 * f).round() as usize).collect();
                chosen.push(li);
                if step < 1 && nm > 1 {
                    continue;
                }
                // B: Iₙ × (K·e [+1]).
                let kk = chosen.len();
                let extra = usize::from(is_sn);
                let b = Mat::from_fn(ranks[n], kk * e + extra, |i, col| {
                    if col == kk * e {
                        return 1.0;
                    }
                    let (line, ent) = (col / e, col % e);
                    let mut ws: Vec<Vec<f64>> = (0..nm)
                        .map(|k| {
                            let row = chosen[line][k];
                            (0..ranks[k]).map(|j| tp.weights[k][(row, j)]).collect()
                        })
                        .collect();
                    ws[n] = (0..ranks[n]).map(|j| if j == i { 1.0 } else { 0.0 }).collect();
                    let mut out = vec![0.0; e];
                    tp.combine(&ws, &mut out).expect("shapes checked");
                    out[ent]
                });
                let (p, rank) = crate::linalg::pinv(b.as_ref(), tol.reconstruction)?;
                if rank == ranks[n] {
                    ok = Some(p);
                    break;
                }
            }
            let Some(p) = ok else {
                return Err(CoreError::WeightReconstruction {
                    mode: n,
                    reason: "the vertex systems restricted to the chosen grid lines are rank deficient".into(),
                });
            };
            lines.push(chosen.iter().map(|li| (0..nm).map(|k| grid.axis(k).points()[li[k]]).collect()).collect());
            pinvs.push(p);
        }
        Ok(ExactWeights { tp, model, lines, pinvs, sn })
    }

    /// The exact weights of every mode at p (eq. 10).
    ///
    /// # Errors
    /// [`CoreError::Shape`], [`CoreError::OutOfDomain`], model failures.
    pub fn at(&self, p: &[f64], ood: OutOfDomain) -> Result<Vec<Vec<f64>>> {
        let q = if ood == OutOfDomain::Clamp {
            self.tp.prepare_point(p, ood)?
        } else {
            self.tp.grid.domain().check_point(p)?;
            p.to_vec()
        };
        let e = self.tp.shape.0 * self.tp.shape.1;
        let mut buf = vec![0.0; e];
        let mut out = Vec::with_capacity(q.len());
        for n in 0..q.len() {
            let kk = self.lines[n].len();
            let extra = usize::from(self.sn[n]);
            let mut y = vec![0.0; kk * e + extra];
            for (l, line) in self.lines[n].iter().enumerate() {
                let mut x = line.clone();
                x[n] = q[n];
                eval_checked(self.model, &x, &mut buf)?;
                y[l * e..(l + 1) * e].copy_from_slice(&buf);
            }
            if extra == 1 {
                y[kk * e] = 1.0;
            }
            let pinv = &self.pinvs[n];
            out.push((0..pinv.ncols()).map(|j| (0..pinv.nrows()).map(|i| y[i] * pinv[(i, j)]).sum()).collect());
        }
        Ok(out)
    }

    /// S(p) with exact weights, row-major into `out`.
    pub fn eval_into(&self, p: &[f64], ood: OutOfDomain, out: &mut [f64]) -> Result<()> {
        let w = self.at(p, ood)?;
        self.tp.combine(&w, out)
    }
}
