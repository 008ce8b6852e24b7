//! Discretisation grids on Ω (paper §3.1, Step 1).

use crate::domain::{Domain, Interval};
use crate::error::{CoreError, Result};
use serde::{Deserialize, Serialize};

/// How the points of one axis are placed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Spacing {
    /// `n` equidistant points with both endpoints (the TP Tool convention).
    Equidistant(usize),
    /// `n` Chebyshev–Lobatto points (cosine-spaced, endpoints included).
    Chebyshev(usize),
    /// Explicit strictly increasing points whose first and last are the interval's end points.
    Custom(Vec<f64>),
}

/// Explicit grid end points may differ from the interval's by this share of its width (rounding
/// of a user's `linspace`); they are then snapped onto the end points.
const GRID_END_TOL: f64 = 1e-12;

/// The points of one grid axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    interval: Interval,
    points: Vec<f64>,
}

impl Axis {
    fn build(axis: usize, interval: Interval, spacing: &Spacing) -> Result<Self> {
        let (a, b) = (interval.lower(), interval.upper());
        let points = match spacing {
            Spacing::Equidistant(n) | Spacing::Chebyshev(n) if *n < 2 => {
                return Err(CoreError::TooFewPoints { axis, points: *n });
            }
            Spacing::Equidistant(n) => {
                let h = (b - a) / (*n - 1) as f64;
                (0..*n).map(|i| if i == n - 1 { b } else { a + h * i as f64 }).collect()
            }
            Spacing::Chebyshev(n) => (0..*n)
                .map(|i| {
                    let t = std::f64::consts::PI * (n - 1 - i) as f64 / (*n - 1) as f64;
                    let x = 0.5 * (a + b) + 0.5 * (b - a) * t.cos();
                    if i == 0 {
                        a
                    } else if i == n - 1 {
                        b
                    } else {
                        x
                    }
                })
                .collect(),
            Spacing::Custom(p) => {
                if p.len() < 2 {
                    return Err(CoreError::TooFewPoints { axis, points: p.len() });
                }
                for (i, &x) in p.iter().enumerate() {
                    if !x.is_finite() || (i > 0 && x <= p[i - 1]) {
                        return Err(CoreError::InvalidGridPoint { axis, index: i, value: x });
                    }
                }
                // The grid's hull is the domain: its end points are the interval's (to rounding),
                // so that no point of Ω is evaluated by extrapolation or silent clamping.
                let tol = GRID_END_TOL * (b - a);
                let last = p[p.len() - 1];
                if (p[0] - a).abs() > tol || (last - b).abs() > tol {
                    return Err(CoreError::GridOutsideDomain { axis, first: p[0], last, lower: a, upper: b });
                }
                let mut q = p.clone();
                q[0] = a;
                let n = q.len();
                q[n - 1] = b;
                q
            }
        };
        Ok(Axis { interval, points })
    }
    /// The grid points g₁ < … < g_M.
    pub fn points(&self) -> &[f64] {
        &self.points
    }
    /// M, the number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }
    /// Never true (an axis has at least two points); present for API symmetry.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
    /// The interval this axis discretises.
    pub fn interval(&self) -> Interval {
        self.interval
    }
    /// The cell containing `x` and the linear-interpolation coefficient: x = (1−t)·g_i + t·g_{i+1}.
    /// `x` must already lie in [g₁, g_M].
    pub(crate) fn locate(&self, x: f64) -> (usize, f64) {
        let p = &self.points;
        let m = p.len();
        let i = match p.binary_search_by(|g| g.partial_cmp(&x).unwrap_or(std::cmp::Ordering::Less)) {
            Ok(i) => i.min(m - 2),
            Err(i) => i.saturating_sub(1).min(m - 2),
        };
        let t = ((x - p[i]) / (p[i + 1] - p[i])).clamp(0.0, 1.0);
        (i, t)
    }
}

/// A hyper-rectangular grid on Ω: one [`Axis`] per parameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    domain: Domain,
    axes: Vec<Axis>,
}

impl Grid {
    /// A grid on `domain` with one spacing per axis.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when the number of spacings differs from N;
    /// [`CoreError::TooFewPoints`], [`CoreError::InvalidGridPoint`], [`CoreError::GridOutsideDomain`].
    pub fn new(domain: &Domain, spacings: &[Spacing]) -> Result<Self> {
        if spacings.len() != domain.dim() {
            return Err(CoreError::shape("grid spacings (one per axis)", domain.dim(), spacings.len()));
        }
        let axes = spacings.iter().enumerate().map(|(k, s)| Axis::build(k, domain.interval(k), s)).collect::<Result<_>>()?;
        Ok(Grid { domain: domain.clone(), axes })
    }
    /// `n[k]` equidistant points with endpoints on every axis (TP Tool's default grid).
    ///
    /// # Example
    /// ```
    /// use tp_core::{Domain, Grid};
    /// let g = Grid::equidistant(&Domain::new(&[(0.0, 1.0)]).unwrap(), &[5]).unwrap();
    /// assert_eq!(g.axis(0).points(), &[0.0, 0.25, 0.5, 0.75, 1.0]);
    /// ```
    pub fn equidistant(domain: &Domain, n: &[usize]) -> Result<Self> {
        let s: Vec<Spacing> = n.iter().map(|&m| Spacing::Equidistant(m)).collect();
        Self::new(domain, &s)
    }
    /// The domain Ω.
    pub fn domain(&self) -> &Domain {
        &self.domain
    }
    /// Number of parameters N.
    pub fn dim(&self) -> usize {
        self.axes.len()
    }
    /// Axis `k`.
    pub fn axis(&self, k: usize) -> &Axis {
        &self.axes[k]
    }
    /// All axes.
    pub fn axes(&self) -> &[Axis] {
        &self.axes
    }
    /// Points per axis (M₁, …, M_N).
    pub fn sizes(&self) -> Vec<usize> {
        self.axes.iter().map(Axis::len).collect()
    }
    /// Total number of grid points ∏ M_k (saturating at `usize::MAX`).
    pub fn num_points(&self) -> usize {
        self.axes.iter().map(Axis::len).fold(1usize, usize::saturating_mul)
    }
}
