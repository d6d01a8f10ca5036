//! Classical radiosity benches: matrix assembly per element row (Cornell box at
//! the default edge), one Jacobi and one Gauss-Seidel sweep on synthetic dense
//! systems of n = 10³ and 10⁴, and progressive shots per second.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use radiosity::classic::{ClassicConfig, ClassicKernel, elements, matrix::FormFactors};
use radiosity::geometry::{Bvh, Rng};
use radiosity::math::{Real, Rgb};
use radiosity::scene::presets;
use radiosity::solve::{
    self, DenseSystem, ProgressiveOptions, ProgressiveProblem, SolveOptions, StopRule,
};
use std::hint::black_box;
use std::time::Duration;

/// A seeded synthetic system: random F ≥ 0 with rows summing to 1, zero
/// diagonal, ρ = 0.7, one emitter in ten.
fn synthetic(n: usize) -> DenseSystem {
    let mut rng = Rng::new(1);
    let mut f = vec![0.0; n * n];
    for i in 0..n {
        let row = &mut f[i * n..(i + 1) * n];
        let mut sum = 0.0;
        for (j, x) in row.iter_mut().enumerate() {
            if j != i {
                *x = rng.next_real();
                sum += *x;
            }
        }
        row.iter_mut().for_each(|x| *x /= sum);
    }
    DenseSystem {
        n,
        f,
        reflectance: vec![Rgb::new(0.7, 0.6, 0.5); n],
        emission: (0..n)
            .map(|i| if i % 10 == 0 { Rgb::ONE } else { Rgb::ZERO })
            .collect(),
        area: vec![1.0; n],
    }
}

fn assembly(c: &mut Criterion) {
    let scene = presets::cornell();
    let edge = ClassicConfig::default().resolved_max_edge(&scene);
    let els = elements::uniform(&scene, edge);
    let bvh = Bvh::build(&scene.polygons());
    let n = els.len();
    let mut g = c.benchmark_group("classic/assembly_row");
    g.measurement_time(Duration::from_secs(3)).sample_size(10);
    g.throughput(Throughput::Elements(n as u64));
    for k in [1usize, 2] {
        let ff = FormFactors::new(&els, &bvh, ClassicKernel::Exact, k, 0).unwrap();
        let mut out = vec![0.0; n];
        let mut i = 0;
        g.bench_function(BenchmarkId::new(format!("cornell_n{n}_vis{k}"), n), |b| {
            b.iter(|| {
                // Cycle through the rows so every kind of element is measured.
                i = (i + 97) % n;
                black_box(ff.row(i, &mut out).unwrap());
            })
        });
    }
    g.finish();
}

fn sweeps(c: &mut Criterion) {
    let mut g = c.benchmark_group("classic/sweep");
    g.measurement_time(Duration::from_secs(3)).sample_size(10);
    for n in [1_000usize, 10_000] {
        let system = synthetic(n);
        g.throughput(Throughput::Elements((n * n) as u64));
        let b0 = system.emission.clone();
        let mut next = vec![Rgb::ZERO; n];
        g.bench_function(BenchmarkId::new("jacobi", n), |b| {
            b.iter(|| solve::jacobi_sweep(&system, black_box(&b0), &mut next))
        });
        let mut b1 = b0.clone();
        g.bench_function(BenchmarkId::new("gauss_seidel", n), |b| {
            b.iter(|| solve::sor_sweep(&system, black_box(&mut b1), 1.0))
        });
    }
    g.finish();
}

fn progressive(c: &mut Criterion) {
    let scene = presets::cornell();
    let edge = ClassicConfig::default().resolved_max_edge(&scene);
    let els = elements::uniform(&scene, edge);
    let bvh = Bvh::build(&scene.polygons());
    let ff = FormFactors::new(&els, &bvh, ClassicKernel::Exact, 1, 0).unwrap();
    let (reflectance, emission) = radiosity::classic::matrix::element_materials(&scene, &els);
    let area: Vec<Real> = els.elements.iter().map(|e| e.area).collect();
    let problem = ProgressiveProblem {
        reflectance: &reflectance,
        emission: &emission,
        area: &area,
    };
    let shots = 20;
    let opts = SolveOptions {
        stop: StopRule {
            tolerance: 0.0,
            max_iterations: shots,
            time_budget: None,
        },
        ..Default::default()
    };
    let mut g = c.benchmark_group("classic/progressive");
    g.measurement_time(Duration::from_secs(3)).sample_size(10);
    g.throughput(Throughput::Elements(shots as u64));
    g.bench_function(format!("cornell_n{}_on_the_fly_20_shots", els.len()), |b| {
        b.iter(|| solve::progressive(&problem, &ff, &opts, &ProgressiveOptions::default()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, assembly, sweeps, progressive);
criterion_main!(benches);
