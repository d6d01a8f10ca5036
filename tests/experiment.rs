//! Experiments: a spec runs end to end; shards merge into the unsharded tables;
//! a killed run resumes to the same tables; malformed specs are refused with the
//! file, line and key named before anything runs.

use radiosity::experiment::ExperimentError;
use radiosity::experiment::runner::{self, RunOptions, Shard};
use radiosity::experiment::spec::Spec;
use radiosity::experiment::table::TIMING_PREFIX;
use std::path::{Path, PathBuf};

/// A small grid: classical solvers on the furnace (closed form L = Le/(1 − ρ))
/// and the exact form-factor kernel against Howell's closed forms, 7 cells.
const SMALL: &str = r#"
name = "small"
description = "solvers on the furnace, a kernel on the closed forms"

[defaults]
tolerance = 1e-9
max_edge = 0.25

[[scene]]
name = "furnace"
preset = "furnace"
params = { reflectance = 0.5, emission = 1.0 }

[reference]
kind = "closed-form"

[[method]]
name = "jacobi"
kind = "jacobi"

[[method]]
name = "sor"
kind = "sor"
sweep.omega = [1.0, 1.2, 1.4]

[[method]]
name = "exact"
kind = "form-factor"
kernel = "exact"
sweep.samples = { from = 1, to = 16, steps = 3, scale = "log" }

[[plot]]
name = "residual_vs_iteration"
table = "history"
x = "iteration"
y = "residual"
log_y = true

[[plot]]
name = "iterations_vs_omega"
x = "omega"
y = "iterations"
methods = ["sor"]

[[plot]]
name = "error_vs_samples"
x = "samples"
y = "error"
log_x = true
log_y = true
"#;

/// The number of cells of [`SMALL`]: 1 Jacobi + 3 ω + 3 sample counts.
const SMALL_CELLS: usize = 7;

fn write_spec(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run_into(spec: &Spec, out: &Path, shard: Option<Shard>, max_cells: Option<usize>, resume: bool) {
    let opts = RunOptions {
        out: out.to_path_buf(),
        resume,
        shard,
        max_cells,
    };
    runner::run(spec, &opts, &mut |_| {}).unwrap();
}

/// A CSV table with its timing columns (names starting with `seconds`) removed:
/// the part of a table that must be equal between runs.
fn deterministic_columns(path: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| !header[i].starts_with(TIMING_PREFIX))
        .collect();
    let mut rows = vec![keep.iter().map(|&i| header[i].clone()).collect::<Vec<_>>()];
    for rec in r.records() {
        let rec = rec.unwrap();
        rows.push(keep.iter().map(|&i| rec[i].to_string()).collect());
    }
    rows
}

fn assert_same_tables(a: &Path, b: &Path) {
    for table in ["runs.csv", "history.csv"] {
        let (ta, tb) = (
            deterministic_columns(&a.join(table)),
            deterministic_columns(&b.join(table)),
        );
        assert_eq!(
            ta.len(),
            tb.len(),
            "{table}: row counts differ between {a:?} and {b:?}"
        );
        for (i, (ra, rb)) in ta.iter().zip(&tb).enumerate() {
            assert_eq!(ra, rb, "{table}: row {i} differs between {a:?} and {b:?}");
        }
    }
}

/// The rows of a CSV file as maps from column name to value.
fn rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            header
                .iter()
                .cloned()
                .zip(rec.iter().map(String::from))
                .collect()
        })
        .collect()
}

/// What an SVG chart shows: its size, its text elements in order and, per
/// colour of filled circle markers in order of first appearance, how many.
struct SvgChart {
    size: (u32, u32),
    texts: Vec<String>,
    markers: Vec<([u8; 3], usize)>,
}

