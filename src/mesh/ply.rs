//! The mesh as a PLY file (Turk 1994), binary little-endian or ASCII, and a
//! reader for the files it writes (and most triangle/polygon PLY files).
//!
//! Vertices carry `float x y z` and `float red green blue`: the *linear
//! radiance* L = B/π, unbounded (the Cornell light is ≈ 17). We chose float
//! colours over `uchar` so that the file keeps the solution's physical values
//! for `radiosity render FILE.ply`; MeshLab and Blender read `float red/green/blue`
//! as vertex colour (values above 1 show saturated). Faces are `list uchar int
//! vertex_indices` with `int surface` and `int patch`. The header carries
//! `comment surface K NAME` per scene surface and, when the scene has one,
//! `comment camera eye X Y Z look_at X Y Z up X Y Z fov DEG`, so that a render
//! of the file uses the scene's camera by default.

use super::Mesh;
use crate::math::{Real, Rgb, Vec3};
use crate::scene::Camera;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The PLY encoding.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PlyFormat {
    /// `binary_little_endian 1.0` (default: compact and exact for `f32`).
    #[default]
    BinaryLittleEndian,
    /// `ascii 1.0`, human-readable.
    Ascii,
}

/// What goes into a PLY file besides the mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlyOptions {
    /// The encoding (default: binary little-endian).
    pub format: PlyFormat,
    /// The camera stored in the header (default: none).
    pub camera: Option<Camera>,
    /// Surface names stored in the header, indexed like the faces' `surface` (default: none).
    pub surface_names: Vec<String>,
    /// Free comment lines (default: none).
    pub comments: Vec<String>,
}

/// A PLY file read back: the mesh and the header's camera, names and comments.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlyFile {
    /// The mesh (positions and colours widened from the file's types).
    pub mesh: Mesh,
    /// The camera from a `comment camera …` line.
    pub camera: Option<Camera>,
    /// Surface names from `comment surface K NAME` lines (empty string where missing).
    pub surface_names: Vec<String>,
    /// The other comment lines.
    pub comments: Vec<String>,
}

/// Why a PLY file could not be written or read.
#[derive(Debug, Error)]
pub enum PlyError {
    /// The file could not be read or written (the system's reason is the source).
    #[error("cannot access {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// The file is not a PLY file this reader understands.
    #[error("{path}:{line}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// The header or ASCII body line (0 in a binary body).
        line: usize,
        /// What is wrong, and what would be right.
        message: String,
    },
}

fn camera_comment(c: &Camera) -> String {
    format!(
        "camera eye {} {} {} look_at {} {} {} up {} {} {} fov {}",
        c.eye.x,
        c.eye.y,
        c.eye.z,
        c.look_at.x,
        c.look_at.y,
        c.look_at.z,
        c.up.x,
        c.up.y,
        c.up.z,
        c.fov_y_degrees
    )
}

fn parse_camera(rest: &str) -> Option<Camera> {
    let t: Vec<&str> = rest.split_whitespace().collect();
    if t.len() != 14 || t[0] != "eye" || t[4] != "look_at" || t[8] != "up" || t[12] != "fov" {
        return None;
    }
    let num = |i: usize| t[i].parse::<Real>().ok();
    let v = |i: usize| Some(Vec3::new(num(i)?, num(i + 1)?, num(i + 2)?));
    Some(Camera {
        eye: v(1)?,
        look_at: v(5)?,
        up: v(9)?,
        fov_y_degrees: num(13)?,
    })
}

