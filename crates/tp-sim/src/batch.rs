//! Many runs of the generic loop ([`crate::observer_loop`]): in parallel for a point-wise plant
//! ([`simulate_batch`]), or in lock step for a vectorised plant that evaluates every run's
//! derivative in one call ([`simulate_vectorized`]) — the form that makes an interpreted plant
//! (a Python callable) affordable, since its cost is per call, not per run.

use crate::error::SimError;
use crate::observer_loop::{Dynamics, LoopSettings, LoopSpec, run_lockstep};
use crate::response::{Response, Samples, SimStatus};
use tp_core::ModelError;

/// A plant evaluated for many runs at once: ẋ_j = f(t, x_j, u_j) for j = 1..k in one call.
pub trait BatchDynamics: Sync {
    /// States n.
    fn n_states(&self) -> usize;
    /// Inputs m.
    fn n_inputs(&self) -> usize;
    /// For k runs: `xs` holds k states of n (run after run), `us` k inputs of m; writes the k
    /// derivatives (n each, run after run) into `dxs`.
    ///
    /// # Errors
    /// Whatever the model reports.
    fn rhs_batch(&self, t: f64, xs: &[f64], us: &[f64], dxs: &mut [f64]) -> Result<(), ModelError>;
    /// The plant's own measured outputs of k runs (q each, run after run) into `ys`; returns
    /// whether it has them. The default has none (see [`Dynamics::output`]).
    ///
    /// # Errors
    /// Whatever the model reports.
    fn output_batch(&self, _t: f64, _xs: &[f64], _ys: &mut [f64]) -> Result<bool, ModelError> {
        Ok(false)
    }
}

/// A point-wise plant as a batch plant, run by run.
pub(crate) struct Pointwise<'a>(pub(crate) &'a dyn Dynamics);

impl BatchDynamics for Pointwise<'_> {
    fn n_states(&self) -> usize {
        self.0.n_states()
    }
    fn n_inputs(&self) -> usize {
        self.0.n_inputs()
    }
    fn rhs_batch(&self, t: f64, xs: &[f64], us: &[f64], dxs: &mut [f64]) -> Result<(), ModelError> {
        let (n, m) = (self.n_states(), self.n_inputs());
        for ((x, u), dx) in xs.chunks_exact(n).zip(us.chunks_exact(m)).zip(dxs.chunks_exact_mut(n)) {
            self.0.rhs(t, x, u, dx)?;
        }
        Ok(())
    }
    fn output_batch(&self, t: f64, xs: &[f64], ys: &mut [f64]) -> Result<bool, ModelError> {
        let n = self.n_states();
        let k = xs.len() / n;
        if k == 0 {
            return Ok(false);
        }
        let q = ys.len() / k;
        for (x, y) in xs.chunks_exact(n).zip(ys.chunks_exact_mut(q.max(1))) {
            if !self.0.output(t, x, y)? {
                return Ok(false);
            }
        }
        Ok(true)
    }
}

/// What a batch keeps of one run.
#[derive(Clone, Debug)]
pub struct BatchRun {
    /// How the run ended.
    pub status: SimStatus,
    /// The last recorded state.
    pub final_state: Vec<f64>,
    /// max |xᵢ| over the recorded points, per state.
    pub peak_state: Vec<f64>,
    /// max |uⱼ| over the recorded points, per input.
    pub peak_input: Vec<f64>,
    /// Time p spent outside Ω, s.
    pub time_outside_domain: f64,
    /// The trajectory, when asked for.
    pub response: Option<Response>,
}

