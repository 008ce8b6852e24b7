//! Step 1–2 of the TP model transformation for expensive black boxes: the HOSVD-based canonical
//! form from a Tucker cross approximation of the sampled tensor, evaluating the model only on
//! chosen fibres instead of the whole grid.
//!
//! The sampled tensor S (M₁ × … × M_N × L, L = rows·cols) has multilinear rank (I₁, …, I_N) when
//! the TP form is exact. Its mode-n unfolding S₍ₙ₎ (Mₙ rows) then has an Iₙ-dimensional column
//! space, spanned by mode-n fibres — S at a fixed index of every other parameter, all Mₙ points
//! of parameter n, all L entries (one model evaluation per point gives the L entries together).
//! The method, after Oseledets, Savostyanov & Tyrtyshnikov (*Tucker dimensionality reduction of
//! three-dimensional arrays in linear time*, SIAM J. Matrix Anal. Appl. 30, 2008) and Caiafa &
//! Cichocki (*Generalizing the column–row matrix decomposition to multi-way arrays*, Linear
//! Algebra Appl. 433, 2010):
//!
//! 1. **Fibres.** Per sweep and mode n: the fibres at the cross of the other modes' pivots
//!    (every combination of their pivot indices) plus [`CrossSettings::random_fibres`] fibres at
//!    seeded random indices (which find directions the pivots do not yet see). All of a mode's
//!    fibres are kept; Uₙ is the left singular basis of their matrix, its rank chosen as the full
//!    path chooses it ([`crate::RankSelection`] on the fibre matrix's singular values).
//! 2. **Pivots.** Iₙ rows Pₙ of Uₙ of (locally) maximal volume (greedy pivoting, then the maxvol
//!    swaps of Goreinov et al.), so that Uₙ[Pₙ, :] is well conditioned.
//! 3. **Sweeps** repeat until no mode's rank changes and no new fibre adds a direction (the
//!    bases are then those of the sampled tensor when its ranks are exact), or
//!    [`CrossSettings::max_sweeps`].
//! 4. **Core.** With C = S[P₁, …, P_N, :] (∏ Iₙ evaluations), S = C ×ₙ (Uₙ Uₙ[Pₙ, :]⁻¹) holds
//!    exactly when every mode-n fibre lies in span Uₙ (interpolation on the pivots reproduces
//!    every vector of the span). The core in the orthonormal bases is G = C ×ₙ Uₙ[Pₙ, :]⁻¹;
//!    rotating each Uₙ by the left singular vectors of G₍ₙ₎ makes the form the HOSVD (paper
//!    eq. 9), with the mode-n singular values of S, since the other factors are orthonormal.
//! 5. **Check.** The form is compared with the model on seeded random grid points the method
//!    did not sample (a-posteriori; the method is exact only for exactly low ranks, a heuristic
//!    otherwise): the largest error, where, and the number of model evaluations are reported.

use crate::error::{CoreError, Result};
use crate::grid::Grid;
use crate::hosvd::{Hosvd, HosvdSettings, MaskUsed};
use crate::linalg::{fix_signs, thin_svd};
use crate::model::QlpvModel;
use crate::rng::SplitMix64;
use crate::sampling::{batch_failure, check_model_grid};
use crate::tensor::{mode_product, unfold};
use faer::Mat;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Settings of the cross approximation ([`hosvd_cross`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrossSettings {
    /// Fibres at random indices added per mode and sweep (rank discovery). Default 2.
    pub random_fibres: usize,
    /// Sweeps over the modes at most. Default 8.
    pub max_sweeps: usize,
    /// Held-out random grid points of the a-posteriori check (0 skips it). Default 500.
    pub check_points: usize,
    /// Seed of the random fibres and check points. Default 1.
    pub seed: u64,
}

impl Default for CrossSettings {
    fn default() -> Self {
        CrossSettings { random_fibres: 2, max_sweeps: 8, check_points: 500, seed: 1 }
    }
}

/// The a-posteriori check of a cross approximation on grid points it did not sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrossCheck {
    /// Points checked.
    pub points: usize,
    /// max over points and entries of |S_TP − S| (the TP form on the grid, no interpolation).
    pub max_abs_error: f64,
    /// mean over points of the largest entry error.
    pub mean_abs_error: f64,
    /// max |S| over the points: divide by it for a relative error.
    pub max_abs_model: f64,
    /// The parameter point of the largest error.
    pub worst_point: Vec<f64>,
    /// The entry (row, col) of the largest error.
    pub worst_entry: (usize, usize),
}

/// What a cross approximation sampled and how well it fits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrossReport {
    /// Model evaluations made (distinct grid points; the check's included).
    pub evaluations: u64,
    /// Points of the full grid (what the full path evaluates without a mask).
    pub grid_points: f64,
    /// Fibres sampled per mode.
    pub fibres: Vec<usize>,
    /// Sweeps made.
    pub sweeps: usize,
    /// The ranks after each sweep.
    pub rank_history: Vec<Vec<usize>>,
    /// Whether the sweeps stopped because nothing changed (else `max_sweeps` ended them).
    pub converged: bool,
    /// The a-posteriori check (None when `check_points` = 0).
    pub check: Option<CrossCheck>,
}

