//! What does a segment or ray hit? A bounding volume hierarchy over the scene's
//! input polygons, with an any-hit segment query (visibility) and a closest-hit
//! ray query (rendering, path tracing).
//!
//! Build: binned surface-area heuristic (Wald 2007, "On fast Construction of
//! SAH-based Bounding Volume Hierarchies"), 16 bins per axis by default, on
//! primitive centroids, into a binary tree (32-byte nodes: an `f32` box, an
//! offset, a count); subtrees of large nodes are built in parallel with
//! `rayon::join` and concatenated in a fixed order, so the tree is the same on
//! any thread count. The binary tree is then collapsed into a 4-wide one
//! (Dammertz et al. 2008, "Shallow Bounding Volume Hierarchies for Fast SIMD Ray
//! Tracing of Incoherent Rays"): 128-byte nodes holding their four children's
//! boxes as `f32` rows (32 bytes a child), flattened depth first into one `Vec`.
//! Primitives are reordered into leaf order with their edges and plane
//! precomputed (a quad keeps its two fan triangles together).
//!
//! Traversal: one SSE slab test per node for its four children; a fixed stack
//! on the stack, pushed without branches; any-hit tests hit leaves first and
//! exits at the first hit; closest-hit visits the children nearest first and
//! culls by the nearest hit so far. Leaves of one primitive that is an ignored
//! end patch are dropped in the SIMD mask. Before Möller–Trumbore, a plane test
//! rejects a primitive whose plane the segment (or ray) surely does not cross.
//!
//! Robustness: boxes are tested in `f32` and primitives in `f64`, with the very
//! arithmetic of [`super::intersect::ray_polygon`], so both queries return what a
//! brute-force loop over all polygons returns. The `f32` box test is conservative:
//! every node box is padded by δ = 10⁻⁵·R (R the scene's largest coordinate or
//! diagonal) and rounded outward, which covers the rounding of the ray origin to
//! `f32`; the far slab distances and the ray's far end are scaled by 1 + 2⁻¹⁹,
//! which covers the rounding of the slab distances (Ize 2013, "Robust BVH Ray
//! Traversal"). The plane pre-test rejects only beyond a margin that bounds the
//! rounding of Möller–Trumbore's numerator and determinant, so it never rejects
//! what the exact test accepts (see `Prim::segment_misses`). Origins far from
//! the scene (|x| > 32·R) and negative `t_min` first move the ray origin onto the
//! scene box in `f64`. Non-finite or degenerate rays fall back to the
//! brute-force loop.

use super::intersect::{TriangleHit, ray_triangle_edges};
use super::polygon::{Aabb, Polygon};
use crate::math::{Real, Vec3};

/// Sentinel for "ignore no primitive".
pub const NO_PRIMITIVE: u32 = u32::MAX;

/// The segment parameter range of [`Bvh::occluded`]: t in (1e-9, 1 − 1e-9) of the
/// segment p + t·(q − p), so that end points lying on surfaces do not hit them.
pub const SEGMENT_T_RANGE: (Real, Real) = (1e-9, 1.0 - 1e-9);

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

/// One visibility query of a batch: the segment from `p` to `q`, ignoring the
/// primitives `ignore` (the patches its end points lie on).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// The first end point.
    pub p: Vec3,
    /// The second end point.
    pub q: Vec3,
    /// Primitives that never occlude this segment ([`NO_PRIMITIVE`] for none).
    pub ignore: [u32; 2],
}

/// How the hierarchy is built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhOptions {
    /// SAH bins per axis, 2 to 64 (default: 16).
    pub bins: usize,
    /// Largest leaf the SAH may choose; larger sets are always split unless
    /// their centroids coincide (default: 4).
    pub max_leaf: usize,
    /// Cost of visiting a node relative to testing one primitive (default: 0.5).
    pub traversal_cost: Real,
}

impl Default for BvhOptions {
    fn default() -> Self {
        BvhOptions {
            bins: 16,
            max_leaf: 4,
            traversal_cost: 0.5,
        }
    }
}

/// The shape of a built hierarchy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvhStats {
    /// Number of primitives.
    pub primitives: usize,
    /// Number of nodes, leaves included.
    pub nodes: usize,
    /// Number of leaves.
    pub leaves: usize,
    /// Depth of the deepest leaf (the root alone has depth 0).
    pub max_depth: usize,
    /// Primitives in the largest leaf.
    pub max_leaf_size: usize,
    /// The SAH cost of the tree: Σ over nodes of area(node)/area(root) times
    /// `traversal_cost` for interior nodes and the primitive count for leaves.
    pub sah_cost: Real,
}

/// Deepest leaf the build makes; the traversal stack holds this many entries.
const MAX_DEPTH: usize = 60;
/// A 4-wide visit pushes at most 4 nodes and pops 1; the wide tree is no deeper
/// than the binary one.
const STACK: usize = 3 * MAX_DEPTH + 8;
const _: () = assert!(STACK + 4 <= 256);
/// Subtrees with more primitives than this are built on another rayon task.
const PARALLEL_MIN: usize = 4096;
/// Relative slack of the `f32` slab comparison (see the module doc).
const SLAB_SLACK: f32 = 1.0 + 1.0 / (1u32 << 19) as f32;
/// Factors that move an f32-rounded range end outward past its f64 value and
/// the slack: (x as f32)·(1 + 2⁻¹⁸) ≥ x·(1 + 2⁻¹⁹) for x ≥ 0, and likewise down.
const T_UP: f32 = 1.0 + 1.0 / (1u32 << 18) as f32;
const T_DOWN: f32 = 1.0 - 1.0 / (1u32 << 18) as f32;

/// A power of two s with m/s in [1, 2), and 1/s (both exact), for 1e-280 < m < 1e280.
#[inline(always)]
fn pow2_scale(m: Real) -> (Real, Real) {
    let exp = ((m.to_bits() >> 52) & 0x7ff) as i64 - 1023;
    (
        f64::from_bits(((1023 + exp) as u64) << 52),
        f64::from_bits(((1023 - exp) as u64) << 52),
    )
}

/// A node: an `f32` box (min, max) padded and rounded outward; `offset` is the
/// first primitive of a leaf or the second child of an interior node (the first
/// child is the next node); `meta` is count << 2 | split axis, count 0 inside.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
struct Node {
    bounds: [[f32; 3]; 2],
    offset: u32,
    meta: u32,
}

impl Node {
    #[inline(always)]
    fn count(&self) -> u32 {
        self.meta >> 2
    }
}

