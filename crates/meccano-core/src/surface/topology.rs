//! Combinatorial structure of a triangle surface: edge-face incidence, non-manifold edges and
//! vertices, boundary loops, connected components, consistent outward orientation, Euler
//! characteristic and genus.

use crate::geometry::Point3;
use rayon::prelude::*;
use std::collections::VecDeque;

/// Edge-face incidence of F (#F by 3): the undirected edges, sorted by (min, max) vertex, each
/// with the faces that contain it, and for every face the ids of its three edges.
#[derive(Debug, Clone, PartialEq)]
pub struct Edges {
    /// #E by 2, a < b.
    pub edges: Vec<[u32; 2]>,
    /// #E + 1: faces of edge e are `faces[offsets[e]..offsets[e + 1]]`.
    pub offsets: Vec<u32>,
    pub faces: Vec<u32>,
    /// #F by 3: edge id of the k-th edge (f[k], f[(k + 1) % 3]) of each face.
    pub face_edges: Vec<[u32; 3]>,
}

#[inline]
fn edge_key(a: u32, b: u32) -> u64 {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    ((lo as u64) << 32) | hi as u64
}

impl Edges {
    /// Builds the incidence by sorting the 3 #F half-edges: O(F log F).
    pub fn new(f: &[[u32; 3]]) -> Edges {
        let mut half: Vec<(u64, u32)> = Vec::with_capacity(3 * f.len());
        for (t, tri) in f.iter().enumerate() {
            for k in 0..3 {
                half.push((edge_key(tri[k], tri[(k + 1) % 3]), (3 * t + k) as u32));
            }
        }
        half.par_sort_unstable();
        let mut edges = Vec::with_capacity(half.len() / 2 + 1);
        let mut offsets = Vec::with_capacity(half.len() / 2 + 2);
        let mut faces = Vec::with_capacity(half.len());
        let mut face_edges = vec![[0u32; 3]; f.len()];
        for (w, &(key, h)) in half.iter().enumerate() {
            if w == 0 || key != half[w - 1].0 {
                offsets.push(faces.len() as u32);
                edges.push([(key >> 32) as u32, key as u32]);
            }
            faces.push(h / 3);
            face_edges[(h / 3) as usize][(h % 3) as usize] = (edges.len() - 1) as u32;
        }
        offsets.push(faces.len() as u32);
        Edges { edges, offsets, faces, face_edges }
    }

    pub fn len(&self) -> usize {
        self.edges.len()
    }

    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// Faces containing edge `e`.
    #[inline]
    pub fn faces_of(&self, e: usize) -> &[u32] {
        &self.faces[self.offsets[e] as usize..self.offsets[e + 1] as usize]
    }

    /// Id of the edge {a, b}, if present.
    pub fn find(&self, a: u32, b: u32) -> Option<usize> {
        let key = edge_key(a, b);
        self.edges.binary_search_by(|e| (((e[0] as u64) << 32) | e[1] as u64).cmp(&key)).ok()
    }

    /// Edges in more than two faces.
    pub fn non_manifold(&self) -> Vec<u32> {
        (0..self.len()).filter(|&e| self.faces_of(e).len() > 2).map(|e| e as u32).collect()
    }

    /// Edges in exactly one face.
    pub fn boundary(&self) -> Vec<u32> {
        (0..self.len()).filter(|&e| self.faces_of(e).len() == 1).map(|e| e as u32).collect()
    }
}

/// Vertex-face incidence as CSR: faces of vertex i are `faces[offsets[i]..offsets[i + 1]]`.
pub fn vertex_faces(n_vertices: usize, f: &[[u32; 3]]) -> (Vec<u32>, Vec<u32>) {
    let mut offsets = vec![0u32; n_vertices + 1];
    for t in f {
        for &i in t {
            offsets[i as usize + 1] += 1;
        }
    }
    for i in 0..n_vertices {
        offsets[i + 1] += offsets[i];
    }
    let mut fill = offsets.clone();
    let mut faces = vec![0u32; 3 * f.len()];
    for (ti, t) in f.iter().enumerate() {
        for &i in t {
            faces[fill[i as usize] as usize] = ti as u32;
            fill[i as usize] += 1;
        }
    }
    (offsets, faces)
}

