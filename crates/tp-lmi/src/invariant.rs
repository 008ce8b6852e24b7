//! Where the guarantee holds: the largest invariant ellipsoid of an observer-based TP design that
//! stays inside Ω (Boyd, El Ghaoui, Feron & Balakrishnan, *Linear Matrix Inequalities in System
//! and Control Theory*, SIAM 1994, §5.2; Tanaka & Wang, *Fuzzy Control Systems Design and
//! Analysis*, Wiley 2001, ch. 3 and 11).
//!
//! The paper's guarantee is quasi-global: the TP model equals the plant only while p stays in Ω,
//! and p is partly the state. For the loop of eqs. 25–26 scheduled on the true state, with the
//! plant equal to its TP model, the state z = (x, e), e = x − x̂, obeys
//!
//! ```text
//! ż = Σ_r Σ_s w_r(p) w_s(p) M_rs z,   M_rs = [A_r − B_r F_s   B_r F_s    ]
//!                                            [0               A_r − K_s C_r]
//! ```
//! V(z) = zᵀX⁻¹z decreases (at the rate 2α) on every such convex blend when, with
//! G_rs = M_rs X + X M_rsᵀ + 2α X,
//!
//! ```text
//! G_rr ⪯ 0 for all r,     G_rs + G_sr ⪯ 0 for all r < s          (the pair conditions)
//! ```
//! (or Tuan et al.'s relaxed pairs, [`InvariantSettings::relaxation`], as in [`crate::relaxation`])
//! and E = {z : zᵀX⁻¹z ≤ 1} lies inside Ω's state faces |c_kᵀx| ≤ b_k when c̃_kᵀ X c̃_k ≤ b_k²
//! (c̃_k = (c_k, 0)). A trajectory from z(0) ∈ E then never leaves E ⊂ Ω, so the TP model stays
//! exact along it and z → 0. E is enlarged along given directions v_j by maximising t subject to
//! X ⪰ t R, R = (1/J) Σ_j v_j v_jᵀ + η diag(r²) (Boyd et al. §5.2.2: the largest scaled copy of a
//! reference ellipsoid; the small axis-aligned part η keeps X well conditioned, so the decrease
//! blocks keep their margin). The reported scale is then computed from X itself: the largest β
//! with β v_j ∈ E for every j, β = min_j (v_jᵀX⁻¹v_j)^(−1/2).
//!
//! Strictness as in [`crate::theorems`]: the decrease blocks are solved at α + δ with
//! δ = [`crate::theorems::default_rate_margin`], so that at α each has the slack 2δX ≻ 0. The
//! LMIs are solved in coordinates z = D z̃ with D a power-of-two diagonal balancing Σ|M_rs|
//! (an exact similarity: the certificate is the same set).
//!
//! What it does not cover: scheduling on the estimate (p(x̂) ≠ p(x)), the TP model's
//! approximation error, saturation and signals. A simulated run of the nonlinear plant is the
//! observed counterpart (see `tpkit::studies::region`).

use crate::error::{LmiError, Result};
use crate::expr::Expr;
use crate::problem::LmiProblem;
use crate::scaling::StateScaling;
use crate::solve::{LmiSettings, LmiSolution, LmiStatus, solve};
use crate::system::PolytopicSystem;
use crate::theorems::default_rate_margin;
use faer::{Mat, MatRef};
use tp_core::Gains;

/// A face pair of Ω in the state space: |cᵀx| ≤ bound (a scheduling parameter that is a state,
/// or a combination of states, bounded on both sides by the same margin from 0).
#[derive(Clone, Debug, PartialEq)]
pub struct StateFace {
    /// c (n entries).
    pub c: Vec<f64>,
    /// b > 0.
    pub bound: f64,
}

impl StateFace {
    /// The faces of a box: for each (state index, (lo, hi)) with lo < 0 < hi, |x_i| ≤ min(−lo, hi)
    /// (an ellipsoid centred at 0 inside [lo, hi] is inside the symmetric part).
    ///
    /// # Errors
    /// [`LmiError::InvalidSetting`] when an interval does not contain 0 in its interior (no
    /// ellipsoid around the origin fits), [`LmiError::Shape`] for a state index ≥ n.
    pub fn from_box(n: usize, intervals: &[(usize, (f64, f64))]) -> Result<Vec<StateFace>> {
        intervals
            .iter()
            .map(|&(i, (lo, hi))| {
                if i >= n {
                    return Err(LmiError::shape("state index of a face", format!("< {n}"), i.to_string()));
                }
                if !(lo < 0.0 && hi > 0.0) {
                    return Err(LmiError::InvalidSetting {
                        name: "faces",
                        reason: format!("the interval [{lo}, {hi}] of state {i} does not contain 0 in its interior"),
                    });
                }
                let mut c = vec![0.0; n];
                c[i] = 1.0;
                Ok(StateFace { c, bound: (-lo).min(hi) })
            })
            .collect()
    }
}

