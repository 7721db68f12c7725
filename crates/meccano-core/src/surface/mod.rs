//! Surface intake: from a triangle soup read from a file to a closed, manifold, outward-oriented
//! [`SurfaceMesh`] of known genus, or a structured report of everything that is wrong with it.
//!
//! One file per job; [`intake`] wires them in this order:
//! [`validate`] (empty, non-finite, bad indices) -> [`clean`] (merge coincident vertices, drop
//! unreferenced vertices, collapsed and duplicate faces) -> [`validate`] (zero-area triangles) ->
//! [`topology`] (edges, non-manifold edges/vertices, boundary loops, components, orientation,
//! Euler characteristic, genus) -> [`intersect`] (self-intersecting triangle pairs) ->
//! optionally [`fill_holes`] and the same checks again on the closed surface.
//! Reading: [`read_obj`] (Wavefront OBJ), [`read_off`] (OFF); [`polygons`] splits quads into
//! triangles.

pub mod clean;
pub mod fill_holes;
pub mod intake;
pub mod intersect;
pub mod polygons;
pub mod read_obj;
pub mod read_off;
pub mod report;
pub mod topology;
pub mod validate;

use crate::geometry::Point3;

pub use intake::{intake, IntakeOptions, Intake};
pub use report::{Defect, DefectKind, SurfaceReport};

/// A surface as read from a file: V #V by 3 in file order, F #F by 3 (0-based; triangles first,
/// then quads split in two).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RawSurface {
    pub v: Vec<Point3>,
    pub f: Vec<[u32; 3]>,
    /// Number of quads that were split into two triangles.
    pub quads_split: usize,
}

/// A triangulated surface: V #V by 3 coordinates, F #F by 3 vertex indices into V.
/// After [`intake`] with no defects: closed, manifold, one component, genus known, and every
/// face oriented so its right-hand normal points out of the solid.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SurfaceMesh {
    pub v: Vec<Point3>,
    pub f: Vec<[u32; 3]>,
}

impl SurfaceMesh {
    /// Corners of face `f` as points.
    #[inline]
    pub fn corners(&self, f: usize) -> [Point3; 3] {
        self.f[f].map(|i| self.v[i as usize])
    }

    /// Signed volume enclosed (positive for a closed surface oriented outward).
    /// Measured from the centroid of the vertices, which keeps round-off small far from the origin.
    pub fn signed_volume(&self) -> f64 {
        signed_volume(&self.v, &self.f)
    }
}

/// Signed volume of the faces F (#F by 3) over V (#V by 3): sum of det[a-o, b-o, c-o] / 6 with o
/// the centroid of the referenced vertices.
pub fn signed_volume(v: &[Point3], f: &[[u32; 3]]) -> f64 {
    use crate::geometry::{cross, dot, sub};
    if f.is_empty() {
        return 0.0;
    }
    let mut o = [0.0; 3];
    for t in f {
        for &i in t {
            for k in 0..3 {
                o[k] += v[i as usize][k];
            }
        }
    }
    let n = (3 * f.len()) as f64;
    let o = o.map(|c| c / n);
    f.iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| sub(v[i as usize], o));
            dot(a, cross(b, c))
        })
        .sum::<f64>()
        / 6.0
}

#[cfg(test)]
pub(crate) mod tests {
    use super::RawSurface;
    use crate::error::{MeccanoError, Result};

    proptest::proptest! {
        #[test]
        fn readers_never_panic_on_arbitrary_bytes(bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..400)) {
            let _ = super::read_obj::parse_obj(&bytes, "fuzz.obj");
            let _ = super::read_off::parse_off(&bytes, "fuzz.off");
        }
    }

    /// Each text must fail to parse with a `Parse` error naming the given line.
    pub fn assert_errors_name_lines(parse: fn(&[u8], &str) -> Result<RawSurface>, cases: &[(&[u8], usize)]) {
        for &(text, line) in cases {
            match parse(text, "bad") {
                Err(MeccanoError::Parse { line: l, .. }) => assert_eq!(l, line, "{:?}", String::from_utf8_lossy(text)),
                other => panic!("{other:?} for {:?}", String::from_utf8_lossy(text)),
            }
        }
    }
}
