//! Where does a nearby face's outline cross a patch? Patches split along the
//! outlines of near, parallel faces and of faces that close a wedge over
//! them, so that no element of either method spans both a narrow gap and
//! the open part beside it.
//!
//! A cabinet's back 5 cm from a wall hides the part of the wall behind it from
//! the room. Elements are parts of patches, so a wall element that reaches past
//! the cabinet's edge averages the lit part with the gap, and the gap, which
//! recycles its light between two faces that see little else, turns that
//! average into a large error. So each patch P is cut along the projection
//! onto its plane of every face Q that is parallel to it (within
//! [`PARALLEL_COS`]) and lies in front of it closer than [`GAP_RATIO`] times
//! Q's width, or that touches P's plane and looks at it ([`WEDGE_COS`]: the
//! underside of a slab leaning on a floor, whose wedge is a gap too): P ∩ Q′
//! and the convex pieces of P \ Q′, each a triangle or a quad
//! ([`super::polygonize`]). The pieces keep P's material and surface, so
//! per-surface results are unchanged in meaning.
//!
//! Candidate pairs come from a sweep over the scene's longest axis, so the
//! cost is the number of pairs whose extents overlap along it, not n²;
//! scenes of more than [`MAX_PATCHES`] are left as they are.

use super::model::{Patch, Scene};
use super::polygonize::{Polygonized, polygonize};
use crate::geometry::{Aabb, Polygon};
use crate::math::{Real, Vec3};
use rayon::prelude::*;

/// A face Q splits the patches behind it when it lies closer to their plane
/// than this fraction of its width across its longest edge: a gap that is
/// narrow against the face that makes it. A cabinet's back 0.6 m wide splits
/// a wall up to 15 cm behind it; a table top 0.75 m above a floor does not.
pub const GAP_RATIO: Real = 0.25;

/// How parallel Q must be to P: |n_P · n_Q| at least this (about 2.6°).
pub const PARALLEL_COS: Real = 0.999;

/// A face that touches P's plane and looks at P (−n_P · n_Q at least this:
/// tilted from facing P by at most about 75°) closes a wedge over P, such as
/// a slab leaning against a wall or on a floor; P is cut along the face's
/// footprint. Steeper faces (a box's side on a floor) project to slivers and
/// close no narrow wedge.
pub const WEDGE_COS: Real = 0.26;

/// Scenes with more patches are left as they are: the sweep's candidate
/// pairs grow faster than n (the 10⁵-polygon office takes 13 s on 2 cores).
pub const MAX_PATCHES: usize = 20_000;

/// Pieces smaller than this fraction of the patch's area are not cut off (an
/// outline that runs along the patch's own edge).
const SLIVER_FRACTION: Real = 1e-6;

/// Splits the patches of `scene` along the outlines of near parallel faces
/// and of wedge faces (module doc). Returns the number of input patches
/// that were split (0 for a scene of more than [`MAX_PATCHES`]).
pub fn split_along_near_faces(scene: &mut Scene) -> usize {
    let n = scene.patches.len();
    if !(2..=MAX_PATCHES).contains(&n) {
        return 0;
    }
    let polys: Vec<&Polygon> = scene.patches.iter().map(|p| &p.polygon).collect();
    let normals: Vec<Vec3> = polys.iter().map(|p| p.normal()).collect();
    let boxes: Vec<Aabb> = polys.iter().map(|p| p.bbox()).collect();
    let reach: Vec<Real> = polys.iter().map(|p| GAP_RATIO * width(p)).collect();
    let scene_box = boxes.iter().fold(boxes[0], |a, b| a.union(*b));
    let tol = 1e-9 * scene_box.diagonal().max(Real::MIN_POSITIVE);
    let extent = scene_box.extent();
    let axis = (0..3)
        .max_by(|&a, &b| extent[a].total_cmp(&extent[b]))
        .unwrap_or(0);
    // Q's box grown by its reach; P's box as it is. Sweep along `axis`.
    let grown: Vec<Aabb> = boxes
        .iter()
        .zip(&reach)
        .map(|(b, &r)| Aabb {
            min: b.min - Vec3::splat(r),
            max: b.max + Vec3::splat(r),
        })
        .collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        grown[a].min[axis]
            .total_cmp(&grown[b].min[axis])
            .then(a.cmp(&b))
    });
    let starts: Vec<Real> = order.iter().map(|&q| grown[q].min[axis]).collect();
    let pieces: Vec<Option<Vec<Polygon>>> = (0..n)
        .into_par_iter()
        .map(|p| {
            let end = starts.partition_point(|&s| s <= boxes[p].max[axis]);
            let mut faces: Vec<usize> = order[..end]
                .iter()
                .copied()
                .filter(|&q| {
                    q != p
                        && grown[q].max[axis] >= boxes[p].min[axis]
                        && grown[q].overlaps(&boxes[p], tol)
                })
                .collect();
            faces.sort_unstable();
            let mut parts = vec![*polys[p]];
            let mut split = false;
            for q in faces {
                let Some(outline) = near_outline(polys[p], normals[p], polys[q], reach[q], tol)
                else {
                    continue;
                };
                let mut next = Vec::with_capacity(parts.len() + 4);
                for part in &parts {
                    match cut(part, normals[p], &outline) {
                        Some(cut_parts) => {
                            split = true;
                            next.extend(cut_parts);
                        }
                        None => next.push(*part),
                    }
                }
                parts = next;
            }
            split.then_some(parts)
        })
        .collect();
    let split = pieces.iter().filter(|p| p.is_some()).count();
    if split == 0 {
        return 0;
    }
    let mut patches = Vec::with_capacity(n + 4 * split);
    for (patch, parts) in scene.patches.iter().zip(pieces) {
        match parts {
            None => patches.push(*patch),
            Some(parts) => {
                patches.extend(parts.into_iter().map(|polygon| Patch { polygon, ..*patch }))
            }
        }
    }
    scene.patches = patches;
    split
}

