//! The SUS driver: Gauss-Seidel sweeps over the moving nodes, delta updated between sweeps,
//! with stopping rules and a cap.
//!
//! delta rule (Escobar et al. 2003, normalised as in `notes/untangling-experiments.md`): before
//! every sweep, over the tetrahedra that contain a moving node,
//!   - if none is inverted (exact predicate), delta = 0: plain barrier smoothing, and every move
//!     is checked to keep its tetrahedra exactly positive and their quality above the mesh's
//!     minimum at the start of the sweep, so a valid mesh stays valid and its minimum quality
//!     never drops;
//!   - otherwise each node takes its own delta from its own tetrahedra, delta^2 = eps (eps -
//!     sigma_min) with sigma in units of the node's element size (the mean |sigma| of its
//!     tetrahedra), so eps means the same at every scale and on graded meshes, and nodes whose
//!     tetrahedra are all valid keep the plain barrier (see `SweepState`).
//!
//! Taking delta = 0 as soon as the mesh is valid (rather than only once sigma_min >= eps) keeps
//! the barrier on valid graded meshes, whose smallest elements are far below eps * mean sigma.
//!
//! Boundary nodes are fixed, or slide on the surface through a [`BoundaryChart`]; they slide in
//! sweeps with delta = 0, and, once untangling with the boundary held has stalled or slowed, also while
//! tangled but only around the elements still inverted (moving all of them while the mesh is
//! tangled made things worse: spot 51 -> 129 inverted; moving those near the stuck elements
//! took spot and nefertiti to 0).

use super::chart::BoundaryChart;
use super::colouring::independent_sets;
use super::local::{minimise, minimise_from, LocalProblem, NewtonOptions};
use super::objective::{node_objective, node_objective_and_worst, node_objective_value, Metric};
use super::submesh::Submeshes;
use crate::error::{MeccanoError, Result};
use crate::geometry::predicates::orient3d;
use crate::geometry::quality::{mesh_quality, sigma, tet_quality, TetQuality};
use crate::geometry::tet_mesh::boundary_faces;
use crate::geometry::{bbox_diagonal, cross, dot, norm, sub, Point3};
use rayon::prelude::*;
use std::cell::Cell;
use std::cmp::Ordering;
use std::time::Instant;

/// Below one inverted element in this many, tangled sweeps visit only the nodes near them. 1 in
/// 200 kept nefertiti at 474k elements (3 % inverted after the mapping) sweeping the whole mesh
/// for 16 sweeps; 1 in 20 goes local at once: SUS 29.0 s -> 18.1 s, mean q1 0.748 -> 0.751, and
/// the same or better on the other test surfaces.
const FEW_INVERTED: usize = 20;

/// Rings of nodes around the inverted elements whose sliding nodes move in the rescue phase
/// (the sweeps around few inverted elements visit one ring more). One ring left nefertiti at
/// 200k elements with one element pinned by a fold; two untangled it, three pushed slides so
/// far that the parametric mesh needed the fallback guard.
const RESCUE_RINGS: usize = 2;

/// Classes with fewer nodes to visit than this are optimised on the calling thread.
const SERIAL_BELOW: usize = 64;

/// What happens to the nodes on the mesh boundary.
#[derive(Clone, Copy)]
pub enum BoundaryMode<'a> {
    /// They stay where they are (the default for a foreign mesh).
    Fixed,
    /// The nodes the chart gives a parameter slide on the surface; the others stay fixed.
    Sliding(&'a dyn BoundaryChart),
}

/// Settings of a SUS run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SusOptions {
    pub metric: Metric,
    /// p of the node objective sum eta*^p (1: the plain sum; larger weights the worst elements).
    pub power: f64,
    /// Hard cap on the number of sweeps.
    pub max_sweeps: usize,
    /// eps of the delta rule, in units of the mean sigma (1e-4 .. 1e-2 worked in the notes).
    pub epsilon: f64,
    /// Once no element is inverted, stop when the mean quality changed by less than this
    /// fraction in a sweep. 0 runs every sweep up to the cap.
    pub tolerance: f64,
    /// While elements are inverted, stop after this many sweeps without a new lowest inverted
    /// count (the count may rise for a few sweeps before it falls).
    pub stall_sweeps: usize,
    /// Once the mesh is valid, a node is visited again only if it or a neighbour moved by more
    /// than this fraction of its mean edge length in the previous sweep (0 visits every node).
    pub wake_fraction: f64,
    /// A quality level the smoothing keeps (q1 or q2, the optimised one). With `Some(q)`, once
    /// no element is inverted, a move of node v may lower the tetrahedra of v's star only down to
    /// min(star minimum before the move, max(q, the sweep's floor)): in a star whose elements are
    /// all at or above q none is pushed below it, and a star already below q gets no worse than
    /// its worst element. Local: each node's own star decides. `None`: every move keeps the sweep's floor,
    /// the minimum over all the moving nodes' tetrahedra, which lets a good element fall to the
    /// worst one of a patch (refinement's smoothing of old nodes did so: 0.81 of the initial
    /// minimum on the bunny's 20 refine/coarsen cycles).
    pub keep_above: Option<f64>,
    pub newton: NewtonOptions,
}

