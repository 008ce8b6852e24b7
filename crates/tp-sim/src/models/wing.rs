//! The 2-DoF prototypical aeroelastic wing section with Coulomb friction in plunge and pitch
//! (paper §5.1; the model, its parameters and its calibration are described in the repository's
//! `docs/wing-model.md`).
//!
//! State x = [h, α, ḣ, α̇] (plunge in m positive down, pitch in rad nose up), input u = β (trailing
//! edge flap), output y = [h, α]. Equations of motion (quasi-steady aerodynamics):
//!
//! ```text
//! [m_T        m_W x_α b] [ḧ]   [c_h  0 ] [ḣ]   [k_h  0     ] [h]   [−L − F_h]
//! [m_W x_α b  I_α      ] [α̈] + [0   c_α] [α̇] + [0    k_α(α)] [α] = [ M − F_α]
//! ```
//! with L, M the lift and moment, F_h = F̄_h sign(ḣ), F_α = F̄_α sign(α̇) (paper eq. 24).
//!
//! Known discrepancies with the paper (documented, not hidden): the paper does not print its
//! parameters; set A below is the TP Tool wing example's. Its friction magnitudes F̄_h, F̄_α are
//! *calibrated* so that the second singular values of the ḣ and α̇ modes match the paper's
//! (1009.52 and 51.7953) on its grid. The paper's other singular values cannot be reproduced from
//! any published parameter set; its "linear flutter speed 15.5 m/s" is, for set A at a = −0.4, a
//! static divergence at 14.19 m/s.

use crate::models::friction::{sign_over_v, smooth_sign};
use serde::{Deserialize, Serialize};
use tp_core::{DependencyMask, ModelError, QlpvModel};

/// Physical parameters of the wing section (SI units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WingParams {
    /// Elastic-axis position a (non-dimensional, relative to the half chord). Set A: −0.4.
    pub a: f64,
    /// Half chord b, m. 0.135.
    pub b: f64,
    /// Total plunging mass m_T, kg. 12.387.
    pub m_t: f64,
    /// Wing mass m_W, kg. Set A: 12.387 (one mass, as in TP Tool); set B: 2.049.
    pub m_w: f64,
    /// Pitch inertia I_α, kg m². Set A: 0.065.
    pub i_alpha: f64,
    /// Non-dimensional distance x_α of the centre of mass from the elastic axis. Default −0.3533 − a.
    pub x_alpha: f64,
    /// Plunge stiffness k_h, N/m. 2844.4.
    pub k_h: f64,
    /// Plunge damping c_h, kg/s. 27.43.
    pub c_h: f64,
    /// Pitch damping c_α, kg m²/s. 0.036.
    pub c_alpha: f64,
    /// Air density ρ, kg/m³. 1.225.
    pub rho: f64,
    /// Lift-curve slope c_lα. 6.28.
    pub c_l_alpha: f64,
    /// Moment-curve slope c_mα. Default (0.5 + a)·c_lα.
    pub c_m_alpha: f64,
    /// Flap lift effectiveness c_lβ. 3.358.
    pub c_l_beta: f64,
    /// Flap moment effectiveness c_mβ. −0.635.
    pub c_m_beta: f64,
    /// Polynomial coefficients of the pitch stiffness k_α(α) = Σ kᵢ αⁱ, N m/rad.
    /// Default 2.82·(1, −22.1, 1315.5, −8580, 17289.7).
    pub k_alpha: [f64; 5],
    /// Plunge Coulomb friction force F̄_h = μ_h m g, N. Set A: 0.131138 (calibrated).
    pub friction_h: f64,
    /// Pitch Coulomb friction moment F̄_α = μ_α M_f, N m. Set A: 5.51779e-5 (calibrated).
    pub friction_alpha: f64,
    /// Slope k of the smoothed sign of eq. (11): sign(v) ≈ 2/(1 + e^(−k v)) − 1 = tanh(k v / 2). 1000.
    pub sign_slope: f64,
}

impl Default for WingParams {
    fn default() -> Self {
        Self::set_a()
    }
}

/// Gravitational acceleration used to turn friction coefficients into forces, m/s².
pub const GRAVITY: f64 = 9.81;

