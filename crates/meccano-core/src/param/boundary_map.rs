//! The boundary map Pi: points of the meccano's boundary -> points of the solid's surface.
//! The mesher only needs the [`BoundaryMap`] trait; the cube parameterization
//! ([`crate::param::CubeMap`]) and the polycube map ([`crate::param::polycube_map::PolycubeMap`])
//! implement it for triangle surfaces, [`StarShapedMap`] is an analytic map (a ray from the
//! cube's centre to a star-shaped surface) that tests the pipeline independently of them, and
//! [`RayCastMap`] casts the same rays onto a triangle surface that is star-shaped about its
//! centroid.
//!
//! Coordinates: the meccano is a polycube in its integer frame ([`BoundaryMap::domain`]; the
//! unit cube [0,1]^3 for the cube meccano); the user's meccano (the parametric coordinates
//! written out) is `origin + edge * q`.

use super::pi::distance_to_boundary;
use crate::error::{MeccanoError, Result};
use crate::geometry::Point3;
use crate::param::polycube::PolycubeBoundary;
use rayon::prelude::*;

/// A one-to-one map from the boundary of a polycube meccano (the unit cube by default) onto a
/// closed surface.
pub trait BoundaryMap: Sync {
    /// The meccano: its cubes, charts and the membership of boundary points. The unit cube
    /// unless the map says otherwise.
    fn domain(&self) -> &PolycubeBoundary {
        PolycubeBoundary::unit_cube()
    }

    /// Pi of one meccano boundary point (polycube coordinates); an error if the point is off
    /// the meccano's boundary.
    fn map_point(&self, q: Point3) -> Result<Point3>;

    /// Pi of a batch (parallel, order preserved, the first bad point reported).
    fn map_points(&self, q: &[Point3]) -> Result<Vec<Point3>> {
        q.par_iter().map(|&p| self.map_point(p)).collect()
    }

    /// The solid-frame position of the meccano's point 0 and the length of its unit cube
    /// (the user's cube or polycube, placed inside the solid), which the output's parametric
    /// coordinates refer to.
    fn cube(&self) -> (Point3, f64);

    /// A meccano point in the user's frame (the frame of the output's parametric coordinates).
    fn unit_to_user(&self, q: Point3) -> Point3 {
        let (origin, edge) = self.cube();
        [0, 1, 2].map(|k| origin[k] + edge * q[k])
    }

    /// The pieces of a piecewise linear map: each vertex's meccano point and surface point, and
    /// the triangles Pi is linear on (each in one plane of the meccano's boundary). The
    /// refinement measures the exact distance between a mapped boundary face and the surface
    /// from them ([`crate::mesher::length_error`]); analytic maps have none.
    fn pieces(&self) -> Option<MapPieces<'_>> {
        None
    }

    /// The surface triangles (their three vertex ids) Pi takes the points into, for a map
    /// that can name them; None when it cannot (the refinement's fold test then treats every
    /// face alike, see [`crate::mesher::approximation::within_one_star`]).
    fn surface_triangles(&self, _q: &[Point3]) -> Result<Option<Vec<[u32; 3]>>> {
        Ok(None)
    }
}

/// A piecewise linear map's data (see [`BoundaryMap::pieces`]): meccano #V by 3, surface #V by 3,
/// triangles #F by 3.
#[derive(Debug, Clone, Copy)]
pub struct MapPieces<'a> {
    pub meccano: &'a [Point3],
    pub surface: &'a [Point3],
    pub triangles: &'a [[u32; 3]],
}