impl Default for SusOptions {
    fn default() -> Self {
        SusOptions { metric: Metric::MeanRatio, power: 1.0, max_sweeps: 60, epsilon: 1e-2, tolerance: 1e-3, stall_sweeps: 15, wake_fraction: 1e-3, keep_above: None, newton: NewtonOptions::default() }
    }
}

/// The state of the mesh after one sweep (sweep 0 is the input).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepRecord {
    pub sweep: usize,
    /// The largest node delta of this sweep, in units of that node's element size (0 for sweep 0
    /// and valid sweeps).
    pub delta: f64,
    /// Inverted elements after the sweep (exact predicate, whole mesh).
    pub inverted: usize,
    pub min_q1: f64,
    pub mean_q1: f64,
    pub min_q2: f64,
    pub mean_q2: f64,
    /// Nodes optimised in this sweep (see `wake_fraction`).
    pub visited_nodes: usize,
    /// Nodes that moved in this sweep, and the largest move relative to the node's mean edge.
    pub moved_nodes: usize,
    pub max_relative_move: f64,
    pub seconds: f64,
}

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// No element inverted and the mean quality settled (`tolerance`).
    Converged,
    /// `max_sweeps` reached.
    SweepCap,
    /// Elements still inverted and no progress for `stall_sweeps` sweeps.
    Stalled,
    /// No node is free to move.
    NothingToMove,
}

#[derive(Debug, Clone, PartialEq)]
pub struct SusOutcome {
    /// New positions (#P by 3); fixed nodes keep their input coordinates bit for bit.
    pub points: Vec<Point3>,
    /// Final parameter of each sliding node (empty with a fixed boundary).
    pub parameters: Vec<(u32, [f64; 2])>,
    /// #T: whether each tetrahedron is inverted at the end (exact predicate; what the last
    /// record counts), so a caller refining around them need not measure the mesh again.
    pub inverted: Vec<bool>,
    pub log: Vec<SweepRecord>,
    pub stop: StopReason,
}

impl SusOutcome {
    /// No element inverted at the end.
    pub fn valid(&self) -> bool {
        self.log.last().is_some_and(|r| r.inverted == 0)
    }
}

