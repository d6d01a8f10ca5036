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
/// source's plane; never NaN for finite input. Cost: one evaluation.
#[inline]
pub fn point_to_polygon(x: Vec3, n: Vec3, source: &Polygon) -> Real {
    match *source.vertices() {
        [a, b, c, d] => point_to_ngon([a, b, c, d], x, n),
        [a, b, c] => point_to_ngon([a, b, c], x, n),
        _ => 0.0,
    }
}

/// [`point_to_polygon`] for a convex planar polygon of `N` (3 or 4) vertices held
/// in an array, so that every index is known at compile time.
#[inline(always)]
fn point_to_ngon<const N: usize>(verts: [Vec3; N], x: Vec3, n: Vec3) -> Real {
    // The vector area (Newell): its direction is the source's normal.
    let area2 = if N == 4 {
        (verts[2] - verts[0]).cross(verts[3] - verts[1])
    } else {
        (verts[1] - verts[0]).cross(verts[2] - verts[0])
    };
    // The point must lie strictly in front of the source's plane: behind or in
    // it, the source shows its back or is edge-on, and F = 0.
    if (x - verts[0]).dot(area2) <= 0.0 {
        return 0.0;
    }
    let r: [Vec3; N] = std::array::from_fn(|i| verts[i] - x);
    let h: [Real; N] = std::array::from_fn(|i| r[i].dot(n));
    let above = h.iter().filter(|&&hi| hi > 0.0).count();
    if above == N {
        // Every vertex is above the horizon: no clipping needed.
        return contour_sum(&r, n);
    }
    if above == 0 {
        return 0.0;
    }
    // Clip the source polygon to the receiver's upper hemisphere (Sutherland–Hodgman
    // against the plane through x with normal n), in coordinates relative to x.
    let mut c = [Vec3::ZERO; MAX_CLIPPED];
    let mut count = 0;
    let (mut prev, mut prev_h) = (r[N - 1], h[N - 1]);
    for i in 0..N {
        let (cur, cur_h) = (r[i], h[i]);
        if (prev_h > 0.0) != (cur_h > 0.0) {
            // The edge crosses the horizon: keep the crossing point.
            let t = prev_h / (prev_h - cur_h);
            c[count.min(MAX_CLIPPED - 1)] = prev + t * (cur - prev);
            count += 1;
        }
        if cur_h > 0.0 {
            c[count.min(MAX_CLIPPED - 1)] = cur;
            count += 1;
        }
        prev = cur;
        prev_h = cur_h;
    }
    match count {
        3 => contour_sum(&[c[0], c[1], c[2]], n),
        4 => contour_sum(&[c[0], c[1], c[2], c[3]], n),
        5 => contour_sum(&c, n),
        _ => 0.0,
    }
}

/// (1/2π) Σ_k γ_k n · (r_{k+1} × r_k)/|r_{k+1} × r_k| over the closed polygon `r`
/// (vertices relative to the receiver point), clamped at 0.
#[inline(always)]
fn contour_sum<const N: usize>(r: &[Vec3; N], n: Vec3) -> Real {
    // Per edge k (from r_{k−1} to r_k, structure of arrays so that the lanes
    // vectorise): c = r_k × r_{k−1}, |c| = |r||r'| sin γ, r_{k−1} · r_k = |r||r'| cos γ.
    let mut len = [0.0; N];
    let mut cosv = [0.0; N];
    let mut ncos = [0.0; N];
    for k in 0..N {
        let a = r[(k + N - 1) % N];
        let b = r[k];
        let c = b.cross(a);
        len[k] = c.length();
        cosv[k] = a.dot(b);
        ncos[k] = n.dot(c);
    }
    // Sum each edge's angle γ_k weighted by n · (r_{k+1} × r_k) / |r_{k+1} × r_k|
    // (a zero-length edge, |c| = 0, adds nothing).
    let mut sum = 0.0;
    for k in 0..N {
        let w = if len[k] > 0.0 { ncos[k] / len[k] } else { 0.0 };
        sum += atan2_nonneg(len[k], cosv[k]) * w;
    }
    (sum * (0.5 / PI)).max(0.0)
}

