//! Leaf visibility: the uncertain links of a coarse receiver gathered at its
//! leaves, each with its own visibility.
//!
//! A link gathers at its receiver with the receiver's mean visibility V, and
//! the push hands that mean to every leaf below. Where the receiver straddles
//! a shadow boundary (a coarse wall element reaching past the edge of a
//! cabinet close to the wall), that pushes the V of its open part to its
//! hidden leaves: each link's error is below ε, but all err with the same
//! sign there, and a gap's interreflection multiplies the excess.
//!
//! So a link on an interior element whose visibility is uncertain (its
//! deciding rays found it partial, or all-or-nothing from rays that might
//! have missed an occluder) is not gathered there. Its visibility is cast
//! again from each of the receiver's children, and again from theirs while
//! it stays partial: the estimate descends the tree to the depth at which
//! an element's rays and its four children's are all-or-nothing and agree,
//! and every leaf below inherits it as V̂. Each leaf then gathers the link's
//! source with F·V̂, F the leaf's own unoccluded form factor to the source,
//! exact at its centroid (a *leaf link*). The solve stays linear in B, and
//! rays go only where a shadow boundary crosses a coarse receiver.
//!
//! The rays that decide whether an estimate settles never also give its
//! value: an estimate kept for reading 0 (or 1) would be biased towards 0
//! (or 1), and a narrow opening, which most k × k sets miss, would go dark.
//! For the same reason the links are chosen by their deciding verdict, not
//! by their value: leaving the links whose value rays read 0 to the receiver
//! while their siblings are checked would darken every opening.

use super::element::{ElementId, Hierarchy, Link, Verdict};
use super::refine::{LinkKernel, stream};
use crate::form_factor::analytic;
use crate::math::Real;
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::atomic::Ordering;

/// Flipped into the ray stream of an element's own visibility to an ancestor's source.
const LEAF_STREAM: u64 = 1 << 61;

/// Flipped into it for the rays that give a settled estimate its value.
const VALUE_STREAM: u64 = 1 << 60;

impl Link {
    /// True when the leaves below an interior receiver gather this link with
    /// their own visibility: its deciding rays found it partial, or
    /// all-or-nothing (rays that may have missed an occluder). An exact
    /// verdict (nothing can block the pair, or they do not face) is exact.
    #[inline]
    pub fn leaf_checked(&self) -> bool {
        matches!(self.verdict(), Verdict::Partial | Verdict::AllOrNothing)
    }
}

/// A link gathered at a leaf below its receiver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LeafLink {
    /// The link's index in the arena (its source and group).
    pub(crate) link: u32,
    /// The unoccluded form factor from the leaf's centroid to the link's
    /// source (exact point-to-polygon).
    pub(crate) f: f32,
    /// The leaf's visibility V̂ to the link's source, as the element where
    /// the estimate settled (the leaf or an ancestor) found it, times the
    /// leaf's open fraction over that element's (see `tree_leaf_links`).
    pub(crate) vis: f32,
}

/// The leaf links of every leaf, grouped by leaf like the links by receiver.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct LeafLinks {
    /// Those of element e are `links[start[e]..start[e + 1]]` (none at an
    /// interior element).
    pub(crate) links: Vec<LeafLink>,
    /// Per element, and one past the last; empty when not cast (every
    /// element then gathers all its links).
    pub(crate) start: Vec<u32>,
    /// Per link: true when its receiver's leaves gather it instead of the
    /// receiver (a leaf-checked link whose receiver's children disagree).
    pub(crate) handed_down: Vec<bool>,
}

impl LeafLinks {
    /// The leaf links of element `e` (none when they have not been cast).
    #[inline]
    pub(crate) fn of(&self, e: usize) -> &[LeafLink] {
        match (self.start.get(e), self.start.get(e + 1)) {
            (Some(&lo), Some(&hi)) => &self.links[lo as usize..hi as usize],
            _ => &[],
        }
    }
}

/// One uncertain link on an ancestor, as an element below its receiver sees it.
#[derive(Clone, Copy)]
struct Inherited {
    link: u32,
    /// The visibility from the deepest element cast so far on the path.
    vis: Real,
    /// That element.
    at: ElementId,
    /// True once that element found it all-or-nothing: the elements below inherit it.
    settled: bool,
}

