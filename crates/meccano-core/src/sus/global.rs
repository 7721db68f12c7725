//! Global smoothing of a valid mesh: every free node moves at once, by L-BFGS on the total
//! mean-ratio distortion E(x) = sum over the tetrahedra of eta_T = 1 / q1_T.
//!
//! SUS's Gauss-Seidel sweeps move one node at a time in its own star, so a stretch that varies
//! over many elements (the volume map's anisotropy) is undone only by information travelling a
//! ring per sweep, and SUS stops long before it has (`notes/quality-where.md`: 30 sweeps moved
//! the 55k bunny's mean q1 by 1e-4). A quasi-Newton step on all nodes together moves the smooth,
//! long-range part of the error as readily as the local part.
//!
//! Every accepted step keeps the mesh valid and its worst element no worse: each tetrahedron
//! with a free node stays exactly positive (orient3d) and keeps q1 at or above the minimum at
//! the start. Sums are taken in fixed chunks, so the result is the same for any thread count.

use super::chart::BoundaryChart;
use super::submesh::Submeshes;
use crate::error::{MeccanoError, Result};
use crate::geometry::predicates::orient3d;
use crate::geometry::quality::{tet_q1, weighted_jacobian};
use crate::geometry::tet_mesh::boundary_faces;
use crate::geometry::{bbox_diagonal, cross, dot, norm, sub, Point3};
use rayon::prelude::*;
use std::cmp::Ordering;
use std::collections::VecDeque;

/// Settings of [`smooth_globally`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GlobalOptions {
    /// L-BFGS iterations at most.
    pub iterations: usize,
    /// Correction pairs kept.
    pub memory: usize,
    /// Stop once an iteration lowers E by less than this fraction of it.
    pub tolerance: f64,
}

impl Default for GlobalOptions {
    fn default() -> Self {
        GlobalOptions { iterations: 200, memory: 8, tolerance: 1e-6 }
    }
}

/// What [`smooth_globally`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct GlobalOutcome {
    /// New positions; nodes that are not free keep theirs bit for bit.
    pub points: Vec<Point3>,
    pub iterations: usize,
    /// Mean eta over the tetrahedra with a free node, before and after.
    pub mean_distortion: (f64, f64),
}

/// Fixed-size chunks for every parallel sum (the same partial sums whatever the thread count).
const CHUNK: usize = 4096;

fn sum_fixed(values: &[f64]) -> f64 {
    let parts: Vec<f64> = values.par_chunks(CHUNK).map(|c| c.iter().sum::<f64>()).collect();
    parts.iter().sum()
}

fn dot_fixed(a: &[f64], b: &[f64]) -> f64 {
    let parts: Vec<f64> = a.par_chunks(CHUNK).zip(b.par_chunks(CHUNK)).map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>()).collect();
    parts.iter().sum()
}

/// eta = |S|^2 / (3 sigma^(2/3)) of a tetrahedron and its gradient with respect to its four
/// vertices; None if it is not positive.
pub fn distortion_and_gradient(p: &[Point3; 4]) -> Option<(f64, [Point3; 4])> {
    let s = weighted_jacobian(p);
    let c = [cross(s[1], s[2]), cross(s[2], s[0]), cross(s[0], s[1])];
    let sigma = dot(s[0], c[0]);
    if !(sigma > 0.0) {
        return None;
    }
    let fro2 = dot(s[0], s[0]) + dot(s[1], s[1]) + dot(s[2], s[2]);
    let c23 = crate::geometry::cbrt(sigma).powi(2);
    let eta = fro2 / (3.0 * c23);
    // d eta / d s_i = 2 s_i / (3 sigma^(2/3)) - (2/3) eta c_i / sigma (c_i = d sigma / d s_i).
    let gs: [Point3; 3] = std::array::from_fn(|i| std::array::from_fn(|k| 2.0 * s[i][k] / (3.0 * c23) - 2.0 / 3.0 * eta * c[i][k] / sigma));
    // s0 = e1, s1 = (2 e2 - e1) / sqrt 3, s2 = (3 e3 - e1 - e2) / sqrt 6 (weighted_jacobian).
    let (r3, r6) = (1.0 / 3f64.sqrt(), 1.0 / 6f64.sqrt());
    let mut g = [[0.0; 3]; 4];
    for k in 0..3 {
        g[1][k] = gs[0][k] - r3 * gs[1][k] - r6 * gs[2][k];
        g[2][k] = 2.0 * r3 * gs[1][k] - r6 * gs[2][k];
        g[3][k] = 3.0 * r6 * gs[2][k];
        g[0][k] = -(g[1][k] + g[2][k] + g[3][k]);
    }
    (eta.is_finite() && g.iter().flatten().all(|v| v.is_finite())).then_some((eta, g))
}

