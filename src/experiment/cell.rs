//! How does one run go? [`run_cell`] turns a grid point into a solver call and
//! its report into a [`CellResult`]; [`compute_reference`] makes the per-scene
//! reference the errors are measured against. This file is the only part of the
//! experiment machinery that knows the solvers.

use super::ExperimentError;
use super::spec::{Cell, MethodKind, ParamValue, ReferenceSpec, SceneEntry, Spec, StoredReference};
use crate::classic::{self, ClassicConfig, ClassicError, DenseMethod};
use crate::form_factor::hemicube::NO_SKIP;
use crate::form_factor::{
    Cost, Hemicube, HemicubeScratch, Kernel, analytic, disk, estimate_counted,
};
use crate::geometry::Polygon;
use crate::hierarchy::{self, HierarchyConfig};
use crate::math::{Real, Rgb, Vec3};
use crate::mesh::{self, MeshOptions};
use crate::params::{CaseSet, KernelKind, MethodParams};
use crate::render::compare::{self, IMAGE_BIN};
use crate::render::path_tracer::{PathTracer, PathTracerOptions};
use crate::render::{HdrImage, MeshRenderer, PinholeCamera, RenderOptions};
use crate::scene::Scene;
use crate::solution::{Solution, SurfaceRadiance, max_surface_relative_error, surface_error};
use crate::solve::{IterationRecord, Seconds, Stats, StopRule};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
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
    /// The largest |ΣL − ΣL*| / ΣL* (channels summed) of any non-emitting surface.
    #[serde(default)]
    pub worst_surface_error: Option<Real>,
    /// The surface with that error.
    #[serde(default)]
    pub worst_surface: Option<String>,
    /// The same largest error over the non-emitting surfaces of at least
    /// [`BIG_SURFACE_FRACTION`] of the scene's area.
    #[serde(default)]
    pub big_surface_error: Option<Real>,
    /// The binned relative RMSE of the method's image against the reference
    /// image (`render::compare::binned_relative_rmse`, bins near emitter pixels
    /// left out), where the reference has an image.
    #[serde(default)]
    pub image_error: Option<Real>,
    /// Bytes of links (or matrix entries): links × bytes per link, and the
    /// hierarchy's leaf links × [`Hierarchy::LEAF_LINK_BYTES`](crate::hierarchy::Hierarchy::LEAF_LINK_BYTES).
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
    /// Each run's phase times when the spec repeats cells (`repeat` > 1; empty
    /// otherwise, when `stats.seconds` is the one run's).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub timings: Vec<Seconds>,
    /// Each run's `seconds_to_target`, when the spec repeats cells and every
    /// run reached the target.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub target_timings: Vec<Real>,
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
            worst_surface_error: None,
            worst_surface: None,
            big_surface_error: None,
            image_error: None,
            memory_bytes: 0,
            iterations_to_target: None,
            seconds_to_target: None,
            history: Vec::new(),
            surfaces: Vec::new(),
            warnings: Vec::new(),
            failure: None,
            timings: Vec::new(),
            target_timings: Vec::new(),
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
    /// are noise (absent for deterministic references). Over the non-emitting
    /// surfaces for stored references, as their errors are.
    #[serde(default)]
    pub noise: Option<Real>,
    /// The reference image, for stored references that have one.
    #[serde(default)]
    pub image: Option<PathBuf>,
    /// The reference image's own relative error over the bins the image error
    /// compares (`render::compare::binned_noise`), when its standard-error
    /// image exists.
    #[serde(default)]
    pub image_noise: Option<Real>,
}

/// A surface counts as big, for `big_surface_error`, from this fraction of the
/// scene's area (5 %).
pub const BIG_SURFACE_FRACTION: Real = 0.05;

/// A stored reference image, ready to compare against: the image, the camera
/// at its size, and the bins the image error leaves out.
#[derive(Clone, Debug)]
pub struct ReferenceImage {
    /// The reference's linear radiance.
    pub image: HdrImage,
    /// The scene's camera at the image's size.
    pub camera: PinholeCamera,
    /// Per bin of [`IMAGE_BIN`] × [`IMAGE_BIN`] pixels, row-major: whether the
    /// bin or one of its 8 neighbours holds an emitter pixel.
    pub excluded: Vec<bool>,
}

