//! The design search of the wing study (§5, Fig. 4): which verified design comes closest to the
//! closed-loop figures the paper reports, and the measured trade-off of every design tried.
//!
//! The paper reports for U = 20 m/s, a = −0.4, x(0) = (0.01 m, 0.1 rad, 0, 0): the pitch settles
//! in 0.2 s without overshoot, the plunge in 0.75 s with a maximal overshoot of about 110 %, and
//! the control peaks at 52 ([`PaperTargets`], the paper's numbers and nothing else). This search
//! uses the project's own design tools as levers:
//!
//! 1. the hull of every mode (every kind, and the hull chosen for the LMI objective,
//!    [`crate::hull_choice::auto_hull`]);
//! 2. the controller's decay rate, as fractions of each hull's ceiling (the largest verified
//!    state-feedback rate with one common quadratic Lyapunov function, found first);
//! 3. the gains' normalisation (the minimal input bound for ‖x(0)‖, or feasibility);
//!
//! and then, around the designs closest to the targets, one lever at a time: the observer's rate,
//! Tuan et al.'s pair conditions, pole regions, an input bound, and a Lyapunov function that
//! depends on the airspeed mode ([`tp_lmi::parameter_dependent_state_feedback`], |U̇| = 0 in
//! every run). Every design is simulated on the nonlinear wing from both observer starts
//! ([`ObserverStart`]: x̂(0) = 0 and x̂(0) from y(0)), scheduled on the true state as in the
//! paper and, reported beside it, on the estimate. Each design's guarantee is verified: its
//! certified decay rate (from its own matrices) and the certified multiple of x(0) — the largest
//! β for which β·x(0) is inside an invariant ellipsoid of the loop inside Ω
//! ([`super::region::certified_scale`]). A design whose LMIs fail is listed with its status and
//! not simulated.
//!
//! The frontier ([`FrontierPoint`]) is every completed true-state run of a verified design with
//! its settling times, overshoots, max |u|, certified rate and certified multiple; the points no
//! other point beats in both plunge settling and max |u| (and in pitch settling and max |u|) are
//! marked Pareto. [`TargetSummary`] says per target how many runs meet it, the best value, and the
//! best value among the runs that meet the other targets: a target no run meets binds.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::time::Instant;
use tp_core::hull::{HullDiagnostics, HullKind, HullSettings, convex_hull_checked};
use tp_core::{OutOfDomain, TpModel};
use tp_lmi::{
    ControllerObjective, ControllerSettings, DecaySearchSettings, DecayTarget, LmiStatus, LyapunovDependence, ObserverSettings,
    OutputFeedbackDesign, ParameterDependentSettings, PoleRegion, PolytopicSystem, Relaxation, Scaling, decay_observer, max_decay_rate,
    output_feedback, parameter_dependent_state_feedback, spectral_abscissa,
};
use tp_sim::{AeroelasticWing, MetricSettings, Scheduling, signal_metrics};

use super::wing::{
    DecayChoice, ObserverStart, RunMetrics, RunsAndGuarantee, StudyArtifacts, StudyReport, Timings, WingStudySettings, auto_hull_stage,
    certified_multiple, lmi_report, output_matrix, runs_and_guarantee, simulate_stage, transform_stage,
};

/// An overshoot below this (percent of the initial error) counts as "no overshoot": it is inside
/// the default 2 % settling band, so a figure cannot show it.
pub const NO_OVERSHOOT_PERCENT: f64 = 2.0;

/// The wider settling band (fraction of the initial error) whose plunge settling time is reported
/// beside the study's band: the paper does not state its band.
pub const WIDE_SETTLING_BAND: f64 = 0.05;

/// The closed-loop figures the paper reports (§5, Fig. 4) as targets; nothing computed is ever
/// written here.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaperTargets {
    /// Pitch settling time, s (paper: 0.2).
    pub pitch_settling: f64,
    /// Largest pitch overshoot, % (paper: none; [`NO_OVERSHOOT_PERCENT`]).
    pub pitch_overshoot: f64,
    /// Plunge settling time, s (paper: 0.75).
    pub plunge_settling: f64,
    /// Largest plunge overshoot, % (paper: about 110).
    pub plunge_overshoot: f64,
    /// Largest |u| (paper: 52).
    pub peak_control: f64,
}

impl Default for PaperTargets {
    fn default() -> Self {
        PaperTargets {
            pitch_settling: 0.2,
            pitch_overshoot: NO_OVERSHOOT_PERCENT,
            plunge_settling: 0.75,
            plunge_overshoot: 110.0,
            peak_control: 52.0,
        }
    }
}

/// One of the paper's targets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Target {
    /// Pitch settling time.
    PitchSettling,
    /// Pitch overshoot.
    PitchOvershoot,
    /// Plunge settling time.
    PlungeSettling,
    /// Plunge overshoot.
    PlungeOvershoot,
    /// Largest |u|.
    PeakControl,
}

impl Target {
    /// Every target, in the report's order.
    pub const ALL: [Target; 5] =
        [Target::PitchSettling, Target::PitchOvershoot, Target::PlungeSettling, Target::PlungeOvershoot, Target::PeakControl];

    /// The paper's value of this target.
    pub fn paper(self, t: &PaperTargets) -> f64 {
        match self {
            Target::PitchSettling => t.pitch_settling,
            Target::PitchOvershoot => t.pitch_overshoot,
            Target::PlungeSettling => t.plunge_settling,
            Target::PlungeOvershoot => t.plunge_overshoot,
            Target::PeakControl => t.peak_control,
        }
    }

    /// The run's value of this target (∞ when it did not settle).
    pub fn value(self, p: &FrontierPoint) -> f64 {
        match self {
            Target::PitchSettling => p.pitch_settling,
            Target::PitchOvershoot => p.pitch_overshoot,
            Target::PlungeSettling => p.plunge_settling,
            Target::PlungeOvershoot => p.plunge_overshoot,
            Target::PeakControl => p.peak_control,
        }
    }

