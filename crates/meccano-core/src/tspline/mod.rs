//! Trivariate cubic T-splines from the meccano's volume parameterization (the paper's
//! Section 5; Escobar et al., CMAME 200, 2011).
//!
//! The meccano mesh gives each node a position in the meccano cube and one in the solid, so a
//! piecewise-linear volume map phi: cube -> solid ([`volume_map`]). An octree of the cube is
//! subdivided until no leaf holds a mesh node in its interior and 0-balanced ([`tmesh`]); its
//! vertices are the anchors, each with local knot vectors found by ray casting
//! ([`anchors`]) and a tensor-product cubic B-spline as blending function ([`basis`]). The
//! control points interpolate phi at the anchors ([`fit`]). Bezier extraction writes each leaf
//! as rational cubic Bezier elements ([`bezier`]), on which the Jacobian is checked at the
//! centre and at 4^3 Gauss points ([`jacobian`]); cells with a non-positive Jacobian are
//! refined and the control points of what refinement cannot fix are optimised ([`repair`]).
//!
//! Coordinates: the engine works in the unit cube; [`MeccanoVolume::new`] takes the mesh's
//! parametric coordinates in any units and position (the meccano cube is their bounding box),
//! so results do not depend on the model's units.
//!
//! Imports: geometry only.

pub mod anchors;
pub mod basis;
pub mod bezier;
pub mod fairing;
pub mod fit;
pub mod jacobian;
pub mod quality;
pub mod repair;
pub mod tmesh;
pub mod volume_map;

use crate::error::{MeccanoError, Result};
use crate::geometry::{cross, dot, sub, Point3};
use anchors::{anchors, KnotVectors};
use basis::{leaf_functions, rational_basis};
use bezier::{bezier_cell, extract, BezierCell, Element};
use rayon::prelude::*;
use tmesh::{snap, TMesh, GRID, MAX_LEVEL};
use volume_map::VolumeMap;

/// A meccano mesh as the T-spline sees it: the parametric nodes in the unit cube, the physical
/// nodes, the tetrahedra, and the frame of the user's parametric coordinates.
pub struct MeccanoVolume {
    pub unit: Vec<Point3>,
    pub physical: Vec<Point3>,
    pub tets: Vec<[u32; 4]>,
    /// Lower corner and edge of the meccano cube in the mesh's parametric coordinates.
    pub cube_origin: Point3,
    pub cube_edge: f64,
}

fn signed_volume(p: &[Point3], t: &[u32; 4]) -> f64 {
    let a = p[t[0] as usize];
    dot(sub(p[t[1] as usize], a), cross(sub(p[t[2] as usize], a), sub(p[t[3] as usize], a))) / 6.0
}

