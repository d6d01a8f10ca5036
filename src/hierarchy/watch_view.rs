//! The hierarchy as a [`SolveView`]: its leaves with the solving state's
//! radiosity, each leaf's depth, and the links a leaf gathers through.

use super::element::Hierarchy;
use crate::math::{Real, Rgb};
use crate::solution::{Solution, SolvedElement};
use crate::solve::{ClusterBox, LinkView, SolveView, TreeElement};

/// A hierarchy with the radiosity of a solve in progress (per element, as
/// the solving state holds it).
pub(crate) struct HierarchyView<'a> {
    pub h: &'a Hierarchy,
    pub b: &'a [Rgb],
}

impl HierarchyView<'_> {
    /// The ids of the leaves, in [`Hierarchy::solution`]'s order.
    fn leaves(&self) -> impl Iterator<Item = usize> + '_ {
        self.h
            .elements
            .iter()
            .enumerate()
            .filter(|(_, e)| e.is_leaf())
            .map(|(i, _)| i)
    }
}

impl SolveView for HierarchyView<'_> {
    fn solution(&self) -> Solution {
        Solution {
            elements: self
                .leaves()
                .map(|i| {
                    let e = &self.h.elements[i];
                    SolvedElement {
                        polygon: e.polygon,
                        patch: e.patch,
                        radiosity: e.area_mean(self.b[i]),
                    }
                })
                .collect(),
        }
    }

    fn tree(&self) -> Option<Vec<TreeElement>> {
        Some(
            self.h
                .elements
                .iter()
                .zip(self.b)
                .map(|(e, b)| TreeElement {
                    polygon: e.polygon,
                    level: e.level,
                    leaf: e.is_leaf(),
                    radiosity: e.area_mean(*b),
                })
                .collect(),
        )
    }

    fn clusters(&self) -> Option<Vec<ClusterBox>> {
        let tree = &self.h.clusters()?.tree;
        let mut depth: Vec<u32> = Vec::with_capacity(tree.clusters.len());
        Some(
            tree.clusters
                .iter()
                .map(|c| {
                    // Parents come first, so a parent's depth is known.
                    let d = depth.get(c.parent as usize).map_or(0, |p| p + 1);
                    depth.push(d);
                    ClusterBox {
                        min: c.bounds.min.to_array(),
                        max: c.bounds.max.to_array(),
                        depth: d,
                        area: c.area,
                    }
                })
                .collect(),
        )
    }

    fn has_links(&self) -> bool {
        true
    }

    /// The element links of the leaf and of its ancestors (the irradiance
    /// they gather is pushed down to it), and the leaf links it gathers
    /// itself. Cluster links are not listed.
    fn links(&self, leaf: usize) -> Vec<LinkView> {
        let Some(id) = self.leaves().nth(leaf) else {
            return Vec::new();
        };
        let h = self.h;
        let mut out: Vec<LinkView> = h
            .links_along_path(id)
            .map(|(_, l)| {
                let transport = Real::from(l.fv());
                LinkView {
                    source: h.elements[l.source.index()].polygon,
                    transport,
                    gathered: l.source_radiosity(&h.elements, self.b) * transport,
                }
            })
            .collect();
        for ll in h.leaf_links.of(id) {
            let l = &h.links[ll.link as usize];
            let transport = Real::from(ll.f * ll.vis);
            out.push(LinkView {
                source: h.elements[l.source.index()].polygon,
                transport,
                gathered: self.b[l.source.index()] * transport,
            });
        }
        out
    }
}

/// A finished hierarchy as a [`SolveView`], owning it: what the live viewer
/// keeps to answer link queries after the solve.
pub struct SolvedHierarchy {
    h: Hierarchy,
    b: Vec<Rgb>,
}

impl SolvedHierarchy {
    /// The hierarchy with the radiosity its elements store.
    pub fn new(h: Hierarchy) -> SolvedHierarchy {
        let b = h.elements.iter().map(|e| e.radiosity).collect();
        SolvedHierarchy { h, b }
    }

    fn view(&self) -> HierarchyView<'_> {
        HierarchyView {
            h: &self.h,
            b: &self.b,
        }
    }
}

impl SolveView for SolvedHierarchy {
    fn solution(&self) -> Solution {
        self.view().solution()
    }

    fn tree(&self) -> Option<Vec<TreeElement>> {
        self.view().tree()
    }

    fn clusters(&self) -> Option<Vec<ClusterBox>> {
        self.view().clusters()
    }

    fn has_links(&self) -> bool {
        true
    }

    fn links(&self, leaf: usize) -> Vec<LinkView> {
        self.view().links(leaf)
    }
}
