//! Planar convex polygons, the triangles and quads that every stage works on.
//!
//! Winding is counter-clockwise seen from the lit side, so the normal
//! `normalize((v1 − v0) × (v2 − v0))` points to the side that emits and receives.

use crate::math::{Real, Vec3};

/// An axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// The smallest corner.
    pub min: Vec3,
    /// The largest corner.
    pub max: Vec3,
}

impl Aabb {
    /// The empty box (min = +∞, max = −∞), the identity of [`Aabb::union`].
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(Real::INFINITY),
        max: Vec3::splat(Real::NEG_INFINITY),
    };

    /// The box around a set of points (empty for no points).
    pub fn from_points(points: &[Vec3]) -> Aabb {
        points.iter().fold(Aabb::EMPTY, |b, &p| b.grow(p))
    }

    /// This box grown to contain `p`.
    pub fn grow(self, p: Vec3) -> Aabb {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// The smallest box containing both.
    pub fn union(self, o: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    /// The box's extent along each axis (negative for the empty box).
    pub fn extent(&self) -> Vec3 {
        self.max - self.min
    }

    /// The box's centre.
    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// Surface area of the box (0 for the empty box).
    pub fn surface_area(&self) -> Real {
        let e = self.extent().max(Vec3::ZERO);
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }

    /// Length of the diagonal (0 for the empty box).
    pub fn diagonal(&self) -> Real {
        self.extent().max(Vec3::ZERO).length()
    }

    /// True when no point has been added.
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x
    }

    /// True when the boxes overlap or lie within `tol` of each other on every axis.
    #[inline]
    pub fn overlaps(&self, o: &Aabb, tol: Real) -> bool {
        !(self.min.x > o.max.x + tol
            || self.min.y > o.max.y + tol
            || self.min.z > o.max.z + tol
            || self.max.x < o.min.x - tol
            || self.max.y < o.min.y - tol
            || self.max.z < o.min.z - tol)
    }
}

/// A planar convex triangle or quad, stored inline (no heap).
///
/// The fourth vertex of a triangle is unused and equal to its third.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Polygon {
    verts: [Vec3; 4],
    len: u8,
}

impl Polygon {
    /// A triangle a, b, c (counter-clockwise seen from the front).
    pub fn triangle(a: Vec3, b: Vec3, c: Vec3) -> Polygon {
        Polygon {
            verts: [a, b, c, c],
            len: 3,
        }
    }

    /// A quad a, b, c, d (counter-clockwise seen from the front). The caller
    /// guarantees it is planar and convex (see `scene::validate`).
    pub fn quad(a: Vec3, b: Vec3, c: Vec3, d: Vec3) -> Polygon {
        Polygon {
            verts: [a, b, c, d],
            len: 4,
        }
    }

    /// A polygon from 3 or 4 vertices; `None` for any other count.
    pub fn from_vertices(v: &[Vec3]) -> Option<Polygon> {
        match v {
            [a, b, c] => Some(Polygon::triangle(*a, *b, *c)),
            [a, b, c, d] => Some(Polygon::quad(*a, *b, *c, *d)),
            _ => None,
        }
    }

    /// The vertices, 3 or 4 of them.
    pub fn vertices(&self) -> &[Vec3] {
        &self.verts[..self.len as usize]
    }

    /// Vertex `i` (modulo the vertex count).
    pub fn vertex(&self, i: usize) -> Vec3 {
        self.verts[i % self.len as usize]
    }

    /// The number of vertices, 3 or 4.
    pub fn len(&self) -> usize {
        self.len as usize
    }

    /// Always false: a polygon has 3 or 4 vertices.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// True for a triangle.
    pub fn is_triangle(&self) -> bool {
        self.len == 3
    }

    /// True for a quad.
    pub fn is_quad(&self) -> bool {
        self.len == 4
    }

