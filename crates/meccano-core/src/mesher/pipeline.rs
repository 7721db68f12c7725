//! The meccano method end to end (paper, Section 2): cube meccano, coarse mesh of 6 Kuhn
//! tetrahedra, Kossaczky refinement until every boundary face is within the tolerance of the
//! surface (or d(T) <= eps), the chord layer, the
//! mapping of the boundary nodes by Pi, harmonic relocation of the inner nodes, and SUS with
//! the boundary nodes sliding on the surface. If SUS leaves elements inverted, their forest
//! leaves are bisected and the mesh mapped again, a bounded number of times; a mesh that still
//! cannot be untangled is a typed error, never an invalid mesh. Every stage is timed.

use super::adapt::{refine_to_tolerance, AdaptOptions, AdaptStats, FaceBound};
use super::length_error::ErrorIndex;
use super::approximation::Tolerance;
use crate::param::boundary_map::BoundaryMap;
use super::chords::chord_layer;
use super::coarse_start::coarse_start;
use super::parametric::untangle_parametric;
use super::relocate::harmonic_relocation;
use super::surface_map::SurfaceMap;
use crate::bisection::{Forest, Polycube};
use crate::error::{MeccanoError, Result};
use crate::geometry::distance::sampled_hausdorff;
use crate::geometry::predicates::orient3d;
use crate::geometry::tet_mesh::{boundary_faces, mesh_report, MeshReport, TetMesh};
use crate::geometry::frame::Frame;
use crate::geometry::{bbox_diagonal, Point3};
use crate::param::polycube::Place;
use crate::sus::chart::BoundaryChart;
use crate::sus::submesh::Submeshes;
use crate::sus::sweep::{untangle_and_smooth, BoundaryMode, StopReason, SusOptions, SusOutcome, SweepRecord};
use std::cmp::Ordering;
use std::sync::atomic::{AtomicU64, Ordering as Mem};
use std::time::Instant;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshOptions {
    pub tolerance: Tolerance,
    /// Uniform bisections before adapting (default 9: 8 cubes per side, 3072 tetrahedra), for
    /// the cube meccano; a polycube gets the same starting size ([`uniform_levels`]).
    pub min_level: u32,
    pub max_level: u8,
    /// See [`AdaptOptions::max_normal_angle`].
    pub max_normal_angle: f64,
    /// See [`AdaptOptions::max_error_level`].
    pub max_error_level: u8,
    /// How often the leaves of elements SUS leaves inverted are refined and the mesh mapped
    /// again before giving up.
    pub untangle_retries: usize,
    /// Cube orientations of the first labelling tried by [`mesh_surface`], least distorted
    /// first, when a map leaves elements SUS cannot untangle (the folds sit where the cube's
    /// edges and corners land); after them each later labelling's least distorted map.
    pub map_attempts: usize,
    /// The largest forest (leaves) the refinement may build before the map is given up on
    /// (usize::MAX: no limit; [`mesh_surface`] bounds its later maps by the first map's mesh).
    pub max_leaves: usize,
    pub sus: SusOptions,
    /// SUS sweeps at most after SUS has made the mesh valid, to a tighter settling test, the
    /// boundary kept within the distance bound it has then (0: none, the default). They raise
    /// the quality at a cost in time (docs/parts/mesher.md).
    pub polish_sweeps: usize,
    /// With a length tolerance: the refinement brings every boundary face within this fraction
    /// of it, and SUS's slides may use the rest (a slide is refused only beyond the full
    /// tolerance). 1 refines to the tolerance itself, so the slides have no room where the
    /// refinement stopped just below it. In (0, 1]; d(T) ignores it.
    pub refine_fraction: f64,
    /// From this uniform level up, the inner nodes start from the mesh 3 levels coarser,
    /// untangled first ([`super::coarse_start`]): the relocation's fold takes SUS a number of
    /// sweeps that grows as 1/h (default 15, about 200,000 elements in the cube).
    pub coarse_start_from: u32,
}

/// The default of [`MeshOptions::coarse_start_from`]. Nefertiti directly: 50 sweeps to
/// untangle at uniform level 15 (202k elements), 73 at 16, ~280 at 19, over the 300-sweep cap
/// at 20.
pub const COARSE_START_FROM: u32 = 15;

/// How many times the first map's elements a later cube orientation's refinement may build:
/// a map that needs far more elements than the best-ranked one is no better chance of a valid
/// mesh (a surface of needles: the third map refined to 4.3 million elements, past a 900 s
/// limit, where the first two stopped at 50,000 and 60,000).
pub const RETRY_GROWTH: usize = 4;

/// Default tolerance: the paper's d(T) <= 2e-7 x (bounding-box diagonal)^3. The length bound
/// (`Tolerance::LengthRelative`, 0.5 % of the diagonal guaranteed) is not the default yet: at
/// 0.5 % it costs quality (nefertiti min q1 0.31 -> 0.18, polycube torus 0.37 -> 0.07) and the
/// torus with a varying tube does not untangle (docs/parts/mesher.md).
pub const DEFAULT_EPS_REL: f64 = 2e-7;