/// Reads `svg` (plotters' output: one element per line) into an [`SvgChart`].
fn svg_chart(svg: &str) -> SvgChart {
    assert!(
        svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
        "not an SVG document"
    );
    let attr = |tag: &str, name: &str| -> Option<String> {
        let key = format!(" {name}=\"");
        let start = tag.find(&key)? + key.len();
        Some(tag[start..].split('"').next()?.to_string())
    };
    let root = &svg[..svg.find('>').unwrap()];
    let dim = |name| {
        attr(root, name)
            .and_then(|v| v.parse().ok())
            .expect("width and height")
    };
    let mut texts = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find("<text") {
        let after = &rest[i..];
        let open = after.find('>').unwrap() + 1;
        let close = after.find("</text>").expect("closed <text>");
        texts.push(after[open..close].trim().to_string());
        rest = &after[close..];
    }
    let mut markers: Vec<([u8; 3], usize)> = Vec::new();
    for tag in svg.split('<').filter(|t| t.starts_with("circle ")) {
        let fill = attr(tag, "fill").expect("a filled marker");
        let hex = fill.strip_prefix('#').expect("#RRGGBB");
        let c = [0, 2, 4].map(|k| u8::from_str_radix(&hex[k..k + 2], 16).unwrap());
        match markers.iter_mut().find(|m| m.0 == c) {
            Some(m) => m.1 += 1,
            None => markers.push((c, 1)),
        }
    }
    SvgChart {
        size: (dim("width"), dim("height")),
        texts,
        markers,
    }
}

