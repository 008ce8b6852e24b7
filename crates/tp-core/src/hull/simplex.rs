//! Simplices with tight facets, parametrised by facet normals: INO, IRNO/RNO, CNO, MVS, NO.
//!
//! In the frame coordinates q ∈ R^d the simplex is {q : aᵢᵀq ≤ bᵢ, i = 0…d} with Σ aᵢ = 0 and
//! bᵢ = maxₖ aᵢᵀqₖ (every facet touches the data). Its barycentric coordinates are
//! wᵢ(q) = (bᵢ − aᵢᵀq)/S with S = Σ bᵢ, so W is SN and NN with every column min 0 for any normals.
//! Column i's max is widthᵢ/S, widthᵢ = maxₖ aᵢᵀqₖ − minₖ aᵢᵀqₖ, and the volume is
//! S^d / (d!·|det A₀…d₋₁|). The free parameters θ are a₀ … a_{d−1} (d² numbers); a_d = −Σ.

use super::bfgs;
use super::{Frame, HullKind, HullSettings, StartSpread};
use crate::error::{CoreError, Result};
use crate::rng::SplitMix64;
use faer::Mat;
use rayon::prelude::*;

struct Eval {
    w: Mat<f64>,
}

/// The facet normals are degenerate (no simplex) when |det| of the first d is below this fraction
/// of the product of their lengths (Hadamard's bound).
const DEGENERATE_NORMALS_RTOL: f64 = 1e-10;
/// A simplex with a vertex farther than this times d times the samples' radius from their
/// centroid (in the frame's whitened coordinates, where every direction has unit spread) counts
/// as degenerate. The CNO objective can improve towards simplices with two nearly parallel facets
/// and a vertex at infinity, whose vertex systems are useless; tight simplices of whitened data
/// keep their vertices within about d radii (the regular simplex around a ball: exactly d).
const VERTEX_EXTENT_FACTOR: f64 = 4.0;
/// The simplex is flat (Σ bᵢ ≈ 0) when Σ bᵢ is below this fraction of the widest facet width.
const FLAT_SIMPLEX_RTOL: f64 = 1e-12;
/// Singular values below this fraction of σ₁ are dropped in the IRNO Newton step (the
/// minimum-norm step of an underdetermined system).
const NEWTON_PINV_RTOL: f64 = 1e-12;
/// A local restart counts as an improvement when it lowers the objective by this fraction.
const RESTART_GAIN: f64 = 1e-10;
/// Objective values within this fraction are ties (the first start wins: determinism).
const TIE_RTOL: f64 = 1e-12;

/// The largest distance of a vertex from the samples' centroid, in the frame's coordinates, given
/// A₀…d₋₁⁻¹ and the offsets: Σ aⱼ = 0 gives aᵢᵀvᵢ = bᵢ − S, so vᵢ = c − S·(A⁻¹)₍:,ᵢ₎ (i < d) and
/// v_d = c with c = A⁻¹b₀…d₋₁.
fn vertex_extent(inv: &Mat<f64>, b: &[f64], s: f64) -> f64 {
    let d = inv.nrows();
    let c: Vec<f64> = (0..d).map(|j| (0..d).map(|l| inv[(j, l)] * b[l]).sum()).collect();
    let norm = |i: Option<usize>| (0..d).map(|j| c[j] - i.map_or(0.0, |i| s * inv[(j, i)])).map(|x| x * x).sum::<f64>().sqrt();
    (0..d).map(|i| norm(Some(i))).fold(norm(None), f64::max)
}

fn normals(theta: &[f64], d: usize) -> Mat<f64> {
    Mat::from_fn(d + 1, d, |i, j| if i < d { theta[i * d + j] } else { -(0..d).map(|l| theta[l * d + j]).sum::<f64>() })
}

/// Projections of the samples on the facet normals, with each normal's extreme values.
struct Supports {
    /// p[(k, i)] = aᵢᵀ qₖ.
    p: Mat<f64>,
    /// Largest projection per normal (the facet offsets).
    hi: Vec<f64>,
    /// Smallest projection per normal.
    lo: Vec<f64>,
    /// The sample attaining `hi`, per normal.
    arg_hi: Vec<usize>,
    /// The sample attaining `lo`, per normal.
    arg_lo: Vec<usize>,
}

