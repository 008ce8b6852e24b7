//! Convex hull manipulation of weighting matrices (paper Definitions 8–10).
//!
//! For one mode's weighting matrix U (M grid points × r), a hull is a factorisation U = W·T with
//! W (M × k) the new weights and T (k × r) the vertex coordinates; the TP model's core becomes
//! 𝒮 ×ₙ T along that mode ([`TpModel::with_mode_factor`]), exact wherever U = W·T.
//!
//! Frame (TP Tool's affine pre-reduction, with a relative threshold): the rows of U are points in
//! R^r; centred at their mean μ and reduced by an SVD U − 1μ = Q S Zᵀ to the d directions with
//! σᵢ > `Tolerances::affine`·σ₁. Every convex hull here is a simplex with d + 1 vertices
//! in those coordinates (d = r − 1 when the all-ones vector is in span U, else d = r), and W holds
//! the barycentric coordinates of the samples — sum-normalised by construction. The simplices are
//! parametrised by their facet normals aᵢ (Σ aᵢ = 0) with every facet moved onto the data
//! ("tight", INO), so that wᵢ(q) = (bᵢ − aᵢᵀq) / Σⱼ bⱼ with bᵢ = maxₖ aᵢᵀqₖ:
//!
//! | kind | what | how |
//! |---|---|---|
//! | [`HullKind::Sn`] | SN only | TP Tool's SN step |
//! | [`HullKind::Nn`] | NN only | shift by column minima, r + 1 columns |
//! | [`HullKind::Snnn`] | convex | TP Tool's SN + uniform shrink (on the reduced frame) |
//! | [`HullKind::Ino`] | SNNN, every column min 0 | SNNN's facets moved onto the data |
//! | [`HullKind::Irno`] (also "rno") | INO + equal column maxima | Newton on the facet widths |
//! | [`HullKind::Cno`] | close to normal | seeded multistart BFGS minimising ‖(−ln maxᵢ)ᵢ‖_h |
//! | [`HullKind::No`] | normal (every max = 1) | d = 1: the extreme samples; else a search among samples |
//! | [`HullKind::Mvs`] | minimal-volume simplex | seeded multistart BFGS minimising d·ln Σb − ln|det A| |
//! | [`HullKind::Box`] | 2^d vertices, multilinear weights | bounding box in the principal frame |
//! | [`HullKind::Prescribed`] | chosen samples as vertices | barycentric coordinates |
//! | [`HullKind::Polygon`] | k ≥ 3 vertices, d = 2 only | corner cutting from MVS, Wachspress weights (`polygon.rs`) |
//!
//! CNO and MVS are multistarts of BFGS with analytic gradients (`simplex.rs`, `bfgs.rs`); their
//! diagnostics carry the objective, the spread over the starts ([`StartSpread`]) and warnings
//! ([`HullWarning`]); [`choose_hull`] picks the hull of every mode by a design objective
//! ([`choice`]).

mod bfgs;
pub mod choice;
mod frame;
mod polygon;
mod simplex;

use crate::error::{CoreError, Result};
use crate::magnitude::{exponent, ldexp};
use crate::tolerances::Tolerances;
use crate::tp_model::TpModel;
use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};

pub use choice::{HullCandidate, HullChoice, HullChoiceSettings, ModeOption, RefusedOption, choose_hull};
pub use frame::Frame;
use simplex::SolveInfo;

/// The hull types (serialised under their names as printed: "CNO", "IRNO", …, "box").
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum HullKind {
    /// Sum-normalised only (weights may be negative).
    #[serde(rename = "SN", alias = "Sn", alias = "sn")]
    Sn,
    /// Non-negative only (rows need not sum to 1).
    #[serde(rename = "NN", alias = "Nn", alias = "nn")]
    Nn,
    /// Sum-normalised and non-negative (convex), TP Tool's construction.
    #[serde(rename = "SNNN", alias = "Snnn", alias = "snnn")]
    Snnn,
    /// Inverted normal: convex and every weight reaches 0.
    #[serde(rename = "INO", alias = "Ino", alias = "ino")]
    Ino,
    /// Inverted and relaxed normal (paper Definition 10).
    /// (Also what "rno" asks for: an IRNO hull is relaxed normal, and is the RNO tpkit builds.)
    #[serde(rename = "IRNO", alias = "Irno", alias = "irno", alias = "RNO", alias = "rno")]
    Irno,
    /// Close to normal (paper Definition 9).
    #[serde(rename = "CNO", alias = "Cno", alias = "cno")]
    Cno,
    /// Normal: every weight reaches 1 (exists only for some sample sets).
    #[serde(rename = "NO", alias = "No", alias = "no")]
    No,
    /// Minimal-volume simplex (a local optimum).
    #[serde(rename = "MVS", alias = "Mvs", alias = "mvs")]
    Mvs,
    /// Bounding box: 2^d vertices, multilinear weights.
    #[serde(rename = "box", alias = "Box")]
    Box,
    /// The simplex whose vertices are the given samples (row indices of U).
    Prescribed(Vec<usize>),
    /// A convex polygon of k ≥ 3 vertices whose edges touch the samples, with Wachspress weights:
    /// more vertices than the rank, hugging samples that span a plane (affine dimension 2 only).
    Polygon(usize),
}

