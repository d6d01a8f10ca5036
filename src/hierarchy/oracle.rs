//! Refinement oracles (Hanrahan, Salzman & Aupperle 1991, §4–5; SPLASH-2's
//! `radiosity` for the visibility term): how wrong is a link, and must it be split?
//!
//! Every oracle maps a link to an error in its own units and the refinement
//! splits the link while that error exceeds ε (and an element may still be split).

use super::element::{Element, Link, Verdict};
use crate::math::{Real, Rgb};
use crate::scene::Scene;
use std::fmt;
use std::str::FromStr;

/// The refinement criterion, chosen by name.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum OracleKind {
    /// `ff`: split while the estimated unoccluded form factor max(F_pq, F_qp)
    /// exceeds ε_F (HSA91 §4). ε is dimensionless.
    Ff,
    /// `bf`: split while B_source · F · A_receiver, the power the link carries,
    /// exceeds ε_BF times the scene's emitted power (HSA91 §5).
    Bf,
    /// `bf-vis`: `bf` with a visibility term, (V·F + 2·V_err·F)·B·A with
    /// V_err = 1 on partially visible links and 1/k² on the others (SPLASH-2's
    /// (V·F_err + V_err·F + V_err·F_err)·B with F_err = F), so shadow boundaries
    /// refine harder and links k × k rays found occluded are still checked.
    BfVis,
    /// `bf-delta`: the power that splitting the link would move, per channel
    /// relative to that channel's emitted power: A_r·[B_s·V·ΔF_r + F·V·ΔB_s +
    /// F·B_s·V_err], with ΔF_r how much the receiver's form factor changes over
    /// its would-be children ([`Link::f_spread`]), ΔB_s the range of the leaf
    /// radiosity under the source ([`Element::radiosity_spread`]) and V_err the visibility's
    /// uncertainty (0 when shaft culling proves the pair unblocked, two rays'
    /// worth for an all-or-nothing verdict of k × k rays, 8 for a partial one;
    /// an input pair that more rays found occluded is weighed as if k × k
    /// had, which errs towards refining it).
    /// ε shrinks on receivers dimmer than the scene's mean emitted radiosity
    /// (down to a quarter), and the same terms are also weighed against the
    /// reflected power of the receiver's surface and of the surfaces it
    /// lights (`surface_weight`, [`SURFACE_EPS_RATIO`]). A link
    /// far away or evenly lit is left coarse however much power it carries;
    /// the element whose term dominates is split. The link's form factor is
    /// the mean over the receiver's four child centres. The default.
    #[default]
    BfDelta,
}

impl OracleKind {
    /// The command-line name: `ff`, `bf`, `bf-vis` or `bf-delta`.
    pub fn name(self) -> &'static str {
        match self {
            OracleKind::Ff => "ff",
            OracleKind::Bf => "bf",
            OracleKind::BfVis => "bf-vis",
            OracleKind::BfDelta => "bf-delta",
        }
    }

    /// True when the oracle reads the radiosity, so that refinement and
    /// solving must alternate.
    pub fn uses_radiosity(self) -> bool {
        !matches!(self, OracleKind::Ff)
    }

    /// True when the oracle reads a link's visibility, so that every link's
    /// rays are cast when it is made rather than once it is kept.
    pub fn uses_visibility(self) -> bool {
        matches!(self, OracleKind::BfVis | OracleKind::BfDelta)
    }

    /// True when links must record how their form factor varies over the
    /// receiver ([`Link::f_spread`]).
    pub fn uses_spread(self) -> bool {
        matches!(self, OracleKind::BfDelta)
    }

    /// The oracle for `scene` with k × k visibility rays, in the units of [`Oracle::error`].
    pub fn build(self, scene: &Scene, visibility_samples: usize) -> Box<dyn Oracle> {
        let power = scene.emitted_power().max_channel();
        // ε_BF is relative to the emitted power; with no emission nothing carries power.
        let inv_power = if power > 0.0 { 1.0 / power } else { 0.0 };
        match self {
            OracleKind::Ff => Box::new(FfOracle),
            OracleKind::Bf => Box::new(BfOracle { inv_power }),
            OracleKind::BfVis => Box::new(BfVisOracle {
                inv_power,
                sample_err: 1.0 / (visibility_samples.max(1) as Real).powi(2),
            }),
            OracleKind::BfDelta => Box::new(BfDeltaOracle::new(
                scene.emitted_power(),
                scene.total_area(),
                visibility_samples,
            )),
        }
    }
}

impl fmt::Display for OracleKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An oracle name that is not `ff`, `bf`, `bf-vis` or `bf-delta`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown oracle `{0}`: use ff, bf, bf-vis or bf-delta")]
pub struct UnknownOracle(pub String);

