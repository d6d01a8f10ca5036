//! The conforming triangulation of each input polygon's leaves (Cohen & Wallace
//! 1993, §6): collect the leaves' vertices and the points that neighbouring
//! leaves (of this polygon or of polygons sharing an edge) place on each leaf
//! edge, then triangulate them with every leaf edge, split at those points, as
//! a constraint of `spade`'s constrained Delaunay triangulation.

use crate::geometry::{Polygon, point_segment_distance};
use crate::math::{Real, Vec3};
use crate::scene::Scene;
use crate::solution::Solution;
use rayon::prelude::*;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};
use std::collections::HashMap;
use thiserror::Error;

/// Why a solution could not be meshed.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum MeshError {
    /// An element names a patch that the scene lacks.
    #[error(
        "element {element} belongs to patch {patch}, but the scene has {patches} patches: mesh a solution with the scene it was solved on"
    )]
    UnknownPatch {
        /// The element's index in the solution.
        element: usize,
        /// The patch it names.
        patch: u32,
        /// The scene's patch count.
        patches: usize,
    },
    /// A patch has no element, so the solution does not tile the scene.
    #[error(
        "patch {patch} (surface `{surface}`) has no solved element: the solution must cover every patch"
    )]
    UncoveredPatch {
        /// The patch index.
        patch: usize,
        /// Its surface's name.
        surface: String,
    },
    /// A patch of zero area has no plane to triangulate in.
    #[error("patch {patch} has zero area (no plane to triangulate in)")]
    DegeneratePatch {
        /// The patch index.
        patch: usize,
    },
    /// An element does not lie in its patch's plane.
    #[error(
        "element {element} lies {distance:.3e} scene units off the plane of its patch {patch}: elements must be parts of their patch"
    )]
    ElementOffPatch {
        /// The element's index in the solution.
        element: usize,
        /// Its patch.
        patch: u32,
        /// The largest distance of one of its vertices from the plane.
        distance: Real,
    },
    /// `spade` refused the points.
    #[error("patch {patch}: triangulation failed: {message}")]
    Triangulation {
        /// The patch index.
        patch: usize,
        /// What went wrong.
        message: String,
    },
}

/// One input polygon's triangulation, before radiance is attached.
#[derive(Clone, Debug)]
pub(crate) struct PatchMesh {
    /// The patch index.
    pub patch: u32,
    /// Point positions (the original 3D points: shared edges stay bit-identical).
    pub positions: Vec<Vec3>,
    /// Triangles as indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
    /// The solution element each triangle lies in.
    pub triangle_leaf: Vec<u32>,
    /// The polygon's interior angle at each boundary point (π inside an edge,
    /// the corner's angle at a corner; 0 for interior points).
    pub angle: Vec<Real>,
    /// The solution element of each local leaf.
    pub leaves: Vec<u32>,
    /// CSR: each local leaf's ring of points (its corners and the points on
    /// its edges, in boundary order).
    pub ring_offsets: Vec<u32>,
    /// The rings' point indices.
    pub ring: Vec<u32>,
    /// CSR: the local leaves touching each point.
    touch_offsets: Vec<u32>,
    touch: Vec<u32>,
}

impl PatchMesh {
    fn touching(&self, p: usize) -> &[u32] {
        &self.touch[self.touch_offsets[p] as usize..self.touch_offsets[p + 1] as usize]
    }

    /// Local leaf `l`'s ring of point indices.
    pub fn ring_of(&self, l: usize) -> &[u32] {
        &self.ring[self.ring_offsets[l] as usize..self.ring_offsets[l + 1] as usize]
    }
}

fn dist2(a: [Real; 2], b: [Real; 2]) -> Real {
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    dx * dx + dy * dy
}

/// True when `v` lies within `eps` of an edge of `poly`, strictly between its ends.
fn on_edge_interior(poly: &Polygon, v: Vec3, eps: Real) -> bool {
    poly.edges().any(|(a, b)| {
        let d = b - a;
        let len2 = d.length_squared();
        if len2 == 0.0 {
            return false;
        }
        let t = (v - a).dot(d) / len2;
        let len = len2.sqrt();
        t * len > eps && (1.0 - t) * len > eps && ((v - a) - d * t).length() <= eps
    })
}

/// True when `v` lies within `eps` of `poly`'s boundary (edges, ends included).
fn on_boundary(poly: &Polygon, v: Vec3, eps: Real) -> bool {
    poly.edges()
        .any(|(a, b)| point_segment_distance(v, a, b) <= eps)
}

