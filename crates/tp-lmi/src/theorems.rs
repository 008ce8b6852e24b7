//! Synthesis theorems on polytopic (TP) models, after Tanaka & Wang (2001), as used in the paper's
//! Theorem 1 (§5.3). The paper's typeset third inequality has a typo; the standard form is used:
//!
//! ```text
//! controller, for all r:        A_r X + X A_rᵀ − B_r M_r − M_rᵀ B_rᵀ + 2α X ≺ 0
//! controller, for all r < s:    A_r X + X A_rᵀ + A_s X + X A_sᵀ
//!                                 − B_r M_s − M_sᵀ B_rᵀ − B_s M_r − M_rᵀ B_sᵀ + 4α X ⪯ 0
//! observer, for all r:          A_rᵀ P + P A_r − C_rᵀ N_rᵀ − N_r C_r + 2α P ≺ 0
//! observer, for all r < s:      A_rᵀ P + P A_r + A_sᵀ P + P A_s
//!                                 − N_r C_s − C_sᵀ N_rᵀ − N_s C_r − C_rᵀ N_sᵀ + 4α P ⪯ 0
//! gains:                        F_r = M_r X⁻¹,  K_r = P⁻¹ N_r        (u = −F(p) x̂)
//! input bound ‖u‖ ≤ μ if ‖x(0)‖ ≤ φ:   φ² I ⪯ X,  [X  M_rᵀ; M_r  μ² I] ⪰ 0
//! output bound ‖y‖ ≤ λ:                 φ² I ⪯ X,  [X  X C_rᵀ; C_r X  λ² I] ⪰ 0
//! ```
//! (X is the paper's P₁, P its P₂.) The controller and observer LMIs share no variable: Theorem 1 is
//! two independent problems, and [`output_feedback`] solves them as such. The observer problem is
//! the controller problem of the dual system (A_rᵀ, C_rᵀ) with N_r = M̃_rᵀ.
//!
//! **Strictness without absolute margins.** A design claimed for the rate α is solved at the rate
//! α + δ (δ = [`ControllerSettings::rate_margin`], by default [`default_rate_margin`]) with
//! non-strict blocks. At α every decay block then has the slack 2δX ≻ 0 (4δX for pairs), which
//! is relative to X and so independent of the problem's units: the optimum of an objective (the
//! smallest input bound, say) pushes blocks onto their boundary at α + δ, never at α. The claim is
//! checked by [`crate::certified_decay_rate`], the rate the returned (X, M) proves on its own; the design
//! is `Solved` only when that rate is at least α.
//!
//! **Scaling.** By default ([`Scaling::Auto`]) the vertex systems are equilibrated by an exact
//! power-of-two similarity before they reach Clarabel, and a doubtful verdict (an inaccurate or
//! plain infeasibility certificate, a failed verification, a solver failure) is retried once the
//! scaling has been taken from the Lyapunov matrix of a solved lower rate (see [`crate::scaling`]).
//!
//! The number of pair LMIs is R(R−1)/2 (276 for the wing's 24 vertices); each pair block is built
//! from per-vertex terms computed once, so assembly is linear in the number of blocks.

use crate::certificate::{certified_decay_rate_for, certified_decay_rate_slack};
use crate::error::{LmiError, Result};
use crate::expr::Expr;
use crate::pole_region::PoleRegion;
use crate::problem::{LmiProblem, MAX_PROBLEM_BYTES};
use crate::relaxation::{PairConditions, Relaxation};
use crate::scaling::{Scaling, StateScaling};
use crate::solve::{LmiSettings, LmiSolution, LmiStatus, solve};
use crate::system::PolytopicSystem;
use faer::linalg::solvers::DenseSolveCore;
use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};

/// Which half of an observer-based design a result belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum DesignPart {
    /// The state-feedback gains F_r (LMIs in X = P₁, M_r).
    Controller,
    /// The observer gains K_r (LMIs in P = P₂, N_r).
    Observer,
}

tp_core::option_names!(DesignPart, "design part", { "controller" => Controller, "observer" => Observer });

/// The default rate margin δ(α) = 2.5·10⁻⁴ + 10⁻⁴·α (s⁻¹): the LMIs of a design claimed for α
/// are solved at α + δ(α). It is far below any rate a user would tell apart, and far above the
/// solver's accuracy relative to X (≈ 10⁻⁸).
pub fn default_rate_margin(rate: f64) -> f64 {
    RATE_MARGIN_ABS + RATE_MARGIN_REL * rate
}
/// Absolute part of [`default_rate_margin`], s⁻¹.
const RATE_MARGIN_ABS: f64 = 2.5e-4;
/// Relative part of [`default_rate_margin`].
const RATE_MARGIN_REL: f64 = 1e-4;
/// Largest R·n of the slack relaxation's block (Z_rs): its PSD cone of that size makes a dense
/// block of R·n(R·n + 1)/2 rows in Clarabel's KKT system (1176 at 48; the wing's 96 gives 4656,
/// about 3·10¹⁰ flops per factorisation).
pub const MAX_SLACK_BLOCK: usize = 48;
/// Halvings of the rate tried at most when looking for a solvable lower rate to rescale from.
const CONTINUATION_HALVINGS: usize = 6;

