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
use crate::scene::SceneSpec;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::de::{DeTable, DeValue};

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
    /// The scenes, in file order.
    pub scenes: Vec<SceneEntry>,
    /// What errors are measured against (default: none).
    pub reference: ReferenceSpec,
    /// The methods, in file order.
    pub methods: Vec<MethodSpec>,
    /// The charts to draw.
    pub plots: Vec<PlotSpec>,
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
#[serde(rename_all = "snake_case", tag = "kind")]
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

/// The method kinds a spec may name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MethodKind {
    /// Classical: Jacobi sweeps over the dense matrix.
    Jacobi,
    /// Classical: Gauss-Seidel sweeps over the dense matrix.
    GaussSeidel,
    /// Classical: successive over-relaxation with factor `omega`.
    Sor,
    /// Classical: LU factorisation of the dense matrix.
    Direct,
    /// Classical: progressive refinement (shooting), no matrix stored.
    Progressive,
    /// Hierarchical radiosity (Hanrahan, Salzman & Aupperle 1991).
    Hierarchical,
    /// Form-factor kernels against the closed forms of `view_factors.json`.
    FormFactor,
}

impl MethodKind {
    /// Every kind, for error messages and parsing.
    pub const ALL: &'static [MethodKind] = &[
        MethodKind::Jacobi,
        MethodKind::GaussSeidel,
        MethodKind::Sor,
        MethodKind::Direct,
        MethodKind::Progressive,
        MethodKind::Hierarchical,
        MethodKind::FormFactor,
    ];

    /// The name in spec files and tables.
    pub fn name(self) -> &'static str {
        match self {
            MethodKind::Jacobi => "jacobi",
            MethodKind::GaussSeidel => "gauss_seidel",
            MethodKind::Sor => "sor",
            MethodKind::Direct => "direct",
            MethodKind::Progressive => "progressive",
            MethodKind::Hierarchical => "hierarchical",
            MethodKind::FormFactor => "form_factor",
        }
    }

    /// Whether cells of this kind run on the spec's scenes (false: on the
    /// closed-form catalogue).
    pub fn needs_scene(self) -> bool {
        !matches!(self, MethodKind::FormFactor)
    }

    fn parse(s: &str) -> Option<MethodKind> {
        Self::ALL.iter().copied().find(|k| k.name() == s)
    }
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

    /// The value as text.
    pub fn as_text(&self) -> Option<&str> {
        match self {
            ParamValue::Text(s) => Some(s),
            _ => None,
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

/// The type and admissible range of a parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamType {
    /// A real number in an interval; `open` excludes the ends.
    Real {
        /// Lower end.
        min: Real,
        /// Upper end.
        max: Real,
        /// Whether the ends are excluded.
        open: bool,
    },
    /// An integer in `[min, max]`.
    Int {
        /// Smallest value.
        min: i64,
        /// Largest value.
        max: i64,
    },
    /// One of these names.
    Choice(&'static [&'static str]),
}

/// A parameter a method kind accepts.
#[derive(Clone, Copy, Debug)]
pub struct ParamDef {
    /// The key in spec files and the column in `runs.csv`.
    pub name: &'static str,
    /// Its type and range.
    pub ty: ParamType,
    /// The kinds that accept it.
    pub kinds: &'static [MethodKind],
    /// What it means, with units.
    pub doc: &'static str,
}

const FF: &[MethodKind] = &[MethodKind::FormFactor];
const CLASSIC: &[MethodKind] = &[
    MethodKind::Jacobi,
    MethodKind::GaussSeidel,
    MethodKind::Sor,
    MethodKind::Direct,
    MethodKind::Progressive,
];
const ITERATIVE: &[MethodKind] = &[
    MethodKind::Jacobi,
    MethodKind::GaussSeidel,
    MethodKind::Sor,
    MethodKind::Progressive,
    MethodKind::Hierarchical,
];
const SCENE_KINDS: &[MethodKind] = &[
    MethodKind::Jacobi,
    MethodKind::GaussSeidel,
    MethodKind::Sor,
    MethodKind::Direct,
    MethodKind::Progressive,
    MethodKind::Hierarchical,
];
const RELAXED: &[MethodKind] = &[MethodKind::Sor, MethodKind::Hierarchical];
const HIER: &[MethodKind] = &[MethodKind::Hierarchical];
const MATRIX: &[MethodKind] = &[
    MethodKind::Jacobi,
    MethodKind::GaussSeidel,
    MethodKind::Sor,
    MethodKind::Direct,
];

