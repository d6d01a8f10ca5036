//! Point location on a mesh: which of a patch's triangles holds a point of
//! that patch, and the mesh's radiance there. The final gather casts its
//! indirect rays through the scene's few polygons and reads the radiance of
//! the hit here, instead of casting them through the mesh's many triangles.
//!
//! Each patch's triangles are projected into the patch's plane and binned
//! in a uniform grid of about two triangles per cell.

use crate::math::{Real, Rgb, Vec3};
use crate::mesh::Mesh;

/// One patch's triangles in its plane, binned.
#[derive(Clone, Debug, Default)]
struct PatchGrid {
    origin: Vec3,
    axes: [Vec3; 2],
    /// The grid's lower corner and cell size in plane coordinates.
    lo: [Real; 2],
    cell: [Real; 2],
    cells: [usize; 2],
    /// The patch's triangles in plane coordinates.
    flat: Vec<Flat>,
    /// Triangles of cell c: `tris[start[c]..start[c + 1]]`, indices into `flat`.
    start: Vec<u32>,
    tris: Vec<u32>,
}

/// A triangle in its patch's plane: its first vertex, and the inverse of
/// the matrix of its edges, so that (u, v) = M⁻¹ (q − p0).
#[derive(Clone, Copy, Debug, Default)]
struct Flat {
    p0: [Real; 2],
    inv: [[Real; 2]; 2],
    triangle: u32,
}

/// Every patch's grid over a mesh.
#[derive(Clone, Debug)]
pub struct MeshLocator<'a> {
    mesh: &'a Mesh,
    patches: Vec<PatchGrid>,
}

impl<'a> MeshLocator<'a> {
    /// Bins `mesh`'s triangles by patch (`patches` patches, with unit normals
    /// `normals`).
    pub fn new(mesh: &'a Mesh, normals: &[Vec3]) -> MeshLocator<'a> {
        let mut per_patch: Vec<Vec<u32>> = vec![Vec::new(); normals.len()];
        for (t, &p) in mesh.triangle_patch.iter().enumerate() {
            if let Some(list) = per_patch.get_mut(p as usize) {
                list.push(t as u32);
            }
        }
        let patches = per_patch
            .iter()
            .zip(normals)
            .map(|(tris, &n)| PatchGrid::new(mesh, tris, n))
            .collect();
        MeshLocator { mesh, patches }
    }

    /// The mesh's radiance at point `y` of patch `patch` (interpolated in the
    /// triangle that holds it, or the nearest of the candidates when
    /// rounding puts it just outside all), or None when the patch has no
    /// triangles.
    pub fn radiance(&self, patch: u32, y: Vec3) -> Option<Rgb> {
        let g = self.patches.get(patch as usize)?;
        if g.tris.is_empty() {
            return None;
        }
        let d = y - g.origin;
        let q = [d.dot(g.axes[0]), d.dot(g.axes[1])];
        let cell = |k: usize| {
            let c = ((q[k] - g.lo[k]) / g.cell[k]).floor();
            (c.max(0.0) as usize).min(g.cells[k] - 1)
        };
        let c = cell(1) * g.cells[0] + cell(0);
        let candidates = g.tris.get(g.start[c] as usize..g.start[c + 1] as usize)?;
        let mut best: Option<(Real, u32, Real, Real)> = None;
        for &k in candidates {
            let f = &g.flat[k as usize];
            let w = [q[0] - f.p0[0], q[1] - f.p0[1]];
            let u = f.inv[0][0] * w[0] + f.inv[0][1] * w[1];
            let v = f.inv[1][0] * w[0] + f.inv[1][1] * w[1];
            let t = f.triangle;
            // How far outside the triangle (0 inside).
            let outside = (-u).max(-v).max(u + v - 1.0).max(0.0);
            if best.is_none_or(|b| outside < b.0) {
                best = Some((outside, t, u, v));
                if outside == 0.0 {
                    break;
                }
            }
        }
        let (_, t, u, v) = best?;
        let [a, b, c] = self.mesh.triangles[t as usize];
        let r = &self.mesh.radiance;
        Some(r[a as usize] * (1.0 - u - v) + r[b as usize] * u + r[c as usize] * v)
    }
}

impl PatchGrid {
    fn new(mesh: &Mesh, tris: &[u32], n: Vec3) -> PatchGrid {
        let Some(&first) = tris.first() else {
            return PatchGrid::default();
        };
        let origin = mesh.positions[mesh.triangles[first as usize][0] as usize];
        let (a0, a1) = n.normalize_or_zero().any_orthonormal_pair();
        let mut g = PatchGrid {
            origin,
            axes: [a0, a1],
            ..PatchGrid::default()
        };
        let boxes: Vec<[[Real; 2]; 2]> = tris
            .iter()
            .map(|&t| {
                let pts = mesh.triangles[t as usize].map(|i| g.project(mesh.positions[i as usize]));
                let lo = [0, 1].map(|k| pts.iter().map(|p| p[k]).fold(Real::INFINITY, Real::min));
                let hi =
                    [0, 1].map(|k| pts.iter().map(|p| p[k]).fold(Real::NEG_INFINITY, Real::max));
                [lo, hi]
            })
            .collect();
        let lo = [0, 1].map(|k| {
            boxes
                .iter()
                .map(|b| b[0][k])
                .fold(Real::INFINITY, Real::min)
        });
        let hi = [0, 1].map(|k| {
            boxes
                .iter()
                .map(|b| b[1][k])
                .fold(Real::NEG_INFINITY, Real::max)
        });
        // About two triangles per cell, cells as square as the patch allows.
        let extent = [0, 1].map(|k| (hi[k] - lo[k]).max(Real::MIN_POSITIVE));
        let target = (tris.len() as Real / 2.0).max(1.0);
        let aspect = extent[0] / extent[1];
        let nx = (target * aspect).sqrt().ceil().clamp(1.0, 4096.0) as usize;
        let ny = (target / aspect).sqrt().ceil().clamp(1.0, 4096.0) as usize;
        g.lo = lo;
        g.cells = [nx, ny];
        g.cell = [extent[0] / nx as Real, extent[1] / ny as Real];
        // Counting sort of (cell, triangle) pairs: every cell a triangle's box overlaps.
        let range = |b: &[[Real; 2]; 2], k: usize| {
            let c0 =
                (((b[0][k] - lo[k]) / g.cell[k]).floor().max(0.0) as usize).min(g.cells[k] - 1);
            let c1 =
                (((b[1][k] - lo[k]) / g.cell[k]).floor().max(0.0) as usize).min(g.cells[k] - 1);
            c0..=c1
        };
        let mut count = vec![0u32; nx * ny + 1];
        for b in &boxes {
            for y in range(b, 1) {
                for x in range(b, 0) {
                    count[y * nx + x + 1] += 1;
                }
            }
        }
        for c in 0..nx * ny {
            count[c + 1] += count[c];
        }
        let mut next = count.clone();
        let mut list = vec![0u32; count[nx * ny] as usize];
        for (k, b) in boxes.iter().enumerate() {
            for y in range(b, 1) {
                for x in range(b, 0) {
                    let c = y * nx + x;
                    list[next[c] as usize] = k as u32;
                    next[c] += 1;
                }
            }
        }
        g.flat = tris
            .iter()
            .map(|&t| {
                let [p0, p1, p2] =
                    mesh.triangles[t as usize].map(|i| g.project(mesh.positions[i as usize]));
                let (e1, e2) = (
                    [p1[0] - p0[0], p1[1] - p0[1]],
                    [p2[0] - p0[0], p2[1] - p0[1]],
                );
                let det = e1[0] * e2[1] - e1[1] * e2[0];
                // A degenerate triangle holds nothing: its (u, v) are infinite.
                let r = if det != 0.0 {
                    1.0 / det
                } else {
                    Real::INFINITY
                };
                Flat {
                    p0,
                    inv: [[e2[1] * r, -e2[0] * r], [-e1[1] * r, e1[0] * r]],
                    triangle: t,
                }
            })
            .collect();
        g.start = count;
        g.tris = list;
        g
    }

