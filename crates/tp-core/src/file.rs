//! The serde form of a TP model for files ([`TpModelFile`]): what `tpkit::io` writes as JSON and
//! the Python package's `TPModel.save` / `tpkit.load` read and write.
//!
//! A file holds the format name, its version, the grid points per axis with Ω, the shape of
//! S(p), the weighting matrices Wₙ row by row, the core in C order over (i₁, …, i_N, row, col),
//! and the hull kind of each mode when the model is a convex hull. Reading validates everything
//! [`TpModel::from_parts`] does, so a hand-edited file cannot make an inconsistent model.

use crate::error::{CoreError, Result};
use crate::{Domain, Grid, Spacing, TpModel};
use faer::Mat;
use serde::{Deserialize, Serialize};

/// The `format` field of a TP model file.
pub const TP_MODEL_FORMAT: &str = "tpkit.tp_model";
/// The version written, and the newest read.
pub const TP_MODEL_VERSION: u32 = 1;

/// A TP model as stored in a file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TpModelFile {
    /// Always [`TP_MODEL_FORMAT`].
    pub format: String,
    /// [`TP_MODEL_VERSION`] when written by this version.
    pub version: u32,
    /// Ω: (lower, upper) per axis.
    pub domain: Vec<(f64, f64)>,
    /// Grid points per axis.
    pub grid: Vec<Vec<f64>>,
    /// (rows, cols) of S(p).
    pub shape: (usize, usize),
    /// Wₙ (Mₙ × Iₙ), row by row.
    pub weights: Vec<Vec<Vec<f64>>>,
    /// The core, C order over (i₁, …, i_N, row, col).
    pub core: Vec<f64>,
    /// The hull kind of each mode (by name), when the weights are a convex hull.
    pub hull: Option<Vec<String>>,
}

impl TpModelFile {
    /// The file form of `model` (with the hull kinds of its modes, if any).
    pub fn of(model: &TpModel, hull: Option<Vec<String>>) -> Self {
        let g = model.grid();
        TpModelFile {
            format: TP_MODEL_FORMAT.into(),
            version: TP_MODEL_VERSION,
            domain: (0..g.dim()).map(|k| (g.domain().interval(k).lower(), g.domain().interval(k).upper())).collect(),
            grid: g.axes().iter().map(|a| a.points().to_vec()).collect(),
            shape: model.shape(),
            weights: model
                .all_weights()
                .iter()
                .map(|w| (0..w.nrows()).map(|i| (0..w.ncols()).map(|j| w[(i, j)]).collect()).collect())
                .collect(),
            core: model.core().to_vec(),
            hull,
        }
    }

    /// The model the file describes.
    ///
    /// # Errors
    /// [`CoreError::InvalidSetting`] for another format or a newer version; every error of
    /// [`Domain::new`], [`Grid::new`] and [`TpModel::from_parts`]; [`CoreError::Shape`] for
    /// ragged weighting matrices.
    pub fn model(&self) -> Result<TpModel> {
        if self.format != TP_MODEL_FORMAT {
            return Err(CoreError::InvalidSetting {
                name: "format",
                reason: format!("`{}` is not a TP model file ({TP_MODEL_FORMAT})", self.format),
            });
        }
        if self.version > TP_MODEL_VERSION {
            return Err(CoreError::InvalidSetting {
                name: "version",
                reason: format!("file version {} is newer than this tpkit reads ({TP_MODEL_VERSION})", self.version),
            });
        }
        let domain = Domain::new(&self.domain)?;
        let spacings: Vec<Spacing> = self.grid.iter().cloned().map(Spacing::Custom).collect();
        let grid = Grid::new(&domain, &spacings)?;
        let weights = self
            .weights
            .iter()
            .enumerate()
            .map(|(n, w)| {
                let cols = w.first().map_or(0, Vec::len);
                if let Some(bad) = w.iter().find(|r| r.len() != cols) {
                    return Err(CoreError::shape(format!("columns of every row of weighting matrix {n}"), cols, bad.len()));
                }
                Ok(Mat::from_fn(w.len(), cols, |i, j| w[i][j]))
            })
            .collect::<Result<Vec<_>>>()?;
        TpModel::from_parts(grid, self.shape, self.core.clone(), weights)
    }
}
