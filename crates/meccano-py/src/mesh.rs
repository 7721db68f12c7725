//! Bindings of `meccano_core::mesher` (the meccano pipeline end to end).

use crate::adaptive::PyAdaptiveMesh;
use crate::convert::{core_err, flat, indices, points};
use meccano_core::error::{polycube_error, PolycubeDefect};
use meccano_core::mesher::adaptive_mesh::AdaptiveMesh;
use meccano_core::mesher::approximation::Tolerance;
use meccano_core::param::polycube::PolycubeBoundary;
use meccano_core::param::polycube_map::{check_genus, PolycubeMap, PolycubePlacement};
use meccano_core::mesher::pipeline::{self, MeshOptions};
use meccano_core::sus::StopReason;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Meshes the solid bounded by a checked surface (V #V by 3, F #F by 3, outward).
/// One tolerance at most: `eps` absolute or `eps_rel` relative on d(T), `max_error` absolute or
/// `max_error_rel` relative (to the diagonal) on the distance to the surface; none = the core's
/// default (`MeshOptions::default().tolerance`);
/// `progress(stage, done, total)` is called with the GIL as the stages advance.
/// Returns a dict of arrays (points, tets, parametric, boundary, leaf_of_tet) and statistics.
#[pyfunction]
#[pyo3(signature = (vertices, faces, eps, eps_rel, max_error, max_error_rel, min_level, max_level, max_sweeps, polish_sweeps, max_elements, progress))]
#[allow(clippy::too_many_arguments)]
fn mesh_surface<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray2<'py, f64>,
    faces: PyReadonlyArray2<'py, i64>,
    eps: Option<f64>,
    eps_rel: Option<f64>,
    max_error: Option<f64>,
    max_error_rel: Option<f64>,
    min_level: u32,
    max_level: u8,
    max_sweeps: usize,
    polish_sweeps: usize,
    max_elements: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let v = points(&vertices, "vertices")?;
    let f = indices::<3>(&faces, "face", v.len())?;
    let opts = mesh_options([eps, eps_rel, max_error, max_error_rel], min_level, max_level, max_sweeps, polish_sweeps, max_elements)?;
    let out = py.detach(|| pipeline::mesh_surface(&v, &f, &Default::default(), &opts, &mut progress_callback(&progress))).map_err(core_err)?;
    output_dict(py, out)
}

