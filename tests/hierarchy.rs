//! Hierarchical radiosity: closed forms (furnace), agreement with a dense direct
//! solve of the same system, linear growth of links, invariants after every
//! refinement pass, the link budget and thread-count determinism (the
//! hierarchy's power balance in a closed box is in `tests/energy.rs`).

use radiosity::form_factor::analytic;
use radiosity::hierarchy::{
    self, Hierarchy, HierarchyConfig, HierarchyError, Iteration, MinArea, OracleKind, Uniform,
};
use radiosity::math::{Real, Rgb};
use radiosity::scene::presets::{self, FurnaceParams};
use radiosity::solve::StopRule;

fn furnace() -> radiosity::scene::Scene {
    presets::furnace(FurnaceParams::default())
}

/// A quick configuration: coarse ε so that tests stay fast.
fn quick(oracle: OracleKind) -> HierarchyConfig {
    HierarchyConfig {
        oracle,
        eps: match oracle {
            OracleKind::Ff => 2e-2,
            _ => 2e-4,
        },
        min_area: MinArea::Fraction(1e-4),
        link_samples: 2,
        ..Default::default()
    }
}

#[test]
fn furnace_every_leaf_is_e_over_one_minus_rho_with_each_oracle() {
    let scene = furnace();
    let p = FurnaceParams::default();
    let exact = std::f64::consts::PI * p.emission / (1.0 - p.reflectance);
    for oracle in [
        OracleKind::Ff,
        OracleKind::Bf,
        OracleKind::BfVis,
        OracleKind::BfDelta,
    ] {
        let config = HierarchyConfig {
            stop: StopRule {
                tolerance: 1e-8,
                ..Default::default()
            },
            ..quick(oracle)
        };
        let run = hierarchy::run(&scene, &config).unwrap();
        run.hierarchy.assert_well_formed();
        assert!(run.report.converged, "{oracle}: not converged");
        let leaves = run.solution.elements.len();
        // The refinement must have worked for the test to mean anything.
        assert!(leaves > 6, "{oracle}: only {leaves} leaves");
        // Closure scales each leaf's gathered form factors to its own exact
        // row sum, which in the closed cube is 1 (to rounding), so uniform
        // B = E/(1 − ρ) solves the link system exactly, f32 coefficients and
        // all; what is left is the iteration error. With row sums 1,
        // ‖(I − ρF)⁻¹‖∞ ≤ 1/(1 − ρ), so |δB_i|/B ≤ ‖r‖∞/E; the stop rule bounds
        // the area-weighted ‖r‖_A ≤ tol·‖E‖_A = tol·E·√(3·A), so one leaf's
        // |r_i| ≤ ‖r‖_A/√A_i: relative error ≤ tol·√(3·A/A_min), A_min the
        // smallest leaf (plus 1e-12 for rounding).
        let total: Real = run.solution.elements.iter().map(|e| e.polygon.area()).sum();
        let smallest = run
            .solution
            .elements
            .iter()
            .map(|e| e.polygon.area())
            .fold(Real::INFINITY, Real::min);
        let bound = config.stop.tolerance * (3.0 * total / smallest).sqrt() + 1e-12;
        for (i, e) in run.solution.elements.iter().enumerate() {
            for c in 0..3 {
                let rel = (e.radiosity[c] - exact).abs() / exact;
                assert!(
                    rel <= bound,
                    "{oracle}: leaf {i} of {leaves}: B = {} vs E/(1-ρ) = {exact} (rel {rel:e} > {bound:e})",
                    e.radiosity[c]
                );
            }
        }
    }
}

/// Solves (I − ρF)B = E densely (LU) on the leaves of a uniformly refined
/// hierarchy, with F_ij the exact point-to-polygon form factor from leaf i's
/// centroid to leaf j times the visibility the hierarchy's link measured.
#[allow(clippy::needless_range_loop)] // matrix indices read best as indices
fn dense_solve(h: &Hierarchy) -> Vec<Rgb> {
    let leaves: Vec<_> = h.leaves().collect();
    let n = leaves.len();
    let index: std::collections::HashMap<u32, usize> =
        leaves.iter().enumerate().map(|(k, id)| (id.0, k)).collect();
    let mut f = nalgebra::DMatrix::<Real>::zeros(n, n);
    for (i, &id) in leaves.iter().enumerate() {
        let r = h.element(id);
        for l in h.links_of(id) {
            let s = h.element(l.source);
            let j = index[&l.source.0];
            f[(i, j)] =
                analytic::point_to_polygon(r.centroid, r.normal, &s.polygon) * l.vis() as Real;
        }
    }
    let mut out = vec![Rgb::ZERO; n];
    for c in 0..3 {
        let mut a = nalgebra::DMatrix::<Real>::identity(n, n);
        let mut e = nalgebra::DVector::<Real>::zeros(n);
        for (i, &id) in leaves.iter().enumerate() {
            let el = h.element(id);
            e[i] = el.emission[c];
            for j in 0..n {
                a[(i, j)] -= el.reflectance[c] * f[(i, j)];
            }
        }
        let b = a.lu().solve(&e).expect("I − ρF is non-singular for ρ < 1");
        for i in 0..n {
            out[i][c] = b[i];
        }
    }
    out
}

#[test]
#[allow(clippy::needless_range_loop)]
fn uniform_level_agrees_with_dense_direct_solve() {
    let scene = presets::cornell();
    for iteration in [
        Iteration::GaussSeidel,
        Iteration::Jacobi,
        Iteration::Sor { omega: 1.2 },
    ] {
        let config = HierarchyConfig {
            iteration,
            stop: StopRule {
                tolerance: 1e-11,
                ..Default::default()
            },
            ..Default::default()
        };
        let run = hierarchy::run_uniform(&scene, &config, Uniform::Level(2)).unwrap();
        let h = &run.hierarchy;
        h.assert_well_formed();
        // Every leaf sits at level 2 and links only to leaves.
        assert!(h.leaves().all(|l| h.element(l).level == 2));
        assert!(
            h.links()
                .iter()
                .all(|l| h.element(l.receiver).is_leaf() && h.element(l.source).is_leaf())
        );
        let dense = dense_solve(h);
        let leaves: Vec<_> = h.leaves().collect();
        let scale = dense.iter().map(|b| b.max_channel()).fold(0.0, Real::max);
        for (k, &id) in leaves.iter().enumerate() {
            for c in 0..3 {
                let (b, d) = (h.element(id).radiosity[c], dense[k][c]);
                // Same system up to f32 link coefficients (relative 6e-8, amplified
                // by 1/(1 − ρ) ≲ 5): 1e-6 relative to the brightest element.
                assert!(
                    (b - d).abs() <= 1e-6 * scale,
                    "{iteration:?}: leaf {id:?} channel {c}: hierarchical {b} vs dense {d}"
                );
            }
        }
    }
}