/// The unknowns of one moving node: its position (an inner node) or its chart parameter (a
/// boundary node sliding on the surface; an edge node's second parameter is inert).
#[derive(Clone, Copy)]
enum Unknown {
    Position,
    Parameter,
}

/// Minimises the total mean-ratio distortion over the free nodes of a valid mesh, and over the
/// chart parameters of its sliding boundary nodes when a chart is given (each stays on the
/// surface: its position is the chart's point of its parameter).
///
/// Inputs: points #P by 3, tets #T by 4 (every tetrahedron with a moving node positively
/// oriented), free #P flags of the inner nodes that may move, the chart (boundary nodes with a
/// parameter slide; None: the boundary stays), options.
/// Output: the new positions (valid, minimum q1 over the tetrahedra with a moving node not
/// lower than at the start), the iterations taken and the mean distortion before and after.
/// The chart is told every accepted parameter (`moved`), and is left at the final ones.
/// Errors: shapes that do not match, an element with a moving node that is not positive, a
/// chart that does not reproduce a node.
///
/// A trial step that some node cannot take (its chart refuses the parameter, an element of it
/// would flip or fall below the quality floor, a boundary face would turn over) holds those
/// nodes for the rest of the iteration and is tried again, so one node near a constraint does
/// not stall the others.
pub fn smooth_globally(points: &[Point3], tets: &[[u32; 4]], free: &[bool], chart: Option<&dyn BoundaryChart>, opts: &GlobalOptions) -> Result<GlobalOutcome> {
    let n = points.len();
    if free.len() != n {
        return Err(MeccanoError::BadShape { what: "free", expected: format!("{n} flags"), got: format!("{}", free.len()) });
    }
    let submesh = Submeshes::new(n, tets)?;
    let faces = boundary_faces(tets);
    let mut on_boundary = vec![false; n];
    faces.iter().flatten().for_each(|&v| on_boundary[v as usize] = true);
    let diag = bbox_diagonal(points).max(f64::MIN_POSITIVE);
    // Moving nodes and their unknowns, and the sliding nodes' starting parameters.
    let mut nodes: Vec<(u32, Unknown)> = Vec::new();
    let mut u0: Vec<[f64; 2]> = Vec::new();
    for v in 0..n as u32 {
        if submesh.tets(v).is_empty() {
            continue;
        }
        if !on_boundary[v as usize] {
            if free[v as usize] {
                nodes.push((v, Unknown::Position));
            }
        } else if let Some(u) = chart.and_then(|c| c.parameter(v)) {
            let c = chart.expect("a parameter comes from the chart");
            let x = c.point(v, u).ok_or_else(|| MeccanoError::InvalidInput(format!("boundary chart: node {v} has parameter {u:?} outside its own domain")))?;
            if norm(sub(x, points[v as usize])) > 1e-9 * diag {
                return Err(MeccanoError::InvalidInput(format!("boundary chart puts node {v} at {x:?} but the mesh has it at {:?}", points[v as usize])));
            }
            nodes.push((v, Unknown::Parameter));
            u0.push(u);
        }
    }
    let mut moving = vec![false; n];
    nodes.iter().for_each(|&(v, _)| moving[v as usize] = true);
    let active: Vec<u32> = (0..tets.len() as u32).filter(|&t| tets[t as usize].iter().any(|&v| moving[v as usize])).collect();
    let moving_faces: Vec<[u32; 3]> = faces.iter().copied().filter(|f| f.iter().any(|&v| moving[v as usize])).collect();
    let mut pts = points.to_vec();
    let done = |pts: Vec<Point3>, iterations, e0: f64, e1: f64| {
        let m = active.len().max(1) as f64;
        GlobalOutcome { points: pts, iterations, mean_distortion: (e0 / m, e1 / m) }
    };
    if nodes.is_empty() {
        return Ok(done(pts, 0, 0.0, 0.0));
    }
    let corners = |pts: &[Point3], t: u32| tets[t as usize].map(|v| pts[v as usize]);
    let floor = {
        let q: Vec<(f64, bool)> = active.par_iter().map(|&t| tet_q1(&corners(&pts, t))).collect();
        if q.iter().any(|&(_, inv)| inv) {
            return Err(MeccanoError::InvalidInput("global smoothing needs a valid mesh: an element with a moving node is inverted".into()));
        }
        q.iter().map(|&(q, _)| q).fold(f64::INFINITY, f64::min)
    };
    let slot_of_tet: Vec<u32> = {
        let mut s = vec![u32::MAX; tets.len()];
        active.iter().enumerate().for_each(|(i, &t)| s[t as usize] = i as u32);
        s
    };
    // Slot of each moving node in the unknown vector (3 entries per node; a parameter uses 2).
    let slot_of_node: Vec<u32> = {
        let mut s = vec![u32::MAX; n];
        nodes.iter().enumerate().for_each(|(i, &(v, _))| s[v as usize] = i as u32);
        s
    };
    // E and its gradient with respect to every moving node's position (3 per node).
    let evaluate = |pts: &[Point3]| -> Option<(f64, Vec<Point3>)> {
        let per: Vec<Option<(f64, [Point3; 4])>> = active.par_iter().map(|&t| distortion_and_gradient(&corners(pts, t))).collect();
        if per.iter().any(|e| e.is_none()) {
            return None;
        }
        let etas: Vec<f64> = per.iter().map(|e| e.as_ref().map_or(0.0, |e| e.0)).collect();
        let grad: Vec<Point3> = nodes
            .par_iter()
            .map(|&(v, _)| {
                let mut g = [0.0; 3];
                for &t in submesh.tets(v) {
                    let (_, gt) = per[slot_of_tet[t as usize] as usize].as_ref().expect("every element of a moving node is active");
                    let local = tets[t as usize].iter().position(|&w| w == v).expect("the node is a vertex of its element");
                    (0..3).for_each(|k| g[k] += gt[local][k]);
                }
                g
            })
            .collect();
        Some((sum_fixed(&etas), grad))
    };
    // The gradient in the unknowns: the chart's Jacobian carries a sliding node's.
    let unknown_gradient = |gx: &[Point3], u: &[[f64; 2]]| -> Vec<f64> {
        let chart_of = |v: u32, i: usize| chart.and_then(|c| c.jacobian(v, u[i]));
        nodes
            .par_iter()
            .enumerate()
            .flat_map_iter(|(i, &(v, kind))| match kind {
                Unknown::Position => gx[i],
                Unknown::Parameter => match chart_of(v, i) {
                    Some(j) => [dot(j[0], gx[i]), dot(j[1], gx[i]), 0.0],
                    None => [0.0; 3],
                },
            })
            .collect()
    };

    let Some((mut e, gx)) = evaluate(&pts) else {
        return Err(MeccanoError::InvalidInput("global smoothing needs a valid mesh: an element with a moving node is flat or inverted".into()));
    };
    let e0 = e;
    // The sliding nodes' parameters, indexed like `nodes` (unused for inner nodes).
    let mut u: Vec<[f64; 2]> = vec![[0.0; 2]; nodes.len()];
    {
        let mut k = 0;
        for (i, &(_, kind)) in nodes.iter().enumerate() {
            if let Unknown::Parameter = kind {
                u[i] = u0[k];
                k += 1;
            }
        }
    }
    let mut g = unknown_gradient(&gx, &u);
    let mut y_now: Vec<f64> = nodes
        .iter()
        .enumerate()
        .flat_map(|(i, &(v, kind))| match kind {
            Unknown::Position => pts[v as usize],
            Unknown::Parameter => [u[i][0], u[i][1], 0.0],
        })
        .collect();
    let mean_edge = {
        let l: Vec<f64> = nodes.par_iter().map(|&(v, _)| submesh.mean_edge_length(v, &pts)).collect();
        sum_fixed(&l) / nodes.len() as f64
    };
    let mut pairs: VecDeque<(Vec<f64>, Vec<f64>, f64)> = VecDeque::new();
    let mut trial_pts = pts.clone();
    let mut iterations = 0;
    for _ in 0..opts.iterations {
        let mut d = lbfgs_direction(&g, &pairs);
        if pairs.is_empty() {
            let gmax = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if !(gmax > 0.0) {
                break;
            }
            // The first step: a tenth of the mean edge along the steepest descent.
            d.iter_mut().for_each(|v| *v *= 0.1 * mean_edge / gmax);
        }
        let normals: Vec<Point3> = moving_faces.par_iter().map(|f| face_normal(&pts, f)).collect();
        let mut held = vec![false; nodes.len()];
        let mut t = 1.0;
        let mut accepted = None;
        for _ in 0..60 {
            let slope = dot_fixed(&g, &d);
            if !(slope < 0.0) {
                break;
            }
            let yt: Vec<f64> = y_now.par_iter().zip(d.par_iter()).map(|(a, b)| a + t * b).collect();
            // Place every node first: a sliding node's chart reads its neighbours' parameters.
            let ut: Vec<[f64; 2]> = (0..nodes.len()).map(|i| [yt[3 * i], yt[3 * i + 1]]).collect();
            if let Some(c) = chart {
                nodes.iter().enumerate().filter(|(_, (_, k))| matches!(k, Unknown::Parameter)).for_each(|(i, &(v, _))| c.moved(v, ut[i]));
            }
            let placed: Vec<Option<Point3>> = nodes
                .par_iter()
                .enumerate()
                .map(|(i, &(v, kind))| match kind {
                    Unknown::Position => Some([yt[3 * i], yt[3 * i + 1], yt[3 * i + 2]]),
                    Unknown::Parameter => {
                        let c = chart.expect("a parameter comes from the chart");
                        c.point(v, ut[i]).filter(|_| c.accepts(v, ut[i]))
                    }
                })
                .collect();
            let mut refused: Vec<u32> = Vec::new();
            for (i, x) in placed.iter().enumerate() {
                let v = nodes[i].0;
                match x {
                    Some(x) => trial_pts[v as usize] = *x,
                    // The chart's tests read the neighbours too: hold them with the node.
                    None => {
                        refused.push(v);
                        refused.extend(submesh.opposite(v).iter().flatten().copied().filter(|&w| moving[w as usize]));
                    }
                }
            }
            if refused.is_empty() {
                // Elements that flip or fall below the floor, boundary faces that turn over.
                let bad_tets: Vec<u32> = active
                    .par_iter()
                    .filter(|&&t| {
                        let p = corners(&trial_pts, t);
                        orient3d(p[0], p[1], p[2], p[3]) != Ordering::Greater || {
                            let (q, inv) = tet_q1(&p);
                            inv || q < floor
                        }
                    })
                    .copied()
                    .collect();
                let bad_faces: Vec<usize> = (0..moving_faces.len()).into_par_iter().filter(|&k| dot(face_normal(&trial_pts, &moving_faces[k]), normals[k]) <= 0.0).collect();
                refused.extend(bad_tets.iter().flat_map(|&t| tets[t as usize]).filter(|&v| moving[v as usize]));
                refused.extend(bad_faces.iter().flat_map(|&k| moving_faces[k]).filter(|&v| moving[v as usize]));
                if refused.is_empty() {
                    if let Some((et, gxt)) = evaluate(&trial_pts) {
                        if et <= e + 1e-4 * t * slope {
                            accepted = Some((yt, ut, et, gxt));
                            break;
                        }
                    }
                }
            }
            // Hold the refused nodes (their step is dropped) and try again.
            let mut fresh = false;
            for v in refused {
                let i = slot_of_node[v as usize] as usize;
                if !held[i] {
                    held[i] = true;
                    fresh = true;
                    (0..3).for_each(|k| d[3 * i + k] = 0.0);
                }
            }
            if !fresh {
                t *= 0.5;
            }
            // Back to the accepted state before the next trial.
            for (i, &(v, _)) in nodes.iter().enumerate() {
                trial_pts[v as usize] = pts[v as usize];
                if let (Some(c), Unknown::Parameter) = (chart, nodes[i].1) {
                    c.moved(v, u[i]);
                }
            }
            if t < 1e-12 {
                break;
            }
        }
        if std::env::var("GLOBAL_DEBUG").is_ok() {
            eprintln!("  it {iterations}: t {t:e} held {} of {} e {e:.6}", held.iter().filter(|&&h| h).count(), held.len());
        }
        let Some((yt, ut, et, gxt)) = accepted else { break };
        iterations += 1;
        if let Some(c) = chart {
            nodes.iter().enumerate().filter(|(_, (_, k))| matches!(k, Unknown::Parameter)).for_each(|(i, &(v, _))| c.moved(v, ut[i]));
        }
        for &(v, _) in &nodes {
            pts[v as usize] = trial_pts[v as usize];
        }
        u = ut;
        let gt = unknown_gradient(&gxt, &u);
        let s: Vec<f64> = yt.iter().zip(&y_now).map(|(a, b)| a - b).collect();
        let y: Vec<f64> = gt.iter().zip(&g).map(|(a, b)| a - b).collect();
        let sy = dot_fixed(&s, &y);
        if sy > 0.0 {
            pairs.push_back((s, y, 1.0 / sy));
            if pairs.len() > opts.memory.max(1) {
                pairs.pop_front();
            }
        }
        let gain = e - et;
        y_now = yt;
        e = et;
        g = gt;
        if gain <= opts.tolerance * e {
            break;
        }
    }
    Ok(done(pts, iterations, e0, e))
}

