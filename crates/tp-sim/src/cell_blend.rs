//! The blend Σ_r w_r(p) M_r of vertex data under a TP model's interpolated weights, evaluated
//! cell by cell.
//!
//! The weights of a discretised TP model are interpolated linearly between grid points
//! ([`TpScheduler`]), so inside one grid cell each wₙ(pₙ) is affine in the cell coordinate
//! tₙ = (pₙ − xₙ,ᵢ)/(xₙ,ᵢ₊₁ − xₙ,ᵢ) ∈ [0, 1], and the blend is a multilinear polynomial in the
//! coordinates of the parameters that move:
//!
//! ```text
//! M(p) = Σ_r w_r(p) M_r = Σ_{S ⊆ moving} C_S ∏_{n ∈ S} tₙ
//! ```
//!
//! Its 2^k coefficients (k moving parameters) follow from the blends at the cell's 2^k corners by
//! finite differences along each axis. They are computed when p enters a new cell — rarely, since
//! a fixed step small enough for the loop moves p by a fraction of a cell — and between, a stage
//! costs 2^k − 1 multiply-adds per entry (Horner's scheme over
//! the coordinates) instead of an interpolation of every weight and a sum over all R vertices.
//! A parameter that has not changed for [`FIXED_AFTER`] calls in a row (a constant of the run,
//! like the wing's airspeed) is contracted into the coefficients instead of counted as moving.
//! Entries that do not vary inside the cell are one value. The result is Σ_r w_r(p) M_r up to
//! rounding.

use crate::control::{TpScheduler, WeightAxis};

/// Calls with an unchanged parameter after which it is held fixed in the coefficients.
pub(crate) const FIXED_AFTER: u32 = 8;

/// Entries whose coefficients of the moving coordinates are all below this share of the entry's
/// largest corner value are constant inside the cell (error: that share times 2^k).
const CELL_FLAT_TOL: f64 = 1e-14;

/// The role of one parameter in the current coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Role {
    /// Contracted at this value (bits).
    Fixed(u64),
    /// Moving inside grid cell i (between points i and i + 1).
    Cell(usize),
}

/// A moving parameter's grid cell [lo, hi], its axis's interval [first, last], and its value
/// at the previous call (bits) with how many calls in a row it has kept it (kept here while the
/// plan holds, beside the other per-call values; written back to the per-parameter counts when
/// the plan is rebuilt).
#[derive(Clone, Copy, Debug)]
struct CellAxis {
    param: usize,
    lo: f64,
    hi: f64,
    inverse_width: f64,
    first: f64,
    last: f64,
    previous: u64,
    run: u32,
}

/// Per-run state of a cell-wise blend of `width` values per vertex.
#[derive(Clone, Debug)]
pub(crate) struct CellBlend {
    width: usize,
    /// The previous call's parameters (bits) and how many calls in a row each has not changed.
    last: Vec<Option<u64>>,
    unchanged: Vec<u32>,
    roles: Vec<Role>,
    valid: bool,
    /// The moving parameters: bit j of a coefficient's index is parameter `moving[j]`.
    moving: Vec<usize>,
    /// The cell coordinates of the moving parameters at this call.
    coords: Vec<f64>,
    /// The moving parameters' cells, in the order of `moving`.
    cells: Vec<CellAxis>,
    /// (parameter, bits) of the fixed ones, and whether all of them are inside their axes.
    fixed: Vec<(usize, u64)>,
    fixed_inside: bool,
    /// Whether p was inside the grid's box at the last call.
    inside: bool,
    /// The coefficients of the varying entries, chunk-major: per chunk of [`LANES`] entries its
    /// 2^k rows of LANES values.
    coeffs: Vec<f64>,
    padded: usize,
    varying: Vec<usize>,
    /// Whether every entry is evaluated (then `varying` is 0..width and nothing is flat).
    dense: bool,
    /// (entry, value) of the entries constant inside the cell.
    flat: Vec<(usize, f64)>,
    /// The evaluated varying entries (`padded` values) before they are scattered.
    partial: Vec<f64>,
    /// One chunk's coefficients while Horner's scheme reduces them (more than 4 coordinates).
    scratch: Vec<f64>,
    /// The corner blends (2^k × width) while rebuilding, and the contraction levels.
    corners: Vec<f64>,
    levels: Vec<Vec<f64>>,
    /// The values (bits) of the leading fixed parameters whose contractions `levels[1..]` hold,
    /// and the data they were contracted from (address, length).
    prefix: Vec<u64>,
    prefix_data: Option<(usize, usize)>,
    point_weights: Vec<f64>,
    /// The blend at the last call (the constant entries written when the cell is entered);
    /// `width` values and, when dense, the padding.
    values: Vec<f64>,
}

