//! The exact distance between the mesh boundary and the surface, face by face.
//!
//! A boundary face F of the meccano mesh (a triangle in a plane of the meccano's boundary) goes
//! onto the solid as L(F), the linear interpolation of its mapped corners; the surface over F is
//! Pi(F), and Pi is linear on each map triangle (an input triangle's image in the meccano).
//! Both are linear on every cell of the overlay of F with the map triangles, so |Pi(u) - L(u)|,
//! the norm of an affine function on each cell, is largest at a cell corner: a corner of F
//! (where it is 0), a map vertex inside F, or a crossing of a map edge with an edge of F.
//! [`ErrorIndex::face_error`] takes the maximum over those points: e(F) = max over u in F of
//! |Pi(u) - L(u)|, exactly (up to rounding). Every point of L(F) is within e(F) of the surface
//! point Pi(u) and every point of Pi(F) within e(F) of L(u), so the largest e(F) over the
//! boundary bounds the two-sided Hausdorff distance between the mesh boundary and the surface.
//!
//! A map without pieces (an analytic one) is measured at sample points of F instead (the 7
//! Gauss points, the edge midpoints): an estimate, not a bound.

use super::approximation::GAUSS_7;
use crate::geometry::{norm, sub, Point3};
use crate::param::boundary_map::BoundaryMap;
use crate::error::Result;
use rstar::primitives::{GeomWithData, Rectangle};
use rstar::{RTree, AABB};
use std::collections::{HashMap, HashSet};

type Plane = (usize, i64);

/// The map triangles of each plane of the meccano's boundary, by their boxes in the plane's
/// two other coordinates.
pub struct ErrorIndex<'a> {
    map: &'a dyn BoundaryMap,
    /// Per map vertex: its point in the plane's two coordinates is taken from `meccano`.
    meccano: &'a [Point3],
    surface: &'a [Point3],
    triangles: &'a [[u32; 3]],
    planes: HashMap<Plane, RTree<GeomWithData<Rectangle<[f64; 2]>, u32>>>,
    /// Per map triangle: which of its corners (bits 0-2) and edges j -> j+1 (bits 3-5) it
    /// measures. Each map vertex and edge of a plane is owned by one triangle of the plane (its
    /// first), so a face visits each once instead of once per incident triangle.
    owns: Vec<u8>,
    /// Whether the map is piecewise linear (the error is exact) or analytic (sampled).
    pub exact: bool,
}

/// The two in-plane coordinates of a meccano point on the plane normal to `axis`.
#[inline]
fn in_plane(q: Point3, axis: usize) -> [f64; 2] {
    [q[(axis + 1) % 3], q[(axis + 2) % 3]]
}

/// The plane (axis, integer coordinate) all three points lie in, within `tol`.
fn plane_of(p: &[Point3; 3], tol: f64) -> Option<Plane> {
    (0..3).find_map(|a| {
        let c = p[0][a].round();
        p.iter().all(|q| (q[a] - c).abs() <= tol).then_some((a, c as i64))
    })
}

