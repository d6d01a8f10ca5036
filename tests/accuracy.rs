//! The default hierarchical solve against stored, independent references: a
//! fine classical solve and the path tracer, on the Cornell box and on two
//! office scenes (how each reference was made: `tests/data/REFERENCES.md`).
//!
//! The references are fixed files, so each test is a single default solve
//! (well under a second on 2 cores) and its result is the same bits on any
//! thread count: a tolerance here fails only when the method changes.

use radiosity::hierarchy::{self, HierarchyConfig};
use radiosity::scene::Scene;
use radiosity::scene::presets::{self, OfficeParams};
use radiosity::solution::{SurfaceRadiance, max_surface_relative_error, surface_error};

/// The per-surface radiance of a stored run record in `tests/data`.
fn reference(file: &str) -> Vec<SurfaceRadiance> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(file);
    crate::suite::read_record(&path).surfaces
}

/// The default solve's per-surface radiance.
fn default_solve(scene: &Scene) -> Vec<SurfaceRadiance> {
    let run = hierarchy::run(scene, &HierarchyConfig::default()).unwrap();
    run.solution.surface_radiance(scene)
}

/// (area-weighted relative L2 error, each surface's relative error) of `got`
/// against `want`, leaving out the surfaces named in `skip` (the emitters,
/// whose radiance is E/π plus a little and would hide the rest).
fn errors(
    got: &[SurfaceRadiance],
    want: &[SurfaceRadiance],
    skip: &str,
) -> (f64, Vec<(String, f64)>) {
    let keep = |s: &&SurfaceRadiance| s.name != skip;
    let g: Vec<_> = got.iter().filter(keep).cloned().collect();
    let w: Vec<_> = want.iter().filter(keep).cloned().collect();
    assert_eq!(
        g.iter().map(|s| &s.name).collect::<Vec<_>>(),
        w.iter().map(|s| &s.name).collect::<Vec<_>>(),
        "surfaces differ from the reference's"
    );
    let each = g
        .iter()
        .zip(&w)
        .map(|(a, b)| {
            let e =
                max_surface_relative_error(std::slice::from_ref(a), std::slice::from_ref(b), 1e-12);
            eprintln!(
                "{:20} {:?} vs {:?}: {:.2}%",
                a.name,
                a.radiance,
                b.radiance,
                100.0 * e
            );
            (a.name.clone(), e)
        })
        .collect();
    (surface_error(&g, &w), each)
}

/// Asserts that `got` is within `worst_bound` of the reference `file` on
/// every surface but `skip` and within `overall_bound` area-weighted; returns
/// each surface's error.
fn assert_within(
    got: &[SurfaceRadiance],
    file: &str,
    skip: &str,
    worst_bound: f64,
    overall_bound: f64,
) -> Vec<(String, f64)> {
    let (overall, each) = errors(got, &reference(file), skip);
    let (name, worst) = each
        .iter()
        .fold(("", 0.0), |w, (n, e)| if *e > w.1 { (n, *e) } else { w });
    eprintln!(
        "{file}: overall {:.2}%, worst {:.2}% ({name})",
        100.0 * overall,
        100.0 * worst
    );
    assert!(worst < worst_bound, "{file}: {name}: {worst}");
    assert!(overall < overall_bound, "{file}: overall {overall}");
    each
}

/// The Cornell box's big surfaces: floor, ceiling and walls (the light is
/// left out, as everywhere here).
const CORNELL_BIG: [&str; 5] = ["floor", "ceiling", "back_wall", "right_wall", "left_wall"];

/// Asserts that each of `names` has an error in `each` (from [`assert_within`]
/// against `file`) below `bound`.
fn assert_named_within(each: &[(String, f64)], file: &str, names: &[&str], bound: f64) {
    for name in names {
        let (_, e) = each
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("{file}: no surface {name}"));
        assert!(*e < bound, "{file}: {name}: {e}");
    }
}

