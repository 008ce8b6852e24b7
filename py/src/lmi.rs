//! LMI designs across the boundary: Theorem 1 and its halves, the decay-rate search, typed
//! results (no dicts), fingerprints of vertex data, and design files.

use crate::convert::{mats, option, rows, stack, vector};
use crate::errors::{native, to_py, tpkit_error};
use numpy::{PyArray1, PyArray3, PyReadonlyArray3};
use pyo3::prelude::*;
use tpkit::core::OptionName;
use tpkit::lmi::{
    BlockCheck, ControllerDesign, ControllerObjective, ControllerSettings, DecaySearchReport, DecaySearchSettings, DecayTarget, DesignKind,
    Disk, FinslerRate, LmiStatus, LyapunovDependence, ObserverDesign, ObserverObjective, ObserverSettings, ParameterDependentSearch,
    ParameterDependentSearchReport, ParameterDependentSettings, PoleRegion, PolytopicSystem, Relaxation, Scaling, SearchMethod, SearchStep,
    Verification,
};

/// One verified LMI block: its smallest eigenvalue against its margin.
#[pyclass(name = "BlockCheck", module = "tpkit._tpkit", frozen, get_all)]
#[derive(Clone)]
pub struct PyBlockCheck {
    /// Which block ("vertex 3", "pair (0, 5)", …).
    label: String,
    /// λ_min of the block at the solution.
    min_eigenvalue: f64,
    /// The margin it had to clear.
    margin: f64,
    /// Whether it did.
    passed: bool,
}

impl From<&BlockCheck> for PyBlockCheck {
    fn from(b: &BlockCheck) -> Self {
        PyBlockCheck { label: b.label.clone(), min_eigenvalue: b.min_eigenvalue, margin: b.margin, passed: b.passed }
    }
}

#[pymethods]
impl PyBlockCheck {
    fn __repr__(&self) -> String {
        format!(
            "BlockCheck({:?}, min_eigenvalue={:.3e}, margin={:.1e}, passed={})",
            self.label,
            self.min_eigenvalue,
            self.margin,
            crate::convert::pybool(self.passed)
        )
    }
}

/// The independent check of a solution: every block's eigenvalues recomputed.
#[pyclass(name = "Verification", module = "tpkit._tpkit", frozen)]
pub struct PyVerification(Verification);

#[pymethods]
impl PyVerification {
    /// Whether every block passed.
    #[getter]
    fn passed(&self) -> bool {
        self.0.passed
    }
    /// The worst λ_min − margin.
    #[getter]
    fn worst_slack(&self) -> f64 {
        self.0.worst_slack
    }
    /// The block with the worst slack.
    #[getter]
    fn worst_block(&self) -> String {
        self.0.worst_block.clone()
    }
    /// Every block checked.
    #[getter]
    fn blocks(&self) -> Vec<PyBlockCheck> {
        self.0.blocks.iter().map(PyBlockCheck::from).collect()
    }
    /// The blocks that failed.
    #[getter]
    fn failing(&self) -> Vec<PyBlockCheck> {
        self.0.blocks.iter().filter(|b| !b.passed).map(PyBlockCheck::from).collect()
    }
    fn __repr__(&self) -> String {
        format!(
            "Verification(passed={}, blocks={}, worst_slack={:.3e})",
            crate::convert::pybool(self.0.passed),
            self.0.blocks.len(),
            self.0.worst_slack
        )
    }
}

/// One half of a design as Rust holds it.
#[derive(Clone)]
pub enum Part {
    /// State feedback F_r.
    Controller(Box<ControllerDesign>),
    /// Observer K_r.
    Observer(Box<ObserverDesign>),
}

/// One half of a design (controller or observer): status, rates, gains, Lyapunov matrix,
/// bound and verification.
#[pyclass(name = "DesignPart", module = "tpkit._tpkit", frozen)]
#[derive(Clone)]
pub struct PyDesignPart(pub Part);

impl PyDesignPart {
    fn common(&self) -> (LmiStatus, f64, f64, Option<f64>, Option<f64>, usize, &tpkit::lmi::LmiSolution) {
        match &self.0 {
            Part::Controller(c) => {
                (c.status, c.decay_rate, c.rate_margin, c.certified_decay_rate, c.vertex_abscissa, c.solves, &c.solution)
            }
            Part::Observer(o) => (o.status, o.decay_rate, o.rate_margin, o.certified_decay_rate, o.vertex_abscissa, o.solves, &o.solution),
        }
    }
}