/// Projections p[k][i] = aᵢᵀ qₖ, supports and widths.
fn supports(frame: &Frame, a: &Mat<f64>) -> Supports {
    let p = crate::linalg::mul(frame.q.as_ref(), a.transpose());
    let n = a.nrows();
    let m = frame.len();
    let mut b = vec![f64::NEG_INFINITY; n];
    let mut lo = vec![f64::INFINITY; n];
    let mut arg_hi = vec![0; n];
    let mut arg_lo = vec![0; n];
    for i in 0..n {
        for k in 0..m {
            let v = p[(k, i)];
            if v > b[i] {
                b[i] = v;
                arg_hi[i] = k;
            }
            if v < lo[i] {
                lo[i] = v;
                arg_lo[i] = k;
            }
        }
    }
    Supports { p, hi: b, lo, arg_hi, arg_lo }
}

/// The tight simplex of normals θ (`None` when degenerate or flat).
fn evaluate(frame: &Frame, theta: &[f64], with_w: bool) -> Option<Eval> {
    let d = frame.dim();
    let a = normals(theta, d);
    let ad = a.as_ref().subrows(0, d).to_owned();
    let det = ad.determinant();
    let scale: f64 = (0..d).map(|i| (0..d).map(|j| ad[(i, j)] * ad[(i, j)]).sum::<f64>().sqrt()).product();
    if !(det.abs() > DEGENERATE_NORMALS_RTOL * scale) {
        return None;
    }
    let Supports { p, hi: b, lo, .. } = supports(frame, &a);
    let s: f64 = b.iter().sum();
    let width: f64 = b.iter().zip(&lo).map(|(x, y)| x - y).fold(0.0, f64::max);
    if !(s > FLAT_SIMPLEX_RTOL * width) {
        return None;
    }
    let w = if with_w { Mat::from_fn(frame.len(), d + 1, |k, i| ((b[i] - p[(k, i)]) / s).max(0.0)) } else { Mat::zeros(0, 0) };
    Some(Eval { w })
}

/// Normals of the simplex of weights `w` (any SN affine weights of the frame): w = [Q 1]·G,
/// aᵢ = −G[0..d, i].
fn theta_from_weights(frame: &Frame, w: &Mat<f64>) -> Vec<f64> {
    let d = frame.dim();
    let g = crate::linalg::mul(frame.q.transpose(), w.as_ref()); // Q orthonormal, 1 ⟂ Q
    let mut theta = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..d {
            theta[i * d + j] = -g[(j, i)];
        }
    }
    normalise(&mut theta);
    theta
}

fn normalise(theta: &mut [f64]) {
    let n = theta.iter().map(|x| x * x).sum::<f64>().sqrt();
    if n > 0.0 {
        theta.iter_mut().for_each(|x| *x /= n);
    }
}

/// Normals of a regular simplex centred at 0, rotated by a seeded random orthogonal matrix.
fn regular_theta(d: usize, rng: Option<&mut SplitMix64>) -> Vec<f64> {
    // Vertices of the regular simplex: eᵢ − 1/(d+1) in R^{d+1}, in an orthonormal basis of 1⊥.
    let n = d + 1;
    let basis = Mat::from_fn(n, n, |i, j| if j == 0 || i == j { 1.0 } else { 0.0 }).qr().compute_thin_Q();
    let mut rot = Mat::from_fn(d, d, |i, j| if i == j { 1.0 } else { 0.0 });
    if let Some(rng) = rng {
        let g = Mat::from_fn(d, d, |_, _| rng.normal());
        rot = g.qr().compute_thin_Q();
    }
    let mut theta = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..d {
            // coordinate j of (eᵢ − 1/n) in basis columns 1..n.
            let c: f64 = (0..n).map(|k| ((if k == i { 1.0 } else { 0.0 }) - 1.0 / n as f64) * basis[(k, j + 1)]).sum();
            theta[i * d + j] = c;
        }
    }
    let mut out = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..d {
            out[i * d + j] = (0..d).map(|l| theta[i * d + l] * rot[(l, j)]).sum();
        }
    }
    out
}