#[test]
fn small_spec_runs_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let spec_path = write_spec(dir.path(), "small.toml", SMALL);
    let spec = Spec::load(&spec_path, false).unwrap();
    assert_eq!(spec.cells().len(), SMALL_CELLS);
    let out = dir.path().join("out");
    run_into(&spec, &out, None, None, false);

    let header = csv::Reader::from_path(out.join("runs.csv"))
        .unwrap()
        .headers()
        .unwrap()
        .clone();
    for col in [
        "index",
        "id",
        "scene",
        "method",
        "kind",
        "omega",
        "samples",
        "status",
        "elements",
        "leaves",
        "links",
        "memory_bytes",
        "form_factor_evals",
        "rays",
        "iterations",
        "converged",
        "final_residual",
        "error",
        "max_relative_error",
        "iterations_to_target",
        "seconds_to_target",
        "seconds_setup",
        "seconds_refine",
        "seconds_solve",
        "seconds_total",
    ] {
        assert!(
            header.iter().any(|c| c == col),
            "runs.csv lacks column {col}: {header:?}"
        );
    }
    let runs = rows(&out.join("runs.csv"));
    assert_eq!(runs.len(), SMALL_CELLS, "one row per cell");
    let history = csv::Reader::from_path(out.join("history.csv"))
        .unwrap()
        .headers()
        .unwrap()
        .clone();
    assert_eq!(
        history.iter().collect::<Vec<_>>(),
        [
            "index",
            "id",
            "scene",
            "method",
            "iteration",
            "sweeps",
            "seconds",
            "residual",
            "error",
            "unshot"
        ]
    );
    let hist = rows(&out.join("history.csv"));
    let num = |r: &std::collections::HashMap<String, String>, k: &str| -> f64 {
        r[k].parse()
            .unwrap_or_else(|_| panic!("{k} = {:?} in {r:?}", r[k]))
    };

    // Physics: the furnace's closed form L = Le/(1 − ρ) = 2. The exact kernel
    // from element centres covers each hemisphere with the other five faces, so
    // only the iteration error (tolerance 1e-9) remains: 1e-6 is loose by 10³.
    for r in runs.iter().filter(|r| r["kind"] != "form-factor") {
        assert_eq!(r["status"], "ok", "{r:?}");
        assert_eq!(r["converged"], "true", "{r:?}");
        assert!(num(r, "error") < 1e-6, "furnace error {r:?}");
        assert!(num(r, "final_residual") <= 1e-9, "{r:?}");
        assert_eq!(
            r["elements"], "96",
            "6 faces × 4 × 4 elements at max_edge 0.25"
        );
        // Every cell's history is in history.csv, ending at its final residual.
        let last = hist
            .iter()
            .rfind(|h| h["id"] == r["id"])
            .expect("history rows");
        assert_eq!(last["residual"], r["final_residual"]);
    }
    // Gauss-Seidel (SOR at ω = 1) needs no more sweeps than Jacobi.
    let iters = |m: &str, w: &str| {
        runs.iter()
            .find(|r| r["method"] == m && r["omega"] == w)
            .map(|r| num(r, "iterations"))
            .unwrap()
    };
    assert!(iters("sor", "1.0") <= iters("jacobi", ""), "GS vs Jacobi");
    // The exact kernel's error falls as the receiver is sampled more finely
    // (midpoint rule, O(h²)): from 1 to 16 points per side, by well over 10×.
    let ff: Vec<f64> = runs
        .iter()
        .filter(|r| r["kind"] == "form-factor")
        .map(|r| num(r, "error"))
        .collect();
    assert_eq!(ff.len(), 3);
    assert!(ff[2] < ff[0] / 10.0, "exact kernel errors {ff:?}");

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for field in [
        "name",
        "cells",
        "methods",
        "runs",
        "plots",
        "references",
        "error_target",
        "fastest_to_target",
    ] {
        assert!(summary.get(field).is_some(), "summary.json lacks {field}");
    }
    assert_eq!(summary["cells"]["done"], SMALL_CELLS);
    assert_eq!(summary["methods"][1]["name"], "sor");
    assert!(
        summary["methods"][1]["best_omega"]["omega"].is_number(),
        "{}",
        summary["methods"][1]
    );
    assert_eq!(summary["references"][0]["scene"], "furnace");
    assert_eq!(summary["runs"].as_array().unwrap().len(), SMALL_CELLS);
    // Each plot, in both formats: the SVG names its title, both axes and one
    // legend entry per series, and marks every data point (series of up to
    // 40 points get a marker each) in its series' colour; the PNG is the same
    // chart: the SVG's size, and every series colour drawn.
    let history_points = |method: &str, omega: &str| {
        let id = &runs
            .iter()
            .find(|r| r["method"] == method && r["omega"] == omega)
            .unwrap()["id"];
        hist.iter().filter(|h| &h["id"] == id).count()
    };
    let residual_points = vec![
        ("jacobi", history_points("jacobi", "")),
        ("sor ω=1.0", history_points("sor", "1.0")),
        ("sor ω=1.2", history_points("sor", "1.2")),
        ("sor ω=1.4", history_points("sor", "1.4")),
    ];
    for (plot, title, x_axis, y_axis, series) in [
        (
            "residual_vs_iteration",
            "residual vs iteration",
            "iteration",
            "residual",
            residual_points,
        ),
        (
            "iterations_vs_omega",
            "iterations vs omega",
            "ω",
            "iterations",
            vec![("sor", 3)],
        ),
        (
            "error_vs_samples",
            "error vs samples",
            "samples",
            "error",
            vec![("exact", 3)],
        ),
    ] {
        let dir = out.join("plots");
        let svg = std::fs::read_to_string(dir.join(format!("{plot}.svg"))).unwrap();
        let chart = svg_chart(&svg);
        assert_eq!(
            chart.texts.first().map(String::as_str),
            Some(title),
            "{plot}: {:?}",
            chart.texts
        );
        // After the title, plotters writes the y axis's label, then the x axis's.
        assert!(
            chart.texts.len() > 3
                && chart.texts[1].contains(y_axis)
                && chart.texts[2].contains(x_axis),
            "{plot}: axis labels with {y_axis:?} and {x_axis:?}: {:?}",
            chart.texts
        );
        let labels: Vec<&str> = series.iter().map(|s| s.0).collect();
        let legend: Vec<&str> = chart.texts[chart.texts.len() - labels.len()..]
            .iter()
            .map(String::as_str)
            .collect();
        assert_eq!(legend, labels, "{plot}: legend");
        let counts: Vec<usize> = series.iter().map(|s| s.1).collect();
        assert_eq!(
            chart.markers.iter().map(|m| m.1).collect::<Vec<_>>(),
            counts,
            "{plot}: markers per series colour {:?}",
            chart.markers
        );
        let png = image::open(dir.join(format!("{plot}.png")))
            .unwrap_or_else(|e| panic!("{plot}.png: {e}"))
            .to_rgb8();
        assert_eq!(png.dimensions(), chart.size, "{plot}: PNG and SVG sizes");
        for (colour, _) in &chart.markers {
            let drawn = png.pixels().filter(|p| p.0 == *colour).count();
            assert!(drawn > 0, "{plot}.png: series colour {colour:?} not drawn");
        }
    }
}

