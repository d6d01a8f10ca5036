//! Power balance: the power emitted equals the power absorbed plus, in an open
//! scene, the power that escapes. Absorbed power comes from the solution
//! (Σ A (1 − ρ) H with H = (B − E)/ρ per element); escaped power is measured
//! independently of every form factor, by cosine-distributed rays from each
//! element that leave the scene (Σ A B p_escape). Neither side is the
//! solver's residual: the balance holds only if the form factors close and
//! are reciprocal, and if the solver puts the light where it goes.

use radiosity::classic::{self, ClassicConfig, ClassicKernel, DenseMethod};
use radiosity::geometry::{Bvh, Rng, cosine_direction, warp_to_polygon};
use radiosity::hierarchy::{self, HierarchyConfig};
use radiosity::math::{Real, Rgb};
use radiosity::scene::presets::{self, FurnaceParams};
use radiosity::scene::{Material, Scene};
use radiosity::solution::Solution;

/// Emitted, absorbed and escaped power (channel sums), and the standard error
/// of the escaped power's Monte Carlo estimate.
struct Balance {
    emitted: Real,
    absorbed: Real,
    escaped: Real,
    escaped_sigma: Real,
}

/// The power balance of `solution` on `scene`, with about `rays` escape rays
/// in all, shared among the elements by the power each sends out (at least 16
/// each), which keeps the estimate's variance low.
fn balance(scene: &Scene, solution: &Solution, rays: usize, seed: u64) -> Balance {
    let bvh = Bvh::build(&scene.polygons());
    let leaving_power =
        |e: &radiosity::solution::SolvedElement| e.polygon.area() * e.radiosity.sum();
    let total: Real = solution.elements.iter().map(leaving_power).sum();
    let (mut emitted, mut absorbed, mut escaped, mut var) = (0.0, 0.0, 0.0, 0.0);
    for (i, e) in solution.elements.iter().enumerate() {
        let rays = ((rays as Real * leaving_power(e) / total).ceil() as usize).max(16);
        let m = scene.material_of(e.patch as usize);
        let area = e.polygon.area();
        let emission = m.emission * std::f64::consts::PI;
        let h = (e.radiosity - emission).zip(m.reflectance, |x, r| x / r);
        emitted += area * emission.sum();
        absorbed += area * (h * (Rgb::ONE - m.reflectance)).sum();
        let n = e.polygon.normal();
        let mut rng = Rng::with_stream(seed, i as u64);
        let mut out = 0usize;
        for _ in 0..rays {
            let p = warp_to_polygon(&e.polygon, rng.next_real(), rng.next_real()).point;
            let d = cosine_direction(n, &mut rng);
            if bvh
                .closest_hit(p, d, 1e-9, Real::INFINITY, e.patch)
                .is_none()
            {
                out += 1;
            }
        }
        let p = out as Real / rays as Real;
        let leaving = area * e.radiosity.sum();
        escaped += leaving * p;
        var += leaving * leaving * p * (1.0 - p) / rays as Real;
    }
    Balance {
        emitted,
        absorbed,
        escaped,
        escaped_sigma: var.sqrt(),
    }
}

/// A closed cube whose floor alone emits: B is far from uniform, so the
/// balance tests closure and reciprocity, not only row sums.
fn closed_box_lit_from_one_face() -> Scene {
    let mut scene = presets::furnace(FurnaceParams::default());
    let dark = scene.materials.len() as u32;
    let lit = scene.materials[0].clone();
    scene.materials.push(Material {
        emission: Rgb::ZERO,
        ..lit
    });
    for p in scene.patches.iter_mut().skip(1) {
        p.material = dark;
    }
    scene
}

/// The Cornell box without its blocks: an open box whose inside is convex,
/// so every pair of elements sees each other unoccluded (V = 1 exactly).
fn open_empty_cornell_box() -> Scene {
    let mut scene = presets::cornell();
    let surfaces = scene.surfaces.clone();
    scene
        .patches
        .retain(|p| !surfaces[p.surface as usize].name.contains("block"));
    scene
}

/// A direct classical solve with order-16 Gauss–Legendre quadrature of the
/// exact inner kernel and no visibility test (right for convex scenes).
fn classical_quadrature(scene: &Scene, max_edge: Real) -> Solution {
    let config = ClassicConfig {
        max_edge: Some(max_edge),
        kernel: ClassicKernel::Quadrature { order: 16 },
        method: DenseMethod::Direct,
        visibility_samples: 0,
        ..Default::default()
    };
    classic::run(scene, &config).unwrap().solution
}