impl FromStr for OracleKind {
    type Err = UnknownOracle;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "ff" => Ok(OracleKind::Ff),
            "bf" => Ok(OracleKind::Bf),
            "bf-vis" | "bfvis" => Ok(OracleKind::BfVis),
            "bf-delta" | "bfdelta" => Ok(OracleKind::BfDelta),
            other => Err(UnknownOracle(other.to_string())),
        }
    }
}

/// A refinement criterion: the link is split while `error` exceeds ε.
pub trait Oracle: Sync + Send {
    /// The link's error estimate, given its receiver and source elements (whose
    /// `radiosity` is the current solution) and, per channel, the weight of
    /// an error in the receiver patch's reflected power
    /// (`surface_weight::patch_error_weights`, per W).
    fn error(&self, link: &Link, receiver: &Element, source: &Element, weight: Rgb) -> Real;

    /// Which element a link whose error exceeds ε should split; by default the
    /// larger (HSA91).
    fn split(&self, _link: &Link, _receiver: &Element, _source: &Element) -> Split {
        Split::Larger
    }
}

/// The element an oracle asks to split.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Split {
    /// The larger of the two (the receiver on a tie).
    Larger,
    /// The receiver, whose form factor varies over it.
    Receiver,
    /// The source, whose radiosity varies over it.
    Source,
}

/// The `ff` oracle: max(F_pq, F_qp), the reverse form factor by reciprocity
/// F_qp = F_pq·A_p/A_q.
#[derive(Clone, Copy, Debug)]
pub struct FfOracle;

impl Oracle for FfOracle {
    #[inline]
    fn error(&self, link: &Link, receiver: &Element, source: &Element, _: Rgb) -> Real {
        link.ff_estimate as Real * (receiver.area / source.area).max(1.0)
    }
}

/// The `bf` oracle: B_source · F · A_receiver / Φ_emitted (largest channel).
#[derive(Clone, Copy, Debug)]
pub struct BfOracle {
    /// 1 / the scene's emitted power (largest channel), 0 for a dark scene.
    pub inv_power: Real,
}

impl Oracle for BfOracle {
    #[inline]
    fn error(&self, link: &Link, receiver: &Element, source: &Element, _: Rgb) -> Real {
        source.radiosity.max_channel() * link.ff_estimate as Real * receiver.area * self.inv_power
    }
}

/// The `bf-vis` oracle: (V + 2·V_err)·F·B_source·A_receiver / Φ_emitted with
/// V_err = 1 when 0 < V < 1 and 1/k² (the resolution of k × k rays) otherwise.
#[derive(Clone, Copy, Debug)]
pub struct BfVisOracle {
    /// 1 / the scene's emitted power (largest channel), 0 for a dark scene.
    pub inv_power: Real,
    /// The visibility error of an all-visible or all-occluded verdict, 1/k².
    pub sample_err: Real,
}

impl Oracle for BfVisOracle {
    #[inline]
    fn error(&self, link: &Link, receiver: &Element, source: &Element, _: Rgb) -> Real {
        let v = link.vis() as Real;
        // A partially visible link may be anything; an all-or-nothing verdict of
        // n = k² rays is uncertain by about 1/n.
        let v_err = if v > 0.0 && v < 1.0 {
            1.0
        } else {
            self.sample_err
        };
        // (V·F_err + V_err·F + V_err·F_err)·B with F_err = F.
        (v + 2.0 * v_err)
            * link.ff_estimate as Real
            * source.radiosity.max_channel()
            * receiver.area
            * self.inv_power
    }
}

/// How much harder `bf-delta` refines a partially visible link than an
/// unsplit `bf` link carrying the same power: a shadow boundary across a link
/// both misplaces the light and, where visibility correlates with the
/// kernel or with the source's radiosity (a floor hidden under a block is also
/// dark), biases the product F·V·B of the means. Chosen (among 1, 2, 4, 8
/// and 16) on the Cornell box against a fine classical solve and checked on
/// two office scenes against the path tracer (`tests/accuracy.rs`).
pub const PARTIAL_VISIBILITY_WEIGHT: Real = 8.0;

/// The visibility uncertainty of an all-visible or all-occluded verdict of
/// n = k² rays that might have met an occluder, in units of 1/n: about two
/// rays' worth.
pub const VERDICT_UNCERTAINTY_RAYS: Real = 2.0;

