//! Outputs that other tools read: the run record of `radiosity solve --json`
//! (DESIGN.md's schema) and atomic file writing, so that an interrupted run
//! never leaves a half-written file behind.

use crate::solution::SurfaceRadiance;
use crate::solve::{IterationRecord, Stats};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// One run, as `radiosity solve --json FILE` writes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// The scene's name.
    pub scene: String,
    /// The method's name (`jacobi`, `hierarchical` …).
    pub method: String,
    /// The method's parameters, as a JSON object.
    pub params: serde_json::Map<String, serde_json::Value>,
    /// The run's statistics.
    pub stats: Stats,
    /// Mean outgoing radiance of each surface.
    pub surfaces: Vec<SurfaceRadiance>,
    /// The convergence history.
    pub history: Vec<IterationRecord>,
}

/// Writes `bytes` to `path` atomically: to a temporary file in the same folder,
/// flushed to disk, then renamed over `path`. Creates missing parent folders.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".to_string());
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_content() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub").join("a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let leftovers = std::fs::read_dir(p.parent().unwrap()).unwrap().count();
        assert_eq!(leftovers, 1);
    }
}
