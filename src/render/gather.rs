//! The final gather: an image from a radiosity solution with the direct light
//! computed at each pixel's visible point (Reichert 1992; Lischinski, Tampieri
//! & Greenberg 1993, §5; Smits 1994, ch. 6).
//!
//! At the point x on patch i with normal n that a camera sample sees,
//!
//! L(x) = Le(i) + ρ(i)/π · Σₑ π·Le(e)·F(x → e)·V(x, e) + ρ(i) · ⟨L_r(y)⟩,
//!
//! - **direct**: for each emitter e ≠ i, the exact point-to-polygon form factor
//!   F(x → e) (unoccluded, [`crate::form_factor::analytic::point_to_polygon`])
//!   times its visible share V, estimated from k × k stratified points y on e
//!   as Σ K·v / Σ K with the kernel K = cos θₓ cos θ_y / r² (the ratio estimate
//!   the form factors use, consistent, O(1/k²) bias), v from a shadow ray
//!   through the scene's own polygons;
//! - **indirect**: one bounce gathered from the solution, the mean over
//!   cosine-distributed rays of the reflected radiance L_r = L_mesh − Le at
//!   their nearest hit on the solution's mesh (interpolated vertex radiance);
//!   back faces give 0. The rays are stratified over a × b cells of the
//!   unit square (a·b rays), each cell again over the pixel's camera samples,
//!   so that a pixel's samples together stratify (a·aa) × (b·aa) cells. Cosine sampling makes ρ·⟨L_r⟩ the unbiased estimate of
//!   ρ/π ∫ L_r cos θ dω.
//!
//! Emission is counted once: at the visible point, and in the direct term; the
//! gather rays read only reflected light. In a closed furnace (every face
//! emitting Le, reflectance ρ) every term is exact and the image is
//! Le/(1 − ρ) at every pixel with no noise. Deterministic per seed: each pixel
//! draws from its own stream ([`MeshRenderer::render_with`]).

use super::camera::PinholeCamera;
use super::locate::MeshLocator;
use super::raycast::{MeshRenderer, PixelSample, RenderOptions, Rendering};
use crate::form_factor::analytic::point_to_polygon;
use crate::form_factor::point_visibility;
use crate::geometry::sampling::cosine_direction_in;
use crate::geometry::{Bvh, NO_PRIMITIVE, Rng};
use crate::math::{PI, Real, Rgb, Vec3};
use crate::mesh::Mesh;
use crate::progress::Progress;
use crate::scene::Scene;

/// Sample counts of the gather.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GatherOptions {
    /// Cosine-distributed rays per camera sample for the indirect light,
    /// stratified jointly over the pixel's samples (default: 8; 0 leaves
    /// indirect light out).
    pub rays: u32,
    /// k: k × k stratified shadow rays per emitter per camera sample
    /// (default: 3; 0 turns visibility off, V = 1, right only where nothing
    /// stands between a point and the emitters).
    pub shadow_side: u32,
}

impl Default for GatherOptions {
    fn default() -> Self {
        // Chosen on the suite's tuning half (README, "Final gather").
        GatherOptions {
            rays: 8,
            shadow_side: 3,
        }
    }
}

/// Where one camera sample's gather rays go: ray r in cell
/// [`Strata::cell`]`(r)` of a grid of (a·aa) × (b·aa) cells of the unit square.
struct Strata {
    a: u32,
    side: u32,
    /// The sample's sub-cell within each of the a × b cells.
    sub: (u32, u32),
    /// A cell's width and height.
    size: (Real, Real),
}

impl Strata {
    fn new(rays: u32, sample: PixelSample) -> Strata {
        let (a, b) = grid(rays);
        let side = sample.side.max(1);
        let sub = (sample.index * (2 * side + 1)) % (side * side);
        Strata {
            a,
            side,
            sub: (sub % side, sub / side),
            size: (
                1.0 / (a as Real * side as Real),
                1.0 / (b as Real * side as Real),
            ),
        }
    }

    /// The cell (column, row) of ray `r`.
    fn cell(&self, r: u32) -> (u32, u32) {
        (
            (r % self.a) * self.side + self.sub.0,
            (r / self.a) * self.side + self.sub.1,
        )
    }
}

