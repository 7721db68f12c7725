//! Hole filling after Liepa ("Filling holes in meshes", SGP 2003): each boundary loop is
//! triangulated by dynamic programming (minimise the largest dihedral angle, then the area),
//! the patch is refined until its edge lengths match the surrounding mesh (centroid splits and
//! Delaunay-like edge flips), and the new vertices are faired (uniform bi-Laplacian = 0, the
//! surrounding mesh fixed), so the patch continues the surface smoothly.

use super::report::FilledHole;
use super::topology::{vertex_faces, Edges};
use super::SurfaceMesh;
use crate::error::{MeccanoError, Result};
use crate::geometry::{cross, dot, norm, sub, Point3};
use std::collections::{BTreeMap, HashMap, HashSet};

/// Largest loop the O(n^3) triangulation accepts (about 10^8 steps, 24 MB).
pub const MAX_HOLE_EDGES: usize = 1000;

/// Closes every loop of `loops` (vertex indices into `s`, walked in the direction of their faces,
/// as [`super::topology::boundary_loops`] gives them). `s` must be manifold and consistently
/// oriented. Output: the surface with the patches appended (new vertices after the old ones, new
/// faces after the old ones, oriented like their surroundings) and one record per hole.
pub fn fill_holes(s: &SurfaceMesh, loops: &[Vec<u32>]) -> Result<(SurfaceMesh, Vec<FilledHole>)> {
    let edges = Edges::new(&s.f);
    let sigma = mean_edge_lengths(s, &edges);
    let mut out = s.clone();
    let mut holes = Vec::new();
    let mut new_vertices: Vec<u32> = Vec::new();
    for l in loops {
        check_loop(s, &edges, l)?;
        // Reversed: the patch must traverse each loop edge against its existing face.
        let p: Vec<u32> = l.iter().rev().copied().collect();
        let tris = triangulate_loop(s, &edges, &p);
        let (v0, f0) = (out.v.len(), out.f.len());
        let mut sig: HashMap<u32, f64> = p.iter().map(|&i| (i, sigma[i as usize])).collect();
        let patch = refine(&mut out.v, &mut sig, tris, &edges);
        out.f.extend(patch);
        new_vertices.extend(v0 as u32..out.v.len() as u32);
        holes.push(FilledHole { boundary_edges: l.len(), new_vertices: out.v.len() - v0, new_faces: out.f.len() - f0 });
    }
    fair(&mut out, &new_vertices)?;
    Ok((out, holes))
}

/// A loop must be closed and simple, with every edge on the boundary.
fn check_loop(s: &SurfaceMesh, edges: &Edges, l: &[u32]) -> Result<()> {
    let fail = |why: &str| {
        let p = s.v[l[0] as usize];
        Err(MeccanoError::InvalidInput(format!(
            "the boundary loop through vertex {} at ({}, {}, {}) {why}",
            l[0], p[0], p[1], p[2]
        )))
    };
    if l.len() < 3 {
        return fail("has fewer than 3 edges");
    }
    if l.len() > MAX_HOLE_EDGES {
        return fail(&format!("has {} edges; holes of more than {MAX_HOLE_EDGES} edges are not filled", l.len()));
    }
    let distinct: HashSet<u32> = l.iter().copied().collect();
    if distinct.len() != l.len() {
        return fail("passes through a vertex twice (two holes touch there)");
    }
    for k in 0..l.len() {
        let closed = edges.find(l[k], l[(k + 1) % l.len()]).is_some_and(|e| edges.faces_of(e).len() == 1);
        if !closed {
            return fail("is not a closed chain of boundary edges");
        }
    }
    Ok(())
}

/// For each vertex, the mean length of its edges (0 for isolated vertices).
fn mean_edge_lengths(s: &SurfaceMesh, edges: &Edges) -> Vec<f64> {
    let mut sum = vec![0.0; s.v.len()];
    let mut count = vec![0u32; s.v.len()];
    for &[a, b] in &edges.edges {
        let len = norm(sub(s.v[a as usize], s.v[b as usize]));
        for i in [a, b] {
            sum[i as usize] += len;
            count[i as usize] += 1;
        }
    }
    sum.iter().zip(&count).map(|(s, &c)| if c > 0 { s / c as f64 } else { 0.0 }).collect()
}

