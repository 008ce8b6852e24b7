//! Friction models of the paper's §2 and §4, each a scalar [`QlpvModel`] ready for the TP model
//! transformation, with named parameters and the academic defaults of the paper's §4 examples
//! (F_c = 1, F_s = 1.5, F_v = 0.4, v_s = 0.1, δ₀ = 1e5, δ₁ = √1e5, δ₂ = 0.4; sign slope k = 1000).
//!
//! The sign function is the sigmoid of eq. (11): sign(v) ≈ 2/(1 + e^(−k v)) − 1 = tanh(k v/2).
//!
//! **LuGre static map, a note on eq. (21).** As printed, eq. (21) has g(v) = F_c + (F_s − F_c)·
//! e^(−|v/v_s| z), with the bristle state z in the exponent. The LuGre definition (eq. 4 and the
//! text after it) is g(v) = α₀ + α₁ e^(−(v/v₀)²); [`LuGreStatic`] uses the definition,
//! g(v) = F_c + (F_s − F_c) e^(−(v/v_s)²), which is also what gives the paper's 3 × 2 = 6 vertices.

use serde::{Deserialize, Serialize};
use tp_core::{DependencyMask, ModelError, QlpvModel};

/// Default slope k of the sigmoid sign (eq. 11).
pub const DEFAULT_SIGN_SLOPE: f64 = 1000.0;

/// The smoothed sign of paper eq. (11): 2/(1 + e^(−k v)) − 1, computed as tanh(k v / 2) (no
/// overflow of e^(−k v)) by [`tanh`].
#[inline]
pub fn smooth_sign(v: f64, slope: f64) -> f64 {
    tanh(0.5 * slope * v)
}

/// Below this |x| [`tanh`] is the rational approximation, above it the exponential form.
const TANH_RATIONAL_BELOW: f64 = 0.625;
/// Above this |x|, tanh(x) rounds to ±1 (1 − tanh(x) ≈ 2e^(−2|x|) < 2⁻⁵⁴ from |x| ≈ 19.1 on).
const TANH_ONE_ABOVE: f64 = 20.0;
/// The 7th convergent x P(y)/Q(y) (y = x²) of Lambert's continued fraction of tanh, written
/// x − x y S(y)/Q(y) with S = (Q − P)/y: the coefficients of y⁰, y¹, … of S and Q (derived again
/// in the test).
const TANH_S: [f64; 4] = [675675.0, 45045.0, 594.0, 1.0];
const TANH_Q: [f64; 5] = [2027025.0, 945945.0, 51975.0, 630.0, 1.0];

/// tanh(x) within 2 ulp of the platform's `f64::tanh` (the test sweeps it), in about half the
/// time of glibc's, which goes through expm1:
///
/// - |x| < 0.625: x P(x²)/Q(x²), the 7th convergent of Lambert's continued fraction
///   tanh x = x/(1 + x²/(3 + x²/(5 + …))) (Wall, *Analytic Theory of Continued Fractions*,
///   1948, §91), whose truncation error is below 6·10⁻¹⁸ relative there, evaluated as
///   x − x y S(y)/Q(y): S and Q have positive coefficients (no cancellation) and the rounding
///   of the correction, at most 0.13 x, weighs a seventh of the value's;
/// - up to 20: 1 − 2/(e^(2|x|) + 1) with the sign of x (tanh ≥ 0.55 there: no cancellation);
/// - beyond: ±1; NaN stays NaN.
#[inline]
pub fn tanh(x: f64) -> f64 {
    let a = x.abs();
    if a < TANH_RATIONAL_BELOW {
        let y = x * x;
        if y == 0.0 {
            return x; // ±0 and |x| < 1e-162 (x − 0 would turn −0 into +0)
        }
        let horner = |c: &[f64]| c.iter().rev().fold(0.0, |acc, &k| acc * y + k);
        x - x * y * horner(&TANH_S) / horner(&TANH_Q)
    } else if a <= TANH_ONE_ABOVE {
        (1.0 - 2.0 / ((2.0 * a).exp() + 1.0)).copysign(x)
    } else if a.is_nan() {
        x
    } else {
        1.0f64.copysign(x)
    }
}

