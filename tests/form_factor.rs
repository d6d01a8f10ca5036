//! Form factors against Howell's closed forms, reciprocity, closure, occlusion
//! and the hemicube's convergence.

use crate::gpu_hemicube::row_kernels;
use radiosity::form_factor::{
    Cost, Hemicube, Kernel, VisibilityOptions, analytic, disk, estimate, quadrature, visibility,
};
use radiosity::geometry::{Bvh, NO_PRIMITIVE, Polygon, Rng};
use radiosity::math::{PI, Real, Vec3, relative_difference};
use radiosity::scene::presets::{self, FurnaceParams, PlatesParams};
use serde::Deserialize;
use std::path::Path;

#[derive(Deserialize)]
struct Catalog {
    cube_faces: CubeFaces,
    polygon_to_polygon: Vec<PairCase>,
    point_to_polygon: Vec<PointCase>,
}

#[derive(Deserialize)]
struct CubeFaces {
    opposite: Real,
    adjacent: Real,
}

#[derive(Deserialize)]
struct PairCase {
    name: String,
    poly_i: Vec<[Real; 3]>,
    poly_j: Vec<[Real; 3]>,
    #[serde(rename = "F_ij")]
    f_ij: Real,
    #[serde(rename = "F_ji")]
    f_ji: Real,
}

#[derive(Deserialize)]
struct PointCase {
    name: String,
    point: [Real; 3],
    normal: [Real; 3],
    polygon: Vec<[Real; 3]>,
    #[serde(rename = "F")]
    f: Real,
}

fn catalog() -> Catalog {
    // The catalogue the experiments read too (`experiments/data`), in the repository.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/data/view_factors.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn polygon(v: &[[Real; 3]]) -> Polygon {
    let v: Vec<Vec3> = v.iter().map(|p| Vec3::from_array(*p)).collect();
    Polygon::from_vertices(&v).expect("3 or 4 vertices")
}

fn quad(a: [Real; 3], b: [Real; 3], c: [Real; 3], d: [Real; 3]) -> Polygon {
    polygon(&[a, b, c, d])
}

/// The unit square at height z facing `up` (normal +z) or down (normal −z).
fn square(x0: Real, y0: Real, side: Real, z: Real, up: bool) -> Polygon {
    let q = quad(
        [x0, y0, z],
        [x0 + side, y0, z],
        [x0 + side, y0 + side, z],
        [x0, y0 + side, z],
    );
    if up { q } else { q.flipped() }
}

#[test]
fn exact_point_to_rectangle_matches_howell_b3() {
    // The contour integral is exact; 1e-12 is rounding over four edges.
    for case in catalog().point_to_polygon {
        let f = analytic::point_to_polygon(
            Vec3::from_array(case.point),
            Vec3::from_array(case.normal),
            &polygon(&case.polygon),
        );
        let err = relative_difference(f, case.f, 1e-300);
        assert!(
            err < 1e-12,
            "{}: {f} vs {} (rel {err:e})",
            case.name,
            case.f
        );
    }
}

#[test]
fn quadrature_matches_howell_c11_c14_both_ways() {
    // Order 24: the closest pair (unit squares 0.1 apart) varies on the scale of
    // 0.1 and reaches 1e-10 there; the shared-edge pairs reach 4e-9 (see
    // `quadrature_converges_for_shared_edge`).
    for case in catalog().polygon_to_polygon {
        let (pi, pj) = (polygon(&case.poly_i), polygon(&case.poly_j));
        for (from, to, expect, dir) in [(pi, pj, case.f_ij, "ij"), (pj, pi, case.f_ji, "ji")] {
            let f = quadrature::polygon_to_polygon(&from, &to, 24);
            let err = relative_difference(f, expect, 1e-300);
            assert!(
                err < 1e-6,
                "{} F_{dir}: {f} vs {expect} (rel {err:e})",
                case.name
            );
            let k = estimate(&from, &to, &Kernel::Quadrature { order: 24 });
            assert_eq!(k, f, "front door = kernel");
        }
    }
}

#[test]
fn quadrature_converges_for_shared_edge() {
    // Perpendicular rectangles sharing an edge (Howell C-14): the Gauss points
    // never touch the edge, so the inner kernel stays finite, and being graded
    // towards the edge's corners they converge about as order⁻¹⁰. Measured
    // (worst of both directions over the catalog's three cases): order 8: 2e-4,
    // 12: 4e-6, 16: 1.3e-7, 24: 4e-9, 32: 9e-11, 48: 5e-13.
    // So 1e-6 needs order 16, and 1e-9 order 32.
    let cases: Vec<PairCase> = catalog()
        .polygon_to_polygon
        .into_iter()
        .filter(|c| c.name.starts_with("perpendicular"))
        .collect();
    assert_eq!(cases.len(), 3);
    for case in &cases {
        let (pi, pj) = (polygon(&case.poly_i), polygon(&case.poly_j));
        for (from, to, expect) in [(pi, pj, case.f_ij), (pj, pi, case.f_ji)] {
            let err = |order| {
                relative_difference(
                    quadrature::polygon_to_polygon(&from, &to, order),
                    expect,
                    1e-300,
                )
            };
            let errs: Vec<Real> = [4, 8, 16, 32].iter().map(|&o| err(o)).collect();
            assert!(errs[2] < 1e-6, "{} order 16: {errs:?}", case.name);
            assert!(errs[3] < 1e-9, "{} order 32: {errs:?}", case.name);
            assert!(
                errs[0] > 100.0 * errs[2],
                "{} does not converge: {errs:?}",
                case.name
            );
        }
    }
}