#[pymethods]
impl PyDesignPart {
    /// "controller" or "observer".
    #[getter]
    fn part(&self) -> &'static str {
        match self.0 {
            Part::Controller(_) => "controller",
            Part::Observer(_) => "observer",
        }
    }
    /// The status name (see `tpkit.LmiStatus`).
    #[getter]
    fn status(&self) -> &'static str {
        self.common().0.name()
    }
    /// The decay rate claimed, 1/s.
    #[getter]
    fn decay_rate(&self) -> f64 {
        self.common().1
    }
    /// The margin δ the LMIs were solved above the claimed rate.
    #[getter]
    fn rate_margin(&self) -> f64 {
        self.common().2
    }
    /// The rate the returned matrices certify (≥ `decay_rate` when solved).
    #[getter]
    fn certified_decay_rate(&self) -> Option<f64> {
        self.common().3
    }
    /// max over vertices of the spectral abscissa of the closed-loop vertex matrix.
    #[getter]
    fn vertex_abscissa(&self) -> Option<f64> {
        self.common().4
    }
    /// Clarabel solves used.
    #[getter]
    fn solves(&self) -> usize {
        self.common().5
    }
    /// Gains per vertex: F_r (R, m, n) or K_r (R, n, q); None when not solved.
    #[getter]
    fn gains<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray3<f64>>> {
        let g = match &self.0 {
            Part::Controller(c) => c.gains.as_ref(),
            Part::Observer(o) => o.gains.as_ref(),
        };
        g.map(|g| stack(py, g))
    }
    /// The Lyapunov matrix: X = P₁⁻¹ (controller) or P = P₂ (observer), (n, n); for a
    /// parameter-dependent design the stack of P_l, (L, n, n), V = xᵀ(Σ_l w̄_l P_l)x.
    #[getter]
    fn lyapunov<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyAny>> {
        match &self.0 {
            Part::Controller(c) => match (&c.x, &c.parameter_dependent) {
                (Some(x), _) => Some(rows(py, x).into_any()),
                (None, Some(pd)) => Some(stack(py, &pd.matrices).into_any()),
                (None, None) => None,
            },
            Part::Observer(o) => o.p.as_ref().map(|m| rows(py, m).into_any()),
        }
    }
    /// For a parameter-dependent design: (assignment π(r) of every vertex, rate bounds φ_l,
    /// Finsler scale μ); None otherwise.
    #[getter]
    fn lyapunov_dependence(&self) -> Option<(Vec<usize>, Vec<f64>, f64)> {
        match &self.0 {
            Part::Controller(c) => c.parameter_dependent.as_ref().map(|p| (p.assignment.clone(), p.rate_bounds.clone(), p.finsler)),
            Part::Observer(_) => None,
        }
    }
    /// The controller's input bound μ or the observer's gain bound κ, when minimised.
    #[getter]
    fn bound(&self) -> Option<f64> {
        match &self.0 {
            Part::Controller(c) => c.input_bound,
            Part::Observer(o) => o.gain_bound,
        }
    }
    /// The exact power-of-two state scaling the LMIs were solved in.
    #[getter]
    fn state_scaling<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let s = match &self.0 {
            Part::Controller(c) => &c.scaling,
            Part::Observer(o) => &o.scaling,
        };
        vector(py, &s.state)
    }
    /// The independent verification of every block.
    #[getter]
    fn verification(&self) -> PyVerification {
        PyVerification(self.common().6.verification.clone())
    }
    /// Clarabel's own status.
    #[getter]
    fn solver_status(&self) -> String {
        self.common().6.solver_status.clone()
    }
    /// Clarabel's solve time, s.
    #[getter]
    fn solve_time(&self) -> f64 {
        self.common().6.solve_time
    }
    /// Clarabel's iterations.
    #[getter]
    fn iterations(&self) -> u32 {
        self.common().6.iterations
    }
    fn __repr__(&self) -> String {
        format!(
            "DesignPart({}, status={}, decay_rate={}, bound={})",
            self.part(),
            self.status(),
            self.decay_rate(),
            crate::convert::opt(self.bound())
        )
    }
}