/// Untangle and smooth a tetrahedral mesh by moving its free nodes.
///
/// Inputs:
///   points    #P by 3 node positions
///   tets      #T by 4 tetrahedra (positively oriented when valid)
///   fixed     #P flags of nodes that must not move (may be empty); boundary nodes are fixed
///             anyway unless they slide through a chart
///   boundary  fixed or sliding boundary
///   opts      metric, cap, eps, stopping rules
/// Output: the new positions, the sliding nodes' parameters, a per-sweep log and the stop reason.
/// Errors: bad indices or coordinates, repeated vertices, a `fixed` of the wrong length, a mesh
///   whose total signed volume is not positive, a chart that does not reproduce a node.
pub fn untangle_and_smooth(points: &[Point3], tets: &[[u32; 4]], fixed: &[bool], boundary: BoundaryMode<'_>, opts: &SusOptions) -> Result<SusOutcome> {
    let n = points.len();
    if let Some((v, p)) = points.iter().enumerate().find(|(_, p)| !p.iter().all(|c| c.is_finite())) {
        return Err(MeccanoError::NonFiniteCoordinate { vertex: v, x: p[0], y: p[1], z: p[2] });
    }
    if !fixed.is_empty() && fixed.len() != n {
        return Err(MeccanoError::BadShape { what: "fixed", expected: format!("{n} flags (one per point) or none"), got: format!("{}", fixed.len()) });
    }
    if !(opts.epsilon > 0.0 && opts.epsilon.is_finite()) || !(opts.tolerance >= 0.0) || !(opts.power >= 1.0 && opts.power.is_finite()) {
        return Err(MeccanoError::InvalidInput(format!(
            "epsilon must be > 0, tolerance >= 0 and power >= 1, got {}, {} and {}",
            opts.epsilon, opts.tolerance, opts.power
        )));
    }
    let submesh = Submeshes::new(n, tets)?;
    let sigmas: Vec<f64> = tets.par_iter().map(|t| sigma(&t.map(|i| points[i as usize]))).collect();
    // Sequential sum: the same bits whatever the thread count.
    let sigma_ref = sigmas.iter().sum::<f64>() / tets.len().max(1) as f64;
    if tets.is_empty() || !(sigma_ref > 0.0) {
        return Err(MeccanoError::InvalidInput(format!(
            "the tetrahedra have total signed volume {:e} (not positive): the mesh is empty or mostly negatively oriented; reorder each element's vertices (e.g. swap the 2nd and 3rd)",
            sigma_ref / std::f64::consts::SQRT_2 / 6.0 * tets.len() as f64
        )));
    }

    let faces = boundary_faces(tets);
    let mut on_boundary = vec![false; n];
    faces.iter().flatten().for_each(|&v| on_boundary[v as usize] = true);
    let user_fixed = |v: usize| !fixed.is_empty() && fixed[v];
    let chart = match boundary {
        BoundaryMode::Fixed => None,
        BoundaryMode::Sliding(c) => Some(c),
    };

    // Sliding nodes: their parameters and the boundary faces around them.
    let mut param: Vec<Option<[f64; 2]>> = vec![None; n];
    let mut node_faces: Vec<Vec<[u32; 3]>> = vec![Vec::new(); n];
    if let Some(chart) = chart {
        let diag = bbox_diagonal(points).max(f64::MIN_POSITIVE);
        for v in 0..n {
            if !on_boundary[v] || user_fixed(v) || submesh.tets(v as u32).is_empty() {
                continue;
            }
            if let Some(u) = chart.parameter(v as u32) {
                let x = chart.point(v as u32, u).ok_or_else(|| MeccanoError::InvalidInput(format!("boundary chart: node {v} has parameter {u:?} outside its own domain")))?;
                if norm(sub(x, points[v])) > 1e-9 * diag {
                    return Err(MeccanoError::InvalidInput(format!(
                        "boundary chart puts node {v} at {x:?} but the mesh has it at {:?}",
                        points[v]
                    )));
                }
                param[v] = Some(u);
            }
        }
        for f in &faces {
            for &v in f {
                if param[v as usize].is_some() {
                    node_faces[v as usize].push(*f);
                }
            }
        }
    }
    let is_free = |v: usize| !on_boundary[v] && !user_fixed(v) && !submesh.tets(v as u32).is_empty();
    let moving: Vec<u32> = (0..n).filter(|&v| is_free(v) || param[v].is_some()).map(|v| v as u32).collect();
    let mut has_moving = vec![false; tets.len()];
    for &v in &moving {
        submesh.tets(v).iter().for_each(|&t| has_moving[t as usize] = true);
    }
    let classes = independent_sets(n, &moving, &submesh);

    let mut pts = points.to_vec();
    let (mut quality, mut inverted) = mesh_quality(&pts, tets);
    let mut log = vec![record(0, 0.0, &quality, &inverted, 0, 0, 0.0, 0.0)];
    if moving.is_empty() {
        return Ok(SusOutcome { points: pts, parameters: Vec::new(), inverted, log, stop: StopReason::NothingToMove });
    }
    let mut best_inverted = log[0].inverted;
    let mut since_best = 0;
    // Sweeps since the inverted count last fell by 5 % (or by one, when few are left): the
    // rescue starts on slow progress, not only on none (nefertiti at 500k elements crept from
    // 620 to 470 inverted over 120 sweeps with the boundary held, then stalled at 122 in the
    // rescue; starting the rescue when the creep began left 5).
    let (mut progress_mark, mut since_progress) = (best_inverted, 0);
    let mut stop = StopReason::SweepCap;
    // Nodes to visit in the coming sweep (all of them while the mesh is tangled).
    let mut awake = vec![true; n];
    // Rescue phase (after a stall): sliding nodes near inverted elements move while tangled.
    let mut rescue = false;
    let mut near_inverted = vec![false; n];
    let mut delta_cache: Option<DeltaCache> = None;
    for sweep in 1..=opts.max_sweeps {
        let start = Instant::now();
        let state = sweep_state(&pts, tets, &submesh, &moving, &has_moving, &quality, &inverted, opts, &mut delta_cache);
        let sweep_delta = state.delta;
        let n_inverted = log.last().map_or(0, |r| r.inverted);
        if state.delta > 0.0 && n_inverted * FEW_INVERTED < tets.len() {
            // A few inverted elements left: untangle around them only
            // instead of sweeping the whole mesh for each of the last sweeps.
            awake = near_inverted_elements(n, tets, &inverted, &submesh, RESCUE_RINGS + 1);
        } else if state.delta > 0.0 || opts.wake_fraction <= 0.0 || log.last().is_some_and(|r| r.delta > 0.0) {
            // (and the first smoothing sweep after untangling starts from every node)
            awake.iter_mut().for_each(|a| *a = true);
        }
        if rescue {
            near_inverted = near_inverted_elements(n, tets, &inverted, &submesh, RESCUE_RINGS);
        }
        let mut next_awake = vec![false; n];
        let mut moved_list: Vec<u32> = Vec::new();
        let mut visited = 0;
        let mut max_rel: f64 = 0.0;
        for class in &classes {
            let visit = |v: u32| awake[v as usize] && (param[v as usize].is_none() || state.delta == 0.0 || near_inverted[v as usize]);
            let todo: Vec<u32> = class.iter().copied().filter(|&v| visit(v)).collect();
            visited += todo.len();
            // Only nodes that move are returned, each with its new position (and parameter).
            let optimise = |&v: &u32| -> Option<(u32, Point3, Option<[f64; 2]>, f64)> {
                let h = submesh.mean_edge_length(v, &pts);
                if !(h > 0.0) {
                    return None;
                }
                let delta = state.node_delta.get(v as usize).copied().unwrap_or(0.0);
                if let (Some(u), Some(chart)) = (param[v as usize], chart) {
                    let floor = node_floor(state.floor, opts, pts[v as usize], submesh.opposite(v), &pts);
                    let ctx = NodeContext { node: v, opposite: submesh.opposite(v), points: &pts, metric: opts.metric, power: opts.power, delta, floor };
                    let normals = node_faces[v as usize].iter().map(|f| face_normal(&pts, f)).collect();
                    let p = SlidingNode { ctx, chart, faces: &node_faces[v as usize], normals, last_point: Cell::new(None), last_jacobian: Cell::new(None) };
                    let r = minimise(&p, u, h, &opts.newton);
                    // A move the chart refuses is halved towards u while it stays admissible.
                    let mut y = r.y;
                    for _ in 0..4 {
                        if y == u || chart.accepts(v, y) {
                            break;
                        }
                        y = [0.5 * (u[0] + y[0]), 0.5 * (u[1] + y[1])];
                        if !p.admissible(&y) {
                            return None;
                        }
                    }
                    // An unmoved node keeps its coordinates (not the chart's re-evaluation).
                    if y == u || !chart.accepts(v, y) {
                        return None;
                    }
                    let x = p.point(&y)?;
                    let moved = if y == r.y { r.moved } else { norm(sub(x, pts[v as usize])) };
                    Some((v, x, Some(y), moved / h))
                } else {
                    // The first Newton evaluation at x0 gives the star's minimum the floor needs.
                    let x0 = pts[v as usize];
                    let first = node_objective_and_worst(opts.metric, x0, submesh.opposite(v), &pts, delta, opts.power);
                    let floor = free_node_floor(state.floor, opts, first.as_ref().map(|f| f.1));
                    let ctx = NodeContext { node: v, opposite: submesh.opposite(v), points: &pts, metric: opts.metric, power: opts.power, delta, floor };
                    let first = first.map(|(k, _)| (k.value, k.grad, k.hess));
                    let r = minimise_from(&FreeNode { ctx }, x0, first, h, &opts.newton);
                    (r.y != x0).then_some((v, r.y, None, r.moved / h))
                }
            };
            // Each node of a class reads nothing another writes, so serial and parallel give
            // the same bits; a handful of nodes is not worth waking the other threads for
            // (the sweeps around the last inverted elements visit ~100 nodes over ~40 classes).
            let updates: Vec<(u32, Point3, Option<[f64; 2]>, f64)> =
                if todo.len() < SERIAL_BELOW { todo.iter().filter_map(optimise).collect() } else { todo.par_iter().filter_map(optimise).collect() };
            for (v, x, u, rel) in updates {
                pts[v as usize] = x;
                if let Some(uv) = u {
                    param[v as usize] = u;
                    if let Some(chart) = chart {
                        chart.moved(v, uv);
                    }
                }
                moved_list.push(v);
                max_rel = max_rel.max(rel);
                if rel > opts.wake_fraction {
                    next_awake[v as usize] = true;
                    submesh.opposite(v).iter().flatten().for_each(|&w| next_awake[w as usize] = true);
                }
            }
        }
        awake = next_awake;
        let seconds = start.elapsed().as_secs_f64();
        refresh_quality(&pts, tets, &submesh, &moved_list, &mut quality, &mut inverted);
        if let Some(cache) = delta_cache.as_mut() {
            cache.moved(&pts, tets, &submesh, &moving, &moved_list);
        }
        let moved_nodes = moved_list.len();
        let rec = record(sweep, sweep_delta, &quality, &inverted, visited, moved_nodes, max_rel, seconds);
        let prev_mean = log.last().map_or(0.0, |r| r.mean_q1_or_q2(opts.metric));
        log.push(rec);
        if rec.inverted < best_inverted {
            best_inverted = rec.inverted;
            since_best = 0;
        } else {
            since_best += 1;
        }
        if rec.inverted + (progress_mark / 20).max(1) <= progress_mark {
            progress_mark = rec.inverted;
            since_progress = 0;
        } else {
            since_progress += 1;
        }
        if rec.inverted == 0 {
            // Converged only on a smoothing sweep (delta = 0): the sweep that untangles the
            // last element barely moves the mean, and stopping there skipped smoothing.
            let mean = rec.mean_q1_or_q2(opts.metric);
            if sweep_delta == 0.0 && ((mean - prev_mean).abs() < opts.tolerance * prev_mean.abs() || moved_nodes == 0) {
                stop = StopReason::Converged;
                break;
            }
        } else if since_best >= opts.stall_sweeps || (chart.is_some() && !rescue && since_progress >= (opts.stall_sweeps / 4).max(5)) {
            if chart.is_some() && !rescue {
                // Stalled with the boundary held: the elements left are pinned by folded
                // boundary faces; let the sliding nodes around them move too.
                rescue = true;
                since_best = 0;
                continue;
            }
            stop = StopReason::Stalled;
            break;
        }
    }
    let parameters = (0..n).filter_map(|v| param[v].map(|u| (v as u32, u))).collect();
    Ok(SusOutcome { points: pts, parameters, inverted, log, stop })
}