/// Meshes every patch of `scene` covered by `solution`'s leaves.
pub(crate) fn conform(scene: &Scene, solution: &Solution) -> Result<Vec<PatchMesh>, MeshError> {
    let np = scene.patches.len();
    let mut by_patch: Vec<Vec<u32>> = vec![Vec::new(); np];
    for (i, e) in solution.elements.iter().enumerate() {
        if e.patch as usize >= np {
            return Err(MeshError::UnknownPatch {
                element: i,
                patch: e.patch,
                patches: np,
            });
        }
        by_patch[e.patch as usize].push(i as u32);
    }
    for (p, leaves) in by_patch.iter().enumerate() {
        if leaves.is_empty() {
            let s = scene.patches[p].surface as usize;
            return Err(MeshError::UncoveredPatch {
                patch: p,
                surface: scene
                    .surfaces
                    .get(s)
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
            });
        }
    }
    // Points closer than this (1e-9 of the scene's size) are the same point.
    let eps = 1e-9 * scene.bbox().diagonal().max(Real::MIN_POSITIVE);

    // Step 1: each patch's leaf vertices on its own boundary, the only ones
    // that can lie on another patch's edge.
    let candidates: Vec<Vec<Vec3>> = (0..np)
        .into_par_iter()
        .map(|p| {
            let poly = scene.patches[p].polygon;
            let mut c: Vec<Vec3> = by_patch[p]
                .iter()
                .flat_map(|&e| solution.elements[e as usize].polygon.vertices().to_vec())
                .filter(|&v| on_boundary(&poly, v, eps))
                .collect();
            c.sort_unstable_by(|a, b| {
                a.x.total_cmp(&b.x)
                    .then(a.y.total_cmp(&b.y))
                    .then(a.z.total_cmp(&b.z))
            });
            c.dedup();
            c
        })
        .collect();

    // Step 2: patches whose boxes touch (sweep along x), then the neighbours'
    // boundary vertices that fall inside one of this patch's edges.
    let boxes: Vec<_> = scene
        .patches
        .iter()
        .map(|p| {
            let b = p.polygon.bbox();
            (b.min - Vec3::splat(eps), b.max + Vec3::splat(eps))
        })
        .collect();
    let mut order: Vec<usize> = (0..np).collect();
    order.sort_by(|&a, &b| boxes[a].0.x.total_cmp(&boxes[b].0.x).then(a.cmp(&b)));
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); np];
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if boxes[j].0.x > boxes[i].1.x {
                break;
            }
            let overlap = boxes[i].0.y <= boxes[j].1.y
                && boxes[j].0.y <= boxes[i].1.y
                && boxes[i].0.z <= boxes[j].1.z
                && boxes[j].0.z <= boxes[i].1.z;
            if overlap {
                neighbours[i].push(j as u32);
                neighbours[j].push(i as u32);
            }
        }
    }
    let extra: Vec<Vec<Vec3>> = (0..np)
        .into_par_iter()
        .map(|p| {
            let poly = scene.patches[p].polygon;
            let mut ns = neighbours[p].clone();
            ns.sort_unstable();
            ns.iter()
                .flat_map(|&q| candidates[q as usize].iter().copied())
                .filter(|&v| on_edge_interior(&poly, v, eps))
                .collect()
        })
        .collect();

    // Step 3: triangulate each patch.
    (0..np)
        .into_par_iter()
        .map(|p| patch_mesh(scene, solution, p, &by_patch[p], &extra[p]))
        .collect()
}

/// Points of one patch, merged by quantised 2D position.
struct PointSet {
    pos3: Vec<Vec3>,
    pos2: Vec<[Real; 2]>,
    hash: HashMap<(i64, i64), u32>,
    cell: Real,
}

impl PointSet {
    fn insert(&mut self, v: Vec3, p2: [Real; 2]) -> u32 {
        let kx = (p2[0] / self.cell).round() as i64;
        let ky = (p2[1] / self.cell).round() as i64;
        // Same cell means closer than √2·cell, so accepting up to 2·cell never
        // lets two points share a key.
        let tol2 = 4.0 * self.cell * self.cell;
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(&id) = self.hash.get(&(kx + dx, ky + dy)) {
                    if dist2(self.pos2[id as usize], p2) <= tol2 {
                        return id;
                    }
                }
            }
        }
        let id = self.pos3.len() as u32;
        self.pos3.push(v);
        self.pos2.push(p2);
        self.hash.insert((kx, ky), id);
        id
    }
}

