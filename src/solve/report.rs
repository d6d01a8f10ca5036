//! What a solver records: one [`IterationRecord`] per iteration and the run's
//! [`Stats`]. Solvers record; experiments and the command line format.

use crate::math::Real;
use serde::{Deserialize, Serialize};

/// When an iterative solver stops.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StopRule {
    /// Stop when the relative residual ‖E + ρFB − B‖/‖E‖ falls to this.
    pub tolerance: Real,
    /// Stop after this many iterations.
    pub max_iterations: usize,
    /// Stop after this many seconds of solving (default: none).
    pub time_budget: Option<Real>,
}

impl Default for StopRule {
    /// The rule of [`StopParams::default`](crate::params::StopParams) with
    /// [`DEFAULT_MAX_ITERATIONS`](crate::params::DEFAULT_MAX_ITERATIONS) sweeps.
    fn default() -> Self {
        crate::params::StopParams::default().rule(crate::params::DEFAULT_MAX_ITERATIONS)
    }
}

/// One iteration of a solver (one sweep, one shot, or one refine-solve round).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct IterationRecord {
    /// Iteration number, from 0 (the state before the first sweep) or 1.
    pub iteration: usize,
    /// Seconds since the solve started.
    pub seconds: Real,
    /// Relative L2 residual ‖E + ρFB − B‖ / ‖E‖ over all channels.
    pub residual: Real,
    /// Relative L2 error against a reference solution, when one was given
    /// (left out of the JSON when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<Real>,
    /// Unshot power fraction (progressive refinement only).
    pub unshot: Option<Real>,
}

/// Seconds spent in each phase of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Seconds {
    /// Meshing, BVH, form factors or initial linking.
    pub setup: Real,
    /// Hierarchical refinement (0 for classical methods).
    pub refine: Real,
    /// Iterating or factoring.
    pub solve: Real,
    /// Everything.
    pub total: Real,
}

/// The statistics of a run, as the JSON `stats` object reports them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Input patches of the scene solved (0 where a method does not say).
    #[serde(default)]
    pub patches: u64,
    /// Elements (all nodes of a hierarchy; the uniform elements otherwise).
    pub elements: u64,
    /// Leaf elements (equal to `elements` for classical methods).
    pub leaves: u64,
    /// Links (hierarchical) or non-zero matrix entries (classical).
    pub links: u64,
    /// Bytes per link (or per matrix entry).
    pub link_bytes: u64,
    /// Hierarchical: links gathered at the leaves below their receiver, each
    /// with the leaf's own visibility (12 B each,
    /// [`Hierarchy::LEAF_LINK_BYTES`](crate::hierarchy::Hierarchy::LEAF_LINK_BYTES);
    /// 0 for classical methods).
    #[serde(default)]
    pub leaf_links: u64,
    /// Hierarchical with clustering: clusters over the input patches (0
    /// otherwise).
    #[serde(default)]
    pub clusters: u64,
    /// Hierarchical with clustering: links with a cluster at one end or both
    /// (each serves both directions; 0 otherwise).
    #[serde(default)]
    pub cluster_links: u64,
    /// Form-factor kernel evaluations.
    pub form_factor_evals: u64,
    /// Visibility rays.
    pub rays: u64,
    /// Iterations performed.
    pub iterations: u64,
    /// Seconds per phase.
    pub seconds: Seconds,
}

/// What a solve returns besides the solution: its history and statistics.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    /// One record per iteration, in order.
    pub history: Vec<IterationRecord>,
    /// The run's statistics.
    pub stats: Stats,
    /// True when the tolerance was met (false: iteration cap or time budget).
    pub converged: bool,
}

impl SolveReport {
    /// The last recorded residual (∞ before any iteration).
    pub fn final_residual(&self) -> Real {
        self.history.last().map_or(Real::INFINITY, |r| r.residual)
    }
}
