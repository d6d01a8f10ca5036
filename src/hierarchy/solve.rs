//! Solving on the hierarchy (Hanrahan, Salzman & Aupperle 1991, §3; Cohen &
//! Wallace 1993, §7.4): gather Σ F·B along each receiver's links, push the
//! irradiance down to the leaves, pull the area-weighted radiosity back up.
//!
//! Jacobi gathers every receiver from the previous B. Gauss-Seidel works patch
//! by patch in patch order (a block Gauss-Seidel): the receivers of one patch's
//! tree gather in parallel from the current B (no link joins a patch to itself, so
//! they are independent), then that tree is pushed and pulled in place before the
//! next patch gathers. SOR blends at the leaves, B ← B + ω(B_gs − B). The
//! residual ‖E + ρFB − B‖/‖E‖ is the area-weighted L2 norm over the leaves of
//! the link system, computed by a full gather of the current B.

use super::element::Hierarchy;
use crate::math::{Real, Rgb};
use crate::scene::Scene;
use crate::solution::{SurfaceRadiance, surface_error};
use crate::solve::IterationRecord;
use rayon::prelude::*;

/// The working state of a solve: B, gathered irradiance, pushed irradiance per
/// element, and each tree's elements with parents first.
pub(crate) struct SolveState {
    order: Vec<u32>,
    start: Vec<u32>,
    pub b: Vec<Rgb>,
    pub g: Vec<Rgb>,
    down: Vec<Rgb>,
    /// Per element: the closure factor applied at a leaf.
    scale: Vec<Real>,
    e2: Real,
}

/// Σ ff · B_source over the links of receiver `e`.
#[inline]
fn gather_one(h: &Hierarchy, b: &[Rgb], e: usize) -> Rgb {
    let (lo, hi) = (h.link_start[e] as usize, h.link_start[e + 1] as usize);
    let mut sum = [0.0; 3];
    for l in &h.links[lo..hi] {
        let f = l.ff() as Real;
        let s = b[l.source.index()];
        sum[0] += f * s.0[0];
        sum[1] += f * s.0[1];
        sum[2] += f * s.0[2];
    }
    Rgb(sum)
}

impl SolveState {
    /// The state for `h`, starting from the elements' radiosity.
    pub fn new(h: &Hierarchy) -> SolveState {
        let (order, start) = h.tree_order();
        let n = h.elements.len();
        let e2 = h
            .elements
            .iter()
            .filter(|e| e.is_leaf())
            .map(|e| e.area * e.emission.norm_squared())
            .sum();
        // Closure at the leaves: the unoccluded form factors along each leaf's
        // path (links at the leaf and its ancestors, each taken at its own
        // receiver's centroid) are scaled to sum to the leaf's exact unoccluded
        // form factor to the patches it gathers from.
        let mut path = vec![0.0; n];
        let mut scale = vec![1.0; n];
        for &e in &order {
            let e = e as usize;
            let el = &h.elements[e];
            let own: Real = h.links[h.link_start[e] as usize..h.link_start[e + 1] as usize]
                .iter()
                .map(|l| l.f_point as Real)
                .sum();
            path[e] = own
                + if el.parent.is_some() {
                    path[el.parent.index()]
                } else {
                    0.0
                };
            if el.is_leaf() && path[e] > 0.0 && el.closure >= 0.0 {
                scale[e] = el.closure / path[e];
            }
        }
        SolveState {
            order,
            start,
            b: h.elements.iter().map(|e| e.radiosity).collect(),
            g: vec![Rgb::ZERO; n],
            down: vec![Rgb::ZERO; n],
            scale,
            e2,
        }
    }

    /// Writes B and the gathered irradiance back into the elements, and each
    /// element's radiosity spread: (max − min) of the leaves' B below it, per
    /// channel (0 at a leaf).
    pub fn store(&self, h: &mut Hierarchy) {
        let mut lo = self.b.clone();
        let mut hi = self.b.clone();
        // Children before parents: the tree order reversed.
        for &e in self.order.iter().rev() {
            let e = e as usize;
            let el = &h.elements[e];
            if !el.is_leaf() {
                let c = el.first_child.index();
                let (mut l, mut u) = (lo[c], hi[c]);
                for k in c + 1..c + 4 {
                    l = l.min(lo[k]);
                    u = u.max(hi[k]);
                }
                lo[e] = l;
                hi[e] = u;
            }
        }
        for (i, e) in h.elements.iter_mut().enumerate() {
            e.radiosity = self.b[i];
            e.irradiance = self.g[i];
            e.radiosity_spread = hi[i] - lo[i];
        }
    }

