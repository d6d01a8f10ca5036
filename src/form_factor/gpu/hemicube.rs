//! [`GpuHemicube`]: hemicube rows rendered on the device in batches. Per batch
//! one submission: each hemicube's five faces drawn into its own layer of an
//! item texture with a depth buffer, one compute pass adding every pixel's
//! delta form factor to its polygon's row entry, and one copy of the rows back.

use super::context::{GpuContext, GpuError};
use crate::form_factor::Cost;
use crate::form_factor::hemicube::{Hemicube, face_axes, orthonormal_basis, placements};
use crate::geometry::{Aabb, Polygon};
use crate::math::{Real, Vec3};
use bytemuck::{Pod, Zeroable};
use std::sync::{Arc, Mutex};

/// The most hemicubes one submission renders.
pub const MAX_GPU_BATCH: usize = 64;

/// Delta form factors and row entries are integers in units of 2⁻⁵²: each
/// delta is rounded once (by at most 2⁻⁵³), and the sums are exact.
const FIXED_ONE: Real = 4_503_599_627_370_496.0;

/// The most bytes of item and depth textures a batch may hold.
const BATCH_TEXTURE_BYTES: usize = 256 << 20;

/// The near plane's distance as a fraction of the farthest scene corner's
/// (the CPU hemicube takes 10⁻⁹ of each polygon's own extent).
const NEAR_FRACTION: Real = 1e-9;

/// Where one hemicube stands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HemicubeQuery {
    /// The hemicube's centre.
    pub centre: Vec3,
    /// Its axis (need not be unit; zero gives an all-zero row).
    pub normal: Vec3,
    /// The polygon left out (the one the centre lies on), or
    /// [`NO_SKIP`](crate::form_factor::hemicube::NO_SKIP).
    pub skip: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct GpuVertex {
    position: [f32; 3],
    normal: [f32; 3],
    item: u32,
}

/// One face of one hemicube, as `hemicube.wgsl`'s `Face`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
struct GpuFace {
    rx: [f32; 4],
    ry: [f32; 4],
    rw: [f32; 4],
    eye: [f32; 4],
    skip: u32,
    pad: [u32; 3],
}

/// Hemicube rows of one scene's polygons on the GPU: the polygons stay on
/// the device; [`GpuHemicube::rows_into`] renders any number of hemicubes in
/// batches of [`GpuHemicube::batch`]. `Sync`: calls from several threads take
/// turns.
#[derive(Debug)]
pub struct GpuHemicube {
    context: GpuContext,
    resolution: usize,
    /// The scene's polygons (their hemicube placements are computed here).
    scene: Vec<Polygon>,
    /// Triangle-list indices (three per triangle of each polygon's fan).
    indices: u32,
    /// Positions on the device are relative to this point (the scene's centre).
    origin: Vec3,
    corners: [Vec3; 8],
    batch: usize,
    /// The pipelines, buffers and textures on the device.
    gpu: Resources,
    turn: Mutex<()>,
}

impl GpuHemicube {
    /// The hemicube of `resolution` (rounded up to an even number ≥ 2, as the
    /// CPU's) over `polygons`, on the first adapter found.
    pub fn new(polygons: &[Polygon], resolution: usize) -> Result<GpuHemicube, GpuError> {
        GpuHemicube::with_context(GpuContext::new()?, polygons, resolution)
    }

