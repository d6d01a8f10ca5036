//! A generated open-plan office for scale experiments: a closed room whose
//! floor and ceiling are tiled, with rows of desks and chairs and ceiling-tile
//! light panels. The input-polygon count is the parameter; the layout is
//! deterministic for a seed. Sizes in metres.

use crate::geometry::Polygon;
use crate::math::{Real, Rgb, Vec3};
use crate::scene::model::{Camera, Material, Patch, Scene, Surface};
use serde::{Deserialize, Serialize};

/// Parameters of the office.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OfficeParams {
    /// The requested number of input polygons, in [100, 10⁷] (default: 1000).
    /// The generated count is within 10 % of it.
    pub polygons: usize,
    /// Seed of the chairs' placement (default: 0).
    pub seed: u64,
}

impl Default for OfficeParams {
    fn default() -> Self {
        OfficeParams {
            polygons: 1000,
            seed: 0,
        }
    }
}

/// The range of [`OfficeParams::polygons`].
pub const OFFICE_POLYGONS: std::ops::RangeInclusive<usize> = 100..=10_000_000;

/// Polygons per workstation: desk top (6) and four legs (4 × 4 sides), chair
/// seat (6), back (6) and four legs (4 × 4).
const PER_WORKSTATION: usize = 50;
/// Workstation cell: width along x and depth along z, in metres.
const CELL_W: Real = 1.8;
const CELL_D: Real = 2.4;
/// Free space between the desk block and the walls.
const MARGIN: Real = 1.5;
/// Room height.
const HEIGHT: Real = 3.0;
/// Fewest floor (and ceiling) tiles along an axis, so that lights are ceiling
/// tiles surrounded by plain ones.
const MIN_TILES: usize = 3;

/// The layout chosen for a polygon budget.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Layout {
    rows: usize,
    cols: usize,
    tiles_x: usize,
    tiles_z: usize,
}

impl Layout {
    fn polygons(&self) -> usize {
        4 + 2 * self.tiles_x * self.tiles_z + PER_WORKSTATION * self.rows * self.cols
    }

    fn room(&self) -> (Real, Real) {
        (
            self.cols as Real * CELL_W + 2.0 * MARGIN,
            self.rows as Real * CELL_D + 2.0 * MARGIN,
        )
    }
}

/// Picks the desk grid and the floor/ceiling tiling for `target` polygons:
/// about 80 % of the budget goes to workstations, the rest to tiles, which
/// absorb the remainder so the total lands close to the target.
fn layout(target: usize) -> Layout {
    let min_fixed = 4 + 2 * MIN_TILES * MIN_TILES;
    let budget = target.saturating_sub(min_fixed) as Real * 0.8;
    let n = ((budget / PER_WORKSTATION as Real).floor() as usize).max(1);
    // Rows along z, columns along x; a roughly square room: cols·W ≈ rows·D.
    let rows = ((n as Real * CELL_W / CELL_D).sqrt().round() as usize).max(1);
    let cols = ((n as Real / rows as Real).round() as usize).max(1);
    let probe = Layout {
        rows,
        cols,
        tiles_x: MIN_TILES,
        tiles_z: MIN_TILES,
    };
    let (w, d) = probe.room();
    let rest = target.saturating_sub(4 + PER_WORKSTATION * rows * cols);
    let cells = ((rest as Real / 2.0).round() as usize).max(MIN_TILES * MIN_TILES);
    // Tiles roughly square: tiles_x / tiles_z ≈ w / d; search nearby counts for
    // the total closest to the target.
    let gx0 = (cells as Real * w / d).sqrt().round() as usize;
    let mut best = probe;
    let mut best_err = usize::MAX;
    for gx in gx0.saturating_sub(2).max(MIN_TILES)..=(gx0 + 2).max(MIN_TILES) {
        let gz0 = cells / gx;
        for gz in [gz0, gz0 + 1] {
            let l = Layout {
                tiles_x: gx,
                tiles_z: gz.max(MIN_TILES),
                ..probe
            };
            let err = l.polygons().abs_diff(target);
            if err < best_err {
                best = l;
                best_err = err;
            }
        }
    }
    best
}

/// A small, self-contained generator (SplitMix64) so the layout does not move
/// when other samplers change.
struct SplitMix(u64);

impl SplitMix {
    fn next_real(&mut self) -> Real {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as Real * (1.0 / (1u64 << 53) as Real)
    }
}

/// Which faces of a box to emit.
#[derive(Clone, Copy)]
struct Faces {
    top: bool,
    bottom: bool,
}

const ALL: Faces = Faces {
    top: true,
    bottom: true,
};
const SIDES: Faces = Faces {
    top: false,
    bottom: false,
};

