//! Simulation across the boundary: the wing's closed loop, typed responses (NaN stays NaN) and
//! response metrics.

use crate::convert::{nested, option, patched, samples, vector};
use crate::core::PyTpModel;
use crate::errors::{native, to_py, tpkit_error};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tpkit::sim::{AeroelasticWing, Response, Scheduling, SignModel, SimStatus, WingParams, WingPlant};

/// A closed-loop time response as Rust computed it.
#[pyclass(name = "Response", module = "tpkit._tpkit", frozen)]
pub struct PyResponse(Response);

#[pymethods]
impl PyResponse {
    /// Time points, s (n,).
    #[getter]
    fn time<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.0.time)
    }
    /// Plant states (n, states).
    #[getter]
    fn states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        samples(py, &self.0.states)
    }
    /// Observer estimates (n, states).
    #[getter]
    fn estimates<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        samples(py, &self.0.estimates)
    }
    /// Inputs (n, inputs).
    #[getter]
    fn inputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        samples(py, &self.0.inputs)
    }
    /// Measured outputs (n, outputs).
    #[getter]
    fn outputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        samples(py, &self.0.outputs)
    }
    /// The status name (see `tpkit.SimStatus`).
    #[getter]
    fn status(&self) -> &'static str {
        self.0.status.name()
    }
    /// When the run stopped early (None when it completed).
    #[getter]
    fn stopped_at(&self) -> Option<f64> {
        self.0.status.stopped_at()
    }
    /// Why it diverged (None otherwise).
    #[getter]
    fn reason(&self) -> Option<String> {
        match &self.0.status {
            SimStatus::Diverged { reason, .. } => Some(reason.clone()),
            _ => None,
        }
    }
    /// The scheduling parameters when the run left Ω (None otherwise).
    #[getter]
    fn left_domain_at<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        match &self.0.status {
            SimStatus::LeftDomain { params, .. } => Some(vector(py, params)),
            _ => None,
        }
    }
    /// Time the scheduling parameters spent outside Ω (weights saturated), s.
    #[getter]
    fn time_outside_domain(&self) -> f64 {
        self.0.time_outside_domain
    }
    /// The scheduling parameters per time point (k, N); empty for the wing's fixed-size loop.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        samples(py, &self.0.params)
    }
    /// The vertex weights per time point (k, R); empty for the wing's fixed-size loop.
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        samples(py, &self.0.weights)
    }
}

/// The wing's parameters: set "a" or "b" with the dict's entries replaced.
pub fn wing_params_of(py: Python<'_>, set: &str, params: Option<&Bound<'_, PyDict>>) -> PyResult<WingParams> {
    let base = match set {
        "a" | "A" => WingParams::set_a(),
        "b" | "B" => WingParams::set_b(),
        s => return Err(tpkit_error(py, "InvalidInputError", &format!("parameter set must be 'a' or 'b', got {s:?}"))),
    };
    patched(py, base, params, "wing parameter", |_, v| Ok(v))
}

/// Settling time, overshoot, oscillations, final error and peak of y(t) regulated to 0.
#[pyclass(name = "SignalMetrics", module = "tpkit._tpkit", frozen, get_all)]
pub struct PySignalMetrics {
    /// Time after which |y| stays within the band (None if it never settles).
    settling_time: Option<f64>,
    /// Overshoot, % of |y(0)|.
    overshoot_percent: f64,
    /// Zero crossings counted as oscillations.
    oscillations: usize,
    /// |y| at the end.
    final_error: f64,
    /// max |y|.
    peak: f64,
}

#[pymethods]
impl PySignalMetrics {
    fn __repr__(&self) -> String {
        format!(
            "SignalMetrics(settling_time={}, overshoot_percent={:.2}, oscillations={}, final_error={:.2e}, peak={:.3e})",
            crate::convert::opt(self.settling_time),
            self.overshoot_percent,
            self.oscillations,
            self.final_error,
            self.peak
        )
    }
}

