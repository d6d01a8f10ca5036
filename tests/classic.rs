//! Classical radiosity: closed forms (the furnace), agreement of every
//! iterative method with the direct solve, progressive
//! refinement, thread-count determinism and refusals of bad input.

use radiosity::classic::{
    self, ClassicConfig, ClassicError, ClassicKernel, DenseMethod, elements, matrix::FormFactors,
};
use radiosity::form_factor::Cost;
use radiosity::geometry::Bvh;
use radiosity::math::{PI, Real, Rgb};
use radiosity::params::{MethodKind, MethodParams};
use radiosity::scene::{Scene, presets};
use radiosity::solve::{
    self, ColumnSource, DenseSystem, ProgressiveOptions, ProgressiveProblem, SolveError,
    SolveOptions, StopRule,
};

/// The Cornell box at max edge 120 mm: 548 elements, "a few hundred".
const CORNELL_EDGE: Real = 120.0;

/// A good SOR factor for the Cornell system at [`CORNELL_EDGE`]: the fewest
/// sweeps on a grid of step 0.05 (`sor_omega_sweep` checks it).
const GOOD_OMEGA: Real = 1.15;

fn system_for(scene: &Scene, max_edge: Real, visibility_samples: usize) -> DenseSystem {
    let els = elements::uniform(scene, max_edge);
    let bvh = Bvh::build(&scene.polygons());
    let ff = FormFactors::new(&els, &bvh, ClassicKernel::Exact, visibility_samples, 0).unwrap();
    classic::matrix::assemble(scene, &ff, 4096.0).unwrap().0
}

fn opts(tolerance: Real, max_iterations: usize) -> SolveOptions<'static> {
    SolveOptions {
        stop: StopRule {
            tolerance,
            max_iterations,
            time_budget: None,
        },
        ..Default::default()
    }
}

/// The largest per-element, per-channel relative difference, with an absolute
/// floor of `floor` (so that black elements compare absolutely).
fn max_rel(a: &[Rgb], b: &[Rgb], floor: Real) -> (Real, usize) {
    let mut worst = (0.0, 0);
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        for c in 0..3 {
            let d = (x[c] - y[c]).abs() / y[c].abs().max(floor);
            if d > worst.0 {
                worst = (d, i);
            }
        }
    }
    worst
}

fn max_b(b: &[Rgb]) -> Real {
    b.iter().map(|x| x.max_channel()).fold(0.0, Real::max)
}

/// Columns of an on-the-fly source, each entry F_ji divided by row j's sum:
/// closure (Σ_j F_ij = 1) without storing the matrix.
struct NormalisedColumns<'a> {
    inner: &'a FormFactors<'a>,
    row_sums: Vec<Real>,
}

impl ColumnSource for NormalisedColumns<'_> {
    fn column(&self, shooter: usize, out: &mut [Real]) -> Result<Cost, SolveError> {
        let cost = self.inner.column(shooter, out)?;
        for (o, s) in out.iter_mut().zip(&self.row_sums) {
            if *s > 0.0 {
                *o /= s;
            }
        }
        Ok(cost)
    }
}

#[test]
fn uniform_elements_tile_patches_within_max_edge() {
    let scene = presets::cornell();
    for edge in [300.0, CORNELL_EDGE, 77.0] {
        let els = elements::uniform(&scene, edge);
        assert_eq!(Some(els.len()), elements::count(&scene, edge, usize::MAX));
        let mut area = vec![0.0; scene.patches.len()];
        for e in &els.elements {
            assert!(
                e.polygon.max_edge_length() <= edge * (1.0 + 1e-12),
                "edge {} > {edge}",
                e.polygon.max_edge_length()
            );
            let patch = &scene.patches[e.patch as usize];
            assert_eq!(e.surface, patch.surface);
            assert!((e.normal - patch.polygon.normal()).length() < 1e-9);
            area[e.patch as usize] += e.area;
        }
        for (p, a) in scene.patches.iter().zip(&area) {
            // Children tile their parent: areas add up to rounding (1e-12 relative).
            let want = p.polygon.area();
            assert!((a - want).abs() <= 1e-12 * want, "patch area {a} vs {want}");
        }
    }
    // A count cut short by its cap says so.
    assert_eq!(elements::count(&scene, 1.0, 1000), None);
}

