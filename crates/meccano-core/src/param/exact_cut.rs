//! Patch boundaries along the exact preimages of the cube's edges.
//!
//! Labelling whole triangles makes every patch boundary a zig-zag path of mesh edges. Floater's
//! map sends that path onto a straight side of the square, so each sharp turn of the path is a
//! corner singularity of the map, at every scale: flat triangles of a meccano mesh spanning
//! such a turn come out folded over the surface however fine the mesh is (measured on spot:
//! 8 folded mapped triangles on a 16-per-side cube grid, 57 on a 128-per-side one, nearly all
//! touching a cube edge), and the tetrahedra behind them cannot be untangled.
//!
//! Here each triangle of the spherical image (a flat chord triangle, rotated into the cube's
//! frame) is clipped against the six cones that project onto the six cube faces. A cone's
//! boundary planes pass through the centre, so they cut every chord triangle along straight
//! segments, and the patch boundaries become the smooth preimages of the cube's edges, with the
//! corners at the preimages of the cube's corners. The pieces are triangulated and keep the
//! input triangle as parent; new vertices are placed at the same barycentric coordinates on the
//! input triangle, computed once per input edge so that neighbours share them exactly.

use super::cube::Face;
use crate::geometry::{cross, dot, norm, sub, Point3};
use std::collections::HashMap;

/// The surface cut into six exact patches.
#[derive(Debug, Clone)]
pub struct Cut {
    /// v #V' by 3: the input vertices, then the cut points.
    pub v: Vec<Point3>,
    /// f #F' by 3, with the input's orientation.
    pub f: Vec<[u32; 3]>,
    /// parent #F': the input triangle each triangle lies in.
    pub parent: Vec<u32>,
    /// label #F': the cube face whose cone holds the triangle.
    pub label: Vec<Face>,
}

/// Cut points closer to a vertex than this fraction of its shortest edge (on the sphere) move
/// onto the vertex, so no piece is a needle thinner than that.
const SNAP: f64 = 1e-3;

/// The six planes through the centre that bound the cones: g_k(p) = p[a] - s p[b].
const PLANES: [(usize, usize, f64); 6] = [(0, 1, 1.0), (0, 1, -1.0), (0, 2, 1.0), (0, 2, -1.0), (1, 2, 1.0), (1, 2, -1.0)];

fn plane_index(a: usize, b: usize, s: f64) -> usize {
    PLANES.iter().position(|&(x, y, t)| x == a && y == b && t == s).expect("one of the six planes")
}

/// The cone of cube face `face` as four constraints sign * g_k >= 0.
fn cone(face: Face) -> [(usize, f64); 4] {
    let a = (face / 2) as usize;
    let sigma = if face % 2 == 1 { 1.0 } else { -1.0 };
    let mut out = [(0, 0.0); 4];
    let mut n = 0;
    for b in (0..3).filter(|&b| b != a) {
        // sigma p_a - p_b >= 0 and sigma p_a + p_b >= 0, written with the planes' own signs.
        if a < b {
            out[n] = (plane_index(a, b, sigma), sigma);
            out[n + 1] = (plane_index(a, b, -sigma), sigma);
        } else {
            out[n] = (plane_index(b, a, sigma), -1.0);
            out[n + 1] = (plane_index(b, a, -sigma), 1.0);
        }
        n += 2;
    }
    out
}

/// Where a vertex of a clipped piece comes from, so that pieces of neighbouring triangles share
/// their vertices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Key {
    Vertex(u32),
    /// Input edge (lower, higher vertex id) cut by plane k.
    Edge(u32, u32, u8),
    /// Cube corner c, inside input triangle t.
    Corner(u8, u32),
}

#[derive(Debug, Clone, Copy)]
struct PieceVertex {
    key: Key,
    /// Barycentric coordinates in the input triangle.
    bary: [f64; 3],
    /// g_k at the point, exactly 0 on the planes it lies on.
    g: [f64; 6],
    /// The triangle's local edge (i, i+1) the point lies on, if any; 3 for a vertex.
    edge: u8,
}

