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
    /// Solver settings.
    pub lmi: LmiSettings,
}

impl Default for InvariantSettings {
    fn default() -> Self {
        InvariantSettings { decay_rate: 0.0, lmi: LmiSettings::default() }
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
    /// zᵀX⁻¹z for z = (x, x − x̂): ≤ 1 means z(0) is certified; `None` when there is no
    /// certificate (not solved, or X singular).
    pub fn level(&self, x: &[f64], x_hat: &[f64]) -> Option<f64> {
        if x_hat.len() != x.len() {
            return None;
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

fn check(sys: &PolytopicSystem, gains: &Gains, faces: &[StateFace], directions: &[Vec<f64>], s: &InvariantSettings) -> Result<()> {
    let (n, m, q) = (sys.nstates(), sys.ninputs(), sys.noutputs());
    if gains.sizes() != (n, m, q) || gains.vertex_count() != sys.len() {
        let (gn, gm, gq) = gains.sizes();
        return Err(LmiError::shape(
            "gains (vertices, n, m, q) of the vertex systems",
            format!("({}, {n}, {m}, {q})", sys.len()),
            format!("({}, {gn}, {gm}, {gq})", gains.vertex_count()),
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
        if v.len() != 2 * n {
            return Err(LmiError::shape(format!("direction {j} (z = (x, x − x̂))"), (2 * n).to_string(), v.len().to_string()));
        }
        if v.iter().any(|x| !x.is_finite()) || v.iter().all(|x| *x == 0.0) {
            return Err(LmiError::InvalidSetting { name: "directions", reason: format!("direction {j} = {v:?} is zero or not finite") });
        }
    }
    if !(s.decay_rate.is_finite() && s.decay_rate >= 0.0) {
        return Err(LmiError::InvalidSetting { name: "decay_rate", reason: format!("{} is not a rate ≥ 0", s.decay_rate) });
    }
    Ok(())
}

/// The largest invariant ellipsoid of the observer-based loop inside Ω's state faces, enlarged
/// along `directions` (vectors z = (x, x − x̂) of 2n entries; with x̂(0) = 0 an initial state x0
/// is the direction (x0, x0)). See the module documentation for the LMIs.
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
    check(sys, gains, faces, directions, settings)?;
    let n = sys.nstates();
    let rate = settings.decay_rate + default_rate_margin(settings.decay_rate);
    let verts = sys.len();
    let m: Vec<Vec<Mat<f64>>> = (0..verts).map(|r| (0..verts).map(|s| loop_matrix(sys, gains, r, s)).collect()).collect();
    // z = D z̃ with D balancing the loop matrices (the wing's gains span five decades).
    let d = balancing(&m)?;
    let scaled = |a: &Mat<f64>| Mat::from_fn(2 * n, 2 * n, |i, j| a[(i, j)] * d[j] / d[i]);
    let mut p = LmiProblem::new();
    let xv = p.sym_var(2 * n);
    let tau = p.scalar_var();
    let x = Expr::sym(xv);
    p.psd(x.clone(), 0.0, "X ⪰ 0")?;
    let mut decrease = Vec::with_capacity(verts * (verts + 1) / 2);
    for r in 0..verts {
        for s in r..verts {
            let (sum, k, label) = if r == s {
                (scaled(&m[r][r]), 2.0, format!("decrease, vertex {r}"))
            } else {
                (scaled(&(&m[r][s] + &m[s][r])), 4.0, format!("decrease, pair ({r}, {s})"))
            };
            p.nsd(x.lmul(sum.as_ref()).plus_t().add(&x.scale(k * rate)), 0.0, label)?;
            decrease.push((sum, k));
        }
    }
    for (k, f) in faces.iter().enumerate() {
        // cᵀx = (D c)ᵀ x̃ on the x part.
        let c = Mat::from_fn(2 * n, 1, |i, _| if i < n { f.c[i] * d[i] } else { 0.0 });
        let inside = Expr::identity(1, f.bound * f.bound).sub(&x.lmul(c.transpose()).rmul(c.as_ref()));
        p.psd(inside, 0.0, format!("inside face {k}"))?;
    }
    // E ⊇ √t·E_R for the reference ellipsoid E_R = {zᵀR⁻¹z ≤ 1}: X ⪰ t R, maximising t.
    let r = reference_shape(directions, faces, n);
    let rs = Mat::from_fn(2 * n, 2 * n, |i, j| r[(i, j)] / (d[i] * d[j]));
    p.psd(x.sub(&Expr::scalar_identity(tau, 2 * n).lmul(rs.as_ref())), 0.0, "contains the reference ellipsoid")?;
    p.maximize_scalar(tau);
    let solution = solve(&p, &settings.lmi)?;
    let returned_point = matches!(solution.status, LmiStatus::Solved | LmiStatus::SolvedInaccurate | LmiStatus::VerificationFailed);
    let mut xs = xv.value(&solution.x);
    let shrink = if returned_point { certify(&mut xs, &decrease, faces, &d, settings.decay_rate) } else { None };
    let certified = shrink.is_some();
    let chol = if certified { cholesky(xs.as_ref()) } else { None };
    let status = match (solution.status, chol.is_some()) {
        (LmiStatus::Solved, true) => LmiStatus::Solved,
        (_, true) => LmiStatus::SolvedInaccurate,
        (_, false) if returned_point => LmiStatus::VerificationFailed,
        (st, false) => st,
    };
    let mut e = InvariantEllipsoid {
        status,
        x: Mat::from_fn(2 * n, 2 * n, |i, j| d[i] * xs[(i, j)] * d[j]),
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
/// the homogeneous decrease blocks) until every face holds exactly. The shrink factor θ ≤ 1 when
/// it certifies, else `None`.
fn certify(xs: &mut Mat<f64>, decrease: &[(Mat<f64>, f64)], faces: &[StateFace], d: &[f64], rate: f64) -> Option<f64> {
    cholesky(xs.as_ref())?;
    for (sum, k) in decrease {
        let g = sum * &*xs + &*xs * sum.transpose() + &*xs * faer::Scale(k * rate);
        let ev = g.self_adjoint_eigenvalues(faer::Side::Lower).ok()?;
        if ev.iter().any(|v| !(*v < 0.0)) {
            return None;
        }
    }
    let n = d.len() / 2;
    let mut shrink = 1.0f64;
    for f in faces {
        let c: Vec<f64> = (0..n).map(|i| f.c[i] * d[i]).collect();
        let q: f64 = (0..n).map(|i| (0..n).map(|j| c[i] * xs[(i, j)] * c[j]).sum::<f64>()).sum();
        if q > 0.0 {
            shrink = shrink.min(f.bound * f.bound / q);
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
/// keeps X well inside the positive definite cone (r_i: the directions' largest |v_ji|, else the
/// face bound on x_i, else the largest r; the error part e takes its state's r).
fn reference_shape(directions: &[Vec<f64>], faces: &[StateFace], n: usize) -> Mat<f64> {
    let mut r: Vec<f64> = (0..n).map(|i| directions.iter().map(|v| v[i].abs().max(v[n + i].abs())).fold(0.0, f64::max)).collect();
    for (i, ri) in r.iter_mut().enumerate() {
        if *ri == 0.0 {
            *ri = faces.iter().filter(|f| f.c[i] != 0.0).map(|f| f.bound / f.c[i].abs()).fold(0.0, f64::max);
        }
    }
    let largest = r.iter().copied().fold(0.0, f64::max).max(1.0);
    let r: Vec<f64> = r.into_iter().map(|v| if v > 0.0 { v } else { largest }).collect();
    let j = directions.len() as f64;
    Mat::from_fn(2 * n, 2 * n, |a, b| {
        let dirs = directions.iter().map(|v| v[a] * v[b]).sum::<f64>() / j;
        dirs + if a == b { REFERENCE_AXES * r[a % n] * r[a % n] } else { 0.0 }
    })
}

/// The diagonal D that balances Σ|M_rs| (Osborne's iteration in powers of two, as the theorems'
/// [`StateScaling::equilibrate`]).
fn balancing(m: &[Vec<Mat<f64>>]) -> Result<Vec<f64>> {
    let k = m[0][0].nrows();
    let a: Vec<Mat<f64>> = m.iter().flatten().cloned().collect();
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
