//! Progress of long native work — the full-grid stream, cross sampling, decay-rate and design
//! searches, batch simulation — reported to a callback the front end installs for a call (the
//! CLI's progress bar, Python's `progress=True`).
//!
//! Like [`crate::interrupt`], the hook is process-wide: work on any thread (rayon's included)
//! reports to the callback installed by [`with_progress`], which restores the previous one when
//! its call returns. Reporting is an atomic load when no callback is installed; a [`Counter`]
//! shared by parallel workers calls the callback at most every [`Counter::EVERY`].

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, RwLock};
use std::time::{Duration, Instant};

/// One progress report.
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    /// What is running ("sampling the grid", "cross sampling", "decay-rate search", …).
    pub stage: &'static str,
    /// Units done (grid points, solves, runs).
    pub done: u64,
    /// Units in all, when known.
    pub total: Option<u64>,
    /// The unit ("points", "solves", "runs").
    pub unit: &'static str,
}

/// A progress callback.
pub type Callback = dyn Fn(&Progress) + Send + Sync;

static INSTALLED: AtomicBool = AtomicBool::new(false);
static CALLBACK: RwLock<Option<Arc<Callback>>> = RwLock::new(None);

/// Runs `f` with `callback` receiving the progress of the work it does (on any thread), then
/// restores the callback that was installed before.
pub fn with_progress<T>(callback: Arc<Callback>, f: impl FnOnce() -> T) -> T {
    let previous = replace(Some(callback));
    struct Restore(Option<Option<Arc<Callback>>>);
    impl Drop for Restore {
        fn drop(&mut self) {
            if let Some(p) = self.0.take() {
                replace(p);
            }
        }
    }
    let _restore = Restore(Some(previous));
    f()
}

fn replace(cb: Option<Arc<Callback>>) -> Option<Arc<Callback>> {
    let mut slot = CALLBACK.write().unwrap_or_else(|e| e.into_inner());
    INSTALLED.store(cb.is_some(), Ordering::SeqCst);
    std::mem::replace(&mut *slot, cb)
}

/// Whether a callback is installed (work may skip preparing a report otherwise).
pub fn active() -> bool {
    INSTALLED.load(Ordering::Relaxed)
}

/// Reports `progress` to the installed callback, if any.
pub fn report(progress: &Progress) {
    if !active() {
        return;
    }
    let cb = CALLBACK.read().unwrap_or_else(|e| e.into_inner()).clone();
    if let Some(cb) = cb {
        cb(progress);
    }
}

/// Units done by parallel workers, reported at most every [`Counter::EVERY`] (and at
/// [`Counter::finish`]).
pub struct Counter {
    stage: &'static str,
    unit: &'static str,
    total: Option<u64>,
    done: AtomicU64,
    last: Mutex<Instant>,
}

impl Counter {
    /// Least time between two reports.
    pub const EVERY: Duration = Duration::from_millis(100);

    /// A counter of `unit` for `stage`, `total` units in all when known.
    pub fn new(stage: &'static str, unit: &'static str, total: Option<u64>) -> Self {
        let c = Counter { stage, unit, total, done: AtomicU64::new(0), last: Mutex::new(Instant::now()) };
        c.send(0);
        c
    }
    /// Adds `n` units done.
    pub fn add(&self, n: u64) {
        let done = self.done.fetch_add(n, Ordering::Relaxed) + n;
        if !active() {
            return;
        }
        if let Ok(mut last) = self.last.try_lock()
            && last.elapsed() >= Self::EVERY
        {
            *last = Instant::now();
            drop(last);
            self.send(done);
        }
    }
    /// Reports the final count.
    pub fn finish(&self) {
        self.send(self.done.load(Ordering::Relaxed));
    }
    fn send(&self, done: u64) {
        report(&Progress { stage: self.stage, done, total: self.total, unit: self.unit });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reports_reach_the_installed_callback_and_stop_after_it() {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let sink = seen.clone();
        let value = with_progress(Arc::new(move |p: &Progress| sink.lock().unwrap().push((p.stage, p.done, p.total))), || {
            let c = Counter::new("test", "units", Some(10));
            std::thread::scope(|s| {
                for _ in 0..2 {
                    s.spawn(|| (0..5).for_each(|_| c.add(1)));
                }
            });
            c.finish();
            7
        });
        assert_eq!(value, 7);
        assert!(!active());
        report(&Progress { stage: "after", done: 1, total: None, unit: "units" });
        // Other tests of this binary may report meanwhile (the hook is process-wide): look at ours.
        let seen: Vec<_> = seen.lock().unwrap().iter().copied().filter(|s| s.0 != "sampling the grid" && s.0 != "cross sampling").collect();
        assert_eq!(seen.first(), Some(&("test", 0, Some(10))));
        assert_eq!(seen.last(), Some(&("test", 10, Some(10))));
        assert!(seen.iter().all(|s| s.0 == "test"), "nothing after the call: {seen:?}");
    }
}