    /// Its violation, relative to the target's scale (0 when met): settling times and the control
    /// peak relative to their targets, the pitch overshoot in units of 100 %.
    fn violation(self, value: f64, t: &PaperTargets) -> f64 {
        let target = self.paper(t);
        match self {
            Target::PitchOvershoot => ((value - target) / 100.0).max(0.0),
            _ => (value / target - 1.0).max(0.0),
        }
    }
}

impl std::fmt::Display for Target {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Target::PitchSettling => "pitch settling",
            Target::PitchOvershoot => "pitch overshoot",
            Target::PlungeSettling => "plunge settling",
            Target::PlungeOvershoot => "plunge overshoot",
            Target::PeakControl => "max |u|",
        })
    }
}

/// The hull lever.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum HullLever {
    /// The same kind on every mode.
    Kind(HullKind),
    /// Chosen per mode by the largest verified controller decay rate
    /// ([`crate::hull_choice::auto_hull`]).
    Auto,
}

impl std::fmt::Display for HullLever {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HullLever::Kind(k) => write!(f, "{k}"),
            HullLever::Auto => f.write_str("auto"),
        }
    }
}

/// The controller's Lyapunov function.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LyapunovLever {
    /// One common quadratic function (Theorem 1).
    #[default]
    Common,
    /// V = xᵀ(Σ_l w̄_l(U) P_l)x on the airspeed mode, |U̇| = 0 (the airspeed is a constant of every
    /// run): gains by feasibility.
    Airspeed,
}

/// Everything that defines one design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DesignLevers {
    /// The hull.
    pub hull: HullLever,
    /// The controller's decay rate, s⁻¹.
    pub decay_rate: f64,
    /// The same as a fraction of the hull's ceiling.
    pub rate_fraction: f64,
    /// The gains' normalisation (the airspeed-dependent function uses feasibility).
    pub objective: ControllerObjective,
    /// The controller's Lyapunov function.
    pub lyapunov: LyapunovLever,
    /// The pair conditions of controller and observer.
    pub relaxation: Relaxation,
    /// The controller's pole region.
    pub pole_region: PoleRegion,
    /// An input bound ‖u‖ ≤ this for ‖x(0)‖ ≤ φ, imposed with the feasibility normalisation.
    pub input_bound: Option<f64>,
    /// The observer's decay rate as a multiple of the controller's.
    pub observer_factor: f64,
}

impl DesignLevers {
    /// One line naming the levers.
    pub fn label(&self) -> String {
        let mut s = format!(
            "{} hull, rate {:.4} ({:.0} % of its ceiling), {}",
            self.hull,
            self.decay_rate,
            100.0 * self.rate_fraction,
            match self.objective {
                ControllerObjective::MinInputBound => "minimal input bound",
                ControllerObjective::Feasibility => "feasibility gains",
            }
        );
        if self.lyapunov == LyapunovLever::Airspeed {
            s.push_str(", P(U)");
        }
        if self.relaxation != Relaxation::Plain {
            s.push_str(&format!(", {:?} pairs", self.relaxation));
        }
        if let Some(z) = self.pole_region.min_damping {
            s.push_str(&format!(", damping ≥ {z}"));
        }
        if let Some(h) = self.pole_region.max_speed {
            s.push_str(&format!(", Re z > −{h}"));
        }
        if let Some(b) = self.input_bound {
            s.push_str(&format!(", ‖u‖ ≤ {b}"));
        }
        s.push_str(&format!(", observer ×{}", self.observer_factor));
        s
    }
}

/// The settings of the design search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DesignSearchSettings {
    /// The hull kinds. Default SNNN, INO, IRNO, CNO, MVS, box.
    pub hulls: Vec<HullKind>,
    /// Also the hull chosen for the largest verified decay rate (about 70 s on the 102⁴ grid).
    /// Default true.
    pub auto_hull: bool,
    /// Controller rates as fractions of each hull's ceiling. Default 0.5, 0.8, 0.97.
    pub rate_fractions: Vec<f64>,
    /// Gains' normalisations. Default both.
    pub objectives: Vec<ControllerObjective>,
    /// How many of the designs closest to the targets are refined lever by lever. Default 3.
    pub refine: usize,
    /// Refinement passes: each refines the closest designs not refined before (a refined
    /// design's variants can be refined in the next pass). Default 2.
    pub passes: usize,
    /// Observer rate multiples tried in the refinement (the base designs use the study's).
    /// Default 1.5 and 6.
    pub observer_factors: Vec<f64>,
    /// Pole regions tried in the refinement. Default damping ≥ 0.1; Re z > −200.
    pub pole_regions: Vec<PoleRegion>,
    /// Input bounds tried in the refinement (feasibility gains). Default 52 (the paper's peak).
    pub input_bounds: Vec<f64>,
    /// Try Tuan et al.'s pairs in the refinement. Default true.
    pub tuan: bool,
    /// Try the airspeed-dependent Lyapunov function in the refinement. Default true.
    pub parameter_dependent: bool,
    /// The targets. Default the paper's.
    pub targets: PaperTargets,
}

impl Default for DesignSearchSettings {
    fn default() -> Self {
        DesignSearchSettings {
            hulls: vec![HullKind::Snnn, HullKind::Ino, HullKind::Irno, HullKind::Cno, HullKind::Mvs, HullKind::Box],
            auto_hull: true,
            rate_fractions: vec![0.5, 0.8, 0.97],
            objectives: vec![ControllerObjective::MinInputBound, ControllerObjective::Feasibility],
            refine: 3,
            passes: 2,
            observer_factors: vec![1.5, 6.0],
            pole_regions: vec![
                PoleRegion { min_damping: Some(0.1), ..Default::default() },
                PoleRegion { max_speed: Some(200.0), ..Default::default() },
            ],
            input_bounds: vec![52.0],
            tuan: true,
            parameter_dependent: true,
            targets: PaperTargets::default(),
        }
    }
}

