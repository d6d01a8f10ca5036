//! The hemicube (Cohen & Greenberg 1985): what fraction of a point's hemisphere
//! does each polygon of the scene fill, nearest surface first? Every polygon is
//! clipped to the view frustum of each of the five faces (near plane and
//! horizon included), scan-converted at pixel centres into an item buffer with
//! a z-buffer, and each pixel adds its delta form factor to the polygon it shows.
//!
//! The delta form factors are Nusselt's: a pixel's share of the projected
//! hemisphere. Cohen & Greenberg evaluate them at pixel centres
//! (ΔF = ΔA / π(x² + y² + 1)² on the top face, z·ΔA / π(y² + z² + 1)² on the
//! sides); here each pixel's delta is the exact form factor of the pixel's
//! square from the cube's centre (the contour integral of [`super::analytic`]),
//! of which the classical formula is the midpoint rule, so that the deltas sum
//! to 1 to rounding and the only error left is the pixel aliasing.

use super::{Cost, analytic, quadrature};
use crate::geometry::Polygon;
use crate::math::{Real, Vec3};

/// `skip` value for [`Hemicube::row`] that skips no polygon.
pub const NO_SKIP: u32 = u32::MAX;

/// Tag of a pixel that shows the back of a polygon (an occluder that receives
/// nothing from the front). Polygon j's tag is j + 1; an empty pixel's word is 0.
pub(crate) const BACK: u32 = u32::MAX;

/// Where in its pixel the hemicube samples: the centre (Cohen & Greenberg).
pub const PIXEL_CENTRE: (Real, Real) = (0.5, 0.5);

/// The most vertices a triangle or quad has after clipping by five planes.
const MAX_CLIPPED: usize = 12;

/// A hemicube of a given resolution with its delta form factors, computed once
/// and shared (it is `Sync`); per-thread buffers live in [`HemicubeScratch`].
#[derive(Clone, Debug)]
pub struct Hemicube {
    resolution: usize,
    /// Top face, `resolution²` deltas, row-major (row = second face coordinate).
    top: Vec<Real>,
    /// One side face, `resolution × resolution/2` deltas, row 0 at the horizon;
    /// the four sides share it by symmetry.
    side: Vec<Real>,
    /// Running sums of `top` along each row, `resolution + 1` per row from 0,
    /// so that a run of pixels showing one polygon adds its deltas in O(1).
    top_prefix: Vec<Real>,
    /// The same for `side`.
    side_prefix: Vec<Real>,
}

/// Reusable buffers for [`Hemicube::row_into`]: the item and depth buffers and
/// the polygons in the hemicube's frame. One per thread; they grow to fit and
/// are kept between rows.
#[derive(Clone, Debug, Default)]
pub struct HemicubeScratch {
    /// The z-buffer and item buffer in one word per pixel: the inverse depth as
    /// f32 bits (normalised, positive, so it orders like the integer) above the
    /// polygon's tag, so that the nearest polygon is the largest word; 0 where empty.
    /// All zero between rows (the accumulation clears what it reads).
    buffer: Vec<u64>,
    prepared: Vec<Prepared>,
    row: Vec<Real>,
}

/// A polygon in the hemicube's frame (t, b, n) relative to the point.
#[derive(Clone, Copy, Debug, Default)]
struct Prepared {
    verts: [Vec3; 4],
    len: u8,
    /// Tag written to the buffer: the polygon's index + 1, or [`BACK`].
    tag: u32,
    /// The polygon's plane in the frame: normal · p = d.
    normal: Vec3,
    d: Real,
    /// Near-plane distance for this polygon (a tiny fraction of its distance).
    near: Real,
}