impl std::fmt::Display for HullKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = match self {
            HullKind::Sn => "SN",
            HullKind::Nn => "NN",
            HullKind::Snnn => "SNNN",
            HullKind::Ino => "INO",
            HullKind::Irno => "IRNO",
            HullKind::Cno => "CNO",
            HullKind::No => "NO",
            HullKind::Mvs => "MVS",
            HullKind::Box => "box",
            HullKind::Prescribed(_) => "prescribed-vertex",
            HullKind::Polygon(k) => return write!(f, "polygon-{k}"),
        };
        f.write_str(s)
    }
}

/// The hull kinds by name (lower case; parsing ignores case, and "rno" is IRNO). A prescribed
/// simplex has no name: it is built from its vertex indices.
impl crate::names::OptionName for HullKind {
    const WHAT: &'static str = "hull kind";
    const NAMES: &'static [&'static str] = &["sn", "nn", "snnn", "ino", "irno", "cno", "no", "mvs", "box"];
    fn name(&self) -> &'static str {
        match self {
            HullKind::Sn => "sn",
            HullKind::Nn => "nn",
            HullKind::Snnn => "snnn",
            HullKind::Ino => "ino",
            HullKind::Irno => "irno",
            HullKind::Cno => "cno",
            HullKind::No => "no",
            HullKind::Mvs => "mvs",
            HullKind::Box => "box",
            HullKind::Prescribed(_) => "prescribed",
            HullKind::Polygon(_) => "polygon",
        }
    }
    fn from_name(s: &str) -> std::result::Result<Self, crate::names::UnknownName> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "sn" => HullKind::Sn,
            "nn" => HullKind::Nn,
            "snnn" => HullKind::Snnn,
            "ino" => HullKind::Ino,
            "irno" | "rno" => HullKind::Irno,
            "cno" => HullKind::Cno,
            "no" => HullKind::No,
            "mvs" => HullKind::Mvs,
            "box" => HullKind::Box,
            _ => return Err(crate::names::unknown::<HullKind>(s)),
        })
    }
}

impl std::str::FromStr for HullKind {
    type Err = crate::names::UnknownName;
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        <HullKind as crate::names::OptionName>::from_name(s)
    }
}

/// Settings of [`hull`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HullSettings {
    /// The hull type.
    pub kind: HullKind,
    /// Seed of the CNO/MVS multistart (same seed → same vertices). Default 0.
    pub seed: u64,
    /// Number of seeded random rotations of a regular simplex among the CNO/MVS starts, besides
    /// the three deterministic ones (SNNN, IRNO and a regular simplex). Default 16.
    pub random_starts: usize,
    /// Number of seeded starts through samples that are extreme along random directions. Default 16.
    pub sample_starts: usize,
    /// Objective-and-gradient evaluations per local run (BFGS, stopping earlier when it
    /// converges). Default 2000.
    pub max_evals: usize,
    /// Local restarts from the best point of a start (stops early when one no longer
    /// improves). Default 2.
    pub restarts: usize,
    /// The norm h of the CNO objective ‖(−ln maxᵢ)ᵢ‖_h: small h lets a few maxima reach 1, large
    /// h spreads the deficits evenly (maximising the smallest maximum as h → ∞). Default 4.
    pub cno_norm: f64,
    /// A local run stops when four iterations in a row lower the objective by less than this
    /// (relative). Default 1e-12.
    pub ftol: f64,
    /// Newton iterations of IRNO on the facet widths. Default 100 (it ends in a few: the widths
    /// are piecewise linear in the normals).
    pub newton_iterations: usize,
    /// IRNO has converged when every facet width is within this of their mean (relative).
    /// Default 1e-13.
    pub newton_tol: f64,
    /// Tolerances (SN/NN checks, affine reduction).
    pub tolerances: Tolerances,
}

