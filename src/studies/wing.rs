//! The paper's aeroelastic-wing study end to end (§5): qLPV model → TP model transformation on
//! the 102⁴ grid → convex hull → Theorem 1 LMIs → closed-loop simulations → metrics and report.

use crate::error::{Error, Result};
use faer::Mat;
use serde::{Deserialize, Serialize};
use std::time::Instant;
use tp_core::hull::{HullDiagnostics, HullKind, HullSettings, convex_hull_checked};
use tp_core::{Domain, Grid, HosvdSettings, MaskSource, TpModel, TransformReport, TransformSettings, tp_transform};
use tp_lmi::{
    BlockCheck, ControllerDesign, ControllerObjective, ControllerSettings, DecaySearchReport, DecaySearchSettings, DecayTarget, DesignPart,
    LmiSolution, LmiStatus, ObserverDesign, ObserverSettings, OutputFeedbackDesign, PolytopicSystem, Scaling, StateScaling, max_decay_rate,
    output_feedback,
};
use tp_sim::{
    AeroelasticWing, MetricSettings, ObserverController, Response, Scheduling, SignModel, SignalMetrics, SimSettings, WingParams,
    WingPlant, signal_metrics, simulate,
};

/// How the controller's decay rate is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum DecayChoice {
    /// The largest rate with a verified design, searched to `tol` (s⁻¹) on [0, `max`]
    /// ([`tp_lmi::max_decay_rate`]).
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
    /// Wing parameters. Default set A (elastic axis a = −0.4); move the elastic axis with
    /// [`WingParams::with_elastic_axis`], which also updates x_α and c_mα.
    pub params: WingParams,
    /// Ω: U, α, ḣ, α̇ intervals. Default the paper's `[14,25]×[−0.1,0.1]×[−2.5,2.5]×[−2.5,2.5]`.
    pub domain: [(f64, f64); 4],
    /// Grid points per axis. Default 102.
    pub grid_points: usize,
    /// Hull type of every mode. Default CNO.
    pub hull: HullKind,
    /// Choose the hull of every mode by the largest verified controller decay rate instead
    /// ([`crate::hull_choice::auto_hull`]: every kind, CNO/MVS for seeds 0–2, polygons on U, with
    /// the gridded bound; `hull` is then unused). Default false.
    #[serde(default)]
    pub hull_auto: bool,
    /// Controller decay rate. Default the largest verified one (tolerance 10⁻³ s⁻¹, observer at its
    /// rate rule).
    pub decay: DecayChoice,
    /// Observer decay rate as a multiple of the controller's. Default 3.
    pub observer_factor: f64,
    /// Controller gains: minimise the input bound μ for ‖x(0)‖ (default) or pure feasibility.
    pub controller_objective: ControllerObjective,
    /// Free-stream speed of the simulation, m/s. Default 20.
    pub speed: f64,
    /// Initial plant state [h, α, ḣ, α̇]. Default [0.01, 0.1, 0, 0].
    pub initial_state: [f64; 4],
    /// The observer's initial state: 0 (default) or the least-norm state that reproduces the
    /// measured y(0) ([`ObserverStart`]).
    #[serde(default)]
    pub observer_start: ObserverStart,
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
    /// Scale the vertex systems before the LMIs (exact power-of-two state scaling,
    /// [`tp_lmi::Scaling::Auto`]). Default true; false solves the data as given.
    pub scaling: bool,
    /// How the controller's and observer's vertex-pair conditions are written
    /// ([`tp_lmi::Relaxation`]). Default plain.
    #[serde(default)]
    pub relaxation: tp_lmi::Relaxation,
    /// Where the controller's closed-loop poles must lie at every frozen blend
    /// ([`tp_lmi::PoleRegion`]). Default none.
    #[serde(default)]
    pub pole_region: tp_lmi::PoleRegion,
    /// Also compute where and how well the design's guarantee holds ([`GuaranteeReport`]: the
    /// certified multiple of the initial state and the loop's L2 gain at the study's speed;
    /// about 1 s). Default true.
    #[serde(default = "yes")]
    pub guarantee: bool,
    /// How the simulated controller's and observer's weights follow p inside an RK4 step
    /// ([`tp_sim::WeightUpdate`]): at every stage (default, the loop as designed) or held from
    /// each step's first stage (an option: first order in dt, about 0.7× the loop's time).
    #[serde(default)]
    pub weight_update: tp_sim::WeightUpdate,
}

