//! Cluster links and their refinement (Smits, Arvo & Greenberg 1994; Sillion
//! 1995): refinement starts from one self-link on the root cluster and splits
//! links until each carries light between two clusters (or a cluster and a
//! patch) within ε, or joins two patches, which become an input pair of the
//! element hierarchy ([`refine::link_root_pairs`](super::refine)).
//!
//! A link joins two nodes a and b both ways (an unordered pair, decided once
//! for both directions, so that no patch pair is ever served twice). Its
//! transport is a point estimate between the nodes' centres: a receiving
//! patch j under a gathers
//!
//!   E_j = V · P_b(−d) / (π r²) · max(0, n_j · d) · B̄_b,
//!
//! with d the unit direction from a's centre to b's, r the distance,
//! P_b(−d) = Σ_i A_i max(0, −n_i · d) the projected area of b's patches
//! towards a, and B̄_b the area-weighted mean radiosity of b's patches. So a
//! cluster pushes its irradiance to each member by that member's own
//! orientation. V is the visible fraction of k × k segments between points
//! on the two nodes' patches, each patch drawn in proportion to its projected
//! area and each segment weighted by the kernel cos θ cos θ′ / r², as for
//! element links.
//!
//! The error the oracle reads: a link is read only between well-separated
//! spheres (radii ρ_a + ρ_b at most [`SEPARATION`] times the distance);
//! then ΔK, how much the unoccluded transport K = P_a P_b /(π r²) changes
//! when either end is replaced by its children at their own centres, stands
//! for the point estimate's error, as an element link's spread over its
//! would-be children does for `bf-delta`. The oracle weighs the power a
//! split would move, ΔK's share plus the visibility's and the source's
//! radiosity range's, as `bf-delta` weighs an element link's terms.

use super::cluster::{ClusterTree, Node};
use super::element::{Hierarchy, Verdict};
use super::oracle::{OracleKind, SURFACE_EPS_RATIO, VERDICT_UNCERTAINTY_RAYS};
use super::visibility::Occluders;
use crate::geometry::sampling::PolygonWarp;
use crate::geometry::{Polygon, Rng};
use crate::math::{PI, Real, Rgb, Vec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// A link between two nodes, both ways.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClusterLink {
    /// One end.
    pub a: Node,
    /// The other end (equal to `a` for a self-link, which is always split).
    pub b: Node,
    /// P_a(d): the projected area of a's patches towards b (scene units²).
    pub proj_a: f32,
    /// P_b(−d): the projected area of b's patches towards a.
    pub proj_b: f32,
    /// The distance between the nodes' centres.
    pub dist: f32,
    /// The unit direction from a's centre to b's.
    pub dir: [f32; 3],
    /// ΔK: how far the unoccluded transport K = P_a P_b / (π r²) moves when
    /// either end is replaced by its children, each with its own centre
    /// (the larger of the two; 0 when both ends are patches).
    pub k_spread: f32,
    /// The visible fraction V of the link's segments.
    pub vis: f32,
    /// What those segments saw ([`Verdict::Pending`] for a link never cast,
    /// which is always split).
    pub verdict: Verdict,
}

impl ClusterLink {
    /// The direction from a to b.
    #[inline]
    pub fn direction(&self) -> Vec3 {
        Vec3::new(
            self.dir[0] as Real,
            self.dir[1] as Real,
            self.dir[2] as Real,
        )
    }
}

/// Reused buffers of [`ClusterKernel::link`]: the cumulative projected-area
/// weights of each end's patches, and one for ΔK's projections.
pub(crate) type Scratch = (Vec<Real>, Vec<Real>, Vec<Real>);

/// Salt of the cluster links' ray streams, apart from the element links'.
const CLUSTER_SEED_SALT: u64 = 0xC1A5_7E12_0000_0000;

/// Cluster links cast (RAY_FACTOR·k)² segments: a cluster's visibility is
/// the mean over many patches, which k × k segments for one element pair
/// resolve too coarsely.
pub const RAY_FACTOR: usize = 2;

