//! The textbook method (Goral, Torrance, Greenberg & Battaile 1984; Cohen &
//! Greenberg 1985; Cohen, Chen, Wallace & Greenberg 1988): uniform elements, a
//! dense n × n form-factor matrix assembled in parallel rows, and a solve of
//! (I − ρF) B = E by Jacobi, Gauss-Seidel, SOR or LU, or progressive refinement
//! with form factors computed on the fly.
//!
//! ```
//! use radiosity::classic::{self, ClassicConfig, DenseMethod};
//! use radiosity::scene::presets::{furnace, FurnaceParams};
//! let scene = furnace(FurnaceParams::default());
//! let config = ClassicConfig { max_edge: Some(0.5), method: DenseMethod::Direct, ..Default::default() };
//! let run = classic::run(&scene, &config).unwrap();
//! assert_eq!(run.solution.elements.len(), 24);
//! ```

pub mod elements;
pub mod matrix;

use crate::form_factor;
use crate::geometry::Bvh;
use crate::math::{Real, Rgb};
use crate::params::{DEFAULT_MAX_ITERATIONS, MethodKind, MethodParams, ParamError};
use crate::scene::Scene;
use crate::solution::{Solution, SolvedElement, SurfaceRadiance};
use crate::solve::{
    self, DenseSystem, ErrorFn, ProgressiveOptions, ProgressiveProblem, RunHooks, SolveError,
    SolveOptions, SolveReport, StopRule, SurfaceErrorFn,
};
use elements::Elements;
use matrix::FormFactors;
use std::time::Instant;

/// The form-factor kernel of the classical method, spelt `exact`,
/// `quadrature:ORDER` or `hemicube:RESOLUTION` in specs, on the command line
/// and in JSON.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum ClassicKernel {
    /// The exact point-to-polygon contour integral from the element's centre
    /// to the other element ([`form_factor::analytic::point_to_polygon`]), times visibility.
    Exact,
    /// The exact inner kernel at order × order Gauss–Legendre points on the
    /// element ([`form_factor::quadrature::polygon_to_polygon`]), times visibility.
    Quadrature {
        /// Points per parameter direction, 1 ..= [`MAX_QUADRATURE_ORDER`].
        order: usize,
    },
    /// The exact inner kernel at an order chosen per pair: doubled until two
    /// estimates agree to [`form_factor::quadrature::DEFAULT_TOLERANCE`]
    /// ([`form_factor::quadrature::adaptive`]), times visibility. Name:
    /// `quadrature`.
    AdaptiveQuadrature,
    /// A hemicube at the element's centre over all elements, visibility
    /// included ([`form_factor::Hemicube`], Cohen & Greenberg 1985).
    Hemicube {
        /// Pixels along the top face's side, 2 ..= [`MAX_HEMICUBE_RESOLUTION`].
        resolution: usize,
    },
    /// The same hemicube rendered on graphics hardware
    /// ([`form_factor::gpu::GpuHemicube`]): rows in batches, equal to the
    /// CPU's but for pixel-centre ties. Name: `gpu-hemicube[:RESOLUTION]`.
    GpuHemicube {
        /// Pixels along the top face's side, 2 ..= [`MAX_HEMICUBE_RESOLUTION`]
        /// (and what the adapter's texture size allows).
        resolution: usize,
    },
}

/// The largest quadrature order accepted (32, i.e. 1024 kernel evaluations per pair).
pub const MAX_QUADRATURE_ORDER: usize = 32;
/// The largest hemicube resolution accepted (4096).
pub const MAX_HEMICUBE_RESOLUTION: usize = 4096;

