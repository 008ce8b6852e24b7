//! Files: TP models ([`tp_core::TpModelFile`]) and LMI designs ([`DesignFile`]) as JSON — the
//! format the Python package's `save` / `tpkit.load` use too. Every file starts with its
//! `format` and `version`; floats are written in their shortest exact form and read back to the
//! same bits.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;
use tp_core::TpModelFile;
use tp_lmi::{ControllerDesign, LmiStatus, ObserverDesign};

/// The `format` field of a design file.
pub const DESIGN_FORMAT: &str = "tpkit.design";
/// The version written, and the newest read.
pub const DESIGN_VERSION: u32 = 1;

/// What a design was made on, beyond its vertex data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelInfo {
    /// Weighting functions per mode.
    pub ranks: Vec<usize>,
    /// Grid points per axis.
    pub grid: Vec<usize>,
    /// The hull kind of each mode, when known.
    pub hull: Option<Vec<String>>,
}

/// An LMI design with what it was designed on.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DesignFile {
    /// Always [`DESIGN_FORMAT`].
    pub format: String,
    /// [`DESIGN_VERSION`] when written by this version.
    pub version: u32,
    /// [`tp_lmi::PolytopicSystem::fingerprint`] of the vertex systems, 16 hex digits.
    pub fingerprint: String,
    /// The overall status.
    pub status: LmiStatus,
    /// One line on the outcome.
    pub message: String,
    /// Whether the vertex-pair conditions were imposed (without them the guarantee does not hold).
    pub pairs: bool,
    /// The controller half, if designed.
    pub controller: Option<ControllerDesign>,
    /// The observer half, if designed.
    pub observer: Option<ObserverDesign>,
    /// The model the vertex systems came from, when known.
    pub model: Option<ModelInfo>,
    /// The output matrices C_r designed with (R × q × n, row by row), when known.
    pub c: Option<Vec<Vec<Vec<f64>>>>,
}

/// Any file of tpkit's.
#[derive(Clone, Debug)]
pub enum TpkitFile {
    /// A TP model.
    TpModel(Box<TpModelFile>),
    /// An LMI design.
    Design(Box<DesignFile>),
}

fn file_error(path: &Path, reason: impl std::fmt::Display) -> Error {
    Error::File { path: path.display().to_string(), reason: reason.to_string() }
}

/// Writes `value` as JSON to `path`.
///
/// # Errors
/// [`Error::File`] when it cannot be written.
pub fn write(path: &Path, value: &impl Serialize) -> Result<()> {
    let text = serde_json::to_string(value).map_err(|e| file_error(path, e))?;
    std::fs::write(path, text).map_err(|e| file_error(path, e))
}

/// Reads a tpkit file, telling TP models from designs by their `format`.
///
/// # Errors
/// [`Error::File`] when it cannot be read, is not JSON, is not a tpkit file or is newer than
/// this version reads.
pub fn read(path: &Path) -> Result<TpkitFile> {
    let text = std::fs::read_to_string(path).map_err(|e| file_error(path, e))?;
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| file_error(path, format!("not a tpkit file: {e}")))?;
    let format = value.get("format").and_then(|f| f.as_str()).unwrap_or_default().to_string();
    let version = value.get("version").and_then(serde_json::Value::as_u64).unwrap_or(0);
    let newest = match format.as_str() {
        tp_core::file::TP_MODEL_FORMAT => tp_core::file::TP_MODEL_VERSION,
        DESIGN_FORMAT => DESIGN_VERSION,
        other => return Err(file_error(path, format!("not a tpkit file (format `{other}`)"))),
    };
    if version > u64::from(newest) {
        return Err(file_error(path, format!("{format} version {version} is newer than this tpkit reads ({newest})")));
    }
    let bad = |e: serde_json::Error| file_error(path, format!("invalid {format} file: {e}"));
    Ok(match format.as_str() {
        DESIGN_FORMAT => TpkitFile::Design(Box::new(serde_json::from_value(value).map_err(bad)?)),
        _ => TpkitFile::TpModel(Box::new(serde_json::from_value(value).map_err(bad)?)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use tp_core::{Domain, FnModel, Grid, TransformSettings, tp_transform};

    #[test]
    fn a_tp_model_survives_the_file_to_the_bit() {
        let f = FnModel::new(2, 1, 2, |p, out| out.copy_from_slice(&[(p[0] * 0.1).sin() / 3.0, p[0] * p[1] + 1e-300]));
        let grid = Grid::equidistant(&Domain::new(&[(-1.0, 1.0), (0.1, 0.7)]).unwrap(), &[7, 5]).unwrap();
        let (tp, _) = tp_transform(&f, &grid, &TransformSettings { accuracy_points: 0, ..Default::default() }).unwrap();
        let path = std::env::temp_dir().join(format!("tpkit-io-{}.json", std::process::id()));
        write(&path, &TpModelFile::of(&tp, None)).unwrap();
        let TpkitFile::TpModel(back) = read(&path).unwrap() else { panic!("not a TP model") };
        let back = back.model().unwrap();
        assert_eq!(back.core(), tp.core());
        assert_eq!(back.grid(), tp.grid());
        for n in 0..2 {
            assert_eq!(back.weights(n), tp.weights(n));
        }
        // Another format, a newer version and a broken file are errors that say so.
        std::fs::write(&path, r#"{"format": "tpkit.tp_model", "version": 99}"#).unwrap();
        assert!(read(&path).unwrap_err().to_string().contains("newer"));
        std::fs::write(&path, r#"{"format": "csv"}"#).unwrap();
        assert!(read(&path).unwrap_err().to_string().contains("not a tpkit file"));
        std::fs::write(&path, "{").unwrap();
        assert!(read(&path).unwrap_err().to_string().contains("not a tpkit file"));
        std::fs::remove_file(&path).ok();
    }
}
