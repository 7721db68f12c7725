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

/// Faces that appear in exactly one tetrahedron, as oriented in it (outward for a positive
/// element), ordered by their sorted vertex triple so the result is deterministic. A face in
/// three or more elements (a non-conforming mesh) is not reported.
///
/// Faces are bucketed by their smallest vertex (a counting sort) and matched inside each
/// bucket; that is linear in the mesh size apart from the tiny per-vertex sorts.
pub fn boundary_faces(tets: &[[u32; 4]]) -> Vec<[u32; 3]> {
    let n_vertices = tets.iter().flatten().max().map_or(0, |&m| m as usize + 1);
    let sorted_face = |t: &[u32; 4], f: &[usize; 3]| {
        let mut k = [t[f[0]], t[f[1]], t[f[2]]];
        k.sort_unstable();
        k
    };
    let mut start = vec![0u32; n_vertices + 1];
    for t in tets {
        for f in &TET_FACES {
            start[sorted_face(t, f)[0] as usize + 1] += 1;
        }
    }
    for v in 0..n_vertices {
        start[v + 1] += start[v];
    }
    // (second vertex, third vertex, face id = 4 * tet + local face), grouped by first vertex.
    let mut fill = start.clone();
    let mut bucket = vec![(0u32, 0u32, 0u32); 4 * tets.len()];
    for (ti, t) in tets.iter().enumerate() {
        for (fi, f) in TET_FACES.iter().enumerate() {
            let k = sorted_face(t, f);
            let slot = &mut fill[k[0] as usize];
            bucket[*slot as usize] = (k[1], k[2], (4 * ti + fi) as u32);
            *slot += 1;
        }
    }
    let mut chunks: Vec<&mut [(u32, u32, u32)]> = Vec::with_capacity(n_vertices);
    let mut rest = bucket.as_mut_slice();
    for v in 0..n_vertices {
        let (head, tail) = rest.split_at_mut((start[v + 1] - start[v]) as usize);
        chunks.push(head);
        rest = tail;
    }
    chunks
        .into_par_iter()
        .flat_map_iter(|b| {
            b.sort_unstable();
            let mut out = Vec::new();
            let mut i = 0;
            while i < b.len() {
                let mut j = i + 1;
                while j < b.len() && (b[j].0, b[j].1) == (b[i].0, b[i].1) {
                    j += 1;
                }
                if j - i == 1 {
                    let id = b[i].2 as usize;
                    let (t, f) = (&tets[id / 4], &TET_FACES[id % 4]);
                    out.push([t[f[0]], t[f[1]], t[f[2]]]);
                }
                i = j;
            }
            out.into_iter()
        })
        .collect()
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
    let (mut q, mut inv) = mesh_quality(&mesh.points, &mesh.tets);
    let n_inv = inv.iter().filter(|&&b| b).count();
    // Only a mesh that is mostly inverted can be mostly negative; check it then, and only then.
    let flipped = auto_orient && 2 * n_inv > mesh.tets.len() && mesh.mostly_negative();
    if flipped {
        let mut c = mesh.clone();
        c.flip_orientation();
        (q, inv) = mesh_quality(&c.points, &c.tets);
    }
    let bf = boundary_faces(&mesh.tets);
    let mut on = vec![false; mesh.points.len()];
    bf.iter().flatten().for_each(|&v| on[v as usize] = true);
    MeshReport {
        nodes: mesh.points.len(),
        tets: mesh.tets.len(),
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

    fn kuhn_grid(n: u32) -> Vec<[u32; 4]> {
        let cube = kuhn_cube().tets;
        let id = |i: u32, j: u32, k: u32| (i * (n + 1) + j) * (n + 1) + k;
        let mut tets = Vec::new();
        for (i, j, k) in (0..n).flat_map(|i| (0..n).flat_map(move |j| (0..n).map(move |k| (i, j, k)))) {
            let corner = |c: u32| id(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
            tets.extend(cube.iter().map(|t| t.map(corner)));
        }
        tets
    }

    proptest::proptest! {
        #[test]
        fn boundary_faces_match_naive_count(keep in proptest::collection::vec(proptest::bool::weighted(0.7), 162)) {
            let tets: Vec<[u32; 4]> = kuhn_grid(3).into_iter().zip(&keep).filter(|(_, &k)| k).map(|(t, _)| t).collect();
            let mut count = std::collections::HashMap::new();
            for t in &tets {
                for f in &TET_FACES {
                    let mut k = [t[f[0]], t[f[1]], t[f[2]]];
                    k.sort_unstable();
                    *count.entry(k).or_insert(0) += 1;
                }
            }
            let mut naive: Vec<[u32; 3]> = count.into_iter().filter(|(_, c)| *c == 1).map(|(k, _)| k).collect();
            naive.sort_unstable();
            let fast = boundary_faces(&tets);
            let mut keys: Vec<[u32; 3]> = fast.iter().map(|f| { let mut k = *f; k.sort_unstable(); k }).collect();
            proptest::prop_assert!(keys.windows(2).all(|w| w[0] < w[1]), "sorted and unique");
            keys.sort_unstable();
            proptest::prop_assert_eq!(keys, naive);
        }
    }

    #[test]
    fn grid_boundary_faces_point_outward() {
        let tets = kuhn_grid(3);
        let pts: Vec<Point3> = (0..64u32).map(|v| [(v / 16) as f64, ((v / 4) % 4) as f64, (v % 4) as f64]).collect();
        let faces = boundary_faces(&tets);
        assert_eq!(faces.len(), 108);
        for f in faces {
            let [a, b, c] = f.map(|v| pts[v as usize]);
            let n = super::super::cross(super::super::sub(b, a), super::super::sub(c, a));
            let centre = [(a[0] + b[0] + c[0]) / 3.0 - 1.5, (a[1] + b[1] + c[1]) / 3.0 - 1.5, (a[2] + b[2] + c[2]) / 3.0 - 1.5];
            assert!(super::super::dot(n, centre) > 0.0, "face {f:?} points inward");
        }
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
