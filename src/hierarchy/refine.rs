//! Initial linking and hierarchical refinement (Hanrahan, Salzman & Aupperle
//! 1991, §4): every pair of input polygons that face each other is linked;
//! a link whose oracle error exceeds ε is replaced by four links to the
//! children of the element the oracle names (by default the larger), until
//! the error is small or the elements reach the minimum area.
//!
//! Refinement runs in level-synchronous passes: decide every link in parallel,
//! subdivide the chosen elements in link order, then build the new links in
//! parallel and regroup them by receiver. Each pass is a pure function of the
//! previous state, so the result is the same bits on any number of threads.

use super::element::{ClosureGroup, Element, ElementId, Hierarchy, Link, Verdict};
use super::oracle::{Oracle, Split};
use super::visibility::{Occluders, Side};
use crate::form_factor::analytic;
use crate::geometry::Rng;
use crate::math::{PI, Real, Rgb};
use crate::progress::Progress;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// The shaft side of an element.
#[inline]
fn side(e: &Element) -> Side<'_> {
    Side {
        polygon: &e.polygon,
        patch: e.patch,
        centroid: e.centroid,
        normal: e.normal,
    }
}

/// Shared read-only context for building links.
pub(crate) struct LinkKernel<'a> {
    /// Visibility queries over the input polygons.
    pub occluders: &'a Occluders,
    /// k for k × k visibility rays.
    pub samples: usize,
    /// The seed of every jittered ray set.
    pub seed: u64,
    /// On a uniform mesh: each leaf's index in `classic::elements::uniform`
    /// (`u32::MAX` for interior elements).
    pub classic_index: Option<Vec<u32>>,
    /// Kernel evaluations so far.
    pub evals: &'a AtomicU64,
    /// Rays so far.
    pub rays: &'a AtomicU64,
    /// Whether links record [`Link::f_spread`] and take their form factor as
    /// the mean over the receiver's child centres (four more kernel
    /// evaluations each).
    pub spread: bool,
    /// Whether refinement casts a link's rays only once the link is kept (the
    /// oracle does not read V); until then its verdict is [`Verdict::Pending`].
    pub lazy_visibility: bool,
    /// Told of each row of root links and each refinement pass.
    pub progress: &'a dyn Progress,
}

/// Flipped into the ray stream of a kept link's second, independent visibility.
const RESAMPLE_STREAM: u64 = 1 << 62;

/// Heights closer to a plane than this fraction of the element's size count as in it.
const PLANE_TOL: Real = 1e-9;

/// Signed heights of `poly`'s vertices above the plane of `e`: (min, max).
#[inline]
fn height_range(e: &Element, other: &Element) -> (Real, Real) {
    let mut lo = Real::INFINITY;
    let mut hi = Real::NEG_INFINITY;
    for &v in other.polygon.vertices() {
        let h = (v - e.centroid).dot(e.normal);
        lo = lo.min(h);
        hi = hi.max(h);
    }
    (lo, hi)
}

/// How two elements lie against each other's planes.
#[derive(Clone, Copy, Debug)]
struct Facing {
    /// Some part of each lies in front of the other.
    faces: bool,
    /// Either polygon crosses the other's plane.
    straddles: bool,
    /// The receiver (the first) crosses the source's plane.
    receiver_crosses: bool,
}

/// The element-level facing test of receiver `r` and source `s`.
#[inline]
fn facing(r: &Element, s: &Element) -> Facing {
    let tol_r = PLANE_TOL * r.polygon.max_edge_length().max(s.polygon.max_edge_length());
    let (s_lo, s_hi) = height_range(r, s);
    let (r_lo, r_hi) = height_range(s, r);
    Facing {
        faces: s_hi > tol_r && r_hi > tol_r,
        straddles: s_lo < -tol_r || r_lo < -tol_r,
        receiver_crosses: r_lo < -tol_r && r_hi > tol_r,
    }
}

