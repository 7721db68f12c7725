//! Cleaning: drop unreferenced vertices, merge coincident vertices, drop collapsed and
//! duplicate triangles. Nothing is moved: a merged vertex takes the position of the member with
//! the smallest input index.

use super::report::Cleaning;
use crate::geometry::{sub, dot, Point3};
use rayon::prelude::*;

/// The cleaned surface and the way back to the input numbering.
#[derive(Debug, Clone, PartialEq)]
pub struct Cleaned {
    /// V #V by 3 and F #F by 3 after cleaning.
    pub v: Vec<Point3>,
    pub f: Vec<[u32; 3]>,
    /// #V: input index of each vertex (the smallest input index of its merge class).
    pub input_vertex: Vec<u32>,
    /// #F: input index of each face.
    pub input_face: Vec<u32>,
    pub cleaning: Cleaning,
}

/// Cleans V (#V by 3, finite) and F (#F by 3, indices in range).
/// `relative_tolerance`: vertices closer than this times the bounding-box diagonal of the
/// referenced vertices are merged (transitively: the classes are the connected components of
/// the "closer than the tolerance" graph). 0 merges exactly equal positions only.
/// Output faces keep their input order and orientation.
pub fn clean(v: &[Point3], f: &[[u32; 3]], relative_tolerance: f64) -> Cleaned {
    let mut referenced = vec![false; v.len()];
    for t in f {
        for &i in t {
            referenced[i as usize] = true;
        }
    }
    let ids: Vec<u32> = (0..v.len() as u32).filter(|&i| referenced[i as usize]).collect();
    let unreferenced_vertices = v.len() - ids.len();
    let merge_distance = relative_tolerance.max(0.0) * bbox_diagonal(v, &ids);
    let rep = merge_classes(v, &ids, merge_distance);
    let merged_vertices = ids.iter().filter(|&&i| rep[i as usize] != i).count();

    // Faces on representatives; drop collapsed ones, then repeats of the same vertex set
    // (sorting the sorted triples keeps the first occurrence of each).
    let mapped: Vec<[u32; 3]> = f.iter().map(|t| t.map(|k| rep[k as usize])).collect();
    let collapsed = |t: &[u32; 3]| t[0] == t[1] || t[1] == t[2] || t[0] == t[2];
    let collapsed_faces = mapped.iter().filter(|t| collapsed(t)).count();
    let mut keyed: Vec<([u32; 3], u32)> = (0..f.len() as u32)
        .filter(|&i| !collapsed(&mapped[i as usize]))
        .map(|i| {
            let mut key = mapped[i as usize];
            key.sort_unstable();
            (key, i)
        })
        .collect();
    keyed.par_sort_unstable();
    let mut keep = vec![false; f.len()];
    for w in 0..keyed.len() {
        if w == 0 || keyed[w].0 != keyed[w - 1].0 {
            keep[keyed[w].1 as usize] = true;
        }
    }
    let duplicate_faces = f.len() - collapsed_faces - keep.iter().filter(|&&k| k).count();
    let kept: Vec<(u32, [u32; 3])> = (0..f.len()).filter(|&i| keep[i]).map(|i| (i as u32, mapped[i])).collect();

    // Compact: vertices still referenced, in input order.
    let mut new_index = vec![u32::MAX; v.len()];
    for (_, t) in &kept {
        for &k in t {
            new_index[k as usize] = 0;
        }
    }
    let mut input_vertex = Vec::new();
    for i in 0..v.len() {
        if new_index[i] == 0 {
            new_index[i] = input_vertex.len() as u32;
            input_vertex.push(i as u32);
        }
    }
    Cleaned {
        v: input_vertex.iter().map(|&i| v[i as usize]).collect(),
        f: kept.iter().map(|(_, t)| t.map(|k| new_index[k as usize])).collect(),
        input_vertex,
        input_face: kept.iter().map(|(i, _)| *i).collect(),
        cleaning: Cleaning { merge_distance, merged_vertices, unreferenced_vertices, collapsed_faces, duplicate_faces },
    }
}

