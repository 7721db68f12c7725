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

    /// The refinement built more elements than its budget allows before every boundary face met
    /// the tolerance ([`crate::mesher::pipeline::MeshOptions::max_leaves`]); no mesh is made.
    #[error("element budget exceeded: the refinement passed {budget} elements ({leaves} built) before every boundary face met the tolerance; give a larger budget or a larger tolerance")]
    ElementBudgetExceeded { budget: usize, leaves: usize },

    /// A polycube meccano (or a map onto it) that cannot be used; `defect` names what is wrong.
    #[error("polycube: {message}")]
    Polycube { defect: PolycubeDefect, message: String },
}

/// What is wrong with a polycube meccano or with a map of the surface onto its boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolycubeDefect {
    /// No cubes, a repeated cube or a coordinate out of range.
    BadCubes,
    /// Some cube cannot be reached from the first through shared faces.
    NotConnected,
    /// Two cubes touch only along an edge: the boundary is not a manifold there.
    EdgeContact,
    /// Cubes touch only at a vertex: the boundary is not a manifold there.
    VertexContact,
    /// The boundary has more than one piece (a cavity inside the polycube).
    Cavity,
    /// The polycube's genus differs from the surface's.
    Genus,
    /// The given map of the surface onto the polycube boundary is not one-to-one.
    MapNotOneToOne,
    /// No map was given and none could be built.
    NoMap,
}

impl PolycubeDefect {
    /// A stable name (the Python exception's `kind`).
    pub fn name(self) -> &'static str {
        match self {
            PolycubeDefect::BadCubes => "bad_cubes",
            PolycubeDefect::NotConnected => "not_connected",
            PolycubeDefect::EdgeContact => "edge_contact",
            PolycubeDefect::VertexContact => "vertex_contact",
            PolycubeDefect::Cavity => "cavity",
            PolycubeDefect::Genus => "genus",
            PolycubeDefect::MapNotOneToOne => "map_not_one_to_one",
            PolycubeDefect::NoMap => "no_map",
        }
    }
}

/// A polycube error with its defect and message.
pub fn polycube_error(defect: PolycubeDefect, message: impl Into<String>) -> MeccanoError {
    MeccanoError::Polycube { defect, message: message.into() }
}

pub type Result<T> = std::result::Result<T, MeccanoError>;