/// Settling time, overshoot, oscillations of y(t) regulated to 0.
#[pyfunction]
#[pyo3(signature = (t, y, *, settling_band))]
pub fn signal_metrics(py: Python<'_>, t: Vec<f64>, y: Vec<f64>, settling_band: f64) -> PyResult<PySignalMetrics> {
    if t.len() != y.len() || t.is_empty() {
        return Err(tpkit_error(py, "ShapeError", &format!("t and y must have the same non-zero length, got {} and {}", t.len(), y.len())));
    }
    let m = tpkit::sim::signal_metrics(&t, &y, &tpkit::sim::MetricSettings { settling_band }).map_err(|e| to_py(py, e.into()))?;
    Ok(PySignalMetrics {
        settling_time: m.settling_time,
        overshoot_percent: m.overshoot_percent,
        oscillations: m.oscillations,
        final_error: m.final_error,
        peak: m.peak,
    })
}

/// A built-in plant for `tpkit.simulate`.
#[pyclass(name = "Plant", module = "tpkit._tpkit", frozen)]
pub struct PyPlant {
    wing: WingPlant,
}

#[pymethods]
impl PyPlant {
    /// (states, inputs).
    #[getter]
    fn sizes(&self) -> (usize, usize) {
        (4, 1)
    }
    /// The wing's parameters, as a dict.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::convert::to_object(py, &self.wing.wing.params)
    }
    /// The free-stream speed U, m/s.
    #[getter]
    fn speed(&self) -> f64 {
        self.wing.speed
    }
    /// ẋ = f(t, x, u) of the plant (for a Python plant built on this one).
    fn rhs<'py>(&self, py: Python<'py>, t: f64, x: Vec<f64>, u: Vec<f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        use tpkit::sim::Dynamics;
        if x.len() != 4 || u.len() != 1 {
            return Err(tpkit_error(py, "ShapeError", &format!("the wing has 4 states and 1 input, got {} and {}", x.len(), u.len())));
        }
        let mut dx = [0.0; 4];
        self.wing.rhs(t, &x, &u, &mut dx).map_err(|e| tpkit_error(py, "ModelEvaluationError", &e.to_string()))?;
        Ok(vector(py, &dx))
    }
    fn __repr__(&self) -> String {
        format!("Plant(wing, speed={}, m_w={})", self.wing.speed, self.wing.wing.params.m_w)
    }
}

/// The wing at a speed as a plant. Its parameters: those `tp` was built from (a built-in wing
/// model), else parameter set `set`; `params` replaces entries by name. Neither known nor given
/// is an error (the plant would silently be another wing).
#[pyfunction]
#[pyo3(signature = (speed, *, tp, set, params, plant_sign))]
pub fn wing_plant(
    py: Python<'_>,
    speed: f64,
    tp: Option<PyRef<'_, PyTpModel>>,
    set: Option<&str>,
    params: Option<Bound<'_, PyDict>>,
    plant_sign: &str,
) -> PyResult<PyPlant> {
    let from_model = tp.as_ref().and_then(|t| match &t.model {
        Some(crate::model::ModelHandle::Builtin(b)) => match b.as_ref() {
            crate::model::Builtin::Wing(q) => Some(*q.params()),
            _ => None,
        },
        _ => None,
    });
    let base = match (set, from_model) {
        (Some(s), _) => wing_params_of(py, s, None)?,
        (None, Some(p)) => p,
        (None, None) => {
            return Err(tpkit_error(
                py,
                "InvalidInputError",
                "the wing's parameters cannot be known from this TP model (it was not made from tpkit.models.aeroelastic_wing): pass set= and/or params=",
            ));
        }
    };
    let p: WingParams = patched(py, base, params.as_ref(), "wing parameter", |_, v| Ok(v))?;
    Ok(PyPlant { wing: WingPlant { wing: AeroelasticWing { params: p, plant_sign: option::<SignModel>(py, plant_sign)? }, speed } })
}

/// A Python callable as a plant: point-wise f(t, x, u) → ẋ, called run by run under one
/// acquisition of the GIL per RK4 stage (in lock step on one thread: threads would only queue
/// for the GIL), or vectorised f(t, X, U) → dX with one column per run (X (n, k), U (m, k); scipy's
/// `vectorized` convention), called once per stage for the whole batch. The same for its own
/// output h(t, x) → y or h(t, X) → Y.
struct PyDynamics {
    func: Py<PyAny>,
    output: Option<Py<PyAny>>,
    vectorized: bool,
    n: usize,
    m: usize,
    q: usize,
}

