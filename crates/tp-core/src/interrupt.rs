//! Cooperative interruption of long native computations.
//!
//! A front end (the Python bindings on Ctrl-C, a GUI's cancel button) calls [`request`]; the
//! sampler checks [`check`] between chunks of grid points, the simulator between blocks of RK4
//! steps, and the LMI layer between solver iterations, so that a request stops the work within
//! about a second with [`crate::CoreError::Interrupted`] (or the other crates' `Interrupted`
//! errors). The flag is process-wide: a request stops every tpkit computation running in the
//! process, as Ctrl-C means; the front end calls [`clear`] once its call has returned.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Asks every running tpkit computation to stop at its next check.
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Withdraws a request (call it after the interrupted computation has returned).
pub fn clear() {
    REQUESTED.store(false, Ordering::SeqCst);
}

/// Whether a stop has been requested.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// `Err(CoreError::Interrupted)` when a stop has been requested.
///
/// # Errors
/// [`crate::CoreError::Interrupted`].
pub fn check() -> crate::Result<()> {
    if requested() { Err(crate::CoreError::Interrupted) } else { Ok(()) }
}