/// The largest k of the 2k × 2k rays cast again on an input pair whose first
/// rays all found it occluded, and the k of the third cast, k × k rays, on
/// such a pair when either polygon crosses the other's plane.
const QUICK_TEST_MAX: usize = 16;

/// The seed stream of the visibility rays between two elements.
#[inline]
pub(crate) fn stream(a: ElementId, b: ElementId) -> u64 {
    ((a.0 as u64) << 32) | b.0 as u64
}

impl LinkKernel<'_> {
    /// The unoccluded coefficients of a link: (F, the oracle's estimate, the
    /// spread of F over the receiver, facing). F is the exact point-to-polygon
    /// form factor at the receiver's centroid, or with [`LinkKernel::spread`]
    /// the mean of the exact values at its four would-be children's centres;
    /// then the spread also counts how far that mean is from the reciprocal
    /// value at a smaller source's centroid, and the estimate is the largest
    /// of the point value, the disk approximation and the reciprocal value.
    #[inline]
    fn unoccluded(&self, r: &Element, s: &Element) -> (Real, Real, Real, bool) {
        let lie = facing(r, s);
        if !lie.faces {
            return (0.0, 0.0, 0.0, false);
        }
        // Point-to-polygon, exact and clipped at the receiver's horizon.
        let f_centroid = analytic::point_to_polygon(r.centroid, r.normal, &s.polygon);
        let (f, f_spread) = if self.spread {
            self.spread(r, s, f_centroid)
        } else {
            (f_centroid, 0.0)
        };
        // Disk estimate A cosθ_r cosθ_s / (πr² + A) between centroids; when
        // either polygon crosses the other's plane the cosines at the centroids
        // say nothing, so take them as 1 (a bound that forces refinement).
        let d = s.centroid - r.centroid;
        let r2 = d.length_squared();
        let inv_r = 1.0 / r2.sqrt();
        let (cos_r, cos_s) = if lie.straddles {
            (1.0, 1.0)
        } else {
            (
                (r.normal.dot(d) * inv_r).max(0.0),
                (-s.normal.dot(d) * inv_r).max(0.0),
            )
        };
        let f_disk = s.area * cos_r * cos_s / (PI * r2 + s.area);
        self.evals.fetch_add(2, Ordering::Relaxed);
        let mut estimate = f.max(f_disk);
        let mut f_spread = f_spread;
        if self.spread && s.area < r.area {
            // A source smaller than the receiver is the better differential:
            // by reciprocity F_rs = F(s's centroid → r)·A_s/A_r. Where the
            // receiver's point samples miss the source's near-field peak (a
            // wall element 2 cm behind a slab, opposite one corner of a coarse
            // slab element, reads F ≈ 0 at all four centres while the slab's
            // leaves there see F ≈ 1), the two disagree, and the disagreement
            // is F's variation over the receiver that the samples did not see.
            self.evals.fetch_add(1, Ordering::Relaxed);
            let f_recip =
                analytic::point_to_polygon(s.centroid, s.normal, &r.polygon) * s.area / r.area;
            estimate = estimate.max(f_recip);
            f_spread = f_spread.max((f_recip - f).abs());
        }
        // A receiver that crosses the source's plane has F = 0 on its part
        // behind it: the rule may find 0 at all four centres while its front
        // part sees the source, or average the two parts. Its spread is
        // unknown, as large as the form factor itself, so that the oracle
        // splits the receiver until each part lies on one side.
        let f_spread = if self.spread && lie.receiver_crosses {
            f_spread.max(estimate)
        } else {
            f_spread
        };
        (f, estimate, f_spread, true)
    }

    /// The link receiver ← source with its form factor, visibility and estimate.
    /// `vis` reuses a visibility already cast for the pair.
    pub fn link(
        &self,
        elements: &[Element],
        receiver: ElementId,
        source: ElementId,
        vis: Option<(Real, Verdict)>,
        group: ClosureGroup,
    ) -> Link {
        let r = &elements[receiver.index()];
        let s = &elements[source.index()];
        let (f, estimate, f_spread, face) = self.unoccluded(r, s);
        let (v, verdict) = if !face || estimate <= 0.0 {
            (0.0, Verdict::Exact)
        } else if let Some(v) = vis {
            v
        } else if self.lazy_visibility {
            (0.0, Verdict::Pending)
        } else {
            self.visibility(
                elements,
                (receiver, source),
                stream(receiver, source),
                self.samples,
            )
        };
        Link::new(
            (receiver, source),
            f as f32,
            estimate as f32,
            f_spread as f32,
            v as f32,
            verdict,
            // Lazy links are cast once, after the oracle is done with them.
            self.lazy_visibility,
            group,
        )
    }

    /// Casts the rays of a link whose verdict is [`Verdict::Pending`]; others
    /// are returned as they are.
    pub fn resolve(&self, elements: &[Element], l: Link) -> Link {
        if l.verdict() != Verdict::Pending {
            return l;
        }
        let (v, verdict) = self.visibility(
            elements,
            (l.receiver, l.source),
            stream(l.receiver, l.source),
            self.samples,
        );
        let mut l = l;
        l.set_vis(v as f32);
        l.set_verdict(verdict);
        l
    }

    /// Resolves the pending visibility of `links` in parallel.
    fn resolve_all(&self, elements: &[Element], links: &mut [Link]) {
        if self.lazy_visibility {
            links
                .par_iter_mut()
                .with_min_len(64)
                .for_each(|l| *l = self.resolve(elements, *l));
        }
    }

    /// Casts V again, with rays of its own, for the links the oracle has just
    /// kept for the first time after reading their visibility.
    fn resample_kept(&self, elements: &[Element], links: &mut [Link]) {
        if self.lazy_visibility {
            return;
        }
        links
            .par_iter_mut()
            .with_min_len(64)
            .filter(|l| !l.vis_resampled())
            .for_each(|l| {
                l.set_vis_resampled(true);
                if l.verdict() != Verdict::Exact {
                    let pair = stream(l.receiver, l.source) ^ RESAMPLE_STREAM;
                    l.set_vis(
                        self.visibility(elements, (l.receiver, l.source), pair, self.samples)
                            .0 as f32,
                    );
                }
            });
    }

    /// Over the centres c of the receiver's four would-be children: the mean
    /// F̄ of F(c), a better estimate of the receiver's mean form factor than
    /// its centroid's, and the mean of |F(c) − F(centroid)|, how much
    /// splitting the receiver would change the form factor its parts gather
    /// with (against the centroid, not F̄: on a symmetric pair the four
    /// children agree with each other while all differ from the centre, which
    /// is what a leaf's closure falls back to).
    #[inline]
    fn spread(&self, r: &Element, s: &Element, f_centroid: Real) -> (Real, Real) {
        self.evals.fetch_add(4, Ordering::Relaxed);
        let f = r
            .polygon
            .split4_centres()
            .map(|c| analytic::point_to_polygon(c, r.normal, &s.polygon));
        let mean = f.iter().sum::<Real>() * 0.25;
        let spread = f.iter().map(|&x| (x - f_centroid).abs()).sum::<Real>() * 0.25;
        // The four centres miss a near-field peak at the receiver's edge
        // nearest the source (a coarse face of a 10 cm gap, opposite a source
        // beyond its edge, reads F ≈ 0.003 at its centres while its leaves by
        // that edge see 0.06). Sample F once more where the peak lies: a
        // quarter of the way in from the receiver's point nearest the
        // source's centroid (the centre of the would-be grandchild there),
        // counted as one child's worth of spread.
        self.evals.fetch_add(1, Ordering::Relaxed);
        let near = r.polygon.closest_point(s.centroid);
        let probe = near + (r.centroid - near) * 0.25;
        let f_near = analytic::point_to_polygon(probe, r.normal, &s.polygon);
        (mean, spread.max((f_near - mean).abs() * 0.25))
    }

    /// V between elements `a` and `b` by k × k rays of `stream`, and its verdict.
    pub(crate) fn visibility(
        &self,
        elements: &[Element],
        (a, b): (ElementId, ElementId),
        stream: u64,
        samples: usize,
    ) -> (Real, Verdict) {
        let (r, s) = (&elements[a.index()], &elements[b.index()]);
        // One seed per element pair, so that no two links share their jitter; on
        // a uniform mesh keyed by the classical method's element indices, so that
        // both cast the same segments.
        let classic = self.classic_index.as_ref().and_then(|ci| {
            let (a, b) = (ci[a.index()], ci[b.index()]);
            (a != u32::MAX && b != u32::MAX).then(|| ((a.min(b) as u64) << 32) ^ a.max(b) as u64)
        });
        let mut rng = Rng::with_stream(self.seed, classic.unwrap_or(stream));
        let seed = ((rng.next_u32() as u64) << 32) | rng.next_u32() as u64;
        let (v, rays) = self.occluders.visibility(&side(r), &side(s), samples, seed);
        self.rays.fetch_add(rays, Ordering::Relaxed);
        (v, Verdict::of(v, rays))
    }
}

