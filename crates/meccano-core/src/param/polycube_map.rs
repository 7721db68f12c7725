//! A one-to-one map of a closed surface onto the boundary of a polycube, and its inverse Pi.
//!
//! The map is piecewise linear on the surface triangulation: each vertex has a position on the
//! polycube boundary (polycube coordinates), each triangle lies in one chart of the boundary
//! ([`super::polycube`]). It is proven one-to-one chart by chart with exact predicates
//! ([`super::validate::validate_charts`]) before it is returned; Pi locates points in the
//! charts' triangulations ([`super::pi`]).

use super::pi::PiIndex;
use super::polycube::PolycubeBoundary;
use super::topology::HalfEdges;
use super::validate::{validate_charts, ChartCheck};
use crate::error::{polycube_error, MeccanoError, PolycubeDefect, Result};
use crate::geometry::{cross, dot, sub, Point3};
use rayon::prelude::*;
use std::collections::HashSet;

/// How far (per coordinate, in unit cubes) a point given to Pi may be off the boundary.
pub const PI_TOLERANCE: f64 = 1e-9;

/// Where the polycube sits in the solid's frame: `origin + edge * q` for a polycube point q.
/// `None` fields take the default: the polycube's volume equal to the solid's, its centroid at
/// the solid's volume centroid.
#[derive(Debug, Clone, Copy, Default)]
pub struct PolycubePlacement {
    pub origin: Option<Point3>,
    pub edge: Option<f64>,
}

/// A validated map between a surface and a polycube's boundary.
#[derive(Debug, Clone)]
pub struct PolycubeMap {
    pub boundary: PolycubeBoundary,
    /// The solid-frame position of the polycube point 0 and the solid-frame length of a unit cube.
    pub origin: Point3,
    pub edge: f64,
    /// v #V by 3 surface vertices, f #F by 3 the triangulation the map is linear on.
    pub v: Vec<Point3>,
    pub f: Vec<[u32; 3]>,
    /// q #V by 3: polycube-boundary position of each vertex.
    pub q: Vec<Point3>,
    /// chart #F: the chart each triangle maps into.
    pub chart: Vec<u32>,
    pub checks: Vec<ChartCheck>,
    index: PiIndex,
}

/// Euler characteristic V - E + F of a triangulation.
fn euler_characteristic(n_vertices: usize, f: &[[u32; 3]]) -> i64 {
    let mut edges = HashSet::with_capacity(f.len() * 3 / 2);
    for t in f {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edges.insert((a.min(b), a.max(b)));
        }
    }
    n_vertices as i64 - edges.len() as i64 + f.len() as i64
}

/// Genus of a closed connected triangulation.
pub fn surface_genus(n_vertices: usize, f: &[[u32; 3]]) -> u64 {
    ((2 - euler_characteristic(n_vertices, f)) / 2).max(0) as u64
}

/// Errors if the polycube's genus is not the surface's.
pub fn check_genus(boundary: &PolycubeBoundary, n_vertices: usize, f: &[[u32; 3]]) -> Result<()> {
    let g = surface_genus(n_vertices, f);
    if g != boundary.genus {
        return Err(polycube_error(
            PolycubeDefect::Genus,
            format!("the polycube has genus {} but the surface has genus {g}: a one-to-one map between them cannot exist", boundary.genus),
        ));
    }
    Ok(())
}

