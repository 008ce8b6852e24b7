//! How well, not only how fast: H∞ (L2 gain) and H2 designs on polytopic (TP) models.
//!
//! The vertex systems are extended with a disturbance input w and a performance output z:
//!
//! ```text
//! ẋ = A(p) x + B(p) u + B_w(p) w,     z = C_z(p) x + D_zu(p) u + D_zw(p) w,     u = −F(p) x
//! ```
//! each of B_w, C_z, D_zu, D_zw per vertex or constant ([`PerformanceChannels`]; the default:
//! the disturbance enters with the input, z = (x, u)).
//!
//! **H∞ state feedback** (bounded real lemma in the X = P⁻¹ form; Boyd, El Ghaoui, Feron &
//! Balakrishnan 1994, §7.5.1; Tanaka & Wang 2001, ch. 5). With M_s = F_s X and, for the vertex
//! pair (r, s),
//!
//! ```text
//! Φ_rs = [ He(A_r X − B_r M_s) + 2δX   B_w,r   (C_z,r X − D_zu,r M_s)ᵀ ]
//!        [ B_w,rᵀ                      −γ I    D_zw,rᵀ                 ]
//!        [ C_z,r X − D_zu,r M_s        D_zw,r  −γ I                    ]
//! ```
//! Φ_rr ⪯ 0 and Φ_rs + Φ_sr ⪯ 0 (r < s) give, for the blend Σ w_r w_s Φ_rs, an L2 gain from w to
//! z below γ for every admissible p(t), with the decay margin δ ([`default_rate_margin`]) making
//! the closed loop strictly stable. γ is minimised. **Analysis** of given gains F_s is the same
//! LMI with M_s = F_s X (linear in X). **The observer-based loop** of eqs. 25–26 with given F, K is
//! analysed in (x, e), e = x − x̂: A_cl,rs as in [`crate::invariant`], B_w,cl = (B_w, B_w) (the
//! observer does not see w), C_cl,rs = (C_z,r − D_zu,r F_s, D_zu,r F_s). This gives the γ of an
//! observer-based H∞ design built by separation (H∞ state feedback + an observer): a valid bound of
//! the loop as it runs, which needs no structure of B, C or D (unlike the full-order dynamic
//! output feedback of Apkarian & Gahinet 1995, which needs constant B₂, C₂, D₁₂, D₂₁ and is not
//! offered). Scheduling on the true state is assumed throughout.
//!
//! **H2 state feedback** (Boyd et al. 1994, §7.2.2 and §10.2.2): with D_zw = 0,
//!
//! ```text
//! [ He(A_r X − B_r M_s) + 2δX   B_w,r ]  ⪯ 0,      [ W                     C_z,r X − D_zu,r M_s ]  ⪰ 0
//! [ B_w,rᵀ                      −I    ]            [ (C_z,r X − D_zu,r M_s)ᵀ   X                 ]
//! ```
//! over vertices and pairs (the second in the symmetric pair average), minimising tr W: the H2
//! norm from w to z is below √tr W for every frozen p, and the guaranteed quadratic cost
//! ∫ zᵀz dt ≤ tr W over unit impulses in the columns of B_w. [`PerformanceChannels::quadratic_cost`]
//! builds C_z, D_zu from cost matrices Q, R (z = (Q^½ x, R^½ u)).
//!
//! Every double sum above (the H∞ blocks, the H2 decrease, the loop analysis) can be relaxed with
//! Tuan et al.'s pairs ([`PerformanceSettings::relaxation`], [`crate::relaxation`]).
//!
//! The LMIs are solved in the state scaling of [`StateScaling::equilibrate`] (exact powers of
//! two; γ and tr W are invariant).
//!
//! **When the optimum is not attained.** With the disturbance entering at the input (B_w = B)
//! and z = (x, u), the infimum of γ over open-loop unstable vertices is approached only as the
//! gains grow without bound (u = −Fx can cancel w ever better): the solver then stops with huge
//! gains (|F| ≈ 10⁹ on the wing). Bound a decay-rate design with [`hinf_analysis`] instead, or
//! choose channels whose optimum is attained.

use crate::error::{LmiError, Result};
use crate::expr::{Expr, ScalarVar};
use crate::problem::LmiProblem;
use crate::relaxation::{PairConditions, Relaxation};
use crate::scaling::StateScaling;
use crate::solve::{LmiSettings, LmiSolution, LmiStatus, solve};
use crate::system::PolytopicSystem;
use crate::theorems::default_rate_margin;
use faer::{Mat, MatRef};

