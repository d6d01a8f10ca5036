//! Smooth radiosity that keeps each leaf's mean and never overshoots its
//! neighbours: shared vertex values from the leaves around each vertex,
//! clamped to their range and corrected by projected SIRT (simultaneous
//! iterative reconstruction, Gilbert 1972), and one centre vertex per leaf
//! whose value makes the leaf's mean exact. On the Cornell box (hierarchical
//! defaults, 256², against Mitsuba) the mesh image's binned error went from
//! 2.30 % (averaging with boundary extrapolation) to 2.28 %; four passes
//! before the fans and none after gave 2.23 %, but kept fewer means.
//!
//! 1. **Nodes.** Points of different input polygons at one position become one
//!    node when the polygons have the same material and their normals differ
//!    by less than the crease angle ([`super::MeshOptions::crease_angle`]),
//!    closed transitively (union-find), so the facets of one tessellated
//!    surface share their vertex values and a material change or a crease
//!    keeps its discontinuity.
//! 2. **Range.** Each node's range [lo, hi] (per channel) is the min and max
//!    radiosity of the leaves touching it, on every polygon the node joins.
//! 3. **Start.** The area-weighted average of those leaves: a convex
//!    combination, so inside the range.
//! 4. **Smooth correction.** [`SIRT_PASSES`] passes each compute every leaf's
//!    residual r = B − (exact mean of the linear interpolation over its
//!    conforming triangles), move every node by its leaves' residuals
//!    averaged with their triangles' area shares (A_t/3 per corner), times
//!    [`RELAXATION`], and clamp it to its range. This moves the low-frequency
//!    bias of plain averaging (boundary vertices pulled towards the interior)
//!    without the ringing that a full least-squares fit of the means makes;
//!    more passes made the Cornell image's error grow again.
//! 5. **Fans.** Each leaf is drawn as a fan of triangles (c, p_k, p_k+1)
//!    from its centroid c over its ring (corners and the points on its edges,
//!    so the mesh stays conforming). The fan's mean is
//!    (v_c + Σ A_k (v_k + v_k+1)/A)/3, so v_c = 3B − Σ A_k (v_k + v_k+1)/A
//!    keeps the leaf's mean B exactly; v_c is clamped to the union of its ring
//!    nodes' ranges (the leaves around the leaf).
//! 6. **Joint passes.** Up to [`FAN_PASSES`] projected SIRT passes over nodes
//!    and centres together, on the fans as drawn (ω = [`RELAXATION`]), until
//!    every leaf's mean is within [`FAN_TOLERANCE`] of its radiosity: they
//!    move ring nodes where a centre's clamp binds. Then the centres' closed
//!    form once more on the final nodes, so every unclamped leaf's mean is
//!    exact to rounding.
//!
//! Never overshoots: every node value lies within the leaves around it and
//! every centre within the leaves around its leaf; a linear triangle lies
//! within its corners. Keeps means: exactly, except where the centre's clamp
//! binds (local extrema, such as a dark leaf under an object next to lit
//! ones, and nearly flat regions where the range is narrow: about a quarter
//! of the leaf channels of a Cornell solve), where the mean moves towards the
//! neighbours, by less than the range of the leaves around the leaf. Flat
//! fields are exact (lo = hi).
//!
//! Every step sums in a fixed order on one thread, so the result has the
//! same bits on any thread count.

use super::conform::PatchMesh;
use crate::math::{Real, Rgb, Vec3};
use crate::scene::Scene;
use crate::solution::Solution;
use std::collections::HashMap;

/// SIRT relaxation factor ω (converges for 0 < ω < 2).
pub const RELAXATION: Real = 1.5;
/// Projected SIRT passes on the shared nodes before the centres take the rest.
pub const SIRT_PASSES: usize = 4;
/// The most joint passes over nodes and centres.
pub const FAN_PASSES: usize = 100;
/// Joint passes stop when every leaf's mean is within this fraction of its
/// radiosity.
pub const FAN_TOLERANCE: Real = 1e-9;

