//! The dense form-factor matrix of the classical method (Goral, Torrance,
//! Greenberg & Battaile 1984; Cohen & Greenberg 1985): F_ij between every pair
//! of uniform elements with a chosen kernel, assembled in parallel rows, and the
//! same kernel as an on-the-fly column for progressive refinement.

use super::elements::Elements;
use super::{ClassicError, ClassicKernel};
use crate::form_factor::gpu::{GpuHemicube, HemicubeQuery};
use crate::form_factor::quadrature::{self, GaussLegendre};
use crate::form_factor::{
    Cost, Hemicube, HemicubeScratch, VisibilityOptions, analytic, visibility,
};
use crate::geometry::{Bvh, Polygon, Rng};
use crate::math::{Real, Rgb};
use crate::scene::Scene;
use crate::solve::{ColumnSource, DenseSystem, SolveError};
use rayon::prelude::*;
use std::sync::Mutex;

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
    elements: &'a Elements,
    bvh: &'a Bvh,
    kernel: ClassicKernel,
    visibility_samples: usize,
    seed: u64,
    /// The element polygons (the hemicube projects them all).
    polygons: Vec<Polygon>,
    /// The quadrature rule, for [`ClassicKernel::Quadrature`].
    rule: Option<GaussLegendre>,
    /// The hemicube and one set of buffers for column (progressive) use.
    hemicube: Option<(Hemicube, Mutex<HemicubeScratch>)>,
    /// The GPU hemicube, for [`ClassicKernel::GpuHemicube`].
    gpu: Option<GpuHemicube>,
}