impl SweepRecord {
    fn mean_q1_or_q2(&self, metric: Metric) -> f64 {
        match metric {
            Metric::MeanRatio => self.mean_q1,
            Metric::ConditionNumber => self.mean_q2,
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn record(sweep: usize, delta: f64, q: &[TetQuality], inv: &[bool], visited_nodes: usize, moved_nodes: usize, max_relative_move: f64, seconds: f64) -> SweepRecord {
    let m = q.len().max(1) as f64;
    SweepRecord {
        sweep,
        delta,
        inverted: inv.iter().filter(|&&b| b).count(),
        min_q1: q.iter().map(|q| q.q1).fold(f64::INFINITY, f64::min),
        mean_q1: q.iter().map(|q| q.q1).sum::<f64>() / m,
        min_q2: q.iter().map(|q| q.q2).fold(f64::INFINITY, f64::min),
        mean_q2: q.iter().map(|q| q.q2).sum::<f64>() / m,
        visited_nodes,
        moved_nodes,
        max_relative_move,
        seconds,
    }
}

/// n flags: the nodes within `rings` edges of an inverted element's vertices.
fn near_inverted_elements(n: usize, tets: &[[u32; 4]], inverted: &[bool], submesh: &Submeshes, rings: usize) -> Vec<bool> {
    let mut near = vec![false; n];
    let mut frontier: Vec<u32> = tets.iter().zip(inverted).filter(|(_, &inv)| inv).flat_map(|(t, _)| *t).collect();
    frontier.iter().for_each(|&v| near[v as usize] = true);
    for _ in 0..rings {
        let mut next = Vec::new();
        for v in frontier {
            for &w in submesh.opposite(v).iter().flatten() {
                if !near[w as usize] {
                    near[w as usize] = true;
                    next.push(w);
                }
            }
        }
        frontier = next;
    }
    near
}

/// delta for the coming sweep and, when it is 0, the quality floor every move must respect.
///
/// delta is taken per node, from the node's own submesh and in units of its own element size
/// (the mean |sigma| of its tetrahedra): delta_v^2 = eps (eps - m_v) s_v^2, m_v the smallest
/// sigma around v over s_v, and 0 where m_v >= eps. Two measured reasons:
/// - one global delta is far larger than the sigma of the smallest elements of a graded mesh,
///   and the barrier then no longer tells their inverted elements from valid ones (a meccano
///   mesh whose sigma spans five decades kept its small inverted elements): hence the units;
/// - one delta relative to each node's size, set by the worst fold anywhere (0.09-0.2 on
///   nefertiti at 474k elements), softens the barrier around every other node too, and moves
///   there undid the untangling near the folds: 28 elements stayed inverted; with each node's
///   own delta (nodes whose tetrahedra are all valid keep the plain barrier) none did, and the
///   630k mesh untangled as well.
/// On a uniform mesh with a single fold this is the global rule.
struct SweepState<'c> {
    /// The largest node delta, in units of the local scale (0: the mesh is valid around every
    /// moving node; the sweep log reports it).
    delta: f64,
    /// #P per node: its delta in the units of sigma (empty when the mesh is valid).
    node_delta: &'c [f64],
    floor: Option<f64>,
}

/// Inputs: the current points, and the quality and inverted flags of every tetrahedron; the
/// delta cache, filled at the first tangled sweep and kept current by [`DeltaCache::moved`].
#[allow(clippy::too_many_arguments)]
fn sweep_state<'c>(pts: &[Point3], tets: &[[u32; 4]], submesh: &Submeshes, moving: &[u32], has_moving: &[bool], q: &[TetQuality], inv: &[bool], opts: &SusOptions, cache: &'c mut Option<DeltaCache>) -> SweepState<'c> {
    let tangled = (0..tets.len()).any(|t| has_moving[t] && inv[t]);
    let floor = || (0..tets.len()).filter(|&t| has_moving[t]).map(|t| metric_quality(opts.metric, &q[t])).fold(f64::INFINITY, f64::min);
    if !tangled {
        return SweepState { delta: 0.0, node_delta: &[], floor: Some(floor()) };
    }
    let cache = cache.get_or_insert_with(|| DeltaCache::new(pts, tets, submesh, moving, opts.epsilon));
    // A max: the same whatever the order, so the same bits as a sweep over the whole mesh.
    let delta = moving.iter().map(|&v| cache.rel[v as usize]).fold(0.0, f64::max);
    // delta = 0 with an exactly inverted element cannot happen (sigma's relative error is far
    // below eps), but keep the barrier's safeguards if it ever does.
    SweepState { delta, node_delta: &cache.abs, floor: (delta == 0.0).then(floor) }
}