#[test]
fn furnace_every_method_gives_e_over_one_minus_rho() {
    // The closed cube: with rows normalised by closure (Σ_j F_ij = 1) B = E/(1 − ρ)
    // solves B = E + ρFB exactly, so every method must reach it. The exact
    // centre-point kernel already closes to rounding here; the test normalises
    // anyway, as any kernel needs (quadrature and hemicube miss a little): the
    // stored rows for the dense methods, and each on-the-fly column entry F_ji
    // divided by row j's sum for progressive refinement.
    for rho in [0.5, 0.9] {
        let scene = presets::furnace(presets::FurnaceParams {
            reflectance: rho,
            ..Default::default()
        });
        let els = elements::uniform(&scene, 0.25);
        assert_eq!(els.len(), 96);
        let bvh = Bvh::build(&scene.polygons());
        // The cube is convex: no occlusion test needed (visibility_samples 0).
        let ff = FormFactors::new(&els, &bvh, ClassicKernel::Exact, 0, 0).unwrap();
        let (mut system, _) = classic::matrix::assemble(&scene, &ff, 4096.0).unwrap();
        system.normalise_rows();
        let exact = PI / (1.0 - rho);
        // Residual 1e-12 bounds the error by 1e-12/(1 − ρ) ≤ 1e-11, far inside 1e-6.
        let o = opts(1e-12, 10_000);
        let mut results: Vec<(&str, Vec<Rgb>)> = vec![
            ("jacobi", solve::jacobi(&system, &o).unwrap().radiosity),
            (
                "gauss-seidel",
                solve::gauss_seidel(&system, &o).unwrap().radiosity,
            ),
            ("sor 1.2", solve::sor(&system, 1.2, &o).unwrap().radiosity),
            ("direct", solve::direct(&system, &o).unwrap().radiosity),
        ];
        // Progressive: unshot fraction 1e-10 leaves at most 1e-10/(1 − ρ) of
        // the power to come, far inside 1e-6.
        let po = opts(1e-10, 1_000_000);
        let prog = ProgressiveOptions::default();
        results.push((
            "progressive (stored)",
            solve::progressive_dense(&system, &po, &prog)
                .unwrap()
                .radiosity,
        ));
        let mut row = vec![0.0; els.len()];
        let row_sums = (0..els.len())
            .map(|i| {
                ff.row(i, &mut row).unwrap();
                row.iter().sum()
            })
            .collect();
        let columns = NormalisedColumns {
            inner: &ff,
            row_sums,
        };
        let problem = ProgressiveProblem {
            reflectance: &system.reflectance,
            emission: &system.emission,
            area: &system.area,
        };
        results.push((
            "progressive (on the fly)",
            solve::progressive(&problem, &columns, &po, &prog)
                .unwrap()
                .radiosity,
        ));
        for (name, b) in &results {
            for (i, bi) in b.iter().enumerate() {
                for c in 0..3 {
                    let rel = (bi[c] - exact).abs() / exact;
                    // The bound: 1e-6 relative on every element.
                    assert!(
                        rel < 1e-6,
                        "{name}, ρ = {rho}: element {i} channel {c}: B = {} vs E/(1-ρ) = {exact}",
                        bi[c]
                    );
                }
            }
        }
    }
}

#[test]
fn iterative_methods_converge_to_direct_on_cornell() {
    let scene = presets::cornell();
    let system = system_for(&scene, CORNELL_EDGE, 1);
    assert!(
        (200..1000).contains(&system.n),
        "a few hundred elements: {}",
        system.n
    );
    let reference = solve::direct(&system, &opts(0.0, 1)).unwrap().radiosity;
    let floor = 1e-3 * max_b(&reference);
    // Residual 1e-14: ‖(I − ρF)⁻¹‖ ≲ 1/(1 − 0.78) ≈ 5, so the error is ≲ 5e-14·‖E‖,
    // below 1e-8 of the 1e-3·max B floor.
    let o = opts(1e-14, 10_000);
    let runs = [
        ("jacobi", solve::jacobi(&system, &o).unwrap()),
        ("gauss-seidel", solve::gauss_seidel(&system, &o).unwrap()),
        ("sor", solve::sor(&system, GOOD_OMEGA, &o).unwrap()),
    ];
    for (name, run) in &runs {
        assert!(run.report.converged, "{name} did not converge");
        let (d, i) = max_rel(&run.radiosity, &reference, floor);
        // The bound: 1e-8 relative.
        assert!(
            d < 1e-8,
            "{name}: element {i}: {:?} vs direct {:?} (relative {d:e})",
            run.radiosity[i],
            reference[i]
        );
    }
}

