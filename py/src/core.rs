//! TP models across the boundary: the transformation (from a model or from samples), TP models
//! from arrays and files, hulls, and their typed reports.

use crate::convert::{mat, option, vector};
use crate::errors::{native, to_py, tpkit_error};
use crate::model::ModelHandle;
use faer::Mat;
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyReadonlyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use tpkit::core::hull::{HullDiagnostics, HullKind, HullSettings, convex_hull, hull};
use tpkit::core::{
    AccuracyReport, CrossSettings, Domain, Grid, HosvdSettings, MaskSource, OptionName, OutOfDomain, RankSelection, SampleTable, Sampling,
    Spacing, TpModel, TpModelFile, TransformReport, TransformSettings, accuracy, tp_transform,
};

/// Diagnostics of one mode's hull (see `tpkit.hull`).
#[pyclass(name = "HullDiagnostics", module = "tpkit._tpkit", frozen)]
pub struct PyHullDiagnostics(pub HullDiagnostics);

#[pymethods]
impl PyHullDiagnostics {
    /// The hull kind (its option name, e.g. "cno"; "polygon-k" for a k-gon).
    #[getter]
    fn kind(&self) -> String {
        kind_name(&self.0.kind)
    }
    /// Number of vertices (columns of W).
    #[getter]
    fn vertices(&self) -> usize {
        self.0.vertices
    }
    /// Affine dimension of the weight samples.
    #[getter]
    fn affine_dim(&self) -> usize {
        self.0.affine_dim
    }
    /// max |Σⱼ wᵢⱼ − 1| (sum normalisation).
    #[getter]
    fn sn_error(&self) -> f64 {
        self.0.sn_error
    }
    /// Smallest weight (non-negativity: ≥ 0).
    #[getter]
    fn min_entry(&self) -> f64 {
        self.0.min_entry
    }
    /// Largest value of each weighting function (1 = normal).
    #[getter]
    fn column_max<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.0.column_max)
    }
    /// Smallest value of each weighting function (0 = inverted normal).
    #[getter]
    fn column_min<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, &self.0.column_min)
    }
    /// 1 − min column max: distance from normal.
    #[getter]
    fn no_distance(&self) -> f64 {
        self.0.no_distance
    }
    /// max column min: distance from inverted normal.
    #[getter]
    fn ino_distance(&self) -> f64 {
        self.0.ino_distance
    }
    /// Volume of the simplex in the reduced frame, when the hull is a simplex.
    #[getter]
    fn volume(&self) -> Option<f64> {
        self.0.volume
    }
    /// max |U − W·T|.
    #[getter]
    fn reconstruction_error(&self) -> f64 {
        self.0.reconstruction_error
    }
    /// Iterations of the hull method.
    #[getter]
    fn iterations(&self) -> usize {
        self.0.iterations
    }
    /// Reconstruction error between the grid nodes, when checked.
    #[getter]
    fn off_grid_error(&self) -> Option<f64> {
        self.0.off_grid_error
    }
    /// The optimised objective: CNO's norm of the -ln column maxima (0 = normal), MVS's volume.
    #[getter]
    fn objective(&self) -> Option<f64> {
        self.0.objective
    }
    /// The local optima over the CNO/MVS starts.
    #[getter]
    fn spread(&self) -> Option<PyStartSpread> {
        self.0.spread.clone().map(|s| PyStartSpread {
            starts: s.starts,
            best: s.best,
            median: s.median,
            worst: s.worst,
            near_best: s.near_best,
            budget_exhausted: s.budget_exhausted,
            failed: s.failed,
        })
    }
    /// Range of the vertex systems over the range of the sampled systems along this mode.
    #[getter]
    fn vertex_spread(&self) -> Option<f64> {
        self.0.vertex_spread
    }
    /// What a user may want to act on, one sentence each.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.0.warnings.iter().map(ToString::to_string).collect()
    }
    fn __repr__(&self) -> String {
        let d = &self.0;
        format!(
            "HullDiagnostics(kind={:?}, vertices={}, sn_error={:.1e}, min_entry={:.1e}, no_distance={:.3})",
            self.kind(),
            d.vertices,
            d.sn_error,
            d.min_entry,
            d.no_distance
        )
    }
}

