//! How do the methods compare, at a glance? Line charts with `plotters`, as SVG
//! and PNG, with linear or logarithmic axes, labelled axes and a legend: the
//! convergence plots (residual against iteration or seconds), error against
//! links or elements, iterations against ω, form-factor error against hemicube
//! resolution. [`convergence`] is the one-call form the command line reuses.

use super::ExperimentError;
use crate::io::write_atomic;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// One named line of points.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// The legend entry.
    pub label: String,
    /// The points, drawn in order.
    pub points: Vec<(f64, f64)>,
    /// Error bars (x, low, middle, high): a vertical stroke from low to high
    /// with caps, and a dot at the middle.
    pub bars: Vec<(f64, f64, f64, f64)>,
    /// The palette entry (`None`: the series' position in the chart), so that
    /// one method keeps its colour across the charts of a spec.
    pub colour: Option<usize>,
}

/// A dashed level a chart marks: below it the data are the reference's noise.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    /// The legend entry.
    pub label: String,
    /// (x from, x to, y) segments: one across the chart, or one per category.
    pub segments: Vec<(f64, f64, f64)>,
}

/// A chart: title, axes and series.
#[derive(Clone, Debug, PartialEq)]
pub struct Chart {
    /// The caption.
    pub title: String,
    /// The x axis label, with its unit.
    pub x_label: String,
    /// The y axis label, with its unit.
    pub y_label: String,
    /// Logarithmic x axis (non-positive x are left out).
    pub log_x: bool,
    /// Logarithmic y axis (non-positive y are left out).
    pub log_y: bool,
    /// The series, one legend entry each.
    pub series: Vec<Series>,
    /// Image size in pixels (default: 800 × 560).
    pub size: (u32, u32),
    /// Draw the points only, without lines (default: false).
    pub points_only: bool,
    /// Names of the integer x positions 0, 1, 2 … (default: none, a numeric
    /// axis); given, the x axis is labelled with them, turned upright.
    pub x_categories: Vec<String>,
    /// A dashed level to mark (default: none).
    pub level: Option<Level>,
}

impl Chart {
    /// A chart with no series, 800 × 560 pixels.
    pub fn new(title: &str, x_label: &str, y_label: &str, log_x: bool, log_y: bool) -> Chart {
        Chart {
            title: title.to_string(),
            x_label: x_label.to_string(),
            y_label: y_label.to_string(),
            log_x,
            log_y,
            series: Vec::new(),
            size: (800, 560),
            points_only: false,
            x_categories: Vec::new(),
            level: None,
        }
    }

    /// Whether (x, y) can be drawn: finite, and positive on log axes.
    fn drawable(&self, x: f64, y: f64) -> bool {
        x.is_finite() && y.is_finite() && (!self.log_x || x > 0.0) && (!self.log_y || y > 0.0)
    }

    /// The drawable points of each series.
    fn clean(&self) -> Vec<(String, Vec<(f64, f64)>)> {
        self.series
            .iter()
            .map(|s| {
                let pts = s
                    .points
                    .iter()
                    .copied()
                    .filter(|&(x, y)| self.drawable(x, y))
                    .collect();
                (s.label.clone(), pts)
            })
            .collect()
    }

    /// The drawable error bars of each series, in series order.
    fn clean_bars(&self) -> Vec<Vec<(f64, f64, f64, f64)>> {
        self.series
            .iter()
            .map(|s| {
                s.bars
                    .iter()
                    .copied()
                    .filter(|&(x, lo, _, hi)| self.drawable(x, lo) && self.drawable(x, hi))
                    .collect()
            })
            .collect()
    }
}

/// Twenty distinguishable colours (the "tab10" palette, then its darker
/// variants), cycled.
const PALETTE: [RGBColor; 20] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(16, 60, 90),
    RGBColor(150, 70, 0),
    RGBColor(20, 90, 20),
    RGBColor(120, 15, 15),
    RGBColor(80, 50, 120),
    RGBColor(70, 40, 35),
    RGBColor(150, 40, 110),
    RGBColor(40, 40, 40),
    RGBColor(110, 110, 10),
    RGBColor(10, 110, 120),
];

/// The axis range covering `values`, padded; `(1, 10)` or `(0, 1)` when empty.
fn axis_range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return if log { (1.0, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        // Pad by a fifth of a decade on each side; widen a single value to a decade.
        let (a, b) = (lo.log10(), hi.log10());
        let pad = if b - a < 1e-9 {
            0.5
        } else {
            0.05 * (b - a).max(0.4)
        };
        (10f64.powf(a - pad), 10f64.powf(b + pad))
    } else {
        let span = hi - lo;
        let pad = if span < 1e-12 * lo.abs().max(1.0) {
            0.5 * lo.abs().max(1.0)
        } else {
            0.05 * span
        };
        (lo - pad, hi + pad)
    }
}

