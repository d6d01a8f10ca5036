//! The options of `radiosity solve --method hierarchical` (Hanrahan, Salzman &
//! Aupperle 1991), flattened into `solve`'s arguments, and the run that turns
//! them into a [`HierarchyConfig`].

use super::solve::{Outcome, SolveArgs};
use anyhow::{Context, bail};
use clap::Args;
use radiosity::hierarchy::{self, HierarchyConfig, Iteration, MinArea, OracleKind};
use radiosity::math::{Real, Rgb};
use radiosity::scene::Scene;
use radiosity::solve::StopRule;

/// Hierarchical radiosity's options (with `--method hierarchical`).
#[derive(Debug, Args)]
pub struct HierarchicalArgs {
    /// Refinement oracle: ff, bf, bf-vis or bf-delta (default: bf-delta).
    #[arg(long, default_value = "bf-delta")]
    pub oracle: String,
    /// The oracle's ε: ε_F for ff; for bf and bf-vis the power a link may carry,
    /// for bf-delta the power a split would move, as a fraction of the emitted
    /// power (default: 2e-2 for ff, 3e-5 for bf and bf-vis, 8e-5 for bf-delta).
    #[arg(long, allow_hyphen_values = true)]
    pub eps: Option<Real>,
    /// Minimum element area A_ε in scene units² (default: 3e-5 of the scene's area).
    #[arg(long, allow_hyphen_values = true)]
    pub min_area: Option<Real>,
    /// Minimum element area as a fraction of the scene's total area (default: 3e-5).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "min_area")]
    pub min_area_fraction: Option<Real>,
    /// Iteration on the links: gauss-seidel, jacobi or sor (with --omega) (default: gauss-seidel).
    #[arg(long, default_value = "gauss-seidel")]
    pub iteration: String,
    /// The most links refinement may make before it stops with an error (default: 5e7).
    #[arg(long, default_value_t = 50_000_000)]
    pub max_links: u64,
    /// Visibility of each hierarchical link: k × k jittered rays (default: 2).
    #[arg(long)]
    pub link_samples: Option<usize>,
}

/// The hierarchical configuration from the command line.
pub fn config(args: &SolveArgs) -> anyhow::Result<HierarchyConfig> {
    let h = &args.hierarchical;
    let oracle: OracleKind = h.oracle.parse()?;
    let iteration = match (h.iteration.as_str(), args.omega) {
        ("gauss-seidel" | "gs", None) => Iteration::GaussSeidel,
        ("jacobi", None) => Iteration::Jacobi,
        ("sor", omega) => Iteration::Sor {
            omega: omega.unwrap_or(radiosity::classic::DEFAULT_OMEGA),
        },
        (name @ ("gauss-seidel" | "gs" | "jacobi"), Some(w)) => {
            bail!("--omega {w} is for --iteration sor, not {name}")
        }
        (other, _) => bail!("unknown iteration `{other}`: use gauss-seidel, jacobi or sor"),
    };
    let defaults = HierarchyConfig::default();
    let stop_defaults = StopRule::default();
    let config = HierarchyConfig {
        oracle,
        eps: h.eps.unwrap_or(HierarchyConfig::default_eps(oracle)),
        min_area: match (h.min_area, h.min_area_fraction) {
            (Some(a), _) => MinArea::Absolute(a),
            (None, Some(f)) => MinArea::Fraction(f),
            (None, None) => defaults.min_area,
        },
        iteration,
        stop: StopRule {
            tolerance: args.tolerance.unwrap_or(stop_defaults.tolerance),
            max_iterations: args.max_iterations.unwrap_or(stop_defaults.max_iterations),
            time_budget: args.time_budget,
        },
        visibility_samples: h.link_samples.unwrap_or(defaults.visibility_samples),
        seed: args.seed,
        max_links: h.max_links,
        ..defaults
    };
    Ok(config)
}

/// Solves `scene` hierarchically as the command line asks.
pub fn solve(
    scene: &Scene,
    args: &SolveArgs,
    reference: Option<Vec<Rgb>>,
) -> anyhow::Result<Outcome> {
    let mut config = config(args)?;
    config.reference = reference;
    let run = hierarchy::run(scene, &config)
        .with_context(|| format!("hierarchical solve of `{}`", scene.name))?;
    Ok(Outcome {
        method: "hierarchical".to_string(),
        params: config.params_json(),
        solution: run.solution,
        report: run.report,
        warnings: Vec::new(),
    })
}
