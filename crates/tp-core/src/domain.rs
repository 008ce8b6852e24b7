//! The transformation space Ω = [a₁, b₁] × … × [a_N, b_N] (paper Definition 6).

use crate::error::{CoreError, Result};
use serde::{Deserialize, Serialize};

/// A closed interval [lower, upper] with lower < upper, both finite.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    lower: f64,
    upper: f64,
}

impl Interval {
    /// Checks `lower < upper` and finiteness; `axis` only labels the error.
    pub fn new(lower: f64, upper: f64) -> Result<Self> {
        Self::for_axis(0, lower, upper)
    }
    pub(crate) fn for_axis(axis: usize, lower: f64, upper: f64) -> Result<Self> {
        if !(lower.is_finite() && upper.is_finite() && lower < upper) {
            return Err(CoreError::InvalidInterval { axis, lower, upper });
        }
        Ok(Interval { lower, upper })
    }
    /// Lower end a.
    pub fn lower(&self) -> f64 {
        self.lower
    }
    /// Upper end b.
    pub fn upper(&self) -> f64 {
        self.upper
    }
    /// b − a.
    pub fn width(&self) -> f64 {
        self.upper - self.lower
    }
    /// Whether a ≤ x ≤ b.
    pub fn contains(&self, x: f64) -> bool {
        x >= self.lower && x <= self.upper
    }
}

/// The hyper-rectangle Ω on which a TP model is valid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Domain {
    intervals: Vec<Interval>,
}

impl Domain {
    /// Ω from `(lower, upper)` pairs, one per parameter.
    ///
    /// # Errors
    /// [`CoreError::EmptyDomain`] for no axis, [`CoreError::InvalidInterval`] for an empty,
    /// inverted, zero-width or non-finite interval.
    ///
    /// # Example
    /// ```
    /// let omega = tp_core::Domain::new(&[(14.0, 25.0), (-0.1, 0.1)]).unwrap();
    /// assert_eq!(omega.dim(), 2);
    /// assert!(tp_core::Domain::new(&[(1.0, 1.0)]).is_err());
    /// ```
    pub fn new(bounds: &[(f64, f64)]) -> Result<Self> {
        if bounds.is_empty() {
            return Err(CoreError::EmptyDomain);
        }
        let intervals = bounds.iter().enumerate().map(|(k, &(a, b))| Interval::for_axis(k, a, b)).collect::<Result<_>>()?;
        Ok(Domain { intervals })
    }
    /// Number of parameters N.
    pub fn dim(&self) -> usize {
        self.intervals.len()
    }
    /// The interval of axis `k`.
    pub fn interval(&self, k: usize) -> Interval {
        self.intervals[k]
    }
    /// All intervals.
    pub fn intervals(&self) -> &[Interval] {
        &self.intervals
    }
    /// Checks that `p` has N finite components inside Ω.
    pub fn check_point(&self, p: &[f64]) -> Result<()> {
        if p.len() != self.dim() {
            return Err(CoreError::shape("parameter vector", self.dim(), p.len()));
        }
        for (k, (&x, iv)) in p.iter().zip(&self.intervals).enumerate() {
            if !iv.contains(x) {
                return Err(CoreError::OutOfDomain { axis: k, value: x, lower: iv.lower, upper: iv.upper });
            }
        }
        Ok(())
    }
}
