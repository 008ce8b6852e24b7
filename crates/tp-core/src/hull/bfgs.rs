//! BFGS with an inexact weak-Wolfe line search, for the piecewise-smooth hull objectives.
//!
//! The CNO and MVS objectives are smooth wherever the samples that support each facet do not
//! change, and have kinks where they do. Lewis & Overton (*Nonsmooth optimization via quasi-Newton
//! methods*, Math. Program. 141, 2013) show that BFGS with a weak-Wolfe bracketing line search
//! (Armijo on the value, the weak curvature condition on the directional derivative, bisection or
//! doubling of the step) converges on such locally Lipschitz functions to points where the
//! gradients of the nearby smooth pieces balance — in practice the local minimiser — and that its
//! run ends by itself: the line search fails or the decrease stalls. Generic: it knows nothing
//! of hulls.

/// Armijo constant c₁ of the weak-Wolfe line search.
const ARMIJO: f64 = 1e-4;
/// Curvature constant c₂ of the weak-Wolfe line search (Lewis & Overton use ½).
const CURVATURE: f64 = 0.5;
/// Bracketing steps of one line search before it gives up.
const LINE_SEARCH_STEPS: usize = 50;
/// The run stops after this many consecutive iterations that lower f by less than `ftol`
/// (relative).
const STALL_ITERATIONS: usize = 4;

/// An objective with its gradient: `None` outside its domain (treated as +∞).
pub(crate) type ValueGradient<'a> = dyn Fn(&[f64]) -> Option<(f64, Vec<f64>)> + Sync + 'a;

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stop {
    /// The gradient vanished (a smooth stationary point).
    Gradient,
    /// The decrease stalled below the tolerance.
    Stalled,
    /// The line search found no step (at a kink: the local minimiser to the precision reached).
    LineSearch,
    /// Out of iterations.
    Budget,
}

