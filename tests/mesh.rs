//! Conforming meshes: invariants after adaptive refinement, reconstruction of
//! each surface's mean, PLY and OBJ export.

use radiosity::geometry::Polygon;
use radiosity::math::{PI, Real, Rgb, Vec3};
use radiosity::mesh::{self, Mesh, MeshOptions, Reconstruction, ply};
use radiosity::scene::{Material, Patch, Scene, Surface, presets};
use radiosity::solution::{Solution, SolvedElement};
use std::collections::HashMap;

/// Leaves of every patch by repeated `split4`: each element is split while
/// shallower than `min_depth`, or while shallower than `max_depth` and its
/// centroid lies within twice its size of `focus`, which makes neighbouring
/// leaves of different depths (T-vertices) around the focus and across
/// shared edges. Radiosity is `b` at the leaf's centroid.
pub fn adaptive_solution(
    scene: &Scene,
    min_depth: u32,
    max_depth: u32,
    focus: Vec3,
    b: impl Fn(Vec3) -> Rgb,
) -> Solution {
    #[allow(clippy::too_many_arguments)]
    fn rec(
        poly: Polygon,
        depth: u32,
        patch: u32,
        min_depth: u32,
        max_depth: u32,
        focus: Vec3,
        b: &dyn Fn(Vec3) -> Rgb,
        out: &mut Vec<SolvedElement>,
    ) {
        let near = (poly.centroid() - focus).length() < 2.0 * poly.max_edge_length();
        if depth < min_depth || (depth < max_depth && near) {
            for c in poly.split4() {
                rec(c, depth + 1, patch, min_depth, max_depth, focus, b, out);
            }
        } else {
            out.push(SolvedElement {
                polygon: poly,
                patch,
                radiosity: b(poly.centroid()),
            });
        }
    }
    let mut elements = Vec::new();
    for (i, p) in scene.patches.iter().enumerate() {
        rec(
            p.polygon,
            0,
            i as u32,
            min_depth,
            max_depth,
            focus,
            &b,
            &mut elements,
        );
    }
    Solution { elements }
}

/// The Cornell box refined towards a point on the ceiling near the light's
/// corner, so the ceiling quads and the light have leaves of different sizes
/// along their shared edges.
pub fn cornell_adaptive(b: impl Fn(Vec3) -> Rgb) -> (Scene, Solution) {
    let scene = presets::cornell();
    let focus = Vec3::new(213.0, 548.8, 227.0);
    let sol = adaptive_solution(&scene, 1, 6, focus, b);
    (scene, sol)
}

fn key(p: Vec3) -> [u64; 3] {
    p.to_array().map(f64::to_bits)
}

/// A point strictly inside segment a–b (beyond `eps` from its ends, within `eps` of it).
fn strictly_inside(p: Vec3, a: Vec3, b: Vec3, eps: Real) -> bool {
    let d = b - a;
    let len = d.length();
    let t = (p - a).dot(d) / (len * len);
    t * len > eps && (1.0 - t) * len > eps && ((p - a) - d * t).length() < eps
}

fn on_polygon_boundary(p: Vec3, poly: &Polygon, eps: Real) -> bool {
    poly.edges().any(|(a, b)| {
        let d = b - a;
        let t = ((p - a).dot(d) / d.length_squared()).clamp(0.0, 1.0);
        (p - (a + d * t)).length() < eps
    })
}

#[test]
fn cornell_adaptive_mesh_is_conforming() {
    let (scene, sol) = cornell_adaptive(|_| Rgb::splat(1.0));
    assert!(sol.elements.len() > 300, "{} leaves", sol.elements.len());
    let m = mesh::build(&scene, &sol, &MeshOptions::default()).unwrap();
    let eps = 1e-6; // mm: far below any leaf (≥ 3 mm) and far above rounding (1e-13 mm).
    // The refinement does make T-vertices: mesh vertices strictly inside a leaf's edge.
    let t_vertices = m
        .positions
        .iter()
        .filter(|&&p| {
            sol.elements.iter().any(|e| {
                let b = e.polygon.bbox();
                p.cmpge(b.min - Vec3::splat(eps)).all()
                    && p.cmple(b.max + Vec3::splat(eps)).all()
                    && e.polygon
                        .edges()
                        .any(|(a, b)| strictly_inside(p, a, b, eps))
            })
        })
        .count();
    assert!(
        t_vertices > 20,
        "only {t_vertices} T-vertices: the test refines too evenly"
    );
    assert_conforming(&scene, &m, eps);
}

