//! The one-to-one map of a closed genus-0 surface onto the boundary of a cube, and its inverse
//! Pi (the meccano method's boundary parameterization).
//!
//! Construction (notes/parameterization-experiments.md, "C"): a conformal spherical image
//! decides six patches with the cube's face connectivity ([`patches`]); each patch is mapped
//! onto its square by Floater's mean value coordinates ([`mean_value`]); the image is proven
//! one-to-one with exact predicates before it is returned ([`validate`]); Pi locates points
//! in the parametric triangulation ([`pi`]).
//!
//! Coordinates: internally the cube is [0,1]^3; the user's cube is `origin + edge * [0,1]^3`.
//!
//! Solids of any genus: [`polycube`] is the boundary of a polycube meccano (charts, corners,
//! the membership of a point; the cube is its one-cube case) and [`polycube_map`] a validated
//! map of a surface onto it with its Pi.

pub mod boundary_map;
pub mod cube;
pub mod distortion;
pub mod exact_cut;
pub mod mean_value;
pub mod min_cut;
pub mod patches;
pub mod pi;
pub mod polycube;
pub mod polycube_map;
pub mod shapes;
pub mod sparse_lu;
pub mod sphere;
pub mod stretch;
pub mod topology;
pub mod validate;

use crate::error::{MeccanoError, Result};
use crate::geometry::{cross, dot, Point3};
use cube::Face;
use mean_value::Weights;
use std::time::Instant;

/// Where the cube is. `None` fields take the default: centred at the solid's volume centroid,
/// with the solid's volume (edge = cbrt(volume)).
#[derive(Debug, Clone, Copy, Default)]
pub struct CubePlacement {
    pub center: Option<Point3>,
    pub edge: Option<f64>,
}

/// Where the six patches come from: the cube face hit by central projection of each triangle
/// of a spherical (or radial) image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Labelling {
    /// Conformalized mean curvature flow (rounded shape; must stop early on elongated shapes).
    Flow,
    /// Directions from the volume centroid (the paper's reading; fine for star-shaped solids).
    Central,
    /// Tutte embedding into one removed triangle + inverse stereographic projection:
    /// one-to-one by construction, for shapes where the flow has to stop early.
    TutteSphere,
}

impl Labelling {
    pub fn name(self) -> &'static str {
        match self {
            Labelling::Flow => "flow",
            Labelling::Central => "central",
            Labelling::TutteSphere => "tutte-sphere",
        }
    }
}

#[derive(Debug, Clone)]
pub struct ParamOptions {
    pub sphere: sphere::SphereOptions,
    pub patches: patches::PatchOptions,
    pub cube: CubePlacement,
    /// Labellings tried in order.
    pub labellings: Vec<Labelling>,
    /// Valid cube orientations whose patches are solved; the least distorted map is kept.
    pub orientations_solved: usize,
    /// Which of the solved maps, by increasing distortion (0: the least distorted). The
    /// mesher takes the next one when a map leaves elements it cannot untangle.
    pub orientation_rank: usize,
    /// Stretch-minimising reweightings of the chosen map's patches ([`stretch`]; 0: the mean
    /// value map as solved).
    pub stretch_iterations: usize,
    /// Solve only this cube orientation of the first labelling (its index in the labelling's
    /// orientation order, as [`ParamStats::ranked_candidates`] gives it): the same map bit for
    /// bit as the rank that found it, without solving the others again (the mesher's retries).
    pub candidate: Option<usize>,
}

impl Default for ParamOptions {
    fn default() -> Self {
        ParamOptions {
            sphere: Default::default(),
            patches: Default::default(),
            cube: Default::default(),
            // Measured (docs/parts/parameterization.md): the Tutte sphere is valid on every test surface and the
            // fastest; the flow fails on the dumbbell and the C-tube.
            labellings: vec![Labelling::TutteSphere, Labelling::Flow, Labelling::Central],
            orientations_solved: 6,
            orientation_rank: 0,
            stretch_iterations: 0,
            candidate: None,
        }
    }
}