/// The accuracy of a TP model against its original model on seeded random points.
#[pyclass(name = "AccuracyReport", module = "tpkit._tpkit", frozen, get_all)]
pub struct PyAccuracyReport {
    /// Number of random points.
    points: usize,
    /// Their seed.
    seed: u64,
    /// max |S(p) − S_TP(p)| with interpolated weights.
    max_abs_interpolated: f64,
    /// Mean of the same.
    mean_abs_interpolated: f64,
    /// max |S(p) − S_TP(p)| with the exact weights of eq. (10), when they exist.
    max_abs_exact: Option<f64>,
    /// Mean of the same.
    mean_abs_exact: Option<f64>,
    /// Why the exact weights are missing, if they are.
    exact_weights_error: Option<String>,
    /// max |S(p)| on the points (to read the errors relative to).
    max_abs_model: f64,
}

impl From<&AccuracyReport> for PyAccuracyReport {
    fn from(a: &AccuracyReport) -> Self {
        PyAccuracyReport {
            points: a.points,
            seed: a.seed,
            max_abs_interpolated: a.max_abs_interpolated,
            mean_abs_interpolated: a.mean_abs_interpolated,
            max_abs_exact: a.max_abs_exact,
            mean_abs_exact: a.mean_abs_exact,
            exact_weights_error: a.exact_weights_error.clone(),
            max_abs_model: a.max_abs_model,
        }
    }
}

#[pymethods]
impl PyAccuracyReport {
    fn __repr__(&self) -> String {
        format!(
            "AccuracyReport(points={}, max_abs_interpolated={:.2e}, max_abs_exact={})",
            self.points,
            self.max_abs_interpolated,
            crate::convert::opt(self.max_abs_exact)
        )
    }
}

/// The a-posteriori check of a cross approximation on grid points it did not sample.
#[pyclass(name = "CrossCheck", module = "tpkit._tpkit", frozen, get_all)]
pub struct PyCrossCheck {
    /// Grid points checked.
    points: usize,
    /// max over the points and entries of |S_TP − S|.
    max_abs_error: f64,
    /// Mean over the points of the largest entry error.
    mean_abs_error: f64,
    /// max |S| over the points.
    max_abs_model: f64,
    /// The parameter point of the largest error.
    worst_point: Vec<f64>,
    /// Its entry (row, col).
    worst_entry: (usize, usize),
}

#[pymethods]
impl PyCrossCheck {
    fn __repr__(&self) -> String {
        format!("CrossCheck(points={}, max_abs_error={:.2e}, max_abs_model={:.3e})", self.points, self.max_abs_error, self.max_abs_model)
    }
}

/// What a cross approximation sampled (see `tpkit.transform(..., sampling="cross")`).
#[pyclass(name = "CrossReport", module = "tpkit._tpkit", frozen, get_all)]
pub struct PyCrossReport {
    /// Model evaluations made (distinct grid points, the check's included).
    evaluations: u64,
    /// Points of the full grid.
    grid_points: f64,
    /// Fibres sampled per mode.
    fibres: Vec<usize>,
    /// Sweeps over the modes.
    sweeps: usize,
    /// The ranks after each sweep.
    rank_history: Vec<Vec<usize>>,
    /// Whether the sweeps stopped because nothing changed.
    converged: bool,
    /// The a-posteriori check, when it was made.
    check: Option<Py<PyCrossCheck>>,
}

#[pymethods]
impl PyCrossReport {
    fn __repr__(&self) -> String {
        format!(
            "CrossReport(evaluations={}, grid_points={:.3e}, sweeps={}, converged={})",
            self.evaluations, self.grid_points, self.sweeps, self.converged
        )
    }
}

/// What the TP model transformation did (see `tpkit.transform`).
#[pyclass(name = "TransformReport", module = "tpkit._tpkit", frozen)]
pub struct PyTransformReport(pub TransformReport);