/// B_w, C_z, D_zu, D_zw: each a list of one matrix (constant) or one per vertex.
#[derive(Clone, Debug, PartialEq)]
pub struct PerformanceChannels {
    bw: Vec<Mat<f64>>,
    cz: Vec<Mat<f64>>,
    dzu: Vec<Mat<f64>>,
    dzw: Vec<Mat<f64>>,
}

impl PerformanceChannels {
    /// The channels, checked against `sys` (n states, m inputs, R vertices): B_w n × n_w, C_z
    /// n_z × n, D_zu n_z × m, D_zw n_z × n_w, each list of length 1 or R.
    ///
    /// # Errors
    /// [`LmiError::Shape`] for sizes that disagree, [`LmiError::NonFinite`] for NaN or Inf.
    pub fn new(sys: &PolytopicSystem, bw: Vec<Mat<f64>>, cz: Vec<Mat<f64>>, dzu: Vec<Mat<f64>>, dzw: Vec<Mat<f64>>) -> Result<Self> {
        let (n, m, r) = (sys.nstates(), sys.ninputs(), sys.len());
        let (nw, nz) = match (bw.first(), cz.first()) {
            (Some(b), Some(c)) => (b.ncols(), c.nrows()),
            _ => return Err(LmiError::shape("performance channels", "B_w and C_z given", "an empty list")),
        };
        for (name, list, rows, cols) in [("B_w", &bw, n, nw), ("C_z", &cz, nz, n), ("D_zu", &dzu, nz, m), ("D_zw", &dzw, nz, nw)] {
            if list.len() != 1 && list.len() != r {
                return Err(LmiError::shape(
                    format!("{name} (one matrix, or one per vertex)"),
                    format!("1 or {r}"),
                    list.len().to_string(),
                ));
            }
            for (k, mat) in list.iter().enumerate() {
                if (mat.nrows(), mat.ncols()) != (rows, cols) {
                    return Err(LmiError::shape(
                        format!("{name}[{k}]"),
                        format!("{rows} × {cols}"),
                        format!("{} × {}", mat.nrows(), mat.ncols()),
                    ));
                }
                if (0..rows).any(|i| (0..cols).any(|j| !mat[(i, j)].is_finite())) {
                    return Err(LmiError::NonFinite { what: format!("{name}[{k}]") });
                }
            }
        }
        Ok(PerformanceChannels { bw, cz, dzu, dzw })
    }

    /// The default channels: the disturbance enters with the input (B_w = B_r), z = (x, u)
    /// (C_z = [I; 0], D_zu = [0; I]), D_zw = 0.
    pub fn input_disturbance(sys: &PolytopicSystem) -> Self {
        let (n, m) = (sys.nstates(), sys.ninputs());
        let bw = (0..sys.len()).map(|r| sys.b(r).clone()).collect();
        let cz = Mat::from_fn(n + m, n, |i, j| if i == j { 1.0 } else { 0.0 });
        let dzu = Mat::from_fn(n + m, m, |i, j| if i == n + j { 1.0 } else { 0.0 });
        PerformanceChannels { bw, cz: vec![cz], dzu: vec![dzu], dzw: vec![Mat::zeros(n + m, m)] }
    }

    /// z = (Q^½ x, R^½ u) for cost matrices Q ⪰ 0 (n × n) and R ≻ 0 (m × m), with disturbance
    /// directions `bw` (n × n_w; the identity for the cost averaged over unit initial states).
    ///
    /// # Errors
    /// [`LmiError::Shape`], [`LmiError::InvalidSetting`] for Q not ⪰ 0 or R not ≻ 0.
    pub fn quadratic_cost(sys: &PolytopicSystem, q: MatRef<'_, f64>, r: MatRef<'_, f64>, bw: Mat<f64>) -> Result<Self> {
        let (n, m) = (sys.nstates(), sys.ninputs());
        if (q.nrows(), q.ncols(), r.nrows(), r.ncols()) != (n, n, m, m) {
            return Err(LmiError::shape(
                "cost matrices (Q, R)",
                format!("{n} × {n}, {m} × {m}"),
                format!("{} × {}, {} × {}", q.nrows(), q.ncols(), r.nrows(), r.ncols()),
            ));
        }
        let qh = sqrt_psd(q, "Q", false)?;
        let rh = sqrt_psd(r, "R", true)?;
        let cz = Mat::from_fn(n + m, n, |i, j| if i < n { qh[(i, j)] } else { 0.0 });
        let dzu = Mat::from_fn(n + m, m, |i, j| if i >= n { rh[(i - n, j)] } else { 0.0 });
        let nw = bw.ncols();
        Self::new(sys, vec![bw], vec![cz], vec![dzu], vec![Mat::zeros(n + m, nw)])
    }

