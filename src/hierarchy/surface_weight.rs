//! How much an error in the light a patch reflects matters to the per-surface
//! accuracy targets: the weight, per watt, with which `bf-delta` and the
//! cluster criterion weigh the power a split would move in a receiver's
//! reflected light (against [`SURFACE_EPS_RATIO`]·ε).
//!
//! An error δ in the power patch p reflects changes its own surface's
//! reflected power R_S(p) by δ, and, one bounce on, the surface of every
//! patch q that p lights by F_pq·ρ_q·δ. The weight is the sum of the
//! relative changes, G_p = 1/R_S(p) + Σ_q F_pq·ρ_q / R_S(q). The first term
//! makes the target a surface's, so that tiling a surface into many
//! polygons (an office floor) asks nothing more of each; the second carries
//! a dim surface's target to what lights it, such as the wall behind a
//! cabinet 5 cm away, which is the only light of the cabinet's back.
//! F_pq is read from the links (A_r·F·V / A_p summed over the links from p's
//! elements to q's); cluster links, between far-apart nodes, are left out.
//!
//! [`SURFACE_EPS_RATIO`]: super::oracle::SURFACE_EPS_RATIO

use super::element::Hierarchy;
use crate::math::{Real, Rgb};

/// Per patch, per channel, the weight G_p of an error in its reflected power
/// (see the module), from `h`'s roots (`h.elements[p]` is patch p's root,
/// its radiosity the patch's mean) and links; `patch_surface[p]` is patch p's
/// surface among `surfaces`. A surface that reflects nothing yet in a channel
/// (before the first solve) adds nothing there.
pub(crate) fn patch_error_weights(
    h: &Hierarchy,
    patch_surface: &[u32],
    surfaces: usize,
) -> Vec<Rgb> {
    let roots = &h.elements[..patch_surface.len()];
    let mut reflected = vec![Rgb::ZERO; surfaces];
    for (root, &s) in roots.iter().zip(patch_surface) {
        reflected[s as usize] += (root.radiosity - root.emission) * root.area;
    }
    let inverse = |r: &Rgb| Rgb(r.0.map(|x| if x > 0.0 { 1.0 / x } else { 0.0 }));
    let inverse: Vec<Rgb> = reflected.iter().map(inverse).collect();
    let direct: Vec<Rgb> = patch_surface.iter().map(|&s| inverse[s as usize]).collect();
    // One bounce on: what each link's source patch sends its receiver patch,
    // weighted by what the receiver's surface makes of it. Summed in link
    // order, so the same bits on any thread count.
    let mut weights = direct.clone();
    for link in &h.links {
        let (r, s) = (
            &h.elements[link.receiver.index()],
            &h.elements[link.source.index()],
        );
        let (p, q) = (s.patch as usize, r.patch as usize);
        let source_area = roots[p].area;
        if p == q || source_area <= 0.0 {
            continue;
        }
        let f = r.area * link.fv() as Real / source_area;
        weights[p] += r.reflectance * direct[q] * f;
    }
    weights
}
