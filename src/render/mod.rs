//! What does the camera see? A pinhole camera, ray casting of the radiosity
//! mesh with interpolated radiance, a final gather (direct light exact at each
//! pixel, one bounce read from the mesh), tone mapping, PNG and HDR output, a diffuse
//! Monte Carlo path tracer as an independent reference (Kajiya 1986; next-event
//! estimation and Russian roulette as in Pharr, Jakob & Humphreys, *pbrt*, ch. 13–14),
//! and image comparison metrics.

pub mod camera;
pub mod compare;
pub mod gather;
pub mod image;
pub mod locate;
pub mod path_tracer;
pub mod raycast;

pub use camera::{CameraError, PinholeCamera};
pub use gather::{GatherError, GatherOptions, Gatherer};
pub use image::{HdrImage, ImageError, ToneMap};
pub use raycast::{MeshRenderer, PixelSample, RenderOptions, Rendering};

use crate::math::Real;
use crate::mesh::Mesh;
use crate::progress::Quiet;
use crate::scene::{Camera, Scene};

/// Why a view could not be rendered to a file.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The camera or image size is unusable.
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// The image could not be written.
    #[error(transparent)]
    Image(#[from] ImageError),
    /// The mesh and the scene of a final gather do not belong together.
    #[error(transparent)]
    Gather(#[from] GatherError),
}

/// Renders `mesh` from `camera` at `width` × `height` with `opts` (by final
/// gather over `gather`'s scene when given) and writes the image to `out`
/// (format by extension, PNG tone-mapped by `tone`), the extension checked
/// before any work. Returns the rendering and its seconds (BVH builds
/// included). The default run's `out/cornell.png`.
pub fn render_to_file(
    mesh: &Mesh,
    camera: &Camera,
    (width, height): (u32, u32),
    opts: &RenderOptions,
    gather: Option<(&Scene, &GatherOptions)>,
    tone: &ToneMap,
    out: &std::path::Path,
) -> Result<(Rendering, Real), ViewError> {
    HdrImage::check_extension(out)?;
    let cam = PinholeCamera::new(camera, width, height)?;
    let t = std::time::Instant::now();
    let r = match gather {
        None => MeshRenderer::new(mesh).render(&cam, opts),
        Some((scene, g)) => Gatherer::new(mesh, scene)?.render(&cam, opts, g, &Quiet),
    };
    let secs = t.elapsed().as_secs_f64();
    r.image.save(out, tone)?;
    Ok((r, secs))
}
