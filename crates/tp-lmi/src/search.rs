//! The largest decay rate of a design, found with few solves, and the design at that rate.
//!
//! **Monotonicity.** Every decay condition has the form H(X, M) + c·α·X ⪯ 0 with X ≻ 0 and
//! c ∈ {2, 4}, so a solution for α solves every α' < α as well (the blocks only lose the term
//! c(α − α')X ⪰ 0). Feasibility is therefore an interval [0, α*), and any search that keeps a
//! solved rate below and an unsolved one above brackets α*.
//!
//! **Certificates, not bits.** Bisection uses one bit of each solve. Here every solve returns a
//! point (X, M_r), and [`crate::certified_decay_rate`] gives the exact rate that point proves — a lower
//! end of the bracket from every solve, feasible or not. The search ([`SearchMethod::Margin`]):
//!
//! 1. **Start** at α = 0 with the margin normalised by a reference R = I (see
//!    `normalised_probe`): max t with H_j + c_j α X + c_j t R ⪯ 0, X ⪰ R/κ, tr(R⁻¹X) = n.
//! 2. **One Dinkelbach step** (the same problem at the certified rate with R = the last X: the
//!    generalised-eigenvalue method of Crouzeix, Ferland & Schaible), which raises the certified
//!    rate most of the way on well-posed data.
//! 3. **Bracket**: the largest uniform margin t(α) = max t with H_j + c_j α X + t I ⪯ 0, X ⪰ 0,
//!    tr X = 1 (t > 0 ⟺ α strictly feasible, by homogeneity) is probed above the certified rate,
//!    the step doubling while it is feasible.
//! 4. **Estimates**: an infeasible probe at α still returns an X that certifies some c(α) < α*,
//!    and g(α) = α − c(α) vanishes at α*. The next probe is placed at the midpoint of α and c(α)
//!    (after two infeasible estimates in a row: the secant of g through them), a third of the
//!    tolerance toward the end of the bracket that is farther from it, so that one probe closes
//!    that end. Bisection takes over when an estimate leaves the bracket, or when two steps did
//!    not halve it.
//!
//! On the wing (24 vertices, 276 pairs) this brackets the controller's largest rate to 10⁻³ in 5
//! probes; bisection from [0, 8] takes 14.
//!
//! **The design that is used.** The search ends by solving the design itself — the part's own
//! objective and bounds — at a rate that was probed feasible (the claimed rate plus the rate
//! margin δ sits at or below the bracket's solved end, see [`crate::theorems`]), and reports that
//! solve's status and verification. A feasibility design (no objective, bound or pole region of
//! its own) is not solved again: the best probe's point, which certifies that end, is scaled to
//! the design's normalisation and kept when every block of the design's LMIs passes
//! [`crate::verify`] (its record says so: [`crate::CANDIDATE_STATUS`], no iterations); else it is
//! solved. If the design fails, the rate backs off and is solved again. For
//! output feedback the observer is held to its rate rule (factor × the controller's rate): it is
//! checked at the controller's rate and searched only when it binds. Designs with a fixed input
//! or output bound, or a pole region, are not in the probes; they are searched by bisection on the design itself
//! ([`SearchMethod::Bisection`]), as is any design when asked.

use crate::certificate::{certified_decay_rate_for, certified_decay_rate_slack};
use crate::error::{LmiError, Result};
use crate::expr::{Expr, MatVar, ScalarVar, SymVar};
use crate::problem::LmiProblem;
use crate::relaxation::{PairConditions, Slack};
use crate::scaling::{Scaling, StateScaling};
use crate::solve::{LmiSettings, LmiStatus, solve, with_cancel};
use crate::system::PolytopicSystem;
use crate::theorems::{
    Candidate, ControllerDesign, ControllerObjective, ControllerSettings, DesignPart, ObserverDesign, ObserverSettings,
    OutputFeedbackDesign, combine, controller_design, decay_core, decay_core_from, default_rate_margin, observer_design,
};
use faer::linalg::solvers::DenseSolveCore;
use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// The design whose largest decay rate is searched.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum DecayTarget {
    /// State feedback alone (its `decay_rate` is what is searched).
    StateFeedback(ControllerSettings),
    /// The observer alone.
    Observer(ObserverSettings),
    /// Theorem 1: the controller's rate α is searched, the observer is designed at
    /// `observer_factor`·α.
    OutputFeedback {
        /// Controller settings (objective and bounds of the final design).
        controller: ControllerSettings,
        /// Observer settings.
        observer: ObserverSettings,
        /// Observer rate / controller rate (> 0).
        observer_factor: f64,
    },
}

/// How the rate is searched.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SearchMethod {
    /// Root finding on the margin function t(α) (default; bisection on fixed-bound designs).
    #[default]
    Margin,
    /// Bisection on the verified design itself.
    Bisection,
}

/// Settings of [`max_decay_rate`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecaySearchSettings {
    /// Absolute tolerance of the bracket around the largest rate, s⁻¹. Default 10⁻³.
    pub tol: f64,
    /// Upper end of the search, s⁻¹. Default 10³.
    pub max_rate: f64,
    /// Search method. Default [`SearchMethod::Margin`].
    pub method: SearchMethod,
    /// Clarabel solves allowed in all. Default 80.
    pub max_solves: usize,
}

impl Default for DecaySearchSettings {
    fn default() -> Self {
        DecaySearchSettings { tol: 1e-3, max_rate: 1e3, method: SearchMethod::Margin, max_solves: 80 }
    }
}

impl DecaySearchSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`LmiError::InvalidSetting`] naming the setting.
    pub fn validate(&self) -> Result<()> {
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return Err(LmiError::InvalidSetting { name: "tol", reason: format!("must be positive and finite, got {}", self.tol) });
        }
        if !(self.max_rate.is_finite() && self.max_rate > self.tol) {
            return Err(LmiError::InvalidSetting {
                name: "max_rate",
                reason: format!("must be finite and above the tolerance {}, got {}", self.tol, self.max_rate),
            });
        }
        if self.max_solves < 3 {
            return Err(LmiError::InvalidSetting { name: "max_solves", reason: format!("needs at least 3, got {}", self.max_solves) });
        }
        Ok(())
    }
}

/// Which design a decay-rate search targets (the kind of a [`DecayTarget`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum DesignKind {
    /// State feedback alone.
    StateFeedback,
    /// The observer alone.
    Observer,
    /// Theorem 1: controller and observer.
    OutputFeedback,
}

tp_core::option_names!(DesignKind, "design", {
    "state_feedback" => StateFeedback,
    "observer" => Observer,
    "output_feedback" => OutputFeedback,
});

impl DecayTarget {
    /// The kind of design searched.
    pub fn kind(&self) -> DesignKind {
        match self {
            DecayTarget::StateFeedback(_) => DesignKind::StateFeedback,
            DecayTarget::Observer(_) => DesignKind::Observer,
            DecayTarget::OutputFeedback { .. } => DesignKind::OutputFeedback,
        }
    }
}

tp_core::option_names!(SearchMethod, "search method", { "margin" => Margin, "bisection" => Bisection });