/// A primitive in leaf order: v0 and the edges e1 = v1 − v0, e2 = v2 − v0 and,
/// for a quad, e3 = v3 − v0, the inputs of the two fan triangles' tests.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Prim {
    v0: Vec3,
    e1: Vec3,
    e2: Vec3,
    e3: Vec3,
    /// The unit normal of fan triangle 0 (zero when degenerate).
    normal: Vec3,
    /// The plane-test margin per unit of query scale (see [`Prim::segment_misses`]);
    /// +∞ for a degenerate primitive, which the plane test never rejects.
    margin: Real,
    id: u32,
    quad: bool,
}

impl Prim {
    fn new(poly: &Polygon, id: u32) -> Prim {
        let v = poly.vertices();
        let v3 = v[v.len() - 1];
        let (e1, e2, e3) = (v[1] - v[0], v[2] - v[0], v3 - v[0]);
        // κ = |e1||e2| / |e1 × e2| per fan triangle: how much the rounding of
        // Möller–Trumbore's numerator and determinant is amplified relative to
        // the plane distance they encode.
        let n0 = e1.cross(e2);
        let mut kappa = e1.length() * e2.length() / n0.length();
        let mut bend = 0.0;
        if poly.is_quad() {
            let n1 = e2.cross(e3);
            kappa = kappa.max(e2.length() * e3.length() / n1.length());
            // A quad whose fan triangles are not coplanar: distances to the two
            // planes differ by at most |n̂1 − n̂0| times the distance from v0.
            bend = (n1.normalize_or_zero() - n0.normalize_or_zero()).length();
        }
        let margin = (1024.0 * kappa + 16.0) * Real::EPSILON + 2.0 * bend;
        Prim {
            v0: v[0],
            e1,
            e2,
            e3,
            normal: n0.normalize_or_zero(),
            margin: if margin.is_finite() {
                margin
            } else {
                Real::INFINITY
            },
            id,
            quad: poly.is_quad(),
        }
    }

    /// True when the segment from `p` to `q` surely stays on one side of the
    /// primitive's plane, so that [`Prim::hit`] over t in (1e-9, 1 − 1e-9) of
    /// p + t·(q − p) surely misses; `scale` ≥ ‖p‖∞ + ‖q‖∞ + max‖vertex‖∞.
    ///
    /// Why it agrees with the exact test: Möller–Trumbore's t is the ratio of
    /// (p − v0)·N to −(q − p)·N (N = e1 × e2), i.e. s0 / (s0 − s1) for the plane
    /// distances s0, s1 of p and q. With both distances beyond the margin m on
    /// one side, the computed numerator and determinant are off by less than
    /// m·|N| (their rounding is ≲ 6ε·|p − v0|·|e1||e2| and 6ε·|q − p|·|e1||e2|),
    /// which cannot bring the computed ratio into (0, 1).
    /// True when the ray origin + t·dir surely meets the primitive's plane only
    /// at t < 0 (it starts beyond the margin on one side and heads away beyond
    /// the margin), so that [`Prim::hit`] misses for any t_min ≥ 0;
    /// `o_scale` ≥ ‖origin‖∞ + max‖vertex‖∞ and `d_scale` ≥ ‖dir‖∞. The same
    /// argument as [`Prim::segment_misses`]: Möller–Trumbore's numerator and
    /// determinant keep their signs, so its t is negative.
    #[inline(always)]
    fn ray_misses(&self, o: Vec3, d: Vec3, o_scale: Real, d_scale: Real) -> bool {
        let s = self.normal.dot(o - self.v0);
        let v = self.normal.dot(d);
        let (ms, mv) = (self.margin * o_scale, self.margin * d_scale);
        ((s > ms) & (v > mv)) | ((s < -ms) & (v < -mv))
    }

    #[inline(always)]
    fn segment_misses(&self, p: Vec3, q: Vec3, scale: Real) -> bool {
        let s0 = self.normal.dot(p - self.v0);
        let s1 = self.normal.dot(q - self.v0);
        let m = self.margin * scale;
        ((s0 > m) & (s1 > m)) | ((s0 < -m) & (s1 < -m))
    }

    /// Exactly [`super::intersect::ray_polygon`]: fan triangle 0 first.
    #[inline(always)]
    fn hit(&self, o: Vec3, d: Vec3, t_min: Real, t_max: Real) -> Option<(TriangleHit, u8)> {
        if let Some(h) = ray_triangle_edges(o, d, self.v0, self.e1, self.e2, t_min, t_max) {
            return Some((h, 0));
        }
        if self.quad {
            if let Some(h) = ray_triangle_edges(o, d, self.v0, self.e2, self.e3, t_min, t_max) {
                return Some((h, 1));
            }
        }
        None
    }
}

/// The `f32` form of a ray for the box tests (see the module doc).
struct Ray32 {
    origin: [f32; 3],
    inv_dir: [f32; 3],
    /// `inv_dir` times the slack 1 + 2⁻¹⁹, for the far (exit) slab distances.
    inv_far: [f32; 3],
    /// Per axis, the row of a [`Node4`] with the near (entry) bound: the min
    /// row for a positive direction, the max row for a negative one.
    near: [usize; 3],
    /// Per axis, the row with the far (exit) bound.
    far: [usize; 3],
    t_min: f32,
    /// The far end of the ray, times the slack 1 + 2⁻¹⁹.
    t_max: f32,
    /// f64 ray parameter t = t_shift + t32 / t_scale.
    t_shift: Real,
    t_scale: Real,
}

enum Setup {
    Ray(Ray32),
    /// The ray cannot meet the scene box.
    Miss,
    /// Not finite or degenerate: use the brute-force loop.
    Degenerate,
}

/// The largest f32 ≤ x.
#[inline]
fn f32_down(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) > x { next_down(f) } else { f }
}

/// The smallest f32 ≥ x.
#[inline]
fn f32_up(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) < x { -next_down(-f) } else { f }
}

fn next_down(f: f32) -> f32 {
    if f.is_nan() || f == f32::NEG_INFINITY {
        return f;
    }
    if f == 0.0 {
        return -f32::from_bits(1);
    }
    let b = f.to_bits();
    f32::from_bits(if f > 0.0 { b - 1 } else { b + 1 })
}