/// The nodes of the mesh: each part's point `i` is node `of[base[k] + i]`.
pub(crate) struct Nodes {
    /// The first flat index of each part.
    pub base: Vec<usize>,
    /// The node of each flat point index.
    pub of: Vec<u32>,
    /// The number of nodes.
    pub count: usize,
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[parent[i as usize] as usize];
        parent[i as usize] = p;
        i = p;
    }
    i
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    // The smaller index is the root, so the sets do not depend on the order.
    if ra != rb {
        let (lo, hi) = (ra.min(rb), ra.max(rb));
        parent[hi as usize] = lo;
    }
}

/// Joins the boundary points of different parts that lie within `eps` of each
/// other when their patches share a material and their normals' cosine exceeds
/// `min_cos` (no joining when `min_cos` is `None`).
pub(crate) fn share_nodes(scene: &Scene, parts: &[PatchMesh], min_cos: Option<Real>) -> Nodes {
    let mut base = Vec::with_capacity(parts.len());
    let mut total = 0usize;
    for p in parts {
        base.push(total);
        total += p.positions.len();
    }
    let mut parent: Vec<u32> = (0..total as u32).collect();
    if let Some(min_cos) = min_cos {
        join_close_points(scene, parts, &base, min_cos, &mut parent);
    }
    // Compact ids in order of each set's smallest flat index.
    let mut id = vec![u32::MAX; total];
    let mut of = vec![0u32; total];
    let mut count = 0usize;
    for (i, o) in of.iter_mut().enumerate() {
        let r = find(&mut parent, i as u32) as usize;
        if id[r] == u32::MAX {
            id[r] = count as u32;
            count += 1;
        }
        *o = id[r];
    }
    Nodes { base, of, count }
}

fn join_close_points(
    scene: &Scene,
    parts: &[PatchMesh],
    base: &[usize],
    min_cos: Real,
    parent: &mut [u32],
) {
    // Points closer than this (1e-9 of the scene's size, as in the conforming
    // step) are one point; hashed in cells of that size, 27 cells searched.
    let eps = 1e-9 * scene.bbox().diagonal().max(Real::MIN_POSITIVE);
    let cell = |v: Vec3| v.to_array().map(|x| (x / eps).floor() as i64);
    let mut grid: HashMap<[i64; 3], Vec<(u32, u32)>> = HashMap::new();
    for (k, part) in parts.iter().enumerate() {
        for (i, &a) in part.angle.iter().enumerate() {
            if a > 0.0 {
                grid.entry(cell(part.positions[i]))
                    .or_default()
                    .push((k as u32, i as u32));
            }
        }
    }
    // Each part's normal, worked out once rather than per candidate pair.
    let normals: Vec<Vec3> = parts
        .iter()
        .map(|p| scene.patches[p.patch as usize].polygon.normal())
        .collect();
    let normal = |k: u32| normals[k as usize];
    let material = |k: u32| scene.patches[parts[k as usize].patch as usize].material;
    for (k, part) in parts.iter().enumerate() {
        let k = k as u32;
        for (i, &a) in part.angle.iter().enumerate() {
            if a <= 0.0 {
                continue;
            }
            let p = part.positions[i];
            let c = cell(p);
            for d in 0..27i64 {
                let key = [c[0] + d % 3 - 1, c[1] + (d / 3) % 3 - 1, c[2] + d / 9 - 1];
                let Some(others) = grid.get(&key) else {
                    continue;
                };
                for &(q, j) in others {
                    if q <= k
                        || material(q) != material(k)
                        || normal(q).dot(normal(k)) <= min_cos
                        || (parts[q as usize].positions[j as usize] - p).length() > 2.0 * eps
                    {
                        continue;
                    }
                    union(
                        parent,
                        (base[k as usize] + i) as u32,
                        (base[q as usize] + j as usize) as u32,
                    );
                }
            }
        }
    }
}

/// One mesh triangle for the fit: its nodes, leaf and area share A/3.
struct Corner3 {
    nodes: [u32; 3],
    leaf: u32,
    third: Real,
}

/// Smooth radiosity: each node's value, and each leaf's centre point and value.
pub(crate) struct Fit {
    /// The radiosity B of each node.
    pub node: Vec<Rgb>,
    /// Each solution element's centre (its centroid) and the radiosity there.
    pub centre: Vec<(Vec3, Rgb)>,
}