impl Hemicube {
    /// A hemicube whose top face has `resolution × resolution` pixels and whose
    /// four side faces have `resolution × resolution/2` (resolution rounded up to
    /// an even number ≥ 2), with its delta form factors.
    pub fn new(resolution: usize) -> Hemicube {
        let res = Hemicube::even_resolution(resolution);
        let half = res / 2;
        let px = 2.0 / res as Real;
        // The exact form factor of a square [a0, a1] × [b0, b1] on the plane w = 1
        // seen from the origin with normal ẑ (top), or on x = 1 with b the height (side).
        let top_delta = |i: usize, j: usize| {
            let (a0, b0) = (i as Real * px - 1.0, j as Real * px - 1.0);
            let (a1, b1) = (a0 + px, b0 + px);
            let q = Polygon::quad(
                Vec3::new(a0, b0, 1.0),
                Vec3::new(a0, b1, 1.0),
                Vec3::new(a1, b1, 1.0),
                Vec3::new(a1, b0, 1.0),
            );
            analytic::point_to_polygon(Vec3::ZERO, Vec3::Z, &q)
        };
        let side_delta = |i: usize, j: usize| {
            let (a0, b0) = (i as Real * px - 1.0, j as Real * px);
            let (a1, b1) = (a0 + px, b0 + px);
            let q = Polygon::quad(
                Vec3::new(1.0, a0, b0),
                Vec3::new(1.0, a0, b1),
                Vec3::new(1.0, a1, b1),
                Vec3::new(1.0, a1, b0),
            );
            analytic::point_to_polygon(Vec3::ZERO, Vec3::Z, &q)
        };
        // Compute one octant of the top and one half of a side; mirror the rest
        // (the top is symmetric under a ↔ −a, b ↔ −b and a ↔ b).
        let mut top = vec![0.0; res * res];
        for j in 0..half {
            for i in 0..=j {
                let v = top_delta(i, j);
                for (x, y) in [(i, j), (j, i)] {
                    let (mx, my) = (res - 1 - x, res - 1 - y);
                    top[y * res + x] = v;
                    top[y * res + mx] = v;
                    top[my * res + x] = v;
                    top[my * res + mx] = v;
                }
            }
        }
        let mut side = vec![0.0; res * half];
        for j in 0..half {
            for i in 0..half {
                let v = side_delta(i, j);
                side[j * res + i] = v;
                side[j * res + res - 1 - i] = v;
            }
        }
        let prefix = |d: &[Real]| {
            let mut out = Vec::with_capacity(d.len() / res * (res + 1));
            for row in d.chunks(res) {
                let mut acc = 0.0;
                out.push(0.0);
                for &x in row {
                    acc += x;
                    out.push(acc);
                }
            }
            out
        };
        Hemicube {
            resolution: res,
            top_prefix: prefix(&top),
            side_prefix: prefix(&side),
            top,
            side,
        }
    }

    /// The resolution [`Hemicube::new`] makes of `resolution`: rounded up to
    /// an even number ≥ 2 (saturating).
    pub fn even_resolution(resolution: usize) -> usize {
        resolution.max(2).saturating_add(1) & !1
    }

    /// Pixels along the top face's side (even).
    pub fn resolution(&self) -> usize {
        self.resolution
    }

    /// The top face's delta form factors, `resolution²`, row-major.
    pub fn top_deltas(&self) -> &[Real] {
        &self.top
    }

    /// One side face's delta form factors, `resolution × resolution/2`, row 0
    /// at the horizon (all four sides are the same by symmetry).
    pub fn side_deltas(&self) -> &[Real] {
        &self.side
    }

    /// The sum of all delta form factors of the five faces (1 to rounding).
    pub fn delta_sum(&self) -> Real {
        self.top.iter().sum::<Real>() + 4.0 * self.side.iter().sum::<Real>()
    }

    /// F(x → polygon j) for every j, visibility included: the hemicube at the
    /// point `x` with unit normal `n`, polygon `skip` left out (the one `x` lies
    /// on; [`NO_SKIP`] for none). Allocates its buffers; [`Hemicube::row_into`]
    /// reuses them.
    pub fn row(
        &self,
        polygons: &[Polygon],
        x: Vec3,
        n: Vec3,
        skip: u32,
        cost: &mut Cost,
    ) -> Vec<Real> {
        let mut out = vec![0.0; polygons.len()];
        self.row_into(
            polygons,
            x,
            n,
            skip,
            &mut HemicubeScratch::default(),
            &mut out,
            cost,
        );
        out
    }

