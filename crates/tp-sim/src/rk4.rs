//! The classical fixed-step 4th-order Runge–Kutta method for ẋ = f(t, x), allocation free.

use nalgebra::SVector;
use std::ops::{Add, Mul};

/// One RK4 step of size `dt` from (t, x), for any state with vector-space operations (fixed-size
/// nalgebra vectors, pairs of them, …): no allocation.
#[inline]
pub fn rk4_step<X>(f: &mut impl FnMut(f64, &X) -> X, t: f64, x: &X, dt: f64) -> X
where
    X: Copy + Add<Output = X> + Mul<f64, Output = X>,
{
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * dt, &(*x + k1 * (0.5 * dt)));
    let k3 = f(t + 0.5 * dt, &(*x + k2 * (0.5 * dt)));
    let k4 = f(t + dt, &(*x + k3 * dt));
    *x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

/// Integrates from t₀ over `steps` steps, calling `observe(t, x)` at every point (including t₀).
pub fn rk4_integrate<const N: usize>(
    mut f: impl FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t0: f64,
    x0: SVector<f64, N>,
    dt: f64,
    steps: usize,
    mut observe: impl FnMut(f64, &SVector<f64, N>),
) -> SVector<f64, N> {
    let mut x = x0;
    observe(t0, &x);
    for k in 0..steps {
        let t = t0 + k as f64 * dt;
        x = rk4_step(&mut f, t, &x, dt);
        observe(t + dt, &x);
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn fourth_order_convergence_on_a_damped_oscillator() {
        // ẍ + 2ζω ẋ + ω² x = 0, ζ = 0.1, ω = 3: closed-form solution.
        let (z, w) = (0.1f64, 3.0f64);
        let wd = w * (1.0 - z * z).sqrt();
        let exact = |t: f64| (-z * w * t).exp() * ((wd * t).cos() + z * w / wd * (wd * t).sin());
        let exact_v = |t: f64| -(-z * w * t).exp() * (wd * t).sin() * w * w / wd;
        let f = |_t: f64, x: &Vector2<f64>| Vector2::new(x[1], -2.0 * z * w * x[1] - w * w * x[0]);
        let err = |steps: usize| {
            let x = rk4_integrate(f, 0.0, Vector2::new(1.0, 0.0), 2.0 / steps as f64, steps, |_, _| {});
            // Error in the energy norm (both components), which has no accidental zero.
            ((x[0] - exact(2.0)).powi(2) + ((x[1] - exact_v(2.0)) / w).powi(2)).sqrt()
        };
        let (e1, e2, e3) = (err(50), err(100), err(200));
        let (p1, p2) = ((e1 / e2).log2(), (e2 / e3).log2());
        assert!((p1 - 4.0).abs() < 0.15 && (p2 - 4.0).abs() < 0.15, "observed orders {p1}, {p2}");
        // Time-dependent right-hand side: ẋ = cos t, x(0) = 0 → sin t.
        let g = |t: f64, _x: &nalgebra::Vector1<f64>| nalgebra::Vector1::new(t.cos());
        let x = rk4_integrate(g, 0.0, nalgebra::Vector1::new(0.0), 0.01, 300, |_, _| {});
        assert!((x[0] - 3.0f64.sin()).abs() < 1e-9);
    }
}
