//! Compiling an [`LmiProblem`] to Clarabel, solving it, and verifying the answer.

use crate::error::{LmiError, Result};
use crate::problem::LmiProblem;
use crate::svec::{svec_index, svec_len};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use faer::Side;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

thread_local! {
    /// The cancel flag of the solves on this thread ([`with_cancel`]), if any.
    static CANCEL: RefCell<Option<Arc<AtomicBool>>> = const { RefCell::new(None) };
}

/// Runs `f` with its solves stopped (as [`LmiError::Interrupted`]) once `flag` is set: checked
/// after every interior-point iteration, like [`tp_core::interrupt`]. For a speculative solve
/// whose result may turn out not to be needed.
pub(crate) fn with_cancel<R>(flag: Arc<AtomicBool>, f: impl FnOnce() -> R) -> R {
    let before = CANCEL.replace(Some(flag));
    let out = f();
    CANCEL.set(before);
    out
}

/// Whether this thread's solves are cancelled ([`with_cancel`]).
fn cancelled() -> bool {
    CANCEL.with_borrow(|f| f.as_ref().is_some_and(|f| f.load(Ordering::Relaxed)))
}

/// Solver and verification settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LmiSettings {
    /// Clarabel's iteration limit. Default 200.
    pub max_iter: u32,
    /// Clarabel's time limit in seconds (∞ = none). Default ∞.
    pub time_limit: f64,
    /// Clarabel's own output. Default false (quiet).
    pub verbose: bool,
    /// Verification slack: block k passes when λ_min(F_k(x)) ≥ margin_k − `verify_tol`·max(1, ‖F_k(x)‖_max)
    /// and, for a strict block (margin > 0), λ_min > 0. Default 1e-7.
    pub verify_tol: f64,
    /// Clarabel's feasibility and gap tolerances (`tol_feas`, `tol_gap_abs`, `tol_gap_rel`).
    /// Default 1e-8 each.
    pub tol: f64,
}

impl Default for LmiSettings {
    fn default() -> Self {
        LmiSettings { max_iter: 200, time_limit: f64::INFINITY, verbose: false, verify_tol: 1e-7, tol: 1e-8 }
    }
}

/// What the solve means for the caller.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[must_use]
pub enum LmiStatus {
    /// Clarabel solved it (or, for a decay-rate search's feasibility design, the search's probe
    /// point was reused: see [`crate::CANDIDATE_STATUS`]) and every block passed verification.
    Solved,
    /// Clarabel reported `AlmostSolved` and every block passed verification: usable.
    SolvedInaccurate,
    /// The LMIs are infeasible, by Clarabel's certificate (`PrimalInfeasible`).
    Infeasible,
    /// Clarabel found only an approximate infeasibility certificate (`AlmostPrimalInfeasible`):
    /// not a proof. The theorems retry once with a new state scaling before reporting it.
    InfeasibleInaccurate,
    /// Clarabel reported dual infeasibility: the objective is unbounded below.
    Unbounded,
    /// Clarabel returned a point, but some block violates its margin: do not use it.
    VerificationFailed,
    /// Iteration/time limit, numerical error or lack of progress.
    SolverFailed,
}

tp_core::option_names!(LmiStatus, "LMI status", {
    "Solved" => Solved,
    "SolvedInaccurate" => SolvedInaccurate,
    "Infeasible" => Infeasible,
    "InfeasibleInaccurate" => InfeasibleInaccurate,
    "Unbounded" => Unbounded,
    "VerificationFailed" => VerificationFailed,
    "SolverFailed" => SolverFailed,
});

impl LmiStatus {
    /// Whether the returned variables satisfy every LMI (Solved or SolvedInaccurate).
    pub fn is_feasible(&self) -> bool {
        matches!(self, LmiStatus::Solved | LmiStatus::SolvedInaccurate)
    }
    /// Whether the verdict is a doubtful "no" that a rescaled solve may overturn: an inaccurate
    /// infeasibility certificate, a point that failed verification, or a solver failure.
    pub fn is_doubtful(&self) -> bool {
        matches!(self, LmiStatus::InfeasibleInaccurate | LmiStatus::VerificationFailed | LmiStatus::SolverFailed)
    }
    /// The status's name, as printed and as Python sees it.
    pub fn name(&self) -> &'static str {
        match self {
            LmiStatus::Solved => "Solved",
            LmiStatus::SolvedInaccurate => "SolvedInaccurate",
            LmiStatus::Infeasible => "Infeasible",
            LmiStatus::InfeasibleInaccurate => "InfeasibleInaccurate",
            LmiStatus::Unbounded => "Unbounded",
            LmiStatus::VerificationFailed => "VerificationFailed",
            LmiStatus::SolverFailed => "SolverFailed",
        }
    }
}