impl Default for WingStudySettings {
    fn default() -> Self {
        WingStudySettings {
            params: WingParams::set_a(),
            domain: [(14.0, 25.0), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)],
            grid_points: 102,
            hull: HullKind::Cno,
            hull_auto: false,
            decay: DecayChoice::Largest { tol: 1e-3, max: 20.0 },
            observer_factor: 3.0,
            controller_objective: ControllerObjective::MinInputBound,
            speed: 20.0,
            initial_state: [0.01, 0.1, 0.0, 0.0],
            observer_start: ObserverStart::Zero,
            t_final: 5.0,
            dt: 1e-4,
            plant_sign: SignModel::Smooth,
            settling_band: 0.02,
            no_mask: false,
            exact_weights: false,
            scaling: true,
            relaxation: tp_lmi::Relaxation::Plain,
            pole_region: tp_lmi::PoleRegion::default(),
            guarantee: true,
            weight_update: tp_sim::WeightUpdate::EveryStage,
        }
    }
}

fn yes() -> bool {
    true
}

/// Where the observer starts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ObserverStart {
    /// x̂(0) = 0 (what the observer knows before the first measurement).
    #[default]
    Zero,
    /// x̂(0) = C⁺ y(0) = Cᵀ(CCᵀ)⁻¹ C x(0): the least-norm state that reproduces the first
    /// measurement (for the wing's y = (h, α): the measured h(0), α(0) and zero rates, which is
    /// x(0) itself when the wing starts at rest).
    FromOutput,
}

impl ObserverStart {
    /// The observer's initial state for the plant state `x0` measured through `c` (rows of C),
    /// or `None` for [`ObserverStart::Zero`].
    ///
    /// # Errors
    /// [`Error::Settings`] when CCᵀ is singular (C's rows dependent) or the sizes differ.
    pub fn estimate(self, c: &[Vec<f64>], x0: &[f64]) -> Result<Option<Vec<f64>>> {
        match self {
            ObserverStart::Zero => Ok(None),
            ObserverStart::FromOutput => least_norm_state(c, x0).map(Some),
        }
    }
}

/// Cᵀ(CCᵀ)⁻¹ C x by Gauss–Jordan elimination with partial pivoting on the q × q matrix CCᵀ.
fn least_norm_state(c: &[Vec<f64>], x: &[f64]) -> Result<Vec<f64>> {
    let q = c.len();
    if c.iter().any(|r| r.len() != x.len()) {
        return Err(Error::Settings(format!("C has rows of other lengths than the state's {}", x.len())));
    }
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(u, v)| u * v).sum::<f64>();
    // [CCᵀ | Cx]
    let mut m: Vec<Vec<f64>> = (0..q).map(|i| (0..q).map(|j| dot(&c[i], &c[j])).chain([dot(&c[i], x)]).collect()).collect();
    let scale = m.iter().map(|r| r[..q].iter().fold(0.0f64, |a, v| a.max(v.abs()))).fold(0.0f64, f64::max);
    for k in 0..q {
        let piv = (k..q).max_by(|&a, &b| m[a][k].abs().total_cmp(&m[b][k].abs())).unwrap_or(k);
        if m[piv][k].abs() <= 1e-12 * scale.max(f64::MIN_POSITIVE) {
            return Err(Error::Settings("the observer start from y(0) needs C with independent rows".into()));
        }
        m.swap(k, piv);
        let pivot_row = m[k].clone();
        for (i, row) in m.iter_mut().enumerate() {
            if i != k {
                let f = row[k] / pivot_row[k];
                row.iter_mut().zip(&pivot_row).for_each(|(v, p)| *v -= f * p);
            }
        }
    }
    let z: Vec<f64> = (0..q).map(|i| m[i][q] / m[i][i]).collect();
    Ok((0..x.len()).map(|j| (0..q).map(|i| c[i][j] * z[i]).sum()).collect())
}

/// The metrics of one closed-loop run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunMetrics {
    /// Scheduling mode.
    pub scheduling: Scheduling,
    /// The run's status: completed, or when and why it stopped ([`RunMetrics::completed`]).
    pub status: tp_sim::SimStatus,
    /// Pitch α metrics (`None` when the run did not complete).
    pub pitch: Option<SignalMetrics>,
    /// Plunge h metrics (`None` when the run did not complete).
    pub plunge: Option<SignalMetrics>,
    /// max |u|.
    pub peak_control: f64,
    /// Time the scheduling parameters spent outside Ω (weights saturated), s.
    pub time_outside_domain: f64,
    /// max |α̇| and |ḣ| reached (to compare with Ω's ±2.5).
    pub max_rates: [f64; 2],
}