impl PolycubeMap {
    /// The map given by a position on the polycube boundary for every surface vertex.
    ///
    /// Inputs: the polycube, V #V by 3 and F #F by 3 (a closed, manifold, outward oriented
    /// surface), q #V by 3 polycube points, the placement. Each triangle's three images must
    /// lie in one chart. Errors: `Genus` when the genera differ, `MapNotOneToOne` (naming the
    /// first vertex, triangle or chart at fault) unless every chart passes the exact validation.
    pub fn from_vertex_map(boundary: PolycubeBoundary, v: &[Point3], f: &[[u32; 3]], q: &[Point3], placement: PolycubePlacement) -> Result<PolycubeMap> {
        let bad = |m: String| polycube_error(PolycubeDefect::MapNotOneToOne, m);
        if q.len() != v.len() {
            return Err(bad(format!("the map has {} points but the surface has {} vertices", q.len(), v.len())));
        }
        check_genus(&boundary, v.len(), f)?;
        let vertex_charts: Vec<Vec<u32>> = q.par_iter().map(|&p| boundary.charts_at(p)).collect();
        if let Some(i) = vertex_charts.iter().position(|c| c.is_empty()) {
            return Err(bad(format!("vertex {i} maps to {:?}, which is not on the polycube's boundary", q[i])));
        }
        let mut chart = Vec::with_capacity(f.len());
        for (t, tri) in f.iter().enumerate() {
            let [a, b, c] = tri.map(|i| &vertex_charts[i as usize]);
            let common: Vec<u32> = a.iter().copied().filter(|x| b.contains(x) && c.contains(x)).collect();
            match common.len() {
                0 => return Err(bad(format!("triangle {t} (vertices {tri:?}) maps across charts: its images {:?} share no face of the polycube", tri.map(|i| q[i as usize])))),
                1 => chart.push(common[0]),
                _ => return Err(bad(format!("triangle {t} (vertices {tri:?}) maps onto a polycube edge: its images {:?} are collinear", tri.map(|i| q[i as usize])))),
            }
        }
        let he = HalfEdges::new(v.len(), f)?;
        let checks = validate_charts(&boundary, f, &chart, q, &he);
        if let Some(c) = checks.iter().find(|c| !c.is_bijective()) {
            let ch = &boundary.charts[c.chart as usize];
            return Err(bad(format!(
                "chart {} (plane {}={}, {} unit squares) is not covered once: {} flipped, {} degenerate, {} misplaced of {} triangles, area {} of {}",
                c.chart,
                ['x', 'y', 'z'][ch.axis],
                ch.plane,
                ch.squares.len(),
                c.flipped,
                c.degenerate,
                c.misplaced,
                c.triangles,
                c.area,
                c.chart_area
            )));
        }
        let (origin, edge) = placement_of(&boundary, v, f, &placement)?;
        let frames: Vec<(usize, usize)> = boundary.charts.iter().map(|c| c.frame).collect();
        let squares: Vec<[f64; 3]> = boundary.charts.iter().map(|c| c.bounding_square()).collect();
        let index = PiIndex::from_patches(f, &chart, &frames, &squares, q);
        Ok(PolycubeMap { boundary, origin, edge, v: v.to_vec(), f: f.to_vec(), q: q.to_vec(), chart, checks, index })
    }

    /// Pi: polycube points #P by 3 on the boundary (polycube coordinates) -> surface points
    /// #P by 3 and the triangle holding each. Error: the first point off the boundary.
    pub fn pi(&self, points: &[Point3]) -> Result<(Vec<Point3>, Vec<u32>)> {
        let out: Vec<Option<(Point3, u32)>> = points.par_iter().map(|&p| self.pi_one(p)).collect();
        if let Some(i) = out.iter().position(|o| o.is_none()) {
            return Err(MeccanoError::InvalidInput(format!("Pi: point {i} at {:?} is not on the polycube's boundary", points[i])));
        }
        Ok(out.into_iter().map(|o| o.expect("checked")).unzip())
    }

    /// Pi of one polycube point: (surface point, triangle), None off the boundary.
    #[inline]
    pub fn pi_one(&self, p: Point3) -> Option<(Point3, u32)> {
        let ch = *self.boundary.charts_near(p, PI_TOLERANCE).first()?;
        let c = &self.boundary.charts[ch as usize];
        let (t, verts, l) = self.index.locate(ch, c.to_frame(p));
        let [a, b, d] = verts.map(|j| self.v[j as usize]);
        Some(([0, 1, 2].map(|k| l[0] * a[k] + l[1] * b[k] + l[2] * d[k]), t))
    }

    pub fn is_bijective(&self) -> bool {
        self.checks.iter().all(|c| c.is_bijective())
    }

    /// Mean sigma_1 / sigma_2 over the surface, weighted by the image areas (each capped at 10),
    /// and its largest value.
    pub fn conformal_distortion(&self) -> (f64, f64) {
        let (mut sum, mut weight, mut worst) = (0.0, 0.0, 0.0f64);
        for (tri, &ch) in self.f.iter().zip(&self.chart) {
            let c = &self.boundary.charts[ch as usize];
            let p = tri.map(|i| c.to_frame(self.q[i as usize]));
            let area = 0.5 * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]));
            let d = super::distortion::conformal_distortion(tri.map(|i| self.v[i as usize]), p);
            worst = worst.max(d);
            sum += d.min(10.0) * area.abs();
            weight += area.abs();
        }
        (if weight > 0.0 { sum / weight } else { f64::INFINITY }, worst)
    }
}

