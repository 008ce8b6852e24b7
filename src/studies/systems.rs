//! Worked systems beyond the wing, end to end with the generic loop: the inverted pendulum on a
//! cart of Tanaka & Wang and the TORA benchmark. Each: qLPV form → TP transformation → CNO hull →
//! largest verified output-feedback decay rate → closed loop of the nonlinear plant → metrics.
//!
//! The plants are written from their equations of motion, independently of the qLPV forms (a
//! test checks that S(p)[x; u] equals the equations on random points).

use crate::error::{Error, Result};
use faer::Mat;
use serde::Serialize;
use tp_core::hull::{HullKind, HullSettings, convex_hull};
use tp_core::{Domain, FnModel, Grid, ModelError, TpModel, TransformSettings, tp_transform};
use tp_lmi::{
    ControllerObjective, ControllerSettings, DecaySearchSettings, DecayTarget, ObserverSettings, PolytopicSystem, max_decay_rate,
};
use tp_sim::{Dynamics, LoopSettings, LoopSpec, ParamSource, Response, Schedule, simulate_loop};

/// A plant ẋ = f(x, u) from a closure.
pub struct FnPlant {
    n: usize,
    m: usize,
    f: fn(&[f64], &[f64], &mut [f64]),
}

impl Dynamics for FnPlant {
    fn n_states(&self) -> usize {
        self.n
    }
    fn n_inputs(&self) -> usize {
        self.m
    }
    fn rhs(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> std::result::Result<(), ModelError> {
        (self.f)(x, u, dx);
        Ok(())
    }
}

/// A worked system: its qLPV form, Ω, measured output, schedule, plant and initial state.
pub struct WorkedSystem {
    /// Its name ("pendulum", "tora").
    pub name: &'static str,
    /// Where it comes from.
    pub source: &'static str,
    /// S(p) = [A(p) B(p)] (n × (n + m)).
    pub qlpv: FnModel<'static>,
    /// Ω.
    pub domain: Vec<(f64, f64)>,
    /// The measured outputs y = C x.
    pub c: Mat<f64>,
    /// p from the state.
    pub schedule: Vec<ParamSource>,
    /// The nonlinear plant.
    pub plant: FnPlant,
    /// The initial state of the closed-loop run.
    pub x0: Vec<f64>,
}

impl WorkedSystem {
    /// States n of the plant.
    pub fn plant_states(&self) -> usize {
        self.plant.n
    }
}

/// Tanaka & Wang's pendulum constants (*Fuzzy Control Systems Design and Analysis*, 2001, §2):
/// g = 9.8, m = 2 kg (pendulum), M = 8 kg (cart), 2l = 1 m, a = 1/(m + M).
const PEND_G: f64 = 9.8;
const PEND_M: f64 = 2.0;
const PEND_CART: f64 = 8.0;
const PEND_L: f64 = 0.5;

fn pend_den(theta: f64) -> f64 {
    let a = 1.0 / (PEND_M + PEND_CART);
    4.0 * PEND_L / 3.0 - a * PEND_M * PEND_L * theta.cos().powi(2)
}

/// θ̈ = (g sin θ − a m l θ̇² sin(2θ)/2 − a cos θ · u) / (4l/3 − a m l cos² θ).
fn pendulum_rhs(x: &[f64], u: &[f64], dx: &mut [f64]) {
    let a = 1.0 / (PEND_M + PEND_CART);
    let (th, w) = (x[0], x[1]);
    dx[0] = w;
    dx[1] = (PEND_G * th.sin() - a * PEND_M * PEND_L * w * w * (2.0 * th).sin() / 2.0 - a * th.cos() * u[0]) / pend_den(th);
}

/// sin(x)/x, continuous at 0.
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-8 { 1.0 - x * x / 6.0 } else { x.sin() / x }
}

/// The inverted pendulum on a cart, x = (θ, θ̇), u = force, y = θ, p = (θ, θ̇) on
/// Ω = [−π/3, π/3] × [−6, 6] (B(p) vanishes at θ = ±π/2, so Ω stays away from it; the θ̇ range
/// holds the fast design's swing from θ(0) = 0.6).
pub fn pendulum() -> WorkedSystem {
    let qlpv = FnModel::new(2, 2, 3, |p, s| {
        let a = 1.0 / (PEND_M + PEND_CART);
        let (th, w) = (p[0], p[1]);
        let d = pend_den(th);
        s.copy_from_slice(&[
            0.0,
            1.0,
            0.0,
            PEND_G * sinc(th) / d,
            -a * PEND_M * PEND_L * w * (2.0 * th).sin() / (2.0 * d),
            -a * th.cos() / d,
        ]);
    });
    WorkedSystem {
        name: "pendulum",
        source: "Tanaka & Wang, Fuzzy Control Systems Design and Analysis (2001), inverted pendulum on a cart",
        qlpv,
        domain: vec![(-std::f64::consts::FRAC_PI_3, std::f64::consts::FRAC_PI_3), (-6.0, 6.0)],
        c: Mat::from_fn(1, 2, |_, j| if j == 0 { 1.0 } else { 0.0 }),
        schedule: vec![ParamSource::State(0), ParamSource::State(1)],
        plant: FnPlant { n: 2, m: 1, f: pendulum_rhs },
        x0: vec![0.6, 0.0],
    }
}