/// The L-BFGS direction -H g from the stored pairs (s, y, 1 / s.y), oldest first.
fn lbfgs_direction(g: &[f64], pairs: &VecDeque<(Vec<f64>, Vec<f64>, f64)>) -> Vec<f64> {
    let mut q = g.to_vec();
    let mut alphas = Vec::with_capacity(pairs.len());
    for (s, y, rho) in pairs.iter().rev() {
        let a = rho * dot_fixed(s, &q);
        q.par_iter_mut().zip(y.par_iter()).for_each(|(qi, yi)| *qi -= a * yi);
        alphas.push(a);
    }
    if let Some((s, y, _)) = pairs.back() {
        let gamma = dot_fixed(s, y) / dot_fixed(y, y);
        q.par_iter_mut().for_each(|v| *v *= gamma);
    }
    for ((s, y, rho), a) in pairs.iter().zip(alphas.iter().rev()) {
        let b = rho * dot_fixed(y, &q);
        q.par_iter_mut().zip(s.par_iter()).for_each(|(qi, si)| *qi += (a - b) * si);
    }
    q.par_iter_mut().for_each(|v| *v = -*v);
    q
}

fn face_normal(pts: &[Point3], f: &[u32; 3]) -> Point3 {
    let [a, b, c] = f.map(|i| pts[i as usize]);
    cross(sub(b, a), sub(c, a))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::quality::mesh_quality;
    use crate::sus::tests::kuhn_cube;

    #[test]
    fn gradient_matches_central_differences() {
        let p = [[0.1, -0.2, 0.05], [1.1, 0.1, -0.1], [0.3, 0.9, 0.2], [0.2, 0.4, 1.3]];
        let (_, g) = distortion_and_gradient(&p).unwrap();
        let h = 1e-6;
        for v in 0..4 {
            for k in 0..3 {
                let (mut a, mut b) = (p, p);
                a[v][k] += h;
                b[v][k] -= h;
                let fd = (distortion_and_gradient(&a).unwrap().0 - distortion_and_gradient(&b).unwrap().0) / (2.0 * h);
                assert!((fd - g[v][k]).abs() < 1e-6 * (1.0 + fd.abs()), "vertex {v} axis {k}: {fd} vs {}", g[v][k]);
            }
        }
    }

    /// A Kuhn cube whose inner nodes are pushed about: the global step raises the mean quality,
    /// keeps every element positive and the minimum no lower, and leaves the boundary alone.
    #[test]
    fn raises_mean_quality_keeps_validity_and_minimum() {
        let (mut pts, tets) = kuhn_cube(6);
        let inner: Vec<bool> = pts.iter().map(|p| p.iter().all(|c| c.abs() < 1.0 - 1e-12)).collect();
        for (i, p) in pts.iter_mut().enumerate() {
            if inner[i] {
                let w = (i as f64 * 0.7).sin() * 0.04;
                *p = [p[0] + w, p[1] - 0.5 * w, p[2] + 0.3 * w];
            }
        }
        let (q0, inv0) = mesh_quality(&pts, &tets);
        assert!(!inv0.iter().any(|&b| b));
        let out = smooth_globally(&pts, &tets, &inner, None, &GlobalOptions::default()).unwrap();
        let (q1, inv1) = mesh_quality(&out.points, &tets);
        assert!(!inv1.iter().any(|&b| b));
        let mean = |q: &[crate::geometry::quality::TetQuality]| q.iter().map(|q| q.q1).sum::<f64>() / q.len() as f64;
        let min = |q: &[crate::geometry::quality::TetQuality]| q.iter().map(|q| q.q1).fold(1.0, f64::min);
        assert!(mean(&q1) > mean(&q0) + 1e-3, "{} -> {}", mean(&q0), mean(&q1));
        assert!(min(&q1) >= min(&q0));
        for i in 0..pts.len() {
            if !inner[i] {
                assert_eq!(out.points[i], pts[i]);
            }
        }
        assert!(out.iterations > 0 && out.mean_distortion.1 < out.mean_distortion.0);
    }

    /// Boundary nodes sliding on an ellipsoid through the chart: they stay on it, the mesh stays
    /// valid with its minimum no lower, the mean rises, and one thread or two give the same bits.
    #[test]
    fn sliding_nodes_stay_on_the_surface_and_results_do_not_depend_on_threads() {
        use crate::sus::chart::RadialCubeChart;
        use crate::sus::sweep::{untangle_and_smooth, BoundaryMode, SusOptions};
        let a = [1.6, 1.0, 0.6];
        let (pts, tets, cube) = crate::sus::tests::tangled_ellipsoid(6, a);
        let valid = untangle_and_smooth(&pts, &tets, &[], BoundaryMode::Fixed, &SusOptions::default()).unwrap();
        assert!(valid.valid());
        let chart = RadialCubeChart::new(&cube, a, 1e-12);
        let inner: Vec<bool> = cube.iter().map(|c| c.iter().all(|x| x.abs() < 1.0 - 1e-12)).collect();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| smooth_globally(&valid.points, &tets, &inner, Some(&chart), &GlobalOptions::default()).unwrap())
        };
        let (one, two) = (run(1), run(2));
        let bits = |p: &[Point3]| p.iter().flat_map(|x| x.map(f64::to_bits)).collect::<Vec<_>>();
        assert_eq!(bits(&one.points), bits(&two.points));
        let (q0, _) = mesh_quality(&valid.points, &tets);
        let (q1, inv) = mesh_quality(&one.points, &tets);
        assert!(!inv.iter().any(|&b| b));
        let mean = |q: &[crate::geometry::quality::TetQuality]| q.iter().map(|q| q.q1).sum::<f64>() / q.len() as f64;
        let min = |q: &[crate::geometry::quality::TetQuality]| q.iter().map(|q| q.q1).fold(1.0, f64::min);
        assert!(mean(&q1) > mean(&q0) + 1e-3, "{} -> {}", mean(&q0), mean(&q1));
        assert!(min(&q1) >= min(&q0));
        let mut slid = 0;
        for i in 0..cube.len() {
            if !inner[i] {
                assert!(chart.on_surface(one.points[i], 1e-12), "node {i} left the ellipsoid");
                slid += (one.points[i] != valid.points[i]) as usize;
            }
        }
        assert!(slid > 0, "no boundary node slid");
    }
}
