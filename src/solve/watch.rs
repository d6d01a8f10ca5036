//! Watching a solve while it runs. After every iteration, and after every
//! shot of progressive refinement, the solver shows a [`Watch`] that step's
//! [`IterationRecord`] and a [`SolveView`] of its current state, and the watch
//! answers whether to go on. The live viewer (`radiosity view`) and the batch
//! snapshots (`solve --snapshot-every`) are watches; so is anything that
//! pauses a solve (a watch that blocks in [`Watch::step`] holds the solver
//! there) or stops it early.
//!
//! A view is only valid during the call: it borrows the solver's state. It
//! builds nothing until asked, so a watch that looks rarely costs nothing.
//! The time a watch holds the solver (a pause) is left out of the history's
//! seconds, the statistics' seconds and the time budget.

use super::IterationRecord;
use crate::geometry::Polygon;
use crate::math::{Real, Rgb};
use crate::solution::{Solution, SolvedElement};

/// What a watch tells the solver after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Go on with the next step.
    Continue,
    /// Stop now, keeping the current state as the result (the report says
    /// it did not converge unless it already had).
    Stop,
}

/// One link a leaf gathers through, as the viewer draws it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkView {
    /// The element whose radiosity the link gathers.
    pub source: Polygon,
    /// The link's form factor times its visibility, F·V.
    pub transport: Real,
    /// The irradiance-like term it adds to the receiver's gather, F·V·B_s in
    /// W·m⁻² (before the receiver's reflectance).
    pub gathered: Rgb,
}

/// One element of a hierarchy, as [`SolveView::tree`] lists it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TreeElement {
    /// Its polygon.
    pub polygon: Polygon,
    /// Its depth below its input patch (0: the patch itself).
    pub level: u32,
    /// Whether it has no children.
    pub leaf: bool,
    /// Its radiosity B (at an interior element, the mean over the open
    /// area of its leaves, as the push-pull keeps it).
    pub radiosity: Rgb,
}

/// One cluster of a clustered hierarchy, as [`SolveView::clusters`] lists it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ClusterBox {
    /// The lowest corner of its members' bounds.
    pub min: [Real; 3],
    /// The highest corner.
    pub max: [Real; 3],
    /// Its depth in the cluster tree (0: the root).
    pub depth: u32,
    /// Its members' total area.
    pub area: Real,
}

/// The current state of a running solve, valid while [`Watch::step`] runs.
pub trait SolveView {
    /// The leaves with their current radiosity B (physical: progressive
    /// refinement's ambient term is not added).
    fn solution(&self) -> Solution;

    /// Per leaf of [`SolveView::solution`], the radiosity not yet shot
    /// (progressive refinement only).
    fn unshot(&self) -> Option<Vec<Rgb>> {
        None
    }

    /// Every element of the hierarchy, interior ones included, parents
    /// before children (the hierarchy only).
    fn tree(&self) -> Option<Vec<TreeElement>> {
        None
    }

    /// The cluster tree's boxes, parents first (a clustered hierarchy only).
    fn clusters(&self) -> Option<Vec<ClusterBox>> {
        None
    }

    /// Whether [`SolveView::links`] lists anything for this method.
    fn has_links(&self) -> bool {
        false
    }

    /// The links through which leaf `leaf` (an index into
    /// [`SolveView::solution`]'s elements) gathers: for the hierarchy its own
    /// links and its ancestors', for a matrix method its row. Empty where the
    /// method stores none (progressive refinement) or `leaf` is out of range.
    fn links(&self, leaf: usize) -> Vec<LinkView> {
        let _ = leaf;
        Vec::new()
    }
}

/// Watches a solve step by step. Calls come from the solving thread, one at
/// a time, in step order.
pub trait Watch: Sync {
    /// A step is done: `record` is its entry in the convergence history and
    /// `view` the state it left. Blocking here pauses the solve.
    fn step(&self, record: &IterationRecord, view: &dyn SolveView) -> Control;
}

/// A watch on a solver that knows only the radiosity vector (the dense and
/// progressive solvers): the watch, and the elements that vector belongs to.
#[derive(Clone, Copy)]
pub struct Watched<'a> {
    /// Told every step.
    pub watch: &'a dyn Watch,
    /// The elements, in the vector's order; their radiosity is ignored.
    pub layout: &'a [SolvedElement],
}

impl std::fmt::Debug for Watched<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Watched")
            .field("elements", &self.layout.len())
            .finish()
    }
}

/// The view of a radiosity vector over a layout, with the unshot radiosity
/// and a row source where the solver has them.
pub(crate) struct VectorView<'a> {
    /// The elements.
    pub layout: &'a [SolvedElement],
    /// B per element.
    pub radiosity: &'a [Rgb],
    /// Unshot radiosity per element (progressive refinement).
    pub unshot: Option<&'a [Rgb]>,
    /// The matrix, for [`SolveView::links`].
    pub system: Option<&'a super::DenseSystem>,
}

impl SolveView for VectorView<'_> {
    fn solution(&self) -> Solution {
        Solution {
            elements: self
                .layout
                .iter()
                .zip(self.radiosity)
                .map(|(e, b)| SolvedElement {
                    radiosity: *b,
                    ..*e
                })
                .collect(),
        }
    }

    fn unshot(&self) -> Option<Vec<Rgb>> {
        self.unshot.map(<[Rgb]>::to_vec)
    }

    fn has_links(&self) -> bool {
        self.system.is_some()
    }

    fn links(&self, leaf: usize) -> Vec<LinkView> {
        let Some(system) = self.system else {
            return Vec::new();
        };
        if leaf >= system.n {
            return Vec::new();
        }
        system
            .row(leaf)
            .iter()
            .enumerate()
            .filter(|(_, f)| **f > 0.0)
            .map(|(j, &f)| LinkView {
                source: self.layout[j].polygon,
                transport: f,
                gathered: self.radiosity[j] * f,
            })
            .collect()
    }
}

/// Tells `watched` (if any) about a step of a vector solver.
pub(crate) fn tell(
    watched: Option<&Watched>,
    record: &IterationRecord,
    radiosity: &[Rgb],
    unshot: Option<&[Rgb]>,
    system: Option<&super::DenseSystem>,
) -> Control {
    match watched {
        Some(w) => w.watch.step(
            record,
            &VectorView {
                layout: w.layout,
                radiosity,
                unshot,
                system,
            },
        ),
        None => Control::Continue,
    }
}

/// A radiosity vector over its elements, owned: a finished dense or
/// progressive solve as a [`SolveView`] (the live viewer keeps it to answer
/// link queries after the solve).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SolvedVector {
    /// The elements with their radiosity.
    pub solution: Solution,
    /// The matrix, when the method assembled one.
    pub system: Option<super::DenseSystem>,
    /// The unshot radiosity per element, when the method shoots.
    pub unshot: Option<Vec<Rgb>>,
}

impl SolveView for SolvedVector {
    fn solution(&self) -> Solution {
        self.solution.clone()
    }

    fn unshot(&self) -> Option<Vec<Rgb>> {
        self.unshot.clone()
    }

    fn has_links(&self) -> bool {
        self.system.is_some()
    }

    fn links(&self, leaf: usize) -> Vec<LinkView> {
        let b: Vec<Rgb> = self.solution.elements.iter().map(|e| e.radiosity).collect();
        VectorView {
            layout: &self.solution.elements,
            radiosity: &b,
            unshot: None,
            system: self.system.as_ref(),
        }
        .links(leaf)
    }
}
