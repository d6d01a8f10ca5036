//! How is a grid run, resumed, sharded and merged? Every cell's result is
//! written atomically to `DIR/cells/<id>.json` as soon as it finishes, and the
//! tables are always rebuilt from those files, so a killed run loses at most the
//! cell in flight, `--resume` skips what is done, and merging shards gives the
//! very tables an unsharded run writes.
//!
//! Layout of an output folder:
//! `spec.json` (the validated spec), `cells/<id>.json` (one [`CellResult`] each),
//! `references/<scene>.json`, `runs.csv`, `history.csv`, `summary.json`,
//! `plots/<name>.{svg,png}`.

use super::ExperimentError;
use super::cell::{self, CellInput, CellResult, Reference, ReferenceImage};
use super::spec::{Cell, Spec};
use super::table;
use crate::io::write_atomic;
use crate::math::Real;
use crate::scene::Scene;
use crate::solve::Seconds;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// Which part of the grid a process runs: cells with `index % count == number − 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// 1-based shard number K (Slurm: `$SLURM_ARRAY_TASK_ID` with `--array=1-N`).
    pub number: usize,
    /// Number of shards N.
    pub count: usize,
}

impl Shard {
    /// Whether cell `index` belongs to this shard.
    pub fn owns(&self, index: usize) -> bool {
        index % self.count == self.number - 1
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.number, self.count)
    }
}

impl FromStr for Shard {
    type Err = String;
    /// Parses `K/N` with 1 ≤ K ≤ N.
    fn from_str(s: &str) -> Result<Shard, String> {
        let fail = || format!("shard `{s}` must read K/N with 1 ≤ K ≤ N (1-based), e.g. 2/8");
        let (k, n) = s.split_once('/').ok_or_else(fail)?;
        let number: usize = k.trim().parse().map_err(|_| fail())?;
        let count: usize = n.trim().parse().map_err(|_| fail())?;
        if count == 0 || number == 0 || number > count {
            return Err(fail());
        }
        Ok(Shard { number, count })
    }
}

/// How to run a spec.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOptions {
    /// The output folder.
    pub out: PathBuf,
    /// Keep the results already in `out` and run only the missing cells (default: false).
    pub resume: bool,
    /// Run only this shard (default: all cells).
    pub shard: Option<Shard>,
    /// Stop after running this many cells, as if killed (default: no limit);
    /// for tests and for chunking long grids.
    pub max_cells: Option<usize>,
}

impl RunOptions {
    /// Defaults: no resume, no shard, no limit.
    pub fn new(out: PathBuf) -> RunOptions {
        RunOptions {
            out,
            resume: false,
            shard: None,
            max_cells: None,
        }
    }
}

/// Progress, for a bar or a log. Library code does not print.
#[derive(Debug)]
pub enum Event<'a> {
    /// The cells this process will consider, and how many are already done.
    Plan {
        /// Cells in this shard.
        cells: usize,
        /// Of those, already done (resume).
        done: usize,
    },
    /// A scene's reference is being computed.
    Reference {
        /// The scene's name.
        scene: &'a str,
    },
    /// A cell starts.
    Start {
        /// The cell.
        cell: &'a Cell,
        /// Its legend label.
        label: String,
    },
    /// A cell finished (or failed; see `result.failure`).
    Done {
        /// Its result.
        result: &'a CellResult,
    },
    /// Tables and charts are being written.
    Tables,
}

/// What a run or merge did.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// Cells run now.
    pub ran: usize,
    /// Cells found done and skipped.
    pub skipped: usize,
    /// Cells that failed (recorded with their error).
    pub failed: usize,
    /// Cells of this shard (or the grid, for a merge) with no result yet.
    pub missing: Vec<String>,
    /// Chart files written.
    pub plots: Vec<PathBuf>,
    /// Warnings from scene loading and solvers.
    pub warnings: Vec<String>,
}

fn cell_path(out: &Path, id: &str) -> PathBuf {
    out.join("cells").join(format!("{id}.json"))
}