/// The result of a run.
pub(crate) struct Run {
    /// The best point.
    pub x: Vec<f64>,
    /// f at `x`.
    pub f: f64,
    /// Function-and-gradient evaluations used.
    pub evals: usize,
    /// Why it stopped.
    pub stop: Stop,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Minimises `fg` (value and gradient; `None` outside the domain, treated as +∞) from `x0`, with at
/// most `max_evals` evaluations; stops when `STALL_ITERATIONS` iterations in a row lower f by less
/// than `ftol`·|f|.
pub(crate) fn minimise(fg: &ValueGradient<'_>, x0: &[f64], max_evals: usize, ftol: f64) -> Run {
    let n = x0.len();
    let mut evals = 1;
    let Some((mut f, mut g)) = fg(x0) else {
        return Run { x: x0.to_vec(), f: f64::INFINITY, evals, stop: Stop::LineSearch };
    };
    let mut x = x0.to_vec();
    // Inverse Hessian approximation, scaled after the first step (Nocedal & Wright eq. 6.20).
    let mut h = vec![0.0; n * n];
    (0..n).for_each(|i| h[i * n + i] = 1.0 / dot(&g, &g).sqrt().max(f64::MIN_POSITIVE));
    let mut first = true;
    let mut stalled = 0;
    loop {
        if dot(&g, &g).sqrt() <= f64::EPSILON * f.abs().max(1.0) {
            return Run { x, f, evals, stop: Stop::Gradient };
        }
        let mut dir: Vec<f64> = (0..n).map(|i| -(0..n).map(|j| h[i * n + j] * g[j]).sum::<f64>()).collect();
        let mut slope = dot(&g, &dir);
        if !(slope < 0.0) {
            // Lost positive definiteness in round-off: restart along the steepest descent.
            h.iter_mut().enumerate().for_each(|(k, v)| *v = if k % (n + 1) == 0 { 1.0 } else { 0.0 });
            dir = g.iter().map(|v| -v).collect();
            slope = -dot(&g, &g);
        }
        let Some((t, xn, fnew, gn, used)) = weak_wolfe(fg, &x, f, slope, &dir, max_evals.saturating_sub(evals)) else {
            return Run { x, f, evals: evals + LINE_SEARCH_STEPS.min(max_evals.saturating_sub(evals)), stop: Stop::LineSearch };
        };
        evals += used;
        let s: Vec<f64> = dir.iter().map(|d| t * d).collect();
        let y: Vec<f64> = gn.iter().zip(&g).map(|(a, b)| a - b).collect();
        let sy = dot(&s, &y);
        if sy > 0.0 {
            if first {
                let scale = sy / dot(&y, &y);
                h.iter_mut().enumerate().for_each(|(k, v)| *v = if k % (n + 1) == 0 { scale } else { 0.0 });
                first = false;
            }
            bfgs_update(&mut h, &s, &y, sy);
        }
        let decrease = f - fnew;
        (x, f, g) = (xn, fnew, gn);
        stalled = if decrease <= ftol * f.abs().max(f64::MIN_POSITIVE) { stalled + 1 } else { 0 };
        if stalled >= STALL_ITERATIONS {
            return Run { x, f, evals, stop: Stop::Stalled };
        }
        if evals >= max_evals {
            return Run { x, f, evals, stop: Stop::Budget };
        }
    }
}

/// H ← (I − ρsyᵀ) H (I − ρysᵀ) + ρssᵀ, ρ = 1/sᵀy.
fn bfgs_update(h: &mut [f64], s: &[f64], y: &[f64], sy: f64) {
    let n = s.len();
    let rho = 1.0 / sy;
    let hy: Vec<f64> = (0..n).map(|i| (0..n).map(|j| h[i * n + j] * y[j]).sum()).collect();
    let yhy = dot(y, &hy);
    for i in 0..n {
        for j in 0..n {
            h[i * n + j] += -rho * (hy[i] * s[j] + s[i] * hy[j]) + (rho * rho * yhy + rho) * s[i] * s[j];
        }
    }
}

/// A step t > 0 along `dir` with f(x + t·dir) ≤ f + c₁·t·slope (Armijo) and
/// ∇f(x + t·dir)·dir ≥ c₂·slope (weak Wolfe), by doubling and bisection (Lewis & Overton,
/// Algorithm 2.1); `None` when none is found within `LINE_SEARCH_STEPS` or `budget` evaluations.
#[allow(clippy::type_complexity)]
fn weak_wolfe(
    fg: &ValueGradient<'_>,
    x: &[f64],
    f: f64,
    slope: f64,
    dir: &[f64],
    budget: usize,
) -> Option<(f64, Vec<f64>, f64, Vec<f64>, usize)> {
    let (mut lo, mut hi, mut t) = (0.0f64, f64::INFINITY, 1.0f64);
    let mut best: Option<(f64, Vec<f64>, f64, Vec<f64>)> = None;
    let mut used = 0;
    while used < LINE_SEARCH_STEPS.min(budget) {
        used += 1;
        let xt: Vec<f64> = x.iter().zip(dir).map(|(a, d)| a + t * d).collect();
        match fg(&xt) {
            Some((ft, gt)) if ft <= f + ARMIJO * t * slope => {
                if dot(&gt, dir) >= CURVATURE * slope {
                    return Some((t, xt, ft, gt, used));
                }
                if best.as_ref().is_none_or(|b| ft < b.2) {
                    best = Some((t, xt, ft, gt));
                }
                lo = t;
            }
            _ => hi = t,
        }
        t = if hi.is_finite() { 0.5 * (lo + hi) } else { 2.0 * lo.max(t) };
        if hi.is_finite() && hi - lo <= f64::EPSILON * hi {
            break;
        }
    }
    // At a kink the curvature condition may never hold; a sufficient decrease is still progress.
    best.map(|(t, xt, ft, gt)| (t, xt, ft, gt, used))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimises_rosenbrock_and_a_nonsmooth_max() {
        let rosen = |x: &[f64]| {
            let f = (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
            let g = vec![-2.0 * (1.0 - x[0]) - 400.0 * x[0] * (x[1] - x[0] * x[0]), 200.0 * (x[1] - x[0] * x[0])];
            Some((f, g))
        };
        let r = minimise(&rosen, &[-1.2, 1.0], 2000, 1e-16);
        assert!(r.f < 1e-12 && (r.x[0] - 1.0).abs() < 1e-5, "{:?} {:e} {:?}", r.x, r.f, r.stop);
        // f = max(|x₀|, 2|x₁|) + (x₀ − x₁)²/10: minimum 0 at the origin, a kink there.
        let kink = |x: &[f64]| {
            let (a, b) = (x[0].abs(), 2.0 * x[1].abs());
            let q = (x[0] - x[1]) / 5.0;
            let (f, mut g) = if a >= b { (a, vec![x[0].signum(), 0.0]) } else { (b, vec![0.0, 2.0 * x[1].signum()]) };
            g[0] += q;
            g[1] -= q;
            Some((f + (x[0] - x[1]).powi(2) / 10.0, g))
        };
        let r = minimise(&kink, &[0.7, -0.4], 4000, 0.0);
        assert!(r.f < 1e-6, "{:?} {:e} {:?}", r.x, r.f, r.stop);
    }
}
