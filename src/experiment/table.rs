//! What did the grid produce? The cells' results as tables: `runs.csv` (one row
//! per cell), `history.csv` (one row per iteration of every cell) and
//! `summary.json`, plus the charts the spec names, all rebuilt from the
//! per-cell results so that resumed, sharded and merged runs agree.
//!
//! Timing columns (every column whose name starts with `seconds`) differ from
//! run to run; all other columns are deterministic, and "the same table" means
//! equal non-timing columns ([`TIMING_PREFIX`]).

use super::ExperimentError;
use super::cell::{CellResult, Reference};
use super::plot::{self, Chart, Colour, Series};
use super::spec::{Guide, HISTORY_COLUMNS, MethodKind, MethodSpec, PlotSpec, PlotTable, Spec};
use crate::io::write_atomic;
use crate::math::Real;
use crate::solve::{IterationRecord, Seconds};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// Columns whose name starts with this hold wall-clock times.
pub const TIMING_PREFIX: &str = "seconds";

/// The parameter columns of the spec's methods: for each method in order, its
/// sweeps then its fixed parameters, each name once.
pub fn param_columns(methods: &[MethodSpec]) -> Vec<String> {
    let mut cols: Vec<String> = Vec::new();
    for m in methods {
        for name in m.sweep.iter().map(|s| &s.0).chain(m.fixed.keys()) {
            if !cols.contains(name) {
                cols.push(name.clone());
            }
        }
    }
    cols
}

fn num(v: Option<Real>) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:?}"),
        Some(x) => x.to_string(),
        None => String::new(),
    }
}

/// What a column of `runs.csv` holds, with the function that reads it from a
/// result.
#[derive(Clone, Copy)]
pub enum ColumnKind {
    /// A count, written as an integer (empty when `None`).
    Count(fn(&CellResult) -> Option<u64>),
    /// A real, written in shortest round-trip form (empty when `None`).
    Real(fn(&CellResult) -> Option<Real>),
    /// Text, written as is; charts cannot use it.
    Text(fn(&CellResult) -> String),
}

impl ColumnKind {
    /// Whether the column holds numbers (a chart may use it).
    pub const fn is_numeric(self) -> bool {
        !matches!(self, ColumnKind::Text(_))
    }
}

/// A column of `runs.csv`: its header and what it holds.
#[derive(Clone, Copy)]
pub struct RunColumn {
    /// The name in the header.
    pub name: &'static str,
    /// What it holds.
    pub kind: ColumnKind,
}

const fn count(name: &'static str, read: fn(&CellResult) -> Option<u64>) -> RunColumn {
    RunColumn {
        name,
        kind: ColumnKind::Count(read),
    }
}

const fn real(name: &'static str, read: fn(&CellResult) -> Option<Real>) -> RunColumn {
    RunColumn {
        name,
        kind: ColumnKind::Real(read),
    }
}

const fn text(name: &'static str, read: fn(&CellResult) -> String) -> RunColumn {
    RunColumn {
        name,
        kind: ColumnKind::Text(read),
    }
}

/// The columns of `runs.csv` before the parameter columns, in order.
pub const RUN_KEY_COLUMNS: &[RunColumn] = &[
    text("index", |r| r.index.to_string()),
    text("id", |r| r.id.clone()),
    text("scene", |r| r.scene.clone()),
    text("method", |r| r.method.clone()),
    text("kind", |r| r.kind.name().to_string()),
];