/// Rows of `rows`-long entries, run after run, as an (rows, k) array: one column per run.
fn columns<'py>(py: Python<'py>, v: &[f64], rows: usize) -> Bound<'py, numpy::PyArray2<f64>> {
    let k = v.len() / rows;
    numpy::ndarray::Array2::from_shape_fn((rows, k), |(i, j)| v[j * rows + i]).into_pyarray(py)
}

impl PyDynamics {
    /// `func` at (t, xs[, us]) into `out` (`width` entries per run).
    fn call(
        &self,
        func: &Py<PyAny>,
        t: f64,
        xs: &[f64],
        us: Option<&[f64]>,
        width: usize,
        out: &mut [f64],
    ) -> Result<(), tpkit::core::ModelError> {
        Python::attach(|py| self.call_with(py, func, t, xs, us, width, out))
    }
    #[allow(clippy::too_many_arguments)]
    fn call_with(
        &self,
        py: Python<'_>,
        func: &Py<PyAny>,
        t: f64,
        xs: &[f64],
        us: Option<&[f64]>,
        width: usize,
        out: &mut [f64],
    ) -> Result<(), tpkit::core::ModelError> {
        let f = func.bind(py);
        let err = |e: PyErr| Box::new(e) as tpkit::core::ModelError;
        let n = self.n;
        if self.vectorized {
            let k = xs.len() / n;
            let r = match us {
                Some(us) => f.call1((t, columns(py, xs, n), columns(py, us, self.m))),
                None => f.call1((t, columns(py, xs, n))),
            }
            .map_err(err)?;
            let mut by_row = vec![0.0; width * k];
            crate::model::copy_result(py, r, &[width, k], &mut by_row)?;
            for (j, o) in out.chunks_exact_mut(width).enumerate() {
                for (i, v) in o.iter_mut().enumerate() {
                    *v = by_row[i * k + j];
                }
            }
            return Ok(());
        }
        for (j, (x, o)) in xs.chunks_exact(n).zip(out.chunks_exact_mut(width)).enumerate() {
            let r = match us {
                Some(us) => f.call1((t, vector(py, x), vector(py, &us[j * self.m..(j + 1) * self.m]))),
                None => f.call1((t, vector(py, x))),
            }
            .map_err(err)?;
            crate::model::copy_result(py, r, &[width], o)?;
        }
        Ok(())
    }
}

impl tpkit::sim::BatchDynamics for PyDynamics {
    fn n_states(&self) -> usize {
        self.n
    }
    fn n_inputs(&self) -> usize {
        self.m
    }
    fn rhs_batch(&self, t: f64, xs: &[f64], us: &[f64], dxs: &mut [f64]) -> Result<(), tpkit::core::ModelError> {
        self.call(&self.func, t, xs, Some(us), self.n, dxs)
    }
    fn output_batch(&self, t: f64, xs: &[f64], ys: &mut [f64]) -> Result<bool, tpkit::core::ModelError> {
        let Some(h) = &self.output else { return Ok(false) };
        self.call(h, t, xs, None, self.q, ys)?;
        Ok(true)
    }
}

/// A Python callable t → vector (or a constant vector) as a loop signal.
fn signal<'a>(obj: Option<Bound<'_, PyAny>>, len: usize, what: &'static str) -> PyResult<Option<Box<tpkit::sim::SignalFn<'a>>>> {
    let Some(obj) = obj else { return Ok(None) };
    if obj.is_callable() {
        let f: Py<PyAny> = obj.unbind();
        return Ok(Some(Box::new(move |t: f64, out: &mut [f64]| {
            Python::attach(|py| {
                let r = f.bind(py).call1((t,)).map_err(|e| Box::new(e) as tpkit::core::ModelError)?;
                crate::model::copy_result(py, r, &[len], out)
            })
        })));
    }
    let v: Vec<f64> = obj
        .extract()
        .map_err(|_| tpkit_error(obj.py(), "InvalidInputError", &format!("{what} must be a callable t -> array or a constant array")))?;
    if v.len() != len || v.iter().any(|x| !x.is_finite()) {
        return Err(tpkit_error(obj.py(), "ShapeError", &format!("{what} must have {len} finite entries, got {v:?}")));
    }
    Ok(Some(Box::new(move |_t: f64, out: &mut [f64]| {
        out.copy_from_slice(&v);
        Ok(())
    })))
}