impl MeccanoVolume {
    /// Checks, before any work: the parametric nodes span a cube that the parametric
    /// tetrahedra fill (else: a polycube meccano, genus > 0, not supported), and every
    /// parametric tetrahedron has the orientation of its physical one (else: the volume map is
    /// inverted). Indices must be in range (the caller checks them).
    pub fn new(parametric: &[Point3], physical: &[Point3], tets: &[[u32; 4]]) -> Result<MeccanoVolume> {
        if parametric.len() != physical.len() {
            return Err(MeccanoError::BadShape {
                what: "parametric coordinates",
                expected: format!("one row per mesh node ({})", physical.len()),
                got: format!("{} rows", parametric.len()),
            });
        }
        if tets.is_empty() {
            return Err(MeccanoError::InvalidInput("the mesh has no tetrahedra".into()));
        }
        for (i, p) in parametric.iter().chain(physical.iter()).enumerate() {
            if !p.iter().all(|x| x.is_finite()) {
                return Err(MeccanoError::NonFiniteCoordinate { vertex: i % parametric.len(), x: p[0], y: p[1], z: p[2] });
            }
        }
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in parametric {
            for d in 0..3 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let edge = ext[0].max(ext[1]).max(ext[2]);
        if !(edge > 0.0) || ext.iter().any(|&e| (e - edge).abs() > 1e-6 * edge) {
            return Err(MeccanoError::InvalidInput(format!(
                "the parametric coordinates span a {:.6e} x {:.6e} x {:.6e} box, not a cube: they are not a meccano cube's",
                ext[0], ext[1], ext[2]
            )));
        }
        let unit: Vec<Point3> = parametric.iter().map(|p| [0, 1, 2].map(|d| ((p[d] - lo[d]) / edge).clamp(0.0, 1.0))).collect();
        let mut inverted = 0usize;
        let mut first = None;
        let mut filled = 0.0;
        for (i, t) in tets.iter().enumerate() {
            let vp = signed_volume(&unit, t);
            let vx = signed_volume(physical, t);
            filled += vp.abs();
            if !(vp * vx > 0.0) {
                inverted += 1;
                first.get_or_insert(i);
            }
        }
        if inverted > 0 {
            return Err(MeccanoError::InvalidInput(format!(
                "the volume parameterization is inverted: {inverted} of {} parametric tetrahedra (first: element {}) are degenerate or oriented against their physical element, so the map from the meccano to the solid is not one-to-one",
                tets.len(),
                first.unwrap()
            )));
        }
        if (filled - 1.0).abs() > 1e-6 {
            return Err(MeccanoError::InvalidInput(format!(
                "the parametric tetrahedra fill {:.4} % of their bounding cube: the meccano is not one cube (a genus > 0 solid has a polycube meccano, and polycube T-meshes are not implemented)",
                100.0 * filled
            )));
        }
        Ok(MeccanoVolume { unit, physical: physical.to_vec(), tets: tets.to_vec(), cube_origin: lo, cube_edge: edge })
    }

    /// The octree level each node asks for: the finest 2^-l grid its shortest parametric edge
    /// fits (a Kossaczky node of a cube of side 2^-l has incident edges of length 2^-l to
    /// sqrt(3) 2^-l), so that a node at its Kossaczky position is a vertex of that grid.
    pub fn node_levels(&self) -> Vec<u8> {
        let mut emin = vec![f64::INFINITY; self.unit.len()];
        for t in &self.tets {
            for a in 0..4 {
                for b in a + 1..4 {
                    let (i, j) = (t[a] as usize, t[b] as usize);
                    let d = sub(self.unit[i], self.unit[j]);
                    let l = dot(d, d).sqrt();
                    emin[i] = emin[i].min(l);
                    emin[j] = emin[j].min(l);
                }
            }
        }
        emin.iter().map(|&e| if e.is_finite() && e > 0.0 { ((1.0 / e).log2() - 1e-9).ceil().clamp(0.0, MAX_LEVEL as f64) as u8 } else { MAX_LEVEL }).collect()
    }

    /// The paper's T-mesh: the cube split until no leaf holds a node in its interior, each node
    /// taken at the nearest vertex of its own level's grid (exactly where it is for a node at
    /// its Kossaczky position; a node moved by smoothing or untangling is snapped back to that
    /// grid, so the rule ends), then 0-balanced.
    pub fn tmesh(&self) -> TMesh {
        let levels = self.node_levels();
        let pts: Vec<[u32; 3]> = self.unit.iter().zip(&levels).map(|(&p, &l)| snap(p, l)).collect();
        let mut tm = TMesh::root();
        tm.subdivide_around(&pts, MAX_LEVEL);
        tm.balance();
        tm
    }
}

/// A T-spline over a T-mesh of the unit cube: anchors, their knot vectors, the blending
/// functions on each leaf, and one control point per anchor.
#[derive(Clone)]
pub struct TSpline {
    pub tmesh: TMesh,
    pub leaves: Vec<usize>,
    pub anchors: Vec<[u32; 3]>,
    pub knots: Vec<KnotVectors>,
    pub leaf_funcs: Vec<Vec<u32>>,
    leaf_index: Vec<u32>,
    pub control: Vec<Point3>,
}

impl TSpline {
    /// The basis of a T-mesh (control points at the origin).
    pub fn new(tmesh: TMesh) -> TSpline {
        let leaves = tmesh.leaves();
        let (anchors, knots) = anchors(&tmesh);
        let leaf_funcs = leaf_functions(&tmesh, &leaves, &knots);
        let mut leaf_index = vec![u32::MAX; tmesh.cells.len()];
        for (i, &c) in leaves.iter().enumerate() {
            leaf_index[c] = i as u32;
        }
        let control = vec![[0.0; 3]; anchors.len()];
        TSpline { tmesh, leaves, anchors, knots, leaf_funcs, leaf_index, control }
    }

    /// An anchor in unit-cube coordinates.
    pub fn anchor_point(&self, a: usize) -> Point3 {
        self.anchors[a].map(|x| x as f64 / GRID as f64)
    }

    /// The leaf (index into `leaves`) whose half-open box holds x (unit cube).
    pub fn leaf_of(&self, x: Point3) -> usize {
        let q = x.map(|v| (v.clamp(0.0, 1.0) * GRID as f64).floor() as u32);
        self.leaf_index[self.tmesh.leaf_at(q)] as usize
    }

    /// (anchor, R_a(x)) for the functions that do not vanish at x.
    pub fn basis_at(&self, x: Point3) -> Vec<(u32, f64)> {
        rational_basis(&self.knots, &self.leaf_funcs[self.leaf_of(x)], x)
    }

    /// S(x) = sum_a P_a R_a(x).
    pub fn evaluate(&self, x: Point3) -> Point3 {
        let mut y = [0.0; 3];
        for (a, r) in self.basis_at(x) {
            for d in 0..3 {
                y[d] += r * self.control[a as usize][d];
            }
        }
        y
    }

    /// The collocation matrix R_a(x_i) by rows (in parallel).
    pub fn collocation(&self, xs: &[Point3]) -> fit::Rows {
        xs.par_iter().map(|&x| self.basis_at(x)).collect()
    }

    /// The interpolation points: each blending function's Greville point (its anchor wherever
    /// the knot vector is symmetric about it, as on every uniform region; distinct points for
    /// the two functions of a boundary vertex).
    pub fn interpolation_points(&self) -> Vec<Point3> {
        (0..self.anchors.len()).map(|a| self.greville(a)).collect()
    }

