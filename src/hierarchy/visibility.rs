//! Visibility between two elements: the unoccluded fraction of k × k segments
//! between stratified, jittered points on each (Cohen & Wallace 1993, §4.9),
//! with shaft culling (Haines & Wallace 1994) of the candidate occluders.
//!
//! Each pair of input polygons keeps the list of polygons that may block it
//! (those overlapping the pair's bounding box and not behind either plane).
//! A link between their elements filters that list again by its own box; an
//! empty list means V = 1 without a ray. Culling only drops polygons that
//! cannot meet a segment, so V is the same as casting every segment against
//! the whole scene. Scenes with more than [`PAIR_TABLE_MAX`] patches skip the
//! lists and cast against the BVH.

use crate::geometry::{Aabb, Bvh, Polygon, Rng, warp_to_polygon};

/// The point of `poly` at unit-square coordinates (u, v): uniform in area on a
/// triangle, bilinear on a quad ([`warp_to_polygon`]'s point, without its weight).
#[inline]
fn point_on(poly: &Polygon, u: Real, v: Real) -> Vec3 {
    if poly.is_triangle() {
        warp_to_polygon(poly, u, v).point
    } else {
        poly.point_at(u, v)
    }
}
use crate::math::{Real, Vec3};

/// The most patches for which candidate lists per pair are kept (n² table, n³ build).
pub(crate) const PAIR_TABLE_MAX: usize = 256;

/// The most candidates a link filters into its stack buffer; more fall back to the BVH.
const MAX_CANDIDATES: usize = 32;

/// A convex polygon prepared for segment tests: its plane and inward edge normals.
#[derive(Clone, Copy, Debug)]
struct Blocker {
    normal: Vec3,
    offset: Real,
    verts: [Vec3; 4],
    edge_normals: [Vec3; 4],
    len: usize,
}

impl Blocker {
    fn new(poly: &Polygon) -> Blocker {
        let normal = poly.normal();
        let mut verts = [Vec3::ZERO; 4];
        let mut edge_normals = [Vec3::ZERO; 4];
        let len = poly.len();
        for i in 0..len {
            verts[i] = poly.vertex(i);
            edge_normals[i] = normal.cross(poly.vertex(i + 1) - poly.vertex(i));
        }
        Blocker {
            normal,
            offset: normal.dot(verts[0]),
            verts,
            edge_normals,
            len,
        }
    }

    /// True when the open segment p → q (parameters in (1e-9, 1 − 1e-9), as
    /// `Bvh::occluded`) crosses the polygon: the ends lie on opposite sides of its
    /// plane and the crossing lies inside every edge.
    #[inline]
    fn blocks(&self, p: Vec3, q: Vec3) -> bool {
        let hp = self.normal.dot(p) - self.offset;
        let hq = self.normal.dot(q) - self.offset;
        if (hp > 0.0) == (hq > 0.0) || hp == hq {
            return false;
        }
        let t = hp / (hp - hq);
        if t <= 1e-9 || t >= 1.0 - 1e-9 {
            return false;
        }
        let x = p + t * (q - p);
        (0..self.len).all(|k| (x - self.verts[k]).dot(self.edge_normals[k]) >= 0.0)
    }
}

/// One side of a shaft: a polygon's plane, its box.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Side<'a> {
    pub polygon: &'a Polygon,
    pub patch: u32,
    pub centroid: Vec3,
    pub normal: Vec3,
}