#[pymethods]
impl PyTransformReport {
    /// Points per axis.
    #[getter]
    fn grid(&self) -> Vec<usize> {
        self.0.grid.clone()
    }
    /// Kept rank per mode.
    #[getter]
    fn ranks(&self) -> Vec<usize> {
        self.0.ranks.clone()
    }
    /// Number of vertex systems.
    #[getter]
    fn vertices(&self) -> usize {
        self.0.vertices
    }
    /// Every computed singular value per mode, descending.
    #[getter]
    fn singular_values<'py>(&self, py: Python<'py>) -> Vec<Bound<'py, PyArray1<f64>>> {
        self.0.singular_values.iter().map(|s| vector(py, s)).collect()
    }
    /// The discarded singular values per mode.
    #[getter]
    fn discarded<'py>(&self, py: Python<'py>) -> Vec<Bound<'py, PyArray1<f64>>> {
        self.0.discarded.iter().map(|s| vector(py, s)).collect()
    }
    /// Frobenius bound on the sample error from the discarded singular values.
    #[getter]
    fn error_bound(&self) -> f64 {
        self.0.error_bound.abs()
    }
    /// How the dependency mask was obtained: "given", "detected", "none" (the full grid
    /// streamed) or "cross" (fibres of the cross approximation).
    #[getter]
    fn mask(&self) -> &'static str {
        self.0.mask.name()
    }
    /// Entries (row, col) of a detected mask that the held-out check widened.
    #[getter]
    fn mask_widened(&self) -> Vec<(usize, usize)> {
        self.0.mask_widened.clone()
    }
    /// Number of dependency groups factored.
    #[getter]
    fn groups(&self) -> usize {
        self.0.groups
    }
    /// The accuracy report, when it was computed.
    #[getter]
    fn accuracy(&self) -> Option<PyAccuracyReport> {
        self.0.accuracy.as_ref().map(PyAccuracyReport::from)
    }
    /// Seconds of sampling and HOSVD.
    #[getter]
    fn hosvd_seconds(&self) -> f64 {
        self.0.hosvd_seconds
    }
    /// Seconds of the accuracy report.
    #[getter]
    fn accuracy_seconds(&self) -> f64 {
        self.0.accuracy_seconds
    }
    /// What the cross approximation sampled and its check (None for full sampling).
    #[getter]
    fn cross(&self, py: Python<'_>) -> PyResult<Option<PyCrossReport>> {
        let Some(c) = &self.0.cross else { return Ok(None) };
        let check = match &c.check {
            Some(k) => Some(Py::new(
                py,
                PyCrossCheck {
                    points: k.points,
                    max_abs_error: k.max_abs_error,
                    mean_abs_error: k.mean_abs_error,
                    max_abs_model: k.max_abs_model,
                    worst_point: k.worst_point.clone(),
                    worst_entry: k.worst_entry,
                },
            )?),
            None => None,
        };
        Ok(Some(PyCrossReport {
            evaluations: c.evaluations,
            grid_points: c.grid_points,
            fibres: c.fibres.clone(),
            sweeps: c.sweeps,
            rank_history: c.rank_history.clone(),
            converged: c.converged,
            check,
        }))
    }
    fn __repr__(&self) -> String {
        format!(
            "TransformReport(grid={:?}, ranks={:?}, mask={:?}, error_bound={:.2e})",
            self.0.grid,
            self.0.ranks,
            self.mask(),
            self.error_bound()
        )
    }
}

/// The option name of a hull kind ("polygon-k" for a k-gon).
fn kind_name(kind: &HullKind) -> String {
    match kind {
        HullKind::Polygon(k) => format!("polygon-{k}"),
        k => k.name().to_string(),
    }
}

/// The objective values at the local optima of a CNO/MVS multistart.
#[pyclass(name = "StartSpread", module = "tpkit._tpkit", frozen, get_all)]
pub struct PyStartSpread {
    /// Starts in all.
    pub starts: usize,
    /// Best value (the result's).
    pub best: f64,
    /// Median over the starts.
    pub median: f64,
    /// Worst finite value.
    pub worst: f64,
    /// Starts within 1 % of the best.
    pub near_best: usize,
    /// Local runs that ran out of evaluations.
    pub budget_exhausted: usize,
    /// Starts that found no admissible simplex.
    pub failed: usize,
}

#[pymethods]
impl PyStartSpread {
    fn __repr__(&self) -> String {
        format!("StartSpread(starts={}, best={:.6e}, median={:.6e}, near_best={})", self.starts, self.best, self.median, self.near_best)
    }
}

/// One scored combination of per-mode hulls of `hull(..., "auto")`.
#[pyclass(name = "HullCandidate", module = "tpkit._tpkit", frozen, get_all)]
pub struct PyHullCandidate {
    /// The option of every mode, e.g. "cno (seed 1)", "polygon-5".
    pub modes: Vec<String>,
    /// Vertex systems of the convex model.
    pub vertices: usize,
    /// The objective (None: no value, e.g. an infeasible LMI).
    pub value: Option<f64>,
    /// "uniform" or "mode n".
    pub stage: String,
}

