//! Charts built from results: panels, filters, failed cells, log axes,
//! sequential colours and the legend's place. The results are made by hand
//! (no solve), so each test states exactly what the chart must show.

use radiosity::experiment::cell::CellResult;
use radiosity::experiment::plot::{self, Colour};
use radiosity::experiment::spec::Spec;
use radiosity::experiment::table::chart_for;
use std::path::Path;

/// Two scenes, a swept SOR and a fixed Gauss-Seidel.
const SPEC: &str = r#"
[[scene]]
name = "small"
preset = "furnace"
params = { reflectance = 0.5 }

[[scene]]
name = "large"
preset = "furnace"
params = { reflectance = 0.8 }

[[method]]
name = "gs"
kind = "gauss-seidel"
max_edge = 0.5

[[method]]
name = "sor"
kind = "sor"
max_edge = 0.5
sweep.omega = [1.0, 1.2, 1.4, 1.8]

[[plot]]
name = "by_scene"
x = "seconds_total"
y = "error"
facet = "scene"

[[plot]]
name = "omega"
x = "omega"
y = "iterations"
series = "omega"
methods = ["sor"]

[[plot]]
name = "filtered"
x = "omega"
y = "iterations"
scenes = ["large"]
filter = { omega = [1, 1.4] }

[[plot]]
name = "forced_linear"
x = "seconds_total"
y = "error"
log_x = false

[[plot]]
name = "guided"
x = "iterations"
y = "seconds_total"
facet = "scene"
guides = ["n", "n log n"]
"#;

/// The spec, and one result per cell: seconds 0.01 … 10 across the grid,
/// errors 1e-4 … 1e-2, iterations 10 + index; the cell of `fail` failed.
fn results(fail: Option<usize>) -> (Spec, Vec<CellResult>) {
    let spec = Spec::parse(SPEC, Path::new("charts.toml"), false).unwrap();
    let cells = spec.cells();
    let n = cells.len();
    let results = cells
        .iter()
        .map(|c| {
            let mut r = CellResult::empty(&spec, c);
            let t = c.index as f64 / (n - 1) as f64;
            r.stats.seconds.total = 0.01 * 1000f64.powf(t);
            r.stats.iterations = 10 + c.index as u64;
            r.error = Some(1e-4 * 100f64.powf(t));
            if Some(c.index) == fail {
                r.failure = Some(format!("cell {}: the matrix would need 9 GB", c.id));
            }
            r
        })
        .collect();
    (spec, results)
}

fn plot<'a>(spec: &'a Spec, name: &str) -> &'a radiosity::experiment::spec::PlotSpec {
    spec.plots.iter().find(|p| p.name == name).unwrap()
}

#[test]
fn a_facet_per_scene_draws_each_scenes_cells_in_its_own_panel() {
    let (spec, results) = results(None);
    let chart = chart_for(&spec, plot(&spec, "by_scene"), &results, &[]);
    assert_eq!(chart.facets, ["small", "large"]);
    for s in &chart.series {
        let scene = &chart.facets[s.facet];
        // Every point of the series is a cell of its panel's scene.
        for &(x, _) in &s.points {
            let r = results.iter().find(|r| r.stats.seconds.total == x).unwrap();
            assert_eq!(&r.scene, scene, "{}", s.label);
        }
    }
    let drawn: usize = chart.series.iter().map(|s| s.points.len()).sum();
    assert_eq!(drawn, results.len(), "every cell once");
    // Seconds span 1000×, errors 100×: both axes turn logarithmic unasked.
    assert!(chart.log_x && chart.log_y);
    let png = plot::render_png(&chart).unwrap();
    let img = image::load_from_memory(&png).unwrap();
    assert_eq!((img.width(), img.height()), chart.size);
}

#[test]
fn a_swept_parameter_gets_a_sequential_scale_in_value_order() {
    let (spec, results) = results(None);
    let chart = chart_for(&spec, plot(&spec, "omega"), &results, &[]);
    let shades: Vec<(String, Colour)> = chart
        .series
        .iter()
        .map(|s| (s.label.clone(), s.colour))
        .collect();
    let want = [
        ("omega=1.0", 0.0),
        ("omega=1.2", 1.0 / 3.0),
        ("omega=1.4", 2.0 / 3.0),
        ("omega=1.8", 1.0),
    ];
    assert_eq!(shades.len(), want.len(), "{shades:?}");
    for ((label, colour), (l, t)) in shades.iter().zip(want) {
        assert_eq!(label, l);
        assert_eq!(*colour, Colour::Ramp(t), "{label}");
    }
    // ω spans 1.8×: a linear axis.
    assert!(!chart.log_x && !chart.log_y);
}

#[test]
fn filters_keep_only_the_named_scenes_and_values() {
    let (spec, results) = results(None);
    let chart = chart_for(&spec, plot(&spec, "filtered"), &results, &[]);
    let xs: Vec<f64> = chart
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .collect();
    // gs has no ω, so only sor's ω = 1.0 and 1.4 on `large` remain.
    assert_eq!(xs, [1.0, 1.4]);
    assert_eq!(chart.series.len(), 1);
    assert_eq!(chart.series[0].label, "sor");
    let large = |r: &&CellResult| r.scene == "large" && r.method == "sor";
    let want: Vec<f64> = results
        .iter()
        .filter(large)
        .filter(|r| [1.0, 1.4].contains(&r.params["omega"].as_real().unwrap()))
        .map(|r| r.stats.iterations as f64)
        .collect();
    let ys: Vec<f64> = chart.series[0].points.iter().map(|p| p.1).collect();
    assert_eq!(ys, want);
}