impl CellBlend {
    /// For vertex data of `width` values per vertex on `sched`'s weights.
    pub(crate) fn new(sched: &TpScheduler, width: usize) -> Self {
        let n = sched.axes().len();
        CellBlend {
            width,
            last: vec![None; n],
            unchanged: vec![0; n],
            roles: vec![Role::Cell(0); n],
            valid: false,
            moving: Vec::with_capacity(n),
            coords: Vec::with_capacity(n),
            cells: Vec::with_capacity(n),
            fixed: Vec::with_capacity(n),
            fixed_inside: true,
            inside: true,
            coeffs: Vec::new(),
            padded: 0,
            varying: Vec::new(),
            dense: false,
            flat: Vec::new(),
            partial: Vec::new(),
            scratch: Vec::new(),
            corners: Vec::new(),
            levels: vec![Vec::new(); n + 1],
            prefix: Vec::with_capacity(n),
            prefix_data: None,
            point_weights: Vec::new(),
            values: vec![0.0; width],
        }
    }

    /// The blend of the last [`CellBlend::blend`].
    #[inline]
    pub(crate) fn values(&self) -> &[f64] {
        &self.values[..self.width]
    }

    /// Σ_r w_r(p) M_r of `data` (R rows of `width` values, the TP multi-index in C order), kept
    /// as [`CellBlend::values`]; returns whether p was inside the grid's box (else it is clamped).
    #[inline(always)]
    pub(crate) fn blend(&mut self, sched: &TpScheduler, p: &[f64], data: &[f64]) -> bool {
        // With a plan, locating p counts every parameter's unchanged calls; without one, count here.
        let holds = self.valid && self.locate(p, true);
        if !holds {
            if self.valid {
                for c in &self.cells {
                    (self.last[c.param], self.unchanged[c.param]) = (Some(c.previous), c.run);
                }
            } else {
                self.count_all(p);
            }
            self.rebuild(sched.axes(), p, data);
            self.locate(p, false);
        }
        self.evaluate();
        self.inside
    }

    /// Counts parameter k's run of unchanged calls with value `bits`; returns the run's length.
    fn count(&mut self, k: usize, bits: u64) -> u32 {
        if self.last[k] == Some(bits) {
            self.unchanged[k] = self.unchanged[k].saturating_add(1);
        } else {
            (self.unchanged[k], self.last[k]) = (0, Some(bits));
        }
        self.unchanged[k]
    }

    /// [`CellBlend::count`] for every parameter.
    fn count_all(&mut self, p: &[f64]) {
        for (k, &x) in p.iter().enumerate() {
            self.count(k, x.to_bits());
        }
    }

    /// The cell coordinates of p and whether the current coefficients hold there: the fixed
    /// parameters unchanged, the moving ones inside their cells and still moving. With `counting`
    /// every parameter's unchanged calls are counted with p.
    #[inline(always)]
    fn locate(&mut self, p: &[f64], counting: bool) -> bool {
        let mut valid = true;
        for &(k, bits) in &self.fixed {
            let now = p[k].to_bits();
            if now != bits {
                valid = false;
                // A fixed parameter's run only matters once it breaks (while it holds, its count
                // stays at FIXED_AFTER or more, all that is read of it).
                if counting {
                    (self.unchanged[k], self.last[k]) = (0, Some(now));
                }
            }
        }
        let mut inside = self.fixed_inside;
        for (c, t) in self.cells.iter_mut().zip(self.coords.iter_mut()) {
            let x = p[c.param];
            let xc = x.clamp(c.first, c.last);
            inside &= xc == x;
            valid &= c.lo <= xc && xc <= c.hi;
            *t = ((xc - c.lo) * c.inverse_width).clamp(0.0, 1.0);
            // A parameter that has stopped moving is re-planned as fixed.
            if counting {
                let bits = x.to_bits();
                if c.previous == bits {
                    c.run = c.run.saturating_add(1);
                    valid &= c.run < FIXED_AFTER;
                } else {
                    (c.previous, c.run) = (bits, 0);
                }
            }
        }
        self.inside = inside;
        valid
    }