/// Settings of [`invariant_ellipsoid`].
#[derive(Clone, Debug, PartialEq)]
pub struct InvariantSettings {
    /// The decay rate α V must have on E (0 = invariance and convergence only). Default 0.
    pub decay_rate: f64,
    /// |u_j| ≤ b_j on E, one bound per input (`None`: no input bound). Default none.
    pub input_bound: Option<Vec<f64>>,
    /// How the vertex-pair conditions are written: plain or Tuan's ([`crate::relaxation`]).
    /// Default plain.
    pub relaxation: crate::relaxation::Relaxation,
    /// Solver settings.
    pub lmi: LmiSettings,
}

impl Default for InvariantSettings {
    fn default() -> Self {
        InvariantSettings {
            decay_rate: 0.0,
            input_bound: None,
            relaxation: crate::relaxation::Relaxation::Plain,
            lmi: LmiSettings::default(),
        }
    }
}

/// The certificate: E = {z : zᵀX⁻¹z ≤ 1} over z = (x, x − x̂).
#[derive(Clone, Debug)]
#[must_use = "the LMIs may be infeasible: check `status`"]
pub struct InvariantEllipsoid {
    /// Solved (and verified) or not; `Unbounded` when no face limits E (the guarantee is then
    /// global along the directions).
    pub status: LmiStatus,
    /// X (2n × 2n), meaningful when `status.is_feasible()`.
    pub x: Mat<f64>,
    /// β: β·v_j ∈ E for every direction v_j given.
    pub scale: f64,
    /// The largest t with X ⪰ t R (R the reference shape of the module documentation), after
    /// any shrinking onto the faces.
    pub reference_scale: f64,
    /// The solve.
    pub solution: LmiSolution,
    /// Cholesky factor L of X̃ = D⁻¹XD⁻¹ (X̃ = L Lᵀ, the solved coordinates), when positive
    /// definite.
    chol: Option<Mat<f64>>,
    /// The diagonal of D (z = D z̃).
    d: Vec<f64>,
}

impl InvariantEllipsoid {
    /// zᵀX⁻¹z for z = (x, x − x̂) (z = x for a state-feedback ellipsoid, where x̂ is ignored):
    /// ≤ 1 means z(0) is certified; `None` when there is no certificate.
    pub fn level(&self, x: &[f64], x_hat: &[f64]) -> Option<f64> {
        if x_hat.len() != x.len() {
            return None;
        }
        if self.d.len() == x.len() {
            // A state-feedback ellipsoid: z = x.
            return self.level_z(x);
        }
        let z: Vec<f64> = x.iter().copied().chain(x.iter().zip(x_hat).map(|(a, b)| a - b)).collect();
        self.level_z(&z)
    }
    /// zᵀX⁻¹z for z = (x, x − x̂) given as one vector of 2n entries.
    pub fn level_z(&self, z: &[f64]) -> Option<f64> {
        let l = self.chol.as_ref()?;
        if z.len() != l.nrows() {
            return None;
        }
        // Forward substitution L y = D⁻¹z; level = |y|².
        let zs: Vec<f64> = z.iter().zip(&self.d).map(|(z, d)| z / d).collect();
        let mut y = vec![0.0; zs.len()];
        for i in 0..zs.len() {
            let s: f64 = (0..i).map(|j| l[(i, j)] * y[j]).sum();
            y[i] = (zs[i] - s) / l[(i, i)];
        }
        Some(y.iter().map(|v| v * v).sum())
    }
}

/// M_rs of the loop in (x, e) coordinates.
pub(crate) fn loop_matrix(sys: &PolytopicSystem, gains: &Gains, r: usize, s: usize) -> Mat<f64> {
    let n = sys.nstates();
    let (a, b, c) = (sys.a(r), sys.b(r), sys.c(r));
    let bf = b * &gains.controller()[s];
    let kc = &gains.observer()[s] * c;
    Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => a[(i, j)] - bf[(i, j)],
        (true, false) => bf[(i, j - n)],
        (false, true) => 0.0,
        (false, false) => a[(i - n, j - n)] - kc[(i - n, j - n)],
    })
}

