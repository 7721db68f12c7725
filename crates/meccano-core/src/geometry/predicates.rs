//! Exact orientation predicates (Shewchuk's adaptive arithmetic via the `robust` crate).
//!
//! Our sign convention is the one of the tetrahedron's signed volume:
//! `orient3d(a, b, c, d) > 0` iff det [b-a, c-a, d-a] > 0, i.e. `d` lies on the side of the
//! plane (a, b, c) that the right-hand normal (b-a) x (c-a) points to.

use super::Point3;
use std::cmp::Ordering;

#[inline]
fn coord(p: Point3) -> robust::Coord3D<f64> {
    robust::Coord3D { x: p[0], y: p[1], z: p[2] }
}

/// Exact sign of det [b-a, c-a, d-a] (six times the signed volume of tetrahedron abcd).
#[inline]
pub fn orient3d(a: Point3, b: Point3, c: Point3, d: Point3) -> Ordering {
    // robust follows Shewchuk: positive when d is *below* (a, b, c), the opposite of ours.
    let s = robust::orient3d(coord(a), coord(b), coord(c), coord(d));
    0.0.partial_cmp(&s).unwrap_or(Ordering::Equal)
}

/// Exact sign of the signed area of triangle abc in the plane.
#[inline]
pub fn orient2d(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> Ordering {
    let s = robust::orient2d(
        robust::Coord { x: a[0], y: a[1] },
        robust::Coord { x: b[0], y: b[1] },
        robust::Coord { x: c[0], y: c[1] },
    );
    s.partial_cmp(&0.0).unwrap_or(Ordering::Equal)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn right_handed_tet_is_positive() {
        let o = [0.0, 0.0, 0.0];
        let (x, y, z) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
        assert_eq!(orient3d(o, x, y, z), Ordering::Greater);
        assert_eq!(orient3d(o, y, x, z), Ordering::Less);
        assert_eq!(orient3d(o, x, y, [0.5, 0.5, 0.0]), Ordering::Equal);
    }

    #[test]
    fn exact_on_nearly_flat_tets() {
        // A perturbation far below f64 round-off of a naive determinant is still seen.
        let a = [0.1, 0.1, 0.1];
        let b = [1e8 + 0.1, 0.1, 0.1];
        let c = [0.1, 1e8 + 0.1, 0.1];
        let d = [0.3, 0.7, 0.1 + 1e-12];
        assert_eq!(orient3d(a, b, c, d), Ordering::Greater);
        assert_eq!(orient3d(a, c, b, d), Ordering::Less);
    }

    #[test]
    fn ccw_triangle_is_positive() {
        assert_eq!(orient2d([0.0, 0.0], [1.0, 0.0], [0.0, 1.0]), Ordering::Greater);
        assert_eq!(orient2d([0.0, 0.0], [0.0, 1.0], [1.0, 0.0]), Ordering::Less);
    }
}