/// A tick label: up to four significant digits, exponent form outside [1e-3, 1e5).
fn tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".to_string()
    } else if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.1e}");
        s.replace(".0e", "e")
    } else {
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    }
}

/// The corner of the plot with the fewest data points near it, for the legend.
fn legend_corner(
    data: &[(String, Vec<(f64, f64)>)],
    chart: &Chart,
    x_span: (f64, f64),
    y_span: (f64, f64),
) -> SeriesLabelPosition {
    let unit = |v: f64, (a, b): (f64, f64), log: bool| {
        if log {
            (v.ln() - a.ln()) / (b.ln() - a.ln())
        } else {
            (v - a) / (b - a)
        }
    };
    // Corners in order of preference, with their region in unit coordinates.
    let corners = [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerLeft, false, false),
        (SeriesLabelPosition::LowerRight, true, false),
    ];
    let count = |right: bool, upper: bool| {
        data.iter()
            .flat_map(|s| s.1.iter())
            .filter(|&&(x, y)| {
                let (u, v) = (unit(x, x_span, chart.log_x), unit(y, y_span, chart.log_y));
                (if right { u > 0.55 } else { u < 0.45 })
                    && (if upper { v > 0.55 } else { v < 0.45 })
            })
            .count()
    };
    let mut best = (usize::MAX, SeriesLabelPosition::UpperRight);
    for (pos, right, upper) in corners {
        let n = count(right, upper);
        if n < best.0 {
            best = (n, pos);
        }
    }
    best.1
}

/// A log-axis tick label: only at 1, 2 and 5 × 10ᵏ, so labels never crowd
/// the top of a decade.
fn tick_log(v: f64) -> String {
    if v <= 0.0 {
        return String::new();
    }
    tick(v)
}

