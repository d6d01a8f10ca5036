//! Is this scene well posed for radiosity? Checks every scene (presets and OBJ
//! files) before a solver sees it: finite planar convex patches of non-zero
//! area, reflectance ρ ∈ [0, 1), emission Le ≥ 0, valid indices.
//!
//! Errors stop the load; warnings ([`SceneWarning`]) are returned as values for
//! the caller to print. Tolerances are relative to each polygon's size so that
//! they mean the same in millimetres and in metres.

use super::error::{SceneError, SceneErrorKind, SceneWarning, SceneWarningKind};
use super::model::{Material, Scene};
use crate::geometry::Polygon;
use crate::math::{Real, Rgb};

/// The name of the material given to faces whose material is missing.
pub const DEFAULT_MATERIAL: &str = "default";

/// The material used for faces whose material is missing or not defined:
/// grey ρ = 0.5 in every channel, no emission.
pub fn default_material() -> Material {
    Material::diffuse(DEFAULT_MATERIAL, Rgb::splat(0.5))
}

/// A polygon has zero area when its area is at most this fraction of its
/// longest edge squared (a sliver of height 2·10⁻¹⁰ of its length, far below any
/// meaningful geometry and near the rounding of the coordinates).
pub const ZERO_AREA_TOLERANCE: Real = 1e-10;

/// A quad (or larger polygon) is planar when every vertex lies within this
/// fraction of its longest edge from the plane through its first vertex with
/// Newell's normal ([`Polygon::planarity_error`]): 10⁻⁴, i.e. 0.1 mm on a 1 m
/// quad. The published Cornell red wall (3.2 mm off-plane) measures 1.6 mm on
/// a 559 mm edge, 2.9·10⁻³, and is split.
pub const PLANARITY_TOLERANCE: Real = 1e-4;

/// True when `poly` has zero area within [`ZERO_AREA_TOLERANCE`].
pub fn is_zero_area(poly: &Polygon) -> bool {
    let e = poly.max_edge_length();
    // Written so that a NaN area also counts as zero.
    let area = poly.area();
    area.is_nan() || area <= ZERO_AREA_TOLERANCE * e * e
}

/// Checks a material: ρ ∈ [0, 1) and Le finite and ≥ 0 in every channel.
pub fn check_material(m: &Material) -> Result<(), SceneErrorKind> {
    for c in 0..3 {
        let rho = m.reflectance[c];
        if !(0.0..1.0).contains(&rho) {
            return Err(SceneErrorKind::Reflectance {
                material: m.name.clone(),
                channel: c,
                value: rho,
            });
        }
    }
    for c in 0..3 {
        let le = m.emission[c];
        if !(le.is_finite() && le >= 0.0) {
            return Err(SceneErrorKind::Emission {
                material: m.name.clone(),
                channel: c,
                value: le,
            });
        }
    }
    Ok(())
}

/// Validates `scene` in place: drops zero-area patches (one warning each) and
/// warns when nothing emits. Errors: no patches, every patch dropped, an index
/// out of range, a non-finite vertex, a non-planar or non-convex patch, ρ outside
/// [0, 1) or Le < 0 in any material. Errors and warnings carry no file: callers
/// that loaded a file (see [`super::obj`]) check its faces first, with lines.
pub fn validate(scene: &mut Scene) -> Result<Vec<SceneWarning>, SceneError> {
    let mut warnings = Vec::new();
    if scene.patches.is_empty() {
        return Err(SceneError::new(SceneErrorKind::NoFaces));
    }
    for m in &scene.materials {
        check_material(m).map_err(SceneError::new)?;
    }
    let surface_name = |scene: &Scene, i: usize| -> String {
        scene
            .surfaces
            .get(scene.patches[i].surface as usize)
            .map(|s| s.name.clone())
            .unwrap_or_default()
    };
    let mut keep = Vec::with_capacity(scene.patches.len());
    for (i, p) in scene.patches.iter().enumerate() {
        // Indices first: the messages below name the surface.
        for (what, index, count) in [
            ("material", p.material, scene.materials.len()),
            ("surface", p.surface, scene.surfaces.len()),
        ] {
            if index as usize >= count {
                return Err(SceneError::new(SceneErrorKind::BadReference {
                    patch: i,
                    what,
                    index,
                    count,
                }));
            }
        }
        if let Some((k, v)) = p
            .polygon
            .vertices()
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(SceneError::new(SceneErrorKind::NonFinite {
                what: format!("vertex {k} of patch {i}"),
                x: v.x,
                y: v.y,
                z: v.z,
            }));
        }
        if is_zero_area(&p.polygon) {
            warnings.push(SceneWarning::new(SceneWarningKind::ZeroArea {
                face: i,
                surface: surface_name(scene, i),
                vertices: (0..p.polygon.len()).collect(),
            }));
            keep.push(false);
            continue;
        }
        if p.polygon.is_quad() {
            let tol = PLANARITY_TOLERANCE * p.polygon.max_edge_length();
            let err = p.polygon.planarity_error();
            if err > tol || !p.polygon.is_convex() {
                return Err(SceneError::new(SceneErrorKind::BadPatch {
                    patch: i,
                    surface: surface_name(scene, i),
                    reason: if err > tol {
                        format!("a non-planar quad ({err:.3e} off its plane, tolerance {tol:.3e})")
                    } else {
                        "a non-convex quad".to_string()
                    },
                }));
            }
        }
        keep.push(true);
    }
    let dropped = keep.iter().filter(|k| !**k).count();
    if dropped == scene.patches.len() {
        return Err(SceneError::new(SceneErrorKind::NothingLeft { dropped }));
    }
    if dropped > 0 {
        let mut it = keep.iter();
        scene.patches.retain(|_| *it.next().unwrap());
    }
    if !scene
        .patches
        .iter()
        .any(|p| scene.materials[p.material as usize].is_emitter() && p.polygon.area() > 0.0)
    {
        warnings.push(SceneWarning::new(SceneWarningKind::NoEmitter));
    }
    Ok(warnings)
}