impl Ray32 {
    /// The box test of a node's four children: bit k of the mask is set unless
    /// the ray surely misses child k's box in (t_min, t_max); the array holds
    /// the entry distances. Portable form; x86-64 uses the SSE form below.
    #[cfg(not(target_arch = "x86_64"))]
    #[inline(always)]
    fn hits4(&self, n: &Node4) -> (u32, [f32; 4]) {
        let row = |r: usize| &n.b[r];
        let (nx, ny, nz) = (row(self.near[0]), row(self.near[1]), row(self.near[2]));
        let (fx, fy, fz) = (row(self.far[0]), row(self.far[1]), row(self.far[2]));
        let mut tn = [0.0f32; 4];
        let mut mask = 0;
        for k in 0..4 {
            let tx0 = (nx[k] - self.origin[0]) * self.inv_dir[0];
            let ty0 = (ny[k] - self.origin[1]) * self.inv_dir[1];
            let tz0 = (nz[k] - self.origin[2]) * self.inv_dir[2];
            let tx1 = (fx[k] - self.origin[0]) * self.inv_far[0];
            let ty1 = (fy[k] - self.origin[1]) * self.inv_far[1];
            let tz1 = (fz[k] - self.origin[2]) * self.inv_far[2];
            let t0 = fmax(fmax(tx0, ty0), fmax(tz0, self.t_min));
            let t1 = fmin(fmin(tx1, ty1), fmin(tz1, self.t_max));
            tn[k] = t0;
            mask |= u32::from(t0 <= t1) << k;
        }
        (mask, tn)
    }

    /// The box test of a node's four children (see the portable form), four
    /// lanes at once with SSE, part of every x86-64 target.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn hits4(&self, n: &Node4) -> (u32, [f32; 4]) {
        use std::arch::x86_64::*;
        // SAFETY: SSE is part of every x86-64 target, so the intrinsics are
        // available; `near` and `far` hold row indices below 6 (set in
        // `Bvh::setup`); each row is four f32 at a 16-byte aligned offset of the
        // 64-byte aligned node, as the aligned load requires; __m128 and
        // [f32; 4] are both 16 plain bytes.
        unsafe {
            let row = |r: usize| _mm_load_ps(n.b.get_unchecked(r).as_ptr());
            let ox = _mm_set1_ps(self.origin[0]);
            let oy = _mm_set1_ps(self.origin[1]);
            let oz = _mm_set1_ps(self.origin[2]);
            let ix = _mm_set1_ps(self.inv_dir[0]);
            let iy = _mm_set1_ps(self.inv_dir[1]);
            let iz = _mm_set1_ps(self.inv_dir[2]);
            let jx = _mm_set1_ps(self.inv_far[0]);
            let jy = _mm_set1_ps(self.inv_far[1]);
            let jz = _mm_set1_ps(self.inv_far[2]);
            let tx0 = _mm_mul_ps(_mm_sub_ps(row(self.near[0]), ox), ix);
            let ty0 = _mm_mul_ps(_mm_sub_ps(row(self.near[1]), oy), iy);
            let tz0 = _mm_mul_ps(_mm_sub_ps(row(self.near[2]), oz), iz);
            let tx1 = _mm_mul_ps(_mm_sub_ps(row(self.far[0]), ox), jx);
            let ty1 = _mm_mul_ps(_mm_sub_ps(row(self.far[1]), oy), jy);
            let tz1 = _mm_mul_ps(_mm_sub_ps(row(self.far[2]), oz), jz);
            let t0 = _mm_max_ps(
                _mm_max_ps(tx0, ty0),
                _mm_max_ps(tz0, _mm_set1_ps(self.t_min)),
            );
            let t1 = _mm_min_ps(
                _mm_min_ps(tx1, ty1),
                _mm_min_ps(tz1, _mm_set1_ps(self.t_max)),
            );
            let hit = _mm_cmple_ps(t0, t1);
            let mask = _mm_movemask_ps(hit) as u32;
            (mask, std::mem::transmute::<__m128, [f32; 4]>(t0))
        }
    }

    /// The f32 ray from `o` along `d` (largest component in [2⁻¹⁰, 2¹⁰]) over the
    /// parameter range [t0, t1] (t0 ≥ 0); the f64 parameter of the caller's ray
    /// is t_shift + t32 / t_scale.
    #[inline(always)]
    fn new(o: Vec3, d: Vec3, t0: Real, t1: Real, t_shift: Real, t_scale: Real) -> Ray32 {
        let tiny = 1.0 / (1u64 << 60) as Real;
        let mut inv_dir = [0.0f32; 3];
        let mut inv_far = [0.0f32; 3];
        let mut near = [0usize; 3];
        let mut far = [0usize; 3];
        for a in 0..3 {
            // Components below 2⁻⁶⁰ become ±2⁻⁶⁰: relative to the largest
            // (≥ 2⁻¹⁰) the ray turns by less than 2⁻⁵⁰, far below the padding
            // over the distances where it can hit anything.
            let c = d[a].abs().max(tiny).copysign(d[a]);
            inv_dir[a] = 1.0 / (c as f32);
            inv_far[a] = inv_dir[a] * SLAB_SLACK;
            let neg = 3 * usize::from(c < 0.0);
            (near[a], far[a]) = (a + neg, a + 3 - neg);
        }
        Ray32 {
            origin: [o.x as f32, o.y as f32, o.z as f32],
            inv_dir,
            inv_far,
            near,
            far,
            t_min: (t0 as f32) * T_DOWN,
            t_max: (t1 as f32) * T_UP,
            t_shift,
            t_scale,
        }
    }

    /// Lowers the far end to the f64 ray parameter `t`.
    #[inline]
    fn clip(&mut self, t: Real) {
        self.t_max = (((t - self.t_shift) * self.t_scale) as f32) * T_UP;
    }
}

#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn fmax(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn fmin(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

/// The acceleration structure over a fixed set of polygons.
#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<Node4>,
    /// The SAH cost of the binary tree before widening.
    sah_cost: Real,
    prims: Vec<Prim>,
    /// The scene box padded by `pad` (f64).
    scene: Aabb,
    /// Origins with all |coordinates| ≤ this go to f32 directly.
    safe_radius: Real,
    /// The largest |coordinate| of any vertex.
    max_coordinate: Real,
    /// Leaf-order position of each primitive id.
    rank: Vec<u32>,
}

/// A primitive during the build.
#[derive(Clone, Copy)]
struct Item {
    lo: Vec3,
    hi: Vec3,
    centroid: Vec3,
    index: u32,
}

#[derive(Clone, Copy)]
struct BuildCtx {
    opts: BvhOptions,
    pad: Real,
}

fn padded_node(lo: Vec3, hi: Vec3, pad: Real, offset: u32, count: u32, axis: u32) -> Node {
    Node {
        bounds: [
            [
                f32_down(lo.x - pad),
                f32_down(lo.y - pad),
                f32_down(lo.z - pad),
            ],
            [f32_up(hi.x + pad), f32_up(hi.y + pad), f32_up(hi.z + pad)],
        ],
        offset,
        meta: (count << 2) | axis,
    }
}