    /// The value at the current coordinates by Horner's scheme over them, highest bit first:
    /// straight into [`CellBlend::values`] when every entry is evaluated (`dense`), else into
    /// `partial` and from there to the varying entries.
    #[inline(always)]
    fn evaluate(&mut self) {
        let (pw, k) = (self.padded, self.moving.len());
        let t = &self.coords[..k];
        let result = if self.dense { &mut self.values[..pw] } else { &mut self.partial[..pw] };
        match k {
            0 => result.copy_from_slice(&self.coeffs[..pw]),
            1 => horner_fixed::<1, 2>(&self.coeffs, t, result),
            2 => horner_fixed::<2, 4>(&self.coeffs, t, result),
            3 => horner_fixed::<3, 8>(&self.coeffs, t, result),
            4 => horner_fixed::<4, 16>(&self.coeffs, t, result),
            _ => horner_levels(&self.coeffs, t, &mut self.scratch, result),
        }
        if !self.dense {
            for (&c, v) in self.varying.iter().zip(&self.partial[..self.varying.len()]) {
                self.values[c] = *v;
            }
        }
    }

    /// New roles and coefficients for p: the blends at the cell's corners, contracted axis by
    /// axis, then differenced into monomial coefficients.
    #[cold]
    #[inline(never)]
    fn rebuild(&mut self, axes: &[WeightAxis], p: &[f64], data: &[f64]) {
        self.moving.clear();
        self.cells.clear();
        self.fixed.clear();
        self.fixed_inside = true;
        for (k, axis) in axes.iter().enumerate() {
            let xc = clamp(axis, p[k]);
            self.roles[k] = if self.unchanged[k] >= FIXED_AFTER {
                self.fixed.push((k, p[k].to_bits()));
                self.fixed_inside &= xc == p[k];
                Role::Fixed(p[k].to_bits())
            } else {
                let i = axis.cell(xc);
                self.moving.push(k);
                let (first, last) = (axis.points[0], axis.points[axis.points.len() - 1]);
                let (lo, hi, inverse_width) = (axis.points[i], axis.points[i + 1], axis.inverse_widths[i]);
                // The counts are p's: counted just before the rebuild.
                let (previous, run) = (p[k].to_bits(), self.unchanged[k]);
                self.cells.push(CellAxis { param: k, lo, hi, inverse_width, first, last, previous, run });
                Role::Cell(i)
            };
        }
        self.coords.clear();
        self.coords.resize(self.cells.len(), 0.0);
        let (w, k) = (self.width, self.moving.len());
        self.corners.clear();
        self.corners.resize((1 << k) * w, 0.0);
        // The contractions over the leading fixed parameters (the wing's airspeed) depend on
        // their values only: those of the last rebuild are kept while the values and the data are.
        let lead = self.roles.iter().take_while(|r| matches!(r, Role::Fixed(_))).count();
        let data_id = (data.as_ptr() as usize, data.len());
        let same_data = self.prefix_data == Some(data_id);
        let reuse = (0..lead.min(self.prefix.len())).take_while(|&j| same_data && self.prefix[j] == p[j].to_bits()).count();
        self.contract(axes, p, data, 0, 0, reuse);
        self.prefix.clear();
        self.prefix.extend(p[..lead].iter().map(|x| x.to_bits()));
        self.prefix_data = Some(data_id);
        // Finite differences along each moving axis: corner values → monomial coefficients.
        for j in 0..k {
            for c in (0..1usize << k).filter(|c| c & (1 << j) != 0) {
                let base = c ^ (1 << j);
                for e in 0..w {
                    self.corners[c * w + e] -= self.corners[base * w + e];
                }
            }
        }
        self.varying.clear();
        self.flat.clear();
        for e in 0..w {
            let scale = (0..1usize << k).map(|c| self.corners[c * w + e].abs()).fold(0.0, f64::max);
            if (1..1usize << k).all(|c| self.corners[c * w + e].abs() <= CELL_FLAT_TOL * scale) {
                self.flat.push((e, self.corners[e]));
            } else {
                self.varying.push(e);
            }
        }
        // Every entry is evaluated (a constant one's higher coefficients are zeros, so its value
        // is exact) unless that takes more than twice the chunks of the varying ones alone: the
        // scatter of the varying entries costs about as much as the chunks it saves.
        self.dense = w.div_ceil(LANES) <= 2 * self.varying.len().div_ceil(LANES);
        if self.dense {
            self.varying.clear();
            self.varying.extend(0..w);
            self.flat.clear();
        }
        for &(e, v) in &self.flat {
            self.values[e] = v;
        }
        self.padded = self.varying.len().div_ceil(LANES) * LANES;
        self.values.resize(self.padded.max(w), 0.0);
        // Chunk-major: for each chunk of LANES entries its 2^k coefficient rows one after the other.
        self.coeffs.clear();
        for chunk in 0..self.padded / LANES {
            for c in 0..1usize << k {
                let entries = &self.varying[(chunk * LANES).min(self.varying.len())..((chunk + 1) * LANES).min(self.varying.len())];
                self.coeffs.extend(entries.iter().map(|&e| self.corners[c * w + e]));
                self.coeffs.resize(self.coeffs.len() + LANES - entries.len(), 0.0);
            }
        }
        self.partial.clear();
        self.partial.resize(self.padded, 0.0);
        self.scratch.clear();
        self.scratch.resize((1usize << k) * LANES, 0.0);
        self.valid = true;
    }

