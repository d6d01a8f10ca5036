//! How much of i's light reaches j? Form-factor kernels behind one front door:
//! the exact contour integral ([`analytic`], Lambert 1760), area quadrature
//! ([`quadrature`]), the disk approximation ([`disk`], Wallace 1989), the
//! hemicube ([`hemicube`], Cohen & Greenberg 1985) and ray-cast [`visibility`](mod@visibility).
//!
//! Cost convention: the fixed-cost kernels ([`analytic::point_to_polygon`],
//! [`disk::point_to_polygon`], [`quadrature::polygon_to_polygon`], [`estimate`])
//! return only their value, so that hot loops carry no counter; what one call
//! costs is [`Kernel::cost`], which the caller adds to its own [`Cost`] (or
//! calls [`estimate_counted`]). Kernels whose cost depends on the data
//! ([`visibility::visibility`], [`hemicube::Hemicube::row`]) take `&mut Cost`
//! and add to it themselves.
//!
//! ```
//! use radiosity::form_factor::{Kernel, estimate};
//! use radiosity::geometry::Polygon;
//! use radiosity::math::Vec3;
//! // Directly opposed unit squares one apart (Howell C-11: F = 0.199825).
//! let lower = Polygon::quad(Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y);
//! let upper = Polygon::quad(
//!     Vec3::new(0.0, 1.0, 1.0),
//!     Vec3::new(1.0, 1.0, 1.0),
//!     Vec3::new(1.0, 0.0, 1.0),
//!     Vec3::Z,
//! );
//! let kernel: Kernel = "quadrature:8".parse().unwrap();
//! let f = estimate(&lower, &upper, &kernel);
//! assert!((f - 0.199_824_895_698_387).abs() < 1e-9);
//! assert_eq!(kernel.cost().form_factor_evals, 64);
//! ```

pub mod analytic;
pub mod disk;
pub mod gpu;
pub mod hemicube;
pub mod quadrature;
pub mod visibility;

pub use hemicube::{Hemicube, HemicubeScratch};
pub use visibility::{VisibilityOptions, point_visibility, visibility};

use crate::geometry::Polygon;
use crate::math::Real;
use std::fmt;
use std::str::FromStr;

/// What a computation cost, so that reports can state it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Cost {
    /// Kernel evaluations (point-to-polygon integrals, disk estimates, hemicube rows).
    pub form_factor_evals: u64,
    /// Visibility rays cast.
    pub rays: u64,
}

impl std::ops::AddAssign for Cost {
    fn add_assign(&mut self, o: Cost) {
        self.form_factor_evals += o.form_factor_evals;
        self.rays += o.rays;
    }
}

impl std::ops::Add for Cost {
    type Output = Cost;
    fn add(mut self, o: Cost) -> Cost {
        self += o;
        self
    }
}

/// Which kernel estimates an unoccluded polygon-to-polygon form factor
/// (default: [`Kernel::AdaptiveQuadrature`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Kernel {
    /// The exact point-to-polygon contour integral from the source's centroid
    /// (and normal) to the receiver: exact for a differential source, the
    /// one-point rule for a finite one. Name: `exact`.
    Exact,
    /// The exact inner kernel at order × order Gauss–Legendre points on the
    /// source ([`quadrature::polygon_to_polygon`]), the order forced. Name:
    /// `quadrature:N`.
    Quadrature {
        /// Gauss–Legendre points per parameter direction (0 is taken as 1).
        order: usize,
    },
    /// The exact inner kernel at an order the rule chooses: doubled until two
    /// estimates agree to [`quadrature::DEFAULT_TOLERANCE`], the source
    /// subdivided where that is not enough ([`quadrature::adaptive`]). Name:
    /// `quadrature`.
    #[default]
    AdaptiveQuadrature,
    /// The disk approximation from the source's centroid ([`disk::point_to_polygon`]).
    /// Name: `disk`.
    Disk,
    /// A hemicube at the source's centroid that sees only the receiver
    /// ([`Hemicube`]); built afresh per call, so for whole rows use
    /// [`Hemicube::row`] instead. Name: `hemicube` (resolution 256) or `hemicube:N`.
    Hemicube {
        /// Pixels along the top face's side (rounded up to an even number ≥ 2).
        resolution: usize,
    },
}

/// The quadrature order of the form-factor experiments' `order` key when none
/// is given (4).
pub const DEFAULT_QUADRATURE_ORDER: usize = 4;
/// The hemicube resolution `hemicube` without a number means.
pub const DEFAULT_HEMICUBE_RESOLUTION: usize = 256;

