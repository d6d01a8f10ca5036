//! Hierarchical radiosity (Hanrahan, Salzman & Aupperle, "A Rapid Hierarchical
//! Radiosity Algorithm", SIGGRAPH 1991; Cohen & Wallace 1993, ch. 7): where the
//! classical method needs n² form factors, link each pair of regions at the
//! coarsest level the error allows, so the links grow about linearly with the elements.
//!
//! [`run`] builds one quadtree root per input polygon, links every pair of
//! roots that face each other, refines the links with an [`Oracle`] and
//! solves by gathering along the links and push-pull, alternating refinement
//! and solving while the oracle reads the radiosity (`bf`, `bf-vis`, `bf-delta`).
//!
//! - Link transport: the exact point-to-polygon form factor from the receiver's
//!   centroid (with `bf-delta`: the mean at its four would-be children's
//!   centres) (`form_factor::analytic`) times the visibility of k × k jittered
//!   segments (`form_factor::visibility`, cast only when shaft culling finds a
//!   possible occluder); the oracles' estimate adds the disk approximation.
//! - Visibility and the oracle: `ff` and `bf` never read V, so a link's rays are
//!   cast once it is kept. `bf-vis` and `bf-delta` read the verdict of one ray
//!   set and, once a link is first kept, take its value from a second,
//!   independent set, so that the choice to keep a link does not bias its V.
//! - Closure: at each leaf, the gathered irradiance is scaled so that the
//!   unoccluded form factors along its path (its links and its ancestors', each
//!   taken at its own receiver) sum to the leaf's exact unoccluded
//!   form factor to the patches it is linked to. This removes the error of mixing
//!   levels for uniform radiosity (the furnace is exact) and is 1 on a uniform mesh.
//! - Source weights (on by default, [`HierarchyConfig::source_weights`]): a
//!   link from a coarse source reads its radiosity as Σ w_k·B_k over the
//!   source's four children, w_k the share of the link's unoccluded form
//!   factor on child k ([`Link::source_weights`]), rather than as its mean,
//!   which is biased wherever the part the receiver sees best is dimmer or
//!   brighter than the rest (a wall by a gap's mouth).
//! - Gauss-Seidel runs patch by patch (block Gauss-Seidel in patch order); one
//!   patch's receivers gather in parallel, as no link joins a patch to itself.
//! - Clustering (on by default, [`HierarchyConfig::clustering`]): a cluster
//!   tree over the patches ([`ClusterTree`]) whose root self-link is refined
//!   into [`ClusterLink`]s between well-separated clusters and patches
//!   (transport V·P_s/(π r²)·max(0, n·d) at each receiving leaf, judged by
//!   how much a split would change it) and the input pairs that reach the
//!   element hierarchy, so no pass over all pairs of patches remains.
//! - Determinism: refinement passes decide in parallel, subdivide in link order
//!   and build links in parallel in order; gathers are per receiver. The same
//!   input gives the same bits on any number of threads.
//!
//! ```
//! use radiosity::hierarchy::{self, HierarchyConfig};
//! use radiosity::scene::presets;
//! let run = hierarchy::run(&presets::cornell(), &HierarchyConfig::default()).unwrap();
//! run.hierarchy.assert_well_formed();
//! assert!(run.report.converged);
//! ```

mod audit;
mod cluster;
mod cluster_gather;
mod cluster_link;
mod element;
mod leaf_visibility;
mod oracle;
mod refine;
mod solve;
mod source_weights;
mod surface_weight;
mod visibility;
mod watch_view;

pub use audit::{AuditOptions, GatherAudit, SourceAudit, audit_gather};
pub use cluster::{Cluster, ClusterTree, LEAF_MEMBERS, Node, PatchInfo};
pub use cluster_gather::{Clusters, Receiver};
pub use cluster_link::{ClusterLink, RAY_FACTOR};
pub use element::{ClosureGroup, Element, ElementId, Hierarchy, Link, Verdict};
pub use oracle::{
    BfDeltaOracle, BfOracle, BfVisOracle, FfOracle, Oracle, OracleKind, SHADOW_SIDE_AREA_RATIO,
    SURFACE_EPS_RATIO, Split, UnknownOracle, relative_spread,
};
pub use refine::MAX_ELEMENTS;
pub use watch_view::SolvedHierarchy;

