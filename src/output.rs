//! The run record of `radiosity solve --json` (DESIGN.md's schema), which
//! other tools read.

use crate::solution::SurfaceRadiance;
use crate::solve::{IterationRecord, Stats};
use serde::{Deserialize, Serialize};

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
