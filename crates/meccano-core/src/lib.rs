//! meccano-core: the engine of the meccano method (Cascón, Rodríguez, Escobar, Montenegro).
//!
//! A closed surface triangulation and a tolerance go in; an adaptive, nested tetrahedral mesh of
//! the solid and a volume parameterization onto the meccano (a cube, or a polycube) come out.
//! One module per stage of the pipeline:
//!
//! - [`geometry`]: exact predicates and the paper's quality metrics (q1, q2, q3).
//! - [`param`]: the one-to-one map of a genus-0 surface onto the cube boundary, and Pi.
//! - [`error`]: the typed errors every stage returns instead of panicking.
//!
//! Indices are `u32` in storage, coordinates `f64`; every tetrahedron we output is positively
//! oriented (det [x1-x0, x2-x0, x3-x0] > 0).

pub mod error;
pub mod geometry;
pub mod param;

pub use error::{MeccanoError, Result};
