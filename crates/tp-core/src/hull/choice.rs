//! The hull chosen by the design objective ("auto"): candidate hulls per mode, each convex TP
//! model scored by an objective the caller supplies (larger is better: tp-lmi's largest verified
//! decay rate by default), the best returned with the table of every candidate scored.
//!
//! A mode's hull depends only on that mode's weights, so the options of every mode are computed
//! once: every kind in [`HullChoiceSettings::kinds`], the stochastic ones (CNO, MVS) for every
//! seed, and for modes of affine dimension 2 the tight polygons of
//! [`HullChoiceSettings::polygon_vertices`] vertices. Options whose weights coincide (on a mode of
//! affine dimension 1 every tight kind is the same segment) are scored once. The search then
//! scores the same kind on every mode, and from the best of those tries every other option of
//! each mode in turn, keeping what improves the objective (coordinate ascent, repeated while it
//! improves, at most [`HullChoiceSettings::passes`] times). The result is as good as every uniform
//! kind by construction.

use super::{Hull, HullDiagnostics, HullKind, HullSettings, apply_hull};
use crate::error::{CoreError, Result};
use crate::tp_model::TpModel;
use serde::{Deserialize, Serialize};

/// Settings of [`choose_hull`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HullChoiceSettings {
    /// The kinds tried on every mode. Default SNNN, INO, IRNO, CNO, MVS, box.
    pub kinds: Vec<HullKind>,
    /// Seeds of the stochastic kinds (CNO, MVS). Default 0, 1, 2.
    pub seeds: Vec<u64>,
    /// Vertex counts of the polygons offered for modes of affine dimension 2. Default 4, 5, 6.
    pub polygon_vertices: Vec<usize>,
    /// Coordinate-ascent passes over the modes after the uniform kinds. Default 2.
    pub passes: usize,
    /// Another pass follows only when the last one improved the objective by more than this
    /// fraction (the decay-rate objective is searched to 10⁻³: smaller gains are its noise; the
    /// best candidate is kept whatever its margin). Default 10⁻³.
    pub min_improvement: f64,
    /// Everything else of the hulls (tolerances, starts). Default [`HullSettings::default`].
    pub base: HullSettings,
}

impl Default for HullChoiceSettings {
    fn default() -> Self {
        HullChoiceSettings {
            kinds: vec![HullKind::Snnn, HullKind::Ino, HullKind::Irno, HullKind::Cno, HullKind::Mvs, HullKind::Box],
            seeds: vec![0, 1, 2],
            polygon_vertices: vec![4, 5, 6],
            passes: 2,
            min_improvement: 1e-3,
            base: HullSettings::default(),
        }
    }
}

/// One option of one mode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModeOption {
    /// The hull kind.
    pub kind: HullKind,
    /// Its seed (stochastic kinds only).
    pub seed: Option<u64>,
}

impl std::fmt::Display for ModeOption {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.seed {
            Some(s) => write!(f, "{} (seed {s})", self.kind),
            None => write!(f, "{}", self.kind),
        }
    }
}

/// One scored combination of per-mode options.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HullCandidate {
    /// The option of every mode.
    pub modes: Vec<ModeOption>,
    /// Vertex systems of the convex model.
    pub vertices: usize,
    /// The objective (`None`: the objective found no value, e.g. an infeasible LMI).
    pub value: Option<f64>,
    /// Which stage scored it: "uniform" or "mode n".
    pub stage: String,
}

/// A mode's option that could not be built, with the reason.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RefusedOption {
    /// The mode.
    pub mode: usize,
    /// The option.
    pub option: ModeOption,
    /// Why (the hull's error).
    pub reason: String,
}

/// What [`choose_hull`] found.
#[derive(Clone, Debug)]
pub struct HullChoice {
    /// The convex TP model of the best candidate.
    pub model: TpModel,
    /// Its hull diagnostics per mode.
    pub diagnostics: Vec<HullDiagnostics>,
    /// Its options per mode.
    pub modes: Vec<ModeOption>,
    /// Its objective value.
    pub value: f64,
    /// Every candidate scored, in the order scored.
    pub candidates: Vec<HullCandidate>,
    /// Options refused by their hull (e.g. NO that does not exist, polygons on other dimensions).
    pub refused: Vec<RefusedOption>,
}

