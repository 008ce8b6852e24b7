//! Conversions across the boundary: numpy arrays to and from faer matrices and vertex stacks,
//! option names to Rust enums (one spelling, [`tpkit::core::OptionName`]), and serde values to
//! and from Python objects (pythonize: dicts and lists, no JSON text).

use crate::errors::tpkit_error;
use faer::Mat;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tpkit::core::OptionName;

/// A matrix as a (rows, cols) array.
pub fn mat<'py>(py: Python<'py>, m: &Mat<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// Row-major rows (equal lengths) as a (rows, cols) array.
pub fn rows<'py>(py: Python<'py>, r: &[Vec<f64>]) -> Bound<'py, PyArray2<f64>> {
    let cols = r.first().map_or(0, Vec::len);
    Array2::from_shape_fn((r.len(), cols), |(i, j)| r[i][j]).into_pyarray(py)
}

/// A recorded signal as a (time points, width) array: one copy of its row-major buffer.
pub fn samples<'py>(py: Python<'py>, s: &tpkit::sim::Samples) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let a = Array2::from_shape_vec((s.len(), s.width()), s.as_flat().to_vec())
        .map_err(|e| crate::errors::tpkit_error(py, "ShapeError", &format!("a recorded signal of {} × {}: {e}", s.len(), s.width())))?;
    Ok(a.into_pyarray(py))
}

/// A 1-D array.
pub fn vector<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    Array1::from_vec(v.to_vec()).into_pyarray(py)
}

/// A stack of equally shaped matrices (gains F_r, K_r) as an (R, rows, cols) array.
pub fn stack<'py>(py: Python<'py>, s: &[Vec<Vec<f64>>]) -> Bound<'py, PyArray3<f64>> {
    let (r, c) = s.first().map_or((0, 0), |m| (m.len(), m.first().map_or(0, Vec::len)));
    Array3::from_shape_fn((s.len(), r, c), |(k, i, j)| s[k][i][j]).into_pyarray(py)
}

/// An (R, rows, cols) array as R matrices.
pub fn mats(a: &PyReadonlyArray3<'_, f64>) -> Vec<Mat<f64>> {
    let v = a.as_array();
    (0..v.shape()[0]).map(|r| Mat::from_fn(v.shape()[1], v.shape()[2], |i, j| v[[r, i, j]])).collect()
}

/// An (R, rows, cols) array as nested rows (the gains' Rust form).
pub fn nested(a: &PyReadonlyArray3<'_, f64>) -> Vec<Vec<Vec<f64>>> {
    let v = a.as_array();
    (0..v.shape()[0]).map(|r| (0..v.shape()[1]).map(|i| (0..v.shape()[2]).map(|j| v[[r, i, j]]).collect()).collect()).collect()
}

/// An optional number as Python prints it (for reprs).
pub fn opt(x: Option<f64>) -> String {
    x.map_or("None".into(), |v| format!("{v}"))
}

/// A boolean as Python prints it (for reprs).
pub fn pybool(b: bool) -> &'static str {
    if b { "True" } else { "False" }
}

/// The option value called `name`, or an InvalidInputError listing the valid names.
pub fn option<T: OptionName>(py: Python<'_>, name: &str) -> PyResult<T> {
    T::from_name(name).map_err(|e| tpkit_error(py, "InvalidInputError", &e.to_string()))
}

/// Every option's names, keyed by option (the Python API's `Literal` types are checked against
/// this in the tests).
#[pyfunction]
pub fn option_names(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    use tpkit::core::MaskSource;
    use tpkit::core::hull::HullKind;
    use tpkit::lmi::{ControllerObjective, DesignKind, DesignPart, LmiStatus, ObserverObjective, SearchMethod, SearchOutcome};
    use tpkit::sim::{Scheduling, SignModel, SimStatus};
    let d = PyDict::new(py);
    d.set_item("hull", HullKind::NAMES.to_vec())?;
    d.set_item("mask", MaskSource::NAMES.to_vec())?;
    d.set_item("objective", ControllerObjective::NAMES.to_vec())?;
    d.set_item("observer_objective", ObserverObjective::NAMES.to_vec())?;
    d.set_item("design", DesignKind::NAMES.to_vec())?;
    d.set_item("method", SearchMethod::NAMES.to_vec())?;
    d.set_item("scheduling", Scheduling::NAMES.to_vec())?;
    d.set_item("integrator", tpkit::sim::Integrator::NAMES.to_vec())?;
    d.set_item("weight_update", tpkit::sim::WeightUpdate::NAMES.to_vec())?;
    d.set_item("sign", SignModel::NAMES.to_vec())?;
    d.set_item("part", DesignPart::NAMES.to_vec())?;
    d.set_item("lmi_status", LmiStatus::NAMES.to_vec())?;
    d.set_item("search_outcome", SearchOutcome::NAMES.to_vec())?;
    d.set_item("sim_status", SimStatus::NAMES.to_vec())?;
    d.set_item("observed", tpkit::studies::region::Observed::NAMES.to_vec())?;
    d.set_item("relaxation", tpkit::lmi::Relaxation::NAMES.to_vec())?;
    Ok(d)
}

/// A serde value as Python objects (dicts, lists, floats; NaN stays NaN).
pub fn to_object<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    pythonize::pythonize(py, v).map_err(|e| tpkit_error(py, "TpkitError", &e.to_string()))
}

/// `base` with the keys of the Python dict `patch` replaced (an unknown key is an
/// InvalidInputError naming the known ones); `transform` may respell a value first.
pub fn patched<'py, T: serde::Serialize + serde::de::DeserializeOwned>(
    py: Python<'py>,
    base: T,
    patch: Option<&Bound<'py, PyDict>>,
    what: &str,
    transform: impl Fn(&str, Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>>,
) -> PyResult<T> {
    let invalid = |m: String| tpkit_error(py, "InvalidInputError", &m);
    let b = to_object(py, &base)?;
    let Some(patch) = patch else { return Ok(base) };
    // Externally tagged enums ({"Coulomb": {...}}) are patched inside.
    let outer = b.cast::<PyDict>().map_err(|e| invalid(e.to_string()))?.clone();
    let (target, tag) = match outer.len() {
        1 => {
            let (k, v) = outer.iter().next().expect("one item");
            match v.cast::<PyDict>() {
                Ok(inner) => (inner.clone(), Some(k)),
                Err(_) => (outer.clone(), None),
            }
        }
        _ => (outer.clone(), None),
    };
    for (k, v) in patch.iter() {
        let key: String = k.extract().map_err(|_| invalid(format!("{what} names must be strings, got {k}")))?;
        if !target.contains(&key)? {
            let mut known: Vec<String> = target.keys().iter().map(|k| k.to_string()).collect();
            known.sort();
            return Err(invalid(format!("unknown {what} `{key}` (known: {})", known.join(", "))));
        }
        if let Ok(x) = v.extract::<f64>()
            && !x.is_finite()
            && !v.is_instance_of::<pyo3::types::PyBool>()
        {
            return Err(invalid(format!("{what} `{key}` must be finite, got {x}")));
        }
        target.set_item(&key, transform(&key, v)?)?;
    }
    let whole = match tag {
        Some(tag) => {
            let d = PyDict::new(py);
            d.set_item(tag, target)?;
            d.into_any()
        }
        None => target.into_any(),
    };
    pythonize::depythonize(&whole).map_err(|e| invalid(format!("invalid {what}: {e}")))
}
