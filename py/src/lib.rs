//! Python bindings of tpkit: the private native module `tpkit._tpkit`. The public, documented
//! API is the pure-Python layer in `python/tpkit/` (shape checks, numpy conversions, names).

mod errors;
mod model;

use errors::{native, to_py};
use faer::Mat;
use model::{ModelHandle, PyModel};
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArray1, PyArrayDyn, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use tpkit::core::hull::{HullKind, HullSettings, convex_hull, hull};
use tpkit::core::{
    Domain, Grid, HosvdSettings, MaskSource, OutOfDomain, RankSelection, Spacing, TpModel, TransformReport, TransformSettings, accuracy,
    tp_transform,
};
use tpkit::lmi::{ControllerObjective, ControllerSettings, ObserverObjective, ObserverSettings, PolytopicSystem};

fn json<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let s = serde_json::to_string(v).map_err(|e| errors::tpkit_error(py, "TpkitError", &e.to_string()))?;
    py.import("json")?.call_method1("loads", (s,))
}

/// A TP model: core tensor of vertex systems and discretised weights (paper eq. 7).
#[pyclass(name = "TPModel", module = "tpkit._tpkit")]
pub struct PyTpModel {
    pub(crate) tp: TpModel,
    pub(crate) model: Option<ModelHandle>,
    pub(crate) report: Option<TransformReport>,
    pub(crate) hull_report: Option<Vec<tpkit::core::hull::HullDiagnostics>>,
}

fn mat_to_py<'py>(py: Python<'py>, m: &Mat<f64>) -> Bound<'py, PyArrayDyn<f64>> {
    let a = ArrayD::from_shape_fn(IxDyn(&[m.nrows(), m.ncols()]), |i| m[(i[0], i[1])]);
    a.into_pyarray(py)
}

impl PyTpModel {
    /// A mode index from Python: in 0..N, else a ShapeError naming it (not an OverflowError).
    fn mode(&self, py: Python<'_>, n: i64) -> PyResult<usize> {
        let dim = self.tp.grid().dim();
        usize::try_from(n)
            .ok()
            .filter(|&k| k < dim)
            .ok_or_else(|| errors::tpkit_error(py, "ShapeError", &format!("mode {n} out of range (N = {dim})")))
    }
}

