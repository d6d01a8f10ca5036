//! Solving on the hierarchy (Hanrahan, Salzman & Aupperle 1991, §3; Cohen &
//! Wallace 1993, §7.4): gather Σ F·B along each receiver's links, push the
//! irradiance down to the leaves, pull the area-weighted radiosity back up.
//! B means the radiosity of an element's open part (not inside a closed solid,
//! [`Element::covered`](super::Element::covered)), and each leaf's gathered
//! irradiance is closed per [`ClosureGroup`].
//!
//! Jacobi gathers every receiver from the previous B. Gauss-Seidel works patch
//! by patch in patch order (a block Gauss-Seidel): the receivers of one patch's
//! tree gather in parallel from the current B (no link joins a patch to itself, so
//! they are independent), then that tree is pushed and pulled in place before the
//! next patch gathers. SOR blends at the leaves, B ← B + ω(B_gs − B). The
//! residual ‖E + ρFB − B‖/‖E‖ is the area-weighted L2 norm over the leaves of
//! the link system, computed by a full gather of the current B.

use super::cluster_gather::Receiver;
use super::element::{ClosureGroup, Hierarchy};
use crate::math::{Real, Rgb};
use crate::scene::Scene;
use crate::solution::SurfaceRadiance;
use rayon::prelude::*;

/// The number of closure groups.
const G: usize = ClosureGroup::COUNT;

/// The working state of a solve: B, gathered irradiance, pushed irradiance per
/// element, and each tree's elements with parents first.
pub(crate) struct SolveState {
    order: Vec<u32>,
    start: Vec<u32>,
    pub b: Vec<Rgb>,
    /// Per element: the irradiance gathered along its own links, per
    /// [`ClosureGroup`].
    pub g: Vec<[Rgb; G]>,
    /// Per element: the irradiance of its open part, its own and its
    /// ancestors', per group.
    down: Vec<[Rgb; G]>,
    /// Per element: the closure factors applied at a leaf, per group.
    scale: Vec<[Real; G]>,
    /// Per element: the area its pulled radiosity averages over, its open
    /// (not covered) area.
    weight: Vec<Real>,
    /// Per element: area / open area, what its gathered irradiance is divided
    /// by to be the irradiance of its open part (0 when wholly covered).
    open_gain: Vec<Real>,
    /// With clustering: the leaves (ids, and the points where they gather
    /// their patch's cluster links: their centroids), and per element what
    /// those links deliver from the current B (0 at interior elements; empty
    /// without clustering).
    cluster_leaves: Vec<u32>,
    cluster_points: Vec<Receiver>,
    cluster: Vec<Rgb>,
    e2: Real,
}

