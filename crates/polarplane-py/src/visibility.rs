//! Bindings of the visibility methods: exact polar-plane occlusion masks and
//! the three heuristics. Arrays in and out; no logic.

use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
};
use polarplane_core::geometry::DVec3;
use polarplane_core::heuristics::{self, V1Params, V2Params, V3Params};
use polarplane_core::occlusion::{MaskLayout, Occluders, OcclusionScene, Progress};
use polarplane_core::Error;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;

use polarplane_core::illumination::{
    face_light_keeping, FaceCoefficients, FaceLight, GroundGrid, LightOptions, Sampling,
};

use crate::dome::vec3_rows;
use crate::errors::PyResultExt;
use crate::orientation::PyOrientationTable;

/// Occluders from leaf polygons (L, K, 3) and cones (C, 9): base xyz, axis
/// xyz, length, base radius, top radius [m]; cone owners start at `cone_owner_offset`.
fn occluders(
    polygons: &PyReadonlyArray3<f64>,
    cones: &PyReadonlyArray2<f64>,
    cone_owner_offset: u32,
    cone_segments: usize,
) -> PyResult<Occluders> {
    let p = polygons.as_array();
    if p.shape()[2] != 3 || p.shape()[1] < 3 {
        return Err(Error::parameter(
            "polygons",
            format!("must have shape (L, K>=3, 3), got {:?}", p.shape()),
        ))
        .py_err();
    }
    let mut occ = Occluders::new();
    let mut verts = Vec::with_capacity(p.shape()[1]);
    for (i, poly) in p.outer_iter().enumerate() {
        verts.clear();
        verts.extend(
            poly.rows()
                .into_iter()
                .map(|r| DVec3::new(r[0], r[1], r[2])),
        );
        occ.push_polygon(&verts, i as u32).py_err()?;
    }
    let c = cones.as_array();
    if c.nrows() > 0 && c.ncols() != 9 {
        return Err(Error::parameter(
            "cones",
            format!("must have shape (C, 9), got (C, {})", c.ncols()),
        ))
        .py_err();
    }
    for (i, r) in c.rows().into_iter().enumerate() {
        occ.push_cone(
            DVec3::new(r[0], r[1], r[2]),
            DVec3::new(r[3], r[4], r[5]),
            r[6],
            r[7],
            r[8],
            cone_segments,
            cone_owner_offset + i as u32,
        )
        .py_err()?;
    }
    Ok(occ)
}

/// Exact occlusion masks: (R, rings * ceil(sectors / 64)) uint64, bit j of
/// word `k * words + j // 64` set when sector j of ring k is occluded; and a
/// dict of the work done (nodes, listed_nodes, listed_sectors, exact, arcs).
#[pyfunction]
#[pyo3(signature = (points, normals, skip, polygons, cones, rings, sectors, cone_owner_offset, cone_segments=6))]
#[allow(clippy::too_many_arguments)]
fn occlusion_masks<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<f64>,
    normals: PyReadonlyArray2<f64>,
    skip: PyReadonlyArray1<u32>,
    polygons: PyReadonlyArray3<f64>,
    cones: PyReadonlyArray2<f64>,
    rings: usize,
    sectors: usize,
    cone_owner_offset: u32,
    cone_segments: usize,
) -> PyResult<(Bound<'py, PyArray2<u64>>, Bound<'py, PyDict>)> {
    let occ = occluders(&polygons, &cones, cone_owner_offset, cone_segments)?;
    let scene = py.detach(|| OcclusionScene::new(occ));
    scene_masks(py, &scene, points, normals, skip, rings, sectors, None)
}

/// A count another thread can read while a long computation adds to it
/// (the receivers done so far), for progress bars; `stop()` asks that
/// computation to end early (it then raises KeyboardInterrupt).
#[pyclass(name = "Counter", module = "polarplane._core", frozen)]
pub struct PyCounter {
    inner: Arc<Progress>,
}