use crate::form_factor::Cost;
use crate::geometry::Bvh;
use crate::math::Real;
use crate::params::{
    DEFAULT_MAX_ITERATIONS, DEFAULT_MIN_AREA_FRACTION, IterationKind, MethodKind, MethodParams,
    ParamError,
};
use crate::progress::Progress;
use crate::scene::Scene;
use crate::solution::Solution;
use crate::solve::driver::{Run, drive};
use crate::solve::{
    Control, IterationRecord, RunHooks, Seconds, SolveReport, Stats, StopRule, SurfaceErrorFn,
    Watch,
};
use refine::{Criterion, LinkKernel};
use solve::SolveState;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// The smallest element area A_ε: elements are split only while their
/// children keep at least this area.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MinArea {
    /// An area in scene units².
    Absolute(Real),
    /// A fraction of the scene's total area.
    Fraction(Real),
}

impl MinArea {
    /// The area in scene units² for `scene`.
    pub fn resolve(self, scene: &Scene) -> Real {
        match self {
            MinArea::Absolute(a) => a,
            MinArea::Fraction(f) => f * scene.total_area(),
        }
    }
}

/// How the linear system on the links is iterated.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Iteration {
    /// Every receiver gathers from the previous sweep's B.
    Jacobi,
    /// Patch by patch, each tree gathering from the current B (default).
    #[default]
    GaussSeidel,
    /// Gauss-Seidel over-relaxed at the leaves: B ← B + ω (B_gs − B), 0 < ω < 2.
    Sor {
        /// The relaxation factor ω.
        omega: Real,
    },
}

impl Iteration {
    /// The command-line name: `jacobi`, `gauss-seidel` or `sor`.
    pub fn name(self) -> &'static str {
        match self {
            Iteration::Jacobi => "jacobi",
            Iteration::GaussSeidel => "gauss-seidel",
            Iteration::Sor { .. } => "sor",
        }
    }

    /// The relaxation factor (1 for Jacobi and Gauss-Seidel).
    pub fn omega(self) -> Real {
        match self {
            Iteration::Sor { omega } => omega,
            _ => 1.0,
        }
    }
}

/// The options of a hierarchical solve, resolved: [`HierarchyConfig::from_params`]
/// makes one from the user-facing [`HierarchyParams`](crate::params::HierarchyParams),
/// where every default lives.
#[derive(Clone, Debug, PartialEq)]
pub struct HierarchyConfig {
    /// The refinement oracle.
    pub oracle: OracleKind,
    /// The oracle's threshold ε: dimensionless ε_F for `ff`; for the others a
    /// fraction of the scene's emitted power (largest channel).
    pub eps: Real,
    /// The minimum element area A_ε.
    pub min_area: MinArea,
    /// The iteration.
    pub iteration: Iteration,
    /// When each solve stops.
    pub stop: StopRule,
    /// k for the k × k jittered visibility rays of each link, 1 to 16.
    pub link_samples: usize,
    /// The seed of every jittered ray set.
    pub seed: u64,
    /// The most links refinement may create.
    pub max_links: u64,
    /// Whether refinement starts from one self-link on a cluster tree over
    /// the patches (true) or from every pair of patches.
    pub clustering: bool,
    /// Whether links from a coarse source read its radiosity through its
    /// four children, weighted by the share of the link's form factor each
    /// takes ([`Link::source_weights`]), rather than as its mean.
    pub source_weights: bool,
}

/// Refinement without an oracle, for agreement with the dense solve: every
/// element split to a uniform mesh, linked leaf to leaf
/// ([`run_uniform`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Uniform {
    /// Every element split to this quadtree level.
    Level(u32),
    /// Every element split until its longest edge is at most this (scene
    /// units): the mesh of `classic::elements::uniform`.
    MaxEdge(Real),
}

