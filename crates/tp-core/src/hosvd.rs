//! Step 2 of the TP model transformation: the HOSVD of the sampled system tensor along the
//! parameter modes (paper eq. 9), giving the HOSVD-based canonical form: per-mode singular
//! values, orthonormal discretised weighting matrices Uₙ and the core tensor of vertex systems.
//! The two system-matrix modes stay whole.
//!
//! [`hosvd`] never forms the full tensor. Entries are grouped by the parameters they depend on
//! (the [`DependencyMask`]); each group is sampled only on the sub-grid of its own parameters,
//! and a group that depends on many parameters is streamed slab by slab through a backward-stable
//! [`ThinFactor`](crate::factor) per mode. [`hosvd_full`] is the plain dense HOSVD of a sampled
//! tensor (TP Tool's `hosvd_lpv`), kept as the reference.

use crate::error::{CoreError, Result};
use crate::factor::ThinFactor;
use crate::grid::Grid;
use crate::linalg::{fix_signs, thin_svd};
use crate::magnitude::{Scaled, at_unit_scale, exponent, ldexp, max_abs, probe_exponent};
use crate::model::{DependencyMask, QlpvModel};
use crate::sampling::mask::{ProbeSettings, detect_dependencies};
use crate::sampling::{Samples, check_model_grid, eval_checked, sample_block};
use crate::tensor::{mode_product, multi_index, unfold};
use crate::tolerances::Tolerances;
use faer::Mat;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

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
    /// of the streaming path is about (threads + 1) × this.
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
/// (threads + 1) slabs of `slab_elements` doubles. The wing's 102⁴ grid with its mask samples
/// five 102² sub-grids.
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
/// streaming pass, plus the core pass unless it is fused into the last one.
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
            let fused = single && g.modes.len() == grid.dim() && passes >= 2;
            points * (passes + usize::from(!fused)) as f64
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

/// The finished modes: singular values, truncated U, dropped energy, and the fused core's
/// partial projection (the modes of the last pass, and its accumulator) when there is one.
type FinishedModes = (Vec<Vec<f64>>, Vec<Mat<f64>>, f64, Option<(Vec<usize>, Vec<f64>)>);