#[pymethods]
impl PyCounter {
    #[new]
    fn new() -> Self {
        PyCounter {
            inner: Arc::new(Progress::new()),
        }
    }

    /// The count so far.
    #[getter]
    fn value(&self) -> usize {
        self.inner.done()
    }

    /// Asks the computation counting here to stop after its current block
    /// of receivers; it raises KeyboardInterrupt.
    fn stop(&self) {
        self.inner.stop();
    }
}

/// Masks of receivers against `scene`, as NumPy (R, words) and the work counters.
#[allow(clippy::too_many_arguments)]
fn scene_masks<'py>(
    py: Python<'py>,
    scene: &OcclusionScene,
    points: PyReadonlyArray2<f64>,
    normals: PyReadonlyArray2<f64>,
    skip: PyReadonlyArray1<u32>,
    rings: usize,
    sectors: usize,
    counter: Option<&PyCounter>,
) -> PyResult<(Bound<'py, PyArray2<u64>>, Bound<'py, PyDict>)> {
    let layout = MaskLayout::new(rings, sectors).py_err()?;
    let pts = vec3_rows(&points, "points")?;
    let nrm = vec3_rows(&normals, "normals")?;
    let skip = skip.as_array().to_vec();
    let words = layout.mask_len();
    let (masks, stats) = py
        .detach(|| match counter {
            Some(c) => scene.masks_counted(&layout, &pts, &nrm, &skip, &c.inner),
            None => scene.masks_with_stats(&layout, &pts, &nrm, &skip),
        })
        .py_err()?;
    let d = PyDict::new(py);
    d.set_item("nodes", stats.nodes)?;
    d.set_item("listed_nodes", stats.listed_nodes)?;
    d.set_item("listed_sectors", stats.listed_sectors)?;
    d.set_item("exact", stats.exact)?;
    d.set_item("arcs", stats.arcs)?;
    let masks = numpy::ndarray::Array2::from_shape_vec((pts.len(), words), masks)
        .expect("mask length is receivers * words")
        .into_pyarray(py);
    Ok((masks, d))
}

/// The occluders of a plant (leaf polygons and branch prisms) over their box
/// hierarchy, built once and queried for many receivers.
#[pyclass(name = "OcclusionScene", module = "polarplane._core", frozen)]
pub struct PyOcclusionScene {
    inner: OcclusionScene,
}

#[pymethods]
impl PyOcclusionScene {
    #[new]
    #[pyo3(signature = (polygons, cones, cone_owner_offset, cone_segments=6))]
    fn new(
        py: Python<'_>,
        polygons: PyReadonlyArray3<f64>,
        cones: PyReadonlyArray2<f64>,
        cone_owner_offset: u32,
        cone_segments: usize,
    ) -> PyResult<Self> {
        let occ = occluders(&polygons, &cones, cone_owner_offset, cone_segments)?;
        let inner = py.detach(|| OcclusionScene::new(occ));
        Ok(PyOcclusionScene { inner })
    }

    /// Number of occluding polygons (leaves and branch facets).
    fn __len__(&self) -> usize {
        self.inner.occluders().len()
    }

    /// (P,) whether each point (P, 3) lies inside a branch prism (behind all
    /// its faces, deeper than 1e-5 of its size), where its mask is all occluded.
    fn inside<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<f64>,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let p = vec3_rows(&points, "points")?;
        let out: Vec<bool> = py.detach(|| p.iter().map(|&q| self.inner.inside_solid(q)).collect());
        Ok(out.into_pyarray(py))
    }

    /// Masks (R, rings * ceil(sectors / 64)) uint64 and the work counters;
    /// `counter` (a `Counter`) counts the receivers done as it goes.
    #[pyo3(signature = (points, normals, skip, rings, sectors, counter=None))]
    #[allow(clippy::too_many_arguments)]
    fn masks<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<f64>,
        normals: PyReadonlyArray2<f64>,
        skip: PyReadonlyArray1<u32>,
        rings: usize,
        sectors: usize,
        counter: Option<PyRef<'_, PyCounter>>,
    ) -> PyResult<(Bound<'py, PyArray2<u64>>, Bound<'py, PyDict>)> {
        let counter = counter.as_deref();
        scene_masks(
            py,
            &self.inner,
            points,
            normals,
            skip,
            rings,
            sectors,
            counter,
        )
    }
}