/// The options of one mode, deduplicated: `(option, hull model factor, diagnostics)` per distinct
/// weighting matrix, and for every option label the index of its representative.
struct ModeOptions {
    distinct: Vec<(ModeOption, Hull)>,
    label_to_distinct: Vec<(ModeOption, usize)>,
}

/// Weights that agree to this (max |ΔW|, up to the order of the vertices) are the same hull:
/// vertices that close change a decay rate far below its 10⁻³ search tolerance.
const SAME_WEIGHTS_TOL: f64 = 1e-6;

/// Whether two hulls have the same weighting functions, in any order (multistarts from other
/// seeds reach the same simplex with its vertices numbered differently).
fn same(a: &Hull, b: &Hull) -> bool {
    let (m, k) = (a.w.nrows(), a.w.ncols());
    if b.w.nrows() != m || b.w.ncols() != k {
        return false;
    }
    let mut used = vec![false; k];
    (0..k).all(|j| {
        let hit = (0..k).find(|&l| !used[l] && (0..m).all(|i| (a.w[(i, j)] - b.w[(i, l)]).abs() <= SAME_WEIGHTS_TOL));
        hit.map(|l| used[l] = true).is_some()
    })
}

fn mode_options(tp: &TpModel, mode: usize, settings: &HullChoiceSettings, refused: &mut Vec<RefusedOption>) -> ModeOptions {
    let mut labels: Vec<ModeOption> = Vec::new();
    for kind in &settings.kinds {
        if matches!(kind, HullKind::Cno | HullKind::Mvs) {
            labels.extend(settings.seeds.iter().map(|&s| ModeOption { kind: kind.clone(), seed: Some(s) }));
        } else {
            labels.push(ModeOption { kind: kind.clone(), seed: None });
        }
    }
    let u = tp.weights(mode);
    let dim = super::Frame::new(u.as_ref(), settings.base.tolerances.affine).map(|f| f.dim()).unwrap_or(0);
    if dim == 2 {
        labels.extend(settings.polygon_vertices.iter().map(|&k| ModeOption { kind: HullKind::Polygon(k), seed: None }));
    }
    let mut out = ModeOptions { distinct: Vec::new(), label_to_distinct: Vec::new() };
    for option in labels {
        let s = HullSettings { kind: option.kind.clone(), seed: option.seed.unwrap_or(settings.base.seed), ..settings.base.clone() };
        match super::hull(u.as_ref(), &s) {
            Ok(h) => {
                let idx = match out.distinct.iter().position(|(_, d)| same(d, &h)) {
                    Some(i) => i,
                    None => {
                        out.distinct.push((option.clone(), h));
                        out.distinct.len() - 1
                    }
                };
                out.label_to_distinct.push((option, idx));
            }
            Err(e) => refused.push(RefusedOption { mode, option, reason: e.to_string() }),
        }
    }
    out
}

