//! Form factors on graphics hardware (Cohen & Greenberg 1985 designed the
//! hemicube for the z-buffer; Coombe, Harris & Lastra 2004 put radiosity on
//! programmable GPUs): [`GpuHemicube`] renders whole hemicube rows with
//! `wgpu`, many hemicubes per submission, the scene's polygons resident on the
//! device.
//!
//! It computes the same quantity as the CPU [`Hemicube`](super::Hemicube):
//! the same faces, pixel grid, delta form factors (the CPU's, uploaded in
//! fixed point and summed exactly in integers), tags and back-face rule. What
//! differs is the rasteriser: the hardware snaps vertices to its sub-pixel
//! grid (Vulkan guarantees 2⁻⁴ pixel; lavapipe and most GPUs use 2⁻⁸) and
//! works in f32, positions relative to the scene's centre. So a pixel whose
//! centre lies within that precision of a polygon's outline, or whose two
//! nearest polygons are equally deep in f32, may show the other polygon (on
//! an exact depth tie the GPU keeps the later polygon, the CPU the larger tag,
//! a back face over any front). Those ties are the only source of
//! disagreement; `tests/gpu_hemicube.rs` counts them. The near plane sits at
//! 10⁻⁹ of the farthest scene corner's distance (the CPU's at 10⁻⁹ of each
//! polygon's own extent): they differ only for polygons passing that close.
//!
//! Any Vulkan, Metal or DX12 adapter serves, a software one included (Mesa's
//! lavapipe: Debian's `mesa-vulkan-drivers`). Without one, [`GpuHemicube::new`]
//! returns [`GpuError::NoAdapter`], whose message names the fix.

mod context;
mod hemicube;

pub use context::{GpuContext, GpuError};
pub use hemicube::{GpuHemicube, HemicubeQuery, MAX_GPU_BATCH};
