//! # tp-sim: models, simulation and response metrics
//!
//! Plant models (the aeroelastic wing of the paper's §5 and the friction models of §2), usable
//! both as nonlinear plants and, through [`tp_core::QlpvModel`], as inputs of the TP model
//! transformation; a fixed-step RK4 integrator ([`rk4`]); the observer-based TP output-feedback
//! loop of §5.3 ([`closed_loop`]); response metrics ([`metrics`]).
//!
//! tp-sim does not depend on the LMI crate: a TP controller is a TP function (vertex gains plus the
//! plant's weights), so the loop needs only the [`tp_core::TpModel`] and the gain matrices.
#![warn(missing_docs)]

pub mod batch;
mod cell_blend;
pub mod closed_loop;
pub mod control;
pub mod error;
mod horizon;
pub mod metrics;
pub mod models;
pub mod observer_loop;
pub mod response;
pub mod rk4;

pub use batch::{
    BatchDynamics, BatchRun, LEAN_RUN_BYTES, LoopPlant, fixed_batch_obstacle, simulate_batch, simulate_batch_fixed, simulate_vectorized,
};
pub use closed_loop::{ObserverController, Plant, SimSettings, fixed_size_obstacle, simulate, simulate_loop_fixed};
pub use control::{ExactScheduler, Scheduling, TpScheduler, VertexWeights};
pub use error::SimError;
pub use metrics::{MetricSettings, SignalMetrics, signal_metrics};
pub use models::friction::{Friction, LuGre, LuGreStatic};
pub use models::wing::{AeroelasticWing, SignModel, WingConstants, WingParams, WingPlant, WingQlpv};
pub use observer_loop::{
    Dynamics, Integrator, LoopSettings, LoopSpec, ParamSource, QlpvPlant, Schedule, ScheduleFn, SignalFn, WeightUpdate, simulate_loop,
};
pub use response::{Response, Rows, Samples, SimStatus};
