//! Sliding boundary nodes: a boundary node moves in a 2-D parameter and is mapped back onto the
//! surface, so it never leaves it.
//!
//! In the meccano pipeline the parameter is the node's coordinate on its cube face and the map
//! is the cube parameterization's Pi (face point -> solid surface). The optimiser only needs the
//! [`BoundaryChart`] trait; [`RadialCubeChart`] is an analytic chart (an ellipsoid over the faces
//! of the cube [-1, 1]^3, by normalising the cube point) used to test the sliding mode.

use crate::geometry::Point3;
use crate::param::cube::{self, Face};

/// How boundary nodes slide on the surface.
///
/// Every method takes the node index, so a chart can give each node its own parameter domain
/// (e.g. the cube face it lies on). Implementations must be `Sync`: nodes of one independent
/// set are optimised in parallel.
pub trait BoundaryChart: Sync {
    /// The node's current parameter, or None if the node must stay where it is (e.g. it lies on
    /// a cube corner, where no face or edge parameter describes its neighbourhood).
    fn parameter(&self, node: u32) -> Option<[f64; 2]>;

    /// The surface point at parameter `u` of the node's chart; None if `u` is outside the
    /// chart's domain (the node is then not moved there).
    fn point(&self, node: u32, u: [f64; 2]) -> Option<Point3>;

    /// d point / d u as two columns. The default uses central differences with step
    /// `fd_step`; override it when the map has an exact derivative.
    fn jacobian(&self, node: u32, u: [f64; 2]) -> Option<[Point3; 2]> {
        let h = self.fd_step();
        let mut cols = [[0.0; 3]; 2];
        for (k, col) in cols.iter_mut().enumerate() {
            let mut a = u;
            let mut b = u;
            a[k] += h;
            b[k] -= h;
            // Near the domain's rim fall back to a one-sided difference.
            let (pa, pb, w) = match (self.point(node, a), self.point(node, b)) {
                (Some(pa), Some(pb)) => (pa, pb, 2.0 * h),
                (Some(pa), None) => (pa, self.point(node, u)?, h),
                (None, Some(pb)) => (self.point(node, u)?, pb, h),
                (None, None) => return None,
            };
            for i in 0..3 {
                col[i] = (pa[i] - pb[i]) / w;
            }
        }
        Some(cols)
    }

    /// Told when the optimiser has moved a node to parameter `u` (between independent sets,
    /// never concurrently with `point` calls for that node's neighbours). Charts whose domain
    /// depends on the neighbours' parameters (e.g. keeping a parametric mesh valid) track them
    /// here; the default ignores it.
    fn moved(&self, _node: u32, _u: [f64; 2]) {}

    /// Whether the node may end a sweep at parameter `u` (checked once per move, after the
    /// optimiser chose it; `point` is checked at every trial). The meccano chart refuses a
    /// position that takes a boundary face beyond the distance bound. The default accepts all.
    fn accepts(&self, _node: u32, _u: [f64; 2]) -> bool {
        true
    }

    /// Finite-difference step in parameter units for the default `jacobian`.
    fn fd_step(&self) -> f64 {
        1e-7
    }
}

/// An ellipsoid with semi-axes `a`, parameterized over the faces of the cube [-1, 1]^3 by the
/// ray from the centre: Pi(c) = c / |c ./ a|. Nodes whose cube point lies on exactly one face
/// slide in that face's two free coordinates (kept inside [-1, 1]^2); nodes on cube edges and
/// corners, and inner nodes, stay fixed.
#[derive(Debug, Clone, PartialEq)]
pub struct RadialCubeChart {
    semi_axes: [f64; 3],
    /// Per node: the cube face it slides on and its two face coordinates (the axes after the
    /// face's normal axis, cyclically).
    faces: Vec<Option<(Face, [f64; 2])>>,
}

impl RadialCubeChart {
    /// `cube_points`: the nodes' positions on the cube (#P by 3); nodes with exactly one
    /// coordinate at +-1 (to within `tol`) become sliding nodes.
    pub fn new(cube_points: &[Point3], semi_axes: [f64; 3], tol: f64) -> RadialCubeChart {
        let faces = cube_points
            .iter()
            .map(|c| {
                let on: Vec<usize> = (0..3).filter(|&k| (c[k].abs() - 1.0).abs() <= tol).collect();
                (on.len() == 1).then(|| {
                    let k = on[0];
                    let (i, j) = ((k + 1) % 3, (k + 2) % 3);
                    ((2 * k) as Face + (c[k] > 0.0) as Face, [c[i], c[j]])
                })
            })
            .collect();
        RadialCubeChart { semi_axes, faces }
    }

