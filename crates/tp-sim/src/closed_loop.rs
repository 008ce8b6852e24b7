//! The observer-based TP output-feedback loop of the paper's §5.3 (eqs. 25–26):
//!
//! ```text
//! plant      ẋ = f(x, u),                y = C x
//! observer   x̂' = A(p) x̂ + B(p) u + K(p)(y − C x̂)
//! control    u = −F(p) x̂
//! ```
//! with A(p), B(p), F(p), K(p) blended from the vertex matrices by the TP weights at p, p taken
//! from the true state or from the estimate ([`Scheduling`]). Integrated by RK4 with a fixed step.

use crate::cell_blend::CellBlend;
use crate::control::{ModeBlend, Scheduling, TpScheduler, VertexWeights};
use crate::error::{SimError, shape};
use crate::horizon::Horizon;
use crate::observer_loop::{Integrator, LoopSettings, LoopSpec, ParamSource, Schedule, WeightUpdate};
use crate::response::{Response, SimStatus};
use crate::rk4::rk4_step;
use nalgebra::{SMatrix, SMatrixView, SVector};
use serde::{Deserialize, Serialize};
use std::ops::{Add, Mul};
use tp_core::TpModel;

/// Steps between two checks of [`tp_core::interrupt::requested`] (about a millisecond of work).
const INTERRUPT_EVERY: usize = 4096;

/// A nonlinear plant ẋ = f(t, x, u), y = h(x), with the scheduling parameters p(x).
pub trait Plant<const N: usize, const M: usize, const Q: usize> {
    /// ẋ.
    fn rhs(&self, t: f64, x: &SVector<f64, N>, u: &SVector<f64, M>) -> SVector<f64, N>;
    /// The measured output y.
    fn output(&self, x: &SVector<f64, N>) -> SVector<f64, Q>;
    /// Writes the scheduling parameters p for state x.
    fn scheduling(&self, x: &SVector<f64, N>, p: &mut [f64]);
}

/// Vertex matrices of the polytopic plant model, controller and observer, with the TP weights
/// (interpolated by default, or any [`VertexWeights`], e.g. the exact weights of eq. 10).
pub struct ObserverController<'a, const N: usize, const M: usize, const Q: usize> {
    scheduler: Weights<'a>,
    a: Vec<SMatrix<f64, N, N>>,
    b: Vec<SMatrix<f64, N, M>>,
    c: Vec<SMatrix<f64, Q, N>>,
    f: Vec<SMatrix<f64, M, N>>,
    k: Vec<SMatrix<f64, N, Q>>,
    /// The common C when every vertex has the same one (no blending needed).
    c_common: Option<SMatrix<f64, Q, N>>,
}

/// The weights of an [`ObserverController`]: the TP model's interpolated ones (blended cell by
/// cell, [`CellBlend`]) or another source (blended mode by mode, [`ModeBlend`]).
enum Weights<'a> {
    Interpolated(TpScheduler),
    Other(Box<dyn VertexWeights + 'a>),
}

impl Weights<'_> {
    fn source(&mut self) -> &mut dyn VertexWeights {
        match self {
            Weights::Interpolated(s) => s,
            Weights::Other(s) => s.as_mut(),
        }
    }
}

fn mat_from_rows<const R: usize, const C: usize>(what: &str, rows: &[Vec<f64>]) -> Result<SMatrix<f64, R, C>, SimError> {
    if rows.len() != R || rows.iter().any(|r| r.len() != C) {
        return Err(shape(what, format!("{R} × {C}"), format!("{} × {}", rows.len(), rows.first().map_or(0, Vec::len))));
    }
    Ok(SMatrix::from_fn(|i, j| rows[i][j]))
}