#[pymethods]
impl PyHullCandidate {
    fn __repr__(&self) -> String {
        format!("HullCandidate(modes={:?}, vertices={}, value={:?}, stage={:?})", self.modes, self.vertices, self.value, self.stage)
    }
}

/// The gridded decay-rate bound along one mode: no hull of any kind certifies more.
#[pyclass(name = "DecayBound", module = "tpkit._tpkit", frozen, get_all)]
pub struct PyDecayBound {
    /// The mode whose every grid point was used.
    pub mode: usize,
    /// Frozen systems in the bound.
    pub points: usize,
    /// The largest rate verified on them (None: not even 0).
    pub rate: Option<f64>,
    /// The first rate refused (the bound lies in [rate, refused]).
    pub refused: Option<f64>,
    /// Solves used.
    pub solves: usize,
}

#[pymethods]
impl PyDecayBound {
    fn __repr__(&self) -> String {
        format!("DecayBound(mode={}, points={}, rate={:?}, refused={:?})", self.mode, self.points, self.rate, self.refused)
    }
}

/// What `hull(..., "auto")` chose, with every candidate scored.
#[pyclass(name = "HullChoice", module = "tpkit._tpkit", frozen, get_all)]
pub struct PyHullChoice {
    /// The chosen option per mode.
    pub modes: Vec<String>,
    /// Its objective value.
    pub value: f64,
    /// Every candidate, in the order scored.
    pub candidates: Vec<Py<PyHullCandidate>>,
    /// (mode, option, reason) of the options a hull refused.
    pub refused: Vec<(usize, String, String)>,
    /// The gridded decay-rate bounds (decay-rate objective, modes of affine dimension >= 2).
    pub bounds: Vec<Py<PyDecayBound>>,
}

#[pymethods]
impl PyHullChoice {
    fn __repr__(&self) -> String {
        format!("HullChoice(modes={:?}, value={:.6e}, candidates={})", self.modes, self.value, self.candidates.len())
    }
}

fn option_label(o: &tpkit::core::hull::ModeOption) -> String {
    match o.seed {
        Some(s) => format!("{} (seed {s})", kind_name(&o.kind)),
        None => kind_name(&o.kind),
    }
}

/// A TP model: core tensor of vertex systems and discretised weights (paper eq. 7).
#[pyclass(name = "TPModel", module = "tpkit._tpkit", frozen)]
pub struct PyTpModel {
    pub(crate) tp: TpModel,
    pub(crate) model: Option<ModelHandle>,
    pub(crate) report: Option<TransformReport>,
    pub(crate) hull: Option<Vec<HullDiagnostics>>,
    /// Hull kind names per mode (kept through save/load, where diagnostics are not).
    pub(crate) hull_kinds: Option<Vec<String>>,
}