impl Default for HullSettings {
    fn default() -> Self {
        HullSettings {
            kind: HullKind::Cno,
            seed: 0,
            random_starts: 16,
            sample_starts: 16,
            max_evals: 2000,
            restarts: 2,
            cno_norm: 4.0,
            ftol: 1e-12,
            newton_iterations: 100,
            newton_tol: 1e-13,
            tolerances: Tolerances::default(),
        }
    }
}

impl HullSettings {
    /// Default settings for `kind`.
    pub fn of(kind: HullKind) -> Self {
        HullSettings { kind, ..Default::default() }
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`CoreError::InvalidSetting`] naming the setting.
    pub fn validate(&self) -> Result<()> {
        let bad = |name, reason: String| Err(CoreError::InvalidSetting { name, reason });
        if self.max_evals == 0 {
            return bad("max_evals", "must be at least 1".into());
        }
        if self.newton_iterations == 0 {
            return bad("newton_iterations", "must be at least 1".into());
        }
        for (name, v) in [("cno_norm", self.cno_norm)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, format!("must be finite and positive, got {v}"));
            }
        }
        for (name, v) in [("ftol", self.ftol), ("newton_tol", self.newton_tol)] {
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return bad(name, format!("must be in [0, 1), got {v}"));
            }
        }
        let t = &self.tolerances;
        for (name, v) in [
            ("tolerances.sn", t.sn),
            ("tolerances.nn", t.nn),
            ("tolerances.affine", t.affine),
            ("tolerances.reconstruction", t.reconstruction),
            ("tolerances.hull_reconstruction", t.hull_reconstruction),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, format!("must be finite and non-negative, got {v}"));
            }
        }
        Ok(())
    }
}

/// Diagnostics of a hull (every result carries them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HullDiagnostics {
    /// The hull type.
    pub kind: HullKind,
    /// Number of vertices k (columns of W).
    pub vertices: usize,
    /// Affine dimension d of the sample set.
    pub affine_dim: usize,
    /// max over rows of |Σⱼ Wₖⱼ − 1|.
    pub sn_error: f64,
    /// Smallest entry of W.
    pub min_entry: f64,
    /// Per column max (1 = normal).
    pub column_max: Vec<f64>,
    /// Per column min (0 = inverted normal).
    pub column_min: Vec<f64>,
    /// Distance from NO: 1 − min over columns of the column max.
    pub no_distance: f64,
    /// Distance from INO: max over columns of the column min.
    pub ino_distance: f64,
    /// d-volume of the simplex in U's coordinates (`None` for SN, NN and box).
    pub volume: Option<f64>,
    /// ‖W·T − U‖_max.
    pub reconstruction_error: f64,
    /// Optimiser evaluations (CNO, MVS; all starts) or Newton iterations (IRNO); 0 for closed forms.
    pub iterations: usize,
    /// The optimised objective: CNO's ‖(−ln maxᵢ)ᵢ‖_h (0 = normal), MVS's volume in U's
    /// coordinates; `None` for the other kinds.
    pub objective: Option<f64>,
    /// The local optima of the CNO/MVS starts (`None` for the other kinds).
    pub spread: Option<StartSpread>,
    /// How far the vertex systems reach beyond the sampled systems along this mode: the largest
    /// over the system entries (and the other modes' vertices) of (range over the vertices) /
    /// (range over the grid samples). 1 when the vertices are extreme samples; a tight simplex
    /// around a curve is a few. Filled by [`hull_mode`] (it needs the core); `None` for a bare
    /// weighting matrix.
    pub vertex_spread: Option<f64>,
    /// What a user may want to act on (empty when nothing stands out).
    pub warnings: Vec<HullWarning>,
    /// Off-grid error of the TP model after the core is recomputed: max |S_TP(p) − S(p)| on seeded
    /// random points with interpolated weights (filled by [`convex_hull_checked`]).
    pub off_grid_error: Option<f64>,
}