#[test]
fn gauss_seidel_beats_jacobi_and_sor_beats_gauss_seidel() {
    let scene = presets::cornell();
    let system = system_for(&scene, CORNELL_EDGE, 1);
    let o = opts(1e-10, 10_000);
    let j = solve::jacobi(&system, &o).unwrap().report.stats.iterations;
    let g = solve::gauss_seidel(&system, &o)
        .unwrap()
        .report
        .stats
        .iterations;
    let s = solve::sor(&system, GOOD_OMEGA, &o)
        .unwrap()
        .report
        .stats
        .iterations;
    // Stein–Rosenberg: the Jacobi matrix ρF is non-negative with spectral
    // radius < 1 (rows of F sum to ≤ 1, ρ < 1), so Gauss-Seidel's spectral
    // radius is strictly smaller than Jacobi's.
    assert!(g < j, "Gauss-Seidel {g} iterations, Jacobi {j}");
    assert!(
        s < g,
        "SOR ω = {GOOD_OMEGA}: {s} iterations, Gauss-Seidel {g}"
    );
}

#[test]
fn sor_omega_sweep() {
    // SOR converges to the one solution of the system whatever ω: for a
    // strictly diagonally dominant matrix (I − ρF with q = max_i ρ_i Σ_j F_ij
    // < 1) it converges for every 0 < ω < 2/(1 + q) (the H-matrix bound, which
    // needs ρ(|J|) ≤ q). Within that range every ω must reach the direct
    // answer (to 1e-8, as in `iterative_methods_converge_to_direct_on_cornell`);
    // beyond it the sweep must still show GOOD_OMEGA's claim, the fewest
    // sweeps on the grid 0.90, 0.95, …, 1.50.
    let scene = presets::cornell();
    let system = system_for(&scene, CORNELL_EDGE, 1);
    let q = (0..system.n)
        .map(|i| system.reflectance[i].max_channel() * system.row(i).iter().sum::<Real>())
        .fold(0.0, Real::max);
    assert!(q < 1.0, "not diagonally dominant: q = {q}");
    let guaranteed = 2.0 / (1.0 + q);
    let reference = solve::direct(&system, &opts(0.0, 1)).unwrap().radiosity;
    let floor = 1e-3 * max_b(&reference);
    let mut sweeps = Vec::new();
    for k in 0..=12 {
        let omega = 0.9 + 0.05 * k as Real;
        if omega < guaranteed {
            // Residual 1e-14: as in the test above, ≲ 5e-14·‖E‖ of error.
            let run = solve::sor(&system, omega, &opts(1e-14, 10_000)).unwrap();
            assert!(
                run.report.converged,
                "ω = {omega} < {guaranteed}: not converged"
            );
            let (d, i) = max_rel(&run.radiosity, &reference, floor);
            assert!(d < 1e-8, "ω = {omega}: element {i} off by {d:e}");
        }
        // Sweeps to 1e-10, as GOOD_OMEGA is used in the comparison above.
        let run = solve::sor(&system, omega, &opts(1e-10, 10_000)).unwrap();
        assert!(run.report.converged, "ω = {omega}: not converged");
        eprintln!("ω {omega:.2}: {} sweeps", run.report.stats.iterations);
        sweeps.push((omega, run.report.stats.iterations));
    }
    let best = sweeps.iter().map(|s| s.1).min().unwrap();
    let good = sweeps
        .iter()
        .find(|s| (s.0 - GOOD_OMEGA).abs() < 1e-9)
        .unwrap()
        .1;
    assert_eq!(
        good, best,
        "GOOD_OMEGA = {GOOD_OMEGA} is not the best: {sweeps:?}"
    );
}

#[test]
fn sor_at_omega_one_is_gauss_seidel_to_the_bit() {
    let scene = presets::cornell();
    let system = system_for(&scene, 300.0, 1);
    let o = opts(1e-9, 100);
    let g = solve::gauss_seidel(&system, &o).unwrap();
    let s = solve::sor(&system, 1.0, &o).unwrap();
    assert_eq!(g.radiosity, s.radiosity);
    assert_eq!(g.report.stats.iterations, s.report.stats.iterations);
}

