//! Pi as plain data: the cube parameterization's surface triangulation, each of its vertices'
//! unit-cube position and face label, and the user's cube. That is all Pi needs (it is linear
//! on each triangle), so a saved mesh rebuilds its map without solving the parameterization
//! again, and the rebuilt map gives the same bits as the original [`crate::param::CubeMap`].

use crate::param::boundary_map::BoundaryMap;
use crate::error::{MeccanoError, Result};
use crate::geometry::Point3;
use crate::param::cube::Face;
use crate::param::pi::{pi_unit, PiIndex};

#[derive(Debug, Clone)]
pub struct SurfaceMap {
    /// Lower corner and edge of the user's cube.
    pub origin: Point3,
    pub edge: f64,
    /// v #V by 3, f #F by 3: the surface triangulation the map is linear on (the input
    /// surface with some edges split at their midpoints, so the same surface).
    pub v: Vec<Point3>,
    pub f: Vec<[u32; 3]>,
    /// #F cube face of each triangle, #V unit-cube position of each vertex.
    pub label: Vec<Face>,
    pub uvw: Vec<Point3>,
    index: PiIndex,
}

impl PartialEq for SurfaceMap {
    fn eq(&self, o: &Self) -> bool {
        // The index is a function of the data.
        self.origin == o.origin && self.edge == o.edge && self.v == o.v && self.f == o.f && self.label == o.label && self.uvw == o.uvw
    }
}

impl SurfaceMap {
    /// The map of a solved parameterization.
    pub fn from_cube_map(m: &crate::param::CubeMap) -> SurfaceMap {
        SurfaceMap::new(m.origin, m.edge, m.v.clone(), m.f.clone(), m.label.clone(), m.uvw.clone()).expect("a solved cube map is consistent")
    }

    /// The same map with its surface and cube in user coordinates (`frame.to_user`); the cube
    /// positions, and so Pi's index, do not depend on the frame and are kept.
    pub fn to_user(self, frame: &crate::geometry::frame::Frame) -> SurfaceMap {
        let v = self.v.iter().map(|&p| frame.to_user(p)).collect();
        SurfaceMap { origin: frame.to_user(self.origin), edge: self.edge * frame.scale, v, ..self }
    }

    /// The map from saved data. Errors: arrays of different lengths, indices out of range,
    /// labels outside 0..6, a non-positive cube edge.
    pub fn new(origin: Point3, edge: f64, v: Vec<Point3>, f: Vec<[u32; 3]>, label: Vec<Face>, uvw: Vec<Point3>) -> Result<SurfaceMap> {
        let bad = |m: String| Err(MeccanoError::InvalidInput(format!("surface map: {m}")));
        if !(edge > 0.0 && edge.is_finite()) || !origin.iter().all(|c| c.is_finite()) {
            return bad(format!("cube origin {origin:?} and edge {edge} must be finite, the edge positive"));
        }
        if uvw.len() != v.len() || label.len() != f.len() {
            return bad(format!("{} vertices but {} cube positions, {} triangles but {} labels", v.len(), uvw.len(), f.len(), label.len()));
        }
        if let Some(t) = f.iter().position(|t| t.iter().any(|&i| i as usize >= v.len())) {
            return bad(format!("triangle {t} refers to a vertex beyond the {} vertices", v.len()));
        }
        if let Some(t) = label.iter().position(|&l| l >= 6) {
            return bad(format!("triangle {t} has cube face {} (must be 0..6)", label[t]));
        }
        let index = PiIndex::new(&f, &label, &uvw);
        Ok(SurfaceMap { origin, edge, v, f, label, uvw, index })
    }
}

impl BoundaryMap for SurfaceMap {
    fn map_point(&self, q: Point3) -> Result<Point3> {
        Ok(self.map_points(&[q])?[0])
    }

    /// The same arithmetic as the cube map's (through the user's cube and back), so the points
    /// are bit for bit those the pipeline placed.
    fn map_points(&self, q: &[Point3]) -> Result<Vec<Point3>> {
        let unit: Vec<Point3> = q
            .iter()
            .map(|p| {
                let user = [0, 1, 2].map(|k| self.origin[k] + self.edge * p[k]);
                [0, 1, 2].map(|k| (user[k] - self.origin[k]) / self.edge)
            })
            .collect();
        Ok(pi_unit(&self.index, &self.v, &unit, 1e-9)?.0)
    }

    fn cube(&self) -> (Point3, f64) {
        (self.origin, self.edge)
    }

    fn pieces(&self) -> Option<crate::param::boundary_map::MapPieces<'_>> {
        Some(crate::param::boundary_map::MapPieces { meccano: &self.uvw, surface: &self.v, triangles: &self.f })
    }
}