/// What the controller LMIs optimise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub enum ControllerObjective {
    /// Feasibility only, normalised by X ⪰ I (or φ² I ⪯ X when a state bound is set). (Default.)
    #[default]
    Feasibility,
    /// Minimise the input bound μ (with ‖x(0)‖ ≤ `initial_state_bound`): gives moderate gains.
    MinInputBound,
}

tp_core::option_names!(ControllerObjective, "controller objective", {
    "feasibility" => Feasibility,
    "min_input" => MinInputBound,
});

/// Settings of the decay-rate state-feedback (controller) LMIs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerSettings {
    /// Decay rate α ≥ 0 claimed for the design.
    pub decay_rate: f64,
    /// An extra absolute margin ε of the vertex blocks (… ⪯ −ε I). Default 0: strictness comes
    /// from the rate margin.
    pub strict_margin: f64,
    /// The rate margin δ: the LMIs are solved at α + δ. `None` (default) = [`default_rate_margin`].
    pub rate_margin: Option<f64>,
    /// Include the pair conditions r < s (default true). Without them the guarantee holds only
    /// when every vertex has the same input matrix B.
    pub pairs: bool,
    /// How the pair conditions are written ([`Relaxation`], default plain Tanaka–Wang).
    #[serde(default)]
    pub relaxation: Relaxation,
    /// Where every frozen closed loop's poles must lie besides Re z < −α ([`PoleRegion`]:
    /// disk, damping sector, speed bound). Default none.
    #[serde(default)]
    pub pole_region: PoleRegion,
    /// Objective. Default [`ControllerObjective::Feasibility`].
    pub objective: ControllerObjective,
    /// φ: a bound on ‖x(0)‖, used by the input/output constraints (φ² I ⪯ X).
    pub initial_state_bound: Option<f64>,
    /// μ: a fixed input bound ‖u(t)‖ ≤ μ (needs φ).
    pub input_bound: Option<f64>,
    /// λ: a fixed output bound ‖y(t)‖ ≤ λ (needs φ).
    pub output_bound: Option<f64>,
    /// State scaling. Default [`Scaling::Auto`].
    pub scaling: Scaling,
    /// Solver settings.
    pub lmi: LmiSettings,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        ControllerSettings {
            decay_rate: 0.0,
            strict_margin: 0.0,
            rate_margin: None,
            pairs: true,
            relaxation: Relaxation::Plain,
            pole_region: PoleRegion::default(),
            objective: ControllerObjective::Feasibility,
            initial_state_bound: None,
            input_bound: None,
            output_bound: None,
            scaling: Scaling::Auto,
            lmi: LmiSettings::default(),
        }
    }
}

fn check_rate(name: &'static str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(LmiError::InvalidSetting { name, reason: format!("must be finite and ≥ 0, got {v}") })
    }
}

impl ControllerSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`LmiError::InvalidSetting`] naming the setting.
    pub fn validate(&self) -> Result<()> {
        check_rate("decay_rate", self.decay_rate)?;
        check_rate("strict_margin", self.strict_margin)?;
        self.pole_region.validate()?;
        if let Some(d) = self.rate_margin {
            check_rate("rate_margin", d)?;
        }
        let needs_phi = self.objective == ControllerObjective::MinInputBound || self.input_bound.is_some() || self.output_bound.is_some();
        match self.initial_state_bound {
            Some(phi) if !(phi.is_finite() && phi > 0.0) => {
                Err(LmiError::InvalidSetting { name: "initial_state_bound", reason: format!("must be positive, got {phi}") })
            }
            None if needs_phi => Err(LmiError::InvalidSetting {
                name: "initial_state_bound",
                reason: "input/output bounds need φ, a bound on ‖x(0)‖".into(),
            }),
            _ => {
                for (name, v) in [("input_bound", self.input_bound), ("output_bound", self.output_bound)] {
                    if let Some(v) = v
                        && !(v.is_finite() && v > 0.0)
                    {
                        return Err(LmiError::InvalidSetting { name, reason: format!("must be positive, got {v}") });
                    }
                }
                Ok(())
            }
        }
    }
    /// The rate margin δ in force at the claimed rate.
    pub fn effective_rate_margin(&self) -> f64 {
        self.rate_margin.unwrap_or_else(|| default_rate_margin(self.decay_rate))
    }
    /// The pair conditions in force (controller).
    pub fn pair_conditions(&self) -> PairConditions {
        PairConditions { pairs: self.pairs, relaxation: self.relaxation }
    }
}

/// What the observer LMIs optimise.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum ObserverObjective {
    /// Feasibility only, normalised by P ⪰ I. Gains can be large.
    Feasibility,
    /// Minimise κ with P ⪰ I and [P N_r; N_rᵀ κ² I] ⪰ 0, so ‖K_r‖ ≤ κ: moderate gains. (Default.)
    #[default]
    MinGain,
}

