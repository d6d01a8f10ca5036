//! How does one run go? [`run_cell`] turns a grid point into a solver call and
//! its report into a [`CellResult`]; [`compute_reference`] makes the per-scene
//! reference the errors are measured against. This file is the only part of the
//! experiment machinery that knows the solvers.

use super::ExperimentError;
use super::spec::{Cell, MethodKind, ParamValue, ReferenceSpec, SceneEntry, Spec};
use crate::classic::{self, ClassicConfig, ClassicError, DenseMethod};
use crate::form_factor::hemicube::NO_SKIP;
use crate::form_factor::{
    Cost, DEFAULT_HEMICUBE_RESOLUTION, DEFAULT_QUADRATURE_ORDER, Hemicube, HemicubeScratch, Kernel,
    analytic, disk, estimate,
};
use crate::geometry::Polygon;
use crate::hierarchy::{self, HierarchyConfig, Iteration, MinArea, OracleKind};
use crate::math::{Real, Rgb, Vec3};
use crate::render::path_tracer::{PathTracer, PathTracerOptions};
use crate::scene::Scene;
use crate::solution::{SurfaceRadiance, max_surface_relative_error, surface_error};
use crate::solve::{IterationRecord, ProgressiveOptions, Seconds, Stats, StopRule};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::time::Instant;

/// The closed-form view factors (Howell's catalogue), the form-factor experiments' truth.
pub const VIEW_FACTORS_JSON: &str = include_str!("../../experiments/data/view_factors.json");

/// What one cell produced: `cells/<id>.json` holds one of these.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellResult {
    /// The cell's grid index.
    pub index: usize,
    /// The cell's stable id.
    pub id: String,
    /// The scene's name (`closed_forms` for form-factor cells).
    pub scene: String,
    /// The method's label.
    pub method: String,
    /// The method's kind.
    pub kind: MethodKind,
    /// Every parameter of the run.
    pub params: BTreeMap<String, ParamValue>,
    /// The solver's statistics.
    pub stats: Stats,
    /// Whether the stopping tolerance was met.
    pub converged: bool,
    /// The last relative residual (`None` when the method has none).
    pub final_residual: Option<Real>,
    /// Relative L2 error against the reference (area-weighted over surfaces;
    /// RMS relative error over the closed-form cases for form-factor cells).
    pub error: Option<Real>,
    /// Largest relative error of any surface channel (or closed-form case).
    pub max_relative_error: Option<Real>,
    /// Bytes of links (or matrix entries): links × bytes per link.
    pub memory_bytes: u64,
    /// First iteration whose error against the reference was at most the
    /// spec's `error_target`.
    pub iterations_to_target: Option<u64>,
    /// Seconds from the start of the run until then (setup and refinement
    /// included: what a user waits for).
    pub seconds_to_target: Option<Real>,
    /// The convergence history; `seconds` count from the start of the run
    /// (setup included) for every method.
    pub history: Vec<IterationRecord>,
    /// Mean radiance per surface (empty for form-factor cells).
    pub surfaces: Vec<SurfaceRadiance>,
    /// Warnings the scene loader or solver returned.
    pub warnings: Vec<String>,
    /// Why the run failed (the solver's error), if it did; its other columns are empty.
    pub failure: Option<String>,
}

impl CellResult {
    /// An empty result for `cell`.
    pub fn empty(spec: &Spec, cell: &Cell) -> CellResult {
        let method = &spec.methods[cell.method];
        CellResult {
            index: cell.index,
            id: cell.id.clone(),
            scene: spec.scene_name(cell).to_string(),
            method: method.name.clone(),
            kind: method.kind,
            params: cell.params.clone(),
            stats: Stats::default(),
            converged: false,
            final_residual: None,
            error: None,
            max_relative_error: None,
            memory_bytes: 0,
            iterations_to_target: None,
            seconds_to_target: None,
            history: Vec::new(),
            surfaces: Vec::new(),
            warnings: Vec::new(),
            failure: None,
        }
    }
}

/// A per-scene reference: mean radiance per surface.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Reference {
    /// The scene's name.
    pub scene: String,
    /// How it was computed.
    pub spec: ReferenceSpec,
    /// Seconds it took.
    pub seconds: Real,
    /// Mean radiance per surface, in scene surface order.
    pub surfaces: Vec<SurfaceRadiance>,
    /// The reference's own relative error, for Monte Carlo references: the
    /// area-weighted standard error √(Σ A σ²) / √(Σ A ‖L‖²); errors below it
    /// are noise (absent for deterministic references).
    #[serde(default)]
    pub noise: Option<Real>,
}

