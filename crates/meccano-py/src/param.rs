//! Bindings of `meccano_core::param`: the cube map of a genus-0 surface and its inverse Pi.

use crate::convert::{core_err, flat, indices, points};
use meccano_core::param::distortion::Spread;
use meccano_core::param::{parameterize, CubeMap, CubePlacement, ParamOptions};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn arr2<'py, T: numpy::Element>(py: Python<'py>, rows: usize, cols: usize, data: Vec<T>) -> Bound<'py, PyArray2<T>> {
    numpy::ndarray::Array2::from_shape_vec((rows, cols), data).expect("rows by cols").into_pyarray(py)
}

/// A validated one-to-one map of a surface onto the boundary of a cube.
#[pyclass(name = "CubeMapCore", module = "meccano._core", frozen)]
pub struct PyCubeMap {
    inner: CubeMap,
}

#[pymethods]
impl PyCubeMap {
    /// Lower corner of the cube (3,).
    #[getter]
    fn origin(&self) -> [f64; 3] {
        self.inner.origin
    }
    #[getter]
    fn edge(&self) -> f64 {
        self.inner.edge
    }
    #[getter]
    fn n_input(&self) -> usize {
        self.inner.n_input
    }
    /// Refined surface vertices (#V' by 3; the input vertices first).
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arr2(py, self.inner.v.len(), 3, flat(&self.inner.v))
    }
    /// Refined triangles (#F' by 3).
    fn triangles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        let d: Vec<i64> = self.inner.f.iter().flatten().map(|&i| i as i64).collect();
        arr2(py, self.inner.f.len(), 3, d)
    }
    /// Input triangle of each refined triangle (#F').
    fn parents<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.inner.parent.iter().map(|&i| i as i64).collect::<Vec<_>>().into_pyarray(py)
    }
    /// Cube face (0..6: -x, +x, -y, +y, -z, +z) of each refined triangle (#F').
    fn labels<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u8>> {
        self.inner.label.clone().into_pyarray(py)
    }
    /// Cube-boundary position of every refined vertex, user coordinates (#V' by 3).
    fn cube_points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = self.inner.cube_points();
        arr2(py, p.len(), 3, flat(&p))
    }
    /// Unit-cube position of every refined vertex (#V' by 3).
    fn unit_points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arr2(py, self.inner.uvw.len(), 3, flat(&self.inner.uvw))
    }
    /// Corner vertex of each cube corner (8; index = x + 2y + 4z).
    fn corners(&self) -> [u32; 8] {
        self.inner.corners
    }
    /// Pi: cube-boundary points (#P by 3) -> (surface points #P by 3, input triangle ids #P).
    fn pi<'py>(&self, py: Python<'py>, pts: PyReadonlyArray2<'py, f64>) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<i64>>)> {
        // Contiguous input (what the Python wrapper passes) is read without a per-row walk.
        let q: Vec<[f64; 3]> = match pts.as_slice() {
            Ok(flat) if pts.as_array().ncols() == 3 => flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
            _ => points(&pts, "points")?,
        };
        let (x, t) = py.detach(|| self.inner.pi(&q)).map_err(core_err)?;
        let n = x.len();
        Ok((arr2(py, n, 3, flat(&x)), t.into_iter().map(|i| i as i64).collect::<Vec<_>>().into_pyarray(py)))
    }
    fn is_bijective(&self) -> bool {
        self.inner.is_bijective()
    }
    /// Validation per patch: list of dicts.
    fn checks<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.inner
            .checks
            .iter()
            .map(|c| {
                let d = PyDict::new(py);
                d.set_item("face", c.face)?;
                d.set_item("triangles", c.triangles)?;
                d.set_item("flipped", c.flipped)?;
                d.set_item("degenerate", c.degenerate)?;
                d.set_item("boundary_ok", c.boundary_ok)?;
                d.set_item("area", c.area)?;
                d.set_item("bijective", c.is_bijective())?;
                Ok(d)
            })
            .collect()
    }
    /// Distortion per patch (faces 0..6) and overall (last): list of dicts.
    fn distortion<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let spread = |s: &Spread| -> PyResult<Bound<'py, PyDict>> {
            let d = PyDict::new(py);
            for (k, x) in [("min", s.min), ("q01", s.q01), ("q50", s.q50), ("q99", s.q99), ("max", s.max), ("mean", s.mean)] {
                d.set_item(k, x)?;
            }
            Ok(d)
        };
        self.inner
            .distortion()
            .iter()
            .map(|x| {
                let d = PyDict::new(py);
                d.set_item("face", x.face)?;
                d.set_item("triangles", x.triangles)?;
                d.set_item("area_fraction", x.area_fraction)?;
                d.set_item("area_ratio", spread(&x.area_ratio)?)?;
                d.set_item("conformal", spread(&x.conformal)?)?;
                Ok(d)
            })
            .collect()
    }
    /// How the construction went.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.inner.stats;
        let d = PyDict::new(py);
        d.set_item("sphere_steps", s.sphere_steps)?;
        d.set_item("sphere_roundness", s.sphere_roundness)?;
        d.set_item("sphere_mirrored", s.sphere_mirrored)?;
        d.set_item("sphere_flipped", s.sphere_flipped)?;
        d.set_item("splits", s.splits)?;
        d.set_item("rejected_labellings", s.rejected_labellings)?;
        d.set_item("labelling", s.labelling)?;
        d.set_item("uniform_fallback", s.uniform_fallback.iter().map(|&x| x as u32).collect::<Vec<_>>())?;
        d.set_item("seconds_sphere", s.seconds_sphere)?;
        d.set_item("seconds_patches", s.seconds_patches)?;
        d.set_item("seconds_solve", s.seconds_solve)?;
        d.set_item("orientations_solved", s.orientations_solved)?;
        d.set_item("mean_conformal_distortion", s.mean_conformal_distortion)?;
        d.set_item("seconds_index", s.seconds_index)?;
        d.set_item("rotation", self.inner.rotation.to_vec())?;
        Ok(d)
    }
}

