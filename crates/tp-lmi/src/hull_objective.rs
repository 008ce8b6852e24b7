//! The design objective of a hull choice — the largest verified state-feedback decay rate of the
//! convex model's vertex systems — and the bound that no hull can beat.
//!
//! The bound: any polytopic PDC design u = −Σ_r w_r(p) F_r x with a common quadratic Lyapunov
//! function xᵀX⁻¹x that certifies decay rate α makes, at every grid point g (whose weights blend
//! the vertices into the sampled system exactly, [`tp_core::TpModel`] reproduces S on the grid),
//! the frozen closed loop satisfy He((A_g − B_g F(g))X) + 2αX ≺ 0 with F(g) = Σ_r w_r(g) F_r: the
//! double-sum condition Σ_r Σ_s w_r w_s G_rs ≺ 0 is that inequality, whichever relaxation proves
//! it. So the gridded problem — one X, a free gain M_g per grid point, one block per point
//! (`pairs: false` on the sampled systems) — is feasible at every rate any hull certifies, of any
//! kind and any number of vertices, and its largest rate is an upper bound on theirs. Any subset
//! of the grid gives a (looser) bound too; [`DecayObjective::gridded_bound`] takes every grid
//! point of one mode with the end points of every other axis: for a mode whose weights trace a
//! curve (the wing's U), that is the tightest polytope, all of the mode's samples as vertices.

use crate::error::{LmiError, Result};
use crate::search::{DecaySearchSettings, DecayTarget, SearchMethod, max_decay_rate};
use crate::system::PolytopicSystem;
use crate::theorems::ControllerSettings;
use faer::Mat;
use serde::{Deserialize, Serialize};
use tp_core::{OutOfDomain, TpModel};

/// The largest verified state-feedback decay rate of a TP model's vertex systems.
#[derive(Clone, Debug)]
pub struct DecayObjective {
    /// States n.
    pub states: usize,
    /// Inputs m.
    pub inputs: usize,
    /// A constant output matrix C when S(p) holds only [A B] (not needed by state feedback,
    /// accepted for models built with it).
    pub output: Option<Mat<f64>>,
    /// The controller's settings (its `decay_rate` is what is searched). Default
    /// [`ControllerSettings::default`].
    pub controller: ControllerSettings,
    /// The search. Default tolerance 10⁻³ s⁻¹ up to 10³ s⁻¹.
    pub search: DecaySearchSettings,
}

/// The gridded upper bound of [`DecayObjective::gridded_bound`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecayBound {
    /// The mode whose every grid point was used.
    pub mode: usize,
    /// Grid points (frozen systems) in the bound.
    pub points: usize,
    /// The largest rate verified on the grid points, s⁻¹ (`None`: not even rate 0).
    pub rate: Option<f64>,
    /// The first rate the solver refused (`None`: the search's `max_rate` was solved). The bound
    /// itself lies in [`rate`, `refused`]; a hull's rate above `refused` would contradict it.
    pub refused: Option<f64>,
    /// Clarabel solves.
    pub solves: usize,
}

impl DecayObjective {
    /// The objective for models with n states and m inputs, default settings.
    pub fn new(states: usize, inputs: usize) -> Self {
        DecayObjective { states, inputs, output: None, controller: ControllerSettings::default(), search: DecaySearchSettings::default() }
    }

    /// The largest verified decay rate of `tp`'s vertex systems (`None` when no rate ≥ 0 is
    /// verified).
    ///
    /// # Errors
    /// Those of [`PolytopicSystem::from_tp`] and [`max_decay_rate`].
    pub fn rate(&self, tp: &TpModel) -> Result<Option<f64>> {
        // State feedback never reads C: a zero row stands in when the model has none.
        let zero = Mat::zeros(1, self.states);
        let c = self.output.as_ref().or((tp.shape().0 == self.states).then_some(&zero));
        let sys = PolytopicSystem::from_tp(tp, self.states, self.inputs, c)?;
        let found = max_decay_rate(&sys, &DecayTarget::StateFeedback(self.controller.clone()), &self.search)?;
        Ok(found.report.decay_rate)
    }

    /// The upper bound on the decay rate of every hull of `tp` (see the module doc) from the
    /// grid points with every point of mode `mode` and the end points of the other axes.
    ///
    /// # Errors
    /// [`LmiError::Shape`] for a mode out of range; those of [`max_decay_rate`].
    pub fn gridded_bound(&self, tp: &TpModel, mode: usize) -> Result<DecayBound> {
        let grid = tp.grid();
        let dim = grid.dim();
        if mode >= dim {
            return Err(LmiError::shape("mode of the gridded bound", format!("< {dim}"), mode));
        }
        let axes: Vec<Vec<f64>> = (0..dim)
            .map(|k| {
                let pts = grid.axis(k).points();
                if k == mode { pts.to_vec() } else { vec![pts[0], pts[pts.len() - 1]] }
            })
            .collect();
        let total: usize = axes.iter().map(Vec::len).product();
        let (n, m) = (self.states, self.inputs);
        let (mut a, mut b, mut c) = (Vec::with_capacity(total), Vec::with_capacity(total), Vec::with_capacity(total));
        let mut p = vec![0.0; dim];
        for flat in 0..total {
            let mut rest = flat;
            for k in (0..dim).rev() {
                p[k] = axes[k][rest % axes[k].len()];
                rest /= axes[k].len();
            }
            let s = tp.eval(&p, OutOfDomain::Clamp).map_err(|e| LmiError::shape("TP model evaluation", "a grid point", e.to_string()))?;
            if s.ncols() != n + m || s.nrows() < n {
                return Err(LmiError::shape("TP model S(p)", format!("{n}(+q) × {}", n + m), format!("{} × {}", s.nrows(), s.ncols())));
            }
            a.push(s.as_ref().submatrix(0, 0, n, n).to_owned());
            b.push(s.as_ref().submatrix(0, n, n, m).to_owned());
            c.push(Mat::zeros(1, n));
        }
        let sys = PolytopicSystem::new(a, b, c)?;
        let controller = ControllerSettings { pairs: false, ..self.controller.clone() };
        // Bisection on the verified design: on this many-block problem the margin root can sit
        // below the feasibility boundary (seen on the wing's 816 frozen systems), and a bound
        // must not undershoot.
        let search = DecaySearchSettings { method: SearchMethod::Bisection, ..self.search.clone() };
        let found = max_decay_rate(&sys, &DecayTarget::StateFeedback(controller), &search)?;
        Ok(DecayBound { mode, points: total, rate: found.report.decay_rate, refused: found.report.bracket.1, solves: found.report.solves })
    }
}