    fn pick(list: &[Mat<f64>], r: usize) -> &Mat<f64> {
        if list.len() == 1 { &list[0] } else { &list[r] }
    }
    fn has_feedthrough(&self) -> bool {
        self.dzw.iter().any(|d| (0..d.nrows()).any(|i| (0..d.ncols()).any(|j| d[(i, j)] != 0.0)))
    }
    /// The channels in the state scaling x = D x̃, u = s_u ũ.
    fn scaled(&self, s: &StateScaling) -> Self {
        let d = &s.state;
        PerformanceChannels {
            bw: self.bw.iter().map(|b| Mat::from_fn(b.nrows(), b.ncols(), |i, j| b[(i, j)] / d[i])).collect(),
            cz: self.cz.iter().map(|c| Mat::from_fn(c.nrows(), c.ncols(), |i, j| c[(i, j)] * d[j])).collect(),
            dzu: self.dzu.iter().map(|m| m * faer::Scale(s.input)).collect(),
            dzw: self.dzw.clone(),
        }
    }
}

/// The symmetric square root of a symmetric Q ⪰ 0 (≻ 0 when `definite`).
fn sqrt_psd(q: MatRef<'_, f64>, name: &str, definite: bool) -> Result<Mat<f64>> {
    let n = q.nrows();
    let asym = (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).fold(0.0f64, |m, (i, j)| m.max((q[(i, j)] - q[(j, i)]).abs()));
    let scale = (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).fold(0.0f64, |m, (i, j)| m.max(q[(i, j)].abs()));
    if !(asym <= 1e-12 * scale.max(1.0)) {
        return Err(LmiError::InvalidSetting { name: "cost", reason: format!("{name} is not symmetric (asymmetry {asym:.3e})") });
    }
    let evd =
        q.self_adjoint_eigen(faer::Side::Lower).map_err(|e| LmiError::InvalidSetting { name: "cost", reason: format!("{name}: {e:?}") })?;
    let (u, s) = (evd.U(), evd.S());
    let tol = 1e-12 * scale.max(f64::MIN_POSITIVE);
    let mut root = Mat::<f64>::zeros(n, n);
    for k in 0..n {
        let lam = s[k];
        if lam < -tol || (definite && lam <= tol) {
            return Err(LmiError::InvalidSetting {
                name: "cost",
                reason: format!(
                    "{name} must be {} (eigenvalue {lam:.3e})",
                    if definite { "positive definite" } else { "positive semidefinite" }
                ),
            });
        }
        let r = lam.max(0.0).sqrt();
        for i in 0..n {
            for j in 0..n {
                root[(i, j)] += r * u[(i, k)] * u[(j, k)];
            }
        }
    }
    Ok(root)
}

/// Settings of the performance designs.
#[derive(Clone, Debug, PartialEq)]
pub struct PerformanceSettings {
    /// Use the vertex-pair conditions (true) or the vertex conditions only (valid when B and the
    /// channels do not vary). Default true.
    pub pairs: bool,
    /// How the pair conditions are written: plain or Tuan's ([`crate::relaxation`]; the slack
    /// relaxation is for the decay designs). Default plain.
    pub relaxation: Relaxation,
    /// Solve in the equilibrated state scaling. Default true.
    pub scaling: bool,
    /// Solver settings.
    pub lmi: LmiSettings,
}

impl PerformanceSettings {
    /// The pair conditions in force.
    pub fn pair_conditions(&self) -> PairConditions {
        PairConditions { pairs: self.pairs, relaxation: self.relaxation }
    }
}

impl Default for PerformanceSettings {
    fn default() -> Self {
        PerformanceSettings { pairs: true, relaxation: Relaxation::Plain, scaling: true, lmi: LmiSettings::default() }
    }
}

