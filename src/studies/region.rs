//! Certified against observed stability over a 2-D slice of initial states (the wing's
//! h(0) × α(0), say): on a grid of the slice, which initial states the design *provably* brings to
//! 0 — those inside the largest invariant ellipsoid of the loop that stays in Ω
//! ([`tp_lmi::invariant`]) — and which the simulated loop of the user's own plant *does* bring
//! to 0 (a batch of runs, [`tp_sim::LoopPlant::simulate_batch`]).
//!
//! The certificate covers the TP model under true-state scheduling, on the slice of Ω that the
//! loop's constant parameters fix ([`constant_slice`]: the wing's U); the simulation is the
//! nonlinear plant. A certified initial state that the simulation does not bring to 0 would mean
//! that the TP model misses the plant (approximation error, friction smoothing) — the map counts
//! them as `certified_not_converged`, which is the first number to look at.

use crate::error::{Error, Result};
use serde::Serialize;
use tp_core::{Gains, TpModel};
use tp_lmi::{InvariantSettings, LmiStatus, PolytopicSystem, StateFace, invariant_ellipsoid};
use tp_sim::{BatchRun, LoopPlant, LoopSettings, LoopSpec, ParamSource, Schedule, SimStatus};

/// One axis of the slice: a state and the values it takes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SliceAxis {
    /// The state index.
    pub state: usize,
    /// (lowest, highest) initial value.
    pub range: (f64, f64),
    /// Grid points along it (≥ 2).
    pub points: usize,
}

impl SliceAxis {
    /// The grid values, equidistant from `range.0` to `range.1`.
    pub fn values(&self) -> Vec<f64> {
        let (lo, hi) = self.range;
        (0..self.points).map(|i| lo + (hi - lo) * i as f64 / (self.points - 1) as f64).collect()
    }
}

/// Settings of [`stability_region`].
#[derive(Clone, Debug, PartialEq)]
pub struct RegionSettings {
    /// The two axes of the slice.
    pub axes: [SliceAxis; 2],
    /// The initial state off the slice's two states (its values at the slice's states are
    /// replaced); `None` = 0.
    pub base: Option<Vec<f64>>,
    /// A completed run has converged when ‖x(t_final)‖∞ ≤ `convergence`·‖x(0)‖∞. Default 0.02
    /// (the settling band of the response metrics).
    pub convergence: f64,
    /// The certificate's settings (its decay rate).
    pub invariant: InvariantSettings,
}

/// What the simulation showed from one initial state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Observed {
    /// Completed, and the state came within the convergence band of 0.
    Converged,
    /// Completed without converging (slow, or a limit cycle).
    NotConverged,
    /// Stopped because p left Ω (only with `stop_outside_domain`).
    LeftDomain,
    /// Diverged.
    Diverged,
}

tp_core::option_names!(Observed, "observed outcome", {
    "converged" => Converged,
    "not_converged" => NotConverged,
    "left_domain" => LeftDomain,
    "diverged" => Diverged,
});

/// Point counts of a map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct RegionCounts {
    /// Grid points.
    pub points: usize,
    /// Inside the certified ellipsoid.
    pub certified: usize,
    /// Observed to converge.
    pub converged: usize,
    /// Certified but not observed to converge (should be 0; see the module documentation).
    pub certified_not_converged: usize,
}

/// The map: per grid point (axis-0 index i, axis-1 index j at i·n₁ + j) the observed outcome
/// and the certificate's level zᵀX⁻¹z (≤ 1 = certified).
#[derive(Clone, Debug, Serialize)]
pub struct RegionMap {
    /// The axes.
    pub axes: [SliceAxis; 2],
    /// The axes' values.
    pub values: [Vec<f64>; 2],
    /// The observed outcome per point.
    pub observed: Vec<Observed>,
    /// Time p spent outside Ω per point, s.
    pub time_outside_domain: Vec<f64>,
    /// zᵀX⁻¹z per point (`None` without a certificate).
    pub level: Vec<Option<f64>>,
    /// The certificate's status.
    pub certificate: LmiStatus,
    /// Its matrix X (2n × 2n over z = (x, x − x̂); meaningful when `certificate` is feasible).
    #[serde(skip)]
    pub certificate_matrix: faer::Mat<f64>,
    /// The largest t with X ⪰ t R for the reference shape R of [`tp_lmi::invariant`].
    pub reference_scale: f64,
    /// The largest β for which β times each corner of the slice is certified (0 without a
    /// certificate): the certified share of the slice's half-widths.
    pub corner_scale: f64,
    /// The certified set's boundary on the slice, (axis-0, axis-1) points around the origin, when
    /// the level is a quadratic form of the slice's values (base state 0, observer from 0);
    /// empty otherwise or without a certificate.
    pub certified_boundary: Vec<(f64, f64)>,
    /// The counts.
    pub counts: RegionCounts,
}

