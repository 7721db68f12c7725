//! Six patches with the connectivity of the cube's faces.
//!
//! Each triangle is labelled with the cube face hit by the central projection of its image
//! on the sphere (after a rotation chosen for balanced patch areas); islands are merged and
//! pinched or over-full vertices fixed; the result is validated against the cube's
//! combinatorics (six disks, eight corners with the right cyclic order, twelve curves, each a
//! simple edge path between its two corners); finally every "dividing" edge, an interior
//! edge of a patch whose two ends lie on one side of its square, is split, because Floater's
//! theorem would map it (and its triangles) onto a degenerate segment.

use super::cube::{self, Face};
use super::exact_cut::cut_along_cube_edges;
use super::topology::{head, prev, tail, tri_of, HalfEdges};
use crate::error::{MeccanoError, Result};
use crate::geometry::{cross, dot, norm, sub, tri_area, Point3};
use std::ops::ControlFlow;

/// A patch decomposition on a (possibly refined) copy of the surface.
#[derive(Debug, Clone)]
pub struct Decomposition {
    /// v #V' by 3: the input vertices first, then the midpoints of split edges.
    pub v: Vec<Point3>,
    /// f #F' by 3: the triangles after splitting.
    pub f: Vec<[u32; 3]>,
    /// parent #F': the input triangle each triangle lies in.
    pub parent: Vec<u32>,
    /// label #F': the cube face (patch) of each triangle.
    pub label: Vec<Face>,
    /// The vertex at each cube corner (index = corner bits).
    pub corners: [u32; 8],
    /// The 12 patch-boundary curves.
    pub curves: Vec<Curve>,
    /// The rotation applied to the sphere before labelling (row-major).
    pub rotation: [[f64; 3]; 3],
    /// Number of dividing edges split.
    pub splits: usize,
    /// Labellings tried before this one was valid (0 = the first).
    pub rejected: usize,
}

/// A patch-boundary curve: the edge path between two patches along one cube edge.
#[derive(Debug, Clone)]
pub struct Curve {
    pub faces: (Face, Face),
    /// The cube axis along which the curve runs.
    pub free_axis: usize,
    /// Vertices from the corner with free coordinate 0 to the one with 1.
    pub vertices: Vec<u32>,
}

/// How the six patches are chosen.
#[derive(Debug, Clone, Copy)]
pub struct PatchOptions {
    /// Number of cube orientations (besides the input axes) scored for patch balance.
    pub rotations: usize,
    /// The input axes are kept unless another orientation's smallest patch is larger by this
    /// factor (a cube aligned with the solid is easier to read).
    pub prefer_identity: f64,
    /// Cut triangles along the exact preimages of the cube's edges ([`super::exact_cut`]);
    /// off: label whole triangles (zig-zag patch boundaries).
    pub exact_boundaries: bool,
}

impl Default for PatchOptions {
    fn default() -> Self {
        PatchOptions { rotations: 64, prefer_identity: 1.15, exact_boundaries: true }
    }
}

/// Labels (#F) of V (#V), F (#F by 3) from the sphere image `sphere` (#V unit vectors),
/// validated, with dividing edges split: hands every valid decomposition, from the most
/// balanced orientation down, to `visit` until it breaks. Returns how many were visited; fails
/// with a typed error if none was valid.
pub fn for_each_decomposition(v: &[Point3], f: &[[u32; 3]], he: &HalfEdges, sphere: &[Point3], opts: &PatchOptions, visit: &mut dyn FnMut(Decomposition) -> ControlFlow<()>) -> Result<usize> {
    let c = Candidates::new(v, f, he, sphere, opts);
    let mut reasons = Vec::new();
    let mut visited = 0;
    for k in 0..c.rotations.len() {
        match c.decompose(k)? {
            Ok(d) => {
                visited += 1;
                if visit(d).is_break() {
                    return Ok(visited);
                }
            }
            Err(why) => reasons.push(why),
        }
    }
    c.none_valid(visited, reasons)
}