tp_core::option_names!(ObserverObjective, "observer objective", { "feasibility" => Feasibility, "min_gain" => MinGain });

/// Settings of the decay-rate observer LMIs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObserverSettings {
    /// Decay rate α ≥ 0 of the estimation error claimed for the design.
    pub decay_rate: f64,
    /// Objective. Default [`ObserverObjective::MinGain`].
    pub objective: ObserverObjective,
    /// An extra absolute margin of the vertex blocks. Default 0.
    pub strict_margin: f64,
    /// The rate margin δ (see [`ControllerSettings::rate_margin`]). Default `None`.
    pub rate_margin: Option<f64>,
    /// Include the pair conditions (default true).
    pub pairs: bool,
    /// How the pair conditions are written (default plain).
    #[serde(default)]
    pub relaxation: Relaxation,
    /// Where the estimation error's poles (those of every frozen A(w) − K(w) C(w)) must lie
    /// besides Re z < −α. Default none.
    #[serde(default)]
    pub pole_region: PoleRegion,
    /// State scaling. Default [`Scaling::Auto`].
    pub scaling: Scaling,
    /// Solver settings.
    pub lmi: LmiSettings,
}

impl Default for ObserverSettings {
    fn default() -> Self {
        ObserverSettings {
            decay_rate: 0.0,
            objective: ObserverObjective::MinGain,
            strict_margin: 0.0,
            rate_margin: None,
            pairs: true,
            relaxation: Relaxation::Plain,
            pole_region: PoleRegion::default(),
            scaling: Scaling::Auto,
            lmi: LmiSettings::default(),
        }
    }
}

impl ObserverSettings {
    /// The pair conditions in force.
    pub fn pair_conditions(&self) -> PairConditions {
        PairConditions { pairs: self.pairs, relaxation: self.relaxation }
    }
    /// The equivalent state-feedback settings of the dual system: the gain bound κ is the dual's
    /// input bound with φ = 1 (P ⪰ I bounds ‖K_r‖ = ‖P⁻¹N_r‖ ≤ ‖P^{-1/2}‖·κ ≤ κ).
    fn dual(&self) -> ControllerSettings {
        let (objective, phi) = match self.objective {
            ObserverObjective::Feasibility => (ControllerObjective::Feasibility, None),
            ObserverObjective::MinGain => (ControllerObjective::MinInputBound, Some(1.0)),
        };
        ControllerSettings {
            decay_rate: self.decay_rate,
            strict_margin: self.strict_margin,
            rate_margin: self.rate_margin,
            pairs: self.pairs,
            relaxation: self.relaxation,
            pole_region: self.pole_region,
            objective,
            initial_state_bound: phi,
            input_bound: None,
            output_bound: None,
            scaling: self.scaling.clone(),
            lmi: self.lmi.clone(),
        }
    }
}

/// The observer's settings as the dual system's state-feedback settings.
pub(crate) fn observer_dual_settings(os: &ObserverSettings) -> ControllerSettings {
    os.dual()
}

/// A state-feedback design u = −Σ w_r F_r x.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[must_use = "the LMIs may be infeasible: check `status`"]
pub struct ControllerDesign {
    /// Outcome (gains are present only when feasible).
    pub status: LmiStatus,
    /// Decay rate α claimed (the LMIs were solved at α + `rate_margin`).
    pub decay_rate: f64,
    /// The rate margin δ used.
    pub rate_margin: f64,
    /// The rate the returned X and M_r certify ([`crate::certified_decay_rate`]); ≥ α when feasible.
    pub certified_decay_rate: Option<f64>,
    /// Vertex gains F_r (m × n), row-major nested vectors.
    pub gains: Option<Vec<Vec<Vec<f64>>>>,
    /// X = P₁ (n × n): V = xᵀX⁻¹x. `None` for a parameter-dependent design (its Lyapunov
    /// matrices are in `parameter_dependent`).
    pub x: Option<Vec<Vec<f64>>>,
    /// The optimised input bound μ (for [`ControllerObjective::MinInputBound`]).
    pub input_bound: Option<f64>,
    /// max over vertices of the spectral abscissa of A_r − B_r F_r (≤ −α when feasible).
    pub vertex_abscissa: Option<f64>,
    /// The state scaling of the solve that produced this design.
    pub scaling: StateScaling,
    /// Clarabel solves made for it (more than one after a rescaled retry).
    pub solves: usize,
    /// The LMI solution (status, timings, verification) of the final solve.
    pub solution: LmiSolution,
    /// The parameter-dependent Lyapunov function, for designs of
    /// [`crate::parameter_dependent`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parameter_dependent: Option<crate::parameter_dependent::ParameterDependentLyapunov>,
}