/// The objective values at the local optima of a multistart (CNO, MVS): how much the result
/// depends on where the local method starts. Many starts near `best` mean a robust optimum; a
/// single one means more starts may find a better one.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StartSpread {
    /// Number of starts.
    pub starts: usize,
    /// The best objective value (the result's).
    pub best: f64,
    /// The median over the starts.
    pub median: f64,
    /// The worst finite value.
    pub worst: f64,
    /// Starts that ended within [`NEAR_BEST_RTOL`] of the best.
    pub near_best: usize,
    /// Starts whose local method ran out of evaluations (`max_evals`) before it converged.
    pub budget_exhausted: usize,
    /// Starts outside the admissible simplices (degenerate, or a vertex beyond the extent limit)
    /// that therefore found no local optimum.
    pub failed: usize,
}

/// A start ends "near the best" within this fraction of the best objective value.
pub const NEAR_BEST_RTOL: f64 = 0.01;

impl StartSpread {
    /// The spread of `values` (lower is better; infinite values are failed starts).
    pub(crate) fn of(values: &[f64], budget_exhausted: usize) -> Self {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        let best = v.first().copied().unwrap_or(f64::INFINITY);
        let near_best = v.iter().filter(|&&x| x <= best + NEAR_BEST_RTOL * best.abs()).count();
        StartSpread {
            starts: values.len(),
            best,
            median: v.get(v.len() / 2).copied().unwrap_or(f64::INFINITY),
            worst: v.last().copied().unwrap_or(f64::INFINITY),
            near_best,
            budget_exhausted,
            failed: values.len() - v.len(),
        }
    }
}

/// A hull's vertex systems count as far outside the sampled range when their
/// [`HullDiagnostics::vertex_spread`] exceeds this: LMIs on such vertices are needlessly
/// conservative (and badly scaled). Measured (`cargo run --release --example auto_hull -- --system
/// wing|tora`): on the wing's U mode CNO 1.37, MVS 1.16, IRNO 1.83, SNNN 4.61; on the TORA's rank-5
/// mode CNO 1.52, MVS 1.42, IRNO 5.03, SNNN 10.6.
pub const VERTEX_SPREAD_WARNING: f64 = 3.0;

/// Something in a hull a user can act on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum HullWarning {
    /// The vertex systems reach far beyond the sampled ones (e.g. the raw SNNN): try CNO or MVS,
    /// whose vertices stay close to the samples.
    VerticesFarOutside {
        /// [`HullDiagnostics::vertex_spread`].
        spread: f64,
        /// [`VERTEX_SPREAD_WARNING`].
        limit: f64,
    },
    /// Only one start of the multistart reached the best value: another start might find a
    /// better hull (raise `random_starts`/`sample_starts`, or compare seeds).
    SingleBestStart {
        /// Starts in all.
        starts: usize,
    },
    /// Local runs ran out of evaluations before they converged (raise `max_evals`).
    BudgetExhausted {
        /// How many.
        runs: usize,
    },
}

impl std::fmt::Display for HullWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HullWarning::VerticesFarOutside { spread, limit } => write!(
                f,
                "the vertex systems span {spread:.1}× the sampled systems' range (warning above {limit}): \
                 LMIs on them are needlessly conservative; try CNO or MVS"
            ),
            HullWarning::SingleBestStart { starts } => {
                write!(f, "only 1 of {starts} starts reached the best value: more starts or other seeds may find a better hull")
            }
            HullWarning::BudgetExhausted { runs } => {
                write!(f, "{runs} local runs ran out of evaluations before converging: raise max_evals")
            }
        }
    }
}

/// A hull of one weighting matrix: U = W·T.
#[derive(Clone, Debug)]
pub struct Hull {
    /// New weights (M × k).
    pub w: Mat<f64>,
    /// Vertex coordinates (k × r).
    pub t: Mat<f64>,
    /// Diagnostics.
    pub diagnostics: HullDiagnostics,
}

/// U is rank deficient (no hull can represent it with r functions) when σ_min/σ_max ≤ this.
const RANK_DEFICIENT_RTOL: f64 = 1e-12;

fn check_finite(u: MatRef<'_, f64>) -> Result<()> {
    let (m, r) = (u.nrows(), u.ncols());
    if r == 0 {
        return Err(CoreError::shape("weighting matrix columns", "≥ 1", 0));
    }
    for j in 0..r {
        for i in 0..m {
            if !u[(i, j)].is_finite() {
                return Err(CoreError::NonFiniteInput { what: "weighting matrix", row: i, col: j });
            }
        }
    }
    Ok(())
}