#[inline]
fn cross2(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[inline]
fn sub2(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

#[inline]
fn lerp(a: Point3, b: Point3, s: f64) -> Point3 {
    [0, 1, 2].map(|k| a[k] + s * (b[k] - a[k]))
}

impl<'a> ErrorIndex<'a> {
    pub fn new(map: &'a dyn BoundaryMap) -> ErrorIndex<'a> {
        let Some(pieces) = map.pieces() else {
            return ErrorIndex { map, meccano: &[], surface: &[], triangles: &[], planes: HashMap::new(), owns: Vec::new(), exact: false };
        };
        let mut per: HashMap<Plane, Vec<GeomWithData<Rectangle<[f64; 2]>, u32>>> = HashMap::new();
        for (t, tri) in pieces.triangles.iter().enumerate() {
            let q = tri.map(|i| pieces.meccano[i as usize]);
            let Some(plane) = plane_of(&q, 1e-12) else { continue };
            let p = q.map(|x| in_plane(x, plane.0));
            let lo = [0, 1].map(|k| p[0][k].min(p[1][k]).min(p[2][k]));
            let hi = [0, 1].map(|k| p[0][k].max(p[1][k]).max(p[2][k]));
            per.entry(plane).or_default().push(GeomWithData::new(Rectangle::from_corners(lo, hi), t as u32));
        }
        let mut owns = vec![0u8; pieces.triangles.len()];
        for list in per.values() {
            let (mut vertices, mut edges) = (HashSet::new(), HashSet::new());
            // In the order of the map's triangles, so the owner does not depend on the hash.
            let mut ts: Vec<u32> = list.iter().map(|g| g.data).collect();
            ts.sort_unstable();
            for t in ts {
                let tri = pieces.triangles[t as usize];
                for j in 0..3 {
                    let (a, b) = (tri[j], tri[(j + 1) % 3]);
                    if vertices.insert(a) {
                        owns[t as usize] |= 1 << j;
                    }
                    if edges.insert((a.min(b), a.max(b))) {
                        owns[t as usize] |= 8 << j;
                    }
                }
            }
        }
        let planes = per.into_iter().map(|(k, v)| (k, RTree::bulk_load(v))).collect();
        ErrorIndex { map, meccano: pieces.meccano, surface: pieces.surface, triangles: pieces.triangles, planes, owns, exact: true }
    }

    /// e(F) = max over u in F of |Pi(u) - L(u)| for the meccano boundary triangle `tri` whose
    /// corners the mesh places at `p` (L interpolates `p`; p = Pi(tri) for the mesh the method
    /// builds, any placement is measured as given).
    pub fn face_error(&self, tri: [Point3; 3], p: [Point3; 3]) -> Result<f64> {
        if !self.exact {
            return self.sampled_error(tri, p);
        }
        let Some(plane) = plane_of(&tri, 0.0) else { return Ok(0.0) };
        let Some(tree) = self.planes.get(&plane) else { return Ok(0.0) };
        let c = tri.map(|q| in_plane(q, plane.0));
        let det = cross2(sub2(c[1], c[0]), sub2(c[2], c[0]));
        if det == 0.0 {
            return Ok(0.0);
        }
        let lo = [0, 1].map(|k| c[0][k].min(c[1][k]).min(c[2][k]));
        let hi = [0, 1].map(|k| c[0][k].max(c[1][k]).max(c[2][k]));
        let pad = 1e-12 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let bary = |x: [f64; 2]| {
            let l1 = cross2(sub2(x, c[0]), sub2(c[2], c[0])) / det;
            let l2 = cross2(sub2(c[1], c[0]), sub2(x, c[0])) / det;
            [1.0 - l1 - l2, l1, l2]
        };
        let at = |l: [f64; 3]| [0, 1, 2].map(|k| l[0] * p[0][k] + l[1] * p[1][k] + l[2] * p[2][k]);
        let mut e: f64 = 0.0;
        let envelope = AABB::from_corners([lo[0] - pad, lo[1] - pad], [hi[0] + pad, hi[1] + pad]);
        for hit in tree.locate_in_envelope_intersecting(envelope) {
            let own = self.owns[hit.data as usize];
            if own == 0 {
                continue;
            }
            let t = self.triangles[hit.data as usize];
            let x = t.map(|i| in_plane(self.meccano[i as usize], plane.0));
            for j in 0..3 {
                // A map vertex inside F (or on its border).
                if own & (1 << j) != 0 {
                    let l = bary(x[j]);
                    if l.iter().all(|&w| w >= -1e-12) {
                        e = e.max(norm(sub(self.surface[t[j] as usize], at(l))));
                    }
                }
                if own & (8 << j) == 0 {
                    continue;
                }
                // Crossings of the map edge j -> j+1 with F's edges.
                let (k, d1) = ((j + 1) % 3, sub2(x[(j + 1) % 3], x[j]));
                for m in 0..3 {
                    let (e0, e1) = (c[m], c[(m + 1) % 3]);
                    let d2 = sub2(e1, e0);
                    let den = cross2(d1, d2);
                    if den == 0.0 {
                        continue; // parallel: where they overlap, the ends are vertices or corners
                    }
                    let s = cross2(sub2(e0, x[j]), d2) / den;
                    if !(0.0..=1.0).contains(&s) {
                        continue;
                    }
                    // The crossing as a point of the map edge, where Pi is exact; L there by F's
                    // barycentric coordinates, so a nearly parallel pair (an ill-conditioned s)
                    // still gives a true value of |Pi - L| at a point of F, or is left out.
                    let l = bary([x[j][0] + s * d1[0], x[j][1] + s * d1[1]]);
                    if l.iter().all(|&w| w >= -1e-9) {
                        let pi = lerp(self.surface[t[j] as usize], self.surface[t[k] as usize], s);
                        e = e.max(norm(sub(pi, at(l))));
                    }
                }
            }
        }
        Ok(e)
    }

    /// The analytic map's estimate: |Pi - L| at the 7 Gauss points and the edge midpoints.
    fn sampled_error(&self, tri: [Point3; 3], p: [Point3; 3]) -> Result<f64> {
        const MIDPOINTS: [[f64; 3]; 3] = [[0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [0.5, 0.0, 0.5]];
        let mut e: f64 = 0.0;
        for w in GAUSS_7.iter().chain(&MIDPOINTS) {
            let comb = |q: &[Point3; 3]| [0, 1, 2].map(|k| w[0] * q[0][k] + w[1] * q[1][k] + w[2] * q[2][k]);
            e = e.max(norm(sub(self.map.map_point(comb(&tri))?, comb(&p))));
        }
        Ok(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesher::surface_map::SurfaceMap;

    /// A piecewise linear map of the face z = 1 of the unit cube: an n x n grid whose vertex
    /// (i0, j0) is lifted by h (a spike as thin as one grid cell), the rest flat. Only this face
    /// is measured, so the other faces are left out.
    fn spike(n: usize, i0: usize, j0: usize, h: f64) -> SurfaceMap {
        let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        let mut uvw = Vec::new();
        let mut v = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let q = [i as f64 / n as f64, j as f64 / n as f64, 1.0];
                uvw.push(q);
                v.push([q[0], q[1], if (i, j) == (i0, j0) { 1.0 + h } else { 1.0 }]);
            }
        }
        let mut f = Vec::new();
        for j in 0..n {
            for i in 0..n {
                f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        let label = vec![5; f.len()];
        SurfaceMap::new([0.0; 3], 1.0, v, f, label, uvw).unwrap()
    }

    /// max |Pi - L| over a dense barycentric grid of the face.
    fn sampled(map: &SurfaceMap, tri: [Point3; 3], p: [Point3; 3], n: usize) -> f64 {
        let mut seen: f64 = 0.0;
        for i in 0..=n {
            for j in 0..=(n - i) {
                let (a, b) = (i as f64 / n as f64, j as f64 / n as f64);
                let w = [1.0 - a - b, a, b];
                let comb = |x: &[Point3; 3]| [0, 1, 2].map(|k| w[0] * x[0][k] + w[1] * x[1][k] + w[2] * x[2][k]);
                seen = seen.max(norm(sub(map.map_point(comb(&tri)).unwrap(), comb(&p))));
            }
        }
        seen
    }

    #[test]
    fn the_error_is_the_maximum_over_the_face_and_finds_a_spike_no_corner_sees() {
        let map = spike(40, 13, 21, 2.0);
        let index = ErrorIndex::new(&map);
        assert!(index.exact);
        let pi = |tri: [Point3; 3]| tri.map(|q| map.map_point(q).unwrap());
        // A face holding the lifted vertex, its corners flat: the error is the spike's height.
        let tri = [[0.1, 0.4, 1.0], [0.7, 0.45, 1.0], [0.2, 0.9, 1.0]];
        let e = index.face_error(tri, pi(tri)).unwrap();
        assert!((e - 2.0).abs() < 1e-12, "{e}");
        let seen = sampled(&map, tri, pi(tri), 400);
        assert!(seen <= e + 1e-12 && seen > 0.9 * e, "sampled {seen}, bound {e}");
        // A sliver that holds no map vertex but crosses the spike's fan: the largest error is
        // where its edges cross the fan's edges, and dense sampling never exceeds it.
        let cut = [[0.3256, 0.01, 1.0], [0.3259, 0.01, 1.0], [0.3258, 0.99, 1.0]];
        let e2 = index.face_error(cut, pi(cut)).unwrap();
        let seen2 = sampled(&map, cut, pi(cut), 600);
        assert!(e2 > 0.1 && seen2 <= e2 + 1e-12 && seen2 > 0.95 * e2, "sampled {seen2}, bound {e2}");
        // A face inside one map triangle has no error.
        let inside = [[0.301, 0.601, 1.0], [0.302, 0.601, 1.0], [0.3015, 0.6015, 1.0]];
        assert!(index.face_error(inside, pi(inside)).unwrap() < 1e-12);
    }

    /// The per-triangle measure e(F) had before each vertex and edge got one owner: every
    /// corner and both orientations of every edge of every map triangle whose box meets F.
    fn per_triangle_error(index: &ErrorIndex, tri: [Point3; 3], p: [Point3; 3]) -> f64 {
        let plane = plane_of(&tri, 0.0).unwrap();
        let tree = &index.planes[&plane];
        let c = tri.map(|q| in_plane(q, plane.0));
        let det = cross2(sub2(c[1], c[0]), sub2(c[2], c[0]));
        let lo = [0, 1].map(|k| c[0][k].min(c[1][k]).min(c[2][k]));
        let hi = [0, 1].map(|k| c[0][k].max(c[1][k]).max(c[2][k]));
        let pad = 1e-12 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let bary = |x: [f64; 2]| {
            let l1 = cross2(sub2(x, c[0]), sub2(c[2], c[0])) / det;
            let l2 = cross2(sub2(c[1], c[0]), sub2(x, c[0])) / det;
            [1.0 - l1 - l2, l1, l2]
        };
        let at = |l: [f64; 3]| [0, 1, 2].map(|k| l[0] * p[0][k] + l[1] * p[1][k] + l[2] * p[2][k]);
        let mut e: f64 = 0.0;
        let envelope = AABB::from_corners([lo[0] - pad, lo[1] - pad], [hi[0] + pad, hi[1] + pad]);
        for hit in tree.locate_in_envelope_intersecting(envelope) {
            let t = index.triangles[hit.data as usize];
            let x = t.map(|i| in_plane(index.meccano[i as usize], plane.0));
            for j in 0..3 {
                let l = bary(x[j]);
                if l.iter().all(|&w| w >= -1e-12) {
                    e = e.max(norm(sub(index.surface[t[j] as usize], at(l))));
                }
                let (k, d1) = ((j + 1) % 3, sub2(x[(j + 1) % 3], x[j]));
                for m in 0..3 {
                    let (e0, e1) = (c[m], c[(m + 1) % 3]);
                    let d2 = sub2(e1, e0);
                    let den = cross2(d1, d2);
                    if den == 0.0 {
                        continue;
                    }
                    let s = cross2(sub2(e0, x[j]), d2) / den;
                    if !(0.0..=1.0).contains(&s) {
                        continue;
                    }
                    let l = bary([x[j][0] + s * d1[0], x[j][1] + s * d1[1]]);
                    if l.iter().all(|&w| w >= -1e-9) {
                        let pi = lerp(index.surface[t[j] as usize], index.surface[t[k] as usize], s);
                        e = e.max(norm(sub(pi, at(l))));
                    }
                }
            }
        }
        e
    }

    /// A rough map of the face z = 1: an n x n grid, its inner vertices moved in the face and
    /// lifted by a pseudo-random amount, each cell cut along a pseudo-random diagonal.
    fn rough(n: usize, seed: u64) -> SurfaceMap {
        let mut state = seed;
        let mut next = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        let (mut uvw, mut v) = (Vec::new(), Vec::new());
        for j in 0..=n {
            for i in 0..=n {
                let inner = i > 0 && j > 0 && i < n && j < n;
                let jitter = |r: f64| if inner { 0.3 * (r - 0.5) / n as f64 } else { 0.0 };
                let q = [i as f64 / n as f64 + jitter(next()), j as f64 / n as f64 + jitter(next()), 1.0];
                uvw.push(q);
                v.push([q[0], q[1], 1.0 + if inner { 0.05 * next() } else { 0.0 }]);
            }
        }
        let mut f = Vec::new();
        for j in 0..n {
            for i in 0..n {
                if next() < 0.5 {
                    f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                    f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
                } else {
                    f.push([id(i, j), id(i + 1, j), id(i, j + 1)]);
                    f.push([id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
                }
            }
        }
        let label = vec![5; f.len()];
        SurfaceMap::new([0.0; 3], 1.0, v, f, label, uvw).unwrap()
    }

    #[test]
    fn each_map_vertex_and_edge_is_measured_once_and_the_error_is_the_per_triangle_one() {
        let map = rough(30, 7);
        let index = ErrorIndex::new(&map);
        let pieces = map.pieces().unwrap();
        // One owner each: the owned corners are the map's vertices, the owned edges its edges.
        let (mut vertices, mut edges) = (0, 0);
        for o in &index.owns {
            vertices += (o & 7).count_ones();
            edges += (o >> 3).count_ones();
        }
        let mut distinct = HashSet::new();
        for t in pieces.triangles {
            for j in 0..3 {
                distinct.insert((t[j].min(t[(j + 1) % 3]), t[j].max(t[(j + 1) % 3])));
            }
        }
        assert_eq!(vertices as usize, 31 * 31);
        assert_eq!(edges as usize, distinct.len());
        // Faces large and small, at Pi's placement and at a placement off it.
        let mut state = 99u64;
        let mut next = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut same, mut total) = (0, 0);
        for round in 0..600 {
            let size = [0.01, 0.05, 0.2, 0.9][round % 4];
            let o = [next() * (1.0 - size), next() * (1.0 - size)];
            let tri: [Point3; 3] = [0, 1, 2].map(|_| [o[0] + size * next(), o[1] + size * next(), 1.0]);
            let mut p = tri.map(|q| map.map_point(q).unwrap());
            if round % 2 == 1 {
                p[0][2] += 0.01 * next();
            }
            let (e, reference) = (index.face_error(tri, p).unwrap(), per_triangle_error(&index, tri, p));
            // An edge's crossing is measured in its owner's direction only; the old loop took the
            // larger of both directions, which round apart in the last bits.
            assert!((e - reference).abs() <= 1e-12 * reference.max(1e-300), "{e} against {reference}");
            same += (e == reference) as usize;
            total += 1;
        }
        eprintln!("{same} of {total} bit-identical");
    }
}