    /// [`Hemicube::row`] into `out` (`out.len() == polygons.len()`, overwritten),
    /// with the caller's buffers.
    ///
    /// A polygon behind the point, seen from its back or edge-on receives 0;
    /// one seen from its back still hides what lies behind it. Neutral value:
    /// all zeros for a zero normal. Cost: one evaluation (one row).
    #[allow(clippy::too_many_arguments)]
    pub fn row_into(
        &self,
        polygons: &[Polygon],
        x: Vec3,
        n: Vec3,
        skip: u32,
        scratch: &mut HemicubeScratch,
        out: &mut [Real],
        cost: &mut Cost,
    ) {
        assert_eq!(out.len(), polygons.len(), "one output per polygon");
        out.fill(0.0);
        cost.form_factor_evals += 1;
        let n = n.normalize_or_zero();
        if n == Vec3::ZERO || !x.is_finite() {
            return;
        }
        let depth_scale = prepare(polygons, x, n, skip, &mut scratch.prepared);
        let res = self.resolution;
        let size = res * res;
        if scratch.buffer.len() < size {
            scratch.buffer.resize(size, 0);
        }
        for face in 0..5 {
            let rows = if face == 0 { res } else { res / 2 };
            let buffer = &mut scratch.buffer[..rows * res];
            for p in &scratch.prepared {
                rasterise(p, face, res, rows, depth_scale, PIXEL_CENTRE, buffer);
            }
            // Each run of pixels showing one polygon adds its delta form factors
            // (from the row's running sums); reading a pixel clears it for the next face.
            let prefix = if face == 0 {
                &self.top_prefix
            } else {
                &self.side_prefix
            };
            for (j, line) in buffer.chunks_exact_mut(res).enumerate() {
                let sums = &prefix[j * (res + 1)..(j + 1) * (res + 1)];
                let mut flush = |tag: u32, start: usize, end: usize| {
                    // Tag 0 (empty) and BACK wrap to indices past the end.
                    if let Some(o) = out.get_mut(tag.wrapping_sub(1) as usize) {
                        *o += sums[end] - sums[start];
                    }
                };
                let mut start = 0;
                let mut current = line[0] as u32;
                for (i, &word) in line.iter().enumerate().skip(1) {
                    let tag = word as u32;
                    if tag != current {
                        flush(current, start, i);
                        current = tag;
                        start = i;
                    }
                }
                flush(current, start, res);
                line.fill(0);
            }
        }
    }

    /// The item buffer of the hemicube at `x` (normal `n`, polygon `skip`
    /// left out), sampled at `sample` within each pixel ([`PIXEL_CENTRE`] is
    /// what [`Hemicube::row_into`] sums): per pixel the tag of the polygon it
    /// shows, j + 1 for polygon j's front, `u32::MAX` for a back, 0 for none.
    /// Laid out as one atlas of `resolution` columns: the top face's
    /// `resolution` rows, then the four side faces' `resolution/2` rows each
    /// (row 0 of a side at the horizon), the layout of
    /// [`GpuHemicube`](super::gpu::GpuHemicube). For comparing kernels
    /// pixel by pixel; allocates.
    pub fn items(
        &self,
        polygons: &[Polygon],
        x: Vec3,
        n: Vec3,
        skip: u32,
        sample: (Real, Real),
    ) -> Vec<u32> {
        let res = self.resolution;
        let mut atlas = vec![0; 3 * res * res];
        let n = n.normalize_or_zero();
        if n == Vec3::ZERO || !x.is_finite() {
            return atlas;
        }
        let mut prepared = Vec::new();
        let depth_scale = prepare(polygons, x, n, skip, &mut prepared);
        let mut buffer = vec![0u64; res * res];
        let mut start = 0;
        for face in 0..5 {
            let rows = if face == 0 { res } else { res / 2 };
            let buffer = &mut buffer[..rows * res];
            buffer.fill(0);
            for p in &prepared {
                rasterise(p, face, res, rows, depth_scale, sample, buffer);
            }
            for (o, &word) in atlas[start..start + rows * res]
                .iter_mut()
                .zip(buffer.iter())
            {
                *o = word as u32;
            }
            start += rows * res;
        }
        atlas
    }