    /// Control points interpolating `target` (one value per function, at
    /// [`TSpline::interpolation_points`]), the iterative solve started from the current control
    /// points; returns the relative residual of the solve.
    pub fn interpolate(&mut self, target: &[Point3]) -> Result<f64> {
        Ok(self.interpolate_rows(target)?.0)
    }

    /// [`TSpline::interpolate`], also returning the collocation rows.
    fn interpolate_rows(&mut self, target: &[Point3]) -> Result<(f64, fit::Rows)> {
        let pts = self.interpolation_points();
        let rows = self.collocation(&pts);
        let (p, res) = fit::solve_from(&rows, target, &self.control)?;
        self.control = p;
        Ok((res, rows))
    }

    /// Control points by least squares over the interpolation rows and the `nodes` (unit cube)
    /// with values `at_nodes`: the interpolant first, then LSMR from it, so the sum of squared
    /// residuals at the nodes is at most the interpolant's. Returns the interpolation residual
    /// and LSMR's relative normal-equations residual.
    pub fn fit_least_squares(&mut self, target: &[Point3], nodes: &[Point3], at_nodes: &[Point3]) -> Result<(f64, f64)> {
        let (res, mut rows) = self.interpolate_rows(target)?;
        rows.extend(self.collocation(nodes));
        let rhs: Vec<Point3> = target.iter().chain(at_nodes).copied().collect();
        let (p, lsq) = fit::least_squares(&rows, &rhs, self.anchors.len(), &self.control, &[], 1e-3)?;
        self.control = p;
        Ok((res, lsq))
    }

    /// The same least squares from the current control points, those with `fixed[a]` held.
    pub fn refit_least_squares(&mut self, target: &[Point3], nodes: &[Point3], at_nodes: &[Point3], fixed: &[bool]) -> Result<f64> {
        let mut rows = self.collocation(&self.interpolation_points());
        rows.extend(self.collocation(nodes));
        let rhs: Vec<Point3> = target.iter().chain(at_nodes).copied().collect();
        let (p, lsq) = fit::least_squares(&rows, &rhs, self.anchors.len(), &self.control, fixed, 1e-3)?;
        self.control = p;
        Ok(lsq)
    }

    /// The faired fit: control points minimising sum_g sum_i w_gi^2 |S(u_gi) - x_gi|^2 +
    /// lambda E(P) over data sets g (rows of the collocation matrix at points u_gi, values x_gi,
    /// row weights w_gi), E the thin-plate fairing energy of the control net ([`fairing`]). LSMR
    /// from `x0` to `tol` of the normal-equations residual, the control points with `fixed[a]`
    /// held; returns its relative residual.
    pub fn fit_faired(&mut self, data: &[(&fit::Rows, &[Point3], &[f64])], lambda: f64, x0: &[Point3], fixed: &[bool], tol: f64) -> Result<f64> {
        let mut rows: fit::Rows = Vec::new();
        let mut rhs: Vec<Point3> = Vec::new();
        for (r, at, w) in data {
            rows.extend(r.iter().zip(w.iter()).map(|(r, &w)| r.iter().map(|&(a, v)| (a, w * v)).collect::<Vec<_>>()));
            rhs.extend(at.iter().zip(w.iter()).map(|(x, &w)| x.map(|v| w * v)));
        }
        let fair = fairing::thin_plate_rows(&self.knots, lambda.sqrt());
        rhs.extend(std::iter::repeat_n([0.0; 3], fair.len()));
        rows.extend(fair);
        let (p, res) = fit::least_squares(&rows, &rhs, self.anchors.len(), x0, fixed, tol)?;
        self.control = p;
        Ok(res)
    }

    /// Bezier elements with their extraction operators.
    pub fn extraction(&self) -> Vec<Element> {
        extract(&self.tmesh, &self.leaves, &self.knots, &self.leaf_funcs)
    }

    /// The rational Bezier form of each element for the current control points.
    pub fn bezier_cells(&self, elements: &[Element]) -> Vec<BezierCell> {
        elements.par_iter().map(|e| bezier_cell(e, &self.control)).collect()
    }

    /// Greville point of an anchor's blending function (the mean of its 3 middle knots per axis).
    pub fn greville(&self, a: usize) -> Point3 {
        let kv = &self.knots[a];
        [0, 1, 2].map(|d| ((kv[d][1] + kv[d][2] + kv[d][3]) / 3.0).clamp(0.0, 1.0))
    }
}

/// phi at every interpolation point of a T-spline; an error names a point off the parametric mesh.
pub fn phi_at_interpolation_points(ts: &TSpline, map: &VolumeMap) -> Result<Vec<Point3>> {
    let pts = ts.interpolation_points();
    map.map_all(&pts)
        .into_iter()
        .enumerate()
        .map(|(a, y)| y.ok_or_else(|| MeccanoError::InvalidInput(format!("interpolation point {a} at {:?} lies in no parametric tetrahedron: the parametric mesh does not cover the cube", pts[a]))))
        .collect()
}

#[cfg(test)]
mod tests;