/// The a × b stratification grid of `rays` directions: a·b = rays, a the
/// largest divisor of `rays` at most √rays (a square grid when rays is one).
fn grid(rays: u32) -> (u32, u32) {
    let a = (1..=rays.max(1))
        .take_while(|a| a * a <= rays)
        .filter(|a| rays % a == 0)
        .last()
        .unwrap_or(1);
    (a, rays.max(1) / a)
}

/// Why a gather cannot run on a mesh and a scene.
#[derive(Debug, thiserror::Error)]
pub enum GatherError {
    /// The mesh was not solved from this scene.
    #[error(
        "the mesh does not belong to scene `{scene}`: triangle {triangle} lies on patch {patch} \
         of surface {mesh_surface}, but {found}; pass the scene the mesh was solved from \
         (with --keep-patches if the solve had it)"
    )]
    Mismatch {
        /// The scene's name.
        scene: String,
        /// The first triangle that does not fit.
        triangle: usize,
        /// Its patch index.
        patch: u32,
        /// Its surface index in the mesh.
        mesh_surface: u32,
        /// What the scene has instead.
        found: String,
    },
}

/// A solution's mesh with its scene, ready to render final-gather views.
pub struct Gatherer<'a> {
    mesh: &'a Mesh,
    scene: &'a Scene,
    renderer: MeshRenderer<'a>,
    /// The scene's polygons, for shadow and gather rays (ids are patch indices).
    shadows: Bvh,
    /// Where a gather ray's hit lies among its patch's mesh triangles.
    locator: MeshLocator<'a>,
    normals: Vec<Vec3>,
    emitters: Vec<u32>,
    /// Offset of gather rays from their surface (scene scale × 1e-9).
    t_min: Real,
}