/// Cuts V (#V by 3), F (#F by 3) along the preimages of the cube's edges.
///
/// Inputs: `sphere` #V spherical image (unit vectors, one-to-one onto the sphere), `rotation`
/// applied to it before projecting onto the cube (row-major).
/// Output: the cut surface, or None when a degenerate configuration (a cube corner on an input
/// edge, a piece of zero area) prevents an exact cut; the caller then labels whole triangles.
pub fn cut_along_cube_edges(v: &[Point3], f: &[[u32; 3]], sphere: &[Point3], rotation: &[[f64; 3]; 3]) -> Option<Cut> {
    let q: Vec<Point3> = sphere.iter().map(|p| [dot(rotation[0], *p), dot(rotation[1], *p), dot(rotation[2], *p)]).collect();
    // Shortest incident edge of each vertex on the sphere, for the snapping scale.
    let mut shortest = vec![f64::INFINITY; v.len()];
    for t in f {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            let l = norm(sub(q[a], q[b]));
            shortest[a] = shortest[a].min(l);
            shortest[b] = shortest[b].min(l);
        }
    }
    let g: Vec<[f64; 6]> = q
        .iter()
        .zip(&shortest)
        .map(|(p, &l)| {
            PLANES.map(|(a, b, s)| {
                let x = p[a] - s * p[b];
                if x.abs() < SNAP * l { 0.0 } else { x }
            })
        })
        .collect();
    let cones: Vec<[(usize, f64); 4]> = (0..6u8).map(cone).collect();

    let mut out = Cut { v: v.to_vec(), f: Vec::with_capacity(f.len() + f.len() / 8), parent: Vec::new(), label: Vec::new() };
    let mut ids: HashMap<Key, u32> = HashMap::new();
    for (t, tri) in f.iter().enumerate() {
        let inside = |face: usize, i: usize| cones[face].iter().all(|&(k, s)| s * g[tri[i] as usize][k] >= 0.0);
        // A cone is convex: a triangle with its three corners in one cone lies in it.
        if let Some(face) = (0..6).find(|&c| (0..3).all(|i| inside(c, i))) {
            out.f.push(*tri);
            out.parent.push(t as u32);
            out.label.push(face as Face);
            continue;
        }
        let start: Vec<PieceVertex> = (0..3)
            .map(|i| {
                let mut bary = [0.0; 3];
                bary[i] = 1.0;
                PieceVertex { key: Key::Vertex(tri[i]), bary, g: g[tri[i] as usize], edge: 3 }
            })
            .collect();
        for face in 0..6u8 {
            let mut poly = start.clone();
            for &(k, s) in &cones[face as usize] {
                poly = clip(&poly, k, s, t as u32, tri, &g, &q)?;
                if poly.len() < 3 {
                    break;
                }
            }
            if poly.len() < 3 || area2(&poly) <= 0.0 {
                continue;
            }
            let corners: Vec<u32> = poly
                .iter()
                .map(|p| match p.key {
                    Key::Vertex(i) => i,
                    key => *ids.entry(key).or_insert_with(|| {
                        out.v.push(point_on(v, tri, p.bary));
                        (out.v.len() - 1) as u32
                    }),
                })
                .collect();
            for [a, b, c] in ear_triangulation(&poly)? {
                out.f.push([corners[a], corners[b], corners[c]]);
                out.parent.push(t as u32);
                out.label.push(face);
            }
        }
    }
    Some(out)
}

fn point_on(v: &[Point3], tri: &[u32; 3], w: [f64; 3]) -> Point3 {
    let [a, b, c] = tri.map(|i| v[i as usize]);
    [0, 1, 2].map(|k| w[0] * a[k] + w[1] * b[k] + w[2] * c[k])
}

/// Sutherland-Hodgman clip of a convex piece to s * g_k >= 0. None on a configuration the
/// keys cannot name (see `cut_along_cube_edges`).
fn clip(poly: &[PieceVertex], k: usize, s: f64, t: u32, tri: &[u32; 3], g: &[[f64; 6]], q: &[Point3]) -> Option<Vec<PieceVertex>> {
    let mut out = Vec::with_capacity(poly.len() + 2);
    for i in 0..poly.len() {
        let (a, b) = (&poly[i], &poly[(i + 1) % poly.len()]);
        let (ha, hb) = (s * a.g[k], s * b.g[k]);
        if ha >= 0.0 {
            out.push(*a);
        }
        if (ha > 0.0 && hb < 0.0) || (ha < 0.0 && hb > 0.0) {
            out.push(crossing(a, b, k, t, tri, g, q)?);
        }
    }
    out.dedup_by(|x, y| x.key == y.key);
    if out.len() > 1 && out[0].key == out[out.len() - 1].key {
        out.pop();
    }
    Some(out)
}