/// The loop's inputs from Python, shared by [`simulate`] and [`simulate_batch`].
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
pub struct LoopArgs<'py> {
    plant: Bound<'py, PyAny>,
    f: PyReadonlyArray3<'py, f64>,
    k: PyReadonlyArray3<'py, f64>,
    c: numpy::PyReadonlyArray2<'py, f64>,
    t_final: f64,
    dt: f64,
    scheduling: String,
    param_states: Vec<Option<usize>>,
    param_values: Vec<f64>,
    schedule_fn: Option<Bound<'py, PyAny>>,
    x0_estimate: Option<Vec<f64>>,
    saturation: Option<Vec<(f64, f64)>>,
    disturbance: Option<Bound<'py, PyAny>>,
    noise: Option<Bound<'py, PyAny>>,
    stop_outside_domain: bool,
    record_every: usize,
    divergence_bound: f64,
    vectorized: bool,
    method: String,
    weight_update: String,
    output: Option<Bound<'py, PyAny>>,
}

/// The plant of a loop as the native code runs it.
struct Native<'a> {
    plant: tpkit::sim::LoopPlant<'a>,
    /// The built-in wing, when the plant is it (the fixed-size loop can run it).
    wing: Option<&'a WingPlant>,
}

/// Builds the plant, the loop and its settings from `args` and runs `body` on them natively.
fn with_loop<R: Send>(
    py: Python<'_>,
    tp: &PyTpModel,
    args: LoopArgs<'_>,
    body: impl FnOnce(Native<'_>, &tpkit::sim::LoopSpec<'_>, &tpkit::sim::LoopSettings) -> tpkit::Result<R> + Send,
) -> PyResult<R> {
    use tpkit::sim::{LoopSettings, LoopSpec, ParamSource, QlpvPlant, Schedule};
    let gains = tpkit::core::Gains::from_rows(&nested(&args.f), &nested(&args.k)).map_err(|e| to_py(py, e.into()))?;
    let (n, m, q) = gains.sizes();
    let ca = args.c.as_array();
    let cm = faer::Mat::from_fn(ca.nrows(), ca.ncols(), |i, j| ca[[i, j]]);
    let sources: Vec<ParamSource> =
        args.param_states.iter().zip(&args.param_values).map(|(s, v)| s.map_or(ParamSource::Constant(*v), ParamSource::State)).collect();
    let schedule = match (args.scheduling.as_str(), args.schedule_fn) {
        ("custom", Some(func)) => {
            let func: Py<PyAny> = func.unbind();
            let np = tp.tp.grid().dim();
            Schedule::Custom {
                nparams: np,
                rule: Box::new(move |t: f64, x: &[f64], xh: &[f64], p: &mut [f64]| {
                    Python::attach(|py| {
                        let r =
                            func.bind(py).call1((t, vector(py, x), vector(py, xh))).map_err(|e| Box::new(e) as tpkit::core::ModelError)?;
                        crate::model::copy_result(py, r, &[np], p)
                    })
                }),
            }
        }
        (name, _) => match option::<Scheduling>(py, name)? {
            Scheduling::TrueState => Schedule::TrueState(sources.clone()),
            Scheduling::Estimated => Schedule::Estimated(sources.clone()),
        },
    };
    let spec = LoopSpec {
        model: &tp.tp,
        c: cm,
        gains: &gains,
        schedule,
        saturation: args.saturation,
        disturbance: signal(args.disturbance, m, "disturbance")?,
        noise: signal(args.noise, q, "noise")?,
    };
    let settings = LoopSettings {
        dt: args.dt,
        t_final: args.t_final,
        record_every: args.record_every,
        divergence_bound: args.divergence_bound,
        stop_outside_domain: args.stop_outside_domain,
        initial_estimate: args.x0_estimate,
        integrator: option::<tpkit::sim::Integrator>(py, &args.method)?,
        weight_update: option::<tpkit::sim::WeightUpdate>(py, &args.weight_update)?,
    };
    let plant = args.plant;
    if args.vectorized && !plant.is_callable() {
        return Err(tpkit_error(py, "InvalidInputError", "vectorized=True needs a plant callable f(t, X, U) -> dX"));
    }
    if args.output.is_some() && !plant.is_callable() {
        return Err(tpkit_error(py, "InvalidInputError", "output= needs a plant callable (a built-in plant measures y = C x)"));
    }
    let output = match args.output {
        Some(h) if !h.is_callable() => return Err(tpkit_error(py, "InvalidInputError", "output must be a callable h(t, x) -> y")),
        h => h.map(Bound::unbind),
    };
    if let Ok(p) = plant.cast::<PyPlant>() {
        let w = p.get().wing.clone();
        native(py, || body(Native { plant: tpkit::sim::LoopPlant::PointWise(&w), wing: Some(&w) }, &spec, &settings))
    } else if plant.extract::<String>().is_ok_and(|s| s == "qlpv") {
        let handle = tp.model.as_ref().ok_or_else(|| {
            tpkit_error(
                py,
                "InvalidInputError",
                "plant='qlpv' needs the TP model's original qLPV model (this one has none): pass a plant callable",
            )
        })?;
        let model = handle.as_model();
        let qp = QlpvPlant::new(model.as_ref(), n, sources).map_err(|e| to_py(py, e.into()))?;
        native(py, || body(Native { plant: tpkit::sim::LoopPlant::PointWise(&qp), wing: None }, &spec, &settings))
    } else if plant.is_callable() {
        let dynamics = PyDynamics { func: plant.unbind(), output, vectorized: args.vectorized, n, m, q };
        native(py, || body(Native { plant: tpkit::sim::LoopPlant::Vectorized(&dynamics), wing: None }, &spec, &settings))
    } else {
        Err(tpkit_error(py, "InvalidInputError", "plant must be a callable f(t, x, u) -> dx, a tpkit plant, or 'qlpv'"))
    }
}

