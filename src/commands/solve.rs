//! `radiosity solve`: solve a scene with one method, print the per-surface mean
//! radiance and the run's statistics, and optionally write the JSON run record
//! of DESIGN.md.

use super::scene_args::SceneArgs;
use anyhow::Context;
use clap::Args;
use radiosity::classic::{self, ClassicConfig};
use radiosity::hierarchy::{self, HierarchyConfig, MinArea};
use radiosity::io::write_atomic;
use radiosity::live::SnapshotWriter;
use radiosity::math::Rgb;
use radiosity::output::RunRecord;
use radiosity::params::{
    ClassicParams, HierarchyParams, MethodKind, MethodParams, RelaxationParams, SeedParams,
    StopParams,
};
use radiosity::scene::Scene;
use radiosity::solution::{Solution, SurfaceRadiance, surface_error};
use radiosity::solve::{RunHooks, SolveReport, SolveView, SolvedVector, SurfaceErrorFn, Watch};
use std::path::PathBuf;

/// Options of `radiosity solve`. The method's options are the library's
/// parameter groups (`radiosity::params`), so each has the name, default and
/// description that experiment specs and run records use.
#[derive(Debug, Args)]
pub struct SolveArgs {
    /// The scene: a preset with its parameters, or an OBJ file.
    #[command(flatten)]
    pub scene: SceneArgs,
    /// The method: hierarchical, or a classical jacobi, gauss-seidel, sor,
    /// direct or progressive.
    #[arg(long, default_value_t = MethodKind::GaussSeidel)]
    pub method: MethodKind,
    /// When iterations stop.
    #[command(flatten)]
    pub stop: StopParams,
    /// Over-relaxation (sor; hierarchical with --iteration sor).
    #[command(flatten)]
    pub relaxation: RelaxationParams,
    /// The seed.
    #[command(flatten)]
    pub seed: SeedParams,
    /// The classical methods' mesh, kernel and matrix.
    #[command(flatten)]
    pub classic: ClassicParams,
    /// Hierarchical radiosity's refinement and links.
    #[command(flatten)]
    pub hierarchy: HierarchyParams,
    /// A run record (e.g. of `--method direct --json FILE`) whose per-surface
    /// radiance is the reference: the history then records the error against it.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Write the run record (DESIGN.md's JSON schema) to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// No progress bar (it is drawn only when stderr is a terminal).
    #[arg(long)]
    pub quiet: bool,
    /// The mesh, image and plot to write.
    #[command(flatten)]
    pub outputs: super::solve_outputs::SolveOutputArgs,
    /// Every N steps (iterations, or shots of progressive refinement), write
    /// an image from the scene's camera and the per-surface radiance into
    /// the --snapshots folder (as `step_00000N.png` and `.json`).
    #[arg(long, value_name = "N", requires = "snapshots")]
    pub snapshot_every: Option<usize>,
    /// The folder of the snapshots (created if missing).
    #[arg(long, value_name = "DIR", requires = "snapshot_every")]
    pub snapshots: Option<PathBuf>,
}

impl SolveArgs {
    /// The method's parameters as the command line gives them.
    pub fn params(&self) -> MethodParams {
        MethodParams {
            stop: self.stop.clone(),
            relaxation: self.relaxation.clone(),
            seed: self.seed.clone(),
            classic: self.classic.clone(),
            hierarchy: self.hierarchy.clone(),
            ..MethodParams::default()
        }
    }
}

/// What any method's run hands to the printing and JSON code.
pub struct Outcome {
    /// The method's name as the JSON gives it.
    pub method: String,
    /// The method's parameters.
    pub params: serde_json::Map<String, serde_json::Value>,
    /// The solved elements.
    pub solution: Solution,
    /// History and statistics.
    pub report: SolveReport,
    /// Warnings to print.
    pub warnings: Vec<String>,
    /// The finished solve's state, kept when a watch was given (the live
    /// viewer answers link queries from it).
    pub resident: Option<Box<dyn SolveView + Send>>,
}

