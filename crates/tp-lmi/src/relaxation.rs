//! How the vertex-pair conditions of a polytopic design are written: relaxed pair conditions.
//!
//! A condition Σ_r Σ_s w_r w_s Γ_rs ≺ 0 for every convex w (the closed loop Σ_r w_r A_r −
//! Σ_r w_r B_r Σ_s w_s F_s blended in the Lyapunov inequality; Γ_rs = A_r X + X A_rᵀ − B_r M_s −
//! M_sᵀ B_rᵀ + 2αX for the decay-rate design) is implied by finitely many LMIs in several ways:
//!
//! ```text
//! Plain (Tanaka & Wang 2001, Thm. 2.2):   Γ_rr ⪯ 0 (all r),   Γ_rs + Γ_sr ⪯ 0 (r < s)
//! Tuan et al. 2001, Thm. 2.2:             Γ_rr ⪯ 0 (all r),
//!                                         (2/(R−1)) Γ_rr + Γ_rs + Γ_sr ⪯ 0 (all r ≠ s)
//! ```
//! (Tuan, Apkarian, Narikiyo & Yamamoto, *Parameterized linear matrix inequality techniques in
//! fuzzy control system design*, IEEE Trans. Fuzzy Syst. 9(2), 2001.) Tuan's conditions add no
//! variable and are never more conservative than the plain ones: if Γ_rr ⪯ 0 and
//! Γ_rs + Γ_sr ⪯ 0 then (2/(R−1))Γ_rr + Γ_rs + Γ_sr ⪯ 0 too. That they imply the blended
//! condition for every convex w is Tuan et al.'s Theorem 2.2 (tp-lmi's tests check it on sampled
//! weights).
//! The price is R(R−1) pair blocks instead of R(R−1)/2 (552 instead of 276 for the wing's 24
//! vertices).
//!
//! Every block of either family is linear in α with the coefficient c·X (c = 2 for a vertex, 4 for
//! a plain pair, 4 + 4/(R−1) for a Tuan pair), which is what the certificates
//! ([`crate::certified_decay_rate_for`]) and the decay-rate search use.

use serde::{Deserialize, Serialize};

/// Which pair conditions a design imposes (with its `pairs` on).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Relaxation {
    /// Tanaka–Wang: Γ_rs + Γ_sr ⪯ 0 for r < s. (Default.)
    #[default]
    Plain,
    /// Tuan et al. (2001): (2/(R−1)) Γ_rr + Γ_rs + Γ_sr ⪯ 0 for r ≠ s — no new variables,
    /// never more conservative, twice the pair blocks.
    Tuan,
}

tp_core::option_names!(Relaxation, "pair relaxation", { "plain" => Plain, "tuan" => Tuan });

/// The conditions of a design: whether pairs are imposed, and how.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PairConditions {
    /// Impose pair conditions at all (without them the guarantee needs a common B).
    pub pairs: bool,
    /// How.
    pub relaxation: Relaxation,
}

impl PairConditions {
    /// Plain pairs (the default of every design) or none.
    pub fn plain(pairs: bool) -> Self {
        PairConditions { pairs, relaxation: Relaxation::Plain }
    }
    /// The pair blocks over `vertices` vertex systems.
    pub(crate) fn blocks(&self, vertices: usize) -> Vec<PairBlock> {
        if !self.pairs || vertices < 2 {
            return Vec::new();
        }
        match self.relaxation {
            Relaxation::Plain => (0..vertices)
                .flat_map(|r| (r + 1..vertices).map(move |s| PairBlock { r, s, diagonal_weight: 0.0, rate_coefficient: 4.0 }))
                .collect(),
            Relaxation::Tuan => {
                let w = 2.0 / (vertices as f64 - 1.0);
                (0..vertices)
                    .flat_map(|r| {
                        (0..vertices).filter(move |&s| s != r).map(move |s| PairBlock {
                            r,
                            s,
                            diagonal_weight: w,
                            rate_coefficient: 4.0 + 2.0 * w,
                        })
                    })
                    .collect()
            }
        }
    }
    /// The number of pair blocks over `vertices` vertex systems.
    pub fn block_count(&self, vertices: usize) -> usize {
        if !self.pairs || vertices < 2 {
            0
        } else {
            match self.relaxation {
                Relaxation::Plain => vertices * (vertices - 1) / 2,
                Relaxation::Tuan => vertices * (vertices - 1),
            }
        }
    }
}

/// One pair block: `diagonal_weight`·Γ_rr + Γ_rs + Γ_sr ⪯ 0, whose α-term is
/// `rate_coefficient`·α·X.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PairBlock {
    pub(crate) r: usize,
    pub(crate) s: usize,
    pub(crate) diagonal_weight: f64,
    pub(crate) rate_coefficient: f64,
}

impl PairBlock {
    /// The block's label.
    pub(crate) fn label(&self) -> String {
        if self.diagonal_weight == 0.0 { format!("pair ({}, {})", self.r, self.s) } else { format!("Tuan pair ({}, {})", self.r, self.s) }
    }
}