/// A uniform grid over a patch's 2D points, compressed rows (no per-cell Vec).
struct Grid {
    min: [Real; 2],
    size: [Real; 2],
    dims: [usize; 2],
    offsets: Vec<u32>,
    ids: Vec<u32>,
}

impl Grid {
    fn new(points: &[[Real; 2]], target_cell: Real) -> Grid {
        let mut min = [Real::INFINITY; 2];
        let mut max = [Real::NEG_INFINITY; 2];
        for p in points {
            for k in 0..2 {
                min[k] = min[k].min(p[k]);
                max[k] = max[k].max(p[k]);
            }
        }
        let mut dims = [1usize; 2];
        let mut size = [1.0; 2];
        for k in 0..2 {
            let w = (max[k] - min[k]).max(Real::MIN_POSITIVE);
            dims[k] = ((w / target_cell) as usize).clamp(1, 2048);
            size[k] = w / dims[k] as Real;
        }
        let mut grid = Grid {
            min,
            size,
            dims,
            offsets: vec![0; dims[0] * dims[1] + 1],
            ids: vec![0; points.len()],
        };
        let cells: Vec<usize> = points.iter().map(|&p| grid.cell_of(p)).collect();
        for &c in &cells {
            grid.offsets[c + 1] += 1;
        }
        for c in 0..dims[0] * dims[1] {
            grid.offsets[c + 1] += grid.offsets[c];
        }
        let mut fill = grid.offsets.clone();
        for (i, &c) in cells.iter().enumerate() {
            grid.ids[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        grid
    }

    fn coords(&self, p: [Real; 2]) -> [i64; 2] {
        let mut c = [0i64; 2];
        for k in 0..2 {
            c[k] = (((p[k] - self.min[k]) / self.size[k]).floor() as i64)
                .clamp(0, self.dims[k] as i64 - 1);
        }
        c
    }

    fn cell_of(&self, p: [Real; 2]) -> usize {
        let c = self.coords(p);
        c[1] as usize * self.dims[0] + c[0] as usize
    }

    /// The points within `eps` of the open segment a → b (ids `ia`, `ib`
    /// excluded), as (t, id) sorted by t, into `out`.
    #[allow(clippy::too_many_arguments)]
    fn on_segment(
        &self,
        pos2: &[[Real; 2]],
        a: [Real; 2],
        b: [Real; 2],
        ia: u32,
        ib: u32,
        eps: Real,
        out: &mut Vec<(Real, u32)>,
    ) {
        out.clear();
        let d = [b[0] - a[0], b[1] - a[1]];
        let len2 = d[0] * d[0] + d[1] * d[1];
        if len2 == 0.0 {
            return;
        }
        let len = len2.sqrt();
        // Sample the segment at most one cell apart; a point within eps (< a cell)
        // of it then lies in the 3 × 3 cells around some sample's cell.
        let step = self.size[0].min(self.size[1]);
        let steps = (len / step).ceil() as usize + 1;
        let mut last = [i64::MIN; 2];
        for s in 0..=steps {
            let t = s as Real / steps as Real;
            let c = self.coords([a[0] + t * d[0], a[1] + t * d[1]]);
            if c == last {
                continue;
            }
            last = c;
            for dy in -1..=1 {
                let y = c[1] + dy;
                if y < 0 || y >= self.dims[1] as i64 {
                    continue;
                }
                for dx in -1..=1 {
                    let x = c[0] + dx;
                    if x < 0 || x >= self.dims[0] as i64 {
                        continue;
                    }
                    let cell = y as usize * self.dims[0] + x as usize;
                    for &id in
                        &self.ids[self.offsets[cell] as usize..self.offsets[cell + 1] as usize]
                    {
                        if id == ia || id == ib {
                            continue;
                        }
                        let p = pos2[id as usize];
                        let w = [p[0] - a[0], p[1] - a[1]];
                        let t = (w[0] * d[0] + w[1] * d[1]) / len2;
                        let dist = (w[0] * d[1] - w[1] * d[0]).abs() / len;
                        if dist <= eps && t * len > eps && (1.0 - t) * len > eps {
                            out.push((t, id));
                        }
                    }
                }
            }
        }
        out.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        out.dedup_by_key(|x| x.1);
    }
}

fn patch_mesh(
    scene: &Scene,
    solution: &Solution,
    patch: usize,
    leaves: &[u32],
    extra: &[Vec3],
) -> Result<PatchMesh, MeshError> {
    let poly = scene.patches[patch].polygon;
    let n = poly.normal();
    if n == Vec3::ZERO {
        return Err(MeshError::DegeneratePatch { patch });
    }
    // The plane frame: origin v0, x along the longest edge, y = n × x, so
    // counter-clockwise in 2D is counter-clockwise seen from the lit side.
    let o = poly.vertex(0);
    let (ea, eb) = poly
        .edges()
        .max_by(|x, y| (x.1 - x.0).length().total_cmp(&(y.1 - y.0).length()))
        .expect("a polygon has edges");
    let e1 = (eb - ea).normalize();
    let e2 = n.cross(e1);
    let to2 = |v: Vec3| {
        let d = v - o;
        [d.dot(e1), d.dot(e2)]
    };
    let diam = poly.bbox().diagonal();
    let eps = 1e-9 * diam;
    let mut points = PointSet {
        pos3: Vec::new(),
        pos2: Vec::new(),
        hash: HashMap::new(),
        cell: eps,
    };

    // Collect the polygon's corners, the leaves' corners and the neighbours' points.
    for &v in poly.vertices() {
        points.insert(v, to2(v));
    }
    let mut corner_offsets = Vec::with_capacity(leaves.len() + 1);
    corner_offsets.push(0u32);
    let mut corners: Vec<u32> = Vec::with_capacity(4 * leaves.len());
    for &e in leaves {
        let leaf = &solution.elements[e as usize].polygon;
        let mut off = 0.0 as Real;
        for &v in leaf.vertices() {
            off = off.max((v - o).dot(n).abs());
            corners.push(points.insert(v, to2(v)));
        }
        if off > 1e-6 * diam {
            return Err(MeshError::ElementOffPatch {
                element: e as usize,
                patch: patch as u32,
                distance: off,
            });
        }
        corner_offsets.push(corners.len() as u32);
    }
    for &v in extra {
        points.insert(v, to2(v));
    }
    let PointSet { pos3, mut pos2, .. } = points;
    let npts = pos3.len();

    // Mark the polygon's boundary points and snap them onto their edge.
    let poly2: Vec<[Real; 2]> = poly.vertices().iter().map(|&v| to2(v)).collect();
    let mut angle = vec![0.0; npts];
    let nc = poly2.len();
    let corner_angle = |k: usize| {
        let (a, prev, next) = (poly2[k], poly2[(k + nc - 1) % nc], poly2[(k + 1) % nc]);
        let u = [prev[0] - a[0], prev[1] - a[1]];
        let v = [next[0] - a[0], next[1] - a[1]];
        (u[0] * v[1] - u[1] * v[0])
            .abs()
            .atan2(u[0] * v[0] + u[1] * v[1])
    };
    for (i, p) in pos2.iter_mut().enumerate() {
        for k in 0..poly2.len() {
            let (a, b) = (poly2[k], poly2[(k + 1) % poly2.len()]);
            let d = [b[0] - a[0], b[1] - a[1]];
            let len2 = d[0] * d[0] + d[1] * d[1];
            if len2 == 0.0 {
                continue;
            }
            let len = len2.sqrt();
            let w = [p[0] - a[0], p[1] - a[1]];
            let t = (w[0] * d[0] + w[1] * d[1]) / len2;
            let dist = (w[0] * d[1] - w[1] * d[0]).abs() / len;
            if dist <= eps && t * len >= -eps && (1.0 - t) * len >= -eps {
                (*p, angle[i]) = if t * len <= eps {
                    (a, corner_angle(k))
                } else if (1.0 - t) * len <= eps {
                    (b, corner_angle((k + 1) % nc))
                } else {
                    ([a[0] + t * d[0], a[1] + t * d[1]], crate::math::PI)
                };
                break;
            }
        }
    }

    // Each leaf's ring: its corners with the points on each edge between them.
    let area2 = poly.area().max(Real::MIN_POSITIVE);
    let grid = Grid::new(&pos2, 2.0 * (area2 / npts as Real).sqrt());
    let mut ring_offsets = vec![0u32];
    let mut ring: Vec<u32> = Vec::with_capacity(corners.len() * 2);
    let mut edges: Vec<[usize; 2]> = Vec::with_capacity(corners.len() * 2);
    let mut touch_count = vec![0u32; npts + 1];
    let mut buf = Vec::new();
    for l in 0..leaves.len() {
        let c = &corners[corner_offsets[l] as usize..corner_offsets[l + 1] as usize];
        let start = ring.len();
        for k in 0..c.len() {
            let (ia, ib) = (c[k], c[(k + 1) % c.len()]);
            ring.push(ia);
            grid.on_segment(
                &pos2,
                pos2[ia as usize],
                pos2[ib as usize],
                ia,
                ib,
                eps,
                &mut buf,
            );
            let mut prev = ia;
            for &(_, id) in &buf {
                ring.push(id);
                edges.push([prev.min(id) as usize, prev.max(id) as usize]);
                prev = id;
            }
            if prev != ib {
                edges.push([prev.min(ib) as usize, prev.max(ib) as usize]);
            }
        }
        for &id in &ring[start..] {
            touch_count[id as usize + 1] += 1;
        }
        ring_offsets.push(ring.len() as u32);
    }
    // The touching leaves of each point, compressed rows.
    for i in 0..npts {
        touch_count[i + 1] += touch_count[i];
    }
    let touch_offsets = touch_count;
    let mut touch = vec![0u32; touch_offsets[npts] as usize];
    let mut fill = touch_offsets.clone();
    for l in 0..leaves.len() {
        for &id in &ring[ring_offsets[l] as usize..ring_offsets[l + 1] as usize] {
            touch[fill[id as usize] as usize] = l as u32;
            fill[id as usize] += 1;
        }
    }
    edges.sort_unstable();
    edges.dedup();

    // Triangulate with every leaf edge as a constraint.
    let verts: Vec<Point2<Real>> = pos2.iter().map(|p| Point2::new(p[0], p[1])).collect();
    let mut conflicts = 0usize;
    let cdt =
        ConstrainedDelaunayTriangulation::<Point2<Real>>::try_bulk_load_cdt(verts, edges, |_| {
            conflicts += 1
        })
        .map_err(|err| MeshError::Triangulation {
            patch,
            message: format!("{err:?}"),
        })?;
    if cdt.num_vertices() != npts {
        return Err(MeshError::Triangulation {
            patch,
            message: format!(
                "{} points collapsed to {} vertices",
                npts,
                cdt.num_vertices()
            ),
        });
    }
    // Remove the faces outside the polygon (slivers between the convex hull and
    // boundary points that rounding put a hair inside it): flood from the hull
    // across edges that are not constraints.
    let mut outside = vec![false; cdt.num_all_faces()];
    let mut stack = Vec::new();
    for e in cdt.convex_hull() {
        let e = if e.face().is_outer() { e.rev() } else { e };
        if e.as_undirected().is_constraint_edge() {
            continue;
        }
        if let Some(f) = e.face().as_inner() {
            let i = f.fix().index();
            if !outside[i] {
                outside[i] = true;
                stack.push(f.fix());
            }
        }
    }
    while let Some(f) = stack.pop() {
        for e in cdt.face(f).adjacent_edges() {
            if e.as_undirected().is_constraint_edge() {
                continue;
            }
            if let Some(g) = e.rev().face().as_inner() {
                let i = g.fix().index();
                if !outside[i] {
                    outside[i] = true;
                    stack.push(g.fix());
                }
            }
        }
    }
    let mut pm = PatchMesh {
        patch: patch as u32,
        positions: pos3,
        triangles: Vec::with_capacity(cdt.num_inner_faces()),
        triangle_leaf: Vec::with_capacity(cdt.num_inner_faces()),
        angle,
        leaves: leaves.to_vec(),
        ring_offsets,
        ring,
        touch_offsets,
        touch,
    };
    for f in cdt.inner_faces() {
        if outside[f.fix().index()] {
            continue;
        }
        let t = f.vertices().map(|v| v.fix().index() as u32);
        // The leaf whose ring holds all three vertices (unique for a
        // non-degenerate triangle: two convex leaves share at most a segment).
        let leaf = pm
            .touching(t[0] as usize)
            .iter()
            .copied()
            .find(|l| {
                pm.touching(t[1] as usize).contains(l) && pm.touching(t[2] as usize).contains(l)
            })
            .or_else(|| pm.touching(t[0] as usize).first().copied())
            .unwrap_or(0);
        pm.triangles.push(t);
        pm.triangle_leaf.push(leaves[leaf as usize]);
    }
    Ok(pm)
}