impl ReferenceImage {
    /// Reads the image at `path` and finds the emitter bins of `scene`'s camera.
    pub fn load(scene: &Scene, path: &Path) -> Result<ReferenceImage, String> {
        let image = HdrImage::load(path).map_err(|e| format!("image {}: {e}", path.display()))?;
        let camera = scene.camera.ok_or_else(|| {
            format!(
                "image {}: the scene has no camera to render it from",
                path.display()
            )
        })?;
        let camera = PinholeCamera::new(&camera, image.width, image.height)
            .map_err(|e| format!("image {}: {e}", path.display()))?;
        let emitters = compare::emitter_pixels(scene, &camera);
        let excluded = compare::bin_mask(&emitters, image.width, image.height, IMAGE_BIN, 1);
        if excluded.iter().all(|&x| x) {
            return Err(format!(
                "image {}: emitters cover every bin: nothing left to compare",
                path.display()
            ));
        }
        Ok(ReferenceImage {
            image,
            camera,
            excluded,
        })
    }
}

/// The surfaces of a stored run record (`RunRecord` schema; only `surfaces` is read).
pub fn read_stored_surfaces(path: &Path) -> Result<Vec<SurfaceRadiance>, String> {
    #[derive(Deserialize)]
    struct Record {
        surfaces: Vec<SurfaceRadiance>,
    }
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let record: Record = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not a run record with surfaces[]: {e}", path.display()))?;
    Ok(record.surfaces)
}

/// `stored` in the scene's surface order, matched by name, with the scene's
/// areas; an error names the surfaces missing on either side and areas that
/// disagree by more than 0.1 %.
pub fn match_surfaces(
    scene: &Scene,
    stored: &[SurfaceRadiance],
    path: &Path,
) -> Result<Vec<SurfaceRadiance>, String> {
    let names: Vec<&str> = scene.surfaces.iter().map(|s| s.name.as_str()).collect();
    let missing: Vec<&str> = names
        .iter()
        .copied()
        .filter(|n| !stored.iter().any(|s| s.name == *n))
        .collect();
    let extra: Vec<&str> = stored
        .iter()
        .map(|s| s.name.as_str())
        .filter(|n| !names.contains(n))
        .collect();
    if !missing.is_empty() || !extra.is_empty() {
        return Err(format!(
            "{}: surfaces do not match the scene's by name: missing from the reference: [{}]; \
             not in the scene: [{}]",
            path.display(),
            missing.join(", "),
            extra.join(", ")
        ));
    }
    let mut out = Vec::with_capacity(names.len());
    for (name, area) in names.iter().zip(scene.surface_areas()) {
        let s = stored
            .iter()
            .find(|s| s.name == *name)
            .expect("matched above");
        if (s.area - area).abs() > 1e-3 * area.max(Real::MIN_POSITIVE) {
            return Err(format!(
                "{}: surface `{name}` has area {} in the reference but {area} in the scene",
                path.display(),
                s.area
            ));
        }
        if !s.radiance.is_finite() {
            return Err(format!(
                "{}: surface `{name}` has a non-finite radiance",
                path.display()
            ));
        }
        out.push(SurfaceRadiance { area, ..s.clone() });
    }
    Ok(out)
}

/// Checks a scene's stored reference before anything runs: the scene loads, the
/// record's surfaces match the scene's, and the image (if any) loads and fits
/// the scene's camera. The message starts with `image` for image problems.
pub fn check_stored(entry: &SceneEntry, stored: &StoredReference) -> Result<(), String> {
    let (scene, _) = load_scene(entry).map_err(|e| e.to_string())?;
    let surfaces = read_stored_surfaces(&stored.record)?;
    match_surfaces(&scene, &surfaces, &stored.record)?;
    if let Some(path) = &stored.image {
        ReferenceImage::load(&scene, path)?;
    }
    Ok(())
}

/// The area-weighted relative standard error √(Σ A σ²) / √(Σ A ‖L‖²) of a
/// Monte Carlo reference (`None` without standard errors).
fn reference_noise<'a>(surfaces: impl Iterator<Item = &'a SurfaceRadiance>) -> Option<Real> {
    let (mut num, mut den, mut any) = (0.0, 0.0, false);
    for e in surfaces {
        any |= e.stderr.is_some();
        num += e.area * e.stderr.unwrap_or(Rgb::ZERO).norm_squared();
        den += e.area * e.radiance.norm_squared();
    }
    (any && den > 0.0).then(|| (num / den).sqrt())
}