/// What a search step solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum StepKind {
    /// The margin problem t(α).
    Margin,
    /// The design itself (objective, bounds, verification).
    Design,
}

tp_core::option_names!(StepKind, "step kind", { "Margin" => Margin, "Design" => Design });

/// Why a step probed the rate it did.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum StepRule {
    /// α = 0.
    Start,
    /// A Dinkelbach step: the rate certified by the last point, improved.
    Dinkelbach,
    /// A probe just above the certified rate, to close the bracket.
    Bracket,
    /// The bracket's midpoint (bisection search).
    Bisection,
    /// Just above the rate estimated from the last infeasible probe and its certificate.
    Estimate,
    /// No estimate yet: the rate was enlarged.
    Expand,
    /// The observer checked at the rate rule.
    Check,
    /// The final design at the search's result.
    Final,
    /// The final design failed: a lower rate.
    Backoff,
}

tp_core::option_names!(StepRule, "step rule", {
    "Start" => Start,
    "Dinkelbach" => Dinkelbach,
    "Bracket" => Bracket,
    "Bisection" => Bisection,
    "Estimate" => Estimate,
    "Expand" => Expand,
    "Check" => Check,
    "Final" => Final,
    "Backoff" => Backoff,
});

/// One solve of the search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchStep {
    /// Controller or observer.
    pub part: DesignPart,
    /// What was solved.
    pub kind: StepKind,
    /// Why this rate.
    pub rule: StepRule,
    /// The part's rate solved (for a design: the claimed rate).
    pub rate: f64,
    /// The margin t of the solve (+∞ when unbounded, `None` when the solve failed).
    pub margin: Option<f64>,
    /// The decay rate the returned matrices certify (margin and Dinkelbach steps).
    pub certified: Option<f64>,
    /// Whether the rate was found feasible (t > 0, or a verified design).
    pub feasible: bool,
    /// The solve's status.
    pub status: LmiStatus,
    /// Clarabel solves of the step (a design may retry with a new scaling).
    pub solves: usize,
    /// Wall time, s.
    pub seconds: f64,
}

/// How a search ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[must_use]
pub enum SearchOutcome {
    /// The largest rate was bracketed to the tolerance and a verified design solved below it.
    Found,
    /// Even `max_rate` is feasible: the verified design is at (about) `max_rate`.
    AtMaxRate,
    /// Not even α = 0 is feasible: no stabilising design exists for these vertices (to the
    /// solver's accuracy). The designs returned carry the failing blocks.
    NoStabilisingDesign,
    /// A rate was bracketed but no design at or below it could be verified.
    DesignFailed,
    /// The solve budget ran out before the bracket closed; the design is the best verified one.
    BudgetExhausted,
}

tp_core::option_names!(SearchOutcome, "search outcome", {
    "Found" => Found,
    "AtMaxRate" => AtMaxRate,
    "NoStabilisingDesign" => NoStabilisingDesign,
    "DesignFailed" => DesignFailed,
    "BudgetExhausted" => BudgetExhausted,
});

impl SearchOutcome {
    /// Whether a verified design was found.
    pub fn has_design(&self) -> bool {
        matches!(self, SearchOutcome::Found | SearchOutcome::AtMaxRate | SearchOutcome::BudgetExhausted)
    }
}

/// The record of a search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecaySearchReport {
    /// How it ended.
    pub outcome: SearchOutcome,
    /// The search method used.
    pub method: SearchMethod,
    /// The verified design's rate (the controller's for output feedback); `None` without one.
    pub decay_rate: Option<f64>,
    /// The observer's rate of the verified design (output feedback or observer alone).
    pub observer_decay_rate: Option<f64>,
    /// The bracket [solved, unsolved] of the rate searched (`None` above: max_rate solved).
    pub bracket: (f64, Option<f64>),
    /// Which part set the rate (output feedback).
    pub limited_by: Option<DesignPart>,
    /// Clarabel solves in all.
    pub solves: usize,
    /// Every solve, in order.
    pub steps: Vec<SearchStep>,
    /// Wall time, s.
    pub seconds: f64,
    /// One line for people.
    pub message: String,
}

/// A search's report and the designs at its rate.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[must_use = "the search may find no design: check `report.outcome`"]
pub struct DecaySearch {
    /// What happened.
    pub report: DecaySearchReport,
    /// The controller design (state feedback, output feedback).
    pub controller: Option<ControllerDesign>,
    /// The observer design (observer, output feedback).
    pub observer: Option<ObserverDesign>,
}

impl DecaySearch {
    /// Both halves as Theorem 1's design (output feedback only).
    pub fn output_feedback(&self) -> Option<OutputFeedbackDesign> {
        Some(combine(self.controller.clone()?, self.observer.clone()?))
    }
}

/// One solve of the search: a rate and, when feasible, the (X, M_r) found with the rate they
/// certify.
struct Probe {
    /// The rate solved.
    rate: f64,
    /// The margin t of the solve (> 0: feasible; +∞: unbounded).
    t: f64,
    /// X (unscaled), when a point was returned.
    x: Option<Mat<f64>>,
    /// The M_r (unscaled) of that point.
    m: Option<Vec<Mat<f64>>>,
    /// The rate (X, M_r) certify ([`crate::certified_decay_rate`]); −∞ without a point.
    certified: f64,
}

impl Probe {
    /// t > 0 proves the rate strictly feasible (by homogeneity of the decay LMIs).
    fn feasible(&self) -> bool {
        self.t > 0.0
    }
}

/// The search's bookkeeping.
struct Log {
    steps: Vec<SearchStep>,
    solves: usize,
    budget: usize,
}

impl Log {
    fn exhausted(&self) -> bool {
        self.solves >= self.budget
    }
    /// Records a step and reports the solves so far ([`tp_core::progress`]).
    fn push(&mut self, step: SearchStep) {
        self.steps.push(step);
        tp_core::progress::report(&tp_core::progress::Progress {
            stage: "decay-rate search",
            done: self.solves as u64,
            total: None,
            unit: "solves",
        });
    }
}

/// The decay blocks of `sys` at `rate` plus the slack term `slack(c)` (c = 2 for vertices, 4
/// for plain pairs, 4 + 4/(R−1) for Tuan's), with X and the M_r as variables; returns the problem and the variables.
fn decay_blocks(sys: &PolytopicSystem, pc: PairConditions, rate: f64, slack: &dyn Fn(f64, ScalarVar) -> Expr) -> Result<Built> {
    let (n, m, rn) = (sys.nstates(), sys.ninputs(), sys.len());
    let mut prob = LmiProblem::new();
    let xv = prob.sym_var(n);
    let mv: Vec<_> = (0..rn).map(|_| prob.mat_var(m, n)).collect();
    let tv = prob.scalar_var();
    let x = Expr::sym(xv);
    let ms: Vec<Expr> = mv.iter().map(|v| Expr::mat(*v)).collect();
    let g: Vec<Expr> = (0..rn).map(|r| x.lmul(sys.a(r).as_ref()).plus_t().add(&x.scale(2.0 * rate))).collect();
    let bm = |r: usize, q: usize| ms[q].lmul(sys.b(r).as_ref()).plus_t();
    let cond = pc.decay_conditions(&mut prob, n, &g, &bm, &sys.input_classes());
    for (r, blk) in cond.vertices.into_iter().enumerate() {
        prob.nsd(blk.add(&slack(2.0, tv)), 0.0, format!("vertex {r} + slack"))?;
    }
    for (pb, blk) in cond.pairs {
        prob.nsd(blk.add(&slack(pb.rate_coefficient, tv)), 0.0, format!("{} + slack", pb.label()))?;
    }
    let z = cond.slack;
    if let Some(z) = &z {
        prob.nsd(z.block(), 0.0, "slack matrices Z ⪯ 0")?;
    }
    prob.maximize_scalar(tv);
    Ok(Built { prob, x: xv, m: mv, t: tv, slack: z })
}