/// One solve of the decay-rate search.
#[pyclass(name = "SearchStep", module = "tpkit._tpkit", frozen, get_all)]
pub struct PySearchStep {
    /// "controller" or "observer".
    part: &'static str,
    /// "Margin" (the margin problem) or "Design" (the design itself).
    kind: &'static str,
    /// Why this rate was probed.
    rule: &'static str,
    /// The rate probed, 1/s.
    rate: f64,
    /// The margin t(α), for margin steps.
    margin: Option<f64>,
    /// The rate the point certifies.
    certified: Option<f64>,
    /// Whether the rate was feasible.
    feasible: bool,
    /// The solve's status name.
    status: &'static str,
    /// Clarabel solves of the step.
    solves: usize,
    /// Seconds.
    seconds: f64,
}

impl From<&SearchStep> for PySearchStep {
    fn from(s: &SearchStep) -> Self {
        PySearchStep {
            part: s.part.name(),
            kind: s.kind.name(),
            rule: s.rule.name(),
            rate: s.rate,
            margin: s.margin,
            certified: s.certified,
            feasible: s.feasible,
            status: s.status.name(),
            solves: s.solves,
            seconds: s.seconds,
        }
    }
}

#[pymethods]
impl PySearchStep {
    fn __repr__(&self) -> String {
        format!(
            "SearchStep({}, {}, rule={}, rate={}, feasible={})",
            self.part,
            self.kind,
            self.rule,
            self.rate,
            crate::convert::pybool(self.feasible)
        )
    }
}

/// The search's report.
#[pyclass(name = "DecaySearchReport", module = "tpkit._tpkit", frozen)]
pub struct PyDecaySearchReport(DecaySearchReport);

#[pymethods]
impl PyDecaySearchReport {
    /// The outcome name (see `tpkit.SearchOutcome`).
    #[getter]
    fn outcome(&self) -> &'static str {
        self.0.outcome.name()
    }
    /// The search method's name.
    #[getter]
    fn method(&self) -> &'static str {
        self.0.method.name()
    }
    /// The rate of the verified design (the controller's for output feedback).
    #[getter]
    fn decay_rate(&self) -> Option<f64> {
        self.0.decay_rate
    }
    /// The observer's rate of that design.
    #[getter]
    fn observer_decay_rate(&self) -> Option<f64> {
        self.0.observer_decay_rate
    }
    /// (largest certified, smallest infeasible or inf).
    #[getter]
    fn bracket(&self) -> (f64, f64) {
        (self.0.bracket.0, self.0.bracket.1.unwrap_or(f64::INFINITY))
    }
    /// The part whose LMIs limit the rate, when known.
    #[getter]
    fn limited_by(&self) -> Option<&'static str> {
        self.0.limited_by.map(|p| p.name())
    }
    /// Clarabel solves in all.
    #[getter]
    fn solves(&self) -> usize {
        self.0.solves
    }
    /// Every solve.
    #[getter]
    fn steps(&self) -> Vec<PySearchStep> {
        self.0.steps.iter().map(PySearchStep::from).collect()
    }
    /// Seconds in all.
    #[getter]
    fn seconds(&self) -> f64 {
        self.0.seconds
    }
    /// One line on the outcome.
    #[getter]
    fn message(&self) -> String {
        self.0.message.clone()
    }
}

fn system<'py>(
    py: Python<'py>,
    a: &PyReadonlyArray3<'py, f64>,
    b: &PyReadonlyArray3<'py, f64>,
    c: &PyReadonlyArray3<'py, f64>,
) -> PyResult<PolytopicSystem> {
    PolytopicSystem::new(mats(a), mats(b), mats(c)).map_err(|e| to_py(py, e.into()))
}

/// A pole region as it crosses from Python: ((disk centre, radius) or None, damping, speed).
type RegionSpec = (Option<(f64, f64)>, Option<f64>, Option<f64>);

fn region(spec: Option<RegionSpec>) -> PoleRegion {
    spec.map_or_else(PoleRegion::default, |(disk, min_damping, max_speed)| PoleRegion {
        disk: disk.map(|(center, radius)| Disk { center, radius }),
        min_damping,
        max_speed,
    })
}

fn scaling(on: bool) -> Scaling {
    if on { Scaling::Auto } else { Scaling::Off }
}

/// (status, failed part, message, controller, observer) of a design.
type Designed = (&'static str, Option<&'static str>, String, Option<PyDesignPart>, Option<PyDesignPart>);

