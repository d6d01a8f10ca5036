//! The element quadtree and its links (Hanrahan, Salzman & Aupperle 1991, §3):
//! one root per input polygon, each split 1 → 4, all nodes in one arena
//! addressed by [`ElementId`], the four children of a node consecutive; links
//! in one flat vector grouped by receiver (compressed rows).

use super::cluster_gather::Clusters;
use super::leaf_visibility::LeafLinks;
use crate::geometry::Polygon;
use crate::math::{Real, Rgb, Vec3};
use crate::scene::Scene;
use crate::solution::{Solution, SolvedElement};

/// The index of an element in [`Hierarchy::elements`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ElementId(pub u32);

impl ElementId {
    /// "No element": the parent of a root, the first child of a leaf.
    pub const NONE: ElementId = ElementId(u32::MAX);

    /// The id as an index into the arena.
    #[inline]
    pub fn index(self) -> usize {
        self.0 as usize
    }

    /// True unless this is [`ElementId::NONE`].
    #[inline]
    pub fn is_some(self) -> bool {
        self.0 != u32::MAX
    }
}

/// One node of the quadtree: a part of an input polygon.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Element {
    /// The element's polygon (same plane and winding as its patch).
    pub polygon: Polygon,
    /// The polygon's area centroid.
    pub centroid: Vec3,
    /// The polygon's unit normal.
    pub normal: Vec3,
    /// The polygon's area in scene units².
    pub area: Real,
    /// The input patch it belongs to (also the id of its root).
    pub patch: u32,
    /// The parent ([`ElementId::NONE`] for a root).
    pub parent: ElementId,
    /// The first of four consecutive children ([`ElementId::NONE`] for a leaf).
    pub first_child: ElementId,
    /// Depth below the root (0 for a root).
    pub level: u32,
    /// Outgoing radiosity B in W·m⁻² (at an interior node: the area-weighted
    /// mean of its children's).
    pub radiosity: Rgb,
    /// Irradiance gathered along this element's own links, Σ F·B (W·m⁻²),
    /// before it is pushed down to the leaves: at an interior element without
    /// the links it hands down, at a leaf with the leaf links it gathers
    /// from its ancestors' (`leaf_visibility`).
    pub irradiance: Rgb,
    /// Emitted radiosity E = π·Le in W·m⁻².
    pub emission: Rgb,
    /// Reflectance ρ.
    pub reflectance: Rgb,
    /// Per [`ClosureGroup`]: the unoccluded form factor from the centroid to
    /// the group's input patches that its root is linked to (−1 until a solve
    /// needs it at a leaf).
    pub closure: [Real; ClosureGroup::COUNT],
    /// The fraction of the element's area inside a closed solid (every
    /// direction from it meets a back face): seen by nothing (−1 until a
    /// solve needs it at a leaf).
    pub covered: Real,
    /// The range (max − min) of the leaves' radiosity below this element,
    /// per channel (0 at a leaf): what splitting it as a source would reveal.
    pub radiosity_spread: Rgb,
    /// The least radiosity of the open leaves below this element, per channel
    /// (its own B at a leaf, and where it is wholly covered): what the
    /// dimmest part of it shows, against which the oracle weighs a link's error.
    pub radiosity_min: Rgb,
}

impl Element {
    /// The mean over the element's whole area of a leaf whose open part has
    /// radiosity `b`: its covered part only emits.
    #[inline]
    pub fn area_mean(&self, b: Rgb) -> Rgb {
        let c = self.covered.max(0.0);
        b * (1.0 - c) + self.emission * c
    }

    /// True when the element has no children.
    #[inline]
    pub fn is_leaf(&self) -> bool {
        !self.first_child.is_some()
    }

    fn new(polygon: Polygon, patch: u32, parent: ElementId, level: u32, like: &Element) -> Self {
        Element {
            polygon,
            centroid: polygon.centroid(),
            normal: like.normal,
            area: polygon.area(),
            patch,
            parent,
            first_child: ElementId::NONE,
            level,
            radiosity: like.radiosity,
            irradiance: Rgb::ZERO,
            emission: like.emission,
            reflectance: like.reflectance,
            closure: [-1.0; ClosureGroup::COUNT],
            covered: -1.0,
            radiosity_spread: Rgb::ZERO,
            radiosity_min: like.radiosity,
        }
    }
}

