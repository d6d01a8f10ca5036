//! Hemicube rows per second, the GPU kernel (wgpu, batched) against the CPU
//! kernel (rayon over rows, as the classical assembly runs it), at 128² and
//! 512², on the Cornell box's default classical mesh (2 192 elements) and on
//! `office` at 10⁴ polygons. Each iteration computes 64 rows at the centres
//! of every (n/64)-th polygon. Without an adapter the GPU cases are skipped.
//!
//! ```text
//! cargo bench --bench gpu_hemicube
//! ```

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use radiosity::classic::{DEFAULT_EDGE_DIVISOR, elements};
use radiosity::form_factor::gpu::{GpuContext, GpuHemicube, HemicubeQuery};
use radiosity::form_factor::{Cost, Hemicube, HemicubeScratch};
use radiosity::geometry::Polygon;
use radiosity::scene::presets;
use rayon::prelude::*;
use std::hint::black_box;
use std::time::Duration;

const ROWS: usize = 64;

fn scenes() -> Vec<(&'static str, Vec<Polygon>)> {
    let cornell = presets::cornell();
    let mesh = elements::uniform(&cornell, cornell.bbox().diagonal() / DEFAULT_EDGE_DIVISOR);
    let office = presets::office(presets::OfficeParams {
        polygons: 10_000,
        ..Default::default()
    });
    vec![
        ("cornell_2192", mesh.polygons()),
        ("office_1e4", office.polygons()),
    ]
}

fn queries(polys: &[Polygon]) -> Vec<HemicubeQuery> {
    let step = (polys.len() / ROWS).max(1);
    (0..polys.len())
        .step_by(step)
        .take(ROWS)
        .map(|i| HemicubeQuery {
            centre: polys[i].centroid(),
            normal: polys[i].normal(),
            skip: i as u32,
        })
        .collect()
}

fn hemicube_rows(c: &mut Criterion) {
    let mut g = c.benchmark_group("hemicube_rows");
    g.measurement_time(Duration::from_secs(10)).sample_size(10);
    g.throughput(Throughput::Elements(ROWS as u64));
    for (name, polys) in scenes() {
        let qs = queries(&polys);
        let n = polys.len();
        for res in [128, 512] {
            let cpu = Hemicube::new(res);
            g.bench_function(format!("cpu_{name}_{res}"), |b| {
                b.iter(|| {
                    let rows: Vec<f64> = qs
                        .par_iter()
                        .map_init(HemicubeScratch::default, |scratch, q| {
                            let mut out = vec![0.0; n];
                            cpu.row_into(
                                &polys,
                                q.centre,
                                q.normal,
                                q.skip,
                                scratch,
                                &mut out,
                                &mut Cost::default(),
                            );
                            out[0]
                        })
                        .collect();
                    black_box(rows)
                })
            });
            let Ok(ctx) = GpuContext::new() else {
                eprintln!("no GPU adapter: gpu_{name}_{res} skipped");
                continue;
            };
            let gpu = GpuHemicube::with_context(ctx, &polys, res).expect("GPU hemicube");
            eprintln!(
                "gpu_{name}_{res}: {} (batch {})",
                gpu.adapter(),
                gpu.batch()
            );
            let mut out = vec![0.0; qs.len() * n];
            g.bench_function(format!("gpu_{name}_{res}"), |b| {
                b.iter(|| {
                    gpu.rows_into(&qs, &mut out, &mut Cost::default())
                        .expect("GPU rows");
                    black_box(out[0])
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, hemicube_rows);
criterion_main!(benches);
