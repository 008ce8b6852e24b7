//! Diagonal state scaling of vertex systems, so that Clarabel sees well-scaled LMIs.
//!
//! Interior-point solvers judge feasibility and infeasibility to a tolerance relative to the
//! problem's numbers. Vertex systems whose states have very different units (the wing's h in
//! metres beside α̇ in rad/s, with stiffness rows of order 10³) or a decay rate that asks for a
//! Lyapunov matrix spanning many decades give LMIs on which Clarabel can return a wrong
//! infeasibility certificate. A change of coordinates
//!
//! ```text
//! x = D x̃,  u = s_u ũ,  y = s_y ỹ     (D diagonal; D, s_u, s_y powers of two)
//! Ã_r = D⁻¹ A_r D,  B̃_r = D⁻¹ B_r s_u,  C̃_r = C_r D / s_y
//! ```
//! changes none of the answers: X = D X̃ D, M_r = s_u M̃_r D (so F_r = s_u F̃_r D⁻¹), every LMI
//! block is congruent to its scaled twin, and the bounds map exactly (‖u‖ = s_u ‖ũ‖, the
//! normalisation φ² I ⪯ X becomes φ² D⁻² ⪯ X̃). Powers of two make every product with D exact
//! in floating point, so the scaled problem is the original one, not an approximation of it.
//!
//! Two scalings are offered: [`StateScaling::equilibrate`] balances the vertex data (Osborne's
//! iteration in radix 2, as LAPACK's `gebal`, on [Σ|A_r| Σ|B_r|]); and
//! [`StateScaling::from_lyapunov`] takes the coordinates in which a known Lyapunov matrix has a
//! unit diagonal (used as a continuation: the X of a solved lower rate scales the next solve).

use crate::system::PolytopicSystem;
use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};

/// How the theorems scale the vertex systems before solving.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub enum Scaling {
    /// Equilibrate the vertex data; after a doubtful verdict or an infeasibility certificate,
    /// rescale from the Lyapunov matrix of a solved lower rate and solve once more (default).
    #[default]
    Auto,
    /// Solve the data as given.
    Off,
    /// This scaling, as given.
    Given(StateScaling),
}

/// x = D x̃, u = s_u ũ, y = s_y ỹ with D = diag(`state`), s_u = `input`, s_y = `output`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateScaling {
    /// The diagonal of D (powers of two).
    pub state: Vec<f64>,
    /// s_u (a power of two).
    pub input: f64,
    /// s_y (a power of two).
    pub output: f64,
}

/// The power of two nearest to `v` on a log scale (1 for zero, NaN or Inf).
fn pow2(v: f64) -> f64 {
    if v.is_finite() && v > 0.0 { 2f64.powi(v.log2().round() as i32) } else { 1.0 }
}

/// Osborne's balancing stops when a sweep improves no row/column pair by more than this share.
const BALANCE_GAIN: f64 = 0.95;
/// Sweeps of the balancing iteration at most (it converges in a handful).
const BALANCE_SWEEPS: usize = 64;
/// No state is scaled by more than 2^±60 (beyond that the data is degenerate, not badly scaled).
const MAX_EXPONENT: i32 = 60;

impl StateScaling {
    /// No scaling (D = I, s_u = s_y = 1).
    pub fn identity(n: usize) -> Self {
        StateScaling { state: vec![1.0; n], input: 1.0, output: 1.0 }
    }

    /// Whether this is the identity.
    pub fn is_identity(&self) -> bool {
        self.state.iter().all(|&d| d == 1.0) && self.input == 1.0 && self.output == 1.0
    }

