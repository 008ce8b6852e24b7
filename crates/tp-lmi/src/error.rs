//! The error type of `tp-lmi`. Infeasibility is *not* an error: it is a [`crate::LmiStatus`].

/// Input the caller must fix, or a solver that could not be set up.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LmiError {
    /// Dimensions that do not agree.
    #[error("shape mismatch for {what}: expected {expected}, found {found}")]
    Shape {
        /// What was checked.
        what: String,
        /// Expected dimensions.
        expected: String,
        /// Found dimensions.
        found: String,
    },
    /// A polytopic system with no vertex.
    #[error("the polytopic system has no vertex")]
    NoVertices,
    /// NaN or Inf in the data.
    #[error("{what} contains a non-finite value")]
    NonFinite {
        /// Where.
        what: String,
    },
    /// A block constrained to be semidefinite is not symmetric.
    #[error("LMI block {block} is not symmetric (asymmetry {asymmetry:.3e})")]
    NotSymmetric {
        /// Block index.
        block: usize,
        /// max |F − Fᵀ| over constant and coefficient matrices.
        asymmetry: f64,
    },
    /// Invalid settings.
    #[error("invalid setting `{name}`: {reason}")]
    InvalidSetting {
        /// The setting.
        name: &'static str,
        /// Why.
        reason: String,
    },
    /// Clarabel refused the problem (its settings or dimensions).
    #[error("clarabel: {0}")]
    Solver(String),
    /// The LMI problem would need more memory than the limit (too many vertices or pairs).
    #[error(
        "the LMI problem would need {bytes:.3e} bytes (limit {limit:.3e}) at block {blocks}: use fewer vertices (cap the ranks) or no vertex pairs"
    )]
    TooLarge {
        /// Bytes needed so far.
        bytes: f64,
        /// The limit.
        limit: f64,
        /// Blocks built when it was exceeded.
        blocks: usize,
    },
    /// Stopped by [`tp_core::interrupt::request`] (Ctrl-C in Python) during or between solves.
    #[error("interrupted")]
    Interrupted,
}

impl LmiError {
    pub(crate) fn shape(what: impl Into<String>, expected: impl std::fmt::Display, found: impl std::fmt::Display) -> Self {
        LmiError::Shape { what: what.into(), expected: expected.to_string(), found: found.to_string() }
    }
}

/// Shorthand.
pub type Result<T, E = LmiError> = std::result::Result<T, E>;