#[test]
fn progressive_unshot_decreases_and_matches_direct() {
    let scene = presets::cornell();
    let els = elements::uniform(&scene, CORNELL_EDGE);
    let bvh = Bvh::build(&scene.polygons());
    let ff = FormFactors::new(&els, &bvh, ClassicKernel::Exact, 1, 0).unwrap();
    let (system, _) = classic::matrix::assemble(&scene, &ff, 4096.0).unwrap();
    let reference = solve::direct(&system, &opts(0.0, 1)).unwrap().radiosity;
    let floor = 1e-3 * max_b(&reference);
    // Unshot fraction 1e-10: what is left to distribute is ≤ 1e-10/(1 − 0.78)
    // of the emitted power, far inside the 1e-6.
    let o = opts(1e-10, 1_000_000);
    let prog = ProgressiveOptions {
        snapshot_every: 100,
        ambient: true,
    };
    let stored = solve::progressive_dense(&system, &o, &prog).unwrap();
    // On the fly: the same kernel, one column per shot, no matrix.
    let problem = ProgressiveProblem {
        reflectance: &system.reflectance,
        emission: &system.emission,
        area: &system.area,
    };
    let fly = solve::progressive(&problem, &ff, &o, &prog).unwrap();
    for (name, run) in [("stored", &stored), ("on the fly", &fly)] {
        assert!(run.report.converged, "{name}: not converged");
        let h = &run.report.history;
        for w in h.windows(2) {
            let (a, b) = (w[0].unshot.unwrap(), w[1].unshot.unwrap());
            assert!(
                b <= a,
                "{name}: unshot rose from {a} to {b} at shot {}",
                w[1].iteration
            );
        }
        let (d, i) = max_rel(&run.radiosity, &reference, floor);
        assert!(
            d < 1e-6,
            "{name}: element {i}: {:?} vs direct {:?} ({d:e})",
            run.radiosity[i],
            reference[i]
        );
        let shots = run.report.stats.iterations as usize;
        assert_eq!(run.snapshots.len(), shots / 100);
    }
    // The column source computes the same numbers as the stored matrix.
    assert_eq!(stored.radiosity, fly.radiosity);
    assert!(fly.cost.form_factor_evals > 0);
    // Early on, the ambient term is positive and the display brighter.
    let early = solve::progressive(&problem, &ff, &opts(0.0, 10), &prog).unwrap();
    assert!(early.ambient.min_channel() > 0.0);
    let display = early.display(&system.reflectance);
    assert!(
        display
            .iter()
            .zip(&early.radiosity)
            .all(|(d, b)| d.sum() >= b.sum())
    );
}

#[test]
fn runs_are_bitwise_identical_on_1_2_and_4_threads() {
    let scene = presets::cornell();
    let cases = [
        (ClassicKernel::Exact, DenseMethod::Jacobi),
        (ClassicKernel::Exact, DenseMethod::GaussSeidel),
        (
            ClassicKernel::Exact,
            DenseMethod::Progressive(ProgressiveOptions::default()),
        ),
        (ClassicKernel::Quadrature { order: 4 }, DenseMethod::Jacobi),
        (
            ClassicKernel::Hemicube { resolution: 64 },
            DenseMethod::GaussSeidel,
        ),
        (
            ClassicKernel::Hemicube { resolution: 64 },
            DenseMethod::Progressive(ProgressiveOptions::default()),
        ),
    ];
    for (kernel, method) in cases {
        let config = ClassicConfig {
            max_edge: Some(200.0),
            kernel,
            method,
            visibility_samples: 2,
            stop: StopRule {
                tolerance: 1e-8,
                max_iterations: 5000,
                time_budget: None,
            },
            ..Default::default()
        };
        let runs: Vec<Vec<[u64; 3]>> = [1, 2, 4]
            .iter()
            .map(|&t| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build()
                    .unwrap();
                let run = pool.install(|| classic::run(&scene, &config)).unwrap();
                run.solution
                    .elements
                    .iter()
                    .map(|e| e.radiosity.0.map(Real::to_bits))
                    .collect()
            })
            .collect();
        assert!(!runs[0].is_empty());
        assert_eq!(runs[0], runs[1], "{kernel:?} {method:?}: 1 vs 2 threads");
        assert_eq!(runs[0], runs[2], "{kernel:?} {method:?}: 1 vs 4 threads");
    }
}