fn check_input(u: MatRef<'_, f64>, kind: &HullKind) -> Result<()> {
    let (m, r) = (u.nrows(), u.ncols());
    if m < r + 1 {
        return Err(CoreError::shape("weighting matrix rows (grid points)", format!("≥ r + 1 = {}", r + 1), m));
    }
    let sv = u.singular_values().map_err(|_| CoreError::NoConvergence { what: "SVD of the weighting matrix" })?;
    if sv[r - 1] <= RANK_DEFICIENT_RTOL * sv[0] || sv[0] == 0.0 {
        return Err(CoreError::NotConvexifiable {
            kind: kind.clone(),
            reason: format!("the weighting matrix is rank deficient (σ_min/σ_max = {:.2e})", sv[r - 1] / sv[0].max(f64::MIN_POSITIVE)),
        });
    }
    Ok(())
}

/// Computes the hull `settings.kind` of the weighting matrix `u` (M × r).
///
/// # Errors
/// [`CoreError::NonFiniteInput`], [`CoreError::Shape`] (M < r + 1), [`CoreError::NotConvexifiable`]
/// (rank-deficient U, NO that does not exist, prescribed samples that do not enclose the data),
/// [`CoreError::HullNotConverged`], [`CoreError::HullCheckFailed`] (a result that fails its own
/// SN, NN or reconstruction check is never returned).
///
/// # Example
/// ```
/// use tp_core::hull::{hull, HullKind, HullSettings};
/// // Two weighting functions on 50 points: 1 and t.
/// let u = faer::Mat::from_fn(50, 2, |i, j| if j == 0 { 1.0 } else { i as f64 / 49.0 });
/// let h = hull(u.as_ref(), &HullSettings::of(HullKind::Cno)).unwrap();
/// assert_eq!(h.diagnostics.vertices, 2);
/// assert!(h.diagnostics.no_distance < 1e-12); // both weights reach 1: normal
/// ```
pub fn hull(u: MatRef<'_, f64>, settings: &HullSettings) -> Result<Hull> {
    settings.validate()?;
    check_finite(u)?;
    // Scale-safe: the hull of 2⁻ᵉU is computed (W does not depend on the scale), T is scaled back.
    let exp = exponent((0..u.ncols()).flat_map(|j| (0..u.nrows()).map(move |i| u[(i, j)].abs())).fold(0.0, f64::max));
    let mut h = if exp == 0 {
        hull_unit(u, settings)?
    } else {
        let unit = Mat::from_fn(u.nrows(), u.ncols(), |i, j| ldexp(u[(i, j)], -exp));
        let mut h = hull_unit(unit.as_ref(), settings)?;
        h.t.as_mut().col_iter_mut().for_each(|c| c.iter_mut().for_each(|x| *x = ldexp(*x, exp)));
        let d = &mut h.diagnostics;
        d.reconstruction_error = ldexp(d.reconstruction_error, exp);
        d.volume = d.volume.map(|v| ldexp(v, exp.saturating_mul(d.affine_dim as i32))).filter(|v| v.is_finite());
        if d.kind == HullKind::Mvs {
            d.objective = d.volume;
        }
        h
    };
    if h.t.col_iter().any(|c| c.iter().any(|x| !x.is_finite())) {
        return Err(CoreError::MagnitudeOverflow { what: "the hull's vertex coordinates", value: f64::INFINITY, exponent: exp });
    }
    h.check(ldexp(1.0, exp), &settings.tolerances)?;
    Ok(h)
}

impl Hull {
    /// The hull's own checks: sum normalisation (every kind but NN), non-negativity (every kind
    /// but SN) and U = W·T to `Tolerances::hull_reconstruction`·`scale` (scale = max |U| within a
    /// factor of two).
    ///
    /// # Errors
    /// [`CoreError::HullCheckFailed`] naming the check and the value.
    fn check(&mut self, scale: f64, tol: &Tolerances) -> Result<()> {
        let d = &self.diagnostics;
        let fail = |check, value: f64, tolerance| Err(CoreError::HullCheckFailed { kind: d.kind.clone(), check, value, tolerance });
        if d.kind != HullKind::Nn && !(d.sn_error <= tol.sn) {
            return fail("sum normalisation (max |Σw − 1|)", d.sn_error, tol.sn);
        }
        if d.kind != HullKind::Sn && !(d.min_entry >= -tol.nn) {
            return fail("non-negativity (−min w)", -d.min_entry, tol.nn);
        }
        let rel = d.reconstruction_error / scale;
        if !(rel <= tol.hull_reconstruction) {
            return fail("reconstruction (max |W·T − U| / max |U|)", rel, tol.hull_reconstruction);
        }
        Ok(())
    }
}

