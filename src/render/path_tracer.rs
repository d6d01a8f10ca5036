//! The reference: a diffuse Monte Carlo path tracer (Kajiya 1986) over the
//! scene's input polygons, independent of any radiosity machinery.
//!
//! At every path vertex the direct light is estimated two ways and combined by
//! multiple importance sampling with the power heuristic (Veach & Guibas 1995):
//! next-event estimation (one emitter chosen with probability ∝ its power,
//! mean Le × area, one point on it by area, a shadow ray) and the
//! cosine-weighted continuation ray of the Lambertian BRDF (throughput × ρ),
//! which adds the emission it hits with the complementary weight. Emission is
//! therefore counted once: fully where a path starts (the camera ray's first
//! hit, or the surface point being estimated), MIS-weighted after that. Light
//! sampling alone has infinite variance near the edge where two emitting faces
//! meet (cos θ cos θ′ / r² is not square-integrable there); MIS keeps the
//! variance finite, so the σ that the estimates report means something.
//! Russian roulette from depth [`PathTracerOptions::rr_depth`]. Surfaces are
//! one-sided: a back face is black and ends the path, as in radiosity.
//! Deterministic for a seed: each pixel and each surface sample draws from its
//! own stream (`Rng::with_stream`), and sums are reduced in index order.

use super::camera::PinholeCamera;
use super::image::HdrImage;
use crate::geometry::{Bvh, NO_PRIMITIVE, Rng, cosine_direction, warp_to_polygon};
use crate::math::{PI, Real, Rgb, Vec3};
use crate::progress::{Progress, Quiet};
use crate::scene::Scene;
use crate::solution::SurfaceRadiance;
use rayon::prelude::*;

/// Options of the path tracer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathTracerOptions {
    /// Paths per pixel (default: 64).
    pub spp: u32,
    /// The seed of every random choice (default: 0).
    pub seed: u64,
    /// Path vertices before a path is cut (default: 256; Russian roulette ends
    /// paths long before in any scene with ρ < 1).
    pub max_depth: u32,
    /// The first bounce at which Russian roulette may end a path (default: 3).
    pub rr_depth: u32,
    /// Sample points per surface for the per-surface means (default: 4096).
    pub surface_samples: u32,
}

impl Default for PathTracerOptions {
    fn default() -> Self {
        PathTracerOptions {
            spp: 64,
            seed: 0,
            max_depth: 256,
            rr_depth: 3,
            surface_samples: 4096,
        }
    }
}

/// A path-traced image with the standard error of each pixel's estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct PathTraced {
    /// Mean radiance per pixel.
    pub image: HdrImage,
    /// Standard error of each pixel's mean, per channel (sample σ / √spp).
    pub std_error: HdrImage,
    /// Per pixel, the fraction of paths whose camera ray hit something.
    pub coverage: Vec<Real>,
    /// Rays cast (camera, continuation and shadow rays).
    pub rays: u64,
}

/// The scene prepared for path tracing: its BVH and the emitter distribution.
#[derive(Clone, Debug)]
pub struct PathTracer<'a> {
    scene: &'a Scene,
    bvh: Bvh,
    normals: Vec<Vec3>,
    emitters: Vec<u32>,
    /// Cumulative selection probabilities of `emitters` (last = 1).
    cdf: Vec<Real>,
    /// Selection probability of each emitter.
    prob: Vec<Real>,
    /// Per patch: its selection probability over its area (the light-sampling
    /// density per unit area used in the MIS weights; 0 for non-emitters).
    area_density: Vec<Real>,
    /// Self-intersection margin along a ray, in scene units.
    t_min: Real,
}

/// Accumulates one estimate's samples: mean and standard error.
#[derive(Clone, Copy, Default)]
struct Moments {
    sum: Rgb,
    sum2: Rgb,
    n: u64,
}

impl Moments {
    fn add(&mut self, x: Rgb) {
        self.sum += x;
        self.sum2 += x * x;
        self.n += 1;
    }

    fn mean(&self) -> Rgb {
        if self.n == 0 {
            Rgb::ZERO
        } else {
            self.sum / self.n as Real
        }
    }

    fn std_error(&self) -> Rgb {
        if self.n < 2 {
            return Rgb::ZERO;
        }
        let n = self.n as Real;
        let mean = self.sum / n;
        let var = (self.sum2 / n - mean * mean).map(|v| v.max(0.0)) * (n / (n - 1.0));
        (var / n).map(Real::sqrt)
    }
}