/// Newton on the facet widths: all widths equal (IRNO). Minimum-norm steps, d+1 equations in d²
/// unknowns; widths are piecewise linear in θ, so the iteration ends in a few steps.
/// How an IRNO Newton run ended.
enum Irno {
    Converged(Vec<f64>, usize),
    /// Out of iterations or into a degenerate simplex; `residual` = max |wᵢ/mean − 1| reached.
    Failed {
        iterations: usize,
        residual: f64,
    },
}

fn irno_theta(frame: &Frame, start: &[f64], settings: &HullSettings) -> Result<Irno> {
    let d = frame.dim();
    let n = d + 1;
    let mut theta = start.to_vec();
    let mut residual = f64::INFINITY;
    for it in 0..settings.newton_iterations {
        let a = normals(&theta, d);
        let Supports { hi: b, lo, arg_hi: ahi, arg_lo: alo, .. } = supports(frame, &a);
        let widths: Vec<f64> = b.iter().zip(&lo).map(|(x, y)| x - y).collect();
        let mean = widths.iter().sum::<f64>() / n as f64;
        let g: Vec<f64> = widths.iter().map(|w| w / mean - 1.0).collect();
        residual = g.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        if residual < settings.newton_tol {
            return Ok(Irno::Converged(theta, it));
        }
        // Jacobian of wᵢ/mean − 1 ≈ (∂wᵢ − (wᵢ/mean)·∂mean)/mean; use ∂wᵢ with the scale fixed by
        // adding the equation Σ widths = n·mean (keeps the step from shrinking everything).
        let mut jac = Mat::<f64>::zeros(n + 1, d * d);
        for i in 0..n {
            let dz: Vec<f64> = (0..d).map(|j| frame.q[(ahi[i], j)] - frame.q[(alo[i], j)]).collect();
            for l in 0..d {
                for j in 0..d {
                    let c = if i < d { if l == i { dz[j] } else { 0.0 } } else { -dz[j] };
                    jac[(i, l * d + j)] = c / mean;
                    jac[(n, l * d + j)] += c / mean;
                }
            }
        }
        let mut rhs = Mat::<f64>::zeros(n + 1, 1);
        for i in 0..n {
            rhs[(i, 0)] = -g[i];
        }
        let (p, _) = crate::linalg::pinv(jac.as_ref(), NEWTON_PINV_RTOL)?;
        let step = crate::linalg::mul(p.as_ref(), rhs.as_ref());
        for k in 0..d * d {
            theta[k] += step[(k, 0)];
        }
        if evaluate(frame, &theta, false).is_none() {
            return Ok(Irno::Failed { iterations: it + 1, residual });
        }
    }
    Ok(Irno::Failed { iterations: settings.newton_iterations, residual })
}