impl HierarchyConfig {
    /// The default ε of each oracle, where those defaults live. All are
    /// scene-independent: a form factor is dimensionless, and the others are
    /// fractions of the emitted power.
    pub fn default_eps(oracle: OracleKind) -> Real {
        match oracle {
            OracleKind::Ff => 2e-2,
            OracleKind::Bf | OracleKind::BfVis => 3e-5,
            OracleKind::BfDelta => 8e-5,
        }
    }

    fn validate(&self) -> Result<(), HierarchyError> {
        let bad = |field: &'static str, value: String, fix: &'static str| {
            Err(HierarchyError::InvalidConfig { field, value, fix })
        };
        if !(self.eps.is_finite() && self.eps > 0.0) {
            return bad("eps", self.eps.to_string(), "give a positive, finite ε");
        }
        let a = match self.min_area {
            MinArea::Absolute(a) | MinArea::Fraction(a) => a,
        };
        if !(a.is_finite() && a >= 0.0) {
            return bad(
                "min_area",
                a.to_string(),
                "give a non-negative, finite area",
            );
        }
        let w = self.iteration.omega();
        if !(w > 0.0 && w < 2.0) {
            return bad("omega", w.to_string(), "over-relaxation needs 0 < ω < 2");
        }
        if self.link_samples == 0 || self.link_samples > 16 {
            return bad(
                "link_samples",
                self.link_samples.to_string(),
                "use k between 1 and 16 (k × k rays per link)",
            );
        }
        if self.max_links > u64::from(u32::MAX) {
            return bad(
                "max_links",
                self.max_links.to_string(),
                "give at most 4 294 967 295: links are indexed by u32 offsets",
            );
        }
        if self.stop.tolerance.is_nan() || self.stop.tolerance < 0.0 {
            return bad(
                "tolerance",
                self.stop.tolerance.to_string(),
                "give a non-negative tolerance",
            );
        }
        Ok(())
    }
}

impl Default for HierarchyConfig {
    /// The configuration of [`MethodParams::default`]: every default lives
    /// in `params`.
    fn default() -> Self {
        HierarchyConfig::from_params(&MethodParams::default())
            .expect("the default parameters are valid")
    }
}

impl HierarchyConfig {
    /// The configuration `params` describe (the groups [`MethodKind::Hierarchical`]
    /// takes), with ε, the smallest area and ω resolved to their defaults where
    /// not given.
    pub fn from_params(params: &MethodParams) -> Result<HierarchyConfig, ParamError> {
        params.validate(MethodKind::Hierarchical)?;
        let h = &params.hierarchy;
        let iteration = match h.iteration {
            IterationKind::Jacobi => Iteration::Jacobi,
            IterationKind::GaussSeidel => Iteration::GaussSeidel,
            IterationKind::Sor => Iteration::Sor {
                omega: params.relaxation.omega(),
            },
        };
        let min_area = match (h.min_area, h.min_area_fraction) {
            (Some(a), _) => MinArea::Absolute(a),
            (None, f) => MinArea::Fraction(f.unwrap_or(DEFAULT_MIN_AREA_FRACTION)),
        };
        Ok(HierarchyConfig {
            oracle: h.oracle,
            eps: h.eps.unwrap_or(HierarchyConfig::default_eps(h.oracle)),
            min_area,
            iteration,
            stop: params.stop.rule(DEFAULT_MAX_ITERATIONS),
            link_samples: h.link_samples as usize,
            seed: params.seed.seed,
            max_links: h.max_links,
            clustering: h.clustering.on(),
            source_weights: h.source_weights.on(),
        })
    }
}

