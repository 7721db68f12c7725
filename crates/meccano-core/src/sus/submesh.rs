//! Local submeshes N(x): for every node, the tetrahedra that contain it, each stored as its
//! other three vertices in an orientation-keeping order (see `objective::opposite_even`).

use super::objective::opposite_even;
use crate::error::{MeccanoError, Result};
use crate::geometry::{norm, sub, Point3};

/// Compressed node -> tetrahedra incidence (#P + 1 offsets, then entries).
#[derive(Debug, Clone, PartialEq)]
pub struct Submeshes {
    offsets: Vec<usize>,
    /// Other three vertices of each incident tetrahedron.
    opposite: Vec<[u32; 3]>,
    /// Index of each incident tetrahedron.
    tet: Vec<u32>,
}

impl Submeshes {
    /// Build the incidence of `tets` (#T by 4) over `n_points` nodes.
    /// Errors on an index out of range or a tetrahedron that repeats a vertex (it would be flat
    /// whatever the node positions, so no optimisation could repair it).
    pub fn new(n_points: usize, tets: &[[u32; 4]]) -> Result<Submeshes> {
        let mut count = vec![0usize; n_points + 1];
        for (e, t) in tets.iter().enumerate() {
            for (k, &v) in t.iter().enumerate() {
                if v as usize >= n_points {
                    return Err(MeccanoError::IndexOutOfRange { what: "tetrahedron", element: e, vertex: v as u64, n_vertices: n_points });
                }
                if t[..k].contains(&v) {
                    return Err(MeccanoError::InvalidInput(format!("tetrahedron {e} uses vertex {v} twice")));
                }
                count[v as usize + 1] += 1;
            }
        }
        for i in 0..n_points {
            count[i + 1] += count[i];
        }
        let offsets = count.clone();
        let mut fill = count;
        let mut opposite = vec![[0u32; 3]; offsets[n_points]];
        let mut tet = vec![0u32; offsets[n_points]];
        for (e, t) in tets.iter().enumerate() {
            for (k, &v) in t.iter().enumerate() {
                let slot = fill[v as usize];
                fill[v as usize] += 1;
                opposite[slot] = opposite_even(t, k);
                tet[slot] = e as u32;
            }
        }
        Ok(Submeshes { offsets, opposite, tet })
    }

    /// The other three vertices of each tetrahedron around `node`.
    #[inline]
    pub fn opposite(&self, node: u32) -> &[[u32; 3]] {
        &self.opposite[self.offsets[node as usize]..self.offsets[node as usize + 1]]
    }

    /// The tetrahedra around `node`.
    #[inline]
    pub fn tets(&self, node: u32) -> &[u32] {
        &self.tet[self.offsets[node as usize]..self.offsets[node as usize + 1]]
    }

    /// Mean length of the edges from `node` to its neighbours (each edge counted once per
    /// tetrahedron, which weights edges by how many tetrahedra share them).
    pub fn mean_edge_length(&self, node: u32, points: &[Point3]) -> f64 {
        let o = self.opposite(node);
        if o.is_empty() {
            return 0.0;
        }
        let x = points[node as usize];
        let s: f64 = o.iter().flatten().map(|&v| norm(sub(points[v as usize], x))).sum();
        s / (3 * o.len()) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn incidence_and_errors() {
        let tets = [[0, 1, 2, 3], [1, 2, 3, 4]];
        let s = Submeshes::new(5, &tets).unwrap();
        assert_eq!(s.tets(1), &[0, 1]);
        assert_eq!(s.tets(0), &[0]);
        assert_eq!(s.tets(4), &[1]);
        assert!(matches!(Submeshes::new(4, &tets), Err(MeccanoError::IndexOutOfRange { element: 1, vertex: 4, .. })));
        assert!(matches!(Submeshes::new(5, &[[0, 1, 1, 2]]), Err(MeccanoError::InvalidInput(_))));
    }
}