/// A probe problem and its variables.
struct Built {
    prob: LmiProblem,
    x: SymVar,
    m: Vec<MatVar>,
    t: ScalarVar,
    slack: Option<Slack>,
}

/// Solves a probe problem in the coordinates of `scaling` and reads its point and certificate.
fn run_probe(
    scaled: &PolytopicSystem,
    pc: PairConditions,
    rate: f64,
    scaling: &StateScaling,
    lmi: &LmiSettings,
    built: Built,
) -> Result<(Probe, LmiStatus)> {
    let Built { prob, x: xv, m: mv, t: tv, slack } = built;
    let sol = solve(&prob, lmi)?;
    let probe = match sol.status {
        LmiStatus::Solved | LmiStatus::SolvedInaccurate | LmiStatus::VerificationFailed => {
            let xs = xv.value(&sol.x);
            let ms: Vec<Mat<f64>> = mv.iter().map(|v| v.value(&sol.x)).collect();
            let t = tv.value(&sol.x);
            let z = slack.as_ref().map(|z| z.values(&sol.x));
            let cert = |x: MatRef<'_, f64>| match &z {
                Some(z) => certified_decay_rate_slack(scaled, x, &ms, z),
                None => certified_decay_rate_for(scaled, x, &ms, pc),
            };
            // Certified in the scaled coordinates (the power-of-two congruence is exact). A margin
            // point may have a singular X; X + εI keeps strict blocks strict for small ε. Each
            // shift is certified once; the best one is kept (the last of equals).
            let n = xs.nrows();
            let tr = (0..n).map(|i| xs[(i, i)]).sum::<f64>() / n as f64;
            let mut best: Option<(f64, Mat<f64>)> = None;
            for e in REGULARISATIONS {
                let xe = Mat::from_fn(n, n, |i, j| xs[(i, j)] + if i == j { e * tr } else { 0.0 });
                let c = cert(xe.as_ref());
                if best.as_ref().is_none_or(|(b, _)| c >= *b) {
                    best = Some((c, xe));
                }
            }
            let (certified, best) = best.expect("at least one shift");
            let x = (certified > f64::NEG_INFINITY).then(|| scaling.unscale_lyapunov(best.as_ref()));
            let m = x.as_ref().map(|_| ms.iter().map(|m| scaling.unscale_m(m.as_ref())).collect());
            Probe { rate, t, x, m, certified }
        }
        // Every rate is feasible when the margin can grow without bound (B of full row rank).
        LmiStatus::Unbounded => Probe { rate, t: f64::INFINITY, x: None, m: None, certified: f64::INFINITY },
        _ => Probe { rate, t: f64::NAN, x: None, m: None, certified: f64::NEG_INFINITY },
    };
    Ok((probe, sol.status))
}

/// Relative shifts ε (× tr X / n) tried when certifying a margin point's X + εI.
const REGULARISATIONS: [f64; 5] = [0.0, 1e-9, 1e-7, 1e-5, 1e-3];

/// Largest-margin probe at `rate` with tr X = 1 and X ⪰ 0: t > 0 ⟺ strictly feasible (by
/// homogeneity). Its (X + εI, M) certify a rate even when t ≤ 0.
fn margin_probe(
    sys: &PolytopicSystem,
    pc: PairConditions,
    rate: f64,
    scaling: &StateScaling,
    lmi: &LmiSettings,
) -> Result<(Probe, LmiStatus)> {
    let scaled = scaling.apply(sys)?;
    let n = sys.nstates();
    let mut built = decay_blocks(&scaled, pc, rate, &|_, t| Expr::scalar_identity(t, n))?;
    let x = Expr::sym(built.x);
    built.prob.psd(x.clone(), 0.0, "X ⪰ 0")?;
    built.prob.equal(x.trace().sub(&Expr::identity(1, 1.0)), "tr X = 1")?;
    run_probe(&scaled, pc, rate, scaling, lmi, built)
}

/// How far the probes let X move from their reference R: X ⪰ R / κ.
const PROBE_CONDITION: f64 = 1e6;

/// The normalised margin at `rate` relative to a reference R ≻ 0 (I at the start, else the last
/// certified X, both in the coordinates of `scaling`): with c_j = 2 (vertices) or 4 (pairs),
///
/// ```text
/// max t   subject to   H_j(X, M) + c_j α X + c_j t R ⪯ 0 (every block j),
///                      X ⪰ R / κ,   tr(R⁻¹ X) = n
/// ```
/// It is linear in (X, M, t) because R is fixed. t > 0 proves α strictly feasible, and the
/// returned (X, M) then certify a rate above α. At α = the rate R certifies this is one step of
/// Dinkelbach's method for the generalised eigenvalue problem (with Crouzeix, Ferland &
/// Schaible's normalisation by the current point): X = R is feasible with t ≥ 0, so the rates
/// certified by successive points increase to the largest decay rate. X ⪰ R/κ keeps the point
/// inside the cone, so that every returned X is a Lyapunov matrix (κ = 10³).
fn normalised_probe(
    sys: &PolytopicSystem,
    pc: PairConditions,
    rate: f64,
    reference: Option<&Mat<f64>>,
    scaling: &StateScaling,
    lmi: &LmiSettings,
) -> Result<(Probe, LmiStatus)> {
    let scaled = scaling.apply(sys)?;
    let n = sys.nstates();
    let d = &scaling.state;
    let r = match reference {
        Some(x) => Mat::from_fn(n, n, |i, j| x[(i, j)] / (d[i] * d[j])),
        None => Mat::identity(n, n),
    };
    let r_inv = r.partial_piv_lu().inverse();
    let mut built = decay_blocks(&scaled, pc, rate, &|c, t| Expr::scalar_identity(t, n).lmul(r.as_ref()).scale(c))?;
    let x = Expr::sym(built.x);
    built.prob.psd(x.sub(&Expr::constant(r.as_ref()).scale(1.0 / PROBE_CONDITION)), 0.0, "X ⪰ R/κ")?;
    built.prob.equal(x.lmul(r_inv.as_ref()).trace().sub(&Expr::identity(1, n as f64)), "tr(R⁻¹ X) = n")?;
    run_probe(&scaled, pc, rate, scaling, lmi, built)
}

