//! Geometry: polygon operations on known shapes, the 1 → 4 split, sampling, and
//! the BVH's queries against brute force over all polygons.

use radiosity::geometry::intersect::ray_polygon;
use radiosity::geometry::{
    Bvh, BvhOptions, NO_PRIMITIVE, Polygon, Rng, SEGMENT_T_RANGE, Segment, stratified_points,
    warp_to_polygon,
};
use radiosity::math::{Real, Vec3};
use radiosity::scene::presets;

// ---------------------------------------------------------------- polygons

fn random_unit(rng: &mut Rng) -> Vec3 {
    // Uniform on the sphere (Archimedes): z uniform in [-1, 1], azimuth uniform.
    let z = 2.0 * rng.next_real() - 1.0;
    let phi = std::f64::consts::TAU * rng.next_real();
    let r = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// A random convex polygon: 3 or 4 points at increasing angles on an ellipse in
/// a random plane (counter-clockwise about the plane's normal), at a random place.
fn random_convex(rng: &mut Rng, quad: bool) -> Polygon {
    let n = random_unit(rng);
    let a = n.any_orthonormal_vector();
    let b = n.cross(a);
    let (ra, rb) = (0.2 + rng.next_real(), 0.2 + rng.next_real());
    let c = Vec3::new(rng.next_real(), rng.next_real(), rng.next_real()) * 10.0;
    let k = if quad { 4 } else { 3 };
    // Angles in k disjoint sectors, so consecutive points turn the same way.
    let pts: Vec<Vec3> = (0..k)
        .map(|i| {
            let phi = std::f64::consts::TAU * (i as Real + 0.1 + 0.8 * rng.next_real()) / k as Real;
            c + a * (ra * phi.cos()) + b * (rb * phi.sin())
        })
        .collect();
    Polygon::from_vertices(&pts).unwrap()
}

#[test]
fn triangle_known_values() {
    // The right triangle with legs 3 (x) and 4 (y): area 6, normal +z,
    // centroid (1, 4/3, 0), box [0,3]×[0,4]×[0,0], longest edge 5.
    let t = Polygon::triangle(
        Vec3::ZERO,
        Vec3::new(3.0, 0.0, 0.0),
        Vec3::new(0.0, 4.0, 0.0),
    );
    assert_eq!(t.area(), 6.0);
    assert_eq!(t.normal(), Vec3::Z);
    assert!((t.centroid() - Vec3::new(1.0, 4.0 / 3.0, 0.0)).length() < 1e-15);
    let b = t.bbox();
    assert_eq!((b.min, b.max), (Vec3::ZERO, Vec3::new(3.0, 4.0, 0.0)));
    assert_eq!(t.max_edge_length(), 5.0);
    assert!(t.is_convex() && t.is_triangle() && t.len() == 3);
    assert_eq!(t.planarity_error(), 0.0);
    // point_at's corners: (0,·) → v0, (1,0) → v1, (1,1) → v2.
    assert_eq!(t.point_at(0.0, 0.7), t.vertex(0));
    assert_eq!(t.point_at(1.0, 0.0), t.vertex(1));
    assert_eq!(t.point_at(1.0, 1.0), t.vertex(2));
}

#[test]
fn quad_known_values() {
    // A 2 × 3 rectangle in the plane x = 1, facing +x: area 6, centroid (1, 1, 1.5).
    let q = Polygon::quad(
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(1.0, 2.0, 0.0),
        Vec3::new(1.0, 2.0, 3.0),
        Vec3::new(1.0, 0.0, 3.0),
    );
    assert_eq!(q.area(), 6.0);
    assert_eq!(q.normal(), Vec3::X);
    assert!((q.centroid() - Vec3::new(1.0, 1.0, 1.5)).length() < 1e-15);
    assert_eq!(q.max_edge_length(), 3.0);
    assert!(q.is_convex());
    assert_eq!(q.point_at(0.5, 0.5), Vec3::new(1.0, 1.0, 1.5));
    for (uv, i) in [
        ((0.0, 0.0), 0),
        ((1.0, 0.0), 1),
        ((1.0, 1.0), 2),
        ((0.0, 1.0), 3),
    ] {
        assert_eq!(q.point_at(uv.0, uv.1), q.vertex(i), "corner {i}");
    }
    // A rectangle's bilinear map is affine: J = area everywhere.
    assert!((q.jacobian_at(0.3, 0.8) - 6.0).abs() < 1e-14);
    // A dart (reflex vertex) is not convex; a bent quad is not planar.
    let dart = Polygon::quad(
        Vec3::ZERO,
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.5, 0.5, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
    );
    assert!(!dart.is_convex());
    let bent = Polygon::quad(Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.5), Vec3::Y);
    assert!(bent.planarity_error() > 0.1);
    assert_eq!(q.flipped().normal(), -Vec3::X);
    assert!(q.contains_in_plane(Vec3::new(1.0, 1.0, 1.0), 0.0));
    assert!(!q.contains_in_plane(Vec3::new(1.0, 2.5, 1.0), 1e-9));
}

