//! The disk approximation (Wallace, Elmquist & Haines 1989): the source seen as
//! a disk of its own area facing the receiver point, the cheap estimate that
//! refinement oracles use.

use crate::geometry::Polygon;
use crate::math::{PI, Real, Vec3};

/// F ≈ A_j cosθ_i cosθ_j / (π r² + A_j) from the point `x` with unit normal `n`
/// to `source`, measured to the source's centroid.
///
/// Neutral value: 0 when either cosine is not positive (behind or edge-on), for
/// a zero-area source, and at zero distance (x at the centroid, where the
/// cosines are undefined). Near zero distance the value stays finite
/// (→ cosθ_i cosθ_j). Cost: one evaluation.
#[inline]
pub fn point_to_polygon(x: Vec3, n: Vec3, source: &Polygon) -> Real {
    // One pass over the vertices gives the vector area (area and normal) and the
    // area centroid (for a quad, the area-weighted mean of its two fan triangles).
    let (a2, centroid) = match *source.vertices() {
        [a, b, c] => ((b - a).cross(c - a), (a + b + c) * (1.0 / 3.0)),
        [a, b, c, d] => {
            let t1 = (b - a).cross(c - a);
            let t2 = (c - a).cross(d - a);
            let a2 = t1 + t2;
            let (w1, w2) = (t1.dot(a2), t2.dot(a2));
            let total = w1 + w2;
            let centroid = if total > 0.0 {
                (a + c) * (1.0 / 3.0) + (b * w1 + d * w2) * (1.0 / (3.0 * total))
            } else {
                (a + b + c + d) * 0.25
            };
            (a2, centroid)
        }
        _ => return 0.0,
    };
    let len2 = a2.length();
    let area = 0.5 * len2;
    let d = centroid - x;
    let r2 = d.length_squared();
    if r2 == 0.0 || len2 == 0.0 {
        return 0.0;
    }
    let inv_r = 1.0 / r2.sqrt();
    let cos_i = n.dot(d) * inv_r;
    let cos_j = -a2.dot(d) * inv_r / len2;
    if cos_i <= 0.0 || cos_j <= 0.0 {
        return 0.0;
    }
    area * cos_i * cos_j / (PI * r2 + area)
}

/// The disk estimate between two finite polygons, centroid to centroid:
/// `point_to_polygon(from.centroid(), from.normal(), to)`. Reciprocal only up to
/// the area term of the denominator: A_i F_ij / (A_j F_ji) = (π r² + A_i)/(π r² + A_j).
#[inline]
pub fn polygon_to_polygon(from: &Polygon, to: &Polygon) -> Real {
    point_to_polygon(from.centroid(), from.normal(), to)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn far_field_matches_point_source() {
        // Far away the disk estimate tends to A cosθi cosθj / (π r²).
        let q = Polygon::quad(
            Vec3::new(0.0, 0.0, 100.0),
            Vec3::new(0.0, 1.0, 100.0),
            Vec3::new(1.0, 1.0, 100.0),
            Vec3::new(1.0, 0.0, 100.0),
        );
        let x = Vec3::new(0.5, 0.5, 0.0);
        let f = point_to_polygon(x, Vec3::Z, &q);
        let far = 1.0 / (PI * 100.0 * 100.0);
        assert!((f - far).abs() < 1e-4 * far, "{f} vs {far}");
        assert_eq!(point_to_polygon(x, -Vec3::Z, &q), 0.0);
        assert_eq!(point_to_polygon(x, Vec3::Z, &q.flipped()), 0.0);
        // The inline centroid is the polygon's own, for a trapezoid too.
        let trap = Polygon::quad(
            Vec3::new(0.0, 0.0, 5.0),
            Vec3::new(0.5, 1.0, 5.0),
            Vec3::new(2.0, 1.0, 5.0),
            Vec3::new(3.0, 0.0, 5.0),
        );
        let c = trap.centroid();
        let d = c - x;
        let (a, r2) = (trap.area(), d.length_squared());
        let cos = d.z / r2.sqrt();
        let expect = a * cos * cos / (PI * r2 + a);
        let got = point_to_polygon(x, Vec3::Z, &trap);
        assert!((got - expect).abs() < 1e-14 * expect, "{got} vs {expect}");
    }
}
