//! `radiosity compare A B`: the error of A against the reference B, for two HDR
//! images (.exr / .pfm) or two `surfaces` JSON files (a run record or a bare list).
//! For images it also prints the figure the experiments and the README use:
//! the relative RMSE of 4 × 4-pixel bin means, the emitter's bins (found by
//! the scene's camera with `--scene`, or by `--mask-above`) and their
//! neighbours left out, with the reference's noise over the same bins when
//! `--stderr` gives its standard-error image.

use anyhow::{Context, bail};
use clap::Args;
use radiosity::math::Real;
use radiosity::output::RunRecord;
use radiosity::render::compare::{
    self, CompareOptions, IMAGE_BIN, compare_images, compare_surfaces,
};
use radiosity::render::{HdrImage, PinholeCamera};
use radiosity::scene::{self, SceneSpec};
use radiosity::solution::SurfaceRadiance;
use std::path::{Path, PathBuf};

/// Compare a result with a reference: images or per-surface radiance.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The estimate (.exr, .pfm or .json).
    pub a: PathBuf,
    /// The reference (same kind as A).
    pub b: PathBuf,
    /// Leave out pixels brighter than this luminance in either image (the
    /// emitter), with their neighbours.
    #[arg(long)]
    pub mask_above: Option<Real>,
    /// How many pixels around each bright pixel to leave out as well.
    #[arg(long, default_value_t = 1)]
    pub mask_dilate: u32,
    /// Surfaces to leave out of a JSON comparison (repeatable; e.g. `--exclude
    /// light`, whose radiance otherwise dominates the area-weighted overall error).
    #[arg(long)]
    pub exclude: Vec<String>,
    /// Images: the scene they show (a preset or an .obj path), whose camera
    /// finds the emitter's pixels; the binned error leaves out their bins and
    /// the bins around them.
    #[arg(long)]
    pub scene: Option<String>,
    /// Images: the side of the square bins of the binned relative RMSE, in pixels.
    #[arg(long, default_value_t = IMAGE_BIN)]
    pub bin: u32,
    /// Images: the reference's per-pixel standard error (.exr / .pfm), for
    /// its noise over the same bins.
    #[arg(long)]
    pub stderr: Option<PathBuf>,
}

/// The bins the binned error leaves out: those holding an emitter pixel of
/// `scene`'s camera, or (without a scene) a pixel brighter than
/// `mask_above`, and their 8 neighbours.
fn excluded_bins(
    args: &CompareArgs,
    a: &HdrImage,
    b: &HdrImage,
) -> anyhow::Result<Option<Vec<bool>>> {
    let pixels = match (&args.scene, args.mask_above) {
        (Some(source), _) => {
            let spec: SceneSpec = source.parse()?;
            let scene = scene::load(&spec)
                .with_context(|| format!("loading scene `{source}` for the emitter mask"))?
                .scene;
            let Some(camera) = scene.camera else {
                bail!(
                    "scene `{source}` has no camera: the emitter's pixels are unknown (leave out --scene, or use --mask-above)"
                );
            };
            let camera = PinholeCamera::new(&camera, b.width, b.height)?;
            let pixels = compare::emitter_pixels(&scene, &camera);
            let bins = compare::bin_mask(&pixels, b.width, b.height, args.bin, 1);
            if bins.iter().all(|&x| x) {
                bail!(
                    "the emitters of scene `{source}` fill every bin (and its neighbours) of the camera's view: nothing is left to compare; leave out --scene"
                );
            }
            return Ok(Some(bins));
        }
        (None, Some(threshold)) => compare::bright_mask(a, b, threshold, 0),
        (None, None) => return Ok(None),
    };
    Ok(Some(compare::bin_mask(
        &pixels, b.width, b.height, args.bin, 1,
    )))
}