#[test]
fn split4_tiles_random_convex_polygons() {
    let mut rng = Rng::new(11);
    for i in 0..400 {
        let poly = random_convex(&mut rng, i % 2 == 0);
        let area = poly.area();
        let children = poly.split4();
        let sum: Real = children.iter().map(|c| c.area()).sum();
        // Areas are sums of a few products of O(10) coordinates: 1e-12 relative
        // is a few hundred ulps.
        assert!(
            (sum - area).abs() <= 1e-12 * area,
            "{poly:?}: children {sum} vs {area}"
        );
        // The same for the centroid: the area-weighted mean of the children's centroids.
        let c: Vec3 = children
            .iter()
            .map(|c| c.centroid() * c.area())
            .sum::<Vec3>()
            / sum;
        assert!(
            (c - poly.centroid()).length() < 1e-10,
            "{poly:?}: centroid {c}"
        );
        for (k, ch) in children.iter().enumerate() {
            assert!(
                (ch.normal() - poly.normal()).length() < 1e-12,
                "{poly:?} child {k} normal {}",
                ch.normal()
            );
            assert!(
                poly.contains_in_plane(ch.centroid(), 1e-12),
                "{poly:?} child {k}"
            );
            assert!(ch.is_convex(), "{poly:?} child {k} not convex");
            assert_eq!(ch.len(), poly.len());
        }
        // Children touch the parent's vertices in order (documented layout).
        for (k, ch) in children.iter().enumerate().take(poly.len()) {
            assert!(ch.vertices().contains(&poly.vertex(k)), "child {k}");
        }
    }
}

#[test]
fn jacobian_matches_finite_differences_of_point_at() {
    // J = |∂p/∂u × ∂p/∂v|; central differences with h = 1e-6 have error O(h²)
    // times the map's second derivatives (O(1) here) plus rounding 1e-16/h.
    let mut rng = Rng::new(5);
    let h = 1e-6;
    for i in 0..200 {
        let poly = random_convex(&mut rng, i % 2 == 1);
        let (u, v) = (0.05 + 0.9 * rng.next_real(), 0.05 + 0.9 * rng.next_real());
        let du = (poly.point_at(u + h, v) - poly.point_at(u - h, v)) / (2.0 * h);
        let dv = (poly.point_at(u, v + h) - poly.point_at(u, v - h)) / (2.0 * h);
        let fd = du.cross(dv).length();
        let j = poly.jacobian_at(u, v);
        assert!(
            (fd - j).abs() < 1e-7 * (1.0 + j),
            "{poly:?} at ({u}, {v}): {fd} vs {j}"
        );
        assert!(poly.contains_in_plane(poly.point_at(u, v), 1e-12));
    }
}

#[test]
fn triangle_warp_is_uniform_in_area() {
    // The mean of N uniform points is the centroid, with σ ≈ size/√(12N) per
    // axis; 2¹⁴ stratified points do much better, allow 5σ of the iid bound.
    let t = Polygon::triangle(
        Vec3::ZERO,
        Vec3::new(4.0, 0.0, 0.0),
        Vec3::new(1.0, 3.0, 0.0),
    );
    let mut rng = Rng::new(3);
    let pts: Vec<_> = stratified_points(&t, 128, true, &mut rng).collect();
    let mean = pts.iter().map(|p| p.point).sum::<Vec3>() / pts.len() as Real;
    let sigma = 4.0 / (12.0 * pts.len() as Real).sqrt();
    assert!(
        (mean - t.centroid()).length() < 5.0 * sigma,
        "{mean} vs {}",
        t.centroid()
    );
    assert!(
        pts.iter()
            .all(|p| p.weight == 1.0 && t.contains_in_plane(p.point, 1e-12))
    );
    // Different seeds give different jitter; the same seed the same points.
    let again: Vec<_> = stratified_points(&t, 128, true, &mut Rng::new(3)).collect();
    assert_eq!(pts, again);
    let other: Vec<_> = stratified_points(&t, 128, true, &mut Rng::new(4)).collect();
    assert_ne!(pts, other);
}