/// The largest ratio s = (ρ_a + ρ_b)/r of a link's radii sum to its length
/// at which the link is read at all (the multipole rule of well-separated
/// spheres): closer, the point kernel 1/r² varies by more than
/// ((1 + s)/(1 − s))² ≈ 4× over the pair, more than ΔK from one split
/// measures. Chosen between 1/2 and 0.35 on the closed form of a furnace
/// cut into 384 patches (`tests/clustering.rs`): the cluster links' total
/// form factor is 2.5 % short of the exact one at 1/2 and 0.9 % at 0.35.
pub const SEPARATION: Real = 0.35;

/// True when spheres of radii summing to `radii` at distance `dist` are well separated.
#[inline]
fn separated(radii: Real, dist: Real) -> bool {
    radii <= SEPARATION * dist
}

/// Per node (patch or cluster), the radiosity the oracle reads.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct NodeState {
    /// Area-weighted mean radiosity of the node's patches.
    pub mean: Rgb,
    /// The least and largest leaf radiosity under the node.
    pub lo: Rgb,
    /// See `lo`.
    pub hi: Rgb,
    /// Per channel, the area-weighted mean over the node's patches of ρ_p·G_p,
    /// each one's reflectance times the weight of an error in its reflected
    /// power (`surface_weight::patch_error_weights`): the weight of power
    /// arriving at the node, if it lands by area.
    pub weight: Rgb,
    /// The node's area.
    pub area: Real,
}

/// The radiosity of every node (by [`Node::slot`]) from the roots' current
/// solution, with `weights` per patch (`surface_weight::patch_error_weights`).
pub(crate) fn node_states(tree: &ClusterTree, h: &Hierarchy, weights: &[Rgb]) -> Vec<NodeState> {
    let n = tree.patches();
    let mut s = vec![NodeState::default(); n + tree.clusters.len()];
    for (p, st) in s.iter_mut().enumerate().take(n) {
        let e = &h.elements[p];
        *st = NodeState {
            mean: e.radiosity,
            lo: e.radiosity_min,
            hi: e.radiosity_min + e.radiosity_spread,
            weight: e.reflectance * weights[p],
            area: e.area,
        };
    }
    // Children after parents: the clusters in reverse.
    for c in (0..tree.clusters.len()).rev() {
        let cl = &tree.clusters[c];
        let mut st = NodeState {
            lo: Rgb([Real::INFINITY; 3]),
            hi: Rgb([Real::NEG_INFINITY; 3]),
            area: cl.area,
            ..NodeState::default()
        };
        for &child in tree.children(c) {
            let k = &s[child.slot(n)];
            st.mean += k.mean * k.area;
            st.lo = st.lo.min(k.lo);
            st.hi = st.hi.max(k.hi);
            st.weight += k.weight * k.area;
        }
        if cl.area > 0.0 {
            st.mean = st.mean / cl.area;
            st.weight = st.weight / cl.area;
        }
        s[n + c] = st;
    }
    s
}

/// What the cluster links need of the scene.
pub(crate) struct ClusterKernel<'a> {
    /// The cluster tree.
    pub tree: &'a ClusterTree,
    /// The input patches' polygons, normals and areas.
    pub polygons: &'a [Polygon],
    /// See `polygons`.
    pub normals: &'a [Vec3],
    /// See `polygons`.
    pub areas: &'a [Real],
    /// Rays through the scene.
    pub occluders: &'a Occluders,
    /// k: links cast (RAY_FACTOR·k)² segments.
    pub samples: usize,
    /// The seed of every ray set.
    pub seed: u64,
    /// Rays so far.
    pub rays: &'a AtomicU64,
}

