//! Python bindings of tpkit (`import tpkit`).
use pyo3::prelude::*;

#[pymodule]
fn _tpkit(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