#[test]
fn run_reports_stats_and_reference_error() {
    let scene = presets::cornell();
    let base = ClassicConfig {
        max_edge: Some(200.0),
        method: DenseMethod::Direct,
        ..Default::default()
    };
    let direct = classic::run(&scene, &base).unwrap();
    let reference = direct.solution.surface_radiance(&scene);
    let error = |s: &[radiosity::solution::SurfaceRadiance]| {
        radiosity::solution::surface_error(s, &reference)
    };
    let config = ClassicConfig {
        method: DenseMethod::GaussSeidel,
        stop: StopRule {
            tolerance: 1e-12,
            ..Default::default()
        },
        ..base
    };
    let run = classic::run_evaluated(&scene, &config, Some(&error)).unwrap();
    let st = run.report.stats;
    assert_eq!(st.elements as usize, run.solution.elements.len());
    assert!(st.links > 0 && st.links <= st.elements * st.elements);
    assert!(st.form_factor_evals > 0 && st.rays > 0);
    assert!(st.seconds.total >= st.seconds.setup);
    assert!(run.warnings.is_empty(), "{:?}", run.warnings);
    let h = &run.report.history;
    assert_eq!(h[0].iteration, 0);
    // The error against the direct answer falls to ~ the residual (≤ 1e-9 here).
    let last = h.last().unwrap().error.unwrap();
    assert!(last < 1e-9, "final error {last}");
    assert!(h[0].error.unwrap() > last);
    // Every patch is covered by its elements.
    let areas = scene.surface_areas();
    for (s, a) in run.solution.surface_radiance(&scene).iter().zip(areas) {
        assert!(
            (s.area - a).abs() <= 1e-9 * a,
            "{}: {} vs {a}",
            s.name,
            s.area
        );
    }
}

#[test]
fn bad_input_is_refused_with_clear_errors() {
    let scene = presets::cornell();
    let refuse = |config: ClassicConfig| classic::run(&scene, &config).unwrap_err();

    // Oversized: 548 elements need 2.3 MB; a 1 MB limit refuses before allocating.
    let err = refuse(ClassicConfig {
        max_edge: Some(CORNELL_EDGE),
        max_matrix_mb: 1.0,
        ..Default::default()
    });
    let msg = err.to_string();
    assert!(
        matches!(
            err,
            ClassicError::MatrixTooLarge {
                elements: 548,
                suggestion: Some(_),
                ..
            }
        ),
        "{msg}"
    );
    assert!(msg.contains("MB") && msg.contains("--max-edge"), "{msg}");
    // Absurdly fine meshes are refused without being made.
    let err = refuse(ClassicConfig {
        max_edge: Some(1e-3),
        ..Default::default()
    });
    assert!(
        matches!(err, ClassicError::MatrixTooLarge { at_least: true, .. }),
        "{err}"
    );

    let err = refuse(ClassicConfig {
        max_edge: Some(1e-3),
        method: DenseMethod::Progressive(ProgressiveOptions::default()),
        ..Default::default()
    });
    assert!(matches!(err, ClassicError::TooManyElements { .. }), "{err}");

    for omega in [0.0, 2.0, 2.5, -1.0, Real::NAN] {
        let err = refuse(ClassicConfig {
            method: DenseMethod::Sor { omega },
            ..Default::default()
        });
        assert!(
            matches!(err, ClassicError::Solve(SolveError::Omega(_))),
            "ω = {omega}: {err}"
        );
        assert!(err.to_string().contains("(0, 2)"));
    }
    let err = refuse(ClassicConfig {
        stop: StopRule {
            tolerance: -1e-6,
            ..Default::default()
        },
        ..Default::default()
    });
    assert!(
        matches!(err, ClassicError::Solve(SolveError::Tolerance(_))),
        "{err}"
    );
    for edge in [0.0, -5.0, Real::NAN, Real::INFINITY] {
        let err = refuse(ClassicConfig {
            max_edge: Some(edge),
            ..Default::default()
        });
        assert!(matches!(err, ClassicError::MaxEdge(_)), "{edge}: {err}");
    }

    // Unknown method names are refused by the one parser, naming the known ones;
    // ω is checked, and reaches SOR.
    let err = "newton".parse::<MethodKind>().unwrap_err();
    assert!(err.to_string().contains("gauss-seidel"), "{err}");
    let mut params = MethodParams::default();
    params.relaxation.omega = Some(3.0);
    assert!(ClassicConfig::from_params(MethodKind::Sor, &params, &scene).is_err());
    params.relaxation.omega = Some(1.5);
    assert_eq!(
        ClassicConfig::from_params(MethodKind::Sor, &params, &scene)
            .unwrap()
            .method,
        DenseMethod::Sor { omega: 1.5 }
    );
    assert!(ClassicConfig::from_params(MethodKind::Jacobi, &params, &scene).is_err());

    // The solvers refuse too, on a synthetic system.
    let system = DenseSystem {
        n: 2,
        f: vec![0.0, 0.5, 0.5, 0.0],
        reflectance: vec![Rgb::splat(0.5); 2],
        emission: vec![Rgb::ONE, Rgb::ZERO],
        area: vec![1.0; 2],
    };
    assert!(matches!(
        solve::sor(&system, 2.0, &SolveOptions::default()),
        Err(SolveError::Omega(_))
    ));
    let bad = DenseSystem {
        f: vec![0.0; 3],
        ..system.clone()
    };
    assert!(matches!(
        solve::jacobi(&bad, &SolveOptions::default()),
        Err(SolveError::Shape(_))
    ));
    // A reflectance of 1 in a closed two-element system is singular.
    let singular = DenseSystem {
        f: vec![0.0, 1.0, 1.0, 0.0],
        reflectance: vec![Rgb::ONE; 2],
        ..system
    };
    assert!(matches!(
        solve::direct(&singular, &SolveOptions::default()),
        Err(SolveError::Singular { .. })
    ));
}

