//! Source weights: how a link reads a coarse source's radiosity.
//!
//! A link from a coarse source carries F·V·B_s with B_s the source's mean
//! radiosity, as if the source were uniform. Where its radiosity varies and
//! the receiver sees one part of it better than the rest, the mean is biased,
//! and every link to that source from nearby receivers is biased the same way:
//! the wall just outside a 10 cm gap is dimmer by the gap's mouth than its mean,
//! and the gap's faces see mostly that part (traced with `audit_gather` on
//! `gap_cabinet`: the links from the wall outside the gap delivered 6 % more
//! than the same links gathering its leaves' radiosity). Each such link's error
//! stays below the oracle's ε, but the gap recycles its light, so their sum
//! became +7 % on the gap's faces.
//!
//! Reading the source through its four children removes the bias at that
//! scale without splitting the link: the gather takes Σ w_k·B_k, with w_k the
//! share of the link's unoccluded form factor that falls on child k (the
//! exact point-to-polygon value to each child, summed over the receiver's
//! four child centres as the link's own F is, times the child's open
//! fraction, since its covered part shows nothing). For uniform radiosity it
//! reads back B exactly, so the furnace stays exact.
//!
//! Links between touching patches keep the mean: there the four centres
//! misjudge how the kernel's near-edge singularity shares out between the
//! children, and the weighted reading gained 0.2 % energy on the open Cornell
//! box (the balance test, `tests/energy.rs`), where the mean balances to 0.04 %.

use super::element::{ClosureGroup, Element, Hierarchy, Link};
use crate::form_factor::analytic;
use crate::math::Real;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// The shares of the unoccluded form factor from receiver `r`'s four child
/// centres to each child of source `s` (interior), each times the child's open
/// fraction (its open area `open[k]` over its area); `None` when all are 0.
fn shares(elements: &[Element], open: &[Real], r: &Element, s: &Element) -> Option<[Real; 4]> {
    let c = s.first_child.index();
    let centres = r.polygon.split4_centres();
    let mut w = [0.0; 4];
    for (k, wk) in w.iter_mut().enumerate() {
        let child = &elements[c + k];
        if child.area <= 0.0 {
            continue;
        }
        let f: Real = centres
            .iter()
            .map(|&x| analytic::point_to_polygon(x, r.normal, &child.polygon))
            .sum();
        *wk = f * open[c + k] / child.area;
    }
    (w.iter().sum::<Real>() > 0.0).then_some(w)
}

/// Whether link `l` reads its source through its children: the source is
/// interior, the link is not between touching patches, and its weights are
/// not set yet (a quadtree never merges, so once set they hold).
#[inline]
fn wants_weights(elements: &[Element], l: &Link) -> bool {
    l.source_weights().is_none()
        && l.group() != ClosureGroup::Touching
        && !elements[l.source.index()].is_leaf()
        && l.fv() > 0.0
}

/// Sets the source weights of every link that wants them; counts the kernel
/// evaluations in `evals`. The open fractions are those of the elements'
/// current covered parts (a child split later keeps the weights it was given).
pub(crate) fn update_source_weights(h: &mut Hierarchy, evals: &AtomicU64) {
    let open = h.open_areas();
    let elements = &h.elements;
    let count = AtomicU64::new(0);
    h.links
        .par_iter_mut()
        .with_min_len(256)
        .filter(|l| wants_weights(elements, l))
        .for_each(|l| {
            count.fetch_add(16, Ordering::Relaxed);
            let (r, s) = (&elements[l.receiver.index()], &elements[l.source.index()]);
            if let Some(w) = shares(elements, &open, r, s) {
                l.set_source_weights(w);
            }
        });
    evals.fetch_add(count.into_inner(), Ordering::Relaxed);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hierarchy::{ElementId, Verdict};
    use crate::math::Rgb;
    use crate::scene::presets::{PlatesParams, plates};

    /// Two parallel unit squares 0.2 apart (the lower one, root 0, receives),
    /// both split once, and a link from `receiver` to the upper root (1),
    /// visible, with its weights set.
    fn plates_link(receiver: impl Fn(&Hierarchy) -> ElementId) -> (Hierarchy, Link) {
        let scene = plates(PlatesParams {
            side: 1.0,
            distance: 0.2,
        });
        let mut h = Hierarchy::roots_of(&scene);
        for e in &mut h.elements {
            e.covered = 0.0;
        }
        for root in [0, 1] {
            let first = h.subdivide(ElementId(root));
            for k in 0..4 {
                h.elements[first.index() + k].covered = 0.0;
            }
        }
        let r = receiver(&h);
        let mut l = Link::new(
            (r, ElementId(1)),
            0.1,
            0.1,
            0.0,
            1.0,
            Verdict::Exact,
            true,
            ClosureGroup::Far,
        );
        let open = h.open_areas();
        let w = shares(&h.elements, &open, &h.elements[r.index()], &h.elements[1]).unwrap();
        l.set_source_weights(w);
        (h, l)
    }

    #[test]
    fn uniform_children_read_back_exactly() {
        // Any weights summing to 240 read a uniform field back to the last
        // bits: the furnace stays exact.
        let (h, l) = plates_link(|h| h.elements[0].first_child);
        let w = l.source_weights().unwrap();
        assert_eq!(w.iter().map(|&x| x as u32).sum::<u32>(), 240);
        let b = vec![Rgb([0.3, 0.7, 1.9]); h.elements.len()];
        let got = l.source_radiosity(&h.elements, &b);
        for c in 0..3 {
            assert!((got.0[c] - b[0].0[c]).abs() <= 1e-15 * b[0].0[c], "{got:?}");
        }
    }

    #[test]
    fn a_centred_receiver_weighs_the_children_alike_and_a_corner_one_its_own_side() {
        // Centred under the source, the four children are symmetric: 240/4
        // each, exactly (no tie for the rounding to break).
        let (_, l) = plates_link(|_| ElementId(0));
        assert_eq!(l.source_weights(), Some([60; 4]));
        // A quarter of the receiver, 0.2 below the source: the child straight
        // above it (within 0.25 of its centre, against ≥ 0.5 for the others)
        // takes the largest share, the diagonal one the least.
        let (h, l) = plates_link(|h| h.elements[0].first_child);
        let r = &h.elements[l.receiver.index()];
        let c = h.elements[1].first_child.index();
        let distance = |k: usize| {
            let d = h.elements[c + k].centroid - r.centroid;
            (d.x * d.x + d.y * d.y).sqrt()
        };
        let w = l.source_weights().unwrap();
        let mut by_distance: Vec<usize> = (0..4).collect();
        by_distance.sort_by(|&a, &b| distance(a).total_cmp(&distance(b)));
        assert!(w[by_distance[0]] > w[by_distance[1]], "{w:?}");
        assert!(
            w[by_distance[1]].min(w[by_distance[2]]) > w[by_distance[3]],
            "{w:?}"
        );
        // So a bright child above reads brighter than the mean.
        let mut b = vec![Rgb::ZERO; h.elements.len()];
        b[c + by_distance[0]] = Rgb::ONE;
        // (At height 0.2 the kernel falls to half within 0.12 of the point
        // straight above, inside that child: its share is well above 1/4.)
        assert!(l.source_radiosity(&h.elements, &b).0[0] > 0.25 + 0.1);
    }
}