fn normal(a: Point3, b: Point3, c: Point3) -> Point3 {
    cross(sub(b, a), sub(c, a))
}

/// Angle between the normals of two triangles (0 = coplanar, same orientation).
fn dihedral(n1: Point3, n2: Point3) -> f64 {
    let c = dot(n1, n2) / (norm(n1) * norm(n2));
    if c.is_finite() {
        c.clamp(-1.0, 1.0).acos()
    } else {
        std::f64::consts::PI
    }
}

/// Liepa's weight of a partial triangulation: (largest dihedral angle, total area), compared
/// lexicographically.
#[derive(Clone, Copy, PartialEq, PartialOrd)]
struct Weight(f64, f64);

/// Triangulates loop p (#n, oriented so that triangles (p_i, p_m, p_j), i < m < j, agree with the
/// surrounding faces) by dynamic programming over all triangulations: O(n^3) time, O(n^2) memory.
/// Output: the n - 2 triangles.
fn triangulate_loop(s: &SurfaceMesh, edges: &Edges, p: &[u32]) -> Vec<[u32; 3]> {
    let n = p.len();
    let x = |i: usize| s.v[p[i] as usize];
    // Third vertex of the existing face across loop edge (p_i, p_{i+1 mod n}).
    let outside: Vec<Point3> = (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            let t = edges.find(a, b).map(|e| edges.faces_of(e)[0]).unwrap_or(0);
            let tri = s.f[t as usize];
            let c = tri.iter().copied().find(|&k| k != a && k != b).unwrap_or(a);
            s.v[c as usize]
        })
        .collect();
    let idx = |i: usize, j: usize| i * n + j;
    let mut w = vec![Weight(0.0, 0.0); n * n];
    let mut best = vec![u32::MAX; n * n];
    // Normal of the triangle on the far side of edge (i, j) inside the sub-polygon i..j
    // (its existing face for a loop edge), oriented like the patch.
    let far_normal = |best: &[u32], i: usize, j: usize| -> Point3 {
        if j == i + 1 {
            // Existing face (p_j, p_i, o) traverses the edge the other way round.
            normal(x(j), x(i), outside[i])
        } else {
            let m = best[idx(i, j)] as usize;
            normal(x(i), x(m), x(j))
        }
    };
    for len in 2..n {
        for i in 0..n - len {
            let j = i + len;
            let mut best_w = Weight(f64::INFINITY, f64::INFINITY);
            let mut best_m = i + 1;
            for m in i + 1..j {
                let nt = normal(x(i), x(m), x(j));
                let angle = dihedral(nt, far_normal(&best, i, m)).max(dihedral(nt, far_normal(&best, m, j)));
                let mut angle = angle.max(w[idx(i, m)].0).max(w[idx(m, j)].0);
                if i == 0 && j == n - 1 {
                    angle = angle.max(dihedral(nt, normal(x(0), x(n - 1), outside[n - 1])));
                }
                let cand = Weight(angle, w[idx(i, m)].1 + w[idx(m, j)].1 + 0.5 * norm(nt));
                if cand < best_w {
                    best_w = cand;
                    best_m = m;
                }
            }
            w[idx(i, j)] = best_w;
            best[idx(i, j)] = best_m as u32;
        }
    }
    let mut tris = Vec::with_capacity(n - 2);
    let mut stack = vec![(0usize, n - 1)];
    while let Some((i, j)) = stack.pop() {
        if j <= i + 1 {
            continue;
        }
        let m = best[idx(i, j)] as usize;
        tris.push([p[i], p[m], p[j]]);
        stack.push((i, m));
        stack.push((m, j));
    }
    tris
}

