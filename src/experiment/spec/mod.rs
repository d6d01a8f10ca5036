//! What does an experiment ask for? The TOML spec: scenes, a reference, methods
//! with fixed and swept parameters, and plots, read from `toml`'s spanned
//! document tree so that every error names the file, the line and the key; and
//! the grid those sweeps span, one [`Cell`] per point with a stable id.
//!
//! ```toml
//! name = "solvers"
//! error_target = 0.01                     # "seconds to 1% error" columns
//! [defaults]                              # applied to every method that takes the key
//! tolerance = 1e-4
//! [[scene]]
//! name = "cornell"
//! preset = "cornell"                      # or obj = "room.obj"; params = { ... }
//! [reference]
//! kind = "direct"                         # direct | classic | path_tracer | closed_form | none
//! [[method]]
//! name = "sor"
//! kind = "sor"
//! sweep.omega = { from = 1.1, to = 1.9, steps = 9 }   # or a list [1.2, 1.5]
//! [[plot]]
//! name = "iterations_vs_omega"
//! table = "runs"                          # runs | history
//! x = "omega"
//! y = "iterations"
//! [quick]                                 # merged over the file by --quick
//! method.sor.sweep.omega = [1.5]
//! ```
//!
//! Tables in `[quick]` merge key by key (tables recursively, other values
//! replace); `quick.method.NAME` and `quick.scene.NAME` merge into the
//! `[[method]]` / `[[scene]]` entry of that name.

use super::ExperimentError;
use crate::math::Real;
pub use crate::params::MethodKind;
use crate::scene::SceneSpec;
use document::{Src, key_at};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::de::DeTable;

// ---------------------------------------------------------------------------
// The resolved spec.

/// A validated experiment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spec {
    /// The experiment's name (default: the file's stem).
    pub name: String,
    /// A sentence saying what it measures (default: empty).
    pub description: String,
    /// The spec file it was read from.
    pub source: PathBuf,
    /// Whether the `[quick]` overrides were applied.
    pub quick: bool,
    /// The error against the reference that the `*_to_target` columns time (default: 0.01).
    pub error_target: Real,
    /// Runs of each cell (default: 1): the timing columns report the median,
    /// with the minimum and maximum beside them and as error bars in charts;
    /// every other column is the same in every run.
    #[serde(default = "one")]
    pub repeat: u32,
    /// The scenes, in file order.
    pub scenes: Vec<SceneEntry>,
    /// What errors are measured against (default: none).
    pub reference: ReferenceSpec,
    /// The methods, in file order.
    pub methods: Vec<MethodSpec>,
    /// The charts to draw.
    pub plots: Vec<PlotSpec>,
}

fn one() -> u32 {
    1
}

/// A named scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneEntry {
    /// The name the tables use.
    pub name: String,
    /// The preset with its parameters, or the OBJ file (resolved against the
    /// spec file's folder).
    pub spec: SceneSpec,
    /// The scene's stored reference files, with `reference.kind = "stored"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stored: Option<StoredReference>,
}

/// A scene's reference computed elsewhere (Mitsuba 3): files beside the scene,
/// resolved against the spec's folder and checked when the spec is read.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StoredReference {
    /// The run record (`RunRecord` schema) whose `surfaces[]` give each
    /// surface's mean radiance and, optionally, its standard error.
    pub record: PathBuf,
    /// The image of the scene's camera, linear radiance (`None`: no image error).
    pub image: Option<PathBuf>,
    /// Its per-pixel standard error, when that file exists (the image's noise).
    pub image_stderr: Option<PathBuf>,
}