#[test]
fn uniform_mesh_agrees_with_classical_direct_solve() {
    // The classical method on its uniform mesh (split until every edge ≤ 150 mm),
    // exact point-to-polygon at element centres, one centre-to-centre visibility
    // segment, LU; the hierarchy refined to the same mesh with the same kernel
    // and visibility, iterated to a residual of 1e-12.
    use radiosity::classic::{self, ClassicConfig, DenseMethod};
    let scene = presets::cornell();
    let edge = 150.0;
    let classic = classic::run(
        &scene,
        &ClassicConfig {
            max_edge: Some(edge),
            method: DenseMethod::Direct,
            visibility_samples: 1,
            ..Default::default()
        },
    )
    .unwrap();
    let run = hierarchy::run_uniform(
        &scene,
        &HierarchyConfig {
            link_samples: 1,
            stop: StopRule {
                tolerance: 1e-12,
                ..Default::default()
            },
            ..Default::default()
        },
        Uniform::MaxEdge(edge),
    )
    .unwrap();
    run.hierarchy.assert_well_formed();
    let key = |p: u32, c: radiosity::math::Vec3| (p, c.x.to_bits(), c.y.to_bits(), c.z.to_bits());
    let dense: std::collections::HashMap<_, Rgb> = classic
        .solution
        .elements
        .iter()
        .map(|e| (key(e.patch, e.polygon.centroid()), e.radiosity))
        .collect();
    assert_eq!(dense.len(), run.solution.elements.len(), "different meshes");
    let scale = dense.values().map(|b| b.max_channel()).fold(0.0, Real::max);
    for e in &run.solution.elements {
        let d = dense[&key(e.patch, e.polygon.centroid())];
        for c in 0..3 {
            // Same system up to f32 link coefficients (relative 6e-8, amplified by
            // 1/(1 − ρ) ≲ 5) and the 1e-12 residual: 1e-6 of the brightest element.
            assert!(
                (e.radiosity[c] - d[c]).abs() <= 1e-6 * scale,
                "patch {} element at {:?}, channel {c}: hierarchical {} vs classical {}",
                e.patch,
                e.polygon.centroid(),
                e.radiosity[c],
                d[c]
            );
        }
    }
}

#[test]
fn links_per_leaf_stay_bounded_over_eps_sweep() {
    for oracle in [OracleKind::Bf, OracleKind::BfDelta] {
        links_per_leaf_sweep(oracle);
    }
}

fn links_per_leaf_sweep(oracle: OracleKind) {
    // ε and the minimum area (as a fraction of the scene) shrink together, as
    // the defaults tie them; one visibility ray per link keeps the sweep fast.
    let scene = presets::cornell();
    let mut curve = Vec::new();
    for eps in [4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4, 6e-5] {
        let config = HierarchyConfig {
            oracle,
            eps,
            min_area: MinArea::Fraction(eps),
            link_samples: 1,
            ..Default::default()
        };
        let run = hierarchy::run(&scene, &config).unwrap();
        let s = run.report.stats;
        curve.push((eps, s.leaves, s.links));
    }
    eprintln!("{oracle} ε = A_ε/A, leaves, links, links/leaf, dense links/leaf (n):");
    for (eps, leaves, links) in &curve {
        eprintln!(
            "{eps:10.2e} {leaves:8} {links:10} {:8.1} {leaves:8}",
            *links as f64 / *leaves as f64,
        );
    }
    let (first, last) = (curve[0], curve[curve.len() - 1]);
    assert!(
        last.1 >= 30 * first.1,
        "{oracle}: the sweep must multiply the leaves by ≥ 30: {curve:?}"
    );
    let per_leaf: Vec<f64> = curve.iter().map(|c| c.2 as f64 / c.1 as f64).collect();
    // A dense matrix would grow links/leaf as n (×30 or more over the sweep);
    // HSA91's linear growth keeps it bounded (up to a logarithm). The bound,
    // never above 3× the first ratio, is a tenth of the dense growth: it
    // tells O(n) links from O(n²), not one constant from another.
    for (c, r) in curve.iter().zip(&per_leaf) {
        assert!(
            *r <= 3.0 * per_leaf[0],
            "{oracle}: links per leaf grew to {r} at ε = {}: {curve:?}",
            c.0
        );
    }
}

#[test]
fn well_formed_after_every_refinement_pass() {
    let scene = presets::cornell();
    for (seed, oracle) in [
        (0, OracleKind::Ff),
        (1, OracleKind::Bf),
        (2, OracleKind::BfVis),
        (3, OracleKind::BfDelta),
    ] {
        let config = HierarchyConfig {
            seed,
            ..quick(oracle)
        };
        let mut passes = 0;
        let run = hierarchy::run_observed(&scene, &config, |h| {
            h.assert_well_formed();
            passes += 1;
        })
        .unwrap();
        run.hierarchy.assert_well_formed();
        assert!(passes > 3, "{oracle}: only {passes} passes");
    }
    // Also the furnace (straddle-free) and the plates (open).
    for scene in [furnace(), presets::plates(Default::default())] {
        hierarchy::run_observed(&scene, &quick(OracleKind::BfVis), |h| {
            h.assert_well_formed()
        })
        .unwrap();
    }
}

#[test]
fn exceeding_max_links_is_a_typed_error() {
    let scene = presets::cornell();
    let config = HierarchyConfig {
        max_links: 2000,
        ..quick(OracleKind::BfVis)
    };
    match hierarchy::run(&scene, &config) {
        Err(HierarchyError::TooManyLinks { needed, max }) => {
            assert_eq!(max, 2000);
            assert!(needed > 2000, "needed {needed}");
            let msg = HierarchyError::TooManyLinks { needed, max }.to_string();
            assert!(msg.contains("--max-links"), "{msg}");
        }
        other => panic!("expected TooManyLinks, got {other:?}"),
    }
    // A budget below the initial links (226 on the Cornell box) is refused too.
    let config = HierarchyConfig {
        max_links: 100,
        ..quick(OracleKind::Ff)
    };
    assert!(matches!(
        hierarchy::run(&scene, &config),
        Err(HierarchyError::TooManyLinks { max: 100, .. })
    ));
}

