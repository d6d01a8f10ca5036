//! Clustering (Smits, Arvo & Greenberg 1994; Sillion 1995): the cluster tree's
//! invariants, the furnace, links that grow linearly with far-apart objects,
//! agreement with the unclustered hierarchy, determinism and the link budget.

use radiosity::geometry::Polygon;
use radiosity::hierarchy::{
    self, ClusterTree, HierarchyConfig, HierarchyError, LEAF_MEMBERS, Node, PatchInfo,
};
use radiosity::math::{PI, Real, Rgb, Vec3};
use radiosity::scene::presets::{self, FurnaceParams, OfficeParams};
use radiosity::scene::{Material, Patch, Scene, Surface};
use radiosity::solve::StopRule;

fn clustered() -> HierarchyConfig {
    HierarchyConfig {
        clustering: true,
        ..HierarchyConfig::default()
    }
}

#[test]
fn the_cluster_tree_partitions_the_patches() {
    let scene = presets::office(OfficeParams::default());
    let patches: Vec<PatchInfo> = scene
        .patches
        .iter()
        .enumerate()
        .map(|(i, p)| PatchInfo {
            polygon: &p.polygon,
            reflectance: scene.reflectance(i),
        })
        .collect();
    let tree = ClusterTree::build(&patches);
    let n = scene.patches.len();
    let root = &tree.clusters[0];
    assert_eq!(root.members, (0, n as u32));
    let mut seen = vec![0; n];
    for (c, cl) in tree.clusters.iter().enumerate() {
        let members = tree.members_of(c);
        // Area and bounds cover the members; the sphere holds every vertex.
        let area: Real = members
            .iter()
            .map(|&p| scene.patches[p as usize].polygon.area())
            .sum();
        assert!((area - cl.area).abs() <= 1e-9 * area, "cluster {c}: area");
        for &p in members {
            for &v in scene.patches[p as usize].polygon.vertices() {
                assert!((v - cl.centre).length() <= cl.radius * (1.0 + 1e-12));
            }
        }
        // The children's patches tile the members, in order.
        let mut covered = 0;
        for &child in tree.children(c) {
            let got = tree.patches_of(child);
            assert_eq!(got, &members[covered..covered + got.len()], "cluster {c}");
            covered += got.len();
            match child.as_cluster() {
                Some(k) => assert_eq!(tree.clusters[k].parent as usize, c),
                None => {
                    let p = child.as_patch().unwrap();
                    seen[p] += 1;
                    assert_eq!(tree.patch_parent[p] as usize, c);
                }
            }
        }
        assert_eq!(covered, members.len(), "cluster {c}'s children");
        // Leaves hold at most LEAF_MEMBERS patches; inner clusters two clusters.
        let leaf = tree.children(c).iter().all(|k| k.as_patch().is_some());
        if leaf {
            assert!(members.len() <= LEAF_MEMBERS);
        } else {
            assert_eq!(tree.children(c).len(), 2);
            assert!(tree.children(c).iter().all(|k| k.as_cluster().is_some()));
        }
    }
    assert!(
        seen.iter().all(|&s| s == 1),
        "every patch in one leaf cluster"
    );
    assert_eq!(Node::patch(3).slot(n), 3);
    assert_eq!(Node::cluster(2).slot(n), n + 2);
}

/// The furnace's exact answer, E/(1 − ρ), from its parameters.
fn furnace_exact(p: &FurnaceParams) -> Real {
    PI * p.emission / (1.0 - p.reflectance)
}