/// Checks sizes and settings; `blocks` is 2 for z = (x, e), 1 for z = x.
fn check(
    sys: &PolytopicSystem,
    controller: &[Mat<f64>],
    gains: Option<&Gains>,
    faces: &[StateFace],
    directions: &[Vec<f64>],
    blocks: usize,
    s: &InvariantSettings,
) -> Result<()> {
    let (n, m, q) = (sys.nstates(), sys.ninputs(), sys.noutputs());
    if let Some(g) = gains
        && g.sizes() != (n, m, q)
    {
        let (gn, gm, gq) = g.sizes();
        return Err(LmiError::shape("gains (n, m, q) of the vertex systems", format!("({n}, {m}, {q})"), format!("({gn}, {gm}, {gq})")));
    }
    if controller.len() != sys.len() || controller.iter().any(|f| (f.nrows(), f.ncols()) != (m, n)) {
        return Err(LmiError::shape(
            "controller gains (one m × n per vertex)",
            format!("{} of {m} × {n}", sys.len()),
            format!("{}", controller.len()),
        ));
    }
    for (k, f) in faces.iter().enumerate() {
        if f.c.len() != n {
            return Err(LmiError::shape(format!("face {k}'s c"), n.to_string(), f.c.len().to_string()));
        }
        if !(f.bound.is_finite() && f.bound > 0.0) || f.c.iter().any(|v| !v.is_finite()) {
            return Err(LmiError::InvalidSetting {
                name: "faces", reason: format!("face {k}: |cᵀx| ≤ {} with c = {:?}", f.bound, f.c)
            });
        }
    }
    if directions.is_empty() {
        return Err(LmiError::InvalidSetting { name: "directions", reason: "give at least one direction to enlarge E along".into() });
    }
    for (j, v) in directions.iter().enumerate() {
        if v.len() != blocks * n {
            return Err(LmiError::shape(format!("direction {j}"), (blocks * n).to_string(), v.len().to_string()));
        }
        if v.iter().any(|x| !x.is_finite()) || v.iter().all(|x| *x == 0.0) {
            return Err(LmiError::InvalidSetting { name: "directions", reason: format!("direction {j} = {v:?} is zero or not finite") });
        }
    }
    if !(s.decay_rate.is_finite() && s.decay_rate >= 0.0) {
        return Err(LmiError::InvalidSetting { name: "decay_rate", reason: format!("{} is not a rate ≥ 0", s.decay_rate) });
    }
    if let Some(b) = &s.input_bound
        && (b.len() != m || b.iter().any(|v| !(v.is_finite() && *v > 0.0)))
    {
        return Err(LmiError::InvalidSetting { name: "input_bound", reason: format!("{b:?}: one positive bound per input ({m})") });
    }
    Ok(())
}

/// The largest invariant ellipsoid of the observer-based loop inside Ω's state faces, enlarged
/// along `directions` (vectors z = (x, x − x̂) of 2n entries; with x̂(0) = 0 an initial state x0
/// is the direction (x0, x0)). See the module documentation for the LMIs. With
/// `settings.input_bound`, also |u_j| ≤ b_j on E (u = −F_s x̂ = −F_s (x − e) at every vertex s:
/// (F_s,j, −F_s,j)ᵀ X (F_s,j, −F_s,j) ≤ b_j²).
///
/// # Errors
/// [`LmiError`] for sizes that disagree or invalid faces, directions or settings. Infeasibility
/// is a status.
pub fn invariant_ellipsoid(
    sys: &PolytopicSystem,
    gains: &Gains,
    faces: &[StateFace],
    directions: &[Vec<f64>],
    settings: &InvariantSettings,
) -> Result<InvariantEllipsoid> {
    check(sys, gains.controller(), Some(gains), faces, directions, 2, settings)?;
    let (n, verts) = (sys.nstates(), sys.len());
    let m: Vec<Vec<Mat<f64>>> = (0..verts).map(|r| (0..verts).map(|s| loop_matrix(sys, gains, r, s)).collect()).collect();
    let mut bounded: Vec<(Vec<f64>, f64)> =
        faces.iter().map(|f| (f.c.iter().copied().chain(std::iter::repeat_n(0.0, n)).collect(), f.bound)).collect();
    if let Some(b) = &settings.input_bound {
        for f in gains.controller() {
            for (j, bj) in b.iter().enumerate() {
                bounded.push(((0..n).map(|i| f[(j, i)]).chain((0..n).map(|i| -f[(j, i)])).collect(), *bj));
            }
        }
    }
    ellipsoid(&m, n, &bounded, directions, settings)
}

