//! The svec convention of Clarabel's `PSDTriangleConeT(n)`: the upper triangle column by column,
//! (0,0), (0,1), (1,1), (0,2), (1,2), (2,2), …, with off-diagonal entries scaled by √2, so that
//! ⟨svec X, svec Y⟩ = tr(X Y). The √2 lives only here ([`svec_weight`]; the compiler to Clarabel's
//! cones uses it too).

use faer::{Mat, MatRef};
use std::f64::consts::SQRT_2;

/// Length n(n+1)/2 of the svec of an n × n matrix.
pub fn svec_len(n: usize) -> usize {
    n * (n + 1) / 2
}

/// Index of entry (r, c), r ≤ c, in svec order.
pub fn svec_index(r: usize, c: usize) -> usize {
    debug_assert!(r <= c);
    c * (c + 1) / 2 + r
}

/// The svec weight of entry (r, c): 1 on the diagonal, √2 off it.
pub fn svec_weight(r: usize, c: usize) -> f64 {
    if r == c { 1.0 } else { SQRT_2 }
}

/// svec of a symmetric matrix (its upper triangle is read).
pub fn svec(x: MatRef<'_, f64>) -> Vec<f64> {
    let n = x.nrows();
    let mut v = vec![0.0; svec_len(n)];
    for c in 0..n {
        for r in 0..=c {
            v[svec_index(r, c)] = svec_weight(r, c) * x[(r, c)];
        }
    }
    v
}

/// The symmetric matrix of an svec.
pub fn smat(v: &[f64], n: usize) -> Mat<f64> {
    Mat::from_fn(n, n, |i, j| {
        let (r, c) = if i <= j { (i, j) } else { (j, i) };
        let x = v[svec_index(r, c)];
        x / svec_weight(r, c)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn reference_example() {
        let x = Mat::from_fn(3, 3, |i, j| [[1.0, 2.0, 4.0], [2.0, 3.0, 5.0], [4.0, 5.0, 6.0]][i][j]);
        let v = svec(x.as_ref());
        let s = SQRT_2;
        let expect = [1.0, 2.0 * s, 3.0, 4.0 * s, 5.0 * s, 6.0];
        for (a, b) in v.iter().zip(expect) {
            assert!((a - b).abs() < 1e-15);
        }
        assert_eq!(smat(&v, 3), x);
        // Inner product = trace of the product.
        let y = Mat::from_fn(3, 3, |i, j| (i + j) as f64 + if i == j { 1.0 } else { 0.0 });
        let tr: f64 = (0..3).map(|i| (0..3).map(|k| x[(i, k)] * y[(k, i)]).sum::<f64>()).sum();
        let ip: f64 = svec(x.as_ref()).iter().zip(svec(y.as_ref())).map(|(a, b)| a * b).sum();
        assert!((tr - ip).abs() < 1e-12);
    }
}
