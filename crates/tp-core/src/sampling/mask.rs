//! Dependency detection by probing (TP Tool's `dep` found automatically): which parameters each
//! entry of S(p) depends on, from evaluations at seeded random points and on every face of Ω.
//! The mask type itself, [`DependencyMask`], is the model's property and lives in
//! [`crate::model`]; the transformation checks a detected mask on held-out grid points
//! ([`crate::hosvd()`]).

use super::eval_checked;
use crate::domain::Domain;
use crate::error::{CoreError, Result};
use crate::model::{DependencyMask, QlpvModel};
use crate::rng::SplitMix64;
use serde::{Deserialize, Serialize};

/// Settings of [`detect_dependencies`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProbeSettings {
    /// Number of random base points; at each one every parameter is moved to a new random value.
    /// Default 12.
    pub probes: usize,
    /// Seed of the probe points. Default 0.
    pub seed: u64,
    /// An entry changed when |ΔS| > `rel_tol`·(|S| + |S'|) + `abs_tol`. Defaults 1e-13, 1e-300.
    pub rel_tol: f64,
    /// See `rel_tol`.
    pub abs_tol: f64,
    /// Held-out grid points on which the transformation checks a detected mask (entries that
    /// miss there are widened to every parameter). Default 200.
    pub check_points: usize,
}

impl Default for ProbeSettings {
    fn default() -> Self {
        ProbeSettings { probes: 12, seed: 0, rel_tol: 1e-13, abs_tol: 1e-300, check_points: 200 }
    }
}

/// Finds which parameters each entry of S(p) depends on by probing: at seeded random points of Ω
/// and at one point on every face of Ω, each parameter in turn is moved to another random value
/// and the entries that change are marked. A dependency that shows on none of the probes is
/// missed; [`crate::hosvd()`] checks a detected mask on held-out grid points and widens the
/// entries that miss ([`crate::Hosvd::mask_widened`]).
///
/// # Errors
/// [`CoreError::Shape`] when Ω and the model disagree on N; model failures and non-finite values.
pub fn detect_dependencies<M: QlpvModel + ?Sized>(model: &M, domain: &Domain, settings: &ProbeSettings) -> Result<DependencyMask> {
    let n = model.nparams();
    if n != domain.dim() {
        return Err(CoreError::shape("model parameters vs domain axes", domain.dim(), n));
    }
    let (rows, cols) = model.shape();
    let e = rows * cols;
    let mut mask = DependencyMask::none(rows, cols, n)?;
    let mut rng = SplitMix64::new(settings.seed ^ 0x7470_6b69_745f_6d61);
    let mut base = vec![0.0; e];
    let mut moved = vec![0.0; e];
    // Random interior base points, then one on every face of Ω (a dependence that shows only near
    // a face, as in max(0, p₀ − 0.9)·p₁, is missed by interior points alone).
    let random = settings.probes.max(1);
    for probe in 0..random + 2 * n {
        let mut p: Vec<f64> = domain.intervals().iter().map(|iv| rng.range(iv.lower(), iv.upper())).collect();
        if probe >= random {
            let face = probe - random;
            let iv = domain.interval(face / 2);
            p[face / 2] = if face.is_multiple_of(2) { iv.lower() } else { iv.upper() };
        }
        eval_checked(model, &p, &mut base)?;
        for k in 0..n {
            let mut q = p.clone();
            let iv = domain.interval(k);
            q[k] = rng.range(iv.lower(), iv.upper());
            eval_checked(model, &q, &mut moved)?;
            for idx in 0..e {
                let (a, b) = (base[idx], moved[idx]);
                if (a - b).abs() > settings.rel_tol * (a.abs() + b.abs()) + settings.abs_tol {
                    mask.mark(idx, k);
                }
            }
        }
    }
    Ok(mask)
}
