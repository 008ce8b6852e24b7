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
//! ```text
//! Liu & Zhang 2003:   Γ_rr ⪯ Z_rr,   Γ_rs + Γ_sr ⪯ Z_rs + Z_rsᵀ (r < s),   Z = [Z_rs] ⪯ 0
//! ```
//! (Liu & Zhang, *New approaches to H∞ controller designs based on fuzzy observers for T–S fuzzy
//! systems via LMI*, Automatica 39(9), 2003; Z_sr = Z_rsᵀ, Z_rr symmetric.) Sufficiency in one
//! line: Σ_r Σ_s w_r w_s Γ_rs = Σ_r w_r² Γ_rr + Σ_{r<s} w_r w_s (Γ_rs + Γ_sr)
//! ⪯ (w ⊗ I)ᵀ Z (w ⊗ I) ⪯ 0. Plain pairs are the special case Z_rr = Γ_rr, Z_rs = 0, so it is
//! never more conservative; it adds R(R+1)/2 matrix variables (R n(n+1)/2 + R(R−1)/2 n² scalars:
//! 4656 for the wing's 24 vertices of 4 states) and one Rn × Rn block (96 × 96). Its
//! certificate needs the slack matrices ([`crate::certificate::certified_decay_rate_slack`]).
//!
//! **Implied pairs.** When two vertices share their input matrix (B_r = B_s: the wing's B(p)
//! depends on the airspeed alone, so 84 of its 276 pairs do), the pair's block is the sum of the
//! two vertex blocks: Γ_rs + Γ_sr − Γ_rr − Γ_ss = −(B_r − B_s)(M_s − M_r) − (…)ᵀ = 0, so
//! Γ_rs + Γ_sr = Γ_rr + Γ_ss ⪯ 0 — and Tuan's block is (1 + 2/(R−1)) Γ_rr + Γ_ss ⪯ 0 likewise,
//! each with the α-coefficient of the sum. The decay designs therefore do not hand such blocks to
//! the solver (`PairConditions::decay_conditions` with the classes of
//! [`crate::PolytopicSystem::input_classes`]); the optimum is the same, and the certificates still
//! check every pair of the relaxation, so a pair whose input matrices agree only to
//! [`crate::SAME_INPUT_TOL`] is proved, not assumed. (Not for the slack relaxation: there the
//! pair block bounds Γ_rs + Γ_sr by Z_rs + Z_rsᵀ, which the vertex blocks do not imply.) For an
//! observer, the dual system's input matrices are C_rᵀ: with a constant C every pair is implied.
//!
//! Every block of either family is linear in α with the coefficient c·X (c = 2 for a vertex, 4 for
//! a plain pair, 4 + 4/(R−1) for a Tuan pair), which is what the certificates
//! ([`crate::certified_decay_rate_for`]) and the decay-rate search use.

use crate::expr::{Expr, MatVar, SymVar};
use crate::problem::LmiProblem;
use faer::Mat;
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
    /// Liu & Zhang (2003): slack matrices Z_rs with Γ_rr ⪯ Z_rr, Γ_rs + Γ_sr ⪯ Z_rs + Z_rsᵀ
    /// (r < s) and the Rn × Rn matrix (Z_rs) ⪯ 0 — never more conservative than plain pairs,
    /// at the price of R(R+1)/2 more n × n matrix variables and one Rn × Rn block.
    Slack,
}

tp_core::option_names!(Relaxation, "pair relaxation", { "plain" => Plain, "tuan" => Tuan, "slack" => Slack });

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
            Relaxation::Plain | Relaxation::Slack => (0..vertices)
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
                // The pairs and the one block of the slack matrices.
                Relaxation::Slack => vertices * (vertices - 1) / 2 + 1,
                Relaxation::Tuan => vertices * (vertices - 1),
            }
        }
    }
}

/// The terms (r, s, c_rs) of one block Σ c_rs Φ_rs of a relaxed double sum.
pub(crate) type DoubleSumTerms = Vec<(usize, usize, f64)>;

impl PairConditions {
    /// The blocks that imply Σ_r Σ_s w_r w_s Φ_rs ⪯ 0 for every convex w, for any ordered-pair
    /// matrix Φ_rs (the decay, H∞, H2 and invariance conditions alike): Φ_rr for every vertex,
    /// and per pair block of the relaxation Φ_rs + Φ_sr (+ (2/(R−1)) Φ_rr for Tuan's), each
    /// with its label. The slack relaxation needs its own variables and is built by
    /// [`PairConditions::decay_conditions`] only: see [`PairConditions::refuse_slack`].
    pub(crate) fn double_sum_terms(&self, vertices: usize) -> Vec<(String, DoubleSumTerms)> {
        let mut out: Vec<_> = (0..vertices).map(|r| (format!("vertex {r}"), vec![(r, r, 1.0)])).collect();
        for pb in self.blocks(vertices) {
            let mut t = vec![(pb.r, pb.s, 1.0), (pb.s, pb.r, 1.0)];
            if pb.diagonal_weight != 0.0 {
                t.push((pb.r, pb.r, pb.diagonal_weight));
            }
            out.push((pb.label(), t));
        }
        out
    }
    /// An error for the slack relaxation in a design that offers plain and Tuan pairs only.
    ///
    /// # Errors
    /// [`LmiError::InvalidSetting`] when the slack relaxation is asked for (with pairs on).
    pub(crate) fn refuse_slack(&self, design: &str) -> crate::error::Result<()> {
        if self.pairs && self.relaxation == Relaxation::Slack {
            return Err(crate::error::LmiError::InvalidSetting {
                name: "relaxation",
                reason: format!("the {design} offers \"plain\" and \"tuan\" pairs, not \"slack\" (decay-rate designs only)"),
            });
        }
        Ok(())
    }
}

