//! What every method takes, in one place. Each group below is one struct that
//! experiment specs read (serde: the keys of a `[[method]]` table), `radiosity
//! solve` reads (clap: its `--flags`) and run records write (the JSON
//! `params`), so an option has one name, one default (the struct's `Default`)
//! and one description (its doc comment, which is also its `--help` and its
//! line in [`markdown_table`]).
//!
//! Keys are snake_case in TOML and JSON and kebab-case on the command line
//! (`max_edge`, `--max-edge`); values that name a choice are kebab-case
//! everywhere (`gauss-seidel`, `bf-delta`, `quadrature:8`).

use crate::classic::{
    ClassicKernel, DEFAULT_EDGE_DIVISOR, DEFAULT_OMEGA, PROGRESSIVE_SHOTS_PER_ELEMENT,
};
use crate::form_factor::DEFAULT_HEMICUBE_RESOLUTION;
use crate::hierarchy::{HierarchyConfig, OracleKind};
use crate::math::Real;
use crate::solve::StopRule;
use clap::{Args, FromArgMatches};
use serde::{Deserialize, Serialize, de::DeserializeOwned};
use std::fmt;
use std::str::FromStr;

/// The method kinds a spec's `kind` and `solve --method` name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MethodKind {
    /// Classical: Jacobi sweeps over the dense matrix.
    Jacobi,
    /// Classical: Gauss-Seidel sweeps over the dense matrix.
    GaussSeidel,
    /// Classical: successive over-relaxation with factor `omega`.
    Sor,
    /// Classical: LU factorisation of the dense matrix.
    Direct,
    /// Classical: progressive refinement (shooting), no matrix stored.
    Progressive,
    /// Hierarchical radiosity (Hanrahan, Salzman & Aupperle 1991).
    Hierarchical,
    /// Form-factor kernels against the closed forms of `view_factors.json`
    /// (experiments only).
    FormFactor,
}

impl MethodKind {
    /// Every kind, in the order messages list them.
    pub const ALL: &'static [MethodKind] = &[
        MethodKind::Jacobi,
        MethodKind::GaussSeidel,
        MethodKind::Sor,
        MethodKind::Direct,
        MethodKind::Progressive,
        MethodKind::Hierarchical,
        MethodKind::FormFactor,
    ];

    /// The name in specs, on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            MethodKind::Jacobi => "jacobi",
            MethodKind::GaussSeidel => "gauss-seidel",
            MethodKind::Sor => "sor",
            MethodKind::Direct => "direct",
            MethodKind::Progressive => "progressive",
            MethodKind::Hierarchical => "hierarchical",
            MethodKind::FormFactor => "form-factor",
        }
    }

    /// The parameter groups the kind takes, in the order docs list them.
    pub fn groups(self) -> &'static [Group] {
        use Group::*;
        match self {
            MethodKind::Jacobi | MethodKind::GaussSeidel | MethodKind::Progressive => {
                &[Classic, Stop, Seed]
            }
            MethodKind::Sor => &[Classic, Relaxation, Stop, Seed],
            MethodKind::Direct => &[Classic, Seed],
            MethodKind::Hierarchical => &[Hierarchy, Relaxation, Stop, Seed],
            MethodKind::FormFactor => &[FormFactor],
        }
    }

    /// Whether cells of this kind run on a scene (false: on the closed-form
    /// catalogue).
    pub fn needs_scene(self) -> bool {
        self != MethodKind::FormFactor
    }

    /// Whether this is one of the classical (element-to-element matrix) methods.
    pub fn is_classic(self) -> bool {
        !matches!(self, MethodKind::Hierarchical | MethodKind::FormFactor)
    }

    /// The group of `key` for this kind, if the kind takes it.
    pub fn group_of(self, key: &str) -> Option<Group> {
        self.groups()
            .iter()
            .copied()
            .find(|g| g.keys().iter().any(|k| k == key))
    }

    /// Every key the kind takes, in doc order.
    pub fn keys(self) -> Vec<String> {
        self.groups().iter().flat_map(|g| g.keys()).collect()
    }
}

impl fmt::Display for MethodKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A method name that is not one of [`MethodKind::ALL`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown method `{0}`; expected one of: {names}", names = MethodKind::ALL.iter().map(|k| k.name()).collect::<Vec<_>>().join(", "))]
pub struct UnknownMethod(pub String);

impl FromStr for MethodKind {
    type Err = UnknownMethod;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        MethodKind::ALL
            .iter()
            .copied()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownMethod(s.to_string()))
    }
}