impl RunMetrics {
    /// Whether the run reached the horizon (else `status` says when and why it stopped).
    pub fn completed(&self) -> bool {
        self.status == tp_sim::SimStatus::Completed
    }
}

/// One half of Theorem 1 in the report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PartReport {
    /// Its status.
    pub status: LmiStatus,
    /// The decay rate claimed.
    pub decay_rate: f64,
    /// The rate its own matrices certify (≥ `decay_rate` when solved).
    pub certified_decay_rate: Option<f64>,
    /// The controller's input bound μ (for ‖x(0)‖) or the observer's gain bound κ, when minimised.
    pub bound: Option<f64>,
    /// Worst verification slack (λ_min − margin) and its block.
    pub worst_slack: f64,
    /// The block with the worst slack.
    pub worst_block: String,
    /// Number of verified LMI blocks.
    pub blocks: usize,
    /// The blocks that failed verification, with their margins (empty when solved).
    pub failing_blocks: Vec<BlockCheck>,
    /// Clarabel solve time of the final design, s.
    pub solve_time: f64,
    /// Clarabel solves of the final design (more after a rescaled retry).
    pub solves: usize,
    /// Max spectral abscissa of the closed-loop vertex matrices (A−BF or A−KC).
    pub vertex_abscissa: Option<f64>,
    /// The state scaling the final solve used (x = D x̃; identity when off).
    pub scaling: StateScaling,
}

impl PartReport {
    fn from_controller(c: &ControllerDesign) -> Self {
        Self::from_solution(
            c.status,
            c.decay_rate,
            c.certified_decay_rate,
            c.input_bound,
            c.vertex_abscissa,
            &c.scaling,
            c.solves,
            &c.solution,
        )
    }
    fn from_observer(o: &ObserverDesign) -> Self {
        Self::from_solution(
            o.status,
            o.decay_rate,
            o.certified_decay_rate,
            o.gain_bound,
            o.vertex_abscissa,
            &o.scaling,
            o.solves,
            &o.solution,
        )
    }
    #[allow(clippy::too_many_arguments)]
    fn from_solution(
        status: LmiStatus,
        rate: f64,
        certified: Option<f64>,
        bound: Option<f64>,
        abscissa: Option<f64>,
        scaling: &StateScaling,
        solves: usize,
        sol: &LmiSolution,
    ) -> Self {
        let v = &sol.verification;
        PartReport {
            status,
            decay_rate: rate,
            certified_decay_rate: certified,
            bound,
            worst_slack: v.worst_slack,
            worst_block: v.worst_block.clone(),
            blocks: v.blocks.len(),
            failing_blocks: if status.is_feasible() {
                Vec::new()
            } else {
                v.blocks.iter().filter(|b| !b.passed).take(FAILING_BLOCKS_REPORTED).cloned().collect()
            },
            solve_time: sol.solve_time,
            solves,
            vertex_abscissa: abscissa,
            scaling: scaling.clone(),
        }
    }
}

/// At most this many failing blocks are listed per part (the worst first is in `worst_block`).
const FAILING_BLOCKS_REPORTED: usize = 12;

/// How the gains were normalised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum GainNormalisation {
    /// Controller: minimal input bound μ for ‖x(0)‖ ≤ φ; observer: minimal gain bound κ (P ⪰ I).
    MinimalBounds,
    /// Controller: feasibility with X ⪰ I; observer: minimal gain bound κ (P ⪰ I).
    ControllerFeasibility,
}

/// LMI part of the report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LmiReport {
    /// Overall status of Theorem 1 (the failing part's when not solved).
    pub status: LmiStatus,
    /// The part that failed, if any.
    pub failed_part: Option<DesignPart>,
    /// One line: what was solved, or which part failed and where.
    pub message: String,
    /// What to try when the design failed.
    pub hint: Option<String>,
    /// Controller decay rate used.
    pub controller_decay_rate: f64,
    /// Observer decay rate used.
    pub observer_decay_rate: f64,
    /// The decay-rate search, when the rate was searched.
    pub search: Option<DecaySearchReport>,
    /// The controller half.
    pub controller: PartReport,
    /// The observer half.
    pub observer: PartReport,
    /// What the gains were normalised by.
    pub gain_normalisation: GainNormalisation,
    /// φ = ‖x(0)‖ used by the input bound.
    pub initial_state_bound: f64,
}