/// Points evaluated per model call.
const BATCH: usize = 4096;
/// Maxvol swaps are made while some |B_ij| exceeds this (Goreinov et al.'s 1 + δ).
const MAXVOL_GROWTH: f64 = 1.05;
/// Maxvol swaps at most per basis.
const MAXVOL_SWEEPS: usize = 100;

/// The model on grid points, each evaluated once (a cache keyed by the linear grid index).
struct Sampler<'m, M: QlpvModel + ?Sized> {
    model: &'m M,
    axes: Vec<Vec<f64>>,
    sizes: Vec<usize>,
    entries: usize,
    cache: HashMap<u64, usize>,
    store: Vec<f64>,
    progress: crate::progress::Counter,
    /// Evaluations allowed ([`HosvdSettings::max_samples`]).
    max_samples: u64,
}

impl<M: QlpvModel + ?Sized> Sampler<'_, M> {
    fn linear(&self, idx: &[usize]) -> u64 {
        idx.iter().zip(&self.sizes).fold(0u64, |acc, (&i, &m)| acc * m as u64 + i as u64)
    }
    /// Makes sure every multi-index of `points` is evaluated (in batches of [`BATCH`]).
    fn ensure(&mut self, points: &[Vec<usize>]) -> Result<()> {
        let n = self.sizes.len();
        let mut missing: Vec<(u64, &Vec<usize>)> = Vec::new();
        let mut seen = std::collections::HashSet::new();
        for idx in points {
            let key = self.linear(idx);
            if !self.cache.contains_key(&key) && seen.insert(key) {
                missing.push((key, idx));
            }
        }
        let after = self.cache.len() as u64 + missing.len() as u64;
        if after > self.max_samples {
            return Err(CoreError::InvalidSetting {
                name: "max_samples",
                reason: format!(
                    "the cross approximation would evaluate the model {after} times (limit {}; {} made so far): raise `max_samples`, or coarsen the grid",
                    self.max_samples,
                    self.cache.len()
                ),
            });
        }
        for chunk in missing.chunks(BATCH) {
            if crate::interrupt::requested() {
                return Err(CoreError::Interrupted);
            }
            let pts: Vec<f64> = chunk.iter().flat_map(|(_, idx)| idx.iter().enumerate().map(|(k, &i)| self.axes[k][i])).collect();
            let mut out = vec![0.0; chunk.len() * self.entries];
            if let Err(e) = self.model.eval_batch(&pts, &mut out) {
                return Err(batch_failure(self.model, &pts, n, e));
            }
            let cols = self.model.shape().1;
            if let Some(i) = out.iter().position(|v| !v.is_finite()) {
                let (pt, e) = (i / self.entries, i % self.entries);
                return Err(CoreError::NonFiniteSample {
                    point: pts[pt * n..(pt + 1) * n].to_vec(),
                    row: e / cols,
                    col: e % cols,
                    value: out[i],
                });
            }
            for (j, (key, _)) in chunk.iter().enumerate() {
                self.cache.insert(*key, self.store.len() / self.entries);
                self.store.extend_from_slice(&out[j * self.entries..(j + 1) * self.entries]);
            }
            self.progress.add(chunk.len() as u64);
        }
        Ok(())
    }
    /// The L entries at a multi-index evaluated before.
    fn at(&self, idx: &[usize]) -> &[f64] {
        let row = self.cache[&self.linear(idx)];
        &self.store[row * self.entries..(row + 1) * self.entries]
    }
    fn evaluations(&self) -> u64 {
        self.cache.len() as u64
    }
}

