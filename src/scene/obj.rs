//! How is an OBJ + MTL file read? With `tobj` (triangulation off, so the
//! file's own polygons arrive), after a light pre-scan of the text that gives
//! every error and warning its file and line: `tobj` reports neither, and it
//! panics on some malformed MTL lines, which the pre-scan refuses first.
//!
//! Mapping: each OBJ object or group (`o`, `g`) is a surface (same name, same
//! surface); MTL `Kd` is the reflectance ρ (absent: 0.5), `Ke` the emitted
//! radiance Le (absent: 0). Faces become patches by [`polygonize`]: planar
//! convex quads stay quads, non-planar quads are split (with a warning), other
//! polygons are triangulated. Faces of zero area are dropped with a warning;
//! faces whose material is missing get [`default_material`] with a warning.
//! The comment `# Camera: eye (x, y, z), look-at (x, y, z), up (x, y, z),
//! vertical fov F deg` (as in `cornell_box.obj`) is read as the scene's camera.

use super::LoadedScene;
use super::error::{SceneError, SceneErrorKind, SceneWarning, SceneWarningKind};
use super::model::{Camera, Material, Patch, Scene, Surface};
use super::polygonize::{Polygonized, polygonize};
use super::validate::{self, DEFAULT_MATERIAL, check_material, default_material};
use crate::math::{Real, Rgb, Vec3};
use std::collections::HashMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

/// The reflectance of a material without `Kd`.
pub const DEFAULT_KD: Real = 0.5;

/// One `f` line as the pre-scan saw it.
#[derive(Debug)]
struct ScanFace {
    /// 1-based line number.
    line: usize,
    /// The 1-based vertex numbers, relative indices resolved.
    verts: Vec<usize>,
    /// The material named by the last `usemtl`, if any.
    material: Option<String>,
}

/// What the pre-scan of the OBJ text found.
#[derive(Debug, Default)]
struct ObjScan {
    /// Line of each `v`, in order.
    vertex_lines: Vec<usize>,
    faces: Vec<ScanFace>,
    /// (line, file name) of each `mtllib`.
    mtllibs: Vec<(usize, String)>,
    camera: Option<Camera>,
}

/// Where each MTL material's lines are, for messages.
#[derive(Debug, Default, Clone)]
struct MtlLines {
    newmtl: usize,
    kd: Option<usize>,
    ke: Option<usize>,
}

fn parse_error(path: &Path, line: usize, text: &str, reason: impl Into<String>) -> SceneError {
    SceneError::at(
        path,
        Some(line),
        SceneErrorKind::Parse {
            text: text.trim().to_string(),
            reason: reason.into(),
        },
    )
}

/// The rest of a line after its keyword, as tobj reads names (`o`, `usemtl` …).
fn rest_of(line: &str, keyword: &str) -> String {
    line.trim_start()[keyword.len()..].trim().to_string()
}