/// The scaling of the next probe or design: from the last solved X under [`Scaling::Auto`].
fn next_scaling(policy: &Scaling, base: &StateScaling, x: Option<&Mat<f64>>) -> StateScaling {
    match (policy, x) {
        (Scaling::Auto, Some(x)) => StateScaling::from_lyapunov(x.as_ref(), base),
        _ => base.clone(),
    }
}

fn base_scaling(policy: &Scaling, sys: &PolytopicSystem) -> StateScaling {
    match policy {
        Scaling::Off => StateScaling::identity(sys.nstates()),
        Scaling::Given(g) => g.clone(),
        Scaling::Auto => StateScaling::equilibrate(sys),
    }
}

/// The result of one part's search on [0, `limit`].
struct PartSearch {
    /// The best certified point: its `certified` rate is the bracket's solved end.
    lo: Option<Probe>,
    /// The smallest rate found infeasible.
    hi: Option<f64>,
}

/// The largest decay rate of one part: a margin probe at 0, Dinkelbach steps that raise the
/// certified rate, and a probe just above it to close the bracket (enlarged while it is
/// feasible).
#[allow(clippy::too_many_arguments)]
fn search_part(
    sys: &PolytopicSystem,
    part: DesignPart,
    pc: PairConditions,
    policy: &Scaling,
    lmi: &LmiSettings,
    limit: f64,
    tol: f64,
    log: &mut Log,
) -> Result<PartSearch> {
    let base = base_scaling(policy, sys);
    let record = |log: &mut Log, p: &Probe, status: LmiStatus, rule: StepRule, t0: Instant| {
        log.solves += 1;
        log.push(SearchStep {
            part,
            kind: StepKind::Margin,
            rule,
            rate: p.rate,
            margin: (!p.t.is_nan()).then_some(p.t),
            certified: p.certified.is_finite().then_some(p.certified),
            feasible: p.feasible(),
            status,
            solves: 1,
            seconds: t0.elapsed().as_secs_f64(),
        });
    };
    let t0 = Instant::now();
    let (mut p0, st) = normalised_probe(sys, pc, 0.0, None, &base, lmi)?;
    record(log, &p0, st, StepRule::Start, t0);
    if !p0.feasible() {
        // The normalised probe bounds X's shape; the plain margin does not.
        let t0 = Instant::now();
        let (q, st) = margin_probe(sys, pc, 0.0, &base, lmi)?;
        record(log, &q, st, StepRule::Start, t0);
        p0 = Probe { certified: q.certified.max(0.0), ..q };
    }
    if !p0.feasible() {
        return Ok(PartSearch { lo: None, hi: Some(0.0) });
    }
    // One Dinkelbach step from the start: often most of the way to the largest rate.
    let mut lo = p0;
    let t0 = Instant::now();
    let (p1, st) = normalised_probe(sys, pc, lo.certified, lo.x.as_ref(), &next_scaling(policy, &base, lo.x.as_ref()), lmi)?;
    record(log, &p1, st, StepRule::Dinkelbach, t0);
    let gain = p1.certified - lo.certified;
    if p1.certified > lo.certified {
        lo = p1;
    }
    // The first enlargement: a quarter of a substantial Dinkelbach gain (its steps shrink about
    // geometrically near the optimum), else a tenth of the rate.
    let mut step = if gain > 0.05 * lo.certified { 0.25 * gain } else { 0.1 * lo.certified }.max(tol);
    // Then estimates from g(α) = α − c(α) > 0, c(α) the rate certified by an infeasible margin
    // probe at α (its X still certifies a rate, below the largest rate α*; g(α*) = 0), and
    // bisection whenever an estimate falls outside the bracket or two steps did not halve it.
    // Before a probe has been infeasible the rate is enlarged geometrically.
    let mut points: Vec<(f64, f64)> = Vec::new(); // (α, g) of informative infeasible probes
    let mut infeasible_run = 0; // consecutive infeasible estimate probes
    let mut above: Option<(f64, f64)> = None; // the smallest infeasible probe
    let mut widths: Vec<f64> = Vec::new();
    while !log.exhausted() {
        let lo_rate = lo.certified;
        let hi = above.map(|a| a.0);
        if lo_rate >= limit || hi.is_some_and(|h| h - lo_rate <= tol) {
            break;
        }
        let (rate, rule) = match above {
            None => ((lo_rate + step).min(limit), StepRule::Bracket),
            Some((h, g_h)) => {
                let (l, w) = (lo_rate, h - lo_rate);
                let inside = |r: f64| r.is_finite() && r > l && r < h;
                let stalled = widths.len() >= 3 && widths[widths.len() - 1] > 0.5 * widths[widths.len() - 3];
                // α* is about halfway between an infeasible probe and its certificate; after two
                // infeasible estimates in a row, the secant of g through them instead.
                let estimate = if infeasible_run >= 2 && points.len() >= 2 {
                    let ((a1, g1), (a2, g2)) = (points[points.len() - 2], points[points.len() - 1]);
                    a2 - g2 * (a2 - a1) / (g2 - g1)
                } else {
                    h - 0.5 * g_h
                };
                match (stalled, inside(estimate)) {
                    (false, true) => {
                        // Beside the estimate, on the side of the end that is farther from it:
                        // one probe there brings that end within the tolerance.
                        // Kept off the ends by 5 % of the bracket for progress, but never by more
                        // than 2/3 of the tolerance: a probe that close to an end closes the
                        // bracket if it falls on the other side.
                        let side = if estimate - l > h - estimate { -1.0 } else { 1.0 };
                        let keep = (0.05 * w).min(2.0 * tol / 3.0);
                        ((estimate + side * tol / 3.0).clamp(l + keep, h - keep), StepRule::Estimate)
                    }
                    _ => (0.5 * (l + h), StepRule::Bisection),
                }
            }
        };
        let t0 = Instant::now();
        let scaling = next_scaling(policy, &base, lo.x.as_ref());
        let (mut p, st) = margin_probe(sys, pc, rate, &scaling, lmi)?;
        record(log, &p, st, rule, t0);
        if p.t.is_nan() && scaling != base {
            // The continuation scaling did not suit this rate: once more in the base scaling.
            let t0 = Instant::now();
            let (q, st) = margin_probe(sys, pc, rate, &base, lmi)?;
            record(log, &q, st, rule, t0);
            p = q;
        }
        let feasible = p.t > 0.0;
        let g = rate - p.certified;
        // A point enters the secant model only with an informative certificate: far above α* an
        // infeasible probe's X certifies little (less than is already known).
        let informative = g.is_finite() && !feasible && p.certified >= lo.certified;
        if informative {
            points.push((rate, g.max(0.0)));
        }
        infeasible_run = if rule == StepRule::Estimate && !feasible { infeasible_run + 1 } else { 0 };
        if feasible {
            if above.is_none() {
                step *= 2.0;
            }
        } else if above.is_none_or(|(a, _)| rate < a) {
            // An uninformative certificate gives no estimate: g = ∞ puts it outside the bracket.
            above = Some((rate, if informative { g.max(0.0) } else { f64::INFINITY }));
        }
        let proven = if feasible { p.certified.max(rate) } else { p.certified };
        if proven > lo.certified {
            lo = Probe { certified: proven, ..p };
        }
        if let Some((h, _)) = above {
            widths.push(h - lo.certified);
        }
    }
    let hi = above.map(|a| a.0);
    // A point certifying more than the limit certifies the limit (monotonicity): the search
    // reports nothing above its range.
    lo.certified = lo.certified.min(limit);
    Ok(PartSearch { lo: Some(lo), hi })
}

