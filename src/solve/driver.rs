//! The one iteration loop. Every iterative solver, the dense Jacobi,
//! Gauss-Seidel and SOR sweeps as much as the hierarchy's gather + push-pull,
//! is a [`Sweep`] that [`drive`] runs: it records the state before the first
//! sweep and after each, and stops on the [`StopRule`] or when the residual
//! stops being finite (divergence).

use super::{Control, IterationRecord, StopRule};
use crate::math::Real;
use crate::progress::{Progress, Quiet};
use std::time::Instant;

/// A system an iterative solver sweeps.
pub trait Sweep {
    /// One iteration from the current state.
    fn sweep(&mut self);
    /// The relative residual ‖E + ρFB − B‖ / ‖E‖ of the current state.
    fn residual(&mut self) -> Real;
    /// The current state's error against a reference, when the caller
    /// passed a measure of it.
    fn error(&mut self) -> Option<Real>;
    /// Shows the caller's watch, if any, the state after the step `record`
    /// describes, and returns its answer.
    fn watched(&self, record: &IterationRecord) -> Control {
        let _ = record;
        Control::Continue
    }
}

/// The clock, count and history of one run, across every [`drive`] it makes
/// (the hierarchy drives once per refinement round).
#[derive(Clone)]
pub struct Run<'a> {
    start: Instant,
    progress: &'a dyn Progress,
    /// Sweeps made so far.
    pub iterations: usize,
    /// Seconds spent in [`drive`] so far: what the time budget counts.
    pub solving: Real,
    /// One record per state: before the first sweep of each drive, and after
    /// each sweep.
    pub history: Vec<IterationRecord>,
    /// Whether a watch asked to stop ([`Control::Stop`]).
    pub stopped: bool,
    /// Seconds the watch held the solver (a paused live view): left out of
    /// the history's times and of the time budget.
    pub held: Real,
}

impl<'a> Run<'a> {
    /// A run whose history times count from `start`.
    pub fn new(start: Instant) -> Run<'a> {
        Run::watched(start, &Quiet)
    }

    /// [`Run::new`], telling `progress` each iteration's residual.
    pub fn watched(start: Instant, progress: &'a dyn Progress) -> Run<'a> {
        Run {
            start,
            progress,
            iterations: 0,
            solving: 0.0,
            history: Vec::new(),
            stopped: false,
            held: 0.0,
        }
    }

    /// Whether `stop`'s iteration cap or time budget is spent, or a watch
    /// stopped the run.
    pub fn exhausted(&self, stop: &StopRule) -> bool {
        self.stopped
            || self.iterations >= stop.max_iterations
            || stop.time_budget.is_some_and(|b| self.solving >= b)
    }

    fn record(&mut self, system: &mut impl Sweep) -> Real {
        let residual = system.residual();
        let record = IterationRecord {
            iteration: self.iterations,
            seconds: self.start.elapsed().as_secs_f64() - self.held,
            residual,
            error: system.error(),
            unshot: None,
        };
        let t = Instant::now();
        self.stopped |= system.watched(&record) == Control::Stop;
        self.held += t.elapsed().as_secs_f64();
        self.history.push(record);
        self.progress.advance(1);
        self.progress.note(&format!(
            "iteration {}: residual {residual:.2e}",
            self.iterations
        ));
        residual
    }
}

/// Records `system`, then sweeps it until its residual is at most
/// `tolerance`, `stop`'s iteration cap or time budget is spent (counted over
/// the whole `run`), a watch stops it, or the residual is not finite. Returns
/// the last residual.
///
/// `tolerance` is `stop.tolerance` for a final solve; an intermediate one (the
/// hierarchy's rounds before refinement ends) may stop earlier.
pub fn drive(system: &mut impl Sweep, stop: &StopRule, tolerance: Real, run: &mut Run<'_>) -> Real {
    let t = Instant::now();
    let (before, held) = (run.solving, run.held);
    let mut residual = run.record(system);
    let solving = |run: &Run| before + t.elapsed().as_secs_f64() - (run.held - held);
    while residual > tolerance && residual.is_finite() && !run.exhausted(stop) {
        system.sweep();
        run.iterations += 1;
        residual = run.record(system);
        run.solving = solving(run);
    }
    run.solving = solving(run);
    residual
}
