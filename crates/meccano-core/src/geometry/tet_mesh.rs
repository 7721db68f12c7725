//! A tetrahedral mesh as plain arrays, its validation, and its boundary.

use super::quality::{mesh_quality, summarize, QualitySummary};
use super::Point3;
use crate::error::{MeccanoError, Result};
use rayon::prelude::*;

/// Points (#P) and tetrahedra (#T by 4, indices into points).
#[derive(Debug, Clone, PartialEq)]
pub struct TetMesh {
    pub points: Vec<Point3>,
    pub tets: Vec<[u32; 4]>,
}

impl TetMesh {
    /// Checks that every index is in range and every coordinate finite.
    pub fn new(points: Vec<Point3>, tets: Vec<[u32; 4]>) -> Result<TetMesh> {
        if let Some((v, p)) = points.iter().enumerate().find(|(_, p)| !p.iter().all(|c| c.is_finite())) {
            return Err(MeccanoError::NonFiniteCoordinate { vertex: v, x: p[0], y: p[1], z: p[2] });
        }
        let n = points.len();
        if let Some((e, t)) = tets.iter().enumerate().find(|(_, t)| t.iter().any(|&i| i as usize >= n)) {
            let vertex = *t.iter().find(|&&i| i as usize >= n).unwrap() as u64;
            return Err(MeccanoError::IndexOutOfRange { what: "tetrahedron", element: e, vertex, n_vertices: n });
        }
        Ok(TetMesh { points, tets })
    }

    /// Boundary faces: the faces that belong to exactly one tetrahedron, oriented outward
    /// for positively oriented tetrahedra. Sorted, so the result is deterministic.
    pub fn boundary_faces(&self) -> Vec<[u32; 3]> {
        boundary_faces(&self.tets)
    }

    /// Number of distinct vertices on the boundary faces.
    pub fn boundary_node_count(&self) -> usize {
        let mut on = vec![false; self.points.len()];
        for f in self.boundary_faces() {
            for v in f {
                on[v as usize] = true;
            }
        }
        on.iter().filter(|&&b| b).count()
    }

    /// Whether more than half the elements are negatively oriented (some generators, e.g.
    /// NETGEN, list tetrahedra that way).
    pub fn mostly_negative(&self) -> bool {
        let neg = self
            .tets
            .par_iter()
            .filter(|t| {
                let p = t.map(|i| self.points[i as usize]);
                super::predicates::orient3d(p[0], p[1], p[2], p[3]) == std::cmp::Ordering::Less
            })
            .count();
        2 * neg > self.tets.len()
    }

    /// Swap two vertices of every element, reversing all orientations.
    pub fn flip_orientation(&mut self) {
        self.tets.par_iter_mut().for_each(|t| t.swap(1, 2));
    }
}

/// Faces of a tetrahedron (v0..v3), outward for positive orientation.
pub const TET_FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// Faces that appear in exactly one tetrahedron (a face in three or more is also reported
/// once per extra occurrence; conforming meshes have none).
pub fn boundary_faces(tets: &[[u32; 4]]) -> Vec<[u32; 3]> {
    let mut faces: Vec<([u32; 3], [u32; 3])> = tets
        .par_iter()
        .flat_map_iter(|t| {
            TET_FACES.iter().map(move |f| {
                let o = [t[f[0]], t[f[1]], t[f[2]]];
                let mut k = o;
                k.sort_unstable();
                (k, o)
            })
        })
        .collect();
    faces.par_sort_unstable();
    let mut out = Vec::new();
    let mut i = 0;
    while i < faces.len() {
        let mut j = i + 1;
        while j < faces.len() && faces[j].0 == faces[i].0 {
            j += 1;
        }
        if j - i == 1 {
            out.push(faces[i].1);
        }
        i = j;
    }
    out
}

/// The paper's Table 1 for a mesh: sizes and quality statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshReport {
    pub nodes: usize,
    pub tets: usize,
    pub boundary_nodes: usize,
    pub boundary_faces: usize,
    pub orientation_flipped: bool,
    pub quality: QualitySummary,
}

/// Measure a mesh. With `auto_orient`, a mesh whose elements are mostly negative is flipped
/// first (and the report says so); inverted then means "against the majority".
pub fn mesh_report(mesh: &TetMesh, auto_orient: bool) -> MeshReport {
    let flipped = auto_orient && mesh.mostly_negative();
    let owned;
    let m = if flipped {
        let mut c = mesh.clone();
        c.flip_orientation();
        owned = c;
        &owned
    } else {
        mesh
    };
    let (q, inv) = mesh_quality(&m.points, &m.tets);
    let bf = boundary_faces(&m.tets);
    let mut on = vec![false; m.points.len()];
    bf.iter().flatten().for_each(|&v| on[v as usize] = true);
    MeshReport {
        nodes: m.points.len(),
        tets: m.tets.len(),
        boundary_nodes: on.iter().filter(|&&b| b).count(),
        boundary_faces: bf.len(),
        orientation_flipped: flipped,
        quality: summarize(&q, &inv),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 6 Kuhn tetrahedra of the unit cube, all sharing the diagonal (0,0,0)-(1,1,1).
    fn kuhn_cube() -> TetMesh {
        let pts: Vec<Point3> = (0..8).map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64]).collect();
        let tets = vec![[0, 1, 3, 7], [0, 3, 2, 7], [0, 2, 6, 7], [0, 6, 4, 7], [0, 4, 5, 7], [0, 5, 1, 7]];
        TetMesh::new(pts, tets).unwrap()
    }

    #[test]
    fn kuhn_cube_boundary_and_quality() {
        let m = kuhn_cube();
        let r = mesh_report(&m, false);
        assert_eq!(r.quality.inverted, 0);
        assert_eq!(r.boundary_faces, 12);
        assert_eq!(r.boundary_nodes, 8);
        assert!((r.quality.q1.min - 0.755_953).abs() < 1e-6);
    }

    #[test]
    fn negative_mesh_is_flipped_when_asked() {
        let mut m = kuhn_cube();
        m.flip_orientation();
        assert_eq!(mesh_report(&m, false).quality.inverted, 6);
        let r = mesh_report(&m, true);
        assert!(r.orientation_flipped);
        assert_eq!(r.quality.inverted, 0);
    }

    #[test]
    fn bad_indices_and_coordinates_are_typed_errors() {
        let e = TetMesh::new(vec![[0.0; 3]; 3], vec![[0, 1, 2, 3]]).unwrap_err();
        assert!(matches!(e, MeccanoError::IndexOutOfRange { element: 0, vertex: 3, .. }));
        let e = TetMesh::new(vec![[0.0, f64::NAN, 0.0]], vec![]).unwrap_err();
        assert!(matches!(e, MeccanoError::NonFiniteCoordinate { vertex: 0, .. }));
    }
}