    /// Gathers every receiver from the current B, in parallel.
    fn gather_all(&mut self, h: &Hierarchy) {
        let b = &self.b;
        (0..h.elements.len())
            .into_par_iter()
            .with_min_len(256)
            .map(|e| gather_one(h, b, e))
            .collect_into_vec(&mut self.g);
    }

    /// Pushes the gathered irradiance of the elements `range` of the tree order
    /// down to the leaves; with `omega`, updates the leaves' B (blended by ω) and
    /// pulls the area-weighted means up. Returns Σ A·|E + ρ·G − B_old|² over the leaves.
    fn push_pull(
        &mut self,
        h: &Hierarchy,
        range: std::ops::Range<usize>,
        omega: Option<Real>,
    ) -> Real {
        let ids = &self.order[range];
        // Push: each element's total irradiance is its own plus its parent's.
        for &e in ids {
            let el = &h.elements[e as usize];
            let above = if el.parent.is_some() {
                self.down[el.parent.index()]
            } else {
                Rgb::ZERO
            };
            self.down[e as usize] = self.g[e as usize] + above;
        }
        // Pull: leaves take E + ρ·G, interior nodes the area-weighted mean of their children.
        let mut r2 = 0.0;
        for &e in ids.iter().rev() {
            let e = e as usize;
            let el = &h.elements[e];
            if el.is_leaf() {
                let new = el.emission + el.reflectance * self.down[e] * self.scale[e];
                let d = new - self.b[e];
                r2 += el.area * d.norm_squared();
                if let Some(w) = omega {
                    self.b[e] += d * w;
                }
            } else if omega.is_some() {
                let c = el.first_child.index();
                let mut sum = Rgb::ZERO;
                for k in c..c + 4 {
                    sum += self.b[k] * h.elements[k].area;
                }
                self.b[e] = sum / el.area;
            }
        }
        r2
    }

    /// The relative residual ‖E + ρFB − B‖/‖E‖ of the current B (area-weighted
    /// over the leaves; the absolute norm for a scene without emission).
    pub fn residual(&mut self, h: &Hierarchy) -> Real {
        self.gather_all(h);
        let r2 = self.push_pull(h, 0..self.order.len(), None);
        if self.e2 > 0.0 {
            (r2 / self.e2).sqrt()
        } else {
            r2.sqrt()
        }
    }

    /// One Jacobi sweep.
    pub fn jacobi(&mut self, h: &Hierarchy) {
        self.gather_all(h);
        self.push_pull(h, 0..self.order.len(), Some(1.0));
    }

    /// One Gauss-Seidel (ω = 1) or SOR sweep, patch by patch.
    pub fn gauss_seidel(&mut self, h: &Hierarchy, omega: Real) {
        for r in 0..h.roots {
            let range = self.start[r] as usize..self.start[r + 1] as usize;
            let ids = &self.order[range.clone()];
            let b = &self.b;
            let gathered: Vec<Rgb> = ids
                .par_iter()
                .with_min_len(256)
                .map(|&e| gather_one(h, b, e as usize))
                .collect();
            for (&e, g) in ids.iter().zip(gathered) {
                self.g[e as usize] = g;
            }
            self.push_pull(h, range, Some(omega));
        }
    }

    /// The per-surface mean radiance of the current leaves.
    pub fn surface_radiance(&self, h: &Hierarchy, scene: &Scene) -> Vec<SurfaceRadiance> {
        crate::solution::surface_means(
            scene,
            h.elements
                .iter()
                .enumerate()
                .filter(|(_, e)| e.is_leaf())
                .map(|(i, e)| (scene.patches[e.patch as usize].surface, e.area, self.b[i])),
        )
    }
}

/// The history record of the current state.
pub(crate) fn record(
    state: &mut SolveState,
    h: &Hierarchy,
    scene: &Scene,
    reference: Option<&[SurfaceRadiance]>,
    iteration: usize,
    seconds: Real,
) -> IterationRecord {
    let residual = state.residual(h);
    let error = reference.map(|r| surface_error(&state.surface_radiance(h, scene), r));
    IterationRecord {
        iteration,
        seconds,
        residual,
        error,
        unshot: None,
    }
}