/// Each moving node's delta (relative to its scale and in sigma's units) and the sigma of every
/// tetrahedron, kept up to date after each sweep around the moved nodes only: measuring the
/// whole mesh before each tangled sweep cost 30-40 ms a sweep at 437k elements, most of a sweep
/// that moves a few hundred nodes, and there are a hundred such sweeps.
struct DeltaCache {
    eps: f64,
    sigma: Vec<f64>,
    /// #P: delta relative to the node's scale (0 for nodes that do not move).
    rel: Vec<f64>,
    /// #P: delta in sigma's units.
    abs: Vec<f64>,
    is_moving: Vec<bool>,
}

impl DeltaCache {
    fn new(pts: &[Point3], tets: &[[u32; 4]], submesh: &Submeshes, moving: &[u32], eps: f64) -> DeltaCache {
        let sigma: Vec<f64> = tets.par_iter().map(|t| sigma(&t.map(|i| pts[i as usize]))).collect();
        let n = pts.len();
        let mut cache = DeltaCache { eps, sigma, rel: vec![0.0; n], abs: vec![0.0; n], is_moving: vec![false; n] };
        moving.iter().for_each(|&v| cache.is_moving[v as usize] = true);
        cache.refresh_nodes(submesh, moving);
        cache
    }

    /// (delta relative to the node's scale, delta in sigma's units) of node v:
    /// delta^2 = eps (eps - m) s^2, m the smallest sigma around v over s, s the mean |sigma|.
    fn node(&self, submesh: &Submeshes, v: u32) -> (f64, f64) {
        let ts = submesh.tets(v);
        let scale = ts.iter().map(|&t| self.sigma[t as usize].abs()).sum::<f64>() / ts.len().max(1) as f64;
        let min = ts.iter().map(|&t| self.sigma[t as usize]).fold(f64::INFINITY, f64::min);
        if !(scale > 0.0) {
            return (0.0, 0.0);
        }
        let m = min / scale;
        let rel = if m < self.eps { (self.eps * (self.eps - m)).sqrt() } else { 0.0 };
        (rel, rel * scale)
    }