impl PyTpModel {
    pub(crate) fn new(tp: TpModel) -> Self {
        PyTpModel { tp, model: None, report: None, hull: None, hull_kinds: None }
    }
    /// A mode index from Python: in 0..N, else a ShapeError naming it (not an OverflowError).
    fn mode(&self, py: Python<'_>, n: i64) -> PyResult<usize> {
        let dim = self.tp.grid().dim();
        usize::try_from(n)
            .ok()
            .filter(|&k| k < dim)
            .ok_or_else(|| tpkit_error(py, "ShapeError", &format!("mode {n} out of range (N = {dim})")))
    }
    fn interpolated(&self, py: Python<'_>, p: &[f64], clamp: bool) -> PyResult<Vec<Vec<f64>>> {
        let ood = if clamp { OutOfDomain::Clamp } else { OutOfDomain::Error };
        self.tp.weights_at(p, ood).map_err(|e| to_py(py, e.into()))
    }
    fn weights_rows(&self, py: Python<'_>, p: &[f64], exact: bool, clamp: bool) -> PyResult<Vec<Vec<f64>>> {
        if !exact {
            return self.interpolated(py, p, clamp);
        }
        let m = self
            .model
            .as_ref()
            .ok_or_else(|| tpkit_error(py, "InvalidInputError", "exact weights need the original model (this TP model has none)"))?;
        let m = m.as_model();
        let ood = if clamp { OutOfDomain::Clamp } else { OutOfDomain::Error };
        native(py, || self.tp.exact_weights(m.as_ref()).and_then(|e| e.at(p, ood)).map_err(tpkit::Error::from))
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
    /// Number of parameters N.
    #[getter]
    fn nparams(&self) -> usize {
        self.tp.grid().dim()
    }
    /// Number of vertex systems.
    #[getter]
    fn vertex_count(&self) -> usize {
        self.tp.vertex_count()
    }
    /// Ω as (lower, upper) per axis.
    #[getter]
    fn domain(&self) -> Vec<(f64, f64)> {
        self.tp.grid().domain().intervals().iter().map(|i| (i.lower(), i.upper())).collect()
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
    /// HOSVD singular values per mode (all computed ones), when the model came from a transformation.
    #[getter]
    fn singular_values<'py>(&self, py: Python<'py>) -> Option<Vec<Bound<'py, PyArray1<f64>>>> {
        self.report.as_ref().map(|r| r.singular_values.iter().map(|s| vector(py, s)).collect())
    }
    /// The transformation report (None for models from arrays or files).
    #[getter]
    fn report(&self) -> Option<PyTransformReport> {
        self.report.clone().map(PyTransformReport)
    }
    /// Hull diagnostics per mode (None before a hull, and after loading from a file).
    #[getter]
    fn hull_report(&self) -> Option<Vec<PyHullDiagnostics>> {
        self.hull.as_ref().map(|d| d.iter().cloned().map(PyHullDiagnostics).collect())
    }
    /// Hull kind of each mode (None when the weights are not a hull).
    #[getter]
    fn hull_kinds(&self) -> Option<Vec<String>> {
        self.hull_kinds.clone()
    }
    /// Whether the original model is attached (exact weights and accuracy need it).
    #[getter]
    fn has_model(&self) -> bool {
        self.model.is_some()
    }
    /// Discretised weighting matrix of mode n (Mₙ × Iₙ).
    fn weights<'py>(&self, py: Python<'py>, n: i64) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.mode(py, n)?;
        Ok(mat(py, self.tp.weights(n)))
    }
    /// Grid points of mode n.
    fn grid_points<'py>(&self, py: Python<'py>, n: i64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.mode(py, n)?;
        Ok(vector(py, self.tp.grid().axis(n).points()))
    }
    /// Per-mode weights at p (interpolated, or exact by eq. 10 from the original model).
    #[pyo3(signature = (p, *, exact=false, clamp=false))]
    fn weights_at<'py>(&self, py: Python<'py>, p: Vec<f64>, exact: bool, clamp: bool) -> PyResult<Vec<Bound<'py, PyArray1<f64>>>> {
        Ok(self.weights_rows(py, &p, exact, clamp)?.iter().map(|w| vector(py, w)).collect())
    }
    /// S(p) (rows × cols) with interpolated or exact weights.
    #[pyo3(signature = (p, *, exact=false, clamp=false))]
    fn evaluate<'py>(&self, py: Python<'py>, p: Vec<f64>, exact: bool, clamp: bool) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let w = self.weights_rows(py, &p, exact, clamp)?;
        let (r, c) = self.tp.shape();
        let mut out = vec![0.0; r * c];
        self.tp.combine(&w, &mut out).map_err(|e| to_py(py, e.into()))?;
        Ok(mat(py, &Mat::from_fn(r, c, |i, j| out[i * c + j])))
    }
    /// Vertex weights ∏ₙ wₙ(pₙ) at p (length R, the order of `vertices`).
    #[pyo3(signature = (p, *, clamp=false))]
    fn vertex_weights<'py>(&self, py: Python<'py>, p: Vec<f64>, clamp: bool) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let w = self.interpolated(py, &p, clamp)?;
        Ok(vector(py, &self.tp.vertex_weights(&w)))
    }
    /// The Lyapunov weights over `modes` and the bounds on their rates for |ṗ_n| ≤ `rates[n]`:
    /// (modes, assignment of every vertex, bounds φ_l).
    fn weight_rates(&self, py: Python<'_>, modes: Vec<usize>, rates: Vec<f64>) -> PyResult<(Vec<usize>, Vec<usize>, Vec<f64>)> {
        let w = self.tp.weight_rates(&modes, &rates).map_err(|e| to_py(py, e.into()))?;
        Ok((w.modes, w.assignment, w.bounds))
    }
    /// Convex hull of every mode (`kinds`: one name per mode). Returns a new TPModel with
    /// `hull_report`.
    #[pyo3(signature = (kinds, *, seed=0))]
    fn hull(&self, py: Python<'_>, kinds: Vec<String>, seed: u64) -> PyResult<PyTpModel> {
        let settings = kinds
            .iter()
            .map(|k| option::<HullKind>(py, k).map(|kind| HullSettings { kind, seed, ..Default::default() }))
            .collect::<PyResult<Vec<_>>>()?;
        let (tp, diags) = native(py, || convex_hull(&self.tp, &settings).map_err(tpkit::Error::from))?;
        let names = diags.iter().map(|d| kind_name(&d.kind)).collect();
        Ok(PyTpModel { tp, model: self.model.clone(), report: self.report.clone(), hull: Some(diags), hull_kinds: Some(names) })
    }
    /// The hull of every mode chosen by an objective (larger is better): the largest verified
    /// state-feedback decay rate of the vertex systems (needs `states`, `inputs`), or
    /// `objective(native_model) -> float | None`. Returns (model, choice).
    #[pyo3(signature = (*, states=None, inputs=None, objective=None, kinds=None, seeds=vec![0, 1, 2], polygon_vertices=vec![4, 5, 6], passes=2, bounds=true, tol=1e-3, max_rate=1e3))]
    #[allow(clippy::too_many_arguments)]
    fn auto_hull(
        &self,
        py: Python<'_>,
        states: Option<usize>,
        inputs: Option<usize>,
        objective: Option<Py<PyAny>>,
        kinds: Option<Vec<String>>,
        seeds: Vec<u64>,
        polygon_vertices: Vec<usize>,
        passes: usize,
        bounds: bool,
        tol: f64,
        max_rate: f64,
    ) -> PyResult<(PyTpModel, PyHullChoice)> {
        use std::sync::Mutex;
        use tpkit::core::hull::HullChoiceSettings;
        use tpkit::hull_choice::{HullObjective, auto_hull};
        let mut settings = HullChoiceSettings { seeds, polygon_vertices, passes, ..Default::default() };
        if let Some(k) = kinds {
            settings.kinds = k.iter().map(|k| option::<HullKind>(py, k)).collect::<PyResult<_>>()?;
        }
        let raised: Mutex<Option<PyErr>> = Mutex::new(None);
        let auto = match objective {
            Some(f) => {
                let mut call = |m: &TpModel| -> tpkit::Result<Option<f64>> {
                    Python::attach(|py| {
                        let out = f.call1(py, (PyTpModel::new(m.clone()),)).and_then(|v| v.extract::<Option<f64>>(py));
                        out.map_err(|e| {
                            *raised.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
                            tpkit::Error::Settings("the hull objective raised an exception".into())
                        })
                    })
                };
                let r = native(py, || auto_hull(&self.tp, &mut HullObjective::Custom(&mut call), &settings, false));
                if let Some(e) = raised.lock().unwrap_or_else(|p| p.into_inner()).take() {
                    return Err(e);
                }
                r?
            }
            None => {
                let (Some(n), Some(m)) = (states, inputs) else {
                    return Err(tpkit_error(
                        py,
                        "InvalidInputError",
                        "the decay-rate objective needs n_states and n_inputs (or give objective=)",
                    ));
                };
                let mut d = tpkit::lmi::DecayObjective::new(n, m);
                d.search = tpkit::lmi::DecaySearchSettings { tol, max_rate, ..Default::default() };
                native(py, || auto_hull(&self.tp, &mut HullObjective::DecayRate(Box::new(d)), &settings, bounds))?
            }
        };
        let c = &auto.choice;
        let candidates = c
            .candidates
            .iter()
            .map(|k| {
                let modes = k.modes.iter().map(option_label).collect();
                Py::new(py, PyHullCandidate { modes, vertices: k.vertices, value: k.value, stage: k.stage.clone() })
            })
            .collect::<PyResult<_>>()?;
        let bounds = auto
            .bounds
            .iter()
            .map(|b| Py::new(py, PyDecayBound { mode: b.mode, points: b.points, rate: b.rate, refused: b.refused, solves: b.solves }))
            .collect::<PyResult<_>>()?;
        let choice = PyHullChoice {
            modes: c.modes.iter().map(option_label).collect(),
            value: c.value,
            candidates,
            refused: c.refused.iter().map(|r| (r.mode, option_label(&r.option), r.reason.clone())).collect(),
            bounds,
        };
        let names = c.diagnostics.iter().map(|d| kind_name(&d.kind)).collect();
        let tp = PyTpModel {
            tp: c.model.clone(),
            model: self.model.clone(),
            report: self.report.clone(),
            hull: Some(c.diagnostics.clone()),
            hull_kinds: Some(names),
        };
        Ok((tp, choice))
    }
    /// Max and mean error against the original model on seeded random points.
    #[pyo3(signature = (points=200, seed=1))]
    fn accuracy(&self, py: Python<'_>, points: usize, seed: u64) -> PyResult<PyAccuracyReport> {
        let m = self
            .model
            .as_ref()
            .ok_or_else(|| tpkit_error(py, "InvalidInputError", "accuracy needs the original model (this TP model has none)"))?;
        let m = m.as_model();
        let rep = native(py, || accuracy(m.as_ref(), &self.tp, points, seed).map_err(tpkit::Error::from))?;
        Ok(PyAccuracyReport::from(&rep))
    }
    /// Writes the model to `path` (JSON, format "tpkit.tp_model"; read it with `tpkit.load`).
    fn save(&self, py: Python<'_>, path: std::path::PathBuf) -> PyResult<()> {
        tpkit::io::write(&path, &TpModelFile::of(&self.tp, self.hull_kinds.clone())).map_err(|e| to_py(py, e))
    }
    fn __repr__(&self) -> String {
        format!("TPModel(ranks={:?}, shape={:?}, vertices={})", self.tp.ranks(), self.tp.shape(), self.tp.vertex_count())
    }
}