/// A link: the receiver gathers `ff · B_source` into its irradiance (or,
/// when the link is handed down, each leaf below gathers it with its own
/// visibility, `leaf_visibility`).
///
/// 24 bytes: two `u32` ids, two `f32`s, the spread of F in 16 bits
/// ([`Link::f_spread`]), the visibility in 16 bits ([`Link::vis`]), and 32
/// bits of flags (verdict, resampled, closure group) and source weights
/// ([`Link::source_weights`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Link {
    /// The element that gathers.
    pub receiver: ElementId,
    /// The element whose radiosity is gathered.
    pub source: ElementId,
    /// The oracle's estimate of the unoccluded form factor receiver → source
    /// (the larger of the disk approximation and the point value; with
    /// [`Link::f_spread`] and a source smaller than the receiver, at least
    /// the reciprocal value too).
    pub ff_estimate: f32,
    /// The unoccluded form factor receiver → source: exact point-to-polygon
    /// at the receiver's centroid, or (with [`Link::f_spread`]) the mean of
    /// the exact values at its four would-be children's centres.
    pub f: f32,
    /// [`Link::f_spread`]: the upper 16 bits of its `f32` (sign, exponent and
    /// seven mantissa bits), rounded up.
    f_spread: u16,
    /// V in units of 1/65 535 ([`Link::vis`]).
    vis: u16,
    /// Bits 0–1 the verdict, bit 2 resampled, bits 3–4 the closure group,
    /// bit 5 set when the source weights are, bits 8–31 the first three
    /// source weights in units of 1/240 (the fourth is the rest of 240).
    flags: u32,
}

/// The bit of [`Link`]'s flags set once its source weights are.
const WEIGHTED: u32 = 1 << 5;

/// The units of a stored source weight: 1/240. A byte holds 255, but 240 =
/// 16·15 makes the shares of symmetric configurations (halves, quarters,
/// eighths, sixteenths, thirds, fifths) whole numbers instead of ties at
/// x.5, where the rounding would follow the last bits of F and the same
/// scene in millimetres and in metres would read different weights.
const WEIGHT_STEPS: u32 = 240;

/// `x ≥ 0` as the upper 16 bits of its `f32`, rounded up, so that the stored
/// spread is never below the computed one (relative step 2⁻⁷).
fn spread_bits(x: f32) -> u16 {
    let bits = x.max(0.0).to_bits();
    let hi = bits >> 16;
    let up = if bits & 0xFFFF != 0 && hi < 0x7F7F {
        hi + 1
    } else {
        hi
    };
    up as u16
}

/// The steps of a link's stored visibility: V is kept to 1/65 535, 1.5·10⁻⁵,
/// far below the ray estimate's own error (1/k² for k × k rays).
const VIS_STEPS: f32 = 65_535.0;