fn item_bounds(items: &[Item]) -> (Vec3, Vec3) {
    items.iter().fold(
        (Vec3::splat(Real::INFINITY), Vec3::splat(Real::NEG_INFINITY)),
        |(lo, hi), it| (lo.min(it.lo), hi.max(it.hi)),
    )
}

fn half_area(lo: Vec3, hi: Vec3) -> Real {
    let e = (hi - lo).max(Vec3::ZERO);
    e.x * e.y + e.y * e.z + e.z * e.x
}

/// The bin of a centroid coordinate.
#[inline]
fn bin_of(c: Real, lo: Real, scale: Real, bins: usize) -> usize {
    // `as usize` saturates (negative or NaN → 0), so no input can index out of range.
    (((c - lo) * scale) as usize).min(bins - 1)
}

/// Builds the subtree over `items` (reordered in place into leaf order); the
/// returned nodes' offsets are relative to the subtree's first node and first item.
fn build_rec(items: &mut [Item], ctx: BuildCtx, depth: usize) -> Vec<Node> {
    let n = items.len();
    let (lo, hi) = item_bounds(items);
    let leaf = |items: &[Item]| vec![padded_node(lo, hi, ctx.pad, 0, items.len() as u32, 0)];
    if n == 1 || depth >= MAX_DEPTH {
        return leaf(items);
    }
    // Bin the centroids along each axis and sweep for the cheapest split (Wald 2007).
    let (clo, chi) = items.iter().fold(
        (Vec3::splat(Real::INFINITY), Vec3::splat(Real::NEG_INFINITY)),
        |(a, b), it| (a.min(it.centroid), b.max(it.centroid)),
    );
    let bins = ctx.opts.bins.clamp(2, 64);
    let parent_area = half_area(lo, hi);
    let mut best: Option<(Real, usize, usize)> = None; // (cost, axis, first right bin)
    for axis in 0..3 {
        let extent = chi[axis] - clo[axis];
        if extent.is_nan() || extent <= 0.0 || !extent.is_finite() {
            continue;
        }
        let scale = bins as Real / extent;
        let mut count = [0usize; 64];
        let mut blo = [Vec3::splat(Real::INFINITY); 64];
        let mut bhi = [Vec3::splat(Real::NEG_INFINITY); 64];
        for it in items.iter() {
            let b = bin_of(it.centroid[axis], clo[axis], scale, bins);
            count[b] += 1;
            blo[b] = blo[b].min(it.lo);
            bhi[b] = bhi[b].max(it.hi);
        }
        // Right-to-left sweep: area × count of bins i.. for each i.
        let mut right_cost = [0.0; 64];
        let (mut rlo, mut rhi, mut rn) = (blo[bins - 1], bhi[bins - 1], 0usize);
        for i in (1..bins).rev() {
            rlo = rlo.min(blo[i]);
            rhi = rhi.max(bhi[i]);
            rn += count[i];
            right_cost[i] = if rn > 0 {
                half_area(rlo, rhi) * rn as Real
            } else {
                -1.0
            };
        }
        let (mut llo, mut lhi, mut ln) = (blo[0], bhi[0], 0usize);
        for i in 1..bins {
            llo = llo.min(blo[i - 1]);
            lhi = lhi.max(bhi[i - 1]);
            ln += count[i - 1];
            if ln == 0 || ln == n || right_cost[i] < 0.0 {
                continue;
            }
            let cost = half_area(llo, lhi) * ln as Real + right_cost[i];
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, i));
            }
        }
    }
    let split_cost = best.map(|(c, _, _)| {
        ctx.opts.traversal_cost
            + if parent_area > 0.0 {
                c / parent_area
            } else {
                n as Real
            }
    });
    let mid = match best {
        Some((_, axis, split)) => {
            if n <= ctx.opts.max_leaf && split_cost.is_some_and(|c| c >= n as Real) {
                return leaf(items);
            }
            // Partition in place: bins < split to the left.
            let extent = chi[axis] - clo[axis];
            let scale = bins as Real / extent;
            let mut left = 0;
            for i in 0..n {
                if bin_of(items[i].centroid[axis], clo[axis], scale, bins) < split {
                    items.swap(i, left);
                    left += 1;
                }
            }
            (left, axis)
        }
        None => {
            // All centroids coincide: no plane separates them.
            if n <= ctx.opts.max_leaf {
                return leaf(items);
            }
            let e = hi - lo;
            let axis = if e.x >= e.y && e.x >= e.z {
                0
            } else if e.y >= e.z {
                1
            } else {
                2
            };
            (n / 2, axis)
        }
    };
    let (mid, axis) = mid;
    let (left_items, right_items) = items.split_at_mut(mid);
    let (left, mut right) = if n > PARALLEL_MIN {
        rayon::join(
            || build_rec(left_items, ctx, depth + 1),
            || build_rec(right_items, ctx, depth + 1),
        )
    } else {
        (
            build_rec(left_items, ctx, depth + 1),
            build_rec(right_items, ctx, depth + 1),
        )
    };
    // Concatenate [this, left…, right…], shifting the right subtree's offsets.
    let right_base = 1 + left.len() as u32;
    for node in &mut right {
        node.offset += if node.count() > 0 {
            mid as u32
        } else {
            right_base
        };
    }
    let mut nodes = Vec::with_capacity(1 + left.len() + right.len());
    nodes.push(padded_node(lo, hi, ctx.pad, right_base, 0, axis as u32));
    for node in left.iter().map(|n| {
        let mut n = *n;
        if n.count() == 0 {
            n.offset += 1;
        }
        n
    }) {
        nodes.push(node);
    }
    nodes.extend_from_slice(&right);
    nodes
}

/// A 4-wide node (Dammertz et al. 2008, "Shallow Bounding Volume Hierarchies
/// for Fast SIMD Ray Tracing of Incoherent Rays"): the boxes of up to four
/// children as rows (min x, y, z, max x, y, z) of four `f32` lanes, so that one
/// vectorised slab test covers all four. A child with `count` > 0 is a leaf of
/// `count` primitives from `child`; with `count` 0 it is the node `child`. An
/// unused slot has an inverted box (min +∞, max −∞) that no ray meets.
/// 128 bytes: 32 bytes per child.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
struct Node4 {
    b: [[f32; 4]; 6],
    child: [u32; 4],
    count: [u32; 4],
}

impl Node4 {
    /// The primitive count of child k (0 for an inner node or an unused slot).
    #[inline(always)]
    fn count(&self, k: usize) -> u32 {
        self.count[k]
    }