/// Per-surface reference radiance from a run record, matched to the scene's
/// surfaces by name.
fn load_reference(scene: &Scene, path: &std::path::Path) -> anyhow::Result<Vec<Rgb>> {
    let text =
        std::fs::read(path).with_context(|| format!("reading reference {}", path.display()))?;
    let record: RunRecord = serde_json::from_slice(&text).with_context(|| {
        format!(
            "{}: not a run record (radiosity solve --json)",
            path.display()
        )
    })?;
    scene
        .surfaces
        .iter()
        .map(|s| {
            record
                .surfaces
                .iter()
                .find(|r| r.name == s.name)
                .map(|r| r.radiance)
                .with_context(|| {
                    format!(
                        "{}: no surface `{}` of scene `{}` in the reference",
                        path.display(),
                        s.name,
                        scene.name
                    )
                })
        })
        .collect()
}

/// Solves `scene` with the method and parameters the command line gives.
/// The record's parameters are the method's keys, with the values the solve
/// resolved (ε, the smallest area, the longest edge, the shot cap) filled in.
pub(crate) fn solve_with(
    scene: &Scene,
    args: &SolveArgs,
    watch: Option<&dyn Watch>,
) -> anyhow::Result<Outcome> {
    let kind = args.method;
    let params = args.params();
    let reference = args
        .reference
        .as_ref()
        .map(|p| load_reference(scene, p))
        .transpose()?
        .map(|r| radiosity::solution::reference_surfaces(scene, &r));
    let error = |s: &[SurfaceRadiance]| surface_error(s, reference.as_deref().unwrap_or(&[]));
    let error = reference.is_some().then_some(&error as SurfaceErrorFn);
    let bar = super::progress_bar::Bar::new(args.quiet);
    let hooks = RunHooks {
        error,
        progress: Some(&bar),
        watch,
    };
    let mut record = params.to_json(kind);
    match kind {
        MethodKind::Hierarchical => {
            let config = HierarchyConfig::from_params(&params)?;
            record.insert("eps".into(), config.eps.into());
            let (key, value) = match config.min_area {
                MinArea::Absolute(a) => ("min_area", a),
                MinArea::Fraction(f) => ("min_area_fraction", f),
            };
            record.insert(key.into(), value.into());
            record.insert("max_iterations".into(), config.stop.max_iterations.into());
            let run = hierarchy::run_with(scene, &config, hooks);
            bar.finish();
            let run = run.with_context(|| format!("hierarchical solve of `{}`", scene.name))?;
            let resident = watch.map(|_| {
                Box::new(hierarchy::SolvedHierarchy::new(run.hierarchy))
                    as Box<dyn SolveView + Send>
            });
            Ok(Outcome {
                method: kind.name().to_string(),
                params: record,
                solution: run.solution,
                report: run.report,
                warnings: Vec::new(),
                resident,
            })
        }
        MethodKind::FormFactor => anyhow::bail!(
            "form-factor is an experiment kind, not a solve method: use `radiosity formfactor`"
        ),
        _ => {
            let config = ClassicConfig::from_params(kind, &params, scene)?;
            let run = classic::run_with(scene, &config, hooks);
            bar.finish();
            let run = run?;
            record.insert("max_edge".into(), run.max_edge.into());
            record.insert("max_iterations".into(), config.stop.max_iterations.into());
            if kind == MethodKind::Sor {
                record.insert("omega".into(), params.relaxation.omega().into());
            }
            let resident = watch.map(|_| {
                Box::new(SolvedVector {
                    solution: run.solution.clone(),
                    system: run.matrix,
                    unshot: run.unshot,
                }) as Box<dyn SolveView + Send>
            });
            Ok(Outcome {
                method: kind.name().to_string(),
                params: record,
                solution: run.solution,
                report: run.report,
                warnings: run.warnings,
                resident,
            })
        }
    }
}

/// The snapshot writer `--snapshot-every N --snapshots DIR` asks for.
pub(crate) fn snapshot_writer<'a>(
    scene: &'a Scene,
    args: &SolveArgs,
) -> anyhow::Result<Option<SnapshotWriter<'a>>> {
    let (Some(every), Some(dir)) = (args.snapshot_every, &args.snapshots) else {
        return Ok(None);
    };
    let Some(camera) = scene.camera else {
        anyhow::bail!(
            "scene `{}` has no camera, and snapshots are images from it: add a camera to the \
             scene, or watch the solve with `radiosity view`",
            scene.name
        );
    };
    let image = super::solve_outputs::snapshot_image(&args.outputs, camera)?;
    Ok(Some(SnapshotWriter::new(
        scene,
        args.method.name(),
        every,
        dir,
        image,
    )?))
}

