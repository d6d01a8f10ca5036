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

/// How a series is coloured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Colour {
    /// The palette entry at the series' position in the chart.
    #[default]
    Auto,
    /// A fixed palette entry, so that one method keeps its colour across the
    /// charts of a spec.
    Palette(usize),
    /// A point in [0, 1] on a sequential scale (viridis, dark to light), for
    /// the values of one swept parameter: neighbouring values get
    /// neighbouring shades.
    Ramp(f64),
}

/// One named line of points.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// The legend entry.
    pub label: String,
    /// The points, drawn in order.
    pub points: Vec<(f64, f64)>,
    /// Error bars (x, low, middle, high): a vertical stroke from low to high
    /// with caps, and a dot at the middle.
    pub bars: Vec<(f64, f64, f64, f64)>,
    /// Its colour.
    pub colour: Colour,
    /// The panel it is drawn in (an index into [`Chart::facets`]; 0 when the
    /// chart has one panel).
    pub facet: usize,
    /// Drawn dashed and without point marks: a guide line, not data
    /// (default: false).
    pub dashed: bool,
}

/// A dashed level a chart marks: below it the data are the reference's noise.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    /// The legend entry.
    pub label: String,
    /// (x from, x to, y) segments: one across the chart, or one per category.
    pub segments: Vec<(f64, f64, f64)>,
    /// The panel each segment is drawn in (empty: every segment in every
    /// panel).
    pub segment_facets: Vec<usize>,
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
    /// Panel titles (default: none, one panel): given, the chart is a grid of
    /// small panels with shared axes, one per title, each drawing the series
    /// whose `facet` is its index, and one legend beside them.
    pub facets: Vec<String>,
    /// Lines printed under the chart, e.g. the cells that failed and are not
    /// drawn (default: none).
    pub notes: Vec<String>,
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
            facets: Vec::new(),
            notes: Vec::new(),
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

/// How many colours [`Colour::Palette`] indexes before it wraps.
pub const PALETTE_LEN: usize = 20;

/// Twenty distinguishable colours (the "tab10" palette, then its darker
/// variants), cycled.
const PALETTE: [RGBColor; PALETTE_LEN] = [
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

/// The colour series `i` of `chart` is drawn in.
fn colour_of(chart: &Chart, i: usize) -> RGBColor {
    match chart.series[i].colour {
        Colour::Auto => PALETTE[i % PALETTE.len()],
        Colour::Palette(k) => PALETTE[k % PALETTE.len()],
        // Viridis up to 0.85: its last stretch is too light on white.
        Colour::Ramp(t) => ViridisRGB.get_color((0.85 * t.clamp(0.0, 1.0)) as f32),
    }
}

/// What a legend entry shows beside its label.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Swatch {
    Line,
    Point,
    Dash,
}

/// One legend entry per distinct series label (facets repeat them), then the
/// level's.
fn legend_entries(chart: &Chart) -> Vec<(String, RGBColor, Swatch)> {
    let swatch = if chart.points_only {
        Swatch::Point
    } else {
        Swatch::Line
    };
    let mut entries: Vec<(String, RGBColor, Swatch)> = Vec::new();
    for (i, s) in chart.series.iter().enumerate() {
        if !entries.iter().any(|e| e.0 == s.label) {
            let swatch = if s.dashed { Swatch::Dash } else { swatch };
            entries.push((s.label.clone(), colour_of(chart, i), swatch));
        }
    }
    if let Some(level) = &chart.level {
        entries.push((level.label.clone(), LEVEL_GREY, Swatch::Dash));
    }
    entries
}

/// `count` dashes along the segment from `p` to `q`, each `duty` of its
/// share of the segment, evenly spaced in the axes' own scale (`log`: x, y).
fn dashes(
    p: (f64, f64),
    q: (f64, f64),
    count: usize,
    duty: f64,
    log: (bool, bool),
    style: ShapeStyle,
) -> impl Iterator<Item = PathElement<(f64, f64)>> {
    let lerp = |a: f64, b: f64, t: f64, log: bool| {
        if log {
            (a.ln() + t * (b.ln() - a.ln())).exp()
        } else {
            a + t * (b - a)
        }
    };
    let at = move |t: f64| (lerp(p.0, q.0, t, log.0), lerp(p.1, q.1, t, log.1));
    let n = count as f64;
    (0..count).map(move |d| {
        let t = d as f64 / n;
        PathElement::new(vec![at(t), at(t + duty / n)], style)
    })
}

/// The dashed level's colour.
const LEVEL_GREY: RGBColor = RGBColor(90, 90, 90);

/// Legend text size in pixels, and the height of one entry.
const LEGEND_FONT: u32 = 14;
const LEGEND_ROW: u32 = 20;

