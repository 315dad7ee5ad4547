//! Binding of the sky dome (`polarplane-core/src/dome.rs`): arrays in and out.

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use polarplane_core::dome::SkyDome;
use polarplane_core::geometry::DVec3;
use polarplane_core::Error;
use pyo3::prelude::*;

use crate::errors::PyResultExt;

/// Rows of an (N, 3) float array as vectors; refuses other shapes, naming `name`.
pub(crate) fn vec3_rows(array: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<DVec3>> {
    let a = array.as_array();
    if a.ncols() != 3 {
        return Err(Error::parameter(
            name,
            format!("must have shape (N, 3), got {:?}", a.shape()),
        ))
        .py_err();
    }
    Ok(a.rows()
        .into_iter()
        .map(|r| DVec3::new(r[0], r[1], r[2]))
        .collect())
}

/// Rows of an (N, 3) float array as triples; refuses other shapes, naming `name`.
pub(crate) fn triple_rows(
    array: &PyReadonlyArray2<'_, f64>,
    name: &str,
) -> PyResult<Vec<[f64; 3]>> {
    Ok(vec3_rows(array, name)?
        .into_iter()
        .map(|v| v.to_array())
        .collect())
}

/// Triples as an (N, 3) array.
pub(crate) fn triples_to_array<'py>(
    py: Python<'py>,
    rows: &[[f64; 3]],
) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    Array2::from_shape_vec((rows.len(), 3), flat)
        .expect("rows of three")
        .into_pyarray(py)
}

/// The core's hierarchical hemisphere triangulation.
#[pyclass(name = "SkyDome", module = "polarplane._core", frozen)]
pub struct PySkyDome {
    pub(crate) inner: SkyDome,
}

#[pymethods]
impl PySkyDome {
    #[new]
    fn new(level: usize) -> PyResult<Self> {
        Ok(PySkyDome {
            inner: SkyDome::new(level).py_err()?,
        })
    }

    #[getter]
    fn level(&self) -> usize {
        self.inner.level()
    }

    /// Pickling (and `copy.deepcopy`): the dome of the same level, built
    /// again (a dome is made from its level alone, the same bit for bit).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> (Bound<'py, PyAny>, (usize,)) {
        (slf.get_type().into_any(), (slf.get().inner.level(),))
    }

    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows: Vec<[f64; 3]> = self.inner.vertices().iter().map(|v| v.to_array()).collect();
        triples_to_array(py, &rows)
    }

    fn vertex_count(&self, level: usize) -> PyResult<usize> {
        self.check_level(level)?;
        Ok(self.inner.vertex_count(level))
    }

    fn triangles<'py>(&self, py: Python<'py>, level: usize) -> PyResult<Bound<'py, PyArray2<u32>>> {
        self.check_level(level)?;
        let tris = self.inner.triangles(level);
        let flat: Vec<u32> = tris.iter().flatten().copied().collect();
        Ok(Array2::from_shape_vec((tris.len(), 3), flat)
            .expect("rows of three")
            .into_pyarray(py))
    }

    /// (triangle (N,), vertices (N, 3), weights (N, 3), below_horizon (N,)).
    #[allow(clippy::type_complexity)]
    fn locate<'py>(
        &self,
        py: Python<'py>,
        directions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(
        Bound<'py, PyArray1<u32>>,
        Bound<'py, PyArray2<u32>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<bool>>,
    )> {
        let dirs = vec3_rows(&directions, "directions")?;
        let locs = py.detach(|| self.inner.locate_many(&dirs)).py_err()?;
        let n = locs.len();
        let tri = Array1::from_iter(locs.iter().map(|l| l.triangle));
        let verts = Array2::from_shape_vec((n, 3), locs.iter().flat_map(|l| l.vertices).collect())
            .expect("rows of three");
        let weights = Array2::from_shape_vec((n, 3), locs.iter().flat_map(|l| l.weights).collect())
            .expect("rows of three");
        let below = Array1::from_iter(locs.iter().map(|l| l.below_horizon));
        Ok((
            tri.into_pyarray(py),
            verts.into_pyarray(py),
            weights.into_pyarray(py),
            below.into_pyarray(py),
        ))
    }

    fn interpolate<'py>(
        &self,
        py: Python<'py>,
        directions: PyReadonlyArray2<'py, f64>,
        values: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let dirs = vec3_rows(&directions, "directions")?;
        let vals = triple_rows(&values, "values")?;
        let out = py
            .detach(|| self.inner.interpolate_many(&dirs, &vals))
            .py_err()?;
        Ok(triples_to_array(py, &out))
    }
}

impl PySkyDome {
    fn check_level(&self, level: usize) -> PyResult<()> {
        if level > self.inner.level() {
            return Err(Error::parameter(
                "level",
                format!("must lie in [0, {}], got {level}", self.inner.level()),
            ))
            .py_err();
        }
        Ok(())
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySkyDome>()?;
    Ok(())
}