fn grid_of(py: Python<'_>, bounds: &[(f64, f64)], points: Vec<Vec<f64>>) -> PyResult<Grid> {
    let omega = Domain::new(bounds).map_err(|e| to_py(py, e.into()))?;
    let spacings: Vec<Spacing> = points.into_iter().map(Spacing::Custom).collect();
    Grid::new(&omega, &spacings).map_err(|e| to_py(py, e.into()))
}

fn rank_selection(py: Python<'_>, ranks: Option<Vec<usize>>, tol: Option<f64>) -> PyResult<RankSelection> {
    Ok(match (ranks, tol) {
        (Some(_), Some(_)) => return Err(tpkit_error(py, "InvalidInputError", "give ranks or tol, not both")),
        (Some(r), None) => RankSelection::Cap(r),
        (None, Some(t)) => RankSelection::Relative(t),
        (None, None) => RankSelection::Exact,
    })
}

/// Runs `f` with the native progress reports going to the Python callable `reporter`
/// (`reporter(stage, done, total, unit)`), when there is one. A reporter that raises is ignored
/// (progress must not stop the work).
pub(crate) fn with_reporter<T>(reporter: Option<Py<PyAny>>, f: impl FnOnce() -> T) -> T {
    match reporter {
        None => f(),
        Some(cb) => tpkit::core::progress::with_progress(
            std::sync::Arc::new(move |p: &tpkit::core::progress::Progress| {
                Python::attach(|py| {
                    let _ = cb.call1(py, (p.stage, p.done, p.total, p.unit));
                });
            }),
            f,
        ),
    }
}