/// Why a hierarchical solve could not run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum HierarchyError {
    /// Refinement would exceed the link budget; nothing was returned or written.
    #[error(
        "refinement needs {needed} links, more than the limit of {max} (--max-links); \
         raise --max-links, or refine less with a larger --eps or --min-area"
    )]
    TooManyLinks {
        /// Links the next refinement pass would have made.
        needed: u64,
        /// The limit.
        max: u64,
    },
    /// Refinement would exceed the element index's range.
    #[error(
        "refinement needs {needed} elements, more than the limit of {max} (element ids index \
         the ray streams); refine less with a larger --eps or --min-area"
    )]
    TooManyElements {
        /// Elements the next refinement pass would have made.
        needed: u64,
        /// The limit.
        max: u64,
    },
    /// An option is out of range.
    #[error("hierarchical option {field} = {value} is invalid: {fix}")]
    InvalidConfig {
        /// The option's name.
        field: &'static str,
        /// Its value.
        value: String,
        /// How to fix it.
        fix: &'static str,
    },
    /// The scene has no patches.
    #[error("scene `{0}` has no patches to solve")]
    EmptyScene(String),
    /// Too many patches for the cluster tree's node ids.
    #[error(
        "scene has {patches} patches, more than the {max} that clustering can address \
         (patches and clusters share u32 node slots); split the scene, or use --clustering off"
    )]
    TooManyPatches {
        /// The scene's patches.
        patches: u64,
        /// The limit.
        max: u64,
    },
}

/// A finished hierarchical solve.
#[derive(Clone, Debug)]
pub struct HierarchyRun {
    /// The leaves with their radiosity.
    pub solution: Solution,
    /// History and statistics.
    pub report: SolveReport,
    /// The refined hierarchy with its links and solved radiosity.
    pub hierarchy: Hierarchy,
}

/// The largest number of refine ↔ solve rounds (each splits at least one link,
/// so the minimum area ends the loop long before in practice).
const MAX_ROUNDS: usize = 64;

/// The residual intermediate rounds of the refine ↔ solve loop solve to: the
/// oracle only needs B to a few digits; the last round meets the stop rule.
const ROUND_TOLERANCE: Real = 1e-3;

/// The stages of [`run`], one call each, for benchmarks and experiments that
/// time them apart: [`Stages::new`] builds the BVH and the candidate occluders,
/// [`Stages::link`] makes the roots and their initial links, [`Stages::refine`]
/// refines with the hierarchy's current radiosity, and [`Hierarchy::sweep`] is
/// one gather + push-pull.
pub struct Stages<'p> {
    config: HierarchyConfig,
    uniform: Option<Uniform>,
    progress: &'p dyn Progress,
    occluders: visibility::Occluders,
    oracle: Box<dyn Oracle>,
    min_area: Real,
    evals: AtomicU64,
    rays: AtomicU64,
    /// The leaf links' casts of earlier rounds.
    casts: Mutex<leaf_visibility::CastCache>,
    /// With clustering: what the cluster links read of the patches.
    cluster_geometry: Option<ClusterGeometry>,
    /// Each patch's surface, and how many surfaces there are: the oracles
    /// weigh a link's error by the reflected power of its receiver's surface
    /// and of the surfaces that one lights (`surface_weight`).
    patch_surface: Vec<u32>,
    surfaces: usize,
}

/// What the cluster links need besides the occluders' polygons and normals:
/// the patches' areas and reflectance, and the criterion.
struct ClusterGeometry {
    areas: Vec<Real>,
    reflectance: Vec<crate::math::Rgb>,
    criterion: cluster_link::ClusterCriterion,
}

