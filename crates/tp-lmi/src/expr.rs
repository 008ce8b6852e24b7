//! Affine matrix expressions F(x) = F₀ + Σᵢ xᵢ Fᵢ in the scalar decision variables xᵢ.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};

/// A symmetric matrix variable X = Xᵀ (n × n); it owns n(n+1)/2 scalars, upper triangle in svec
/// order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SymVar {
    pub(crate) offset: usize,
    pub(crate) n: usize,
}

/// A full matrix variable (rows × cols); row-major scalars.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MatVar {
    pub(crate) offset: usize,
    pub(crate) rows: usize,
    pub(crate) cols: usize,
}

/// A scalar variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ScalarVar {
    pub(crate) index: usize,
}

impl SymVar {
    /// Size n.
    pub fn dim(&self) -> usize {
        self.n
    }
    /// The value of X in a solution vector.
    pub fn value(&self, x: &[f64]) -> Mat<f64> {
        Mat::from_fn(self.n, self.n, |i, j| {
            let (r, c) = if i <= j { (i, j) } else { (j, i) };
            x[self.offset + crate::svec::svec_index(r, c)]
        })
    }
    /// Writes X (its upper triangle) into a point vector.
    pub(crate) fn set(&self, x: &mut [f64], v: MatRef<'_, f64>) {
        for j in 0..self.n {
            for i in 0..=j {
                x[self.offset + crate::svec::svec_index(i, j)] = v[(i, j)];
            }
        }
    }
}

