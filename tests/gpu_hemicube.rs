//! The hemicube on graphics hardware against the CPU hemicube: the same rows,
//! pixel for pixel but for ties.

use radiosity::classic::{DEFAULT_EDGE_DIVISOR, elements};
use radiosity::form_factor::gpu::{GpuContext, GpuError, GpuHemicube, HemicubeQuery};
use radiosity::form_factor::hemicube::PIXEL_CENTRE;
use radiosity::form_factor::{Cost, Hemicube, HemicubeScratch};
use radiosity::geometry::Polygon;
use radiosity::math::Real;
use radiosity::scene::presets;

/// A GPU context, or None (with a note) where no adapter answers; under CI
/// (`CI` set) a missing adapter fails the test, since `.ci/run` installs
/// Mesa's software Vulkan driver.
pub fn gpu_context() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(c) => Some(c),
        Err(e) if std::env::var_os("CI").is_some() => panic!("CI needs a GPU adapter: {e}"),
        Err(e) => {
            eprintln!("skipped, no GPU adapter: {e}");
            None
        }
    }
}

/// How far the sample may move for a pixel to count as a tie: lavapipe (and
/// most GPUs) snap vertices to 2⁻⁸ pixel and work in f32; four times that step
/// covers both. (Vulkan allows rasterisers as coarse as 2⁻⁴ pixel, on which
/// this test would count more pixels as disagreeing.)
const TIE_SHIFT: Real = 1.0 / 64.0;

/// The pixels where the GPU's item buffer differs from the CPU's, and how
/// many of them are ties: pixels whose CPU item itself changes when the
/// sample moves by at most [`TIE_SHIFT`] (the centre lies on an outline, a
/// crack or a grazing polygon's sliver, to within the rasterisers' precision).
fn differing_pixels(
    cpu: &Hemicube,
    polys: &[Polygon],
    q: &HemicubeQuery,
    gpu_items: &[u32],
) -> (Vec<usize>, usize) {
    let centre = cpu.items(polys, q.centre, q.normal, q.skip, PIXEL_CENTRE);
    let differ: Vec<usize> = (0..centre.len())
        .filter(|&p| centre[p] != gpu_items[p])
        .collect();
    let mut tie = vec![false; centre.len()];
    if !differ.is_empty() {
        for dx in [-1.0, 0.0, 1.0] {
            for dy in [-1.0, 0.0, 1.0] {
                let s = (0.5 + dx * TIE_SHIFT, 0.5 + dy * TIE_SHIFT);
                let moved = cpu.items(polys, q.centre, q.normal, q.skip, s);
                for &p in &differ {
                    tie[p] |= moved[p] != centre[p];
                }
            }
        }
    }
    let ties = differ.iter().filter(|&&p| tie[p]).count();
    (differ, ties)
}

#[test]
fn gpu_rows_equal_cpu_rows_but_for_ties() {
    // The Cornell box's default classical mesh (2 192 elements) at 128², one
    // hemicube at every 23rd element's centre. Every pixel where the two
    // item buffers differ must be a tie; every row entry must equal the CPU's
    // to 1e-6 plus the deltas of the tie pixels that show it on either side
    // (the GPU sums the CPU's deltas in 2⁻⁵² fixed point: at most
    // 3·128²·2⁻⁵³ ≈ 5e-12 of rounding per entry).
    let Some(ctx) = gpu_context() else { return };
    let scene = presets::cornell();
    let els = elements::uniform(&scene, scene.bbox().diagonal() / DEFAULT_EDGE_DIVISOR);
    let polys = els.polygons();
    let res = 128;
    let gpu = GpuHemicube::with_context(ctx, &polys, res).unwrap();
    let cpu = Hemicube::new(res);
    let deltas: Vec<Real> = cpu
        .top_deltas()
        .iter()
        .chain((0..4).flat_map(|_| cpu.side_deltas().iter()))
        .copied()
        .collect();
    let queries: Vec<HemicubeQuery> = (0..polys.len())
        .step_by(23)
        .map(|i| HemicubeQuery {
            centre: els.elements[i].centroid,
            normal: els.elements[i].normal,
            skip: i as u32,
        })
        .collect();
    let n = polys.len();
    let mut rows = vec![0.0; queries.len() * n];
    let mut cost = Cost::default();
    gpu.rows_into(&queries, &mut rows, &mut cost).unwrap();
    assert_eq!(cost.form_factor_evals, queries.len() as u64);
    let mut scratch = HemicubeScratch::default();
    let (mut differing, mut ties, mut entries_off) = (0, 0, 0);
    let mut row = vec![0.0; n];
    for (q, gpu_row) in queries.iter().zip(rows.chunks(n)) {
        let items = gpu.items(q).unwrap();
        let (differ, t) = differing_pixels(&cpu, &polys, q, &items);
        differing += differ.len();
        ties += t;
        cpu.row_into(
            &polys,
            q.centre,
            q.normal,
            q.skip,
            &mut scratch,
            &mut row,
            &mut cost,
        );
        let cpu_items = cpu.items(&polys, q.centre, q.normal, q.skip, PIXEL_CENTRE);
        let mut allowance = vec![1e-6; n];
        for &p in &differ {
            for tag in [items[p], cpu_items[p]] {
                if let Some(a) = allowance.get_mut(tag.wrapping_sub(1) as usize) {
                    *a += deltas[p];
                }
            }
        }
        for j in 0..n {
            let d = (gpu_row[j] - row[j]).abs();
            assert!(
                d <= allowance[j],
                "row at {:?}, entry {j}: gpu {} cpu {} (allowed {})",
                q.centre,
                gpu_row[j],
                row[j],
                allowance[j]
            );
            entries_off += usize::from(d > 1e-6);
        }
    }
    let pixels = queries.len() * 3 * res * res;
    eprintln!(
        "{} hemicubes at {res}²: {differing} of {pixels} pixels differ ({:.4} %), all ties ({ties}); {entries_off} of {} entries differ by more than 1e-6",
        queries.len(),
        100.0 * differing as Real / pixels as Real,
        queries.len() * n
    );
    assert_eq!(ties, differing, "every differing pixel is a tie");
}