impl ClusterKernel<'_> {
    /// The projected area of `node`'s patches towards `d`, and their
    /// cumulative weights into `cdf` (cleared first).
    fn projected(&self, node: Node, d: Vec3, cdf: &mut Vec<Real>) -> Real {
        cdf.clear();
        let mut sum = 0.0;
        for &p in self.tree.patches_of(node) {
            let p = p as usize;
            sum += self.areas[p] * self.normals[p].dot(d).max(0.0);
            cdf.push(sum);
        }
        sum
    }

    /// The unoccluded transport P_x(d) P_y(−d) / (π r²) between the centres of `x` and `y`.
    fn transport(&self, x: Node, y: Node, cdf: &mut Vec<Real>) -> Real {
        let d = self.tree.sphere(y).0 - self.tree.sphere(x).0;
        let r2 = d.length_squared();
        if r2 <= 0.0 {
            return 0.0;
        }
        let d = d / r2.sqrt();
        self.projected(x, d, cdf) * self.projected(y, -d, cdf) / (PI * r2)
    }

    /// ΔK of the link x ↔ y whose transport is `k`: the largest change of
    /// K when x, or y, is replaced by its children (a patch is not).
    fn transport_spread(&self, (x, y): (Node, Node), k: Real, cdf: &mut Vec<Real>) -> Real {
        let mut spread: Real = 0.0;
        for (split, other) in [(x, y), (y, x)] {
            if let Some(c) = split.as_cluster() {
                let sum: Real = self
                    .tree
                    .children(c)
                    .iter()
                    .map(|&child| self.transport(child, other, cdf))
                    .sum();
                spread = spread.max((sum - k).abs());
            }
        }
        spread
    }

    /// The link between `a` and `b`, with its visibility and ΔK when the
    /// nodes are well apart (a link whose spheres come closer than
    /// [`SEPARATION`] is split unread).
    /// `scratch` holds the two ends' cumulative weights and ΔK's.
    pub fn link(&self, a: Node, b: Node, scratch: &mut Scratch) -> ClusterLink {
        let (ca, ra) = self.tree.sphere(a);
        let (cb, rb) = self.tree.sphere(b);
        let d = cb - ca;
        let dist = d.length();
        let dir = if dist > 0.0 { d / dist } else { Vec3::Z };
        let mut link = ClusterLink {
            a,
            b,
            proj_a: 0.0,
            proj_b: 0.0,
            dist: dist as f32,
            dir: [dir.x as f32, dir.y as f32, dir.z as f32],
            k_spread: 0.0,
            vis: 0.0,
            verdict: Verdict::Pending,
        };
        if a == b || !separated(ra + rb, dist) {
            return link;
        }
        let (cdf_a, cdf_b, spare) = scratch;
        let pa = self.projected(a, dir, cdf_a);
        let pb = self.projected(b, -dir, cdf_b);
        link.proj_a = pa as f32;
        link.proj_b = pb as f32;
        let k = pa * pb / (PI * dist * dist);
        let spread = self.transport_spread((a, b), k, spare);
        link.k_spread = spread as f32;
        // Where either end faces away at the centres, K = 0 and the link
        // carries nothing; V is taken as 1 so that ΔK counts in full.
        let (v, verdict) = if pa > 0.0 && pb > 0.0 {
            self.visibility((a, b), (cdf_a, cdf_b))
        } else {
            (1.0, Verdict::Exact)
        };
        link.vis = v as f32;
        link.verdict = verdict;
        link
    }

    /// V between `a` and `b` by (RAY_FACTOR·k)² kernel-weighted segments,
    /// each end a point on a patch drawn by the cumulative weights `cdf`.
    fn visibility(
        &self,
        (a, b): (Node, Node),
        (cdf_a, cdf_b): (&[Real], &[Real]),
    ) -> (Real, Verdict) {
        let n = self.tree.patches() as u64;
        let stream = ((a.slot(n as usize) as u64) << 32) | b.slot(n as usize) as u64;
        let mut rng = Rng::with_stream(self.seed ^ CLUSTER_SEED_SALT, stream);
        let k = (RAY_FACTOR * self.samples).max(1);
        let count = k * k;
        let (members_a, members_b) = (self.tree.patches_of(a), self.tree.patches_of(b));
        let pick = |cdf: &[Real], members: &[u32], u: Real| -> usize {
            let total = *cdf.last().expect("a node has a patch");
            let x = u * total;
            let i = cdf.partition_point(|&c| c <= x).min(members.len() - 1);
            members[i] as usize
        };
        let (mut seen, mut weight) = (0.0, 0.0);
        let (mut seen_all, mut rays) = (0u64, 0u64);
        for s in 0..count {
            // The patch choice stratified on a, random on b.
            let i = pick(
                cdf_a,
                members_a,
                (s as Real + rng.next_real()) / count as Real,
            );
            let j = pick(cdf_b, members_b, rng.next_real());
            let p = PolygonWarp::new(&self.polygons[i]).at(rng.next_real(), rng.next_real());
            let q = PolygonWarp::new(&self.polygons[j]).at(rng.next_real(), rng.next_real());
            let d = q.point - p.point;
            let r2 = d.length_squared();
            let (ci, cj) = (self.normals[i].dot(d), -self.normals[j].dot(d));
            rays += 1;
            let open = !self
                .occluders
                .occluded(p.point, q.point, [i as u32, j as u32]);
            seen_all += open as u64;
            if ci > 0.0 && cj > 0.0 && r2 > 0.0 {
                let w = p.weight * q.weight * ci * cj / (r2 * r2);
                weight += w;
                if open {
                    seen += w;
                }
            }
        }
        self.rays.fetch_add(rays, Ordering::Relaxed);
        let v = if weight > 0.0 {
            seen / weight
        } else {
            seen_all as Real / rays as Real
        };
        (v, Verdict::of(v, rays))
    }
}