impl MatVar {
    /// (rows, cols).
    pub fn dims(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
    /// The value in a solution vector.
    pub fn value(&self, x: &[f64]) -> Mat<f64> {
        Mat::from_fn(self.rows, self.cols, |i, j| x[self.offset + i * self.cols + j])
    }
    /// Writes the matrix into a point vector.
    pub(crate) fn set(&self, x: &mut [f64], v: MatRef<'_, f64>) {
        for i in 0..self.rows {
            for j in 0..self.cols {
                x[self.offset + i * self.cols + j] = v[(i, j)];
            }
        }
    }
}

impl ScalarVar {
    /// The value in a solution vector.
    pub fn value(&self, x: &[f64]) -> f64 {
        x[self.index]
    }
}

/// F(x) = F₀ + Σᵢ xᵢ Fᵢ with dense coefficient matrices; `terms` is sorted by variable index.
#[derive(Clone, Debug)]
pub struct Expr {
    pub(crate) c0: Mat<f64>,
    pub(crate) terms: Vec<(usize, Mat<f64>)>,
}

fn mm(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut c = Mat::zeros(a.nrows(), b.ncols());
    matmul(c.as_mut(), Accum::Replace, a, b, 1.0, Par::Seq);
    c
}

impl Expr {
    /// The constant matrix F₀ = `m`.
    pub fn constant(m: MatRef<'_, f64>) -> Self {
        Expr { c0: m.to_owned(), terms: Vec::new() }
    }
    /// The zero matrix.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Expr { c0: Mat::zeros(rows, cols), terms: Vec::new() }
    }
    /// The identity times `s`.
    pub fn identity(n: usize, s: f64) -> Self {
        Expr { c0: Mat::from_fn(n, n, |i, j| if i == j { s } else { 0.0 }), terms: Vec::new() }
    }
    /// The symmetric variable X as an expression.
    pub fn sym(v: SymVar) -> Self {
        let n = v.n;
        let mut terms = Vec::with_capacity(crate::svec::svec_len(n));
        for c in 0..n {
            for r in 0..=c {
                let mut f = Mat::zeros(n, n);
                f[(r, c)] = 1.0;
                f[(c, r)] = 1.0;
                terms.push((v.offset + crate::svec::svec_index(r, c), f));
            }
        }
        terms.sort_by_key(|t| t.0);
        Expr { c0: Mat::zeros(n, n), terms }
    }
    /// The full variable M as an expression.
    pub fn mat(v: MatVar) -> Self {
        let mut terms = Vec::with_capacity(v.rows * v.cols);
        for i in 0..v.rows {
            for j in 0..v.cols {
                let mut f = Mat::zeros(v.rows, v.cols);
                f[(i, j)] = 1.0;
                terms.push((v.offset + i * v.cols + j, f));
            }
        }
        Expr { c0: Mat::zeros(v.rows, v.cols), terms }
    }
    /// s · I (n × n) for a scalar variable s.
    pub fn scalar_identity(v: ScalarVar, n: usize) -> Self {
        Expr { c0: Mat::zeros(n, n), terms: vec![(v.index, Mat::from_fn(n, n, |i, j| if i == j { 1.0 } else { 0.0 }))] }
    }
    /// (rows, cols).
    pub fn dims(&self) -> (usize, usize) {
        (self.c0.nrows(), self.c0.ncols())
    }
    /// A · F(x).
    pub fn lmul(&self, a: MatRef<'_, f64>) -> Self {
        Expr { c0: mm(a, self.c0.as_ref()), terms: self.terms.iter().map(|(i, f)| (*i, mm(a, f.as_ref()))).collect() }
    }
    /// F(x) · B.
    pub fn rmul(&self, b: MatRef<'_, f64>) -> Self {
        Expr { c0: mm(self.c0.as_ref(), b), terms: self.terms.iter().map(|(i, f)| (*i, mm(f.as_ref(), b))).collect() }
    }
    /// F(x)ᵀ.
    pub fn t(&self) -> Self {
        Expr { c0: self.c0.transpose().to_owned(), terms: self.terms.iter().map(|(i, f)| (*i, f.transpose().to_owned())).collect() }
    }
    /// s · F(x).
    pub fn scale(&self, s: f64) -> Self {
        Expr { c0: &self.c0 * faer::Scale(s), terms: self.terms.iter().map(|(i, f)| (*i, f * faer::Scale(s))).collect() }
    }
    /// F(x) + G(x).
    pub fn add(&self, o: &Expr) -> Self {
        assert_eq!(self.dims(), o.dims(), "Expr::add: dimension mismatch");
        let mut terms = Vec::with_capacity(self.terms.len() + o.terms.len());
        let (mut i, mut j) = (0, 0);
        while i < self.terms.len() || j < o.terms.len() {
            match (self.terms.get(i), o.terms.get(j)) {
                (Some(a), Some(b)) if a.0 == b.0 => {
                    terms.push((a.0, &a.1 + &b.1));
                    i += 1;
                    j += 1;
                }
                (Some(a), Some(b)) if a.0 < b.0 => {
                    terms.push(a.clone());
                    i += 1;
                }
                (Some(_), Some(b)) => {
                    terms.push(b.clone());
                    j += 1;
                }
                (Some(a), None) => {
                    terms.push(a.clone());
                    i += 1;
                }
                (None, Some(b)) => {
                    terms.push(b.clone());
                    j += 1;
                }
                (None, None) => unreachable!(),
            }
        }
        Expr { c0: &self.c0 + &o.c0, terms }
    }
    /// F(x) − G(x).
    pub fn sub(&self, o: &Expr) -> Self {
        self.add(&o.scale(-1.0))
    }
    /// F(x) + F(x)ᵀ.
    pub fn plus_t(&self) -> Self {
        self.add(&self.t())
    }
    /// The block matrix [[E₀₀, E₀₁, …], …]; every block row shares its row count and every block
    /// column its column count.
    ///
    /// # Panics
    /// On inconsistent block sizes (a programming error in the caller's LMI).
    pub fn block(rows: &[Vec<Expr>]) -> Self {
        let rh: Vec<usize> = rows.iter().map(|r| r[0].dims().0).collect();
        let cw: Vec<usize> = rows[0].iter().map(|e| e.dims().1).collect();
        let (nr, nc) = (rh.iter().sum::<usize>(), cw.iter().sum::<usize>());
        let mut out = Expr::zeros(nr, nc);
        let mut r0 = 0;
        for (bi, row) in rows.iter().enumerate() {
            let mut c0 = 0;
            assert_eq!(row.len(), cw.len(), "Expr::block: ragged block rows");
            for (bj, e) in row.iter().enumerate() {
                assert_eq!(e.dims(), (rh[bi], cw[bj]), "Expr::block: block ({bi},{bj}) has the wrong size");
                let mut placed = Expr::zeros(nr, nc);
                placed.c0.as_mut().submatrix_mut(r0, c0, rh[bi], cw[bj]).copy_from(&e.c0);
                placed.terms = e
                    .terms
                    .iter()
                    .map(|(i, f)| {
                        let mut g = Mat::zeros(nr, nc);
                        g.as_mut().submatrix_mut(r0, c0, rh[bi], cw[bj]).copy_from(f);
                        (*i, g)
                    })
                    .collect();
                out = out.add(&placed);
                c0 += cw[bj];
            }
            r0 += rh[bi];
        }
        out
    }
    /// tr F(x) as a 1 × 1 expression (F square).
    ///
    /// # Panics
    /// When F is not square (a programming error in the caller's LMI).
    pub fn trace(&self) -> Self {
        let (r, c) = self.dims();
        assert_eq!(r, c, "Expr::trace: square expression expected");
        let tr = |m: &Mat<f64>| Mat::from_fn(1, 1, |_, _| (0..r).map(|i| m[(i, i)]).sum::<f64>());
        Expr { c0: tr(&self.c0), terms: self.terms.iter().map(|(i, f)| (*i, tr(f))).filter(|(_, f)| f[(0, 0)] != 0.0).collect() }
    }
    /// The value F(x) at a solution vector.
    pub fn value(&self, x: &[f64]) -> Mat<f64> {
        let mut v = self.c0.clone();
        for (i, f) in &self.terms {
            v += f * faer::Scale(x[*i]);
        }
        v
    }
}
