//! Polygons to triangles: quads are split along the diagonal that keeps the two halves most
//! nearly coplanar; larger polygons are rejected (their triangulation is not unique, and a fan
//! can fold over on a non-convex polygon).

use crate::geometry::{cross, dot, norm, sub, Point3};

/// What the readers say about a face with more than four corners.
pub const POLYGON_MESSAGE: &str =
    "face has more than 4 corners; only triangles and quads are accepted (triangulate the polygons first)";

/// Splits each quad (a, b, c, d) of Q (#Q by 4, indices into V) into two triangles with the
/// quad's orientation. Output: #2Q by 3, triangles 2q and 2q+1 come from quad q.
/// The diagonal is the one whose two triangle normals agree best (ties: the shorter diagonal),
/// so a non-convex planar quad is split inside itself. Quads with out-of-range indices are split
/// as (a, b, c), (a, c, d) and left for validation to report.
pub fn split_quads(v: &[Point3], q: &[[u32; 4]]) -> Vec<[u32; 3]> {
    let mut out = Vec::with_capacity(2 * q.len());
    for &[a, b, c, d] in q {
        let get = |i: u32| v.get(i as usize).copied();
        let use_ac = match (get(a), get(b), get(c), get(d)) {
            (Some(pa), Some(pb), Some(pc), Some(pd)) => {
                let agree_ac = normal_agreement([pa, pb, pc], [pa, pc, pd]);
                let agree_bd = normal_agreement([pa, pb, pd], [pb, pc, pd]);
                if agree_ac != agree_bd {
                    agree_ac > agree_bd
                } else {
                    norm(sub(pc, pa)) <= norm(sub(pd, pb))
                }
            }
            _ => true,
        };
        if use_ac {
            out.push([a, b, c]);
            out.push([a, c, d]);
        } else {
            out.push([a, b, d]);
            out.push([b, c, d]);
        }
    }
    out
}

/// Cosine of the angle between the normals of two triangles; -2 when one is degenerate.
fn normal_agreement(t: [Point3; 3], u: [Point3; 3]) -> f64 {
    let n1 = cross(sub(t[1], t[0]), sub(t[2], t[0]));
    let n2 = cross(sub(u[1], u[0]), sub(u[2], u[0]));
    let c = dot(n1, n2) / (norm(n1) * norm(n2));
    if c.is_finite() {
        c
    } else {
        -2.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn convex_quad_splits_into_two_triangles_with_its_orientation() {
        let v = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let t = split_quads(&v, &[[0, 1, 2, 3]]);
        assert_eq!(t.len(), 2);
        for tri in t {
            let [a, b, c] = tri.map(|i| v[i as usize]);
            assert!(cross(sub(b, a), sub(c, a))[2] > 0.0);
        }
    }

    #[test]
    fn non_convex_quad_is_split_inside() {
        // Dart: the reflex vertex is 2; diagonal 0-2 lies inside, 1-3 outside.
        let v = vec![[0.0, 0.0, 0.0], [2.0, -1.0, 0.0], [0.5, 0.0, 0.0], [2.0, 1.0, 0.0]];
        let t = split_quads(&v, &[[0, 1, 2, 3]]);
        assert_eq!(t, vec![[0, 1, 2], [0, 2, 3]]);
    }
}
