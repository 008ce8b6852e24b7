//! State feedback with a parameter-dependent (fuzzy) Lyapunov function and bounded weight rates.
//!
//! One common quadratic Lyapunov function caps the decay rate a polytopic design can guarantee
//! (on the wing, at about 2.5 s⁻¹ whatever the hull). A Lyapunov function that moves with the
//! weights, V = xᵀ P(w) x with P(w) = Σ_l w̄_l P_l, can do better when the weights change slowly:
//! V̇ gains the term xᵀ Ṗ x = Σ_l ẇ̄_l xᵀ P_l x, which is bounded with |ẇ̄_l| ≤ φ_l
//! (tp-core's `TpModel::weight_rates` computes φ_l from the TP model and bounds on |ṗ|).
//!
//! **The conditions** are those of Mozelli, Palhares & Avellar (*A systematic approach to
//! improve multiple Lyapunov function stability and stabilization conditions for fuzzy
//! systems*, Information Sciences 179(8), 2009, stabilisation with R₁ = R, R₂ = μR), which build
//! on Tanaka, Hori & Wang (IEEE TFS 11(4), 2003), with a decay rate α. Derivation in brief:
//! V̇ + 2αV ≤ 0 along ẋ = A_cl(w)x, A_cl = Σ_i Σ_j w_i w_j (A_i − B_i F_j), is ξᵀQξ ≤ 0 for
//! ξ = (x, ẋ) with [A_cl −I]ξ = 0, Q = [Ṗ + 2αP, P; P, 0]. By Finsler's lemma it follows from
//! Q + R[A_cl −I] + (·)ᵀ ⪯ 0 with the multiplier R = (R₁; μR₁). With G = R₁⁻ᵀ, the congruence by
//! diag(G, G), P̃_l = GᵀP_lG, K̃_j = F_jG and the bound −Σ_l ẇ̄_l P̃_l ⪯ Σ_l φ_l(P̃_l + X̃)
//! (valid for any X̃ with P̃_l + X̃ ⪰ 0, since Σ_l ẇ̄_l = 0), it is implied by
//!
//! ```text
//! P̃_l ≻ 0,   P̃_l + X̃ ⪰ 0 (φ_l > 0),   Σ_i Σ_j w_i w_j Υ_ij ⪯ 0,   P̃_φ = Σ_l φ_l (P̃_l + X̃),
//! Υ_ij = [ P̃_φ + 2α P̃_(j) + N_ij + N_ijᵀ     P̃_(j) − G + μ N_ijᵀ ]      N_ij = A_i G − B_i K̃_j,
//!        [ P̃_(j) − Gᵀ + μ N_ij            −μ (G + Gᵀ)          ]      P̃_(j) = P̃_π(j),
//! ```
//! where π(j) is vertex j's Lyapunov weight. The double sum is relaxed as the decay designs'
//! ([`crate::relaxation`]: plain pairs Υ_ii ⪯ 0, Υ_ij + Υ_ji ⪯ 0, or Tuan's). The gains are
//! F_j = K̃_j G⁻¹ — a PDC law, blended by the model's own weights like every tpkit controller —
//! and P_l = G⁻ᵀ P̃_l G⁻¹. The LMIs are homogeneous, so P̃_l ⪰ I and G + Gᵀ ⪰ I normalise them.
//!
//! **Special cases.** One Lyapunov weight (π ≡ 0, φ = 0) is a common quadratic function in
//! Finsler form; as μ → 0 it tends to Tanaka–Wang's conditions with X = G. With φ = 0 (constant
//! parameters) the function is a free function of the weights.
//!
//! **What is guaranteed.** V decays like e^{−2αt} along every trajectory on which the weights
//! obey |ẇ̄_l| ≤ φ_l — a regional guarantee when the bounds come from |ṗ| bounds that hold only
//! in a region of the state space (see tp-core's `weight_rates`). The rate a solution proves is
//! computed from its matrices ([`certified_parameter_dependent_rate`]).
//!
//! μ (seconds, the Finsler multiplier's scale) is fixed per solve; [`max_parameter_dependent_rate`]
//! searches it on a grid.