/// How much larger than ε `bf-delta` (and the cluster criterion) lets a
/// link's error be relative to the reflected power of the surfaces it
/// lands on (`surface_weight`): at the default ε (8·10⁻⁵) a link may move
/// 3·10⁻⁴ of the receiver's surface's reflected power, or the equivalent
/// one bounce on. The power-relative error alone leaves a small or dim
/// surface coarse however wrong it is, since all it reflects is a sliver of
/// the scene's power; the suite's targets are per surface. Chosen on the
/// suite's tuning half among ε_surface = 10⁻³, 3·10⁻⁴ and 10⁻⁴ as the
/// cheapest whose worst surface over gap_cabinet, contact_stack, louvre,
/// white_room and multi_emitter comes within 5 % of the least: 2.87 %,
/// 2.16 % and 2.09 % (the suite's 13 scenes other than clutter in 26 s,
/// 26 s and 48 s). Those figures were measured on seed 0 while input pairs
/// that rays found occluded were dropped (before stop 30), which decided
/// gap_cabinet's by chance. Since they are kept, a stricter ratio does not
/// mend the gaps: at 1.25 and 0.4 (ε_surface 10⁻⁴ and 3·10⁻⁵) cabinet_back
/// is still about 5.9 % and 5.5 % off (relative L2 against Mitsuba; 3.75:
/// 5.7 %), at 5× and 10× the seconds.
pub const SURFACE_EPS_RATIO: Real = 3.75;

/// The smallest factor by which `bf-delta` scales ε on receivers dimmer than
/// the scene's mean emitted radiosity Φ/A (see [`BfDeltaOracle::error`]).
pub const DIM_RECEIVER_FLOOR: Real = 0.25;

/// How much smaller than the other end the shadowed side of a
/// visibility-dominated `bf-delta` link may already be and still be the one
/// split. HSA91 splits the larger end; but a shadow across a receiver (a
/// penumbra on the floor beside a block) is only resolved by splitting the
/// receiver, however small the light's pieces get, and a source partly
/// hidden from the receiver only by splitting the source. Chosen among 2, 4
/// and 8 by the worst surface on the Cornell box over seeds 0–3 against the
/// fine classical solve, and checked on two office scenes against the path
/// tracer (`tests/accuracy.rs`).
pub const SHADOW_SIDE_AREA_RATIO: Real = 4.0;

/// The largest relative range of the leaves' radiosity below `e` over the
/// channels, spread/B (0 in a channel where B = 0, and at a leaf): how
/// strongly its radiosity varies, a shadow across it for one.
#[inline]
pub fn relative_spread(e: &Element) -> Real {
    (0..3)
        .map(|c| {
            let b = e.radiosity.0[c];
            if b > 0.0 {
                e.radiosity_spread.0[c] / b
            } else {
                0.0
            }
        })
        .fold(0.0, Real::max)
}

/// The `bf-delta` oracle: the power a split would move, per channel c,
/// A_r·[B_s·V·ΔF_r + F·V·ΔB_s + F·B_s·V_err]_c / Φ_c, against ε scaled down
/// on receivers dim in that channel, and weighted by what the error does to
/// the surfaces' reflected power (`surface_weight`) against
/// [`SURFACE_EPS_RATIO`]·ε.
#[derive(Clone, Copy, Debug)]
pub struct BfDeltaOracle {
    /// 1 / the scene's emitted power per channel (0 for a dark channel).
    pub inv_power: Rgb,
    /// A / Φ_c: 1 / the scene's mean emitted radiosity per channel.
    pub inv_mean_radiosity: Rgb,
    /// V_err of an all-or-nothing verdict of rays that may have met an occluder.
    pub verdict_err: Real,
    /// V_err of a partial verdict.
    pub partial_err: Real,
}

impl BfDeltaOracle {
    /// The oracle for a scene of emitted power `power` (per channel) and area
    /// `area`, with k × k visibility rays.
    pub fn new(power: Rgb, area: Real, visibility_samples: usize) -> Self {
        let inv_power = Rgb(power.0.map(|p| if p > 0.0 { 1.0 / p } else { 0.0 }));
        BfDeltaOracle {
            inv_power,
            inv_mean_radiosity: inv_power * area,
            verdict_err: VERDICT_UNCERTAINTY_RAYS / (visibility_samples.max(1) as Real).powi(2),
            partial_err: PARTIAL_VISIBILITY_WEIGHT,
        }
    }

    /// The visibility error of the link's verdict.
    #[inline]
    fn v_err(&self, link: &Link) -> Real {
        match link.verdict() {
            Verdict::Exact | Verdict::Pending => 0.0,
            Verdict::AllOrNothing => self.verdict_err,
            Verdict::Partial => self.partial_err,
        }
    }

