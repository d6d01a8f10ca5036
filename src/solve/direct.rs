//! The direct reference: an LU factorisation with partial pivoting of I − ρF
//! (nalgebra), exact to rounding, O(n³), for small systems and for testing the
//! iterative solvers against.

use super::{DenseSolution, DenseSystem, IterationRecord, SolveError, SolveOptions};
use crate::math::Rgb;
use nalgebra::DMatrix;
use std::time::Instant;

/// Solves (I − ρF) B = E by LU: one factorisation for all three channels when
/// every reflectance is grey (the same in each channel), else one per channel.
/// Records one [`IterationRecord`] (iteration 1) with the solution's residual,
/// shown to the watch;
/// the stopping rule is only validated (a direct solve has no iterations to stop).
pub fn direct(system: &DenseSystem, opts: &SolveOptions) -> Result<DenseSolution, SolveError> {
    system.check_shape()?;
    opts.stop.validate()?;
    let start = Instant::now();
    let n = system.n;
    let rho = &system.reflectance;
    let grey = rho.iter().all(|r| r.0[0] == r.0[1] && r.0[1] == r.0[2]);
    let mut b = vec![Rgb::ZERO; n];
    let channels: &[usize] = if grey { &[0] } else { &[0, 1, 2] };
    for &c in channels {
        // Assemble M = I − diag(ρ_c) F (nalgebra is column-major).
        let m = DMatrix::from_fn(n, n, |i, j| {
            let d = if i == j { 1.0 } else { 0.0 };
            d - rho[i].0[c] * system.f[i * n + j]
        });
        let lu = m.lu();
        // Right-hand sides: all three channels at once when grey.
        let cols = if grey { 3 } else { 1 };
        let rhs = DMatrix::from_fn(n, cols, |i, k| {
            system.emission[i].0[if grey { k } else { c }]
        });
        let x = lu.solve(&rhs).ok_or(SolveError::Singular { channel: c })?;
        if !x.iter().all(|v| v.is_finite()) {
            return Err(SolveError::Singular { channel: c });
        }
        for i in 0..n {
            if grey {
                b[i] = Rgb::new(x[(i, 0)], x[(i, 1)], x[(i, 2)]);
            } else {
                b[i].0[c] = x[(i, 0)];
            }
        }
    }
    let residual = system.residual(&b);
    let record = IterationRecord {
        iteration: 1,
        seconds: start.elapsed().as_secs_f64(),
        residual,
        error: opts.error.map(|f| f(&b)),
        unshot: None,
    };
    // The watch sees the one step; there is nothing left for it to stop.
    let t = Instant::now();
    super::watch::tell(opts.watch.as_ref(), &record, &b, None, Some(system));
    let held = t.elapsed().as_secs_f64();
    let mut report = super::SolveReport {
        history: vec![record],
        converged: true,
        ..Default::default()
    };
    report.stats.iterations = 1;
    report.stats.seconds.solve = start.elapsed().as_secs_f64() - held;
    Ok(DenseSolution {
        radiosity: b,
        report,
    })
}