/// A parameter refused: which key, and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("`{key}`: {message}")]
pub struct ParamError {
    /// The key, as specs spell it.
    pub key: String,
    /// What is wrong and how to fix it.
    pub message: String,
}

impl ParamError {
    fn new(key: &str, message: impl Into<String>) -> ParamError {
        ParamError {
            key: key.to_string(),
            message: message.into(),
        }
    }
}

/// `x` as the shorter of its plain and exponent forms (`8e-5`, not `0.00008`).
fn short(x: Real) -> String {
    let (plain, exp) = (format!("{x}"), format!("{x:e}"));
    if exp.len() < plain.len() { exp } else { plain }
}

/// `Ok` when `v` is finite and lies in `(lo, hi)` (`open`) or `[lo, hi]`.
fn in_range(key: &str, v: Real, lo: Real, hi: Real, open: bool) -> Result<(), ParamError> {
    let inside = if open {
        v > lo && v < hi
    } else {
        v >= lo && v <= hi
    };
    if inside && v.is_finite() {
        return Ok(());
    }
    let (l, r) = if open { ("(", ")") } else { ("[", "]") };
    let hi = if hi.is_finite() {
        format!("{hi}{r}")
    } else {
        "∞)".to_string()
    };
    Err(ParamError::new(
        key,
        format!("{key} must lie in {l}{lo}, {hi}, got {v}"),
    ))
}

/// `Ok` when the integer `v` lies in `[lo, hi]`.
fn in_int_range(key: &str, v: u64, lo: u64, hi: u64) -> Result<(), ParamError> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(ParamError::new(
            key,
            format!("{key} must lie in [{lo}, {hi}], got {v}"),
        ))
    }
}

fn positive(key: &str, v: Option<Real>) -> Result<(), ParamError> {
    v.map_or(Ok(()), |v| in_range(key, v, 0.0, Real::INFINITY, true))
}

/// When an iterative solve stops.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Args)]
#[serde(default, deny_unknown_fields)]
pub struct StopParams {
    /// Relative residual ‖E + ρFB − B‖ / ‖E‖ to stop at; for progressive, the
    /// unshot fraction of the emitted power.
    #[arg(long, allow_hyphen_values = true, default_value_t = StopParams::default().tolerance)]
    pub tolerance: Real,
    /// Iteration cap: sweeps, or shots for progressive (default:
    /// [`DEFAULT_MAX_ITERATIONS`] sweeps; progressive,
    /// [`PROGRESSIVE_SHOTS_PER_ELEMENT`] shots per element).
    #[arg(long, help = format!(
        "Iteration cap: sweeps, or shots for progressive (default: {DEFAULT_MAX_ITERATIONS} sweeps; \
         progressive, {PROGRESSIVE_SHOTS_PER_ELEMENT} shots per element, at least {DEFAULT_MAX_ITERATIONS})"
    ))]
    pub max_iterations: Option<u64>,
    /// Seconds of solving before stopping (default: none).
    #[arg(long, allow_hyphen_values = true)]
    pub time_budget: Option<Real>,
}

/// Sweeps a solve may take when `max_iterations` is not given (1000).
pub const DEFAULT_MAX_ITERATIONS: u64 = 1000;

impl Default for StopParams {
    fn default() -> Self {
        StopParams {
            tolerance: 1e-6,
            max_iterations: None,
            time_budget: None,
        }
    }
}

impl StopParams {
    /// The stopping rule, with `default_max` iterations when none was given.
    pub fn rule(&self, default_max: u64) -> StopRule {
        StopRule {
            tolerance: self.tolerance,
            max_iterations: self.max_iterations.unwrap_or(default_max) as usize,
            time_budget: self.time_budget,
        }
    }

    fn validate(&self) -> Result<(), ParamError> {
        in_range("tolerance", self.tolerance, 0.0, 1.0, true)?;
        if let Some(n) = self.max_iterations {
            in_int_range("max_iterations", n, 1, 100_000_000)?;
        }
        positive("time_budget", self.time_budget)
    }
}

