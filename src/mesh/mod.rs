//! What do we draw? A conforming (T-vertex-free) triangle mesh of a solution's
//! leaves, with radiance per vertex, following Cohen & Wallace, *Radiosity and
//! Realistic Image Synthesis* (1993), §6 (meshing) and the nodal averaging of
//! its rendering chapter.
//!
//! For each input polygon the mesh holds the vertices of all its leaf elements
//! plus every vertex that a neighbouring leaf places on a shared edge (inside
//! the polygon's quadtree and across edges shared with other input polygons,
//! e.g. the Cornell ceiling's four quads around the light), triangulated with
//! `spade`'s constrained Delaunay triangulation in the polygon's plane. Every
//! leaf edge (split at the points on it) is a constraint, so each triangle lies
//! in exactly one leaf and no vertex lies inside another triangle's edge.
//!
//! - [`build`]: the mesh, smooth or flat ([`Reconstruction`]);
//! - [`ply`], [`obj`]: export (and a PLY reader, for `radiosity render FILE.ply`).
//!
//! ```
//! use radiosity::math::{PI, Rgb};
//! use radiosity::render::{MeshRenderer, PinholeCamera};
//! use radiosity::scene::presets;
//! use radiosity::solution::{SolvedElement, Solution};
//! // The furnace's exact solution, one element per face: B = π·Le/(1 − ρ).
//! let scene = presets::furnace(Default::default());
//! let elements = scene.patches.iter().enumerate().map(|(i, p)| SolvedElement {
//!     polygon: p.polygon,
//!     patch: i as u32,
//!     radiosity: Rgb::splat(PI * 2.0),
//! });
//! let solution = Solution { elements: elements.collect() };
//! let mesh = radiosity::mesh::build(&scene, &solution, &Default::default()).unwrap();
//! let camera = PinholeCamera::new(&scene.camera.unwrap(), 8, 8).unwrap();
//! let view = MeshRenderer::new(&mesh).render(&camera, &Default::default());
//! assert!((view.image.pixels[0].r() - 2.0).abs() < 1e-9); // L = B/π
//! ```

mod conform;
pub mod obj;
pub mod ply;

use crate::geometry::Polygon;
use crate::math::{PI, Real, Rgb, Vec3};
use crate::scene::Scene;
use crate::solution::Solution;
use rayon::prelude::*;
use std::collections::HashMap;

pub use conform::MeshError;

/// How vertex radiance is reconstructed from the leaves' constant radiosity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Reconstruction {
    /// Shared vertices with the area-weighted average of the leaves touching each
    /// vertex; vertices on an input polygon's boundary are extrapolated (default).
    #[default]
    Smooth,
    /// Each triangle carries its leaf's radiance (vertices duplicated per triangle).
    Flat,
}

/// Options of [`build`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshOptions {
    /// Vertex radiance reconstruction (default: [`Reconstruction::Smooth`]).
    pub reconstruction: Reconstruction,
    /// Extrapolate boundary vertices in smooth reconstruction, value
    /// max(0, 2·(average of the touching leaves) − (nearest interior vertex)),
    /// Cohen & Wallace §6 (default: true). Off, boundary vertices keep the average.
    pub extrapolate_boundary: bool,
    /// In smooth reconstruction, treat a vertex on an edge shared by coplanar
    /// patches of the same surface and material (the Cornell ceiling's quads)
    /// as one vertex: the area-weighted average of all their touching leaves,
    /// so no seam shows between them (default: true). A vertex counts as
    /// shared when the patches' interior angles there add up to 2π.
    pub merge_coplanar: bool,
}

impl Default for MeshOptions {
    fn default() -> Self {
        MeshOptions {
            reconstruction: Reconstruction::Smooth,
            extrapolate_boundary: true,
            merge_coplanar: true,
        }
    }
}