// ---------------------------------------------------------------- BVH

/// A point on polygon `i` drawn uniformly in (u, v).
fn surface_point(polys: &[Polygon], rng: &mut Rng) -> (Vec3, u32) {
    let i = rng.below(polys.len() as u32);
    let w = warp_to_polygon(&polys[i as usize], rng.next_real(), rng.next_real());
    (w.point, i)
}

fn random_segments(polys: &[Polygon], n: usize, seed: u64) -> Vec<Segment> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            let (p, i) = surface_point(polys, &mut rng);
            let (q, j) = surface_point(polys, &mut rng);
            Segment {
                p,
                q,
                ignore: [i, j],
            }
        })
        .collect()
}

/// The reference: any polygon but the two ignored crossing the open segment.
fn brute_occluded(polys: &[Polygon], s: &Segment) -> bool {
    let (t0, t1) = SEGMENT_T_RANGE;
    assert_eq!(
        (t0, t1),
        (1e-9, 1.0 - 1e-9),
        "the documented segment margin"
    );
    polys.iter().enumerate().any(|(i, poly)| {
        let i = i as u32;
        i != s.ignore[0] && i != s.ignore[1] && ray_polygon(s.p, s.q - s.p, poly, t0, t1).is_some()
    })
}

/// The reference: the nearest hit, lowest index among equal t.
fn brute_closest(
    polys: &[Polygon],
    o: Vec3,
    d: Vec3,
    t_min: Real,
    t_max: Real,
    ignore: u32,
) -> Option<(Real, u32)> {
    let mut best: Option<(Real, u32)> = None;
    for (i, poly) in polys.iter().enumerate() {
        if i as u32 == ignore {
            continue;
        }
        let far = best.map_or(t_max, |b| b.0);
        if let Some((h, _)) = ray_polygon(o, d, poly, t_min, far) {
            best = Some((h.t, i as u32));
        }
    }
    best
}

fn check_occluded(name: &str, polys: &[Polygon], bvh: &Bvh, segments: &[Segment]) -> usize {
    let mut blocked = 0;
    for (k, s) in segments.iter().enumerate() {
        let want = brute_occluded(polys, s);
        let got = bvh.occluded(s.p, s.q, s.ignore);
        assert_eq!(got, want, "{name}: segment {k} {s:?}");
        blocked += usize::from(want);
    }
    // The batch forms answer the same.
    let mut seq = Vec::new();
    bvh.occluded_batch(segments, &mut seq);
    let par = bvh.par_occluded_batch(segments);
    assert_eq!(seq, par, "{name}: batch forms differ");
    assert_eq!(seq.iter().filter(|&&b| b).count(), blocked, "{name}: batch");
    blocked
}

/// Rays: from surface points into random directions (ignoring their patch), from
/// far away (10⁴ scene sizes) at surface points, and with t_min < 0.
fn check_closest(name: &str, polys: &[Polygon], bvh: &Bvh, n: usize, seed: u64) -> usize {
    let mut rng = Rng::new(seed);
    let size = bvh_scene_size(polys);
    let mut hits = 0;
    for k in 0..n {
        let (p, i) = surface_point(polys, &mut rng);
        let (o, d, t_min, t_max, ignore) = match k % 4 {
            0 | 1 => (p, random_unit(&mut rng), 0.0, Real::INFINITY, i),
            2 => {
                let o = p + random_unit(&mut rng) * (1e4 * size);
                (o, p - o, 0.0, 2.0, NO_PRIMITIVE)
            }
            _ => (p, random_unit(&mut rng) * size, -1.0, 0.5, i),
        };
        let want = brute_closest(polys, o, d, t_min, t_max, ignore);
        let got = bvh.closest_hit(o, d, t_min, t_max, ignore);
        // The any-hit form of the same ray agrees too.
        let any = bvh.occluded_ray(o, d, t_min, t_max, [ignore, NO_PRIMITIVE]);
        assert_eq!(any, want.is_some(), "{name}: ray {k} from {o} along {d}");
        match (want, got) {
            (None, None) => {}
            (Some((t, prim)), Some(h)) => {
                // Same primitive; the same arithmetic gives the same t, and the
                // brief allows 1e-9 relative.
                assert_eq!(
                    h.primitive, prim,
                    "{name}: ray {k} {o} {d} ({t} vs {})",
                    h.t
                );
                assert!(
                    (h.t - t).abs() <= 1e-9 * t.abs(),
                    "{name}: ray {k}: t {} vs {t}",
                    h.t
                );
                let check = ray_polygon(o, d, &polys[prim as usize], t_min, t_max).unwrap();
                assert_eq!(
                    (check.0.u, check.0.v, check.1),
                    (h.u, h.v, h.sub),
                    "{name}: ray {k}"
                );
                hits += 1;
            }
            _ => panic!("{name}: ray {k} from {o} along {d}: brute {want:?}, bvh {got:?}"),
        }
    }
    hits
}