impl DesignSearchSettings {
    fn validate(&self) -> Result<()> {
        if self.hulls.is_empty() && !self.auto_hull {
            return Err(Error::Settings("the design search needs at least one hull".into()));
        }
        if self.rate_fractions.is_empty() || self.rate_fractions.iter().any(|f| !(f.is_finite() && *f > 0.0 && *f <= 1.0)) {
            return Err(Error::Settings(format!("rate fractions must be in (0, 1], got {:?}", self.rate_fractions)));
        }
        if self.objectives.is_empty() {
            return Err(Error::Settings("the design search needs at least one gain normalisation".into()));
        }
        if self.observer_factors.iter().any(|f| !(f.is_finite() && *f > 0.0)) {
            return Err(Error::Settings(format!("observer factors must be positive, got {:?}", self.observer_factors)));
        }
        if self.input_bounds.iter().any(|b| !(b.is_finite() && *b > 0.0)) {
            return Err(Error::Settings(format!("input bounds must be positive, got {:?}", self.input_bounds)));
        }
        let t = &self.targets;
        let v = [t.pitch_settling, t.pitch_overshoot, t.plunge_settling, t.plunge_overshoot, t.peak_control];
        if v.iter().any(|x| !(x.is_finite() && *x >= 0.0)) || t.pitch_settling == 0.0 || t.plunge_settling == 0.0 || t.peak_control == 0.0 {
            return Err(Error::Settings(format!("targets must be finite and positive, got {t:?}")));
        }
        Ok(())
    }
}

/// A hull's ceiling: the largest verified state-feedback decay rate with one common quadratic
/// Lyapunov function.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HullCeiling {
    /// The hull.
    pub hull: HullLever,
    /// Its vertex systems.
    pub vertices: usize,
    /// The rate, s⁻¹ (`None`: no rate ≥ 0 is feasible).
    pub rate: Option<f64>,
    /// Time of the hull and the search, s.
    pub seconds: f64,
}

/// One closed-loop run pair of a design (true-state and estimated scheduling) from one observer
/// start.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DesignRun {
    /// The observer's initial state.
    pub observer_start: ObserverStart,
    /// Scheduled on the true state (the paper's figure).
    pub true_state: RunMetrics,
    /// Scheduled on the estimate.
    pub estimated: RunMetrics,
    /// The true-state run's plunge settling time in the [`WIDE_SETTLING_BAND`], s.
    pub plunge_settling_wide_band: Option<f64>,
}

/// One design: its levers, its verification and its runs.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DesignPoint {
    /// The levers.
    pub levers: DesignLevers,
    /// Theorem 1's status (a design is simulated only when feasible).
    pub status: LmiStatus,
    /// What was solved, or which part failed.
    pub message: String,
    /// The rate the controller's own matrices certify, s⁻¹.
    pub certified_decay_rate: Option<f64>,
    /// The rate the observer's own matrices certify, s⁻¹.
    pub observer_certified_decay_rate: Option<f64>,
    /// The controller's input bound μ, when minimised or imposed.
    pub input_bound: Option<f64>,
    /// The spectral abscissa of the frozen closed loop A(p) − B(p)F(p) at p = (U, 0, 0, 0), the
    /// equilibrium every run ends at, s⁻¹: its slowest mode.
    pub equilibrium_abscissa: Option<f64>,
    /// The certified multiple of x(0) from each observer start (same order as `runs`), 0 without
    /// an invariant ellipsoid.
    pub certified_scale: Vec<f64>,
    /// The runs, one per observer start (empty when not feasible).
    pub runs: Vec<DesignRun>,
    /// Design, verification and simulation time, s.
    pub seconds: f64,
}

/// One completed true-state run of a verified design.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FrontierPoint {
    /// Index into [`DesignSearchReport::designs`].
    pub design: usize,
    /// The observer's initial state.
    pub observer_start: ObserverStart,
    /// Pitch settling time, s (∞ when it did not settle within the horizon).
    pub pitch_settling: f64,
    /// Pitch overshoot, %.
    pub pitch_overshoot: f64,
    /// Plunge settling time, s (∞ when it did not settle).
    pub plunge_settling: f64,
    /// Plunge overshoot, %.
    pub plunge_overshoot: f64,
    /// Plunge oscillations.
    pub plunge_oscillations: usize,
    /// max |u|.
    pub peak_control: f64,
    /// The plunge settling time in the [`WIDE_SETTLING_BAND`], s.
    pub plunge_settling_wide_band: Option<f64>,
    /// The same design and start scheduled on the estimate: pitch settling, s.
    pub estimated_pitch_settling: Option<f64>,
    /// … plunge settling, s.
    pub estimated_plunge_settling: Option<f64>,
    /// … max |u| (`None` when that run did not complete).
    pub estimated_peak_control: Option<f64>,
    /// The design's certified decay rate, s⁻¹.
    pub certified_decay_rate: f64,
    /// The certified multiple of this x(0) (β ≥ 1: x(0) itself is certified).
    pub certified_scale: f64,
    /// Relative violation of the targets (0: every target met).
    pub violation: f64,
    /// Which targets it meets (in [`Target::ALL`]'s order).
    pub meets: [bool; 5],
    /// No other point has both a shorter-or-equal plunge settling and a smaller-or-equal max |u|
    /// (one of them strictly).
    pub pareto_plunge: bool,
    /// The same for pitch settling and max |u|.
    pub pareto_pitch: bool,
}