/// A performance design or analysis.
#[derive(Clone, Debug)]
#[must_use = "the LMIs may be infeasible: check `status`"]
pub struct PerformanceDesign {
    /// Solved, or why not.
    pub status: LmiStatus,
    /// γ (H∞: the L2 gain bound) or √tr W (H2: the H2 norm bound); NaN when not feasible.
    pub bound: f64,
    /// The state-feedback gains F_r (designed, or the analysed ones), when feasible.
    pub gains: Option<Vec<Mat<f64>>>,
    /// The Lyapunov matrix X = P⁻¹ (n × n, or 2n × 2n for the observer-based loop).
    pub x: Option<Mat<f64>>,
    /// The decay margin δ of the (1,1) blocks.
    pub rate_margin: f64,
    /// The solve.
    pub solution: LmiSolution,
}

/// The gains as a state-feedback input: designed (M_s free) or given (M_s = F̃_s X).
enum Feedback<'a> {
    Design,
    Given(&'a [Mat<f64>]),
}

fn check_gains(sys: &PolytopicSystem, f: &[Mat<f64>]) -> Result<()> {
    let (n, m) = (sys.nstates(), sys.ninputs());
    if f.len() != sys.len() {
        return Err(LmiError::shape("controller gains (one per vertex)", sys.len().to_string(), f.len().to_string()));
    }
    if let Some((k, g)) = f.iter().enumerate().find(|(_, g)| (g.nrows(), g.ncols()) != (m, n)) {
        return Err(LmiError::shape(format!("gain F[{k}]"), format!("{m} × {n}"), format!("{} × {}", g.nrows(), g.ncols())));
    }
    Ok(())
}

/// The vertex pairs (r, s) with r ≤ s the conditions are written for.
fn pairs(r: usize, with_pairs: bool) -> Vec<(usize, usize)> {
    (0..r).flat_map(|a| (a..r).map(move |b| (a, b))).filter(|(a, b)| with_pairs || a == b).collect()
}

/// −γ I (k × k).
fn neg_gamma(g: ScalarVar, k: usize) -> Expr {
    Expr::scalar_identity(g, k).scale(-1.0)
}

