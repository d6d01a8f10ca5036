//! The pinhole camera: eye, look-at, up and vertical field of view over a
//! width × height image, checked once so that rendering never sees a bad one.

use crate::math::{Real, Vec3};
use crate::scene::Camera;
use thiserror::Error;

/// Why a camera cannot render.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CameraError {
    /// The field of view is not in (0°, 180°).
    #[error("field of view {0}° is not between 0° and 180° (exclusive): pass e.g. --fov 40")]
    Fov(Real),
    /// The eye is the look-at point, so there is no view direction.
    #[error("eye and look-at are the same point {0:?}: the camera has no view direction")]
    EyeIsLookAt(Vec3),
    /// The up vector is zero or parallel to the view direction.
    #[error("up {up:?} is zero or parallel to the view direction {dir:?}: pass another --up")]
    Up {
        /// The up vector given.
        up: Vec3,
        /// The view direction.
        dir: Vec3,
    },
    /// A zero width or height, or 2⁴⁸ pixels or more (each pixel's random
    /// stream is its index, and the path tracer's surface streams start at 2⁴⁸).
    #[error(
        "image size {0}×{1} has no pixels or too many (fewer than 2^48): pass e.g. --size 512x512"
    )]
    Resolution(u32, u32),
    /// A non-finite coordinate.
    #[error("camera has a non-finite coordinate")]
    NotFinite,
}

/// A checked pinhole camera with its image size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinholeCamera {
    /// The eye point.
    pub eye: Vec3,
    /// Unit view direction.
    forward: Vec3,
    /// Unit right vector scaled by tan(fov/2)·aspect.
    right: Vec3,
    /// Unit up vector scaled by tan(fov/2).
    up: Vec3,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl PinholeCamera {
    /// Checks `camera` and the image size.
    pub fn new(camera: &Camera, width: u32, height: u32) -> Result<PinholeCamera, CameraError> {
        let fov = camera.fov_y_degrees;
        if !(camera.eye.is_finite() && camera.look_at.is_finite() && camera.up.is_finite()) {
            return Err(CameraError::NotFinite);
        }
        if !(fov > 0.0 && fov < 180.0) {
            return Err(CameraError::Fov(fov));
        }
        if width == 0 || height == 0 || u64::from(width) * u64::from(height) >= 1 << 48 {
            return Err(CameraError::Resolution(width, height));
        }
        let dir = camera.look_at - camera.eye;
        if dir.length() <= 1e-12 * camera.eye.length().max(1.0) {
            return Err(CameraError::EyeIsLookAt(camera.eye));
        }
        let forward = dir.normalize();
        let right = forward.cross(camera.up);
        if right.length() <= 1e-9 * camera.up.length() || camera.up.length() == 0.0 {
            return Err(CameraError::Up {
                up: camera.up,
                dir: forward,
            });
        }
        let right = right.normalize();
        let up = right.cross(forward);
        let t = (fov.to_radians() * 0.5).tan();
        let aspect = width as Real / height as Real;
        Ok(PinholeCamera {
            eye: camera.eye,
            forward,
            right: right * (t * aspect),
            up: up * t,
            width,
            height,
        })
    }

    /// The unit direction through image point (x, y), in pixels from the top-left
    /// corner (pixel (i, j) covers [i, i+1) × [j, j+1)).
    pub fn direction(&self, x: Real, y: Real) -> Vec3 {
        let sx = 2.0 * x / self.width as Real - 1.0;
        let sy = 1.0 - 2.0 * y / self.height as Real;
        (self.forward + self.right * sx + self.up * sy).normalize()
    }
}