impl ClassicKernel {
    /// The kernel's bare name on the command line and in JSON: `exact`,
    /// `quadrature` or `hemicube`.
    pub fn name(&self) -> &'static str {
        match self {
            ClassicKernel::Exact => "exact",
            ClassicKernel::Quadrature { .. } | ClassicKernel::AdaptiveQuadrature => "quadrature",
            ClassicKernel::Hemicube { .. } => "hemicube",
            ClassicKernel::GpuHemicube { .. } => "gpu-hemicube",
        }
    }

    /// True when `name` (trimmed) names a GPU kernel: it starts with `gpu-`,
    /// in any case.
    pub fn is_gpu_name(name: &str) -> bool {
        name.get(..4)
            .is_some_and(|p| p.eq_ignore_ascii_case("gpu-"))
    }

    /// The hemicube resolution of either hemicube kernel.
    pub fn hemicube_resolution(&self) -> Option<usize> {
        match *self {
            ClassicKernel::Hemicube { resolution } | ClassicKernel::GpuHemicube { resolution } => {
                Some(resolution)
            }
            _ => None,
        }
    }

    /// The kernel called `name`: `exact`, `quadrature` (adaptive), `quadrature:N`,
    /// `hemicube` (resolution 256) or `hemicube:N`, as [`form_factor::Kernel`]
    /// spells them, or `gpu-hemicube[:N]`.
    pub fn from_name(name: &str) -> Result<ClassicKernel, ClassicError> {
        let trimmed = name.trim();
        let gpu = ClassicKernel::is_gpu_name(trimmed);
        let cpu_name = if gpu { &trimmed[4..] } else { trimmed };
        let kernel = match cpu_name.parse::<form_factor::Kernel>() {
            Ok(form_factor::Kernel::Hemicube { resolution }) if gpu => {
                ClassicKernel::GpuHemicube { resolution }
            }
            _ if gpu => return Err(ClassicError::Kernel(name.to_string())),
            Ok(form_factor::Kernel::Exact) => ClassicKernel::Exact,
            Ok(form_factor::Kernel::Quadrature { order }) => ClassicKernel::Quadrature { order },
            Ok(form_factor::Kernel::AdaptiveQuadrature) => ClassicKernel::AdaptiveQuadrature,
            Ok(form_factor::Kernel::Hemicube { resolution }) => {
                ClassicKernel::Hemicube { resolution }
            }
            _ => return Err(ClassicError::Kernel(name.to_string())),
        };
        kernel.validate()?;
        Ok(kernel)
    }

    /// Checks the kernel's parameter.
    pub fn validate(&self) -> Result<(), ClassicError> {
        match *self {
            ClassicKernel::Quadrature { order } if !(1..=MAX_QUADRATURE_ORDER).contains(&order) => {
                Err(ClassicError::Kernel(format!("quadrature:{order}")))
            }
            ClassicKernel::Hemicube { resolution } | ClassicKernel::GpuHemicube { resolution }
                if !(2..=MAX_HEMICUBE_RESOLUTION).contains(&resolution) =>
            {
                Err(ClassicError::Kernel(self.to_string()))
            }
            _ => Ok(()),
        }
    }
}

impl std::fmt::Display for ClassicKernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ClassicKernel::Exact => f.write_str("exact"),
            ClassicKernel::Quadrature { order } => write!(f, "quadrature:{order}"),
            ClassicKernel::AdaptiveQuadrature => f.write_str("quadrature"),
            ClassicKernel::Hemicube { resolution } => write!(f, "hemicube:{resolution}"),
            ClassicKernel::GpuHemicube { resolution } => write!(f, "gpu-hemicube:{resolution}"),
        }
    }
}

impl std::str::FromStr for ClassicKernel {
    type Err = ClassicError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ClassicKernel::from_name(s)
    }
}

impl TryFrom<String> for ClassicKernel {
    type Error = ClassicError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        ClassicKernel::from_name(&s)
    }
}

impl From<ClassicKernel> for String {
    fn from(k: ClassicKernel) -> String {
        k.to_string()
    }
}

/// How the system is solved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DenseMethod {
    /// Jacobi iteration (parallel sweeps).
    Jacobi,
    /// Gauss-Seidel iteration (SOR with ω = 1, the same code path).
    GaussSeidel,
    /// Successive over-relaxation with factor ω ∈ (0, 2).
    Sor {
        /// The over-relaxation factor ω.
        omega: Real,
    },
    /// LU factorisation (nalgebra): the reference for small systems.
    Direct,
    /// Progressive refinement with form factors computed on the fly (no matrix).
    Progressive(ProgressiveOptions),
}

