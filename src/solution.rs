//! A solved radiosity: the leaf elements with their radiosity, the plain data
//! that meshing, rendering, reports and experiments consume from any method.

use crate::geometry::Polygon;
use crate::math::{PI, Real, Rgb};
use crate::scene::Scene;
use serde::{Deserialize, Serialize};

/// One solved element.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolvedElement {
    /// The element's polygon (part of its patch, same plane and winding).
    pub polygon: Polygon,
    /// The input patch it belongs to.
    pub patch: u32,
    /// Outgoing radiosity B in W·m⁻² (radiance is B/π).
    pub radiosity: Rgb,
}

/// The leaves of a solution, covering every patch exactly once.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Solution {
    /// The leaf elements.
    pub elements: Vec<SolvedElement>,
}

/// One surface's mean outgoing radiance, the JSON `surfaces[]` entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfaceRadiance {
    /// The surface's name.
    pub name: String,
    /// Its area in scene units².
    pub area: Real,
    /// Area-weighted mean outgoing radiance L = B/π, W·sr⁻¹·m⁻².
    pub radiance: Rgb,
}

impl Solution {
    /// Area-weighted mean radiance of each of the scene's surfaces, in surface order.
    pub fn surface_radiance(&self, scene: &Scene) -> Vec<SurfaceRadiance> {
        let mut power = vec![Rgb::ZERO; scene.surfaces.len()];
        let mut area = vec![0.0; scene.surfaces.len()];
        for e in &self.elements {
            let s = scene.patches[e.patch as usize].surface as usize;
            let a = e.polygon.area();
            power[s] += e.radiosity * a;
            area[s] += a;
        }
        scene
            .surfaces
            .iter()
            .enumerate()
            .map(|(i, s)| SurfaceRadiance {
                name: s.name.clone(),
                area: area[i],
                radiance: if area[i] > 0.0 {
                    power[i] / (area[i] * PI)
                } else {
                    Rgb::ZERO
                },
            })
            .collect()
    }
}
