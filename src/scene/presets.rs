//! Built-in scenes, each a function with parameters: the published Cornell box,
//! the furnace cube (exact answer B = E/(1 − ρ)), directly opposed plates and a
//! generated office for scale.

mod office;

pub use office::{OFFICE_POLYGONS, OfficeParams, office};

use super::cornell_data::CORNELL_FACES;
use super::model::{Camera, Material, Patch, Scene, Surface};
use crate::geometry::Polygon;
use crate::math::{Real, Rgb, Vec3};
use serde::{Deserialize, Serialize};

/// The Cornell box (Cornell Program of Computer Graphics, published geometry in
/// mm, materials of `tests/data/cornell_box.mtl`): the same scene, surface
/// names, patch order and camera as `tests/data/cornell_box.obj`.
pub fn cornell() -> Scene {
    let materials = vec![
        Material::diffuse("white", Rgb::new(0.73, 0.73, 0.73)),
        Material::diffuse("red", Rgb::new(0.63, 0.065, 0.05)),
        Material::diffuse("green", Rgb::new(0.14, 0.45, 0.091)),
        Material::emitter(
            "light",
            Rgb::new(0.78, 0.78, 0.78),
            Rgb::new(17.0, 12.0, 4.0),
        ),
    ];
    let mut surfaces = Vec::new();
    let mut patches = Vec::new();
    for (surface, material, faces) in CORNELL_FACES {
        let material = materials
            .iter()
            .position(|m| m.name == *material)
            .expect("Cornell table names a known material") as u32;
        surfaces.push(Surface {
            name: surface.to_string(),
        });
        let surface = (surfaces.len() - 1) as u32;
        for face in *faces {
            let verts: Vec<Vec3> = face.iter().map(|v| Vec3::from_array(*v)).collect();
            let polygon =
                Polygon::from_vertices(&verts).expect("Cornell faces have 3 or 4 vertices");
            patches.push(Patch {
                polygon,
                material,
                surface,
            });
        }
    }
    Scene {
        name: "cornell".to_string(),
        patches,
        materials,
        surfaces,
        camera: Some(Camera {
            eye: Vec3::new(278.0, 273.0, -800.0),
            look_at: Vec3::new(278.0, 273.0, 0.0),
            up: Vec3::Y,
            fov_y_degrees: 39.3,
        }),
    }
}

/// Parameters of the furnace cube.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FurnaceParams {
    /// Edge length of the cube (default: 1).
    pub side: Real,
    /// Reflectance ρ of every face, every channel (default: 0.5).
    pub reflectance: Real,
    /// Emitted radiance Le of every face, every channel (default: 1).
    pub emission: Real,
}

impl Default for FurnaceParams {
    fn default() -> Self {
        FurnaceParams {
            side: 1.0,
            reflectance: 0.5,
            emission: 1.0,
        }
    }
}

/// A closed cube [0, side]³ with inward normals, every face of reflectance ρ and
/// emitted radiance Le. Every face sees only the others, so the exact answer is
/// B = E/(1 − ρ) everywhere, L = Le/(1 − ρ). Surfaces: `x_min`, `x_max`,
/// `y_min`, `y_max`, `z_min`, `z_max`. The camera sits at the centre looking at `z_max`.
pub fn furnace(params: FurnaceParams) -> Scene {
    let s = params.side;
    let material = Material::emitter(
        "furnace",
        Rgb::splat(params.reflectance),
        Rgb::splat(params.emission),
    );
    let center = Vec3::splat(0.5 * s);
    let mut surfaces = Vec::new();
    let mut patches = Vec::new();
    for axis in 0..3 {
        for (side_name, coord) in [("min", 0.0), ("max", s)] {
            // Two tangent axes in cyclic order, so the quad is a square at `coord`.
            let (t1, t2) = ((axis + 1) % 3, (axis + 2) % 3);
            let corner = |a: Real, b: Real| {
                let mut p = [0.0; 3];
                p[axis] = coord;
                p[t1] = a;
                p[t2] = b;
                Vec3::from_array(p)
            };
            let mut quad = Polygon::quad(
                corner(0.0, 0.0),
                corner(s, 0.0),
                corner(s, s),
                corner(0.0, s),
            );
            // Orient the face towards the inside of the cube.
            if quad.normal().dot(center - quad.centroid()) < 0.0 {
                quad = quad.flipped();
            }
            surfaces.push(Surface {
                name: format!("{}_{}", ["x", "y", "z"][axis], side_name),
            });
            patches.push(Patch {
                polygon: quad,
                material: 0,
                surface: (surfaces.len() - 1) as u32,
            });
        }
    }
    Scene {
        name: "furnace".to_string(),
        patches,
        materials: vec![material],
        surfaces,
        camera: Some(Camera {
            eye: center,
            look_at: Vec3::new(0.5 * s, 0.5 * s, s),
            up: Vec3::Y,
            fov_y_degrees: 60.0,
        }),
    }
}