/// A regular n-gon of radius r at height z, as a fan of n triangles around its
/// centre, facing +z (`up`) or −z.
fn disk_fan(r: Real, z: Real, n: usize, up: bool) -> Vec<Polygon> {
    let c = Vec3::new(0.0, 0.0, z);
    let p = |i: usize| {
        let a = 2.0 * PI * (i % n) as Real / n as Real;
        Vec3::new(r * a.cos(), r * a.sin(), z)
    };
    (0..n)
        .map(|i| {
            let t = Polygon::triangle(c, p(i), p(i + 1));
            if up { t } else { t.flipped() }
        })
        .collect()
}

/// F from a regular n-gon (radius r1, z = 0, facing up) to a coaxial one (r2, z = h,
/// facing down). Both have the same n-fold symmetry, so F equals the factor from
/// one fan triangle of the first to the whole second.
fn ngon_to_ngon(r1: Real, r2: Real, h: Real, n: usize, order: usize) -> Real {
    let lower = disk_fan(r1, 0.0, n, true);
    let upper = disk_fan(r2, h, n, false);
    let tri = lower[0];
    let rule = quadrature::rule(order);
    let (area, normal) = (tri.area(), tri.normal());
    let mut sum = 0.0;
    for (&v, &wv) in rule.nodes.iter().zip(&rule.weights) {
        for (&u, &wu) in rule.nodes.iter().zip(&rule.weights) {
            let x = tri.point_at(u, v);
            let f: Real = upper
                .iter()
                .map(|t| analytic::point_to_polygon(x, normal, t))
                .sum();
            sum += wu * wv * tri.jacobian_at(u, v) * f;
        }
    }
    sum / area
}

#[test]
fn coaxial_disks_as_polygons_match_howell_c41() {
    // Howell C-41: F = (X − √(X² − 4(R₂/R₁)²))/2, X = 1 + (1 + R₂²)/R₁², R = r/h.
    let closed = |r1: Real, r2: Real, h: Real| {
        let (a, b) = (r1 / h, r2 / h);
        let x = 1.0 + (1.0 + b * b) / (a * a);
        0.5 * (x - (x * x - 4.0 * (b / a).powi(2)).sqrt())
    };
    for (r1, r2, h) in [(1.0, 1.0, 1.0), (0.5, 1.5, 0.7), (2.0, 1.0, 3.0)] {
        let exact = closed(r1, r2, h);
        // An inscribed n-gon falls short of the disk by O(1/n²) (its area deficit
        // is 1 − sin(2π/n)·n/2π ≈ 1e-4 for n = 256); Richardson's step on n = 128
        // and 256 removes that term, leaving O(1/n⁴) ≈ 1e-9. Order 12 on the fan
        // triangle is converged to 1e-10 (the integrand is smooth there).
        let f128 = ngon_to_ngon(r1, r2, h, 128, 12);
        let f256 = ngon_to_ngon(r1, r2, h, 256, 12);
        let extrapolated = (4.0 * f256 - f128) / 3.0;
        let err = relative_difference(extrapolated, exact, 1e-300);
        assert!(
            err < 1e-6,
            "r1 {r1} r2 {r2} h {h}: {extrapolated} vs {exact} (rel {err:e}; n=256 gives {f256})"
        );
        // Without extrapolation the 256-gon is within its area deficit (2e-4).
        assert!(
            relative_difference(f256, exact, 1e-300) < 2e-4,
            "{f256} vs {exact}"
        );
        assert!(f256 < exact, "an inscribed polygon sees less");
    }
}

#[test]
fn exact_and_disk_kernels_through_the_front_door() {
    // Far apart, the one-point kernels approach the area-to-area value: at
    // distance 10 between unit squares the centroid rule is within 1e-2 (the
    // variation of F(x→A) across the source is O((size/d)²), here 3e-3).
    let case = &catalog().polygon_to_polygon[4];
    assert_eq!(case.name, "opposed_1x1_d10_far");
    let (pi, pj) = (polygon(&case.poly_i), polygon(&case.poly_j));
    for kernel in [Kernel::Exact, Kernel::Disk, Kernel::Quadrature { order: 4 }] {
        let f = estimate(&pi, &pj, &kernel);
        assert!(
            relative_difference(f, case.f_ij, 1e-300) < 1e-2,
            "{kernel}: {f} vs {}",
            case.f_ij
        );
    }
    assert_eq!(
        estimate(&pi, &pj, &Kernel::Exact),
        analytic::point_to_polygon(pi.centroid(), pi.normal(), &pj)
    );
    assert_eq!(
        estimate(&pi, &pj, &Kernel::Disk),
        disk::point_to_polygon(pi.centroid(), pi.normal(), &pj)
    );
    // Back to back, behind, edge-on and coplanar: neutral 0, never NaN.
    for kernel in [
        Kernel::Exact,
        Kernel::Disk,
        Kernel::Quadrature { order: 3 },
        Kernel::Hemicube { resolution: 16 },
    ] {
        assert_eq!(
            estimate(&pi, &pj.flipped(), &kernel),
            0.0,
            "{kernel} back side"
        );
        assert_eq!(
            estimate(&pi.flipped(), &pj, &kernel),
            0.0,
            "{kernel} behind"
        );
        let beside = square(2.0, 0.0, 1.0, 0.0, true);
        assert_eq!(estimate(&pi, &beside, &kernel), 0.0, "{kernel} coplanar");
        let edge_on = quad(
            [0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 1.0, 1.0],
            [0.0, 0.0, 1.0],
        )
        .flipped();
        assert_eq!(
            estimate(&pi, &edge_on, &kernel),
            0.0,
            "{kernel} facing away"
        );
    }
    // A receiver point exactly at a source vertex, or on its plane: finite, 0.
    let tri = Polygon::triangle(Vec3::ZERO, Vec3::X, Vec3::Y);
    assert_eq!(analytic::point_to_polygon(Vec3::ZERO, Vec3::Z, &tri), 0.0);
    assert_eq!(disk::point_to_polygon(tri.centroid(), Vec3::Z, &tri), 0.0);
    assert_eq!(Kernel::Quadrature { order: 5 }.cost().form_factor_evals, 25);
    // The hemicube through the front door sits at the source's centroid: it
    // matches the exact kernel there to pixel accuracy (1% at 256).
    let (a, b) = (
        square(0.0, 0.0, 1.0, 0.0, true),
        square(0.0, 0.0, 1.0, 1.0, false),
    );
    let hemi = estimate(&a, &b, &Kernel::Hemicube { resolution: 256 });
    let exact = estimate(&a, &b, &Kernel::Exact);
    assert!(
        relative_difference(hemi, exact, 1e-300) < 1e-2,
        "{hemi} vs {exact}"
    );
}