/// Stage timings, s.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Timings {
    /// Sampling + HOSVD + accuracy report.
    pub transform: f64,
    /// Hulls of all modes (0 with the design search, whose hulls are in `design_search`).
    pub hull: f64,
    /// LMIs (bisection included; 0 with the design search, whose solves are in `design_search`).
    pub lmi: f64,
    /// Both simulations: the sum of the two runs' own times (they can run side by side, one
    /// after each certificate of the guarantee).
    pub simulate: f64,
    /// The design search ([`super::design::run_wing_design`]: hulls, ceilings, every design's
    /// solve, verification and runs), when it ran.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design_search: Option<f64>,
    /// Everything.
    pub total: f64,
}

/// The hull chosen by the controller's largest verified decay rate (state feedback, the study's
/// scaling and relaxation), with the same off-grid check as a fixed hull, and with `bounds` the
/// gridded bound along each planar mode.
pub(crate) fn auto_hull_stage(
    s: &WingStudySettings,
    tp: &tp_core::TpModel,
    qlpv: &impl tp_core::QlpvModel,
    bounds: bool,
) -> Result<(tp_core::TpModel, Vec<HullDiagnostics>, Option<crate::hull_choice::AutoHullReport>)> {
    use crate::hull_choice::{HullObjective, auto_hull};
    let mut d = tp_lmi::DecayObjective::new(4, 1);
    d.controller.relaxation = s.relaxation;
    d.controller.scaling = if s.scaling { tp_lmi::Scaling::Auto } else { tp_lmi::Scaling::Off };
    d.search = tp_lmi::DecaySearchSettings { tol: 1e-3, max_rate: 20.0, ..Default::default() };
    let auto = auto_hull(tp, &mut HullObjective::DecayRate(Box::new(d)), &tp_core::hull::HullChoiceSettings::default(), bounds)?;
    let report = auto.report();
    let acc = tp_core::accuracy(qlpv, &auto.choice.model, 200, 7)?;
    let mut hull = auto.choice.diagnostics;
    hull.iter_mut().for_each(|h| h.off_grid_error = Some(acc.max_abs_interpolated));
    Ok((auto.choice.model, hull, Some(report)))
}

/// The study's report (`report.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StudyReport {
    /// Settings used.
    pub settings: WingStudySettings,
    /// Number of vertex systems of the convex model (after the hulls; the HOSVD model's count is
    /// `transform.vertices`).
    pub vertices: usize,
    /// The TP transformation report: grid, ranks, kept and discarded singular values, accuracy.
    pub transform: TransformReport,
    /// Hull diagnostics per mode.
    pub hull: Vec<HullDiagnostics>,
    /// With [`WingStudySettings::hull_auto`]: the choice, every candidate scored and the gridded
    /// bound.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hull_choice: Option<crate::hull_choice::AutoHullReport>,
    /// LMI design.
    pub lmi: LmiReport,
    /// Metrics per scheduling mode.
    pub metrics: Vec<RunMetrics>,
    /// Where and how well the guarantee holds (with `settings.guarantee`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guarantee: Option<GuaranteeReport>,
    /// With `tpkit wing --design paper` ([`super::design::run_wing_design`]): every design tried,
    /// the frontier and which target binds; the rest of the report is then the best design's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design_search: Option<super::design::DesignSearchReport>,
    /// Stage timings.
    pub timings: Timings,
}

/// Where and how well the design's guarantee holds, for the loop scheduled on the true state at
/// the study's speed (U is a constant of the run: both are computed over the 8 vertex systems of
/// Ω's slice at that U, [`super::region::constant_slice`], which is exact there and less
/// conservative than over every U).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GuaranteeReport {
    /// The largest invariant ellipsoid inside Ω ([`tp_lmi::invariant`]): found or not.
    pub certificate: LmiStatus,
    /// The largest β for which β·x(0) (observer from the study's [`ObserverStart`], scaled
    /// with it) is certified to converge without p
    /// leaving Ω (0 without a certificate).
    pub certified_scale: f64,
    /// Whether the study's own x(0) is certified (β ≥ 1).
    pub initial_state_certified: bool,
    /// The L2 gain bound γ of the observer-based loop from a disturbance at the input to
    /// z = (x, u) ([`tp_lmi::hinf_observer_loop`]); `None` when not solved.
    pub l2_gain: Option<f64>,
    /// Its LMI status.
    pub l2_gain_status: LmiStatus,
    /// Time of both, s (they are solved side by side: until both are done).
    pub seconds: f64,
    /// Time of the invariant ellipsoid alone, s (0 in reports written before it was recorded).
    #[serde(default)]
    pub ellipsoid_seconds: f64,
    /// Time of the L2 gain alone, s (0 in reports written before it was recorded).
    #[serde(default)]
    pub l2_gain_seconds: f64,
}