/// What a cell runs on besides its parameters.
pub struct CellInput<'a> {
    /// The experiment.
    pub spec: &'a Spec,
    /// The loaded scene (`None` for kinds that need none).
    pub scene: Option<&'a Scene>,
    /// The scene's reference, when the spec asks for one.
    pub reference: Option<&'a Reference>,
    /// The scene's reference image, for stored references that have one.
    pub image: Option<&'a ReferenceImage>,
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
/// `kind = "none"`). `image` is the stored reference image, already loaded
/// (see [`ReferenceImage::load`]), for its noise.
pub fn compute_reference(
    spec: &Spec,
    entry: &SceneEntry,
    scene: &Scene,
    image: Option<&ReferenceImage>,
) -> Result<Option<Reference>, ExperimentError> {
    let start = Instant::now();
    let fail = |e: ClassicError| ExperimentError::Cell {
        label: format!("reference for {}", entry.name),
        message: e.to_string(),
    };
    let fail_text = |message: String| ExperimentError::Cell {
        label: format!("reference for {}", entry.name),
        message,
    };
    let (mut noise, mut image_path, mut image_noise) = (None, None, None);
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
            noise = reference_noise(est.iter());
            est
        }
        ReferenceSpec::Stored { .. } => {
            let stored = entry
                .stored
                .as_ref()
                .ok_or_else(|| fail_text("no stored files".into()))?;
            let surfaces = read_stored_surfaces(&stored.record)
                .and_then(|s| match_surfaces(scene, &s, &stored.record))
                .map_err(fail_text)?;
            let emits = scene.emitting_surfaces();
            noise = reference_noise(surfaces.iter().zip(&emits).filter(|p| !p.1).map(|p| p.0));
            image_path = stored.image.clone();
            if let (Some(reference), Some(stderr)) = (image, &stored.image_stderr) {
                image_noise = stored_image_noise(reference, stderr).map_err(fail_text)?;
            }
            surfaces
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
        image: image_path,
        image_noise,
    }))
}

/// The reference image's noise over the bins the image error compares, from
/// its standard-error image at `stderr_path`.
fn stored_image_noise(
    reference: &ReferenceImage,
    stderr_path: &Path,
) -> Result<Option<Real>, String> {
    let stderr =
        HdrImage::load(stderr_path).map_err(|e| format!("image {}: {e}", stderr_path.display()))?;
    Ok(compare::binned_noise(
        &reference.image,
        &stderr,
        IMAGE_BIN,
        Some(&reference.excluded),
    )
    .ok())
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
    let solution = match method.kind {
        MethodKind::FormFactor => {
            run_form_factor(cell, &mut result)?;
            None
        }
        MethodKind::Jacobi
        | MethodKind::GaussSeidel
        | MethodKind::Sor
        | MethodKind::Direct
        | MethodKind::Progressive => Some(run_classic(cell, method.kind, input, &mut result)?),
        MethodKind::Hierarchical => Some(run_hierarchical(cell, input, &mut result)?),
    };
    if let (Some(reference), Some(scene)) = (input.reference, input.scene) {
        if !result.surfaces.is_empty() {
            let stored = matches!(spec.reference, ReferenceSpec::Stored { .. });
            score_surfaces(&mut result, scene, reference, stored);
        }
    }
    if let (Some(image), Some(scene), Some(solution)) = (input.image, input.scene, &solution) {
        match image_error(scene, solution, image) {
            Ok(e) => result.image_error = Some(e),
            Err(e) => result.warnings.push(format!("no image error: {e}")),
        }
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
        result.memory_bytes = result.stats.links * result.stats.link_bytes
            + result.stats.leaf_links * crate::hierarchy::Hierarchy::LEAF_LINK_BYTES as u64;
    }
    Ok(result)
}

/// Fills the per-surface error columns of `result` against `reference`.
/// Against a stored reference, `error` and `max_relative_error` leave out the
/// emitters (whose radiance, mostly Le, would hide the rest); the worst-surface
/// columns always do.
fn score_surfaces(result: &mut CellResult, scene: &Scene, reference: &Reference, stored: bool) {
    let emits = scene.emitting_surfaces();
    let kept = |keep_emitters: bool| -> (Vec<SurfaceRadiance>, Vec<SurfaceRadiance>) {
        result
            .surfaces
            .iter()
            .zip(&reference.surfaces)
            .zip(&emits)
            .filter(|(_, e)| keep_emitters || !**e)
            .map(|((a, b), _)| (a.clone(), b.clone()))
            .unzip()
    };
    let (est, refs) = kept(!stored);
    result.error = Some(surface_error(&est, &refs));
    // Floor: 1e-3 of the brightest reference surface, so black surfaces do not divide by 0.
    let floor = 1e-3
        * refs
            .iter()
            .map(|s| s.radiance.max_channel())
            .fold(0.0, Real::max);
    result.max_relative_error = Some(max_surface_relative_error(
        &est,
        &refs,
        floor.max(Real::MIN_POSITIVE),
    ));
    let (est, refs) = kept(false);
    let total_area: Real = scene.surface_areas().iter().sum();
    if let Some((name, e)) = worst_surface(&est, &refs, 0.0) {
        result.worst_surface = Some(name);
        result.worst_surface_error = Some(e);
    }
    result.big_surface_error =
        worst_surface(&est, &refs, BIG_SURFACE_FRACTION * total_area).map(|w| w.1);
}

