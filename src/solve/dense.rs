//! The dense radiosity system (I − ρF) B = E over n elements (Goral, Torrance,
//! Greenberg & Battaile 1984): what the classical solvers iterate on, and the
//! residual and energy measures every one of them reports.

use crate::math::{Real, Rgb};
use rayon::prelude::*;

/// A dense system B = E + ρ·F·B: F as a flat row-major n × n matrix of form
/// factors F_ij (the fraction of i's energy that reaches j), ρ and E per element,
/// and the element areas (for power, reciprocity and progressive shooting).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DenseSystem {
    /// The number of elements n.
    pub n: usize,
    /// F_ij at `f[i * n + j]`.
    pub f: Vec<Real>,
    /// Reflectance ρ_i per element.
    pub reflectance: Vec<Rgb>,
    /// Emitted radiosity E_i per element, W·m⁻².
    pub emission: Vec<Rgb>,
    /// Area A_i per element.
    pub area: Vec<Real>,
}

/// A dense system whose parts disagree in size.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "dense system of {n} elements has {f} matrix entries (want n² = {n2}), {rho} reflectances, {e} emissions and {a} areas (want n each)"
)]
pub struct ShapeError {
    /// n.
    pub n: usize,
    /// n².
    pub n2: usize,
    /// Matrix entries given.
    pub f: usize,
    /// Reflectances given.
    pub rho: usize,
    /// Emissions given.
    pub e: usize,
    /// Areas given.
    pub a: usize,
}

impl DenseSystem {
    /// Checks that every part has the right size.
    pub fn check_shape(&self) -> Result<(), ShapeError> {
        let n = self.n;
        let n2 = n.saturating_mul(n);
        if self.f.len() == n2
            && self.reflectance.len() == n
            && self.emission.len() == n
            && self.area.len() == n
        {
            Ok(())
        } else {
            Err(ShapeError {
                n,
                n2,
                f: self.f.len(),
                rho: self.reflectance.len(),
                e: self.emission.len(),
                a: self.area.len(),
            })
        }
    }

    /// Row i of F.
    #[inline]
    pub fn row(&self, i: usize) -> &[Real] {
        &self.f[i * self.n..(i + 1) * self.n]
    }

    /// The gathered irradiance H_i = Σ_j F_ij B_j (summed in index order).
    #[inline]
    pub fn gather(&self, i: usize, b: &[Rgb]) -> Rgb {
        let mut h = [0.0; 3];
        for (&fij, bj) in self.row(i).iter().zip(b) {
            h[0] += fij * bj.0[0];
            h[1] += fij * bj.0[1];
            h[2] += fij * bj.0[2];
        }
        Rgb(h)
    }

    /// H = F·B for every element, rows in parallel (each row summed in index
    /// order, so the bits do not depend on the thread count).
    pub fn gather_all(&self, b: &[Rgb]) -> Vec<Rgb> {
        (0..self.n)
            .into_par_iter()
            .map(|i| self.gather(i, b))
            .collect()
    }

    /// ‖E‖₂ over all elements and channels.
    pub fn emission_norm(&self) -> Real {
        self.emission
            .iter()
            .map(|e| e.norm_squared())
            .sum::<Real>()
            .sqrt()
    }

    /// The relative residual ‖E + ρFB − B‖₂ / ‖E‖₂ over all elements and
    /// channels (the absolute norm when E = 0).
    pub fn residual(&self, b: &[Rgb]) -> Real {
        let r: Vec<Real> = (0..self.n)
            .into_par_iter()
            .map(|i| {
                let r = self.emission[i] + self.reflectance[i] * self.gather(i, b) - b[i];
                r.norm_squared()
            })
            .collect();
        let norm = r.iter().sum::<Real>().sqrt();
        let e = self.emission_norm();
        if e > 0.0 { norm / e } else { norm }
    }

    /// Scales each row of F to sum to 1 (rows summing to 0 are left alone):
    /// closure, Σ_j F_ij = 1, for closed scenes whose kernel misses a little.
    pub fn normalise_rows(&mut self) {
        let n = self.n;
        self.f.par_chunks_mut(n.max(1)).for_each(|row| {
            let s: Real = row.iter().sum();
            if s > 0.0 {
                let inv = 1.0 / s;
                row.iter_mut().for_each(|f| *f *= inv);
            }
        });
    }

    /// The number of non-zero entries of F.
    pub fn nonzeros(&self) -> usize {
        self.f.iter().filter(|&&f| f != 0.0).count()
    }
}
