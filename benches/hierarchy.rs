//! Hierarchical radiosity benches (HSA91): initial linking, refinement and one
//! gather + push-pull sweep, on the Cornell box and on the generated office at
//! 10³ input polygons, at the default settings; and the whole default run on
//! the Cornell box (the `cargo run --release` target).

use criterion::{Criterion, criterion_group, criterion_main};
use radiosity::hierarchy::{self, HierarchyConfig, Iteration, Stages};
use radiosity::scene::presets::{self, OfficeParams};
use std::hint::black_box;
use std::time::Duration;

fn stages(c: &mut Criterion) {
    let config = HierarchyConfig::default();
    let scenes = [
        ("cornell", presets::cornell()),
        (
            "office1000",
            presets::office(OfficeParams {
                polygons: 1000,
                ..Default::default()
            }),
        ),
    ];
    let mut group = c.benchmark_group("hierarchy");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));
    for (name, scene) in &scenes {
        let stages = Stages::new(scene, &config).unwrap();
        group.bench_function(format!("link/{name}"), |b| {
            b.iter(|| black_box(stages.link(scene).unwrap()))
        });
        // Refinement with the emission only (the first round of the loop).
        let linked = stages.link(scene).unwrap();
        group.bench_function(format!("refine/{name}"), |b| {
            b.iter(|| {
                let mut h = linked.clone();
                black_box(stages.refine(&mut h).unwrap())
            })
        });
        // One gather + push-pull on the converged default hierarchy.
        let mut solved = hierarchy::run(scene, &config).unwrap().hierarchy;
        group.bench_function(format!("sweep/{name}"), |b| {
            b.iter(|| black_box(solved.sweep(Iteration::GaussSeidel)))
        });
    }
    let cornell = &scenes[0].1;
    group.bench_function("run/cornell", |b| {
        b.iter(|| black_box(hierarchy::run(cornell, &config).unwrap().report.stats.links))
    });
    group.finish();
}

criterion_group!(benches, stages);
criterion_main!(benches);
