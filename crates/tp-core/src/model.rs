//! Parameter-varying system matrices S(p) (paper Definition 6, eq. 6) and their dependency masks.

use crate::error::{CoreError, ModelError, Result};
use serde::{Deserialize, Serialize};

/// A parameter-varying matrix S(p) ∈ R^{rows × cols}, p ∈ R^N: the system matrix
/// `[A(p) B(p); C(p) D(p)]` of a qLPV model (paper eq. 6), or a scalar function (1 × 1), as the
/// friction models are.
///
/// `eval` writes S(p) **row-major** into `out` (`out[i * cols + j] = S(p)[i, j]`). Models must be
/// `Sync`: the sampler evaluates them from several threads.
pub trait QlpvModel: Sync {
    /// Number of parameters N.
    fn nparams(&self) -> usize;
    /// `(rows, cols)` of S(p).
    fn shape(&self) -> (usize, usize);
    /// Writes S(p) into `out` (length rows·cols, row-major).
    ///
    /// # Errors
    /// Any error of the model itself; the sampler wraps it in [`CoreError::Model`] with the point.
    fn eval(&self, p: &[f64], out: &mut [f64]) -> std::result::Result<(), ModelError>;
    /// Evaluates `n = points.len() / N` points stored row-major (`points[i * N + k]`) into `out`
    /// (`n · rows · cols`, point-major). The default loops over [`QlpvModel::eval`]; vectorised
    /// models (numpy callables) override it.
    fn eval_batch(&self, points: &[f64], out: &mut [f64]) -> std::result::Result<(), ModelError> {
        let n = self.nparams();
        let (r, c) = self.shape();
        let e = r * c;
        for (p, o) in points.chunks_exact(n.max(1)).zip(out.chunks_exact_mut(e)) {
            self.eval(p, o)?;
        }
        Ok(())
    }
    /// Which parameters each entry depends on, when the model knows it (TP Tool's `dep`).
    fn dependencies(&self) -> Option<DependencyMask> {
        None
    }
}

impl<M: QlpvModel + ?Sized> QlpvModel for &M {
    fn nparams(&self) -> usize {
        (**self).nparams()
    }
    fn shape(&self) -> (usize, usize) {
        (**self).shape()
    }
    fn eval(&self, p: &[f64], out: &mut [f64]) -> std::result::Result<(), ModelError> {
        (**self).eval(p, out)
    }
    fn eval_batch(&self, points: &[f64], out: &mut [f64]) -> std::result::Result<(), ModelError> {
        (**self).eval_batch(points, out)
    }
    fn dependencies(&self) -> Option<DependencyMask> {
        (**self).dependencies()
    }
}

/// For every entry (i, j) of S(p), the set of parameters it depends on (N ≤ 64).
///
/// An entry that depends on no parameter is constant. The sampler evaluates each entry only on
/// the sub-grid of its own parameters, which is exact and keeps the wing's 102⁴ grid tiny.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct DependencyMask {
    rows: usize,
    cols: usize,
    nparams: usize,
    bits: Vec<u64>,
}

impl DependencyMask {
    /// A mask with no dependency at all (every entry constant).
    pub fn none(rows: usize, cols: usize, nparams: usize) -> Result<Self> {
        if nparams > 64 {
            return Err(CoreError::InvalidSetting { name: "nparams", reason: "a dependency mask supports N ≤ 64".into() });
        }
        Ok(DependencyMask { rows, cols, nparams, bits: vec![0; rows * cols] })
    }
    /// A mask where every entry depends on every parameter (the black-box case).
    pub fn full(rows: usize, cols: usize, nparams: usize) -> Result<Self> {
        let mut m = Self::none(rows, cols, nparams)?;
        let all = if nparams == 64 { u64::MAX } else { (1u64 << nparams) - 1 };
        m.bits.iter_mut().for_each(|b| *b = all);
        Ok(m)
    }
    /// Builds a mask from `f(row, col) -> parameters`.
    ///
    /// # Example
    /// ```
    /// // S(p) = [p0, p0*p1; 1, 0]
    /// let m = tp_core::DependencyMask::from_fn(2, 2, 2, |i, j| match (i, j) {
    ///     (0, 0) => vec![0], (0, 1) => vec![0, 1], _ => vec![] }).unwrap();
    /// assert!(m.depends(0, 1, 1) && !m.depends(1, 0, 0));
    /// ```
    pub fn from_fn(rows: usize, cols: usize, nparams: usize, f: impl Fn(usize, usize) -> Vec<usize>) -> Result<Self> {
        let mut m = Self::none(rows, cols, nparams)?;
        for i in 0..rows {
            for j in 0..cols {
                for k in f(i, j) {
                    m.set(i, j, k)?;
                }
            }
        }
        Ok(m)
    }
    /// Marks entry (i, j) as depending on parameter k.
    pub fn set(&mut self, i: usize, j: usize, k: usize) -> Result<()> {
        if i >= self.rows || j >= self.cols || k >= self.nparams {
            return Err(CoreError::shape(
                "dependency (row, col, param)",
                format!("< ({}, {}, {})", self.rows, self.cols, self.nparams),
                format!("({i}, {j}, {k})"),
            ));
        }
        self.bits[i * self.cols + j] |= 1 << k;
        Ok(())
    }
    /// Marks flat entry `e` (row-major) as depending on parameter k (k < N, unchecked).
    pub(crate) fn mark(&mut self, e: usize, k: usize) {
        self.bits[e] |= 1 << k;
    }
    /// Whether entry (i, j) depends on parameter k.
    pub fn depends(&self, i: usize, j: usize, k: usize) -> bool {
        self.bits[i * self.cols + j] >> k & 1 == 1
    }
    /// The parameter set of flat entry `e` (row-major) as a bit set.
    pub fn entry_bits(&self, e: usize) -> u64 {
        self.bits[e]
    }
    /// `(rows, cols, N)`.
    pub fn dims(&self) -> (usize, usize, usize) {
        (self.rows, self.cols, self.nparams)
    }
}