/// The surface of area at least `min_area` with the largest |ΣL − ΣL*| / ΣL*
/// (channels summed), and that error; surfaces with ΣL* = 0 do not count.
fn worst_surface(
    estimate: &[SurfaceRadiance],
    reference: &[SurfaceRadiance],
    min_area: Real,
) -> Option<(String, Real)> {
    estimate
        .iter()
        .zip(reference)
        .filter(|(_, r)| r.area >= min_area && r.radiance.sum() > 0.0)
        .map(|(e, r)| {
            let rel = (e.radiance.sum() - r.radiance.sum()).abs() / r.radiance.sum();
            (r.name.clone(), rel)
        })
        .fold(None, |best: Option<(String, Real)>, (n, e)| match best {
            Some(b) if b.1 >= e => Some(b),
            _ => Some((n, e)),
        })
}

/// The binned relative RMSE of `solution`'s image (the conforming mesh with
/// smooth radiance, rendered as `radiosity solve --image` does) against the
/// reference image, the bins near emitter pixels left out.
fn image_error(
    scene: &Scene,
    solution: &Solution,
    reference: &ReferenceImage,
) -> Result<Real, String> {
    let mesh = mesh::build(scene, solution, &MeshOptions::default()).map_err(|e| e.to_string())?;
    let rendering = MeshRenderer::new(&mesh).render(&reference.camera, &RenderOptions::default());
    compare::binned_relative_rmse(
        &rendering.image,
        &reference.image,
        IMAGE_BIN,
        Some(&reference.excluded),
    )
    .map_err(|e| e.to_string())
}

/// The cell's parameters, typed (the spec checked them when it was read).
fn method_params(cell: &Cell, kind: MethodKind) -> Result<MethodParams, ExperimentError> {
    let table = cell
        .params
        .iter()
        .map(|(k, v)| (k.clone(), v.to_toml()))
        .collect();
    MethodParams::from_table(kind, &table).map_err(|e| ExperimentError::Cell {
        label: cell.id.clone(),
        message: e.to_string(),
    })
}