/// The mesher's output as the dict both mesh functions return.
fn output_dict<'py>(py: Python<'py>, out: pipeline::MeshOutput) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let arr3 = |rows: &[[f64; 3]]| Array2::from_shape_vec((rows.len(), 3), flat(rows)).expect("n by 3");
    d.set_item("points", arr3(&out.points).into_pyarray(py))?;
    let t: Vec<i64> = out.tets.iter().flatten().map(|&x| x as i64).collect();
    d.set_item("tets", Array2::from_shape_vec((out.tets.len(), 4), t).expect("t by 4").into_pyarray(py))?;
    d.set_item("parametric", arr3(&out.parametric).into_pyarray(py))?;
    d.set_item("boundary", numpy::ndarray::Array1::from_vec(out.boundary.clone()).into_pyarray(py))?;
    d.set_item("leaf_of_tet", numpy::ndarray::Array1::from_vec(out.leaf_of_tet.iter().map(|&x| x as i64).collect()).into_pyarray(py))?;
    let (origin, edge) = (out.cube_origin, out.cube_edge);
    d.set_item("cube_origin", origin.to_vec())?;
    d.set_item("cube_edge", edge)?;
    d.set_item("eps", out.eps)?;
    d.set_item("forest_leaves", out.forest_leaves)?;
    d.set_item("chord_splits", out.chord_splits)?;
    d.set_item("untangle_retries", out.untangle_retries)?;
    d.set_item("orientation_rank", out.orientation_rank)?;
    d.set_item("mean_conformal_distortion", out.mean_conformal_distortion)?;
    d.set_item("refine_rounds", out.adapt.rounds)?;
    d.set_item("faces_tested", out.adapt.faces_tested)?;
    d.set_item("max_distance", out.adapt.max_distance)?;
    d.set_item("faces_at_level_cap", out.adapt.faces_at_level_cap)?;
    d.set_item("inverted_after_mapping", out.inverted_after_mapping)?;
    d.set_item("sus_sweeps", out.sus_sweeps)?;
    d.set_item(
        "sus_stop",
        match out.sus_stop {
            StopReason::Converged => "converged",
            StopReason::SweepCap => "sweep_cap",
            StopReason::Stalled => "stalled",
            StopReason::NothingToMove => "nothing_to_move",
        },
    )?;
    d.set_item("hausdorff_out_to_in", out.hausdorff.0)?;
    d.set_item("hausdorff_in_to_out", out.hausdorff.1)?;
    d.set_item("diagonal", out.diagonal)?;
    d.set_item("hausdorff_bound", out.hausdorff_bound)?;
    let tm = PyDict::new(py);
    let st = &out.times;
    for (k, x) in
        [("param", st.param), ("refine", st.refine), ("chords", st.chords), ("map_boundary", st.map_boundary), ("relocate", st.relocate), ("sus", st.sus), ("report", st.report), ("total", st.total)]
    {
        tm.set_item(k, x)?;
    }
    d.set_item("times", tm)?;
    // A polycube mesh has no surface map to adapt with yet: it is returned without one.
    if out.surface_map.is_some() {
        let adaptive = AdaptiveMesh::from_pipeline(out).map_err(core_err)?;
        d.set_item("adaptive", Py::new(py, PyAdaptiveMesh { mesh: adaptive })?)?;
    } else {
        d.set_item("adaptive", py.None())?;
    }
    Ok(d)
}

/// The mesher's options from the arguments both mesh functions take.
/// `tol` is (eps, eps_rel, max_error, max_error_rel), at most one given.
fn mesh_options(tol: [Option<f64>; 4], min_level: u32, max_level: u8, max_sweeps: usize, polish_sweeps: usize, max_elements: Option<usize>) -> PyResult<MeshOptions> {
    let tolerance = match tol {
        [None, None, None, None] => MeshOptions::default().tolerance,
        [Some(e), None, None, None] => Tolerance::Absolute(e),
        [None, Some(r), None, None] => Tolerance::Relative(r),
        [None, None, Some(e), None] => Tolerance::Length(e),
        [None, None, None, Some(r)] => Tolerance::LengthRelative(r),
        _ => return Err(crate::MeccanoError::new_err("give one tolerance at most: eps, eps_rel, max_error or max_error_rel")),
    };
    let max_leaves = max_elements.unwrap_or(usize::MAX);
    let mut opts = MeshOptions { tolerance, min_level, max_level, polish_sweeps, max_leaves, ..MeshOptions::default() };
    opts.sus.max_sweeps = max_sweeps;
    Ok(opts)
}

/// The pipeline's progress callback: `progress(stage, done, total)` called with the GIL.
fn progress_callback(progress: &Option<Py<PyAny>>) -> impl FnMut(&str, usize, usize) + '_ {
    move |stage, done, total| {
        if let Some(cb) = progress {
            Python::attach(|py| {
                // A failing progress callback must not abort the meshing.
                let _ = cb.call1(py, (stage, done, total));
            });
        }
    }
}

fn cubes_of(cubes: &PyReadonlyArray2<'_, i64>) -> PyResult<Vec<[i32; 3]>> {
    let c = cubes.as_array();
    if c.ncols() != 3 {
        return Err(crate::MeccanoError::new_err(format!("cubes must be an N by 3 integer array, got shape {:?}", c.shape())));
    }
    c.rows()
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            let x = [r[0], r[1], r[2]];
            if x.iter().any(|v| v.abs() > 1 << 20) {
                return Err(core_err(polycube_error(PolycubeDefect::BadCubes, format!("cube {i} at {x:?} has a coordinate outside [-2^20, 2^20]"))));
            }
            Ok(x.map(|v| v as i32))
        })
        .collect()
}