/// Links every pair of roots that face each other (k × k rays, cast once per
/// pair and shared by both directions), whatever the rays find: see
/// [`root_visibility`]. With `plain` (uniform refinement, which must cast the
/// classical method's segments) a pair whose rays find it occluded is not
/// tried again.
pub(crate) fn link_roots(h: &mut Hierarchy, kernel: &LinkKernel, plain: bool) {
    let n = h.roots;
    let elements = &h.elements;
    // Each unordered pair i < j that faces is cast once, for both directions
    // (seeded by the pair). Emitted row by row, receiver i's links arrive
    // with their sources in ascending order (i ← j for j < i from the earlier
    // rows, then i ← j for j > i from row i), the order `set_links` keeps.
    kernel.progress.stage("linking input polygons", n as u64);
    let links: Vec<Link> = (0..n)
        .into_par_iter()
        .flat_map_iter(|i| {
            kernel.progress.advance(1);
            let mut row = Vec::new();
            for j in i + 1..n {
                pair_links(elements, kernel, (i, j), plain, &mut row);
            }
            row
        })
        .collect();
    h.set_links(links);
    set_initial_links(h, &[]);
}

/// The links of input pair (i, j), i < j, both ways, onto `out`: none when
/// they do not face each other. A pair that faces is linked whatever its
/// rays find ([`root_visibility`]; with `plain`, without a second try).
fn pair_links(
    elements: &[Element],
    kernel: &LinkKernel,
    (i, j): (usize, usize),
    plain: bool,
    out: &mut Vec<Link>,
) {
    let lie = facing(&elements[i], &elements[j]);
    if !lie.faces {
        return;
    }
    let v = root_visibility(elements, kernel, (i, j), lie.straddles, plain);
    for (a, b) in [(i, j), (j, i)] {
        let group = closure_group(&elements[a], &elements[b]);
        let (a, b) = (ElementId(a as u32), ElementId(b as u32));
        out.push(kernel.link(elements, a, b, Some(v), group));
    }
}

