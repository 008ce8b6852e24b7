//! # tp-core: the TP model transformation
//!
//! The pipeline of the paper's §3 (Takarics & Baranyi, *Friction Compensation in TP Model Form*):
//!
//! 1. a qLPV model S(p) = [A(p) B(p); C(p) D(p)] ([`QlpvModel`], eq. 6) on a hyper-rectangle
//!    Ω ([`Domain`]) discretised by a [`Grid`] (Step 1);
//! 2. the HOSVD along the parameter modes ([`hosvd()`], eq. 9): per-mode singular values, orthonormal
//!    weighting matrices Uₙ and the core tensor — computed without the full sampled tensor, from
//!    dependency groups ([`DependencyMask`]) or slab by slab (Step 2);
//! 3. the TP model ([`TpModel`], eq. 7) with weights at any point, interpolated or exact
//!    ([`ExactWeights`], eq. 10, in [`weights`]) (Step 3);
//! 4. convex hull manipulation of the weights ([`hull`], Definitions 8–10).
//!
//! ```
//! use tp_core::{Domain, FnModel, Grid, TransformSettings, tp_transform};
//! // A 2 × 2 qLPV matrix with entries separable in (p0, p1).
//! let s = FnModel::new(2, 2, 2, |p, out| {
//!     out.copy_from_slice(&[0.0, 1.0, -1.0 - p[0] * p[0], -0.5 * p[1].cos()]);
//! });
//! let omega = Domain::new(&[(-1.0, 1.0), (0.0, 2.0)]).unwrap();
//! let grid = Grid::equidistant(&omega, &[21, 21]).unwrap();
//! let (tp, report) = tp_transform(&s, &grid, &TransformSettings::default()).unwrap();
//! assert_eq!(report.ranks, vec![2, 2]);
//! assert_eq!(tp.vertex_count(), 4);
//! ```
#![warn(missing_docs)]

pub mod cross;
pub mod domain;
pub mod error;
mod factor;
pub mod file;
pub mod gains;
pub mod grid;
pub mod hosvd;
pub mod hull;
pub mod interrupt;
pub(crate) mod linalg;
pub(crate) mod magnitude;
pub mod model;
pub mod names;
pub mod progress;
pub mod rng;
pub mod sampling;
pub(crate) mod tensor;
pub mod tolerances;
pub mod tp_model;
pub mod transform;
pub mod weight_rates;
pub mod weights;

pub use cross::{CrossCheck, CrossReport, CrossSettings, hosvd_cross};
pub use domain::{Domain, Interval};
pub use error::{CoreError, ModelError, Result};
pub use file::TpModelFile;
pub use gains::Gains;
pub use grid::{Axis, Grid, Spacing};
pub use hosvd::{Hosvd, HosvdSettings, MaskSource, MaskUsed, PROJECTION_SLABS, RankSelection, hosvd, hosvd_full};
pub use model::{DependencyMask, FnModel, Masked, QlpvModel};
pub use names::{OptionName, UnknownName};
pub use sampling::mask::{ProbeSettings, detect_dependencies};
pub use sampling::{SampleTable, Samples, sample};
pub use tolerances::Tolerances;
pub use tp_model::{OutOfDomain, TpModel};
pub use transform::{AccuracyReport, Sampling, TransformReport, TransformSettings, accuracy, random_points, tp_transform};
pub use weight_rates::WeightRates;
pub use weights::ExactWeights;