#[test]
fn furnace_with_clustering_is_exact() {
    // The cube's six faces all touch: no two clusters are well separated, so
    // every pair of faces reaches the element hierarchy, whose leaf closure
    // makes uniform radiosity exact (as without clustering).
    let p = FurnaceParams::default();
    let scene = presets::furnace(p);
    let config = HierarchyConfig {
        stop: StopRule {
            tolerance: 1e-10,
            ..Default::default()
        },
        ..clustered()
    };
    let run = hierarchy::run(&scene, &config).unwrap();
    run.hierarchy.assert_well_formed();
    let c = run.hierarchy.clusters().expect("clustered");
    assert!(run.report.stats.clusters > 0);
    assert_eq!(c.pairs.len(), 15, "every pair of the six faces");
    let exact = furnace_exact(&p);
    for e in &run.solution.elements {
        for ch in 0..3 {
            // The iteration's error at tolerance 1e-10, as in the unclustered
            // furnace test (tests/hierarchy.rs), is below 1e-8 here.
            assert!((e.radiosity[ch] - exact).abs() <= 1e-8 * exact);
        }
    }
}

/// The furnace with every face cut into 4^k patches.
fn tessellated_furnace(p: FurnaceParams, k: u32) -> Scene {
    let mut scene = presets::furnace(p);
    for _ in 0..k {
        scene.patches = scene
            .patches
            .iter()
            .flat_map(|q| {
                q.polygon.split4().map(|polygon| Patch {
                    polygon,
                    material: q.material,
                    surface: q.surface,
                })
            })
            .collect();
    }
    scene
}

#[test]
fn tessellated_furnace_with_cluster_links_meets_the_hierarchys_targets() {
    // 6 × 64 patches: opposite faces' clusters are well separated, so cluster
    // links carry part of the light, unclosed (a leaf's exact form factor to
    // a cluster would cost one evaluation per patch). Uniform B = E/(1 − ρ)
    // then solves the system only to the cluster links' transport error,
    // which the oracle bounds no better than the hierarchy's stated targets
    // (README "Accuracy"): each face, 1/6 of the area, within the
    // big-surface target (1 %), the area-weighted error within 0.5 %, and
    // every leaf within the every-surface target (3 %).
    let p = FurnaceParams::default();
    let scene = tessellated_furnace(p, 3);
    let run = hierarchy::run(&scene, &clustered()).unwrap();
    run.hierarchy.assert_well_formed();
    let stats = run.report.stats;
    assert!(
        stats.cluster_links > 0,
        "cluster links must carry light here"
    );
    let exact = furnace_exact(&p);
    let (mut sum2, mut area) = (0.0, 0.0);
    let mut faces: Vec<(Vec3, Real, Real)> = Vec::new();
    for e in &run.solution.elements {
        let a = e.polygon.area();
        let b = e.radiosity.0.iter().sum::<Real>() / 3.0;
        let rel = (b - exact) / exact;
        assert!(
            rel.abs() <= 0.03,
            "leaf at {}: {:+.3} %",
            e.polygon.centroid(),
            100.0 * rel
        );
        sum2 += a * rel * rel;
        area += a;
        let n = e.polygon.normal();
        match faces.iter_mut().find(|f| f.0.dot(n) > 0.99) {
            Some(f) => {
                f.1 += a * b;
                f.2 += a;
            }
            None => faces.push((n, a * b, a)),
        }
    }
    assert_eq!(faces.len(), 6);
    for (n, ab, a) in faces {
        let rel = (ab / a - exact) / exact;
        assert!(rel.abs() <= 0.01, "face {n}: {:+.3} %", 100.0 * rel);
    }
    let mean = (sum2 / area).sqrt();
    assert!(mean <= 0.005, "area-weighted {:.3} %", 100.0 * mean);
}