fn reference_path(out: &Path, scene: &str) -> PathBuf {
    out.join("references").join(format!("{scene}.json"))
}

/// Reads a cell result, `None` when the file is absent; a file that does not
/// belong to `cell` (same id, different grid point) is an error.
fn read_cell(out: &Path, cell: &Cell) -> Result<Option<CellResult>, ExperimentError> {
    let path = cell_path(out, &cell.id);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(ExperimentError::io(path, e)),
    };
    let r: CellResult = serde_json::from_str(&text).map_err(|e| ExperimentError::Corrupt {
        path: path.clone(),
        message: format!("{e}; delete it to rerun the cell"),
    })?;
    if r.id != cell.id || r.params != cell.params {
        return Err(ExperimentError::Corrupt {
            path,
            message: "holds another cell's result; delete it to rerun the cell".into(),
        });
    }
    Ok(Some(CellResult {
        index: cell.index,
        ..r
    }))
}

fn write_json<T: serde::Serialize>(path: &Path, v: &T) -> Result<(), ExperimentError> {
    let text = serde_json::to_string_pretty(v)
        .map_err(|e| ExperimentError::Usage(format!("{}: {e}", path.display())))?;
    write_atomic(path, text.as_bytes()).map_err(|e| ExperimentError::io(path, e))
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, ExperimentError> {
    let text = std::fs::read_to_string(path).map_err(|e| ExperimentError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| ExperimentError::Corrupt {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Runs `c` again until it has run `spec.repeat` times, keeping each run's
/// phase times in `result.timings` and `result.stats.seconds` at their
/// median. A rerun whose per-surface radiance differs from the first run's
/// (a determinism bug) is recorded as a warning.
fn repeat_timings(spec: &Spec, c: &Cell, input: &CellInput, result: &mut CellResult) {
    result.timings = vec![result.stats.seconds];
    let mut targets: Vec<Option<Real>> = vec![result.seconds_to_target];
    for _ in 1..spec.repeat {
        match cell::run_cell(c, input) {
            Ok(again) => {
                if again.surfaces != result.surfaces {
                    result
                        .warnings
                        .push("a repeated run gave other radiance than the first".into());
                }
                result.timings.push(again.stats.seconds);
                targets.push(again.seconds_to_target);
            }
            Err(e) => result.warnings.push(format!("a repeated run failed: {e}")),
        }
    }
    let phase = |f: fn(&Seconds) -> Real| median(result.timings.iter().map(f).collect());
    result.stats.seconds = Seconds {
        setup: phase(|s| s.setup),
        refine: phase(|s| s.refine),
        solve: phase(|s| s.solve),
        total: phase(|s| s.total),
    };
    if let Some(t) = targets.into_iter().collect::<Option<Vec<Real>>>() {
        result.seconds_to_target = Some(median(t.clone()));
        result.target_timings = t;
    }
}

/// The median of `v` (the mean of the middle two for an even count).
fn median(mut v: Vec<Real>) -> Real {
    v.sort_by(Real::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Runs `spec` into `opts.out`: the cells of the shard that have no result yet,
/// then the tables and charts of every cell of the shard that has one.
pub fn run(
    spec: &Spec,
    opts: &RunOptions,
    on_event: &mut dyn FnMut(Event),
) -> Result<Outcome, ExperimentError> {
    let out = &opts.out;
    let cells_dir = out.join("cells");
    if !opts.resume {
        let has_results = std::fs::read_dir(&cells_dir)
            .map(|mut d| d.next().is_some())
            .unwrap_or(false);
        if has_results {
            return Err(ExperimentError::Usage(format!(
                "{} already holds results; pass --resume to continue that run, or choose another --out",
                out.display()
            )));
        }
    }
    write_json(&out.join("spec.json"), spec)?;
    let cells: Vec<Cell> = spec
        .cells()
        .into_iter()
        .filter(|c| opts.shard.is_none_or(|s| s.owns(c.index)))
        .collect();

    // Results already on disk.
    let mut results: Vec<Option<CellResult>> = Vec::with_capacity(cells.len());
    for c in &cells {
        results.push(if opts.resume {
            read_cell(out, c)?
        } else {
            None
        });
    }
    let skipped = results.iter().filter(|r| r.is_some()).count();
    on_event(Event::Plan {
        cells: cells.len(),
        done: skipped,
    });

    let mut scenes: Vec<Option<(Scene, Vec<String>)>> = vec![None; spec.scenes.len()];
    let mut references: Vec<Option<Option<Reference>>> = vec![None; spec.scenes.len()];
    let mut images: Vec<Option<ReferenceImage>> = vec![None; spec.scenes.len()];
    let mut ran = 0;
    let mut outcome_warnings = Vec::new();
    for (c, slot) in cells.iter().zip(results.iter_mut()) {
        if slot.is_some() {
            continue;
        }
        if opts.max_cells.is_some_and(|m| ran >= m) {
            break;
        }
        let mut load_failure = None;
        if let Some(s) = c.scene {
            if scenes[s].is_none() {
                match cell::load_scene(&spec.scenes[s]) {
                    Ok(loaded) => {
                        outcome_warnings.extend(
                            loaded
                                .1
                                .iter()
                                .map(|w| format!("scene {}: {w}", spec.scenes[s].name)),
                        );
                        scenes[s] = Some(loaded);
                    }
                    Err(e) => load_failure = Some(e.to_string()),
                }
            }
            if let (Some((scene, _)), None) = (&scenes[s], &references[s]) {
                images[s] = reference_image(spec, s, scene)?;
                references[s] = Some(reference_for(
                    spec,
                    s,
                    scene,
                    images[s].as_ref(),
                    out,
                    on_event,
                )?);
            }
        }
        let label = table::cell_label(spec, &CellResult::empty(spec, c));
        on_event(Event::Start { cell: c, label });
        let input = CellInput {
            spec,
            scene: c.scene.and_then(|s| scenes[s].as_ref().map(|x| &x.0)),
            reference: c
                .scene
                .and_then(|s| references[s].as_ref().and_then(|r| r.as_ref())),
            image: c.scene.and_then(|s| images[s].as_ref()),
        };
        let result = match load_failure {
            Some(f) => Err(f),
            None => cell::run_cell(c, &input).map_err(|e| e.to_string()),
        };
        let mut result = result.unwrap_or_else(|f| CellResult {
            failure: Some(f),
            ..CellResult::empty(spec, c)
        });
        if spec.repeat > 1 && result.failure.is_none() {
            repeat_timings(spec, c, &input, &mut result);
        }
        if let Some(s) = c.scene {
            if let Some((_, w)) = &scenes[s] {
                result.warnings.splice(0..0, w.iter().cloned());
            }
        }
        let path = cell_path(out, &c.id);
        write_json(&path, &result)?;
        on_event(Event::Done { result: &result });
        // Tables are built from the files, never from memory: a float read back
        // from JSON may differ in its last bit, and resumed or merged runs read files.
        *slot = Some(read_cell(out, c)?.ok_or_else(|| ExperimentError::Corrupt {
            path,
            message: "vanished after writing".into(),
        })?);
        ran += 1;
    }

    on_event(Event::Tables);
    let missing: Vec<String> = cells
        .iter()
        .zip(&results)
        .filter(|(_, r)| r.is_none())
        .map(|(c, _)| c.id.clone())
        .collect();
    let done: Vec<CellResult> = results.into_iter().flatten().collect();
    let refs = read_references(spec, out)?;
    let plots = table::write_all(
        spec,
        &done,
        &refs,
        out,
        opts.shard.map(|s| s.to_string()),
        &missing,
    )?;
    Ok(Outcome {
        ran,
        skipped,
        failed: done.iter().filter(|r| r.failure.is_some()).count(),
        missing,
        plots,
        warnings: outcome_warnings,
    })
}

/// The reference of scene `s`: read from `out/references/` when it is there
/// and was made the same way, computed and written otherwise.
fn reference_for(
    spec: &Spec,
    s: usize,
    scene: &Scene,
    image: Option<&ReferenceImage>,
    out: &Path,
    on_event: &mut dyn FnMut(Event),
) -> Result<Option<Reference>, ExperimentError> {
    let entry = &spec.scenes[s];
    let path = reference_path(out, &entry.name);
    // A stored reference is read afresh each time: its files may have been remade.
    let stored = entry.stored.is_some();
    if let (Ok(r), false) = (read_json::<Reference>(&path), stored) {
        if r.spec == spec.reference && r.surfaces.len() == scene.surfaces.len() {
            return Ok(Some(r));
        }
    }
    on_event(Event::Reference { scene: &entry.name });
    let r = cell::compute_reference(spec, entry, scene, image)?;
    if let Some(r) = &r {
        write_json(&path, r)?;
    }
    Ok(r)
}

/// The stored reference image of scene `s`, with its emitter bins (`None`
/// when the scene's reference has no image).
fn reference_image(
    spec: &Spec,
    s: usize,
    scene: &Scene,
) -> Result<Option<ReferenceImage>, ExperimentError> {
    let entry = &spec.scenes[s];
    let Some(path) = entry.stored.as_ref().and_then(|st| st.image.as_ref()) else {
        return Ok(None);
    };
    ReferenceImage::load(scene, path)
        .map(Some)
        .map_err(|message| ExperimentError::Cell {
            label: format!("reference for {}", entry.name),
            message,
        })
}

fn read_references(spec: &Spec, dir: &Path) -> Result<Vec<Reference>, ExperimentError> {
    let mut refs = Vec::new();
    for entry in &spec.scenes {
        let path = reference_path(dir, &entry.name);
        if path.is_file() {
            refs.push(read_json(&path)?);
        }
    }
    Ok(refs)
}

/// Joins shard folders `dirs` (each written by [`run`] with the same spec) into
/// `out`: their cell results and references, then tables and charts in grid
/// order. Cells that no shard holds are listed in `Outcome::missing`.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Outcome, ExperimentError> {
    let first = dirs
        .first()
        .ok_or_else(|| ExperimentError::Usage("--merge needs at least one folder".into()))?;
    let spec: Spec = read_json(&first.join("spec.json"))?;
    for d in &dirs[1..] {
        let other: Spec = read_json(&d.join("spec.json"))?;
        if other != spec {
            return Err(ExperimentError::Usage(format!(
                "{} and {} were run from different specs (or one with --quick); merge only shards of one run",
                first.display(),
                d.display()
            )));
        }
    }
    let mut results = Vec::new();
    let mut missing = Vec::new();
    for c in spec.cells() {
        let mut found = None;
        for d in dirs {
            if let Some(r) = read_cell(d, &c)? {
                found = Some(r);
                break;
            }
        }
        match found {
            Some(r) => results.push(r),
            None => missing.push(c.id.clone()),
        }
    }
    write_json(&out.join("spec.json"), &spec)?;
    for r in &results {
        let p = cell_path(out, &r.id);
        if !p.is_file() {
            write_json(&p, r)?;
        }
    }
    let mut refs = Vec::new();
    for entry in &spec.scenes {
        for d in dirs {
            let p = reference_path(d, &entry.name);
            if p.is_file() {
                let r: Reference = read_json(&p)?;
                write_json(&reference_path(out, &entry.name), &r)?;
                refs.push(r);
                break;
            }
        }
    }
    let plots = table::write_all(&spec, &results, &refs, out, None, &missing)?;
    Ok(Outcome {
        ran: 0,
        skipped: results.len(),
        failed: results.iter().filter(|r| r.failure.is_some()).count(),
        missing,
        plots,
        warnings: Vec::new(),
    })
}