/// The columns of `runs.csv` after the parameter columns, in order: the one
/// list that the header, the rows, [`run_value`] and the chart columns
/// ([`RUN_COLUMNS`](super::spec::RUN_COLUMNS), its numeric ones) all read.
pub const RUN_RESULT_COLUMNS: &[RunColumn] = &[
    text("status", |r| match &r.failure {
        Some(f) => format!("failed: {f}"),
        None => "ok".to_string(),
    }),
    count("patches", |r| Some(r.stats.patches)),
    count("elements", |r| Some(r.stats.elements)),
    count("leaves", |r| Some(r.stats.leaves)),
    count("links", |r| Some(r.stats.links)),
    count("leaf_links", |r| Some(r.stats.leaf_links)),
    count("clusters", |r| Some(r.stats.clusters)),
    count("cluster_links", |r| Some(r.stats.cluster_links)),
    count("link_bytes", |r| Some(r.stats.link_bytes)),
    count("memory_bytes", |r| Some(r.memory_bytes)),
    count("form_factor_evals", |r| Some(r.stats.form_factor_evals)),
    count("rays", |r| Some(r.stats.rays)),
    count("iterations", |r| Some(r.stats.iterations)),
    text("converged", |r| r.converged.to_string()),
    real("final_residual", |r| r.final_residual),
    real("error", |r| r.error),
    real("max_relative_error", |r| r.max_relative_error),
    real("worst_surface_error", |r| r.worst_surface_error),
    text("worst_surface", |r| {
        r.worst_surface.clone().unwrap_or_default()
    }),
    real("big_surface_error", |r| r.big_surface_error),
    real("image_error", |r| r.image_error),
    count("iterations_to_target", |r| r.iterations_to_target),
    real("seconds_to_target", |r| r.seconds_to_target),
    real("seconds_setup", |r| Some(r.stats.seconds.setup)),
    real("seconds_refine", |r| Some(r.stats.seconds.refine)),
    real("seconds_solve", |r| Some(r.stats.seconds.solve)),
    real("seconds_total", |r| Some(r.stats.seconds.total)),
    real("seconds_total_min", |r| {
        Some(timing_range(r, "seconds_total").map_or(r.stats.seconds.total, |t| t.0))
    }),
    real("seconds_total_max", |r| {
        Some(timing_range(r, "seconds_total").map_or(r.stats.seconds.total, |t| t.1))
    }),
];

/// How many of [`RUN_RESULT_COLUMNS`] are numeric.
pub(super) const fn numeric_run_column_count() -> usize {
    let mut n = 0;
    let mut i = 0;
    while i < RUN_RESULT_COLUMNS.len() {
        if RUN_RESULT_COLUMNS[i].kind.is_numeric() {
            n += 1;
        }
        i += 1;
    }
    n
}

/// The names of the numeric columns of [`RUN_RESULT_COLUMNS`], in order (`N`:
/// [`numeric_run_column_count`]).
pub(super) const fn numeric_run_columns<const N: usize>() -> [&'static str; N] {
    let mut names = [""; N];
    let mut n = 0;
    let mut i = 0;
    while i < RUN_RESULT_COLUMNS.len() {
        if RUN_RESULT_COLUMNS[i].kind.is_numeric() {
            names[n] = RUN_RESULT_COLUMNS[i].name;
            n += 1;
        }
        i += 1;
    }
    assert!(n == N, "N must be numeric_run_column_count()");
    names
}

impl RunColumn {
    /// The column's value for `r` as `runs.csv` writes it.
    fn cell(&self, r: &CellResult) -> String {
        match self.kind {
            ColumnKind::Count(read) => read(r).map_or(String::new(), |n| n.to_string()),
            ColumnKind::Real(read) => num(read(r)),
            ColumnKind::Text(read) => read(r),
        }
    }
}

/// The value of a numeric column of `runs.csv` for `r` (parameters included).
pub fn run_value(r: &CellResult, column: &str) -> Option<Real> {
    match RUN_RESULT_COLUMNS.iter().find(|c| c.name == column) {
        Some(RunColumn {
            kind: ColumnKind::Count(read),
            ..
        }) => read(r).map(|n| n as Real),
        Some(RunColumn {
            kind: ColumnKind::Real(read),
            ..
        }) => read(r),
        _ => r.params.get(column).and_then(|v| v.as_real()),
    }
}