/// Replaces the smooth values of vertices shared by coplanar patches of the
/// same surface and material, whose interior angles there sum to 2π, by the
/// average over all their touching leaves.
fn merge_coplanar(scene: &Scene, parts: &[conform::PatchMesh], values: &mut [Vec<Rgb>]) {
    type Key = ([u64; 3], u32, u32, [i64; 3]);
    let mut groups: HashMap<Key, Vec<(u32, u32)>> = HashMap::new();
    for (k, part) in parts.iter().enumerate() {
        let patch = &scene.patches[part.patch as usize];
        // Normals of coplanar patches agree to rounding; 1e-6 buckets them.
        let nq = patch
            .polygon
            .normal()
            .to_array()
            .map(|x| (x * 1e6).round() as i64);
        for (i, &a) in part.angle.iter().enumerate() {
            if a > 0.0 {
                let key = part.positions[i].to_array().map(Real::to_bits);
                groups
                    .entry((key, patch.surface, patch.material, nq))
                    .or_default()
                    .push((k as u32, i as u32));
            }
        }
    }
    // Each group is independent, so the map's order does not matter.
    for members in groups.values() {
        if members.len() < 2 {
            continue;
        }
        let total: Real = members
            .iter()
            .map(|&(k, i)| parts[k as usize].angle[i as usize])
            .sum();
        if total < 2.0 * PI * (1.0 - 1e-6) {
            continue;
        }
        let (mut sab, mut sa) = (Rgb::ZERO, 0.0);
        for &(k, i) in members {
            sab += parts[k as usize].sum_ab[i as usize];
            sa += parts[k as usize].sum_a[i as usize];
        }
        if sa > 0.0 {
            for &(k, i) in members {
                values[k as usize][i as usize] = sab / sa;
            }
        }
    }
}

/// A triangle mesh with linear radiance L = B/π per vertex.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions in scene units.
    pub positions: Vec<Vec3>,
    /// Outgoing radiance L = B/π per vertex, W·sr⁻¹·m⁻².
    pub radiance: Vec<Rgb>,
    /// Triangles as vertex indices, counter-clockwise seen from the lit side.
    pub triangles: Vec<[u32; 3]>,
    /// The input patch of each triangle.
    pub triangle_patch: Vec<u32>,
    /// The scene surface of each triangle.
    pub triangle_surface: Vec<u32>,
}

impl Mesh {
    /// Triangle `i` as a polygon.
    pub fn triangle(&self, i: usize) -> Polygon {
        let [a, b, c] = self.triangles[i];
        Polygon::triangle(
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        )
    }

    /// All triangles as polygons, in triangle order (primitive ids for a BVH).
    pub fn polygons(&self) -> Vec<Polygon> {
        (0..self.triangles.len())
            .map(|i| self.triangle(i))
            .collect()
    }

    /// The number of surfaces the faces name (1 + the largest surface index).
    pub fn surface_count(&self) -> usize {
        self.triangle_surface
            .iter()
            .map(|&s| s as usize + 1)
            .max()
            .unwrap_or(0)
    }

    /// The exact area-weighted mean of the linearly interpolated radiance over
    /// each surface, and each surface's area: (areas, means), indexed by surface.
    pub fn surface_mean_radiance(&self, surfaces: usize) -> (Vec<Real>, Vec<Rgb>) {
        let mut area = vec![0.0; surfaces];
        let mut integral = vec![Rgb::ZERO; surfaces];
        for (i, t) in self.triangles.iter().enumerate() {
            let s = self.triangle_surface[i] as usize;
            if s >= surfaces {
                continue;
            }
            let a = self.triangle(i).area();
            // The mean of a linear function over a triangle is its vertex mean.
            let mean = (self.radiance[t[0] as usize]
                + self.radiance[t[1] as usize]
                + self.radiance[t[2] as usize])
                / 3.0;
            area[s] += a;
            integral[s] += mean * a;
        }
        let means = integral
            .iter()
            .zip(&area)
            .map(|(&p, &a)| if a > 0.0 { p / a } else { Rgb::ZERO })
            .collect();
        (area, means)
    }

    /// Checks the index invariants (every index in range, one patch and surface
    /// per triangle); the message names the first violation.
    pub fn check_indices(&self) -> Result<(), String> {
        let n = self.positions.len();
        if self.radiance.len() != n {
            return Err(format!(
                "{} positions but {} radiance values",
                n,
                self.radiance.len()
            ));
        }
        let m = self.triangles.len();
        if self.triangle_patch.len() != m || self.triangle_surface.len() != m {
            return Err(format!(
                "{m} triangles but {} patch and {} surface indices",
                self.triangle_patch.len(),
                self.triangle_surface.len()
            ));
        }
        for (i, t) in self.triangles.iter().enumerate() {
            if let Some(&v) = t.iter().find(|&&v| v as usize >= n) {
                return Err(format!("triangle {i} names vertex {v} of {n}"));
            }
        }
        Ok(())
    }
}

