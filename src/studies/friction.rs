//! TP forms of the friction models (paper §4): HOSVD singular values, exact ranks, the SNNN, CNO
//! and IRNO hulls with their vertex counts, and the reconstruction error off the grid.
//!
//! Vertex counts, explained: a scalar function of one variable samples to an M × 1 matrix of
//! rank 1; its single weighting function f/‖f‖ does not contain the constants, so a convex hull
//! needs 2 vertices (the samples' minimum and maximum) — Coulomb, viscous, Coulomb + viscous and
//! both Stribeck forms alike. The LuGre static map F(v, z) = z·δ₀(1 − δ₁|v|/g(v)) + (δ₁ + δ₂)·v
//! is a sum of two separable terms: ranks (2, 2) (a sampled 2-variable scalar function has equal
//! row and column rank, so "ranks (3, 2)" cannot occur); the v weights span no constant, so the
//! hull in v needs 3 vertices, the z weights span {1, z}, 2 vertices: 3 × 2 = 6, the paper's count.

use crate::error::Result;
use crate::figures::{Panel, Series, write_figure};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use tp_core::hull::{HullKind, HullSettings, convex_hull};
use tp_core::{Domain, Grid, QlpvModel, TpModel, TransformSettings, accuracy, tp_transform};
use tp_sim::{Friction, LuGre};

/// One hull of one friction model.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FrictionHull {
    /// Hull type.
    pub kind: String,
    /// Vertices per mode.
    pub vertices: Vec<usize>,
    /// Max interpolation error of the convex model on random points (relative to max |F|).
    pub relative_error_interpolated: f64,
    /// Max error with the exact weights (eq. 10), relative.
    pub relative_error_exact: f64,
}

/// The TP form of one friction model.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FrictionTpForm {
    /// Model name.
    pub model: String,
    /// Grid points per axis.
    pub grid: Vec<usize>,
    /// Singular values per mode (computed ones).
    pub singular_values: Vec<Vec<f64>>,
    /// Exact ranks.
    pub ranks: Vec<usize>,
    /// SNNN, CNO and IRNO.
    pub hulls: Vec<FrictionHull>,
}

/// The default grids: v ∈ [−1, 1] with 2000 points (even: no node at v = 0), LuGre
/// (v, z) ∈ [−1, 1] × [−1e−4, 1e−4] with 400 × 41.
pub fn friction_models() -> (Vec<Friction>, LuGre) {
    (
        vec![
            Friction::coulomb(),
            Friction::viscous(),
            Friction::coulomb_viscous(),
            Friction::stribeck_exp(),
            Friction::stribeck_rational(),
        ],
        LuGre::default(),
    )
}

fn tp_form(name: &str, model: &dyn QlpvModel, grid: &Grid) -> Result<(FrictionTpForm, Vec<TpModel>)> {
    let (tp, rep) = tp_transform(model, grid, &TransformSettings { accuracy_points: 0, ..Default::default() })?;
    let mut hulls = Vec::new();
    let mut models = Vec::new();
    for kind in [HullKind::Snnn, HullKind::Cno, HullKind::Irno] {
        let (cvx, _) = convex_hull(&tp, &[HullSettings::of(kind.clone())])?;
        let acc = accuracy(model, &cvx, 400, 5)?;
        let scale = acc.max_abs_model.max(f64::MIN_POSITIVE);
        hulls.push(FrictionHull {
            kind: kind.to_string(),
            vertices: cvx.ranks(),
            relative_error_interpolated: acc.max_abs_interpolated / scale,
            relative_error_exact: acc.max_abs_exact.unwrap_or(f64::NAN) / scale,
        });
        models.push(cvx);
    }
    Ok((FrictionTpForm { model: name.into(), grid: rep.grid, singular_values: rep.singular_values, ranks: rep.ranks, hulls }, models))
}

/// TP forms of every friction model; the convex models (SNNN, CNO, IRNO) are returned for plots.
///
/// # Errors
/// Transformation and hull errors.
pub fn friction_tp_forms() -> Result<Vec<(FrictionTpForm, Vec<TpModel>)>> {
    let (laws, lugre) = friction_models();
    let gv = Grid::equidistant(&Domain::new(&[(-1.0, 1.0)])?, &[2000])?;
    let mut out = Vec::new();
    for f in laws {
        out.push(tp_form(f.name(), &f, &gv)?);
    }
    let gl = Grid::equidistant(&Domain::new(&[(-1.0, 1.0), (-1e-4, 1e-4)])?, &[400, 41])?;
    out.push(tp_form("LuGre static map (eq. 21, g from the definition)", &lugre.static_map(), &gl)?);
    Ok(out)
}

/// Figures 1 and 2 of the paper: Coulomb (SNNN, CNO, IRNO), Stribeck (SNNN, CNO, IRNO) and LuGre
/// (CNO in v and z), as PNG and SVG under `dir`.
///
/// # Errors
/// Transformation, hull and output errors.
pub fn friction_figures(dir: &Path) -> Result<(Vec<FrictionTpForm>, Vec<PathBuf>)> {
    let forms = friction_tp_forms()?;
    let mut files = Vec::new();
    let panels_of = |models: &[TpModel], mode: usize, label: &str| -> Vec<(String, Vec<Vec<f64>>, Vec<f64>)> {
        ["SNNN", "CNO", "IRNO"]
            .iter()
            .zip(models)
            .map(|(k, m)| {
                let w = m.weights(mode);
                let x = m.grid().axis(mode).points().to_vec();
                (format!("{k} ({label})"), (0..w.ncols()).map(|j| (0..w.nrows()).map(|i| w[(i, j)]).collect()).collect(), x)
            })
            .collect()
    };
    let mut draw = |stem: &str, title: &str, data: Vec<(String, Vec<Vec<f64>>, Vec<f64>)>, xl: &str| -> Result<()> {
        let panels: Vec<Panel<'_>> = data
            .iter()
            .map(|(t, ws, x)| Panel {
                title: t.clone(),
                x_label: xl.into(),
                y_label: "w".into(),
                series: ws.iter().enumerate().map(|(j, y)| Series { label: format!("w{}", j + 1), x, y: y.clone() }).collect(),
            })
            .collect();
        files.extend(write_figure(&dir.join(stem), title, &panels, panels.len().min(3), (400 * panels.len().min(3) as u32, 380))?);
        Ok(())
    };
    let coulomb = &forms[0].1;
    draw("fig1_coulomb", "Coulomb friction (eq. 12): weighting functions (paper Fig. 1)", panels_of(coulomb, 0, "v"), "v [m/s]")?;
    let stribeck = &forms[4].1;
    draw("fig2abc_stribeck", "Stribeck friction (eq. 19): weighting functions (paper Fig. 2 a-c)", panels_of(stribeck, 0, "v"), "v [m/s]")?;
    let lugre = &forms[5].1[1];
    let mut d = Vec::new();
    for (mode, name) in [(0usize, "v [m/s]"), (1, "z [m]")] {
        let w = lugre.weights(mode);
        d.push((
            format!("CNO in {name}"),
            (0..w.ncols()).map(|j| (0..w.nrows()).map(|i| w[(i, j)]).collect()).collect(),
            lugre.grid().axis(mode).points().to_vec(),
        ));
    }
    draw("fig2d_lugre", "LuGre static map (eq. 21): CNO weighting functions (paper Fig. 2 d)", d, "parameter")?;
    Ok((forms.into_iter().map(|f| f.0).collect(), files))
}