/// Pre-scans the OBJ text: numbers, indices and face sizes, with lines.
fn scan_obj(path: &Path, text: &str) -> Result<ObjScan, SceneError> {
    let mut scan = ObjScan::default();
    let (mut n_vt, mut n_vn) = (0usize, 0usize);
    let mut material: Option<String> = None;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let mut words = raw.split_whitespace();
        let Some(key) = words.next() else { continue };
        let words: Vec<&str> = words.collect();
        let numbers = |what: &str| -> Result<Vec<f64>, SceneError> {
            words
                .iter()
                .map(|w| {
                    w.parse::<f64>().map_err(|_| {
                        parse_error(path, line, raw, format!("`{w}` is not a number ({what})"))
                    })
                })
                .collect()
        };
        match key {
            k if k.starts_with('#') && scan.camera.is_none() => {
                scan.camera = parse_camera_hint(raw);
            }
            "v" => {
                let x = numbers("vertex coordinates")?;
                let w = match x.len() {
                    3 | 6 => 1.0,
                    4 => x[3],
                    _ => {
                        return Err(parse_error(
                            path,
                            line,
                            raw,
                            "a vertex needs x y z (optionally w, or r g b)",
                        ));
                    }
                };
                if w == 0.0 {
                    return Err(parse_error(path, line, raw, "the weight w is 0"));
                }
                let p = Vec3::new(x[0] / w, x[1] / w, x[2] / w);
                scan.vertex_lines.push(line);
                if !p.is_finite() {
                    return Err(SceneError::at(
                        path,
                        Some(line),
                        SceneErrorKind::NonFinite {
                            what: format!("vertex {}", scan.vertex_lines.len()),
                            x: p.x,
                            y: p.y,
                            z: p.z,
                        },
                    ));
                }
            }
            "vt" | "vn" => {
                let x = numbers(if key == "vt" {
                    "texture coordinates"
                } else {
                    "normal"
                })?;
                let need = if key == "vt" { 2 } else { 3 };
                if x.len() < need {
                    return Err(parse_error(
                        path,
                        line,
                        raw,
                        format!("`{key}` needs {need} numbers"),
                    ));
                }
                if key == "vt" { n_vt += 1 } else { n_vn += 1 }
            }
            "f" | "l" | "p" => {
                let mut verts = Vec::with_capacity(words.len());
                for w in &words {
                    let parts: Vec<&str> = w.split('/').collect();
                    if parts.len() > 3 {
                        return Err(parse_error(
                            path,
                            line,
                            raw,
                            format!("`{w}` has more than v/vt/vn"),
                        ));
                    }
                    let counts = [scan.vertex_lines.len(), n_vt, n_vn];
                    let names = ["vertex", "texture coordinate", "normal"];
                    for (k, part) in parts.iter().enumerate() {
                        if part.is_empty() && k > 0 {
                            continue;
                        }
                        let index: i64 = part.parse().map_err(|_| {
                            parse_error(path, line, raw, format!("`{w}` is not a vertex index"))
                        })?;
                        let count = counts[k];
                        let resolved = if index < 0 {
                            count as i64 + index + 1
                        } else {
                            index
                        };
                        if index == 0 || resolved < 1 || resolved > count as i64 {
                            if k == 0 && key == "f" {
                                return Err(SceneError::at(
                                    path,
                                    Some(line),
                                    SceneErrorKind::BadIndex {
                                        face: scan.faces.len() + 1,
                                        index,
                                        count,
                                    },
                                ));
                            }
                            return Err(parse_error(
                                path,
                                line,
                                raw,
                                format!(
                                    "{} index {index} is out of range (1 to {count} are defined; indices start at 1)",
                                    names[k]
                                ),
                            ));
                        }
                        if k == 0 {
                            verts.push(resolved as usize);
                        }
                    }
                }
                if key == "f" {
                    if verts.len() < 3 {
                        return Err(parse_error(
                            path,
                            line,
                            raw,
                            format!(
                                "face {} has {} vertices; a face needs at least 3",
                                scan.faces.len() + 1,
                                verts.len()
                            ),
                        ));
                    }
                    scan.faces.push(ScanFace {
                        line,
                        verts,
                        material: material.clone(),
                    });
                }
            }
            "usemtl" => {
                let name = rest_of(raw, "usemtl");
                if name.is_empty() {
                    return Err(parse_error(
                        path,
                        line,
                        raw,
                        "`usemtl` needs a material name",
                    ));
                }
                if !raw.trim_start()["usemtl".len()..].starts_with(' ') {
                    // tobj splits at the first space only.
                    return Err(parse_error(
                        path,
                        line,
                        raw,
                        "separate `usemtl` from the name with a space",
                    ));
                }
                material = Some(name);
            }
            "mtllib" => {
                // tobj takes the rest after the first space as one file name.
                let name = raw
                    .trim_start()
                    .split_once(' ')
                    .map(|(_, r)| r.trim())
                    .unwrap_or("");
                if name.is_empty() {
                    return Err(parse_error(
                        path,
                        line,
                        raw,
                        "`mtllib` needs a file name after a space",
                    ));
                }
                scan.mtllibs.push((line, name.to_string()));
            }
            _ => {}
        }
    }
    Ok(scan)
}