fn bvh_scene_size(polys: &[Polygon]) -> Real {
    polys
        .iter()
        .fold(radiosity::geometry::Aabb::EMPTY, |b, p| b.union(p.bbox()))
        .diagonal()
}

/// A seeded soup of `n` random triangles and planar quads (parallelograms) in a
/// unit cube, sizes 0.002 to 0.02, in every orientation.
fn soup(n: usize, seed: u64) -> Vec<Polygon> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|i| {
            let c = Vec3::new(rng.next_real(), rng.next_real(), rng.next_real());
            let s = 0.002 + 0.018 * rng.next_real();
            let a = random_unit(&mut rng) * s;
            let b = random_unit(&mut rng) * s;
            if i % 2 == 0 {
                Polygon::triangle(c, c + a, c + b)
            } else {
                Polygon::quad(c, c + a, c + a + b, c + b)
            }
        })
        .collect()
}

#[test]
fn bvh_matches_brute_force_on_cornell() {
    let polys = presets::cornell().polygons();
    let bvh = Bvh::build(&polys);
    bvh.assert_well_formed();
    assert_eq!(bvh.len(), polys.len());
    let segments = random_segments(&polys, 10_000, 1);
    let blocked = check_occluded("cornell", &polys, &bvh, &segments);
    // The blocks hide a good part of the box from itself: the test must see both answers.
    assert!(
        blocked > 500 && blocked < 9_500,
        "cornell: {blocked} of 10⁴ blocked"
    );
    let hits = check_closest("cornell", &polys, &bvh, 10_000, 2);
    assert!(hits > 7_000, "cornell: only {hits} rays hit the open box");
}

#[test]
fn bvh_matches_brute_force_on_office() {
    let polys = presets::office(presets::OfficeParams {
        polygons: 10_000,
        ..Default::default()
    })
    .polygons();
    // The preset promises the count within 10 %.
    assert!((9_000..=11_000).contains(&polys.len()), "{}", polys.len());
    let bvh = Bvh::build(&polys);
    bvh.assert_well_formed();
    let segments = random_segments(&polys, 10_000, 5);
    let blocked = check_occluded("office", &polys, &bvh, &segments);
    // Desks and chairs hide much of the room from itself, but not all of it.
    assert!(
        blocked > 500 && blocked < 9_500,
        "office: {blocked} of 10⁴ blocked"
    );
    let hits = check_closest("office", &polys, &bvh, 10_000, 6);
    assert!(hits > 7_000, "office: only {hits} rays hit a closed room");
}

#[test]
fn bvh_matches_brute_force_on_soup() {
    let polys = soup(10_000, 9);
    let bvh = Bvh::build(&polys);
    bvh.assert_well_formed();
    let segments = random_segments(&polys, 10_000, 3);
    let blocked = check_occluded("soup", &polys, &bvh, &segments);
    assert!(
        blocked > 500 && blocked < 9_500,
        "soup: {blocked} of 10⁴ blocked"
    );
    let hits = check_closest("soup", &polys, &bvh, 4_000, 4);
    assert!(hits > 500, "soup: only {hits} hits");
}

