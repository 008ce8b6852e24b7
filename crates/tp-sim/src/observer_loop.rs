//! The observer-based TP output-feedback loop (paper §5.3, eqs. 25–26) for any plant whose sizes
//! are known at run time:
//!
//! ```text
//! plant      ẋ = f(t, x, u + d(t)),          y = C x + v(t)
//! observer   x̂' = A(p) x̂ + B(p) u + K(p)(y − C x̂)
//! control    u = sat(−F(p) x̂)
//! ```
//! with A(p), B(p) the vertex systems of the TP model and F(p), K(p) the vertex gains blended by
//! the TP weights at p, p given by a [`Schedule`] (from the true state, from the estimate, or a
//! user's rule), d a disturbance and v measurement noise. Integrated by RK4 with a fixed step;
//! no allocation per step.

use crate::batch::{BatchDynamics, BatchRun, LoopPlant, Pointwise};
use crate::cell_blend::CellBlend;
use crate::control::{TpScheduler, VertexWeights};
use crate::error::{SimError, shape};
use crate::horizon::Horizon;
use crate::response::{Response, SimStatus};
use faer::Mat;
use tp_core::{Gains, ModelError, TpModel};

/// A nonlinear plant ẋ = f(t, x, u) with sizes known at run time.
pub trait Dynamics: Sync {
    /// States n.
    fn n_states(&self) -> usize;
    /// Inputs m.
    fn n_inputs(&self) -> usize;
    /// Writes ẋ into `dx`.
    ///
    /// # Errors
    /// Whatever the model reports (for example an exception of a Python callable).
    fn rhs(&self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<(), ModelError>;
    /// The plant's own measured output y = h(t, x) (a nonlinear sensor, say), written into `y`
    /// (q entries, q the observer's outputs); returns whether it has one. The default has none:
    /// the loop measures y = C x with the C of its [`LoopSpec`] (which the observer always uses).
    ///
    /// # Errors
    /// Whatever the model reports.
    fn output(&self, _t: f64, _x: &[f64], _y: &mut [f64]) -> Result<bool, ModelError> {
        Ok(false)
    }
}

/// A scheduling parameter taken from a state or held constant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamSource {
    /// p_k = x_i (or x̂_i when scheduled on the estimate).
    State(usize),
    /// p_k = this value (a speed, a load: a parameter of the plant that is not a state).
    Constant(f64),
}

/// A user's scheduling rule: writes p from (t, x, x̂).
pub type ScheduleFn<'a> = dyn Fn(f64, &[f64], &[f64], &mut [f64]) -> Result<(), ModelError> + Sync + 'a;

/// Where the scheduling parameters come from.
pub enum Schedule<'a> {
    /// From the true plant state (the paper's simulation; not implementable when the scheduling
    /// states are not measured).
    TrueState(Vec<ParamSource>),
    /// From the observer's estimate (what a real controller can do).
    Estimated(Vec<ParamSource>),
    /// A user's rule.
    Custom {
        /// Number of parameters it writes.
        nparams: usize,
        /// The rule.
        rule: Box<ScheduleFn<'a>>,
    },
}

impl Schedule<'_> {
    fn nparams(&self) -> usize {
        match self {
            Schedule::TrueState(s) | Schedule::Estimated(s) => s.len(),
            Schedule::Custom { nparams, .. } => *nparams,
        }
    }
    fn check(&self, n: usize) -> Result<(), SimError> {
        if let Schedule::TrueState(s) | Schedule::Estimated(s) = self {
            for (k, src) in s.iter().enumerate() {
                match src {
                    ParamSource::State(i) if *i >= n => {
                        return Err(shape(format!("state index of scheduling parameter {k}"), format!("< {n}"), i));
                    }
                    ParamSource::Constant(c) if !c.is_finite() => {
                        return Err(SimError::Settings(format!("scheduling parameter {k} is the constant {c}")));
                    }
                    _ => {}
                }
            }
        }
        Ok(())
    }
    fn eval(&self, t: f64, x: &[f64], xh: &[f64], p: &mut [f64]) -> Result<(), ModelError> {
        let pick = |src: &[ParamSource], z: &[f64], p: &mut [f64]| {
            for (pk, s) in p.iter_mut().zip(src) {
                *pk = match *s {
                    ParamSource::State(i) => z[i],
                    ParamSource::Constant(c) => c,
                };
            }
        };
        match self {
            Schedule::TrueState(s) => pick(s, x, p),
            Schedule::Estimated(s) => pick(s, xh, p),
            Schedule::Custom { rule, .. } => rule(t, x, xh, p)?,
        }
        Ok(())
    }
}

/// A signal s(t) written into a buffer (disturbance on the inputs, noise on the outputs).
pub type SignalFn<'a> = dyn Fn(f64, &mut [f64]) -> Result<(), ModelError> + Sync + 'a;