fn draw_on<DB, X, Y>(
    root: &DrawingArea<DB, Shift>,
    chart: &Chart,
    data: &[(String, Vec<(f64, f64)>)],
    (x, x_span): (X, (f64, f64)),
    (y, y_span): (Y, (f64, f64)),
) -> Result<(), String>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (log_x, log_y) = (chart.log_x, chart.log_y);
    let categories = &chart.x_categories;
    root.fill(&WHITE).map_err(e)?;
    let longest = categories
        .iter()
        .map(|c| c.chars().count())
        .max()
        .unwrap_or(0);
    let mut ctx = ChartBuilder::on(root)
        .caption(
            &chart.title,
            ("sans-serif", caption_size(&chart.title, chart.size.0)),
        )
        .margin(14)
        .x_label_area_size(if categories.is_empty() {
            52
        } else {
            40 + 8 * longest as u32
        })
        .y_label_area_size(78)
        .build_cartesian_2d(x, y)
        .map_err(e)?;
    let x_tick = |v: &f64| {
        if !categories.is_empty() {
            // Category names are drawn below, hanging from their ticks.
            String::new()
        } else if log_x {
            tick_log(*v)
        } else {
            tick(*v)
        }
    };
    let y_tick = |v: &f64| if log_y { tick_log(*v) } else { tick(*v) };
    let mut mesh = ctx.configure_mesh();
    mesh.x_labels(if categories.is_empty() {
        10
    } else {
        categories.len()
    })
    .y_labels(10)
    .x_label_formatter(&x_tick)
    .y_label_formatter(&y_tick)
    .x_desc(&chart.x_label)
    .y_desc(&chart.y_label)
    .label_style(("sans-serif", 15))
    .axis_desc_style(("sans-serif", 17))
    .light_line_style(RGBColor(235, 235, 235));
    mesh.draw().map_err(e)?;
    // Category names, turned upright and hanging from their ticks (plotters
    // centres rotated labels on the tick, half inside the plot).
    let hanging = ("sans-serif", 13)
        .into_font()
        .transform(FontTransform::Rotate90)
        .into_text_style(root)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (i, name) in categories.iter().enumerate() {
        let (px, py) = ctx.backend_coord(&(i as f64, y_span.0));
        root.draw(&Text::new(name.clone(), (px, py + 8), hanging.clone()))
            .map_err(e)?;
    }
    let colour_of = |i: usize| PALETTE[chart.series[i].colour.unwrap_or(i) % PALETTE.len()];
    for (i, (label, pts)) in data.iter().enumerate() {
        let color = colour_of(i);
        let legend = move |(x, y): (i32, i32)| {
            PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(3))
        };
        if chart.points_only {
            // Points only: the legend shows a point too.
            ctx.draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
                .map_err(e)?
                .label(label)
                .legend(move |(x, y)| Circle::new((x + 11, y), 4, color.filled()));
            continue;
        }
        ctx.draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(e)?
            .label(label)
            .legend(legend);
        // Mark the points of short series, where a line alone hides them.
        if pts.len() <= 40 {
            ctx.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(e)?;
        }
    }
    // Error bars: the range of repeated runs, in the series' colour.
    for (i, bars) in chart.clean_bars().iter().enumerate() {
        let color = colour_of(i);
        ctx.draw_series(bars.iter().map(|&(x, lo, mid, hi)| {
            ErrorBar::new_vertical(x, lo, mid, hi, color.filled().stroke_width(1), 8)
        }))
        .map_err(e)?;
    }
    if let Some(level) = &chart.level {
        let grey = RGBColor(90, 90, 90);
        let segments: Vec<_> = level
            .segments
            .iter()
            .filter(|&&(x0, x1, y)| chart.drawable(x0, y) && chart.drawable(x1, y))
            .collect();
        for (k, &&(x0, x1, y)) in segments.iter().enumerate() {
            // Dashes: ten strokes along the segment (in log x where the axis is).
            let at = |t: f64| {
                if log_x {
                    (x0.ln() + t * (x1.ln() - x0.ln())).exp()
                } else {
                    x0 + t * (x1 - x0)
                }
            };
            let dashes = (0..10).map(move |d| {
                let t = d as f64 / 10.0;
                PathElement::new(vec![(at(t), y), (at(t + 0.06), y)], grey.stroke_width(2))
            });
            let drawn = ctx.draw_series(dashes).map_err(e)?;
            if k == 0 {
                drawn.label(&level.label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 8, y)], grey.stroke_width(2))
                });
            }
        }
    }
    if !data.is_empty() {
        ctx.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(legend_corner(data, chart, x_span, y_span))
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, chart: &Chart) -> Result<(), String> {
    let data = chart.clean();
    let (x0, x1) = if chart.x_categories.is_empty() {
        axis_range(
            data.iter().flat_map(|s| s.1.iter().map(|p| p.0)),
            chart.log_x,
        )
    } else {
        (-0.5, chart.x_categories.len() as f64 - 0.5)
    };
    let bars = chart.clean_bars();
    let level = chart
        .level
        .iter()
        .flat_map(|l| l.segments.iter().map(|s| s.2));
    let (y0, y1) = axis_range(
        data.iter()
            .flat_map(|s| s.1.iter().map(|p| p.1))
            .chain(bars.iter().flatten().flat_map(|b| [b.1, b.3]))
            .chain(level.filter(|&y| !chart.log_y || y > 0.0)),
        chart.log_y,
    );
    let (xs, ys) = ((x0, x1), (y0, y1));
    // Log axes get their own ticks (`log_ticks`): plotters' labels only the
    // powers of ten, none below the first, and doubles the last.
    let log = |lo: f64, hi: f64| {
        let (bold, light) = log_ticks(lo, hi);
        (lo..hi)
            .log_scale()
            .with_key_points(bold)
            .with_light_points(light)
    };
    match (chart.log_x, chart.log_y) {
        (false, false) => draw_on(&root, chart, &data, (x0..x1, xs), (y0..y1, ys)),
        (true, false) => draw_on(&root, chart, &data, (log(x0, x1), xs), (y0..y1, ys)),
        (false, true) => draw_on(&root, chart, &data, (x0..x1, xs), (log(y0, y1), ys)),
        (true, true) => draw_on(&root, chart, &data, (log(x0, x1), xs), (log(y0, y1), ys)),
    }
}

/// The caption's font size: 24 px, smaller for a title too long to fit
/// the chart's width (about 0.55 em per character), but not below 12 px.
fn caption_size(title: &str, width: u32) -> f64 {
    let chars = title.chars().count().max(1) as f64;
    (0.92 * width as f64 / (0.55 * chars)).clamp(12.0, 24.0)
}