#[test]
fn gpu_rows_are_the_same_bits_every_time() {
    // Integer sums in any order: the rows do not depend on scheduling.
    let Some(ctx) = gpu_context() else { return };
    let scene = presets::cornell();
    let els = elements::uniform(&scene, scene.bbox().diagonal() / 8.0);
    let polys = els.polygons();
    let gpu = GpuHemicube::with_context(ctx, &polys, 64).unwrap();
    let queries: Vec<HemicubeQuery> = (0..polys.len())
        .map(|i| HemicubeQuery {
            centre: els.elements[i].centroid,
            normal: els.elements[i].normal,
            skip: i as u32,
        })
        .collect();
    let run = || {
        let mut rows = vec![0.0; queries.len() * polys.len()];
        gpu.rows_into(&queries, &mut rows, &mut Cost::default())
            .unwrap();
        rows
    };
    let (a, b) = (run(), run());
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    // A batch of one gives the same bits as a row inside a full batch.
    let mut one = vec![0.0; polys.len()];
    gpu.rows_into(&queries[5..6], &mut one, &mut Cost::default())
        .unwrap();
    assert_eq!(one, a[5 * polys.len()..6 * polys.len()]);
}

#[test]
fn too_large_a_hemicube_is_a_typed_error_before_any_work() {
    // 3·2²⁰ texels a side exceeds every adapter's texture limit; refused before
    // the 3·2⁴⁰ delta form factors would be computed.
    let Some(ctx) = gpu_context() else { return };
    let polys = presets::cornell().polygons();
    let err = GpuHemicube::with_context(ctx, &polys, 1 << 20).unwrap_err();
    assert!(matches!(err, GpuError::TooLarge(_)), "{err:?}");
    assert!(err.to_string().contains("use a resolution"), "{err}");
}

#[test]
fn no_adapter_is_a_typed_error_that_names_the_fix() {
    let err = GpuContext::with_backends(wgpu::Backends::empty()).unwrap_err();
    assert!(matches!(err, GpuError::NoAdapter(_)), "{err:?}");
    let msg = err.to_string();
    assert!(
        msg.contains("mesa-vulkan-drivers") && msg.contains("--kernel hemicube"),
        "{msg}"
    );
}

/// A hemicube kernel over one scene's polygons: `polygon_row(from, order)`
/// is F from polygon `from` (averaged over order × order placements) to
/// every polygon; `point_row(x, n)` F from the point x with normal n.
pub struct RowKernel {
    /// `cpu` or `gpu`.
    pub name: &'static str,
    cube: Cube,
    polygons: Vec<Polygon>,
    /// What every row so far cost, as the kernel counts it.
    cost: std::cell::Cell<Cost>,
}

/// Which hemicube a [`RowKernel`] runs.
enum Cube {
    Cpu(Hemicube),
    Gpu(Box<GpuHemicube>),
}

impl RowKernel {
    /// What the rows so far cost, as the kernel counts it.
    pub fn cost(&self) -> Cost {
        self.cost.get()
    }

