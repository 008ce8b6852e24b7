//! The conservatism ladder on the wing: how far each less conservative condition lifts the
//! largest verified controller decay rate, per hull, and which pole-region design settles
//! fastest within the paper's control peak.
//!
//! For every hull of the wing's TP model on the study's grid (the paper's 102⁴ by default):
//!
//! 1. the largest verified state-feedback decay rate with one common quadratic Lyapunov
//!    function and plain pairs (Tanaka & Wang), with Tuan et al.'s pairs, and with Liu & Zhang's
//!    slack matrices (refused, with the reason, when its R·n × R·n block is too large — it is on
//!    the wing's 24 vertices — so the three are also compared on the slice at the simulation's
//!    airspeed, U held constant: 8 vertices, a 32 × 32 slack block);
//! 2. with parameter-dependent Lyapunov functions ([`tp_lmi::parameter_dependent`]): depending
//!    on the airspeed mode, whose rate is zero in every run (a guarantee at no cost); on the
//!    airspeed and pitch modes with |α̇| ≤ the pitch rate's bound of Ω (2.5 rad/s: a regional
//!    guarantee, valid while the run stays in Ω); and the same with the pitch frozen (rate 0) —
//!    **not a guarantee** for a moving pitch, the upper limit of what slowly varying pitch would
//!    allow;
//! 3. a sweep of Theorem 1 designs with pole regions (a speed bound h and a damping ratio ζ on
//!    the controller; gains by feasibility, which the region keeps moderate, and by the minimal
//!    input bound), each simulated on
//!    the nonlinear wing from the paper's initial state with true-state scheduling: the one with
//!    the shortest settling (the slower of pitch and plunge) whose max |u| stays below the
//!    paper's 52 is reported.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::time::Instant;
use tp_core::hull::{HullKind, HullSettings, convex_hull_checked};
use tp_core::{Domain, Grid, TpModel, TransformSettings, tp_transform};
use tp_lmi::{
    ControllerObjective, ControllerSettings, DecaySearchSettings, DecayTarget, LmiError, LyapunovDependence, ParameterDependentSearch,
    ParameterDependentSettings, PoleRegion, PolytopicSystem, Relaxation, max_decay_rate, max_parameter_dependent_rate,
};
use tp_sim::{AeroelasticWing, Scheduling};

use super::wing::{DecayChoice, WingStudySettings, lmi_stage, output_matrix, simulate_stage};

/// Settings of [`run_ladder`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LadderSettings {
    /// Grid points per axis. Default 102 (the paper's).
    pub grid_points: usize,
    /// The hulls compared. Default CNO, SNNN, IRNO, MVS.
    pub hulls: Vec<HullKind>,
    /// The pitch rate bound |α̇| ≤ this for the pitch-dependent Lyapunov function, rad/s.
    /// Default 2.5 (Ω's α̇ interval).
    pub pitch_rate_bound: f64,
    /// Tolerance of every rate search, s⁻¹ (relative to max(1, rate) for the
    /// parameter-dependent ones). Default 10⁻³.
    pub tol: f64,
    /// Include the parameter-dependent Lyapunov functions (the slowest rungs: 20–190 s each on
    /// the wing).
    /// Default true.
    pub parameter_dependent: bool,
    /// The controller decay rate of the pole-region designs, s⁻¹. Default 2.4 (just below the
    /// common quadratic function's ceiling on the wing, about 2.49).
    pub pole_decay_rate: f64,
    /// The pole regions tried: (max speed h, min damping ζ). Default h ∈ {100, 200, 400} ×
    /// ζ ∈ {none, 0.1}: with one common X, much smaller speed bounds leave the wing no design
    /// near its decay ceiling.
    pub pole_regions: Vec<(Option<f64>, Option<f64>)>,
    /// The control peak a pole-region design must stay below. Default 52 (the paper's).
    pub peak_limit: f64,
    /// The airspeed of the slice on which plain, Tuan and slack pairs are also compared, m/s.
    /// Default 20 (the simulation's).
    pub slice_speed: f64,
}