/// An observer design x̂' = A x̂ + B u + Σ w_r K_r (y − C x̂).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[must_use = "the LMIs may be infeasible: check `status`"]
pub struct ObserverDesign {
    /// Outcome.
    pub status: LmiStatus,
    /// Decay rate α claimed.
    pub decay_rate: f64,
    /// The rate margin δ used.
    pub rate_margin: f64,
    /// The rate the returned P and N_r certify; ≥ α when feasible.
    pub certified_decay_rate: Option<f64>,
    /// Vertex gains K_r (n × q).
    pub gains: Option<Vec<Vec<Vec<f64>>>>,
    /// P = P₂ (n × n).
    pub p: Option<Vec<Vec<f64>>>,
    /// max over vertices of the spectral abscissa of A_r − K_r C_r.
    pub vertex_abscissa: Option<f64>,
    /// The gain bound κ ≥ maxᵣ ‖K_r‖ (for [`ObserverObjective::MinGain`]).
    pub gain_bound: Option<f64>,
    /// The state scaling of the dual system in the final solve.
    pub scaling: StateScaling,
    /// Clarabel solves made for it.
    pub solves: usize,
    /// The LMI solution.
    pub solution: LmiSolution,
}

/// Theorem 1: controller and observer.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[must_use = "the LMIs may be infeasible: check `status`"]
pub struct OutputFeedbackDesign {
    /// Solved (inaccurate) only when both parts are; otherwise the failing part's status.
    pub status: LmiStatus,
    /// The part that failed (the controller when both did), `None` when both are feasible.
    pub failed_part: Option<DesignPart>,
    /// One line: what was solved, or which part failed, how, and where.
    pub message: String,
    /// The controller part.
    pub controller: ControllerDesign,
    /// The observer part.
    pub observer: ObserverDesign,
}

impl OutputFeedbackDesign {
    /// Theorem 1's verdict from two halves designed separately (e.g. a parameter-dependent
    /// controller, [`crate::parameter_dependent_state_feedback`], with a decay-rate observer):
    /// feasible when both are, else the failing part's status, the controller's when both failed.
    pub fn from_parts(controller: ControllerDesign, observer: ObserverDesign) -> Self {
        combine(controller, observer)
    }

    /// The vertex gains F_r, K_r as the typed value a simulation takes; `None` unless both
    /// halves were solved and verified.
    pub fn gains(&self) -> Option<tp_core::Gains> {
        if !self.status.is_feasible() {
            return None;
        }
        let (f, k) = (self.controller.gains.as_ref()?, self.observer.gains.as_ref()?);
        tp_core::Gains::from_rows(f, k).ok()
    }
}

pub(crate) fn to_rows(m: MatRef<'_, f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect()).collect()
}

/// Converts nested rows back to a faer matrix.
pub fn from_rows(rows: &[Vec<f64>]) -> Mat<f64> {
    let c = rows.first().map_or(0, Vec::len);
    Mat::from_fn(rows.len(), c, |i, j| rows[i][j])
}

/// Largest real part of the eigenvalues of a square matrix.
pub fn spectral_abscissa(m: MatRef<'_, f64>) -> f64 {
    match m.eigenvalues() {
        Ok(ev) => ev.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max),
        Err(_) => f64::NAN,
    }
}

/// The solved decay LMIs of one part, in the unscaled coordinates of the system handed in.
pub(crate) struct Core {
    /// X (unscaled).
    pub x: Mat<f64>,
    /// M_r (unscaled).
    pub m: Vec<Mat<f64>>,
    /// The minimised input bound μ (unscaled), when asked for.
    pub bound: Option<f64>,
    /// The certified rate, when the solver returned a point.
    pub certified: Option<f64>,
    /// Our verdict on the design (solver status, verification and certificate).
    pub status: LmiStatus,
    /// The rate margin δ used.
    pub rate_margin: f64,
    /// The scaling of the solve.
    pub scaling: StateScaling,
    /// The final solve.
    pub solution: LmiSolution,
    /// Solves made.
    pub solves: usize,
}

/// Block labels of one part.
fn labels(part: DesignPart) -> (&'static str, &'static str) {
    match part {
        DesignPart::Controller => ("X ⪰ φ²I", "input bound"),
        DesignPart::Observer => ("P ⪰ I", "observer gain bound"),
    }
}

/// One solve of the decay LMIs of `sys` at α + δ in the coordinates of `scaling`.
/// A point of a part's decay LMIs found before its design (a rate search's probe), unscaled:
/// X and the M_r.
#[derive(Clone, Copy)]
pub(crate) struct Candidate<'a> {
    pub x: &'a Mat<f64>,
    pub m: &'a [Mat<f64>],
}

/// How a design that reused its search's probe point says so in `solver_status`.
pub const CANDIDATE_STATUS: &str = "not solved: the search's probe point, verified on the design's LMIs";

/// Relative headroom of a reused point over the normalisation X ⪰ floor.
const CANDIDATE_HEADROOM: f64 = 1e-6;