/// Theorem 1 (or one half, `which`) on vertex systems A (R,n,n), B (R,n,m), C (R,q,n).
#[pyfunction]
#[pyo3(signature = (a, b, c, decay_rate, observer_decay_rate, *, objective, initial_state_bound, input_bound, output_bound, observer_objective, pairs, relaxation, pole_region, observer_pole_region, strict_margin, which, scaling_on))]
#[allow(clippy::too_many_arguments)]
pub fn synthesize<'py>(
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
    relaxation: &str,
    pole_region: Option<RegionSpec>,
    observer_pole_region: Option<RegionSpec>,
    strict_margin: f64,
    which: &str,
    scaling_on: bool,
) -> PyResult<Designed> {
    let sys = system(py, &a, &b, &c)?;
    let relaxation = option::<Relaxation>(py, relaxation)?;
    let (pole_region, observer_pole_region) = (region(pole_region), region(observer_pole_region));
    let cs = ControllerSettings {
        decay_rate,
        objective: option::<ControllerObjective>(py, objective)?,
        initial_state_bound,
        input_bound,
        output_bound,
        pairs,
        relaxation,
        pole_region,
        strict_margin,
        scaling: scaling(scaling_on),
        ..Default::default()
    };
    let os = ObserverSettings {
        decay_rate: observer_decay_rate,
        objective: option::<ObserverObjective>(py, observer_objective)?,
        pairs,
        relaxation,
        pole_region: observer_pole_region,
        strict_margin,
        scaling: scaling(scaling_on),
        ..Default::default()
    };
    let ctrl = |d: ControllerDesign| Some(PyDesignPart(Part::Controller(Box::new(d))));
    let obs = |d: ObserverDesign| Some(PyDesignPart(Part::Observer(Box::new(d))));
    match option::<DesignKind>(py, which)? {
        DesignKind::StateFeedback => {
            let d = native(py, || Ok(tpkit::lmi::decay_state_feedback(&sys, &cs)?))?;
            Ok((d.status.name(), None, format!("controller: {}", d.status.name()), ctrl(d), None))
        }
        DesignKind::Observer => {
            let d = native(py, || Ok(tpkit::lmi::decay_observer(&sys, &os)?))?;
            Ok((d.status.name(), None, format!("observer: {}", d.status.name()), None, obs(d)))
        }
        DesignKind::OutputFeedback => {
            let d = native(py, || Ok(tpkit::lmi::output_feedback(&sys, &cs, &os)?))?;
            Ok((d.status.name(), d.failed_part.map(|p| p.name()), d.message, ctrl(d.controller), obs(d.observer)))
        }
    }
}

/// The largest decay rate of a design and the verified design at it: (report, controller,
/// observer).
#[pyfunction]
#[pyo3(signature = (a, b, c, *, design, objective, initial_state_bound, observer_objective, observer_factor, pairs, relaxation, pole_region, observer_pole_region, tol, max_rate, method, scaling_on, progress=None))]
#[allow(clippy::too_many_arguments)]
pub fn decay_search<'py>(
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
    relaxation: &str,
    pole_region: Option<RegionSpec>,
    observer_pole_region: Option<RegionSpec>,
    tol: f64,
    max_rate: f64,
    method: &str,
    scaling_on: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<(PyDecaySearchReport, Option<PyDesignPart>, Option<PyDesignPart>)> {
    let sys = system(py, &a, &b, &c)?;
    let relaxation = option::<Relaxation>(py, relaxation)?;
    let cs = ControllerSettings {
        objective: option::<ControllerObjective>(py, objective)?,
        initial_state_bound,
        pairs,
        relaxation,
        pole_region: region(pole_region),
        scaling: scaling(scaling_on),
        ..Default::default()
    };
    let os = ObserverSettings {
        objective: option::<ObserverObjective>(py, observer_objective)?,
        pairs,
        relaxation,
        pole_region: region(observer_pole_region),
        scaling: scaling(scaling_on),
        ..Default::default()
    };
    let target = match option::<DesignKind>(py, design)? {
        DesignKind::StateFeedback => DecayTarget::StateFeedback(cs),
        DesignKind::Observer => DecayTarget::Observer(os),
        DesignKind::OutputFeedback => DecayTarget::OutputFeedback { controller: cs, observer: os, observer_factor },
    };
    let settings = DecaySearchSettings { tol, max_rate, method: option::<SearchMethod>(py, method)?, ..Default::default() };
    let found = native(py, || crate::core::with_reporter(progress, || Ok(tpkit::lmi::max_decay_rate(&sys, &target, &settings)?)))?;
    Ok((
        PyDecaySearchReport(found.report),
        found.controller.map(|d| PyDesignPart(Part::Controller(Box::new(d)))),
        found.observer.map(|d| PyDesignPart(Part::Observer(Box::new(d)))),
    ))
}

