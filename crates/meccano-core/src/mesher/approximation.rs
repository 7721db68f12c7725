//! The paper's boundary approximation measure d(T): how far a mapped boundary triangle is from
//! the surface, as the largest volume of the tetrahedra formed by the mapped triangle and the
//! mapped Gauss points of that triangle (Section 2, step 3).

use crate::param::boundary_map::BoundaryMap;
use crate::error::{MeccanoError, Result};
use crate::geometry::{cross, dot, sub, Point3};

/// Barycentric coordinates of the 7-point Gauss rule on a triangle (degree 5, Dunavant).
pub(crate) const GAUSS_7: [[f64; 3]; 7] = [
    [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
    [0.059_715_871_789_770, 0.470_142_064_105_115, 0.470_142_064_105_115],
    [0.470_142_064_105_115, 0.059_715_871_789_770, 0.470_142_064_105_115],
    [0.470_142_064_105_115, 0.470_142_064_105_115, 0.059_715_871_789_770],
    [0.797_426_985_353_087, 0.101_286_507_323_456, 0.101_286_507_323_456],
    [0.101_286_507_323_456, 0.797_426_985_353_087, 0.101_286_507_323_456],
    [0.101_286_507_323_456, 0.101_286_507_323_456, 0.797_426_985_353_087],
];

/// d(T) of one boundary triangle of the meccano.
///
/// Inputs: `tri` the triangle's three vertices in meccano coordinates (on the meccano
/// boundary), `map` Pi.
/// Output: max over the Gauss points g of |det[Pi(b)-Pi(a), Pi(c)-Pi(a), Pi(g)-Pi(a)]| / 6.
pub fn triangle_distance(map: &dyn BoundaryMap, tri: [Point3; 3]) -> Result<f64> {
    distance_at_gauss_points(map, tri, mapped_corners(map, tri)?)
}

/// Pi of a triangle's three corners.
pub fn mapped_corners(map: &dyn BoundaryMap, tri: [Point3; 3]) -> Result<[Point3; 3]> {
    Ok([map.map_point(tri[0])?, map.map_point(tri[1])?, map.map_point(tri[2])?])
}

/// d(T) given the mapped corners `p` of `tri`.
pub fn distance_at_gauss_points(map: &dyn BoundaryMap, tri: [Point3; 3], p: [Point3; 3]) -> Result<f64> {
    let [a, b, c] = tri;
    let [pa, pb, pc] = p;
    let n = cross(sub(pb, pa), sub(pc, pa));
    let mut d: f64 = 0.0;
    for w in GAUSS_7 {
        let g = [0, 1, 2].map(|k| w[0] * a[k] + w[1] * b[k] + w[2] * c[k]);
        let pg = map.map_point(g)?;
        d = d.max(dot(n, sub(pg, pa)).abs() / 6.0);
    }
    Ok(d)
}

/// How far a mapped boundary triangle turns away from the surface it stands for, as the
/// cosine of the largest angle between its normal and the normals of its four mapped
/// midpoint children (the triangles one uniform split would make). Scale-free, unlike d(T):
/// a small triangle can have a tiny d(T) and still fold over the surface, and the inner
/// node behind a fold has no valid position. -1 if the mapped triangle or a child is
/// degenerate.
///
/// Inputs: `tri` the triangle's vertices in meccano coordinates, `p` their images
/// ([`mapped_corners`]), `map` Pi.
pub fn normal_deviation(map: &dyn BoundaryMap, tri: [Point3; 3], p: [Point3; 3]) -> Result<f64> {
    let mid = |i: usize, j: usize| [0, 1, 2].map(|k| 0.5 * (tri[i][k] + tri[j][k]));
    let [pa, pb, pc] = p;
    let [mab, mbc, mca] = [map.map_point(mid(0, 1))?, map.map_point(mid(1, 2))?, map.map_point(mid(2, 0))?];
    let unit_normal = |a: Point3, b: Point3, c: Point3| {
        let n = cross(sub(b, a), sub(c, a));
        let l = dot(n, n).sqrt();
        (l > 0.0).then(|| n.map(|x| x / l))
    };
    let Some(n) = unit_normal(pa, pb, pc) else { return Ok(-1.0) };
    let mut worst: f64 = 1.0;
    for (a, b, c) in [(pa, mab, mca), (mab, pb, mbc), (mca, mbc, pc), (mab, mbc, mca)] {
        match unit_normal(a, b, c) {
            Some(m) => worst = worst.min(dot(n, m)),
            None => return Ok(-1.0),
        }
    }
    Ok(worst)
}

/// Whether Pi takes the whole of a meccano boundary triangle (its corners, edge midpoints and
/// centroid) into the star of one surface vertex: there the surface is one cone, the cone is
/// the same at every scale, and so is the fold [`normal_deviation`] measures on a face that a
/// strongly anisotropic map crushes (a polycube map's cut start over a sliver triangle of the
/// input: the varying torus's faces were split to the level cap, 30, and the slivers there
/// could not be untangled). Refining such a face cannot resolve the surface any better, so
/// the fold test stops at it. False for maps that cannot name their triangles.
pub fn within_one_star(map: &dyn BoundaryMap, tri: [Point3; 3]) -> Result<bool> {
    let mid = |w: [f64; 3]| [0, 1, 2].map(|k| w[0] * tri[0][k] + w[1] * tri[1][k] + w[2] * tri[2][k]);
    let third = 1.0 / 3.0;
    let probes = [tri[0], tri[1], tri[2], mid([0.5, 0.5, 0.0]), mid([0.0, 0.5, 0.5]), mid([0.5, 0.0, 0.5]), mid([third; 3])];
    let Some(tris) = map.surface_triangles(&probes)? else { return Ok(false) };
    Ok(tris[0].iter().any(|v| tris.iter().all(|t| t.contains(v))))
}

/// The refinement's tolerance: the paper's d(T), an absolute volume or one relative to the cube
/// of the surface's bounding-box diagonal (d(T) <= eps_rel * diag^3); or a length, the largest
/// distance between the mesh boundary and the surface ([`super::length_error`]), absolute or
/// relative to the diagonal. Relative tolerances do not depend on the model's units or position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Tolerance {
    Absolute(f64),
    Relative(f64),
    Length(f64),
    LengthRelative(f64),
}

