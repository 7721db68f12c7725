//! Typed errors: each says what is wrong and where, so a user can act on it.

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum MeccanoError {
    /// An index array refers to a vertex that does not exist.
    #[error("{what} {element} refers to vertex {vertex}, but there are only {n_vertices} vertices")]
    IndexOutOfRange { what: &'static str, element: usize, vertex: u64, n_vertices: usize },

    /// An array has the wrong shape (e.g. a tetrahedron list that is not #T by 4).
    #[error("{what} must be {expected}, got {got}")]
    BadShape { what: &'static str, expected: String, got: String },

    /// A coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate ({x}, {y}, {z})")]
    NonFiniteCoordinate { vertex: usize, x: f64, y: f64, z: f64 },

    /// A file that cannot be parsed as the format it claims to be (`line` is 1-based).
    #[error("{path}: line {line}: {message}")]
    Parse { path: String, line: usize, message: String },

    /// Input that is well-formed but cannot be used for the requested operation.
    #[error("{0}")]
    InvalidInput(String),

    /// A point given to the inverse map Pi does not lie on the cube's boundary.
    #[error("point {index} is not on the cube boundary (distance {distance:.3e} in unit-cube coordinates)")]
    PointOffCube { index: usize, distance: f64 },

    /// The surface parameterization could not be made one-to-one.
    #[error("parameterization failed: {0}")]
    ParameterizationFailed(String),

    /// The mapped mesh could not be untangled; no mesh is returned rather than an invalid one.
    #[error("untangling failed: {inverted} of {tets} tetrahedra are still inverted ({why}); they sit where the mapped boundary folds over a thin feature or a sharp rim (seen at fine tolerances, e.g. on the ears of a scanned bust): a larger tolerance meshed every test surface")]
    UntanglingFailed { inverted: usize, tets: usize, why: String },
}

pub type Result<T> = std::result::Result<T, MeccanoError>;