use crate::error::{LmiError, Result};
use crate::expr::{Expr, MatVar, SymVar};
use crate::problem::LmiProblem;
use crate::relaxation::{PairConditions, Relaxation};
use crate::scaling::{Scaling, StateScaling};
use crate::solve::{LmiSettings, LmiSolution, LmiStatus, solve};
use crate::system::PolytopicSystem;
use crate::theorems::{ControllerDesign, default_rate_margin, spectral_abscissa, to_rows};
use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Mat, MatRef, Side};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// How the Lyapunov matrix depends on the weights: vertex r uses P_π(r), and the weight of P_l
/// (the sum of the weights of its vertices) changes at most at the rate φ_l.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LyapunovDependence {
    /// π(r) for every vertex r, in 0..L.
    pub assignment: Vec<usize>,
    /// φ_l ≥ 0 for l in 0..L, 1/s.
    pub rate_bounds: Vec<f64>,
}

impl LyapunovDependence {
    /// One common matrix for all `vertices` (a quadratic Lyapunov function).
    pub fn common(vertices: usize) -> Self {
        LyapunovDependence { assignment: vec![0; vertices], rate_bounds: vec![0.0] }
    }
    /// One matrix per vertex, with the vertex weights' rate bounds.
    pub fn per_vertex(rate_bounds: Vec<f64>) -> Self {
        LyapunovDependence { assignment: (0..rate_bounds.len()).collect(), rate_bounds }
    }
    /// The number L of Lyapunov matrices.
    pub fn groups(&self) -> usize {
        self.rate_bounds.len()
    }
    /// Checks the dependence against a system of `vertices` vertices.
    ///
    /// # Errors
    /// [`LmiError::Shape`] for an assignment of the wrong length, [`LmiError::InvalidSetting`]
    /// for an index out of range, a matrix no vertex uses, or a bound that is negative or not
    /// finite.
    pub fn validate(&self, vertices: usize) -> Result<()> {
        if self.assignment.len() != vertices {
            return Err(LmiError::shape("Lyapunov assignment", vertices, self.assignment.len()));
        }
        let l = self.groups();
        if let Some(&bad) = self.assignment.iter().find(|&&g| g >= l) {
            return Err(LmiError::InvalidSetting {
                name: "lyapunov",
                reason: format!("assignment names matrix {bad}, but there are {l} rate bounds"),
            });
        }
        if let Some(g) = (0..l).find(|g| !self.assignment.contains(g)) {
            return Err(LmiError::InvalidSetting { name: "lyapunov", reason: format!("no vertex uses Lyapunov matrix {g}") });
        }
        if let Some(&phi) = self.rate_bounds.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
            return Err(LmiError::InvalidSetting { name: "rate_bounds", reason: format!("must be finite and ≥ 0, got {phi}") });
        }
        Ok(())
    }
}

impl From<tp_core::WeightRates> for LyapunovDependence {
    fn from(w: tp_core::WeightRates) -> Self {
        LyapunovDependence { assignment: w.assignment, rate_bounds: w.bounds }
    }
}

/// Settings of [`parameter_dependent_state_feedback`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParameterDependentSettings {
    /// Decay rate α ≥ 0 claimed.
    pub decay_rate: f64,
    /// The rate margin δ: the LMIs are solved at α + δ. `None` = [`default_rate_margin`].
    pub rate_margin: Option<f64>,
    /// μ > 0, the Finsler multiplier's scale, s (a state scaling leaves it unchanged). Default
    /// 0.01.
    pub finsler: f64,
    /// Impose the pair conditions (default true).
    pub pairs: bool,
    /// How the pairs are written: plain or Tuan (the slack relaxation is not offered here).
    pub relaxation: Relaxation,
    /// State scaling (`Auto` equilibrates the vertex data; no continuation). Default `Auto`.
    pub scaling: Scaling,
    /// Solver settings.
    pub lmi: LmiSettings,
}

impl Default for ParameterDependentSettings {
    fn default() -> Self {
        ParameterDependentSettings {
            decay_rate: 0.0,
            rate_margin: None,
            finsler: DEFAULT_FINSLER,
            pairs: true,
            relaxation: Relaxation::Plain,
            scaling: Scaling::Auto,
            lmi: LmiSettings::default(),
        }
    }
}

