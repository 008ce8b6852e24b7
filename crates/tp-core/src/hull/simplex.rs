//! Simplices with tight facets, parametrised by facet normals: INO, IRNO/RNO, CNO, MVS, NO.
//!
//! In the frame coordinates q ∈ R^d the simplex is {q : aᵢᵀq ≤ bᵢ, i = 0…d} with Σ aᵢ = 0 and
//! bᵢ = maxₖ aᵢᵀqₖ (every facet touches the data). Its barycentric coordinates are
//! wᵢ(q) = (bᵢ − aᵢᵀq)/S with S = Σ bᵢ, so W is SN and NN with every column min 0 for any normals.
//! Column i's max is widthᵢ/S, widthᵢ = maxₖ aᵢᵀqₖ − minₖ aᵢᵀqₖ, and the volume is
//! S^d / (d!·|det A₀…d₋₁|). The free parameters θ are a₀ … a_{d−1} (d² numbers); a_d = −Σ.

use super::{Frame, HullKind, HullSettings};
use crate::error::{CoreError, Result};
use crate::rng::SplitMix64;
use faer::Mat;
use rayon::prelude::*;

struct Eval {
    w: Mat<f64>,
    colmax: Vec<f64>,
    s: f64,
    logdet: f64,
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

fn evaluate(frame: &Frame, theta: &[f64], with_w: bool) -> Option<Eval> {
    let d = frame.dim();
    let a = normals(theta, d);
    let ad = a.as_ref().subrows(0, d).to_owned();
    let det = ad.determinant();
    let scale: f64 = (0..d).map(|i| (0..d).map(|j| ad[(i, j)] * ad[(i, j)]).sum::<f64>().sqrt()).product();
    if !(det.abs() > 1e-10 * scale) {
        return None;
    }
    let Supports { p, hi: b, lo, .. } = supports(frame, &a);
    let s: f64 = b.iter().sum();
    let width: f64 = b.iter().zip(&lo).map(|(x, y)| x - y).fold(0.0, f64::max);
    if !(s > 1e-12 * width) {
        return None;
    }
    let colmax: Vec<f64> = b.iter().zip(&lo).map(|(x, y)| (x - y) / s).collect();
    let w = if with_w { Mat::from_fn(frame.len(), d + 1, |k, i| ((b[i] - p[(k, i)]) / s).max(0.0)) } else { Mat::zeros(0, 0) };
    Some(Eval { w, colmax, s, logdet: det.abs().ln() })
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

/// A deterministic Nelder–Mead minimiser (standard coefficients 1, 2, ½, ½).
pub(crate) fn nelder_mead(f: &dyn Fn(&[f64]) -> f64, x0: &[f64], step: f64, max_evals: usize, ftol: f64) -> (Vec<f64>, f64, usize) {
    let n = x0.len();
    let mut pts: Vec<Vec<f64>> = vec![x0.to_vec()];
    for i in 0..n {
        let mut p = x0.to_vec();
        p[i] += if p[i].abs() > 1e-8 { step * p[i].abs().max(0.1) } else { step };
        pts.push(p);
    }
    let mut vals: Vec<f64> = pts.iter().map(|p| f(p)).collect();
    let mut evals = n + 1;
    while evals < max_evals {
        let mut idx: Vec<usize> = (0..=n).collect();
        idx.sort_by(|&a, &b| vals[a].total_cmp(&vals[b]));
        pts = idx.iter().map(|&i| pts[i].clone()).collect();
        vals = idx.iter().map(|&i| vals[i]).collect();
        if (vals[n] - vals[0]).abs() <= ftol * (vals[0].abs() + 1e-12) && vals[n].is_finite() {
            break;
        }
        let cen: Vec<f64> = (0..n).map(|j| pts[..n].iter().map(|p| p[j]).sum::<f64>() / n as f64).collect();
        let along = |t: f64| -> Vec<f64> { (0..n).map(|j| cen[j] + t * (pts[n][j] - cen[j])).collect() };
        let xr = along(-1.0);
        let fr = f(&xr);
        evals += 1;
        if fr < vals[0] {
            let xe = along(-2.0);
            let fe = f(&xe);
            evals += 1;
            if fe < fr {
                pts[n] = xe;
                vals[n] = fe;
            } else {
                pts[n] = xr;
                vals[n] = fr;
            }
        } else if fr < vals[n - 1] {
            pts[n] = xr;
            vals[n] = fr;
        } else {
            let (xc, fc) = if fr < vals[n] {
                let x = along(-0.5);
                let v = f(&x);
                (x, v)
            } else {
                let x = along(0.5);
                let v = f(&x);
                (x, v)
            };
            evals += 1;
            if fc < vals[n].min(fr) {
                pts[n] = xc;
                vals[n] = fc;
            } else {
                for i in 1..=n {
                    pts[i] = (0..n).map(|j| pts[0][j] + 0.5 * (pts[i][j] - pts[0][j])).collect();
                    vals[i] = f(&pts[i]);
                }
                evals += n;
            }
        }
    }
    let best = (0..=n).min_by(|&a, &b| vals[a].total_cmp(&vals[b])).unwrap();
    (pts[best].clone(), vals[best], evals)
}

/// Newton on the facet widths: all widths equal (IRNO). Minimum-norm steps, d+1 equations in d²
/// unknowns; widths are piecewise linear in θ, so the iteration ends in a few steps.
fn irno_theta(frame: &Frame, start: &[f64]) -> Option<(Vec<f64>, usize)> {
    let d = frame.dim();
    let n = d + 1;
    let mut theta = start.to_vec();
    for it in 0..100 {
        let a = normals(&theta, d);
        let Supports { hi: b, lo, arg_hi: ahi, arg_lo: alo, .. } = supports(frame, &a);
        let widths: Vec<f64> = b.iter().zip(&lo).map(|(x, y)| x - y).collect();
        let mean = widths.iter().sum::<f64>() / n as f64;
        let g: Vec<f64> = widths.iter().map(|w| w / mean - 1.0).collect();
        if g.iter().all(|x| x.abs() < 1e-13) {
            return Some((theta, it));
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
        let (p, _) = crate::linalg::pinv(jac.as_ref(), 1e-12).ok()?;
        let step = crate::linalg::mul(p.as_ref(), rhs.as_ref());
        for k in 0..d * d {
            theta[k] += step[(k, 0)];
        }
        evaluate(frame, &theta, false)?;
    }
    None
}

/// Runs the normal-parametrised hull `kind` on the frame; returns W and an iteration count.
pub(crate) fn solve(frame: &Frame, kind: &HullKind, settings: &HullSettings) -> Result<(Mat<f64>, usize)> {
    let d = frame.dim();
    let m = frame.len();
    if d == 0 {
        return Ok((Mat::from_fn(m, 1, |_, _| 1.0), 0));
    }
    if d == 1 {
        // A segment: the extreme samples are the vertices; this is NO, INO, IRNO, CNO and MVS at once.
        let q = frame.q.col(0);
        let (lo, hi) = (0..m).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), i| (a.min(q[i]), b.max(q[i])));
        return Ok((Mat::from_fn(m, 2, |i, j| if j == 0 { (hi - q[i]) / (hi - lo) } else { (q[i] - lo) / (hi - lo) }), 0));
    }
    let snnn_theta = theta_from_weights(frame, &frame.snnn());
    let not_conv = |what: &str, it| CoreError::HullNotConverged { kind: what.into(), iterations: it, residual: f64::NAN };
    let tight = |theta: &[f64]| evaluate(frame, theta, true).ok_or_else(|| not_conv("tight simplex", 0));
    match kind {
        HullKind::Ino => Ok((tight(&snnn_theta)?.w, 0)),
        HullKind::Irno | HullKind::Rno => {
            let (theta, it) = irno_theta(frame, &snnn_theta)
                .or_else(|| irno_theta(frame, &regular_theta(d, None)))
                .ok_or_else(|| not_conv("IRNO", 100))?;
            Ok((tight(&theta)?.w, it))
        }
        HullKind::Cno | HullKind::Mvs | HullKind::No => {
            let h = settings.cno_norm;
            let cno = |theta: &[f64]| -> f64 {
                match evaluate(frame, theta, false) {
                    Some(e) => e.colmax.iter().map(|x| (-x.max(1e-300).ln()).powf(h)).sum::<f64>().powf(1.0 / h),
                    None => f64::INFINITY,
                }
            };
            let mvs = |theta: &[f64]| -> f64 {
                match evaluate(frame, theta, false) {
                    Some(e) => d as f64 * e.s.ln() - e.logdet,
                    None => f64::INFINITY,
                }
            };
            let obj: &(dyn Fn(&[f64]) -> f64 + Sync) = if *kind == HullKind::Mvs { &mvs } else { &cno };
            let mut starts = vec![snnn_theta.clone(), regular_theta(d, None)];
            if let Some((t, _)) = irno_theta(frame, &snnn_theta) {
                starts.push(t);
            }
            let mut rng = SplitMix64::new(settings.seed ^ 0x636e_6f5f_6875_6c6c);
            for _ in 0..settings.random_starts {
                starts.push(regular_theta(d, Some(&mut rng)));
            }
            let runs: Vec<(Vec<f64>, f64, usize)> = starts
                .par_iter()
                .map(|s| {
                    let mut best = (s.clone(), obj(s), 0usize);
                    // Restart from the best point until a restart no longer improves.
                    for _ in 0..settings.restarts.max(1) {
                        let (mut x, v, e) = nelder_mead(obj, &best.0, 0.2, settings.max_evals, 1e-12);
                        normalise(&mut x);
                        let improved = v < best.1 - 1e-10 * best.1.abs().max(1e-12);
                        best = if v <= best.1 { (x, v, best.2 + e) } else { (best.0, best.1, best.2 + e) };
                        if !improved {
                            break;
                        }
                    }
                    best
                })
                .collect();
            // Deterministic choice: lowest objective, first start on ties.
            let mut best = 0;
            for (i, r) in runs.iter().enumerate() {
                if r.1 < runs[best].1 - 1e-12 * runs[best].1.abs() {
                    best = i;
                }
            }
            let evals: usize = runs.iter().map(|r| r.2).sum();
            let ev = tight(&runs[best].0)?;
            if *kind != HullKind::No {
                return Ok((ev.w, evals));
            }
            find_no(frame, &ev.w, settings.tolerances.nn).map(|w| (w, evals))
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
        mode: 0,
        kind: "NO".into(),
        reason: format!(
            "no simplex with sample vertices encloses every sample ({total} candidate sets tried); use CNO, its close-to-normal substitute"
        ),
    })
}