/// Everything of the loop besides the plant: the TP model of the plant (its vertex systems
/// [A_r B_r] and weights), the output matrix, the gains, the schedule and the signals.
pub struct LoopSpec<'a> {
    /// The TP model whose S(p) holds [A(p) B(p)] (n × (n + m)) in its first n rows.
    pub model: &'a TpModel,
    /// The measured output y = C x (q × n), used by the plant's measurement and the observer.
    pub c: Mat<f64>,
    /// F_r, K_r in the model's vertex order.
    pub gains: &'a Gains,
    /// Where p comes from.
    pub schedule: Schedule<'a>,
    /// Per-input bounds (lower, upper) of u, or none.
    pub saturation: Option<Vec<(f64, f64)>>,
    /// d(t), added to u at the plant (not seen by the observer), or none.
    pub disturbance: Option<Box<SignalFn<'a>>>,
    /// v(t), added to the measured y, or none.
    pub noise: Option<Box<SignalFn<'a>>>,
}

/// Settings of [`simulate_loop`].
#[derive(Clone, Debug, PartialEq)]
pub struct LoopSettings {
    /// Fixed RK4 step, s. Default 1e-4.
    pub dt: f64,
    /// Horizon, s. Default 5.
    pub t_final: f64,
    /// Store every n-th step (1 = all). Default 10.
    pub record_every: usize,
    /// The run stops as diverged when any |xᵢ| or |x̂ᵢ| exceeds this. Default 1e3.
    pub divergence_bound: f64,
    /// Stop with [`SimStatus::LeftDomain`] when p leaves the model's box (else the weights
    /// saturate and the time outside is reported). Default false.
    pub stop_outside_domain: bool,
    /// x̂(0); `None` = 0.
    pub initial_estimate: Option<Vec<f64>>,
    /// The fixed-step method. Default RK4.
    pub integrator: Integrator,
    /// When the weights are evaluated: at every stage (default) or held over each step.
    pub weight_update: WeightUpdate,
}

/// When the loop evaluates the scheduling parameters and the vertex weights of the controller
/// and observer.
///
/// [`WeightUpdate::EveryStage`] evaluates them at each stage's state, so the method integrates
/// the loop's own right-hand side (for RK4, fourth order when the weights are smooth along
/// the path). [`WeightUpdate::PerStep`] is a zero-order hold: p, the weights and the blended
/// F(p), A(p), B(p), K(p) of the step's first stage are held through its other stages, while
/// x, x̂ and u = −F x̂ still move with every stage. Each step then integrates a linear observer
/// with frozen matrices; the weights' change over a step, O(h), makes the scheme first order in
/// h in the weights' part (global error O(h) against the every-stage run, which the tests check
/// by halving h). Fewer blends per step, a different trajectory: an option, never the default.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum WeightUpdate {
    /// At every stage of the method. (Default.)
    #[default]
    EveryStage,
    /// Once per step, at its start, held through the step (a zero-order hold).
    PerStep,
}

tp_core::option_names!(WeightUpdate, "weight_update", { "stage" => EveryStage, "step" => PerStep });

/// A fixed-step explicit Runge–Kutta method whose stages each use only the previous one
/// (Hairer, Nørsett & Wanner, *Solving Ordinary Differential Equations I*, §II.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Integrator {
    /// The classic fourth-order method. (Default.)
    #[default]
    Rk4,
    /// The explicit midpoint rule (second order).
    Midpoint,
    /// Heun's method (second order, the trapezoidal predictor–corrector).
    Heun,
    /// Forward Euler (first order).
    Euler,
}

tp_core::option_names!(Integrator, "integrator", { "rk4" => Rk4, "midpoint" => Midpoint, "heun" => Heun, "euler" => Euler });

impl Integrator {
    /// Per stage: (time offset c, the previous stage's coefficient a), as fractions of the step.
    fn stages(self) -> &'static [(f64, f64)] {
        match self {
            Integrator::Rk4 => &[(0.0, 0.0), (0.5, 0.5), (0.5, 0.5), (1.0, 1.0)],
            Integrator::Midpoint => &[(0.0, 0.0), (0.5, 0.5)],
            Integrator::Heun => &[(0.0, 0.0), (1.0, 1.0)],
            Integrator::Euler => &[(0.0, 0.0)],
        }
    }
    /// z += h Σ b_s k_s.
    fn advance(self, z: &mut [f64], k: &[Vec<f64>], h: f64) {
        match self {
            Integrator::Rk4 => {
                let stages = k[0].iter().zip(&k[1]).zip(k[2].iter().zip(&k[3]));
                for (z, ((k1, k2), (k3, k4))) in z.iter_mut().zip(stages) {
                    *z += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
                }
            }
            Integrator::Midpoint => z.iter_mut().zip(&k[1]).for_each(|(z, k)| *z += h * k),
            Integrator::Heun => z.iter_mut().zip(k[0].iter().zip(&k[1])).for_each(|(z, (a, b))| *z += 0.5 * h * (a + b)),
            Integrator::Euler => z.iter_mut().zip(&k[0]).for_each(|(z, k)| *z += h * k),
        }
    }
}

