//! The T-spline of a meccano mesh, end to end, with the paper's repair: build the T-mesh and
//! basis, interpolate, extract, check the Jacobian at every element's Gauss points; refine the
//! leaves holding an element with a non-positive (or, optionally, poor) Jacobian, re-balance and
//! fit again (Escobar et al. 2011); where refinement stops helping, replace the control points
//! of the functions on the still-negative elements by the quasi-interpolant P_a = phi(g_a)
//! (g_a the function's Greville point; Schoenberg's variation-diminishing approximation, which
//! follows the one-to-one map without the interpolant's overshoot), widening the set to the
//! neighbouring functions while elements stay negative. With the least-squares fit the other
//! control points are then fitted again around them, and the smallest step from the fitted
//! towards the repaired control points that leaves no element negative is kept. What is still
//! negative goes to a pattern search on the free control points. The faired fit (least squares
//! plus the control net's fairing energy, [`super::fairing`]) chooses its weight by a search
//! against the node-error tolerance and keeps it through the refinement rounds and the re-fit.

use super::bezier::{bezier_cell, BezierCell, Element};
use super::quality::{optimise_quality, Quality, QualityReport};
use super::jacobian::{all_cell_jacobians, cell_jacobian, CellJacobian};
use super::tmesh::{Side, TMesh, GRID, MAX_LEVEL};
use super::volume_map::VolumeMap;
use super::{phi_at_interpolation_points, MeccanoVolume, TSpline};
use crate::error::Result;
use crate::geometry::{bbox_diagonal, sub, Point3};
use rayon::prelude::*;
use std::collections::HashSet;
use std::time::Instant;

#[derive(Clone, Debug)]
pub struct Options {
    /// Refinement rounds at most (0: no refinement).
    pub max_rounds: usize,
    /// Leaves holding an element whose centre scaled Jacobian is below this are refined too
    /// (0: only non-positive Jacobians at the Gauss points).
    pub repair_below: f64,
    /// Rounds of each control-point optimisation (quasi-interpolation, then pattern-search
    /// sweeps) at most after refinement (0: none).
    pub optimise_rounds: usize,
    /// Refine and optimise at all.
    pub repair: bool,
    /// How the control points are found.
    pub fit: Fit,
    /// Leaves around a mesh node whose fit error exceeds this fraction of the solid's
    /// bounding-box diagonal are refined too, in the same rounds (0: off).
    pub refine_fit: f64,
    /// The faired fit's weight lambda of the fairing energy (0: the largest that keeps the
    /// node errors within `fit_tolerance`, found by a search).
    pub fairing: f64,
    /// The faired fit's bounds on the node error, max and RMS, as fractions of the solid's
    /// bounding-box diagonal.
    pub fit_tolerance: (f64, f64),
    /// The quality optimisation's centre scaled Jacobian target ([`super::quality`]; 0: off;
    /// default [`QUALITY_TARGET`]).
    pub quality_target: f64,
    /// Its Gauss-Newton steps at most.
    pub quality_steps: usize,
}

/// The quality optimisation's default centre scaled Jacobian target and steps: on the bunny's
/// meccano mesh 14 steps bring the elements below 0.5 from 7.35 % to 2.36 % with the fit within
/// its tolerance (docs/parts/tspline.md).
pub const QUALITY_TARGET: f64 = 0.55;
pub const QUALITY_STEPS: usize = 14;

/// The fit of the control points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fit {
    /// Interpolate phi at the interpolation points (the paper).
    Interpolate,
    /// Least squares over the interpolation points and the mesh nodes.
    LeastSquares,
    /// Least squares over the mesh nodes plus lambda times the control net's fairing energy.
    Faired,
}

impl Default for Options {
    fn default() -> Options {
        // With the quality optimisation no refinement round: it lifts the negative elements
        // itself, and a round before it was measured worse on the bunny (5.88 % below 0.5 and
        // the fit lost, against 2.39 %).
        Options { max_rounds: 0, repair_below: 0.0, optimise_rounds: 10, repair: true, fit: Fit::Interpolate, refine_fit: 0.0, fairing: 0.0, fit_tolerance: (0.01, 0.001), quality_target: QUALITY_TARGET, quality_steps: QUALITY_STEPS }
    }
}

/// |S(u_n) - x_n| at every mesh node.
fn node_errors(ts: &TSpline, vol: &MeccanoVolume) -> Vec<f64> {
    vol.unit
        .par_iter()
        .zip(vol.physical.par_iter())
        .map(|(&u, &x)| {
            let d = sub(ts.evaluate(u), x);
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        })
        .collect()
}