impl RegionMap {
    /// Whether point k is certified.
    pub fn certified(&self, k: usize) -> bool {
        self.level[k].is_some_and(|l| l <= 1.0)
    }
}

/// The faces |x_i| ≤ b of Ω for the parameters the schedule takes from states (true state only:
/// the certificate does not cover scheduling on the estimate).
///
/// # Errors
/// [`Error::Settings`] for a schedule that is not on the true state, or an interval of a
/// state-parameter that does not contain 0 inside.
pub fn state_faces(spec: &LoopSpec<'_>, n: usize) -> Result<Vec<StateFace>> {
    let Schedule::TrueState(sources) = &spec.schedule else {
        return Err(Error::Settings(
            "the certified region covers scheduling on the true state (p = p(x)); this loop schedules on the estimate or a custom rule"
                .into(),
        ));
    };
    let grid = spec.model.grid();
    let intervals: Vec<(usize, (f64, f64))> = sources
        .iter()
        .enumerate()
        .filter_map(|(k, s)| match s {
            ParamSource::State(i) => {
                let pts = grid.axis(k).points();
                Some((*i, (pts[0], pts[pts.len() - 1])))
            }
            ParamSource::Constant(_) => None,
        })
        .collect();
    Ok(StateFace::from_box(n, &intervals)?)
}

/// The loop's TP model and gains on the slice of Ω its constant parameters fix
/// ([`ParamSource::Constant`], like the wing's speed U): [`TpModel::frozen`] per constant, the
/// gains combined alike ([`TpModel::freeze_vertex_data`]). The certificate and the L2 gain over
/// these vertices cover the loop exactly as it is simulated, with fewer vertex pairs (36 instead
/// of 300 for the wing at one U) and less conservatism than over the whole of Ω.
///
/// # Errors
/// A constant outside its parameter's interval, and shapes that do not fit the model.
pub fn constant_slice(spec: &LoopSpec<'_>) -> Result<(TpModel, Gains)> {
    let mut model = spec.model.clone();
    let (mut f, mut k) = (spec.gains.controller().to_vec(), spec.gains.observer().to_vec());
    let constants: Vec<(usize, f64)> = match &spec.schedule {
        Schedule::TrueState(s) | Schedule::Estimated(s) => {
            s.iter().enumerate().filter_map(|(n, src)| if let ParamSource::Constant(v) = src { Some((n, *v)) } else { None }).collect()
        }
        Schedule::Custom { .. } => Vec::new(),
    };
    for (n, v) in constants {
        let (frozen, w) = model.frozen(n, v)?;
        f = model.freeze_vertex_data(n, &w, &f)?;
        k = model.freeze_vertex_data(n, &w, &k)?;
        model = frozen;
    }
    Ok((model, Gains::new(f, k)?))
}

fn check(s: &RegionSettings, n: usize, loop_settings: &LoopSettings) -> Result<()> {
    for (k, a) in s.axes.iter().enumerate() {
        if a.state >= n || a.points < 2 || !(a.range.0.is_finite() && a.range.1.is_finite() && a.range.0 < a.range.1) {
            return Err(Error::Settings(format!(
                "slice axis {k}: state {} of {n}, range {:?}, {} points (need a state < n, lo < hi, ≥ 2 points)",
                a.state, a.range, a.points
            )));
        }
    }
    if s.axes[0].state == s.axes[1].state {
        return Err(Error::Settings(format!("both slice axes are state {}", s.axes[0].state)));
    }
    if let Some(b) = &s.base
        && (b.len() != n || b.iter().any(|v| !v.is_finite()))
    {
        return Err(Error::Settings(format!("the base state must have {n} finite entries, got {b:?}")));
    }
    if !(s.convergence.is_finite() && s.convergence > 0.0) {
        return Err(Error::Settings(format!("convergence must be a positive fraction, got {}", s.convergence)));
    }
    let points = (s.axes[0].points as f64) * (s.axes[1].points as f64);
    if points > MAX_POINTS {
        return Err(Error::Settings(format!("{points} grid points in the slice (limit {MAX_POINTS}): use fewer points")));
    }
    if let Some(e) = &loop_settings.initial_estimate
        && e.len() != n
    {
        return Err(Error::Settings(format!("the initial estimate must have {n} entries, got {}", e.len())));
    }
    Ok(())
}