    /// Bit k set when child k is a leaf (unused slots are not).
    #[cfg(not(target_arch = "x86_64"))]
    #[inline(always)]
    fn leaf_bits(&self) -> u32 {
        u32::from(self.count(0) != 0)
            | (u32::from(self.count(1) != 0) << 1)
            | (u32::from(self.count(2) != 0) << 2)
            | (u32::from(self.count(3) != 0) << 3)
    }

    /// Bit k set when child k is a leaf (unused slots are not).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn leaf_bits(&self) -> u32 {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of every x86-64 target; `count` is 16 bytes at a
        // 16-byte aligned offset of the 64-byte aligned node.
        unsafe {
            let c = _mm_load_si128(self.count.as_ptr().cast());
            let zero = _mm_cmpeq_epi32(c, _mm_setzero_si128());
            (!_mm_movemask_ps(_mm_castsi128_ps(zero)) & 0xf) as u32
        }
    }
}

impl Node4 {
    /// Bit k set when child k is a one-primitive leaf whose primitive (in leaf
    /// order) is `skip[0]` or `skip[1]`.
    #[cfg(not(target_arch = "x86_64"))]
    #[inline(always)]
    fn single_bits(&self, skip: [u32; 2]) -> u32 {
        let mut bits = 0;
        for k in 0..4 {
            let is = self.count(k) == 1 && (self.child[k] == skip[0] || self.child[k] == skip[1]);
            bits |= u32::from(is) << k;
        }
        bits
    }

    /// Bit k set when child k is a one-primitive leaf whose primitive (in leaf
    /// order) is `skip[0]` or `skip[1]`.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn single_bits(&self, skip: [u32; 2]) -> u32 {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of every x86-64 target; `child` and `count` are
        // 16 bytes each at 16-byte aligned offsets of the 64-byte aligned node.
        unsafe {
            let c = _mm_load_si128(self.child.as_ptr().cast());
            let n = _mm_load_si128(self.count.as_ptr().cast());
            let same = _mm_or_si128(
                _mm_cmpeq_epi32(c, _mm_set1_epi32(skip[0] as i32)),
                _mm_cmpeq_epi32(c, _mm_set1_epi32(skip[1] as i32)),
            );
            let single = _mm_cmpeq_epi32(n, _mm_set1_epi32(1));
            _mm_movemask_ps(_mm_castsi128_ps(_mm_and_si128(same, single))) as u32
        }
    }
}

const EMPTY_NODE4: Node4 = Node4 {
    b: [
        [f32::INFINITY; 4],
        [f32::INFINITY; 4],
        [f32::INFINITY; 4],
        [f32::NEG_INFINITY; 4],
        [f32::NEG_INFINITY; 4],
        [f32::NEG_INFINITY; 4],
    ],
    child: [0; 4],
    count: [0; 4],
};

fn node_half_area(n: &Node) -> Real {
    let lo = Vec3::from_array(n.bounds[0].map(Real::from));
    let hi = Vec3::from_array(n.bounds[1].map(Real::from));
    half_area(lo, hi)
}

/// Collapses the binary tree under `idx` into 4-wide nodes appended to `out`
/// (depth first); returns the new node's index. Each wide node takes the binary
/// node's children and repeatedly opens the interior child of largest area.
fn collapse(bin: &[Node], idx: usize, out: &mut Vec<Node4>) -> u32 {
    let mut kids: Vec<usize> = vec![idx + 1, bin[idx].offset as usize];
    while kids.len() < 4 {
        let open = kids
            .iter()
            .enumerate()
            .filter(|(_, k)| bin[**k].count() == 0)
            .max_by(|a, b| node_half_area(&bin[*a.1]).total_cmp(&node_half_area(&bin[*b.1])))
            .map(|(j, _)| j);
        let Some(j) = open else { break };
        let k = kids[j];
        kids[j] = k + 1;
        kids.insert(j + 1, bin[k].offset as usize);
    }
    let me = out.len();
    out.push(EMPTY_NODE4);
    let mut node = EMPTY_NODE4;
    for (slot, &k) in kids.iter().enumerate() {
        let n = &bin[k];
        for a in 0..3 {
            node.b[a][slot] = n.bounds[0][a];
            node.b[3 + a][slot] = n.bounds[1][a];
        }
        if n.count() > 0 {
            node.child[slot] = n.offset;
            node.count[slot] = n.count();
        } else {
            node.child[slot] = collapse(bin, k, out);
        }
    }
    out[me] = node;
    me as u32
}

/// The 4-wide tree of a binary one (a lone leaf becomes one slot of a root).
fn widen(bin: &[Node]) -> Vec<Node4> {
    let mut out = Vec::with_capacity(bin.len() / 2 + 1);
    match bin.first() {
        None => {}
        Some(root) if root.count() > 0 => {
            let mut node = EMPTY_NODE4;
            for a in 0..3 {
                node.b[a][0] = root.bounds[0][a];
                node.b[3 + a][0] = root.bounds[1][a];
            }
            node.child[0] = root.offset;
            node.count[0] = root.count();
            out.push(node);
        }
        Some(_) => {
            collapse(bin, 0, &mut out);
        }
    }
    out
}

/// The SAH cost of a binary tree (see [`BvhStats::sah_cost`]).
fn sah_cost(bin: &[Node], traversal_cost: Real) -> Real {
    let Some(root) = bin.first() else { return 0.0 };
    let root_area = node_half_area(root).max(Real::MIN_POSITIVE);
    bin.iter()
        .map(|n| {
            let w = if n.count() > 0 {
                n.count() as Real
            } else {
                traversal_cost
            };
            w * node_half_area(n) / root_area
        })
        .sum()
}

impl Bvh {
    /// Builds the hierarchy over `polygons` with [`BvhOptions::default`];
    /// primitive ids are their indices.
    pub fn build(polygons: &[Polygon]) -> Bvh {
        Bvh::build_with(polygons, &BvhOptions::default())
    }