impl<'p> Stages<'p> {
    /// Checks `config` and builds the visibility structures for `scene`.
    pub fn new(scene: &Scene, config: &HierarchyConfig) -> Result<Stages<'p>, HierarchyError> {
        Stages::with_uniform(scene, config, None, &crate::progress::Quiet)
    }

    /// [`Stages::new`], refining to a uniform mesh instead of asking the
    /// oracle when `uniform` is given, and telling `progress` of each stage.
    pub fn with_uniform(
        scene: &Scene,
        config: &HierarchyConfig,
        uniform: Option<Uniform>,
        progress: &'p dyn Progress,
    ) -> Result<Stages<'p>, HierarchyError> {
        config.validate()?;
        if scene.patches.is_empty() {
            return Err(HierarchyError::EmptyScene(scene.name.clone()));
        }
        if config.clustering && scene.patches.len() as u64 > cluster::MAX_PATCHES {
            return Err(HierarchyError::TooManyPatches {
                patches: scene.patches.len() as u64,
                max: cluster::MAX_PATCHES,
            });
        }
        let polygons = scene.polygons();
        let normals: Vec<_> = polygons.iter().map(|p| p.normal()).collect();
        let bvh = Bvh::build(&polygons);
        let cluster_geometry = (config.clustering && uniform.is_none()).then(|| ClusterGeometry {
            areas: polygons.iter().map(|p| p.area()).collect(),
            reflectance: (0..scene.patches.len())
                .map(|i| scene.reflectance(i))
                .collect(),
            criterion: cluster_link::ClusterCriterion::new(
                config.oracle,
                config.eps,
                scene.emitted_power(),
                config.link_samples,
            ),
        });
        Ok(Stages {
            cluster_geometry,
            config: config.clone(),
            uniform,
            progress,
            occluders: visibility::Occluders::new(bvh, polygons, &normals),
            oracle: config.oracle.build(scene, config.link_samples),
            min_area: config.min_area.resolve(scene),
            evals: AtomicU64::new(0),
            rays: AtomicU64::new(0),
            casts: Mutex::new(Default::default()),
            patch_surface: scene.patches.iter().map(|p| p.surface).collect(),
            surfaces: scene.surfaces.len(),
        })
    }

    fn uniform(&self) -> bool {
        self.uniform.is_some()
    }

    /// Per patch, the weight of an error in its reflected power
    /// (`surface_weight`), from `h`'s roots and links.
    fn patch_error_weights(&self, h: &Hierarchy) -> Vec<crate::math::Rgb> {
        surface_weight::patch_error_weights(h, &self.patch_surface, self.surfaces)
    }

    fn kernel(&self, h: &Hierarchy) -> LinkKernel<'_> {
        LinkKernel {
            occluders: &self.occluders,
            samples: self.config.link_samples,
            seed: self.config.seed,
            classic_index: h.classic_index.clone(),
            evals: &self.evals,
            rays: &self.rays,
            spread: self.config.oracle.uses_spread() && !self.uniform(),
            lazy_visibility: self.uniform() || !self.config.oracle.uses_visibility(),
            progress: self.progress,
        }
    }

    /// One root per patch (on a uniform mesh: already split to it), and a link
    /// between every pair of roots that face each other (with V = 0 where
    /// their rays find them occluded); with clustering, a cluster tree over the roots whose root
    /// self-link is refined (with the emitted radiosity) into cluster links
    /// and the input pairs they hand to the elements, linked the same way.
    pub fn link(&self, scene: &Scene) -> Result<Hierarchy, HierarchyError> {
        let mut h = Hierarchy::roots_of(scene);
        h.classic_index = match self.uniform {
            Some(Uniform::Level(level)) => Some(refine::uniform_mesh(&mut h, |e| e.level < level)),
            Some(Uniform::MaxEdge(edge)) => Some(refine::uniform_mesh(&mut h, |e| {
                refine::exceeds_edge(e, edge)
            })),
            None => None,
        };
        if let Some(g) = &self.cluster_geometry {
            let patches: Vec<cluster::PatchInfo> = self
                .occluders
                .polygons()
                .iter()
                .zip(&g.reflectance)
                .map(|(polygon, &reflectance)| cluster::PatchInfo {
                    polygon,
                    reflectance,
                })
                .collect();
            h.clusters = Some(Box::new(Clusters::new(ClusterTree::build(&patches))));
            self.refine_clusters(&mut h)?;
        } else {
            let kernel = self.kernel(&h);
            refine::link_roots(&mut h, &kernel, self.uniform());
        }
        Ok(h)
    }

    /// Refines the cluster links with the hierarchy's current radiosity and
    /// links the input pairs they reach; returns the cluster links split.
    fn refine_clusters(&self, h: &mut Hierarchy) -> Result<u64, HierarchyError> {
        let (Some(g), Some(mut clusters)) = (&self.cluster_geometry, h.clusters.take()) else {
            return Ok(0);
        };
        self.progress.stage("refining cluster links", 0);
        let weights = self.patch_error_weights(h);
        let states = cluster_link::node_states(&clusters.tree, h, &weights);
        let kernel = cluster_link::ClusterKernel {
            tree: &clusters.tree,
            polygons: self.occluders.polygons(),
            normals: self.occluders.normals(),
            areas: &g.areas,
            occluders: &self.occluders,
            samples: self.config.link_samples,
            seed: self.config.seed,
            rays: &self.rays,
        };
        let budget = self.config.max_links.saturating_sub(h.links.len() as u64);
        let links = std::mem::take(&mut clusters.links);
        let done = cluster_link::refine(links, &kernel, &g.criterion, &states, budget);
        let done = match done {
            Ok(done) => done,
            Err(needed) => {
                return Err(HierarchyError::TooManyLinks {
                    needed: needed + h.links.len() as u64,
                    max: self.config.max_links,
                });
            }
        };
        clusters.set_links(done.links);
        let element_kernel = self.kernel(h);
        refine::link_root_pairs(h, &element_kernel, &done.pairs);
        clusters.pairs.extend_from_slice(&done.pairs);
        clusters.pairs.sort_unstable();
        h.clusters = Some(clusters);
        if h.links.len() as u64 > self.config.max_links {
            return Err(HierarchyError::TooManyLinks {
                needed: h.links.len() as u64,
                max: self.config.max_links,
            });
        }
        Ok(done.split)
    }

    /// Refines `h` with its current radiosity until no link splits; returns the
    /// number of links split.
    pub fn refine(&self, h: &mut Hierarchy) -> Result<u64, HierarchyError> {
        self.refine_observed(h, false, &mut |_| {})
    }

    fn refine_observed(
        &self,
        h: &mut Hierarchy,
        observed: bool,
        observe: &mut dyn FnMut(&Hierarchy),
    ) -> Result<u64, HierarchyError> {
        let cluster_split = self.refine_clusters(h)?;
        // After the cluster links, whose input pairs add element links to
        // read F from; a uniform mesh asks no oracle and needs none.
        let weights = if self.uniform() {
            Vec::new()
        } else {
            self.patch_error_weights(h)
        };
        let criterion = match self.uniform {
            Some(Uniform::Level(level)) => Criterion::Uniform(level),
            Some(Uniform::MaxEdge(edge)) => Criterion::UniformEdge(edge),
            None => Criterion::Oracle {
                oracle: self.oracle.as_ref(),
                eps: self.config.eps,
                min_area: self.min_area,
                weights: &weights,
            },
        };
        let kernel = self.kernel(h);
        let split = refine::refine(
            h,
            &kernel,
            &criterion,
            self.config.max_links,
            observed,
            observe,
        )
        .map_err(|e| match e {
            refine::OverBudget::Links(needed) => HierarchyError::TooManyLinks {
                needed,
                max: self.config.max_links,
            },
            refine::OverBudget::Elements(needed) => HierarchyError::TooManyElements {
                needed,
                max: refine::MAX_ELEMENTS,
            },
        })?;
        // Splits change the leaves and their ancestors' links: the leaf links
        // are cast again before the next solve. With no split they still hold.
        let split = split + cluster_split;
        if split > 0 {
            h.leaf_links = Default::default();
        }
        Ok(split)
    }

    /// The leaves' closure and covered terms, the links' source weights,
    /// then the leaf links (when a split has dropped them), before a solve.
    /// Links and leaf links together must stay within the link budget.
    fn update_leaf_terms(&self, h: &mut Hierarchy) -> Result<(), HierarchyError> {
        let kernel = self.kernel(h);
        refine::update_leaf_terms(h, &kernel, self.uniform());
        if self.config.source_weights && !self.uniform() {
            source_weights::update_source_weights(h, &self.evals);
        }
        if h.leaf_links.start.is_empty() {
            let mut cache = self.casts.lock().unwrap_or_else(|e| e.into_inner());
            let before = self.rays.load(Ordering::Relaxed);
            let budget = self.config.max_links.saturating_sub(h.links.len() as u64);
            h.leaf_links =
                leaf_visibility::leaf_links(h, &kernel, &mut cache, self.uniform(), budget)
                    .map_err(|needed| HierarchyError::TooManyLinks {
                        needed: needed + h.links.len() as u64,
                        max: self.config.max_links,
                    })?;
            h.leaf_rays += self.rays.load(Ordering::Relaxed) - before;
        }
        Ok(())
    }

    /// Kernel evaluations and rays so far.
    pub fn cost(&self) -> Cost {
        Cost {
            form_factor_evals: self.evals.load(Ordering::Relaxed),
            rays: self.rays.load(Ordering::Relaxed),
        }
    }
}

