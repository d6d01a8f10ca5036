//! The plain tables of a spec (top level, scenes, the reference, plots),
//! read by serde from the spanned document, so every error keeps its line.

use super::document::{Src, Table};
use super::method::{read_defaults, read_method};
use super::*;
use crate::experiment::table::TIMING_PREFIX;
use serde::de::IgnoredAny;
use std::ops::Range;
use toml::Spanned;
use toml::de::DeValue;

// The schema of the plain tables.

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecFile {
    name: Option<String>,
    #[serde(default)]
    description: String,
    error_target: Option<Spanned<Real>>,
    repeat: Option<Spanned<u32>>,
    #[serde(default)]
    scene: Vec<Spanned<SceneFile>>,
    reference: Option<Spanned<ReferenceFile>>,
    #[serde(default)]
    plot: Vec<Spanned<PlotFile>>,
    // Read by hand (`read_method`), named here so that serde knows the keys.
    #[allow(dead_code)]
    method: Option<IgnoredAny>,
    #[allow(dead_code)]
    defaults: Option<IgnoredAny>,
}

type SpannedMap = BTreeMap<Spanned<String>, Spanned<toml::Value>>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    name: Spanned<String>,
    preset: Option<Spanned<String>>,
    obj: Option<Spanned<String>>,
    params: Option<Spanned<SpannedMap>>,
    reference: Option<Spanned<String>>,
    reference_image: Option<Spanned<String>>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum ReferenceKind {
    None,
    Direct,
    Classic,
    PathTracer,
    ClosedForm,
    Stored,
}