    /// [`GpuHemicube::new`] on the caller's device.
    pub fn with_context(
        context: GpuContext,
        polygons: &[Polygon],
        resolution: usize,
    ) -> Result<GpuHemicube, GpuError> {
        let res = Hemicube::even_resolution(resolution);
        let limits = &context.limits;
        let atlas_rows = res.saturating_mul(3);
        if atlas_rows > limits.max_texture_dimension_2d as usize {
            return Err(GpuError::TooLarge(format!(
                "hemicube resolution {res} needs a {res} × {atlas_rows} texture; `{}` allows \
                 {} texels a side: use a resolution ≤ {}",
                context.adapter,
                limits.max_texture_dimension_2d,
                (limits.max_texture_dimension_2d / 3) & !1
            )));
        }
        // Every buffer within what the adapter binds and allocates.
        let storage = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        let delta_bytes = (atlas_rows * res * 8) as u64;
        let row_bytes = polygons.len().max(1) as u64 * 8;
        let vertex_bytes = polygons.iter().map(|p| p.len() as u64).sum::<u64>()
            * std::mem::size_of::<GpuVertex>() as u64;
        let index_bytes = polygons
            .iter()
            .map(|p| p.len().saturating_sub(2) as u64 * 12)
            .sum::<u64>();
        if delta_bytes > storage
            || row_bytes > storage
            || vertex_bytes.max(index_bytes) > limits.max_buffer_size
        {
            return Err(GpuError::TooLarge(format!(
                "{} polygons at hemicube resolution {res} need buffers of {} bytes; `{}` \
                 allocates at most {} (and binds {storage}): use fewer elements (a larger \
                 --max-edge), a lower resolution, or the CPU kernel",
                polygons.len(),
                delta_bytes
                    .max(row_bytes)
                    .max(vertex_bytes)
                    .max(index_bytes),
                context.adapter,
                limits.max_buffer_size
            )));
        }
        let storage = storage as usize;
        let row_bytes = row_bytes as usize;
        let cpu = Hemicube::new(res);
        let layer_bytes = atlas_rows * res * 8;
        let batch = (BATCH_TEXTURE_BYTES / layer_bytes)
            .min(storage / row_bytes)
            .min(limits.max_texture_array_layers as usize)
            .clamp(1, MAX_GPU_BATCH);

        // The scene, relative to its centre, one triangle fan per polygon.
        let bbox = polygons.iter().fold(Aabb::EMPTY, |b, p| b.union(p.bbox()));
        let (lo, hi) = if bbox.is_empty() {
            (Vec3::ZERO, Vec3::ZERO)
        } else {
            (bbox.min, bbox.max)
        };
        let origin = 0.5 * (lo + hi);
        let corners = std::array::from_fn(|k| {
            Vec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            )
        });
        let mut vertices = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        for (j, poly) in polygons.iter().enumerate() {
            let v = poly.vertices();
            let normal = f32x3(poly.normal());
            let first = vertices.len();
            vertices.extend(v.iter().map(|&p| GpuVertex {
                position: f32x3(p - origin),
                normal,
                item: j as u32,
            }));
            // A fan from the first vertex (the provoking one, whose tag the
            // triangle takes, is the first of each triangle: the polygon's).
            for k in 1..v.len().saturating_sub(1) {
                indices.extend([first, first + k, first + k + 1].map(|i| i as u32));
            }
            if vertices.len() > u32::MAX as usize {
                return Err(GpuError::TooLarge(format!(
                    "more than 2³² vertices in {} polygons: a draw cannot address them",
                    polygons.len()
                )));
            }
        }

        // The CPU's delta form factors in fixed point, one per atlas pixel.
        let mut deltas: Vec<[u32; 2]> = Vec::with_capacity(atlas_rows * res);
        let fixed = |d: Real| {
            let q = (d * FIXED_ONE).round() as u64;
            [q as u32, (q >> 32) as u32]
        };
        deltas.extend(cpu.top_deltas().iter().map(|&d| fixed(d)));
        for _ in 0..4 {
            deltas.extend(cpu.side_deltas().iter().map(|&d| fixed(d)));
        }