/// The smooth radiosity of every node and leaf centre (see the module docs).
pub(crate) fn fit(solution: &Solution, parts: &[PatchMesh], nodes: &Nodes) -> Fit {
    let tris = triangles(parts, nodes);
    let (mut lo, mut hi, mut v) = ranges_and_start(solution, &tris, nodes.count);
    sirt(solution, &tris, &lo, &hi, &mut v, SIRT_PASSES, 0.0);
    // Each leaf's centre, its value and range, and its fan as triangles.
    let leaves = solution.elements.len();
    let mut centre = vec![Vec3::ZERO; leaves];
    let (mut v_c, mut lo_c, mut hi_c) = (
        vec![Rgb::ZERO; leaves],
        vec![Rgb::ZERO; leaves],
        vec![Rgb::ZERO; leaves],
    );
    let mut fans = Vec::with_capacity(2 * tris.len());
    for_each_ring(parts, nodes, |e, ring, points| {
        let el = &solution.elements[e];
        let c = el.polygon.centroid();
        centre[e] = c;
        (v_c[e], lo_c[e], hi_c[e]) = centre_value(el.radiosity, c, ring, points, &v, &lo, &hi);
        let id = (nodes.count + e) as u32;
        for q in 0..ring.len() {
            let r = (q + 1) % ring.len();
            fans.push(Corner3 {
                nodes: [id, ring[q], ring[r]],
                leaf: e as u32,
                third: (points[q] - c).cross(points[r] - c).length() / 6.0,
            });
        }
    });
    // Joint passes over nodes and centres, on the fans as drawn.
    v.extend_from_slice(&v_c);
    lo.extend_from_slice(&lo_c);
    hi.extend_from_slice(&hi_c);
    sirt(solution, &fans, &lo, &hi, &mut v, FAN_PASSES, FAN_TOLERANCE);
    // The centres' closed form on the final nodes: exact means where unclamped.
    let (node, tail) = v.split_at_mut(nodes.count);
    for_each_ring(parts, nodes, |e, ring, points| {
        let b = solution.elements[e].radiosity;
        tail[e] = centre_value(b, centre[e], ring, points, node, &lo, &hi).0;
    });
    let centre = centre
        .iter()
        .zip(&v[nodes.count..])
        .map(|(&c, &b)| (c, b))
        .collect();
    v.truncate(nodes.count);
    Fit { node: v, centre }
}

/// Calls `f(leaf, ring nodes, ring positions)` for every leaf, reusing buffers.
fn for_each_ring(parts: &[PatchMesh], nodes: &Nodes, mut f: impl FnMut(usize, &[u32], &[Vec3])) {
    let (mut ring, mut points) = (Vec::new(), Vec::new());
    for (k, part) in parts.iter().enumerate() {
        for (l, &e) in part.leaves.iter().enumerate() {
            ring.clear();
            points.clear();
            for &i in part.ring_of(l) {
                ring.push(nodes.of[nodes.base[k] + i as usize]);
                points.push(part.positions[i as usize]);
            }
            f(e as usize, &ring, &points);
        }
    }
}

/// The centre value c that makes the fan's mean B: the fan's triangles
/// (c, p_k, p_k+1) of areas A_k have mean (c + (Σ A_k (v_k + v_k+1))/A)/3, so
/// c = 3B − Σ A_k (v_k + v_k+1)/A; clamped to the range of the ring's nodes.
fn centre_value(
    b: Rgb,
    c: Vec3,
    ring: &[u32],
    points: &[Vec3],
    v: &[Rgb],
    lo: &[Rgb],
    hi: &[Rgb],
) -> (Rgb, Rgb, Rgb) {
    let (mut sum, mut area) = (Rgb::ZERO, 0.0);
    let (mut min, mut max) = (b, b);
    for k in 0..ring.len() {
        let (i, j) = (ring[k] as usize, ring[(k + 1) % ring.len()] as usize);
        let a = (points[k] - c)
            .cross(points[(k + 1) % ring.len()] - c)
            .length();
        sum += (v[i] + v[j]) * a;
        area += a;
        min = min.min(lo[i]);
        max = max.max(hi[i]);
    }
    if area <= 0.0 {
        return (b, min, max);
    }
    ((b * 3.0 - sum / area).max(min).min(max), min, max)
}

