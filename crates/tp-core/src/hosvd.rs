//! Step 2 of the TP model transformation: the HOSVD of the sampled system tensor along the
//! parameter modes (paper eq. 9), giving the HOSVD-based canonical form: per-mode singular
//! values, orthonormal discretised weighting matrices Uₙ and the core tensor of vertex systems.
//! The two system-matrix modes stay whole.
//!
//! [`hosvd`] never forms the full tensor. Entries are grouped by the parameters they depend on
//! (the [`DependencyMask`]); each group is sampled only on the sub-grid of its own parameters,
//! and a group that depends on many parameters is streamed slab by slab through a backward-stable
//! thin factor (`ThinFactor`) per mode. [`hosvd_full`] is the plain dense HOSVD of a sampled
//! tensor (TP Tool's `hosvd_lpv`), kept as the reference.

use crate::error::{CoreError, Result};
use crate::factor::ThinFactor;
use crate::grid::Grid;
use crate::linalg::{fix_signs, thin_svd};
use crate::magnitude::{Scaled, at_unit_scale, exponent, ldexp, max_abs, probe_exponent};
use crate::model::{DependencyMask, QlpvModel};
use crate::sampling::mask::{ProbeSettings, detect_dependencies};
use crate::sampling::{Samples, check_model_grid, eval_checked, sample_block};
use crate::tensor::{linear_index, mode_product, multi_index, unfold, unfold_rows_into};
use crate::tolerances::Tolerances;
use faer::Mat;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

/// Largest core tensor the transformation builds (4 GiB): more vertices than any LMI could take.
pub const MAX_CORE_BYTES: f64 = 4.0 * (1u64 << 30) as f64;

/// How many weighting functions (singular vectors) each mode keeps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub enum RankSelection {
    /// The exact minimal form: drop only numerically zero singular values
    /// (σᵢ ≤ [`Tolerances::rank`]·σ₁). This is what the paper uses (§5.2).
    #[default]
    Exact,
    /// At most `caps[n]` per mode (and never more than the exact rank): the complexity/accuracy
    /// trade-off of §1, with the discarded singular values as the error bound.
    Cap(Vec<usize>),
    /// Keep σᵢ > `tau`·σ₁ in every mode.
    Relative(f64),
}

crate::option_names!(MaskUsed, "mask used", { "given" => Given, "detected" => Detected, "none" => None, "cross" => Cross });

/// Where the dependency mask comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum MaskSource {
    /// The model's own mask if it has one, else one detected by probing. (Default.)
    Auto(ProbeSettings),
    /// The model's own mask if it has one, else stream the full grid.
    Model,
    /// This mask.
    Given(DependencyMask),
    /// Ignore any mask: every entry is treated as depending on every parameter (streaming).
    None,
}

/// The mask sources by name: "auto" (with default probe settings), "model" and "none"; a given
/// mask has no name (it is data) and prints as "given".
impl crate::names::OptionName for MaskSource {
    const WHAT: &'static str = "mask source";
    const NAMES: &'static [&'static str] = &["auto", "model", "none"];
    fn name(&self) -> &'static str {
        match self {
            MaskSource::Auto(_) => "auto",
            MaskSource::Model => "model",
            MaskSource::Given(_) => "given",
            MaskSource::None => "none",
        }
    }
    fn from_name(s: &str) -> std::result::Result<Self, crate::names::UnknownName> {
        match s {
            "auto" => Ok(MaskSource::default()),
            "model" => Ok(MaskSource::Model),
            "none" => Ok(MaskSource::None),
            _ => Err(crate::names::unknown::<MaskSource>(s)),
        }
    }
}

impl std::str::FromStr for MaskSource {
    type Err = crate::names::UnknownName;
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        <MaskSource as crate::names::OptionName>::from_name(s)
    }
}

impl Default for MaskSource {
    fn default() -> Self {
        MaskSource::Auto(ProbeSettings::default())
    }
}

/// Settings of [`hosvd`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HosvdSettings {
    /// Rank selection. Default [`RankSelection::Exact`].
    pub ranks: RankSelection,
    /// Dependency mask source. Default [`MaskSource::Auto`].
    pub mask: MaskSource,
    /// Largest slab, in doubles, sampled at once per thread (default 2²⁰ = 8 MiB). Peak memory
    /// of the streaming path is about (threads + 1 + [`PROJECTION_SLABS`]) × this.
    pub slab_elements: usize,
    /// Numerical tolerances.
    pub tolerances: Tolerances,
    /// Reject an exact rank equal to the number of grid points of its axis (the grid cannot show
    /// the true rank). Default true.
    pub reject_saturated_rank: bool,
    /// Largest number of model evaluations the transformation may make (all passes together);
    /// a bigger plan is refused with [`CoreError::TooManySamples`] and an estimate of its run
    /// time. Default 10⁹; `u64::MAX` lifts the limit.
    pub max_samples: u64,
}

impl Default for HosvdSettings {
    fn default() -> Self {
        HosvdSettings {
            ranks: RankSelection::Exact,
            mask: MaskSource::default(),
            slab_elements: 1 << 20,
            tolerances: Tolerances::default(),
            reject_saturated_rank: true,
            max_samples: 1_000_000_000,
        }
    }
}

impl HosvdSettings {
    /// Checks the settings.
    pub fn validate(&self, nmodes: usize) -> Result<()> {
        if self.slab_elements == 0 {
            return Err(CoreError::InvalidSetting { name: "slab_elements", reason: "must be positive".into() });
        }
        let t = &self.tolerances;
        for (name, v) in [("tolerances.rank", t.rank), ("tolerances.stream_drop", t.stream_drop)] {
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return Err(CoreError::InvalidSetting { name, reason: format!("must be in [0, 1), got {v}") });
            }
        }
        match &self.ranks {
            RankSelection::Cap(c) if c.len() != nmodes => Err(CoreError::shape("rank caps (one per mode)", nmodes, c.len())),
            RankSelection::Cap(c) if c.contains(&0) => {
                Err(CoreError::InvalidSetting { name: "ranks", reason: "a rank cap must be at least 1".into() })
            }
            RankSelection::Relative(t) if !(t.is_finite() && *t >= 0.0 && *t < 1.0) => {
                Err(CoreError::InvalidSetting { name: "ranks", reason: format!("relative tolerance must be in [0, 1), got {t}") })
            }
            _ => Ok(()),
        }
    }
}

/// How the mask was obtained (reported).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MaskUsed {
    /// Supplied by the model or the caller.
    Given,
    /// Found by [`detect_dependencies`].
    Detected,
    /// None: the full grid was streamed.
    None,
    /// None: the tensor was sampled on fibres by the cross approximation ([`crate::cross`]).
    Cross,
}