#[test]
fn classical_uniform_elements_mesh_is_conforming() {
    // The classical solver's elements: each patch split to its own depth, so the
    // ceiling quads, the light and the walls meet with different leaf sizes.
    let scene = presets::cornell();
    let els = radiosity::classic::elements::uniform(&scene, 60.0);
    let sol = Solution {
        elements: els
            .elements
            .iter()
            .map(|e| SolvedElement {
                polygon: e.polygon,
                patch: e.patch,
                radiosity: Rgb::ONE,
            })
            .collect(),
    };
    let m = mesh::build(&scene, &sol, &MeshOptions::default()).unwrap();
    assert_conforming(&scene, &m, 1e-6);
}

#[test]
fn hierarchical_solution_mesh_is_conforming() {
    // A real hierarchical refinement of the Cornell box (ε 10× the default:
    // coarser, to stay fast, and still leaves of many depths side by side).
    let scene = presets::cornell();
    let config = radiosity::hierarchy::HierarchyConfig {
        eps: 2e-4,
        ..Default::default()
    };
    let run = radiosity::hierarchy::run(&scene, &config).unwrap();
    let m = mesh::build(&scene, &run.solution, &MeshOptions::default()).unwrap();
    assert_conforming(&scene, &m, 1e-6);
}

/// Per patch: areas sum to the polygon's, interior edges are shared by two
/// triangles and boundary edges by one, triangles face the patch's way; per
/// group of coplanar patches: no vertex strictly inside any edge.
fn assert_conforming(scene: &Scene, m: &Mesh, eps: Real) {
    m.check_indices().unwrap();
    for (pi, patch) in scene.patches.iter().enumerate() {
        let tris: Vec<usize> = (0..m.triangles.len())
            .filter(|&t| m.triangle_patch[t] as usize == pi)
            .collect();
        // Triangle areas sum to the polygon's area (1e-9 relative: rounding only).
        let area: Real = tris.iter().map(|&t| m.triangle(t).area()).sum();
        let rel = (area - patch.polygon.area()).abs() / patch.polygon.area();
        assert!(rel < 1e-9, "patch {pi}: {area} vs {}", patch.polygon.area());
        // Every edge: two triangles inside, one on the boundary.
        let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
        for &t in &tris {
            let v = m.triangles[t];
            for k in 0..3 {
                let (a, b) = (v[k], v[(k + 1) % 3]);
                *edges.entry((a.min(b), a.max(b))).or_default() += 1;
            }
            // Counter-clockwise from the lit side: same normal as the patch.
            let n = m.triangle(t).normal();
            assert!(n.dot(patch.polygon.normal()) > 0.999, "patch {pi} tri {t}");
        }
        for (&(a, b), &count) in &edges {
            let (pa, pb) = (m.positions[a as usize], m.positions[b as usize]);
            let mid = 0.5 * (pa + pb);
            let boundary = on_polygon_boundary(mid, &patch.polygon, eps);
            let want = if boundary { 1 } else { 2 };
            assert_eq!(
                count, want,
                "patch {pi} edge {pa:?}–{pb:?} boundary {boundary}"
            );
        }
    }
    // No vertex strictly inside any edge, over every group of coplanar patches
    // (the ceiling's four quads and the light are one group).
    let mut groups: HashMap<[i64; 4], Vec<usize>> = HashMap::new();
    for (pi, p) in scene.patches.iter().enumerate() {
        let n = p.polygon.normal();
        let d = n.dot(p.polygon.vertex(0));
        let q = |x: Real| (x * 1e3).round() as i64;
        groups
            .entry([q(n.x), q(n.y), q(n.z), q(d)])
            .or_default()
            .push(pi);
    }
    let mut checked_ceiling = false;
    for patches in groups.values() {
        let tris: Vec<usize> = (0..m.triangles.len())
            .filter(|&t| patches.contains(&(m.triangle_patch[t] as usize)))
            .collect();
        let mut verts: Vec<Vec3> = tris
            .iter()
            .flat_map(|&t| m.triangles[t].map(|v| m.positions[v as usize]))
            .collect();
        verts.sort_by_key(|p| key(*p));
        verts.dedup();
        for &t in &tris {
            let v = m.triangles[t].map(|i| m.positions[i as usize]);
            for k in 0..3 {
                let (a, b) = (v[k], v[(k + 1) % 3]);
                let (lo, hi) = (a.min(b) - Vec3::splat(eps), a.max(b) + Vec3::splat(eps));
                for &p in &verts {
                    if p.cmpge(lo).all() && p.cmple(hi).all() {
                        assert!(
                            !strictly_inside(p, a, b, eps),
                            "T-vertex {p:?} inside edge {a:?}–{b:?} (patches {patches:?})"
                        );
                    }
                }
            }
        }
        checked_ceiling |= patches.len() == 5;
    }
    assert!(checked_ceiling, "the ceiling group was not found");
}