/// The outline of Q projected onto P's plane, counter-clockwise about P's
/// normal, when Q is parallel to P and wholly in front of it within `reach`,
/// or when Q touches P's plane and looks at P (a wedge).
fn near_outline(p: &Polygon, n: Vec3, q: &Polygon, reach: Real, tol: Real) -> Option<Vec<Vec3>> {
    let origin = p.vertices()[0];
    let s: Vec<Real> = q.vertices().iter().map(|&v| (v - origin).dot(n)).collect();
    let c = q.normal().dot(n);
    let near = if c.abs() >= PARALLEL_COS {
        s.iter().all(|&d| d > tol && d <= reach)
    } else {
        // A wedge: Q touches P's plane and looks at P, tilted from it by
        // less than [`WEDGE_COS`] allows.
        let lo = s.iter().copied().fold(Real::INFINITY, Real::min);
        c <= -WEDGE_COS && lo.abs() <= tol
    };
    if !near {
        return None;
    }
    let mut outline: Vec<Vec3> = q
        .vertices()
        .iter()
        .zip(&s)
        .map(|(&v, &d)| v - n * d)
        .collect();
    if twice_area_vector(&outline).dot(n) < 0.0 {
        outline.reverse();
    }
    Some(outline)
}

/// `part` cut along `outline` (convex, counter-clockwise about `n`): the
/// pieces outside each of its edges in turn, then what is inside all of
/// them. None when the outline misses the part or covers it.
fn cut(part: &Polygon, n: Vec3, outline: &[Vec3]) -> Option<Vec<Polygon>> {
    let min_area = SLIVER_FRACTION * part.area();
    let mut rest: Vec<Vec3> = part.vertices().to_vec();
    let mut outside = Vec::new();
    for i in 0..outline.len() {
        let (a, b) = (outline[i], outline[(i + 1) % outline.len()]);
        // Signed distance-like value: > 0 left of a → b (inside).
        let side = |x: Vec3| (b - a).cross(x - a).dot(n);
        let out = clip(&rest, |x| -side(x));
        if area(&out, n) <= min_area {
            continue;
        }
        let inside = clip(&rest, side);
        if area(&inside, n) <= min_area {
            // The outline misses this part.
            return None;
        }
        outside.push(out);
        rest = inside;
    }
    if outside.is_empty() {
        return None;
    }
    outside.push(rest);
    let mut pieces = Vec::new();
    for v in outside {
        if let Polygonized::Patches { polygons, .. } = polygonize(&v) {
            pieces.extend(polygons);
        }
    }
    Some(pieces)
}

/// The part of the convex polygon `v` where `f` ≥ 0 (Sutherland–Hodgman
/// against one line).
fn clip(v: &[Vec3], f: impl Fn(Vec3) -> Real) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(v.len() + 1);
    for i in 0..v.len() {
        let (x, y) = (v[i], v[(i + 1) % v.len()]);
        let (fx, fy) = (f(x), f(y));
        if fx >= 0.0 {
            out.push(x);
        }
        if (fx >= 0.0) != (fy >= 0.0) && fx != 0.0 {
            out.push(x + (y - x) * (fx / (fx - fy)));
        }
    }
    out
}

/// A face's width across its longest edge: area / longest edge for a quad
/// (a rectangle's shorter side), twice that for a triangle (its height).
fn width(p: &Polygon) -> Real {
    let edge = p.max_edge_length();
    if edge <= 0.0 {
        return 0.0;
    }
    let w = p.area() / edge;
    if p.is_triangle() { 2.0 * w } else { w }
}

/// Σ v_i × v_{i+1}: twice the vector area of the planar polygon `v`
/// (Newell), along its normal when `v` winds counter-clockwise about it.
fn twice_area_vector(v: &[Vec3]) -> Vec3 {
    (0..v.len()).map(|i| v[i].cross(v[(i + 1) % v.len()])).sum()
}

/// The signed area of the planar polygon `v` about the normal `n`.
fn area(v: &[Vec3], n: Vec3) -> Real {
    if v.len() < 3 {
        return 0.0;
    }
    0.5 * twice_area_vector(v).dot(n)
}