#[test]
fn merge_of_three_shards_equals_unsharded_run() {
    let dir = tempfile::tempdir().unwrap();
    let spec = Spec::parse(SMALL, &dir.path().join("small.toml"), false).unwrap();
    let whole = dir.path().join("whole");
    run_into(&spec, &whole, None, None, false);
    let shards: Vec<PathBuf> = (1..=3)
        .map(|k| {
            let d = dir.path().join(format!("shard{k}"));
            run_into(
                &spec,
                &d,
                Some(Shard {
                    number: k,
                    count: 3,
                }),
                None,
                false,
            );
            d
        })
        .collect();
    // Each shard holds only its own cells: 7 cells over 3 shards, 3 + 2 + 2.
    for (d, n) in shards.iter().zip([3, 2, 2]) {
        let rows = deterministic_columns(&d.join("runs.csv"));
        assert_eq!(rows.len(), 1 + n, "{d:?}");
    }
    let merged = dir.path().join("merged");
    let outcome = runner::merge(&shards, &merged).unwrap();
    assert!(outcome.missing.is_empty(), "{:?}", outcome.missing);
    assert_same_tables(&whole, &merged);
    assert!(merged.join("plots/residual_vs_iteration.svg").is_file());

    // Shards of different specs are refused.
    let other = Spec::parse(
        &SMALL.replace("[2, 4, 8, 16]", "[2, 4]"),
        Path::new("o.toml"),
        false,
    )
    .unwrap();
    let odd = dir.path().join("odd");
    run_into(&other, &odd, None, None, false);
    let err = runner::merge(&[shards[0].clone(), odd], &dir.path().join("m2")).unwrap_err();
    assert!(matches!(err, ExperimentError::Usage(_)), "{err}");
}

#[test]
fn resume_after_a_kill_gives_the_same_tables() {
    let dir = tempfile::tempdir().unwrap();
    let spec = Spec::parse(SMALL, &dir.path().join("small.toml"), false).unwrap();
    let whole = dir.path().join("whole");
    run_into(&spec, &whole, None, None, false);

    // Killed after 3 cells, with a temporary file the kill left behind.
    let part = dir.path().join("part");
    run_into(&spec, &part, None, Some(3), false);
    let done = std::fs::read_dir(part.join("cells")).unwrap().count();
    assert_eq!(done, 3);
    std::fs::write(part.join("cells/.deadbeef.json.tmp999"), b"{ half").unwrap();

    // Without --resume an occupied folder is refused, and nothing is lost.
    let opts = RunOptions::new(part.clone());
    let err = runner::run(&spec, &opts, &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("--resume"), "{err}");

    let opts = RunOptions {
        resume: true,
        ..RunOptions::new(part.clone())
    };
    let outcome = runner::run(&spec, &opts, &mut |_| {}).unwrap();
    assert_eq!((outcome.ran, outcome.skipped), (SMALL_CELLS - 3, 3));
    assert_same_tables(&whole, &part);

    // A lost cell file (deleted) is rerun; the tables stay the same.
    let first = std::fs::read_dir(part.join("cells"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "json"))
        .unwrap();
    std::fs::remove_file(&first).unwrap();
    let outcome = runner::run(&spec, &opts, &mut |_| {}).unwrap();
    assert_eq!((outcome.ran, outcome.skipped), (1, SMALL_CELLS - 1));
    assert_same_tables(&whole, &part);
}

/// 1-based line of the first line of `text` containing `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    1 + text.lines().position(|l| l.contains(needle)).unwrap()
}

/// Parses `text` and returns the (line, key, message) of its spec error.
fn refused(text: &str, file: &Path) -> (usize, String, String) {
    match Spec::parse(text, file, false) {
        Err(ExperimentError::Spec {
            path,
            line,
            key,
            message,
        }) => {
            assert_eq!(path, file);
            (line, key, message)
        }
        Err(other) => panic!("expected a spec error, got {other}"),
        Ok(_) => panic!("accepted a malformed spec:\n{text}"),
    }
}