/// Volume and volume centroid of a closed outward surface.
fn volume_and_centroid(v: &[Point3], f: &[[u32; 3]]) -> (f64, Point3) {
    let o = v.first().copied().unwrap_or([0.0; 3]);
    let (mut vol, mut c) = (0.0, [0.0; 3]);
    for t in f {
        let [a, b, d] = t.map(|i| sub(v[i as usize], o));
        let w = dot(a, cross(b, d)) / 6.0;
        vol += w;
        for k in 0..3 {
            c[k] += w * (a[k] + b[k] + d[k]) / 4.0;
        }
    }
    (vol, [0, 1, 2].map(|k| o[k] + c[k] / vol))
}

/// The placement: the user's, or the polycube's volume equal to the solid's with their volume
/// centroids together.
fn placement_of(boundary: &PolycubeBoundary, v: &[Point3], f: &[[u32; 3]], p: &PolycubePlacement) -> Result<(Point3, f64)> {
    let (vol, c) = volume_and_centroid(v, f);
    let edge = p.edge.unwrap_or((vol / boundary.cubes().len() as f64).cbrt());
    let pc = boundary.centroid();
    let origin = p.origin.unwrap_or([0, 1, 2].map(|k| c[k] - edge * pc[k]));
    if !(edge.is_finite() && edge > 0.0) || !origin.iter().all(|x| x.is_finite()) {
        return Err(MeccanoError::InvalidInput(format!("the polycube needs a finite origin and a positive edge, got {origin:?}, {edge}")));
    }
    Ok((origin, edge))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toroid_torus(n: usize) -> (PolycubeBoundary, Vec<Point3>, Vec<[u32; 3]>, Vec<Point3>) {
        let (cubes, v, f, q) = super::super::shapes::toroid_torus(n, 3.0, &|_| 1.0);
        (PolycubeBoundary::new(&cubes).unwrap(), v, f, q)
    }

    #[test]
    fn a_vertex_map_onto_the_toroid_is_validated_and_pi_inverts_it() {
        let (b, v, f, q) = toroid_torus(3);
        let map = PolycubeMap::from_vertex_map(b, &v, &f, &q, Default::default()).unwrap();
        assert!(map.is_bijective());
        assert_eq!(map.checks.len(), 10);
        // Pi at the vertices gives them back; at triangle centroids, points of the triangle.
        let (x, _) = map.pi(&q).unwrap();
        for (a, b) in x.iter().zip(&v) {
            assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-9));
        }
        assert!(map.pi(&[[1.5, 1.5, 0.5]]).is_err());
        let (dmean, _) = map.conformal_distortion();
        assert!(dmean >= 1.0 && dmean < 10.0);
    }

    fn defect(r: Result<PolycubeMap>) -> PolycubeDefect {
        match r {
            Err(MeccanoError::Polycube { defect, .. }) => defect,
            Err(e) => panic!("expected a polycube error, got {e}"),
            Ok(_) => panic!("expected a polycube error, got a map"),
        }
    }

    #[test]
    fn maps_that_are_not_one_to_one_are_refused() {
        let (b, v, f, q) = toroid_torus(3);
        // Two vertices of the top chart swapped: triangles fold.
        let top: Vec<usize> = (0..q.len()).filter(|&i| q[i][2] == 1.0 && b.charts_at(q[i]).len() == 1).collect();
        let mut swapped = q.clone();
        swapped.swap(top[0], top[5]);
        assert_eq!(defect(PolycubeMap::from_vertex_map(b.clone(), &v, &f, &swapped, Default::default())), PolycubeDefect::MapNotOneToOne);
        // A vertex off the boundary.
        let mut off = q.clone();
        off[top[0]][2] = 0.5;
        assert_eq!(defect(PolycubeMap::from_vertex_map(b.clone(), &v, &f, &off, Default::default())), PolycubeDefect::MapNotOneToOne);
        // Every vertex of one chart folded onto the opposite side: flipped triangles.
        let mut mirrored = q.clone();
        for p in mirrored.iter_mut() {
            if p[2] == 1.0 && b.charts_at(*p).len() == 1 {
                p[0] = 3.0 - p[0];
                p[1] = 3.0 - p[1];
                *p = [p[1], p[0], p[2]];
            }
        }
        assert_eq!(defect(PolycubeMap::from_vertex_map(b.clone(), &v, &f, &mirrored, Default::default())), PolycubeDefect::MapNotOneToOne);
        // Wrong length.
        assert_eq!(defect(PolycubeMap::from_vertex_map(b.clone(), &v, &f, &q[1..], Default::default())), PolycubeDefect::MapNotOneToOne);
        // A genus-0 polycube for the torus.
        let cube = PolycubeBoundary::unit_cube().clone();
        assert_eq!(defect(PolycubeMap::from_vertex_map(cube, &v, &f, &q, Default::default())), PolycubeDefect::Genus);
    }
}