/// The TORA coupling ε (Bupp, Bernstein & Coppola 1998's benchmark value).
const TORA_EPS: f64 = 0.1;

/// The normalised TORA (Bupp et al. 1998): ẍ₁ = (−x₁ + ε x₄² sin x₃ − ε cos x₃ u)/d,
/// ẍ₃ = (ε cos x₃ (x₁ − ε x₄² sin x₃) + u)/d, d = 1 − ε² cos² x₃.
fn tora_rhs(x: &[f64], u: &[f64], dx: &mut [f64]) {
    let (x1, x2, x3, x4) = (x[0], x[1], x[2], x[3]);
    let d = 1.0 - TORA_EPS * TORA_EPS * x3.cos().powi(2);
    dx[0] = x2;
    dx[1] = (-x1 + TORA_EPS * x4 * x4 * x3.sin() - TORA_EPS * x3.cos() * u[0]) / d;
    dx[2] = x4;
    dx[3] = (TORA_EPS * x3.cos() * (x1 - TORA_EPS * x4 * x4 * x3.sin()) + u[0]) / d;
}

/// The TORA benchmark (translational oscillator with rotational actuator), x = (cart position,
/// velocity, rotor angle, rotor rate), u = rotor torque, y = (cart position, rotor angle),
/// scheduled on p = (x₃, x₄) ∈ [−0.5, 0.5] rad × [−1, 1] rad/s (the TP literature's
/// scheduling variables, Baranyi et al.). Ω is where one quadratic Lyapunov function exists: the
/// coupling ε cos x₃ weakens away from x₃ = 0 (the cart decouples at ±π/2), and on
/// [−π/3, π/3] × [−1, 1] no common Lyapunov function exists even at decay rate 0. (On
/// [−0.5, 0.5]² the rate is higher, about 0.44 s⁻¹, but that loop leaves Ω while it swings.)
pub fn tora() -> WorkedSystem {
    let qlpv = FnModel::new(2, 4, 5, |p, s| {
        let (x3, x4) = (p[0], p[1]);
        let e = TORA_EPS;
        let d = 1.0 - e * e * x3.cos().powi(2);
        let (c3, s3) = (x3.cos(), x3.sin());
        #[rustfmt::skip]
        let m = [
            0.0, 1.0, 0.0, 0.0, 0.0,
            -1.0 / d, 0.0, 0.0, e * x4 * s3 / d, -e * c3 / d,
            0.0, 0.0, 0.0, 1.0, 0.0,
            e * c3 / d, 0.0, 0.0, -e * e * c3 * x4 * s3 / d, 1.0 / d,
        ];
        s.copy_from_slice(&m);
    });
    WorkedSystem {
        name: "tora",
        source: "Bupp, Bernstein & Coppola (1998) TORA benchmark; qLPV form as in Baranyi et al.'s TP model papers",
        qlpv,
        domain: vec![(-0.5, 0.5), (-1.0, 1.0)],
        c: Mat::from_fn(2, 4, |i, j| if (i, j) == (0, 0) || (i, j) == (1, 2) { 1.0 } else { 0.0 }),
        schedule: vec![ParamSource::State(2), ParamSource::State(3)],
        plant: FnPlant { n: 4, m: 1, f: tora_rhs },
        x0: vec![0.05, 0.0, 0.0, 0.0],
    }
}

/// The decay-rate search stops here: beyond it the gains of a fully actuated system (the
/// pendulum) only grow; a rate of 5 s⁻¹ settles within about a second.
const MAX_RATE: f64 = 5.0;

/// What a worked system's study found.
#[derive(Clone, Debug, Serialize)]
pub struct SystemReport {
    /// The system.
    pub name: String,
    /// Ranks per mode.
    pub ranks: Vec<usize>,
    /// Vertices of the CNO model.
    pub vertices: usize,
    /// Smallest column maximum of the CNO weights per mode (1 = normal).
    pub cno_min_column_max: Vec<f64>,
    /// The largest verified output-feedback decay rate (controller), 1/s.
    pub decay_rate: f64,
    /// How the closed loop ended.
    pub status: String,
    /// ‖x(t_final)‖.
    pub final_state_norm: f64,
    /// max |u|.
    pub peak_input: f64,
    /// Time p spent outside Ω (the guarantee does not hold there), s.
    pub time_outside_domain: f64,
}

