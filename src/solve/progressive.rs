//! Progressive refinement (Cohen, Chen, Wallace & Greenberg 1988): shoot the
//! unshot radiosity of the element with the most unshot power Σ_c ΔB_i·A_i to
//! every other element, with that shooter's form factors computed on the fly,
//! so that no n × n matrix is stored. An ambient term makes early answers
//! displayable.
//!
//! What the history's measures mean here: `unshot` is the unshot power fraction
//! Σ_i Σ_c ΔB_i A_i / Σ_i Σ_c E_i A_i (the primary measure, and the one the
//! tolerance stops on); `residual` is ‖ΔB‖₂/‖E‖₂, which is *exactly* the relative
//! residual ‖E + ρFS − S‖/‖E‖ of the already-shot radiosity S = B − ΔB (every
//! shot keeps B_j = E_j + ρ_j Σ_i F_ji S_i, so E + ρFS − S = ΔB), computed
//! without the matrix. The returned B (shot plus received-but-unshot) is closer
//! still: its own residual is ρFΔB.

use super::{DenseSystem, IterationRecord, SolveError, SolveOptions, SolveReport};
use crate::form_factor::Cost;
use crate::math::{Real, Rgb};
use std::time::Instant;

/// One shooter's column of form factors, computed on demand.
pub trait ColumnSource: Sync {
    /// Fills `out[j]` with F_j,shooter (the fraction of receiver j's energy that
    /// reaches the shooter, which is what j gathers from it) for every element
    /// j, and returns what that cost; [`SolveError::Kernel`] where the kernel
    /// failed (a GPU kernel's device error).
    fn column(&self, shooter: usize, out: &mut [Real]) -> Result<Cost, SolveError>;
}

/// The stored matrix as a column source: column i of F, so that progressive
/// refinement over a [`DenseSystem`] converges to that system's direct solution.
impl ColumnSource for DenseSystem {
    fn column(&self, shooter: usize, out: &mut [Real]) -> Result<Cost, SolveError> {
        for (j, o) in out.iter_mut().enumerate() {
            *o = self.f[j * self.n + shooter];
        }
        Ok(Cost::default())
    }
}

/// The per-element data progressive refinement needs (no matrix).
#[derive(Clone, Copy, Debug)]
pub struct ProgressiveProblem<'a> {
    /// Reflectance ρ_i.
    pub reflectance: &'a [Rgb],
    /// Emitted radiosity E_i, W·m⁻².
    pub emission: &'a [Rgb],
    /// Area A_i.
    pub area: &'a [Real],
}

/// Options of progressive refinement.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProgressiveOptions {
    /// Keep a snapshot of B every this many shots (default: 0, none).
    pub snapshot_every: usize,
    /// Add Cohen et al.'s ambient term ρ_i·A to the snapshots (default: true).
    /// The returned radiosity never includes it; [`ProgressiveSolution::display`] does.
    pub ambient: bool,
}

impl Default for ProgressiveOptions {
    fn default() -> Self {
        ProgressiveOptions {
            snapshot_every: 0,
            ambient: true,
        }
    }
}

/// What progressive refinement returns.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ProgressiveSolution {
    /// Radiosity B per element (shot plus received), without the ambient term.
    pub radiosity: Vec<Rgb>,
    /// Unshot radiosity ΔB per element at the end.
    pub unshot: Vec<Rgb>,
    /// The final ambient radiosity A = R·Σ ΔB_i A_i / Σ A_i with
    /// R = 1/(1 − ρ̄), ρ̄ the area-weighted mean reflectance.
    pub ambient: Rgb,
    /// (shot, B with the ambient term when asked) every `snapshot_every` shots.
    pub snapshots: Vec<(usize, Vec<Rgb>)>,
    /// History (one record per shot, plus shot 0) and statistics.
    pub report: SolveReport,
    /// Form-factor evaluations and rays of all columns.
    pub cost: Cost,
}

impl ProgressiveSolution {
    /// B_i + ρ_i·A: the displayable estimate with the ambient term.
    pub fn display(&self, reflectance: &[Rgb]) -> Vec<Rgb> {
        self.radiosity
            .iter()
            .zip(reflectance)
            .map(|(b, r)| *b + *r * self.ambient)
            .collect()
    }
}

/// Progressive refinement over the stored matrix of `system` (its columns as
/// the [`ColumnSource`]): the same iteration as [`progressive`], for testing
/// it against [`direct()`](super::direct()) on the same form factors.
pub fn progressive_dense(
    system: &DenseSystem,
    opts: &SolveOptions,
    prog: &ProgressiveOptions,
) -> Result<ProgressiveSolution, SolveError> {
    system.check_shape()?;
    let problem = ProgressiveProblem {
        reflectance: &system.reflectance,
        emission: &system.emission,
        area: &system.area,
    };
    progressive(&problem, system, opts, prog)
}

