//! What is lit? The scene model, built-in presets, OBJ + MTL loading and validation.

mod cornell_data;
pub mod model;
pub mod presets;

pub use model::{Camera, Material, Patch, Scene, Surface};
