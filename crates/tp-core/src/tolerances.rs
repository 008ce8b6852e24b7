//! Named numerical tolerances (no magic numbers in the algorithms).

use serde::{Deserialize, Serialize};

/// Tolerances used by the transformation and the hulls. Every field is relative unless its
/// documentation says otherwise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tolerances {
    /// Exact-rank threshold: a singular value σᵢ of a mode counts as zero when
    /// σᵢ ≤ `rank` · σ₁ of that mode. Default 1e-11: far above the round-off floor of the
    /// streaming HOSVD (≈ `stream_drop`·√M) and far below any singular value a physical model
    /// carries (the wing's smallest kept ratio is ≈ 1e-4).
    pub rank: f64,
    /// Streaming HOSVD: a new slab's component outside the current basis is dropped when its
    /// Frobenius norm is ≤ `stream_drop` · ‖slab‖_F. The singular values computed this way differ
    /// from the full-array ones by at most `stream_drop`·√M·‖F‖_F (a backward-stable bound).
    pub stream_drop: f64,
    /// Sum-normalisation check of hull weights: |Σᵢ wᵢ − 1| ≤ `sn` at every grid point.
    pub sn: f64,
    /// Non-negativity check of hull weights: wᵢ ≥ −`nn` at every grid point.
    pub nn: f64,
    /// Affine pre-reduction of hulls: directions of the centred weights with σᵢ ≤ `affine`·‖U‖_F
    /// are dropped.
    pub affine: f64,
    /// Reconstruction of the continuous weights (eq. 10): the stacked basis must have
    /// σ_min ≥ `reconstruction` · σ_max.
    pub reconstruction: f64,
    /// A hull U = W·T is accepted when max |W·T − U| ≤ `hull_reconstruction` · max |U|.
    pub hull_reconstruction: f64,
    /// A detected dependency mask misses an entry when the HOSVD form differs from the model at
    /// a held-out grid point by more than its truncation bound plus `mask_check` · max |S|.
    pub mask_check: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            rank: 1e-11,
            stream_drop: 1e-14,
            sn: 1e-12,
            nn: 1e-12,
            affine: 1e-10,
            reconstruction: 1e-12,
            hull_reconstruction: 1e-9,
            mask_check: 1e-9,
        }
    }
}
