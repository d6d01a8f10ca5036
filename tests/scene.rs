//! Scenes in: the Cornell preset against the published data, OBJ + MTL loading,
//! every bad input's typed error or warning, and the generated office.

use radiosity::geometry::Polygon;
use radiosity::math::{PI, Real, Rgb, Vec3};
use radiosity::scene::presets::{self, OfficeParams};
use radiosity::scene::summary::summarize;
use radiosity::scene::{
    self, LoadOptions, LoadedScene, Material, Patch, Scene, SceneError, SceneErrorKind, SceneSpec,
    SceneWarningKind, Surface, conform,
};
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// The published Cornell box as an OBJ + MTL, kept in `tests/data` (a copy
/// of the project's reference data, so a fresh clone tests on its own).
fn cornell_obj() -> PathBuf {
    data("cornell_box.obj")
}

fn load(path: &Path) -> Result<LoadedScene, SceneError> {
    scene::load(&SceneSpec::Obj {
        path: path.to_path_buf(),
    })
}

/// The 1-based line of `file` that starts with `text`.
fn line_of(file: &Path, text: &str) -> usize {
    let body = std::fs::read_to_string(file).unwrap();
    body.lines()
        .position(|l| l.trim_start().starts_with(text))
        .unwrap_or_else(|| panic!("{text:?} not in {}", file.display()))
        + 1
}

fn expect_error(name: &str) -> SceneError {
    match load(&data(name)) {
        Err(e) => e,
        Ok(l) => panic!("{name} loaded with {} patches", l.scene.patches.len()),
    }
}

/// Asserts that the message starts with `file:line:`.
fn assert_names_line(e: &impl std::fmt::Display, file: &Path, line: usize) {
    let msg = e.to_string();
    let prefix = format!("{}:{line}: ", file.display());
    assert!(msg.starts_with(&prefix), "{msg:?} lacks {prefix:?}");
}

// ---------------------------------------------------------------- Cornell box

/// The published Cornell box (Cornell Program of Computer Graphics, in mm) as
/// `tests/data/cornell_box.obj` gives it: surface, then faces as vertex lists.
#[rustfmt::skip]
const PUBLISHED: &[(&str, &[&[[f64; 3]]])] = &[
    ("floor", &[&[[552.8, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 559.2], [549.6, 0.0, 559.2]]]),
    ("ceiling", &[&[[0.0, 548.8, 0.0], [213.0, 548.8, 0.0], [213.0, 548.8, 559.2], [0.0, 548.8, 559.2]], &[[343.0, 548.8, 0.0], [556.0, 548.8, 0.0], [556.0, 548.8, 559.2], [343.0, 548.8, 559.2]], &[[213.0, 548.8, 0.0], [343.0, 548.8, 0.0], [343.0, 548.8, 227.0], [213.0, 548.8, 227.0]], &[[213.0, 548.8, 332.0], [343.0, 548.8, 332.0], [343.0, 548.8, 559.2], [213.0, 548.8, 559.2]]]),
    ("light", &[&[[213.0, 548.8, 227.0], [343.0, 548.8, 227.0], [343.0, 548.8, 332.0], [213.0, 548.8, 332.0]]]),
    ("back_wall", &[&[[549.6, 0.0, 559.2], [0.0, 0.0, 559.2], [0.0, 548.8, 559.2], [556.0, 548.8, 559.2]]]),
    ("right_wall", &[&[[0.0, 0.0, 559.2], [0.0, 0.0, 0.0], [0.0, 548.8, 0.0], [0.0, 548.8, 559.2]]]),
    ("left_wall", &[&[[552.8, 0.0, 0.0], [549.6, 0.0, 559.2], [556.0, 548.8, 559.2]], &[[552.8, 0.0, 0.0], [556.0, 548.8, 559.2], [556.0, 548.8, 0.0]]]),
    ("short_block_top", &[&[[130.0, 165.0, 65.0], [82.0, 165.0, 225.0], [240.0, 165.0, 272.0], [290.0, 165.0, 114.0]]]),
    ("short_block_right", &[&[[130.0, 0.0, 65.0], [82.0, 0.0, 225.0], [82.0, 165.0, 225.0], [130.0, 165.0, 65.0]]]),
    ("short_block_back", &[&[[82.0, 0.0, 225.0], [240.0, 0.0, 272.0], [240.0, 165.0, 272.0], [82.0, 165.0, 225.0]]]),
    ("short_block_left", &[&[[240.0, 0.0, 272.0], [290.0, 0.0, 114.0], [290.0, 165.0, 114.0], [240.0, 165.0, 272.0]]]),
    ("short_block_front", &[&[[290.0, 0.0, 114.0], [130.0, 0.0, 65.0], [130.0, 165.0, 65.0], [290.0, 165.0, 114.0]]]),
    ("tall_block_top", &[&[[423.0, 330.0, 247.0], [265.0, 330.0, 296.0], [314.0, 330.0, 456.0], [472.0, 330.0, 406.0]]]),
    ("tall_block_front", &[&[[423.0, 0.0, 247.0], [265.0, 0.0, 296.0], [265.0, 330.0, 296.0], [423.0, 330.0, 247.0]]]),
    ("tall_block_right", &[&[[265.0, 0.0, 296.0], [314.0, 0.0, 456.0], [314.0, 330.0, 456.0], [265.0, 330.0, 296.0]]]),
    ("tall_block_back", &[&[[314.0, 0.0, 456.0], [472.0, 0.0, 406.0], [472.0, 330.0, 406.0], [314.0, 330.0, 456.0]]]),
    ("tall_block_left", &[&[[472.0, 0.0, 406.0], [423.0, 0.0, 247.0], [423.0, 330.0, 247.0], [472.0, 330.0, 406.0]]]),
];

