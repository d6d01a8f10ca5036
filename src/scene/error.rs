//! What can be wrong with a scene? Typed errors and warnings that name the file,
//! the line or face, what is wrong and what to do.

use std::fmt;
use std::path::PathBuf;

/// A scene that cannot be used: the file and line at fault (where known) and why.
///
/// Displays as `path:line: message`, e.g.
/// `box.obj:14: face 12 (surface `floor`) has zero area (vertices 3, 3, 7); remove it or fix its vertices`.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    /// The file at fault (the OBJ or MTL file); `None` for a preset.
    pub path: Option<PathBuf>,
    /// The 1-based line in `path`, where known.
    pub line: Option<usize>,
    /// What is wrong.
    pub kind: SceneErrorKind,
}

impl SceneError {
    /// An error with no file (a preset or a scene built in code).
    pub fn new(kind: SceneErrorKind) -> SceneError {
        SceneError {
            path: None,
            line: None,
            kind,
        }
    }

    /// An error in `path`, at `line` if known.
    pub fn at(path: impl Into<PathBuf>, line: Option<usize>, kind: SceneErrorKind) -> SceneError {
        SceneError {
            path: Some(path.into()),
            line,
            kind,
        }
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_location(f, self.path.as_ref(), self.line)?;
        write!(f, "{}", self.kind)
    }
}

impl std::error::Error for SceneError {}

fn write_location(
    f: &mut fmt::Formatter<'_>,
    path: Option<&PathBuf>,
    line: Option<usize>,
) -> fmt::Result {
    match (path, line) {
        (Some(p), Some(l)) => write!(f, "{}:{l}: ", p.display()),
        (Some(p), None) => write!(f, "{}: ", p.display()),
        (None, Some(l)) => write!(f, "line {l}: "),
        (None, None) => Ok(()),
    }
}

/// The colour channel names, for messages.
pub(crate) const CHANNELS: [&str; 3] = ["red", "green", "blue"];

/// Why a scene cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneErrorKind {
    /// The SCENE word is neither a preset name nor a path ending in `.obj`.
    #[error(
        "unknown scene `{word}`; use a preset (cornell, furnace, plates, office) or a path to an .obj file"
    )]
    UnknownScene {
        /// The word as given.
        word: String,
    },
    /// The OBJ file does not exist or cannot be read.
    #[error("cannot read the OBJ file: {reason}; check the path")]
    MissingObj {
        /// The operating system's reason.
        reason: String,
    },
    /// The MTL file named by `mtllib` does not exist or cannot be read.
    #[error(
        "cannot read the material library `{}`: {reason}; put it next to the OBJ file or fix the `mtllib` line",
        mtl.display()
    )]
    MissingMtl {
        /// The MTL path as resolved.
        mtl: PathBuf,
        /// The operating system's reason.
        reason: String,
    },
    /// A line of the OBJ or MTL file cannot be parsed.
    #[error("cannot parse `{text}`: {reason}")]
    Parse {
        /// The offending line (trimmed).
        text: String,
        /// What is wrong and what was expected.
        reason: String,
    },
    /// A face refers to a vertex that does not exist.
    #[error(
        "face {face} refers to vertex {index}, but only {count} vertices are defined before it; fix the index (indices start at 1; negative ones count back from the last vertex)"
    )]
    BadIndex {
        /// The 1-based face number in the file.
        face: usize,
        /// The index as written (1-based, or negative for relative).
        index: i64,
        /// How many vertices the file defines up to that face.
        count: usize,
    },
    /// The OBJ reader (tobj) refused the file after the pre-scan passed it.
    #[error("the OBJ reader failed: {reason}")]
    Load {
        /// tobj's reason.
        reason: String,
    },
    /// The file has no faces at all.
    #[error("the scene has no faces; a radiosity scene needs polygons (`f` lines)")]
    NoFaces,
    /// Every face was degenerate and dropped.
    #[error(
        "all {dropped} faces have zero area, nothing is left to light; fix the vertex coordinates"
    )]
    NothingLeft {
        /// How many faces were dropped.
        dropped: usize,
    },
    /// A vertex coordinate is NaN or infinite.
    #[error(
        "{what} has a non-finite coordinate ({x}, {y}, {z}); every coordinate must be a finite number"
    )]
    NonFinite {
        /// Which vertex: `vertex 7` (1-based, as in the OBJ file) or `vertex 2 of patch 5`.
        what: String,
        /// The x coordinate.
        x: f64,
        /// The y coordinate.
        y: f64,
        /// The z coordinate.
        z: f64,
    },
    /// A patch of a scene built in code that is not a planar convex polygon.
    #[error("patch {patch} (surface `{surface}`) is {reason}; patches must be planar and convex")]
    BadPatch {
        /// The patch index.
        patch: usize,
        /// The patch's surface.
        surface: String,
        /// What is wrong.
        reason: String,
    },
    /// A polygon that cannot be triangulated (self-intersecting or folded).
    #[error(
        "face {face} (surface `{surface}`) is self-intersecting and cannot be triangulated; fix its vertex order"
    )]
    SelfIntersecting {
        /// The 1-based face number.
        face: usize,
        /// The face's surface.
        surface: String,
    },
    /// A reflectance channel outside [0, 1).
    #[error(
        "material `{material}` has reflectance {value} in the {} channel; ρ must lie in [0, 1): with ρ ≥ 1 a closed scene gains energy at every bounce and every solver diverges (ρ < 0 is unphysical); lower it below 1 (`Kd` in an MTL file)",
        CHANNELS[*channel]
    )]
    Reflectance {
        /// The material's name.
        material: String,
        /// The channel index (0 red, 1 green, 2 blue).
        channel: usize,
        /// The value given.
        value: f64,
    },
    /// A negative or non-finite emission channel.
    #[error(
        "material `{material}` has emitted radiance {value} in the {} channel; Le must be a finite number ≥ 0; fix Ke",
        CHANNELS[*channel]
    )]
    Emission {
        /// The material's name.
        material: String,
        /// The channel index (0 red, 1 green, 2 blue).
        channel: usize,
        /// The value given.
        value: f64,
    },
    /// A patch refers to a material or surface index that does not exist
    /// (a scene built in code).
    #[error("patch {patch} refers to {what} {index}, but the scene has only {count}")]
    BadReference {
        /// The patch index.
        patch: usize,
        /// `material` or `surface`.
        what: &'static str,
        /// The index given.
        index: u32,
        /// How many exist.
        count: usize,
    },
    /// A preset parameter out of its range.
    #[error("{preset} preset: {name} = {value} is out of range; {expected}")]
    BadParameter {
        /// The preset's name.
        preset: &'static str,
        /// The parameter's name.
        name: &'static str,
        /// The value given, as text.
        value: String,
        /// The valid range.
        expected: &'static str,
    },
}