/// Adds the root links of the input `pairs` (i < j, sorted) that face, as
/// [`link_roots`] links every pair: the pairs the cluster links hand to the
/// element hierarchy. The leaves of every patch that gains a link lose their
/// closure, which a solve recomputes. Returns the links added.
pub(crate) fn link_root_pairs(
    h: &mut Hierarchy,
    kernel: &LinkKernel,
    pairs: &[(u32, u32)],
) -> usize {
    let new: Vec<Link> = {
        let elements = &h.elements;
        pairs
            .par_iter()
            .with_min_len(64)
            .flat_map_iter(|&(i, j)| {
                let mut out = Vec::new();
                pair_links(elements, kernel, (i as usize, j as usize), false, &mut out);
                out
            })
            .collect()
    };
    if new.is_empty() {
        return 0;
    }
    let mut touched = vec![false; h.roots];
    for l in &new {
        touched[l.receiver.index()] = true;
    }
    for e in h.elements.iter_mut() {
        if touched[e.patch as usize] {
            e.closure = [-1.0; ClosureGroup::COUNT];
            e.covered = -1.0;
        }
    }
    let added = new.len();
    set_initial_links(h, &new);
    let mut links = std::mem::take(&mut h.links);
    links.extend(new);
    h.set_links(links);
    added
}