impl Link {
    /// A link with every field given: the visibility V ∈ [0, 1] (kept to
    /// 1/65 535), what the rays that decided its refinement saw, whether V
    /// has been cast again with rays of its own, and its closure group.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        (receiver, source): (ElementId, ElementId),
        f: f32,
        ff_estimate: f32,
        f_spread: f32,
        vis: f32,
        verdict: Verdict,
        vis_resampled: bool,
        group: ClosureGroup,
    ) -> Link {
        let mut l = Link {
            receiver,
            source,
            ff_estimate,
            f,
            f_spread: spread_bits(f_spread),
            vis: 0,
            flags: 0,
        };
        l.set_vis(vis);
        l.set_verdict(verdict);
        l.set_vis_resampled(vis_resampled);
        l.flags |= (group as u32) << 3;
        l
    }

    /// How much the link's form factor changes over the receiver: the mean of
    /// |F(child centre) − F(centroid)| over the receiver's four would-be
    /// children, or more where the reciprocal value at a smaller source's
    /// centroid or a sample by the receiver's edge nearest the source says
    /// so (0 unless the oracle asks for it). Kept to 2⁻⁷ relative, rounded up.
    #[inline]
    pub fn f_spread(&self) -> f32 {
        f32::from_bits((self.f_spread as u32) << 16)
    }

    /// The share of the link's unoccluded form factor that falls on each of
    /// the source's four children, in units of 1/240 (summing to 240), once
    /// set ([`Link::set_source_weights`]): the gather reads the source's
    /// radiosity as Σ w_k·B_k instead of its mean, so that a coarse source
    /// whose part nearest the receiver is dimmer (a wall by a gap's mouth)
    /// delivers the light of that part.
    #[inline]
    pub fn source_weights(&self) -> Option<[u8; 4]> {
        (self.flags & WEIGHTED != 0).then(|| {
            let w = [
                (self.flags >> 8) as u8,
                (self.flags >> 16) as u8,
                (self.flags >> 24) as u8,
            ];
            let rest = WEIGHT_STEPS - w.iter().map(|&x| x as u32).sum::<u32>().min(WEIGHT_STEPS);
            [w[0], w[1], w[2], rest as u8]
        })
    }

    /// Sets the source weights from shares `w` ≥ 0 (any scale, not all 0),
    /// rounded to 1/240 so that they sum to exactly 240: uniform radiosity
    /// is read back exactly.
    pub fn set_source_weights(&mut self, w: [Real; 4]) {
        let total: Real = w.iter().sum();
        debug_assert!(total > 0.0 && w.iter().all(|&x| x >= 0.0), "weights {w:?}");
        let mut q = [0u32; 4];
        let (mut acc, mut prev) = (0.0, 0u32);
        for k in 0..4 {
            acc += w[k];
            let c = ((acc / total * WEIGHT_STEPS as Real).round() as u32).min(WEIGHT_STEPS);
            q[k] = c.saturating_sub(prev);
            prev = prev.max(c);
        }
        self.flags = (self.flags & 0xFF) | WEIGHTED | q[0] << 8 | q[1] << 16 | q[2] << 24;
    }

    /// The source's radiosity as the link reads it, from the elements'
    /// radiosity `b`: Σ w_k·B_k over the source's children where the
    /// weights are set, else the source's own (its mean).
    #[inline]
    pub fn source_radiosity(&self, elements: &[Element], b: &[Rgb]) -> Rgb {
        let s = self.source.index();
        match self.source_weights() {
            Some(w) => {
                let c = elements[s].first_child.index();
                let mut sum = Rgb::ZERO;
                for k in 0..4 {
                    sum += b[c + k] * w[k] as Real;
                }
                sum / WEIGHT_STEPS as Real
            }
            None => b[s],
        }
    }

    /// The visibility V ∈ [0, 1]: the kernel-weighted unoccluded fraction of
    /// k × k jittered rays, to 1/65 535.
    #[inline]
    pub fn vis(&self) -> f32 {
        self.vis as f32 / VIS_STEPS
    }

    /// Sets V (clamped to [0, 1], rounded to 1/65 535).
    #[inline]
    pub fn set_vis(&mut self, v: f32) {
        self.vis = (v.clamp(0.0, 1.0) * VIS_STEPS).round() as u16;
    }

    /// What the rays that decided the link's refinement saw.
    #[inline]
    pub fn verdict(&self) -> Verdict {
        match self.flags & 0b11 {
            0 => Verdict::Exact,
            1 => Verdict::AllOrNothing,
            2 => Verdict::Partial,
            _ => Verdict::Pending,
        }
    }

    /// Sets the verdict.
    #[inline]
    pub fn set_verdict(&mut self, v: Verdict) {
        self.flags = (self.flags & !0b11) | v as u32;
    }

    /// True once V has been cast again, with rays of its own, after the
    /// oracle first kept the link: the rays that decide a link's refinement
    /// never also give its value, which would bias kept links towards
    /// all-visible or all-hidden.
    #[inline]
    pub fn vis_resampled(&self) -> bool {
        self.flags & 0b100 != 0
    }

    /// Sets whether V has been cast again.
    #[inline]
    pub fn set_vis_resampled(&mut self, yes: bool) {
        self.flags = (self.flags & !0b100) | (u32::from(yes) << 2);
    }

    /// Which leaf closure the link's form factor belongs to.
    #[inline]
    pub fn group(&self) -> ClosureGroup {
        match (self.flags >> 3) & 0b11 {
            0 => ClosureGroup::Far,
            1 => ClosureGroup::Touching,
            2 => ClosureGroup::Emitter,
            _ => ClosureGroup::Cluster,
        }
    }
}