/// Everything the figures need besides the report.
pub struct StudyArtifacts {
    /// The convex TP model.
    pub model: TpModel,
    /// Responses per scheduling mode (same order as `metrics`; empty without a design).
    pub responses: Vec<Response>,
    /// The LMI design (its status says whether it is usable).
    pub design: OutputFeedbackDesign,
}

/// Progress callback: (stage, message).
pub type Progress<'a> = &'a mut dyn FnMut(&str, &str);

/// The output matrix of the study: the measured outputs are h and α.
pub(crate) fn output_matrix() -> Mat<f64> {
    let c = AeroelasticWing::c_matrix();
    Mat::from_fn(c.len(), c[0].len(), |i, j| c[i][j])
}

/// Runs the study. A design that cannot be solved or verified is an outcome: the report then has
/// `lmi.status` not feasible, the failing part and blocks, a hint, and no simulation metrics.
///
/// # Errors
/// Invalid settings, transformation/hull errors, LMI set-up errors and simulation set-up errors.
pub fn run_wing_study(s: &WingStudySettings, progress: Progress<'_>) -> Result<(StudyReport, StudyArtifacts)> {
    let t_all = Instant::now();
    let (wing, qlpv, tp, transform, t_transform) = transform_stage(s, progress)?;

    let t = Instant::now();
    let (cvx, hull, hull_choice) = if s.hull_auto {
        progress("hull", "choosing the hull of every mode by the largest verified controller decay rate");
        auto_hull_stage(s, &tp, &qlpv, true)?
    } else {
        progress("hull", &format!("{} hull of every mode", s.hull));
        let (cvx, hull, _) = convex_hull_checked(&tp, &[HullSettings::of(s.hull.clone())], &qlpv, 200, 7)?;
        (cvx, hull, None)
    };
    let t_hull = t.elapsed().as_secs_f64();

    progress("lmi", "Theorem 1: controller and observer LMIs");
    let t = Instant::now();
    let (lmi, design) = lmi_stage(s, &cvx)?;
    let t_lmi = t.elapsed().as_secs_f64();

    // The closed loop and the guarantee depend on the design only: side by side
    // ([`guarantee_beside`]).
    let feasible = design.status.is_feasible();
    if feasible {
        progress("simulate", &format!("closed loop at U = {} m/s, both scheduling modes", s.speed));
    } else {
        progress("simulate", &format!("skipped: {}", design.message));
    }
    if s.guarantee && feasible {
        progress("guarantee", "invariant ellipsoid inside Ω and the loop's L2 gain (beside the closed loop)");
    }
    let RunsAndGuarantee { guarantee, metrics, responses, simulate_seconds: t_sim } = runs_and_guarantee(s, &wing, &qlpv, &cvx, &design)?;
    let report = StudyReport {
        guarantee,
        settings: s.clone(),
        vertices: cvx.vertex_count(),
        transform,
        hull,
        hull_choice,
        lmi,
        metrics,
        design_search: None,
        timings: Timings {
            transform: t_transform,
            hull: t_hull,
            lmi: t_lmi,
            simulate: t_sim,
            design_search: None,
            total: t_all.elapsed().as_secs_f64(),
        },
    };
    Ok((report, StudyArtifacts { model: cvx, responses, design }))
}

/// The study's settings checked, its wing and qLPV model, and the TP model transformation of its
/// grid (with the model's dependency mask unless `no_mask`), with the transformation's time, s.
#[allow(clippy::type_complexity)]
pub(crate) fn transform_stage(
    s: &WingStudySettings,
    progress: Progress<'_>,
) -> Result<(AeroelasticWing, tp_sim::WingQlpv, TpModel, TransformReport, f64)> {
    if !(s.observer_factor.is_finite() && s.observer_factor > 0.0) {
        return Err(Error::Settings(format!("observer_factor must be positive, got {}", s.observer_factor)));
    }
    let wing = AeroelasticWing { params: s.params, plant_sign: s.plant_sign };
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
    Ok((wing, qlpv, tp, transform, t.elapsed().as_secs_f64()))
}

/// What to try when Theorem 1 failed.
fn hint(design: &OutputFeedbackDesign) -> Option<String> {
    let part = design.failed_part?;
    Some(match design.status {
        LmiStatus::Infeasible | LmiStatus::InfeasibleInaccurate => format!(
            "the {part} LMIs have no solution at this rate: lower the rate (--decay), or try another hull (--hull snnn / cno / mvs)"
        ),
        _ => format!(
            "the {part} design could not be verified: try a lower rate (--decay), another hull, or the feasibility objective (--feasibility-gains); the state scaling used is in the report"
        ),
    })
}

