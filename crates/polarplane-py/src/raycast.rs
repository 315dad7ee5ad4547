//! Binding of `polarplane_core::raycast`: the `RayScene` class.
//!
//! Converts numpy arrays to the core's vectors and back, maps errors, and
//! releases the GIL while rays are cast. No logic lives here.

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2,
    PyReadonlyArray3, PyUntypedArrayMethods,
};
use polarplane_core::geometry::DVec3;
use polarplane_core::raycast::hemisphere::Stratification;
use polarplane_core::raycast::{
    BvhLayout, PrimitiveKey, PrimitiveKind, RayScene as CoreScene, SceneBuilder, TruncatedCone,
};
use polarplane_core::Error;
use pyo3::prelude::*;

use crate::dome::vec3_rows;
use crate::errors::PyResultExt;

pub(crate) fn param<T>(name: &str, message: String) -> PyResult<T> {
    polarplane_core::Result::<T>::Err(Error::parameter(name, message)).py_err()
}

fn kind(name: &str, code: u8) -> PyResult<PrimitiveKind> {
    PrimitiveKind::from_code(code).map_err(|_| {
        crate::errors::to_py(Error::parameter(
            name,
            format!("must be 0 (leaf), 1 (branch) or 2 (ground), got {code}"),
        ))
    })
}

/// One optional key per ray from `ignore_id` (-1 = none) and one kind code.
pub(crate) fn keys(
    ignore_id: Option<PyReadonlyArray1<'_, i64>>,
    ignore_kind: u8,
    n: usize,
) -> PyResult<Vec<Option<PrimitiveKey>>> {
    let Some(ids) = ignore_id else {
        return Ok(Vec::new());
    };
    let k = kind("ignore_kind", ignore_kind)?;
    let ids = ids.as_array();
    if ids.len() != n {
        return param(
            "ignore_id",
            format!("must have {n} entries, got {}", ids.len()),
        );
    }
    ids.iter()
        .map(|&i| match i {
            -1 => Ok(None),
            0..=0xFFFF_FFFE => Ok(Some(PrimitiveKey {
                kind: k,
                id: i as u32,
            })),
            _ => param(
                "ignore_id",
                format!("entries must be -1 or in [0, 2^32 - 2], got {i}"),
            ),
        })
        .collect()
}

fn ids(name: &str, a: &Option<PyReadonlyArray1<'_, i64>>, n: usize) -> PyResult<Vec<u32>> {
    match a {
        None => Ok((0..n as u32).collect()),
        Some(a) => {
            let v = a.as_array();
            if v.len() != n {
                return param(name, format!("must have {n} entries, got {}", v.len()));
            }
            v.iter()
                .map(|&i| {
                    u32::try_from(i).map_err(|_| {
                        crate::errors::to_py(Error::parameter(
                            name,
                            format!("entries must lie in [0, 2^32 - 1], got {i}"),
                        ))
                    })
                })
                .collect()
        }
    }
}

fn kinds(
    name: &str,
    a: &Option<PyReadonlyArray1<'_, u8>>,
    n: usize,
) -> PyResult<Vec<PrimitiveKind>> {
    match a {
        None => Ok(vec![PrimitiveKind::Leaf; n]),
        Some(a) => {
            let v = a.as_array();
            if v.len() != n {
                return param(name, format!("must have {n} entries, got {}", v.len()));
            }
            v.iter().map(|&c| kind(name, c)).collect()
        }
    }
}

fn to_f64x3(v: &[DVec3]) -> Array2<f64> {
    Array2::from_shape_fn((v.len(), 3), |(i, j)| v[i][j])
}