impl DenseMethod {
    /// The method's name on the command line and in JSON.
    pub fn name(&self) -> &'static str {
        match self {
            DenseMethod::Jacobi => "jacobi",
            DenseMethod::GaussSeidel => "gauss-seidel",
            DenseMethod::Sor { .. } => "sor",
            DenseMethod::Direct => "direct",
            DenseMethod::Progressive(_) => "progressive",
        }
    }

    /// True for the methods that store the n × n matrix.
    pub fn needs_matrix(&self) -> bool {
        !matches!(self, DenseMethod::Progressive(_))
    }
}

/// Everything a classical run is told, resolved: [`ClassicConfig::from_params`]
/// makes one from the user-facing [`ClassicParams`](crate::params::ClassicParams),
/// where every default lives.
#[derive(Clone, Debug, PartialEq)]
pub struct ClassicConfig {
    /// Maximum element edge in scene units (`None`: the scene's bounding-box
    /// diagonal / [`DEFAULT_EDGE_DIVISOR`]).
    pub max_edge: Option<Real>,
    /// The form-factor kernel.
    pub kernel: ClassicKernel,
    /// The solver.
    pub method: DenseMethod,
    /// When to stop (for progressive refinement the tolerance applies to the
    /// unshot power fraction and the iteration cap counts shots).
    pub stop: StopRule,
    /// Visibility: k × k jittered segments per element pair
    /// ([`form_factor::visibility()`]; 0 skips the occlusion test, right only
    /// for convex scenes). The hemicube has its own and ignores it.
    pub visibility_samples: usize,
    /// Seed of every random choice.
    pub seed: u64,
    /// Largest matrix to allocate, in MB of 2²⁰ bytes.
    pub max_matrix_mb: Real,
}

/// SOR's ω when a name alone is given (1.15: the fewest sweeps on the Cornell
/// box at 548 elements to residual 1e-10).
pub const DEFAULT_OMEGA: Real = 1.15;

/// The default maximum element edge is the scene's bounding-box diagonal over this (16).
pub const DEFAULT_EDGE_DIVISOR: Real = 16.0;

impl Default for ClassicConfig {
    /// Gauss-Seidel with the configuration of [`MethodParams::default`]:
    /// every default lives in `params`.
    fn default() -> Self {
        let p = MethodParams::default();
        ClassicConfig {
            max_edge: p.classic.max_edge,
            kernel: p.classic.kernel,
            method: DenseMethod::GaussSeidel,
            stop: p.stop.rule(DEFAULT_MAX_ITERATIONS),
            visibility_samples: p.classic.visibility_samples as usize,
            seed: p.seed.seed,
            max_matrix_mb: p.classic.max_matrix_mb,
        }
    }
}

impl ClassicConfig {
    /// The configuration of method `kind` (a classical one) that `params`
    /// describe on `scene`: progressive refinement's shot cap defaults to
    /// [`default_progressive_shots`] of the scene's mesh.
    pub fn from_params(
        kind: MethodKind,
        params: &MethodParams,
        scene: &Scene,
    ) -> Result<ClassicConfig, ParamError> {
        params.validate(kind)?;
        let method = match kind {
            MethodKind::Jacobi => DenseMethod::Jacobi,
            MethodKind::GaussSeidel => DenseMethod::GaussSeidel,
            MethodKind::Sor => DenseMethod::Sor {
                omega: params.relaxation.omega(),
            },
            MethodKind::Direct => DenseMethod::Direct,
            MethodKind::Progressive => DenseMethod::Progressive(ProgressiveOptions::default()),
            MethodKind::Hierarchical | MethodKind::FormFactor => {
                return Err(ParamError {
                    key: "kind".into(),
                    message: format!("{kind} is not a classical method"),
                });
            }
        };
        let c = &params.classic;
        let mut config = ClassicConfig {
            max_edge: c.max_edge,
            kernel: c.kernel,
            method,
            stop: params.stop.rule(DEFAULT_MAX_ITERATIONS),
            visibility_samples: c.visibility_samples as usize,
            seed: params.seed.seed,
            max_matrix_mb: c.max_matrix_mb,
        };
        if kind == MethodKind::Progressive && params.stop.max_iterations.is_none() {
            // Shots, not sweeps.
            config.stop.max_iterations =
                default_progressive_shots(scene, config.resolved_max_edge(scene));
        }
        Ok(config)
    }