/// `Bvh::any_in_box` offers every polygon whose box overlaps the query
/// (brute force over all of them), and stops at the first one accepted.
#[test]
fn bvh_box_query_offers_every_overlapping_polygon() {
    let polys = soup(5_000, 11);
    let bvh = Bvh::build(&polys);
    let mut rng = Rng::new(12);
    let mut nonempty = 0;
    for _ in 0..500 {
        let c = Vec3::new(rng.next_real(), rng.next_real(), rng.next_real());
        let h = Vec3::new(rng.next_real(), rng.next_real(), rng.next_real()) * 0.03;
        let query = radiosity::geometry::Aabb {
            min: c - h,
            max: c + h,
        };
        let tol = 1e-9;
        let mut offered = vec![false; polys.len()];
        let found = bvh.any_in_box(&query, tol, |id| {
            offered[id as usize] = true;
            false
        });
        assert!(!found, "nothing was accepted");
        let mut any = false;
        for (i, p) in polys.iter().enumerate() {
            if p.bbox().overlaps(&query, tol) {
                any = true;
                assert!(
                    offered[i],
                    "polygon {i} overlaps the query but was not offered"
                );
            }
        }
        nonempty += any as usize;
        // Accepting the first offered stops there, and says so.
        let mut calls = 0;
        let first = bvh.any_in_box(&query, tol, |_| {
            calls += 1;
            true
        });
        assert_eq!(first, offered.iter().any(|&o| o));
        assert!(calls <= 1);
    }
    // The test must see both empty and occupied boxes.
    assert!(
        nonempty > 50 && nonempty < 500,
        "{nonempty} of 500 boxes hold a polygon"
    );
}

/// A tilted plane tiled by a 16 × 16 grid of quads and triangles: every segment
/// between two tiles lies in the plane up to rounding, the case where
/// Möller–Trumbore's determinant is noise and only exact agreement with the
/// brute force (not a fixed answer) can be asked for.
#[test]
fn bvh_agrees_on_coplanar_segments() {
    let mut rng = Rng::new(21);
    let n = random_unit(&mut rng);
    let (a, b) = (
        n.any_orthonormal_vector(),
        n.cross(n.any_orthonormal_vector()),
    );
    let origin = Vec3::new(0.3, -1.7, 2.9);
    let at = |i: usize, j: usize| origin + a * (0.37 * i as Real) + b * (0.41 * j as Real);
    let mut polys = Vec::new();
    for i in 0..16 {
        for j in 0..16 {
            let (p00, p10, p11, p01) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            if (i + j) % 3 == 0 {
                polys.push(Polygon::triangle(p00, p10, p11));
                polys.push(Polygon::triangle(p00, p11, p01));
            } else {
                polys.push(Polygon::quad(p00, p10, p11, p01));
            }
        }
    }
    let bvh = Bvh::build(&polys);
    bvh.assert_well_formed();
    let mut segments = random_segments(&polys, 4_000, 22);
    // And segments just off the plane (a few ulps to 1e-9 of the tile size).
    for (k, s) in segments.iter_mut().enumerate().skip(2_000) {
        let lift = [1e-15, 1e-13, 1e-11, 1e-9][k % 4] * if k % 8 < 4 { 1.0 } else { -1.0 };
        s.q += n * lift;
    }
    check_occluded("coplanar", &polys, &bvh, &segments);
    check_closest("coplanar", &polys, &bvh, 2_000, 23);
}

#[test]
fn bvh_options_and_degenerate_rays() {
    let polys = presets::cornell().polygons();
    // Every bin count and leaf size gives the same answers.
    let segments = random_segments(&polys, 2_000, 7);
    for opts in [
        BvhOptions {
            bins: 2,
            max_leaf: 1,
            traversal_cost: 0.1,
        },
        BvhOptions {
            bins: 64,
            max_leaf: 16,
            traversal_cost: 4.0,
        },
    ] {
        let bvh = Bvh::build_with(&polys, &opts);
        bvh.assert_well_formed();
        check_occluded("cornell options", &polys, &bvh, &segments);
    }
    let bvh = Bvh::build(&polys);
    let stats = bvh.stats();
    assert_eq!(stats.primitives, polys.len());
    // A 4-wide tree over n primitives in leaves of ≤ 4 has ≥ n/4 leaves and ≥ (leaves − 1)/3 nodes.
    assert!(
        stats.max_leaf_size <= 4 && 4 * stats.leaves >= polys.len(),
        "{stats:?}"
    );
    assert!(3 * stats.nodes + 1 >= stats.leaves, "{stats:?}");
    assert_eq!(stats.nodes, bvh.node_count());
    // Zero, NaN and infinite directions: the brute-force answer (no hit).
    let p = Vec3::new(278.0, 273.0, 279.0);
    for d in [
        Vec3::ZERO,
        Vec3::splat(Real::NAN),
        Vec3::new(Real::INFINITY, 0.0, 0.0),
    ] {
        assert_eq!(bvh.closest_hit(p, d, 0.0, 1e9, NO_PRIMITIVE), None, "{d}");
        assert!(!bvh.occluded(p, p + d, [NO_PRIMITIVE; 2]), "{d}");
    }
    // Axis-parallel rays from the centre meet the walls at their known distance.
    let h = bvh
        .closest_hit(p, Vec3::NEG_Y, 0.0, Real::INFINITY, NO_PRIMITIVE)
        .unwrap();
    assert_eq!((h.t, h.primitive), (273.0, 0), "down to the floor");
    // An empty hierarchy answers no hit.
    let empty = Bvh::build(&[]);
    assert!(empty.is_empty() && !empty.occluded(p, Vec3::ZERO, [0, 0]));
    assert_eq!(empty.closest_hit(p, Vec3::X, 0.0, 1.0, 0), None);
}