    fn refresh_nodes(&mut self, submesh: &Submeshes, nodes: &[u32]) {
        let fresh: Vec<(f64, f64)> = nodes.par_iter().map(|&v| self.node(submesh, v)).collect();
        for (&v, (rel, abs)) in nodes.iter().zip(fresh) {
            self.rel[v as usize] = rel;
            self.abs[v as usize] = abs;
        }
    }

    /// After a sweep that moved `moved`: the whole cache again when many moved (as
    /// `refresh_quality` does), otherwise only around them.
    fn moved(&mut self, pts: &[Point3], tets: &[[u32; 4]], submesh: &Submeshes, moving: &[u32], moved: &[u32]) {
        match tets_around(submesh, moved, pts.len()) {
            Some(touched) => self.update(pts, tets, submesh, &touched),
            None => *self = DeltaCache::new(pts, tets, submesh, moving, self.eps),
        }
    }

    /// The sigma of the tetrahedra `touched` and the delta of every moving node of them.
    fn update(&mut self, pts: &[Point3], tets: &[[u32; 4]], submesh: &Submeshes, touched: &[u32]) {
        let fresh: Vec<f64> = touched.par_iter().map(|&t| sigma(&tets[t as usize].map(|i| pts[i as usize]))).collect();
        for (&t, s) in touched.iter().zip(fresh) {
            self.sigma[t as usize] = s;
        }
        let mut nodes: Vec<u32> = touched.iter().flat_map(|&t| tets[t as usize]).filter(|&v| self.is_moving[v as usize]).collect();
        nodes.sort_unstable();
        nodes.dedup();
        self.refresh_nodes(submesh, &nodes);
    }
}

/// The tetrahedra around the moved nodes, sorted, or None when more than an eighth of the nodes
/// moved (then measuring the whole mesh is cheaper than gathering them).
fn tets_around(submesh: &Submeshes, moved: &[u32], n_points: usize) -> Option<Vec<u32>> {
    if moved.len() * 8 > n_points {
        return None;
    }
    let mut touched: Vec<u32> = moved.iter().flat_map(|&v| submesh.tets(v).iter().copied()).collect();
    touched.sort_unstable();
    touched.dedup();
    Some(touched)
}

/// Recomputes the quality and inverted flag of the tetrahedra around the moved nodes only (the
/// others kept their vertices): the sweeps around the last few inverted elements move a few
/// thousand nodes of a mesh of hundreds of thousands, and measuring every element after each
/// of them took a quarter of SUS's time.
fn refresh_quality(pts: &[Point3], tets: &[[u32; 4]], submesh: &Submeshes, moved: &[u32], quality: &mut [TetQuality], inverted: &mut [bool]) {
    let Some(touched) = tets_around(submesh, moved, pts.len()) else {
        let (q, inv) = mesh_quality(pts, tets);
        quality.copy_from_slice(&q);
        inverted.copy_from_slice(&inv);
        return;
    };
    let fresh: Vec<(TetQuality, bool)> = touched.par_iter().map(|&t| tet_quality(&tets[t as usize].map(|i| pts[i as usize]))).collect();
    for (&t, (q, inv)) in touched.iter().zip(fresh) {
        quality[t as usize] = q;
        inverted[t as usize] = inv;
    }
}

/// The quality floor of one node's move (see `SusOptions::keep_above`): the sweep's floor, or
/// min(the star's minimum at x, max(keep_above, the sweep's floor)).
fn node_floor(sweep_floor: Option<f64>, opts: &SusOptions, x: Point3, opposite: &[[u32; 3]], pts: &[Point3]) -> Option<f64> {
    if sweep_floor.is_none() || opts.keep_above.is_none() {
        return sweep_floor;
    }
    free_node_floor(sweep_floor, opts, node_objective_value(opts.metric, x, opposite, pts, 0.0, 1.0).map(|v| v.1))
}

/// [`node_floor`] from the star's largest distortion at x (None: infinite there). The floor
/// exists only at delta = 0, so the sweep's own evaluation at x is the one the floor needs.
fn free_node_floor(sweep_floor: Option<f64>, opts: &SusOptions, worst: Option<f64>) -> Option<f64> {
    let (Some(f), Some(q)) = (sweep_floor, opts.keep_above) else { return sweep_floor };
    match worst {
        Some(worst) if worst > 0.0 => Some((1.0 / worst).min(q.max(f))),
        _ => Some(f),
    }
}

fn metric_quality(metric: Metric, q: &TetQuality) -> f64 {
    match metric {
        Metric::MeanRatio => q.q1,
        Metric::ConditionNumber => q.q2,
    }
}