#[pymethods]
impl PyTpModel {
    /// Weighting functions per mode (I₁, …, I_N).
    #[getter]
    fn ranks(&self) -> Vec<usize> {
        self.tp.ranks()
    }
    /// (rows, cols) of S(p).
    #[getter]
    fn shape(&self) -> (usize, usize) {
        self.tp.shape()
    }
    /// Number of vertex systems.
    #[getter]
    fn vertex_count(&self) -> usize {
        self.tp.vertex_count()
    }
    /// Core tensor, shape (I₁, …, I_N, rows, cols).
    #[getter]
    fn core<'py>(&self, py: Python<'py>) -> Bound<'py, PyArrayDyn<f64>> {
        let mut shape = self.tp.ranks();
        shape.push(self.tp.shape().0);
        shape.push(self.tp.shape().1);
        ArrayD::from_shape_vec(IxDyn(&shape), self.tp.core().to_vec()).expect("core shape").into_pyarray(py)
    }
    /// Vertex systems, shape (R, rows, cols), C order over the multi-index.
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArrayDyn<f64>> {
        let (r, c) = self.tp.shape();
        ArrayD::from_shape_vec(IxDyn(&[self.tp.vertex_count(), r, c]), self.tp.core().to_vec()).expect("shape").into_pyarray(py)
    }
    /// HOSVD singular values per mode (all computed ones), when the model came from `transform`.
    #[getter]
    fn singular_values<'py>(&self, py: Python<'py>) -> Option<Vec<Bound<'py, PyArray1<f64>>>> {
        self.report.as_ref().map(|r| r.singular_values.iter().map(|s| PyArray1::from_slice(py, s)).collect())
    }
    /// The transformation report as a dict (None for hulls of hulls).
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.report.as_ref().map(|r| json(py, r)).transpose()
    }
    /// Hull diagnostics per mode (None before a hull).
    #[getter]
    fn hull_report<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.hull_report.as_ref().map(|r| json(py, r)).transpose()
    }
    /// Discretised weighting matrix of mode n (Mₙ × Iₙ).
    fn weights<'py>(&self, py: Python<'py>, n: i64) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.mode(py, n)?;
        Ok(mat_to_py(py, self.tp.weights(n)))
    }
    /// Grid points of mode n.
    fn grid_points<'py>(&self, py: Python<'py>, n: i64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.mode(py, n)?;
        Ok(PyArray1::from_slice(py, self.tp.grid().axis(n).points()))
    }
    /// Per-mode weights at p (interpolated, or exact by eq. 10 from the original model).
    #[pyo3(signature = (p, exact=false, clamp=false))]
    fn weights_at(&self, py: Python<'_>, p: Vec<f64>, exact: bool, clamp: bool) -> PyResult<Vec<Vec<f64>>> {
        let ood = if clamp { OutOfDomain::Clamp } else { OutOfDomain::Error };
        if exact {
            let m = self.model.as_ref().ok_or_else(|| {
                errors::tpkit_error(py, "InvalidInputError", "exact weights need the original model (this TP model has none)")
            })?;
            let m = m.as_model();
            native(py, || self.tp.exact_weights(m.as_ref()).and_then(|e| e.at(&p, ood)).map_err(tpkit::Error::from))
        } else {
            self.tp.weights_at(&p, ood).map_err(|e| to_py(py, e.into()))
        }
    }
    /// S(p) (rows × cols) with interpolated or exact weights.
    #[pyo3(signature = (p, exact=false, clamp=false))]
    fn evaluate<'py>(&self, py: Python<'py>, p: Vec<f64>, exact: bool, clamp: bool) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let w = self.weights_at(py, p, exact, clamp)?;
        let (r, c) = self.tp.shape();
        let mut out = vec![0.0; r * c];
        self.tp.combine(&w, &mut out).map_err(|e| to_py(py, e.into()))?;
        Ok(ArrayD::from_shape_vec(IxDyn(&[r, c]), out).expect("shape").into_pyarray(py))
    }
    /// Vertex weights ∏ₙ wₙ(pₙ) at p (length R).
    #[pyo3(signature = (p, clamp=false))]
    fn vertex_weights(&self, py: Python<'_>, p: Vec<f64>, clamp: bool) -> PyResult<Vec<f64>> {
        let w = self.weights_at(py, p, false, clamp)?;
        Ok(self.tp.vertex_weights(&w))
    }
    /// Convex hull of every mode (`kinds`: one kind name, or a list with one per mode). Returns a
    /// new TPModel with `hull_report`.
    #[pyo3(signature = (kinds, seed=0))]
    fn hull(&self, py: Python<'_>, kinds: Bound<'_, PyAny>, seed: u64) -> PyResult<PyTpModel> {
        let kinds: Vec<String> = match kinds.extract::<String>() {
            Ok(one) => vec![one],
            Err(_) => kinds.extract()?,
        };
        let settings = kinds
            .iter()
            .map(|k| k.parse::<HullKind>().map(|kind| HullSettings { kind, seed, ..Default::default() }))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| to_py(py, e.into()))?;
        let (tp, diags) = native(py, || convex_hull(&self.tp, &settings).map_err(tpkit::Error::from))?;
        Ok(PyTpModel { tp, model: self.model.clone(), report: self.report.clone(), hull_report: Some(diags) })
    }
    /// Max and mean error against the original model on seeded random points (dict).
    #[pyo3(signature = (points=200, seed=1))]
    fn accuracy<'py>(&self, py: Python<'py>, points: usize, seed: u64) -> PyResult<Bound<'py, PyAny>> {
        let m = self
            .model
            .as_ref()
            .ok_or_else(|| errors::tpkit_error(py, "InvalidInputError", "accuracy needs the original model (this TP model has none)"))?;
        let m = m.as_model();
        let rep = native(py, || accuracy(m.as_ref(), &self.tp, points, seed).map_err(tpkit::Error::from))?;
        json(py, &rep)
    }
    fn __repr__(&self) -> String {
        format!("TPModel(ranks={:?}, shape={:?}, vertices={})", self.tp.ranks(), self.tp.shape(), self.tp.vertex_count())
    }
}