    #[inline]
    fn project(&self, p: Vec3) -> [Real; 2] {
        let d = p - self.origin;
        [d.dot(self.axes[0]), d.dot(self.axes[1])]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit square in the plane z = 1 as two triangles, radiance x + 2y + 3.
    fn square() -> Mesh {
        let positions = vec![
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
        ];
        let radiance = positions
            .iter()
            .map(|p| Rgb::splat(p.x + 2.0 * p.y + 3.0))
            .collect();
        Mesh {
            positions,
            radiance,
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            triangle_patch: vec![0, 0],
            triangle_surface: vec![0, 0],
        }
    }

    #[test]
    fn located_radiance_is_the_linear_interpolation_everywhere_on_the_patch() {
        let mesh = square();
        let locator = MeshLocator::new(&mesh, &[Vec3::Z]);
        for (x, y) in [
            (0.25, 0.1),
            (0.1, 0.9),
            (0.5, 0.5),
            (0.999, 0.001),
            (0.0, 0.0),
        ] {
            let l = locator.radiance(0, Vec3::new(x, y, 1.0)).unwrap();
            // Linear radiance is reproduced exactly by either triangle.
            assert!(
                (l.r() - (x + 2.0 * y + 3.0)).abs() < 1e-12,
                "{x} {y}: {l:?}"
            );
        }
        // A point a rounding error outside still reads the nearest triangle.
        let l = locator
            .radiance(0, Vec3::new(1.0 + 1e-12, 0.5, 1.0))
            .unwrap();
        assert!((l.r() - 5.0).abs() < 1e-9);
        // A patch without triangles has no radiance.
        let none = MeshLocator::new(&mesh, &[Vec3::Z, Vec3::X]);
        assert_eq!(none.radiance(1, Vec3::ZERO), None);
    }
}