/// Builds and solves the state-feedback H∞ or H2 problem.
fn state_feedback_problem(
    sys: &PolytopicSystem,
    ch: &PerformanceChannels,
    fb: Feedback<'_>,
    h2: bool,
    s: &PerformanceSettings,
) -> Result<PerformanceDesign> {
    let pc = s.pair_conditions();
    pc.refuse_slack(if h2 { "H2 design" } else { "H∞ design" })?;
    let scaling = if s.scaling { StateScaling::equilibrate(sys) } else { StateScaling::identity(sys.nstates()) };
    let sc = scaling.apply(sys)?;
    let chs = ch.scaled(&scaling);
    let (n, m, rn) = (sys.nstates(), sys.ninputs(), sys.len());
    let delta = default_rate_margin(0.0);
    let mut p = LmiProblem::new();
    let xv = p.sym_var(n);
    let x = Expr::sym(xv);
    // M̃_s: variables, or F̃_s X̃ with F̃ = F D / s_u for given gains.
    let (mvars, ms): (Vec<_>, Vec<Expr>) = match fb {
        Feedback::Design => {
            let v: Vec<_> = (0..rn).map(|_| p.mat_var(m, n)).collect();
            let e = v.iter().map(|mv| Expr::mat(*mv)).collect();
            (v, e)
        }
        Feedback::Given(f) => {
            let d = &scaling.state;
            let e = f.iter().map(|g| x.lmul(Mat::from_fn(m, n, |i, j| g[(i, j)] * d[j] / scaling.input).as_ref())).collect();
            (Vec::new(), e)
        }
    };
    p.psd(x.clone(), 0.0, "X ⪰ 0")?;
    // Per ordered pair: the Lyapunov term A_r X − B_r M_s and the output term C_z,r X − D_zu,r M_s.
    let lyap = |r: usize, q: usize| x.lmul(sc.a(r).as_ref()).sub(&ms[q].lmul(sc.b(r).as_ref()));
    let out = |r: usize, q: usize| {
        x.lmul(PerformanceChannels::pick(&chs.cz, r).as_ref()).sub(&ms[q].lmul(PerformanceChannels::pick(&chs.dzu, r).as_ref()))
    };
    let (nw, nz) = (chs.bw[0].ncols(), chs.cz[0].nrows());
    let bw = |r: usize| Expr::constant(PerformanceChannels::pick(&chs.bw, r).as_ref());
    let dzw = |r: usize| Expr::constant(PerformanceChannels::pick(&chs.dzw, r).as_ref());
    let list = pairs(rn, s.pairs);
    let bound_var = if h2 {
        let wv = p.sym_var(nz);
        let w = Expr::sym(wv);
        // The decrease is a double sum of Φ_rs = [He(A_r X − B_r M_s) + 2δX, B_w,r; ·, −I].
        let phi = |a: usize, b: usize| {
            Expr::block(&[vec![lyap(a, b).plus_t().add(&x.scale(2.0 * delta)), bw(a)], vec![bw(a).t(), Expr::identity(nw, -1.0)]])
        };
        for (label, terms) in pc.double_sum_terms(rn) {
            let blk = terms.iter().fold(Expr::zeros(n + nw, n + nw), |acc, &(a, b, c)| acc.add(&phi(a, b).scale(c)));
            p.nsd(blk, 0.0, format!("H2 decrease, {label}"))?;
        }
        // The cost is convex in the output matrix: its pair averages (weights w_r², 2w_r w_s).
        for &(r, q) in &list {
            let o = if r == q { out(r, r) } else { out(r, q).add(&out(q, r)).scale(0.5) };
            p.psd(Expr::block(&[vec![w.clone(), o.clone()], vec![o.t(), x.clone()]]), 0.0, format!("H2 cost ({r}, {q})"))?;
        }
        p.minimize_trace(wv);
        Err(wv)
    } else {
        let g = p.scalar_var();
        let phi = |a: usize, b: usize| {
            Expr::block(&[
                vec![lyap(a, b).plus_t().add(&x.scale(2.0 * delta)), bw(a), out(a, b).t()],
                vec![bw(a).t(), neg_gamma(g, nw), dzw(a).t()],
                vec![out(a, b), dzw(a), neg_gamma(g, nz)],
            ])
        };
        let k = n + nw + nz;
        for (label, terms) in pc.double_sum_terms(rn) {
            let blk = terms.iter().fold(Expr::zeros(k, k), |acc, &(a, b, c)| acc.add(&phi(a, b).scale(c)));
            p.nsd(blk, 0.0, format!("H∞, {label}"))?;
        }
        p.minimize_scalar(g, 1.0);
        Ok(g)
    };
    let solution = solve(&p, &s.lmi)?;
    let feasible = solution.status.is_feasible();
    let xs = xv.value(&solution.x);
    let bound = match (feasible, bound_var) {
        (false, _) => f64::NAN,
        (true, Ok(g)) => g.value(&solution.x),
        (true, Err(wv)) => {
            let w = wv.value(&solution.x);
            (0..w.nrows()).map(|i| w[(i, i)]).sum::<f64>().max(0.0).sqrt()
        }
    };
    let gains = match fb {
        _ if !feasible => None,
        Feedback::Given(f) => Some(f.to_vec()),
        Feedback::Design => {
            let xinv = inverse(xs.as_ref()).ok_or_else(|| LmiError::Solver("the solved X is singular".into()))?;
            // F̃ = M̃ X̃⁻¹ and F = s_u F̃ D⁻¹.
            let d = &scaling.state;
            Some(
                mvars
                    .iter()
                    .map(|mv| mv.value(&solution.x) * &xinv)
                    .map(|ft| Mat::from_fn(m, n, |i, j| scaling.input * ft[(i, j)] / d[j]))
                    .collect(),
            )
        }
    };
    Ok(PerformanceDesign {
        status: solution.status,
        bound,
        gains,
        x: feasible.then(|| scaling.unscale_lyapunov(xs.as_ref())),
        rate_margin: delta,
        solution,
    })
}

/// A⁻¹ by LU, when finite.
pub(crate) fn inverse(a: MatRef<'_, f64>) -> Option<Mat<f64>> {
    use faer::linalg::solvers::DenseSolveCore;
    let lu = a.partial_piv_lu();
    let inv = lu.inverse();
    let finite = (0..inv.nrows()).all(|i| (0..inv.ncols()).all(|j| inv[(i, j)].is_finite()));
    finite.then_some(inv)
}

/// H∞ state feedback: the gains minimising the L2 gain bound γ from w to z (see the module
/// documentation).
///
/// # Errors
/// [`LmiError`] for channels that do not fit the system and solver set-up errors; infeasibility
/// is a status.
pub fn hinf_state_feedback(sys: &PolytopicSystem, ch: &PerformanceChannels, s: &PerformanceSettings) -> Result<PerformanceDesign> {
    state_feedback_problem(sys, ch, Feedback::Design, false, s)
}