/// The design's LMIs at a candidate point: X̃ = D⁻¹XD⁻¹ and M̃_r = M_r D⁻¹ / s_u in the design's
/// coordinates, scaled by one factor so that X̃ ⪰ floor (the decay blocks are homogeneous of
/// degree one in (X, M): the factor leaves the rate they prove unchanged). A solution record
/// (status [`LmiStatus::Solved`], no solver iterations) when every block passes [`crate::verify`].
fn candidate_solution(
    prob: &LmiProblem,
    c: Candidate<'_>,
    scaling: &StateScaling,
    floor: &Mat<f64>,
    xv: crate::expr::SymVar,
    mv: &[crate::expr::MatVar],
    lmi: &LmiSettings,
) -> Option<LmiSolution> {
    let t0 = std::time::Instant::now();
    let n = xv.dim();
    if c.x.nrows() != n || c.x.ncols() != n || c.m.len() != mv.len() || c.m.iter().zip(mv).any(|(m, v)| (m.nrows(), m.ncols()) != v.dims())
    {
        return None;
    }
    let d = &scaling.state;
    let xs = Mat::from_fn(n, n, |i, j| c.x[(i, j)] / (d[i] * d[j]));
    // The floor is diagonal: λ_min(F^{-1/2} X̃ F^{-1/2}) ≥ 1 ⟺ X̃ ⪰ F.
    let f: Vec<f64> = (0..n).map(|i| floor[(i, i)].sqrt()).collect();
    let g = Mat::from_fn(n, n, |i, j| xs[(i, j)] / (f[i] * f[j]));
    let lmin = g.self_adjoint_eigenvalues(faer::Side::Lower).ok()?.into_iter().fold(f64::INFINITY, f64::min);
    if !(lmin > 0.0 && lmin.is_finite()) {
        return None;
    }
    let k = (1.0 + CANDIDATE_HEADROOM) / lmin;
    let mut x = vec![0.0; prob.num_vars()];
    xv.set(&mut x, Mat::from_fn(n, n, |i, j| k * xs[(i, j)]).as_ref());
    for (v, m) in mv.iter().zip(c.m) {
        v.set(&mut x, Mat::from_fn(m.nrows(), m.ncols(), |i, j| k * m[(i, j)] / (scaling.input * d[j])).as_ref());
    }
    let verification = crate::solve::verify(prob, &x, lmi.verify_tol);
    verification.passed.then(|| LmiSolution {
        status: LmiStatus::Solved,
        solver_status: CANDIDATE_STATUS.into(),
        objective: prob.objective_value(&x),
        x,
        iterations: 0,
        solve_time: 0.0,
        setup_time: t0.elapsed().as_secs_f64(),
        residuals: (f64::NAN, f64::NAN),
        verification,
    })
}

