//! Binding of `polarplane_core::shadow`: the `SunShadows` class.
//!
//! Converts numpy arrays to the core's vectors and back, maps errors, and
//! releases the GIL while shadows are cast. No logic lives here.

use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
    PyUntypedArrayMethods,
};
use polarplane_core::shadow::SunShadows as CoreShadows;
use pyo3::prelude::*;

use crate::dome::vec3_rows;
use crate::errors::PyResultExt;
use crate::raycast::{keys, param, scene_builder};

/// The occluders of a scene, casting every hour's sun shadows by parallel projection.
#[pyclass(frozen, module = "polarplane._core", name = "SunShadows")]
pub struct PySunShadows {
    inner: CoreShadows,
}

#[pymethods]
impl PySunShadows {
    #[new]
    #[pyo3(signature = (
        triangles=None, triangle_kinds=None, triangle_ids=None,
        polygons=None, polygon_kinds=None, polygon_ids=None,
        cones=None, cone_ids=None, cone_caps=None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        triangles: Option<PyReadonlyArray3<'_, f64>>,
        triangle_kinds: Option<PyReadonlyArray1<'_, u8>>,
        triangle_ids: Option<PyReadonlyArray1<'_, i64>>,
        polygons: Option<PyReadonlyArray3<'_, f64>>,
        polygon_kinds: Option<PyReadonlyArray1<'_, u8>>,
        polygon_ids: Option<PyReadonlyArray1<'_, i64>>,
        cones: Option<PyReadonlyArray2<'_, f64>>,
        cone_ids: Option<PyReadonlyArray1<'_, i64>>,
        cone_caps: Option<PyReadonlyArray1<'_, bool>>,
    ) -> PyResult<Self> {
        let b = scene_builder(
            triangles,
            triangle_kinds,
            triangle_ids,
            polygons,
            polygon_kinds,
            polygon_ids,
            cones,
            cone_ids,
            cone_caps,
        )?;
        Ok(PySunShadows {
            inner: CoreShadows::new(b),
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// (G, H) sunlit fraction of each group of `group` consecutive points for
    /// each sun; `cast` (G, H) says which are tested (the rest are 0).
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (points, suns, cast, group=1, normals=None, ignore_id=None, ignore_kind=0))]
    fn sunlit_fraction<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        suns: PyReadonlyArray2<'py, f64>,
        cast: PyReadonlyArray2<'py, bool>,
        group: usize,
        normals: Option<PyReadonlyArray2<'py, f64>>,
        ignore_id: Option<PyReadonlyArray1<'py, i64>>,
        ignore_kind: u8,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = vec3_rows(&points, "points")?;
        let s = vec3_rows(&suns, "suns")?;
        let n = match &normals {
            Some(n) => vec3_rows(n, "normals")?,
            None => Vec::new(),
        };
        let ig = keys(ignore_id, ignore_kind, p.len())?;
        if group == 0 {
            return param("group", "must be >= 1, got 0".into());
        }
        let groups = p.len() / group;
        if cast.shape() != [groups, s.len()] {
            return param(
                "cast",
                format!(
                    "must have shape (G, H) = ({groups}, {}), got {:?}",
                    s.len(),
                    cast.shape()
                ),
            );
        }
        let c: Vec<bool> = cast.as_array().iter().copied().collect();
        let out = py
            .detach(|| self.inner.sunlit_fraction(&p, &n, &ig, group, &s, &c))
            .py_err()?;
        let a = Array2::from_shape_vec((groups, s.len()), out).expect("G x H fractions");
        Ok(a.into_pyarray(py))
    }
}

/// Adds `SunShadows` to `_core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySunShadows>()?;
    Ok(())
}