#[test]
fn flat_reconstruction_preserves_each_leaf_and_surface_mean() {
    // A field that varies strongly across the box.
    let f = |p: Vec3| {
        Rgb::new(
            1.0 + p.x / 100.0,
            2.0 + (p.y / 80.0).sin(),
            0.5 + p.z * p.z / 1e5,
        )
    };
    let (scene, sol) = cornell_adaptive(f);
    let opts = MeshOptions {
        reconstruction: Reconstruction::Flat,
        ..Default::default()
    };
    let m = mesh::build(&scene, &sol, &opts).unwrap();
    let want = sol.surface_radiance(&scene);
    let (areas, got) = m.surface_mean_radiance(scene.surfaces.len());
    for (s, w) in want.iter().enumerate() {
        // Flat shading integrates each leaf's constant exactly: rounding only.
        assert!((areas[s] - w.area).abs() < 1e-9 * w.area, "{}", w.name);
        for c in 0..3 {
            assert!(
                (got[s][c] - w.radiance[c]).abs() < 1e-9 * w.radiance[c].abs(),
                "{}: {:?} vs {:?}",
                w.name,
                got[s],
                w.radiance
            );
        }
    }
}

#[test]
fn smooth_reconstruction_leaves_flat_fields_exact() {
    // Every vertex's range is the one value, so the clamp gives it exactly.
    let (scene, sol) = cornell_adaptive(|_| Rgb::new(1.0, 2.0, 3.0));
    let m = mesh::build(&scene, &sol, &MeshOptions::default()).unwrap();
    let light = scene.surface_index("light").unwrap();
    let want = Rgb::new(1.0, 2.0, 3.0) / PI;
    for (t, tri) in m.triangles.iter().enumerate() {
        if m.triangle_surface[t] != light {
            for &v in tri {
                assert_eq!(m.radiance[v as usize], want, "vertex {v}");
            }
        }
    }
}

/// The leaf (index into `sol.elements`) that holds each triangle of `m`: the
/// one on the triangle's patch whose polygon contains its centroid.
fn leaf_of_triangles(sol: &Solution, m: &Mesh) -> Vec<usize> {
    let mut by_patch: HashMap<u32, Vec<usize>> = HashMap::new();
    for (i, e) in sol.elements.iter().enumerate() {
        by_patch.entry(e.patch).or_default().push(i);
    }
    (0..m.triangles.len())
        .map(|t| {
            let tri = m.triangle(t);
            let (c, n) = (tri.centroid(), tri.normal());
            let inside = |poly: &Polygon| {
                let tol = 1e-9 * poly.max_edge_length();
                poly.edges()
                    .all(|(a, b)| (b - a).cross(c - a).dot(n) >= -tol * (b - a).length())
            };
            by_patch[&m.triangle_patch[t]]
                .iter()
                .copied()
                .find(|&l| inside(&sol.elements[l].polygon))
                .unwrap_or_else(|| panic!("triangle {t} lies in no leaf"))
        })
        .collect()
}