/// Length of the diagonal of the bounding box of the vertices `ids` of V.
pub fn bbox_diagonal(v: &[Point3], ids: &[u32]) -> f64 {
    let (lo, hi) = bbox(v, ids);
    let d = sub(hi, lo);
    if ids.is_empty() {
        0.0
    } else {
        dot(d, d).sqrt()
    }
}

fn bbox(v: &[Point3], ids: &[u32]) -> (Point3, Point3) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &i in ids {
        for k in 0..3 {
            lo[k] = lo[k].min(v[i as usize][k]);
            hi[k] = hi[k].max(v[i as usize][k]);
        }
    }
    (lo, hi)
}

/// Merge classes of the vertices `ids` of V under distance `tol`: returns rep (#V) with rep[i]
/// the smallest index of i's class (vertices not in `ids` map to themselves).
/// Exact duplicates are grouped by sorting; the remaining distinct positions are hashed into a
/// grid of cell size `tol`, so any two within `tol` lie in the same or adjacent cells and every
/// such pair is compared. Cost: O(n log n) plus the pairs in adjacent cells, which is linear
/// unless many distinct points crowd within `tol` of each other.
pub fn merge_classes(v: &[Point3], ids: &[u32], tol: f64) -> Vec<u32> {
    let mut uf = MinUnionFind::new(v.len());
    let mut sorted: Vec<u32> = ids.to_vec();
    let cmp_pos = |a: &u32, b: &u32| {
        let (p, q) = (v[*a as usize], v[*b as usize]);
        p[0].total_cmp(&q[0]).then(p[1].total_cmp(&q[1])).then(p[2].total_cmp(&q[2]))
    };
    sorted.sort_unstable_by(cmp_pos);
    let mut unique: Vec<u32> = Vec::with_capacity(sorted.len());
    for w in 0..sorted.len() {
        if w > 0 && v[sorted[w] as usize] == v[sorted[w - 1] as usize] {
            uf.union(sorted[w], sorted[w - 1]);
        } else {
            unique.push(sorted[w]);
        }
    }
    if tol > 0.0 && tol.is_finite() && unique.len() > 1 {
        let (lo, _) = bbox(v, &unique);
        // `as i64` saturates, so absurdly small tolerances only make cells coarser, never wrong.
        let cell = |i: u32| -> [i64; 3] {
            let p = v[i as usize];
            [0, 1, 2].map(|k| ((p[k] - lo[k]) / tol).floor() as i64)
        };
        let mut keyed: Vec<([i64; 3], u32)> = unique.iter().map(|&i| (cell(i), i)).collect();
        keyed.sort_unstable();
        // Cells as runs of equal keys.
        let mut cells: Vec<([i64; 3], usize, usize)> = Vec::new();
        let mut s = 0;
        for e in 1..=keyed.len() {
            if e == keyed.len() || keyed[e].0 != keyed[s].0 {
                cells.push((keyed[s].0, s, e));
                s = e;
            }
        }
        let tol2 = tol * tol;
        let close = |a: u32, b: u32| {
            let d = sub(v[a as usize], v[b as usize]);
            dot(d, d) <= tol2
        };
        // Cells are sorted and translation keeps lexicographic order, so the neighbour at each
        // offset is found by a pointer that only moves forward (a merge join, O(cells)).
        let mut next = [0usize; 13];
        for &(key, s, e) in &cells {
            for a in s..e {
                for b in a + 1..e {
                    if close(keyed[a].1, keyed[b].1) {
                        uf.union(keyed[a].1, keyed[b].1);
                    }
                }
            }
            for (o, off) in FORWARD_NEIGHBOURS.iter().enumerate() {
                let Some(nk) = add_key(key, *off) else { continue };
                while next[o] < cells.len() && cells[next[o]].0 < nk {
                    next[o] += 1;
                }
                if next[o] == cells.len() || cells[next[o]].0 != nk {
                    continue;
                }
                let (_, s2, e2) = cells[next[o]];
                for a in s..e {
                    for b in s2..e2 {
                        if close(keyed[a].1, keyed[b].1) {
                            uf.union(keyed[a].1, keyed[b].1);
                        }
                    }
                }
            }
        }
    }
    (0..v.len() as u32).map(|i| uf.find(i)).collect()
}

