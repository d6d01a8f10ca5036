//! Subcommands, one file each; every one parses its options and calls the library.

mod experiment;
mod info;
pub(crate) mod scene_args;
pub mod solve;

use clap::{Parser, Subcommand};

/// Hierarchical radiosity: solve diffuse global illumination, render it, compare methods.
#[derive(Debug, Parser)]
#[command(name = "radiosity", version, about)]
pub struct Cli {
    /// The subcommand (default: solve the Cornell box and write out/).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run an experiment spec (or one shard of it), resume it, or merge shards.
    Experiment(experiment::ExperimentArgs),
    /// Print a scene's polygon counts, area, bounds, surfaces, materials and emitted power.
    Info(info::InfoArgs),
    /// Solve a scene with one method and print per-surface radiance and statistics.
    Solve(solve::SolveArgs),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        None => Ok(()),
        Some(Command::Experiment(args)) => experiment::run(args),
        Some(Command::Info(args)) => info::run(&args),
        Some(Command::Solve(args)) => solve::run(args),
    }
}