/// Over-relaxation, for `sor` and the hierarchy's `iteration = "sor"`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, Args)]
#[serde(default, deny_unknown_fields)]
pub struct RelaxationParams {
    /// Over-relaxation factor ω ∈ (0, 2) (default: [`DEFAULT_OMEGA`];
    /// hierarchical: only with iteration sor).
    #[arg(long, allow_hyphen_values = true, help = format!(
        "Over-relaxation factor ω ∈ (0, 2) (default: {DEFAULT_OMEGA}; hierarchical: only with iteration sor)"
    ))]
    pub omega: Option<Real>,
}

impl RelaxationParams {
    /// ω, or [`DEFAULT_OMEGA`] when not given.
    pub fn omega(&self) -> Real {
        self.omega.unwrap_or(DEFAULT_OMEGA)
    }

    fn validate(&self) -> Result<(), ParamError> {
        self.omega
            .map_or(Ok(()), |w| in_range("omega", w, 0.0, 2.0, true))
    }
}

/// The seed of every random choice.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, Args)]
#[serde(default, deny_unknown_fields)]
pub struct SeedParams {
    /// Seed of every random choice (jittered rays and segments).
    #[arg(long, default_value_t = SeedParams::default().seed)]
    pub seed: u64,
}

/// The classical methods' mesh, kernel and matrix.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Args)]
#[serde(default, deny_unknown_fields)]
pub struct ClassicParams {
    /// Longest element edge, scene units (default: the scene's bounding-box
    /// diagonal / [`DEFAULT_EDGE_DIVISOR`]).
    #[arg(long, allow_hyphen_values = true, help = format!(
        "Longest element edge, scene units (default: the scene's bounding-box diagonal / {DEFAULT_EDGE_DIVISOR})"
    ))]
    pub max_edge: Option<Real>,
    /// Form-factor kernel: exact, quadrature (adaptive, to
    /// [`quadrature::DEFAULT_TOLERANCE`](crate::form_factor::quadrature::DEFAULT_TOLERANCE)),
    /// quadrature:ORDER (forced), hemicube or hemicube:RESOLUTION (default
    /// [`DEFAULT_HEMICUBE_RESOLUTION`]), or gpu-hemicube[:RESOLUTION], the
    /// hemicube on graphics hardware.
    #[arg(long, default_value_t = ClassicParams::default().kernel, help = format!(
        "Form-factor kernel: exact, quadrature (adaptive: the order doubled until two estimates \
         agree to {}), quadrature:ORDER (forced), hemicube[:RESOLUTION] (resolution \
         {DEFAULT_HEMICUBE_RESOLUTION}) or gpu-hemicube[:RESOLUTION] (the hemicube on graphics \
         hardware: any Vulkan, Metal or DX12 adapter)",
        short(crate::form_factor::quadrature::DEFAULT_TOLERANCE)
    ))]
    pub kernel: ClassicKernel,
    /// Visibility: k × k jittered segments per element pair, 0 for none (right
    /// only in convex scenes).
    #[arg(long, default_value_t = ClassicParams::default().visibility_samples)]
    pub visibility_samples: u64,
    /// Largest dense matrix to allocate, MB of 2²⁰ bytes.
    #[arg(long, allow_hyphen_values = true, default_value_t = ClassicParams::default().max_matrix_mb)]
    pub max_matrix_mb: Real,
}

impl Default for ClassicParams {
    fn default() -> Self {
        ClassicParams {
            max_edge: None,
            kernel: ClassicKernel::Exact,
            visibility_samples: 1,
            max_matrix_mb: 4096.0,
        }
    }
}

impl ClassicParams {
    fn validate(&self) -> Result<(), ParamError> {
        positive("max_edge", self.max_edge)?;
        self.kernel
            .validate()
            .map_err(|e| ParamError::new("kernel", e.to_string()))?;
        in_int_range("visibility_samples", self.visibility_samples, 0, 64)?;
        in_range(
            "max_matrix_mb",
            self.max_matrix_mb,
            0.0,
            Real::INFINITY,
            true,
        )
    }
}

/// How the hierarchy's links are iterated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum IterationKind {
    /// Every receiver gathers from the previous sweep's B.
    Jacobi,
    /// Patch by patch, each tree gathering from the current B.
    #[default]
    GaussSeidel,
    /// Gauss-Seidel over-relaxed at the leaves by `omega`.
    Sor,
}

impl IterationKind {
    /// The name in specs, on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            IterationKind::Jacobi => "jacobi",
            IterationKind::GaussSeidel => "gauss-seidel",
            IterationKind::Sor => "sor",
        }
    }
}

