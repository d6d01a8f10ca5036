//! Iterative solvers of the dense system (Cohen & Greenberg 1985; Cohen &
//! Wallace 1993, §5.3): Jacobi, Gauss-Seidel and successive over-relaxation.
//!
//! Each starts from B⁰ = E, records the state before the first sweep as
//! iteration 0, and after every sweep the exact relative residual
//! ‖E + ρFB − B‖/‖E‖ (one extra matrix-vector product per sweep), stopping on
//! the [`StopRule`](super::StopRule).

use super::{
    DenseSolution, DenseSystem, IterationRecord, SolveError, SolveOptions, validate_omega,
};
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

/// The loop every iterative solver shares: start from E, sweep, record, stop.
fn iterate(
    system: &DenseSystem,
    opts: &SolveOptions,
    mut sweep: impl FnMut(&mut [Rgb]),
) -> DenseSolution {
    let start = Instant::now();
    let stop = &opts.stop;
    let mut b = system.emission.clone();
    let record = |iteration: usize, b: &[Rgb], residual: Real| IterationRecord {
        iteration,
        seconds: start.elapsed().as_secs_f64(),
        residual,
        error: opts.error.map(|f| f(b)),
        unshot: None,
    };
    let mut residual = system.residual(&b);
    let mut history = vec![record(0, &b, residual)];
    let mut iterations = 0;
    // A non-finite residual (divergence) stops the loop unconverged.
    while residual > stop.tolerance && residual.is_finite() && iterations < stop.max_iterations {
        if stop
            .time_budget
            .is_some_and(|t| start.elapsed().as_secs_f64() >= t)
        {
            break;
        }
        sweep(&mut b);
        iterations += 1;
        residual = system.residual(&b);
        history.push(record(iterations, &b, residual));
    }
    let mut report = super::SolveReport {
        history,
        converged: residual <= stop.tolerance,
        ..Default::default()
    };
    report.stats.iterations = iterations as u64;
    report.stats.seconds.solve = start.elapsed().as_secs_f64();
    DenseSolution {
        radiosity: b,
        report,
    }
}