    /// The edges as (start, end) pairs, in winding order.
    pub fn edges(&self) -> impl Iterator<Item = (Vec3, Vec3)> + '_ {
        let n = self.len();
        (0..n).map(move |i| (self.verts[i], self.verts[(i + 1) % n]))
    }

    /// Twice the vector area (Newell's method): its direction is the normal,
    /// its length twice the area. Exact for any planar polygon.
    pub fn area_vector2(&self) -> Vec3 {
        let v = self.vertices();
        match v.len() {
            3 => (v[1] - v[0]).cross(v[2] - v[0]),
            _ => (v[2] - v[0]).cross(v[3] - v[1]),
        }
    }

    /// The area in squared scene units.
    pub fn area(&self) -> Real {
        0.5 * self.area_vector2().length()
    }

    /// The unit normal on the lit side (zero for a degenerate polygon).
    pub fn normal(&self) -> Vec3 {
        self.area_vector2().normalize_or_zero()
    }

    /// The area centroid (for a quad, the area-weighted mean of its two triangles).
    pub fn centroid(&self) -> Vec3 {
        let v = self.vertices();
        if v.len() == 3 {
            return (v[0] + v[1] + v[2]) / 3.0;
        }
        let n = self.area_vector2();
        let a1 = (v[1] - v[0]).cross(v[2] - v[0]).dot(n);
        let a2 = (v[2] - v[0]).cross(v[3] - v[0]).dot(n);
        let c1 = (v[0] + v[1] + v[2]) / 3.0;
        let c2 = (v[0] + v[2] + v[3]) / 3.0;
        let total = a1 + a2;
        if total.abs() <= Real::MIN_POSITIVE {
            return (v[0] + v[1] + v[2] + v[3]) / 4.0;
        }
        (c1 * a1 + c2 * a2) / total
    }

    /// The bounding box.
    pub fn bbox(&self) -> Aabb {
        Aabb::from_points(self.vertices())
    }

    /// The longest edge's length.
    pub fn max_edge_length(&self) -> Real {
        self.edges()
            .map(|(a, b)| (b - a).length())
            .fold(0.0, Real::max)
    }

    /// The point at parameters (u, v) ∈ [0, 1]²: bilinear for a quad
    /// (v0 at (0,0), v1 at (1,0), v2 at (1,1), v3 at (0,1)); for a triangle the
    /// collapsed square a + u(b − a) + uv(c − b), which covers the triangle once.
    pub fn point_at(&self, u: Real, v: Real) -> Vec3 {
        let p = &self.verts;
        if self.len == 3 {
            p[0] + u * (p[1] - p[0]) + u * v * (p[2] - p[1])
        } else {
            let bottom = p[0].lerp(p[1], u);
            let top = p[3].lerp(p[2], u);
            bottom.lerp(top, v)
        }
    }

    /// The area Jacobian |∂p/∂u × ∂p/∂v| of [`Polygon::point_at`] at (u, v):
    /// ∫∫ f(p(u,v)) J du dv integrates f over the polygon.
    pub fn jacobian_at(&self, u: Real, v: Real) -> Real {
        let p = &self.verts;
        let (du, dv) = if self.len == 3 {
            (p[1] - p[0] + v * (p[2] - p[1]), u * (p[2] - p[1]))
        } else {
            let du = (p[1] - p[0]).lerp(p[2] - p[3], v);
            let dv = p[3].lerp(p[2], u) - p[0].lerp(p[1], u);
            (du, dv)
        };
        du.cross(dv).length()
    }

    /// The 1 → 4 split: a quad into four quads through its edge midpoints and
    /// bilinear centre; a triangle into its three corner triangles and the middle
    /// one. The children tile the parent and keep its winding (and so its normal).
    /// Children 0..3 of a quad touch vertices 0..3 in order; a triangle's child 3
    /// is the middle triangle.
    pub fn split4(&self) -> [Polygon; 4] {
        let p = &self.verts;
        if self.len == 3 {
            let m01 = 0.5 * (p[0] + p[1]);
            let m12 = 0.5 * (p[1] + p[2]);
            let m20 = 0.5 * (p[2] + p[0]);
            [
                Polygon::triangle(p[0], m01, m20),
                Polygon::triangle(m01, p[1], m12),
                Polygon::triangle(m20, m12, p[2]),
                Polygon::triangle(m12, m20, m01),
            ]
        } else {
            let m01 = 0.5 * (p[0] + p[1]);
            let m12 = 0.5 * (p[1] + p[2]);
            let m23 = 0.5 * (p[2] + p[3]);
            let m30 = 0.5 * (p[3] + p[0]);
            let c = self.point_at(0.5, 0.5);
            [
                Polygon::quad(p[0], m01, c, m30),
                Polygon::quad(m01, p[1], m12, c),
                Polygon::quad(c, m12, p[2], m23),
                Polygon::quad(m30, c, m23, p[3]),
            ]
        }
    }

    /// The vertex mean of each of the four [`Polygon::split4`] children: their
    /// centroids for triangles and parallelograms, close to them for other quads.
    pub fn split4_centres(&self) -> [Vec3; 4] {
        self.split4().map(|c| {
            let v = c.vertices();
            v.iter().copied().sum::<Vec3>() / v.len() as Real
        })
    }

    /// The largest distance of a vertex from the plane through v0 with the
    /// polygon's normal (0 for triangles): the non-planarity in scene units.
    pub fn planarity_error(&self) -> Real {
        let n = self.normal();
        self.vertices()
            .iter()
            .map(|v| (*v - self.verts[0]).dot(n).abs())
            .fold(0.0, Real::max)
    }

    /// True when the polygon is convex in its own plane (every turn has the
    /// same sign as the normal). Triangles of non-zero area always are.
    pub fn is_convex(&self) -> bool {
        let n = self.area_vector2();
        let k = self.len();
        (0..k).all(|i| {
            let a = self.verts[i];
            let b = self.verts[(i + 1) % k];
            let c = self.verts[(i + 2) % k];
            (b - a).cross(c - b).dot(n) > 0.0
        })
    }

    /// The same polygon with its winding (and normal) reversed.
    pub fn flipped(&self) -> Polygon {
        let mut verts = self.verts;
        verts[..self.len as usize].reverse();
        if self.len == 3 {
            verts[3] = verts[2];
        }
        Polygon {
            verts,
            len: self.len,
        }
    }

    /// True when `p` (assumed in the plane) lies inside or on the boundary,
    /// within `eps` scene units.
    pub fn contains_in_plane(&self, p: Vec3, eps: Real) -> bool {
        let n = self.normal();
        self.edges().all(|(a, b)| {
            let e = b - a;
            let len = e.length();
            len == 0.0 || e.cross(p - a).dot(n) / len >= -eps
        })
    }
}