    /// Contracts `levels[level]` (the data over axes level.. in C order; `data` itself at level
    /// 0) along axis `level`: with the weights at the fixed value, or with the grid weights at
    /// both ends of the cell (two branches, corner bit set for the upper one); at the last axis
    /// the corner's blend. The first `reuse` levels (fixed, one branch each) are kept from the
    /// last rebuild.
    fn contract(&mut self, axes: &[WeightAxis], p: &[f64], data: &[f64], level: usize, corner: usize, reuse: usize) {
        let w = self.width;
        if level == axes.len() {
            let src = if level == 0 { data } else { &self.levels[level] };
            self.corners[corner * w..(corner + 1) * w].copy_from_slice(&src[..w]);
            return;
        }
        if level < reuse {
            return self.contract(axes, p, data, level + 1, corner, reuse);
        }
        let axis = &axes[level];
        let r = axis.rank;
        let branches: &[usize] = match self.roles[level] {
            Role::Fixed(_) => &[0],
            Role::Cell(_) => &[0, 1],
        };
        for &b in branches {
            self.point_weights.clear();
            match self.roles[level] {
                Role::Fixed(_) => {
                    let x = clamp(axis, p[level]);
                    let i = axis.cell(x);
                    let t = ((x - axis.points[i]) * axis.inverse_widths[i]).clamp(0.0, 1.0);
                    let (w0, w1) = axis.weights[i * r..(i + 2) * r].split_at(r);
                    self.point_weights.extend(w0.iter().zip(w1).map(|(a, b)| (1.0 - t) * a + t * b));
                }
                Role::Cell(i) => self.point_weights.extend_from_slice(&axis.weights[(i + b) * r..(i + b + 1) * r]),
            }
            let (done, rest) = self.levels.split_at_mut(level + 1);
            let (src, dst) = (if level == 0 { data } else { &done[level] }, &mut rest[0]);
            let block = src.len() / r;
            dst.clear();
            dst.resize(block, 0.0);
            for (wi, chunk) in self.point_weights.iter().zip(src.chunks_exact(block)) {
                if *wi != 0.0 {
                    dst.iter_mut().zip(chunk).for_each(|(d, s)| *d += wi * s);
                }
            }
            let bit = self.moving.iter().position(|&m| m == level).map_or(0, |j| b << j);
            self.contract(axes, p, data, level + 1, corner | bit, reuse);
        }
    }
}

/// Entries evaluated together (the accumulators of one chunk stay in registers).
const LANES: usize = 4;

/// Horner's scheme for K moving coordinates (C = 2^K coefficients per entry) over chunk-major
/// coefficients (per chunk of [`LANES`] entries, C rows of LANES), every partial sum of a chunk
/// in registers.
#[inline(always)]
fn horner_fixed<const K: usize, const C: usize>(coeffs: &[f64], t: &[f64], out: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU has the features the function is compiled for (checked just above).
        return unsafe { horner_fixed_fma::<K, C>(coeffs, t, out) };
    }
    horner_body::<K, C, false>(coeffs, t, out);
}

/// [`horner_fixed`] compiled with fused multiply-adds (one rounding per step instead of two).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn horner_fixed_fma<const K: usize, const C: usize>(coeffs: &[f64], t: &[f64], out: &mut [f64]) {
    horner_body::<K, C, true>(coeffs, t, out);
}