impl<'a> FormFactors<'a> {
    /// Form factors over `elements` with `kernel`; visibility by `bvh` (over the
    /// scene's input patches: primitive ids = patch indices) with
    /// `visibility_samples` k: k × k jittered segments per element pair
    /// ([`visibility()`], one seed per unordered pair derived from `seed`, as
    /// the hierarchy's uniform mode derives it); 0: no occlusion test; the
    /// hemicubes have their own visibility and ignore it. The GPU kernel
    /// uploads the elements here: [`ClassicError::Gpu`] without an adapter.
    pub fn new(
        elements: &'a Elements,
        bvh: &'a Bvh,
        kernel: ClassicKernel,
        visibility_samples: usize,
        seed: u64,
    ) -> Result<FormFactors<'a>, ClassicError> {
        let polygons = elements.polygons();
        let gpu = match kernel {
            ClassicKernel::GpuHemicube { resolution } => {
                Some(GpuHemicube::new(&polygons, resolution)?)
            }
            _ => None,
        };
        Ok(FormFactors {
            elements,
            bvh,
            kernel,
            visibility_samples,
            seed,
            gpu,
            polygons,
            rule: match kernel {
                ClassicKernel::Quadrature { order } => Some(GaussLegendre::new(order)),
                _ => None,
            },
            hemicube: match kernel {
                ClassicKernel::Hemicube { resolution } => Some((
                    Hemicube::new(resolution),
                    Mutex::new(HemicubeScratch::default()),
                )),
                _ => None,
            },
        })
    }

    /// The number of elements.
    pub fn len(&self) -> usize {
        self.polygons.len()
    }

    /// True when there are no elements.
    pub fn is_empty(&self) -> bool {
        self.polygons.is_empty()
    }

    /// The kernel.
    pub fn kernel(&self) -> ClassicKernel {
        self.kernel
    }

    /// F_ij from element `i` to element `j` with visibility, and its cost. Zero
    /// for i = j (planar elements do not see themselves) and for two elements of
    /// the same patch. For the hemicube this computes i's whole row (slow: use
    /// [`FormFactors::row`]).
    pub fn entry(&self, i: usize, j: usize) -> Result<(Real, Cost), ClassicError> {
        if self.hemicube.is_some() || self.gpu.is_some() {
            let mut out = vec![0.0; self.len()];
            let cost = self.row(i, &mut out)?;
            return Ok((out[j], cost));
        }
        Ok(self.pair(i, j))
    }

    /// A pair kernel (exact or quadrature) times visibility.
    fn pair(&self, i: usize, j: usize) -> (Real, Cost) {
        let el = &self.elements.elements;
        let (ei, ej) = (&el[i], &el[j]);
        let mut cost = Cost::default();
        if i == j || ei.patch == ej.patch {
            return (0.0, cost);
        }
        // The unoccluded kernel first; visibility only where light can pass.
        let f = match &self.rule {
            Some(rule) => {
                cost.form_factor_evals += (rule.order() * rule.order()) as u64;
                quadrature::polygon_to_polygon_with(&ei.polygon, &ej.polygon, rule)
            }
            None if self.kernel == ClassicKernel::AdaptiveQuadrature => {
                let a =
                    quadrature::adaptive(&ei.polygon, &ej.polygon, quadrature::DEFAULT_TOLERANCE);
                cost.form_factor_evals += a.evals;
                a.value
            }
            None => {
                cost.form_factor_evals += 1;
                analytic::point_to_polygon(ei.centroid, ei.normal, &ej.polygon)
            }
        };
        if f <= 0.0 || self.visibility_samples == 0 {
            return (f.max(0.0), cost);
        }
        // One seed per unordered element pair, so that the element pairs of two
        // patches do not all share one jitter pattern; symmetric in i and j.
        let (lo, hi) = if i < j { (i, j) } else { (j, i) };
        let opts = VisibilityOptions {
            samples: self.visibility_samples,
            seed: pair_seed(self.seed, lo, hi),
        };
        let v = visibility(
            self.bvh,
            &ei.polygon,
            ei.patch,
            &ej.polygon,
            ej.patch,
            &opts,
            &mut cost,
        );
        (f * v, cost)
    }

    fn hemicube_row(
        &self,
        cube: &Hemicube,
        i: usize,
        scratch: &mut HemicubeScratch,
        out: &mut [Real],
    ) -> Cost {
        let e = &self.elements.elements[i];
        let mut cost = Cost::default();
        cube.row_into(
            &self.polygons,
            e.centroid,
            e.normal,
            i as u32,
            scratch,
            out,
            &mut cost,
        );
        cost
    }

    /// Row i: `out[j] = F_ij` for every element j.
    pub fn row(&self, i: usize, out: &mut [Real]) -> Result<Cost, ClassicError> {
        if self.gpu.is_some() {
            return self.rows(i..i + 1, out);
        }
        Ok(self.row_with(i, out, &mut HemicubeScratch::default()))
    }

    /// Rows `rows` into `out` (`rows.len() × n`, row-major). The GPU kernel
    /// renders them in batches; the CPU kernels compute them one by one.
    pub fn rows(
        &self,
        rows: std::ops::Range<usize>,
        out: &mut [Real],
    ) -> Result<Cost, ClassicError> {
        let n = self.len();
        assert_eq!(out.len(), rows.len() * n, "one output row per row");
        let Some(gpu) = &self.gpu else {
            let mut scratch = HemicubeScratch::default();
            let mut cost = Cost::default();
            for (i, row) in rows.zip(out.chunks_mut(n.max(1))) {
                cost += self.row_with(i, row, &mut scratch);
            }
            return Ok(cost);
        };
        let el = &self.elements.elements;
        let queries: Vec<HemicubeQuery> = rows
            .map(|i| HemicubeQuery {
                centre: el[i].centroid,
                normal: el[i].normal,
                skip: i as u32,
            })
            .collect();
        let mut cost = Cost::default();
        gpu.rows_into(&queries, out, &mut cost)?;
        Ok(cost)
    }

    /// The GPU kernel's batch (rows per submission), for the GPU kernel.
    pub fn gpu_batch(&self) -> Option<usize> {
        self.gpu.as_ref().map(GpuHemicube::batch)
    }

    /// [`FormFactors::row`] with the caller's hemicube buffers (one per
    /// thread), for the CPU kernels (the GPU kernel: [`FormFactors::rows`]).
    pub fn row_with(&self, i: usize, out: &mut [Real], scratch: &mut HemicubeScratch) -> Cost {
        if let Some((cube, _)) = &self.hemicube {
            return self.hemicube_row(cube, i, scratch, out);
        }
        let mut cost = Cost::default();
        for (j, o) in out.iter_mut().enumerate() {
            let (f, c) = self.pair(i, j);
            *o = f;
            cost += c;
        }
        cost
    }
}

