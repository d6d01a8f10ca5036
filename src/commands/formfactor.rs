//! `radiosity formfactor [SCENE] --from NAME --to NAME` (or `--row NAME`): the
//! form factor between two named surfaces of a scene, area-weighted over their
//! polygons, with visibility, by each kernel asked, with its time.

use super::scene_args::SceneArgs;
use anyhow::{Context, bail};
use clap::Args;
use radiosity::classic::{ClassicKernel, MAX_HEMICUBE_RESOLUTION};
use radiosity::form_factor::gpu::{GpuContext, GpuHemicube};
use radiosity::form_factor::hemicube::NO_SKIP;
use radiosity::form_factor::{
    Cost, Hemicube, HemicubeScratch, Kernel, VisibilityOptions, estimate_counted, visibility,
};
use radiosity::geometry::{Bvh, Polygon};
use radiosity::io::write_atomic;
use radiosity::math::Real;
use radiosity::scene::Scene;
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

/// Options of `radiosity formfactor`.
#[derive(Debug, Args)]
pub struct FormfactorArgs {
    /// The scene.
    #[command(flatten)]
    pub scene: SceneArgs,
    /// The surface the light leaves (an OBJ object or group, or a preset's part).
    #[arg(long, value_name = "NAME", required_unless_present = "row")]
    pub from: Option<String>,
    /// The surface the light arrives at.
    #[arg(long, value_name = "NAME", required_unless_present = "row")]
    pub to: Option<String>,
    /// Print the whole row of this surface (F to every surface) and its sum
    /// instead of one pair.
    #[arg(long, value_name = "NAME", conflicts_with_all = ["from", "to"])]
    pub row: Option<String>,
    /// Kernels, comma-separated: exact, quadrature, disk, hemicube,
    /// gpu-hemicube (the hemicube on graphics hardware) or all (default: all
    /// CPU kernels).
    #[arg(long, default_value = "all")]
    pub method: String,
    /// Hemicube resolution: pixels along the top face (default: 256).
    #[arg(long, default_value_t = 256)]
    pub resolution: usize,
    /// Visibility: k × k jittered segments per polygon pair, 0 for none (default: 4).
    #[arg(long, default_value_t = 4)]
    pub samples: usize,
    /// Quadrature: force this many Gauss–Legendre points per direction on each
    /// source polygon (default: adaptive, the order doubled until two estimates
    /// agree to 1e-9).
    #[arg(long)]
    pub order: Option<usize>,
    /// Hemicube: one hemicube at each of N × N Gauss points of each source polygon;
    /// 1 is the classical hemicube at the polygon's centre (default: 4).
    #[arg(long, default_value_t = 4)]
    pub hemicube_points: usize,
    /// Seed of the visibility jitter (default: 0).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write JSON instead of text: to FILE, or to standard output without one.
    #[arg(long, value_name = "FILE", num_args = 0..=1, default_missing_value = "-")]
    pub json: Option<PathBuf>,
}

/// One method's answer for a pair of surfaces.
#[derive(Debug, Clone, Serialize)]
struct PairResult {
    method: String,
    /// F_{from→to}, visibility included.
    value: Real,
    /// The F-weighted mean visibility of the polygon pairs (ray-cast), or for the
    /// hemicube the ratio of its occluded to its unoccluded value; null where
    /// the unoccluded F is 0 or visibility was not computed.
    visibility: Option<Real>,
    seconds: Real,
    /// The kernel's full name with its parameter (`quadrature:8`).
    kernel: String,
    form_factor_evals: u64,
    rays: u64,
}

#[derive(Debug, Serialize)]
struct PairReport {
    from: String,
    to: String,
    area_from: Real,
    area_to: Real,
    results: Vec<PairResult>,
}

#[derive(Debug, Clone, Serialize)]
struct RowEntry {
    to: String,
    area_to: Real,
    value: Real,
    visibility: Option<Real>,
}

#[derive(Debug, Serialize)]
struct RowResult {
    method: String,
    kernel: String,
    seconds: Real,
    sum: Real,
    form_factor_evals: u64,
    rays: u64,
    row: Vec<RowEntry>,
}

