//! Distances between points and triangle surfaces, for measuring how well a mesh's boundary
//! approximates the input surface (the report's Hausdorff-type error).

use super::{dot, sub, Point3};
use rayon::prelude::*;
use rstar::{PointDistance, RTree, RTreeObject, AABB};

/// The point of triangle abc closest to p, and its barycentric coordinates (Ericson, *Real-Time
/// Collision Detection*, 5.1.5: classify p against the triangle's Voronoi regions).
pub fn closest_point_on_triangle(p: Point3, a: Point3, b: Point3, c: Point3) -> (Point3, [f64; 3]) {
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0]);
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (lerp(a, ab, v), [1.0 - v, v, 0.0]);
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (lerp(a, ac, w), [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (lerp(b, sub(c, b), w), [0.0, 1.0 - w, w]);
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    let q = [a[0] + ab[0] * v + ac[0] * w, a[1] + ab[1] * v + ac[1] * w, a[2] + ab[2] * v + ac[2] * w];
    (q, [1.0 - v - w, v, w])
}

#[inline]
fn lerp(a: Point3, d: Point3, t: f64) -> Point3 {
    [a[0] + d[0] * t, a[1] + d[1] * t, a[2] + d[2] * t]
}

#[derive(Debug, Clone, Copy)]
struct IndexedTriangle {
    id: u32,
    corners: [Point3; 3],
}

impl RTreeObject for IndexedTriangle {
    type Envelope = AABB<Point3>;
    fn envelope(&self) -> Self::Envelope {
        let [a, b, c] = self.corners;
        let lo = [0, 1, 2].map(|k| a[k].min(b[k]).min(c[k]));
        let hi = [0, 1, 2].map(|k| a[k].max(b[k]).max(c[k]));
        AABB::from_corners(lo, hi)
    }
}

impl PointDistance for IndexedTriangle {
    fn distance_2(&self, p: &Point3) -> f64 {
        let [a, b, c] = self.corners;
        let d = sub(*p, closest_point_on_triangle(*p, a, b, c).0);
        dot(d, d)
    }
}

/// An R-tree over a triangle surface answering closest-point queries exactly.
pub struct TriangleIndex {
    tree: RTree<IndexedTriangle>,
}

/// The answer to a closest-point query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closest {
    pub triangle: u32,
    pub point: Point3,
    pub barycentric: [f64; 3],
    pub distance: f64,
}

impl TriangleIndex {
    /// points #P by 3, faces #F by 3 (indices checked by the caller).
    pub fn new(points: &[Point3], faces: &[[u32; 3]]) -> TriangleIndex {
        let tris = faces
            .iter()
            .enumerate()
            .map(|(i, f)| IndexedTriangle { id: i as u32, corners: f.map(|v| points[v as usize]) })
            .collect();
        TriangleIndex { tree: RTree::bulk_load(tris) }
    }

    /// Closest point of the surface to `p`; None only for an empty surface.
    pub fn closest(&self, p: Point3) -> Option<Closest> {
        let t = self.tree.nearest_neighbor(p)?;
        let [a, b, c] = t.corners;
        let (q, bary) = closest_point_on_triangle(p, a, b, c);
        let d = sub(p, q);
        Some(Closest { triangle: t.id, point: q, barycentric: bary, distance: dot(d, d).sqrt() })
    }

    /// Triangle ids in increasing distance from `p` (lazily; for candidate searches).
    pub fn nearest_ids(&self, p: Point3) -> impl Iterator<Item = u32> + '_ {
        self.tree.nearest_neighbor_iter(p).map(|t| t.id)
    }

    /// Distance of each point to the surface (parallel, order preserved).
    pub fn distances(&self, points: &[Point3]) -> Vec<f64> {
        points.par_iter().map(|&p| self.closest(p).map_or(f64::INFINITY, |c| c.distance)).collect()
    }
}

/// Sample points of a surface: its vertices and its triangles' centroids.
pub fn surface_samples(points: &[Point3], faces: &[[u32; 3]]) -> Vec<Point3> {
    let mut s = points.to_vec();
    s.extend(faces.iter().map(|f| {
        let [a, b, c] = f.map(|v| points[v as usize]);
        [0, 1, 2].map(|k| (a[k] + b[k] + c[k]) / 3.0)
    }));
    s
}

/// Two-sided Hausdorff-type distance between surfaces A and B, sampled at the vertices and
/// triangle centroids of each: (max over A's samples of the distance to B, the same from B to A).
pub fn sampled_hausdorff(a_points: &[Point3], a_faces: &[[u32; 3]], b_points: &[Point3], b_faces: &[[u32; 3]]) -> (f64, f64) {
    let max = |v: Vec<f64>| v.into_iter().fold(0.0f64, f64::max);
    // The two directions are independent, and each R-tree is built on one thread.
    rayon::join(
        || max(TriangleIndex::new(b_points, b_faces).distances(&surface_samples(a_points, a_faces))),
        || max(TriangleIndex::new(a_points, a_faces).distances(&surface_samples(b_points, b_faces))),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn closest_point_beats_dense_sampling(
            tri in proptest::array::uniform3(proptest::array::uniform3(-1.0f64..1.0)),
            p in proptest::array::uniform3(-2.0f64..2.0),
        ) {
            let [a, b, c] = tri;
            let (q, w) = closest_point_on_triangle(p, a, b, c);
            prop_assert!(w.iter().all(|&x| x >= -1e-12) && (w.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            for k in 0..3 {
                prop_assert!((q[k] - (w[0] * a[k] + w[1] * b[k] + w[2] * c[k])).abs() < 1e-9);
            }
            let d = |x: Point3| { let e = sub(p, x); dot(e, e).sqrt() };
            let n = 40;
            for i in 0..=n {
                for j in 0..=(n - i) {
                    let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                    let s = [0, 1, 2].map(|k| a[k] + u * (b[k] - a[k]) + v * (c[k] - a[k]));
                    prop_assert!(d(q) <= d(s) + 1e-9);
                }
            }
        }
    }

    #[test]
    fn hausdorff_between_offset_squares() {
        let sq = |z: f64| (vec![[0.0, 0.0, z], [1.0, 0.0, z], [1.0, 1.0, z], [0.0, 1.0, z]], vec![[0u32, 1, 2], [0, 2, 3]]);
        let (pa, fa) = sq(0.0);
        let (pb, fb) = sq(0.25);
        let (ab, ba) = sampled_hausdorff(&pa, &fa, &pb, &fb);
        assert!((ab - 0.25).abs() < 1e-12 && (ba - 0.25).abs() < 1e-12);
        let idx = TriangleIndex::new(&pa, &fa);
        let c = idx.closest([2.0, 0.5, 1.0]).unwrap();
        assert!((c.distance - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(c.point, [1.0, 0.5, 0.0]);
    }
}