/// The (minimum, maximum) of a timing column over a repeated cell's runs
/// (`None` for other columns and cells run once).
pub fn timing_range(r: &CellResult, column: &str) -> Option<(Real, Real)> {
    let phase: fn(&Seconds) -> Real = match column {
        "seconds_setup" => |s| s.setup,
        "seconds_refine" => |s| s.refine,
        "seconds_solve" => |s| s.solve,
        "seconds_total" => |s| s.total,
        "seconds_to_target" if r.target_timings.len() > 1 => {
            return Some(span(r.target_timings.iter().copied()));
        }
        _ => return None,
    };
    (r.timings.len() > 1).then(|| span(r.timings.iter().map(phase)))
}

/// The (minimum, maximum) of `values` ((∞, −∞) when there are none).
fn span(values: impl Iterator<Item = Real>) -> (Real, Real) {
    values.fold((Real::INFINITY, Real::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

/// `runs.csv` as bytes: header, then one row per result in the given order.
pub fn runs_csv(spec: &Spec, results: &[CellResult]) -> Result<Vec<u8>, ExperimentError> {
    let params = param_columns(&spec.methods);
    let mut w = csv::Writer::from_writer(Vec::new());
    let header = RUN_KEY_COLUMNS
        .iter()
        .map(|c| c.name)
        .chain(params.iter().map(String::as_str))
        .chain(RUN_RESULT_COLUMNS.iter().map(|c| c.name));
    let csv_err = |e: csv::Error| ExperimentError::Usage(format!("writing runs.csv: {e}"));
    w.write_record(header).map_err(csv_err)?;
    for r in results {
        let row = RUN_KEY_COLUMNS
            .iter()
            .map(|c| c.cell(r))
            .chain(
                params
                    .iter()
                    .map(|p| r.params.get(p).map_or(String::new(), |v| v.canonical())),
            )
            .chain(RUN_RESULT_COLUMNS.iter().map(|c| c.cell(r)));
        w.write_record(row).map_err(csv_err)?;
    }
    w.into_inner()
        .map_err(|e| ExperimentError::Usage(format!("writing runs.csv: {e}")))
}

/// The work of `h` in sweep equivalents: its iteration, or for progressive
/// refinement its shots ÷ elements (n shots cost about one sweep of n rows).
pub fn sweeps(r: &CellResult, h: &IterationRecord) -> Real {
    if r.kind == MethodKind::Progressive && r.stats.elements > 0 {
        h.iteration as Real / r.stats.elements as Real
    } else {
        h.iteration as Real
    }
}

/// A column of `history.csv` for `h`, a record of `r`.
pub fn history_value(r: &CellResult, h: &IterationRecord, column: &str) -> Option<Real> {
    match column {
        "iteration" => Some(h.iteration as Real),
        "sweeps" => Some(sweeps(r, h)),
        "seconds" => Some(h.seconds),
        "residual" => Some(h.residual),
        "error" => h.error,
        "unshot" => h.unshot,
        _ => None,
    }
}

/// `history.csv` as bytes: every iteration of every result.
pub fn history_csv(results: &[CellResult]) -> Result<Vec<u8>, ExperimentError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let csv_err = |e: csv::Error| ExperimentError::Usage(format!("writing history.csv: {e}"));
    let header = ["index", "id", "scene", "method"]
        .iter()
        .chain(HISTORY_COLUMNS);
    w.write_record(header).map_err(csv_err)?;
    for r in results {
        for h in &r.history {
            w.write_record([
                r.index.to_string(),
                r.id.clone(),
                r.scene.clone(),
                r.method.clone(),
                h.iteration.to_string(),
                num(Some(sweeps(r, h))),
                num(Some(h.seconds)),
                num(Some(h.residual)),
                num(h.error),
                num(h.unshot),
            ])
            .map_err(csv_err)?;
        }
    }
    w.into_inner()
        .map_err(|e| ExperimentError::Usage(format!("writing history.csv: {e}")))
}

/// A short label of a result for legends: the method and its swept values.
pub fn cell_label(spec: &Spec, r: &CellResult) -> String {
    let mut label = r.method.clone();
    if spec.scenes.len() > 1 && r.kind.needs_scene() {
        label = format!("{} {label}", r.scene);
    }
    if let Some(m) = spec.methods.iter().find(|m| m.name == r.method) {
        for (name, _) in &m.sweep {
            if let Some(v) = r.params.get(name) {
                let short = match name.as_str() {
                    "omega" => "ω",
                    "eps" => "ε",
                    other => other,
                };
                label.push_str(&format!(" {short}={}", v.canonical()));
            }
        }
    }
    label
}

/// Whether `r` is among the cells `p` draws (its failure aside).
fn selected(p: &PlotSpec, r: &CellResult) -> bool {
    (p.methods.is_empty() || p.methods.contains(&r.method))
        && (p.scenes.is_empty() || p.scenes.contains(&r.scene))
        && p.filter.iter().all(|(k, values)| {
            r.params
                .get(k)
                .is_some_and(|v| values.iter().any(|w| v.same(w)))
        })
}

/// The value of a result's parameter as a legend, panel or series key.
fn param_key(r: &CellResult, param: &str) -> String {
    format!(
        "{param}={}",
        r.params
            .get(param)
            .map_or("-".to_string(), |v| v.canonical())
    )
}

/// Whether values call for a log axis: all positive, spanning 100× or more.
fn wide(values: &[Real]) -> bool {
    let (lo, hi) = span(values.iter().copied());
    !values.is_empty() && values.iter().all(|v| v.is_finite() && *v > 0.0) && hi >= 100.0 * lo
}

/// Most notes a chart lists under it; the rest are counted.
const MAX_NOTES: usize = 6;

/// Appends, per panel, one dashed series per guide through the panel's
/// lowest-x point (the lowest y among ties), at every x of the panel's data:
/// y = y₀·g(x)/g(x₀). Only positive points count; an n log n guide needs
/// x₀ > 1.
fn add_guides(chart: &mut Chart, guides: &[Guide], panels: usize) {
    for facet in 0..panels {
        let points: Vec<(Real, Real)> = chart
            .series
            .iter()
            .filter(|s| s.facet == facet && !s.dashed)
            .flat_map(|s| s.points.iter().copied())
            .filter(|&(x, y)| x > 0.0 && y > 0.0)
            .collect();
        let Some(&(x0, y0)) = points
            .iter()
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)))
        else {
            continue;
        };
        let mut xs: Vec<Real> = points.iter().map(|q| q.0).collect();
        xs.sort_by(Real::total_cmp);
        xs.dedup();
        for (k, &g) in guides.iter().enumerate() {
            let base = g.shape(x0);
            if !base.is_finite() || base <= 0.0 {
                continue;
            }
            chart.series.push(Series {
                label: format!("∝ {}", g.name()),
                points: xs.iter().map(|&x| (x, y0 * g.shape(x) / base)).collect(),
                facet,
                dashed: true,
                // The same colour in every panel, from the palette's far end
                // (methods take its first entries).
                colour: Colour::Palette(plot::PALETTE_LEN - 1 - k),
                ..Series::default()
            });
        }
    }
}