/// Runs the normal-parametrised hull `kind` on the frame; returns W and an iteration count.
pub(crate) fn solve(frame: &Frame, kind: &HullKind, settings: &HullSettings) -> Result<(Mat<f64>, SolveInfo)> {
    let d = frame.dim();
    let m = frame.len();
    // A point or a segment: the closed form is normal (CNO's objective 0) and of least volume.
    let closed = SolveInfo { objective: matches!(kind, HullKind::Cno | HullKind::Mvs).then_some(0.0), ..Default::default() };
    if d == 0 {
        return Ok((Mat::from_fn(m, 1, |_, _| 1.0), closed));
    }
    if d == 1 {
        // A segment: the extreme samples are the vertices; this is NO, INO, IRNO, CNO and MVS at once.
        let q = frame.q.col(0);
        let (lo, hi) = (0..m).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), i| (a.min(q[i]), b.max(q[i])));
        return Ok((Mat::from_fn(m, 2, |i, j| if j == 0 { (hi - q[i]) / (hi - lo) } else { (q[i] - lo) / (hi - lo) }), closed));
    }
    let snnn_theta = theta_from_weights(frame, &frame.snnn());
    let tight = |theta: &[f64]| {
        evaluate(frame, theta, true)
            .ok_or_else(|| CoreError::NotConvexifiable { kind: kind.clone(), reason: "the optimised simplex is degenerate".into() })
    };
    match kind {
        HullKind::Ino => Ok((tight(&snnn_theta)?.w, SolveInfo::default())),
        HullKind::Irno => {
            let (theta, it) = match irno_theta(frame, &snnn_theta, settings)? {
                Irno::Converged(theta, it) => (theta, it),
                Irno::Failed { .. } => match irno_theta(frame, &regular_theta(d, None), settings)? {
                    Irno::Converged(theta, it) => (theta, it),
                    Irno::Failed { iterations, residual } => {
                        return Err(CoreError::HullNotConverged { kind: kind.clone(), iterations, residual });
                    }
                },
            };
            Ok((tight(&theta)?.w, SolveInfo { iterations: it, ..Default::default() }))
        }
        HullKind::Cno | HullKind::Mvs | HullKind::No => {
            let mvs = *kind == HullKind::Mvs;
            let h = settings.cno_norm;
            let fg = |theta: &[f64]| objective_gradient(frame, theta, mvs, h);
            let starts = starts(frame, &snnn_theta, settings)?;
            let runs: Vec<(Vec<f64>, f64, usize, bool)> = starts.par_iter().map(|s| local_minimum(&fg, s, settings)).collect();
            // Deterministic choice: lowest objective, first start on ties.
            let mut best = 0;
            for (i, r) in runs.iter().enumerate() {
                if r.1 < runs[best].1 - TIE_RTOL * runs[best].1.abs() {
                    best = i;
                }
            }
            let evals: usize = runs.iter().map(|r| r.2).sum();
            let ev = tight(&runs[best].0)?;
            // MVS in volume (U coordinates): S^d/(d!·|det A|) in the frame, times ∏ σᵢ.
            let to_volume = frame.s.iter().product::<f64>() / (1..=d).map(|x| x as f64).product::<f64>();
            let values: Vec<f64> = runs.iter().map(|r| if mvs { r.1.exp() * to_volume } else { r.1 }).collect();
            let spread = StartSpread::of(&values, runs.iter().filter(|r| r.3).count());
            let info = SolveInfo { iterations: evals, objective: Some(spread.best), spread: Some(spread) };
            if *kind != HullKind::No {
                return Ok((ev.w, info));
            }
            find_no(frame, &ev.w, settings.tolerances.nn).map(|w| (w, SolveInfo { objective: None, spread: None, ..info }))
        }
        _ => unreachable!("closed-form kinds are handled by the caller"),
    }
}

/// An exact NO: d + 1 samples whose simplex encloses every sample. Candidates per vertex are the
/// samples of largest weight in a CNO hull.
fn find_no(frame: &Frame, cno: &Mat<f64>, nn_tol: f64) -> Result<Mat<f64>> {
    let (m, k) = (cno.nrows(), cno.ncols());
    let per = 4.min(m);
    let cands: Vec<Vec<usize>> = (0..k)
        .map(|j| {
            let mut idx: Vec<usize> = (0..m).collect();
            idx.sort_by(|&a, &b| cno[(b, j)].total_cmp(&cno[(a, j)]));
            idx.truncate(per);
            idx
        })
        .collect();
    let total = per.pow(k as u32);
    for code in 0..total {
        let mut c = code;
        let rows: Vec<usize> = (0..k)
            .map(|j| {
                let r = cands[j][c % per];
                c /= per;
                r
            })
            .collect();
        if let Ok(w) = frame.prescribed(&rows, nn_tol) {
            return Ok(w);
        }
    }
    Err(CoreError::NotConvexifiable {
        kind: HullKind::No,
        reason: format!(
            "no simplex with sample vertices encloses every sample ({total} candidate sets tried); use CNO, its close-to-normal substitute"
        ),
    })
}

/// What an optimised hull reports beside its weights.
#[derive(Clone, Debug, Default)]
pub(crate) struct SolveInfo {
    /// Objective evaluations (CNO, MVS, NO) or Newton iterations (IRNO).
    pub iterations: usize,
    /// The optimised objective (CNO's ‖·‖_h; MVS's volume).
    pub objective: Option<f64>,
    /// The local optima of every start.
    pub spread: Option<StartSpread>,
}

