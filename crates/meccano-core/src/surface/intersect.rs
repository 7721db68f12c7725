//! Self-intersecting triangle pairs, decided with exact orientation predicates.
//!
//! Two triangles of a surface may share a vertex or an edge; that contact is legitimate. A pair
//! is reported when the triangles have any other point in common (crossing, touching, or
//! overlapping when coplanar). Candidate pairs come from an R-tree of bounding boxes; the exact
//! tests run in parallel.

use crate::geometry::predicates::{orient2d, orient3d};
use crate::geometry::Point3;
use rayon::prelude::*;
use rstar::primitives::{GeomWithData, Rectangle};
use rstar::{RTree, RTreeObject, AABB};
use std::cmp::Ordering::{self, Equal, Greater, Less};

/// Pairs (i, j), i < j, of faces of F (#F by 3 over V) that intersect other than in shared
/// vertices or a shared edge. Faces with `skip[i]` (e.g. degenerate ones) are left out.
/// Output: sorted pairs.
pub fn self_intersections(v: &[Point3], f: &[[u32; 3]], skip: &[bool]) -> Vec<[u32; 2]> {
    let boxes: Vec<GeomWithData<Rectangle<[f64; 3]>, u32>> = (0..f.len())
        .filter(|&i| !skip[i])
        .map(|i| {
            let [a, b, c] = f[i].map(|k| v[k as usize]);
            let lo = [0, 1, 2].map(|k| a[k].min(b[k]).min(c[k]));
            let hi = [0, 1, 2].map(|k| a[k].max(b[k]).max(c[k]));
            GeomWithData::new(Rectangle::from_corners(lo, hi), i as u32)
        })
        .collect();
    let tree = RTree::bulk_load(boxes.clone());
    let mut pairs: Vec<[u32; 2]> = boxes
        .par_iter()
        .flat_map_iter(|bi| {
            let i = bi.data;
            let env: AABB<[f64; 3]> = bi.geom().envelope();
            tree.locate_in_envelope_intersecting(env)
                .filter(move |bj| bj.data > i)
                .filter(move |bj| triangles_intersect(v, f[i as usize], f[bj.data as usize]))
                .map(move |bj| [i, bj.data])
                .collect::<Vec<_>>()
        })
        .collect();
    pairs.sort_unstable();
    pairs
}

/// Whether triangles t and u (vertex indices into V, both non-degenerate, not identical)
/// intersect other than in their shared vertices / shared edge.
pub fn triangles_intersect(v: &[Point3], t: [u32; 3], u: [u32; 3]) -> bool {
    let shared: Vec<(usize, usize)> =
        (0..3).flat_map(|i| (0..3).filter(move |&j| t[i] == u[j]).map(move |j| (i, j))).collect();
    let p = t.map(|k| v[k as usize]);
    let q = u.map(|k| v[k as usize]);
    match shared.len() {
        0 => tri_tri(p, q),
        1 => {
            // Apart from the shared vertex s, the triangles meet iff the edge opposite s in one
            // meets the other triangle (see the module notes in NOTES-surface.md).
            let (i, j) = shared[0];
            let (b, c) = (p[(i + 1) % 3], p[(i + 2) % 3]);
            let (d, e) = (q[(j + 1) % 3], q[(j + 2) % 3]);
            seg_tri(b, c, q) || seg_tri(d, e, p)
        }
        2 => {
            // Shared edge ab: only a coplanar fold (c and d on the same side of ab) overlaps.
            let (i0, j0) = shared[0];
            let (i1, j1) = shared[1];
            let c = p[3 - i0 - i1];
            let d = q[3 - j0 - j1];
            let (a, b) = (p[i0], p[i1]);
            if orient3d(a, b, c, d) != Equal {
                return false;
            }
            let k = projection_axis(p);
            let (a2, b2, c2, d2) = (drop(a, k), drop(b, k), drop(c, k), drop(d, k));
            let sc = orient2d(a2, b2, c2);
            sc != Equal && sc == orient2d(a2, b2, d2)
        }
        _ => false, // the same triangle (duplicates are removed before)
    }
}