/// The chart `p` asks for, drawn from `results`.
pub fn chart_for(
    spec: &Spec,
    p: &PlotSpec,
    results: &[CellResult],
    references: &[Reference],
) -> Chart {
    let mut chart = Chart::new(
        &p.title,
        &p.x_label
            .clone()
            .unwrap_or_else(|| plot::column_label(&p.x)),
        &p.y_label
            .clone()
            .unwrap_or_else(|| plot::column_label(&p.y)),
        false,
        false,
    );
    chart.points_only = p.points;
    let drawn: Vec<&CellResult> = results
        .iter()
        .filter(|r| r.failure.is_none() && selected(p, r))
        .collect();
    // Panels: scenes in spec order, parameter values in grid order.
    let facet_key = |r: &CellResult| {
        p.facet.as_deref().map(|f| match f {
            "scene" => r.scene.clone(),
            param => param_key(r, param),
        })
    };
    let mut facets: Vec<String> = Vec::new();
    if p.facet.as_deref() == Some("scene") {
        facets = spec
            .scenes
            .iter()
            .filter(|s| drawn.iter().any(|r| r.scene == s.name))
            .map(|s| s.name.clone())
            .collect();
    } else {
        for key in drawn.iter().filter_map(|r| facet_key(r)) {
            if !facets.contains(&key) {
                facets.push(key);
            }
        }
    }
    let facet_of = |r: &CellResult| {
        facet_key(r)
            .and_then(|k| facets.iter().position(|f| *f == k))
            .unwrap_or(0)
    };
    match p.table {
        PlotTable::Runs => {
            // The swept value behind each series, when series are a parameter's values.
            let mut values: Vec<Option<Real>> = Vec::new();
            for r in &drawn {
                let key = match p.series.as_str() {
                    "method" => r.method.clone(),
                    "scene" => r.scene.clone(),
                    param => param_key(r, param),
                };
                let x = match p.x.as_str() {
                    "scene" => spec
                        .scenes
                        .iter()
                        .position(|s| s.name == r.scene)
                        .map(|i| i as Real),
                    column => run_value(r, column),
                };
                let (Some(x), Some(y)) = (x, run_value(r, &p.y)) else {
                    continue;
                };
                // Repeated runs: the range of a timing column.
                let bar = timing_range(r, &p.y).map(|(lo, hi)| (x, lo, y, hi));
                let facet = facet_of(r);
                let at = match chart
                    .series
                    .iter()
                    .position(|s| s.label == key && s.facet == facet)
                {
                    Some(i) => i,
                    None => {
                        // One method keeps its colour in every chart of the spec.
                        let colour = match spec.methods.iter().position(|m| m.name == r.method) {
                            Some(k) if p.series == "method" => Colour::Palette(k),
                            _ => Colour::Auto,
                        };
                        values.push(r.params.get(&p.series).and_then(|v| v.as_real()));
                        chart.series.push(Series {
                            label: key,
                            colour,
                            facet,
                            ..Series::default()
                        });
                        chart.series.len() - 1
                    }
                };
                chart.series[at].points.push((x, y));
                chart.series[at].bars.extend(bar);
            }
            for s in &mut chart.series {
                s.points.sort_by(|a, b| a.0.total_cmp(&b.0));
            }
            // Series that are the values of one numeric parameter: a sequential scale.
            if values.iter().all(Option::is_some) {
                let mut order: Vec<Real> = values.iter().flatten().copied().collect();
                order.sort_by(Real::total_cmp);
                order.dedup();
                for (s, v) in chart.series.iter_mut().zip(&values) {
                    let rank = order.iter().position(|o| Some(*o) == *v).unwrap_or(0);
                    s.colour = ramp(rank, order.len());
                }
            }
            if p.x == "scene" {
                chart.x_categories = spec.scenes.iter().map(|s| s.name.clone()).collect();
                spread_series(&mut chart.series);
            }
        }
        PlotTable::History => {
            let cells_of = |m: &str| drawn.iter().filter(|r| r.method == m).count();
            let one_method = drawn.iter().all(|r| r.method == drawn[0].method);
            for r in &drawn {
                let points: Vec<(f64, f64)> = r
                    .history
                    .iter()
                    .filter_map(|h| {
                        let x = history_value(r, h, &p.x)?;
                        let y = history_value(r, h, &p.y)?;
                        Some((x, y))
                    })
                    .collect();
                if points.is_empty() {
                    continue;
                }
                // A method with one cell keeps its spec colour; the cells of
                // one swept method get a sequential scale, in grid order.
                let n = cells_of(&r.method);
                let colour = if n == 1 {
                    spec.methods
                        .iter()
                        .position(|m| m.name == r.method)
                        .map_or(Colour::Auto, Colour::Palette)
                } else if one_method {
                    let rank = drawn.iter().take_while(|o| o.id != r.id).count();
                    ramp(rank, n)
                } else {
                    Colour::Auto
                };
                chart.series.push(Series {
                    label: cell_label(spec, r),
                    points,
                    colour,
                    facet: facet_of(r),
                    ..Series::default()
                });
            }
        }
    }
    if !facets.is_empty() {
        let cols = (facets.len() as f64).sqrt().ceil() as u32;
        let rows = (facets.len() as u32).div_ceil(cols);
        chart.size = (1500, 90 + 300 * rows);
    }
    chart.facets = facets;
    let xs: Vec<Real> = chart
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.0))
        .collect();
    let ys: Vec<Real> = chart
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.1))
        .collect();
    chart.log_x = p.x != "scene" && p.log_x.unwrap_or_else(|| wide(&xs));
    chart.log_y = p.log_y.unwrap_or_else(|| wide(&ys));
    // Guides after the axes are chosen: they follow the data, not lead it.
    let panels = chart.facets.len().max(1);
    add_guides(&mut chart, &p.guides, panels);
    // The cells that failed are said under the chart, not silently left out.
    let failed: Vec<&CellResult> = results
        .iter()
        .filter(|r| r.failure.is_some() && selected(p, r))
        .collect();
    for r in failed.iter().take(MAX_NOTES) {
        let why = r.failure.as_deref().unwrap_or_default();
        // "cell <id>: …": the id is in runs.csv; the label says which cell.
        let why = why.strip_prefix(&format!("cell {}: ", r.id)).unwrap_or(why);
        chart
            .notes
            .push(format!("not drawn, failed: {}: {why}", cell_label(spec, r)));
    }
    if failed.len() > MAX_NOTES {
        chart.notes.push(format!(
            "… and {} more failed cells (runs.csv)",
            failed.len() - MAX_NOTES
        ));
    }
    let references: Vec<Reference> = references
        .iter()
        .filter(|r| p.scenes.is_empty() || p.scenes.contains(&r.scene))
        .cloned()
        .collect();
    chart.level = noise_level(spec, p, &chart, &references);
    chart
}