        let (device, queue) = (&context.device, &context.queue);
        let built = context.checked(|| {
            build_resources(
                device,
                queue,
                res,
                batch,
                polygons.len(),
                &vertices,
                &indices,
                &deltas,
            )
        })?;
        Ok(GpuHemicube {
            resolution: res,
            scene: polygons.to_vec(),
            indices: indices.len() as u32,
            origin,
            corners,
            batch,
            gpu: built,
            turn: Mutex::new(()),
            context,
        })
    }

    /// Pixels along the top face's side (even).
    pub fn resolution(&self) -> usize {
        self.resolution
    }

    /// Hemicubes per submission.
    pub fn batch(&self) -> usize {
        self.batch
    }

    /// The adapter's name, backend and driver.
    pub fn adapter(&self) -> &str {
        &self.context.adapter
    }

    /// The number of polygons (row length).
    pub fn len(&self) -> usize {
        self.scene.len()
    }

    /// True for a scene without polygons.
    pub fn is_empty(&self) -> bool {
        self.scene.is_empty()
    }

    /// One row per query, `out[q·n + j] = F(query q → polygon j)`, visibility
    /// included, as [`Hemicube::row_into`] defines it (`out.len()` = queries
    /// × polygons, overwritten). Cost: one evaluation per query.
    pub fn rows_into(
        &self,
        queries: &[HemicubeQuery],
        out: &mut [Real],
        cost: &mut Cost,
    ) -> Result<(), GpuError> {
        let n = self.scene.len();
        assert_eq!(out.len(), queries.len() * n, "one row per query");
        if n == 0 {
            return Ok(());
        }
        let _turn = self.turn.lock().unwrap_or_else(|p| p.into_inner());
        for (chunk, rows) in queries
            .chunks(self.batch)
            .zip(out.chunks_mut(self.batch * n))
        {
            self.run_batch(chunk, rows)?;
            cost.form_factor_evals += chunk.len() as u64;
        }
        Ok(())
    }

    /// F_{i→j} for every j averaged over each source polygon `from[k]`, into
    /// `out[k·n ..]`: [`Hemicube::polygon_row_into`]'s order × order hemicubes
    /// per source, their rows weighted in the same order; all sources' hemicubes
    /// go through [`GpuHemicube::rows_into`] together. Cost: order² rows per source.
    pub fn polygon_rows_into(
        &self,
        from: &[usize],
        order: usize,
        out: &mut [Real],
        cost: &mut Cost,
    ) -> Result<(), GpuError> {
        let sources: Vec<(Polygon, u32)> =
            from.iter().map(|&i| (self.scene[i], i as u32)).collect();
        self.source_rows_into(&sources, order, out, cost)
    }

    /// [`GpuHemicube::polygon_rows_into`] from polygons that need not be in
    /// the scene: each source's hemicubes sit on `sources[k].0` and leave out
    /// the scene's polygon `sources[k].1` (or none: `NO_SKIP`).
    pub fn source_rows_into(
        &self,
        sources: &[(Polygon, u32)],
        order: usize,
        out: &mut [Real],
        cost: &mut Cost,
    ) -> Result<(), GpuError> {
        let n = self.scene.len();
        assert_eq!(out.len(), sources.len() * n, "one row per source");
        out.fill(0.0);
        let mut queries = Vec::new();
        let mut weights = Vec::new();
        for (k, (poly, skip)) in sources.iter().enumerate() {
            for (centre, w) in placements(poly, order) {
                queries.push(HemicubeQuery {
                    centre,
                    normal: poly.normal(),
                    skip: *skip,
                });
                weights.push((k, w));
            }
        }
        let mut rows = vec![0.0; queries.len() * n];
        self.rows_into(&queries, &mut rows, cost)?;
        for (&(k, w), row) in weights.iter().zip(rows.chunks_exact(n.max(1))) {
            for (o, r) in out[k * n..(k + 1) * n].iter_mut().zip(row) {
                *o += w * r;
            }
        }
        Ok(())
    }

    /// The item buffer of one hemicube, in the atlas layout of
    /// [`Hemicube::items`]: per pixel j + 1 for polygon j's front, `u32::MAX`
    /// for a back, 0 for none. For comparing with the CPU pixel by pixel.
    pub fn items(&self, query: &HemicubeQuery) -> Result<Vec<u32>, GpuError> {
        let res = self.resolution as u32;
        let rows = 3 * res;
        let padded = (res * 4).div_ceil(256) * 256;
        let _turn = self.turn.lock().unwrap_or_else(|p| p.into_inner());
        let ctx = &self.context;
        let buffer = ctx.checked(|| {
            ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("hemicube items readback"),
                size: u64::from(padded * rows),
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            })
        })?;
        ctx.checked(|| {
            self.write_faces(std::slice::from_ref(query));
            let mut encoder = ctx.device.create_command_encoder(&Default::default());
            self.encode_render(&mut encoder, 1);
            encoder.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: &self.gpu.items,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(padded),
                        rows_per_image: Some(rows),
                    },
                },
                wgpu::Extent3d {
                    width: res,
                    height: rows,
                    depth_or_array_layers: 1,
                },
            );
            ctx.queue.submit([encoder.finish()]);
        })?;
        let words = self.read_back(&buffer, u64::from(padded * rows))?;
        let mut out = Vec::with_capacity((res * rows) as usize);
        for line in words.chunks((padded / 4) as usize) {
            out.extend_from_slice(&line[..res as usize]);
        }
        Ok(out)
    }

    /// Renders and sums one batch (`queries.len()` ≤ batch) into `out`.
    fn run_batch(&self, queries: &[HemicubeQuery], out: &mut [Real]) -> Result<(), GpuError> {
        let n = self.scene.len();
        let ctx = &self.context;
        let row_bytes = (queries.len() * n * 8) as u64;
        ctx.checked(|| {
            self.write_faces(queries);
            let mut encoder = ctx.device.create_command_encoder(&Default::default());
            encoder.clear_buffer(&self.gpu.rows, 0, Some(row_bytes));
            self.encode_render(&mut encoder, queries.len());
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                pass.set_pipeline(&self.gpu.accumulate);
                pass.set_bind_group(0, &self.gpu.accumulate_group, &[]);
                let res = self.resolution as u32;
                pass.dispatch_workgroups(
                    res.div_ceil(8),
                    (3 * res).div_ceil(8),
                    queries.len() as u32,
                );
            }
            encoder.copy_buffer_to_buffer(&self.gpu.rows, 0, &self.gpu.readback, 0, row_bytes);
            ctx.queue.submit([encoder.finish()]);
        })?;
        let words = self.read_back(&self.gpu.readback, row_bytes)?;
        for (o, w) in out.iter_mut().zip(words.chunks_exact(2)) {
            let fixed = u64::from(w[0]) | (u64::from(w[1]) << 32);
            *o = fixed as Real / FIXED_ONE;
        }
        Ok(())
    }

    /// Writes the five faces of each query into the faces buffer.
    fn write_faces(&self, queries: &[HemicubeQuery]) {
        let mut faces = Vec::with_capacity(queries.len() * 5);
        for q in queries {
            faces.extend(self.query_faces(q));
        }
        self.context
            .queue
            .write_buffer(&self.gpu.faces, 0, bytemuck::cast_slice(&faces));
    }

    /// The clip rows of one hemicube's faces. With (a, b, w) the face's
    /// coordinates of the offset r from the centre, the top face's clip
    /// position is (a, −b, near, w) and a side's (a, w − 2b, near, w): the
    /// pixel grid of the CPU's, and the side's clip volume ends at the horizon.
    fn query_faces(&self, q: &HemicubeQuery) -> [GpuFace; 5] {
        let n = q.normal.normalize_or_zero();
        if n == Vec3::ZERO || !q.centre.is_finite() {
            // Clip (0, 0, 1, 0): z > w for every vertex, outside the clip volume.
            let outside = GpuFace {
                eye: [0.0, 0.0, 0.0, 1.0],
                ..GpuFace::default()
            };
            return [outside; 5];
        }
        let (t, b) = orthonormal_basis(n);
        let far = self
            .corners
            .iter()
            .map(|c| (*c - q.centre).length())
            .fold(0.0, Real::max);
        // Positive in f32 even for a point-sized scene, so that depths order.
        let near = ((NEAR_FRACTION * far) as f32).max(f32::MIN_POSITIVE);
        let eye = f32x3(q.centre - self.origin);
        std::array::from_fn(|face| {
            let [a, up, w] = face_axes(t, b, n, face);
            let y = if face == 0 { -up } else { w - 2.0 * up };
            GpuFace {
                rx: f32x4(a),
                ry: f32x4(y),
                rw: f32x4(w),
                eye: [eye[0], eye[1], eye[2], near],
                skip: q.skip,
                pad: [0; 3],
            }
        })
    }

    /// One render pass per hemicube of the batch into its texture layer,
    /// five viewports, the polygons in index order.
    fn encode_render(&self, encoder: &mut wgpu::CommandEncoder, count: usize) {
        let res = self.resolution as u32;
        let half = res / 2;
        for slot in 0..count {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("hemicube"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &self.gpu.item_layers[slot],
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.gpu.depth_layers[slot],
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(0.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.gpu.render);
            pass.set_bind_group(0, &self.gpu.render_group, &[]);
            pass.set_vertex_buffer(0, self.gpu.vertex_buffer.slice(..));
            pass.set_index_buffer(self.gpu.index_buffer.slice(..), wgpu::IndexFormat::Uint32);
            for face in 0..5u32 {
                let (y, h) = if face == 0 {
                    (0, res)
                } else {
                    (res + (face - 1) * half, half)
                };
                pass.set_viewport(0.0, y as f32, res as f32, h as f32, 0.0, 1.0);
                pass.set_scissor_rect(0, y, res, h);
                let instance = slot as u32 * 5 + face;
                pass.draw_indexed(0..self.indices, 0, instance..instance + 1);
            }
        }
    }

    /// Maps `buffer`'s first `bytes`, copies them out as words, unmaps; wgpu's
    /// errors on the way are caught as [`GpuError`].
    fn read_back(&self, buffer: &wgpu::Buffer, bytes: u64) -> Result<Vec<u32>, GpuError> {
        let ctx = &self.context;
        let failed = |message: String| GpuError::Failed {
            adapter: ctx.adapter.clone(),
            message,
        };
        let done: Arc<Mutex<Option<Result<(), wgpu::BufferAsyncError>>>> = Arc::default();
        let flag = done.clone();
        ctx.checked(|| {
            buffer.map_async(wgpu::MapMode::Read, ..bytes, move |r| {
                *flag.lock().unwrap_or_else(|p| p.into_inner()) = Some(r);
            });
        })?;
        ctx.wait()?;
        match done.lock().unwrap_or_else(|p| p.into_inner()).take() {
            Some(Ok(())) => {}
            Some(Err(e)) => return Err(failed(e.to_string())),
            None => return Err(failed("the readback was never mapped".into())),
        }
        ctx.checked(|| {
            let words = buffer
                .get_mapped_range(..bytes)
                .map(|view| bytemuck::cast_slice::<u8, u32>(&view).to_vec())
                .map_err(|e| failed(e.to_string()));
            buffer.unmap();
            words
        })?
    }
}