/// The polycube's boundary as a dict: genus, charts, corners (with valences), arcs, non-convex
/// and holed charts, the rectangles the charts cut into. Raises the named polycube errors.
#[pyfunction]
fn polycube_summary<'py>(py: Python<'py>, cubes: PyReadonlyArray2<'py, i64>) -> PyResult<Bound<'py, PyDict>> {
    let b = PolycubeBoundary::new(&cubes_of(&cubes)?).map_err(core_err)?;
    summary_dict(py, &b)
}

fn summary_dict<'py>(py: Python<'py>, b: &PolycubeBoundary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let (non_convex, holed, rectangles) = b.shape_counts();
    d.set_item("cubes", b.cubes().len())?;
    d.set_item("genus", b.genus)?;
    d.set_item("charts", b.charts.len())?;
    d.set_item("corners", b.corners.len())?;
    d.set_item("arcs", b.arcs)?;
    d.set_item("non_convex_charts", non_convex)?;
    d.set_item("holed_charts", holed)?;
    d.set_item("rectangles", rectangles)?;
    let mut valence = std::collections::BTreeMap::new();
    for &(_, k) in &b.corners {
        *valence.entry(k).or_insert(0usize) += 1;
    }
    d.set_item("corner_valences", valence.into_iter().map(|(k, n)| (k, n)).collect::<Vec<_>>())?;
    Ok(d)
}

/// Meshes the solid bounded by a checked surface (V #V by 3, F #F by 3, outward) on a polycube
/// meccano: cubes #C by 3 integer minimum corners, vertex_map #V by 3 each vertex's point on the
/// polycube's boundary (polycube coordinates), origin / edge the placement (None = default).
/// Other arguments as `mesh_surface`. The dict also holds `polycube` (see polycube_summary, with
/// the map's distortion).
#[pyfunction]
#[pyo3(signature = (vertices, faces, cubes, vertex_map, origin, edge, rotation, eps, eps_rel, max_error, max_error_rel, min_level, max_level, max_sweeps, polish_sweeps, max_elements, progress))]
#[allow(clippy::too_many_arguments)]
fn mesh_polycube<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray2<'py, f64>,
    faces: PyReadonlyArray2<'py, i64>,
    cubes: PyReadonlyArray2<'py, i64>,
    vertex_map: Option<PyReadonlyArray2<'py, f64>>,
    origin: Option<[f64; 3]>,
    edge: Option<f64>,
    rotation: Option<[[f64; 3]; 3]>,
    eps: Option<f64>,
    eps_rel: Option<f64>,
    max_error: Option<f64>,
    max_error_rel: Option<f64>,
    min_level: u32,
    max_level: u8,
    max_sweeps: usize,
    polish_sweeps: usize,
    max_elements: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let v = points(&vertices, "vertices")?;
    let f = indices::<3>(&faces, "face", v.len())?;
    let b = PolycubeBoundary::new(&cubes_of(&cubes)?).map_err(core_err)?;
    check_genus(&b, v.len(), &f).map_err(core_err)?;
    let Some(q) = vertex_map else {
        return Err(core_err(polycube_error(
            PolycubeDefect::NoMap,
            "the polycube file has no map of the surface onto the polycube's boundary, and a chart layout for a user polycube is not built automatically: give \"map\" (one polycube point per surface vertex)",
        )));
    };
    let q = points(&q, "vertex_map")?;
    let opts = mesh_options([eps, eps_rel, max_error, max_error_rel], min_level, max_level, max_sweeps, polish_sweeps, max_elements)?;
    let (map, out) = py
        .detach(|| pipeline::mesh_polycube(b, &v, &f, &q, PolycubePlacement { origin, edge }, rotation, &opts, &mut progress_callback(&progress)))
        .map_err(core_err)?;
    let d = output_dict(py, out)?;
    let s = summary_dict(py, &map.boundary)?;
    let (mean, worst) = map.conformal_distortion();
    s.set_item("mean_conformal_distortion", mean)?;
    s.set_item("max_conformal_distortion", worst)?;
    s.set_item("cube_list", map.boundary.cubes().iter().map(|c| c.to_vec()).collect::<Vec<_>>())?;
    d.set_item("polycube", s)?;
    d.set_item("mean_conformal_distortion", mean)?;
    Ok(d)
}