impl fmt::Display for IterationKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for IterationKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        [
            IterationKind::Jacobi,
            IterationKind::GaussSeidel,
            IterationKind::Sor,
        ]
        .into_iter()
        .find(|k| k.name() == s)
        .ok_or_else(|| format!("unknown iteration `{s}`; expected jacobi, gauss-seidel or sor"))
    }
}

/// A feature switched on or off (the hierarchy's clustering, its source
/// weights).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Switch {
    /// The feature is used.
    #[default]
    On,
    /// The feature is not used.
    Off,
}

impl Switch {
    /// The name in specs, on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Switch::On => "on",
            Switch::Off => "off",
        }
    }

    /// True for [`Switch::On`].
    pub fn on(self) -> bool {
        self == Switch::On
    }
}

impl fmt::Display for Switch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Switch {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        [Switch::On, Switch::Off]
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown switch `{s}`; expected on or off"))
    }
}

/// Hierarchical radiosity's refinement and links.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Args)]
#[serde(default, deny_unknown_fields)]
pub struct HierarchyParams {
    /// Refinement oracle: ff, bf, bf-vis or bf-delta.
    #[arg(long, default_value_t = HierarchyParams::default().oracle)]
    pub oracle: OracleKind,
    /// The oracle's threshold ε: ε_F for ff; for bf and bf-vis the power a link
    /// may carry, for bf-delta the power a split would move, as fractions of the
    /// emitted power (default: [`HierarchyConfig::default_eps`] of the oracle).
    #[arg(long, allow_hyphen_values = true, help = format!(
        "The oracle's threshold ε: ε_F for ff; for bf and bf-vis the power a link may carry, \
         for bf-delta the power a split would move, as fractions of the emitted power \
         (default: {} for ff, {} for bf and bf-vis, {} for bf-delta)",
        short(HierarchyConfig::default_eps(OracleKind::Ff)),
        short(HierarchyConfig::default_eps(OracleKind::Bf)),
        short(HierarchyConfig::default_eps(OracleKind::BfDelta)),
    ))]
    pub eps: Option<Real>,
    /// Smallest element area, scene units² (default: min_area_fraction of the
    /// scene's area).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "min_area_fraction")]
    pub min_area: Option<Real>,
    /// Smallest element area as a fraction of the scene's total area (default:
    /// [`DEFAULT_MIN_AREA_FRACTION`]).
    #[arg(long, allow_hyphen_values = true, help = format!(
        "Smallest element area as a fraction of the scene's total area (default: {})",
        short(DEFAULT_MIN_AREA_FRACTION)
    ))]
    pub min_area_fraction: Option<Real>,
    /// Iteration over the links: jacobi, gauss-seidel or sor (with omega).
    #[arg(long, default_value_t = HierarchyParams::default().iteration)]
    pub iteration: IterationKind,
    /// Most links refinement may create; links are indexed by u32 offsets.
    #[arg(long, default_value_t = HierarchyParams::default().max_links)]
    pub max_links: u64,
    /// Visibility of each link: k × k jittered rays.
    #[arg(long, default_value_t = HierarchyParams::default().link_samples)]
    pub link_samples: u64,
    /// Clustering: on (refinement starts from one self-link on a cluster
    /// tree over the patches) or off (from every pair of patches).
    #[arg(long, default_value_t = HierarchyParams::default().clustering)]
    pub clustering: Switch,
    /// Source weights: on (a link from a coarse source reads its radiosity
    /// through the source's four children, weighted by the share of the
    /// link's form factor each takes) or off (as the source's mean).
    #[arg(long, default_value_t = HierarchyParams::default().source_weights)]
    pub source_weights: Switch,
}

/// The hierarchy's default smallest element, as a fraction of the scene's
/// total area: a floor on refinement (a resource cap, not tied to ε), whose
/// accuracy the suite's tests at the defaults measure.
pub const DEFAULT_MIN_AREA_FRACTION: Real = 3e-5;

impl Default for HierarchyParams {
    fn default() -> Self {
        HierarchyParams {
            oracle: OracleKind::BfDelta,
            eps: None,
            min_area: None,
            min_area_fraction: None,
            iteration: IterationKind::GaussSeidel,
            max_links: 50_000_000,
            link_samples: 2,
            clustering: Switch::On,
            source_weights: Switch::On,
        }
    }
}

