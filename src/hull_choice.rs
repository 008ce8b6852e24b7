//! `hull(tp, "auto")`: the hull of every mode chosen by the design objective
//! ([`tp_core::hull::choose_hull`] scored by [`tp_lmi::DecayObjective`] or a user function), with
//! the table of candidates and, for the decay rate, the gridded upper bound no hull can beat
//! ([`tp_lmi::DecayObjective::gridded_bound`]).

use crate::Result;
use serde::{Deserialize, Serialize};
use tp_core::TpModel;
use tp_core::hull::{Frame, HullChoice, HullChoiceSettings, choose_hull};
use tp_lmi::{DecayBound, DecayObjective};

/// What the hulls are scored by (larger is better).
pub enum HullObjective<'a> {
    /// The largest verified state-feedback decay rate of the vertex systems (the default a
    /// design wants: the hull that lets the LMIs certify the fastest decay).
    DecayRate(Box<DecayObjective>),
    /// Any score of the convex model; `Ok(None)` when it has no value.
    Custom(&'a mut dyn FnMut(&TpModel) -> Result<Option<f64>>),
}

/// The result of [`auto_hull`].
#[derive(Clone, Debug)]
pub struct AutoHull {
    /// The best hull with every candidate scored.
    pub choice: HullChoice,
    /// The gridded decay-rate bound along each mode of affine dimension ≥ 2 (decay-rate objective
    /// only): no hull of any kind or vertex count certifies more.
    pub bounds: Vec<DecayBound>,
}

/// The summary of an [`AutoHull`] for reports.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AutoHullReport {
    /// The chosen option of every mode (e.g. "CNO (seed 1)", "polygon-5").
    pub modes: Vec<String>,
    /// Its objective value.
    pub value: f64,
    /// Every candidate: options per mode, vertex systems, value, stage.
    pub candidates: Vec<tp_core::hull::HullCandidate>,
    /// The gridded bounds.
    pub bounds: Vec<DecayBound>,
}

impl AutoHull {
    /// The report's summary.
    pub fn report(&self) -> AutoHullReport {
        AutoHullReport {
            modes: self.choice.modes.iter().map(ToString::to_string).collect(),
            value: self.choice.value,
            candidates: self.choice.candidates.clone(),
            bounds: self.bounds.clone(),
        }
    }
}

/// Chooses the hull of every mode of `tp` by `objective`; with the decay-rate objective, also
/// the gridded bound along every mode of affine dimension ≥ 2 (when `bounds`).
///
/// # Errors
/// Those of [`choose_hull`], the objective and the bound.
///
/// # Example
/// ```
/// use tpkit::core::{Domain, FnModel, Grid, TransformSettings, tp_transform};
/// use tpkit::core::hull::HullChoiceSettings;
/// use tpkit::hull_choice::{HullObjective, auto_hull};
/// // ẋ = [[0, 1], [−1 − p², −1]]x + [0, 1]ᵀu on p ∈ [−1, 1].
/// let f = FnModel::new(1, 2, 3, |p, s| s.copy_from_slice(&[0.0, 1.0, 0.0, -1.0 - p[0] * p[0], -1.0, 1.0]));
/// let grid = Grid::equidistant(&Domain::new(&[(-1.0, 1.0)]).unwrap(), &[41]).unwrap();
/// let (tp, _) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
/// let mut objective = HullObjective::DecayRate(Box::new(tpkit::lmi::DecayObjective::new(2, 1)));
/// let auto = auto_hull(&tp, &mut objective, &HullChoiceSettings::default(), false).unwrap();
/// assert!(auto.choice.value > 0.0 && !auto.choice.candidates.is_empty());
/// ```
pub fn auto_hull(tp: &TpModel, objective: &mut HullObjective<'_>, settings: &HullChoiceSettings, bounds: bool) -> Result<AutoHull> {
    let choice = match objective {
        HullObjective::DecayRate(d) => choose_hull(tp, settings, &mut |m: &TpModel| -> Result<Option<f64>> { Ok(d.rate(m)?) })?,
        HullObjective::Custom(f) => choose_hull(tp, settings, &mut |m: &TpModel| f(m))?,
    };
    let mut out = Vec::new();
    if let (HullObjective::DecayRate(d), true) = (&*objective, bounds) {
        for mode in 0..tp.grid().dim() {
            let dim = Frame::new(tp.weights(mode).as_ref(), settings.base.tolerances.affine)?.dim();
            if dim >= 2 {
                out.push(d.gridded_bound(tp, mode)?);
            }
        }
    }
    Ok(AutoHull { choice, bounds: out })
}