impl Hierarchy {
    /// One gather along every link and push-pull (a Jacobi sweep, or a
    /// Gauss-Seidel/SOR sweep patch by patch) from the current radiosity, written
    /// back to the elements. Returns the relative residual before the sweep.
    pub fn sweep(&mut self, iteration: Iteration) -> Real {
        let mut state = SolveState::new(self);
        let residual = state.residual(self);
        match iteration {
            Iteration::Jacobi => state.jacobi(self),
            Iteration::GaussSeidel => state.gauss_seidel(self, 1.0),
            Iteration::Sor { omega } => state.gauss_seidel(self, omega),
        }
        state.store(self);
        residual
    }
}

/// Solves `scene` hierarchically.
pub fn run(scene: &Scene, config: &HierarchyConfig) -> Result<HierarchyRun, HierarchyError> {
    solve_hierarchy(scene, config, Hooks::default())
}

/// [`run`], recording each iteration's `error` of the per-surface radiance
/// (e.g. [`surface_error`](crate::solution::surface_error) against a reference).
pub fn run_evaluated(
    scene: &Scene,
    config: &HierarchyConfig,
    error: SurfaceErrorFn,
) -> Result<HierarchyRun, HierarchyError> {
    run_with(
        scene,
        config,
        RunHooks {
            error: Some(error),
            ..RunHooks::default()
        },
    )
}