impl Default for MeshOptions {
    fn default() -> Self {
        // Graded meccano meshes need more sweeps than a smoothing pass: the last inverted
        // elements, pinned by folded boundary faces, go only once boundary nodes slide.
        let sus = SusOptions { max_sweeps: 300, stall_sweeps: 40, ..SusOptions::default() };
        MeshOptions {
            tolerance: Tolerance::Relative(DEFAULT_EPS_REL),
            min_level: 9,
            max_level: 30,
            max_normal_angle: DEFAULT_MAX_NORMAL_ANGLE,
            max_error_level: 60,
            untangle_retries: 3,
            map_attempts: 3,
            max_leaves: usize::MAX,
            sus,
            polish_sweeps: 0,
            refine_fraction: 1.0,
            coarse_start_from: COARSE_START_FROM,
        }
    }
}

impl MeshOptions {
    /// The refinement's options at absolute tolerance `eps` (a length or a volume, as
    /// `self.tolerance` is).
    pub fn adapt(&self, eps: f64) -> AdaptOptions {
        AdaptOptions {
            bound: if self.tolerance.is_length() { FaceBound::Length(eps) } else { FaceBound::Volume(eps) },
            min_level: self.min_level,
            max_level: self.max_level,
            max_normal_angle: self.max_normal_angle,
            max_error_level: self.max_error_level,
            max_leaves: self.max_leaves,
        }
    }
}

/// The uniform bisections of a polycube meccano's macro tetrahedra that give the starting
/// element size `min_level` gives the cube: the cube's are per meccano, so a polycube whose
/// longest extent is L cubes needs 3 log2(L) fewer (every 3 bisections halve h). The cube is
/// the case L = 1.
pub fn uniform_levels(min_level: u32, cubes: &[[i32; 3]]) -> u32 {
    let extent = (0..3)
        .map(|k| {
            let (lo, hi) = cubes.iter().fold((i32::MAX, i32::MIN), |(lo, hi), c| (lo.min(c[k]), hi.max(c[k])));
            (hi - lo + 1).max(1)
        })
        .max()
        .unwrap_or(1);
    min_level.saturating_sub(3 * (extent as f64).log2().round() as u32)
}

/// Default bound on how far a mapped boundary face may turn from its mapped children.
pub const DEFAULT_MAX_NORMAL_ANGLE: f64 = 120.0;

/// Wall-clock seconds of each stage.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StageTimes {
    /// Pi (every cube orientation solved, over every map tried); 0 from [`mesh_solid`].
    pub param: f64,
    pub refine: f64,
    pub chords: f64,
    pub map_boundary: f64,
    pub relocate: f64,
    pub sus: f64,
    pub report: f64,
    pub total: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct MeshOutput {
    /// #P by 3 node positions in the solid.
    pub points: Vec<Point3>,
    /// #T by 4 positively oriented tetrahedra.
    pub tets: Vec<[u32; 4]>,
    /// #P by 3 each node's position in the user's cube (the volume parameterization).
    pub parametric: Vec<Point3>,
    /// #P whether the node is on the surface.
    pub boundary: Vec<bool>,
    /// #T forest element id of the leaf each tetrahedron lies in (the chord layer's map back
    /// to the forest, for marking leaves from the output mesh).
    pub leaf_of_tet: Vec<u32>,
    /// The tolerance, absolute (a length, or a volume for d(T)).
    pub eps: f64,
    pub adapt: AdaptStats,
    /// The largest exact distance e(F) between a face of the output's boundary and the surface
    /// over it ([`super::length_error`]): a bound on the two-sided Hausdorff distance (an
    /// estimate for an analytic map, see [`ErrorIndex::exact`]).
    pub hausdorff_bound: f64,
    pub forest_leaves: usize,
    pub chord_splits: usize,
    /// Local refinements around elements left inverted before SUS succeeded.
    pub untangle_retries: usize,
    pub inverted_after_mapping: usize,
    pub sus_sweeps: usize,
    pub sus_stop: StopReason,
    pub report: MeshReport,
    /// Two-sided sampled distance between the output boundary and the input surface:
    /// (output -> input, input -> output), and the input's bounding-box diagonal.
    pub hausdorff: (f64, f64),
    pub diagonal: f64,
    /// Lower corner and edge of the user's cube (the frame of `parametric`).
    pub cube_origin: Point3,
    pub cube_edge: f64,
    /// From [`mesh_surface`]: the rank of the cube orientation used (0: the least distorted
    /// map) and its mean conformal distortion; 0 and NaN from [`mesh_solid`].
    pub orientation_rank: usize,
    pub mean_conformal_distortion: f64,
    pub times: StageTimes,
    /// What [`super::adaptive_mesh::AdaptiveMesh`] needs to adapt the mesh in place: the
    /// refinement forest (its leaf mesh plus the chord layer gives `tets`), each node's
    /// unit-cube position as SUS left it (boundary nodes exactly on their cube face) and, from
    /// [`mesh_surface`], Pi as data (None from [`mesh_solid`], whose map the caller owns).
    pub forest: Forest,
    pub unit: Vec<Point3>,
    pub surface_map: Option<SurfaceMap>,
}