/// A hierarchical solve of the Cornell box (ε 10× the default, to stay fast),
/// its smooth mesh and the leaf of each triangle.
fn solved_cornell_mesh() -> (Scene, Solution, Mesh, Vec<usize>) {
    let scene = presets::cornell();
    let config = radiosity::hierarchy::HierarchyConfig {
        eps: 2e-4,
        ..Default::default()
    };
    let sol = radiosity::hierarchy::run(&scene, &config).unwrap().solution;
    let m = mesh::build(&scene, &sol, &MeshOptions::default()).unwrap();
    let leaf = leaf_of_triangles(&sol, &m);
    (scene, sol, m, leaf)
}

/// The range [lo, hi] of radiance L = B/π of the leaves around each vertex:
/// a shared vertex's are the leaves of the triangles at its position on
/// patches it is shared with (same material, normals within the crease
/// angle); a centre vertex's (at its leaf's centroid, flagged) the union of
/// its fan's other vertices' ranges.
fn vertex_ranges(
    scene: &Scene,
    sol: &Solution,
    m: &Mesh,
    leaf: &[usize],
) -> (Vec<Rgb>, Vec<Rgb>, Vec<bool>) {
    let min_cos = mesh::DEFAULT_CREASE_ANGLE.to_radians().cos();
    let nv = m.positions.len();
    let mut around: Vec<Vec<usize>> = vec![Vec::new(); nv];
    let mut at: HashMap<[u64; 3], Vec<usize>> = HashMap::new();
    for (t, tri) in m.triangles.iter().enumerate() {
        for &v in tri {
            around[v as usize].push(t);
            at.entry(key(m.positions[v as usize])).or_default().push(t);
        }
    }
    let material = |t: usize| scene.patches[m.triangle_patch[t] as usize].material;
    let lum = |l: usize| sol.elements[l].radiosity / PI;
    let mut lo = vec![Rgb::splat(Real::INFINITY); nv];
    let mut hi = vec![Rgb::splat(Real::NEG_INFINITY); nv];
    let mut centre = vec![false; nv];
    for v in 0..nv {
        let own = around[v][0];
        centre[v] = m.positions[v] == sol.elements[leaf[own]].polygon.centroid();
        if centre[v] {
            continue;
        }
        let n = m.triangle(own).normal();
        for &t in &at[&key(m.positions[v])] {
            let shared = material(t) == material(own) && m.triangle(t).normal().dot(n) > min_cos;
            if shared || around[v].contains(&t) {
                lo[v] = lo[v].min(lum(leaf[t]));
                hi[v] = hi[v].max(lum(leaf[t]));
            }
        }
    }
    for v in 0..nv {
        if centre[v] {
            for &t in &around[v] {
                for &w in &m.triangles[t] {
                    if !centre[w as usize] {
                        lo[v] = lo[v].min(lo[w as usize]);
                        hi[v] = hi[v].max(hi[w as usize]);
                    }
                }
            }
        }
    }
    (lo, hi, centre)
}