/// Theorem 1 on the convex model's vertices: the decay rate searched or fixed, the design at it.
pub(crate) fn lmi_stage(s: &WingStudySettings, cvx: &TpModel) -> Result<(LmiReport, OutputFeedbackDesign)> {
    let sys = PolytopicSystem::from_tp(cvx, 4, 1, Some(&output_matrix()))?;
    let phi = s.initial_state.iter().map(|v| v * v).sum::<f64>().sqrt();
    let min_input = s.controller_objective == ControllerObjective::MinInputBound;
    let scaling = if s.scaling { Scaling::Auto } else { Scaling::Off };
    let cs = ControllerSettings {
        objective: s.controller_objective,
        initial_state_bound: min_input.then_some(phi),
        scaling: scaling.clone(),
        relaxation: s.relaxation,
        pole_region: s.pole_region,
        ..Default::default()
    };
    let os = ObserverSettings { scaling, relaxation: s.relaxation, ..Default::default() };
    let (design, search) = match s.decay {
        DecayChoice::Fixed(a) => {
            let d = output_feedback(
                &sys,
                &ControllerSettings { decay_rate: a, ..cs },
                &ObserverSettings { decay_rate: s.observer_factor * a, ..os },
            )?;
            (d, None)
        }
        DecayChoice::Largest { tol, max } => {
            let target = DecayTarget::OutputFeedback { controller: cs, observer: os, observer_factor: s.observer_factor };
            let found = max_decay_rate(&sys, &target, &DecaySearchSettings { tol, max_rate: max, ..Default::default() })?;
            let d = found.output_feedback().ok_or_else(|| Error::Settings("the search returned no design".into()))?;
            (d, Some(found.report))
        }
    };
    Ok((lmi_report(s, &design, search), design))
}

/// The report of a Theorem 1 design (`search`: the decay-rate search that found its rate).
pub(crate) fn lmi_report(s: &WingStudySettings, design: &OutputFeedbackDesign, search: Option<DecaySearchReport>) -> LmiReport {
    let phi = s.initial_state.iter().map(|v| v * v).sum::<f64>().sqrt();
    let min_input = s.controller_objective == ControllerObjective::MinInputBound;
    let (c, o) = (&design.controller, &design.observer);
    LmiReport {
        status: design.status,
        failed_part: design.failed_part,
        message: design.message.clone(),
        hint: hint(design),
        controller_decay_rate: c.decay_rate,
        observer_decay_rate: o.decay_rate,
        search,
        controller: PartReport::from_controller(c),
        observer: PartReport::from_observer(o),
        gain_normalisation: if min_input { GainNormalisation::MinimalBounds } else { GainNormalisation::ControllerFeasibility },
        initial_state_bound: phi,
    }
}

/// The study's closed-loop runs and its guarantee ([`runs_and_guarantee`]).
pub(crate) struct RunsAndGuarantee {
    /// The guarantee, when the settings ask for it and the design was solved.
    pub guarantee: Option<GuaranteeReport>,
    /// One per scheduling mode, in the order of [`SCHEDULINGS`]; none for a design not solved.
    pub metrics: Vec<RunMetrics>,
    /// The runs' responses, in the order of `metrics`.
    pub responses: Vec<Response>,
    /// The sum of the runs' own times, s.
    pub simulate_seconds: f64,
}

/// One closed-loop run per scheduling mode, each timed on its own, and (when `s.guarantee`) the
/// guarantee's two certificates with one run after each ([`guarantee_beside`]). A design that was
/// not solved has neither runs nor a guarantee.
pub(crate) fn runs_and_guarantee(
    s: &WingStudySettings,
    wing: &AeroelasticWing,
    qlpv: &tp_sim::WingQlpv,
    cvx: &TpModel,
    design: &OutputFeedbackDesign,
) -> Result<RunsAndGuarantee> {
    let feasible = design.status.is_feasible();
    let run = |mode: Scheduling| -> Result<Option<(RunMetrics, Response, f64)>> {
        let t = Instant::now();
        if !feasible {
            return Ok(None);
        }
        let (metrics, response) = simulate_run(s, wing, qlpv, cvx, design, mode)?;
        Ok(Some((metrics, response, t.elapsed().as_secs_f64())))
    };
    let (guarantee, first, second) = if s.guarantee && feasible {
        let (g, first, second) = guarantee_beside(s, wing, cvx, design, || run(SCHEDULINGS[0]), || run(SCHEDULINGS[1]));
        (g.map(Some), first, second)
    } else {
        (Ok(None), run(SCHEDULINGS[0]), run(SCHEDULINGS[1]))
    };
    let mut out = RunsAndGuarantee { guarantee: None, metrics: Vec::new(), responses: Vec::new(), simulate_seconds: 0.0 };
    for (m, r, seconds) in [first?, second?].into_iter().flatten() {
        out.metrics.push(m);
        out.responses.push(r);
        out.simulate_seconds += seconds;
    }
    out.guarantee = guarantee?;
    Ok(out)
}