/// The legend box's size in pixels (about 0.55 em per character).
fn legend_size(entries: &[(String, RGBColor, Swatch)]) -> (u32, u32) {
    let chars = entries
        .iter()
        .map(|e| e.0.chars().count())
        .max()
        .unwrap_or(0);
    let w = 46 + (0.55 * LEGEND_FONT as f64 * chars as f64).ceil() as u32;
    (w, LEGEND_ROW * entries.len() as u32 + 12)
}

/// The corner of the plot area where a legend box of `box_px` (in a plot
/// area of `plot_px`) covers no data (the drawable `data` and `bars`): no point, bar end, line midpoint or
/// level dash. `None` when every corner has data, and the legend goes
/// beside the chart.
fn free_corner(
    chart: &Chart,
    data: &[(String, Vec<(f64, f64)>)],
    bars: &[Vec<(f64, f64, f64, f64)>],
    (x_span, y_span): ((f64, f64), (f64, f64)),
    box_px: (u32, u32),
    plot_px: (f64, f64),
) -> Option<SeriesLabelPosition> {
    let unit = |v: f64, (a, b): (f64, f64), log: bool| {
        if log {
            (v.ln() - a.ln()) / (b.ln() - a.ln())
        } else {
            (v - a) / (b - a)
        }
    };
    // The box in unit coordinates, with a margin for the markers' radius.
    let fw = (box_px.0 as f64 + 20.0) / plot_px.0.max(1.0);
    let fh = (box_px.1 as f64 + 20.0) / plot_px.1.max(1.0);
    if fw > 0.6 || fh > 0.6 {
        return None;
    }
    let mut marks: Vec<(f64, f64)> = Vec::new();
    for (_, pts) in data {
        marks.extend(pts.iter().copied());
        marks.extend(
            pts.windows(2)
                .map(|w| (0.5 * (w[0].0 + w[1].0), 0.5 * (w[0].1 + w[1].1))),
        );
    }
    for b in bars.iter().flatten() {
        marks.extend([(b.0, b.1), (b.0, b.3)]);
    }
    if let Some(level) = &chart.level {
        for &(x0, x1, y) in &level.segments {
            marks.extend((0..=10).map(|k| (x0 + (x1 - x0) * k as f64 / 10.0, y)));
        }
    }
    let units: Vec<(f64, f64)> = marks
        .iter()
        .filter(|&&(x, y)| chart.drawable(x, y))
        .map(|&(x, y)| (unit(x, x_span, chart.log_x), unit(y, y_span, chart.log_y)))
        .collect();
    // Corners in order of preference.
    let corners = [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerLeft, false, false),
        (SeriesLabelPosition::LowerRight, true, false),
    ];
    corners.into_iter().find_map(|(pos, right, upper)| {
        let covered = units.iter().any(|&(u, v)| {
            (if right { u > 1.0 - fw } else { u < fw })
                && (if upper { v > 1.0 - fh } else { v < fh })
        });
        (!covered).then_some(pos)
    })
}

/// A log-axis tick label: only at 1, 2 and 5 × 10ᵏ, so labels never crowd
/// the top of a decade.
fn tick_log(v: f64) -> String {
    if v <= 0.0 {
        return String::new();
    }
    tick(v)
}

/// Height in pixels below the x axis for its ticks and description; with
/// categories, room for the longest name hanging upright (about 7 px a
/// character at 13 px).
fn x_label_area(chart: &Chart, small: bool) -> u32 {
    let longest = chart.x_categories.iter().map(|c| c.chars().count()).max();
    match longest {
        Some(n) => 34 + 7 * n as u32,
        None if small => 40,
        None => 52,
    }
}

/// How one panel is drawn.
struct PanelStyle<'a> {
    /// Its caption, and the caption's size in pixels.
    caption: (&'a str, f64),
    /// Small fonts and label areas, for a grid of panels.
    small: bool,
    /// Where plotters draws the legend inside the panel (none: no legend).
    legend: Option<SeriesLabelPosition>,
    /// Whether the axes carry their descriptions.
    x_desc: bool,
    y_desc: bool,
    /// The panel's index in a grid (`None`: the chart's only panel).
    facet: Option<usize>,
}

/// The data of one panel: the series indices it draws, with their drawable
/// points and bars.
struct PanelData<'a> {
    series: &'a [usize],
    points: &'a [(String, Vec<(f64, f64)>)],
    bars: &'a [Vec<(f64, f64, f64, f64)>],
}

