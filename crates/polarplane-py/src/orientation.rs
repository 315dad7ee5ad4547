//! Binding of the orientation table (`polarplane-core/src/orientation.rs`).

use std::path::PathBuf;
use std::sync::Arc;

use numpy::ndarray::{Array2, Array3, Array4};
use numpy::{
    IntoPyArray, PyArray2, PyArray3, PyArray4, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
};
use polarplane_core::dome::SkyDome;
use polarplane_core::orientation::{
    HourlySky, OrientationGrid, OrientationTable, PlaneMode, TableKey,
};
use polarplane_core::polar_plane::PolarPlane;
use polarplane_core::Error;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::dome::{triple_rows, triples_to_array, vec3_rows, PySkyDome};
use crate::errors::PyResultExt;

/// (H, V, 3) vertex values and (H, 3) ground illuminance into an hourly sky.
fn hourly_sky(
    dome: &SkyDome,
    vertex_xyz: &PyReadonlyArray3<'_, f64>,
    ground: &PyReadonlyArray2<'_, f64>,
    albedo: f64,
) -> PyResult<HourlySky> {
    let v = vertex_xyz.as_array();
    if v.shape()[2] != 3 {
        return Err(Error::parameter(
            "vertex_xyz",
            format!("must have shape (hours, vertices, 3), got {:?}", v.shape()),
        ))
        .py_err();
    }
    let values: Vec<[f64; 3]> = v
        .as_standard_layout()
        .as_slice()
        .expect("standard layout")
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let ground = triple_rows(ground, "ground_illuminance")?;
    HourlySky::new(dome, values, ground, albedo).py_err()
}

fn xyz3<'py>(
    py: Python<'py>,
    rows: Vec<[f64; 3]>,
    a: usize,
    b: usize,
) -> Bound<'py, PyArray3<f64>> {
    let flat: Vec<f64> = rows.into_iter().flatten().collect();
    Array3::from_shape_vec((a, b, 3), flat)
        .expect("shape")
        .into_pyarray(py)
}

/// What `OrientationTable.__reduce__` gives its constructor: dome, rings,
/// sectors, stacks, slices, vertex XYZ, ground illuminance and albedo.
type ReducedTable<'py> = (
    Bound<'py, PySkyDome>,
    usize,
    usize,
    usize,
    usize,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray2<f64>>,
    f64,
);

/// The core's orientation table.
#[pyclass(name = "OrientationTable", module = "polarplane._core", frozen)]
pub struct PyOrientationTable {
    pub(crate) inner: OrientationTable,
}

