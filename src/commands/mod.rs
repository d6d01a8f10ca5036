//! Subcommands, one file each; every one parses its options and calls the library.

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
pub enum Command {}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        None => Ok(()),
    }
}