/// The meccano method from a surface: Pi ([`crate::param::parameterize`]), then
/// [`mesh_solid`]. When the mesh cannot be untangled, the map of the next least distorted
/// cube orientation is tried, up to `opts.map_attempts` maps (nefertiti at eps_rel 2.5e-9:
/// the least distorted map left 33 of 173,866 elements inverted, the next gave a valid mesh
/// of mean q1 0.73), then the least distorted map of each later labelling of
/// `param.labellings` (a sphere of 6 latitude bands by 300 longitudes: the three Tutte-sphere
/// maps fold beside the poles of valence 300, the flow's map meshes it). A surface the first
/// labelling meshes gets the same mesh as without them. The first map's error is returned if
/// none works.
///
/// Inputs: V #V by 3, F #F by 3 (a checked closed genus-0 surface), the parameterization's
/// and the mesher's options, the progress callback of [`mesh_solid`].
///
/// The work is done in the surface's own frame ([`Frame`]: centred, in units of its diagonal),
/// so the mesh does not depend on the solid's position or units: a copy moved by 1e7 or given
/// in other units gives the same elements and quality. Lengths, volumes and coordinates of the
/// output are in the user's units.
pub fn mesh_surface(v: &[Point3], f: &[[u32; 3]], param: &crate::param::ParamOptions, opts: &MeshOptions, progress: &mut dyn FnMut(&str, usize, usize)) -> Result<MeshOutput> {
    let ((), out) = in_own_frame(v, f, opts, |local, frame, local_opts| {
        let s = frame.scale;
        let mut local_param = param.clone();
        local_param.cube.center = param.cube.center.map(|c| [0, 1, 2].map(|k| (c[k] - frame.centre[k]) / s));
        local_param.cube.edge = param.cube.edge.map(|e| e / s);
        Ok(((), mesh_surface_in_frame(local, f, &local_param, local_opts, progress)?))
    })?;
    Ok(out)
}

/// [`mesh_solid`] on a polycube meccano with a given per-vertex map `q` of the surface onto its
/// boundary (validated exactly), in the surface's own frame as [`mesh_surface`] is, so a moved
/// or rescaled copy gives the same mesh. `placement` is in the user's coordinates. `rotation` R,
/// if given, is the turn the map was made for (an automatic polycube's: the solid turned about
/// its vertex centroid, x -> R x): the solid is meshed turned, in its frame, and the mesh turned
/// back; parametric coordinates stay in the turned frame, where the polycube is axis-aligned. Returns the
/// map (in the surface's frame; its distortions do not depend on it) and the mesh in the user's
/// units, with the seconds the map took in `times.param`.
pub fn mesh_polycube(
    boundary: crate::param::polycube::PolycubeBoundary,
    v: &[Point3],
    f: &[[u32; 3]],
    q: &[Point3],
    placement: crate::param::polycube_map::PolycubePlacement,
    rotation: Option<[[f64; 3]; 3]>,
    opts: &MeshOptions,
    progress: &mut dyn FnMut(&str, usize, usize),
) -> Result<(crate::param::polycube_map::PolycubeMap, MeshOutput)> {
    use crate::param::polycube_map::{PolycubeMap, PolycubePlacement};
    in_own_frame(v, f, opts, |local, frame, local_opts| {
        let t = Instant::now();
        let local_placement = PolycubePlacement { origin: placement.origin.map(|o| frame.to_local(o)), edge: placement.edge.map(|e| e / frame.scale) };
        let mean = local.iter().fold([0.0; 3], |m, p| [0, 1, 2].map(|k| m[k] + p[k] / local.len() as f64));
        let turn = |p: Point3, r: &[[f64; 3]; 3], back: bool| {
            let d = [0, 1, 2].map(|k| p[k] - mean[k]);
            [0, 1, 2].map(|i| mean[i] + (0..3).map(|j| if back { r[j][i] } else { r[i][j] } * d[j]).sum::<f64>())
        };
        let turned: Vec<Point3> = match &rotation {
            Some(r) => local.iter().map(|&p| turn(p, r, false)).collect(),
            None => local.to_vec(),
        };
        let map = PolycubeMap::from_vertex_map(boundary, &turned, f, q, local_placement)?;
        let param = t.elapsed().as_secs_f64();
        let mut out = mesh_solid(&map, &turned, f, local_opts, progress)?;
        if let Some(r) = &rotation {
            for p in out.points.iter_mut() {
                *p = turn(*p, r, true);
            }
        }
        out.times.param = param;
        out.times.total += param;
        Ok((map, out))
    })
}

/// Runs `mesh(local surface, frame, options in the frame)` on the surface in its own frame
/// ([`Frame`]) and brings the mesh back to the user's coordinates and units.
fn in_own_frame<T>(
    v: &[Point3],
    f: &[[u32; 3]],
    opts: &MeshOptions,
    mesh: impl FnOnce(&[Point3], &Frame, &MeshOptions) -> Result<(T, MeshOutput)>,
) -> Result<(T, MeshOutput)> {
    let frame = Frame::of_points(v);
    let local = frame.surface_to_local(v, f);
    let s = frame.scale;
    let mut local_opts = *opts;
    match opts.tolerance {
        Tolerance::Absolute(e) => local_opts.tolerance = Tolerance::Absolute(e / (s * s * s)),
        Tolerance::Length(e) => local_opts.tolerance = Tolerance::Length(e / s),
        _ => {}
    }
    let (extra, mut out) = mesh(&local, &frame, &local_opts)?;
    for p in out.points.iter_mut().chain(out.parametric.iter_mut()) {
        *p = frame.to_user(*p);
    }
    let unit = s.powi(opts.tolerance.dimension());
    out.eps *= unit;
    out.adapt.max_distance *= unit;
    out.hausdorff = (out.hausdorff.0 * s, out.hausdorff.1 * s);
    out.hausdorff_bound *= s;
    out.diagonal = bbox_diagonal(v);
    out.cube_origin = frame.to_user(out.cube_origin);
    out.cube_edge *= s;
    // Pi in the user's coordinates, so the adaptable mesh places new boundary nodes there.
    out.surface_map = out.surface_map.take().map(|m| m.to_user(&frame));
    Ok((extra, out))
}

