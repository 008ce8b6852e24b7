//! The paper's aeroelastic-wing study end to end (§5): qLPV model → TP model transformation on
//! the 102⁴ grid → convex hull → Theorem 1 LMIs → closed-loop simulations → metrics and report.

use crate::error::{Error, Result};
use faer::Mat;
use serde::{Deserialize, Serialize};
use std::time::Instant;
use tp_core::hull::{HullDiagnostics, HullKind, HullSettings, convex_hull_checked};
use tp_core::{Domain, Grid, HosvdSettings, MaskSource, TpModel, TransformReport, TransformSettings, tp_transform};
use tp_lmi::{
    ControllerObjective, ControllerSettings, DecayRateReport, LmiStatus, ObserverSettings, OutputFeedbackDesign, PolytopicSystem,
    decay_state_feedback, max_decay_rate, output_feedback,
};
use tp_sim::{
    AeroelasticWing, MetricSettings, ObserverController, Response, Scheduling, SignModel, SignalMetrics, SimSettings, WingParams,
    WingPlant, signal_metrics, simulate,
};

/// How the controller's decay rate is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum DecayChoice {
    /// The largest feasible rate, by bisection to `tol` (s⁻¹) on [0, `max`].
    Largest {
        /// Bisection tolerance.
        tol: f64,
        /// Upper end of the search.
        max: f64,
    },
    /// A given rate.
    Fixed(f64),
}

/// Everything the study needs; `Default` reproduces the paper's set-up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WingStudySettings {
    /// Wing parameters (set A by default, with a = `elastic_axis`).
    pub params: WingParams,
    /// Elastic-axis position a. Default −0.4.
    pub elastic_axis: f64,
    /// Ω: U, α, ḣ, α̇ intervals. Default the paper's [14,25]×[−0.1,0.1]×[−2.5,2.5]×[−2.5,2.5].
    pub domain: [(f64, f64); 4],
    /// Grid points per axis. Default 102.
    pub grid_points: usize,
    /// Hull type of every mode. Default CNO.
    pub hull: HullKind,
    /// Controller decay rate. Default the largest feasible (tolerance 0.05 s⁻¹).
    pub decay: DecayChoice,
    /// Observer decay rate as a multiple of the controller's. Default 3.
    pub observer_factor: f64,
    /// Controller gains: minimise the input bound μ for ‖x(0)‖ (default) or pure feasibility.
    pub controller_objective: ControllerObjective,
    /// Free-stream speed of the simulation, m/s. Default 20.
    pub speed: f64,
    /// Initial plant state [h, α, ḣ, α̇]. Default [0.01, 0.1, 0, 0]; observer starts at 0.
    pub initial_state: [f64; 4],
    /// Simulation horizon, s. Default 5.
    pub t_final: f64,
    /// RK4 step, s. Default 1e-4.
    pub dt: f64,
    /// Sign of the plant's friction. Default smooth (as the qLPV model).
    pub plant_sign: SignModel,
    /// Settling band, fraction of the initial error. Default 0.02.
    pub settling_band: f64,
    /// Sample without the dependency mask (the black-box streaming path).
    pub no_mask: bool,
    /// Schedule the controller with the exact weighting functions of eq. (10) instead of the
    /// linearly interpolated discretised weights (slower: model evaluations at every stage).
    pub exact_weights: bool,
}

impl Default for WingStudySettings {
    fn default() -> Self {
        WingStudySettings {
            params: WingParams::set_a(),
            elastic_axis: -0.4,
            domain: [(14.0, 25.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)],
            grid_points: 102,
            hull: HullKind::Cno,
            decay: DecayChoice::Largest { tol: 0.05, max: 20.0 },
            observer_factor: 3.0,
            controller_objective: ControllerObjective::MinInputBound,
            speed: 20.0,
            initial_state: [0.01, 0.1, 0.0, 0.0],
            t_final: 5.0,
            dt: 1e-4,
            plant_sign: SignModel::Smooth,
            settling_band: 0.02,
            no_mask: false,
            exact_weights: false,
        }
    }
}

/// The metrics of one closed-loop run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunMetrics {
    /// Scheduling mode.
    pub scheduling: Scheduling,
    /// Whether the run completed (else the status says when and why it diverged).
    pub completed: bool,
    /// The run's status.
    pub status: tp_sim::SimStatus,
    /// Pitch α metrics.
    pub pitch: SignalMetrics,
    /// Plunge h metrics.
    pub plunge: SignalMetrics,
    /// max |u|.
    pub peak_control: f64,
    /// Time the scheduling parameters spent outside Ω (weights saturated), s.
    pub time_outside_domain: f64,
    /// max |α̇| and |ḣ| reached (to compare with Ω's ±2.5).
    pub max_rates: [f64; 2],
}