/// Writes the run record of `outcome` (DESIGN.md's JSON schema) to `path`.
pub(crate) fn write_record(
    scene: &Scene,
    outcome: &Outcome,
    path: &std::path::Path,
) -> anyhow::Result<()> {
    let record = RunRecord {
        scene: scene.name.clone(),
        method: outcome.method.clone(),
        params: outcome.params.clone(),
        stats: outcome.report.stats,
        surfaces: outcome.solution.surface_radiance(scene),
        history: outcome.report.history.clone(),
    };
    let bytes = serde_json::to_vec_pretty(&record)?;
    write_atomic(path, &bytes).with_context(|| format!("writing {}", path.display()))
}

/// Runs `radiosity solve`.
pub fn run(args: SolveArgs) -> anyhow::Result<()> {
    let scene = args.scene.load()?;
    let snapshots = snapshot_writer(&scene, &args)?;
    let outcome = solve_with(&scene, &args, snapshots.as_ref().map(|w| w as &dyn Watch))?;
    if let Some(w) = snapshots {
        let files = w.finish()?;
        println!(
            "wrote {} snapshots into {}",
            files.len() / 2,
            args.snapshots
                .as_deref()
                .unwrap_or(std::path::Path::new("."))
                .display()
        );
    }
    for w in &outcome.warnings {
        eprintln!("warning: {w}");
    }
    let surfaces = outcome.solution.surface_radiance(&scene);
    print_table(&scene, &outcome, &surfaces);
    if let Some(path) = &args.json {
        write_record(&scene, &outcome, path)?;
        println!("wrote {}", path.display());
    }
    super::solve_outputs::write(
        &scene,
        &outcome.method,
        &outcome.solution,
        &outcome.report,
        &args.outputs,
    )?;
    Ok(())
}

fn print_table(
    scene: &Scene,
    outcome: &Outcome,
    surfaces: &[radiosity::solution::SurfaceRadiance],
) {
    println!(
        "{} · {} · mean outgoing radiance L = B/π (W·sr⁻¹·m⁻²)",
        scene.name, outcome.method
    );
    let width = surfaces
        .iter()
        .map(|s| s.name.len())
        .max()
        .unwrap_or(7)
        .max(7);
    println!(
        "{:width$}  {:>12}  {:>10}  {:>10}  {:>10}",
        "surface", "area", "L red", "L green", "L blue"
    );
    for s in surfaces {
        println!(
            "{:width$}  {:>12.6e}  {:>10.6}  {:>10.6}  {:>10.6}",
            s.name, s.area, s.radiance[0], s.radiance[1], s.radiance[2]
        );
    }
    let st = &outcome.report.stats;
    let last = outcome.report.history.last();
    let leaf_links = if st.leaf_links > 0 {
        format!(" · leaf links {}", st.leaf_links)
    } else {
        String::new()
    };
    let clusters = if st.clusters > 0 {
        format!(
            " · clusters {} · cluster links {} ({} B each)",
            st.clusters,
            st.cluster_links,
            radiosity::hierarchy::Clusters::LINK_BYTES
        )
    } else {
        String::new()
    };
    println!(
        "patches {} · elements {} · links {} ({} B each){leaf_links}{clusters} · form factors {} · rays {}",
        st.patches, st.elements, st.links, st.link_bytes, st.form_factor_evals, st.rays
    );
    let measure = match last {
        Some(r) => match r.unshot {
            Some(u) => format!("unshot fraction {u:.3e}, residual {:.3e}", r.residual),
            None => format!("residual {:.3e}", r.residual),
        },
        None => "no iterations".to_string(),
    };
    let measure = match last.and_then(|r| r.error) {
        Some(e) => format!("{measure}, error vs reference {e:.3e}"),
        None => measure,
    };
    println!(
        "iterations {} · {} · {}",
        st.iterations,
        if outcome.report.converged {
            "converged"
        } else {
            "not converged"
        },
        measure
    );
    println!(
        "seconds: setup {:.3} · refine {:.3} · solve {:.3} · total {:.3}",
        st.seconds.setup, st.seconds.refine, st.seconds.solve, st.seconds.total
    );
}
