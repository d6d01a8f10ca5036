//! `radiosity solve`: solve a scene with one method, print the per-surface mean
//! radiance and the run's statistics, and optionally write the JSON run record
//! of DESIGN.md.

use super::scene_args::SceneArgs;
use anyhow::Context;
use clap::Args;
use radiosity::classic::{self, ClassicConfig, ClassicKernel, DenseMethod};
use radiosity::math::{Real, Rgb};
use radiosity::output::{RunRecord, write_atomic};
use radiosity::scene::Scene;
use radiosity::solution::Solution;
use radiosity::solve::{SolveReport, StopRule};
use std::path::PathBuf;

/// Options of `radiosity solve`.
#[derive(Debug, Args)]
pub struct SolveArgs {
    /// The scene: a preset with its parameters, or an OBJ file.
    #[command(flatten)]
    pub scene: SceneArgs,
    /// The method: hierarchical, or a classical jacobi, gauss-seidel, sor, direct or progressive (default: gauss-seidel).
    #[arg(long, default_value = "gauss-seidel")]
    pub method: String,
    /// SOR's over-relaxation factor ω in (0, 2) (default: 1.15; only with --method sor).
    #[arg(long, allow_hyphen_values = true)]
    pub omega: Option<Real>,
    /// Maximum element edge in scene units (default: the bounding-box diagonal / 16).
    #[arg(long, allow_hyphen_values = true)]
    pub max_edge: Option<Real>,
    /// Form-factor kernel: exact (default), quadrature[:ORDER] (order 4) or
    /// hemicube[:RESOLUTION] (resolution 256).
    #[arg(long, default_value = "exact")]
    pub kernel: String,
    /// Stop at this relative residual (unshot power fraction for progressive) (default: 1e-6).
    #[arg(long, allow_hyphen_values = true)]
    pub tolerance: Option<Real>,
    /// Stop after this many iterations (default: 1000; progressive: 50 shots per element).
    #[arg(long)]
    pub max_iterations: Option<usize>,
    /// Stop after this many seconds of solving (default: none).
    #[arg(long, allow_hyphen_values = true)]
    pub time_budget: Option<Real>,
    /// Visibility: k × k segment pairs per element pair, 0 for none (default: 1).
    #[arg(long, default_value_t = 1)]
    pub visibility_samples: usize,
    /// Seed of every random choice (default: 0).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Refuse a form-factor matrix larger than this many MB (default: 4096).
    #[arg(long, default_value_t = 4096.0, allow_hyphen_values = true)]
    pub max_matrix_mb: Real,
    /// A run record (e.g. of `--method direct --json FILE`) whose per-surface
    /// radiance is the reference: the history then records the error against it.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Write the run record (DESIGN.md's JSON schema) to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Options of `--method hierarchical`.
    #[command(flatten)]
    pub hierarchical: super::hierarchical_args::HierarchicalArgs,
    /// The mesh, image and plot to write.
    #[command(flatten)]
    pub outputs: super::solve_outputs::SolveOutputArgs,
}

/// What any method's run hands to the printing and JSON code.
#[derive(Debug)]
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
}

/// The classical method's configuration from the command line.
pub fn classic_config(args: &SolveArgs) -> anyhow::Result<ClassicConfig> {
    let method = DenseMethod::from_name(&args.method, args.omega)?;
    let kernel = ClassicKernel::from_name(&args.kernel)?;
    let defaults = StopRule::default();
    let config = ClassicConfig {
        max_edge: args.max_edge,
        kernel,
        method,
        stop: StopRule {
            tolerance: args.tolerance.unwrap_or(defaults.tolerance),
            max_iterations: args.max_iterations.unwrap_or(defaults.max_iterations),
            time_budget: args.time_budget,
        },
        visibility_samples: args.visibility_samples,
        seed: args.seed,
        max_matrix_mb: args.max_matrix_mb,
        reference: None,
    };
    config.validate()?;
    Ok(config)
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

fn solve_classic(scene: &Scene, args: &SolveArgs) -> anyhow::Result<Outcome> {
    let mut config = classic_config(args)?;
    if let Some(path) = &args.reference {
        config.reference = Some(load_reference(scene, path)?);
    }
    let is_progressive = matches!(config.method, DenseMethod::Progressive(_));
    if is_progressive && args.max_iterations.is_none() {
        // Shots, not sweeps: the library's per-element default.
        config.stop.max_iterations =
            classic::default_progressive_shots(scene, config.resolved_max_edge(scene));
    }
    let run = classic::run(scene, &config)?;
    let mut params = config.params_json();
    params.insert("max_edge".into(), serde_json::json!(run.max_edge));
    Ok(Outcome {
        method: config.method_name().to_string(),
        params,
        solution: run.solution,
        report: run.report,
        warnings: run.warnings,
    })
}

/// The one place where `--method` picks a method family: every classical name
/// goes to [`classic`] (which refuses unknown names); another family (e.g.
/// `hierarchical`, with its options in its own flattened `Args` struct) adds
/// its name here, ahead of the classical fall-through.
fn solve_with(scene: &Scene, args: &SolveArgs) -> anyhow::Result<Outcome> {
    if args.method != "hierarchical" && !DenseMethod::NAMES.contains(&args.method.as_str()) {
        anyhow::bail!(
            "unknown method `{}`: use hierarchical or one of {}",
            args.method,
            DenseMethod::NAMES.join(", ")
        );
    }
    if args.method == "hierarchical" {
        let reference = args
            .reference
            .as_ref()
            .map(|p| load_reference(scene, p))
            .transpose()?;
        return super::hierarchical_args::solve(scene, args, reference);
    }
    solve_classic(scene, args)
}

/// Runs `radiosity solve`.
pub fn run(args: SolveArgs) -> anyhow::Result<()> {
    let scene = args.scene.load()?;
    let outcome = solve_with(&scene, &args)?;
    for w in &outcome.warnings {
        eprintln!("warning: {w}");
    }
    let surfaces = outcome.solution.surface_radiance(&scene);
    print_table(&scene, &outcome, &surfaces);
    if let Some(path) = &args.json {
        let record = RunRecord {
            scene: scene.name.clone(),
            method: outcome.method.clone(),
            params: outcome.params.clone(),
            stats: outcome.report.stats,
            surfaces,
            history: outcome.report.history.clone(),
        };
        let bytes = serde_json::to_vec_pretty(&record)?;
        write_atomic(path, &bytes).with_context(|| format!("writing {}", path.display()))?;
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
    println!(
        "elements {} · links {} ({} B each){leaf_links} · form factors {} · rays {}",
        st.elements, st.links, st.link_bytes, st.form_factor_evals, st.rays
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
