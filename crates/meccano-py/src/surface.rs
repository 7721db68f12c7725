//! Bindings of `meccano_core::surface`: OBJ reading, quad splitting and the intake pipeline.

use crate::convert::{core_err, flat, indices, points};
use crate::MeccanoError;
use meccano_core::geometry::Point3;
use meccano_core::surface::intake::{intake as run_intake, IntakeOptions};
use meccano_core::surface::polygons::split_quads as split;
use meccano_core::surface::read_obj::read_obj as read_obj_file;
use meccano_core::surface::read_off::read_off as read_off_file;
use meccano_core::surface::RawSurface;
use meccano_core::surface::report::{IndexSpace, SurfaceReport};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

fn points_array<'py>(py: Python<'py>, v: &[Point3]) -> Bound<'py, PyArray2<f64>> {
    numpy::ndarray::Array2::from_shape_vec((v.len(), 3), flat(v)).expect("n by 3").into_pyarray(py)
}

fn faces_array<'py>(py: Python<'py>, f: &[[u32; 3]]) -> Bound<'py, PyArray2<i64>> {
    let flat: Vec<i64> = f.iter().flatten().map(|&k| k as i64).collect();
    numpy::ndarray::Array2::from_shape_vec((f.len(), 3), flat).expect("n by 3").into_pyarray(py)
}

type RawArrays<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<i64>>, usize);

fn raw_arrays<'py>(py: Python<'py>, s: &RawSurface) -> RawArrays<'py> {
    (points_array(py, &s.v), faces_array(py, &s.f), s.quads_split)
}

/// Reads the `v` and `f` records of an OBJ file: (V #V by 3 float64, F #F by 3 int64, number of
/// quads split). Raises MeccanoError naming the line of a malformed record.
#[pyfunction]
fn read_obj<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<RawArrays<'py>> {
    let s = py.detach(|| read_obj_file(&path)).map_err(core_err)?;
    Ok(raw_arrays(py, &s))
}

/// Reads an ASCII OFF file; same outputs and errors as `read_obj`.
#[pyfunction]
fn read_off<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<RawArrays<'py>> {
    let s = py.detach(|| read_off_file(&path)).map_err(core_err)?;
    Ok(raw_arrays(py, &s))
}

/// Splits quads (#Q by 4) into triangles (#2Q by 3) along their flatter diagonal.
#[pyfunction]
fn split_quads<'py>(py: Python<'py>, points_: PyReadonlyArray2<'py, f64>, quads: PyReadonlyArray2<'py, i64>) -> PyResult<Bound<'py, PyArray2<i64>>> {
    let v = points(&points_, "points")?;
    let q = indices::<4>(&quads, "quad", v.len())?;
    Ok(faces_array(py, &split(&v, &q)))
}