/// The HOSVD-based canonical form of a sampled qLPV model (paper eq. 9).
#[derive(Clone, Debug)]
pub struct Hosvd {
    pub(crate) shape: (usize, usize),
    pub(crate) singular_values: Vec<Vec<f64>>,
    pub(crate) ranks: Vec<usize>,
    pub(crate) u: Vec<Mat<f64>>,
    pub(crate) core: Vec<f64>,
    pub(crate) mask_used: MaskUsed,
    pub(crate) groups: usize,
    pub(crate) dropped_norm: f64,
    pub(crate) mask_widened: Vec<(usize, usize)>,
    pub(crate) tolerances: Tolerances,
}

impl Hosvd {
    /// Every computed singular value of each mode, descending (kept and discarded). Values not
    /// listed are below the numerical floor (zero in exact arithmetic).
    pub fn singular_values(&self) -> &[Vec<f64>] {
        &self.singular_values
    }
    /// Kept rank per mode.
    pub fn ranks(&self) -> &[usize] {
        &self.ranks
    }
    /// Orthonormal weighting matrix Uₙ (Mₙ × rₙ) of mode n.
    pub fn u(&self, n: usize) -> &Mat<f64> {
        &self.u[n]
    }
    /// Core tensor: shape (r₁, …, r_N, rows, cols), C order.
    pub fn core(&self) -> &[f64] {
        &self.core
    }
    /// `(rows, cols)` of S(p).
    pub fn shape(&self) -> (usize, usize) {
        self.shape
    }
    /// The discarded singular values of each mode.
    pub fn discarded(&self) -> Vec<Vec<f64>> {
        self.singular_values.iter().zip(&self.ranks).map(|(s, &r)| s[r.min(s.len())..].to_vec()).collect()
    }
    /// HOSVD truncation bound on the sampled data: ‖F − F̂‖_F ≤ sqrt(Σₙ Σ_{i>rₙ} σ²ₙ,ᵢ).
    pub fn error_bound(&self) -> f64 {
        self.discarded().iter().flatten().map(|s| s * s).sum::<f64>().sqrt()
    }
    /// Whether a mask was used, and how it was obtained.
    pub fn mask_used(&self) -> MaskUsed {
        self.mask_used
    }
    /// Entries (row, col) whose detected dependencies were widened to every parameter because
    /// the form missed the model on held-out grid points (empty when the mask was right or given).
    pub fn mask_widened(&self) -> &[(usize, usize)] {
        &self.mask_widened
    }
    /// Number of dependency groups sampled separately.
    pub fn groups(&self) -> usize {
        self.groups
    }
    /// Frobenius norm of the residuals the streaming factor dropped (round-off level).
    pub fn dropped_norm(&self) -> f64 {
        self.dropped_norm
    }

    /// The form of the samples multiplied by 2ᵉ (singular values, core and dropped norm scale;
    /// the weighting matrices do not).
    ///
    /// # Errors
    /// [`CoreError::MagnitudeOverflow`] when a singular value or a core entry leaves the range of
    /// f64.
    fn unscaled(mut self, exp: i32) -> Result<Self> {
        if exp == 0 {
            return Ok(self);
        }
        for s in self.singular_values.iter_mut().flatten() {
            *s = ldexp(*s, exp);
        }
        self.core.iter_mut().for_each(|x| *x = ldexp(*x, exp));
        self.dropped_norm = ldexp(self.dropped_norm, exp);
        let worst = self.singular_values.iter().flatten().chain(&self.core).find(|x| !x.is_finite());
        if let Some(&v) = worst {
            return Err(CoreError::MagnitudeOverflow { what: "the HOSVD's singular values and core", value: v, exponent: exp });
        }
        Ok(self)
    }
}

pub(crate) fn select_rank(n: usize, s: &[f64], points: usize, sel: &RankSelection, tol: &Tolerances, reject: bool) -> Result<usize> {
    let s1 = s.first().copied().unwrap_or(0.0);
    let exact = s.iter().filter(|&&x| x > tol.rank * s1 && x > 0.0).count();
    if exact == 0 {
        // An identically zero model: keep one (zero) weighting function.
        return Ok(1);
    }
    Ok(match sel {
        RankSelection::Exact => {
            if reject && exact >= points {
                return Err(CoreError::GridTooCoarse {
                    mode: n,
                    points,
                    rank: exact,
                    reason: "the exact rank equals the number of grid points",
                });
            }
            exact
        }
        RankSelection::Cap(c) => exact.min(c[n]),
        RankSelection::Relative(t) => s.iter().filter(|&&x| x > t * s1).count().max(1).min(exact),
    })
}

fn select_ranks(sv: &[Vec<f64>], sizes: &[usize], sel: &RankSelection, tol: &Tolerances, reject: bool) -> Result<Vec<usize>> {
    sv.iter().enumerate().map(|(n, s)| select_rank(n, s, sizes[n], sel, tol, reject)).collect()
}

/// Truncates U to rank r (at least one column) and fixes its signs.
fn truncate(u: &Mat<f64>, r: usize, m: usize) -> Mat<f64> {
    let r = r.min(u.ncols());
    let mut t = if r == 0 { Mat::zeros(m, 1) } else { u.as_ref().subcols(0, r).to_owned() };
    fix_signs(t.as_mut());
    t
}

/// Dense reference HOSVD of a sampled tensor: SVD of each full unfolding (the TP Tool method,
/// ∏M·rows·cols memory). Same conventions as [`hosvd`] (signs, ranks, core layout).
///
/// # Errors
/// [`CoreError::GridTooCoarse`], [`CoreError::InvalidSetting`], [`CoreError::NoConvergence`].
pub fn hosvd_full(samples: &Samples, settings: &HosvdSettings) -> Result<Hosvd> {
    let n = samples.sizes().len();
    settings.validate(n)?;
    let shape = samples.full_shape();
    let exp = exponent(max_abs(samples.data()));
    let data: Vec<f64> = samples.data().iter().map(|&x| ldexp(x, -exp)).collect();
    let mut sv = Vec::with_capacity(n);
    let mut us = Vec::with_capacity(n);
    for mode in 0..n {
        let f = unfold(&data, &shape, mode);
        let svd = thin_svd(f.as_ref(), "SVD of a mode unfolding")?;
        let s = svd.S().column_vector();
        sv.push((0..s.nrows()).map(|i| s[i]).collect::<Vec<_>>());
        us.push(svd.U().to_owned());
    }
    let ranks = select_ranks(&sv, samples.sizes(), &settings.ranks, &settings.tolerances, settings.reject_saturated_rank)?;
    let mut core = data;
    let mut cshape = shape.clone();
    for mode in 0..n {
        let mut u = us[mode].as_ref().subcols(0, ranks[mode]).to_owned();
        fix_signs(u.as_mut());
        core = mode_product(&core, &cshape, mode, u.transpose());
        cshape[mode] = ranks[mode];
        us[mode] = u;
    }
    Hosvd {
        shape: samples.shape(),
        singular_values: sv,
        ranks,
        u: us,
        core,
        mask_used: MaskUsed::None,
        groups: 1,
        dropped_norm: 0.0,
        mask_widened: Vec::new(),
        tolerances: settings.tolerances,
    }
    .unscaled(exp)
}