#[derive(Debug, Serialize)]
struct RowReport {
    from: String,
    area_from: Real,
    results: Vec<RowResult>,
}

/// A kernel of `--method`: a CPU kernel, or the hemicube on the GPU.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Method {
    Cpu(Kernel),
    Gpu { resolution: usize },
}

impl Method {
    fn name(&self) -> &'static str {
        match self {
            Method::Cpu(k) => k.name(),
            Method::Gpu { .. } => "gpu-hemicube",
        }
    }

    fn full_name(&self) -> String {
        match self {
            Method::Cpu(k) => k.to_string(),
            Method::Gpu { resolution } => format!("gpu-hemicube:{resolution}"),
        }
    }

    /// True for the hemicubes, whose visibility is their own.
    fn is_hemicube(&self) -> bool {
        matches!(
            self,
            Method::Gpu { .. } | Method::Cpu(Kernel::Hemicube { .. })
        )
    }
}

/// The kernels that `--method` names, with the other options applied.
fn kernels(args: &FormfactorArgs) -> anyhow::Result<Vec<Method>> {
    let mut out = Vec::new();
    for name in args.method.split(',').map(str::trim) {
        // The GPU hemicube is spelt as the classical kernel spells it.
        if ClassicKernel::is_gpu_name(name) {
            let resolution = match ClassicKernel::from_name(name)? {
                // A bare name takes its resolution from --resolution.
                ClassicKernel::GpuHemicube { .. } if !name.contains(':') => args.resolution,
                ClassicKernel::GpuHemicube { resolution } => resolution,
                _ => bail!("unknown kernel `{name}`: the GPU kernel is gpu-hemicube[:N]"),
            };
            out.push(Method::Gpu { resolution });
            continue;
        }
        if name.eq_ignore_ascii_case("all") {
            out.extend(
                [
                    Kernel::Exact,
                    args.order
                        .map_or(Kernel::AdaptiveQuadrature, |order| Kernel::Quadrature {
                            order,
                        }),
                    Kernel::Disk,
                    Kernel::Hemicube {
                        resolution: args.resolution,
                    },
                ]
                .map(Method::Cpu),
            );
            continue;
        }
        let k: Kernel = name.parse()?;
        // A bare name takes its parameter from --order / --resolution.
        out.push(Method::Cpu(match k {
            Kernel::AdaptiveQuadrature => {
                args.order
                    .map_or(Kernel::AdaptiveQuadrature, |order| Kernel::Quadrature {
                        order,
                    })
            }
            Kernel::Hemicube { .. } if !name.contains(':') => Kernel::Hemicube {
                resolution: args.resolution,
            },
            k => k,
        }));
    }
    out.dedup();
    Ok(out)
}

/// What the kernels need from the scene: the polygons, the BVH, each polygon's
/// surface, the surface names and areas.
struct Setup {
    polygons: Vec<Polygon>,
    surface_of: Vec<u32>,
    names: Vec<String>,
    areas: Vec<Real>,
    bvh: Bvh,
}

impl Setup {
    fn new(scene: &Scene) -> Setup {
        let polygons = scene.polygons();
        let bvh = Bvh::build(&polygons);
        Setup {
            surface_of: scene.patches.iter().map(|p| p.surface).collect(),
            names: scene.surfaces.iter().map(|s| s.name.clone()).collect(),
            areas: scene.surface_areas(),
            polygons,
            bvh,
        }
    }

    fn surface(&self, name: &str) -> anyhow::Result<u32> {
        match self.names.iter().position(|n| n == name) {
            Some(i) => Ok(i as u32),
            None => bail!(
                "no surface named `{name}` in this scene; its surfaces are: {}",
                self.names.join(", ")
            ),
        }
    }

    fn patches_of(&self, surface: u32) -> Vec<usize> {
        (0..self.polygons.len())
            .filter(|&p| self.surface_of[p] == surface)
            .collect()
    }
}

/// Per receiving surface: Σ_p A_p Σ_q F_pq (V_pq) and the same without visibility,
/// summed over the source polygons `from` (in index order), and the cost.
struct Sums {
    occluded: Vec<Real>,
    free: Vec<Real>,
    cost: Cost,
}