/// What one target's runs reach.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TargetSummary {
    /// The target.
    pub target: Target,
    /// The paper's value.
    pub paper: f64,
    /// How many frontier points meet it.
    pub met_by: usize,
    /// The best value over every point.
    pub best: Option<f64>,
    /// The frontier point with it.
    pub best_point: Option<usize>,
    /// The best value among the points that meet every other target that some point meets
    /// (`None`: no point does).
    pub best_meeting_others: Option<f64>,
}

/// The design search's report (`report.json`'s `design_search`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DesignSearchReport {
    /// The settings.
    pub settings: DesignSearchSettings,
    /// Each hull's ceiling.
    pub ceilings: Vec<HullCeiling>,
    /// Every design tried.
    pub designs: Vec<DesignPoint>,
    /// Every completed true-state run of a verified design.
    pub frontier: Vec<FrontierPoint>,
    /// The frontier point closest to the targets (smallest violation, then smallest max |u|).
    pub best: Option<usize>,
    /// Whether `best` meets every target.
    pub targets_met: bool,
    /// Per target.
    pub targets: Vec<TargetSummary>,
    /// Which target binds, with the numbers.
    pub conclusion: String,
    /// Wall time, s.
    pub seconds: f64,
}

/// A hull built for the search.
struct HullStage {
    lever: HullLever,
    model: TpModel,
    diagnostics: Vec<HullDiagnostics>,
    hull_choice: Option<crate::hull_choice::AutoHullReport>,
    sys: PolytopicSystem,
    ceiling: Option<f64>,
}

fn scaling(s: &WingStudySettings) -> Scaling {
    if s.scaling { Scaling::Auto } else { Scaling::Off }
}

fn hull_stage(s: &WingStudySettings, tp: &TpModel, qlpv: &tp_sim::WingQlpv, lever: &HullLever) -> Result<(HullStage, HullCeiling)> {
    let t = Instant::now();
    let (model, diagnostics, hull_choice) = match lever {
        HullLever::Kind(k) => {
            let (m, d, _) = convex_hull_checked(tp, &[HullSettings::of(k.clone())], qlpv, 200, 7)?;
            (m, d, None)
        }
        // The gridded bound is the study's (`--hull auto`), not a lever: left out here.
        HullLever::Auto => auto_hull_stage(s, tp, qlpv, false)?,
    };
    let sys = PolytopicSystem::from_tp(&model, 4, 1, Some(&output_matrix()))?;
    let target = DecayTarget::StateFeedback(ControllerSettings { scaling: scaling(s), ..Default::default() });
    let found = max_decay_rate(&sys, &target, &DecaySearchSettings { tol: 1e-3, max_rate: 20.0, ..Default::default() })?;
    let ceiling = found.report.decay_rate;
    let report = HullCeiling { hull: lever.clone(), vertices: model.vertex_count(), rate: ceiling, seconds: t.elapsed().as_secs_f64() };
    Ok((HullStage { lever: lever.clone(), model, diagnostics, hull_choice, sys, ceiling }, report))
}

/// The study's settings for one design's levers (rate fixed, the rest as the study's).
fn study_for(s: &WingStudySettings, l: &DesignLevers) -> WingStudySettings {
    WingStudySettings {
        decay: DecayChoice::Fixed(l.decay_rate),
        observer_factor: l.observer_factor,
        controller_objective: l.objective,
        relaxation: l.relaxation,
        pole_region: l.pole_region,
        hull_auto: l.hull == HullLever::Auto,
        hull: match &l.hull {
            HullLever::Kind(k) => k.clone(),
            HullLever::Auto => s.hull.clone(),
        },
        ..s.clone()
    }
}

/// Theorem 1 (or the airspeed-dependent controller with the decay-rate observer) for the levers.
fn design_for(s: &WingStudySettings, h: &HullStage, l: &DesignLevers) -> Result<OutputFeedbackDesign> {
    let phi = s.initial_state.iter().map(|v| v * v).sum::<f64>().sqrt();
    let observer = ObserverSettings {
        decay_rate: l.observer_factor * l.decay_rate,
        scaling: scaling(s),
        relaxation: l.relaxation,
        ..Default::default()
    };
    match l.lyapunov {
        LyapunovLever::Common => {
            let min_input = l.objective == ControllerObjective::MinInputBound;
            let cs = ControllerSettings {
                decay_rate: l.decay_rate,
                objective: l.objective,
                initial_state_bound: (min_input || l.input_bound.is_some()).then_some(phi),
                input_bound: l.input_bound,
                scaling: scaling(s),
                relaxation: l.relaxation,
                pole_region: l.pole_region,
                ..Default::default()
            };
            Ok(output_feedback(&h.sys, &cs, &observer)?)
        }
        LyapunovLever::Airspeed => {
            let inf = f64::INFINITY;
            let dep: LyapunovDependence = h.model.weight_rates(&[0], &[0.0, inf, inf, inf])?.into();
            let ps = ParameterDependentSettings {
                decay_rate: l.decay_rate,
                relaxation: l.relaxation,
                scaling: scaling(s),
                ..Default::default()
            };
            let c = parameter_dependent_state_feedback(&h.sys, &dep, &ps)?;
            let o = decay_observer(&h.sys, &observer)?;
            Ok(OutputFeedbackDesign::from_parts(c, o))
        }
    }
}

