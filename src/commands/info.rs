//! `radiosity info [SCENE] [--json]`: what is in a scene.

use super::scene_args::SceneArgs;
use clap::Args;
use radiosity::math::Rgb;
use radiosity::scene::summary::{Summary, summarize};

/// Print a scene's polygon counts, area, bounds, surfaces, materials and emitters.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The scene.
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `info`.
pub fn run(args: &InfoArgs) -> anyhow::Result<()> {
    let scene = args.scene.load()?;
    let summary = summarize(&scene);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print!("{}", text(&summary));
    }
    Ok(())
}

fn rgb(c: Rgb) -> String {
    format!("({}, {}, {})", g(c.r()), g(c.g()), g(c.b()))
}

/// A number in 6 significant digits, without trailing zeros.
fn g(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let s = format!("{x:.6e}");
    let v: f64 = s.parse().unwrap_or(x);
    if (1e-4..1e7).contains(&v.abs()) {
        let digits = (5 - v.abs().log10().floor() as i32).max(0) as usize;
        let t = format!("{v:.digits$}");
        if t.contains('.') {
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            t
        }
    } else {
        format!("{v:e}")
    }
}

fn text(s: &Summary) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let _ = writeln!(o, "scene      {}", s.scene);
    let _ = writeln!(
        o,
        "polygons   {} ({} triangles, {} quads)",
        s.polygons, s.triangles, s.quads
    );
    let _ = writeln!(o, "total area {}", g(s.total_area));
    let [a, b] =
        [s.bbox.min, s.bbox.max].map(|p| format!("({}, {}, {})", g(p[0]), g(p[1]), g(p[2])));
    let _ = writeln!(o, "bbox       {a} to {b}");
    if let Some(c) = &s.camera {
        let _ = writeln!(
            o,
            "camera     eye ({}, {}, {}), look-at ({}, {}, {}), fov {}°",
            g(c.eye[0]),
            g(c.eye[1]),
            g(c.eye[2]),
            g(c.look_at[0]),
            g(c.look_at[1]),
            g(c.look_at[2]),
            g(c.fov_y_degrees)
        );
    }
    let w = s
        .surfaces
        .iter()
        .map(|x| x.name.len())
        .max()
        .unwrap_or(0)
        .max(7);
    let _ = writeln!(
        o,
        "\n{:w$}  {:>12}  {:>8}  material(s)",
        "surface", "area", "polygons"
    );
    for x in &s.surfaces {
        let _ = writeln!(
            o,
            "{:w$}  {:>12}  {:>8}  {}",
            x.name,
            g(x.area),
            x.polygons,
            x.materials.join(", ")
        );
    }
    let _ = writeln!(o, "\nmaterials");
    for m in &s.materials {
        let _ = write!(o, "  {}: ρ = {}", m.name, rgb(m.reflectance));
        if !m.emission.is_black() {
            let _ = write!(o, ", Le = {}", rgb(m.emission));
        }
        let _ = writeln!(o);
    }
    let _ = writeln!(o, "\nemitters");
    if s.emitters.is_empty() {
        let _ = writeln!(o, "  none");
    }
    for e in &s.emitters {
        let _ = writeln!(
            o,
            "  {} ({}): Le = {}, area {}, power π·Le·A = {}",
            e.surface,
            e.material,
            rgb(e.emission),
            g(e.area),
            rgb(e.power)
        );
    }
    let _ = writeln!(o, "emitted power Σ π·Le·A = {}", rgb(s.emitted_power));
    o
}