/// The left-hand sides of a decay design's conditions, written once for every design that uses
/// them (the theorems and the decay-rate search).
pub(crate) struct DecayConditions {
    /// Γ_rr (− Z_rr with slack matrices), one per vertex.
    pub(crate) vertices: Vec<Expr>,
    /// Each pair block of the relaxation with its Γ sum (− (Z_rs + Z_rsᵀ) with slack matrices).
    pub(crate) pairs: Vec<(PairBlock, Expr)>,
    /// The slack matrices, when the relaxation has them (their block (Z_rs) ⪯ 0 is to be added).
    pub(crate) slack: Option<Slack>,
}

impl PairConditions {
    /// The conditions for Γ_rs = `g[r]` − `bm(r, s)` (g_r = A_r X + X A_rᵀ + 2αX, bm(r, s) =
    /// B_r M_s + M_sᵀ B_rᵀ), with the slack variables created in `prob` when needed. Pairs of one
    /// input class (`input_classes[r] == input_classes[s]`, see
    /// [`crate::PolytopicSystem::input_classes`]) are implied by their vertex blocks (module
    /// documentation) and left out, except under the slack relaxation.
    pub(crate) fn decay_conditions(
        &self,
        prob: &mut LmiProblem,
        n: usize,
        g: &[Expr],
        bm: &dyn Fn(usize, usize) -> Expr,
        input_classes: &[usize],
    ) -> DecayConditions {
        let rn = g.len();
        let slack = (self.pairs && self.relaxation == Relaxation::Slack && rn > 1).then(|| Slack::new(prob, rn, n));
        let vertices = (0..rn)
            .map(|r| {
                let blk = g[r].sub(&bm(r, r));
                if let Some(z) = &slack { blk.sub(&z.vertex(r)) } else { blk }
            })
            .collect();
        let implied = |pb: &PairBlock| slack.is_none() && input_classes.get(pb.r).is_some_and(|c| Some(c) == input_classes.get(pb.s));
        let pairs = self
            .blocks(rn)
            .into_iter()
            .filter(|pb| !implied(pb))
            .map(|pb| {
                let (r, q) = (pb.r, pb.s);
                let mut blk = g[r].add(&g[q]).sub(&bm(r, q)).sub(&bm(q, r));
                if pb.diagonal_weight != 0.0 {
                    blk = blk.add(&g[r].sub(&bm(r, r)).scale(pb.diagonal_weight));
                }
                if let Some(z) = &slack {
                    blk = blk.sub(&z.pair(r, q));
                }
                (pb, blk)
            })
            .collect();
        DecayConditions { vertices, pairs, slack }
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

/// The slack matrices of [`Relaxation::Slack`] as variables of a problem.
pub(crate) struct Slack {
    diag: Vec<SymVar>,
    off: Vec<MatVar>,
    n: usize,
}

/// Their values in a solution: Z_rr and Z_rs (r < s, row by row).
#[derive(Clone, Debug)]
pub struct SlackValues {
    /// Z_rr.
    pub diag: Vec<Mat<f64>>,
    /// Z_rs for r < s, row by row.
    pub off: Vec<Mat<f64>>,
}

/// Index of the pair (r, s), r < s, among R vertices in row order.
pub(crate) fn pair_index(r: usize, s: usize, vertices: usize) -> usize {
    r * (2 * vertices - r - 1) / 2 + (s - r - 1)
}

impl Slack {
    /// New slack variables for `vertices` vertex systems of `n` states.
    pub(crate) fn new(prob: &mut LmiProblem, vertices: usize, n: usize) -> Self {
        let diag = (0..vertices).map(|_| prob.sym_var(n)).collect();
        let off = (0..vertices * (vertices - 1) / 2).map(|_| prob.mat_var(n, n)).collect();
        Slack { diag, off, n }
    }
    /// Z_rr.
    pub(crate) fn vertex(&self, r: usize) -> Expr {
        Expr::sym(self.diag[r])
    }
    /// Z_rs + Z_rsᵀ (r < s).
    pub(crate) fn pair(&self, r: usize, s: usize) -> Expr {
        Expr::mat(self.off[pair_index(r, s, self.diag.len())]).plus_t()
    }
    /// The Rn × Rn matrix [Z_rs], built entry by entry (each entry is one variable).
    pub(crate) fn block(&self) -> Expr {
        let (rn, n) = (self.diag.len(), self.n);
        let k = rn * n;
        let mut terms: Vec<(usize, Mat<f64>)> = Vec::new();
        let mut unit = |var: usize, i: usize, j: usize| {
            let mut f = Mat::zeros(k, k);
            f[(i, j)] = 1.0;
            f[(j, i)] = 1.0;
            terms.push((var, f));
        };
        for (r, z) in self.diag.iter().enumerate() {
            for c in 0..n {
                for q in 0..=c {
                    unit(z.offset + crate::svec::svec_index(q, c), r * n + q, r * n + c);
                }
            }
        }
        for r in 0..rn {
            for s in r + 1..rn {
                let z = self.off[pair_index(r, s, rn)];
                for i in 0..n {
                    for j in 0..n {
                        unit(z.offset + i * n + j, r * n + i, s * n + j);
                    }
                }
            }
        }
        terms.sort_by_key(|t| t.0);
        Expr { c0: Mat::zeros(k, k), terms }
    }
    /// The values in a solution vector.
    pub(crate) fn values(&self, x: &[f64]) -> SlackValues {
        SlackValues { diag: self.diag.iter().map(|v| v.value(x)).collect(), off: self.off.iter().map(|v| v.value(x)).collect() }
    }
}