/// Appends the outward-facing quads of the box `lo..hi` (in the frame of a
/// chair or desk), rotated by `yaw` about the vertical through `pivot` and
/// moved so that the frame's origin lands on `pivot`.
fn push_box(
    out: &mut Vec<Patch>,
    (lo, hi): (Vec3, Vec3),
    pivot: Vec3,
    yaw: Real,
    faces: Faces,
    (material, surface): (u32, u32),
) {
    let (s, c) = yaw.sin_cos();
    let corner = |i: usize, j: usize, k: usize| {
        let x = if i == 0 { lo.x } else { hi.x };
        let y = if j == 0 { lo.y } else { hi.y };
        let z = if k == 0 { lo.z } else { hi.z };
        pivot + Vec3::new(c * x + s * z, y, -s * x + c * z)
    };
    // Each face counter-clockwise seen from outside (the normal points out).
    let mut quads: Vec<[(usize, usize, usize); 4]> = vec![
        [(1, 0, 0), (1, 1, 0), (1, 1, 1), (1, 0, 1)], // +x
        [(0, 0, 0), (0, 0, 1), (0, 1, 1), (0, 1, 0)], // −x
        [(0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)], // +z
        [(0, 0, 0), (0, 1, 0), (1, 1, 0), (1, 0, 0)], // −z
    ];
    if faces.top {
        quads.push([(0, 1, 0), (0, 1, 1), (1, 1, 1), (1, 1, 0)]);
    }
    if faces.bottom {
        quads.push([(0, 0, 0), (1, 0, 0), (1, 0, 1), (0, 0, 1)]);
    }
    for q in quads {
        let [a, b, cc, d] = q.map(|(i, j, k)| corner(i, j, k));
        out.push(Patch {
            polygon: Polygon::quad(a, b, cc, d),
            material,
            surface,
        });
    }
}

/// A box from its two corners.
fn b(lo: [Real; 3], hi: [Real; 3]) -> (Vec3, Vec3) {
    (Vec3::from_array(lo), Vec3::from_array(hi))
}

