//! What `radiosity solve` writes besides its table: the conforming mesh (PLY or
//! OBJ), an image from the scene's camera, and a convergence plot. Each is
//! optional; the default run (`cargo run --release`) asks for all of them.

use super::render::{GatherArgs, parse_size};
use anyhow::{Context, bail};
use clap::Args;
use radiosity::experiment::plot;
use radiosity::live::SnapshotImage;
use radiosity::math::Real;
use radiosity::mesh::{self, MeshOptions, Reconstruction, SaveOptions};
use radiosity::render::{self, RenderOptions, ToneMap};
use radiosity::scene::Scene;
use radiosity::solution::Solution;
use radiosity::solve::SolveReport;
use std::path::PathBuf;

/// Output options of `radiosity solve`.
#[derive(Debug, Args)]
pub struct SolveOutputArgs {
    /// Write the solved, conforming mesh (positions, radiance per vertex, faces
    /// with their surface) as PLY (`.ply`) or OBJ with vertex colours (`.obj`).
    #[arg(long)]
    pub save: Option<PathBuf>,
    /// Flat radiance per element in the saved mesh and image, instead of smooth
    /// vertex radiance (default: smooth).
    #[arg(long)]
    pub flat: bool,
    /// Smooth radiance is shared across input polygons of one material whose
    /// normals differ by less than DEG degrees (0: not across polygons).
    #[arg(long, value_name = "DEG", default_value_t = mesh::DEFAULT_CREASE_ANGLE)]
    pub crease_angle: Real,
    /// Render the solution from the scene's camera to this image (.png, .exr, .pfm).
    #[arg(long)]
    pub image: Option<PathBuf>,
    /// Image size WxH (default: 512x512).
    #[arg(long, value_parser = parse_size, default_value = "512x512")]
    pub size: (u32, u32),
    /// N × N stratified samples per pixel (default: 4).
    #[arg(long, default_value_t = 4)]
    pub aa: u32,
    /// The image by final gather (direct light exact at each pixel).
    #[command(flatten)]
    pub gather: GatherArgs,
    /// Exposure in stops for PNG output (default: 0).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub exposure: Real,
    /// Plot the convergence history (relative residual against iteration) to
    /// FILE.svg and FILE.png (or just one, by extension).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// The image settings of snapshots: the same size, samples, reconstruction,
/// exposure and gather as `--image`, from `camera`, as PNG.
pub fn snapshot_image(
    args: &SolveOutputArgs,
    camera: radiosity::scene::Camera,
) -> anyhow::Result<SnapshotImage> {
    Ok(SnapshotImage {
        camera,
        size: args.size,
        render: render_options(args)?,
        mesh: mesh_options(args)?,
        tone: ToneMap {
            exposure: args.exposure,
        },
        gather: args.gather.options()?,
        extension: "png".to_string(),
    })
}

/// The ray casting `--aa` asks for.
fn render_options(args: &SolveOutputArgs) -> anyhow::Result<RenderOptions> {
    if args.aa == 0 {
        bail!("--aa 0 takes no samples: pass --aa 1 or more");
    }
    Ok(RenderOptions {
        aa: args.aa,
        ..RenderOptions::default()
    })
}

/// The mesh reconstruction `--flat` and `--crease-angle` ask for.
fn mesh_options(args: &SolveOutputArgs) -> anyhow::Result<MeshOptions> {
    if !(0.0..=180.0).contains(&args.crease_angle) {
        bail!(
            "--crease-angle {} is not an angle in [0, 180] degrees",
            args.crease_angle
        );
    }
    Ok(MeshOptions {
        reconstruction: if args.flat {
            Reconstruction::Flat
        } else {
            Reconstruction::Smooth
        },
        crease_angle: args.crease_angle,
    })
}

/// Writes the outputs asked for, printing one line per file.
pub fn write(
    scene: &Scene,
    method: &str,
    solution: &Solution,
    report: &SolveReport,
    args: &SolveOutputArgs,
) -> anyhow::Result<()> {
    let opts = render_options(args)?;
    let mesh_options = mesh_options(args)?;
    let needs_mesh = args.save.is_some() || args.image.is_some();
    let mesh = if needs_mesh {
        Some(mesh::build(scene, solution, &mesh_options)?)
    } else {
        None
    };
    if let (Some(path), Some(m)) = (&args.save, &mesh) {
        let is_obj = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("obj"));
        if is_obj {
            let names: Vec<String> = scene.surfaces.iter().map(|s| s.name.clone()).collect();
            mesh::obj::write(path, m, &names)
                .with_context(|| format!("writing {}", path.display()))?;
        } else {
            let opts = SaveOptions {
                mesh: mesh_options,
                solve_seconds: Some(report.stats.seconds.total),
                ..SaveOptions::default()
            };
            mesh::save_solution_ply(scene, solution, path, &opts)?;
        }
        println!(
            "wrote {} ({} vertices, {} triangles)",
            path.display(),
            m.positions.len(),
            m.triangles.len()
        );
    }
    if let (Some(path), Some(m)) = (&args.image, &mesh) {
        let Some(camera) = scene.camera else {
            bail!(
                "scene `{}` has no camera: save the mesh with --save FILE.ply and use \
                 `radiosity render FILE.ply --eye X,Y,Z --look-at X,Y,Z`",
                scene.name
            );
        };
        let tone = ToneMap {
            exposure: args.exposure,
        };
        let gather = args.gather.options()?;
        let (_, seconds) = render::render_to_file(
            m,
            &camera,
            args.size,
            &opts,
            gather.as_ref().map(|g| (scene, g)),
            &tone,
            path,
        )?;
        println!(
            "wrote {} ({}x{}, {}x{} samples per pixel, rendered in {:.3} s against a {:.3} s solve)",
            path.display(),
            args.size.0,
            args.size.1,
            args.aa,
            args.aa,
            seconds,
            report.stats.seconds.total
        );
    }
    if let Some(path) = &args.plot {
        let points: Vec<(f64, f64)> = report
            .history
            .iter()
            .filter(|r| r.residual > 0.0 && r.residual.is_finite())
            .map(|r| (r.iteration as f64, r.residual))
            .collect();
        if points.is_empty() {
            eprintln!("warning: no residual history to plot ({method})");
        } else {
            plot::convergence(
                path,
                &[(method, points)],
                &plot::column_label("iteration"),
                &plot::column_label("residual"),
                false,
                true,
            )?;
            println!("wrote {} (convergence plot)", path.display());
        }
    }
    Ok(())
}