/// The TP model transformation of `model` on the grid (see `tpkit.transform`).
#[pyfunction]
#[pyo3(signature = (model, bounds, grid, *, shape, nparams, vectorized=false, ranks=None, tol=None, mask="auto", accuracy_points=200, seed=1, max_samples=Some(1_000_000_000)))]
#[allow(clippy::too_many_arguments)]
fn transform(
    py: Python<'_>,
    model: Bound<'_, PyAny>,
    bounds: Vec<(f64, f64)>,
    grid: Vec<Vec<f64>>,
    shape: (usize, usize),
    nparams: usize,
    vectorized: bool,
    ranks: Option<Vec<usize>>,
    tol: Option<f64>,
    mask: &str,
    accuracy_points: usize,
    seed: u64,
    max_samples: Option<u64>,
) -> PyResult<PyTpModel> {
    let handle = ModelHandle::from_py(&model, nparams, shape, vectorized)?;
    let omega = Domain::new(&bounds).map_err(|e| to_py(py, e.into()))?;
    let spacings: Vec<Spacing> = grid.into_iter().map(Spacing::Custom).collect();
    let grid = Grid::new(&omega, &spacings).map_err(|e| to_py(py, e.into()))?;
    let rank_sel = match (ranks, tol) {
        (Some(_), Some(_)) => return Err(errors::tpkit_error(py, "InvalidInputError", "give ranks or tol, not both")),
        (Some(r), None) => RankSelection::Cap(r),
        (None, Some(t)) => RankSelection::Relative(t),
        (None, None) => RankSelection::Exact,
    };
    let mask = match mask {
        "auto" => MaskSource::default(),
        "model" => MaskSource::Model,
        "none" => MaskSource::None,
        other => {
            return Err(errors::tpkit_error(py, "InvalidInputError", &format!("mask must be 'auto', 'model' or 'none', got {other:?}")));
        }
    };
    let settings = TransformSettings {
        hosvd: HosvdSettings { ranks: rank_sel, mask, max_samples: max_samples.unwrap_or(u64::MAX), ..Default::default() },
        accuracy_points,
        seed,
    };
    let (tp, rep) = {
        let m = handle.as_model();
        native(py, || tp_transform(m.as_ref(), &grid, &settings).map_err(tpkit::Error::from))?
    };
    Ok(PyTpModel { tp, model: Some(handle), report: Some(rep), hull_report: None })
}

/// (W, T, diagnostics) of [`hull_weights`].
type HullWeights<'py> = (Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyAny>);

/// Hull of a bare weighting matrix U (M × r): returns (W, T, diagnostics).
#[pyfunction]
#[pyo3(signature = (u, kind, seed=0))]
fn hull_weights<'py>(py: Python<'py>, u: PyReadonlyArray2<'py, f64>, kind: &str, seed: u64) -> PyResult<HullWeights<'py>> {
    let a = u.as_array();
    let m = Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[[i, j]]);
    let kind = kind.parse::<HullKind>().map_err(|e| to_py(py, e.into()))?;
    let s = HullSettings { kind, seed, ..Default::default() };
    let h = native(py, || hull(m.as_ref(), &s).map_err(tpkit::Error::from))?;
    Ok((mat_to_py(py, &h.w), mat_to_py(py, &h.t), json(py, &h.diagnostics)?))
}

fn stack(a: &PyReadonlyArray3<'_, f64>) -> Vec<Mat<f64>> {
    let v = a.as_array();
    (0..v.shape()[0]).map(|r| Mat::from_fn(v.shape()[1], v.shape()[2], |i, j| v[[r, i, j]])).collect()
}

