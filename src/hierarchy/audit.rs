//! Auditing the transport of a solved hierarchy: what its links deliver to
//! the leaves of a region, source patch by source patch, against an
//! independent gather of the same radiosity.
//!
//! Where a solve misplaces light (a face in a narrow gap too bright), the
//! error is either in the radiosity the sources hold or in how the links
//! carry it. [`audit_gather`] separates the two: it holds the leaves'
//! radiosity fixed and gathers it twice at each receiver leaf of the region,
//! once as the solve does (every link on the leaf's path, with the closure
//! and open-area factors the solve applies, and its leaf links) and once
//! independently (jittered points over the receiver, each source leaf's
//! exact point-to-polygon form factor times a kernel-weighted visible share
//! from jittered shadow rays through the scene's BVH). A source patch whose
//! two figures differ is carried wrongly; its links are the ones to trace.
//!
//! The independent gather reads each source leaf's radiosity as uniform, so
//! it still carries the source-side discretization; it costs receiver leaves
//! × all leaves × k² form factors, and is meant for a region, not a scene.

use super::element::{ClosureGroup, Hierarchy};
use super::solve::SolveState;
use crate::form_factor::analytic::point_to_polygon;
use crate::form_factor::point_visibility;
use crate::geometry::{Aabb, Bvh, Rng, stratified_points};
use crate::math::{Real, Rgb};
use crate::scene::Scene;
use rayon::prelude::*;

/// How densely the independent gather samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AuditOptions {
    /// k: k × k jittered points over each receiver leaf.
    pub points: usize,
    /// m: m × m jittered shadow rays to each source leaf from each point.
    pub rays: usize,
    /// Seed of the jitter.
    pub seed: u64,
}

impl Default for AuditOptions {
    fn default() -> Self {
        AuditOptions {
            points: 4,
            rays: 2,
            seed: 0,
        }
    }
}

/// What one source patch delivers to the region: area-weighted mean
/// irradiance over the region's receiver leaves, W·m⁻².
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SourceAudit {
    /// The source patch.
    pub patch: u32,
    /// Through the links on the receivers' paths, as the solve gathers them.
    pub links: Rgb,
    /// Through the receivers' leaf links (`leaf_visibility`).
    pub leaf_links: Rgb,
    /// By the independent gather.
    pub independent: Rgb,
}

impl SourceAudit {
    /// What the solve gathers from this patch: links and leaf links.
    pub fn solver(&self) -> Rgb {
        self.links + self.leaf_links
    }
}

/// The audit of a region: its receiver leaves, their area, and per source
/// patch what the solve and the independent gather deliver.
#[derive(Clone, Debug, PartialEq)]
pub struct GatherAudit {
    /// Receiver leaves audited: the open leaves (nothing covered) whose
    /// centroid lies in the region.
    pub leaves: usize,
    /// Their area.
    pub area: Real,
    /// What the cluster links deliver (not split by patch), area-weighted
    /// mean irradiance.
    pub clusters: Rgb,
    /// Per source patch that delivers anything, in patch order.
    pub sources: Vec<SourceAudit>,
}

impl GatherAudit {
    /// The solve's total: every source's links and leaf links, and the clusters.
    pub fn solver(&self) -> Rgb {
        self.sources
            .iter()
            .fold(self.clusters, |a, s| a + s.solver())
    }

    /// The independent gather's total.
    pub fn independent(&self) -> Rgb {
        self.sources
            .iter()
            .fold(Rgb::ZERO, |a, s| a + s.independent)
    }
}

