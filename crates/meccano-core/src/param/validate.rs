//! The always-on proof that the parametric image is one-to-one.
//!
//! Per patch: every image triangle is counter-clockwise in its face's frame by the exact
//! orient2d predicate, and the patch boundary runs monotonically around the square's perimeter
//! exactly once. An orientation-preserving simplicial map of a disk whose boundary winds once
//! around the square covers each point of the square exactly once (degree argument), so with
//! shared curve parameters the six patches cover the cube boundary exactly once.

use super::cube::{self, Face};
use super::topology::{head, tail, tri_of, HalfEdges};
use crate::geometry::predicates::orient2d;
use crate::geometry::Point3;
use std::cmp::Ordering;

/// Validation of one patch.
#[derive(Debug, Clone, PartialEq)]
pub struct PatchCheck {
    pub face: Face,
    pub triangles: usize,
    /// Image triangles with negative exact orientation.
    pub flipped: usize,
    /// Image triangles with zero exact orientation (or a vertex off the face).
    pub degenerate: usize,
    /// Whether the boundary winds exactly once, monotonically, around the square.
    pub boundary_ok: bool,
    /// Sum of the image triangles' signed areas (1 when the square is covered once).
    pub area: f64,
}

impl PatchCheck {
    pub fn is_bijective(&self) -> bool {
        self.flipped == 0 && self.degenerate == 0 && self.boundary_ok && (self.area - 1.0).abs() < 1e-9
    }
}

/// Position along the square's perimeter, counter-clockwise from (0,0), in [0, 4).
fn perimeter(st: [f64; 2]) -> Option<f64> {
    let [s, t] = st;
    if !(0.0..=1.0).contains(&s) || !(0.0..=1.0).contains(&t) {
        return None;
    }
    if t == 0.0 && s < 1.0 {
        Some(s)
    } else if s == 1.0 && t < 1.0 {
        Some(1.0 + t)
    } else if t == 1.0 && s > 0.0 {
        Some(3.0 - s)
    } else if s == 0.0 && t > 0.0 {
        Some(4.0 - t)
    } else {
        None
    }
}

/// Checks each patch of triangles F (#F by 3) with labels (#F) and unit-cube positions uvw
/// (#V by 3). he: connectivity of F. Returns one check per face.
pub fn validate(f: &[[u32; 3]], label: &[Face], uvw: &[Point3], he: &HalfEdges) -> Vec<PatchCheck> {
    let mut checks: Vec<PatchCheck> = (0..6)
        .map(|face| PatchCheck { face, triangles: 0, flipped: 0, degenerate: 0, boundary_ok: true, area: 0.0 })
        .collect();
    let mut turn = [0.0f64; 6];
    for (t, tri) in f.iter().enumerate() {
        let face = label[t];
        let c = &mut checks[face as usize];
        c.triangles += 1;
        let on_face = tri.iter().all(|&i| uvw[i as usize][cube::axis(face)] == cube::side(face) as f64);
        let [a, b, d] = tri.map(|i| cube::to_face(face, uvw[i as usize]));
        match orient2d(a, b, d) {
            Ordering::Greater if on_face => {}
            Ordering::Less => c.flipped += 1,
            _ => c.degenerate += 1,
        }
        c.area += 0.5 * ((b[0] - a[0]) * (d[1] - a[1]) - (b[1] - a[1]) * (d[0] - a[0]));
        for k in 0..3 {
            let h = (3 * t + k) as u32;
            if label[tri_of(he.twin[h as usize])] == face {
                continue;
            }
            let (p, q) = (cube::to_face(face, uvw[tail(f, h) as usize]), cube::to_face(face, uvw[head(f, h) as usize]));
            match (perimeter(p), perimeter(q)) {
                (Some(x), Some(y)) => {
                    let step = (y - x).rem_euclid(4.0);
                    // A boundary edge runs along one side, forward.
                    if !(step > 0.0 && step <= 1.0 + 1e-12) {
                        c.boundary_ok = false;
                    }
                    turn[face as usize] += step;
                }
                _ => c.boundary_ok = false,
            }
        }
    }
    for (c, t) in checks.iter_mut().zip(turn) {
        if (t - 4.0).abs() > 1e-9 {
            c.boundary_ok = false;
        }
        if c.triangles == 0 {
            c.boundary_ok = false;
        }
    }
    checks
}