impl<'a> PathTracer<'a> {
    /// Builds the BVH over the scene's patches and the emitter distribution.
    pub fn new(scene: &'a Scene) -> PathTracer<'a> {
        let emitters: Vec<u32> = scene.emitters().map(|i| i as u32).collect();
        let power: Vec<Real> = emitters
            .iter()
            .map(|&i| {
                scene.material_of(i as usize).emission.mean().max(0.0)
                    * scene.patches[i as usize].polygon.area()
            })
            .collect();
        let total: Real = power.iter().sum();
        let prob: Vec<Real> = power
            .iter()
            .map(|p| if total > 0.0 { p / total } else { 0.0 })
            .collect();
        let mut cdf = Vec::with_capacity(prob.len());
        let mut acc = 0.0;
        for p in &prob {
            acc += p;
            cdf.push(acc);
        }
        if let Some(last) = cdf.last_mut() {
            *last = 1.0;
        }
        let mut area_density = vec![0.0; scene.patches.len()];
        for (k, &e) in emitters.iter().enumerate() {
            let a = scene.patches[e as usize].polygon.area();
            if a > 0.0 {
                area_density[e as usize] = prob[k] / a;
            }
        }
        PathTracer {
            scene,
            bvh: Bvh::build(&scene.polygons()),
            normals: scene.patches.iter().map(|p| p.polygon.normal()).collect(),
            emitters,
            cdf,
            prob,
            area_density,
            t_min: 1e-9 * scene.bbox().diagonal(),
        }
    }

    /// Irradiance at `x` (on patch `i`, normal `n`) from one emitter sample.
    fn direct(&self, x: Vec3, i: u32, n: Vec3, rng: &mut Rng, rays: &mut u64) -> Rgb {
        if self.emitters.is_empty() {
            return Rgb::ZERO;
        }
        let u = rng.next_real();
        let k = self
            .cdf
            .partition_point(|&c| c <= u)
            .min(self.cdf.len() - 1);
        let (su, sv) = (rng.next_real(), rng.next_real());
        let e = self.emitters[k];
        if e == i || self.prob[k] <= 0.0 {
            // A planar patch cannot light itself; the sample counts as zero.
            return Rgb::ZERO;
        }
        let poly = &self.scene.patches[e as usize].polygon;
        let wp = warp_to_polygon(poly, su, sv);
        let d = wp.point - x;
        let dist2 = d.length_squared();
        if dist2 <= 0.0 {
            return Rgb::ZERO;
        }
        let dist = dist2.sqrt();
        let cos_x = n.dot(d) / dist;
        let cos_y = -self.normals[e as usize].dot(d) / dist;
        if cos_x <= 0.0 || cos_y <= 0.0 {
            return Rgb::ZERO;
        }
        *rays += 1;
        if self.bvh.occluded(x, wp.point, [i, e]) {
            return Rgb::ZERO;
        }
        // Power-heuristic weight against cosine sampling, both densities per
        // solid angle (the light's from its nominal density 1/A, the same
        // expression the continuation uses, so the two weights sum to 1).
        let p_light = self.area_density[e as usize] * dist2 / cos_y;
        let p_bsdf = cos_x / PI;
        let w = p_light * p_light / (p_light * p_light + p_bsdf * p_bsdf);
        // E ≈ Le · cos θx cos θy / r² · A · w_area / p(emitter), MIS-weighted.
        self.scene.material_of(e as usize).emission
            * (w * cos_x * cos_y / dist2 * poly.area() * wp.weight / self.prob[k])
    }

    /// Radiance reflected from point `x` of patch `i` (front side), by one path.
    fn reflected(
        &self,
        mut x: Vec3,
        mut i: u32,
        opts: &PathTracerOptions,
        rng: &mut Rng,
        rays: &mut u64,
    ) -> Rgb {
        let mut l = Rgb::ZERO;
        let mut beta = Rgb::ONE;
        for depth in 0.. {
            let rho = self.scene.reflectance(i as usize);
            if rho.is_black() || depth >= opts.max_depth {
                break;
            }
            let n = self.normals[i as usize];
            // Next-event estimation: L += β · ρ/π · E_direct.
            l += beta * rho * self.direct(x, i, n, rng, rays) / PI;
            // Continue by cosine sampling: f·cos/pdf = ρ.
            beta = beta * rho;
            if depth + 1 >= opts.rr_depth {
                let p = beta.max_channel().min(0.95);
                if p <= 0.0 || rng.next_real() >= p {
                    break;
                }
                beta = beta / p;
            }
            let dir = cosine_direction(n, rng);
            *rays += 1;
            let Some(hit) = self.bvh.closest_hit(x, dir, self.t_min, Real::INFINITY, i) else {
                break;
            };
            let j = hit.primitive;
            let cos_y = -self.normals[j as usize].dot(dir);
            if cos_y <= 0.0 {
                break; // a back face: black
            }
            // Emission found by the continuation ray, with the complementary weight.
            let density = self.area_density[j as usize];
            if density > 0.0 {
                let p_light = density * hit.t * hit.t / cos_y;
                let p_bsdf = n.dot(dir).max(0.0) / PI;
                let w = p_bsdf * p_bsdf / (p_light * p_light + p_bsdf * p_bsdf);
                l += beta * self.scene.material_of(j as usize).emission * w;
            }
            x += dir * hit.t;
            i = j;
        }
        l
    }

    /// The view of `camera`, `opts.spp` paths per pixel, pixels in parallel rows.
    pub fn render(&self, camera: &PinholeCamera, opts: &PathTracerOptions) -> PathTraced {
        self.render_watched(camera, opts, &Quiet)
    }

    /// [`PathTracer::render`], telling `progress` of each row.
    pub fn render_watched(
        &self,
        camera: &PinholeCamera,
        opts: &PathTracerOptions,
        progress: &dyn Progress,
    ) -> PathTraced {
        let tracer = self;
        let (w, h) = (camera.width as usize, camera.height as usize);
        let spp = opts.spp.max(1);
        progress.stage("path tracing rows", h as u64);
        let rows: Vec<Vec<(Moments, Real, u64)>> = (0..h)
            .into_par_iter()
            .map(|y| {
                progress.advance(1);
                (0..w)
                    .map(|x| {
                        let mut rng = Rng::with_stream(opts.seed, (y * w + x) as u64);
                        let mut m = Moments::default();
                        let mut hits = 0u32;
                        let mut rays = 0u64;
                        for _ in 0..spp {
                            let px = x as Real + rng.next_real();
                            let py = y as Real + rng.next_real();
                            let dir = camera.direction(px, py);
                            rays += 1;
                            let l = match tracer.bvh.closest_hit(
                                camera.eye,
                                dir,
                                0.0,
                                Real::INFINITY,
                                NO_PRIMITIVE,
                            ) {
                                None => Rgb::ZERO,
                                Some(hit) => {
                                    hits += 1;
                                    let i = hit.primitive;
                                    if tracer.normals[i as usize].dot(dir) >= 0.0 {
                                        Rgb::ZERO
                                    } else {
                                        let p = camera.eye + dir * hit.t;
                                        tracer.scene.material_of(i as usize).emission
                                            + tracer.reflected(p, i, opts, &mut rng, &mut rays)
                                    }
                                }
                            };
                            m.add(l);
                        }
                        (m, hits as Real / spp as Real, rays)
                    })
                    .collect()
            })
            .collect();
        let mut image = HdrImage::new(camera.width, camera.height);
        let mut std_error = HdrImage::new(camera.width, camera.height);
        let mut coverage = Vec::with_capacity(w * h);
        let mut rays = 0;
        for (k, (m, c, r)) in rows.into_iter().flatten().enumerate() {
            image.pixels[k] = m.mean();
            std_error.pixels[k] = m.std_error();
            coverage.push(c);
            rays += r;
        }
        PathTraced {
            image,
            std_error,
            coverage,
            rays,
        }
    }

    /// Each surface's mean outgoing radiance (in the scene's surface order):
    /// `opts.surface_samples` points per surface, uniform by area, each valued
    /// Le + one path's reflected radiance (ρ/π × irradiance by next-event
    /// estimation and continuation).
    pub fn surface_radiance(&self, opts: &PathTracerOptions) -> Vec<SurfaceRadiance> {
        self.surface_radiance_watched(opts, &Quiet)
    }

    /// [`PathTracer::surface_radiance`], telling `progress` of each surface.
    pub fn surface_radiance_watched(
        &self,
        opts: &PathTracerOptions,
        progress: &dyn Progress,
    ) -> Vec<SurfaceRadiance> {
        let tracer = self;
        let scene = self.scene;
        let m = opts.surface_samples.max(1) as u64;
        let areas = scene.surface_areas();
        progress.stage("surfaces", scene.surfaces.len() as u64);
        (0..scene.surfaces.len())
            .map(|s| {
                progress.advance(1);
                let patches: Vec<usize> = (0..scene.patches.len())
                    .filter(|&p| scene.patches[p].surface as usize == s)
                    .collect();
                let mut cdf = Vec::with_capacity(patches.len());
                let mut acc = 0.0;
                for &p in &patches {
                    acc += scene.patches[p].polygon.area();
                    cdf.push(acc);
                }
                let samples: Vec<Rgb> = (0..m)
                    .into_par_iter()
                    .map(|k| {
                        if patches.is_empty() || acc <= 0.0 {
                            return Rgb::ZERO;
                        }
                        // Streams above 2⁴⁸ never meet a pixel's.
                        let stream = (1u64 << 48) + s as u64 * m + k;
                        let mut rng = Rng::with_stream(opts.seed, stream);
                        let u = rng.next_real() * acc;
                        let idx = cdf.partition_point(|&c| c <= u).min(patches.len() - 1);
                        let p = patches[idx];
                        let poly = &scene.patches[p].polygon;
                        let wp = warp_to_polygon(poly, rng.next_real(), rng.next_real());
                        let mut rays = 0;
                        let l = scene.material_of(p).emission
                            + tracer.reflected(wp.point, p as u32, opts, &mut rng, &mut rays);
                        l * wp.weight
                    })
                    .collect();
                let mut mo = Moments::default();
                for x in samples {
                    mo.add(x);
                }
                SurfaceRadiance {
                    name: scene.surfaces[s].name.clone(),
                    area: areas[s],
                    radiance: mo.mean(),
                    stderr: Some(mo.std_error()),
                }
            })
            .collect()
    }
}