/// Pre-scans an MTL text: the lines tobj would fail (or panic) on, and where
/// each material's `newmtl`, `Kd` and `Ke` are.
fn scan_mtl(path: &Path, text: &str) -> Result<HashMap<String, MtlLines>, SceneError> {
    let mut out: HashMap<String, MtlLines> = HashMap::new();
    let mut current: Option<String> = None;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let mut words = raw.split_whitespace();
        let Some(key) = words.next() else { continue };
        let words: Vec<&str> = words.collect();
        let number = |w: &str| {
            w.parse::<f64>()
                .map_err(|_| parse_error(path, line, raw, format!("`{w}` is not a number")))
        };
        match key {
            "newmtl" => {
                let name = raw.trim()[6..].trim().to_string();
                if name.is_empty() {
                    return Err(parse_error(
                        path,
                        line,
                        raw,
                        "`newmtl` needs a material name",
                    ));
                }
                out.insert(
                    name.clone(),
                    MtlLines {
                        newmtl: line,
                        ..Default::default()
                    },
                );
                current = Some(name);
            }
            "Ka" | "Kd" | "Ks" | "Ke" => {
                if words.len() < 3 {
                    return Err(parse_error(
                        path,
                        line,
                        raw,
                        format!("`{key}` needs three numbers r g b"),
                    ));
                }
                for w in &words[..3] {
                    number(w)?;
                }
                if let Some(m) = current.as_ref().and_then(|c| out.get_mut(c)) {
                    match key {
                        "Kd" => m.kd = Some(line),
                        "Ke" => m.ke = Some(line),
                        _ => {}
                    }
                }
            }
            "Ns" | "Ni" | "d" => match words.first() {
                Some(w) => {
                    number(w)?;
                }
                None => {
                    return Err(parse_error(
                        path,
                        line,
                        raw,
                        format!("`{key}` needs a number"),
                    ));
                }
            },
            "illum" if words.first().and_then(|w| w.parse::<u8>().ok()).is_none() => {
                return Err(parse_error(
                    path,
                    line,
                    raw,
                    "`illum` needs an integer from 0 to 255",
                ));
            }
            k if (k.starts_with("map_") || k == "bump") && words.is_empty() => {
                return Err(parse_error(
                    path,
                    line,
                    raw,
                    format!("`{key}` needs a file name"),
                ));
            }
            _ => {}
        }
    }
    Ok(out)
}

/// Reads `# Camera: eye (x, y, z), look-at (x, y, z), up (x, y, z), vertical fov F deg`.
/// `up` defaults to +y and the field of view to 45°; `None` unless eye and look-at parse.
fn parse_camera_hint(comment: &str) -> Option<Camera> {
    let body = comment.trim_start_matches('#').trim();
    let rest = body.strip_prefix("Camera:")?;
    let triple = |key: &str| -> Option<Vec3> {
        let start = rest.find(key)? + key.len();
        let after = rest[start..].trim_start().strip_prefix('(')?;
        let inner = &after[..after.find(')')?];
        let v: Vec<f64> = inner
            .split(',')
            .map(|s| s.trim().parse().ok())
            .collect::<Option<_>>()?;
        (v.len() == 3).then(|| Vec3::new(v[0], v[1], v[2]))
    };
    let eye = triple("eye")?;
    let look_at = triple("look-at").or_else(|| triple("look_at"))?;
    let up = triple("up").unwrap_or(Vec3::Y);
    let fov = rest
        .find("fov")
        .and_then(|i| {
            rest[i + 3..]
                .split_whitespace()
                .next()
                .and_then(|w| w.trim_end_matches(['°', ',']).parse().ok())
        })
        .unwrap_or(45.0);
    let camera = Camera {
        eye,
        look_at,
        up,
        fov_y_degrees: fov,
    };
    (eye.is_finite() && look_at.is_finite() && up.is_finite() && eye != look_at && fov > 0.0)
        .then_some(camera)
}

fn rgb(c: Option<[f64; 3]>, default: f64) -> Rgb {
    c.map(|c| Rgb::new(c[0], c[1], c[2]))
        .unwrap_or(Rgb::splat(default))
}