    /// Builds the hierarchy over `polygons` with the given options.
    pub fn build_with(polygons: &[Polygon], opts: &BvhOptions) -> Bvh {
        use rayon::prelude::*;
        let mut items: Vec<Item> = polygons
            .par_iter()
            .enumerate()
            .map(|(i, p)| {
                let b = p.bbox();
                Item {
                    lo: b.min,
                    hi: b.max,
                    centroid: b.center(),
                    index: i as u32,
                }
            })
            .collect();
        let (lo, hi) = item_bounds(&items);
        let scale = if items.is_empty() {
            1.0
        } else {
            let r = lo.abs().max(hi.abs()).max_element().max((hi - lo).length());
            if r > 0.0 { r } else { 1.0 }
        };
        let pad = 1e-5 * scale;
        let ctx = BuildCtx { opts: *opts, pad };
        let binary = if items.is_empty() {
            Vec::new()
        } else {
            build_rec(&mut items, ctx, 0)
        };
        let nodes = widen(&binary);
        let prims_empty = items.is_empty();
        let mut rank = vec![u32::MAX; items.len()];
        for (pos, it) in items.iter().enumerate() {
            rank[it.index as usize] = pos as u32;
        }
        let prims = items
            .par_iter()
            .map(|it| Prim::new(&polygons[it.index as usize], it.index))
            .collect();
        Bvh {
            nodes,
            sah_cost: sah_cost(&binary, opts.traversal_cost),
            prims,
            scene: Aabb {
                min: lo - Vec3::splat(pad),
                max: hi + Vec3::splat(pad),
            },
            safe_radius: 32.0 * scale,
            rank,
            max_coordinate: if prims_empty {
                0.0
            } else {
                lo.abs().max(hi.abs()).max_element()
            },
        }
    }

    /// The leaf-order position of primitive `id` (u32::MAX when out of range).
    #[inline(always)]
    fn rank_of(&self, id: u32) -> u32 {
        self.rank.get(id as usize).copied().unwrap_or(u32::MAX)
    }

    /// The number of primitives.
    pub fn len(&self) -> usize {
        self.prims.len()
    }

    /// True when built over no polygons.
    pub fn is_empty(&self) -> bool {
        self.prims.is_empty()
    }

    /// The number of (4-wide) nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// The shape of the tree: node and leaf counts, depth, leaf sizes, SAH cost.
    pub fn stats(&self) -> BvhStats {
        let mut s = BvhStats {
            primitives: self.prims.len(),
            nodes: self.nodes.len(),
            leaves: 0,
            max_depth: 0,
            max_leaf_size: 0,
            sah_cost: self.sah_cost,
        };
        if self.nodes.is_empty() {
            return s;
        }
        let mut stack = vec![(0usize, 0usize)];
        while let Some((i, depth)) = stack.pop() {
            let n = &self.nodes[i];
            for k in 0..4 {
                if n.b[0][k] > n.b[3][k] {
                    continue;
                }
                if n.count(k) > 0 {
                    s.leaves += 1;
                    s.max_depth = s.max_depth.max(depth + 1);
                    s.max_leaf_size = s.max_leaf_size.max(n.count(k) as usize);
                } else {
                    stack.push((n.child[k] as usize, depth + 1));
                }
            }
        }
        s
    }

    /// Checks the tree's invariants (a test aid, parry style): every node box holds
    /// its children's boxes and every leaf box its primitives' vertices, every
    /// primitive sits in exactly one leaf, offsets are in range, unused slots
    /// come last, and the depth fits the traversal stack.
    ///
    /// # Panics
    /// With a message naming the node, when an invariant fails.
    pub fn assert_well_formed(&self) {
        if self.nodes.is_empty() {
            assert!(
                self.prims.is_empty(),
                "no nodes but {} primitives",
                self.prims.len()
            );
            return;
        }
        let mut seen = vec![false; self.prims.len()];
        // (node, depth, the parent's box of this node)
        let mut stack = vec![(0usize, 0usize, None::<[[f32; 3]; 2]>)];
        while let Some((i, depth, parent)) = stack.pop() {
            assert!(i < self.nodes.len(), "node index {i} out of range");
            assert!(depth <= MAX_DEPTH, "node {i} at depth {depth}");
            let n = &self.nodes[i];
            let mut used = 4;
            for k in 0..4 {
                let bx = [
                    [n.b[0][k], n.b[1][k], n.b[2][k]],
                    [n.b[3][k], n.b[4][k], n.b[5][k]],
                ];
                if bx[0][0] > bx[1][0] {
                    used = used.min(k);
                    continue;
                }
                assert!(k < used, "node {i}: slot {k} used after an unused one");
                if let Some(pb) = parent {
                    for a in 0..3 {
                        assert!(
                            pb[0][a] <= bx[0][a] && bx[1][a] <= pb[1][a],
                            "node {i} slot {k} box {bx:?} outside its parent's {pb:?}"
                        );
                    }
                }
                let count = n.count(k) as usize;
                if count == 0 {
                    stack.push((n.child[k] as usize, depth + 1, Some(bx)));
                    continue;
                }
                let first = n.child[k] as usize;
                assert!(
                    first + count <= self.prims.len(),
                    "node {i} slot {k} primitives out of range"
                );
                for p in &self.prims[first..first + count] {
                    let id = p.id as usize;
                    assert!(!seen[id], "primitive {id} in two leaves");
                    seen[id] = true;
                    let mut verts = vec![p.v0, p.v0 + p.e1, p.v0 + p.e2];
                    if p.quad {
                        verts.push(p.v0 + p.e3);
                    }
                    for v in verts {
                        for a in 0..3 {
                            assert!(
                                Real::from(bx[0][a]) <= v[a] && v[a] <= Real::from(bx[1][a]),
                                "node {i} slot {k} box {bx:?} misses vertex {v} of primitive {id}"
                            );
                        }
                    }
                }
            }
            assert!(used >= 1, "node {i} has no children");
        }
        assert!(seen.iter().all(|&s| s), "a primitive is in no leaf");
    }

    /// The common case of the f32 ray setup (origin near the scene, t_min ≥ 0,
    /// a finite direction of sane length): the power-of-two direction scale and
    /// its inverse; `None` sends the ray to [`Bvh::setup_slow`].
    #[inline(always)]
    fn fast_scale(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: Real,
        t_max: Real,
    ) -> Option<(Real, Real)> {
        let r = self.safe_radius;
        let a = dir.abs();
        // Each comparison fails for NaN, so `fast` implies finite inputs.
        let fast = origin.x.abs() <= r
            && origin.y.abs() <= r
            && origin.z.abs() <= r
            && a.x < 1e280
            && a.y < 1e280
            && a.z < 1e280
            && t_min >= 0.0
            && t_max >= t_min;
        let m = a.x.max(a.y).max(a.z);
        // Directions of moderate length need no rescaling (see `Ray32::new`).
        if fast && (1.0 / 1024.0..=1024.0).contains(&m) {
            Some((1.0, 1.0))
        } else {
            (fast && m > 1e-280).then(|| pow2_scale(m))
        }
    }