/// [`hull`] of a finite U of magnitude about one.
fn hull_unit(u: MatRef<'_, f64>, settings: &HullSettings) -> Result<Hull> {
    check_input(u, &settings.kind)?;
    let tol = &settings.tolerances;
    let frame = Frame::new(u, tol.affine)?;
    if let HullKind::Polygon(k) = settings.kind {
        return polygon_hull(u, &frame, k, settings);
    }
    if settings.kind == HullKind::Box {
        // Closed-form vertices: W may be rank deficient (2^d multilinear columns), T is exact.
        let t = frame.to_u(&frame.box_corners());
        return finish(u, frame.boxed(), Some(t), &settings.kind, frame.dim(), SolveInfo::default(), false, tol);
    }
    let (w, info, simplex) = match &settings.kind {
        HullKind::Sn => (frame::sn(u), SolveInfo::default(), false),
        HullKind::Nn => (frame::nn(u, &frame), SolveInfo::default(), false),
        HullKind::Box => unreachable!(),
        HullKind::Snnn => (frame.snnn(), SolveInfo::default(), true),
        HullKind::Prescribed(rows) => (frame.prescribed(rows, tol.nn)?, SolveInfo::default(), true),
        kind => {
            let (w, info) = simplex::solve(&frame, kind, settings)?;
            (w, info, true)
        }
    };
    finish(u, w, None, &settings.kind, frame.dim(), info, simplex, tol)
}

/// [`HullKind::Polygon`]: corner cutting from the MVS triangle, Wachspress weights.
fn polygon_hull(u: MatRef<'_, f64>, frame: &Frame, k: usize, settings: &HullSettings) -> Result<Hull> {
    let kind = HullKind::Polygon(k);
    if frame.dim() != 2 || k < 3 {
        return Err(CoreError::NotConvexifiable {
            kind,
            reason: format!("a polygon needs samples of affine dimension 2 and k ≥ 3 vertices (dimension {}, k = {k})", frame.dim()),
        });
    }
    let (w3, info) = simplex::solve(frame, &HullKind::Mvs, settings)?;
    let (p, _) = crate::linalg::pinv(w3.as_ref(), settings.tolerances.reconstruction)?;
    let triangle = crate::linalg::mul(p.as_ref(), frame.q.as_ref());
    let poly = polygon::tight_polygon(frame, &triangle, k)?;
    let w = polygon::wachspress(frame, &poly);
    let t = frame.to_u(&Mat::from_fn(k, 2, |i, j| poly[i][j]));
    let info = SolveInfo { iterations: info.iterations, objective: None, spread: None };
    finish(u, w, Some(t), &kind, 2, info, false, &settings.tolerances)
}