/// The state of the factorisation of all groups: one streaming thin factor per mode, the modes
/// finished early by the fused black-box path, and that path's partial core.
struct Factoring<'a, M: ?Sized> {
    model: &'a M,
    grid: &'a Grid,
    settings: &'a HosvdSettings,
    sizes: Vec<usize>,
    /// Every parameter at its first grid point (where a group's absent parameters sit).
    base: Vec<f64>,
    factors: Vec<ThinFactor>,
    /// Fused path: (σ, U) of the modes finalised before the last pass.
    early: Vec<Option<(Vec<f64>, Mat<f64>)>>,
    /// Fused path: the last pass's modes and its partial core (earlier modes projected).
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
    /// the modes of the earlier passes are finished before the last, which also accumulates the
    /// core's projection on them (no separate core pass).
    fn stream_group(&mut self, group: &Group, fuse: bool) -> Result<f64> {
        let chunks = chunks_of(&group.modes, &self.sizes, group.entries.len(), self.settings.slab_elements);
        let fuse = fuse && chunks.len() >= 2;
        let mut total_sq = 0.0;
        for (ci, local) in chunks.iter().enumerate() {
            let last_fused = fuse && ci + 1 == chunks.len();
            let outer: Vec<usize> = group.modes.iter().copied().filter(|k| !local.contains(k)).collect();
            if last_fused {
                self.finish_early(&outer)?;
            }
            let ssq = self.stream_pass(group, local, &outer, ci == 0, last_fused)?;
            if ci == 0 {
                total_sq = ssq;
            }
        }
        Ok(total_sq)
    }

    /// Finishes the factors of `modes` now (the fused path's earlier passes).
    fn finish_early(&mut self, modes: &[usize]) -> Result<()> {
        let s = self.settings;
        for &k in modes {
            let f = std::mem::replace(&mut self.factors[k], ThinFactor::new(self.sizes[k], s.tolerances.stream_drop));
            self.dropped_early += f.dropped_sq;
            let (sv_k, u_k) = f.finish()?;
            let r = select_rank(k, &sv_k, self.sizes[k], &s.ranks, &s.tolerances, s.reject_saturated_rank)?;
            self.early[k] = Some((sv_k, truncate(&u_k, r, self.sizes[k])));
        }
        Ok(())
    }

    /// One pass over a group's sub-grid with the modes `local` in each slab: their unfoldings go
    /// into per-thread factors (merged into the mode factors); the sum of squares is returned when
    /// `count_sq`; on the fused last pass the slabs are also projected on the earlier modes' U.
    fn stream_pass(&mut self, group: &Group, local: &[usize], outer: &[usize], count_sq: bool, last_fused: bool) -> Result<f64> {
        let (sizes, drop) = (&self.sizes, self.settings.tolerances.stream_drop);
        let g = group.entries.len();
        let early = &self.early;
        let orank: Vec<usize> = outer.iter().map(|&k| early[k].as_ref().map_or(0, |e| e.1.ncols())).collect();
        let wlen: usize =
            if last_fused { orank.iter().product::<usize>() * local.iter().map(|&k| sizes[k]).product::<usize>() * g } else { 0 };
        let mut shape: Vec<usize> = local.iter().map(|&k| sizes[k]).collect();
        shape.push(g);
        let scale = self.out_weight(group).sqrt();
        // Per thread: the factors, the sum of squares, the fused core's accumulator and the
        // unfoldings' buffers (reused slab after slab).
        type Acc = (Vec<ThinFactor>, f64, Vec<f64>, Vec<Vec<f64>>);
        let init = || -> Acc {
            let factors = local.iter().map(|&k| ThinFactor::new(sizes[k], drop)).collect::<Vec<_>>();
            (factors, 0.0f64, vec![0.0; wlen], vec![Vec::new(); local.len()])
        };
        let (accs, ssq, w, _) = for_each_slab(
            self.model,
            self.grid,
            &self.base,
            group,
            local,
            init,
            |(accs, ssq, w, unfolded): &mut Acc, oidx, data| {
                if last_fused {
                    project_on_early(w, data, outer, &orank, oidx, early);
                }
                if scale != 1.0 {
                    data.iter_mut().for_each(|x| *x *= scale);
                }
                // Every unfolding holds the slab's entries: one sum of squares for all.
                let slab_sq = crate::linalg::sum_squares_slice(data);
                if count_sq {
                    *ssq += slab_sq / (scale * scale);
                }
                // The later modes' unfoldings are copied row-major into this thread's buffers;
                // the leading mode's is the slab itself, pushed last in place. Each factor
                // overwrites its block with the residual.
                for (pos, acc) in accs.iter_mut().enumerate().skip(1) {
                    let f = &mut unfolded[pos];
                    crate::tensor::unfold_rows_into(data, &shape, pos, f);
                    acc.push_rows(f, slab_sq)?;
                }
                if let Some(acc) = accs.first_mut() {
                    acc.push_rows(data, slab_sq)?;
                }
                Ok(())
            },
            |(mut a, sa, mut wa, buf), (b, sb, wb, _)| {
                for (x, y) in a.iter_mut().zip(b) {
                    x.merge(y)?;
                }
                wa.iter_mut().zip(wb).for_each(|(x, y)| *x += y);
                Ok((a, sa + sb, wa, buf))
            },
        )?;
        for (&k, acc) in local.iter().zip(accs) {
            self.factors[k].merge(acc)?;
        }
        if last_fused {
            self.fused = Some((local.to_vec(), w));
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

/// Fused path: w[i_outer, :] += (∏ U_k[o_k, i_k]) · slab, for the slab at outer grid indices `oidx`.
fn project_on_early(w: &mut [f64], data: &[f64], outer: &[usize], orank: &[usize], oidx: &[usize], early: &[Option<(Vec<f64>, Mat<f64>)>]) {
    let no: usize = orank.iter().product();
    let mut oi = vec![0; outer.len()];
    for o in 0..no {
        multi_index(o, orank, &mut oi);
        let c: f64 = outer.iter().zip(&oi).zip(oidx).map(|((&k, &i), &gi)| early[k].as_ref().map_or(0.0, |e| e.1[(gi, i)])).product();
        if c != 0.0 {
            let dst = &mut w[o * data.len()..(o + 1) * data.len()];
            dst.iter_mut().zip(data).for_each(|(d, x)| *d += c * x);
        }
    }
}

/// The fused path's core: `w` has shape (ranks of the earlier modes…, sizes of the last-pass
/// modes `local`…, entries); project the last-pass modes.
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