/// Sets the patches each root is linked to (its initial links' sources and
/// closure groups, by source within each root): from the links when every
/// link is a root's (straight after [`link_roots`]), else the current table
/// merged with the root links `new`.
fn set_initial_links(h: &mut Hierarchy, new: &[Link]) {
    if new.is_empty() {
        h.initial_sources = h.links.iter().map(|l| l.source.0).collect();
        h.initial_start = h.link_start[..=h.roots].to_vec();
        h.initial_group = h.links.iter().map(|l| l.group()).collect();
        return;
    }
    let mut all: Vec<(u32, u32, ClosureGroup)> = (0..h.roots)
        .flat_map(|r| {
            let (a, b) = (h.initial_start[r] as usize, h.initial_start[r + 1] as usize);
            (a..b).map(move |k| (r as u32, k))
        })
        .map(|(r, k)| (r, h.initial_sources[k], h.initial_group[k]))
        .chain(new.iter().map(|l| (l.receiver.0, l.source.0, l.group())))
        .collect();
    all.sort_unstable_by_key(|t| (t.0, t.1));
    let mut start = vec![0u32; h.roots + 1];
    for t in &all {
        start[t.0 as usize + 1] += 1;
    }
    for r in 0..h.roots {
        start[r + 1] += start[r];
    }
    h.initial_start = start;
    h.initial_sources = all.iter().map(|t| t.1).collect();
    h.initial_group = all.iter().map(|t| t.2).collect();
}

/// The visibility of input pair (i, j), i < j, that faces: k × k rays; a pair
/// they find occluded is tried again with 2k × 2k. When either polygon
/// crosses the other's plane, only segments between the parts in front of
/// each other count, which may be a sliver of both (a wall seen edge-on past
/// a block's face): such a pair gets QUICK_TEST_MAX² rays.
///
/// A pair that all these rays find occluded is still linked, with V = 0 and
/// an all-or-nothing verdict: the oracle weighs it as any link whose rays
/// may have missed an opening (`VERDICT_UNCERTAINTY_RAYS`), and its
/// children cast rays of their own as it refines. Dropping it would lose the
/// pair's light for good on the seeds whose rays miss: the back wall behind
/// a slab in `gap_slot` sees the ceiling only through a 2 cm slot, and with
/// the pair dropped on half the seeds the slab's back face read 12–15 % low
/// on those seeds and about right on the others; `gap_cabinet`'s
/// cabinet_back ranged from 0.4 % to 23 % over seeds 0–5.
fn root_visibility(
    elements: &[Element],
    kernel: &LinkKernel,
    (i, j): (usize, usize),
    straddle: bool,
    plain: bool,
) -> (Real, Verdict) {
    let pair_ids = (ElementId(i as u32), ElementId(j as u32));
    let pair = stream(pair_ids.0, pair_ids.1);
    let mut v = kernel.visibility(elements, pair_ids, pair, kernel.samples);
    if v.0 == 0.0 && !plain {
        let retry = (2 * kernel.samples).min(QUICK_TEST_MAX);
        v = kernel.visibility(elements, pair_ids, pair ^ (1 << 63), retry);
        if v.0 == 0.0 && straddle && retry < QUICK_TEST_MAX {
            v = kernel.visibility(elements, pair_ids, pair ^ (3 << 62), QUICK_TEST_MAX);
        }
    }
    v
}

