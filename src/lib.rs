//! # tpkit
//!
//! TP (tensor product) model transformation, convex hull manipulation and LMI-based control
//! design for qLPV systems, after Takarics & Baranyi, *Friction Compensation in TP Model Form –
//! Aeroelastic Wing as an Example System*.
//!
//! The workspace crates are re-exported: [`core`] (grids, sampling, HOSVD, TP models, hulls),
//! [`lmi`] (LMI synthesis over Clarabel) and [`sim`] (models, simulation, metrics).

pub use tp_core as core;
pub use tp_lmi as lmi;
pub use tp_sim as sim;

pub mod error;
pub mod hull_choice;
pub mod io;
pub mod studies;
pub use studies::wing as study;

pub use error::{Error, Result};
pub use study::{DecayChoice, StudyReport, WingStudySettings, run_wing_study};
pub mod figures;
pub use studies::friction;