impl Default for LoopSettings {
    fn default() -> Self {
        LoopSettings {
            dt: 1e-4,
            t_final: 5.0,
            record_every: 10,
            divergence_bound: 1e3,
            stop_outside_domain: false,
            initial_estimate: None,
            integrator: Integrator::Rk4,
            weight_update: WeightUpdate::EveryStage,
        }
    }
}

/// Steps between two checks of [`tp_core::interrupt::requested`].
const INTERRUPT_EVERY: usize = 4096;

/// Rows of the observer's matrix handled together (one register of accumulators).
const LANES: usize = 4;

/// The vertex matrices of the loop, one row of values per vertex, for allocation-free
/// blending: per vertex r first −F_r (m × n, row-major), then the observer's matrix
/// [A_r − K_r C  B_r  K_r] (n × (n + m + q)) by chunks of [`LANES`] rows (n padded with zero
/// rows to a multiple of LANES): per chunk its n + m + q columns of LANES values. Blended, the
/// first block gives u = (−F) x̂ and the second x̂' = M v with v = (x̂, u, y) as a sum of
/// columns times vᵢ, LANES rows at a time.
///
/// The observer x̂' = A x̂ + B u + K (y − C x̂) is (A − K C) x̂ + B u + K y, and since C is the
/// same for every vertex, K(p) C = Σ_r w_r(p) K_r C: A − K C is blended from the vertices'
/// A_r − K_r C like any vertex quantity (the same values up to rounding, and no separate
/// innovation y − C x̂ per stage).
struct Stack {
    data: Vec<f64>,
    /// Where the observer's block starts in a vertex's row (m · n).
    observer_at: usize,
}

impl Stack {
    fn fused(verts: &[Mat<f64>], gains: &Gains, c: &[f64], n: usize, m: usize, q: usize) -> Self {
        let mut data = Vec::new();
        let chunks = n.div_ceil(LANES);
        for (r, v) in verts.iter().enumerate() {
            let (f, k) = (&gains.controller()[r], &gains.observer()[r]);
            data.extend((0..m).flat_map(|i| (0..n).map(move |j| -f[(i, j)])));
            let entry = |i: usize, j: usize| match j {
                _ if i >= n => 0.0,
                j if j < n => v[(i, j)] - (0..q).map(|l| k[(i, l)] * c[l * n + j]).sum::<f64>(),
                j if j < n + m => v[(i, j)],
                j => k[(i, j - n - m)],
            };
            for chunk in 0..chunks {
                for j in 0..n + m + q {
                    data.extend((chunk * LANES..(chunk + 1) * LANES).map(|i| entry(i, j)));
                }
            }
        }
        Stack { data, observer_at: m * n }
    }
    /// Values per vertex.
    fn width(n: usize, m: usize, q: usize) -> usize {
        m * n + n.div_ceil(LANES) * LANES * (n + m + q)
    }
}

/// Σᵢ aᵢ bᵢ.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |s, (x, y)| s + x * y)
}

/// x̂' = M v for the observer's blended block of [`Stack`] (chunks of [`LANES`] rows, each its
/// columns one after the other).
fn observer_product(block: &[f64], v: &[f64], dxh: &mut [f64]) {
    let (columns, _) = block.as_chunks::<LANES>();
    for (chunk, rows) in columns.chunks_exact(v.len()).zip(dxh.chunks_mut(LANES)) {
        let mut acc = [0.0; LANES];
        for (col, &vj) in chunk.iter().zip(v) {
            for l in 0..LANES {
                acc[l] += col[l] * vj;
            }
        }
        match <&mut [f64; LANES]>::try_from(&mut *rows) {
            // A whole chunk as one register store (a copy of run-time length is a memcpy call).
            Ok(whole) => *whole = acc,
            Err(_) => rows.iter_mut().zip(acc).for_each(|(d, a)| *d = a),
        }
    }
}

/// Buffers of one evaluation of the loop's right-hand side (one per run).
struct Work {
    p: Vec<f64>,
    /// The vertex weights at a recorded point.
    w: Vec<f64>,
    /// The run's blend state (the coefficients of the blend in p's grid cell).
    blend: CellBlend,
    /// v = (x̂, u, y): the observer's right-hand side is one product with it ([`Stack`]).
    v: Vec<f64>,
    n: usize,
    m: usize,
}