/// The bounds for the default solve against a fine classical solve of
/// the same scene (a deterministic reference with no σ): 1 % on the big
/// surfaces, 2 % on every surface, 0.5 % area-weighted.
const AGAINST_CLASSICAL: (f64, f64, f64) = (0.01, 0.02, 0.005);

/// The default solve against a stored path-traced record (with per-surface
/// standard errors): the README's stated targets for the hierarchy at its
/// defaults (0.5 % area-weighted, 3 % on every surface, 1 % on surfaces of
/// ≥ 5 % of the area) plus 3σ of the reference, as `tests/suite.rs` holds the
/// suite scenes to them against Mitsuba.
fn assert_meets_targets_against_path_tracer(scene: &Scene, got: &[SurfaceRadiance], file: &str) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(file);
    let record = crate::suite::read_record(&path);
    assert!(
        record.surfaces.iter().all(|s| s.stderr.is_some()),
        "{file}: no standard errors"
    );
    crate::suite::check_against(
        &record,
        file,
        "hierarchical",
        scene,
        got,
        &crate::suite::HIERARCHICAL,
    );
}

#[test]
fn default_cornell_against_fine_classical() {
    // Reference: Gauss-Seidel on 28 mm elements (9 152), 3 × 3 rays per pair.
    // Bounds: AGAINST_CLASSICAL. (For the record: 0.66 % at most on the big
    // surfaces, the ceiling; 1.66 % on short_block_left, the worst: the dim
    // faces that look at shadowed floor, 1.5–2.1 % over seeds 0–3 before the
    // surface weights, under 1 % at ε = 3·10⁻⁶; 0.23 % area-weighted.)
    let scene = presets::cornell();
    let got = default_solve(&scene);
    let file = "cornell_classical_28mm.json";
    let (big, every, overall) = AGAINST_CLASSICAL;
    let each = assert_within(&got, file, "light", every, overall);
    assert_named_within(&each, file, &CORNELL_BIG, big);
}

#[test]
fn default_cornell_against_path_traced_ground_truth() {
    // Reference: the path tracer, 400 000 points per surface (standard errors
    // 0.1–0.3 % on the big surfaces, 0.65 % on short_block_front). For the
    // record: 0.18 % area-weighted, big surfaces within 0.48 %, worst 0.89 % on
    // short_block_front (σ 0.59 %).
    let scene = presets::cornell();
    let got = default_solve(&scene);
    assert_meets_targets_against_path_tracer(&scene, &got, "cornell_path_traced.json");
}

#[test]
fn default_office_against_classical_and_path_traced() {
    // An office with 102 input polygons (desks and chairs on a tiled floor),
    // against Gauss-Seidel on 13 cm elements (31 488, 3 × 3 rays; bounds
    // AGAINST_CLASSICAL, every surface here being big but the chairs) and the
    // path tracer (10⁶ points per surface); the two references agree to
    // 0.2 %. For the record: worst 0.43 % (ceiling) and 0.61 % (ceiling)
    // against the path tracer.
    let scene = presets::office(OfficeParams {
        polygons: 100,
        ..Default::default()
    });
    let got = default_solve(&scene);
    let (_, every, overall) = AGAINST_CLASSICAL;
    assert_within(
        &got,
        "office100_classical_13cm.json",
        "lights",
        every,
        overall,
    );
    assert_meets_targets_against_path_tracer(&scene, &got, "office100_path_traced.json");
}

#[test]
fn default_office_of_a_thousand_polygons_against_path_traced() {
    // 994 input polygons, 10⁶ path-traced points per surface. For the record:
    // worst 0.65 % (chairs), 0.20 % area-weighted; the `bf` oracle at its
    // default ε is 6.7 % off on the walls here, which is why `bf-delta` is
    // the default.
    let scene = presets::office(OfficeParams::default());
    let got = default_solve(&scene);
    assert_meets_targets_against_path_tracer(&scene, &got, "office1000_path_traced.json");
}