fn run_hierarchical(
    cell: &Cell,
    input: &CellInput,
    result: &mut CellResult,
) -> Result<Solution, ExperimentError> {
    let scene = input.scene.ok_or_else(|| ExperimentError::Cell {
        label: cell.id.clone(),
        message: "hierarchical radiosity needs a scene".into(),
    })?;
    let params = method_params(cell, MethodKind::Hierarchical)?;
    let config = HierarchyConfig::from_params(&params).map_err(|e| ExperimentError::Cell {
        label: cell.id.clone(),
        message: e.to_string(),
    })?;
    let error =
        |s: &[SurfaceRadiance]| surface_error(s, input.reference.map_or(&[][..], |r| &r.surfaces));
    let run = match input.reference {
        Some(_) => hierarchy::run_evaluated(scene, &config, &error),
        None => hierarchy::run(scene, &config),
    }
    .map_err(|e| ExperimentError::Cell {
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
    Ok(run.solution)
}

fn run_classic(
    cell: &Cell,
    kind: MethodKind,
    input: &CellInput,
    result: &mut CellResult,
) -> Result<Solution, ExperimentError> {
    let scene = input.scene.ok_or_else(|| ExperimentError::Cell {
        label: cell.id.clone(),
        message: "a classical method needs a scene".into(),
    })?;
    let params = method_params(cell, kind)?;
    let config =
        ClassicConfig::from_params(kind, &params, scene).map_err(|e| ExperimentError::Cell {
            label: cell.id.clone(),
            message: e.to_string(),
        })?;
    let method = config.method;
    let error =
        |s: &[SurfaceRadiance]| surface_error(s, input.reference.map_or(&[][..], |r| &r.surfaces));
    let run = classic::run_evaluated(scene, &config, input.reference.map(|_| &error as _))
        .map_err(|e| ExperimentError::Cell {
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
    Ok(run.solution)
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

/// The centres (u, v) of a samples × samples grid over the parameter square,
/// u outer: the receiver points of the form-factor experiments' midpoint rule.
fn midpoint_grid(samples: usize) -> impl Iterator<Item = (Real, Real)> {
    let h = 1.0 / samples as Real;
    (0..samples).flat_map(move |a| {
        (0..samples).map(move |b| ((a as Real + 0.5) * h, (b as Real + 0.5) * h))
    })
}

/// One closed-form case by the GPU hemicube: the source alone on the device,
/// one hemicube at the receiving point, or at the centres of the receiver's
/// samples × samples grid (the midpoint rule of the CPU kernels), all in one
/// batch.
fn gpu_case(
    context: &crate::form_factor::gpu::GpuContext,
    case: &Case,
    resolution: usize,
    samples: usize,
    cost: &mut Cost,
) -> Result<Real, crate::form_factor::gpu::GpuError> {
    use crate::form_factor::gpu::{GpuHemicube, HemicubeQuery};
    let gpu = GpuHemicube::with_context(
        context.clone(),
        std::slice::from_ref(&case.source),
        resolution,
    )?;
    let (queries, weights): (Vec<HemicubeQuery>, Vec<Real>) = match &case.receiver {
        Receiver::Point(x, n) => (
            vec![HemicubeQuery {
                centre: *x,
                normal: *n,
                skip: NO_SKIP,
            }],
            vec![1.0],
        ),
        Receiver::Polygon(p) => {
            let h = 1.0 / samples as Real;
            midpoint_grid(samples)
                .map(|(u, v)| {
                    (
                        HemicubeQuery {
                            centre: p.point_at(u, v),
                            normal: p.normal(),
                            skip: NO_SKIP,
                        },
                        p.jacobian_at(u, v) * h * h / p.area(),
                    )
                })
                .unzip()
        }
    };
    let mut rows = vec![0.0; queries.len()];
    gpu.rows_into(&queries, &mut rows, cost)?;
    Ok(rows.iter().zip(&weights).map(|(f, w)| f * w).sum())
}

fn run_form_factor(cell: &Cell, result: &mut CellResult) -> Result<(), ExperimentError> {
    let p = method_params(cell, MethodKind::FormFactor)?.form_factor;
    let (order, resolution) = (p.order.map(|o| o as usize), p.resolution as usize);
    let samples = p.samples as usize;
    let kernel = match p.kernel {
        KernelKind::Exact => Kernel::Exact,
        KernelKind::Quadrature => order.map_or(Kernel::AdaptiveQuadrature, |order| {
            Kernel::Quadrature { order }
        }),
        KernelKind::Disk => Kernel::Disk,
        KernelKind::Hemicube | KernelKind::GpuHemicube => Kernel::Hemicube { resolution },
    };
    let on_gpu = p.kernel == KernelKind::GpuHemicube;
    let cases: Vec<Case> = read_cases()?
        .into_iter()
        .filter(|c| match p.cases {
            CaseSet::Point => matches!(c.receiver, Receiver::Point(..)),
            CaseSet::Polygon => matches!(c.receiver, Receiver::Polygon(_)),
            CaseSet::All => true,
        })
        .collect();
    let start = Instant::now();
    // The hemicube's delta form factors are computed once per cell (setup).
    let cube =
        (matches!(kernel, Kernel::Hemicube { .. }) && !on_gpu).then(|| Hemicube::new(resolution));
    let gpu_failed = |e: crate::form_factor::gpu::GpuError| ExperimentError::Cell {
        label: cell.id.clone(),
        message: e.to_string(),
    };
    // The GPU's device, found once per cell (setup); each case uploads its source.
    let gpu = on_gpu
        .then(crate::form_factor::gpu::GpuContext::new)
        .transpose()
        .map_err(gpu_failed)?;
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
            _ if let Some(context) = &gpu => {
                gpu_case(context, case, resolution, samples, &mut cost).map_err(gpu_failed)?
            }
            (Receiver::Point(x, n), _) => at_point(*x, *n, &case.source, &mut cost),
            (Receiver::Polygon(p), Kernel::Quadrature { .. } | Kernel::AdaptiveQuadrature) => {
                estimate_counted(p, &case.source, &kernel, &mut cost)
            }
            (Receiver::Polygon(p), _) => {
                // Midpoint rule over a samples × samples grid of the receiver's
                // parameter square: F_ij = (1/A_i) ∫ F(x → A_j) dA_i.
                let n = p.normal();
                let h = 1.0 / samples as Real;
                let mut acc = 0.0;
                for (u, v) in midpoint_grid(samples) {
                    acc += p.jacobian_at(u, v)
                        * at_point(p.point_at(u, v), n, &case.source, &mut cost);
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