/// The primitives of a scene, from the arrays `RayScene` (and `SunShadows`)
/// take: checked and triangulated by the core's `SceneBuilder`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn scene_builder(
    triangles: Option<PyReadonlyArray3<'_, f64>>,
    triangle_kinds: Option<PyReadonlyArray1<'_, u8>>,
    triangle_ids: Option<PyReadonlyArray1<'_, i64>>,
    polygons: Option<PyReadonlyArray3<'_, f64>>,
    polygon_kinds: Option<PyReadonlyArray1<'_, u8>>,
    polygon_ids: Option<PyReadonlyArray1<'_, i64>>,
    cones: Option<PyReadonlyArray2<'_, f64>>,
    cone_ids: Option<PyReadonlyArray1<'_, i64>>,
    cone_caps: Option<PyReadonlyArray1<'_, bool>>,
) -> PyResult<SceneBuilder> {
    let mut b = SceneBuilder::new();
    if let Some(t) = &triangles {
        let a = t.as_array();
        if a.shape()[1] != 3 || a.shape()[2] != 3 {
            return param(
                "triangles",
                format!("must have shape (T, 3, 3), got {:?}", a.shape()),
            );
        }
        let n = a.shape()[0];
        let (k, id) = (
            kinds("triangle_kinds", &triangle_kinds, n)?,
            ids("triangle_ids", &triangle_ids, n)?,
        );
        for i in 0..n {
            let v = |j: usize| DVec3::new(a[[i, j, 0]], a[[i, j, 1]], a[[i, j, 2]]);
            b.add_triangle([v(0), v(1), v(2)], k[i], id[i]).py_err()?;
        }
    }
    if let Some(p) = &polygons {
        let a = p.as_array();
        if a.shape()[1] < 3 || a.shape()[2] != 3 {
            return param(
                "polygons",
                format!("must have shape (P, K, 3), K >= 3, got {:?}", a.shape()),
            );
        }
        let n = a.shape()[0];
        let (k, id) = (
            kinds("polygon_kinds", &polygon_kinds, n)?,
            ids("polygon_ids", &polygon_ids, n)?,
        );
        for i in 0..n {
            let verts: Vec<DVec3> = (0..a.shape()[1])
                .map(|j| DVec3::new(a[[i, j, 0]], a[[i, j, 1]], a[[i, j, 2]]))
                .collect();
            b.add_polygon(&verts, k[i], id[i], i).py_err()?;
        }
    }
    if let Some(c) = &cones {
        let a = c.as_array();
        if a.ncols() != 9 {
            return param(
                "cones",
                format!("must have shape (C, 9), got {:?}", a.shape()),
            );
        }
        let n = a.nrows();
        let id = ids("cone_ids", &cone_ids, n)?;
        let caps: Vec<bool> = match &cone_caps {
            None => vec![false; n],
            Some(cc) => {
                let v = cc.as_array();
                if v.len() != n {
                    return param("caps", format!("must have {n} entries, got {}", v.len()));
                }
                v.to_vec()
            }
        };
        for i in 0..n {
            let r = a.row(i);
            let cone = TruncatedCone {
                base: DVec3::new(r[0], r[1], r[2]),
                axis: DVec3::new(r[3], r[4], r[5]),
                length: r[6],
                base_radius: r[7],
                top_radius: r[8],
                caps: caps[i],
            };
            b.add_cone(cone, PrimitiveKind::Branch, id[i]).py_err()?;
        }
    }
    Ok(b)
}

/// A ray-casting scene of triangles, convex polygons and truncated cones over a BVH.
#[pyclass(frozen, module = "polarplane._core", name = "RayScene")]
pub struct PyRayScene {
    pub(crate) inner: CoreScene,
}

