//! The cluster links of a hierarchy and what the solve gathers along them:
//! each link is filed under both its ends as a directed entry (source, V
//! times the source's projected area towards the receiver over π, the
//! source's centre), and every input patch j gathers the entries of its own
//! node and of each cluster above it, each at its own centroid c_j and
//! orientation: V·P_s/(π r_j²)·max(0, n_j·d_j)·B̄_s with d_j the unit
//! direction and r_j the distance from c_j to the source's centre
//! ([`Clusters::irradiance`]). A receiving cluster so pushes its light to
//! each member by the member's own place and orientation.

use super::cluster::{ClusterTree, Node};
use super::cluster_link::ClusterLink;
use crate::math::{PI, Real, Rgb, Vec3};
use rayon::prelude::*;

/// A point that gathers cluster links: a leaf's centroid on patch `patch`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Receiver {
    /// The patch whose node and ancestors' links it gathers.
    pub patch: u32,
    /// The point.
    pub point: Vec3,
    /// The patch's normal.
    pub normal: Vec3,
}

/// One direction of a cluster link, filed under its receiver.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Entry {
    /// The source's slot ([`Node::slot`]).
    source: u32,
    /// V · P_source / π: the source's visible projected area towards the
    /// receiver, over π.
    vp: f32,
    /// The source's centre.
    centre: [f32; 3],
}

/// The cluster tree, its links and the input pairs they have handed to the
/// element hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct Clusters {
    /// The tree.
    pub tree: ClusterTree,
    /// The links, both ways each.
    pub links: Vec<ClusterLink>,
    /// Every input pair (i < j) the links have reached, sorted: linked, or
    /// found facing away.
    pub pairs: Vec<(u32, u32)>,
    /// Entries grouped by receiver slot: `entries[start[s]..start[s + 1]]`.
    start: Vec<u32>,
    entries: Vec<Entry>,
}

impl Clusters {
    /// The bytes of one cluster link as refinement keeps it, plus its two
    /// gather entries (one per direction).
    pub const LINK_BYTES: usize =
        std::mem::size_of::<ClusterLink>() + 2 * std::mem::size_of::<Entry>();

    /// The bytes of one cluster.
    pub const CLUSTER_BYTES: usize = std::mem::size_of::<super::cluster::Cluster>();

    /// The tree with its one self-link on the root.
    pub fn new(tree: ClusterTree) -> Clusters {
        let root = ClusterLink {
            a: Node::cluster(0),
            b: Node::cluster(0),
            proj_a: 0.0,
            proj_b: 0.0,
            dist: 0.0,
            k_spread: 0.0,
            dir: [0.0, 0.0, 1.0],
            vis: 0.0,
            verdict: super::element::Verdict::Pending,
        };
        let slots = tree.patches() + tree.clusters.len();
        Clusters {
            tree,
            links: vec![root],
            pairs: Vec::new(),
            start: vec![0; slots + 1],
            entries: Vec::new(),
        }
    }

    /// The number of clusters.
    pub fn cluster_count(&self) -> usize {
        self.tree.clusters.len()
    }

    /// Replaces the links, and files each under both its ends.
    pub fn set_links(&mut self, links: Vec<ClusterLink>) {
        let n = self.tree.patches();
        let slots = n + self.tree.clusters.len();
        let mut start = vec![0u32; slots + 1];
        for l in &links {
            start[l.a.slot(n) + 1] += 1;
            start[l.b.slot(n) + 1] += 1;
        }
        for i in 0..slots {
            start[i + 1] += start[i];
        }
        let mut next = start.clone();
        let mut entries = vec![
            Entry {
                source: 0,
                vp: 0.0,
                centre: [0.0; 3],
            };
            2 * links.len()
        ];
        for l in &links {
            for (recv, src, proj) in [(l.a, l.b, l.proj_b), (l.b, l.a, l.proj_a)] {
                let c = self.tree.sphere(src).0;
                let slot = &mut next[recv.slot(n)];
                entries[*slot as usize] = Entry {
                    source: src.slot(n) as u32,
                    vp: l.vis * proj / PI as f32,
                    centre: [c.x as f32, c.y as f32, c.z as f32],
                };
                *slot += 1;
            }
        }
        self.links = links;
        self.start = start;
        self.entries = entries;
    }