/// The CNO objective ‖(−ln maxᵢ)ᵢ‖_h or the MVS objective d·ln S − ln|det A₀…d₋₁| at θ, with
/// its gradient on the smooth piece θ lies in (`None` for a degenerate or flat simplex).
///
/// With cᵢₗ = δᵢₗ (i < d) and c_dₗ = −1, so that ∂(aᵢᵀx)/∂θₗ = cᵢₗ·x, and Kᵢ, Lᵢ the samples
/// attaining the largest and smallest projection on aᵢ: ∂S/∂θₗ = q_{Kₗ} − q_{K_d},
/// ∂widthᵢ/∂θₗ = cᵢₗ(q_{Kᵢ} − q_{Lᵢ}) and ∂ln|det A|/∂θₗ = column l of A⁻¹.
fn objective_gradient(frame: &Frame, theta: &[f64], mvs: bool, h: f64) -> Option<(f64, Vec<f64>)> {
    let d = frame.dim();
    let a = normals(theta, d);
    let ad = a.as_ref().subrows(0, d).to_owned();
    let lu = ad.partial_piv_lu();
    let det = ad.determinant();
    let scale: f64 = (0..d).map(|i| (0..d).map(|j| ad[(i, j)] * ad[(i, j)]).sum::<f64>().sqrt()).product();
    if !(det.abs() > DEGENERATE_NORMALS_RTOL * scale) {
        return None;
    }
    let Supports { hi, lo, arg_hi, arg_lo, .. } = supports(frame, &a);
    let s: f64 = hi.iter().sum();
    let widths: Vec<f64> = hi.iter().zip(&lo).map(|(x, y)| x - y).collect();
    if !(s > FLAT_SIMPLEX_RTOL * widths.iter().copied().fold(0.0, f64::max)) {
        return None;
    }
    use faer::linalg::solvers::DenseSolveCore;
    let inv = lu.inverse();
    if !(vertex_extent(&inv, &hi, s) <= VERTEX_EXTENT_FACTOR * d as f64 * frame.radius) {
        return None;
    }
    let q = |k: usize, j: usize| frame.q[(k, j)];
    let mut grad = vec![0.0; d * d];
    if mvs {
        for l in 0..d {
            for j in 0..d {
                grad[l * d + j] = d as f64 / s * (q(arg_hi[l], j) - q(arg_hi[d], j)) - inv[(j, l)];
            }
        }
        return Some((d as f64 * s.ln() - det.abs().ln(), grad));
    }
    let g: Vec<f64> = widths.iter().map(|w| (s.ln() - w.ln()).max(0.0)).collect();
    let f = g.iter().map(|x| x.powf(h)).sum::<f64>().powf(1.0 / h);
    if !f.is_finite() {
        return None;
    }
    if f == 0.0 {
        return Some((0.0, grad));
    }
    // ∂f/∂gᵢ = (gᵢ/f)^{h−1}.
    let dg: Vec<f64> = g.iter().map(|x| (x / f).powf(h - 1.0)).collect();
    let total: f64 = dg.iter().sum();
    for l in 0..d {
        for j in 0..d {
            let ds = (q(arg_hi[l], j) - q(arg_hi[d], j)) / s;
            let own = dg[l] * (q(arg_hi[l], j) - q(arg_lo[l], j)) / widths[l];
            let last = dg[d] * (q(arg_hi[d], j) - q(arg_lo[d], j)) / widths[d];
            grad[l * d + j] = total * ds - own + last;
        }
    }
    Some((f, grad))
}

