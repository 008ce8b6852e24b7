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
//! The number of pair LMIs is R(R−1)/2 (276 for the wing's 24 vertices); each pair block is built
//! from per-vertex terms computed once, so assembly is linear in the number of blocks.

use crate::error::{LmiError, Result};
use crate::expr::Expr;
use crate::problem::LmiProblem;
use crate::solve::{LmiSettings, LmiSolution, LmiStatus, solve};
use crate::system::PolytopicSystem;
use faer::linalg::solvers::DenseSolveCore;
use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};

/// What the controller LMIs optimise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub enum ControllerObjective {
    /// Feasibility only, normalised by X ⪰ I (or φ² I ⪯ X when a state bound is set). (Default.)
    #[default]
    Feasibility,
    /// Minimise the input bound μ (with ‖x(0)‖ ≤ `initial_state_bound`): gives moderate gains.
    MinInputBound,
}

/// Settings of the decay-rate state-feedback (controller) LMIs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerSettings {
    /// Decay rate α ≥ 0.
    pub decay_rate: f64,
    /// Margin ε of the strict inequalities (… ⪯ −ε I). Default 1e-6.
    pub strict_margin: f64,
    /// Include the pair conditions r < s (default true; without them the design is only valid for
    /// inputs matrices common to all vertices).
    pub pairs: bool,
    /// Objective. Default [`ControllerObjective::Feasibility`].
    pub objective: ControllerObjective,
    /// φ: a bound on ‖x(0)‖, used by the input/output constraints (φ² I ⪯ X).
    pub initial_state_bound: Option<f64>,
    /// μ: a fixed input bound ‖u(t)‖ ≤ μ (needs φ).
    pub input_bound: Option<f64>,
    /// λ: a fixed output bound ‖y(t)‖ ≤ λ (needs φ).
    pub output_bound: Option<f64>,
    /// Solver settings.
    pub lmi: LmiSettings,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        ControllerSettings {
            decay_rate: 0.0,
            strict_margin: 1e-6,
            pairs: true,
            objective: ControllerObjective::Feasibility,
            initial_state_bound: None,
            input_bound: None,
            output_bound: None,
            lmi: LmiSettings::default(),
        }
    }
}

impl ControllerSettings {
    fn validate(&self) -> Result<()> {
        if !(self.decay_rate.is_finite() && self.decay_rate >= 0.0) {
            return Err(LmiError::InvalidSetting {
                name: "decay_rate",
                reason: format!("must be finite and ≥ 0, got {}", self.decay_rate),
            });
        }
        if !(self.strict_margin.is_finite() && self.strict_margin >= 0.0) {
            return Err(LmiError::InvalidSetting { name: "strict_margin", reason: "must be finite and ≥ 0".into() });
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
}

/// What the observer LMIs optimise.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum ObserverObjective {
    /// Feasibility only, normalised by P ⪰ I. Gains can be large.
    Feasibility,
    /// Minimise κ with P ⪰ I and [I N_rᵀ; N_r κ² I]-type bounds, so ‖K_r‖ ≤ κ: moderate gains.
    /// (Default.)
    #[default]
    MinGain,
}

/// Settings of the decay-rate observer LMIs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObserverSettings {
    /// Decay rate α ≥ 0 of the estimation error.
    pub decay_rate: f64,
    /// Objective. Default [`ObserverObjective::MinGain`].
    pub objective: ObserverObjective,
    /// Margin of the strict inequalities. Default 1e-6.
    pub strict_margin: f64,
    /// Include the pair conditions (default true).
    pub pairs: bool,
    /// Solver settings.
    pub lmi: LmiSettings,
}

impl Default for ObserverSettings {
    fn default() -> Self {
        ObserverSettings {
            decay_rate: 0.0,
            objective: ObserverObjective::MinGain,
            strict_margin: 1e-6,
            pairs: true,
            lmi: LmiSettings::default(),
        }
    }
}