/// The area-weighted sums of `kernel` from the polygons `from` to every surface
/// (or only to the polygons of `only`, when given).
fn sums(
    setup: &Setup,
    from: &[usize],
    only: Option<u32>,
    method: &Method,
    args: &FormfactorArgs,
) -> anyhow::Result<Sums> {
    let kernel = match *method {
        Method::Cpu(kernel) => kernel,
        Method::Gpu { resolution } => return gpu_sums(setup, from, only, resolution, args),
    };
    let surfaces = setup.names.len();
    let opts = VisibilityOptions {
        samples: args.samples,
        seed: args.seed,
    };
    let per_source: Vec<Sums> = match kernel {
        Kernel::Hemicube { resolution } => {
            let cube = Hemicube::new(resolution);
            from.par_iter()
                .map_init(HemicubeScratch::default, |scratch, &p| {
                    let mut cost = Cost::default();
                    let a = setup.polygons[p].area();
                    let mut out = vec![0.0; setup.polygons.len()];
                    let mut occluded = vec![0.0; surfaces];
                    let mut free = vec![0.0; surfaces];
                    cube.polygon_row_into(
                        &setup.polygons,
                        p,
                        args.hemicube_points,
                        scratch,
                        &mut out,
                        &mut cost,
                    );
                    for (q, f) in out.iter().enumerate() {
                        occluded[setup.surface_of[q] as usize] += a * f;
                    }
                    // The unoccluded value: the same hemicubes seeing only the
                    // receiving surface's polygons (and the source, skipped).
                    if let Some(to) = only {
                        let mut ids: Vec<usize> = setup
                            .surface_of
                            .iter()
                            .enumerate()
                            .filter(|&(q, &s)| s == to && q != p)
                            .map(|(q, _)| q)
                            .collect();
                        ids.insert(0, p);
                        let subset: Vec<Polygon> = ids.iter().map(|&q| setup.polygons[q]).collect();
                        let mut sub = vec![0.0; subset.len()];
                        cube.polygon_row_into(
                            &subset,
                            0,
                            args.hemicube_points,
                            scratch,
                            &mut sub,
                            &mut cost,
                        );
                        free[to as usize] += a * sub.iter().sum::<Real>();
                    }
                    Sums {
                        occluded,
                        free,
                        cost,
                    }
                })
                .collect()
        }
        _ => from
            .par_iter()
            .map(|&p| {
                let mut cost = Cost::default();
                let a = setup.polygons[p].area();
                let mut occluded = vec![0.0; surfaces];
                let mut free = vec![0.0; surfaces];
                for (q, poly) in setup.polygons.iter().enumerate() {
                    let s = setup.surface_of[q];
                    if q == p || only.is_some_and(|o| o != s) {
                        continue;
                    }
                    let f = estimate_counted(&setup.polygons[p], poly, &kernel, &mut cost);
                    if f <= 0.0 {
                        continue;
                    }
                    let v = if args.samples == 0 {
                        1.0
                    } else {
                        visibility(
                            &setup.bvh,
                            &setup.polygons[p],
                            p as u32,
                            poly,
                            q as u32,
                            &opts,
                            &mut cost,
                        )
                    };
                    occluded[s as usize] += a * f * v;
                    free[s as usize] += a * f;
                }
                Sums {
                    occluded,
                    free,
                    cost,
                }
            })
            .collect(),
    };
    Ok(reduce(per_source, surfaces))
}