    /// The point of the cube [-1, 1]^3 on `face` at face coordinates u.
    fn cube_point(face: Face, u: [f64; 2]) -> Point3 {
        let axis = cube::axis(face);
        let mut c = [0.0; 3];
        c[axis] = if cube::side(face) == 1 { 1.0 } else { -1.0 };
        c[(axis + 1) % 3] = u[0];
        c[(axis + 2) % 3] = u[1];
        c
    }

    /// Pi of a point on the cube boundary.
    pub fn map_cube_point(&self, c: Point3) -> Point3 {
        let a = self.semi_axes;
        let r = ((c[0] / a[0]).powi(2) + (c[1] / a[1]).powi(2) + (c[2] / a[2]).powi(2)).sqrt();
        [c[0] / r, c[1] / r, c[2] / r]
    }

    /// Whether `x` lies on the ellipsoid (relative tolerance).
    pub fn on_surface(&self, x: Point3, tol: f64) -> bool {
        let a = self.semi_axes;
        let r2 = (x[0] / a[0]).powi(2) + (x[1] / a[1]).powi(2) + (x[2] / a[2]).powi(2);
        (r2 - 1.0).abs() <= tol
    }

    /// The cube face a sliding node lies on.
    pub fn face(&self, node: u32) -> Option<Face> {
        self.faces.get(node as usize).copied().flatten().map(|(face, _)| face)
    }
}

impl BoundaryChart for RadialCubeChart {
    fn parameter(&self, node: u32) -> Option<[f64; 2]> {
        self.faces.get(node as usize).copied().flatten().map(|(_, u)| u)
    }

    fn point(&self, node: u32, u: [f64; 2]) -> Option<Point3> {
        let (face, _) = self.faces.get(node as usize).copied().flatten()?;
        if !(u[0].abs() <= 1.0 && u[1].abs() <= 1.0) {
            return None;
        }
        Some(self.map_cube_point(Self::cube_point(face, u)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radial_chart_maps_onto_the_ellipsoid_and_only_face_nodes_slide() {
        let cube = [[1.0, 0.2, -0.3], [0.5, 1.0, 1.0], [0.0, 0.0, 0.0], [-0.25, -0.5, -1.0]];
        let chart = RadialCubeChart::new(&cube, [2.0, 1.0, 0.5], 1e-12);
        assert!(chart.parameter(0).is_some());
        assert!(chart.parameter(1).is_none(), "edge node must stay fixed");
        assert!(chart.parameter(2).is_none(), "inner node is not a boundary node");
        assert_eq!(chart.parameter(3), Some([-0.25, -0.5]));
        for u in [[0.0, 0.0], [0.9, -0.9], [-1.0, 1.0]] {
            let x = chart.point(3, u).unwrap();
            assert!(chart.on_surface(x, 1e-14), "{x:?}");
        }
        assert!(chart.point(3, [1.01, 0.0]).is_none());
        // The node's own parameter reproduces its mapped position.
        let x0 = chart.point(0, chart.parameter(0).unwrap()).unwrap();
        let y0 = chart.map_cube_point(cube[0]);
        assert!((0..3).all(|k| (x0[k] - y0[k]).abs() < 1e-15));
    }

    #[test]
    fn default_jacobian_matches_a_secant() {
        let chart = RadialCubeChart::new(&[[0.3, -1.0, 0.4]], [1.5, 1.0, 0.7], 1e-12);
        let u = chart.parameter(0).unwrap();
        let j = chart.jacobian(0, u).unwrap();
        let h = 1e-5;
        for k in 0..2 {
            let mut a = u;
            a[k] += h;
            let pa = chart.point(0, a).unwrap();
            let p0 = chart.point(0, u).unwrap();
            for i in 0..3 {
                assert!(((pa[i] - p0[i]) / h - j[k][i]).abs() < 1e-4);
            }
        }
        // At the rim the one-sided difference still gives a derivative.
        assert!(chart.jacobian(0, [1.0, 1.0]).is_some());
    }
}
