//! A frame as the page draws it: triangles with a linear colour per vertex,
//! and line segments for the element outlines, in one little-endian binary
//! buffer.
//!
//! Layout: the magic `RADF`, then `u32` version (1), frame number, vertex
//! count V and line-vertex count L; then V·3 `f32` positions, V·3 `f32`
//! colours (linear, W·sr⁻¹·m⁻²: the page applies exposure and sRGB), and L·3
//! `f32` line endpoints (pairs).

use super::session::Frame;
use crate::math::{PI, Rgb, Vec3};
use crate::mesh::{self, MeshOptions, Reconstruction};
use crate::scene::Scene;
use crate::solution::Solution;

/// What a frame's colours show.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DisplayMode {
    /// Smooth vertex radiance over the conforming mesh.
    Smooth,
    /// Each leaf's own radiance.
    Flat,
    /// Each leaf's unshot radiance ΔB/π (progressive refinement).
    Unshot,
    /// The elements of one hierarchy level (and leaves above it), each with
    /// its mean radiance.
    Level(u32),
}

impl DisplayMode {
    /// Parses `smooth`, `flat`, `unshot` or `level` with its level.
    pub fn parse(mode: &str, level: Option<u32>) -> Result<DisplayMode, String> {
        match mode {
            "smooth" => Ok(DisplayMode::Smooth),
            "flat" => Ok(DisplayMode::Flat),
            "unshot" => Ok(DisplayMode::Unshot),
            "level" => Ok(DisplayMode::Level(level.unwrap_or(0))),
            other => Err(format!(
                "unknown display mode `{other}`: use smooth, flat, unshot or level (with level=N)"
            )),
        }
    }
}

/// Why a frame could not be drawn in a mode.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    /// The method has no unshot radiosity.
    #[error("this solve has no unshot radiosity (only progressive refinement shoots)")]
    NoUnshot,
    /// The method has no hierarchy.
    #[error("this solve has no element hierarchy (only the hierarchical method refines)")]
    NoTree,
    /// Smooth radiance needs the scene, and there is none.
    #[error("smooth radiance needs the scene the solution belongs to")]
    NoScene,
    /// The conforming mesh failed.
    #[error("meshing the frame: {0}")]
    Mesh(#[from] crate::mesh::MeshError),
}

/// Triangles and lines being assembled.
#[derive(Default)]
struct Buffers {
    positions: Vec<f32>,
    colours: Vec<f32>,
    lines: Vec<f32>,
}

impl Buffers {
    fn vertex(&mut self, p: Vec3, c: Rgb) {
        self.positions.extend([p.x as f32, p.y as f32, p.z as f32]);
        self.colours.extend(c.0.map(|v| v as f32));
    }

    /// A polygon as a fan of triangles in one colour, with its outline.
    fn polygon(&mut self, poly: &crate::geometry::Polygon, c: Rgb) {
        let v = poly.vertices();
        for k in 1..v.len() - 1 {
            self.vertex(v[0], c);
            self.vertex(v[k], c);
            self.vertex(v[k + 1], c);
        }
        self.outline(poly);
    }

    /// A mesh's triangles with their vertex radiance, and, when asked,
    /// each triangle's edges as outlines.
    fn mesh(&mut self, mesh: &crate::mesh::Mesh, outlines: bool) {
        for t in &mesh.triangles {
            for &i in t {
                self.vertex(mesh.positions[i as usize], mesh.radiance[i as usize]);
            }
            if outlines {
                let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
                self.outline(&crate::geometry::Polygon::triangle(a, b, c));
            }
        }
    }

    fn outline(&mut self, poly: &crate::geometry::Polygon) {
        for (a, b) in poly.edges() {
            self.lines
                .extend([a.x, a.y, a.z, b.x, b.y, b.z].map(|x| x as f32));
        }
    }

    fn encode(self, number: u64) -> Vec<u8> {
        let v = self.positions.len() / 3;
        let l = self.lines.len() / 3;
        let mut out = Vec::with_capacity(20 + 4 * (self.positions.len() * 2 + self.lines.len()));
        out.extend_from_slice(b"RADF");
        for x in [1, number as u32, v as u32, l as u32] {
            out.extend_from_slice(&x.to_le_bytes());
        }
        for x in self
            .positions
            .iter()
            .chain(&self.colours)
            .chain(&self.lines)
        {
            out.extend_from_slice(&x.to_le_bytes());
        }
        out
    }
}

/// The frame in `mode`, encoded. Smooth mode meshes the solution over
/// `scene`, and needs it.
pub fn encode(
    scene: Option<&Scene>,
    frame: &Frame,
    mode: DisplayMode,
) -> Result<Vec<u8>, FrameError> {
    let mut buf = Buffers::default();
    let leaves = &frame.solution.elements;
    match mode {
        DisplayMode::Flat => {
            for e in leaves {
                buf.polygon(&e.polygon, e.radiosity / PI);
            }
        }
        DisplayMode::Unshot => {
            let unshot = frame.unshot.as_ref().ok_or(FrameError::NoUnshot)?;
            for (e, u) in leaves.iter().zip(unshot) {
                buf.polygon(&e.polygon, *u / PI);
            }
        }
        DisplayMode::Level(level) => {
            let tree = frame.tree.as_ref().ok_or(FrameError::NoTree)?;
            for e in tree
                .iter()
                .filter(|e| e.level == level || (e.leaf && e.level < level))
            {
                buf.polygon(&e.polygon, e.radiosity / PI);
            }
        }
        DisplayMode::Smooth => {
            append_smooth(&mut buf, scene.ok_or(FrameError::NoScene)?, &frame.solution)?;
            for e in leaves {
                buf.outline(&e.polygon);
            }
        }
    }
    Ok(buf.encode(frame.number))
}

/// A saved mesh (its triangles and vertex radiance) as a frame, with the
/// triangles' edges as its outlines.
pub fn encode_mesh(mesh: &crate::mesh::Mesh, number: u64) -> Vec<u8> {
    let mut buf = Buffers::default();
    buf.mesh(mesh, true);
    buf.encode(number)
}

fn append_smooth(buf: &mut Buffers, scene: &Scene, solution: &Solution) -> Result<(), FrameError> {
    let m = mesh::build(
        scene,
        solution,
        &MeshOptions {
            reconstruction: Reconstruction::Smooth,
            ..MeshOptions::default()
        },
    )?;
    buf.mesh(&m, false);
    Ok(())
}
