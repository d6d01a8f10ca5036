//! `radiosity experiment`: run a spec's grid (or one shard of it), resume it,
//! or merge shards, with a progress bar on a terminal.

use anyhow::{Context, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use radiosity::experiment::runner::{self, Event, RunOptions, Shard};
use radiosity::experiment::spec::Spec;
use std::io::IsTerminal;
use std::path::PathBuf;

/// Run an experiment spec (a TOML grid of scene × method × parameters), or merge shards.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// The spec file (e.g. experiments/solvers.toml); omit with --merge.
    pub file: Option<PathBuf>,
    /// Output folder: runs.csv, history.csv, summary.json, plots/, cells/.
    #[arg(long)]
    pub out: PathBuf,
    /// Apply the spec's [quick] overrides (runs in under a minute).
    #[arg(long)]
    pub quick: bool,
    /// Keep the cells already done in --out and run only the rest.
    #[arg(long)]
    pub resume: bool,
    /// Run only shard K of N (1-based: cells with index % N == K-1), e.g. 3/8.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
    /// Stop after running this many cells (resume later with --resume).
    #[arg(long, value_name = "N")]
    pub max_cells: Option<usize>,
    /// No progress bar (it is drawn only when stderr is a terminal).
    #[arg(long)]
    pub quiet: bool,
    /// Merge these shard folders into --out instead of running.
    #[arg(long, value_name = "DIR", num_args = 1.., conflicts_with_all = ["file", "quick", "resume", "shard", "max_cells"])]
    pub merge: Vec<PathBuf>,
}

/// Runs the subcommand.
pub fn run(args: ExperimentArgs) -> anyhow::Result<()> {
    if !args.merge.is_empty() {
        let outcome = runner::merge(&args.merge, &args.out)?;
        eprintln!(
            "merged {} cells from {} folders into {}",
            outcome.skipped,
            args.merge.len(),
            args.out.display()
        );
        if !outcome.missing.is_empty() {
            eprintln!(
                "warning: {} cells have no result in any shard: {}",
                outcome.missing.len(),
                outcome.missing.join(", ")
            );
        }
        return Ok(());
    }
    let Some(file) = args.file else {
        bail!("give a spec file (radiosity experiment FILE --out DIR) or --merge DIR...");
    };
    let spec = Spec::load(&file, args.quick)?;
    let opts = RunOptions {
        out: args.out.clone(),
        resume: args.resume,
        shard: args.shard,
        max_cells: args.max_cells,
    };
    let bar = if !args.quiet && std::io::stderr().is_terminal() {
        let b = ProgressBar::new(0);
        b.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} {msg}")
                .context("progress template")?
                .progress_chars("=> "),
        );
        Some(b)
    } else {
        None
    };
    let mut on_event = |e: Event| {
        if let Some(b) = &bar {
            match e {
                Event::Plan { cells, done } => {
                    b.set_length(cells as u64);
                    b.set_position(done as u64);
                }
                Event::Reference { scene } => b.set_message(format!("reference for {scene}")),
                Event::Start { label, .. } => b.set_message(label),
                Event::Done { result } => {
                    b.inc(1);
                    if let Some(f) = &result.failure {
                        b.println(format!("cell {} failed: {f}", result.id));
                    }
                }
                Event::Tables => b.set_message("tables and plots"),
            }
        }
    };
    let outcome = runner::run(&spec, &opts, &mut on_event)?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    for w in &outcome.warnings {
        eprintln!("warning: {w}");
    }
    eprintln!(
        "{}: ran {} cells, skipped {} done, {} failed, {} not yet run; tables in {}",
        spec.name,
        outcome.ran,
        outcome.skipped,
        outcome.failed,
        outcome.missing.len(),
        args.out.display()
    );
    Ok(())
}