fn decay_core_once(
    sys: &PolytopicSystem,
    s: &ControllerSettings,
    part: DesignPart,
    scaling: &StateScaling,
    candidate: Option<Candidate<'_>>,
) -> Result<Core> {
    let scaled = scaling.apply(sys)?;
    let (n, m, rn) = (sys.nstates(), sys.ninputs(), sys.len());
    let delta = s.effective_rate_margin();
    let rate = s.decay_rate + delta;
    let d = &scaling.state;
    let mut prob = LmiProblem::new();
    let xv = prob.sym_var(n);
    let mv: Vec<_> = (0..rn).map(|_| prob.mat_var(m, n)).collect();
    let x = Expr::sym(xv);
    let ms: Vec<Expr> = mv.iter().map(|v| Expr::mat(*v)).collect();
    // G_r = Ã_r X̃ + X̃ Ã_rᵀ + 2(α + δ) X̃.
    let g: Vec<Expr> = (0..rn).map(|r| x.lmul(scaled.a(r).as_ref()).plus_t().add(&x.scale(2.0 * rate))).collect();
    let bm = |r: usize, q: usize| ms[q].lmul(scaled.b(r).as_ref()).plus_t();
    // φ² I ⪯ X  ⟺  φ² D⁻² ⪯ X̃. Without φ (a feasibility design with no bound) the decay LMIs
    // are homogeneous and any normalisation will do: X̃ ⪰ I, in the well-scaled coordinates.
    let floor = match s.initial_state_bound {
        Some(phi) => Mat::from_fn(n, n, |i, j| if i == j { phi * phi / (d[i] * d[i]) } else { 0.0 }),
        None => Mat::identity(n, n),
    };
    let (norm_label, bound_label) = labels(part);
    prob.psd(x.sub(&Expr::constant(floor.as_ref())), 0.0, norm_label)?;
    let first_decay = prob.blocks().len();
    let cond = s.pair_conditions().decay_conditions(&mut prob, n, &g, &bm, &scaled.input_classes());
    for (r, blk) in cond.vertices.into_iter().enumerate() {
        prob.nsd(blk, s.strict_margin, format!("{part} vertex {r}"))?;
    }
    for (pb, blk) in cond.pairs {
        prob.nsd(blk, 0.0, format!("{part} {}", pb.label()))?;
    }
    let slack = cond.slack;
    // The slack matrices' block is part of the certificate (checked there, exactly).
    if let Some(z) = &slack {
        prob.nsd(z.block(), 0.0, format!("{part} slack matrices Z ⪯ 0"))?;
    }
    let decay_blocks = first_decay..prob.blocks().len();
    // Pole regions on the closed loops Ã_r X̃ − B̃_r M_s: a state similarity keeps the
    // eigenvalues, so they are imposed in the scaled coordinates as they are.
    if !s.pole_region.is_empty() {
        let acl = |r: usize, q: usize| x.lmul(scaled.a(r).as_ref()).sub(&ms[q].lmul(scaled.b(r).as_ref()));
        for r in 0..rn {
            for (blk, what) in s.pole_region.blocks(&acl(r, r), &x, 1.0, delta) {
                prob.nsd(blk, 0.0, format!("{part} {what} vertex {r}"))?;
            }
        }
        if s.pairs {
            for r in 0..rn {
                for q in r + 1..rn {
                    for (blk, what) in s.pole_region.blocks(&acl(r, q).add(&acl(q, r)), &x, 2.0, delta) {
                        prob.nsd(blk, 0.0, format!("{part} {what} pair ({r}, {q})"))?;
                    }
                }
            }
        }
    }
    let mu2 = match s.objective {
        ControllerObjective::MinInputBound => {
            let t = prob.scalar_var();
            for r in 0..rn {
                let blk = Expr::block(&[vec![x.clone(), ms[r].t()], vec![ms[r].clone(), Expr::scalar_identity(t, m)]]);
                prob.psd(blk, 0.0, format!("{bound_label} vertex {r}"))?;
            }
            prob.minimize_scalar(t, 1.0);
            Some(t)
        }
        ControllerObjective::Feasibility => None,
    };
    // ‖u‖ = s_u ‖ũ‖ and ‖y‖ = s_y ‖ỹ‖: the fixed bounds in scaled units.
    if let Some(mu) = s.input_bound {
        let mu_s = mu / scaling.input;
        for r in 0..rn {
            let blk = Expr::block(&[vec![x.clone(), ms[r].t()], vec![ms[r].clone(), Expr::identity(m, mu_s * mu_s)]]);
            prob.psd(blk, 0.0, format!("input bound μ vertex {r}"))?;
        }
    }
    if let Some(lam) = s.output_bound {
        let q = sys.noutputs();
        let lam_s = lam / scaling.output;
        for r in 0..rn {
            let cx = x.lmul(scaled.c(r).as_ref());
            let blk = Expr::block(&[vec![x.clone(), cx.t()], vec![cx, Expr::identity(q, lam_s * lam_s)]]);
            prob.psd(blk, 0.0, format!("output bound vertex {r}"))?;
        }
    }
    // A feasibility design (no objective, no bound, no pole region, no slack matrices) is any
    // point of its LMIs: a candidate that passes their verification is used as it is.
    let plain = s.objective == ControllerObjective::Feasibility
        && s.input_bound.is_none()
        && s.output_bound.is_none()
        && s.pole_region.is_empty()
        && slack.is_none();
    let reused = candidate.filter(|_| plain).and_then(|c| candidate_solution(&prob, c, scaling, &floor, xv, &mv, &s.lmi));
    let solved = reused.is_none();
    let solution = match reused {
        Some(sol) => sol,
        None => solve(&prob, &s.lmi)?,
    };
    let xs = xv.value(&solution.x);
    let mss: Vec<Mat<f64>> = mv.iter().map(|v| v.value(&solution.x)).collect();
    let returned_point = solution.status.is_feasible() || solution.status == LmiStatus::VerificationFailed;
    // The certificate is computed in the scaled coordinates: the congruence by a power-of-two D
    // is exact, so it is the certificate of the unscaled design too.
    let certified = returned_point.then(|| match &slack {
        Some(z) => certified_decay_rate_slack(&scaled, xs.as_ref(), &mss, &z.values(&solution.x)),
        None => certified_decay_rate_for(&scaled, xs.as_ref(), &mss, s.pair_conditions()),
    });
    let certified_ok = certified.is_some_and(|c| c >= s.decay_rate);
    // Decay blocks are checked by the certificate (at α); the others by their eigenvalues.
    let others_pass = solution.verification.blocks.iter().enumerate().all(|(k, b)| b.passed || decay_blocks.contains(&k));
    let status = match solution.status {
        LmiStatus::Solved | LmiStatus::SolvedInaccurate if !certified_ok => LmiStatus::VerificationFailed,
        LmiStatus::VerificationFailed if certified_ok && others_pass => LmiStatus::SolvedInaccurate,
        st => st,
    };
    Ok(Core {
        x: scaling.unscale_lyapunov(xs.as_ref()),
        m: mss.iter().map(|mm| scaling.unscale_m(mm.as_ref())).collect(),
        bound: mu2.map(|t| scaling.input * t.value(&solution.x).max(0.0).sqrt()),
        certified,
        status,
        rate_margin: delta,
        scaling: scaling.clone(),
        solves: usize::from(solved),
        solution,
    })
}