/// σ(v) = sign(v)/v with the smoothed sign, continuous at 0 with σ(0) = k/2.
#[inline]
pub fn sign_over_v(v: f64, slope: f64) -> f64 {
    let x = 0.5 * slope * v;
    if x.abs() < 1e-4 {
        // tanh(x)/x = 1 − x²/3 + 2x⁴/15 − …
        0.5 * slope * (1.0 - x * x / 3.0 + 2.0 * x.powi(4) / 15.0)
    } else {
        x.tanh() / v
    }
}

/// The friction laws of §2 as functions of the sliding velocity v (and the bristle state z).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Friction {
    /// Coulomb, eq. (12): F = −F_c·sign(v).
    Coulomb {
        /// Coulomb level F_c.
        fc: f64,
        /// Sigmoid slope k.
        slope: f64,
    },
    /// Viscous, eq. (2): F = −F_v·v.
    Viscous {
        /// Viscous coefficient F_v.
        fv: f64,
    },
    /// Coulomb + viscous, eq. (17).
    CoulombViscous {
        /// F_c.
        fc: f64,
        /// F_v.
        fv: f64,
        /// k.
        slope: f64,
    },
    /// Stribeck, exponential form eq. (3): −(F_c + (F_s − F_c)e^(−|v/v_s|^δ))·sign(v) − F_v v.
    StribeckExp {
        /// F_c.
        fc: f64,
        /// Static friction F_s.
        fs: f64,
        /// Stribeck velocity v_s.
        vs: f64,
        /// Exponent δ.
        delta: f64,
        /// F_v.
        fv: f64,
        /// k.
        slope: f64,
    },
    /// Stribeck, rational form eq. (19): −(F_c + (F_s − F_c)/(1 + (v/v_s)²))·sign(v) − F_v v.
    StribeckRational {
        /// F_c.
        fc: f64,
        /// F_s.
        fs: f64,
        /// v_s.
        vs: f64,
        /// F_v.
        fv: f64,
        /// k.
        slope: f64,
    },
}

impl Friction {
    /// Coulomb with the defaults (F_c = 1, k = 1000).
    pub fn coulomb() -> Self {
        Friction::Coulomb { fc: 1.0, slope: DEFAULT_SIGN_SLOPE }
    }
    /// Viscous with F_v = 0.4.
    pub fn viscous() -> Self {
        Friction::Viscous { fv: 0.4 }
    }
    /// Coulomb + viscous with the defaults.
    pub fn coulomb_viscous() -> Self {
        Friction::CoulombViscous { fc: 1.0, fv: 0.4, slope: DEFAULT_SIGN_SLOPE }
    }
    /// Exponential Stribeck with the defaults and δ = 2.
    pub fn stribeck_exp() -> Self {
        Friction::StribeckExp { fc: 1.0, fs: 1.5, vs: 0.1, delta: 2.0, fv: 0.4, slope: DEFAULT_SIGN_SLOPE }
    }
    /// Rational Stribeck (eq. 19) with the defaults.
    pub fn stribeck_rational() -> Self {
        Friction::StribeckRational { fc: 1.0, fs: 1.5, vs: 0.1, fv: 0.4, slope: DEFAULT_SIGN_SLOPE }
    }
    /// The friction force at velocity v.
    pub fn force(&self, v: f64) -> f64 {
        match *self {
            Friction::Coulomb { fc, slope } => -fc * smooth_sign(v, slope),
            Friction::Viscous { fv } => -fv * v,
            Friction::CoulombViscous { fc, fv, slope } => -fc * smooth_sign(v, slope) - fv * v,
            Friction::StribeckExp { fc, fs, vs, delta, fv, slope } => {
                -(fc + (fs - fc) * (-(v / vs).abs().powf(delta)).exp()) * smooth_sign(v, slope) - fv * v
            }
            Friction::StribeckRational { fc, fs, vs, fv, slope } => {
                -(fc + (fs - fc) / (1.0 + (v / vs).powi(2))) * smooth_sign(v, slope) - fv * v
            }
        }
    }
    /// A short name.
    pub fn name(&self) -> &'static str {
        match self {
            Friction::Coulomb { .. } => "Coulomb",
            Friction::Viscous { .. } => "viscous",
            Friction::CoulombViscous { .. } => "Coulomb + viscous",
            Friction::StribeckExp { .. } => "Stribeck (exponential, eq. 3)",
            Friction::StribeckRational { .. } => "Stribeck (rational, eq. 19)",
        }
    }
}

