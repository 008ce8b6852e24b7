//! Polygons with more vertices than the rank, for modes whose samples span a plane (affine
//! dimension 2, like the wing's flow-speed mode, whose weights trace a curve).
//!
//! A simplex (triangle) around a curved set of samples leaves large empty corners; a k-gon whose
//! edges touch the samples hugs them closer, so its vertex systems stay nearer the sampled ones.
//! The polygon is built by corner cutting: start from a tight triangle (the minimal-volume
//! simplex) and, k − 3 times, cut off the corner that removes the most area with a supporting
//! line of the samples (a line through an edge of their convex hull) that crosses exactly the two
//! edges next to that corner. The weights are Wachspress's rational barycentric coordinates
//! (Wachspress, *A Rational Finite Element Basis*, 1975; Floater, Acta Numer. 24, 2015, §3): for
//! x in the convex polygon v₀ … v_{k−1} (counter-clockwise),
//!
//! w̃ᵢ(x) = C(vᵢ₋₁, vᵢ, vᵢ₊₁) · ∏_{j ∉ {i−1, i}} A(x, vⱼ, vⱼ₊₁),  wᵢ = w̃ᵢ / Σⱼ w̃ⱼ,
//!
//! with A and C signed triangle areas: positive inside, sum-normalised, and of linear precision
//! (Σ wᵢ vᵢ = x), so U = W·T holds exactly with T the vertices; on an edge they reduce to linear
//! interpolation between its end points (this product form is the one that stays finite there).

use super::Frame;
use crate::error::{CoreError, Result};
use faer::Mat;

type P = [f64; 2];