/// Sky and ground-reflected light of receivers through their masks:
/// (sky (R, H, 3) lux, ground (R, H, 3) lux, sky view (R,), ground view (R,)).
/// With `points` (R, 3) and `ground` = (origin x, origin y, cell, cells,
/// luminance (G, H, 3) cd/m^2), below-horizon sectors see the ground's own
/// luminance where their rays meet it. With `mask_samples` = k, each mask
/// covers the (k n) x (k m) sub-sectors and a sector counts with its open
/// share. `complement=False` sums every own-plane receiver's open sky sectors
/// directly (the reference the complement is measured against; slower).
#[pyfunction]
#[pyo3(signature = (table, normals, masks=None, own_plane=true, points=None, ground=None, mask_samples=1, complement=true))]
#[allow(clippy::type_complexity, clippy::too_many_arguments)]
fn face_light<'py>(
    py: Python<'py>,
    table: &PyOrientationTable,
    normals: PyReadonlyArray2<f64>,
    masks: Option<PyReadonlyArray2<u64>>,
    own_plane: bool,
    points: Option<PyReadonlyArray2<f64>>,
    ground: Option<GroundArg<'py>>,
    mask_samples: usize,
    complement: bool,
) -> PyResult<LightArrays<'py>> {
    let args = LightArgs::new(
        &normals,
        masks,
        own_plane,
        points,
        ground,
        mask_samples,
        complement,
    )?;
    Ok(args.light(py, table, 0)?.0)
}

/// The four arrays of [`face_light`].
type LightArrays<'py> = (
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
);

fn light_arrays(py: Python<'_>, f: FaceLight) -> LightArrays<'_> {
    let (r, h) = (f.sky_view.len(), f.hours);
    let to3 = |v: Vec<[f64; 3]>| {
        numpy::ndarray::Array3::from_shape_vec((r, h, 3), v.into_iter().flatten().collect())
            .expect("r * h rows")
    };
    (
        to3(f.sky).into_pyarray(py),
        to3(f.ground).into_pyarray(py),
        f.sky_view.into_pyarray(py),
        f.ground_view.into_pyarray(py),
    )
}

/// A ground grid from Python: origin x, origin y, cell, cells, luminance.
type GroundArg<'py> = (f64, f64, f64, usize, PyReadonlyArray3<'py, f64>);

/// [`face_light`]'s arguments, copied out of Python.
struct LightArgs {
    normals: Vec<DVec3>,
    points: Vec<DVec3>,
    masks: Option<Vec<u64>>,
    sampling: Sampling,
    geometry: Option<(f64, f64, f64, usize)>,
    luminance: Option<Vec<f64>>,
    mask_samples: usize,
    direct_only: bool,
}

impl LightArgs {
    fn new(
        normals: &PyReadonlyArray2<f64>,
        masks: Option<PyReadonlyArray2<u64>>,
        own_plane: bool,
        points: Option<PyReadonlyArray2<f64>>,
        ground: Option<GroundArg<'_>>,
        mask_samples: usize,
        complement: bool,
    ) -> PyResult<Self> {
        // The core takes the masks flat: a (words, R) array of the same size
        // would be read as (R, words) rows of the wrong receivers.
        if let Some(m) = &masks {
            let (rows, r) = (m.as_array().nrows(), normals.as_array().nrows());
            if rows != r {
                return Err(Error::parameter(
                    "masks",
                    format!(
                        "must have one row per receiver ({r}), got shape {:?}",
                        m.as_array().shape()
                    ),
                ))
                .py_err();
            }
        }
        Ok(LightArgs {
            normals: vec3_rows(normals, "normals")?,
            points: match &points {
                Some(p) => vec3_rows(p, "points")?,
                None => Vec::new(),
            },
            masks: masks.map(|m| m.as_array().iter().copied().collect()),
            sampling: if own_plane {
                Sampling::Own
            } else {
                Sampling::Neighbours
            },
            geometry: ground.as_ref().map(|g| (g.0, g.1, g.2, g.3)),
            luminance: ground.map(|g| g.4.as_array().iter().copied().collect()),
            mask_samples,
            direct_only: own_plane && !complement,
        })
    }