/// Every parameter any method kind accepts.
pub const PARAMS: &[ParamDef] = &[
    ParamDef {
        name: "max_edge",
        ty: ParamType::Real {
            min: 0.0,
            max: Real::INFINITY,
            open: true,
        },
        kinds: CLASSIC,
        doc: "longest element edge, scene units (default: the scene's diagonal / 16)",
    },
    ParamDef {
        name: "omega",
        ty: ParamType::Real {
            min: 0.0,
            max: 2.0,
            open: true,
        },
        kinds: RELAXED,
        doc: "over-relaxation factor ω ∈ (0, 2) (default: 1.15)",
    },
    ParamDef {
        name: "tolerance",
        ty: ParamType::Real {
            min: 0.0,
            max: 1.0,
            open: true,
        },
        kinds: ITERATIVE,
        doc: "relative residual to stop at; unshot power fraction for progressive (default: 1e-6)",
    },
    ParamDef {
        name: "max_iterations",
        ty: ParamType::Int {
            min: 1,
            max: 100_000_000,
        },
        kinds: ITERATIVE,
        doc: "iteration (or shot) cap (default: 1000)",
    },
    ParamDef {
        name: "time_budget",
        ty: ParamType::Real {
            min: 0.0,
            max: Real::INFINITY,
            open: true,
        },
        kinds: ITERATIVE,
        doc: "seconds of solving before stopping (default: none)",
    },
    ParamDef {
        name: "visibility_samples",
        ty: ParamType::Int { min: 0, max: 64 },
        kinds: CLASSIC,
        doc: "k for k × k visibility segments per element pair (default: 1; 0 = no occlusion test)",
    },
    ParamDef {
        name: "visibility_samples",
        ty: ParamType::Int { min: 1, max: 16 },
        kinds: HIER,
        doc: "k for the k × k jittered visibility rays of each link (default: 2)",
    },
    ParamDef {
        name: "oracle",
        ty: ParamType::Choice(&["ff", "bf", "bf-vis", "bf-delta"]),
        kinds: HIER,
        doc: "refinement oracle (default: bf-delta)",
    },
    ParamDef {
        name: "eps",
        ty: ParamType::Real {
            min: 0.0,
            max: Real::INFINITY,
            open: true,
        },
        kinds: HIER,
        doc: "the oracle's threshold ε (default: 2e-2 for ff, 3e-5 of the emitted power for bf and bf-vis, 8e-5 for bf-delta)",
    },
    ParamDef {
        name: "min_area",
        ty: ParamType::Real {
            min: 0.0,
            max: Real::INFINITY,
            open: false,
        },
        kinds: HIER,
        doc: "smallest element area, scene units² (default: 3e-5 of the scene's area)",
    },
    ParamDef {
        name: "min_area_fraction",
        ty: ParamType::Real {
            min: 0.0,
            max: 1.0,
            open: false,
        },
        kinds: HIER,
        doc: "smallest element area as a fraction of the scene's area (default: 3e-5)",
    },
    ParamDef {
        name: "iteration",
        ty: ParamType::Choice(&["jacobi", "gauss_seidel", "sor"]),
        kinds: HIER,
        doc: "iteration over the links (default: gauss_seidel; sor when omega is given)",
    },
    ParamDef {
        name: "max_links",
        ty: ParamType::Int {
            min: 1,
            max: i64::MAX,
        },
        kinds: HIER,
        doc: "most links refinement may create (default: 5e7)",
    },
    ParamDef {
        name: "uniform_level",
        ty: ParamType::Int { min: 0, max: 24 },
        kinds: HIER,
        doc: "refine every link to this quadtree level instead of asking the oracle (default: none)",
    },
    ParamDef {
        name: "uniform_max_edge",
        ty: ParamType::Real {
            min: 0.0,
            max: Real::INFINITY,
            open: true,
        },
        kinds: HIER,
        doc: "refine every element to this longest edge, scene units, leaf-to-leaf links (default: none)",
    },
    ParamDef {
        name: "seed",
        ty: ParamType::Int {
            min: 0,
            max: i64::MAX,
        },
        kinds: SCENE_KINDS,
        doc: "seed of every random choice (default: 0)",
    },
    ParamDef {
        name: "max_matrix_mb",
        ty: ParamType::Real {
            min: 0.0,
            max: Real::INFINITY,
            open: true,
        },
        kinds: MATRIX,
        doc: "largest dense matrix to allocate, MB (default: 4096)",
    },
    ParamDef {
        name: "kernel",
        ty: ParamType::Choice(&["exact", "quadrature", "disk", "hemicube"]),
        kinds: FF,
        doc: "form-factor kernel (form_factor default: exact)",
    },
    ParamDef {
        name: "order",
        ty: ParamType::Int { min: 1, max: 64 },
        kinds: FF,
        doc: "Gauss-Legendre points per direction of the quadrature kernel (default: 4)",
    },
    ParamDef {
        name: "resolution",
        ty: ParamType::Int { min: 2, max: 8192 },
        kinds: FF,
        doc: "hemicube resolution, pixels along the top face's side (default: 256)",
    },
    ParamDef {
        name: "samples",
        ty: ParamType::Int { min: 1, max: 1024 },
        kinds: FF,
        doc: "receiver points per side for the point kernels on area-to-area cases (default: 1, the centre)",
    },
    ParamDef {
        name: "cases",
        ty: ParamType::Choice(&["all", "point", "polygon"]),
        kinds: FF,
        doc: "which closed forms: point-to-polygon, polygon-to-polygon or all (default: all)",
    },
];

/// The definition of parameter `name` (its first, when kinds differ in range).
pub fn param_def(name: &str) -> Option<&'static ParamDef> {
    PARAMS.iter().find(|p| p.name == name)
}

/// The definition of parameter `name` for method kind `kind`.
pub fn param_def_for(name: &str, kind: MethodKind) -> Option<&'static ParamDef> {
    PARAMS
        .iter()
        .find(|p| p.name == name && p.kinds.contains(&kind))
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlotTable {
    /// One point per cell, one series per value of `series`.
    Runs,
    /// One point per iteration, one series per cell.
    History,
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
    /// Logarithmic x axis (default: false).
    pub log_x: bool,
    /// Logarithmic y axis (default: false).
    pub log_y: bool,
    /// Points only, no lines joining them (default: true when `x = "scene"`,
    /// which puts one category per scene on the x axis; false otherwise).
    #[serde(default)]
    pub points: bool,
    /// x axis label (default: the column's name with its unit).
    pub x_label: Option<String>,
    /// y axis label (default: the column's name with its unit).
    pub y_label: Option<String>,
}

/// The numeric columns of `runs.csv` a chart may use besides the parameters.
pub const RUN_COLUMNS: &[&str] = &[
    "elements",
    "leaves",
    "links",
    "leaf_links",
    "link_bytes",
    "memory_bytes",
    "form_factor_evals",
    "rays",
    "iterations",
    "final_residual",
    "error",
    "max_relative_error",
    "worst_surface_error",
    "big_surface_error",
    "image_error",
    "iterations_to_target",
    "seconds_to_target",
    "seconds_setup",
    "seconds_refine",
    "seconds_solve",
    "seconds_total",
];

