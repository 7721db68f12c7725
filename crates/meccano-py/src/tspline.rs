//! Bindings of `meccano_core::tspline` (the T-spline of a meccano mesh).

use crate::convert::{core_err, indices, points};
use meccano_core::tspline::repair::{tspline_of_mesh, Fit, Options, QUALITY_STEPS, QUALITY_TARGET};
use meccano_core::tspline::MeccanoVolume;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The T-spline of a meccano mesh: parametric (#P by 3, the nodes' meccano coordinates in any
/// units), points (#P by 3, physical), tets (#T by 4). Returns a dict of arrays: per Bezier
/// element (control_points #E x 64 x 3, weights #E x 64, param_box #E x 6 in the parametric
/// units, level, leaf, sj_centre, sj_min, det_min), the extraction operators (ext_offsets,
/// ext_funcs, ext_ops: element e's functions are ext_funcs[ext_offsets[e]:ext_offsets[e+1]]
/// with their 1-D rows, nnz x 3 x 4: C[i + 4 j + 16 k] = r[0][i] r[1][j] r[2][k]), the T-spline (anchors #A x 3, knots #A x 3 x 5,
/// anchor_control #A x 3), the leaves (leaf_box, leaf_level), the fit error at each node and
/// the statistics.
#[pyfunction(name = "tspline_of_mesh")]
#[pyo3(signature = (parametric, points_, tets, repair=true, max_rounds=0, repair_below=0.0, optimise_rounds=10, fit="interpolate", refine_fit=0.0, fairing=0.0, fit_tolerance=(0.01, 0.001), quality_target=QUALITY_TARGET, quality_steps=QUALITY_STEPS))]
#[allow(clippy::too_many_arguments)]
fn tspline_of_mesh_py<'py>(
    py: Python<'py>,
    parametric: PyReadonlyArray2<'py, f64>,
    points_: PyReadonlyArray2<'py, f64>,
    tets: PyReadonlyArray2<'py, i64>,
    repair: bool,
    max_rounds: usize,
    repair_below: f64,
    optimise_rounds: usize,
    fit: &str,
    refine_fit: f64,
    fairing: f64,
    fit_tolerance: (f64, f64),
    quality_target: f64,
    quality_steps: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let fit = match fit {
        "interpolate" => Fit::Interpolate,
        "least-squares" => Fit::LeastSquares,
        "faired" => Fit::Faired,
        other => return Err(pyo3::exceptions::PyValueError::new_err(format!("fit must be 'interpolate', 'least-squares' or 'faired', got {other:?}"))),
    };
    let x = points(&points_, "points")?;
    let u = points(&parametric, "parametric coordinates")?;
    let t = indices::<4>(&tets, "tetrahedron", x.len())?;
    let opts = Options { max_rounds, repair_below, optimise_rounds, repair, fit, refine_fit, fairing, fit_tolerance, quality_target, quality_steps };
    let (vol, out) = py
        .detach(|| {
            let vol = MeccanoVolume::new(&u, &x, &t)?;
            let out = tspline_of_mesh(&vol, &opts)?;
            Ok((vol, out))
        })
        .map_err(core_err)?;
    let (o, h) = (vol.cube_origin, vol.cube_edge);
    let user = |d: usize, v: f64| o[d] + h * v;
    let ne = out.elements.len();
    let ts = &out.spline;
    let d = PyDict::new(py);
    let cp: Vec<f64> = out.cells.iter().flat_map(|c| c.points.iter().flatten().copied()).collect();
    d.set_item("control_points", Array3::from_shape_vec((ne, 64, 3), cp).expect("e x 64 x 3").into_pyarray(py))?;
    let w: Vec<f64> = out.cells.iter().flat_map(|c| c.weights).collect();
    d.set_item("weights", Array2::from_shape_vec((ne, 64), w).expect("e x 64").into_pyarray(py))?;
    let boxes: Vec<f64> = out.elements.iter().flat_map(|e| [user(0, e.lo[0]), user(1, e.lo[1]), user(2, e.lo[2]), user(0, e.hi[0]), user(1, e.hi[1]), user(2, e.hi[2])]).collect();
    d.set_item("param_box", Array2::from_shape_vec((ne, 6), boxes).expect("e x 6").into_pyarray(py))?;
    let level: Vec<i64> = out.elements.iter().map(|e| ts.tmesh.cells[ts.leaves[e.leaf as usize]].level as i64).collect();
    d.set_item("level", Array1::from_vec(level).into_pyarray(py))?;
    d.set_item("leaf", Array1::from_vec(out.elements.iter().map(|e| e.leaf as i64).collect()).into_pyarray(py))?;
    d.set_item("sj_centre", Array1::from_vec(out.jacobians.iter().map(|j| j.sj_centre).collect()).into_pyarray(py))?;
    d.set_item("sj_min", Array1::from_vec(out.jacobians.iter().map(|j| j.sj_min).collect()).into_pyarray(py))?;
    // det along the element's local coordinates -> along the parametric units.
    let det: Vec<f64> = out.elements.iter().zip(&out.jacobians).map(|(e, j)| j.det_min / ((0..3).map(|k| (e.hi[k] - e.lo[k]) * h).product::<f64>())).collect();
    d.set_item("det_min", Array1::from_vec(det).into_pyarray(py))?;
    let mut offsets = vec![0i64];
    let mut funcs = Vec::new();
    let mut ops = Vec::new();
    for e in &out.elements {
        funcs.extend(e.funcs.iter().map(|&a| a as i64));
        ops.extend(e.rows.iter().flat_map(|r| r.iter().flatten().copied()));
        offsets.push(funcs.len() as i64);
    }
    let nnz = funcs.len();
    d.set_item("ext_offsets", Array1::from_vec(offsets).into_pyarray(py))?;
    d.set_item("ext_funcs", Array1::from_vec(funcs).into_pyarray(py))?;
    d.set_item("ext_ops", Array3::from_shape_vec((nnz, 3, 4), ops).expect("nnz x 3 x 4").into_pyarray(py))?;
    let na = ts.anchors.len();
    let g = meccano_core::tspline::tmesh::GRID as f64;
    let anchors: Vec<f64> = ts.anchors.iter().flat_map(|p| [user(0, p[0] as f64 / g), user(1, p[1] as f64 / g), user(2, p[2] as f64 / g)]).collect();
    d.set_item("anchors", Array2::from_shape_vec((na, 3), anchors).expect("a x 3").into_pyarray(py))?;
    let knots: Vec<f64> = ts.knots.iter().flat_map(|kv| (0..3).flat_map(move |k| kv[k].map(|v| user(k, v)))).collect();
    d.set_item("knots", Array3::from_shape_vec((na, 3, 5), knots).expect("a x 3 x 5").into_pyarray(py))?;
    let ctrl: Vec<f64> = ts.control.iter().flatten().copied().collect();
    d.set_item("anchor_control", Array2::from_shape_vec((na, 3), ctrl).expect("a x 3").into_pyarray(py))?;
    let nl = ts.leaves.len();
    let lb: Vec<f64> = ts.leaves.iter().flat_map(|&c| {
        let (lo, hi) = ts.tmesh.cells[c].unit_box();
        [user(0, lo[0]), user(1, lo[1]), user(2, lo[2]), user(0, hi[0]), user(1, hi[1]), user(2, hi[2])]
    }).collect();
    d.set_item("leaf_box", Array2::from_shape_vec((nl, 6), lb).expect("l x 6").into_pyarray(py))?;
    d.set_item("leaf_level", Array1::from_vec(ts.leaves.iter().map(|&c| ts.tmesh.cells[c].level as i64).collect()).into_pyarray(py))?;
    d.set_item("node_errors", Array1::from_vec(out.node_errors.clone()).into_pyarray(py))?;
    d.set_item("diagonal", out.diagonal)?;
    d.set_item("cube_origin", o.to_vec())?;
    d.set_item("cube_edge", h)?;
    d.set_item("negative_before", out.negative_before)?;
    d.set_item("negative_after_refinement", out.negative_after_refinement)?;
    d.set_item("negative_after", out.negative_after)?;
    d.set_item("optimised_functions", out.optimised_functions)?;
    d.set_item("residual", out.residual)?;
    d.set_item("fairing", out.fairing)?;
    if let Some(q) = &out.quality {
        let qd = PyDict::new(py);
        qd.set_item("steps", q.steps)?;
        qd.set_item("below_before", q.below_before)?;
        qd.set_item("below_after", q.below_after)?;
        qd.set_item("moved", q.moved)?;
        qd.set_item("mu", q.mu)?;
        d.set_item("quality", qd)?;
    }
    let rounds = pyo3::types::PyList::empty(py);
    for r in &out.rounds {
        let rd = PyDict::new(py);
        rd.set_item("leaves", r.leaves)?;
        rd.set_item("elements", r.elements)?;
        rd.set_item("functions", r.functions)?;
        rd.set_item("negative", r.negative)?;
        rd.set_item("min_scaled_jacobian", r.min_scaled_jacobian)?;
        rd.set_item("seconds", r.seconds)?;
        rounds.append(rd)?;
    }
    d.set_item("rounds", rounds)?;
    let times = PyDict::new(py);
    for (k, v) in &out.times {
        times.set_item(*k, *v)?;
    }
    d.set_item("times", times)?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(tspline_of_mesh_py, m)?)?;
    // The quality optimisation's defaults, for the Python signature and the CLI.
    m.add("TSPLINE_QUALITY_TARGET", QUALITY_TARGET)?;
    m.add("TSPLINE_QUALITY_STEPS", QUALITY_STEPS)?;
    Ok(())
}
