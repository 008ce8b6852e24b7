//! The one mapping from Rust errors to Python exceptions (classes in `tpkit.exceptions`), the
//! panic guard (no Rust panic reaches Python), and [`native`]: long native calls that Ctrl-C
//! stops.

use pyo3::prelude::*;
use std::sync::mpsc;
use std::time::Duration;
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
    if e.is_interrupted() {
        return pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted");
    }
    let msg = e.to_string();
    let class = match e {
        E::Core(CoreError::Model { source, point }) => match source.downcast::<PyErr>() {
            Ok(original) => {
                // The exception stays itself; a note says where the model raised it.
                let original = *original;
                let _ = original.value(py).call_method1("add_note", (format!("tpkit: raised by the model at p = {point:?}"),));
                return original;
            }
            Err(other) => return tpkit_error(py, "ModelEvaluationError", &format!("the model failed at p = {point:?}: {other}")),
        },
        E::Core(c) => match c.root() {
            CoreError::InvalidInterval { .. }
            | CoreError::EmptyDomain
            | CoreError::TooFewPoints { .. }
            | CoreError::InvalidGridPoint { .. }
            | CoreError::GridOutsideDomain { .. }
            | CoreError::OutOfDomain { .. } => "DomainError",
            CoreError::Shape { .. } => "ShapeError",
            CoreError::NonFiniteSample { .. } | CoreError::NotReproducible { .. } => "ModelEvaluationError",
            CoreError::NotConvexifiable { .. } | CoreError::HullNotConverged { .. } | CoreError::HullCheckFailed { .. } => "HullError",
            CoreError::GridTooCoarse { .. }
            | CoreError::InvalidSetting { .. }
            | CoreError::NonFiniteInput { .. }
            | CoreError::TooManySamples { .. }
            | CoreError::TooLarge { .. } => "InvalidInputError",
            _ => "TpkitError",
        },
        E::Lmi(l) => match l {
            LmiError::Shape { .. } => "ShapeError",
            LmiError::Solver(_) => "SolverError",
            _ => "InvalidInputError",
        },
        E::Sim(SimError::Model { time, source }) => match source.downcast::<PyErr>() {
            Ok(original) => {
                let original = *original;
                let _ = original.value(py).call_method1("add_note", (format!("tpkit: raised in the closed loop at t = {time}"),));
                return original;
            }
            Err(other) => return tpkit_error(py, "ModelEvaluationError", &format!("at t = {time}: {other}")),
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

/// Whether a running native call has been asked to stop (Ctrl-C): Python code that a native call
/// runs and that waits itself (the executor sampler) polls this and gives up.
#[pyfunction]
pub fn interrupt_requested() -> bool {
    tpkit::core::interrupt::requested()
}

/// How often a waiting call looks for a pending signal.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// Runs the native work `f` on a worker thread (with [`guard`]) while this thread, without the
/// GIL, waits for it and every [`SIGNAL_POLL`] checks for signals. On Ctrl-C the work is asked to
/// stop ([`tpkit::core::interrupt::request`]), awaited (it stops at its next check, well within a
/// second) and the signal's exception — KeyboardInterrupt — is raised. Python callbacks of the
/// work run on the worker thread, taking the GIL as they need it.
pub fn native<T: Send>(py: Python<'_>, f: impl FnOnce() -> tpkit::Result<T> + Send) -> PyResult<T> {
    use tpkit::core::interrupt;
    let outcome = std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel();
        scope.spawn(move || {
            let _ = tx.send(guard(f));
        });
        let mut rx = Some(rx);
        loop {
            // The receiver is Send but not Sync: it goes into the GIL-free closure and back.
            let (got, back) = py.detach(move || {
                let r = rx.take().expect("receiver");
                (r.recv_timeout(SIGNAL_POLL), r)
            });
            rx = Some(back);
            match got {
                Ok(result) => return Ok(result),
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Ok(Err(tpkit::Error::Internal("the worker thread ended without a result".into())));
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if let Err(signal) = py.check_signals() {
                        interrupt::request();
                        let r = rx.take().expect("receiver");
                        let _ = py.detach(move || r.recv());
                        interrupt::clear();
                        return Err(signal);
                    }
                }
            }
        }
    });
    outcome?.map_err(|e| to_py(py, e))
}
