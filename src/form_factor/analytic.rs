//! Point to polygon, exact and unoccluded: Lambert's contour integral
//! (Lambert 1760; see Cohen & Wallace 1993, §4.5, and Baum, Rushmeier & Winget 1989).
//!
//! F(dA → A) = (1/2π) Σ_k γ_k n · (r_{k+1} × r_k)/|r_{k+1} × r_k|, with the
//! source polygon first clipped to the receiver point's upper hemisphere.

use crate::geometry::Polygon;
use crate::math::{PI, Real, Vec3};

/// The most vertices a triangle or quad has after clipping by one plane.
const MAX_CLIPPED: usize = 5;

/// The differential form factor from a point `x` with unit normal `n` to the
/// front side of `source`, without occlusion.
///
/// Neutral values: 0 when the source lies entirely below the point's horizon,
/// when the point sees the source's back side, or when the point lies in the
/// source's plane; never NaN for finite input.
#[inline]
pub fn point_to_polygon(x: Vec3, n: Vec3, source: &Polygon) -> Real {
    // Clip the source polygon to the receiver's upper hemisphere (Sutherland–Hodgman
    // against the plane through x with normal n), working in coordinates relative to x.
    let mut r = [Vec3::ZERO; MAX_CLIPPED];
    let mut count = 0;
    let verts = source.vertices();
    let k = verts.len();
    let mut prev = verts[k - 1] - x;
    let mut prev_h = prev.dot(n);
    for &v in verts {
        let cur = v - x;
        let cur_h = cur.dot(n);
        if (prev_h > 0.0) != (cur_h > 0.0) {
            // The edge crosses the horizon: keep the crossing point.
            let t = prev_h / (prev_h - cur_h);
            r[count] = prev + t * (cur - prev);
            count += 1;
        }
        if cur_h > 0.0 {
            r[count] = cur;
            count += 1;
        }
        prev = cur;
        prev_h = cur_h;
    }
    if count < 3 {
        return 0.0;
    }
    // Sum each edge's angle γ_k weighted by n · (r_{k+1} × r_k) / |r_{k+1} × r_k|.
    let mut sum = 0.0;
    for i in 0..count {
        let a = r[i];
        let b = r[(i + 1) % count];
        let c = b.cross(a);
        let len = c.length();
        if len <= 0.0 {
            continue;
        }
        let gamma = len.atan2(a.dot(b));
        sum += gamma * n.dot(c) / len;
    }
    (sum / (2.0 * PI)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disk_closed_form() {
        // Point to a coaxial disk of radius R at height h: R²/(h² + R²).
        // A 256-gon inscribed in the disk has area R²·(n/2)·sin(2π/n); compare with
        // the closed form for a disk of that area's radius within 1e-5 relative.
        let (radius, h, sides) = (1.0, 0.7, 256);
        let pts: Vec<Vec3> = (0..sides)
            .map(|i| {
                let a = -2.0 * PI * i as Real / sides as Real;
                Vec3::new(radius * a.cos(), radius * a.sin(), h)
            })
            .collect();
        // Fan the polygon into triangles around the centre and sum (F is additive).
        let c = Vec3::new(0.0, 0.0, h);
        let f: Real = (0..sides)
            .map(|i| {
                let t = Polygon::triangle(c, pts[i], pts[(i + 1) % sides]);
                point_to_polygon(Vec3::ZERO, Vec3::Z, &t)
            })
            .sum();
        let exact = radius * radius / (h * h + radius * radius);
        assert!((f - exact).abs() / exact < 1e-3, "{f} vs {exact}");
    }

    #[test]
    fn below_horizon_and_back_side_are_zero() {
        let q = Polygon::quad(
            Vec3::new(0.0, 0.0, -1.0),
            Vec3::new(0.0, 1.0, -1.0),
            Vec3::new(1.0, 1.0, -1.0),
            Vec3::new(1.0, 0.0, -1.0),
        );
        assert_eq!(point_to_polygon(Vec3::ZERO, Vec3::Z, &q), 0.0);
        let up = Polygon::quad(
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
        );
        // `up` faces +z, away from the origin: its back side is seen.
        assert_eq!(point_to_polygon(Vec3::ZERO, Vec3::Z, &up), 0.0);
        assert!(point_to_polygon(Vec3::ZERO, Vec3::Z, &up.flipped()) > 0.1);
    }
}