/// Entries that share one dependency set.
struct Group {
    modes: Vec<usize>,
    entries: Vec<usize>,
}

fn groups_of(mask: &DependencyMask, nmodes: usize) -> Vec<Group> {
    let (r, c, _) = mask.dims();
    let mut map: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
    for e in 0..r * c {
        map.entry(mask.entry_bits(e)).or_default().push(e);
    }
    map.into_iter().map(|(bits, entries)| Group { modes: (0..nmodes).filter(|&k| bits >> k & 1 == 1).collect(), entries }).collect()
}

/// Splits a group's modes into consecutive chunks whose slab (∏Mₖ · entries) fits the budget.
fn chunks_of(modes: &[usize], sizes: &[usize], g: usize, budget: usize) -> Vec<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = Vec::new();
    let mut cur: Vec<usize> = Vec::new();
    let mut prod = g;
    for &k in modes {
        if !cur.is_empty() && prod.saturating_mul(sizes[k]) > budget {
            out.push(std::mem::take(&mut cur));
            prod = g;
        }
        cur.push(k);
        prod = prod.saturating_mul(sizes[k]);
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Runs `f` over every slab of a group (local modes full, the others of the group fixed), in
/// parallel, folding into per-thread accumulators that `merge` reduces. `f` may overwrite the
/// slab (its buffer is refilled for the next one).
#[allow(clippy::too_many_arguments)]
fn for_each_slab<M, A, I, F, R>(model: &M, grid: &Grid, base: &[f64], group: &Group, local: &[usize], init: I, f: F, merge: R) -> Result<A>
where
    M: QlpvModel + ?Sized,
    A: Send,
    I: Fn() -> A + Sync + Send,
    F: Fn(&mut A, &[usize], &mut [f64]) -> Result<()> + Sync + Send,
    R: Fn(A, A) -> Result<A> + Sync + Send,
{
    let outer: Vec<usize> = group.modes.iter().copied().filter(|k| !local.contains(k)).collect();
    let outer_sizes: Vec<usize> = outer.iter().map(|&k| grid.axis(k).len()).collect();
    let nslabs: usize = outer_sizes.iter().product();
    let slab_len: usize = local.iter().map(|&k| grid.axis(k).len()).product::<usize>() * group.entries.len();
    let inner_parallel = nslabs < 2 * rayon::current_num_threads();
    let slab_points = (slab_len / group.entries.len().max(1)) as u64;
    let counter = crate::progress::Counter::new("sampling the grid", "points", Some(slab_points * nslabs as u64));
    let run = |acc: &mut A, buf: &mut Vec<f64>, s: usize| -> Result<()> {
        let mut oidx = vec![0; outer.len()];
        multi_index(s, &outer_sizes, &mut oidx);
        buf.resize(slab_len, 0.0);
        sample_block(model, grid, base, local, &outer, &oidx, &group.entries, buf, inner_parallel)?;
        f(acc, &oidx, buf)?;
        counter.add(slab_points);
        Ok(())
    };
    let out = if inner_parallel {
        let mut acc = init();
        let mut buf = Vec::new();
        for s in 0..nslabs {
            run(&mut acc, &mut buf, s)?;
        }
        Ok(acc)
    } else {
        (0..nslabs)
            .into_par_iter()
            .try_fold(
                || (init(), Vec::new()),
                |(mut acc, mut buf), s| {
                    run(&mut acc, &mut buf, s)?;
                    Ok((acc, buf))
                },
            )
            .map(|r: Result<(A, Vec<f64>)>| r.map(|(a, _)| a))
            .try_reduce_with(merge)
            .unwrap_or_else(|| Ok(init()))
    };
    counter.finish();
    out
}

/// The HOSVD-based canonical form of `model` sampled on `grid`, without the full tensor
/// (paper §3.1, Steps 1–2).
///
/// Memory: with a mask, the largest dependency group's sub-grid; without one, about
/// (threads + 1) slabs of `slab_elements` doubles plus the single pass's projections (at most
/// [`PROJECTION_SLABS`] slabs). The wing's 102⁴ grid with its mask samples five 102² sub-grids;
/// without it, the grid once (slabs of 102² points, projections of 1.2 slabs).
///
/// Numerics: singular values and vectors come from an SVD of backward-stable thin factors of the
/// unfoldings (no Gram matrix), so small singular values keep their relative accuracy. Each Uₙ
/// column has its largest-magnitude entry positive (deterministic signs).
///
/// # Errors
/// [`CoreError::Shape`] (model and grid disagree), model failures, [`CoreError::NonFiniteSample`]
/// naming the grid point, [`CoreError::GridTooCoarse`], [`CoreError::InvalidSetting`].
///
/// # Example
/// ```
/// use tp_core::{Domain, FnModel, Grid, HosvdSettings, hosvd};
/// // f(x, y) = 1 + x·y has TP ranks (2, 2).
/// let f = FnModel::scalar(2, |p| 1.0 + p[0] * p[1]);
/// let grid = Grid::equidistant(&Domain::new(&[(0.0, 1.0), (-1.0, 2.0)]).unwrap(), &[11, 13]).unwrap();
/// let h = hosvd(&f, &grid, &HosvdSettings::default()).unwrap();
/// assert_eq!(h.ranks(), &[2, 2]);
/// ```
pub fn hosvd<M: QlpvModel + ?Sized>(model: &M, grid: &Grid, settings: &HosvdSettings) -> Result<Hosvd> {
    check_model_grid(model, grid)?;
    settings.validate(grid.dim())?;
    // Scale-safe numerics: the samples are multiplied by 2⁻ᵉ so that they are of order one; a
    // probe that missed the model's real magnitude is corrected by one more run at the scale the
    // samples showed.
    let (exp, eval_seconds) = probe_exponent(model, grid)?;
    let (h, exp) = at_unit_scale(exp, |exp| {
        let scaled = Scaled::new(model, exp);
        let h = hosvd_unit(&scaled, grid, settings, eval_seconds)?;
        Ok((h, scaled.max_abs_seen()))
    })?;
    h.unscaled(exp)
}

/// [`hosvd`] on samples already of order one: the mask is found, and a detected mask is checked
/// on held-out grid points and widened where it missed a dependency.
fn hosvd_unit<M: QlpvModel + ?Sized>(model: &M, grid: &Grid, settings: &HosvdSettings, eval_seconds: f64) -> Result<Hosvd> {
    let nm = grid.dim();
    let (rows, cols) = model.shape();
    let (mut mask, mask_used) = match &settings.mask {
        MaskSource::Given(m) => (m.clone(), MaskUsed::Given),
        MaskSource::None => (DependencyMask::full(rows, cols, nm)?, MaskUsed::None),
        MaskSource::Model => match model.dependencies() {
            Some(m) => (m, MaskUsed::Given),
            None => (DependencyMask::full(rows, cols, nm)?, MaskUsed::None),
        },
        MaskSource::Auto(probe) => match model.dependencies() {
            Some(m) => (m, MaskUsed::Given),
            None => (detect_dependencies(model, grid.domain(), probe)?, MaskUsed::Detected),
        },
    };
    if mask.dims() != (rows, cols, nm) {
        return Err(CoreError::shape("dependency mask (rows, cols, N)", format!("{:?}", (rows, cols, nm)), format!("{:?}", mask.dims())));
    }
    let MaskSource::Auto(probe) = &settings.mask else {
        check_budget(&mask, grid, settings, eval_seconds)?;
        return hosvd_masked(model, grid, settings, &mask, mask_used);
    };
    if mask_used != MaskUsed::Detected {
        check_budget(&mask, grid, settings, eval_seconds)?;
        return hosvd_masked(model, grid, settings, &mask, mask_used);
    }
    // A detected mask is a guess from finitely many probes: check the result where it was not
    // sampled, and widen every entry that misses (to every parameter) until none does.
    let mut widened: Vec<(usize, usize)> = Vec::new();
    loop {
        check_budget(&mask, grid, settings, eval_seconds)?;
        let mut h = hosvd_masked(model, grid, settings, &mask, mask_used)?;
        let missed = mask_misses(model, grid, &h, probe, &settings.tolerances)?;
        if missed.entries.is_empty() {
            widened.sort_unstable();
            h.mask_widened = widened;
            return Ok(h);
        }
        let all = if nm == 64 { u64::MAX } else { (1u64 << nm) - 1 };
        let fresh: Vec<usize> = missed.entries.iter().copied().filter(|&e| mask.entry_bits(e) != all).collect();
        if fresh.is_empty() {
            // Every entry that misses already depends on every parameter: the mask is not the
            // cause. The model does not give the same values twice; no answer beats a wrong one.
            let (point, e, relative) = missed.worst.expect("a miss");
            return Err(CoreError::NotReproducible { point, row: e / cols, col: e % cols, relative, allowed: missed.allowed });
        }
        for e in fresh {
            for k in 0..nm {
                mask.set(e / cols, e % cols, k)?;
            }
            widened.push((e / cols, e % cols));
        }
    }
}

/// Model evaluations the transformation will make with `mask`: every group's sub-grid once per
/// streaming pass plus the core pass, or once for the black-box stream's single pass (planned
/// as such; if its projections do not fit, the passes it then needs are checked before they run).
fn planned_samples(mask: &DependencyMask, grid: &Grid, budget: usize) -> f64 {
    let sizes = grid.sizes();
    let groups = groups_of(mask, grid.dim());
    let single = groups.len() == 1;
    groups
        .iter()
        .map(|g| {
            let points: f64 = g.modes.iter().map(|&k| sizes[k] as f64).product();
            if g.modes.is_empty() {
                return 1.0;
            }
            let passes = chunks_of(&g.modes, &sizes, g.entries.len(), budget).len();
            if single && g.modes.len() == grid.dim() && passes >= 2 {
                return points;
            }
            points * (passes + 1) as f64
        })
        .sum()
}

/// Refuses a transformation that would evaluate the model more than `max_samples` times, saying
/// how long it would take at the probed rate.
fn check_budget(mask: &DependencyMask, grid: &Grid, settings: &HosvdSettings, eval_seconds: f64) -> Result<()> {
    let samples = planned_samples(mask, grid, settings.slab_elements);
    let limit = settings.max_samples as f64;
    if samples <= limit {
        return Ok(());
    }
    let threads = rayon::current_num_threads();
    let rate = threads as f64 / eval_seconds.max(1e-12);
    Err(CoreError::TooManySamples { samples, limit, seconds: samples / rate, rate: rate / threads as f64, threads })
}

/// Entries (flat, row-major) whose HOSVD form misses the model at seeded random grid points by
/// more than the form's own error bound plus `Tolerances::mask_check`·max |S|: with the right
/// mask the sampled tensor equals the model on the whole grid and the truncation bound holds at
/// every grid point, so a larger error means a dependency the mask does not have.
fn mask_misses<M: QlpvModel + ?Sized>(model: &M, grid: &Grid, h: &Hosvd, probe: &ProbeSettings, tol: &Tolerances) -> Result<Misses> {
    let nm = grid.dim();
    let (rows, cols) = model.shape();
    let e = rows * cols;
    let sizes = grid.sizes();
    let mut rng = crate::rng::SplitMix64::new(probe.seed ^ 0x6d61_736b_5f63_6865);
    let mut s = vec![0.0; e];
    // Per entry: the largest error and the point where it occurred.
    let mut err: Vec<(f64, Vec<f64>)> = vec![(0.0, Vec::new()); e];
    let mut amax = 0.0f64;
    let mut w = Vec::new();
    for _ in 0..probe.check_points {
        let idx: Vec<usize> = sizes.iter().map(|&m| (rng.next_u64() % m as u64) as usize).collect();
        let p: Vec<f64> = (0..nm).map(|k| grid.axis(k).points()[idx[k]]).collect();
        eval_checked(model, &p, &mut s)?;
        amax = amax.max(max_abs(&s));
        // Vertex weights ∏ₙ Uₙ[iₙ, ·] in C order, then the core contracted with them.
        w.clear();
        w.push(1.0);
        for k in 0..nm {
            let (u, row) = (&h.u[k], idx[k]);
            w = w.iter().flat_map(|&a| (0..u.ncols()).map(move |j| a * u[(row, j)])).collect();
        }
        for (i, er) in err.iter_mut().enumerate() {
            let tp: f64 = w.iter().enumerate().map(|(v, wv)| wv * h.core[v * e + i]).sum();
            let d = (tp - s[i]).abs();
            if !(d <= er.0) {
                *er = (d, p.clone());
            }
        }
    }
    let allowed = h.error_bound() + h.dropped_norm + tol.mask_check * amax;
    let entries: Vec<usize> = (0..e).filter(|&i| !(err[i].0 <= allowed)).collect();
    let worst = entries.iter().copied().max_by(|&a, &b| err[a].0.total_cmp(&err[b].0));
    let scale = amax.max(f64::MIN_POSITIVE);
    Ok(Misses { worst: worst.map(|i| (err[i].1.clone(), i, err[i].0 / scale)), entries, allowed: allowed / scale })
}

/// Entries of a detected mask that miss the model on held-out grid points.
struct Misses {
    entries: Vec<usize>,
    /// The worst miss: point, flat entry, error relative to max |S|.
    worst: Option<(Vec<f64>, usize, f64)>,
    /// The allowed error relative to max |S|.
    allowed: f64,
}

/// [`hosvd`] with a given mask, on samples of order one: factor every dependency group (Step 2),
/// finish the modes (singular values, ranks, U), then the core.
fn hosvd_masked<M: QlpvModel + ?Sized>(
    model: &M,
    grid: &Grid,
    settings: &HosvdSettings,
    mask: &DependencyMask,
    mask_used: MaskUsed,
) -> Result<Hosvd> {
    let nm = grid.dim();
    let (rows, cols) = model.shape();
    let groups = groups_of(mask, nm);
    let mut run = Factoring::new(model, grid, settings);
    // Per group: the values of a constant group (None for the others), for the core.
    let mut constants: Vec<Option<Vec<f64>>> = Vec::with_capacity(groups.len());
    for group in &groups {
        let (sq, constant) = if group.modes.is_empty() {
            let (sq, v) = run.constant_group(group)?;
            (sq, Some(v))
        } else {
            // Black-box streaming (one group over every mode, several passes) fuses the core
            // into its last pass.
            let fuse = groups.len() == 1 && group.modes.len() == nm;
            (run.stream_group(group, fuse)?, None)
        };
        run.push_constant_columns(group, sq)?;
        constants.push(constant);
    }
    let base = run.base.clone();
    let (sv, us, dropped, fused) = run.finish_modes()?;
    let ranks: Vec<usize> = us.iter().map(|u| u.ncols()).collect();
    let core_bytes = ranks.iter().fold(8.0 * (rows * cols) as f64, |a, &r| a * r as f64);
    if core_bytes > MAX_CORE_BYTES {
        return Err(CoreError::TooLarge {
            what: "the core tensor (∏ ranks · rows · cols doubles)",
            bytes: core_bytes,
            limit: MAX_CORE_BYTES,
        });
    }
    let core = match fused {
        Some((local, w)) => fused_core(&local, w, &us, &ranks, &grid.sizes(), rows * cols),
        None => core_from_groups(model, grid, &base, &groups, &constants, &us, &ranks, settings.slab_elements, rows * cols)?,
    };
    Ok(Hosvd {
        shape: (rows, cols),
        singular_values: sv,
        ranks,
        u: us,
        core,
        mask_used,
        groups: groups.len(),
        dropped_norm: dropped.sqrt(),
        mask_widened: Vec::new(),
        tolerances: settings.tolerances,
    })
}

/// The finished modes: singular values, truncated U, dropped energy, and the single pass's
/// partial core (the modes it keeps whole, and W) when there is one.
type FinishedModes = (Vec<Vec<f64>>, Vec<Mat<f64>>, f64, Option<(Vec<usize>, Vec<f64>)>);

/// The state of the factorisation of all groups: one streaming thin factor per mode, the modes
/// finished early by the black-box single pass, and that pass's partial core.
struct Factoring<'a, M: ?Sized> {
    model: &'a M,
    grid: &'a Grid,
    settings: &'a HosvdSettings,
    sizes: Vec<usize>,
    /// Every parameter at its first grid point (where a group's absent parameters sit).
    base: Vec<f64>,
    factors: Vec<ThinFactor>,
    /// Single pass: (σ, U) of the modes finished after it (its slabs' modes).
    early: Vec<Option<(Vec<f64>, Mat<f64>)>>,
    /// Single pass: the modes W keeps whole and W (the others projected on their U).
    fused: Option<(Vec<usize>, Vec<f64>)>,
    dropped_early: f64,
}