/// The default μ of a single design, s.
const DEFAULT_FINSLER: f64 = 0.01;

impl ParameterDependentSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`LmiError::InvalidSetting`] naming the setting.
    pub fn validate(&self) -> Result<()> {
        let bad = |name, v: f64, what: &str| Err(LmiError::InvalidSetting { name, reason: format!("must be {what}, got {v}") });
        if !(self.decay_rate.is_finite() && self.decay_rate >= 0.0) {
            return bad("decay_rate", self.decay_rate, "finite and ≥ 0");
        }
        if let Some(d) = self.rate_margin
            && !(d.is_finite() && d >= 0.0)
        {
            return bad("rate_margin", d, "finite and ≥ 0");
        }
        if !(self.finsler.is_finite() && self.finsler > 0.0) {
            return bad("finsler", self.finsler, "finite and > 0");
        }
        self.pair_conditions().refuse_slack("parameter-dependent design")
    }
    fn effective_rate_margin(&self) -> f64 {
        self.rate_margin.unwrap_or_else(|| default_rate_margin(self.decay_rate))
    }
    fn pair_conditions(&self) -> PairConditions {
        PairConditions { pairs: self.pairs, relaxation: self.relaxation }
    }
}

/// The Lyapunov function of a parameter-dependent design, in the system's own coordinates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParameterDependentLyapunov {
    /// P_l (n × n, row-major rows): V = xᵀ(Σ_l w̄_l P_l)x.
    pub matrices: Vec<Vec<Vec<f64>>>,
    /// π(r) of every vertex.
    pub assignment: Vec<usize>,
    /// The rate bounds φ_l the design assumed.
    pub rate_bounds: Vec<f64>,
    /// The Finsler scale μ used, s.
    pub finsler: f64,
}

/// The matrices of a solution, in the coordinates the LMIs were solved in.
#[derive(Clone, Debug)]
pub struct ParameterDependentValues {
    /// P̃_l.
    pub p: Vec<Mat<f64>>,
    /// X̃ (zero when every φ_l is zero).
    pub x: Mat<f64>,
    /// G.
    pub g: Mat<f64>,
    /// K̃_j.
    pub k: Vec<Mat<f64>>,
}

/// The parts of one block, numerically: Y₁₁ without the α term, its α coefficient D, Y₁₂, Y₂₂.
struct NumericBlock {
    y11: Mat<f64>,
    d: Mat<f64>,
    y12: Mat<f64>,
    y22: Mat<f64>,
}

fn numeric_block(
    sys: &PolytopicSystem,
    dep: &LyapunovDependence,
    v: &ParameterDependentValues,
    pphi: &Mat<f64>,
    mu: f64,
    terms: &[(usize, usize, f64)],
) -> NumericBlock {
    let n = sys.nstates();
    let (mut y11, mut d, mut y12, mut y22) = (Mat::zeros(n, n), Mat::zeros(n, n), Mat::zeros(n, n), Mat::zeros(n, n));
    for &(i, j, c) in terms {
        let nij = sys.a(i) * &v.g - sys.b(i) * &v.k[j];
        let pj = &v.p[dep.assignment[j]];
        y11 += faer::Scale(c) * (pphi + &nij + nij.transpose());
        d += faer::Scale(2.0 * c) * pj;
        y12 += faer::Scale(c) * (pj - &v.g + faer::Scale(mu) * nij.transpose());
        y22 -= faer::Scale(c * mu) * (&v.g + v.g.transpose());
    }
    NumericBlock { y11, d, y12, y22 }
}

fn symmetric(m: MatRef<'_, f64>) -> Mat<f64> {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| 0.5 * (m[(i, j)] + m[(j, i)]))
}

