//! Polytopic (TP) systems: vertex matrices (A_r, B_r, C_r), r = 1…R.

use crate::error::{LmiError, Result};
use faer::Mat;
use tp_core::TpModel;

/// Relative tolerance below which two vertices' input matrices count as the same
/// ([`PolytopicSystem::input_classes`]): a few hundred ulps of the largest entry, far below any
/// modelled difference and above the rounding a TP transform leaves (the wing's three classes of
/// eight are found: tests/wing_pipeline.rs counts the blocks that are left).
pub const SAME_INPUT_TOL: f64 = 1e-12;

/// The vertex systems of a polytopic model ẋ = Σ w_r(p)(A_r x + B_r u), y = Σ w_r(p) C_r x.
#[derive(Clone, Debug)]
pub struct PolytopicSystem {
    a: Vec<Mat<f64>>,
    b: Vec<Mat<f64>>,
    c: Vec<Mat<f64>>,
}

fn check(what: &str, ms: &[Mat<f64>], r: usize, c: usize) -> Result<()> {
    for (k, m) in ms.iter().enumerate() {
        if m.nrows() != r || m.ncols() != c {
            return Err(LmiError::shape(format!("{what}[{k}]"), format!("{r} × {c}"), format!("{} × {}", m.nrows(), m.ncols())));
        }
        for j in 0..c {
            for i in 0..r {
                if !m[(i, j)].is_finite() {
                    return Err(LmiError::NonFinite { what: format!("{what}[{k}]") });
                }
            }
        }
    }
    Ok(())
}

