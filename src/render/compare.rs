//! How far apart are two results? Image metrics (RMSE, relative L1, the 99th
//! percentile of the per-pixel relative error) with an optional mask of the
//! emitter's pixels and their neighbours; the binned relative RMSE the
//! experiments report (4 × 4 bin means, bins near emitter pixels left out);
//! and per-surface radiance comparison.
//!
//! An emitter a hundred times brighter than the walls dominates any image
//! metric through its edge pixels alone (a half-pixel shift of its outline is an
//! error of order Le there), so comparisons of indirect light mask pixels
//! brighter than a threshold in either image, dilated by a few pixels.

use super::camera::PinholeCamera;
use super::image::HdrImage;
use crate::geometry::{Bvh, NO_PRIMITIVE};
use crate::math::{Real, Rgb};
use crate::scene::Scene;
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
    let bright: Vec<bool> = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| p.luminance() > threshold || q.luminance() > threshold)
        .collect();
    dilate_mask(&bright, a.width, a.height, dilate)
}

/// `mask` (row-major, `width` × `height`) grown by `r` cells in Chebyshev
/// distance: a cell is set when any cell within r columns and r rows is.
pub fn dilate_mask(mask: &[bool], width: u32, height: u32, r: u32) -> Vec<bool> {
    let (w, h, r) = (width as i64, height as i64, r as i64);
    let mut out = vec![false; mask.len()];
    for y in 0..h {
        for x in 0..w {
            if !mask[(y * w + x) as usize] {
                continue;
            }
            for yy in (y - r).max(0)..=(y + r).min(h - 1) {
                for xx in (x - r).max(0)..=(x + r).min(w - 1) {
                    out[(yy * w + xx) as usize] = true;
                }
            }
        }
    }
    out
}

/// The side, in pixels, of the square bins of [`binned_relative_rmse`]: 4, so
/// a 256 × 256 image compares as 64 × 64 bin means, which averages away most
/// of a Monte Carlo reference's pixel noise and a half-pixel edge shift.
pub const IMAGE_BIN: u32 = 4;

/// A grid of bins over an image: the bins' columns and rows, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Bins {
    /// Bins per row: ⌈width / bin⌉.
    pub columns: u32,
    /// Bin rows: ⌈height / bin⌉.
    pub rows: u32,
    /// One value per bin, row-major.
    pub values: Vec<Rgb>,
}

/// The bin index of pixel (x, y) for `bin` × `bin` bins over an image `width` wide.
fn bin_of(x: u32, y: u32, width: u32, bin: u32) -> usize {
    let columns = width.div_ceil(bin);
    ((y / bin) * columns + x / bin) as usize
}

/// The mean of `image` over each `bin` × `bin` square of pixels (those at the
/// right and bottom edges average the pixels they have).
pub fn bin_means(image: &HdrImage, bin: u32) -> Bins {
    let bin = bin.max(1);
    let (columns, rows) = (image.width.div_ceil(bin), image.height.div_ceil(bin));
    let mut sum = vec![Rgb::ZERO; (columns * rows) as usize];
    let mut count = vec![0u32; sum.len()];
    for y in 0..image.height {
        for x in 0..image.width {
            let b = bin_of(x, y, image.width, bin);
            sum[b] += image.get(x, y);
            count[b] += 1;
        }
    }
    let values = sum
        .iter()
        .zip(&count)
        .map(|(s, &n)| *s / n.max(1) as Real)
        .collect();
    Bins {
        columns,
        rows,
        values,
    }
}

/// The bins (of `bin` × `bin` pixels) that hold a set pixel of `pixels` (row-major,
/// `width` × `height`), grown by `dilate` bins: with `dilate = 1`, a bin is left
/// out when it or any of its 8 neighbours holds a set pixel.
pub fn bin_mask(pixels: &[bool], width: u32, height: u32, bin: u32, dilate: u32) -> Vec<bool> {
    let bin = bin.max(1);
    let (columns, rows) = (width.div_ceil(bin), height.div_ceil(bin));
    let mut hit = vec![false; (columns * rows) as usize];
    for y in 0..height {
        for x in 0..width {
            if pixels[(y * width + x) as usize] {
                hit[bin_of(x, y, width, bin)] = true;
            }
        }
    }
    dilate_mask(&hit, columns, rows, dilate)
}

/// `Ok` when `a` and `b` have the same size, else the size error.
fn same_size(a: &HdrImage, b: &HdrImage) -> Result<(), CompareError> {
    if a.width != b.width || a.height != b.height {
        return Err(CompareError::Size(a.width, a.height, b.width, b.height));
    }
    Ok(())
}

/// The relative RMSE of `estimate` against `reference` over `bin` × `bin` bin
/// means: √(Σ_bins ‖a − b‖² / Σ_bins ‖b‖²), a and b the RGB means of a bin,
/// over the bins `exclude` (one flag per bin, row-major; `None`: none) leaves
/// in. Zero when the images agree; 0.1 for an estimate 10 % too bright
/// everywhere. A black reference gives the absolute √(Σ ‖a − b‖²).
pub fn binned_relative_rmse(
    estimate: &HdrImage,
    reference: &HdrImage,
    bin: u32,
    exclude: Option<&[bool]>,
) -> Result<Real, CompareError> {
    same_size(estimate, reference)?;
    let (a, b) = (bin_means(estimate, bin), bin_means(reference, bin));
    let (mut num, mut den, mut kept) = (0.0, 0.0, 0usize);
    for (i, (p, q)) in a.values.iter().zip(&b.values).enumerate() {
        if exclude.is_some_and(|m| m.get(i).copied().unwrap_or(false)) {
            continue;
        }
        num += (*p - *q).norm_squared();
        den += q.norm_squared();
        kept += 1;
    }
    if kept == 0 {
        return Err(CompareError::NothingLeft);
    }
    Ok(if den > 0.0 {
        (num / den).sqrt()
    } else {
        num.sqrt()
    })
}

