//! Integral action: vertex systems extended with integrators of chosen outputs, so that a design
//! on them tracks set-points (Franklin, Powell & Emami-Naeini, *Feedback Control of Dynamic
//! Systems*, §7.10; for TP models, the same augmentation at every vertex).
//!
//! ```text
//! ξ̇ = r − C_i x,     A_r ↦ [A_r 0; −C_i 0],   B_r ↦ [B_r; 0],   C_r ↦ [C_r 0; 0 I]
//! ```
//! (the controller knows ξ, so it is measured). A gain of the extended system splits into
//! u = −F_x x − F_i ξ ([`IntegralGains::split`]); at any equilibrium of the loop ξ̇ = 0, so
//! C_i x = r whatever the observer's bias.

use crate::error::{LmiError, Result};
use crate::system::PolytopicSystem;
use faer::{Mat, MatRef};

/// The vertex systems with k integrators ξ̇ = r − C_i x (C_i: k × n).
///
/// # Errors
/// [`LmiError::Shape`] when C_i does not have n columns or has no row; [`LmiError::NonFinite`].
pub fn with_integrators(sys: &PolytopicSystem, ci: MatRef<'_, f64>) -> Result<PolytopicSystem> {
    let (n, m, q) = (sys.nstates(), sys.ninputs(), sys.noutputs());
    let k = ci.nrows();
    if ci.ncols() != n || k == 0 {
        return Err(LmiError::shape("integrated outputs C_i (k × n, k ≥ 1)", format!("k × {n}"), format!("{k} × {}", ci.ncols())));
    }
    if (0..k).any(|i| (0..n).any(|j| !ci[(i, j)].is_finite())) {
        return Err(LmiError::NonFinite { what: "integrated outputs C_i".into() });
    }
    let a = (0..sys.len())
        .map(|r| {
            Mat::from_fn(n + k, n + k, |i, j| match (i < n, j < n) {
                (true, true) => sys.a(r)[(i, j)],
                (false, true) => -ci[(i - n, j)],
                _ => 0.0,
            })
        })
        .collect();
    let b = (0..sys.len()).map(|r| Mat::from_fn(n + k, m, |i, j| if i < n { sys.b(r)[(i, j)] } else { 0.0 })).collect();
    let c = (0..sys.len())
        .map(|r| {
            Mat::from_fn(q + k, n + k, |i, j| match (i < q, j < n) {
                (true, true) => sys.c(r)[(i, j)],
                (false, false) => f64::from(u8::from(i - q == j - n)),
                _ => 0.0,
            })
        })
        .collect();
    PolytopicSystem::new(a, b, c)
}

/// The gains of an extended design, split: u = −F_x x − F_i ξ.
#[derive(Clone, Debug, PartialEq)]
pub struct IntegralGains {
    /// F_x,r (m × n).
    pub state: Vec<Mat<f64>>,
    /// F_i,r (m × k).
    pub integral: Vec<Mat<f64>>,
}

impl IntegralGains {
    /// Splits gains F_r (m × (n + k)) of the extended system after the first n columns.
    ///
    /// # Errors
    /// [`LmiError::Shape`] when a gain has no more than n columns.
    pub fn split(gains: &[Mat<f64>], n: usize) -> Result<Self> {
        if let Some(g) = gains.iter().find(|g| g.ncols() <= n) {
            return Err(LmiError::shape("extended gains (m × (n + k), k ≥ 1)", format!("more than {n} columns"), g.ncols().to_string()));
        }
        Ok(IntegralGains {
            state: gains.iter().map(|g| g.subcols(0, n).to_owned()).collect(),
            integral: gains.iter().map(|g| g.subcols(n, g.ncols() - n).to_owned()).collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scalar_plant_gets_its_integrator_and_the_gains_split() {
        // ẋ = −x + u, y = x, integrating y: A = [−1 0; −1 0], B = [1; 0], C = [1 0; 0 1].
        let one = |v: f64| Mat::from_fn(1, 1, |_, _| v);
        let sys = PolytopicSystem::new(vec![one(-1.0)], vec![one(1.0)], vec![one(1.0)]).unwrap();
        let aug = with_integrators(&sys, one(1.0).as_ref()).unwrap();
        let a = aug.a(0);
        assert_eq!([a[(0, 0)], a[(0, 1)], a[(1, 0)], a[(1, 1)]], [-1.0, 0.0, -1.0, 0.0]);
        assert_eq!((aug.b(0)[(0, 0)], aug.b(0)[(1, 0)]), (1.0, 0.0));
        let c = aug.c(0);
        assert_eq!([c[(0, 0)], c[(0, 1)], c[(1, 0)], c[(1, 1)]], [1.0, 0.0, 0.0, 1.0]);
        // u = −2x − 3ξ splits into F_x = 2 and F_i = 3.
        let g = IntegralGains::split(&[Mat::from_fn(1, 2, |_, j| [2.0, 3.0][j])], 1).unwrap();
        assert_eq!((g.state[0][(0, 0)], g.integral[0][(0, 0)]), (2.0, 3.0));
        assert!(IntegralGains::split(&[one(1.0)], 1).is_err());
        assert!(with_integrators(&sys, Mat::<f64>::zeros(1, 2).as_ref()).is_err());
    }
}