/// The largest α for which the matrices `v` satisfy every block of the relaxed conditions
/// (computed exactly, by a Schur complement and a generalised eigenvalue per block), with X̃
/// first raised by the smallest multiple of I that makes P̃_l + X̃ ⪰ 0 hold exactly for every
/// weight that can move (φ_l > 0; the others have ẇ̄_l = 0 and need no such condition). −∞
/// when a P̃_l is not positive definite, G + Gᵀ is not, or a count is off.
pub fn certified_parameter_dependent_rate(
    sys: &PolytopicSystem,
    dep: &LyapunovDependence,
    finsler: f64,
    pc: PairConditions,
    v: &ParameterDependentValues,
) -> f64 {
    let n = sys.nstates();
    if v.p.len() != dep.groups() || v.k.len() != sys.len() || dep.assignment.len() != sys.len() {
        return f64::NEG_INFINITY;
    }
    let ps: Vec<Mat<f64>> = v.p.iter().map(|p| symmetric(p.as_ref())).collect();
    if ps.iter().any(|p| p.llt(Side::Lower).is_err()) {
        return f64::NEG_INFINITY;
    }
    // The smallest shift of X̃ that makes P̃_l + X̃ ⪰ 0 exactly for every l with φ_l > 0.
    let xs = symmetric(v.x.as_ref());
    let mut shift = 0.0f64;
    for (p, _) in ps.iter().zip(&dep.rate_bounds).filter(|(_, phi)| **phi > 0.0) {
        match (p + &xs).self_adjoint_eigenvalues(Side::Lower) {
            Ok(ev) => shift = shift.max(-ev[0]),
            Err(_) => return f64::NEG_INFINITY,
        }
    }
    let x = &xs + Mat::<f64>::identity(n, n) * faer::Scale(shift);
    let mut pphi = Mat::zeros(n, n);
    for (p, &phi) in ps.iter().zip(&dep.rate_bounds) {
        pphi += faer::Scale(phi) * (p + &x);
    }
    let vals = ParameterDependentValues { p: ps, x, g: v.g.clone(), k: v.k.clone() };
    let mut rate = f64::INFINITY;
    for (_, terms) in pc.double_sum_terms(sys.len()) {
        let b = numeric_block(sys, dep, &vals, &pphi, finsler, &terms);
        // Y(α) ⪯ 0 ⟺ Y₂₂ ≺ 0 and S₀ + αD ⪯ 0, S₀ = Y₁₁ − Y₁₂ Y₂₂⁻¹ Y₁₂ᵀ (Schur complement).
        let neg22 = symmetric((-&b.y22).as_ref());
        let Ok(llt22) = neg22.llt(Side::Lower) else {
            return f64::NEG_INFINITY;
        };
        // −Y₁₂ Y₂₂⁻¹ Y₁₂ᵀ = Y₁₂ (−Y₂₂)⁻¹ Y₁₂ᵀ.
        let sol = llt22.solve(b.y12.transpose());
        let s0 = symmetric((&b.y11 + &b.y12 * &sol).as_ref());
        let dsym = symmetric(b.d.as_ref());
        let Ok(llt) = dsym.llt(Side::Lower) else {
            return f64::NEG_INFINITY;
        };
        let mut linv = Mat::<f64>::identity(n, n);
        llt.L().solve_lower_triangular_in_place(linv.as_mut());
        let pencil = symmetric((-(&linv * &s0 * linv.transpose())).as_ref());
        match pencil.self_adjoint_eigenvalues(Side::Lower) {
            Ok(ev) => rate = rate.min(ev[0]),
            Err(_) => return f64::NEG_INFINITY,
        }
    }
    if rate.is_nan() { f64::NEG_INFINITY } else { rate }
}

/// Largest problem built, in pair blocks of 2n × 2n with their coefficient matrices (as
/// [`crate::problem::MAX_PROBLEM_BYTES`] for the others).
fn check_size(sys: &PolytopicSystem, dep: &LyapunovDependence, pc: PairConditions) -> Result<()> {
    let (n, m) = (sys.nstates() as f64, sys.ninputs() as f64);
    let blocks = (sys.len() + pc.block_count(sys.len())) as f64;
    // Each block involves at most three P̃, X̃, G and three K̃.
    let terms = 4.0 * n * (n + 1.0) / 2.0 + n * n + 3.0 * m * n + 1.0;
    let bytes = blocks * 8.0 * 4.0 * n * n * terms + dep.groups() as f64 * 8.0 * n * n * n * n;
    if bytes > crate::problem::MAX_PROBLEM_BYTES {
        return Err(LmiError::TooLarge { bytes, limit: crate::problem::MAX_PROBLEM_BYTES, blocks: blocks as usize });
    }
    Ok(())
}