/// One mode's fibres and basis.
struct ModeState {
    /// The other modes' indices of each fibre (this mode's entry unused), deduplicated.
    fibres: Vec<Vec<usize>>,
    keys: std::collections::HashSet<Vec<usize>>,
    /// Mₙ × (fibres·L): every fibre's values, fibre after fibre.
    matrix: Mat<f64>,
    basis: Mat<f64>,
    singular: Vec<f64>,
    pivots: Vec<usize>,
}

/// Rows of `u` (M × r) whose r × r submatrix has (locally) maximal volume: greedy pivoting on
/// the residual row norms, then swaps while some entry of U·U[P]⁻¹ exceeds [`MAXVOL_GROWTH`].
fn maxvol(u: &Mat<f64>) -> Vec<usize> {
    let (m, r) = (u.nrows(), u.ncols());
    let mut res = u.clone();
    let mut piv = Vec::with_capacity(r);
    for _ in 0..r {
        let norm = |i: usize| (0..r).map(|j| res[(i, j)] * res[(i, j)]).sum::<f64>();
        let best = (0..m).filter(|i| !piv.contains(i)).max_by(|&a, &b| norm(a).total_cmp(&norm(b))).unwrap_or(0);
        let nb = norm(best).sqrt();
        piv.push(best);
        if nb == 0.0 {
            continue;
        }
        let q: Vec<f64> = (0..r).map(|j| res[(best, j)] / nb).collect();
        for i in 0..m {
            let d: f64 = (0..r).map(|j| res[(i, j)] * q[j]).sum();
            for j in 0..r {
                res[(i, j)] -= d * q[j];
            }
        }
    }
    for _ in 0..MAXVOL_SWEEPS {
        let sub = Mat::from_fn(r, r, |a, b| u[(piv[a], b)]);
        let Ok((inv, rank)) = crate::linalg::pinv(sub.as_ref(), 1e-14) else { break };
        if rank < r {
            break;
        }
        let b = u * &inv;
        let (mut bi, mut bj, mut bv) = (0, 0, 0.0);
        for i in 0..m {
            for j in 0..r {
                if b[(i, j)].abs() > bv {
                    (bi, bj, bv) = (i, j, b[(i, j)].abs());
                }
            }
        }
        if bv <= MAXVOL_GROWTH {
            break;
        }
        piv[bj] = bi;
    }
    piv
}

/// Every combination of the other modes' pivots for mode n's fibres.
fn pivot_cross(states: &[ModeState], n: usize) -> Vec<Vec<usize>> {
    let mut out = vec![vec![0; states.len()]];
    for (k, s) in states.iter().enumerate() {
        if k == n {
            continue;
        }
        out = out
            .into_iter()
            .flat_map(|t| s.pivots.iter().map(move |&p| (t.clone(), p)))
            .map(|(mut t, p)| {
                t[k] = p;
                t
            })
            .collect();
    }
    out
}