#[pymethods]
impl PyRayScene {
    #[new]
    #[pyo3(signature = (
        triangles=None, triangle_kinds=None, triangle_ids=None,
        polygons=None, polygon_kinds=None, polygon_ids=None,
        cones=None, cone_ids=None, cone_caps=None, layout="cwbvh"
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        triangles: Option<PyReadonlyArray3<'_, f64>>,
        triangle_kinds: Option<PyReadonlyArray1<'_, u8>>,
        triangle_ids: Option<PyReadonlyArray1<'_, i64>>,
        polygons: Option<PyReadonlyArray3<'_, f64>>,
        polygon_kinds: Option<PyReadonlyArray1<'_, u8>>,
        polygon_ids: Option<PyReadonlyArray1<'_, i64>>,
        cones: Option<PyReadonlyArray2<'_, f64>>,
        cone_ids: Option<PyReadonlyArray1<'_, i64>>,
        cone_caps: Option<PyReadonlyArray1<'_, bool>>,
        layout: &str,
    ) -> PyResult<Self> {
        let layout = match layout {
            "cwbvh" => BvhLayout::Cwbvh,
            "bvh2" => BvhLayout::Bvh2,
            other => return param("bvh", format!("must be 'cwbvh' or 'bvh2', got {other:?}")),
        };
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
        let inner = py.detach(|| b.build(layout));
        Ok(PyRayScene { inner })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Wall-clock time of the BVH build [s].
    #[getter]
    fn build_seconds(&self) -> f64 {
        self.inner.build_seconds()
    }

    /// Padding of every f32 box of the BVH [m].
    #[getter]
    fn box_padding(&self) -> f64 {
        self.inner.box_padding()
    }

    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (origins, directions, t_min, t_max, ignore_id=None, ignore_kind=0))]
    fn occluded<'py>(
        &self,
        py: Python<'py>,
        origins: PyReadonlyArray2<'py, f64>,
        directions: PyReadonlyArray2<'py, f64>,
        t_min: f64,
        t_max: f64,
        ignore_id: Option<PyReadonlyArray1<'py, i64>>,
        ignore_kind: u8,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let o = vec3_rows(&origins, "origins")?;
        let d = vec3_rows(&directions, "directions")?;
        let ig = keys(ignore_id, ignore_kind, o.len())?;
        let out = py
            .detach(|| self.inner.occluded(&o, &d, t_min, t_max, &ig))
            .py_err()?;
        Ok(Array1::from(out).into_pyarray(py))
    }

    /// Returns (t, kind, id, source, is_cone, uv, point, normal); misses have
    /// t = inf, kind = id = source = -1 and NaN vectors.
    #[allow(clippy::type_complexity, clippy::too_many_arguments)]
    #[pyo3(signature = (origins, directions, t_min, t_max, ignore_id=None, ignore_kind=0))]
    fn closest_hit<'py>(
        &self,
        py: Python<'py>,
        origins: PyReadonlyArray2<'py, f64>,
        directions: PyReadonlyArray2<'py, f64>,
        t_min: f64,
        t_max: f64,
        ignore_id: Option<PyReadonlyArray1<'py, i64>>,
        ignore_kind: u8,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<i8>>,
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
    )> {
        let o = vec3_rows(&origins, "origins")?;
        let d = vec3_rows(&directions, "directions")?;
        let ig = keys(ignore_id, ignore_kind, o.len())?;
        let hits = py
            .detach(|| self.inner.closest_hit(&o, &d, t_min, t_max, &ig))
            .py_err()?;
        let n = hits.len();
        let nan = DVec3::splat(f64::NAN);
        let t = Array1::from_iter(hits.iter().map(|h| h.map_or(f64::INFINITY, |h| h.t)));
        let k = Array1::from_iter(hits.iter().map(|h| h.map_or(-1, |h| h.key.kind as i8)));
        let id = Array1::from_iter(hits.iter().map(|h| h.map_or(-1, |h| h.key.id as i64)));
        let src = Array1::from_iter(hits.iter().map(|h| h.map_or(-1, |h| h.source as i64)));
        let cone = Array1::from_iter(hits.iter().map(|h| h.is_some_and(|h| h.is_cone)));
        let uv = Array2::from_shape_fn((n, 2), |(i, j)| hits[i].map_or(f64::NAN, |h| h.uv[j]));
        let p: Vec<DVec3> = hits.iter().map(|h| h.map_or(nan, |h| h.point)).collect();
        let nn: Vec<DVec3> = hits.iter().map(|h| h.map_or(nan, |h| h.normal)).collect();
        Ok((
            t.into_pyarray(py),
            k.into_pyarray(py),
            id.into_pyarray(py),
            src.into_pyarray(py),
            cone.into_pyarray(py),
            uv.into_pyarray(py),
            to_f64x3(&p).into_pyarray(py),
            to_f64x3(&nn).into_pyarray(py),
        ))
    }

    #[pyo3(signature = (points, sun_direction, normals=None, ignore_id=None, ignore_kind=0))]
    fn sun_visibility<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        sun_direction: PyReadonlyArray1<'py, f64>,
        normals: Option<PyReadonlyArray2<'py, f64>>,
        ignore_id: Option<PyReadonlyArray1<'py, i64>>,
        ignore_kind: u8,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let p = vec3_rows(&points, "points")?;
        let s = sun_direction.as_array();
        if s.len() != 3 {
            return param(
                "sun_direction",
                format!("must have shape (3,), got {:?}", s.shape()),
            );
        }
        let s = DVec3::new(s[0], s[1], s[2]);
        let n = match &normals {
            Some(n) => vec3_rows(n, "normals")?,
            None => Vec::new(),
        };
        let ig = keys(ignore_id, ignore_kind, p.len())?;
        let out = py
            .detach(|| self.inner.sun_visibility(&p, &n, s, &ig))
            .py_err()?;
        Ok(Array1::from(out).into_pyarray(py))
    }

    #[pyo3(signature = (points, normals, directions, ignore_id=None, ignore_kind=0))]
    fn sector_occlusion<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        normals: PyReadonlyArray2<'py, f64>,
        directions: PyReadonlyArray2<'py, f64>,
        ignore_id: Option<PyReadonlyArray1<'py, i64>>,
        ignore_kind: u8,
    ) -> PyResult<Bound<'py, PyArray2<bool>>> {
        self.sectors(
            py,
            points,
            normals,
            vec3_rows(&directions, "directions")?,
            false,
            ignore_id,
            ignore_kind,
        )
    }

    #[pyo3(signature = (points, normals, directions, ignore_id=None, ignore_kind=0))]
    fn sector_occlusion_per_receiver<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        normals: PyReadonlyArray2<'py, f64>,
        directions: PyReadonlyArray3<'py, f64>,
        ignore_id: Option<PyReadonlyArray1<'py, i64>>,
        ignore_kind: u8,
    ) -> PyResult<Bound<'py, PyArray2<bool>>> {
        let a = directions.as_array();
        if a.shape()[2] != 3 || a.shape()[0] != points.shape()[0] {
            return param(
                "directions",
                format!(
                    "must have shape (R, S, 3) with R = {}, got {:?}",
                    points.shape()[0],
                    a.shape()
                ),
            );
        }
        let d: Vec<DVec3> = a
            .outer_iter()
            .flat_map(|m| {
                m.rows()
                    .into_iter()
                    .map(|r| DVec3::new(r[0], r[1], r[2]))
                    .collect::<Vec<_>>()
            })
            .collect();
        self.sectors(py, points, normals, d, true, ignore_id, ignore_kind)
    }

    /// Returns (directions (R, S, 3) float32, visible (R, S) bool).
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    #[pyo3(signature = (points, normals, n_theta, n_phi, seed, keys=None, ignore_id=None, ignore_kind=0))]
    fn hemisphere_visibility<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        normals: PyReadonlyArray2<'py, f64>,
        n_theta: usize,
        n_phi: usize,
        seed: u64,
        keys: Option<PyReadonlyArray1<'py, u64>>,
        ignore_id: Option<PyReadonlyArray1<'py, i64>>,
        ignore_kind: u8,
    ) -> PyResult<(Bound<'py, PyArray3<f32>>, Bound<'py, PyArray2<bool>>)> {
        let p = vec3_rows(&points, "points")?;
        let n = vec3_rows(&normals, "normals")?;
        let k: Vec<u64> = match &keys {
            Some(k) => k.as_array().to_vec(),
            None => (0..p.len() as u64).collect(),
        };
        let ig = self::keys(ignore_id, ignore_kind, p.len())?;
        let sampling = Stratification {
            n_theta,
            n_phi,
            seed,
        };
        let res = py
            .detach(|| self.inner.hemisphere_visibility(&p, &n, &ig, &k, sampling))
            .py_err()?;
        let (r, s) = (p.len(), res.samples_per_receiver);
        let flat: Vec<f32> = res.directions.iter().flatten().copied().collect();
        let dirs = Array3::from_shape_vec((r, s, 3), flat).expect("R x S x 3 directions");
        let vis = Array2::from_shape_vec((r, s), res.visible).expect("R x S mask");
        Ok((dirs.into_pyarray(py), vis.into_pyarray(py)))
    }
}

