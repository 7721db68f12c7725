//! Bindings of `meccano_core::mesher::adaptive_mesh`: the adaptable meccano mesh held by
//! Python (`meccano.AdaptiveMesh` wraps it). Marks are validated in Python; this layer checks
//! shapes again and converts.

use crate::convert::{core_err, flat};
use crate::MeccanoError as PyMeccanoError;
use meccano_core::bisection::ForestRaw;
use meccano_core::geometry::Point3;
use meccano_core::mesher::adaptive_mesh::{AdaptReport, AdaptiveMesh, SavedMesh};
use meccano_core::mesher::surface_map::SurfaceMap;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

#[pyclass(name = "AdaptiveMesh", module = "meccano._core")]
pub struct PyAdaptiveMesh {
    pub mesh: AdaptiveMesh,
}

fn arr3<'py>(py: Python<'py>, rows: &[Point3]) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_vec((rows.len(), 3), flat(rows)).expect("n by 3").into_pyarray(py)
}

fn arr_u32<'py, const K: usize>(py: Python<'py>, rows: &[[u32; K]]) -> Bound<'py, PyArray2<i64>> {
    Array2::from_shape_vec((rows.len(), K), rows.iter().flatten().map(|&x| x as i64).collect()).expect("n by K").into_pyarray(py)
}

fn report<'py>(py: Python<'py>, r: &AdaptReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("created_nodes", r.created_nodes)?;
    d.set_item("removed_nodes", r.removed_nodes)?;
    d.set_item("restored_nodes", r.restored_nodes)?;
    d.set_item("bad_before", r.bad_before)?;
    d.set_item("bad_after", r.bad_after)?;
    d.set_item("inverted_after", r.inverted_after)?;
    d.set_item("repair_nodes", r.repair_nodes)?;
    d.set_item("repair_tets", r.repair_tets)?;
    d.set_item("seconds_forest", r.seconds_forest)?;
    d.set_item("seconds_layer", r.seconds_layer)?;
    d.set_item("seconds_transfer", r.seconds_transfer)?;
    d.set_item("seconds_quality", r.seconds_quality)?;
    d.set_item("seconds_smooth_new", r.seconds_smooth_new)?;
    d.set_item("seconds_repair", r.seconds_repair)?;
    d.set_item("seconds_total", r.seconds_total)?;
    Ok(d)
}

fn marks_vec(a: &PyReadonlyArray1<'_, i64>) -> PyResult<Vec<u32>> {
    a.as_array()
        .iter()
        .enumerate()
        .map(|(t, &m)| {
            if m < 0 {
                Err(PyMeccanoError::new_err(format!("marks[{t}] = {m} is negative")))
            } else {
                Ok(m.min(u32::MAX as i64) as u32)
            }
        })
        .collect()
}

fn get<'py, T: FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<T> {
    match d.get_item(key)? {
        Some(v) => v.extract::<T>().map_err(|e| PyMeccanoError::new_err(format!("saved meccano mesh: field {key}: {}", Into::<PyErr>::into(e)))),
        None => Err(PyMeccanoError::new_err(format!("saved meccano mesh: field {key} is missing"))),
    }
}

fn rows<const K: usize, T: Copy + Default>(v: Vec<T>, what: &str) -> PyResult<Vec<[T; K]>> {
    if v.len() % K != 0 {
        return Err(PyMeccanoError::new_err(format!("saved meccano mesh: field {what} has {} values, not a multiple of {K}", v.len())));
    }
    Ok(v.chunks_exact(K).map(|c| std::array::from_fn(|i| c[i])).collect())
}