/// Parameters of the parallel plates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlatesParams {
    /// Edge length of both squares (default: 1).
    pub side: Real,
    /// Distance between them (default: 1).
    pub distance: Real,
}

impl Default for PlatesParams {
    fn default() -> Self {
        PlatesParams {
            side: 1.0,
            distance: 1.0,
        }
    }
}

/// Two directly opposed parallel squares facing each other: `lower` at z = 0
/// (normal +z, emitting Le = 1, ρ = 0.5) and `upper` at z = distance (normal −z,
/// ρ = 0.5), open to a black environment. F between them is Howell's C-11.
pub fn plates(params: PlatesParams) -> Scene {
    let (s, d) = (params.side, params.distance);
    let lower = Polygon::quad(
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(s, 0.0, 0.0),
        Vec3::new(s, s, 0.0),
        Vec3::new(0.0, s, 0.0),
    );
    let upper = Polygon::quad(
        Vec3::new(0.0, s, d),
        Vec3::new(s, s, d),
        Vec3::new(s, 0.0, d),
        Vec3::new(0.0, 0.0, d),
    );
    Scene {
        name: "plates".to_string(),
        patches: vec![
            Patch {
                polygon: lower,
                material: 0,
                surface: 0,
            },
            Patch {
                polygon: upper,
                material: 1,
                surface: 1,
            },
        ],
        materials: vec![
            Material::emitter("lower", Rgb::splat(0.5), Rgb::ONE),
            Material::diffuse("upper", Rgb::splat(0.5)),
        ],
        surfaces: vec![
            Surface {
                name: "lower".to_string(),
            },
            Surface {
                name: "upper".to_string(),
            },
        ],
        camera: Some(Camera {
            eye: Vec3::new(0.5 * s, -2.0 * s, 0.5 * d),
            look_at: Vec3::new(0.5 * s, 0.5 * s, 0.5 * d),
            up: Vec3::Z,
            fov_y_degrees: 45.0,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cornell_has_published_surfaces() {
        let s = cornell();
        assert_eq!(s.surfaces.len(), 16);
        assert_eq!(s.patches.len(), 20);
        let light = s.surface_index("light").unwrap() as usize;
        assert!((s.surface_areas()[light] - 130.0 * 105.0).abs() < 1e-9);
    }

    #[test]
    fn furnace_faces_point_inward_and_close() {
        let s = furnace(FurnaceParams::default());
        assert_eq!(s.patches.len(), 6);
        for p in &s.patches {
            assert!(
                p.polygon
                    .normal()
                    .dot(Vec3::splat(0.5) - p.polygon.centroid())
                    > 0.0
            );
            assert!((p.polygon.area() - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn plates_face_each_other() {
        let s = plates(PlatesParams::default());
        assert_eq!(s.patches[0].polygon.normal(), Vec3::Z);
        assert_eq!(s.patches[1].polygon.normal(), -Vec3::Z);
    }
}