/// The HOSVD-based canonical form of `model` on `grid` from a Tucker cross approximation (see the
/// module documentation), and what it sampled. The ranks follow `settings.ranks` applied to each
/// mode's fibre matrix; the mask settings do not apply (no entry is sampled on a sub-grid);
/// `settings.max_samples` bounds the evaluations (the check's included).
/// `singular_values` lists the kept values only (the discarded ones are not observed).
///
/// # Errors
/// [`CoreError::InvalidSetting`] (also when the evaluations would exceed `max_samples`), model
/// failures and non-finite samples (with their point),
/// [`CoreError::Interrupted`], [`CoreError::NoConvergence`] of an SVD.
pub fn hosvd_cross<M: QlpvModel + ?Sized>(
    model: &M,
    grid: &Grid,
    settings: &HosvdSettings,
    cross: &CrossSettings,
) -> Result<(Hosvd, CrossReport)> {
    check_model_grid(model, grid)?;
    let n = grid.dim();
    settings.validate(n)?;
    if cross.max_sweeps == 0 {
        return Err(CoreError::InvalidSetting { name: "cross.max_sweeps", reason: "must be at least 1".into() });
    }
    let (rows, cols) = model.shape();
    let entries = rows * cols;
    let sizes = grid.sizes();
    let mut sampler = Sampler {
        model,
        axes: grid.axes().iter().map(|a| a.points().to_vec()).collect(),
        sizes: sizes.clone(),
        entries,
        cache: HashMap::new(),
        store: Vec::new(),
        progress: crate::progress::Counter::new("cross sampling", "points", None),
        max_samples: settings.max_samples,
    };
    let mut rng = SplitMix64::new(cross.seed);
    let mut random_index = |m: usize| ((rng.uniform() * m as f64) as usize).min(m - 1);
    let mut states: Vec<ModeState> = sizes
        .iter()
        .map(|&m| ModeState {
            fibres: Vec::new(),
            keys: Default::default(),
            matrix: Mat::zeros(m, 0),
            basis: Mat::zeros(m, 0),
            singular: Vec::new(),
            pivots: vec![random_index(m)],
        })
        .collect();
    let (mut history, mut converged, mut sweeps) = (Vec::new(), false, 0);
    while sweeps < cross.max_sweeps {
        sweeps += 1;
        let mut changed = false;
        for mode in 0..n {
            let mut new: Vec<Vec<usize>> = pivot_cross(&states, mode);
            for _ in 0..cross.random_fibres {
                new.push((0..n).map(|k| if k == mode { 0 } else { random_index(sizes[k]) }).collect());
            }
            new.retain(|t| !states[mode].keys.contains(t));
            new.sort();
            new.dedup();
            if new.is_empty() {
                continue;
            }
            let points: Vec<Vec<usize>> = new
                .iter()
                .flat_map(|t| {
                    (0..sizes[mode]).map(move |i| {
                        let mut idx = t.clone();
                        idx[mode] = i;
                        idx
                    })
                })
                .collect();
            sampler.ensure(&points)?;
            let st = &mut states[mode];
            let (m, old) = (sizes[mode], st.matrix.ncols());
            let mut matrix = Mat::zeros(m, old + new.len() * entries);
            matrix.as_mut().subcols_mut(0, old).copy_from(st.matrix.as_ref());
            for (f, t) in new.iter().enumerate() {
                let mut idx = t.clone();
                for i in 0..m {
                    idx[mode] = i;
                    let v = sampler.at(&idx);
                    for e in 0..entries {
                        matrix[(i, old + f * entries + e)] = v[e];
                    }
                }
            }
            let svd = thin_svd(matrix.as_ref(), "SVD of a cross fibre matrix")?;
            let s: Vec<f64> = (0..svd.S().column_vector().nrows()).map(|i| svd.S().column_vector()[i]).collect();
            let r = crate::hosvd::select_rank(mode, &s, m, &settings.ranks, &settings.tolerances, settings.reject_saturated_rank)?;
            changed |= r != st.basis.ncols();
            st.basis = svd.U().subcols(0, r).to_owned();
            st.singular = s;
            st.pivots = maxvol(&st.basis);
            st.matrix = matrix;
            for t in new {
                st.keys.insert(t.clone());
                st.fibres.push(t);
            }
        }
        history.push(states.iter().map(|s| s.basis.ncols()).collect::<Vec<_>>());
        // A sweep that changed no rank after the first: the new fibres added no direction.
        if !changed && sweeps > 1 {
            converged = true;
            break;
        }
    }
    let ranks: Vec<usize> = states.iter().map(|s| s.basis.ncols()).collect();
    // The core at the pivots: C = S[P₁, …, P_N, :], then G = C ×ₙ Uₙ[Pₙ, :]⁻¹.
    let mut core_points = vec![Vec::new()];
    for s in &states {
        core_points =
            core_points.into_iter().flat_map(|t: Vec<usize>| s.pivots.iter().map(move |&p| [t.clone(), vec![p]].concat())).collect();
    }
    sampler.ensure(&core_points)?;
    let mut core: Vec<f64> = core_points.iter().flat_map(|idx| sampler.at(idx).to_vec()).collect();
    let mut shape: Vec<usize> = ranks.clone();
    shape.push(entries);
    let mut us: Vec<Mat<f64>> = Vec::with_capacity(n);
    for (mode, s) in states.iter().enumerate() {
        let r = ranks[mode];
        let sub = Mat::from_fn(r, r, |a, b| s.basis[(s.pivots[a], b)]);
        let (inv, rank) = crate::linalg::pinv(sub.as_ref(), 1e-14)?;
        if rank < r {
            return Err(CoreError::NoConvergence { what: "the cross pivots (a singular pivot submatrix)" });
        }
        core = mode_product(&core, &shape, mode, inv.as_ref());
        us.push(s.basis.clone());
    }
    // The HOSVD: rotate each mode by the left singular vectors of the core's unfolding.
    let mut sv = Vec::with_capacity(n);
    for mode in 0..n {
        let g = unfold(&core, &shape, mode);
        let svd = thin_svd(g.as_ref(), "SVD of a cross core unfolding")?;
        let s = svd.S().column_vector();
        sv.push((0..s.nrows().min(ranks[mode])).map(|i| s[i]).collect::<Vec<_>>());
        let mut u = crate::linalg::mul(us[mode].as_ref(), svd.U().subcols(0, ranks[mode]));
        let signs = fix_signs(u.as_mut());
        let v = Mat::from_fn(ranks[mode], ranks[mode], |a, b| svd.U()[(b, a)] * signs[a]);
        core = mode_product(&core, &shape, mode, v.as_ref());
        us[mode] = u;
    }
    let hosvd = Hosvd {
        shape: (rows, cols),
        singular_values: sv,
        ranks,
        u: us,
        core,
        mask_used: MaskUsed::Cross,
        groups: 1,
        dropped_norm: 0.0,
        mask_widened: Vec::new(),
        tolerances: settings.tolerances,
    };
    let check = if cross.check_points > 0 { Some(check(&mut sampler, &hosvd, grid, cross)?) } else { None };
    sampler.progress.finish();
    let report = CrossReport {
        evaluations: sampler.evaluations(),
        grid_points: sizes.iter().map(|&m| m as f64).product(),
        fibres: states.iter().map(|s| s.fibres.len()).collect(),
        sweeps,
        rank_history: history,
        converged,
        check,
    };
    Ok((hosvd, report))
}