#[test]
fn smooth_mesh_keeps_each_leaf_mean_on_a_solved_cornell_box() {
    // Each leaf is a fan from a centre vertex whose value v_c = 3B − Σ A_k
    // (v_k + v_k+1)/A makes the fan's mean B; the linear interpolation's
    // integral over a triangle is its area times its vertex mean, so where
    // v_c lies strictly inside its range the leaf's mean is B to rounding
    // (1e-9 relative, absolute floor 1e-12 of the brightest leaf). Where the
    // clamp binds, per channel, the mean moves, but stays within the range
    // of the leaves around the leaf, as B does: it moves by less than that
    // range.
    let (scene, sol, m, leaf) = solved_cornell_mesh();
    let (lo, hi, centre) = vertex_ranges(&scene, &sol, &m, &leaf);
    let n = sol.elements.len();
    let (mut area, mut integral) = (vec![0.0; n], vec![Rgb::ZERO; n]);
    let mut centre_of = vec![usize::MAX; n];
    for (t, tri) in m.triangles.iter().enumerate() {
        let a = m.triangle(t).area();
        let mean = tri
            .iter()
            .fold(Rgb::ZERO, |s, &v| s + m.radiance[v as usize])
            / 3.0;
        area[leaf[t]] += a;
        integral[leaf[t]] += mean * a;
        for &v in tri {
            if centre[v as usize] {
                centre_of[leaf[t]] = v as usize;
            }
        }
    }
    let brightest = sol
        .elements
        .iter()
        .fold(0.0 as Real, |x, e| x.max(e.radiosity.max_channel()))
        / PI;
    let (mut exact, mut clamped) = (0usize, 0usize);
    for (l, e) in sol.elements.iter().enumerate() {
        let (want, got, c) = (e.radiosity / PI, integral[l] / area[l], centre_of[l]);
        assert!(c != usize::MAX, "leaf {l} has no centre vertex");
        assert!(
            (area[l] - e.polygon.area()).abs() < 1e-9 * e.polygon.area(),
            "leaf {l} area"
        );
        for k in 0..3 {
            let x = m.radiance[c][k];
            let err = (got[k] - want[k]).abs();
            if lo[c][k] < x && x < hi[c][k] {
                exact += 1;
                assert!(
                    err <= 1e-9 * want[k].abs() + 1e-12 * brightest,
                    "leaf {l} channel {k}: mean {} vs {}",
                    got[k],
                    want[k]
                );
            } else {
                clamped += 1;
                assert!(
                    err <= hi[c][k] - lo[c][k] + 1e-12 * brightest,
                    "leaf {l} channel {k}: mean {} vs {}, range [{}, {}]",
                    got[k],
                    want[k],
                    lo[c][k],
                    hi[c][k]
                );
            }
        }
    }
    eprintln!("leaf channels: {exact} exact, {clamped} clamped");
    assert!(exact > clamped, "{exact} exact, {clamped} clamped");
}

#[test]
fn smooth_mesh_never_overshoots_the_leaves_around_a_vertex() {
    // Clamped values compare exactly: dividing by π keeps the order.
    let (scene, sol, m, leaf) = solved_cornell_mesh();
    let (lo, hi, centre) = vertex_ranges(&scene, &sol, &m, &leaf);
    let mut checked = [0usize; 2];
    for (v, x) in m.radiance.iter().enumerate() {
        let (l, h) = (lo[v], hi[v]);
        assert!(
            (0..3).all(|c| l[c] <= x[c] && x[c] <= h[c]),
            "vertex {v} at {:?} (centre {}): {x:?} outside [{l:?}, {h:?}]",
            m.positions[v],
            centre[v]
        );
        checked[centre[v] as usize] += 1;
    }
    assert!(checked[0] > 1000 && checked[1] > 1000, "{checked:?}");
}