/// One fit of the repair loop.
#[derive(Clone, Debug)]
pub struct Round {
    pub leaves: usize,
    pub elements: usize,
    pub functions: usize,
    /// Elements with det J <= 0 at some Gauss point.
    pub negative: usize,
    pub min_scaled_jacobian: f64,
    pub seconds: f64,
}

pub struct Outcome {
    pub spline: TSpline,
    pub elements: Vec<Element>,
    pub cells: Vec<BezierCell>,
    pub jacobians: Vec<CellJacobian>,
    pub rounds: Vec<Round>,
    /// Elements negative before any repair, after refinement, and at the end.
    pub negative_before: usize,
    pub negative_after_refinement: usize,
    pub negative_after: usize,
    /// Functions whose control points the optimisation replaced.
    pub optimised_functions: usize,
    pub residual: f64,
    /// The faired fit's lambda (0 for the other fits).
    pub fairing: f64,
    /// |S(x_n) - phi(x_n)| at each mesh node.
    pub node_errors: Vec<f64>,
    pub diagonal: f64,
    /// The quality optimisation's result (None: not run).
    pub quality: Option<QualityReport>,
    /// Stage times in seconds: tmesh, basis, fit, extraction, jacobian, optimise, node_errors, quality.
    pub times: Vec<(&'static str, f64)>,
}

/// The quality optimisation counts the elements whose centre scaled Jacobian is below this
/// (the measure) and lifts every Gauss point to at least `QUALITY_FLOOR`.
const QUALITY_BOUND: f64 = 0.5;
const QUALITY_FLOOR: f64 = 0.05;

fn negatives(j: &[CellJacobian]) -> usize {
    j.iter().filter(|c| !(c.det_min > 0.0)).count()
}

/// Elements whose smallest Gauss-point scaled Jacobian is below this take part in a move's
/// objective; the others are re-checked only once a move is made.
const CRITICAL_SJ: f64 = 0.25;

/// Pattern search on the control points around the elements that are still negative: each free control
/// point (its function's Greville point off the cube's boundary, so the spline's boundary
/// surface stays) moves by +-step along each axis when that raises the smallest Gauss-point
/// scaled Jacobian of the critical elements of its function; steps halve when no move helps.
/// Returns the functions moved.
fn pattern_search(ts: &mut TSpline, elements: &[Element], cells: &mut [BezierCell], jac: &mut [CellJacobian], elems_of: &[Vec<u32>], sweeps: usize) -> HashSet<u32> {
    let free_fn: Vec<bool> = (0..ts.anchors.len()).map(|a| ts.greville(a).iter().all(|&g| g > 0.0 && g < 1.0)).collect();
    let free = |a: u32| free_fn[a as usize];
    let mut step: std::collections::HashMap<u32, f64> = std::collections::HashMap::new();
    let mut moved = HashSet::new();
    // A control point's move changes the element's Bezier points by C_ak delta / w_k.
    let shifted = |e: u32, a: u32, delta: Point3, cells: &[BezierCell]| -> BezierCell {
        let el = &elements[e as usize];
        let r = el.funcs.iter().position(|&f| f == a).expect("the function is on the element");
        let row = el.operator_row(r);
        let mut c = cells[e as usize].clone();
        for k in 0..64 {
            let f = row[k] / c.weights[k];
            for d in 0..3 {
                c.points[k][d] += f * delta[d];
            }
        }
        c
    };
    for _ in 0..sweeps {
        let neg: Vec<usize> = (0..elements.len()).filter(|&e| !(jac[e].det_min > 0.0)).collect();
        if neg.is_empty() {
            break;
        }
        let mut cand: Vec<u32> = neg.iter().flat_map(|&e| elements[e].funcs.iter().copied()).filter(|&a| free(a)).collect();
        cand.sort_unstable();
        cand.dedup();
        for a in cand {
            let crit: Vec<u32> = elems_of[a as usize].iter().copied().filter(|&e| jac[e as usize].sj_min < CRITICAL_SJ).collect();
            if crit.is_empty() {
                continue;
            }
            let base = crit.iter().map(|&e| jac[e as usize].sj_min).fold(f64::INFINITY, f64::min);
            let h = *step.entry(a).or_insert_with(|| {
                let c = &cells[crit[0] as usize];
                0.1 * crate::geometry::norm(sub(c.points[63], c.points[0]))
            });
            let mut best: Option<(f64, Point3)> = None;
            for d in 0..3 {
                for sgn in [-1.0, 1.0] {
                    let mut delta = [0.0; 3];
                    delta[d] = sgn * h;
                    let worst = crit
                        .par_iter()
                        .map(|&e| cell_jacobian(&shifted(e, a, delta, cells)).sj_min)
                        .reduce(|| f64::INFINITY, f64::min);
                    if worst > base && best.is_none_or(|b| worst > b.0) {
                        best = Some((worst, delta));
                    }
                }
            }
            match best {
                Some((_, delta)) => {
                    let updated: Vec<(u32, BezierCell)> = elems_of[a as usize].par_iter().map(|&e| (e, shifted(e, a, delta, cells))).collect();
                    for (e, c) in updated {
                        jac[e as usize] = cell_jacobian(&c);
                        cells[e as usize] = c;
                    }
                    for d in 0..3 {
                        ts.control[a as usize][d] += delta[d];
                    }
                    moved.insert(a);
                }
                None => {
                    step.insert(a, 0.5 * h);
                }
            }
        }
    }
    moved
}

/// Steps tried from the fitted towards the repaired control points (the last is all the way).
const BLEND_STEPS: [f64; 5] = [0.125, 0.25, 0.5, 0.75, 1.0];

/// The quasi-interpolant P_a = phi(g_a) on the functions of the negative elements, widened to
/// their neighbours while elements stay negative (at most `rounds` rounds); `set` gathers the
/// functions replaced, `cells` and `jac` follow.
#[allow(clippy::too_many_arguments)]
fn quasi_interpolate(ts: &mut TSpline, map: &VolumeMap, elements: &[Element], cells: &mut [BezierCell], jac: &mut [CellJacobian], elems_of: &[Vec<u32>], set: &mut HashSet<u32>, rounds: usize) {
    for _ in 0..rounds {
        let neg: Vec<usize> = (0..elements.len()).filter(|&e| !(jac[e].det_min > 0.0)).collect();
        if neg.is_empty() {
            break;
        }
        // The functions of the negative elements, and on later rounds their neighbours.
        let grow = !set.is_empty();
        let mut add: HashSet<u32> = HashSet::new();
        for &e in &neg {
            for &a in &elements[e].funcs {
                if grow && set.contains(&a) {
                    for &e2 in &elems_of[a as usize] {
                        add.extend(elements[e2 as usize].funcs.iter().copied());
                    }
                } else {
                    add.insert(a);
                }
            }
        }
        set.extend(add.iter().copied());
        let list: Vec<u32> = add.into_iter().collect();
        let pts: Vec<Point3> = list.iter().map(|&a| ts.greville(a as usize)).collect();
        for (a, y) in list.iter().zip(map.map_all(&pts)) {
            if let Some(y) = y {
                ts.control[*a as usize] = y;
            }
        }
        let touched: HashSet<u32> = list.iter().flat_map(|&a| elems_of[a as usize].iter().copied()).collect();
        let touched: Vec<u32> = touched.into_iter().collect();
        let updated = recompute(&elements, &ts.control, &touched);
        for (e, c, j) in updated {
            cells[e as usize] = c;
            jac[e as usize] = j;
        }
    }
}

/// The Bezier cells and Jacobians of the elements `touched` for control points `control`.
fn recompute(elements: &[Element], control: &[Point3], touched: &[u32]) -> Vec<(u32, BezierCell, CellJacobian)> {
    touched
        .par_iter()
        .map(|&e| {
            let c = bezier_cell(&elements[e as usize], control);
            let j = cell_jacobian(&c);
            (e, c, j)
        })
        .collect()
}

/// Row weights of the faired fit's two data sets, the mesh nodes and the interpolation points:
/// 1 / sqrt(rows in the set), so that each set enters as its mean squared error and the
/// objective does not depend on the mesh's size. (Weighing each row by its share of the
/// parametric volume instead, so that the fairing smooths at one scale everywhere, was measured
/// worse: on nefertiti, at the same node error, 3-4x the negative elements.)
fn faired_weights(ts: &TSpline, vol: &MeccanoVolume) -> (Vec<f64>, Vec<f64>) {
    let w = |n: usize| vec![(1.0 / n.max(1) as f64).sqrt(); n];
    (w(vol.unit.len()), w(ts.anchors.len()))
}

/// LSMR tolerance of the faired fit.
/// (1e-3 of the normal-equations residual: on nefertiti the node errors and the scaled
/// Jacobians agree with a 1e-6 solve to 3 digits, in half the time; measured.)
const FAIRED_TOL: f64 = 1e-3;

/// The faired fit from the current control points (the interpolant). With `lambda` > 0 that
/// weight; else the search: the largest lambda (a factor 10 apart, then halving the exponent's
/// step twice) whose node errors stay within `opts.fit_tolerance` of the diagonal, each fit
/// started from the last. Returns the lambda used.
fn faired_fit(ts: &mut TSpline, vol: &MeccanoVolume, target: &[Point3], opts: &Options, diagonal: f64, lambda: f64) -> Result<f64> {
    let rows = ts.collocation(&vol.unit);
    let gpts = ts.interpolation_points();
    let grows = ts.collocation(&gpts);
    let (wn, wg) = faired_weights(ts, vol);
    let data: Vec<(&super::fit::Rows, &[Point3], &[f64])> = vec![(&rows, &vol.physical[..], &wn[..]), (&grows, target, &wg[..])];
    let x0 = ts.control.clone();
    if lambda > 0.0 {
        ts.fit_faired(&data, lambda, &x0, &[], FAIRED_TOL)?;
        return Ok(lambda);
    }
    let (tmax, trms) = (opts.fit_tolerance.0 * diagonal, opts.fit_tolerance.1 * diagonal);
    let try_fit = |ts: &mut TSpline, l: f64, from: &[Point3]| -> Result<(bool, Vec<Point3>)> {
        ts.fit_faired(&data, l, from, &[], FAIRED_TOL)?;
        let (m, r) = super::fit::max_and_rms(&super::fit::node_residuals(&rows, &ts.control, &vol.physical));
        Ok((m <= tmax && r <= trms, ts.control.clone()))
    };
    let mut good: Option<(f64, Vec<Point3>)> = None;
    let mut bad: Option<f64> = None;
    // The start only sets the search's cost, not its result (on nefertiti and the bunny the
    // weight found is 3e-8 and 1e-9).
    let mut exp = -8.0f64;
    let mut from = x0.clone();
    for _ in 0..12 {
        let (ok, p) = try_fit(ts, 10f64.powf(exp), &from)?;
        if ok {
            good = Some((exp, p.clone()));
            from = p;
            if bad.is_some() {
                break;
            }
            exp += 1.0;
        } else {
            bad = Some(exp);
            if good.is_some() {
                break;
            }
            exp -= 1.0;
        }
    }
    let Some((mut lo, mut best)) = good else {
        // Not even a light fairing keeps the errors in bounds: the interpolant stays.
        ts.control = x0;
        return Ok(0.0);
    };
    if let Some(mut hi) = bad.filter(|&b| b > lo) {
        for _ in 0..2 {
            let mid = 0.5 * (lo + hi);
            let (ok, p) = try_fit(ts, 10f64.powf(mid), &best)?;
            if ok {
                lo = mid;
                best = p;
            } else {
                hi = mid;
            }
        }
    }
    ts.control = best;
    Ok(10f64.powf(lo))
}

/// The T-spline of a meccano mesh (see the module doc).
pub fn tspline_of_mesh(vol: &MeccanoVolume, opts: &Options) -> Result<Outcome> {
    let mut t = [0.0f64; 8];
    let clock = Instant::now();
    let mut tm: TMesh = vol.tmesh();
    t[0] += clock.elapsed().as_secs_f64();
    let map = VolumeMap::new(&vol.unit, &vol.physical, &vol.tets);
    let diagonal = bbox_diagonal(&vol.physical);
    let mut rounds = Vec::new();
    let max_rounds = if opts.repair { opts.max_rounds } else { 0 };
    let (mut ts, mut elements, mut cells, mut jac, mut residual, mut target);
    let mut lambda = opts.fairing;
    let mut previous: Option<(TSpline, Vec<Element>, Vec<BezierCell>, Vec<CellJacobian>, f64, Vec<Point3>)> = None;
    loop {
        let start = Instant::now();
        let clock = Instant::now();
        ts = TSpline::new(tm.clone());
        t[1] += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        target = phi_at_interpolation_points(&ts, &map)?;
        // The solve starts from the quasi-interpolant, and after a refinement from the last
        // round's control points for every function whose anchor and knots are unchanged.
        ts.control.clone_from(&target);
        if let Some((p, ..)) = &previous {
            let key = |s: &TSpline, a: usize| (s.anchors[a], s.knots[a].map(|k| k.map(f64::to_bits)));
            let old: std::collections::HashMap<_, Point3> = (0..p.anchors.len()).map(|a| (key(p, a), p.control[a])).collect();
            for a in 0..ts.anchors.len() {
                if let Some(&c) = old.get(&key(&ts, a)) {
                    ts.control[a] = c;
                }
            }
        }
        residual = match opts.fit {
            Fit::Interpolate => ts.interpolate(&target)?,
            Fit::LeastSquares => ts.fit_least_squares(&target, &vol.unit, &vol.physical)?.0,
            Fit::Faired => {
                let r = ts.interpolate(&target)?;
                lambda = faired_fit(&mut ts, vol, &target, opts, diagonal, lambda)?;
                r
            }
        };
        t[2] += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        elements = ts.extraction();
        cells = ts.bezier_cells(&elements);
        t[3] += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        jac = all_cell_jacobians(&cells);
        t[4] += clock.elapsed().as_secs_f64();
        let negative = negatives(&jac);
        let min_sj = jac.iter().map(|c| c.sj_min).fold(f64::INFINITY, f64::min);
        rounds.push(Round { leaves: ts.leaves.len(), elements: elements.len(), functions: ts.anchors.len(), negative, min_scaled_jacobian: min_sj, seconds: start.elapsed().as_secs_f64() });
        // Stop when the last refinement did not reduce the count of negative elements (only
        // when refining for them alone); then the round before it is kept.
        let negatives_only = opts.repair_below == 0.0 && opts.refine_fit == 0.0;
        if rounds.len() >= 2 && negative >= rounds[rounds.len() - 2].negative && negatives_only {
            if let Some(p) = previous.take() {
                (ts, elements, cells, jac, residual, target) = p;
            }
            break;
        }
        if rounds.len() > max_rounds {
            break;
        }
        let mut bad: HashSet<usize> = elements
            .iter()
            .zip(&jac)
            .filter(|(_, j)| !(j.det_min > 0.0) || j.sj_centre < opts.repair_below)
            .map(|(e, _)| ts.leaves[e.leaf as usize])
            .collect();
        if opts.refine_fit > 0.0 {
            let clock = Instant::now();
            let tol = opts.refine_fit * diagonal;
            for (n, err) in node_errors(&ts, vol).into_iter().enumerate() {
                if err > tol {
                    let q = vol.unit[n].map(|v| (v * GRID as f64).round().clamp(0.0, GRID as f64) as u32);
                    bad.extend(tm.leaves_touching(q, [Side::Closed; 3]));
                }
            }
            t[6] += clock.elapsed().as_secs_f64();
        }
        let splittable: Vec<usize> = bad.into_iter().filter(|&c| tm.cells[c].level < MAX_LEVEL).collect();
        if splittable.is_empty() {
            break;
        }
        previous = Some((ts.clone(), elements.clone(), cells.clone(), jac.clone(), residual, target.clone()));
        let clock = Instant::now();
        for c in splittable {
            tm.split(c);
        }
        tm.balance();
        t[0] += clock.elapsed().as_secs_f64();
    }
    let negative_before = rounds[0].negative;
    let negative_after_refinement = negatives(&jac);

    let clock = Instant::now();
    let quality = if opts.quality_target > 0.0 {
        let q = Quality { target: opts.quality_target, bound: QUALITY_BOUND, floor: QUALITY_FLOOR, fit_tolerance: opts.fit_tolerance, iterations: opts.quality_steps };
        let rows = ts.collocation(&vol.unit);
        Some(optimise_quality(&mut ts, &elements, &mut cells, &mut jac, &rows, &vol.physical, diagonal, &q)?)
    } else {
        None
    };
    t[7] += clock.elapsed().as_secs_f64();

    // Control-point optimisation where refinement did not suffice.
    let clock = Instant::now();
    let mut optimised: HashSet<u32> = HashSet::new();
    if opts.repair && negatives(&jac) > 0 && opts.optimise_rounds > 0 {
        let mut elems_of: Vec<Vec<u32>> = vec![Vec::new(); ts.anchors.len()];
        for (e, el) in elements.iter().enumerate() {
            for &a in &el.funcs {
                elems_of[a as usize].push(e as u32);
            }
        }
        let fitted = ts.control.clone();
        let mut set: HashSet<u32> = HashSet::new();
        // After the quality optimisation the pattern search comes first: it moves few control
        // points a little, where the quasi-interpolant would give up the fit around them.
        if quality.is_some() {
            let moved = pattern_search(&mut ts, &elements, &mut cells, &mut jac, &elems_of, opts.optimise_rounds);
            optimised.extend(moved);
        }
        if negatives(&jac) > 0 {
            quasi_interpolate(&mut ts, &map, &elements, &mut cells, &mut jac, &elems_of, &mut set, opts.optimise_rounds);
        }
        if opts.fit != Fit::Interpolate && !set.is_empty() {
            // The quasi-interpolant gives up the fit around the functions it replaced: the other
            // control points are fitted again by least squares with those held. Where that makes
            // an element negative again, its functions go back to their values before the
            // re-fit (at worst all of them: the quasi-interpolated state).
            let before = ts.control.clone();
            let fixed: Vec<bool> = (0..ts.anchors.len() as u32).map(|a| set.contains(&a)).collect();
            match opts.fit {
                Fit::Faired => {
                    let rows = ts.collocation(&vol.unit);
                    let gpts = ts.interpolation_points();
                    let grows = ts.collocation(&gpts);
                    let (wn, wg) = faired_weights(&ts, vol);
                    let x0 = ts.control.clone();
                    ts.fit_faired(&[(&rows, &vol.physical[..], &wn[..]), (&grows, &target[..], &wg[..])], lambda, &x0, &fixed, FAIRED_TOL)?;
                }
                _ => {
                    ts.refit_least_squares(&target, &vol.unit, &vol.physical, &fixed)?;
                }
            }
            let mut touched: Vec<u32> = (0..elements.len() as u32).collect();
            loop {
                let updated = recompute(&elements, &ts.control, &touched);
                for (e, c, j) in updated {
                    cells[e as usize] = c;
                    jac[e as usize] = j;
                }
                let mut restored = HashSet::new();
                for e in (0..elements.len()).filter(|&e| !(jac[e].det_min > 0.0)) {
                    for &a in &elements[e].funcs {
                        if ts.control[a as usize] != before[a as usize] {
                            ts.control[a as usize] = before[a as usize];
                            restored.insert(a);
                        }
                    }
                }
                if restored.is_empty() {
                    break;
                }
                let t: HashSet<u32> = restored.iter().flat_map(|&a| elems_of[a as usize].iter().copied()).collect();
                touched = t.into_iter().collect();
            }
        }
        if negatives(&jac) == 0 && !set.is_empty() {
            // The smallest step from the fit towards the repaired control points that leaves no
            // element negative (det J is not monotone along the step: each step is checked).
            let repaired = ts.control.clone();
            let changed: Vec<u32> = (0..ts.anchors.len() as u32).filter(|&a| repaired[a as usize] != fitted[a as usize]).collect();
            let touched: HashSet<u32> = changed.iter().flat_map(|&a| elems_of[a as usize].iter().copied()).collect();
            let touched: Vec<u32> = touched.into_iter().collect();
            for step in BLEND_STEPS {
                for &a in &changed {
                    let (p, q) = (fitted[a as usize], repaired[a as usize]);
                    ts.control[a as usize] = [0, 1, 2].map(|d| p[d] + step * (q[d] - p[d]));
                }
                let updated = recompute(&elements, &ts.control, &touched);
                if updated.iter().all(|(_, _, j)| j.det_min > 0.0) {
                    for (e, c, j) in updated {
                        cells[e as usize] = c;
                        jac[e as usize] = j;
                    }
                    break;
                }
                ts.control.clone_from(&repaired);
            }
        }
        optimised.extend(set);
        if negatives(&jac) > 0 {
            let moved = pattern_search(&mut ts, &elements, &mut cells, &mut jac, &elems_of, opts.optimise_rounds);
            optimised.extend(moved);
        }
    }
    t[5] += clock.elapsed().as_secs_f64();
    let negative_after = negatives(&jac);

    let clock = Instant::now();
    let node_errors = node_errors(&ts, vol);
    t[6] += clock.elapsed().as_secs_f64();
    let names = ["tmesh", "basis", "fit", "extraction", "jacobian", "optimise", "node_errors", "quality"];
    Ok(Outcome {
        spline: ts,
        elements,
        cells,
        jacobians: jac,
        rounds,
        negative_before,
        negative_after_refinement,
        negative_after,
        optimised_functions: optimised.len(),
        residual,
        fairing: if opts.fit == Fit::Faired { lambda } else { 0.0 },
        node_errors,
        diagonal,
        quality,
        times: names.iter().copied().zip(t).collect(),
    })
}