#[test]
fn hemicube_matches_closed_forms_at_512() {
    // Within 1% (the bound) at resolution 512; the hemicubes sit at
    // 8 × 8 Gauss points of the source, whose own quadrature error is < 1e-5
    // for every catalog pair except the 0.1-apart squares (2e-4), well below 1%.
    let cat = catalog();
    let mut kernels_seen = 0;
    // Per kernel name, the rows' cost summed over the cases.
    let mut evals: std::collections::BTreeMap<&str, u64> = Default::default();
    for case in &cat.polygon_to_polygon {
        let polys = [polygon(&case.poly_i), polygon(&case.poly_j)];
        for kernel in row_kernels(&polys, 512) {
            let rows = [kernel.polygon_row(0, 8), kernel.polygon_row(1, 8)];
            // Reciprocity, A_i F_ij = A_j F_ji: each direction is within 1 % of
            // Howell's reciprocal pair, so the two products within 2 %.
            let (ab, ba) = (polys[0].area() * rows[0][1], polys[1].area() * rows[1][0]);
            assert!(
                (ab - ba).abs() <= 0.02 * ab.max(ba),
                "{} {}: A_i F_ij = {ab} vs A_j F_ji = {ba}",
                kernel.name,
                case.name
            );
            for (from, expect) in [(0, case.f_ij), (1, case.f_ji)] {
                let out = &rows[from];
                let f = out[1 - from];
                let err = relative_difference(f, expect, 1e-300);
                assert!(
                    err < 1e-2,
                    "{} {} from {from}: {f} vs {expect} (rel {err:e})",
                    kernel.name,
                    case.name
                );
                assert_eq!(out[from], 0.0, "a polygon does not see itself");
            }
            kernels_seen += 1;
            *evals.entry(kernel.name).or_default() += kernel.cost().form_factor_evals;
        }
    }
    for case in &cat.point_to_polygon {
        for kernel in row_kernels(&[polygon(&case.polygon)], 512) {
            let row = kernel.point_row(Vec3::from_array(case.point), Vec3::from_array(case.normal));
            let err = relative_difference(row[0], case.f, 1e-300);
            assert!(
                err < 1e-2,
                "{} {}: {} vs {} (rel {err:e})",
                kernel.name,
                case.name,
                row[0],
                case.f
            );
            *evals.entry(kernel.name).or_default() += kernel.cost().form_factor_evals;
        }
    }
    assert!(kernels_seen >= cat.polygon_to_polygon.len());
    // The cost convention, on every kernel: one evaluation per hemicube,
    // 16 polygon rows × 64 placements + 3 point rows.
    assert!(evals.contains_key("cpu"), "{evals:?}");
    for (name, e) in &evals {
        assert_eq!(*e, 16 * 64 + 3, "{name}");
    }
}

#[test]
fn hemicube_deltas_sum_to_one() {
    // Each delta is the exact factor of its pixel, so the five faces sum to 1 to
    // rounding (1e-12 over up to 3·2²⁰ terms); the classical midpoint formula
    // ΔA/π(x²+y²+1)² agrees pixel by pixel to O(1/res²).
    for res in [2, 32, 100, 512] {
        let cube = Hemicube::new(res);
        assert_eq!(cube.resolution(), res);
        let sum = cube.delta_sum();
        assert!((sum - 1.0).abs() < 1e-12, "res {res}: Σ = {sum}");
        let px = 2.0 / res as Real;
        let mut worst: Real = 0.0;
        for j in 0..res {
            for i in 0..res {
                let (x, y) = ((i as Real + 0.5) * px - 1.0, (j as Real + 0.5) * px - 1.0);
                let classic = px * px / (PI * (x * x + y * y + 1.0).powi(2));
                worst = worst.max(relative_difference(
                    cube.top_deltas()[j * res + i],
                    classic,
                    1e-300,
                ));
            }
        }
        assert!(
            worst < 2.0 * px * px,
            "res {res}: midpoint rule off by {worst:e}"
        );
    }
    assert_eq!(
        Hemicube::new(33).resolution(),
        34,
        "odd resolutions round up"
    );
}