impl<'a, M: QlpvModel + ?Sized> Factoring<'a, M> {
    fn new(model: &'a M, grid: &'a Grid, settings: &'a HosvdSettings) -> Self {
        let sizes = grid.sizes();
        let drop = settings.tolerances.stream_drop;
        Factoring {
            model,
            grid,
            settings,
            factors: sizes.iter().map(|&m| ThinFactor::new(m, drop)).collect(),
            early: vec![None; sizes.len()],
            sizes,
            base: grid.axes().iter().map(|a| a.points()[0]).collect(),
            fused: None,
            dropped_early: 0.0,
        }
    }

    /// [`for_each_slab`] over this factorisation's model and grid.
    fn slabs<A, I, F, R>(&self, group: &Group, local: &[usize], init: I, f: F, merge: R) -> Result<A>
    where
        A: Send,
        I: Fn() -> A + Sync + Send,
        F: Fn(&mut A, &[usize], &mut [f64]) -> Result<()> + Sync + Send,
        R: Fn(A, A) -> Result<A> + Sync + Send,
    {
        for_each_slab(self.model, self.grid, &self.base, group, local, init, f, merge)
    }

    /// ∏ of the grid sizes of the modes a group does not depend on (its samples repeat that often).
    fn out_weight(&self, group: &Group) -> f64 {
        (0..self.sizes.len()).filter(|k| !group.modes.contains(k)).map(|k| self.sizes[k] as f64).product()
    }

