//! Parameters in one place: the command line, experiment specs and run records
//! read and write the same keys with the same defaults, the README's table is
//! the library's, and the shipped specs span the grids they did before the
//! parameters moved to `radiosity::params`.

use radiosity::experiment::spec::Spec;
use radiosity::params::{
    self, ClassicParams, FormFactorParams, HierarchyParams, IterationKind, MethodKind,
    MethodParams, RelaxationParams, SeedParams, StopParams,
};
use std::collections::BTreeSet;
use std::path::Path;

fn table(text: &str) -> toml::Table {
    text.parse().unwrap()
}

#[test]
fn command_line_defaults_are_the_library_defaults() {
    // clap's defaults are read from each group's `Default`; parsing no flags
    // must give exactly that value.
    assert_eq!(
        params::from_flags::<StopParams>(&[]).unwrap(),
        StopParams::default()
    );
    assert_eq!(
        params::from_flags::<RelaxationParams>(&[]).unwrap(),
        RelaxationParams::default()
    );
    assert_eq!(
        params::from_flags::<SeedParams>(&[]).unwrap(),
        SeedParams::default()
    );
    assert_eq!(
        params::from_flags::<ClassicParams>(&[]).unwrap(),
        ClassicParams::default()
    );
    assert_eq!(
        params::from_flags::<HierarchyParams>(&[]).unwrap(),
        HierarchyParams::default()
    );
    assert_eq!(
        params::from_flags::<FormFactorParams>(&[]).unwrap(),
        FormFactorParams::default()
    );
    // And an empty spec table gives the same defaults.
    for &kind in MethodKind::ALL {
        assert_eq!(
            MethodParams::from_table(kind, &toml::Table::new()).unwrap(),
            MethodParams::default(),
            "{kind}"
        );
    }
}

#[test]
fn one_spelling_across_toml_cli_and_json() {
    for &kind in MethodKind::ALL {
        // The record writes exactly the keys the spec reads.
        let json: BTreeSet<String> = MethodParams::default()
            .to_json(kind)
            .keys()
            .cloned()
            .collect();
        let toml: BTreeSet<String> = kind.keys().into_iter().collect();
        assert_eq!(json, toml, "{kind}");
        // Each key is its own command-line flag, in kebab-case.
        for g in kind.groups() {
            for d in g.docs() {
                assert_eq!(d.flag, d.key.replace('_', "-"), "{kind}");
            }
        }
    }
    // A record's values read back as a spec's: choices are spelt alike.
    let spec = table(
        "oracle = \"bf-vis\"\niteration = \"sor\"\nomega = 1.3\nlink_samples = 3\neps = 1e-4",
    );
    let p = MethodParams::from_table(MethodKind::Hierarchical, &spec).unwrap();
    assert_eq!(p.hierarchy.iteration, IterationKind::Sor);
    let mut back = toml::Table::new();
    for (k, v) in p.to_json(MethodKind::Hierarchical) {
        if !v.is_null() {
            back.insert(k, serde_json::from_value(v).unwrap());
        }
    }
    assert_eq!(
        MethodParams::from_table(MethodKind::Hierarchical, &back).unwrap(),
        p
    );
    let cli = params::from_flags::<HierarchyParams>(&[
        "--oracle",
        "bf-vis",
        "--iteration",
        "sor",
        "--link-samples",
        "3",
        "--eps",
        "1e-4",
    ])
    .unwrap();
    assert_eq!(cli, p.hierarchy);
    let kernel = MethodParams::from_table(MethodKind::Sor, &table("kernel = \"quadrature:8\""))
        .unwrap()
        .classic
        .kernel;
    assert_eq!(
        params::from_flags::<ClassicParams>(&["--kernel", "quadrature:8"])
            .unwrap()
            .kernel,
        kernel
    );
    assert_eq!(kernel.to_string(), "quadrature:8");
}

#[test]
fn keys_a_kind_does_not_take_are_refused() {
    let e = MethodParams::from_table(MethodKind::Jacobi, &table("omega = 1.5")).unwrap_err();
    assert_eq!(e.key, "omega");
    let e =
        MethodParams::from_table(MethodKind::GaussSeidel, &table("link_samples = 2")).unwrap_err();
    assert_eq!(e.key, "link_samples");
    // ω on a hierarchy that does not over-relax.
    let e = MethodParams::from_table(MethodKind::Hierarchical, &table("omega = 1.5")).unwrap_err();
    assert!(e.message.contains("sor"), "{e}");
    let e = MethodParams::from_table(
        MethodKind::Hierarchical,
        &table("min_area = 1.0\nmin_area_fraction = 1e-4"),
    )
    .unwrap_err();
    assert_eq!(e.key, "min_area");
}

#[test]
fn max_links_beyond_the_link_index_is_refused() {
    // Links are indexed by u32 offsets: 2³² links would wrap.
    let over = u64::from(u32::MAX) + 1;
    let e = MethodParams::from_table(
        MethodKind::Hierarchical,
        &table(&format!("max_links = {over}")),
    )
    .unwrap_err();
    assert_eq!(e.key, "max_links");
    assert!(
        MethodParams::from_table(
            MethodKind::Hierarchical,
            &table(&format!("max_links = {}", u32::MAX))
        )
        .is_ok()
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_radiosity"))
        .args(["solve", "plates", "--method", "hierarchical", "--max-links"])
        .arg(over.to_string())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("max_links"), "{stderr}");
}

#[test]
fn the_readme_table_is_the_library_table() {
    let readme = include_str!("../README.md");
    let begin = "<!-- params:begin -->\n";
    let end = "<!-- params:end -->";
    let start = readme.find(begin).expect("README has the params block") + begin.len();
    let stop = readme[start..].find(end).expect("the block ends") + start;
    assert_eq!(
        readme[start..stop].trim_end(),
        params::markdown_table().trim_end(),
        "README.md's parameter table is stale: paste `radiosity params` between the markers"
    );
}

/// One line per cell: spec, quick, scene, method, kind and every parameter.
fn grid_lines(file: &str) -> Vec<String> {
    let mut lines = Vec::new();
    for quick in [false, true] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
        let spec = Spec::load(&path, quick).unwrap_or_else(|e| panic!("{file}: {e}"));
        for c in spec.cells() {
            let m = &spec.methods[c.method];
            let params: Vec<String> = c
                .params
                .iter()
                .map(|(k, v)| format!("{k}={}", v.canonical()))
                .collect();
            lines.push(format!(
                "{file} quick={quick} {} {} {} {}",
                spec.scene_name(&c),
                m.name,
                m.kind,
                params.join(";")
            ));
        }
    }
    lines
}

#[test]
fn every_shipped_spec_parses_to_the_same_grid() {
    // `tests/data/spec_grids.txt` was written by the hand-built spec reader
    // that `radiosity::params` replaced (kinds and choices respelt in
    // kebab-case, nothing else; since then hier_sor gained ω = 1.0); when a
    // shipped spec changes on purpose,
    // regenerate the file from `grid_lines`.
    let expected = include_str!("data/spec_grids.txt");
    let mut got = Vec::new();
    for file in [
        "experiments/accuracy.toml",
        "experiments/form_factors.toml",
        "experiments/refinement.toml",
        "experiments/scaling.toml",
        "experiments/solvers.toml",
    ] {
        got.extend(grid_lines(file));
    }
    let expected: Vec<&str> = expected.lines().collect();
    assert_eq!(got.len(), expected.len(), "cell count");
    for (g, e) in got.iter().zip(&expected) {
        assert_eq!(g.trim_end(), e.trim_end());
    }
}