/// [`crate::simulate_loop`] from every initial state of `x0s`, in parallel (rayon), in order.
/// Without `keep_trajectories` a run keeps only its summary (no trajectory is stored).
///
/// # Errors
/// Kept trajectories of all the runs beyond the memory limit ([`SimError::TooLarge`], before any
/// run), and the first error of any run (set-up errors are the same for every run).
pub fn simulate_batch(
    plant: &dyn Dynamics,
    spec: &LoopSpec<'_>,
    x0s: &[Vec<f64>],
    settings: &LoopSettings,
    keep_trajectories: bool,
) -> Result<Vec<BatchRun>, SimError> {
    use rayon::prelude::*;
    // Each run below is a batch of one: the limit is the whole batch's.
    if keep_trajectories {
        crate::observer_loop::check_loop(plant.n_states(), plant.n_inputs(), spec, settings)?;
        crate::observer_loop::check_kept_batch(spec, settings, plant.n_states(), x0s.len())?;
    }
    let counter = tp_core::progress::Counter::new("simulating", "runs", Some(x0s.len() as u64));
    let runs: Vec<Vec<BatchRun>> = x0s
        .par_iter()
        .map(|x0| {
            let r = run_lockstep(LoopPlant::PointWise(plant), spec, std::slice::from_ref(x0), settings, keep_trajectories);
            counter.add(1);
            r
        })
        .collect::<Result<_, _>>()?;
    counter.finish();
    Ok(runs.into_iter().flatten().collect())
}

/// [`simulate_batch`] in the loop of compile-time sizes ([`crate::simulate_loop_fixed`]): every
/// run of `x0s` in parallel (rayon), in order, with the same summaries — status, the last
/// recorded state, the peaks over the recorded points, the time outside Ω — and, when kept,
/// the same trajectories (tests/generic_loop.rs compares the two batches).
///
/// Each run records its trajectory while it runs (a summary is taken from it and, without
/// `keep_trajectories`, the record dropped), so a batch without trajectories whose runs would
/// each record more than [`LEAN_RUN_BYTES`] is left to [`simulate_batch`], which then records
/// nothing ([`fixed_batch_obstacle`]).
///
/// # Errors
/// What [`fixed_batch_obstacle`] names (noise, a disturbance, a custom schedule, a method other
/// than RK4, runs that record too much), kept trajectories beyond the memory limit (as
/// [`simulate_batch`]), and the first error of any run.
pub fn simulate_batch_fixed<const N: usize, const M: usize, const Q: usize>(
    rhs: &(impl Fn(f64, &nalgebra::SVector<f64, N>, &nalgebra::SVector<f64, M>) -> nalgebra::SVector<f64, N> + Sync),
    spec: &LoopSpec<'_>,
    x0s: &[Vec<f64>],
    settings: &LoopSettings,
    keep_trajectories: bool,
) -> Result<Vec<BatchRun>, SimError> {
    use rayon::prelude::*;
    if let Some(what) = fixed_batch_obstacle(spec, settings, keep_trajectories) {
        return Err(SimError::Settings(format!("the fixed-size loop does not run {what}: use simulate_batch")));
    }
    crate::observer_loop::check_loop(N, M, spec, settings)?;
    if keep_trajectories {
        crate::observer_loop::check_kept_batch(spec, settings, N, x0s.len())?;
    }
    let counter = tp_core::progress::Counter::new("simulating", "runs", Some(x0s.len() as u64));
    let runs: Vec<BatchRun> = x0s
        .par_iter()
        .map(|x0| {
            let r = crate::simulate_loop_fixed::<N, M, Q>(rhs, spec, x0, settings).map(|r| summary(r, keep_trajectories));
            counter.add(1);
            r
        })
        .collect::<Result<_, _>>()?;
    counter.finish();
    Ok(runs)
}

/// Bytes of trajectory above which a run of a batch without trajectories is not run in the
/// fixed-size loop (which records every run while it runs): 64 MiB.
pub const LEAN_RUN_BYTES: f64 = 64.0 * 1024.0 * 1024.0;