/// The groups of links whose form factors the leaf closure scales apart
/// (each to the leaf's own unoccluded form factor to the group's patches),
/// so that a leaf short of F towards one kind of source is not filled with
/// the radiance of another.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum ClosureGroup {
    /// Sources whose patch neither touches the receiver's nor emits.
    Far,
    /// Sources whose patch touches the receiver's (closer than 10⁻³ of the
    /// smaller one's longest edge): F is singular along the contact.
    Touching,
    /// Sources whose patch emits (and does not touch the receiver's): the
    /// brightest, whose radiance must not fill other sources' deficits.
    Emitter,
    /// What the cluster links deliver (`cluster_gather`): not closed, since
    /// a leaf's exact form factor to a cluster's patches would cost one
    /// evaluation per patch.
    Cluster,
}

impl ClosureGroup {
    /// The number of groups.
    pub const COUNT: usize = 4;
}

/// The visibility verdict a link's oracle reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Verdict {
    /// V is known exactly: no polygon can block the pair (shaft culling, no
    /// ray cast), or they do not face each other.
    Exact,
    /// Every ray passed, or every ray was blocked.
    AllOrNothing,
    /// Some rays passed and some were blocked.
    Partial,
    /// No ray cast yet (lazy visibility; `vis` is 0 until then).
    Pending,
}

impl Verdict {
    /// The verdict of visibility `v` from `rays` rays (none: shaft culling
    /// found nothing that can block the pair).
    pub fn of(v: Real, rays: u64) -> Verdict {
        if rays == 0 {
            Verdict::Exact
        } else if v > 0.0 && v < 1.0 {
            Verdict::Partial
        } else {
            Verdict::AllOrNothing
        }
    }
}

impl Link {
    /// The transport coefficient F·V: [`Link::f`] times the visibility.
    #[inline]
    pub fn fv(&self) -> f32 {
        self.f * self.vis()
    }
}

/// The quadtree arena and its links.
#[derive(Clone, Debug, PartialEq)]
pub struct Hierarchy {
    pub(crate) elements: Vec<Element>,
    pub(crate) roots: usize,
    /// Links grouped by receiver: those of element e are
    /// `links[link_start[e]..link_start[e + 1]]`.
    pub(crate) links: Vec<Link>,
    pub(crate) link_start: Vec<u32>,
    /// The patches each root was initially linked to (as a receiver):
    /// `initial_sources[initial_start[r]..initial_start[r + 1]]`.
    pub(crate) initial_sources: Vec<u32>,
    pub(crate) initial_start: Vec<u32>,
    /// Parallel to `initial_sources`: the closure group of each.
    pub(crate) initial_group: Vec<ClosureGroup>,
    /// Rays cast by the leaves' covered tests (part of the run's rays).
    pub(crate) cover_rays: u64,
    /// Rays cast for the leaf links (part of the run's rays).
    pub(crate) leaf_rays: u64,
    /// On a uniform mesh, each leaf's index in the classical element order.
    pub(crate) classic_index: Option<Vec<u32>>,
    /// The interior elements' uncertain links, gathered at their leaves with
    /// each leaf's own visibility (`leaf_visibility`); inactive until a
    /// solve casts them.
    pub(crate) leaf_links: LeafLinks,
    /// With clustering: the cluster tree over the patches and its links.
    pub(crate) clusters: Option<Box<Clusters>>,
}