/// The whole study of `sys` on a `grid_points`-per-axis grid with a `t_final` s run.
///
/// # Errors
/// Transformation, hull, LMI and simulation set-up errors; no verified design is
/// [`Error::Infeasible`].
pub fn run_system(sys: &WorkedSystem, grid_points: usize, t_final: f64) -> Result<(SystemReport, TpModel, Response)> {
    let dim = sys.domain.len();
    let grid = Grid::equidistant(&Domain::new(&sys.domain)?, &vec![grid_points; dim])?;
    let (tp, rep) = tp_transform(&sys.qlpv, &grid, &TransformSettings { accuracy_points: 0, ..Default::default() })?;
    let (cvx, diags) = convex_hull(&tp, &[HullSettings::of(HullKind::Cno)])?;
    let n = sys.plant.n;
    let ps = PolytopicSystem::from_tp(&cvx, n, sys.plant.m, Some(&sys.c))?;
    let phi = sys.x0.iter().map(|v| v * v).sum::<f64>().sqrt();
    let target = DecayTarget::OutputFeedback {
        controller: ControllerSettings {
            objective: ControllerObjective::MinInputBound,
            initial_state_bound: Some(phi),
            ..Default::default()
        },
        observer: ObserverSettings::default(),
        observer_factor: 3.0,
    };
    let found = max_decay_rate(&ps, &target, &DecaySearchSettings { tol: 1e-2, max_rate: MAX_RATE, ..Default::default() })?;
    let design = found.output_feedback().ok_or_else(|| Error::Infeasible(format!("{}: {}", sys.name, found.report.message)))?;
    let gains = design.gains().ok_or_else(|| Error::Infeasible(format!("{}: {}", sys.name, design.message)))?;
    let spec = LoopSpec {
        model: &cvx,
        c: sys.c.clone(),
        gains: &gains,
        schedule: Schedule::TrueState(sys.schedule.clone()),
        saturation: None,
        disturbance: None,
        noise: None,
    };
    let r = simulate_loop(&sys.plant, &spec, &sys.x0, &LoopSettings { dt: 1e-3, t_final, record_every: 10, ..Default::default() })?;
    drop(spec);
    let report = SystemReport {
        name: sys.name.into(),
        ranks: rep.ranks,
        vertices: cvx.vertex_count(),
        cno_min_column_max: diags.iter().map(|d| d.column_max.iter().copied().fold(f64::INFINITY, f64::min)).collect(),
        decay_rate: design.controller.decay_rate,
        status: r.status.name().into(),
        final_state_norm: r.states.last().map_or(f64::NAN, |x| x.iter().map(|v| v * v).sum::<f64>().sqrt()),
        peak_input: r.inputs.iter().fold(0.0f64, |m, u| m.max(u[0].abs())),
        time_outside_domain: r.time_outside_domain,
    };
    Ok((report, cvx, r))
}

#[cfg(test)]
mod tests {
    use super::*;
    use tp_core::QlpvModel;

    #[test]
    fn the_qlpv_forms_are_the_equations_of_motion() {
        let mut rng = tp_core::rng::SplitMix64::new(11);
        for sys in [pendulum(), tora()] {
            let (n, m) = (sys.plant.n, sys.plant.m);
            let mut s = vec![0.0; n * (n + m)];
            let (mut dx, mut x) = (vec![0.0; n], vec![0.0; n]);
            for _ in 0..200 {
                for xi in x.iter_mut() {
                    *xi = rng.range(-1.0, 1.0);
                }
                let p: Vec<f64> = sys.schedule.iter().map(|s| if let ParamSource::State(i) = *s { x[i] } else { 0.0 }).collect();
                let u = [rng.range(-2.0, 2.0)];
                sys.qlpv.eval(&p, &mut s).unwrap();
                (sys.plant.f)(&x, &u, &mut dx);
                for i in 0..n {
                    let lin: f64 = (0..n).map(|j| s[i * (n + m) + j] * x[j]).sum::<f64>() + s[i * (n + m) + n] * u[0];
                    assert!((lin - dx[i]).abs() <= 1e-12 * (1.0 + dx[i].abs()), "{} row {i}: {lin} vs {}", sys.name, dx[i]);
                }
            }
        }
    }
}