#[test]
fn malformed_specs_are_refused_with_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.toml");
    let base = "[[method]]\nname = \"m\"\nkind = \"form-factor\"\n";

    // Unknown key at the top level (line 1) and inside a method (line 4).
    let (line, key, msg) = refused(&format!("colour = 1\n{base}"), &file);
    assert_eq!((line, key.as_str()), (1, "colour"), "{msg}");
    let (line, key, msg) = refused(&format!("{base}kernl = \"exact\"\n"), &file);
    assert_eq!((line, key.as_str()), (4, "method[0].kernl"), "{msg}");
    assert!(msg.contains("unknown"), "{msg}");

    // Unknown method kind (line 3).
    let (line, key, msg) = refused("[[method]]\nname = \"m\"\nkind = \"multigrid\"\n", &file);
    assert_eq!((line, key.as_str()), (3, "method[0].kind"), "{msg}");
    assert!(
        msg.contains("multigrid") && msg.contains("form-factor"),
        "{msg}"
    );

    // Unknown value of a choice parameter.
    let (line, key, msg) = refused(&format!("{base}kernel = \"magic\"\n"), &file);
    assert_eq!((line, key.as_str()), (4, "method[0].kernel"), "{msg}");

    // Empty sweeps: an empty list, and a range of zero steps.
    let (line, key, msg) = refused(&format!("{base}sweep.samples = []\n"), &file);
    assert_eq!(
        (line, key.as_str()),
        (4, "method[0].sweep.samples"),
        "{msg}"
    );
    assert!(msg.contains("empty sweep"), "{msg}");
    let (line, _, msg) = refused(
        &format!("{base}\n[method.sweep]\nsamples = {{ from = 2, to = 8, steps = 0 }}\n"),
        &file,
    );
    assert_eq!(line, 6, "{msg}");
    assert!(msg.contains("empty sweep"), "{msg}");

    // A value out of range (the sweep's end, on its own line).
    let (line, key, msg) = refused(&format!("{base}sweep.samples = [4, 0]\n"), &file);
    assert_eq!(
        (line, key.as_str()),
        (4, "method[0].sweep.samples[1]"),
        "{msg}"
    );

    // ω out of (0, 2), as a value and as a sweep's end.
    let sor =
        "[[scene]]\nname = \"f\"\npreset = \"furnace\"\n[[method]]\nname = \"s\"\nkind = \"sor\"\n";
    let (line, key, msg) = refused(&format!("{sor}omega = 2.0\n"), &file);
    assert_eq!((line, key.as_str()), (7, "method[0].omega"), "{msg}");
    assert!(msg.contains("(0, 2)"), "{msg}");
    let (line, key, msg) = refused(
        &format!("{sor}[method.sweep.omega]\nfrom = 1.0\nto = 2.5\nsteps = 4\n"),
        &file,
    );
    assert_eq!(
        (line, key.as_str()),
        (9, "method[0].sweep.omega.to"),
        "{msg}"
    );
    // ω for a method that does not relax.
    let jacobi = sor.replace("kind = \"sor\"", "kind = \"jacobi\"");
    let (line, key, _) = refused(&format!("{jacobi}omega = 1.5\n"), &file);
    assert_eq!((line, key.as_str()), (7, "method[0].omega"));
    // A preset parameter the preset does not have.
    let (line, key, msg) = refused(
        "[[scene]]\nname = \"f\"\npreset = \"furnace\"\nparams = { rho = 0.5 }\n[[method]]\nname = \"s\"\nkind = \"sor\"\n",
        &file,
    );
    assert_eq!((line, key.as_str()), (4, "scene[0].params.rho"), "{msg}");
    assert!(msg.contains("rho"), "{msg}");

    // A missing OBJ file, named with its path.
    let text = "[[scene]]\nname = \"room\"\nobj = \"no/such/room.obj\"\n[[method]]\nname = \"m\"\nkind = \"form-factor\"\n";
    let (line, key, msg) = refused(text, &file);
    assert_eq!((line, key.as_str()), (3, "scene[0].obj"), "{msg}");
    assert!(
        msg.contains("room.obj") && msg.contains("not found"),
        "{msg}"
    );

    // A TOML syntax error names its line too.
    let (line, _, _) = refused(&format!("{base}samples = [1,\n"), &file);
    assert!(line >= 4, "syntax error at line {line}");

    // The message reads file:line: `key`: message.
    let err = Spec::parse("[[method]]\nname = \"m\"\nkind = \"nope\"\n", &file, false).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("bad.toml:3: `method[0].kind`"), "{text}");
}

#[test]
fn a_malformed_spec_runs_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("{SMALL}\n[[plot]]\nname = \"p\"\nx = \"samples\"\ny = \"colour\"\n");
    let line = line_of(&text, "y = \"colour\"");
    let spec = write_spec(dir.path(), "bad.toml", &text);
    let out = dir.path().join("out");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_radiosity"))
        .args(["experiment"])
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!status.status.success());
    let stderr = String::from_utf8_lossy(&status.stderr);
    let expected = format!("bad.toml:{line}: `plot[3].y`");
    assert!(stderr.contains(&expected), "{expected} in {stderr}");
    assert!(!out.exists(), "the refused spec must not start any cell");
}