    /// The light on `table`, and the coefficients if they fit in `budget` bytes.
    fn light<'py>(
        &self,
        py: Python<'py>,
        table: &PyOrientationTable,
        budget: usize,
    ) -> PyResult<(LightArrays<'py>, Option<PyFaceCoefficients>)> {
        let (f, kept) = py
            .detach(|| {
                let options = self.options();
                face_light_keeping(
                    &table.inner,
                    &self.normals,
                    self.masks.as_deref(),
                    options,
                    budget,
                )
            })
            .py_err()?;
        Ok((
            light_arrays(py, f),
            kept.map(|inner| PyFaceCoefficients { inner }),
        ))
    }

    /// The core's options, the ground grid with its luminance.
    fn options(&self) -> LightOptions<'_> {
        LightOptions {
            sampling: self.sampling,
            points: &self.points,
            ground: self.geometry.map(|g| GroundGrid {
                origin: [g.0, g.1],
                cell: g.2,
                cells: g.3,
                luminance: self.luminance.as_deref().unwrap_or(&[]),
            }),
            mask_samples: self.mask_samples,
            direct_only: self.direct_only,
        }
    }
}

/// Receivers' daylight coefficients, kept (`face_light_kept`): `light`
/// gives another day's `face_light` from them, without the masks.
#[pyclass(name = "FaceCoefficients", module = "polarplane._core", frozen)]
pub struct PyFaceCoefficients {
    inner: FaceCoefficients,
}

#[pymethods]
impl PyFaceCoefficients {
    /// The receivers' light on `table`'s day (a table of the same plane,
    /// orientation grid and dome), with the ground grid's `ground_luminance`
    /// (G, H, 3) [cd/m^2] when gathered with a grid: `face_light`'s arrays.
    #[pyo3(signature = (table, ground_luminance=None))]
    fn light<'py>(
        &self,
        py: Python<'py>,
        table: &PyOrientationTable,
        ground_luminance: Option<PyReadonlyArray3<f64>>,
    ) -> PyResult<LightArrays<'py>> {
        let lum: Option<Vec<f64>> =
            ground_luminance.map(|g| g.as_array().iter().copied().collect());
        let f = py
            .detach(|| self.inner.light(&table.inner, lum.as_deref()))
            .py_err()?;
        Ok(light_arrays(py, f))
    }

    /// Bytes held [B].
    #[getter]
    fn nbytes(&self) -> usize {
        self.inner.memory_bytes()
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }
}

/// `face_light`, keeping the receivers' daylight coefficients too if they fit
/// in `budget` bytes: its four arrays and the `FaceCoefficients` (None past
/// the budget), whose `light` gives another day's without the masks.
#[pyfunction]
#[pyo3(signature = (table, normals, masks=None, own_plane=true, points=None, ground=None, mask_samples=1, complement=true, budget=0))]
#[allow(clippy::type_complexity, clippy::too_many_arguments)]
fn face_light_kept<'py>(
    py: Python<'py>,
    table: &PyOrientationTable,
    normals: PyReadonlyArray2<f64>,
    masks: Option<PyReadonlyArray2<u64>>,
    own_plane: bool,
    points: Option<PyReadonlyArray2<f64>>,
    ground: Option<GroundArg<'py>>,
    mask_samples: usize,
    complement: bool,
    budget: usize,
) -> PyResult<(LightArrays<'py>, Option<PyFaceCoefficients>)> {
    let args = LightArgs::new(
        &normals,
        masks,
        own_plane,
        points,
        ground,
        mask_samples,
        complement,
    )?;
    args.light(py, table, budget)
}