impl Work {
    /// u of the last [`Shared::control`].
    fn u(&self) -> &[f64] {
        &self.v[self.n..self.n + self.m]
    }
    /// y of the last [`Shared::measure`] or [`Shared::observer`].
    fn y(&self) -> &[f64] {
        &self.v[self.n + self.m..]
    }
}

/// What every run of a loop shares: the spec, the fused vertex stack, C and the sizes.
struct Shared<'s, 'a> {
    spec: &'s LoopSpec<'a>,
    /// The vertex matrices side by side ([`Stack`]): one blend pass.
    fused: Stack,
    /// C, row-major.
    c: Vec<f64>,
    n: usize,
    m: usize,
}

impl Shared<'_, '_> {
    /// u at (t, x, x̂) into `wk.v` (with x̂, and the blend into `wk.blend`); returns whether p
    /// was inside Ω.
    fn control(&self, wk: &mut Work, sched: &mut TpScheduler, t: f64, z: &[f64]) -> Result<bool, ModelError> {
        let (x, xh) = z.split_at(self.n);
        self.spec.schedule.eval(t, x, xh, &mut wk.p)?;
        let inside = wk.blend.blend(sched, &wk.p, &self.fused.data);
        self.control_held(wk, z);
        Ok(inside)
    }
    /// u at x̂ = z's second half into `wk.v` (with x̂) from the blend already in `wk.blend` (the
    /// zero-order hold's later stages, [`WeightUpdate::PerStep`]).
    fn control_held(&self, wk: &mut Work, z: &[f64]) {
        let n = self.n;
        let xh = &z[n..];
        let neg_f = &wk.blend.values()[..self.fused.observer_at];
        let (vx, rest) = wk.v.split_at_mut(n);
        vx.iter_mut().zip(xh).for_each(|(d, x)| *d = *x);
        for (u, row) in rest[..self.m].iter_mut().zip(neg_f.chunks_exact(n)) {
            *u = dot(row, xh);
        }
        if let Some(sat) = &self.spec.saturation {
            for (u, (lo, hi)) in rest[..self.m].iter_mut().zip(sat) {
                *u = u.clamp(*lo, *hi);
            }
        }
    }
    /// y = h(x) + v into `wk.v`: h the plant's own output when it has one (`own`), else C x; v
    /// the noise at this time, when there is noise (the same y, to the bit, whichever of the two
    /// carries an offset).
    fn measure(&self, wk: &mut Work, x: &[f64], own: Option<&[f64]>, noise: Option<&[f64]>) {
        let y = &mut wk.v[self.n + self.m..];
        match own {
            Some(o) => y.iter_mut().zip(o).for_each(|(d, v)| *d = *v),
            None => y.iter_mut().zip(self.c.chunks_exact(self.n)).for_each(|(y, row)| *y = dot(row, x)),
        }
        if let Some(v) = noise {
            y.iter_mut().zip(v).for_each(|(y, v)| *y += v);
        }
    }
    /// x̂' = (A − K C) x̂ + B u + K y ([`Stack`]) with the blend and u of the last
    /// [`Shared::control`] and y as [`Shared::measure`] writes it.
    fn observer(&self, wk: &mut Work, z: &[f64], own: Option<&[f64]>, noise: Option<&[f64]>, dxh: &mut [f64]) {
        let n = self.n;
        self.measure(wk, &z[..n], own, noise);
        observer_product(&wk.blend.values()[self.fused.observer_at..], &wk.v, dxh);
    }
}

/// The running summary of one run's recorded points (what a batch keeps without trajectories).
#[derive(Clone, Debug, Default)]
struct Peaks {
    last: Vec<f64>,
    state: Vec<f64>,
    input: Vec<f64>,
}

impl Peaks {
    fn push(&mut self, x: &[f64], u: &[f64]) {
        let fold = |peak: &mut Vec<f64>, v: &[f64]| {
            peak.resize(v.len(), 0.0);
            peak.iter_mut().zip(v).for_each(|(p, v)| *p = p.max(v.abs()));
        };
        fold(&mut self.state, x);
        fold(&mut self.input, u);
        self.last.clear();
        self.last.extend_from_slice(x);
    }
}

/// One run of a lock-step batch: its state (x, x̂), RK4 stages, buffers and record.
struct Run {
    z: Vec<f64>,
    stages: Vec<Vec<f64>>,
    tmp: Vec<f64>,
    work: Work,
    sched: TpScheduler,
    peaks: Peaks,
    response: Option<Response>,
    outside: f64,
    /// `Some` once the run has ended early.
    status: Option<SimStatus>,
}