/// The TP model transformation of `model` on the grid (see `tpkit.transform`).
#[pyfunction]
#[pyo3(signature = (model, bounds, grid, *, shape, nparams, vectorized=false, ranks=None, tol=None, mask="auto", accuracy_points=200, seed=1, max_samples=Some(1_000_000_000), sampling="full", check_points=500, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn transform(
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
    sampling: &str,
    check_points: usize,
    progress: Option<Py<PyAny>>,
) -> PyResult<PyTpModel> {
    let sampling = match sampling {
        "full" => Sampling::Full,
        "cross" => Sampling::Cross(CrossSettings { check_points, seed, ..Default::default() }),
        other => return Err(tpkit_error(py, "InvalidInputError", &format!("sampling must be 'full' or 'cross', got {other:?}"))),
    };
    let handle = ModelHandle::from_py(&model, nparams, shape, vectorized)?;
    let grid = grid_of(py, &bounds, grid)?;
    let settings = TransformSettings {
        sampling,
        hosvd: HosvdSettings {
            ranks: rank_selection(py, ranks, tol)?,
            mask: option::<MaskSource>(py, mask)?,
            max_samples: max_samples.unwrap_or(u64::MAX),
            ..Default::default()
        },
        accuracy_points,
        seed,
    };
    let (tp, rep) = {
        let m = handle.as_model();
        native(py, || with_reporter(progress, || tp_transform(m.as_ref(), &grid, &settings).map_err(tpkit::Error::from)))?
    };
    Ok(PyTpModel { tp, model: Some(handle), report: Some(rep), hull: None, hull_kinds: None })
}