/// A state-feedback design with a parameter-dependent Lyapunov function: u = −Σ_r w_r F_r x
/// with F_r from the conditions of the module doc, solved at α + δ and `Solved` only when its
/// matrices certify α ([`certified_parameter_dependent_rate`]). The result is a
/// [`ControllerDesign`] whose `x` is `None` and whose `parameter_dependent` holds P_l.
///
/// # Errors
/// Invalid settings or dependence, a too-large problem, solver set-up failures. Infeasibility
/// is `status`.
pub fn parameter_dependent_state_feedback(
    sys: &PolytopicSystem,
    dep: &LyapunovDependence,
    s: &ParameterDependentSettings,
) -> Result<ControllerDesign> {
    s.validate()?;
    dep.validate(sys.len())?;
    let pc = s.pair_conditions();
    check_size(sys, dep, pc)?;
    let scaling = match &s.scaling {
        Scaling::Off => StateScaling::identity(sys.nstates()),
        Scaling::Given(g) => g.clone(),
        Scaling::Auto => StateScaling::equilibrate(sys),
    };
    let scaled = scaling.apply(sys)?;
    let (n, m, rn) = (sys.nstates(), sys.ninputs(), sys.len());
    let delta = s.effective_rate_margin();
    let rate = s.decay_rate + delta;
    let mu = s.finsler;
    let mut prob = LmiProblem::new();
    let pv: Vec<SymVar> = (0..dep.groups()).map(|_| prob.sym_var(n)).collect();
    let moving = dep.rate_bounds.iter().any(|&phi| phi > 0.0);
    let xv = moving.then(|| prob.sym_var(n));
    let gv: MatVar = prob.mat_var(n, n);
    let kv: Vec<MatVar> = (0..rn).map(|_| prob.mat_var(m, n)).collect();
    let p: Vec<Expr> = pv.iter().map(|v| Expr::sym(*v)).collect();
    let g = Expr::mat(gv);
    let k: Vec<Expr> = kv.iter().map(|v| Expr::mat(*v)).collect();
    let mut pphi = Expr::zeros(n, n);
    if let Some(xv) = xv {
        // Only the weights that can move need P̃_l + X̃ ⪰ 0 (ẇ̄_l = 0 where φ_l = 0).
        let x = Expr::sym(xv);
        for (l, &phi) in dep.rate_bounds.iter().enumerate().filter(|(_, phi)| **phi > 0.0) {
            let sum = p[l].add(&x);
            prob.psd(sum.clone(), 0.0, format!("P̃_{l} + X̃ ⪰ 0"))?;
            pphi = pphi.add(&sum.scale(phi));
        }
    }
    for (l, pl) in p.iter().enumerate() {
        prob.psd(pl.sub(&Expr::identity(n, 1.0)), 0.0, format!("P̃_{l} ⪰ I"))?;
    }
    let ggt = g.plus_t();
    prob.psd(ggt.sub(&Expr::identity(n, 1.0)), 0.0, "G + Gᵀ ⪰ I")?;
    let nij = |i: usize, j: usize| g.lmul(scaled.a(i).as_ref()).sub(&k[j].lmul(scaled.b(i).as_ref()));
    for (label, terms) in pc.double_sum_terms(rn) {
        let (mut y11, mut y12, mut y22) = (Expr::zeros(n, n), Expr::zeros(n, n), Expr::zeros(n, n));
        for (i, j, c) in terms {
            let nn = nij(i, j);
            let pj = &p[dep.assignment[j]];
            y11 = y11.add(&pphi.add(&pj.scale(2.0 * rate)).add(&nn.plus_t()).scale(c));
            y12 = y12.add(&pj.sub(&g).add(&nn.t().scale(mu)).scale(c));
            y22 = y22.sub(&ggt.scale(c * mu));
        }
        let blk = Expr::block(&[vec![y11, y12.clone()], vec![y12.t(), y22]]);
        prob.nsd(blk, 0.0, format!("controller {label}"))?;
    }
    let solution = solve(&prob, &s.lmi)?;
    let x = &solution.x;
    let vals = ParameterDependentValues {
        p: pv.iter().map(|v| v.value(x)).collect(),
        x: xv.map_or_else(|| Mat::zeros(n, n), |v| v.value(x)),
        g: gv.value(x),
        k: kv.iter().map(|v| v.value(x)).collect(),
    };
    let returned_point = solution.status.is_feasible() || solution.status == LmiStatus::VerificationFailed;
    // Every block is covered by the certificate (the normalisations only fix the scale).
    let certified = returned_point.then(|| certified_parameter_dependent_rate(&scaled, dep, mu, pc, &vals));
    let certified_ok = certified.is_some_and(|c| c >= s.decay_rate);
    let status = match solution.status {
        LmiStatus::Solved | LmiStatus::SolvedInaccurate if !certified_ok => LmiStatus::VerificationFailed,
        LmiStatus::VerificationFailed if certified_ok => LmiStatus::SolvedInaccurate,
        st => st,
    };
    Ok(design(sys, dep, s, &scaling, &vals, status, certified, delta, solution))
}