/// [`run`] with the caller's error measure and progress watcher.
pub fn run_with(
    scene: &Scene,
    config: &HierarchyConfig,
    hooks: RunHooks,
) -> Result<HierarchyRun, HierarchyError> {
    solve_hierarchy(
        scene,
        config,
        Hooks {
            error: hooks.error,
            progress: hooks.progress,
            watch: hooks.watch,
            ..Hooks::default()
        },
    )
}

/// [`run`] on a uniform mesh linked leaf to leaf instead of the oracle's
/// refinement: the dense system, for agreement with the classical solve.
pub fn run_uniform(
    scene: &Scene,
    config: &HierarchyConfig,
    uniform: Uniform,
) -> Result<HierarchyRun, HierarchyError> {
    solve_hierarchy(
        scene,
        config,
        Hooks {
            uniform: Some(uniform),
            ..Hooks::default()
        },
    )
}

/// [`run`], calling `after_pass` with the hierarchy after every refinement pass
/// (for invariant sweeps in tests).
pub fn run_observed(
    scene: &Scene,
    config: &HierarchyConfig,
    mut after_pass: impl FnMut(&Hierarchy),
) -> Result<HierarchyRun, HierarchyError> {
    solve_hierarchy(
        scene,
        config,
        Hooks {
            observer: Some(&mut after_pass),
            ..Hooks::default()
        },
    )
}

/// What a caller adds to a run: an error measure, a uniform mesh, an observer.
#[derive(Default)]
struct Hooks<'a> {
    error: Option<SurfaceErrorFn<'a>>,
    progress: Option<&'a dyn Progress>,
    watch: Option<&'a dyn Watch>,
    uniform: Option<Uniform>,
    observer: Option<&'a mut dyn FnMut(&Hierarchy)>,
}

/// The hierarchy's state under the shared iteration loop.
struct HierarchySweep<'a> {
    state: SolveState,
    h: &'a Hierarchy,
    scene: &'a Scene,
    iteration: Iteration,
    error: Option<SurfaceErrorFn<'a>>,
    watch: Option<&'a dyn Watch>,
}