/// What a cell runs on besides its parameters.
pub struct CellInput<'a> {
    /// The experiment.
    pub spec: &'a Spec,
    /// The loaded scene (`None` for kinds that need none).
    pub scene: Option<&'a Scene>,
    /// The scene's reference, when the spec asks for one.
    pub reference: Option<&'a Reference>,
}

/// Builds (or reads) and validates the scene of `entry`; warnings are returned, not printed.
pub fn load_scene(entry: &SceneEntry) -> Result<(Scene, Vec<String>), ExperimentError> {
    let loaded = crate::scene::load(&entry.spec).map_err(|e| ExperimentError::Cell {
        label: format!("scene {}", entry.name),
        message: e.to_string(),
    })?;
    Ok((
        loaded.scene,
        loaded.warnings.iter().map(|w| w.to_string()).collect(),
    ))
}

/// Computes the reference of `scene` as `spec.reference` asks (`None` for
/// `kind = "none"`).
pub fn compute_reference(
    spec: &Spec,
    entry: &SceneEntry,
    scene: &Scene,
) -> Result<Option<Reference>, ExperimentError> {
    let start = Instant::now();
    let fail = |e: ClassicError| ExperimentError::Cell {
        label: format!("reference for {}", entry.name),
        message: e.to_string(),
    };
    let mut noise = None;
    let surfaces = match &spec.reference {
        ReferenceSpec::None => return Ok(None),
        ReferenceSpec::PathTracer { spp, seed } => {
            let tracer = PathTracer::new(scene);
            let opts = PathTracerOptions {
                seed: *seed,
                surface_samples: (*spp).min(u32::MAX as u64) as u32,
                ..PathTracerOptions::default()
            };
            let est = tracer.surface_radiance(&opts);
            let (mut num, mut den) = (0.0, 0.0);
            for e in &est {
                num += e.area * e.stderr.unwrap_or(Rgb::ZERO).norm_squared();
                den += e.area * e.radiance.norm_squared();
            }
            noise = (den > 0.0).then(|| (num / den).sqrt());
            est
        }
        ReferenceSpec::ClosedForm => furnace_closed_form(entry, scene)?,
        ReferenceSpec::Direct {
            max_edge,
            visibility_samples,
        } => {
            let config = ClassicConfig {
                max_edge: *max_edge,
                method: DenseMethod::Direct,
                visibility_samples: *visibility_samples as usize,
                ..ClassicConfig::default()
            };
            let run = classic::run(scene, &config).map_err(fail)?;
            run.solution.surface_radiance(scene)
        }
        ReferenceSpec::Classic {
            max_edge,
            tolerance,
            visibility_samples,
        } => {
            let config = ClassicConfig {
                max_edge: *max_edge,
                method: DenseMethod::GaussSeidel,
                visibility_samples: *visibility_samples as usize,
                stop: StopRule {
                    tolerance: *tolerance,
                    max_iterations: 100_000,
                    time_budget: None,
                },
                ..ClassicConfig::default()
            };
            let run = classic::run(scene, &config).map_err(fail)?;
            run.solution.surface_radiance(scene)
        }
    };
    Ok(Some(Reference {
        scene: entry.name.clone(),
        spec: spec.reference.clone(),
        seconds: start.elapsed().as_secs_f64(),
        surfaces,
        noise,
    }))
}

/// The furnace's exact answer L = Le / (1 − ρ) on every surface.
fn furnace_closed_form(
    entry: &SceneEntry,
    scene: &Scene,
) -> Result<Vec<SurfaceRadiance>, ExperimentError> {
    let m = scene
        .materials
        .first()
        .ok_or_else(|| ExperimentError::Cell {
            label: format!("reference for {}", entry.name),
            message: "the scene has no material".to_string(),
        })?;
    let l = m.emission.zip(m.reflectance, |e, r| e / (1.0 - r));
    Ok(scene
        .surfaces
        .iter()
        .zip(scene.surface_areas())
        .map(|(s, area)| SurfaceRadiance {
            name: s.name.clone(),
            area,
            radiance: l,
            stderr: None,
        })
        .collect())
}