impl Run {
    /// The state of RK stage `stage` into `tmp`: z + a·h·k_{stage−1} (`step` = a·h); stage 0 is
    /// z itself.
    fn prepare_stage(&mut self, stage: usize, step: f64) {
        if stage > 0 {
            let prev = &self.stages[stage - 1];
            self.tmp.iter_mut().zip(&self.z).zip(prev).for_each(|((t, z), k)| *t = z + step * k);
        }
    }
    /// The control at the stage's state (see [`Shared::control`]); with `hold` a later stage keeps
    /// the first stage's p and blend ([`WeightUpdate::PerStep`]; its "inside" is the first
    /// stage's, which is the one the loop looks at).
    fn control_at_stage(&mut self, shared: &Shared<'_, '_>, stage: usize, ts: f64, hold: bool) -> Result<bool, ModelError> {
        let zs = if stage == 0 { &self.z } else { &self.tmp };
        if hold && stage > 0 {
            shared.control_held(&mut self.work, zs);
            return Ok(true);
        }
        shared.control(&mut self.work, &mut self.sched, ts, zs)
    }
    /// At a step's first stage: a p outside Ω stops the run (when asked) or counts as time
    /// outside.
    fn note_domain(&mut self, inside: bool, stop: bool, t: f64, h: f64) {
        if !inside {
            if stop {
                self.status = Some(SimStatus::LeftDomain { time: t, params: self.work.p.clone() });
            } else {
                self.outside += h;
            }
        }
    }
}

fn model_error(t: f64, e: ModelError) -> SimError {
    SimError::Model { time: t, source: e }
}

/// Checks the loop against the plant's sizes and the settings; returns (n, m, q, N).
pub(crate) fn check_loop(n: usize, m: usize, spec: &LoopSpec<'_>, s: &LoopSettings) -> Result<(usize, usize, usize, usize), SimError> {
    if n == 0 || m == 0 {
        return Err(shape("plant sizes (states, inputs)", "at least one state and one input", format!("({n}, {m})")));
    }
    let (rows, cols) = spec.model.shape();
    if rows < n || cols != n + m {
        return Err(shape(
            "TP model S(p) for the plant's sizes",
            format!("≥ {n} rows × {} columns ([A B])", n + m),
            format!("{rows} × {cols}"),
        ));
    }
    let (gn, gm, q) = spec.gains.sizes();
    if (gn, gm) != (n, m) || spec.gains.vertex_count() != spec.model.vertex_count() {
        return Err(shape(
            "gains (vertices, n, m)",
            format!("({}, {n}, {m})", spec.model.vertex_count()),
            format!("({}, {gn}, {gm})", spec.gains.vertex_count()),
        ));
    }
    if (spec.c.nrows(), spec.c.ncols()) != (q, n) {
        return Err(shape(
            "output matrix C (q × n, q from the observer gains)",
            format!("{q} × {n}"),
            format!("{} × {}", spec.c.nrows(), spec.c.ncols()),
        ));
    }
    let np = spec.model.grid().dim();
    if spec.schedule.nparams() != np {
        return Err(shape("scheduling parameters (the TP model's N)", np, spec.schedule.nparams()));
    }
    spec.schedule.check(n)?;
    if let Some(sat) = &spec.saturation {
        if sat.len() != m {
            return Err(shape("input saturation bounds (one per input)", m, sat.len()));
        }
        if let Some(i) = sat.iter().position(|(lo, hi)| !(lo <= hi) || lo.is_nan() || hi.is_nan()) {
            return Err(SimError::Settings(format!("saturation of input {i}: [{}, {}] is not an interval", sat[i].0, sat[i].1)));
        }
    }
    Horizon::new(s.t_final, s.dt, s.record_every)?;
    match &s.initial_estimate {
        Some(e) if e.len() != n => return Err(shape("initial estimate", n, e.len())),
        Some(e) if e.iter().any(|v| !v.is_finite()) => return Err(SimError::Settings(format!("the initial estimate {e:?} is not finite"))),
        _ => {}
    }
    Ok((n, m, q, np))
}

/// The initial (x, x̂) of a run from x0.
fn initial(x0: &[f64], n: usize, s: &LoopSettings) -> Result<Vec<f64>, SimError> {
    if x0.len() != n {
        return Err(shape("initial state", n, x0.len()));
    }
    if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
        return Err(SimError::NonFiniteInitialState { index: i });
    }
    let mut z = vec![0.0; 2 * n];
    z[..n].copy_from_slice(x0);
    if let Some(e) = &s.initial_estimate {
        z[n..].copy_from_slice(e);
    }
    Ok(z)
}

/// Evaluates an optional signal at `t` into `buf`; returns it when there is one.
fn signal<'b>(f: Option<&SignalFn<'_>>, t: f64, buf: &'b mut [f64]) -> Result<Option<&'b [f64]>, SimError> {
    match f {
        Some(f) => {
            f(t, buf).map_err(|e| model_error(t, e))?;
            Ok(Some(buf))
        }
        None => Ok(None),
    }
}

