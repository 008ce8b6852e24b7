//! Models seen from Python: Python callables (point-wise or vectorised) and the built-ins.

use crate::convert::patched;
use crate::errors::tpkit_error;
use numpy::IntoPyArray;
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;
use tpkit::core::{DependencyMask, ModelError, QlpvModel};
use tpkit::sim::{Friction, LuGre, LuGreStatic, WingQlpv};

/// A built-in model.
#[derive(Clone, Debug)]
pub enum Builtin {
    /// The wing's [A(p) B(p)] (4 × 5, p = (U, α, ḣ, α̇)).
    Wing(WingQlpv),
    /// A friction law of one variable.
    Friction(Friction),
    /// The LuGre static map in (v, z).
    LuGre(LuGreStatic),
}

impl Builtin {
    fn model(&self) -> &dyn QlpvModel {
        match self {
            Builtin::Wing(m) => m,
            Builtin::Friction(m) => m,
            Builtin::LuGre(m) => m,
        }
    }
}

/// A Python callable as a qLPV model.
pub struct Callback {
    func: Arc<Py<PyAny>>,
    nparams: usize,
    rows: usize,
    cols: usize,
    vectorized: bool,
}

/// What a TP model remembers of its original model (for exact weights and accuracy).
#[derive(Clone)]
pub enum ModelHandle {
    /// Python callable.
    Callable { func: Arc<Py<PyAny>>, nparams: usize, shape: (usize, usize), vectorized: bool },
    /// Built-in.
    Builtin(Box<Builtin>),
}

impl ModelHandle {
    pub fn from_py(obj: &Bound<'_, PyAny>, nparams: usize, shape: (usize, usize), vectorized: bool) -> PyResult<Self> {
        if let Ok(m) = obj.extract::<PyRef<'_, PyModel>>() {
            return Ok(ModelHandle::Builtin(Box::new(m.inner.clone())));
        }
        if !obj.is_callable() {
            return Err(tpkit_error(obj.py(), "InvalidInputError", "model must be a callable or a tpkit built-in model"));
        }
        Ok(ModelHandle::Callable { func: Arc::new(obj.clone().unbind()), nparams, shape, vectorized })
    }
    pub fn as_model(&self) -> Box<dyn QlpvModel + '_> {
        match self {
            ModelHandle::Callable { func, nparams, shape, vectorized } => {
                Box::new(Callback { func: func.clone(), nparams: *nparams, rows: shape.0, cols: shape.1, vectorized: *vectorized })
            }
            ModelHandle::Builtin(b) => Box::new(b.model()),
        }
    }
}

fn shape_err(py: Python<'_>, msg: String) -> ModelError {
    Box::new(tpkit_error(py, "ShapeError", &msg))
}

/// Converts a callback's return value to float64 and copies it into `out`, checking its shape.
pub(crate) fn copy_result(py: Python<'_>, value: Bound<'_, PyAny>, expect: &[usize], out: &mut [f64]) -> Result<(), ModelError> {
    let np = py.import("numpy").map_err(|e| Box::new(e) as ModelError)?;
    let raw = np.call_method1("asarray", (value,)).map_err(|e| Box::new(e) as ModelError)?;
    let kind: String =
        raw.getattr("dtype").and_then(|d| d.getattr("kind")).and_then(|k| k.extract()).map_err(|e| Box::new(e) as ModelError)?;
    if kind == "c" {
        return Err(Box::new(tpkit_error(py, "InvalidInputError", "the model returned complex values; tpkit needs real matrices")));
    }
    let arr = np.call_method1("asarray", (raw, "float64")).map_err(|e| Box::new(e) as ModelError)?;
    let a: PyReadonlyArrayDyn<'_, f64> = arr.extract().map_err(|e: PyErr| Box::new(e) as ModelError)?;
    let got = a.shape().to_vec();
    let total: usize = expect.iter().product();
    // Accept the expected shape, or any shape with the right size whose non-unit dims match
    // (a scalar for a 1 × 1 model, (rows·cols,) for a flat return).
    let squeeze = |s: &[usize]| s.iter().copied().filter(|&d| d != 1).collect::<Vec<_>>();
    if got.iter().product::<usize>() != total || squeeze(&got) != squeeze(expect) && got != [total] {
        return Err(shape_err(py, format!("the model returned an array of shape {got:?}; expected {expect:?}")));
    }
    let view = a.as_array();
    for (o, v) in out.iter_mut().zip(view.iter()) {
        *o = *v;
    }
    Ok(())
}