    /// The row of polygon `from`, as [`Hemicube::polygon_row_into`].
    pub fn polygon_row(&self, from: usize, order: usize) -> Vec<Real> {
        let mut out = vec![0.0; self.polygons.len()];
        let mut cost = self.cost.get();
        match &self.cube {
            Cube::Cpu(cpu) => cpu.polygon_row_into(
                &self.polygons,
                from,
                order,
                &mut HemicubeScratch::default(),
                &mut out,
                &mut cost,
            ),
            Cube::Gpu(gpu) => gpu
                .polygon_rows_into(&[from], order, &mut out, &mut cost)
                .unwrap(),
        }
        self.cost.set(cost);
        out
    }

    /// The row of the point x with normal n, no polygon left out.
    pub fn point_row(&self, x: radiosity::math::Vec3, n: radiosity::math::Vec3) -> Vec<Real> {
        self.point_row_skipping(x, n, u32::MAX)
    }

    /// The row of the point x with normal n, polygon `skip` left out.
    pub fn point_row_skipping(
        &self,
        x: radiosity::math::Vec3,
        n: radiosity::math::Vec3,
        skip: u32,
    ) -> Vec<Real> {
        let mut cost = self.cost.get();
        let row = match &self.cube {
            Cube::Cpu(cpu) => cpu.row(&self.polygons, x, n, skip, &mut cost),
            Cube::Gpu(gpu) => {
                let mut out = vec![0.0; self.polygons.len()];
                let q = HemicubeQuery {
                    centre: x,
                    normal: n,
                    skip,
                };
                gpu.rows_into(&[q], &mut out, &mut cost).unwrap();
                out
            }
        };
        self.cost.set(cost);
        row
    }
}

/// The CPU hemicube and, where an adapter answers (always under CI), the
/// GPU hemicube, over `polygons` at `res`.
pub fn row_kernels(polygons: &[Polygon], res: usize) -> Vec<RowKernel> {
    let mut out = vec![RowKernel {
        name: "cpu",
        cube: Cube::Cpu(Hemicube::new(res)),
        polygons: polygons.to_vec(),
        cost: Default::default(),
    }];
    if let Some(ctx) = gpu_context() {
        out.push(RowKernel {
            name: "gpu",
            cube: Cube::Gpu(Box::new(
                GpuHemicube::with_context(ctx, polygons, res).unwrap(),
            )),
            polygons: polygons.to_vec(),
            cost: Default::default(),
        });
    }
    out
}

/// Runs the binary; (success, stdout, stderr).
fn radiosity(args: &[&str]) -> (bool, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_radiosity"))
        .args(args)
        .output()
        .expect("run the radiosity binary");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn cli_formfactor_and_solve_take_the_gpu_kernel() {
    if gpu_context().is_none() {
        return;
    }
    // One row of the light by both hemicubes at 64² from the light's centre:
    // the same row but for tie pixels, each at most one delta (2/64)²/π =
    // 3.1e-4 of F, a handful per hemicube (`gpu_rows_equal_cpu_rows_but_for_ties`).
    let (ok, out, err) = radiosity(&[
        "formfactor",
        "cornell",
        "--row",
        "light",
        "--method",
        "hemicube:64,gpu-hemicube:64",
        "--hemicube-points",
        "1",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let results = v["results"].as_array().unwrap();
    assert_eq!(results[1]["kernel"], "gpu-hemicube:64");
    let (cpu, gpu) = (&results[0]["row"], &results[1]["row"]);
    for (c, g) in cpu.as_array().unwrap().iter().zip(gpu.as_array().unwrap()) {
        let (c, g) = (c["value"].as_f64().unwrap(), g["value"].as_f64().unwrap());
        assert!((c - g).abs() < 10.0 * 3.1e-4, "{c} vs {g}");
    }
    // A classical solve with the GPU kernel, through the command line.
    let (ok, out, err) = radiosity(&[
        "solve",
        "furnace",
        "--method",
        "direct",
        "--kernel",
        "gpu-hemicube:32",
        "--max-edge",
        "0.5",
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("gpu-hemicube:32") || out.contains("converged"),
        "{out}"
    );
}

#[test]
fn cli_refuses_bad_gpu_kernel_names() {
    for bad in ["gpu-hemicube:1", "gpu-exact", "gpu-hemicube:x"] {
        let (ok, _, err) = radiosity(&["solve", "furnace", "--kernel", bad]);
        assert!(!ok, "{bad} accepted");
        assert!(
            err.contains("gpu-hemicube") && !err.contains("panicked"),
            "{bad}: {err}"
        );
    }
    for method in ["gpu-hemicube:1", "gpu-hemicube:100000", "hemicube:100000"] {
        let (ok, _, err) = radiosity(&[
            "formfactor",
            "cornell",
            "--row",
            "light",
            "--method",
            method,
        ]);
        assert!(
            !ok && err.contains("4096") && !err.contains("panicked"),
            "{method}: {err}"
        );
        if method.starts_with("gpu-") {
            assert!(err.contains("gpu-hemicube:N"), "{method}: {err}");
        }
    }
}
