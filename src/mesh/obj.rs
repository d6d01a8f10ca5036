//! The mesh as a Wavefront OBJ file with vertex colours (`v x y z r g b`, the
//! extension MeshLab, Blender and `tobj` read), faces grouped by surface (`g NAME`).
//! Colours are linear radiance L = B/π, as in [`super::ply`].

use super::Mesh;
use std::fmt::Write as _;
use std::path::Path;

/// The OBJ text of `mesh`; `surface_names` names the groups (`surface_K` where missing).
pub fn to_string(mesh: &Mesh, surface_names: &[String]) -> String {
    let mut s = String::with_capacity(mesh.positions.len() * 64 + mesh.triangles.len() * 24);
    let _ = writeln!(
        s,
        "# radiosity mesh: vertex colours are linear radiance L = B/pi (W sr^-1 m^-2)"
    );
    for (p, c) in mesh.positions.iter().zip(&mesh.radiance) {
        let _ = writeln!(s, "v {} {} {} {} {} {}", p.x, p.y, p.z, c[0], c[1], c[2]);
    }
    let mut current = None;
    for (i, t) in mesh.triangles.iter().enumerate() {
        let surface = mesh.triangle_surface[i];
        if current != Some(surface) {
            current = Some(surface);
            match surface_names.get(surface as usize) {
                Some(n) if !n.is_empty() => {
                    let _ = writeln!(s, "g {}", n.replace(char::is_whitespace, "_"));
                }
                _ => {
                    let _ = writeln!(s, "g surface_{surface}");
                }
            }
        }
        let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

/// Writes `mesh` as OBJ to `path` atomically.
pub fn write(path: &Path, mesh: &Mesh, surface_names: &[String]) -> std::io::Result<()> {
    crate::io::write_atomic(path, to_string(mesh, surface_names).as_bytes())
}