/// Non-manifold vertices of F over `n_vertices`: those whose incident triangles form more than
/// one fan, fans being joined across edges at the vertex that have exactly two triangles.
/// Vertices on a non-manifold edge are left out (the edge is reported instead).
/// Output: (vertex, number of fans) pairs, by increasing vertex.
pub fn non_manifold_vertices(n_vertices: usize, f: &[[u32; 3]]) -> Vec<(u32, u32)> {
    let (offsets, vf) = vertex_faces(n_vertices, f);
    (0..n_vertices as u32)
        .into_par_iter()
        .filter_map(|v| {
            let around = &vf[offsets[v as usize] as usize..offsets[v as usize + 1] as usize];
            if around.is_empty() {
                return None;
            }
            // (other endpoint of an edge at v, local index of the face containing it)
            let mut spokes: Vec<(u32, u32)> = Vec::with_capacity(2 * around.len());
            for (l, &t) in around.iter().enumerate() {
                for &u in &f[t as usize] {
                    if u != v {
                        spokes.push((u, l as u32));
                    }
                }
            }
            spokes.sort_unstable();
            let mut parent: Vec<u32> = (0..around.len() as u32).collect();
            let find = |p: &mut Vec<u32>, mut i: u32| {
                while p[i as usize] != i {
                    p[i as usize] = p[p[i as usize] as usize];
                    i = p[i as usize];
                }
                i
            };
            let mut s = 0;
            while s < spokes.len() {
                let mut e = s + 1;
                while e < spokes.len() && spokes[e].0 == spokes[s].0 {
                    e += 1;
                }
                match e - s {
                    1 => {}
                    2 => {
                        let (a, b) = (find(&mut parent, spokes[s].1), find(&mut parent, spokes[s + 1].1));
                        parent[a as usize] = b;
                    }
                    _ => return None,
                }
                s = e;
            }
            let fans = (0..around.len() as u32).filter(|&i| find(&mut parent, i) == i).count() as u32;
            (fans > 1).then_some((v, fans))
        })
        .collect()
}

/// Connected components of F over `n_vertices` (triangles sharing a vertex are connected).
/// Output: the component of each face (numbered in order of first face) and their number.
pub fn components(n_vertices: usize, f: &[[u32; 3]]) -> (Vec<u32>, usize) {
    let mut parent: Vec<u32> = (0..n_vertices as u32).collect();
    fn find(p: &mut [u32], mut i: u32) -> u32 {
        while p[i as usize] != i {
            p[i as usize] = p[p[i as usize] as usize];
            i = p[i as usize];
        }
        i
    }
    for t in f {
        let r0 = find(&mut parent, t[0]);
        for &k in &t[1..] {
            let r = find(&mut parent, k);
            if r != r0 {
                parent[r as usize] = r0;
            }
        }
    }
    let mut label = vec![u32::MAX; n_vertices];
    let mut count = 0u32;
    let comp = f
        .iter()
        .map(|t| {
            let r = find(&mut parent, t[0]) as usize;
            if label[r] == u32::MAX {
                label[r] = count;
                count += 1;
            }
            label[r]
        })
        .collect();
    (comp, count as usize)
}

/// Result of [`orient`].
#[derive(Debug, Clone, PartialEq)]
pub struct Orientation {
    /// F #F by 3 with consistent orientation across manifold edges and outward normals.
    pub f: Vec<[u32; 3]>,
    /// Faces whose vertex order now differs from the input's.
    pub flipped: usize,
    /// For each patch that cannot be oriented: (a face of the patch, an edge where two faces
    /// disagree whichever way the patch is oriented).
    pub conflicts: Vec<(u32, u32)>,
}

/// Orients F (#F by 3 over V): within every patch of faces connected across manifold edges
/// (exactly two faces), faces are flipped so each such edge is traversed in opposite directions
/// by its two faces; then each patch whose signed volume is negative is reversed, so closed
/// surfaces face outward. Patches where this is impossible are reported in `conflicts`.
pub fn orient(v: &[Point3], f: &[[u32; 3]], edges: &Edges) -> Orientation {
    let nf = f.len();
    let mut flip: Vec<Option<bool>> = vec![None; nf];
    let mut conflicts = Vec::new();
    let mut queue = VecDeque::new();
    let mut patch: Vec<u32> = Vec::new();
    let mut out = f.to_vec();
    for seed in 0..nf {
        if flip[seed].is_some() {
            continue;
        }
        flip[seed] = Some(false);
        queue.push_back(seed as u32);
        patch.clear();
        let mut conflict = None;
        while let Some(t) = queue.pop_front() {
            patch.push(t);
            let ft = flip[t as usize].unwrap_or(false);
            let tri = f[t as usize];
            for k in 0..3 {
                let e = edges.face_edges[t as usize][k] as usize;
                let inc = edges.faces_of(e);
                if inc.len() != 2 {
                    continue;
                }
                let g = if inc[0] == t { inc[1] } else { inc[0] };
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let want = ft ^ has_directed(f[g as usize], a, b);
                match flip[g as usize] {
                    None => {
                        flip[g as usize] = Some(want);
                        queue.push_back(g);
                    }
                    Some(x) if x != want && conflict.is_none() => conflict = Some(e as u32),
                    _ => {}
                }
            }
        }
        if let Some(e) = conflict {
            conflicts.push((seed as u32, e));
        }
        for &t in &patch {
            if flip[t as usize] == Some(true) {
                let [a, b, c] = f[t as usize];
                out[t as usize] = [a, c, b];
            }
        }
        let patch_faces: Vec<[u32; 3]> = patch.iter().map(|&t| out[t as usize]).collect();
        if super::signed_volume(v, &patch_faces) < 0.0 {
            for &t in &patch {
                let [a, b, c] = out[t as usize];
                out[t as usize] = [a, c, b];
            }
        }
    }
    let flipped = (0..nf).filter(|&t| out[t] != f[t]).count();
    Orientation { f: out, flipped, conflicts }
}