#[inline(always)]
fn horner_body<const K: usize, const C: usize, const FMA: bool>(coeffs: &[f64], t: &[f64], out: &mut [f64]) {
    let t: [f64; K] = std::array::from_fn(|j| t[j]);
    let (rows, _) = coeffs.as_chunks::<LANES>();
    let (outs, _) = out.as_chunks_mut::<LANES>();
    for (chunk, o) in rows.chunks_exact(C).zip(outs) {
        let mut v: [[f64; LANES]; C] = std::array::from_fn(|c| chunk[c]);
        for j in (0..K).rev() {
            let half = 1 << j;
            for c in 0..half {
                for l in 0..LANES {
                    v[c][l] = if FMA { t[j].mul_add(v[c + half][l], v[c][l]) } else { v[c][l] + t[j] * v[c + half][l] };
                }
            }
        }
        *o = v[0];
    }
}

/// Horner's scheme for any number of coordinates over chunk-major coefficients, chunk by chunk
/// through `scratch` (2^k rows of [`LANES`]).
fn horner_levels(coeffs: &[f64], t: &[f64], scratch: &mut [f64], out: &mut [f64]) {
    let k = t.len();
    let c = 1usize << k;
    for (chunk, o) in coeffs.chunks_exact(c * LANES).zip(out.chunks_exact_mut(LANES)) {
        scratch[..c * LANES].copy_from_slice(chunk);
        for j in (0..k).rev() {
            let half = 1 << j;
            let (lo, hi) = scratch[..2 * half * LANES].split_at_mut(half * LANES);
            lo.iter_mut().zip(hi.iter()).for_each(|(s, b)| *s += t[j] * b);
        }
        o.copy_from_slice(&scratch[..LANES]);
    }
}

