//! How much of i's light reaches j? Form-factor kernels behind one front door:
//! the exact contour integral, area quadrature, the disk approximation, the
//! hemicube and ray-cast visibility.

pub mod analytic;
pub mod disk;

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