#[test]
fn hemicube_error_falls_with_resolution() {
    // A tilted point and a rotated trapezoid, so that no edge lines up with the
    // pixel grid (a rectangle at the pole, as in Howell B-3, is exact at any
    // resolution), against the exact kernel; and the area-averaged opposed
    // squares (C-11, 4 × 4 hemicubes, converged to 1e-5) against quadrature.
    // The pixel error falls about as 1/res (aliasing along the projected
    // edges): no doubling may make it much worse, and 32 → 1024 gains > 10×.
    let x = Vec3::new(0.1, -0.2, 0.0);
    let n = Vec3::new(0.15, 0.1, 1.0).normalize();
    let target = quad(
        [-0.3, 0.1, 1.2],
        [0.2, 1.1, 0.9],
        [1.4, 0.6, 1.0],
        [0.9, -0.5, 1.3],
    );
    let target = if target.normal().dot(x - target.centroid()) > 0.0 {
        target
    } else {
        target.flipped()
    };
    let exact = analytic::point_to_polygon(x, n, &target);
    assert!(exact > 0.1);
    let pair = &catalog().polygon_to_polygon[0];
    let polys = [polygon(&pair.poly_i), polygon(&pair.poly_j)];
    let quad_ref = quadrature::polygon_to_polygon(&polys[0], &polys[1], 4);
    let resolutions = [32, 64, 128, 256, 512, 1024];
    // Per kernel (CPU, then GPU where an adapter answers): errors by resolution.
    let (mut point_errs, mut pair_errs) = (Vec::new(), Vec::new());
    for res in resolutions {
        let points = row_kernels(&[target], res);
        let pairs = row_kernels(&polys, res);
        point_errs.resize(points.len(), Vec::new());
        pair_errs.resize(pairs.len(), Vec::new());
        for (k, kernel) in points.iter().enumerate() {
            let row = kernel.point_row(x, n);
            point_errs[k].push(relative_difference(row[0], exact, 1e-300));
        }
        for (k, kernel) in pairs.iter().enumerate() {
            let out = kernel.polygon_row(0, 4);
            pair_errs[k].push(relative_difference(out[1], quad_ref, 1e-300));
        }
    }
    for errs in point_errs.iter().chain(&pair_errs) {
        assert!(
            errs[5] * 10.0 < errs[0],
            "32 → 1024 should gain 10×: {errs:?}"
        );
        assert!(
            errs.windows(2).all(|w| w[1] < 2.0 * w[0]),
            "a doubling made it much worse: {errs:?}"
        );
        assert!(errs[5] < 2e-3, "{errs:?}");
    }
}

/// A random convex polygon: a triangle or a parallelogram-ish quad of size ~1,
/// in a random plane through `center`.
fn random_polygon(rng: &mut Rng, center: Vec3) -> Polygon {
    let mut dir = || {
        Vec3::new(
            rng.next_real() - 0.5,
            rng.next_real() - 0.5,
            rng.next_real() - 0.5,
        )
    };
    let n = dir().normalize();
    let t = n.any_orthonormal_vector();
    let b = n.cross(t);
    let mut r = || 0.3 + 0.7 * rng.next_real();
    let (r1, r2, r3, r4) = (r(), r(), r(), r());
    let tri = rng.next_u32() % 2 == 0;
    if tri {
        Polygon::triangle(
            center + r1 * t,
            center + r2 * (-0.5 * t + 0.8 * b),
            center + r3 * (-0.5 * t - 0.8 * b),
        )
    } else {
        Polygon::quad(
            center + r1 * t,
            center + r2 * b,
            center - r3 * t,
            center - r4 * b,
        )
    }
}

#[test]
fn quadrature_is_reciprocal_on_random_pairs() {
    // A_i F_ij and A_j F_ji are two different quadratures of the same double
    // integral. They agree to 1e-9 when each one has converged that far: for
    // pairs that lie wholly in front of each other (no horizon clipping, so the
    // integrand is analytic) and at least two sizes apart, order 12 converges
    // geometrically to about 1e-12. Pairs that cross each other's planes have
    // kinks in the integrand and converge only algebraically; they are skipped
    // here (counted, so the test cannot pass on nothing) and covered by the
    // shared-edge and closure tests instead.
    let mut rng = Rng::new(2026);
    let (mut tested, mut skipped) = (0, 0);
    while tested < 40 {
        let a = random_polygon(&mut rng, Vec3::ZERO);
        let c = Vec3::new(
            rng.next_real() - 0.5,
            rng.next_real() - 0.5,
            rng.next_real() - 0.5,
        )
        .normalize()
            * (2.5 + 3.0 * rng.next_real());
        let mut b = random_polygon(&mut rng, c);
        // Make b face a's centroid, as facing pairs are the interesting ones.
        if b.normal().dot(a.centroid() - b.centroid()) < 0.0 {
            b = b.flipped();
        }
        let in_front = |p: &Polygon, q: &Polygon| {
            q.vertices()
                .iter()
                .all(|v| (*v - p.vertices()[0]).dot(p.normal()) > 1e-3)
        };
        if !in_front(&a, &b) || !in_front(&b, &a) {
            skipped += 1;
            continue;
        }
        let ab = a.area() * quadrature::polygon_to_polygon(&a, &b, 12);
        let ba = b.area() * quadrature::polygon_to_polygon(&b, &a, 12);
        assert!(ab > 0.0);
        let err = relative_difference(ab, ba, 1e-300);
        assert!(
            err < 1e-9,
            "A_i F_ij = {ab}, A_j F_ji = {ba} (rel {err:e}) for {a:?} {b:?}"
        );
        tested += 1;
    }
    assert!(skipped < 400, "{skipped} pairs skipped");
    // The catalog's pairs, sharing edges or 0.1 apart, at order 32: both
    // directions are converged to 1e-10 (see `quadrature_converges_for_shared_edge`).
    for case in catalog().polygon_to_polygon {
        let (pi, pj) = (polygon(&case.poly_i), polygon(&case.poly_j));
        let ab = pi.area() * quadrature::polygon_to_polygon(&pi, &pj, 32);
        let ba = pj.area() * quadrature::polygon_to_polygon(&pj, &pi, 32);
        assert!(
            relative_difference(ab, ba, 1e-300) < 1e-9,
            "{}: {ab} vs {ba}",
            case.name
        );
    }
}