/// Runs one cell. The only function that dispatches on the method kind.
pub fn run_cell(cell: &Cell, input: &CellInput) -> Result<CellResult, ExperimentError> {
    let spec = input.spec;
    let method = &spec.methods[cell.method];
    let mut result = CellResult::empty(spec, cell);
    match method.kind {
        MethodKind::FormFactor => run_form_factor(cell, &mut result)?,
        MethodKind::Jacobi
        | MethodKind::GaussSeidel
        | MethodKind::Sor
        | MethodKind::Direct
        | MethodKind::Progressive => run_classic(cell, method.kind, input, &mut result)?,
        MethodKind::Hierarchical => run_hierarchical(cell, input, &mut result)?,
    }
    if let (Some(reference), false) = (input.reference, result.surfaces.is_empty()) {
        result.error = Some(surface_error(&result.surfaces, &reference.surfaces));
        // Floor: 1e-3 of the brightest reference surface, so black surfaces do not divide by 0.
        let floor = 1e-3
            * reference
                .surfaces
                .iter()
                .map(|s| s.radiance.max_channel())
                .fold(0.0, Real::max);
        result.max_relative_error = Some(max_surface_relative_error(
            &result.surfaces,
            &reference.surfaces,
            floor.max(Real::MIN_POSITIVE),
        ));
    }
    if let Some(hit) = result
        .history
        .iter()
        .find(|h| h.error.is_some_and(|e| e <= spec.error_target))
    {
        result.iterations_to_target = Some(hit.iteration as u64);
        result.seconds_to_target = Some(hit.seconds);
    }
    if result.memory_bytes == 0 {
        result.memory_bytes = result.stats.links * result.stats.link_bytes;
    }
    Ok(result)
}

fn real_param(cell: &Cell, name: &str) -> Option<Real> {
    cell.params.get(name).and_then(ParamValue::as_real)
}

/// The stopping rule of a cell: `tolerance`, `max_iterations`, `time_budget`
/// over [`StopRule::default`].
fn stop_rule(cell: &Cell) -> StopRule {
    let d = StopRule::default();
    StopRule {
        tolerance: real_param(cell, "tolerance").unwrap_or(d.tolerance),
        max_iterations: real_param(cell, "max_iterations").map_or(d.max_iterations, |v| v as usize),
        time_budget: real_param(cell, "time_budget").or(d.time_budget),
    }
}

fn run_hierarchical(
    cell: &Cell,
    input: &CellInput,
    result: &mut CellResult,
) -> Result<(), ExperimentError> {
    let scene = input.scene.ok_or_else(|| ExperimentError::Cell {
        label: cell.id.clone(),
        message: "hierarchical radiosity needs a scene".into(),
    })?;
    let text = |k: &str| cell.params.get(k).and_then(ParamValue::as_text);
    let d = HierarchyConfig::default();
    // Validated by the spec; absent means the library's default.
    let oracle = text("oracle")
        .and_then(|name| name.parse::<OracleKind>().ok())
        .unwrap_or(d.oracle);
    let omega = real_param(cell, "omega");
    let iteration = match (text("iteration"), omega) {
        (Some("jacobi"), _) => Iteration::Jacobi,
        (Some("sor"), w) | (None, w @ Some(_)) => Iteration::Sor {
            omega: w.unwrap_or(classic::DEFAULT_OMEGA),
        },
        _ => Iteration::GaussSeidel,
    };
    let min_area = match (
        real_param(cell, "min_area"),
        real_param(cell, "min_area_fraction"),
    ) {
        (Some(a), _) => MinArea::Absolute(a),
        (None, Some(f)) => MinArea::Fraction(f),
        (None, None) => d.min_area,
    };
    let config = HierarchyConfig {
        oracle,
        eps: real_param(cell, "eps").unwrap_or(HierarchyConfig::default_eps(oracle)),
        min_area,
        iteration,
        stop: stop_rule(cell),
        visibility_samples: real_param(cell, "visibility_samples")
            .map_or(d.visibility_samples, |v| v as usize),
        seed: real_param(cell, "seed").map_or(d.seed, |v| v as u64),
        max_links: real_param(cell, "max_links").map_or(d.max_links, |v| v as u64),
        reference: input
            .reference
            .map(|r| r.surfaces.iter().map(|s| s.radiance).collect()),
        uniform_level: real_param(cell, "uniform_level").map(|v| v as u32),
        uniform_max_edge: real_param(cell, "uniform_max_edge"),
    };
    let run = hierarchy::run(scene, &config).map_err(|e| ExperimentError::Cell {
        label: cell.id.clone(),
        message: e.to_string(),
    })?;
    result.stats = run.report.stats;
    result.converged = run.report.converged;
    result.final_residual = run.report.history.last().map(|h| h.residual);
    result.history = run.report.history;
    result.surfaces = run.solution.surface_radiance(scene);
    if !run.report.converged {
        result.warnings.push(format!(
            "hierarchical stopped after {} iterations without reaching tolerance {:e}",
            result.stats.iterations, config.stop.tolerance
        ));
    }
    Ok(())
}