/// [`mesh_surface`] on a surface already in its frame.
fn mesh_surface_in_frame(v: &[Point3], f: &[[u32; 3]], param: &crate::param::ParamOptions, opts: &MeshOptions, progress: &mut dyn FnMut(&str, usize, usize)) -> Result<MeshOutput> {
    let t_all = Instant::now();
    let mut param_seconds = 0.0;
    let mut tried = 0;
    // Cube orientations of the current labelling still to be tried.
    let mut orientations_left = opts.map_attempts.max(1);
    // The first map's failure, the one reported when every map fails.
    let mut first_failure: Option<MeccanoError> = None;
    let mut next = Some(param.clone());
    // The rank of the map tried, and the current labelling's solved orientations by rank
    // (a later rank solves only its own orientation again: the same map bit for bit).
    let mut rank = param.orientation_rank;
    let mut ranked: Vec<usize> = Vec::new();
    // The labellings still to try, the current one first.
    let mut labellings = param.labellings.clone();
    while let Some(popts) = next.take() {
        let t = Instant::now();
        let map = match crate::param::parameterize(v, f, &popts) {
            Ok(map) => map,
            Err(e) if first_failure.is_none() => return Err(e),
            // No later labelling gives a valid map.
            Err(_) => break,
        };
        if popts.candidate.is_none() {
            ranked = map.stats.ranked_candidates.clone();
            let used = popts.labellings.iter().position(|l| l.name() == map.stats.labelling).unwrap_or(0);
            labellings = popts.labellings[used..].to_vec();
        }
        param_seconds += t.elapsed().as_secs_f64();
        progress("param", rank + 1, ranked.len());
        tried += 1;
        orientations_left -= 1;
        let budget = match &first_failure {
            Some(MeccanoError::UntanglingFailed { tets, .. }) => opts.max_leaves.min(RETRY_GROWTH.saturating_mul(*tets)),
            _ => opts.max_leaves,
        };
        match mesh_solid(&map, v, f, &MeshOptions { max_leaves: budget, ..*opts }, progress) {
            Ok(mut out) => {
                out.orientation_rank = rank;
                out.mean_conformal_distortion = map.stats.mean_conformal_distortion;
                out.times.param = param_seconds;
                out.times.total = t_all.elapsed().as_secs_f64();
                out.surface_map = Some(SurfaceMap::from_cube_map(&map));
                return Ok(out);
            }
            Err(e @ (MeccanoError::UntanglingFailed { .. } | MeccanoError::ElementBudgetExceeded { .. })) => {
                first_failure.get_or_insert(e);
                // The next cube orientation of this labelling while attempts are left, then the
                // least distorted map of the next labelling in `param.labellings` that gives one
                // (a sphere of needle fans: every Tutte-sphere map folds beside the poles, the
                // flow's meshes; docs/parts/mesher.md).
                next = if orientations_left > 0 && rank + 1 < ranked.len() {
                    rank += 1;
                    Some(crate::param::ParamOptions { orientation_rank: 0, candidate: Some(ranked[rank]), labellings: labellings[..1].to_vec(), ..popts })
                } else if labellings.len() > 1 {
                    orientations_left = 1;
                    rank = 0;
                    Some(crate::param::ParamOptions { orientation_rank: 0, candidate: None, labellings: labellings[1..].to_vec(), ..popts })
                } else {
                    None
                };
            }
            Err(e) => return Err(e),
        }
    }
    let maps = format!("with the {tried} map{} tried", if tried == 1 { "" } else { "s" });
    Err(match first_failure.expect("a map was tried") {
        MeccanoError::UntanglingFailed { inverted, tets, why } => MeccanoError::UntanglingFailed { inverted, tets, why: format!("{why}, {maps}") },
        e => e,
    })
}

