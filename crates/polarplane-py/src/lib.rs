//! polarplane._core: the thin PyO3 layer over polarplane-core.
//!
//! Each submodule converts numpy arrays in and out for one part of the core and
//! registers its functions here. No physics lives in this crate.

use pyo3::prelude::*;

mod dome;
mod errors;
mod orientation;
mod plant;
mod polar_plane;
mod raycast;
mod render;
mod shadow;
mod visibility;

use errors::PyResultExt;

/// Raises the Python exception that a core error of `kind` maps to; used by
/// the tests of the error mapping.
#[pyfunction]
fn _raise_core_error(kind: &str) -> PyResult<()> {
    use polarplane_core::Error;
    let err = match kind {
        "parameter" => Error::parameter("rings", "must lie in [1, 4096], got 0"),
        "geometry" => Error::geometry("leaf", 7, "has zero area"),
        "parse" => Error::Parse {
            line: 3,
            column: 5,
            message: "expected '->'".into(),
        },
        "limit" => Error::Limit {
            message: "derivation would exceed 1000 modules".into(),
        },
        _ => Error::Interrupted,
    };
    polarplane_core::Result::<()>::Err(err).py_err()
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", polarplane_core::VERSION)?;
    m.add(
        "MAX_MASK_SAMPLES",
        polarplane_core::illumination::MAX_MASK_SAMPLES,
    )?;
    m.add(
        "MAX_TABLE_SAMPLES",
        polarplane_core::orientation::MAX_SAMPLES,
    )?;
    m.add_function(wrap_pyfunction!(_raise_core_error, m)?)?;
    dome::register(m)?;
    polar_plane::register(m)?;
    orientation::register(m)?;
    plant::register(m)?;
    raycast::register(m)?;
    render::register(m)?;
    shadow::register(m)?;
    visibility::register(m)?;
    Ok(())
}