/// Closed test: do triangles p and q (no shared vertex, non-degenerate) have a common point?
fn tri_tri(p: [Point3; 3], q: [Point3; 3]) -> bool {
    if one_side(p, q) || one_side(q, p) {
        return false;
    }
    (0..3).any(|k| seg_tri(p[k], p[(k + 1) % 3], q) || seg_tri(q[k], q[(k + 1) % 3], p))
}

/// Whether all corners of q lie strictly on one side of the plane of p.
fn one_side(p: [Point3; 3], q: [Point3; 3]) -> bool {
    let s = q.map(|x| orient3d(p[0], p[1], p[2], x));
    (s[0] == s[1] && s[1] == s[2]) && s[0] != Equal
}

/// Closed test: does segment xy meet triangle t (non-degenerate)?
pub fn seg_tri(x: Point3, y: Point3, t: [Point3; 3]) -> bool {
    let (sx, sy) = (orient3d(t[0], t[1], t[2], x), orient3d(t[0], t[1], t[2], y));
    if sx == sy && sx != Equal {
        return false;
    }
    if sx == Equal && sy == Equal {
        let k = projection_axis(t);
        let t2 = t.map(|p| drop(p, k));
        let (x2, y2) = (drop(x, k), drop(y, k));
        return in_tri_2d(x2, t2)
            || in_tri_2d(y2, t2)
            || (0..3).any(|i| seg_seg_2d(x2, y2, t2[i], t2[(i + 1) % 3]));
    }
    // The segment crosses the plane at one point; it is in t iff line xy passes t's edges with
    // no two strictly opposite turns.
    let s = [orient3d(x, y, t[0], t[1]), orient3d(x, y, t[1], t[2]), orient3d(x, y, t[2], t[0])];
    !(s.contains(&Greater) && s.contains(&Less))
}

/// A coordinate to drop so that triangle t projects to a non-degenerate 2-D triangle (exact:
/// the first axis whose projected orientation is non-zero).
fn projection_axis(t: [Point3; 3]) -> usize {
    (0..3).rev().find(|&k| orient2d(drop(t[0], k), drop(t[1], k), drop(t[2], k)) != Equal).unwrap_or(2)
}

#[inline]
fn drop(p: Point3, k: usize) -> [f64; 2] {
    match k {
        0 => [p[1], p[2]],
        1 => [p[2], p[0]],
        _ => [p[0], p[1]],
    }
}

/// Closed point-in-triangle test in 2-D (t non-degenerate, either orientation).
fn in_tri_2d(x: [f64; 2], t: [[f64; 2]; 3]) -> bool {
    let s = [orient2d(t[0], t[1], x), orient2d(t[1], t[2], x), orient2d(t[2], t[0], x)];
    !(s.contains(&Greater) && s.contains(&Less))
}

/// Closed segment-segment intersection in 2-D.
fn seg_seg_2d(p: [f64; 2], q: [f64; 2], r: [f64; 2], s: [f64; 2]) -> bool {
    let (o1, o2, o3, o4) = (orient2d(p, q, r), orient2d(p, q, s), orient2d(r, s, p), orient2d(r, s, q));
    let opposite = |a: Ordering, b: Ordering| (a == Greater && b == Less) || (a == Less && b == Greater);
    if opposite(o1, o2) && opposite(o3, o4) {
        return true;
    }
    (o1 == Equal && on_segment(p, q, r))
        || (o2 == Equal && on_segment(p, q, s))
        || (o3 == Equal && on_segment(r, s, p))
        || (o4 == Equal && on_segment(r, s, q))
}