/// How the construction went (for reports and tests).
#[derive(Debug, Clone, Default)]
pub struct ParamStats {
    pub sphere_steps: usize,
    pub sphere_roundness: f64,
    pub sphere_mirrored: bool,
    pub sphere_flipped: usize,
    pub splits: usize,
    /// Cube orientations whose labelling was rejected before the one used.
    pub rejected_labellings: usize,
    /// The labelling that gave the patches (see [`Labelling`]).
    pub labelling: &'static str,
    /// Valid orientations solved, how many of them gave a one-to-one map, and the chosen
    /// map's mean conformal distortion.
    pub orientations_solved: usize,
    pub orientations_valid: usize,
    pub mean_conformal_distortion: f64,
    /// The solved maps' cube orientations (indices in the labelling's orientation order),
    /// least distorted first: `ranked_candidates[r]` is the map of rank r.
    pub ranked_candidates: Vec<usize>,
    /// Patches that needed the uniform-weight fallback to be one-to-one.
    pub uniform_fallback: Vec<Face>,
    /// Time spent computing spherical (or radial) images, over all labellings tried.
    pub seconds_sphere: f64,
    /// Wall time of the orientations: their cuts, patches and solves, run in parallel.
    pub seconds_patches: f64,
    /// Mean value solves and their exact validation, summed over every orientation solved
    /// (thread time: the orientations run in parallel, so this can exceed `seconds_patches`).
    pub seconds_solve: f64,
    pub seconds_index: f64,
    /// The stretch reweighting's outcome (when asked) and its time.
    pub stretch: Option<stretch::StretchReport>,
    pub seconds_stretch: f64,
}

/// A validated one-to-one map between a surface and the boundary of a cube.
#[derive(Debug, Clone)]
pub struct CubeMap {
    /// Lower corner and edge length of the user's cube.
    pub origin: Point3,
    pub edge: f64,
    /// Number of input vertices; `v[..n_input]` are the input vertices.
    pub n_input: usize,
    /// v #V' by 3: surface vertices (input, then midpoints of split edges).
    pub v: Vec<Point3>,
    /// f #F' by 3: the surface triangulation the map is linear on.
    pub f: Vec<[u32; 3]>,
    /// parent #F': input triangle of each triangle.
    pub parent: Vec<u32>,
    /// label #F': cube face of each triangle.
    pub label: Vec<Face>,
    /// uvw #V' by 3: unit-cube position of each vertex.
    pub uvw: Vec<Point3>,
    /// Corner vertices (index = corner bits x + 2y + 4z).
    pub corners: [u32; 8],
    /// Rotation applied to the spherical image before labelling.
    pub rotation: [[f64; 3]; 3],
    pub checks: Vec<validate::PatchCheck>,
    pub stats: ParamStats,
    index: pi::PiIndex,
}