/// The hemicube sums on the GPU: every source's hemicubes in one batched
/// run over the whole scene, and for the unoccluded value a second run over
/// the receiving surface's polygons alone (what the CPU's subset hemicube
/// sees: the source is left out there, and coplanar with its own hemicubes
/// here). Per source in index order, as the CPU's.
fn gpu_sums(
    setup: &Setup,
    from: &[usize],
    only: Option<u32>,
    resolution: usize,
    args: &FormfactorArgs,
) -> anyhow::Result<Sums> {
    let surfaces = setup.names.len();
    let n = setup.polygons.len();
    let mut cost = Cost::default();
    let context = GpuContext::new()?;
    let gpu = GpuHemicube::with_context(context.clone(), &setup.polygons, resolution)?;
    let mut rows = vec![0.0; from.len() * n];
    gpu.polygon_rows_into(from, args.hemicube_points, &mut rows, &mut cost)?;
    let mut free_rows = Vec::new();
    let mut targets = 0;
    if let Some(to) = only {
        let members = setup.patches_of(to);
        let subset: Vec<Polygon> = members.iter().map(|&q| setup.polygons[q]).collect();
        targets = subset.len();
        let gpu_to = GpuHemicube::with_context(context, &subset, resolution)?;
        // A source inside the receiving surface is left out, as the CPU's subset leaves it.
        let sources: Vec<(Polygon, u32)> = from
            .iter()
            .map(|&p| {
                let skip = members.iter().position(|&q| q == p);
                (setup.polygons[p], skip.map_or(NO_SKIP, |k| k as u32))
            })
            .collect();
        free_rows = vec![0.0; from.len() * targets];
        gpu_to.source_rows_into(&sources, args.hemicube_points, &mut free_rows, &mut cost)?;
    }
    let per_source = from.iter().enumerate().map(|(k, &p)| {
        let a = setup.polygons[p].area();
        let mut occluded = vec![0.0; surfaces];
        let mut free = vec![0.0; surfaces];
        for (q, f) in rows[k * n..(k + 1) * n].iter().enumerate() {
            occluded[setup.surface_of[q] as usize] += a * f;
        }
        if let Some(to) = only {
            let sub = &free_rows[k * targets..(k + 1) * targets];
            free[to as usize] += a * sub.iter().sum::<Real>();
        }
        Sums {
            occluded,
            free,
            cost: Cost::default(),
        }
    });
    let mut total = reduce(per_source, surfaces);
    total.cost = cost;
    Ok(total)
}

/// Sums per source reduced in source order, so the totals do not depend on
/// the thread count.
fn reduce(per_source: impl IntoIterator<Item = Sums>, surfaces: usize) -> Sums {
    let mut total = Sums {
        occluded: vec![0.0; surfaces],
        free: vec![0.0; surfaces],
        cost: Cost::default(),
    };
    for s in per_source {
        for (t, v) in total.occluded.iter_mut().zip(&s.occluded) {
            *t += v;
        }
        for (t, v) in total.free.iter_mut().zip(&s.free) {
            *t += v;
        }
        total.cost += s.cost;
    }
    total
}

fn ratio(occluded: Real, free: Real) -> Option<Real> {
    (free > 0.0).then(|| occluded / free)
}

