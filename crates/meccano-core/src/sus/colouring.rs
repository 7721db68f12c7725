//! Independent sets of moving nodes for parallel Gauss-Seidel sweeps.
//!
//! Two nodes may be optimised at the same time only if no tetrahedron contains both: then each
//! reads nothing the other writes. A greedy colouring in node order (deterministic, a few
//! milliseconds for 10^5 nodes) splits the moving nodes into such sets; a sweep visits the sets
//! one after another and the nodes of one set in parallel, so its result is the same whatever
//! the number of threads.

use super::submesh::Submeshes;

/// Colour classes of `moving` nodes (sorted ascending inside each class).
///
/// Inputs:
///   n_points  number of nodes (#P)
///   moving    the nodes that will be optimised, in the order they get colours
///   submesh   node -> tetrahedra incidence
/// Output: classes; no two nodes of one class share a tetrahedron.
pub fn independent_sets(n_points: usize, moving: &[u32], submesh: &Submeshes) -> Vec<Vec<u32>> {
    const NONE: u32 = u32::MAX;
    let mut colour = vec![NONE; n_points];
    // stamp[c] == v + 1 marks colour c as taken by a neighbour of v.
    let mut stamp: Vec<u32> = Vec::new();
    let mut classes: Vec<Vec<u32>> = Vec::new();
    for &v in moving {
        for o in submesh.opposite(v) {
            for &w in o {
                let c = colour[w as usize];
                if c != NONE {
                    stamp[c as usize] = v + 1;
                }
            }
        }
        let c = (0..stamp.len()).find(|&c| stamp[c] != v + 1).unwrap_or_else(|| {
            stamp.push(0);
            classes.push(Vec::new());
            stamp.len() - 1
        });
        colour[v as usize] = c as u32;
        classes[c].push(v);
    }
    for c in &mut classes {
        c.sort_unstable();
    }
    classes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_are_independent_and_cover_the_moving_nodes() {
        // A strip of tetrahedra sharing faces: 0123, 1234, 2345, ...
        let tets: Vec<[u32; 4]> = (0..20u32).map(|i| [i, i + 1, i + 2, i + 3]).collect();
        let s = Submeshes::new(23, &tets).unwrap();
        let moving: Vec<u32> = (0..23).filter(|v| v % 5 != 0).collect();
        let classes = independent_sets(23, &moving, &s);
        let mut all: Vec<u32> = classes.iter().flatten().copied().collect();
        all.sort_unstable();
        assert_eq!(all, moving);
        for c in &classes {
            for t in &tets {
                assert!(t.iter().filter(|v| c.contains(v)).count() <= 1, "class {c:?} shares {t:?}");
            }
        }
        // Nodes i..i+3 are pairwise adjacent, so at least 4 colours are needed.
        assert!(classes.len() >= 4);
    }
}