/// The claimed rate of a final design given a certified rate `f` of the search: the design's
/// LMIs are solved at f − tol/4 (off the boundary the search ended on, where an objective such as
/// the smallest input bound would be unbounded) and claimed a rate margin below that.
fn claimable(f: f64, tol: f64, user_margin: Option<f64>) -> f64 {
    let design_rate = (f - 0.25 * tol).max(0.5 * f);
    let margin = user_margin.unwrap_or_else(|| default_rate_margin(design_rate));
    (design_rate - margin).max(0.5 * design_rate)
}

/// Settings of a part's final design at claimed rate `rate` whose design rate stays ≤ `feasible`.
fn final_controller(s: &ControllerSettings, rate: f64, feasible: f64, scaling: StateScaling) -> ControllerSettings {
    let margin = s.rate_margin.unwrap_or_else(|| default_rate_margin(rate)).min((feasible - rate).max(0.0));
    ControllerSettings { decay_rate: rate, rate_margin: Some(margin), scaling: Scaling::Given(scaling), ..s.clone() }
}

/// The search's common tail: the final designs at the largest claimable rate, backing off on
/// failure. `feasible_c`/`feasible_o` are probed-feasible rates of each part with their X.
struct Finals<'a> {
    sys: &'a PolytopicSystem,
    dual: &'a PolytopicSystem,
    controller: Option<&'a ControllerSettings>,
    observer: Option<(&'a ObserverSettings, f64)>,
    tol: f64,
}

/// Interior-point iterations the final design gets in the probe's scaling before the default
/// scaling is tried (under [`Scaling::Auto`]): the wing's probes and designs that solve take a few
/// tens, while a design whose objective the probe's scaling does not suit can run most of the
/// budget ([`LmiSettings::max_iter`]) before it fails verification.
pub const FIRST_ATTEMPT_ITERATIONS: u32 = 60;

thread_local! {
    /// Set on the second thread of [`beside_then`]: a design solved there does not spawn a
    /// speculative attempt of its own (both cores are busy already).
    static ON_SIDE_THREAD: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether a final design's default-scaling attempt may run beside its first attempt: a second
/// core is there, and this is neither a rayon worker (whose pool has the cores' work already)
/// nor the second thread of [`beside_then`].
fn speculation_allowed() -> bool {
    rayon::current_thread_index().is_none() && !ON_SIDE_THREAD.get() && std::thread::available_parallelism().is_ok_and(|n| n.get() >= 2)
}

/// Runs `first` and then `second` on another thread while `main` runs on this one. `keep` says
/// of `main`'s result which of the two results are needed; the solves of one that is not are
/// cancelled ([`with_cancel`]) and its result dropped. A panic on the other thread is resumed
/// here. One thread beside, whatever is queued on it: two cores stay two busy threads.
fn beside_then<A, B: Send, C: Send>(
    first: impl FnOnce() -> B + Send,
    second: impl FnOnce() -> C + Send,
    main: impl FnOnce() -> A,
    keep: impl FnOnce(&A) -> (bool, bool),
) -> (A, Option<B>, Option<C>) {
    let flags = [Arc::new(AtomicBool::new(false)), Arc::new(AtomicBool::new(false))];
    std::thread::scope(|scope| {
        let [f1, f2] = flags.clone();
        let other = scope.spawn(move || {
            ON_SIDE_THREAD.set(true);
            let b = with_cancel(f1, first);
            (b, with_cancel(f2, second))
        });
        let a = main();
        let (keep_b, keep_c) = keep(&a);
        for (flag, kept) in flags.iter().zip([keep_b, keep_c]) {
            if !kept {
                flag.store(true, Ordering::Relaxed);
            }
        }
        let (b, c) = other.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        (a, keep_b.then_some(b), keep_c.then_some(c))
    })
}

/// [`beside_then`] with one job beside `main`, kept when `needed` says so.
fn beside<A, B: Send>(side: impl FnOnce() -> B + Send, main: impl FnOnce() -> A, needed: impl FnOnce(&A) -> bool) -> (A, Option<B>) {
    let (a, b, _) = beside_then(side, || (), main, |a| (needed(a), false));
    (a, b)
}

/// One part's final design as planned by [`FinalPlan::new`]: its own settings at `rate`, solved
/// no higher than the probed `cap`, in the scaling of the probe's X; under [`Scaling::Auto`] a
/// doubtful outcome — or a solve still running after [`FIRST_ATTEMPT_ITERATIONS`] — is solved
/// once more with the default policy (the probe's scaling may not suit the design's objective),
/// and a first attempt cut short gets its full iteration budget when that fails too.
///
/// A design with an objective or a bound (no probe point can be it) runs the default policy's
/// attempt on a second core beside the first ([`speculation_allowed`]): it is used exactly when
/// the sequential order would have solved it, and cancelled (not counted) when the first attempt
/// is good — the same design either way, sooner when the first attempt fails.
struct FinalPlan<'a> {
    sys: &'a PolytopicSystem,
    part: DesignPart,
    /// The design's settings at the rate (full iteration budget).
    full: ControllerSettings,
    /// The first attempt's: the probe's scaling, its iterations capped.
    first: ControllerSettings,
    /// The second attempt's: the default scaling policy.
    again: ControllerSettings,
    candidate: Option<Candidate<'a>>,
    /// Whether the first attempt's outcome can call for the second.
    auto: bool,
    /// Whether the first attempt is cut short of the full budget.
    capped: bool,
    /// Whether the second attempt is worth starting beside the first (an objective of its own).
    speculate: bool,
}

impl<'a> FinalPlan<'a> {
    fn new(sys: &'a PolytopicSystem, settings: &ControllerSettings, part: DesignPart, rate: f64, cap: &'a Probe) -> Self {
        let base = base_scaling(&settings.scaling, sys);
        let full = final_controller(settings, rate, cap.certified, next_scaling(&settings.scaling, &base, cap.x.as_ref()));
        // The probe's own point, when the design has no objective of its own and it passes the
        // design's LMIs (it certifies `cap.certified` ≥ the design rate): no solve.
        let candidate = match (&cap.x, &cap.m) {
            (Some(x), Some(m)) => Some(Candidate { x, m }),
            _ => None,
        };
        let auto = settings.scaling == Scaling::Auto;
        let budget = full.lmi.max_iter;
        // Only a probe's scaling is cut short: without a probe point the first attempt is already
        // in the default scaling.
        let first_budget = if auto && cap.x.is_some() { budget.min(FIRST_ATTEMPT_ITERATIONS) } else { budget };
        let first = ControllerSettings { lmi: LmiSettings { max_iter: first_budget, ..full.lmi.clone() }, ..full.clone() };
        let again = ControllerSettings { scaling: Scaling::Auto, ..full.clone() };
        let own_objective = full.objective != ControllerObjective::Feasibility
            || full.input_bound.is_some()
            || full.output_bound.is_some()
            || !full.pole_region.is_empty();
        let speculate = auto && cap.x.is_some() && own_objective;
        FinalPlan { sys, part, full, first, again, candidate, auto, capped: first_budget < budget, speculate }
    }

