//! Simultaneous untangling and smoothing (SUS) of tetrahedral meshes (Escobar, Rodríguez,
//! Montenegro, Montero, González-Yuste 2003): one regularised objective per free node that is
//! defined on all of R^3, so the same Newton sweeps untangle an inverted mesh and smooth a
//! valid one.
//!
//! - [`objective`]: the regularised mean-ratio and condition-number node objectives, with
//!   analytic gradient and Hessian.
//! - [`local`]: safeguarded Newton minimisation of one node.
//! - [`submesh`]: node -> tetrahedra incidence (the local submeshes N(x)).
//! - [`colouring`]: independent sets, so a sweep runs in parallel and its result does not
//!   depend on the thread count.
//! - [`chart`]: boundary nodes that slide on the surface through a 2-D parameter.
//! - [`sweep`]: the driver (delta rule, stopping rules, cap).

pub mod chart;
pub mod colouring;
pub mod local;
pub mod objective;
pub mod submesh;
pub mod sweep;

#[cfg(test)]
mod tests;

pub use chart::{BoundaryChart, RadialCubeChart};
pub use objective::Metric;
pub use sweep::{untangle_and_smooth, BoundaryMode, StopReason, SusOptions, SusOutcome, SweepRecord};
