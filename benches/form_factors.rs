//! Form-factor kernels: point-to-polygon evaluations per second (exact and disk),
//! quadrature per pair at orders 2, 4 and 8, hemicube rows per second on the
//! Cornell box at resolutions 64, 256 and 1024, visibility estimates at k = 4.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use radiosity::form_factor::{
    Cost, Hemicube, HemicubeScratch, VisibilityOptions, analytic, disk, quadrature, visibility,
};
use radiosity::geometry::{Bvh, Polygon, Rng};
use radiosity::math::{Real, Vec3};
use radiosity::scene::presets;
use std::hint::black_box;
use std::time::Duration;

/// 256 seeded (point, normal) receivers above a unit square at z = 1 facing down,
/// some of them crossing its horizon (the clipped path) and most not.
fn receivers() -> Vec<(Vec3, Vec3)> {
    let mut rng = Rng::new(1);
    (0..256)
        .map(|_| {
            let x = Vec3::new(
                rng.next_real() * 2.0 - 0.5,
                rng.next_real() * 2.0 - 0.5,
                rng.next_real() * 0.8,
            );
            let n = Vec3::new(
                rng.next_real() - 0.5,
                rng.next_real() - 0.5,
                1.0 + rng.next_real(),
            )
            .normalize();
            (x, n)
        })
        .collect()
}

fn square_at(z: Real) -> Polygon {
    Polygon::quad(
        Vec3::new(0.0, 1.0, z),
        Vec3::new(1.0, 1.0, z),
        Vec3::new(1.0, 0.0, z),
        Vec3::new(0.0, 0.0, z),
    )
}

fn point_to_polygon(c: &mut Criterion) {
    let quad = square_at(1.0);
    let tri = Polygon::triangle(
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(0.0, 1.0, 1.0),
        Vec3::new(1.0, 0.0, 1.0),
    );
    let pts = receivers();
    let above: Vec<(Vec3, Vec3)> = pts.iter().map(|&(x, _)| (x, Vec3::Z)).collect();
    let mut g = c.benchmark_group("point_to_polygon");
    g.measurement_time(Duration::from_secs(3)).sample_size(20);
    g.throughput(Throughput::Elements(pts.len() as u64));
    g.bench_function("exact_quad_unclipped", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for &(x, n) in &above {
                s += analytic::point_to_polygon(black_box(x), n, &quad);
            }
            s
        })
    });
    g.bench_function("exact_quad_mixed", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for &(x, n) in &pts {
                s += analytic::point_to_polygon(black_box(x), n, &quad);
            }
            s
        })
    });
    g.bench_function("exact_triangle", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for &(x, n) in &pts {
                s += analytic::point_to_polygon(black_box(x), n, &tri);
            }
            s
        })
    });
    g.bench_function("disk_quad", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for &(x, n) in &pts {
                s += disk::point_to_polygon(black_box(x), n, &quad);
            }
            s
        })
    });
    g.finish();
}

fn quadrature_pairs(c: &mut Criterion) {
    let from = Polygon::quad(
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
    );
    let to = square_at(1.0);
    let mut g = c.benchmark_group("quadrature_pair");
    g.measurement_time(Duration::from_secs(3)).sample_size(20);
    g.throughput(Throughput::Elements(1));
    for order in [2, 4, 8] {
        g.bench_function(format!("order_{order}"), |b| {
            b.iter(|| quadrature::polygon_to_polygon(black_box(&from), &to, order))
        });
    }
    g.finish();
}

fn hemicube_rows(c: &mut Criterion) {
    let scene = presets::cornell();
    let polys = scene.polygons();
    let floor = scene.surface_index("floor").unwrap();
    let from = scene
        .patches
        .iter()
        .position(|p| p.surface == floor)
        .unwrap();
    let (x, n) = (polys[from].centroid(), polys[from].normal());
    let mut g = c.benchmark_group("hemicube_row_cornell");
    g.measurement_time(Duration::from_secs(3)).sample_size(10);
    g.throughput(Throughput::Elements(1));
    for res in [64, 256, 1024] {
        let cube = Hemicube::new(res);
        let mut scratch = HemicubeScratch::default();
        let mut out = vec![0.0; polys.len()];
        let mut cost = Cost::default();
        g.bench_function(format!("res_{res}"), |b| {
            b.iter(|| {
                cube.row_into(
                    &polys,
                    black_box(x),
                    n,
                    from as u32,
                    &mut scratch,
                    &mut out,
                    &mut cost,
                );
                out[0]
            })
        });
    }
    g.finish();
    let mut g = c.benchmark_group("hemicube_new");
    g.measurement_time(Duration::from_secs(3)).sample_size(10);
    for res in [256, 1024] {
        g.bench_function(format!("res_{res}"), |b| {
            b.iter(|| Hemicube::new(black_box(res)))
        });
    }
    g.finish();
}

fn visibility_estimates(c: &mut Criterion) {
    let scene = presets::cornell();
    let polys = scene.polygons();
    let bvh = Bvh::build(&polys);
    let light = scene.surface_index("light").unwrap();
    let floor = scene.surface_index("floor").unwrap();
    let li = scene
        .patches
        .iter()
        .position(|p| p.surface == light)
        .unwrap();
    let fi = scene
        .patches
        .iter()
        .position(|p| p.surface == floor)
        .unwrap();
    let opts = VisibilityOptions {
        samples: 4,
        seed: 0,
    };
    let mut g = c.benchmark_group("visibility_cornell");
    g.measurement_time(Duration::from_secs(3)).sample_size(20);
    g.throughput(Throughput::Elements(1));
    g.bench_function("light_floor_k4", |b| {
        let mut cost = Cost::default();
        b.iter(|| {
            visibility(
                &bvh,
                black_box(&polys[li]),
                li as u32,
                &polys[fi],
                fi as u32,
                &opts,
                &mut cost,
            )
        })
    });
    g.finish();
}

criterion_group!(
    benches,
    point_to_polygon,
    quadrature_pairs,
    hemicube_rows,
    visibility_estimates
);
criterion_main!(benches);