#[test]
fn quick_overrides_merge_by_method_name() {
    let text = format!(
        "{SMALL}\n[quick]\nmethod.exact.sweep.samples = [2]\nmethod.sor.sweep.omega = [1.5]\ndefaults.max_edge = 0.5\n"
    );
    let full = Spec::parse(&text, Path::new("q.toml"), false).unwrap();
    let quick = Spec::parse(&text, Path::new("q.toml"), true).unwrap();
    assert_eq!(full.cells().len(), SMALL_CELLS);
    assert_eq!(quick.cells().len(), 1 + 1 + 1);
    assert!(quick.quick && !full.quick);
    assert_eq!(quick.methods[0].fixed["max_edge"].canonical(), "0.5");
    let bad = format!("{SMALL}\n[quick]\nmethod.nosuch.kernel = \"exact\"\n");
    let (line, key, _) = refused(&bad, Path::new("q.toml"));
    let expected = line_of(&bad, "method.nosuch");
    assert_eq!((line, key.as_str()), (expected, "quick.method.nosuch"));
}

#[test]
fn cell_ids_are_stable_when_the_grid_grows() {
    let spec = Spec::parse(SMALL, Path::new("s.toml"), false).unwrap();
    let grown = SMALL.replace("[1.0, 1.2, 1.4]", "[1.0, 1.2, 1.3, 1.4]");
    let bigger = Spec::parse(&grown, Path::new("s.toml"), false).unwrap();
    let ids: Vec<String> = spec.cells().into_iter().map(|c| c.id).collect();
    let new_ids: Vec<String> = bigger.cells().into_iter().map(|c| c.id).collect();
    assert_eq!(new_ids.len(), ids.len() + 1);
    // Every old cell keeps its id (so --resume reuses it); ids are distinct.
    for id in &ids {
        assert!(new_ids.contains(id), "{id} lost from {new_ids:?}");
    }
    let mut unique = new_ids.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), new_ids.len(), "{new_ids:?}");
    // Grid order: scene, method, then sweeps; the indices count from 0.
    let cells = bigger.cells();
    assert!(cells.iter().enumerate().all(|(i, c)| c.index == i));
    let methods: Vec<usize> = cells.iter().map(|c| c.method).collect();
    assert_eq!(methods, [0, 1, 1, 1, 1, 2, 2, 2]);
}

/// The Cornell box solved directly with `max_edge` (what a `direct` cell with
/// that `max_edge` computes) and rendered from its camera at 64 × 64, as the
/// experiment renders a cell's solution.
fn cornell_direct(
    max_edge: f64,
) -> (
    radiosity::scene::Scene,
    Vec<radiosity::solution::SurfaceRadiance>,
    radiosity::render::HdrImage,
) {
    use radiosity::classic::{self, ClassicConfig, DenseMethod};
    use radiosity::mesh::{self, MeshOptions};
    use radiosity::render::{MeshRenderer, PinholeCamera, RenderOptions};
    let scene = radiosity::scene::presets::cornell();
    let config = ClassicConfig {
        max_edge: Some(max_edge),
        method: DenseMethod::Direct,
        ..ClassicConfig::default()
    };
    let run = classic::run(&scene, &config).unwrap();
    let surfaces = run.solution.surface_radiance(&scene);
    let mesh = mesh::build(&scene, &run.solution, &MeshOptions::default()).unwrap();
    let camera = PinholeCamera::new(&scene.camera.unwrap(), 64, 64).unwrap();
    let image = MeshRenderer::new(&mesh)
        .render(&camera, &RenderOptions::default())
        .image;
    (scene, surfaces, image)
}

/// Writes a stored reference (run record, image, standard-error image) into `dir`.
fn write_stored(
    dir: &Path,
    surfaces: Vec<radiosity::solution::SurfaceRadiance>,
    image: &radiosity::render::HdrImage,
) {
    use radiosity::render::ToneMap;
    let record = radiosity::output::RunRecord {
        scene: "cornell".into(),
        method: "test".into(),
        params: Default::default(),
        stats: Default::default(),
        surfaces,
        history: Vec::new(),
    };
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(
        dir.join("mitsuba.json"),
        serde_json::to_vec_pretty(&record).unwrap(),
    )
    .unwrap();
    image
        .save(&dir.join("mitsuba.exr"), &ToneMap::default())
        .unwrap();
    let mut stderr = image.clone();
    for p in &mut stderr.pixels {
        *p *= 0.01;
    }
    stderr
        .save(&dir.join("mitsuba_stderr.exr"), &ToneMap::default())
        .unwrap();
}