/// Two input patches touch when they are closer than this fraction of the
/// smaller one's longest edge.
pub(crate) const TOUCH_FRACTION: Real = 1e-3;

/// The closure group of links from root `source` to root `receiver`.
fn closure_group(receiver: &Element, source: &Element) -> ClosureGroup {
    let (r, s) = (&receiver.polygon, &source.polygon);
    let tol = TOUCH_FRACTION * r.max_edge_length().min(s.max_edge_length());
    // Boxes further apart than the tolerance cannot touch.
    if r.bbox().overlaps(&s.bbox(), tol) && r.distance_to(s) <= tol {
        ClosureGroup::Touching
    } else if source.emission.max_channel() > 0.0 {
        ClosureGroup::Emitter
    } else {
        ClosureGroup::Far
    }
}

/// Fills in [`Element::closure`] and [`Element::covered`] on every leaf that
/// lacks them. The closure is the unoccluded form factor from the leaf to the
/// patches its root is linked to, per [`ClosureGroup`], exact at its
/// centroid (every group at the same point, so that in a closed scene they
/// sum to exactly 1). With `plain` (a uniform mesh, which must match the
/// classical method exactly) there is no closure and nothing is covered.
pub(crate) fn update_leaf_terms(h: &mut Hierarchy, kernel: &LinkKernel, plain: bool) {
    let todo: Vec<usize> = (0..h.elements.len())
        .filter(|&i| h.elements[i].is_leaf() && h.elements[i].covered < 0.0)
        .collect();
    if plain {
        for i in todo {
            h.elements[i].covered = 0.0;
        }
        return;
    }
    let terms: Vec<([Real; ClosureGroup::COUNT], Real, u64, u64)> = {
        let h = &*h;
        todo.par_iter()
            .with_min_len(64)
            .map(|&i| {
                let e = &h.elements[i];
                let r = e.patch as usize;
                let sources = h.initial_sources(r);
                let mut closure = [0.0; ClosureGroup::COUNT];
                for (&q, &group) in sources.iter().zip(h.initial_groups(r)) {
                    let source = &h.elements[q as usize].polygon;
                    closure[group as usize] +=
                        analytic::point_to_polygon(e.centroid, e.normal, source);
                }
                let (covered, rays) = kernel
                    .occluders
                    .covered_fraction(&e.polygon, e.patch, e.normal);
                (closure, covered, sources.len() as u64, rays)
            })
            .collect()
    };
    let (evals, rays) = terms.iter().fold((0, 0), |(e, r), t| (e + t.2, r + t.3));
    kernel.evals.fetch_add(evals, Ordering::Relaxed);
    kernel.rays.fetch_add(rays, Ordering::Relaxed);
    h.cover_rays += rays;
    for (i, (closure, covered, _, _)) in todo.into_iter().zip(terms) {
        h.elements[i].closure = closure;
        h.elements[i].covered = covered;
    }
}

/// Builds the uniform mesh of `classic::elements::uniform` in the arena (every
/// element split while `needs_split`), and returns each leaf's index in the
/// classical element order (patch by patch, depth first, children in order;
/// `u32::MAX` for interior elements).
pub(crate) fn uniform_mesh(h: &mut Hierarchy, needs_split: impl Fn(&Element) -> bool) -> Vec<u32> {
    let mut i = 0;
    while i < h.elements.len() {
        if h.elements[i].is_leaf() && needs_split(&h.elements[i]) {
            h.subdivide(ElementId(i as u32));
        }
        i += 1;
    }
    let mut index = vec![u32::MAX; h.elements.len()];
    let mut next = 0u32;
    let mut stack = Vec::new();
    for r in 0..h.roots {
        stack.push(ElementId(r as u32));
        while let Some(e) = stack.pop() {
            match h.children(e) {
                Some(c) => stack.extend(c.iter().rev()),
                None => {
                    index[e.index()] = next;
                    next += 1;
                }
            }
        }
    }
    index
}

