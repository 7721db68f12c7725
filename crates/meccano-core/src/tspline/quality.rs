//! The quality optimisation: control points that raise the scaled Jacobian of the poor elements
//! while the fit at the mesh nodes stays within its tolerance.
//!
//! The spline is linear in its control points, S(x) = sum_a P_a R_a(x), so at a fixed point the
//! Jacobian columns c_d = sum_a P_a dR_a/dx_d are linear in P and the scaled Jacobian
//! SJ = det[c_0 c_1 c_2] / (|c_0| |c_1| |c_2|) has the gradient
//!   dSJ/dc_d = (c_{d+1} x c_{d+2}) / (|c_0| |c_1| |c_2|) - SJ c_d / |c_d|^2.
//! The objective is the mean squared node error (relative to the solid's diagonal, with a
//! smooth penalty on the excess over 0.8 of the max tolerance) plus mu times the mean over the
//! elements of the squared shortfalls max(0, target - SJ(centre))^2 and
//! max(0, floor - SJ(worst Gauss point))^2. Each Gauss-Newton step linearises the shortfalls and
//! solves the stacked rows (node errors, shortfalls, a Levenberg-Marquardt damping) for the step
//! of the control points of the short elements' functions by LSMR, then halves the step until
//! the objective falls. The Bezier weights do not depend on the control points, so a trial
//! step's Bezier points are Q + alpha dQ, dQ extracted once per step from the moved functions
//! only. mu doubles while the node errors are within the tolerance and halves when they leave
//! it; the best state that is within the tolerance and has no element with det J <= 0 at a
//! Gauss point is kept (ranked by the elements below `target`'s bound, then by the node error).

use super::bezier::{bernstein, bernstein_d, bezier_cell, extraction_sum, BezierCell, Element};
use super::fit::{lsmr_solve, max_and_rms, node_residuals, RowStack, Rows};
use super::jacobian::{cell_jacobian, det_and_scaled, gauss_point, CellJacobian, GAUSS4};
use super::TSpline;
use crate::error::Result;
use crate::geometry::{cross, dot, norm, Point3};
use rayon::prelude::*;

/// What the optimisation aims at.
#[derive(Clone, Debug)]
pub struct Quality {
    /// The centre scaled Jacobian each element is pushed up to.
    pub target: f64,
    /// The bound whose elements are counted (those with centre SJ below it).
    pub bound: f64,
    /// The smallest Gauss-point scaled Jacobian each element is pushed up to (keeps det J > 0).
    pub floor: f64,
    /// Node errors allowed, max and RMS, as fractions of the solid's diagonal.
    pub fit_tolerance: (f64, f64),
    /// Gauss-Newton steps at most.
    pub iterations: usize,
}

/// The optimisation's result.
#[derive(Clone, Debug, Default)]
pub struct QualityReport {
    pub steps: usize,
    pub below_before: usize,
    pub below_after: usize,
    /// Functions whose control point moved.
    pub moved: usize,
    /// The penalty weight at the state kept (the last one's when no state was within the tolerance).
    pub mu: f64,
}

/// dR_a/ds (local coordinates of the element) at s, for the element's functions in order.
fn basis_gradients(el: &Element, s: [f64; 3]) -> Vec<[f64; 3]> {
    let b = s.map(bernstein);
    let db = s.map(bernstein_d);
    let dot4 = |c: &[f64; 4], v: &[f64; 4]| c[0] * v[0] + c[1] * v[1] + c[2] * v[2] + c[3] * v[3];
    let mut vals = Vec::with_capacity(el.funcs.len());
    let mut w = 0.0;
    let mut dw = [0.0; 3];
    for r in &el.rows {
        let f = [0, 1, 2].map(|d| dot4(&r[d], &b[d]));
        let g = [0, 1, 2].map(|d| dot4(&r[d], &db[d]));
        let bv = f[0] * f[1] * f[2];
        let dbv = [g[0] * f[1] * f[2], f[0] * g[1] * f[2], f[0] * f[1] * g[2]];
        w += bv;
        for d in 0..3 {
            dw[d] += dbv[d];
        }
        vals.push((bv, dbv));
    }
    vals.into_iter().map(|(bv, dbv)| [0, 1, 2].map(|d| (dbv[d] - bv / w * dw[d]) / w)).collect()
}