/// LMI part of the report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LmiReport {
    /// Overall status of Theorem 1.
    pub status: LmiStatus,
    /// Controller decay rate used.
    pub controller_decay_rate: f64,
    /// Observer decay rate used.
    pub observer_decay_rate: f64,
    /// The bisection, when the rate was searched.
    pub bisection: Option<DecayRateReport>,
    /// The controller's input bound μ (for ‖x(0)‖), when minimised.
    pub input_bound: Option<f64>,
    /// The observer's gain bound κ.
    pub observer_gain_bound: Option<f64>,
    /// Worst verification slack (λ_min − margin) of the controller and observer blocks.
    pub worst_slack: [f64; 2],
    /// The blocks with the worst slack.
    pub worst_block: [String; 2],
    /// Number of verified LMI blocks (controller, observer).
    pub blocks: [usize; 2],
    /// Clarabel solve times of the final designs, s.
    pub solve_time: [f64; 2],
    /// Max spectral abscissa of the closed-loop vertex matrices (A−BF, A−KC).
    pub vertex_abscissa: [Option<f64>; 2],
    /// What the gains were normalised by.
    pub gain_normalisation: String,
}

/// Stage timings, s.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Timings {
    /// Sampling + HOSVD + accuracy report.
    pub transform: f64,
    /// Hulls of all modes.
    pub hull: f64,
    /// LMIs (bisection included).
    pub lmi: f64,
    /// Both simulations.
    pub simulate: f64,
    /// Everything.
    pub total: f64,
}

/// The study's report (`report.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StudyReport {
    /// Settings used.
    pub settings: WingStudySettings,
    /// Points per axis.
    pub grid: Vec<usize>,
    /// Ranks per mode.
    pub ranks: Vec<usize>,
    /// Kept singular values per mode, and the first discarded one (0 when none was computed).
    pub singular_values: Vec<SingularValues>,
    /// Number of vertex systems.
    pub vertices: usize,
    /// The TP transformation report.
    pub transform: TransformReport,
    /// Hull diagnostics per mode.
    pub hull: Vec<HullDiagnostics>,
    /// LMI design.
    pub lmi: LmiReport,
    /// Metrics per scheduling mode.
    pub metrics: Vec<RunMetrics>,
    /// Stage timings.
    pub timings: Timings,
}

/// Kept and first discarded singular values of a mode.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SingularValues {
    /// Kept.
    pub kept: Vec<f64>,
    /// The first discarded (0 if none above the numerical floor).
    pub first_discarded: f64,
}

/// Everything the figures need besides the report.
pub struct StudyArtifacts {
    /// The convex TP model.
    pub model: TpModel,
    /// Responses per scheduling mode (same order as `metrics`).
    pub responses: Vec<Response>,
    /// The LMI design.
    pub design: OutputFeedbackDesign,
}

/// Progress callback: (stage, message).
pub type Progress<'a> = &'a mut dyn FnMut(&str, &str);

