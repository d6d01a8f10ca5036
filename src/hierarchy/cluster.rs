//! The cluster tree over the input patches (Smits, Arvo & Greenberg 1994,
//! "A clustering algorithm for radiosity in complex environments"; Sillion
//! 1995): volume clusters built top down by median splits of the patches'
//! centroids along the longest axis, each holding its bounds, its bounding
//! sphere, its members' total area and their mean reflectance. A cluster's
//! members are one contiguous range of [`ClusterTree::members`]; its children
//! are two clusters, or, at most [`LEAF_MEMBERS`] members, the patches
//! themselves.
//!
//! Patches and clusters are both [`Node`]s, addressed in one index space
//! ([`Node::slot`]): patches first, then clusters.

use crate::geometry::{Aabb, Polygon};
use crate::math::{Real, Rgb, Vec3};

/// A cluster with at most this many members holds them as its children.
pub const LEAF_MEMBERS: usize = 4;

/// The most patches a cluster tree takes (2³⁰): a binary tree over n patches
/// has fewer than n clusters, and patches and clusters share the u32 node
/// slots ([`Node::slot`]) below the cluster flag bit 2³¹.
pub const MAX_PATCHES: u64 = 1 << 30;

/// A patch or a cluster: the end of a cluster link.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Node(u32);

impl Node {
    /// The flag bit of a cluster.
    const CLUSTER: u32 = 1 << 31;

    /// Input patch `p`.
    #[inline]
    pub fn patch(p: u32) -> Node {
        debug_assert!(p < Node::CLUSTER);
        Node(p)
    }

    /// Cluster `c`.
    #[inline]
    pub fn cluster(c: u32) -> Node {
        debug_assert!(c < Node::CLUSTER);
        Node(c | Node::CLUSTER)
    }

    /// The cluster's index, or `None` for a patch.
    #[inline]
    pub fn as_cluster(self) -> Option<usize> {
        (self.0 & Node::CLUSTER != 0).then_some((self.0 & !Node::CLUSTER) as usize)
    }

    /// The patch's index, or `None` for a cluster.
    #[inline]
    pub fn as_patch(self) -> Option<usize> {
        (self.0 & Node::CLUSTER == 0).then_some(self.0 as usize)
    }

    /// The node's index in the shared space of `patches` patches followed by
    /// the clusters.
    #[inline]
    pub fn slot(self, patches: usize) -> usize {
        match self.as_cluster() {
            Some(c) => patches + c,
            None => self.0 as usize,
        }
    }
}

/// One cluster: a box of patches.
#[derive(Clone, Debug, PartialEq)]
pub struct Cluster {
    /// The members' bounds.
    pub bounds: Aabb,
    /// The members' area centroid.
    pub centre: Vec3,
    /// The largest distance from the centre to a member's vertex.
    pub radius: Real,
    /// The members' total area.
    pub area: Real,
    /// The members' area-weighted mean reflectance.
    pub reflectance: Rgb,
    /// The members: `members[first..end]` of [`ClusterTree::members`].
    pub members: (u32, u32),
    /// The children: `child_nodes[first..end]` of [`ClusterTree::child_nodes`].
    pub children: (u32, u32),
    /// The parent cluster (`u32::MAX` for the root).
    pub parent: u32,
}

/// The cluster tree of a scene's patches; cluster 0 is the root, and every
/// parent comes before its children.
#[derive(Clone, Debug, PartialEq)]
pub struct ClusterTree {
    /// The clusters, parents first.
    pub clusters: Vec<Cluster>,
    /// The patches, ordered so that each cluster's members are contiguous.
    pub members: Vec<u32>,
    /// The children of every cluster, contiguous per cluster.
    pub child_nodes: Vec<Node>,
    /// Per patch: the cluster that holds it as a child.
    pub patch_parent: Vec<u32>,
    /// Per patch: its centroid and the largest distance from it to a vertex.
    pub patch_sphere: Vec<(Vec3, Real)>,
    /// 0, 1, …, n − 1: the one-patch member lists of the patch nodes.
    identity: Vec<u32>,
}

/// The geometry of one patch the tree is built over.
pub struct PatchInfo<'a> {
    /// The patch's polygon.
    pub polygon: &'a Polygon,
    /// Its reflectance.
    pub reflectance: Rgb,
}