    /// A group of constant entries: their values and sum of squares.
    fn constant_group(&self, group: &Group) -> Result<(f64, Vec<f64>)> {
        let (rows, cols) = self.model.shape();
        let mut vals = vec![0.0; rows * cols];
        eval_checked(self.model, &self.base, &mut vals)?;
        let v: Vec<f64> = group.entries.iter().map(|&e| vals[e]).collect();
        Ok((v.iter().map(|x| x * x).sum::<f64>(), v))
    }

    /// Streams a group's sub-grid through the factors of its modes, in passes of modes whose slab
    /// fits the budget; returns the group's sum of squares. With `fuse` (and at least two passes)
    /// one pass does all: see [`Factoring::single_pass`].
    fn stream_group(&mut self, group: &Group, fuse: bool) -> Result<f64> {
        let chunks = chunks_of(&group.modes, &self.sizes, group.entries.len(), self.settings.slab_elements);
        if fuse && chunks.len() >= 2 {
            return self.single_pass(group, &chunks);
        }
        let mut total_sq = 0.0;
        for (ci, local) in chunks.iter().enumerate() {
            let ssq = self.stream_pass(group, local, ci == 0)?;
            if ci == 0 {
                total_sq = ssq;
            }
        }
        Ok(total_sq)
    }

    /// The black-box stream (one group over every mode, two or more chunks) in one pass over the
    /// grid. The slabs hold the first chunk's modes L. Each slab is pushed into L's factors and
    /// its projection on L's bases is kept (the leading mode's coordinates come from its push,
    /// the other local modes' by mode products). A basis only grows, so after the pass every
    /// projection is rotated into the finished U of L: that gives W = S ×_{k∈L} U_kᵀ, exact up to
    /// the dropped residuals. As U_k has orthonormal columns, the other modes' unfoldings of W
    /// have the singular values and left singular vectors of S's, so their factors come from W,
    /// and so does the core: the grid is sampled once. Projections beyond
    /// [`PROJECTION_SLABS`] slabs (modes of L with many significant directions) end this:
    /// the other chunks then get their own passes and the core its pass.
    fn single_pass(&mut self, group: &Group, chunks: &[Vec<usize>]) -> Result<f64> {
        let local = &chunks[0];
        let outer: Vec<usize> = group.modes.iter().copied().filter(|k| !local.contains(k)).collect();
        let (sizes, stream_drop) = (&self.sizes, self.settings.tolerances.stream_drop);
        let g = group.entries.len();
        let mut shape: Vec<usize> = local.iter().map(|&k| sizes[k]).collect();
        shape.push(g);
        let outer_sizes: Vec<usize> = outer.iter().map(|&k| sizes[k]).collect();
        let cap = PROJECTION_SLABS.saturating_mul(self.settings.slab_elements);
        let stored = AtomicUsize::new(0);
        let overflow = AtomicBool::new(false);
        let started = Instant::now();
        let init = || vec![SlabPart::new(local, sizes, stream_drop)];
        let parts = self.slabs(
            group,
            local,
            init,
            |parts: &mut Vec<SlabPart>, oidx, data| {
                let part = parts.last_mut().expect("a fold starts with one part");
                let slab_sq = crate::linalg::sum_squares_slice(data);
                part.ssq += slab_sq;
                let y = push_slab(&mut part.factors, &mut part.unfolded, data, &shape, slab_sq)?;
                if overflow.load(Ordering::Relaxed) {
                    part.blocks.clear();
                    return Ok(());
                }
                let (q, block) = project_slab(&y, &part.factors[1..], &shape);
                if stored.fetch_add(block.len(), Ordering::Relaxed) + block.len() > cap {
                    overflow.store(true, Ordering::Relaxed);
                    part.blocks.clear();
                } else {
                    part.blocks.push(SlabBlock { slab: linear_index(oidx, &outer_sizes), q, data: block });
                }
                Ok(())
            },
            |mut a, b| {
                a.extend(b);
                Ok(a)
            },
        )?;
        let ssq: f64 = parts.iter().map(|p| p.ssq).sum();
        // Each part's bases (its blocks' coordinates) before its factors go into the modes'.
        let mut kept: Vec<(Vec<Mat<f64>>, Vec<SlabBlock>)> = Vec::with_capacity(parts.len());
        for part in parts {
            let bases = part.factors.iter().map(|f| f.basis().to_owned()).collect();
            for (&k, f) in local.iter().zip(part.factors) {
                self.factors[k].merge(f)?;
            }
            kept.push((bases, part.blocks));
        }
        let v = self.finish_local(local)?;
        let nq = v.iter().map(|m| m.ncols()).fold(1usize, usize::saturating_mul);
        let wlen = nq.saturating_mul(outer_sizes.iter().product()).saturating_mul(g);
        if overflow.load(Ordering::Relaxed) || wlen > cap {
            drop(kept);
            return self.remaining_passes(group, chunks, started.elapsed().as_secs_f64()).map(|_| ssq);
        }
        let w = assemble_projection(&kept, &v, outer_sizes.iter().product(), g);
        drop(kept);
        let mut wshape: Vec<usize> = v.iter().map(|m| m.ncols()).collect();
        wshape.extend(&outer_sizes);
        wshape.push(g);
        for (pos, &k) in outer.iter().enumerate() {
            self.factors[k].push(unfold(&w, &wshape, local.len() + pos).as_ref())?;
        }
        let ranks: Vec<usize> = local.iter().map(|&k| self.early[k].as_ref().map_or(1, |e| e.1.ncols())).collect();
        self.fused = Some((outer, leading_block(&w, &wshape, &ranks)));
        Ok(ssq)
    }

