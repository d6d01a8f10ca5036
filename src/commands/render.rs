//! `radiosity render FILE.ply`: any view of a solved mesh, without solving again.

use anyhow::{Context, bail};
use clap::Args;
use radiosity::math::{Real, Vec3};
use radiosity::mesh::ply;
use radiosity::render::{
    GatherOptions, Gatherer, HdrImage, MeshRenderer, PinholeCamera, RenderOptions, ToneMap,
};
use radiosity::scene::{self, Camera, LoadOptions, SceneSpec};
use std::path::PathBuf;
use std::time::Instant;

/// Parses `X,Y,Z`.
pub fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let v: Vec<Real> = s
        .split(',')
        .map(|t| t.trim().parse::<Real>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("`{s}` is not X,Y,Z (three numbers separated by commas)"))?;
    match v.as_slice() {
        [x, y, z] => Ok(Vec3::new(*x, *y, *z)),
        _ => Err(format!("`{s}` has {} numbers; expected X,Y,Z", v.len())),
    }
}

/// Parses `WxH`.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}` is not WxH (e.g. 512x512)"))?;
    let w = w
        .trim()
        .parse()
        .map_err(|_| format!("bad width in `{s}`"))?;
    let h = h
        .trim()
        .parse()
        .map_err(|_| format!("bad height in `{s}`"))?;
    Ok((w, h))
}

/// Camera options shared by `render` and `reference`; each one given replaces
/// the corresponding part of the scene's (or file's) camera.
#[derive(Debug, Clone, Args)]
pub struct CameraArgs {
    /// Eye point X,Y,Z (default: the scene's camera).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub eye: Option<Vec3>,
    /// Point looked at X,Y,Z (default: the scene's camera).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub look_at: Option<Vec3>,
    /// Up direction X,Y,Z (default: the scene's camera, else 0,1,0).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub up: Option<Vec3>,
    /// Vertical field of view in degrees (default: the scene's camera, else 45).
    #[arg(long)]
    pub fov: Option<Real>,
    /// Image size WxH.
    #[arg(long, value_parser = parse_size, default_value = "512x512")]
    pub size: (u32, u32),
}

impl CameraArgs {
    /// The checked camera: `base` with the given options applied.
    pub fn camera(&self, base: Option<Camera>, what: &str) -> anyhow::Result<PinholeCamera> {
        let cam = match (base, self.eye, self.look_at) {
            (Some(b), eye, look_at) => Camera {
                eye: eye.unwrap_or(b.eye),
                look_at: look_at.unwrap_or(b.look_at),
                up: self.up.unwrap_or(b.up),
                fov_y_degrees: self.fov.unwrap_or(b.fov_y_degrees),
            },
            (None, Some(eye), Some(look_at)) => Camera {
                eye,
                look_at,
                up: self.up.unwrap_or(Vec3::Y),
                fov_y_degrees: self.fov.unwrap_or(45.0),
            },
            (None, _, _) => {
                bail!("{what} has no camera: pass --eye X,Y,Z and --look-at X,Y,Z")
            }
        };
        let (w, h) = self.size;
        Ok(PinholeCamera::new(&cam, w, h)?)
    }
}

/// Render a solved mesh (PLY) from any camera.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The solved mesh, as `radiosity solve … --save FILE.ply` writes it.
    pub file: PathBuf,
    /// The camera (default: the one stored in the file).
    #[command(flatten)]
    pub camera: CameraArgs,
    /// N × N stratified samples per pixel.
    #[arg(long, default_value_t = 4)]
    pub aa: u32,
    /// Exposure in stops for PNG output (radiance × 2^E).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub exposure: Real,
    /// Seed of the sample jitter.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output image: .png (tone-mapped sRGB), .exr or .pfm (linear radiance).
    #[arg(long)]
    pub out: PathBuf,
    /// No progress bar (it is drawn only when stderr is a terminal).
    #[arg(long)]
    pub quiet: bool,
    /// A final gather: direct light computed exactly at each pixel's visible
    /// point, one bounce of indirect light read from the mesh (needs the scene).
    #[command(flatten)]
    pub gather: GatherArgs,
    /// The scene the mesh was solved from, for --gather: a preset or an .obj
    /// path (default: the scene named in the file's header).
    #[arg(long, value_name = "SCENE")]
    pub scene: Option<String>,
    /// With --scene: the solve kept the input patches (`solve --keep-patches`).
    #[arg(long)]
    pub keep_patches: bool,
}

