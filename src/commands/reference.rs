//! `radiosity reference [SCENE]`: the path-traced reference image and per-surface radiance.

use super::render::CameraArgs;
use super::scene_args::SceneArgs;
use anyhow::{Context, bail};
use clap::Args;
use radiosity::io::write_atomic;
use radiosity::math::{Real, Rgb};
use radiosity::output::RunRecord;
use radiosity::render::path_tracer::{PathTracer, PathTracerOptions};
use radiosity::render::{HdrImage, ToneMap};
use radiosity::solve::Stats;
use std::path::PathBuf;
use std::time::Instant;

/// Path-trace a scene: an HDR image and each surface's mean radiance.
#[derive(Debug, Args)]
pub struct ReferenceArgs {
    /// The scene.
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Paths per pixel.
    #[arg(long, default_value_t = 64)]
    pub spp: u32,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Sample points per surface for the per-surface means.
    #[arg(long, default_value_t = 4096)]
    pub surface_samples: u32,
    /// The camera (default: the scene's).
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Exposure in stops for PNG output.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub exposure: Real,
    /// Output image (.exr, .pfm or .png); none: no image is rendered.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Output JSON run record with the `surfaces` list.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// No progress bar (it is drawn only when stderr is a terminal).
    #[arg(long)]
    pub quiet: bool,
}

/// Runs `radiosity reference`.
pub fn run(args: &ReferenceArgs) -> anyhow::Result<()> {
    let scene = args.scene.load()?;
    let opts = PathTracerOptions {
        spp: args.spp,
        seed: args.seed,
        surface_samples: args.surface_samples,
        ..Default::default()
    };
    if args.spp == 0 || args.surface_samples == 0 {
        bail!("--spp and --surface-samples must be at least 1");
    }
    if let Some(out) = &args.out {
        HdrImage::check_extension(out)?;
    }
    let t0 = Instant::now();
    let pt = PathTracer::new(&scene);
    let bar = super::progress_bar::Bar::new(args.quiet);
    let mut rays = 0;
    if let Some(out) = &args.out {
        let cam = args.camera.camera(scene.camera, &scene.name)?;
        let t = Instant::now();
        let img = pt.render_watched(&cam, &opts, &bar);
        bar.finish();
        let secs = t.elapsed().as_secs_f64();
        rays = img.rays;
        let paths = cam.width as Real * cam.height as Real * args.spp as Real;
        img.image.save(
            out,
            &ToneMap {
                exposure: args.exposure,
            },
        )?;
        println!(
            "{}x{} at {} spp in {secs:.2} s ({:.0} paths/s, {:.0} rays/s) -> {}",
            cam.width,
            cam.height,
            args.spp,
            paths / secs,
            rays as Real / secs,
            out.display()
        );
    }
    let t = Instant::now();
    let surfaces = pt.surface_radiance_watched(&opts, &bar);
    bar.finish();
    println!(
        "per-surface means, {} samples each, in {:.2} s:",
        args.surface_samples,
        t.elapsed().as_secs_f64()
    );
    println!(
        "{:<20} {:>30}  {:>26}",
        "surface", "radiance (r, g, b)", "std. error"
    );
    for s in &surfaces {
        let l = s.radiance;
        let e = s.stderr.unwrap_or(Rgb::ZERO);
        println!(
            "{:<20} {:>9.5} {:>9.5} {:>9.5}   {:>8.5} {:>8.5} {:>8.5}",
            s.name, l[0], l[1], l[2], e[0], e[1], e[2]
        );
    }
    if let Some(json) = &args.json {
        let mut params = serde_json::Map::new();
        params.insert("spp".into(), args.spp.into());
        params.insert("seed".into(), args.seed.into());
        params.insert("surface_samples".into(), args.surface_samples.into());
        params.insert("max_depth".into(), opts.max_depth.into());
        params.insert("rr_depth".into(), opts.rr_depth.into());
        let mut stats = Stats {
            rays,
            ..Default::default()
        };
        stats.seconds.total = t0.elapsed().as_secs_f64();
        let record = RunRecord {
            scene: scene.name.clone(),
            method: "path-tracer".to_string(),
            params,
            stats,
            surfaces,
            history: Vec::new(),
        };
        write_atomic(json, &serde_json::to_vec_pretty(&record)?)
            .with_context(|| format!("writing {}", json.display()))?;
        println!("-> {}", json.display());
    }
    Ok(())
}