impl ClusterTree {
    /// The tree over `patches` (at least one).
    pub fn build(patches: &[PatchInfo]) -> ClusterTree {
        let n = patches.len();
        assert!(n > 0, "a cluster tree needs a patch");
        let centroids: Vec<Vec3> = patches.iter().map(|p| p.polygon.centroid()).collect();
        let patch_sphere = patches
            .iter()
            .map(|p| sphere(std::slice::from_ref(p.polygon)))
            .collect();
        let mut tree = ClusterTree {
            clusters: Vec::new(),
            members: (0..n as u32).collect(),
            child_nodes: Vec::new(),
            patch_parent: vec![u32::MAX; n],
            patch_sphere,
            identity: (0..n as u32).collect(),
        };
        // Depth first, parents before children; each cluster's children are
        // appended when it is split, so they stay contiguous.
        let mut stack = vec![(0u32, n as u32, u32::MAX)];
        while let Some((lo, hi, parent)) = stack.pop() {
            let id = tree.clusters.len() as u32;
            let range = &mut tree.members[lo as usize..hi as usize];
            let mut bounds = patches[range[0] as usize].polygon.bbox();
            let (mut area, mut rho_area) = (0.0, Rgb::ZERO);
            let mut cbox = Aabb::from_points(&[centroids[range[0] as usize]]);
            for &p in range.iter() {
                let poly = patches[p as usize].polygon;
                bounds = bounds.union(poly.bbox());
                cbox = cbox.grow(centroids[p as usize]);
                let a = poly.area();
                area += a;
                rho_area += patches[p as usize].reflectance * a;
            }
            let polygons: Vec<Polygon> = range
                .iter()
                .map(|&p| *patches[p as usize].polygon)
                .collect();
            let (centre, radius) = sphere(&polygons);
            let first_child = tree.child_nodes.len() as u32;
            let count = (hi - lo) as usize;
            if count <= LEAF_MEMBERS {
                for &p in range.iter() {
                    tree.child_nodes.push(Node::patch(p));
                    tree.patch_parent[p as usize] = id;
                }
            } else {
                // Median split along the centroids' longest axis; ties broken by
                // patch index, so the tree is a function of the scene alone.
                let e = cbox.extent();
                let axis = if e.x >= e.y && e.x >= e.z {
                    0
                } else if e.y >= e.z {
                    1
                } else {
                    2
                };
                let mid = count / 2;
                range.select_nth_unstable_by(mid, |&a, &b| {
                    centroids[a as usize][axis]
                        .total_cmp(&centroids[b as usize][axis])
                        .then(a.cmp(&b))
                });
                // The children's ids are assigned as they are popped: the
                // lower half is pushed last, so it is popped (and numbered) first.
                let next = id + 1;
                let upper_id = next + subtree_size(mid as u32);
                tree.child_nodes.push(Node::cluster(next));
                tree.child_nodes.push(Node::cluster(upper_id));
                stack.push((lo + mid as u32, hi, id));
                stack.push((lo, lo + mid as u32, id));
            }
            tree.clusters.push(Cluster {
                bounds,
                centre,
                radius,
                area,
                reflectance: if area > 0.0 {
                    rho_area / area
                } else {
                    Rgb::ZERO
                },
                members: (lo, hi),
                children: (first_child, tree.child_nodes.len() as u32),
                parent,
            });
        }
        tree
    }

    /// The children of cluster `c`.
    #[inline]
    pub fn children(&self, c: usize) -> &[Node] {
        let (a, b) = self.clusters[c].children;
        &self.child_nodes[a as usize..b as usize]
    }

    /// The member patches of cluster `c`.
    #[inline]
    pub fn members_of(&self, c: usize) -> &[u32] {
        let (a, b) = self.clusters[c].members;
        &self.members[a as usize..b as usize]
    }

    /// The number of patches.
    pub fn patches(&self) -> usize {
        self.patch_parent.len()
    }

    /// The bounding sphere of `node`: centre and radius.
    #[inline]
    pub fn sphere(&self, node: Node) -> (Vec3, Real) {
        match node.as_cluster() {
            Some(c) => (self.clusters[c].centre, self.clusters[c].radius),
            None => self.patch_sphere[node.0 as usize],
        }
    }

    /// The patches under `node`: itself, or a cluster's members.
    #[inline]
    pub fn patches_of(&self, node: Node) -> &[u32] {
        match node.as_cluster() {
            Some(c) => self.members_of(c),
            None => std::slice::from_ref(&self.identity[node.0 as usize]),
        }
    }
}

/// The number of clusters the build makes for `n` patches.
fn subtree_size(n: u32) -> u32 {
    if n as usize <= LEAF_MEMBERS {
        1
    } else {
        let mid = n / 2;
        1 + subtree_size(mid) + subtree_size(n - mid)
    }
}

/// The area centroid of `polygons` and the largest distance from it to a
/// vertex: the point about which a far-field estimate's first-order error
/// cancels.
fn sphere(polygons: &[Polygon]) -> (Vec3, Real) {
    let (mut sum, mut area) = (Vec3::ZERO, 0.0);
    for p in polygons {
        let a = p.area();
        sum += p.centroid() * a;
        area += a;
    }
    let centre = if area > 0.0 {
        sum / area
    } else {
        polygons[0].centroid()
    };
    let radius = polygons
        .iter()
        .flat_map(|p| p.vertices().iter())
        .map(|&v| (v - centre).length())
        .fold(0.0, Real::max);
    (centre, radius)
}