impl WingParams {
    /// Set A (TP Tool's wing example), the default.
    pub fn set_a() -> Self {
        let a = -0.4;
        // The published lift slope of set A is 6.28 (two digits), not 2π: keep the data as given.
        #[allow(clippy::approx_constant)]
        let c_l_alpha = 6.28;
        WingParams {
            a,
            b: 0.135,
            m_t: 12.387,
            m_w: 12.387,
            i_alpha: 0.065,
            x_alpha: -0.3533 - a,
            k_h: 2844.4,
            c_h: 27.43,
            c_alpha: 0.036,
            rho: 1.225,
            c_l_alpha,
            c_m_alpha: (0.5 + a) * c_l_alpha,
            c_l_beta: 3.358,
            c_m_beta: -0.635,
            k_alpha: [2.82, 2.82 * -22.1, 2.82 * 1315.5, 2.82 * -8580.0, 2.82 * 17289.7],
            friction_h: 0.131138,
            friction_alpha: 5.51779e-5,
            sign_slope: 1000.0,
        }
    }
    /// Set B: the physical rig masses (m_W = 2.049 kg, I_α from its parts).
    pub fn set_b() -> Self {
        let mut p = Self::set_a();
        p.m_w = 2.049;
        p.i_alpha = p.m_w * p.x_alpha * p.x_alpha * p.b * p.b + 0.04697 + 0.04342;
        p.friction_h = 0.2044;
        p.friction_alpha = 7.738e-5;
        p
    }
    /// Sets the elastic-axis position a and the quantities that follow it (x_α, c_mα).
    pub fn with_elastic_axis(mut self, a: f64) -> Self {
        self.a = a;
        self.x_alpha = -0.3533 - a;
        self.c_m_alpha = (0.5 + a) * self.c_l_alpha;
        self
    }
    /// Sets the friction from coefficients: F̄_h = μ_h·m_T·g, F̄_α = μ_α·M_f (paper eq. 24).
    pub fn with_friction_coefficients(mut self, mu_h: f64, mu_alpha: f64, m_f: f64) -> Self {
        self.friction_h = mu_h * self.m_t * GRAVITY;
        self.friction_alpha = mu_alpha * m_f;
        self
    }
    /// Pitch stiffness k_α(α).
    #[inline]
    pub fn k_alpha_at(&self, alpha: f64) -> f64 {
        self.k_alpha.iter().rev().fold(0.0, |acc, &c| acc * alpha + c)
    }
    /// The constants of the qLPV form.
    pub fn derived(&self) -> WingConstants {
        let p = self;
        let (b, mw, xa, it, mt, rho) = (p.b, p.m_w, p.x_alpha, p.i_alpha, p.m_t, p.rho);
        let d = mt * it - mw * mw * xa * xa * b * b;
        WingConstants {
            d,
            k1: it * p.k_h / d,
            k2: (it * rho * b * p.c_l_alpha + mw * xa * b.powi(3) * rho * p.c_m_alpha) / d,
            k3: -mw * xa * b * p.k_h / d,
            k4: (-mw * xa * b * b * rho * p.c_l_alpha - mt * rho * b * b * p.c_m_alpha) / d,
            g3: (-it * rho * b * p.c_l_beta - mw * xa * b.powi(3) * rho * p.c_m_beta) / d,
            g4: (mw * xa * b * b * rho * p.c_l_beta + mt * rho * b * b * p.c_m_beta) / d,
        }
    }
}

/// The constants d, k₁…k₄, g₃, g₄ of the qLPV form (docs/wing-model.md).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct WingConstants {
    pub d: f64,
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    pub k4: f64,
    pub g3: f64,
    pub g4: f64,
}

/// Which sign function the nonlinear plant uses for Coulomb friction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum SignModel {
    /// The smoothed sign of eq. (11), as in the qLPV model. (Default.)
    #[default]
    Smooth,
    /// The discontinuous sign (sign(0) = 0).
    True,
}

tp_core::option_names!(SignModel, "sign model", { "smooth" => Smooth, "true" => True });

/// The aeroelastic wing: nonlinear plant and qLPV form.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AeroelasticWing {
    /// Physical parameters.
    pub params: WingParams,
    /// Sign used by the plant's friction.
    pub plant_sign: SignModel,
}

impl Default for AeroelasticWing {
    fn default() -> Self {
        AeroelasticWing { params: WingParams::set_a(), plant_sign: SignModel::Smooth }
    }
}

impl AeroelasticWing {
    /// The wing with parameters `params` and the smoothed sign in the plant.
    pub fn new(params: WingParams) -> Self {
        AeroelasticWing { params, plant_sign: SignModel::Smooth }
    }