/// The largest invariant ellipsoid {xᵀX⁻¹x ≤ 1} of the state-feedback loop u = −F(p) x
/// (closed loops A_r − B_r F_s over vertices and pairs) inside Ω's state faces, enlarged along
/// `directions` (n entries each); with `settings.input_bound`, |u_j| ≤ b_j on it.
///
/// # Errors
/// As [`invariant_ellipsoid`].
pub fn state_feedback_ellipsoid(
    sys: &PolytopicSystem,
    gains: &[Mat<f64>],
    faces: &[StateFace],
    directions: &[Vec<f64>],
    settings: &InvariantSettings,
) -> Result<InvariantEllipsoid> {
    check(sys, gains, None, faces, directions, 1, settings)?;
    let verts = sys.len();
    let m: Vec<Vec<Mat<f64>>> = (0..verts).map(|r| (0..verts).map(|s| sys.a(r) - sys.b(r) * &gains[s]).collect()).collect();
    let mut bounded: Vec<(Vec<f64>, f64)> = faces.iter().map(|f| (f.c.clone(), f.bound)).collect();
    if let Some(b) = &settings.input_bound {
        for f in gains {
            for (j, bj) in b.iter().enumerate() {
                bounded.push(((0..sys.nstates()).map(|i| f[(j, i)]).collect(), *bj));
            }
        }
    }
    ellipsoid(&m, sys.nstates(), &bounded, directions, settings)
}

/// The LMIs of the module documentation for loop matrices `m` (k × k, k = n or 2n), bounded
/// functionals |cᵀz| ≤ b (faces, input bounds) and the directions.
fn ellipsoid(
    m: &[Vec<Mat<f64>>],
    n: usize,
    bounded: &[(Vec<f64>, f64)],
    directions: &[Vec<f64>],
    settings: &InvariantSettings,
) -> Result<InvariantEllipsoid> {
    let k = m[0][0].nrows();
    let rate = settings.decay_rate + default_rate_margin(settings.decay_rate);
    let verts = m.len();
    // z = D z̃ with D balancing the loop matrices (the wing's gains span five decades).
    let d = balancing(m.iter().flatten())?;
    let scaled = |a: &Mat<f64>| Mat::from_fn(k, k, |i, j| a[(i, j)] * d[j] / d[i]);
    let mut p = LmiProblem::new();
    let xv = p.sym_var(k);
    let tau = p.scalar_var();
    let x = Expr::sym(xv);
    p.psd(x.clone(), 0.0, "X ⪰ 0")?;
    // Each block of the double sum Σ w_r w_s (He(M_rs X) + 2αX): Σ c·M_rs and its rate
    // coefficient 2·Σ c (2 for a vertex, 4 for a plain pair, 4 + 4/(R−1) for Tuan's).
    let pc = crate::relaxation::PairConditions { pairs: true, relaxation: settings.relaxation };
    pc.refuse_slack("invariant ellipsoid")?;
    let mut decrease = Vec::with_capacity(verts * (verts + 1) / 2);
    for (label, terms) in pc.double_sum_terms(verts) {
        let sum = terms.iter().fold(Mat::zeros(k, k), |acc, &(r, s, c)| acc + faer::Scale(c) * &m[r][s]);
        let sum = scaled(&sum);
        let c = 2.0 * terms.iter().map(|t| t.2).sum::<f64>();
        p.nsd(x.lmul(sum.as_ref()).plus_t().add(&x.scale(c * rate)), 0.0, format!("decrease, {label}"))?;
        decrease.push((sum, c));
    }
    // cᵀz = (D c)ᵀ z̃.
    let scaled_bounded: Vec<(Vec<f64>, f64)> = bounded.iter().map(|(c, b)| (c.iter().zip(&d).map(|(c, d)| c * d).collect(), *b)).collect();
    for (j, (c, b)) in scaled_bounded.iter().enumerate() {
        let cm = Mat::from_fn(k, 1, |i, _| c[i]);
        let inside = Expr::identity(1, b * b).sub(&x.lmul(cm.transpose()).rmul(cm.as_ref()));
        p.psd(inside, 0.0, format!("bounded functional {j}"))?;
    }
    // E ⊇ √t·E_R for the reference ellipsoid E_R = {zᵀR⁻¹z ≤ 1}: X ⪰ t R, maximising t.
    let r = reference_shape(directions, bounded, n, k);
    let rs = Mat::from_fn(k, k, |i, j| r[(i, j)] / (d[i] * d[j]));
    p.psd(x.sub(&Expr::scalar_identity(tau, k).lmul(rs.as_ref())), 0.0, "contains the reference ellipsoid")?;
    p.maximize_scalar(tau);
    let solution = solve(&p, &settings.lmi)?;
    let returned_point = matches!(solution.status, LmiStatus::Solved | LmiStatus::SolvedInaccurate | LmiStatus::VerificationFailed);
    let mut xs = xv.value(&solution.x);
    let shrink = if returned_point { certify(&mut xs, &decrease, &scaled_bounded, settings.decay_rate) } else { None };
    let chol = if shrink.is_some() { cholesky(xs.as_ref()) } else { None };
    let status = match (solution.status, chol.is_some()) {
        (LmiStatus::Solved, true) => LmiStatus::Solved,
        (_, true) => LmiStatus::SolvedInaccurate,
        (_, false) if returned_point => LmiStatus::VerificationFailed,
        (st, false) => st,
    };
    let mut e = InvariantEllipsoid {
        status,
        x: Mat::from_fn(k, k, |i, j| d[i] * xs[(i, j)] * d[j]),
        scale: 0.0,
        reference_scale: 0.0,
        solution,
        chol,
        d,
    };
    if let Some(theta) = shrink.filter(|_| e.chol.is_some()) {
        e.reference_scale = theta * tau.value(&e.solution.x);
        // β from X itself: the smallest 1/√(vᵀX⁻¹v) over the directions.
        e.scale = directions.iter().map(|v| e.level_z(v).map_or(0.0, |l| 1.0 / l.sqrt())).fold(f64::INFINITY, f64::min);
    }
    Ok(e)
}

