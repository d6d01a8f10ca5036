//! The scene suite (`experiments/scenes/`) against its independent Mitsuba 3
//! references (`experiments/scenes/<scene>/reference/mitsuba.json`, made by
//! `experiments/scenes/mitsuba_reference.py`): the hierarchical and the
//! classical defaults per surface and area-weighted, and the project's own
//! path tracer against Mitsuba.
//!
//! Every bound is the method's stated target plus 3σ of the reference (the
//! targets are the README's; σ is the stored standard error), never a
//! number fitted to today's output. Emitters are left out of the errors:
//! their radiance is Le plus a little and would hide the rest. A failure
//! prints the whole table.

use radiosity::classic::{self, ClassicConfig};
use radiosity::hierarchy::{self, HierarchyConfig};
use radiosity::math::{Real, Rgb};
use radiosity::output::RunRecord;
use radiosity::scene::{self, Scene, SceneSpec};
use radiosity::solution::SurfaceRadiance;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A method's stated accuracy at its defaults (channel sums, relative).
pub(crate) struct Target {
    /// Area-weighted relative L2 error over the non-emitting surfaces.
    area_weighted: Real,
    /// Every non-emitting surface.
    every_surface: Real,
    /// Every non-emitting surface of at least [`BIG_SURFACE`] of the scene's area.
    big_surface: Real,
}

/// What a surface must cover of the scene's area to be held to the big-surface target.
const BIG_SURFACE: Real = 0.05;

/// The hierarchy's defaults (issue 13's targets, README "Accuracy").
pub(crate) const HIERARCHICAL: Target = Target {
    area_weighted: 0.005,
    every_surface: 0.03,
    big_surface: 0.01,
};

/// The classical defaults: piecewise-constant elements no longer than the
/// scene's diagonal / 16 (README "Accuracy").
pub(crate) const CLASSICAL: Target = Target {
    area_weighted: 0.01,
    every_surface: 0.10,
    big_surface: 0.02,
};

fn scene_dir(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("experiments/scenes")
        .join(name)
}

fn load_scene(name: &str) -> Scene {
    let path = scene_dir(name).join(format!("{name}.obj"));
    let loaded = scene::load(&SceneSpec::Obj { path: path.clone() })
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        loaded.warnings.is_empty(),
        "{}: {:?}",
        path.display(),
        loaded.warnings
    );
    loaded.scene
}

/// A run record (`radiosity … --json` schema) read from `path`.
pub(crate) fn read_record(path: &Path) -> RunRecord {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A stored run record of the scene's `reference/` folder.
fn stored(name: &str, file: &str) -> RunRecord {
    read_record(&scene_dir(name).join("reference").join(file))
}

/// One surface's comparison: relative error of the channel sum and its σ.
struct Row {
    name: String,
    area_fraction: Real,
    got: Real,
    want: Real,
    error: Real,
    sigma: Real,
}

/// Per-surface rows (the surfaces that `emits` marks left out) and the
/// area-weighted error with its σ.
fn compare(
    got: &[SurfaceRadiance],
    want: &[SurfaceRadiance],
    emits: &[bool],
) -> (Vec<Row>, Real, Real) {
    assert_eq!(
        got.iter().map(|s| &s.name).collect::<Vec<_>>(),
        want.iter().map(|s| &s.name).collect::<Vec<_>>(),
        "surfaces differ from the reference's"
    );
    let total: Real = want.iter().map(|s| s.area).sum();
    let (mut num, mut den, mut var) = (0.0, 0.0, 0.0);
    let mut rows = Vec::new();
    for ((g, w), _) in got.iter().zip(want).zip(emits).filter(|(_, e)| !**e) {
        let sigma = w.stderr.unwrap_or(Rgb::ZERO);
        let d = g.radiance - w.radiance;
        num += w.area * d.norm_squared();
        den += w.area * w.radiance.norm_squared();
        // σ of the weighted squared-error sum, to first order in the noise.
        var += (w.area * 2.0 * (d * sigma).sum().abs()).powi(2)
            + (w.area * sigma.norm_squared()).powi(2);
        let want_sum = w.radiance.sum();
        rows.push(Row {
            name: w.name.clone(),
            area_fraction: w.area / total,
            got: g.radiance.sum(),
            want: want_sum,
            error: (g.radiance.sum() - want_sum) / want_sum,
            sigma: sum_sigma(sigma) / want_sum,
        });
    }
    let overall = (num / den).sqrt();
    // d(sqrt(x)) = dx / (2 sqrt(x)).
    let overall_sigma = if num > 0.0 {
        var.sqrt() / den / (2.0 * overall)
    } else {
        0.0
    };
    (rows, overall, overall_sigma)
}

/// The standard error of a channel sum from the channels' standard errors:
/// their sum, the bound for fully correlated channels (the three channels of
/// one path-traced sample are strongly correlated, so √Σσ² would understate it).
fn sum_sigma(sigma: Rgb) -> Real {
    sigma.sum()
}

fn table(title: &str, rows: &[Row], overall: Real, overall_sigma: Real) -> String {
    let mut s = format!(
        "{title}\n{:<24} {:>7} {:>11} {:>11} {:>8} {:>7}\n",
        "surface", "area %", "L (sum)", "reference", "error %", "σ %"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:<24} {:>7.2} {:>11.5} {:>11.5} {:>+8.2} {:>7.3}",
            r.name,
            100.0 * r.area_fraction,
            r.got,
            r.want,
            100.0 * r.error,
            100.0 * r.sigma
        );
    }
    let _ = writeln!(
        s,
        "area-weighted: {:.3} % ± {:.3} %",
        100.0 * overall,
        100.0 * overall_sigma
    );
    s
}