/// x clamped to the axis's interval.
fn clamp(axis: &WeightAxis, x: f64) -> f64 {
    x.clamp(axis.points[0], axis.points[axis.points.len() - 1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::VertexWeights;
    use tp_core::rng::SplitMix64;
    use tp_core::{Domain, FnModel, Grid, TransformSettings, tp_transform};

    /// A TP model of `np` parameters on a coarse grid (ranks 2–3 per mode) and random vertex data
    /// of `width` values per vertex, the first `flat` of them zero at every vertex (constant in p
    /// whatever the weights: these weights need not sum to one).
    fn fixture(np: usize, width: usize, flat: usize) -> (tp_core::TpModel, Vec<f64>) {
        let f = FnModel::new(np, 1, 2, |p, s| {
            s[0] = 1.0 + p.iter().map(|x| x.sin()).sum::<f64>();
            s[1] = p.iter().enumerate().map(|(k, x)| (k as f64 + 1.0) * x * x).product::<f64>() + p[0];
        });
        let bounds: Vec<(f64, f64)> = (0..np).map(|k| (-1.0 - 0.1 * k as f64, 1.0 + 0.2 * k as f64)).collect();
        let grid = Grid::equidistant(&Domain::new(&bounds).unwrap(), &vec![9; np]).unwrap();
        let (tp, _) = tp_transform(&f, &grid, &TransformSettings::default()).unwrap();
        let mut rng = SplitMix64::new(7);
        let mut data: Vec<f64> = (0..tp.vertex_count() * width).map(|_| rng.range(-2.0, 2.0)).collect();
        for e in 0..flat {
            data.iter_mut().skip(e).step_by(width).for_each(|d| *d = 0.0);
        }
        (tp, data)
    }

    /// Σ_r w_r(p) M_r with the full weight vector.
    fn direct(sched: &mut TpScheduler, p: &[f64], data: &[f64], width: usize) -> (Vec<f64>, bool) {
        let mut w = vec![0.0; sched.vertex_count()];
        let inside = sched.vertex_weights(p, &mut w);
        let mut out = vec![0.0; width];
        for (wr, row) in w.iter().zip(data.chunks_exact(width)) {
            out.iter_mut().zip(row).for_each(|(o, d)| *o += wr * d);
        }
        (out, inside)
    }

    /// A path through Ω with some parameters held constant and others moving (crossing cells,
    /// touching grid points, leaving the box), compared call by call with the direct blend.
    fn check_path(np: usize, constant: &[usize]) {
        check_path_of(np, constant, 7, 0, false);
    }

    /// [`check_path`] for `width` values per vertex, `flat` of them constant, and with `jump`
    /// the constant parameters moved to another constant value halfway; returns whether the
    /// blend evaluated every entry (dense) at the end.
    fn check_path_of(np: usize, constant: &[usize], width: usize, flat: usize, jump: bool) -> bool {
        let (tp, data) = fixture(np, width, flat);
        let mut sched = TpScheduler::new(&tp);
        let mut reference = TpScheduler::new(&tp);
        let mut blend = CellBlend::new(&sched, width);
        let mut rng = SplitMix64::new(11);
        let start: Vec<f64> = (0..np).map(|_| rng.range(-0.8, 0.8)).collect();
        let speed: Vec<f64> = (0..np).map(|k| if constant.contains(&k) { 0.0 } else { rng.range(-0.05, 0.05) }).collect();
        let mut worst = 0.0f64;
        for step in 0..400 {
            let mut p: Vec<f64> = (0..np).map(|k| start[k] + speed[k] * step as f64 * (1.0 + 0.3 * (0.1 * step as f64).sin())).collect();
            if jump && step >= 200 {
                constant.iter().for_each(|&k| p[k] += 0.37);
            }
            if step == 50 {
                p[np - 1] = tp.grid().axis(np - 1).points()[3]; // on a grid point
            }
            let inside = blend.blend(&sched, &p, &data);
            let (expect, expect_inside) = direct(&mut reference, &p, &data, width);
            assert_eq!(inside, expect_inside, "inside at step {step}, p = {p:?}");
            let scale = expect.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for (a, b) in blend.values().iter().zip(&expect) {
                worst = worst.max((a - b).abs() / scale);
            }
            // The scheduler passed in is only read.
            let _ = sched.vertex_weights(&p, &mut vec![0.0; sched.vertex_count()]);
        }
        assert!(worst <= 1e-13, "{np} parameters, constant {constant:?}: deviation {worst:.2e}");
        // The path left the box (the speeds carry it out) and held the constants fixed.
        if !constant.is_empty() {
            assert!(blend.fixed.iter().any(|(k, _)| constant.contains(k)), "{:?}", blend.fixed);
        }
        blend.dense
    }

    #[test]
    fn the_cell_blend_equals_the_direct_blend_along_paths() {
        check_path(1, &[]);
        check_path(2, &[0]);
        check_path(3, &[]);
        check_path(4, &[0]);
        check_path(4, &[1, 3]);
        // Five moving parameters: Horner level by level.
        check_path(5, &[]);
    }

    #[test]
    fn few_varying_entries_are_evaluated_alone_and_many_with_the_constant_ones() {
        // 3 of 20 entries vary: 1 chunk of them against 5 of all → the varying ones, scattered.
        assert!(!check_path_of(3, &[], 20, 17, false));
        assert!(!check_path_of(4, &[1], 20, 17, false));
        // 12 of 20 vary: 3 chunks against 5 → every entry (the constant ones exactly).
        assert!(check_path_of(3, &[], 20, 8, false));
        assert!(check_path_of(5, &[], 20, 8, false));
    }

    #[test]
    fn a_leading_constant_that_jumps_to_another_constant_is_contracted_anew() {
        // The contraction over a leading fixed parameter is kept across cells while its value
        // holds; after the jump it must be redone at the new value (once the parameter is fixed
        // again).
        check_path_of(2, &[0], 7, 0, true);
        check_path_of(4, &[0, 1], 7, 0, true);
        check_path_of(4, &[0, 2], 7, 0, true);
    }

    #[test]
    fn horner_with_and_without_fused_multiply_adds_agree() {
        let mut rng = SplitMix64::new(3);
        let pw = 8;
        let coeffs: Vec<f64> = (0..8 * pw).map(|_| rng.range(-1.0, 1.0)).collect();
        let t = [0.3, 0.7, 0.1];
        let (mut plain, mut fused, mut levels, mut scratch) = (vec![0.0; pw], vec![0.0; pw], vec![0.0; pw], vec![0.0; 8 * LANES]);
        horner_body::<3, 8, false>(&coeffs, &t, &mut plain);
        horner_fixed::<3, 8>(&coeffs, &t, &mut fused);
        horner_levels(&coeffs, &t, &mut scratch, &mut levels);
        // The multilinear polynomial written out (chunk-major: entry e's coefficient c at
        // (e / LANES · 8 + c) · LANES + e % LANES).
        for e in 0..pw {
            let mut expect = 0.0;
            for c in 0..8 {
                let m: f64 = (0..3).map(|j| if c & (1 << j) != 0 { t[j] } else { 1.0 }).product();
                expect += coeffs[(e / LANES * 8 + c) * LANES + e % LANES] * m;
            }
            for got in [plain[e], fused[e], levels[e]] {
                assert!((got - expect).abs() <= 1e-15 * 8.0, "{got} vs {expect}");
            }
        }
    }
}