impl QlpvModel for Friction {
    fn nparams(&self) -> usize {
        1
    }
    fn shape(&self) -> (usize, usize) {
        (1, 1)
    }
    fn eval(&self, p: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        out[0] = self.force(p[0]);
        Ok(())
    }
}

/// LuGre parameters (eq. 4): bristle stiffness δ₀, micro-damping δ₁, viscous δ₂, and the
/// Stribeck curve g(v) = F_c + (F_s − F_c) e^(−(v/v_s)²).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LuGre {
    /// δ₀, N/m.
    pub delta0: f64,
    /// δ₁, N s/m.
    pub delta1: f64,
    /// δ₂, N s/m.
    pub delta2: f64,
    /// F_c.
    pub fc: f64,
    /// F_s.
    pub fs: f64,
    /// v_s.
    pub vs: f64,
}

impl Default for LuGre {
    fn default() -> Self {
        LuGre { delta0: 1e5, delta1: 1e5f64.sqrt(), delta2: 0.4, fc: 1.0, fs: 1.5, vs: 0.1 }
    }
}

impl LuGre {
    /// g(v).
    pub fn g(&self, v: f64) -> f64 {
        self.fc + (self.fs - self.fc) * (-(v / self.vs).powi(2)).exp()
    }
    /// ż = v − δ₀ |v| z / g(v) (eq. 4).
    pub fn z_dot(&self, v: f64, z: f64) -> f64 {
        v - self.delta0 * v.abs() * z / self.g(v)
    }
    /// F = δ₀ z + δ₁ ż + δ₂ v (eq. 4), the static map of eq. (21) in (v, z).
    pub fn force(&self, v: f64, z: f64) -> f64 {
        self.delta0 * z + self.delta1 * self.z_dot(v, z) + self.delta2 * v
    }
    /// The static map (eq. 21) as a 2-parameter scalar model p = (v, z).
    pub fn static_map(&self) -> LuGreStatic {
        LuGreStatic(*self)
    }
}

/// The LuGre static map F(v, z) of eq. (21) as a [`QlpvModel`] with p = (v, z).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LuGreStatic(pub LuGre);

impl QlpvModel for LuGreStatic {
    fn nparams(&self) -> usize {
        2
    }
    fn shape(&self) -> (usize, usize) {
        (1, 1)
    }
    fn eval(&self, p: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        out[0] = self.0.force(p[0], p[1]);
        Ok(())
    }
    fn dependencies(&self) -> Option<DependencyMask> {
        DependencyMask::full(1, 1, 2).ok()
    }
}

#[cfg(test)]
mod tests {