/// The numeric columns of `history.csv` a chart may use.
pub const HISTORY_COLUMNS: &[&str] = &["iteration", "seconds", "residual", "error", "unshot"];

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
        let root = DeTable::parse(text).map_err(|e| {
            let span = e.span().unwrap_or(0..0);
            let key = key_at(text, span.start);
            ExperimentError::Spec {
                path: path.to_path_buf(),
                line: line_of(text, span.start),
                key,
                message: e.message().trim().to_string(),
            }
        })?;
        let mut root = Node::from_table(root.span(), root.get_ref());
        let quick_node = root.remove("quick");
        match quick_node {
            Some(q) if quick => apply_quick(&src, &mut root, q)?,
            Some(q) => {
                // Validate the quick variant too, so a full run reports a broken [quick].
                let mut variant = root.clone();
                apply_quick(&src, &mut variant, q)?;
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

// ---------------------------------------------------------------------------
// A spanned, owned document tree, tables in source order.

#[derive(Clone, Debug)]
enum Value {
    Str(String),
    Int(i64),
    Float(Real),
    Bool(bool),
    Array(Vec<Node>),
    /// Entries in source order: key, the key's span, the value.
    Table(Vec<(String, Range<usize>, Node)>),
    Other,
}

#[derive(Clone, Debug)]
struct Node {
    span: Range<usize>,
    value: Value,
}

impl Node {
    fn from_table(span: Range<usize>, t: &DeTable<'_>) -> Node {
        let mut entries: Vec<(String, Range<usize>, Node)> = t
            .iter()
            .map(|(k, v)| {
                (
                    k.get_ref().to_string(),
                    k.span(),
                    Node::from_value(v.span(), v.get_ref()),
                )
            })
            .collect();
        // Restore source order (the map sorts by key).
        entries.sort_by_key(|(_, ks, _)| ks.start);
        Node {
            span,
            value: Value::Table(entries),
        }
    }

    fn from_value(span: Range<usize>, v: &DeValue<'_>) -> Node {
        let value = match v {
            DeValue::String(s) => Value::Str(s.to_string()),
            DeValue::Integer(i) => match i64::from_str_radix(i.as_str(), i.radix()) {
                Ok(i) => Value::Int(i),
                Err(_) => Value::Other,
            },
            DeValue::Float(f) => match f.as_str().parse::<Real>() {
                Ok(f) => Value::Float(f),
                Err(_) => Value::Other,
            },
            DeValue::Boolean(b) => Value::Bool(*b),
            DeValue::Datetime(_) => Value::Other,
            DeValue::Array(a) => Value::Array(
                a.iter()
                    .map(|x| Node::from_value(x.span(), x.get_ref()))
                    .collect(),
            ),
            DeValue::Table(t) => return Node::from_table(span, t),
        };
        Node { span, value }
    }

    fn remove(&mut self, key: &str) -> Option<Node> {
        if let Value::Table(entries) = &mut self.value {
            let i = entries.iter().position(|(k, _, _)| k == key)?;
            Some(entries.remove(i).2)
        } else {
            None
        }
    }

    fn type_name(&self) -> &'static str {
        match self.value {
            Value::Str(_) => "a string",
            Value::Int(_) => "an integer",
            Value::Float(_) => "a float",
            Value::Bool(_) => "a boolean",
            Value::Array(_) => "an array",
            Value::Table(_) => "a table",
            Value::Other => "a date or out-of-range number",
        }
    }
}

/// Merges `over` into `base`: tables key by key, recursively; anything else replaces.
fn merge(base: &mut Node, over: Node) {
    match (&mut base.value, over.value) {
        (Value::Table(b), Value::Table(o)) => {
            for (k, ks, v) in o {
                if let Some(slot) = b.iter_mut().find(|(bk, _, _)| *bk == k) {
                    merge(&mut slot.2, v);
                } else {
                    b.push((k, ks, v));
                }
            }
        }
        (_, value) => {
            base.value = value;
            base.span = over.span;
        }
    }
}

fn apply_quick(src: &Src, root: &mut Node, quick: Node) -> Result<(), ExperimentError> {
    let Value::Table(entries) = quick.value else {
        return Err(src.err(&quick.span, "quick", "must be a table of overrides"));
    };
    for (key, kspan, value) in entries {
        // `quick.method.NAME` / `quick.scene.NAME` merge into one entry; a
        // whole array (`[[quick.scene]]`) replaces the list, like any value.
        let is_array = matches!(value.value, Value::Array(_));
        let array_key = match key.as_str() {
            "method" if !is_array => Some("method"),
            "scene" if !is_array => Some("scene"),
            _ => None,
        };
        match array_key {
            Some(ak) => {
                let Value::Table(named) = value.value else {
                    return Err(src.err(
                        &value.span,
                        &format!("quick.{ak}"),
                        &format!(
                            "must be a table keyed by {ak} name (quick.{ak}.NAME.key = value)"
                        ),
                    ));
                };
                for (name, nspan, over) in named {
                    let path = format!("quick.{ak}.{name}");
                    let target = match root.value {
                        Value::Table(ref mut r) => r.iter_mut().find(|(k, _, _)| k == ak),
                        _ => None,
                    };
                    let Some((
                        _,
                        _,
                        Node {
                            value: Value::Array(items),
                            ..
                        },
                    )) = target
                    else {
                        return Err(src.err(
                            &nspan,
                            &path,
                            &format!("the spec has no [[{ak}]] entries"),
                        ));
                    };
                    let item = items.iter_mut().find(|it| match &it.value {
                        Value::Table(t) => t.iter().any(|(k, _, v)| {
                            k == "name" && matches!(&v.value, Value::Str(s) if *s == name)
                        }),
                        _ => false,
                    });
                    let Some(item) = item else {
                        return Err(src.err(
                            &nspan,
                            &path,
                            &format!("no [[{ak}]] is named `{name}`"),
                        ));
                    };
                    merge(item, over);
                }
            }
            None => {
                let over_root = Node {
                    span: root.span.clone(),
                    value: Value::Table(vec![(key, kspan, value)]),
                };
                merge(root, over_root);
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Reading with positions.

struct Src<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Src<'_> {
    fn err(&self, span: &Range<usize>, key: &str, message: &str) -> ExperimentError {
        ExperimentError::Spec {
            path: self.path.to_path_buf(),
            line: line_of(self.text, span.start),
            key: key.to_string(),
            message: message.to_string(),
        }
    }
}

/// 1-based line of byte `offset`.
fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    1 + text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

/// The key written on the line of `offset`, for parse errors (empty if none).
fn key_at(text: &str, offset: usize) -> String {
    let end = offset.min(text.len());
    let start = text[..end].rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next().unwrap_or("");
    match line.split_once('=') {
        Some((k, _)) => k.trim().to_string(),
        None => line.trim().to_string(),
    }
}

/// A table being read: keys are taken one by one; `finish` refuses the rest.
struct Fields<'s, 'a> {
    src: &'s Src<'a>,
    path: String,
    span: Range<usize>,
    entries: Vec<(String, Range<usize>, Node)>,
}

impl<'s, 'a> Fields<'s, 'a> {
    fn new(src: &'s Src<'a>, path: &str, node: Node) -> Result<Self, ExperimentError> {
        match node.value {
            Value::Table(entries) => Ok(Fields {
                src,
                path: path.to_string(),
                span: node.span,
                entries,
            }),
            _ => Err(src.err(
                &node.span,
                path,
                &format!("expected a table, found {}", node.type_name()),
            )),
        }
    }

    fn key(&self, k: &str) -> String {
        if self.path.is_empty() {
            k.to_string()
        } else {
            format!("{}.{k}", self.path)
        }
    }

    fn take(&mut self, k: &str) -> Option<Item<'s, 'a>> {
        let i = self.entries.iter().position(|(key, _, _)| key == k)?;
        let (key, kspan, node) = self.entries.remove(i);
        Some(Item {
            src: self.src,
            key: self.key(&key),
            key_span: kspan,
            node,
        })
    }

    fn required(&mut self, k: &str) -> Result<Item<'s, 'a>, ExperimentError> {
        let key = self.key(k);
        let span = self.span.clone();
        self.take(k)
            .ok_or_else(|| self.src.err(&span, &key, "missing required key"))
    }

    /// Everything left, as items (for open-ended tables: params, sweeps).
    fn rest(&mut self) -> Vec<Item<'s, 'a>> {
        std::mem::take(&mut self.entries)
            .into_iter()
            .map(|(key, kspan, node)| Item {
                src: self.src,
                key: self.key(&key),
                key_span: kspan,
                node,
            })
            .collect()
    }

    fn finish(self, allowed: &[&str]) -> Result<(), ExperimentError> {
        if let Some((k, kspan, _)) = self.entries.first() {
            return Err(self.src.err(
                kspan,
                &self.key(k),
                &format!("unknown key; expected one of: {}", allowed.join(", ")),
            ));
        }
        Ok(())
    }
}

#[derive(Clone)]
struct Item<'s, 'a> {
    src: &'s Src<'a>,
    key: String,
    key_span: Range<usize>,
    node: Node,
}

impl<'s, 'a> Item<'s, 'a> {
    fn err(&self, message: &str) -> ExperimentError {
        self.src.err(&self.node.span, &self.key, message)
    }

    fn key_err(&self, message: &str) -> ExperimentError {
        self.src.err(&self.key_span, &self.key, message)
    }

    fn expected(&self, what: &str) -> ExperimentError {
        self.err(&format!("expected {what}, found {}", self.node.type_name()))
    }

    fn string(&self) -> Result<String, ExperimentError> {
        match &self.node.value {
            Value::Str(s) => Ok(s.clone()),
            _ => Err(self.expected("a string")),
        }
    }

    fn real(&self) -> Result<Real, ExperimentError> {
        match self.node.value {
            Value::Float(f) => Ok(f),
            Value::Int(i) => Ok(i as Real),
            _ => Err(self.expected("a number")),
        }
    }

    fn positive(&self) -> Result<Real, ExperimentError> {
        let v = self.real()?;
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(&format!("must be a positive number, got {v}")))
        }
    }

    fn uint(&self) -> Result<u64, ExperimentError> {
        match self.node.value {
            Value::Int(i) if i >= 0 => Ok(i as u64),
            _ => Err(self.expected("a non-negative integer")),
        }
    }

    fn bool(&self) -> Result<bool, ExperimentError> {
        match self.node.value {
            Value::Bool(b) => Ok(b),
            _ => Err(self.expected("true or false")),
        }
    }

    fn fields(self) -> Result<Fields<'s, 'a>, ExperimentError> {
        Fields::new(self.src, &self.key, self.node)
    }

    fn array(self) -> Result<Vec<Item<'s, 'a>>, ExperimentError> {
        match self.node.value {
            Value::Array(items) => Ok(items
                .into_iter()
                .enumerate()
                .map(|(i, node)| Item {
                    src: self.src,
                    key: format!("{}[{i}]", self.key),
                    key_span: node.span.clone(),
                    node,
                })
                .collect()),
            _ => Err(self.expected("an array")),
        }
    }
}

// ---------------------------------------------------------------------------
// The schema.

fn read_spec(src: &Src, root: Node, quick: bool) -> Result<Spec, ExperimentError> {
    let mut top = Fields::new(src, "", root)?;
    let name = match top.take("name") {
        Some(i) => i.string()?,
        None => src.path.file_stem().map_or("experiment".to_string(), |s| {
            s.to_string_lossy().into_owned()
        }),
    };
    let description = match top.take("description") {
        Some(i) => i.string()?,
        None => String::new(),
    };
    let error_target = match top.take("error_target") {
        Some(i) => i.positive()?,
        None => 0.01,
    };
    let defaults = match top.take("defaults") {
        Some(i) => Some(i.fields()?.rest()),
        None => None,
    };
    let mut scenes = match top.take("scene") {
        Some(i) => i
            .array()?
            .into_iter()
            .map(|it| read_scene(src, it))
            .collect::<Result<Vec<_>, _>>()?,
        None => Vec::new(),
    };
    for (i, s) in scenes.iter().enumerate() {
        if scenes[..i].iter().any(|o| o.entry.name == s.entry.name) {
            return Err(src.err(&s.span, &format!("scene[{i}].name"), "duplicate scene name"));
        }
    }
    let (reference_spec, reference_span, patterns) = match top.take("reference") {
        Some(i) => read_reference(i)?,
        // Scenes that name their own reference files imply kind = "stored".
        None if scenes.iter().any(|s| s.reference.is_some()) => (
            ReferenceSpec::Stored {
                path: None,
                image: None,
            },
            0..0,
            Some(StoredPatterns {
                path: None,
                image: None,
            }),
        ),
        None => (ReferenceSpec::None, 0..0, None),
    };
    resolve_stored(src, &mut scenes, patterns.as_ref())?;
    let reference = (reference_spec, reference_span);
    let method_item = top.required("method")?;
    let method_items = method_item.array()?;
    if method_items.is_empty() {
        return Err(src.err(&(0..0), "method", "no methods: add a [[method]] table"));
    }

    // Defaults: each key must be a parameter some method kind accepts.
    let mut default_values: Vec<(String, Item)> = Vec::new();
    if let Some(items) = defaults {
        for item in items {
            let pname = item.key.rsplit('.').next().unwrap_or("").to_string();
            if param_def(&pname).is_none() {
                let mut names: Vec<&str> = PARAMS.iter().map(|p| p.name).collect();
                names.dedup();
                return Err(item.key_err(&format!(
                    "unknown parameter; expected one of: {}",
                    names.join(", ")
                )));
            }
            default_values.push((pname, item));
        }
    }

    let mut methods = Vec::new();
    let mut method_spans = Vec::new();
    for item in method_items {
        let (m, span) = read_method(src, item, &default_values)?;
        if methods.iter().any(|o: &MethodSpec| o.name == m.name) {
            return Err(src.err(
                &span,
                &format!("method[{}].name", methods.len()),
                "duplicate method name",
            ));
        }
        methods.push(m);
        method_spans.push(span);
    }
    if methods.iter().any(|m| m.kind.needs_scene()) && scenes.is_empty() {
        return Err(src.err(
            &(0..0),
            "scene",
            "these methods need a scene: add a [[scene]] table",
        ));
    }
    if let (ReferenceSpec::ClosedForm, span) = &reference {
        if let Some(s) = scenes
            .iter()
            .map(|s| &s.entry)
            .find(|s| !matches!(s.spec, SceneSpec::Furnace(_)))
        {
            return Err(src.err(
                span,
                "reference.kind",
                &format!(
                    "closed_form exists only for the furnace preset, not scene `{}`",
                    s.name
                ),
            ));
        }
    }

    let plots = match top.take("plot") {
        Some(i) => {
            let items = i.array()?;
            let mut plots = Vec::new();
            for it in items {
                let p = read_plot(it, &methods)?;
                plots.push(p);
            }
            plots
        }
        None => Vec::new(),
    };
    for (i, p) in plots.iter().enumerate() {
        if plots[..i].iter().any(|o: &PlotSpec| o.name == p.name) {
            return Err(src.err(&(0..0), &format!("plot[{i}].name"), "duplicate plot name"));
        }
    }
    top.finish(&[
        "name",
        "description",
        "error_target",
        "defaults",
        "scene",
        "reference",
        "method",
        "plot",
        "quick",
    ])?;
    Ok(Spec {
        name,
        description,
        source: src.path.to_path_buf(),
        quick,
        error_target,
        scenes: scenes.into_iter().map(|s| s.entry).collect(),
        reference: reference.0,
        methods,
        plots,
    })
}

/// A path as written in the spec, with where it was written.
struct PathText {
    text: String,
    key: String,
    span: Range<usize>,
}

impl PathText {
    fn read(item: Item) -> Result<PathText, ExperimentError> {
        Ok(PathText {
            text: item.string()?,
            key: item.key.clone(),
            span: item.node.span.clone(),
        })
    }

    fn err(&self, src: &Src, message: &str) -> ExperimentError {
        src.err(&self.span, &self.key, message)
    }
}

/// A scene as read, before its stored reference is resolved.
struct SceneRead {
    entry: SceneEntry,
    span: Range<usize>,
    /// `reference = "…"`: the scene's own stored run record.
    reference: Option<PathText>,
    /// `reference_image = "…"`: the scene's own reference image.
    reference_image: Option<PathText>,
}

fn read_scene(src: &Src, item: Item) -> Result<SceneRead, ExperimentError> {
    let mut f = item.fields()?;
    let name_item = f.required("name")?;
    let name = name_item.string()?;
    let span = name_item.node.span.clone();
    let reference = f.take("reference").map(PathText::read).transpose()?;
    let reference_image = f.take("reference_image").map(PathText::read).transpose()?;
    let preset = f.take("preset");
    let obj = f.take("obj");
    let params = f.take("params");
    let spec = match (preset, obj) {
        (Some(p), None) => {
            let preset = p.string()?;
            if !SceneSpec::PRESETS.contains(&preset.as_str()) {
                return Err(p.err(&format!(
                    "unknown preset `{preset}`; expected one of: {}",
                    SceneSpec::PRESETS.join(", ")
                )));
            }
            // The preset's own serde form, `{ kind = preset, params… }`, refuses
            // unknown and mistyped parameters; `scene::load` checks their values.
            let mut table = toml::Table::new();
            table.insert("kind".into(), toml::Value::String(preset.clone()));
            // The parameters the preset takes: the keys of its default's serde form.
            let allowed: Vec<String> =
                match preset.parse::<SceneSpec>().ok().map(toml::Value::try_from) {
                    Some(Ok(toml::Value::Table(t))) => {
                        t.keys().filter(|k| *k != "kind").cloned().collect()
                    }
                    _ => Vec::new(),
                };
            let mut at = p.node.span.clone();
            let mut at_key = p.key.clone();
            if let Some(params) = params {
                at = params.key_span.clone();
                at_key = params.key.clone();
                let mut pf = params.fields()?;
                for it in pf.rest() {
                    let k = it.key.rsplit('.').next().unwrap_or("").to_string();
                    if !allowed.contains(&k) {
                        return Err(it.key_err(&format!(
                            "preset `{preset}` has no parameter `{k}`; it takes: {}",
                            if allowed.is_empty() {
                                "none".to_string()
                            } else {
                                allowed.join(", ")
                            }
                        )));
                    }
                    let v = match it.node.value {
                        Value::Int(i) => toml::Value::Integer(i),
                        Value::Float(x) => toml::Value::Float(x),
                        _ => return Err(it.expected("a number")),
                    };
                    table.insert(k, v);
                }
            }
            let spec = SceneSpec::deserialize(toml::Value::Table(table)).map_err(|_| {
                f.src.err(&at, &at_key, &format!(
                    "invalid parameters for preset `{preset}`: give numbers (integers for counts and seeds) for {}",
                    allowed.join(", ")
                ))
            })?;
            crate::scene::load(&spec).map_err(|e| f.src.err(&at, &at_key, &e.to_string()))?;
            spec
        }
        (None, Some(o)) => {
            if let Some(p) = params {
                return Err(p.key_err("an OBJ scene takes no params"));
            }
            let rel = PathBuf::from(o.string()?);
            let base = src.path.parent().unwrap_or(Path::new(""));
            let path = if rel.is_absolute() {
                rel.clone()
            } else {
                base.join(&rel)
            };
            if !path.is_file() {
                return Err(o.err(&format!(
                    "OBJ file {} not found (paths are relative to the spec's folder)",
                    path.display()
                )));
            }
            SceneSpec::Obj { path }
        }
        (Some(p), Some(_)) => return Err(p.key_err("give either preset or obj, not both")),
        (None, None) => {
            return Err(f.src.err(
                &f.span,
                &f.key("preset"),
                "give preset = \"…\" or obj = \"…\"",
            ));
        }
    };
    f.finish(&[
        "name",
        "preset",
        "obj",
        "params",
        "reference",
        "reference_image",
    ])?;
    Ok(SceneRead {
        entry: SceneEntry {
            name,
            spec,
            stored: None,
        },
        span,
        reference,
        reference_image,
    })
}

/// `path` resolved against the spec's folder, with `{scene}` replaced by `scene`.
fn resolve(src: &Src, path: &str, scene: &str) -> PathBuf {
    let rel = PathBuf::from(path.replace("{scene}", scene));
    if rel.is_absolute() {
        rel
    } else {
        src.path.parent().unwrap_or(Path::new("")).join(rel)
    }
}

/// The path patterns of `[reference] kind = "stored"`.
struct StoredPatterns {
    path: Option<PathText>,
    image: Option<PathText>,
}

/// Resolves and checks the stored reference of every scene: the run record
/// exists, parses and names the scene's surfaces; the image, when given or
/// found beside the record, loads and fits the scene's camera.
fn resolve_stored(
    src: &Src,
    scenes: &mut [SceneRead],
    patterns: Option<&StoredPatterns>,
) -> Result<(), ExperimentError> {
    for (i, s) in scenes.iter_mut().enumerate() {
        let Some(patterns) = patterns else {
            if let Some(p) = s.reference.as_ref().or(s.reference_image.as_ref()) {
                return Err(p.err(
                    src,
                    "a scene's reference file needs [reference] kind = \"stored\"",
                ));
            }
            continue;
        };
        let name = s.entry.name.clone();
        let Some(record_text) = s.reference.as_ref().or(patterns.path.as_ref()) else {
            return Err(src.err(
                &s.span,
                &format!("scene[{i}].reference"),
                "reference.kind = \"stored\" has no path: give this scene reference = \"…\" \
                 or [reference] path = \"…/{scene}/…\"",
            ));
        };
        let record = resolve(src, &record_text.text, &name);
        if !record.is_file() {
            return Err(record_text.err(
                src,
                &format!(
                    "reference file {} not found for scene `{name}` (paths are relative to the \
                     spec's folder; Mitsuba references come from experiments/scenes/mitsuba_reference.py)",
                    record.display()
                ),
            ));
        }
        let image_text = s.reference_image.as_ref().or(patterns.image.as_ref());
        let image = match image_text {
            Some(t) => {
                let p = resolve(src, &t.text, &name);
                if !p.is_file() {
                    return Err(t.err(
                        src,
                        &format!(
                            "reference image {} not found for scene `{name}`",
                            p.display()
                        ),
                    ));
                }
                Some(p)
            }
            None => Some(record.with_extension("exr")).filter(|p| p.is_file()),
        };
        let image_stderr = image.as_ref().and_then(|p| {
            let stem = p.file_stem()?.to_string_lossy().into_owned();
            Some(p.with_file_name(format!("{stem}_stderr.exr"))).filter(|q| q.is_file())
        });
        let stored = StoredReference {
            record,
            image,
            image_stderr,
        };
        if let Err(message) = super::cell::check_stored(&s.entry, &stored) {
            let at = match (&stored.image, image_text) {
                (Some(_), Some(t)) if message.starts_with("image") => t,
                _ => record_text,
            };
            return Err(at.err(src, &format!("scene `{name}`: {message}")));
        }
        s.entry.stored = Some(stored);
    }
    Ok(())
}

type ReferenceRead = (ReferenceSpec, Range<usize>, Option<StoredPatterns>);

fn read_reference(item: Item) -> Result<ReferenceRead, ExperimentError> {
    let mut f = item.fields()?;
    let kind_item = f.required("kind")?;
    let kind = kind_item.string()?;
    let span = kind_item.node.span.clone();
    let opt_positive = |f: &mut Fields, k: &str| -> Result<Option<Real>, ExperimentError> {
        f.take(k).map(|i| i.positive()).transpose()
    };
    let vis = |f: &mut Fields| -> Result<u64, ExperimentError> {
        match f.take("visibility_samples") {
            Some(i) => {
                let v = i.uint()?;
                if v > 64 {
                    return Err(i.err("visibility_samples must lie in [0, 64]"));
                }
                Ok(v)
            }
            None => Ok(1),
        }
    };
    let (spec, allowed): (ReferenceSpec, &[&str]) = match kind.as_str() {
        "none" => (ReferenceSpec::None, &["kind"]),
        "direct" => (
            ReferenceSpec::Direct {
                max_edge: opt_positive(&mut f, "max_edge")?,
                visibility_samples: vis(&mut f)?,
            },
            &["kind", "max_edge", "visibility_samples"],
        ),
        "classic" => (
            ReferenceSpec::Classic {
                max_edge: opt_positive(&mut f, "max_edge")?,
                tolerance: opt_positive(&mut f, "tolerance")?.unwrap_or(1e-9),
                visibility_samples: vis(&mut f)?,
            },
            &["kind", "max_edge", "tolerance", "visibility_samples"],
        ),
        "path_tracer" => {
            let spp = match f.take("spp") {
                Some(i) => {
                    let v = i.uint()?;
                    if v == 0 {
                        return Err(i.err("spp must be at least 1"));
                    }
                    v
                }
                None => 65536,
            };
            let seed = match f.take("seed") {
                Some(i) => i.uint()?,
                None => 0,
            };
            (
                ReferenceSpec::PathTracer { spp, seed },
                &["kind", "spp", "seed"],
            )
        }
        "closed_form" => (ReferenceSpec::ClosedForm, &["kind"]),
        "stored" => {
            let patterns = StoredPatterns {
                path: f.take("path").map(PathText::read).transpose()?,
                image: f.take("image").map(PathText::read).transpose()?,
            };
            f.finish(&["kind", "path", "image"])?;
            let spec = ReferenceSpec::Stored {
                path: patterns.path.as_ref().map(|p| p.text.clone()),
                image: patterns.image.as_ref().map(|p| p.text.clone()),
            };
            return Ok((spec, span, Some(patterns)));
        }
        _ => {
            return Err(kind_item.err(&format!(
                "unknown reference kind `{kind}`; expected one of: {}",
                REFERENCE_KINDS.join(", ")
            )));
        }
    };
    f.finish(allowed)?;
    Ok((spec, span, None))
}

/// The reference kinds available in this build.
pub const REFERENCE_KINDS: &[&str] = &[
    "none",
    "direct",
    "classic",
    "path_tracer",
    "closed_form",
    "stored",
];

fn read_param(item: &Item, def: &ParamDef) -> Result<ParamValue, ExperimentError> {
    match def.ty {
        ParamType::Real { min, max, open } => {
            let v = item.real()?;
            let ok = if open {
                v > min && v < max
            } else {
                v >= min && v <= max
            };
            if !ok || !v.is_finite() {
                let (l, r) = if open { ("(", ")") } else { ("[", "]") };
                let range = if max.is_finite() {
                    format!("{l}{min}, {max}{r}")
                } else {
                    format!("{l}{min}, ∞)")
                };
                return Err(item.err(&format!("{} must lie in {range}, got {v}", def.name)));
            }
            Ok(ParamValue::Real(v))
        }
        ParamType::Int { min, max } => {
            let v = match item.node.value {
                Value::Int(i) => i,
                Value::Float(f) if f.fract() == 0.0 && f.abs() < 9e15 => f as i64,
                _ => return Err(item.expected("an integer")),
            };
            if v < min || v > max {
                return Err(item.err(&format!("{} must lie in [{min}, {max}], got {v}", def.name)));
            }
            Ok(ParamValue::Int(v))
        }
        ParamType::Choice(choices) => {
            let v = item.string()?;
            if !choices.contains(&v.as_str()) {
                return Err(item.err(&format!(
                    "unknown {} `{v}`; expected one of: {}",
                    def.name,
                    choices.join(", ")
                )));
            }
            Ok(ParamValue::Text(v))
        }
    }
}

/// The values of one sweep: a non-empty list, or `{ from, to, steps, scale }`.
fn read_sweep(item: Item, def: &ParamDef) -> Result<Vec<ParamValue>, ExperimentError> {
    let values = match item.node.value {
        Value::Array(_) => {
            let key = item.key.clone();
            let span = item.node.span.clone();
            let src = item.src;
            let items = item.array()?;
            if items.is_empty() {
                return Err(src.err(&span, &key, "empty sweep: give at least one value"));
            }
            items
                .iter()
                .map(|it| read_param(it, def))
                .collect::<Result<Vec<_>, _>>()?
        }
        Value::Table(_) => {
            let src = item.src;
            let key = item.key.clone();
            let span = item.node.span.clone();
            let mut f = item.fields()?;
            let from = f.required("from")?;
            let to = f.required("to")?;
            let steps = f.required("steps")?;
            let n = steps.uint()?;
            if n == 0 {
                return Err(steps.err("empty sweep: steps must be at least 1"));
            }
            let scale = match f.take("scale") {
                Some(s) => {
                    let v = s.string()?;
                    if v != "linear" && v != "log" {
                        return Err(
                            s.err(&format!("scale must be \"linear\" or \"log\", got `{v}`"))
                        );
                    }
                    v
                }
                None => "linear".to_string(),
            };
            let (a, b) = (from.real()?, to.real()?);
            // Validate the ends as values of the parameter, naming their own lines.
            read_param(&from, def)?;
            read_param(&to, def)?;
            if n == 1 && a != b {
                return Err(steps.err("steps = 1 needs from = to"));
            }
            if scale == "log" && (a <= 0.0 || b <= 0.0) {
                return Err(from.err("a log sweep needs positive ends"));
            }
            f.finish(&["from", "to", "steps", "scale"])?;
            let mut values = Vec::new();
            for k in 0..n {
                let t = if n == 1 {
                    0.0
                } else {
                    k as Real / (n - 1) as Real
                };
                let v = if scale == "log" {
                    (a.ln() + t * (b.ln() - a.ln())).exp()
                } else {
                    a + t * (b - a)
                };
                let v = match def.ty {
                    ParamType::Int { .. } => ParamValue::Int(v.round() as i64),
                    // Round to 6 significant digits so tables read 1.1, not
                    // 1.1000000000000001, and log steps 6.32456e-2.
                    _ => ParamValue::Real(round_sig(v, 6)),
                };
                if values.last() != Some(&v) {
                    values.push(v);
                }
            }
            let _ = (src, key, span);
            values
        }
        _ => {
            return Err(item.expected("a list of values or { from, to, steps, scale }"));
        }
    };
    Ok(values)
}

fn round_sig(v: Real, digits: i32) -> Real {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let mag = v.abs().log10().floor() as i32;
    let scale = 10f64.powi(digits - 1 - mag);
    (v * scale).round() / scale
}

fn read_method(
    src: &Src,
    item: Item,
    defaults: &[(String, Item)],
) -> Result<(MethodSpec, Range<usize>), ExperimentError> {
    let mut f = item.fields()?;
    let name_item = f.required("name")?;
    let name = name_item.string()?;
    let span = name_item.node.span.clone();
    let kind_item = f.required("kind")?;
    let kind_name = kind_item.string()?;
    let Some(kind) = MethodKind::parse(&kind_name) else {
        return Err(kind_item.err(&format!(
            "unknown method `{kind_name}`; expected one of: {}",
            MethodKind::ALL
                .iter()
                .map(|k| k.name())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    };
    let mut fixed = BTreeMap::new();
    for (k, it) in defaults {
        if let Some(def) = param_def_for(k, kind) {
            fixed.insert(k.clone(), read_param(it, def)?);
        }
    }
    let mut sweep: Vec<(String, Vec<ParamValue>)> = Vec::new();
    if let Some(s) = f.take("sweep") {
        let mut sf = s.fields()?;
        for it in sf.rest() {
            let pname = it.key.rsplit('.').next().unwrap_or("").to_string();
            let def = method_param(&it, &pname, kind)?;
            let values = read_sweep(it, def)?;
            fixed.remove(&pname);
            sweep.push((pname, values));
        }
    }
    let mut omega_item = None;
    for it in f.rest() {
        let pname = it.key.rsplit('.').next().unwrap_or("").to_string();
        let def = method_param(&it, &pname, kind)?;
        if sweep.iter().any(|(n, _)| *n == pname) {
            return Err(it.key_err("this parameter is also swept; give it in one place"));
        }
        fixed.insert(pname.clone(), read_param(&it, def)?);
        if pname == "omega" {
            omega_item = Some(it);
        }
    }
    if kind == MethodKind::Hierarchical {
        let swept_omega = sweep.iter().any(|(n, _)| n == "omega");
        let iteration = fixed
            .get("iteration")
            .and_then(|v| v.as_text())
            .map(str::to_string);
        match iteration.as_deref() {
            Some("sor") | None => {}
            Some(other) if swept_omega || fixed.contains_key("omega") => {
                let msg = format!("omega applies only to iteration = \"sor\", not \"{other}\"");
                return Err(match &omega_item {
                    Some(it) => it.key_err(&msg),
                    None => src.err(&span, &format!("{}.omega", f.path), &msg),
                });
            }
            Some(_) => {}
        }
        if fixed.contains_key("min_area") && fixed.contains_key("min_area_fraction") {
            return Err(src.err(
                &span,
                &format!("{}.min_area", f.path),
                "give min_area or min_area_fraction, not both",
            ));
        }
    }
    Ok((
        MethodSpec {
            name,
            kind,
            fixed,
            sweep,
        },
        span,
    ))
}

fn method_param(
    item: &Item,
    pname: &str,
    kind: MethodKind,
) -> Result<&'static ParamDef, ExperimentError> {
    let takes: Vec<&str> = PARAMS
        .iter()
        .filter(|p| p.kinds.contains(&kind))
        .map(|p| p.name)
        .collect();
    match param_def_for(pname, kind) {
        Some(def) => Ok(def),
        None => Err(item.key_err(&format!(
            "unknown key for method kind `{}`; expected name, kind, sweep or one of: {}",
            kind.name(),
            takes.join(", ")
        ))),
    }
}

fn read_plot(item: Item, methods: &[MethodSpec]) -> Result<PlotSpec, ExperimentError> {
    let mut f = item.fields()?;
    let name = f.required("name")?.string()?;
    let title = match f.take("title") {
        Some(i) => i.string()?,
        None => name.replace('_', " "),
    };
    let table = match f.take("table") {
        Some(i) => match i.string()?.as_str() {
            "runs" => PlotTable::Runs,
            "history" => PlotTable::History,
            other => {
                return Err(i.err(&format!(
                    "unknown table `{other}`; expected runs or history"
                )));
            }
        },
        None => PlotTable::Runs,
    };
    let mut params: Vec<&str> = Vec::new();
    for m in methods {
        for name in m.sweep.iter().map(|s| &s.0).chain(m.fixed.keys()) {
            let numeric =
                param_def_for(name, m.kind).is_some_and(|d| !matches!(d.ty, ParamType::Choice(_)));
            if numeric && !params.contains(&name.as_str()) {
                params.push(name.as_str());
            }
        }
    }
    // Series may also split by a text parameter.
    let mut series_params = params.clone();
    for m in methods {
        for name in m.sweep.iter().map(|s| &s.0).chain(m.fixed.keys()) {
            if !series_params.contains(&name.as_str()) {
                series_params.push(name.as_str());
            }
        }
    }
    let column = |it: Item| -> Result<String, ExperimentError> {
        let c = it.string()?;
        let ok = match table {
            PlotTable::Runs => RUN_COLUMNS.contains(&c.as_str()) || params.contains(&c.as_str()),
            PlotTable::History => HISTORY_COLUMNS.contains(&c.as_str()),
        };
        if !ok {
            let choices = match table {
                PlotTable::Runs => RUN_COLUMNS
                    .iter()
                    .copied()
                    .chain(params.iter().copied())
                    .collect::<Vec<_>>(),
                PlotTable::History => HISTORY_COLUMNS.to_vec(),
            };
            return Err(it.err(&format!(
                "unknown column `{c}`; expected one of: {}",
                choices.join(", ")
            )));
        }
        Ok(c)
    };
    let x_item = f.required("x")?;
    let x = match x_item.string()?.as_str() {
        // One category per scene, in spec order.
        "scene" if table == PlotTable::Runs => "scene".to_string(),
        _ => column(x_item)?,
    };
    let y = column(f.required("y")?)?;
    let series = match f.take("series") {
        Some(i) => {
            let s = i.string()?;
            if table == PlotTable::History {
                return Err(i.key_err("history charts draw one series per cell; remove series"));
            }
            if s != "method" && s != "scene" && !series_params.contains(&s.as_str()) {
                return Err(i.err(&format!(
                    "unknown series column `{s}`; expected method, scene or a parameter"
                )));
            }
            s
        }
        None => "method".to_string(),
    };
    let plot_methods = match f.take("methods") {
        Some(i) => {
            let span_item_key = i.key.clone();
            let items = i.array()?;
            let mut names = Vec::new();
            for it in items {
                let n = it.string()?;
                if !methods.iter().any(|m| m.name == n) {
                    return Err(it.err(&format!("no method is named `{n}` ({span_item_key})")));
                }
                names.push(n);
            }
            names
        }
        None => Vec::new(),
    };
    let log_x = f
        .take("log_x")
        .map(|i| i.bool())
        .transpose()?
        .unwrap_or(false);
    let log_y = f
        .take("log_y")
        .map(|i| i.bool())
        .transpose()?
        .unwrap_or(false);
    let points = f
        .take("points")
        .map(|i| i.bool())
        .transpose()?
        .unwrap_or(x == "scene");
    let x_label = f.take("x_label").map(|i| i.string()).transpose()?;
    let y_label = f.take("y_label").map(|i| i.string()).transpose()?;
    f.finish(&[
        "name", "title", "table", "x", "y", "series", "methods", "log_x", "log_y", "points",
        "x_label", "y_label",
    ])?;
    Ok(PlotSpec {
        name,
        title,
        table,
        x,
        y,
        series,
        methods: plot_methods,
        log_x,
        log_y,
        points,
        x_label,
        y_label,
    })
}

#[cfg(test)]
mod tests {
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
        let text = "[[method]]\nname = \"ff\"\nkind = \"form_factor\"\nsweep.resolution = { from = 16, to = 1024, steps = 7, scale = \"log\" }\n";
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