/// Shoots until the unshot power fraction is ≤ `opts.stop.tolerance`, the
/// shot cap (`max_iterations`) or time budget is reached, or the watch stops it. Each shot: pick the
/// element with the most unshot power (lowest index on ties), ask `columns`
/// for its column, add ΔB_j = ρ_j F_ji ΔB_i to B_j and to ΔB_j, set ΔB_i = 0.
pub fn progressive(
    problem: &ProgressiveProblem,
    columns: &dyn ColumnSource,
    opts: &SolveOptions,
    prog: &ProgressiveOptions,
) -> Result<ProgressiveSolution, SolveError> {
    opts.stop.validate()?;
    let n = problem.emission.len();
    if problem.reflectance.len() != n || problem.area.len() != n {
        return Err(SolveError::Shape(super::ShapeError {
            n,
            n2: n * n,
            f: 0,
            rho: problem.reflectance.len(),
            e: n,
            a: problem.area.len(),
        }));
    }
    let start = Instant::now();
    let stop = &opts.stop;
    let area = problem.area;
    let rho = problem.reflectance;
    let mut b = problem.emission.to_vec();
    let mut unshot = problem.emission.to_vec();
    let mut column = vec![0.0; n];
    let mut cost = Cost::default();

    // The ambient factor R = 1/(1 − ρ̄) per channel, ρ̄ area-weighted.
    let total_area: Real = area.iter().sum();
    let mean_rho = if total_area > 0.0 {
        rho.iter()
            .zip(area)
            .fold(Rgb::ZERO, |s, (r, a)| s + *r * *a)
            / total_area
    } else {
        Rgb::ZERO
    };
    let ambient_factor = mean_rho.map(|r| if r < 1.0 { 1.0 / (1.0 - r) } else { 0.0 });
    let ambient_of = |unshot: &[Rgb]| -> Rgb {
        if total_area <= 0.0 {
            return Rgb::ZERO;
        }
        let power = unshot
            .iter()
            .zip(area)
            .fold(Rgb::ZERO, |s, (u, a)| s + *u * *a);
        ambient_factor * power / total_area
    };

    let power = |u: &Rgb, a: Real| u.sum() * a;
    let initial: Real = unshot.iter().zip(area).map(|(u, a)| power(u, *a)).sum();
    let e_norm = problem
        .emission
        .iter()
        .map(|e| e.norm_squared())
        .sum::<Real>()
        .sqrt();
    // Unshot fraction and residual ‖ΔB‖/‖E‖, each summed in index order.
    let measures = |unshot: &[Rgb]| -> (Real, Real) {
        let p: Real = unshot.iter().zip(area).map(|(u, a)| power(u, *a)).sum();
        let r: Real = unshot.iter().map(|u| u.norm_squared()).sum::<Real>().sqrt();
        (
            if initial > 0.0 { p / initial } else { 0.0 },
            if e_norm > 0.0 { r / e_norm } else { r },
        )
    };
    // Seconds the watch held the solver (a pause): not counted.
    let mut held = 0.0;
    let record =
        |shot: usize, b: &[Rgb], fraction: Real, residual: Real, held: Real| IterationRecord {
            iteration: shot,
            seconds: start.elapsed().as_secs_f64() - held,
            residual,
            error: opts.error.map(|f| f(b)),
            unshot: Some(fraction),
        };

    let watched = opts.watch.as_ref();
    let (mut fraction, residual) = measures(&unshot);
    let first = record(0, &b, fraction, residual, held);
    let t = Instant::now();
    let mut stopped =
        super::watch::tell(watched, &first, &b, Some(&unshot), None) == super::Control::Stop;
    held += t.elapsed().as_secs_f64();
    let mut history = vec![first];
    let mut snapshots = Vec::new();
    let mut shots = 0;
    while !stopped
        && fraction > stop.tolerance
        && fraction.is_finite()
        && shots < stop.max_iterations
    {
        if stop
            .time_budget
            .is_some_and(|t| start.elapsed().as_secs_f64() - held >= t)
        {
            break;
        }
        // Pick the shooter: the most unshot power, lowest index on ties.
        let mut shooter = 0;
        let mut best = Real::NEG_INFINITY;
        for (i, (u, a)) in unshot.iter().zip(area).enumerate() {
            let p = power(u, *a);
            if p > best {
                best = p;
                shooter = i;
            }
        }
        if best.is_nan() || best <= 0.0 {
            fraction = 0.0;
            break;
        }
        // Its column F_j,shooter, then the shot ΔB_j += ρ_j F_j,shooter ΔB_shooter.
        cost += columns.column(shooter, &mut column)?;
        let shot = unshot[shooter];
        unshot[shooter] = Rgb::ZERO;
        for j in 0..n {
            let fj = column[j];
            if fj != 0.0 {
                let delta = rho[j] * shot * fj;
                b[j] += delta;
                unshot[j] += delta;
            }
        }
        shots += 1;
        let (f, r) = measures(&unshot);
        fraction = f;
        if let Some(p) = opts.progress {
            p.advance(1);
            // The status line every 64 shots: no formatting on every shot.
            if shots % 64 == 0 {
                p.note(&format!("unshot {f:.2e}"));
            }
        }
        let step = record(shots, &b, f, r, held);
        let t = Instant::now();
        stopped =
            super::watch::tell(watched, &step, &b, Some(&unshot), None) == super::Control::Stop;
        held += t.elapsed().as_secs_f64();
        history.push(step);
        if prog.snapshot_every > 0 && shots % prog.snapshot_every == 0 {
            let snap = if prog.ambient {
                let amb = ambient_of(&unshot);
                b.iter().zip(rho).map(|(b, r)| *b + *r * amb).collect()
            } else {
                b.clone()
            };
            snapshots.push((shots, snap));
        }
    }
    let ambient = ambient_of(&unshot);
    let mut report = SolveReport {
        history,
        converged: fraction <= stop.tolerance,
        ..Default::default()
    };
    report.stats.iterations = shots as u64;
    report.stats.form_factor_evals = cost.form_factor_evals;
    report.stats.rays = cost.rays;
    report.stats.seconds.solve = start.elapsed().as_secs_f64() - held;
    Ok(ProgressiveSolution {
        radiosity: b,
        unshot,
        ambient,
        snapshots,
        report,
        cost,
    })
}
