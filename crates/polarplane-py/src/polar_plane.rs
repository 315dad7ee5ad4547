//! Binding of the polar plane (`polarplane-core/src/polar_plane.rs`).

use numpy::ndarray::Array1;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2, PyReadwriteArray1};
use polarplane_core::geometry::DVec3;
use polarplane_core::polar_plane::{self, PolarPlane};
use polarplane_core::Error;
use pyo3::prelude::*;

use crate::dome::{triples_to_array, vec3_rows};
use crate::errors::PyResultExt;

/// The core's polar plane of n rings and m sectors.
#[pyclass(name = "PolarPlane", module = "polarplane._core", frozen)]
pub struct PyPolarPlane {
    pub(crate) inner: PolarPlane,
}

#[pymethods]
impl PyPolarPlane {
    #[new]
    fn new(rings: usize, sectors: usize) -> PyResult<Self> {
        Ok(PyPolarPlane {
            inner: PolarPlane::new(rings, sectors).py_err()?,
        })
    }

    #[getter]
    fn rings(&self) -> usize {
        self.inner.rings()
    }

    #[getter]
    fn sectors(&self) -> usize {
        self.inner.sectors()
    }

    fn ring_radii<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.ring_radii().to_vec().into_pyarray(py)
    }

    fn center_radii<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.center_radii().to_vec().into_pyarray(py)
    }

    fn sector_directions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows: Vec<[f64; 3]> = self
            .inner
            .sector_directions()
            .iter()
            .map(|v| v.to_array())
            .collect();
        triples_to_array(py, &rows)
    }

    /// (ring (N,), sector (N,)), -1 where the direction is not above the plane.
    #[allow(clippy::type_complexity)]
    fn sector_of<'py>(
        &self,
        py: Python<'py>,
        directions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<i64>>)> {
        let dirs = vec3_rows(&directions, "directions")?;
        let cells: Vec<Option<(usize, usize)>> =
            dirs.iter().map(|&d| self.inner.sector_of(d)).collect();
        let ring = Array1::from_iter(cells.iter().map(|c| c.map_or(-1, |(r, _)| r as i64)));
        let sector = Array1::from_iter(cells.iter().map(|c| c.map_or(-1, |(_, s)| s as i64)));
        Ok((ring.into_pyarray(py), sector.into_pyarray(py)))
    }

    fn form_factor(&self, polygon: PyReadonlyArray2<'_, f64>) -> PyResult<f64> {
        let poly = vec3_rows(&polygon, "polygon")?;
        self.inner.form_factor(&poly).py_err()
    }

    fn cover(
        &self,
        polygon: PyReadonlyArray2<'_, f64>,
        mut mask: PyReadwriteArray1<'_, bool>,
    ) -> PyResult<usize> {
        let poly = vec3_rows(&polygon, "polygon")?;
        let slice = mask
            .as_slice_mut()
            .map_err(|_| Error::parameter("mask", "must be a contiguous bool array"))
            .py_err()?;
        self.inner.cover(&poly, slice).py_err()
    }
}

#[pyfunction]
fn polygon_form_factor(polygon: PyReadonlyArray2<'_, f64>) -> PyResult<f64> {
    let poly = vec3_rows(&polygon, "polygon")?;
    polar_plane::polygon_form_factor(&poly).py_err()
}

/// Two (N, 3) arrays of directions.
type TwoRows<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// How far from 1 a normal's length may be in [`tangent_frames`] [-]: far
/// past the rounding of a normalised float64 or float32 vector.
const UNIT_TOL: f64 = 1e-6;

/// The tangent frames `(t, b)` of unit normals (N, 3): the local +x and +y
/// axes that sector angles are measured in (`geometry::tangent_frame`).
/// A normal that is not a finite unit vector (NaN, infinite, zero or of
/// another length, whose frame would be NaN or not orthonormal) is refused,
/// naming its row.
#[pyfunction]
fn tangent_frames<'py>(
    py: Python<'py>,
    normals: PyReadonlyArray2<'_, f64>,
) -> PyResult<TwoRows<'py>> {
    let n = vec3_rows(&normals, "normals")?;
    let unit = |v: &DVec3| v.is_finite() && (v.length() - 1.0).abs() <= UNIT_TOL;
    if let Some(i) = n.iter().position(|v| !unit(v)) {
        let v = n[i];
        return Err(Error::parameter(
            "normals",
            format!(
                "row {i} is ({}, {}, {}), of length {} [-]; a normal must be a finite unit \
                 vector (length 1 within {UNIT_TOL:e})",
                v.x,
                v.y,
                v.z,
                v.length()
            ),
        ))
        .py_err();
    }
    let (t, b): (Vec<[f64; 3]>, Vec<[f64; 3]>) = n
        .iter()
        .map(|&v| {
            let (t, b) = polarplane_core::geometry::tangent_frame(v);
            (t.to_array(), b.to_array())
        })
        .unzip();
    Ok((triples_to_array(py, &t), triples_to_array(py, &b)))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPolarPlane>()?;
    m.add_function(wrap_pyfunction!(polygon_form_factor, m)?)?;
    m.add_function(wrap_pyfunction!(tangent_frames, m)?)?;
    Ok(())
}