/// The decay LMIs of `sys` with the scaling policy of the settings: one solve, and with
/// [`Scaling::Auto`] a continuation after a "no" — halve the rate until it solves, then climb back
/// by doubling, each solve scaled by the Lyapunov matrix of the previous one.
/// Refuses, before anything is built, a decay design whose blocks would exceed
/// [`MAX_PROBLEM_BYTES`]: R vertex blocks (plus R(R−1)/2 pair blocks) of n × n, each holding a
/// coefficient matrix per scalar variable it involves (X and up to two gains).
pub(crate) fn check_design_size(sys: &PolytopicSystem, pc: PairConditions) -> Result<()> {
    let k = sys.len() * sys.nstates();
    if pc.pairs && pc.relaxation == Relaxation::Slack && sys.len() > 1 && k > MAX_SLACK_BLOCK {
        return Err(LmiError::InvalidSetting {
            name: "relaxation",
            reason: format!(
                "the slack relaxation's block [Z_rs] would be {k} × {k} (R = {} vertices × n = {} states), above {MAX_SLACK_BLOCK}: \
                 its cone puts a dense {s} × {s} block into every interior-point factorisation; use \"tuan\" or \"plain\"",
                sys.len(),
                sys.nstates(),
                s = k * (k + 1) / 2
            ),
        });
    }
    let (n, m, r) = (sys.nstates() as f64, sys.ninputs().max(sys.noutputs()) as f64, sys.len() as f64);
    let blocks = r + pc.block_count(sys.len()) as f64;
    let bytes = blocks * 8.0 * n * n * (n * (n + 1.0) / 2.0 + 2.0 * m * n + 1.0);
    if bytes > MAX_PROBLEM_BYTES {
        return Err(LmiError::TooLarge { bytes, limit: MAX_PROBLEM_BYTES, blocks: blocks as usize });
    }
    Ok(())
}

pub(crate) fn decay_core(sys: &PolytopicSystem, s: &ControllerSettings, part: DesignPart) -> Result<Core> {
    decay_core_from(sys, s, part, None)
}

/// [`decay_core`] that first tries `candidate` (see [`Candidate`]) as the design's point.
pub(crate) fn decay_core_from(
    sys: &PolytopicSystem,
    s: &ControllerSettings,
    part: DesignPart,
    candidate: Option<Candidate<'_>>,
) -> Result<Core> {
    s.validate()?;
    check_design_size(sys, s.pair_conditions())?;
    let base = match &s.scaling {
        Scaling::Off => StateScaling::identity(sys.nstates()),
        Scaling::Given(g) => g.clone(),
        Scaling::Auto => StateScaling::equilibrate(sys),
    };
    let first = decay_core_once(sys, s, part, &base, candidate)?;
    if s.scaling != Scaling::Auto || !(first.status.is_doubtful() || first.status == LmiStatus::Infeasible) {
        return Ok(first);
    }
    let mut solves = first.solves;
    let feasibility = |rate: f64| ControllerSettings {
        decay_rate: rate,
        objective: ControllerObjective::Feasibility,
        input_bound: None,
        output_bound: None,
        rate_margin: s.rate_margin,
        ..s.clone()
    };
    // Down: the largest halved rate that solves.
    let mut ladder = Vec::new();
    let mut rate = s.decay_rate;
    let mut anchor = None;
    for _ in 0..CONTINUATION_HALVINGS {
        rate *= 0.5;
        ladder.push(rate);
        let c = decay_core_once(sys, &feasibility(rate), part, &base, None)?;
        solves += 1;
        if c.status.is_feasible() {
            anchor = Some(c);
            break;
        }
        if rate == 0.0 {
            break;
        }
    }
    let Some(mut anchor) = anchor else {
        return Ok(Core { solves, ..first });
    };
    // Up: double back to the requested rate, rescaling from each solved X.
    ladder.pop();
    while let Some(r) = ladder.pop() {
        let next = decay_core_once(sys, &feasibility(r), part, &StateScaling::from_lyapunov(anchor.x.as_ref(), &base), None)?;
        solves += 1;
        if !next.status.is_feasible() {
            return Ok(Core { solves, ..first });
        }
        anchor = next;
    }
    let last = decay_core_once(sys, s, part, &StateScaling::from_lyapunov(anchor.x.as_ref(), &base), None)?;
    solves += 1;
    Ok(if last.status.is_feasible() { Core { solves, ..last } } else { Core { solves, ..first } })
}

/// Decay-rate state feedback (Tanaka–Wang): u = −Σ w_r F_r x with F_r = M_r X⁻¹, all vertices
/// and (by default) all pairs r < s.
///
/// # Errors
/// Invalid settings and solver set-up failures. Infeasibility is `status`, not an error.
pub fn decay_state_feedback(sys: &PolytopicSystem, s: &ControllerSettings) -> Result<ControllerDesign> {
    let core = decay_core(sys, s, DesignPart::Controller)?;
    Ok(controller_design(sys, s.decay_rate, core))
}