/// A sequential colour for the `rank`-th of `n` values.
fn ramp(rank: usize, n: usize) -> Colour {
    Colour::Ramp(if n > 1 {
        rank as Real / (n - 1) as Real
    } else {
        0.0
    })
}

/// The reference's own noise under an error chart: errors below it are noise.
/// Per scene on a chart with one category per scene; otherwise the largest
/// over the spec's scenes, across the chart.
fn noise_level(
    spec: &Spec,
    p: &PlotSpec,
    chart: &Chart,
    references: &[Reference],
) -> Option<plot::Level> {
    let noise_of = |r: &Reference| match p.y.as_str() {
        "error" => r.noise,
        "image_error" => r.image_noise,
        _ => None,
    };
    let label = "reference noise".to_string();
    if p.x == "scene" && p.table == PlotTable::Runs {
        let segments: Vec<(f64, f64, f64)> = spec
            .scenes
            .iter()
            .enumerate()
            .filter_map(|(i, s)| {
                let n = references
                    .iter()
                    .find(|r| r.scene == s.name)
                    .and_then(noise_of)?;
                Some((i as Real - 0.4, i as Real + 0.4, n))
            })
            .collect();
        return (!segments.is_empty()).then_some(plot::Level {
            label,
            segments,
            segment_facets: Vec::new(),
        });
    }
    let x_span = |facet: Option<usize>| {
        span(
            chart
                .series
                .iter()
                .filter(|s| facet.is_none_or(|f| s.facet == f))
                .flat_map(|s| s.points.iter().map(|q| q.0))
                .filter(|x| x.is_finite() && (!chart.log_x || *x > 0.0)),
        )
    };
    if p.facet.as_deref() == Some("scene") {
        // One panel per scene: each its own reference's noise.
        let mut level = plot::Level {
            label,
            segments: Vec::new(),
            segment_facets: Vec::new(),
        };
        for (k, scene) in chart.facets.iter().enumerate() {
            let n = references
                .iter()
                .find(|r| r.scene == *scene)
                .and_then(noise_of);
            let (lo, hi) = x_span(Some(k));
            if let Some(n) = n.filter(|_| lo < hi) {
                level.segments.push((lo, hi, n));
                level.segment_facets.push(k);
            }
        }
        return (!level.segments.is_empty()).then_some(level);
    }
    let noises: Vec<Real> = references.iter().filter_map(noise_of).collect();
    let n = noises.iter().copied().reduce(Real::max)?;
    let (lo, hi) = x_span(None);
    (lo < hi).then(|| plot::Level {
        label: if noises.len() > 1 {
            format!("reference noise (largest of {} scenes)", noises.len())
        } else {
            label
        },
        segments: vec![(lo, hi, n)],
        segment_facets: Vec::new(),
    })
}