/// Meshes the solid bounded by a surface.
///
/// Inputs: `map` Pi from the unit cube's boundary onto the surface; the surface itself
/// (V #V by 3, F #F by 3) for the approximation error; options; `progress(stage, done, total)`
/// called as stages advance (`done` = refinement round or 1 at a stage's end).
/// Output: the mesh, its parametric coordinates, statistics and stage times.
/// Errors: a bad tolerance, a map that fails on a cube point, a mesh SUS cannot untangle
/// (typed, with the count left inverted).
pub fn mesh_solid(map: &dyn BoundaryMap, surface_v: &[Point3], surface_f: &[[u32; 3]], opts: &MeshOptions, progress: &mut dyn FnMut(&str, usize, usize)) -> Result<MeshOutput> {
    let t_all = Instant::now();
    let mut times = StageTimes::default();
    let diagonal = bbox_diagonal(surface_v);
    let eps = opts.tolerance.absolute(diagonal)?;
    if !(opts.refine_fraction > 0.0 && opts.refine_fraction <= 1.0) {
        return Err(MeccanoError::InvalidInput(format!("the refinement's fraction of the tolerance must be in (0, 1], got {}", opts.refine_fraction)));
    }
    // The refinement's target: a fraction of a length tolerance, so the slides keep some room.
    let refine_eps = if opts.tolerance.is_length() { eps * opts.refine_fraction } else { eps };

    // The map's meccano (the cube, or a polycube), 6 Kuhn tetrahedra per cube, refinement
    // until d(T) <= eps.
    let t = Instant::now();
    let cube = Polycube::new(map.domain().cubes())?;
    let mut forest = cube.forest();
    let adapt_opts = AdaptOptions { min_level: uniform_levels(opts.min_level, map.domain().cubes()), ..opts.adapt(refine_eps) };
    let index = ErrorIndex::new(map);
    let mut adapt = refine_to_tolerance(&mut forest, map, &index, &adapt_opts, &mut |r, n| progress("refine", r, n))?;
    if adapt.over_budget {
        return Err(MeccanoError::ElementBudgetExceeded { budget: opts.max_leaves, leaves: forest.n_leaves() });
    }
    // A length tolerance holds through SUS too: slides that would take a face beyond it are refused.
    let bound = opts.tolerance.is_length().then_some(eps);
    times.refine = t.elapsed().as_secs_f64();
    let mut retries = 0;
    let mut best_left: Option<usize> = None;
    let mut guard = SlideGuard::CubeFaces;
    loop {
        let attempt = map_and_untangle(map, &forest, opts, guard, &index, bound, &mut times, progress)?;
        if attempt.outcome.valid() {
            // In the output's own coordinates, so rounding cannot flip a thin parametric element.
            let t = Instant::now();
            let parametric = attempt.unit.iter().map(|&q| map.unit_to_user(q)).collect();
            let parametric = untangle_parametric(parametric, &attempt.tets);
            times.sus += t.elapsed().as_secs_f64();
            match parametric {
                Ok(parametric) => {
                    break finish(map, &index, attempt, parametric, surface_v, surface_f, diagonal, eps, adapt, retries, times, t_all, progress, forest);
                }
                // Slides that no inner-node move can follow in the cube (seen next to a cube
                // corner): slide again, guarding every parametric element as they go.
                Err(MeccanoError::UntanglingFailed { .. }) if guard == SlideGuard::CubeFaces => {
                    guard = SlideGuard::ParametricTets;
                    continue;
                }
                Err(e) => return Err(e),
            }
        }
        // Elements pinned by a fold of the mapped boundary (a thin wedge of the solid, a cube
        // edge across a sharp rim): halve h around them in the forest and map again.
        let left = attempt.outcome.log.last().map_or(0, |r| r.inverted);
        // Stop when a retry did not help: refining around a sharp concave crease of the input
        // can leave more elements pinned than before (nefertiti 2.5e-9: 1 -> 87 in 3 retries).
        let worse = best_left.is_some_and(|b| left >= b);
        best_left = Some(best_left.map_or(left, |b: usize| b.min(left)));
        if retries == opts.untangle_retries || worse {
            return Err(MeccanoError::UntanglingFailed {
                inverted: left,
                tets: attempt.tets.len(),
                why: format!("after {} sweeps ({:?}) and {retries} local refinements around them", attempt.outcome.log.len() - 1, attempt.outcome.stop),
            });
        }
        let t = Instant::now();
        let mut stuck: Vec<u32> = attempt.outcome.inverted.iter().enumerate().filter(|(_, &b)| b).map(|(t, _)| attempt.leaf_of_tet[t]).collect();
        stuck.sort_unstable();
        stuck.dedup();
        // The length test refines below max_level where the map squeezes the surface (the poles
        // of a needle fan): elements pinned there are refined up to its own cap.
        let cap = if opts.tolerance.is_length() { opts.max_level.max(opts.max_error_level) } else { opts.max_level };
        stuck.retain(|&e| forest.is_leaf(e) && forest.level(e) + 3 <= cap);
        if stuck.is_empty() {
            return Err(MeccanoError::UntanglingFailed { inverted: left, tets: attempt.tets.len(), why: "their leaves are at the level cap".into() });
        }
        forest.refine_times(&stuck, 3, &mut ())?;
        // The new faces are measured again (a child's distance can exceed its parent's).
        let rounds = adapt.rounds;
        adapt = refine_to_tolerance(&mut forest, map, &index, &AdaptOptions { min_level: 0, ..adapt_opts }, &mut |_, _| {})?;
        adapt.rounds += rounds;
        retries += 1;
        times.refine += t.elapsed().as_secs_f64();
        progress("refine", retries, forest.n_leaves());
    }
}

/// One mapping of the forest's leaf mesh: chord layer, Pi on the boundary nodes, harmonic
/// relocation, SUS (valid or not; see `outcome`). With `bound` (the error index and a length),
/// SUS keeps every boundary face within that distance of the surface.
pub struct Attempt {
    /// #P meccano positions after SUS (boundary nodes slid in their faces and edges).
    pub unit: Vec<Point3>,
    pub tets: Vec<[u32; 4]>,
    pub boundary: Vec<bool>,
    /// Forest element id of each tetrahedron's leaf.
    pub leaf_of_tet: Vec<u32>,
    pub forest_leaves: usize,
    pub chord_splits: usize,
    /// SUS's positions in the solid, its sweep log and why it stopped.
    pub outcome: crate::sus::sweep::SusOutcome,
}

/// Maps the forest's current leaf mesh onto the solid and untangles it once (no retry, no
/// parametric repair): the stage [`mesh_solid`] repeats, public so diagnostics can inspect a
/// failed attempt. Stage times are added to `times`.
#[allow(clippy::too_many_arguments)]
pub fn map_and_untangle(
    map: &dyn BoundaryMap,
    forest: &crate::bisection::Forest,
    opts: &MeshOptions,
    guard: SlideGuard,
    index: &ErrorIndex,
    bound: Option<f64>,
    times: &mut StageTimes,
    progress: &mut dyn FnMut(&str, usize, usize),
) -> Result<Attempt> {
    let leaves = forest.leaf_mesh();
    let level = uniform_levels(opts.min_level, map.domain().cubes());
    map_and_untangle_mesh(map, forest, leaves.points, leaves.tets, leaves.leaf_ids, level, opts, guard, index, bound, times, progress)
}