impl HierarchyParams {
    fn validate(&self) -> Result<(), ParamError> {
        positive("eps", self.eps)?;
        if let Some(a) = self.min_area {
            in_range("min_area", a, 0.0, Real::INFINITY, false)?;
        }
        if let Some(f) = self.min_area_fraction {
            in_range("min_area_fraction", f, 0.0, 1.0, false)?;
        }
        if self.min_area.is_some() && self.min_area_fraction.is_some() {
            return Err(ParamError::new(
                "min_area",
                "give min_area or min_area_fraction, not both",
            ));
        }
        in_int_range("max_links", self.max_links, 1, u64::from(u32::MAX))?;
        in_int_range("link_samples", self.link_samples, 1, 16)
    }
}

/// A form-factor kernel the form-factor experiments compare.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KernelKind {
    /// The exact point-to-polygon contour integral.
    #[default]
    Exact,
    /// Gauss-Legendre quadrature of the exact inner kernel, `order` points a side.
    Quadrature,
    /// The disk approximation.
    Disk,
    /// The hemicube at `resolution`.
    Hemicube,
    /// The same hemicube on graphics hardware (`gpu-hemicube`).
    GpuHemicube,
}

/// Which closed forms a form-factor experiment measures against.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CaseSet {
    /// Point-to-polygon and polygon-to-polygon.
    #[default]
    All,
    /// Point-to-polygon only.
    Point,
    /// Polygon-to-polygon only.
    Polygon,
}

macro_rules! display_by_serde {
    ($($t:ty),*) => {$(
        impl ::std::fmt::Display for $t {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                match serde_json::to_value(self) {
                    Ok(serde_json::Value::String(s)) => f.write_str(&s),
                    _ => Err(::std::fmt::Error),
                }
            }
        }
        impl ::std::str::FromStr for $t {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                serde_json::from_value(serde_json::Value::String(s.to_string()))
                    .map_err(|e| e.to_string())
            }
        }
    )*};
}
pub(crate) use display_by_serde;
display_by_serde!(KernelKind, CaseSet);

/// The form-factor experiments' kernel and cases.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Args)]
#[serde(default, deny_unknown_fields)]
pub struct FormFactorParams {
    /// Form-factor kernel: exact, quadrature, disk, hemicube or gpu-hemicube.
    #[arg(long, default_value_t = FormFactorParams::default().kernel)]
    pub kernel: KernelKind,
    /// Gauss-Legendre points per direction of the quadrature kernel, forced
    /// (default: adaptive, the order doubled until two estimates agree to
    /// [`quadrature::DEFAULT_TOLERANCE`](crate::form_factor::quadrature::DEFAULT_TOLERANCE)).
    #[arg(long, help = format!(
        "Gauss-Legendre points per direction of the quadrature kernel, forced (default: adaptive, \
         the order doubled until two estimates agree to {})",
        short(crate::form_factor::quadrature::DEFAULT_TOLERANCE)
    ))]
    pub order: Option<u64>,
    /// Hemicube resolution, pixels along the top face's side.
    #[arg(long, default_value_t = FormFactorParams::default().resolution)]
    pub resolution: u64,
    /// Receiver points per side for the point kernels on area-to-area cases
    /// (1: the centre).
    #[arg(long, default_value_t = FormFactorParams::default().samples)]
    pub samples: u64,
    /// Which closed forms: all, point (point-to-polygon) or polygon
    /// (polygon-to-polygon).
    #[arg(long, default_value_t = FormFactorParams::default().cases)]
    pub cases: CaseSet,
}

impl Default for FormFactorParams {
    fn default() -> Self {
        FormFactorParams {
            kernel: KernelKind::Exact,
            order: None,
            resolution: DEFAULT_HEMICUBE_RESOLUTION as u64,
            samples: 1,
            cases: CaseSet::All,
        }
    }
}

impl FormFactorParams {
    fn validate(&self) -> Result<(), ParamError> {
        if let Some(order) = self.order {
            in_int_range("order", order, 1, 64)?;
        }
        in_int_range("resolution", self.resolution, 2, 8192)?;
        in_int_range("samples", self.samples, 1, 1024)
    }
}

/// A set of keys some method kinds take: one of the structs above.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    /// [`StopParams`].
    Stop,
    /// [`RelaxationParams`].
    Relaxation,
    /// [`SeedParams`].
    Seed,
    /// [`ClassicParams`].
    Classic,
    /// [`HierarchyParams`].
    Hierarchy,
    /// [`FormFactorParams`].
    FormFactor,
}

