//! Simulation across the boundary: the wing's closed loop, typed responses (NaN stays NaN) and
//! response metrics.

use crate::convert::{nested, option, patched, rows, vector};
use crate::core::PyTpModel;
use crate::errors::{native, to_py, tpkit_error};
use numpy::{PyArray1, PyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tpkit::sim::{
    AeroelasticWing, ObserverController, Response, Scheduling, SignModel, SimSettings, SimStatus, WingParams, WingPlant, simulate,
};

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
    fn states<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows(py, &self.0.states)
    }
    /// Observer estimates (n, states).
    #[getter]
    fn estimates<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows(py, &self.0.estimates)
    }
    /// Inputs (n, inputs).
    #[getter]
    fn inputs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows(py, &self.0.inputs)
    }
    /// Measured outputs (n, outputs).
    #[getter]
    fn outputs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows(py, &self.0.outputs)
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

/// Closed-loop simulation of the wing under a TP controller/observer with gains F (R, m, n) and
/// K (R, n, q) in `tp`'s vertex order.
#[pyfunction]
#[pyo3(signature = (tp, f, k, *, speed, x0, params, set, t_final, dt, scheduling, plant_sign, x0_estimate, record_every))]
#[allow(clippy::too_many_arguments)]
pub fn simulate_wing(
    py: Python<'_>,
    tp: &PyTpModel,
    f: PyReadonlyArray3<'_, f64>,
    k: PyReadonlyArray3<'_, f64>,
    speed: f64,
    x0: Vec<f64>,
    params: Option<Bound<'_, PyDict>>,
    set: &str,
    t_final: f64,
    dt: f64,
    scheduling: &str,
    plant_sign: &str,
    x0_estimate: Option<Vec<f64>>,
    record_every: usize,
) -> PyResult<PyResponse> {
    let params = wing_params_of(py, set, params.as_ref())?;
    let scheduling = option::<Scheduling>(py, scheduling)?;
    let plant = WingPlant { wing: AeroelasticWing { params, plant_sign: option::<SignModel>(py, plant_sign)? }, speed };
    let c: Vec<Vec<f64>> = AeroelasticWing::c_matrix().iter().map(|r| r.to_vec()).collect();
    let (f, k) = (nested(&f), nested(&k));
    let settings = SimSettings { dt, t_final, scheduling, record_every, initial_estimate: x0_estimate, ..Default::default() };
    let resp = native(py, || -> tpkit::Result<Response> {
        let mut ctrl = ObserverController::<4, 1, 2>::new(&tp.tp, Some(&c), &f, &k)?;
        Ok(simulate(&plant, &mut ctrl, &x0, &settings)?)
    })?;
    Ok(PyResponse(resp))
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