    /// The method's name (`jacobi`, `gauss-seidel`, `sor`, `direct`, `progressive`).
    pub fn method_name(&self) -> &'static str {
        self.method.name()
    }

    /// The maximum element edge this config uses on `scene`.
    pub fn resolved_max_edge(&self, scene: &Scene) -> Real {
        self.max_edge
            .unwrap_or_else(|| scene.bbox().diagonal() / DEFAULT_EDGE_DIVISOR)
    }

    /// Checks every parameter that does not need the scene.
    pub fn validate(&self) -> Result<(), ClassicError> {
        if let Some(e) = self.max_edge {
            if !(e > 0.0 && e.is_finite()) {
                return Err(ClassicError::MaxEdge(e));
            }
        }
        if self.max_matrix_mb.is_nan() || self.max_matrix_mb <= 0.0 {
            return Err(ClassicError::MaxMatrixMb(self.max_matrix_mb));
        }
        if self.visibility_samples > MAX_VISIBILITY_SAMPLES {
            return Err(ClassicError::VisibilitySamples(self.visibility_samples));
        }
        self.kernel.validate()?;
        self.stop.validate()?;
        if let DenseMethod::Sor { omega } = self.method {
            solve::validate_omega(omega)?;
        }
        Ok(())
    }
}

/// Progressive refinement's default shot cap, per element: enough for every
/// element to shoot many times.
pub const PROGRESSIVE_SHOTS_PER_ELEMENT: usize = 50;

/// Progressive refinement's default shot cap on `scene` with elements no
/// longer than `max_edge`: [`PROGRESSIVE_SHOTS_PER_ELEMENT`] per element, at
/// least 1000 (an absurd mesh is counted only up to
/// [`MAX_PROGRESSIVE_ELEMENTS`]; the run refuses it).
pub fn default_progressive_shots(scene: &Scene, max_edge: Real) -> usize {
    elements::count(scene, max_edge, MAX_PROGRESSIVE_ELEMENTS)
        .unwrap_or(0)
        .saturating_mul(PROGRESSIVE_SHOTS_PER_ELEMENT)
        .max(1000)
}

/// The most elements progressive refinement accepts (2·10⁷, a few GB of
/// elements, radiosities and one column; it stores no matrix).
pub const MAX_PROGRESSIVE_ELEMENTS: usize = 20_000_000;

/// The largest k of k × k visibility samples accepted (64, i.e. 4096 rays per pair).
pub const MAX_VISIBILITY_SAMPLES: usize = 64;

