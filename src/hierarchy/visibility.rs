//! Visibility between two elements with shaft culling (Haines & Wallace 1994):
//! k × k jittered segments by [`form_factor::visibility`](crate::form_factor::visibility),
//! cast only when some polygon may block the pair.
//!
//! A link asks the scene's BVH for the polygons whose boxes overlap the
//! link's shaft box (the two elements' joint bounding box), and keeps those
//! not wholly behind either element's plane; when none is left, V = 1
//! without a ray. Culling only drops polygons that cannot meet a segment, so
//! V is what the segments would give. The query is local (it visits the
//! tree's nodes near the shaft and stops at the first candidate), so no
//! table over pairs of patches is built, whatever the scene's size.

use crate::form_factor::Cost;
use crate::form_factor::visibility::{VisibilityOptions, visibility};
use crate::geometry::{Aabb, Bvh, Polygon};
use crate::math::{Real, Vec3};

/// The covered test's directions, ring by ring: (polar angle from the normal
/// in degrees, azimuths, azimuth offset in steps). The normal comes first, so
/// that most open points stop after one ray; the last ring is near grazing,
/// so that a point under a table or a shelf (open at the sides) is not covered.
const COVER_RINGS: [(Real, usize, Real); 3] = [(0.0, 1, 0.0), (60.0, 6, 0.0), (85.0, 6, 0.5)];

/// One side of a shaft: a polygon's plane, its box.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Side<'a> {
    pub polygon: &'a Polygon,
    pub patch: u32,
    pub centroid: Vec3,
    pub normal: Vec3,
}

/// The scene's BVH with its polygons, their normals and boxes: shaft culling
/// and visibility rays.
pub(crate) struct Occluders {
    bvh: Bvh,
    polygons: Vec<Polygon>,
    normals: Vec<Vec3>,
    boxes: Vec<Aabb>,
}

/// True when `o` (with box `ob`) may meet a segment from `a` to `b`: it overlaps
/// their joint box and does not lie wholly behind either plane. `planes` is
/// false when either polygon crosses the other's plane (segments may then run behind).
#[inline]
fn may_block(
    o: &Polygon,
    ob: &Aabb,
    shaft: &Aabb,
    tol: Real,
    a: &Side,
    b: &Side,
    planes: bool,
) -> bool {
    if !ob.overlaps(shaft, tol) {
        return false;
    }
    if planes {
        for side in [a, b] {
            if o.vertices()
                .iter()
                .all(|&v| (v - side.centroid).dot(side.normal) <= tol)
            {
                return false;
            }
        }
    }
    true
}

fn shaft_box(a: &Polygon, b: &Polygon) -> (Aabb, Real) {
    let bx = a.bbox().union(b.bbox());
    (bx, 1e-9 * bx.diagonal().max(Real::MIN_POSITIVE))
}

impl Occluders {
    /// The occluders of `polygons` (with their `bvh` and unit `normals`).
    pub fn new(bvh: Bvh, polygons: Vec<Polygon>, normals: &[Vec3]) -> Self {
        let boxes: Vec<Aabb> = polygons.iter().map(|p| p.bbox()).collect();
        Occluders {
            bvh,
            polygons,
            normals: normals.to_vec(),
            boxes,
        }
    }

    /// V ∈ [0, 1] between `a` and `b` and the rays cast: 1 without a ray when
    /// no candidate occluder meets the pair's shaft, otherwise
    /// [`form_factor::visibility::visibility`](visibility) with k × k segments and `seed`.
    pub fn visibility(&self, a: &Side, b: &Side, k: usize, seed: u64) -> (Real, u64) {
        let (shaft, tol) = shaft_box(a.polygon, b.polygon);
        let planes = !crosses(a, b, tol);
        let blocked = self.bvh.any_in_box(&shaft, tol, |c| {
            c != a.patch && c != b.patch && {
                let c = c as usize;
                may_block(&self.polygons[c], &self.boxes[c], &shaft, tol, a, b, planes)
            }
        });
        if !blocked {
            return (1.0, 0);
        }
        let mut cost = Cost::default();
        let opts = VisibilityOptions { samples: k, seed };
        let v = visibility(
            &self.bvh, a.polygon, a.patch, b.polygon, b.patch, &opts, &mut cost,
        );
        (v, cost.rays)
    }

    /// The input patches' polygons.
    pub fn polygons(&self) -> &[Polygon] {
        &self.polygons
    }

    /// The input patches' unit normals.
    pub fn normals(&self) -> &[Vec3] {
        &self.normals
    }

    /// True when a polygon other than patches `ignore` crosses the segment
    /// from `p` to `q` (the BVH's any-hit test).
    #[inline]
    pub fn occluded(&self, p: Vec3, q: Vec3, ignore: [u32; 2]) -> bool {
        self.bvh.occluded(p, q, ignore)
    }

    /// The fraction of the four child centres of `polygon` (of patch `patch`,
    /// facing `normal`) from which every direction of [`COVER_RINGS`] meets the
    /// back face of some polygon: points inside a closed solid, such as the
    /// floor under a box or a wall behind a cupboard, which nothing sees; and
    /// the rays cast.
    pub fn covered_fraction(&self, polygon: &Polygon, patch: u32, normal: Vec3) -> (Real, u64) {
        let (t, b) = normal.any_orthonormal_pair();
        let mut covered = 0;
        let mut rays = 0;
        for p in polygon.split4_centres() {
            let mut inside = true;
            'rings: for &(theta, count, offset) in &COVER_RINGS {
                let (sin, cos) = theta.to_radians().sin_cos();
                for k in 0..count {
                    let phi = (k as Real + offset) * std::f64::consts::TAU / count as Real;
                    let d = normal * cos + (t * phi.cos() + b * phi.sin()) * sin;
                    rays += 1;
                    let back = self
                        .bvh
                        .closest_hit(p, d, 1e-9, Real::INFINITY, patch)
                        .is_some_and(|hit| self.normals[hit.primitive as usize].dot(d) > 0.0);
                    if !back {
                        inside = false;
                        break 'rings;
                    }
                }
            }
            covered += inside as u32;
        }
        (covered as Real * 0.25, rays)
    }
}

/// True when either polygon has a vertex behind the other's plane.
#[inline]
fn crosses(a: &Side, b: &Side, tol: Real) -> bool {
    let behind = |p: &Polygon, s: &Side| {
        p.vertices()
            .iter()
            .any(|&v| (v - s.centroid).dot(s.normal) < -tol)
    };
    behind(a.polygon, b) || behind(b.polygon, a)
}