/// Liepa's refinement: split a triangle at its centroid while sqrt(2) times the centroid's
/// distance to each corner exceeds both the corner's and the centroid's target length `sig`,
/// then flip interior edges that are not locally Delaunay. New vertices are appended to V.
fn refine(v: &mut Vec<Point3>, sig: &mut HashMap<u32, f64>, mut tris: Vec<[u32; 3]>, mesh_edges: &Edges) -> Vec<[u32; 3]> {
    const ALPHA: f64 = std::f64::consts::SQRT_2;
    for _ in 0..60 {
        let mut split = false;
        let mut next = Vec::with_capacity(tris.len());
        for &[a, b, c] in &tris {
            let (pa, pb, pc) = (v[a as usize], v[b as usize], v[c as usize]);
            let x = [0, 1, 2].map(|k| (pa[k] + pb[k] + pc[k]) / 3.0);
            let sx = (sig[&a] + sig[&b] + sig[&c]) / 3.0;
            let big = [(a, pa), (b, pb), (c, pc)].iter().all(|&(i, p)| {
                let d = ALPHA * norm(sub(x, p));
                d > sx && d > sig[&i]
            });
            if big {
                let xi = v.len() as u32;
                v.push(x);
                sig.insert(xi, sx);
                next.extend([[a, b, xi], [b, c, xi], [c, a, xi]]);
                split = true;
            } else {
                next.push([a, b, c]);
            }
        }
        tris = next;
        relax(v, &mut tris, mesh_edges);
        if !split {
            break;
        }
    }
    tris
}

/// Flips interior patch edges whose opposite angles sum to more than pi (not locally Delaunay),
/// unless the new edge already exists or a new triangle would turn against the old pair.
fn relax(v: &[Point3], tris: &mut [[u32; 3]], mesh_edges: &Edges) {
    let key = |a: u32, b: u32| if a < b { (a, b) } else { (b, a) };
    for _ in 0..100 {
        let mut by_edge: HashMap<(u32, u32), Vec<usize>> = HashMap::new();
        for (t, tri) in tris.iter().enumerate() {
            for k in 0..3 {
                by_edge.entry(key(tri[k], tri[(k + 1) % 3])).or_default().push(t);
            }
        }
        let mut flipped = false;
        let mut touched = vec![false; tris.len()];
        let mut order: Vec<(u32, u32)> = by_edge.keys().copied().collect();
        order.sort_unstable();
        for e in order {
            let ts = &by_edge[&e];
            if ts.len() != 2 || touched[ts[0]] || touched[ts[1]] {
                continue;
            }
            let (t1, t2) = (ts[0], ts[1]);
            // Rotate so t1 = (a, b, c) and t2 = (b, a, d).
            let Some(r1) = rotate_to(tris[t1], e.0, e.1).or_else(|| rotate_to(tris[t1], e.1, e.0)) else { continue };
            let [a, b, c] = r1;
            let Some([_, _, d]) = rotate_to(tris[t2], b, a) else { continue };
            if by_edge.contains_key(&key(c, d)) || mesh_edges.find(c, d).is_some() {
                continue;
            }
            let (pa, pb, pc, pd) = (v[a as usize], v[b as usize], v[c as usize], v[d as usize]);
            let angle = |o: Point3, p: Point3, q: Point3| dihedral(sub(p, o), sub(q, o));
            if angle(pc, pa, pb) + angle(pd, pa, pb) <= std::f64::consts::PI + 1e-12 {
                continue;
            }
            let old = normal(pa, pb, pc);
            let old = [0, 1, 2].map(|k| old[k] + normal(pb, pa, pd)[k]);
            let (n1, n2) = (normal(pa, pd, pc), normal(pd, pb, pc));
            if dot(n1, old) <= 0.0 || dot(n2, old) <= 0.0 {
                continue;
            }
            tris[t1] = [a, d, c];
            tris[t2] = [d, b, c];
            touched[t1] = true;
            touched[t2] = true;
            flipped = true;
        }
        if !flipped {
            break;
        }
    }
}

/// Triangle t rotated to start with the directed edge a -> b, if it has it.
fn rotate_to(t: [u32; 3], a: u32, b: u32) -> Option<[u32; 3]> {
    (0..3).map(|k| [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]).find(|r| r[0] == a && r[1] == b)
}