/// The design in the system's own coordinates: F_r = s_u K̃_r G⁻¹ D⁻¹ and
/// P_l = D⁻¹ G⁻ᵀ P̃_l G⁻¹ D⁻¹.
#[allow(clippy::too_many_arguments)]
fn design(
    sys: &PolytopicSystem,
    dep: &LyapunovDependence,
    s: &ParameterDependentSettings,
    scaling: &StateScaling,
    v: &ParameterDependentValues,
    status: LmiStatus,
    certified: Option<f64>,
    delta: f64,
    solution: LmiSolution,
) -> ControllerDesign {
    let feasible = status.is_feasible();
    let d = &scaling.state;
    let (mut gains, mut lyapunov, mut abscissa) = (None, None, None);
    if feasible {
        let ginv = v.g.partial_piv_lu().inverse();
        let f: Vec<Mat<f64>> =
            v.k.iter()
                .map(|k| {
                    let fs = k * &ginv;
                    Mat::from_fn(fs.nrows(), fs.ncols(), |i, j| scaling.input * fs[(i, j)] / d[j])
                })
                .collect();
        let p: Vec<Vec<Vec<f64>>> =
            v.p.iter()
                .map(|pl| {
                    let ps = ginv.transpose() * pl * &ginv;
                    to_rows(Mat::from_fn(ps.nrows(), ps.ncols(), |i, j| 0.5 * (ps[(i, j)] + ps[(j, i)]) / (d[i] * d[j])).as_ref())
                })
                .collect();
        abscissa =
            Some((0..sys.len()).map(|r| spectral_abscissa((sys.a(r) - sys.b(r) * &f[r]).as_ref())).fold(f64::NEG_INFINITY, f64::max));
        gains = Some(f.iter().map(|m| to_rows(m.as_ref())).collect());
        lyapunov = Some(ParameterDependentLyapunov {
            matrices: p,
            assignment: dep.assignment.clone(),
            rate_bounds: dep.rate_bounds.clone(),
            finsler: s.finsler,
        });
    }
    ControllerDesign {
        status,
        decay_rate: s.decay_rate,
        rate_margin: delta,
        certified_decay_rate: certified,
        gains,
        x: None,
        input_bound: None,
        vertex_abscissa: abscissa,
        scaling: scaling.clone(),
        solves: 1,
        solution,
        parameter_dependent: lyapunov,
    }
}

/// Settings of [`max_parameter_dependent_rate`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParameterDependentSearch {
    /// The Finsler scales μ tried first, s. Default 10⁻⁴, 10⁻³, 10⁻², 10⁻¹, 1 (the smallest
    /// is close to the common quadratic conditions' limit μ → 0).
    pub finsler: Vec<f64>,
    /// Refine μ once around the best of the grid (the geometric midpoints to its neighbours).
    /// Default true.
    pub refine: bool,
    /// Tolerance of the rate, relative to max(1, rate). Default 10⁻³.
    pub tol: f64,
    /// Upper end of the search, s⁻¹. Default 10³.
    pub max_rate: f64,
    /// Clarabel solves allowed in all. Default 200.
    pub max_solves: usize,
}