/// The PLY encoding of `mesh` (positions and colours rounded to `f32`).
pub fn to_bytes(mesh: &Mesh, opts: &PlyOptions) -> Vec<u8> {
    use std::fmt::Write as _;
    let mut h = String::new();
    let fmt = match opts.format {
        PlyFormat::BinaryLittleEndian => "binary_little_endian",
        PlyFormat::Ascii => "ascii",
    };
    let _ = writeln!(h, "ply\nformat {fmt} 1.0");
    let _ = writeln!(
        h,
        "comment radiosity mesh: vertex red/green/blue are linear radiance L = B/pi (W sr^-1 m^-2)"
    );
    for c in &opts.comments {
        let _ = writeln!(h, "comment {}", c.replace('\n', " "));
    }
    for (i, s) in opts.surface_names.iter().enumerate() {
        let _ = writeln!(
            h,
            "comment surface {i} {}",
            s.replace(char::is_whitespace, "_")
        );
    }
    if let Some(c) = &opts.camera {
        let _ = writeln!(h, "comment {}", camera_comment(c));
    }
    let _ = writeln!(h, "element vertex {}", mesh.positions.len());
    for p in ["x", "y", "z", "red", "green", "blue"] {
        let _ = writeln!(h, "property float {p}");
    }
    let _ = writeln!(h, "element face {}", mesh.triangles.len());
    let _ = writeln!(h, "property list uchar int vertex_indices");
    let _ = writeln!(h, "property int surface\nproperty int patch\nend_header");
    let mut out = h.into_bytes();
    match opts.format {
        PlyFormat::BinaryLittleEndian => {
            out.reserve(mesh.positions.len() * 24 + mesh.triangles.len() * 21);
            for (p, c) in mesh.positions.iter().zip(&mesh.radiance) {
                for v in [p.x, p.y, p.z, c[0], c[1], c[2]] {
                    out.extend_from_slice(&(v as f32).to_le_bytes());
                }
            }
            for (i, t) in mesh.triangles.iter().enumerate() {
                out.push(3);
                for &v in t {
                    out.extend_from_slice(&(v as i32).to_le_bytes());
                }
                out.extend_from_slice(&(mesh.triangle_surface[i] as i32).to_le_bytes());
                out.extend_from_slice(&(mesh.triangle_patch[i] as i32).to_le_bytes());
            }
        }
        PlyFormat::Ascii => {
            let mut s = String::with_capacity(mesh.positions.len() * 60);
            for (p, c) in mesh.positions.iter().zip(&mesh.radiance) {
                let _ = writeln!(
                    s,
                    "{} {} {} {} {} {}",
                    p.x as f32, p.y as f32, p.z as f32, c[0] as f32, c[1] as f32, c[2] as f32
                );
            }
            for (i, t) in mesh.triangles.iter().enumerate() {
                let _ = writeln!(
                    s,
                    "3 {} {} {} {} {}",
                    t[0], t[1], t[2], mesh.triangle_surface[i], mesh.triangle_patch[i]
                );
            }
            out.extend_from_slice(s.as_bytes());
        }
    }
    out
}