#[test]
fn stored_references_give_surface_and_image_errors() {
    use radiosity::math::Rgb;
    let dir = tempfile::tempdir().unwrap();
    let (scene, surfaces, image) = cornell_direct(150.0);
    let emitter = |name: &str| {
        let s = scene.surfaces.iter().position(|s| s.name == name).unwrap();
        scene
            .patches
            .iter()
            .enumerate()
            .any(|(i, p)| p.surface as usize == s && scene.material_of(i).is_emitter())
    };
    // `exact`: the direct solve itself, but the emitter 100× too bright (left out).
    let exact: Vec<_> = surfaces
        .iter()
        .map(|s| radiosity::solution::SurfaceRadiance {
            radiance: if emitter(&s.name) {
                s.radiance * 100.0
            } else {
                s.radiance
            },
            stderr: Some(Rgb::splat(1e-4)),
            ..s.clone()
        })
        .rev() // matched by name, not by order
        .collect();
    write_stored(&dir.path().join("exact/reference"), exact, &image);
    // `dim`: everything 1/1.1 of the solve, so the solve is 10 % too bright everywhere.
    let dim: Vec<_> = surfaces
        .iter()
        .map(|s| radiosity::solution::SurfaceRadiance {
            radiance: s.radiance / 1.1,
            ..s.clone()
        })
        .collect();
    let mut dim_image = image.clone();
    for p in &mut dim_image.pixels {
        *p *= 1.0 / 1.1;
    }
    write_stored(&dir.path().join("dim/reference"), dim, &dim_image);

    let text = r#"
[[scene]]
name = "exact"
preset = "cornell"
[[scene]]
name = "dim"
preset = "cornell"
[reference]
kind = "stored"
path = "{scene}/reference/mitsuba.json"
[[method]]
name = "direct"
kind = "direct"
max_edge = 150.0
[[plot]]
name = "error_per_scene"
x = "scene"
y = "image_error"
"#;
    let spec_path = write_spec(dir.path(), "stored.toml", text);
    let spec = Spec::load(&spec_path, false).unwrap();
    let out = dir.path().join("out");
    run_into(&spec, &out, None, None, false);
    let runs = rows(&out.join("runs.csv"));
    let num = |r: &std::collections::HashMap<String, String>, k: &str| -> f64 {
        r[k].parse()
            .unwrap_or_else(|_| panic!("{k} = {:?} in {r:?}", r[k]))
    };
    let (exact, dim) = (&runs[0], &runs[1]);
    for r in [exact, dim] {
        assert_eq!(r["status"], "ok", "{r:?}");
    }
    // Against itself: every error vanishes (the image to f32 rounding in the EXR).
    for col in ["error", "worst_surface_error", "big_surface_error"] {
        assert!(num(exact, col) < 1e-12, "{col} {exact:?}");
    }
    assert!(num(exact, "image_error") < 1e-6, "{exact:?}");
    // 10 % too bright everywhere: each error is 0.1.
    for col in [
        "error",
        "worst_surface_error",
        "big_surface_error",
        "image_error",
    ] {
        assert!((num(dim, col) - 0.1).abs() < 1e-6, "{col} {dim:?}");
    }
    assert!(!dim["worst_surface"].is_empty());
    assert!(!emitter(&dim["worst_surface"]), "emitters are left out");

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let reference = &summary["references"][0];
    assert!(reference["noise"].as_f64().unwrap() > 0.0, "{reference}");
    // Standard errors 1 % of each pixel: a 4 × 4 bin mean's is √(Σ σ²) / 16,
    // 1 % / 4 of the mean on a uniform bin and more on others (Cauchy-Schwarz),
    // and never more than 1 % of it (√(Σ σ²) ≤ Σ σ).
    let image_noise = reference["image_noise"].as_f64().unwrap();
    assert!(
        (0.0025 - 1e-9..0.01).contains(&image_noise),
        "{image_noise}"
    );
    assert!(summary["runs"][1]["image_error"].is_number());
    assert!(out.join("plots/error_per_scene.svg").is_file());

    // Refused before anything runs: a missing file, and surfaces that do not match.
    let file = dir.path().join("stored.toml");
    let missing = text.replace("{scene}/reference", "{scene}/nowhere");
    let (line, key, msg) = refused(&missing, &file);
    assert_eq!(
        (line, key.as_str()),
        (line_of(&missing, "path = "), "reference.path")
    );
    assert!(msg.contains("not found") && msg.contains("exact"), "{msg}");
    let wrong = text.replace(
        "preset = \"cornell\"\n[[scene]]",
        "preset = \"furnace\"\n[[scene]]",
    );
    let (_, key, msg) = refused(&wrong, &file);
    assert_eq!(key, "reference.path");
    assert!(
        msg.contains("do not match") && msg.contains("missing from the reference"),
        "{msg}"
    );
    // A scene's own reference file needs kind = "stored".
    let own = "[[scene]]\nname = \"exact\"\npreset = \"cornell\"\nreference = \"exact/reference/mitsuba.json\"\n[reference]\nkind = \"none\"\n[[method]]\nname = \"m\"\nkind = \"direct\"\n";
    let (line, key, _) = refused(own, &file);
    assert_eq!((line, key.as_str()), (4, "scene[0].reference"));
    // Without a [reference] table, it implies kind = "stored".
    let implied = own.replace("[reference]\nkind = \"none\"\n", "");
    let spec = Spec::parse(&implied, &file, false).unwrap();
    assert!(spec.scenes[0].stored.as_ref().unwrap().image.is_some());
}