/// How far a hemicube row of a closed enclosure may fall short of 1. The
/// deltas sum to 1 (`hemicube_deltas_sum_to_one`) and every pixel shows some
/// front face, so only pixel centres that fall exactly on a projected edge
/// between two polygons can be lost to both, which in these axis-aligned
/// boxes happens along an edge that projects onto a line of pixel centres:
/// the budget is one such line, res pixels of delta ≤ (2/res)²/π (the top
/// face's centre), res · (2/res)²/π = 4/(π·res). (A furnace face loses about
/// one pixel, 2e-5 at 256.)
fn hemicube_closure_bound(res: usize) -> Real {
    4.0 / (PI * res as Real)
}

/// Rows of an enclosure by quadrature with ray-cast visibility, and by hemicube.
fn check_closure(
    name: &str,
    polys: &[Polygon],
    rows: impl Iterator<Item = usize> + Clone,
    order: usize,
    res: usize,
) {
    let bvh = Bvh::build(polys);
    let opts = VisibilityOptions {
        samples: 2,
        seed: 0,
    };
    let mut cost = Cost::default();
    for i in rows.clone() {
        let mut sum = 0.0;
        for j in 0..polys.len() {
            if i == j {
                continue;
            }
            let f = quadrature::polygon_to_polygon(&polys[i], &polys[j], order);
            if f > 0.0 {
                let v = visibility(
                    &bvh, &polys[i], i as u32, &polys[j], j as u32, &opts, &mut cost,
                );
                assert_eq!(
                    v, 1.0,
                    "{name}: nothing occludes {i}–{j} in a convex enclosure"
                );
                sum += f * v;
            }
        }
        assert!(
            (sum - 1.0).abs() < 1e-6,
            "{name}: quadrature row {i} sums to {sum}"
        );
    }
    assert!(cost.rays > 0);
    for kernel in row_kernels(polys, res) {
        for i in rows.clone() {
            let sum: Real = kernel.polygon_row(i, 2).iter().sum();
            assert!(
                (sum - 1.0).abs() < hemicube_closure_bound(res),
                "{name}: {} hemicube row {i} sums to {sum}",
                kernel.name
            );
        }
    }
}

#[test]
fn furnace_rows_close() {
    // Closure Σ_j F_ij = 1: 1e-6 for quadrature (order 16 is converged to 4e-9
    // for each of the four shared edges); the hemicube at 256 within
    // `hemicube_closure_bound`.
    let scene = presets::furnace(FurnaceParams::default());
    let polys = scene.polygons();
    check_closure("furnace", &polys, 0..polys.len(), 16, 256);
    // And each entry matches the catalog's cube values (1e-6 quadrature, 1% hemicube).
    let cat = catalog();
    for kernel in row_kernels(&polys, 256) {
        let out = kernel.polygon_row(0, 4);
        for j in 1..6 {
            let opposite = (polys[0].normal() + polys[j].normal()).length() < 1e-12;
            let expect = if opposite {
                cat.cube_faces.opposite
            } else {
                cat.cube_faces.adjacent
            };
            let f = quadrature::polygon_to_polygon(&polys[0], &polys[j], 16);
            assert!(
                relative_difference(f, expect, 1e-300) < 1e-6,
                "face {j}: {f} vs {expect}"
            );
            assert!(
                relative_difference(out[j], expect, 1e-300) < 1e-2,
                "{} hemicube face {j}: {} vs {expect}",
                kernel.name,
                out[j]
            );
        }
    }
}

/// The Cornell box's shell (floor, ceiling around the light, light, walls) with a
/// front wall at z = 0 added, so that it is closed; `blocks` adds the two blocks.
fn closed_cornell(blocks: bool) -> (Vec<Polygon>, Vec<String>) {
    let scene = presets::cornell();
    let mut polys = Vec::new();
    let mut names = Vec::new();
    for p in &scene.patches {
        let name = &scene.surfaces[p.surface as usize].name;
        if blocks || !name.contains("block") {
            polys.push(p.polygon);
            names.push(name.clone());
        }
    }
    // The front wall joins the front edges of floor, walls and ceiling, facing +z.
    polys.push(quad(
        [0.0, 0.0, 0.0],
        [552.8, 0.0, 0.0],
        [556.0, 548.8, 0.0],
        [0.0, 548.8, 0.0],
    ));
    names.push("front_wall".to_string());
    (polys, names)
}

#[test]
fn closed_cornell_box_rows_close() {
    // Without the blocks the closed box is convex: quadrature with visibility
    // closes to 1e-6 (order 16: the light and ceiling tiles share edges with
    // their neighbours, which order 16 integrates to about 1e-7 each).
    let (polys, _) = closed_cornell(false);
    check_closure("closed cornell", &polys, 0..polys.len(), 16, 256);
    // With the blocks, only the hemicube sees occlusion exactly. The published
    // blocks have no bottom face, so floor points under them see the blocks'
    // insides (back faces, which receive nothing): the floor row is left out.
    let (polys, names) = closed_cornell(true);
    for kernel in row_kernels(&polys, 256) {
        for i in (0..polys.len()).filter(|&i| names[i] != "floor") {
            let sum: Real = kernel.polygon_row(i, 2).iter().sum();
            assert!(
                (sum - 1.0).abs() < hemicube_closure_bound(256),
                "{} hemicube row {} ({}) sums to {sum}",
                kernel.name,
                i,
                names[i]
            );
        }
    }
}