/// What [`build_resources`] makes.
#[derive(Debug)]
struct Resources {
    render: wgpu::RenderPipeline,
    accumulate: wgpu::ComputePipeline,
    vertex_buffer: wgpu::Buffer,
    index_buffer: wgpu::Buffer,
    faces: wgpu::Buffer,
    rows: wgpu::Buffer,
    readback: wgpu::Buffer,
    render_group: wgpu::BindGroup,
    accumulate_group: wgpu::BindGroup,
    items: wgpu::Texture,
    item_layers: Vec<wgpu::TextureView>,
    depth_layers: Vec<wgpu::TextureView>,
}

/// The pipelines, buffers and textures of a batch of `batch` hemicubes.
#[allow(clippy::too_many_arguments)]
fn build_resources(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    res: usize,
    batch: usize,
    polygons: usize,
    vertices: &[GpuVertex],
    indices: &[u32],
    deltas: &[[u32; 2]],
) -> Resources {
    // Buffers with contents: created unmapped and written by the queue, so
    // that a failed allocation is an error in the caller's scope, not a panic.
    let filled = |label: &str, contents: &[u8], usage: wgpu::BufferUsages| {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: contents.len() as u64,
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        queue.write_buffer(&buffer, 0, contents);
        buffer
    };
    let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("hemicube.wgsl"),
        source: wgpu::ShaderSource::Wgsl(include_str!("hemicube.wgsl").into()),
    });
    let render = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("hemicube render"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &shader,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<GpuVertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint32],
            })],
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: wgpu::TextureFormat::Depth32Float,
            depth_write_enabled: Some(true),
            // The larger near/w is the nearer; on a tie the later (larger) index
            // wins (the CPU gives a tie to the larger tag, a back face's
            // u32::MAX over any front: another tie the two may settle apart).
            depth_compare: Some(wgpu::CompareFunction::GreaterEqual),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &shader,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: wgpu::TextureFormat::R32Uint,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    });
    let accumulate = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("hemicube accumulate"),
        layout: None,
        module: &shader,
        entry_point: Some("accumulate"),
        compilation_options: Default::default(),
        cache: None,
    });
    let (w, h) = (res as u32, 3 * res as u32);
    let texture = |format, usage, label| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: batch as u32,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
            texture_binding_view_dimension: Some(wgpu::TextureViewDimension::D2Array),
        })
    };
    let items = texture(
        wgpu::TextureFormat::R32Uint,
        wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        "hemicube items",
    );
    let depth = texture(
        wgpu::TextureFormat::Depth32Float,
        wgpu::TextureUsages::RENDER_ATTACHMENT,
        "hemicube depth",
    );
    let layers = |t: &wgpu::Texture| -> Vec<wgpu::TextureView> {
        (0..batch as u32)
            .map(|l| {
                t.create_view(&wgpu::TextureViewDescriptor {
                    dimension: Some(wgpu::TextureViewDimension::D2),
                    base_array_layer: l,
                    array_layer_count: Some(1),
                    ..Default::default()
                })
            })
            .collect()
    };
    let item_layers = layers(&items);
    let depth_layers = layers(&depth);
    let items_array = items.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    });
    // A zero-length buffer cannot be bound: an empty scene still gets one
    // vertex and one index (and draws none).
    let vertex_bytes: &[u8] = if vertices.is_empty() {
        &[0; std::mem::size_of::<GpuVertex>()]
    } else {
        bytemuck::cast_slice(vertices)
    };
    let vertex_buffer = filled(
        "hemicube vertices",
        vertex_bytes,
        wgpu::BufferUsages::VERTEX,
    );
    let index_bytes: &[u8] = if indices.is_empty() {
        &[0; 4]
    } else {
        bytemuck::cast_slice(indices)
    };
    let index_buffer = filled("hemicube indices", index_bytes, wgpu::BufferUsages::INDEX);
    let faces = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("hemicube faces"),
        size: (batch * 5 * std::mem::size_of::<GpuFace>()) as u64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let delta_buffer = filled(
        "hemicube deltas",
        bytemuck::cast_slice(deltas),
        wgpu::BufferUsages::STORAGE,
    );
    let row_bytes = (batch * polygons.max(1) * 8) as u64;
    let rows = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("hemicube rows"),
        size: row_bytes,
        usage: wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("hemicube rows readback"),
        size: row_bytes,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let dims = filled(
        "hemicube dims",
        bytemuck::cast_slice(&[polygons as u32, w, h, 0]),
        wgpu::BufferUsages::UNIFORM,
    );
    let render_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("hemicube render"),
        layout: &render.get_bind_group_layout(0),
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: faces.as_entire_binding(),
        }],
    });
    let accumulate_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("hemicube accumulate"),
        layout: &accumulate.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(&items_array),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: delta_buffer.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: rows.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 4,
                resource: dims.as_entire_binding(),
            },
        ],
    });
    Resources {
        render,
        accumulate,
        vertex_buffer,
        index_buffer,
        faces,
        rows,
        readback,
        render_group,
        accumulate_group,
        items,
        item_layers,
        depth_layers,
    }
}

fn f32x3(v: Vec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn f32x4(v: Vec3) -> [f32; 4] {
    [v.x as f32, v.y as f32, v.z as f32, 0.0]
}
