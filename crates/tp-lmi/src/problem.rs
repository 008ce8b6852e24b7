//! An LMI problem: variables, semidefinite constraints F(x) ⪰ margin·I and a linear objective,
//! compiled to Clarabel's standard form (one PSD cone per block).

use crate::error::{LmiError, Result};
use crate::expr::{Expr, MatVar, ScalarVar, SymVar};
use crate::svec::{svec_index, svec_len};

/// One constraint F(x) − margin·I ⪰ 0.
#[derive(Clone, Debug)]
pub struct LmiBlock {
    /// F(x).
    pub expr: Expr,
    /// Required margin (> 0 for a strict inequality).
    pub margin: f64,
    /// A label for reports ("vertex 3", "pair (1, 4)", …).
    pub label: String,
}

/// One affine equality F(x) = 0 (every entry).
#[derive(Clone, Debug)]
pub struct LmiEquality {
    /// F(x).
    pub expr: Expr,
    /// A label for reports.
    pub label: String,
}

/// Variables, LMI constraints, affine equalities and a linear objective (minimised).
#[derive(Clone, Debug, Default)]
pub struct LmiProblem {
    nvars: usize,
    blocks: Vec<LmiBlock>,
    equalities: Vec<LmiEquality>,
    objective: Vec<(usize, f64)>,
    /// Bytes held by the blocks' coefficient matrices.
    bytes: f64,
}

/// Largest problem (coefficient matrices of all blocks) that is built: 4 GiB. Clarabel's copy of
/// the constraints is of the same order, so this keeps a too-large design an error, not an abort.
pub const MAX_PROBLEM_BYTES: f64 = 4.0 * (1u64 << 30) as f64;

impl LmiProblem {
    /// An empty problem.
    pub fn new() -> Self {
        Self::default()
    }
    /// A new symmetric n × n variable.
    pub fn sym_var(&mut self, n: usize) -> SymVar {
        let v = SymVar { offset: self.nvars, n };
        self.nvars += svec_len(n);
        v
    }
    /// A new rows × cols variable.
    pub fn mat_var(&mut self, rows: usize, cols: usize) -> MatVar {
        let v = MatVar { offset: self.nvars, rows, cols };
        self.nvars += rows * cols;
        v
    }
    /// A new scalar variable.
    pub fn scalar_var(&mut self) -> ScalarVar {
        let v = ScalarVar { index: self.nvars };
        self.nvars += 1;
        v
    }
    /// Number of scalar decision variables.
    pub fn num_vars(&self) -> usize {
        self.nvars
    }
    /// The constraints.
    pub fn blocks(&self) -> &[LmiBlock] {
        &self.blocks
    }
    /// Adds F(x) ⪰ margin·I (margin > 0 makes it strict with an explicit margin).
    ///
    /// # Errors
    /// [`LmiError::Shape`] for a non-square F, [`LmiError::NotSymmetric`], [`LmiError::NonFinite`].
    pub fn psd(&mut self, expr: Expr, margin: f64, label: impl Into<String>) -> Result<()> {
        let (r, c) = expr.dims();
        if r != c {
            return Err(LmiError::shape("LMI block", "square", format!("{r} × {c}")));
        }
        if !margin.is_finite() {
            return Err(LmiError::NonFinite { what: "LMI margin".into() });
        }
        let block = self.blocks.len();
        let mut asym = 0.0f64;
        let mut scale = 0.0f64;
        for m in std::iter::once(&expr.c0).chain(expr.terms.iter().map(|t| &t.1)) {
            for i in 0..r {
                for j in 0..r {
                    if !m[(i, j)].is_finite() {
                        return Err(LmiError::NonFinite { what: format!("LMI block {block}") });
                    }
                    asym = asym.max((m[(i, j)] - m[(j, i)]).abs());
                    scale = scale.max(m[(i, j)].abs());
                }
            }
        }
        if asym > 1e-10 * scale.max(1.0) {
            return Err(LmiError::NotSymmetric { block, asymmetry: asym });
        }
        self.bytes += 8.0 * (r * r) as f64 * (expr.terms.len() + 1) as f64;
        if self.bytes > MAX_PROBLEM_BYTES {
            return Err(LmiError::TooLarge { bytes: self.bytes, limit: MAX_PROBLEM_BYTES, blocks: self.blocks.len() + 1 });
        }
        self.blocks.push(LmiBlock { expr, margin, label: label.into() });
        Ok(())
    }
    /// Adds the affine equality F(x) = 0, entry by entry (e.g. a trace normalisation
    /// `tr X − 1 = 0`, built with [`Expr::trace`]).
    ///
    /// # Errors
    /// [`LmiError::NonFinite`] for NaN or Inf coefficients.
    pub fn equal(&mut self, expr: Expr, label: impl Into<String>) -> Result<()> {
        let finite = |m: &faer::Mat<f64>| (0..m.ncols()).all(|j| (0..m.nrows()).all(|i| m[(i, j)].is_finite()));
        if !(finite(&expr.c0) && expr.terms.iter().all(|t| finite(&t.1))) {
            return Err(LmiError::NonFinite { what: format!("equality {}", self.equalities.len()) });
        }
        self.equalities.push(LmiEquality { expr, label: label.into() });
        Ok(())
    }
    /// The equalities.
    pub fn equalities(&self) -> &[LmiEquality] {
        &self.equalities
    }
    /// Adds F(x) ⪯ −margin·I.
    pub fn nsd(&mut self, expr: Expr, margin: f64, label: impl Into<String>) -> Result<()> {
        self.psd(expr.scale(-1.0), margin, label)
    }
    /// Sets the objective to minimise c·s for a scalar variable s (replaces any previous one).
    pub fn minimize_scalar(&mut self, s: ScalarVar, c: f64) {
        self.objective = vec![(s.index, c)];
    }
    /// Sets the objective to maximise the scalar s (minimise −s).
    pub fn maximize_scalar(&mut self, s: ScalarVar) {
        self.objective = vec![(s.index, -1.0)];
    }
    /// Sets the objective to minimise trace(X).
    pub fn minimize_trace(&mut self, x: SymVar) {
        self.objective = (0..x.n).map(|i| (x.offset + svec_index(i, i), 1.0)).collect();
    }
    /// The objective coefficients (dense).
    pub(crate) fn q(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.nvars];
        for &(i, c) in &self.objective {
            q[i] += c;
        }
        q
    }
    /// Objective value at x.
    pub fn objective_value(&self, x: &[f64]) -> f64 {
        self.objective.iter().map(|&(i, c)| c * x[i]).sum()
    }
}