    /// F_{i→j} for every j, visibility included, averaged over the polygon
    /// `polygons[from]`: one hemicube at each of its order × order Gauss–Legendre
    /// points, weighted by area (order 1 is the classical hemicube at the
    /// centre of a parallelogram). `out.len() == polygons.len()`; `out[from]` is 0.
    /// Cost: order² rows. Neutral value: all zeros for a zero-area polygon.
    pub fn polygon_row_into(
        &self,
        polygons: &[Polygon],
        from: usize,
        order: usize,
        scratch: &mut HemicubeScratch,
        out: &mut [Real],
        cost: &mut Cost,
    ) {
        assert_eq!(out.len(), polygons.len(), "one output per polygon");
        out.fill(0.0);
        let poly = polygons[from];
        let n = poly.normal();
        let mut row = std::mem::take(&mut scratch.row);
        row.resize(polygons.len(), 0.0);
        for (x, w) in placements(&poly, order) {
            self.row_into(polygons, x, n, from as u32, scratch, &mut row, cost);
            for (o, r) in out.iter_mut().zip(&row) {
                *o += w * r;
            }
        }
        scratch.row = row;
    }
}

/// Where [`Hemicube::polygon_row_into`] places its hemicubes on `poly`, with
/// their weights (summing to 1): the order × order Gauss–Legendre points of
/// the parameter square, weighted by area. None for a zero-area polygon.
pub fn placements(poly: &Polygon, order: usize) -> Vec<(Vec3, Real)> {
    let area = poly.area();
    if area <= 0.0 || !area.is_finite() {
        return Vec::new();
    }
    let rule = quadrature::rule(order);
    let mut out = Vec::with_capacity(rule.nodes.len() * rule.nodes.len());
    for (&v, &wv) in rule.nodes.iter().zip(&rule.weights) {
        for (&u, &wu) in rule.nodes.iter().zip(&rule.weights) {
            out.push((poly.point_at(u, v), wu * wv * poly.jacobian_at(u, v) / area));
        }
    }
    out
}

/// Brings every polygon but `skip` into the frame (t, b, n) at `x` (unit `n`),
/// once for all faces, leaving out those edge-on or below the horizon; returns
/// the inverse-depth normalisation (the farthest vertex's distance).
fn prepare(
    polygons: &[Polygon],
    x: Vec3,
    n: Vec3,
    skip: u32,
    prepared: &mut Vec<Prepared>,
) -> Real {
    let (t, b) = orthonormal_basis(n);
    // Bring every polygon into the frame (t, b, n) at x, once for all faces.
    prepared.clear();
    for (j, poly) in polygons.iter().enumerate() {
        if j as u32 == skip {
            continue;
        }
        let mut p = Prepared {
            len: poly.len() as u8,
            ..Default::default()
        };
        let mut scale: Real = 0.0;
        for (k, &v) in poly.vertices().iter().enumerate() {
            let d = v - x;
            p.verts[k] = Vec3::new(d.dot(t), d.dot(b), d.dot(n));
            scale = scale.max(p.verts[k].abs().max_element());
        }
        let pn = poly.normal();
        p.normal = Vec3::new(pn.dot(t), pn.dot(b), pn.dot(n));
        p.d = p.normal.dot(p.verts[0]);
        // Edge-on (x in the polygon's plane) or degenerate: no projected area.
        if p.d.abs() <= 1e-12 * scale || !p.d.is_finite() || p.normal == Vec3::ZERO {
            continue;
        }
        // Entirely below the horizon: invisible on every face.
        if p.verts[..p.len as usize].iter().all(|v| v.z <= 0.0) {
            continue;
        }
        p.tag = if p.d < 0.0 { j as u32 + 1 } else { BACK };
        p.near = 1e-9 * scale;
        prepared.push(p);
    }
    // Normalise inverse depths so that every visible one is ≥ 1 and fits an f32.
    prepared
        .iter()
        .map(|p| {
            p.verts[..p.len as usize]
                .iter()
                .map(|v| v.length())
                .fold(0.0, Real::max)
        })
        .fold(0.0, Real::max)
}