/// One key's documentation, read from its group's clap definition.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamDoc {
    /// The key, as specs and JSON spell it.
    pub key: String,
    /// The command-line flag, without its dashes.
    pub flag: String,
    /// What it means, with units.
    pub help: String,
    /// Its default, when it has a fixed one (otherwise `help` says).
    pub default: Option<String>,
}

impl Group {
    /// The group's clap definition: the source of its keys and docs.
    fn command(self) -> clap::Command {
        let c = clap::Command::new("params");
        match self {
            Group::Stop => StopParams::augment_args(c),
            Group::Relaxation => RelaxationParams::augment_args(c),
            Group::Seed => SeedParams::augment_args(c),
            Group::Classic => ClassicParams::augment_args(c),
            Group::Hierarchy => HierarchyParams::augment_args(c),
            Group::FormFactor => FormFactorParams::augment_args(c),
        }
    }

    /// The group's keys, in declaration order.
    pub fn keys(self) -> Vec<String> {
        self.command()
            .get_arguments()
            .map(|a| a.get_id().to_string())
            .collect()
    }

    /// Each key's description and default.
    pub fn docs(self) -> Vec<ParamDoc> {
        self.command()
            .get_arguments()
            .map(|a| ParamDoc {
                key: a.get_id().to_string(),
                flag: a.get_long().unwrap_or_default().to_string(),
                help: a.get_help().map(|h| h.to_string()).unwrap_or_default(),
                default: a
                    .get_default_values()
                    .first()
                    .map(|d| d.to_string_lossy().into_owned()),
            })
            .collect()
    }
}

/// Every group's values: what one method run is told. Groups its kind does not
/// take stay at their defaults.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MethodParams {
    /// When iterations stop.
    pub stop: StopParams,
    /// Over-relaxation.
    pub relaxation: RelaxationParams,
    /// The seed.
    pub seed: SeedParams,
    /// The classical mesh, kernel and matrix.
    pub classic: ClassicParams,
    /// The hierarchy's refinement and links.
    pub hierarchy: HierarchyParams,
    /// The form-factor experiments' kernel.
    pub form_factor: FormFactorParams,
}

fn read_group<T: DeserializeOwned>(table: &toml::Table) -> Result<T, String> {
    T::deserialize(toml::Value::Table(table.clone())).map_err(|e| e.message().to_string())
}

impl MethodParams {
    /// Reads the parameters `kind` is given in `table` (keys as specs spell
    /// them; absent keys take their defaults), refusing keys the kind does not
    /// take, values of the wrong type and values out of range.
    pub fn from_table(kind: MethodKind, table: &toml::Table) -> Result<MethodParams, ParamError> {
        let mut split: Vec<(Group, toml::Table)> = kind
            .groups()
            .iter()
            .map(|&g| (g, toml::Table::new()))
            .collect();
        for (key, value) in table {
            let Some(g) = kind.group_of(key) else {
                return Err(ParamError::new(
                    key,
                    format!(
                        "unknown parameter for method kind `{kind}`; it takes: {}",
                        kind.keys().join(", ")
                    ),
                ));
            };
            let slot = split.iter_mut().find(|(h, _)| *h == g).map(|(_, t)| t);
            if let Some(t) = slot {
                // Read each key alone first, so a type error names its key.
                let alone = toml::Table::from_iter([(key.clone(), value.clone())]);
                let mut probe = MethodParams::default();
                probe
                    .set_group(g, &alone)
                    .map_err(|m| ParamError::new(key, m))?;
                t.insert(key.clone(), value.clone());
            }
        }
        let mut params = MethodParams::default();
        for (g, t) in &split {
            params
                .set_group(*g, t)
                .map_err(|m| ParamError::new(&t.keys().next().cloned().unwrap_or_default(), m))?;
        }
        params.validate(kind)?;
        Ok(params)
    }

    fn set_group(&mut self, g: Group, t: &toml::Table) -> Result<(), String> {
        match g {
            Group::Stop => self.stop = read_group(t)?,
            Group::Relaxation => self.relaxation = read_group(t)?,
            Group::Seed => self.seed = read_group(t)?,
            Group::Classic => self.classic = read_group(t)?,
            Group::Hierarchy => self.hierarchy = read_group(t)?,
            Group::FormFactor => self.form_factor = read_group(t)?,
        }
        Ok(())
    }

