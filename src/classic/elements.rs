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
    if needs_split(poly, max_edge) {
        poly.split4()
            .iter()
            .all(|c| count_polygon(c, max_edge, cap, total))
    } else {
        *total += 1;
        *total <= cap
    }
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