/// Eigenvalue check of one block.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BlockCheck {
    /// The block's label.
    pub label: String,
    /// λ_min(F(x)).
    pub min_eigenvalue: f64,
    /// The margin it had to meet.
    pub margin: f64,
    /// Whether it met it (within `verify_tol`).
    pub passed: bool,
}

/// The verification of a solution: every block's minimum eigenvalue against its margin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Verification {
    /// Per-block results.
    pub blocks: Vec<BlockCheck>,
    /// min over blocks of λ_min − margin (≥ −tolerance when passed).
    pub worst_slack: f64,
    /// Label of the block with the worst slack.
    pub worst_block: String,
    /// All blocks passed.
    pub passed: bool,
}

/// Result of [`solve`].
#[derive(Clone, Debug, Serialize, Deserialize)]
#[must_use = "an LMI solution may be infeasible: check `status`"]
pub struct LmiSolution {
    /// Our reading of the outcome.
    pub status: LmiStatus,
    /// Clarabel's own status, verbatim.
    pub solver_status: String,
    /// Decision variables (meaningful when `status.is_feasible()`).
    pub x: Vec<f64>,
    /// Objective value.
    pub objective: f64,
    /// Clarabel iterations.
    pub iterations: u32,
    /// Clarabel's solve time, seconds.
    pub solve_time: f64,
    /// Our time to compile the problem, seconds.
    pub setup_time: f64,
    /// Primal and dual residuals reported by Clarabel.
    pub residuals: (f64, f64),
    /// The eigenvalue verification.
    pub verification: Verification,
}

impl LmiSolution {
    /// Turns a non-feasible outcome into an error, for callers who want one.
    pub fn ensure_feasible(self) -> std::result::Result<Self, LmiError> {
        if self.status.is_feasible() {
            Ok(self)
        } else {
            Err(LmiError::Solver(format!("LMIs not solved: {:?} (clarabel: {})", self.status, self.solver_status)))
        }
    }
}

/// Checks every block of `problem` at `x`; an equality is reported as a block whose
/// `min_eigenvalue` is −max|F(x)| (it passes when that is within `verify_tol` of 0).
pub fn verify(problem: &LmiProblem, x: &[f64], verify_tol: f64) -> Verification {
    let mut blocks = Vec::with_capacity(problem.blocks().len());
    let (mut worst, mut worst_block) = (f64::INFINITY, String::new());
    for b in problem.blocks() {
        let f = b.expr.value(x);
        let n = f.nrows();
        let fs = faer::Mat::from_fn(n, n, |i, j| 0.5 * (f[(i, j)] + f[(j, i)]));
        let scale = (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).fold(1.0f64, |m, (i, j)| m.max(fs[(i, j)].abs()));
        let lmin = fs.self_adjoint_eigenvalues(Side::Lower).map(|v| v[0]).unwrap_or(f64::NAN);
        let slack = lmin - b.margin;
        // A strict block (margin > 0) must also be strictly positive definite.
        let passed = slack >= -verify_tol * scale && lmin.is_finite() && (b.margin <= 0.0 || lmin > 0.0);
        if !(slack >= worst) {
            worst = slack;
            worst_block = b.label.clone();
        }
        blocks.push(BlockCheck { label: b.label.clone(), min_eigenvalue: lmin, margin: b.margin, passed });
    }
    for e in problem.equalities() {
        let f = e.expr.value(x);
        let max_abs = |m: &faer::Mat<f64>, s: f64| {
            (0..m.ncols()).flat_map(|j| (0..m.nrows()).map(move |i| (i, j))).fold(0.0f64, |acc, (i, j)| acc.max((s * m[(i, j)]).abs()))
        };
        let scale = e.expr.terms.iter().fold(max_abs(&e.expr.c0, 1.0).max(1.0), |m, (i, c)| m.max(max_abs(c, x[*i])));
        let resid = max_abs(&f, 1.0);
        let passed = resid <= verify_tol * scale;
        if -resid < worst {
            worst = -resid;
            worst_block = e.label.clone();
        }
        blocks.push(BlockCheck { label: e.label.clone(), min_eigenvalue: -resid, margin: 0.0, passed });
    }
    let passed = blocks.iter().all(|b| b.passed);
    Verification { blocks, worst_slack: worst, worst_block, passed }
}