/// The scaled Jacobian at s and its gradient with respect to each of the element's functions'
/// control points (in the element's order).
pub fn sj_gradient(el: &Element, control: &[Point3], s: [f64; 3]) -> (f64, Vec<Point3>) {
    let g = basis_gradients(el, s);
    let mut c = [[0.0; 3]; 3];
    for (r, &a) in el.funcs.iter().enumerate() {
        let p = control[a as usize];
        for d in 0..3 {
            for i in 0..3 {
                c[d][i] += g[r][d] * p[i];
            }
        }
    }
    let len = [norm(c[0]), norm(c[1]), norm(c[2])];
    let n = len[0] * len[1] * len[2];
    if !(n > 0.0) {
        return (0.0, vec![[0.0; 3]; el.funcs.len()]);
    }
    let det = dot(c[0], cross(c[1], c[2]));
    let sj = det / n;
    let dd = [cross(c[1], c[2]), cross(c[2], c[0]), cross(c[0], c[1])];
    let gd: [Point3; 3] = std::array::from_fn(|d| std::array::from_fn(|i| dd[d][i] / n - sj * c[d][i] / (len[d] * len[d])));
    let grad = g.iter().map(|gr| std::array::from_fn(|i| gd[0][i] * gr[0] + gd[1][i] * gr[1] + gd[2][i] * gr[2])).collect();
    (sj, grad)
}

/// The Gauss points (local coordinates) of a cell whose scaled Jacobian is below `floor`.
fn gauss_points_below(c: &BezierCell, floor: f64) -> Vec<[f64; 3]> {
    let d = c.grid_derivatives(&GAUSS4);
    (0..64).filter(|&k| det_and_scaled(&d[k]).1 < floor).map(gauss_point).collect()
}

/// The union of the lists `of[a]` (indices below `n`) over the functions `funcs`, ascending (a
/// mask, not a sort of the ~1M entries).
fn union_of(funcs: &[u32], of: &[Vec<u32>], n: usize) -> Vec<u32> {
    let mut mark = vec![false; n];
    for &a in funcs {
        for &i in &of[a as usize] {
            mark[i as usize] = true;
        }
    }
    (0..n as u32).filter(|&i| mark[i as usize]).collect()
}

/// Max and RMS of the node errors, relative to the diagonal.
fn fit_errors(res: &[Point3], diagonal: f64) -> (f64, f64) {
    let (max, rms) = max_and_rms(res);
    (max / diagonal, rms / diagonal)
}

/// The objective at a state: mean squared relative node error, plus `BOOST` times the squared
/// excess of each node's error over 0.8 of the max tolerance (a soft bound on the max, smooth
/// so that a step is not rejected for a node crossing it), plus mu times the mean squared
/// shortfalls.
fn objective(res: &[Point3], jac: &[CellJacobian], q: &Quality, diagonal: f64, mu: f64) -> f64 {
    let soft = SOFT_MAX * q.fit_tolerance.0 * diagonal;
    let fit: f64 = res.iter().map(|r| dot(*r, *r) + BOOST * (norm(*r) - soft).max(0.0).powi(2)).sum::<f64>() / (res.len().max(1) as f64 * diagonal * diagonal);
    let short: f64 = jac.iter().map(|j| (q.target - j.sj_centre).max(0.0).powi(2) + if j.det_min > 0.0 { GAUSS_WEIGHT } else { NEGATIVE_WEIGHT } * (q.floor - j.sj_min).max(0.0).powi(2)).sum::<f64>() / jac.len().max(1) as f64;
    fit + mu * short
}