/// [`map_and_untangle`] on a mesh of forest elements: `points` their unit-cube nodes, `tets`
/// their positively oriented vertices, `ids` their forest element ids, every one a descendant
/// of the uniform refinement to `level`.
#[allow(clippy::too_many_arguments)]
pub(super) fn map_and_untangle_mesh(
    map: &dyn BoundaryMap,
    forest: &crate::bisection::Forest,
    points: Vec<Point3>,
    tets: Vec<[u32; 4]>,
    ids: Vec<u32>,
    level: u32,
    opts: &MeshOptions,
    guard: SlideGuard,
    index: &ErrorIndex,
    bound: Option<f64>,
    times: &mut StageTimes,
    progress: &mut dyn FnMut(&str, usize, usize),
) -> Result<Attempt> {
    let to_user = |q: Point3| map.unit_to_user(q);
    let forest_leaves = tets.len();

    let t = Instant::now();
    let layer = chord_layer(&points, &tets);
    let leaf_of_tet: Vec<u32> = layer.leaf_of_tet.iter().map(|&i| ids[i as usize]).collect();
    drop((points, tets, ids));
    let chord_splits = layer.splits.len();
    let (unit, tets) = (layer.points, layer.tets);
    times.chords += t.elapsed().as_secs_f64();
    progress("chords", 1, 1);

    // Boundary nodes onto the surface by Pi.
    let t = Instant::now();
    let n = unit.len();
    let mut boundary = vec![false; n];
    boundary_faces(&tets).iter().flatten().for_each(|&v| boundary[v as usize] = true);
    let b_nodes: Vec<u32> = (0..n as u32).filter(|&v| boundary[v as usize]).collect();
    let mapped = map.map_points(&b_nodes.iter().map(|&v| unit[v as usize]).collect::<Vec<_>>())?;
    let mut target: Vec<Point3> = unit.iter().map(|&q| to_user(q)).collect();
    for (&v, &x) in b_nodes.iter().zip(&mapped) {
        target[v as usize] = x;
    }
    times.map_boundary += t.elapsed().as_secs_f64();
    progress("map", 1, 1);

    // Inner nodes: harmonic extension of the boundary displacement (user-cube positions, so
    // the displacement is in the solid's units).
    // On a fine uniform mesh they start from the coarser mesh made valid first
    // ([`coarse_start`]), whose folds SUS undoes in few sweeps.
    let t = Instant::now();
    let start = coarse_start(map, forest, &leaf_of_tet, &unit, &tets, level, opts, guard, index, bound, progress)?;
    let user: Vec<Point3> = start.unwrap_or_else(|| unit.iter().map(|&q| to_user(q)).collect());
    let placed = harmonic_relocation(&user, &tets, &target, &boundary)?;
    drop(user);
    times.relocate += t.elapsed().as_secs_f64();
    progress("relocate", 1, 1);

    // SUS, boundary nodes sliding on the surface in their cube-face coordinates.
    let t = Instant::now();
    let mut chart = MeccanoChart::new(map, &unit, &tets, &boundary, guard)?;
    chart.bound = bound.map(|b| (index, b));
    let mut outcome = untangle_and_smooth(&placed, &tets, &[], BoundaryMode::Sliding(&chart), &opts.sus)?;
    if outcome.valid() && opts.polish_sweeps > 0 {
        outcome = polish(outcome, &tets, &boundary, &mut chart, index, opts)?;
    }
    times.sus += t.elapsed().as_secs_f64();
    progress("sus", 1, 1);
    // The chart has followed every accepted slide: its positions are the final meccano ones.
    let unit = (0..n as u32).map(|v| chart.unit_of(v)).collect();
    Ok(Attempt { unit, tets, boundary, leaf_of_tet, forest_leaves, chord_splits, outcome })
}

/// More SUS sweeps on a valid mesh, to a tighter settling test ([`MeshOptions::polish_sweeps`]),
/// with the boundary nodes still sliding through Pi; one log of both runs. Without a length
/// tolerance the slides are held to the distance bound max e(F) the mesh has when this starts:
/// sliding freely the boundary drifts off the surface's curved parts (spot at the default,
/// sampled Hausdorff 1.5 % -> 1.9 % for the same quality).
fn polish<'a>(first: SusOutcome, tets: &[[u32; 4]], boundary: &[bool], chart: &mut MeccanoChart<'a>, index: &'a ErrorIndex<'a>, opts: &MeshOptions) -> Result<SusOutcome> {
    if chart.bound.is_none() {
        let unit: Vec<Point3> = (0..boundary.len() as u32).map(|v| chart.unit_of(v)).collect();
        chart.bound = Some((index, boundary_bound(index, &unit, &first.points, tets)?));
    }
    let sus = SusOptions { tolerance: POLISH_TOLERANCE.min(opts.sus.tolerance), max_sweeps: opts.polish_sweeps, ..opts.sus };
    let polished = untangle_and_smooth(&first.points, tets, &[], BoundaryMode::Sliding(&*chart), &sus)?;
    let mut log = first.log;
    let base = log.len() - 1;
    log.extend(polished.log.iter().skip(1).map(|r| SweepRecord { sweep: r.sweep + base, ..*r }));
    Ok(SusOutcome { log, ..polished })
}

