//! Scale-safe numerics: samples and weighting matrices are brought to unit magnitude by an exact
//! power of two before any norm, Gram–Schmidt step or factorisation, and the results are scaled
//! back.
//!
//! A model whose entries are about 10⁻²⁰⁰ or 10¹⁶⁰ is as valid as one of order 1, but sums of
//! squares of its samples under- or overflow (10⁻⁴⁰⁰ → 0, 10³²⁰ → ∞). Multiplying by 2ᵉ is exact in
//! binary floating point (no rounding unless the result leaves the normal range), so scaling the
//! data and unscaling the singular values, the core and the vertex coordinates gives the same
//! digits as the unscaled computation would in exact-range arithmetic.

use crate::error::{ModelError, Result};
use crate::model::{DependencyMask, QlpvModel};
use std::sync::atomic::{AtomicU64, Ordering};

/// x · 2ᵉ for any integer e (applied in steps that stay in range, like C's `ldexp`).
pub(crate) fn ldexp(mut x: f64, mut e: i32) -> f64 {
    const STEP: i32 = 1000;
    while e > STEP {
        x *= 2f64.powi(STEP);
        e -= STEP;
    }
    while e < -STEP {
        x *= 2f64.powi(-STEP);
        e += STEP;
    }
    x * 2f64.powi(e)
}

/// The exponent k with |x| = m·2ᵏ, m ∈ [0.5, 1) (C's `frexp`); 0 for 0 and non-finite x.
pub(crate) fn exponent(x: f64) -> i32 {
    let a = x.abs();
    if a == 0.0 || !a.is_finite() {
        return 0;
    }
    // log2 is exact enough to pick the binade; correct by one where it rounds.
    let mut k = a.log2().floor() as i32 + 1;
    if ldexp(a, -k) >= 1.0 {
        k += 1;
    } else if ldexp(a, -k) < 0.5 {
        k -= 1;
    }
    k
}

/// Largest magnitude of the finite values of `v` (0 when there is none).
pub(crate) fn max_abs(v: &[f64]) -> f64 {
    // Independent partial maxima (so that it vectorises); non-finite values count as 0.
    let mut acc = [0.0f64; 8];
    let chunks = v.chunks_exact(8);
    let tail = chunks.remainder().iter().filter(|x| x.is_finite()).fold(0.0f64, |a, x| a.max(x.abs()));
    for c in chunks {
        for i in 0..8 {
            let x = c[i].abs();
            acc[i] = if x < f64::INFINITY && x > acc[i] { x } else { acc[i] };
        }
    }
    acc.iter().fold(tail, |a, &x| a.max(x))
}

/// Scaled data whose largest magnitude lies in [2⁻ˢᴬᶠᴱ, 2ˢᴬᶠᴱ] can be squared and summed over
/// 2³⁰ entries without leaving the normal range: a computation at a scale the data left is
/// redone at the data's own scale.
pub(crate) const SAFE_EXPONENT: i32 = 250;

/// A model whose samples are multiplied by 2⁻ᵉ (exactly), and which records the largest
/// magnitude it returned so that the caller can tell whether the chosen e suited every sample.
pub(crate) struct Scaled<'a, M: ?Sized> {
    model: &'a M,
    exp: i32,
    amax_bits: AtomicU64,
}

impl<'a, M: QlpvModel + ?Sized> Scaled<'a, M> {
    pub fn new(model: &'a M, exp: i32) -> Self {
        Scaled { model, exp, amax_bits: AtomicU64::new(0) }
    }
    /// Largest magnitude of the scaled samples returned so far.
    pub fn max_abs_seen(&self) -> f64 {
        f64::from_bits(self.amax_bits.load(Ordering::Relaxed))
    }
    fn scale_and_record(&self, out: &mut [f64]) -> std::result::Result<(), ModelError> {
        let raw = max_abs(out);
        // Scaling by a power of two is exact, so the scaled maximum is the raw one scaled.
        let m = ldexp(raw, -self.exp);
        if raw.is_finite() && !m.is_finite() {
            // A sample far beyond the probed scale: the caller redoes the work at this one.
            return Err(Box::new(BeyondScale { exponent: exponent(raw) }));
        }
        if self.exp != 0 {
            let f = ldexp(1.0, -self.exp);
            if f.is_finite() && f != 0.0 {
                out.iter_mut().for_each(|x| *x *= f);
            } else {
                out.iter_mut().for_each(|x| *x = ldexp(*x, -self.exp));
            }
        }
        // Non-negative finite doubles order like their bit patterns.
        if m > self.max_abs_seen() {
            self.amax_bits.fetch_max(m.to_bits(), Ordering::Relaxed);
        }
        Ok(())
    }
}