fn run_classic(
    cell: &Cell,
    kind: MethodKind,
    input: &CellInput,
    result: &mut CellResult,
) -> Result<(), ExperimentError> {
    let scene = input.scene.ok_or_else(|| ExperimentError::Cell {
        label: cell.id.clone(),
        message: "a classical method needs a scene".into(),
    })?;
    let d = ClassicConfig::default();
    let method = match kind {
        MethodKind::Jacobi => DenseMethod::Jacobi,
        MethodKind::Sor => DenseMethod::Sor {
            omega: real_param(cell, "omega").unwrap_or(classic::DEFAULT_OMEGA),
        },
        MethodKind::Direct => DenseMethod::Direct,
        MethodKind::Progressive => DenseMethod::Progressive(ProgressiveOptions {
            snapshot_every: 0,
            ambient: true,
        }),
        _ => DenseMethod::GaussSeidel,
    };
    let config = ClassicConfig {
        max_edge: real_param(cell, "max_edge"),
        method,
        stop: stop_rule(cell),
        visibility_samples: real_param(cell, "visibility_samples")
            .map_or(d.visibility_samples, |v| v as usize),
        seed: real_param(cell, "seed").map_or(d.seed, |v| v as u64),
        max_matrix_mb: real_param(cell, "max_matrix_mb").unwrap_or(d.max_matrix_mb),
        reference: input
            .reference
            .map(|r| r.surfaces.iter().map(|s| s.radiance).collect()),
        ..d
    };
    let run = classic::run(scene, &config).map_err(|e| ExperimentError::Cell {
        label: cell.id.clone(),
        message: e.to_string(),
    })?;
    result.stats = run.report.stats;
    result.converged = run.report.converged;
    result.final_residual = run.report.history.last().map(|h| h.residual);
    // The classical solvers time their history from the start of the solve;
    // shift it to the start of the run, as the hierarchical history is.
    let setup = run.report.stats.seconds.setup;
    result.history = run.report.history;
    for h in &mut result.history {
        h.seconds += setup;
    }
    result.surfaces = run.solution.surface_radiance(scene);
    result.warnings = run.warnings;
    // The dense matrix holds n² entries whatever their values; progressive
    // refinement stores none.
    if method.needs_matrix() {
        let n = result.stats.elements;
        result.memory_bytes = n * n * classic::matrix::ENTRY_BYTES as u64;
    }
    Ok(())
}

/// One closed-form case: a point or a polygon to a polygon, and its exact F.
struct Case {
    receiver: Receiver,
    source: Polygon,
    exact: Real,
}

enum Receiver {
    Point(Vec3, Vec3),
    Polygon(Polygon),
}

fn read_cases() -> Result<Vec<Case>, ExperimentError> {
    let bad = |m: String| ExperimentError::Corrupt {
        path: "experiments/data/view_factors.json".into(),
        message: m,
    };
    let doc: serde_json::Value =
        serde_json::from_str(VIEW_FACTORS_JSON).map_err(|e| bad(e.to_string()))?;
    let vec3 = |v: &serde_json::Value| -> Option<Vec3> {
        let a = v.as_array()?;
        Some(Vec3::new(
            a.first()?.as_f64()?,
            a.get(1)?.as_f64()?,
            a.get(2)?.as_f64()?,
        ))
    };
    let poly = |v: &serde_json::Value| -> Option<Polygon> {
        let pts: Option<Vec<Vec3>> = v.as_array()?.iter().map(vec3).collect();
        Polygon::from_vertices(&pts?)
    };
    let mut cases = Vec::new();
    for c in doc["point_to_polygon"].as_array().into_iter().flatten() {
        let case = (|| {
            Some(Case {
                receiver: Receiver::Point(vec3(&c["point"])?, vec3(&c["normal"])?.normalize()),
                source: poly(&c["polygon"])?,
                exact: c["F"].as_f64()?,
            })
        })()
        .ok_or_else(|| bad(format!("malformed point_to_polygon case {c}")))?;
        cases.push(case);
    }
    for c in doc["polygon_to_polygon"].as_array().into_iter().flatten() {
        let case = (|| {
            Some(Case {
                receiver: Receiver::Polygon(poly(&c["poly_i"])?),
                source: poly(&c["poly_j"])?,
                exact: c["F_ij"].as_f64()?,
            })
        })()
        .ok_or_else(|| bad(format!("malformed polygon_to_polygon case {c}")))?;
        cases.push(case);
    }
    Ok(cases)
}

