//! The dense form-factor matrix of the classical method (Goral, Torrance,
//! Greenberg & Battaile 1984; Cohen & Greenberg 1985): F_ij between every pair
//! of uniform elements with a chosen kernel, assembled in parallel rows, and the
//! same kernel as an on-the-fly column for progressive refinement.

use super::elements::Elements;
use super::{ClassicError, ClassicKernel};
use crate::form_factor::{Cost, analytic};
use crate::geometry::{Bvh, Rng, stratified_points};
use crate::math::{Real, Rgb};
use crate::scene::Scene;
use crate::solve::{ColumnSource, DenseSystem};
use rayon::prelude::*;

/// Bytes per matrix entry (F is stored as `f64`).
pub const ENTRY_BYTES: usize = std::mem::size_of::<Real>();

/// The megabytes (2²⁰ bytes) of an n × n matrix of `f64`.
pub fn matrix_megabytes(n: usize) -> Real {
    (n as Real) * (n as Real) * ENTRY_BYTES as Real / (1024.0 * 1024.0)
}

/// The form factors between the elements of one scene with one kernel: what
/// a matrix row, a matrix column or a single entry is computed from.
#[derive(Debug)]
pub struct FormFactors<'a> {
    /// The elements.
    pub elements: &'a Elements,
    /// The BVH over the scene's input patches (primitive ids = patch indices).
    pub bvh: &'a Bvh,
    /// The kernel.
    pub kernel: ClassicKernel,
    /// Visibility: k × k jittered segment pairs per element pair (0: no occlusion test).
    pub visibility_samples: usize,
    /// Seed of the visibility samples.
    pub seed: u64,
}

impl FormFactors<'_> {
    /// F_ij from element `i` to element `j` with visibility, and its cost.
    /// Zero for i = j (planar elements do not see themselves) and for two
    /// elements of the same patch.
    pub fn entry(&self, i: usize, j: usize) -> (Real, Cost) {
        let el = &self.elements.elements;
        let (ei, ej) = (&el[i], &el[j]);
        if i == j || ei.patch == ej.patch {
            return (0.0, Cost::default());
        }
        let mut cost = Cost {
            form_factor_evals: 1,
            rays: 0,
        };
        // The unoccluded kernel first; visibility only where light can pass.
        let f = match self.kernel {
            ClassicKernel::Exact => analytic::point_to_polygon(ei.centroid, ei.normal, &ej.polygon),
        };
        if f <= 0.0 {
            return (0.0, cost);
        }
        let v = if self.visibility_samples == 0 {
            1.0
        } else {
            let (v, rays) = self.visibility(i, j);
            cost.rays += rays;
            v
        };
        (f * v, cost)
    }

    /// Visibility V_ij ∈ [0, 1]: the fraction of k × k segment pairs (jittered,
    /// stratified on both elements; the centres for k = 1) that the BVH finds
    /// unoccluded, ignoring the two elements' own patches. Symmetric: the pair
    /// (i, j) and (j, i) cast the same segments.
    fn visibility(&self, i: usize, j: usize) -> (Real, u64) {
        let el = &self.elements.elements;
        let (lo, hi) = if i < j { (i, j) } else { (j, i) };
        let (a, b) = (&el[lo], &el[hi]);
        let k = self.visibility_samples;
        let n = el.len() as u64;
        let jitter = k > 1;
        // One stream per end of each unordered pair.
        let stream = 2 * (lo as u64 * n + hi as u64);
        let mut rng_a = Rng::with_stream(self.seed, stream);
        let mut rng_b = Rng::with_stream(self.seed, stream + 1);
        let ignore = [a.patch, b.patch];
        let pa = stratified_points(&a.polygon, k, jitter, &mut rng_a);
        let pb = stratified_points(&b.polygon, k, jitter, &mut rng_b);
        let mut visible = 0u64;
        let mut rays = 0u64;
        for (p, q) in pa.zip(pb) {
            rays += 1;
            if !self.bvh.occluded(p.point, q.point, ignore) {
                visible += 1;
            }
        }
        (visible as Real / rays.max(1) as Real, rays)
    }

    /// Row i: `out[j] = F_ij` for every element j.
    pub fn row(&self, i: usize, out: &mut [Real]) -> Cost {
        let mut cost = Cost::default();
        for (j, o) in out.iter_mut().enumerate() {
            let (f, c) = self.entry(i, j);
            *o = f;
            cost += c;
        }
        cost
    }
}

/// The ray-cast column for progressive refinement: for each receiver j, F_ji
/// from j's centre to the shooter's polygon, times visibility, receivers in
/// parallel (each entry computed alone: the same bits on any thread count).
impl ColumnSource for FormFactors<'_> {
    fn column(&self, shooter: usize, out: &mut [Real]) -> Cost {
        // Costs are integer counts: their sum is exact in any order.
        out.par_iter_mut()
            .enumerate()
            .map(|(j, o)| {
                let (f, c) = self.entry(j, shooter);
                *o = f;
                c
            })
            .reduce(Cost::default, |a, c| a + c)
    }
}

/// Per-element reflectance and emitted radiosity E = π·Le from the scene.
pub fn element_materials(scene: &Scene, elements: &Elements) -> (Vec<Rgb>, Vec<Rgb>) {
    elements
        .elements
        .iter()
        .map(|e| {
            let p = e.patch as usize;
            (scene.reflectance(p), scene.emitted_radiosity(p))
        })
        .unzip()
}

/// Assembles the dense system over `elements`: F row by row in parallel
/// (rayon; each row computed alone, costs reduced in row order, so the bits do
/// not depend on the thread count), ρ and E from the patches' materials.
///
/// The matrix size 8n² bytes is computed before allocating; above
/// `max_matrix_mb` the assembly is refused with [`ClassicError::MatrixTooLarge`].
pub fn assemble(
    scene: &Scene,
    form_factors: &FormFactors,
    max_matrix_mb: Real,
) -> Result<(DenseSystem, Cost), ClassicError> {
    let elements = form_factors.elements;
    let n = elements.len();
    let mb = matrix_megabytes(n);
    if mb > max_matrix_mb {
        return Err(ClassicError::MatrixTooLarge {
            elements: n,
            at_least: false,
            megabytes: mb,
            limit_mb: max_matrix_mb,
            suggestion: None,
        });
    }
    let mut f = vec![0.0; n * n];
    // Costs are integer counts: their sum is exact in any order.
    let cost = f
        .par_chunks_mut(n.max(1))
        .enumerate()
        .map(|(i, row)| form_factors.row(i, row))
        .reduce(Cost::default, |a, c| a + c);
    let (reflectance, emission) = element_materials(scene, elements);
    let area = elements.elements.iter().map(|e| e.area).collect();
    Ok((
        DenseSystem {
            n,
            f,
            reflectance,
            emission,
            area,
        },
        cost,
    ))
}
