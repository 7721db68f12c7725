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
use rstar::{RTree, AABB};
use std::cmp::Ordering::{self, Equal, Greater, Less};

/// Pairs (i, j), i < j, of faces of F (#F by 3 over V) that intersect other than in shared
/// vertices or a shared edge. Faces with `skip[i]` (e.g. degenerate ones) are left out.
/// Output: sorted pairs.
pub fn self_intersections(v: &[Point3], f: &[[u32; 3]], skip: &[bool]) -> Vec<[u32; 2]> {
    let boxes: Vec<(u32, Point3, Point3)> = (0..f.len())
        .filter(|&i| !skip[i])
        .map(|i| {
            let [a, b, c] = f[i].map(|k| v[k as usize]);
            let lo = [0, 1, 2].map(|k| a[k].min(b[k]).min(c[k]));
            let hi = [0, 1, 2].map(|k| a[k].max(b[k]).max(c[k]));
            (i as u32, lo, hi)
        })
        .collect();
    let candidates = overlapping_boxes(&boxes);
    let mut pairs: Vec<[u32; 2]> = candidates
        .into_par_iter()
        .filter(|&[i, j]| triangles_intersect(v, f[i as usize], f[j as usize]))
        .collect();
    pairs.sort_unstable();
    pairs
}

/// Cells a box may span before it is searched with an R-tree instead of the grid.
const MAX_CELLS_PER_BOX: i64 = 64;

/// All pairs [i, j], i < j, of boxes (id, lo, hi) that overlap (closed boxes).
/// Broad phase: boxes are hashed into a uniform grid whose cell is the mean box extent, and a pair
/// is taken only in the cell holding the lowest corner of the two boxes' intersection, so each
/// pair is found once. Boxes spanning many cells (rare) are looked up in an R-tree of all boxes.
fn overlapping_boxes(boxes: &[(u32, Point3, Point3)]) -> Vec<[u32; 2]> {
    if boxes.len() < 2 {
        return vec![];
    }
    let overlap = |a: &(u32, Point3, Point3), b: &(u32, Point3, Point3)| (0..3).all(|k| a.1[k] <= b.2[k] && b.1[k] <= a.2[k]);
    let lo = [0, 1, 2].map(|k| boxes.iter().map(|b| b.1[k]).fold(f64::INFINITY, f64::min));
    let mean_extent = boxes.iter().map(|b| (0..3).map(|k| b.2[k] - b.1[k]).fold(0.0, f64::max)).sum::<f64>() / boxes.len() as f64;
    let h = if mean_extent > 0.0 && mean_extent.is_finite() { mean_extent } else { 1.0 };
    // Cell coordinates clamped to 21 bits each so a cell is one u64; clamping (like the
    // saturating cast) only merges far cells, which stays correct, just slower.
    const MAXC: i64 = (1 << 21) - 1;
    const MASK: u64 = (1 << 21) - 1;
    let coord = |x: f64, k: usize| (((x - lo[k]) / h).floor() as i64).clamp(0, MAXC);
    let pack = |c: [i64; 3]| ((c[0] as u64) << 42) | ((c[1] as u64) << 21) | c[2] as u64;
    let mut entries: Vec<(u64, u32)> = Vec::with_capacity(4 * boxes.len());
    let mut large: Vec<u32> = Vec::new();
    // Lowest cell of each box: the owner cell of a pair is the per-axis max of the two (the cell
    // of the lowest corner of their intersection, as `coord` is monotone).
    let mut low_cell = vec![[0i64; 3]; boxes.len()];
    for (w, b) in boxes.iter().enumerate() {
        let c0 = [0, 1, 2].map(|k| coord(b.1[k], k));
        let c1 = [0, 1, 2].map(|k| coord(b.2[k], k));
        low_cell[w] = c0;
        if (c1[0] - c0[0] + 1) * (c1[1] - c0[1] + 1) * (c1[2] - c0[2] + 1) > MAX_CELLS_PER_BOX {
            large.push(w as u32);
            continue;
        }
        for x in c0[0]..=c1[0] {
            for y in c0[1]..=c1[1] {
                for z in c0[2]..=c1[2] {
                    entries.push((pack([x, y, z]), w as u32));
                }
            }
        }
    }
    entries.par_sort_unstable();
    // Runs of equal cells, then the pairs of each cell in parallel.
    let mut runs = Vec::new();
    let mut s = 0;
    for e in 1..=entries.len() {
        if e == entries.len() || entries[e].0 != entries[s].0 {
            if e - s > 1 {
                runs.push((s, e));
            }
            s = e;
        }
    }
    let mut pairs: Vec<[u32; 2]> = runs
        .par_iter()
        .flat_map_iter(|&(s, e)| {
            let here = entries[s].0;
            // This cell's boxes side by side: the pair loop then stays in cache.
            let local: Vec<(&(u32, Point3, Point3), u64)> = entries[s..e]
                .iter()
                .map(|&(_, w)| (&boxes[w as usize], pack(low_cell[w as usize])))
                .collect();
            let mut out = Vec::new();
            for a in 0..local.len() {
                let (ba, ca) = local[a];
                for &(bb, cb) in &local[a + 1..] {
                    // Per-axis max of the packed lowest cells (each axis has its own 21 bits).
                    let owner = [42, 21, 0].iter().fold(0u64, |acc, &sh| acc | ((ca >> sh) & MASK).max((cb >> sh) & MASK) << sh);
                    if owner == here && overlap(ba, bb) {
                        out.push(if ba.0 < bb.0 { [ba.0, bb.0] } else { [bb.0, ba.0] });
                    }
                }
            }
            out
        })
        .collect();
    if !large.is_empty() {
        let tree = RTree::bulk_load(
            boxes.iter().enumerate().map(|(w, b)| GeomWithData::new(Rectangle::from_corners(b.1, b.2), w as u32)).collect(),
        );
        let is_large: std::collections::HashSet<u32> = large.iter().copied().collect();
        for &w in &large {
            let b = &boxes[w as usize];
            for other in tree.locate_in_envelope_intersecting(AABB::from_corners(b.1, b.2)) {
                let o = other.data;
                // Large-small pairs come only from here; large-large pairs once.
                if o != w && (!is_large.contains(&o) || o > w) {
                    let (i, j) = (b.0, boxes[o as usize].0);
                    pairs.push(if i < j { [i, j] } else { [j, i] });
                }
            }
        }
    }
    pairs
}

