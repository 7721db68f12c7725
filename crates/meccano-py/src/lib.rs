//! The `meccano._core` extension module: numpy arrays in, numpy arrays out.
//! The Python package (`python/meccano`) wraps these in the public API; nothing here is meant
//! to be called by users directly. One file per engine module.

use pyo3::prelude::*;

mod adaptive;
mod bisection;
mod convert;
mod fem;
mod mesh;
mod quality;
mod param;
mod sus;
mod surface;
mod tspline;

pyo3::create_exception!(_core, MeccanoError, pyo3::exceptions::PyValueError, "Invalid input to a meccano operation.");
pyo3::create_exception!(_core, PolycubeError, MeccanoError, "A polycube meccano, or a map onto it, that cannot be used: args (message, kind).");
pyo3::create_exception!(_core, UntanglingError, MeccanoError, "Elements stay inverted after untangling; the mesh is not returned (an adapt leaves the mesh unchanged).");
pyo3::create_exception!(_core, ElementBudgetError, MeccanoError, "The refinement passed its element budget (max_elements) before meeting the tolerance; no mesh is made.");

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("MeccanoError", m.py().get_type::<MeccanoError>())?;
    m.add("PolycubeError", m.py().get_type::<PolycubeError>())?;
    m.add("UntanglingError", m.py().get_type::<UntanglingError>())?;
    m.add("ElementBudgetError", m.py().get_type::<ElementBudgetError>())?;
    quality::register(m)?;
    bisection::register(m)?;
    param::register(m)?;
    sus::register(m)?;
    surface::register(m)?;
    mesh::register(m)?;
    fem::register(m)?;
    adaptive::register(m)?;
    tspline::register(m)?;
    Ok(())
}
