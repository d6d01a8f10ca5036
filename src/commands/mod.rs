//! Subcommands, one file each; every one parses its options and calls the library.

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
pub enum Command {
    /// Render a solved mesh (PLY) from any camera, without solving again.
    Render(render::RenderArgs),
    /// Path-trace a scene: the reference image and per-surface radiance.
    Reference(reference::ReferenceArgs),
    /// Compare an image or per-surface radiance with a reference.
    Compare(compare::CompareArgs),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        None => Ok(()),
        Some(Command::Render(args)) => render::run(&args),
        Some(Command::Reference(args)) => reference::run(&args),
        Some(Command::Compare(args)) => compare::run(&args),
    }
}