/// A state-feedback design u = −Σ w_r F_r x.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[must_use = "the LMIs may be infeasible: check `status`"]
pub struct ControllerDesign {
    /// Outcome (gains are present only when feasible).
    pub status: LmiStatus,
    /// Decay rate α designed for.
    pub decay_rate: f64,
    /// Vertex gains F_r (m × n), row-major nested vectors.
    pub gains: Option<Vec<Vec<Vec<f64>>>>,
    /// X = P₁ (n × n).
    pub x: Option<Vec<Vec<f64>>>,
    /// The optimised input bound μ (for [`ControllerObjective::MinInputBound`]).
    pub input_bound: Option<f64>,
    /// max over vertices of the spectral abscissa of A_r − B_r F_r (≤ −α when feasible).
    pub vertex_abscissa: Option<f64>,
    /// The LMI solution (status, timings, verification).
    pub solution: LmiSolution,
}

/// An observer design x̂' = A x̂ + B u + Σ w_r K_r (y − C x̂).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[must_use = "the LMIs may be infeasible: check `status`"]
pub struct ObserverDesign {
    /// Outcome.
    pub status: LmiStatus,
    /// Decay rate α designed for.
    pub decay_rate: f64,
    /// Vertex gains K_r (n × q).
    pub gains: Option<Vec<Vec<Vec<f64>>>>,
    /// P = P₂ (n × n).
    pub p: Option<Vec<Vec<f64>>>,
    /// max over vertices of the spectral abscissa of A_r − K_r C_r.
    pub vertex_abscissa: Option<f64>,
    /// The gain bound κ ≥ maxᵣ ‖K_r‖ (for [`ObserverObjective::MinGain`]).
    pub gain_bound: Option<f64>,
    /// The LMI solution.
    pub solution: LmiSolution,
}