/// Visibility_1 factors (L,): each leaf's crown `crown_of` (L,) among the
/// crowns' centres (T, 3) [m] and radii (T,) [m].
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn visibility_1<'py>(
    py: Python<'py>,
    centers: PyReadonlyArray2<f64>,
    crown_of: PyReadonlyArray1<i64>,
    crown_centers: PyReadonlyArray2<f64>,
    crown_radii: PyReadonlyArray1<f64>,
    sun: [f64; 3],
    floor: f64,
    extinction: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let c = vec3_rows(&centers, "centers")?;
    let cc = vec3_rows(&crown_centers, "crown_centers")?;
    let radii = crown_radii.as_array().to_vec();
    if radii.len() != cc.len() {
        return Err(Error::parameter(
            "crown_radii",
            format!(
                "needs one radius per crown centre, {} for {}",
                radii.len(),
                cc.len()
            ),
        ))
        .py_err();
    }
    let crowns: Vec<heuristics::Crown> = cc
        .iter()
        .zip(&radii)
        .map(|(&center, &radius)| heuristics::Crown { center, radius })
        .collect();
    let of = crown_of
        .as_array()
        .iter()
        .map(|&t| usize::try_from(t).unwrap_or(usize::MAX))
        .collect::<Vec<_>>();
    let v = py
        .detach(|| {
            heuristics::visibility_1(
                &c,
                &of,
                &crowns,
                DVec3::from(sun),
                V1Params { floor, extinction },
            )
        })
        .py_err()?;
    Ok(v.into_pyarray(py))
}

/// Visibility_2 factors (L,).
#[pyfunction]
fn visibility_2<'py>(
    py: Python<'py>,
    centers: PyReadonlyArray2<f64>,
    normals: PyReadonlyArray2<f64>,
    areas: PyReadonlyArray1<f64>,
    edge_on: f64,
    parallel: f64,
    dispersion: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let c = vec3_rows(&centers, "centers")?;
    let n = vec3_rows(&normals, "normals")?;
    let a = areas.as_array().to_vec();
    let p = V2Params {
        edge_on,
        parallel,
        dispersion,
    };
    let v = py
        .detach(|| heuristics::visibility_2(&c, &n, &a, p))
        .py_err()?;
    Ok(v.into_pyarray(py))
}

/// Visibility_3 factors (L, H).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn visibility_3<'py>(
    py: Python<'py>,
    centers: PyReadonlyArray2<f64>,
    normals: PyReadonlyArray2<f64>,
    areas: PyReadonlyArray1<f64>,
    suns: PyReadonlyArray2<f64>,
    edge_on: f64,
    parallel: f64,
    dispersion: f64,
    sun_boost: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let c = vec3_rows(&centers, "centers")?;
    let n = vec3_rows(&normals, "normals")?;
    let s = vec3_rows(&suns, "suns")?;
    let a = areas.as_array().to_vec();
    let p = V3Params {
        edge_on,
        parallel,
        dispersion,
        sun_boost,
    };
    let h = s.len();
    let v = py
        .detach(|| heuristics::visibility_3(&c, &n, &a, &s, p))
        .py_err()?;
    Ok(numpy::ndarray::Array2::from_shape_vec((c.len(), h), v)
        .expect("leaves * hours")
        .into_pyarray(py))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyCounter>()?;
    m.add_class::<PyOcclusionScene>()?;
    m.add_class::<PyFaceCoefficients>()?;
    m.add_function(wrap_pyfunction!(face_light, m)?)?;
    m.add_function(wrap_pyfunction!(face_light_kept, m)?)?;
    m.add_function(wrap_pyfunction!(occlusion_masks, m)?)?;
    m.add_function(wrap_pyfunction!(visibility_1, m)?)?;
    m.add_function(wrap_pyfunction!(visibility_2, m)?)?;
    m.add_function(wrap_pyfunction!(visibility_3, m)?)?;
    Ok(())
}