/// Whether triangle t contains the directed edge a -> b.
#[inline]
fn has_directed(t: [u32; 3], a: u32, b: u32) -> bool {
    (t[0] == a && t[1] == b) || (t[1] == a && t[2] == b) || (t[2] == a && t[0] == b)
}

/// Boundary loops of F: chains of edges in one face each, walked in the direction of their
/// face (so on an oriented surface the hole is on the loop's right). Output: each loop's
/// vertices in order (the closing edge back to the first is implied).
pub fn boundary_loops(f: &[[u32; 3]], edges: &Edges) -> Vec<Vec<u32>> {
    // Directed boundary edges a -> b, sorted by a for lookup of a vertex's outgoing edges.
    let mut directed: Vec<(u32, u32)> = edges
        .boundary()
        .into_iter()
        .map(|e| {
            let t = f[edges.faces_of(e as usize)[0] as usize];
            let [a, b] = edges.edges[e as usize];
            if has_directed(t, a, b) {
                (a, b)
            } else {
                (b, a)
            }
        })
        .collect();
    directed.sort_unstable();
    let mut used = vec![false; directed.len()];
    let outgoing = |a: u32, used: &[bool]| -> Option<usize> {
        let s = directed.partition_point(|&(x, _)| x < a);
        (s..directed.len()).take_while(|&i| directed[i].0 == a).find(|&i| !used[i])
    };
    let mut loops = Vec::new();
    for start in 0..directed.len() {
        if used[start] {
            continue;
        }
        used[start] = true;
        let first = directed[start].0;
        let mut chain = vec![first];
        let mut cur = directed[start].1;
        while cur != first {
            chain.push(cur);
            match outgoing(cur, &used) {
                Some(i) => {
                    used[i] = true;
                    cur = directed[i].1;
                }
                None => break, // inconsistent orientation or odd boundary: an open chain
            }
        }
        loops.push(chain);
    }
    loops
}

