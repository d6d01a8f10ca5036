//! Subcommands, one file each; every one parses its options and calls the library.

mod experiment;
mod formfactor;
mod info;
mod progress_bar;
pub(crate) mod scene_args;
pub mod solve;
mod solve_outputs;
mod view;

use clap::{Parser, Subcommand};

pub mod compare;
pub mod reference;
pub mod render;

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
    /// The form factor between two surfaces (or a surface's whole row) by each kernel.
    Formfactor(formfactor::FormfactorArgs),
    /// Run an experiment spec (or one shard of it), resume it, or merge shards.
    Experiment(experiment::ExperimentArgs),
    /// Print a scene's polygon counts, area, bounds, surfaces, materials and emitted power.
    Info(info::InfoArgs),
    /// Solve a scene with one method and print per-surface radiance and statistics.
    Solve(solve::SolveArgs),
    /// Render a solved mesh (PLY) from any camera, without solving again.
    Render(render::RenderArgs),
    /// Path-trace a scene: the reference image and per-surface radiance.
    Reference(reference::ReferenceArgs),
    /// Compare an image or per-surface radiance with a reference.
    Compare(compare::CompareArgs),
    /// Watch and steer a solve in the browser (a page on localhost), or
    /// show a saved .ply.
    View(view::ViewArgs),
    /// Print every method's parameters (key, default, meaning) as Markdown:
    /// the keys of experiment specs, `solve`'s options (kebab-case) and run records.
    Params,
}

/// The main job, what `cargo run --release` does without arguments: solve the
/// built-in Cornell box hierarchically at the defaults, print the summary, and
/// write the run record, the conforming mesh, an image from the scene's camera
/// and the convergence plot under `out/`.
pub const DEFAULT_RUN: [&str; 13] = [
    "radiosity",
    "solve",
    "cornell",
    "--method",
    "hierarchical",
    "--json",
    "out/cornell.json",
    "--save",
    "out/cornell.ply",
    "--image",
    "out/cornell.png",
    "--plot",
    "out/convergence",
];

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        // No subcommand: solve the Cornell box hierarchically at the defaults.
        None => run(Cli::parse_from(DEFAULT_RUN)),
        Some(Command::Formfactor(args)) => formfactor::run(&args),
        Some(Command::Experiment(args)) => experiment::run(args),
        Some(Command::Info(args)) => info::run(&args),
        Some(Command::Solve(args)) => solve::run(args),
        Some(Command::Render(args)) => render::run(&args),
        Some(Command::Reference(args)) => reference::run(&args),
        Some(Command::Compare(args)) => compare::run(&args),
        Some(Command::View(args)) => view::run(args),
        Some(Command::Params) => {
            print!("{}", radiosity::params::markdown_table());
            Ok(())
        }
    }
}