/// Why a classical run was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ClassicError {
    /// The maximum element edge is not a positive finite length.
    #[error(
        "maximum element edge {0} is invalid: give a positive length in scene units (e.g. --max-edge 50)"
    )]
    MaxEdge(Real),
    /// The matrix limit is not positive.
    #[error("matrix limit {0} MB is invalid: give a positive --max-matrix-mb (default 4096)")]
    MaxMatrixMb(Real),
    /// Too many visibility samples.
    #[error(
        "{0} × {0} visibility samples per element pair is too many: give at most {MAX_VISIBILITY_SAMPLES}"
    )]
    VisibilitySamples(usize),
    /// An unknown kernel, or a kernel parameter out of range.
    #[error(
        "kernel `{0}` is unknown or out of range: use exact, quadrature, quadrature:N (N in 1..={MAX_QUADRATURE_ORDER}), hemicube:N or gpu-hemicube:N (N in 2..={MAX_HEMICUBE_RESOLUTION})"
    )]
    Kernel(String),
    /// The GPU kernel cannot run (no adapter, or the device failed).
    #[error(transparent)]
    Gpu(#[from] form_factor::gpu::GpuError),
    /// The scene has no patches.
    #[error("the scene has no patches to solve")]
    EmptyScene,
    /// The n × n matrix would exceed the memory limit.
    #[error("{}", too_large_message(*.elements, *.at_least, *.megabytes, *.limit_mb, *.suggestion))]
    MatrixTooLarge {
        /// Elements of the mesh.
        elements: usize,
        /// True when `elements` is a lower bound (the count was cut short).
        at_least: bool,
        /// Megabytes the matrix would need (a lower bound likewise).
        megabytes: Real,
        /// The limit, --max-matrix-mb.
        limit_mb: Real,
        /// A maximum element edge that fits, when one was found.
        suggestion: Option<Real>,
    },
    /// More elements than progressive refinement accepts.
    #[error(
        "--max-edge {max_edge} makes more than {limit} elements, more than progressive refinement keeps in memory: give a larger --max-edge"
    )]
    TooManyElements {
        /// The limit, [`MAX_PROGRESSIVE_ELEMENTS`].
        limit: usize,
        /// The maximum edge asked for.
        max_edge: Real,
    },
    /// The solver refused its input.
    #[error(transparent)]
    Solve(#[from] SolveError),
}

fn too_large_message(
    n: usize,
    at_least: bool,
    mb: Real,
    limit: Real,
    suggestion: Option<Real>,
) -> String {
    let more = if at_least { "at least " } else { "" };
    let mut s = format!(
        "{more}{n} elements: the n × n form-factor matrix would need {more}{mb:.0} MB (8 bytes per entry), above the limit of {limit:.0} MB; coarsen the mesh with a larger --max-edge"
    );
    if let Some(e) = suggestion {
        // Three decimals, trailing zeros trimmed: "--max-edge 120.093", "--max-edge 32".
        let e = format!("{e:.3}");
        let e = e.trim_end_matches('0').trim_end_matches('.');
        s += &format!(" (--max-edge {e} fits)");
    }
    s += ", raise --max-matrix-mb, or use --method progressive, which stores no matrix";
    s
}

/// A classical run's result.
#[derive(Clone, Debug, PartialEq)]
pub struct ClassicRun {
    /// The solved elements (physical B, no ambient term).
    pub solution: Solution,
    /// History and statistics: `elements` = `leaves` = n; `links` = non-zero
    /// matrix entries (0 for progressive refinement, which stores none);
    /// `link_bytes` = 8 per entry; `seconds.setup` = meshing and assembly
    /// (progressive refinement computes its form factors within `solve`).
    pub report: SolveReport,
    /// Progressive refinement's snapshots (shot, solution with the ambient term
    /// when asked), every `snapshot_every` shots; empty otherwise.
    pub snapshots: Vec<(usize, Solution)>,
    /// The maximum element edge used.
    pub max_edge: Real,
    /// Things the caller should tell the user (e.g. the solve did not converge).
    pub warnings: Vec<String>,
    /// The assembled matrix, kept only when the caller's hooks had a watch
    /// (the live viewer reads its rows as links); None otherwise and for
    /// progressive refinement, which assembles none.
    pub matrix: Option<DenseSystem>,
    /// Progressive refinement's unshot radiosity ΔB per element at the end
    /// (None for the matrix methods).
    pub unshot: Option<Vec<Rgb>>,
}

/// Per-surface mean radiance of per-element radiosity `b` over `elements`.
pub fn surface_radiance(scene: &Scene, elements: &Elements, b: &[Rgb]) -> Vec<SurfaceRadiance> {
    crate::solution::surface_means(
        scene,
        elements
            .elements
            .iter()
            .zip(b)
            .map(|(e, b)| (e.surface, e.area, *b)),
    )
}

fn to_solution(elements: &Elements, b: &[Rgb]) -> Solution {
    Solution {
        elements: elements
            .elements
            .iter()
            .zip(b)
            .map(|(e, b)| SolvedElement {
                polygon: e.polygon,
                patch: e.patch,
                radiosity: *b,
            })
            .collect(),
    }
}

