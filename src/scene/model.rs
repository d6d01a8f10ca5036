//! The scene model: patches (planar convex input polygons), materials, named
//! surfaces and an optional camera. Units and conventions are DESIGN.md's.

use crate::geometry::{Aabb, Polygon};
use crate::math::{PI, Real, Rgb, Vec3};

/// A Lambertian material.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// The material's name (MTL `newmtl`).
    pub name: String,
    /// Diffuse reflectance ρ per channel, in [0, 1) (MTL `Kd`).
    pub reflectance: Rgb,
    /// Emitted radiance Le per channel in W·sr⁻¹·m⁻², one-sided along the
    /// normal (MTL `Ke`). The emitted radiosity is E = π·Le.
    pub emission: Rgb,
}

impl Material {
    /// A non-emitting material.
    pub fn diffuse(name: &str, reflectance: Rgb) -> Material {
        Material {
            name: name.to_string(),
            reflectance,
            emission: Rgb::ZERO,
        }
    }

    /// An emitting material.
    pub fn emitter(name: &str, reflectance: Rgb, emission: Rgb) -> Material {
        Material {
            name: name.to_string(),
            reflectance,
            emission,
        }
    }

    /// True when some channel emits.
    pub fn is_emitter(&self) -> bool {
        !self.emission.is_black()
    }
}

/// A named surface: an OBJ object or group, or a preset's part (`floor`, `light` …).
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    /// The surface's name, as reports print it.
    pub name: String,
}

/// One input polygon of the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Patch {
    /// The planar convex polygon; its normal is the lit side.
    pub polygon: Polygon,
    /// Index into [`Scene::materials`].
    pub material: u32,
    /// Index into [`Scene::surfaces`].
    pub surface: u32,
}

/// A pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// The eye point.
    pub eye: Vec3,
    /// The point looked at (the image centre).
    pub look_at: Vec3,
    /// The up direction (need not be orthogonal to the view direction).
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub fov_y_degrees: Real,
}

/// A scene: what is lit.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// A short name for reports (`cornell`, or the OBJ file's stem).
    pub name: String,
    /// The input polygons.
    pub patches: Vec<Patch>,
    /// The materials that patches index.
    pub materials: Vec<Material>,
    /// The named surfaces that patches index.
    pub surfaces: Vec<Surface>,
    /// The scene's own camera, if it has one.
    pub camera: Option<Camera>,
}

impl Scene {
    /// The patches' polygons, in patch order (primitive ids for the BVH).
    pub fn polygons(&self) -> Vec<Polygon> {
        self.patches.iter().map(|p| p.polygon).collect()
    }

    /// The material of patch `i`.
    pub fn material_of(&self, patch: usize) -> &Material {
        &self.materials[self.patches[patch].material as usize]
    }

    /// Reflectance ρ of patch `i`.
    pub fn reflectance(&self, patch: usize) -> Rgb {
        self.material_of(patch).reflectance
    }

    /// Emitted radiosity E = π·Le of patch `i`, in W·m⁻².
    pub fn emitted_radiosity(&self, patch: usize) -> Rgb {
        self.material_of(patch).emission * PI
    }

    /// Total area of all patches.
    pub fn total_area(&self) -> Real {
        self.patches.iter().map(|p| p.polygon.area()).sum()
    }

    /// Bounding box of all patches.
    pub fn bbox(&self) -> Aabb {
        self.patches
            .iter()
            .fold(Aabb::EMPTY, |b, p| b.union(p.polygon.bbox()))
    }

    /// Area of each surface, indexed like [`Scene::surfaces`].
    pub fn surface_areas(&self) -> Vec<Real> {
        let mut areas = vec![0.0; self.surfaces.len()];
        for p in &self.patches {
            areas[p.surface as usize] += p.polygon.area();
        }
        areas
    }

    /// Whether each surface emits (any of its patches' materials does),
    /// indexed like [`Scene::surfaces`].
    pub fn emitting_surfaces(&self) -> Vec<bool> {
        let mut emits = vec![false; self.surfaces.len()];
        for (i, p) in self.patches.iter().enumerate() {
            if self.material_of(i).is_emitter() {
                emits[p.surface as usize] = true;
            }
        }
        emits
    }

    /// Total emitted power Σ π·Le·A per channel, in W (for lengths in metres;
    /// scene units² otherwise).
    pub fn emitted_power(&self) -> Rgb {
        self.patches
            .iter()
            .enumerate()
            .fold(Rgb::ZERO, |acc, (i, p)| {
                acc + self.emitted_radiosity(i) * p.polygon.area()
            })
    }

    /// The index of the surface called `name`.
    pub fn surface_index(&self, name: &str) -> Option<u32> {
        self.surfaces
            .iter()
            .position(|s| s.name == name)
            .map(|i| i as u32)
    }

    /// The patches that emit.
    pub fn emitters(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.patches.len()).filter(|&i| self.material_of(i).is_emitter())
    }
}
