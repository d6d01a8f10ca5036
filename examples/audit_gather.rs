//! Audits a hierarchical solve's gather over a region: per source patch,
//! what the solve's links deliver to the region's leaves against an
//! independent gather of the same radiosity (`hierarchy::audit_gather`).
//!
//! ```text
//! cargo run --release --example audit_gather -- SCENE MIN MAX [POINTS RAYS]
//! cargo run --release --example audit_gather -- \
//!     experiments/scenes/gap_cabinet/gap_cabinet.obj -0.01,0,0.55 0.01,2,0.8
//! ```
//!
//! SCENE is a preset or an OBJ path; MIN and MAX are the corners x,y,z of
//! the box the receiver leaves' centroids lie in; POINTS and RAYS the
//! independent gather's k and m (default 4 and 2). The solve runs at the
//! hierarchical defaults. Figures are irradiance summed over the channels,
//! W·m⁻², area-weighted over the region's leaves.

use radiosity::geometry::Aabb;
use radiosity::hierarchy::{self, AuditOptions, HierarchyConfig};
use radiosity::math::{Real, Rgb, Vec3};
use radiosity::scene::{self, SceneSpec};
use std::process::ExitCode;

fn corner(s: &str) -> Result<Vec3, String> {
    let v: Vec<Real> = s
        .split(',')
        .map(|x| x.trim().parse::<Real>().map_err(|e| format!("`{s}`: {e}")))
        .collect::<Result<_, _>>()?;
    match v[..] {
        [x, y, z] => Ok(Vec3::new(x, y, z)),
        _ => Err(format!("`{s}`: want x,y,z")),
    }
}

fn run(args: &[String]) -> Result<(), String> {
    let [scene_arg, lo, hi, rest @ ..] = args else {
        return Err("usage: audit_gather SCENE MIN MAX [POINTS RAYS] (MIN, MAX: x,y,z)".into());
    };
    let number = |i: usize, default: usize| -> Result<usize, String> {
        rest.get(i).map_or(Ok(default), |s| {
            s.parse().map_err(|e| format!("`{s}`: {e}"))
        })
    };
    let opts = AuditOptions {
        points: number(0, 4)?,
        rays: number(1, 2)?,
        seed: 0,
    };
    let spec: SceneSpec = scene_arg.parse().map_err(|e| format!("{e}"))?;
    let scene = scene::load(&spec).map_err(|e| e.to_string())?.scene;
    let region = Aabb {
        min: corner(lo)?,
        max: corner(hi)?,
    };
    let run = hierarchy::run(&scene, &HierarchyConfig::default()).map_err(|e| e.to_string())?;
    let audit = hierarchy::audit_gather(&run.hierarchy, &scene, &region, &opts);
    if audit.leaves == 0 {
        return Err("no open leaf has its centroid in the region".into());
    }
    let sum = |x: Rgb| x.0.iter().sum::<Real>();
    let (solver, independent) = (sum(audit.solver()), sum(audit.independent()));
    println!(
        "{} leaves, area {:.4}: solver {solver:.5}, independent {independent:.5}, ratio {:.4}",
        audit.leaves,
        audit.area,
        solver / independent
    );
    println!(
        "{:>5} {:16} {:>10} {:>10} {:>10} {:>10} {:>7}",
        "patch", "surface", "independ.", "solver", "links", "leaf links", "ratio"
    );
    for s in &audit.sources {
        let (i, v) = (sum(s.independent), sum(s.solver()));
        if v.max(i) < 1e-3 * independent {
            continue;
        }
        let name = &scene.surfaces[scene.patches[s.patch as usize].surface as usize].name;
        println!(
            "{:>5} {name:16} {i:>10.5} {v:>10.5} {:>10.5} {:>10.5} {:>7.3}",
            s.patch,
            sum(s.links),
            sum(s.leaf_links),
            v / i
        );
    }
    if sum(audit.clusters) > 0.0 {
        println!("cluster links: {:.5}", sum(audit.clusters));
    }
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