impl<'a, const N: usize, const M: usize, const Q: usize> ObserverController<'a, N, M, Q> {
    /// From a TP model whose S(p) is [A B] (with `c` the constant output matrix) or [A B; C D],
    /// and the vertex gains F_r (M × N) and K_r (N × Q) in the model's vertex order.
    ///
    /// # Errors
    /// [`SimError::Shape`] when the model or the gains do not have the sizes N, M, Q.
    pub fn new(tp: &TpModel, c: Option<&[Vec<f64>]>, f: &[Vec<Vec<f64>>], k: &[Vec<Vec<f64>>]) -> Result<Self, SimError> {
        let (rows, cols) = tp.shape();
        if cols != N + M || !(rows == N || rows == N + Q) {
            return Err(shape("TP model S(p)", format!("{N} × {} or {} × {}", N + M, N + Q, N + M), format!("{rows} × {cols}")));
        }
        let rv = tp.vertex_count();
        if f.len() != rv || k.len() != rv {
            return Err(shape("number of vertex gains (F, K)", rv, format!("({}, {})", f.len(), k.len())));
        }
        let c_const = match c {
            Some(c) => Some(mat_from_rows::<Q, N>("C", c)?),
            None if rows == N => return Err(shape("output matrix", "C in S(p) or given", "neither")),
            None => None,
        };
        let (mut a, mut b, mut cc) = (Vec::with_capacity(rv), Vec::with_capacity(rv), Vec::with_capacity(rv));
        for v in tp.vertices() {
            a.push(SMatrix::<f64, N, N>::from_fn(|i, j| v[(i, j)]));
            b.push(SMatrix::<f64, N, M>::from_fn(|i, j| v[(i, N + j)]));
            cc.push(c_const.unwrap_or_else(|| SMatrix::<f64, Q, N>::from_fn(|i, j| v[(N + i, j)])));
        }
        let f = f.iter().enumerate().map(|(r, m)| mat_from_rows::<M, N>(&format!("F[{r}]"), m)).collect::<Result<_, _>>()?;
        let k = k.iter().enumerate().map(|(r, m)| mat_from_rows::<N, Q>(&format!("K[{r}]"), m)).collect::<Result<_, _>>()?;
        let c_common = cc.iter().all(|m| *m == cc[0]).then(|| cc[0]);
        Ok(ObserverController { scheduler: Weights::Interpolated(TpScheduler::new(tp)), a, b, c: cc, f, k, c_common })
    }
    /// From a [`LoopSpec`]: [A_r B_r] the first N rows of the model's vertices, C the spec's
    /// (one for every vertex), F_r and K_r its gains.
    ///
    /// # Errors
    /// [`SimError::Shape`] when the model, C or the gains do not have the sizes N, M, Q.
    pub fn from_spec(spec: &LoopSpec<'_>) -> Result<Self, SimError> {
        let (rows, cols) = spec.model.shape();
        if rows < N || cols != N + M {
            return Err(shape("TP model S(p)", format!("≥ {N} rows × {} columns ([A B])", N + M), format!("{rows} × {cols}")));
        }
        let gains = spec.gains;
        let rv = spec.model.vertex_count();
        if gains.vertex_count() != rv || gains.sizes() != (N, M, Q) {
            let (n, m, q) = gains.sizes();
            return Err(shape(
                "gains (vertices, n, m, q)",
                format!("({rv}, {N}, {M}, {Q})"),
                format!("({}, {n}, {m}, {q})", gains.vertex_count()),
            ));
        }
        if (spec.c.nrows(), spec.c.ncols()) != (Q, N) {
            return Err(shape("output matrix C", format!("{Q} × {N}"), format!("{} × {}", spec.c.nrows(), spec.c.ncols())));
        }
        let c = SMatrix::<f64, Q, N>::from_fn(|i, j| spec.c[(i, j)]);
        let (mut a, mut b) = (Vec::with_capacity(rv), Vec::with_capacity(rv));
        for v in spec.model.vertices() {
            a.push(SMatrix::<f64, N, N>::from_fn(|i, j| v[(i, j)]));
            b.push(SMatrix::<f64, N, M>::from_fn(|i, j| v[(i, N + j)]));
        }
        let f = gains.controller().iter().map(|m| SMatrix::<f64, M, N>::from_fn(|i, j| m[(i, j)])).collect();
        let k = gains.observer().iter().map(|m| SMatrix::<f64, N, Q>::from_fn(|i, j| m[(i, j)])).collect();
        let scheduler = Weights::Interpolated(TpScheduler::new(spec.model));
        Ok(ObserverController { scheduler, a, b, c: vec![c; rv], f, k, c_common: Some(c) })
    }
    /// Replaces the interpolated weights by another source (same vertex order and count).
    ///
    /// # Errors
    /// [`SimError::Shape`] when the vertex counts differ.
    pub fn with_weights(mut self, w: Box<dyn VertexWeights + 'a>) -> Result<Self, SimError> {
        if w.vertex_count() != self.a.len() {
            return Err(shape("vertex weights", self.a.len(), w.vertex_count()));
        }
        self.scheduler = Weights::Other(w);
        Ok(self)
    }
    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.a.len()
    }
}