/// A sample whose magnitude (binary exponent `exponent`) overflows at the probed scale.
#[derive(Debug)]
pub(crate) struct BeyondScale {
    pub exponent: i32,
}

impl std::fmt::Display for BeyondScale {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "a sample of magnitude 2^{} is beyond the probed scale", self.exponent)
    }
}

impl std::error::Error for BeyondScale {}

/// The exponent of a sample that was beyond the probed scale, if that is what `e` reports.
pub(crate) fn beyond_scale(e: &crate::CoreError) -> Option<i32> {
    match e.root() {
        crate::CoreError::Model { source, .. } => source.downcast_ref::<BeyondScale>().map(|b| b.exponent),
        _ => None,
    }
}

impl<M: QlpvModel + ?Sized> QlpvModel for Scaled<'_, M> {
    fn nparams(&self) -> usize {
        self.model.nparams()
    }
    fn shape(&self) -> (usize, usize) {
        self.model.shape()
    }
    fn eval(&self, p: &[f64], out: &mut [f64]) -> std::result::Result<(), ModelError> {
        self.model.eval(p, out)?;
        self.scale_and_record(out)
    }
    fn eval_batch(&self, points: &[f64], out: &mut [f64]) -> std::result::Result<(), ModelError> {
        self.model.eval_batch(points, out)?;
        self.scale_and_record(out)
    }
    fn dependencies(&self) -> Option<DependencyMask> {
        self.model.dependencies()
    }
}

/// Rescaled runs after the first before a model whose magnitude keeps moving is given up on:
/// a deterministic model settles after one (its samples show their scale to the first run).
pub(crate) const MAX_RESCALES: usize = 3;

/// One run of a computation at scale 2ᵉ: its result and the largest scaled magnitude it saw, or
/// an error (a [`BeyondScale`] one asks for a rerun at the sample's scale).
pub(crate) type ScaledRun<T> = Result<(T, f64)>;

/// Runs `run` at scale 2^`exp`, then again at the scale its samples showed while that scale is
/// more than [`SAFE_EXPONENT`] binades from unit magnitude, at most [`MAX_RESCALES`] more times.
/// Returns the result and the exponent it was computed at.
///
/// # Errors
/// The run's own errors; [`crate::CoreError::NoConvergence`] when the magnitude still moved on
/// the last run (a model whose output drifts from run to run).
pub(crate) fn at_unit_scale<T>(mut exp: i32, mut run: impl FnMut(i32) -> ScaledRun<T>) -> Result<(T, i32)> {
    for _ in 0..=MAX_RESCALES {
        let (value, seen) = match run(exp) {
            Ok(r) => r,
            Err(e) => match beyond_scale(&e) {
                Some(sample_exp) => {
                    exp = sample_exp;
                    continue;
                }
                None => return Err(e),
            },
        };
        if seen == 0.0 || exponent(seen).abs() <= SAFE_EXPONENT {
            return Ok((value, exp));
        }
        exp += exponent(seen);
    }
    Err(crate::CoreError::NoConvergence { what: "scaling of the samples to unit magnitude" })
}