/// What errors are measured against, computed once per scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum ReferenceSpec {
    /// No reference: the error columns stay empty.
    None,
    /// A direct (LU) solve of the dense system with elements no longer than `max_edge`.
    Direct {
        /// Longest element edge in scene units (default: the classical default,
        /// the scene's diagonal / 16).
        max_edge: Option<Real>,
        /// k × k visibility segments per element pair (default: 1).
        visibility_samples: u64,
    },
    /// A fine classical Gauss-Seidel solve, for meshes too fine to factor.
    Classic {
        /// Longest element edge in scene units (default: the classical default).
        max_edge: Option<Real>,
        /// Relative residual to stop at (default: 1e-9).
        tolerance: Real,
        /// k × k visibility segments per element pair (default: 1).
        visibility_samples: u64,
    },
    /// The Monte Carlo path tracer (`render::path_tracer`): each surface's mean
    /// radiance from `spp` paths started at points uniform over the surface.
    PathTracer {
        /// Paths per surface (default: 65536).
        spp: u64,
        /// The seed (default: 0).
        seed: u64,
    },
    /// The scene's closed form (the furnace: L = Le / (1 − ρ) everywhere).
    ClosedForm,
    /// Files computed elsewhere (Mitsuba 3), one set per scene: see
    /// [`SceneEntry::stored`]. Errors against it leave out the emitters.
    Stored {
        /// The run record's path, `{scene}` standing for the scene's name
        /// (`None`: every scene names its own with `reference = "…"`).
        path: Option<String>,
        /// The image's path pattern (default: the record's path with `.exr`).
        image: Option<String>,
    },
}

/// One value of a parameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ParamValue {
    /// A boolean.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A real number.
    Real(Real),
    /// A choice among names.
    Text(String),
}

impl ParamValue {
    /// The value as a number (integers widen; text and booleans are `None`).
    pub fn as_real(&self) -> Option<Real> {
        match self {
            ParamValue::Int(i) => Some(*i as Real),
            ParamValue::Real(r) => Some(*r),
            _ => None,
        }
    }

    /// Whether two values are equal, numbers by value (so that a plot
    /// filter's `1` matches a swept `1.0`).
    pub fn same(&self, other: &ParamValue) -> bool {
        match (self.as_real(), other.as_real()) {
            (Some(x), Some(y)) => x == y,
            _ => self == other,
        }
    }

    /// The value as text.
    pub fn as_text(&self) -> Option<&str> {
        match self {
            ParamValue::Text(s) => Some(s),
            _ => None,
        }
    }

    /// The value as TOML.
    pub fn to_toml(&self) -> toml::Value {
        match self {
            ParamValue::Bool(b) => toml::Value::Boolean(*b),
            ParamValue::Int(i) => toml::Value::Integer(*i),
            ParamValue::Real(r) => toml::Value::Float(*r),
            ParamValue::Text(s) => toml::Value::String(s.clone()),
        }
    }

    /// The canonical text of the value, as tables and cell ids write it
    /// (reals in shortest round-trip form).
    pub fn canonical(&self) -> String {
        match self {
            ParamValue::Bool(b) => b.to_string(),
            ParamValue::Int(i) => i.to_string(),
            ParamValue::Real(r) => format!("{r:?}"),
            ParamValue::Text(s) => s.clone(),
        }
    }
}

/// A method with its fixed parameters and sweeps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MethodSpec {
    /// The label the tables and legends use (unique in the spec).
    pub name: String,
    /// What runs.
    pub kind: MethodKind,
    /// Parameters with one value (defaults included).
    pub fixed: BTreeMap<String, ParamValue>,
    /// Swept parameters, outermost first, each with its values in order.
    pub sweep: Vec<(String, Vec<ParamValue>)>,
}

/// Which table a chart reads.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlotTable {
    /// One point per cell, one series per value of `series`.
    #[default]
    Runs,
    /// One point per iteration, one series per cell.
    History,
}

/// A reference line a runs chart draws through its data's lowest-x point, to
/// read growth rates off it (log-log axes make both straight).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Guide {
    /// y ∝ x, written `"n"`.
    #[serde(rename = "n")]
    Linear,
    /// y ∝ x·ln x, written `"n log n"`.
    #[serde(rename = "n log n")]
    NLogN,
}

impl Guide {
    /// The spelling in specs.
    pub fn name(self) -> &'static str {
        match self {
            Guide::Linear => "n",
            Guide::NLogN => "n log n",
        }
    }

    /// The growth the line follows, at x (up to a constant).
    pub fn shape(self, x: Real) -> Real {
        match self {
            Guide::Linear => x,
            Guide::NLogN => x * x.ln(),
        }
    }

    /// The guide named `name`, if any.
    pub fn from_name(name: &str) -> Option<Guide> {
        [Guide::Linear, Guide::NLogN]
            .into_iter()
            .find(|g| g.name() == name)
    }
}

