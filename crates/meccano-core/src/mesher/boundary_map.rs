//! The boundary map Pi: points of the unit meccano cube's boundary -> points of the solid's
//! surface. The pipeline only needs this trait; the cube parameterization (issue 4) implements
//! it for triangle surfaces, and [`StarShapedMap`] is an analytic map (a ray from the cube's
//! centre to a star-shaped surface) that tests the pipeline independently of it.
//!
//! Coordinates: the meccano is the unit cube [0,1]^3; the user's cube (the parametric
//! coordinates written out) is `origin + edge * [0,1]^3`.

use crate::error::{MeccanoError, Result};
use crate::geometry::Point3;
use rayon::prelude::*;

/// A one-to-one map from the boundary of the unit cube onto a closed surface.
pub trait BoundaryMap: Sync {
    /// Pi of one unit-cube boundary point (within `1e-12` of the boundary); an error if the
    /// point is off the cube's boundary.
    fn map_point(&self, q: Point3) -> Result<Point3>;

    /// Pi of a batch (parallel, order preserved, the first bad point reported).
    fn map_points(&self, q: &[Point3]) -> Result<Vec<Point3>> {
        q.par_iter().map(|&p| self.map_point(p)).collect()
    }

    /// Lower corner and edge length of the user's cube (placed inside the solid), which the
    /// output's parametric coordinates refer to.
    fn cube(&self) -> (Point3, f64);
}

/// Distance of a unit-cube point from the cube's boundary surface (0 on it).
pub fn off_boundary(q: Point3) -> f64 {
    let outside: f64 = q.iter().map(|&c| (-c).max(c - 1.0).max(0.0).powi(2)).sum::<f64>().sqrt();
    if outside > 0.0 {
        outside
    } else {
        q.iter().map(|&c| c.min(1.0 - c)).fold(f64::INFINITY, f64::min)
    }
}

/// A star-shaped surface x = c + r(d) d over the unit directions d, where r is an ellipsoid's
/// radius modulated by smooth bumps: r(d) = (1 + sum_k a_k cos(w_k . d)) / |d ./ s|.
/// Pi sends cube point q to the surface point on the ray from the cube centre through q.
#[derive(Debug, Clone, PartialEq)]
pub struct StarShapedMap {
    pub center: Point3,
    pub semi_axes: [f64; 3],
    /// (amplitude, wave vector) of each bump; amplitudes must sum to less than 1 in absolute
    /// value so the radius stays positive.
    pub bumps: Vec<(f64, Point3)>,
    /// Edge of the user's cube (its centre is `center`).
    pub cube_edge: f64,
}

impl StarShapedMap {
    /// An ellipsoid with semi-axes `s`, centred at `c`, with the cube of edge min(s) (inside).
    pub fn ellipsoid(c: Point3, s: [f64; 3]) -> StarShapedMap {
        StarShapedMap { center: c, semi_axes: s, bumps: Vec::new(), cube_edge: s.iter().cloned().fold(f64::INFINITY, f64::min) }
    }

    /// Checks the parameters (finite, positive axes, bumps small enough).
    pub fn validate(&self) -> Result<()> {
        let amp: f64 = self.bumps.iter().map(|b| b.0.abs()).sum();
        if !(self.semi_axes.iter().all(|&a| a > 0.0 && a.is_finite()) && amp < 1.0 && self.cube_edge > 0.0) {
            return Err(MeccanoError::InvalidInput(format!(
                "star-shaped map needs positive semi-axes {:?}, bump amplitudes summing below 1 (got {amp}) and a positive cube edge",
                self.semi_axes
            )));
        }
        Ok(())
    }

    /// Surface point in direction d (|d| = 1).
    pub fn surface_point(&self, d: Point3) -> Point3 {
        let s = self.semi_axes;
        let e = ((d[0] / s[0]).powi(2) + (d[1] / s[1]).powi(2) + (d[2] / s[2]).powi(2)).sqrt();
        let bump: f64 = self.bumps.iter().map(|(a, w)| a * (w[0] * d[0] + w[1] * d[1] + w[2] * d[2]).cos()).sum();
        let r = (1.0 + bump) / e;
        [0, 1, 2].map(|k| self.center[k] + r * d[k])
    }

    /// A triangulation of the surface: an n x n grid on each cube face, mapped by Pi
    /// (vertices shared along cube edges, outward oriented). Returns (V #V by 3, F #F by 3).
    pub fn triangulate(&self, n: usize) -> (Vec<Point3>, Vec<[u32; 3]>) {
        let (v_unit, f) = cube_surface_grid(n);
        let v = v_unit.iter().map(|&q| self.map_point(q).expect("grid points lie on the cube")).collect();
        (v, f)
    }
}

impl BoundaryMap for StarShapedMap {
    fn map_point(&self, q: Point3) -> Result<Point3> {
        let dist = off_boundary(q);
        if dist > 1e-12 {
            return Err(MeccanoError::InvalidInput(format!("boundary map: point {q:?} is {dist:e} off the cube boundary")));
        }
        let d = [q[0] - 0.5, q[1] - 0.5, q[2] - 0.5];
        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        Ok(self.surface_point(d.map(|x| x / l)))
    }

    fn cube(&self) -> (Point3, f64) {
        (self.center.map(|c| c - 0.5 * self.cube_edge), self.cube_edge)
    }
}

/// The boundary of the unit cube as an n x n grid of squares per face, two triangles each,
/// outward oriented, vertices merged along edges. Returns (V #V by 3, F 12 n^2 by 3).
pub fn cube_surface_grid(n: usize) -> (Vec<Point3>, Vec<[u32; 3]>) {
    let n = n.max(1);
    let mut index = std::collections::HashMap::new();
    let mut v: Vec<Point3> = Vec::new();
    let mut f = Vec::with_capacity(12 * n * n);
    for axis in 0..3 {
        for side in 0..2 {
            let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
            let mut id = |a: usize, b: usize| -> u32 {
                let mut key = [0usize; 3];
                key[axis] = side * n;
                key[i] = a;
                key[j] = b;
                *index.entry(key).or_insert_with(|| {
                    v.push(key.map(|k| k as f64 / n as f64));
                    (v.len() - 1) as u32
                })
            };
            for a in 0..n {
                for b in 0..n {
                    let (p00, p10, p11, p01) = (id(a, b), id(a + 1, b), id(a + 1, b + 1), id(a, b + 1));
                    // (i, j, axis) is right-handed, so (i, j) order is outward on the max side.
                    if side == 1 {
                        f.push([p00, p10, p11]);
                        f.push([p00, p11, p01]);
                    } else {
                        f.push([p00, p11, p10]);
                        f.push([p00, p01, p11]);
                    }
                }
            }
        }
    }
    (v, f)
}