    /// ẋ of the nonlinear equations of motion at free-stream speed `speed` (m/s) and flap `beta`.
    #[inline]
    pub fn rhs(&self, speed: f64, x: &[f64; 4], beta: f64) -> [f64; 4] {
        let p = &self.params;
        let [h, al, hd, ad] = *x;
        let (b, u2) = (p.b, speed * speed);
        // 1/U and the products of parameters do not depend on the state: off the step's chain
        // of dependent operations.
        let eff = al + (hd + (0.5 - p.a) * b * ad) * (1.0 / speed);
        let (q_l, q_m) = (p.rho * u2 * b, p.rho * u2 * b * b);
        let lift = q_l * (p.c_l_alpha * eff + p.c_l_beta * beta);
        let moment = q_m * (p.c_m_alpha * eff + p.c_m_beta * beta);
        let sgn = |v: f64| match self.plant_sign {
            SignModel::Smooth => smooth_sign(v, p.sign_slope),
            SignModel::True => {
                if v > 0.0 {
                    1.0
                } else if v < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }
        };
        let f_h = p.friction_h * sgn(hd);
        let f_a = p.friction_alpha * sgn(ad);
        let r1 = -lift - f_h - p.c_h * hd - p.k_h * h;
        let r2 = moment - f_a - p.c_alpha * ad - p.k_alpha_at(al) * al;
        let mxb = p.m_w * p.x_alpha * b;
        let inv_d = 1.0 / (p.m_t * p.i_alpha - mxb * mxb);
        let hdd = (p.i_alpha * r1 - mxb * r2) * inv_d;
        let add = (-mxb * r1 + p.m_t * r2) * inv_d;
        [hd, ad, hdd, add]
    }

    /// The qLPV form as a 4 × 5 model [A(p) B(p)] with p = (U, α, ḣ, α̇) and its dependency mask
    /// (C = [I₂ 0] and D = 0 are constant: [`AeroelasticWing::c_matrix`]).
    pub fn qlpv(&self) -> WingQlpv {
        WingQlpv { params: self.params, c: self.params.derived() }
    }

    /// The output matrix C = [1 0 0 0; 0 1 0 0] (h and α measured).
    pub fn c_matrix() -> [[f64; 4]; 2] {
        [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]]
    }
}

/// The wing's [A(p) B(p)] as a [`QlpvModel`] (4 × 5, N = 4: U, α, ḣ, α̇).
#[derive(Clone, Debug)]
pub struct WingQlpv {
    params: WingParams,
    c: WingConstants,
}

impl WingQlpv {
    /// The parameters of the wing this qLPV form belongs to.
    pub fn params(&self) -> &WingParams {
        &self.params
    }
    /// Writes [A(p) B(p)] row-major into `out` (20 entries).
    pub fn fill(&self, p: &[f64], out: &mut [f64]) {
        let w = &self.params;
        let c = &self.c;
        let (u, al, hd, ad) = (p[0], p[1], p[2], p[3]);
        let (b, mw, xa, it, mt, rho, a) = (w.b, w.m_w, w.x_alpha, w.i_alpha, w.m_t, w.rho, w.a);
        let d = c.d;
        let ka = w.k_alpha_at(al);
        let pa = -mw * xa * b * ka / d;
        let qa = mt * ka / d;
        let (cla, cma) = (w.c_l_alpha, w.c_m_alpha);
        let c1 = (it * (w.c_h + rho * u * b * cla) + mw * xa * rho * u * b.powi(3) * cma) / d;
        let c2 = (it * rho * u * b * b * cla * (0.5 - a) - mw * xa * b * w.c_alpha + mw * xa * rho * u * b.powi(4) * cma * (0.5 - a)) / d;
        let c3 = (-mw * xa * b * w.c_h - mw * xa * rho * u * b * b * cla - mt * rho * u * b * b * cma) / d;
        let c4 = (mt * w.c_alpha - mw * xa * rho * u * b.powi(3) * cla * (0.5 - a) - mt * rho * u * b.powi(3) * cma * (0.5 - a)) / d;
        let sh = sign_over_v(hd, w.sign_slope);
        let sa = sign_over_v(ad, w.sign_slope);
        let phi_h = it * w.friction_h * sh / d;
        let psi_h = mw * xa * b * w.friction_h * sh / d;
        let phi_a = mt * w.friction_alpha * sa / d;
        let psi_a = mw * xa * b * w.friction_alpha * sa / d;
        let u2 = u * u;
        out.copy_from_slice(&[
            0.0,
            0.0,
            1.0,
            0.0,
            0.0, //
            0.0,
            0.0,
            0.0,
            1.0,
            0.0, //
            -c.k1,
            -(c.k2 * u2 + pa),
            -c1 - phi_h,
            -c2 + psi_a,
            c.g3 * u2, //
            -c.k3,
            -(c.k4 * u2 + qa),
            -c3 + psi_h,
            -c4 - phi_a,
            c.g4 * u2,
        ]);
    }