fn cross(o: P, a: P, b: P) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// The convex hull of `pts`, counter-clockwise, collinear points dropped (Andrew's monotone chain).
fn convex_hull(pts: &[P]) -> Vec<P> {
    let mut p: Vec<P> = pts.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let mut h: Vec<P> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = h.len();
        let it: Box<dyn Iterator<Item = &P>> = if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in it {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

fn area(poly: &[P]) -> f64 {
    let k = poly.len();
    0.5 * (0..k).map(|i| cross([0.0, 0.0], poly[i], poly[(i + 1) % k])).sum::<f64>()
}

/// Where the line through a, b (direction b − a) meets the segment p → q, as a point.
fn intersect(a: P, b: P, p: P, q: P) -> P {
    let (fp, fq) = (cross(a, b, p), cross(a, b, q));
    let t = fp / (fp - fq);
    [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]
}

/// The polygon cut by the half-plane left of a → b (Sutherland–Hodgman with one line), when the
/// cut removes exactly one corner; the corner's index is returned with it.
fn cut_corner(poly: &[P], a: P, b: P, tol: f64) -> Option<(Vec<P>, usize)> {
    let k = poly.len();
    let outside: Vec<bool> = poly.iter().map(|&v| cross(a, b, v) < -tol).collect();
    let n_out = outside.iter().filter(|&&o| o).count();
    if n_out != 1 {
        return None;
    }
    let c = outside.iter().position(|&o| o)?;
    let (prev, next) = (poly[(c + k - 1) % k], poly[(c + 1) % k]);
    let (p1, p2) = (intersect(a, b, prev, poly[c]), intersect(a, b, poly[c], next));
    let mut out = Vec::with_capacity(k + 1);
    for (i, &v) in poly.iter().enumerate() {
        if i == c {
            out.push(p1);
            out.push(p2);
        } else {
            out.push(v);
        }
    }
    Some((out, c))
}

/// A convex polygon of `k` ≥ 3 vertices (frame coordinates, counter-clockwise) whose edges all
/// touch the samples, from the tight triangle `triangle` by corner cutting.
pub(crate) fn tight_polygon(frame: &Frame, triangle: &Mat<f64>, k: usize) -> Result<Vec<P>> {
    let pts: Vec<P> = (0..frame.len()).map(|i| [frame.q[(i, 0)], frame.q[(i, 1)]]).collect();
    let hull = convex_hull(&pts);
    let mut poly: Vec<P> = (0..3).map(|i| [triangle[(i, 0)], triangle[(i, 1)]]).collect();
    if area(&poly) < 0.0 {
        poly.reverse();
    }
    let tol = POLYGON_TOL * frame.radius;
    while poly.len() < k {
        let best = (0..hull.len())
            .filter_map(|e| {
                let (a, b) = (hull[e], hull[(e + 1) % hull.len()]);
                cut_corner(&poly, a, b, tol).map(|(p, _)| (area(&poly) - area(&p), p))
            })
            .max_by(|x, y| x.0.total_cmp(&y.0));
        match best {
            Some((gain, p)) if gain > tol * tol => poly = p,
            _ => {
                return Err(CoreError::NotConvexifiable {
                    kind: super::HullKind::Polygon(k),
                    reason: format!(
                        "no supporting line of the samples cuts a corner of the {}-gon (their convex hull has {} vertices)",
                        poly.len(),
                        hull.len()
                    ),
                });
            }
        }
    }
    Ok(poly)
}

/// A sample lies outside the polygon (or an edge is degenerate) below this relative size.
const POLYGON_TOL: f64 = 1e-12;

/// Wachspress coordinates (M × k) of the frame's samples in the convex polygon `poly`.
pub(crate) fn wachspress(frame: &Frame, poly: &[P]) -> Mat<f64> {
    let k = poly.len();
    let c: Vec<f64> = (0..k).map(|i| cross(poly[(i + k - 1) % k], poly[i], poly[(i + 1) % k])).collect();
    let mut w = Mat::zeros(frame.len(), k);
    let (mut a, mut wt) = (vec![0.0; k], vec![0.0; k]);
    for s in 0..frame.len() {
        let x = [frame.q[(s, 0)], frame.q[(s, 1)]];
        for (j, aj) in a.iter_mut().enumerate() {
            *aj = cross(x, poly[j], poly[(j + 1) % k]).max(0.0);
        }
        for (i, wi) in wt.iter_mut().enumerate() {
            let before = (i + k - 1) % k;
            *wi = c[i] * (0..k).filter(|&j| j != before && j != i).map(|j| a[j]).product::<f64>();
        }
        let total: f64 = wt.iter().sum();
        for (i, wi) in wt.iter().enumerate() {
            w[(s, i)] = wi / total;
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wachspress_coordinates_reproduce_points_inside_and_on_the_boundary() {
        // A regular pentagon and points inside, on edges and at vertices.
        let poly: Vec<P> = (0..5)
            .map(|i| {
                let t = std::f64::consts::TAU * i as f64 / 5.0;
                [t.cos(), t.sin()]
            })
            .collect();
        let mut q = vec![[0.1, 0.2], [-0.3, 0.1], [0.0, -0.5]];
        q.push([0.5 * (poly[1][0] + poly[2][0]), 0.5 * (poly[1][1] + poly[2][1])]);
        q.push(poly[3]);
        let frame =
            Frame { q: Mat::from_fn(q.len(), 2, |i, j| q[i][j]), s: vec![1.0, 1.0], mu: vec![0.0; 3], z: Mat::zeros(3, 2), radius: 1.0 };
        let w = wachspress(&frame, &poly);
        for (s, x) in q.iter().enumerate() {
            let sum: f64 = (0..5).map(|i| w[(s, i)]).sum();
            let rx: f64 = (0..5).map(|i| w[(s, i)] * poly[i][0]).sum();
            let ry: f64 = (0..5).map(|i| w[(s, i)] * poly[i][1]).sum();
            assert!((sum - 1.0).abs() < 1e-14 && (rx - x[0]).abs() < 1e-14 && (ry - x[1]).abs() < 1e-14, "{s}: {sum} {rx} {ry}");
            assert!((0..5).all(|i| w[(s, i)] >= 0.0));
        }
        // On the edge v₁v₂ only w₁ and w₂ are non-zero (½ each at its midpoint); at v₃ only w₃.
        assert!((w[(3, 1)] - 0.5).abs() < 1e-14 && (w[(3, 2)] - 0.5).abs() < 1e-14);
        assert!((w[(4, 3)] - 1.0).abs() < 1e-14);
    }
}
