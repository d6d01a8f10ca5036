//! Visibility V_ij ∈ [0, 1]: what fraction of the segments between two polygons
//! is unoccluded? Estimated by casting k × k jittered segments through the BVH
//! (Wallace, Elmquist & Haines 1989; Hanrahan, Salzman & Aupperle 1991 §4).

use super::Cost;
use crate::geometry::{Bvh, Polygon, Rng, warp_to_polygon};
use crate::math::Real;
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

/// The fraction of k × k jittered segments between `a` and `b` that
/// [`Bvh::occluded`] finds unoccluded, ignoring the BVH primitives `a_id` and
/// `b_id` (the input patches `a` and `b` lie on; pass
/// [`crate::geometry::NO_PRIMITIVE`] for none).
///
/// Segment s joins stratum s of `a` to stratum (s·m + c) mod k² of `b` (m coprime
/// to k², c random), each point jittered in its stratum; each segment is weighted
/// by the product of its ends' area weights (1 for triangles and parallelograms).
/// Deterministic: the jitter comes from `Rng::with_stream(seed, ids)`. Symmetric:
/// `visibility(a, b) == visibility(b, a)` bit for bit, because the pair is put in
/// a canonical order first.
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
    // A random bijection of the strata: s ↦ (s·m + c) mod k² with gcd(m, k²) = 1.
    let mut m = (count as Real * 0.618_033_988_749_895) as usize | 1;
    while gcd(m, count) != 1 {
        m += 1;
    }
    let c = rng.below(count as u32) as usize;
    let inv = 1.0 / k as Real;
    let (mut seen, mut total) = (0.0, 0.0);
    for s in 0..count {
        let t = (s * m + c) % count;
        let pa = warp_to_polygon(
            p,
            ((s % k) as Real + rng.next_real()) * inv,
            ((s / k) as Real + rng.next_real()) * inv,
        );
        let pb = warp_to_polygon(
            q,
            ((t % k) as Real + rng.next_real()) * inv,
            ((t / k) as Real + rng.next_real()) * inv,
        );
        let w = pa.weight * pb.weight;
        total += w;
        if !bvh.occluded(pa.point, pb.point, [p_id, q_id]) {
            seen += w;
        }
    }
    cost.rays += count as u64;
    if total > 0.0 {
        (seen / total).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

fn gcd(mut a: usize, mut b: usize) -> usize {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}