/// How cluster links are judged: the oracle's kind and ε, and the scene's
/// emitted power per channel.
pub(crate) struct ClusterCriterion {
    /// The element oracle whose units ε is in.
    pub oracle: OracleKind,
    /// The threshold.
    pub eps: Real,
    /// 1 / the emitted power per channel (0 for a dark channel).
    pub inv_power: Rgb,
    /// The visibility error of an all-or-nothing verdict.
    pub verdict_err: Real,
    /// The segments each link casts.
    pub rays: Real,
}

impl ClusterCriterion {
    /// The criterion of `oracle` at `eps` in a scene emitting `power`, with k
    /// for the links' rays.
    pub fn new(oracle: OracleKind, eps: Real, power: Rgb, samples: usize) -> Self {
        let k = (RAY_FACTOR * samples).max(1) as Real;
        ClusterCriterion {
            oracle,
            eps,
            inv_power: Rgb(power.0.map(|p| if p > 0.0 { 1.0 / p } else { 0.0 })),
            verdict_err: VERDICT_UNCERTAINTY_RAYS / (k * k),
            rays: k * k,
        }
    }

    /// The link's error, in ε's units: for `ff` the larger form factor
    /// (K + ΔK)/min(A_a, A_b); for the others, the largest over both
    /// directions and the channels of the power a split would move,
    /// B_s·(ΔK·V + K·V_err) + ΔB_s·K·V, over the emitted power, and times
    /// the receiver's weight ([`NodeState::weight`], ρ·G by area) over
    /// [`SURFACE_EPS_RATIO`], as `bf-delta` weighs an element link. Infinite for a link that must split
    /// (a self-link, spheres not [`SEPARATION`] apart).
    pub fn error(&self, l: &ClusterLink, tree: &ClusterTree, states: &[NodeState]) -> Real {
        if l.a == l.b || l.verdict == Verdict::Pending {
            return Real::INFINITY;
        }
        let n = tree.patches();
        let (sa, sb) = (&states[l.a.slot(n)], &states[l.b.slot(n)]);
        let r = l.dist as Real;
        let k = l.proj_a as Real * l.proj_b as Real / (PI * r * r);
        let dk = l.k_spread as Real;
        if self.oracle == OracleKind::Ff {
            return (k + dk) / sa.area.min(sb.area);
        }
        let v = l.vis as Real;
        let v_err = match l.verdict {
            Verdict::Exact | Verdict::Pending => 0.0,
            Verdict::AllOrNothing => self.verdict_err,
            // A cluster's V is a mean over many patch pairs, partial as a
            // rule: its error is the estimate's standard error, not a
            // shadow boundary to resolve (as a partial element link's is).
            Verdict::Partial => (v * (1.0 - v) / self.rays).sqrt(),
        };
        let geo = dk * v + k * v_err;
        let mut worst: Real = 0.0;
        for (recv, src) in [(sa, sb), (sb, sa)] {
            let moved = src.mean * geo + (src.hi - src.lo).max(Rgb::ZERO) * (k * v);
            for c in 0..3 {
                worst = worst.max(moved.0[c] * self.inv_power.0[c]);
                worst = worst.max(moved.0[c] * recv.weight.0[c] / SURFACE_EPS_RATIO);
            }
        }
        worst
    }
}

