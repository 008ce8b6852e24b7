//! H∞ and H2 designs across the boundary (tp_lmi::performance): typed results with arrays.

use crate::convert::{mat, mats, stack};
use crate::errors::{native, to_py, tpkit_error};
use faer::Mat;
use numpy::{PyArray2, PyArray3, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use tpkit::lmi::{PerformanceChannels, PerformanceDesign, PerformanceSettings, PolytopicSystem};

/// An H∞ / H2 design or analysis as Rust computed it.
#[pyclass(name = "PerformanceDesign", module = "tpkit._tpkit", frozen)]
pub struct PyPerformanceDesign(PerformanceDesign);

#[pymethods]
impl PyPerformanceDesign {
    /// The status name (see `tpkit.LmiStatus`).
    #[getter]
    fn status(&self) -> &'static str {
        self.0.status.name()
    }
    /// γ (H∞) or the H2 bound, None when not feasible.
    #[getter]
    fn bound(&self) -> Option<f64> {
        self.0.bound.is_finite().then_some(self.0.bound)
    }
    /// The gains F_r (R, m, n), when feasible.
    #[getter]
    fn gains<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray3<f64>>> {
        self.0.gains.as_ref().map(|g| {
            let nested: Vec<Vec<Vec<f64>>> =
                g.iter().map(|m| (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect()).collect()).collect();
            stack(py, &nested)
        })
    }
    /// The Lyapunov matrix X = P⁻¹, when feasible.
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.0.x.as_ref().map(|x| mat(py, x))
    }
    /// Clarabel's own status.
    #[getter]
    fn solver_status(&self) -> String {
        self.0.solution.solver_status.clone()
    }
    /// Clarabel's solve time, s.
    #[getter]
    fn solve_time(&self) -> f64 {
        self.0.solution.solve_time
    }
}

/// The H∞ / H2 designs and analyses on vertex systems A (R,n,n), B (R,n,m), C (R,q,n):
/// `kind` is "hinf", "h2", "hinf_analysis" (gains `f`) or "hinf_loop" (gains `f`, `k`).
#[pyfunction]
#[pyo3(signature = (a, b, c, *, kind, bw, cz, dzu, dzw, q, r, f, k, pairs, relaxation, scaling_on))]
#[allow(clippy::too_many_arguments)]
pub fn performance<'py>(
    py: Python<'py>,
    a: PyReadonlyArray3<'py, f64>,
    b: PyReadonlyArray3<'py, f64>,
    c: PyReadonlyArray3<'py, f64>,
    kind: &str,
    bw: PyReadonlyArray3<'py, f64>,
    cz: Option<PyReadonlyArray3<'py, f64>>,
    dzu: Option<PyReadonlyArray3<'py, f64>>,
    dzw: Option<PyReadonlyArray3<'py, f64>>,
    q: Option<PyReadonlyArray2<'py, f64>>,
    r: Option<PyReadonlyArray2<'py, f64>>,
    f: Option<PyReadonlyArray3<'py, f64>>,
    k: Option<PyReadonlyArray3<'py, f64>>,
    pairs: bool,
    relaxation: &str,
    scaling_on: bool,
) -> PyResult<PyPerformanceDesign> {
    let relaxation = crate::convert::option::<tpkit::lmi::Relaxation>(py, relaxation)?;
    let sys = PolytopicSystem::new(mats(&a), mats(&b), mats(&c)).map_err(|e| to_py(py, e.into()))?;
    let bwm = mats(&bw);
    let channels = match (q, r, cz, dzu, dzw) {
        (Some(q), Some(r), None, None, None) => {
            let (qa, ra) = (q.as_array(), r.as_array());
            let qm = Mat::from_fn(qa.nrows(), qa.ncols(), |i, j| qa[[i, j]]);
            let rm = Mat::from_fn(ra.nrows(), ra.ncols(), |i, j| ra[[i, j]]);
            let bw0 = bwm.first().cloned().unwrap_or_else(|| Mat::zeros(0, 0));
            PerformanceChannels::quadratic_cost(&sys, qm.as_ref(), rm.as_ref(), bw0)
        }
        (None, None, Some(cz), Some(dzu), Some(dzw)) => PerformanceChannels::new(&sys, bwm, mats(&cz), mats(&dzu), mats(&dzw)),
        _ => return Err(tpkit_error(py, "InvalidInputError", "give either Q and R, or the performance output (Cz, Dzu, Dzw)")),
    }
    .map_err(|e| to_py(py, e.into()))?;
    let s = PerformanceSettings { pairs, relaxation, scaling: scaling_on, ..Default::default() };
    let design = match kind {
        "hinf" => native(py, || Ok(tpkit::lmi::hinf_state_feedback(&sys, &channels, &s)?))?,
        "h2" => native(py, || Ok(tpkit::lmi::h2_state_feedback(&sys, &channels, &s)?))?,
        "hinf_analysis" | "hinf_loop" => {
            let f = f.ok_or_else(|| tpkit_error(py, "InvalidInputError", "an analysis needs the controller gains"))?;
            let fm = mats(&f);
            if kind == "hinf_analysis" {
                native(py, || Ok(tpkit::lmi::hinf_analysis(&sys, &channels, &fm, &s)?))?
            } else {
                let k = k.ok_or_else(|| tpkit_error(py, "InvalidInputError", "the observer-based loop needs the observer gains"))?;
                let gains = tpkit::core::Gains::new(fm, mats(&k)).map_err(|e| to_py(py, e.into()))?;
                native(py, || Ok(tpkit::lmi::hinf_observer_loop(&sys, &channels, &gains, &s)?))?
            }
        }
        other => return Err(tpkit_error(py, "InvalidInputError", &format!("unknown performance design {other:?}"))),
    };
    Ok(PyPerformanceDesign(design))
}