    /// The f32 ray for far origins, negative t_min and degenerate rays, or why
    /// there is none.
    #[cold]
    #[inline(never)]
    fn setup_slow(&self, origin: Vec3, dir: Vec3, t_min: Real, t_max: Real) -> Setup {
        if !(origin.is_finite() && dir.is_finite() && t_min <= t_max && !t_min.is_nan()) {
            return Setup::Degenerate;
        }
        let m = dir.abs().max_element();
        if !(m > 1e-280 && m < 1e280) {
            return Setup::Degenerate;
        }
        // Move a far origin (or the start of a ray with t_min < 0) onto the scene box.
        let (mut enter, mut exit) = (t_min, t_max);
        for a in 0..3 {
            if dir[a] == 0.0 {
                if origin[a] < self.scene.min[a] || origin[a] > self.scene.max[a] {
                    return Setup::Miss;
                }
                continue;
            }
            let t0 = (self.scene.min[a] - origin[a]) / dir[a];
            let t1 = (self.scene.max[a] - origin[a]) / dir[a];
            enter = enter.max(t0.min(t1));
            exit = exit.min(t0.max(t1));
        }
        if enter.is_nan() || exit.is_nan() || enter > exit {
            return Setup::Miss;
        }
        if !enter.is_finite() {
            return Setup::Degenerate;
        }
        let t_shift = enter;
        let o = origin + t_shift * dir;
        if o.abs().max_element() > self.safe_radius {
            return Setup::Degenerate;
        }
        let (scale, inv_scale) = pow2_scale(m);
        Setup::Ray(Ray32::new(
            o,
            dir * inv_scale,
            (t_min - t_shift).max(0.0) * scale,
            (t_max - t_shift) * scale,
            t_shift,
            scale,
        ))
    }

    /// True when some polygon other than `ignore[0]` and `ignore[1]` crosses the
    /// open segment from `p` to `q`, i.e. the segment p + t·(q − p) for t in
    /// [`SEGMENT_T_RANGE`] = (1e-9, 1 − 1e-9): the relative margin at each end
    /// keeps surface points from hitting their own surface.
    #[inline]
    pub fn occluded(&self, p: Vec3, q: Vec3, ignore: [u32; 2]) -> bool {
        let scale = p.abs().max_element() + q.abs().max_element() + self.max_coordinate;
        let (t_min, t_max) = SEGMENT_T_RANGE;
        let d = q - p;
        let skip = [self.rank_of(ignore[0]), self.rank_of(ignore[1])];
        self.any_hit(p, d, t_min, t_max, skip, |pr: &Prim| {
            // One branch for the cheap tests (`&`, not `&&`), then the exact one.
            (pr.id != ignore[0]) & (pr.id != ignore[1]) & !pr.segment_misses(p, q, scale)
                && pr.hit(p, d, t_min, t_max).is_some()
        })
    }

    /// True when some polygon other than `ignore[0]` and `ignore[1]` meets the ray
    /// origin + t·dir for t in (t_min, t_max) (any hit, first found).
    pub fn occluded_ray(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: Real,
        t_max: Real,
        ignore: [u32; 2],
    ) -> bool {
        let skip = [self.rank_of(ignore[0]), self.rank_of(ignore[1])];
        self.any_hit(origin, dir, t_min, t_max, skip, |p: &Prim| {
            p.id != ignore[0] && p.id != ignore[1] && p.hit(origin, dir, t_min, t_max).is_some()
        })
    }

