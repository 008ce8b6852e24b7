//! The root error type: wraps the crates' errors for the study and the CLI.

/// Any failure of the end-to-end study.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// From tp-core.
    #[error(transparent)]
    Core(#[from] tp_core::CoreError),
    /// From tp-lmi.
    #[error(transparent)]
    Lmi(#[from] tp_lmi::LmiError),
    /// From tp-sim.
    #[error(transparent)]
    Sim(#[from] tp_sim::SimError),
    /// The LMIs have no solution.
    #[error("infeasible: {0}")]
    Infeasible(String),
    /// Invalid study settings.
    #[error("invalid settings: {0}")]
    Settings(String),
    /// A tpkit file that cannot be written or read.
    #[error("{path}: {reason}")]
    File { path: String, reason: String },
    /// Writing the report or figures failed.
    #[error("output: {0}")]
    Output(String),
    /// A bug in tpkit (a caught panic): please report it.
    #[error("internal error (a bug in tpkit, please report it): {0}")]
    Internal(String),
}

impl Error {
    /// Whether the computation was stopped by [`tp_core::interrupt::request`].
    pub fn is_interrupted(&self) -> bool {
        matches!(
            self,
            Error::Core(tp_core::CoreError::Interrupted)
                | Error::Lmi(tp_lmi::LmiError::Interrupted)
                | Error::Sim(tp_sim::SimError::Interrupted { .. })
        )
    }
}

/// Shorthand.
pub type Result<T, E = Error> = std::result::Result<T, E>;
