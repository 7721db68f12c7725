//! The unit cube [0,1]^3 as the parametric domain: faces, their 2-D frames, corners, edges.
//!
//! Face `k` (0..6) is normal to axis `k / 2`, on the side `k % 2` (0: the plane coordinate = 0,
//! outward normal -e; 1: coordinate = 1, normal +e). Order: -x, +x, -y, +y, -z, +z.
//! Each face has a right-handed frame (u, v) with u x v = outward normal, so a positively
//! oriented surface triangle maps to a counter-clockwise triangle of the face's unit square.
//! Corner `c` (0..8) is the point with coordinate `a` equal to bit `a` of `c`.

use crate::geometry::Point3;

pub type Face = u8;

#[inline]
pub fn axis(face: Face) -> usize {
    (face / 2) as usize
}
#[inline]
pub fn side(face: Face) -> u8 {
    face % 2
}
#[inline]
pub fn opposite(face: Face) -> Face {
    face ^ 1
}
/// Outward normal of a face.
pub fn normal(face: Face) -> Point3 {
    let mut n = [0.0; 3];
    n[axis(face)] = if side(face) == 1 { 1.0 } else { -1.0 };
    n
}

/// Axes (u, v) of the face's frame, with e_u x e_v = outward normal.
#[inline]
pub fn frame(face: Face) -> (usize, usize) {
    let a = axis(face);
    let (p, q) = ((a + 1) % 3, (a + 2) % 3); // e_p x e_q = +e_a
    if side(face) == 1 { (p, q) } else { (q, p) }
}

/// Coordinates of a unit-cube point in the face's frame.
#[inline]
pub fn to_face(face: Face, p: Point3) -> [f64; 2] {
    let (u, v) = frame(face);
    [p[u], p[v]]
}

/// The unit-cube point with frame coordinates st on the face.
#[inline]
pub fn from_face(face: Face, st: [f64; 2]) -> Point3 {
    let (u, v) = frame(face);
    let mut p = [0.0; 3];
    p[axis(face)] = side(face) as f64;
    p[u] = st[0];
    p[v] = st[1];
    p
}

pub fn corner_point(c: usize) -> Point3 {
    [(c & 1) as f64, ((c >> 1) & 1) as f64, ((c >> 2) & 1) as f64]
}

/// Whether corner c lies on the face.
#[inline]
pub fn corner_on_face(c: usize, face: Face) -> bool {
    ((c >> axis(face)) & 1) as u8 == side(face)
}

/// The cube edge shared by two adjacent (not equal, not opposite) faces: its free axis and
/// its two corners (free coordinate 0, then 1).
pub fn edge_of(f1: Face, f2: Face) -> (usize, [usize; 2]) {
    debug_assert!(axis(f1) != axis(f2));
    let free = 3 - axis(f1) - axis(f2);
    let base = ((side(f1) as usize) << axis(f1)) | ((side(f2) as usize) << axis(f2));
    (free, [base, base | 1 << free])
}

/// The 12 pairs of adjacent faces (f1 < f2).
pub fn adjacent_pairs() -> Vec<(Face, Face)> {
    let mut out = Vec::with_capacity(12);
    for a in 0..6u8 {
        for b in a + 1..6 {
            if axis(a) != axis(b) {
                out.push((a, b));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{cross, dot};

    #[test]
    fn frames_are_right_handed_and_outward() {
        for f in 0..6 {
            let (u, v) = frame(f);
            let (mut eu, mut ev) = ([0.0; 3], [0.0; 3]);
            eu[u] = 1.0;
            ev[v] = 1.0;
            assert_eq!(cross(eu, ev), normal(f));
            let p = from_face(f, [0.25, 0.75]);
            assert_eq!(to_face(f, p), [0.25, 0.75]);
            assert!(dot(p, normal(f)).abs() == side(f) as f64);
        }
    }

    #[test]
    fn edges_join_corners_on_both_faces() {
        assert_eq!(adjacent_pairs().len(), 12);
        for (a, b) in adjacent_pairs() {
            let (free, cs) = edge_of(a, b);
            for c in cs {
                assert!(corner_on_face(c, a) && corner_on_face(c, b));
            }
            assert_eq!(corner_point(cs[1])[free] - corner_point(cs[0])[free], 1.0);
        }
    }
}