    /// Per channel, in W·m⁻² (irradiance the split would move at the
    /// receiver): (receiver term ΔF_r·max(V·B_s, |V·B_s − H_r|), source term
    /// F·V·ΔB_s, visibility term F·B_s·V_err).
    ///
    /// The receiver term is what a leaf below the receiver gets wrong where
    /// its own form factor to the source differs from the link's by ΔF_r.
    /// Without the leaf closure that is ΔF_r·V·B_s. The closure fills (or
    /// takes back) the difference of F with the leaf's mean incident
    /// radiance H_r (`solve`), so where it does the error is
    /// ΔF_r·|V·B_s − H_r|: a dark source (a face inside a gap) seen at
    /// grazing angles by a coarse receiver in a bright room carries little
    /// power, but each leaf by the gap's mouth, whose F to it is far above
    /// the link's mean, has the deficit filled with the room's bright light.
    /// The larger of the two is taken, since the closure corrects a group's
    /// sum, not each link. H_r is the receiver's reflected radiosity over its
    /// reflectance, (B_r − E_r)/ρ_r (0 where ρ_r = 0, or before a solve).
    #[inline]
    fn terms(&self, link: &Link, receiver: &Element, source: &Element) -> (Rgb, Rgb, Rgb) {
        let v = link.vis() as Real;
        let f = link.ff_estimate as Real;
        let b = source.radiosity;
        let incident = Rgb(std::array::from_fn(|c| {
            let rho = receiver.reflectance.0[c];
            if rho > 0.0 {
                ((receiver.radiosity.0[c] - receiver.emission.0[c]) / rho).max(0.0)
            } else {
                0.0
            }
        }));
        let seen = b * v;
        let contrast = seen.zip(incident, |s, h| s.max((s - h).abs()));
        (
            contrast * link.f_spread() as Real,
            source.radiosity_spread * (f * v),
            b * (f * self.v_err(link)),
        )
    }
}

impl Oracle for BfDeltaOracle {
    /// The larger of two errors, each the largest over the channels.
    ///
    /// Relative to the scene: the terms' sum times A_r over the channel's
    /// emitted power, divided by the receiver's dimness in it, B_min·A/Φ
    /// clamped to [`DIM_RECEIVER_FLOOR`, 1], where B_min is the least
    /// radiosity of the open leaves below the receiver
    /// ([`Element::radiosity_min`]): the error that matters is relative to
    /// what the receiver shows, and a coarse link's error lands on every
    /// leaf below it, the dimmest included (a floor element reaching into a
    /// block's shadow), so a receiver whose dimmest part is four times
    /// dimmer than the scene's mean emitted radiosity is refined four times
    /// harder. A receiver still at B = 0 in a channel (before the first
    /// solve, or truly black) counts as bright there, so that nothing is
    /// refined on a guess.
    ///
    /// Relative to the surfaces: the power the split would move in the
    /// receiver's reflected light, ρ_r·A_r·(terms), times the weight of its
    /// patch (`weight`: 1 / its surface's reflected power, plus what one
    /// bounce on carries to the surfaces it lights), divided by
    /// [`SURFACE_EPS_RATIO`]; 0 in a channel where no surface reflects
    /// anything yet.
    #[inline]
    fn error(&self, link: &Link, receiver: &Element, source: &Element, weight: Rgb) -> Real {
        let (r, s, v) = self.terms(link, receiver, source);
        let sum = r + s + v;
        let mut worst: Real = 0.0;
        for c in 0..3 {
            let b_r = receiver.radiosity_min.0[c];
            let dimness = if b_r > 0.0 {
                (b_r * self.inv_mean_radiosity.0[c]).clamp(DIM_RECEIVER_FLOOR, 1.0)
            } else {
                1.0
            };
            worst = worst.max(sum.0[c] * self.inv_power.0[c] * receiver.area / dimness);
            let moved = receiver.reflectance.0[c] * sum.0[c] * receiver.area;
            worst = worst.max(moved * weight.0[c] / SURFACE_EPS_RATIO);
        }
        worst
    }

    /// The receiver when its form factor's variation dominates, the source when
    /// its radiosity's does. When visibility does: the side where the shadow
    /// lies, the one whose leaves' radiosity varies more relative to its
    /// mean ([`relative_spread`]), unless it is already
    /// [`SHADOW_SIDE_AREA_RATIO`] times smaller than the other; else the
    /// larger element (HSA91).
    fn split(&self, link: &Link, receiver: &Element, source: &Element) -> Split {
        let (r, s, v) = self.terms(link, receiver, source);
        let relative = |x: Rgb| (x * self.inv_power).max_channel();
        let (r, s, v) = (relative(r), relative(s), relative(v));
        if v >= r.max(s) {
            let (spread_r, spread_s) = (relative_spread(receiver), relative_spread(source));
            if spread_r > spread_s && receiver.area * SHADOW_SIDE_AREA_RATIO >= source.area {
                Split::Receiver
            } else if spread_s > spread_r && source.area * SHADOW_SIDE_AREA_RATIO >= receiver.area {
                Split::Source
            } else {
                Split::Larger
            }
        } else if r >= s {
            Split::Receiver
        } else {
            Split::Source
        }
    }
}