impl QlpvModel for Callback {
    fn nparams(&self) -> usize {
        self.nparams
    }
    fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
    fn eval(&self, p: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        if self.vectorized {
            return self.eval_batch(p, out);
        }
        Python::attach(|py| {
            let arg = PyArray1::from_slice(py, p);
            let r = self.func.bind(py).call1((arg,)).map_err(|e| Box::new(e) as ModelError)?;
            copy_result(py, r, &[self.rows, self.cols], out)
        })
    }
    fn eval_batch(&self, points: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        if !self.vectorized {
            let e = self.rows * self.cols;
            for (p, o) in points.chunks_exact(self.nparams).zip(out.chunks_exact_mut(e)) {
                self.eval(p, o)?;
            }
            return Ok(());
        }
        let n = points.len() / self.nparams;
        Python::attach(|py| {
            let arr = ArrayD::from_shape_vec(IxDyn(&[n, self.nparams]), points.to_vec()).expect("shape");
            let arg: Bound<'_, PyArrayDyn<f64>> = arr.into_pyarray(py);
            let arg = arg.reshape([n, self.nparams]).map_err(|e| Box::new(e) as ModelError)?;
            let r = self.func.bind(py).call1((arg,)).map_err(|e| Box::new(e) as ModelError)?;
            copy_result(py, r, &[n, self.rows, self.cols], out)
        })
    }
}

/// A built-in model (the wing's qLPV form, friction laws): callable as `model(p)`.
#[pyclass(name = "Model", module = "tpkit._tpkit")]
pub struct PyModel {
    pub(crate) inner: Builtin,
    name: String,
}

#[pymethods]
impl PyModel {
    /// Number of parameters N.
    #[getter]
    fn nparams(&self) -> usize {
        self.inner.model().nparams()
    }
    /// (rows, cols) of S(p).
    #[getter]
    fn shape(&self) -> (usize, usize) {
        self.inner.model().shape()
    }
    /// The model's name.
    #[getter]
    fn name(&self) -> String {
        self.name.clone()
    }
    /// Which parameters each entry depends on (rows × cols lists), or None.
    #[getter]
    fn dependencies(&self) -> Option<Vec<Vec<Vec<usize>>>> {
        let m = self.inner.model();
        let (r, c) = m.shape();
        let n = m.nparams();
        m.dependencies().map(|mask: DependencyMask| {
            (0..r).map(|i| (0..c).map(|j| (0..n).filter(|&k| mask.depends(i, j, k)).collect()).collect()).collect()
        })
    }
    /// S(p) as a (rows, cols) array.
    fn __call__<'py>(&self, py: Python<'py>, p: Vec<f64>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let m = self.inner.model();
        if p.len() != m.nparams() {
            return Err(tpkit_error(py, "ShapeError", &format!("expected {} parameters, got {}", m.nparams(), p.len())));
        }
        let (r, c) = m.shape();
        let mut out = vec![0.0; r * c];
        m.eval(&p, &mut out).map_err(|e| tpkit_error(py, "ModelEvaluationError", &e.to_string()))?;
        Ok(ArrayD::from_shape_vec(IxDyn(&[r, c]), out).expect("shape").into_pyarray(py))
    }
    fn __repr__(&self) -> String {
        format!("Model({}, nparams={}, shape={:?})", self.name, self.nparams(), self.shape())
    }
}

/// A built-in model by name with parameter overrides (a dict of the Rust field names).
#[pyfunction]
#[pyo3(signature = (name, params=None, set="a"))]
pub fn builtin_model(py: Python<'_>, name: &str, params: Option<Bound<'_, PyDict>>, set: &str) -> PyResult<PyModel> {
    let p = params.as_ref();
    let merge = |base| patched(py, base, p, "model parameter", |_, v| Ok(v));
    let inner = match name {
        "wing" => Builtin::Wing(tpkit::sim::AeroelasticWing::new(crate::sim::wing_params_of(py, set, p)?).qlpv()),
        "coulomb" => Builtin::Friction(merge(Friction::coulomb())?),
        "viscous" => Builtin::Friction(merge(Friction::viscous())?),
        "coulomb_viscous" => Builtin::Friction(merge(Friction::coulomb_viscous())?),
        "stribeck_exp" => Builtin::Friction(merge(Friction::stribeck_exp())?),
        "stribeck_rational" => Builtin::Friction(merge(Friction::stribeck_rational())?),
        "lugre" => Builtin::LuGre(patched(py, LuGre::default(), p, "model parameter", |_, v| Ok(v))?.static_map()),
        other => return Err(tpkit_error(py, "InvalidInputError", &format!("unknown built-in model `{other}`"))),
    };
    Ok(PyModel { inner, name: name.to_string() })
}
