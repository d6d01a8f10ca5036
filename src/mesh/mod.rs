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
//! Smooth radiance (the default) keeps each leaf's mean and never overshoots
//! (no rims at edges and corners): shared vertex values are the leaves'
//! area-weighted averages, clamped to the min and max of the leaves around
//! each vertex and corrected by projected SIRT passes towards the leaves'
//! means; each leaf is then drawn as a fan from a centre vertex (its
//! centroid) over its ring, in place of its constrained Delaunay triangles,
//! with the value that makes the leaf's mean exact, clamped to the range of
//! the leaves around the leaf (where that clamp binds, the mean moves by less
//! than that range). Flat fields are exact. Vertices are shared across input polygons of one
//! material whose normals differ by less than [`MeshOptions::crease_angle`]
//! (default 40°), so coplanar patches and the facets of a tessellated surface
//! meet without a seam, while a material change or a sharper crease stays
//! discontinuous. The OBJ loader keeps no `vn` normals or smoothing groups, so
//! the crease angle alone decides.
//! Details in `smooth.rs`.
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
mod smooth;

use crate::geometry::Polygon;
use crate::math::{PI, Real, Rgb, Vec3};
use crate::scene::Scene;
use crate::solution::Solution;

pub use conform::MeshError;

/// How vertex radiance is reconstructed from the leaves' constant radiosity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Reconstruction {
    /// Shared vertices whose values keep each leaf's mean and stay within the
    /// range of the leaves around them (see the module docs) (default).
    #[default]
    Smooth,
    /// Each triangle carries its leaf's radiance (vertices duplicated per triangle).
    Flat,
}

/// The default crease angle of [`MeshOptions::crease_angle`], degrees. A
/// convention, not fitted to any image error: wide enough that neighbouring
/// facets of a tessellated curved surface share their values (the tests'
/// 320-facet icosphere), narrow enough that a box's 90° edges and a 45°
/// chamfer stay creased.
pub const DEFAULT_CREASE_ANGLE: Real = 40.0;

/// Options of [`build`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshOptions {
    /// Vertex radiance reconstruction (default: [`Reconstruction::Smooth`]).
    pub reconstruction: Reconstruction,
    /// In smooth reconstruction, input polygons of the same material whose
    /// normals differ by less than this angle, in degrees, share the values of
    /// the vertices they have in common, so a tessellated curved surface (and
    /// coplanar patches, such as the Cornell ceiling's quads) shows no facets;
    /// a material change, or a crease at this angle or more, stays
    /// discontinuous (default: [`DEFAULT_CREASE_ANGLE`], 40°; 0 shares nothing
    /// between polygons).
    pub crease_angle: Real,
}

impl Default for MeshOptions {
    fn default() -> Self {
        MeshOptions {
            reconstruction: Reconstruction::Smooth,
            crease_angle: DEFAULT_CREASE_ANGLE,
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
    // Smooth: the node of each part's points and the radiosity of each node.
    let (mut node_of, mut part_base, mut fit) = (Vec::new(), Vec::new(), None);
    if opts.reconstruction == Reconstruction::Smooth {
        // Share across polygons below the crease angle (none for 0 or NaN).
        let crease = opts.crease_angle.clamp(0.0, 180.0);
        let min_cos = (crease > 0.0).then(|| crease.to_radians().cos());
        let nodes = smooth::share_nodes(scene, &parts, min_cos);
        fit = Some(smooth::fit(solution, &parts, &nodes));
        (node_of, part_base) = (nodes.of, nodes.base);
    }
    let mut mesh = Mesh::default();
    for (k, part) in parts.iter().enumerate() {
        let patch = part.patch;
        let surface = scene.patches[patch as usize].surface;
        match opts.reconstruction {
            Reconstruction::Smooth => {
                let Some(fit) = &fit else { continue };
                let of = &node_of[part_base[k]..part_base[k] + part.positions.len()];
                push_fans(&mut mesh, scene, part, of, fit);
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

/// Appends one part's smooth triangles: each leaf as a fan from its centre
/// over its ring (its corners and the points on its edges), counter-clockwise
/// seen from the lit side.
fn push_fans(
    mesh: &mut Mesh,
    scene: &Scene,
    part: &conform::PatchMesh,
    of: &[u32],
    fit: &smooth::Fit,
) {
    let patch = &scene.patches[part.patch as usize];
    let n = patch.polygon.normal();
    let base = mesh.positions.len() as u32;
    mesh.positions.extend_from_slice(&part.positions);
    mesh.radiance
        .extend(of.iter().map(|&i| fit.node[i as usize] / PI));
    for (l, &e) in part.leaves.iter().enumerate() {
        let (c, value) = fit.centre[e as usize];
        let centre = mesh.positions.len() as u32;
        mesh.positions.push(c);
        mesh.radiance.push(value / PI);
        let ring = part.ring_of(l);
        for k in 0..ring.len() {
            let (i, j) = (ring[k], ring[(k + 1) % ring.len()]);
            let (p, q) = (part.positions[i as usize], part.positions[j as usize]);
            let ccw = (p - c).cross(q - c).dot(n) >= 0.0;
            let (i, j) = if ccw { (i, j) } else { (j, i) };
            mesh.triangles.push([centre, base + i, base + j]);
            mesh.triangle_patch.push(part.patch);
            mesh.triangle_surface.push(patch.surface);
        }
    }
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
    /// How the mesh is built (default: smooth, crease angle 40°).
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