/// Numerator coefficients of Cephes' `atan` rational approximation (Moshier 1989).
const ATAN_P: [Real; 5] = [
    -8.750_608_600_031_904e-1,
    -1.615_753_718_733_365e1,
    -7.500_855_792_314_705e1,
    -1.228_866_684_490_136e2,
    -6.485_021_904_942_025e1,
];
/// Denominator coefficients (leading 1 implied) of the same approximation.
const ATAN_Q: [Real; 5] = [
    2.485_846_490_142_306e1,
    1.650_270_098_316_988e2,
    4.328_810_604_912_903e2,
    4.853_903_996_359_137e2,
    1.945_506_571_482_614e2,
];

/// atan2(y, x) for y ≥ 0, in [0, π], to within 1 ulp of [`Real::atan2`] but
/// about twice as fast: Cephes' reduction to |z| ≤ 0.66 (or to z = (t−1)/(t+1)
/// about π/4) and its P₄/Q₅ rational approximation.
#[inline(always)]
pub fn atan2_nonneg(y: Real, x: Real) -> Real {
    const FRAC_PI_4: Real = std::f64::consts::FRAC_PI_4;
    const FRAC_PI_2: Real = std::f64::consts::FRAC_PI_2;
    const MOREBITS: Real = 6.123_233_995_736_766e-17;
    let ax = x.abs();
    // Reduce to t = a/b ∈ [0, 1] (swapped when |x| < y), then to |z| ≤ 0.66
    // about 0 or π/4; selects rather than branches, since the cases are random.
    let swapped = y > ax;
    let a = if swapped { ax } else { y };
    let b = if swapped { y } else { ax };
    let big = a > 0.66 * b;
    let num = if big { a - b } else { a };
    let den = if big { a + b } else { b };
    let base = if big { FRAC_PI_4 + 0.5 * MOREBITS } else { 0.0 };
    // a = b = 0 (only for y = x = 0) gives z = 0.
    let z = num / if den > 0.0 { den } else { 1.0 };
    let zz = z * z;
    let p = (((ATAN_P[0] * zz + ATAN_P[1]) * zz + ATAN_P[2]) * zz + ATAN_P[3]) * zz + ATAN_P[4];
    let q =
        ((((zz + ATAN_Q[0]) * zz + ATAN_Q[1]) * zz + ATAN_Q[2]) * zz + ATAN_Q[3]) * zz + ATAN_Q[4];
    let t = base + (z + z * (zz * p / q));
    let t = if swapped { FRAC_PI_2 - t } else { t };
    if x < 0.0 { PI - t } else { t }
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
        // The disk of the polygon's own area: an inscribed 256-gon lacks 1e-4 of
        // the circle's area, which the closed form at radius R would count as
        // error; what is left is the shape, second order in 2π/n.
        let n = sides as Real;
        let r2 = radius * radius * (n / (2.0 * PI)) * (2.0 * PI / n).sin();
        let exact = r2 / (h * h + r2);
        assert!((f - exact).abs() / exact < 1e-5, "{f} vs {exact}");
    }

    #[test]
    fn atan2_matches_std() {
        let n = 100_000;
        for i in 0..=n {
            let ang = PI * i as Real / n as Real;
            for r in [1e-3, 1.0, 7.5e4] {
                let (y, x) = (r * ang.sin().abs(), r * ang.cos());
                let (fast, std) = (atan2_nonneg(y, x), y.atan2(x));
                assert!(
                    (fast - std).abs() <= 4.5e-16,
                    "atan2({y}, {x}): {fast} vs {std}"
                );
            }
        }
        assert_eq!(atan2_nonneg(0.0, 0.0), 0.0);
        assert_eq!(atan2_nonneg(0.0, -1.0), PI);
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
