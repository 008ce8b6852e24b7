//! Samples the user already has as a model: TP Tool's `hosvd_lpv` workflow, where the sampled
//! tensor of Step 1 is given instead of S(p).

use crate::error::{CoreError, ModelError, Result};
use crate::{Grid, QlpvModel};

/// S(p) known only on the grid: `data` in C order over (i₁, …, i_N, row, col). Evaluating it at
/// a point that is not a grid point is a model error (a table has no values between its nodes),
/// so every step of the transformation that stays on the grid works on it unchanged.
#[derive(Clone, Debug)]
pub struct SampleTable {
    grid: Grid,
    shape: (usize, usize),
    data: Vec<f64>,
}

/// How far (relative to the axis' width) a coordinate may be from a grid point and still be
/// read as that point: grid points are computed, and a parameter passed through another
/// language may have been rounded on the way.
const NODE_RTOL: f64 = 1e-12;

impl SampleTable {
    /// The table of `data` on `grid` with `shape` = (rows, cols).
    ///
    /// # Errors
    /// [`CoreError::Shape`] when `data` does not have grid points × rows × cols entries;
    /// [`CoreError::NonFiniteSample`] naming the grid point of the first NaN or Inf.
    pub fn new(grid: Grid, shape: (usize, usize), data: Vec<f64>) -> Result<Self> {
        let e = shape.0 * shape.1;
        let expect = grid.num_points() * e;
        if data.len() != expect || e == 0 {
            return Err(CoreError::shape(
                format!("samples on a {:?} grid of {}×{} matrices", grid.sizes(), shape.0, shape.1),
                expect,
                data.len(),
            ));
        }
        let table = SampleTable { grid, shape, data };
        if let Some(k) = table.data.iter().position(|v| !v.is_finite()) {
            let point = table.point(k / e);
            return Err(CoreError::NonFiniteSample { point, row: (k % e) / shape.1, col: k % shape.1, value: table.data[k] });
        }
        Ok(table)
    }
    /// The grid the samples are on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }
    /// The grid point with linear (C order) index `flat`.
    fn point(&self, mut flat: usize) -> Vec<f64> {
        let sizes = self.grid.sizes();
        let mut p = vec![0.0; sizes.len()];
        for k in (0..sizes.len()).rev() {
            p[k] = self.grid.axis(k).points()[flat % sizes[k]];
            flat /= sizes[k];
        }
        p
    }
    /// The linear index of the grid point p, or why p is not one.
    fn index(&self, p: &[f64]) -> std::result::Result<usize, String> {
        let mut flat = 0;
        for (k, &x) in p.iter().enumerate() {
            let axis = self.grid.axis(k);
            let pts = axis.points();
            let tol = NODE_RTOL * (pts[pts.len() - 1] - pts[0]);
            let i = pts.partition_point(|&g| g < x - tol);
            if i == pts.len() || (pts[i] - x).abs() > tol {
                return Err(format!("parameter {k} = {x} is not a grid point: a sample table has values only on its grid"));
            }
            flat = flat * pts.len() + i;
        }
        Ok(flat)
    }
}

impl QlpvModel for SampleTable {
    fn nparams(&self) -> usize {
        self.grid.dim()
    }
    fn shape(&self) -> (usize, usize) {
        self.shape
    }
    fn eval(&self, p: &[f64], out: &mut [f64]) -> std::result::Result<(), ModelError> {
        let e = self.shape.0 * self.shape.1;
        let i = self.index(p)?;
        out.copy_from_slice(&self.data[i * e..(i + 1) * e]);
        Ok(())
    }
}
