//! BVH benchmarks: build time for `office` at 10³, 10⁴ and 10⁵ polygons;
//! occlusion queries per second between random surface points (area-uniform,
//! ignoring the two end patches) on `cornell` and `office` (10⁴ polygons), on one
//! thread and on all rayon threads; closest-hit rays per second from random
//! surface points in uniform random directions.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use radiosity::geometry::{Bvh, Polygon, Rng, Segment, warp_to_polygon};
use radiosity::math::{Real, Vec3};
use radiosity::scene::presets;
use std::hint::black_box;
use std::time::Duration;

/// Scenes for the query benchmarks: (name, polygons).
fn query_scenes() -> Vec<(&'static str, Vec<Polygon>)> {
    vec![
        ("cornell", presets::cornell().polygons()),
        ("office_1e4", office(10_000)),
    ]
}

fn office(n: usize) -> Vec<Polygon> {
    presets::office(presets::OfficeParams {
        polygons: n,
        ..Default::default()
    })
    .polygons()
}

fn unit(rng: &mut Rng) -> Vec3 {
    let z = 2.0 * rng.next_real() - 1.0;
    let phi = std::f64::consts::TAU * rng.next_real();
    let r = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// An area-uniform random surface point and its polygon.
struct Sampler {
    cdf: Vec<Real>,
}

impl Sampler {
    fn new(polys: &[Polygon]) -> Sampler {
        let mut acc = 0.0;
        let cdf = polys
            .iter()
            .map(|p| {
                acc += p.area();
                acc
            })
            .collect();
        Sampler { cdf }
    }

    fn point(&self, polys: &[Polygon], rng: &mut Rng) -> (Vec3, u32) {
        let x = rng.next_real() * self.cdf.last().unwrap();
        let i = self.cdf.partition_point(|&c| c <= x).min(polys.len() - 1);
        let w = warp_to_polygon(&polys[i], rng.next_real(), rng.next_real());
        (w.point, i as u32)
    }
}

fn segments(polys: &[Polygon], n: usize) -> Vec<Segment> {
    let s = Sampler::new(polys);
    let mut rng = Rng::new(42);
    (0..n)
        .map(|_| {
            let (p, i) = s.point(polys, &mut rng);
            let (q, j) = s.point(polys, &mut rng);
            Segment {
                p,
                q,
                ignore: [i, j],
            }
        })
        .collect()
}

fn build(c: &mut Criterion) {
    let mut g = c.benchmark_group("bvh_build");
    g.sample_size(10).measurement_time(Duration::from_secs(3));
    for n in [1_000, 10_000, 100_000] {
        let polys = office(n);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::new("office", n), &polys, |b, p| {
            b.iter(|| Bvh::build(black_box(p)))
        });
    }
    g.finish();
}

fn occlusion(c: &mut Criterion) {
    let mut g = c.benchmark_group("bvh_occluded");
    g.sample_size(10).measurement_time(Duration::from_secs(3));
    const N: usize = 1 << 16;
    for (name, polys) in query_scenes() {
        let bvh = Bvh::build(&polys);
        let segs = segments(&polys, N);
        g.throughput(Throughput::Elements(N as u64));
        g.bench_function(BenchmarkId::new(name, "1_thread"), |b| {
            b.iter(|| {
                segs.iter()
                    .filter(|s| bvh.occluded(s.p, s.q, s.ignore))
                    .count()
            })
        });
        g.bench_function(BenchmarkId::new(name, "all_threads"), |b| {
            b.iter(|| bvh.par_occluded_batch(&segs))
        });
    }
    g.finish();
}

fn closest(c: &mut Criterion) {
    let mut g = c.benchmark_group("bvh_closest_hit");
    g.sample_size(10).measurement_time(Duration::from_secs(3));
    const N: usize = 1 << 16;
    for (name, polys) in query_scenes() {
        let bvh = Bvh::build(&polys);
        let s = Sampler::new(&polys);
        let mut rng = Rng::new(7);
        let rays: Vec<(Vec3, Vec3, u32)> = (0..N)
            .map(|_| {
                let (p, i) = s.point(&polys, &mut rng);
                (p, unit(&mut rng), i)
            })
            .collect();
        g.throughput(Throughput::Elements(N as u64));
        g.bench_function(BenchmarkId::new(name, "1_thread"), |b| {
            b.iter(|| {
                rays.iter()
                    .filter_map(|&(o, d, i)| bvh.closest_hit(o, d, 0.0, Real::INFINITY, i))
                    .count()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, build, occlusion, closest);
criterion_main!(benches);