/// The spectral abscissa of A − BF at p = (U, 0, 0, 0).
fn equilibrium_abscissa(s: &WingStudySettings, h: &HullStage, design: &OutputFeedbackDesign) -> Result<Option<f64>> {
    let Some(f) = &design.controller.gains else { return Ok(None) };
    let w = h.model.weights_at(&[s.speed, 0.0, 0.0, 0.0], OutOfDomain::Clamp)?;
    let v = h.model.vertex_weights(&w);
    let (n, m) = (h.sys.nstates(), h.sys.ninputs());
    // The frozen PDC loop is A(p) − B(p)F(p) = Σ_r Σ_s w_r w_s (A_r − B_r F_s): blend each factor.
    let blend = |f: &dyn Fn(usize) -> f64| v.iter().enumerate().map(|(r, wr)| wr * f(r)).sum::<f64>();
    let fp: Vec<Vec<f64>> = (0..m).map(|k| (0..n).map(|j| blend(&|r| f[r][k][j])).collect()).collect();
    let acl = faer::Mat::from_fn(n, n, |i, j| {
        blend(&|r| h.sys.a(r)[(i, j)]) - (0..m).map(|k| blend(&|r| h.sys.b(r)[(i, k)]) * fp[k][j]).sum::<f64>()
    });
    Ok(Some(spectral_abscissa(acl.as_ref())))
}

/// Designs, verifies and simulates one set of levers; returns the point and its design.
fn evaluate(s: &WingStudySettings, h: &HullStage, l: DesignLevers, qlpv: &tp_sim::WingQlpv) -> Result<(DesignPoint, OutputFeedbackDesign)> {
    let t = Instant::now();
    let wing = AeroelasticWing { params: s.params, plant_sign: s.plant_sign };
    let design = design_for(s, h, &l)?;
    let mut point = DesignPoint {
        status: design.status,
        message: design.message.clone(),
        certified_decay_rate: design.controller.certified_decay_rate,
        observer_certified_decay_rate: design.observer.certified_decay_rate,
        input_bound: design.controller.input_bound,
        equilibrium_abscissa: None,
        certified_scale: Vec::new(),
        runs: Vec::new(),
        seconds: 0.0,
        levers: l,
    };
    if design.status.is_feasible() {
        point.equilibrium_abscissa = equilibrium_abscissa(s, h, &design)?;
        for start in [ObserverStart::Zero, ObserverStart::FromOutput] {
            let ws = WingStudySettings { observer_start: start, ..study_for(s, &point.levers) };
            let (metrics, responses) = simulate_stage(&ws, &wing, qlpv, &h.model, &design)?;
            let (Some(ts), Some(est)) = (
                metrics.iter().position(|m| m.scheduling == Scheduling::TrueState),
                metrics.iter().position(|m| m.scheduling == Scheduling::Estimated),
            ) else {
                return Err(Error::Settings("the simulation stage returned no run".into()));
            };
            let r = &responses[ts];
            let wide = if r.success() {
                signal_metrics(&r.time, &r.state(0), &MetricSettings { settling_band: WIDE_SETTLING_BAND })?.settling_time
            } else {
                None
            };
            let gains = design.gains().ok_or_else(|| Error::Settings("a solved design without gains".into()))?;
            let spec = tp_sim::WingPlant { wing: wing.clone(), speed: s.speed }.loop_spec(&h.model, &gains);
            let (status, scale) = certified_multiple(&ws, &spec)?;
            point.certified_scale.push(if status.is_feasible() { scale } else { 0.0 });
            point.runs.push(DesignRun {
                observer_start: start,
                true_state: metrics[ts].clone(),
                estimated: metrics[est].clone(),
                plunge_settling_wide_band: wide,
            });
        }
    }
    point.seconds = t.elapsed().as_secs_f64();
    Ok((point, design))
}

/// The refinement's variants of a design: one lever changed each.
fn variants(ds: &DesignSearchSettings, base: &DesignLevers) -> Vec<DesignLevers> {
    let mut out = Vec::new();
    for &f in &ds.observer_factors {
        out.push(DesignLevers { observer_factor: f, ..base.clone() });
    }
    if ds.tuan {
        out.push(DesignLevers { relaxation: Relaxation::Tuan, ..base.clone() });
    }
    for &r in &ds.pole_regions {
        out.push(DesignLevers { pole_region: r, ..base.clone() });
    }
    for &b in &ds.input_bounds {
        out.push(DesignLevers { input_bound: Some(b), objective: ControllerObjective::Feasibility, ..base.clone() });
    }
    if ds.parameter_dependent {
        out.push(DesignLevers { lyapunov: LyapunovLever::Airspeed, objective: ControllerObjective::Feasibility, ..base.clone() });
    }
    out
}

/// Evaluates the designs in parallel (each solve and run is single-threaded); the results keep the
/// jobs' order, so the report does not depend on the thread count.
fn evaluate_all(
    s: &WingStudySettings,
    stages: &[HullStage],
    jobs: &[(usize, DesignLevers)],
    qlpv: &tp_sim::WingQlpv,
) -> Result<(Vec<DesignPoint>, Vec<OutputFeedbackDesign>)> {
    use rayon::prelude::*;
    let done: Vec<(DesignPoint, OutputFeedbackDesign)> =
        jobs.par_iter().map(|(k, l)| evaluate(s, &stages[*k], l.clone(), qlpv)).collect::<Result<_>>()?;
    Ok(done.into_iter().unzip())
}

/// The frontier points of design `k`.
fn frontier_points(k: usize, d: &DesignPoint, targets: &PaperTargets) -> Vec<FrontierPoint> {
    let mut out = Vec::new();
    for (run, &scale) in d.runs.iter().zip(&d.certified_scale) {
        let m = &run.true_state;
        let (Some(pitch), Some(plunge)) = (&m.pitch, &m.plunge) else { continue };
        let mut p = FrontierPoint {
            design: k,
            observer_start: run.observer_start,
            pitch_settling: pitch.settling_time.unwrap_or(f64::INFINITY),
            pitch_overshoot: pitch.overshoot_percent,
            plunge_settling: plunge.settling_time.unwrap_or(f64::INFINITY),
            plunge_overshoot: plunge.overshoot_percent,
            plunge_oscillations: plunge.oscillations,
            peak_control: m.peak_control,
            plunge_settling_wide_band: run.plunge_settling_wide_band,
            estimated_pitch_settling: run.estimated.pitch.as_ref().and_then(|p| p.settling_time),
            estimated_plunge_settling: run.estimated.plunge.as_ref().and_then(|p| p.settling_time),
            estimated_peak_control: run.estimated.completed().then_some(run.estimated.peak_control),
            certified_decay_rate: d.certified_decay_rate.unwrap_or(0.0),
            certified_scale: scale,
            violation: 0.0,
            meets: [false; 5],
            pareto_plunge: false,
            pareto_pitch: false,
        };
        for (i, t) in Target::ALL.iter().enumerate() {
            let v = t.violation(t.value(&p), targets);
            p.meets[i] = v == 0.0;
            p.violation += v;
        }
        out.push(p);
    }
    out
}