/// T by least squares over all rows (W⁺U) unless given; then the diagnostics.
#[allow(clippy::too_many_arguments)]
fn finish(
    u: MatRef<'_, f64>,
    w: Mat<f64>,
    t: Option<Mat<f64>>,
    kind: &HullKind,
    d: usize,
    info: SolveInfo,
    simplex: bool,
    tol: &Tolerances,
) -> Result<Hull> {
    let (m, k) = (w.nrows(), w.ncols());
    let t = match t {
        Some(t) => t,
        None => {
            let (p, _) = crate::linalg::pinv(w.as_ref(), tol.reconstruction)?;
            crate::linalg::mul(p.as_ref(), u)
        }
    };
    let rec = crate::linalg::mul(w.as_ref(), t.as_ref());
    let mut recon = 0.0f64;
    for j in 0..u.ncols() {
        for i in 0..m {
            recon = recon.max((rec[(i, j)] - u[(i, j)]).abs());
        }
    }
    let sn_error = (0..m).map(|i| ((0..k).map(|j| w[(i, j)]).sum::<f64>() - 1.0).abs()).fold(0.0, f64::max);
    let column_max: Vec<f64> = (0..k).map(|j| (0..m).map(|i| w[(i, j)]).fold(f64::NEG_INFINITY, f64::max)).collect();
    let column_min: Vec<f64> = (0..k).map(|j| (0..m).map(|i| w[(i, j)]).fold(f64::INFINITY, f64::min)).collect();
    let min_entry = column_min.iter().copied().fold(f64::INFINITY, f64::min);
    let volume = if simplex && k == d + 1 {
        // Vertices in U coordinates; volume of the d-simplex via the Gram determinant.
        let e = Mat::from_fn(d, u.ncols(), |i, j| t[(i + 1, j)] - t[(0, j)]);
        let g = crate::linalg::mul(e.as_ref(), e.transpose());
        let det = if d == 0 { 1.0 } else { g.determinant() };
        let fact: f64 = (1..=d).map(|x| x as f64).product();
        Some(det.max(0.0).sqrt() / fact)
    } else {
        None
    };
    let diagnostics = HullDiagnostics {
        kind: kind.clone(),
        vertices: k,
        affine_dim: d,
        sn_error,
        min_entry,
        no_distance: 1.0 - column_max.iter().copied().fold(f64::INFINITY, f64::min),
        ino_distance: column_min.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        column_max,
        column_min,
        volume,
        reconstruction_error: recon,
        iterations: info.iterations,
        objective: if *kind == HullKind::Mvs { volume.or(info.objective) } else { info.objective },
        warnings: info.spread.as_ref().map(spread_warnings).unwrap_or_default(),
        spread: info.spread,
        vertex_spread: None,
        off_grid_error: None,
    };
    Ok(Hull { w, t, diagnostics })
}

fn spread_warnings(s: &StartSpread) -> Vec<HullWarning> {
    let mut w = Vec::new();
    if s.near_best < 2 && s.starts > 1 {
        w.push(HullWarning::SingleBestStart { starts: s.starts });
    }
    if s.budget_exhausted > 0 {
        w.push(HullWarning::BudgetExhausted { runs: s.budget_exhausted });
    }
    w
}

/// [`HullDiagnostics::vertex_spread`] of mode `n` of `model` (whose mode-n weights are `w`):
/// streamed over the grid samples, memory of the core's size.
fn vertex_spread(model: &TpModel, n: usize) -> f64 {
    let ranks = model.ranks();
    let (rows, cols) = model.shape();
    let k = ranks[n];
    let outer: usize = ranks[..n].iter().product();
    let inner: usize = ranks[n + 1..].iter().product::<usize>() * rows * cols;
    let core = model.core();
    let w = model.weights(n);
    let entries = outer * inner;
    let (mut vlo, mut vhi) = (vec![f64::INFINITY; entries], vec![f64::NEG_INFINITY; entries]);
    let (mut slo, mut shi) = (vec![f64::INFINITY; entries], vec![f64::NEG_INFINITY; entries]);
    let mut sample = vec![0.0; inner];
    for o in 0..outer {
        let slab = &core[o * k * inner..(o + 1) * k * inner];
        for j in 0..k {
            for (e, &v) in slab[j * inner..(j + 1) * inner].iter().enumerate() {
                vlo[o * inner + e] = vlo[o * inner + e].min(v);
                vhi[o * inner + e] = vhi[o * inner + e].max(v);
            }
        }
        for i in 0..w.nrows() {
            sample.iter_mut().for_each(|x| *x = 0.0);
            for j in 0..k {
                let wij = w[(i, j)];
                sample.iter_mut().zip(&slab[j * inner..(j + 1) * inner]).for_each(|(x, v)| *x += wij * v);
            }
            for (e, &v) in sample.iter().enumerate() {
                slo[o * inner + e] = slo[o * inner + e].min(v);
                shi[o * inner + e] = shi[o * inner + e].max(v);
            }
        }
    }
    let scale = core.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    (0..entries)
        .filter(|&e| shi[e] - slo[e] > CONSTANT_ENTRY_RTOL * scale)
        .map(|e| (vhi[e] - vlo[e]) / (shi[e] - slo[e]))
        .fold(1.0, f64::max)
}

/// A system entry counts as constant along a mode when its sampled range is below this fraction
/// of the core's largest entry (its vertices are then constant too: they are affine combinations
/// of the samples).
const CONSTANT_ENTRY_RTOL: f64 = 1e-9;

