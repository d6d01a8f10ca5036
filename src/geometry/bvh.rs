//! Bounding volume hierarchy over the scene's input polygons, with an any-hit
//! segment query (visibility) and a closest-hit ray query (rendering, path tracing).
//!
//! PLACEHOLDER IMPLEMENTATION: brute force over all polygons, with the final API.
//! The binned-SAH build (Wald 2007) replaces it.

use super::intersect::ray_polygon;
use super::polygon::Polygon;
use crate::math::{Real, Vec3};

/// Sentinel for "ignore no primitive".
pub const NO_PRIMITIVE: u32 = u32::MAX;

/// A ray's first hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit (the point is origin + t·dir).
    pub t: Real,
    /// Index of the polygon hit, in the order given to [`Bvh::build`].
    pub primitive: u32,
    /// Barycentric weight of the hit triangle's second vertex. For a quad the hit
    /// triangle is (v0, v1, v2) when `sub` is 0 and (v0, v2, v3) when it is 1.
    pub u: Real,
    /// Barycentric weight of the hit triangle's third vertex.
    pub v: Real,
    /// Which fan triangle of a quad was hit (always 0 for a triangle).
    pub sub: u8,
}

/// The acceleration structure over a fixed set of polygons.
#[derive(Clone, Debug)]
pub struct Bvh {
    polygons: Vec<Polygon>,
}

impl Bvh {
    /// Builds the hierarchy over `polygons`; primitive ids are their indices.
    pub fn build(polygons: &[Polygon]) -> Bvh {
        Bvh {
            polygons: polygons.to_vec(),
        }
    }

    /// The number of primitives.
    pub fn len(&self) -> usize {
        self.polygons.len()
    }

    /// True when built over no polygons.
    pub fn is_empty(&self) -> bool {
        self.polygons.is_empty()
    }

    /// True when some polygon other than `ignore[0]` and `ignore[1]` crosses the
    /// open segment from `p` to `q` (a relative margin of 1e-9 at each end keeps
    /// surface points from hitting their own surface).
    pub fn occluded(&self, p: Vec3, q: Vec3, ignore: [u32; 2]) -> bool {
        let d = q - p;
        let (t_min, t_max) = (1e-9, 1.0 - 1e-9);
        self.polygons.iter().enumerate().any(|(i, poly)| {
            let i = i as u32;
            i != ignore[0] && i != ignore[1] && ray_polygon(p, d, poly, t_min, t_max).is_some()
        })
    }

    /// The nearest polygon hit by the ray origin + t·dir for t in (t_min, t_max),
    /// skipping primitive `ignore` (use [`NO_PRIMITIVE`] to skip none).
    pub fn closest_hit(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: Real,
        t_max: Real,
        ignore: u32,
    ) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_far = t_max;
        for (i, poly) in self.polygons.iter().enumerate() {
            if i as u32 == ignore {
                continue;
            }
            if let Some((h, sub)) = ray_polygon(origin, dir, poly, t_min, t_far) {
                t_far = h.t;
                best = Some(Hit {
                    t: h.t,
                    primitive: i as u32,
                    u: h.u,
                    v: h.v,
                    sub,
                });
            }
        }
        best
    }
}