    /// The slots whose entries patch `p` gathers: its own, then each cluster
    /// above it up to the root.
    fn path(&self, p: usize) -> impl Iterator<Item = usize> + '_ {
        let n = self.tree.patches();
        let mut c = self.tree.patch_parent[p];
        std::iter::once(p).chain(std::iter::from_fn(move || {
            (c != u32::MAX).then(|| {
                let slot = n + c as usize;
                c = self.tree.clusters[c as usize].parent;
                slot
            })
        }))
    }

    /// Per receiver (a patch, a point on it and its normal), the irradiance
    /// the patch's cluster links deliver there from the patches' radiosity
    /// `b` (of their open part), weighted by open area `weight` in each
    /// source cluster's mean.
    pub fn irradiance(&self, receivers: &[Receiver], b: &[Rgb], weight: &[Real]) -> Vec<Rgb> {
        let n = self.tree.patches();
        // The sources' radiosity: patches, then clusters from the leaves up.
        let mut mean = vec![Rgb::ZERO; n + self.tree.clusters.len()];
        let mut w = vec![0.0; mean.len()];
        mean[..n].copy_from_slice(&b[..n]);
        w[..n].copy_from_slice(&weight[..n]);
        for c in (0..self.tree.clusters.len()).rev() {
            let (mut sum, mut total) = (Rgb::ZERO, 0.0);
            for &child in self.tree.children(c) {
                let s = child.slot(n);
                sum += mean[s] * w[s];
                total += w[s];
            }
            mean[n + c] = if total > 0.0 { sum / total } else { Rgb::ZERO };
            w[n + c] = total;
        }
        receivers
            .par_iter()
            .with_min_len(256)
            .map(|r| {
                let (centroid, normal) = (r.point, r.normal);
                let mut e = Rgb::ZERO;
                for slot in self.path(r.patch as usize) {
                    let (lo, hi) = (self.start[slot] as usize, self.start[slot + 1] as usize);
                    for entry in &self.entries[lo..hi] {
                        let c = entry.centre;
                        let d = Vec3::new(c[0] as Real, c[1] as Real, c[2] as Real) - centroid;
                        let r2 = d.length_squared();
                        let cos_r = normal.dot(d);
                        if cos_r > 0.0 && r2 > 0.0 {
                            // max(0, n·d̂)/r² = (n·d)/r³.
                            let g = entry.vp as Real * cos_r / (r2 * r2.sqrt());
                            e += mean[entry.source as usize] * g;
                        }
                    }
                }
                e
            })
            .collect()
    }

    /// Panics, naming the patch, unless the cluster links and the input
    /// pairs together reach every other patch from each patch exactly once
    /// (and never the patch itself). Quadratic: for tests.
    pub fn assert_partition(&self) {
        let n = self.tree.patches();
        let mut partners: Vec<Vec<u32>> = vec![Vec::new(); n];
        for &(i, j) in &self.pairs {
            partners[i as usize].push(j);
            partners[j as usize].push(i);
        }
        let mut count = vec![0u32; n];
        for (p, partners) in partners.iter().enumerate() {
            count.iter_mut().for_each(|c| *c = 0);
            for slot in self.path(p) {
                let (lo, hi) = (self.start[slot] as usize, self.start[slot + 1] as usize);
                for entry in &self.entries[lo..hi] {
                    let s = entry.source as usize;
                    let node = if s < n {
                        Node::patch(s as u32)
                    } else {
                        Node::cluster((s - n) as u32)
                    };
                    for &q in self.tree.patches_of(node) {
                        count[q as usize] += 1;
                    }
                }
            }
            for &q in partners {
                count[q as usize] += 1;
            }
            for (q, &c) in count.iter().enumerate() {
                let want = u32::from(q != p);
                assert_eq!(
                    c, want,
                    "patch {p} reaches patch {q} {c} times through cluster links and input pairs"
                );
            }
        }
    }
}