/// Where the segment a-b of a piece crosses plane k.
fn crossing(a: &PieceVertex, b: &PieceVertex, k: usize, t: u32, tri: &[u32; 3], g: &[[f64; 6]], q: &[Point3]) -> Option<PieceVertex> {
    let on_edge = |p: &PieceVertex, e: u8| p.edge == e || (p.edge == 3 && (p.bary[e as usize] == 1.0 || p.bary[(e as usize + 1) % 3] == 1.0));
    // Along an input edge: computed from the edge's two ends, lower id first, so both
    // triangles of the edge get the same point.
    if let Some(e) = (0..3u8).find(|&e| on_edge(a, e) && on_edge(b, e)) {
        let (i, j) = (e as usize, (e as usize + 1) % 3);
        let (lo, hi) = if tri[i] < tri[j] { (i, j) } else { (j, i) };
        let (glo, ghi) = (g[tri[lo] as usize][k], g[tri[hi] as usize][k]);
        let w = glo / (glo - ghi);
        let mut bary = [0.0; 3];
        bary[lo] = 1.0 - w;
        bary[hi] = w;
        let mut gp = [0.0; 6];
        for m in 0..6 {
            gp[m] = (1.0 - w) * g[tri[lo] as usize][m] + w * g[tri[hi] as usize][m];
        }
        gp[k] = 0.0;
        let key = Key::Edge(tri[lo].min(tri[hi]), tri[lo].max(tri[hi]), k as u8);
        return Some(PieceVertex { key, bary, g: gp, edge: e });
    }
    // Inside the triangle along another cone plane: the crossing is a cube corner, the ray
    // through (+-1, +-1, +-1) met by the chord triangle.
    let j = (0..6).find(|&m| m != k && a.g[m] == 0.0 && b.g[m] == 0.0)?;
    let w = a.g[k] / (a.g[k] - b.g[k]);
    let mut approx = [0.0; 3];
    let [qa, qb, qc] = tri.map(|i| q[i as usize]);
    for c in 0..3 {
        let bc = (1.0 - w) * a.bary[c] + w * b.bary[c];
        for m in 0..3 {
            approx[m] += bc * [qa, qb, qc][c][m];
        }
    }
    let d = approx.map(|x| if x >= 0.0 { 1.0 } else { -1.0 });
    // The chord plane through qa, qb, qc met by the ray t d: barycentric ~ [qa qb qc]^-1 d.
    let det = dot(qa, cross(qb, qc));
    let bary = [dot(d, cross(qb, qc)) / det, dot(qa, cross(d, qc)) / det, dot(qa, cross(qb, d)) / det];
    let sum: f64 = bary.iter().sum();
    if !(sum > 0.0) || bary.iter().any(|&x| !(x > 0.0)) {
        return None;
    }
    let bary = bary.map(|x| x / sum);
    let mut gp = [0.0; 6];
    for m in 0..6 {
        gp[m] = (0..3).map(|c| bary[c] * g[tri[c] as usize][m]).sum();
    }
    gp[k] = 0.0;
    gp[j] = 0.0;
    let corner = (d[0] > 0.0) as u8 | ((d[1] > 0.0) as u8) << 1 | ((d[2] > 0.0) as u8) << 2;
    Some(PieceVertex { key: Key::Corner(corner, t), bary, g: gp, edge: 3 })
}

/// Twice the signed area of a piece in barycentric coordinates (positive for the input's
/// orientation).
fn area2(poly: &[PieceVertex]) -> f64 {
    (0..poly.len())
        .map(|i| {
            let (a, b) = (poly[i].bary, poly[(i + 1) % poly.len()].bary);
            a[1] * b[2] - a[2] * b[1]
        })
        .sum()
}

/// Triangulates a convex piece (vertices in order, some possibly collinear) by cutting off the
/// best-shaped ear of positive area each time. None if a piece has no such ear left.
fn ear_triangulation(poly: &[PieceVertex]) -> Option<Vec<[usize; 3]>> {
    let p2 = |i: usize| [poly[i].bary[1], poly[i].bary[2]];
    let mut ring: Vec<usize> = (0..poly.len()).collect();
    let mut tris = Vec::with_capacity(poly.len() - 2);
    while ring.len() > 3 {
        let n = ring.len();
        let mut best: Option<(f64, usize)> = None;
        for i in 0..n {
            let (a, b, c) = (p2(ring[(i + n - 1) % n]), p2(ring[i]), p2(ring[(i + 1) % n]));
            let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            if area <= 1e-14 {
                continue;
            }
            // Shape: area over the sum of squared edges (the 2-D mean ratio up to a constant).
            let l = |x: [f64; 2], y: [f64; 2]| (x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2);
            let shape = area / (l(a, b) + l(b, c) + l(c, a));
            if best.is_none_or(|(s, _)| shape > s) {
                best = Some((shape, i));
            }
        }
        let (_, i) = best?;
        tris.push([ring[(i + n - 1) % n], ring[i], ring[(i + 1) % n]]);
        ring.remove(i);
    }
    let (a, b, c) = (p2(ring[0]), p2(ring[1]), p2(ring[2]));
    if (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) <= 0.0 {
        return None;
    }
    tris.push([ring[0], ring[1], ring[2]]);
    Some(tris)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cones_agree_with_the_largest_coordinate() {
        // Face order -x, +x, -y, +y, -z, +z.
        let pts = [[-0.9, 0.3, 0.1], [0.9, 0.1, -0.2], [0.1, -0.7, 0.3], [0.2, 0.8, 0.1], [0.3, -0.1, -0.95], [0.1, 0.2, 0.9]];
        for (face, p) in pts.iter().enumerate() {
            for c in 0..6u8 {
                let inside = cone(c).iter().all(|&(k, s)| {
                    let (a, b, t) = PLANES[k];
                    s * (p[a] - t * p[b]) >= 0.0
                });
                assert_eq!(inside, c as usize == face, "point {p:?} face {c}");
            }
        }
    }
}