/// Settings of [`simulate`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimSettings {
    /// Fixed RK4 step, s. Default 1e-4.
    pub dt: f64,
    /// Horizon, s. Default 5.
    pub t_final: f64,
    /// Scheduling source. Default [`Scheduling::TrueState`] (the paper's simulation).
    pub scheduling: Scheduling,
    /// Store every n-th step (1 = all). Default 10.
    pub record_every: usize,
    /// The run is stopped as diverged when any |xᵢ| or |x̂ᵢ| exceeds this. Default 1e3.
    pub divergence_bound: f64,
    /// Stop with [`SimStatus::LeftDomain`] when the scheduling parameters leave the grid's box,
    /// instead of saturating the weights. Default false (saturate and report the time outside).
    pub stop_outside_domain: bool,
    /// Observer initial state x̂(0); `None` = 0.
    pub initial_estimate: Option<Vec<f64>>,
    /// When the weights are evaluated: at every RK4 stage (default) or once per step, held
    /// through it (a zero-order hold, first order in dt: [`WeightUpdate`]).
    #[serde(default)]
    pub weight_update: WeightUpdate,
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            dt: 1e-4,
            t_final: 5.0,
            scheduling: Scheduling::TrueState,
            record_every: 10,
            divergence_bound: 1e3,
            stop_outside_domain: false,
            initial_estimate: None,
            weight_update: WeightUpdate::EveryStage,
        }
    }
}

#[derive(Clone, Copy)]
struct Pair<const N: usize>(SVector<f64, N>, SVector<f64, N>);
impl<const N: usize> Add for Pair<N> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Pair(self.0 + o.0, self.1 + o.1)
    }
}
impl<const N: usize> Mul<f64> for Pair<N> {
    type Output = Self;
    fn mul(self, s: f64) -> Self {
        Pair(self.0 * s, self.1 * s)
    }
}

/// The loop's vertex matrices stacked per vertex — A (A − K C when C is common to every
/// vertex), B, K, F and (when it varies) C, each column-major — blended in one pass per RK4
/// stage: cell by cell for the interpolated weights ([`CellBlend`]), mode by mode for another
/// source ([`ModeBlend`]).
struct StackedVertices {
    /// R × `width` values.
    data: Vec<f64>,
    width: usize,
    cache: Blend,
}

enum Blend {
    Cell(CellBlend),
    Mode(ModeBlend, Vec<f64>),
}

impl StackedVertices {
    fn new<const N: usize, const M: usize, const Q: usize>(ctrl: &ObserverController<'_, N, M, Q>) -> Self {
        let with_c = ctrl.c_common.is_none();
        let width = N * N + N * M + N * Q + M * N + if with_c { Q * N } else { 0 };
        let mut data = Vec::with_capacity(ctrl.a.len() * width);
        for r in 0..ctrl.a.len() {
            // With one C for every vertex the observer is (A − K C) x̂ + B u + K y, and
            // K(p) C = Σ_r w_r(p) K_r C: A_r − K_r C is blended instead of A_r.
            match ctrl.c_common {
                Some(c) => data.extend_from_slice((ctrl.a[r] - ctrl.k[r] * c).as_slice()),
                None => data.extend_from_slice(ctrl.a[r].as_slice()),
            }
            data.extend_from_slice(ctrl.b[r].as_slice());
            data.extend_from_slice(ctrl.k[r].as_slice());
            data.extend_from_slice(ctrl.f[r].as_slice());
            if with_c {
                data.extend_from_slice(ctrl.c[r].as_slice());
            }
        }
        let cache = match &ctrl.scheduler {
            Weights::Interpolated(s) => Blend::Cell(CellBlend::new(s, width)),
            Weights::Other(s) => Blend::Mode(ModeBlend::new(s.as_ref(), ctrl.a.len(), width), vec![0.0; width]),
        };
        StackedVertices { data, width, cache }
    }