fn dependence(assignment: Vec<usize>, rate_bounds: Vec<f64>) -> LyapunovDependence {
    LyapunovDependence { assignment, rate_bounds }
}

/// State feedback with a parameter-dependent Lyapunov function (Mozelli et al. 2009).
#[pyfunction]
#[pyo3(signature = (a, b, c, decay_rate, *, assignment, rate_bounds, finsler, pairs, relaxation, scaling_on))]
#[allow(clippy::too_many_arguments)]
pub fn parameter_dependent<'py>(
    py: Python<'py>,
    a: PyReadonlyArray3<'py, f64>,
    b: PyReadonlyArray3<'py, f64>,
    c: PyReadonlyArray3<'py, f64>,
    decay_rate: f64,
    assignment: Vec<usize>,
    rate_bounds: Vec<f64>,
    finsler: f64,
    pairs: bool,
    relaxation: &str,
    scaling_on: bool,
) -> PyResult<Designed> {
    let sys = system(py, &a, &b, &c)?;
    let s = ParameterDependentSettings {
        decay_rate,
        finsler,
        pairs,
        relaxation: option::<Relaxation>(py, relaxation)?,
        scaling: scaling(scaling_on),
        ..Default::default()
    };
    let dep = dependence(assignment, rate_bounds);
    let d = native(py, || Ok(tpkit::lmi::parameter_dependent_state_feedback(&sys, &dep, &s)?))?;
    Ok((
        d.status.name(),
        None,
        format!("controller (parameter-dependent Lyapunov function): {}", d.status.name()),
        Some(PyDesignPart(Part::Controller(Box::new(d)))),
        None,
    ))
}

/// What one Finsler scale μ gave in a parameter-dependent rate search.
#[pyclass(name = "FinslerRate", module = "tpkit._tpkit", frozen, get_all)]
pub struct PyFinslerRate {
    /// μ, s.
    finsler: f64,
    /// The largest verified rate found with it.
    rate: Option<f64>,
    /// Whether it was searched to the tolerance (False: it could not beat an earlier μ).
    complete: bool,
    /// Clarabel solves spent on it.
    solves: usize,
}

impl From<&FinslerRate> for PyFinslerRate {
    fn from(f: &FinslerRate) -> Self {
        PyFinslerRate { finsler: f.finsler, rate: f.rate, complete: f.complete, solves: f.solves }
    }
}

#[pymethods]
impl PyFinslerRate {
    fn __repr__(&self) -> String {
        format!(
            "FinslerRate(finsler={}, rate={}, complete={})",
            self.finsler,
            crate::convert::opt(self.rate),
            crate::convert::pybool(self.complete)
        )
    }
}

/// The report of a parameter-dependent rate search.
#[pyclass(name = "ParameterDependentReport", module = "tpkit._tpkit", frozen)]
pub struct PyParameterDependentReport(ParameterDependentSearchReport);

#[pymethods]
impl PyParameterDependentReport {
    /// The largest verified rate over all μ.
    #[getter]
    fn rate(&self) -> Option<f64> {
        self.0.rate
    }
    /// Per μ, in the order tried.
    #[getter]
    fn per_finsler(&self) -> Vec<PyFinslerRate> {
        self.0.per_finsler.iter().map(PyFinslerRate::from).collect()
    }
    /// Clarabel solves in all.
    #[getter]
    fn solves(&self) -> usize {
        self.0.solves
    }
    /// Seconds in all.
    #[getter]
    fn seconds(&self) -> f64 {
        self.0.seconds
    }
}