/// A chart.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlotSpec {
    /// File stem under `plots/` (unique in the spec).
    pub name: String,
    /// The chart's title (default: the name).
    pub title: String,
    /// Which table (default: runs).
    pub table: PlotTable,
    /// The x column.
    pub x: String,
    /// The y column.
    pub y: String,
    /// The column that splits points into series (runs only; default: `method`).
    pub series: String,
    /// Only these methods (default: all).
    pub methods: Vec<String>,
    /// Only these scenes (default: all).
    #[serde(default)]
    pub scenes: Vec<String>,
    /// Only the cells whose parameter takes one of these values, per
    /// parameter (default: no filter).
    #[serde(default)]
    pub filter: BTreeMap<String, Vec<ParamValue>>,
    /// One small panel per value of this column (`scene` or a parameter),
    /// with shared axes (default: one panel).
    #[serde(default)]
    pub facet: Option<String>,
    /// Logarithmic x axis (`None`: logarithmic when every x is positive and
    /// the largest is at least 100 × the smallest).
    pub log_x: Option<bool>,
    /// Logarithmic y axis (`None`: as for x).
    pub log_y: Option<bool>,
    /// Points only, no lines joining them (default: true when `x = "scene"`,
    /// which puts one category per scene on the x axis, and for a runs chart
    /// whose x is a timing column, whose order jumps around the sweep; false
    /// otherwise).
    #[serde(default)]
    pub points: bool,
    /// x axis label (default: the column's name with its unit).
    pub x_label: Option<String>,
    /// y axis label (default: the column's name with its unit).
    pub y_label: Option<String>,
    /// Reference lines through each panel's lowest-x point (runs charts with
    /// a numeric x; default: none).
    #[serde(default)]
    pub guides: Vec<Guide>,
}

/// The numeric columns of `runs.csv` a chart may use besides the parameters:
/// those of [`RUN_RESULT_COLUMNS`](super::table::RUN_RESULT_COLUMNS), in order.
pub const RUN_COLUMNS: &[&str] = &NUMERIC_RUN_COLUMNS;

const NUMERIC_RUN_COLUMNS: [&str; super::table::numeric_run_column_count()] =
    super::table::numeric_run_columns();

/// The numeric columns of `history.csv` a chart may use.
pub const HISTORY_COLUMNS: &[&str] = &[
    "iteration",
    "sweeps",
    "seconds",
    "residual",
    "error",
    "unshot",
];

/// A point of the grid: one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Position in grid order (scene, then method, then sweeps, outermost first).
    pub index: usize,
    /// Stable id: a 64-bit FNV-1a hash of scene, method, kind, parameters and
    /// reference, in hex; unchanged when unrelated cells are added.
    pub id: String,
    /// Index into [`Spec::scenes`] (`None` for kinds that run on closed forms).
    pub scene: Option<usize>,
    /// Index into [`Spec::methods`].
    pub method: usize,
    /// Every parameter of the run, fixed and swept.
    pub params: BTreeMap<String, ParamValue>,
}

