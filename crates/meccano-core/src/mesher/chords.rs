//! The chord layer: no tetrahedron may keep four boundary vertices and no
//! interior face may have three. Once mapped onto the surface such elements are slivers or
//! inverted and no inner-node move repairs them (notes/untangling-experiments.md).
//!
//! Construction, on the final leaf mesh of the forest and before the mapping:
//!   1. split every chord, an edge joining two boundary nodes that is not an edge of a boundary
//!      face, at its midpoint (all tetrahedra around it are halved; the midpoint is an inner
//!      node of the convex meccano, so no new chord appears);
//!   2. split every interior face whose three vertices are boundary nodes at its centroid
//!      (each of its two tetrahedra becomes three); repeated until none is left.
//! Afterwards no tetrahedron has four boundary vertices: one of its faces would be interior
//! with three.
//!
//! The layer is kept apart from the forest, so the forest can still be refined and coarsened:
//! the layer is a pure function of the leaf mesh. After any change of the forest, extract the
//! leaf mesh again and call [`chord_layer`] on it. `leaf_of_tet` maps every layer tetrahedron
//! back to its forest leaf, so marks set on the output mesh (e.g. by an error estimator) become
//! marks on leaves.

use crate::geometry::tet_mesh::boundary_faces;
use crate::geometry::Point3;
use std::collections::{BTreeMap, HashMap};

/// One split of the layer, in the order applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Split {
    /// Chord (a, b) split at its midpoint `node`.
    Edge { ends: [u32; 2], node: u32 },
    /// Interior face split at its centroid `node`.
    Face { corners: [u32; 3], node: u32 },
}

#[derive(Debug, Clone, PartialEq)]
pub struct ChordLayer {
    /// #P' by 3: the input points, then the new nodes (midpoints / centroids).
    pub points: Vec<Point3>,
    /// #T' by 4 positively oriented tetrahedra (if the input's were).
    pub tets: Vec<[u32; 4]>,
    /// #T': the input tetrahedron each output tetrahedron lies in.
    pub leaf_of_tet: Vec<u32>,
    pub splits: Vec<Split>,
}

const EDGES: [(usize, usize); 6] = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];

fn key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

/// The chord layer of a conforming tetrahedral mesh.
///
/// Inputs: points #P by 3 (meccano coordinates), tets #T by 4.
/// Output: the refined mesh, its map to the input tetrahedra and the list of splits.
pub fn chord_layer(points: &[Point3], tets: &[[u32; 4]]) -> ChordLayer {
    chord_layer_with_boundary(points, tets, &boundary_faces(tets))
}