/// The polish stops once a sweep changes mean q1 by less than this fraction (SUS's own test is
/// 1e-3, where the sliding boundary is still far from settled: spot, 57 sweeps, mean q1 0.697;
/// 127 sweeps to 1e-4 give 0.714).
const POLISH_TOLERANCE: f64 = 1e-4;

/// The parametric coordinates, the report and the output of a valid attempt.
#[allow(clippy::too_many_arguments)]
fn finish(
    map: &dyn BoundaryMap,
    index: &ErrorIndex,
    attempt: Attempt,
    parametric: Vec<Point3>,
    surface_v: &[Point3],
    surface_f: &[[u32; 3]],
    diagonal: f64,
    eps: f64,
    adapt: AdaptStats,
    untangle_retries: usize,
    mut times: StageTimes,
    t_all: Instant,
    progress: &mut dyn FnMut(&str, usize, usize),
    forest: Forest,
) -> Result<MeshOutput> {
    let (origin, edge) = map.cube();
    let Attempt { unit, tets, boundary, leaf_of_tet, forest_leaves, chord_splits, outcome } = attempt;
    let inverted_after_mapping = outcome.log[0].inverted;

    let t = Instant::now();
    let mesh = TetMesh::new(outcome.points, tets)?;
    // Three independent measurements of the finished mesh.
    let (report, (hausdorff, hausdorff_bound)) = rayon::join(
        || mesh_report(&mesh, false),
        || {
            rayon::join(
                || {
                    let (surf_v, surf_f) = boundary_surface(&mesh.points, &mesh.tets);
                    sampled_hausdorff(&surf_v, &surf_f, surface_v, surface_f)
                },
                || boundary_bound(index, &unit, &mesh.points, &mesh.tets),
            )
        },
    );
    let hausdorff_bound = hausdorff_bound?;
    times.report = t.elapsed().as_secs_f64();
    times.total = t_all.elapsed().as_secs_f64();
    progress("report", 1, 1);
    Ok(MeshOutput {
        points: mesh.points,
        tets: mesh.tets,
        parametric,
        boundary,
        leaf_of_tet,
        eps,
        adapt,
        hausdorff_bound,
        forest_leaves,
        chord_splits,
        untangle_retries,
        inverted_after_mapping,
        sus_sweeps: outcome.log.len() - 1,
        sus_stop: outcome.stop,
        report,
        hausdorff,
        diagonal,
        cube_origin: origin,
        cube_edge: edge,
        orientation_rank: 0,
        mean_conformal_distortion: f64::NAN,
        times,
        forest,
        unit,
        surface_map: None,
    })
}

/// What keeps a slide of a boundary node in the cube from breaking the volume
/// parameterization.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SlideGuard {
    /// The node's boundary triangles stay positive in their cube faces; the inner parametric
    /// nodes are untangled afterwards ([`super::parametric`]).
    CubeFaces,
    /// Every parametric tetrahedron around the node stays positive (each node kept inside
    /// its first star: a fallback, it costs quality).
    ParametricTets,
}

/// Pi as a SUS chart: a node inside a chart of the meccano's boundary (a cube face, or a
/// planar region of a polycube) slides in the chart's two free coordinates, a node on an edge
/// of the meccano along the edge (its second parameter is unused), corner nodes stay fixed. A
/// move is admissible only if it keeps the node strictly inside its chart or edge
/// ([`crate::param::polycube::PolycubeBoundary::place`] unchanged) and passes the [`SlideGuard`].
pub struct MeccanoChart<'a> {
    map: &'a dyn BoundaryMap,
    /// Per node: its free axes on the meccano boundary (one for an edge node, two for a chart
    /// node; the second of an edge node is usize::MAX), None for inner and corner nodes.
    free: Vec<Option<[usize; 2]>>,
    /// Per node: where it lies on the meccano boundary, which a slide must keep.
    place: Vec<Place>,
    /// Current meccano position of every node (bit patterns; updated by `moved`).
    unit: Vec<[AtomicU64; 3]>,
    /// Per node: its boundary faces (outward), which must stay valid in their charts, each with
    /// a point on the meccano's inner side of the face's plane.
    faces: Vec<Vec<([u32; 3], Point3)>>,
    /// With `SlideGuard::ParametricTets`: each node's tetrahedra, which must stay positive.
    guarded_tets: Option<Submeshes>,
    /// The error index and a length: a slide must keep each of the node's boundary faces within
    /// it of the surface (e(F), [`ErrorIndex::face_error`]).
    pub bound: Option<(&'a ErrorIndex<'a>, f64)>,
}