/// Loads the OBJ file at `path` and its `mtllib` libraries (paths relative to
/// the OBJ's folder), turns its faces into patches and validates the result.
/// The scene's name is the file's stem.
///
/// Errors name the file and line: a missing or unreadable OBJ or MTL file, a
/// parse error, a vertex index out of range, a non-finite coordinate, no faces,
/// only zero-area faces, a self-intersecting face, ρ outside [0, 1) or Le < 0.
pub fn load(path: &Path) -> Result<LoadedScene, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        SceneError::at(
            path,
            None,
            SceneErrorKind::MissingObj {
                reason: e.to_string(),
            },
        )
    })?;
    let scan = scan_obj(path, &text)?;
    let dir = path.parent().unwrap_or(Path::new(""));

    // Read and pre-scan every MTL library before tobj sees it.
    let mut mtl_texts: HashMap<PathBuf, String> = HashMap::new();
    let mut mtl_lines: HashMap<String, (PathBuf, MtlLines)> = HashMap::new();
    for (line, name) in &scan.mtllibs {
        let mtl = dir.join(name);
        let body = std::fs::read_to_string(&mtl).map_err(|e| {
            SceneError::at(
                path,
                Some(*line),
                SceneErrorKind::MissingMtl {
                    mtl: mtl.clone(),
                    reason: e.to_string(),
                },
            )
        })?;
        for (k, v) in scan_mtl(&mtl, &body)? {
            mtl_lines.entry(k).or_insert((mtl.clone(), v));
        }
        mtl_texts.insert(PathBuf::from(name), body);
    }

    // The struct update keeps this compiling when another crate turns on
    // tobj's `merging` or `reordering` features (both default to off).
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        triangulate: false,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let tobj_error = |e: tobj::LoadError| {
        SceneError::at(
            path,
            None,
            SceneErrorKind::Load {
                reason: e.to_string(),
            },
        )
    };
    // tobj takes names from fixed offsets of the raw line, so leading blanks
    // would end up in them: hand it the lines left-trimmed (same line count).
    let clean: String = text.lines().flat_map(|l| [l.trim_start(), "\n"]).collect();
    let (models, materials) = tobj::load_obj_buf(
        &mut Cursor::new(clean.as_bytes()),
        &options,
        |p| match mtl_texts.get(p) {
            Some(body) => tobj::load_mtl_buf(&mut Cursor::new(body.as_bytes())),
            None => Err(tobj::LoadError::OpenFileFailed),
        },
    )
    .map_err(tobj_error)?;
    let tobj_materials = if scan.mtllibs.is_empty() {
        Vec::new()
    } else {
        materials.map_err(tobj_error)?
    };

    // Materials, in MTL order; checked here so errors name the MTL line.
    let mut scene_materials: Vec<Material> = Vec::with_capacity(tobj_materials.len() + 1);
    for m in &tobj_materials {
        let material = Material::emitter(&m.name, rgb(m.diffuse, DEFAULT_KD), rgb(m.emissive, 0.0));
        if let Err(kind) = check_material(&material) {
            let (file, lines) = mtl_lines
                .get(&m.name)
                .cloned()
                .unwrap_or_else(|| (path.to_path_buf(), MtlLines::default()));
            let line = match kind {
                SceneErrorKind::Reflectance { .. } => lines.kd.or(Some(lines.newmtl)),
                _ => lines.ke.or(Some(lines.newmtl)),
            };
            return Err(SceneError::at(file, line.filter(|l| *l > 0), kind));
        }
        scene_materials.push(material);
    }
    let by_name: HashMap<&str, u32> = tobj_materials
        .iter()
        .enumerate()
        .map(|(i, m)| (m.name.as_str(), i as u32))
        .collect();

    // The pre-scan and tobj see the same faces in the same order; if they
    // ever disagree, messages go without lines rather than with wrong ones.
    let tobj_faces: usize = models.iter().map(|m| face_count(&m.mesh)).sum();
    let lines_known = tobj_faces == scan.faces.len();

    let mut warnings = Vec::new();
    let mut surfaces: Vec<Surface> = Vec::new();
    let mut patches: Vec<Patch> = Vec::with_capacity(tobj_faces);
    let mut default_index: Option<u32> = None;
    let mut warned_missing: Vec<String> = Vec::new();
    let mut dropped = 0usize;
    let mut face_no = 0usize;
    for model in &models {
        let mesh = &model.mesh;
        let surface = match surfaces.iter().position(|s| s.name == model.name) {
            Some(i) => i as u32,
            None => {
                surfaces.push(Surface {
                    name: model.name.clone(),
                });
                (surfaces.len() - 1) as u32
            }
        };
        let name = &model.name;
        let mut start = 0usize;
        for arity in arities(mesh) {
            let scan_face = if lines_known {
                scan.faces.get(face_no)
            } else {
                None
            };
            face_no += 1;
            let face = face_no;
            let line = scan_face.map(|f| f.line);
            let verts: Vec<Vec3> = mesh.indices[start..start + arity]
                .iter()
                .map(|&k| {
                    let k = k as usize * 3;
                    Vec3::new(
                        mesh.positions[k],
                        mesh.positions[k + 1],
                        mesh.positions[k + 2],
                    )
                })
                .collect();
            start += arity;
            let warn = |kind| SceneWarning {
                path: Some(path.to_path_buf()),
                line,
                kind,
            };

            // Material: tobj's id, or the name the face asked for, or the default.
            let asked = scan_face.and_then(|f| f.material.clone());
            let material = match mesh
                .material_id
                .map(|m| m as u32)
                .or_else(|| asked.as_deref().and_then(|a| by_name.get(a).copied()))
            {
                Some(m) => m,
                None => {
                    let asked = asked.unwrap_or_default();
                    if !warned_missing.contains(&asked) {
                        warnings.push(warn(SceneWarningKind::MissingMaterial {
                            face,
                            surface: name.clone(),
                            material: asked.clone(),
                        }));
                        warned_missing.push(asked);
                    }
                    *default_index.get_or_insert_with(|| {
                        scene_materials.push(default_material());
                        (scene_materials.len() - 1) as u32
                    })
                }
            };

            match polygonize(&verts) {
                Polygonized::ZeroArea => {
                    dropped += 1;
                    warnings.push(warn(SceneWarningKind::ZeroArea {
                        face,
                        surface: name.clone(),
                        vertices: scan_face.map(|f| f.verts.clone()).unwrap_or_default(),
                    }));
                }
                Polygonized::SelfIntersecting => {
                    return Err(SceneError::at(
                        path,
                        line,
                        SceneErrorKind::SelfIntersecting {
                            face,
                            surface: name.clone(),
                        },
                    ));
                }
                Polygonized::Patches {
                    polygons,
                    nonplanar,
                } => {
                    if let Some((deviation, tolerance)) = nonplanar {
                        warnings.push(warn(if arity == 4 {
                            SceneWarningKind::NonPlanarQuad {
                                face,
                                surface: name.clone(),
                                deviation,
                                tolerance,
                            }
                        } else {
                            SceneWarningKind::NonPlanarPolygon {
                                face,
                                surface: name.clone(),
                                vertices: arity,
                                deviation,
                                tolerance,
                            }
                        }));
                    }
                    patches.extend(polygons.into_iter().map(|polygon| Patch {
                        polygon,
                        material,
                        surface,
                    }));
                }
            }
        }
    }
    if face_no == 0 {
        return Err(SceneError::at(path, None, SceneErrorKind::NoFaces));
    }
    if patches.is_empty() {
        return Err(SceneError::at(
            path,
            None,
            SceneErrorKind::NothingLeft { dropped },
        ));
    }
    debug_assert!(
        default_index.is_none() || scene_materials.iter().any(|m| m.name == DEFAULT_MATERIAL)
    );

    let mut scene = Scene {
        name: path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scene".into()),
        patches,
        materials: scene_materials,
        surfaces,
        camera: scan.camera,
    };
    let more = validate::validate(&mut scene).map_err(|mut e| {
        e.path.get_or_insert_with(|| path.to_path_buf());
        e
    })?;
    warnings.extend(more.into_iter().map(|mut w| {
        w.path.get_or_insert_with(|| path.to_path_buf());
        w
    }));
    Ok(LoadedScene { scene, warnings })
}

/// The vertex count of each face of a tobj mesh (all triangles when
/// `face_arities` is empty).
fn arities(mesh: &tobj::Mesh) -> Vec<usize> {
    if mesh.face_arities.is_empty() {
        vec![3; mesh.indices.len() / 3]
    } else {
        mesh.face_arities.iter().map(|&a| a as usize).collect()
    }
}

fn face_count(mesh: &tobj::Mesh) -> usize {
    if mesh.face_arities.is_empty() {
        mesh.indices.len() / 3
    } else {
        mesh.face_arities.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_hint_of_the_cornell_file() {
        let c = parse_camera_hint(
            "# Camera: eye (278, 273, -800), look-at (278, 273, 0), up (0, 1, 0), vertical fov 39.3 deg.",
        )
        .unwrap();
        assert_eq!(c.eye, Vec3::new(278.0, 273.0, -800.0));
        assert_eq!(c.look_at, Vec3::new(278.0, 273.0, 0.0));
        assert_eq!(c.up, Vec3::Y);
        assert_eq!(c.fov_y_degrees, 39.3);
        assert_eq!(parse_camera_hint("# Camera: somewhere"), None);
        assert_eq!(parse_camera_hint("# a comment"), None);
    }
}