/// Theorem 1: controller and observer.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[must_use = "the LMIs may be infeasible: check `status`"]
pub struct OutputFeedbackDesign {
    /// Solved (inaccurate) only when both parts are.
    pub status: LmiStatus,
    /// The controller part.
    pub controller: ControllerDesign,
    /// The observer part.
    pub observer: ObserverDesign,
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

struct Core {
    x: Mat<f64>,
    m: Vec<Mat<f64>>,
    mu2: Option<f64>,
    solution: LmiSolution,
}

/// The decay-rate state-feedback LMIs on `sys`.
fn decay_core(sys: &PolytopicSystem, s: &ControllerSettings) -> Result<Core> {
    s.validate()?;
    let (n, m, rn) = (sys.nstates(), sys.ninputs(), sys.len());
    let alpha = s.decay_rate;
    let mut prob = LmiProblem::new();
    let xv = prob.sym_var(n);
    let mv: Vec<_> = (0..rn).map(|_| prob.mat_var(m, n)).collect();
    let x = Expr::sym(xv);
    let ms: Vec<Expr> = mv.iter().map(|v| Expr::mat(*v)).collect();
    // G_r = A_r X + X A_rᵀ + 2α X.
    let g: Vec<Expr> = (0..rn).map(|r| x.lmul(sys.a(r).as_ref()).plus_t().add(&x.scale(2.0 * alpha))).collect();
    // B_r M_s + (B_r M_s)ᵀ.
    let bm = |r: usize, q: usize| ms[q].lmul(sys.b(r).as_ref()).plus_t();
    let phi2 = s.initial_state_bound.map(|p| p * p);
    prob.psd(x.sub(&Expr::identity(n, phi2.unwrap_or(1.0))), 0.0, "X ⪰ φ²I")?;
    for r in 0..rn {
        prob.nsd(g[r].sub(&bm(r, r)), s.strict_margin, format!("controller vertex {r}"))?;
    }
    if s.pairs {
        for r in 0..rn {
            for q in r + 1..rn {
                prob.nsd(g[r].add(&g[q]).sub(&bm(r, q)).sub(&bm(q, r)), 0.0, format!("controller pair ({r}, {q})"))?;
            }
        }
    }
    let mu2 = match s.objective {
        ControllerObjective::MinInputBound => {
            let t = prob.scalar_var();
            for r in 0..rn {
                let blk = Expr::block(&[vec![x.clone(), ms[r].t()], vec![ms[r].clone(), Expr::scalar_identity(t, m)]]);
                prob.psd(blk, 0.0, format!("input bound vertex {r}"))?;
            }
            prob.minimize_scalar(t, 1.0);
            Some(t)
        }
        ControllerObjective::Feasibility => None,
    };
    if let Some(mu) = s.input_bound {
        for r in 0..rn {
            let blk = Expr::block(&[vec![x.clone(), ms[r].t()], vec![ms[r].clone(), Expr::identity(m, mu * mu)]]);
            prob.psd(blk, 0.0, format!("input bound μ vertex {r}"))?;
        }
    }
    if let Some(lam) = s.output_bound {
        let q = sys.noutputs();
        for r in 0..rn {
            let cx = x.lmul(sys.c(r).as_ref());
            let blk = Expr::block(&[vec![x.clone(), cx.t()], vec![cx, Expr::identity(q, lam * lam)]]);
            prob.psd(blk, 0.0, format!("output bound vertex {r}"))?;
        }
    }
    let solution = solve(&prob, &s.lmi)?;
    let xval = xv.value(&solution.x);
    Ok(Core { x: xval, m: mv.iter().map(|v| v.value(&solution.x)).collect(), mu2: mu2.map(|t| t.value(&solution.x)), solution })
}

/// Decay-rate state feedback (Tanaka–Wang): u = −Σ w_r F_r x with F_r = M_r X⁻¹, all vertices
/// and (by default) all pairs r < s.
///
/// # Errors
/// Invalid settings and solver set-up failures. Infeasibility is `status`, not an error.
pub fn decay_state_feedback(sys: &PolytopicSystem, s: &ControllerSettings) -> Result<ControllerDesign> {
    let core = decay_core(sys, s)?;
    let status = core.solution.status;
    let (gains, x, abscissa) = if status.is_feasible() {
        let xinv = core.x.partial_piv_lu().inverse();
        let f: Vec<Mat<f64>> = core.m.iter().map(|m| m * &xinv).collect();
        let ab = (0..sys.len()).map(|r| spectral_abscissa((sys.a(r) - sys.b(r) * &f[r]).as_ref())).fold(f64::NEG_INFINITY, f64::max);
        (Some(f.iter().map(|m| to_rows(m.as_ref())).collect()), Some(to_rows(core.x.as_ref())), Some(ab))
    } else {
        (None, None, None)
    };
    Ok(ControllerDesign {
        status,
        decay_rate: s.decay_rate,
        gains,
        x,
        input_bound: core.mu2.filter(|_| status.is_feasible()).map(|t| t.max(0.0).sqrt()),
        vertex_abscissa: abscissa,
        solution: core.solution,
    })
}

/// Decay-rate observer: K_r = P⁻¹ N_r, error dynamics ė = Σ w_r (A_r − K_r C_r) e (vertices and
/// pairs).
///
/// # Errors
/// Invalid settings and solver set-up failures.
pub fn decay_observer(sys: &PolytopicSystem, s: &ObserverSettings) -> Result<ObserverDesign> {
    let dual = sys.dual();
    // On the dual, the input bound with φ = 1 (P ⪰ I) bounds M̃_r P⁻¹ M̃_rᵀ ⪯ κ², hence
    // ‖K_r‖ = ‖P⁻¹ M̃_rᵀ‖ ≤ ‖P^{-1/2}‖·κ ≤ κ.
    let (objective, phi) = match s.objective {
        ObserverObjective::Feasibility => (ControllerObjective::Feasibility, None),
        ObserverObjective::MinGain => (ControllerObjective::MinInputBound, Some(1.0)),
    };
    let cs = ControllerSettings {
        decay_rate: s.decay_rate,
        strict_margin: s.strict_margin,
        pairs: s.pairs,
        objective,
        initial_state_bound: phi,
        lmi: s.lmi.clone(),
        ..Default::default()
    };
    let core = decay_core(&dual, &cs)?;
    let status = core.solution.status;
    let (gains, p, abscissa) = if status.is_feasible() {
        // Dual gain F̃_r = M̃_r P⁻¹; K_r = P⁻¹ N_r = P⁻¹ M̃_rᵀ = F̃_rᵀ.
        let pinv = core.x.partial_piv_lu().inverse();
        let k: Vec<Mat<f64>> = core.m.iter().map(|m| &pinv * m.transpose()).collect();
        let ab = (0..sys.len()).map(|r| spectral_abscissa((sys.a(r) - &k[r] * sys.c(r)).as_ref())).fold(f64::NEG_INFINITY, f64::max);
        (Some(k.iter().map(|m| to_rows(m.as_ref())).collect()), Some(to_rows(core.x.as_ref())), Some(ab))
    } else {
        (None, None, None)
    };
    let gain_bound = core.mu2.filter(|_| status.is_feasible()).map(|t| t.max(0.0).sqrt());
    Ok(ObserverDesign { status, decay_rate: s.decay_rate, gains, p, vertex_abscissa: abscissa, gain_bound, solution: core.solution })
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
    let status = match (c.status, o.status) {
        (LmiStatus::Solved, LmiStatus::Solved) => LmiStatus::Solved,
        (a, b) if a.is_feasible() && b.is_feasible() => LmiStatus::SolvedInaccurate,
        (a, _) if !a.is_feasible() => a,
        (_, b) => b,
    };
    Ok(OutputFeedbackDesign { status, controller: c, observer: o })
}

/// Result of a decay-rate bisection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecayRateReport {
    /// The largest decay rate found feasible (the lower end of the final bracket).
    pub decay_rate: f64,
    /// The smallest rate found infeasible (`None` when `max_rate` itself is feasible).
    pub infeasible_at: Option<f64>,
    /// Bracket width reached (≤ the tolerance unless the search stopped at `max_rate`).
    pub bracket: f64,
    /// LMI solves performed.
    pub solves: usize,
}