/// The built-in wing, when the loop of compile-time sizes can run `spec` with it: the same
/// records to rounding (tests/generic_loop.rs), about 1.5× faster.
fn fixed_wing<'a>(native: &Native<'a>, spec: &tpkit::sim::LoopSpec<'_>, settings: &tpkit::sim::LoopSettings) -> Option<&'a WingPlant> {
    native.wing.filter(|_| spec.gains.sizes() == (4, 1, 2) && tpkit::sim::fixed_size_obstacle(spec, settings).is_none())
}

/// The generic closed loop (see `tpkit.simulate`).
#[pyfunction]
pub fn simulate(py: Python<'_>, tp: PyRef<'_, PyTpModel>, x0: Vec<f64>, args: LoopArgs<'_>) -> PyResult<PyResponse> {
    with_loop(py, &tp, args, |native, spec, settings| match fixed_wing(&native, spec, settings) {
        Some(w) => {
            let rhs = |t: f64, x: &nalgebra::Vector4<f64>, u: &nalgebra::Vector1<f64>| tpkit::sim::Plant::<4, 1, 2>::rhs(w, t, x, u);
            Ok(tpkit::sim::simulate_loop_fixed::<4, 1, 2>(&rhs, spec, &x0, settings)?)
        }
        None => Ok(native.plant.simulate(spec, &x0, settings)?),
    })
    .map(PyResponse)
}