#[test]
fn blocker_between_plates_lowers_f_by_the_shadowed_part() {
    // Unit plates 1 apart with a 0.5 × 0.5 blocker centred halfway. From x on the
    // lower plate, the blocker's shadow on the upper plane is the square
    // [0.5 − x, 1.5 − x] × [0.5 − y, 1.5 − y]; the upper plate minus that square
    // is what x sees. F_occ = ∫ F(x → upper) − F(x → shadow ∩ upper) dx / A.
    // The integrand has kinks at x = 0.5 and y = 0.5, so the reference integrates
    // each quadrant of the lower plate separately (smooth there) at order 16.
    let plates = presets::plates(PlatesParams::default());
    let (lower, upper) = (plates.patches[0].polygon, plates.patches[1].polygon);
    let blocker = square(0.25, 0.25, 0.5, 0.5, true);
    let rule = quadrature::rule(16);
    let (mut occ, mut free) = (0.0, 0.0);
    for (qx, qy) in [(0.0, 0.0), (0.5, 0.0), (0.0, 0.5), (0.5, 0.5)] {
        for (&v, &wv) in rule.nodes.iter().zip(&rule.weights) {
            for (&u, &wu) in rule.nodes.iter().zip(&rule.weights) {
                let x = Vec3::new(qx + 0.5 * u, qy + 0.5 * v, 0.0);
                let w = wu * wv * 0.25;
                let full = analytic::point_to_polygon(x, Vec3::Z, &upper);
                let (x0, x1) = ((0.5 - x.x).max(0.0), (1.5 - x.x).min(1.0));
                let (y0, y1) = ((0.5 - x.y).max(0.0), (1.5 - x.y).min(1.0));
                let shadow = quad([x0, y1, 1.0], [x1, y1, 1.0], [x1, y0, 1.0], [x0, y0, 1.0]);
                occ += w * (full - analytic::point_to_polygon(x, Vec3::Z, &shadow));
                free += w * full;
            }
        }
    }
    let howell = catalog().polygon_to_polygon[0].f_ij;
    assert!(
        relative_difference(free, howell, 1e-300) < 1e-9,
        "unblocked {free} vs {howell}"
    );
    assert!(occ < 0.7 * free && occ > 0.0, "blocked {occ}, free {free}");
    // The hemicube sees the blocker (from either side): within 1% at 512, with
    // the lower plate split into its four quadrants so that the hemicube
    // placements (8 × 8 per quadrant) do not straddle the kinks.
    let mut polys: Vec<Polygon> = [(0.0, 0.0), (0.5, 0.0), (0.0, 0.5), (0.5, 0.5)]
        .iter()
        .map(|&(x, y)| square(x, y, 0.5, 0.0, true))
        .collect();
    polys.push(upper);
    polys.push(blocker);
    for kernel in row_kernels(&polys, 512) {
        let mut hemi = 0.0;
        for from in 0..4 {
            let out = kernel.polygon_row(from, 8);
            hemi += 0.25 * out[4];
            assert_eq!(
                out[5], 0.0,
                "the blocker faces up, away from the lower plate: it receives nothing"
            );
        }
        assert!(
            relative_difference(hemi, occ, 1e-300) < 1e-2,
            "{} hemicube {hemi} vs reference {occ}",
            kernel.name
        );
    }
    // Ray-cast visibility is the kernel-weighted fraction of unoccluded
    // segments, a ratio estimate of F_occ / F: F·V estimates F_occ. Over 32
    // seeds of 16 × 16 stratified segments the mean must be within 4
    // standard errors (from the seeds' own spread) of the reference's
    // occ / free, plus the ratio estimate's bias, O(1/n) in the n = 256
    // segments: 1/n = 0.004 bounds it. (Counting every segment alike would
    // give the unweighted fraction 1 − (3/4)² = 0.4375 instead, 12 % low.)
    let scene_polys = vec![lower, upper, blocker];
    let bvh = Bvh::build(&scene_polys);
    let mut cost = Cost::default();
    let seeds = 32;
    let v: Vec<Real> = (0..seeds)
        .map(|seed| {
            visibility(
                &bvh,
                &lower,
                0,
                &upper,
                1,
                &VisibilityOptions { samples: 16, seed },
                &mut cost,
            )
        })
        .collect();
    let n = seeds as Real;
    let mean_v = v.iter().sum::<Real>() / n;
    let se = (v.iter().map(|x| (x - mean_v).powi(2)).sum::<Real>() / (n - 1.0) / n).sqrt();
    let expected = occ / free;
    assert!(
        (mean_v - expected).abs() <= 4.0 * se + 1.0 / 256.0,
        "V = {mean_v} ± {se}, expected F_occ / F = {expected}"
    );
    assert!(
        (expected - 0.4375).abs() > 4.0 * se + 1.0 / 256.0,
        "the test cannot tell the kernel-weighted V from the unweighted fraction"
    );
}

#[test]
fn visibility_is_one_or_zero_when_unambiguous() {
    let plates = presets::plates(PlatesParams::default());
    let (lower, upper) = (plates.patches[0].polygon, plates.patches[1].polygon);
    let opts = VisibilityOptions {
        samples: 4,
        seed: 7,
    };
    let mut cost = Cost::default();
    // Nothing between: every segment is free (the plates' own ids are ignored).
    let bvh = Bvh::build(&[lower, upper]);
    assert_eq!(
        visibility(&bvh, &lower, 0, &upper, 1, &opts, &mut cost),
        1.0
    );
    assert_eq!(cost.rays, 16);
    // A 3 × 3 wall halfway hides everything, whichever way it faces.
    for up in [true, false] {
        let wall = square(-1.0, -1.0, 3.0, 0.5, up);
        let bvh = Bvh::build(&[lower, upper, wall]);
        assert_eq!(
            visibility(&bvh, &lower, 0, &upper, 1, &opts, &mut cost),
            0.0
        );
        assert_eq!(
            visibility(&bvh, &upper, 1, &lower, 0, &opts, &mut cost),
            0.0
        );
    }
    // Partly hidden: symmetric bit for bit, deterministic, and in (0, 1).
    let blocker = square(0.25, 0.25, 0.5, 0.5, true);
    let bvh = Bvh::build(&[lower, upper, blocker]);
    let v1 = visibility(&bvh, &lower, 0, &upper, 1, &opts, &mut cost);
    let v2 = visibility(&bvh, &upper, 1, &lower, 0, &opts, &mut cost);
    let v3 = visibility(&bvh, &lower, 0, &upper, 1, &opts, &mut cost);
    assert_eq!(v1.to_bits(), v2.to_bits());
    assert_eq!(v1.to_bits(), v3.to_bits());
    assert!(v1 > 0.0 && v1 < 1.0, "{v1}");
    // Ignoring nothing, the plates themselves are not in the way of their own
    // interior segments (the BVH keeps a margin at the ends).
    let v = visibility(
        &Bvh::build(&[lower, upper]),
        &lower,
        NO_PRIMITIVE,
        &upper,
        NO_PRIMITIVE,
        &opts,
        &mut cost,
    );
    assert_eq!(v, 1.0);
}