impl Tolerance {
    /// The absolute tolerance (a volume for d(T), a length for the distance) for a surface
    /// with bounding-box diagonal `diag`.
    pub fn absolute(self, diag: f64) -> Result<f64> {
        let eps = match self {
            Tolerance::Absolute(e) | Tolerance::Length(e) => e,
            Tolerance::Relative(r) => r * diag.powi(3),
            Tolerance::LengthRelative(r) => r * diag,
        };
        if !(eps > 0.0 && eps.is_finite()) {
            return Err(MeccanoError::InvalidInput(format!("tolerance must be a positive finite number, got {self:?} (diagonal {diag})")));
        }
        Ok(eps)
    }

    /// Whether it bounds the distance to the surface (a length) rather than d(T).
    pub fn is_length(self) -> bool {
        matches!(self, Tolerance::Length(_) | Tolerance::LengthRelative(_))
    }

    /// The power of a length the tolerance scales with (3 for d(T), 1 for the distance).
    pub fn dimension(self) -> i32 {
        if self.is_length() { 1 } else { 3 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::param::boundary_map::StarShapedMap;

    #[test]
    fn distance_on_the_sphere_shrinks_like_h4() {
        // Area ~ h^2 times deviation ~ h^2: halving the triangle divides d(T) by about 16.
        let map = StarShapedMap::ellipsoid([0.0; 3], [1.0; 3]);
        let tri = |h: f64| [[0.5, 0.5, 1.0], [0.5 + h, 0.5, 1.0], [0.5, 0.5 + h, 1.0]];
        let d1 = triangle_distance(&map, tri(0.1)).unwrap();
        let d2 = triangle_distance(&map, tri(0.05)).unwrap();
        assert!(d1 > 0.0);
        let ratio = d1 / d2;
        assert!((ratio - 16.0).abs() < 2.0, "ratio {ratio}");
        assert!(triangle_distance(&map, [[0.5, 0.5, 0.5], [1.0, 0.5, 0.5], [1.0, 1.0, 1.0]]).is_err());
    }

    #[test]
    fn a_face_inside_one_vertex_star_is_found_and_a_larger_one_is_not() {
        use crate::param::polycube::PolycubeBoundary;
        use crate::param::polycube_map::PolycubeMap;
        let (cubes, v, f, q) = crate::param::shapes::toroid_torus(3, 3.0, &|_| 1.0);
        let b = PolycubeBoundary::new(&cubes).unwrap();
        let map = PolycubeMap::from_vertex_map(b, &v, &f, &q, Default::default()).unwrap();
        // a vertex inside the top chart (z = 1), off the chart's edges
        let i = (0..q.len()).find(|&i| q[i][2] == 1.0 && map.boundary.charts_at(q[i]).len() == 1).unwrap();
        let at = |h: f64| [q[i], [q[i][0] + h, q[i][1], 1.0], [q[i][0], q[i][1] + h, 1.0]];
        assert!(within_one_star(&map, at(1e-4)).unwrap());
        // a face across a unit square of the chart covers many surface triangles
        assert!(!within_one_star(&map, [[0.1, 0.1, 1.0], [0.9, 0.1, 1.0], [0.1, 0.9, 1.0]]).unwrap());
        // a map that cannot name its triangles never skips the fold test
        let sphere = StarShapedMap::ellipsoid([0.0; 3], [1.0; 3]);
        assert!(!within_one_star(&sphere, [[0.5, 0.5, 1.0], [0.5001, 0.5, 1.0], [0.5, 0.5001, 1.0]]).unwrap());
    }

    #[test]
    fn relative_tolerance_scales_with_the_diagonal_cubed() {
        assert_eq!(Tolerance::Relative(1e-3).absolute(2.0).unwrap(), 8e-3);
        assert_eq!(Tolerance::Absolute(0.5).absolute(2.0).unwrap(), 0.5);
        assert!(Tolerance::Absolute(-1.0).absolute(2.0).is_err());
        assert!(Tolerance::Relative(f64::NAN).absolute(2.0).is_err());
        assert_eq!(Tolerance::LengthRelative(1e-3).absolute(2.0).unwrap(), 2e-3);
        assert!(Tolerance::Length(0.0).absolute(2.0).is_err());
    }
}
