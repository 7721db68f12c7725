//! Bindings of `meccano_core::bisection`: a refinement forest held by Python, numpy arrays in
//! and out. Element and node ids are forest ids (stable while the element / node lives).

use crate::convert::{core_err, indices, points};
use crate::MeccanoError as PyMeccanoError;
use meccano_core::bisection::macro_check::DEFAULT_CHECK_GENERATIONS;
use meccano_core::bisection::{check_macro, BisectionError, Forest, Polycube, NONE};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn err(e: BisectionError) -> PyErr {
    core_err(e.into())
}

fn ids_or_minus_one(v: impl Iterator<Item = u32>) -> Vec<i64> {
    v.map(|x| if x == NONE { -1 } else { x as i64 }).collect()
}

fn leaf_ids(f: &Forest, a: &PyReadonlyArray1<'_, i64>) -> PyResult<Vec<u32>> {
    a.as_array()
        .iter()
        .map(|&e| {
            if e < 0 {
                Err(PyMeccanoError::new_err(format!("element id {e} is negative")))
            } else {
                f.check_leaf(e as u64).map_err(err)
            }
        })
        .collect()
}

fn array2<T: numpy::Element>(py: Python<'_>, rows: usize, cols: usize, flat: Vec<T>) -> Bound<'_, PyArray2<T>> {
    Array2::from_shape_vec((rows, cols), flat).expect("rows by cols").into_pyarray(py)
}

/// A Kossaczky refinement forest (see `meccano.bisection.RefinementForest`).
#[pyclass(name = "BisectionForest", module = "meccano._core")]
pub struct PyForest {
    forest: Forest,
    polycube: Option<Polycube>,
}

#[pymethods]
impl PyForest {
    /// Forest on a polycube: cubes is #C by 3 integer minimum corners.
    #[staticmethod]
    fn from_polycube(cubes: PyReadonlyArray2<'_, i64>) -> PyResult<PyForest> {
        let v = cubes.as_array();
        if v.ncols() != 3 {
            return Err(PyMeccanoError::new_err(format!("cubes must be an N by 3 integer array, got shape {:?}", v.shape())));
        }
        let mut c = Vec::with_capacity(v.nrows());
        for r in v.rows() {
            // Saturate: Polycube::new rejects anything beyond 2^20 with the cube's index.
            c.push([0, 1, 2].map(|k| r[k].clamp(i32::MIN as i64, i32::MAX as i64) as i32));
        }
        let pc = Polycube::new(&c).map_err(err)?;
        Ok(PyForest { forest: pc.forest(), polycube: Some(pc) })
    }

    /// Forest on a user macro mesh (points #P by 3, tets #T by 4 in ALBERTA order, types #T),
    /// checked structurally and over `check_generations` uniform bisections.
    #[staticmethod]
    #[pyo3(signature = (points_, tets, types, check_generations=DEFAULT_CHECK_GENERATIONS))]
    fn from_macro(
        py: Python<'_>,
        points_: PyReadonlyArray2<'_, f64>,
        tets: PyReadonlyArray2<'_, i64>,
        types: PyReadonlyArray1<'_, i64>,
        check_generations: u32,
    ) -> PyResult<PyForest> {
        let p = points(&points_, "points")?;
        let t = indices::<4>(&tets, "tetrahedron", p.len())?;
        let ty: Vec<u8> = types
            .as_array()
            .iter()
            .enumerate()
            .map(|(e, &x)| {
                u8::try_from(x).map_err(|_| {
                    PyMeccanoError::new_err(format!("macro element {e} has type {x}, but types must be 0, 1 or 2"))
                })
            })
            .collect::<PyResult<_>>()?;
        let m = py.detach(|| check_macro(&p, &t, &ty, check_generations)).map_err(err)?;
        Ok(PyForest { forest: Forest::new(&m), polycube: None })
    }

    #[getter]
    fn n_leaves(&self) -> usize {
        self.forest.n_leaves()
    }
    #[getter]
    fn n_nodes(&self) -> usize {
        self.forest.n_nodes()
    }
    #[getter]
    fn n_macro_elements(&self) -> usize {
        self.forest.n_macro_elements()
    }
    #[getter]
    fn n_element_slots(&self) -> usize {
        self.forest.n_element_slots()
    }
    #[getter]
    fn is_polycube(&self) -> bool {
        self.polycube.is_some()
    }
    /// Heap bytes held by the forest.
    fn memory_bytes(&self) -> usize {
        self.forest.memory_bytes()
    }

    /// Leaf ids (#T int64, increasing = the rows of leaf_mesh).
    fn leaves<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let l = py.detach(|| self.forest.leaves());
        l.into_iter().map(|x| x as i64).collect::<Vec<_>>().into_pyarray(py)
    }

    /// (points #P by 3, tets #T by 4 positively oriented, leaf_ids #T, parent #T (-1 for macro
    /// elements), level #T uint8, node_ids #P).
    #[allow(clippy::type_complexity)]
    fn leaf_mesh<'py>(
        &self,
        py: Python<'py>,
    ) -> (
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<i64>>,
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray1<u8>>,
        Bound<'py, PyArray1<i64>>,
    ) {
        let (m, flat_p, flat_t) = py.detach(|| {
            let m = self.forest.leaf_mesh();
            let fp: Vec<f64> = m.points.iter().flatten().copied().collect();
            let ft: Vec<i64> = m.tets.iter().flatten().map(|&v| v as i64).collect();
            (m, fp, ft)
        });
        (
            array2(py, m.points.len(), 3, flat_p),
            array2(py, m.tets.len(), 4, flat_t),
            m.leaf_ids.iter().map(|&x| x as i64).collect::<Vec<_>>().into_pyarray(py),
            ids_or_minus_one(m.parent.iter().copied()).into_pyarray(py),
            m.level.into_pyarray(py),
            m.node_ids.iter().map(|&x| x as i64).collect::<Vec<_>>().into_pyarray(py),
        )
    }

    /// Bisect the given leaves `times` times (plus the conforming closure); returns the new
    /// leaf ids (increasing).
    #[pyo3(signature = (leaves, times=1))]
    fn refine<'py>(&mut self, py: Python<'py>, leaves: PyReadonlyArray1<'py, i64>, times: u32) -> PyResult<Bound<'py, PyArray1<i64>>> {
        let marked = leaf_ids(&self.forest, &leaves)?;
        let forest = &mut self.forest;
        let new = py.detach(|| forest.refine_times(&marked, times, &mut ())).map_err(err)?;
        Ok(new.into_iter().map(|x| x as i64).collect::<Vec<_>>().into_pyarray(py))
    }

    /// Allow the given leaves to be coarsened, up to `levels` generations; returns a dict
    /// (removed_leaves, removed_nodes, merged_parents).
    #[pyo3(signature = (leaves, levels=1))]
    fn coarsen<'py>(&mut self, py: Python<'py>, leaves: PyReadonlyArray1<'py, i64>, levels: u32) -> PyResult<Bound<'py, PyDict>> {
        let marked = leaf_ids(&self.forest, &leaves)?;
        let forest = &mut self.forest;
        let r = py.detach(|| forest.coarsen(&marked, levels)).map_err(err)?;
        let d = PyDict::new(py);
        d.set_item("removed_leaves", r.removed_leaves)?;
        d.set_item("removed_nodes", r.removed_nodes)?;
        d.set_item("merged_parents", r.merged_parents.into_iter().map(|x| x as i64).collect::<Vec<_>>().into_pyarray(py))?;
        Ok(d)
    }

    /// Per-node data (#P by k, rows = leaf_mesh points), interpolated on refinement.
    fn set_node_data(&mut self, data: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        let v = data.as_array();
        let flat: Vec<f64> = v.iter().copied().collect();
        self.forest.set_node_data(v.ncols(), &flat).map_err(err)
    }
    fn node_data<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let d = self.forest.node_data();
        array2(py, self.forest.n_nodes(), self.forest.node_data_dim(), d)
    }

    /// Boundary faces of the leaf mesh: (faces #B by 3 outward, into leaf_mesh points; leaf #B;
    /// local_face #B (in the leaf's leaf_mesh vertex order); macro_element #B; cube #B and
    /// cube_face #B (0:-x 1:+x 2:-y 3:+y 4:-z 5:+z), both -1 unless built from a polycube).
    #[allow(clippy::type_complexity)]
    fn boundary_faces<'py>(
        &self,
        py: Python<'py>,
    ) -> (
        Bound<'py, PyArray2<i64>>,
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray1<u8>>,
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray1<i64>>,
    ) {
        let f = &self.forest;
        let pc = &self.polycube;
        let (faces, cube, dir) = py.detach(|| {
            let faces = f.boundary_faces();
            let (cube, dir): (Vec<i64>, Vec<i64>) = match pc {
                Some(pc) => faces.iter().map(|b| {
                    let (c, d) = pc.cube_face(f, b);
                    (c as i64, d as i64)
                }).unzip(),
                None => (vec![-1; faces.len()], vec![-1; faces.len()]),
            };
            (faces, cube, dir)
        });
        let compact = f.compact_node_index();
        let flat: Vec<i64> = faces.iter().flat_map(|b| b.nodes.map(|n| compact[n as usize] as i64)).collect();
        (
            array2(py, faces.len(), 3, flat),
            faces.iter().map(|b| b.leaf as i64).collect::<Vec<_>>().into_pyarray(py),
            faces.iter().map(|b| b.local_face).collect::<Vec<_>>().into_pyarray(py),
            faces.iter().map(|b| b.macro_element as i64).collect::<Vec<_>>().into_pyarray(py),
            cube.into_pyarray(py),
            dir.into_pyarray(py),
        )
    }

    /// Ancestors of element `e`, parent first, macro element last.
    fn ancestors(&self, e: i64) -> PyResult<Vec<i64>> {
        if e < 0 || !self.forest.exists(e as u32) || e as usize >= self.forest.n_element_slots() {
            return Err(PyMeccanoError::new_err(format!("element {e} does not exist")));
        }
        Ok(self.forest.ancestors(e as u32).into_iter().map(|x| x as i64).collect())
    }

    /// ALBERTA-ordered vertices (forest node ids) and type of element `e`.
    fn element(&self, e: i64) -> PyResult<([i64; 4], u8, u8)> {
        if e < 0 || e as usize >= self.forest.n_element_slots() || !self.forest.exists(e as u32) {
            return Err(PyMeccanoError::new_err(format!("element {e} does not exist")));
        }
        let e = e as u32;
        Ok((self.forest.vertices(e).map(|v| v as i64), self.forest.element_type(e), self.forest.level(e)))
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyForest>()?;
    Ok(())
}