// The name in specs, serde's kebab-case one.
crate::params::display_by_serde!(ReferenceKind);

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ReferenceFile {
    kind: Spanned<ReferenceKind>,
    max_edge: Option<Spanned<Real>>,
    visibility_samples: Option<Spanned<u64>>,
    tolerance: Option<Spanned<Real>>,
    spp: Option<Spanned<u64>>,
    seed: Option<Spanned<u64>>,
    path: Option<Spanned<String>>,
    image: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PlotFile {
    name: Spanned<String>,
    title: Option<String>,
    #[serde(default)]
    table: PlotTable,
    x: Spanned<String>,
    y: Spanned<String>,
    series: Option<Spanned<String>>,
    methods: Option<Vec<Spanned<String>>>,
    scenes: Option<Vec<Spanned<String>>>,
    filter: Option<Spanned<BTreeMap<String, toml::Value>>>,
    facet: Option<Spanned<String>>,
    log_x: Option<bool>,
    log_y: Option<bool>,
    points: Option<bool>,
    x_label: Option<String>,
    y_label: Option<String>,
    guides: Option<Vec<Spanned<String>>>,
}

/// A filter's values as TOML: one, or an array.
fn filter_values(v: &toml::Value) -> Option<Vec<ParamValue>> {
    let one = |v: &toml::Value| match v {
        toml::Value::Boolean(b) => Some(ParamValue::Bool(*b)),
        toml::Value::Integer(i) => Some(ParamValue::Int(*i)),
        toml::Value::Float(r) => Some(ParamValue::Real(*r)),
        toml::Value::String(t) => Some(ParamValue::Text(t.clone())),
        _ => None,
    };
    match v {
        toml::Value::Array(vs) => vs.iter().map(one).collect(),
        v => one(v).map(|p| vec![p]),
    }
}

pub(super) fn read_spec(
    src: &Src,
    root: Spanned<Table>,
    quick: bool,
) -> Result<Spec, ExperimentError> {
    let tree = root.get_ref().clone();
    let file = SpecFile::deserialize(toml::de::Deserializer::from(root))
        .map_err(|e| src.serde_err(&tree, e))?;
    let name = file.name.unwrap_or_else(|| {
        src.path.file_stem().map_or("experiment".to_string(), |s| {
            s.to_string_lossy().into_owned()
        })
    });
    let error_target = match file.error_target {
        Some(t) if !(t.get_ref().is_finite() && *t.get_ref() > 0.0) => {
            return Err(src.err(
                &t.span(),
                "error_target",
                format!("must be a positive number, got {}", t.get_ref()),
            ));
        }
        Some(t) => t.into_inner(),
        None => 0.01,
    };

    let repeat = match file.repeat {
        Some(r) if !(1..=100).contains(r.get_ref()) => {
            return Err(src.err(
                &r.span(),
                "repeat",
                format!("repeat must lie in [1, 100], got {}", r.get_ref()),
            ));
        }
        r => r.map_or(1, Spanned::into_inner),
    };
    let mut scenes = Vec::new();
    for (i, s) in file.scene.into_iter().enumerate() {
        let s = read_scene(src, i, s.into_inner())?;
        if scenes
            .iter()
            .any(|o: &SceneRead| o.entry.name == s.entry.name)
        {
            return Err(src.err(&s.span, &format!("scene[{i}].name"), "duplicate scene name"));
        }
        scenes.push(s);
    }
    let (reference, reference_span, patterns) = match file.reference {
        Some(r) => read_reference(src, r.into_inner())?,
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

    let defaults = read_defaults(src, &tree)?;
    let Some(method_node) = tree.get("method") else {
        return Err(src.err(&(0..0), "method", "no methods: add a [[method]] table"));
    };
    let DeValue::Array(items) = method_node.get_ref() else {
        return Err(src.err(&method_node.span(), "method", "expected [[method]] tables"));
    };
    if items.is_empty() {
        return Err(src.err(&(0..0), "method", "no methods: add a [[method]] table"));
    }
    let mut methods: Vec<MethodSpec> = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let (m, span) = read_method(src, i, item, &defaults)?;
        if methods.iter().any(|o| o.name == m.name) {
            return Err(src.err(&span, &format!("method[{i}].name"), "duplicate method name"));
        }
        methods.push(m);
    }
    if methods.iter().any(|m| m.kind.needs_scene()) && scenes.is_empty() {
        return Err(src.err(
            &(0..0),
            "scene",
            "these methods need a scene: add a [[scene]] table",
        ));
    }
    if reference == ReferenceSpec::ClosedForm {
        if let Some(s) = scenes
            .iter()
            .map(|s| &s.entry)
            .find(|s| !matches!(s.spec, SceneSpec::Furnace(_)))
        {
            return Err(src.err(
                &reference_span,
                "reference.kind",
                format!(
                    "closed-form exists only for the furnace preset, not scene `{}`",
                    s.name
                ),
            ));
        }
    }

    let mut plots: Vec<PlotSpec> = Vec::new();
    for (i, p) in file.plot.into_iter().enumerate() {
        let span = p.span();
        let scene_names: Vec<&str> = scenes.iter().map(|s| s.entry.name.as_str()).collect();
        let p = read_plot(src, i, p.into_inner(), &methods, &scene_names)?;
        if plots.iter().any(|o| o.name == p.name) {
            return Err(src.err(&span, &format!("plot[{i}].name"), "duplicate plot name"));
        }
        plots.push(p);
    }
    Ok(Spec {
        name,
        description: file.description,
        source: src.path.to_path_buf(),
        quick,
        error_target,
        repeat,
        scenes: scenes.into_iter().map(|s| s.entry).collect(),
        reference,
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
    fn new(s: Spanned<String>, key: String) -> PathText {
        PathText {
            span: s.span(),
            text: s.into_inner(),
            key,
        }
    }

    fn err(&self, src: &Src, message: impl Into<String>) -> ExperimentError {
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

fn read_scene(src: &Src, i: usize, f: SceneFile) -> Result<SceneRead, ExperimentError> {
    let key = |k: &str| format!("scene[{i}].{k}");
    let span = f.name.span();
    let spec = match (f.preset, f.obj) {
        (Some(p), None) => read_preset(src, i, p, f.params)?,
        (None, Some(o)) => {
            if let Some(p) = f.params {
                return Err(src.err(&p.span(), &key("params"), "an OBJ scene takes no params"));
            }
            let rel = PathBuf::from(o.get_ref());
            let path = if rel.is_absolute() {
                rel
            } else {
                src.path.parent().unwrap_or(Path::new("")).join(rel)
            };
            if !path.is_file() {
                return Err(src.err(
                    &o.span(),
                    &key("obj"),
                    format!(
                        "OBJ file {} not found (paths are relative to the spec's folder)",
                        path.display()
                    ),
                ));
            }
            SceneSpec::Obj { path }
        }
        (Some(p), Some(_)) => {
            return Err(src.err(
                &p.span(),
                &key("preset"),
                "give either preset or obj, not both",
            ));
        }
        (None, None) => {
            return Err(src.err(&span, &key("preset"), "give preset = \"…\" or obj = \"…\""));
        }
    };
    Ok(SceneRead {
        entry: SceneEntry {
            name: f.name.into_inner(),
            spec,
            stored: None,
        },
        span,
        reference: f.reference.map(|r| PathText::new(r, key("reference"))),
        reference_image: f
            .reference_image
            .map(|r| PathText::new(r, key("reference_image"))),
    })
}

/// A preset with its parameters, read by the preset's own serde form
/// (`{ kind = preset, params… }`, which refuses unknown and mistyped
/// parameters) and checked by `scene::load`.
fn read_preset(
    src: &Src,
    i: usize,
    preset: Spanned<String>,
    params: Option<Spanned<SpannedMap>>,
) -> Result<SceneSpec, ExperimentError> {
    let name = preset.get_ref().clone();
    let default = name.parse::<SceneSpec>().map_err(|_| {
        src.err(
            &preset.span(),
            &format!("scene[{i}].preset"),
            format!(
                "unknown preset `{name}`; expected one of: {}",
                SceneSpec::PRESETS.join(", ")
            ),
        )
    })?;
    // The parameters the preset takes: the keys of its default's serde form.
    let allowed: Vec<String> = match toml::Value::try_from(default) {
        Ok(toml::Value::Table(t)) => t.keys().filter(|k| *k != "kind").cloned().collect(),
        _ => Vec::new(),
    };
    let mut table = toml::Table::new();
    table.insert("kind".into(), toml::Value::String(name.clone()));
    let (mut at, mut at_key) = (preset.span(), format!("scene[{i}].preset"));
    if let Some(params) = params {
        (at, at_key) = (params.span(), format!("scene[{i}].params"));
        for (k, v) in params.into_inner() {
            let key = format!("scene[{i}].params.{}", k.get_ref());
            if !allowed.contains(k.get_ref()) {
                let takes = if allowed.is_empty() {
                    "none".to_string()
                } else {
                    allowed.join(", ")
                };
                return Err(src.err(
                    &k.span(),
                    &key,
                    format!(
                        "preset `{name}` has no parameter `{}`; it takes: {takes}",
                        k.get_ref()
                    ),
                ));
            }
            if !matches!(v.get_ref(), toml::Value::Integer(_) | toml::Value::Float(_)) {
                return Err(src.err(&v.span(), &key, "expected a number"));
            }
            table.insert(k.into_inner(), v.into_inner());
        }
    }
    let spec = SceneSpec::deserialize(toml::Value::Table(table)).map_err(|_| {
        src.err(
            &at,
            &at_key,
            format!(
                "invalid parameters for preset `{name}`: give numbers (integers for counts and seeds) for {}",
                allowed.join(", ")
            ),
        )
    })?;
    crate::scene::load(&spec).map_err(|e| src.err(&at, &at_key, e.to_string()))?;
    Ok(spec)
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
                format!(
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
                        format!(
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
        if let Err(message) = crate::experiment::cell::check_stored(&s.entry, &stored) {
            let at = match (&stored.image, image_text) {
                (Some(_), Some(t)) if message.starts_with("image") => t,
                _ => record_text,
            };
            return Err(at.err(src, format!("scene `{name}`: {message}")));
        }
        s.entry.stored = Some(stored);
    }
    Ok(())
}

type ReferenceRead = (ReferenceSpec, Range<usize>, Option<StoredPatterns>);

fn read_reference(src: &Src, r: ReferenceFile) -> Result<ReferenceRead, ExperimentError> {
    use ReferenceKind as K;
    let kind = *r.kind.get_ref();
    let span = r.kind.span();
    // Each key, where it was written, and the kinds that take it.
    type Given<'a> = (&'a str, Option<Range<usize>>, &'a [ReferenceKind]);
    let given: [Given; 7] = [
        (
            "max_edge",
            r.max_edge.as_ref().map(Spanned::span),
            &[K::Direct, K::Classic],
        ),
        (
            "visibility_samples",
            r.visibility_samples.as_ref().map(Spanned::span),
            &[K::Direct, K::Classic],
        ),
        (
            "tolerance",
            r.tolerance.as_ref().map(Spanned::span),
            &[K::Classic],
        ),
        ("spp", r.spp.as_ref().map(Spanned::span), &[K::PathTracer]),
        ("seed", r.seed.as_ref().map(Spanned::span), &[K::PathTracer]),
        ("path", r.path.as_ref().map(Spanned::span), &[K::Stored]),
        ("image", r.image.as_ref().map(Spanned::span), &[K::Stored]),
    ];
    for (key, at, kinds) in given {
        if let (Some(at), false) = (at, kinds.contains(&kind)) {
            let takes: Vec<String> = kinds.iter().map(|k| k.to_string()).collect();
            return Err(src.err(
                &at,
                &format!("reference.{key}"),
                format!(
                    "`{key}` applies only to kind {}, not {}",
                    takes.join(" and "),
                    kind
                ),
            ));
        }
    }
    let max_edge = match r.max_edge {
        Some(e) if !(e.get_ref().is_finite() && *e.get_ref() > 0.0) => {
            return Err(src.err(&e.span(), "reference.max_edge", "must be a positive number"));
        }
        e => e.map(Spanned::into_inner),
    };
    let visibility_samples = match r.visibility_samples {
        Some(v) if *v.get_ref() > 64 => {
            return Err(src.err(
                &v.span(),
                "reference.visibility_samples",
                "visibility_samples must lie in [0, 64]",
            ));
        }
        v => v.map_or(1, Spanned::into_inner),
    };
    let spec = match kind {
        K::None => ReferenceSpec::None,
        K::Direct => ReferenceSpec::Direct {
            max_edge,
            visibility_samples,
        },
        K::Classic => ReferenceSpec::Classic {
            max_edge,
            tolerance: match r.tolerance {
                Some(t) if !(*t.get_ref() > 0.0 && *t.get_ref() < 1.0) => {
                    return Err(src.err(
                        &t.span(),
                        "reference.tolerance",
                        "tolerance must lie in (0, 1)",
                    ));
                }
                t => t.map_or(1e-9, Spanned::into_inner),
            },
            visibility_samples,
        },
        K::PathTracer => ReferenceSpec::PathTracer {
            spp: match r.spp {
                Some(s) if *s.get_ref() == 0 => {
                    return Err(src.err(&s.span(), "reference.spp", "spp must be at least 1"));
                }
                s => s.map_or(65536, Spanned::into_inner),
            },
            seed: r.seed.map_or(0, Spanned::into_inner),
        },
        K::ClosedForm => ReferenceSpec::ClosedForm,
        K::Stored => {
            let patterns = StoredPatterns {
                path: r.path.map(|p| PathText::new(p, "reference.path".into())),
                image: r.image.map(|p| PathText::new(p, "reference.image".into())),
            };
            let spec = ReferenceSpec::Stored {
                path: patterns.path.as_ref().map(|p| p.text.clone()),
                image: patterns.image.as_ref().map(|p| p.text.clone()),
            };
            return Ok((spec, span, Some(patterns)));
        }
    };
    Ok((spec, span, None))
}

fn read_plot(
    src: &Src,
    i: usize,
    f: PlotFile,
    methods: &[MethodSpec],
    scenes: &[&str],
) -> Result<PlotSpec, ExperimentError> {
    let key = |k: &str| format!("plot[{i}].{k}");
    let table = f.table;
    // Numeric parameters may be axes; any parameter may split series.
    let mut params: Vec<&str> = Vec::new();
    let mut series_params: Vec<&str> = Vec::new();
    for m in methods {
        for name in m.sweep.iter().map(|s| &s.0).chain(m.fixed.keys()) {
            let numeric = m
                .fixed
                .get(name)
                .or_else(|| m.sweep.iter().find(|s| s.0 == *name).map(|s| &s.1[0]))
                .is_some_and(|v| v.as_real().is_some());
            if numeric && !params.contains(&name.as_str()) {
                params.push(name.as_str());
            }
            if !series_params.contains(&name.as_str()) {
                series_params.push(name.as_str());
            }
        }
    }
    let column = |c: &Spanned<String>, k: &str| -> Result<String, ExperimentError> {
        let name = c.get_ref().as_str();
        let ok = match table {
            PlotTable::Runs => RUN_COLUMNS.contains(&name) || params.contains(&name),
            PlotTable::History => HISTORY_COLUMNS.contains(&name),
        };
        if ok {
            return Ok(name.to_string());
        }
        let choices: Vec<&str> = match table {
            PlotTable::Runs => RUN_COLUMNS.iter().chain(params.iter()).copied().collect(),
            PlotTable::History => HISTORY_COLUMNS.to_vec(),
        };
        Err(src.err(
            &c.span(),
            &key(k),
            format!(
                "unknown column `{name}`; expected one of: {}",
                choices.join(", ")
            ),
        ))
    };
    let x = match f.x.get_ref().as_str() {
        // One category per scene, in spec order.
        "scene" if table == PlotTable::Runs => "scene".to_string(),
        _ => column(&f.x, "x")?,
    };
    let y = column(&f.y, "y")?;
    let series = match f.series {
        Some(s) if table == PlotTable::History => {
            return Err(src.err(
                &s.span(),
                &key("series"),
                "history charts draw one series per cell; remove series",
            ));
        }
        Some(s) => {
            let name = s.get_ref().as_str();
            if name != "method" && name != "scene" && !series_params.contains(&name) {
                return Err(src.err(
                    &s.span(),
                    &key("series"),
                    format!(
                        "unknown series column `{name}`; expected method, scene or a parameter"
                    ),
                ));
            }
            name.to_string()
        }
        None => "method".to_string(),
    };
    let mut plot_methods = Vec::new();
    for (j, m) in f.methods.into_iter().flatten().enumerate() {
        if !methods.iter().any(|o| o.name == *m.get_ref()) {
            return Err(src.err(
                &m.span(),
                &format!("plot[{i}].methods[{j}]"),
                format!("no method is named `{}`", m.get_ref()),
            ));
        }
        plot_methods.push(m.into_inner());
    }
    let mut plot_scenes = Vec::new();
    for (j, s) in f.scenes.into_iter().flatten().enumerate() {
        if !scenes.contains(&s.get_ref().as_str()) {
            return Err(src.err(
                &s.span(),
                &format!("plot[{i}].scenes[{j}]"),
                format!("no scene is named `{}`", s.get_ref()),
            ));
        }
        plot_scenes.push(s.into_inner());
    }
    let mut filter = BTreeMap::new();
    if let Some(table) = f.filter {
        let span = table.span();
        for (name, value) in table.into_inner() {
            let at = format!("plot[{i}].filter.{name}");
            if !series_params.contains(&name.as_str()) {
                return Err(src.err(
                    &span,
                    &at,
                    format!(
                        "unknown parameter `{name}`; expected one of: {}",
                        series_params.join(", ")
                    ),
                ));
            }
            let Some(values) = filter_values(&value) else {
                return Err(src.err(
                    &span,
                    &at,
                    "expected a value or an array of values (numbers, names or booleans)",
                ));
            };
            for v in &values {
                // A value no method takes would leave the chart empty.
                let taken = methods.iter().any(|m| {
                    m.fixed
                        .get(&name)
                        .into_iter()
                        .chain(
                            m.sweep
                                .iter()
                                .filter(|s| s.0 == name)
                                .flat_map(|s| s.1.iter()),
                        )
                        .any(|w| w.same(v))
                });
                if !taken {
                    return Err(src.err(
                        &span,
                        &at,
                        format!("no method takes {name} = {}", v.canonical()),
                    ));
                }
            }
            filter.insert(name, values);
        }
    }
    let facet = match f.facet {
        Some(c) if c.get_ref() == "scene" && x == "scene" => {
            return Err(src.err(
                &c.span(),
                &key("facet"),
                "x is already one category per scene; facet by a parameter, or remove facet",
            ));
        }
        Some(c) if c.get_ref() == "scene" || series_params.contains(&c.get_ref().as_str()) => {
            Some(c.into_inner())
        }
        Some(c) => {
            return Err(src.err(
                &c.span(),
                &key("facet"),
                format!(
                    "unknown facet column `{}`; expected scene or a parameter",
                    c.get_ref()
                ),
            ));
        }
        None => None,
    };
    let mut guides = Vec::new();
    for (j, g) in f.guides.into_iter().flatten().enumerate() {
        let at = key(&format!("guides[{j}]"));
        if table != PlotTable::Runs || x == "scene" {
            return Err(src.err(
                &g.span(),
                &at,
                "guides need a runs chart with a numeric x; remove guides",
            ));
        }
        match Guide::from_name(g.get_ref()) {
            Some(guide) => guides.push(guide),
            None => {
                return Err(src.err(
                    &g.span(),
                    &at,
                    format!(
                        "unknown guide `{}`; expected \"n\" or \"n log n\"",
                        g.get_ref()
                    ),
                ));
            }
        }
    }
    let name = f.name.into_inner();
    Ok(PlotSpec {
        title: f.title.unwrap_or_else(|| name.replace('_', " ")),
        name,
        table,
        // Categories, and single-run timings (whose order jumps around the
        // sweep), are points without joining lines unless asked.
        points: f
            .points
            .unwrap_or(x == "scene" || (table == PlotTable::Runs && x.starts_with(TIMING_PREFIX))),
        x,
        y,
        series,
        methods: plot_methods,
        scenes: plot_scenes,
        filter,
        facet,
        log_x: f.log_x,
        log_y: f.log_y,
        x_label: f.x_label,
        y_label: f.y_label,
        guides,
    })
}