    /// Balances the data that the state-feedback LMIs see: D from Osborne's iteration (radix 2)
    /// on [Σ|A_r| Σ|B_r|] over the state indices, then s_u that brings the Frobenius norm of
    /// Σ|B̃_r| to that of Σ|Ã_r| (skipped when zero). C is left out (it enters only an output
    /// bound), and s_y = 1. For an observer, the theorems equilibrate the dual system, whose B is
    /// Cᵀ.
    pub fn equilibrate(sys: &PolytopicSystem) -> Self {
        let (n, m) = (sys.nstates(), sys.ninputs());
        let sum_abs = |rows: usize, cols: usize, get: fn(&PolytopicSystem, usize) -> &Mat<f64>| {
            Mat::from_fn(rows, cols, |i, j| (0..sys.len()).map(|r| get(sys, r)[(i, j)].abs()).sum::<f64>())
        };
        let a = sum_abs(n, n, PolytopicSystem::a);
        let b = sum_abs(n, m, PolytopicSystem::b);
        let mut d = vec![1.0f64; n];
        for _ in 0..BALANCE_SWEEPS {
            let mut changed = false;
            for i in 0..n {
                // Column i of [Ã; C̃] and row i of [Ã B̃], off the diagonal, in the current scaling.
                let col: f64 = (0..n).filter(|&j| j != i).map(|j| a[(j, i)] * d[i] / d[j]).sum::<f64>();
                let row: f64 = (0..n).filter(|&j| j != i).map(|j| a[(i, j)] * d[j] / d[i]).sum::<f64>()
                    + (0..m).map(|k| b[(i, k)] / d[i]).sum::<f64>();
                if !(col > 0.0 && row > 0.0 && col.is_finite() && row.is_finite()) {
                    continue;
                }
                let f = pow2((row / col).sqrt());
                let exponent = (d[i] * f).log2().round() as i32;
                if f != 1.0 && col * f + row / f < BALANCE_GAIN * (col + row) && exponent.abs() <= MAX_EXPONENT {
                    d[i] *= f;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        let fro = |m: &Mat<f64>, s: &dyn Fn(usize, usize) -> f64| {
            (0..m.nrows()).flat_map(|i| (0..m.ncols()).map(move |j| (i, j))).map(|(i, j)| (m[(i, j)] * s(i, j)).powi(2)).sum::<f64>().sqrt()
        };
        let na = fro(&a, &|i, j| d[j] / d[i]);
        let nb = fro(&b, &|i, _| 1.0 / d[i]);
        let input = if nb > 0.0 && na > 0.0 { pow2(na / nb) } else { 1.0 };
        StateScaling { state: d, input, output: 1.0 }
    }

    /// The coordinates in which a Lyapunov matrix X (of the unscaled system, X ≻ 0) has a unit
    /// diagonal, rounded to powers of two: dᵢ = 2^round(log₂ √Xᵢᵢ). Input and output factors are
    /// taken from `io` (usually the equilibration's).
    pub fn from_lyapunov(x: MatRef<'_, f64>, io: &StateScaling) -> Self {
        let mut state: Vec<f64> = (0..x.nrows()).map(|i| pow2(x[(i, i)].sqrt())).collect();
        // Keep the overall size of D near 1 (a common factor only rescales X).
        let mean = state.iter().map(|d| d.log2()).sum::<f64>() / state.len().max(1) as f64;
        let shift = 2f64.powi(-(mean.round() as i32));
        for d in &mut state {
            *d *= shift;
        }
        StateScaling { state, input: io.input, output: io.output }
    }

    /// The scaled system (Ã_r, B̃_r, C̃_r).
    ///
    /// # Errors
    /// [`crate::LmiError::Shape`] when the scaling does not have the system's state count, and
    /// [`crate::LmiError::NonFinite`] when a factor is not a positive finite number or the
    /// scaled data overflows.
    pub fn apply(&self, sys: &PolytopicSystem) -> crate::Result<PolytopicSystem> {
        if self.state.len() != sys.nstates() {
            return Err(crate::LmiError::Shape {
                what: "state scaling".into(),
                expected: sys.nstates().to_string(),
                found: self.state.len().to_string(),
            });
        }
        if !self.state.iter().chain([&self.input, &self.output]).all(|v| v.is_finite() && *v > 0.0) {
            return Err(crate::LmiError::NonFinite { what: "state scaling (factors must be positive and finite)".into() });
        }
        let d = &self.state;
        let (n, m, q) = (sys.nstates(), sys.ninputs(), sys.noutputs());
        let a = (0..sys.len()).map(|r| Mat::from_fn(n, n, |i, j| sys.a(r)[(i, j)] * d[j] / d[i])).collect();
        let b = (0..sys.len()).map(|r| Mat::from_fn(n, m, |i, j| sys.b(r)[(i, j)] * self.input / d[i])).collect();
        let c = (0..sys.len()).map(|r| Mat::from_fn(q, n, |i, j| sys.c(r)[(i, j)] * d[j] / self.output)).collect();
        PolytopicSystem::new(a, b, c)
    }

    /// X = D X̃ D.
    pub fn unscale_lyapunov(&self, xs: MatRef<'_, f64>) -> Mat<f64> {
        let d = &self.state;
        Mat::from_fn(xs.nrows(), xs.ncols(), |i, j| d[i] * xs[(i, j)] * d[j])
    }

    /// M = s_u M̃ D.
    pub fn unscale_m(&self, ms: MatRef<'_, f64>) -> Mat<f64> {
        Mat::from_fn(ms.nrows(), ms.ncols(), |i, j| self.input * ms[(i, j)] * self.state[j])
    }
}
