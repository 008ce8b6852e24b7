//! The error type of `tp-core`.

use std::fmt;

/// A boxed error raised by a user's model (for example an exception in a Python callback).
pub type ModelError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Everything in `tp-core` that the caller must fix, or that could not be computed.
///
/// Outcomes that are not failures (a hull that is only close to normal, a rank that was
/// truncated) are reported in the returned reports, not here.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
#[allow(missing_docs)] // the variant docs say what the fields are
pub enum CoreError {
    /// An interval of the domain Ω is empty, inverted, of zero width or not finite.
    #[error("axis {axis}: interval [{lower}, {upper}] is not a finite interval with lower < upper")]
    InvalidInterval { axis: usize, lower: f64, upper: f64 },
    /// The domain has no axis.
    #[error("the domain has no parameter axis (N = 0)")]
    EmptyDomain,
    /// An axis of the grid has fewer than two points.
    #[error("axis {axis}: a grid axis needs at least 2 points, got {points}")]
    TooFewPoints { axis: usize, points: usize },
    /// Explicit grid points that are not finite or not strictly increasing.
    #[error("axis {axis}: grid point {index} ({value}) is not finite or not strictly increasing")]
    InvalidGridPoint { axis: usize, index: usize, value: f64 },
    /// Explicit grid points that do not span the interval they discretise (the first and last
    /// point must be its end points).
    #[error("axis {axis}: grid points span [{first}, {last}] but must start and end at the interval's end points [{lower}, {upper}]")]
    GridOutsideDomain { axis: usize, first: f64, last: f64, lower: f64, upper: f64 },
    /// Dimensions that do not agree (parameters, matrix sizes, buffers, ranks).
    #[error("shape mismatch for {what}: expected {expected}, found {found}")]
    Shape { what: String, expected: String, found: String },
    /// The model returned NaN or ±Inf.
    #[error("the model returned {value} at p = {point:?} in entry ({row}, {col})")]
    NonFiniteSample { point: Vec<f64>, row: usize, col: usize, value: f64 },
    /// The model itself reported an error (for example a Python exception).
    #[error("the model failed at p = {point:?}: {source}")]
    Model {
        point: Vec<f64>,
        #[source]
        source: ModelError,
    },
    /// A requested rank exceeds what the grid can carry, or an exact rank saturates the grid.
    #[error("mode {mode}: {reason} (grid points {points}, rank {rank}); refine the grid on that axis or cap the rank")]
    GridTooCoarse { mode: usize, points: usize, rank: usize, reason: &'static str },
    /// A parameter point outside Ω while out-of-domain evaluation is an error.
    #[error("parameter {axis} = {value} is outside [{lower}, {upper}]")]
    OutOfDomain { axis: usize, value: f64, lower: f64, upper: f64 },
    /// Invalid settings (a negative tolerance, a zero slab budget, …).
    #[error("invalid setting `{name}`: {reason}")]
    InvalidSetting { name: &'static str, reason: String },
    /// An option value that is not one of its names (the error lists the valid ones).
    #[error(transparent)]
    UnknownName(#[from] crate::names::UnknownName),
    /// A dense decomposition from faer did not converge.
    #[error("{what} did not converge")]
    NoConvergence { what: &'static str },
    /// The weights cannot be made convex by the requested hull.
    #[error("the weights cannot be made {kind}: {reason}")]
    NotConvexifiable { kind: crate::hull::HullKind, reason: String },
    /// A hull method did not reach its target (`residual`: its own measure of the miss).
    #[error("{kind} hull did not converge after {iterations} iterations (residual {residual:.3e})")]
    HullNotConverged { kind: crate::hull::HullKind, iterations: usize, residual: f64 },
    /// An error of one mode of a TP model (the hull of that mode's weights, …).
    #[error("mode {mode}: {source}")]
    InMode {
        mode: usize,
        #[source]
        source: Box<CoreError>,
    },
    /// The input data (for example a weighting matrix) contains NaN or Inf.
    #[error("{what} contains a non-finite value at ({row}, {col})")]
    NonFiniteInput { what: &'static str, row: usize, col: usize },
    /// A result is beyond the range of f64 once the samples' scale is restored (the model's
    /// entries are within a few orders of magnitude of f64::MAX).
    #[error("{what} overflow f64 at the model's magnitude (value {value:e} after scaling back by 2^{exponent})")]
    MagnitudeOverflow { what: &'static str, value: f64, exponent: i32 },
    /// A hull result that fails its own check (sum normalisation, non-negativity or U = W·T).
    #[error("{kind} hull fails its {check} check: {value:.3e} > tolerance {tolerance:.1e}")]
    HullCheckFailed { kind: crate::hull::HullKind, check: &'static str, value: f64, tolerance: f64 },
    /// A result would need more memory than the stated limit (cap the ranks to shrink it).
    #[error("{what} would need {bytes:.3e} bytes (limit {limit:.3e}): cap the ranks")]
    TooLarge { what: &'static str, bytes: f64, limit: f64 },
    /// The model does not reproduce its own samples: at a held-out grid point it differs from the
    /// transformation's form by more than the form's error bound, even with every dependency
    /// allowed (a non-deterministic or noisy model). Use `MaskSource::Model`/`None` to skip the
    /// check, or make the model deterministic.
    #[error(
        "the model does not reproduce its samples: at p = {point:?}, entry ({row}, {col}) differs from the transformed form by {relative:.3e}·max|S| (allowed {allowed:.1e}); is the model deterministic?"
    )]
    NotReproducible { point: Vec<f64>, row: usize, col: usize, relative: f64, allowed: f64 },
    /// The computation was stopped by [`crate::interrupt::request`] (Ctrl-C in Python).
    #[error("interrupted")]
    Interrupted,
    /// The grid needs more model evaluations than the limit; raise the limit to run it anyway.
    #[error(
        "the transformation would evaluate the model {samples:.3e} times (limit {limit:.0e}; about {seconds:.2e} s at the probed rate of {rate:.3e} evaluations/s on {threads} threads): coarsen the grid, give a dependency mask, or raise `max_samples`"
    )]
    TooManySamples { samples: f64, limit: f64, seconds: f64, rate: f64, threads: usize },
    /// The weighting functions at a point could not be reconstructed (eq. 10 is ill-posed there).
    #[error("mode {mode}: the continuous weighting functions cannot be reconstructed: {reason}")]
    WeightReconstruction { mode: usize, reason: String },
}

impl CoreError {
    /// The error itself, without the [`CoreError::InMode`] wrappers that say where it happened.
    pub fn root(&self) -> &CoreError {
        match self {
            CoreError::InMode { source, .. } => source.root(),
            e => e,
        }
    }
    pub(crate) fn shape(what: impl Into<String>, expected: impl fmt::Display, found: impl fmt::Display) -> Self {
        CoreError::Shape { what: what.into(), expected: expected.to_string(), found: found.to_string() }
    }
}

/// Shorthand for results of this crate.
pub type Result<T, E = CoreError> = std::result::Result<T, E>;