/// Records one point of run `r` at time t (and its summary).
fn record_point(
    shared: &Shared<'_, '_>,
    plant: &dyn BatchDynamics,
    r: &mut Run,
    t: f64,
    noise: Option<&[f64]>,
    y: &mut [f64],
) -> Result<(), SimError> {
    let n = shared.n;
    shared.control(&mut r.work, &mut r.sched, t, &r.z).map_err(|e| model_error(t, e))?;
    let own = plant.output_batch(t, &r.z[..n], y).map_err(|e| model_error(t, e))?;
    shared.measure(&mut r.work, &r.z[..n], own.then_some(&*y), noise);
    r.peaks.push(&r.z[..n], r.work.u());
    if let Some(resp) = &mut r.response {
        resp.push(t, &r.z[..n], &r.z[n..], r.work.u(), r.work.y());
        r.sched.vertex_weights(&r.work.p, &mut r.work.w);
        resp.push_schedule(&r.work.p, &r.work.w);
    }
    Ok(())
}

/// The bytes one run of the loop records (t, x, x̂, u, y, p, w per point:
/// [`Response::point_bytes`]) and its points.
pub(crate) fn run_record(spec: &LoopSpec<'_>, s: &LoopSettings, n: usize) -> Result<(f64, usize), SimError> {
    let (_, m, q) = spec.gains.sizes();
    let horizon = Horizon::new(s.t_final, s.dt, s.record_every)?;
    let points = horizon.recorded();
    Ok((points as f64 * point_bytes(spec, n, m, q), points))
}

/// The bytes of one recorded point of the generic loop.
fn point_bytes(spec: &LoopSpec<'_>, n: usize, m: usize, q: usize) -> f64 {
    Response::point_bytes(&[n, n, m, q, spec.model.grid().dim(), spec.model.vertex_count()])
}

/// Refuses a batch of `runs` whose kept trajectories would exceed the memory limit
/// ([`Horizon::check_record`]).
pub(crate) fn check_kept_batch(spec: &LoopSpec<'_>, s: &LoopSettings, n: usize, runs: usize) -> Result<(), SimError> {
    let (_, m, q) = spec.gains.sizes();
    Horizon::new(s.t_final, s.dt, s.record_every)?.check_record(runs, point_bytes(spec, n, m, q))
}

/// The status of a run whose (x, x̂) entry i is non-finite or beyond the bound.
pub(crate) fn diverged(z: &[f64], i: usize, n: usize, t: f64, bound: f64) -> SimStatus {
    let what = if i < n { format!("|state {i}| = {:.3e}", z[i]) } else { format!("|estimate {}| = {:.3e}", i - n, z[i]) };
    SimStatus::Diverged { time: t, reason: format!("{what} beyond the divergence bound {bound:.1e}") }
}