/// Parameterizes a closed genus-0 surface onto a cube's boundary.
#[pyfunction]
#[pyo3(signature = (vertices, triangles, center=None, edge=None))]
fn cube_map<'py>(py: Python<'py>, vertices: PyReadonlyArray2<'py, f64>, triangles: PyReadonlyArray2<'py, i64>, center: Option<[f64; 3]>, edge: Option<f64>) -> PyResult<PyCubeMap> {
    let v = points(&vertices, "vertices")?;
    let f = indices::<3>(&triangles, "triangle", v.len())?;
    let opts = ParamOptions { cube: CubePlacement { center, edge }, ..Default::default() };
    let inner = py.detach(|| parameterize(&v, &f, &opts)).map_err(core_err)?;
    Ok(PyCubeMap { inner })
}

/// The source side of the minimum s-t cut (`meccano_core::param::min_cut`): node i has
/// capacity from_source[i] from s and to_sink[i] to t; arc k runs tails[k] -> heads[k] with
/// capacity caps[k]. Returns a bool per node.
#[pyfunction]
fn min_cut_source_side<'py>(py: Python<'py>, from_source: PyReadonlyArray1<'py, i64>, to_sink: PyReadonlyArray1<'py, i64>, tails: PyReadonlyArray1<'py, i64>,
                            heads: PyReadonlyArray1<'py, i64>, caps: PyReadonlyArray1<'py, i64>) -> PyResult<Bound<'py, PyArray1<bool>>> {
    let (s, t) = (from_source.as_array(), to_sink.as_array());
    let (a, b, c) = (tails.as_array(), heads.as_array(), caps.as_array());
    let n = s.len();
    if t.len() != n || b.len() != a.len() || c.len() != a.len() {
        return Err(crate::MeccanoError::new_err("min_cut_source_side: terminal capacities per node, and tails, heads, caps per arc, must have matching lengths"));
    }
    if s.iter().chain(t.iter()).chain(c.iter()).any(|&x| x < 0) || a.iter().chain(b.iter()).any(|&i| i < 0 || i as usize >= n) {
        return Err(crate::MeccanoError::new_err("min_cut_source_side: capacities must be >= 0 and arc ends nodes"));
    }
    let (s, t) = (s.to_vec(), t.to_vec());
    let arcs: Vec<(u32, u32, i64)> = a.iter().zip(b.iter()).zip(c.iter()).map(|((&x, &y), &z)| (x as u32, y as u32, z)).collect();
    let side = py.detach(|| meccano_core::param::min_cut::source_side(&s, &t, &arcs));
    Ok(side.into_pyarray(py))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(min_cut_source_side, m)?)?;
    m.add_class::<PyCubeMap>()?;
    m.add_function(wrap_pyfunction!(cube_map, m)?)?;
    Ok(())
}