/// The polycube's boundary triangulated with n x n squares per unit square, outward:
/// (points #V by 3 in polycube coordinates, triangles #F by 3).
#[pyfunction]
fn polycube_boundary_mesh<'py>(py: Python<'py>, cubes: PyReadonlyArray2<'py, i64>, n: usize) -> PyResult<(Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray2<i64>>)> {
    let b = PolycubeBoundary::new(&cubes_of(&cubes)?).map_err(core_err)?;
    let (v, f) = b.triangulate(n);
    let pv = Array2::from_shape_vec((v.len(), 3), flat(&v)).expect("n by 3").into_pyarray(py);
    let t: Vec<i64> = f.iter().flatten().map(|&x| x as i64).collect();
    let pf = Array2::from_shape_vec((f.len(), 3), t).expect("n by 3").into_pyarray(py);
    Ok((pv, pf))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // The default d(T) tolerance, so Python (the CLI's help) names the core's value.
    m.add("DEFAULT_EPS_REL", pipeline::DEFAULT_EPS_REL)?;
    m.add_function(wrap_pyfunction!(polycube_boundary_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(mesh_surface, m)?)?;
    m.add_function(wrap_pyfunction!(mesh_polycube, m)?)?;
    m.add_function(wrap_pyfunction!(polycube_summary, m)?)?;
    m.add_function(wrap_pyfunction!(polycube_map_report, m)?)?;
    Ok(())
}

/// Validates a vertex map onto a polycube's boundary (the exact chart checks) and describes it:
/// `bijective`, `chart` #F (each triangle's chart), `checks` (per chart: triangles, flipped,
/// degenerate, misplaced, area, chart_area), `charts` (axis, plane, sign, frame u, frame v,
/// squares, holes), the distortion and the polycube summary. Raises the named polycube errors.
#[pyfunction]
fn polycube_map_report<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray2<'py, f64>,
    faces: PyReadonlyArray2<'py, i64>,
    cubes: PyReadonlyArray2<'py, i64>,
    vertex_map: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let v = points(&vertices, "vertices")?;
    let f = indices::<3>(&faces, "face", v.len())?;
    let q = points(&vertex_map, "vertex_map")?;
    let b = PolycubeBoundary::new(&cubes_of(&cubes)?).map_err(core_err)?;
    let map = py.detach(|| PolycubeMap::from_vertex_map(b, &v, &f, &q, PolycubePlacement::default())).map_err(core_err)?;
    let d = PyDict::new(py);
    d.set_item("bijective", map.is_bijective())?;
    d.set_item("chart", numpy::ndarray::Array1::from_vec(map.chart.iter().map(|&c| c as i64).collect()).into_pyarray(py))?;
    let checks: Vec<(u32, usize, usize, usize, usize, f64, f64)> =
        map.checks.iter().map(|c| (c.chart, c.triangles, c.flipped, c.degenerate, c.misplaced, c.area, c.chart_area)).collect();
    d.set_item("checks", checks)?;
    let charts: Vec<(usize, i32, i32, usize, usize, usize, usize)> =
        map.boundary.charts.iter().map(|c| (c.axis, c.plane, c.sign, c.frame.0, c.frame.1, c.squares.len(), c.holes)).collect();
    d.set_item("charts", charts)?;
    let (mean, worst) = map.conformal_distortion();
    d.set_item("mean_conformal_distortion", mean)?;
    d.set_item("max_conformal_distortion", worst)?;
    d.set_item("polycube", summary_dict(py, &map.boundary)?)?;
    Ok(d)
}