/// Candidate occluders of every pair of input polygons, and the scene's BVH.
pub(crate) struct Occluders<'a> {
    bvh: &'a Bvh,
    polygons: Vec<Polygon>,
    blockers: Vec<Blocker>,
    boxes: Vec<Aabb>,
    /// For patches (i, j), i < j: the range of `list` holding their candidates.
    table: Vec<(u32, u32)>,
    list: Vec<u32>,
    n: usize,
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
    if ob.min.x > shaft.max.x + tol
        || ob.min.y > shaft.max.y + tol
        || ob.min.z > shaft.max.z + tol
        || ob.max.x < shaft.min.x - tol
        || ob.max.y < shaft.min.y - tol
        || ob.max.z < shaft.min.z - tol
    {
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

impl<'a> Occluders<'a> {
    /// The candidate lists for `polygons` (empty table for a large scene).
    pub fn new(bvh: &'a Bvh, polygons: Vec<Polygon>, normals: &[Vec3], centroids: &[Vec3]) -> Self {
        let n = polygons.len();
        let boxes: Vec<Aabb> = polygons.iter().map(|p| p.bbox()).collect();
        let mut table = Vec::new();
        let mut list = Vec::new();
        if n <= PAIR_TABLE_MAX {
            table = vec![(0u32, 0u32); n * n];
            for i in 0..n {
                for j in i + 1..n {
                    let a = Side {
                        polygon: &polygons[i],
                        patch: i as u32,
                        centroid: centroids[i],
                        normal: normals[i],
                    };
                    let b = Side {
                        polygon: &polygons[j],
                        patch: j as u32,
                        centroid: centroids[j],
                        normal: normals[j],
                    };
                    let (shaft, tol) = shaft_box(a.polygon, b.polygon);
                    let planes = !crosses(&a, &b, tol);
                    let lo = list.len() as u32;
                    for k in 0..n {
                        if k != i
                            && k != j
                            && may_block(&polygons[k], &boxes[k], &shaft, tol, &a, &b, planes)
                        {
                            list.push(k as u32);
                        }
                    }
                    table[i * n + j] = (lo, list.len() as u32);
                }
            }
        }
        let blockers = polygons.iter().map(Blocker::new).collect();
        Occluders {
            bvh,
            polygons,
            blockers,
            boxes,
            table,
            list,
            n,
        }
    }

    /// V ∈ [0, 1] between `a` and `b` and the rays cast (k ≤ 16). For k = 1, the
    /// one segment joins the centres (u = v = ½). Otherwise segment s joins
    /// a jittered point of stratum s on `a` to one of stratum π(s) on `b`, π a
    /// random permutation, so that each segment's ends are uniform on both
    /// polygons and V is unbiased (a fixed pairing of strata is not).
    pub fn visibility(&self, a: &Side, b: &Side, k: usize, rng: &mut Rng) -> (Real, u64) {
        let k = k.clamp(1, 16);
        let n = k * k;
        // Filter the pair's candidates by this shaft.
        let mut buf = [0u32; MAX_CANDIDATES];
        let mut count = 0usize;
        let mut use_bvh = self.table.is_empty();
        if !use_bvh {
            let (i, j) = (a.patch.min(b.patch) as usize, a.patch.max(b.patch) as usize);
            let (lo, hi) = self.table[i * self.n + j];
            let (shaft, tol) = shaft_box(a.polygon, b.polygon);
            let planes = !crosses(a, b, tol);
            for &c in &self.list[lo as usize..hi as usize] {
                let c = c as usize;
                if may_block(&self.polygons[c], &self.boxes[c], &shaft, tol, a, b, planes) {
                    if count == MAX_CANDIDATES {
                        use_bvh = true;
                        break;
                    }
                    buf[count] = c as u32;
                    count += 1;
                }
            }
            if !use_bvh && count == 0 {
                return (1.0, 0);
            }
        }
        let candidates = &buf[..count];
        if k == 1 {
            // One segment between the centres (the classical method's k = 1),
            // tested as `Bvh::occluded` tests it.
            let (p, q) = (point_on(a.polygon, 0.5, 0.5), point_on(b.polygon, 0.5, 0.5));
            let open = !self.bvh.occluded(p, q, [a.patch, b.patch]);
            return (if open { 1.0 } else { 0.0 }, 1);
        }
        // A random pairing of the strata (Fisher–Yates).
        let mut perm = [0u8; 256];
        for (i, p) in perm.iter_mut().enumerate().take(n) {
            *p = i as u8;
        }
        for i in (1..n).rev() {
            let j = rng.below(i as u32 + 1) as usize;
            perm.swap(i, j);
        }
        let inv = 1.0 / k as Real;
        let mut open = 0usize;
        for (s, &t) in perm[..n].iter().enumerate() {
            let t = t as usize;
            let (ia, ja) = (s % k, s / k);
            let (ib, jb) = (t % k, t / k);
            let p = point_on(
                a.polygon,
                (ia as Real + rng.next_real()) * inv,
                (ja as Real + rng.next_real()) * inv,
            );
            let q = point_on(
                b.polygon,
                (ib as Real + rng.next_real()) * inv,
                (jb as Real + rng.next_real()) * inv,
            );
            let blocked = if use_bvh {
                self.bvh.occluded(p, q, [a.patch, b.patch])
            } else {
                // The segment test of `Bvh::occluded`, on the candidates only.
                candidates
                    .iter()
                    .any(|&c| self.blockers[c as usize].blocks(p, q))
            };
            if !blocked {
                open += 1;
            }
        }
        (open as Real / n as Real, n as u64)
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
