//! Python bindings of tpkit: the private native module `tpkit._tpkit`. The public, documented
//! API is the pure-Python layer in `python/tpkit/` (shape checks, numpy conversions, enums,
//! plots); this module holds typed results (pyclasses with numpy arrays, no JSON) and the calls
//! into the crates, split by area.

mod convert;
mod core;
mod errors;
mod lmi;
mod model;
mod performance;
mod sim;
mod study;

use pyo3::prelude::*;

#[pymodule]
fn _tpkit(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<core::PyTpModel>()?;
    m.add_class::<core::PyTransformReport>()?;
    m.add_class::<core::PyAccuracyReport>()?;
    m.add_class::<core::PyCrossReport>()?;
    m.add_class::<core::PyCrossCheck>()?;
    m.add_class::<core::PyHullDiagnostics>()?;
    m.add_class::<core::PyStartSpread>()?;
    m.add_class::<core::PyHullCandidate>()?;
    m.add_class::<core::PyDecayBound>()?;
    m.add_class::<core::PyHullChoice>()?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<lmi::PyDesignPart>()?;
    m.add_class::<lmi::PyVerification>()?;
    m.add_class::<lmi::PyBlockCheck>()?;
    m.add_class::<lmi::PySearchStep>()?;
    m.add_class::<lmi::PyDecaySearchReport>()?;
    m.add_class::<lmi::PyFinslerRate>()?;
    m.add_class::<lmi::PyParameterDependentReport>()?;
    m.add_class::<sim::PyResponse>()?;
    m.add_class::<sim::PySignalMetrics>()?;
    m.add_class::<sim::PyPlant>()?;
    m.add_class::<sim::PyRegionMap>()?;
    m.add_function(wrap_pyfunction!(convert::option_names, m)?)?;
    m.add_function(wrap_pyfunction!(core::transform, m)?)?;
    m.add_function(wrap_pyfunction!(errors::interrupt_requested, m)?)?;
    m.add_function(wrap_pyfunction!(core::transform_samples, m)?)?;
    m.add_function(wrap_pyfunction!(core::tp_model_from_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(core::hull_weights, m)?)?;
    m.add_function(wrap_pyfunction!(lmi::synthesize, m)?)?;
    m.add_function(wrap_pyfunction!(performance::performance, m)?)?;
    m.add_function(wrap_pyfunction!(performance::region_design, m)?)?;
    m.add_function(wrap_pyfunction!(performance::state_feedback_ellipsoid, m)?)?;
    m.add_class::<performance::PyPerformanceDesign>()?;
    m.add_function(wrap_pyfunction!(lmi::decay_search, m)?)?;
    m.add_function(wrap_pyfunction!(lmi::parameter_dependent, m)?)?;
    m.add_function(wrap_pyfunction!(lmi::parameter_dependent_search, m)?)?;
    m.add_function(wrap_pyfunction!(lmi::fingerprint, m)?)?;
    m.add_function(wrap_pyfunction!(lmi::save_design, m)?)?;
    m.add_function(wrap_pyfunction!(sim::signal_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(sim::stability_region, m)?)?;
    m.add_function(wrap_pyfunction!(sim::wing_plant, m)?)?;
    m.add_function(wrap_pyfunction!(study::wing_study, m)?)?;
    m.add_function(wrap_pyfunction!(study::wing_design, m)?)?;
    m.add_function(wrap_pyfunction!(study::ladder_study, m)?)?;
    m.add_function(wrap_pyfunction!(study::wing_params, m)?)?;
    m.add_function(wrap_pyfunction!(study::load, m)?)?;
    m.add_function(wrap_pyfunction!(model::builtin_model, m)?)?;
    Ok(())
}