/// Shifts the series of a categorical chart apart within each category (by up
/// to ±0.3), so that methods at one scene sit side by side like bars.
fn spread_series(series: &mut [Series]) {
    let n = series.len() as Real;
    for (k, s) in series.iter_mut().enumerate() {
        let offset = if n > 1.0 {
            0.6 * (k as Real / (n - 1.0) - 0.5)
        } else {
            0.0
        };
        for p in &mut s.points {
            p.0 += offset;
        }
        for b in &mut s.bars {
            b.0 += offset;
        }
    }
}

/// Writes `runs.csv`, `history.csv`, `summary.json` and the charts under `dir`;
/// returns the chart files written. `grid` is the number of cells in the whole
/// grid, `missing` the ids of cells without a result.
pub fn write_all(
    spec: &Spec,
    results: &[CellResult],
    references: &[Reference],
    dir: &Path,
    shard: Option<String>,
    missing: &[String],
) -> Result<Vec<PathBuf>, ExperimentError> {
    let put = |name: &str, bytes: &[u8]| {
        let p = dir.join(name);
        write_atomic(&p, bytes).map_err(|e| ExperimentError::io(&p, e))
    };
    put("runs.csv", &runs_csv(spec, results)?)?;
    put("history.csv", &history_csv(results)?)?;
    let mut plots = Vec::new();
    for p in &spec.plots {
        let chart = chart_for(spec, p, results, references);
        let files = plot::write(&chart, &dir.join("plots").join(&p.name))?;
        plots.extend(files);
    }
    let summary = summary_json(spec, results, references, shard, missing, &plots, dir);
    let text = serde_json::to_string_pretty(&summary)
        .map_err(|e| ExperimentError::Usage(format!("summary.json: {e}")))?;
    put("summary.json", text.as_bytes())?;
    Ok(plots)
}