/// Faces as given (#F by 3 int64), out-of-range values included: intake reports them.
fn raw_faces(a: &PyReadonlyArray2<'_, i64>) -> PyResult<Vec<[i64; 3]>> {
    let v = a.as_array();
    if v.ncols() != 3 {
        return Err(MeccanoError::new_err(format!("faces must be an N by 3 integer array, got shape {:?}", v.shape())));
    }
    Ok(v.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
}

fn report_dict<'py>(py: Python<'py>, r: &SurfaceReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("indices", if r.indices == IndexSpace::Input { "input" } else { "output" })?;
    d.set_item("valid", r.is_valid())?;
    d.set_item("input_vertices", r.input_vertices)?;
    d.set_item("input_faces", r.input_faces)?;
    let c = PyDict::new(py);
    c.set_item("merge_distance", r.cleaning.merge_distance)?;
    c.set_item("merged_vertices", r.cleaning.merged_vertices)?;
    c.set_item("unreferenced_vertices", r.cleaning.unreferenced_vertices)?;
    c.set_item("collapsed_faces", r.cleaning.collapsed_faces)?;
    c.set_item("duplicate_faces", r.cleaning.duplicate_faces)?;
    d.set_item("cleaning", c)?;
    d.set_item("vertices", r.vertices)?;
    d.set_item("faces", r.faces)?;
    d.set_item("edges", r.edges)?;
    d.set_item("euler_characteristic", r.euler_characteristic)?;
    d.set_item("components", r.components)?;
    let loops = PyList::empty(py);
    for l in &r.boundary_loops {
        let ld = PyDict::new(py);
        ld.set_item("edges", l.vertices.len())?;
        ld.set_item("perimeter", l.perimeter)?;
        ld.set_item("vertices", l.vertices.clone())?;
        loops.append(ld)?;
    }
    d.set_item("boundary_loops", loops)?;
    d.set_item("boundary_edges", r.boundary_edges)?;
    d.set_item("non_manifold_edges", r.non_manifold_edges)?;
    d.set_item("non_manifold_vertices", r.non_manifold_vertices)?;
    d.set_item("orientable", r.orientable)?;
    d.set_item("genus", r.genus)?;
    d.set_item("flipped_faces", r.flipped_faces)?;
    d.set_item("signed_volume", r.signed_volume)?;
    d.set_item("self_intersections", r.self_intersections)?;
    let holes = PyList::empty(py);
    for h in &r.filled_holes {
        let hd = PyDict::new(py);
        hd.set_item("boundary_edges", h.boundary_edges)?;
        hd.set_item("new_vertices", h.new_vertices)?;
        hd.set_item("new_faces", h.new_faces)?;
        holes.append(hd)?;
    }
    d.set_item("filled_holes", holes)?;
    let defects = PyList::empty(py);
    for x in &r.defects {
        let dd = PyDict::new(py);
        dd.set_item("kind", x.kind.name())?;
        dd.set_item("message", &x.message)?;
        dd.set_item("vertices", x.vertices.clone())?;
        dd.set_item("faces", x.faces.clone())?;
        dd.set_item("positions", x.positions.iter().map(|p| p.to_vec()).collect::<Vec<_>>())?;
        defects.append(dd)?;
    }
    d.set_item("defects", defects)?;
    Ok(d)
}

/// Surface intake (validate, clean, orient, analyse, optionally fill holes).
/// Returns (V #V by 3, F #F by 3, input_vertex #V int64 (-1 for vertices made by hole filling),
/// report dict). Never raises for a bad surface: its defects are in the report.
#[pyfunction]
#[pyo3(signature = (points_, faces, merge_tolerance=1e-7, self_intersections=true, fill_holes=false))]
#[allow(clippy::type_complexity)]
fn intake<'py>(
    py: Python<'py>,
    points_: PyReadonlyArray2<'py, f64>,
    faces: PyReadonlyArray2<'py, i64>,
    merge_tolerance: f64,
    self_intersections: bool,
    fill_holes: bool,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<i64>>, Bound<'py, PyArray1<i64>>, Bound<'py, PyDict>)> {
    if !(merge_tolerance >= 0.0 && merge_tolerance.is_finite()) {
        return Err(MeccanoError::new_err(format!("merge_tolerance must be a finite number >= 0, got {merge_tolerance}")));
    }
    let v = points(&points_, "points")?;
    let f = raw_faces(&faces)?;
    let opts = IntakeOptions { merge_tolerance, self_intersections, fill_holes };
    let out = py.detach(|| run_intake(&v, &f, &opts));
    let map: Vec<i64> = out.input_vertex.iter().map(|&i| if i == u32::MAX { -1 } else { i as i64 }).collect();
    Ok((points_array(py, &out.surface.v), faces_array(py, &out.surface.f), map.into_pyarray(py), report_dict(py, &out.report)?))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_obj, m)?)?;
    m.add_function(wrap_pyfunction!(read_off, m)?)?;
    m.add_function(wrap_pyfunction!(split_quads, m)?)?;
    m.add_function(wrap_pyfunction!(intake, m)?)?;
    Ok(())
}