/// Vertex systems (A_r, B_r) without outputs and the box faces (state, lo, hi) of Ω.
fn state_feedback_system<'py>(
    py: Python<'py>,
    a: &PyReadonlyArray3<'py, f64>,
    b: &PyReadonlyArray3<'py, f64>,
    faces: Vec<(usize, f64, f64)>,
) -> PyResult<(PolytopicSystem, Vec<tpkit::lmi::StateFace>)> {
    let am = mats(a);
    let n = am.first().map_or(0, Mat::nrows);
    let c: Vec<Mat<f64>> = am.iter().map(|_| Mat::zeros(1, n)).collect();
    let sys = PolytopicSystem::new(am, mats(b), c).map_err(|e| to_py(py, e.into()))?;
    let intervals: Vec<(usize, (f64, f64))> = faces.into_iter().map(|(i, lo, hi)| (i, (lo, hi))).collect();
    let faces = tpkit::lmi::StateFace::from_box(n, &intervals).map_err(|e| to_py(py, e.into()))?;
    Ok((sys, faces))
}

/// State-feedback gains and an invariant ellipsoid inside the box faces that certify the largest
/// multiple of x0 (tp_lmi::state_feedback_for_region); `faces` are (state, lo, hi).
#[pyfunction]
#[pyo3(signature = (a, b, *, faces, x0, decay_rate, input_bound, pairs, relaxation))]
#[allow(clippy::too_many_arguments)]
pub fn region_design<'py>(
    py: Python<'py>,
    a: PyReadonlyArray3<'py, f64>,
    b: PyReadonlyArray3<'py, f64>,
    faces: Vec<(usize, f64, f64)>,
    x0: Vec<f64>,
    decay_rate: f64,
    input_bound: Option<Vec<f64>>,
    pairs: bool,
    relaxation: &str,
) -> PyResult<PyPerformanceDesign> {
    let (sys, faces) = state_feedback_system(py, &a, &b, faces)?;
    let relaxation = crate::convert::option::<tpkit::lmi::Relaxation>(py, relaxation)?;
    let s = tpkit::lmi::InvariantSettings { decay_rate, input_bound, relaxation, ..Default::default() };
    let d = native(py, || Ok(tpkit::lmi::state_feedback_for_region(&sys, &faces, &x0, pairs, &s)?))?;
    Ok(PyPerformanceDesign(d))
}

/// The largest invariant ellipsoid of the state-feedback loop u = −F(p) x inside the box faces,
/// enlarged towards x0 (tp_lmi::state_feedback_ellipsoid): (status, X, scale, reference scale).
#[pyfunction]
#[pyo3(signature = (a, b, f, *, faces, x0, decay_rate, input_bound, relaxation))]
#[allow(clippy::too_many_arguments)]
pub fn state_feedback_ellipsoid<'py>(
    py: Python<'py>,
    a: PyReadonlyArray3<'py, f64>,
    b: PyReadonlyArray3<'py, f64>,
    f: PyReadonlyArray3<'py, f64>,
    faces: Vec<(usize, f64, f64)>,
    x0: Vec<f64>,
    decay_rate: f64,
    input_bound: Option<Vec<f64>>,
    relaxation: &str,
) -> PyResult<(&'static str, Bound<'py, PyArray2<f64>>, f64, f64)> {
    let (sys, faces) = state_feedback_system(py, &a, &b, faces)?;
    let relaxation = crate::convert::option::<tpkit::lmi::Relaxation>(py, relaxation)?;
    let s = tpkit::lmi::InvariantSettings { decay_rate, input_bound, relaxation, ..Default::default() };
    let gains = mats(&f);
    let e = native(py, || Ok(tpkit::lmi::state_feedback_ellipsoid(&sys, &gains, &faces, &[x0], &s)?))?;
    Ok((e.status.name(), mat(py, &e.x), e.scale, e.reference_scale))
}