impl Kernel {
    /// The kernel's bare name: `exact`, `quadrature`, `disk` or `hemicube`.
    pub fn name(&self) -> &'static str {
        match self {
            Kernel::Exact => "exact",
            Kernel::Quadrature { .. } | Kernel::AdaptiveQuadrature => "quadrature",
            Kernel::Disk => "disk",
            Kernel::Hemicube { .. } => "hemicube",
        }
    }

    /// What one [`estimate`] with this kernel costs: 1 evaluation for `exact`,
    /// `disk` and `hemicube` (one row), order² for `quadrature:N`; no rays.
    /// The adaptive rule's cost depends on the pair: [`estimate_counted`]
    /// counts it.
    pub fn cost(&self) -> Cost {
        let evals = match *self {
            Kernel::Quadrature { order } => (order.max(1) * order.max(1)) as u64,
            _ => 1,
        };
        Cost {
            form_factor_evals: evals,
            rays: 0,
        }
    }
}

/// Prints `exact`, `quadrature:N`, `disk` or `hemicube:N`, which [`FromStr`] reads back.
impl fmt::Display for Kernel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Kernel::Quadrature { order } => write!(f, "quadrature:{order}"),
            Kernel::Hemicube { resolution } => write!(f, "hemicube:{resolution}"),
            k => f.write_str(k.name()),
        }
    }
}

/// A kernel name that [`Kernel::from_str`] does not know.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown form-factor kernel `{0}`: expected exact, quadrature, quadrature:N, disk, hemicube or hemicube:N (N a positive integer)"
)]
pub struct ParseKernelError(pub String);

impl FromStr for Kernel {
    type Err = ParseKernelError;

    fn from_str(s: &str) -> Result<Kernel, ParseKernelError> {
        let err = || ParseKernelError(s.to_string());
        let (name, param) = match s.split_once(':') {
            Some((n, p)) => {
                let p: usize = p.trim().parse().map_err(|_| err())?;
                if p == 0 {
                    return Err(err());
                }
                (n.trim(), Some(p))
            }
            None => (s.trim(), None),
        };
        match (name.to_ascii_lowercase().as_str(), param) {
            ("exact", None) => Ok(Kernel::Exact),
            ("disk", None) => Ok(Kernel::Disk),
            ("quadrature", None) => Ok(Kernel::AdaptiveQuadrature),
            ("quadrature", Some(order)) => Ok(Kernel::Quadrature { order }),
            ("hemicube", p) => Ok(Kernel::Hemicube {
                resolution: p.unwrap_or(DEFAULT_HEMICUBE_RESOLUTION),
            }),
            _ => Err(err()),
        }
    }
}

/// The unoccluded form factor F_{from→to} (fraction of the energy leaving
/// `from` that reaches the front of `to`) by `kernel`; multiply by a
/// [`visibility()`] estimate for occluded scenes.
///
/// Neutral value: 0 when `from` is degenerate or `to` is behind, back-facing or
/// edge-on; never NaN for finite input. Cost: [`Kernel::cost`].
pub fn estimate(from: &Polygon, to: &Polygon, kernel: &Kernel) -> Real {
    let n = from.normal();
    if n == crate::math::Vec3::ZERO {
        return 0.0;
    }
    match *kernel {
        Kernel::Exact => analytic::point_to_polygon(from.centroid(), n, to),
        Kernel::Quadrature { order } => quadrature::polygon_to_polygon(from, to, order),
        Kernel::AdaptiveQuadrature => {
            quadrature::adaptive(from, to, quadrature::DEFAULT_TOLERANCE).value
        }
        Kernel::Disk => disk::point_to_polygon(from.centroid(), n, to),
        Kernel::Hemicube { resolution } => {
            let cube = Hemicube::new(resolution);
            let mut scratch = HemicubeScratch::default();
            let mut out = [0.0];
            let mut cost = Cost::default();
            cube.row_into(
                std::slice::from_ref(to),
                from.centroid(),
                n,
                hemicube::NO_SKIP,
                &mut scratch,
                &mut out,
                &mut cost,
            );
            out[0]
        }
    }
}

/// [`estimate`], adding its [`Kernel::cost`] to `cost`.
pub fn estimate_counted(from: &Polygon, to: &Polygon, kernel: &Kernel, cost: &mut Cost) -> Real {
    if *kernel == Kernel::AdaptiveQuadrature && from.normal() != crate::math::Vec3::ZERO {
        let a = quadrature::adaptive(from, to, quadrature::DEFAULT_TOLERANCE);
        cost.form_factor_evals += a.evals;
        return a.value;
    }
    *cost += kernel.cost();
    estimate(from, to, kernel)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_names_round_trip() {
        for k in [
            Kernel::Exact,
            Kernel::Disk,
            Kernel::Quadrature { order: 7 },
            Kernel::AdaptiveQuadrature,
            Kernel::Hemicube { resolution: 64 },
        ] {
            assert_eq!(k.to_string().parse::<Kernel>(), Ok(k));
        }
        assert_eq!(
            "quadrature".parse::<Kernel>(),
            Ok(Kernel::AdaptiveQuadrature)
        );
        assert!("quadrature:0".parse::<Kernel>().is_err());
        assert!("exact:3".parse::<Kernel>().is_err());
        assert!("monte-carlo".parse::<Kernel>().is_err());
    }
}
