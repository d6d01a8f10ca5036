//! Batch snapshots (`solve --snapshot-every N --snapshots DIR`): a [`Watch`]
//! that, every N steps, writes the current solution's image from the scene's
//! camera and its per-surface radiance, for progressive and iterative
//! methods alike.
//!
//! Step k's files are `DIR/step_00000k.png` (or the extension asked for) and
//! `DIR/step_00000k.json`; the JSON is a [`SnapshotRecord`]. Each file is
//! written atomically. A step the hierarchy records twice (the last sweep of
//! a refinement round, then the start of the next round after refinement) is
//! written once, at its first record: the state a solve stopped at that
//! iteration returns.

use crate::io::write_atomic;
use crate::mesh::{self, MeshOptions};
use crate::render::{self, GatherOptions, RenderOptions, ToneMap};
use crate::scene::{Camera, Scene};
use crate::solution::SurfaceRadiance;
use crate::solve::{Control, IterationRecord, SolveView, Watch};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// One snapshot's JSON: the step and the per-surface radiance at it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SnapshotRecord {
    /// The scene's name.
    pub scene: String,
    /// The method's name.
    pub method: String,
    /// The step's entry of the convergence history.
    pub step: IterationRecord,
    /// The number of leaves at the step.
    pub leaves: usize,
    /// Mean outgoing radiance of each surface at the step.
    pub surfaces: Vec<SurfaceRadiance>,
}

/// What a snapshot image looks like.
#[derive(Clone, Debug)]
pub struct SnapshotImage {
    /// The camera (the scene's).
    pub camera: Camera,
    /// Width × height in pixels.
    pub size: (u32, u32),
    /// Ray casting options (anti-aliasing).
    pub render: RenderOptions,
    /// Mesh reconstruction (smooth or flat).
    pub mesh: MeshOptions,
    /// Tone mapping of PNG output.
    pub tone: ToneMap,
    /// A final gather instead of the mesh's radiance, when given.
    pub gather: Option<GatherOptions>,
    /// The image file's extension (`png`, `exr`, `pfm`).
    pub extension: String,
}

/// Why snapshots could not be written.
#[derive(Debug, thiserror::Error)]
pub enum SnapshotError {
    /// `--snapshot-every 0` asks for no snapshots.
    #[error("--snapshot-every 0 writes nothing: give a step count of 1 or more")]
    ZeroInterval,
    /// A file could not be written.
    #[error("writing snapshot {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Writes a snapshot every `every` steps; the first error stops the solve
/// and is kept for [`SnapshotWriter::finish`].
pub struct SnapshotWriter<'a> {
    scene: &'a Scene,
    method: String,
    every: usize,
    dir: PathBuf,
    image: SnapshotImage,
    state: Mutex<WriterState>,
}

#[derive(Default)]
struct WriterState {
    last: Option<usize>,
    written: Vec<PathBuf>,
    error: Option<SnapshotError>,
}

impl<'a> SnapshotWriter<'a> {
    /// A writer of `method`'s snapshots of `scene` into `dir`, every `every` steps.
    pub fn new(
        scene: &'a Scene,
        method: &str,
        every: usize,
        dir: &Path,
        image: SnapshotImage,
    ) -> Result<Self, SnapshotError> {
        if every == 0 {
            return Err(SnapshotError::ZeroInterval);
        }
        Ok(SnapshotWriter {
            scene,
            method: method.to_string(),
            every,
            dir: dir.to_path_buf(),
            image,
            state: Mutex::new(WriterState::default()),
        })
    }

    /// The files written so far, or the first error.
    pub fn finish(self) -> Result<Vec<PathBuf>, SnapshotError> {
        let state = self.state.into_inner().unwrap_or_else(|e| e.into_inner());
        match state.error {
            Some(e) => Err(e),
            None => Ok(state.written),
        }
    }

    /// The path of step `k`'s file with extension `ext`.
    pub fn path(dir: &Path, k: usize, ext: &str) -> PathBuf {
        dir.join(format!("step_{k:06}.{ext}"))
    }

    fn write(
        &self,
        record: &IterationRecord,
        view: &dyn SolveView,
    ) -> Result<Vec<PathBuf>, SnapshotError> {
        let k = record.iteration;
        let solution = view.solution();
        let json_path = Self::path(&self.dir, k, "json");
        let fail = |path: &Path, message: String| SnapshotError::Write {
            path: path.to_path_buf(),
            message,
        };
        let snapshot = SnapshotRecord {
            scene: self.scene.name.clone(),
            method: self.method.clone(),
            step: *record,
            leaves: solution.elements.len(),
            surfaces: solution.surface_radiance(self.scene),
        };
        let bytes =
            serde_json::to_vec_pretty(&snapshot).map_err(|e| fail(&json_path, e.to_string()))?;
        write_atomic(&json_path, &bytes).map_err(|e| fail(&json_path, e.to_string()))?;
        let image_path = Self::path(&self.dir, k, &self.image.extension);
        let im = &self.image;
        let m = mesh::build(self.scene, &solution, &im.mesh)
            .map_err(|e| fail(&image_path, e.to_string()))?;
        render::render_to_file(
            &m,
            &im.camera,
            im.size,
            &im.render,
            im.gather.as_ref().map(|g| (self.scene, g)),
            &im.tone,
            &image_path,
        )
        .map_err(|e| fail(&image_path, e.to_string()))?;
        Ok(vec![json_path, image_path])
    }
}

impl Watch for SnapshotWriter<'_> {
    fn step(&self, record: &IterationRecord, view: &dyn SolveView) -> Control {
        let k = record.iteration;
        {
            let state = self.state.lock().unwrap_or_else(|e| e.into_inner());
            if k % self.every != 0 || state.last == Some(k) {
                return Control::Continue;
            }
        }
        let result = self.write(record, view);
        let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        state.last = Some(k);
        match result {
            Ok(files) => {
                state.written.extend(files);
                Control::Continue
            }
            Err(e) => {
                state.error = Some(e);
                Control::Stop
            }
        }
    }
}