impl Spec {
    /// Reads and validates `path`, applying the `[quick]` overrides when `quick`.
    pub fn load(path: &Path, quick: bool) -> Result<Spec, ExperimentError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ExperimentError::io(path.to_path_buf(), e))?;
        Spec::parse(&text, path, quick)
    }

    /// Validates the spec text `text`, read from `path` (used for messages and to
    /// resolve OBJ paths).
    pub fn parse(text: &str, path: &Path, quick: bool) -> Result<Spec, ExperimentError> {
        let src = Src { path, text };
        let mut root = DeTable::parse(text).map_err(|e| {
            let span = e.span().unwrap_or(0..0);
            src.err(&span, &key_at(text, span.start), e.message().trim())
        })?;
        let quick_node = root.get_mut().remove("quick");
        match quick_node {
            Some(q) if quick => apply_quick(&src, root.get_mut(), q)?,
            Some(q) => {
                // Validate the quick variant too, so a full run reports a broken [quick].
                let mut variant = root.clone();
                apply_quick(&src, variant.get_mut(), q)?;
                read_spec(&src, variant, true)?;
            }
            None => {}
        }
        read_spec(&src, root, quick)
    }

    /// The grid, in order: for each scene, each method, each combination of
    /// swept values (the first sweep outermost). Kinds that need no scene appear
    /// once, under the first scene's turn.
    pub fn cells(&self) -> Vec<Cell> {
        let mut cells = Vec::new();
        let scene_slots: Vec<Option<usize>> = if self.scenes.is_empty() {
            vec![None]
        } else {
            (0..self.scenes.len()).map(Some).collect()
        };
        for (slot, scene) in scene_slots.iter().enumerate() {
            for (m, method) in self.methods.iter().enumerate() {
                let scene = if method.kind.needs_scene() {
                    *scene
                } else if slot == 0 {
                    None
                } else {
                    continue;
                };
                let mut counters = vec![0usize; method.sweep.len()];
                loop {
                    let mut params = method.fixed.clone();
                    for (k, (name, values)) in method.sweep.iter().enumerate() {
                        params.insert(name.clone(), values[counters[k]].clone());
                    }
                    let id = self.cell_id(scene, m, &params);
                    cells.push(Cell {
                        index: cells.len(),
                        id,
                        scene,
                        method: m,
                        params,
                    });
                    // Advance the odometer, innermost (last) sweep fastest.
                    let mut k = method.sweep.len();
                    loop {
                        if k == 0 {
                            break;
                        }
                        k -= 1;
                        counters[k] += 1;
                        if counters[k] < method.sweep[k].1.len() {
                            break;
                        }
                        counters[k] = 0;
                        if k == 0 {
                            k = usize::MAX;
                            break;
                        }
                    }
                    if method.sweep.is_empty() || k == usize::MAX {
                        break;
                    }
                }
            }
        }
        cells
    }

    /// The scene's name of `cell`, or `closed_forms` for kinds that need none.
    pub fn scene_name(&self, cell: &Cell) -> &str {
        cell.scene
            .map_or("closed_forms", |s| self.scenes[s].name.as_str())
    }

    fn cell_id(
        &self,
        scene: Option<usize>,
        method: usize,
        params: &BTreeMap<String, ParamValue>,
    ) -> String {
        let m = &self.methods[method];
        let mut key = String::new();
        match scene {
            Some(s) => {
                key.push_str(&format!("scene={};", scene_key(&self.scenes[s])));
                key.push_str(&format!("reference={:?};", self.reference));
            }
            None => key.push_str("scene=closed_forms;"),
        }
        key.push_str(&format!("method={};kind={};", m.name, m.kind.name()));
        for (k, v) in params {
            key.push_str(&format!("{k}={};", v.canonical()));
        }
        format!("{:016x}", fnv1a(key.as_bytes()))
    }
}

/// The scene's part of a cell id: the `Debug` form `SceneEntry` had before it
/// held stored references (so ids of older specs are unchanged), then the
/// stored reference's files, if any.
fn scene_key(entry: &SceneEntry) -> String {
    let mut key = format!(
        "SceneEntry {{ name: {:?}, spec: {:?} }}",
        entry.name, entry.spec
    );
    if let Some(stored) = &entry.stored {
        key.push_str(&format!(" stored={stored:?}"));
    }
    key
}

/// 64-bit FNV-1a: a stable hash (unlike `std`'s, fixed across releases).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

mod document;
mod method;
mod schema;

use document::apply_quick;
use schema::read_spec;

#[cfg(test)]
mod tests {
    use super::document::line_of;
    use super::*;

    #[test]
    fn lines_are_one_based() {
        assert_eq!(line_of("a\nb\nc", 0), 1);
        assert_eq!(line_of("a\nb\nc", 2), 2);
        assert_eq!(line_of("a\nb\nc", 4), 3);
    }

    #[test]
    fn fnv_is_the_published_function() {
        // FNV-1a 64 test vectors (Fowler, Noll & Vo): "" and "a".
        assert_eq!(fnv1a(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a(b"a"), 0xaf63dc4c8601ec8c);
    }

    #[test]
    fn log_range_hits_powers_of_two() {
        let text = "[[method]]\nname = \"ff\"\nkind = \"form-factor\"\nsweep.resolution = { from = 16, to = 1024, steps = 7, scale = \"log\" }\n";
        let spec = Spec::parse(text, Path::new("t.toml"), false).unwrap();
        let cells = spec.cells();
        let res: Vec<i64> = cells
            .iter()
            .map(|c| match c.params["resolution"] {
                ParamValue::Int(i) => i,
                _ => -1,
            })
            .collect();
        assert_eq!(res, vec![16, 32, 64, 128, 256, 512, 1024]);
    }
}