fn face_normal(pts: &[Point3], f: &[u32; 3]) -> Point3 {
    let [a, b, c] = f.map(|i| pts[i as usize]);
    cross(sub(b, a), sub(c, a))
}

/// What both kinds of node share: the local submesh and the rules of the sweep.
struct NodeContext<'a> {
    node: u32,
    opposite: &'a [[u32; 3]],
    points: &'a [Point3],
    metric: Metric,
    power: f64,
    delta: f64,
    /// With delta = 0: every tetrahedron around the node must stay exactly positive and keep
    /// its quality (q1 or q2, the optimised one) >= floor, the minimum at the sweep's start.
    floor: Option<f64>,
}

impl NodeContext<'_> {
    /// K*(x), or None where it is infinite or (with a floor) some tetrahedron's quality, 1 / its
    /// term, would fall below the floor. The margin covers the last-bit difference between
    /// 1 / term and the quality as `tet_quality` computes it.
    fn value_at(&self, x: Point3) -> Option<f64> {
        let (sum, worst) = node_objective_value(self.metric, x, self.opposite, self.points, self.delta, self.power)?;
        match self.floor {
            Some(floor) if worst * floor > 1.0 - 1e-12 => None,
            _ => Some(sum),
        }
    }

    /// With a floor (delta = 0): every tetrahedron around the node exactly positive at x.
    fn admissible_at(&self, x: Point3) -> bool {
        self.floor.is_none()
            || self.opposite.iter().all(|o| {
                let [a, b, c] = o.map(|i| self.points[i as usize]);
                orient3d(x, a, b, c) == Ordering::Greater
            })
    }
}

/// An inner node: 3 unknowns, its position.
struct FreeNode<'a> {
    ctx: NodeContext<'a>,
}

impl LocalProblem<3> for FreeNode<'_> {
    fn eval(&self, y: &[f64; 3]) -> Option<(f64, [f64; 3], [[f64; 3]; 3])> {
        let c = &self.ctx;
        let k = node_objective(c.metric, *y, c.opposite, c.points, c.delta, c.power)?;
        Some((k.value, k.grad, k.hess))
    }
    fn value(&self, y: &[f64; 3]) -> Option<f64> {
        self.ctx.value_at(*y)
    }
    fn admissible(&self, y: &[f64; 3]) -> bool {
        self.ctx.admissible_at(*y)
    }
    fn step_length(&self, _y: &[f64; 3], d: &[f64; 3]) -> f64 {
        norm(*d)
    }
}

/// A boundary node sliding on the surface: 2 unknowns, its chart parameter. The Hessian is the
/// Gauss-Newton one, J^T H J (the chart's second derivative is left out: for the piecewise-
/// linear Pi of a surface triangulation it is zero inside every triangle).
struct SlidingNode<'a> {
    ctx: NodeContext<'a>,
    chart: &'a dyn BoundaryChart,
    faces: &'a [[u32; 3]],
    /// Normals of `faces` at the start of the visit: no boundary face may flip over.
    normals: Vec<Point3>,
    /// The chart's last point and Jacobian, keyed by the parameter's bits: the Newton step asks
    /// for the Jacobian at the start four times (gradient, step cap, move length) and the line
    /// search for each trial's point twice (value, admissibility), each a Pi evaluation, and
    /// the node's neighbours do not move during its visit.
    last_point: Cell<Option<([u64; 2], Option<Point3>)>>,
    last_jacobian: Cell<Option<([u64; 2], Option<[Point3; 2]>)>>,
}

impl SlidingNode<'_> {
    fn point(&self, y: &[f64; 2]) -> Option<Point3> {
        remembered(&self.last_point, y, || self.chart.point(self.ctx.node, *y))
    }

    fn jacobian(&self, y: &[f64; 2]) -> Option<[Point3; 2]> {
        remembered(&self.last_jacobian, y, || self.chart.jacobian(self.ctx.node, *y))
    }

    fn faces_keep_side(&self, x: Point3) -> bool {
        let v = self.ctx.node;
        self.faces.iter().zip(&self.normals).all(|(f, n0)| {
            let p = f.map(|i| if i == v { x } else { self.ctx.points[i as usize] });
            dot(cross(sub(p[1], p[0]), sub(p[2], p[0])), *n0) > 0.0
        })
    }
}

/// The value `slot` holds for parameter y, or `compute()`'s, which it then holds.
fn remembered<T: Copy>(slot: &Cell<Option<([u64; 2], T)>>, y: &[f64; 2], compute: impl FnOnce() -> T) -> T {
    let key = y.map(f64::to_bits);
    match slot.get() {
        Some((k, x)) if k == key => x,
        _ => {
            let x = compute();
            slot.set(Some((key, x)));
            x
        }
    }
}