/// The loop from every initial state of `x0s` in lock step: at each RK4 stage the plant is
/// called once for all runs still going (one call of a vectorised model per stage). Runs that
/// stop early (diverged, left Ω) leave the batch; the others go on.
pub(crate) fn run_lockstep(
    plant: LoopPlant<'_>,
    spec: &LoopSpec<'_>,
    x0s: &[Vec<f64>],
    s: &LoopSettings,
    keep: bool,
) -> Result<Vec<BatchRun>, SimError> {
    let wrapped;
    let batch: &dyn BatchDynamics = match plant {
        LoopPlant::PointWise(p) => {
            wrapped = Pointwise(p);
            &wrapped
        }
        LoopPlant::Vectorized(p) => p,
    };
    let (n, m, q, np) = check_loop(batch.n_states(), batch.n_inputs(), spec, s)?;
    let zs = x0s.iter().map(|x0| initial(x0, n, s)).collect::<Result<Vec<_>, _>>()?;
    let horizon = Horizon::new(s.t_final, s.dt, s.record_every)?;
    let steps = horizon.steps;
    let verts = spec.model.vertices();
    let rv = verts.len();
    if keep {
        check_kept_batch(spec, s, n, zs.len())?;
    }
    let c: Vec<f64> = (0..q).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| spec.c[(i, j)]).collect();
    let shared = Shared { spec, fused: Stack::fused(&verts, spec.gains, &c, n, m, q), c, n, m };
    let scheduler = TpScheduler::new(spec.model);
    let points = horizon.recorded();
    let mut runs: Vec<Run> = zs
        .into_iter()
        .map(|z| Run {
            z,
            stages: (0..s.integrator.stages().len()).map(|_| vec![0.0; 2 * n]).collect(),
            tmp: vec![0.0; 2 * n],
            work: Work {
                p: vec![0.0; np],
                w: vec![0.0; rv],
                blend: CellBlend::new(&scheduler, Stack::width(n, m, q)),
                v: vec![0.0; n + m + q],
                n,
                m,
            },
            sched: scheduler.clone(),
            peaks: Peaks::default(),
            response: keep.then(|| Response::with_capacity(points, (n, m, q), Some((np, rv)))),
            outside: 0.0,
            status: None,
        })
        .collect();
    let k = runs.len();
    let (mut xs, mut us, mut dxs) = (vec![0.0; k * n], vec![0.0; k * m], vec![0.0; k * n]);
    let (mut dist, mut noise) = (vec![0.0; m], vec![0.0; q]);
    let mut active: Vec<usize> = (0..k).collect();
    let mut still = Vec::with_capacity(k);
    let time = |j: usize| horizon.time(j);
    let mut ys = vec![0.0; k * q];
    let mut bad: Vec<Option<usize>> = Vec::with_capacity(k);
    // The zero-order hold of the weights: later stages keep the first's p and blend.
    let hold = s.weight_update == WeightUpdate::PerStep;
    for step in 0..=steps {
        let t = time(step);
        if step % INTERRUPT_EVERY == 0 && tp_core::interrupt::requested() {
            return Err(SimError::Interrupted { time: t });
        }
        let recording = horizon.records(step);
        bad.clear();
        bad.extend(active.iter().map(|&j| (0..2 * n).find(|&i| !runs[j].z[i].is_finite() || runs[j].z[i].abs() > s.divergence_bound)));
        if recording || bad.iter().any(Option::is_some) {
            let v = signal(spec.noise.as_deref(), t, &mut noise)?;
            for (&j, b) in active.iter().zip(&bad) {
                if recording || b.is_some() {
                    record_point(&shared, batch, &mut runs[j], t, v, &mut ys[..q])?;
                }
            }
        }
        still.clear();
        for (&j, b) in active.iter().zip(&bad) {
            match *b {
                Some(i) => runs[j].status = Some(diverged(&runs[j].z, i, n, t, s.divergence_bound)),
                None => still.push(j),
            }
        }
        std::mem::swap(&mut active, &mut still);
        if step == steps || active.is_empty() {
            break;
        }
        let h = time(step + 1) - t;
        for (stage, &(c_t, c_z)) in s.integrator.stages().iter().enumerate() {
            let ts = t + c_t * h;
            let d = signal(spec.disturbance.as_deref(), ts, &mut dist)?;
            match plant {
                LoopPlant::PointWise(f) => {
                    // Run by run, straight into the run's own buffers (no gathering).
                    let v = signal(spec.noise.as_deref(), ts, &mut noise)?;
                    for &j in &active {
                        let r = &mut runs[j];
                        r.prepare_stage(stage, c_z * h);
                        let inside = r.control_at_stage(&shared, stage, ts, hold).map_err(|e| model_error(t, e))?;
                        if stage == 0 {
                            r.note_domain(inside, s.stop_outside_domain, t, h);
                        }
                        // The plant's input: u, or u + d(t) with a disturbance.
                        let up: &[f64] = match d {
                            Some(d) => {
                                us[..m].iter_mut().zip(r.work.u()).zip(d).for_each(|((o, u), v)| *o = u + v);
                                &us[..m]
                            }
                            None => r.work.u(),
                        };
                        let zs = if stage == 0 { &r.z } else { &r.tmp };
                        let (dx, dxh) = r.stages[stage].split_at_mut(n);
                        f.rhs(ts, &zs[..n], up, dx).map_err(|e| model_error(t, e))?;
                        let own = f.output(ts, &zs[..n], &mut ys[..q]).map_err(|e| model_error(t, e))?;
                        shared.observer(&mut r.work, zs, own.then_some(&ys[..q]), v, dxh);
                    }
                }
                LoopPlant::Vectorized(f) => {
                    for (slot, &j) in active.iter().enumerate() {
                        let r = &mut runs[j];
                        r.prepare_stage(stage, c_z * h);
                        let inside = r.control_at_stage(&shared, stage, ts, hold).map_err(|e| model_error(t, e))?;
                        if stage == 0 {
                            r.note_domain(inside, s.stop_outside_domain, t, h);
                        }
                        let zs = if stage == 0 { &r.z } else { &r.tmp };
                        xs[slot * n..(slot + 1) * n].copy_from_slice(&zs[..n]);
                        let up = &mut us[slot * m..(slot + 1) * m];
                        up.copy_from_slice(r.work.u());
                        if let Some(d) = d {
                            up.iter_mut().zip(d).for_each(|(u, v)| *u += v);
                        }
                    }
                    let na = active.len();
                    f.rhs_batch(ts, &xs[..na * n], &us[..na * m], &mut dxs[..na * n]).map_err(|e| model_error(t, e))?;
                    let own = f.output_batch(ts, &xs[..na * n], &mut ys[..na * q]).map_err(|e| model_error(t, e))?;
                    let v = signal(spec.noise.as_deref(), ts, &mut noise)?;
                    for (slot, &j) in active.iter().enumerate() {
                        let r = &mut runs[j];
                        let (dx, dxh) = r.stages[stage].split_at_mut(n);
                        dx.copy_from_slice(&dxs[slot * n..(slot + 1) * n]);
                        let y = own.then(|| &ys[slot * q..(slot + 1) * q]);
                        shared.observer(&mut r.work, if stage == 0 { &r.z } else { &r.tmp }, y, v, dxh);
                    }
                }
            }
            if stage == 0 {
                // Runs that left Ω stop here (their stage-1 derivative was computed, as a
                // single run computes it before it looks at the domain).
                active.retain(|&j| runs[j].status.is_none());
            }
        }
        for &j in &active {
            let r = &mut runs[j];
            s.integrator.advance(&mut r.z, &r.stages, h);
        }
    }
    Ok(runs
        .into_iter()
        .map(|r| {
            let status = r.status.unwrap_or(SimStatus::Completed);
            let response = r.response.map(|mut resp| {
                resp.status = status.clone();
                resp.time_outside_domain = r.outside;
                resp
            });
            BatchRun {
                status,
                final_state: r.peaks.last,
                peak_state: r.peaks.state,
                peak_input: r.peaks.input,
                time_outside_domain: r.outside,
                response,
            }
        })
        .collect())
}