/// What refinement does with a cluster link.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Decision {
    Keep,
    /// Split a self-link into its children's pairs and self-links.
    SplitSelf,
    SplitA,
    SplitB,
}

/// The end to split of a link that must split: the one with the larger
/// sphere, unless it is a patch (patches split in the element hierarchy).
fn decide(l: &ClusterLink, tree: &ClusterTree, err: Real, eps: Real) -> Decision {
    if l.a == l.b {
        return Decision::SplitSelf;
    }
    if err <= eps {
        return Decision::Keep;
    }
    let (_, ra) = tree.sphere(l.a);
    let (_, rb) = tree.sphere(l.b);
    let a_cluster = l.a.as_cluster().is_some();
    let b_cluster = l.b.as_cluster().is_some();
    if a_cluster && (ra >= rb || !b_cluster) {
        Decision::SplitA
    } else {
        Decision::SplitB
    }
}

/// What a round of cluster refinement made.
pub(crate) struct ClusterRefinement {
    /// The links kept.
    pub links: Vec<ClusterLink>,
    /// New input pairs (i < j), sorted: pairs of patches the links reached.
    pub pairs: Vec<(u32, u32)>,
    /// Links split.
    pub split: u64,
}

/// Refines `links` against `criterion` with the nodes' current radiosity,
/// in level-synchronous passes (decide in parallel, build the children's
/// links in parallel in order), so that the result is the same bits on any
/// number of threads. Fails with the links needed when they exceed `max_links`.
pub(crate) fn refine(
    links: Vec<ClusterLink>,
    kernel: &ClusterKernel,
    criterion: &ClusterCriterion,
    states: &[NodeState],
    max_links: u64,
) -> Result<ClusterRefinement, u64> {
    let tree = kernel.tree;
    let mut kept = Vec::with_capacity(links.len());
    let mut pairs = Vec::new();
    let mut fresh = links;
    let mut split = 0u64;
    while !fresh.is_empty() {
        let decisions: Vec<Decision> = fresh
            .par_iter()
            .with_min_len(64)
            .map(|l| decide(l, tree, criterion.error(l, tree, states), criterion.eps))
            .collect();
        // Only clusters are split here (`decide` never names a patch).
        let children = |node: Node| -> &[Node] {
            match node.as_cluster() {
                Some(c) => tree.children(c),
                None => &[],
            }
        };
        // The ends of the next pass's links, in link order.
        let mut next_ends: Vec<(Node, Node)> = Vec::new();
        for (l, d) in fresh.iter().zip(&decisions) {
            match d {
                Decision::Keep => kept.push(*l),
                Decision::SplitSelf => {
                    split += 1;
                    let c = children(l.a);
                    for (i, &x) in c.iter().enumerate() {
                        if x.as_cluster().is_some() {
                            next_ends.push((x, x));
                        }
                        for &y in &c[i + 1..] {
                            next_ends.push((x, y));
                        }
                    }
                }
                Decision::SplitA => {
                    split += 1;
                    next_ends.extend(children(l.a).iter().map(|&x| (x, l.b)));
                }
                Decision::SplitB => {
                    split += 1;
                    next_ends.extend(children(l.b).iter().map(|&y| (l.a, y)));
                }
            }
        }
        // Patch pairs leave for the element hierarchy.
        next_ends.retain(|&(x, y)| match (x.as_patch(), y.as_patch()) {
            (Some(i), Some(j)) => {
                pairs.push((i.min(j) as u32, i.max(j) as u32));
                false
            }
            _ => true,
        });
        let needed = (kept.len() + next_ends.len()) as u64;
        if needed > max_links {
            return Err(needed);
        }
        fresh = next_ends
            .par_iter()
            .with_min_len(16)
            .map_init(
                || (Vec::new(), Vec::new(), Vec::new()),
                |scratch, &(x, y)| kernel.link(x, y, scratch),
            )
            .collect();
    }
    pairs.sort_unstable();
    Ok(ClusterRefinement {
        links: kept,
        pairs,
        split,
    })
}
