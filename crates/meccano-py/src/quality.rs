//! Bindings of `meccano_core::geometry::quality` and the mesh report.

use crate::convert::{core_err, indices, points};
use meccano_core::geometry::quality::{mesh_quality, MetricStats};
use meccano_core::geometry::tet_mesh::{boundary_faces, mesh_report, TetMesh};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Per-element (q1, q2, q3) as an #T by 3 array and the inverted flags (#T bool).
#[pyfunction]
fn tet_quality<'py>(
    py: Python<'py>,
    points_: PyReadonlyArray2<'py, f64>,
    tets: PyReadonlyArray2<'py, i64>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<bool>>)> {
    let p = points(&points_, "points")?;
    let t = indices::<4>(&tets, "tetrahedron", p.len())?;
    let (q, inv) = py.detach(|| mesh_quality(&p, &t));
    let n = q.len();
    let flat: Vec<f64> = q.iter().flat_map(|q| [q.q1, q.q2, q.q3]).collect();
    let arr = numpy::ndarray::Array2::from_shape_vec((n, 3), flat).expect("n by 3");
    Ok((arr.into_pyarray(py), inv.into_pyarray(py)))
}

fn stats_dict<'py>(py: Python<'py>, s: &MetricStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("min", s.min)?;
    d.set_item("mean", s.mean)?;
    let below = PyDict::new(py);
    for (t, c) in &s.below {
        below.set_item(format!("{t}"), *c)?;
    }
    d.set_item("below", below)?;
    Ok(d)
}

/// The paper's Table 1 of a tetrahedral mesh, as a dict (keys of `meccano quality --json`).
#[pyfunction]
#[pyo3(signature = (points_, tets, auto_orient=true))]
fn quality_report<'py>(
    py: Python<'py>,
    points_: PyReadonlyArray2<'py, f64>,
    tets: PyReadonlyArray2<'py, i64>,
    auto_orient: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let p = points(&points_, "points")?;
    let t = indices::<4>(&tets, "tetrahedron", p.len())?;
    let mesh = TetMesh::new(p, t).map_err(core_err)?;
    let r = py.detach(|| mesh_report(&mesh, auto_orient));
    let d = PyDict::new(py);
    d.set_item("nodes", r.nodes)?;
    d.set_item("tets", r.tets)?;
    d.set_item("boundary_nodes", r.boundary_nodes)?;
    d.set_item("boundary_faces", r.boundary_faces)?;
    d.set_item("inverted", r.quality.inverted)?;
    d.set_item("orientation_flipped", r.orientation_flipped)?;
    d.set_item("q1", stats_dict(py, &r.quality.q1)?)?;
    d.set_item("q2", stats_dict(py, &r.quality.q2)?)?;
    d.set_item("q3", stats_dict(py, &r.quality.q3)?)?;
    Ok(d)
}

/// Boundary faces (#F by 3) of a tetrahedral mesh: faces in exactly one element.
#[pyfunction]
fn tet_boundary_faces<'py>(py: Python<'py>, tets: PyReadonlyArray2<'py, i64>) -> PyResult<Bound<'py, PyArray2<i64>>> {
    let t = indices::<4>(&tets, "tetrahedron", u32::MAX as usize)?;
    let f = py.detach(|| boundary_faces(&t));
    let flat: Vec<i64> = f.iter().flatten().map(|&v| v as i64).collect();
    Ok(numpy::ndarray::Array2::from_shape_vec((f.len(), 3), flat).expect("n by 3").into_pyarray(py))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(tet_quality, m)?)?;
    m.add_function(wrap_pyfunction!(quality_report, m)?)?;
    m.add_function(wrap_pyfunction!(tet_boundary_faces, m)?)?;
    Ok(())
}