/// The starts of the CNO/MVS multistart: SNNN's normals, a regular simplex, IRNO's normals (when
/// Newton converges), `random_starts` seeded random rotations of the regular simplex and
/// `sample_starts` simplices through the samples that are extreme along the vertex directions of
/// a seeded random regular simplex (their facets are then moved onto the data).
fn starts(frame: &Frame, snnn_theta: &[f64], settings: &HullSettings) -> Result<Vec<Vec<f64>>> {
    let d = frame.dim();
    let mut starts = vec![snnn_theta.to_vec(), regular_theta(d, None)];
    if let Irno::Converged(t, _) = irno_theta(frame, snnn_theta, settings)? {
        starts.push(t);
    }
    let mut rng = SplitMix64::new(settings.seed ^ 0x636e_6f5f_6875_6c6c);
    for _ in 0..settings.random_starts {
        starts.push(regular_theta(d, Some(&mut rng)));
    }
    let mut tries = 0;
    let mut found = 0;
    while found < settings.sample_starts && tries < 4 * settings.sample_starts.max(1) {
        tries += 1;
        let g = Mat::from_fn(d, d, |_, _| rng.normal());
        let rot = g.qr().compute_thin_Q();
        let dirs = regular_vertices(d);
        let rows: Vec<usize> = (0..=d)
            .map(|i| {
                let v: Vec<f64> = (0..d).map(|j| (0..d).map(|l| dirs[(i, l)] * rot[(l, j)]).sum()).collect();
                (0..frame.len())
                    .max_by(|&a, &b| {
                        let pa: f64 = (0..d).map(|j| frame.q[(a, j)] * v[j]).sum();
                        let pb: f64 = (0..d).map(|j| frame.q[(b, j)] * v[j]).sum();
                        pa.total_cmp(&pb)
                    })
                    .unwrap_or(0)
            })
            .collect();
        if let Some(w) = frame.barycentric(&rows) {
            starts.push(theta_from_weights(frame, &w));
            found += 1;
        }
    }
    Ok(starts)
}

/// The vertices of a regular simplex centred at 0 in R^d (rows, (d + 1) × d).
fn regular_vertices(d: usize) -> Mat<f64> {
    let n = d + 1;
    let basis = Mat::from_fn(n, n, |i, j| if j == 0 || i == j { 1.0 } else { 0.0 }).qr().compute_thin_Q();
    Mat::from_fn(n, d, |i, j| (0..n).map(|k| ((if k == i { 1.0 } else { 0.0 }) - 1.0 / n as f64) * basis[(k, j + 1)]).sum())
}

/// The local minimum reached from `start`: BFGS runs restarted from their best point (a fresh
/// inverse-Hessian approximation escapes the ill-conditioning BFGS builds up at a kink) until a
/// restart no longer improves; returns (θ, objective, evaluations, whether the last run ran out of
/// evaluations).
fn local_minimum(fg: &bfgs::ValueGradient<'_>, start: &[f64], settings: &HullSettings) -> (Vec<f64>, f64, usize, bool) {
    let value = |t: &[f64]| fg(t).map_or(f64::INFINITY, |v| v.0);
    let mut best = (start.to_vec(), value(start), 1usize, false);
    for _ in 0..=settings.restarts {
        let run = bfgs::minimise(fg, &best.0, settings.max_evals, settings.ftol);
        let improved = run.f < best.1 - RESTART_GAIN * best.1.abs().max(f64::MIN_POSITIVE);
        best.2 += run.evals;
        best.3 = run.stop == bfgs::Stop::Budget;
        if run.f <= best.1 {
            best.0 = run.x;
            best.1 = run.f;
            normalise(&mut best.0);
        }
        if !improved {
            break;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The analytic gradients of both objectives agree with central differences on a smooth
    /// piece (a random θ: the supporting samples do not change within the difference step).
    #[test]
    fn objective_gradients_match_central_differences() {
        let mut rng = SplitMix64::new(5);
        for d in [2usize, 3, 4] {
            let u = Mat::from_fn(80, d + 1, |i, j| {
                let t = i as f64 / 79.0;
                if j == 0 { 1.0 } else { (t * (j as f64 + 1.3)).sin() + 0.2 * t.powi(j as i32) }
            });
            let frame = Frame::new(u.as_ref(), 1e-10).unwrap();
            for mvs in [false, true] {
                let theta = regular_theta(d, Some(&mut rng));
                let (_, g) = objective_gradient(&frame, &theta, mvs, 4.0).unwrap();
                for k in 0..d * d {
                    let h = 1e-7;
                    let mut tp = theta.clone();
                    tp[k] += h;
                    let mut tm = theta.clone();
                    tm[k] -= h;
                    let fd = (objective_gradient(&frame, &tp, mvs, 4.0).unwrap().0 - objective_gradient(&frame, &tm, mvs, 4.0).unwrap().0)
                        / (2.0 * h);
                    assert!((fd - g[k]).abs() <= 1e-5 * (1.0 + g[k].abs()), "d {d} mvs {mvs} k {k}: {fd} vs {}", g[k]);
                }
            }
        }
    }
}
