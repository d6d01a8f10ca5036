//! Visibility V_ij ∈ [0, 1]: what fraction of the energy exchanged between two
//! polygons is unoccluded, F_occ / F? Estimated by casting k × k jittered
//! segments through the BVH (Wallace, Elmquist & Haines 1989; Hanrahan,
//! Salzman & Aupperle 1991 §4), each weighted by the form-factor kernel
//! cos θ_i cos θ_j / r² at its ends.
//!
//! The kernel weight matters where visibility correlates with the kernel:
//! through a narrow slot a wall sees the floor at grazing angles (a small
//! kernel) while the parts that face it well are hidden, and counting every
//! segment alike overstates the light that comes through.

use super::Cost;
use crate::geometry::{Bvh, Polygon, PolygonWarp, Rng, stratified_points};
use crate::math::{Real, Vec3};
use std::cmp::Ordering;

/// How visibility is sampled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VisibilityOptions {
    /// Strata per side k: k × k segments are cast (default: 4; 0 is taken as 1).
    pub samples: usize,
    /// Seed of the jitter (default: 0).
    pub seed: u64,
}

impl Default for VisibilityOptions {
    fn default() -> Self {
        VisibilityOptions {
            samples: 4,
            seed: 0,
        }
    }
}

/// The kernel-weighted fraction of k × k jittered segments between `a` and
/// `b` that [`Bvh::occluded`] finds unoccluded, ignoring the BVH primitives
/// `a_id` and `b_id` (the input patches `a` and `b` lie on; pass
/// [`crate::geometry::NO_PRIMITIVE`] for none): Σ w·K·v / Σ w·K with K =
/// cos θ_a cos θ_b / r², a ratio estimate of F_occ / F (consistent; its bias
/// is of order 1/k²).
///
/// Segment s joins stratum s of `a` to stratum π(s) of `b` (π a random
/// permutation of the k² strata), each point jittered in its stratum; each segment is weighted
/// by the product of its ends' area weights (1 for triangles and parallelograms)
/// and by the kernel.
/// Deterministic: the jitter comes from `Rng::with_stream(seed, ids)`. Symmetric:
/// `visibility(a, b) == visibility(b, a)` bit for bit, because the pair is put in
/// a canonical order first.
///
/// Only segments that leave each polygon on its front side count (the part of
/// a polygon behind the other's plane exchanges no energy with it, and the
/// kernels already clip it away); when no sampled segment does, every segment
/// counts alike.
///
/// Cost: k² rays, added to `cost.rays`. Neutral value: 1 (unoccluded) when every
/// weight is zero (degenerate polygons).
pub fn visibility(
    bvh: &Bvh,
    a: &Polygon,
    a_id: u32,
    b: &Polygon,
    b_id: u32,
    opts: &VisibilityOptions,
    cost: &mut Cost,
) -> Real {
    // Put the pair in a canonical order so that V_ab and V_ba cast the same segments.
    let swap = match a_id.cmp(&b_id) {
        Ordering::Greater => true,
        Ordering::Less => false,
        Ordering::Equal => {
            let (ca, cb) = (a.centroid().to_array(), b.centroid().to_array());
            ca.iter()
                .zip(&cb)
                .map(|(x, y)| x.total_cmp(y))
                .find(|o| o.is_ne())
                == Some(Ordering::Greater)
        }
    };
    let (p, p_id, q, q_id) = if swap {
        (b, b_id, a, a_id)
    } else {
        (a, a_id, b, b_id)
    };
    let k = opts.samples.max(1);
    let count = k * k;
    let stream = ((p_id as u64) << 32) | q_id as u64;
    let mut rng = Rng::with_stream(opts.seed, stream);
    // A random permutation of the strata pairs stratum s of p with stratum
    // π(s) of q, so that each side is stratified and the pairing is not.
    let key = rng.next_u32();
    let inv = 1.0 / k as Real;
    let (p_normal, q_normal) = (p.normal(), q.normal());
    // Segments with an end behind the other polygon's plane carry no energy (the
    // form factor kernels clip those parts away), and their rays would cross
    // the polygons' own solids; they are left out of the fraction, so that a
    // source straddling the receiver's plane is not darkened twice. `front`
    // counts the segments that do carry energy; `all` every segment, the
    // fall-back when no sampled segment does.
    let (mut seen_front, mut front) = (0.0, 0.0);
    let (mut seen_all, mut all) = (0.0, 0.0);
    let mut rays = 0;
    let (warp_p, warp_q) = (PolygonWarp::new(p), PolygonWarp::new(q));
    for s in 0..count {
        let t = permute(s as u32, count as u32, key) as usize;
        let pa = warp_p.at(
            ((s % k) as Real + rng.next_real()) * inv,
            ((s / k) as Real + rng.next_real()) * inv,
        );
        let pb = warp_q.at(
            ((t % k) as Real + rng.next_real()) * inv,
            ((t / k) as Real + rng.next_real()) * inv,
        );
        let w = pa.weight * pb.weight;
        let d = pb.point - pa.point;
        let in_front = d.dot(p_normal) > 0.0 && d.dot(q_normal) < 0.0;
        rays += 1;
        let open = !bvh.occluded(pa.point, pb.point, [p_id, q_id]);
        all += w;
        if open {
            seen_all += w;
        }
        // cos θ_p cos θ_q / r² = (d·n_p)(−d·n_q) / |d|⁴; a segment of
        // (numerically) zero length is left out rather than weighted ∞.
        let d2 = d.length_squared();
        let kernel = d.dot(p_normal) * -d.dot(q_normal) / (d2 * d2);
        if in_front && kernel.is_finite() {
            front += w * kernel;
            if open {
                seen_front += w * kernel;
            }
        }
    }
    cost.rays += rays;
    if front > 0.0 && front.is_finite() {
        (seen_front / front).clamp(0.0, 1.0)
    } else if all > 0.0 {
        (seen_all / all).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// The kernel-weighted visible share of polygon `source` (unit normal
/// `source_normal`, BVH primitive `source_id`) from point `x` with normal `n`
/// on primitive `x_id`: k × k jittered points on `source` (k ≥ 1), each
/// weighted by its area weight and the kernel K = cos θ_x cos θ_s / r²
/// (computed as (n·d)(−n_s·d)/r⁴), Σ K·v / Σ K, an estimate of F_occ / F
/// at the point. Points behind either plane carry no
/// energy and are left out; when every point is, the share is 1 (F is a
/// sliver there). The final gather's direct light and the hierarchy's gather
/// audit read it.
#[allow(clippy::too_many_arguments)]
pub fn point_visibility(
    bvh: &Bvh,
    x: Vec3,
    n: Vec3,
    x_id: u32,
    source: &Polygon,
    source_normal: Vec3,
    source_id: u32,
    k: usize,
    rng: &mut Rng,
) -> Real {
    let (mut seen, mut total) = (0.0, 0.0);
    for wp in stratified_points(source, k.max(1), true, rng) {
        let d = wp.point - x;
        let r2 = d.length_squared();
        let (cx, cy) = (n.dot(d), -source_normal.dot(d));
        if r2 <= 0.0 || cx <= 0.0 || cy <= 0.0 {
            continue;
        }
        let kernel = cx * cy / (r2 * r2) * wp.weight;
        total += kernel;
        if !bvh.occluded(x, wp.point, [x_id, source_id]) {
            seen += kernel;
        }
    }
    if total > 0.0 { seen / total } else { 1.0 }
}

/// The image of `i` under a random permutation of [0, len) chosen by `key`,
/// without storage: an invertible hash on the smallest power-of-two domain
/// that holds `len`, walked until it lands in range (Kensler 2013, Correlated
/// Multi-Jittered Sampling, §4).
fn permute(mut i: u32, len: u32, key: u32) -> u32 {
    let mut w = len.wrapping_sub(1);
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    loop {
        // Each step is a bijection on the low bits under `w`.
        i ^= key;
        i = i.wrapping_mul(0xe170_893d);
        i ^= key >> 16;
        i ^= (i & w) >> 4;
        i ^= key >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= key >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | key >> 27);
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= w;
        i ^= i >> 5;
        if i < len {
            break;
        }
    }
    (i.wrapping_add(key)) % len
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permute_is_a_bijection() {
        for len in [1, 2, 3, 16, 17, 100, 256, 1000] {
            for key in [0, 1, 0xdead_beef] {
                let mut seen = vec![false; len as usize];
                for i in 0..len {
                    let j = permute(i, len, key) as usize;
                    assert!(!seen[j], "len {len} key {key}: {j} twice");
                    seen[j] = true;
                }
            }
        }
    }
}