#[test]
fn invalid_options_are_typed_errors() {
    let scene = presets::cornell();
    for config in [
        HierarchyConfig {
            eps: -1.0,
            ..Default::default()
        },
        HierarchyConfig {
            iteration: Iteration::Sor { omega: 2.5 },
            ..Default::default()
        },
        HierarchyConfig {
            link_samples: 0,
            ..Default::default()
        },
        // Link offsets are u32: a larger budget would wrap, not refuse.
        HierarchyConfig {
            max_links: u64::from(u32::MAX) + 1,
            ..Default::default()
        },
    ] {
        assert!(matches!(
            hierarchy::run(&scene, &config),
            Err(HierarchyError::InvalidConfig { .. })
        ));
    }
    assert!("nope".parse::<OracleKind>().is_err());
    assert_eq!("bf-vis".parse::<OracleKind>().unwrap(), OracleKind::BfVis);
    assert_eq!(
        "bf-delta".parse::<OracleKind>().unwrap(),
        OracleKind::BfDelta
    );
    assert_eq!(HierarchyConfig::default().oracle, OracleKind::BfDelta);
}

#[test]
fn same_bits_on_one_two_and_four_threads() {
    for oracle in [OracleKind::BfVis, OracleKind::BfDelta, OracleKind::Bf] {
        same_bits_on_any_thread_count(&presets::cornell(), &quick(oracle));
    }
}

/// Runs `config` on `scene` with 1, 2 and 4 threads and checks that the
/// solution, the hierarchy, the statistics and the history are the same bits.
pub(crate) fn same_bits_on_any_thread_count(
    scene: &radiosity::scene::Scene,
    config: &HierarchyConfig,
) {
    let runs: Vec<_> = [1, 2, 4]
        .iter()
        .map(|&t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
                .install(|| hierarchy::run(scene, config).unwrap())
        })
        .collect();
    for r in &runs[1..] {
        assert_eq!(r.solution, runs[0].solution);
        assert_eq!(r.hierarchy, runs[0].hierarchy);
        let (a, b) = (r.report.stats, runs[0].report.stats);
        assert_eq!(
            (a.links, a.rays, a.form_factor_evals, a.iterations),
            (b.links, b.rays, b.form_factor_evals, b.iterations)
        );
        let res = |x: &hierarchy::HierarchyRun| {
            x.report
                .history
                .iter()
                .map(|h| h.residual)
                .collect::<Vec<_>>()
        };
        assert_eq!(res(r), res(&runs[0]));
    }
}

#[test]
fn iterations_agree_and_gauss_seidel_beats_jacobi() {
    let scene = presets::cornell();
    let mut answers = Vec::new();
    let mut iters = Vec::new();
    for iteration in [
        Iteration::Jacobi,
        Iteration::GaussSeidel,
        Iteration::Sor { omega: 1.2 },
    ] {
        let config = HierarchyConfig {
            iteration,
            stop: StopRule {
                tolerance: 1e-10,
                ..Default::default()
            },
            ..quick(OracleKind::Ff)
        };
        let run = hierarchy::run(&scene, &config).unwrap();
        assert!(run.report.converged, "{iteration:?} did not converge");
        iters.push(run.report.stats.iterations);
        answers.push(run.solution.surface_radiance(&scene));
    }
    for a in &answers[1..] {
        // Each meets the 1e-10 residual on the same links (ff refinement does not
        // read B): dim surfaces (L ≈ 2e-3) are then 1e-6 apart at most.
        let e = radiosity::solution::max_surface_relative_error(a, &answers[0], 1e-3);
        assert!(e < 1e-6, "answers differ by {e}");
    }
    assert!(
        iters[1] < iters[0],
        "Gauss-Seidel {} vs Jacobi {} iterations",
        iters[1],
        iters[0]
    );
}

#[test]
fn report_and_params() {
    let scene = presets::cornell();
    let config = quick(OracleKind::BfVis);
    let reference = radiosity::solution::reference_surfaces(
        &scene,
        &vec![Rgb::splat(0.1); scene.surfaces.len()],
    );
    let error = |s: &[radiosity::solution::SurfaceRadiance]| {
        radiosity::solution::surface_error(s, &reference)
    };
    let run = hierarchy::run_evaluated(&scene, &config, &error).unwrap();
    let s = run.report.stats;
    assert_eq!(
        s.link_bytes as usize,
        std::mem::size_of::<hierarchy::Link>()
    );
    assert!(s.link_bytes <= 32);
    assert_eq!(s.leaves as usize, run.solution.elements.len());
    assert_eq!(s.links as usize, run.hierarchy.links().len());
    assert!(s.elements > s.leaves && s.rays > 0 && s.form_factor_evals > 0);
    assert!(s.seconds.total >= s.seconds.setup + s.seconds.refine + s.seconds.solve - 1e-9);
    assert!(run.report.history.iter().all(|h| h.error.is_some()));
    assert!(
        run.report
            .history
            .windows(2)
            .all(|w| w[1].iteration >= w[0].iteration)
    );
}

/// Per-surface radiance of a classical solve, as the hierarchy's reference.
fn classic_reference(
    scene: &radiosity::scene::Scene,
    max_edge: Real,
    samples: usize,
) -> Vec<radiosity::solution::SurfaceRadiance> {
    use radiosity::classic::{self, ClassicConfig, DenseMethod};
    let run = classic::run(
        scene,
        &ClassicConfig {
            max_edge: Some(max_edge),
            method: DenseMethod::GaussSeidel,
            visibility_samples: samples,
            ..Default::default()
        },
    )
    .unwrap();
    run.solution.surface_radiance(scene)
}

#[test]
fn adaptive_plates_meet_the_big_surface_target_against_fine_classical() {
    // Two opposed unit squares (no occluders): the classical solve on 1/32-unit
    // elements (2048 elements) is the reference. Each plate is half the
    // scene's area, so the hierarchy's stated target for surfaces of ≥ 5 % of
    // the area applies: 1 % (README, "Accuracy"). The reference's own error
    // is the centre-point rule's on 1/32-unit elements, O(h²) ≈ 1e-3, which
    // the bound adds.
    let scene = presets::plates(Default::default());
    let reference = classic_reference(&scene, 1.0 / 32.0, 1);
    let run = hierarchy::run(&scene, &HierarchyConfig::default()).unwrap();
    let got = run.solution.surface_radiance(&scene);
    let e = radiosity::solution::max_surface_relative_error(&got, &reference, 1e-6);
    eprintln!(
        "plates: {} leaves, {} links, max error {e:.2e}",
        run.report.stats.leaves, run.report.stats.links
    );
    assert!(
        e < 0.01 + 1e-3,
        "per-surface error {e}: {got:?} vs {reference:?}"
    );
}

