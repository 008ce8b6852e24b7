//! # tp-lmi: LMI synthesis on polytopic (TP) models over Clarabel
//!
//! Vertex systems in ([`PolytopicSystem`]), LMIs built as affine matrix expressions ([`Expr`],
//! [`LmiProblem`]), compiled to Clarabel's conic standard form with one PSD cone per block
//! (the svec convention is in [`svec`]), solved, and **verified**: every block's minimum
//! eigenvalue is checked against its margin ([`Verification`]). Infeasibility is a status
//! ([`LmiStatus`]), never a panic or a silent success.
//!
//! The theorems ([`theorems`]) are the decay-rate controller and observer of Tanaka & Wang and
//! their combination, the paper's Theorem 1, with input/output constraints; each design's decay
//! rate is certified from its own matrices ([`certificate`]), the vertex data is scaled exactly
//! before solving ([`scaling`]), and the largest decay rate is found by root finding on an LMI
//! margin with few solves ([`search`]). Their pair conditions can be relaxed ([`relaxation`]:
//! Tuan et al. 2001) and their poles confined to LMI regions ([`pole_region`]: Chilali & Gahinet
//! 1996). Beyond the decay rate: H∞ and H2 designs ([`performance`]), invariant ellipsoids inside
//! Ω ([`invariant`]) and integral action ([`integral`]). The hull chosen by the design's decay
//! rate, and the gridded bound no hull can beat, are scored here ([`hull_objective`]). A parameter-dependent Lyapunov function
//! with bounded weight rates lifts the common quadratic function's ceiling where the weights
//! move slowly ([`parameter_dependent`]: Mozelli, Palhares & Avellar 2009).
//!
//! Clarabel's dense kernels come from `tp-lapack` (pure Rust, on faer) by default, or from the
//! system OpenBLAS with the `openblas` feature.
#![warn(missing_docs)]

#[cfg(feature = "faer-lapack")]
use tp_lapack as _;

// Both would define the same BLAS/LAPACK symbols: refuse at compile time, with the fix.
#[cfg(all(feature = "faer-lapack", feature = "openblas"))]
compile_error!("tp-lmi: enable one LAPACK provider, `faer-lapack` (the default) or `openblas` (with --no-default-features), not both");

pub mod certificate;
pub mod error;
pub mod expr;
pub mod hull_objective;
pub mod integral;
pub mod invariant;
pub mod parameter_dependent;
pub mod performance;
pub mod pole_region;
pub mod problem;
pub mod relaxation;
pub mod scaling;
pub mod search;
pub mod solve;
pub mod svec;
pub mod system;
pub mod theorems;

pub use certificate::{certified_decay_rate, certified_decay_rate_for, certified_decay_rate_slack};
pub use error::{LmiError, Result};
pub use expr::{Expr, MatVar, ScalarVar, SymVar};
pub use hull_objective::{DecayBound, DecayObjective};
pub use integral::{IntegralGains, with_integrators};
pub use invariant::{
    InvariantEllipsoid, InvariantSettings, StateFace, invariant_ellipsoid, state_feedback_ellipsoid, state_feedback_for_region,
};
pub use parameter_dependent::{
    FinslerRate, LyapunovDependence, ParameterDependentLyapunov, ParameterDependentSearch, ParameterDependentSearchReport,
    ParameterDependentSettings, ParameterDependentValues, certified_parameter_dependent_rate, max_parameter_dependent_rate,
    parameter_dependent_state_feedback,
};
pub use performance::{
    PerformanceChannels, PerformanceDesign, PerformanceSettings, h2_state_feedback, hinf_analysis, hinf_observer_loop, hinf_state_feedback,
};
pub use pole_region::{Disk, PoleRegion};
pub use problem::{LmiBlock, LmiEquality, LmiProblem};
pub use relaxation::{PairConditions, Relaxation, SlackValues};
pub use scaling::{Scaling, StateScaling};
pub use search::{
    DecaySearch, DecaySearchReport, DecaySearchSettings, DecayTarget, DesignKind, SearchMethod, SearchOutcome, SearchStep, StepKind,
    StepRule, max_decay_rate,
};
pub use solve::{BlockCheck, LmiSettings, LmiSolution, LmiStatus, Verification, solve, verify};
pub use system::{PolytopicSystem, SAME_INPUT_TOL};
pub use theorems::{
    CANDIDATE_STATUS, ControllerDesign, ControllerObjective, ControllerSettings, DesignPart, ObserverDesign, ObserverObjective,
    ObserverSettings, OutputFeedbackDesign, decay_observer, decay_state_feedback, default_rate_margin, from_rows, output_feedback,
    spectral_abscissa,
};