/// Fairing: positions of `free` vertices solving (L^2 x)_i = 0 for each free i, with L the
/// uniform (umbrella) Laplacian of the whole surface and all other vertices fixed. Sparse LU.
fn fair(s: &mut SurfaceMesh, free: &[u32]) -> Result<()> {
    use faer::linalg::solvers::Solve;
    use faer::sparse::{SparseColMat, Triplet};
    if free.is_empty() {
        return Ok(());
    }
    let (offsets, vf) = vertex_faces(s.v.len(), &s.f);
    let neighbours = |i: u32| -> Vec<u32> {
        let mut nb: Vec<u32> = vf[offsets[i as usize] as usize..offsets[i as usize + 1] as usize]
            .iter()
            .flat_map(|&t| s.f[t as usize])
            .filter(|&k| k != i)
            .collect();
        nb.sort_unstable();
        nb.dedup();
        nb
    };
    let col: HashMap<u32, usize> = free.iter().enumerate().map(|(c, &i)| (i, c)).collect();
    let mut triplets = Vec::new();
    let mut rhs = faer::Mat::<f64>::zeros(free.len(), 3);
    for (r, &i) in free.iter().enumerate() {
        // Ordered by vertex, so the right-hand side sums its terms in one order: a hashed map's
        // order changes from call to call and with it the last bits of the patch.
        let mut coef: BTreeMap<u32, f64> = BTreeMap::new();
        // Adds w L_j: w/d_j on each neighbour of j, -w on j.
        let add_laplacian = |j: u32, w: f64, coef: &mut BTreeMap<u32, f64>| {
            let nb = neighbours(j);
            for &k in &nb {
                *coef.entry(k).or_insert(0.0) += w / nb.len() as f64;
            }
            *coef.entry(j).or_insert(0.0) -= w;
        };
        let nb = neighbours(i);
        for &j in &nb {
            add_laplacian(j, 1.0 / nb.len() as f64, &mut coef);
        }
        add_laplacian(i, -1.0, &mut coef);
        for (k, c) in coef {
            match col.get(&k) {
                Some(&ck) => triplets.push(Triplet::new(r, ck, c)),
                None => {
                    for d in 0..3 {
                        rhs[(r, d)] -= c * s.v[k as usize][d];
                    }
                }
            }
        }
    }
    let n = free.len();
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &triplets)
        .map_err(|e| MeccanoError::InvalidInput(format!("hole fairing: cannot assemble the system ({e:?})")))?;
    let lu = a.sp_lu().map_err(|e| MeccanoError::InvalidInput(format!("hole fairing: singular system ({e:?})")))?;
    let x = lu.solve(&rhs);
    for (r, &i) in free.iter().enumerate() {
        let p = [x[(r, 0)], x[(r, 1)], x[(r, 2)]];
        if !p.iter().all(|c| c.is_finite()) {
            return Err(MeccanoError::InvalidInput("hole fairing produced non-finite positions".into()));
        }
        s.v[i as usize] = p;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::intake::{intake, IntakeOptions};
    use crate::surface::report::DefectKind;
    use crate::surface::topology::boundary_loops;

    /// A UV sphere (genus 0) with `rings` latitude rings of `seg` vertices, outward oriented.
    fn sphere(rings: usize, seg: usize) -> SurfaceMesh {
        let mut v = vec![[0.0, 0.0, 1.0]];
        for r in 1..=rings {
            let th = std::f64::consts::PI * r as f64 / (rings + 1) as f64;
            for k in 0..seg {
                let ph = std::f64::consts::TAU * k as f64 / seg as f64;
                v.push([th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()]);
            }
        }
        v.push([0.0, 0.0, -1.0]);
        let south = (v.len() - 1) as u32;
        let id = |r: usize, k: usize| (1 + (r - 1) * seg + k % seg) as u32;
        let mut f = Vec::new();
        for k in 0..seg {
            f.push([0, id(1, k), id(1, k + 1)]);
            f.push([south, id(rings, k + 1), id(rings, k)]);
        }
        for r in 1..rings {
            for k in 0..seg {
                f.push([id(r, k), id(r + 1, k), id(r + 1, k + 1)]);
                f.push([id(r, k), id(r + 1, k + 1), id(r, k + 1)]);
            }
        }
        SurfaceMesh { v, f }
    }

    #[test]
    fn sphere_fixture_is_valid() {
        let s = sphere(12, 24);
        let fi: Vec<[i64; 3]> = s.f.iter().map(|t| t.map(|k| k as i64)).collect();
        let r = intake(&s.v, &fi, &IntakeOptions::default()).report;
        assert!(r.is_valid(), "{:?}", r.defects);
        assert!(r.signed_volume > 0.0);
    }

    #[test]
    fn two_holes_in_a_sphere_are_closed_into_a_valid_genus_0_surface() {
        let s = sphere(16, 32);
        // Cut a cap (everything above z = 0.6) and a side window.
        let keep: Vec<[u32; 3]> = s
            .f
            .iter()
            .copied()
            .filter(|t| {
                let c = t.map(|k| s.v[k as usize]);
                let z = (c[0][2] + c[1][2] + c[2][2]) / 3.0;
                let x = (c[0][0] + c[1][0] + c[2][0]) / 3.0;
                z < 0.6 && !(x > 0.8 && z.abs() < 0.25)
            })
            .collect();
        let fi: Vec<[i64; 3]> = keep.iter().map(|t| t.map(|k| k as i64)).collect();
        let opts = IntakeOptions { fill_holes: true, ..IntakeOptions::default() };
        let before = intake(&s.v, &fi, &IntakeOptions::default()).report;
        assert_eq!(before.count(DefectKind::Boundary), 2);
        let after = intake(&s.v, &fi, &opts);
        let r = &after.report;
        assert!(r.is_valid(), "{:?}", r.defects);
        assert_eq!((r.genus, r.boundary_edges, r.self_intersections), (Some(0), 0, Some(0)));
        assert_eq!(r.filled_holes.len(), 2);
        assert!(r.filled_holes.iter().all(|h| h.new_vertices > 0), "{:?}", r.filled_holes);
        // Patch edges are about as long as the surrounding ones, and the patch stays near the
        // sphere it replaces (fairing continues the curvature rather than spanning flat).
        let out = &after.surface;
        let is_new = |i: u32| after.input_vertex[i as usize] == u32::MAX;
        let new: Vec<usize> = (0..out.v.len()).filter(|&i| is_new(i as u32)).collect();
        let radius_err = new.iter().map(|&i| (norm(out.v[i]) - 1.0).abs()).fold(0.0, f64::max);
        assert!(radius_err < 0.15, "patch strays {radius_err} from the sphere");
        let e = Edges::new(&out.f);
        let (mut old_len, mut new_len, mut no, mut nn) = (0.0, 0.0, 0, 0);
        for &[a, b] in &e.edges {
            let l = norm(sub(out.v[a as usize], out.v[b as usize]));
            if is_new(a) || is_new(b) {
                new_len += l;
                nn += 1;
            } else {
                old_len += l;
                no += 1;
            }
        }
        let ratio = (new_len / nn as f64) / (old_len / no as f64);
        assert!((0.6..1.6).contains(&ratio), "patch edges {ratio} times the surrounding length");
    }

    #[test]
    fn filling_the_same_holes_twice_gives_the_same_bits() {
        let s = sphere(16, 32);
        let f: Vec<[u32; 3]> = s.f.iter().copied().filter(|t| t.iter().map(|&k| s.v[k as usize][2]).sum::<f64>() < 1.8).collect();
        let l = boundary_loops(&f, &Edges::new(&f));
        let once = fill_holes(&SurfaceMesh { v: s.v.clone(), f: f.clone() }, &l).unwrap().0;
        for _ in 0..5 {
            let again = fill_holes(&SurfaceMesh { v: s.v.clone(), f: f.clone() }, &l).unwrap().0;
            assert_eq!(again.f, once.f);
            let same = again.v.iter().zip(&once.v).all(|(a, b)| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
            assert!(same, "the patch's vertices differ between two fillings of the same holes");
        }
    }

    #[test]
    fn a_triangular_hole_gets_one_triangle() {
        let s = sphere(4, 6);
        let mut f = s.f.clone();
        let removed = f.remove(7);
        let l = boundary_loops(&f, &Edges::new(&f));
        let (out, holes) = fill_holes(&SurfaceMesh { v: s.v.clone(), f: f.clone() }, &l).unwrap();
        assert_eq!(holes[0].new_faces, 1);
        let added = *out.f.last().unwrap();
        let rotations: Vec<[u32; 3]> = (0..3).map(|k| [removed[k], removed[(k + 1) % 3], removed[(k + 2) % 3]]).collect();
        assert!(rotations.contains(&added), "{added:?} does not restore {removed:?}");
    }
}