/// The controller and observer objectives from their Python spellings.
fn objectives(py: Python<'_>, objective: &str, observer_objective: &str) -> PyResult<(ControllerObjective, ObserverObjective)> {
    let invalid = |msg: String| errors::tpkit_error(py, "InvalidInputError", &msg);
    let c = match objective {
        "min_input" => ControllerObjective::MinInputBound,
        "feasibility" => ControllerObjective::Feasibility,
        o => return Err(invalid(format!("objective must be 'min_input' or 'feasibility', got {o:?}"))),
    };
    let o = match observer_objective {
        "min_gain" => ObserverObjective::MinGain,
        "feasibility" => ObserverObjective::Feasibility,
        o => return Err(invalid(format!("observer_objective must be 'min_gain' or 'feasibility', got {o:?}"))),
    };
    Ok((c, o))
}

/// The largest decay rate of a design on vertex systems and the verified design at it (dict).
#[pyfunction]
#[pyo3(signature = (a, b, c, *, design="output_feedback", objective="feasibility", initial_state_bound=None, observer_objective="min_gain", observer_factor=3.0, pairs=true, tol=1e-3, max_rate=1e3, method="margin", scaling=true))]
#[allow(clippy::too_many_arguments)]
fn decay_search<'py>(
    py: Python<'py>,
    a: PyReadonlyArray3<'py, f64>,
    b: PyReadonlyArray3<'py, f64>,
    c: PyReadonlyArray3<'py, f64>,
    design: &str,
    objective: &str,
    initial_state_bound: Option<f64>,
    observer_objective: &str,
    observer_factor: f64,
    pairs: bool,
    tol: f64,
    max_rate: f64,
    method: &str,
    scaling: bool,
) -> PyResult<Bound<'py, PyAny>> {
    use tpkit::lmi::{DecaySearchSettings, DecayTarget, SearchMethod};
    let sys = PolytopicSystem::new(stack(&a), stack(&b), stack(&c)).map_err(|e| to_py(py, e.into()))?;
    let invalid = |msg: String| errors::tpkit_error(py, "InvalidInputError", &msg);
    let (objective, observer_objective) = objectives(py, objective, observer_objective)?;
    let method = match method {
        "margin" => SearchMethod::Margin,
        "bisection" => SearchMethod::Bisection,
        m => return Err(invalid(format!("method must be 'margin' or 'bisection', got {m:?}"))),
    };
    let phi = match (objective, initial_state_bound) {
        (ControllerObjective::MinInputBound, None) => Some(1.0),
        (_, p) => p,
    };
    let scaling = if scaling { tpkit::lmi::Scaling::Auto } else { tpkit::lmi::Scaling::Off };
    let cs = ControllerSettings { objective, initial_state_bound: phi, pairs, scaling: scaling.clone(), ..Default::default() };
    let os = ObserverSettings { objective: observer_objective, pairs, scaling, ..Default::default() };
    let target = match design {
        "state_feedback" => DecayTarget::StateFeedback(cs),
        "observer" => DecayTarget::Observer(os),
        "output_feedback" => DecayTarget::OutputFeedback { controller: cs, observer: os, observer_factor },
        d => return Err(invalid(format!("design must be 'state_feedback', 'observer' or 'output_feedback', got {d:?}"))),
    };
    let settings = DecaySearchSettings { tol, max_rate, method, ..Default::default() };
    let out = native(py, || -> tpkit::Result<serde_json::Value> {
        Ok(serde_json::to_value(tpkit::lmi::max_decay_rate(&sys, &target, &settings)?).expect("serialisable"))
    })?;
    json(py, &out)
}