#[pymethods]
impl PyOrientationTable {
    #[new]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        dome: PyRef<'_, PySkyDome>,
        rings: usize,
        sectors: usize,
        stacks: usize,
        slices: usize,
        vertex_xyz: PyReadonlyArray3<'_, f64>,
        ground_illuminance: PyReadonlyArray2<'_, f64>,
        albedo: f64,
    ) -> PyResult<Self> {
        let dome = dome.inner.clone();
        let plane = PolarPlane::new(rings, sectors).py_err()?;
        let grid = OrientationGrid::new(stacks, slices).py_err()?;
        let sky = hourly_sky(&dome, &vertex_xyz, &ground_illuminance, albedo)?;
        let inner = py
            .detach(|| OrientationTable::build(dome, plane, grid, sky))
            .py_err()?;
        Ok(PyOrientationTable { inner })
    }

    /// A table for another sky on the same geometry (only the hourly product).
    fn with_sky(
        &self,
        py: Python<'_>,
        vertex_xyz: PyReadonlyArray3<'_, f64>,
        ground_illuminance: PyReadonlyArray2<'_, f64>,
        albedo: f64,
    ) -> PyResult<Self> {
        let sky = hourly_sky(self.inner.dome(), &vertex_xyz, &ground_illuminance, albedo)?;
        let geometry = Arc::clone(self.inner.geometry());
        let inner = py
            .detach(|| OrientationTable::from_geometry(geometry, sky))
            .py_err()?;
        Ok(PyOrientationTable { inner })
    }

    /// Pickling (and `copy.deepcopy`): the constructor and the table's
    /// inputs (its dome, plane, grid and hourly sky, which the table keeps),
    /// so the copy is built again as `load` builds a saved table: the same
    /// samples and illuminances bit for bit.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, ReducedTable<'py>)> {
        let py = slf.py();
        let t = &slf.get().inner;
        let sky = t.sky();
        let hours = sky.hours();
        let values: Vec<[f64; 3]> = (0..hours)
            .flat_map(|h| sky.vertex_xyz(h).iter().copied())
            .collect();
        let vertices = t.dome().vertices().len();
        let dome = Bound::new(
            py,
            PySkyDome {
                inner: t.dome().clone(),
            },
        )?;
        let args = (
            dome,
            t.plane().rings(),
            t.plane().sectors(),
            t.grid().stacks(),
            t.grid().slices(),
            xyz3(py, values, hours, vertices),
            triples_to_array(py, sky.ground_illuminance()),
            sky.albedo(),
        );
        Ok((slf.get_type().into_any(), args))
    }

    #[getter]
    fn rings(&self) -> usize {
        self.inner.plane().rings()
    }
    #[getter]
    fn sectors(&self) -> usize {
        self.inner.plane().sectors()
    }
    #[getter]
    fn stacks(&self) -> usize {
        self.inner.grid().stacks()
    }
    #[getter]
    fn slices(&self) -> usize {
        self.inner.grid().slices()
    }
    #[getter]
    fn dome_level(&self) -> usize {
        self.inner.dome().level()
    }
    #[getter]
    fn hours(&self) -> usize {
        self.inner.hours()
    }
    #[getter]
    fn sky_hash(&self) -> u64 {
        self.inner.sky().hash()
    }
    #[getter]
    fn memory_bytes(&self) -> usize {
        self.inner.memory_bytes()
    }

    fn normals<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let g = self.inner.grid();
        let rows: Vec<[f64; 3]> = (0..g.len()).map(|o| g.normal(o).to_array()).collect();
        triples_to_array(py, &rows)
    }

    /// (orientations, 2): theta, phi [rad].
    fn angles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let g = self.inner.grid();
        let flat: Vec<f64> = (0..g.len())
            .flat_map(|o| {
                let (t, p) = g.angles(o);
                [t, p]
            })
            .collect();
        Array2::from_shape_vec((g.len(), 2), flat)
            .expect("shape")
            .into_pyarray(py)
    }

    /// (orientations, hours, 3) [lux].
    fn illuminance<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let o = self.inner.grid().len();
        xyz3(
            py,
            self.inner.illuminances().to_vec(),
            o,
            self.inner.hours(),
        )
    }

    /// (n*m, hours, 3) [cd/m^2] of orientation `index`.
    fn sector_luminance<'py>(
        &self,
        py: Python<'py>,
        index: usize,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        self.check_index(index)?;
        let hours = self.inner.hours();
        let nm = self.inner.plane().len();
        let mut rows = vec![[0.0; 3]; nm * hours];
        for h in 0..hours {
            for (s, x) in self
                .inner
                .sector_luminance(index, h)
                .into_iter()
                .enumerate()
            {
                rows[s * hours + h] = x;
            }
        }
        Ok(xyz3(py, rows, nm, hours))
    }

    /// (vertices (n*m, 3) int64 with -1 for ground, weights (n*m, 3)) of orientation `index`.
    #[allow(clippy::type_complexity)]
    fn samples<'py>(
        &self,
        py: Python<'py>,
        index: usize,
    ) -> PyResult<(Bound<'py, PyArray2<i64>>, Bound<'py, PyArray2<f64>>)> {
        self.check_index(index)?;
        let samples = self.inner.geometry().samples(index);
        let nm = samples.len();
        let verts: Vec<i64> = samples
            .iter()
            .flat_map(|s| {
                if s.is_ground() {
                    [-1; 3]
                } else {
                    s.vertices.map(|v| v as i64)
                }
            })
            .collect();
        let weights: Vec<f64> = samples
            .iter()
            .flat_map(|s| if s.is_ground() { [0.0; 3] } else { s.weights() })
            .collect();
        Ok((
            Array2::from_shape_vec((nm, 3), verts)
                .expect("shape")
                .into_pyarray(py),
            Array2::from_shape_vec((nm, 3), weights)
                .expect("shape")
                .into_pyarray(py),
        ))
    }

    /// (L, hours, 3) [lux].
    fn interpolate_illuminance<'py>(
        &self,
        py: Python<'py>,
        normals: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let n = vec3_rows(&normals, "normals")?;
        let out = py
            .detach(|| self.inner.interpolate_illuminances(&n))
            .py_err()?;
        Ok(xyz3(py, out, n.len(), self.inner.hours()))
    }

    /// (L, n*m, hours, 3) [cd/m^2]; `direct` locates each leaf's own plane.
    fn interpolate_plane<'py>(
        &self,
        py: Python<'py>,
        normals: PyReadonlyArray2<'py, f64>,
        direct: bool,
    ) -> PyResult<Bound<'py, PyArray4<f64>>> {
        let n = vec3_rows(&normals, "normals")?;
        let mode = if direct {
            PlaneMode::Direct
        } else {
            PlaneMode::Neighbours
        };
        let out = py.detach(|| self.inner.planes(&n, mode)).py_err()?;
        let flat: Vec<f64> = out.into_iter().flatten().collect();
        Ok(Array4::from_shape_vec(
            (n.len(), self.inner.plane().len(), self.inner.hours(), 3),
            flat,
        )
        .expect("shape")
        .into_pyarray(py))
    }

    /// (hours, 3) [lux] through the sectors of the leaf's own plane that `mask` leaves open.
    #[pyo3(signature = (normal, mask=None))]
    fn illuminance_through<'py>(
        &self,
        py: Python<'py>,
        normal: PyReadonlyArray2<'py, f64>,
        mask: Option<PyReadonlyArray1<'py, bool>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = vec3_rows(&normal, "normal")?;
        if n.len() != 1 {
            return Err(Error::parameter("normal", "must be one (3,) vector")).py_err();
        }
        let unit = polarplane_core::orientation::unit_normals(&n).py_err()?;
        let samples = self.inner.leaf_samples(unit[0]);
        let m: Option<Vec<bool>> = mask.map(|m| m.as_array().to_vec());
        let out = self
            .inner
            .illuminance_through(&samples, m.as_deref())
            .py_err()?;
        Ok(triples_to_array(py, &out))
    }

    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| self.inner.save(&path)).py_err()
    }

    /// Loads a table; `expect` (a dict like `key()`) makes a mismatch an error.
    #[staticmethod]
    #[pyo3(signature = (path, expect=None))]
    fn load(py: Python<'_>, path: PathBuf, expect: Option<Bound<'_, PyDict>>) -> PyResult<Self> {
        let key = match expect {
            Some(d) => {
                let get = |name: &str| -> PyResult<u64> {
                    d.get_item(name)?
                        .ok_or_else(|| {
                            crate::errors::to_py(Error::parameter(
                                "expect",
                                format!("lacks {name}"),
                            ))
                        })?
                        .extract::<u64>()
                };
                Some(TableKey {
                    rings: get("rings")? as usize,
                    sectors: get("sectors")? as usize,
                    stacks: get("stacks")? as usize,
                    slices: get("slices")? as usize,
                    dome_level: get("dome_level")? as usize,
                    hours: get("hours")? as usize,
                    sky_hash: get("sky_hash")?,
                })
            }
            None => None,
        };
        let inner = py
            .detach(|| OrientationTable::load(&path, key.as_ref()))
            .py_err()?;
        Ok(PyOrientationTable { inner })
    }

    fn header(&self) -> String {
        self.inner.header()
    }
}

impl PyOrientationTable {
    fn check_index(&self, index: usize) -> PyResult<()> {
        let len = self.inner.grid().len();
        if index >= len {
            return Err(Error::parameter(
                "index",
                format!("must lie in [0, {}], got {index}", len - 1),
            ))
            .py_err();
        }
        Ok(())
    }
}

/// The hash the table records for these sky inputs.
#[pyfunction]
fn orientation_sky_hash(
    dome_level: usize,
    vertex_xyz: PyReadonlyArray3<'_, f64>,
    ground_illuminance: PyReadonlyArray2<'_, f64>,
    albedo: f64,
) -> PyResult<u64> {
    let dome = SkyDome::new(dome_level).py_err()?;
    Ok(hourly_sky(&dome, &vertex_xyz, &ground_illuminance, albedo)?.hash())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyOrientationTable>()?;
    m.add_function(wrap_pyfunction!(orientation_sky_hash, m)?)?;
    Ok(())
}