    /// Finishes the factors of the single pass's local modes: their σ and truncated U go to
    /// `early`; returned per mode is V = [truncated U | the remaining columns of U], the basis
    /// the projections are rotated into (its leading block is the core's).
    fn finish_local(&mut self, modes: &[usize]) -> Result<Vec<Mat<f64>>> {
        let s = self.settings;
        let mut out = Vec::with_capacity(modes.len());
        for &k in modes {
            let f = std::mem::replace(&mut self.factors[k], ThinFactor::new(self.sizes[k], s.tolerances.stream_drop));
            self.dropped_early += f.dropped_sq;
            let (sv_k, u_k) = f.finish()?;
            let r = select_rank(k, &sv_k, self.sizes[k], &s.ranks, &s.tolerances, s.reject_saturated_rank)?;
            let t = truncate(&u_k, r, self.sizes[k]);
            let rest = u_k.ncols().saturating_sub(r);
            let mut v = Mat::zeros(self.sizes[k], t.ncols() + rest);
            v.as_mut().subcols_mut(0, t.ncols()).copy_from(&t);
            v.as_mut().subcols_mut(t.ncols(), rest).copy_from(u_k.as_ref().subcols(r.min(u_k.ncols()), rest));
            self.early[k] = Some((sv_k, t));
            out.push(v);
        }
        Ok(out)
    }

    /// After a single pass whose projections did not fit: a pass per remaining chunk and a core
    /// pass, refused (with the estimate the first pass's time gives) if the sample limit does
    /// not allow them.
    fn remaining_passes(&mut self, group: &Group, chunks: &[Vec<usize>], first_seconds: f64) -> Result<()> {
        let points: f64 = group.modes.iter().map(|&k| self.sizes[k] as f64).product();
        let samples = points * (chunks.len() + 1) as f64;
        let limit = self.settings.max_samples as f64;
        if samples > limit {
            let threads = rayon::current_num_threads();
            let rate = points / first_seconds.max(1e-12);
            return Err(CoreError::TooManySamples { samples, limit, seconds: samples / rate, rate: rate / threads as f64, threads });
        }
        for local in &chunks[1..] {
            self.stream_pass(group, local, false)?;
        }
        Ok(())
    }