impl<'a> Gatherer<'a> {
    /// Checks that every triangle of `mesh` lies on a patch of `scene` with
    /// the same surface, and builds both BVHs.
    pub fn new(mesh: &'a Mesh, scene: &'a Scene) -> Result<Gatherer<'a>, GatherError> {
        for (t, (&patch, &surface)) in mesh
            .triangle_patch
            .iter()
            .zip(&mesh.triangle_surface)
            .enumerate()
        {
            let found = match scene.patches.get(patch as usize) {
                None => Some(format!("the scene has {} patches", scene.patches.len())),
                Some(p) if p.surface != surface => Some(format!(
                    "the scene's patch {patch} is on surface {}",
                    p.surface
                )),
                Some(_) => None,
            };
            if let Some(found) = found {
                return Err(GatherError::Mismatch {
                    scene: scene.name.clone(),
                    triangle: t,
                    patch,
                    mesh_surface: surface,
                    found,
                });
            }
        }
        let normals: Vec<Vec3> = scene.patches.iter().map(|p| p.polygon.normal()).collect();
        Ok(Gatherer {
            mesh,
            scene,
            renderer: MeshRenderer::new(mesh),
            shadows: Bvh::build(&scene.polygons()),
            locator: MeshLocator::new(mesh, &normals),
            normals,
            emitters: scene.emitters().map(|i| i as u32).collect(),
            t_min: 1e-9 * scene.bbox().diagonal(),
        })
    }

    /// The view of `camera`, `opts.aa`² camera samples per pixel, each shaded
    /// by the gather.
    pub fn render(
        &self,
        camera: &PinholeCamera,
        opts: &RenderOptions,
        gather: &GatherOptions,
        progress: &dyn Progress,
    ) -> Rendering {
        self.renderer
            .render_with(camera, opts, progress, &|dir, sample, rng| {
                let (tri, t, _) = self.renderer.hit(camera.eye, dir, 0.0, NO_PRIMITIVE)?;
                let patch = self.mesh.triangle_patch[tri as usize];
                let n = self.normals[patch as usize];
                if n.dot(dir) >= 0.0 {
                    // One-sided, as the solution: a back face is black.
                    return Some(Rgb::ZERO);
                }
                Some(self.radiance(camera.eye + dir * t, patch, gather, sample, rng))
            })
    }

    /// The radiance leaving point `x` of `patch`, for camera sample `sample`
    /// of its pixel.
    fn radiance(
        &self,
        x: Vec3,
        patch: u32,
        opts: &GatherOptions,
        sample: PixelSample,
        rng: &mut Rng,
    ) -> Rgb {
        let le = self.scene.material_of(patch as usize).emission;
        let rho = self.scene.reflectance(patch as usize);
        if rho.is_black() {
            return le;
        }
        let n = self.normals[patch as usize];
        // Direct: Σ Le·F·V, the irradiance over π.
        let mut direct = Rgb::ZERO;
        for &e in &self.emitters {
            if e == patch {
                continue;
            }
            let poly = &self.scene.patches[e as usize].polygon;
            let f = point_to_polygon(x, n, poly);
            if f <= 0.0 {
                continue;
            }
            let v = self.visible_share(x, n, patch, e, opts.shadow_side, rng);
            direct += self.scene.material_of(e as usize).emission * (PI * f * v);
        }
        // Indirect: the mean reflected radiance over cosine-distributed rays,
        // stratified over a × b cells of the unit square (a·b = the rays, a
        // the largest divisor at most √rays), and each cell over the pixel's
        // aa × aa samples: sample s takes sub-cell σ(s) of every cell, so
        // that each sample alone is stratified a × b (right where a pixel's
        // samples see different surfaces) and the pixel's samples together
        // (a·aa) × (b·aa). σ(s) = s·(2·aa + 1) mod aa² is a bijection (2·aa + 1
        // is prime to aa²) that keeps a sample's sub-cell apart from its
        // place in the pixel.
        let mut indirect = Rgb::ZERO;
        let strata = Strata::new(opts.rays, sample);
        let (t, b) = n.any_orthonormal_pair();
        for r in 0..opts.rays {
            let ((i, j), (du, dv)) = (strata.cell(r), strata.size);
            let u1 = (i as Real + rng.next_real()) * du;
            let u2 = (j as Real + rng.next_real()) * dv;
            let d = cosine_direction_in((t, b, n), u1, u2);
            // The nearest patch along the ray (few polygons), then the
            // mesh's radiance at that point of it.
            let Some(hit) = self
                .shadows
                .closest_hit(x, d, self.t_min, Real::INFINITY, patch)
            else {
                continue;
            };
            let q = hit.primitive;
            if self.normals[q as usize].dot(d) >= 0.0 {
                continue;
            }
            let Some(l) = self.locator.radiance(q, x + d * hit.t) else {
                continue;
            };
            let reflected = l - self.scene.material_of(q as usize).emission;
            indirect += reflected.map(|c| c.max(0.0));
        }
        if opts.rays > 0 {
            indirect = indirect / opts.rays as Real;
        }
        le + rho * (direct / PI + indirect)
    }

    /// The kernel-weighted visible share of emitter `e` from `x` on `patch`.
    fn visible_share(&self, x: Vec3, n: Vec3, patch: u32, e: u32, k: u32, rng: &mut Rng) -> Real {
        if k == 0 {
            return 1.0;
        }
        // Every sample below the horizon (F is a sliver) counts as unoccluded.
        point_visibility(
            &self.shadows,
            x,
            n,
            patch,
            &self.scene.patches[e as usize].polygon,
            self.normals[e as usize],
            e,
            k as usize,
            rng,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pixels_samples_share_out_every_gather_stratum_once() {
        for (rays, side) in [(8, 4), (16, 4), (6, 3), (7, 2), (1, 1), (9, 1)] {
            let (a, b) = grid(rays);
            assert_eq!(a * b, rays);
            assert!(a <= b && a * a <= rays);
            let mut seen = vec![0u32; (rays * side * side) as usize];
            for index in 0..side * side {
                let strata = Strata::new(rays, PixelSample { index, side });
                let mut coarse = vec![false; rays as usize];
                for r in 0..rays {
                    let (i, j) = strata.cell(r);
                    assert!(i < a * side && j < b * side);
                    seen[(j * a * side + i) as usize] += 1;
                    // Each sample alone visits every one of the a × b cells.
                    coarse[((j / side) * a + i / side) as usize] = true;
                }
                assert!(coarse.iter().all(|&c| c), "{rays} rays, sample {index}");
            }
            assert!(
                seen.iter().all(|&n| n == 1),
                "{rays} rays, aa {side}: {seen:?}"
            );
        }
    }
}
