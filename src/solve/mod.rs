//! How do we reach B? Iterative and direct solvers for the radiosity equation
//! B = E + ρ·F·B, with stopping rules and a convergence history.

pub mod report;

pub use report::{IterationRecord, Seconds, SolveReport, Stats, StopRule};