impl Default for LadderSettings {
    fn default() -> Self {
        let mut pole_regions = Vec::new();
        for h in [100.0, 200.0, 400.0] {
            for zeta in [None, Some(0.1)] {
                pole_regions.push((Some(h), zeta));
            }
        }
        LadderSettings {
            grid_points: 102,
            hulls: vec![HullKind::Cno, HullKind::Snnn, HullKind::Irno, HullKind::Mvs],
            pitch_rate_bound: 2.5,
            tol: 1e-3,
            parameter_dependent: true,
            pole_decay_rate: 2.4,
            pole_regions,
            peak_limit: 52.0,
            slice_speed: 20.0,
        }
    }
}

/// One rung of the ladder on one hull.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Rung {
    /// The largest verified rate, s⁻¹ (`None`: no design, or not run — see `note`).
    pub rate: Option<f64>,
    /// Clarabel solves.
    pub solves: usize,
    /// Wall time, s.
    pub seconds: f64,
    /// Why it was not run, or what it assumes.
    pub note: Option<String>,
}

/// One pole-region design, simulated.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PoleCandidate {
    /// How the controller gains were normalised.
    pub objective: ControllerObjective,
    /// Max speed h, s⁻¹.
    pub max_speed: Option<f64>,
    /// Min damping ζ.
    pub min_damping: Option<f64>,
    /// Theorem 1's status.
    pub status: tp_lmi::LmiStatus,
    /// Pitch settling time, s (true-state scheduling).
    pub pitch_settling: Option<f64>,
    /// Plunge settling time, s.
    pub plunge_settling: Option<f64>,
    /// Pitch overshoot, %.
    pub pitch_overshoot: Option<f64>,
    /// Plunge overshoot, %.
    pub plunge_overshoot: Option<f64>,
    /// max |u|.
    pub peak_control: Option<f64>,
    /// Design and simulation time, s.
    pub seconds: f64,
}

impl PoleCandidate {
    /// The slower of pitch and plunge settling, when both settled.
    pub fn settling(&self) -> Option<f64> {
        Some(self.pitch_settling?.max(self.plunge_settling?))
    }
}

/// The ladder of one hull.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LadderRow {
    /// The hull.
    pub hull: HullKind,
    /// Vertex systems.
    pub vertices: usize,
    /// Common quadratic function, plain pairs.
    pub plain: Rung,
    /// Common quadratic function, Tuan's pairs.
    pub tuan: Rung,
    /// Common quadratic function, slack matrices.
    pub slack: Rung,
    /// Lyapunov function of the airspeed mode (rate 0).
    pub pdlf_speed: Option<Rung>,
    /// Of the airspeed and pitch modes, |α̇| ≤ the bound.
    pub pdlf_pitch: Option<Rung>,
    /// Of the airspeed and pitch modes with the pitch frozen: not a guarantee for moving pitch.
    pub pdlf_frozen: Option<Rung>,
    /// Vertex systems of the slice at `slice_speed`.
    pub slice_vertices: usize,
    /// On that slice: plain, Tuan and slack pairs.
    pub slice: [Rung; 3],
    /// Every pole-region design tried.
    pub pole_candidates: Vec<PoleCandidate>,
    /// The index of the fastest-settling candidate below the peak limit.
    pub pole_best: Option<usize>,
}

/// The whole ladder.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LadderReport {
    /// The settings.
    pub settings: LadderSettings,
    /// Per hull.
    pub rows: Vec<LadderRow>,
    /// Wall time, s.
    pub seconds: f64,
}

fn quadratic(sys: &PolytopicSystem, relaxation: Relaxation, tol: f64) -> Result<Rung> {
    let t = Instant::now();
    let target = DecayTarget::StateFeedback(ControllerSettings { relaxation, ..Default::default() });
    match max_decay_rate(sys, &target, &DecaySearchSettings { tol, max_rate: 50.0, ..Default::default() }) {
        Ok(found) => {
            Ok(Rung { rate: found.report.decay_rate, solves: found.report.solves, seconds: t.elapsed().as_secs_f64(), note: None })
        }
        Err(LmiError::InvalidSetting { reason, .. }) => Ok(Rung { rate: None, solves: 0, seconds: 0.0, note: Some(reason) }),
        Err(e) => Err(e.into()),
    }
}