/// What an element's rays found towards a source: the deciding verdict and
/// V, and the value rays' V once the estimate settled there (NaN before).
#[derive(Clone, Copy, Debug)]
struct Cast {
    verdict: Verdict,
    decide: f32,
    value: f32,
}

/// The casts of earlier refine ↔ solve rounds, per patch's tree, keyed by
/// (element, source): elements are only ever split, so a cast stays valid,
/// and each is a pure function of its key and the seed, so the cache
/// changes no bit of the result.
#[derive(Debug, Default)]
pub(crate) struct CastCache {
    trees: Vec<HashMap<u64, Cast>>,
}

/// The leaf links of every leaf of `h` (inactive with `plain`, the uniform
/// mesh that must match the classical method), or `Err(count)` when there
/// would be more than `budget` of them.
pub(crate) fn leaf_links(
    h: &Hierarchy,
    kernel: &LinkKernel,
    cache: &mut CastCache,
    plain: bool,
    budget: u64,
) -> Result<LeafLinks, u64> {
    let n = h.elements.len();
    if plain {
        return Ok(LeafLinks::default());
    }
    // The ray streams flip bits 60 and 61 of (element << 32 | source): the
    // sets stay apart while element ids are below 2²⁸, which refinement
    // enforces (`refine::MAX_ELEMENTS`).
    debug_assert!((n as u64) <= super::refine::MAX_ELEMENTS, "{n} elements");
    let open = open_fractions(h);
    cache.trees.resize_with(h.roots, HashMap::new);
    kernel.progress.stage("leaf links", h.roots as u64);
    let (per_tree, delegated): (Vec<_>, Vec<_>) = cache
        .trees
        .par_iter_mut()
        .with_min_len(1)
        .enumerate()
        .map(|(r, cache)| {
            kernel.progress.advance(1);
            tree_leaf_links(h, kernel, cache, &open, ElementId(r as u32))
        })
        .unzip();
    let mut handed_down = vec![false; h.links.len()];
    for l in delegated.into_iter().flatten() {
        handed_down[l as usize] = true;
    }
    let mut count = vec![0u32; n];
    for (leaf, l) in per_tree.iter().flatten() {
        count[leaf.index()] = l.len() as u32;
    }
    let total: u64 = count.iter().map(|&c| c as u64).sum();
    if total > budget.min(u32::MAX as u64) {
        return Err(total);
    }
    let mut start = Vec::with_capacity(n + 1);
    let mut at = 0u32;
    for c in &count {
        start.push(at);
        at += c;
    }
    start.push(at);
    let mut links = vec![
        LeafLink {
            link: 0,
            f: 0.0,
            vis: 0.0
        };
        total as usize
    ];
    for (leaf, l) in per_tree.into_iter().flatten() {
        let lo = start[leaf.index()] as usize;
        links[lo..lo + l.len()].copy_from_slice(&l);
    }
    Ok(LeafLinks {
        links,
        start,
        handed_down,
    })
}

/// Per element: the fraction of its area that is open
/// ([`Hierarchy::open_areas`]).
fn open_fractions(h: &Hierarchy) -> Vec<Real> {
    h.open_areas()
        .iter()
        .zip(&h.elements)
        .map(|(&o, e)| if e.area > 0.0 { o / e.area } else { 0.0 })
        .collect()
}

/// Element `c`'s deciding rays towards `source` (cast once, then cached).
fn decide<'c>(
    h: &Hierarchy,
    kernel: &LinkKernel,
    cache: &'c mut HashMap<u64, Cast>,
    c: ElementId,
    source: ElementId,
) -> &'c mut Cast {
    cache.entry(stream(c, source)).or_insert_with(|| {
        let pair = stream(c, source) ^ LEAF_STREAM;
        let (v, verdict) = kernel.visibility(&h.elements, (c, source), pair, kernel.samples);
        Cast {
            verdict,
            decide: v as f32,
            value: f32::NAN,
        }
    })
}

