//! Rendering: the furnace seen from inside, the final gather, the path tracer
//! against the closed form, determinism, cameras, image files and comparison metrics.

use radiosity::geometry::Polygon;
use radiosity::math::{PI, Real, Rgb, Vec3};
use radiosity::mesh::{self, MeshOptions, Reconstruction};
use radiosity::progress::Quiet;
use radiosity::render::compare::{CompareOptions, compare_images, compare_surfaces};
use radiosity::render::path_tracer::{PathTracer, PathTracerOptions};
use radiosity::render::{
    CameraError, GatherOptions, Gatherer, HdrImage, MeshRenderer, PinholeCamera, RenderOptions,
    ToneMap,
};
use radiosity::scene::{Camera, Material, Scene, presets};
use radiosity::solution::{Solution, SolvedElement};

/// Every patch split `depth` times uniformly, radiosity `b` everywhere.
fn uniform_solution(scene: &Scene, depth: u32, b: Rgb) -> Solution {
    let mut elements = Vec::new();
    for (i, p) in scene.patches.iter().enumerate() {
        let mut polys: Vec<Polygon> = vec![p.polygon];
        for _ in 0..depth {
            polys = polys.iter().flat_map(|q| q.split4()).collect();
        }
        elements.extend(polys.into_iter().map(|polygon| SolvedElement {
            polygon,
            patch: i as u32,
            radiosity: b,
        }));
    }
    Solution { elements }
}

/// The furnace's exact radiance Le/(1 − ρ) with the default parameters (Le = 1, ρ = 0.5).
const FURNACE_L: Real = 2.0;