fn dependent(sys: &PolytopicSystem, cvx: &TpModel, modes: &[usize], rates: [f64; 4], tol: f64, note: String) -> Result<Rung> {
    let t = Instant::now();
    let dep: LyapunovDependence = cvx.weight_rates(modes, &rates)?.into();
    let phi_max = dep.rate_bounds.iter().copied().fold(0.0, f64::max);
    let search = ParameterDependentSearch { tol, max_rate: 50.0, ..Default::default() };
    let found = max_parameter_dependent_rate(sys, &dep, &ParameterDependentSettings::default(), &search)?;
    let mu = found.design.as_ref().and_then(|d| d.parameter_dependent.as_ref()).map(|p| p.finsler);
    let note = match mu {
        Some(mu) => format!("{note}; max φ_l = {phi_max:.4} 1/s; μ = {mu:.3e} s"),
        None => format!("{note}; max φ_l = {phi_max:.4} 1/s"),
    };
    Ok(Rung { rate: found.rate, solves: found.solves, seconds: t.elapsed().as_secs_f64(), note: Some(note) })
}

fn pole_candidate(
    s: &LadderSettings,
    cvx: &TpModel,
    wing: &AeroelasticWing,
    qlpv: &tp_sim::WingQlpv,
    (max_speed, min_damping): (Option<f64>, Option<f64>),
    objective: ControllerObjective,
) -> Result<PoleCandidate> {
    let t = Instant::now();
    let ws = WingStudySettings {
        grid_points: s.grid_points,
        decay: DecayChoice::Fixed(s.pole_decay_rate),
        controller_objective: objective,
        pole_region: PoleRegion { disk: None, min_damping, max_speed },
        guarantee: false,
        ..Default::default()
    };
    let (lmi, design) = lmi_stage(&ws, cvx)?;
    let mut c = PoleCandidate {
        objective,
        max_speed,
        min_damping,
        status: lmi.status,
        pitch_settling: None,
        plunge_settling: None,
        pitch_overshoot: None,
        plunge_overshoot: None,
        peak_control: None,
        seconds: 0.0,
    };
    if design.status.is_feasible() {
        let (metrics, _) = simulate_stage(&ws, wing, qlpv, cvx, &design)?;
        if let Some(m) = metrics.iter().find(|m| m.scheduling == Scheduling::TrueState) {
            c.peak_control = Some(m.peak_control);
            if let (Some(p), Some(h)) = (&m.pitch, &m.plunge) {
                (c.pitch_settling, c.plunge_settling) = (p.settling_time, h.settling_time);
                (c.pitch_overshoot, c.plunge_overshoot) = (Some(p.overshoot_percent), Some(h.overshoot_percent));
            }
        }
    }
    c.seconds = t.elapsed().as_secs_f64();
    Ok(c)
}