impl Default for ParameterDependentSearch {
    fn default() -> Self {
        ParameterDependentSearch { finsler: vec![1e-4, 1e-3, 1e-2, 1e-1, 1.0], refine: true, tol: 1e-3, max_rate: 1e3, max_solves: 200 }
    }
}

/// What the search found with one μ.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FinslerRate {
    /// μ, s.
    pub finsler: f64,
    /// The largest verified rate found with it (`None`: none found).
    pub rate: Option<f64>,
    /// Whether its rate was searched to the tolerance; false when the search stopped because
    /// it could not beat the best rate of an earlier μ (then `rate` is at most that one).
    pub complete: bool,
    /// Solves spent on it.
    pub solves: usize,
}

/// What [`max_parameter_dependent_rate`] found.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[must_use = "the design may be infeasible: check `design`"]
pub struct ParameterDependentSearchReport {
    /// The largest verified rate over all μ (the claimed rate of `design`).
    pub rate: Option<f64>,
    /// The design at that rate (its `parameter_dependent.finsler` is the μ it used).
    pub design: Option<ControllerDesign>,
    /// Per μ, in the order tried.
    pub per_finsler: Vec<FinslerRate>,
    /// Clarabel solves in all.
    pub solves: usize,
    /// Seconds in all.
    pub seconds: f64,
}

/// The rate search with one μ: from 0 (or, to beat `floor`, from just above it), doubling until
/// infeasible, then bisection; every solved design's certificate raises the lower end.
fn search_one(
    sys: &PolytopicSystem,
    dep: &LyapunovDependence,
    base: &ParameterDependentSettings,
    search: &ParameterDependentSearch,
    mu: f64,
    floor: Option<f64>,
    budget: usize,
) -> Result<(Option<ControllerDesign>, FinslerRate)> {
    let at = |rate: f64| ParameterDependentSettings { decay_rate: rate, finsler: mu, ..base.clone() };
    let step = |lo: f64| search.tol * lo.max(1.0);
    let first_rate = floor.map_or(0.0, |b| (b + step(b)).min(search.max_rate));
    let first = parameter_dependent_state_feedback(sys, dep, &at(first_rate))?;
    let mut used = 1usize;
    if !first.status.is_feasible() {
        return Ok((None, FinslerRate { finsler: mu, rate: None, complete: floor.is_none(), solves: used }));
    }
    let mut lo = first.certified_decay_rate.unwrap_or(first_rate).max(first_rate);
    let mut found = first;
    let mut hi: Option<f64> = None;
    while used < budget {
        let probe = match hi {
            None => (2.0 * lo).max(lo + 1.0).min(search.max_rate),
            Some(h) => 0.5 * (lo + h),
        };
        if hi.is_some_and(|h| h - lo <= step(lo)) || probe <= lo {
            break;
        }
        let d = parameter_dependent_state_feedback(sys, dep, &at(probe))?;
        used += 1;
        if d.status.is_feasible() {
            lo = d.certified_decay_rate.unwrap_or(probe).max(probe);
            found = d;
        } else {
            hi = Some(probe);
        }
    }
    let rate = found.decay_rate;
    Ok((Some(found), FinslerRate { finsler: mu, rate: Some(rate), complete: true, solves: used }))
}