    /// Σ_r w_r(p) M_r (`width` values) and whether p was inside Ω.
    #[inline(always)]
    fn blend(&mut self, weights: &mut Weights<'_>, p: &[f64]) -> (&[f64], bool) {
        match (&mut self.cache, weights) {
            (Blend::Cell(c), Weights::Interpolated(s)) => {
                let inside = c.blend(s, p, &self.data);
                (c.values(), inside)
            }
            (Blend::Mode(m, out), w) => {
                let inside = m.blend(w.source(), p, &self.data, self.width, out);
                (out, inside)
            }
            (Blend::Cell(_), Weights::Other(_)) => unreachable!("the blend is planned for the controller's weights"),
        }
    }

    /// The last [`StackedVertices::blend`]'s values (what a zero-order hold keeps).
    #[inline]
    fn held(&self) -> &[f64] {
        match &self.cache {
            Blend::Cell(c) => c.values(),
            Blend::Mode(_, out) => out,
        }
    }
}

/// Where a fixed-size run takes the scheduling parameters and the measured output from.
trait Rules<const N: usize, const M: usize, const Q: usize> {
    /// p at the loop's state (x, x̂).
    fn schedule(&self, z: &Pair<N>, p: &mut [f64]);
    /// The measured y at plant state x.
    fn output(&self, x: &SVector<f64, N>) -> SVector<f64, Q>;
}

/// [`simulate`]'s rules: the plant's own scheduling and output.
struct PlantRules<'p, P> {
    plant: &'p P,
    scheduling: Scheduling,
}

impl<const N: usize, const M: usize, const Q: usize, P: Plant<N, M, Q>> Rules<N, M, Q> for PlantRules<'_, P> {
    #[inline(always)]
    fn schedule(&self, z: &Pair<N>, p: &mut [f64]) {
        match self.scheduling {
            Scheduling::TrueState => self.plant.scheduling(&z.0, p),
            Scheduling::Estimated => self.plant.scheduling(&z.1, p),
        }
    }
    #[inline(always)]
    fn output(&self, x: &SVector<f64, N>) -> SVector<f64, Q> {
        self.plant.output(x)
    }
}

/// [`simulate_loop_fixed`]'s rules: a [`LoopSpec`]'s schedule (states and constants) and C.
struct SpecRules<'s, const N: usize, const Q: usize> {
    sources: &'s [ParamSource],
    estimated: bool,
    c: SMatrix<f64, Q, N>,
}

impl<const N: usize, const M: usize, const Q: usize> Rules<N, M, Q> for SpecRules<'_, N, Q> {
    #[inline(always)]
    fn schedule(&self, z: &Pair<N>, p: &mut [f64]) {
        let from = if self.estimated { &z.1 } else { &z.0 };
        for (pk, src) in p.iter_mut().zip(self.sources) {
            *pk = match *src {
                ParamSource::State(i) => from[i],
                ParamSource::Constant(c) => c,
            };
        }
    }
    #[inline(always)]
    fn output(&self, x: &SVector<f64, N>) -> SVector<f64, Q> {
        self.c * x
    }
}

/// Simulates the closed loop from plant state `x0` (observer from `settings.initial_estimate`).
///
/// # Errors
/// [`SimError`] for invalid settings or shapes. Divergence is **not** an error: the returned
/// [`Response`] has `status = Diverged { .. }` and the trajectory up to that point.
pub fn simulate<const N: usize, const M: usize, const Q: usize>(
    plant: &impl Plant<N, M, Q>,
    ctrl: &mut ObserverController<'_, N, M, Q>,
    x0: &[f64],
    settings: &SimSettings,
) -> Result<Response, SimError> {
    let rules = PlantRules { plant, scheduling: settings.scheduling };
    run_with(&|t, x, u| plant.rhs(t, x, u), &rules, ctrl, x0, settings, &Extras::default())
}