/// A seed for the element pair (lo, hi) derived from the run's seed.
fn pair_seed(seed: u64, lo: usize, hi: usize) -> u64 {
    let mut rng = Rng::with_stream(seed, ((lo as u64) << 32) ^ hi as u64);
    ((rng.next_u32() as u64) << 32) | rng.next_u32() as u64
}

/// The column for progressive refinement, `out[j] = F_j,shooter`. For the
/// exact and quadrature kernels a ray-cast column: F_ji from each receiver j
/// to the shooter's polygon, times visibility, receivers in parallel (each
/// entry computed alone: the same bits on any thread count), equal to column
/// `shooter` of the assembled matrix. For the hemicubes, one hemicube row at
/// the shooter and reciprocity, F_ji = F_ij·A_i/A_j.
impl ColumnSource for FormFactors<'_> {
    fn column(&self, shooter: usize, out: &mut [Real]) -> Result<Cost, SolveError> {
        if self.hemicube.is_some() || self.gpu.is_some() {
            let cost = match &self.hemicube {
                Some((cube, scratch)) => {
                    let mut guard = scratch.lock().unwrap_or_else(|p| p.into_inner());
                    self.hemicube_row(cube, shooter, &mut guard, out)
                }
                None => self
                    .row(shooter, out)
                    .map_err(|e| SolveError::Kernel(e.to_string()))?,
            };
            let el = &self.elements.elements;
            let a_i = el[shooter].area;
            for (o, e) in out.iter_mut().zip(el) {
                *o = if e.area > 0.0 { *o * a_i / e.area } else { 0.0 };
            }
            return Ok(cost);
        }
        // Costs are integer counts: their sum is exact in any order.
        Ok(out
            .par_iter_mut()
            .enumerate()
            .map(|(j, o)| {
                let (f, c) = self.pair(j, shooter);
                *o = f;
                c
            })
            .reduce(Cost::default, |a, c| a + c))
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
    assemble_watched(scene, form_factors, max_matrix_mb, &crate::progress::Quiet)
}

/// [`assemble`], telling `progress` of each row.
pub fn assemble_watched(
    scene: &Scene,
    form_factors: &FormFactors,
    max_matrix_mb: Real,
    progress: &dyn crate::progress::Progress,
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
    // The GPU renders rows in batches, one submission at a time.
    let cost = if let Some(batch) = form_factors.gpu_batch() {
        let mut cost = Cost::default();
        for (k, rows) in f.chunks_mut((batch * n).max(1)).enumerate() {
            let start = k * batch;
            let count = rows.len() / n.max(1);
            cost += form_factors.rows(start..start + count, rows)?;
            progress.advance(count as u64);
        }
        cost
    } else {
        assemble_rows(form_factors, &mut f, progress)
    };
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

/// The CPU kernels' rows in parallel (rayon; each row computed alone, costs
/// reduced in row order, so the bits do not depend on the thread count).
fn assemble_rows(
    form_factors: &FormFactors,
    f: &mut [Real],
    progress: &dyn crate::progress::Progress,
) -> Cost {
    let n = form_factors.len();
    // Costs are integer counts: their sum is exact in any order.
    f.par_chunks_mut(n.max(1))
        .enumerate()
        .map_init(HemicubeScratch::default, |scratch, (i, row)| {
            let cost = form_factors.row_with(i, row, scratch);
            progress.advance(1);
            cost
        })
        .reduce(Cost::default, |a, c| a + c)
}