impl<'a> MeccanoChart<'a> {
    pub fn new(map: &'a dyn BoundaryMap, unit: &[Point3], tets: &[[u32; 4]], boundary: &[bool], guard: SlideGuard) -> Result<MeccanoChart<'a>> {
        let domain = map.domain();
        let place: Vec<Place> = unit.iter().zip(boundary).map(|(&q, &b)| if b { domain.place(q) } else { Place::Off }).collect();
        let free = place
            .iter()
            .map(|p| match *p {
                Place::Face(c) => {
                    let a = domain.charts[c as usize].axis;
                    let (u, v) = ((a + 1) % 3, (a + 2) % 3);
                    Some([u.min(v), u.max(v)])
                }
                Place::Edge { axis, .. } => Some([axis, usize::MAX]),
                Place::Corner | Place::Off => None,
            })
            .collect();
        let mut faces = vec![Vec::new(); boundary.len()];
        for f in boundary_faces(tets) {
            // A patch of the mesh (the adaptable mesh's local repair) has faces on its own
            // boundary inside the meccano; the chord layer leaves no interior face with three
            // boundary nodes, so those are told apart by their nodes.
            if !f.iter().all(|&v| boundary[v as usize]) {
                continue;
            }
            let p = f.map(|v| unit[v as usize]);
            let axis = (0..3).find(|&k| p[0][k] == p[1][k] && p[0][k] == p[2][k]).ok_or_else(|| {
                MeccanoError::InvalidInput(format!("boundary face {f:?} of the meccano mesh is not in a plane of the meccano's boundary"))
            })?;
            let mut inner = [0, 1, 2].map(|k| (p[0][k] + p[1][k] + p[2][k]) / 3.0);
            let chart = *domain.charts_at(inner).first().ok_or_else(|| {
                MeccanoError::InvalidInput(format!("boundary face {f:?} of the meccano mesh is off the meccano's boundary"))
            })?;
            inner[axis] -= 0.5 * domain.charts[chart as usize].sign as f64;
            for &v in &f {
                faces[v as usize].push((f, inner));
            }
        }
        let unit = unit.iter().map(|q| q.map(|c| AtomicU64::new(c.to_bits()))).collect();
        let guarded_tets = if guard == SlideGuard::ParametricTets { Some(Submeshes::new(boundary.len(), tets)?) } else { None };
        Ok(MeccanoChart { map, free, place, unit, faces, guarded_tets, bound: None })
    }

    /// The unit-cube point of a sliding node at parameter u.
    fn cube_point(&self, node: u32, u: [f64; 2]) -> Point3 {
        let axes = self.free[node as usize].expect("only boundary nodes off the corners have parameters");
        let mut q = self.unit_of(node);
        q[axes[0]] = u[0];
        if axes[1] != usize::MAX {
            q[axes[1]] = u[1];
        }
        q
    }

    /// The node's current unit-cube position (after the slides accepted so far).
    pub fn unit_of(&self, v: u32) -> Point3 {
        self.unit[v as usize].each_ref().map(|a| f64::from_bits(a.load(Mem::Relaxed)))
    }
}

impl BoundaryChart for MeccanoChart<'_> {
    fn parameter(&self, node: u32) -> Option<[f64; 2]> {
        let axes = self.free[node as usize]?;
        let q = self.unit_of(node);
        Some([q[axes[0]], if axes[1] == usize::MAX { 0.5 } else { q[axes[1]] }])
    }

    fn point(&self, node: u32, u: [f64; 2]) -> Option<Point3> {
        let q = self.cube_point(node, u);
        if self.map.domain().place(q) != self.place[node as usize] {
            return None;
        }
        let at = |v: u32| if v == node { q } else { self.unit_of(v) };
        // An outward face in a plane of the meccano's boundary has its inner point below it.
        let mut positive = self.faces[node as usize].iter().all(|(f, inner)| orient3d(at(f[0]), at(f[1]), at(f[2]), *inner) == Ordering::Less);
        if let Some(sub) = &self.guarded_tets {
            positive = positive && sub.opposite(node).iter().all(|o| orient3d(q, at(o[0]), at(o[1]), at(o[2])) == Ordering::Greater);
        }
        if !positive {
            return None;
        }
        self.map.map_point(q).ok()
    }

    fn accepts(&self, node: u32, u: [f64; 2]) -> bool {
        let Some((index, tol)) = self.bound else { return true };
        let q = self.cube_point(node, u);
        let at = |v: u32| if v == node { q } else { self.unit_of(v) };
        self.faces[node as usize].iter().all(|(f, _)| {
            let tri = f.map(at);
            match tri.map(|x| self.map.map_point(x)) {
                [Ok(a), Ok(b), Ok(c)] => index.face_error(tri, [a, b, c]).is_ok_and(|e| e <= tol),
                _ => false,
            }
        })
    }

    fn moved(&self, node: u32, u: [f64; 2]) {
        let q = self.cube_point(node, u);
        for k in 0..3 {
            self.unit[node as usize][k].store(q[k].to_bits(), Mem::Relaxed);
        }
    }
}

/// The largest exact distance e(F) over the boundary faces of a mesh whose boundary nodes lie
/// at meccano points `unit` and solid points `points` (the mesh as built, boundary placed as
/// it is): the bound on the two-sided Hausdorff distance between its boundary and the surface.
pub fn boundary_bound(index: &ErrorIndex, unit: &[Point3], points: &[Point3], tets: &[[u32; 4]]) -> Result<f64> {
    use rayon::prelude::*;
    let faces = boundary_faces(tets);
    let e: Vec<f64> = faces.par_iter().map(|f| index.face_error(f.map(|v| unit[v as usize]), f.map(|v| points[v as usize]))).collect::<Result<_>>()?;
    Ok(e.into_iter().fold(0.0, f64::max))
}

/// The boundary surface of a tetrahedral mesh with only its own vertices (compacted).
/// Returns (V #Vb by 3, F #Fb by 3, outward).
pub fn boundary_surface(points: &[Point3], tets: &[[u32; 4]]) -> (Vec<Point3>, Vec<[u32; 3]>) {
    let faces = boundary_faces(tets);
    let mut slot = vec![u32::MAX; points.len()];
    let mut v = Vec::new();
    let f = faces
        .iter()
        .map(|f| {
            f.map(|x| {
                if slot[x as usize] == u32::MAX {
                    slot[x as usize] = v.len() as u32;
                    v.push(points[x as usize]);
                }
                slot[x as usize]
            })
        })
        .collect();
    (v, f)
}