fn draw_on<DB, X, Y>(
    root: &DrawingArea<DB, Shift>,
    chart: &Chart,
    data: &PanelData,
    (x, y_span): (X, (f64, f64)),
    y: Y,
    style: &PanelStyle,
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
    let (label_px, desc_px) = if style.small { (11, 12) } else { (15, 17) };
    let x_area = x_label_area(chart, style.small);
    let mut ctx = ChartBuilder::on(root)
        .caption(style.caption.0, ("sans-serif", style.caption.1))
        .margin(if style.small { 8 } else { 14 })
        .x_label_area_size(x_area)
        .y_label_area_size(if style.small { 58 } else { 78 })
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
        if style.small { 5 } else { 10 }
    } else {
        categories.len()
    })
    .y_labels(if style.small { 6 } else { 10 })
    .x_label_formatter(&x_tick)
    .y_label_formatter(&y_tick)
    .label_style(("sans-serif", label_px))
    .axis_desc_style(("sans-serif", desc_px))
    .light_line_style(RGBColor(235, 235, 235));
    if style.x_desc {
        mesh.x_desc(&chart.x_label);
    }
    if style.y_desc {
        mesh.y_desc(&chart.y_label);
    }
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
    for &i in data.series {
        let (label, pts) = &data.points[i];
        let color = colour_of(chart, i);
        if chart.series[i].dashed {
            // A guide: eight dashes per segment, even in log axes.
            let strokes = pts
                .windows(2)
                .flat_map(|w| dashes(w[0], w[1], 8, 0.5, (log_x, log_y), color.stroke_width(2)));
            ctx.draw_series(strokes)
                .map_err(e)?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 8, y)], color.stroke_width(2))
                });
            continue;
        }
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
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(3))
            });
        // Mark the points of short series, where a line alone hides them.
        if pts.len() <= 40 {
            ctx.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(e)?;
        }
    }
    // Error bars: the range of repeated runs, in the series' colour.
    for &i in data.series {
        let color = colour_of(chart, i);
        ctx.draw_series(data.bars[i].iter().map(|&(x, lo, mid, hi)| {
            ErrorBar::new_vertical(x, lo, mid, hi, color.filled().stroke_width(1), 8)
        }))
        .map_err(e)?;
    }
    if let Some(level) = &chart.level {
        let segments: Vec<_> = level
            .segments
            .iter()
            .enumerate()
            .filter(|&(k, _)| {
                level.segment_facets.is_empty() || Some(level.segment_facets[k]) == style.facet
            })
            .map(|(_, s)| s)
            .filter(|&&(x0, x1, y)| chart.drawable(x0, y) && chart.drawable(x1, y))
            .collect();
        for (k, &&(x0, x1, y)) in segments.iter().enumerate() {
            // Ten strokes along the segment (in log x where the axis is).
            let strokes = dashes(
                (x0, y),
                (x1, y),
                10,
                0.6,
                (log_x, false),
                LEVEL_GREY.stroke_width(2),
            );
            let drawn = ctx.draw_series(strokes).map_err(e)?;
            if k == 0 {
                drawn.label(&level.label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 8, y)], LEVEL_GREY.stroke_width(2))
                });
            }
        }
    }
    if let Some(position) = style.legend.clone() {
        ctx.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", LEGEND_FONT))
            .position(position)
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// Draws one panel on `area`, with the axes' scales the chart asks for.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    chart: &Chart,
    data: &PanelData,
    (xs, ys): ((f64, f64), (f64, f64)),
    style: &PanelStyle,
) -> Result<(), String> {
    let ((x0, x1), (y0, y1)) = (xs, ys);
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
        (false, false) => draw_on(area, chart, data, (x0..x1, ys), y0..y1, style),
        (true, false) => draw_on(area, chart, data, (log(x0, x1), ys), y0..y1, style),
        (false, true) => draw_on(area, chart, data, (x0..x1, ys), log(y0, y1), style),
        (true, true) => draw_on(area, chart, data, (log(x0, x1), ys), log(y0, y1), style),
    }
}

/// The legend drawn by hand in a strip beside the chart.
fn draw_legend_strip<DB: DrawingBackend>(
    strip: &DrawingArea<DB, Shift>,
    entries: &[(String, RGBColor, Swatch)],
    top: i32,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (w, _) = strip.dim_in_pixel();
    let h = LEGEND_ROW as i32 * entries.len() as i32 + 12;
    strip
        .draw(&Rectangle::new(
            [(0, top), (w as i32 - 8, top + h)],
            BLACK.stroke_width(1),
        ))
        .map_err(e)?;
    let font = ("sans-serif", LEGEND_FONT)
        .into_font()
        .into_text_style(strip)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (k, (label, colour, swatch)) in entries.iter().enumerate() {
        let y = top + 16 + LEGEND_ROW as i32 * k as i32;
        let (x, c) = (8, *colour);
        match swatch {
            Swatch::Line => strip.draw(&PathElement::new(
                vec![(x, y), (x + 22, y)],
                c.stroke_width(3),
            )),
            Swatch::Point => strip.draw(&Circle::new((x + 11, y), 4, c.filled())),
            Swatch::Dash => strip.draw(&PathElement::new(
                vec![(x, y), (x + 8, y)],
                c.stroke_width(2),
            )),
        }
        .map_err(e)?;
        strip
            .draw(&Text::new(label.clone(), (x + 30, y), font.clone()))
            .map_err(e)?;
    }
    Ok(())
}