/// The L2 gain bound γ of the loop under given state-feedback gains F_r (u = −F(p) x).
///
/// # Errors
/// As [`hinf_state_feedback`], and gains of the wrong size.
pub fn hinf_analysis(
    sys: &PolytopicSystem,
    ch: &PerformanceChannels,
    gains: &[Mat<f64>],
    s: &PerformanceSettings,
) -> Result<PerformanceDesign> {
    check_gains(sys, gains)?;
    state_feedback_problem(sys, ch, Feedback::Given(gains), false, s)
}

/// H2 state feedback: the gains minimising the H2 bound √tr W (D_zw must be 0).
///
/// # Errors
/// As [`hinf_state_feedback`]; [`LmiError::InvalidSetting`] for D_zw ≠ 0 (infinite H2 norm).
pub fn h2_state_feedback(sys: &PolytopicSystem, ch: &PerformanceChannels, s: &PerformanceSettings) -> Result<PerformanceDesign> {
    if ch.has_feedthrough() {
        return Err(LmiError::InvalidSetting {
            name: "D_zw", reason: "the H2 norm is infinite with a direct feedthrough D_zw ≠ 0".into()
        });
    }
    state_feedback_problem(sys, ch, Feedback::Design, true, s)
}

/// The L2 gain bound γ of the observer-based loop (u = −F(p) x̂, the observer of eqs. 25–26 with
/// gains K(p)) from w to z, in (x, e) coordinates (see the module documentation). Pair blocks
/// implied by their vertex blocks (constant B, C and D_zu: the wing at one airspeed) are not
/// handed to the solver; they are verified at its point, with a solve of every block if they fail.
///
/// # Errors
/// As [`hinf_analysis`], and observer gains of the wrong size.
pub fn hinf_observer_loop(
    sys: &PolytopicSystem,
    ch: &PerformanceChannels,
    gains: &tp_core::Gains,
    s: &PerformanceSettings,
) -> Result<PerformanceDesign> {
    let (n, m, q) = (sys.nstates(), sys.ninputs(), sys.noutputs());
    if gains.sizes() != (n, m, q) || gains.vertex_count() != sys.len() {
        return Err(LmiError::shape(
            "gains (vertices, n, m, q)",
            format!("({}, {n}, {m}, {q})", sys.len()),
            format!("({}, {:?})", gains.vertex_count(), gains.sizes()),
        ));
    }
    let rn = sys.len();
    // The loop as a polytopic system in z = (x, e) over the R² ordered pairs, with "gains" 0:
    // its closed loop is A_cl,rs, and the pair structure is kept by indexing pairs (r, s).
    let f = gains.controller();
    let cl: Vec<Mat<f64>> =
        (0..rn).flat_map(|r| (0..rn).map(move |s| (r, s))).map(|(r, s)| crate::invariant::loop_matrix(sys, gains, r, s)).collect();
    let bw: Vec<Mat<f64>> = (0..rn)
        .flat_map(|r| {
            let b = PerformanceChannels::pick(&ch.bw, r).clone();
            (0..rn).map(move |_| Mat::from_fn(2 * n, b.ncols(), |i, j| b[(i % n, j)]))
        })
        .collect();
    let cz: Vec<Mat<f64>> = (0..rn)
        .flat_map(|r| (0..rn).map(move |s| (r, s)))
        .map(|(r, s)| {
            let c = PerformanceChannels::pick(&ch.cz, r);
            let df = PerformanceChannels::pick(&ch.dzu, r) * &f[s];
            Mat::from_fn(c.nrows(), 2 * n, |i, j| if j < n { c[(i, j)] - df[(i, j)] } else { df[(i, j - n)] })
        })
        .collect();
    let dzw: Vec<Mat<f64>> = (0..rn).flat_map(|r| (0..rn).map(move |_| PerformanceChannels::pick(&ch.dzw, r).clone())).collect();
    observer_loop_problem(&cl, &bw, &cz, &dzw, rn, 2 * n, s)
}