/// The largest decay rate with a parameter-dependent Lyapunov function: a rate search for the
/// first μ of the grid; for each later μ one solve just above the best rate so far decides
/// whether it can beat it (and only then its rate is searched); then, with `refine`, the same
/// for the geometric midpoints between the best μ and its neighbours in the grid. For a fixed μ
/// feasibility is monotone in α (the blocks only lose 2(α − α')P̃ ⪰ 0), so the bisection
/// brackets the rate.
///
/// # Errors
/// Those of [`parameter_dependent_state_feedback`]; [`LmiError::InvalidSetting`] for an empty
/// or non-positive μ list, a bad tolerance or rate cap.
pub fn max_parameter_dependent_rate(
    sys: &PolytopicSystem,
    dep: &LyapunovDependence,
    base: &ParameterDependentSettings,
    search: &ParameterDependentSearch,
) -> Result<ParameterDependentSearchReport> {
    if search.finsler.is_empty() || search.finsler.iter().any(|&m| !(m.is_finite() && m > 0.0)) {
        return Err(LmiError::InvalidSetting { name: "finsler", reason: format!("needs positive scales, got {:?}", search.finsler) });
    }
    if !(search.tol.is_finite() && search.tol > 0.0 && search.max_rate.is_finite() && search.max_rate > 0.0) {
        return Err(LmiError::InvalidSetting {
            name: "tol",
            reason: format!("tol and max_rate must be positive and finite, got {} and {}", search.tol, search.max_rate),
        });
    }
    let start = Instant::now();
    let mut solves = 0usize;
    let mut best: Option<ControllerDesign> = None;
    let mut per = Vec::new();
    let mut run = |mu: f64, best: &mut Option<ControllerDesign>, solves: &mut usize| -> Result<()> {
        if *solves >= search.max_solves {
            return Ok(());
        }
        let floor = best.as_ref().map(|b| b.decay_rate);
        let (d, fr) = search_one(sys, dep, base, search, mu, floor, search.max_solves - *solves)?;
        *solves += fr.solves;
        per.push(fr);
        if let Some(d) = d
            && best.as_ref().is_none_or(|b| d.decay_rate > b.decay_rate)
        {
            *best = Some(d);
        }
        Ok(())
    };
    for &mu in &search.finsler {
        run(mu, &mut best, &mut solves)?;
    }
    if search.refine
        && let Some(mu_best) = best.as_ref().and_then(|b| b.parameter_dependent.as_ref()).map(|p| p.finsler)
    {
        let mut grid = search.finsler.clone();
        grid.sort_by(f64::total_cmp);
        let k = grid.iter().position(|&m| m == mu_best).unwrap_or(0);
        let neighbours: Vec<f64> = [k.checked_sub(1), Some(k + 1)].into_iter().flatten().filter_map(|j| grid.get(j).copied()).collect();
        for m in neighbours {
            run((m * mu_best).sqrt(), &mut best, &mut solves)?;
        }
    }
    Ok(ParameterDependentSearchReport {
        rate: best.as_ref().map(|d| d.decay_rate),
        design: best,
        per_finsler: per,
        solves,
        seconds: start.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The certificate of a point built by hand: a scalar system ẋ = a x + b u with P̃ = p,
    /// G = g, K̃ = k, one matrix and φ = 0. Υ = [2αp + 2(ag − bk), p − g + μ(ag − bk);
    /// ·, −2μg]; its Schur complement gives α* = (−2ν − (p − g + μν)²/(2μg)) / (2p), ν = ag − bk.
    #[test]
    fn the_certificate_of_a_scalar_point_is_the_closed_form() {
        let sys = PolytopicSystem::new(
            vec![Mat::from_fn(1, 1, |_, _| 1.0)],
            vec![Mat::from_fn(1, 1, |_, _| 1.0)],
            vec![Mat::from_fn(1, 1, |_, _| 1.0)],
        )
        .unwrap();
        let (p, g, k, mu) = (2.0, 1.5, 6.0, 0.1);
        let v = ParameterDependentValues {
            p: vec![Mat::from_fn(1, 1, |_, _| p)],
            x: Mat::zeros(1, 1),
            g: Mat::from_fn(1, 1, |_, _| g),
            k: vec![Mat::from_fn(1, 1, |_, _| k)],
        };
        let nu = g - k;
        let expected = (-2.0 * nu - (p - g + mu * nu).powi(2) / (2.0 * mu * g)) / (2.0 * p);
        let got = certified_parameter_dependent_rate(&sys, &LyapunovDependence::common(1), mu, PairConditions::plain(true), &v);
        assert!((got - expected).abs() < 1e-12 * expected.abs().max(1.0), "{got} vs {expected}");
    }
}