/// The split rule of `classic::elements::uniform`: the longest edge exceeds `edge`.
pub(crate) fn exceeds_edge(e: &Element, edge: Real) -> bool {
    let m = e.polygon.max_edge_length();
    m.is_finite() && m > edge && e.area > 0.0
}

/// What one refinement pass does with a link.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Decision {
    Keep,
    SplitReceiver,
    SplitSource,
}

/// How refinement chooses.
pub(crate) enum Criterion<'a> {
    /// Split while the oracle's error exceeds ε, down to elements of area A_ε.
    Oracle {
        oracle: &'a dyn Oracle,
        eps: Real,
        min_area: Real,
        /// Per patch, the weight of an error in its reflected power
        /// (`surface_weight::patch_error_weights`).
        weights: &'a [Rgb],
    },
    /// Split every link until both ends are at this level.
    Uniform(u32),
    /// Split every link until both ends have no edge longer than this.
    UniformEdge(Real),
}

impl Criterion<'_> {
    #[inline]
    /// The decision on link `l` from `r` (receiver) to `s`.
    fn decide(&self, l: &Link, r: &Element, s: &Element) -> Decision {
        match *self {
            Criterion::Uniform(level) => {
                if r.level < level && (r.area >= s.area || s.level >= level) {
                    Decision::SplitReceiver
                } else if s.level < level {
                    Decision::SplitSource
                } else {
                    Decision::Keep
                }
            }
            Criterion::UniformEdge(edge) => {
                let (rs, ss) = (exceeds_edge(r, edge), exceeds_edge(s, edge));
                if rs && (r.area >= s.area || !ss) {
                    Decision::SplitReceiver
                } else if ss {
                    Decision::SplitSource
                } else {
                    Decision::Keep
                }
            }
            Criterion::Oracle {
                oracle,
                eps,
                min_area,
                weights,
            } => {
                if oracle.error(l, r, s, weights[r.patch as usize]) <= eps {
                    return Decision::Keep;
                }
                // An element is split only if its children keep at least A_ε.
                let r_ok = r.area >= 4.0 * min_area;
                let s_ok = s.area >= 4.0 * min_area;
                // The element the oracle names, by default the larger (HSA91),
                // else whichever still may be.
                let receiver_first = match oracle.split(l, r, s) {
                    Split::Larger => r.area >= s.area,
                    Split::Receiver => true,
                    Split::Source => false,
                };
                if r_ok && (receiver_first || !s_ok) {
                    Decision::SplitReceiver
                } else if s_ok {
                    Decision::SplitSource
                } else {
                    Decision::Keep
                }
            }
        }
    }
}

/// The refinement would exceed a budget.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum OverBudget {
    /// Links it needs, above the link budget.
    Links(u64),
    /// Elements it needs, above [`MAX_ELEMENTS`].
    Elements(u64),
}

/// The most elements a hierarchy may hold (2²⁸): the ray streams of a pair of
/// elements are `a << 32 | b` with bits 60–62 flipped for the leaf-link,
/// value and resample sets, which stay apart only while ids are below 2²⁸.
pub const MAX_ELEMENTS: u64 = 1 << 28;

