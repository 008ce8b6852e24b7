//! # tp-sim: models, simulation and response metrics
//!
//! Built-in plant models (the aeroelastic wing of the paper's §5), usable both as nonlinear plants
//! and, through [`tp_core::QlpvModel`], as inputs of the TP model transformation.
#![warn(missing_docs)]

pub mod models;

pub use models::wing::{AeroelasticWing, SignModel, WingConstants, WingParams, WingQlpv};
