//! How does a file's polygon become patches? Planar convex quads stay quads,
//! triangles stay triangles; a non-planar quad is split along its v0–v2
//! diagonal; every other polygon (five or more vertices, or a non-convex quad)
//! is triangulated in its plane: a fan when convex, ear clipping otherwise
//! (Meisters 1975, "Polygons have ears").

use super::validate::{PLANARITY_TOLERANCE, ZERO_AREA_TOLERANCE};
use crate::geometry::Polygon;
use crate::math::{Real, Vec3};

/// What became of one input polygon.
#[derive(Clone, Debug, PartialEq)]
pub enum Polygonized {
    /// Zero area (within [`ZERO_AREA_TOLERANCE`]): nothing to keep.
    ZeroArea,
    /// Self-intersecting or folded so that no ear exists: cannot be triangulated.
    SelfIntersecting,
    /// The patches, in the input's winding; `nonplanar` is `Some((deviation,
    /// tolerance))` when the input was not planar within [`PLANARITY_TOLERANCE`].
    Patches {
        /// One quad, or triangles.
        polygons: Vec<Polygon>,
        /// Deviation from planarity and the tolerance, in scene units, if over it.
        nonplanar: Option<(Real, Real)>,
    },
}

/// Turns the polygon `v` (3 or more vertices, counter-clockwise seen from its
/// front) into planar convex patches. See the module doc for the rules.
pub fn polygonize(v: &[Vec3]) -> Polygonized {
    let n = v.len();
    if n < 3 {
        return Polygonized::ZeroArea;
    }
    // Newell's normal: Σ v_i × v_{i+1}, twice the vector area; exact for planar polygons.
    let newell: Vec3 = (0..n).map(|i| v[i].cross(v[(i + 1) % n])).sum();
    let size = (0..n)
        .map(|i| (v[(i + 1) % n] - v[i]).length())
        .fold(0.0, Real::max);
    let area = 0.5 * newell.length();
    if area.is_nan() || area <= ZERO_AREA_TOLERANCE * size * size {
        return Polygonized::ZeroArea;
    }
    let normal = newell / newell.length();
    if n == 3 {
        return Polygonized::Patches {
            polygons: vec![Polygon::triangle(v[0], v[1], v[2])],
            nonplanar: None,
        };
    }
    // Deviation: the largest distance of a vertex from the plane through v0
    // with Newell's normal, as `Polygon::planarity_error` measures it (for a
    // quad, Newell's normal is (v2 − v0) × (v3 − v1), the same vector), so that
    // a quad kept here passes `validate`.
    let deviation = v
        .iter()
        .map(|p| (*p - v[0]).dot(normal).abs())
        .fold(0.0, Real::max);
    let tolerance = PLANARITY_TOLERANCE * size;
    let nonplanar = (deviation > tolerance).then_some((deviation, tolerance));
    if n == 4 && nonplanar.is_some() {
        // Split along the first diagonal, keeping the winding of each half.
        let polygons = [[0, 1, 2], [0, 2, 3]]
            .iter()
            .map(|t| Polygon::triangle(v[t[0]], v[t[1]], v[t[2]]))
            .filter(|t| !super::validate::is_zero_area(t))
            .collect();
        return Polygonized::Patches {
            polygons,
            nonplanar,
        };
    }
    // Project into the plane: (u, w) with u × w = normal, so the polygon winds
    // counter-clockwise (positive area) in 2D.
    let c: Vec3 = v.iter().copied().sum::<Vec3>() / n as Real;
    let u_axis = normal.any_orthonormal_vector();
    let w_axis = normal.cross(u_axis);
    let p2: Vec<[Real; 2]> = v
        .iter()
        .map(|p| [(*p - c).dot(u_axis), (*p - c).dot(w_axis)])
        .collect();
    // Drop vertices that are collinear with their neighbours (or repeated):
    // they would give zero-area triangles.
    let eps = ZERO_AREA_TOLERANCE * size * size;
    let mut idx: Vec<usize> = (0..n).collect();
    loop {
        let k = idx.len();
        if k < 3 {
            return Polygonized::ZeroArea;
        }
        let flat = (0..k).find(|&i| {
            let (a, b, cc) = (p2[idx[(i + k - 1) % k]], p2[idx[i]], p2[idx[(i + 1) % k]]);
            cross(a, b, cc).abs() <= eps
        });
        match flat {
            Some(i) => {
                idx.remove(i);
            }
            None => break,
        }
    }
    let k = idx.len();
    let convex =
        (0..k).all(|i| cross(p2[idx[i]], p2[idx[(i + 1) % k]], p2[idx[(i + 2) % k]]) > 0.0);
    let polygons = if k == 3 {
        vec![Polygon::triangle(v[idx[0]], v[idx[1]], v[idx[2]])]
    } else if k == 4 && n == 4 && convex {
        vec![Polygon::quad(v[0], v[1], v[2], v[3])]
    } else if k == 4 && convex {
        // A polygon of five or more vertices that is a convex quad once its
        // collinear vertices are gone: triangulate it all the same.
        fan(v, &idx)
    } else if convex {
        fan(v, &idx)
    } else if self_intersects(&p2, &idx) {
        return Polygonized::SelfIntersecting;
    } else {
        match ear_clip(v, &p2, idx) {
            Some(t) => t,
            None => return Polygonized::SelfIntersecting,
        }
    };
    Polygonized::Patches {
        polygons,
        nonplanar,
    }
}

