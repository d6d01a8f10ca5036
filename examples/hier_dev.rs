use radiosity::hierarchy::{self, HierarchyConfig, MinArea, OracleKind};
use radiosity::scene::presets;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let oracle: OracleKind = args.get(1).map(|s| s.parse().unwrap()).unwrap_or_default();
    let eps: f64 = args
        .get(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(HierarchyConfig::default_eps(oracle));
    let frac: f64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(2e-5);
    let k: usize = args.get(4).map(|s| s.parse().unwrap()).unwrap_or(4);
    let uni: Option<u32> = args.get(5).map(|s| s.parse().unwrap());
    let scene = presets::cornell();
    let cfg = HierarchyConfig {
        oracle,
        eps,
        min_area: MinArea::Fraction(frac),
        visibility_samples: k,
        uniform_level: uni,
        ..Default::default()
    };
    let run = hierarchy::run(&scene, &cfg).unwrap();
    let s = run.report.stats;
    println!("{:?}", s);
    println!(
        "converged {} resid {:e} hist {}",
        run.report.converged,
        run.report.final_residual(),
        run.report.history.len()
    );
    for sr in run.solution.surface_radiance(&scene) {
        println!(
            "{:20} {:10.5} {:10.5} {:10.5}",
            sr.name, sr.radiance[0], sr.radiance[1], sr.radiance[2]
        );
    }
}
