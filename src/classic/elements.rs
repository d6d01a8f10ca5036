//! Uniform elements: which pieces does the classical method solve for? Each
//! input polygon is split by repeated 1 → 4 splits ([`Polygon::split4`]) until
//! its longest edge is at most the maximum element edge (Cohen & Wallace 1993, §8).

use crate::geometry::Polygon;
use crate::math::{Real, Vec3};
use crate::scene::Scene;

/// One uniform element: a piece of an input patch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Element {
    /// The element's polygon (same plane and winding as its patch).
    pub polygon: Polygon,
    /// Area centroid, where point kernels are evaluated.
    pub centroid: Vec3,
    /// Unit normal on the lit side.
    pub normal: Vec3,
    /// Area in scene units².
    pub area: Real,
    /// Index of the input patch it belongs to.
    pub patch: u32,
    /// Index of the patch's surface.
    pub surface: u32,
}

/// The elements of a scene, an arena in patch order (all of patch 0's
/// elements first, then patch 1's …).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Elements {
    /// The elements.
    pub elements: Vec<Element>,
}

impl Elements {
    /// The number of elements.
    pub fn len(&self) -> usize {
        self.elements.len()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.elements.is_empty()
    }

    /// The element polygons, in element order.
    pub fn polygons(&self) -> Vec<Polygon> {
        self.elements.iter().map(|e| e.polygon).collect()
    }
}

/// The number of elements [`uniform`] would make, without making them, or
/// `None` as soon as it would exceed `cap` (so that an absurd `max_edge` is
/// refused in time proportional to `cap`, not to the mesh).
pub fn count(scene: &Scene, max_edge: Real, cap: usize) -> Option<usize> {
    let mut total = 0usize;
    for patch in &scene.patches {
        if !count_polygon(&patch.polygon, max_edge, cap, &mut total) {
            return None;
        }
    }
    Some(total)
}

fn count_polygon(poly: &Polygon, max_edge: Real, cap: usize, total: &mut usize) -> bool {
    // Early exit: if every element of this polygon's subtree at depth L still
    // needs splitting, it makes at least 4^L elements. Each level shrinks the
    // longest edge by no more than SHRINK (see `nearly_parallelogram`); the
    // threshold is taken a hair larger, so this is a lower bound whatever the
    // rounding of the midpoints.
    if nearly_parallelogram(poly) {
        let mut edge = poly.max_edge_length();
        let mut levels = 0u32;
        while edge > max_edge * (1.0 + 1e-9) && levels < 32 {
            edge *= SHRINK;
            levels += 1;
        }
        let at_least = 1usize.checked_shl(2 * levels).unwrap_or(usize::MAX);
        if levels >= 32 || at_least > cap.saturating_sub(*total) {
            return false;
        }
    }
    if needs_split(poly, max_edge) {
        poly.split4()
            .iter()
            .all(|c| count_polygon(c, max_edge, cap, total))
    } else {
        *total += 1;
        *total <= cap
    }
}

/// The least factor by which one 1 → 4 split shrinks the longest edge of every
/// child of a [`nearly_parallelogram`].
const SHRINK: Real = 0.5 * (1.0 - 1e-3);

/// True for a triangle (whose children are exact halves) or a quad whose
/// bilinear twist c = v0 + v2 − v1 − v3 is at most 1e-3 of its longest edge E.
/// Each child of such a quad holds half of one edge of every opposite pair,
/// and opposite edges differ by at most |c|, so every child's longest edge is
/// ≥ (E − |c|)/2 ≥ SHRINK·E; the children's twist is c/4 on half the size, so
/// the bound holds at every level.
fn nearly_parallelogram(poly: &Polygon) -> bool {
    if poly.is_triangle() {
        return true;
    }
    let v = poly.vertices();
    (v[0] + v[2] - v[1] - v[3]).length() <= 1e-3 * poly.max_edge_length()
}

/// True when the polygon's longest edge exceeds `max_edge` (and splitting can
/// still shrink it: a degenerate or non-finite polygon is never split).
fn needs_split(poly: &Polygon, max_edge: Real) -> bool {
    let e = poly.max_edge_length();
    e.is_finite() && e > max_edge && poly.area() > 0.0
}

/// Splits every patch of `scene` by repeated [`Polygon::split4`] until each
/// piece's longest edge is ≤ `max_edge` (scene units, must be positive: see
/// [`count`] to check the size first); each element keeps its patch and
/// surface. The four children of one split stay consecutive, depth first.
pub fn uniform(scene: &Scene, max_edge: Real) -> Elements {
    let mut elements = Vec::new();
    let mut stack: Vec<Polygon> = Vec::new();
    for (p, patch) in scene.patches.iter().enumerate() {
        stack.clear();
        stack.push(patch.polygon);
        // Depth first, children pushed in reverse so they come out in order.
        while let Some(poly) = stack.pop() {
            if needs_split(&poly, max_edge) {
                for child in poly.split4().iter().rev() {
                    stack.push(*child);
                }
            } else {
                elements.push(Element {
                    polygon: poly,
                    centroid: poly.centroid(),
                    normal: poly.normal(),
                    area: poly.area(),
                    patch: p as u32,
                    surface: patch.surface,
                });
            }
        }
    }
    Elements { elements }
}