#[test]
fn hemicube_handles_behind_back_facing_and_near_polygons() {
    let x = Vec3::new(0.5, 0.5, 0.0);
    let above = square(0.0, 0.0, 1.0, 1.0, false);
    let below = square(0.0, 0.0, 1.0, -1.0, true);
    let far = square(-5.0, -5.0, 11.0, 2.0, false);
    let wall = quad(
        [1e-6, -1.0, -1.0],
        [1e-6, 1.0, -1.0],
        [1e-6, 1.0, 1.0],
        [1e-6, -1.0, 1.0],
    )
    .flipped();
    // Each scene's kernels once (the CPU's, then the GPU's where one answers).
    let alone_kernels = row_kernels(&[far], 64);
    let hidden_kernels = row_kernels(&[above.flipped(), far], 64);
    let wall_kernels = row_kernels(&[wall], 64);
    for (k, kernel) in row_kernels(&[above, below], 64).iter().enumerate() {
        let name = kernel.name;
        // Behind the point: 0. Back-facing: 0, but it hides what lies behind it.
        let row = kernel.point_row(x, Vec3::Z);
        assert!(row[0] > 0.2 && row[1] == 0.0, "{name}: {row:?}");
        let hidden = &hidden_kernels[k];
        let row = hidden.point_row(x, Vec3::Z);
        let alone = alone_kernels[k].point_row(x, Vec3::Z);
        assert_eq!(row[0], 0.0, "{name}");
        assert!(
            row[1] < alone[0] - 0.2,
            "{name}: occluded {} vs alone {}",
            row[1],
            alone[0]
        );
        // A polygon straddling the horizon and passing right by the point: finite,
        // and equal to the exact factor to pixel accuracy.
        let row = wall_kernels[k].point_row(Vec3::ZERO, Vec3::Z);
        let exact = analytic::point_to_polygon(Vec3::ZERO, Vec3::Z, &wall);
        assert!(
            row[0].is_finite() && (row[0] - exact).abs() < 0.01,
            "{name}: {} vs {exact}",
            row[0]
        );
        // Skipping: the skipped polygon gets 0 and does not occlude.
        let row = hidden.point_row_skipping(x, Vec3::Z, 0);
        assert_eq!(row[1], alone[0], "{name}");
        // Zero normal: all zeros.
        assert!(
            kernel.point_row(x, Vec3::ZERO).iter().all(|&f| f == 0.0),
            "{name}"
        );
    }
}

fn cli(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_radiosity"))
        .args(args)
        .output()
        .expect("run the radiosity binary")
}

