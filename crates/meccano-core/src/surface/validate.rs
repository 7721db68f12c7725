//! Checks that need no topology: empty input, non-finite coordinates, face indices out of
//! range, and zero-area triangles (decided exactly).

use super::report::{fmt_point, Defect, DefectKind};
use crate::geometry::predicates::orient2d;
use crate::geometry::Point3;
use rayon::prelude::*;
use std::cmp::Ordering;

/// Defect when V (#V by 3) or F (#F by 3) is empty.
pub fn empty(n_vertices: usize, n_faces: usize) -> Option<Defect> {
    (n_vertices == 0 || n_faces == 0).then(|| Defect {
        kind: DefectKind::Empty,
        message: format!("the surface is empty ({n_vertices} vertices, {n_faces} triangles)"),
        vertices: vec![],
        faces: vec![],
        positions: vec![],
    })
}

/// Defect listing every vertex of V (#V by 3) with a NaN or infinite coordinate.
pub fn non_finite(v: &[Point3]) -> Option<Defect> {
    let bad: Vec<u32> = (0..v.len() as u32).filter(|&i| !v[i as usize].iter().all(|c| c.is_finite())).collect();
    if bad.is_empty() {
        return None;
    }
    let first = bad[0];
    Some(Defect {
        kind: DefectKind::NonFinite,
        message: format!(
            "{} vertices have NaN or infinite coordinates (first: vertex {first} at {})",
            bad.len(),
            fmt_point(v[first as usize])
        ),
        positions: bad.iter().map(|&i| v[i as usize]).collect(),
        vertices: bad,
        faces: vec![],
    })
}

/// Checks F (#F by 3, any integer type) against `n_vertices` and converts it to u32 indices.
/// Output: Ok(F as u32) or a defect listing the faces with an index outside [0, n_vertices).
pub fn faces_in_range(f: &[[i64; 3]], n_vertices: usize) -> Result<Vec<[u32; 3]>, Defect> {
    let bad: Vec<u32> = (0..f.len())
        .filter(|&i| f[i].iter().any(|&k| k < 0 || k as u64 >= n_vertices as u64))
        .map(|i| i as u32)
        .collect();
    if let Some(&first) = bad.first() {
        let t = f[first as usize];
        return Err(Defect {
            kind: DefectKind::IndexOutOfRange,
            message: format!(
                "{} triangles refer to vertices that do not exist (first: triangle {first} = ({}, {}, {}), \
                 but there are {n_vertices} vertices)",
                bad.len(),
                t[0],
                t[1],
                t[2]
            ),
            vertices: vec![],
            faces: bad,
            positions: vec![],
        });
    }
    Ok(f.iter().map(|t| t.map(|k| k as u32)).collect())
}

/// Whether triangle abc has zero area, decided exactly: the three points are collinear iff all
/// three coordinate projections of (b-a) x (c-a) vanish, each an exact orient2d.
pub fn is_degenerate(a: Point3, b: Point3, c: Point3) -> bool {
    (0..3).all(|k| {
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        orient2d([a[i], a[j]], [b[i], b[j]], [c[i], c[j]]) == Ordering::Equal
    })
}

/// Indices of the faces of F (#F by 3 into V) whose three vertices are exactly collinear.
pub fn degenerate_faces(v: &[Point3], f: &[[u32; 3]]) -> Vec<u32> {
    (0..f.len() as u32)
        .into_par_iter()
        .filter(|&i| {
            let [a, b, c] = f[i as usize].map(|k| v[k as usize]);
            is_degenerate(a, b, c)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_inputs_are_defects() {
        assert!(empty(0, 0).is_some());
        assert!(empty(3, 0).is_some());
        assert!(empty(3, 1).is_none());
    }

    #[test]
    fn non_finite_vertices_are_all_listed() {
        let v = [[0.0, 0.0, 0.0], [f64::NAN, 0.0, 0.0], [0.0, f64::INFINITY, 0.0], [0.0, 0.0, f64::NEG_INFINITY]];
        let d = non_finite(&v).unwrap();
        assert_eq!(d.vertices, vec![1, 2, 3]);
        assert!(non_finite(&v[..1]).is_none());
    }

    #[test]
    fn out_of_range_faces_are_listed() {
        let d = faces_in_range(&[[0, 1, 2], [0, 1, 3], [-1, 0, 1]], 3).unwrap_err();
        assert_eq!(d.faces, vec![1, 2]);
        assert_eq!(faces_in_range(&[[0, 1, 2]], 3).unwrap(), vec![[0, 1, 2]]);
    }

    #[test]
    fn collinearity_is_exact() {
        let a = [0.1, 0.2, 0.3];
        let b = [0.4, 0.5, 0.6];
        // c = a + 3 (b - a) is exactly representable here only approximately; use a clean line.
        assert!(is_degenerate([0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [2.0, 4.0, 6.0]));
        assert!(!is_degenerate(a, b, [0.7, 0.8, 0.9 + 1e-15]));
        // A sliver far below round-off of a naive cross product is still non-degenerate.
        assert!(!is_degenerate([0.0, 0.0, 0.0], [1e10, 1e10, 1e10], [2e10, 2e10, 2e10 + 1e-3]));
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        assert_eq!(degenerate_faces(&v, &[[0, 1, 3], [0, 1, 2]]), vec![1]);
    }
}