/// Element `c`'s estimate of its visibility to `source`: settled (with the
/// value rays' V) when `c` is a leaf, or when its deciding rays are not
/// partial and neither are those of its four children, which agree
/// ([`confirmed`]): one element's k × k rays all blocked are weak evidence
/// that it sees nothing of a source, and the children's four sets of k × k
/// rays, cast anyway should the estimate descend, stratify the decision
/// over the element.
fn estimate(
    h: &Hierarchy,
    kernel: &LinkKernel,
    cache: &mut HashMap<u64, Cast>,
    c: ElementId,
    source: ElementId,
) -> (Real, bool) {
    let own = *decide(h, kernel, cache, c, source);
    if let Some(children) = h.children(c) {
        if own.verdict == Verdict::Partial || !confirmed(h, kernel, cache, children, source) {
            return (own.decide as Real, false);
        }
    }
    let entry = decide(h, kernel, cache, c, source);
    if entry.value.is_nan() {
        entry.value = if entry.verdict == Verdict::Exact {
            entry.decide
        } else {
            let pair = stream(c, source) ^ LEAF_STREAM ^ VALUE_STREAM;
            kernel
                .visibility(&h.elements, (c, source), pair, kernel.samples)
                .0 as f32
        };
    }
    (entry.value as Real, true)
}

/// True when the deciding rays of all four children of a link's receiver
/// agree that the whole receiver sees its source (or none of it does): the
/// link is then gathered at the receiver with its own V. The test reads no
/// value rays, so neither the links kept nor those handed down are chosen
/// by the values they carry.
fn confirmed(
    h: &Hierarchy,
    kernel: &LinkKernel,
    cache: &mut HashMap<u64, Cast>,
    children: [ElementId; 4],
    source: ElementId,
) -> bool {
    let mut seen = None;
    for c in children {
        let d = decide(h, kernel, cache, c, source);
        if d.verdict == Verdict::Partial {
            return false;
        }
        let all = d.decide > 0.0;
        if seen.is_some_and(|s| s != all) {
            return false;
        }
        seen = Some(all);
    }
    true
}

/// The leaf links of the leaves of one patch's tree, depth first.
fn tree_leaf_links(
    h: &Hierarchy,
    kernel: &LinkKernel,
    cache: &mut HashMap<u64, Cast>,
    open: &[Real],
    root: ElementId,
) -> (Vec<(ElementId, Vec<LeafLink>)>, Vec<u32>) {
    let mut out = Vec::new();
    let mut delegated = Vec::new();
    let mut stack: Vec<(ElementId, Vec<Inherited>)> = vec![(root, Vec::new())];
    while let Some((e, inherited)) = stack.pop() {
        let Some(children) = h.children(e) else {
            if !inherited.is_empty() {
                // An estimate settled at an ancestor averages over its covered
                // points too: V̂ = (its open fraction)·V_open. The leaf's own
                // gather is divided by the leaf's open fraction, so it gets
                // V_open·(leaf's open fraction).
                // F is the leaf's own, exact at its centroid: the link's F
                // belongs to its receiver's centroid, which may be far from
                // the leaf (a wall element reaching into a gap).
                let leaf = &h.elements[e.index()];
                let leaf_open = open[e.index()];
                let links: Vec<LeafLink> = inherited
                    .iter()
                    .map(|i| {
                        let at = open[i.at.index()];
                        let vis = if at > 0.0 {
                            i.vis * leaf_open / at
                        } else {
                            0.0
                        };
                        let source = &h.elements[h.links[i.link as usize].source.index()];
                        let f =
                            analytic::point_to_polygon(leaf.centroid, leaf.normal, &source.polygon);
                        LeafLink {
                            link: i.link,
                            f: f as f32,
                            vis: vis as f32,
                        }
                    })
                    .collect();
                kernel
                    .evals
                    .fetch_add(links.len() as u64, Ordering::Relaxed);
                out.push((e, links));
            }
            continue;
        };
        let lo = h.link_start[e.index()] as usize;
        // The links whose estimate the children cast again.
        let mut pending: Vec<u32> = inherited
            .iter()
            .filter(|i| !i.settled)
            .map(|i| i.link)
            .collect();
        for (i, l) in h.links_of(e).iter().enumerate() {
            if l.leaf_checked() && !confirmed(h, kernel, cache, children, l.source) {
                delegated.push((lo + i) as u32);
                pending.push((lo + i) as u32);
            }
        }
        for c in children {
            let mut list: Vec<Inherited> =
                inherited.iter().filter(|i| i.settled).copied().collect();
            for &link in &pending {
                let (vis, settled) = estimate(h, kernel, cache, c, h.links[link as usize].source);
                list.push(Inherited {
                    link,
                    vis,
                    at: c,
                    settled,
                });
            }
            stack.push((c, list));
        }
    }
    (out, delegated)
}