/// Genus of a connected orientable manifold surface from its Euler characteristic and number of
/// boundary loops: chi = 2 - 2 g - b. None when 2 - chi - b is odd or negative (then the counts do
/// not come from such a surface).
pub fn genus(euler_characteristic: i64, boundary_loops: usize) -> Option<u64> {
    let twice = 2 - euler_characteristic - boundary_loops as i64;
    (twice >= 0 && twice % 2 == 0).then_some((twice / 2) as u64)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Octahedron, outward oriented: V 6, F 8.
    /// A Moebius strip of 2n triangles on n quads (non-orientable, one boundary loop of 2n edges).
    pub fn moebius_strip(n: usize) -> (Vec<Point3>, Vec<[u32; 3]>) {
        let mut v = Vec::new();
        for i in 0..n {
            let t = i as f64 / n as f64 * std::f64::consts::TAU;
            for s in [-0.3, 0.3] {
                let (c, w) = ((t / 2.0).cos(), (t / 2.0).sin());
                v.push([(1.0 + s * c) * t.cos(), (1.0 + s * c) * t.sin(), s * w]);
            }
        }
        let mut f = Vec::new();
        for i in 0..n {
            let (a, b) = (2 * i as u32, 2 * i as u32 + 1);
            let (c, d) = if i + 1 < n { (a + 2, b + 2) } else { (1, 0) }; // the half twist
            f.push([a, c, b]);
            f.push([b, c, d]);
        }
        (v, f)
    }

    pub fn octahedron() -> (Vec<Point3>, Vec<[u32; 3]>) {
        let v = vec![
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ];
        let f = vec![[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
        (v, f)
    }

    /// A torus as an n by m grid (genus 1), outward oriented.
    pub fn torus(n: usize, m: usize) -> (Vec<Point3>, Vec<[u32; 3]>) {
        let mut v = Vec::new();
        for i in 0..n {
            for j in 0..m {
                let (u, w) = (i as f64 / n as f64 * std::f64::consts::TAU, j as f64 / m as f64 * std::f64::consts::TAU);
                let r = 2.0 + w.cos();
                v.push([r * u.cos(), r * u.sin(), w.sin()]);
            }
        }
        let id = |i: usize, j: usize| ((i % n) * m + (j % m)) as u32;
        let mut f = Vec::new();
        for i in 0..n {
            for j in 0..m {
                f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        (v, f)
    }

    #[test]
    fn closed_octahedron_has_no_boundary_and_two_faces_per_edge() {
        let (_, f) = octahedron();
        let e = Edges::new(&f);
        assert_eq!(e.len(), 12);
        assert!(e.non_manifold().is_empty() && e.boundary().is_empty());
        assert_eq!(genus(6 - 12 + 8, 0), Some(0));
        assert!(non_manifold_vertices(6, &f).is_empty());
    }

    #[test]
    fn torus_is_genus_one() {
        let (_, f) = torus(8, 6);
        let e = Edges::new(&f);
        let chi = 48 - e.len() as i64 + f.len() as i64;
        assert_eq!(chi, 0);
        assert_eq!(genus(chi, 0), Some(1));
    }

    #[test]
    fn fin_on_an_edge_is_non_manifold() {
        let (mut v, mut f) = octahedron();
        v.push([0.5, 0.5, 2.0]);
        f.push([0, 2, 6]);
        let e = Edges::new(&f);
        let nm = e.non_manifold();
        assert_eq!(nm.len(), 1);
        assert_eq!(e.edges[nm[0] as usize], [0, 2]);
        assert_eq!(e.faces_of(nm[0] as usize).len(), 3);
    }

    #[test]
    fn two_octahedra_sharing_a_vertex_make_a_non_manifold_vertex() {
        let (v, f) = octahedron();
        let mut v2 = v.clone();
        // Second copy touching the first at vertex 0.
        v2.extend(v.iter().map(|p| [p[0] + 2.0, p[1], p[2]]));
        let mut f2 = f.clone();
        f2.extend(f.iter().map(|t| t.map(|i| if i == 1 { 0 } else { i + 6 })));
        let nm = non_manifold_vertices(12, &f2);
        assert_eq!(nm, vec![(0, 2)]);
        assert_eq!(components(12, &f2).1, 1);
    }

    #[test]
    fn removing_faces_opens_boundary_loops() {
        let (_, mut f) = octahedron();
        f.remove(0); // one triangular hole
        let e = Edges::new(&f);
        let loops = boundary_loops(&f, &e);
        assert_eq!(loops.len(), 1);
        assert_eq!(loops[0].len(), 3);
        // Walked in the direction of the remaining faces: opposite to the removed [0, 2, 4].
        let l = &loops[0];
        let pos = l.iter().position(|&x| x == 0).unwrap();
        assert_eq!(l[(pos + 1) % 3], 4);
        assert_eq!(genus(6 - 12 + 7, 1), Some(0));
    }

    #[test]
    fn orientation_is_made_consistent_and_outward() {
        let (v, f) = octahedron();
        let mut g = f.clone();
        for t in [1, 4, 6] {
            g[t] = [g[t][0], g[t][2], g[t][1]];
        }
        let o = orient(&v, &g, &Edges::new(&g));
        assert_eq!(o.f, f);
        assert_eq!(o.flipped, 3);
        assert!(o.conflicts.is_empty());
        // Fully inside-out: reversed as a whole.
        let inv: Vec<[u32; 3]> = f.iter().map(|t| [t[0], t[2], t[1]]).collect();
        let o = orient(&v, &inv, &Edges::new(&inv));
        assert_eq!((o.f.clone(), o.flipped), (f, 8));
    }

    #[test]
    fn moebius_strip_is_non_orientable() {
        let n = 6;
        let (v, f) = moebius_strip(n);
        let e = Edges::new(&f);
        let o = orient(&v, &f, &e);
        assert_eq!(o.conflicts.len(), 1);
        assert_eq!(e.boundary().len(), 2 * n);
    }

    #[test]
    fn components_are_counted() {
        let (v, f) = octahedron();
        let mut f2 = f.clone();
        f2.extend(f.iter().map(|t| t.map(|i| i + 6)));
        let (comp, n) = components(2 * v.len(), &f2);
        assert_eq!(n, 2);
        assert_eq!(comp[0], 0);
        assert_eq!(comp[8], 1);
    }
}