fn int_param(cell: &Cell, name: &str, default: usize) -> usize {
    cell.params
        .get(name)
        .and_then(ParamValue::as_real)
        .map_or(default, |v| v as usize)
}

fn run_form_factor(cell: &Cell, result: &mut CellResult) -> Result<(), ExperimentError> {
    let text = |name: &str, default: &str| -> String {
        cell.params
            .get(name)
            .and_then(ParamValue::as_text)
            .unwrap_or(default)
            .to_string()
    };
    let kernel_name = text("kernel", "exact");
    let which = text("cases", "all");
    let order = int_param(cell, "order", DEFAULT_QUADRATURE_ORDER);
    let resolution = int_param(cell, "resolution", DEFAULT_HEMICUBE_RESOLUTION);
    let samples = int_param(cell, "samples", 1).max(1);
    let kernel = match kernel_name.as_str() {
        "quadrature" => Kernel::Quadrature { order },
        "disk" => Kernel::Disk,
        "hemicube" => Kernel::Hemicube { resolution },
        _ => Kernel::Exact,
    };
    let cases: Vec<Case> = read_cases()?
        .into_iter()
        .filter(|c| match which.as_str() {
            "point" => matches!(c.receiver, Receiver::Point(..)),
            "polygon" => matches!(c.receiver, Receiver::Polygon(_)),
            _ => true,
        })
        .collect();
    let start = Instant::now();
    // The hemicube's delta form factors are computed once per cell (setup).
    let cube = matches!(kernel, Kernel::Hemicube { .. }).then(|| Hemicube::new(resolution));
    let setup = start.elapsed().as_secs_f64();
    let mut scratch = HemicubeScratch::default();
    let mut cost = Cost::default();
    let mut row = [0.0];
    // The kernel's point form: F(x, n → source).
    let mut at_point = |x: Vec3, n: Vec3, source: &Polygon, cost: &mut Cost| -> Real {
        match (&kernel, &cube) {
            (Kernel::Disk, _) => {
                cost.form_factor_evals += 1;
                disk::point_to_polygon(x, n, source)
            }
            (Kernel::Hemicube { .. }, Some(cube)) => {
                cube.row_into(
                    std::slice::from_ref(source),
                    x,
                    n,
                    NO_SKIP,
                    &mut scratch,
                    &mut row,
                    cost,
                );
                row[0]
            }
            // Exact, and quadrature's inner kernel, at a point.
            _ => {
                cost.form_factor_evals += 1;
                analytic::point_to_polygon(x, n, source)
            }
        }
    };
    let mut sum_sq = 0.0;
    let mut max_rel: Real = 0.0;
    for case in &cases {
        let f = match (&case.receiver, &kernel) {
            (Receiver::Point(x, n), _) => at_point(*x, *n, &case.source, &mut cost),
            (Receiver::Polygon(p), Kernel::Quadrature { .. }) => {
                cost += kernel.cost();
                estimate(p, &case.source, &kernel)
            }
            (Receiver::Polygon(p), _) => {
                // Midpoint rule over a samples × samples grid of the receiver's
                // parameter square: F_ij = (1/A_i) ∫ F(x → A_j) dA_i.
                let n = p.normal();
                let h = 1.0 / samples as Real;
                let mut acc = 0.0;
                for a in 0..samples {
                    for b in 0..samples {
                        let (u, v) = ((a as Real + 0.5) * h, (b as Real + 0.5) * h);
                        acc += p.jacobian_at(u, v)
                            * at_point(p.point_at(u, v), n, &case.source, &mut cost);
                    }
                }
                acc * h * h / p.area()
            }
        };
        let rel = (f - case.exact).abs() / case.exact;
        sum_sq += rel * rel;
        max_rel = max_rel.max(rel);
    }
    let total = start.elapsed().as_secs_f64();
    result.stats = Stats {
        form_factor_evals: cost.form_factor_evals,
        rays: cost.rays,
        seconds: Seconds {
            setup,
            refine: 0.0,
            solve: total - setup,
            total,
        },
        ..Stats::default()
    };
    result.converged = true;
    result.error = Some((sum_sq / cases.len().max(1) as Real).sqrt());
    result.max_relative_error = Some(max_rel);
    Ok(())
}