    fn first_attempt(&self) -> Result<crate::theorems::Core> {
        decay_core_from(self.sys, &self.first, self.part, self.candidate)
    }

    fn second_attempt(&self) -> Result<crate::theorems::Core> {
        decay_core(self.sys, &self.again, self.part)
    }

    /// Whether the second attempt's result is used after `first`.
    fn needs_second(&self, first: &Result<crate::theorems::Core>) -> bool {
        self.auto && matches!(first, Ok(c) if c.status.is_doubtful())
    }

    /// The design from the first attempt's outcome and, when it ran beside, the second's.
    fn finish(&self, first: Result<crate::theorems::Core>, again: Option<Result<crate::theorems::Core>>) -> Result<crate::theorems::Core> {
        let mut core = first?;
        if !(core.status.is_doubtful() && self.auto) {
            return Ok(core);
        }
        let again = match again {
            Some(again) => again?,
            None => self.second_attempt()?,
        };
        let mut solves = core.solves + again.solves;
        let cut_short = self.capped && core.solution.iterations >= self.first.lmi.max_iter;
        core = if again.status.is_feasible() {
            again
        } else if cut_short {
            let full = decay_core_from(self.sys, &self.full, self.part, None)?;
            solves += full.solves;
            full
        } else {
            core
        };
        core.solves = solves;
        Ok(core)
    }

    /// The design, its second attempt beside the first when that is worth it and allowed.
    fn solve(&self) -> Result<crate::theorems::Core> {
        if self.speculate && speculation_allowed() {
            let (first, again) = beside(|| self.second_attempt(), || self.first_attempt(), |f| self.needs_second(f));
            self.finish(first, again)
        } else {
            self.finish(self.first_attempt(), None)
        }
    }

    /// The design with `other` (another part's design) on the thread beside, queued before this
    /// design's second attempt when that is worth starting: one thread beside, not two. `other`
    /// is cancelled when this design fails with an error (then the result, as when the two run
    /// one after the other).
    fn solve_with<B: Send>(&self, other: impl FnOnce() -> B + Send) -> (Result<crate::theorems::Core>, Option<B>) {
        if self.speculate {
            let (first, other, again) =
                beside_then(other, || self.second_attempt(), || self.first_attempt(), |f| (f.is_ok(), self.needs_second(f)));
            (self.finish(first, again), other)
        } else {
            beside(other, || self.solve(), |c| c.is_ok())
        }
    }
}

/// A part's final design core and the seconds it took.
type Timed = (Result<crate::theorems::Core>, f64);

impl Finals<'_> {
    /// The controller's final design core at `alpha` (see [`FinalPlan`]).
    fn controller_core(&self, cs: &ControllerSettings, alpha: f64, p: &Probe) -> Timed {
        let t0 = Instant::now();
        (FinalPlan::new(self.sys, cs, DesignPart::Controller, alpha, p).solve(), t0.elapsed().as_secs_f64())
    }
    /// The observer's final design core at k·`alpha`.
    fn observer_core(&self, os: &ObserverSettings, k: f64, alpha: f64, p: &Probe) -> Timed {
        let t0 = Instant::now();
        let dual = observer_as_dual(os);
        (FinalPlan::new(self.dual, &dual, DesignPart::Observer, k * alpha, p).solve(), t0.elapsed().as_secs_f64())
    }

    /// Both parts' final designs at `alpha` (the observer's at k·α). The two are independent: with
    /// a second core ([`speculation_allowed`]) the observer's is solved beside the controller's,
    /// on the one thread that also takes the controller's second attempt after it
    /// ([`FinalPlan::solve_with`]); it is cancelled when the controller's fails with an error,
    /// which is then the result, as when they run one after the other. The log has the
    /// controller's step first either way.
    fn solve_at(
        &self,
        alpha: f64,
        feasible: (Option<&Probe>, Option<&Probe>),
        rule: StepRule,
        log: &mut Log,
    ) -> Result<(Option<ControllerDesign>, Option<ObserverDesign>)> {
        let parts = (self.controller.zip(feasible.0), self.observer.zip(feasible.1));
        let (c, o) = match parts {
            (Some((cs, pc)), Some(((os, k), po))) if speculation_allowed() => {
                let t0 = Instant::now();
                let plan = FinalPlan::new(self.sys, cs, DesignPart::Controller, alpha, pc);
                let (core, o) = plan.solve_with(|| self.observer_core(os, k, alpha, po));
                (Some((core, t0.elapsed().as_secs_f64())), o)
            }
            (c, o) => {
                let c = c.map(|(cs, pc)| self.controller_core(cs, alpha, pc));
                if let Some((Err(_), _)) = &c { (c, None) } else { (c, o.map(|((os, k), po)| self.observer_core(os, k, alpha, po))) }
            }
        };
        let mut out = (None, None);
        if let Some((core, seconds)) = c {
            let (core, t0) = (core?, Instant::now());
            log.solves += core.solves;
            let d = controller_design(self.sys, alpha, core);
            log.push(design_step(DesignPart::Controller, rule, alpha, d.status, d.solves, seconds + t0.elapsed().as_secs_f64()));
            out.0 = Some(d);
        }
        if let (Some((core, seconds)), Some((_, k))) = (o, self.observer) {
            let (core, t0) = (core?, Instant::now());
            let rate = k * alpha;
            log.solves += core.solves;
            let d = observer_design(self.sys, rate, core);
            log.push(design_step(DesignPart::Observer, rule, rate, d.status, d.solves, seconds + t0.elapsed().as_secs_f64()));
            out.1 = Some(d);
        }
        Ok(out)
    }
}

/// The observer's settings as the dual system's state-feedback settings (see [`crate::theorems`]).
fn observer_as_dual(os: &ObserverSettings) -> ControllerSettings {
    crate::theorems::observer_dual_settings(os)
}

fn design_step(part: DesignPart, rule: StepRule, rate: f64, status: LmiStatus, solves: usize, seconds: f64) -> SearchStep {
    SearchStep {
        part,
        kind: StepKind::Design,
        rule,
        rate,
        margin: None,
        certified: None,
        feasible: status.is_feasible(),
        status,
        solves,
        seconds,
    }
}

fn designs_ok(d: &(Option<ControllerDesign>, Option<ObserverDesign>)) -> bool {
    d.0.as_ref().is_none_or(|c| c.status.is_feasible()) && d.1.as_ref().is_none_or(|o| o.status.is_feasible())
}

/// Backoffs tried after a final design fails.
const BACKOFFS: usize = 4;
/// The first backoff step relative to the rate (steps grow ×4): max(tol, this × α).
const BACKOFF_REL: f64 = 1e-3;

