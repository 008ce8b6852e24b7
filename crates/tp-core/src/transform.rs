//! The whole TP model transformation (paper §3.1, Steps 1–3) and its accuracy report.

use crate::cross::{CrossReport, CrossSettings, hosvd_cross};
use crate::error::Result;
use crate::grid::Grid;
use crate::hosvd::{Hosvd, HosvdSettings, MaskUsed, hosvd};
use crate::model::QlpvModel;
use crate::rng::SplitMix64;
use crate::sampling::eval_checked;
use crate::tp_model::{OutOfDomain, TpModel};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Settings of [`tp_transform`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TransformSettings {
    /// HOSVD settings (ranks, mask, tolerances, slab size).
    pub hosvd: HosvdSettings,
    /// How the grid is sampled: in full (streamed, or per entry on a dependency mask), or on
    /// chosen fibres by the cross approximation. Default [`Sampling::Full`].
    #[serde(default)]
    pub sampling: Sampling,
    /// Number of seeded random points of the accuracy report (0 skips it). Default 200.
    pub accuracy_points: usize,
    /// Seed of the accuracy points. Default 1.
    pub seed: u64,
}

impl Default for TransformSettings {
    fn default() -> Self {
        TransformSettings { hosvd: HosvdSettings::default(), sampling: Sampling::Full, accuracy_points: 200, seed: 1 }
    }
}

/// How the transformation samples the model on the grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub enum Sampling {
    /// Every grid point (streamed slab by slab), or every entry on the sub-grid of its own
    /// parameters when a dependency mask is given or detected. (Default.)
    #[default]
    Full,
    /// The Tucker cross approximation ([`crate::cross`]): the model only on chosen fibres, with
    /// an a-posteriori check on held-out grid points. For expensive black boxes.
    Cross(CrossSettings),
}

/// Error of a TP model against its original model on seeded random points of Ω.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AccuracyReport {
    /// Number of points.
    pub points: usize,
    /// Seed of the points.
    pub seed: u64,
    /// max over points of max |S_TP(p) − S(p)| with linearly interpolated weights.
    pub max_abs_interpolated: f64,
    /// mean over points of max-entry error, interpolated weights.
    pub mean_abs_interpolated: f64,
    /// max error with the exact weights of eq. (10) (`None` if they could not be built).
    pub max_abs_exact: Option<f64>,
    /// Why the exact weights could not be built (`None` when they were).
    pub exact_weights_error: Option<String>,
    /// mean error with the exact weights.
    pub mean_abs_exact: Option<f64>,
    /// max |S(p)| over the points: divide by it for a relative error.
    pub max_abs_model: f64,
}

/// Seeded uniform random points of the grid's box (the region the weights are defined on).
pub fn random_points(grid: &Grid, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|_| {
            grid.axes()
                .iter()
                .map(|a| {
                    let p = a.points();
                    rng.range(p[0], p[p.len() - 1])
                })
                .collect()
        })
        .collect()
}

/// Max and mean error of `tp` against `model` on `points` random points (seeded), for both weight
/// evaluations (interpolated and exact, eq. 10).
///
/// # Errors
/// Model failures and shape mismatches.
pub fn accuracy<M: QlpvModel + ?Sized>(model: &M, tp: &TpModel, points: usize, seed: u64) -> Result<AccuracyReport> {
    let pts = random_points(tp.grid(), points, seed);
    let (r, c) = tp.shape();
    let mut s = vec![0.0; r * c];
    let mut t = vec![0.0; r * c];
    let (exact, exact_weights_error) = match tp.exact_weights(model) {
        Ok(e) => (Some(e), None),
        Err(e) => (None, Some(e.to_string())),
    };
    let (mut mi, mut si, mut me, mut se, mut mm) = (0.0f64, 0.0, 0.0f64, 0.0, 0.0f64);
    for p in &pts {
        eval_checked(model, p, &mut s)?;
        mm = mm.max(s.iter().fold(0.0, |a, v| a.max(v.abs())));
        tp.eval_into(p, OutOfDomain::Clamp, &mut t)?;
        let d = s.iter().zip(&t).fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        mi = mi.max(d);
        si += d;
        if let Some(ex) = &exact {
            ex.eval_into(p, OutOfDomain::Clamp, &mut t)?;
            let d = s.iter().zip(&t).fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
            me = me.max(d);
            se += d;
        }
    }
    let n = pts.len().max(1) as f64;
    Ok(AccuracyReport {
        points: pts.len(),
        seed,
        max_abs_interpolated: mi,
        mean_abs_interpolated: si / n,
        max_abs_exact: exact.as_ref().map(|_| me),
        mean_abs_exact: exact.as_ref().map(|_| se / n),
        exact_weights_error,
        max_abs_model: mm,
    })
}