/// The conforming mesh of `solution`'s leaves on `scene`, radiance L = B/π per
/// vertex, reconstructed as `opts` says. Fails when an element names a patch the
/// scene lacks, or a patch has no element.
pub fn build(scene: &Scene, solution: &Solution, opts: &MeshOptions) -> Result<Mesh, MeshError> {
    let parts = conform::conform(scene, solution)?;
    let mut values: Vec<Vec<Rgb>> = Vec::new();
    if opts.reconstruction == Reconstruction::Smooth {
        values = parts
            .par_iter()
            .map(|p| p.smooth_values(opts.extrapolate_boundary))
            .collect();
        if opts.merge_coplanar {
            merge_coplanar(scene, &parts, &mut values);
        }
    }
    let mut mesh = Mesh::default();
    for (k, part) in parts.iter().enumerate() {
        let patch = part.patch;
        let surface = scene.patches[patch as usize].surface;
        match opts.reconstruction {
            Reconstruction::Smooth => {
                let base = mesh.positions.len() as u32;
                mesh.positions.extend_from_slice(&part.positions);
                mesh.radiance.extend(values[k].iter().map(|&b| b / PI));
                for t in &part.triangles {
                    mesh.triangles.push([base + t[0], base + t[1], base + t[2]]);
                    mesh.triangle_patch.push(patch);
                    mesh.triangle_surface.push(surface);
                }
            }
            Reconstruction::Flat => {
                for (t, &leaf) in part.triangles.iter().zip(&part.triangle_leaf) {
                    let l = solution.elements[leaf as usize].radiosity / PI;
                    let base = mesh.positions.len() as u32;
                    for &v in t {
                        mesh.positions.push(part.positions[v as usize]);
                        mesh.radiance.push(l);
                    }
                    mesh.triangles.push([base, base + 1, base + 2]);
                    mesh.triangle_patch.push(patch);
                    mesh.triangle_surface.push(surface);
                }
            }
        }
    }
    Ok(mesh)
}

/// Triangle counts and sizes of a mesh build, for reports.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MeshStats {
    /// Vertices.
    pub vertices: usize,
    /// Triangles.
    pub triangles: usize,
}

impl Mesh {
    /// The mesh's vertex and triangle counts.
    pub fn stats(&self) -> MeshStats {
        MeshStats {
            vertices: self.positions.len(),
            triangles: self.triangles.len(),
        }
    }
}

/// Options of [`save_solution_ply`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SaveOptions {
    /// How the mesh is built (default: smooth, boundary extrapolated).
    pub mesh: MeshOptions,
    /// The PLY encoding (default: binary little-endian).
    pub format: ply::PlyFormat,
    /// The solve's wall-clock seconds, stored as `comment solve_seconds S` so
    /// that `radiosity render` can report render time against it (default: none).
    pub solve_seconds: Option<Real>,
}

/// Why a solution could not be saved.
#[derive(Debug, thiserror::Error)]
pub enum SaveError {
    /// The solution could not be meshed.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The file could not be written.
    #[error(transparent)]
    Ply(#[from] ply::PlyError),
}

/// Meshes `solution` and writes it to `path` as PLY with the scene's camera and
/// surface names in the header (what `radiosity solve … --save FILE.ply` writes
/// and `radiosity render FILE.ply` reads). Returns the mesh.
pub fn save_solution_ply(
    scene: &Scene,
    solution: &Solution,
    path: &std::path::Path,
    opts: &SaveOptions,
) -> Result<Mesh, SaveError> {
    let mesh = build(scene, solution, &opts.mesh)?;
    let ply_opts = ply::PlyOptions {
        format: opts.format,
        camera: scene.camera,
        surface_names: scene.surfaces.iter().map(|s| s.name.clone()).collect(),
        comments: std::iter::once(format!("scene {}", scene.name))
            .chain(opts.solve_seconds.map(|s| format!("solve_seconds {s}")))
            .collect(),
    };
    ply::write(path, &mesh, &ply_opts)?;
    Ok(mesh)
}