/// Area of a planar convex polygon by its triangle fan, with plain arrays
/// (independent of `Polygon::area`): Σ ½ |(v_i − v_0) × (v_{i+1} − v_0)|.
fn fan_area(v: &[[f64; 3]]) -> f64 {
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    (1..v.len() - 1)
        .map(|i| {
            let (a, b) = (sub(v[i], v[0]), sub(v[i + 1], v[0]));
            let c = [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ];
            0.5 * (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
        })
        .sum()
}

/// Relative closeness with a reason: areas of ~10⁵ mm² computed in two ways
/// (Newell vs triangle fan) agree to rounding, ~10⁻¹⁵ relative; 10⁻¹² leaves margin.
fn close(a: Real, b: Real) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
}

#[test]
fn cornell_surface_areas_match_the_published_coordinates() {
    for scene in [
        presets::cornell(),
        load(&cornell_obj()).expect("cornell_box.obj loads").scene,
    ] {
        let areas = scene.surface_areas();
        let mut total = 0.0;
        for (name, faces) in PUBLISHED {
            let expected: f64 = faces.iter().map(|f| fan_area(f)).sum();
            total += expected;
            let i = scene
                .surface_index(name)
                .unwrap_or_else(|| panic!("no {name}")) as usize;
            assert!(
                close(areas[i], expected),
                "{}: {name} area {} vs published {expected}",
                scene.name,
                areas[i]
            );
        }
        assert!(
            close(scene.total_area(), total),
            "{}: total {} vs {total}",
            scene.name,
            scene.total_area()
        );
    }
    // Closed forms from the coordinates, by hand: the light is 130 × 105 mm; the
    // floor a trapezoid with parallel sides 552.8 and 549.6, 559.2 apart; the
    // ceiling two 213 × 559.2 strips and two 130-wide pieces, 227 and 227.2 deep.
    let s = presets::cornell();
    let areas = s.surface_areas();
    let at = |n: &str| areas[s.surface_index(n).unwrap() as usize];
    assert!(close(at("light"), 130.0 * 105.0), "{}", at("light"));
    assert!(
        close(at("floor"), 0.5 * (552.8 + 549.6) * 559.2),
        "{}",
        at("floor")
    );
    assert!(
        close(
            at("ceiling"),
            2.0 * 213.0 * 559.2 + 130.0 * 227.0 + 130.0 * 227.2
        ),
        "{}",
        at("ceiling")
    );
}

/// The patches of a scene as (surface name, material, vertices sorted), sorted.
fn canonical(s: &Scene) -> Vec<(String, String, Vec<[f64; 3]>)> {
    let mut out: Vec<_> = s
        .patches
        .iter()
        .map(|p| {
            let mut v: Vec<[f64; 3]> = p.polygon.vertices().iter().map(|v| v.to_array()).collect();
            v.sort_by(|a, b| a.partial_cmp(b).unwrap());
            (
                s.surfaces[p.surface as usize].name.clone(),
                s.materials[p.material as usize].name.clone(),
                v,
            )
        })
        .collect();
    out.sort_by(|a, b| a.partial_cmp(b).unwrap());
    out
}