/// Meshes `scene` into uniform elements, computes form factors with the
/// config's kernel, solves with its method and returns the solution and report.
pub fn run(scene: &Scene, config: &ClassicConfig) -> Result<ClassicRun, ClassicError> {
    run_evaluated(scene, config, None)
}

/// [`run`], recording each iteration's `error` of the per-surface radiance
/// (e.g. [`surface_error`](crate::solution::surface_error) against a
/// reference) when `error` is given.
pub fn run_evaluated(
    scene: &Scene,
    config: &ClassicConfig,
    error: Option<SurfaceErrorFn>,
) -> Result<ClassicRun, ClassicError> {
    run_with(
        scene,
        config,
        RunHooks {
            error,
            ..RunHooks::default()
        },
    )
}

/// [`run`] with the caller's error measure and progress watcher.
pub fn run_with(
    scene: &Scene,
    config: &ClassicConfig,
    hooks: RunHooks,
) -> Result<ClassicRun, ClassicError> {
    let error = hooks.error;
    let progress = hooks.progress();
    let start = Instant::now();
    config.validate()?;
    if scene.patches.is_empty() {
        return Err(ClassicError::EmptyScene);
    }
    let max_edge = config.resolved_max_edge(scene);
    if !(max_edge > 0.0 && max_edge.is_finite()) {
        return Err(ClassicError::MaxEdge(max_edge));
    }

    // Size the mesh before making it: refuse a matrix above the limit, and
    // suggest a coarser edge that fits.
    match config.method {
        DenseMethod::Progressive(_) => {
            if elements::count(scene, max_edge, MAX_PROGRESSIVE_ELEMENTS).is_none() {
                return Err(ClassicError::TooManyElements {
                    limit: MAX_PROGRESSIVE_ELEMENTS,
                    max_edge,
                });
            }
        }
        DenseMethod::Direct => check_size(scene, max_edge, config.max_matrix_mb, 2)?,
        _ => check_size(scene, max_edge, config.max_matrix_mb, 1)?,
    }
    let elements = elements::uniform(scene, max_edge);
    let bvh = Bvh::build(&scene.polygons());
    let form_factors = FormFactors::new(
        &elements,
        &bvh,
        config.kernel,
        config.visibility_samples,
        config.seed,
    )?;

    // The caller's error measure, of the per-surface radiance.
    let error_fn =
        |b: &[Rgb]| -> Real { error.map_or(0.0, |f| f(&surface_radiance(scene, &elements, b))) };
    // The watch sees B over the elements' polygons.
    let layout = match hooks.watch {
        Some(_) => to_solution(&elements, &vec![Rgb::ZERO; elements.len()]).elements,
        None => Vec::new(),
    };
    let opts = SolveOptions {
        stop: config.stop,
        error: error.map(|_| &error_fn as ErrorFn),
        progress: Some(progress),
        watch: hooks.watch.map(|watch| solve::Watched {
            watch,
            layout: &layout,
        }),
    };

    let n = elements.len() as u64;
    let mut kept = None;
    let mut unshot = None;
    let (b, mut report, snapshots, setup) = match config.method {
        DenseMethod::Progressive(prog) => {
            let (reflectance, emission) = matrix::element_materials(scene, &elements);
            let area: Vec<Real> = elements.elements.iter().map(|e| e.area).collect();
            let problem = ProgressiveProblem {
                reflectance: &reflectance,
                emission: &emission,
                area: &area,
            };
            let setup = start.elapsed().as_secs_f64();
            progress.stage("shooting", config.stop.max_iterations as u64);
            let out = solve::progressive(&problem, &form_factors, &opts, &prog)?;
            let snapshots = out
                .snapshots
                .iter()
                .map(|(k, b)| (*k, to_solution(&elements, b)))
                .collect();
            unshot = Some(out.unshot);
            (out.radiosity, out.report, snapshots, setup)
        }
        method => {
            progress.stage("form factors", n);
            let (system, cost) =
                matrix::assemble_watched(scene, &form_factors, config.max_matrix_mb, progress)?;
            let setup = start.elapsed().as_secs_f64();
            progress.stage("solving", config.stop.max_iterations as u64 + 1);
            let out = solve_dense(&system, method, &opts)?;
            let mut report = out.report;
            report.stats.form_factor_evals = cost.form_factor_evals;
            report.stats.rays = cost.rays;
            report.stats.links = system.nonzeros() as u64;
            report.stats.link_bytes = matrix::ENTRY_BYTES as u64;
            kept = hooks.watch.is_some().then_some(system);
            (out.radiosity, report, Vec::new(), setup)
        }
    };
    report.stats.patches = scene.patches.len() as u64;
    report.stats.elements = n;
    report.stats.leaves = n;
    report.stats.seconds.setup = setup;
    // Setup and solve (without the time a watch held the solver).
    report.stats.seconds.total = setup + report.stats.seconds.solve;
    let mut warnings = Vec::new();
    if !report.converged {
        warnings.push(format!(
            "{} stopped after {} iterations without reaching tolerance {:e} (last {} {:.3e})",
            config.method_name(),
            report.stats.iterations,
            config.stop.tolerance,
            if config.method.needs_matrix() {
                "residual"
            } else {
                "unshot fraction"
            },
            report
                .history
                .last()
                .map(|r| r.unshot.unwrap_or(r.residual))
                .unwrap_or(Real::NAN),
        ));
    }
    Ok(ClassicRun {
        solution: to_solution(&elements, &b),
        report,
        snapshots,
        max_edge,
        warnings,
        matrix: kept,
        unshot,
    })
}

