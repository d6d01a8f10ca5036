//! How far apart are two results? Image metrics (RMSE, relative L1, the 99th
//! percentile of the per-pixel relative error) with an optional mask of the
//! emitter's pixels and their neighbours, and per-surface radiance comparison.
//!
//! An emitter a hundred times brighter than the walls dominates any image
//! metric through its edge pixels alone (a half-pixel shift of its outline is an
//! error of order Le there), so comparisons of indirect light mask pixels
//! brighter than a threshold in either image, dilated by a few pixels.

use super::image::HdrImage;
use crate::math::{Real, Rgb};
use crate::solution::{SurfaceRadiance, max_surface_relative_error, surface_error};
use thiserror::Error;

/// Options of [`compare_images`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompareOptions {
    /// Leave out pixels whose luminance exceeds this in either image (default: none).
    pub mask_above: Option<Real>,
    /// Grow the masked set by this many pixels (Chebyshev distance; default: 1).
    pub mask_dilate: u32,
    /// Floor of the relative error's denominator, as a fraction of the reference's
    /// mean (over unmasked pixels and channels) value (default: 0.01), so that
    /// black pixels do not divide by zero.
    pub relative_floor: Real,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions {
            mask_above: None,
            mask_dilate: 1,
            relative_floor: 0.01,
        }
    }
}

/// Image error of an estimate against a reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageMetrics {
    /// √(mean over unmasked pixels and channels of (a − b)²), in radiance units.
    pub rmse: Real,
    /// Σ|a − b| / Σ|b| over unmasked pixels and channels.
    pub relative_l1: Real,
    /// The 99th percentile of |a − b| / max(|b|, floor) over unmasked pixels and channels.
    pub p99_relative: Real,
    /// The reference's mean value over unmasked pixels and channels.
    pub reference_mean: Real,
    /// Pixels compared.
    pub pixels: usize,
    /// Pixels left out by the mask.
    pub masked: usize,
}

/// Why two results cannot be compared.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CompareError {
    /// The images differ in size.
    #[error("image sizes differ: {0}×{1} against {2}×{3}: render both at the same --size")]
    Size(u32, u32, u32, u32),
    /// The mask left no pixel.
    #[error("the mask leaves no pixel to compare: raise --mask-above")]
    NothingLeft,
}

/// The pixels whose luminance exceeds `threshold` in `a` or `b`, dilated by `dilate`.
pub fn bright_mask(a: &HdrImage, b: &HdrImage, threshold: Real, dilate: u32) -> Vec<bool> {
    let (w, h) = (a.width as i64, a.height as i64);
    let bright: Vec<bool> = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| p.luminance() > threshold || q.luminance() > threshold)
        .collect();
    let r = dilate as i64;
    let mut mask = vec![false; bright.len()];
    for y in 0..h {
        for x in 0..w {
            if !bright[(y * w + x) as usize] {
                continue;
            }
            for yy in (y - r).max(0)..=(y + r).min(h - 1) {
                for xx in (x - r).max(0)..=(x + r).min(w - 1) {
                    mask[(yy * w + xx) as usize] = true;
                }
            }
        }
    }
    mask
}

/// The error of `estimate` against `reference`.
pub fn compare_images(
    estimate: &HdrImage,
    reference: &HdrImage,
    opts: &CompareOptions,
) -> Result<ImageMetrics, CompareError> {
    if estimate.width != reference.width || estimate.height != reference.height {
        return Err(CompareError::Size(
            estimate.width,
            estimate.height,
            reference.width,
            reference.height,
        ));
    }
    let mask = match opts.mask_above {
        Some(t) => bright_mask(estimate, reference, t, opts.mask_dilate),
        None => vec![false; estimate.pixels.len()],
    };
    let kept: Vec<(Rgb, Rgb)> = estimate
        .pixels
        .iter()
        .zip(&reference.pixels)
        .zip(&mask)
        .filter(|(_, m)| !**m)
        .map(|((a, b), _)| (*a, *b))
        .collect();
    if kept.is_empty() {
        return Err(CompareError::NothingLeft);
    }
    let n = (kept.len() * 3) as Real;
    let (mut se, mut l1, mut ref_l1) = (0.0, 0.0, 0.0);
    for (a, b) in &kept {
        se += (*a - *b).norm_squared();
        l1 += (*a - *b).map(Real::abs).sum();
        ref_l1 += b.map(Real::abs).sum();
    }
    let reference_mean = ref_l1 / n;
    let floor = (opts.relative_floor * reference_mean).max(Real::MIN_POSITIVE);
    let mut rel: Vec<Real> = kept
        .iter()
        .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs() / b[c].abs().max(floor)))
        .collect();
    let k = ((0.99 * rel.len() as Real).ceil() as usize).clamp(1, rel.len()) - 1;
    let (_, p99, _) = rel.select_nth_unstable_by(k, Real::total_cmp);
    Ok(ImageMetrics {
        rmse: (se / n).sqrt(),
        relative_l1: if ref_l1 > 0.0 { l1 / ref_l1 } else { l1 },
        p99_relative: *p99,
        reference_mean,
        pixels: kept.len(),
        masked: mask.iter().filter(|&&m| m).count(),
    })
}

/// One surface in both results.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfacePair {
    /// The surface's name.
    pub name: String,
    /// The estimate's mean radiance.
    pub estimate: Rgb,
    /// The reference's mean radiance.
    pub reference: Rgb,
    /// max over channels of |L − L*| / max(L*, 1e-12).
    pub relative: Real,
}

/// Per-surface comparison of two `surfaces` lists, matched by name.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceComparison {
    /// The surfaces present in both, in the reference's order.
    pub pairs: Vec<SurfacePair>,
    /// Names in only one of the two.
    pub unmatched: Vec<String>,
    /// `solution::surface_error` over the matched surfaces (area-weighted relative L2).
    pub overall: Real,
    /// The largest per-surface relative error.
    pub max_relative: Real,
}

/// Compares `estimate` with `reference`, surface by surface (matched by name).
pub fn compare_surfaces(
    estimate: &[SurfaceRadiance],
    reference: &[SurfaceRadiance],
) -> SurfaceComparison {
    let mut est = Vec::new();
    let mut refs = Vec::new();
    let mut unmatched = Vec::new();
    for r in reference {
        match estimate.iter().find(|e| e.name == r.name) {
            Some(e) => {
                est.push(e.clone());
                refs.push(r.clone());
            }
            None => unmatched.push(r.name.clone()),
        }
    }
    for e in estimate {
        if !reference.iter().any(|r| r.name == e.name) {
            unmatched.push(e.name.clone());
        }
    }
    let pairs = est
        .iter()
        .zip(&refs)
        .map(|(e, r)| SurfacePair {
            name: r.name.clone(),
            estimate: e.radiance,
            reference: r.radiance,
            relative: max_surface_relative_error(
                std::slice::from_ref(e),
                std::slice::from_ref(r),
                1e-12,
            ),
        })
        .collect();
    SurfaceComparison {
        pairs,
        unmatched,
        overall: surface_error(&est, &refs),
        max_relative: max_surface_relative_error(&est, &refs, 1e-12),
    }
}