/// The largest decay rate of `target` on `sys` and the verified design at it.
///
/// The rate is bracketed to `search.tol` (absolute, s⁻¹) and the returned design is the solve of
/// the target's own problem (objective, bounds, observer rule) at a rate that was probed feasible;
/// its status and verification are that solve's. See the module documentation for the method and
/// why it is sound (monotonicity in α).
///
/// # Errors
/// Invalid settings and solver set-up failures. No stabilising design, an unverifiable design and
/// an exhausted budget are outcomes in the report, not errors.
pub fn max_decay_rate(sys: &PolytopicSystem, target: &DecayTarget, search: &DecaySearchSettings) -> Result<DecaySearch> {
    search.validate()?;
    let pc = match target {
        DecayTarget::StateFeedback(c) => c.pair_conditions(),
        DecayTarget::Observer(o) => o.pair_conditions(),
        DecayTarget::OutputFeedback { controller, observer, .. } => {
            // The larger of the two problems.
            let (c, o) = (controller.pair_conditions(), observer.pair_conditions());
            if c.block_count(sys.len()) >= o.block_count(sys.len()) { c } else { o }
        }
    };
    crate::theorems::check_design_size(sys, pc)?;
    let t_start = Instant::now();
    let dual = sys.dual();
    let (controller, observer) = match target {
        DecayTarget::StateFeedback(c) => (Some(c), None),
        DecayTarget::Observer(o) => (None, Some((o, 1.0))),
        DecayTarget::OutputFeedback { controller, observer, observer_factor } => {
            if !(observer_factor.is_finite() && *observer_factor > 0.0) {
                return Err(LmiError::InvalidSetting {
                    name: "observer_factor",
                    reason: format!("must be positive, got {observer_factor}"),
                });
            }
            (Some(controller), Some((observer, *observer_factor)))
        }
    };
    if let Some(c) = controller {
        c.validate()?;
    }
    if let Some((o, _)) = observer {
        observer_as_dual(o).validate()?;
    }
    // Bounds and pole regions are not in the probes' LMIs: bisection on the design itself.
    let fixed_bounds = controller.is_some_and(|c| c.input_bound.is_some() || c.output_bound.is_some() || !c.pole_region.is_empty())
        || observer.is_some_and(|(o, _)| !o.pole_region.is_empty());
    let method = if fixed_bounds { SearchMethod::Bisection } else { search.method };
    let finals = Finals { sys, dual: &dual, controller, observer, tol: search.tol };
    let mut log = Log { steps: Vec::new(), solves: 0, budget: search.max_solves };
    let mut result = match method {
        SearchMethod::Margin => margin_search(&finals, search, &mut log)?,
        SearchMethod::Bisection => bisection_search(&finals, search, &mut log)?,
    };
    result.report.method = method;
    result.report.solves = log.solves;
    result.report.steps = log.steps;
    result.report.seconds = t_start.elapsed().as_secs_f64();
    Ok(result)
}

fn report(outcome: SearchOutcome, bracket: (f64, Option<f64>), limited_by: Option<DesignPart>, message: String) -> DecaySearchReport {
    DecaySearchReport {
        outcome,
        method: SearchMethod::Margin,
        decay_rate: None,
        observer_decay_rate: None,
        bracket,
        limited_by,
        solves: 0,
        steps: Vec::new(),
        seconds: 0.0,
        message,
    }
}

fn finish(
    mut rep: DecaySearchReport,
    designs: (Option<ControllerDesign>, Option<ObserverDesign>),
    alpha: f64,
    factor: Option<f64>,
    controller_present: bool,
) -> DecaySearch {
    if rep.outcome.has_design() {
        if controller_present {
            rep.decay_rate = Some(alpha);
            rep.observer_decay_rate = factor.map(|k| k * alpha);
        } else {
            rep.decay_rate = Some(alpha);
            rep.observer_decay_rate = Some(alpha);
        }
    }
    DecaySearch { report: rep, controller: designs.0, observer: designs.1 }
}

fn margin_search(f: &Finals<'_>, search: &DecaySearchSettings, log: &mut Log) -> Result<DecaySearch> {
    let tol = search.tol;
    let zero = Probe { rate: 0.0, t: 0.0, x: None, m: None, certified: 0.0 };
    let mut limited_by = None;
    // The controller's search (or the observer's when it is alone).
    let (mut pc, mut po): (Option<Probe>, Option<Probe>) = (None, None);
    let mut bracket = (0.0, None);
    if let Some(cs) = f.controller {
        let s = search_part(f.sys, DesignPart::Controller, cs.pair_conditions(), &cs.scaling, &cs.lmi, search.max_rate, tol, log)?;
        bracket = (s.lo.as_ref().map_or(0.0, |p| p.certified), s.hi);
        limited_by = Some(DesignPart::Controller);
        match s.lo {
            Some(p) => pc = Some(p),
            None => {
                let designs = f.solve_at(0.0, (Some(&zero), f.observer.map(|_| &zero)), StepRule::Final, log)?;
                let rep = report(
                    SearchOutcome::NoStabilisingDesign,
                    bracket,
                    limited_by,
                    "no stabilising controller: the decay LMIs have no strictly feasible point even at α = 0 (try another hull, or scale the states)"
                        .into(),
                );
                return Ok(finish(rep, designs, 0.0, None, true));
            }
        }
    }
    if let Some((os, k)) = f.observer {
        let dual_pairs = os.pair_conditions();
        let limit = pc.as_ref().map_or(search.max_rate, |p| k * p.certified);
        if pc.is_some() {
            // The rule: observer at k·α. Check it at the controller's result first.
            let base = base_scaling(&os.scaling, f.dual);
            let t0 = Instant::now();
            let check = |probe: &Probe, status: LmiStatus, t0: Instant, log: &mut Log| {
                log.solves += 1;
                log.push(SearchStep {
                    part: DesignPart::Observer,
                    kind: StepKind::Margin,
                    rule: StepRule::Check,
                    rate: limit,
                    margin: (!probe.t.is_nan()).then_some(probe.t),
                    certified: probe.certified.is_finite().then_some(probe.certified),
                    feasible: probe.feasible(),
                    status,
                    solves: 1,
                    seconds: t0.elapsed().as_secs_f64(),
                });
            };
            let (mut probe, status) = normalised_probe(f.dual, dual_pairs, limit, None, &base, &os.lmi)?;
            check(&probe, status, t0, log);
            if probe.t.is_nan() {
                // The normalised probe failed to solve: the plain margin decides.
                let t0 = Instant::now();
                let (q, status) = margin_probe(f.dual, dual_pairs, limit, &base, &os.lmi)?;
                check(&q, status, t0, log);
                probe = q;
            }
            if probe.feasible() {
                po = Some(Probe { certified: probe.certified.max(limit), ..probe });
            }
        }
        if po.is_none() {
            let s = search_part(f.dual, DesignPart::Observer, dual_pairs, &os.scaling, &os.lmi, limit, k * tol, log)?;
            match s.lo {
                // The observer reached its rule's rate: the controller still sets the rate.
                Some(p) if pc.is_some() && p.certified >= limit => po = Some(p),
                Some(p) => {
                    bracket = (p.certified / k, s.hi.map(|h| h / k));
                    limited_by = Some(DesignPart::Observer);
                    po = Some(p);
                }
                None => {
                    let designs = f.solve_at(0.0, (pc.as_ref().map(|_| &zero), Some(&zero)), StepRule::Final, log)?;
                    let rep = report(
                        SearchOutcome::NoStabilisingDesign,
                        (0.0, Some(0.0)),
                        Some(DesignPart::Observer),
                        "no stable observer: the observer's decay LMIs have no strictly feasible point even at α = 0 (is (A, C) detectable on every vertex?)".into(),
                    );
                    return Ok(finish(rep, designs, 0.0, Some(k), f.controller.is_some()));
                }
            }
        }
    }
    // The claimed rate: as large as the probed-feasible rates allow for every part.
    let user_c = f.controller.and_then(|c| c.rate_margin);
    let user_o = f.observer.and_then(|(o, _)| o.rate_margin);
    let k = f.observer.map_or(1.0, |(_, k)| k);
    let mut alpha = f64::INFINITY;
    if let Some(p) = &pc {
        alpha = alpha.min(claimable(p.certified, tol, user_c));
    }
    if let Some(p) = &po {
        alpha = alpha.min(claimable(p.certified, k * tol, user_o) / k);
    }
    let at_max = bracket.1.is_none();
    let mut designs = f.solve_at(alpha, (pc.as_ref(), po.as_ref()), StepRule::Final, log)?;
    let mut backoff = 0;
    while !designs_ok(&designs) && backoff < BACKOFFS && alpha > 0.0 {
        alpha = (alpha - f.tol.max(BACKOFF_REL * alpha) * 4f64.powi(backoff as i32)).max(0.0);
        backoff += 1;
        designs = f.solve_at(alpha, (pc.as_ref(), po.as_ref()), StepRule::Backoff, log)?;
    }
    let ok = designs_ok(&designs);
    let closed = bracket.1.is_none_or(|h| h - bracket.0 <= tol * k.max(1.0) + 1e-12);
    let outcome = match (ok, at_max, closed) {
        (false, _, _) => SearchOutcome::DesignFailed,
        (true, true, _) => SearchOutcome::AtMaxRate,
        (true, false, true) => SearchOutcome::Found,
        (true, false, false) => SearchOutcome::BudgetExhausted,
    };
    let message = match outcome {
        SearchOutcome::DesignFailed => format!(
            "a rate was bracketed in [{:.6}, {}] but no design at or below it was verified",
            bracket.0,
            bracket.1.map_or("∞".into(), |h| format!("{h:.6}"))
        ),
        _ => format!(
            "largest decay rate {alpha:.6} (bracket [{:.6}, {}], set by the {}), verified design",
            bracket.0,
            bracket.1.map_or("max_rate".into(), |h| format!("{h:.6}")),
            limited_by.map_or("design".into(), |p| p.to_string())
        ),
    };
    let rep = report(outcome, bracket, limited_by, message);
    Ok(finish(rep, designs, alpha, f.observer.map(|(_, k)| k), f.controller.is_some()))
}

