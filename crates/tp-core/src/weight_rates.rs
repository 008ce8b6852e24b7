//! Bounds on how fast the weighting functions of a TP model can change: the rate bounds
//! |ẇ| ≤ φ that a parameter-dependent (fuzzy) Lyapunov function needs (Tanaka, Hori & Wang,
//! *A multiple Lyapunov function approach to stabilization of fuzzy control systems*, IEEE TFS
//! 11(4), 2003; Mozelli, Palhares & Avellar, *Information Sciences* 179(8), 2009).
//!
//! A Lyapunov function V = xᵀ(Σ_l w̄_l(p) P_l)x may depend on a chosen set S of the parameter
//! modes only. Its weights are the products of the one-variable weights of those modes,
//!
//! ```text
//! w̄_l(p) = Π_{n∈S} w_{n,i_n}(p_n),        l = the C-order index of (i_n)_{n∈S},
//! ```
//! which is also Σ_r w_r(p) over the vertices r whose multi-index agrees with l on S (the other
//! modes' weights sum to one). Along a trajectory, ẇ̄_l = Σ_{n∈S} w'_{n,i_n}(p_n) ṗ_n
//! Π_{m∈S∖n} w_{m,i_m}(p_m), so with user bounds |ṗ_n| ≤ ρ_n
//!
//! ```text
//! |ẇ̄_l| ≤ φ_l = Σ_{n∈S} ρ_n · max|w'_{n,i_n}| · Π_{m∈S∖n} max|w_{m,i_m}|.
//! ```
//! tpkit evaluates the weights by linear interpolation between grid points
//! ([`TpModel::weights_at`]), so w'_{n,i} is the divided difference of each grid cell and the
//! maximum over the cells is exact for the weights a controller uses, not an estimate.
//!
//! **Where ρ comes from.** A parameter held constant in a run (the wing's airspeed U) has ρ = 0
//! and makes the Lyapunov function depend on it at no cost. A parameter that is a state, like
//! the wing's pitch α, has |ṗ| = |α̇|, bounded by Ω when α̇ is also a scheduling state (|α̇| ≤
//! 2.5 rad/s on the paper's Ω). When the parameter's derivative is itself a derivative of the
//! dynamics (the wing's ḣ and α̇, whose rates are the accelerations ḧ, α̈), bound
//! |row_k(A(p)x + B(p)u)| over the region the trajectories stay in and the input bound the
//! design keeps — an invariant set inside Ω (tp-lmi's invariant ellipsoids) is such a region. The guarantee of a design with these bounds holds only while they hold: it is a
//! local (regional) guarantee, and tpkit reports the bounds it was given beside it.

use crate::error::{CoreError, Result};
use crate::tensor::multi_index;
use crate::tp_model::TpModel;

/// A mode's weights count as sum-normalised when every grid row sums to 1 within this.
const SN_TOL: f64 = 1e-9;

/// The Lyapunov weights of a set of modes and the bounds on their rates.
#[derive(Clone, Debug, PartialEq)]
pub struct WeightRates {
    /// The modes S the Lyapunov function depends on (increasing).
    pub modes: Vec<usize>,
    /// For every vertex r of the TP model (C order), the index l of its Lyapunov weight.
    pub assignment: Vec<usize>,
    /// φ_l ≥ 0: |d w̄_l/dt| ≤ φ_l for every l (the product of the chosen modes' ranks of them).
    pub bounds: Vec<f64>,
}

impl TpModel {
    /// The Lyapunov weights w̄_l over the modes `modes` and the bounds φ_l on their rates, given
    /// |ṗ_n| ≤ `parameter_rates[n]` (one per parameter; entries of modes not in `modes` are not
    /// read, and may be ∞).
    ///
    /// # Errors
    /// [`CoreError::Shape`] for a rate vector of the wrong length, [`CoreError::InvalidSetting`]
    /// for a mode out of range or repeated, a rate of a chosen mode that is negative or not
    /// finite, or weights that are not sum-normalised (the Lyapunov weights would not sum to
    /// one: apply a hull first).
    pub fn weight_rates(&self, modes: &[usize], parameter_rates: &[f64]) -> Result<WeightRates> {
        let nm = self.grid.dim();
        if parameter_rates.len() != nm {
            return Err(CoreError::shape("parameter rate bounds", nm, parameter_rates.len()));
        }
        let mut modes = modes.to_vec();
        modes.sort_unstable();
        if let Some(&bad) = modes.iter().find(|&&n| n >= nm) {
            return Err(CoreError::InvalidSetting { name: "modes", reason: format!("mode {bad} does not exist (the model has {nm})") });
        }
        if modes.windows(2).any(|w| w[0] == w[1]) {
            return Err(CoreError::InvalidSetting { name: "modes", reason: format!("modes repeat: {modes:?}") });
        }
        for n in 0..nm {
            let w = &self.weights[n];
            if let Some(i) = (0..w.nrows()).find(|&i| ((0..w.ncols()).map(|j| w[(i, j)]).sum::<f64>() - 1.0).abs() > SN_TOL) {
                return Err(CoreError::InvalidSetting {
                    name: "weights",
                    reason: format!("mode {n} is not sum-normalised (grid row {i}): apply a convex hull (SN/NN) first"),
                });
            }
        }
        for &n in &modes {
            let r = parameter_rates[n];
            if !(r.is_finite() && r >= 0.0) {
                return Err(CoreError::InvalidSetting {
                    name: "parameter_rates",
                    reason: format!("the rate bound of parameter {n} must be finite and ≥ 0, got {r}"),
                });
            }
        }
        // Per chosen mode and weight: the largest |slope| over the grid cells and the largest |w|.
        let (slopes, peaks): (Vec<Vec<f64>>, Vec<Vec<f64>>) = modes
            .iter()
            .map(|&n| {
                let (w, x) = (&self.weights[n], self.grid.axis(n).points());
                let slope = (0..w.ncols())
                    .map(|j| (0..w.nrows() - 1).map(|i| ((w[(i + 1, j)] - w[(i, j)]) / (x[i + 1] - x[i])).abs()).fold(0.0, f64::max))
                    .collect();
                let peak = (0..w.ncols()).map(|j| (0..w.nrows()).map(|i| w[(i, j)].abs()).fold(0.0, f64::max)).collect();
                (slope, peak)
            })
            .unzip();
        let sub: Vec<usize> = modes.iter().map(|&n| self.weights[n].ncols()).collect();
        let groups: usize = sub.iter().product();
        let mut idx = vec![0; sub.len()];
        let bounds = (0..groups)
            .map(|l| {
                multi_index(l, &sub, &mut idx);
                (0..modes.len())
                    .map(|a| {
                        let others: f64 = (0..modes.len()).filter(|&b| b != a).map(|b| peaks[b][idx[b]]).product();
                        parameter_rates[modes[a]] * slopes[a][idx[a]] * others
                    })
                    .fold(0.0, |acc, t| acc + t)
            })
            .collect();
        let ranks = self.ranks();
        let mut full = vec![0; nm];
        let assignment = (0..self.vertex_count())
            .map(|v| {
                multi_index(v, &ranks, &mut full);
                modes.iter().zip(&sub).fold(0, |l, (&n, &k)| l * k + full[n])
            })
            .collect();
        Ok(WeightRates { modes, assignment, bounds })
    }
}