    /// The dependency mask of [A B]: column 1 on (U, α), column 2 on (U, ḣ), column 3 on (U, α̇),
    /// column 4 (B) on U; rows 0–1 and column 0 constant.
    pub fn mask() -> DependencyMask {
        DependencyMask::from_fn(4, 5, 4, |i, j| match (i, j) {
            (2 | 3, 1) => vec![0, 1],
            (2 | 3, 2) => vec![0, 2],
            (2 | 3, 3) => vec![0, 3],
            (2 | 3, 4) => vec![0],
            _ => vec![],
        })
        .expect("static mask")
    }
}

impl QlpvModel for WingQlpv {
    fn nparams(&self) -> usize {
        4
    }
    fn shape(&self) -> (usize, usize) {
        (4, 5)
    }
    fn eval(&self, p: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        self.fill(p, out);
        Ok(())
    }
    fn dependencies(&self) -> Option<DependencyMask> {
        Some(Self::mask())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn derived_constants_match_reference() {
        let c = WingParams::set_a().derived();
        // docs/wing-model.md, "qLPV form and ranks" (6 significant digits).
        for (v, r) in [
            (c.d, 0.799056),
            (c.k1, 231.380),
            (c.k2, 0.0858525),
            (c.k3, -277.991),
            (c.k4, -0.318847),
            (c.g3, -0.0437883),
            (c.g4, -0.165495),
        ] {
            assert!(rel(v, r) < 5e-6, "{v} vs {r}");
        }
    }

    #[test]
    fn qlpv_form_equals_equations_of_motion() {
        let wing = AeroelasticWing::default();
        let q = wing.qlpv();
        let mut rng = tp_core::rng::SplitMix64::new(3);
        let mut s = [0.0; 20];
        for _ in 0..200 {
            let u = rng.range(14.0, 25.0);
            let x = [rng.range(-0.05, 0.05), rng.range(-0.1, 0.1), rng.range(-2.5, 2.5), rng.range(-2.5, 2.5)];
            let beta = rng.range(-0.3, 0.3);
            q.fill(&[u, x[1], x[2], x[3]], &mut s);
            let f = wing.rhs(u, &x, beta);
            for i in 0..4 {
                let lin: f64 = (0..4).map(|j| s[i * 5 + j] * x[j]).sum::<f64>() + s[i * 5 + 4] * beta;
                assert!((lin - f[i]).abs() <= 1e-10 * (1.0 + f[i].abs()), "row {i}: {lin} vs {}", f[i]);
            }
        }
    }

    #[test]
    fn sign_over_v_is_continuous_at_zero() {
        let k = 1000.0;
        assert_eq!(sign_over_v(0.0, k), 500.0);
        for v in [1e-9, 1e-7, 1.9e-7, 2.1e-7, 1e-6, 0.02475, -0.02475] {
            let direct = (0.5 * k * v).tanh() / v;
            assert!(rel(sign_over_v(v, k), direct) < 1e-12, "{v}");
        }
        assert!((sign_over_v(0.02475, k) - 40.4).abs() < 0.05);
    }
}

/// The wing at a fixed free-stream speed as a closed-loop plant: x = [h, α, ḣ, α̇], u = β,
/// y = [h, α], scheduling p = (U, α, ḣ, α̇).
#[derive(Clone, Debug)]
pub struct WingPlant {
    /// The wing.
    pub wing: AeroelasticWing,
    /// Free-stream speed U, m/s.
    pub speed: f64,
}

impl WingPlant {
    /// The wing's schedule p = (U, α, ḣ, α̇): U held at `speed`, the rest from states 1, 2, 3.
    pub fn schedule(&self) -> Vec<crate::ParamSource> {
        use crate::ParamSource::{Constant, State};
        vec![Constant(self.speed), State(1), State(2), State(3)]
    }
    /// The wing's loop of eqs. 25–26 with `gains` on `model`: y = (h, α), scheduled on the
    /// true state, no saturation or signals.
    pub fn loop_spec<'a>(&self, model: &'a tp_core::TpModel, gains: &'a tp_core::Gains) -> crate::LoopSpec<'a> {
        let c = AeroelasticWing::c_matrix();
        crate::LoopSpec {
            model,
            c: faer::Mat::from_fn(c.len(), c[0].len(), |i, j| c[i][j]),
            gains,
            schedule: crate::Schedule::TrueState(self.schedule()),
            saturation: None,
            disturbance: None,
            noise: None,
        }
    }
}

/// The wing as a plant of the generic loop ([`crate::simulate_loop`]).
impl crate::Dynamics for WingPlant {
    fn n_states(&self) -> usize {
        4
    }
    fn n_inputs(&self) -> usize {
        1
    }
    #[inline]
    fn rhs(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<(), tp_core::ModelError> {
        [dx[0], dx[1], dx[2], dx[3]] = self.wing.rhs(self.speed, &[x[0], x[1], x[2], x[3]], u[0]);
        Ok(())
    }
}

impl crate::closed_loop::Plant<4, 1, 2> for WingPlant {
    #[inline]
    fn rhs(&self, _t: f64, x: &nalgebra::Vector4<f64>, u: &nalgebra::Vector1<f64>) -> nalgebra::Vector4<f64> {
        let d = self.wing.rhs(self.speed, &[x[0], x[1], x[2], x[3]], u[0]);
        nalgebra::Vector4::new(d[0], d[1], d[2], d[3])
    }
    #[inline]
    fn output(&self, x: &nalgebra::Vector4<f64>) -> nalgebra::Vector2<f64> {
        nalgebra::Vector2::new(x[0], x[1])
    }
    #[inline]
    fn scheduling(&self, x: &nalgebra::Vector4<f64>, p: &mut [f64]) {
        p[0] = self.speed;
        p[1] = x[1];
        p[2] = x[2];
        p[3] = x[3];
    }
}

/// The linearisation of the wing at the origin without friction: A(U) at α = 0 (friction is a
/// nonsmooth damping that vanishes from the eigen-analysis of the linear flutter problem).
pub fn linear_a(params: &WingParams, speed: f64) -> [[f64; 4]; 4] {
    let mut p = *params;
    p.friction_h = 0.0;
    p.friction_alpha = 0.0;
    let q = AeroelasticWing::new(p).qlpv();
    let mut s = [0.0; 20];
    q.fill(&[speed, 0.0, 0.0, 0.0], &mut s);
    let mut a = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            a[i][j] = s[i * 5 + j];
        }
    }
    a
}

