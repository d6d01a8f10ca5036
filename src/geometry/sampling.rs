//! Seeded randomness: a small PCG generator whose stream never changes between
//! versions, and stratified, jittered sample points on polygons.

use super::polygon::Polygon;
use crate::math::{PI, Real, Vec3};

/// PCG-XSH-RR 64/32 (O'Neill 2014), seeded by SplitMix64. Deterministic for a
/// seed on every platform and thread count; cheap to create one per work item.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    inc: u64,
}

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Rng {
        Rng::with_stream(seed, 0)
    }

    /// A generator for `seed` and an independent `stream` (e.g. a pixel, a
    /// link or an element index), so that parallel work items never share draws.
    pub fn with_stream(seed: u64, stream: u64) -> Rng {
        let mut rng = Rng {
            state: 0,
            inc: (splitmix64(stream ^ 0x5851_F42D_4C95_7F2D) << 1) | 1,
        };
        rng.next_u32();
        rng.state = rng.state.wrapping_add(splitmix64(seed));
        rng.next_u32();
        rng
    }

    /// The next 32 random bits.
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// A uniform number in [0, 1) with 53 random bits.
    pub fn next_real(&mut self) -> Real {
        let hi = (self.next_u32() as u64) << 21;
        let lo = (self.next_u32() >> 11) as u64;
        (hi | lo) as Real * (1.0 / (1u64 << 53) as Real)
    }

    /// A uniform integer in [0, n) (n > 0), by Lemire's multiply-shift.
    pub fn below(&mut self, n: u32) -> u32 {
        ((self.next_u32() as u64 * n as u64) >> 32) as u32
    }
}

/// A point on a polygon with its weight: the weights of a sample set average to 1,
/// so Σ wᵢ f(pᵢ) / N estimates the polygon's mean of f.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WeightedPoint {
    /// The point on the polygon.
    pub point: Vec3,
    /// The area weight (1 for uniform samples).
    pub weight: Real,
}

/// The point on `poly` for unit-square coordinates (u, v): uniform in area for a
/// triangle (square-root warp, weight 1); bilinear for a quad with weight
/// J(u, v)/A (exactly 1 for a parallelogram).
pub fn warp_to_polygon(poly: &Polygon, u: Real, v: Real) -> WeightedPoint {
    PolygonWarp::new(poly).at(u, v)
}

/// [`warp_to_polygon`] for many points on one polygon: its area (and whether
/// it is a triangle) worked out once.
#[derive(Clone, Copy, Debug)]
pub struct PolygonWarp<'a> {
    poly: &'a Polygon,
    area: Real,
}

impl<'a> PolygonWarp<'a> {
    /// The warp of `poly`.
    #[inline]
    pub fn new(poly: &'a Polygon) -> Self {
        let area = if poly.is_triangle() { 0.0 } else { poly.area() };
        PolygonWarp { poly, area }
    }

    /// The same point and weight as [`warp_to_polygon`]`(poly, u, v)`.
    #[inline]
    pub fn at(&self, u: Real, v: Real) -> WeightedPoint {
        let poly = self.poly;
        if poly.is_triangle() {
            let s = u.sqrt();
            let p = poly.vertices();
            WeightedPoint {
                point: p[0] * (1.0 - s) + p[1] * (s * (1.0 - v)) + p[2] * (s * v),
                weight: 1.0,
            }
        } else {
            let weight = if self.area > 0.0 {
                poly.jacobian_at(u, v) / self.area
            } else {
                1.0
            };
            WeightedPoint {
                point: poly.point_at(u, v),
                weight,
            }
        }
    }
}

/// The k × k stratified, jittered sample set on `poly` (k ≥ 1), one point per
/// stratum of the unit square, warped by [`warp_to_polygon`]. With `jitter`
/// false the points sit at the strata centres.
pub fn stratified_points<'a>(
    poly: &'a Polygon,
    k: usize,
    jitter: bool,
    rng: &mut Rng,
) -> impl Iterator<Item = WeightedPoint> + 'a {
    let k = k.max(1);
    let inv = 1.0 / k as Real;
    let mut local = rng.clone();
    // Advance the caller's generator past the draws this set uses (two reals,
    // four 32-bit words, per stratum), so that consecutive sets differ.
    if jitter {
        for _ in 0..4 * k * k {
            rng.next_u32();
        }
    }
    (0..k * k).map(move |s| {
        let (i, j) = (s % k, s / k);
        let (du, dv) = if jitter {
            (local.next_real(), local.next_real())
        } else {
            (0.5, 0.5)
        };
        warp_to_polygon(poly, (i as Real + du) * inv, (j as Real + dv) * inv)
    })
}

/// A cosine-weighted direction about the unit normal `n` (Malley's method).
pub fn cosine_direction(n: Vec3, rng: &mut Rng) -> Vec3 {
    let (u1, u2) = (rng.next_real(), rng.next_real());
    cosine_direction_at(n, u1, u2)
}

/// The cosine-distributed direction about unit `n` for unit-square
/// coordinates (u1, u2) (Malley's method: the unit disk's uniform point
/// (√u1, 2π·u2) lifted to the hemisphere), for stratified sampling.
pub fn cosine_direction_at(n: Vec3, u1: Real, u2: Real) -> Vec3 {
    let (t, b) = n.any_orthonormal_pair();
    cosine_direction_in((t, b, n), u1, u2)
}

/// [`cosine_direction_at`] in a given orthonormal frame (t, b, n), for many
/// directions about one normal (`n.any_orthonormal_pair()` gives the frame
/// `cosine_direction_at` uses).
#[inline]
pub fn cosine_direction_in((t, b, n): (Vec3, Vec3, Vec3), u1: Real, u2: Real) -> Vec3 {
    let r = u1.sqrt();
    let (sin, cos) = (2.0 * PI * u2).sin_cos();
    (t * (r * cos) + b * (r * sin) + n * (1.0 - u1).max(0.0).sqrt()).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rng_is_deterministic_and_uniform() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let xs: Vec<Real> = (0..10_000).map(|_| a.next_real()).collect();
        let ys: Vec<Real> = (0..10_000).map(|_| b.next_real()).collect();
        assert_eq!(xs, ys);
        let mean = xs.iter().sum::<Real>() / xs.len() as Real;
        // σ of the mean of 10⁴ uniforms is 0.2887/100; allow 5σ.
        assert!((mean - 0.5).abs() < 5.0 * 0.2887 / 100.0, "mean {mean}");
        assert!(xs.iter().all(|&x| (0.0..1.0).contains(&x)));
        assert_ne!(
            Rng::with_stream(7, 1).next_u32(),
            Rng::with_stream(7, 2).next_u32()
        );
    }

    #[test]
    fn stratified_points_lie_on_polygon_and_average_weight_one() {
        let trap = Polygon::quad(
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(3.0, 0.0, 0.0),
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(0.5, 1.0, 0.0),
        );
        let mut rng = Rng::new(1);
        let pts: Vec<_> = stratified_points(&trap, 16, true, &mut rng).collect();
        assert_eq!(pts.len(), 256);
        let mean_w = pts.iter().map(|p| p.weight).sum::<Real>() / 256.0;
        // J is linear, so stratified jittered sampling of it is accurate to ~1/k².
        assert!((mean_w - 1.0).abs() < 1e-2, "{mean_w}");
        assert!(pts.iter().all(|p| trap.contains_in_plane(p.point, 1e-12)));
    }
}