/// Projected SIRT passes on the node values over the conforming triangles.
fn sirt(
    solution: &Solution,
    tris: &[Corner3],
    lo: &[Rgb],
    hi: &[Rgb],
    v: &mut [Rgb],
    passes: usize,
    tol: Real,
) {
    let leaves = solution.elements.len();
    let b: Vec<Rgb> = solution.elements.iter().map(|e| e.radiosity).collect();
    // Each leaf's mesh area, and each node's area share.
    let mut leaf_third = vec![0.0; leaves];
    let mut node_third = vec![0.0; v.len()];
    for t in tris {
        leaf_third[t.leaf as usize] += t.third;
        for &n in &t.nodes {
            node_third[n as usize] += t.third;
        }
    }
    let mut residual = vec![Rgb::ZERO; leaves];
    let mut step = vec![Rgb::ZERO; v.len()];
    for _ in 0..passes {
        // The residual B − (exact mean of the linear interpolation) of each
        // leaf: Σ A_t/3·(v0 + v1 + v2) over its triangles is A·mean.
        residual.fill(Rgb::ZERO);
        for t in tris {
            let s = v[t.nodes[0] as usize] + v[t.nodes[1] as usize] + v[t.nodes[2] as usize];
            residual[t.leaf as usize] += s * t.third;
        }
        let mut converged = true;
        for (l, r) in residual.iter_mut().enumerate() {
            *r = if leaf_third[l] > 0.0 {
                b[l] - *r / (3.0 * leaf_third[l])
            } else {
                Rgb::ZERO
            };
            converged &= (0..3).all(|c| r[c].abs() <= tol * b[l][c].abs());
        }
        if converged {
            break;
        }
        // Each node moves by its leaves' residuals, weighted by area share.
        step.fill(Rgb::ZERO);
        for t in tris {
            for &n in &t.nodes {
                step[n as usize] += residual[t.leaf as usize] * t.third;
            }
        }
        for n in 0..v.len() {
            if node_third[n] > 0.0 {
                let x = v[n] + step[n] * (RELAXATION / node_third[n]);
                v[n] = x.max(lo[n]).min(hi[n]);
            }
        }
    }
}

fn triangles(parts: &[PatchMesh], nodes: &Nodes) -> Vec<Corner3> {
    let mut tris = Vec::with_capacity(parts.iter().map(|p| p.triangles.len()).sum());
    for (k, part) in parts.iter().enumerate() {
        let node = |i: u32| nodes.of[nodes.base[k] + i as usize];
        for (t, &leaf) in part.triangles.iter().zip(&part.triangle_leaf) {
            let [a, b, c] = t.map(|i| part.positions[i as usize]);
            tris.push(Corner3 {
                nodes: t.map(node),
                leaf,
                third: (b - a).cross(c - a).length() / 6.0,
            });
        }
    }
    tris
}

/// Each node's range over the leaves touching it and its start value, their
/// average weighted by leaf area.
fn ranges_and_start(
    solution: &Solution,
    tris: &[Corner3],
    count: usize,
) -> (Vec<Rgb>, Vec<Rgb>, Vec<Rgb>) {
    // The distinct (node, leaf) pairs, in node then leaf order.
    let mut pairs: Vec<(u32, u32)> = tris
        .iter()
        .flat_map(|t| t.nodes.map(|n| (n, t.leaf)))
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    let mut lo = vec![Rgb::splat(Real::INFINITY); count];
    let mut hi = vec![Rgb::splat(Real::NEG_INFINITY); count];
    let mut sum = vec![Rgb::ZERO; count];
    let mut area = vec![0.0; count];
    for &(n, l) in &pairs {
        let e = &solution.elements[l as usize];
        let (n, a) = (n as usize, e.polygon.area());
        lo[n] = lo[n].min(e.radiosity);
        hi[n] = hi[n].max(e.radiosity);
        sum[n] += e.radiosity * a;
        area[n] += a;
    }
    let start = (0..count)
        .map(|n| {
            if area[n] > 0.0 {
                let x = sum[n] / area[n];
                // Rounding can put the average a hair outside the range.
                x.max(lo[n]).min(hi[n])
            } else {
                lo[n] = Rgb::ZERO;
                hi[n] = Rgb::ZERO;
                Rgb::ZERO
            }
        })
        .collect();
    (lo, hi, start)
}