/// `n` × `n` small squares 10 apart on a plane, each facing its own way,
/// under one small emitter: objects far apart relative to their size.
fn scattered_squares(n: usize) -> Scene {
    let mut patches = Vec::new();
    let square = |c: Vec3, normal: Vec3, half: Real| {
        let (t, b) = normal.any_orthonormal_pair();
        Polygon::quad(
            c - t * half - b * half,
            c + t * half - b * half,
            c + t * half + b * half,
            c - t * half + b * half,
        )
    };
    for i in 0..n * n {
        let (x, z) = ((i % n) as Real * 10.0, (i / n) as Real * 10.0);
        let a = i as Real * 2.399_963; // the golden angle: no two alike
        let normal = Vec3::new(a.cos() * 0.6, 0.8, a.sin() * 0.6).normalize();
        patches.push(Patch {
            polygon: square(Vec3::new(x, 0.0, z), normal, 0.5),
            material: 0,
            surface: 0,
        });
    }
    let mid = (n as Real - 1.0) * 5.0;
    patches.push(Patch {
        polygon: square(Vec3::new(mid, 40.0, mid), -Vec3::Y, 1.0),
        material: 1,
        surface: 1,
    });
    Scene {
        name: format!("scattered_{n}x{n}"),
        patches,
        materials: vec![
            Material::diffuse("grey", Rgb::splat(0.5)),
            Material::emitter("light", Rgb::splat(0.0), Rgb::splat(100.0)),
        ],
        surfaces: vec![
            Surface {
                name: "squares".into(),
            },
            Surface {
                name: "light".into(),
            },
        ],
        camera: None,
    }
}

#[test]
fn links_grow_linearly_with_far_apart_objects() {
    // N = 256 and 4× more objects: pairwise linking would make 16× the
    // links. A cluster links to a bounded number of well-separated others
    // at each level (the fast multipole method's interaction list), so the
    // links grow as N, 4×. The bound, 8×, is the geometric mean of linear
    // and quadratic growth: room for the tree's boundary effects, and a
    // failure for anything nearer n² than n.
    let links = |n: usize| {
        let run = hierarchy::run(&scattered_squares(n), &clustered()).unwrap();
        let s = run.report.stats;
        (s.links + s.cluster_links, run)
    };
    let (small, _) = links(16);
    let (large, run) = links(32);
    run.hierarchy.assert_well_formed();
    let growth = large as Real / small as Real;
    assert!(
        growth <= 8.0,
        "links grew {growth:.1}× ({small} → {large}) for 4× the objects"
    );
}

#[test]
fn clustering_on_and_off_agree_on_the_cornell_box() {
    // Both must meet the suite's targets against Mitsuba (tests/suite.rs);
    // here they must agree with each other within the hierarchy's
    // big-surface target, 1 %, on every surface.
    let scene = presets::cornell();
    let on = hierarchy::run(&scene, &clustered()).unwrap();
    let off = hierarchy::run(
        &scene,
        &HierarchyConfig {
            clustering: false,
            ..HierarchyConfig::default()
        },
    )
    .unwrap();
    on.hierarchy.assert_well_formed();
    let (a, b) = (
        on.solution.surface_radiance(&scene),
        off.solution.surface_radiance(&scene),
    );
    for (x, y) in a.iter().zip(&b) {
        let (sx, sy): (Real, Real) = (x.radiance.0.iter().sum(), y.radiance.0.iter().sum());
        assert!(
            (sx - sy).abs() <= 0.01 * sy,
            "{}: clustering on {sx}, off {sy}",
            x.name
        );
    }
}

#[test]
fn clustering_gives_the_same_bits_on_any_thread_count() {
    let scene = tessellated_furnace(FurnaceParams::default(), 2);
    crate::hierarchy::same_bits_on_any_thread_count(&scene, &clustered());
}

#[test]
fn clustering_over_the_link_budget_is_a_typed_error() {
    let config = HierarchyConfig {
        max_links: 10,
        ..clustered()
    };
    match hierarchy::run(&presets::cornell(), &config) {
        Err(HierarchyError::TooManyLinks { max: 10, .. }) => {}
        other => panic!(
            "expected TooManyLinks, got {:?}",
            other.map(|r| r.report.stats)
        ),
    }
}

#[test]
fn link_and_cluster_sizes_are_the_ones_the_readme_states() {
    // README "Clustering": a cluster link 84 B (the link, 44 B, and its two
    // 20 B gather entries), a cluster 136 B, an element link 24 B (issue
    // 14's target: at most 24 B).
    assert_eq!(hierarchy::Clusters::LINK_BYTES, 84);
    assert_eq!(hierarchy::Clusters::CLUSTER_BYTES, 136);
    assert_eq!(hierarchy::Hierarchy::link_bytes(), 24);
}