/// An icosphere of radius `r` about `c`, `levels` times subdivided (20·4^levels
/// triangles), facing out, one material and surface.
fn icosphere(c: Vec3, r: Real, levels: u32) -> Scene {
    let t = (1.0 + (5.0 as Real).sqrt()) / 2.0;
    let v: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let faces = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let mut tris: Vec<[Vec3; 3]> = faces.iter().map(|f| f.map(|i| v[i])).collect();
    for _ in 0..levels {
        tris = tris
            .iter()
            .flat_map(|&[a, b, c]| {
                let (ab, bc, ca) = (
                    ((a + b) * 0.5).normalize(),
                    ((b + c) * 0.5).normalize(),
                    ((c + a) * 0.5).normalize(),
                );
                [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
            })
            .collect();
    }
    let patches = tris
        .iter()
        .map(|&[a, b, d]| {
            let poly = Polygon::triangle(c + a * r, c + b * r, c + d * r);
            // Face out: the normal along the centroid's direction.
            let poly = if poly.normal().dot(poly.centroid() - c) < 0.0 {
                Polygon::triangle(c + a * r, c + d * r, c + b * r)
            } else {
                poly
            };
            Patch {
                polygon: poly,
                material: 0,
                surface: 0,
            }
        })
        .collect();
    Scene {
        name: "icosphere".into(),
        patches,
        materials: vec![Material::diffuse("grey", Rgb::splat(0.5))],
        surfaces: vec![Surface {
            name: "sphere".into(),
        }],
        camera: None,
    }
}

/// Positions where vertices of different patches meet, and how many of them
/// carry different radiance on different patches (jumps across facets).
fn jumps_across_patches(m: &Mesh) -> (usize, usize) {
    let mut at: HashMap<[u64; 3], Vec<(u32, Rgb)>> = HashMap::new();
    for (t, tri) in m.triangles.iter().enumerate() {
        for &v in tri {
            at.entry(key(m.positions[v as usize]))
                .or_default()
                .push((m.triangle_patch[t], m.radiance[v as usize]));
        }
    }
    let shared: Vec<_> = at
        .values()
        .filter(|vs| vs.iter().any(|&(p, _)| p != vs[0].0))
        .collect();
    let jumps = shared
        .iter()
        .filter(|vs| vs.iter().any(|&(_, l)| l != vs[0].1))
        .count();
    (shared.len(), jumps)
}

#[test]
fn tessellated_sphere_is_smooth_across_facets_and_a_cube_is_not() {
    // An icosphere of 320 facets (neighbours' normals about 12° apart, below
    // the 40° crease angle) lit from above: a smooth field of the facet
    // centroids, leaves twice split. Every position shared by facets carries
    // one value (no facet edge shows); without sharing (crease angle 0) they
    // jump. The furnace cube's faces meet at 90°, so they stay apart.
    let f = |p: Vec3| Rgb::new(1.0 + 0.5 * p.y, 1.0 + 0.25 * p.x, 1.0 + p.z * p.y);
    let sphere = icosphere(Vec3::ZERO, 1.0, 2);
    assert_eq!(sphere.patches.len(), 320);
    let sol = adaptive_solution(&sphere, 2, 2, Vec3::ZERO, f);
    let smooth = mesh::build(&sphere, &sol, &MeshOptions::default()).unwrap();
    let (shared, jumps) = jumps_across_patches(&smooth);
    assert!(shared > 1000, "{shared}");
    assert_eq!(jumps, 0, "{jumps} of {shared} shared positions jump");
    let apart = MeshOptions {
        crease_angle: 0.0,
        ..Default::default()
    };
    let (_, jumps) = jumps_across_patches(&mesh::build(&sphere, &sol, &apart).unwrap());
    assert!(
        jumps > shared / 2,
        "{jumps} of {shared} jump without sharing"
    );
    let cube = presets::furnace(Default::default());
    let sol = adaptive_solution(&cube, 2, 2, Vec3::ZERO, f);
    let (shared, jumps) =
        jumps_across_patches(&mesh::build(&cube, &sol, &Default::default()).unwrap());
    assert!(
        shared > 0 && jumps == shared,
        "cube: {jumps} of {shared} jump"
    );
}

#[test]
fn material_change_stays_discontinuous() {
    // Two coplanar squares sharing an edge under one linear field: of one
    // material they share the edge's values; of two they keep their own.
    let quad = |x0: Real| {
        Polygon::quad(
            Vec3::new(x0, 0.0, 0.0),
            Vec3::new(x0, 0.0, 1.0),
            Vec3::new(x0 + 1.0, 0.0, 1.0),
            Vec3::new(x0 + 1.0, 0.0, 0.0),
        )
    };
    let scene = |materials: [u32; 2]| Scene {
        name: "two_squares".into(),
        patches: vec![
            Patch {
                polygon: quad(0.0),
                material: materials[0],
                surface: 0,
            },
            Patch {
                polygon: quad(1.0),
                material: materials[1],
                surface: 0,
            },
        ],
        materials: vec![
            Material::diffuse("grey", Rgb::splat(0.5)),
            Material::diffuse("red", Rgb::new(0.6, 0.1, 0.1)),
        ],
        surfaces: vec![Surface {
            name: "floor".into(),
        }],
        camera: None,
    };
    let f = |p: Vec3| Rgb::splat(1.0 + p.x + 0.5 * p.z);
    for (materials, want_jumps) in [([0, 0], false), ([0, 1], true)] {
        let s = scene(materials);
        assert!(s.patches[0].polygon.normal().dot(Vec3::Y) > 0.999);
        let sol = adaptive_solution(&s, 3, 3, Vec3::ZERO, f);
        let (shared, jumps) =
            jumps_across_patches(&mesh::build(&s, &sol, &Default::default()).unwrap());
        assert!(shared > 5, "{shared}");
        if want_jumps {
            assert_eq!(jumps, shared, "materials {materials:?}");
        } else {
            assert_eq!(jumps, 0, "materials {materials:?}");
        }
    }
}

/// Vertices of the ceiling's four quads at one position with different
/// radiance, away from the outer walls and the light's border: seams.
fn ceiling_seams(crease_angle: Real) -> usize {
    let (scene, sol) = cornell_adaptive(|p| Rgb::new(1.0 + p.x / 100.0, 1.0 + p.z / 50.0, 1.0));
    let opts = MeshOptions {
        crease_angle,
        ..Default::default()
    };
    let m = mesh::build(&scene, &sol, &opts).unwrap();
    let ceiling = scene.surface_index("ceiling").unwrap();
    let mut at: HashMap<[u64; 3], Vec<Rgb>> = HashMap::new();
    for (t, tri) in m.triangles.iter().enumerate() {
        if m.triangle_surface[t] == ceiling {
            for &v in tri {
                at.entry(key(m.positions[v as usize]))
                    .or_default()
                    .push(m.radiance[v as usize]);
            }
        }
    }
    let near = |a: Real, b: Real| (a - b).abs() < 1e-6;
    at.iter()
        .filter(|(k, values)| {
            let (x, z) = (f64::from_bits(k[0]), f64::from_bits(k[2]));
            let outer = near(x, 0.0) || near(x, 556.0) || near(z, 0.0) || near(z, 559.2);
            let light = ((near(x, 213.0) || near(x, 343.0)) && (227.0..=332.0).contains(&z))
                || ((near(z, 227.0) || near(z, 332.0)) && (213.0..=343.0).contains(&x));
            !outer && !light && values.iter().any(|v| v != &values[0])
        })
        .count()
}

#[test]
fn coplanar_patches_of_one_surface_share_vertex_values() {
    // Shared (any crease angle above 0°), the ceiling's quads meet without a
    // seam; not shared, each quad averages its own leaves and the seams show.
    assert_eq!(ceiling_seams(mesh::DEFAULT_CREASE_ANGLE), 0);
    assert!(ceiling_seams(0.0) > 10, "{}", ceiling_seams(0.0));
}

#[test]
fn mesh_is_identical_on_any_thread_count() {
    let (scene, sol) = cornell_adaptive(|p| Rgb::new(p.x, p.y, p.z));
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| mesh::build(&scene, &sol, &MeshOptions::default()).unwrap())
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn mesh_of_bad_solutions_are_errors() {
    let scene = presets::furnace(Default::default());
    let mut sol = adaptive_solution(&scene, 0, 0, Vec3::ZERO, |_| Rgb::ONE);
    sol.elements.pop();
    let err = mesh::build(&scene, &sol, &MeshOptions::default()).unwrap_err();
    assert!(err.to_string().contains("patch 5"), "{err}");
    sol.elements[0].patch = 99;
    let err = mesh::build(&scene, &sol, &MeshOptions::default()).unwrap_err();
    assert!(err.to_string().contains("patch 99"), "{err}");
}

fn assert_round_trip(m: &Mesh, back: &Mesh) {
    assert_eq!(m.positions.len(), back.positions.len());
    for (a, b) in m.positions.iter().zip(&back.positions) {
        // The file holds f32: exact after rounding to f32.
        assert_eq!(
            a.to_array().map(|x| x as f32),
            b.to_array().map(|x| x as f32)
        );
    }
    for (a, b) in m.radiance.iter().zip(&back.radiance) {
        assert_eq!(a.0.map(|x| x as f32), b.0.map(|x| x as f32));
    }
    assert_eq!(m.triangles, back.triangles);
    assert_eq!(m.triangle_surface, back.triangle_surface);
    assert_eq!(m.triangle_patch, back.triangle_patch);
}

#[test]
fn ply_round_trips_binary_and_ascii() {
    let (scene, sol) = cornell_adaptive(|p| Rgb::new(p.x, p.y, p.z) * 0.01);
    let m = mesh::build(&scene, &sol, &MeshOptions::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for format in [ply::PlyFormat::BinaryLittleEndian, ply::PlyFormat::Ascii] {
        let opts = ply::PlyOptions {
            format,
            camera: scene.camera,
            surface_names: scene.surfaces.iter().map(|s| s.name.clone()).collect(),
            comments: vec!["test".to_string()],
        };
        let path = dir.path().join(format!("{format:?}.ply"));
        ply::write(&path, &m, &opts).unwrap();
        let back = ply::read(&path).unwrap();
        assert_round_trip(&m, &back.mesh);
        assert_eq!(back.camera, scene.camera);
        assert_eq!(back.surface_names, opts.surface_names);
        assert!(back.comments.contains(&"test".to_string()));
    }
}

#[test]
fn save_solution_ply_writes_the_scene_camera() {
    let scene = presets::cornell();
    let sol = adaptive_solution(&scene, 2, 2, Vec3::ZERO, |_| Rgb::ONE);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cornell.ply");
    let m = mesh::save_solution_ply(&scene, &sol, &path, &Default::default()).unwrap();
    let back = ply::read(&path).unwrap();
    assert_eq!(back.camera, scene.camera);
    assert_eq!(back.mesh.triangles.len(), m.triangles.len());
    assert_eq!(back.surface_names[2], "light");
}

#[test]
fn unreadable_ply_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.ply");
    let err = ply::read(&missing).unwrap_err().to_string();
    assert!(err.contains("missing.ply"), "{err}");

    let garbage = dir.path().join("garbage.ply");
    std::fs::write(&garbage, b"hello world\n").unwrap();
    let err = ply::read(&garbage).unwrap_err().to_string();
    assert!(
        err.contains("garbage.ply") && err.contains("not a PLY file"),
        "{err}"
    );

    // A binary file cut short.
    let scene = presets::furnace(Default::default());
    let sol = adaptive_solution(&scene, 1, 1, Vec3::ZERO, |_| Rgb::ONE);
    let m = mesh::build(&scene, &sol, &MeshOptions::default()).unwrap();
    let bytes = ply::to_bytes(&m, &Default::default());
    let cut = dir.path().join("cut.ply");
    std::fs::write(&cut, &bytes[..bytes.len() - 10]).unwrap();
    let err = ply::read(&cut).unwrap_err().to_string();
    assert!(
        err.contains("cut.ply") && err.contains("truncated"),
        "{err}"
    );

    // A mesh without colours is not a solved mesh.
    let plain = dir.path().join("plain.ply");
    std::fs::write(
        &plain,
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
    )
    .unwrap();
    let err = ply::read(&plain).unwrap_err().to_string();
    assert!(
        err.contains("plain.ply") && err.contains("no colours"),
        "{err}"
    );

    // A face naming a vertex that does not exist, with its line.
    let bad = dir.path().join("bad.ply");
    std::fs::write(
        &bad,
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nproperty float red\nproperty float green\nproperty float blue\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0 1 1 1\n3 0 1 2\n",
    )
    .unwrap();
    let err = ply::read(&bad).unwrap_err().to_string();
    assert!(
        err.contains("bad.ply:14") && err.contains("vertex 1"),
        "{err}"
    );
}

#[test]
fn obj_export_has_coloured_vertices_and_groups() {
    let scene = presets::furnace(Default::default());
    let sol = adaptive_solution(&scene, 1, 1, Vec3::ZERO, |_| Rgb::splat(2.0 * PI));
    let m = mesh::build(&scene, &sol, &MeshOptions::default()).unwrap();
    let names: Vec<String> = scene.surfaces.iter().map(|s| s.name.clone()).collect();
    let text = mesh::obj::to_string(&m, &names);
    let v = text.lines().filter(|l| l.starts_with("v ")).count();
    let f = text.lines().filter(|l| l.starts_with("f ")).count();
    assert_eq!((v, f), (m.positions.len(), m.triangles.len()));
    assert!(text.contains("g z_max"));
    let first = text.lines().find(|l| l.starts_with("v ")).unwrap();
    let vals: Vec<Real> = first[2..].split(' ').map(|x| x.parse().unwrap()).collect();
    assert_eq!(vals.len(), 6);
    assert!((vals[3] - 2.0).abs() < 1e-12, "{first}");
}