/// Something odd about a scene that is still usable: where, and what was done.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneWarning {
    /// The file concerned (OBJ or MTL); `None` for a preset.
    pub path: Option<PathBuf>,
    /// The 1-based line in `path`, where known.
    pub line: Option<usize>,
    /// What is odd and what was done.
    pub kind: SceneWarningKind,
}

impl SceneWarning {
    /// A warning with no file.
    pub fn new(kind: SceneWarningKind) -> SceneWarning {
        SceneWarning {
            path: None,
            line: None,
            kind,
        }
    }
}

impl fmt::Display for SceneWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_location(f, self.path.as_ref(), self.line)?;
        write!(f, "{}", self.kind)
    }
}

/// The kinds of [`SceneWarning`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneWarningKind {
    /// A face of zero area, dropped.
    #[error(
        "face {face} (surface `{surface}`) has zero area (vertices {}); dropped; remove it or fix its vertices",
        join(vertices)
    )]
    ZeroArea {
        /// The 1-based face number (OBJ) or patch index (scenes built in code).
        face: usize,
        /// The face's surface.
        surface: String,
        /// Its vertex numbers (1-based, as in the file) or patch-local indices.
        vertices: Vec<usize>,
    },
    /// A non-planar quad, split into two triangles along its v0–v2 diagonal.
    #[error(
        "face {face} (surface `{surface}`) is a non-planar quad (a vertex lies {deviation:.3e} off the plane through its first vertex, tolerance {tolerance:.3e}); split into two triangles along its first diagonal"
    )]
    NonPlanarQuad {
        /// The 1-based face number.
        face: usize,
        /// The face's surface.
        surface: String,
        /// The largest vertex distance from the plane through the first vertex
        /// with Newell's normal, in scene units.
        deviation: f64,
        /// The tolerance applied, in scene units.
        tolerance: f64,
    },
    /// A non-planar polygon with more than four vertices, triangulated.
    #[error(
        "face {face} (surface `{surface}`) is a non-planar polygon of {vertices} vertices (a vertex lies {deviation:.3e} off the plane through its first vertex, tolerance {tolerance:.3e}); triangulated"
    )]
    NonPlanarPolygon {
        /// The 1-based face number.
        face: usize,
        /// The face's surface.
        surface: String,
        /// Its vertex count.
        vertices: usize,
        /// The largest vertex distance from the plane through the first vertex, in scene units.
        deviation: f64,
        /// The tolerance applied, in scene units.
        tolerance: f64,
    },
    /// A face whose material is not defined; the default material is used.
    #[error(
        "face {face} (surface `{surface}`) {}; using the default material `{}` (ρ = 0.5, no emission); define it in the MTL file",
        asked(material),
        super::validate::DEFAULT_MATERIAL
    )]
    MissingMaterial {
        /// The first 1-based face number that uses it.
        face: usize,
        /// The face's surface.
        surface: String,
        /// The material name asked for (empty when the face has no `usemtl`).
        material: String,
    },
    /// Nothing emits: every solution is black.
    #[error("no material emits light (every Ke is 0); the solution will be black everywhere")]
    NoEmitter,
}

fn asked(material: &str) -> String {
    if material.is_empty() {
        "has no material (no `usemtl` before it)".to_string()
    } else {
        format!("uses material `{material}`, which no MTL file defines")
    }
}

fn join(v: &[usize]) -> String {
    v.iter()
        .map(|i| i.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}