/// Chooses the hull of every mode of `tp` that maximises `objective` (see the module doc).
///
/// `objective` scores a convex TP model: `Ok(Some(v))`, larger is better; `Ok(None)` when it has no
/// value (an infeasible design); an error stops the search (e.g. an interrupt).
///
/// # Errors
/// [`CoreError::InvalidSetting`] for empty `kinds`/`seeds`; [`CoreError::NotConvexifiable`] when
/// some mode has no option at all or no candidate has a value; the objective's errors.
pub fn choose_hull<E: From<CoreError>>(
    tp: &TpModel,
    settings: &HullChoiceSettings,
    objective: &mut dyn FnMut(&TpModel) -> std::result::Result<Option<f64>, E>,
) -> std::result::Result<HullChoice, E> {
    settings.base.validate()?;
    if settings.kinds.is_empty() || settings.seeds.is_empty() {
        return Err(CoreError::InvalidSetting { name: "kinds/seeds", reason: "give at least one kind and one seed".into() }.into());
    }
    if !(settings.min_improvement.is_finite() && settings.min_improvement >= 0.0) {
        let reason = format!("must be finite and non-negative, got {}", settings.min_improvement);
        return Err(CoreError::InvalidSetting { name: "min_improvement", reason }.into());
    }
    let n = tp.grid().dim();
    let mut refused = Vec::new();
    let options: Vec<ModeOptions> = (0..n).map(|mode| mode_options(tp, mode, settings, &mut refused)).collect();
    if let Some(mode) = options.iter().position(|o| o.distinct.is_empty()) {
        let reasons: Vec<String> = refused.iter().filter(|r| r.mode == mode).map(|r| format!("{}: {}", r.option, r.reason)).collect();
        return Err(CoreError::NotConvexifiable {
            kind: settings.kinds[0].clone(),
            reason: format!("every hull of mode {mode} was refused ({})", reasons.join("; ")),
        }
        .into());
    }
    let mut scored: Vec<(Vec<usize>, Option<f64>)> = Vec::new();
    let mut candidates = Vec::new();
    let mut score = |combo: &[usize], stage: String, scored: &mut Vec<(Vec<usize>, Option<f64>)>| -> std::result::Result<Option<f64>, E> {
        if let Some((_, v)) = scored.iter().find(|(c, _)| c == combo) {
            return Ok(*v);
        }
        let model = build(tp, &options, combo)?.0;
        let value = objective(&model)?;
        scored.push((combo.to_vec(), value));
        candidates.push(HullCandidate {
            modes: combo.iter().zip(&options).map(|(&i, o)| o.distinct[i].0.clone()).collect(),
            vertices: model.vertex_count(),
            value,
            stage,
        });
        Ok(value)
    };
    let better = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) => a > b,
        (Some(_), None) => true,
        _ => false,
    };
    // Uniform kinds: option label l on every mode (the first mode's labels drive the order).
    let mut best: Option<(Vec<usize>, Option<f64>)> = None;
    for (label, _) in &options[0].label_to_distinct {
        let combo: Option<Vec<usize>> =
            options.iter().map(|o| o.label_to_distinct.iter().find(|(l, _)| l == label).map(|(_, i)| *i)).collect();
        let Some(combo) = combo else { continue };
        let v = score(&combo, "uniform".into(), &mut scored)?;
        if best.as_ref().is_none_or(|b| better(v, b.1)) {
            best = Some((combo, v));
        }
    }
    let (mut combo, mut value) = best.unwrap_or_else(|| (vec![0; n], None));
    if scored.is_empty() {
        value = score(&combo, "uniform".into(), &mut scored)?;
    }
    for _ in 0..settings.passes {
        let start = value;
        for mode in 0..n {
            for alt in 0..options[mode].distinct.len() {
                if alt == combo[mode] {
                    continue;
                }
                let mut c = combo.clone();
                c[mode] = alt;
                let v = score(&c, format!("mode {mode}"), &mut scored)?;
                if better(v, value) {
                    (combo, value) = (c, v);
                }
            }
        }
        let gained = match (value, start) {
            (Some(v), Some(s)) => v > s + settings.min_improvement * s.abs(),
            (v, s) => v.is_some() && s.is_none(),
        };
        if !gained {
            break;
        }
    }
    let Some(value) = value else {
        return Err(CoreError::NotConvexifiable {
            kind: settings.kinds[0].clone(),
            reason: format!("the objective has no value on any of the {} candidate hulls", candidates.len()),
        }
        .into());
    };
    let (model, diagnostics) = build(tp, &options, &combo)?;
    let modes = combo.iter().zip(&options).map(|(&i, o)| o.distinct[i].0.clone()).collect();
    Ok(HullChoice { model, diagnostics, modes, value, candidates, refused })
}

/// The convex model of per-mode option indices, with its diagnostics.
fn build(tp: &TpModel, options: &[ModeOptions], combo: &[usize]) -> Result<(TpModel, Vec<HullDiagnostics>)> {
    let mut cur = tp.clone();
    let mut diags = Vec::with_capacity(combo.len());
    for (mode, (&i, o)) in combo.iter().zip(options).enumerate() {
        let (next, d) = apply_hull(&cur, mode, o.distinct[i].1.clone())?;
        cur = next;
        diags.push(d);
    }
    Ok((cur, diags))
}