/// The form against the model on seeded random grid points not sampled before.
fn check<M: QlpvModel + ?Sized>(sampler: &mut Sampler<'_, M>, h: &Hosvd, grid: &Grid, cross: &CrossSettings) -> Result<CrossCheck> {
    let sizes = grid.sizes();
    let total: f64 = sizes.iter().map(|&m| m as f64).product();
    let mut rng = SplitMix64::new(cross.seed ^ 0x9E37_79B9_7F4A_7C15);
    let mut points = Vec::new();
    let mut keys = std::collections::HashSet::new();
    let wanted = (cross.check_points as f64).min(total - sampler.evaluations() as f64).max(0.0) as usize;
    let mut tries = 0;
    while points.len() < wanted && tries < 20 * wanted + 100 {
        tries += 1;
        let idx: Vec<usize> = sizes.iter().map(|&m| ((rng.uniform() * m as f64) as usize).min(m - 1)).collect();
        let key = sampler.linear(&idx);
        if !sampler.cache.contains_key(&key) && keys.insert(key) {
            points.push(idx);
        }
    }
    sampler.ensure(&points)?;
    let cols = h.shape.1;
    let (mut worst, mut sum, mut peak, mut where_, mut entry) = (0.0f64, 0.0, 0.0f64, Vec::new(), (0, 0));
    for idx in &points {
        let exact = sampler.at(idx);
        let approx = reconstruct(h, idx);
        let mut local = 0.0f64;
        for (e, (a, b)) in approx.iter().zip(exact).enumerate() {
            let d = (a - b).abs();
            peak = peak.max(b.abs());
            if d > local {
                local = d;
            }
            if d > worst {
                worst = d;
                where_ = idx.iter().enumerate().map(|(k, &i)| grid.axis(k).points()[i]).collect();
                entry = (e / cols, e % cols);
            }
        }
        sum += local;
    }
    Ok(CrossCheck {
        points: points.len(),
        max_abs_error: worst,
        mean_abs_error: if points.is_empty() { 0.0 } else { sum / points.len() as f64 },
        max_abs_model: peak,
        worst_point: where_,
        worst_entry: entry,
    })
}

/// The form's entries at a grid multi-index: G ×ₙ Uₙ[iₙ, :].
fn reconstruct(h: &Hosvd, idx: &[usize]) -> Vec<f64> {
    let mut data = h.core.clone();
    let mut shape: Vec<usize> = h.ranks.clone();
    shape.push(h.shape.0 * h.shape.1);
    for (mode, &i) in idx.iter().enumerate() {
        let row = Mat::from_fn(1, h.ranks[mode], |_, b| h.u[mode][(i, b)]);
        data = mode_product(&data, &shape, mode, row.as_ref());
        shape[mode] = 1;
    }
    data
}