/// The final-gather options shared by `render` and `solve`.
#[derive(Debug, Clone, Args)]
pub struct GatherArgs {
    /// Render by final gather instead of reading the mesh's radiance.
    #[arg(long)]
    pub gather: bool,
    /// With --gather: cosine-distributed rays per camera sample for the indirect light.
    #[arg(long, value_name = "N", default_value_t = GatherOptions::default().rays)]
    pub gather_rays: u32,
    /// With --gather: K × K shadow rays per emitter per camera sample (0:
    /// visibility off, right only where nothing occludes the emitters).
    #[arg(long, value_name = "K", default_value_t = GatherOptions::default().shadow_side)]
    pub shadow_rays: u32,
}

impl GatherArgs {
    /// The gather's options, `None` without --gather.
    pub fn options(&self) -> anyhow::Result<Option<GatherOptions>> {
        if !self.gather {
            return Ok(None);
        }
        Ok(Some(GatherOptions {
            rays: self.gather_rays,
            shadow_side: self.shadow_rays,
        }))
    }
}

/// Runs `radiosity render`.
pub fn run(args: &RenderArgs) -> anyhow::Result<()> {
    if args.aa == 0 {
        bail!("--aa 0 takes no samples: pass --aa 1 or more");
    }
    HdrImage::check_extension(&args.out)?;
    let t0 = Instant::now();
    let file = ply::read(&args.file)?;
    let load = t0.elapsed().as_secs_f64();
    let cam = args
        .camera
        .camera(file.camera, &args.file.display().to_string())?;
    let t1 = Instant::now();
    let renderer = MeshRenderer::new(&file.mesh);
    let bvh = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let opts = RenderOptions {
        aa: args.aa,
        seed: args.seed,
        ..Default::default()
    };
    let bar = super::progress_bar::Bar::new(args.quiet);
    let r = match args.gather.options()? {
        None => renderer.render_watched(&cam, &opts, &bar),
        Some(g) => {
            let named = file
                .comments
                .iter()
                .find_map(|c| c.strip_prefix("scene "))
                .map(|s| s.trim().to_string());
            let Some(source) = args.scene.clone().or(named) else {
                bail!(
                    "--gather needs the scene {} was solved from: pass --scene SCENE",
                    args.file.display()
                );
            };
            let spec: SceneSpec = source.parse()?;
            let options = LoadOptions {
                split_near_faces: !args.keep_patches,
            };
            let scene = scene::load_with(&spec, &options)
                .with_context(|| {
                    format!(
                        "loading scene `{source}` for --gather (pass --scene SCENE, the one {} was solved from)",
                        args.file.display()
                    )
                })?
                .scene;
            let gatherer = Gatherer::new(&file.mesh, &scene)?;
            gatherer.render(&cam, &opts, &g, &bar)
        }
    };
    bar.finish();
    let render = t2.elapsed().as_secs_f64();
    r.image.save(
        &args.out,
        &ToneMap {
            exposure: args.exposure,
        },
    )?;
    println!(
        "{}: {} triangles, {}x{} at {}x{} samples/pixel: render {render:.3} s (BVH {bvh:.3} s, load {load:.3} s) -> {}",
        args.file.display(),
        file.mesh.triangles.len(),
        cam.width,
        cam.height,
        args.aa,
        args.aa,
        args.out.display()
    );
    if let Some(solve) = file.comments.iter().find_map(|c| {
        c.strip_prefix("solve_seconds ")?
            .trim()
            .parse::<Real>()
            .ok()
    }) {
        println!(
            "solve took {solve:.3} s: this view cost {:.1}% of it",
            100.0 * (bvh + render) / solve.max(1e-9)
        );
    }
    let bg = r.background_pixels();
    if bg > 0 {
        println!("{bg} pixels see (some) black background");
    }
    Ok(())
}