type EvalFn<'a> = dyn Fn(&[f64], &mut [f64]) -> std::result::Result<(), ModelError> + Sync + 'a;

/// A model given as a Rust closure writing S(p) row-major into a buffer.
///
/// # Example
/// ```
/// use tp_core::{FnModel, QlpvModel};
/// // S(p) = [1, p0; p1, p0*p1]
/// let m = FnModel::new(2, 2, 2, |p, s| { s[0] = 1.0; s[1] = p[0]; s[2] = p[1]; s[3] = p[0] * p[1]; });
/// let mut out = [0.0; 4];
/// m.eval(&[2.0, 3.0], &mut out).unwrap();
/// assert_eq!(out, [1.0, 2.0, 3.0, 6.0]);
/// ```
pub struct FnModel<'a> {
    nparams: usize,
    rows: usize,
    cols: usize,
    f: Box<EvalFn<'a>>,
    mask: Option<DependencyMask>,
}

impl<'a> FnModel<'a> {
    /// An infallible closure model with N = `nparams` and S(p) of `rows × cols`.
    pub fn new(nparams: usize, rows: usize, cols: usize, f: impl Fn(&[f64], &mut [f64]) + Sync + 'a) -> Self {
        Self::fallible(nparams, rows, cols, move |p, s| {
            f(p, s);
            Ok(())
        })
    }
    /// A closure model that can fail (its error is reported with the failing point).
    pub fn fallible(
        nparams: usize,
        rows: usize,
        cols: usize,
        f: impl Fn(&[f64], &mut [f64]) -> std::result::Result<(), ModelError> + Sync + 'a,
    ) -> Self {
        FnModel { nparams, rows, cols, f: Box::new(f), mask: None }
    }
    /// A scalar function f(p) as a 1 × 1 model (friction models, test functions).
    pub fn scalar(nparams: usize, f: impl Fn(&[f64]) -> f64 + Sync + 'a) -> Self {
        Self::new(nparams, 1, 1, move |p, s| s[0] = f(p))
    }
    /// Attaches a known dependency mask.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when the mask's dimensions differ from the model's.
    pub fn with_mask(mut self, mask: DependencyMask) -> Result<Self> {
        if mask.dims() != (self.rows, self.cols, self.nparams) {
            return Err(CoreError::shape(
                "dependency mask (rows, cols, N)",
                format!("{:?}", (self.rows, self.cols, self.nparams)),
                format!("{:?}", mask.dims()),
            ));
        }
        self.mask = Some(mask);
        Ok(self)
    }
}

impl QlpvModel for FnModel<'_> {
    fn nparams(&self) -> usize {
        self.nparams
    }
    fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
    fn eval(&self, p: &[f64], out: &mut [f64]) -> std::result::Result<(), ModelError> {
        (self.f)(p, out)
    }
    fn dependencies(&self) -> Option<DependencyMask> {
        self.mask.clone()
    }
}

/// A model whose dependency mask is replaced (given, detected or removed) without touching
/// its evaluation. `mask: None` forces the black-box streaming path.
pub struct Masked<M> {
    /// The wrapped model.
    pub model: M,
    /// The mask to report.
    pub mask: Option<DependencyMask>,
}

impl<M: QlpvModel> QlpvModel for Masked<M> {
    fn nparams(&self) -> usize {
        self.model.nparams()
    }
    fn shape(&self) -> (usize, usize) {
        self.model.shape()
    }
    fn eval(&self, p: &[f64], out: &mut [f64]) -> std::result::Result<(), ModelError> {
        self.model.eval(p, out)
    }
    fn eval_batch(&self, points: &[f64], out: &mut [f64]) -> std::result::Result<(), ModelError> {
        self.model.eval_batch(points, out)
    }
    fn dependencies(&self) -> Option<DependencyMask> {
        self.mask.clone()
    }
}
