//! Binding of `polarplane_core::render`: camera rays and rendered frames (one per hour).
//!
//! Converts numpy arrays to the core's vectors and back, maps errors, and
//! releases the GIL while the frame renders. No logic lives here.

use numpy::ndarray::{Array2, Array3, Array4};
use numpy::{
    IntoPyArray, PyArray2, PyArray3, PyArray4, PyReadonlyArray1, PyReadonlyArray2,
    PyReadonlyArray3, PyReadonlyArray4, PyUntypedArrayMethods,
};
use polarplane_core::geometry::DVec3;
use polarplane_core::render::{
    render_hours, Albedo, Camera, GroundMesh, Lighting, Materials, Sampling, SkyTable,
};
use polarplane_core::Error;
use pyo3::prelude::*;

use crate::dome::vec3_rows;
use crate::errors::PyResultExt;
use crate::raycast::{param, PyRayScene};

fn vec3(name: &str, a: &PyReadonlyArray1<'_, f64>) -> PyResult<DVec3> {
    let v = a.as_array();
    if v.len() != 3 {
        return param(name, format!("must have shape (3,), got {:?}", a.shape()));
    }
    Ok(DVec3::new(v[0], v[1], v[2]))
}

/// (1, 3) -> one colour for all, (N, 3) -> one per item.
fn albedo(name: &str, a: &PyReadonlyArray2<'_, f64>) -> PyResult<Albedo> {
    let v = vec3_rows(a, name)?;
    Ok(if v.len() == 1 {
        Albedo::Uniform(v[0])
    } else {
        Albedo::PerItem(v)
    })
}

#[allow(clippy::too_many_arguments)]
fn camera(
    position: PyReadonlyArray1<'_, f64>,
    target: PyReadonlyArray1<'_, f64>,
    up: PyReadonlyArray1<'_, f64>,
    fov_deg: f64,
    width: usize,
    height: usize,
) -> PyResult<Camera> {
    Camera::new(
        vec3("position", &position)?,
        vec3("target", &target)?,
        vec3("up", &up)?,
        fov_deg,
        width,
        height,
    )
    .py_err()
}

/// Unit directions (N, 3) of the camera rays through image points `xy` (N, 2) [px].
#[pyfunction]
#[pyo3(signature = (position, target, up, fov_deg, width, height, xy))]
#[allow(clippy::too_many_arguments)]
fn camera_directions<'py>(
    py: Python<'py>,
    position: PyReadonlyArray1<'py, f64>,
    target: PyReadonlyArray1<'py, f64>,
    up: PyReadonlyArray1<'py, f64>,
    fov_deg: f64,
    width: usize,
    height: usize,
    xy: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let c = camera(position, target, up, fov_deg, width, height)?;
    let a = xy.as_array();
    if a.ncols() != 2 {
        return param(
            "xy",
            format!("must have shape (N, 2), got {:?}", xy.shape()),
        );
    }
    let out = Array2::from_shape_fn((a.nrows(), 3), |(i, j)| {
        c.direction(a[[i, 0]], a[[i, 1]])[j]
    });
    Ok(out.into_pyarray(py))
}

/// Rows `(N, 3)` of slice `k` of a `(K, N, 3)` array.
fn rows3_of(a: &PyReadonlyArray3<'_, f64>, k: usize) -> Vec<DVec3> {
    let v = a.as_array();
    (0..v.shape()[1])
        .map(|i| DVec3::new(v[[k, i, 0]], v[[k, i, 1]], v[[k, i, 2]]))
        .collect()
}