    /// The any-hit traversal: true when `hit` accepts a primitive in a leaf whose
    /// box the ray meets.
    #[inline(always)]
    fn any_hit(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: Real,
        t_max: Real,
        skip: [u32; 2],
        hit: impl Fn(&Prim) -> bool,
    ) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        if let Some((scale, inv_scale)) = self.fast_scale(origin, dir, t_min, t_max) {
            let ray = Ray32::new(
                origin,
                dir * inv_scale,
                t_min * scale,
                t_max * scale,
                0.0,
                scale,
            );
            return self.any_hit_from(&ray, skip, &hit);
        }
        match self.setup_slow(origin, dir, t_min, t_max) {
            Setup::Ray(ray) => self.any_hit_from(&ray, skip, &hit),
            Setup::Miss => false,
            Setup::Degenerate => self.prims.iter().any(&hit),
        }
    }

    #[inline(always)]
    fn any_hit_from(&self, ray: &Ray32, skip: [u32; 2], hit: &impl Fn(&Prim) -> bool) -> bool {
        // 256 ≥ STACK + 4 entries, indexed modulo 256 so no bounds check is needed.
        let mut stack = [std::mem::MaybeUninit::<u32>::uninit(); 256];
        let mut sp = 0;
        let mut idx = 0usize;
        loop {
            debug_assert!(idx < self.nodes.len());
            // SAFETY: idx is the root (the tree is not empty) or an inner child
            // index, which the build sets to a node of `nodes` (checked by
            // `assert_well_formed`).
            let node = unsafe { self.nodes.get_unchecked(idx) };
            let (mask, _) = ray.hits4(node);
            let leaves = node.leaf_bits();
            // Leaves first (any hit ends the query), then push the inner nodes;
            // one-primitive leaves holding an ignored primitive are dropped here.
            let mut hit_leaves = mask & leaves & !node.single_bits(skip);
            while hit_leaves != 0 {
                let k = hit_leaves.trailing_zeros() as usize;
                hit_leaves &= hit_leaves - 1;
                let first = node.child[k] as usize;
                let count = node.count(k) as usize;
                debug_assert!(first + count <= self.prims.len());
                // SAFETY: a leaf's primitives first..first + count lie in `prims`
                // by construction (checked by `assert_well_formed`).
                let prims = unsafe { self.prims.get_unchecked(first..first + count) };
                let found = if count == 1 {
                    hit(&prims[0])
                } else {
                    prims.iter().any(hit)
                };
                if found {
                    return true;
                }
            }
            // Push the inner children hit without branches: every child is
            // written, and the top advances past those hit.
            let inner = mask & !leaves;
            for k in 0..4 {
                stack[sp & 255].write(node.child[k]);
                sp += ((inner >> k) & 1) as usize;
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            // SAFETY: entries below `sp` (< STACK) were all written above.
            idx = unsafe { stack[sp & 255].assume_init() } as usize;
        }
    }

    /// True when `accept` holds for the id of some polygon whose box may
    /// overlap `query` widened by `tol` on every side (the tree's boxes are
    /// conservative, so every polygon whose own box overlaps is offered; a
    /// few whose box does not may be too). Stops at the first accepted.
    pub fn any_in_box(&self, query: &Aabb, tol: Real, mut accept: impl FnMut(u32) -> bool) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let lo = query.min - Vec3::splat(tol);
        let hi = query.max + Vec3::splat(tol);
        // 256 ≥ STACK + 4 entries, as in the ray traversals: no allocation.
        let mut stack = [0u32; 256];
        let mut sp = 0usize;
        let mut idx = 0usize;
        loop {
            let node = &self.nodes[idx];
            for k in 0..4 {
                let overlaps = (0..3).all(|a| {
                    Real::from(node.b[a][k]) <= hi[a] && Real::from(node.b[3 + a][k]) >= lo[a]
                });
                if !overlaps {
                    continue;
                }
                let count = node.count(k) as usize;
                if count == 0 {
                    stack[sp & 255] = node.child[k];
                    sp += 1;
                    continue;
                }
                let first = node.child[k] as usize;
                if self.prims[first..first + count]
                    .iter()
                    .any(|p| accept(p.id))
                {
                    return true;
                }
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            idx = stack[sp & 255] as usize;
        }
    }

    /// [`Bvh::occluded`] for each segment, in order, on the calling thread.
    pub fn occluded_batch(&self, segments: &[Segment], out: &mut Vec<bool>) {
        out.clear();
        out.extend(segments.iter().map(|s| self.occluded(s.p, s.q, s.ignore)));
    }

    /// [`Bvh::occluded`] for each segment, in order, on all rayon threads.
    pub fn par_occluded_batch(&self, segments: &[Segment]) -> Vec<bool> {
        use rayon::prelude::*;
        segments
            .par_iter()
            .with_min_len(256)
            .map(|s| self.occluded(s.p, s.q, s.ignore))
            .collect()
    }

    /// The nearest polygon hit by the ray origin + t·dir for t in (t_min, t_max),
    /// skipping primitive `ignore` (use [`NO_PRIMITIVE`] to skip none). Among hits
    /// at the same t the lowest primitive id wins; within a quad, fan triangle 0
    /// wins (as [`super::intersect::ray_polygon`]).
    pub fn closest_hit(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: Real,
        t_max: Real,
        ignore: u32,
    ) -> Option<Hit> {
        if self.nodes.is_empty() {
            return None;
        }
        let skip = [self.rank_of(ignore), u32::MAX];
        let o_scale = origin.abs().max_element() + self.max_coordinate;
        let d_scale = dir.abs().max_element();
        let forward = t_min >= 0.0;
        let test = |p: &Prim| {
            if p.id == ignore || (forward && p.ray_misses(origin, dir, o_scale, d_scale)) {
                None
            } else {
                p.hit(origin, dir, t_min, t_max)
            }
        };
        if let Some((scale, inv_scale)) = self.fast_scale(origin, dir, t_min, t_max) {
            let mut ray = Ray32::new(
                origin,
                dir * inv_scale,
                t_min * scale,
                t_max * scale,
                0.0,
                scale,
            );
            return self.closest_from(&mut ray, skip, &test);
        }
        match self.setup_slow(origin, dir, t_min, t_max) {
            Setup::Ray(mut ray) => self.closest_from(&mut ray, skip, &test),
            Setup::Miss => None,
            Setup::Degenerate => {
                let mut best = None;
                for p in &self.prims {
                    if let Some((h, sub)) = test(p) {
                        keep_nearer(&mut best, p.id, h, sub);
                    }
                }
                best
            }
        }
    }

    #[inline(always)]
    fn closest_from(
        &self,
        ray: &mut Ray32,
        skip: [u32; 2],
        test: &impl Fn(&Prim) -> Option<(TriangleHit, u8)>,
    ) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        // Stack entries: a node and the f32 entry distance of its box.
        let mut stack = [std::mem::MaybeUninit::<(u32, f32)>::uninit(); 256];
        let mut sp = 0;
        let mut idx = 0usize;
        loop {
            debug_assert!(idx < self.nodes.len());
            // SAFETY: as in `any_hit_from`.
            let node = unsafe { self.nodes.get_unchecked(idx) };
            let (mask, tn) = ray.hits4(node);
            let leaves = node.leaf_bits();
            // Test the leaves hit now (each hit lowers the far end)…
            let mut hit_leaves = mask & leaves & !node.single_bits(skip);
            while hit_leaves != 0 {
                let k = hit_leaves.trailing_zeros() as usize;
                hit_leaves &= hit_leaves - 1;
                if tn[k] > ray.t_max {
                    continue;
                }
                let first = node.child[k] as usize;
                let count = node.count(k) as usize;
                debug_assert!(first + count <= self.prims.len());
                // SAFETY: as in `any_hit_from`.
                let prims = unsafe { self.prims.get_unchecked(first..first + count) };
                for p in prims {
                    if let Some((h, sub)) = test(p) {
                        if keep_nearer(&mut best, p.id, h, sub) {
                            ray.clip(h.t);
                        }
                    }
                }
            }
            // …then stack the inner children that start before it, farthest
            // first, so that the nearest pops next.
            let mut inner = mask & !leaves;
            let mut next = [(0.0f32, 0u32); 4];
            let mut n = 0;
            while inner != 0 {
                let k = inner.trailing_zeros() as usize;
                inner &= inner - 1;
                if tn[k] <= ray.t_max {
                    next[n] = (tn[k], node.child[k]);
                    n += 1;
                }
            }
            for i in 1..n {
                let mut j = i;
                while j > 0 && next[j - 1].0 < next[j].0 {
                    next.swap(j - 1, j);
                    j -= 1;
                }
            }
            for &(t, c) in &next[..n] {
                stack[sp & 255].write((c, t));
                sp += 1;
            }
            // Pop the next node whose box still starts before the nearest hit.
            loop {
                if sp == 0 {
                    return best;
                }
                sp -= 1;
                // SAFETY: entries below `sp` (< STACK) were all written above.
                let (c, t) = unsafe { stack[sp & 255].assume_init() };
                if t <= ray.t_max {
                    idx = c as usize;
                    break;
                }
            }
        }
    }
}

/// Makes `best` the hit (id, h, sub) when it is nearer, or as near with a lower
/// id (the brute-force loop's order); true when it did.
#[inline(always)]
fn keep_nearer(best: &mut Option<Hit>, id: u32, h: TriangleHit, sub: u8) -> bool {
    let better = match best {
        None => true,
        Some(b) => h.t < b.t || (h.t == b.t && id < b.primitive),
    };
    if better {
        *best = Some(Hit {
            t: h.t,
            primitive: id,
            u: h.u,
            v: h.v,
            sub,
        });
    }
    better
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn node_is_32_bytes() {
        assert_eq!(std::mem::size_of::<Node>(), 32);
    }

    #[test]
    fn rounding_is_outward() {
        for x in [0.1, -0.1, 1e-30, -3.3e7, 548.8, 0.0] {
            assert!(f32_down(x) as f64 <= x && f32_up(x) as f64 >= x, "{x}");
        }
    }
}
