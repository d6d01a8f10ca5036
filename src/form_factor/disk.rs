//! The disk approximation (Wallace, Elmquist & Haines 1989): the source seen as
//! a disk of its own area facing the receiver point, the cheap estimate that
//! refinement oracles use.

use crate::geometry::Polygon;
use crate::math::{PI, Real, Vec3};

/// F ≈ A_j cosθ_i cosθ_j / (π r² + A_j) from the point `x` with unit normal `n`
/// to `source`, measured to the source's centroid.
///
/// Neutral value: 0 when either cosine is not positive (behind or edge-on).
/// At zero distance the formula stays finite (→ cosθ_i cosθ_j).
#[inline]
pub fn point_to_polygon(x: Vec3, n: Vec3, source: &Polygon) -> Real {
    let area = source.area();
    let d = source.centroid() - x;
    let r2 = d.length_squared();
    if r2 == 0.0 {
        return 0.0;
    }
    let inv_r = 1.0 / r2.sqrt();
    let cos_i = n.dot(d) * inv_r;
    let cos_j = -source.normal().dot(d) * inv_r;
    if cos_i <= 0.0 || cos_j <= 0.0 {
        return 0.0;
    }
    area * cos_i * cos_j / (PI * r2 + area)
}