/// Theorem 1 (controller + observer) on vertex systems A (R,n,n), B (R,n,m), C (R,q,n); returns
/// the design as a dict (JSON-shaped) for the Python layer.
#[pyfunction]
#[pyo3(signature = (a, b, c, decay_rate, observer_decay_rate, *, objective="min_input", initial_state_bound=None, input_bound=None, output_bound=None, observer_objective="min_gain", pairs=true, strict_margin=0.0, which="both", scaling=true))]
#[allow(clippy::too_many_arguments)]
fn synthesize<'py>(
    py: Python<'py>,
    a: PyReadonlyArray3<'py, f64>,
    b: PyReadonlyArray3<'py, f64>,
    c: PyReadonlyArray3<'py, f64>,
    decay_rate: f64,
    observer_decay_rate: f64,
    objective: &str,
    initial_state_bound: Option<f64>,
    input_bound: Option<f64>,
    output_bound: Option<f64>,
    observer_objective: &str,
    pairs: bool,
    strict_margin: f64,
    which: &str,
    scaling: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let scaling = if scaling { tpkit::lmi::Scaling::Auto } else { tpkit::lmi::Scaling::Off };
    let sys = PolytopicSystem::new(stack(&a), stack(&b), stack(&c)).map_err(|e| to_py(py, e.into()))?;
    let (objective, observer_objective) = objectives(py, objective, observer_objective)?;
    let cs = ControllerSettings {
        decay_rate,
        objective,
        initial_state_bound,
        input_bound,
        output_bound,
        pairs,
        strict_margin,
        scaling: scaling.clone(),
        ..Default::default()
    };
    let os = ObserverSettings {
        decay_rate: observer_decay_rate,
        objective: observer_objective,
        pairs,
        strict_margin,
        scaling,
        ..Default::default()
    };
    let out = native(py, || -> tpkit::Result<serde_json::Value> {
        Ok(match which {
            "controller" => serde_json::to_value(tpkit::lmi::decay_state_feedback(&sys, &cs)?).expect("serialisable"),
            "observer" => serde_json::to_value(tpkit::lmi::decay_observer(&sys, &os)?).expect("serialisable"),
            _ => serde_json::to_value(tpkit::lmi::output_feedback(&sys, &cs, &os)?).expect("serialisable"),
        })
    })?;
    json(py, &out)
}

/// Closed-loop simulation of the wing under a TP controller/observer (dict of arrays' lists).
#[pyfunction]
#[pyo3(signature = (tp, f, k, *, speed, x0, params_json, t_final=5.0, dt=1e-4, scheduling="true_state", true_sign=false, x0_estimate=None, record_every=10))]
#[allow(clippy::too_many_arguments)]
fn simulate_wing<'py>(
    py: Python<'py>,
    tp: &PyTpModel,
    f: Vec<Vec<Vec<f64>>>,
    k: Vec<Vec<Vec<f64>>>,
    speed: f64,
    x0: Vec<f64>,
    params_json: &str,
    t_final: f64,
    dt: f64,
    scheduling: &str,
    true_sign: bool,
    x0_estimate: Option<Vec<f64>>,
    record_every: usize,
) -> PyResult<Bound<'py, PyAny>> {
    use tpkit::sim::{AeroelasticWing, ObserverController, Scheduling, SignModel, SimSettings, WingParams, WingPlant, simulate};
    let params: WingParams = serde_json::from_str(params_json).map_err(|e| errors::tpkit_error(py, "InvalidInputError", &e.to_string()))?;
    let scheduling = match scheduling {
        "true_state" => Scheduling::TrueState,
        "estimated" => Scheduling::Estimated,
        s => {
            return Err(errors::tpkit_error(
                py,
                "InvalidInputError",
                &format!("scheduling must be 'true_state' or 'estimated', got {s:?}"),
            ));
        }
    };
    let plant =
        WingPlant { wing: AeroelasticWing { params, plant_sign: if true_sign { SignModel::True } else { SignModel::Smooth } }, speed };
    let c: Vec<Vec<f64>> = AeroelasticWing::c_matrix().iter().map(|r| r.to_vec()).collect();
    let settings = SimSettings { dt, t_final, scheduling, record_every, initial_estimate: x0_estimate, ..Default::default() };
    let resp = native(py, || -> tpkit::Result<tpkit::sim::Response> {
        let mut ctrl = ObserverController::<4, 1, 2>::new(&tp.tp, Some(&c), &f, &k)?;
        Ok(simulate(&plant, &mut ctrl, &x0, &settings)?)
    })?;
    json(py, &resp)
}