impl PolytopicSystem {
    /// Vertex systems from per-vertex A (n × n), B (n × m), C (q × n).
    ///
    /// # Errors
    /// [`LmiError::NoVertices`], [`LmiError::Shape`] (including zero states, inputs or outputs),
    /// [`LmiError::NonFinite`].
    pub fn new(a: Vec<Mat<f64>>, b: Vec<Mat<f64>>, c: Vec<Mat<f64>>) -> Result<Self> {
        if a.is_empty() {
            return Err(LmiError::NoVertices);
        }
        let r = a.len();
        if b.len() != r || c.len() != r {
            return Err(LmiError::shape("vertex counts (A, B, C)", r, format!("({}, {}, {})", a.len(), b.len(), c.len())));
        }
        let n = a[0].nrows();
        let m = b[0].ncols();
        let q = c[0].nrows();
        // The designs need a state, an input and an output; Clarabel must never see 0 × 0 blocks.
        for (what, size) in [("states (rows of A)", n), ("inputs (columns of B)", m), ("outputs (rows of C)", q)] {
            if size == 0 {
                return Err(LmiError::shape(format!("number of {what}"), "at least 1", 0));
            }
        }
        check("A", &a, n, n)?;
        check("B", &b, n, m)?;
        check("C", &c, q, n)?;
        Ok(PolytopicSystem { a, b, c })
    }
    /// From a TP model whose S(p) is [A B] (n × (n + m)) or [A B; C D] ((n + q) × (n + m));
    /// `c` supplies a constant C when S(p) holds only [A B].
    ///
    /// # Errors
    /// [`LmiError::Shape`] when the sizes do not fit.
    pub fn from_tp(tp: &TpModel, n: usize, m: usize, c: Option<&Mat<f64>>) -> Result<Self> {
        let (rows, cols) = tp.shape();
        if cols != n + m || rows < n {
            return Err(LmiError::shape("TP model S(p)", format!("{n}(+q) × {}", n + m), format!("{rows} × {cols}")));
        }
        let q = rows - n;
        if q == 0 && c.is_none() {
            return Err(LmiError::shape("output matrix", "C rows in S(p) or a constant C", "neither"));
        }
        let (mut aa, mut bb, mut cc) = (Vec::new(), Vec::new(), Vec::new());
        for v in tp.vertices() {
            aa.push(v.as_ref().submatrix(0, 0, n, n).to_owned());
            bb.push(v.as_ref().submatrix(0, n, n, m).to_owned());
            cc.push(match c {
                Some(c) => c.clone(),
                None => v.as_ref().submatrix(n, 0, q, n).to_owned(),
            });
        }
        Self::new(aa, bb, cc)
    }
    /// Number of vertices R.
    pub fn len(&self) -> usize {
        self.a.len()
    }
    /// Never true (at least one vertex).
    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }
    /// States n.
    pub fn nstates(&self) -> usize {
        self.a[0].nrows()
    }
    /// Inputs m.
    pub fn ninputs(&self) -> usize {
        self.b[0].ncols()
    }
    /// Outputs q.
    pub fn noutputs(&self) -> usize {
        self.c[0].nrows()
    }
    /// A_r.
    pub fn a(&self, r: usize) -> &Mat<f64> {
        &self.a[r]
    }
    /// B_r.
    pub fn b(&self, r: usize) -> &Mat<f64> {
        &self.b[r]
    }
    /// C_r.
    pub fn c(&self, r: usize) -> &Mat<f64> {
        &self.c[r]
    }
    /// A fingerprint of the vertex data: FNV-1a (64 bit) over the sizes (R, n, m, q) and every
    /// entry of A_r, B_r, C_r in vertex order, row by row, as IEEE bits (−0 read as +0). Equal
    /// data in the same vertex order give equal fingerprints on every platform and version; a
    /// reordering of the vertices changes it — which is the point: gains F_r, K_r belong to
    /// their vertex r.
    pub fn fingerprint(&self) -> u64 {
        const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
        const PRIME: u64 = 0x0000_0100_0000_01b3;
        let mut h = OFFSET;
        let mut eat = |x: u64| {
            for b in x.to_le_bytes() {
                h ^= u64::from(b);
                h = h.wrapping_mul(PRIME);
            }
        };
        let (n, m, q) = (self.nstates(), self.ninputs(), self.noutputs());
        for size in [self.len(), n, m, q] {
            eat(size as u64);
        }
        for r in 0..self.len() {
            for mat in [&self.a[r], &self.b[r], &self.c[r]] {
                for i in 0..mat.nrows() {
                    for j in 0..mat.ncols() {
                        let x = mat[(i, j)];
                        eat(if x == 0.0 { 0 } else { x.to_bits() });
                    }
                }
            }
        }
        h
    }

    /// Classes of vertices with the same input matrix: `classes[r] == classes[s]` when
    /// max |B_r − B_s| ≤ [`SAME_INPUT_TOL`] · max(1, max_r |B_r|) (each vertex joins the class of
    /// the first earlier vertex it matches). A TP model whose B(p) does not depend on some
    /// parameters has one class per combination of the vertices of the modes it does depend on
    /// (the wing's 24 vertices: 3 classes of 8, B depends on the airspeed only), up to the
    /// rounding of the transform, which the tolerance absorbs. The decay designs skip the pair
    /// blocks such a pair implies ([`crate::relaxation`]).
    pub fn input_classes(&self) -> Vec<usize> {
        let scale =
            self.b.iter().flat_map(|m| (0..m.ncols()).flat_map(move |j| (0..m.nrows()).map(move |i| m[(i, j)].abs()))).fold(1.0, f64::max);
        let close = |x: &Mat<f64>, y: &Mat<f64>| {
            (0..x.ncols()).all(|j| (0..x.nrows()).all(|i| (x[(i, j)] - y[(i, j)]).abs() <= SAME_INPUT_TOL * scale))
        };
        let mut classes: Vec<usize> = Vec::with_capacity(self.len());
        for r in 0..self.len() {
            let class = (0..r).find(|&s| classes[s] == s && close(&self.b[r], &self.b[s])).unwrap_or(r);
            classes.push(class);
        }
        classes
    }

    /// The dual system (A_rᵀ, C_rᵀ, B_rᵀ): observer design is state feedback on it.
    pub fn dual(&self) -> Self {
        PolytopicSystem {
            a: self.a.iter().map(|m| m.transpose().to_owned()).collect(),
            b: self.c.iter().map(|m| m.transpose().to_owned()).collect(),
            c: self.b.iter().map(|m| m.transpose().to_owned()).collect(),
        }
    }

    /// Seeded random vertex systems for tests and benchmarks: A_r = A₀ + 0.1·N(0,1),
    /// B_r = B₀ + 0.02·N(0,1) around a random nominal (A₀, B₀), and C = [I 0] (q × n).
    ///
    /// A test fixture, not a model of anything: only with the `fixtures` feature.
    #[cfg(feature = "fixtures")]
    pub fn random(seed: u64, vertices: usize, n: usize, m: usize, q: usize) -> Self {
        let mut g = tp_core::rng::SplitMix64::new(seed);
        let a0 = Mat::from_fn(n, n, |_, _| g.normal());
        let b0 = Mat::from_fn(n, m, |_, _| g.normal());
        let c0 = Mat::from_fn(q, n, |i, j| if i == j { 1.0 } else { 0.0 });
        let a = (0..vertices).map(|_| &a0 + Mat::from_fn(n, n, |_, _| 0.1 * g.normal())).collect();
        let b = (0..vertices).map(|_| &b0 + Mat::from_fn(n, m, |_, _| 0.02 * g.normal())).collect();
        PolytopicSystem { a, b, c: vec![c0; vertices] }
    }
}