#[test]
fn bvh_build_is_deterministic() {
    // The parallel build must not depend on the thread count: compare the
    // answers and shape of a build on 1 thread with one on 4.
    let polys = soup(20_000, 12);
    let build = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| Bvh::build(&polys))
    };
    let (a, b) = (build(1), build(4));
    assert_eq!(a.stats(), b.stats());
    let segments = random_segments(&polys, 2_000, 13);
    assert_eq!(
        a.par_occluded_batch(&segments),
        b.par_occluded_batch(&segments)
    );
    assert_eq!(
        format!("{a:?}"),
        format!("{b:?}"),
        "the same nodes and order"
    );
}

#[test]
fn split4_centres_are_the_childrens_centroids() {
    use radiosity::geometry::Polygon;
    use radiosity::math::Vec3;
    // Exact for triangles and parallelograms (the vertex mean is the centroid).
    let tri = Polygon::triangle(
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(3.0, 0.5, 0.0),
        Vec3::new(1.0, 2.0, 1.0),
    );
    let par = Polygon::quad(
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(3.0, 1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
    );
    for p in [tri, par] {
        for (c, child) in p.split4_centres().iter().zip(p.split4()) {
            assert!(
                (*c - child.centroid()).length() < 1e-12,
                "{c:?} vs {:?}",
                child.centroid()
            );
        }
    }
}

#[test]
fn polygon_distances_on_known_configurations() {
    let square = |z: Real, shift: Vec3| {
        Polygon::quad(
            Vec3::new(0.0, 0.0, z) + shift,
            Vec3::new(1.0, 0.0, z) + shift,
            Vec3::new(1.0, 1.0, z) + shift,
            Vec3::new(0.0, 1.0, z) + shift,
        )
    };
    let floor = square(0.0, Vec3::ZERO);
    // Parallel, directly above: the plane distance, both ways.
    let above = square(0.7, Vec3::ZERO);
    assert!((floor.distance_to(&above) - 0.7).abs() < 1e-12);
    assert!((above.distance_to(&floor) - 0.7).abs() < 1e-12);
    // Sharing an edge (a wall on the floor's edge) and standing inside it (a
    // box face whose bottom edge lies on the floor's interior): 0.
    let wall = Polygon::quad(
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(0.0, 1.0, 1.0),
        Vec3::new(0.0, 0.0, 1.0),
    );
    let standing = Polygon::quad(
        Vec3::new(0.5, 0.2, 0.0),
        Vec3::new(0.5, 0.8, 0.0),
        Vec3::new(0.5, 0.8, 0.3),
        Vec3::new(0.5, 0.2, 0.3),
    );
    assert_eq!(floor.distance_to(&wall), 0.0);
    assert!(floor.distance_to(&standing) < 1e-15);
    // Beside, in the same plane, with a gap of 0.25 along x: edge to edge.
    let beside = square(0.0, Vec3::new(1.25, 0.4, 0.0));
    assert!((floor.distance_to(&beside) - 0.25).abs() < 1e-12);
    // Two edges crossing at right angles 0.5 apart, neither polygon's vertex
    // nearest to the other: only the edge-edge term finds 0.5.
    let a = Polygon::triangle(
        Vec3::new(-1.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, -1.0, -1.0),
    );
    let b = Polygon::triangle(
        Vec3::new(0.0, -1.0, 0.5),
        Vec3::new(0.0, 1.0, 0.5),
        Vec3::new(1.0, 0.0, 1.5),
    );
    assert!(
        (a.distance_to(&b) - 0.5).abs() < 1e-12,
        "{}",
        a.distance_to(&b)
    );
    // A point's distance: in the plane over the interior, else to an edge.
    assert!((floor.distance_to_point(Vec3::new(0.5, 0.5, -2.0)) - 2.0).abs() < 1e-12);
    assert!((floor.distance_to_point(Vec3::new(2.0, 0.5, 0.0)) - 1.0).abs() < 1e-12);
}