#[test]
fn repeated_cells_report_the_median_and_the_range() {
    let dir = tempfile::tempdir().unwrap();
    let once = Spec::parse(SMALL, &dir.path().join("once.toml"), false).unwrap();
    let thrice_text = format!("repeat = 3\n{SMALL}");
    let thrice = Spec::parse(&thrice_text, &dir.path().join("thrice.toml"), false).unwrap();
    assert_eq!((once.repeat, thrice.repeat), (1, 3));
    // Repeating changes no cell id and no result, only how timings are taken.
    let ids = |s: &Spec| s.cells().into_iter().map(|c| c.id).collect::<Vec<_>>();
    assert_eq!(ids(&once), ids(&thrice));
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    run_into(&once, &a, None, None, false);
    run_into(&thrice, &b, None, None, false);
    assert_same_tables(&a, &b);
    let num = |s: &str| s.parse::<f64>().unwrap();
    for r in rows(&a.join("runs.csv")) {
        let (lo, t, hi) = (
            num(&r["seconds_total_min"]),
            num(&r["seconds_total"]),
            num(&r["seconds_total_max"]),
        );
        assert!(lo == t && t == hi, "one run: {lo} {t} {hi}");
    }
    for r in rows(&b.join("runs.csv")) {
        let cell: serde_json::Value = serde_json::from_slice(
            &std::fs::read(b.join("cells").join(format!("{}.json", r["id"]))).unwrap(),
        )
        .unwrap();
        let mut totals: Vec<f64> = cell["timings"]
            .as_array()
            .expect("three runs' timings")
            .iter()
            .map(|s| s["total"].as_f64().unwrap())
            .collect();
        assert_eq!(totals.len(), 3);
        totals.sort_by(f64::total_cmp);
        // The table's total is the median, beside the minimum and maximum.
        assert_eq!(num(&r["seconds_total"]), totals[1]);
        assert_eq!(num(&r["seconds_total_min"]), totals[0]);
        assert_eq!(num(&r["seconds_total_max"]), totals[2]);
    }
    let (line, key, msg) = refused(
        &format!("repeat = 0\n{SMALL}"),
        &dir.path().join("bad.toml"),
    );
    assert_eq!((line, key.as_str()), (1, "repeat"), "{msg}");
}

#[test]
fn progressive_history_counts_sweeps_as_shots_over_elements() {
    // A sweep of n rows and n shots of one column each cost about the same:
    // `sweeps` puts progressive refinement on the iterative methods' axis.
    let dir = tempfile::tempdir().unwrap();
    let text = r#"
[[scene]]
name = "furnace"
preset = "furnace"
[[method]]
name = "prog"
kind = "progressive"
max_edge = 0.5
tolerance = 1e-3
[[method]]
name = "gs"
kind = "gauss-seidel"
max_edge = 0.5
"#;
    let spec = Spec::parse(text, &dir.path().join("p.toml"), false).unwrap();
    let out = dir.path().join("out");
    run_into(&spec, &out, None, None, false);
    let runs = rows(&out.join("runs.csv"));
    for h in rows(&out.join("history.csv")) {
        let run = runs.iter().find(|r| r["id"] == h["id"]).unwrap();
        let (it, sweeps): (f64, f64) = (
            h["iteration"].parse().unwrap(),
            h["sweeps"].parse().unwrap(),
        );
        let expect = if run["kind"] == "progressive" {
            it / run["elements"].parse::<f64>().unwrap()
        } else {
            it
        };
        assert_eq!(sweeps, expect, "{} iteration {it}", run["method"]);
    }
}