/// Marks the Pareto points of (settling, max |u|), both minimised.
fn mark_pareto(points: &mut [FrontierPoint]) {
    let dominated = |a: (f64, f64), b: (f64, f64)| b.0 <= a.0 && b.1 <= a.1 && (b.0 < a.0 || b.1 < a.1);
    let plunge: Vec<(f64, f64)> = points.iter().map(|p| (p.plunge_settling, p.peak_control)).collect();
    let pitch: Vec<(f64, f64)> = points.iter().map(|p| (p.pitch_settling, p.peak_control)).collect();
    for (i, p) in points.iter_mut().enumerate() {
        p.pareto_plunge = plunge[i].0.is_finite() && !plunge.iter().any(|&q| dominated(plunge[i], q));
        p.pareto_pitch = pitch[i].0.is_finite() && !pitch.iter().any(|&q| dominated(pitch[i], q));
    }
}

fn summaries(points: &[FrontierPoint], targets: &PaperTargets) -> Vec<TargetSummary> {
    let attainable: Vec<bool> = (0..Target::ALL.len()).map(|j| points.iter().any(|p| p.meets[j])).collect();
    Target::ALL
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            let best =
                points.iter().enumerate().filter(|(_, p)| t.value(p).is_finite()).min_by(|a, b| t.value(a.1).total_cmp(&t.value(b.1)));
            let others = points
                .iter()
                .filter(|p| p.meets.iter().enumerate().all(|(j, &m)| j == i || m || !attainable[j]))
                .map(|p| t.value(p))
                .filter(|v| v.is_finite())
                .min_by(f64::total_cmp);
            TargetSummary {
                target: t,
                paper: t.paper(targets),
                met_by: points.iter().filter(|p| p.meets[i]).count(),
                best: best.map(|(_, p)| t.value(p)),
                best_point: best.map(|(k, _)| k),
                best_meeting_others: others,
            }
        })
        .collect()
}

/// The sentence that says which target binds.
fn conclusion(summary: &[TargetSummary], points: &[FrontierPoint], designs: &[DesignPoint], best: Option<usize>) -> String {
    let Some(b) = best else {
        return "no design could be verified and simulated to completion: no frontier".into();
    };
    let bp = &points[b];
    if bp.violation == 0.0 {
        return format!(
            "every target met by design {} ({}), x̂(0) {:?}: pitch {:.3} s / {:.1} %, plunge {:.3} s / {:.1} %, max |u| {:.1}",
            bp.design,
            designs.get(bp.design).map_or_else(|| "?".to_string(), |d| d.levers.label()),
            bp.observer_start,
            bp.pitch_settling,
            bp.pitch_overshoot,
            bp.plunge_settling,
            bp.plunge_overshoot,
            bp.peak_control
        );
    }
    let mut parts = Vec::new();
    let v = |x: Option<f64>| x.map_or("none".to_string(), |v| format!("{v:.3}"));
    let binding: Vec<&TargetSummary> = summary.iter().filter(|t| t.met_by == 0).collect();
    for t in &binding {
        parts.push(format!(
            "{} binds: no run meets the paper's {} (best {} of {} runs, {} among the runs that meet every other attainable target)",
            t.target,
            t.paper,
            v(t.best),
            points.len(),
            v(t.best_meeting_others)
        ));
    }
    if binding.is_empty() {
        parts.push("each target is met by some run, but no run meets all of them together".into());
    }
    let met: Vec<String> = Target::ALL.iter().zip(bp.meets).filter(|(_, m)| *m).map(|(t, _)| t.to_string()).collect();
    parts.push(format!(
        "the closest run (design {}, {}, x̂(0) {:?}) meets {}: pitch {:.3} s / {:.1} %, plunge {:.3} s / {:.1} %, max |u| {:.1}",
        bp.design,
        designs.get(bp.design).map_or_else(|| "?".to_string(), |d| d.levers.label()),
        bp.observer_start,
        if met.is_empty() { "no target".into() } else { met.join(", ") },
        bp.pitch_settling,
        bp.pitch_overshoot,
        bp.plunge_settling,
        bp.plunge_overshoot,
        bp.peak_control
    ));
    if let Some(w) = bp.plunge_settling_wide_band {
        parts.push(format!("in a {:.0} % band its plunge settles in {w:.3} s", 100.0 * WIDE_SETTLING_BAND));
    }
    if let (Some(p), Some(h), Some(u)) = (bp.estimated_pitch_settling, bp.estimated_plunge_settling, bp.estimated_peak_control) {
        parts.push(format!("scheduled on the estimate: pitch {p:.3} s, plunge {h:.3} s, max |u| {u:.1}"));
    }
    if let Some(a) = designs.iter().filter_map(|d| d.equilibrium_abscissa).min_by(f64::total_cmp) {
        parts.push(format!(
            "no design moves the slowest pole of A(p) − B(p)F(p) at the equilibrium p = (U, 0, 0, 0) left of {a:.3} 1/s, and a mode e^({a:.3} t) needs ln(50)/{:.3} = {:.3} s to fall to 2 %",
            -a,
            50f64.ln() / -a
        ));
    }
    format!("targets not met. {}.", parts.join("; "))
}

