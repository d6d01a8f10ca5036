//! Which method is better, and by how much? Experiments declared in TOML files:
//! a grid of scene × method × swept parameters, each cell run once and recorded,
//! then turned into tables (`runs.csv`, `history.csv`, `summary.json`) and
//! `plotters` charts. The grid shards across machines (`--shard K/N`) and the
//! shards merge back into the very table an unsharded run writes (pbrt's habit of
//! writing `spp, mse` per wave, applied to whole runs).
//!
//! The pieces, in the order they act:
//! 1. [`spec`]: read and validate a spec file, every error naming file, line and key;
//! 2. [`spec::Spec::cells`]: expand the grid into [`spec::Cell`]s with stable ids;
//! 3. [`cell::run_cell`]: run one cell (the only part that knows the solvers);
//! 4. [`runner`]: run, resume, shard and merge, writing per-cell results and tables;
//! 5. [`plot`]: charts as SVG and PNG.
//!
//! ```no_run
//! use radiosity::experiment::{runner, spec::Spec};
//! let spec = Spec::load("experiments/solvers.toml".as_ref(), true).unwrap();
//! let opts = runner::RunOptions::new("out/solvers".into());
//! let outcome = runner::run(&spec, &opts, &mut |_event| {}).unwrap();
//! println!("{} cells run", outcome.ran);
//! ```

pub mod cell;
pub mod plot;
pub mod runner;
pub mod spec;
pub mod table;

use std::path::PathBuf;

/// Everything that can go wrong in an experiment.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The spec file is malformed; `line` is 1-based, `key` the dotted key path.
    #[error("{}:{line}: `{key}`: {message}", path.display())]
    Spec {
        /// The spec file.
        path: PathBuf,
        /// 1-based line of the offending key or value.
        line: usize,
        /// The dotted key path (`method[2].sweep.omega`).
        key: String,
        /// What is wrong, and the fix.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A result file exists but cannot be parsed.
    #[error("{}: {message}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A cell or reference failed to run.
    #[error("cell {label}: {message}")]
    Cell {
        /// The cell's id and description.
        label: String,
        /// The solver's error.
        message: String,
    },
    /// Shards that do not belong together, or bad runner options.
    #[error("{0}")]
    Usage(String),
    /// A chart could not be drawn.
    #[error("plot {name}: {message}")]
    Plot {
        /// The chart's name.
        name: String,
        /// The drawing error.
        message: String,
    },
}

impl ExperimentError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ExperimentError::Io {
            path: path.into(),
            source,
        }
    }
}