/// What the transformation did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TransformReport {
    /// Points per axis.
    pub grid: Vec<usize>,
    /// Kept rank per mode.
    pub ranks: Vec<usize>,
    /// Number of vertex systems.
    pub vertices: usize,
    /// Every computed singular value per mode.
    pub singular_values: Vec<Vec<f64>>,
    /// Discarded singular values per mode.
    pub discarded: Vec<Vec<f64>>,
    /// Frobenius error bound on the samples from the discarded singular values.
    pub error_bound: f64,
    /// How the dependency mask was obtained.
    pub mask: MaskUsed,
    /// Entries (row, col) whose detected dependencies missed the model on held-out grid points and
    /// were widened to every parameter (empty when the mask held).
    pub mask_widened: Vec<(usize, usize)>,
    /// Dependency groups sampled separately.
    pub groups: usize,
    /// Off-grid accuracy (None when `accuracy_points` = 0).
    pub accuracy: Option<AccuracyReport>,
    /// Wall time of the HOSVD (sampling included), seconds.
    pub hosvd_seconds: f64,
    /// Wall time of the accuracy report, seconds.
    pub accuracy_seconds: f64,
    /// What the cross approximation sampled and its check (None for full sampling).
    #[serde(default)]
    pub cross: Option<CrossReport>,
}

impl TransformReport {
    pub(crate) fn new(grid: &Grid, h: &Hosvd, accuracy: Option<AccuracyReport>, hs: f64, acs: f64) -> Self {
        TransformReport {
            grid: grid.sizes(),
            ranks: h.ranks().to_vec(),
            vertices: h.ranks().iter().product(),
            singular_values: h.singular_values().to_vec(),
            discarded: h.discarded(),
            error_bound: h.error_bound(),
            mask: h.mask_used(),
            mask_widened: h.mask_widened().to_vec(),
            groups: h.groups(),
            accuracy,
            hosvd_seconds: hs,
            accuracy_seconds: acs,
            cross: None,
        }
    }
}

/// The TP model transformation: sample `model` on `grid`, HOSVD along the parameter modes, and
/// return the HOSVD-based canonical form as a [`TpModel`] with its report (TP Tool's `tptrans`).
///
/// # Errors
/// Those of [`hosvd`] and [`accuracy`].
///
/// # Example
/// ```
/// use tp_core::{Domain, FnModel, Grid, TransformSettings, tp_transform};
/// let f = FnModel::scalar(2, |p| (p[0]).sin() * p[1] + 2.0);
/// let grid = Grid::equidistant(&Domain::new(&[(0.0, 3.0), (-1.0, 1.0)]).unwrap(), &[40, 30]).unwrap();
/// let (tp, report) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
/// assert_eq!(tp.ranks(), vec![2, 2]);
/// assert!(report.accuracy.unwrap().max_abs_exact.unwrap() < 1e-10);
/// ```
pub fn tp_transform<M: QlpvModel + ?Sized>(model: &M, grid: &Grid, settings: &TransformSettings) -> Result<(TpModel, TransformReport)> {
    let t0 = Instant::now();
    let (h, cross) = match &settings.sampling {
        Sampling::Full => (hosvd(model, grid, &settings.hosvd)?, None),
        Sampling::Cross(c) => {
            let (h, r) = hosvd_cross(model, grid, &settings.hosvd, c)?;
            (h, Some(r))
        }
    };
    let hs = t0.elapsed().as_secs_f64();
    let tp = TpModel::from_hosvd(grid, &h)?;
    let t1 = Instant::now();
    let acc = if settings.accuracy_points > 0 { Some(accuracy(model, &tp, settings.accuracy_points, settings.seed)?) } else { None };
    let mut report = TransformReport::new(grid, &h, acc, hs, t1.elapsed().as_secs_f64());
    report.cross = cross;
    Ok((tp, report))
}