/// Runs the design search on a TP model of the wing.
fn search(
    s: &WingStudySettings,
    ds: &DesignSearchSettings,
    tp: &TpModel,
    qlpv: &tp_sim::WingQlpv,
    progress: &mut dyn FnMut(&str, &str),
) -> Result<(DesignSearchReport, Vec<HullStage>, Vec<OutputFeedbackDesign>)> {
    ds.validate()?;
    let t_all = Instant::now();
    let mut levers: Vec<HullLever> = ds.hulls.iter().cloned().map(HullLever::Kind).collect();
    if ds.auto_hull {
        levers.push(HullLever::Auto);
    }
    let names: Vec<String> = levers.iter().map(ToString::to_string).collect();
    progress("design", &format!("hulls {} and their decay-rate ceilings", names.join(", ")));
    let built: Vec<(HullStage, HullCeiling)> = {
        use rayon::prelude::*;
        levers.par_iter().map(|l| hull_stage(s, tp, qlpv, l)).collect::<Result<_>>()?
    };
    let (stages, ceilings): (Vec<HullStage>, Vec<HullCeiling>) = built.into_iter().unzip();
    let mut jobs = Vec::new();
    for (k, h) in stages.iter().enumerate() {
        let Some(ceiling) = h.ceiling else { continue };
        for &fraction in &ds.rate_fractions {
            for &objective in &ds.objectives {
                let l = DesignLevers {
                    hull: h.lever.clone(),
                    decay_rate: fraction * ceiling,
                    rate_fraction: fraction,
                    objective,
                    lyapunov: LyapunovLever::Common,
                    relaxation: Relaxation::Plain,
                    pole_region: PoleRegion::default(),
                    input_bound: None,
                    observer_factor: s.observer_factor,
                };
                jobs.push((k, l));
            }
        }
    }
    progress(
        "design",
        &format!("{} designs: {} rates × {} normalisations per hull", jobs.len(), ds.rate_fractions.len(), ds.objectives.len()),
    );
    let (mut designs, mut solved) = evaluate_all(s, &stages, &jobs, qlpv)?;
    let mut owner: Vec<usize> = jobs.iter().map(|j| j.0).collect();
    // Refine the designs closest to the targets, one lever at a time, pass by pass.
    let mut refined = vec![false; designs.len()];
    for pass in 0..ds.passes {
        let mut ranked: Vec<(f64, usize)> = Vec::new();
        for (k, d) in designs.iter().enumerate() {
            if let Some(v) = frontier_points(k, d, &ds.targets).iter().map(|p| p.violation).min_by(f64::total_cmp) {
                ranked.push((v, k));
            }
        }
        ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
        let chosen: Vec<usize> = ranked.iter().map(|r| r.1).filter(|&k| !refined[k]).take(ds.refine).collect();
        let mut jobs: Vec<(usize, DesignLevers)> = Vec::new();
        for &k in &chosen {
            refined[k] = true;
            for v in variants(ds, &designs[k].levers) {
                if !designs.iter().any(|d| d.levers == v) && !jobs.iter().any(|j| j.1 == v) {
                    jobs.push((owner[k], v));
                }
            }
        }
        if jobs.is_empty() {
            break;
        }
        progress(
            "design",
            &format!("pass {}: refining the {} closest designs lever by lever: {} designs", pass + 1, chosen.len(), jobs.len()),
        );
        let (more, more_solved) = evaluate_all(s, &stages, &jobs, qlpv)?;
        designs.extend(more);
        solved.extend(more_solved);
        owner.extend(jobs.iter().map(|j| j.0));
        refined.resize(designs.len(), false);
    }
    let mut frontier: Vec<FrontierPoint> = designs.iter().enumerate().flat_map(|(k, d)| frontier_points(k, d, &ds.targets)).collect();
    mark_pareto(&mut frontier);
    let best = frontier
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.violation.total_cmp(&b.1.violation).then(a.1.peak_control.total_cmp(&b.1.peak_control)))
        .map(|(k, _)| k);
    let targets = summaries(&frontier, &ds.targets);
    let conclusion = conclusion(&targets, &frontier, &designs, best);
    let report = DesignSearchReport {
        settings: ds.clone(),
        ceilings,
        targets_met: best.is_some_and(|b| frontier[b].violation == 0.0),
        best,
        designs,
        frontier,
        targets,
        conclusion,
        seconds: t_all.elapsed().as_secs_f64(),
    };
    Ok((report, stages, solved))
}