impl Hierarchy {
    /// One leaf root per patch, no links; B starts at the emission.
    pub fn roots_of(scene: &Scene) -> Hierarchy {
        let elements: Vec<Element> = scene
            .patches
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let e = scene.emitted_radiosity(i);
                Element {
                    polygon: p.polygon,
                    centroid: p.polygon.centroid(),
                    normal: p.polygon.normal(),
                    area: p.polygon.area(),
                    patch: i as u32,
                    parent: ElementId::NONE,
                    first_child: ElementId::NONE,
                    level: 0,
                    radiosity: e,
                    irradiance: Rgb::ZERO,
                    emission: e,
                    reflectance: scene.reflectance(i),
                    closure: [-1.0; ClosureGroup::COUNT],
                    covered: -1.0,
                    radiosity_spread: Rgb::ZERO,
                    radiosity_min: e,
                }
            })
            .collect();
        let n = elements.len();
        Hierarchy {
            elements,
            roots: n,
            links: Vec::new(),
            link_start: vec![0; n + 1],
            initial_sources: Vec::new(),
            initial_start: vec![0; n + 1],
            initial_group: Vec::new(),
            cover_rays: 0,
            leaf_rays: 0,
            classic_index: None,
            leaf_links: LeafLinks::default(),
            clusters: None,
        }
    }

    /// All elements, roots first (root i is patch i).
    pub fn elements(&self) -> &[Element] {
        &self.elements
    }

    /// Element `id`.
    #[inline]
    pub fn element(&self, id: ElementId) -> &Element {
        &self.elements[id.index()]
    }

    /// The number of roots (input patches).
    pub fn roots(&self) -> usize {
        self.roots
    }

    /// All links, grouped by receiver in element order.
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// The links that element `id` receives.
    #[inline]
    pub fn links_of(&self, id: ElementId) -> &[Link] {
        let i = id.index();
        &self.links[self.link_start[i] as usize..self.link_start[i + 1] as usize]
    }

    /// The four children of `id`, or `None` for a leaf.
    #[inline]
    pub fn children(&self, id: ElementId) -> Option<[ElementId; 4]> {
        let c = self.elements[id.index()].first_child;
        c.is_some()
            .then(|| [0, 1, 2, 3].map(|k| ElementId(c.0 + k)))
    }

    /// The leaves, in element order.
    pub fn leaves(&self) -> impl Iterator<Item = ElementId> + '_ {
        self.elements
            .iter()
            .enumerate()
            .filter(|(_, e)| e.is_leaf())
            .map(|(i, _)| ElementId(i as u32))
    }

    /// The rays the leaves' covered tests cast ([`Element::covered`]), part
    /// of the run's `rays`.
    pub fn cover_rays(&self) -> u64 {
        self.cover_rays
    }

    /// Bytes per leaf link (link index, form factor, visibility).
    pub const LEAF_LINK_BYTES: usize = std::mem::size_of::<super::leaf_visibility::LeafLink>();

    /// The rays cast for the leaf links (`leaf_visibility`), part of the
    /// run's `rays`.
    pub fn leaf_rays(&self) -> u64 {
        self.leaf_rays
    }

    /// The leaf links: (leaf, link index, F, V̂), grouped by leaf; F is the
    /// unoccluded form factor from the leaf's centroid to the link's source,
    /// V̂ the visibility where the leaf's estimate settled times the leaf's
    /// open fraction over that element's. Empty until a solve casts them.
    pub fn leaf_links(&self) -> impl Iterator<Item = (ElementId, u32, f32, f32)> + '_ {
        (0..self.elements.len()).flat_map(move |e| {
            self.leaf_links
                .of(e)
                .iter()
                .map(move |l| (ElementId(e as u32), l.link, l.f, l.vis))
        })
    }

    /// True when the leaves below link `i`'s receiver gather it instead of
    /// the receiver (`leaf_visibility`).
    pub fn handed_down(&self, i: usize) -> bool {
        self.leaf_links.handed_down.get(i).copied().unwrap_or(false)
    }

    /// The element links whose gather reaches element `e`: those of `e` and
    /// of each of its ancestors that are not handed down to leaf links, each
    /// with the element holding it (nearest first).
    pub(crate) fn links_along_path(&self, e: usize) -> impl Iterator<Item = (usize, &Link)> + '_ {
        std::iter::successors(Some(e), |&at| {
            let parent = self.elements[at].parent;
            parent.is_some().then(|| parent.index())
        })
        .flat_map(move |at| {
            let lo = self.link_start[at] as usize;
            self.links[lo..self.link_start[at + 1] as usize]
                .iter()
                .enumerate()
                .filter(move |(i, _)| !self.handed_down(lo + i))
                .map(move |(_, l)| (at, l))
        })
    }

    /// Per element: its open area, the part not inside a closed solid
    /// ([`Element::covered`]), summed from its leaves (children come after
    /// their parent in the arena, so one backward pass does it).
    pub(crate) fn open_areas(&self) -> Vec<Real> {
        let mut open = vec![0.0; self.elements.len()];
        for i in (0..self.elements.len()).rev() {
            let e = &self.elements[i];
            open[i] = if e.is_leaf() {
                e.area * (1.0 - e.covered.max(0.0))
            } else {
                let c = e.first_child.index();
                open[c..c + 4].iter().sum()
            };
        }
        open
    }

    /// The number of leaves.
    pub fn leaf_count(&self) -> usize {
        self.elements.iter().filter(|e| e.is_leaf()).count()
    }

    /// The patches root `r` was initially linked to, as a receiver.
    pub fn initial_sources(&self, r: usize) -> &[u32] {
        &self.initial_sources[self.initial_start[r] as usize..self.initial_start[r + 1] as usize]
    }

    /// The closure groups of the links of [`Hierarchy::initial_sources`]`(r)`.
    pub(crate) fn initial_groups(&self, r: usize) -> &[ClosureGroup] {
        &self.initial_group[self.initial_start[r] as usize..self.initial_start[r + 1] as usize]
    }

    /// The cluster tree and its links, when the hierarchy was clustered.
    pub fn clusters(&self) -> Option<&Clusters> {
        self.clusters.as_deref()
    }

    /// The bytes one link takes.
    pub const fn link_bytes() -> usize {
        std::mem::size_of::<Link>()
    }

    /// The leaves with their radiosity, the plain result other stages consume.
    pub fn solution(&self) -> Solution {
        Solution {
            elements: self
                .elements
                .iter()
                .filter(|e| e.is_leaf())
                .map(|e| SolvedElement {
                    polygon: e.polygon,
                    patch: e.patch,
                    radiosity: e.area_mean(e.radiosity),
                })
                .collect(),
        }
    }

    /// Splits leaf `id` into four children appended to the arena; returns the first.
    /// Children start with the parent's radiosity.
    pub(crate) fn subdivide(&mut self, id: ElementId) -> ElementId {
        let parent = self.elements[id.index()];
        debug_assert!(parent.is_leaf());
        let first = ElementId(self.elements.len() as u32);
        for poly in parent.polygon.split4() {
            self.elements.push(Element::new(
                poly,
                parent.patch,
                id,
                parent.level + 1,
                &parent,
            ));
        }
        self.elements[id.index()].first_child = first;
        first
    }

    /// Replaces the links by `links`, grouping them by receiver (a stable
    /// counting sort: within a receiver, the given order is kept).
    pub(crate) fn set_links(&mut self, links: Vec<Link>) {
        let n = self.elements.len();
        let mut start = vec![0u32; n + 1];
        for l in &links {
            start[l.receiver.index() + 1] += 1;
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let mut next = start.clone();
        let mut sorted = vec![
            Link::new(
                (ElementId::NONE, ElementId::NONE),
                0.0,
                0.0,
                0.0,
                0.0,
                Verdict::Pending,
                false,
                ClosureGroup::Far,
            );
            links.len()
        ];
        for l in links {
            let slot = &mut next[l.receiver.index()];
            sorted[*slot as usize] = l;
            *slot += 1;
        }
        self.links = sorted;
        self.link_start = start;
    }

    /// The root-to-leaf order of each tree: `(order, start)` with the elements of
    /// root r at `order[start[r]..start[r + 1]]`, every parent before its children.
    pub(crate) fn tree_order(&self) -> (Vec<u32>, Vec<u32>) {
        let mut order = Vec::with_capacity(self.elements.len());
        let mut start = Vec::with_capacity(self.roots + 1);
        for r in 0..self.roots {
            start.push(order.len() as u32);
            let head = order.len();
            order.push(r as u32);
            let mut i = head;
            while i < order.len() {
                let c = self.elements[order[i] as usize].first_child;
                if c.is_some() {
                    order.extend(c.0..c.0 + 4);
                }
                i += 1;
            }
        }
        start.push(order.len() as u32);
        (order, start)
    }

    /// Checks the structure and panics, naming the element or link, when it is broken:
    /// ids in range; children consecutive, of the same patch, one level down, tiling
    /// their parent's area; links grouped by receiver with both ends in range; and,
    /// on every leaf, the sources linked to it or its ancestors tile each input
    /// patch its root was initially linked to exactly once (same count, same area).
    pub fn assert_well_formed(&self) {
        if let Some(c) = &self.clusters {
            c.assert_partition();
        }
        let n = self.elements.len();
        assert!(self.roots <= n, "{} roots but {n} elements", self.roots);
        assert_eq!(self.link_start.len(), n + 1, "link_start length");
        assert_eq!(
            self.initial_start.len(),
            self.roots + 1,
            "initial_start length"
        );
        // Tolerance for sums of areas: relative round-off of a few additions.
        let area_tol = 1e-9;
        for (i, e) in self.elements.iter().enumerate() {
            assert!(
                e.area > 0.0 && e.area.is_finite(),
                "element {i} has area {}",
                e.area
            );
            if i < self.roots {
                assert!(!e.parent.is_some(), "root {i} has a parent");
                assert_eq!(e.patch as usize, i, "root {i} belongs to patch {}", e.patch);
            } else {
                assert!(e.parent.index() < i, "element {i}: parent {:?}", e.parent);
                let p = &self.elements[e.parent.index()];
                let first = p.first_child.index();
                assert!(
                    (first..first + 4).contains(&i),
                    "element {i} is not among its parent's children"
                );
            }
            if let Some(children) = self.children(ElementId(i as u32)) {
                assert!(
                    children[3].index() < n && children[0].index() > i,
                    "element {i}: children {children:?} out of range ({n} elements)"
                );
                let mut sum = 0.0;
                for c in children {
                    let ce = &self.elements[c.index()];
                    assert_eq!(ce.parent.index(), i, "child {c:?} of {i}: wrong parent");
                    assert_eq!(ce.patch, e.patch, "child {c:?} of {i}: wrong patch");
                    assert_eq!(ce.level, e.level + 1, "child {c:?} of {i}: wrong level");
                    assert!(
                        e.polygon
                            .contains_in_plane(ce.centroid, 1e-9 * e.polygon.max_edge_length()),
                        "child {c:?} lies outside its parent {i}"
                    );
                    sum += ce.area;
                }
                assert!(
                    (sum - e.area).abs() <= area_tol * e.area,
                    "children of {i} cover {sum}, parent {}",
                    e.area
                );
            }
        }
        assert_eq!(
            self.link_start[n] as usize,
            self.links.len(),
            "link_start ends at {} for {} links",
            self.link_start[n],
            self.links.len()
        );
        for i in 0..n {
            let (a, b) = (self.link_start[i], self.link_start[i + 1]);
            assert!(a <= b, "link_start not monotone at {i}");
            for (k, l) in self.links[a as usize..b as usize].iter().enumerate() {
                assert_eq!(l.receiver.index(), i, "link {} misfiled", a as usize + k);
                assert!(
                    l.source.index() < n,
                    "link {}: source {:?}",
                    a as usize + k,
                    l.source
                );
                assert_ne!(
                    self.elements[l.source.index()].patch,
                    self.elements[i].patch,
                    "link {} joins a patch to itself",
                    a as usize + k
                );
                assert!(
                    l.verdict() != Verdict::Pending
                        && l.f_spread().is_finite()
                        && l.f_spread() >= 0.0,
                    "link {}: verdict {:?}, spread {}",
                    a as usize + k,
                    l.verdict(),
                    l.f_spread()
                );
                assert!(
                    l.source_weights().is_none() || !self.elements[l.source.index()].is_leaf(),
                    "link {}: source weights on a leaf source",
                    a as usize + k
                );
                assert!(
                    l.fv().is_finite() && l.fv() >= 0.0 && (0.0..=1.0).contains(&l.vis()),
                    "link {}: ff {} vis {}",
                    a as usize + k,
                    l.fv(),
                    l.vis()
                );
            }
        }
        // The gathered sources of every leaf tile each initially linked patch once.
        let mut per_patch: Vec<(u32, Real)> = Vec::new();
        for leaf in self.leaves() {
            per_patch.clear();
            let mut e = leaf;
            while e.is_some() {
                for l in self.links_of(e) {
                    let s = &self.elements[l.source.index()];
                    per_patch.push((s.patch, s.area));
                }
                e = self.elements[e.index()].parent;
            }
            per_patch.sort_by_key(|a| a.0);
            let mut groups = 0;
            let mut k = 0;
            while k < per_patch.len() {
                let patch = per_patch[k].0;
                let mut sum = 0.0;
                while k < per_patch.len() && per_patch[k].0 == patch {
                    sum += per_patch[k].1;
                    k += 1;
                }
                let want = self.elements[patch as usize].area;
                assert!(
                    (sum - want).abs() <= area_tol * want,
                    "leaf {leaf:?} gathers {sum} of patch {patch}'s area {want}"
                );
                groups += 1;
            }
            let root = self.elements[leaf.index()].patch as usize;
            let linked = self.initial_start[root + 1] - self.initial_start[root];
            assert_eq!(
                groups, linked,
                "leaf {leaf:?} gathers from {groups} patches, its root was linked to {linked}"
            );
        }
    }
}