/// The labelled and the grid-only ticks of a log axis over [lo, hi]: 1, 2 and
/// 5 × 10ᵏ (only 1 × 10ᵏ over more than four decades; 1 to 9 × 10ᵏ within
/// one), every one inside the range, partial decades included; grid lines at
/// 1 to 9 × 10ᵏ.
fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    if !(lo > 0.0 && hi > lo && lo.is_finite() && hi.is_finite()) {
        return (Vec::new(), Vec::new());
    }
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let decades = hi.log10() - lo.log10();
    let marks: &[f64] = if decades > 4.0 {
        &[1.0]
    } else if decades > 1.0 {
        &[1.0, 2.0, 5.0]
    } else {
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]
    };
    let inside = |v: &f64| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9);
    let at = |m: f64, k: i32| m * 10f64.powi(k);
    let mut bold: Vec<f64> = (k0..=k1)
        .flat_map(|k| marks.iter().map(move |&m| at(m, k)))
        .filter(inside)
        .collect();
    if bold.len() < 4 {
        // A narrow range: even steps of 1, 2 or 5 × 10ᵏ, four to eight of them.
        let raw = (hi - lo) / 8.0;
        let k = raw.log10().floor() as i32;
        let step = [1.0, 2.0, 5.0, 10.0]
            .iter()
            .map(|&m| at(m, k))
            .find(|&s| s >= raw)
            .unwrap_or(at(10.0, k));
        let first = (lo / step).ceil() as i64;
        bold = (first..)
            .map(|i| i as f64 * step)
            .take_while(|v| *v <= hi * (1.0 + 1e-9))
            .collect();
    }
    let light = (k0..=k1)
        .flat_map(|k| (1..10).map(move |m| at(m as f64, k)))
        .filter(inside)
        .collect();
    (bold, light)
}

/// The chart as an SVG document.
pub fn render_svg(chart: &Chart) -> Result<String, ExperimentError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, chart.size).into_drawing_area();
        draw(root, chart).map_err(|message| ExperimentError::Plot {
            name: chart.title.clone(),
            message,
        })?;
    }
    Ok(svg)
}

/// The chart as PNG bytes.
pub fn render_png(chart: &Chart) -> Result<Vec<u8>, ExperimentError> {
    let (w, h) = chart.size;
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    let fail = |message: String| ExperimentError::Plot {
        name: chart.title.clone(),
        message,
    };
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw(root, chart).map_err(fail)?;
    }
    let mut png = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut png),
        &rgb,
        w,
        h,
        image::ExtendedColorType::Rgb8,
    )
    .map_err(|e| fail(e.to_string()))?;
    Ok(png)
}

/// Writes the chart to `stem.svg` and `stem.png` (atomically); returns both paths.
pub fn write(chart: &Chart, stem: &Path) -> Result<[std::path::PathBuf; 2], ExperimentError> {
    let svg_path = stem.with_extension("svg");
    let png_path = stem.with_extension("png");
    let svg = render_svg(chart)?;
    write_atomic(&svg_path, svg.as_bytes()).map_err(|e| ExperimentError::io(&svg_path, e))?;
    let png = render_png(chart)?;
    write_atomic(&png_path, &png).map_err(|e| ExperimentError::io(&png_path, e))?;
    Ok([svg_path, png_path])
}

/// Draws `series` (label, points) as one chart at `path`: SVG when the path
/// ends in `.svg`, PNG when it ends in `.png`, both (`stem.svg`, `stem.png`)
/// otherwise. The usual convergence plot is `log_y = true` with x = iteration
/// or seconds and y = relative residual.
pub fn convergence(
    path: &Path,
    series: &[(&str, Vec<(f64, f64)>)],
    x_label: &str,
    y_label: &str,
    log_x: bool,
    log_y: bool,
) -> Result<(), ExperimentError> {
    let title = path.file_stem().map_or("convergence".to_string(), |s| {
        s.to_string_lossy().replace('_', " ")
    });
    let mut chart = Chart::new(&title, x_label, y_label, log_x, log_y);
    chart.series = series
        .iter()
        .map(|(l, p)| Series {
            label: l.to_string(),
            points: p.clone(),
            bars: Vec::new(),
            colour: None,
        })
        .collect();
    match path.extension().and_then(|e| e.to_str()) {
        Some("svg") => {
            let svg = render_svg(&chart)?;
            write_atomic(path, svg.as_bytes()).map_err(|e| ExperimentError::io(path, e))
        }
        Some("png") => {
            let png = render_png(&chart)?;
            write_atomic(path, &png).map_err(|e| ExperimentError::io(path, e))
        }
        _ => write(&chart, path).map(|_| ()),
    }
}