fn bisection_search(f: &Finals<'_>, search: &DecaySearchSettings, log: &mut Log) -> Result<DecaySearch> {
    // Each probe is the design itself, verified: a design at rate a is what `solve_at` returns
    // when every part's design rate is feasible (`feasible` holds the part's own rate: no cap).
    let unbounded = Probe { rate: f64::INFINITY, t: 0.0, x: None, m: None, certified: f64::INFINITY };
    let probes = (f.controller.map(|_| &unbounded), f.observer.map(|_| &unbounded));
    let at = |a: f64, rule: StepRule, log: &mut Log| f.solve_at(a, probes, rule, log);
    let d0 = at(0.0, StepRule::Start, log)?;
    if !designs_ok(&d0) {
        let rep = report(SearchOutcome::NoStabilisingDesign, (0.0, Some(0.0)), None, "no verified design even at α = 0".into());
        return Ok(finish(rep, d0, 0.0, f.observer.map(|(_, k)| k), f.controller.is_some()));
    }
    let dmax = at(search.max_rate, StepRule::Expand, log)?;
    if designs_ok(&dmax) {
        let rep = report(SearchOutcome::AtMaxRate, (search.max_rate, None), None, "max_rate itself has a verified design".into());
        return Ok(finish(rep, dmax, search.max_rate, f.observer.map(|(_, k)| k), f.controller.is_some()));
    }
    let (mut lo, mut hi, mut best) = (0.0, search.max_rate, d0);
    while hi - lo > search.tol && !log.exhausted() {
        let mid = 0.5 * (lo + hi);
        let d = at(mid, StepRule::Bisection, log)?;
        if designs_ok(&d) {
            lo = mid;
            best = d;
        } else {
            hi = mid;
        }
    }
    let outcome = if hi - lo <= search.tol { SearchOutcome::Found } else { SearchOutcome::BudgetExhausted };
    let rep =
        report(outcome, (lo, Some(hi)), None, format!("largest verified decay rate {lo:.6} by bisection (bracket [{lo:.6}, {hi:.6}])"));
    Ok(finish(rep, best, lo, f.observer.map(|(_, k)| k), f.controller.is_some()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    /// A small problem: X ⪰ I, min tr X (a few interior-point iterations).
    fn small_solve() -> Result<crate::LmiSolution> {
        let mut p = LmiProblem::new();
        let x = p.sym_var(3);
        p.psd(Expr::sym(x).sub(&Expr::identity(3, 1.0)), 0.0, "X ⪰ I")?;
        p.minimize_trace(x);
        solve(&p, &LmiSettings::default())
    }

    #[test]
    fn both_jobs_beside_run_in_turn_on_one_other_thread_without_speculating() {
        let here = std::thread::current().id();
        let (a, b, c) =
            beside_then(|| (std::thread::current().id(), speculation_allowed()), || std::thread::current().id(), || 7, |a| (*a == 7, true));
        let ((first_thread, allowed), second_thread) = (b.unwrap(), c.unwrap());
        assert_eq!(a, 7);
        assert_ne!(first_thread, here);
        assert_eq!(first_thread, second_thread);
        assert!(!allowed, "a design on the thread beside must not spawn a speculative attempt of its own");
    }

    #[test]
    fn a_job_beside_that_is_not_needed_has_its_solves_cancelled() {
        // The second job starts after the first's pause, by when `main` has returned and `keep`
        // has refused it: its solve stops as interrupted (what it saw is recorded, as the result
        // itself is dropped). The first, kept, solves.
        let seen = Mutex::new(None);
        let (_, first, second) = beside_then(
            || {
                std::thread::sleep(std::time::Duration::from_millis(200));
                small_solve().map(|s| s.status)
            },
            || *seen.lock().unwrap() = Some(matches!(small_solve(), Err(LmiError::Interrupted))),
            || (),
            |_| (true, false),
        );
        assert_eq!(first.unwrap().unwrap(), LmiStatus::Solved);
        assert!(second.is_none());
        assert_eq!(*seen.lock().unwrap(), Some(true), "the refused job's solve ran to its end");
    }

    #[test]
    fn a_panic_beside_reaches_the_caller() {
        let r = std::panic::catch_unwind(|| beside(|| panic!("beside"), || 1, |_| true));
        assert!(r.is_err());
    }
}
