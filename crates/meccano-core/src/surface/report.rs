//! The structured result of surface intake: what was repaired, what was measured, and every
//! defect with the indices and positions a user needs to find it.

use crate::geometry::Point3;

/// The classes of defect that make a surface unusable for the meccano method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DefectKind {
    /// No vertices or no faces.
    Empty,
    /// A coordinate is NaN or infinite.
    NonFinite,
    /// A face refers to a vertex that does not exist.
    IndexOutOfRange,
    /// A triangle with three distinct but exactly collinear vertices (zero area).
    Degenerate,
    /// An edge shared by more than two triangles.
    NonManifoldEdge,
    /// A vertex whose triangles form more than one fan (e.g. two cones touching at a tip).
    NonManifoldVertex,
    /// A loop of edges that belong to one triangle only: a hole.
    Boundary,
    /// No orientation of the triangles is consistent across every edge (Moebius-like).
    NonOrientable,
    /// More than one connected piece.
    Components,
    /// Two triangles that cross or touch other than along a shared edge or vertex.
    SelfIntersection,
    /// A requested repair (hole filling) could not be carried out.
    RepairFailed,
}

impl DefectKind {
    /// A stable lower-case name (used in JSON and by the Python exception classes).
    pub fn name(self) -> &'static str {
        match self {
            DefectKind::Empty => "empty",
            DefectKind::NonFinite => "non_finite",
            DefectKind::IndexOutOfRange => "index_out_of_range",
            DefectKind::Degenerate => "degenerate_triangle",
            DefectKind::NonManifoldEdge => "non_manifold_edge",
            DefectKind::NonManifoldVertex => "non_manifold_vertex",
            DefectKind::Boundary => "boundary_loop",
            DefectKind::NonOrientable => "non_orientable",
            DefectKind::Components => "components",
            DefectKind::SelfIntersection => "self_intersection",
            DefectKind::RepairFailed => "repair_failed",
        }
    }
}

/// One defect. `vertices` and `faces` are indices in the numbering named by
/// [`SurfaceReport::indices`]; `positions` are the coordinates of `vertices`, in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Defect {
    pub kind: DefectKind,
    pub message: String,
    pub vertices: Vec<u32>,
    pub faces: Vec<u32>,
    pub positions: Vec<Point3>,
}

/// Which numbering the indices in a report refer to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IndexSpace {
    /// 0-based indices of the vertices and triangles as given (read from the file).
    Input,
    /// 0-based indices of the returned surface (e.g. after hole filling).
    Output,
}

/// What the cleaning step changed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Cleaning {
    /// Absolute merge distance used (relative tolerance times the bounding-box diagonal).
    pub merge_distance: f64,
    /// Vertices removed because they coincided (within `merge_distance`) with another.
    pub merged_vertices: usize,
    /// Vertices no triangle referred to.
    pub unreferenced_vertices: usize,
    /// Triangles with a repeated vertex (in the input or after merging), dropped.
    pub collapsed_faces: usize,
    /// Triangles on the same three vertices as an earlier one, dropped.
    pub duplicate_faces: usize,
}

/// A boundary loop (hole): its vertices in order and its number of edges.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundaryLoop {
    pub vertices: Vec<u32>,
    pub perimeter: f64,
}

/// A hole closed by [`super::fill_holes`].
#[derive(Debug, Clone, PartialEq)]
pub struct FilledHole {
    pub boundary_edges: usize,
    pub new_vertices: usize,
    pub new_faces: usize,
}

/// Everything intake found out about a surface. Valid for the meccano method iff `defects` is
/// empty: closed, manifold, orientable, one component, no self-intersection (any genus).
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceReport {
    pub indices: IndexSpace,
    pub input_vertices: usize,
    pub input_faces: usize,
    pub cleaning: Cleaning,
    /// Sizes after cleaning (and hole filling, if done).
    pub vertices: usize,
    pub faces: usize,
    pub edges: usize,
    pub euler_characteristic: i64,
    pub components: usize,
    pub boundary_loops: Vec<BoundaryLoop>,
    pub boundary_edges: usize,
    pub non_manifold_edges: usize,
    pub non_manifold_vertices: usize,
    pub orientable: bool,
    /// Sum of the components' genera; None where genus is undefined (non-manifold or
    /// non-orientable surfaces).
    pub genus: Option<u64>,
    /// Faces whose vertex order was reversed (to make orientation consistent and outward).
    pub flipped_faces: usize,
    pub signed_volume: f64,
    /// Number of self-intersecting pairs; None when the test was skipped.
    pub self_intersections: Option<usize>,
    pub filled_holes: Vec<FilledHole>,
    pub defects: Vec<Defect>,
}

impl SurfaceReport {
    /// An empty report for an input of the given size.
    pub fn new(indices: IndexSpace, input_vertices: usize, input_faces: usize) -> SurfaceReport {
        SurfaceReport {
            indices,
            input_vertices,
            input_faces,
            cleaning: Cleaning::default(),
            vertices: 0,
            faces: 0,
            edges: 0,
            euler_characteristic: 0,
            components: 0,
            boundary_loops: Vec::new(),
            boundary_edges: 0,
            non_manifold_edges: 0,
            non_manifold_vertices: 0,
            orientable: true,
            genus: None,
            flipped_faces: 0,
            signed_volume: 0.0,
            self_intersections: None,
            filled_holes: Vec::new(),
            defects: Vec::new(),
        }
    }

    /// Closed, manifold, orientable, connected, free of self-intersections: a solid meccano
    /// meshes (of genus 0 on the cube, of any genus on a polycube).
    pub fn is_valid(&self) -> bool {
        self.defects.is_empty()
    }

    /// Number of defects of one kind.
    pub fn count(&self, kind: DefectKind) -> usize {
        self.defects.iter().filter(|d| d.kind == kind).count()
    }
}

/// Formats a point for messages.
pub fn fmt_point(p: Point3) -> String {
    format!("({}, {}, {})", p[0], p[1], p[2])
}