    /// Distance in units in the last place between two finite doubles of the same sign.
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "{a} vs {b}");
        (a.abs().to_bits() as i64 - b.abs().to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn tanhs_coefficients_are_the_7th_convergent_of_lamberts_continued_fraction() {
        // tanh x = x/K₀ with K_k = (2k + 1) + y/K_{k+1} (y = x²), truncated at K₇ = 15: as
        // K_k = N_k(y)/M_k(y), N_k = (2k + 1) N_{k+1} + y M_{k+1} and M_k = N_{k+1}, so
        // tanh ≈ x M₀/N₀ (integer coefficients, exact in f64).
        let (mut n, mut m): (Vec<i64>, Vec<i64>) = (vec![15], vec![1]);
        for k in (0..7).rev() {
            let mut next = vec![0; n.len().max(m.len() + 1)];
            n.iter().enumerate().for_each(|(i, c)| next[i] += (2 * k + 1) * c);
            m.iter().enumerate().for_each(|(i, c)| next[i + 1] += c);
            (n, m) = (next, n);
        }
        assert_eq!(n.iter().map(|&c| c as f64).collect::<Vec<_>>(), TANH_Q);
        // S = (Q − P)/y: Q and P share their constant term.
        assert_eq!(n[0], m[0]);
        let s: Vec<f64> = (1..n.len()).map(|i| (n[i] - m.get(i).copied().unwrap_or(0)) as f64).collect();
        assert_eq!(s, TANH_S);
    }

    #[test]
    fn tanh_is_within_two_ulp_of_the_platforms_everywhere() {
        let mut rng = tp_core::rng::SplitMix64::new(11);
        let mut worst = 0;
        // Log-uniform magnitudes from 1e-300 to 1e3 (every branch and both boundaries), both
        // signs, a uniform sweep of [0, 25] and a dense one around the two switch points.
        let sweep = (0..2_000_000).map(|_| {
            let x = 10f64.powf(rng.range(-300.0, 3.0));
            if rng.uniform() < 0.5 { -x } else { x }
        });
        let uniform = (0..1_000_000).map(|i| 25.0 * f64::from(i) / 1e6);
        let edges = (-20_000..=20_000).flat_map(|i| {
            let d = f64::from(i) * 1e-7;
            [TANH_RATIONAL_BELOW + d, TANH_ONE_ABOVE + d * 100.0, -(TANH_RATIONAL_BELOW + d)]
        });
        for x in sweep.chain(uniform).chain(edges) {
            worst = worst.max(ulps(tanh(x), x.tanh()));
        }
        assert!(worst <= 2, "largest distance from f64::tanh: {worst} ulp");
        for x in [0.0, -0.0, 1e-310, f64::INFINITY, f64::NEG_INFINITY, 20.0, 1e300] {
            assert_eq!(tanh(x).to_bits(), x.tanh().to_bits(), "{x}");
        }
        assert!(tanh(f64::NAN).is_nan());
    }
    use super::*;
    use crate::rk4::rk4_integrate;
    use nalgebra::Vector1;

    #[test]
    fn steady_sliding_reaches_the_static_stribeck_curve() {
        let l = LuGre::default();
        for v in [0.05, 0.2, -0.5, 1.0] {
            let f = |_t: f64, z: &Vector1<f64>| Vector1::new(l.z_dot(v, z[0]));
            // Time constant g/(δ₀|v|) ≤ 3e-4 s: 0.05 s is many time constants; dt well below it.
            let z = rk4_integrate(f, 0.0, Vector1::new(0.0), 2e-6, 25_000, |_, _| {})[0];
            let z_ss = l.g(v) / l.delta0 * v.signum();
            assert!((z - z_ss).abs() < 1e-9 * z_ss.abs().max(1e-12) + 1e-15, "v = {v}: z = {z}, expected {z_ss}");
            let f_ss = l.g(v) * v.signum() + l.delta2 * v;
            assert!((l.force(v, z) - f_ss).abs() < 1e-6, "v = {v}");
        }
    }

    #[test]
    fn presliding_behaves_like_a_spring_of_stiffness_delta0() {
        // x(t) = A sin(ωt) with A = 1e-8 m: z ≈ x, so δ₀ z ≈ δ₀ x (the spring part of F).
        let l = LuGre::default();
        let (amp, w) = (1e-8, 10.0);
        let f = |t: f64, z: &Vector1<f64>| Vector1::new(l.z_dot(amp * w * (w * t).cos(), z[0]));
        let mut worst = 0.0f64;
        rk4_integrate(f, 0.0, Vector1::new(0.0), 1e-4, 3000, |t, z| {
            let x = amp * (w * t).sin();
            worst = worst.max((l.delta0 * z[0] - l.delta0 * x).abs());
        });
        // The deviation is the nonlinear term δ₀|v|z/g, of relative size δ₀ A / F_s ≈ 7e-4.
        assert!(worst < 2e-3 * l.delta0 * amp, "spring deviation {worst:e}");
    }

    #[test]
    fn friction_laws_have_the_expected_limits() {
        let c = Friction::coulomb();
        assert!((c.force(1.0) + 1.0).abs() < 1e-12 && (c.force(-1.0) - 1.0).abs() < 1e-12 && c.force(0.0) == 0.0);
        let s = Friction::stribeck_rational();
        // Near v = 0⁺ the level is ≈ F_s, at large v it is F_c (plus viscous).
        let expect = -(1.0 + 0.5 / (1.0 + 0.01)) * (5.0f64).tanh() - 0.4 * 0.01;
        assert!((s.force(0.01) - expect).abs() < 1e-12);
        assert!((s.force(1.0) + (1.0 + 0.5 / 101.0) + 0.4).abs() < 1e-9);
        let e = Friction::stribeck_exp();
        assert!((e.force(1.0) + (1.0 + 0.5 * (-100.0f64).exp()) + 0.4).abs() < 1e-9);
        assert_eq!(Friction::viscous().force(2.0), -0.8);
    }
}