/// Checks the solved X̃ as a certificate on its own, at the claimed rate α (not the margin's):
/// every decrease block negative definite, X̃ positive definite; then shrinks X̃ (which keeps
/// the homogeneous decrease blocks) until every bounded functional (scaled coordinates) holds
/// exactly. The shrink factor θ ≤ 1 when it certifies, else `None`.
fn certify(xs: &mut Mat<f64>, decrease: &[(Mat<f64>, f64)], bounded: &[(Vec<f64>, f64)], rate: f64) -> Option<f64> {
    cholesky(xs.as_ref())?;
    for (sum, k) in decrease {
        let g = sum * &*xs + &*xs * sum.transpose() + &*xs * faer::Scale(k * rate);
        let ev = g.self_adjoint_eigenvalues(faer::Side::Lower).ok()?;
        if ev.iter().any(|v| !(*v < 0.0)) {
            return None;
        }
    }
    let k = xs.nrows();
    let mut shrink = 1.0f64;
    for (c, b) in bounded {
        let q: f64 = (0..k).map(|i| (0..k).map(|j| c[i] * xs[(i, j)] * c[j]).sum::<f64>()).sum();
        if q > 0.0 {
            shrink = shrink.min(b * b / q);
        }
    }
    if shrink < 1.0 {
        *xs = &*xs * faer::Scale(shrink);
    }
    Some(shrink)
}

/// Weight of the axis-aligned part of the reference shape against the directions' part.
const REFERENCE_AXES: f64 = 1e-2;

/// R = (1/J) Σ_j v_j v_jᵀ + η diag(r_i²): mostly the directions, plus an axis-aligned part that
/// keeps X well inside the positive definite cone (r_i for state i: the directions' largest
/// |v| over its coordinates — x_i and, in the observer loop, e_i — else the bound of a
/// functional on x_i, else the largest r).
fn reference_shape(directions: &[Vec<f64>], bounded: &[(Vec<f64>, f64)], n: usize, k: usize) -> Mat<f64> {
    let mut r: Vec<f64> =
        (0..n).map(|i| directions.iter().flat_map(|v| (i..k).step_by(n).map(move |c| v[c].abs())).fold(0.0, f64::max)).collect();
    for (i, ri) in r.iter_mut().enumerate() {
        if *ri == 0.0 {
            *ri = bounded.iter().filter(|(c, _)| c[i] != 0.0).map(|(c, b)| b / c[i].abs()).fold(0.0, f64::max);
        }
    }
    let largest = r.iter().copied().fold(0.0, f64::max).max(1.0);
    let r: Vec<f64> = r.into_iter().map(|v| if v > 0.0 { v } else { largest }).collect();
    let j = directions.len() as f64;
    Mat::from_fn(k, k, |a, b| {
        let dirs = directions.iter().map(|v| v[a] * v[b]).sum::<f64>() / j;
        dirs + if a == b { REFERENCE_AXES * r[a % n] * r[a % n] } else { 0.0 }
    })
}

/// The diagonal D that balances Σ|M_rs| (Osborne's iteration in powers of two, as the theorems'
/// [`StateScaling::equilibrate`]).
pub(crate) fn balancing<'a>(m: impl IntoIterator<Item = &'a Mat<f64>>) -> Result<Vec<f64>> {
    let a: Vec<Mat<f64>> = m.into_iter().cloned().collect();
    let k = a.first().map_or(0, Mat::nrows);
    let b = vec![Mat::zeros(k, 1); a.len()];
    let c = vec![Mat::zeros(1, k); a.len()];
    Ok(StateScaling::equilibrate(&PolytopicSystem::new(a, b, c)?).state)
}