/// The TP model transformation of samples on a grid (see `tpkit.transform_samples`).
#[pyfunction]
#[pyo3(signature = (samples, bounds, grid, *, ranks=None, tol=None))]
pub fn transform_samples(
    py: Python<'_>,
    samples: PyReadonlyArrayDyn<'_, f64>,
    bounds: Vec<(f64, f64)>,
    grid: Vec<Vec<f64>>,
    ranks: Option<Vec<usize>>,
    tol: Option<f64>,
) -> PyResult<PyTpModel> {
    let grid = grid_of(py, &bounds, grid)?;
    let dims = samples.shape().to_vec();
    let n = grid.dim();
    if dims.len() != n + 2 || dims[..n] != grid.sizes()[..] {
        return Err(tpkit_error(
            py,
            "ShapeError",
            &format!("samples must have shape grid sizes + (rows, cols) = {:?} + (rows, cols), got {dims:?}", grid.sizes()),
        ));
    }
    let data: Vec<f64> = samples.as_array().iter().copied().collect();
    let table = SampleTable::new(grid.clone(), (dims[n], dims[n + 1]), data).map_err(|e| to_py(py, e.into()))?;
    let settings = TransformSettings {
        hosvd: HosvdSettings { ranks: rank_selection(py, ranks, tol)?, mask: MaskSource::None, ..Default::default() },
        sampling: Sampling::Full,
        // Random points are not on the grid, where the table has no values.
        accuracy_points: 0,
        seed: 0,
    };
    let (tp, rep) = native(py, || tp_transform(&table, &grid, &settings).map_err(tpkit::Error::from))?;
    Ok(PyTpModel { tp, model: None, report: Some(rep), hull: None, hull_kinds: None })
}

/// A TP model from its core (I₁, …, I_N, rows, cols), weighting matrices (Mₙ × Iₙ) and grid
/// points per axis (see `tpkit.TPModel.from_arrays`).
#[pyfunction]
pub fn tp_model_from_arrays(
    py: Python<'_>,
    core: PyReadonlyArrayDyn<'_, f64>,
    weights: Vec<PyReadonlyArray2<'_, f64>>,
    bounds: Vec<(f64, f64)>,
    grid: Vec<Vec<f64>>,
) -> PyResult<PyTpModel> {
    let grid = grid_of(py, &bounds, grid)?;
    let dims = core.shape().to_vec();
    let n = grid.dim();
    let ranks: Vec<usize> = weights.iter().map(|w| w.shape()[1]).collect();
    if dims.len() != n + 2 || dims[..n] != ranks[..] {
        return Err(tpkit_error(
            py,
            "ShapeError",
            &format!("core must have shape (I_1, ..., I_N, rows, cols) with I_n the columns of the weights {ranks:?}, got {dims:?}"),
        ));
    }
    let w: Vec<Mat<f64>> = weights
        .iter()
        .map(|w| {
            let a = w.as_array();
            Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[[i, j]])
        })
        .collect();
    let core: Vec<f64> = core.as_array().iter().copied().collect();
    let tp = TpModel::from_parts(grid, (dims[n], dims[n + 1]), core, w).map_err(|e| to_py(py, e.into()))?;
    Ok(PyTpModel::new(tp))
}

/// (W, T, diagnostics) of [`hull_weights`].
type HullWeights<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, PyHullDiagnostics);

/// Hull of a bare weighting matrix U (M × r): returns (W, T, diagnostics).
#[pyfunction]
#[pyo3(signature = (u, kind, *, seed=0))]
pub fn hull_weights<'py>(py: Python<'py>, u: PyReadonlyArray2<'py, f64>, kind: &str, seed: u64) -> PyResult<HullWeights<'py>> {
    let a = u.as_array();
    let m = Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[[i, j]]);
    let s = HullSettings { kind: option::<HullKind>(py, kind)?, seed, ..Default::default() };
    let h = native(py, || hull(m.as_ref(), &s).map_err(tpkit::Error::from))?;
    Ok((mat(py, &h.w), mat(py, &h.t), PyHullDiagnostics(h.diagnostics)))
}

/// A TP model from its file form (hull kinds kept).
pub fn from_file(py: Python<'_>, f: &TpModelFile) -> PyResult<PyTpModel> {
    let tp = f.model().map_err(|e| to_py(py, e.into()))?;
    Ok(PyTpModel { hull_kinds: f.hull.clone(), ..PyTpModel::new(tp) })
}