/// Whether the pair block of (r, s) is implied by the vertex blocks: Φ_rs + Φ_sr = Φ_rr + Φ_ss
/// when every datum of the loop (A_cl, B_w, C_z, D_zw, per ordered pair at index r·R + s) has
/// M_rs + M_sr = M_rr + M_ss — Φ is linear in them for a fixed X — to [`crate::SAME_INPUT_TOL`]
/// of the largest entry. For the observer-based loop, M_rs + M_sr − M_rr − M_ss of A_cl is
/// ±(B_r − B_s)(F_r − F_s) and (K_r − K_s)(C_r − C_s), of C_z (D_zu,r − D_zu,s)(F_r − F_s): a
/// constant B, C and D_zu (the wing at one airspeed) imply every pair. A Tuan pair block adds a
/// nonnegative multiple of Φ_rr, so it is implied too.
fn implied_pair(data: &[&[Mat<f64>]], rn: usize, r: usize, s: usize) -> bool {
    let mut scale = 1.0f64;
    for m in data.iter().flat_map(|d| d.iter()) {
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                scale = scale.max(m[(i, j)].abs());
            }
        }
    }
    let tol = crate::SAME_INPUT_TOL * scale;
    data.iter().all(|d| {
        let (a, b, c, e) = (&d[r * rn + s], &d[s * rn + r], &d[r * rn + r], &d[s * rn + s]);
        (0..a.nrows()).all(|i| (0..a.ncols()).all(|j| (a[(i, j)] + b[(i, j)] - c[(i, j)] - e[(i, j)]).abs() <= tol))
    })
}