/// The soft bound on a node's error, as a fraction of the max tolerance, and the weight of the
/// excess over it.
const SOFT_MAX: f64 = 0.8;
const BOOST: f64 = 100.0;
/// Weight of the Gauss-point shortfall against the centre's (det J > 0 matters most).
const GAUSS_WEIGHT: f64 = 10.0;
/// And that of an inverted element's Gauss points.
const NEGATIVE_WEIGHT: f64 = 100.0;
/// The Levenberg-Marquardt damping of the step, against a node row's weight: the first, the
/// least (a full step divides it by 10) and the most (a rejected step multiplies it by 10; past
/// this the optimisation stops).
const DAMPING: f64 = 1e-1;
const DAMPING_MIN: f64 = 1e-3;
const DAMPING_MAX: f64 = 1e2;
/// LSMR's tolerance and cap per step (a Gauss-Newton step need not be solved exactly; on the
/// bunny 30 iterations make the same progress per step as 100, measured).
const LSMR_TOL: f64 = 1e-2;
const LSMR_ITERS: usize = 30;
/// The first penalty weight (the mean squared shortfall is ~1e-3 on a poor spline, the node
/// error's square ~1e-6 at the tolerance). Starting at 1e-2 rather than 1e-4 halves the steps
/// the bunny needs (the fit is then brought back within the tolerance by the schedule).
const MU0: f64 = 1e-2;