/// The lower Cholesky factor of a symmetric positive definite matrix, or `None`.
fn cholesky(a: MatRef<'_, f64>) -> Option<Mat<f64>> {
    let n = a.nrows();
    let mut l = Mat::<f64>::zeros(n, n);
    for j in 0..n {
        let d = a[(j, j)] - (0..j).map(|k| l[(j, k)] * l[(j, k)]).sum::<f64>();
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        l[(j, j)] = d.sqrt();
        for i in j + 1..n {
            l[(i, j)] = (a[(i, j)] - (0..j).map(|k| l[(i, k)] * l[(j, k)]).sum::<f64>()) / l[(j, j)];
        }
    }
    Some(l)
}

/// The synthesis version: state-feedback gains F_r (u = −F(p) x) and an invariant ellipsoid E
/// inside Ω's faces (and |u_j| ≤ b_j on E with `settings.input_bound`) that certify the largest
/// multiple t·x0 of a given initial state, over vertices and pairs with the decay rate of
/// `settings`:
///
/// ```text
/// max t   s.t.  He(A_r X − B_r M_s) (+ pair sums) + 2(α + δ)X ⪯ 0,   c_kᵀ X c_k ≤ b_k²,
///               [X  M_rᵀe_j; e_jᵀM_r  b_j²] ⪰ 0,   [1  t x0ᵀ; t x0  X] ⪰ 0,   F_r = M_r X⁻¹
/// ```
/// (linear in X, M_r and t; Boyd et al. 1994, §5.2 and §7.2.3). `bound` of the result is t (≥ 1:
/// x0 itself is certified). The observer-based version is bilinear in the gains and the
/// ellipsoid and is not offered: certify an output-feedback design with [`invariant_ellipsoid`].
///
/// # Errors
/// As [`state_feedback_ellipsoid`]; a zero or non-finite x0 is an error.
pub fn state_feedback_for_region(
    sys: &PolytopicSystem,
    faces: &[StateFace],
    x0: &[f64],
    pairs: bool,
    settings: &InvariantSettings,
) -> Result<crate::performance::PerformanceDesign> {
    let (n, m, rn) = (sys.nstates(), sys.ninputs(), sys.len());
    let pc = crate::relaxation::PairConditions { pairs, relaxation: settings.relaxation };
    pc.refuse_slack("invariant-set design")?;
    let zero: Vec<Mat<f64>> = (0..rn).map(|_| Mat::zeros(m, n)).collect();
    check(sys, &zero, None, faces, std::slice::from_ref(&x0.to_vec()), 1, settings)?;
    let scaling = StateScaling::equilibrate(sys);
    let sc = scaling.apply(sys)?;
    let d = &scaling.state;
    let rate = settings.decay_rate + default_rate_margin(settings.decay_rate);
    let mut p = LmiProblem::new();
    let xv = p.sym_var(n);
    let mv: Vec<_> = (0..rn).map(|_| p.mat_var(m, n)).collect();
    let t = p.scalar_var();
    let x = Expr::sym(xv);
    let ms: Vec<Expr> = mv.iter().map(|v| Expr::mat(*v)).collect();
    p.psd(x.clone(), 0.0, "X ⪰ 0")?;
    // Γ_rs = He(A_r X − B_r M_s) + 2αX, as a relaxed double sum.
    let gamma = |r: usize, s: usize| x.lmul(sc.a(r).as_ref()).sub(&ms[s].lmul(sc.b(r).as_ref())).plus_t().add(&x.scale(2.0 * rate));
    for (label, terms) in pc.double_sum_terms(rn) {
        let blk = terms.iter().fold(Expr::zeros(n, n), |acc, &(r, s, c)| acc.add(&gamma(r, s).scale(c)));
        p.nsd(blk, 0.0, format!("decrease, {label}"))?;
    }
    for (k, f) in faces.iter().enumerate() {
        let c = Mat::from_fn(n, 1, |i, _| f.c[i] * d[i]);
        p.psd(Expr::identity(1, f.bound * f.bound).sub(&x.lmul(c.transpose()).rmul(c.as_ref())), 0.0, format!("inside face {k}"))?;
    }
    if let Some(b) = &settings.input_bound {
        for (r, mr) in ms.iter().enumerate() {
            for (j, bj) in b.iter().enumerate() {
                let e = Mat::from_fn(1, m, |_, c| f64::from(u8::from(c == j)));
                let row = mr.lmul(e.as_ref());
                let bs = bj / scaling.input;
                p.psd(
                    Expr::block(&[vec![x.clone(), row.t()], vec![row, Expr::identity(1, bs * bs)]]),
                    0.0,
                    format!("input {j}, vertex {r}"),
                )?;
            }
        }
    }
    let x0s = Mat::from_fn(n, 1, |i, _| x0[i] / d[i]);
    let tx0 = Expr::scalar_identity(t, 1).rmul(x0s.transpose());
    p.psd(Expr::block(&[vec![Expr::identity(1, 1.0), tx0.clone()], vec![tx0.t(), x.clone()]]), 0.0, "contains t·x0")?;
    p.maximize_scalar(t);
    let solution = solve(&p, &settings.lmi)?;
    let feasible = solution.status.is_feasible();
    let xs = xv.value(&solution.x);
    // X ≻ 0 (its Cholesky factor exists) before F_r = M_r X⁻¹.
    let xinv = cholesky(xs.as_ref()).and_then(|_| crate::performance::inverse(xs.as_ref()));
    let gains = match (feasible, &xinv) {
        (true, Some(xi)) => Some(
            mv.iter().map(|v| v.value(&solution.x) * xi).map(|ft| Mat::from_fn(m, n, |i, j| scaling.input * ft[(i, j)] / d[j])).collect(),
        ),
        _ => None,
    };
    let status = if feasible && gains.is_none() { LmiStatus::VerificationFailed } else { solution.status };
    Ok(crate::performance::PerformanceDesign {
        status,
        bound: if gains.is_some() { t.value(&solution.x) } else { f64::NAN },
        gains,
        x: feasible.then(|| scaling.unscale_lyapunov(xs.as_ref())),
        rate_margin: default_rate_margin(settings.decay_rate),
        solution,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scalar plant ẋ = a x + u with state feedback and observer: M = [[a − f, f], [0, a − k]].
    fn scalar(a: f64, f: f64, k: f64) -> (PolytopicSystem, Gains) {
        let one = |v: f64| Mat::from_fn(1, 1, |_, _| v);
        let sys = PolytopicSystem::new(vec![one(a)], vec![one(1.0)], vec![one(1.0)]).unwrap();
        let gains = Gains::new(vec![one(f)], vec![one(k)]).unwrap();
        (sys, gains)
    }

    #[test]
    fn a_stable_loop_fills_its_face_and_the_level_is_the_quadratic_form() {
        // a − f = −2, a − k = −3: X must satisfy M X + X Mᵀ ⪯ 0; the face |x| ≤ 0.5 caps X₁₁ at
        // 0.25, so along (1, 1) the scale is at most 0.5 (x itself must stay inside the face).
        let (sys, gains) = scalar(1.0, 3.0, 4.0);
        let faces = StateFace::from_box(1, &[(0, (-0.5, 0.8))]).unwrap();
        let e = invariant_ellipsoid(&sys, &gains, &faces, &[vec![1.0, 1.0]], &InvariantSettings::default()).unwrap();
        assert_eq!(e.status, LmiStatus::Solved);
        assert!(e.scale > 0.0 && e.scale <= 0.5 + 1e-6, "{}", e.scale);
        assert!(e.x[(0, 0)] <= 0.25 + 1e-7);
        // level(x, x̂) = zᵀX⁻¹z with z = (x, x − x̂), against an explicit 2 × 2 inverse.
        let (x, xh) = ([0.3], [0.1]);
        let z = [0.3, 0.2];
        let det = e.x[(0, 0)] * e.x[(1, 1)] - e.x[(0, 1)] * e.x[(1, 0)];
        let inv = [[e.x[(1, 1)] / det, -e.x[(0, 1)] / det], [-e.x[(1, 0)] / det, e.x[(0, 0)] / det]];
        let q = (0..2).map(|i| (0..2).map(|j| z[i] * inv[i][j] * z[j]).sum::<f64>()).sum::<f64>();
        assert!((e.level(&x, &xh).unwrap() - q).abs() <= 1e-9 * q);
        // The direction scaled by β sits on the boundary.
        let b = e.scale;
        assert!((e.level(&[b], &[0.0]).unwrap() - 1.0).abs() < 1e-5);
    }

    #[test]
    fn the_state_feedback_ellipsoid_meets_its_face_or_its_input_bound() {
        // ẋ = x + u, u = −3x: E = {|x| ≤ r} with r = 1 (the face |x| ≤ 1), or r = 0.5 when
        // |u| = 3|x| ≤ 1.5.
        let (sys, _) = scalar(1.0, 3.0, 4.0);
        let f = [Mat::from_fn(1, 1, |_, _| 3.0)];
        let faces = StateFace::from_box(1, &[(0, (-1.0, 2.0))]).unwrap();
        let free = state_feedback_ellipsoid(&sys, &f, &faces, &[vec![1.0]], &InvariantSettings::default()).unwrap();
        assert_eq!(free.status, LmiStatus::Solved);
        assert!((free.scale - 1.0).abs() < 1e-6, "{}", free.scale);
        let s = InvariantSettings { input_bound: Some(vec![1.5]), ..Default::default() };
        let bounded = state_feedback_ellipsoid(&sys, &f, &faces, &[vec![1.0]], &s).unwrap();
        assert!((bounded.scale - 0.5).abs() < 1e-6, "{}", bounded.scale);
        assert!((bounded.level(&[0.25], &[0.0]).unwrap() - 0.25).abs() < 1e-6);
        // The observer loop with the same bound: u = −3x̂ = −3(x − e), so the region shrinks too.
        let (sys, gains) = scalar(1.0, 3.0, 4.0);
        let lo = invariant_ellipsoid(&sys, &gains, &faces, &[vec![1.0, 1.0]], &s).unwrap();
        let hi = invariant_ellipsoid(&sys, &gains, &faces, &[vec![1.0, 1.0]], &InvariantSettings::default()).unwrap();
        assert!(lo.scale < hi.scale && lo.scale > 0.0, "{} {}", lo.scale, hi.scale);
        let bad = InvariantSettings { input_bound: Some(vec![1.0, 2.0]), ..Default::default() };
        assert!(state_feedback_ellipsoid(&sys, &f, &faces, &[vec![1.0]], &bad).is_err());
    }

    #[test]
    fn the_designed_gains_certify_the_analytic_multiple_of_x0() {
        // ẋ = x + u, |x| ≤ 1: with |u| ≤ 3 any F in (1, 3] certifies E = {|x| ≤ 1}: t = 1; with
        // |u| ≤ 0.5, F r ≤ 0.5 and F > 1 + δ give r < 0.5: t → 0.5 / (1 + δ).
        let (sys, _) = scalar(1.0, 3.0, 4.0);
        let faces = StateFace::from_box(1, &[(0, (-1.0, 1.0))]).unwrap();
        let wide = InvariantSettings { input_bound: Some(vec![3.0]), ..Default::default() };
        let d = state_feedback_for_region(&sys, &faces, &[1.0], true, &wide).unwrap();
        assert_eq!(d.status, LmiStatus::Solved);
        assert!((d.bound - 1.0).abs() < 1e-6, "{}", d.bound);
        let f = d.gains.as_ref().unwrap()[0][(0, 0)];
        assert!(f > 1.0 && f <= 3.0 + 1e-6, "{f}");
        let tight = InvariantSettings { input_bound: Some(vec![0.5]), ..Default::default() };
        let d = state_feedback_for_region(&sys, &faces, &[1.0], true, &tight).unwrap();
        assert!((d.bound - 0.5 / (1.0 + d.rate_margin)).abs() < 1e-4, "{}", d.bound);
        // Its X holds t·x0, the face and the input bound: (t x0)² ≤ X ≤ 1 and F² X ≤ 0.25.
        let (x, f) = (d.x.as_ref().unwrap()[(0, 0)], d.gains.as_ref().unwrap()[0][(0, 0)]);
        assert!(d.bound * d.bound <= x * (1.0 + 1e-6) && x <= 1.0 + 1e-7 && f * f * x <= 0.25 * (1.0 + 1e-6), "{x} {f}");
        assert!(state_feedback_for_region(&sys, &faces, &[0.0], true, &tight).is_err());
    }

    #[test]
    fn an_unstable_loop_has_no_ellipsoid_and_bad_input_is_an_error() {
        let (sys, gains) = scalar(1.0, 0.5, 4.0); // a − f = 0.5 > 0
        let faces = StateFace::from_box(1, &[(0, (-1.0, 1.0))]).unwrap();
        let e = invariant_ellipsoid(&sys, &gains, &faces, &[vec![1.0, 1.0]], &InvariantSettings::default()).unwrap();
        assert!(!e.status.is_feasible(), "{:?}", e.status);
        assert!(e.level(&[0.1], &[0.0]).is_none());
        let (sys, gains) = scalar(1.0, 3.0, 4.0);
        assert!(StateFace::from_box(1, &[(0, (0.1, 1.0))]).is_err());
        assert!(StateFace::from_box(1, &[(1, (-1.0, 1.0))]).is_err());
        assert!(invariant_ellipsoid(&sys, &gains, &faces, &[], &InvariantSettings::default()).is_err());
        assert!(invariant_ellipsoid(&sys, &gains, &faces, &[vec![1.0]], &InvariantSettings::default()).is_err());
        assert!(invariant_ellipsoid(&sys, &gains, &faces, &[vec![0.0, 0.0]], &InvariantSettings::default()).is_err());
        let bad = InvariantSettings { decay_rate: -1.0, ..Default::default() };
        assert!(invariant_ellipsoid(&sys, &gains, &faces, &[vec![1.0, 1.0]], &bad).is_err());
    }
}