/// Parameterizes V (#V by 3), F (#F by 3, closed, manifold, outward oriented, genus 0) onto
/// the cube's boundary. Never returns a folded map: either every patch passes the exact
/// validation or the result is a typed error.
pub fn parameterize(v: &[Point3], f: &[[u32; 3]], opts: &ParamOptions) -> Result<CubeMap> {
    let he = topology::check_genus0_surface(v, f)?;
    let mut stats = ParamStats::default();
    // Labellings in order until one gives a valid decomposition (each tries 65 orientations).
    // Of its valid orientations the first `orientations_solved` are solved and the one whose
    // map is least distorted is kept: the patch layout decides the mesh's quality (nefertiti,
    // default tolerance: area-weighted distortion 1.62 -> mean q1 0.607, 1.34 -> 0.751).
    let mut errors = Vec::new();
    let mut solved_maps: Vec<(f64, usize, patches::Decomposition, Solved)> = Vec::new();
    for &lab in &opts.labellings {
        let t0 = Instant::now();
        let dirs = match lab {
            Labelling::Flow => {
                let s = sphere::conformal_sphere(v, f, &opts.sphere)?;
                stats.sphere_steps = s.steps;
                stats.sphere_roundness = s.roundness;
                stats.sphere_mirrored = s.mirrored;
                stats.sphere_flipped = s.flipped;
                s.points
            }
            Labelling::Central => {
                let c = volume_centroid(v, f);
                v.iter().map(|p| crate::geometry::sub(*p, c)).collect()
            }
            Labelling::TutteSphere => sphere::tutte_sphere(v, f)?,
        };
        stats.seconds_sphere += t0.elapsed().as_secs_f64();
        // The orientations are independent: each is cut, solved and scored on its own thread.
        let work = |d: patches::Decomposition| {
            let t = Instant::now();
            let outcome = solve_patches(&d);
            let seconds = t.elapsed().as_secs_f64();
            let scored = outcome.map(|s| (mean_conformal_distortion(&d.v, &d.f, &d.label, &s.uvw), d, s));
            (scored, seconds)
        };
        let t2 = Instant::now();
        let visited = match opts.candidate {
            Some(k) => patches::map_decomposition_at(v, f, &he, &dirs, &opts.patches, k, &work).map(|t| vec![(k, t)]),
            None => patches::map_decompositions(v, f, &he, &dirs, &opts.patches, opts.orientations_solved.max(1), &work),
        };
        stats.seconds_patches += t2.elapsed().as_secs_f64();
        let mut failure = None;
        let solved = match visited {
            Ok(outcomes) => {
                let n = outcomes.len();
                for (k, (scored, seconds)) in outcomes {
                    stats.seconds_solve += seconds;
                    match scored {
                        Ok((score, d, s)) => solved_maps.push((score, k, d, s)),
                        Err(e) => failure = Some(e),
                    }
                }
                Ok(n)
            }
            Err(e) => Err(e),
        };
        stats.orientations_solved += *solved.as_ref().unwrap_or(&0);
        match solved {
            Ok(_) if !solved_maps.is_empty() => {
                stats.labelling = lab.name();
                break;
            }
            Ok(_) => errors.push(format!("{}: {}", lab.name(), failure.map_or_else(String::new, |e| e.to_string()))),
            Err(e) => errors.push(format!("{}: {e}", lab.name())),
        }
    }
    if solved_maps.is_empty() {
        return Err(MeccanoError::ParameterizationFailed(format!("no labelling gave six valid patches ({})", errors.join("; "))));
    }
    // Stable sort: equal scores keep the patch-balance order.
    solved_maps.sort_by(|a, b| a.0.total_cmp(&b.0));
    stats.orientations_valid = solved_maps.len();
    stats.ranked_candidates = solved_maps.iter().map(|m| m.1).collect();
    if opts.orientation_rank >= solved_maps.len() {
        return Err(MeccanoError::InvalidInput(format!("orientation rank {} asked, but only {} cube orientations gave a valid map", opts.orientation_rank, solved_maps.len())));
    }
    let (score, _, mut d, solved) = solved_maps.swap_remove(opts.orientation_rank);
    drop(solved_maps);
    stats.splits = d.splits;
    stats.rejected_labellings = d.rejected;
    stats.mean_conformal_distortion = score;
    stats.uniform_fallback = solved.uniform_fallback;
    let (mut uvw, mut checks) = (solved.uvw, solved.checks);
    if opts.stretch_iterations > 0 {
        let t = Instant::now();
        let weights = [0u8, 1, 2, 3, 4, 5].map(|face| if stats.uniform_fallback.contains(&face) { Weights::Uniform } else { Weights::MeanValue });
        let dhe = topology::HalfEdges::new(d.v.len(), &d.f)?;
        let (reweighted, reweighted_checks, report) = stretch::reduce_stretch(&d, &dhe, &uvw, &weights, opts.stretch_iterations)?;
        // Each kept iterate was validated patch by patch; the whole is checked again before use.
        if reweighted_checks.iter().all(|c| c.is_bijective()) {
            (uvw, checks) = (reweighted, reweighted_checks);
        }
        stats.stretch = Some(report);
        stats.seconds_stretch = t.elapsed().as_secs_f64();
    }

    let (origin, edge) = placement(v, f, &opts.cube)?;
    let t4 = Instant::now();
    let index = pi::PiIndex::new(&d.f, &d.label, &uvw);
    stats.seconds_index = t4.elapsed().as_secs_f64();
    Ok(CubeMap {
        origin,
        edge,
        n_input: v.len(),
        v: std::mem::take(&mut d.v),
        f: std::mem::take(&mut d.f),
        parent: std::mem::take(&mut d.parent),
        label: std::mem::take(&mut d.label),
        uvw,
        corners: d.corners,
        rotation: d.rotation,
        checks,
        stats,
        index,
    })
}

