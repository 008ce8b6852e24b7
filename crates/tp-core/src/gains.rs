//! Vertex gains of a polytopic observer-based controller, in a TP model's vertex order: what an
//! LMI design hands to a simulation (paper eq. 26: u = −F(p) x̂, x̂' = … + K(p)(y − C x̂)).

use crate::error::{CoreError, Result};
use faer::Mat;

/// F_r (m × n) and K_r (n × q) for every vertex r, in the vertex order of the TP model they were
/// designed on.
#[derive(Clone, Debug, PartialEq)]
pub struct Gains {
    controller: Vec<Mat<f64>>,
    observer: Vec<Mat<f64>>,
}

impl Gains {
    /// Checked gains: one F_r and one K_r per vertex, all of one shape, finite, with F's n equal
    /// to K's n.
    ///
    /// # Errors
    /// [`CoreError::Shape`] for counts or shapes that disagree; [`CoreError::NonFiniteInput`].
    pub fn new(controller: Vec<Mat<f64>>, observer: Vec<Mat<f64>>) -> Result<Self> {
        if controller.is_empty() || controller.len() != observer.len() {
            return Err(CoreError::shape("vertex gains (F_r, K_r), one of each per vertex", controller.len(), observer.len()));
        }
        let (m, n) = (controller[0].nrows(), controller[0].ncols());
        let q = observer[0].ncols();
        for (what, stack, rows, cols) in [("F_r", &controller, m, n), ("K_r", &observer, n, q)] {
            for (r, g) in stack.iter().enumerate() {
                if (g.nrows(), g.ncols()) != (rows, cols) {
                    return Err(CoreError::shape(
                        format!("{what} of vertex {r}"),
                        format!("{rows} × {cols}"),
                        format!("{} × {}", g.nrows(), g.ncols()),
                    ));
                }
                for j in 0..cols {
                    for i in 0..rows {
                        if !g[(i, j)].is_finite() {
                            return Err(CoreError::NonFiniteInput {
                                what: if what == "F_r" { "controller gain" } else { "observer gain" },
                                row: i,
                                col: j,
                            });
                        }
                    }
                }
            }
        }
        Ok(Gains { controller, observer })
    }
    /// From nested rows (F_r as m rows of n, K_r as n rows of q).
    ///
    /// # Errors
    /// As [`Gains::new`], and ragged rows.
    pub fn from_rows(controller: &[Vec<Vec<f64>>], observer: &[Vec<Vec<f64>>]) -> Result<Self> {
        let mats = |what: &str, s: &[Vec<Vec<f64>>]| -> Result<Vec<Mat<f64>>> {
            s.iter()
                .enumerate()
                .map(|(r, rows)| {
                    let cols = rows.first().map_or(0, Vec::len);
                    if let Some(bad) = rows.iter().find(|row| row.len() != cols) {
                        return Err(CoreError::shape(format!("columns of every row of {what} {r}"), cols, bad.len()));
                    }
                    Ok(Mat::from_fn(rows.len(), cols, |i, j| rows[i][j]))
                })
                .collect()
        };
        Self::new(mats("F_r", controller)?, mats("K_r", observer)?)
    }
    /// F_r.
    pub fn controller(&self) -> &[Mat<f64>] {
        &self.controller
    }
    /// K_r.
    pub fn observer(&self) -> &[Mat<f64>] {
        &self.observer
    }
    /// Number of vertices R.
    pub fn vertex_count(&self) -> usize {
        self.controller.len()
    }
    /// (n, m, q): states, inputs, measured outputs.
    pub fn sizes(&self) -> (usize, usize, usize) {
        (self.controller[0].ncols(), self.controller[0].nrows(), self.observer[0].ncols())
    }
}