/// (b − a) × (c − b), the turn at b: positive for a left (convex) turn.
fn cross(a: [Real; 2], b: [Real; 2], c: [Real; 2]) -> Real {
    (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
}

/// True when two edges of the closed polygon `idx` that do not share a vertex
/// cross or touch (O(k²), k is small).
fn self_intersects(p2: &[[Real; 2]], idx: &[usize]) -> bool {
    let k = idx.len();
    let seg = |i: usize| (p2[idx[i]], p2[idx[(i + 1) % k]]);
    (0..k).any(|i| {
        (i + 2..k).any(|j| {
            if (j + 1) % k == i {
                return false; // adjacent through the closing edge
            }
            let ((a, b), (c, d)) = (seg(i), seg(j));
            let (d1, d2) = (cross(a, b, c).signum(), cross(a, b, d).signum());
            let (d3, d4) = (cross(c, d, a).signum(), cross(c, d, b).signum());
            d1 != d2 && d3 != d4
        })
    })
}

/// The fan from the first kept vertex.
fn fan(v: &[Vec3], idx: &[usize]) -> Vec<Polygon> {
    (1..idx.len() - 1)
        .map(|i| Polygon::triangle(v[idx[0]], v[idx[i]], v[idx[i + 1]]))
        .collect()
}

/// Ear clipping of the simple polygon `idx` (counter-clockwise in `p2`);
/// `None` when no ear exists (a self-intersecting polygon).
fn ear_clip(v: &[Vec3], p2: &[[Real; 2]], mut idx: Vec<usize>) -> Option<Vec<Polygon>> {
    let mut out = Vec::with_capacity(idx.len() - 2);
    while idx.len() > 3 {
        let k = idx.len();
        let ear = (0..k).find(|&i| {
            let (ia, ib, ic) = (idx[(i + k - 1) % k], idx[i], idx[(i + 1) % k]);
            let (a, b, c) = (p2[ia], p2[ib], p2[ic]);
            // An ear: a convex corner whose triangle holds no other vertex.
            cross(a, b, c) > 0.0
                && idx.iter().all(|&j| {
                    j == ia
                        || j == ib
                        || j == ic
                        || !(cross(a, b, p2[j]) >= 0.0
                            && cross(b, c, p2[j]) >= 0.0
                            && cross(c, a, p2[j]) >= 0.0)
                })
        })?;
        let (ia, ib, ic) = (idx[(ear + k - 1) % k], idx[ear], idx[(ear + 1) % k]);
        out.push(Polygon::triangle(v[ia], v[ib], v[ic]));
        idx.remove(ear);
    }
    // The last three must still turn left, else the polygon folded over itself.
    let (a, b, c) = (p2[idx[0]], p2[idx[1]], p2[idx[2]]);
    if cross(a, b, c) <= 0.0 {
        return None;
    }
    out.push(Polygon::triangle(v[idx[0]], v[idx[1]], v[idx[2]]));
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(ps: &[Polygon]) -> Real {
        ps.iter().map(|p| p.area()).sum()
    }

    fn patches(r: Polygonized) -> (Vec<Polygon>, Option<(Real, Real)>) {
        match r {
            Polygonized::Patches {
                polygons,
                nonplanar,
            } => (polygons, nonplanar),
            other => panic!("expected patches, got {other:?}"),
        }
    }

    #[test]
    fn convex_quad_stays_a_quad() {
        let v = [
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let (p, np) = patches(polygonize(&v));
        assert_eq!(p, vec![Polygon::quad(v[0], v[1], v[2], v[3])]);
        assert_eq!(np, None);
    }

    #[test]
    fn l_shape_is_ear_clipped_with_its_area_and_normal() {
        // An L of area 3 in the plane z = 0, counter-clockwise from +z.
        let v: Vec<Vec3> = [
            (0.0, 0.0),
            (2.0, 0.0),
            (2.0, 1.0),
            (1.0, 1.0),
            (1.0, 2.0),
            (0.0, 2.0),
        ]
        .iter()
        .map(|&(x, y)| Vec3::new(x, y, 0.0))
        .collect();
        let (p, _) = patches(polygonize(&v));
        assert_eq!(p.len(), 4);
        assert!((area(&p) - 3.0).abs() < 1e-12, "{}", area(&p));
        for t in &p {
            assert!((t.normal() - Vec3::Z).length() < 1e-12);
        }
    }

    #[test]
    fn non_convex_quad_becomes_two_triangles() {
        // A dart: vertex 3 is reflex. Area = 1 (two triangles of 0.5).
        let v = [
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
            Vec3::new(0.5, 0.5, 0.0),
        ];
        let (p, _) = patches(polygonize(&v));
        assert_eq!(p.len(), 2);
        // The triangle 0, 1, 2 (area 2) less the notch 2, 3, 0 (area 0.5).
        let expected = 1.5;
        assert!(
            (area(&p) - expected).abs() < 1e-12,
            "{} vs {expected}",
            area(&p)
        );
    }

    #[test]
    fn bowtie_is_self_intersecting_or_zero() {
        let v = [
            Vec3::ZERO,
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        // Its Newell area is zero: the two lobes cancel.
        assert_eq!(polygonize(&v), Polygonized::ZeroArea);
        let w = [
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.0, 2.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
        ];
        assert_eq!(polygonize(&w), Polygonized::SelfIntersecting);
    }

    #[test]
    fn twisted_quad_is_split_and_flagged() {
        let v = [
            Vec3::ZERO,
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.1),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let (p, np) = patches(polygonize(&v));
        assert_eq!(p.len(), 2);
        let (dev, tol) = np.expect("flagged non-planar");
        assert!(dev > tol);
    }

    #[test]
    fn pentagon_with_a_collinear_vertex_has_no_slivers() {
        let v = [
            Vec3::ZERO,
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let (p, _) = patches(polygonize(&v));
        assert_eq!(p.len(), 2);
        assert!((area(&p) - 2.0).abs() < 1e-12);
        assert!(p.iter().all(|t| t.area() > 0.1));
    }
}