#[test]
fn closed_box_absorbs_what_it_emits_classical() {
    let scene = closed_box_lit_from_one_face();
    let b = balance(&scene, &classical_quadrature(&scene, 0.25), 16, 0);
    // Nothing escapes a closed cube (every ray hits a face).
    assert_eq!(b.escaped, 0.0);
    // Order-16 quadrature is within 1e-8 of the exact factor even between
    // elements that share an edge at an angle (a 90° hinge is the worst pair
    // here), so with ≤ 16 such neighbours per element the rows close and
    // reciprocity holds to below 1e-6 of the emitted power.
    let rel = (b.absorbed - b.emitted).abs() / b.emitted;
    assert!(
        rel < 1e-6,
        "emitted {} absorbed {} ({rel:e})",
        b.emitted,
        b.absorbed
    );
}

#[test]
fn closed_box_absorbs_what_it_emits_hierarchical() {
    // The hierarchy's links are not reciprocal (each link's F is a point rule
    // at the receiver, and the leaf closure scales rows, not columns), so
    // unlike the classical quadrature above nothing makes Σ_i A_i F_ij = A_j
    // hold exactly, and the balance is a real test of where the light goes:
    // a link system that sent too much light one way would absorb more than
    // is emitted. (In the furnace, where B is uniform, the balance would be
    // the area-weighted residual again.)
    let scene = closed_box_lit_from_one_face();
    let run = hierarchy::run(&scene, &HierarchyConfig::default()).unwrap();
    let b = balance(&scene, &run.solution, 16, 3);
    assert_eq!(b.escaped, 0.0, "every ray hits a face of the closed cube");
    // The bound is the hierarchy's stated accuracy on big surfaces (every face
    // here is 1/6 of the area): 1 % of each element's B. Absorbed power is
    // Σ A (1 − ρ)(B − E)/ρ, so an error δB = 0.01·B moves it by at most
    // 0.01·Σ A (1 − ρ) B/ρ.
    let bound: Real = 0.01
        * run
            .solution
            .elements
            .iter()
            .map(|e| {
                let m = scene.material_of(e.patch as usize);
                let w = (Rgb::ONE - m.reflectance).zip(m.reflectance, |a, r| a / r);
                e.polygon.area() * (e.radiosity * w).sum()
            })
            .sum::<Real>();
    let imbalance = b.absorbed - b.emitted;
    eprintln!(
        "emitted {:.6e} absorbed {:.6e}: imbalance {:.3e} of the emitted power, bound {:.3e}",
        b.emitted,
        b.absorbed,
        imbalance / b.emitted,
        bound / b.emitted
    );
    assert!(
        imbalance.abs() <= bound,
        "imbalance {imbalance:e} > {bound:e}"
    );
}

#[test]
fn open_box_absorbs_what_does_not_escape_classical() {
    let scene = open_empty_cornell_box();
    let b = balance(&scene, &classical_quadrature(&scene, 140.0), 4_000_000, 1);
    let imbalance = b.emitted - b.absorbed - b.escaped;
    eprintln!(
        "emitted {:.6e} absorbed {:.6e} escaped {:.6e} ± {:.2e}: imbalance {:.2e}",
        b.emitted, b.absorbed, b.escaped, b.escaped_sigma, imbalance
    );
    // The escape rays' 3σ, plus the quadrature's 1e-6 (as in the closed box).
    assert!(
        imbalance.abs() <= 3.0 * b.escaped_sigma + 1e-6 * b.emitted,
        "imbalance {imbalance:e} against σ {:e}",
        b.escaped_sigma
    );
    // A real test: a good share of the light escapes through the open front.
    assert!(b.escaped > 10.0 * b.escaped_sigma);
}

#[test]
fn cornell_box_balances_with_the_hierarchy() {
    let scene = presets::cornell();
    let run = hierarchy::run(&scene, &HierarchyConfig::default()).unwrap();
    let b = balance(&scene, &run.solution, 2_000_000, 2);
    let imbalance = b.emitted - b.absorbed - b.escaped;
    eprintln!(
        "emitted {:.6e} absorbed {:.6e} escaped {:.6e} ± {:.2e}: imbalance {:.3}%",
        b.emitted,
        b.absorbed,
        b.escaped,
        b.escaped_sigma,
        100.0 * imbalance / b.emitted
    );
    // Absorbed and escaped power inherit the radiosity's error, which the
    // hierarchy's defaults state as 1 % on the big surfaces (tests/accuracy.rs)
    // that carry nearly all of both; plus the escape rays' 3σ.
    let bound = 0.01 * (b.absorbed + b.escaped) + 3.0 * b.escaped_sigma;
    assert!(
        imbalance.abs() <= bound,
        "imbalance {imbalance:e} > {bound:e}"
    );
}