/// The axis label, with its unit, of a table column.
pub fn column_label(column: &str) -> String {
    match column {
        "iteration" => "iteration".into(),
        "sweeps" => "sweeps (progressive: shots ÷ elements)".into(),
        "seconds" => "time since the run started (s)".into(),
        "residual" => "relative residual ‖E + ρFB − B‖ / ‖E‖".into(),
        "error" => "relative L2 error vs reference".into(),
        "max_relative_error" => "largest relative error".into(),
        "worst_surface_error" => "worst surface's relative error".into(),
        "big_surface_error" => "worst big (≥ 5 % of area) surface's relative error".into(),
        "image_error" => "image relative RMSE (4 × 4 bins, emitters left out)".into(),
        "scene" => "scene".into(),
        "unshot" => "unshot power fraction".into(),
        "elements" => "elements".into(),
        "leaves" => "leaf elements".into(),
        "links" => "links (or matrix entries)".into(),
        "leaf_links" => "leaf links".into(),
        "link_bytes" => "bytes per link".into(),
        "memory_bytes" => "link memory (bytes)".into(),
        "form_factor_evals" => "form-factor evaluations".into(),
        "rays" => "visibility rays".into(),
        "iterations" => "iterations".into(),
        "iterations_to_target" => "iterations to target error".into(),
        "seconds_to_target" => "seconds to target error (s)".into(),
        "final_residual" => "final relative residual".into(),
        "seconds_setup" => "setup time (s)".into(),
        "seconds_refine" => "refinement time (s)".into(),
        "seconds_solve" => "solve time (s)".into(),
        "seconds_total" => "total time (s)".into(),
        "omega" => "relaxation factor ω".into(),
        "eps" => "refinement threshold ε".into(),
        "resolution" => "hemicube resolution (pixels per side)".into(),
        "max_edge" => "longest element edge (scene units)".into(),
        "samples" => "samples per side".into(),
        "tolerance" => "residual tolerance".into(),
        "min_area" => "smallest element area (scene units²)".into(),
        "visibility_samples" => "visibility rays per link".into(),
        other => other.replace('_', " "),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_range_pads_a_single_value_to_a_decade() {
        let (a, b) = axis_range([5.0].into_iter(), true);
        assert!(
            (b / a - 10.0).abs() < 1e-9,
            "a single value spans one decade: {a}..{b}"
        );
    }

    #[test]
    fn both_formats_render() {
        let mut c = Chart::new("t", "x (s)", "y", false, true);
        c.series.push(Series {
            label: "a".into(),
            points: vec![(0.0, 1.0), (1.0, 0.1), (2.0, -1.0)],
            bars: vec![(0.0, 0.5, 1.0, 2.0)],
            colour: None,
        });
        let svg = render_svg(&c).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("x (s)"),
            "{svg:.200}"
        );
        // The log axis labels 1, 2 and 5 × 10ᵏ (0.1 … 2 here), in order, none
        // twice (the y axis's labels come first in plotters' SVG).
        let labels: Vec<&str> = svg
            .split("</text>")
            .filter_map(|t| t.rsplit('>').next())
            .map(str::trim)
            .collect();
        let y = ["0.1", "0.2", "0.5", "1", "2"];
        assert!(labels.windows(5).any(|w| w == y), "{labels:?}");
        assert_eq!(
            labels.iter().filter(|l| **l == "0.1").count(),
            1,
            "{labels:?}"
        );
        let png = render_png(&c).unwrap();
        let img = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), c.size);
        // The series is drawn in its palette colour on a white chart.
        let first = PALETTE[0];
        let blue = image::Rgb([first.0, first.1, first.2]);
        assert!(img.pixels().any(|p| *p == blue), "no series pixels");
        assert!(img.pixels().any(|p| *p == image::Rgb([255, 255, 255])));
    }

    #[test]
    fn log_ticks_cover_partial_decades() {
        let (bold, light) = log_ticks(0.003, 0.2);
        let want = [0.005, 0.01, 0.02, 0.05, 0.1, 0.2];
        assert_eq!(bold.len(), want.len(), "{bold:?}");
        for (b, w) in bold.iter().zip(want) {
            assert!((b - w).abs() < 1e-12 * w, "{bold:?}");
        }
        // Grid lines at every 1 … 9 × 10ᵏ inside, from 0.003 to 0.2.
        assert_eq!(light.len(), 7 + 9 + 2);
        // Within one decade: even steps, four or more of them.
        let (bold, _) = log_ticks(7.0, 17.0);
        assert!(bold.len() >= 4, "{bold:?}");
    }
}
