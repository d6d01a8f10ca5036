//! What is in this scene? Counts, areas, bounds, materials and emitted power,
//! as `radiosity info` prints them (and serialises them with `--json`).

use super::model::Scene;
use crate::math::{Real, Rgb};
use serde::{Deserialize, Serialize};

/// A scene's summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The scene's name.
    pub scene: String,
    /// Number of input polygons.
    pub polygons: usize,
    /// How many are triangles.
    pub triangles: usize,
    /// How many are quads.
    pub quads: usize,
    /// Total area, in squared scene units.
    pub total_area: Real,
    /// Bounding box corners.
    pub bbox: BoundingBox,
    /// Every surface, in scene order.
    pub surfaces: Vec<SurfaceSummary>,
    /// Every material, in scene order.
    pub materials: Vec<MaterialSummary>,
    /// The emitting parts: one entry per (surface, emitting material) pair.
    pub emitters: Vec<EmitterSummary>,
    /// Total emitted power Σ π·Le·A per channel (W for lengths in metres).
    pub emitted_power: Rgb,
    /// The scene's camera, if any: eye, look-at, up, vertical field of view (degrees).
    pub camera: Option<CameraSummary>,
}

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoundingBox {
    /// The smallest corner.
    pub min: [Real; 3],
    /// The largest corner.
    pub max: [Real; 3],
}

/// One named surface.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfaceSummary {
    /// Its name.
    pub name: String,
    /// Its area.
    pub area: Real,
    /// Its number of input polygons.
    pub polygons: usize,
    /// The names of the materials its polygons use, in first-use order.
    pub materials: Vec<String>,
}

/// One material.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaterialSummary {
    /// Its name.
    pub name: String,
    /// Reflectance ρ.
    pub reflectance: Rgb,
    /// Emitted radiance Le, W·sr⁻¹·m⁻².
    pub emission: Rgb,
}

/// The part of one surface that emits with one material.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EmitterSummary {
    /// The surface's name.
    pub surface: String,
    /// The material's name.
    pub material: String,
    /// Emitted radiance Le, W·sr⁻¹·m⁻².
    pub emission: Rgb,
    /// Emitting area.
    pub area: Real,
    /// Emitted power π·Le·A per channel.
    pub power: Rgb,
}

/// A camera, as plain arrays.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraSummary {
    /// The eye point.
    pub eye: [Real; 3],
    /// The point looked at.
    pub look_at: [Real; 3],
    /// The up direction.
    pub up: [Real; 3],
    /// Vertical field of view, degrees.
    pub fov_y_degrees: Real,
}

/// Summarises `scene`. Sums run in patch order (deterministic).
pub fn summarize(scene: &Scene) -> Summary {
    let triangles = scene
        .patches
        .iter()
        .filter(|p| p.polygon.is_triangle())
        .count();
    let areas = scene.surface_areas();
    let mut surfaces: Vec<SurfaceSummary> = scene
        .surfaces
        .iter()
        .zip(&areas)
        .map(|(s, &area)| SurfaceSummary {
            name: s.name.clone(),
            area,
            polygons: 0,
            materials: Vec::new(),
        })
        .collect();
    let mut emitters: Vec<EmitterSummary> = Vec::new();
    for p in &scene.patches {
        let s = &mut surfaces[p.surface as usize];
        let m = &scene.materials[p.material as usize];
        s.polygons += 1;
        if !s.materials.contains(&m.name) {
            s.materials.push(m.name.clone());
        }
        if m.is_emitter() {
            let area = p.polygon.area();
            let surface = &scene.surfaces[p.surface as usize].name;
            let e = match emitters
                .iter_mut()
                .find(|e| &e.surface == surface && e.material == m.name)
            {
                Some(e) => e,
                None => {
                    emitters.push(EmitterSummary {
                        surface: surface.clone(),
                        material: m.name.clone(),
                        emission: m.emission,
                        area: 0.0,
                        power: Rgb::ZERO,
                    });
                    emitters.last_mut().unwrap()
                }
            };
            e.area += area;
            e.power += m.emission * (crate::math::PI * area);
        }
    }
    let bbox = scene.bbox();
    Summary {
        scene: scene.name.clone(),
        polygons: scene.patches.len(),
        triangles,
        quads: scene.patches.len() - triangles,
        total_area: scene.total_area(),
        bbox: BoundingBox {
            min: bbox.min.to_array(),
            max: bbox.max.to_array(),
        },
        surfaces,
        materials: scene
            .materials
            .iter()
            .map(|m| MaterialSummary {
                name: m.name.clone(),
                reflectance: m.reflectance,
                emission: m.emission,
            })
            .collect(),
        emitters,
        emitted_power: scene.emitted_power(),
        camera: scene.camera.map(|c| CameraSummary {
            eye: c.eye.to_array(),
            look_at: c.look_at.to_array(),
            up: c.up.to_array(),
            fov_y_degrees: c.fov_y_degrees,
        }),
    }
}
