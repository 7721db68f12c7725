//! Conversions between numpy arrays and the core's plain arrays, with typed errors.

use crate::MeccanoError;
use meccano_core::geometry::Point3;
use numpy::{PyReadonlyArray2};
use pyo3::prelude::*;

pub fn core_err(e: meccano_core::MeccanoError) -> PyErr {
    match &e {
        // The defect's name goes along, so Python raises the matching named error.
        meccano_core::MeccanoError::Polycube { defect, .. } => crate::PolycubeError::new_err((e.to_string(), defect.name())),
        meccano_core::MeccanoError::UntanglingFailed { .. } => crate::UntanglingError::new_err(e.to_string()),
        meccano_core::MeccanoError::ElementBudgetExceeded { .. } => crate::ElementBudgetError::new_err(e.to_string()),
        _ => MeccanoError::new_err(e.to_string()),
    }
}

fn shape_err(what: &str, expected: &str, shape: &[usize]) -> PyErr {
    MeccanoError::new_err(format!("{what} must be {expected}, got shape {shape:?}"))
}

/// `points`: #P by 3 float64.
pub fn points(a: &PyReadonlyArray2<'_, f64>, what: &str) -> PyResult<Vec<Point3>> {
    let v = a.as_array();
    if v.ncols() != 3 {
        return Err(shape_err(what, "an N by 3 array", v.shape()));
    }
    Ok(v.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
}

/// An #E by K index array (int64) into `n` vertices.
pub fn indices<const K: usize>(a: &PyReadonlyArray2<'_, i64>, what: &'static str, n: usize) -> PyResult<Vec<[u32; K]>> {
    let v = a.as_array();
    if v.ncols() != K {
        return Err(shape_err(what, &format!("an N by {K} integer array"), v.shape()));
    }
    let mut out = Vec::with_capacity(v.nrows());
    for (e, r) in v.rows().into_iter().enumerate() {
        let mut t = [0u32; K];
        for k in 0..K {
            let i = r[k];
            if i < 0 || i as usize >= n {
                return Err(core_err(meccano_core::MeccanoError::IndexOutOfRange {
                    what,
                    element: e,
                    vertex: i as u64,
                    n_vertices: n,
                }));
            }
            t[k] = i as u32;
        }
        out.push(t);
    }
    Ok(out)
}

pub fn flat<const K: usize>(rows: &[[f64; K]]) -> Vec<f64> {
    rows.iter().flatten().copied().collect()
}