#[test]
fn bf_delta_spread_is_tiny_far_away_and_large_at_a_shared_edge() {
    use radiosity::hierarchy::Stages;
    let config = HierarchyConfig::default();
    // Unit squares 10 apart: F ≈ 1/(100π) varies by ~(0.25/10)² over a square.
    let far = presets::plates(presets::PlatesParams {
        side: 1.0,
        distance: 10.0,
    });
    let h = Stages::new(&far, &config).unwrap().link(&far).unwrap();
    assert!(!h.links().is_empty());
    for l in h.links() {
        // The child centres sit (±¼, ±¼) off the centroid: r² = d² + ⅛, so the
        // point factor (∝ cos²θ/r² ∝ d²/r⁴ for a small source) differs from
        // the centroid's by 2·⅛/d² = 2.5e-3 relative; 1e-2 is 4× that.
        assert!(l.f > 0.0 && l.f_spread() < 1e-2 * l.f, "{l:?}");
    }
    // The Cornell box's back wall and floor meet at an edge: the back wall's
    // lower half sees the floor far better than its upper half.
    let scene = presets::cornell();
    let h = Stages::new(&scene, &config).unwrap().link(&scene).unwrap();
    let patch = |name: &str| {
        let s = scene.surfaces.iter().position(|s| s.name == name).unwrap();
        scene
            .patches
            .iter()
            .position(|p| p.surface as usize == s)
            .unwrap() as u32
    };
    let (wall, floor) = (patch("back_wall"), patch("floor"));
    let l = h
        .links()
        .iter()
        .find(|l| l.receiver.0 == wall && l.source.0 == floor)
        .expect("back wall ← floor link");
    // The spread is the mean |F(c_k) − F(centroid)| over the four child
    // centres c_k (exact point-to-polygon), or a quarter of |F(p) − F̄| at the
    // probe p a quarter of the way in from the wall's point nearest the
    // floor's centroid, if more; computed here independently. The other two
    // terms that may raise it do not apply: the floor is larger than the back
    // wall (no reciprocal term) and the wall does not cross the floor's plane.
    // The link keeps the upper 16 bits of the f32, rounded up: the stored
    // value is at most 2⁻⁷ above (plus the f32's 6e-8 relative, 1e-6).
    let (r, s) = (h.element(l.receiver), h.element(l.source));
    assert!(s.area > r.area);
    let at = |p| analytic::point_to_polygon(p, r.normal, &s.polygon);
    let centre = at(r.centroid);
    let children = r.polygon.split4_centres().map(at);
    let mean = children.iter().sum::<Real>() / 4.0;
    let deviation = children.iter().map(|&f| (f - centre).abs()).sum::<Real>() / 4.0;
    let near = r.polygon.closest_point(s.centroid);
    let probe = near + (r.centroid - near) * 0.25;
    let want = deviation.max((at(probe) - mean).abs() / 4.0);
    let got = l.f_spread() as Real;
    assert!(
        got >= want * (1.0 - 1e-6) && got <= want * (1.0 + 1.0 / 128.0 + 1e-6),
        "f_spread {got} vs {want}: {l:?}"
    );
    // And it is large: above the far pair's bound of 1e-2 of F (the lower
    // children see the floor under wide angles, the upper ones under narrow).
    assert!(l.f_spread() > 1e-2 * l.f, "{l:?}");
}

#[test]
fn kept_links_get_rays_of_their_own_and_lazy_oracles_cast_only_kept_links() {
    use radiosity::hierarchy::{Stages, Verdict};
    let scene = presets::cornell();
    // k = 2: k² = 4 rays per set. The initial links' rays, one set per pair
    // of input polygons (retried with 4k² when all blocked), are counted apart.
    let initial_rays = |config: &HierarchyConfig| {
        let stages = Stages::new(&scene, config).unwrap();
        stages.link(&scene).unwrap();
        stages.cost().rays
    };
    let is_root = |l: &radiosity::hierarchy::Link| {
        (l.receiver.0 as usize) < scene.patches.len() && (l.source.0 as usize) < scene.patches.len()
    };
    let config = quick(OracleKind::BfDelta);
    let run = hierarchy::run(&scene, &config).unwrap();
    let links = run.hierarchy.links();
    assert!(links.iter().all(|l| l.vis_resampled()));
    // Every link whose visibility is not exact had its value cast again (4
    // rays); one made by refinement also had the oracle's own set (4 more).
    let uncertain = |root: bool| {
        links
            .iter()
            .filter(|l| l.verdict() != Verdict::Exact && is_root(l) == root)
            .count() as u64
    };
    assert!(uncertain(false) > 0);
    assert!(
        run.report.stats.rays >= initial_rays(&config) + 8 * uncertain(false) + 4 * uncertain(true)
    );
    // `ff` never reads V and refines in one round: a link made by refinement
    // is cast once, when it is kept, so every ray beyond the initial ones and
    // the leaves' covered tests belongs to a final link. (`bf` casts lazily
    // too, but a link kept in one refine ↔ solve round may be split in the next.)
    let config = quick(OracleKind::Ff);
    let run = hierarchy::run(&scene, &config).unwrap();
    let links = run.hierarchy.links();
    assert!(links.iter().all(|l| l.verdict() != Verdict::Pending));
    let cast = links
        .iter()
        .filter(|l| l.verdict() != Verdict::Exact && !is_root(l))
        .count() as u64;
    assert!(cast > 0);
    let cover = run.hierarchy.cover_rays();
    // At least one ray from each of a leaf's four points.
    assert!(cover >= 4 * run.hierarchy.leaf_count() as u64);
    assert_eq!(
        run.report.stats.rays,
        initial_rays(&config) + 4 * cast + cover + run.hierarchy.leaf_rays()
    );
}