/// The binary exponent of the largest sample magnitude among a few points of the grid (its
/// corners' first and last points, its middle, and seeded random grid points): the scale the
/// transformation starts from; with the seconds one evaluation took.
pub(crate) fn probe_exponent<M: QlpvModel + ?Sized>(model: &M, grid: &crate::Grid) -> Result<(i32, f64)> {
    let t0 = std::time::Instant::now();
    let (r, c) = model.shape();
    let mut out = vec![0.0; r * c];
    let mut rng = crate::rng::SplitMix64::new(0x6d61_676e_6974_7564);
    let mut amax = 0.0f64;
    let axes = grid.axes();
    const PROBES: usize = 11;
    for probe in 0..PROBES {
        let p: Vec<f64> = axes
            .iter()
            .map(|a| {
                let pts = a.points();
                let i = match probe {
                    0 => 0,
                    1 => pts.len() - 1,
                    2 => pts.len() / 2,
                    _ => (rng.next_u64() % pts.len() as u64) as usize,
                };
                pts[i]
            })
            .collect();
        crate::sampling::eval_checked(model, &p, &mut out)?;
        amax = amax.max(max_abs(&out));
    }
    Ok((exponent(amax), t0.elapsed().as_secs_f64() / PROBES as f64))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponent_and_ldexp_are_exact_across_the_range() {
        for &x in &[1.0, 0.5, 0.75, 3.0, 1e-200, 1e160, 1e300, 5e-324, f64::MAX, -2.5e-310] {
            let k = exponent(x);
            let m = ldexp(x.abs(), -k);
            assert!((0.5..1.0).contains(&m), "{x}: m = {m}, k = {k}");
            if x.abs() >= f64::MIN_POSITIVE {
                assert_eq!(ldexp(m, k), x.abs(), "{x}");
            }
        }
        assert_eq!(exponent(0.0), 0);
        assert_eq!(ldexp(1.0, 2000), f64::INFINITY);
        assert_eq!(ldexp(ldexp(3.0, 1000), -1000), 3.0);
        assert_eq!(ldexp(ldexp(3.0, -1060), 1060), 3.0);
        assert_eq!(ldexp(ldexp(1.0, 1023), -2046), ldexp(1.0, -1023));
    }

    fn beyond(exponent: i32) -> crate::CoreError {
        crate::CoreError::Model { point: vec![0.0], source: Box::new(BeyondScale { exponent }) }
    }

    #[test]
    fn a_run_at_the_wrong_scale_is_redone_at_the_scale_its_samples_showed() {
        // The first run sees 2^300 (its scale was off by 300 binades), the second sees order one.
        let mut scales = Vec::new();
        let r = at_unit_scale(5, |e| {
            scales.push(e);
            Ok((e, if scales.len() == 1 { ldexp(0.5, 300) } else { 0.75 }))
        });
        assert_eq!(r.unwrap(), (305, 305));
        assert_eq!(scales, [5, 305]);
        // A sample beyond the scale asks for a run at its own exponent.
        let mut scales = Vec::new();
        let r = at_unit_scale(0, |e| {
            scales.push(e);
            if scales.len() == 1 { Err(beyond(900)) } else { Ok(((), 1.0)) }
        });
        assert_eq!(r.unwrap().1, 900);
        assert_eq!(scales, [0, 900]);
    }

    #[test]
    fn a_magnitude_that_keeps_moving_is_no_convergence_not_an_endless_loop() {
        let mut runs = 0;
        let r = at_unit_scale(0, |e| {
            runs += 1;
            Ok((e, ldexp(1.0, 260)))
        });
        assert!(matches!(r, Err(crate::CoreError::NoConvergence { .. })), "{r:?}");
        assert_eq!(runs, MAX_RESCALES + 1);
        let mut runs = 0;
        let r: Result<((), i32)> = at_unit_scale(0, |e| {
            runs += 1;
            Err(beyond(e + 400))
        });
        assert!(matches!(r, Err(crate::CoreError::NoConvergence { .. })), "{r:?}");
        assert_eq!(runs, MAX_RESCALES + 1);
        // Other errors pass through at once.
        let r: Result<((), i32)> = at_unit_scale(0, |_| Err(crate::CoreError::InvalidSetting { name: "x", reason: "y".into() }));
        assert!(matches!(r, Err(crate::CoreError::InvalidSetting { .. })));
    }
}

#[cfg(test)]
mod max_abs_tests {
    use super::max_abs;

    #[test]
    fn max_abs_skips_non_finite_values_at_every_position() {
        let mut v: Vec<f64> = (0..37).map(|i| ((i as f64) * 1.3).cos() * (i as f64 + 1.0)).collect();
        let plain = |v: &[f64]| v.iter().filter(|x| x.is_finite()).fold(0.0f64, |a, x| a.max(x.abs()));
        assert_eq!(max_abs(&v), plain(&v));
        for (i, bad) in [(3, f64::NAN), (17, f64::INFINITY), (36, f64::NEG_INFINITY)] {
            v[i] = bad;
            assert_eq!(max_abs(&v), plain(&v), "with {bad} at {i}");
        }
        assert_eq!(max_abs(&[]), 0.0);
        assert_eq!(max_abs(&[f64::NAN; 9]), 0.0);
    }
}