/// A generated open-plan office of about `params.polygons` input polygons, in
/// metres: a closed room [0, W] × [0, 3] × [0, D] (inward-facing floor, ceiling
/// and four walls), floor and ceiling tiled, every sixth ceiling tile or so an
/// emitting light panel (Le = (8, 7.6, 6.8) W·sr⁻¹·m⁻²), and rows of desks
/// (top and four legs) with a chair each (seat, back, four legs) placed with
/// seeded jitter. Every polygon is a rectangle; boxes face outwards.
///
/// Surfaces: `floor`, `ceiling`, `lights`, `walls`, `desks`, `chairs`.
/// Materials: `carpet` (ρ 0.25, 0.25, 0.28), `paint` (0.7, 0.7, 0.65),
/// `ceiling_tile` (0.8), `light` (ρ 0.8), `wood` (0.55, 0.4, 0.25),
/// `metal` (0.5), `fabric` (0.15, 0.2, 0.45).
///
/// The count is within 10 % of the request for 100 ≤ polygons ≤ 10⁷ (the
/// parameter range; [`crate::scene::load`] rejects others; here they are
/// clamped into it). It does not depend on the seed.
pub fn office(params: OfficeParams) -> Scene {
    let target = params
        .polygons
        .clamp(*OFFICE_POLYGONS.start(), *OFFICE_POLYGONS.end());
    let l = layout(target);
    let (w, d) = l.room();
    let h = HEIGHT;

    let materials = vec![
        Material::diffuse("carpet", Rgb::new(0.25, 0.25, 0.28)),
        Material::diffuse("paint", Rgb::new(0.7, 0.7, 0.65)),
        Material::diffuse("ceiling_tile", Rgb::splat(0.8)),
        Material::emitter("light", Rgb::splat(0.8), Rgb::new(8.0, 7.6, 6.8)),
        Material::diffuse("wood", Rgb::new(0.55, 0.4, 0.25)),
        Material::diffuse("metal", Rgb::splat(0.5)),
        Material::diffuse("fabric", Rgb::new(0.15, 0.2, 0.45)),
    ];
    let (carpet, paint, tile, light, wood, metal, fabric) = (0, 1, 2, 3, 4, 5, 6);
    let names = ["floor", "ceiling", "lights", "walls", "desks", "chairs"];
    let (floor_s, ceiling_s, lights_s, walls_s, desks_s, chairs_s) = (0, 1, 2, 3, 4, 5);
    let surfaces = names
        .iter()
        .map(|n| Surface {
            name: n.to_string(),
        })
        .collect();

    let mut patches = Vec::with_capacity(l.polygons());
    // Floor (normal +y) and ceiling (normal −y) tiles.
    let (tw, td) = (w / l.tiles_x as Real, d / l.tiles_z as Real);
    for j in 0..l.tiles_z {
        for i in 0..l.tiles_x {
            let (x0, x1) = (i as Real * tw, (i + 1) as Real * tw);
            let (z0, z1) = (j as Real * td, (j + 1) as Real * td);
            let (x1, z1) = (
                if i + 1 == l.tiles_x { w } else { x1 },
                if j + 1 == l.tiles_z { d } else { z1 },
            );
            patches.push(Patch {
                polygon: Polygon::quad(
                    Vec3::new(x0, 0.0, z0),
                    Vec3::new(x0, 0.0, z1),
                    Vec3::new(x1, 0.0, z1),
                    Vec3::new(x1, 0.0, z0),
                ),
                material: carpet,
                surface: floor_s,
            });
            let is_light = i % 3 == 1 && j % 2 == 1;
            patches.push(Patch {
                polygon: Polygon::quad(
                    Vec3::new(x0, h, z0),
                    Vec3::new(x1, h, z0),
                    Vec3::new(x1, h, z1),
                    Vec3::new(x0, h, z1),
                ),
                material: if is_light { light } else { tile },
                surface: if is_light { lights_s } else { ceiling_s },
            });
        }
    }
    // Walls, facing into the room.
    let wall = |a: [Real; 3], b: [Real; 3], c: [Real; 3], dd: [Real; 3]| Patch {
        polygon: Polygon::quad(
            Vec3::from_array(a),
            Vec3::from_array(b),
            Vec3::from_array(c),
            Vec3::from_array(dd),
        ),
        material: paint,
        surface: walls_s,
    };
    patches.push(wall(
        [0.0, 0.0, 0.0],
        [w, 0.0, 0.0],
        [w, h, 0.0],
        [0.0, h, 0.0],
    )); // z = 0, +z
    patches.push(wall([w, 0.0, d], [0.0, 0.0, d], [0.0, h, d], [w, h, d])); // z = d, −z
    patches.push(wall(
        [0.0, 0.0, d],
        [0.0, 0.0, 0.0],
        [0.0, h, 0.0],
        [0.0, h, d],
    )); // x = 0, +x
    patches.push(wall([w, 0.0, 0.0], [w, 0.0, d], [w, h, d], [w, h, 0.0])); // x = w, −x

    // Workstations: in cell (r, c), the desk at the back of the cell (+z side),
    // the chair in front of it facing +z, pulled out and turned at random.
    let mut rng = SplitMix(params.seed ^ 0x6F66_6669_6365);
    let desk = (wood, desks_s);
    let desk_leg = (metal, desks_s);
    let seat = (fabric, chairs_s);
    let chair_leg = (metal, chairs_s);
    for r in 0..l.rows {
        for c in 0..l.cols {
            let x0 = MARGIN + c as Real * CELL_W;
            let z0 = MARGIN + r as Real * CELL_D;
            // Desk: 1.6 × 0.8 m top, 3 cm thick at 72–75 cm; 5 cm square legs.
            let pivot = Vec3::new(x0 + 0.9, 0.0, z0 + 1.8);
            push_box(
                &mut patches,
                b([-0.8, 0.72, -0.4], [0.8, 0.75, 0.4]),
                pivot,
                0.0,
                ALL,
                desk,
            );
            for (lx, lz) in [(-0.75, -0.35), (0.7, -0.35), (-0.75, 0.3), (0.7, 0.3)] {
                push_box(
                    &mut patches,
                    b([lx, 0.0, lz], [lx + 0.05, 0.72, lz + 0.05]),
                    pivot,
                    0.0,
                    SIDES,
                    desk_leg,
                );
            }
            // Chair: 45 cm seat at 42–47 cm, back 1 cm behind it up to 95 cm,
            // 3 cm legs; yaw ±20°, pulled 0–30 cm away from the desk. Its
            // footprint (radius 0.36 m) stays clear of both desks' edges.
            let yaw = (rng.next_real() - 0.5) * 40f64.to_radians();
            let pull = 0.3 * rng.next_real();
            let pivot = Vec3::new(x0 + 0.9, 0.0, z0 + 1.0 - pull);
            push_box(
                &mut patches,
                b([-0.225, 0.42, -0.225], [0.225, 0.47, 0.225]),
                pivot,
                yaw,
                ALL,
                seat,
            );
            push_box(
                &mut patches,
                b([-0.2, 0.42, -0.275], [0.2, 0.95, -0.235]),
                pivot,
                yaw,
                ALL,
                seat,
            );
            for (lx, lz) in [
                (-0.205, -0.205),
                (0.175, -0.205),
                (-0.205, 0.175),
                (0.175, 0.175),
            ] {
                push_box(
                    &mut patches,
                    b([lx, 0.0, lz], [lx + 0.03, 0.42, lz + 0.03]),
                    pivot,
                    yaw,
                    SIDES,
                    chair_leg,
                );
            }
        }
    }
    debug_assert_eq!(patches.len(), l.polygons());

    Scene {
        name: "office".to_string(),
        patches,
        materials,
        surfaces,
        camera: Some(Camera {
            eye: Vec3::new(0.5 * w, 1.6, 0.3),
            look_at: Vec3::new(0.5 * w, 1.0, d),
            up: Vec3::Y,
            fov_y_degrees: 60.0,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_hits_the_target() {
        for target in [100, 150, 300, 1000, 3000, 10_000, 100_000] {
            let l = layout(target);
            let n = l.polygons();
            assert!(
                n.abs_diff(target) as Real <= 0.1 * target as Real,
                "{target} → {n} ({l:?})"
            );
        }
    }
}
