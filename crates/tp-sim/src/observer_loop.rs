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

use crate::control::{TpScheduler, VertexWeights};
use crate::error::{SimError, shape};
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
}

impl Default for LoopSettings {
    fn default() -> Self {
        LoopSettings { dt: 1e-4, t_final: 5.0, record_every: 10, divergence_bound: 1e3, stop_outside_domain: false, initial_estimate: None }
    }
}

/// Steps between two checks of [`tp_core::interrupt::requested`].
const INTERRUPT_EVERY: usize = 4096;
/// Steps above which a run is refused.
const MAX_STEPS: f64 = 1e10;
/// Bytes of recorded trajectory above which a run is refused.
const MAX_RECORDED_BYTES: f64 = 4.0 * 1024.0 * 1024.0 * 1024.0;

/// Row-major vertex matrices for allocation-free blending.
struct Stack {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

impl Stack {
    /// Per vertex r: A_r (n × n), B_r (n × m), F_r (m × n), K_r (n × q), each row-major.
    fn fused(verts: &[Mat<f64>], gains: &Gains, n: usize, m: usize, q: usize) -> Self {
        let mut data = Vec::new();
        for (r, v) in verts.iter().enumerate() {
            let (f, k) = (&gains.controller()[r], &gains.observer()[r]);
            data.extend((0..n).flat_map(|i| (0..n).map(move |j| v[(i, j)])));
            data.extend((0..n).flat_map(|i| (0..m).map(move |j| v[(i, n + j)])));
            data.extend((0..m).flat_map(|i| (0..n).map(move |j| f[(i, j)])));
            data.extend((0..n).flat_map(|i| (0..q).map(move |j| k[(i, j)])));
        }
        Stack { rows: 1, cols: n * n + 2 * n * m + n * q, data }
    }
    /// out = Σ_r w_r M_r.
    fn blend(&self, w: &[f64], out: &mut [f64]) {
        let e = self.rows * self.cols;
        out.iter_mut().for_each(|v| *v = 0.0);
        for (r, &wr) in w.iter().enumerate() {
            if wr != 0.0 {
                for (o, m) in out.iter_mut().zip(&self.data[r * e..(r + 1) * e]) {
                    *o += wr * m;
                }
            }
        }
    }
}

/// y += M x for a row-major rows × cols M.
fn mul_add(m: &[f64], cols: usize, x: &[f64], y: &mut [f64], sign: f64) {
    for (i, yi) in y.iter_mut().enumerate() {
        let row = &m[i * cols..(i + 1) * cols];
        *yi += sign * row.iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
    }
}

/// Buffers of one evaluation of the loop's right-hand side.
struct Work {
    p: Vec<f64>,
    w: Vec<f64>,
    /// The blended [A | B | F | K].
    blended: Vec<f64>,
    u: Vec<f64>,
    up: Vec<f64>,
    dist: Vec<f64>,
    y: Vec<f64>,
    innov: Vec<f64>,
}

struct Loop<'s, 'a> {
    plant: &'s dyn Dynamics,
    spec: &'s LoopSpec<'a>,
    scheduler: TpScheduler,
    /// [A_r | B_r | F_r | K_r] of each vertex, row-major each, side by side: one blend pass.
    fused: Stack,
    c: Vec<f64>,
    n: usize,
    m: usize,
    q: usize,
    work: Work,
}

impl Loop<'_, '_> {
    /// u at (t, x, x̂) with the weights; returns whether p was inside Ω.
    fn control(&mut self, t: f64, z: &[f64]) -> Result<bool, ModelError> {
        let (x, xh) = z.split_at(self.n);
        let wk = &mut self.work;
        self.spec.schedule.eval(t, x, xh, &mut wk.p)?;
        let inside = self.scheduler.vertex_weights(&wk.p, &mut wk.w);
        self.fused.blend(&wk.w, &mut wk.blended);
        let (n, m) = (self.n, self.m);
        let f = &wk.blended[n * n + n * m..n * n + 2 * n * m];
        wk.u.iter_mut().for_each(|v| *v = 0.0);
        mul_add(f, n, xh, &mut wk.u, -1.0);
        if let Some(sat) = &self.spec.saturation {
            for (u, (lo, hi)) in wk.u.iter_mut().zip(sat) {
                *u = u.clamp(*lo, *hi);
            }
        }
        Ok(inside)
    }
    /// y = C x + v(t) into `work.y`.
    fn measure(&mut self, t: f64, x: &[f64]) -> Result<(), ModelError> {
        let wk = &mut self.work;
        wk.y.iter_mut().for_each(|v| *v = 0.0);
        mul_add(&self.c, self.n, x, &mut wk.y, 1.0);
        if let Some(noise) = &self.spec.noise {
            noise(t, &mut wk.innov)?;
            wk.y.iter_mut().zip(&wk.innov).for_each(|(y, v)| *y += v);
        }
        Ok(())
    }
    /// dz = (ẋ, x̂'); returns whether p was inside Ω.
    fn rhs(&mut self, t: f64, z: &[f64], dz: &mut [f64]) -> Result<bool, ModelError> {
        let n = self.n;
        let inside = self.control(t, z)?;
        let (x, xh) = z.split_at(n);
        let (dx, dxh) = dz.split_at_mut(n);
        self.work.up.copy_from_slice(&self.work.u);
        if let Some(d) = &self.spec.disturbance {
            d(t, &mut self.work.dist)?;
            let wk = &mut self.work;
            wk.up.iter_mut().zip(&wk.dist).for_each(|(u, v)| *u += v);
        }
        self.plant.rhs(t, x, &self.work.up, dx)?;
        self.measure(t, x)?;
        let wk = &mut self.work;
        let m = self.m;
        let (a, rest) = wk.blended.split_at(n * n);
        let (b, rest) = rest.split_at(n * m);
        let k = &rest[m * n..];
        // innovation y − C x̂
        wk.innov.copy_from_slice(&wk.y);
        mul_add(&self.c, n, xh, &mut wk.innov, -1.0);
        dxh.iter_mut().for_each(|v| *v = 0.0);
        mul_add(a, n, xh, dxh, 1.0);
        mul_add(b, m, &wk.u, dxh, 1.0);
        mul_add(k, self.q, &wk.innov, dxh, 1.0);
        Ok(inside)
    }
}

fn model_error(t: f64, e: ModelError) -> SimError {
    SimError::Model { time: t, source: e }
}

/// Simulates the loop from plant state `x0`.
///
/// # Errors
/// [`SimError`] for invalid settings or sizes that disagree (plant, model, C, gains, schedule),
/// and errors the plant or a user's function reports. Divergence is **not** an error: the
/// [`Response`] has `status = Diverged { .. }` and the trajectory up to that point.
pub fn simulate_loop(plant: &dyn Dynamics, spec: &LoopSpec<'_>, x0: &[f64], settings: &LoopSettings) -> Result<Response, SimError> {
    let s = settings;
    let (n, m) = (plant.n_states(), plant.n_inputs());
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
    if !(s.dt.is_finite() && s.dt > 0.0) {
        return Err(SimError::InvalidStep { dt: s.dt });
    }
    if !(s.t_final.is_finite() && s.t_final > 0.0) {
        return Err(SimError::InvalidHorizon { t_final: s.t_final });
    }
    if s.t_final / s.dt > MAX_STEPS {
        return Err(SimError::TooLarge {
            needed: s.t_final / s.dt,
            unit: "steps",
            limit: MAX_STEPS,
            hint: "shorten the horizon or enlarge the step".into(),
        });
    }
    if x0.len() != n {
        return Err(shape("initial state", n, x0.len()));
    }
    if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
        return Err(SimError::NonFiniteInitialState { index: i });
    }
    let mut z = vec![0.0; 2 * n];
    z[..n].copy_from_slice(x0);
    match &s.initial_estimate {
        Some(e) if e.len() != n => return Err(shape("initial estimate", n, e.len())),
        Some(e) => z[n..].copy_from_slice(e),
        None => {}
    }
    let verts = spec.model.vertices();
    let rv = verts.len();
    let mut lp = Loop {
        plant,
        spec,
        scheduler: TpScheduler::new(spec.model),
        fused: Stack::fused(&verts, spec.gains, n, m, q),
        c: (0..q).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| spec.c[(i, j)]).collect(),
        n,
        m,
        q,
        work: Work {
            p: vec![0.0; np],
            w: vec![0.0; rv],
            blended: vec![0.0; n * n + 2 * n * m + n * q],
            u: vec![0.0; m],
            up: vec![0.0; m],
            dist: vec![0.0; m],
            y: vec![0.0; q],
            innov: vec![0.0; q],
        },
    };
    let every = s.record_every.max(1);
    let full = (s.t_final / s.dt + 1e-9).floor();
    let steps = if s.t_final - full * s.dt > 1e-9 * s.dt { full as usize + 1 } else { full as usize };
    // What is recorded per point: t, x, x̂, u, y, p, w.
    let per_point = 1 + 2 * n + m + q + np + rv;
    let bytes = (steps / every + 2) as f64 * per_point as f64 * std::mem::size_of::<f64>() as f64;
    if bytes > MAX_RECORDED_BYTES {
        return Err(SimError::TooLarge {
            needed: bytes,
            unit: "bytes",
            limit: MAX_RECORDED_BYTES,
            hint: format!("{} recorded points; record fewer with record_every (now {every})", steps / every + 2),
        });
    }
    let time = |k: usize| if k >= steps { s.t_final } else { k as f64 * s.dt };
    let mut resp = Response::with_capacity((steps / every + 2).min(1 << 16));
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) =
        (vec![0.0; 2 * n], vec![0.0; 2 * n], vec![0.0; 2 * n], vec![0.0; 2 * n], vec![0.0; 2 * n]);
    let mut outside = 0.0;
    let mut status = SimStatus::Completed;
    let record = |lp: &mut Loop<'_, '_>, resp: &mut Response, t: f64, z: &[f64]| -> Result<(), SimError> {
        lp.control(t, z).map_err(|e| model_error(t, e))?;
        lp.measure(t, &z[..n]).map_err(|e| model_error(t, e))?;
        resp.push(t, &z[..n], &z[n..], &lp.work.u, &lp.work.y);
        resp.params.push(lp.work.p.clone());
        resp.weights.push(lp.work.w.clone());
        Ok(())
    };
    for step in 0..=steps {
        let t = time(step);
        if step % INTERRUPT_EVERY == 0 && tp_core::interrupt::requested() {
            return Err(SimError::Interrupted { time: t });
        }
        let bad = (0..2 * n).find(|&i| !z[i].is_finite() || z[i].abs() > s.divergence_bound);
        if step % every == 0 || step == steps || bad.is_some() {
            record(&mut lp, &mut resp, t, &z)?;
        }
        if let Some(i) = bad {
            let what = if i < n { format!("|state {i}| = {:.3e}", z[i]) } else { format!("|estimate {}| = {:.3e}", i - n, z[i]) };
            status = SimStatus::Diverged { time: t, reason: format!("{what} beyond the divergence bound {:.1e}", s.divergence_bound) };
            break;
        }
        if step == steps {
            break;
        }
        let h = time(step + 1) - t;
        let err = |e| model_error(t, e);
        let inside = lp.rhs(t, &z, &mut k1).map_err(err)?;
        if !inside {
            if s.stop_outside_domain {
                status = SimStatus::LeftDomain { time: t, params: lp.work.p.clone() };
                break;
            }
            outside += h;
        }
        for i in 0..2 * n {
            tmp[i] = z[i] + 0.5 * h * k1[i];
        }
        lp.rhs(t + 0.5 * h, &tmp, &mut k2).map_err(err)?;
        for i in 0..2 * n {
            tmp[i] = z[i] + 0.5 * h * k2[i];
        }
        lp.rhs(t + 0.5 * h, &tmp, &mut k3).map_err(err)?;
        for i in 0..2 * n {
            tmp[i] = z[i] + h * k3[i];
        }
        lp.rhs(t + h, &tmp, &mut k4).map_err(err)?;
        for i in 0..2 * n {
            z[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    resp.status = status;
    resp.time_outside_domain = outside;
    Ok(resp)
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

/// What a batch keeps of one run.
#[derive(Clone, Debug)]
pub struct BatchRun {
    /// How the run ended.
    pub status: SimStatus,
    /// The last state reached.
    pub final_state: Vec<f64>,
    /// max |xᵢ| over the run, per state.
    pub peak_state: Vec<f64>,
    /// max |uⱼ| over the run, per input.
    pub peak_input: Vec<f64>,
    /// Time p spent outside Ω, s.
    pub time_outside_domain: f64,
    /// The trajectory, when asked for.
    pub response: Option<Response>,
}

fn summary(r: Response, keep: bool) -> BatchRun {
    let peak = |rows: &[Vec<f64>]| -> Vec<f64> {
        let k = rows.first().map_or(0, Vec::len);
        (0..k).map(|i| rows.iter().fold(0.0f64, |m, v| m.max(v[i].abs()))).collect()
    };
    BatchRun {
        status: r.status.clone(),
        final_state: r.states.last().cloned().unwrap_or_default(),
        peak_state: peak(&r.states),
        peak_input: peak(&r.inputs),
        time_outside_domain: r.time_outside_domain,
        response: keep.then_some(r),
    }
}

/// [`simulate_loop`] from every initial state of `x0s`, in parallel (rayon), in order.
///
/// # Errors
/// The first error of any run (set-up errors are the same for every run).
pub fn simulate_batch(
    plant: &dyn Dynamics,
    spec: &LoopSpec<'_>,
    x0s: &[Vec<f64>],
    settings: &LoopSettings,
    keep_trajectories: bool,
) -> Result<Vec<BatchRun>, SimError> {
    use rayon::prelude::*;
    x0s.par_iter().map(|x0| simulate_loop(plant, spec, x0, settings).map(|r| summary(r, keep_trajectories))).collect()
}