impl crate::solve::driver::Sweep for HierarchySweep<'_> {
    fn sweep(&mut self) {
        match self.iteration {
            Iteration::Jacobi => self.state.jacobi(self.h),
            Iteration::GaussSeidel => self.state.gauss_seidel(self.h, 1.0),
            Iteration::Sor { omega } => self.state.gauss_seidel(self.h, omega),
        }
    }

    fn residual(&mut self) -> Real {
        self.state.residual(self.h)
    }

    fn error(&mut self) -> Option<Real> {
        let f = self.error?;
        Some(f(&self.state.surface_radiance(self.h, self.scene)))
    }

    fn watched(&self, record: &IterationRecord) -> Control {
        match self.watch {
            Some(w) => w.step(
                record,
                &watch_view::HierarchyView {
                    h: self.h,
                    b: &self.state.b,
                },
            ),
            None => Control::Continue,
        }
    }
}

fn solve_hierarchy(
    scene: &Scene,
    config: &HierarchyConfig,
    hooks: Hooks,
) -> Result<HierarchyRun, HierarchyError> {
    let Hooks {
        error,
        progress,
        watch,
        uniform,
        mut observer,
    } = hooks;
    let progress = progress.unwrap_or(&crate::progress::Quiet);
    let observed = observer.is_some();
    let start = Instant::now();
    let mut seconds = Seconds::default();

    // Setup: the BVH, candidate occluders and the initial links between input polygons.
    let stages = Stages::with_uniform(scene, config, uniform, progress)?;
    let mut h = stages.link(scene)?;
    if h.links.len() as u64 > config.max_links {
        return Err(HierarchyError::TooManyLinks {
            needed: h.links.len() as u64,
            max: config.max_links,
        });
    }
    seconds.setup = start.elapsed().as_secs_f64();
    if let Some(observe) = observer.as_mut() {
        observe(&h);
    }
    let uniform = stages.uniform();

    let mut run = Run::watched(start, progress);
    let mut converged = false;
    let rounds = if !uniform && config.oracle.uses_radiosity() {
        MAX_ROUNDS
    } else {
        1
    };
    for round in 0..rounds {
        // Refine with the current radiosity.
        let t = Instant::now();
        let split = stages.refine_observed(&mut h, observed, &mut |h: &Hierarchy| {
            if let Some(f) = observer.as_mut() {
                f(h)
            }
        })?;
        seconds.refine += t.elapsed().as_secs_f64();
        if round > 0 && split == 0 && converged {
            break;
        }
        // Solve on the refined links, from the current radiosity.
        let t = Instant::now();
        let last = split == 0 || round + 1 == rounds;
        let tolerance = if last {
            config.stop.tolerance
        } else {
            config.stop.tolerance.max(ROUND_TOLERANCE)
        };
        stages.update_leaf_terms(&mut h)?;
        progress.stage("solving", 0);
        let mut system = HierarchySweep {
            state: SolveState::new(&h),
            h: &h,
            scene,
            iteration: config.iteration,
            error,
            watch,
        };
        let held = run.held;
        let residual = drive(&mut system, &config.stop, tolerance, &mut run);
        let state = system.state;
        state.store(&mut h);
        // The time a watch held the solver (a pause) is not solving.
        seconds.solve += t.elapsed().as_secs_f64() - (run.held - held);
        converged = residual <= config.stop.tolerance;
        if last || run.exhausted(&config.stop) || !residual.is_finite() {
            break;
        }
    }
    seconds.total = start.elapsed().as_secs_f64() - run.held;

    let stats = Stats {
        patches: h.roots as u64,
        elements: h.elements.len() as u64,
        leaves: h.leaf_count() as u64,
        links: h.links.len() as u64,
        link_bytes: Hierarchy::link_bytes() as u64,
        leaf_links: h.leaf_links.links.len() as u64,
        clusters: h.clusters().map_or(0, |c| c.cluster_count() as u64),
        cluster_links: h.clusters().map_or(0, |c| c.links.len() as u64),
        form_factor_evals: stages.cost().form_factor_evals,
        rays: stages.cost().rays,
        iterations: run.iterations as u64,
        seconds,
    };
    Ok(HierarchyRun {
        solution: h.solution(),
        report: SolveReport {
            history: run.history,
            stats,
            converged,
        },
        hierarchy: h,
    })
}
