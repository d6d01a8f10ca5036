//! Iterative solvers of the dense system (Cohen & Greenberg 1985; Cohen &
//! Wallace 1993, §5.3): Jacobi, Gauss-Seidel and successive over-relaxation.
//!
//! Each starts from B⁰ = E and runs under the shared loop
//! ([`driver::drive`](super::driver::drive)): the state before the first sweep
//! is iteration 0, and every sweep records the exact relative residual
//! ‖E + ρFB − B‖/‖E‖ (one extra matrix-vector product per sweep).

use super::driver::{Run, Sweep, drive};
use super::{DenseSolution, DenseSystem, SolveError, SolveOptions, validate_omega};
use crate::math::{Real, Rgb};
use rayon::prelude::*;
use std::time::Instant;

/// One Jacobi sweep: `next_i = E_i + ρ_i Σ_j F_ij b_j`, rows in parallel
/// (each row summed in index order: the same bits on any thread count).
pub fn jacobi_sweep(system: &DenseSystem, b: &[Rgb], next: &mut [Rgb]) {
    next.par_iter_mut().enumerate().for_each(|(i, out)| {
        *out = system.emission[i] + system.reflectance[i] * system.gather(i, b);
    });
}

/// One SOR sweep in place, rows in order: `b_i ← (1 − ω) b_i + ω (E_i + ρ_i Σ_j F_ij b_j)`
/// with the rows before i already updated. ω = 1 is the Gauss-Seidel sweep.
pub fn sor_sweep(system: &DenseSystem, b: &mut [Rgb], omega: Real) {
    for i in 0..system.n {
        let gathered = system.emission[i] + system.reflectance[i] * system.gather(i, b);
        b[i] = b[i] * (1.0 - omega) + gathered * omega;
    }
}

/// Jacobi iteration B ← E + ρFB, sweeps in parallel.
pub fn jacobi(system: &DenseSystem, opts: &SolveOptions) -> Result<DenseSolution, SolveError> {
    system.check_shape()?;
    opts.stop.validate()?;
    let mut next = vec![Rgb::ZERO; system.n];
    Ok(iterate(system, opts, |b| {
        jacobi_sweep(system, b, &mut next);
        b.copy_from_slice(&next);
    }))
}

/// Gauss-Seidel iteration: [`sor`] with ω = 1, the same code path.
pub fn gauss_seidel(
    system: &DenseSystem,
    opts: &SolveOptions,
) -> Result<DenseSolution, SolveError> {
    sor(system, 1.0, opts)
}

/// Successive over-relaxation with factor ω ∈ (0, 2) (refused outside it).
pub fn sor(
    system: &DenseSystem,
    omega: Real,
    opts: &SolveOptions,
) -> Result<DenseSolution, SolveError> {
    system.check_shape()?;
    opts.stop.validate()?;
    validate_omega(omega)?;
    Ok(iterate(system, opts, |b| sor_sweep(system, b, omega)))
}

/// A dense system with its B, under the shared [`drive`] loop.
struct DenseSweep<'a, F> {
    system: &'a DenseSystem,
    b: Vec<Rgb>,
    sweep: F,
    error: Option<super::ErrorFn<'a>>,
    watch: Option<super::Watched<'a>>,
}

impl<F: FnMut(&mut [Rgb])> Sweep for DenseSweep<'_, F> {
    fn sweep(&mut self) {
        (self.sweep)(&mut self.b);
    }

    fn residual(&mut self) -> Real {
        self.system.residual(&self.b)
    }

    fn error(&mut self) -> Option<Real> {
        self.error.map(|f| f(&self.b))
    }

    fn watched(&self, record: &super::IterationRecord) -> super::Control {
        super::watch::tell(
            self.watch.as_ref(),
            record,
            &self.b,
            None,
            Some(self.system),
        )
    }
}

/// Starts from E and drives `sweep` under the options' stop rule.
fn iterate<'a>(
    system: &'a DenseSystem,
    opts: &SolveOptions<'a>,
    sweep: impl FnMut(&mut [Rgb]),
) -> DenseSolution {
    let start = Instant::now();
    let mut run = Run::watched(start, opts.progress.unwrap_or(&crate::progress::Quiet));
    let mut state = DenseSweep {
        system,
        b: system.emission.clone(),
        sweep,
        error: opts.error,
        watch: opts.watch,
    };
    let residual = drive(&mut state, &opts.stop, opts.stop.tolerance, &mut run);
    let mut report = super::SolveReport {
        history: run.history,
        converged: residual <= opts.stop.tolerance,
        ..Default::default()
    };
    report.stats.iterations = run.iterations as u64;
    report.stats.seconds.solve = start.elapsed().as_secs_f64() - run.held;
    DenseSolution {
        radiosity: state.b,
        report,
    }
}