#[test]
fn cli_solve_writes_the_run_record() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_radiosity"))
        .args([
            "solve",
            "furnace",
            "--method",
            "direct",
            "--max-edge",
            "0.5",
        ])
        .arg("--json")
        .arg(&path)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("x_min") && stdout.contains("elements 24"),
        "{stdout}"
    );
    let record: radiosity::output::RunRecord =
        serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    assert_eq!(record.scene, "furnace");
    assert_eq!(record.method, "direct");
    assert_eq!(record.params["max_edge"], serde_json::json!(0.5));
    assert_eq!(record.surfaces.len(), 6);
    assert_eq!(record.stats.elements, 24);
    // The exact kernel at an element centre inside the closed cube sees its
    // whole hemisphere covered by the other faces, so every row sums to 1 to
    // rounding even without normalisation: L = Le/(1 − ρ) = 2 (1e-9: rounding).
    for s in &record.surfaces {
        for c in 0..3 {
            let l = s.radiance[c];
            assert!((l - 2.0).abs() < 1e-9, "{}: L = {l}", s.name);
        }
    }
    // Unknown methods and bad parameters fail with a message, not a panic.
    for bad in [
        &["solve", "furnace", "--method", "newton"][..],
        &["solve", "furnace", "--kernel", "hemicube:0"],
        &["solve", "furnace", "--kernel", "monte-carlo"],
        &["solve", "furnace", "--method", "sor", "--omega", "2"],
        &["solve", "furnace", "--tolerance", "-1"],
        &["solve", "furnace", "--max-edge", "0"],
        &["solve", "nowhere"],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_radiosity"))
            .args(bad)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{bad:?} succeeded");
        assert!(stderr.starts_with("error: "), "{bad:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{bad:?}: {stderr}");
    }
}