/// Optimises `ts.control` (see the module doc); `cells` and `jac` follow. `node_rows` are the
/// collocation rows at the mesh nodes, `nodes_x` their physical positions.
#[allow(clippy::too_many_arguments)]
pub fn optimise_quality(ts: &mut TSpline, elements: &[Element], cells: &mut Vec<BezierCell>, jac: &mut Vec<CellJacobian>, node_rows: &Rows, nodes_x: &[Point3], diagonal: f64, q: &Quality) -> Result<QualityReport> {
    let ne = elements.len();
    let count_below = |j: &[CellJacobian]| j.iter().filter(|c| c.sj_centre < q.bound).count();
    let feasible = |j: &[CellJacobian], res: &[Point3]| {
        let (m, r) = fit_errors(res, diagonal);
        m <= q.fit_tolerance.0 && r <= q.fit_tolerance.1 && j.iter().all(|c| c.det_min > 0.0)
    };
    let mut elems_of: Vec<Vec<u32>> = vec![Vec::new(); ts.anchors.len()];
    for (e, el) in elements.iter().enumerate() {
        for &a in &el.funcs {
            elems_of[a as usize].push(e as u32);
        }
    }
    let mut nodes_of: Vec<Vec<u32>> = vec![Vec::new(); ts.anchors.len()];
    for (n, r) in node_rows.iter().enumerate() {
        for &(a, _) in r {
            nodes_of[a as usize].push(n as u32);
        }
    }
    let mut report = QualityReport { below_before: count_below(jac), ..Default::default() };
    let start = ts.control.clone();
    let mut res = node_residuals(node_rows, &ts.control, nodes_x);
    // The best state within the tolerance: (elements below the bound, RMS error, state).
    let rank = |j: &[CellJacobian], res: &[Point3]| (count_below(j), fit_errors(res, diagonal).1);
    let mut best: Option<((usize, f64), Vec<Point3>, f64)> =
        feasible(jac, &res).then(|| (rank(jac, &res), ts.control.clone(), 0.0));
    // The last accepted step length, and whether it was the line search's first trial.
    let mut last_alpha = 1.0f64;
    let mut first_try = true;
    let mut mu = MU0;
    let mut damping = DAMPING;
    // Each step's change of the touched elements' Bezier points (the buffer kept across steps).
    let mut deltas: Vec<[Point3; 64]> = Vec::new();
    // Elements whose control points moved in some step.
    let mut dirty = vec![false; ne];
    let nn = nodes_x.len().max(1) as f64;
    let soft = SOFT_MAX * q.fit_tolerance.0 * diagonal;
    for _ in 0..q.iterations {
        // The short elements and the Gauss points to lift.
        let short: Vec<(u32, [f64; 3], f64, f64)> = (0..ne)
            .into_par_iter()
            .flat_map_iter(|e| {
                let j = jac[e];
                let mut v = Vec::new();
                if j.sj_centre < q.target {
                    v.push((e as u32, [0.5; 3], q.target, 1.0));
                }
                if !(j.det_min > 0.0) {
                    // An inverted element: every Gauss point below the floor, and heavier.
                    v.extend(gauss_points_below(&cells[e], q.floor).into_iter().map(|s| (e as u32, s, q.floor, NEGATIVE_WEIGHT)));
                } else if j.sj_min < q.floor {
                    v.push((e as u32, gauss_point(j.worst_gauss as usize), q.floor, GAUSS_WEIGHT));
                }
                v.into_iter()
            })
            .collect();
        if short.is_empty() && fit_errors(&res, diagonal).0 <= SOFT_MAX * q.fit_tolerance.0 {
            break;
        }
        let grads: Vec<(f64, Vec<Point3>)> = short.par_iter().map(|&(e, s, _, _)| sj_gradient(&elements[e as usize], &ts.control, s)).collect();
        // Unknowns: the coordinates of the short elements' functions, and of the functions of
        // the nodes whose error is over the soft bound, which the steps must lower (column of
        // function a: col_of[a], u32::MAX if none).
        let mut col_of = vec![u32::MAX; ts.anchors.len()];
        let mut funcs: Vec<u32> = Vec::new();
        let mut add = |a: u32, funcs: &mut Vec<u32>| {
            if col_of[a as usize] == u32::MAX {
                col_of[a as usize] = funcs.len() as u32;
                funcs.push(a);
            }
        };
        for &(e, ..) in &short {
            for &a in &elements[e as usize].funcs {
                add(a, &mut funcs);
            }
        }
        for (n, e) in res.iter().enumerate() {
            if norm(*e) > soft {
                for &(a, _) in &node_rows[n] {
                    add(a, &mut funcs);
                }
            }
        }
        let col = |a: u32| Some(col_of[a as usize] as usize).filter(|&c| c != u32::MAX as usize);
        let nu = 3 * funcs.len();
        let mut sys = RowStack::with_capacity(short.len() + 4 * nodes_of.len() + nu, 64 * (short.len() + 3 * nodes_of.len()) + nu);
        let ws = (mu / ne as f64).sqrt();
        for (&(e, _, goal, weight), (sj, g)) in short.iter().zip(&grads) {
            let w = ws * weight.sqrt();
            for (k, &a) in elements[e as usize].funcs.iter().enumerate() {
                let c = col_of[a as usize] as usize;
                for i in 0..3 {
                    // Unknowns in units of the diagonal.
                    sys.entry(3 * c + i, w * g[k][i] * diagonal);
                }
            }
            sys.end_row(w * (goal - sj));
        }
        // Node rows of the nodes in the unknowns' supports: the error, and the excess over the
        // soft bound along the error's direction.
        let nodes = union_of(&funcs, &nodes_of, nodes_x.len());
        for &n in &nodes {
            let e = res[n as usize];
            let len = norm(e);
            if len > soft {
                let w = (BOOST / nn).sqrt();
                for &(a, v) in &node_rows[n as usize] {
                    if let Some(c) = col(a) {
                        for i in 0..3 {
                            sys.entry(3 * c + i, w * v * e[i] / len);
                        }
                    }
                }
                sys.end_row(-w * (len - soft) / diagonal);
            }
            let w = (1.0 / nn).sqrt();
            for i in 0..3 {
                for &(a, v) in &node_rows[n as usize] {
                    if let Some(c) = col(a) {
                        sys.entry(3 * c + i, w * v);
                    }
                }
                sys.end_row(-w * e[i] / diagonal);
            }
        }
        let wd = (damping / nn).sqrt();
        for u in 0..nu {
            sys.entry(u, wd);
            sys.end_row(0.0);
        }
        let step = lsmr_solve(sys, nu, LSMR_TOL, LSMR_ITERS)?;
        // The elements whose control points the step moves.
        let touched = union_of(&funcs, &elems_of, ne);
        for &e in &touched {
            dirty[e as usize] = true;
        }
        // The step's change of each touched element's Bezier points: the weights do not depend
        // on the control points, so the points are linear in them and a trial at alpha is
        // Q + alpha dQ (no extraction per trial).
        deltas.clear();
        deltas.par_extend(touched.par_iter().map(|&e| {
                let hp = extraction_sum(&elements[e as usize], |a| {
                    col(a).map(|c| [diagonal * step[3 * c], diagonal * step[3 * c + 1], diagonal * step[3 * c + 2], 0.0])
                });
                let w = &cells[e as usize].weights;
                std::array::from_fn(|k| [hp[k][0] / w[k], hp[k][1] / w[k], hp[k][2] / w[k]])
            }));
        let moved_cell = |e: u32, dq: &[Point3; 64], alpha: f64| -> BezierCell {
            let mut c = cells[e as usize].clone();
            for k in 0..64 {
                for i in 0..3 {
                    c.points[k][i] += alpha * dq[k][i];
                }
            }
            c
        };
        // Line search on the objective, from the last accepted step (twice it when that was
        // accepted at once).
        let f0 = objective(&res, jac, q, diagonal, mu);
        let fit_before = fit_errors(&res, diagonal);
        let base = ts.control.clone();
        let a0 = if first_try { (2.0 * last_alpha).min(1.0) } else { last_alpha };
        let mut accepted = None;
        for alpha in [a0, 0.5 * a0, 0.25 * a0, 0.125 * a0] {
            let mut trial = base.clone();
            for (c, &a) in funcs.iter().enumerate() {
                for i in 0..3 {
                    trial[a as usize][i] += alpha * diagonal * step[3 * c + i];
                }
            }
            let updated: Vec<CellJacobian> = touched.par_iter().zip(&deltas).map(|(&e, dq)| cell_jacobian(&moved_cell(e, dq, alpha))).collect();
            let mut tjac = jac.clone();
            for (&e, j) in touched.iter().zip(&updated) {
                tjac[e as usize] = *j;
            }
            let tres = node_residuals(node_rows, &trial, nodes_x);
            if objective(&tres, &tjac, q, diagonal, mu) < f0 {
                ts.control = trial;
                *jac = tjac;
                res = tres;
                accepted = Some(alpha);
                first_try = alpha == a0;
                break;
            }
        }
        if let Some(alpha) = accepted {
            for (&e, dq) in touched.iter().zip(&deltas) {
                let c = &mut cells[e as usize];
                for k in 0..64 {
                    for i in 0..3 {
                        c.points[k][i] += alpha * dq[k][i];
                    }
                }
            }
            last_alpha = alpha;
        }
        report.steps += 1;
        let (m, r) = fit_errors(&res, diagonal);
        if feasible(jac, &res) {
            let k = rank(jac, &res);
            if best.as_ref().is_none_or(|(b, ..)| k < *b) {
                best = Some((k, ts.control.clone(), mu));
            }
        }
        match accepted {
            None => {
                // A shorter step next time.
                damping *= 10.0;
                if damping > DAMPING_MAX {
                    break;
                }
            }
            Some(alpha) if alpha == 1.0 => damping = (damping / 10.0).max(DAMPING_MIN),
            _ => {}
        }
        // mu doubles while the fit is within 0.9 of the tolerance, halves when the fit is out
        // of the tolerance and worsened (held while a step brings it back).
        if accepted.is_some() {
            if m <= 0.9 * q.fit_tolerance.0 && r <= 0.9 * q.fit_tolerance.1 {
                mu *= 2.0;
            } else if (m > q.fit_tolerance.0 || r > q.fit_tolerance.1) && (m > fit_before.0 || r > fit_before.1) {
                mu *= 0.5;
            }
        }
    }
    // The best state within the tolerance, else the last (its inverted elements go to the repair).
    report.mu = mu;
    if let Some((_, control, m)) = best {
        ts.control = control;
        report.mu = m;
    }
    // The cells and Jacobians of the state kept, from its control points (the steps' updates
    // Q + alpha dQ agree with them to rounding).
    let dirty: Vec<u32> = (0..ne as u32).filter(|&e| dirty[e as usize]).collect();
    let fresh: Vec<(BezierCell, CellJacobian)> = dirty
        .par_iter()
        .map(|&e| {
            let c = bezier_cell(&elements[e as usize], &ts.control);
            let j = cell_jacobian(&c);
            (c, j)
        })
        .collect();
    for (&e, (c, j)) in dirty.iter().zip(fresh) {
        cells[e as usize] = c;
        jac[e as usize] = j;
    }
    report.moved = (0..ts.control.len()).filter(|&a| ts.control[a] != start[a]).count();
    report.below_after = count_below(jac);
    Ok(report)
}