/// The certified multiple of the initial state and the loop's L2 gain, with `after_ellipsoid`
/// and `after_l2` run on the threads of the two certificates once each is done. The two are
/// independent problems of about the same length on the wing (the report's `ellipsoid_seconds`
/// and `l2_gain_seconds`), solved side by side from the start; the study puts one closed-loop run
/// after each. Both `after`s run whatever the guarantee's outcome; the report's `seconds` are the
/// certificates' own (until both are done).
pub(crate) fn guarantee_beside<R1: Send, R2: Send>(
    s: &WingStudySettings,
    wing: &AeroelasticWing,
    cvx: &TpModel,
    design: &OutputFeedbackDesign,
    after_ellipsoid: impl FnOnce() -> R1 + Send,
    after_l2: impl FnOnce() -> R2 + Send,
) -> (Result<GuaranteeReport>, R1, R2) {
    let t = Instant::now();
    let Some(gains) = design.gains() else {
        return (Err(Error::Settings("a solved design without gains".into())), after_ellipsoid(), after_l2());
    };
    let plant = WingPlant { wing: wing.clone(), speed: s.speed };
    let spec = plant.loop_spec(cvx, &gains);
    let l2_gain = || -> Result<_> {
        // The loop as simulated: U fixed at the study's speed (8 vertex systems of the 24).
        let (slice, slice_gains) = super::region::constant_slice(&spec)?;
        let sys = PolytopicSystem::from_tp(&slice, 4, 1, Some(&output_matrix()))?;
        let ch = tp_lmi::PerformanceChannels::input_disturbance(&sys);
        Ok(tp_lmi::hinf_observer_loop(&sys, &ch, &slice_gains, &tp_lmi::PerformanceSettings::default())?)
    };
    let since = |t0: Instant| (t0.elapsed().as_secs_f64(), t.elapsed().as_secs_f64());
    let ((multiple, (multiple_seconds, multiple_done), later_e), (l2, (l2_seconds, l2_done), later_l2)) = rayon::join(
        || {
            let t0 = Instant::now();
            let m = certified_multiple(s, &spec);
            (m, since(t0), after_ellipsoid())
        },
        || {
            let t0 = Instant::now();
            let l2 = l2_gain();
            (l2, since(t0), after_l2())
        },
    );
    let report = (|| {
        let ((certificate, certified_scale), l2) = (multiple?, l2?);
        Ok(GuaranteeReport {
            certificate,
            certified_scale,
            initial_state_certified: certificate.is_feasible() && certified_scale >= 1.0,
            l2_gain: l2.status.is_feasible().then_some(l2.bound),
            l2_gain_status: l2.status,
            seconds: multiple_done.max(l2_done),
            ellipsoid_seconds: multiple_seconds,
            l2_gain_seconds: l2_seconds,
        })
    })();
    (report, later_e, later_l2)
}

/// The largest β for which β·x(0), with the observer from the study's start scaled with it, is
/// inside an invariant ellipsoid of the loop inside Ω ([`super::region::certified_scale`]).
pub(crate) fn certified_multiple(s: &WingStudySettings, spec: &tp_sim::LoopSpec<'_>) -> Result<(LmiStatus, f64)> {
    let c_rows: Vec<Vec<f64>> = AeroelasticWing::c_matrix().iter().map(|r| r.to_vec()).collect();
    let estimate = s.observer_start.estimate(&c_rows, &s.initial_state)?;
    super::region::certified_scale(spec, &s.initial_state, estimate.as_deref(), &tp_lmi::InvariantSettings::default())
}

/// The study's scheduling modes, in the order of its metrics and responses.
pub(crate) const SCHEDULINGS: [Scheduling; 2] = [Scheduling::TrueState, Scheduling::Estimated];

