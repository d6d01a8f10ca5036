//! Refinement oracles (Hanrahan, Salzman & Aupperle 1991, §4–5; SPLASH-2's
//! `radiosity` for the visibility term): how wrong is a link, and must it be split?
//!
//! Every oracle maps a link to an error in its own units and the refinement
//! splits the link while that error exceeds ε (and an element may still be split).

use super::element::{Element, Link};
use crate::math::Real;
use crate::scene::Scene;
use std::fmt;
use std::str::FromStr;

/// The refinement criterion, chosen by name.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum OracleKind {
    /// `ff`: split while the estimated unoccluded form factor max(F_pq, F_qp)
    /// exceeds ε_F (HSA91 §4). ε is dimensionless.
    Ff,
    /// `bf`: split while B_source · F · A_receiver, the power the link carries,
    /// exceeds ε_BF times the scene's emitted power (HSA91 §5). The default.
    #[default]
    Bf,
    /// `bf-vis`: `bf` with a visibility term, (V·F + 2·V_err·F)·B·A with
    /// V_err = 1 on partially visible links and 1/k² on the others (SPLASH-2's
    /// (V·F_err + V_err·F + V_err·F_err)·B with F_err = F), so shadow boundaries
    /// refine harder and links k × k rays found occluded are still checked.
    BfVis,
}

impl OracleKind {
    /// The command-line name: `ff`, `bf` or `bf-vis`.
    pub fn name(self) -> &'static str {
        match self {
            OracleKind::Ff => "ff",
            OracleKind::Bf => "bf",
            OracleKind::BfVis => "bf-vis",
        }
    }

    /// True when the oracle reads the radiosity, so that refinement and
    /// solving must alternate.
    pub fn uses_radiosity(self) -> bool {
        !matches!(self, OracleKind::Ff)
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
        }
    }
}

impl fmt::Display for OracleKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An oracle name that is not `ff`, `bf` or `bf-vis`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown oracle `{0}`: use ff, bf or bf-vis")]
pub struct UnknownOracle(pub String);

impl FromStr for OracleKind {
    type Err = UnknownOracle;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "ff" => Ok(OracleKind::Ff),
            "bf" => Ok(OracleKind::Bf),
            "bf-vis" | "bfvis" => Ok(OracleKind::BfVis),
            other => Err(UnknownOracle(other.to_string())),
        }
    }
}

/// A refinement criterion: the link is split while `error` exceeds ε.
pub trait Oracle: Sync + Send {
    /// The link's error estimate, given its receiver and source elements (whose
    /// `radiosity` is the current solution).
    fn error(&self, link: &Link, receiver: &Element, source: &Element) -> Real;
}

/// The `ff` oracle: max(F_pq, F_qp), the reverse form factor by reciprocity
/// F_qp = F_pq·A_p/A_q.
#[derive(Clone, Copy, Debug)]
pub struct FfOracle;

impl Oracle for FfOracle {
    #[inline]
    fn error(&self, link: &Link, receiver: &Element, source: &Element) -> Real {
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
    fn error(&self, link: &Link, receiver: &Element, source: &Element) -> Real {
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
    fn error(&self, link: &Link, receiver: &Element, source: &Element) -> Real {
        let v = link.vis as Real;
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