/// The unit direction from the unit cube's centre to a point of its boundary, for the analytic
/// (radial) maps; a point off the boundary is an error.
fn direction_from_centre(q: Point3) -> Result<Point3> {
    let dist = distance_to_boundary(q);
    if dist > 1e-12 {
        return Err(MeccanoError::InvalidInput(format!("boundary map: point {q:?} is {dist:e} off the cube boundary")));
    }
    let d = [q[0] - 0.5, q[1] - 0.5, q[2] - 0.5];
    let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    Ok(d.map(|x| x / l))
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
        Ok(self.surface_point(direction_from_centre(q)?))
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

/// Pi of a triangle surface that is star-shaped about its volume centroid: the cube point q
/// goes to where the ray from the centroid through direction (q - centre of the cube) meets
/// the surface. It serves surfaces every triangle of which faces the centroid (a check on the
/// cube parameterization); [`RayCastMap::new`] refuses the others.
pub struct RayCastMap {
    center: Point3,
    edge: f64,
    v: Vec<Point3>,
    f: Vec<[u32; 3]>,
    /// The triangles projected onto the unit sphere about the centre (candidate search).
    sphere: crate::geometry::distance::TriangleIndex,
}

impl RayCastMap {
    /// Inputs: V #V by 3, F #F by 3 (closed, outward oriented; as surface intake returns them).
    /// The cube is centred at the volume centroid with the solid's volume (edge = cbrt(vol)).
    /// Errors: zero volume, or a triangle that does not face the centroid (not star-shaped).
    pub fn new(v: &[Point3], f: &[[u32; 3]]) -> Result<RayCastMap> {
        use crate::geometry::{cross, dot, sub};
        // Volume and centroid from the divergence theorem (tetrahedra on the origin).
        let (mut vol, mut c) = (0.0, [0.0; 3]);
        for t in f {
            let [a, b, d] = t.map(|i| v[i as usize]);
            let w = dot(a, cross(b, d)) / 6.0;
            vol += w;
            for k in 0..3 {
                c[k] += w * (a[k] + b[k] + d[k]) / 4.0;
            }
        }
        if !(vol > 0.0) {
            return Err(MeccanoError::InvalidInput(format!("surface encloses volume {vol}; it must be closed and outward oriented")));
        }
        let c = c.map(|x| x / vol);
        let mut sv = Vec::with_capacity(v.len());
        for (i, p) in v.iter().enumerate() {
            let d = sub(*p, c);
            let l = dot(d, d).sqrt();
            if !(l > 0.0) {
                return Err(MeccanoError::InvalidInput(format!("surface vertex {i} is at the centroid {c:?}; the surface is not star-shaped about it")));
            }
            sv.push(d.map(|x| x / l));
        }
        for (i, t) in f.iter().enumerate() {
            let [a, b, d] = t.map(|k| v[k as usize]);
            if crate::geometry::predicates::orient3d(c, a, b, d) != std::cmp::Ordering::Greater {
                return Err(MeccanoError::InvalidInput(format!(
                    "triangle {i} does not face the volume centroid {c:?}: the surface is not star-shaped about it, so it needs the cube parameterization, not the ray-cast map"
                )));
            }
        }
        let sphere = crate::geometry::distance::TriangleIndex::new(&sv, f);
        Ok(RayCastMap { center: c, edge: vol.cbrt(), v: v.to_vec(), f: f.to_vec(), sphere })
    }

    /// Where the ray from the centre in direction d meets triangle t: Some(point) if inside.
    fn hit(&self, t: u32, d: Point3) -> Option<Point3> {
        use crate::geometry::{cross, dot, sub};
        let [a, b, e] = self.f[t as usize].map(|k| self.v[k as usize]);
        let (ab, ae) = (sub(b, a), sub(e, a));
        let n = cross(ab, ae);
        let den = dot(n, d);
        if !(den > 0.0) {
            return None;
        }
        let s = dot(n, sub(a, self.center)) / den;
        let x = [0, 1, 2].map(|k| self.center[k] + s * d[k]);
        // Barycentric coordinates by sub-areas along n (tolerant at shared edges).
        let tol = -1e-12 * dot(n, n);
        let w0 = dot(n, cross(sub(b, x), sub(e, x)));
        let w1 = dot(n, cross(sub(e, x), sub(a, x)));
        let w2 = dot(n, cross(sub(a, x), sub(b, x)));
        (w0 >= tol && w1 >= tol && w2 >= tol).then_some(x)
    }
}

impl BoundaryMap for RayCastMap {
    fn map_point(&self, q: Point3) -> Result<Point3> {
        let d = direction_from_centre(q)?;
        // The hit triangle is among the nearest on the sphere; look further only if needed.
        self.sphere
            .nearest_ids(d)
            .take(256)
            .find_map(|t| self.hit(t, d))
            .or_else(|| (0..self.f.len() as u32).find_map(|t| self.hit(t, d)))
            .ok_or_else(|| MeccanoError::InvalidInput(format!("boundary map: the ray in direction {d:?} misses the surface")))
    }

    fn cube(&self) -> (Point3, f64) {
        (self.center.map(|x| x - 0.5 * self.edge), self.edge)
    }
}

/// The cube parameterization's Pi: unit-cube points go to the user's cube and through
/// `CubeMap::pi`.
impl BoundaryMap for super::CubeMap {
    fn map_point(&self, q: Point3) -> Result<Point3> {
        self.pi_one(self.to_user(q))
    }

    fn map_points(&self, q: &[Point3]) -> Result<Vec<Point3>> {
        let user: Vec<Point3> = q.iter().map(|&p| self.to_user(p)).collect();
        Ok(self.pi(&user)?.0)
    }

    fn cube(&self) -> (Point3, f64) {
        (self.origin, self.edge)
    }

    fn pieces(&self) -> Option<MapPieces<'_>> {
        Some(MapPieces { meccano: &self.uvw, surface: &self.v, triangles: &self.f })
    }
}

/// The polycube map's Pi: polycube points go through `PolycubeMap::pi`.
impl BoundaryMap for crate::param::polycube_map::PolycubeMap {
    fn domain(&self) -> &PolycubeBoundary {
        &self.boundary
    }

    fn map_point(&self, q: Point3) -> Result<Point3> {
        match self.pi_one(q) {
            Some((x, _)) => Ok(x),
            None => Ok(self.pi(&[q])?.0[0]),
        }
    }

    fn map_points(&self, q: &[Point3]) -> Result<Vec<Point3>> {
        Ok(self.pi(q)?.0)
    }

    fn cube(&self) -> (Point3, f64) {
        (self.origin, self.edge)
    }

    fn pieces(&self) -> Option<MapPieces<'_>> {
        Some(MapPieces { meccano: &self.q, surface: &self.v, triangles: &self.f })
    }

    fn surface_triangles(&self, q: &[Point3]) -> Result<Option<Vec<[u32; 3]>>> {
        Ok(Some(self.pi(q)?.1.into_iter().map(|t| self.f[t as usize]).collect()))
    }
}
