//! Subcommands, one file each; every one parses its options and calls the library.

pub mod hierarchical_args;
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
#[allow(clippy::large_enum_variant)] // parsed once; boxing would only add noise
pub enum Command {
    /// Print a scene's polygon counts, area, bounds, surfaces, materials and emitted power.
    Info(info::InfoArgs),
    /// Solve a scene with one method and print per-surface radiance and statistics.
    Solve(solve::SolveArgs),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        // No subcommand: solve the Cornell box hierarchically at the defaults.
        None => run(Cli::parse_from([
            "radiosity",
            "solve",
            "--method",
            "hierarchical",
        ])),
        Some(Command::Info(args)) => info::run(&args),
        Some(Command::Solve(args)) => solve::run(args),
    }
}