/// The point of the segment a–b nearest to `p` (`a` when the segment is a point).
fn closest_on_segment(p: Vec3, a: Vec3, b: Vec3) -> Vec3 {
    let e = b - a;
    let len2 = e.length_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(e) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    a + e * t
}

/// The distance from `p` to the segment a–b (to `a` when the segment is a point).
pub fn point_segment_distance(p: Vec3, a: Vec3, b: Vec3) -> Real {
    (closest_on_segment(p, a, b) - p).length()
}

/// The distance between the segments a0–a1 and b0–b1 (Ericson 2005, §5.1.9).
fn segment_distance(a0: Vec3, a1: Vec3, b0: Vec3, b1: Vec3) -> Real {
    let (d1, d2, r) = (a1 - a0, b1 - b0, a0 - b0);
    let (a, e, f) = (d1.length_squared(), d2.length_squared(), d2.dot(r));
    if a <= 0.0 || e <= 0.0 {
        return if a <= 0.0 {
            point_segment_distance(a0, b0, b1)
        } else {
            point_segment_distance(b0, a0, a1)
        };
    }
    let (b, c) = (d1.dot(d2), d1.dot(r));
    let denom = a * e - b * b;
    let mut s = if denom > 0.0 {
        ((b * f - c * e) / denom).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut t = (b * s + f) / e;
    if t < 0.0 {
        t = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if t > 1.0 {
        t = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    (a0 + d1 * s - (b0 + d2 * t)).length()
}

impl Polygon {
    /// The point of the polygon nearest to `p`: its projection onto the
    /// plane where that lies inside, else the nearest point of an edge.
    pub fn closest_point(&self, p: Vec3) -> Vec3 {
        let n = self.normal();
        let q = p - n * (p - self.vertices()[0]).dot(n);
        if self.contains_in_plane(q, 0.0) {
            return q;
        }
        self.edges()
            .map(|(a, b)| closest_on_segment(p, a, b))
            .min_by(|x, y| {
                (*x - p)
                    .length_squared()
                    .total_cmp(&(*y - p).length_squared())
            })
            .unwrap_or(q)
    }

    /// The distance from `p` to the polygon (0 on it).
    pub fn distance_to_point(&self, p: Vec3) -> Real {
        (self.closest_point(p) - p).length()
    }

    /// The distance between two convex polygons: the least over each one's
    /// vertices to the other and over pairs of edges (0 when they touch; when
    /// one pierces the other's interior without a vertex or an edge meeting it,
    /// the value is an upper bound).
    pub fn distance_to(&self, other: &Polygon) -> Real {
        let vertices = self
            .vertices()
            .iter()
            .map(|&v| other.distance_to_point(v))
            .chain(other.vertices().iter().map(|&v| self.distance_to_point(v)));
        let edges = self.edges().flat_map(|(a0, a1)| {
            other
                .edges()
                .map(move |(b0, b1)| segment_distance(a0, a1, b0, b1))
        });
        vertices.chain(edges).fold(Real::INFINITY, Real::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_square() -> Polygon {
        Polygon::quad(
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        )
    }

    #[test]
    fn square_area_normal_centroid() {
        let q = unit_square();
        assert_eq!(q.area(), 1.0);
        assert_eq!(q.normal(), Vec3::Z);
        assert!((q.centroid() - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-15);
        assert!(q.is_convex());
    }

    #[test]
    fn jacobian_integrates_to_area() {
        // A trapezoid and a triangle: the midpoint rule on a 64² grid of the
        // Jacobian is exact for the bilinear map (J is linear in u and v).
        let trap = Polygon::quad(
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(3.0, 0.0, 0.0),
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(0.5, 1.0, 0.0),
        );
        let tri = Polygon::triangle(
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 1.0),
            Vec3::new(0.0, 3.0, 0.0),
        );
        for poly in [trap, tri] {
            let n = 64;
            let mut sum = 0.0;
            for i in 0..n {
                for j in 0..n {
                    let u = (i as Real + 0.5) / n as Real;
                    let v = (j as Real + 0.5) / n as Real;
                    sum += poly.jacobian_at(u, v);
                }
            }
            sum /= (n * n) as Real;
            assert!(
                (sum - poly.area()).abs() < 1e-12 * poly.area(),
                "{sum} vs {}",
                poly.area()
            );
        }
    }

    #[test]
    fn split_children_tile_parent() {
        let trap = Polygon::quad(
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(3.0, 0.0, 0.0),
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(0.5, 1.0, 0.0),
        );
        let tri = Polygon::triangle(
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 1.0),
            Vec3::new(0.0, 3.0, 0.0),
        );
        for poly in [trap, tri] {
            let children = poly.split4();
            let sum: Real = children.iter().map(|c| c.area()).sum();
            assert!((sum - poly.area()).abs() < 1e-12 * poly.area());
            for c in &children {
                assert!((c.normal() - poly.normal()).length() < 1e-12);
                assert!(poly.contains_in_plane(c.centroid(), 1e-12));
                assert!(c.is_convex());
            }
        }
    }

    #[test]
    fn flipped_reverses_normal() {
        let q = unit_square();
        assert_eq!(q.flipped().normal(), -Vec3::Z);
        let t = Polygon::triangle(Vec3::ZERO, Vec3::X, Vec3::Y);
        assert_eq!(t.flipped().normal(), -Vec3::Z);
        assert_eq!(t.flipped().area(), t.area());
    }
}