/// Runs the ladder. `progress` gets (hull, what) before each rung.
///
/// # Errors
/// Invalid settings, transform or hull failures, solver set-up failures (an infeasible rung is a
/// `None` rate, not an error).
pub fn run_ladder(s: &LadderSettings, progress: &mut dyn FnMut(&str, &str)) -> Result<LadderReport> {
    if !(s.pitch_rate_bound.is_finite() && s.pitch_rate_bound >= 0.0) {
        return Err(Error::Settings(format!("pitch_rate_bound must be finite and ≥ 0, got {}", s.pitch_rate_bound)));
    }
    if !(s.peak_limit > 0.0 && s.pole_decay_rate >= 0.0 && s.tol > 0.0) {
        return Err(Error::Settings("peak_limit and tol must be positive, pole_decay_rate ≥ 0".into()));
    }
    let t_all = Instant::now();
    let ws = WingStudySettings { grid_points: s.grid_points, ..Default::default() };
    let wing = AeroelasticWing { params: ws.params, plant_sign: ws.plant_sign };
    let qlpv = wing.qlpv();
    let grid = Grid::equidistant(&Domain::new(&ws.domain)?, &[s.grid_points; 4])?;
    progress("transform", &format!("{}^4 grid", s.grid_points));
    let (tp, _) = tp_transform(&qlpv, &grid, &TransformSettings::default())?;
    let mut rows = Vec::new();
    for hull in &s.hulls {
        let name = hull.to_string();
        let (cvx, _, _) = convex_hull_checked(&tp, &[HullSettings::of(hull.clone())], &qlpv, 200, 7)?;
        let sys = PolytopicSystem::from_tp(&cvx, 4, 1, Some(&output_matrix()))?;
        progress(&name, "common quadratic function: plain, Tuan, slack");
        let plain = quadratic(&sys, Relaxation::Plain, s.tol)?;
        let tuan = quadratic(&sys, Relaxation::Tuan, s.tol)?;
        let slack = quadratic(&sys, Relaxation::Slack, s.tol)?;
        let (sliced, _) = cvx.frozen(0, s.slice_speed)?;
        let slice_sys = PolytopicSystem::from_tp(&sliced, 4, 1, Some(&output_matrix()))?;
        progress(&name, &format!("the U = {} m/s slice: plain, Tuan, slack", s.slice_speed));
        let slice = [
            quadratic(&slice_sys, Relaxation::Plain, s.tol)?,
            quadratic(&slice_sys, Relaxation::Tuan, s.tol)?,
            quadratic(&slice_sys, Relaxation::Slack, s.tol)?,
        ];
        let (mut pdlf_speed, mut pdlf_pitch, mut pdlf_frozen) = (None, None, None);
        if s.parameter_dependent {
            progress(&name, "parameter-dependent Lyapunov functions");
            let inf = f64::INFINITY;
            pdlf_speed = Some(dependent(&sys, &cvx, &[0], [0.0, inf, inf, inf], s.tol, "P(U), |U̇| = 0".into())?);
            pdlf_pitch = Some(dependent(
                &sys,
                &cvx,
                &[0, 1],
                [0.0, s.pitch_rate_bound, inf, inf],
                s.tol,
                format!("P(U, α), |α̇| ≤ {} rad/s", s.pitch_rate_bound),
            )?);
            pdlf_frozen = Some(dependent(
                &sys,
                &cvx,
                &[0, 1],
                [0.0, 0.0, inf, inf],
                s.tol,
                "P(U, α) with α frozen: a bound, no guarantee for a moving pitch".into(),
            )?);
        }
        progress(&name, "pole-region designs, simulated");
        let mut pole_candidates = Vec::new();
        for objective in [ControllerObjective::Feasibility, ControllerObjective::MinInputBound] {
            for &r in &s.pole_regions {
                pole_candidates.push(pole_candidate(s, &cvx, &wing, &qlpv, r, objective)?);
            }
        }
        let pole_best = pole_candidates
            .iter()
            .enumerate()
            .filter(|(_, c)| c.peak_control.is_some_and(|p| p < s.peak_limit) && c.settling().is_some())
            .min_by(|a, b| a.1.settling().unwrap_or(f64::INFINITY).total_cmp(&b.1.settling().unwrap_or(f64::INFINITY)))
            .map(|(k, _)| k);
        rows.push(LadderRow {
            hull: hull.clone(),
            vertices: cvx.vertex_count(),
            plain,
            tuan,
            slack,
            pdlf_speed,
            pdlf_pitch,
            pdlf_frozen,
            slice_vertices: sliced.vertex_count(),
            slice,
            pole_candidates,
            pole_best,
        });
    }
    Ok(LadderReport { settings: s.clone(), rows, seconds: t_all.elapsed().as_secs_f64() })
}
