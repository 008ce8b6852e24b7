//! The error type of `tp-sim`. Divergence is not an error: it is a [`crate::SimStatus`].

/// Input the caller must fix.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The scheduler could not evaluate the vertex weights (for example the exact weights of
    /// eq. 10 when the model fails at the point).
    #[error("at t = {time}: {reason}")]
    Weights {
        /// Simulated time reached.
        time: f64,
        /// The cause, with the point.
        reason: String,
    },
    /// Stopped by [`tp_core::interrupt::request`] (Ctrl-C in Python).
    #[error("interrupted at t = {time}")]
    Interrupted {
        /// Simulated time reached.
        time: f64,
    },
    /// A non-positive or non-finite step.
    #[error("invalid step dt = {dt} (must be finite and > 0)")]
    InvalidStep {
        /// The step.
        dt: f64,
    },
    /// A non-positive or non-finite horizon.
    #[error("invalid horizon t_final = {t_final} (must be finite and > 0)")]
    InvalidHorizon {
        /// The horizon.
        t_final: f64,
    },
    /// Dimensions that do not agree.
    #[error("shape mismatch for {what}: expected {expected}, found {found}")]
    Shape {
        /// What.
        what: String,
        /// Expected.
        expected: String,
        /// Found.
        found: String,
    },
    /// NaN/Inf in the initial state.
    #[error("initial state component {index} is not finite")]
    NonFiniteInitialState {
        /// Component.
        index: usize,
    },
    /// Invalid model parameters or settings.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Which.
        name: &'static str,
        /// Why.
        reason: String,
    },
    /// A run whose steps or recorded trajectory would exceed what this machine should be asked
    /// for: refused up front instead of aborting on an allocation.
    #[error("the simulation would need {needed:.3e} {unit} (limit {limit:.1e}): {hint}")]
    TooLarge {
        /// Steps or bytes needed.
        needed: f64,
        /// "steps" or "bytes".
        unit: &'static str,
        /// The limit.
        limit: f64,
        /// The way out.
        hint: String,
    },
    /// Invalid loop settings (a saturation that is not an interval, a non-finite constant).
    #[error("invalid loop settings: {0}")]
    Settings(String),
    /// The plant or a user's function (schedule, disturbance, noise) failed.
    #[error("at t = {time}: the plant or a user function failed: {source}")]
    Model {
        /// When.
        time: f64,
        /// What it reported.
        #[source]
        source: tp_core::ModelError,
    },
    /// A diverged run turned into an error by [`crate::Response::ensure_completed`].
    #[error("simulation diverged at t = {time:.6} s: {reason}")]
    Diverged {
        /// When.
        time: f64,
        /// Why.
        reason: String,
    },
}

pub(crate) fn shape(what: impl Into<String>, expected: impl std::fmt::Display, found: impl std::fmt::Display) -> SimError {
    SimError::Shape { what: what.into(), expected: expected.to_string(), found: found.to_string() }
}