/// What keeps [`simulate_batch_fixed`] from running a batch of `spec` (`keep`: with the
/// trajectories): what the fixed-size loop cannot run ([`crate::fixed_size_obstacle`]), or, without
/// trajectories, runs that would each record more than [`LEAN_RUN_BYTES`]; `None` when it can.
pub fn fixed_batch_obstacle(spec: &LoopSpec<'_>, settings: &LoopSettings, keep: bool) -> Option<String> {
    if let Some(what) = crate::fixed_size_obstacle(spec, settings) {
        return Some(what.to_string());
    }
    // Settings the loops refuse are their error, not an obstacle to this one.
    let Ok((bytes, points)) = crate::observer_loop::run_record(spec, settings, spec.gains.sizes().0) else { return None };
    (!keep && bytes > LEAN_RUN_BYTES).then(|| {
        format!("a batch without trajectories whose runs each record {points} points ({bytes:.3e} bytes, above {LEAN_RUN_BYTES:.3e})")
    })
}

/// A run's [`BatchRun`] from its response (the peaks over its recorded points, as a batch keeps
/// them).
fn summary(r: Response, keep: bool) -> BatchRun {
    let peaks = |rows: &Samples| {
        let mut peak = vec![0.0f64; rows.first().map_or(0, <[f64]>::len)];
        for row in rows {
            peak.iter_mut().zip(row).for_each(|(p, v)| *p = p.max(v.abs()));
        }
        peak
    };
    BatchRun {
        status: r.status.clone(),
        final_state: r.states.last().map(<[f64]>::to_vec).unwrap_or_default(),
        peak_state: peaks(&r.states),
        peak_input: peaks(&r.inputs),
        time_outside_domain: r.time_outside_domain,
        response: keep.then_some(r),
    }
}

/// The runs from every initial state of `x0s` in lock step on one thread: at each RK4 stage
/// `plant` is called once with the states of all runs still going (those that diverged or left
/// Ω drop out). The results equal [`simulate_batch`]'s for the same plant evaluated point-wise.
///
/// # Errors
/// As [`simulate_batch`].
pub fn simulate_vectorized(
    plant: &dyn BatchDynamics,
    spec: &LoopSpec<'_>,
    x0s: &[Vec<f64>],
    settings: &LoopSettings,
    keep_trajectories: bool,
) -> Result<Vec<BatchRun>, SimError> {
    run_lockstep(LoopPlant::Vectorized(plant), spec, x0s, settings, keep_trajectories)
}

/// A plant of the loop, evaluated run by run or for a whole batch at once.
#[derive(Clone, Copy)]
pub enum LoopPlant<'a> {
    /// f(t, x, u) per run; batches run in parallel.
    PointWise(&'a dyn Dynamics),
    /// f(t, X, U) for every run still going, once per RK4 stage; batches run in lock step.
    Vectorized(&'a dyn BatchDynamics),
}

impl LoopPlant<'_> {
    /// One run from `x0` ([`crate::simulate_loop`], or a lock-step batch of one).
    ///
    /// # Errors
    /// As [`crate::simulate_loop`].
    pub fn simulate(&self, spec: &LoopSpec<'_>, x0: &[f64], settings: &LoopSettings) -> Result<Response, SimError> {
        match self {
            LoopPlant::PointWise(p) => crate::simulate_loop(*p, spec, x0, settings),
            LoopPlant::Vectorized(p) => {
                match run_lockstep(LoopPlant::Vectorized(*p), spec, std::slice::from_ref(&x0.to_vec()), settings, true)?.pop() {
                    Some(BatchRun { response: Some(r), .. }) => Ok(r),
                    _ => Err(SimError::Settings("the loop returned no response for its one run".into())),
                }
            }
        }
    }
    /// Runs from every initial state of `x0s` ([`simulate_batch`] or [`simulate_vectorized`]).
    ///
    /// # Errors
    /// As [`simulate_batch`].
    pub fn simulate_batch(
        &self,
        spec: &LoopSpec<'_>,
        x0s: &[Vec<f64>],
        settings: &LoopSettings,
        keep_trajectories: bool,
    ) -> Result<Vec<BatchRun>, SimError> {
        match self {
            LoopPlant::PointWise(p) => simulate_batch(*p, spec, x0s, settings, keep_trajectories),
            LoopPlant::Vectorized(p) => simulate_vectorized(*p, spec, x0s, settings, keep_trajectories),
        }
    }
}