#[test]
fn furnace_seen_from_inside_is_uniform_with_no_background() {
    let scene = presets::furnace(Default::default());
    // B = E/(1 − ρ) = π·Le/(1 − ρ) on every element.
    let sol = uniform_solution(&scene, 2, Rgb::splat(PI * FURNACE_L));
    let views = [
        scene.camera.unwrap(),
        // A wide view into a corner sees three faces and their shared edges.
        Camera {
            eye: Vec3::splat(0.5),
            look_at: Vec3::splat(1.0),
            up: Vec3::Y,
            fov_y_degrees: 120.0,
        },
    ];
    for reconstruction in [Reconstruction::Flat, Reconstruction::Smooth] {
        let opts = MeshOptions {
            reconstruction,
            ..Default::default()
        };
        let m = mesh::build(&scene, &sol, &opts).unwrap();
        let renderer = MeshRenderer::new(&m);
        for view in &views {
            let cam = PinholeCamera::new(view, 24, 16).unwrap();
            let r = renderer.render(&cam, &RenderOptions::default());
            assert_eq!(r.background_pixels(), 0, "{reconstruction:?} {view:?}");
            for (i, p) in r.image.pixels.iter().enumerate() {
                for c in p.0 {
                    // Interpolating equal values: rounding only.
                    assert!(
                        (c - FURNACE_L).abs() < 1e-6 * FURNACE_L,
                        "{reconstruction:?} pixel {i}: {p:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn renders_are_identical_on_any_thread_count() {
    let scene = presets::cornell();
    let sol = uniform_solution(&scene, 1, Rgb::new(1.0, 2.0, 3.0));
    let m = mesh::build(&scene, &sol, &MeshOptions::default()).unwrap();
    let cam = PinholeCamera::new(&scene.camera.unwrap(), 16, 16).unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let r = MeshRenderer::new(&m).render(&cam, &RenderOptions::default());
            let p = PathTracer::new(&scene).render(
                &cam,
                &PathTracerOptions {
                    spp: 2,
                    ..Default::default()
                },
            );
            let g = Gatherer::new(&m, &scene).unwrap().render(
                &cam,
                &RenderOptions::default(),
                &GatherOptions::default(),
                &Quiet,
            );
            (r.image, p.image, g.image)
        })
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn path_tracer_matches_the_furnace_within_three_sigma() {
    let scene = presets::furnace(Default::default());
    let pt = PathTracer::new(&scene);
    let cam = PinholeCamera::new(&scene.camera.unwrap(), 8, 8).unwrap();
    let opts = PathTracerOptions {
        spp: 32,
        seed: 1,
        surface_samples: 512,
        ..Default::default()
    };
    let img = pt.render(&cam, &opts);
    assert!(img.coverage.iter().all(|&c| c == 1.0));
    // The image mean and its σ from the per-pixel standard errors (pixels independent).
    let n = img.image.pixels.len() as Real;
    for c in 0..3 {
        let mean = img.image.pixels.iter().map(|p| p[c]).sum::<Real>() / n;
        let sigma = img
            .std_error
            .pixels
            .iter()
            .map(|s| s[c] * s[c])
            .sum::<Real>()
            .sqrt()
            / n;
        // The test must have power: 3σ under 15 % of L, so that a tracer that
        // stopped after the first bounce (L = 1 + ½ = 1.5, 25 % low) fails.
        assert!(sigma > 0.0 && sigma < 0.05 * FURNACE_L, "σ = {sigma}");
        assert!(
            (mean - FURNACE_L).abs() < 3.0 * sigma,
            "channel {c}: {mean} vs {FURNACE_L}, σ {sigma}"
        );
    }
    for s in pt.surface_radiance(&opts) {
        for c in 0..3 {
            let (l, sigma) = (s.radiance[c], s.stderr.unwrap()[c]);
            assert!(
                (l - FURNACE_L).abs() < 3.0 * sigma,
                "{}: {l} vs {FURNACE_L}, σ {sigma}",
                s.name
            );
        }
        assert!((s.area - 1.0).abs() < 1e-12);
    }
}

#[test]
fn path_tracer_is_deterministic_per_seed() {
    let scene = presets::cornell();
    let pt = PathTracer::new(&scene);
    let cam = PinholeCamera::new(&scene.camera.unwrap(), 6, 6).unwrap();
    let opts = |seed| PathTracerOptions {
        spp: 2,
        seed,
        surface_samples: 8,
        ..Default::default()
    };
    assert_eq!(pt.render(&cam, &opts(3)), pt.render(&cam, &opts(3)));
    assert_ne!(
        pt.render(&cam, &opts(3)).image,
        pt.render(&cam, &opts(4)).image
    );
    assert_eq!(pt.surface_radiance(&opts(3)), pt.surface_radiance(&opts(3)));
}

#[test]
fn bad_cameras_are_clear_errors() {
    let good = presets::cornell().camera.unwrap();
    let zero_fov = Camera {
        fov_y_degrees: 0.0,
        ..good
    };
    let e = PinholeCamera::new(&zero_fov, 8, 8).unwrap_err();
    assert_eq!(e, CameraError::Fov(0.0));
    assert!(e.to_string().contains("field of view"), "{e}");
    let same = Camera {
        look_at: good.eye,
        ..good
    };
    let e = PinholeCamera::new(&same, 8, 8).unwrap_err();
    assert!(matches!(e, CameraError::EyeIsLookAt(_)), "{e}");
    assert!(e.to_string().contains("eye and look-at"), "{e}");
    let e = PinholeCamera::new(&good, 0, 8).unwrap_err();
    assert_eq!(e, CameraError::Resolution(0, 8));
    assert!(e.to_string().contains("no pixels"), "{e}");
    let parallel = Camera {
        up: Vec3::Z,
        ..good
    };
    let e = PinholeCamera::new(&parallel, 8, 8).unwrap_err();
    assert!(matches!(e, CameraError::Up { .. }), "{e}");
    assert!(PinholeCamera::new(&good, 8, 8).is_ok());
}

fn test_image() -> HdrImage {
    let mut img = HdrImage::new(5, 3);
    for (i, p) in img.pixels.iter_mut().enumerate() {
        *p = Rgb::new(i as Real * 0.25, 1.0 / (i as Real + 1.0), 20.0 - i as Real);
    }
    img
}

#[test]
fn hdr_images_round_trip_and_png_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let img = test_image();
    for ext in ["pfm", "exr"] {
        let path = dir.path().join(format!("a.{ext}"));
        img.save(&path, &ToneMap::default()).unwrap();
        let back = HdrImage::load(&path).unwrap();
        assert_eq!((back.width, back.height), (5, 3));
        for (a, b) in img.pixels.iter().zip(&back.pixels) {
            // Both formats store f32: exact after rounding to f32.
            assert_eq!(a.0.map(|x| x as f32), b.0.map(|x| x as f32), "{ext}");
        }
    }
    let png = dir.path().join("a.png");
    img.save(&png, &ToneMap { exposure: -1.0 }).unwrap();
    let decoded = image::open(&png).unwrap().to_rgb8();
    assert_eq!(decoded.dimensions(), (5, 3));
    // Pixel 0 is (0, 1, 20) → exposure −1 → (0, 0.5, 10) → sRGB (0, 188, 255).
    assert_eq!(decoded.get_pixel(0, 0).0, [0, 188, 255]);
    let err = img
        .save(&dir.path().join("a.bmp"), &ToneMap::default())
        .unwrap_err();
    assert!(err.to_string().contains("a.bmp"), "{err}");
    let bad = dir.path().join("bad.pfm");
    std::fs::write(&bad, b"PF\n4 4\n-1.0\n1234").unwrap();
    let err = HdrImage::load(&bad).unwrap_err().to_string();
    assert!(
        err.contains("bad.pfm") && err.contains("ends early"),
        "{err}"
    );
}

#[test]
fn image_metrics_measure_known_differences_and_mask_bright_pixels() {
    let reference = HdrImage {
        width: 4,
        height: 4,
        pixels: vec![Rgb::splat(1.0); 16],
    };
    let mut est = reference.clone();
    for p in &mut est.pixels {
        *p = Rgb::splat(1.1);
    }
    let m = compare_images(&est, &reference, &CompareOptions::default()).unwrap();
    assert!((m.rmse - 0.1).abs() < 1e-12 && (m.relative_l1 - 0.1).abs() < 1e-12);
    assert!((m.p99_relative - 0.1).abs() < 1e-12, "{m:?}");
    // A bright corner pixel (an "emitter") in both, wrong in the estimate:
    // masked with its neighbours, the rest is compared.
    let mut r2 = reference.clone();
    r2.pixels[0] = Rgb::splat(100.0);
    let mut e2 = est.clone();
    e2.pixels[0] = Rgb::splat(50.0);
    let opts = CompareOptions {
        mask_above: Some(10.0),
        mask_dilate: 1,
        ..Default::default()
    };
    let m = compare_images(&e2, &r2, &opts).unwrap();
    assert_eq!((m.masked, m.pixels), (4, 12));
    assert!((m.rmse - 0.1).abs() < 1e-12, "{m:?}");
    let unmasked = compare_images(&e2, &r2, &CompareOptions::default()).unwrap();
    assert!(unmasked.rmse > 10.0, "{unmasked:?}");
    let small = HdrImage::new(2, 2);
    assert!(compare_images(&small, &reference, &CompareOptions::default()).is_err());
}

#[test]
fn surface_comparison_matches_by_name() {
    let scene = presets::furnace(Default::default());
    let a = uniform_solution(&scene, 0, Rgb::splat(PI * 2.2)).surface_radiance(&scene);
    let mut b = uniform_solution(&scene, 0, Rgb::splat(PI * 2.0)).surface_radiance(&scene);
    b.reverse();
    let c = compare_surfaces(&a, &b);
    assert_eq!(c.pairs.len(), 6);
    assert!(c.unmatched.is_empty());
    assert!((c.overall - 0.1).abs() < 1e-12 && (c.max_relative - 0.1).abs() < 1e-12);
    assert_eq!(c.pairs[0].name, b[0].name);
}

fn cli(args: &[&str]) -> (bool, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_radiosity"))
        .args(args)
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    (out.status.success(), text)
}

#[test]
fn cli_renders_a_saved_mesh_path_traces_and_compares() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    // The furnace's exact solution saved as PLY, rendered by the CLI with the stored camera.
    let scene = presets::furnace(Default::default());
    let sol = uniform_solution(&scene, 1, Rgb::splat(PI * FURNACE_L));
    mesh::save_solution_ply(
        &scene,
        &sol,
        std::path::Path::new(&p("f.ply")),
        &Default::default(),
    )
    .unwrap();
    let (ok, text) = cli(&[
        "render",
        &p("f.ply"),
        "--size",
        "8x6",
        "--aa",
        "2",
        "--out",
        &p("f.pfm"),
    ]);
    assert!(ok, "{text}");
    let img = HdrImage::load(std::path::Path::new(&p("f.pfm"))).unwrap();
    assert_eq!((img.width, img.height), (8, 6));
    assert!(
        img.pixels.iter().all(|c| (c.r() - FURNACE_L).abs() < 1e-6),
        "{img:?}"
    );
    // The final gather reloads the scene the header names: exact too.
    let (ok, text) = cli(&[
        "render",
        &p("f.ply"),
        "--gather",
        "--size",
        "8x6",
        "--aa",
        "1",
        "--out",
        &p("g.pfm"),
    ]);
    assert!(ok, "{text}");
    let img = HdrImage::load(std::path::Path::new(&p("g.pfm"))).unwrap();
    assert!(
        img.pixels.iter().all(|c| (c.r() - FURNACE_L).abs() < 1e-9),
        "{img:?}"
    );
    // A mesh of another scene is refused, naming the fix.
    let (ok, text) = cli(&[
        "render",
        &p("f.ply"),
        "--gather",
        "--scene",
        "cornell",
        "--out",
        &p("x.pfm"),
    ]);
    assert!(!ok && text.contains("pass the scene"), "{text}");
    // The path-traced reference, image and JSON, compared with the exact
    // answer: the render above (L = 2 in every pixel) and a list of the six
    // faces at L = 2.
    let (ok, text) = cli(&[
        "reference",
        "furnace",
        "--spp",
        "16",
        "--size",
        "8x6",
        "--surface-samples",
        "256",
        "--out",
        &p("r.pfm"),
        "--json",
        &p("r.json"),
    ]);
    assert!(ok, "{text}");
    let exact: Vec<_> = scene
        .surfaces
        .iter()
        .map(|s| {
            let l = [FURNACE_L; 3];
            serde_json::json!({ "name": s.name, "area": 1.0, "radiance": l })
        })
        .collect();
    std::fs::write(p("exact.json"), serde_json::to_vec(&exact).unwrap()).unwrap();
    let record: radiosity::output::RunRecord =
        serde_json::from_slice(&std::fs::read(p("r.json")).unwrap()).unwrap();
    assert_eq!(record.surfaces.len(), 6);
    let (ok, text) = cli(&["compare", &p("r.json"), &p("exact.json")]);
    assert!(ok, "{text}");
    let mut worst: Real = 0.0;
    for s in &record.surfaces {
        let sigma = s.stderr.expect("the path tracer's standard errors");
        for c in 0..3 {
            // The tracer is unbiased: within 4σ of the closed form on each of
            // 18 values (two-sided Bonferroni at 1 % is 3.45σ).
            assert!(
                (s.radiance[c] - FURNACE_L).abs() <= 4.0 * sigma[c],
                "{}: L = {} ± {} vs {FURNACE_L}",
                s.name,
                s.radiance[c],
                sigma[c]
            );
        }
        // The CLI's row: max over channels of |L − 2| / 2, printed to 0.01 %.
        let rel = (0..3)
            .map(|c| (s.radiance[c] - FURNACE_L).abs() / FURNACE_L)
            .fold(0.0, Real::max);
        worst = worst.max(rel);
        let row = text
            .lines()
            .find(|l| l.split_whitespace().next() == Some(s.name.as_str()))
            .unwrap_or_else(|| panic!("no row for {} in\n{text}", s.name));
        let printed: Real = row
            .split_whitespace()
            .last()
            .and_then(|w| w.strip_suffix('%'))
            .and_then(|w| w.parse().ok())
            .unwrap_or_else(|| panic!("no error in {row:?}"));
        assert!(
            (printed - 100.0 * rel).abs() <= 0.005 + 1e-9,
            "{row:?} vs {rel}"
        );
    }
    assert!(
        text.contains(&format!("worst surface: {:.3}%", 100.0 * worst)),
        "{text}"
    );
    // Images: the CLI's RMSE is √(mean over pixels and channels of (a − b)²)
    // of the two files, printed to 5 decimals, against a reference mean of 2.
    let (ok, text) = cli(&["compare", &p("r.pfm"), &p("f.pfm")]);
    assert!(ok, "{text}");
    let traced = HdrImage::load(std::path::Path::new(&p("r.pfm"))).unwrap();
    let values: Vec<Real> = traced.pixels.iter().flat_map(|p| p.0).collect();
    let n = values.len() as Real;
    let rmse = (values.iter().map(|v| (v - FURNACE_L).powi(2)).sum::<Real>() / n).sqrt();
    assert!(
        text.contains(&format!("RMSE {rmse:.5} (reference mean {FURNACE_L:.5})")),
        "RMSE {rmse:.5} in {text}"
    );
    // And the traced image is the furnace's: its mean within 4 standard errors
    // of L = 2, the standard error from the spread of its 48 pixels' channel
    // sums (pixels are independent; a pixel's channels are not).
    let sums: Vec<Real> = traced.pixels.iter().map(|p| p.sum() / 3.0).collect();
    let m = sums.len() as Real;
    let mean = sums.iter().sum::<Real>() / m;
    let se = (sums.iter().map(|x| (x - mean).powi(2)).sum::<Real>() / (m - 1.0) / m).sqrt();
    assert!(
        (mean - FURNACE_L).abs() <= 4.0 * se,
        "traced mean {mean} ± {se} vs {FURNACE_L}"
    );
    // A bad camera and an unreadable file fail with their reason.
    let (ok, text) = cli(&["render", &p("f.ply"), "--fov", "0", "--out", &p("x.png")]);
    assert!(!ok && text.contains("field of view"), "{text}");
    let (ok, text) = cli(&["render", &p("missing.ply"), "--out", &p("x.png")]);
    assert!(!ok && text.contains("missing.ply"), "{text}");
}

#[test]
fn final_gather_of_the_furnace_is_exact_at_every_pixel() {
    // Every face emits Le = 1 with ρ = 0.5. The direct term is Le·ΣF over the
    // other five faces, 1 at every point of a closed cube (exact form
    // factors, nothing occludes); the gather rays read the reflected
    // L − Le = 1 wherever they land. So L = Le + ρ(1 + 1) = 2 with no noise:
    // only rounding remains.
    let scene = presets::furnace(Default::default());
    let sol = uniform_solution(&scene, 2, Rgb::splat(PI * FURNACE_L));
    let m = mesh::build(&scene, &sol, &MeshOptions::default()).unwrap();
    let gatherer = Gatherer::new(&m, &scene).unwrap();
    let corner = Camera {
        eye: Vec3::splat(0.5),
        look_at: Vec3::splat(1.0),
        up: Vec3::Y,
        fov_y_degrees: 120.0,
    };
    for view in [scene.camera.unwrap(), corner] {
        let cam = PinholeCamera::new(&view, 24, 16).unwrap();
        let opts = RenderOptions {
            aa: 2,
            ..Default::default()
        };
        let r = gatherer.render(&cam, &opts, &GatherOptions::default(), &Quiet);
        assert_eq!(r.background_pixels(), 0);
        for (i, p) in r.image.pixels.iter().enumerate() {
            for c in p.0 {
                assert!((c - FURNACE_L).abs() < 1e-9, "pixel {i}: {p:?}");
            }
        }
    }
}

#[test]
fn final_gather_refuses_a_mesh_of_another_scene() {
    let cornell = presets::cornell();
    let sol = uniform_solution(&cornell, 0, Rgb::splat(1.0));
    let m = mesh::build(&cornell, &sol, &MeshOptions::default()).unwrap();
    let furnace = presets::furnace(Default::default());
    let err = Gatherer::new(&m, &furnace).err().expect("a mismatch");
    let text = err.to_string();
    assert!(
        text.contains("does not belong to scene") && text.contains("pass the scene"),
        "{text}"
    );
}

#[test]
fn final_gather_of_the_cornell_box_beats_the_mesh_image_against_mitsuba() {
    // The gather computes the direct light exactly at each pixel (sharp
    // shadows, no reconstruction error), so what it adds to the reference's
    // error beyond its own Monte Carlo noise is the indirect term's, a part
    // of the mesh image's. Its noise is measured, from two seeds: the
    // difference of two independent renders has √2 times one's noise.
    use radiosity::experiment::cell::ReferenceImage;
    use radiosity::render::compare::{IMAGE_BIN, binned_relative_rmse};
    let scene = presets::cornell();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let reference = ReferenceImage::load(&scene, &dir.join("cornell_mitsuba.exr")).unwrap();
    let run = radiosity::hierarchy::run(&scene, &Default::default()).unwrap();
    let m = mesh::build(&scene, &run.solution, &MeshOptions::default()).unwrap();
    let cam = &reference.camera;
    let err = |img: &HdrImage, against: &HdrImage| {
        binned_relative_rmse(img, against, IMAGE_BIN, Some(&reference.excluded)).unwrap()
    };
    let mesh_image = MeshRenderer::new(&m).render(cam, &RenderOptions::default());
    let mesh_err = err(&mesh_image.image, &reference.image);
    let gatherer = Gatherer::new(&m, &scene).unwrap();
    let gather = |seed| {
        let opts = RenderOptions {
            aa: 2,
            seed,
            ..Default::default()
        };
        gatherer
            .render(cam, &opts, &GatherOptions::default(), &Quiet)
            .image
    };
    let (a, b) = (gather(0), gather(1));
    let noise = err(&a, &b) / 2f64.sqrt();
    let gather_err = err(&a, &reference.image);
    let beyond_noise = (gather_err * gather_err - noise * noise).max(0.0).sqrt();
    assert!(
        beyond_noise < mesh_err,
        "gather {gather_err:.4} (noise {noise:.4}, beyond it {beyond_noise:.4}) against the mesh image's {mesh_err:.4}"
    );
    eprintln!(
        "gather {gather_err:.4} (noise {noise:.4}, beyond {beyond_noise:.4}); mesh {mesh_err:.4}"
    );
}

#[test]
fn cli_compare_prints_the_binned_masked_image_error() {
    // The Cornell box's Mitsuba image against itself 10 % brighter: every
    // bin is off by exactly 10 %, whatever is left out. With --scene the
    // bins left out are the emitter's and their neighbours', as the
    // experiments count them (compare::emitter_pixels, compare::bin_mask),
    // and with --stderr the noise is compare::binned_noise over the same bins.
    let dir = tempfile::tempdir().unwrap();
    let data = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let reference_path = data.join("cornell_mitsuba.exr");
    let stderr_path = data.join("cornell_mitsuba_stderr.exr");
    let reference = HdrImage::load(&reference_path).unwrap();
    let mut brighter = reference.clone();
    for p in &mut brighter.pixels {
        *p *= 1.1;
    }
    let a = dir.path().join("brighter.exr");
    brighter
        .save(&a, &radiosity::render::ToneMap::default())
        .unwrap();
    let obj = data.join("cornell_box.obj");
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let (ok, text) = cli(&[
        "compare",
        &s(&a),
        &s(&reference_path),
        "--scene",
        &s(&obj),
        "--stderr",
        &s(&stderr_path),
    ]);
    assert!(ok, "{text}");
    let scene = radiosity::scene::load(&obj.to_str().unwrap().parse().unwrap())
        .unwrap()
        .scene;
    let camera = radiosity::render::PinholeCamera::new(
        &scene.camera.unwrap(),
        reference.width,
        reference.height,
    )
    .unwrap();
    use radiosity::render::compare;
    let emitters = compare::emitter_pixels(&scene, &camera);
    let excluded = compare::bin_mask(&emitters, reference.width, reference.height, 4, 1);
    let left_out = excluded.iter().filter(|&&x| x).count();
    assert!(left_out > 0, "the light is in view");
    let bins = reference.width.div_ceil(4) * reference.height.div_ceil(4);
    let stderr = HdrImage::load(&stderr_path).unwrap();
    let noise = compare::binned_noise(&reference, &stderr, 4, Some(&excluded)).unwrap();
    let want = format!(
        "binned relative RMSE (4 × 4-pixel bins, {left_out} of {bins} left out): 10.000% (reference noise {:.3}%)",
        100.0 * noise
    );
    assert!(text.contains(&want), "{want}\nnot in\n{text}");
    // In the furnace every face emits: no bin is left, and the error says so.
    let (ok, text) = cli(&["compare", &s(&a), &s(&reference_path), "--scene", "furnace"]);
    assert!(!ok && text.contains("nothing is left to compare"), "{text}");
}

/// The form factor from a point to a parallel rectangle whose corner lies
/// straight above it, sides `a` and `b` at height `h` (Howell's catalogue,
/// B-3): with X = a/h and Y = b/h,
/// F = [X/√(1+X²)·atan(Y/√(1+X²)) + Y/√(1+Y²)·atan(X/√(1+Y²))] / (2π).
/// Signed sides give the signed share, so four corners superpose to any
/// rectangle parallel to the point's plane.
fn corner_rectangle_factor(a: Real, b: Real, h: Real) -> Real {
    let (x, y) = (a.abs() / h, b.abs() / h);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    let f = (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI);
    f * a.signum() * b.signum()
}

/// The form factor from the floor point (px, 0, pz) to the rectangle
/// [x0, x1] × [z0, z1] at height h parallel to the floor, by four signed
/// corner rectangles ([`corner_rectangle_factor`]).
fn rectangle_factor(px: Real, pz: Real, [x0, x1]: [Real; 2], [z0, z1]: [Real; 2], h: Real) -> Real {
    [(x1, z1, 1.0), (x0, z1, -1.0), (x1, z0, -1.0), (x0, z0, 1.0)]
        .iter()
        .map(|&(x, z, sign)| sign * corner_rectangle_factor(x - px, z - pz, h))
        .sum()
}

/// The rectangle [x0, x1] × [z0, z1] at height y, facing up (+y) or down.
fn horizontal_quad(y: Real, [x0, x1]: [Real; 2], [z0, z1]: [Real; 2], up: bool) -> Polygon {
    let (a, b, c, d) = (
        Vec3::new(x0, y, z0),
        Vec3::new(x0, y, z1),
        Vec3::new(x1, y, z1),
        Vec3::new(x1, y, z0),
    );
    if up {
        Polygon::quad(a, b, c, d)
    } else {
        Polygon::quad(d, c, b, a)
    }
}

/// A scene of one patch per (polygon, material, surface name).
fn scene_of(name: &str, parts: Vec<(Polygon, Material, &str)>) -> Scene {
    let mut scene = Scene {
        name: name.into(),
        patches: Vec::new(),
        materials: Vec::new(),
        surfaces: Vec::new(),
        camera: None,
    };
    for (i, (polygon, material, surface)) in parts.into_iter().enumerate() {
        scene.patches.push(radiosity::scene::Patch {
            polygon,
            material: i as u32,
            surface: i as u32,
        });
        scene.materials.push(material);
        scene.surfaces.push(radiosity::scene::Surface {
            name: surface.into(),
        });
    }
    scene
}

/// The gathered radiance at floor point (px, 0, pz): one pixel of a
/// 10⁻⁶° camera 0.25 above it looking straight down, so that its jittered
/// sample lies within 10⁻⁸ of the point.
fn gather_at_floor_point(gatherer: &Gatherer, gather: &GatherOptions, px: Real, pz: Real) -> Rgb {
    let view = Camera {
        eye: Vec3::new(px, 0.25, pz),
        look_at: Vec3::new(px, 0.0, pz),
        up: Vec3::Z,
        fov_y_degrees: 1e-6,
    };
    let cam = PinholeCamera::new(&view, 1, 1).unwrap();
    let opts = RenderOptions {
        aa: 1,
        ..Default::default()
    };
    gatherer.render(&cam, &opts, gather, &Quiet).image.pixels[0]
}

#[test]
fn final_gather_direct_light_is_the_closed_form_with_visibility_off() {
    // A square emitter (Le = 2, ρ = 0, facing down) 0.5 above a grey floor
    // (ρ = 0.5): with visibility off and no gather rays, a floor point's
    // radiance is ρ·Le·F, F the closed-form factor to the square (an
    // independent formula, not the point-to-polygon contour integral the
    // gather calls). Each view is one pixel of a 10⁻⁶° camera looking
    // straight down at the point, so its jittered sample lies within 10⁻⁸
    // of it, where F changes by less than 10⁻⁷ relative; 1e-6 is the issue's
    // bound.
    let (le, rho, h) = (2.0, 0.5, 0.5);
    let floor = horizontal_quad(0.0, [-2.0, 2.0], [-2.0, 2.0], true);
    let light = horizontal_quad(h, [-0.5, 0.5], [-0.5, 0.5], false);
    assert!(floor.normal().y > 0.0 && light.normal().y < 0.0);
    let scene = scene_of(
        "square_over_floor",
        vec![
            (floor, Material::diffuse("grey", Rgb::splat(rho)), "floor"),
            (
                light,
                Material::emitter("light", Rgb::ZERO, Rgb::splat(le)),
                "light",
            ),
        ],
    );
    let sol = uniform_solution(&scene, 2, Rgb::ZERO);
    let m = mesh::build(&scene, &sol, &MeshOptions::default()).unwrap();
    let gatherer = Gatherer::new(&m, &scene).unwrap();
    let gather = GatherOptions {
        rays: 0,
        shadow_side: 0,
    };
    for (px, pz) in [
        (0.0, 0.0),
        (0.3, -0.2),
        (0.45, 0.45),
        (1.2, 0.1),
        (-1.7, 1.6),
    ] {
        let got = gather_at_floor_point(&gatherer, &gather, px, pz);
        let f = rectangle_factor(px, pz, [-0.5, 0.5], [-0.5, 0.5], h);
        let want = rho * le * f;
        for c in got.0 {
            assert!(
                (c - want).abs() <= 1e-6 * want,
                "floor point ({px}, {pz}): gathered {c}, closed form {want}"
            );
        }
    }
}

#[test]
fn final_gather_penumbra_matches_the_unoccluded_fraction() {
    // A square emitter (half-side 0.25, Le = 2, facing down) at height 1
    // over a grey floor (ρ = 0.5), and a black blocker at height 0.5 that
    // covers x ≤ 0. Seen from a floor point (px, 0, pz), the blocker's edge
    // projects onto the emitter's plane at x = px + (0 − px)·(1/0.5) = −px,
    // so the visible part of the emitter is the rectangle x ≥ −px (all of it
    // for px ≥ 0.25, none for px ≤ −0.25): its form factor, by Howell's
    // corner rectangles, is the closed-form unoccluded share. The gather
    // computes the whole emitter's exact F times the kernel-weighted visible
    // share of k × k jittered shadow rays; the shadow's edge is parallel to
    // a side of the strata, so it crosses one column of k strata, each
    // seen or not by its one ray: a Bernoulli error of at most 1/k² of the
    // kernel sum per stratum, independent across strata, so
    // σ(share) ≤ (K_max/K_min)·√(k/4)/k², K the kernel h²/r⁴ over the
    // emitter. The jitter's error over the smooth kernel in the other strata
    // is smaller by the kernel's variation across one stratum (about 1/k of
    // K_max/K_min − 1, here under 3 %), and is covered by the bound. In the
    // umbra every ray is blocked and in full light none is: there the gather
    // is the closed form to 1e-6, the bound of the unshadowed test above.
    let (le, rho, h, half, k) = (2.0, 0.5, 1.0, 0.25, 32u32);
    let floor = horizontal_quad(0.0, [-2.0, 2.0], [-2.0, 2.0], true);
    let light = horizontal_quad(h, [-half, half], [-half, half], false);
    let blocker = horizontal_quad(h / 2.0, [-2.0, 0.0], [-2.0, 2.0], true);
    assert!(floor.normal().y > 0.0 && light.normal().y < 0.0 && blocker.normal().y > 0.0);
    let scene = scene_of(
        "penumbra",
        vec![
            (floor, Material::diffuse("grey", Rgb::splat(rho)), "floor"),
            (
                light,
                Material::emitter("light", Rgb::ZERO, Rgb::splat(le)),
                "light",
            ),
            (blocker, Material::diffuse("black", Rgb::ZERO), "blocker"),
        ],
    );
    let sol = uniform_solution(&scene, 2, Rgb::ZERO);
    let m = mesh::build(&scene, &sol, &MeshOptions::default()).unwrap();
    let gatherer = Gatherer::new(&m, &scene).unwrap();
    let gather = GatherOptions {
        rays: 0,
        shadow_side: k,
    };
    let pz = 0.05;
    let mut penumbra_points = 0;
    for i in 0..=16 {
        let px = -0.4 + 0.05 * i as Real;
        let got = gather_at_floor_point(&gatherer, &gather, px, pz);
        let full = rectangle_factor(px, pz, [-half, half], [-half, half], h);
        let visible = rectangle_factor(px, pz, [(-px).clamp(-half, half), half], [-half, half], h);
        let want = rho * le * visible;
        // K = h²/r⁴: largest at the emitter's point nearest the foot of
        // the point, smallest at its farthest corner.
        let near = Vec3::new(px.clamp(-half, half), h, pz.clamp(-half, half));
        let far = Vec3::new(-half * px.signum(), h, -half * pz.signum());
        let foot = Vec3::new(px, 0.0, pz);
        let kernel_ratio = ((far - foot).length() / (near - foot).length()).powi(4);
        let sigma = kernel_ratio * (k as Real / 4.0).sqrt() / (k * k) as Real;
        let tolerance = if px.abs() >= half {
            1e-6 * rho * le * full
        } else {
            penumbra_points += 1;
            3.0 * sigma * rho * le * full
        };
        for c in got.0 {
            assert!(
                (c - want).abs() <= tolerance,
                "floor point ({px:.2}, {pz}): gathered {c:.6}, unoccluded share gives {want:.6} \
                 (tolerance {tolerance:.2e}, unshadowed {:.6})",
                rho * le * full
            );
        }
    }
    assert_eq!(penumbra_points, 9, "the line crosses the penumbra");
}