/// What a run does beyond [`simulate`]'s: saturate u, record p and the vertex weights.
#[derive(Default)]
struct Extras<'a> {
    saturation: Option<&'a [(f64, f64)]>,
    record_schedule: bool,
}

/// What keeps a [`LoopSpec`] and its settings from the fixed-size loop ([`simulate_loop_fixed`]),
/// or `None` when it can run them: the RK4 integrator, a schedule of states and constants (on
/// the true state or the estimate), no disturbance and no noise; saturation is supported.
pub fn fixed_size_obstacle(spec: &LoopSpec<'_>, settings: &LoopSettings) -> Option<&'static str> {
    if settings.integrator != Integrator::Rk4 {
        Some("an integrator other than RK4")
    } else if matches!(spec.schedule, Schedule::Custom { .. }) {
        Some("a custom schedule")
    } else if spec.disturbance.is_some() {
        Some("a disturbance signal")
    } else if spec.noise.is_some() {
        Some("a noise signal")
    } else {
        None
    }
}

/// The run of [`crate::simulate_loop`] in the fixed-size loop of [`simulate`]: the same
/// trajectory to rounding (the blends and products are summed in another order), the same
/// records (t, x, x̂, u, y, p, vertex weights), statuses and divergence messages; the sizes
/// N, M, Q are compile-time constants, which makes it about 1.5× faster than the generic loop.
/// `rhs` is the plant's ẋ = f(t, x, u); p comes from `spec.schedule` and y = C x from `spec.c`.
///
/// # Errors
/// [`SimError::Settings`] when the spec or settings need the generic loop
/// ([`fixed_size_obstacle`]); [`SimError::Shape`] when the model, C, the gains or the schedule
/// do not have the sizes N, M, Q; the errors of [`crate::simulate_loop`] for bad settings.
pub fn simulate_loop_fixed<const N: usize, const M: usize, const Q: usize>(
    rhs: &impl Fn(f64, &SVector<f64, N>, &SVector<f64, M>) -> SVector<f64, N>,
    spec: &LoopSpec<'_>,
    x0: &[f64],
    settings: &LoopSettings,
) -> Result<Response, SimError> {
    if let Some(what) = fixed_size_obstacle(spec, settings) {
        return Err(SimError::Settings(format!("the fixed-size loop does not run {what}: use simulate_loop")));
    }
    let sources = match &spec.schedule {
        Schedule::TrueState(s) | Schedule::Estimated(s) => s,
        Schedule::Custom { .. } => unreachable!("refused by fixed_size_obstacle"),
    };
    // The generic loop's checks of the spec and settings (sizes, schedule, saturation, x̂(0)).
    crate::observer_loop::check_loop(N, M, spec, settings)?;
    let mut ctrl = ObserverController::<N, M, Q>::from_spec(spec)?;
    let estimated = matches!(spec.schedule, Schedule::Estimated(_));
    let c = SMatrix::<f64, Q, N>::from_fn(|i, j| spec.c[(i, j)]);
    let rules = SpecRules { sources, estimated, c };
    let sim = SimSettings {
        dt: settings.dt,
        t_final: settings.t_final,
        scheduling: if estimated { Scheduling::Estimated } else { Scheduling::TrueState },
        record_every: settings.record_every,
        divergence_bound: settings.divergence_bound,
        stop_outside_domain: settings.stop_outside_domain,
        initial_estimate: settings.initial_estimate.clone(),
        weight_update: settings.weight_update,
    };
    let extras = Extras { saturation: spec.saturation.as_deref(), record_schedule: true };
    run_with(rhs, &rules, &mut ctrl, x0, &sim, &extras)
}

/// The control law and the observer at the loop's state z = (x, x̂): (u, whether p was inside
/// Ω, x̂'), the blended matrices read in place (no copies). With `held` the last blend is used
/// as it is (p not re-evaluated, "inside" true: a zero-order hold's later stages).
#[inline(always)]
fn control_law<const N: usize, const M: usize, const Q: usize>(
    rules: &impl Rules<N, M, Q>,
    extras: &Extras<'_>,
    ctrl: &mut ObserverController<'_, N, M, Q>,
    stack: &mut StackedVertices,
    p: &mut [f64],
    z: &Pair<N>,
    held: bool,
) -> (SVector<f64, M>, bool, SVector<f64, N>) {
    let (o_b, o_k, o_f) = (N * N, N * N + N * M, N * N + N * M + N * Q);
    let o_c = o_f + M * N;
    let (blended, inside) = if held {
        (stack.held(), true)
    } else {
        rules.schedule(z, p);
        stack.blend(&mut ctrl.scheduler, p)
    };
    let mut u = -(SMatrixView::<f64, M, N>::from_slice(&blended[o_f..o_f + M * N]) * z.1);
    if let Some(sat) = extras.saturation {
        u.iter_mut().zip(sat).for_each(|(u, (lo, hi))| *u = u.clamp(*lo, *hi));
    }
    let a = SMatrixView::<f64, N, N>::from_slice(&blended[..o_b]);
    let b = SMatrixView::<f64, N, M>::from_slice(&blended[o_b..o_k]);
    let k = SMatrixView::<f64, N, Q>::from_slice(&blended[o_k..o_f]);
    let y = rules.output(&z.0);
    let dxh = match &ctrl.c_common {
        // The stack's A block is A − K C ([`StackedVertices::new`]).
        Some(_) => a * z.1 + b * u + k * y,
        None => a * z.1 + b * u + k * (y - SMatrixView::<f64, Q, N>::from_slice(&blended[o_c..o_c + Q * N]) * z.1),
    };
    (u, inside, dxh)
}

/// The index (x first, then x̂) of the first entry of the loop's state that is non-finite or
/// beyond `bound`.
fn first_bad<const N: usize>(z: &Pair<N>, bound: f64) -> Option<usize> {
    let bad = |v: f64| !v.is_finite() || v.abs() > bound;
    (0..N).find(|&i| bad(z.0[i])).or_else(|| (0..N).find(|&i| bad(z.1[i])).map(|i| N + i))
}

/// [`run`] for the settings' weight update (a loop compiled for each, so that the default's has
/// no test of the hold in its stages).
fn run_with<const N: usize, const M: usize, const Q: usize>(
    rhs: &impl Fn(f64, &SVector<f64, N>, &SVector<f64, M>) -> SVector<f64, N>,
    rules: &impl Rules<N, M, Q>,
    ctrl: &mut ObserverController<'_, N, M, Q>,
    x0: &[f64],
    settings: &SimSettings,
    extras: &Extras<'_>,
) -> Result<Response, SimError> {
    match settings.weight_update {
        WeightUpdate::EveryStage => run::<N, M, Q, false>(rhs, rules, ctrl, x0, settings, extras),
        WeightUpdate::PerStep => run::<N, M, Q, true>(rhs, rules, ctrl, x0, settings, extras),
    }
}

/// The fixed-size loop: RK4 of (x, x̂) with the blended controller and observer (eqs. 25–26);
/// with `HOLD` the weights of each step's first stage are held through its others
/// ([`WeightUpdate::PerStep`]).
fn run<const N: usize, const M: usize, const Q: usize, const HOLD: bool>(
    rhs: &impl Fn(f64, &SVector<f64, N>, &SVector<f64, M>) -> SVector<f64, N>,
    rules: &impl Rules<N, M, Q>,
    ctrl: &mut ObserverController<'_, N, M, Q>,
    x0: &[f64],
    settings: &SimSettings,
    extras: &Extras<'_>,
) -> Result<Response, SimError> {
    let s = settings;
    let horizon = Horizon::new(s.t_final, s.dt, s.record_every)?;
    if x0.len() != N {
        return Err(shape("initial state", N, x0.len()));
    }
    if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
        return Err(SimError::NonFiniteInitialState { index: i });
    }
    let xh0 = match &s.initial_estimate {
        Some(e) if e.len() != N => return Err(shape("initial estimate", N, e.len())),
        Some(e) => SVector::<f64, N>::from_fn(|i, _| e[i]),
        None => SVector::<f64, N>::zeros(),
    };
    let np = ctrl.scheduler.source().nparams();
    let mut p = vec![0.0; np];
    let mut w = if extras.record_schedule { vec![0.0; ctrl.vertex_count()] } else { Vec::new() };
    let schedule_rows = if extras.record_schedule { [np, ctrl.vertex_count()] } else { [0, 0] };
    horizon.check_record(1, Response::point_bytes(&[N, N, M, Q, schedule_rows[0], schedule_rows[1]]))?;
    // Kept in locals: the step loop reads them every step.
    let (steps, every) = (horizon.steps, horizon.every);
    let records = |k: usize| k.is_multiple_of(every) || k == steps;
    let mut resp = Response::with_capacity(horizon.recorded(), (N, M, Q), extras.record_schedule.then(|| (np, ctrl.vertex_count())));
    let mut outside_time = 0.0;
    let mut z = Pair(SVector::<f64, N>::from_fn(|i, _| x0[i]), xh0);

    let mut stack = StackedVertices::new(ctrl);
    let law = |ctrl: &mut ObserverController<'_, N, M, Q>, stack: &mut StackedVertices, p: &mut [f64], z: &Pair<N>, held: bool| {
        control_law(rules, extras, ctrl, stack, p, z, held)
    };
    let mut record = |ctrl: &mut ObserverController<'_, N, M, Q>, stack: &mut StackedVertices, p: &mut [f64], z: &Pair<N>, t: f64| {
        let (u, _, _) = law(ctrl, stack, p, z, false);
        resp.push(t, z.0.as_slice(), z.1.as_slice(), u.as_slice(), rules.output(&z.0).as_slice());
        if extras.record_schedule {
            ctrl.scheduler.source().vertex_weights(p, &mut w);
            resp.push_schedule(p, &w);
        }
    };
    let mut status = SimStatus::Completed;
    for step in 0..=steps {
        let t = horizon.time(step);
        if step % INTERRUPT_EVERY == 0 && tp_core::interrupt::requested() {
            return Err(SimError::Interrupted { time: t });
        }
        if records(step) {
            record(ctrl, &mut stack, &mut p, &z, t);
        }
        if let Some(i) = first_bad(&z, s.divergence_bound) {
            if let Some(reason) = ctrl.scheduler.source().take_error() {
                return Err(SimError::Weights { time: t, reason });
            }
            let flat: Vec<f64> = z.0.iter().chain(z.1.iter()).copied().collect();
            status = crate::observer_loop::diverged(&flat, i, N, t, s.divergence_bound);
            if !records(step) {
                record(ctrl, &mut stack, &mut p, &z, t);
            }
            break;
        }
        if step == steps {
            break;
        }
        // The first RK4 stage is evaluated at the step's start: its domain check is the step's.
        // Under the zero-order hold ([`WeightUpdate::PerStep`]) the later stages keep the first's
        // blend.
        let mut first_inside: Option<bool> = None;
        let mut stage = |tt: f64, zz: &Pair<N>| -> Pair<N> {
            let held = HOLD && first_inside.is_some();
            let (u, inside, dxh) = law(ctrl, &mut stack, &mut p, zz, held);
            first_inside.get_or_insert(inside);
            Pair(rhs(tt, &zz.0, &u), dxh)
        };
        let h = horizon.step_size(step);
        let next = rk4_step(&mut stage, t, &z, h);
        if first_inside == Some(false) {
            if s.stop_outside_domain {
                // The parameters of the step's start (the RK stages have moved `p` on since).
                rules.schedule(&z, &mut p);
                status = SimStatus::LeftDomain { time: t, params: p.clone() };
                break;
            }
            outside_time += h;
        }
        z = next;
    }
    resp.status = status;
    resp.time_outside_domain = outside_time;
    Ok(resp)
}