#[test]
fn cli_formfactor_pair_and_row() {
    // The plates are Howell's C-11 unit squares: quadrature at order 16 is
    // converged to 1e-12, the hemicube (4 × 4 placements at 256) to 1%.
    let out = cli(&[
        "formfactor",
        "plates",
        "--from",
        "lower",
        "--to",
        "upper",
        "--method",
        "quadrature,hemicube",
        "--order",
        "16",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    assert_eq!(v["from"], "lower");
    assert_eq!(v["area_to"], 1.0);
    let howell = catalog().polygon_to_polygon[0].f_ij;
    let results = v["results"].as_array().unwrap();
    assert_eq!(results.len(), 2);
    let q = results[0]["value"].as_f64().unwrap();
    assert_eq!(results[0]["method"], "quadrature");
    assert_eq!(results[0]["visibility"], 1.0);
    assert!(
        relative_difference(q, howell, 1e-300) < 1e-9,
        "{q} vs {howell}"
    );
    let h = results[1]["value"].as_f64().unwrap();
    assert!(
        relative_difference(h, howell, 1e-300) < 1e-2,
        "{h} vs {howell}"
    );
    assert!(results[1]["seconds"].as_f64().unwrap() >= 0.0);
    // A furnace face's row sums to 1 (closure) by every kernel but the one-point
    // ones, whose rows are off by the centroid rule's error.
    let out = cli(&[
        "formfactor",
        "furnace",
        "--row",
        "x_min",
        "--method",
        "quadrature:16,hemicube",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let results = v["results"].as_array().unwrap();
    let sum_q = results[0]["sum"].as_f64().unwrap();
    let sum_h = results[1]["sum"].as_f64().unwrap();
    assert!((sum_q - 1.0).abs() < 1e-6, "quadrature row sum {sum_q}");
    // The CLI's hemicube is at its default resolution, 256.
    assert!(
        (sum_h - 1.0).abs() < hemicube_closure_bound(256),
        "hemicube row sum {sum_h}"
    );
    assert_eq!(results[0]["row"].as_array().unwrap().len(), 6);
    // Text output names every method; a bad surface is an error naming the choices.
    let out = cli(&["formfactor", "cornell", "--from", "light", "--to", "floor"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for m in ["exact", "quadrature", "disk", "hemicube:256"] {
        assert!(text.contains(m), "{text}");
    }
    let out = cli(&["formfactor", "cornell", "--from", "lamp", "--to", "floor"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("lamp") && err.contains("light"), "{err}");
    let out = cli(&[
        "formfactor",
        "cornell",
        "--from",
        "light",
        "--to",
        "floor",
        "--method",
        "monte-carlo",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("expected exact"));
}

#[test]
fn cli_rows_are_the_same_bits_on_any_thread_count() {
    // Per-polygon work runs in parallel and is reduced in polygon order.
    let run = |threads: &str| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_radiosity"))
            .args([
                "formfactor",
                "cornell",
                "--row",
                "ceiling",
                "--method",
                "quadrature:4,hemicube:64",
                "--json",
            ])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .expect("run the radiosity binary");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["results"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|r| {
                r["row"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|e| e["value"].as_f64().unwrap().to_bits())
            })
            .collect::<Vec<u64>>()
    };
    let one = run("1");
    assert_eq!(one.len(), 32);
    assert_eq!(one, run("2"));
    assert_eq!(one, run("4"));
}

/// A source straddling the receiver's plane: the part behind the plane sends
/// the receiver nothing (the kernels clip it), and the segments to it cross the
/// receiver's own solid. Visibility must count only the front part, or the
/// straddling source is darkened twice (regression: the Cornell block faces
/// whose planes cut the light came out several percent dark).
#[test]
fn visibility_ignores_the_part_behind_the_receivers_plane() {
    // The closed unit cube [0, 1]³ with outward faces; the receiver is its face
    // x = 1 (normal +x). The source hangs at y = 2, facing down, from x = 0.5 to
    // x = 2: a third of it lies behind the receiver's plane x = 1, where every
    // segment from the face would pass through the cube's top.
    let cube: Vec<Polygon> = {
        let s = presets::furnace(FurnaceParams::default());
        s.patches.iter().map(|p| p.polygon.flipped()).collect()
    };
    let receiver_id = cube
        .iter()
        .position(|p| (p.normal() - Vec3::X).length() < 1e-12 && p.centroid().x > 0.99)
        .expect("the cube has a face x = 1") as u32;
    let receiver = cube[receiver_id as usize];
    let source = quad(
        [0.5, 2.0, -0.5],
        [2.0, 2.0, -0.5],
        [2.0, 2.0, 1.5],
        [0.5, 2.0, 1.5],
    );
    assert!(source.normal().y < 0.0);
    let mut polys = cube.clone();
    polys.push(source);
    let source_id = (polys.len() - 1) as u32;
    let bvh = Bvh::build(&polys);
    let mut cost = Cost::default();
    for seed in 0..4 {
        let opts = VisibilityOptions { samples: 6, seed };
        // Nothing but the cube itself lies between the face and the front part.
        let v = visibility(
            &bvh,
            &receiver,
            receiver_id,
            &source,
            source_id,
            &opts,
            &mut cost,
        );
        assert_eq!(v, 1.0, "seed {seed}");
    }
}

/// `experiments/data/view_factors_numerical.json`: pairs without a closed form
/// in Howell's catalogue (hinges at 30°, 60° and 120°, a half-shared edge, a
/// skewed pair), by an independent method (mpmath's tanh-sinh quadrature of
/// the exact kernel, 20 digits, checked against Howell C-11 and C-14).
fn numerical_cases() -> Vec<PairCase> {
    #[derive(Deserialize)]
    struct File {
        polygon_to_polygon: Vec<PairCase>,
    }
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/data/view_factors_numerical.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let file: File =
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    file.polygon_to_polygon
}

#[test]
fn adaptive_quadrature_meets_1e6_on_shared_edges_at_any_angle() {
    // The adaptive rule stops when two estimates agree to 1e-9; at the graded
    // rule's order⁻¹⁰ convergence the kept (finer) estimate is then far closer
    // than 1e-6, which is the target for every pair sharing an edge.
    let mut cases = numerical_cases();
    assert!(cases.iter().any(|c| c.name.starts_with("hinge_60")));
    cases.extend(catalog().polygon_to_polygon);
    for case in &cases {
        let (pi, pj) = (polygon(&case.poly_i), polygon(&case.poly_j));
        for (from, to, expect, dir) in [(pi, pj, case.f_ij, "ij"), (pj, pi, case.f_ji, "ji")] {
            let a = quadrature::adaptive(&from, &to, quadrature::DEFAULT_TOLERANCE);
            assert!(
                a.converged && (a.value - expect).abs() < 1e-6,
                "{} F_{dir}: {} vs {expect} ({:.1e}, {} evaluations)",
                case.name,
                a.value,
                (a.value - expect).abs(),
                a.evals
            );
            // The front door: `quadrature` is the adaptive rule, counted.
            let mut cost = Cost::default();
            let k = radiosity::form_factor::estimate_counted(
                &from,
                &to,
                &"quadrature".parse().unwrap(),
                &mut cost,
            );
            assert_eq!((k, cost.form_factor_evals), (a.value, a.evals));
        }
    }
}

#[test]
fn a_forced_order_is_what_misses_the_hinge() {
    // `quadrature:8` still forces order 8, bit for bit, and that order misses
    // the 60° hinge by more than 1e-6: why the default adapts.
    let case = numerical_cases()
        .into_iter()
        .find(|c| c.name == "hinge_60deg_unit_squares")
        .unwrap();
    let (pi, pj) = (polygon(&case.poly_i), polygon(&case.poly_j));
    let k: Kernel = "quadrature:8".parse().unwrap();
    assert_eq!(k, Kernel::Quadrature { order: 8 });
    let f8 = estimate(&pi, &pj, &k);
    assert_eq!(f8, quadrature::polygon_to_polygon(&pi, &pj, 8));
    assert!(
        (f8 - case.f_ij).abs() > 1e-6,
        "order 8: {f8} vs {}",
        case.f_ij
    );
}