/// Checks `got` against the scene's Mitsuba reference and `target` + 3σ.
fn check(name: &str, method: &str, scene: &Scene, got: &[SurfaceRadiance], target: &Target) {
    check_against(
        &stored(name, "mitsuba.json"),
        name,
        method,
        scene,
        got,
        target,
    );
}

/// Checks `got` against `reference` and `target` + 3σ, printing the table.
pub(crate) fn check_against(
    reference: &RunRecord,
    name: &str,
    method: &str,
    scene: &Scene,
    got: &[SurfaceRadiance],
    target: &Target,
) {
    let (rows, overall, overall_sigma) =
        compare(got, &reference.surfaces, &scene.emitting_surfaces());
    let report = table(
        &format!("{name}, {method} defaults, against Mitsuba 3"),
        &rows,
        overall,
        overall_sigma,
    );
    eprintln!("{report}");
    let mut failures = Vec::new();
    if overall > target.area_weighted + 3.0 * overall_sigma {
        failures.push(format!(
            "area-weighted {:.3} % > {:.1} % + 3σ",
            100.0 * overall,
            100.0 * target.area_weighted
        ));
    }
    for r in &rows {
        let bound = if r.area_fraction >= BIG_SURFACE {
            target.big_surface
        } else {
            target.every_surface
        };
        if r.error.abs() > bound + 3.0 * r.sigma {
            failures.push(format!(
                "{} {:+.2} % > {:.1} % + 3σ",
                r.name,
                100.0 * r.error,
                100.0 * bound
            ));
        }
    }
    assert!(failures.is_empty(), "{}\n{report}", failures.join("\n"));
}

fn hierarchical_defaults(name: &str) {
    let scene = load_scene(name);
    let run = hierarchy::run(&scene, &HierarchyConfig::default()).unwrap();
    check(
        name,
        "hierarchical",
        &scene,
        &run.solution.surface_radiance(&scene),
        &HIERARCHICAL,
    );
}

fn hierarchical_clustering_off(name: &str) {
    let scene = load_scene(name);
    let config = HierarchyConfig {
        clustering: false,
        ..HierarchyConfig::default()
    };
    let run = hierarchy::run(&scene, &config).unwrap();
    check(
        name,
        "hierarchical (clustering off)",
        &scene,
        &run.solution.surface_radiance(&scene),
        &HIERARCHICAL,
    );
}

fn classical_defaults(name: &str) {
    let scene = load_scene(name);
    let run = classic::run(&scene, &ClassicConfig::default()).unwrap();
    check(
        name,
        "classical",
        &scene,
        &run.solution.surface_radiance(&scene),
        &CLASSICAL,
    );
}