/// The largest decay rate with a parameter-dependent Lyapunov function: (report, design).
#[pyfunction]
#[pyo3(signature = (a, b, c, *, assignment, rate_bounds, finsler, refine, tol, max_rate, pairs, relaxation, scaling_on))]
#[allow(clippy::too_many_arguments)]
pub fn parameter_dependent_search<'py>(
    py: Python<'py>,
    a: PyReadonlyArray3<'py, f64>,
    b: PyReadonlyArray3<'py, f64>,
    c: PyReadonlyArray3<'py, f64>,
    assignment: Vec<usize>,
    rate_bounds: Vec<f64>,
    finsler: Vec<f64>,
    refine: bool,
    tol: f64,
    max_rate: f64,
    pairs: bool,
    relaxation: &str,
    scaling_on: bool,
) -> PyResult<(PyParameterDependentReport, Option<PyDesignPart>)> {
    let sys = system(py, &a, &b, &c)?;
    let s = ParameterDependentSettings {
        pairs,
        relaxation: option::<Relaxation>(py, relaxation)?,
        scaling: scaling(scaling_on),
        ..Default::default()
    };
    let search = ParameterDependentSearch { finsler, refine, tol, max_rate, ..Default::default() };
    let dep = dependence(assignment, rate_bounds);
    let mut found = native(py, || Ok(tpkit::lmi::max_parameter_dependent_rate(&sys, &dep, &s, &search)?))?;
    let design = found.design.take().map(|d| PyDesignPart(Part::Controller(Box::new(d))));
    Ok((PyParameterDependentReport(found), design))
}

/// The fingerprint of vertex data (16 hex digits; see `PolytopicSystem::fingerprint`).
#[pyfunction]
pub fn fingerprint<'py>(
    py: Python<'py>,
    a: PyReadonlyArray3<'py, f64>,
    b: PyReadonlyArray3<'py, f64>,
    c: PyReadonlyArray3<'py, f64>,
) -> PyResult<String> {
    Ok(format!("{:016x}", system(py, &a, &b, &c)?.fingerprint()))
}

/// What a design was made on: (ranks, grid sizes, hull kinds).
type ModelInfoTuple = (Vec<usize>, Vec<usize>, Option<Vec<String>>);

/// Writes a design file (format "tpkit.design").
#[pyfunction]
#[pyo3(signature = (path, *, fingerprint, status, message, pairs, controller, observer, model, c))]
#[allow(clippy::too_many_arguments)]
pub fn save_design(
    py: Python<'_>,
    path: std::path::PathBuf,
    fingerprint: String,
    status: &str,
    message: String,
    pairs: bool,
    controller: Option<PyRef<'_, PyDesignPart>>,
    observer: Option<PyRef<'_, PyDesignPart>>,
    model: Option<ModelInfoTuple>,
    c: Option<PyReadonlyArray3<'_, f64>>,
) -> PyResult<()> {
    let controller = match controller.map(|c| c.0.clone()) {
        Some(Part::Controller(c)) => Some(*c),
        None => None,
        Some(_) => return Err(tpkit_error(py, "InvalidInputError", "`controller` must be a controller part")),
    };
    let observer = match observer.map(|o| o.0.clone()) {
        Some(Part::Observer(o)) => Some(*o),
        None => None,
        Some(_) => return Err(tpkit_error(py, "InvalidInputError", "`observer` must be an observer part")),
    };
    let file = tpkit::io::DesignFile {
        format: tpkit::io::DESIGN_FORMAT.into(),
        version: tpkit::io::DESIGN_VERSION,
        fingerprint,
        status: option::<LmiStatus>(py, status)?,
        message,
        pairs,
        controller,
        observer,
        model: model.map(|(ranks, grid, hull)| tpkit::io::ModelInfo { ranks, grid, hull }),
        c: c.as_ref().map(crate::convert::nested),
    };
    tpkit::io::write(&path, &file).map_err(|e| to_py(py, e))
}

/// A design file's parts: ((fingerprint, status, message, pairs), controller, observer, model, C).
pub type DesignTuple =
    ((String, &'static str, String, bool), Option<PyDesignPart>, Option<PyDesignPart>, Option<ModelInfoTuple>, Option<Vec<Vec<Vec<f64>>>>);

/// A design file as the parts [`save_design`] took.
pub fn design_tuple(f: tpkit::io::DesignFile) -> DesignTuple {
    (
        (f.fingerprint, f.status.name(), f.message, f.pairs),
        f.controller.map(|c| PyDesignPart(Part::Controller(Box::new(c)))),
        f.observer.map(|o| PyDesignPart(Part::Observer(Box::new(o)))),
        f.model.map(|m| (m.ranks, m.grid, m.hull)),
        f.c,
    )
}
