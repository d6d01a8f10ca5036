//! What is lit? The scene model, built-in presets, OBJ + MTL loading and validation.
//!
//! The front door is [`load`]: a [`SceneSpec`] (a preset with its parameters,
//! or an OBJ path) in, a validated [`Scene`] and its warnings out.
//!
//! ```
//! use radiosity::scene::{self, SceneSpec};
//! let loaded = scene::load(&"cornell".parse::<SceneSpec>().unwrap()).unwrap();
//! assert_eq!(loaded.scene.patches.len(), 20);
//! assert!(loaded.warnings.is_empty());
//! ```

pub mod conform;
mod cornell_data;
pub mod error;
pub mod model;
pub mod obj;
pub mod polygonize;
pub mod presets;
pub mod spec;
pub mod summary;
pub mod validate;

pub use error::{SceneError, SceneErrorKind, SceneWarning, SceneWarningKind};
pub use model::{Camera, Material, Patch, Scene, Surface};
pub use spec::SceneSpec;

use crate::math::Real;

/// A validated scene and the warnings its loading raised (for the caller to print).
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedScene {
    /// The scene, ready for the solvers.
    pub scene: Scene,
    /// What was odd about it and what was done (dropped faces, split quads …).
    pub warnings: Vec<SceneWarning>,
}

/// How [`load_with`] prepares a scene for the solvers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoadOptions {
    /// Split patches along the outlines of near parallel faces
    /// ([`conform::split_along_near_faces`]; default: true).
    pub split_near_faces: bool,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            split_near_faces: true,
        }
    }
}

/// Builds or reads the scene `spec` names and validates it
/// ([`validate::validate`]): presets are checked like files, so a furnace with
/// ρ = 1 is an error here, not a divergent solve later. Patches are split
/// along the outlines of near parallel faces ([`LoadOptions`]).
pub fn load(spec: &SceneSpec) -> Result<LoadedScene, SceneError> {
    load_with(spec, &LoadOptions::default())
}

/// [`load`] with options.
pub fn load_with(spec: &SceneSpec, opts: &LoadOptions) -> Result<LoadedScene, SceneError> {
    let mut scene = match spec {
        SceneSpec::Cornell => presets::cornell(),
        SceneSpec::Furnace(p) => {
            positive("furnace", "side", p.side)?;
            presets::furnace(*p)
        }
        SceneSpec::Plates(p) => {
            positive("plates", "side", p.side)?;
            positive("plates", "distance", p.distance)?;
            presets::plates(*p)
        }
        SceneSpec::Office(p) => {
            if !presets::OFFICE_POLYGONS.contains(&p.polygons) {
                return Err(SceneError::new(SceneErrorKind::BadParameter {
                    preset: "office",
                    name: "polygons",
                    value: p.polygons.to_string(),
                    expected: "use 100 to 10000000 polygons",
                }));
            }
            presets::office(*p)
        }
        SceneSpec::Obj { path } => return Ok(prepared(obj::load(path)?, opts)),
    };
    let warnings = validate::validate(&mut scene)?;
    Ok(prepared(LoadedScene { scene, warnings }, opts))
}

/// A validated scene made ready for the solvers as `opts` asks.
fn prepared(mut loaded: LoadedScene, opts: &LoadOptions) -> LoadedScene {
    if opts.split_near_faces {
        conform::split_along_near_faces(&mut loaded.scene);
    }
    loaded
}

fn positive(preset: &'static str, name: &'static str, value: Real) -> Result<(), SceneError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SceneError::new(SceneErrorKind::BadParameter {
            preset,
            name,
            value: value.to_string(),
            expected: "it must be a finite length > 0",
        }))
    }
}