/// [`chord_layer`] given the mesh's boundary faces (`bfaces`, any order and orientation): a
/// caller that knows them (the forest, from its face neighbours) saves the face matching over the
/// whole mesh, most of the layer's time on a large mesh.
pub fn chord_layer_with_boundary(points: &[Point3], tets: &[[u32; 4]], bfaces: &[[u32; 3]]) -> ChordLayer {
    let mut pts = points.to_vec();
    let mut tets = tets.to_vec();
    let mut leaf: Vec<u32> = (0..tets.len() as u32).collect();
    let mut splits = Vec::new();
    let mut on_boundary = vec![false; pts.len()];
    bfaces.iter().flatten().for_each(|&v| on_boundary[v as usize] = true);
    let mut boundary_edges = std::collections::HashSet::new();
    for f in bfaces {
        for (i, j) in [(0, 1), (1, 2), (2, 0)] {
            boundary_edges.insert(key(f[i], f[j]));
        }
    }
    // Chords and the tetrahedra around each (ordered map: splits in a fixed order).
    let mut chords: BTreeMap<(u32, u32), Vec<u32>> = BTreeMap::new();
    for (t, tet) in tets.iter().enumerate() {
        for (i, j) in EDGES {
            let (a, b) = (tet[i], tet[j]);
            if on_boundary[a as usize] && on_boundary[b as usize] && !boundary_edges.contains(&key(a, b)) {
                chords.entry(key(a, b)).or_default().push(t as u32);
            }
        }
    }
    while let Some((&(a, b), _)) = chords.iter().next() {
        let around = chords.remove(&(a, b)).unwrap_or_default();
        let m = pts.len() as u32;
        let (pa, pb) = (pts[a as usize], pts[b as usize]);
        pts.push([0, 1, 2].map(|k| 0.5 * (pa[k] + pb[k])));
        on_boundary.push(false);
        splits.push(Split::Edge { ends: [a, b], node: m });
        for t in around {
            let old = tets[t as usize];
            let child_a = old.map(|v| if v == a { m } else { v }); // keeps b
            let child_b = old.map(|v| if v == b { m } else { v }); // keeps a
            let t2 = tets.len() as u32;
            tets[t as usize] = child_a;
            tets.push(child_b);
            leaf.push(leaf[t as usize]);
            // Other chords of the old tetrahedron now lie in one child or in both.
            for (i, j) in EDGES {
                let e = key(old[i], old[j]);
                if e == (a, b) {
                    continue;
                }
                if let Some(list) = chords.get_mut(&e) {
                    let has_a = e.0 == a || e.1 == a;
                    let has_b = e.0 == b || e.1 == b;
                    if has_a {
                        // Only child_b keeps vertex a.
                        list.iter_mut().filter(|x| **x == t).for_each(|x| *x = t2);
                    } else if !has_b {
                        list.push(t2);
                    }
                }
            }
        }
    }
    // Interior faces with three boundary vertices, split at their centroid until none is left.
    loop {
        let mut faces: HashMap<[u32; 3], Vec<(u32, usize)>> = HashMap::new();
        for (t, tet) in tets.iter().enumerate() {
            if tet.iter().filter(|&&v| on_boundary[v as usize]).count() < 3 {
                continue;
            }
            for opp in 0..4 {
                let mut f = [0u32; 3];
                let mut k = 0;
                for (i, &v) in tet.iter().enumerate() {
                    if i != opp {
                        f[k] = v;
                        k += 1;
                    }
                }
                if f.iter().all(|&v| on_boundary[v as usize]) {
                    f.sort_unstable();
                    faces.entry(f).or_default().push((t as u32, opp));
                }
            }
        }
        let mut interior: Vec<([u32; 3], Vec<(u32, usize)>)> = faces.into_iter().filter(|(_, v)| v.len() == 2).collect();
        if interior.is_empty() {
            break;
        }
        interior.sort_unstable();
        // Split faces whose tetrahedra are untouched in this pass; the rest wait for the next.
        let mut touched = vec![false; tets.len()];
        for (f, owners) in interior {
            if owners.iter().any(|&(t, _)| touched[t as usize]) {
                continue;
            }
            let m = pts.len() as u32;
            let c = [0, 1, 2].map(|k| f.iter().map(|&v| pts[v as usize][k]).sum::<f64>() / 3.0);
            pts.push(c);
            on_boundary.push(false);
            splits.push(Split::Face { corners: f, node: m });
            for (t, opp) in owners {
                touched[t as usize] = true;
                let old = tets[t as usize];
                let mut first = true;
                for i in (0..4).filter(|&i| i != opp) {
                    let mut child = old;
                    child[i] = m;
                    if first {
                        tets[t as usize] = child;
                        first = false;
                    } else {
                        tets.push(child);
                        leaf.push(leaf[t as usize]);
                        touched.push(true);
                    }
                }
            }
        }
    }
    ChordLayer { points: pts, tets, leaf_of_tet: leaf, splits }
}

/// Counts of the elements the layer must remove: (tetrahedra with four boundary vertices,
/// interior faces with three boundary vertices).
pub fn all_boundary_counts(n_points: usize, tets: &[[u32; 4]]) -> (usize, usize) {
    let mut on_boundary = vec![false; n_points];
    boundary_faces(tets).iter().flatten().for_each(|&v| on_boundary[v as usize] = true);
    let four = tets.iter().filter(|t| t.iter().all(|&v| on_boundary[v as usize])).count();
    let mut faces: HashMap<[u32; 3], usize> = HashMap::new();
    for t in tets {
        for opp in 0..4 {
            let mut f: Vec<u32> = (0..4).filter(|&i| i != opp).map(|i| t[i]).collect();
            if f.iter().all(|&v| on_boundary[v as usize]) {
                f.sort_unstable();
                *faces.entry([f[0], f[1], f[2]]).or_default() += 1;
            }
        }
    }
    (four, faces.values().filter(|&&c| c == 2).count())
}
