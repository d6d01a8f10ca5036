//! Which numbers? The scalar, vector and colour types that every stage shares.
//!
//! Geometry and radiometry are computed in `f64` ([`Real`]); colours are linear
//! RGB triples ([`Rgb`]) solved together, one traversal for three channels.

use serde::{Deserialize, Serialize};
use std::ops::{Add, AddAssign, Div, Index, IndexMut, Mul, MulAssign, Sub, SubAssign};

/// The scalar type of the whole framework.
pub type Real = f64;

/// A point or direction in scene units (right-handed, y up).
pub type Vec3 = glam::DVec3;

/// A linear RGB triple: reflectance, radiance (W·sr⁻¹·m⁻²) or radiosity (W·m⁻²),
/// depending on context. Serialised as a JSON array `[r, g, b]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Rgb(pub [Real; 3]);

impl Rgb {
    /// Black, (0, 0, 0).
    pub const ZERO: Rgb = Rgb([0.0; 3]);
    /// White, (1, 1, 1).
    pub const ONE: Rgb = Rgb([1.0; 3]);

    /// A colour from its three channels.
    pub const fn new(r: Real, g: Real, b: Real) -> Self {
        Rgb([r, g, b])
    }

    /// The same value in every channel.
    pub const fn splat(v: Real) -> Self {
        Rgb([v; 3])
    }

    /// The red channel.
    pub fn r(self) -> Real {
        self.0[0]
    }

    /// The green channel.
    pub fn g(self) -> Real {
        self.0[1]
    }

    /// The blue channel.
    pub fn b(self) -> Real {
        self.0[2]
    }

    /// The largest channel.
    pub fn max_channel(self) -> Real {
        self.0[0].max(self.0[1]).max(self.0[2])
    }

    /// The channel-wise minimum.
    pub fn min(self, o: Self) -> Self {
        Rgb([
            self.0[0].min(o.0[0]),
            self.0[1].min(o.0[1]),
            self.0[2].min(o.0[2]),
        ])
    }

    /// The channel-wise maximum.
    pub fn max(self, o: Self) -> Self {
        Rgb([
            self.0[0].max(o.0[0]),
            self.0[1].max(o.0[1]),
            self.0[2].max(o.0[2]),
        ])
    }

    /// The smallest channel.
    pub fn min_channel(self) -> Real {
        self.0[0].min(self.0[1]).min(self.0[2])
    }

    /// The sum of the three channels.
    pub fn sum(self) -> Real {
        self.0[0] + self.0[1] + self.0[2]
    }

    /// The mean of the three channels.
    pub fn mean(self) -> Real {
        self.sum() / 3.0
    }

    /// Luminance with the Rec. 709 weights.
    pub fn luminance(self) -> Real {
        0.2126 * self.0[0] + 0.7152 * self.0[1] + 0.0722 * self.0[2]
    }

    /// Applies `f` to each channel.
    pub fn map(self, f: impl Fn(Real) -> Real) -> Self {
        Rgb([f(self.0[0]), f(self.0[1]), f(self.0[2])])
    }

    /// Combines two colours channel by channel with `f`.
    pub fn zip(self, other: Rgb, f: impl Fn(Real, Real) -> Real) -> Self {
        Rgb([
            f(self.0[0], other.0[0]),
            f(self.0[1], other.0[1]),
            f(self.0[2], other.0[2]),
        ])
    }

    /// True when every channel is finite.
    pub fn is_finite(self) -> bool {
        self.0.iter().all(|c| c.is_finite())
    }

    /// True when every channel is zero.
    pub fn is_black(self) -> bool {
        self.0.iter().all(|&c| c == 0.0)
    }

    /// The squared Euclidean norm of the triple.
    pub fn norm_squared(self) -> Real {
        self.0[0] * self.0[0] + self.0[1] * self.0[1] + self.0[2] * self.0[2]
    }
}

impl Add for Rgb {
    type Output = Rgb;
    fn add(self, o: Rgb) -> Rgb {
        self.zip(o, |a, b| a + b)
    }
}

impl AddAssign for Rgb {
    fn add_assign(&mut self, o: Rgb) {
        *self = *self + o;
    }
}

impl Sub for Rgb {
    type Output = Rgb;
    fn sub(self, o: Rgb) -> Rgb {
        self.zip(o, |a, b| a - b)
    }
}

impl SubAssign for Rgb {
    fn sub_assign(&mut self, o: Rgb) {
        *self = *self - o;
    }
}

/// Channel-by-channel product (reflectance times radiosity).
impl Mul for Rgb {
    type Output = Rgb;
    fn mul(self, o: Rgb) -> Rgb {
        self.zip(o, |a, b| a * b)
    }
}

impl Mul<Real> for Rgb {
    type Output = Rgb;
    fn mul(self, s: Real) -> Rgb {
        self.map(|a| a * s)
    }
}

impl Mul<Rgb> for Real {
    type Output = Rgb;
    fn mul(self, c: Rgb) -> Rgb {
        c * self
    }
}

impl MulAssign<Real> for Rgb {
    fn mul_assign(&mut self, s: Real) {
        *self = *self * s;
    }
}

impl Div<Real> for Rgb {
    type Output = Rgb;
    fn div(self, s: Real) -> Rgb {
        self.map(|a| a / s)
    }
}

/// Channel-by-channel quotient.
impl Div for Rgb {
    type Output = Rgb;
    fn div(self, o: Rgb) -> Rgb {
        self.zip(o, |a, b| a / b)
    }
}

impl Index<usize> for Rgb {
    type Output = Real;
    fn index(&self, i: usize) -> &Real {
        &self.0[i]
    }
}

impl IndexMut<usize> for Rgb {
    fn index_mut(&mut self, i: usize) -> &mut Real {
        &mut self.0[i]
    }
}

/// π as a [`Real`].
pub const PI: Real = std::f64::consts::PI;

/// Relative difference |a − b| / max(|a|, |b|, floor), the measure tests and reports use.
pub fn relative_difference(a: Real, b: Real, floor: Real) -> Real {
    (a - b).abs() / a.abs().max(b.abs()).max(floor)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rgb_arithmetic_is_per_channel() {
        let a = Rgb::new(1.0, 2.0, 3.0);
        let b = Rgb::new(0.5, 0.25, 2.0);
        assert_eq!(a * b, Rgb::new(0.5, 0.5, 6.0));
        assert_eq!(a + b - b, a);
        assert_eq!((a * 2.0).sum(), 12.0);
        assert_eq!(a.max_channel(), 3.0);
    }

    #[test]
    fn rgb_serialises_as_array() {
        let json = serde_json::to_string(&Rgb::new(1.0, 0.5, 0.0)).unwrap();
        assert_eq!(json, "[1.0,0.5,0.0]");
    }
}