/// Σ ff · B_source over the links of receiver `e`, per [`ClosureGroup`]. An
/// interior element leaves the links it hands down to its leaves, which
/// gather them with their own visibility (`leaf_visibility`).
/// A leaf adds what its patch's cluster links deliver at it, `cluster[e]`, unclosed.
#[inline]
fn gather_one(h: &Hierarchy, b: &[Rgb], cluster: &[Rgb], e: usize) -> [Rgb; G] {
    let (lo, hi) = (h.link_start[e] as usize, h.link_start[e + 1] as usize);
    let mut sum = [[0.0; 3]; G];
    if let Some(c) = cluster.get(e) {
        sum[ClosureGroup::Cluster as usize] = c.0;
    }
    let mut add = |group: usize, f: Real, s: Rgb| {
        let acc = &mut sum[group];
        acc[0] += f * s.0[0];
        acc[1] += f * s.0[1];
        acc[2] += f * s.0[2];
    };
    for (i, l) in h.links[lo..hi].iter().enumerate() {
        if h.handed_down(lo + i) {
            continue;
        }
        add(
            l.group() as usize,
            l.fv() as Real,
            l.source_radiosity(&h.elements, b),
        );
    }
    for ll in h.leaf_links.of(e) {
        let l = &h.links[ll.link as usize];
        add(
            l.group() as usize,
            (ll.f * ll.vis) as Real,
            b[l.source.index()],
        );
    }
    sum.map(Rgb)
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
        // Open area. A leaf's covered part (inside a closed solid: the floor
        // under a box) is seen by nothing, so B means the radiosity of the open
        // part: the means pulled up leave covered parts out (else every link
        // to a coarse source would count them twice, once as V = 0 and once as
        // B = 0), and what an element gathers, an average over its whole area
        // (its covered points' rays all fail, or their F is 0 behind the
        // source), is divided by its open fraction.
        let weight = h.open_areas();
        let open_gain: Vec<Real> = h
            .elements
            .iter()
            .zip(&weight)
            .map(|(e, &w)| if w > 0.0 { e.area / w } else { 0.0 })
            .collect();
        // Closure at the leaves: per closure group, the unoccluded form
        // factors of the links along a leaf's path (each at its own receiver,
        // a leaf link's at the leaf) are scaled to sum to the leaf's own (Element::closure), which makes
        // the link system exact for uniform radiosity. Apart, so that a deficit
        // is filled with the radiance of its own kind of source: one scale for
        // all links fills a leaf's deficit towards the dim patches along its
        // edges with a mean incident radiance that the light dominates.
        let mut path = vec![[0.0; G]; n];
        let mut scale = vec![[1.0; G]; n];
        for &e in &order {
            let e = e as usize;
            let el = &h.elements[e];
            let mut p = if el.parent.is_some() {
                path[el.parent.index()]
            } else {
                [0.0; G]
            };
            // A handed-down link counts at each leaf below, with the leaf's F.
            let lo = h.link_start[e] as usize;
            for (i, l) in h.links[lo..h.link_start[e + 1] as usize].iter().enumerate() {
                if !h.handed_down(lo + i) {
                    p[l.group() as usize] += l.f as Real;
                }
            }
            for ll in h.leaf_links.of(e) {
                p[h.links[ll.link as usize].group() as usize] += ll.f as Real;
            }
            path[e] = p;
            if el.is_leaf() {
                for k in 0..G {
                    if el.closure[k] >= 0.0 && p[k] > 0.0 {
                        scale[e][k] = el.closure[k] / p[k];
                    }
                }
            }
        }
        let cluster_leaves: Vec<u32> = match &h.clusters {
            Some(_) => (0..n as u32)
                .filter(|&e| h.elements[e as usize].is_leaf())
                .collect(),
            None => Vec::new(),
        };
        let cluster_points = cluster_leaves
            .iter()
            .map(|&e| {
                let el = &h.elements[e as usize];
                Receiver {
                    patch: el.patch,
                    point: el.centroid,
                    normal: el.normal,
                }
            })
            .collect();
        SolveState {
            cluster_leaves,
            cluster_points,
            cluster: Vec::new(),
            weight,
            open_gain,
            order,
            start,
            b: h.elements.iter().map(|e| e.radiosity).collect(),
            g: vec![[Rgb::ZERO; G]; n],
            down: vec![[Rgb::ZERO; G]; n],
            scale,
            e2,
        }
    }

    /// Writes B and the gathered irradiance back into the elements, and each
    /// element's radiosity spread and least radiosity: (max − min) and min of
    /// the open leaves' B below it, per channel (0 and B at a leaf).
    pub fn store(&self, h: &mut Hierarchy) {
        // Wholly covered leaves are seen by nothing: they take no part.
        let open = |i: usize| self.weight[i] > 0.0;
        let (mut lo, mut hi): (Vec<Rgb>, Vec<Rgb>) = (0..self.b.len())
            .map(|i| {
                if open(i) {
                    (self.b[i], self.b[i])
                } else {
                    (Rgb([Real::INFINITY; 3]), Rgb([Real::NEG_INFINITY; 3]))
                }
            })
            .unzip();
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
            e.irradiance = self.g[i].iter().fold(Rgb::ZERO, |a, &g| a + g);
            (e.radiosity_spread, e.radiosity_min) = if open(i) {
                (hi[i] - lo[i], lo[i])
            } else {
                (Rgb::ZERO, self.b[i])
            };
        }
    }

    /// The factor by which leaf `leaf` takes what element `holder` (the leaf
    /// or an ancestor) gathers in closure group `group`: the holder's open
    /// gain times the leaf's closure factor (`hierarchy::audit` reads it).
    pub(crate) fn path_weight(&self, leaf: usize, holder: usize, group: usize) -> Real {
        self.open_gain[holder] * self.scale[leaf][group]
    }

    /// What the cluster links deliver to each element from the current B
    /// (empty without clustering).
    pub(crate) fn cluster_irradiance(&mut self, h: &Hierarchy) -> &[Rgb] {
        self.gather_clusters(h);
        &self.cluster
    }

    /// What the cluster links deliver to each leaf from the current B.
    fn gather_clusters(&mut self, h: &Hierarchy) {
        if let Some(c) = &h.clusters {
            let at = c.irradiance(
                &self.cluster_points,
                &self.b[..h.roots],
                &self.weight[..h.roots],
            );
            // Interior elements stay 0; every leaf is overwritten each sweep.
            self.cluster.resize(h.elements.len(), Rgb::ZERO);
            for (&e, g) in self.cluster_leaves.iter().zip(at) {
                self.cluster[e as usize] = g;
            }
        }
    }

    /// Gathers every receiver from the current B, in parallel.
    fn gather_all(&mut self, h: &Hierarchy) {
        self.gather_clusters(h);
        let (b, cluster) = (&self.b, &self.cluster);
        (0..h.elements.len())
            .into_par_iter()
            .with_min_len(256)
            .map(|e| gather_one(h, b, cluster, e))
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
                [Rgb::ZERO; G]
            };
            let (g, k) = (self.g[e as usize], self.open_gain[e as usize]);
            self.down[e as usize] = std::array::from_fn(|i| g[i] * k + above[i]);
        }
        // Pull: leaves take E + ρ·G (G closed per group), interior nodes the
        // mean of their children weighted by open area.
        let mut r2 = 0.0;
        for &e in ids.iter().rev() {
            let e = e as usize;
            let el = &h.elements[e];
            if el.is_leaf() {
                let (d, s) = (self.down[e], self.scale[e]);
                let mut irradiance = Rgb::ZERO;
                for k in 0..G {
                    irradiance += d[k] * s[k];
                }
                let new = el.emission + el.reflectance * irradiance;
                let d = new - self.b[e];
                r2 += el.area * d.norm_squared();
                if let Some(w) = omega {
                    self.b[e] += d * w;
                }
            } else if omega.is_some() {
                // Weighted by open area; a wholly covered element (seen by
                // nothing) by area.
                let by_open = self.weight[e] > 0.0;
                let weight = |k: usize| {
                    if by_open {
                        self.weight[k]
                    } else {
                        h.elements[k].area
                    }
                };
                let c = el.first_child.index();
                let mut sum = Rgb::ZERO;
                for k in c..c + 4 {
                    sum += self.b[k] * weight(k);
                }
                self.b[e] = sum / if by_open { self.weight[e] } else { el.area };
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

    /// One Gauss-Seidel (ω = 1) or SOR sweep, patch by patch. The cluster
    /// links' share is gathered once, at the start of the sweep (a Jacobi
    /// step for the far field, which carries little light per link).
    pub fn gauss_seidel(&mut self, h: &Hierarchy, omega: Real) {
        self.gather_clusters(h);
        for r in 0..h.roots {
            let range = self.start[r] as usize..self.start[r + 1] as usize;
            let ids = &self.order[range.clone()];
            let (b, cluster) = (&self.b, &self.cluster);
            let gathered: Vec<[Rgb; G]> = ids
                .par_iter()
                .with_min_len(256)
                .map(|&e| gather_one(h, b, cluster, e as usize))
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
                .map(|(i, e)| {
                    (
                        scene.patches[e.patch as usize].surface,
                        e.area,
                        e.area_mean(self.b[i]),
                    )
                }),
        )
    }
}