fn opt(v: Option<Real>) -> Value {
    match v {
        Some(x) if x.is_finite() => json!(x),
        _ => Value::Null,
    }
}

/// The run that reached the error target soonest (the first of equals).
fn fastest_to_target<'a>(runs: impl Iterator<Item = &'a CellResult>) -> Option<&'a CellResult> {
    runs.filter_map(|r| r.seconds_to_target.map(|t| (t, r)))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, r)| r)
}

fn run_brief(spec: &Spec, r: &CellResult) -> Value {
    json!({
        "index": r.index,
        "id": r.id,
        "label": cell_label(spec, r),
        "scene": r.scene,
        "method": r.method,
        "params": r.params,
        "converged": r.converged,
        "failure": r.failure,
        "iterations": r.stats.iterations,
        "leaves": r.stats.leaves,
        "links": r.stats.links,
        "leaf_links": r.stats.leaf_links,
        "memory_bytes": r.memory_bytes,
        "seconds_total": r.stats.seconds.total,
        "final_residual": opt(r.final_residual),
        "error": opt(r.error),
        "max_relative_error": opt(r.max_relative_error),
        "worst_surface_error": opt(r.worst_surface_error),
        "worst_surface": r.worst_surface,
        "big_surface_error": opt(r.big_surface_error),
        "image_error": opt(r.image_error),
        "seconds_to_target": opt(r.seconds_to_target),
    })
}

