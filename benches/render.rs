//! Meshing, rendering and path-tracing throughput on the Cornell box.
//!
//! - `mesh/cornell_10k_leaves`: conforming mesh of ≈ 10⁴ adaptively refined
//!   leaves (T-vertices around the light), smooth reconstruction;
//! - `render/cornell_512`: 512 × 512 ray casting of the mesh of the classical
//!   solution (defaults), 1 and 4 × 4 samples per pixel;
//! - `path_tracer/cornell_64x64_4spp`: the reference path tracer (16 384 paths).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use radiosity::geometry::Polygon;
use radiosity::math::{Rgb, Vec3};
use radiosity::mesh::{self, MeshOptions};
use radiosity::render::path_tracer::{PathTracer, PathTracerOptions};
use radiosity::render::{MeshRenderer, PinholeCamera, RenderOptions};
use radiosity::scene::{Scene, presets};
use radiosity::solution::{Solution, SolvedElement};
use std::hint::black_box;
use std::time::Duration;

/// Leaves at depth `base` everywhere, down to `base + 4` within five element
/// sizes of `focus`.
fn adaptive(scene: &Scene, base: u32, focus: Vec3) -> Solution {
    let mut elements = Vec::new();
    let mut stack: Vec<(Polygon, u32, u32)> = scene
        .patches
        .iter()
        .enumerate()
        .map(|(i, p)| (p.polygon, 0, i as u32))
        .collect();
    while let Some((poly, depth, patch)) = stack.pop() {
        let near = (poly.centroid() - focus).length() < 5.0 * poly.max_edge_length();
        if depth < base || (depth < base + 4 && near) {
            stack.extend(poly.split4().into_iter().map(|c| (c, depth + 1, patch)));
        } else {
            let c = poly.centroid();
            elements.push(SolvedElement {
                polygon: poly,
                patch,
                radiosity: Rgb::new(1.0 + c.x / 500.0, 1.0 + c.y / 500.0, 1.0),
            });
        }
    }
    Solution { elements }
}

fn bench(c: &mut Criterion) {
    let scene = presets::cornell();
    let sol = adaptive(&scene, 4, Vec3::new(213.0, 548.8, 227.0));
    let mut g = c.benchmark_group("mesh");
    g.measurement_time(Duration::from_secs(3)).sample_size(10);
    g.throughput(Throughput::Elements(sol.elements.len() as u64));
    g.bench_function(format!("cornell_{}_leaves", sol.elements.len()), |b| {
        b.iter(|| black_box(mesh::build(&scene, &sol, &MeshOptions::default()).unwrap()))
    });
    g.finish();

    let run = radiosity::classic::run(&scene, &Default::default()).unwrap();
    let m = mesh::build(&scene, &run.solution, &MeshOptions::default()).unwrap();
    let renderer = MeshRenderer::new(&m);
    let cam = PinholeCamera::new(&scene.camera.unwrap(), 512, 512).unwrap();
    let mut g = c.benchmark_group("render");
    g.measurement_time(Duration::from_secs(3)).sample_size(10);
    for aa in [1, 4] {
        g.throughput(Throughput::Elements(512 * 512 * (aa * aa) as u64));
        g.bench_function(
            format!("cornell_512_aa{aa}_{}_tris", m.triangles.len()),
            |b| {
                let opts = RenderOptions {
                    aa,
                    ..Default::default()
                };
                b.iter(|| black_box(renderer.render(&cam, &opts)))
            },
        );
    }
    g.finish();

    let pt = PathTracer::new(&scene);
    let cam = PinholeCamera::new(&scene.camera.unwrap(), 64, 64).unwrap();
    let opts = PathTracerOptions {
        spp: 4,
        ..Default::default()
    };
    let mut g = c.benchmark_group("path_tracer");
    g.measurement_time(Duration::from_secs(3)).sample_size(10);
    g.throughput(Throughput::Elements(64 * 64 * 4));
    g.bench_function("cornell_64x64_4spp", |b| {
        b.iter(|| black_box(pt.render(&cam, &opts)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
