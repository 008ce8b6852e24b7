//! Response metrics of a regulation run (the paper's §5.4 criteria).

use crate::error::SimError;
use serde::{Deserialize, Serialize};

/// Settings of [`signal_metrics`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricSettings {
    /// Settling band as a fraction of the initial error |y(0)|. Default 0.02 (2 %).
    pub settling_band: f64,
}

impl Default for MetricSettings {
    fn default() -> Self {
        MetricSettings { settling_band: 0.02 }
    }
}

/// Metrics of one signal regulated to 0 from y(0) ≠ 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SignalMetrics {
    /// Last time |y| was outside the band (0 if never); `None` if it never settles in the run.
    pub settling_time: Option<f64>,
    /// Largest excursion to the side opposite y(0), in % of |y(0)| (0 = no overshoot).
    pub overshoot_percent: f64,
    /// Oscillations: zero crossings between ±band (hysteresis) divided by 2, rounded up.
    pub oscillations: usize,
    /// |y| at the end of the run.
    pub final_error: f64,
    /// max |y|.
    pub peak: f64,
}

/// Checks a signal and its settings: equal lengths (≥ 2), finite samples, strictly increasing
/// time, a settling band in (0, 1).
fn check_signal(time: &[f64], y: &[f64], s: &MetricSettings) -> Result<(), SimError> {
    let invalid = |reason: String| Err(SimError::InvalidParameter { name: "signal", reason });
    if !(s.settling_band.is_finite() && s.settling_band > 0.0 && s.settling_band < 1.0) {
        return Err(SimError::InvalidParameter { name: "settling_band", reason: format!("must lie in (0, 1), got {}", s.settling_band) });
    }
    if time.len() != y.len() || y.len() < 2 {
        return invalid(format!("time and values need equal lengths ≥ 2, got {} and {}", time.len(), y.len()));
    }
    if let Some(i) = y.iter().position(|v| !v.is_finite()) {
        return invalid(format!("sample {i} is {} (a diverged run has no metrics)", y[i]));
    }
    if let Some(i) = (1..time.len()).find(|&i| !(time[i] > time[i - 1]) || !time[i].is_finite()) {
        return invalid(format!("time must be finite and strictly increasing: t[{}] = {}, t[{i}] = {}", i - 1, time[i - 1], time[i]));
    }
    Ok(())
}

/// Settling time, overshoot, oscillations and final error of `y(t)` regulated to 0.
///
/// # Errors
/// [`SimError::InvalidParameter`] for NaN/Inf samples, unequal or too short signals, time that
/// does not increase, and a settling band outside (0, 1).
pub fn signal_metrics(time: &[f64], y: &[f64], s: &MetricSettings) -> Result<SignalMetrics, SimError> {
    check_signal(time, y, s)?;
    let y0 = y.first().copied().unwrap_or(0.0);
    let band = s.settling_band * y0.abs();
    let last_out = y.iter().rposition(|v| v.abs() > band);
    let settling_time = match last_out {
        None => Some(0.0),
        Some(i) if i + 1 < y.len() => Some(time[i + 1]),
        Some(_) => None,
    };
    let sgn = if y0 >= 0.0 { 1.0 } else { -1.0 };
    let over = y.iter().map(|v| -sgn * v).fold(0.0f64, f64::max);
    let overshoot_percent = if y0 != 0.0 { 100.0 * over / y0.abs() } else { 0.0 };
    let mut crossings = 0usize;
    let mut side = if y0 > band {
        1
    } else if y0 < -band {
        -1
    } else {
        0
    };
    for v in y {
        let now = if *v > band {
            1
        } else if *v < -band {
            -1
        } else {
            0
        };
        if now != 0 && now != side {
            if side != 0 {
                crossings += 1;
            }
            side = now;
        }
    }
    Ok(SignalMetrics {
        settling_time,
        overshoot_percent,
        oscillations: crossings.div_ceil(2),
        final_error: y.last().map_or(0.0, |v| v.abs()),
        peak: y.iter().fold(0.0, |m, v| m.max(v.abs())),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn bad_signals_are_refused() {
        let ms = MetricSettings::default();
        let t = [0.0, 1.0, 2.0];
        assert!(signal_metrics(&t, &[1.0, f64::NAN, 0.0], &ms).is_err());
        assert!(signal_metrics(&[0.0, 2.0, 1.0], &[1.0, 0.5, 0.0], &ms).is_err());
        assert!(signal_metrics(&t, &[1.0, 0.5, 0.0], &MetricSettings { settling_band: 1.5 }).is_err());
        assert!(signal_metrics(&t, &[1.0, 0.5], &ms).is_err());
        assert!(signal_metrics(&t, &[1.0, 0.5, 0.0], &ms).is_ok());
    }
    #[test]
    fn known_signals() {
        let t: Vec<f64> = (0..=10000).map(|i| i as f64 * 1e-3).collect();
        // e^{-t}: no overshoot, no oscillation, settles at ln 50 ≈ 3.912 s (2 % band).
        let y: Vec<f64> = t.iter().map(|t| (-t).exp()).collect();
        let m = signal_metrics(&t, &y, &MetricSettings::default()).unwrap();
        assert!((m.settling_time.unwrap() - 50f64.ln()).abs() < 2e-3);
        assert_eq!(m.oscillations, 0);
        assert_eq!(m.overshoot_percent, 0.0);
        // e^{-t/2} cos(2πt): overshoot at t = 0.5 of e^{-1/4}, crossings every 0.5 s until settled.
        let y: Vec<f64> = t.iter().map(|t| (-t / 2.0).exp() * (2.0 * std::f64::consts::PI * t).cos()).collect();
        let m = signal_metrics(&t, &y, &MetricSettings::default()).unwrap();
        // The first minimum: tan(2πt) = −1/(4π).
        let ts = 0.5 - (1.0 / (4.0 * std::f64::consts::PI)).atan() / (2.0 * std::f64::consts::PI);
        let expect = 100.0 * (-ts / 2.0).exp() * (2.0 * std::f64::consts::PI * ts).cos().abs();
        assert!((m.overshoot_percent - expect).abs() < 1e-3, "{} vs {expect}", m.overshoot_percent);
        // |y| > 2 % until e^(-t/2) = 0.02, t ≈ 7.8 s: 15 crossings (two per period) → 8.
        assert_eq!(m.oscillations, 8);
        // Never settles within the run.
        let y: Vec<f64> = t.iter().map(|_| 1.0).collect();
        assert_eq!(signal_metrics(&t, &y, &MetricSettings::default()).unwrap().settling_time, None);
    }
}