fn load_surfaces(path: &Path) -> anyhow::Result<Vec<SurfaceRadiance>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    if let Ok(record) = serde_json::from_str::<RunRecord>(&text) {
        return Ok(record.surfaces);
    }
    #[derive(serde::Deserialize)]
    struct Surfaces {
        surfaces: Vec<SurfaceRadiance>,
    }
    if let Ok(s) = serde_json::from_str::<Surfaces>(&text) {
        return Ok(s.surfaces);
    }
    serde_json::from_str::<Vec<SurfaceRadiance>>(&text).with_context(|| {
        format!(
            "{}: neither a run record nor a list of {{name, area, radiance}} surfaces",
            path.display()
        )
    })
}

/// Runs `radiosity compare`.
pub fn run(args: &CompareArgs) -> anyhow::Result<()> {
    let is_json = |p: &Path| {
        p.extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    };
    match (is_json(&args.a), is_json(&args.b)) {
        (true, true) => {
            let keep = |v: Vec<SurfaceRadiance>| -> Vec<SurfaceRadiance> {
                v.into_iter()
                    .filter(|s| !args.exclude.contains(&s.name))
                    .collect()
            };
            let a = keep(load_surfaces(&args.a)?);
            let b = keep(load_surfaces(&args.b)?);
            let c = compare_surfaces(&a, &b);
            println!(
                "{:<20} {:>30}  {:>30}  {:>9}",
                "surface", "A", "B", "rel. err"
            );
            for p in &c.pairs {
                println!(
                    "{:<20} {:>9.5} {:>9.5} {:>9.5}   {:>9.5} {:>9.5} {:>9.5}  {:>8.2}%",
                    p.name,
                    p.estimate[0],
                    p.estimate[1],
                    p.estimate[2],
                    p.reference[0],
                    p.reference[1],
                    p.reference[2],
                    100.0 * p.relative
                );
            }
            for n in &c.unmatched {
                println!("{n:<20} (in only one file)");
            }
            println!(
                "overall (area-weighted relative L2): {:.3}%   worst surface: {:.3}%",
                100.0 * c.overall,
                100.0 * c.max_relative
            );
        }
        (false, false) => {
            if !args.exclude.is_empty() {
                bail!("--exclude applies to JSON surface comparisons, not images");
            }
            let a = HdrImage::load(&args.a)?;
            let b = HdrImage::load(&args.b)?;
            let opts = CompareOptions {
                mask_above: args.mask_above,
                mask_dilate: args.mask_dilate,
                ..Default::default()
            };
            let m = compare_images(&a, &b, &opts)?;
            println!(
                "{} vs {}: {} pixels compared, {} masked",
                args.a.display(),
                args.b.display(),
                m.pixels,
                m.masked
            );
            println!(
                "RMSE {:.5} (reference mean {:.5}), relative L1 {:.3}%, 99th percentile relative error {:.3}%",
                m.rmse,
                m.reference_mean,
                100.0 * m.relative_l1,
                100.0 * m.p99_relative
            );
            let excluded = excluded_bins(args, &a, &b)?;
            let left_out = excluded
                .as_ref()
                .map_or(0, |m| m.iter().filter(|&&x| x).count());
            let bins = a.width.div_ceil(args.bin.max(1)) * a.height.div_ceil(args.bin.max(1));
            let error = compare::binned_relative_rmse(&a, &b, args.bin, excluded.as_deref())?;
            let noise = match &args.stderr {
                Some(path) => {
                    let stderr = HdrImage::load(path)?;
                    let n = compare::binned_noise(&b, &stderr, args.bin, excluded.as_deref())?;
                    format!(" (reference noise {:.3}%)", 100.0 * n)
                }
                None => String::new(),
            };
            println!(
                "binned relative RMSE ({bin} × {bin}-pixel bins, {left_out} of {bins} left out): {:.3}%{noise}",
                100.0 * error,
                bin = args.bin.max(1),
            );
        }
        _ => bail!("compare two images (.exr/.pfm) or two JSON files, not one of each"),
    }
    Ok(())
}