/// A decomposition's patches mapped onto their squares and proven one-to-one.
struct Solved {
    uvw: Vec<Point3>,
    checks: Vec<validate::PatchCheck>,
    uniform_fallback: Vec<Face>,
}

/// Floater's mean value map of every patch, validated with exact predicates; patches that
/// round-off folded get Tutte's weights (the best-conditioned convex combination). An error if
/// a patch is still not one-to-one.
fn solve_patches(d: &patches::Decomposition) -> Result<Solved> {
    let dhe = topology::HalfEdges::new(d.v.len(), &d.f)?;
    let mut weights = [Weights::MeanValue; 6];
    let mut uvw = mean_value::parameterize_patches(d, &weights)?;
    let mut checks = validate::validate(&d.f, &d.label, &uvw, &dhe);
    let failing: Vec<Face> = checks.iter().filter(|c| !c.is_bijective()).map(|c| c.face).collect();
    if !failing.is_empty() {
        for &face in &failing {
            weights[face as usize] = Weights::Uniform;
        }
        uvw = mean_value::parameterize_patches(d, &weights)?;
        checks = validate::validate(&d.f, &d.label, &uvw, &dhe);
    }
    if let Some(c) = checks.iter().find(|c| !c.is_bijective()) {
        return Err(MeccanoError::ParameterizationFailed(format!(
            "patch {} is not one-to-one even with uniform weights: {} flipped, {} degenerate of {} triangles, boundary {}",
            c.face,
            c.flipped,
            c.degenerate,
            c.triangles,
            if c.boundary_ok { "ok" } else { "not winding once" }
        )));
    }
    Ok(Solved { uvw, checks, uniform_fallback: failing })
}

/// Mean sigma_1 / sigma_2 of the map, weighted by each triangle's area in the cube (its share
/// of the mesh the meccano will hold), each capped at 10 so a few slivers do not decide.
fn mean_conformal_distortion(v: &[Point3], f: &[[u32; 3]], label: &[Face], uvw: &[Point3]) -> f64 {
    let (mut sum, mut weight) = (0.0, 0.0);
    for (tri, &face) in f.iter().zip(label) {
        let p = tri.map(|i| cube::to_face(face, uvw[i as usize]));
        let area = 0.5 * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]));
        let c = distortion::conformal_distortion(tri.map(|i| v[i as usize]), p).min(10.0);
        sum += c * area.abs();
        weight += area.abs();
    }
    if weight > 0.0 {
        sum / weight
    } else {
        f64::INFINITY
    }
}

