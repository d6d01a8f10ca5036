//! Ray–polygon intersection (Möller & Trumbore 1997), the primitive test under
//! the BVH's queries.

use super::polygon::Polygon;
use crate::math::{Real, Vec3};

/// Where a ray meets a triangle: distance along the direction and barycentrics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    /// Ray parameter: the hit point is origin + t·dir.
    pub t: Real,
    /// Barycentric weight of the triangle's second vertex.
    pub u: Real,
    /// Barycentric weight of the triangle's third vertex.
    pub v: Real,
}

/// Ray (origin, dir) against triangle (a, b, c), two-sided, for t in (t_min, t_max).
#[inline]
pub fn ray_triangle(
    origin: Vec3,
    dir: Vec3,
    a: Vec3,
    b: Vec3,
    c: Vec3,
    t_min: Real,
    t_max: Real,
) -> Option<TriangleHit> {
    ray_triangle_edges(origin, dir, a, b - a, c - a, t_min, t_max)
}

/// [`ray_triangle`] with the edges `e1 = b − a` and `e2 = c − a` precomputed
/// (the BVH stores them); the same arithmetic, so the same bits.
#[inline(always)]
pub fn ray_triangle_edges(
    origin: Vec3,
    dir: Vec3,
    a: Vec3,
    e1: Vec3,
    e2: Vec3,
    t_min: Real,
    t_max: Real,
) -> Option<TriangleHit> {
    // Möller–Trumbore: Cramer's rule on origin + t·dir = a + u·e1 + v·e2.
    let pvec = dir.cross(e2);
    let det = e1.dot(pvec);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv_det = 1.0 / det;
    let tvec = origin - a;
    let u = tvec.dot(pvec) * inv_det;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qvec = tvec.cross(e1);
    let v = dir.dot(qvec) * inv_det;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(qvec) * inv_det;
    (t > t_min && t < t_max).then_some(TriangleHit { t, u, v })
}

/// Ray against a polygon (a quad as the fan (v0, v1, v2), (v0, v2, v3)).
/// Returns the hit and, for a quad, which of the two fan triangles was hit.
#[inline]
pub fn ray_polygon(
    origin: Vec3,
    dir: Vec3,
    poly: &Polygon,
    t_min: Real,
    t_max: Real,
) -> Option<(TriangleHit, u8)> {
    let v = poly.vertices();
    if let Some(h) = ray_triangle(origin, dir, v[0], v[1], v[2], t_min, t_max) {
        return Some((h, 0));
    }
    if v.len() == 4 {
        if let Some(h) = ray_triangle(origin, dir, v[0], v[2], v[3], t_min, t_max) {
            return Some((h, 1));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_square_inside_and_misses_outside() {
        let q = Polygon::quad(
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
        );
        let hit = ray_polygon(Vec3::new(0.2, 0.7, 0.0), Vec3::Z, &q, 0.0, 10.0).unwrap();
        assert!((hit.0.t - 1.0).abs() < 1e-15);
        assert!(ray_polygon(Vec3::new(1.2, 0.7, 0.0), Vec3::Z, &q, 0.0, 10.0).is_none());
        assert!(ray_polygon(Vec3::new(0.2, 0.7, 0.0), Vec3::Z, &q, 0.0, 0.5).is_none());
    }
}