/// Half of the 26 neighbour offsets: each unordered pair of adjacent cells is visited once.
const FORWARD_NEIGHBOURS: [[i64; 3]; 13] = [
    [0, 0, 1],
    [0, 1, -1],
    [0, 1, 0],
    [0, 1, 1],
    [1, -1, -1],
    [1, -1, 0],
    [1, -1, 1],
    [1, 0, -1],
    [1, 0, 0],
    [1, 0, 1],
    [1, 1, -1],
    [1, 1, 0],
    [1, 1, 1],
];

fn add_key(k: [i64; 3], o: [i64; 3]) -> Option<[i64; 3]> {
    Some([k[0].checked_add(o[0])?, k[1].checked_add(o[1])?, k[2].checked_add(o[2])?])
}

/// Union-find whose root is always the smallest member (so representatives are deterministic).
struct MinUnionFind {
    parent: Vec<u32>,
}

impl MinUnionFind {
    fn new(n: usize) -> Self {
        MinUnionFind { parent: (0..n as u32).collect() }
    }

    fn find(&mut self, mut i: u32) -> u32 {
        let mut root = i;
        while self.parent[root as usize] != root {
            root = self.parent[root as usize];
        }
        while self.parent[i as usize] != root {
            let next = self.parent[i as usize];
            self.parent[i as usize] = root;
            i = next;
        }
        root
    }

    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra < rb {
            self.parent[rb as usize] = ra;
        } else if rb < ra {
            self.parent[ra as usize] = rb;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn seam_vertices_merge_and_unreferenced_vertices_go() {
        // Two triangles of a square whose shared edge is duplicated (a UV seam), plus a stray vertex.
        let v = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [5.0, 5.0, 5.0],
            [1.0, 1.0, 1e-12],
            [0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        let f = vec![[0, 1, 2], [5, 4, 6]];
        let c = clean(&v, &f, 1e-9);
        assert_eq!(c.cleaning.unreferenced_vertices, 1);
        assert_eq!(c.cleaning.merged_vertices, 2);
        assert_eq!(c.v.len(), 4);
        assert_eq!(c.f, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(c.input_vertex, vec![0, 1, 2, 6]);
        // With a zero tolerance only the exact duplicate merges.
        assert_eq!(clean(&v, &f, 0.0).cleaning.merged_vertices, 1);
    }

    #[test]
    fn collapsed_and_duplicate_faces_are_dropped() {
        let v = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0 + 1e-13, 0.0]];
        let f = vec![[0, 1, 2], [2, 1, 0], [0, 1, 1], [1, 2, 3], [0, 1, 3]];
        let c = clean(&v, &f, 1e-9);
        assert_eq!(c.f, vec![[0, 1, 2]]);
        assert_eq!(c.input_face, vec![0]);
        assert_eq!((c.cleaning.collapsed_faces, c.cleaning.duplicate_faces), (2, 2));
    }

    fn brute_force_classes(v: &[Point3], tol: f64) -> Vec<u32> {
        let mut uf = MinUnionFind::new(v.len());
        for a in 0..v.len() {
            for b in a + 1..v.len() {
                let d = sub(v[a], v[b]);
                if dot(d, d) <= tol * tol {
                    uf.union(a as u32, b as u32);
                }
            }
        }
        (0..v.len() as u32).map(|i| uf.find(i)).collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        // The grid finds exactly the classes of the all-pairs definition, including pairs that
        // straddle cell boundaries.
        #[test]
        fn grid_merge_equals_all_pairs(pts in prop::collection::vec((0i32..40, 0i32..40, 0i32..40), 1..120), tol in 0.5f64..3.0) {
            let v: Vec<Point3> = pts.iter().map(|&(x, y, z)| [x as f64 * 0.25, y as f64 * 0.25, z as f64 * 0.25]).collect();
            let ids: Vec<u32> = (0..v.len() as u32).collect();
            prop_assert_eq!(merge_classes(&v, &ids, tol), brute_force_classes(&v, tol));
        }
    }
}
