//! The fixed-step time grid both closed loops run on, and the limits every run is checked
//! against before it starts: the number of steps and the bytes of its record.

use crate::error::SimError;

/// Steps above which a run is refused (≈ hours of RK4 on this machine's kind).
pub(crate) const MAX_STEPS: f64 = 1e10;
/// Bytes of recorded trajectory above which a run (or a batch that keeps its runs) is refused.
pub(crate) const MAX_RECORDED_BYTES: f64 = 4.0 * 1024.0 * 1024.0 * 1024.0;
/// A last step shorter than this share of dt is dropped (t_final is then a multiple of dt to
/// rounding).
const LAST_STEP_TOL: f64 = 1e-9;

/// The grid 0, dt, 2dt, …, t_final: full steps, then one shortened step so that the run ends
/// exactly at t_final; every `every`-th point is recorded, with the first and the last.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Horizon {
    dt: f64,
    t_final: f64,
    /// Number of steps (the last may be shorter than dt).
    pub(crate) steps: usize,
    /// Record every this many steps (≥ 1).
    pub(crate) every: usize,
}

impl Horizon {
    /// The grid of a run of `t_final` seconds at step `dt` recording every `every`-th step
    /// (0 is taken as 1).
    ///
    /// # Errors
    /// [`SimError::InvalidStep`], [`SimError::InvalidHorizon`] for a step or horizon that is not
    /// positive and finite, [`SimError::TooLarge`] beyond [`MAX_STEPS`].
    pub(crate) fn new(t_final: f64, dt: f64, every: usize) -> Result<Self, SimError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::InvalidStep { dt });
        }
        if !(t_final.is_finite() && t_final > 0.0) {
            return Err(SimError::InvalidHorizon { t_final });
        }
        let ratio = t_final / dt;
        if !(ratio <= MAX_STEPS) {
            return Err(SimError::TooLarge {
                needed: ratio,
                unit: "steps",
                limit: MAX_STEPS,
                hint: format!("t_final = {t_final} s at dt = {dt} s; shorten the horizon or enlarge the step"),
            });
        }
        let full = (ratio + LAST_STEP_TOL).floor();
        let steps = if t_final - full * dt > LAST_STEP_TOL * dt { full as usize + 1 } else { full as usize };
        Ok(Horizon { dt, t_final, steps, every: every.max(1) })
    }
    /// The points a run may record: every `every`-th step boundary, the last, and one more at a
    /// divergence (an upper bound, what the record reserves).
    pub(crate) fn recorded(&self) -> usize {
        self.steps / self.every + 2
    }
    /// Whether step boundary k is recorded.
    #[inline]
    pub(crate) fn records(&self, k: usize) -> bool {
        k.is_multiple_of(self.every) || k == self.steps
    }
    /// Refuses `runs` kept records of `point_bytes` a point ([`crate::Response::point_bytes`])
    /// beyond [`MAX_RECORDED_BYTES`] together.
    ///
    /// # Errors
    /// [`SimError::TooLarge`] with the bytes needed and how to record fewer.
    pub(crate) fn check_record(&self, runs: usize, point_bytes: f64) -> Result<(), SimError> {
        let points = self.recorded();
        let bytes = (runs * points) as f64 * point_bytes;
        if bytes > MAX_RECORDED_BYTES {
            let what = if runs == 1 { format!("{points} recorded points") } else { format!("{runs} runs of {points} recorded points") };
            return Err(SimError::TooLarge {
                needed: bytes,
                unit: "bytes",
                limit: MAX_RECORDED_BYTES,
                hint: format!("{what}; record fewer with record_every (now {})", self.every),
            });
        }
        Ok(())
    }
    /// Time of step boundary k.
    #[inline]
    pub(crate) fn time(&self, k: usize) -> f64 {
        if k >= self.steps { self.t_final } else { k as f64 * self.dt }
    }
    /// Length of step k (from `time(k)` to `time(k + 1)`).
    #[inline]
    pub(crate) fn step_size(&self, k: usize) -> f64 {
        self.time(k + 1) - self.time(k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_ends_at_the_horizon_with_a_shorter_last_step() {
        let h = Horizon::new(0.25, 0.1, 1).unwrap();
        assert_eq!((h.steps, h.recorded()), (3, 5));
        assert!((h.step_size(2) - 0.05).abs() < 1e-15 && h.time(3) == 0.25 && h.time(7) == 0.25);
        // A multiple of dt to rounding has no sliver of a last step.
        let h = Horizon::new(0.3, 0.1, 2).unwrap();
        assert_eq!((h.steps, h.recorded()), (3, 3));
        assert!(h.records(0) && !h.records(1) && h.records(2) && h.records(3));
        assert_eq!(Horizon::new(1.0, 0.1, 0).unwrap().every, 1);
    }

    #[test]
    fn bad_steps_and_horizons_and_records_beyond_the_limits_are_errors() {
        assert!(matches!(Horizon::new(1.0, 0.0, 1), Err(SimError::InvalidStep { .. })));
        assert!(matches!(Horizon::new(1.0, f64::NAN, 1), Err(SimError::InvalidStep { .. })));
        assert!(matches!(Horizon::new(-1.0, 0.1, 1), Err(SimError::InvalidHorizon { .. })));
        assert!(matches!(Horizon::new(1e7, 1e-4, 1), Err(SimError::TooLarge { unit: "steps", .. })));
        let h = Horizon::new(1.0, 1e-6, 1).unwrap();
        // 10⁶ + 2 points of 320 bytes: 0.32 GB alone, beyond 4 GiB fourteen times over.
        assert!(h.check_record(1, 320.0).is_ok() && h.check_record(13, 320.0).is_ok());
        match h.check_record(14, 320.0) {
            Err(SimError::TooLarge { unit: "bytes", hint, .. }) => {
                assert!(hint.starts_with("14 runs of 1000002 recorded points"), "{hint}")
            }
            other => panic!("{other:?}"),
        }
    }
}