impl LocalProblem<2> for SlidingNode<'_> {
    fn eval(&self, y: &[f64; 2]) -> Option<(f64, [f64; 2], [[f64; 2]; 2])> {
        let c = &self.ctx;
        let x = self.point(y)?;
        let j = self.jacobian(y)?;
        let k = node_objective(c.metric, x, c.opposite, c.points, c.delta, c.power)?;
        let mut g = [0.0; 2];
        let mut h = [[0.0; 2]; 2];
        for a in 0..2 {
            g[a] = dot(j[a], k.grad);
            for b in 0..2 {
                let hj: Point3 = std::array::from_fn(|r| dot(k.hess[r], j[b]));
                h[a][b] = dot(j[a], hj);
            }
        }
        Some((k.value, g, h))
    }
    fn value(&self, y: &[f64; 2]) -> Option<f64> {
        self.ctx.value_at(self.point(y)?)
    }
    fn admissible(&self, y: &[f64; 2]) -> bool {
        match self.point(y) {
            // While tangled (the rescue phase) a folded boundary face must be free to flip
            // back; on a valid mesh no boundary face may fold over.
            Some(x) => self.ctx.admissible_at(x) && (self.ctx.delta > 0.0 || self.faces_keep_side(x)),
            None => false,
        }
    }
    fn step_length(&self, y: &[f64; 2], d: &[f64; 2]) -> f64 {
        match self.jacobian(y) {
            Some(j) => norm(std::array::from_fn(|i| j[0][i] * d[0] + j[1][i] * d[1])),
            None => f64::INFINITY,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::quality::mesh_quality;
    use crate::sus::tests::kuhn_cube;

    /// `keep_above`: a node's floor is min(its star's minimum, max(level, the sweep's floor)).
    #[test]
    fn keep_above_floors_each_node_by_its_own_star() {
        let (mut pts, tets) = kuhn_cube(2);
        let submesh = Submeshes::new(pts.len(), &tets).unwrap();
        let centre = pts.iter().position(|p| p.iter().all(|c| c.abs() < 1e-12)).unwrap() as u32;
        let star_min = |pts: &[Point3]| {
            let (q, _) = mesh_quality(pts, &tets);
            submesh.tets(centre).iter().map(|&t| q[t as usize].q1).fold(f64::INFINITY, f64::min)
        };
        let keep = |q: f64| SusOptions { keep_above: Some(q), ..SusOptions::default() };
        let floor = |pts: &[Point3], opts: &SusOptions, f: f64| node_floor(Some(f), opts, pts[centre as usize], submesh.opposite(centre), pts).unwrap();
        let m = star_min(&pts);
        // A star above the level: the level is its floor; below it: its own minimum.
        assert!((floor(&pts, &keep(0.5 * m), 0.1) - 0.5 * m).abs() < 1e-12);
        assert!((floor(&pts, &keep(2.0), 0.1) - m).abs() < 1e-12 * m);
        // The sweep's floor above the level wins over it.
        assert!((floor(&pts, &keep(0.05), 0.3 * m) - 0.3 * m).abs() < 1e-12);
        // Without keep_above: the sweep's floor.
        assert_eq!(node_floor(Some(0.1), &SusOptions::default(), pts[centre as usize], submesh.opposite(centre), &pts), Some(0.1));
        pts[centre as usize][0] += 0.3;
        let m2 = star_min(&pts);
        assert!(m2 < m && (floor(&pts, &keep(2.0), 0.1) - m2).abs() < 1e-12 * m2);
    }

    /// Each node takes delta from its own tetrahedra: the nodes of an inverted element get one,
    /// nodes whose elements are all well shaped keep the plain barrier (delta 0).
    #[test]
    fn delta_is_local_to_each_nodes_submesh() {
        let (mut pts, tets) = kuhn_cube(4);
        let submesh = Submeshes::new(pts.len(), &tets).unwrap();
        let inner = |p: &Point3| p.iter().all(|c| c.abs() < 1.0 - 1e-12);
        let moving: Vec<u32> = (0..pts.len() as u32).filter(|&v| inner(&pts[v as usize])).collect();
        // Push one inner node through the opposite face of one of its tetrahedra.
        let v = moving[0] as usize;
        pts[v] = [pts[v][0] + 0.7, pts[v][1] + 0.6, pts[v][2] + 0.5];
        let (q, inv) = mesh_quality(&pts, &tets);
        assert!(inv.iter().any(|&b| b));
        let mut has_moving = vec![false; tets.len()];
        moving.iter().for_each(|&w| submesh.tets(w).iter().for_each(|&t| has_moving[t as usize] = true));
        let mut cache = None;
        let state = sweep_state(&pts, &tets, &submesh, &moving, &has_moving, &q, &inv, &SusOptions::default(), &mut cache);
        assert!(state.delta > 0.0 && state.floor.is_none());
        let eps = SusOptions::default().epsilon;
        let (mut near, mut far) = (0, 0);
        for &w in &moving {
            let ts = submesh.tets(w);
            let touches_inverted = ts.iter().any(|&t| inv[t as usize]);
            let scale = ts.iter().map(|&t| sigma(&tets[t as usize].map(|i| pts[i as usize])).abs()).sum::<f64>() / ts.len() as f64;
            let well_shaped = ts.iter().all(|&t| sigma(&tets[t as usize].map(|i| pts[i as usize])) >= eps * scale);
            let d = state.node_delta[w as usize];
            if touches_inverted {
                assert!(d > 0.0, "node {w} touches an inverted element but has delta 0");
                near += 1;
            } else if well_shaped {
                assert_eq!(d, 0.0, "node {w}, away from the fold, got delta {d}");
                far += 1;
            }
            assert!(d / scale <= state.delta + 1e-15);
        }
        assert!(near > 0 && far > 0, "{near} near, {far} far");
    }
}
