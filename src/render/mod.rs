//! What does the camera see? A pinhole camera, ray casting of the radiosity
//! mesh with interpolated radiance, tone mapping, PNG and HDR output, a diffuse
//! Monte Carlo path tracer as an independent reference (Kajiya 1986; next-event
//! estimation and Russian roulette as in Pharr, Jakob & Humphreys, *pbrt*, ch. 13–14),
//! and image comparison metrics.

pub mod camera;
pub mod compare;
pub mod image;
pub mod path_tracer;
pub mod raycast;

pub use camera::{CameraError, PinholeCamera};
pub use image::{HdrImage, ImageError, ToneMap};
pub use raycast::{MeshRenderer, RenderOptions, Rendering};