/// Settling time, overshoot, oscillations of y(t) regulated to 0 (dict).
#[pyfunction]
#[pyo3(signature = (t, y, settling_band=0.02))]
fn signal_metrics<'py>(py: Python<'py>, t: Vec<f64>, y: Vec<f64>, settling_band: f64) -> PyResult<Bound<'py, PyAny>> {
    if t.len() != y.len() || t.is_empty() {
        return Err(errors::tpkit_error(
            py,
            "ShapeError",
            &format!("t and y must have the same non-zero length, got {} and {}", t.len(), y.len()),
        ));
    }
    let m = tpkit::sim::signal_metrics(&t, &y, &tpkit::sim::MetricSettings { settling_band }).map_err(|e| to_py(py, e.into()))?;
    json(py, &m)
}

/// The whole wing study (the CLI's `tpkit wing`); settings as JSON (partial allowed), returns the
/// report dict.
#[pyfunction]
fn wing_study<'py>(py: Python<'py>, settings_json: &str) -> PyResult<Bound<'py, PyAny>> {
    let mut base = serde_json::to_value(tpkit::study::WingStudySettings::default()).expect("serialisable");
    let patch: serde_json::Value =
        serde_json::from_str(settings_json).map_err(|e| errors::tpkit_error(py, "InvalidInputError", &e.to_string()))?;
    if let (Some(b), Some(p)) = (base.as_object_mut(), patch.as_object()) {
        for (k, v) in p {
            if !b.contains_key(k) {
                return Err(errors::tpkit_error(py, "InvalidInputError", &format!("unknown wing_study setting `{k}`")));
            }
            // Hull kinds in the spelling of the rest of the API ("cno", "box", …).
            let v = match (k.as_str(), v) {
                ("hull", serde_json::Value::String(name)) => {
                    let kind = name.parse::<HullKind>().map_err(|e| to_py(py, e.into()))?;
                    serde_json::to_value(kind).expect("serialisable")
                }
                _ => v.clone(),
            };
            b.insert(k.clone(), v);
        }
    }
    let s: tpkit::study::WingStudySettings =
        serde_json::from_value(base).map_err(|e| errors::tpkit_error(py, "InvalidInputError", &e.to_string()))?;
    let rep = native(py, || tpkit::study::run_wing_study(&s, &mut |_, _| {}).map(|(r, _)| r))?;
    json(py, &rep)
}

/// Default wing parameters (set "a" or "b") as a dict.
#[pyfunction]
#[pyo3(signature = (set="a"))]
fn wing_params<'py>(py: Python<'py>, set: &str) -> PyResult<Bound<'py, PyAny>> {
    let p = match set {
        "a" | "A" => tpkit::sim::WingParams::set_a(),
        "b" | "B" => tpkit::sim::WingParams::set_b(),
        s => return Err(errors::tpkit_error(py, "InvalidInputError", &format!("parameter set must be 'a' or 'b', got {s:?}"))),
    };
    json(py, &p)
}

#[pymodule]
fn _tpkit(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<PyTpModel>()?;
    m.add_class::<PyModel>()?;
    m.add_function(wrap_pyfunction!(transform, m)?)?;
    m.add_function(wrap_pyfunction!(hull_weights, m)?)?;
    m.add_function(wrap_pyfunction!(synthesize, m)?)?;
    m.add_function(wrap_pyfunction!(decay_search, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_wing, m)?)?;
    m.add_function(wrap_pyfunction!(signal_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(wing_study, m)?)?;
    m.add_function(wrap_pyfunction!(wing_params, m)?)?;
    m.add_function(wrap_pyfunction!(model::builtin_model, m)?)?;
    Ok(())
}
