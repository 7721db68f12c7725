//! Bindings of `meccano_core::sus` (simultaneous untangling and smoothing, fixed boundary).

use crate::convert::{core_err, indices, points};
use crate::MeccanoError;
use meccano_core::sus::{untangle_and_smooth, BoundaryMode, Metric, StopReason, SusOptions};
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

fn metric(name: &str) -> PyResult<Metric> {
    match name {
        "mean_ratio" => Ok(Metric::MeanRatio),
        "condition_number" => Ok(Metric::ConditionNumber),
        _ => Err(MeccanoError::new_err(format!("metric must be 'mean_ratio' or 'condition_number', got {name:?}"))),
    }
}

fn stop_name(s: StopReason) -> &'static str {
    match s {
        StopReason::Converged => "converged",
        StopReason::SweepCap => "sweep_cap",
        StopReason::Stalled => "stalled",
        StopReason::NothingToMove => "nothing_to_move",
    }
}

/// Untangle and smooth: (new points #P by 3, per-sweep log as a list of dicts, stop reason).
/// `fixed`: #P bool flags (or length 0); boundary nodes are always fixed.
#[pyfunction]
#[pyo3(signature = (points_, tets, fixed, max_sweeps, metric_name, power, epsilon, tolerance, stall_sweeps, newton_iterations))]
#[allow(clippy::too_many_arguments)]
fn sus_smooth<'py>(
    py: Python<'py>,
    points_: PyReadonlyArray2<'py, f64>,
    tets: PyReadonlyArray2<'py, i64>,
    fixed: PyReadonlyArray1<'py, bool>,
    max_sweeps: usize,
    metric_name: &str,
    power: f64,
    epsilon: f64,
    tolerance: f64,
    stall_sweeps: usize,
    newton_iterations: usize,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyList>, &'static str)> {
    let p = points(&points_, "points")?;
    let t = indices::<4>(&tets, "tetrahedron", p.len())?;
    let f: Vec<bool> = fixed.as_array().iter().copied().collect();
    let mut opts = SusOptions { metric: metric(metric_name)?, power, max_sweeps, epsilon, tolerance, stall_sweeps, ..Default::default() };
    opts.newton.max_iterations = newton_iterations;
    let out = py.detach(|| untangle_and_smooth(&p, &t, &f, BoundaryMode::Fixed, &opts)).map_err(core_err)?;
    let log = PyList::empty(py);
    for r in &out.log {
        let d = PyDict::new(py);
        d.set_item("sweep", r.sweep)?;
        d.set_item("delta", r.delta)?;
        d.set_item("inverted", r.inverted)?;
        d.set_item("min_q1", r.min_q1)?;
        d.set_item("mean_q1", r.mean_q1)?;
        d.set_item("min_q2", r.min_q2)?;
        d.set_item("mean_q2", r.mean_q2)?;
        d.set_item("visited_nodes", r.visited_nodes)?;
        d.set_item("moved_nodes", r.moved_nodes)?;
        d.set_item("max_relative_move", r.max_relative_move)?;
        d.set_item("seconds", r.seconds)?;
        log.append(d)?;
    }
    let n = out.points.len();
    let arr = numpy::ndarray::Array2::from_shape_vec((n, 3), crate::convert::flat(&out.points)).expect("n by 3");
    Ok((arr.into_pyarray(py), log, stop_name(out.stop)))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sus_smooth, m)?)?;
    Ok(())
}