#[pymethods]
impl PyAdaptiveMesh {
    #[staticmethod]
    fn unit_box(lo: [f64; 3], hi: [f64; 3], level: u32) -> PyResult<PyAdaptiveMesh> {
        Ok(PyAdaptiveMesh { mesh: AdaptiveMesh::unit_box(lo, hi, level).map_err(core_err)? })
    }

    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arr3(py, &self.mesh.points)
    }
    #[getter]
    fn unit<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arr3(py, &self.mesh.unit)
    }
    #[getter]
    fn parametric<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        arr3(py, &self.mesh.parametric)
    }
    #[getter]
    fn tets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        arr_u32(py, &self.mesh.tets)
    }
    #[getter]
    fn boundary<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        Array1::from_vec(self.mesh.boundary.clone()).into_pyarray(py)
    }
    #[getter]
    fn level<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.mesh.levels().into_iter().map(|x| x as i64).collect::<Vec<_>>().into_pyarray(py)
    }
    #[getter]
    fn leaf_of_tet<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.mesh.leaf_of_tet.iter().map(|&x| x as i64).collect::<Vec<_>>().into_pyarray(py)
    }
    #[getter]
    fn node_keys<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        let k: Vec<[u32; 4]> = self.mesh.keys.iter().map(|k| k.encode()).collect();
        arr_u32(py, &k)
    }
    #[getter]
    fn diagonal(&self) -> f64 {
        self.mesh.diagonal
    }
    #[getter]
    fn has_surface(&self) -> bool {
        self.mesh.surface_map().is_some()
    }
    #[getter]
    fn repair_q1(&self) -> f64 {
        self.mesh.options.repair_q1
    }
    #[setter]
    fn set_repair_q1(&mut self, q: f64) -> PyResult<()> {
        if !(0.0..=1.0).contains(&q) {
            return Err(PyMeccanoError::new_err(format!("repair_q1 must be in [0, 1], got {q}")));
        }
        self.mesh.options.repair_q1 = q;
        Ok(())
    }
    #[getter]
    fn repair_rings(&self) -> usize {
        self.mesh.options.rings
    }
    #[setter]
    fn set_repair_rings(&mut self, r: usize) {
        self.mesh.options.rings = r;
    }
    #[getter]
    fn smooth_old_rings(&self) -> usize {
        self.mesh.options.smooth_old_rings
    }
    #[setter]
    fn set_smooth_old_rings(&mut self, r: usize) {
        self.mesh.options.smooth_old_rings = r;
    }
    /// The input surface Pi maps onto (v #V by 3, f #F by 3), or None for the box.
    fn surface<'py>(&self, py: Python<'py>) -> Option<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<i64>>)> {
        self.mesh.surface_map().map(|m| (arr3(py, &m.v), arr_u32(py, &m.f)))
    }

    #[pyo3(signature = (marks, data=None))]
    fn refine<'py>(&mut self, py: Python<'py>, marks: PyReadonlyArray1<'py, i64>, data: Option<PyReadonlyArray2<'py, f64>>) -> PyResult<(Option<Bound<'py, PyArray2<f64>>>, Bound<'py, PyDict>)> {
        self.adapt(py, marks, data, true)
    }

    #[pyo3(signature = (marks, data=None))]
    fn coarsen<'py>(&mut self, py: Python<'py>, marks: PyReadonlyArray1<'py, i64>, data: Option<PyReadonlyArray2<'py, f64>>) -> PyResult<(Option<Bound<'py, PyArray2<f64>>>, Bound<'py, PyDict>)> {
        self.adapt(py, marks, data, false)
    }

    /// #T generations between each tetrahedron's leaf and its nearest ancestor among `leaves`.
    fn generations_below<'py>(&self, py: Python<'py>, leaves: PyReadonlyArray1<'py, i64>) -> Bound<'py, PyArray1<i64>> {
        let l: Vec<u32> = leaves.as_array().iter().filter(|&&x| x >= 0 && x <= u32::MAX as i64).map(|&x| x as u32).collect();
        self.mesh.generations_below(&l).into_iter().map(|x| x as i64).collect::<Vec<_>>().into_pyarray(py)
    }

    /// Everything loading needs, as a dict of flat numpy arrays and numbers.
    fn saved<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.mesh.to_saved();
        let d = PyDict::new(py);
        let f = &s.forest;
        d.set_item("forest_coords", flat(&f.coords).into_pyarray(py))?;
        d.set_item("forest_node_edge", f.node_edge.iter().flatten().copied().collect::<Vec<u32>>().into_pyarray(py))?;
        d.set_item("forest_node_alive", f.node_alive.iter().map(|&b| b as u8).collect::<Vec<u8>>().into_pyarray(py))?;
        d.set_item("forest_n_macro_nodes", f.n_macro_nodes)?;
        d.set_item("forest_verts", f.verts.iter().flatten().copied().collect::<Vec<u32>>().into_pyarray(py))?;
        d.set_item("forest_neigh", f.neigh.iter().flatten().copied().collect::<Vec<u32>>().into_pyarray(py))?;
        d.set_item("forest_parent", f.parent.clone().into_pyarray(py))?;
        d.set_item("forest_child", f.child.clone().into_pyarray(py))?;
        d.set_item("forest_info", f.info.clone().into_pyarray(py))?;
        d.set_item("forest_level", f.level.clone().into_pyarray(py))?;
        d.set_item("forest_n_macro", f.n_macro)?;
        if let Some(m) = &s.map {
            d.set_item("map_origin", m.origin.to_vec())?;
            d.set_item("map_edge", m.edge)?;
            d.set_item("map_v", flat(&m.v).into_pyarray(py))?;
            d.set_item("map_f", m.f.iter().flatten().copied().collect::<Vec<u32>>().into_pyarray(py))?;
            d.set_item("map_label", m.label.clone().into_pyarray(py))?;
            d.set_item("map_uvw", flat(&m.uvw).into_pyarray(py))?;
        }
        if let Some((lo, hi)) = s.frame {
            d.set_item("box_lo", lo.to_vec())?;
            d.set_item("box_hi", hi.to_vec())?;
        }
        d.set_item("points", flat(&s.points).into_pyarray(py))?;
        d.set_item("unit", flat(&s.unit).into_pyarray(py))?;
        d.set_item("parametric", flat(&s.parametric).into_pyarray(py))?;
        d.set_item("keys", s.keys.iter().flatten().copied().collect::<Vec<u32>>().into_pyarray(py))?;
        d.set_item("born", s.born.clone().into_pyarray(py))?;
        d.set_item("generation", s.generation)?;
        d.set_item("diagonal", s.diagonal)?;
        d.set_item("repair_q1", s.repair_q1)?;
        d.set_item("repair_rings", s.rings)?;
        Ok(d)
    }

    /// The mesh from the dict [`saved`] gives (numpy arrays may have any shape; they are read
    /// flat). A missing field or an inconsistent state is a MeccanoError naming it.
    #[staticmethod]
    fn from_saved(d: &Bound<'_, PyDict>) -> PyResult<PyAdaptiveMesh> {
        let p3 = |key: &str| -> PyResult<Vec<Point3>> { rows::<3, f64>(get::<Vec<f64>>(d, key)?, key) };
        let forest = ForestRaw {
            coords: p3("forest_coords")?,
            node_edge: rows::<2, u32>(get(d, "forest_node_edge")?, "forest_node_edge")?,
            node_alive: get::<Vec<u8>>(d, "forest_node_alive")?.into_iter().map(|b| b != 0).collect(),
            n_macro_nodes: get(d, "forest_n_macro_nodes")?,
            verts: rows::<4, u32>(get(d, "forest_verts")?, "forest_verts")?,
            neigh: rows::<4, u32>(get(d, "forest_neigh")?, "forest_neigh")?,
            parent: get(d, "forest_parent")?,
            child: get(d, "forest_child")?,
            info: get(d, "forest_info")?,
            level: get(d, "forest_level")?,
            n_macro: get(d, "forest_n_macro")?,
        };
        let map = if d.contains("map_v")? {
            let o: Vec<f64> = get(d, "map_origin")?;
            if o.len() != 3 {
                return Err(PyMeccanoError::new_err("saved meccano mesh: map_origin must have 3 values"));
            }
            Some(
                SurfaceMap::new([o[0], o[1], o[2]], get(d, "map_edge")?, p3("map_v")?, rows::<3, u32>(get(d, "map_f")?, "map_f")?, get(d, "map_label")?, p3("map_uvw")?)
                    .map_err(core_err)?,
            )
        } else {
            None
        };
        let frame = if d.contains("box_lo")? {
            let (lo, hi): (Vec<f64>, Vec<f64>) = (get(d, "box_lo")?, get(d, "box_hi")?);
            if lo.len() != 3 || hi.len() != 3 {
                return Err(PyMeccanoError::new_err("saved meccano mesh: box_lo and box_hi must have 3 values each"));
            }
            Some(([lo[0], lo[1], lo[2]], [hi[0], hi[1], hi[2]]))
        } else {
            None
        };
        let s = SavedMesh {
            forest,
            map,
            frame,
            points: p3("points")?,
            unit: p3("unit")?,
            parametric: p3("parametric")?,
            keys: rows::<4, u32>(get(d, "keys")?, "keys")?,
            born: get(d, "born")?,
            generation: get(d, "generation")?,
            diagonal: get(d, "diagonal")?,
            repair_q1: get(d, "repair_q1")?,
            rings: get(d, "repair_rings")?,
        };
        Ok(PyAdaptiveMesh { mesh: AdaptiveMesh::from_saved(s).map_err(core_err)? })
    }
}

impl PyAdaptiveMesh {
    fn adapt<'py>(&mut self, py: Python<'py>, marks: PyReadonlyArray1<'py, i64>, data: Option<PyReadonlyArray2<'py, f64>>, refine: bool) -> PyResult<(Option<Bound<'py, PyArray2<f64>>>, Bound<'py, PyDict>)> {
        let m = marks_vec(&marks)?;
        let (values, k) = match &data {
            Some(a) => {
                let k = a.shape()[1];
                (a.as_array().iter().copied().collect::<Vec<f64>>(), k)
            }
            None => (Vec::new(), 0),
        };
        let d = data.as_ref().map(|_| (values.as_slice(), k));
        let mesh = &mut self.mesh;
        let (out, rep) = py.detach(|| if refine { mesh.refine(&m, d) } else { mesh.coarsen(&m, d) }).map_err(core_err)?;
        let out = out.map(|v| Array2::from_shape_vec((v.len() / k.max(1), k), v).expect("rows by k").into_pyarray(py));
        Ok((out, report(py, &rep)?))
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyAdaptiveMesh>()?;
    Ok(())
}