/// The lowest speed in [lo, hi] at which the linearised wing (no friction) has an eigenvalue with
/// non-negative real part, by bisection to `tol` m/s (flutter or static divergence, whichever
/// comes first). `None` when stable on the whole interval or unstable already at `lo`.
pub fn instability_speed(params: &WingParams, lo: f64, hi: f64, tol: f64) -> Option<f64> {
    let abscissa = |u: f64| {
        let a = linear_a(params, u);
        let m = nalgebra::Matrix4::from_fn(|i, j| a[i][j]);
        m.complex_eigenvalues().iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max)
    };
    if abscissa(lo) >= 0.0 || abscissa(hi) < 0.0 {
        return None;
    }
    let (mut a, mut b) = (lo, hi);
    while b - a > tol {
        let m = 0.5 * (a + b);
        if abscissa(m) < 0.0 { a = m } else { b = m }
    }
    Some(0.5 * (a + b))
}

#[cfg(test)]
mod linear_tests {
    use super::*;

    #[test]
    fn open_loop_eigenvalues_at_20_mps() {
        // docs/wing-model.md: −1.517 ± 13.948i, −7.458, +6.760 at U = 20, α = 0, no friction.
        let a = linear_a(&WingParams::set_a(), 20.0);
        let m = nalgebra::Matrix4::from_fn(|i, j| a[i][j]);
        let mut ev: Vec<(f64, f64)> = m.complex_eigenvalues().iter().map(|z| (z.re, z.im)).collect();
        ev.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
        let expect = [(-7.458, 0.0), (-1.517, -13.948), (-1.517, 13.948), (6.760, 0.0)];
        for ((re, im), (er, ei)) in ev.iter().zip(expect) {
            assert!((re - er).abs() < 1e-3 && (im - ei).abs() < 1e-3, "{ev:?}");
        }
    }

    #[test]
    fn instability_speed_is_static_divergence_at_14_19() {
        let p = WingParams::set_a();
        let u = instability_speed(&p, 5.0, 25.0, 1e-6).unwrap();
        // The reference quotes "14.19 m/s"; the analytic divergence speed below is 14.1822.
        assert!((u - 14.19).abs() < 0.01, "{u}");
        // It is the static divergence speed sqrt(k_α(0) / (ρ b² c_mα)).
        let ud = (p.k_alpha[0] / (p.rho * p.b * p.b * p.c_m_alpha)).sqrt();
        assert!((u - ud).abs() < 1e-4, "{u} vs {ud}");
    }
}