/// `work` applied to the first `want` valid decompositions of [`for_each_decomposition`]'s
/// order, the same ones and in the same order, but built and worked on in parallel (the
/// orientations are independent: each is its own cut, patches and solve), each with its
/// candidate's index in that order (for [`map_decomposition_at`]). Fails with a typed error if
/// none was valid.
pub fn map_decompositions<T: Send>(v: &[Point3], f: &[[u32; 3]], he: &HalfEdges, sphere: &[Point3], opts: &PatchOptions, want: usize, work: &(dyn Fn(Decomposition) -> T + Sync)) -> Result<Vec<(usize, T)>> {
    use rayon::prelude::*;
    let c = Candidates::new(v, f, he, sphere, opts);
    let mut reasons = Vec::new();
    let mut out = Vec::new();
    let mut next = 0;
    while out.len() < want && next < c.rotations.len() {
        // As many candidates as are still wanted (at least one per thread): most are valid.
        let batch = (want - out.len()).max(rayon::current_num_threads()).min(c.rotations.len() - next);
        let results: Vec<Result<std::result::Result<T, String>>> =
            (next..next + batch).into_par_iter().map(|k| Ok(c.decompose(k)?.map(work))).collect();
        let first = next;
        next += batch;
        for (k, r) in (first..).zip(results) {
            // Past the wanted ones: what the serial order would never have reached.
            if out.len() >= want {
                break;
            }
            match r? {
                Ok(t) => out.push((k, t)),
                Err(why) => reasons.push(why),
            }
        }
    }
    let visited = out.len();
    c.none_valid(visited, reasons).map(|_| out)
}

/// `work` applied to candidate `k` of [`map_decompositions`]'s order alone (the same
/// decomposition bit for bit, without cutting and solving the others); an error if that
/// orientation's labelling is not valid.
pub fn map_decomposition_at<T>(v: &[Point3], f: &[[u32; 3]], he: &HalfEdges, sphere: &[Point3], opts: &PatchOptions, k: usize, work: &dyn Fn(Decomposition) -> T) -> Result<T> {
    let c = Candidates::new(v, f, he, sphere, opts);
    if k >= c.rotations.len() {
        return Err(MeccanoError::InvalidInput(format!("cube orientation {k} asked, but there are {}", c.rotations.len())));
    }
    match c.decompose(k)? {
        Ok(d) => Ok(work(d)),
        Err(why) => Err(MeccanoError::ParameterizationFailed(format!("cube orientation {k}: {why}"))),
    }
}

/// The cube orientations of one spherical image, from the most balanced down.
struct Candidates<'a> {
    v: &'a [Point3],
    f: &'a [[u32; 3]],
    he: &'a HalfEdges,
    sphere: &'a [Point3],
    opts: &'a PatchOptions,
    area: Vec<f64>,
    centers: Vec<Point3>,
    rotations: Vec<[[f64; 3]; 3]>,
}