/// Points of the certified boundary curve.
const BOUNDARY_POINTS: usize = 181;

/// {s : level(s) = 1} on the slice for a homogeneous level: along each angle θ the radius
/// 1/√level(u_θ) of the unit vector u_θ in the slice's half-widths.
fn boundary(e: &tp_lmi::InvariantEllipsoid, s: &RegionSettings, n: usize) -> Vec<(f64, f64)> {
    let w = s.axes.each_ref().map(|a| a.range.0.abs().max(a.range.1.abs()));
    let zero = vec![0.0; n];
    (0..BOUNDARY_POINTS)
        .filter_map(|k| {
            let th = std::f64::consts::TAU * k as f64 / (BOUNDARY_POINTS - 1) as f64;
            let (a, b) = (w[0] * th.cos(), w[1] * th.sin());
            let mut x = zero.clone();
            x[s.axes[0].state] = a;
            x[s.axes[1].state] = b;
            let l = e.level(&x, &zero)?;
            (l > 0.0).then(|| (a / l.sqrt(), b / l.sqrt()))
        })
        .collect()
}

/// Grid points of a slice above which a map is refused (each is a simulation).
const MAX_POINTS: f64 = 1e6;

fn classify(run: &BatchRun, x0: &[f64], convergence: f64) -> Observed {
    let inf = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    match run.status {
        SimStatus::Completed if inf(&run.final_state) <= convergence * inf(x0).max(f64::MIN_POSITIVE) => Observed::Converged,
        SimStatus::Completed => Observed::NotConverged,
        SimStatus::LeftDomain { .. } => Observed::LeftDomain,
        SimStatus::Diverged { .. } => Observed::Diverged,
    }
}

/// The certified and the observed region of `spec`'s design over the slice of `settings`, the
/// runs of `plant` simulated with `loop_settings` (their `initial_estimate` is also the
/// certificate's x̂(0)).
///
/// # Errors
/// Invalid settings, a schedule the certificate does not cover, and the set-up errors of the
/// LMIs and the simulation. An infeasible certificate is a status (`certificate`), not an error.
pub fn stability_region(
    plant: LoopPlant<'_>,
    spec: &LoopSpec<'_>,
    loop_settings: &LoopSettings,
    settings: &RegionSettings,
) -> Result<RegionMap> {
    let (n, m, q) = spec.gains.sizes();
    check(settings, n, loop_settings)?;
    let faces = state_faces(spec, n)?;
    let (model, gains) = constant_slice(spec)?;
    let sys = PolytopicSystem::from_tp(&model, n, m, Some(&spec.c))?;
    debug_assert_eq!(sys.noutputs(), q);
    let values = [settings.axes[0].values(), settings.axes[1].values()];
    let base = settings.base.clone().unwrap_or_else(|| vec![0.0; n]);
    let x_hat = loop_settings.initial_estimate.clone().unwrap_or_else(|| vec![0.0; n]);
    let state_at = |a: f64, b: f64| {
        let mut x = base.clone();
        x[settings.axes[0].state] = a;
        x[settings.axes[1].state] = b;
        x
    };
    let x0s: Vec<Vec<f64>> = values[0].iter().flat_map(|&a| values[1].iter().map(move |&b| (a, b))).map(|(a, b)| state_at(a, b)).collect();
    // Enlarge E towards the slice's four corners (as z = (x, x − x̂)).
    let (r0, r1) = (settings.axes[0].range, settings.axes[1].range);
    let directions: Vec<Vec<f64>> = [(r0.0, r1.0), (r0.0, r1.1), (r0.1, r1.0), (r0.1, r1.1)]
        .iter()
        .map(|&(a, b)| {
            let x = state_at(a, b);
            x.iter().copied().chain(x.iter().zip(&x_hat).map(|(x, h)| x - h)).collect::<Vec<f64>>()
        })
        .filter(|z| z.iter().any(|v| *v != 0.0))
        .collect();
    let ellipsoid = invariant_ellipsoid(&sys, &gains, &faces, &directions, &settings.invariant)?;
    let level: Vec<Option<f64>> = x0s.iter().map(|x| ellipsoid.level(x, &x_hat)).collect();
    let runs = plant.simulate_batch(spec, &x0s, loop_settings, false)?;
    let observed: Vec<Observed> = runs.iter().zip(&x0s).map(|(r, x0)| classify(r, x0, settings.convergence)).collect();
    let certified = |k: usize| level[k].is_some_and(|l| l <= 1.0);
    let counts = RegionCounts {
        points: x0s.len(),
        certified: (0..x0s.len()).filter(|&k| certified(k)).count(),
        converged: observed.iter().filter(|o| **o == Observed::Converged).count(),
        certified_not_converged: (0..x0s.len()).filter(|&k| certified(k) && observed[k] != Observed::Converged).count(),
    };
    let homogeneous = base.iter().chain(&x_hat).all(|v| *v == 0.0);
    let certified_boundary = if homogeneous { boundary(&ellipsoid, settings, n) } else { Vec::new() };
    Ok(RegionMap {
        certified_boundary,
        axes: settings.axes.clone(),
        values,
        observed,
        time_outside_domain: runs.iter().map(|r| r.time_outside_domain).collect(),
        level,
        certificate: ellipsoid.status,
        certificate_matrix: ellipsoid.x.clone(),
        reference_scale: ellipsoid.reference_scale,
        corner_scale: ellipsoid.scale,
        counts,
    })
}

