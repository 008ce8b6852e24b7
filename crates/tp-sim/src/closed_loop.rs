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

/// Steps above which a run is refused (≈ hours of RK4 on this machine's kind).
const MAX_STEPS: f64 = 1e10;
/// Bytes of recorded trajectory above which a run is refused.
const MAX_RECORDED_BYTES: f64 = 4.0 * 1024.0 * 1024.0 * 1024.0;
/// Points reserved up front at most; the trajectory grows beyond as it is recorded.
const RESERVE_POINTS: usize = 1 << 16;

/// The fixed-step time grid 0, dt, 2dt, …, t_final: full steps, then one shortened step so that
/// the run ends exactly at t_final.
struct Horizon {
    dt: f64,
    t_final: f64,
    /// Number of steps (the last may be shorter than dt).
    steps: usize,
    /// Points recorded (every `record_every`-th, the first and the last).
    recorded: usize,
}

/// A last step shorter than this share of dt is dropped (t_final is then a multiple of dt to
/// rounding).
const LAST_STEP_TOL: f64 = 1e-9;

impl Horizon {
    fn new(t_final: f64, dt: f64, every: usize, values_per_point: usize) -> Result<Self, SimError> {
        let ratio = t_final / dt;
        if !(ratio <= MAX_STEPS) {
            return Err(SimError::TooLarge {
                needed: ratio,
                unit: "steps",
                limit: MAX_STEPS,
                hint: format!("t_final = {t_final} s at dt = {dt} s; shorten the horizon or enlarge the step"),
            });
        }
        let full = (ratio + LAST_STEP_TOL).floor();
        let steps = if t_final - full * dt > LAST_STEP_TOL * dt { full as usize + 1 } else { full as usize };
        let recorded = steps / every + 2;
        let bytes = recorded as f64 * values_per_point as f64 * std::mem::size_of::<f64>() as f64;
        if bytes > MAX_RECORDED_BYTES {
            return Err(SimError::TooLarge {
                needed: bytes,
                unit: "bytes",
                limit: MAX_RECORDED_BYTES,
                hint: format!("{recorded} recorded points; record fewer with record_every (now {every})"),
            });
        }
        Ok(Horizon { dt, t_final, steps, recorded })
    }
    /// Time of step boundary k.
    fn time(&self, k: usize) -> f64 {
        if k >= self.steps { self.t_final } else { k as f64 * self.dt }
    }
    /// Length of step k (from `time(k)` to `time(k + 1)`).
    fn step_size(&self, k: usize) -> f64 {
        self.time(k + 1) - self.time(k)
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
    #[inline]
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
    let s = settings;
    if !(s.dt.is_finite() && s.dt > 0.0) {
        return Err(SimError::InvalidStep { dt: s.dt });
    }
    if !(s.t_final.is_finite() && s.t_final > 0.0) {
        return Err(SimError::InvalidHorizon { t_final: s.t_final });
    }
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
    let every = s.record_every.max(1);
    let horizon = Horizon::new(s.t_final, s.dt, every, 3 * N + M + Q + 1)?;
    let steps = horizon.steps;
    let mut resp = Response::with_capacity(horizon.recorded.min(RESERVE_POINTS));
    let mut outside_time = 0.0;
    let mut z = Pair(SVector::<f64, N>::from_fn(|i, _| x0[i]), xh0);

    let mut stack = StackedVertices::new(ctrl);
    let (o_b, o_k, o_f) = (N * N, N * N + N * M, N * N + N * M + N * Q);
    let o_c = o_f + M * N;
    // Control law and observer at a state: (u, inside Ω, x̂') at p, the blended matrices read in
    // place (no copies).
    let law = |ctrl: &mut ObserverController<'_, N, M, Q>, stack: &mut StackedVertices, p: &mut [f64], z: &Pair<N>| {
        match s.scheduling {
            Scheduling::TrueState => plant.scheduling(&z.0, p),
            Scheduling::Estimated => plant.scheduling(&z.1, p),
        }
        let (blended, inside) = stack.blend(&mut ctrl.scheduler, p);
        let u = -(SMatrixView::<f64, M, N>::from_slice(&blended[o_f..o_f + M * N]) * z.1);
        let a = SMatrixView::<f64, N, N>::from_slice(&blended[..o_b]);
        let b = SMatrixView::<f64, N, M>::from_slice(&blended[o_b..o_k]);
        let k = SMatrixView::<f64, N, Q>::from_slice(&blended[o_k..o_f]);
        let y = plant.output(&z.0);
        let dxh = match &ctrl.c_common {
            // The stack's A block is A − K C ([`StackedVertices::new`]).
            Some(_) => a * z.1 + b * u + k * y,
            None => a * z.1 + b * u + k * (y - SMatrixView::<f64, Q, N>::from_slice(&blended[o_c..o_c + Q * N]) * z.1),
        };
        (u, inside, dxh)
    };
    let mut status = SimStatus::Completed;
    for step in 0..=steps {
        let t = horizon.time(step);
        if step % INTERRUPT_EVERY == 0 && tp_core::interrupt::requested() {
            return Err(SimError::Interrupted { time: t });
        }
        if step % every == 0 || step == steps {
            let (u, _, _) = law(ctrl, &mut stack, &mut p, &z);
            resp.push(t, z.0.as_slice(), z.1.as_slice(), u.as_slice(), plant.output(&z.0).as_slice());
        }
        let bad = (0..N).find(|&i| {
            !(z.0[i].is_finite() && z.1[i].is_finite()) || z.0[i].abs() > s.divergence_bound || z.1[i].abs() > s.divergence_bound
        });
        if let Some(i) = bad {
            if let Some(reason) = ctrl.scheduler.source().take_error() {
                return Err(SimError::Weights { time: t, reason });
            }
            status = SimStatus::Diverged {
                time: t,
                reason: format!(
                    "|state {i}| = {:.3e} / estimate {:.3e} beyond the divergence bound {:.1e}",
                    z.0[i], z.1[i], s.divergence_bound
                ),
            };
            if step % every != 0 {
                let (u, _, _) = law(ctrl, &mut stack, &mut p, &z);
                resp.push(t, z.0.as_slice(), z.1.as_slice(), u.as_slice(), plant.output(&z.0).as_slice());
            }
            break;
        }
        if step == steps {
            break;
        }
        // The first RK4 stage is evaluated at the step's start: its domain check is the step's.
        let mut first_inside: Option<bool> = None;
        let mut rhs = |tt: f64, zz: &Pair<N>| -> Pair<N> {
            let (u, inside, dxh) = law(ctrl, &mut stack, &mut p, zz);
            first_inside.get_or_insert(inside);
            Pair(plant.rhs(tt, &zz.0, &u), dxh)
        };
        let next = rk4_step(&mut rhs, t, &z, horizon.step_size(step));
        if first_inside == Some(false) {
            if s.stop_outside_domain {
                // The parameters of the step's start (the RK stages have moved `p` on since).
                match s.scheduling {
                    Scheduling::TrueState => plant.scheduling(&z.0, &mut p),
                    Scheduling::Estimated => plant.scheduling(&z.1, &mut p),
                }
                status = SimStatus::LeftDomain { time: t, params: p.clone() };
                break;
            }
            outside_time += horizon.step_size(step);
        }
        z = next;
    }
    resp.status = status;
    resp.time_outside_domain = outside_time;
    Ok(resp)
}