/// The Cornell box's Mitsuba 3 reference (`tests/data/cornell_mitsuba.json`,
/// made by `mitsuba_reference.py` on `tests/data/cornell_box.obj`).
pub(crate) fn cornell_mitsuba() -> RunRecord {
    read_record(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/cornell_mitsuba.json"))
}

#[test]
fn cornell_hierarchical_defaults_against_mitsuba() {
    let scene = radiosity::scene::presets::cornell();
    let run = hierarchy::run(&scene, &HierarchyConfig::default()).unwrap();
    let got = run.solution.surface_radiance(&scene);
    check_against(
        &cornell_mitsuba(),
        "cornell",
        "hierarchical",
        &scene,
        &got,
        &HIERARCHICAL,
    );
}

#[test]
fn cornell_classical_defaults_against_mitsuba() {
    let scene = radiosity::scene::presets::cornell();
    let run = classic::run(&scene, &ClassicConfig::default()).unwrap();
    let got = run.solution.surface_radiance(&scene);
    check_against(
        &cornell_mitsuba(),
        "cornell",
        "classical",
        &scene,
        &got,
        &CLASSICAL,
    );
}

/// The largest |z| of one surface and channel, the project's path tracer
/// against Mitsuba: the two-sided Bonferroni bound for a family-wise
/// false-alarm rate of 10⁻² over the suite's ≈ 250 surfaces × 3 channels,
/// Φ⁻¹(1 − 10⁻²/1500) = 4.35. (A plain 3σ per value would fail a correct
/// tracer by chance in most regenerations of the references.)
const MAX_Z: Real = 4.35;

/// The project's path tracer (stored, `reference/radiosity_path_tracer.json`)
/// against Mitsuba: per surface and channel |z| ≤ [`MAX_Z`] (both σ exact per
/// channel); and over the scene, on channel sums with the correlated-channel
/// σ of [`sum_sigma`] (an overestimate, so the test errs towards passing),
/// Σ z² within 3σ of its χ² mean (k + 3·√(2k) for k surfaces), which a bias
/// shared by many surfaces cannot pass.
fn path_tracer_agrees(name: &str) {
    let mitsuba = stored(name, "mitsuba.json");
    let ours = stored(name, "radiosity_path_tracer.json");
    let total: Real = mitsuba.surfaces.iter().map(|s| s.area).sum();
    let mut report = format!(
        "{name}: project path tracer against Mitsuba 3\n{:<24} {:>7} {:>11} {:>11} {:>7} {:>18}\n",
        "surface", "area %", "ours (sum)", "Mitsuba", "σ %", "z (r, g, b)"
    );
    let mut failures = Vec::new();
    let mut chi2 = 0.0;
    for (a, b) in ours.surfaces.iter().zip(&mitsuba.surfaces) {
        assert_eq!(a.name, b.name, "surface order differs");
        let (sa, sb) = (a.stderr.expect("our σ"), b.stderr.expect("Mitsuba's σ"));
        let d = a.radiance - b.radiance;
        let z = Rgb::new(
            d[0] / sa[0].hypot(sb[0]),
            d[1] / sa[1].hypot(sb[1]),
            d[2] / sa[2].hypot(sb[2]),
        );
        let sigma_sum = sum_sigma(sa).hypot(sum_sigma(sb));
        chi2 += (d.sum() / sigma_sum).powi(2);
        let _ = writeln!(
            report,
            "{:<24} {:>7.2} {:>11.5} {:>11.5} {:>7.3} {:>+6.2}{:>+6.2}{:>+6.2}",
            a.name,
            100.0 * b.area / total,
            a.radiance.sum(),
            b.radiance.sum(),
            100.0 * sigma_sum / b.radiance.sum(),
            z[0],
            z[1],
            z[2]
        );
        if (0..3).any(|c| z[c].abs() > MAX_Z) {
            failures.push(format!("{} z = {z:?}", a.name));
        }
    }
    let k = ours.surfaces.len() as Real;
    let chi2_bound = k + 3.0 * (2.0 * k).sqrt();
    let _ = writeln!(
        report,
        "Σ z² of channel sums = {chi2:.1} for {k} surfaces (bound {chi2_bound:.1})"
    );
    if chi2 > chi2_bound {
        failures.push(format!("Σ z² = {chi2:.1} > {chi2_bound:.1}"));
    }
    eprintln!("{report}");
    assert!(failures.is_empty(), "{}\n{report}", failures.join("\n"));
}

/// One test per suite scene for each check, named `suite::<check>::<scene>`;
/// `#[ignore = "…"]` before a scene keeps it out of the default run, with
/// the reason (run it with `cargo test --release -- --ignored`).
macro_rules! per_scene {
    ($check:ident: $($(#[$attr:meta])* $scene:ident),* $(,)?) => {
        mod $check {
            $(
                #[test]
                $(#[$attr])*
                fn $scene() {
                    super::$check(stringify!($scene));
                }
            )*
        }
    };
}

// Scenes whose default solve misses its target today are ignored, each with
// what fails (issue 13, "defaults that hold everywhere", is open for them);
// `cargo test --release -- --ignored suite::` runs them and prints the tables.
per_scene!(hierarchical_defaults:
    #[ignore = "fails: cabinet_back +5.4 %, cabinet_left +3.1 % (too much light in the narrow gaps; traced to the back wall's strip beside the cabinet's edge, whose links from coarse receivers gather about 9 % over its own radiosity field before the closure, 1.6 % after)"]
    gap_cabinet,
    contact_stack,
    louvre, white_room, multi_emitter,
    #[ignore = "slow (about 55 s on 2 cores) and fails: books_backs +50 %, table_tops −9.2 %, books_sides −5.9 %, shelf_boards −5.6 %, books_fronts −4.2 %, area-weighted 2.3 % (books 5 mm apart)"]
    clutter,
    #[ignore = "fails: slab_back +7.3 % (+6 % against the project's tracer; too much light in the 2 cm slot, as in gap_cabinet)"]
    gap_slot,
    thin_legs, checker_tiles, two_rooms,
    rotated_ngons,
    units_mm, units_m,
    #[ignore = "fails: cabinet_back +5.9 %, cabinet_right +3.0 % (the narrow gaps, as in gap_cabinet)"]
    mixed_room,
);

// The hierarchy without clustering (every pair of patches linked at the
// start), held to the same targets: the defaults above cluster.
per_scene!(hierarchical_clustering_off:
    #[ignore = "fails as with clustering: cabinet_back +5.4 %"]
    gap_cabinet,
    contact_stack,
    louvre, white_room, multi_emitter,
    #[ignore = "slow (about 55 s on 2 cores) and fails as with clustering: books_backs +55 %, table_tops −9.2 %, area-weighted 2.2 %"]
    clutter,
    #[ignore = "fails as with clustering: slab_back +7.3 %"]
    gap_slot,
    thin_legs, checker_tiles, two_rooms,
    rotated_ngons,
    units_mm, units_m,
    #[ignore = "fails as with clustering: cabinet_back +5.8 %"]
    mixed_room,
);

per_scene!(classical_defaults:
    gap_cabinet,
    #[ignore = "fails: stack_right −13 %, stack_back −12 %, area-weighted 1.5 %"]
    contact_stack,
    louvre, white_room, multi_emitter,
    #[ignore = "fails: books_backs +30 %, boxes_sides −12 %, books_tops −12 %, shelf_boards −9.3 %, area-weighted 3.1 % (books 5 mm apart)"]
    clutter,
    #[ignore = "fails: slab_back −28 % (elements of diagonal/16 across a 2 cm gap)"]
    gap_slot,
    #[ignore = "fails: stool_bottom −11 %"]
    thin_legs,
    checker_tiles,
    #[ignore = "fails: room2_left_wall +3.6 %, area-weighted 1.6 % (the indirectly lit room)"]
    two_rooms,
    rotated_ngons, units_mm, units_m,
    mixed_room,
);

per_scene!(path_tracer_agrees:
    gap_cabinet, contact_stack, louvre, white_room, multi_emitter, clutter,
    #[ignore = "Mitsuba is biased here: its ray-spawn offset, (1 + max|p|)·1500·2⁻²⁴ ≈ 0.3 mm, narrows the 2 cm gap, so its slab_back is 1.4 % low (z 5.2) and block_back 0.3 % (moving the scene 10 m along x lowers Mitsuba's slab_back by a further 4.6 %; ours does not move, and an independent tracer agrees with ours)"]
    gap_slot,
    thin_legs, checker_tiles, two_rooms, rotated_ngons, units_mm, units_m, mixed_room,
);

/// The same room in millimetres and in metres: every method works in the
/// scene's units and scale-free parameters, and the two files carry the same
/// digits (the mm file is the m file × 1000 exactly), so the radiance may
/// differ only by floating-point rounding: 10⁻⁹ relative is 10⁶ ulps.
/// (Scaled coordinates may round differently, and a different bit could
/// flip a refinement decision; none does: the two runs make the same leaves.)
#[test]
fn millimetres_and_metres_give_the_same_radiance() {
    let (mm, m) = (load_scene("units_mm"), load_scene("units_m"));
    let solve = |s: &Scene| {
        hierarchy::run(s, &HierarchyConfig::default())
            .unwrap()
            .solution
            .surface_radiance(s)
    };
    let classical = |s: &Scene| {
        classic::run(s, &ClassicConfig::default())
            .unwrap()
            .solution
            .surface_radiance(s)
    };
    for (method, a, b) in [
        ("hierarchical", solve(&mm), solve(&m)),
        ("classical", classical(&mm), classical(&m)),
    ] {
        for (x, y) in a.iter().zip(&b) {
            let rel =
                (x.radiance - y.radiance).norm_squared().sqrt() / y.radiance.norm_squared().sqrt();
            eprintln!("{method} {:<20} {:e}", x.name, rel);
            assert!(
                rel < 1e-9,
                "{method} {}: mm {:?} m {:?}",
                x.name,
                x.radiance,
                y.radiance
            );
        }
    }
}

/// How far a surface's radiance may move with the seed, as a fraction of the
/// hierarchy's target for that surface: a third, so that the seed of the
/// visibility rays moves a surface by little next to its target, and can
/// only decide a pass for a surface already within a third of its bound.
const SEED_SPREAD_SHARE: Real = 1.0 / 3.0;

/// The hierarchical defaults on seeds 0–3: no surface's channel sum spreads
/// (max − min, relative to the mean) by more than [`SEED_SPREAD_SHARE`] of
/// its target (1 % for surfaces of at least [`BIG_SURFACE`] of the area, 3 %
/// for the others). The narrow gaps are where few rays decide much: a pair
/// of patches that sees itself only through a slot was once dropped when
/// its rays missed, and gap_cabinet's cabinet_back then ranged over 0.4–23 %
/// of error across seeds 0–5.
fn seed_stable(name: &str) {
    let scene = load_scene(name);
    let emits = scene.emitting_surfaces();
    let runs: Vec<Vec<SurfaceRadiance>> = (0..4)
        .map(|seed| {
            let config = HierarchyConfig {
                seed,
                ..HierarchyConfig::default()
            };
            hierarchy::run(&scene, &config)
                .unwrap()
                .solution
                .surface_radiance(&scene)
        })
        .collect();
    let total: Real = runs[0].iter().map(|s| s.area).sum();
    let mut report = format!("{name}: per-surface channel sums on seeds 0–3\n");
    let mut failures = Vec::new();
    for (k, surface) in runs[0].iter().enumerate().filter(|(k, _)| !emits[*k]) {
        let target = if surface.area >= BIG_SURFACE * total {
            HIERARCHICAL.big_surface
        } else {
            HIERARCHICAL.every_surface
        };
        let bound = SEED_SPREAD_SHARE * target;
        let sums: Vec<Real> = runs.iter().map(|r| r[k].radiance.sum()).collect();
        let mean = sums.iter().sum::<Real>() / sums.len() as Real;
        let (lo, hi) = sums
            .iter()
            .fold((Real::INFINITY, Real::NEG_INFINITY), |(l, h), &s| {
                (l.min(s), h.max(s))
            });
        let spread = (hi - lo) / mean;
        let _ = writeln!(
            report,
            "{:<24} {} spread {:.2} %",
            surface.name,
            sums.iter()
                .map(|s| format!("{s:.5}"))
                .collect::<Vec<_>>()
                .join(" "),
            100.0 * spread
        );
        // A NaN spread (a surface with no light) fails too.
        if spread.is_nan() || spread > bound {
            failures.push(format!(
                "{} spreads {:.2} % > {:.2} %",
                surface.name,
                100.0 * spread,
                100.0 * bound
            ));
        }
    }
    eprintln!("{report}");
    assert!(failures.is_empty(), "{}\n{report}", failures.join("\n"));
}

per_scene!(seed_stable: gap_cabinet, gap_slot);
