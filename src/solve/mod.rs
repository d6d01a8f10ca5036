//! How do we reach B? Iterative and direct solvers for the radiosity equation
//! B = E + ρ·F·B, with stopping rules and a convergence history.
//!
//! The dense solvers ([`jacobi`], [`gauss_seidel`], [`sor`], [`direct()`]) work on
//! a [`DenseSystem`]; [`progressive()`] (Cohen, Chen, Wallace & Greenberg 1988)
//! needs only a [`ColumnSource`] that computes one shooter's form factors on
//! the fly. Every solver returns its [`SolveReport`] with one
//! [`IterationRecord`] per iteration.

pub mod dense;
pub mod direct;
pub mod driver;
pub mod iterative;
pub mod progressive;
pub mod report;
pub mod watch;

pub use dense::{DenseSystem, ShapeError};
pub use direct::direct;
pub use iterative::{gauss_seidel, jacobi, jacobi_sweep, sor, sor_sweep};
pub use progressive::{
    ColumnSource, ProgressiveOptions, ProgressiveProblem, ProgressiveSolution, progressive,
    progressive_dense,
};
pub use report::{IterationRecord, Seconds, SolveReport, Stats, StopRule};
pub use watch::{
    ClusterBox, Control, LinkView, SolveView, SolvedVector, TreeElement, Watch, Watched,
};

use crate::math::{Real, Rgb};
use crate::progress::Progress;

/// An error measure of a radiosity vector against a reference (e.g. per-surface
/// radiance against a path tracer), recorded in [`IterationRecord::error`].
pub type ErrorFn<'a> = &'a (dyn Fn(&[Rgb]) -> Real + Sync);

/// An error measure of per-surface mean radiance (in scene surface order)
/// against a reference: what a caller passes a solver to record its error
/// each iteration, e.g. [`surface_error`](crate::solution::surface_error) against
/// a path tracer's surfaces.
pub type SurfaceErrorFn<'a> = &'a (dyn Fn(&[crate::solution::SurfaceRadiance]) -> Real + Sync);

/// What every solver is told: when to stop, how to measure the error, and
/// whom to tell how far it is.
#[derive(Clone, Copy, Default)]
pub struct SolveOptions<'a> {
    /// The stopping rule.
    pub stop: StopRule,
    /// The error measure recorded each iteration (default: none).
    pub error: Option<ErrorFn<'a>>,
    /// Told each iteration or shot (default: nobody).
    pub progress: Option<&'a dyn Progress>,
    /// Shown each step's state, and asked whether to go on (default: nobody).
    pub watch: Option<Watched<'a>>,
}

/// What a caller adds to a whole run (`classic::run_with`,
/// `hierarchy::run_with`): an error measure recorded each iteration, and a
/// watcher of its progress. Neither changes the result.
#[derive(Clone, Copy, Default)]
pub struct RunHooks<'a> {
    /// The error of the per-surface radiance, recorded each iteration.
    pub error: Option<SurfaceErrorFn<'a>>,
    /// Told each stage, step and iteration.
    pub progress: Option<&'a dyn Progress>,
    /// Shown the state after each iteration or shot, and asked whether to go
    /// on: the live viewer and batch snapshots.
    pub watch: Option<&'a dyn Watch>,
}

impl RunHooks<'_> {
    /// The watcher, or [`Quiet`](crate::progress::Quiet).
    pub fn progress(&self) -> &dyn Progress {
        self.progress.unwrap_or(&crate::progress::Quiet)
    }
}

impl std::fmt::Debug for SolveOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SolveOptions")
            .field("stop", &self.stop)
            .field("error", &self.error.map(|_| "fn"))
            .field("watch", &self.watch)
            .finish()
    }
}

/// A dense solve's result: B per element and the report.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DenseSolution {
    /// Radiosity B per element, W·m⁻².
    pub radiosity: Vec<Rgb>,
    /// The convergence history and statistics (`iterations` and `seconds.solve` filled in).
    pub report: SolveReport,
}

/// Bad solver input.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// The tolerance is negative or not a number.
    #[error("tolerance {0} is invalid: give a tolerance ≥ 0 (e.g. --tolerance 1e-6)")]
    Tolerance(Real),
    /// The time budget is negative or not a number.
    #[error("time budget {0} s is invalid: give a budget ≥ 0 seconds")]
    TimeBudget(Real),
    /// ω outside (0, 2), where SOR diverges.
    #[error(
        "over-relaxation factor ω = {0} is outside (0, 2), where SOR cannot converge: give e.g. --omega 1.15"
    )]
    Omega(Real),
    /// The system's parts disagree in size.
    #[error(transparent)]
    Shape(#[from] ShapeError),
    /// I − ρF is singular in some channel (a reflectance of 1 in a closed scene).
    #[error(
        "the system I − ρF is singular in channel {channel}: some reflectance is ≥ 1 in a closed scene; use reflectances < 1"
    )]
    Singular {
        /// 0 = red, 1 = green, 2 = blue.
        channel: usize,
    },
    /// The form-factor kernel failed while computing a column (a GPU error).
    #[error("the form-factor kernel failed: {0}")]
    Kernel(String),
}

impl StopRule {
    /// Checks the rule: tolerance ≥ 0 and time budget ≥ 0 (both not NaN).
    pub fn validate(&self) -> Result<(), SolveError> {
        if self.tolerance.is_nan() || self.tolerance < 0.0 {
            return Err(SolveError::Tolerance(self.tolerance));
        }
        if let Some(t) = self.time_budget {
            if t.is_nan() || t < 0.0 {
                return Err(SolveError::TimeBudget(t));
            }
        }
        Ok(())
    }
}

/// Checks ω ∈ (0, 2).
pub fn validate_omega(omega: Real) -> Result<(), SolveError> {
    if omega > 0.0 && omega < 2.0 {
        Ok(())
    } else {
        Err(SolveError::Omega(omega))
    }
}
