//! Ray casting the radiosity mesh: one closest-hit query per sample through the
//! BVH of the mesh's triangles, radiance interpolated with the hit's barycentrics
//! (Gouraud shading of the reconstructed vertex radiance), N × N stratified
//! jittered samples per pixel averaged with a box filter.

use super::camera::PinholeCamera;
use super::image::HdrImage;
use crate::geometry::{Bvh, NO_PRIMITIVE, Rng};
use crate::math::{Real, Rgb, Vec3};
use crate::mesh::Mesh;
use crate::progress::{Progress, Quiet};
use rayon::prelude::*;

/// Options of [`MeshRenderer::render`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// N: N × N stratified samples per pixel (default: 4).
    pub aa: u32,
    /// Seed of the jitter inside each stratum (default: 0).
    pub seed: u64,
    /// Show back faces black, as the one-sided radiosity solution sees them
    /// (default: true). Off, both sides show the front's radiance.
    pub cull_back: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            aa: 4,
            seed: 0,
            cull_back: true,
        }
    }
}

/// A rendered image and the fraction of each pixel's samples that hit the mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Rendering {
    /// Linear radiance.
    pub image: HdrImage,
    /// Per pixel, the fraction of samples that hit something (1: no background).
    pub coverage: Vec<Real>,
}

impl Rendering {
    /// The number of pixels where some sample hit nothing (saw the black background).
    pub fn background_pixels(&self) -> usize {
        self.coverage.iter().filter(|&&c| c < 1.0).count()
    }
}

/// Which of its pixel's `side`² camera samples a shading call is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelSample {
    /// The sample's index, 0 ≤ index < side².
    pub index: u32,
    /// The pixel's samples per side (`RenderOptions::aa`).
    pub side: u32,
}

/// A mesh with its BVH, ready to render any number of views.
#[derive(Clone, Debug)]
pub struct MeshRenderer<'a> {
    mesh: &'a Mesh,
    bvh: Bvh,
}

impl<'a> MeshRenderer<'a> {
    /// Builds the BVH over `mesh`'s triangles.
    pub fn new(mesh: &'a Mesh) -> MeshRenderer<'a> {
        MeshRenderer {
            mesh,
            bvh: Bvh::build(&mesh.polygons()),
        }
    }

    /// Renders the view of `camera` (rows in parallel; the same bits on any
    /// thread count: each pixel draws from its own stream).
    pub fn render(&self, camera: &PinholeCamera, opts: &RenderOptions) -> Rendering {
        self.render_watched(camera, opts, &Quiet)
    }

    /// [`MeshRenderer::render`], telling `progress` of each row.
    pub fn render_watched(
        &self,
        camera: &PinholeCamera,
        opts: &RenderOptions,
        progress: &dyn Progress,
    ) -> Rendering {
        self.render_with(camera, opts, progress, &|dir, _, _| {
            self.trace(camera, dir, opts.cull_back)
        })
    }

    /// The view of `camera` with `shade(dir, sample, rng)` giving the
    /// radiance seen along each sample's direction (`None`: the background):
    /// `opts.aa`² stratified, jittered samples per pixel, rows in parallel,
    /// each pixel drawing from its own stream of `opts.seed` (the same bits
    /// on any thread count). `sample` says which of its pixel's samples a
    /// call shades, so that shading can stratify over the whole pixel.
    pub fn render_with(
        &self,
        camera: &PinholeCamera,
        opts: &RenderOptions,
        progress: &dyn Progress,
        shade: &(dyn Fn(Vec3, PixelSample, &mut Rng) -> Option<Rgb> + Sync),
    ) -> Rendering {
        let (w, h) = (camera.width as usize, camera.height as usize);
        let n = opts.aa.max(1);
        let inv = 1.0 / n as Real;
        progress.stage("rendering rows", h as u64);
        let rows: Vec<Vec<(Rgb, Real)>> = (0..h)
            .into_par_iter()
            .map(|y| {
                progress.advance(1);
                (0..w)
                    .map(|x| {
                        let mut rng = Rng::with_stream(opts.seed, (y * w + x) as u64);
                        let mut sum = Rgb::ZERO;
                        let mut hits = 0u32;
                        for s in 0..n * n {
                            let (i, j) = (s % n, s / n);
                            let px = x as Real + (i as Real + rng.next_real()) * inv;
                            let py = y as Real + (j as Real + rng.next_real()) * inv;
                            let dir = camera.direction(px, py);
                            let sample = PixelSample { index: s, side: n };
                            if let Some(l) = shade(dir, sample, &mut rng) {
                                sum += l;
                                hits += 1;
                            }
                        }
                        let k = (n * n) as Real;
                        (sum / k, hits as Real / k)
                    })
                    .collect()
            })
            .collect();
        let mut image = HdrImage::new(camera.width, camera.height);
        let mut coverage = Vec::with_capacity(w * h);
        for (i, (l, c)) in rows.into_iter().flatten().enumerate() {
            image.pixels[i] = l;
            coverage.push(c);
        }
        Rendering { image, coverage }
    }

    /// The nearest triangle along origin + t·dir for t in (t_min, ∞),
    /// skipping triangle `skip`: its index, t, and the mesh's interpolated
    /// radiance there.
    pub fn hit(&self, origin: Vec3, dir: Vec3, t_min: Real, skip: u32) -> Option<(u32, Real, Rgb)> {
        let hit = self
            .bvh
            .closest_hit(origin, dir, t_min, Real::INFINITY, skip)?;
        let t = self.mesh.triangles[hit.primitive as usize];
        let r = &self.mesh.radiance;
        // Barycentric interpolation: weights (1 − u − v, u, v) on the triangle's vertices.
        let l = r[t[0] as usize] * (1.0 - hit.u - hit.v)
            + r[t[1] as usize] * hit.u
            + r[t[2] as usize] * hit.v;
        Some((hit.primitive, hit.t, l))
    }

    /// The radiance seen along `dir` from the eye, or `None` for the background.
    fn trace(&self, camera: &PinholeCamera, dir: Vec3, cull: bool) -> Option<Rgb> {
        let (tri, _, l) = self.hit(camera.eye, dir, 0.0, NO_PRIMITIVE)?;
        if cull && self.mesh.triangle(tri as usize).area_vector2().dot(dir) >= 0.0 {
            return Some(Rgb::ZERO);
        }
        Some(l)
    }
}