/// The largest β for which β·x0 (with the observer started at β·x̂0, so z = β·(x0, x0 − x̂0)) is
/// certified, and the certificate's status; β = 0 without one.
///
/// # Errors
/// As [`stability_region`].
pub fn certified_scale(
    spec: &LoopSpec<'_>,
    x0: &[f64],
    x0_estimate: Option<&[f64]>,
    settings: &InvariantSettings,
) -> Result<(LmiStatus, f64)> {
    let (n, m, _) = spec.gains.sizes();
    if x0.len() != n || x0_estimate.is_some_and(|e| e.len() != n) {
        return Err(Error::Settings(format!("x0 and its estimate must have {n} entries")));
    }
    let faces = state_faces(spec, n)?;
    let (model, gains) = constant_slice(spec)?;
    let sys = PolytopicSystem::from_tp(&model, n, m, Some(&spec.c))?;
    let z: Vec<f64> = x0.iter().copied().chain((0..n).map(|i| x0[i] - x0_estimate.map_or(0.0, |e| e[i]))).collect();
    let e = invariant_ellipsoid(&sys, &gains, &faces, &[z], settings)?;
    Ok((e.status, e.scale))
}

/// The wing study's region map: its design, plant (parameters, sign model, speed) and loop (dt,
/// horizon, true-state scheduling, observer from 0) over the slice of `region`, and the certified
/// scale of the study's initial state.
///
/// # Errors
/// As [`stability_region`]; a design without gains is [`Error::Infeasible`].
pub fn wing_region(
    art: &super::wing::StudyArtifacts,
    s: &super::wing::WingStudySettings,
    region: &RegionSettings,
) -> Result<(RegionMap, (LmiStatus, f64))> {
    let gains = art.design.gains().ok_or_else(|| Error::Infeasible(format!("the design has no gains: {}", art.design.message)))?;
    let plant = tp_sim::WingPlant { wing: tp_sim::AeroelasticWing { params: s.params, plant_sign: s.plant_sign }, speed: s.speed };
    let spec = plant.loop_spec(&art.model, &gains);
    let ls = LoopSettings { dt: s.dt, t_final: s.t_final, record_every: 100, ..Default::default() };
    let map = stability_region(LoopPlant::PointWise(&plant), &spec, &ls, region)?;
    let scale = certified_scale(&spec, &s.initial_state, None, &region.invariant)?;
    Ok((map, scale))
}
