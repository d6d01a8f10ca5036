//! OBJ + MTL loading (tobj).

use super::{LoadedScene, SceneError, SceneErrorKind};
use std::path::Path;

/// Loads an OBJ file and its MTL library.
pub fn load(path: &Path) -> Result<LoadedScene, SceneError> {
    Err(SceneError::at(
        path,
        None,
        SceneErrorKind::MissingObj {
            reason: "OBJ loading is not implemented yet".into(),
        },
    ))
}