/// Refines until no link splits. Returns the number of links split. Each pass
/// decides only the links the previous pass made (the others were kept and
/// nothing they depend on has changed). Before a pass changes anything it checks
/// the link budget; on `Err` the hierarchy holds the consistent state of the
/// last completed pass. With `observed`, `observe` sees the regrouped hierarchy
/// after every pass.
pub(crate) fn refine(
    h: &mut Hierarchy,
    kernel: &LinkKernel,
    criterion: &Criterion,
    max_links: u64,
    observed: bool,
    observe: &mut dyn FnMut(&Hierarchy),
) -> Result<u64, OverBudget> {
    let mut total_split = 0u64;
    let mut settled: Vec<Link> = Vec::with_capacity(h.links.len());
    let mut fresh: Vec<Link> = std::mem::take(&mut h.links);
    kernel.progress.stage("refining", 0);
    let mut pass = 0;
    let result = loop {
        // Decide the fresh links against the current state.
        let decisions: Vec<Decision> = {
            let elements = &h.elements;
            fresh
                .par_iter()
                .with_min_len(1024)
                .map(|l| {
                    criterion.decide(
                        l,
                        &elements[l.receiver.index()],
                        &elements[l.source.index()],
                    )
                })
                .collect()
        };
        let split: Vec<u32> = (0..fresh.len() as u32)
            .filter(|&i| decisions[i as usize] != Decision::Keep)
            .collect();
        if split.is_empty() {
            break Ok(total_split);
        }
        pass += 1;
        kernel.progress.advance(1);
        kernel.progress.note(&format!(
            "pass {pass}: {} links, {} to split",
            settled.len() + fresh.len(),
            split.len()
        ));
        // Check the budget before anything changes.
        let needed = (settled.len() + fresh.len() + 3 * split.len()) as u64;
        if needed > max_links {
            break Err(OverBudget::Links(needed));
        }
        let elements = (h.elements.len() + 4 * split.len()) as u64;
        if elements > MAX_ELEMENTS {
            break Err(OverBudget::Elements(elements));
        }
        total_split += split.len() as u64;
        // Subdivide the chosen elements, in link order (deterministic ids).
        for &i in &split {
            let l = fresh[i as usize];
            let e = match decisions[i as usize] {
                Decision::SplitReceiver => l.receiver,
                _ => l.source,
            };
            if h.elements[e.index()].is_leaf() {
                h.subdivide(e);
            }
        }
        // Build the replacement links in parallel, in link order.
        let next: Vec<Link> = {
            let elements = &h.elements;
            let (fresh, decisions) = (&fresh, &decisions);
            split
                .par_iter()
                .with_min_len(16)
                .flat_map_iter(|&i| {
                    let l = fresh[i as usize];
                    let split_receiver = decisions[i as usize] == Decision::SplitReceiver;
                    let c = if split_receiver {
                        elements[l.receiver.index()].first_child.0
                    } else {
                        elements[l.source.index()].first_child.0
                    };
                    (0..4u32).map(move |k| {
                        let child = ElementId(c + k);
                        // Refined links keep the closure group of their input pair.
                        if split_receiver {
                            kernel.link(elements, child, l.source, None, l.group())
                        } else {
                            kernel.link(elements, l.receiver, child, None, l.group())
                        }
                    })
                })
                .collect()
        };
        let first_kept = settled.len();
        settled.extend(
            fresh
                .iter()
                .zip(&decisions)
                .filter(|(_, d)| **d == Decision::Keep)
                .map(|(l, _)| *l),
        );
        kernel.resolve_all(&h.elements, &mut settled[first_kept..]);
        kernel.resample_kept(&h.elements, &mut settled[first_kept..]);
        fresh = next;
        if observed {
            // Observers see every link with its visibility (the same rays it
            // gets when kept: seeds depend only on the pair).
            kernel.resolve_all(&h.elements, &mut fresh);
            let mut all = settled.clone();
            all.extend_from_slice(&fresh);
            h.set_links(all);
            observe(h);
        }
    };
    kernel.resolve_all(&h.elements, &mut fresh);
    if result.is_ok() {
        kernel.resample_kept(&h.elements, &mut fresh);
    }
    settled.extend_from_slice(&fresh);
    h.set_links(settled);
    result
}