/// Enclosed volume and its centroid.
fn volume_and_centroid(v: &[Point3], f: &[[u32; 3]]) -> (f64, Point3) {
    let (mut vol, mut c) = (0.0, [0.0; 3]);
    let o = topology::centroid(v);
    for t in f {
        let [a, b, d] = t.map(|i| crate::geometry::sub(v[i as usize], o));
        let w = dot(a, cross(b, d)) / 6.0;
        vol += w;
        for k in 0..3 {
            c[k] += w * (a[k] + b[k] + d[k]) / 4.0;
        }
    }
    (vol, [o[0] + c[0] / vol, o[1] + c[1] / vol, o[2] + c[2] / vol])
}

fn volume_centroid(v: &[Point3], f: &[[u32; 3]]) -> Point3 {
    volume_and_centroid(v, f).1
}

/// The user's cube, or the default: centred at the volume centroid with the solid's volume.
fn placement(v: &[Point3], f: &[[u32; 3]], p: &CubePlacement) -> Result<(Point3, f64)> {
    let (vol, c) = volume_and_centroid(v, f);
    let center = p.center.unwrap_or(c);
    let edge = p.edge.unwrap_or(vol.cbrt());
    if !(edge.is_finite() && edge > 0.0) || !center.iter().all(|x| x.is_finite()) {
        return Err(MeccanoError::InvalidInput(format!("the cube needs a finite centre and a positive edge, got {center:?}, {edge}")));
    }
    Ok(([center[0] - edge / 2.0, center[1] - edge / 2.0, center[2] - edge / 2.0], edge))
}

impl CubeMap {
    /// Cube-boundary position (user coordinates) of every vertex of the refined mesh (#V' by 3).
    pub fn cube_points(&self) -> Vec<Point3> {
        self.uvw.iter().map(|&q| self.to_user(q)).collect()
    }

    /// A unit-cube point in user coordinates.
    #[inline]
    pub fn to_user(&self, q: Point3) -> Point3 {
        [0, 1, 2].map(|k| self.origin[k] + self.edge * q[k])
    }

    /// Pi: points #P by 3 on the cube boundary (user coordinates, within 1e-9 edge lengths, or
    /// within what the coordinates can resolve of a cube far from the origin)
    /// -> surface points #P by 3 and the input triangle holding each (#P).
    pub fn pi(&self, points: &[Point3]) -> Result<(Vec<Point3>, Vec<u32>)> {
        let q: Vec<Point3> = points.iter().map(|&p| self.to_unit(p)).collect();
        let (x, t) = pi::pi_unit(&self.index, &self.v, &q, self.pi_tolerance())?;
        Ok((x, t.into_iter().map(|t| self.parent[t as usize]).collect()))
    }

    /// Pi of one point (user coordinates), as [`CubeMap::pi`] maps it in a batch.
    pub fn pi_one(&self, point: Point3) -> Result<Point3> {
        let q = self.to_unit(point);
        pi::pi_unit_one(&self.index, &self.v, q, self.pi_tolerance())
            .map(|(x, _)| x)
            .ok_or(MeccanoError::PointOffCube { index: 0, distance: pi::distance_to_boundary(q) })
    }

    /// A user point in unit-cube coordinates.
    #[inline]
    fn to_unit(&self, p: Point3) -> Point3 {
        [0, 1, 2].map(|k| (p[k] - self.origin[k]) / self.edge)
    }

    /// How far off the cube boundary a point of Pi may lie, in edge lengths: a cube 1 across at
    /// 1e7 has only ~2e-9 of its edge in the coordinates' last bit.
    fn pi_tolerance(&self) -> f64 {
        let far = self.origin.iter().map(|c| c.abs()).fold(self.edge, f64::max);
        1e-9f64.max(16.0 * f64::EPSILON * far / self.edge)
    }

    /// Distortion per patch (faces 0..6) and overall (last entry).
    pub fn distortion(&self) -> Vec<distortion::Distortion> {
        distortion::distortion(&self.v, &self.f, &self.label, &self.uvw)
    }

    pub fn is_bijective(&self) -> bool {
        self.checks.iter().all(|c| c.is_bijective())
    }
}

#[cfg(test)]
mod tests;