/// `text` broken at spaces into lines of at most `width` characters (a
/// longer word stands alone); continuation lines are indented.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split(' ') {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            lines.push(std::mem::replace(&mut line, "    ".to_string()));
        }
        if !line.is_empty() && !line.ends_with("    ") {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.trim().is_empty() {
        lines.push(line);
    }
    lines
}

/// Height in pixels of one note line under the chart.
const NOTE_ROW: u32 = 18;

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, chart: &Chart) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let data = chart.clean();
    let bars = chart.clean_bars();
    let (x0, x1) = if chart.x_categories.is_empty() {
        axis_range(
            data.iter().flat_map(|s| s.1.iter().map(|p| p.0)),
            chart.log_x,
        )
    } else {
        (-0.5, chart.x_categories.len() as f64 - 0.5)
    };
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
    let spans = ((x0, x1), (y0, y1));
    let (w, h) = root.dim_in_pixel();
    // Notes wrapped to the chart's width (13 px text, about 0.55 em a character).
    let per_line = ((w as f64 - 28.0) / (0.55 * 13.0)).max(20.0) as usize;
    let notes: Vec<String> = chart.notes.iter().flat_map(|n| wrap(n, per_line)).collect();
    let notes_h = if notes.is_empty() {
        0
    } else {
        NOTE_ROW * notes.len() as u32 + 10
    };
    let (body, footer) = root.split_vertically(h.saturating_sub(notes_h));
    let entries = legend_entries(chart);
    let box_px = legend_size(&entries);
    let title_px = caption_size(&chart.title, w);
    let corner = if chart.facets.is_empty() && !entries.is_empty() {
        // The plot area inside the axes' label areas and the caption.
        let plot_px = (
            w as f64 - 78.0 - 28.0,
            (h - notes_h) as f64 - x_label_area(chart, false) as f64 - title_px - 38.0,
        );
        free_corner(chart, &data, &bars, spans, box_px, plot_px)
    } else {
        None
    };
    let outside = !entries.is_empty() && corner.is_none();
    let strip_w = if outside { box_px.0 + 16 } else { 0 };
    let (plot_area, strip) = body.split_horizontally(w.saturating_sub(strip_w));
    let all: Vec<usize> = (0..chart.series.len()).collect();
    if chart.facets.is_empty() {
        let data = PanelData {
            series: &all,
            points: &data,
            bars: &bars,
        };
        let style = PanelStyle {
            caption: (&chart.title, title_px),
            small: false,
            legend: corner,
            x_desc: true,
            y_desc: true,
            facet: None,
        };
        panel(&plot_area, chart, &data, spans, &style)?;
    } else {
        let (head, grid) = plot_area.split_vertically(title_px as u32 + 16);
        let title = ("sans-serif", title_px)
            .into_font()
            .into_text_style(&head)
            .pos(Pos::new(HPos::Center, VPos::Top));
        head.draw(&Text::new(
            chart.title.clone(),
            (head.dim_in_pixel().0 as i32 / 2, 6),
            title,
        ))
        .map_err(e)?;
        let n = chart.facets.len();
        let cols = (n as f64).sqrt().ceil() as usize;
        let rows = n.div_ceil(cols);
        for (k, area) in grid.split_evenly((rows, cols)).iter().enumerate().take(n) {
            let members: Vec<usize> = all
                .iter()
                .copied()
                .filter(|&i| chart.series[i].facet == k)
                .collect();
            let data = PanelData {
                series: &members,
                points: &data,
                bars: &bars,
            };
            let style = PanelStyle {
                caption: (&chart.facets[k], 14.0),
                small: true,
                legend: None,
                x_desc: k + cols >= n,
                y_desc: k % cols == 0,
                facet: Some(k),
            };
            panel(area, chart, &data, spans, &style)?;
        }
    }
    let note_font = ("sans-serif", 13).into_font().into_text_style(&footer);
    for (k, note) in notes.iter().enumerate() {
        footer
            .draw(&Text::new(
                note.clone(),
                (14, 2 + (NOTE_ROW * k as u32) as i32),
                note_font.clone(),
            ))
            .map_err(e)?;
    }
    if outside {
        draw_legend_strip(&strip, &entries, 16 + title_px as i32)?;
    }
    root.present().map_err(e)?;
    Ok(())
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
            ..Series::default()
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
            ..Series::default()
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