/// The BRL analysis of a loop given per ordered pair (r, s) at index r·R + s; pair blocks implied
/// by their vertex blocks ([`implied_pair`]) are not handed to the solver and are checked at its
/// point instead.
fn observer_loop_problem(
    cl: &[Mat<f64>],
    bw: &[Mat<f64>],
    cz: &[Mat<f64>],
    dzw: &[Mat<f64>],
    rn: usize,
    nz_state: usize,
    s: &PerformanceSettings,
) -> Result<PerformanceDesign> {
    s.pair_conditions().refuse_slack("H∞ loop analysis")?;
    let delta = default_rate_margin(0.0);
    // Balance Σ|A_cl| (as the invariant ellipsoid does) and scale the channels with it.
    let d = if s.scaling { crate::invariant::balancing(cl)? } else { vec![1.0; nz_state] };
    let mut p = LmiProblem::new();
    let xv = p.sym_var(nz_state);
    let x = Expr::sym(xv);
    let g = p.scalar_var();
    p.psd(x.clone(), 0.0, "X ⪰ 0")?;
    let (nw, nz) = (bw[0].ncols(), cz[0].nrows());
    let phi = |k: usize| {
        let a = Mat::from_fn(nz_state, nz_state, |i, j| cl[k][(i, j)] * d[j] / d[i]);
        let b = Mat::from_fn(nz_state, nw, |i, j| bw[k][(i, j)] / d[i]);
        let c = Mat::from_fn(nz, nz_state, |i, j| cz[k][(i, j)] * d[j]);
        let cx = x.lmul(c.as_ref());
        Expr::block(&[
            vec![x.lmul(a.as_ref()).plus_t().add(&x.scale(2.0 * delta)), Expr::constant(b.as_ref()), cx.t()],
            vec![Expr::constant(b.transpose()), neg_gamma(g, nw), Expr::constant(dzw[k].transpose())],
            vec![cx, Expr::constant(dzw[k].as_ref()), neg_gamma(g, nz)],
        ])
    };
    let k = nz_state + nw + nz;
    let terms = s.pair_conditions().double_sum_terms(rn);
    let implied: Vec<bool> = terms.iter().map(|(_, t)| t.len() >= 2 && implied_pair(&[cl, bw, cz, dzw], rn, t[0].0, t[0].1)).collect();
    // With implied pairs, the problem with every block too (same variables), to check the point.
    let mut full = implied.iter().any(|&i| i).then(|| p.clone());
    for ((label, terms), &implied) in terms.iter().zip(&implied) {
        let blk = terms.iter().fold(Expr::zeros(k, k), |acc, &(a, b, c)| acc.add(&phi(a * rn + b).scale(c)));
        if let Some(full) = full.as_mut() {
            full.nsd(blk.clone(), 0.0, format!("H∞ loop, {label}"))?;
        }
        if !implied {
            p.nsd(blk, 0.0, format!("H∞ loop, {label}"))?;
        }
    }
    p.minimize_scalar(g, 1.0);
    let mut solution = solve(&p, &s.lmi)?;
    if let Some(mut full) = full {
        full.minimize_scalar(g, 1.0);
        // The blocks left out are checked at the point (same variables, all blocks); a point
        // that fails them, or a doubtful outcome, is solved again with every block.
        if solution.status.is_feasible() {
            let all = crate::solve::verify(&full, &solution.x, s.lmi.verify_tol);
            if all.passed {
                solution.verification = all;
            } else {
                solution = solve(&full, &s.lmi)?;
            }
        } else if solution.status.is_doubtful() {
            solution = solve(&full, &s.lmi)?;
        }
    }
    let feasible = solution.status.is_feasible();
    let xs = xv.value(&solution.x);
    Ok(PerformanceDesign {
        status: solution.status,
        bound: if feasible { g.value(&solution.x) } else { f64::NAN },
        gains: None,
        x: feasible.then(|| Mat::from_fn(nz_state, nz_state, |i, j| d[i] * xs[(i, j)] * d[j])),
        rate_margin: delta,
        solution,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(v: f64) -> Mat<f64> {
        Mat::from_fn(1, 1, |_, _| v)
    }

    /// ẋ = a x + u + w with z = (x, u).
    fn scalar(a: f64) -> (PolytopicSystem, PerformanceChannels) {
        let sys = PolytopicSystem::new(vec![one(a)], vec![one(1.0)], vec![one(1.0)]).unwrap();
        let ch = PerformanceChannels::input_disturbance(&sys);
        (sys, ch)
    }

    #[test]
    fn the_scalar_optima_are_the_analytic_ones() {
        let s = PerformanceSettings::default();
        // ‖[1; −f]/(s + 1 + f)‖∞ = √(1 + f²)/(1 + f), least at f = 1: 1/√2.
        let (sys, ch) = scalar(-1.0);
        let h = hinf_state_feedback(&sys, &ch, &s).unwrap();
        assert_eq!(h.status, LmiStatus::Solved);
        assert!((h.bound - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-3, "{}", h.bound);
        assert!((h.gains.as_ref().unwrap()[0][(0, 0)] - 1.0).abs() < 2e-2);
        // Analysis of f = 3 with z = x only (C_z = 1, D_zu = 0): ‖1/(s + 4)‖∞ = 1/4.
        let cz = PerformanceChannels::new(&sys, vec![one(1.0)], vec![one(1.0)], vec![one(0.0)], vec![one(0.0)]).unwrap();
        let a = hinf_analysis(&sys, &cz, &[one(3.0)], &s).unwrap();
        assert!((a.bound - 0.25).abs() < 1e-4, "{}", a.bound);
        // H2 = LQR with Q = R = 1: f = √2 − 1 and ‖T‖₂² = √2 − 1.
        let q = PerformanceChannels::quadratic_cost(&sys, one(1.0).as_ref(), one(1.0).as_ref(), one(1.0)).unwrap();
        let h2 = h2_state_feedback(&sys, &q, &s).unwrap();
        assert_eq!(h2.status, LmiStatus::Solved);
        assert!((h2.bound * h2.bound - (2f64.sqrt() - 1.0)).abs() < 1e-4, "{}", h2.bound);
        assert!((h2.gains.as_ref().unwrap()[0][(0, 0)] - (2f64.sqrt() - 1.0)).abs() < 1e-2);
    }

    #[test]
    fn bad_channels_and_costs_are_errors() {
        let (sys, _) = scalar(-1.0);
        assert!(PerformanceChannels::new(&sys, vec![Mat::zeros(2, 1)], vec![one(1.0)], vec![one(0.0)], vec![one(0.0)]).is_err());
        assert!(PerformanceChannels::new(&sys, vec![one(f64::NAN)], vec![one(1.0)], vec![one(0.0)], vec![one(0.0)]).is_err());
        assert!(PerformanceChannels::quadratic_cost(&sys, one(-1.0).as_ref(), one(1.0).as_ref(), one(1.0)).is_err());
        assert!(PerformanceChannels::quadratic_cost(&sys, one(1.0).as_ref(), one(0.0).as_ref(), one(1.0)).is_err());
        let fed = PerformanceChannels::new(&sys, vec![one(1.0)], vec![one(1.0)], vec![one(0.0)], vec![one(0.5)]).unwrap();
        assert!(h2_state_feedback(&sys, &fed, &PerformanceSettings::default()).is_err());
        assert!(hinf_analysis(&sys, &fed, &[Mat::zeros(2, 1)], &PerformanceSettings::default()).is_err());
    }
}