    /// One pass over a group's sub-grid with the modes `local` in each slab: their unfoldings go
    /// into per-thread factors (merged into the mode factors); the sum of squares is returned when
    /// `count_sq`.
    fn stream_pass(&mut self, group: &Group, local: &[usize], count_sq: bool) -> Result<f64> {
        let (sizes, drop) = (&self.sizes, self.settings.tolerances.stream_drop);
        let g = group.entries.len();
        let mut shape: Vec<usize> = local.iter().map(|&k| sizes[k]).collect();
        shape.push(g);
        let scale = self.out_weight(group).sqrt();
        // Per thread: the factors, the sum of squares and the unfoldings' buffers (reused slab
        // after slab).
        type Acc = (Vec<ThinFactor>, f64, Vec<Vec<f64>>);
        let init = || -> Acc {
            let factors = local.iter().map(|&k| ThinFactor::new(sizes[k], drop)).collect::<Vec<_>>();
            (factors, 0.0f64, vec![Vec::new(); local.len()])
        };
        let (accs, ssq, _) = self.slabs(
            group,
            local,
            init,
            |(accs, ssq, unfolded): &mut Acc, _oidx, data| {
                if scale != 1.0 {
                    data.iter_mut().for_each(|x| *x *= scale);
                }
                // Every unfolding holds the slab's entries: one sum of squares for all.
                let slab_sq = crate::linalg::sum_squares_slice(data);
                if count_sq {
                    *ssq += slab_sq / (scale * scale);
                }
                push_slab(accs, unfolded, data, &shape, slab_sq).map(|_| ())
            },
            |(mut a, sa, buf), (b, sb, _)| {
                for (x, y) in a.iter_mut().zip(b) {
                    x.merge(y)?;
                }
                Ok((a, sa + sb, buf))
            },
        )?;
        for (&k, acc) in local.iter().zip(accs) {
            self.factors[k].merge(acc)?;
        }
        Ok(ssq)
    }

    /// Modes a group does not depend on see a constant column (its energy spread evenly).
    fn push_constant_columns(&mut self, group: &Group, sq: f64) -> Result<()> {
        let out_weight = self.out_weight(group);
        for k in (0..self.sizes.len()).filter(|k| !group.modes.contains(k)) {
            let c = (out_weight / self.sizes[k] as f64 * sq).sqrt();
            if c > 0.0 {
                self.factors[k].push(Mat::from_fn(self.sizes[k], 1, |_, _| c).as_ref())?;
            }
        }
        Ok(())
    }

    /// Singular values, ranks and truncated U of every mode (the early ones as they were).
    fn finish_modes(mut self) -> Result<FinishedModes> {
        let s = self.settings;
        let nm = self.sizes.len();
        let (mut sv, mut us) = (Vec::with_capacity(nm), Vec::with_capacity(nm));
        let mut dropped = self.dropped_early;
        for (k, f) in std::mem::take(&mut self.factors).into_iter().enumerate() {
            if let Some((s_k, u_k)) = self.early[k].take() {
                sv.push(s_k);
                us.push(u_k);
                continue;
            }
            dropped += f.dropped_sq;
            let (s_k, u_k) = f.finish()?;
            let r = select_rank(k, &s_k, self.sizes[k], &s.ranks, &s.tolerances, s.reject_saturated_rank)?;
            us.push(truncate(&u_k, r, self.sizes[k]));
            sv.push(s_k);
        }
        Ok((sv, us, dropped, self.fused))
    }
}

/// Pushes a slab (of the local modes, `shape` = their sizes and the entries) into their factors:
/// the later modes' unfoldings from row-major copies in this thread's `unfolded` buffers, the
/// leading mode's in place on the slab itself, last (each push overwrites its block with the
/// residual). Returns the slab's coordinates in the leading mode's basis after its push.
fn push_slab(factors: &mut [ThinFactor], unfolded: &mut [Vec<f64>], data: &mut [f64], shape: &[usize], slab_sq: f64) -> Result<Mat<f64>> {
    for (pos, f) in factors.iter_mut().enumerate().skip(1) {
        let buf = &mut unfolded[pos];
        unfold_rows_into(data, shape, pos, buf);
        f.push_rows(buf, slab_sq)?;
    }
    match factors.first_mut() {
        Some(f) => f.push_rows_coords(data, slab_sq),
        None => Ok(Mat::zeros(0, 0)),
    }
}

/// The single pass's projections stop being kept beyond this many slabs' worth of doubles
/// (`slab_elements` each): 64 MiB at the default slab. The wing's 102⁴ grid needs 1.2.
pub const PROJECTION_SLABS: usize = 8;

/// One fold's share of the single pass: its factors of the local modes, sum of squares,
/// unfolding buffers and the projections of its slabs.
struct SlabPart {
    factors: Vec<ThinFactor>,
    ssq: f64,
    unfolded: Vec<Vec<f64>>,
    blocks: Vec<SlabBlock>,
}

impl SlabPart {
    fn new(local: &[usize], sizes: &[usize], drop: f64) -> Self {
        let factors = local.iter().map(|&k| ThinFactor::new(sizes[k], drop)).collect();
        SlabPart { factors, ssq: 0.0, unfolded: vec![Vec::new(); local.len()], blocks: Vec::new() }
    }
}

/// A slab's projection on its part's local bases as they were after its push (their first
/// `q[pos]` columns): shape (q…, entries), C order.
struct SlabBlock {
    /// The slab's linear index over the outer modes.
    slab: usize,
    q: Vec<usize>,
    data: Vec<f64>,
}

/// A slab's projection on the local bases: the leading mode's coordinates `y` (from its push;
/// k₀ × the other local axes' points · entries) projected along each later local mode on Qᵀ.
fn project_slab(y: &Mat<f64>, others: &[ThinFactor], shape: &[usize]) -> (Vec<usize>, Vec<f64>) {
    let (k0, cols) = (y.nrows(), y.ncols());
    let mut d = vec![0.0; k0 * cols];
    for c in 0..cols {
        for a in 0..k0 {
            d[a * cols + c] = y[(a, c)];
        }
    }
    let mut sh = shape.to_vec();
    sh[0] = k0;
    let mut q = vec![k0];
    for (pos, f) in others.iter().enumerate() {
        let b = f.basis();
        d = mode_product(&d, &sh, pos + 1, b.transpose());
        sh[pos + 1] = b.ncols();
        q.push(b.ncols());
    }
    (q, d)
}

