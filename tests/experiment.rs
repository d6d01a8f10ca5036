//! Experiments: a spec runs end to end; shards merge into the unsharded tables;
//! a killed run resumes to the same tables; malformed specs are refused with the
//! file, line and key named before anything runs.

use radiosity::experiment::ExperimentError;
use radiosity::experiment::runner::{self, RunOptions, Shard};
use radiosity::experiment::spec::Spec;
use radiosity::experiment::table::TIMING_PREFIX;
use std::path::{Path, PathBuf};

/// A small grid: form-factor kernels against the closed forms, 9 cells.
const SMALL: &str = r#"
name = "small"
description = "kernels against closed forms"

[[method]]
name = "exact"
kind = "form_factor"
kernel = "exact"
sweep.samples = { from = 2, to = 32, steps = 5, scale = "log" }

[[method]]
name = "disk"
kind = "form_factor"
kernel = "disk"
sweep.samples = [2, 4, 8, 16]

[[plot]]
name = "error_vs_samples"
x = "samples"
y = "error"
log_x = true
log_y = true

[[plot]]
name = "evals_vs_samples"
x = "samples"
y = "form_factor_evals"
"#;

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

#[test]
fn small_spec_runs_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let spec_path = write_spec(dir.path(), "small.toml", SMALL);
    let spec = Spec::load(&spec_path, false).unwrap();
    assert_eq!(spec.cells().len(), 9, "5 + 4 swept values");
    let out = dir.path().join("out");
    run_into(&spec, &out, None, None, false);

    let runs = deterministic_columns(&out.join("runs.csv"));
    for col in [
        "index",
        "id",
        "scene",
        "method",
        "kind",
        "samples",
        "kernel",
        "status",
        "elements",
        "leaves",
        "links",
        "iterations",
        "converged",
        "final_residual",
        "error",
        "max_relative_error",
    ] {
        assert!(
            runs[0].iter().any(|c| c == col),
            "runs.csv lacks column {col}: {:?}",
            runs[0]
        );
    }
    assert_eq!(runs.len(), 1 + 9, "header + one row per cell");
    let header = csv::Reader::from_path(out.join("runs.csv"))
        .unwrap()
        .headers()
        .unwrap()
        .clone();
    for col in ["seconds_setup", "seconds_solve", "seconds_total"] {
        assert!(header.iter().any(|c| c == col), "runs.csv lacks {col}");
    }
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
            "seconds",
            "residual",
            "error",
            "unshot"
        ]
    );

    // The exact kernel's error falls as the receiver is sampled more finely
    // (midpoint rule, O(h²)): from 2 to 32 samples per side, by well over 10×.
    let err = |row: &Vec<String>| -> f64 {
        let i = runs[0].iter().position(|c| c == "error").unwrap();
        row[i].parse().unwrap()
    };
    let (first, last) = (err(&runs[1]), err(&runs[5]));
    assert!(last < first / 10.0, "exact kernel error {first} → {last}");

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
    ] {
        assert!(summary.get(field).is_some(), "summary.json lacks {field}");
    }
    assert_eq!(summary["cells"]["done"], 9);
    assert_eq!(summary["methods"][0]["name"], "exact");
    assert_eq!(summary["runs"].as_array().unwrap().len(), 9);
    for plot in ["error_vs_samples", "evals_vs_samples"] {
        for ext in ["svg", "png"] {
            let p = out.join("plots").join(format!("{plot}.{ext}"));
            let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
            assert!(len > 1000, "{p:?} missing or tiny ({len} bytes)");
        }
    }
    let svg = std::fs::read_to_string(out.join("plots/error_vs_samples.svg")).unwrap();
    assert!(
        svg.contains("samples per side") && svg.contains("exact") && svg.contains("disk"),
        "axis label and legend entries in the SVG"
    );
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
    // Each shard holds only its own cells: 9 cells over 3 shards, 3 each.
    for d in &shards {
        let rows = deterministic_columns(&d.join("runs.csv"));
        assert_eq!(rows.len(), 1 + 3, "{d:?}");
    }
    let merged = dir.path().join("merged");
    let outcome = runner::merge(&shards, &merged).unwrap();
    assert!(outcome.missing.is_empty(), "{:?}", outcome.missing);
    assert_same_tables(&whole, &merged);
    assert!(merged.join("plots/error_vs_samples.svg").is_file());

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

    // Killed after 4 cells, with a temporary file the kill left behind.
    let part = dir.path().join("part");
    run_into(&spec, &part, None, Some(4), false);
    let done = std::fs::read_dir(part.join("cells")).unwrap().count();
    assert_eq!(done, 4);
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
    assert_eq!((outcome.ran, outcome.skipped), (5, 4));
    assert_same_tables(&whole, &part);

    // A second resume runs nothing.
    let outcome = runner::run(&spec, &opts, &mut |_| {}).unwrap();
    assert_eq!((outcome.ran, outcome.skipped), (0, 9));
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
    let base = "[[method]]\nname = \"m\"\nkind = \"form_factor\"\n";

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
        msg.contains("multigrid") && msg.contains("form_factor"),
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

    // A missing OBJ file, named with its path.
    let text = "[[scene]]\nname = \"room\"\nobj = \"no/such/room.obj\"\n[[method]]\nname = \"m\"\nkind = \"form_factor\"\n";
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
    let expected = format!("bad.toml:{line}: `plot[2].y`");
    assert!(stderr.contains(&expected), "{expected} in {stderr}");
    assert!(!out.exists(), "the refused spec must not start any cell");
}

#[test]
fn quick_overrides_merge_by_method_name() {
    let text = format!(
        "{SMALL}\n[quick]\nmethod.exact.sweep.samples = [2]\nmethod.disk.kernel = \"exact\"\n"
    );
    let full = Spec::parse(&text, Path::new("q.toml"), false).unwrap();
    let quick = Spec::parse(&text, Path::new("q.toml"), true).unwrap();
    assert_eq!(full.cells().len(), 9);
    assert_eq!(quick.cells().len(), 1 + 4);
    assert_eq!(quick.methods[1].fixed["kernel"].canonical(), "exact");
    let bad = format!("{SMALL}\n[quick]\nmethod.nosuch.kernel = \"exact\"\n");
    let (line, key, _) = refused(&bad, Path::new("q.toml"));
    let expected = line_of(&bad, "method.nosuch");
    assert_eq!((line, key.as_str()), (expected, "quick.method.nosuch"));
}