/// One run of a batch: (status, stopped at, final state, peak |x| per state, peak |u| per input,
/// time outside Ω, the response when kept).
type BatchTuple = (&'static str, Option<f64>, Vec<f64>, Vec<f64>, Vec<f64>, f64, Option<PyResponse>);

/// The generic closed loop from many initial states in parallel (see `tpkit.simulate_batch`).
#[pyfunction]
#[pyo3(signature = (tp, x0s, keep_trajectories, args, progress=None))]
pub fn simulate_batch(
    py: Python<'_>,
    tp: PyRef<'_, PyTpModel>,
    x0s: Vec<Vec<f64>>,
    keep_trajectories: bool,
    args: LoopArgs<'_>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Vec<BatchTuple>> {
    let runs = with_loop(py, &tp, args, |native, spec, settings| {
        let fixed =
            fixed_wing(&native, spec, settings).filter(|_| tpkit::sim::fixed_batch_obstacle(spec, settings, keep_trajectories).is_none());
        crate::core::with_reporter(progress, || match fixed {
            Some(w) => {
                let rhs = |t: f64, x: &nalgebra::Vector4<f64>, u: &nalgebra::Vector1<f64>| tpkit::sim::Plant::<4, 1, 2>::rhs(w, t, x, u);
                Ok(tpkit::sim::simulate_batch_fixed::<4, 1, 2>(&rhs, spec, &x0s, settings, keep_trajectories)?)
            }
            None => Ok(native.plant.simulate_batch(spec, &x0s, settings, keep_trajectories)?),
        })
    })?;
    Ok(runs
        .into_iter()
        .map(|b| {
            (
                b.status.name(),
                b.status.stopped_at(),
                b.final_state,
                b.peak_state,
                b.peak_input,
                b.time_outside_domain,
                b.response.map(PyResponse),
            )
        })
        .collect())
}

/// The certified-against-observed map of a slice of initial states (see `tpkit.stability_region`).
#[pyclass(name = "RegionMap", module = "tpkit._tpkit", frozen)]
pub struct PyRegionMap(tpkit::studies::region::RegionMap);

#[pymethods]
impl PyRegionMap {
    /// The state index of each slice axis.
    #[getter]
    fn states(&self) -> (usize, usize) {
        (self.0.axes[0].state, self.0.axes[1].state)
    }
    /// The values along axis 0 (n0,).
    #[getter]
    fn values0<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.0.values[0])
    }
    /// The values along axis 1 (n1,).
    #[getter]
    fn values1<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.0.values[1])
    }
    /// The observed outcome per point, axis 1 fastest (n0 · n1,).
    #[getter]
    fn observed(&self) -> Vec<&'static str> {
        use tpkit::core::OptionName;
        self.0.observed.iter().map(|o| o.name()).collect()
    }
    /// zᵀX⁻¹z per point (NaN without a certificate).
    #[getter]
    fn level<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.0.level.iter().map(|l| l.unwrap_or(f64::NAN)).collect::<Vec<_>>())
    }
    /// Time p spent outside Omega per point, s.
    #[getter]
    fn time_outside_domain<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.0.time_outside_domain)
    }
    /// The certificate's status name.
    #[getter]
    fn certificate(&self) -> &'static str {
        self.0.certificate.name()
    }
    /// The certificate's X (2n, 2n) over z = (x, x - x_hat).
    #[getter]
    fn certificate_matrix<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        crate::convert::mat(py, &self.0.certificate_matrix)
    }
    /// The largest t with X >= t R.
    #[getter]
    fn reference_scale(&self) -> f64 {
        self.0.reference_scale
    }
    /// The certified share of the slice's corners.
    #[getter]
    fn corner_scale(&self) -> f64 {
        self.0.corner_scale
    }
    /// The certified boundary on the slice (k, 2); empty when not a quadratic form.
    #[getter]
    fn boundary<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let b = &self.0.certified_boundary;
        numpy::ndarray::Array2::from_shape_fn((b.len(), 2), |(i, j)| if j == 0 { b[i].0 } else { b[i].1 }).into_pyarray(py)
    }
    /// (points, certified, converged, certified but not converged).
    #[getter]
    fn counts(&self) -> (usize, usize, usize, usize) {
        let c = self.0.counts;
        (c.points, c.certified, c.converged, c.certified_not_converged)
    }
}

/// One slice axis from Python: (state, lo, hi, points).
type AxisTuple = (usize, f64, f64, usize);

/// The certified and observed stability region over a slice (see `tpkit.stability_region`).
#[pyfunction]
#[pyo3(signature = (tp, axes, base, convergence, decay_rate, input_bound, args))]
#[allow(clippy::too_many_arguments)]
pub fn stability_region(
    py: Python<'_>,
    tp: PyRef<'_, PyTpModel>,
    axes: [AxisTuple; 2],
    base: Option<Vec<f64>>,
    convergence: f64,
    decay_rate: f64,
    input_bound: Option<Vec<f64>>,
    args: LoopArgs<'_>,
) -> PyResult<PyRegionMap> {
    use tpkit::studies::region::{RegionSettings, SliceAxis, stability_region};
    let settings = RegionSettings {
        axes: axes.map(|(state, lo, hi, points)| SliceAxis { state, range: (lo, hi), points }),
        base,
        convergence,
        invariant: tpkit::lmi::InvariantSettings { decay_rate, input_bound, ..Default::default() },
    };
    with_loop(py, &tp, args, |Native { plant, .. }, spec, ls| stability_region(plant, spec, ls, &settings)).map(PyRegionMap)
}