/// W = S ×_{k∈L} V_kᵀ, shape (columns of each V…, outer points, entries), from the parts'
/// projections: a block, in its part's bases Q_k (a prefix of their columns), is rotated by
/// V_kᵀ·Q_k and written at its slab.
fn assemble_projection(parts: &[(Vec<Mat<f64>>, Vec<SlabBlock>)], v: &[Mat<f64>], nouter: usize, g: usize) -> Vec<f64> {
    let qf: Vec<usize> = v.iter().map(|m| m.ncols()).collect();
    let nq: usize = qf.iter().product();
    let mut w = vec![0.0; nq * nouter * g];
    for (bases, blocks) in parts {
        let rot: Vec<Mat<f64>> = v.iter().zip(bases).map(|(v, q)| crate::linalg::mul(v.transpose(), q.as_ref())).collect();
        for b in blocks {
            let mut d = b.data.clone();
            let mut sh: Vec<usize> = b.q.clone();
            sh.push(g);
            for (pos, r) in rot.iter().enumerate() {
                d = mode_product(&d, &sh, pos, r.as_ref().subcols(0, b.q[pos]));
                sh[pos] = qf[pos];
            }
            for qi in 0..nq {
                w[(qi * nouter + b.slab) * g..][..g].copy_from_slice(&d[qi * g..(qi + 1) * g]);
            }
        }
    }
    w
}

/// The sub-tensor of `data` (C order, `shape`) with its leading axes cut to their first
/// `lead[i]` indices (the others whole).
fn leading_block(data: &[f64], shape: &[usize], lead: &[usize]) -> Vec<f64> {
    let run: usize = shape[lead.len()..].iter().product();
    let n: usize = lead.iter().product();
    let mut out = Vec::with_capacity(n * run);
    let mut idx = vec![0; lead.len()];
    for i in 0..n {
        multi_index(i, lead, &mut idx);
        let src = linear_index(&idx, &shape[..lead.len()]) * run;
        out.extend_from_slice(&data[src..src + run]);
    }
    out
}

/// The single pass's core: `w` has shape (ranks of the projected modes…, sizes of the modes
/// `local` kept whole…, entries); project the modes kept whole.
fn fused_core(local: &[usize], w: Vec<f64>, us: &[Mat<f64>], ranks: &[usize], sizes: &[usize], entries: usize) -> Vec<f64> {
    let mut shape: Vec<usize> = (0..sizes.len()).map(|k| if local.contains(&k) { sizes[k] } else { ranks[k] }).collect();
    shape.push(entries);
    let mut core = w;
    for &k in local {
        core = mode_product(&core, &shape, k, us[k].transpose());
        shape[k] = ranks[k];
    }
    core
}

/// core = S ×ₙ Uₙᵀ, group by group: a group that depends on modes D contributes
/// (S_D ×_{k∈D} U_kᵀ) ⊗_{k∉D} (column sums of U_k).
#[allow(clippy::too_many_arguments)]
fn core_from_groups<M: QlpvModel + ?Sized>(
    model: &M,
    grid: &Grid,
    base: &[f64],
    groups: &[Group],
    constants: &[Option<Vec<f64>>],
    us: &[Mat<f64>],
    ranks: &[usize],
    budget: usize,
    e_all: usize,
) -> Result<Vec<f64>> {
    let nm = grid.dim();
    let sizes = grid.sizes();
    let colsum: Vec<Vec<f64>> = us.iter().map(|u| (0..u.ncols()).map(|j| (0..u.nrows()).map(|i| u[(i, j)]).sum()).collect()).collect();
    let r_total: usize = ranks.iter().product();
    let mut core = vec![0.0; r_total * e_all];
    let mut idx = vec![0usize; nm];
    for (group, cst) in groups.iter().zip(constants) {
        let g = group.entries.len();
        let dranks: Vec<usize> = group.modes.iter().map(|&k| ranks[k]).collect();
        // proj has shape (ranks of D…, g) in C order.
        let proj: Vec<f64> = if let Some(v) = cst {
            v.clone()
        } else {
            let local = chunks_of(&group.modes, &sizes, g, budget).swap_remove(0);
            let outer: Vec<usize> = group.modes.iter().copied().filter(|k| !local.contains(k)).collect();
            let plen: usize = dranks.iter().product::<usize>() * g;
            let lshape: Vec<usize> = local.iter().map(|&k| sizes[k]).chain([g]).collect();
            for_each_slab(
                model,
                grid,
                base,
                group,
                &local,
                || vec![0.0; plen],
                |acc: &mut Vec<f64>, oidx, data| {
                    // Project the local modes.
                    let mut d = data.to_vec();
                    let mut sh = lshape.clone();
                    for (pos, &k) in local.iter().enumerate() {
                        d = mode_product(&d, &sh, pos, us[k].transpose());
                        sh[pos] = ranks[k];
                    }
                    // Spread over the outer modes with their weight rows.
                    let lr: Vec<usize> = local.iter().map(|&k| ranks[k]).collect();
                    let or: Vec<usize> = outer.iter().map(|&k| ranks[k]).collect();
                    let nl: usize = lr.iter().product();
                    let no: usize = or.iter().product();
                    let mut li = vec![0; local.len()];
                    let mut oi = vec![0; outer.len()];
                    let mut di = vec![0; group.modes.len()];
                    for o in 0..no {
                        multi_index(o, &or, &mut oi);
                        let w: f64 = outer.iter().zip(&oi).zip(oidx).map(|((&k, &i), &gi)| us[k][(gi, i)]).product();
                        if w == 0.0 {
                            continue;
                        }
                        for l in 0..nl {
                            multi_index(l, &lr, &mut li);
                            for (pos, &k) in group.modes.iter().enumerate() {
                                di[pos] = if let Some(lp) = local.iter().position(|&m| m == k) {
                                    li[lp]
                                } else {
                                    oi[outer.iter().position(|&m| m == k).unwrap()]
                                };
                            }
                            let dst = crate::tensor::linear_index(&di, &dranks) * g;
                            for gi in 0..g {
                                acc[dst + gi] += w * d[l * g + gi];
                            }
                        }
                    }
                    Ok(())
                },
                |mut a, b| {
                    a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
                    Ok(a)
                },
            )?
        };
        // Broadcast into the full core.
        let mut di = vec![0; group.modes.len()];
        for lin in 0..r_total {
            multi_index(lin, ranks, &mut idx);
            let mut w = 1.0;
            for k in 0..nm {
                if let Some(pos) = group.modes.iter().position(|&m| m == k) {
                    di[pos] = idx[k];
                } else {
                    w *= colsum[k][idx[k]];
                }
            }
            if w == 0.0 {
                continue;
            }
            let src = crate::tensor::linear_index(&di, &dranks) * g;
            for (gi, &e) in group.entries.iter().enumerate() {
                core[lin * e_all + e] = w * proj[src + gi];
            }
        }
    }
    Ok(core)
}