/// The hull of one mode of a TP model, with the diagnostics (including
/// [`HullDiagnostics::vertex_spread`] and its warning); the mode index is filled into the
/// errors.
///
/// # Errors
/// Those of [`hull`].
pub fn hull_mode(tp: &TpModel, mode: usize, settings: &HullSettings) -> Result<(TpModel, HullDiagnostics)> {
    if mode >= tp.grid().dim() {
        return Err(CoreError::shape("mode index", format!("< {}", tp.grid().dim()), mode));
    }
    let h = hull(tp.weights(mode).as_ref(), settings).map_err(|e| CoreError::InMode { mode, source: Box::new(e) })?;
    apply_hull(tp, mode, h)
}

/// The model with mode `mode`'s weights replaced by the hull `h` of them, with the diagnostics
/// completed by [`HullDiagnostics::vertex_spread`] and its warning.
pub(crate) fn apply_hull(tp: &TpModel, mode: usize, h: Hull) -> Result<(TpModel, HullDiagnostics)> {
    let model = tp.with_mode_factor(mode, h.w, &h.t)?;
    let mut diagnostics = h.diagnostics;
    let spread = vertex_spread(&model, mode);
    diagnostics.vertex_spread = Some(spread);
    if spread > VERTEX_SPREAD_WARNING {
        diagnostics.warnings.push(HullWarning::VerticesFarOutside { spread, limit: VERTEX_SPREAD_WARNING });
    }
    Ok((model, diagnostics))
}

/// Applies one hull per mode (`settings.len()` = N, or 1 for the same hull on every mode).
///
/// # Errors
/// [`CoreError::Shape`] for a wrong number of settings; those of [`hull`].
///
/// # Example
/// ```
/// use tp_core::{Domain, FnModel, Grid, TransformSettings, tp_transform};
/// use tp_core::hull::{convex_hull, HullKind, HullSettings};
/// let f = FnModel::scalar(2, |p| p[0] * p[1] + p[0].sin());
/// let grid = Grid::equidistant(&Domain::new(&[(0.0, 2.0), (-1.0, 1.0)]).unwrap(), &[30, 30]).unwrap();
/// let (tp, _) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
/// let (cno, diags) = convex_hull(&tp, &[HullSettings::of(HullKind::Cno)]).unwrap();
/// assert!(diags.iter().all(|d| d.min_entry >= -1e-12 && d.sn_error < 1e-12));
/// // The convex form is the same model: at a grid point it reproduces f to round-off.
/// let g = (grid.axis(0).points()[7], grid.axis(1).points()[11]);
/// let s = cno.eval(&[g.0, g.1], tp_core::OutOfDomain::Error).unwrap()[(0, 0)];
/// assert!((s - (g.0 * g.1 + g.0.sin())).abs() < 1e-12);
/// ```
pub fn convex_hull(tp: &TpModel, settings: &[HullSettings]) -> Result<(TpModel, Vec<HullDiagnostics>)> {
    let n = tp.grid().dim();
    if settings.len() != n && settings.len() != 1 {
        return Err(CoreError::shape("hull settings (one, or one per mode)", n, settings.len()));
    }
    let mut cur = tp.clone();
    let mut diags = Vec::with_capacity(n);
    for mode in 0..n {
        let s = if settings.len() == 1 { &settings[0] } else { &settings[mode] };
        let (next, d) = hull_mode(&cur, mode, s)?;
        cur = next;
        diags.push(d);
    }
    Ok((cur, diags))
}

/// [`convex_hull`], then the off-grid error of the convex TP model against the original `model`
/// on `points` seeded random points (interpolated weights), stored in every mode's
/// [`HullDiagnostics::off_grid_error`]; also returns the full accuracy report.
///
/// # Errors
/// Those of [`convex_hull`] and [`crate::accuracy`].
pub fn convex_hull_checked<M: crate::QlpvModel + ?Sized>(
    tp: &TpModel,
    settings: &[HullSettings],
    model: &M,
    points: usize,
    seed: u64,
) -> Result<(TpModel, Vec<HullDiagnostics>, crate::AccuracyReport)> {
    let (cvx, mut diags) = convex_hull(tp, settings)?;
    let acc = crate::accuracy(model, &cvx, points, seed)?;
    for d in &mut diags {
        d.off_grid_error = Some(acc.max_abs_interpolated);
    }
    Ok((cvx, diags, acc))
}