/// Audits the gather of `h` (solved, radiosity stored in its elements) at
/// the open leaves of `scene` whose centroid lies in `region`.
pub fn audit_gather(
    h: &Hierarchy,
    scene: &Scene,
    region: &Aabb,
    opts: &AuditOptions,
) -> GatherAudit {
    let mut state = SolveState::new(h);
    let cluster = state.cluster_irradiance(h).to_vec();
    let state = &state;
    let b: Vec<Rgb> = h.elements.iter().map(|e| e.radiosity).collect();
    let inside = |e: &super::Element| {
        let c = e.centroid;
        (0..3).all(|k| c[k] >= region.min[k] && c[k] <= region.max[k])
    };
    let receivers: Vec<usize> = h
        .leaves()
        .map(|l| l.index())
        .filter(|&i| inside(&h.elements[i]) && h.elements[i].covered <= 0.0)
        .collect();
    let sources: Vec<usize> = h.leaves().map(|l| l.index()).collect();
    let bvh = Bvh::build(&scene.polygons());
    let n = scene.patches.len();
    // Per receiver: [links, leaf links, independent] per patch, and the clusters.
    let per: Vec<(Vec<[Rgb; 3]>, Rgb)> = receivers
        .par_iter()
        .map(|&r| {
            let mut acc = vec![[Rgb::ZERO; 3]; n];
            solver_share(h, state, &b, r, &mut acc);
            independent_share(h, &bvh, &b, r, &sources, opts, &mut acc);
            let c = cluster.get(r).copied().unwrap_or(Rgb::ZERO)
                * state.path_weight(r, r, ClosureGroup::Cluster as usize);
            (acc, c)
        })
        .collect();
    let mut total = vec![[Rgb::ZERO; 3]; n];
    let (mut area, mut clusters) = (0.0, Rgb::ZERO);
    for (&r, (acc, c)) in receivers.iter().zip(&per) {
        let a = h.elements[r].area;
        area += a;
        clusters += *c * a;
        for (t, x) in total.iter_mut().zip(acc) {
            for k in 0..3 {
                t[k] += x[k] * a;
            }
        }
    }
    let mean = |x: Rgb| if area > 0.0 { x / area } else { Rgb::ZERO };
    GatherAudit {
        leaves: receivers.len(),
        area,
        clusters: mean(clusters),
        sources: total
            .iter()
            .enumerate()
            .filter(|(_, t)| t.iter().any(|x| x.max_channel() > 0.0))
            .map(|(p, t)| SourceAudit {
                patch: p as u32,
                links: mean(t[0]),
                leaf_links: mean(t[1]),
                independent: mean(t[2]),
            })
            .collect(),
    }
}

/// What leaf `r` gathers per source patch as the solve does: the links of
/// every element on its path that it does not hand down, and its own leaf
/// links, each weighted as the solve's push weighs it.
fn solver_share(h: &Hierarchy, state: &SolveState, b: &[Rgb], r: usize, acc: &mut [[Rgb; 3]]) {
    for (at, l) in h.links_along_path(r) {
        let w = l.fv() as Real * state.path_weight(r, at, l.group() as usize);
        acc[h.elements[l.source.index()].patch as usize][0] +=
            l.source_radiosity(&h.elements, b) * w;
    }
    for ll in h.leaf_links.of(r) {
        let l = &h.links[ll.link as usize];
        let w = (ll.f * ll.vis) as Real * state.path_weight(r, r, l.group() as usize);
        acc[h.elements[l.source.index()].patch as usize][1] += b[l.source.index()] * w;
    }
}

/// What leaf `r` gathers per source patch by the independent estimate.
fn independent_share(
    h: &Hierarchy,
    bvh: &Bvh,
    b: &[Rgb],
    r: usize,
    sources: &[usize],
    opts: &AuditOptions,
    acc: &mut [[Rgb; 3]],
) {
    let e = &h.elements[r];
    let mut rng = Rng::with_stream(opts.seed, r as u64);
    let k = opts.points.max(1);
    let count = (k * k) as Real;
    for wp in stratified_points(&e.polygon, k, true, &mut rng) {
        let x = wp.point;
        for &s in sources {
            let se = &h.elements[s];
            if se.patch == e.patch {
                continue;
            }
            let f = point_to_polygon(x, e.normal, &se.polygon);
            if f <= 0.0 {
                continue;
            }
            let v = point_visibility(
                bvh,
                x,
                e.normal,
                e.patch,
                &se.polygon,
                se.normal,
                se.patch,
                opts.rays,
                &mut rng,
            );
            acc[se.patch as usize][2] += b[s] * (wp.weight * f * v / count);
        }
    }
}
