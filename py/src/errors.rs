//! The one mapping from Rust errors to Python exceptions (classes in `tpkit.exceptions`), and the
//! panic guard: no Rust panic reaches Python.

use pyo3::prelude::*;
use tpkit::core::CoreError;
use tpkit::lmi::LmiError;
use tpkit::sim::SimError;

/// An instance of `tpkit.exceptions.<class>` with `msg`.
pub fn tpkit_error(py: Python<'_>, class: &str, msg: &str) -> PyErr {
    let made = py.import("tpkit.exceptions").and_then(|m| m.getattr(class)).and_then(|c| c.call1((msg,)));
    match made {
        Ok(v) => PyErr::from_value(v),
        Err(e) => e,
    }
}

/// Maps a tpkit error to its exception; an exception raised in a Python callback comes back as
/// itself.
pub fn to_py(py: Python<'_>, e: tpkit::Error) -> PyErr {
    use tpkit::Error as E;
    let msg = e.to_string();
    let class = match e {
        E::Core(CoreError::Model { source, point }) => match source.downcast::<PyErr>() {
            Ok(original) => return *original,
            Err(other) => return tpkit_error(py, "ModelEvaluationError", &format!("the model failed at p = {point:?}: {other}")),
        },
        E::Core(c) => match c {
            CoreError::InvalidInterval { .. }
            | CoreError::EmptyDomain
            | CoreError::TooFewPoints { .. }
            | CoreError::InvalidGridPoint { .. }
            | CoreError::GridOutsideDomain { .. }
            | CoreError::OutOfDomain { .. } => "DomainError",
            CoreError::Shape { .. } => "ShapeError",
            CoreError::NonFiniteSample { .. } => "ModelEvaluationError",
            CoreError::NotConvexifiable { .. } | CoreError::HullNotConverged { .. } => "HullError",
            CoreError::GridTooCoarse { .. } | CoreError::InvalidSetting { .. } | CoreError::NonFiniteInput { .. } => "InvalidInputError",
            _ => "TpkitError",
        },
        E::Lmi(l) => match l {
            LmiError::Shape { .. } => "ShapeError",
            LmiError::Solver(_) => "SolverError",
            _ => "InvalidInputError",
        },
        E::Sim(s) => match s {
            SimError::Shape { .. } => "ShapeError",
            SimError::Diverged { .. } => "SimulationError",
            _ => "InvalidInputError",
        },
        E::Infeasible(_) => "SolverError",
        E::Settings(_) => "InvalidInputError",
        _ => "TpkitError",
    };
    tpkit_error(py, class, &msg)
}

/// Runs `f`, turning a panic into [`tpkit::Error::Internal`].
pub fn guard<T>(f: impl FnOnce() -> tpkit::Result<T>) -> tpkit::Result<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "panic".into());
            Err(tpkit::Error::Internal(msg))
        }
    }
}
