//! Pole regions (D-stability) for the decay-rate designs: where every frozen closed loop's
//! eigenvalues must lie, beyond Re z < −α.
//!
//! An LMI region D = {z ∈ ℂ : L + M z + Mᵀ z̄ ≺ 0} (Chilali & Gahinet, *H∞ design with pole
//! placement constraints: an LMI approach*, IEEE Trans. Autom. Control 41(3), 1996) contains the
//! spectrum of A whenever, for some X ≻ 0,
//!
//! ```text
//! L ⊗ X + M ⊗ (A X) + Mᵀ ⊗ (A X)ᵀ ≺ 0
//! ```
//! (Thm. 2.2). The regions offered, each convex and symmetric about the real axis, and their
//! (L, M):
//!
//! ```text
//! disk |z − c| < ρ:            L = [−ρ  −c; −c  −ρ],   M = [0 1; 0 0]
//! damping ≥ ζ (θ = acos ζ):    L = 0,                  M = [sin θ  cos θ; −cos θ  sin θ]
//! speed ≤ h (Re z > −h):       L = −2h,                M = −1
//! ```
//! With a common X their intersection is imposed block by block. For the polytopic closed loop
//! A_r X − B_r M_s the function is affine in A X, so the vertex-pair construction of the decay
//! condition carries over: Θ_rr ⪯ 0 and Θ_rs + Θ_sr ⪯ 0 (r < s), where the pair's constant term
//! is 2 L ⊗ X. Then every convex blend Σ_r Σ_s w_r w_s Θ_rs ⪯ 0, i.e. every frozen closed loop
//! A(w) − B(w) F(w) has its poles in D (Chilali, Gahinet & Apkarian 1999 use the same
//! construction for polytopic systems). For the observer the dual closed loop A_rᵀ − C_rᵀ K_rᵀ
//! has the eigenvalues of A_r − K_r C_r, and the regions are symmetric about the real axis, so
//! the same blocks apply.
//!
//! Strictness as for the decay blocks ([`crate::theorems`]): each block is solved with the
//! slack δ·(I ⊗ X) (δ the design's rate margin, doubled for pairs), so its eigenvalue check is
//! not on a boundary the solver cannot resolve.

use crate::error::{LmiError, Result};
use crate::expr::Expr;
use serde::{Deserialize, Serialize};

/// A disk of the complex plane centred on the real axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Disk {
    /// Its centre c (real; a stable disk has c < 0 and c + ρ ≤ 0).
    pub center: f64,
    /// Its radius ρ > 0.
    pub radius: f64,
}

/// Where the closed-loop poles must lie (the intersection of the regions that are set).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoleRegion {
    /// |z − c| < ρ: bounds both the speed and the oscillation of the poles.
    pub disk: Option<Disk>,
    /// A damping ratio ζ ∈ (0, 1]: every pole has Re z ≤ −ζ|z| (the sector |arg(−z)| < acos ζ).
    pub min_damping: Option<f64>,
    /// h > 0: every pole has Re z > −h — no pole faster than h, which keeps the gains moderate.
    pub max_speed: Option<f64>,
}

impl PoleRegion {
    /// Whether no region is set.
    pub fn is_empty(&self) -> bool {
        self.disk.is_none() && self.min_damping.is_none() && self.max_speed.is_none()
    }

    /// Checks the parameters.
    ///
    /// # Errors
    /// [`LmiError::InvalidSetting`] for a non-finite or non-positive radius or speed, or a
    /// damping ratio outside (0, 1].
    pub fn validate(&self) -> Result<()> {
        if let Some(d) = self.disk
            && !(d.center.is_finite() && d.radius.is_finite() && d.radius > 0.0)
        {
            return Err(LmiError::InvalidSetting {
                name: "pole_region.disk",
                reason: format!("needs a finite centre and radius > 0, got {d:?}"),
            });
        }
        if let Some(z) = self.min_damping
            && !(z > 0.0 && z <= 1.0)
        {
            return Err(LmiError::InvalidSetting { name: "pole_region.min_damping", reason: format!("must be in (0, 1], got {z}") });
        }
        if let Some(h) = self.max_speed
            && !(h.is_finite() && h > 0.0)
        {
            return Err(LmiError::InvalidSetting { name: "pole_region.max_speed", reason: format!("must be finite and > 0, got {h}") });
        }
        Ok(())
    }

    /// Whether z = re + i·im lies in the (open) region.
    pub fn contains(&self, re: f64, im: f64) -> bool {
        self.disk.is_none_or(|d| (re - d.center).hypot(im) < d.radius)
            && self.min_damping.is_none_or(|z| re < 0.0 && -re >= z * re.hypot(im))
            && self.max_speed.is_none_or(|h| re > -h)
    }

    /// The region's blocks (each ⪯ 0) for a closed-loop term `ax` = A X (for a pair: the sum of
    /// the two A X terms) with `weight` = 1 for a vertex and 2 for a pair, and the slack
    /// `margin`·weight·(I ⊗ X).
    pub(crate) fn blocks(&self, ax: &Expr, x: &Expr, weight: f64, margin: f64) -> Vec<(Expr, &'static str)> {
        let slack = x.scale(margin * weight);
        let mut out = Vec::new();
        if let Some(d) = self.disk {
            let diag = x.scale(-d.radius * weight).add(&slack);
            let off = x.scale(-d.center * weight).add(ax);
            out.push((Expr::block(&[vec![diag.clone(), off.clone()], vec![off.t(), diag]]), "disk"));
        }
        if let Some(z) = self.min_damping {
            let (s, c) = ((1.0 - z * z).max(0.0).sqrt(), z);
            // θ = acos ζ: sin θ = √(1 − ζ²), cos θ = ζ.
            let sym = ax.plus_t().scale(s).add(&slack);
            let skew = ax.sub(&ax.t()).scale(c);
            out.push((Expr::block(&[vec![sym.clone(), skew.clone()], vec![skew.t(), sym]]), "damping sector"));
        }
        if let Some(h) = self.max_speed {
            out.push((ax.plus_t().scale(-1.0).add(&x.scale(-2.0 * h * weight)).add(&slack), "speed bound"));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn membership_and_validation() {
        let r = PoleRegion { disk: Some(Disk { center: -3.0, radius: 2.0 }), min_damping: Some(0.5), max_speed: Some(4.5) };
        assert!(r.contains(-2.0, 0.5));
        assert!(!r.contains(-0.5, 0.0), "outside the disk");
        assert!(!r.contains(-1.5, 1.5 * 3f64.sqrt() + 0.01), "below the damping");
        assert!(!r.contains(-4.7, 0.0), "too fast");
        assert!(r.validate().is_ok() && PoleRegion::default().is_empty());
        for bad in [
            PoleRegion { min_damping: Some(1.5), ..Default::default() },
            PoleRegion { max_speed: Some(0.0), ..Default::default() },
            PoleRegion { disk: Some(Disk { center: f64::NAN, radius: 1.0 }), ..Default::default() },
        ] {
            assert!(matches!(bad.validate(), Err(LmiError::InvalidSetting { .. })), "{bad:?}");
        }
    }
}