/// The largest α in [0, `max_rate`] for which `feasible(α)` holds, by bisection to an absolute
/// tolerance `tol` (feasibility in α is monotone for these LMIs: a design for α works for every
/// smaller rate).
///
/// # Errors
/// Propagates errors of `feasible`; [`LmiError::InvalidSetting`] for bad bounds, and when α = 0
/// is already infeasible (no stabilising design exists for these vertices).
pub fn max_decay_rate(mut feasible: impl FnMut(f64) -> Result<bool>, max_rate: f64, tol: f64) -> Result<DecayRateReport> {
    if !(max_rate.is_finite() && max_rate > 0.0 && tol > 0.0) {
        return Err(LmiError::InvalidSetting { name: "max_rate/tol", reason: "must be positive and finite".into() });
    }
    let mut solves = 1;
    if !feasible(0.0)? {
        return Err(LmiError::InvalidSetting { name: "decay_rate", reason: "the LMIs are infeasible even at decay rate 0".into() });
    }
    solves += 1;
    if feasible(max_rate)? {
        return Ok(DecayRateReport { decay_rate: max_rate, infeasible_at: None, bracket: 0.0, solves });
    }
    let (mut lo, mut hi) = (0.0, max_rate);
    while hi - lo > tol {
        let mid = 0.5 * (lo + hi);
        solves += 1;
        if feasible(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(DecayRateReport { decay_rate: lo, infeasible_at: Some(hi), bracket: hi - lo, solves })
}