impl<'a> Candidates<'a> {
    fn new(v: &'a [Point3], f: &'a [[u32; 3]], he: &'a HalfEdges, sphere: &'a [Point3], opts: &'a PatchOptions) -> Candidates<'a> {
        let area: Vec<f64> = f.iter().map(|t| tri_area(v, t)).collect();
        let centers: Vec<Point3> = f
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| sphere[i as usize]);
                [a[0] + b[0] + c[0], a[1] + b[1] + c[1], a[2] + b[2] + c[2]]
            })
            .collect();
        use rayon::prelude::*;
        let all: Vec<[[f64; 3]; 3]> = std::iter::once(identity()).chain(rotations(opts.rotations)).collect();
        // Each orientation's balance on its own (a pass over every triangle per orientation).
        let mut candidates: Vec<([[f64; 3]; 3], f64)> = all
            .into_par_iter()
            .map(|r| {
                let score = min_area_fraction(&raw_labels(&centers, &r), &area);
                (r, score)
            })
            .collect();
        let identity_score = candidates[0].1 * opts.prefer_identity;
        candidates[1..].sort_by(|a, b| b.1.total_cmp(&a.1));
        if candidates.len() > 1 && candidates[1].1 > identity_score {
            candidates.swap(0, 1);
        }
        Candidates { v, f, he, sphere, opts, area, centers, rotations: candidates.into_iter().map(|c| c.0).collect() }
    }

    /// The decomposition of candidate k, or why it is not valid.
    fn decompose(&self, rejected: usize) -> Result<std::result::Result<Decomposition, String>> {
        let (v, f, he) = (self.v, self.f, self.he);
        let r = &self.rotations[rejected];
        // Exact patch boundaries first (see `exact_cut`); whole-triangle labels if the cut is
        // degenerate or its patches fail the validation.
        if self.opts.exact_boundaries {
            if let Some(cut) = cut_along_cube_edges(v, f, self.sphere, r) {
                let valid = HalfEdges::new(cut.v.len(), &cut.f).ok().and_then(|che| validate_labels(&cut.f, &che, &cut.label).ok());
                if let Some((corners, curves)) = valid {
                    let mut d = Decomposition { v: cut.v, f: cut.f, parent: cut.parent, label: cut.label, corners, curves, rotation: *r, splits: 0, rejected };
                    split_dividing_edges(&mut d)?;
                    return Ok(Ok(d));
                }
            }
        }
        let mut label = raw_labels(&self.centers, r);
        cleanup(v, f, he, &self.area, &mut label);
        Ok(match validate_labels(f, he, &label) {
            Ok((corners, curves)) => {
                let mut d = Decomposition { v: v.to_vec(), f: f.to_vec(), parent: (0..f.len() as u32).collect(), label, corners, curves, rotation: *r, splits: 0, rejected };
                split_dividing_edges(&mut d)?;
                Ok(d)
            }
            Err(why) => Err(why),
        })
    }

    fn none_valid(&self, visited: usize, mut reasons: Vec<String>) -> Result<usize> {
        if visited > 0 {
            return Ok(visited);
        }
        reasons.sort();
        reasons.dedup();
        Err(MeccanoError::InvalidInput(format!("no valid six-patch decomposition in {} cube orientations: {}", self.rotations.len(), reasons.join("; "))))
    }
}

fn identity() -> [[f64; 3]; 3] {
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
}