/// Writes `mesh` to `path` atomically.
pub fn write(path: &Path, mesh: &Mesh, opts: &PlyOptions) -> Result<(), PlyError> {
    crate::io::write_atomic(path, &to_bytes(mesh, opts)).map_err(|source| PlyError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads a PLY file.
pub fn read(path: &Path) -> Result<PlyFile, PlyError> {
    let bytes = std::fs::read(path).map_err(|source| PlyError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&bytes, path)
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

#[derive(Clone, Debug)]
struct Property {
    name: String,
    ty: Scalar,
    /// The count type for a list property.
    list: Option<Scalar>,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Property>,
}

#[derive(Clone, Copy, PartialEq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

/// Values of one element instance, each property's values in order (a scalar
/// property holds one value, a list property its items).
struct Row {
    values: Vec<Vec<Real>>,
}

struct Body<'a> {
    bytes: &'a [u8],
    pos: usize,
    enc: Encoding,
    line: usize,
    path: &'a Path,
}

impl Body<'_> {
    fn err(&self, message: String) -> PlyError {
        PlyError::Format {
            path: self.path.to_path_buf(),
            line: if self.enc == Encoding::Ascii {
                self.line
            } else {
                0
            },
            message,
        }
    }

    fn binary(&mut self, ty: Scalar) -> Result<Real, PlyError> {
        let n = ty.size();
        if self.pos + n > self.bytes.len() {
            return Err(self.err(format!(
                "binary body ends early (at byte {} of {}): the file is truncated",
                self.pos,
                self.bytes.len()
            )));
        }
        let mut b = [0u8; 8];
        b[..n].copy_from_slice(&self.bytes[self.pos..self.pos + n]);
        if self.enc == Encoding::Big {
            b[..n].reverse();
        }
        self.pos += n;
        Ok(match ty {
            Scalar::I8 => b[0] as i8 as Real,
            Scalar::U8 => b[0] as Real,
            Scalar::I16 => i16::from_le_bytes([b[0], b[1]]) as Real,
            Scalar::U16 => u16::from_le_bytes([b[0], b[1]]) as Real,
            Scalar::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as Real,
            Scalar::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as Real,
            Scalar::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as Real,
            Scalar::F64 => f64::from_le_bytes(b),
        })
    }

    fn row(&mut self, el: &Element, out: &mut Row) -> Result<(), PlyError> {
        out.values.resize(el.props.len(), Vec::new());
        if self.enc == Encoding::Ascii {
            // One element instance per non-empty line.
            let line = loop {
                if self.pos >= self.bytes.len() {
                    return Err(self.err(format!(
                        "the body ends before all {} `{}` elements",
                        el.count, el.name
                    )));
                }
                let end = self.bytes[self.pos..]
                    .iter()
                    .position(|&c| c == b'\n')
                    .map_or(self.bytes.len(), |k| self.pos + k);
                let text = &self.bytes[self.pos..end];
                self.pos = end + 1;
                self.line += 1;
                let text = std::str::from_utf8(text)
                    .map_err(|_| self.err("ASCII body is not UTF-8 text".to_string()))?;
                if !text.trim().is_empty() {
                    break text;
                }
            };
            let mut tokens = line.split_whitespace();
            let mut next = |what: &str| -> Result<Real, PlyError> {
                let t = tokens.next().ok_or_else(|| {
                    self.err(format!("`{}` element: missing value for {what}", el.name))
                })?;
                t.parse::<Real>()
                    .map_err(|_| self.err(format!("`{t}` is not a number (property {what})")))
            };
            for (k, p) in el.props.iter().enumerate() {
                let v = &mut out.values[k];
                v.clear();
                if p.list.is_some() {
                    let n = next(&p.name)?;
                    for _ in 0..n.max(0.0) as usize {
                        v.push(next(&p.name)?);
                    }
                } else {
                    v.push(next(&p.name)?);
                }
            }
        } else {
            for (k, p) in el.props.iter().enumerate() {
                let mut v = std::mem::take(&mut out.values[k]);
                v.clear();
                if let Some(count_ty) = p.list {
                    let n = self.binary(count_ty)?;
                    for _ in 0..n.max(0.0) as usize {
                        v.push(self.binary(p.ty)?);
                    }
                } else {
                    v.push(self.binary(p.ty)?);
                }
                out.values[k] = v;
            }
        }
        Ok(())
    }
}

/// Parses PLY `bytes`; `path` names the file in errors.
pub fn parse(bytes: &[u8], path: &Path) -> Result<PlyFile, PlyError> {
    let err = |line: usize, message: String| PlyError::Format {
        path: path.to_path_buf(),
        line,
        message,
    };
    if !bytes.starts_with(b"ply") {
        return Err(err(
            1,
            "not a PLY file (it does not start with `ply`)".to_string(),
        ));
    }
    // The header: text lines up to `end_header`.
    let mut pos = 0;
    let mut line_no = 0;
    let mut enc = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut file = PlyFile::default();
    loop {
        let Some(k) = bytes[pos..].iter().position(|&c| c == b'\n') else {
            return Err(err(
                line_no + 1,
                "the header has no `end_header` line".to_string(),
            ));
        };
        let raw = &bytes[pos..pos + k];
        pos += k + 1;
        line_no += 1;
        let line = std::str::from_utf8(raw)
            .map_err(|_| err(line_no, "the header is not text".to_string()))?
            .trim_end_matches('\r');
        let mut t = line.split_whitespace();
        match t.next() {
            Some("ply") | None => {}
            Some("format") => {
                enc = Some(match t.next() {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary_little_endian") => Encoding::Little,
                    Some("binary_big_endian") => Encoding::Big,
                    other => {
                        return Err(err(
                            line_no,
                            format!(
                                "unknown format {other:?}: expected ascii or binary_little_endian"
                            ),
                        ));
                    }
                })
            }
            Some("comment") | Some("obj_info") => {
                let rest = line.split_once(' ').map_or("", |x| x.1).trim();
                if let Some(c) = rest.strip_prefix("camera ") {
                    file.camera = parse_camera(c);
                    if file.camera.is_none() {
                        return Err(err(
                            line_no,
                            "malformed camera comment: expected `camera eye X Y Z look_at X Y Z up X Y Z fov DEG`"
                                .to_string(),
                        ));
                    }
                } else if let Some(s) = rest.strip_prefix("surface ") {
                    let mut parts = s.splitn(2, ' ');
                    match (
                        parts.next().and_then(|k| k.parse::<usize>().ok()),
                        parts.next(),
                    ) {
                        (Some(k), Some(name)) if k < 1 << 20 => {
                            if file.surface_names.len() <= k {
                                file.surface_names.resize(k + 1, String::new());
                            }
                            file.surface_names[k] = name.trim().to_string();
                        }
                        _ => file.comments.push(rest.to_string()),
                    }
                } else {
                    file.comments.push(rest.to_string());
                }
            }
            Some("element") => {
                let (Some(name), Some(count)) = (t.next(), t.next().and_then(|c| c.parse().ok()))
                else {
                    return Err(err(line_no, "expected `element NAME COUNT`".to_string()));
                };
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            Some("property") => {
                let Some(el) = elements.last_mut() else {
                    return Err(err(line_no, "`property` before any `element`".to_string()));
                };
                let words: Vec<&str> = t.collect();
                let prop = match words.as_slice() {
                    ["list", c, i, name] => match (Scalar::parse(c), Scalar::parse(i)) {
                        (Some(c), Some(i)) => Property {
                            name: name.to_string(),
                            ty: i,
                            list: Some(c),
                        },
                        _ => return Err(err(line_no, format!("unknown list types `{c} {i}`"))),
                    },
                    [ty, name] => match Scalar::parse(ty) {
                        Some(ty) => Property {
                            name: name.to_string(),
                            ty,
                            list: None,
                        },
                        None => return Err(err(line_no, format!("unknown property type `{ty}`"))),
                    },
                    _ => return Err(err(line_no, format!("malformed property line `{line}`"))),
                };
                el.props.push(prop);
            }
            Some("end_header") => break,
            Some(other) => return Err(err(line_no, format!("unknown header keyword `{other}`"))),
        }
    }
    let Some(enc) = enc else {
        return Err(err(line_no, "the header has no `format` line".to_string()));
    };
    let mut body = Body {
        bytes,
        pos,
        enc,
        line: line_no,
        path,
    };
    let mut row = Row { values: Vec::new() };
    let mesh = &mut file.mesh;
    let mut have_vertices = false;
    for el in &elements {
        let find = |n: &[&str]| el.props.iter().position(|p| n.contains(&p.name.as_str()));
        match el.name.as_str() {
            "vertex" => {
                have_vertices = true;
                let xyz = [find(&["x"]), find(&["y"]), find(&["z"])];
                let rgb = [
                    find(&["red", "r"]),
                    find(&["green", "g"]),
                    find(&["blue", "b"]),
                ];
                let [Some(x), Some(y), Some(z)] = xyz else {
                    return Err(err(
                        line_no,
                        "the vertex element lacks x, y or z properties".to_string(),
                    ));
                };
                let [Some(r), Some(g), Some(b)] = rgb else {
                    return Err(err(
                        line_no,
                        "the vertices have no colours (properties red, green, blue): this is not a solved radiosity mesh"
                            .to_string(),
                    ));
                };
                // Integer colours are 0–255 display values; floats are radiance.
                let scale = |k: usize| match el.props[k].ty {
                    Scalar::U8 => 1.0 / 255.0,
                    Scalar::U16 => 1.0 / 65535.0,
                    _ => 1.0,
                };
                let sc = [scale(r), scale(g), scale(b)];
                mesh.positions.reserve(el.count);
                mesh.radiance.reserve(el.count);
                for _ in 0..el.count {
                    body.row(el, &mut row)?;
                    let v = |k: usize| row.values[k].first().copied().unwrap_or(0.0);
                    mesh.positions.push(Vec3::new(v(x), v(y), v(z)));
                    mesh.radiance
                        .push(Rgb::new(v(r) * sc[0], v(g) * sc[1], v(b) * sc[2]));
                }
            }
            "face" => {
                let Some(vi) = find(&["vertex_indices", "vertex_index"]) else {
                    return Err(err(
                        line_no,
                        "the face element lacks a vertex_indices list".to_string(),
                    ));
                };
                let surface = find(&["surface"]);
                let patch = find(&["patch"]);
                let nv = mesh.positions.len();
                for f in 0..el.count {
                    body.row(el, &mut row)?;
                    let idx = &row.values[vi];
                    if idx.len() < 3 {
                        return Err(body.err(format!("face {f} has {} vertices", idx.len())));
                    }
                    let mut ids = [0u32; 3];
                    let to_id = |v: Real| -> Result<u32, PlyError> {
                        if v >= 0.0 && (v as usize) < nv && have_vertices {
                            Ok(v as u32)
                        } else {
                            Err(body.err(format!(
                                "face {f} names vertex {v} but there are {nv} vertices"
                            )))
                        }
                    };
                    let s = surface.map_or(0.0, |k| row.values[k][0]).max(0.0) as u32;
                    let p = patch.map_or(0.0, |k| row.values[k][0]).max(0.0) as u32;
                    // Fan-triangulate polygons.
                    ids[0] = to_id(idx[0])?;
                    for k in 1..idx.len() - 1 {
                        ids[1] = to_id(idx[k])?;
                        ids[2] = to_id(idx[k + 1])?;
                        mesh.triangles.push(ids);
                        mesh.triangle_surface.push(s);
                        mesh.triangle_patch.push(p);
                    }
                }
            }
            _ => {
                for _ in 0..el.count {
                    body.row(el, &mut row)?;
                }
            }
        }
    }
    if !have_vertices {
        return Err(err(line_no, "the file has no vertex element".to_string()));
    }
    Ok(file)
}