#[test]
fn furnace_with_quadrature_and_hemicube_kernels() {
    // The same closed form with the area kernels: quadrature (order 4) and the
    // hemicube (resolution 64) close only approximately (the hemicube's pixels,
    // the quadrature's points next to shared edges), so the rows are normalised
    // by closure first; then B = E/(1 − ρ) exactly, to the solver's 1e-12.
    let rho = 0.9;
    let scene = presets::furnace(presets::FurnaceParams {
        reflectance: rho,
        ..Default::default()
    });
    let els = elements::uniform(&scene, 0.5);
    let bvh = Bvh::build(&scene.polygons());
    let mut kernels = vec![
        ClassicKernel::Quadrature { order: 4 },
        ClassicKernel::Hemicube { resolution: 64 },
    ];
    if crate::gpu_hemicube::gpu_context().is_some() {
        kernels.push(ClassicKernel::GpuHemicube { resolution: 64 });
    }
    for kernel in kernels {
        let ff = FormFactors::new(&els, &bvh, kernel, 0, 0).unwrap();
        let (mut system, cost) = classic::matrix::assemble(&scene, &ff, 4096.0).unwrap();
        assert!(cost.form_factor_evals > 0);
        // Before normalising, closure. The quadrature integrates the exact
        // point-to-polygon kernel over the receiver, and from any point inside
        // the closed cube the other faces cover its whole hemisphere: every
        // Gauss point's factors sum to 1 to rounding (1e-9 leaves room for the
        // contour integral next to an edge, ~1e-10). The hemicube sits at the
        // element's centre, where every pixel shows a face and the deltas sum
        // to 1 (1e-12, `form_factor::hemicube_deltas_sum_to_one`); only pixel
        // centres that fall exactly on a projected edge between two faces can
        // be lost, at most one row of pixels, res · (2/res)²/π = 4/(π·res).
        let bound = match kernel.hemicube_resolution() {
            Some(resolution) => 4.0 / (PI * resolution as Real),
            None => 1e-9,
        };
        for i in 0..system.n {
            let sum: Real = system.row(i).iter().sum();
            assert!(
                (sum - 1.0).abs() < bound,
                "{kernel:?}: row {i} sums to {sum}"
            );
        }
        system.normalise_rows();
        let exact = PI / (1.0 - rho);
        for (name, b) in [
            (
                "direct",
                solve::direct(&system, &opts(0.0, 1)).unwrap().radiosity,
            ),
            (
                "gauss-seidel",
                solve::gauss_seidel(&system, &opts(1e-12, 10_000))
                    .unwrap()
                    .radiosity,
            ),
        ] {
            for (i, bi) in b.iter().enumerate() {
                let rel = (bi.r() - exact).abs() / exact;
                // The bound: 1e-6 relative on every element.
                assert!(
                    rel < 1e-6,
                    "{kernel:?} {name}: element {i}: {} vs {exact}",
                    bi.r()
                );
            }
        }
    }
}

#[test]
#[ignore = "slow: about a minute on 2 cores (dense systems of 2 192 elements by each kernel); run with --ignored"]
fn every_kernel_meets_the_classical_targets_on_the_cornell_box() {
    // The README's targets for the classical defaults (elements ≤ the
    // diagonal/16: 1 % area-weighted, 10 % on every surface, 2 % on surfaces
    // of ≥ 5 % of the area), against the Cornell box's Mitsuba 3 reference +
    // 3σ, as `suite::cornell_classical_defaults_against_mitsuba` holds the
    // default (exact) kernel to them: the other kernels must not cost the
    // method its stated accuracy. The hemicube's progressive column (one
    // hemicube at the shooter and reciprocity, not each receiver's own) is
    // held to the same. It stops at an unshot fraction of 10⁻⁴, which leaves
    // B short by ≲ 10⁻⁴/(1 − 0.78) ≈ 5·10⁻⁴, well inside the 1 % compared.
    let scene = presets::cornell();
    let reference = crate::suite::cornell_mitsuba();
    for (name, kernel, method) in [
        (
            "quadrature:4, direct",
            ClassicKernel::Quadrature { order: 4 },
            DenseMethod::Direct,
        ),
        (
            "hemicube:256, direct",
            ClassicKernel::Hemicube { resolution: 256 },
            DenseMethod::Direct,
        ),
        (
            "hemicube:256, progressive",
            ClassicKernel::Hemicube { resolution: 256 },
            DenseMethod::Progressive(ProgressiveOptions::default()),
        ),
    ] {
        let config = ClassicConfig {
            kernel,
            method,
            stop: StopRule {
                tolerance: 1e-4,
                max_iterations: 1_000_000,
                time_budget: None,
            },
            ..Default::default()
        };
        let run = classic::run(&scene, &config).unwrap();
        assert!(run.report.converged, "{name}: not converged");
        let got = run.solution.surface_radiance(&scene);
        crate::suite::check_against(
            &reference,
            "cornell",
            &format!("classical ({name})"),
            &scene,
            &got,
            &crate::suite::CLASSICAL,
        );
    }
}

