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
    /// Standard error of `radiance`, per channel, where it is a Monte Carlo
    /// estimate (path-traced references); absent for deterministic solves.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stderr: Option<Rgb>,
}

impl Solution {
    /// Area-weighted mean radiance of each of the scene's surfaces, in surface order.
    pub fn surface_radiance(&self, scene: &Scene) -> Vec<SurfaceRadiance> {
        surface_means(
            scene,
            self.elements.iter().map(|e| {
                let surface = scene.patches[e.patch as usize].surface;
                (surface, e.polygon.area(), e.radiosity)
            }),
        )
    }
}

/// Area-weighted mean radiance L = B/π of each of the scene's surfaces, from
/// pieces given as (surface index, area, radiosity B); surfaces without pieces
/// get zero. The one place every method turns radiosity into the `surfaces` table.
pub fn surface_means(
    scene: &Scene,
    pieces: impl IntoIterator<Item = (u32, Real, Rgb)>,
) -> Vec<SurfaceRadiance> {
    let mut power = vec![Rgb::ZERO; scene.surfaces.len()];
    let mut area = vec![0.0; scene.surfaces.len()];
    for (s, a, b) in pieces {
        power[s as usize] += b * a;
        area[s as usize] += a;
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
            stderr: None,
        })
        .collect()
}

/// A per-surface reference radiance (indexed like the scene's surfaces, as the
/// solvers' `reference` options take it) as a `surfaces` table with the
/// surfaces' names and areas, ready for [`surface_error`].
pub fn reference_surfaces(scene: &Scene, radiance: &[Rgb]) -> Vec<SurfaceRadiance> {
    scene
        .surfaces
        .iter()
        .zip(radiance)
        .zip(scene.surface_areas())
        .map(|((s, &radiance), area)| SurfaceRadiance {
            name: s.name.clone(),
            area,
            radiance,
            stderr: None,
        })
        .collect()
}

/// The error of per-surface radiance `estimate` against `reference` (both indexed
/// like the scene's surfaces): the relative, area-weighted L2 norm over surfaces
/// and channels, √(Σ A_s ‖L_s − L*_s‖²) / √(Σ A_s ‖L*_s‖²). Zero when they agree;
/// surfaces of zero area do not count.
pub fn surface_error(estimate: &[SurfaceRadiance], reference: &[SurfaceRadiance]) -> Real {
    let mut num = 0.0;
    let mut den = 0.0;
    for (e, r) in estimate.iter().zip(reference) {
        num += r.area * (e.radiance - r.radiance).norm_squared();
        den += r.area * r.radiance.norm_squared();
    }
    if den > 0.0 {
        (num / den).sqrt()
    } else {
        num.sqrt()
    }
}

/// The largest relative error of any surface's radiance (max over channels of
/// |L − L*| / max(L*, floor)), the "within 2% on every surface" measure.
pub fn max_surface_relative_error(
    estimate: &[SurfaceRadiance],
    reference: &[SurfaceRadiance],
    floor: Real,
) -> Real {
    estimate
        .iter()
        .zip(reference)
        .flat_map(|(e, r)| {
            (0..3).map(move |c| {
                (e.radiance[c] - r.radiance[c]).abs() / r.radiance[c].abs().max(floor)
            })
        })
        .fold(0.0, Real::max)
}