/// Simulates the loop from plant state `x0`.
///
/// # Errors
/// [`SimError`] for invalid settings or sizes that disagree (plant, model, C, gains, schedule),
/// and errors the plant or a user's function reports. Divergence is **not** an error: the
/// [`Response`] has `status = Diverged { .. }` and the trajectory up to that point.
pub fn simulate_loop(plant: &dyn Dynamics, spec: &LoopSpec<'_>, x0: &[f64], settings: &LoopSettings) -> Result<Response, SimError> {
    match run_lockstep(LoopPlant::PointWise(plant), spec, std::slice::from_ref(&x0.to_vec()), settings, true)?.pop() {
        Some(BatchRun { response: Some(r), .. }) => Ok(r),
        _ => Err(SimError::Settings("the loop returned no response for its one run".into())),
    }
}

/// The qLPV model itself as the plant: ẋ = A(p) x + B(p) u with [A(p) B(p)] the first n rows of
/// S(p) and p from the true state by `params` (the model's own nonlinearity, not a separate
/// plant: closes the loop on the model the TP form approximates).
pub struct QlpvPlant<'a, M: tp_core::QlpvModel + ?Sized> {
    model: &'a M,
    n: usize,
    m: usize,
    params: Vec<ParamSource>,
}

impl<'a, M: tp_core::QlpvModel + ?Sized> QlpvPlant<'a, M> {
    /// The plant of `model` with n states (S(p) has n + m columns) and p from `params`.
    ///
    /// # Errors
    /// [`SimError::Shape`] when S(p) has fewer than n rows or n + m ≠ its columns, or `params`
    /// does not give one source per parameter (or names a state ≥ n).
    pub fn new(model: &'a M, n: usize, params: Vec<ParamSource>) -> Result<Self, SimError> {
        let (rows, cols) = model.shape();
        if rows < n || cols <= n {
            return Err(shape(
                "qLPV model S(p) as [A B] for n states",
                format!("≥ {n} rows × more than {n} columns"),
                format!("{rows} × {cols}"),
            ));
        }
        if params.len() != model.nparams() {
            return Err(shape("scheduling parameters of the qLPV plant", model.nparams(), params.len()));
        }
        Schedule::TrueState(params.clone()).check(n)?;
        Ok(QlpvPlant { model, n, m: cols - n, params })
    }
}

impl<M: tp_core::QlpvModel + ?Sized> Dynamics for QlpvPlant<'_, M> {
    fn n_states(&self) -> usize {
        self.n
    }
    fn n_inputs(&self) -> usize {
        self.m
    }
    fn rhs(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<(), ModelError> {
        // Scratch for p and S(p), one per thread (batches run plants on many threads): no
        // allocation per call once warm.
        thread_local! {
            static SCRATCH: std::cell::RefCell<(Vec<f64>, Vec<f64>)> = const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
        }
        let (rows, cols) = self.model.shape();
        SCRATCH.with(|cell| {
            let (p, s) = &mut *cell.borrow_mut();
            p.clear();
            p.extend(self.params.iter().map(|src| match *src {
                ParamSource::State(i) => x[i],
                ParamSource::Constant(c) => c,
            }));
            s.resize(rows * cols, 0.0);
            self.model.eval(p, s)?;
            for (i, d) in dx.iter_mut().enumerate() {
                let row = &s[i * cols..(i + 1) * cols];
                *d = row[..self.n].iter().zip(x).map(|(a, b)| a * b).sum::<f64>()
                    + row[self.n..].iter().zip(u).map(|(a, b)| a * b).sum::<f64>();
            }
            Ok(())
        })
    }
}