/// Both closed-loop runs (true-state and estimated scheduling) with their metrics, one after the
/// other.
pub(crate) fn simulate_stage(
    s: &WingStudySettings,
    wing: &AeroelasticWing,
    qlpv: &tp_sim::WingQlpv,
    cvx: &TpModel,
    design: &OutputFeedbackDesign,
) -> Result<(Vec<RunMetrics>, Vec<Response>)> {
    let runs = SCHEDULINGS.iter().map(|&mode| simulate_run(s, wing, qlpv, cvx, design, mode)).collect::<Result<Vec<_>>>()?;
    Ok(runs.into_iter().unzip())
}

/// One closed-loop run of the study, scheduled by `scheduling`, with its metrics. It builds a
/// controller of its own (a run's blend state is its own anyway), so runs can go on different
/// threads.
pub(crate) fn simulate_run(
    s: &WingStudySettings,
    wing: &AeroelasticWing,
    qlpv: &tp_sim::WingQlpv,
    cvx: &TpModel,
    design: &OutputFeedbackDesign,
    scheduling: Scheduling,
) -> Result<(RunMetrics, Response)> {
    let plant = WingPlant { wing: wing.clone(), speed: s.speed };
    let (Some(f), Some(k)) = (&design.controller.gains, &design.observer.gains) else {
        return Err(Error::Settings("a solved design without gains".into()));
    };
    let c_rows: Vec<Vec<f64>> = AeroelasticWing::c_matrix().iter().map(|r| r.to_vec()).collect();
    let mut ctrl = ObserverController::<4, 1, 2>::new(cvx, Some(&c_rows), f, k)?;
    if s.exact_weights {
        ctrl = ctrl.with_weights(Box::new(tp_sim::ExactScheduler::new(cvx, qlpv)?))?;
    }
    let ms = MetricSettings { settling_band: s.settling_band };
    let ss = SimSettings {
        dt: s.dt,
        t_final: s.t_final,
        scheduling,
        initial_estimate: s.observer_start.estimate(&c_rows, &s.initial_state)?,
        weight_update: s.weight_update,
        ..Default::default()
    };
    let r = simulate(&plant, &mut ctrl, &s.initial_state, &ss)?;
    // A run that did not complete has no metrics (not zeros).
    let (pitch, plunge) = if r.success() {
        (Some(signal_metrics(&r.time, &r.state(1), &ms)?), Some(signal_metrics(&r.time, &r.state(0), &ms)?))
    } else {
        (None, None)
    };
    let peak_control = r.input(0).iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let max_rates = [r.state(2).iter().fold(0.0f64, |m, v| m.max(v.abs())), r.state(3).iter().fold(0.0f64, |m, v| m.max(v.abs()))];
    let metrics = RunMetrics {
        scheduling,
        status: r.status.clone(),
        pitch,
        plunge,
        peak_control,
        time_outside_domain: r.time_outside_domain,
        max_rates,
    };
    Ok((metrics, r))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_observer_start_from_the_output_is_the_least_norm_state() {
        let wing_c: Vec<Vec<f64>> = AeroelasticWing::c_matrix().iter().map(|r| r.to_vec()).collect();
        let x0 = [0.01, 0.1, 0.3, -0.2];
        assert_eq!(ObserverStart::Zero.estimate(&wing_c, &x0).unwrap(), None);
        assert_eq!(ObserverStart::FromOutput.estimate(&wing_c, &x0).unwrap(), Some(vec![0.01, 0.1, 0.0, 0.0]));
        // A general C: C x̂ = C x and x̂ ⊥ null(C) (here spanned by n = (1, −1, 1)).
        let c = vec![vec![1.0, 1.0, 0.0], vec![0.0, 1.0, 1.0]];
        let x = [0.3, -0.7, 2.0];
        let xh = ObserverStart::FromOutput.estimate(&c, &x).unwrap().unwrap();
        for row in &c {
            let (a, b): (f64, f64) = (row.iter().zip(&xh).map(|(u, v)| u * v).sum(), row.iter().zip(&x).map(|(u, v)| u * v).sum());
            assert!((a - b).abs() < 1e-14, "{a} {b}");
        }
        assert!((xh[0] - xh[1] + xh[2]).abs() < 1e-14, "{xh:?}");
        // Dependent rows and wrong sizes are errors, not NaNs.
        assert!(ObserverStart::FromOutput.estimate(&[vec![1.0, 0.0], vec![2.0, 0.0]], &[1.0, 1.0]).is_err());
        assert!(ObserverStart::FromOutput.estimate(&[vec![1.0, 0.0]], &[1.0, 1.0, 0.0]).is_err());
    }
}