/// Solves a dense system with one of the matrix methods (progressive refinement
/// runs over the stored columns).
pub fn solve_dense(
    system: &DenseSystem,
    method: DenseMethod,
    opts: &SolveOptions,
) -> Result<solve::DenseSolution, SolveError> {
    match method {
        DenseMethod::Jacobi => solve::jacobi(system, opts),
        DenseMethod::GaussSeidel => solve::gauss_seidel(system, opts),
        DenseMethod::Sor { omega } => solve::sor(system, omega, opts),
        DenseMethod::Direct => solve::direct(system, opts),
        DenseMethod::Progressive(prog) => {
            let out = solve::progressive_dense(system, opts, &prog)?;
            Ok(solve::DenseSolution {
                radiosity: out.radiosity,
                report: out.report,
            })
        }
    }
}

/// Refuses a mesh whose `matrices` n × n matrices of `f64` (1 for the
/// iterative methods; 2 for the direct one, whose LU factors are a second
/// copy) would exceed `limit_mb`, counting elements without making them and
/// suggesting a maximum edge that fits.
pub fn check_size(
    scene: &Scene,
    max_edge: Real,
    limit_mb: Real,
    matrices: usize,
) -> Result<(), ClassicError> {
    let per_matrix = limit_mb / matrices.max(1) as Real;
    let cap = max_elements(per_matrix);
    if elements::count(scene, max_edge, cap).is_some() {
        return Ok(());
    }
    // Say how large it would be (counting up to 64 × the cap, a lower bound
    // beyond that), and double the edge (about a quarter of the elements each
    // time) until it fits.
    let far = cap.saturating_mul(64).max(1);
    let (elements, at_least) = match elements::count(scene, max_edge, far) {
        Some(n) => (n, false),
        None => (far + 1, true),
    };
    let mut edge = max_edge;
    let mut suggestion = None;
    for _ in 0..64 {
        edge *= 2.0;
        if elements::count(scene, edge, cap).is_some() {
            suggestion = Some(edge);
            break;
        }
    }
    Err(ClassicError::MatrixTooLarge {
        elements,
        at_least,
        megabytes: matrix::matrix_megabytes(elements) * matrices.max(1) as Real,
        limit_mb,
        suggestion,
    })
}

/// The most elements whose n × n `f64` matrix fits in `limit_mb`.
pub fn max_elements(limit_mb: Real) -> usize {
    let bytes = limit_mb.max(0.0) * 1024.0 * 1024.0;
    (bytes / matrix::ENTRY_BYTES as Real).sqrt().floor() as usize
}