/// Runs the study.
///
/// # Errors
/// Invalid settings, transformation/hull errors, LMI set-up errors, and [`Error::Infeasible`]
/// when Theorem 1 has no solution (the report is then not meaningful).
pub fn run_wing_study(s: &WingStudySettings, progress: Progress<'_>) -> Result<(StudyReport, StudyArtifacts)> {
    let t_all = Instant::now();
    if !(s.observer_factor.is_finite() && s.observer_factor > 0.0) {
        return Err(Error::Settings(format!("observer_factor must be positive, got {}", s.observer_factor)));
    }
    let params = s.params.with_elastic_axis(s.elastic_axis);
    let wing = AeroelasticWing { params, plant_sign: s.plant_sign };
    let qlpv = wing.qlpv();
    let omega = Domain::new(&s.domain)?;
    let grid = Grid::equidistant(&omega, &[s.grid_points; 4])?;
    if !omega.interval(0).contains(s.speed) {
        return Err(Error::Settings(format!("speed {} m/s is outside Ω's U interval {:?}", s.speed, s.domain[0])));
    }

    progress("transform", &format!("sampling the qLPV model on a {}^4 grid and HOSVD", s.grid_points));
    let t = Instant::now();
    let ts = TransformSettings {
        hosvd: HosvdSettings { mask: if s.no_mask { MaskSource::None } else { MaskSource::Model }, ..Default::default() },
        ..Default::default()
    };
    let (tp, transform) = tp_transform(&qlpv, &grid, &ts)?;
    let t_transform = t.elapsed().as_secs_f64();

    progress("hull", &format!("{} hull of every mode", s.hull));
    let t = Instant::now();
    let (cvx, hull, _) = convex_hull_checked(&tp, &[HullSettings::of(s.hull.clone())], &qlpv, 200, 7)?;
    let t_hull = t.elapsed().as_secs_f64();

    progress("lmi", "Theorem 1: controller and observer LMIs");
    let t = Instant::now();
    let c = Mat::from_fn(2, 4, |i, j| if i == j { 1.0 } else { 0.0 });
    let sys = PolytopicSystem::from_tp(&cvx, 4, 1, Some(&c))?;
    let (alpha, bisection) = match s.decay {
        DecayChoice::Fixed(a) => (a, None),
        DecayChoice::Largest { tol, max } => {
            let rep = max_decay_rate(
                |a| Ok(decay_state_feedback(&sys, &ControllerSettings { decay_rate: a, ..Default::default() })?.status.is_feasible()),
                max,
                tol,
            )?;
            (rep.decay_rate, Some(rep))
        }
    };
    let phi = s.initial_state.iter().map(|v| v * v).sum::<f64>().sqrt();
    let cs = ControllerSettings {
        decay_rate: alpha,
        objective: s.controller_objective,
        initial_state_bound: (s.controller_objective == ControllerObjective::MinInputBound).then_some(phi),
        ..Default::default()
    };
    let os = ObserverSettings { decay_rate: s.observer_factor * alpha, ..Default::default() };
    let design = output_feedback(&sys, &cs, &os)?;
    let t_lmi = t.elapsed().as_secs_f64();
    if !design.status.is_feasible() {
        return Err(Error::Infeasible(format!(
            "Theorem 1 is not solvable at α = {alpha}: controller {:?}, observer {:?}",
            design.controller.status, design.observer.status
        )));
    }
    let lmi = LmiReport {
        status: design.status,
        controller_decay_rate: alpha,
        observer_decay_rate: s.observer_factor * alpha,
        bisection,
        input_bound: design.controller.input_bound,
        observer_gain_bound: design.observer.gain_bound,
        worst_slack: [design.controller.solution.verification.worst_slack, design.observer.solution.verification.worst_slack],
        worst_block: [
            design.controller.solution.verification.worst_block.clone(),
            design.observer.solution.verification.worst_block.clone(),
        ],
        blocks: [design.controller.solution.verification.blocks.len(), design.observer.solution.verification.blocks.len()],
        solve_time: [design.controller.solution.solve_time, design.observer.solution.solve_time],
        vertex_abscissa: [design.controller.vertex_abscissa, design.observer.vertex_abscissa],
        gain_normalisation: match s.controller_objective {
            ControllerObjective::MinInputBound => {
                format!("controller: minimal input bound μ for ‖x(0)‖ ≤ φ = {phi:.4}; observer: minimal gain bound κ (P ⪰ I)")
            }
            ControllerObjective::Feasibility => "controller: feasibility with X ⪰ I; observer: minimal gain bound κ (P ⪰ I)".into(),
        },
    };

    progress("simulate", &format!("closed loop at U = {} m/s, both scheduling modes", s.speed));
    let t = Instant::now();
    let plant = WingPlant { wing: wing.clone(), speed: s.speed };
    let f = design.controller.gains.clone().expect("feasible design has gains");
    let k = design.observer.gains.clone().expect("feasible design has gains");
    let c_rows = vec![vec![1.0, 0.0, 0.0, 0.0], vec![0.0, 1.0, 0.0, 0.0]];
    let mut ctrl = ObserverController::<4, 1, 2>::new(&cvx, Some(&c_rows), &f, &k)?;
    if s.exact_weights {
        ctrl = ctrl.with_weights(Box::new(tp_sim::ExactScheduler::new(&cvx, &qlpv)?))?;
    }
    let ms = MetricSettings { settling_band: s.settling_band };
    let mut metrics = Vec::new();
    let mut responses = Vec::new();
    for scheduling in [Scheduling::TrueState, Scheduling::Estimated] {
        let ss = SimSettings { dt: s.dt, t_final: s.t_final, scheduling, ..Default::default() };
        let r = simulate(&plant, &mut ctrl, &s.initial_state, &ss)?;
        let pitch = signal_metrics(&r.time, &r.state(1), &ms);
        let plunge = signal_metrics(&r.time, &r.state(0), &ms);
        let peak_control = r.input(0).iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let max_rates = [r.state(2).iter().fold(0.0f64, |m, v| m.max(v.abs())), r.state(3).iter().fold(0.0f64, |m, v| m.max(v.abs()))];
        metrics.push(RunMetrics {
            scheduling,
            completed: r.success(),
            status: r.status.clone(),
            pitch,
            plunge,
            peak_control,
            time_outside_domain: r.time_outside_domain,
            max_rates,
        });
        responses.push(r);
    }
    drop(ctrl);
    let t_sim = t.elapsed().as_secs_f64();
    let singular_values = transform
        .singular_values
        .iter()
        .zip(&transform.ranks)
        .map(|(sv, &r)| SingularValues { kept: sv[..r].to_vec(), first_discarded: sv.get(r).copied().unwrap_or(0.0) })
        .collect();
    let report = StudyReport {
        settings: s.clone(),
        grid: transform.grid.clone(),
        ranks: transform.ranks.clone(),
        singular_values,
        vertices: cvx.vertex_count(),
        transform,
        hull,
        lmi,
        metrics,
        timings: Timings { transform: t_transform, hull: t_hull, lmi: t_lmi, simulate: t_sim, total: t_all.elapsed().as_secs_f64() },
    };
    Ok((report, StudyArtifacts { model: cvx, responses, design }))
}