impl PyRayScene {
    #[allow(clippy::too_many_arguments)]
    fn sectors<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        normals: PyReadonlyArray2<'py, f64>,
        local: Vec<DVec3>,
        per_receiver: bool,
        ignore_id: Option<PyReadonlyArray1<'py, i64>>,
        ignore_kind: u8,
    ) -> PyResult<Bound<'py, PyArray2<bool>>> {
        let p = vec3_rows(&points, "points")?;
        let n = vec3_rows(&normals, "normals")?;
        let ig = keys(ignore_id, ignore_kind, p.len())?;
        let out = py
            .detach(|| {
                self.inner
                    .sector_occlusion(&p, &n, &ig, &local, per_receiver)
            })
            .py_err()?;
        let r = p.len();
        let s = out.len().checked_div(r).unwrap_or(local.len());
        let mask = Array2::from_shape_vec((r, s), out).expect("R x S mask");
        Ok(mask.into_pyarray(py))
    }
}

/// Adds `RayScene`, `RAY_RECEIVER_OFFSET` (the distance [m] rays leaving a
/// receiver are moved along its normal) and `MAX_HEMISPHERE_SAMPLES` (the most
/// samples one `hemisphere_visibility` call returns) to `_core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyRayScene>()?;
    m.add(
        "RAY_RECEIVER_OFFSET",
        polarplane_core::raycast::RECEIVER_OFFSET,
    )?;
    m.add(
        "MAX_HEMISPHERE_SAMPLES",
        polarplane_core::raycast::hemisphere::MAX_SAMPLES,
    )?;
    Ok(())
}