/// The relative noise of a Monte Carlo reference image over the bins that
/// [`binned_relative_rmse`] compares: √(Σ_bins ‖σ_bin‖² / Σ_bins ‖b‖²), with
/// σ_bin² = Σ σ_pixel² / n² the variance of a bin's mean of n pixels (pixels
/// independent). An estimate whose image error is below this is within noise.
pub fn binned_noise(
    reference: &HdrImage,
    stderr: &HdrImage,
    bin: u32,
    exclude: Option<&[bool]>,
) -> Result<Real, CompareError> {
    same_size(stderr, reference)?;
    let mut variance = stderr.clone();
    for p in &mut variance.pixels {
        *p = p.map(|s| s * s);
    }
    let (var, b) = (bin_means(&variance, bin), bin_means(reference, bin));
    let n = (bin.max(1) * bin.max(1)) as Real;
    let (mut num, mut den) = (0.0, 0.0);
    for (i, (v, q)) in var.values.iter().zip(&b.values).enumerate() {
        if exclude.is_some_and(|m| m.get(i).copied().unwrap_or(false)) {
            continue;
        }
        // A bin's mean of per-pixel variances, divided by n: the variance of its mean.
        num += v.sum() / n;
        den += q.norm_squared();
    }
    if den > 0.0 {
        Ok((num / den).sqrt())
    } else {
        Err(CompareError::NothingLeft)
    }
}

/// The pixels whose primary ray (through the pixel's centre) first hits an
/// emitting patch of `scene`, row-major, cast against the scene's BVH.
pub fn emitter_pixels(scene: &Scene, camera: &PinholeCamera) -> Vec<bool> {
    let bvh = Bvh::build(&scene.polygons());
    let (w, h) = (camera.width, camera.height);
    let mut mask = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let dir = camera.direction(x as Real + 0.5, y as Real + 0.5);
            let hit = bvh.closest_hit(camera.eye, dir, 0.0, Real::INFINITY, NO_PRIMITIVE);
            mask.push(hit.is_some_and(|h| scene.material_of(h.primitive as usize).is_emitter()));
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
    same_size(estimate, reference)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    fn image(width: u32, height: u32, f: impl Fn(u32, u32) -> Rgb) -> HdrImage {
        let mut img = HdrImage::new(width, height);
        for y in 0..height {
            for x in 0..width {
                img.pixels[(y * width + x) as usize] = f(x, y);
            }
        }
        img
    }

    #[test]
    fn binned_rmse_of_a_scaled_copy_is_the_scale_error() {
        let b = image(8, 8, |x, y| Rgb::new(1.0 + x as Real, 2.0, 0.5 + y as Real));
        assert_eq!(binned_relative_rmse(&b, &b, IMAGE_BIN, None), Ok(0.0));
        let a = image(8, 8, |x, y| b.get(x, y) * 1.1);
        let e = binned_relative_rmse(&a, &b, IMAGE_BIN, None).unwrap();
        assert!((e - 0.1).abs() < 1e-12, "{e}");
    }

    #[test]
    fn binned_rmse_is_over_bin_means_with_excluded_bins_left_out() {
        // 8 × 4 pixels, two 4 × 4 bins. The left bin's reference is 1 with a
        // ±1 checkerboard in the estimate (its mean is exact); the right bin's
        // reference is 2, its estimate 3.
        let b = image(8, 4, |x, _| Rgb::splat(if x < 4 { 1.0 } else { 2.0 }));
        let a = image(8, 4, |x, y| {
            Rgb::splat(if x >= 4 {
                3.0
            } else if (x + y) % 2 == 0 {
                2.0
            } else {
                0.0
            })
        });
        // √(Σ‖a − b‖² / Σ‖b‖²) = √(3·1² / (3·1² + 3·2²)) = √(1/5).
        let e = binned_relative_rmse(&a, &b, 4, None).unwrap();
        assert!((e - (0.2 as Real).sqrt()).abs() < 1e-12, "{e}");
        let e = binned_relative_rmse(&a, &b, 4, Some(&[false, true])).unwrap();
        assert_eq!(e, 0.0, "the right bin left out");
        assert_eq!(
            binned_relative_rmse(&a, &b, 4, Some(&[true, true])),
            Err(CompareError::NothingLeft)
        );
    }

    #[test]
    fn bin_mask_takes_the_eight_neighbours() {
        // 12 × 12 pixels, 3 × 3 bins; one set pixel in the corner bin.
        let mut pixels = vec![false; 144];
        pixels[0] = true;
        let m = bin_mask(&pixels, 12, 12, 4, 1);
        let expected = [
            true, true, false, //
            true, true, false, //
            false, false, false,
        ];
        assert_eq!(m, expected);
        let mut centre = vec![false; 144];
        centre[5 * 12 + 5] = true;
        assert!(bin_mask(&centre, 12, 12, 4, 1).iter().all(|&b| b));
    }

    #[test]
    fn binned_noise_of_iid_pixels_falls_with_the_bin_area() {
        let b = image(8, 8, |_, _| Rgb::splat(1.0));
        let s = image(8, 8, |_, _| Rgb::splat(0.1));
        let n = binned_noise(&b, &s, 4, None).unwrap();
        // Each bin mean's standard error is 0.1 / 4, per channel.
        assert!((n - 0.025).abs() < 1e-12, "{n}");
    }
}