/// Compiles `problem` to Clarabel's standard form (b − A x ∈ K, one `PSDTriangleConeT` per block,
/// 1 × 1 blocks as non-negative cones), solves it and verifies every block.
///
/// # Errors
/// [`LmiError::InvalidSetting`] / [`LmiError::Solver`] when Clarabel refuses the problem. An
/// infeasible problem is **not** an error: see [`LmiSolution::status`].
pub fn solve(problem: &LmiProblem, settings: &LmiSettings) -> Result<LmiSolution> {
    let t0 = Instant::now();
    if problem.blocks().is_empty() {
        return Err(LmiError::InvalidSetting { name: "problem", reason: "no LMI constraint".into() });
    }
    if !(settings.verify_tol >= 0.0 && settings.tol > 0.0) {
        return Err(LmiError::InvalidSetting { name: "verify_tol/tol", reason: "must be positive".into() });
    }
    let nv = problem.num_vars();
    let (mut ii, mut jj, mut vv) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::new();
    let mut cones = Vec::with_capacity(problem.blocks().len() + 1);
    let mut row0 = 0;
    for blk in problem.blocks() {
        let n = blk.expr.dims().0;
        let w = crate::svec::svec_weight;
        for c in 0..n {
            for r in 0..=c {
                let shift = if r == c { blk.margin } else { 0.0 };
                b.push(w(r, c) * (blk.expr.c0[(r, c)] - shift));
            }
        }
        for (var, f) in &blk.expr.terms {
            for c in 0..n {
                for r in 0..=c {
                    let v = f[(r, c)];
                    if v != 0.0 {
                        ii.push(row0 + svec_index(r, c));
                        jj.push(*var);
                        vv.push(-w(r, c) * v);
                    }
                }
            }
        }
        cones.push(if n == 1 { SupportedConeT::NonnegativeConeT(1) } else { SupportedConeT::PSDTriangleConeT(n) });
        row0 += svec_len(n);
    }
    // Equalities F(x) = 0: b − A x = 0 in a zero cone, entry by entry.
    let eq_rows: usize = problem.equalities().iter().map(|e| e.expr.dims().0 * e.expr.dims().1).sum();
    for e in problem.equalities() {
        let (r, c) = e.expr.dims();
        for j in 0..c {
            for i in 0..r {
                b.push(e.expr.c0[(i, j)]);
            }
        }
        for (var, f) in &e.expr.terms {
            for j in 0..c {
                for i in 0..r {
                    if f[(i, j)] != 0.0 {
                        ii.push(row0 + j * r + i);
                        jj.push(*var);
                        vv.push(-f[(i, j)]);
                    }
                }
            }
        }
        row0 += r * c;
    }
    if eq_rows > 0 {
        cones.push(SupportedConeT::ZeroConeT(eq_rows));
    }
    let a = CscMatrix::new_from_triplets(row0, nv, ii, jj, vv);
    let p = CscMatrix::zeros((nv, nv));
    let q = problem.q();
    let cs = DefaultSettings::<f64> {
        verbose: settings.verbose,
        max_iter: settings.max_iter,
        time_limit: settings.time_limit,
        tol_feas: settings.tol,
        tol_gap_abs: settings.tol,
        tol_gap_rel: settings.tol,
        ..DefaultSettings::default()
    };
    tp_core::interrupt::check().map_err(|_| LmiError::Interrupted)?;
    if cancelled() {
        return Err(LmiError::Interrupted);
    }
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, cs).map_err(|e| LmiError::Solver(e.to_string()))?;
    let setup_time = t0.elapsed().as_secs_f64();
    // Checked after every interior-point iteration, so a request stops even one long solve.
    solver.set_termination_callback(|_| tp_core::interrupt::requested() || cancelled());
    // A panic inside Clarabel (an `unwrap` on a dense kernel's error, say) is a failed solve of
    // this problem, reported as such, not an abort of the caller.
    let crashed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| solver.solve()))
        .err()
        .map(|p| p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_default());
    let sol = &solver.solution;
    if crashed.is_none() && sol.status == SolverStatus::CallbackTerminated {
        return Err(LmiError::Interrupted);
    }
    let x = if crashed.is_some() { vec![0.0; nv] } else { sol.x.clone() };
    let verification = verify(problem, &x, settings.verify_tol);
    if let Some(msg) = crashed {
        return Ok(LmiSolution {
            status: LmiStatus::SolverFailed,
            solver_status: format!("Clarabel panicked: {msg}"),
            objective: problem.objective_value(&x),
            x,
            iterations: sol.iterations,
            solve_time: t0.elapsed().as_secs_f64() - setup_time,
            setup_time,
            residuals: (f64::NAN, f64::NAN),
            verification,
        });
    }
    let status = match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved if !verification.passed => LmiStatus::VerificationFailed,
        SolverStatus::Solved => LmiStatus::Solved,
        SolverStatus::AlmostSolved => LmiStatus::SolvedInaccurate,
        SolverStatus::PrimalInfeasible => LmiStatus::Infeasible,
        SolverStatus::AlmostPrimalInfeasible => LmiStatus::InfeasibleInaccurate,
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => LmiStatus::Unbounded,
        _ => LmiStatus::SolverFailed,
    };
    Ok(LmiSolution {
        status,
        solver_status: format!("{:?}", sol.status),
        objective: problem.objective_value(&x),
        x,
        iterations: sol.iterations,
        solve_time: sol.solve_time,
        setup_time,
        residuals: (sol.r_prim, sol.r_dual),
        verification,
    })
}