/// Runs `formfactor`.
pub fn run(args: &FormfactorArgs) -> anyhow::Result<()> {
    if args.resolution < 2 {
        bail!("--resolution must be at least 2 (got {})", args.resolution);
    }
    if args.order == Some(0) || args.hemicube_points == 0 {
        bail!("--order and --hemicube-points must be at least 1");
    }
    let kernels = kernels(args)?;
    for k in &kernels {
        if let Method::Cpu(Kernel::Hemicube { resolution }) | Method::Gpu { resolution } = *k
            && resolution > MAX_HEMICUBE_RESOLUTION
        {
            bail!(
                "`{}`: the hemicube resolution must be at most {MAX_HEMICUBE_RESOLUTION}",
                k.full_name()
            );
        }
    }
    let scene = args.scene.load_geometry()?;
    let setup = Setup::new(&scene);
    let json = if let Some(name) = &args.row {
        let from = setup.surface(name)?;
        let sources = setup.patches_of(from);
        let area_from = setup.areas[from as usize];
        let mut results = Vec::new();
        for kernel in &kernels {
            let start = Instant::now();
            let s = sums(&setup, &sources, None, kernel, args)?;
            let seconds = start.elapsed().as_secs_f64();
            let row: Vec<RowEntry> = (0..setup.names.len())
                .map(|j| RowEntry {
                    to: setup.names[j].clone(),
                    area_to: setup.areas[j],
                    value: s.occluded[j] / area_from,
                    visibility: if kernel.is_hemicube() {
                        None
                    } else {
                        ratio(s.occluded[j], s.free[j])
                    },
                })
                .collect();
            results.push(RowResult {
                method: kernel.name().to_string(),
                kernel: kernel.full_name(),
                seconds,
                sum: row.iter().map(|e| e.value).sum(),
                form_factor_evals: s.cost.form_factor_evals,
                rays: s.cost.rays,
                row,
            });
        }
        let report = RowReport {
            from: name.clone(),
            area_from,
            results,
        };
        if args.json.is_none() {
            print!("{}", row_text(&scene.name, &report));
        }
        serde_json::to_vec_pretty(&report)?
    } else {
        let (from_name, to_name) = (
            args.from.clone().context("--from NAME is required")?,
            args.to.clone().context("--to NAME is required")?,
        );
        let (from, to) = (setup.surface(&from_name)?, setup.surface(&to_name)?);
        let sources = setup.patches_of(from);
        let area_from = setup.areas[from as usize];
        let mut results = Vec::new();
        for kernel in &kernels {
            let start = Instant::now();
            let s = sums(&setup, &sources, Some(to), kernel, args)?;
            let seconds = start.elapsed().as_secs_f64();
            let (occ, free) = (s.occluded[to as usize], s.free[to as usize]);
            results.push(PairResult {
                method: kernel.name().to_string(),
                value: occ / area_from,
                visibility: if args.samples == 0 && !kernel.is_hemicube() {
                    None
                } else {
                    ratio(occ, free)
                },
                seconds,
                kernel: kernel.full_name(),
                form_factor_evals: s.cost.form_factor_evals,
                rays: s.cost.rays,
            });
        }
        let report = PairReport {
            from: from_name,
            to: to_name,
            area_from,
            area_to: setup.areas[to as usize],
            results,
        };
        if args.json.is_none() {
            print!("{}", pair_text(&scene.name, &report));
        }
        serde_json::to_vec_pretty(&report)?
    };
    match &args.json {
        None => {}
        Some(path) if path.as_os_str() == "-" => {
            println!("{}", String::from_utf8_lossy(&json));
        }
        Some(path) => {
            write_atomic(path, &json).with_context(|| format!("writing {}", path.display()))?;
            eprintln!("wrote {}", path.display());
        }
    }
    Ok(())
}

fn opt(v: Option<Real>) -> String {
    v.map_or_else(|| "-".to_string(), |v| format!("{v:.6}"))
}

fn pair_text(scene: &str, r: &PairReport) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{scene}: F({} → {})   area {} → {}",
        r.from, r.to, r.area_from, r.area_to
    );
    let _ = writeln!(
        o,
        "{:<16} {:>14} {:>10} {:>10} {:>12} {:>10}",
        "method", "F", "V", "seconds", "evals", "rays"
    );
    for x in &r.results {
        let _ = writeln!(
            o,
            "{:<16} {:>14.9} {:>10} {:>10.4} {:>12} {:>10}",
            x.kernel,
            x.value,
            opt(x.visibility),
            x.seconds,
            x.form_factor_evals,
            x.rays
        );
    }
    o
}

fn row_text(scene: &str, r: &RowReport) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let _ = writeln!(o, "{scene}: row of {} (area {})", r.from, r.area_from);
    let _ = write!(o, "{:<24}", "to");
    for x in &r.results {
        let _ = write!(o, " {:>14}", x.kernel);
    }
    let _ = writeln!(o);
    let rows = r.results.first().map_or(0, |x| x.row.len());
    for j in 0..rows {
        let _ = write!(o, "{:<24}", r.results[0].row[j].to);
        for x in &r.results {
            let _ = write!(o, " {:>14.9}", x.row[j].value);
        }
        let _ = writeln!(o);
    }
    for (label, f) in [
        (
            "sum",
            &(|x: &RowResult| format!("{:.9}", x.sum)) as &dyn Fn(&RowResult) -> String,
        ),
        ("seconds", &|x: &RowResult| format!("{:.4}", x.seconds)),
        ("evals", &|x: &RowResult| x.form_factor_evals.to_string()),
        ("rays", &|x: &RowResult| x.rays.to_string()),
    ] {
        let _ = write!(o, "{label:<24}");
        for x in &r.results {
            let _ = write!(o, " {:>14}", f(x));
        }
        let _ = writeln!(o);
    }
    o
}