#[test]
fn iteration_cap_and_time_budget_stop_unconverged_with_a_warning() {
    let scene = presets::cornell();
    for (method, stop) in [
        (
            DenseMethod::Jacobi,
            StopRule {
                tolerance: 1e-12,
                max_iterations: 3,
                time_budget: None,
            },
        ),
        (
            DenseMethod::Progressive(ProgressiveOptions::default()),
            StopRule {
                tolerance: 1e-12,
                max_iterations: 1_000_000,
                time_budget: Some(0.0),
            },
        ),
    ] {
        let config = ClassicConfig {
            max_edge: Some(300.0),
            method,
            stop,
            ..Default::default()
        };
        let run = classic::run(&scene, &config).unwrap();
        assert!(!run.report.converged, "{method:?}");
        assert!(run.report.stats.iterations <= 3, "{method:?}");
        assert_eq!(
            run.report.history.len() as u64,
            run.report.stats.iterations + 1
        );
        assert_eq!(run.warnings.len(), 1, "{:?}", run.warnings);
        assert!(
            run.warnings[0].contains("without reaching"),
            "{:?}",
            run.warnings
        );
    }
}

#[test]
fn gpu_hemicube_solve_matches_the_cpu_hemicube_solve() {
    // The Cornell box's default classical mesh, Gauss-Seidel to 1e-9, with the
    // CPU and the GPU hemicube at 128²; and progressive shooting (the GPU's
    // one-row columns) with the GPU kernel against its own matrix solve. The
    // rows differ only at tie pixels (`gpu_hemicube::gpu_rows_equal_cpu_rows_but_for_ties`:
    // 0.025 % of pixels, each moving at most one pixel's delta, ≤ (2/128)²/π =
    // 7.8e-5, between two neighbours); a surface's radiance is an area mean over
    // hundreds of rows, in which those moves mostly cancel: it must agree
    // within 1e-3, a tenth of the hemicube's own 1 % aliasing error at this
    // resolution (`form_factor::hemicube_matches_closed_forms_at_512` scaled).
    if crate::gpu_hemicube::gpu_context().is_none() {
        return;
    }
    let scene = presets::cornell();
    let solve = |kernel: &str, method: &str, max_edge: Option<Real>| {
        let mut params = MethodParams::default();
        params.classic.kernel = kernel.parse().unwrap();
        params.classic.max_edge = max_edge;
        params.stop.tolerance = 1e-9;
        params.stop.max_iterations = Some(1_000_000);
        let kind: MethodKind = method.parse().unwrap();
        let config = ClassicConfig::from_params(kind, &params, &scene).unwrap();
        classic::run(&scene, &config)
            .unwrap()
            .solution
            .surface_radiance(&scene)
    };
    let cpu = solve("hemicube:128", "gauss-seidel", None);
    let gpu = solve("gpu-hemicube:128", "gauss-seidel", None);
    let mut worst: Real = 0.0;
    for (c, g) in cpu.iter().zip(&gpu) {
        for k in 0..3 {
            let (c, g) = (c.radiance[k], g.radiance[k]);
            worst = worst.max(((g - c) / c).abs());
            assert!(((g - c) / c).abs() < 1e-3, "{k}: gpu {g} vs cpu {c}");
        }
    }
    eprintln!("GPU against CPU hemicube, Cornell at 128²: worst surface {worst:e}");
    // Shooting with the GPU's one-row columns (a coarse mesh: one submission
    // per shot) against shooting with the CPU's: both take the column by
    // reciprocity from the shooter's row (F_ji = F_ij·A_i/A_j, which the
    // hemicube meets only approximately, so shooting converges to a slightly
    // different system than the matrix), so they agree as the rows do.
    let coarse = Some(scene.bbox().diagonal() / 4.0);
    let cpu_shot = solve("hemicube:64", "progressive", coarse);
    let gpu_shot = solve("gpu-hemicube:64", "progressive", coarse);
    for (c, g) in cpu_shot.iter().zip(&gpu_shot) {
        for k in 0..3 {
            let (c, g) = (c.radiance[k], g.radiance[k]);
            assert!(
                ((g - c) / c).abs() < 1e-3,
                "{k}: gpu shooting {g} vs cpu {c}"
            );
        }
    }
}
