//! `radiosity compare A B`: the error of A against the reference B, for two HDR
//! images (.exr / .pfm) or two `surfaces` JSON files (a run record or a bare list).

use anyhow::{Context, bail};
use clap::Args;
use radiosity::math::Real;
use radiosity::output::RunRecord;
use radiosity::render::HdrImage;
use radiosity::render::compare::{CompareOptions, compare_images, compare_surfaces};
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
        }
        _ => bail!("compare two images (.exr/.pfm) or two JSON files, not one of each"),
    }
    Ok(())
}