/// The wing study with the design search (`tpkit wing --design paper`): the transform, the
/// search, and then the study's report, simulations and guarantee for the design closest to the
/// paper's targets, with the search in [`StudyReport::design_search`]. The study's own lever
/// settings (hull, decay, controller objective, relaxation, pole region, observer start) are the
/// search's to set and are not read; its `observer_factor` is the base designs'.
///
/// # Errors
/// Invalid settings, transformation, hull or LMI set-up errors (infeasible designs are outcomes).
pub fn run_wing_design(
    s: &WingStudySettings,
    ds: &DesignSearchSettings,
    progress: super::wing::Progress<'_>,
) -> Result<(StudyReport, StudyArtifacts)> {
    let t_all = Instant::now();
    ds.validate()?;
    let (wing, qlpv, tp, transform, t_transform) = transform_stage(s, progress)?;
    let t = Instant::now();
    let (report, mut stages, mut solved) = search(s, ds, &tp, &qlpv, progress)?;
    let t_search = t.elapsed().as_secs_f64();
    let Some(best) = report.best.map(|b| &report.frontier[b]) else {
        progress("design", "no design reached the frontier: the study's default design instead");
        let (mut rep, art) = super::wing::run_wing_study(s, progress)?;
        rep.design_search = Some(report);
        return Ok((rep, art));
    };
    let point = &report.designs[best.design];
    let k = stages.iter().position(|h| h.lever == point.levers.hull).ok_or_else(|| Error::Settings("the best design's hull".into()))?;
    let h = stages.swap_remove(k);
    let ws = WingStudySettings { observer_start: best.observer_start, guarantee: s.guarantee, ..study_for(s, &point.levers) };
    progress("lmi", &format!("the design closest to the paper's targets: {}", point.levers.label()));
    // The search's own solve of that design (not solved again).
    let design = solved.swap_remove(best.design);
    let lmi = lmi_report(&ws, &design, None);
    let RunsAndGuarantee { guarantee, metrics, responses, simulate_seconds: t_sim } =
        runs_and_guarantee(&ws, &wing, &qlpv, &h.model, &design)?;
    let rep = StudyReport {
        settings: ws,
        vertices: h.model.vertex_count(),
        transform,
        hull: h.diagnostics,
        hull_choice: h.hull_choice,
        lmi,
        metrics,
        guarantee,
        design_search: Some(report),
        timings: Timings {
            transform: t_transform,
            hull: 0.0,
            lmi: 0.0,
            simulate: t_sim,
            design_search: Some(t_search),
            total: t_all.elapsed().as_secs_f64(),
        },
    };
    Ok((rep, StudyArtifacts { model: h.model, responses, design }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(plunge: f64, pitch: f64, peak: f64) -> FrontierPoint {
        FrontierPoint {
            design: 0,
            observer_start: ObserverStart::Zero,
            pitch_settling: pitch,
            pitch_overshoot: 0.0,
            plunge_settling: plunge,
            plunge_overshoot: 100.0,
            plunge_oscillations: 4,
            peak_control: peak,
            plunge_settling_wide_band: None,
            estimated_pitch_settling: None,
            estimated_plunge_settling: None,
            estimated_peak_control: None,
            certified_decay_rate: 1.0,
            certified_scale: 1.0,
            violation: 0.0,
            meets: [false; 5],
            pareto_plunge: false,
            pareto_pitch: false,
        }
    }

    #[test]
    fn pareto_points_are_those_no_other_point_beats_in_both() {
        // (plunge settling, pitch settling, max |u|)
        let mut pts = vec![
            point(1.0, 0.5, 10.0),          // Pareto in both
            point(1.2, 0.4, 5.0),           // Pareto in both
            point(1.3, 0.6, 6.0),           // dominated by the second in both
            point(0.9, 0.7, 50.0),          // Pareto (plunge), dominated for pitch by the first
            point(1.0, 0.5, 10.0),          // a tie with the first: not strictly beaten, Pareto too
            point(f64::INFINITY, 0.1, 1.0), // never settled: not a plunge point; pitch Pareto
        ];
        mark_pareto(&mut pts);
        let plunge: Vec<bool> = pts.iter().map(|p| p.pareto_plunge).collect();
        let pitch: Vec<bool> = pts.iter().map(|p| p.pareto_pitch).collect();
        assert_eq!(plunge, [true, true, false, true, true, false]);
        // the last point (0.1 s at |u| = 1) beats every pitch point with a larger peak and a slower pitch
        assert_eq!(pitch, [false, false, false, false, false, true]);
    }

    #[test]
    fn violations_and_summaries_follow_the_paper_targets() {
        let t = PaperTargets::default();
        assert_eq!((t.pitch_settling, t.plunge_settling, t.plunge_overshoot, t.peak_control), (0.2, 0.75, 110.0, 52.0));
        let mut pts = vec![point(1.5, 0.1, 26.0), point(1.1, 0.3, 5.0)];
        for p in &mut pts {
            for (i, tg) in Target::ALL.iter().enumerate() {
                let v = tg.violation(tg.value(p), &t);
                p.meets[i] = v == 0.0;
                p.violation += v;
            }
        }
        // first: plunge 1.5/0.75 − 1 = 1; second: pitch 0.3/0.2 − 1 = 0.5, plunge 1.1/0.75 − 1
        assert!((pts[0].violation - 1.0).abs() < 1e-15);
        assert!((pts[1].violation - (0.5 + 1.1 / 0.75 - 1.0)).abs() < 1e-15);
        let s = summaries(&pts, &t);
        let plunge = &s[2];
        assert_eq!((plunge.target, plunge.met_by, plunge.best, plunge.best_point), (Target::PlungeSettling, 0, Some(1.1), Some(1)));
        // the plunge target is met by no point, so it is ignored for the others; the second point
        // misses the pitch settling (which the first meets), so among the points that meet every
        // other attainable target the best plunge settling is the first's 1.5 s.
        assert_eq!(plunge.best_meeting_others, Some(1.5));
        assert_eq!((s[0].met_by, s[0].best_meeting_others), (1, Some(0.1)));
        let c = conclusion(&s, &pts, &[], Some(0));
        assert!(c.contains("plunge settling binds") && c.contains("best 1.100 of 2 runs"), "{c}");
    }

    #[test]
    fn settings_with_bad_values_are_refused() {
        let bad = [
            DesignSearchSettings { rate_fractions: vec![1.5], ..Default::default() },
            DesignSearchSettings { rate_fractions: vec![], ..Default::default() },
            DesignSearchSettings { objectives: vec![], ..Default::default() },
            DesignSearchSettings { observer_factors: vec![f64::NAN], ..Default::default() },
            DesignSearchSettings { input_bounds: vec![-1.0], ..Default::default() },
            DesignSearchSettings { hulls: vec![], auto_hull: false, ..Default::default() },
            DesignSearchSettings { targets: PaperTargets { plunge_settling: 0.0, ..Default::default() }, ..Default::default() },
        ];
        for s in bad {
            assert!(matches!(s.validate(), Err(Error::Settings(_))), "{s:?}");
        }
        assert!(DesignSearchSettings::default().validate().is_ok());
    }
}