    /// Checks the ranges of every group `kind` takes, and the rules between
    /// them (ω only where something over-relaxes).
    pub fn validate(&self, kind: MethodKind) -> Result<(), ParamError> {
        for g in kind.groups() {
            match g {
                Group::Stop => self.stop.validate()?,
                Group::Relaxation => self.relaxation.validate()?,
                Group::Seed => {}
                Group::Classic => self.classic.validate()?,
                Group::Hierarchy => self.hierarchy.validate()?,
                Group::FormFactor => self.form_factor.validate()?,
            }
        }
        let relaxes = match kind {
            MethodKind::Sor => true,
            MethodKind::Hierarchical => self.hierarchy.iteration == IterationKind::Sor,
            _ => false,
        };
        if let (false, Some(w)) = (relaxes, self.relaxation.omega) {
            let message = if kind == MethodKind::Hierarchical {
                format!(
                    "omega {w} applies only to iteration = \"sor\", not \"{}\"",
                    self.hierarchy.iteration
                )
            } else {
                format!("omega {w} applies only to method sor, not {kind}")
            };
            return Err(ParamError::new("omega", message));
        }
        Ok(())
    }

    /// The parameters of `kind` as a JSON object (a run record's `params`):
    /// every key the kind takes, `null` where it was left to a derived default.
    pub fn to_json(&self, kind: MethodKind) -> serde_json::Map<String, serde_json::Value> {
        let mut m = serde_json::Map::new();
        for g in kind.groups() {
            let v = match g {
                Group::Stop => serde_json::to_value(&self.stop),
                Group::Relaxation => serde_json::to_value(&self.relaxation),
                Group::Seed => serde_json::to_value(&self.seed),
                Group::Classic => serde_json::to_value(&self.classic),
                Group::Hierarchy => serde_json::to_value(&self.hierarchy),
                Group::FormFactor => serde_json::to_value(&self.form_factor),
            };
            if let Ok(serde_json::Value::Object(o)) = v {
                m.extend(o);
            }
        }
        m
    }

    /// Whether `key` holds an integer for `kind` (for range sweeps, whose
    /// steps are rounded for integer keys).
    pub fn is_integer(kind: MethodKind, key: &str) -> bool {
        let half = toml::Table::from_iter([(key.to_string(), toml::Value::Float(0.5))]);
        let Some(g) = kind.group_of(key) else {
            return false;
        };
        let mut probe = MethodParams::default();
        let as_real = probe.set_group(g, &half);
        let whole = toml::Table::from_iter([(key.to_string(), toml::Value::Integer(1))]);
        as_real.is_err() && probe.set_group(g, &whole).is_ok()
    }
}

/// The parameters' reference, as a Markdown table per method family: the
/// README's section and `radiosity experiment --params` print this.
pub fn markdown_table() -> String {
    let families: [(&str, &[Group]); 5] = [
        ("Every iterative method", &[Group::Stop]),
        ("Classical methods", &[Group::Classic, Group::Seed]),
        (
            "`sor`, and `hierarchical` with `iteration = \"sor\"`",
            &[Group::Relaxation],
        ),
        ("`hierarchical`", &[Group::Hierarchy]),
        ("`form-factor` (experiments)", &[Group::FormFactor]),
    ];
    let mut out = String::new();
    for (title, groups) in families {
        out.push_str(&format!(
            "{title}:\n\n| key | default | meaning |\n|---|---|---|\n"
        ));
        for g in groups {
            for d in g.docs() {
                let help = d.help.replace('\n', " ");
                // A default that depends on something else is stated at the
                // end of the help, "(default: …)".
                let (help, default) = match (d.default, help.rsplit_once(" (default: ")) {
                    (Some(v), _) => (help.clone(), format!("`{v}`")),
                    (None, Some((h, v))) => (h.to_string(), v.trim_end_matches(')').to_string()),
                    (None, None) => (help.clone(), "none".to_string()),
                };
                out.push_str(&format!("| `{}` | {default} | {help} |\n", d.key));
            }
        }
        out.push('\n');
    }
    out
}

/// Reads `T` from command-line words (`["--eps", "1e-4"]`) as `solve` does:
/// for tests and tools that build parameters from flags.
pub fn from_flags<T: Args + FromArgMatches>(flags: &[&str]) -> Result<T, clap::Error> {
    let matches = T::augment_args(clap::Command::new("params"))
        .try_get_matches_from(std::iter::once("params").chain(flags.iter().copied()))?;
    T::from_arg_matches(&matches)
}