pub(crate) fn controller_design(sys: &PolytopicSystem, decay_rate: f64, core: Core) -> ControllerDesign {
    let status = core.status;
    let (gains, x, abscissa) = if status.is_feasible() {
        let xinv = core.x.partial_piv_lu().inverse();
        let f: Vec<Mat<f64>> = core.m.iter().map(|m| m * &xinv).collect();
        let ab = (0..sys.len()).map(|r| spectral_abscissa((sys.a(r) - sys.b(r) * &f[r]).as_ref())).fold(f64::NEG_INFINITY, f64::max);
        (Some(f.iter().map(|m| to_rows(m.as_ref())).collect()), Some(to_rows(core.x.as_ref())), Some(ab))
    } else {
        (None, None, None)
    };
    ControllerDesign {
        status,
        decay_rate,
        rate_margin: core.rate_margin,
        certified_decay_rate: core.certified,
        gains,
        x,
        input_bound: core.bound.filter(|_| status.is_feasible()),
        vertex_abscissa: abscissa,
        scaling: core.scaling,
        solves: core.solves,
        solution: core.solution,
        parameter_dependent: None,
    }
}

/// Decay-rate observer: K_r = P⁻¹ N_r, error dynamics ė = Σ w_r (A_r − K_r C_r) e (vertices and
/// pairs).
///
/// # Errors
/// Invalid settings and solver set-up failures.
pub fn decay_observer(sys: &PolytopicSystem, s: &ObserverSettings) -> Result<ObserverDesign> {
    let core = decay_core(&sys.dual(), &s.dual(), DesignPart::Observer)?;
    Ok(observer_design(sys, s.decay_rate, core))
}

pub(crate) fn observer_design(sys: &PolytopicSystem, decay_rate: f64, core: Core) -> ObserverDesign {
    let status = core.status;
    let (gains, p, abscissa) = if status.is_feasible() {
        // Dual gain F̃_r = M̃_r P⁻¹; K_r = P⁻¹ N_r = P⁻¹ M̃_rᵀ = F̃_rᵀ.
        let pinv = core.x.partial_piv_lu().inverse();
        let k: Vec<Mat<f64>> = core.m.iter().map(|m| &pinv * m.transpose()).collect();
        let ab = (0..sys.len()).map(|r| spectral_abscissa((sys.a(r) - &k[r] * sys.c(r)).as_ref())).fold(f64::NEG_INFINITY, f64::max);
        (Some(k.iter().map(|m| to_rows(m.as_ref())).collect()), Some(to_rows(core.x.as_ref())), Some(ab))
    } else {
        (None, None, None)
    };
    ObserverDesign {
        status,
        decay_rate,
        rate_margin: core.rate_margin,
        certified_decay_rate: core.certified,
        gains,
        p,
        vertex_abscissa: abscissa,
        gain_bound: core.bound.filter(|_| status.is_feasible()),
        scaling: core.scaling,
        solves: core.solves,
        solution: core.solution,
    }
}

/// The paper's Theorem 1: observer-based output feedback with decay rates, solved as the two
/// independent LMI problems it is.
///
/// # Errors
/// Those of [`decay_state_feedback`] and [`decay_observer`].
pub fn output_feedback(
    sys: &PolytopicSystem,
    controller: &ControllerSettings,
    observer: &ObserverSettings,
) -> Result<OutputFeedbackDesign> {
    let c = decay_state_feedback(sys, controller)?;
    let o = decay_observer(sys, observer)?;
    Ok(combine(c, o))
}

/// Theorem 1's verdict from its two halves.
pub(crate) fn combine(c: ControllerDesign, o: ObserverDesign) -> OutputFeedbackDesign {
    let part_line = |part: DesignPart, st: LmiStatus, rate: f64, sol: &LmiSolution| {
        format!(
            "{part} {} at decay rate {rate:.6} (worst block `{}`, slack {:.3e})",
            st.name(),
            sol.verification.worst_block,
            sol.verification.worst_slack
        )
    };
    let (status, failed_part) = match (c.status, o.status) {
        (LmiStatus::Solved, LmiStatus::Solved) => (LmiStatus::Solved, None),
        (a, b) if a.is_feasible() && b.is_feasible() => (LmiStatus::SolvedInaccurate, None),
        (a, _) if !a.is_feasible() => (a, Some(DesignPart::Controller)),
        (_, b) => (b, Some(DesignPart::Observer)),
    };
    let message = match failed_part {
        None => format!(
            "Theorem 1 solved: controller at {:.6} (certified {:.6}), observer at {:.6} (certified {:.6})",
            c.decay_rate,
            c.certified_decay_rate.unwrap_or(f64::NAN),
            o.decay_rate,
            o.certified_decay_rate.unwrap_or(f64::NAN)
        ),
        Some(DesignPart::Controller) => part_line(DesignPart::Controller, c.status, c.decay_rate, &c.solution),
        Some(DesignPart::Observer) => part_line(DesignPart::Observer, o.status, o.decay_rate, &o.solution),
    };
    OutputFeedbackDesign { status, failed_part, message, controller: c, observer: o }
}