/// Renders one frame per hour with the same camera samples; returns (images
/// (K, H, W, 3) float32, kinds (K, H, W) int8). Per-hour inputs carry a
/// leading axis of K hours: leaf_front, leaf_back (K, L, 3), ground_sky
/// (K, V, 3), ambient, sun_direction, sun_illuminance (K, 3), sky_table
/// (K, E, A, 3).
#[pyfunction]
#[pyo3(signature = (
    scene, ground_triangles, ground_vertex_count,
    leaf_front, leaf_back, leaf_normals, ground_sky, ambient, sun_direction, sun_illuminance,
    sky_table, sun_disc, ground_plane,
    leaf_albedo, bark_albedo, ground_albedo,
    position, target, up, fov_deg, width, height,
    spp, seed, jitter
))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn render_frames<'py>(
    py: Python<'py>,
    scene: &PyRayScene,
    ground_triangles: PyReadonlyArray2<'py, i64>,
    ground_vertex_count: usize,
    leaf_front: PyReadonlyArray3<'py, f64>,
    leaf_back: PyReadonlyArray3<'py, f64>,
    leaf_normals: Option<PyReadonlyArray2<'py, f64>>,
    ground_sky: PyReadonlyArray3<'py, f64>,
    ambient: PyReadonlyArray2<'py, f64>,
    sun_direction: PyReadonlyArray2<'py, f64>,
    sun_illuminance: PyReadonlyArray2<'py, f64>,
    sky_table: PyReadonlyArray4<'py, f64>,
    sun_disc: bool,
    ground_plane: bool,
    leaf_albedo: PyReadonlyArray2<'py, f64>,
    bark_albedo: PyReadonlyArray1<'py, f64>,
    ground_albedo: PyReadonlyArray2<'py, f64>,
    position: PyReadonlyArray1<'py, f64>,
    target: PyReadonlyArray1<'py, f64>,
    up: PyReadonlyArray1<'py, f64>,
    fov_deg: f64,
    width: usize,
    height: usize,
    spp: usize,
    seed: u64,
    jitter: bool,
) -> PyResult<(Bound<'py, PyArray4<f32>>, Bound<'py, PyArray3<i8>>)> {
    let cam = camera(position, target, up, fov_deg, width, height)?;
    let gt = ground_triangles.as_array();
    if gt.ncols() != 3 {
        return param(
            "ground_triangles",
            format!("must have shape (T, 3), got {:?}", ground_triangles.shape()),
        );
    }
    let mut tris = Vec::with_capacity(gt.nrows());
    for (i, r) in gt.rows().into_iter().enumerate() {
        let mut t = [0u32; 3];
        for k in 0..3 {
            t[k] = u32::try_from(r[k]).map_err(|_| {
                crate::errors::to_py(Error::geometry(
                    "ground triangle",
                    i,
                    format!("has a negative or too large vertex index {}", r[k]),
                ))
            })?;
        }
        tris.push(t);
    }
    let ground = GroundMesh {
        triangles: tris,
        vertex_count: ground_vertex_count,
    };
    // Every per-hour array must have K rows of the right shape.
    let hours = leaf_front.shape()[0];
    let per_hour: [(&str, &[usize], usize); 7] = [
        ("leaf_front", leaf_front.shape(), 3),
        ("leaf_back", leaf_back.shape(), 3),
        ("ground_sky", ground_sky.shape(), 3),
        ("ambient", ambient.shape(), 2),
        ("sun_direction", sun_direction.shape(), 2),
        ("sun_illuminance", sun_illuminance.shape(), 2),
        ("sky_table", sky_table.shape(), 4),
    ];
    for (name, shape, ndim) in per_hour {
        if shape.len() != ndim || shape[0] != hours || shape[ndim - 1] != 3 {
            return param(
                name,
                format!(
                    "must have {hours} hours on its first axis and 3 channels last, got {shape:?}"
                ),
            );
        }
    }
    let normals = match &leaf_normals {
        Some(n) => vec3_rows(n, "leaf_normals")?,
        None => Vec::new(),
    };
    let (amb, sd, se) = (
        ambient.as_array(),
        sun_direction.as_array(),
        sun_illuminance.as_array(),
    );
    let st = sky_table.as_array();
    let (ne, na) = (st.shape()[1], st.shape()[2]);
    let mut lightings = Vec::with_capacity(hours);
    for k in 0..hours {
        let values: Vec<DVec3> = (0..ne * na)
            .map(|q| {
                let (i, j) = (q / na, q % na);
                DVec3::new(st[[k, i, j, 0]], st[[k, i, j, 1]], st[[k, i, j, 2]])
            })
            .collect();
        lightings.push(Lighting {
            leaf_front: rows3_of(&leaf_front, k),
            leaf_back: rows3_of(&leaf_back, k),
            leaf_normals: normals.clone(),
            ground_sky: rows3_of(&ground_sky, k),
            ambient: DVec3::new(amb[[k, 0]], amb[[k, 1]], amb[[k, 2]]),
            sun_direction: DVec3::new(sd[[k, 0]], sd[[k, 1]], sd[[k, 2]]),
            sun_illuminance: DVec3::new(se[[k, 0]], se[[k, 1]], se[[k, 2]]),
            sky: SkyTable::new(ne, na, values).py_err()?,
            sun_disc,
            ground_plane,
        });
    }
    let materials = Materials {
        leaf: albedo("leaf_albedo", &leaf_albedo)?,
        bark: vec3("bark_albedo", &bark_albedo)?,
        ground: albedo("ground_albedo", &ground_albedo)?,
    };
    let sampling = Sampling { spp, seed, jitter };
    let core = &scene.inner;
    let frames = py
        .detach(|| render_hours(core, &ground, &lightings, &materials, &cam, sampling))
        .py_err()?;
    let flat: Vec<f32> = frames
        .iter()
        .flat_map(|f| f.pixels.iter().flatten().copied())
        .collect();
    let image = Array4::from_shape_vec((hours, height, width, 3), flat).expect("K x H x W x 3");
    let kinds = Array3::from_shape_vec(
        (hours, height, width),
        frames
            .iter()
            .flat_map(|f| f.kinds.iter().map(|&k| k as i8))
            .collect(),
    )
    .expect("K x H x W kinds");
    Ok((image.into_pyarray(py), kinds.into_pyarray(py)))
}

/// Adds `camera_directions`, `render_frames` and `SUN_ANGULAR_RADIUS` [rad] to `_core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(camera_directions, m)?)?;
    m.add_function(wrap_pyfunction!(render_frames, m)?)?;
    m.add(
        "SUN_ANGULAR_RADIUS",
        polarplane_core::render::SUN_ANGULAR_RADIUS,
    )?;
    Ok(())
}
