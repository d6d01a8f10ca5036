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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hierarchy::element::{ClosureGroup, ElementId, Link, Verdict};
    use crate::scene::presets::{PlatesParams, plates};

    /// Two unit squares 1 apart, F = 0.19982 each way (Howell's C-11), ρ = 0.5
    /// both: the lower one emits, and reflects R = 0.1 W, the upper one
    /// reflects R = 0.4 W. With one link each way, each plate's weight is
    /// 1/R of its own surface plus F·ρ of the other over the other's R:
    /// 10 + 1.25·F and 2.5 + 5·F. The only rounding is F's and V's storage in
    /// f32 and 16 bits (V = 1 is exact), so 1e-6 relative.
    #[test]
    fn each_plate_weighs_its_own_surface_and_the_other_one_bounce_on() {
        let f = 0.19982_f32;
        let scene = plates(PlatesParams::default());
        let mut h = Hierarchy::roots_of(&scene);
        let (lower, upper) = (ElementId(0), ElementId(1));
        let (a_lower, a_upper) = (h.elements[0].area, h.elements[1].area);
        h.elements[0].radiosity = h.elements[0].emission + Rgb::splat(0.1 / a_lower);
        h.elements[1].radiosity = Rgb::splat(0.4 / a_upper);
        let link = |pair| {
            Link::new(
                pair,
                f,
                f,
                0.0,
                1.0,
                Verdict::Exact,
                true,
                ClosureGroup::Far,
            )
        };
        h.links = vec![link((lower, upper)), link((upper, lower))];
        let weights = patch_error_weights(&h, &[0, 1], 2);
        let f = f as Real;
        for (got, want) in weights.iter().zip([10.0 + 1.25 * f, 2.5 + 5.0 * f]) {
            for c in 0..3 {
                assert!(
                    (got.0[c] - want).abs() <= 1e-6 * want,
                    "{got:?} against {want}"
                );
            }
        }
        // Before a solve nothing reflects, and nothing is weighed.
        let unsolved = Hierarchy::roots_of(&scene);
        assert!(
            patch_error_weights(&unsolved, &[0, 1], 2)
                .iter()
                .all(|w| *w == Rgb::ZERO)
        );
    }
}