/// Whether triangles t and u (vertex indices into V, both non-degenerate, not identical)
/// intersect other than in their shared vertices / shared edge.
pub fn triangles_intersect(v: &[Point3], t: [u32; 3], u: [u32; 3]) -> bool {
    let mut shared = [(0usize, 0usize); 3];
    let mut n_shared = 0;
    for i in 0..3 {
        for j in 0..3 {
            if t[i] == u[j] {
                shared[n_shared] = (i, j);
                n_shared += 1;
            }
        }
    }
    let p = t.map(|k| v[k as usize]);
    let q = u.map(|k| v[k as usize]);
    match n_shared {
        0 => tri_tri(p, q),
        1 => {
            // Apart from the shared vertex s, the triangles meet iff the edge opposite s in one
            // meets the other triangle: their intersection is convex and contains s, so if it is
            // more than s it has another corner y, which is a corner of one triangle inside the
            // other or a crossing of two edges; two edges through s cross only at s unless they
            // are collinear (then one holds a far corner of the other), so y lies on bc or de.
            let (i, j) = shared[0];
            let (b, c) = (p[(i + 1) % 3], p[(i + 2) % 3]);
            let (d, e) = (q[(j + 1) % 3], q[(j + 2) % 3]);
            // If one triangle's far corners lie strictly on one side of the other's plane, that
            // plane meets it only at s: the common case, settled with two predicates.
            let strictly_one_side = |x: Point3, y: Point3, t: [Point3; 3]| {
                let (sx, sy) = (orient3d(t[0], t[1], t[2], x), orient3d(t[0], t[1], t[2], y));
                sx == sy && sx != Equal
            };
            if strictly_one_side(b, c, q) || strictly_one_side(d, e, p) {
                return false;
            }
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

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]
        // The grid (with its R-tree fallback for big boxes) finds exactly the overlapping pairs.
        #[test]
        fn broad_phase_equals_all_pairs(raw in proptest::collection::vec((0.0f64..10.0, 0.0f64..10.0, 0.0f64..10.0, 0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0), 2..80),
                                        big in proptest::collection::vec(0usize..80, 0..4)) {
            let mut boxes: Vec<(u32, Point3, Point3)> = raw.iter().enumerate()
                .map(|(i, &(x, y, z, a, b, c))| (i as u32 * 3, [x, y, z], [x + a, y + b, z + c])).collect();
            for &i in &big {
                if i < boxes.len() { boxes[i].2 = [boxes[i].1[0] + 8.0, boxes[i].1[1] + 8.0, boxes[i].1[2] + 8.0]; }
            }
            let mut got = overlapping_boxes(&boxes);
            got.sort_unstable();
            let mut want = Vec::new();
            for a in 0..boxes.len() {
                for b in a + 1..boxes.len() {
                    let (p, q) = (&boxes[a], &boxes[b]);
                    if (0..3).all(|k| p.1[k] <= q.2[k] && q.1[k] <= p.2[k]) { want.push([p.0, q.0]); }
                }
            }
            proptest::prop_assert_eq!(got, want);
        }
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
