//! # radiosity
//!
//! A research framework for hierarchical radiosity. The pipeline, one way:
//!
//! 1. [`scene`]: presets (the Cornell box, a furnace cube, plates, an office) or OBJ + MTL, validated;
//! 2. [`geometry`]: planar polygons, a BVH with visibility queries, seeded sampling;
//! 3. [`form_factor`]: exact, quadrature, disk and hemicube kernels, ray-cast visibility;
//! 4. [`solve`]: B = E + ρ·F·B by Jacobi, Gauss-Seidel, SOR, a direct solve or
//!    progressive refinement, over uniform elements or a hierarchy;
//! 5. [`solution`] → meshing, rendering and export; experiments compare methods.
//!
//! ```
//! use radiosity::scene::presets;
//! let scene = presets::cornell();
//! assert_eq!(scene.surfaces.len(), 16);
//! assert!(scene.emitted_power().r() > 0.0);
//! ```

#![warn(missing_docs)]

pub mod classic;
pub mod experiment;
pub mod form_factor;
pub mod geometry;
pub mod hierarchy;
pub mod io;
pub mod live;
pub mod math;
pub mod mesh;
pub mod output;
pub mod params;
pub mod progress;
pub mod render;
pub mod scene;
pub mod solution;
pub mod solve;