/// Deterministic, well-spread rotations (uniform quaternions from a fixed-seed generator).
fn rotations(n: usize) -> Vec<[[f64; 3]; 3]> {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut uniform = move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            // Shoemake's uniform random unit quaternion.
            let (u1, u2, u3) = (uniform(), uniform(), uniform());
            let tau = std::f64::consts::TAU;
            let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
            let (w, x, y, z) = (a * (tau * u2).sin(), a * (tau * u2).cos(), b * (tau * u3).sin(), b * (tau * u3).cos());
            [
                [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
                [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
                [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
            ]
        })
        .collect()
}

/// The face of the cube hit by the ray from the centre through r * p.
fn face_of_direction(r: &[[f64; 3]; 3], p: Point3) -> Face {
    let q = [dot(r[0], p), dot(r[1], p), dot(r[2], p)];
    let a = (0..3).max_by(|&i, &j| q[i].abs().total_cmp(&q[j].abs())).unwrap();
    (2 * a + (q[a] > 0.0) as usize) as Face
}

fn raw_labels(centers: &[Point3], r: &[[f64; 3]; 3]) -> Vec<Face> {
    centers.iter().map(|&c| face_of_direction(r, c)).collect()
}

fn min_area_fraction(label: &[Face], area: &[f64]) -> f64 {
    let mut per = [0.0; 6];
    for (l, a) in label.iter().zip(area) {
        per[*l as usize] += a;
    }
    let total: f64 = per.iter().sum();
    per.iter().fold(f64::INFINITY, |m, &a| m.min(a / total))
}

/// Island merging and vertex fixes until both are stable (or a bounded number of rounds;
/// whatever is left is caught by the validation).
fn cleanup(v: &[Point3], f: &[[u32; 3]], he: &HalfEdges, area: &[f64], label: &mut [Face]) {
    for _ in 0..20 {
        merge_islands(v, f, he, area, label);
        if !fix_vertices(he, label) {
            break;
        }
    }
}

/// Connected components of same-label triangles: (component id #F, component count).
fn components(he: &HalfEdges, label: &[Face]) -> (Vec<u32>, usize) {
    let n = label.len();
    let mut comp = vec![u32::MAX; n];
    let mut count = 0;
    let mut stack = Vec::new();
    for s in 0..n {
        if comp[s] != u32::MAX {
            continue;
        }
        comp[s] = count as u32;
        stack.push(s);
        while let Some(t) = stack.pop() {
            for k in 0..3 {
                let u = tri_of(he.twin[3 * t + k]);
                if comp[u] == u32::MAX && label[u] == label[t] {
                    comp[u] = count as u32;
                    stack.push(u);
                }
            }
        }
        count += 1;
    }
    (comp, count)
}

/// Keeps the largest component (by area) of each label; every other component takes the
/// neighbouring label with which it shares the longest boundary.
fn merge_islands(v: &[Point3], f: &[[u32; 3]], he: &HalfEdges, area: &[f64], label: &mut [Face]) {
    loop {
        let (comp, count) = components(he, label);
        let mut comp_area = vec![0.0; count];
        let mut comp_label = vec![0u8; count];
        for t in 0..f.len() {
            comp_area[comp[t] as usize] += area[t];
            comp_label[comp[t] as usize] = label[t];
        }
        let mut largest = [usize::MAX; 6];
        for c in 0..count {
            let l = comp_label[c] as usize;
            if largest[l] == usize::MAX || comp_area[c] > comp_area[largest[l]] {
                largest[l] = c;
            }
        }
        let mut islands: Vec<usize> = (0..count).filter(|&c| largest[comp_label[c] as usize] != c).collect();
        if islands.is_empty() {
            return;
        }
        islands.sort_by(|&a, &b| comp_area[a].total_cmp(&comp_area[b]));
        // Triangles of each component, contiguous.
        let mut order: Vec<u32> = (0..f.len() as u32).collect();
        order.sort_unstable_by_key(|&t| comp[t as usize]);
        let mut start = vec![0usize; count + 1];
        for &t in &order {
            start[comp[t as usize] as usize + 1] += 1;
        }
        for c in 0..count {
            start[c + 1] += start[c];
        }
        let mut touched = vec![false; count];
        for &c in &islands {
            let tris = &order[start[c]..start[c + 1]];
            let mut shared = [0.0; 6];
            let mut blocked = false;
            for &t in tris {
                for k in 0..3 {
                    let h = 3 * t + k;
                    let u = tri_of(he.twin[h as usize]);
                    if comp[u] as usize != c {
                        blocked |= touched[comp[u] as usize];
                        shared[label[u] as usize] += length(v, tail(f, h), head(f, h));
                    }
                }
            }
            if blocked {
                continue;
            }
            let own = comp_label[c] as usize;
            let best = (0..6).filter(|&l| l != own).max_by(|&a, &b| shared[a].total_cmp(&shared[b])).unwrap();
            if shared[best] <= 0.0 {
                continue;
            }
            for &t in tris {
                label[t as usize] = best as Face;
            }
            touched[c] = true;
        }
    }
}

/// Label runs around vertex v in counter-clockwise order: (label, triangle count, first
/// half-edge of the run).
fn runs(he: &HalfEdges, label: &[Face], v: u32) -> Vec<(Face, usize, u32)> {
    let fan: Vec<u32> = he.fan(v).collect();
    let n = fan.len();
    let lab = |i: usize| label[tri_of(fan[i % n])];
    let Some(s) = (0..n).find(|&i| lab(i) != lab(i + n - 1)) else {
        return vec![(lab(0), n, fan[0])];
    };
    let mut out: Vec<(Face, usize, u32)> = Vec::new();
    for i in s..s + n {
        match out.last_mut() {
            Some(r) if r.0 == lab(i) => r.1 += 1,
            _ => out.push((lab(i), 1, fan[i % n])),
        }
    }
    out
}

fn bad_runs(r: &[(Face, usize, u32)]) -> bool {
    if r.len() > 3 {
        return true;
    }
    (0..r.len()).any(|i| (i + 1..r.len()).any(|j| r[i].0 == r[j].0))
}

/// At a vertex where a region is pinched or four or more labels meet, the smallest run of
/// triangles takes the label of the run before it. Returns whether anything changed.
fn fix_vertices(he: &HalfEdges, label: &mut [Face]) -> bool {
    let mut changed = false;
    for v in 0..he.out.len() as u32 {
        for _ in 0..8 {
            let r = runs(he, label, v);
            if !bad_runs(&r) {
                break;
            }
            let i = (0..r.len()).min_by_key(|&i| r[i].1).unwrap();
            let to = r[(i + r.len() - 1) % r.len()].0;
            let mut h = r[i].2;
            for _ in 0..r[i].1 {
                label[tri_of(h)] = to;
                h = he.twin[prev(h) as usize];
            }
            changed = true;
        }
    }
    changed
}

/// Checks the labelling against the cube's combinatorics; returns the corner vertices and
/// the twelve curves, or why it is not valid.
fn validate_labels(f: &[[u32; 3]], he: &HalfEdges, label: &[Face]) -> std::result::Result<([u32; 8], Vec<Curve>), String> {
    let (_, count) = components(he, label);
    let mut present = [false; 6];
    for &l in label {
        present[l as usize] = true;
    }
    if count != 6 || !present.iter().all(|&p| p) {
        return Err(format!("{count} regions instead of one per cube face"));
    }
    for h in 0..he.twin.len() {
        if label[h / 3] == cube::opposite(label[tri_of(he.twin[h])]) {
            return Err("opposite cube faces touch".into());
        }
    }
    let mut corners = [u32::MAX; 8];
    for vi in 0..he.out.len() as u32 {
        let r = runs(he, label, vi);
        if bad_runs(&r) {
            return Err("a pinched vertex or one where four patches meet".into());
        }
        if r.len() == 3 {
            let c = r.iter().fold(0usize, |c, x| c | (cube::side(x.0) as usize) << cube::axis(x.0));
            if corners[c] != u32::MAX {
                return Err("two vertices claim the same cube corner".into());
            }
            let [a, b, d] = [r[0].0, r[1].0, r[2].0].map(cube::normal);
            if dot(a, cross(b, d)) <= 0.0 {
                return Err("a corner with the patches in mirrored order".into());
            }
            corners[c] = vi;
        }
    }
    if corners.iter().any(|&c| c == u32::MAX) {
        return Err("fewer than eight corners".into());
    }
    // Each region a disk: Euler characteristic V - E + F = 1.
    for l in 0..6u8 {
        let mut verts = std::collections::HashSet::new();
        let (mut nf, mut nb) = (0i64, 0i64);
        for t in (0..f.len()).filter(|&t| label[t] == l) {
            nf += 1;
            for k in 0..3 {
                verts.insert(f[t][k]);
                if label[tri_of(he.twin[3 * t + k])] != l {
                    nb += 1;
                }
            }
        }
        let ne = (3 * nf + nb) / 2;
        if verts.len() as i64 - ne + nf != 1 {
            return Err(format!("patch {l} is not a disk"));
        }
    }
    let mut curves = Vec::with_capacity(12);
    for (a, b) in cube::adjacent_pairs() {
        curves.push(trace_curve(f, he, label, &corners, a, b)?);
    }
    Ok((corners, curves))
}

/// The boundary between patches a and b as a vertex path from corner to corner.
fn trace_curve(f: &[[u32; 3]], he: &HalfEdges, label: &[Face], corners: &[u32; 8], a: Face, b: Face) -> std::result::Result<Curve, String> {
    // Half-edges with a on their left and b on their right form a directed path.
    let mut next_of = std::collections::HashMap::new();
    for h in 0..he.twin.len() as u32 {
        if label[tri_of(h)] == a && label[tri_of(he.twin[h as usize])] == b {
            if next_of.insert(tail(f, h), head(f, h)).is_some() {
                return Err(format!("the boundary between patches {a} and {b} branches"));
            }
        }
    }
    let (free, cs) = cube::edge_of(a, b);
    let (c0, c1) = (corners[cs[0]], corners[cs[1]]);
    let (start, end) = if next_of.contains_key(&c0) { (c0, c1) } else { (c1, c0) };
    let mut path = vec![start];
    let mut cur = start;
    while cur != end {
        match next_of.get(&cur) {
            Some(&n) if path.len() <= next_of.len() => {
                path.push(n);
                cur = n;
            }
            _ => return Err(format!("the boundary between patches {a} and {b} is not one path between its corners")),
        }
    }
    if path.len() - 1 != next_of.len() {
        return Err(format!("the boundary between patches {a} and {b} is not one path between its corners"));
    }
    if start != c0 {
        path.reverse();
    }
    Ok(Curve { faces: (a, b), free_axis: free, vertices: path })
}

/// Per-vertex bit set of the labels of its triangles.
fn label_masks(n: usize, f: &[[u32; 3]], label: &[Face]) -> Vec<u8> {
    let mut m = vec![0u8; n];
    for (t, tri) in f.iter().enumerate() {
        for &i in tri {
            m[i as usize] |= 1 << label[t];
        }
    }
    m
}

/// Splits at its midpoint every interior edge of a patch whose ends lie on one side of the
/// patch's square (a corner lies on two sides), until none is left.
fn split_dividing_edges(d: &mut Decomposition) -> Result<()> {
    loop {
        let he = HalfEdges::new(d.v.len(), &d.f)?;
        let mask = label_masks(d.v.len(), &d.f, &d.label);
        let mut used = vec![false; d.f.len()];
        let mut todo = Vec::new();
        for h in 0..3 * d.f.len() as u32 {
            let g = he.twin[h as usize];
            let (t, u) = (tri_of(h), tri_of(g));
            let l = d.label[t];
            if h > g || d.label[u] != l || used[t] || used[u] {
                continue;
            }
            let (a, b) = (tail(&d.f, h) as usize, head(&d.f, h) as usize);
            if mask[a] & mask[b] & !(1u8 << l) != 0 {
                used[t] = true;
                used[u] = true;
                todo.push(h);
            }
        }
        if todo.is_empty() {
            return Ok(());
        }
        for h in todo {
            let g = he.twin[h as usize];
            let (t, u) = (tri_of(h), tri_of(g));
            let (k, kg) = ((h % 3) as usize, (g % 3) as usize);
            let (a, b) = (d.f[t][k], d.f[t][(k + 1) % 3]);
            let c = d.f[t][(k + 2) % 3];
            let e = d.f[u][(kg + 2) % 3];
            let m = d.v.len() as u32;
            let (pa, pb) = (d.v[a as usize], d.v[b as usize]);
            d.v.push([0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1]), 0.5 * (pa[2] + pb[2])]);
            d.f[t] = [a, m, c];
            d.f.push([m, b, c]);
            d.f[u] = [b, m, e];
            d.f.push([m, a, e]);
            d.parent.push(d.parent[t]);
            d.parent.push(d.parent[u]);
            d.label.push(d.label[t]);
            d.label.push(d.label[u]);
            d.splits += 1;
        }
    }
}

/// Surface area of each patch over the total (6 entries).
pub fn patch_area_fractions(v: &[Point3], f: &[[u32; 3]], label: &[Face]) -> [f64; 6] {
    let mut per = [0.0; 6];
    for (t, l) in f.iter().zip(label) {
        per[*l as usize] += tri_area(v, t);
    }
    let total: f64 = per.iter().sum();
    per.map(|a| a / total)
}

fn length(v: &[Point3], a: u32, b: u32) -> f64 {
    norm(sub(v[a as usize], v[b as usize]))
}