#[test]
fn failed_cells_are_named_under_the_chart() {
    let (spec, results) = results(Some(3));
    let failed = &results[3];
    let chart = chart_for(&spec, plot(&spec, "forced_linear"), &results, &[]);
    assert_eq!(chart.notes.len(), 1, "{:?}", chart.notes);
    let note = &chart.notes[0];
    assert!(
        note.contains(&failed.scene)
            && note.contains(&failed.method)
            && note.ends_with("the matrix would need 9 GB")
            && !note.contains(&failed.id),
        "{note}"
    );
    let drawn: usize = chart.series.iter().map(|s| s.points.len()).sum();
    assert_eq!(drawn, results.len() - 1);
    // Asked for a linear x, it stays linear although x spans 1000×.
    assert!(!chart.log_x && chart.log_y);
    // The note is drawn: its words appear in the SVG.
    let svg = plot::render_svg(&chart).unwrap();
    assert!(svg.contains("the matrix would need"), "note not drawn");
}

#[test]
fn a_legend_moves_beside_the_chart_when_every_corner_holds_data() {
    let corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.5, 0.5)];
    let mut chart = plot::Chart::new("t", "x", "y", false, false);
    chart.points_only = true;
    chart.series.push(plot::Series {
        label: "everywhere".into(),
        points: corners.to_vec(),
        ..plot::Series::default()
    });
    let svg = plot::render_svg(&chart).unwrap();
    let at = svg.find(">\neverywhere\n<").expect("legend label drawn");
    let tag = &svg[svg[..at].rfind("<text").unwrap()..at];
    let attr = |tag: &str, name: &str| -> f64 {
        let v = tag.split(&format!("{name}=\"")).nth(1).unwrap();
        v[..v.find('"').unwrap()].parse().unwrap()
    };
    let label_x = attr(tag, "x");
    let circles: Vec<f64> = svg
        .split("<circle")
        .skip(1)
        .map(|c| attr(c, "cx"))
        .collect();
    // Five data points and the legend's swatch, 19 px left of its label.
    assert_eq!(circles.len(), corners.len() + 1, "{circles:?}");
    let data: Vec<f64> = circles
        .into_iter()
        .filter(|&x| (x - (label_x - 19.0)).abs() > 1.0)
        .collect();
    assert_eq!(data.len(), corners.len());
    // Every point lies left of the legend box: it covers none of them.
    assert!(
        data.iter().all(|&x| x < label_x - 38.0),
        "legend label at x = {label_x}, points at {data:?}"
    );
}

#[test]
fn guides_run_through_each_panels_lowest_point_in_proportion() {
    let (spec, results) = results(None);
    let chart = chart_for(&spec, plot(&spec, "guided"), &results, &[]);
    for facet in 0..chart.facets.len() {
        let data: Vec<(f64, f64)> = chart
            .series
            .iter()
            .filter(|s| s.facet == facet && !s.dashed)
            .flat_map(|s| s.points.iter().copied())
            .collect();
        let (x0, y0) = data
            .iter()
            .copied()
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap();
        let guides: Vec<_> = chart
            .series
            .iter()
            .filter(|s| s.facet == facet && s.dashed)
            .collect();
        assert_eq!(
            guides.iter().map(|g| g.label.as_str()).collect::<Vec<_>>(),
            ["∝ n", "∝ n log n"]
        );
        // Every data x, and y₀ at x₀; y/y₀ = x/x₀ and (x ln x)/(x₀ ln x₀),
        // to rounding (x is 10 + the cell's index, so x ln x > 0).
        assert_eq!(guides[0].points.len(), data.len());
        for &(x, y) in &guides[0].points {
            assert!((y / y0 - x / x0).abs() <= 1e-12 * (x / x0), "{x} {y}");
        }
        let shape = |x: f64| x * x.ln();
        for &(x, y) in &guides[1].points {
            let want = y0 * shape(x) / shape(x0);
            assert!((y - want).abs() <= 1e-12 * want.abs(), "{x} {y} {want}");
        }
    }
    let svg = plot::render_svg(&chart).unwrap();
    assert!(
        svg.contains("∝ n log n"),
        "the guides' legend entries are drawn"
    );
}

#[test]
fn malformed_panels_and_filters_are_refused_with_line_and_key() {
    use radiosity::experiment::ExperimentError;
    let cases = [
        (
            "facet = \"colour\"",
            "plot[0].facet",
            "unknown facet column",
        ),
        (
            "filter = { rho = 1 }",
            "plot[0].filter.rho",
            "unknown parameter",
        ),
        (
            "filter = { omega = 1.7 }",
            "plot[0].filter.omega",
            "no method takes omega = 1.7",
        ),
        (
            "scenes = [\"huge\"]",
            "plot[0].scenes[0]",
            "no scene is named `huge`",
        ),
        (
            "guides = [\"n\", \"n squared\"]",
            "plot[0].guides[1]",
            "unknown guide `n squared`",
        ),
    ];
    let head = SPEC.split("[[plot]]").next().unwrap();
    for (line_text, want_key, want_msg) in cases {
        let text = format!(
            "{head}[[plot]]\nname = \"p\"\nx = \"omega\"\ny = \"iterations\"\n{line_text}\n"
        );
        let want_line = 1 + text.lines().position(|l| l == line_text).unwrap();
        match Spec::parse(&text, Path::new("bad.toml"), false) {
            Err(ExperimentError::Spec {
                line, key, message, ..
            }) => {
                assert_eq!((line, key.as_str()), (want_line, want_key), "{message}");
                assert!(message.contains(want_msg), "{message}");
            }
            other => panic!("{line_text}: expected a spec error, got {other:?}"),
        }
    }
}
