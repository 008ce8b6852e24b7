//! The paper's wing study from Python, and files.

use crate::convert::{option, patched, to_object};
use crate::core::from_file;
use crate::errors::{native, to_py};
use crate::lmi::design_tuple;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tpkit::core::hull::HullKind;
use tpkit::studies::design::{DesignSearchSettings, run_wing_design};
use tpkit::study::WingStudySettings;

/// Hull kinds, sign models, objectives and relaxations in the spelling of the rest of the API
/// ("cno", "smooth", "min_input", "tuan").
fn respell_study<'py>(py: Python<'py>, key: &str, v: Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let Ok(name) = v.extract::<String>() else { return Ok(v) };
    match key {
        "hull" => to_object(py, &option::<HullKind>(py, &name)?),
        "plant_sign" => to_object(py, &option::<tpkit::sim::SignModel>(py, &name)?),
        "controller_objective" => to_object(py, &option::<tpkit::lmi::ControllerObjective>(py, &name)?),
        "relaxation" => to_object(py, &option::<tpkit::lmi::Relaxation>(py, &name)?),
        "weight_update" => to_object(py, &option::<tpkit::sim::WeightUpdate>(py, &name)?),
        _ => Ok(v),
    }
}

/// The whole wing study (the CLI's `tpkit wing`): the defaults with the dict's settings
/// replaced; returns the report (the dict that report.json holds).
#[pyfunction]
#[pyo3(signature = (settings=None))]
pub fn wing_study<'py>(py: Python<'py>, settings: Option<Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyAny>> {
    let s: WingStudySettings =
        patched(py, WingStudySettings::default(), settings.as_ref(), "wing_study setting", |k, v| respell_study(py, k, v))?;
    let rep = native(py, || tpkit::study::run_wing_study(&s, &mut |_, _| {}).map(|(r, _)| r))?;
    to_object(py, &rep)
}

/// The wing study with the design search (the CLI's `tpkit wing --design paper`): the study's
/// and the search's defaults with the dicts' settings replaced; returns the report.
#[pyfunction]
#[pyo3(signature = (settings=None, search=None))]
pub fn wing_design<'py>(
    py: Python<'py>,
    settings: Option<Bound<'py, PyDict>>,
    search: Option<Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let s: WingStudySettings =
        patched(py, WingStudySettings::default(), settings.as_ref(), "wing_design setting", |k, v| respell_study(py, k, v))?;
    let respell = |key: &str, v: Bound<'py, PyAny>| -> PyResult<Bound<'py, PyAny>> {
        match (key, v.extract::<Vec<String>>()) {
            ("hulls", Ok(names)) => {
                let kinds = names.iter().map(|n| option::<HullKind>(py, n)).collect::<PyResult<Vec<_>>>()?;
                to_object(py, &kinds)
            }
            ("objectives", Ok(names)) => {
                let o = names.iter().map(|n| option::<tpkit::lmi::ControllerObjective>(py, n)).collect::<PyResult<Vec<_>>>()?;
                to_object(py, &o)
            }
            _ => Ok(v),
        }
    };
    let ds: DesignSearchSettings = patched(py, DesignSearchSettings::default(), search.as_ref(), "design-search setting", respell)?;
    let rep = native(py, || run_wing_design(&s, &ds, &mut |_, _| {}).map(|(r, _)| r))?;
    to_object(py, &rep)
}

/// The conservatism ladder on the wing (the CLI's `tpkit ladder`): the defaults with the dict's
/// settings replaced; returns the report (the dict that ladder.json holds).
#[pyfunction]
#[pyo3(signature = (settings=None))]
pub fn ladder_study<'py>(py: Python<'py>, settings: Option<Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyAny>> {
    let respell = |key: &str, v: Bound<'py, PyAny>| -> PyResult<Bound<'py, PyAny>> {
        match (key, v.extract::<Vec<String>>()) {
            ("hulls", Ok(names)) => {
                let kinds = names.iter().map(|n| option::<HullKind>(py, n)).collect::<PyResult<Vec<_>>>()?;
                to_object(py, &kinds)
            }
            _ => Ok(v),
        }
    };
    let s: tpkit::studies::ladder::LadderSettings =
        patched(py, tpkit::studies::ladder::LadderSettings::default(), settings.as_ref(), "ladder setting", respell)?;
    let rep = native(py, || tpkit::studies::ladder::run_ladder(&s, &mut |_, _| {}))?;
    to_object(py, &rep)
}

/// Default wing parameters (set "a" or "b") as a dict.
#[pyfunction]
#[pyo3(signature = (set="a"))]
pub fn wing_params<'py>(py: Python<'py>, set: &str) -> PyResult<Bound<'py, PyAny>> {
    to_object(py, &crate::sim::wing_params_of(py, set, None)?)
}

/// Reads a tpkit file: a TPModel, or the parts of a design (see `tpkit.load`).
#[pyfunction]
pub fn load(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Py<PyAny>> {
    match tpkit::io::read(&path).map_err(|e| to_py(py, e))? {
        tpkit::io::TpkitFile::TpModel(f) => Ok(Py::new(py, from_file(py, &f)?)?.into_any()),
        tpkit::io::TpkitFile::Design(d) => Ok(design_tuple(*d).into_pyobject(py)?.into_any().unbind()),
    }
}