#[test]
fn cornell_preset_is_the_published_obj() {
    let loaded = load(&cornell_obj()).expect("cornell_box.obj loads");
    assert!(
        loaded.warnings.is_empty(),
        "cornell_box.obj warnings: {:?}",
        loaded.warnings
    );
    let (file, preset) = (loaded.scene, presets::cornell());
    let names = |s: &Scene| {
        s.surfaces
            .iter()
            .map(|x| x.name.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(names(&file), names(&preset));
    assert_eq!(file.materials, preset.materials);
    assert_eq!(file.camera, preset.camera);
    let (a, b) = (canonical(&file), canonical(&preset));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((&x.0, &x.1), (&y.0, &y.1));
        assert_eq!(x.2.len(), y.2.len(), "{x:?} vs {y:?}");
        for (p, q) in x.2.iter().zip(&y.2) {
            // Both parse the same 4-decimal text into f64, so they agree to
            // rounding; 1e-9 mm is the bound.
            let d = (0..3).map(|k| (p[k] - q[k]).abs()).fold(0.0, f64::max);
            assert!(d <= 1e-9, "{x:?} vs {y:?}");
        }
    }
    // Same winding too: every patch's normal agrees with the preset's.
    for (p, q) in file.patches.iter().zip(&preset.patches) {
        assert!((p.polygon.normal() - q.polygon.normal()).length() < 1e-12);
    }
}

#[test]
fn cornell_emitted_power_is_pi_le_a() {
    let s = summarize(&presets::cornell());
    // E = π·Le on the 130 × 105 mm light; Le = (17, 12, 4).
    let a = 130.0 * 105.0;
    for (c, le) in [17.0, 12.0, 4.0].into_iter().enumerate() {
        let expected = PI * le * a;
        assert!(
            (s.emitted_power[c] - expected).abs() <= 1e-12 * expected,
            "channel {c}: {} vs {expected}",
            s.emitted_power[c]
        );
    }
    assert_eq!((s.polygons, s.triangles, s.quads), (20, 2, 18));
    assert_eq!(s.emitters.len(), 1);
    assert_eq!(s.emitters[0].surface, "light");
    assert_eq!(s.bbox.min, [0.0, 0.0, 0.0]);
    assert_eq!(s.bbox.max, [556.0, 548.8, 559.2]);
}

// ---------------------------------------------------------------- OBJ loading

#[test]
fn obj_polygons_quads_stay_others_are_triangulated() {
    let l = load(&data("polygons.obj")).expect("polygons.obj loads");
    assert!(l.warnings.is_empty(), "{:?}", l.warnings);
    let s = &l.scene;
    let by = |name: &str| -> Vec<Polygon> {
        let i = s.surface_index(name).unwrap();
        s.patches
            .iter()
            .filter(|p| p.surface == i)
            .map(|p| p.polygon)
            .collect()
    };
    // Areas by the shoelace formula of each planar outline.
    for (name, n, quads, area) in [
        ("quad", 1, 1, 2.0),
        ("pentagon", 3, 0, 5.0),
        ("dart", 2, 0, 1.5),
        ("ell", 4, 0, 3.0),
    ] {
        let ps = by(name);
        assert_eq!(ps.len(), n, "{name}: {ps:?}");
        assert_eq!(ps.iter().filter(|p| p.is_quad()).count(), quads, "{name}");
        let a: Real = ps.iter().map(|p| p.area()).sum();
        assert!((a - area).abs() < 1e-12, "{name}: area {a} vs {area}");
        for p in &ps {
            // Triangulation keeps the winding: every piece faces +z.
            assert!((p.normal() - Vec3::Z).length() < 1e-12, "{name}: {p:?}");
        }
    }
    assert_eq!(s.material_of(0).name, "lamp");
    assert_eq!(s.materials[0].name, "grey");
    assert_eq!(s.materials[0].reflectance, Rgb::splat(0.5));
    assert_eq!(s.camera, None);
}

#[test]
fn non_planar_quad_is_split_with_a_warning_naming_it() {
    let file = data("twisted.obj");
    let l = load(&file).expect("twisted.obj loads");
    assert_eq!(l.warnings.len(), 1, "{:?}", l.warnings);
    let w = &l.warnings[0];
    assert!(
        matches!(&w.kind, SceneWarningKind::NonPlanarQuad { face: 2, surface, .. } if surface == "twisted"),
        "{w:?}"
    );
    assert_names_line(w, &file, line_of(&file, "f 5 6 7 8"));
    assert!(w.to_string().contains("face 2"), "{w}");
    let s = &l.scene;
    let t = s.surface_index("twisted").unwrap();
    let tris: Vec<_> = s.patches.iter().filter(|p| p.surface == t).collect();
    assert_eq!(tris.len(), 2);
    assert!(tris.iter().all(|p| p.polygon.is_triangle()));
}

#[test]
fn zero_area_face_is_dropped_with_a_warning() {
    let file = data("zero_area.obj");
    let l = load(&file).expect("zero_area.obj loads");
    assert_eq!(l.scene.patches.len(), 1);
    assert_eq!(l.warnings.len(), 1, "{:?}", l.warnings);
    let w = &l.warnings[0];
    assert!(
        matches!(&w.kind, SceneWarningKind::ZeroArea { face: 2, vertices, .. } if vertices == &[3, 3, 7]),
        "{w:?}"
    );
    assert_names_line(w, &file, line_of(&file, "f 3 3 7"));
    assert!(w.to_string().contains("vertices 3, 3, 7"), "{w}");
}

#[test]
fn only_zero_area_faces_is_an_error() {
    let e = expect_error("all_zero_area.obj");
    assert!(
        matches!(e.kind, SceneErrorKind::NothingLeft { dropped: 2 }),
        "{e:?}"
    );
    assert!(e.to_string().contains("all_zero_area.obj"), "{e}");
}

#[test]
fn missing_files_are_errors() {
    let e = expect_error("does_not_exist.obj");
    assert!(matches!(e.kind, SceneErrorKind::MissingObj { .. }), "{e:?}");
    assert!(e.to_string().contains("does_not_exist.obj"), "{e}");

    let file = data("missing_mtl.obj");
    let e = expect_error("missing_mtl.obj");
    assert!(
        matches!(&e.kind, SceneErrorKind::MissingMtl { mtl, .. } if mtl.ends_with("nowhere.mtl")),
        "{e:?}"
    );
    assert_names_line(&e, &file, line_of(&file, "mtllib"));
}

#[test]
fn parse_errors_name_the_line() {
    for (name, text) in [("bad_number.obj", "v 1 abc 0"), ("short_kd.mtl", "Kd 0.5")] {
        let obj = data(&name.replace(".mtl", ".obj"));
        let e = match load(&obj) {
            Err(e) => e,
            Ok(_) => panic!("{name} loaded"),
        };
        assert!(matches!(e.kind, SceneErrorKind::Parse { .. }), "{e:?}");
        let file = data(name);
        assert_names_line(&e, &file, line_of(&file, text));
    }
}

#[test]
fn bad_index_names_face_and_line() {
    let file = data("bad_index.obj");
    let e = expect_error("bad_index.obj");
    assert!(
        matches!(
            e.kind,
            SceneErrorKind::BadIndex {
                face: 2,
                index: 9,
                count: 4
            }
        ),
        "{e:?}"
    );
    assert_names_line(&e, &file, line_of(&file, "f 1 3 9"));
    assert!(e.to_string().contains("face 2"), "{e}");
}

#[test]
fn no_faces_is_an_error() {
    let e = expect_error("no_faces.obj");
    assert_eq!(e.kind, SceneErrorKind::NoFaces);
    assert!(e.to_string().contains("no_faces.obj"), "{e}");
}

#[test]
fn non_finite_coordinates_are_errors() {
    for (name, text, vertex) in [
        ("nan_vertex.obj", "v nan", "vertex 2"),
        ("inf_vertex.obj", "v 1 inf", "vertex 3"),
    ] {
        let file = data(name);
        let e = expect_error(name);
        assert!(
            matches!(&e.kind, SceneErrorKind::NonFinite { what, .. } if what == vertex),
            "{e:?}"
        );
        assert_names_line(&e, &file, line_of(&file, text));
    }
}

#[test]
fn reflectance_of_one_is_an_error_naming_the_mtl_line() {
    let mtl = data("bright.mtl");
    let e = expect_error("bright.obj");
    assert!(
        matches!(&e.kind, SceneErrorKind::Reflectance { material, channel: 0, value }
            if material == "white" && *value == 1.0),
        "{e:?}"
    );
    assert_names_line(&e, &mtl, line_of(&mtl, "Kd"));
    assert!(e.to_string().contains("diverges"), "{e}");
}

#[test]
fn negative_emission_is_an_error_naming_the_mtl_line() {
    let mtl = data("negative_le.mtl");
    let e = expect_error("negative_le.obj");
    assert!(
        matches!(&e.kind, SceneErrorKind::Emission { channel: 2, value, .. } if *value == -2.0),
        "{e:?}"
    );
    assert_names_line(&e, &mtl, line_of(&mtl, "Ke"));
}

#[test]
fn missing_material_uses_the_default_with_a_warning() {
    let file = data("missing_material.obj");
    let l = load(&file).expect("missing_material.obj loads");
    assert_eq!(l.warnings.len(), 1, "{:?}", l.warnings);
    let w = &l.warnings[0];
    assert!(
        matches!(&w.kind, SceneWarningKind::MissingMaterial { face: 2, material, .. } if material == "nosuch"),
        "{w:?}"
    );
    assert_names_line(w, &file, line_of(&file, "f 4 5 6"));
    let s = &l.scene;
    let wall = s
        .patches
        .iter()
        .find(|p| s.surfaces[p.surface as usize].name == "wall");
    let m = &s.materials[wall.unwrap().material as usize];
    assert_eq!(m, &scene::validate::default_material());
    assert_eq!(m.reflectance, Rgb::splat(0.5));
}

#[test]
fn no_emitter_is_a_warning() {
    let l = load(&data("no_emitter.obj")).expect("no_emitter.obj loads");
    assert_eq!(l.warnings.len(), 1, "{:?}", l.warnings);
    assert_eq!(l.warnings[0].kind, SceneWarningKind::NoEmitter);
}

#[test]
fn self_intersecting_face_is_an_error() {
    let file = data("self_intersecting.obj");
    let e = expect_error("self_intersecting.obj");
    assert!(
        matches!(e.kind, SceneErrorKind::SelfIntersecting { face: 1, .. }),
        "{e:?}"
    );
    assert_names_line(&e, &file, line_of(&file, "f 1 2 3 4"));
}

// ---------------------------------------------------------------- presets

#[test]
fn presets_pass_through_validation() {
    let e = scene::load(&SceneSpec::Furnace(presets::FurnaceParams {
        reflectance: 1.0,
        ..Default::default()
    }))
    .unwrap_err();
    assert!(
        matches!(e.kind, SceneErrorKind::Reflectance { .. }),
        "{e:?}"
    );
    let e = scene::load(&SceneSpec::Plates(presets::PlatesParams {
        distance: 0.0,
        ..Default::default()
    }))
    .unwrap_err();
    assert!(
        matches!(
            e.kind,
            SceneErrorKind::BadParameter {
                name: "distance",
                ..
            }
        ),
        "{e:?}"
    );
    let e = scene::load(&SceneSpec::Office(OfficeParams {
        polygons: 10,
        seed: 0,
    }))
    .unwrap_err();
    assert!(
        matches!(
            e.kind,
            SceneErrorKind::BadParameter {
                name: "polygons",
                ..
            }
        ),
        "{e:?}"
    );
    for word in SceneSpec::PRESETS {
        let l = scene::load(&word.parse().unwrap()).unwrap();
        assert!(l.warnings.is_empty(), "{word}: {:?}", l.warnings);
        assert_eq!(l.scene.name, word);
    }
}

#[test]
fn office_polygon_count_is_within_ten_percent() {
    for target in [100, 1000, 10_000] {
        let s = presets::office(OfficeParams {
            polygons: target,
            seed: 0,
        });
        let n = s.patches.len();
        assert!(
            n.abs_diff(target) as f64 <= 0.1 * target as f64,
            "requested {target}, got {n}"
        );
    }
}

#[test]
fn office_is_a_closed_valid_room() {
    let params = OfficeParams {
        polygons: 1000,
        seed: 7,
    };
    // The generator's own polygons, before loading splits any along near faces.
    let opts = LoadOptions {
        split_near_faces: false,
    };
    let l = scene::load_with(&SceneSpec::Office(params), &opts).expect("office loads");
    assert!(l.warnings.is_empty(), "{:?}", l.warnings);
    let s = &l.scene;
    let bb = s.bbox();
    let (w, h, d) = (bb.max.x, bb.max.y, bb.max.z);
    assert_eq!(bb.min, Vec3::ZERO);
    let room: Vec<_> = ["floor", "ceiling", "lights", "walls"]
        .iter()
        .map(|n| s.surface_index(n).unwrap())
        .collect();
    let center = bb.center();
    let mut room_area = 0.0;
    for p in &s.patches {
        let poly = &p.polygon;
        // Every polygon is a planar convex quad, as the generator promises.
        assert!(poly.is_quad() && poly.is_convex(), "{poly:?}");
        assert!(poly.planarity_error() <= 1e-12, "{poly:?}");
        if room.contains(&p.surface) {
            room_area += poly.area();
            // The shell lies on the bounding box and faces inward.
            let c = poly.centroid();
            let on_face = [c.x, c.y, c.z]
                .iter()
                .zip([w, h, d])
                .any(|(&x, m)| x.abs() < 1e-9 || (x - m).abs() < 1e-9);
            assert!(on_face, "{poly:?}");
            assert!(poly.normal().dot(center - c) > 0.0, "{poly:?}");
        } else {
            // Furniture stands inside the room, on or above the floor, clear of
            // the walls and the ceiling.
            for v in poly.vertices() {
                assert!(v.x > 0.0 && v.x < w && v.z > 0.0 && v.z < d, "{poly:?}");
                assert!(v.y >= 0.0 && v.y < h, "{poly:?}");
            }
        }
    }
    // The shell covers the box exactly: 2(WD + WH + DH). Tiles are summed,
    // so rounding of ~10³ terms of ~1 m² each: 1e-9 relative is ample.
    let shell = 2.0 * (w * d + w * h + d * h);
    assert!(
        (room_area - shell).abs() <= 1e-9 * shell,
        "shell area {room_area} vs {shell}"
    );
    // Closed surfaces have zero total vector area: the room, every desk top,
    // seat and back (six faces) and every leg (four sides, opposite pairs).
    let vector_area: Vec3 = s
        .patches
        .iter()
        .map(|p| p.polygon.normal() * p.polygon.area())
        .sum();
    assert!(
        vector_area.length() <= 1e-9 * s.total_area(),
        "Σ n·A = {vector_area} over area {}",
        s.total_area()
    );
    // Every material is physical and some of the ceiling emits.
    assert!(
        s.materials
            .iter()
            .all(|m| m.reflectance.max_channel() < 1.0)
    );
    assert!(s.emitters().count() > 0);
    assert!(s.emitted_power().min_channel() > 0.0);
    for name in ["floor", "walls", "ceiling", "desks", "chairs", "lights"] {
        assert!(s.surface_index(name).is_some(), "no surface {name}");
    }
}

#[test]
fn office_is_deterministic_for_a_seed() {
    let p = OfficeParams {
        polygons: 2000,
        seed: 1,
    };
    assert_eq!(presets::office(p), presets::office(p));
    let q = presets::office(OfficeParams { seed: 2, ..p });
    assert_eq!(q.patches.len(), presets::office(p).patches.len());
    assert_ne!(q, presets::office(p));
}

// ---------------------------------------------------------------- radiosity info

fn radiosity(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_radiosity"))
        .args(args)
        .output()
        .expect("the radiosity binary runs")
}

#[test]
fn info_json_reports_counts_area_and_power() {
    let out = radiosity(&["info", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["scene"], "cornell");
    assert_eq!(v["polygons"], 20);
    assert_eq!(v["triangles"], 2);
    assert_eq!(v["quads"], 18);
    assert_eq!(v["surfaces"].as_array().unwrap().len(), 16);
    assert_eq!(v["surfaces"][2]["name"], "light");
    assert_eq!(v["surfaces"][2]["materials"][0], "light");
    assert_eq!(v["bbox"]["max"][0], 556.0);
    let total: f64 = PUBLISHED
        .iter()
        .flat_map(|(_, f)| f.iter())
        .map(|f| fan_area(f))
        .sum();
    assert!(close(v["total_area"].as_f64().unwrap(), total), "{v}");
    let power = v["emitted_power"][0].as_f64().unwrap();
    let expected = PI * 17.0 * 130.0 * 105.0;
    assert!(
        (power - expected).abs() <= 1e-12 * expected,
        "{power} vs {expected}"
    );
    assert_eq!(v["emitters"][0]["surface"], "light");
}

#[test]
fn info_prints_warnings_and_refuses_bad_input() {
    let zero = data("zero_area.obj");
    let out = radiosity(&["info", zero.to_str().unwrap()]);
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    let line = line_of(&zero, "f 3 3 7");
    assert!(
        err.starts_with(&format!("warning: {}:{line}: ", zero.display())),
        "{err}"
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("polygons   1 (0 triangles, 1 quads)"),
        "{text}"
    );

    for (args, needle) in [
        (&["info", "furnace", "--rho", "1"][..], "diverges"),
        (
            &["info", "cornell", "--polygons", "500"][..],
            "--polygons applies to the office preset only",
        ),
        (&["info", "kitchen"][..], "unknown scene `kitchen`"),
        (
            &["info", "office", "--polygons", "5"][..],
            "polygons = 5 is out of range",
        ),
    ] {
        let out = radiosity(args);
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn info_applies_preset_parameters() {
    let out = radiosity(&[
        "info", "furnace", "--side", "2", "--rho", "0.3", "--le", "2", "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // Six faces of 2 × 2 emitting Le = 2: power π·2·24.
    assert!(
        (v["total_area"].as_f64().unwrap() - 24.0).abs() < 1e-12,
        "{v}"
    );
    let p = v["emitted_power"][1].as_f64().unwrap();
    assert!((p - PI * 2.0 * 24.0).abs() < 1e-12 * p, "{p}");
    assert_eq!(v["materials"][0]["reflectance"][2], 0.3);
    let out = radiosity(&[
        "info",
        "office",
        "--polygons",
        "300",
        "--scene-seed",
        "4",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let n = v["polygons"].as_u64().unwrap();
    assert!(n.abs_diff(300) <= 30, "{n}");
}

#[test]
fn planarity_tolerance_splits_the_published_red_wall_only() {
    let file = data("red_wall.obj");
    let l = load(&file).expect("red_wall.obj loads");
    assert_eq!(l.warnings.len(), 1, "{:?}", l.warnings);
    let w = &l.warnings[0];
    // The published quad is 1.6 mm off the plane through its first vertex on a
    // 559 mm edge (2.9·10⁻³ relative, tolerance 10⁻⁴).
    assert!(
        matches!(&w.kind, SceneWarningKind::NonPlanarQuad { face: 1, deviation, tolerance, .. }
            if (deviation / tolerance - 28.6).abs() < 0.1),
        "{w:?}"
    );
    assert_names_line(w, &file, line_of(&file, "f 1 2 3 4"));
    let s = &l.scene;
    let flat = s.surface_index("nearly_flat").unwrap();
    let kept: Vec<_> = s.patches.iter().filter(|p| p.surface == flat).collect();
    assert_eq!(kept.len(), 1);
    assert!(kept[0].polygon.is_quad());
}

#[test]
fn malformed_files_give_errors_never_panics() {
    // Seeded random OBJ and MTL texts: mostly valid vertices, faces and
    // materials with broken lines mixed in. Every load must return (a scene
    // or a typed error naming the file), never panic.
    use radiosity::geometry::Rng;
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Rng::new(11);
    let mut pick = |n: usize| rng.below(n as u32) as usize;
    let coords = ["0", "1", "2", "0.5", "-1", "1e-12"];
    let broken = [
        "v 1 abc 0",
        "v nan 0 0",
        "v 1 2",
        "v 1 2 3 0",
        "f 1",
        "f 1 2 99",
        "f 0 1 2",
        "f 1/1/1/1 2 3",
        "vt 1",
        "vn 0 1",
        "usemtl",
        "mtllib",
        " usemtl m",
        "f -1 -2 -3",
        "o",
        "g  spaced name ",
        "l 1 2",
        "p 1",
        "s off",
        "f 1 1 1",
        "f 1 2 3 4 5 6 7",
    ];
    let values = ["0", "0.5", "0.99", "1", "-1", "nan", "2", "0.2"];
    let mut ok = 0;
    for case in 0..200 {
        let mut obj = String::new();
        if pick(5) > 0 {
            obj.push_str("mtllib m.mtl\n");
        }
        let nv = 3 + pick(6);
        for _ in 0..nv {
            obj.push_str(&format!(
                "v {} {} {}\n",
                coords[pick(6)],
                coords[pick(6)],
                coords[pick(6)]
            ));
        }
        for _ in 0..1 + pick(8) {
            match pick(10) {
                0 => obj.push_str(broken[pick(broken.len())]),
                1 => obj.push_str(["usemtl m", "usemtl other", "o a", "g b"][pick(4)]),
                _ => {
                    obj.push('f');
                    for _ in 0..3 + pick(4) {
                        obj.push_str(&format!(" {}", 1 + pick(nv)));
                    }
                }
            }
            obj.push('\n');
        }
        let mut mtl = String::from("newmtl m\n");
        for key in ["Kd", "Ke"] {
            match pick(8) {
                0 => mtl.push_str(&format!("{key} 0.5\n")),
                1 => {}
                _ => mtl.push_str(&format!(
                    "{key} {} {} {}\n",
                    values[pick(8)],
                    values[pick(8)],
                    values[pick(8)]
                )),
            }
        }
        if pick(6) == 0 {
            mtl.push_str(["illum x\n", "Ns\n", "map_Kd\n", "newmtl\n", "d 0.5\n"][pick(5)]);
        }
        let path = dir.path().join(format!("case{case}.obj"));
        std::fs::write(&path, &obj).unwrap();
        std::fs::write(dir.path().join("m.mtl"), &mtl).unwrap();
        let result = std::panic::catch_unwind(|| load(&path));
        let Ok(result) = result else {
            panic!("panicked on\n{obj}\n--- m.mtl\n{mtl}");
        };
        match result {
            Ok(l) => {
                ok += 1;
                assert!(!l.scene.patches.is_empty());
            }
            Err(e) => assert!(e.path.is_some(), "{e}"),
        }
    }
    // The mix must exercise both outcomes (seeded, so this is fixed).
    assert!(ok > 10 && ok < 190, "{ok} of 200 loaded");
}

/// A wall (4 × 2.7 at z = 0, facing +z) with one more face `q` in front of it,
/// each its own surface.
fn wall_and(q: Polygon) -> Scene {
    let wall = Polygon::quad(
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(4.0, 0.0, 0.0),
        Vec3::new(4.0, 2.7, 0.0),
        Vec3::new(0.0, 2.7, 0.0),
    );
    Scene {
        name: "wall".into(),
        patches: vec![
            Patch {
                polygon: wall,
                material: 0,
                surface: 0,
            },
            Patch {
                polygon: q,
                material: 1,
                surface: 1,
            },
        ],
        materials: vec![
            Material::diffuse("wall", Rgb::splat(0.7)),
            Material::diffuse("cabinet", Rgb::splat(0.5)),
        ],
        surfaces: vec![
            Surface {
                name: "wall".into(),
            },
            Surface {
                name: "cabinet_back".into(),
            },
        ],
        camera: None,
    }
}

/// An x0..x1 × y0..y1 rectangle at depth z facing −z (towards the wall) or +z.
fn rect_at(x0: Real, x1: Real, y0: Real, y1: Real, z: Real, towards_wall: bool) -> Polygon {
    let q = Polygon::quad(
        Vec3::new(x0, y0, z),
        Vec3::new(x1, y0, z),
        Vec3::new(x1, y1, z),
        Vec3::new(x0, y1, z),
    );
    if towards_wall { q.flipped() } else { q }
}

#[test]
fn a_wall_is_split_along_the_outline_of_a_face_5_cm_in_front_of_it() {
    // A cabinet's back (0.6 × 2.0, 5 cm in front, reach 0.25 · 0.6 = 0.15 m).
    let mut scene = wall_and(rect_at(0.1, 0.7, 0.0, 2.0, 0.05, true));
    let wall = scene.patches[0].polygon;
    assert_eq!(conform::split_along_near_faces(&mut scene), 1);
    let pieces: Vec<&Patch> = scene.patches.iter().filter(|p| p.surface == 0).collect();
    assert!(pieces.len() >= 3, "{} pieces", pieces.len());
    // The pieces tile the wall: same plane and winding, areas summing to the
    // wall's (to rounding), none a sliver, each inside the wall.
    let total: Real = pieces.iter().map(|p| p.polygon.area()).sum();
    assert!((total - wall.area()).abs() < 1e-12 * wall.area(), "{total}");
    for p in &pieces {
        assert!(p.polygon.normal().dot(Vec3::Z) > 1.0 - 1e-12);
        assert!(p.polygon.vertices().iter().all(|v| v.z.abs() < 1e-12));
        assert!(p.polygon.area() > 1e-3, "sliver {:?}", p.polygon);
        assert_eq!(p.material, 0);
        let c = p.polygon.centroid();
        assert!((0.0..=4.0).contains(&c.x) && (0.0..=2.7).contains(&c.y));
    }
    // Exactly the cabinet's shadow is one piece group: the pieces behind it
    // cover its 1.2 m² and no piece straddles its outline.
    let behind: Real = pieces
        .iter()
        .filter(|p| {
            let c = p.polygon.centroid();
            (0.1..0.7).contains(&c.x) && c.y < 2.0
        })
        .map(|p| p.polygon.area())
        .sum();
    assert!((behind - 1.2).abs() < 1e-12, "behind {behind}");
    const TOL: Real = 1e-9;
    for p in &pieces {
        let v = p.polygon.vertices();
        let strictly_in = v
            .iter()
            .any(|v| v.x > 0.1 + TOL && v.x < 0.7 - TOL && v.y < 2.0 - TOL);
        let strictly_out = v
            .iter()
            .any(|v| v.x < 0.1 - TOL || v.x > 0.7 + TOL || v.y > 2.0 + TOL);
        assert!(
            !(strictly_in && strictly_out),
            "a piece straddles the outline: {:?}",
            p.polygon
        );
    }
    // The cabinet's back itself is not split: the wall's outline covers it.
    assert_eq!(scene.patches.iter().filter(|p| p.surface == 1).count(), 1);
}

#[test]
fn faces_far_tilted_behind_coplanar_or_covering_leave_the_wall_whole() {
    let cases = [
        (
            "0.2 m in front (beyond the reach 0.15 m)",
            rect_at(0.1, 0.7, 0.0, 2.0, 0.2, true),
        ),
        ("behind the wall", rect_at(0.1, 0.7, 0.0, 2.0, -0.05, false)),
        (
            "in the wall's plane",
            rect_at(0.1, 0.7, 0.0, 2.0, 0.0, false),
        ),
        (
            "tilted 10°",
            Polygon::quad(
                Vec3::new(0.1, 0.0, 0.05),
                Vec3::new(0.7, 0.0, 0.05 + 0.6 * 0.176),
                Vec3::new(0.7, 2.0, 0.05 + 0.6 * 0.176),
                Vec3::new(0.1, 2.0, 0.05),
            )
            .flipped(),
        ),
        (
            "covering the whole wall",
            rect_at(-1.0, 5.0, -1.0, 4.0, 0.05, true),
        ),
        ("beside the wall", rect_at(5.0, 5.6, 0.0, 2.0, 0.05, true)),
    ];
    for (what, q) in cases {
        let mut scene = wall_and(q);
        let wall = scene.patches[0];
        conform::split_along_near_faces(&mut scene);
        let walls: Vec<&Patch> = scene.patches.iter().filter(|p| p.surface == 0).collect();
        assert_eq!(walls, [&wall], "{what}");
    }
    // The face that covers the wall is itself split along the wall's outline
    // (the wall is 5 cm in front of it, within its reach).
    let mut scene = wall_and(rect_at(-1.0, 5.0, -1.0, 4.0, 0.05, true));
    assert_eq!(conform::split_along_near_faces(&mut scene), 1);
    assert!(scene.patches.iter().filter(|p| p.surface == 1).count() > 1);
}

#[test]
fn loading_splits_near_faces_unless_asked_to_keep_the_patches() {
    // The Cornell box has no face near a parallel one: its 20 patches stay.
    let cornell = scene::load(&SceneSpec::Cornell).unwrap().scene;
    assert_eq!(cornell.patches.len(), 20);
    // gap_cabinet's back wall and left wall are cut along the cabinet.
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("experiments/scenes/gap_cabinet/gap_cabinet.obj");
    let spec = SceneSpec::Obj { path };
    let kept = scene::load_with(
        &spec,
        &LoadOptions {
            split_near_faces: false,
        },
    )
    .unwrap()
    .scene;
    let split = scene::load(&spec).unwrap().scene;
    assert!(split.patches.len() > kept.patches.len());
    // Same surfaces with the same areas.
    assert_eq!(split.surfaces, kept.surfaces);
    let (a, b) = (split.surface_areas(), kept.surface_areas());
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-9 * y.max(1.0), "{x} vs {y}");
    }
}

#[test]
fn a_slab_leaning_on_the_wall_cuts_its_footprint_out_of_it() {
    // The underside of a slab touching the wall (z = 0) along y = 0.5 and
    // rising away from it at 30° (n · n_wall = −cos 30°): the wall is cut along
    // the underside's footprint, 0.6 × (1.2 · cos 30°).
    let (c, s) = (30.0_f64.to_radians().cos(), 30.0_f64.to_radians().sin());
    let underside = Polygon::quad(
        Vec3::new(1.0, 0.5, 0.0),
        Vec3::new(1.0, 0.5 + 1.2 * c, 1.2 * s),
        Vec3::new(1.6, 0.5 + 1.2 * c, 1.2 * s),
        Vec3::new(1.6, 0.5, 0.0),
    );
    assert!(
        underside.normal().dot(Vec3::Z) < -0.26,
        "{:?}",
        underside.normal()
    );
    let mut scene = wall_and(underside);
    assert_eq!(conform::split_along_near_faces(&mut scene), 1);
    let footprint: Real = scene
        .patches
        .iter()
        .filter(|p| p.surface == 0)
        .filter(|p| {
            let m = p.polygon.centroid();
            (1.0..1.6).contains(&m.x) && (0.5..0.5 + 1.2 * c).contains(&m.y)
        })
        .map(|p| p.polygon.area())
        .sum();
    assert!((footprint - 0.6 * 1.2 * c).abs() < 1e-12, "{footprint}");
    // The same face turned to look away from the wall, or standing square on
    // it (a box's side on a floor), closes no wedge.
    let standing = Polygon::quad(
        Vec3::new(1.0, 0.5, 0.0),
        Vec3::new(1.6, 0.5, 0.0),
        Vec3::new(1.6, 0.5, 1.0),
        Vec3::new(1.0, 0.5, 1.0),
    );
    for (what, q) in [
        ("looking away", underside.flipped()),
        ("standing", standing),
    ] {
        let mut scene = wall_and(q);
        assert_eq!(conform::split_along_near_faces(&mut scene), 0, "{what}");
    }
}