/// The `summary.json` object: the experiment, completeness, references, and per
/// method the fastest converged run, the best ω where ω was swept, and the
/// fastest run to the target error; then every run in brief.
pub fn summary_json(
    spec: &Spec,
    results: &[CellResult],
    references: &[Reference],
    shard: Option<String>,
    missing: &[String],
    plots: &[PathBuf],
    dir: &Path,
) -> Value {
    let ok = |r: &&CellResult| r.failure.is_none();
    let methods: Vec<Value> = spec
        .methods
        .iter()
        .map(|m| {
            let rs: Vec<&CellResult> = results.iter().filter(|r| r.method == m.name).collect();
            let converged: Vec<&CellResult> = rs
                .iter()
                .copied()
                .filter(ok)
                .filter(|r| r.converged)
                .collect();
            let fastest = converged
                .iter()
                .min_by(|a, b| a.stats.seconds.total.total_cmp(&b.stats.seconds.total))
                .map(|r| run_brief(spec, r));
            let best_omega = if m.sweep.iter().any(|s| s.0 == "omega") {
                converged
                    .iter()
                    .min_by_key(|r| r.stats.iterations)
                    .map(|r| {
                        json!({ "omega": r.params.get("omega"), "iterations": r.stats.iterations,
                                "seconds_total": r.stats.seconds.total })
                    })
            } else {
                None
            };
            let to_target = fastest_to_target(rs.iter().copied()).map(|r| run_brief(spec, r));
            json!({
                "name": m.name,
                "kind": m.kind.name(),
                "cells": rs.len(),
                "converged": converged.len(),
                "failed": rs.iter().filter(|r| r.failure.is_some()).count(),
                "fastest_converged": fastest,
                "best_omega": best_omega,
                "fastest_to_target": to_target,
                "smallest_error": rs.iter().copied().filter(ok).filter(|r| r.error.is_some())
                    .min_by(|a, b| a.error.unwrap().total_cmp(&b.error.unwrap()))
                    .map(|r| run_brief(spec, r)),
            })
        })
        .collect();
    let fastest_to_target = fastest_to_target(results.iter()).map(|r| run_brief(spec, r));
    let warnings: Vec<String> = results
        .iter()
        .flat_map(|r| r.warnings.iter().map(move |w| format!("{}: {w}", r.id)))
        .collect();
    json!({
        "name": spec.name,
        "description": spec.description,
        "source": spec.source,
        "quick": spec.quick,
        "shard": shard,
        "error_target": spec.error_target,
        "timing_columns": "every column whose name starts with `seconds` is wall-clock time; all others are deterministic",
        "cells": { "grid": spec.cells().len(), "done": results.len(), "missing": missing },
        "references": references.iter().map(|r| json!({
            "scene": r.scene, "spec": r.spec, "seconds": r.seconds, "noise": opt(r.noise),
            "image": r.image, "image_noise": opt(r.image_noise),
            "surfaces": r.surfaces,
        })).collect::<Vec<_>>(),
        "methods": methods,
        "fastest_to_target": fastest_to_target,
        "plots": plots.iter().map(|p| p.strip_prefix(dir).unwrap_or(p).to_string_lossy().into_owned()).collect::<Vec<_>>(),
        "warnings": warnings,
        "runs": results.iter().map(|r| run_brief(spec, r)).collect::<Vec<_>>(),
    })
}