/// A convex polygon's outline in the floor plane (x, z), counter-clockwise.
fn outline_xz(p: &radiosity::geometry::Polygon) -> Vec<[Real; 2]> {
    let mut v: Vec<[Real; 2]> = p.vertices().iter().map(|v| [v.x, v.z]).collect();
    let twice_area: Real = (0..v.len())
        .map(|i| {
            let (a, b) = (v[i], v[(i + 1) % v.len()]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    if twice_area < 0.0 {
        v.reverse();
    }
    v
}

/// The signed distance of `p` from the convex counter-clockwise outline `o`:
/// negative inside, positive outside (exact on the side of the nearest edge
/// line, which is what the tests below need).
fn outline_distance(o: &[[Real; 2]], p: [Real; 2]) -> Real {
    (0..o.len())
        .map(|i| {
            let (a, b) = (o[i], o[(i + 1) % o.len()]);
            let (ex, ez) = (b[0] - a[0], b[1] - a[1]);
            // Outward normal of a counter-clockwise edge: (ez, −ex).
            (ez * (p[0] - a[0]) - ex * (p[1] - a[1])) / ex.hypot(ez)
        })
        .fold(Real::NEG_INFINITY, Real::max)
}

/// Whether two convex outlines are apart (a separating axis among their edge normals).
fn outlines_apart(a: &[[Real; 2]], b: &[[Real; 2]]) -> bool {
    let apart_along = |o: &[[Real; 2]]| {
        (0..o.len()).any(|i| {
            let (p, q) = (o[i], o[(i + 1) % o.len()]);
            let n = [q[1] - p[1], p[0] - q[0]];
            let proj = |v: &[Real; 2]| n[0] * v[0] + n[1] * v[1];
            let (amin, amax) = a
                .iter()
                .map(proj)
                .fold((Real::INFINITY, Real::NEG_INFINITY), |m, x| {
                    (m.0.min(x), m.1.max(x))
                });
            let (bmin, bmax) = b
                .iter()
                .map(proj)
                .fold((Real::INFINITY, Real::NEG_INFINITY), |m, x| {
                    (m.0.min(x), m.1.max(x))
                });
            amax < bmin || bmax < amin
        })
    };
    apart_along(a) || apart_along(b)
}

#[test]
fn covered_area_is_the_blocks_footprint_and_shows_only_emission() {
    // The Cornell blocks stand on the floor without a bottom face: the floor
    // under them is inside a closed solid, seen by nothing. Each leaf tests its
    // four children's centres (every ray from a point under a block meets the
    // back of the block's top or sides; from a point outside, the ray along
    // the normal meets the ceiling's front), so a leaf's covered fraction is
    // exactly the share of those centres inside a block's footprint, the
    // blocks' tops projected onto the floor (their sides are vertical).
    let scene = presets::cornell();
    let run = hierarchy::run(&scene, &HierarchyConfig::default()).unwrap();
    let h = &run.hierarchy;
    let floor = scene.surface_index("floor").unwrap();
    let footprints: Vec<Vec<[Real; 2]>> = ["short_block_top", "tall_block_top"]
        .iter()
        .map(|name| {
            let s = scene.surface_index(name).unwrap();
            let p = scene.patches.iter().find(|p| p.surface == s).unwrap();
            outline_xz(&p.polygon)
        })
        .collect();
    let footprint: Real = ["short_block_top", "tall_block_top"]
        .iter()
        .map(|s| scene.surface_areas()[scene.surface_index(s).unwrap() as usize])
        .sum();
    let inside = |p: [Real; 2]| footprints.iter().any(|o| outline_distance(o, p) < 0.0);
    let (mut covered, mut floor_area, mut straddling, mut checked) = (0.0, 0.0, 0.0, 0);
    for e in h.leaves().map(|l| h.element(l)) {
        assert!((0.0..=1.0).contains(&e.covered), "{e:?}");
        if scene.patches[e.patch as usize].surface != floor {
            assert_eq!(e.covered, 0.0, "only the floor is covered: {e:?}");
            continue;
        }
        covered += e.area * e.covered;
        floor_area += e.area;
        let centres = e.polygon.split4_centres().map(|c| [c.x, c.z]);
        // A centre within 1e-6 mm of an outline could fall either way in the
        // ray casts' rounding; leave those leaves out of the exact check.
        if centres.iter().all(|&c| {
            footprints
                .iter()
                .all(|o| outline_distance(o, c).abs() > 1e-6)
        }) {
            let want = centres.iter().filter(|&&c| inside(c)).count() as Real / 4.0;
            assert_eq!(e.covered, want, "leaf at {:?}", e.centroid);
            checked += 1;
        }
        // A leaf wholly inside or wholly outside every footprint is counted
        // exactly; one across an outline may be off by at most its area.
        let leaf = outline_xz(&e.polygon);
        let wholly_inside = footprints
            .iter()
            .any(|o| leaf.iter().all(|&v| outline_distance(o, v) <= 0.0));
        let wholly_outside = footprints.iter().all(|o| outlines_apart(o, &leaf));
        if !wholly_inside && !wholly_outside {
            straddling += e.area;
        }
    }
    eprintln!(
        "covered {covered:.0} mm² vs footprint {footprint:.0} mm²; {straddling:.0} mm² of leaves across the outlines; {checked} leaves checked"
    );
    assert!(checked > 100, "only {checked} floor leaves checked");
    // Summed over the floor, the covered area is the footprint up to the
    // leaves across the blocks' outlines (each block lies wholly on the floor).
    assert!(
        (covered - footprint).abs() <= straddling,
        "covered {covered} vs footprint {footprint}: more than the {straddling} mm² of leaves across the outlines (floor {floor_area})"
    );
    // A wholly covered leaf reports its emission (here none); a partly
    // covered one the open part's radiosity diluted by its covered fraction.
    let mut whole = 0;
    for (e, s) in h.leaves().map(|l| h.element(l)).zip(&run.solution.elements) {
        let want = e.radiosity * (1.0 - e.covered) + e.emission * e.covered;
        assert_eq!(s.radiosity, want);
        if e.covered == 1.0 {
            assert_eq!(s.radiosity, Rgb::ZERO);
            whole += 1;
        }
    }
    assert!(whole > 0);
}

#[test]
fn closure_groups_of_the_cornell_links() {
    use radiosity::hierarchy::{ClosureGroup, Stages};
    let scene = presets::cornell();
    let stages = Stages::new(&scene, &HierarchyConfig::default()).unwrap();
    let h = stages.link(&scene).unwrap();
    let surface = |id: radiosity::hierarchy::ElementId| {
        let s = scene.patches[h.element(id).patch as usize].surface;
        scene.surfaces[s as usize].name.as_str()
    };
    // The groups of the links receiver ← source between two surfaces.
    let groups = |r: &str, s: &str| {
        let mut g: Vec<ClosureGroup> = h
            .links()
            .iter()
            .filter(|l| surface(l.receiver) == r && surface(l.source) == s)
            .map(|l| l.group())
            .collect();
        g.dedup();
        assert!(!g.is_empty(), "no link {r} ← {s}");
        g
    };
    use ClosureGroup::{Emitter, Far, Touching};
    // Sharing an edge, or standing on the floor: touching.
    assert_eq!(groups("floor", "back_wall"), [Touching]);
    assert_eq!(groups("floor", "short_block_front"), [Touching]);
    assert_eq!(groups("short_block_front", "floor"), [Touching]);
    // The ceiling is four patches round the light; two of them meet the left wall.
    let mut g = groups("ceiling", "left_wall");
    g.sort_by_key(|g| *g as u8);
    g.dedup();
    assert_eq!(g, [Far, Touching]);
    // The light, apart from everything it faces.
    assert_eq!(groups("floor", "light"), [Emitter]);
    assert_eq!(groups("short_block_top", "light"), [Emitter]);
    // Apart and dark.
    assert_eq!(groups("floor", "ceiling"), [Far]);
    assert_eq!(groups("short_block_top", "back_wall"), [Far]);
    // Refinement hands the group down to every link made from a root link.
    let run = hierarchy::run(&scene, &HierarchyConfig::default()).unwrap();
    let h = &run.hierarchy;
    let initial: std::collections::HashMap<(u32, u32), ClosureGroup> = stages
        .link(&scene)
        .unwrap()
        .links()
        .iter()
        .map(|m| ((m.receiver.0, m.source.0), m.group()))
        .collect();
    let root = |id: radiosity::hierarchy::ElementId| h.element(id).patch;
    for l in h.links() {
        let want = initial.get(&(root(l.receiver), root(l.source)));
        assert_eq!(Some(&l.group()), want, "{l:?}");
    }
}

/// tall_block_left's plane cuts the back wall: it sees only a strip about 37 mm
/// wide of it (x > 519), edge-on, so few of the quick test's segments join
/// parts in front of each other. The pair must be linked, and its rays must
/// find the strip, with every seed (before the straddling retry, seed 1
/// found it occluded, and the pair, then dropped, lost 1.6 % of the face's
/// green irradiance for good; a pair found occluded is now linked with
/// V = 0, which the oracle must first refine to see).
#[test]
fn a_sliver_of_mutual_view_is_linked_with_every_seed() {
    use radiosity::hierarchy::Stages;
    let scene = presets::cornell();
    let patch = |name: &str| {
        let s = scene.surfaces.iter().position(|s| s.name == name).unwrap() as u32;
        scene.patches.iter().position(|p| p.surface == s).unwrap() as u32
    };
    let (face, wall) = (patch("tall_block_left"), patch("back_wall"));
    for seed in 0..16 {
        let config = HierarchyConfig {
            seed,
            ..HierarchyConfig::default()
        };
        let h = Stages::new(&scene, &config).unwrap().link(&scene).unwrap();
        assert!(
            h.initial_sources(face as usize).contains(&wall),
            "seed {seed}: tall_block_left ← back_wall not linked"
        );
        assert!(
            h.initial_sources(wall as usize).contains(&face),
            "seed {seed}"
        );
        let link = h
            .links()
            .iter()
            .find(|l| l.receiver.0 == face && l.source.0 == wall)
            .unwrap_or_else(|| panic!("seed {seed}: no root link tall_block_left ← back_wall"));
        assert!(link.vis() > 0.0, "seed {seed}: the strip's rays all missed");
    }
}

/// A floor element that reaches under a block crosses the plane of the
/// block's faces, and the point rule may find F = 0 at all four of its child
/// centres (all under the block) though a sliver in front of the face sees
/// it. Unless such receivers are split, the leaves in that sliver lose the
/// face from their path and the closure fills it with the rest of the
/// touching group (the walls, far brighter): before, the leaves within 15 mm
/// of the short block's front face gathered with a touching scale of 1.8.
/// Every such leaf must have the face on its path, with a positive form
/// factor: a link from the face's patch on the leaf or an ancestor.
#[test]
fn leaves_beside_a_block_keep_the_face_in_their_path() {
    use radiosity::hierarchy::ClosureGroup;
    let scene = presets::cornell();
    let run = hierarchy::run(&scene, &HierarchyConfig::default()).unwrap();
    let h = &run.hierarchy;
    let surface = |name: &str| scene.surfaces.iter().position(|s| s.name == name).unwrap() as u32;
    let (floor, front) = (surface("floor"), surface("short_block_front"));
    let face = &scene.patches[scene
        .patches
        .iter()
        .position(|p| p.surface == front)
        .unwrap()]
    .polygon;
    let face_patch = scene
        .patches
        .iter()
        .position(|p| p.surface == front)
        .unwrap() as u32;
    let touching = ClosureGroup::Touching as usize;
    let mut checked = 0;
    for id in h.leaves() {
        let leaf = h.element(id);
        let d = (leaf.centroid - face.centroid()).dot(face.normal());
        if scene.patches[leaf.patch as usize].surface != floor
            || leaf.covered > 0.0
            || !(0.0..15.0).contains(&d)
            || face.distance_to_point(leaf.centroid) > 15.0
        {
            continue;
        }
        // The unoccluded form factors along the path of the touching links
        // from the face's patch (the face touches the floor: it is in the
        // touching group, and the leaf's own exact closure counts it).
        let mut from_face = 0.0;
        let mut e = id;
        while e.is_some() {
            from_face += h
                .links_of(e)
                .iter()
                .filter(|l| {
                    l.group() as usize == touching && h.element(l.source).patch == face_patch
                })
                .map(|l| l.f as Real)
                .sum::<Real>();
            e = h.element(e).parent;
        }
        let exact = analytic::point_to_polygon(leaf.centroid, leaf.normal, face);
        assert!(exact > 0.0, "the leaf is in front of the face");
        assert!(
            from_face > 0.0,
            "leaf at {:?}, {d:.1} mm in front: the face (F = {exact:.3} at its centroid) is not on its path",
            leaf.centroid
        );
        checked += 1;
    }
    assert!(checked >= 4, "only {checked} leaves beside the face");
}

/// After a solve every element carries the least radiosity and the range of
/// the open leaves below it (what `bf-delta` weighs its error against and
/// what splitting it as a source would reveal); a leaf carries its own B.
#[test]
fn each_element_knows_the_least_and_the_range_of_its_leaves() {
    let scene = presets::cornell();
    let run = hierarchy::run(&scene, &HierarchyConfig::default()).unwrap();
    let h = &run.hierarchy;
    // Children before parents: arena order puts every child after its parent.
    let n = h.elements().len();
    let mut lo = vec![Rgb([Real::INFINITY; 3]); n];
    let mut hi = vec![Rgb([Real::NEG_INFINITY; 3]); n];
    for i in (0..n).rev() {
        let e = &h.elements()[i];
        let id = radiosity::hierarchy::ElementId(i as u32);
        if let Some(children) = h.children(id) {
            for c in children {
                lo[i] = lo[i].min(lo[c.index()]);
                hi[i] = hi[i].max(hi[c.index()]);
            }
        } else if e.covered < 1.0 {
            lo[i] = e.radiosity;
            hi[i] = e.radiosity;
        }
        if lo[i].0[0].is_finite() {
            assert_eq!(e.radiosity_min, lo[i], "element {i}");
            assert_eq!(e.radiosity_spread, hi[i] - lo[i], "element {i}");
        } else {
            // Wholly covered: its own B, no spread.
            assert_eq!(e.radiosity_min, e.radiosity, "element {i}");
            assert_eq!(e.radiosity_spread, Rgb::ZERO, "element {i}");
        }
    }
}

/// When visibility dominates a bf-delta link's error, the shadowed side is
/// split: the end whose leaves' radiosity varies more relative to its mean,
/// unless it is already SHADOW_SIDE_AREA_RATIO times smaller; else the larger.
#[test]
fn a_visibility_split_goes_to_the_shadowed_side() {
    use radiosity::hierarchy::{
        BfDeltaOracle, ClosureGroup, ElementId, Link, Oracle, SHADOW_SIDE_AREA_RATIO, Split,
        Verdict, relative_spread,
    };
    let scene = presets::cornell();
    let h = Hierarchy::roots_of(&scene);
    let oracle = BfDeltaOracle::new(scene.emitted_power(), scene.total_area(), 2);
    // Two white elements of equal area, B = 0.2, linked with half their rays
    // blocked: the visibility term dominates.
    let mut r = *h.element(ElementId(0));
    let mut s = r;
    for e in [&mut r, &mut s] {
        e.radiosity = Rgb([0.2; 3]);
        e.radiosity_spread = Rgb::ZERO;
    }
    let link = Link::new(
        (ElementId(0), ElementId(1)),
        0.05,
        0.05,
        0.0,
        0.5,
        Verdict::Partial,
        true,
        ClosureGroup::Far,
    );
    let with = |r_spread: Real, s_spread: Real, s_area: Real| {
        let (mut r, mut s) = (r, s);
        r.radiosity_spread = Rgb([r_spread; 3]);
        s.radiosity_spread = Rgb([s_spread; 3]);
        s.area = s_area;
        oracle.split(&link, &r, &s)
    };
    let a = r.area;
    assert_eq!(relative_spread(&r), 0.0);
    // A penumbra across the receiver: split it, even when it is a little smaller.
    assert_eq!(with(0.1, 0.0, a), Split::Receiver);
    assert_eq!(with(0.1, 0.0, 3.0 * a), Split::Receiver);
    // A source partly hidden (its visible part brighter than the rest).
    assert_eq!(with(0.0, 0.1, a), Split::Source);
    // The shadowed side already far smaller, or no sign of a shadow: the larger.
    assert_eq!(
        with(0.1, 0.0, 2.0 * SHADOW_SIDE_AREA_RATIO * a),
        Split::Larger
    );
    assert_eq!(with(0.0, 0.0, a), Split::Larger);
}

/// The default solve of the Cornell box, whose blocks put shadow boundaries
/// across coarse receivers.
fn cornell_default() -> hierarchy::HierarchyRun {
    hierarchy::run(&presets::cornell(), &HierarchyConfig::default()).unwrap()
}

#[test]
fn leaf_links_tile_the_leaves_below_each_handed_down_link() {
    let run = cornell_default();
    let h = &run.hierarchy;
    let links = h.links();
    assert_eq!(run.report.stats.leaf_links, h.leaf_links().count() as u64);
    assert!(
        run.report.stats.leaf_links > 0,
        "the box hands no link down"
    );
    // Per handed-down link: the leaves that gather it.
    let mut gathered: Vec<Vec<u32>> = vec![Vec::new(); links.len()];
    for (leaf, link, f, vis) in h.leaf_links() {
        assert!(h.element(leaf).is_leaf());
        // F is the leaf's own: exact point-to-polygon at its centroid (to f32).
        let e = h.element(leaf);
        let source = h.element(links[link as usize].source);
        let exact = analytic::point_to_polygon(e.centroid, e.normal, &source.polygon);
        assert!(
            (f as Real - exact).abs() <= 1e-6 * exact.max(1e-3),
            "leaf link F {f} against {exact}"
        );
        // V̂ over the leaf's open fraction relative to where it settled: ≥ 0,
        // and ≤ 1 where nothing below the receiver is covered.
        assert!(vis.is_finite() && vis >= 0.0, "V̂ {vis}");
        assert!(
            h.handed_down(link as usize),
            "link {link} is gathered twice"
        );
        gathered[link as usize].push(leaf.0);
    }
    for (i, l) in links.iter().enumerate() {
        if !h.handed_down(i) {
            assert!(gathered[i].is_empty());
            continue;
        }
        assert!(
            !h.element(l.receiver).is_leaf(),
            "link {i} handed down from a leaf"
        );
        // Exactly the leaves below the receiver, each once.
        let mut below = Vec::new();
        let mut stack = vec![l.receiver];
        while let Some(e) = stack.pop() {
            match h.children(e) {
                Some(c) => stack.extend(c),
                None => below.push(e.0),
            }
        }
        below.sort_unstable();
        let mut got = gathered[i].clone();
        got.sort_unstable();
        assert_eq!(got, below, "link {i}");
    }
}

#[test]
fn leaf_visibility_is_unbiased_against_the_links_own() {
    // For a handed-down link over a receiver with nothing covered below it,
    // the link's V and each leaf's V̂ are kernel-weighted visibilities, ratio
    // estimates of F_occ / F over the receiver and over the leaf. Weighted by
    // each leaf's unoccluded transport A·F, the leaves' V̂ estimate what the
    // link's V does, F_occ(receiver) / F(receiver), and no ray that gives a
    // value also decides anything: their difference averages to zero over
    // the links, to the sampling error: |mean| ≤ 4 standard errors. (Where
    // leaves are covered, V̂ is rescaled by open fractions that the covered
    // test estimates from four points per leaf, and the link's V counts
    // covered points as blocked: the two need not agree there.)
    //
    // Both are ratio estimates, Σ K·v / Σ K over their own segments, biased
    // by O(1/n) in the n = k² segments, by an amount that depends on how
    // much the kernel varies over the pair: a coarse receiver's more than
    // its leaves'. At the default k = 2 (4 segments) that difference is
    // several standard errors of this test, so it runs at k = 4.
    let config = HierarchyConfig {
        link_samples: 4,
        ..HierarchyConfig::default()
    };
    let run = hierarchy::run(&presets::cornell(), &config).unwrap();
    let h = &run.hierarchy;
    let links = h.links();
    let mut weighted = vec![(0.0, 0.0, false); links.len()];
    for (leaf, link, f, vis) in h.leaf_links() {
        let e = h.element(leaf);
        let acc = &mut weighted[link as usize];
        acc.0 += e.area * f as Real * vis as Real;
        acc.1 += e.area * f as Real;
        acc.2 |= e.covered > 0.0;
    }
    let d: Vec<Real> = links
        .iter()
        .zip(&weighted)
        .filter(|(_, (_, w, covered))| *w > 0.0 && !covered)
        .map(|(l, (wv, w, _))| wv / w - l.vis() as Real)
        .collect();
    let n = d.len() as Real;
    assert!(n > 100.0, "{n} handed-down links");
    let mean = d.iter().sum::<Real>() / n;
    let var = d.iter().map(|x| (x - mean).powi(2)).sum::<Real>() / (n - 1.0);
    let se = (var / n).sqrt();
    assert!(
        mean.abs() <= 4.0 * se,
        "mean V̂ − V = {mean:.4} over {n} links, standard error {se:.4}"
    );
}

#[test]
fn a_run_that_stops_early_keeps_the_leaf_links_it_solved_with() {
    // At a loose tolerance the refine ↔ solve loop ends on a pass that splits
    // nothing; the hierarchy it returns must still hold the leaf links its B
    // was solved with, so that a sweep from it sees the same system: its
    // residual before the sweep is the last one the history recorded.
    let config = HierarchyConfig {
        stop: StopRule {
            tolerance: 1e-2,
            ..StopRule::default()
        },
        ..HierarchyConfig::default()
    };
    let mut run = hierarchy::run(&presets::cornell(), &config).unwrap();
    assert!(run.report.stats.leaf_links > 0);
    assert_eq!(
        run.report.stats.leaf_links,
        run.hierarchy.leaf_links().count() as u64
    );
    let last = run.report.history.last().unwrap().residual;
    let again = run.hierarchy.sweep(Iteration::GaussSeidel);
    assert!(
        (again - last).abs() <= 1e-12 * last,
        "recorded {last:e}, sweep from the returned hierarchy {again:e}"
    );
}

#[test]
fn leaf_links_count_against_the_link_budget() {
    // A budget that holds the default run's links but not its leaf links as
    // well is refused with the typed error, not wrapped or ignored.
    let scene = presets::cornell();
    let full = hierarchy::run(&scene, &HierarchyConfig::default()).unwrap();
    let (links, leaf) = (full.report.stats.links, full.report.stats.leaf_links);
    let config = HierarchyConfig {
        max_links: links + leaf / 2,
        ..HierarchyConfig::default()
    };
    match hierarchy::run(&scene, &config) {
        Err(HierarchyError::TooManyLinks { needed, max }) => {
            assert_eq!(max, links + leaf / 2);
            assert!(needed > max);
        }
        other => panic!(
            "expected TooManyLinks, got {:?}",
            other.map(|r| r.report.stats)
        ),
    }
}

/// The solve's own stopping bound on a region's mean irradiance: the
/// relative residual ‖E + ρG − B‖/‖E‖ (area-weighted L2 over the leaves) is
/// at most `tolerance`, so over leaves of area A_R the mean of |E + ρG − B|
/// is at most tolerance·‖E‖/√A_R, and G's by that over ρ.
fn region_bound(h: &Hierarchy, tolerance: Real, region_area: Real, rho: Real) -> Real {
    let e2: Real = h
        .leaves()
        .map(|l| {
            let e = h.element(l);
            e.area * e.emission.norm_squared()
        })
        .sum();
    tolerance * e2.sqrt() / region_area.sqrt() / rho
}

#[test]
fn gather_audit_of_the_furnace_is_exact_both_ways() {
    // Uniform radiosity B = E/(1 − ρ) everywhere: each leaf gathers Σ F·B = B
    // (the closure makes the link system exact), and the independent gather's
    // exact point form factors from any point of a closed cube sum to 1, so
    // both equal B to the solve's stopping bound, whatever the jitter.
    let scene = furnace();
    let run = hierarchy::run(&scene, &quick(OracleKind::BfDelta)).unwrap();
    let h = &run.hierarchy;
    let audit = hierarchy::audit_gather(h, &scene, &scene.bbox(), &Default::default());
    assert_eq!(
        audit.leaves,
        h.leaf_count(),
        "every leaf is open and inside"
    );
    let b = h.element(hierarchy::ElementId(0)).radiosity;
    let bound = region_bound(h, 1e-6, audit.area, 0.5) + 1e-9 * b.max_channel();
    for (what, got) in [
        ("solver", audit.solver()),
        ("independent", audit.independent()),
    ] {
        for c in 0..3 {
            assert!(
                (got.0[c] - b.0[c]).abs() <= bound,
                "{what}: gathered {:?}, B {:?} (bound {bound:.2e})",
                got,
                b
            );
        }
    }
    assert_eq!(
        audit.sources.len(),
        6,
        "each face receives from the five others"
    );
}

#[test]
fn gather_audit_adds_up_to_what_the_solve_gathered() {
    // At convergence a leaf's B = E + ρ·G, so the audit's replay of the
    // solve's gather over a region (links on each path, leaf links, closure
    // and open-area factors, cluster links) must give the region's mean of
    // (B − E)/ρ, to the solve's stopping bound: any path the replay missed
    // would show as a gap.
    let scene = presets::cornell();
    let run = hierarchy::run(&scene, &HierarchyConfig::default()).unwrap();
    let h = &run.hierarchy;
    let floor = radiosity::geometry::Aabb {
        min: radiosity::math::Vec3::new(-1.0, -1e-6, -1.0),
        max: radiosity::math::Vec3::new(1e3, 1e-6, 1e3),
    };
    let audit = hierarchy::audit_gather(
        h,
        &scene,
        &floor,
        &hierarchy::AuditOptions {
            points: 1,
            rays: 1,
            seed: 0,
        },
    );
    assert!(audit.leaves > 100, "{} floor leaves", audit.leaves);
    let (mut area, mut g) = (0.0, Rgb::ZERO);
    let mut rho: Real = 1.0;
    for l in h.leaves() {
        let e = h.element(l);
        let c = e.centroid;
        if c.y.abs() <= 1e-6 && e.covered <= 0.0 {
            area += e.area;
            for k in 0..3 {
                g.0[k] += e.area * (e.radiosity.0[k] - e.emission.0[k]) / e.reflectance.0[k];
                rho = rho.min(e.reflectance.0[k]);
            }
        }
    }
    assert!((area - audit.area).abs() <= 1e-9 * area);
    let want = g / area;
    let bound = region_bound(h, run.report.final_residual(), area, rho);
    let got = audit.solver();
    for k in 0..3 {
        assert!(
            (got.0[k] - want.0[k]).abs() <= bound,
            "the audit's replay gives {got:?}, the solve {want:?} (bound {bound:.2e})"
        );
    }
}