/// An orthonormal basis (t, b) perpendicular to the unit vector n, with
/// (t, b, n) right-handed (Duff et al. 2017).
pub(crate) fn orthonormal_basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0_f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let bb = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * bb, -sign * n.x),
        Vec3::new(bb, sign + n.y * n.y * a, -n.y),
    )
}

/// A point of the frame (t, b, n) in the coordinates (a, b, w) of `face`:
/// w along the face's axis, a across it, b up (the top face's b is the frame's b).
#[inline]
fn to_face(p: Vec3, face: usize) -> Vec3 {
    match face {
        0 => p,
        1 => Vec3::new(p.y, p.z, p.x),
        2 => Vec3::new(-p.y, p.z, -p.x),
        3 => Vec3::new(-p.x, p.z, p.y),
        _ => Vec3::new(p.x, p.z, -p.y),
    }
}

/// The world directions of `face`'s coordinates (a, b, w) for the frame
/// (t, b, n): [`to_face`] of a frame point p is (a·r, b·r, w·r) for the world
/// offset r with p = (t·r, b·r, n·r).
pub(crate) fn face_axes(t: Vec3, b: Vec3, n: Vec3, face: usize) -> [Vec3; 3] {
    match face {
        0 => [t, b, n],
        1 => [b, n, t],
        2 => [-b, n, -t],
        3 => [-t, n, b],
        _ => [t, n, -b],
    }
}