/// For x collinear with segment pq: whether x lies on it (exact: coordinate comparisons).
fn on_segment(p: [f64; 2], q: [f64; 2], x: [f64; 2]) -> bool {
    (0..2).all(|k| p[k].min(q[k]) <= x[k] && x[k] <= p[k].max(q[k]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::topology::tests::{octahedron, torus};

    fn pair(t: [Point3; 3], u: [Point3; 3]) -> bool {
        let v: Vec<Point3> = t.iter().chain(u.iter()).copied().collect();
        triangles_intersect(&v, [0, 1, 2], [3, 4, 5])
    }

    #[test]
    fn closed_surfaces_have_none() {
        let (v, f) = octahedron();
        assert!(self_intersections(&v, &f, &vec![false; f.len()]).is_empty());
        let (v, f) = torus(12, 8);
        assert!(self_intersections(&v, &f, &vec![false; f.len()]).is_empty());
    }

    #[test]
    fn crossing_touching_and_separate_pairs() {
        let t = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]];
        // Pierces t.
        assert!(pair(t, [[0.5, 0.5, -1.0], [0.5, 0.5, 1.0], [3.0, 3.0, 1.0]]));
        // Touches t's interior with one vertex only.
        assert!(pair(t, [[0.5, 0.5, 0.0], [0.5, 0.5, 1.0], [1.0, 0.0, 1.0]]));
        // Above t.
        assert!(!pair(t, [[0.5, 0.5, 1e-300], [0.5, 0.5, 1.0], [1.0, 0.0, 1.0]]));
        // Coplanar overlapping and coplanar disjoint.
        assert!(pair(t, [[0.5, 0.5, 0.0], [3.0, 0.5, 0.0], [0.5, 3.0, 0.0]]));
        assert!(!pair(t, [[1.5, 1.5, 0.0], [3.0, 1.5, 0.0], [1.5, 3.0, 0.0]]));
        // Coplanar, one inside the other.
        assert!(pair(t, [[0.1, 0.1, 0.0], [0.5, 0.1, 0.0], [0.1, 0.5, 0.0]]));
    }

    #[test]
    fn neighbours_sharing_an_edge_only_intersect_when_folded_onto_each_other() {
        let v = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.5, 0.5, 0.0], [0.3, 0.3, 0.4]];
        assert!(!triangles_intersect(&v, [0, 1, 2], [1, 0, 3])); // flat neighbours
        assert!(triangles_intersect(&v, [0, 1, 2], [1, 0, 4])); // folded flat onto it
        assert!(!triangles_intersect(&v, [0, 1, 2], [1, 0, 5])); // a dihedral angle
    }

    #[test]
    fn neighbours_sharing_a_vertex() {
        let v = vec![
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            [1.0, 1.0, -1.0], // with 4: a triangle from the shared vertex cutting through t
            [0.3, 0.3, 1.0],
            [-1.0, 0.0, 1.0],
            [-1.0, -1.0, 0.0],
            [0.5, 0.2, 0.0],
            [0.2, 0.5, 0.0],
        ];
        let t = [0, 1, 2];
        assert!(triangles_intersect(&v, t, [0, 3, 4]));
        assert!(!triangles_intersect(&v, t, [0, 5, 6])); // fan neighbour
        assert!(triangles_intersect(&v, t, [0, 7, 8])); // coplanar, inside t
        // A small triangle from the shared vertex piercing t with both far corners outside t:
        // only the edge opposite t's shared vertex meets it.
        let w = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [2.0, 2.0, -0.5], [2.0, 2.0, 0.5]];
        assert!(triangles_intersect(&w, [0, 1, 2], [0, 3, 4]));
    }

    #[test]
    fn nested_without_crossing_is_clean_and_a_piercing_pair_is_found_among_others() {
        // Top apex pushed below the bottom apex: the surface folds over itself, the two cones
        // nest, sharing only the equator; nothing crosses.
        let (mut v, f) = octahedron();
        v[4] = [0.0, 0.0, -1.5];
        assert!(self_intersections(&v, &f, &vec![false; f.len()]).is_empty());
        // Three triangles: 0 and 2 cross, 1 is far away; 2 is skipped in the second call.
        let v = vec![
            [0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0],
            [9.0, 9.0, 9.0], [10.0, 9.0, 9.0], [9.0, 10.0, 9.0],
            [0.5, 0.5, -1.0], [0.5, 0.5, 1.0], [1.5, 0.2, 0.3],
        ];
        let f = vec![[0, 1, 2], [3, 4, 5], [6, 7, 8]];
        assert_eq!(self_intersections(&v, &f, &[false; 3]), vec![[0, 2]]);
        assert!(self_intersections(&v, &f, &[false, false, true]).is_empty());
    }
}