/// Clips, projects and scan-converts one polygon onto one face's buffers.
fn rasterise(
    p: &Prepared,
    face: usize,
    res: usize,
    rows: usize,
    depth_scale: Real,
    (sx, sy): (Real, Real),
    buffer: &mut [u64],
) {
    // The frustum as half-spaces c · (a, b, w) + c0 ≥ 0: the four sides of the
    // face's pyramid (the sides' lower one is the horizon b ≥ 0) and the near plane.
    let planes: [(Vec3, Real); 5] = [
        (Vec3::new(-1.0, 0.0, 1.0), 0.0),
        (Vec3::new(1.0, 0.0, 1.0), 0.0),
        (Vec3::new(0.0, -1.0, 1.0), 0.0),
        if face == 0 {
            (Vec3::new(0.0, 1.0, 1.0), 0.0)
        } else {
            (Vec3::new(0.0, 1.0, 0.0), 0.0)
        },
        (Vec3::new(0.0, 0.0, 1.0), -p.near),
    ];
    let mut buf_a = [Vec3::ZERO; MAX_CLIPPED];
    let mut buf_b = [Vec3::ZERO; MAX_CLIPPED];
    let mut count = p.len as usize;
    for (dst, &v) in buf_a.iter_mut().zip(&p.verts[..count]) {
        *dst = to_face(v, face);
    }
    // Clip against each plane (Sutherland–Hodgman), skipping planes all vertices pass.
    for &(c, c0) in &planes {
        let (mut inside, mut outside) = (0, 0);
        for v in &buf_a[..count] {
            if c.dot(*v) + c0 >= 0.0 {
                inside += 1;
            } else {
                outside += 1;
            }
        }
        if inside == 0 {
            return;
        }
        if outside == 0 {
            continue;
        }
        let mut m = 0;
        let mut prev = buf_a[count - 1];
        let mut prev_f = c.dot(prev) + c0;
        for &cur in &buf_a[..count] {
            let cur_f = c.dot(cur) + c0;
            if (prev_f >= 0.0) != (cur_f >= 0.0) {
                let t = prev_f / (prev_f - cur_f);
                buf_b[m] = prev + t * (cur - prev);
                m += 1;
            }
            if cur_f >= 0.0 {
                buf_b[m] = cur;
                m += 1;
            }
            prev = cur;
            prev_f = cur_f;
        }
        count = m;
        std::mem::swap(&mut buf_a, &mut buf_b);
        if count < 3 {
            return;
        }
    }
    // Project to pixel coordinates: sa = a/w ∈ [-1, 1] → [0, res]; sb = b/w ∈
    // [-1, 1] (top) or [0, 1] (sides) → [0, rows].
    let half = res as Real * 0.5;
    let off = if face == 0 { 1.0 } else { 0.0 };
    let mut pts = [(0.0, 0.0); MAX_CLIPPED];
    let (mut ymin, mut ymax) = (Real::INFINITY, Real::NEG_INFINITY);
    for k in 0..count {
        let v = buf_a[k];
        let inv_w = 1.0 / v.z;
        let px = (v.x * inv_w + 1.0) * half;
        let py = (v.y * inv_w + off) * half;
        pts[k] = (px, py);
        ymin = ymin.min(py);
        ymax = ymax.max(py);
    }
    // Inverse depth along the face axis is affine in the screen coordinates:
    // 1/w = (N · (sa, sb, 1))/d, with sa = (i + sx)/half − 1, sb = (j + sy)/half − off.
    let nf = to_face(p.normal, face);
    let inv_d = depth_scale / p.d;
    let alpha = nf.x * inv_d / half;
    let beta = nf.y * inv_d / half;
    let gamma = (nf.x * (sx / half - 1.0) + nf.y * (sy / half - off) + nf.z) * inv_d;
    let j0 = ((ymin - sy).ceil().max(0.0)) as usize;
    let j1 = ((ymax - sy).ceil().min(rows as Real)).max(0.0) as usize;
    let pts = &pts[..count];
    for j in j0..j1 {
        let yc = j as Real + sy;
        // The span of this row: where the convex outline crosses the line y = yc.
        let (mut xl, mut xr) = (Real::INFINITY, Real::NEG_INFINITY);
        let mut prev = pts[count - 1];
        for &cur in pts {
            if (prev.1 <= yc) != (cur.1 <= yc) {
                let x = prev.0 + (yc - prev.1) * (cur.0 - prev.0) / (cur.1 - prev.1);
                xl = xl.min(x);
                xr = xr.max(x);
            }
            prev = cur;
        }
        if xl >= xr {
            continue;
        }
        let i0 = ((xl - sx).ceil().max(0.0)) as usize;
        let i1 = ((xr - sx).ceil().min(res as Real)).max(0.0) as usize;
        if i0 >= i1 {
            continue;
        }
        let line = &mut buffer[j * res + i0..j * res + i1];
        let mut inv = alpha * i0 as Real + beta * j as Real + gamma;
        let tag = p.tag as u64;
        for word in line {
            // Nearest surface wins: the larger inverse depth is the larger word
            // (|·| guards against a rounding-negative value at the outline).
            let key = (((inv as f32).abs().to_bits() as u64) << 32) | tag;
            *word = (*word).max(key);
            inv += alpha;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deltas_sum_to_one_and_match_nusselt_midpoint() {
        let cube = Hemicube::new(64);
        assert!(
            (cube.delta_sum() - 1.0).abs() < 1e-12,
            "{}",
            cube.delta_sum()
        );
        // The centre pixel of the top face: ΔF ≈ ΔA/π at the pole.
        let px: Real = 2.0 / 64.0;
        let c = cube.top_deltas()[32 * 64 + 32];
        let mid = {
            let (x, y) = (0.5 * px, 0.5 * px);
            px * px / (crate::math::PI * (x * x + y * y + 1.0).powi(2))
        };
        assert!((c - mid).abs() < 1e-3 * mid, "{c} vs {mid}");
    }

    #[test]
    fn face_axes_agree_with_to_face() {
        let n = Vec3::new(0.3, -0.5, 0.8).normalize();
        let (t, b) = orthonormal_basis(n);
        let r = Vec3::new(0.7, -1.3, 2.1);
        let p = Vec3::new(t.dot(r), b.dot(r), n.dot(r));
        for face in 0..5 {
            let [a, up, w] = face_axes(t, b, n, face);
            let q = to_face(p, face);
            assert!((q - Vec3::new(a.dot(r), up.dot(r), w.dot(r))).length() < 1e-14);
        }
    }

    #[test]
    fn basis_is_orthonormal() {
        for n in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::new(0.3, -0.5, 0.8).normalize(),
            Vec3::X,
        ] {
            let (t, b) = orthonormal_basis(n);
            assert!(t.dot(b).abs() < 1e-14 && t.dot(n).abs() < 1e-14);
            assert!((t.cross(b) - n).length() < 1e-14);
        }
    }
}
