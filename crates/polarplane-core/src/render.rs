//! The renderer: camera rays against the plant and the ground, shaded from
//! illumination computed beforehand (one hour at a time).
//!
//! The renderer computes no sky or leaf lighting of its own. For each pixel it
//! casts `spp` stratified rays from a perspective [`Camera`] into a
//! [`RayScene`] (the BVH of the `raycast` module) and shades the nearest hit
//! from the inputs of [`Lighting`] and [`Materials`]:
//!
//! - a leaf `i`: `L = ρ_leaf ⊙ E_i / π`, with `E_i` the leaf's front or back
//!   illuminance as the camera sees the front (`d · n < 0`) or the back;
//! - a branch (truncated cone, outward normal `n`):
//!   `E = E_amb (1 + n_z) / 2 + ρ_g ⊙ E_g (1 − n_z) / 2 + E_sun max(0, n · s) V_sun`,
//!   where `(1 + n_z)/2` and `(1 − n_z)/2` are the view factors to the sky
//!   and to the ground of an unobstructed plane of normal `n` (isotropic sky,
//!   the open ground below: `E_g = E_amb + E_sun max(0, s_z)`, `ρ_g` the
//!   ground's mean albedo; no ground term when there is no ground) and
//!   `V_sun` a shadow ray towards the sun;
//! - a ground triangle: `E = Σ_k w_k E_sky,k + E_sun max(0, n · s) V_sun`, the
//!   per-vertex sky illuminance (occlusion by the tree included by the
//!   caller) interpolated with the hit's barycentrics `w`, plus the sun with a
//!   shadow ray per sample, so the tree's shadow is crisp;
//! - beyond the ground mesh (optional), the plane `z = 0` as open ground:
//!   `E = E_amb + E_sun max(0, s_z) V_sun`;
//! - a ray that hits nothing: the sky [`SkyTable`] in its direction, plus the
//!   sun's disc (optional) of radiance `E_sun / Ω_sun`.
//!
//! Lambertian surfaces: `L = ρ E / π` [cd/m^2 with E in lux]. Colours are
//! three channels multiplied channel by channel (`⊙`); the core does not know
//! which space they are in, so the caller passes every illuminance, the sky
//! and the albedos in one linear RGB space (python/polarplane/render.py uses
//! linear sRGB and converts back to XYZ).
//!
//! Determinism: pixel `p`'s jitter comes from the stream keyed by
//! `(seed, p)` ([`receiver_rng`]), so an image does not depend on the thread
//! count.

use rand::Rng;
use rand_pcg::Pcg64;
use rayon::prelude::*;

use crate::error::{check_range, Error, Result};
use crate::geometry::{unit_direction, DVec3};
use crate::raycast::hemisphere::receiver_rng;
use crate::raycast::{Hit, PrimitiveKind, RayScene, RECEIVER_OFFSET};

/// Mean angular radius of the sun's disc seen from the earth [rad] (16 arc minutes).
pub const SUN_ANGULAR_RADIUS: f64 = 16.0 / 60.0 * std::f64::consts::PI / 180.0;

/// What a pixel shows, by the kind most of its samples hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i8)]
pub enum PixelKind {
    Sky = -1,
    Leaf = 0,
    Branch = 1,
    Ground = 2,
    /// The plane `z = 0` beyond the ground mesh.
    GroundPlane = 3,
}

/// A pinhole perspective camera.
///
/// Image coordinates `(x, y)` [px] run from the top-left corner of the image
/// (`x` right, `y` down); pixel `(column j, row i)` covers `[j, j+1) × [i, i+1)`.
/// The ray through `(x, y)` has direction
/// `f + (2x/W - 1) tan(fov/2) (W/H) r + (1 - 2y/H) tan(fov/2) u` (normalised),
/// with `f` the unit direction to the target, `r = f × up / |f × up|` and
/// `u = r × f`: the image centre looks at the target, its top and bottom edges
/// make an angle `fov/2` with `f`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub position: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    tan_half: f64,
    pub width: usize,
    pub height: usize,
}

impl Camera {
    /// A camera at `position` [m] looking at `target` [m], with `up` the world
    /// direction that appears upwards (+z usually), vertical field of view
    /// `fov_deg` in (0, 179] [deg], and an image of `width × height` [px].
    pub fn new(
        position: DVec3,
        target: DVec3,
        up: DVec3,
        fov_deg: f64,
        width: usize,
        height: usize,
    ) -> Result<Camera> {
        for (name, v) in [("position", position), ("target", target), ("up", up)] {
            if !v.is_finite() {
                return Err(Error::parameter(name, format!("must be finite, got {v}")));
            }
        }
        check_range("fov_deg", fov_deg, 1e-3, 179.0, "deg")?;
        for (name, n) in [("width", width), ("height", height)] {
            if !(1..=16384).contains(&n) {
                return Err(Error::parameter(
                    name,
                    format!("must lie in [1, 16384] px, got {n}"),
                ));
            }
        }
        let f = target - position;
        if f.length() <= 1e-12 {
            return Err(Error::parameter(
                "target",
                "must differ from the camera position",
            ));
        }
        let f = f.normalize();
        let r = f.cross(up);
        if r.length() <= 1e-9 * up.length().max(1e-300) || up.length() == 0.0 {
            return Err(Error::parameter(
                "up",
                format!("must be non-zero and not parallel to the view direction, got {up}"),
            ));
        }
        let r = r.normalize();
        Ok(Camera {
            position,
            forward: f,
            right: r,
            up: r.cross(f),
            tan_half: (fov_deg.to_radians() / 2.0).tan(),
            width,
            height,
        })
    }

    /// The unit direction of the ray through image point `(x, y)` [px].
    pub fn direction(&self, x: f64, y: f64) -> DVec3 {
        let (w, h) = (self.width as f64, self.height as f64);
        let sx = (2.0 * x / w - 1.0) * self.tan_half * (w / h);
        let sy = (1.0 - 2.0 * y / h) * self.tan_half;
        (self.forward + self.right * sx + self.up * sy).normalize()
    }
}

/// Sky radiance on a latitude-longitude grid, bilinearly interpolated.
///
/// Entry `(i, j)` is the radiance (three channels, [cd/m^2]) in the direction
/// of elevation `(i + 0.5) · 90° / n_elevation` and azimuth
/// `(j + 0.5) · 360° / n_azimuth` (from north, clockwise: direction
/// `(sin az cos el, cos az cos el, sin el)`). Azimuth wraps around; elevation
/// is clamped to the first and last rows, so directions below the horizon
/// take the horizon row.
#[derive(Debug, Clone, PartialEq)]
pub struct SkyTable {
    n_elevation: usize,
    n_azimuth: usize,
    values: Vec<DVec3>,
}

impl SkyTable {
    /// `values` row-major `n_elevation × n_azimuth`.
    pub fn new(n_elevation: usize, n_azimuth: usize, values: Vec<DVec3>) -> Result<SkyTable> {
        if n_elevation < 1 || n_azimuth < 1 {
            return Err(Error::parameter(
                "sky_table",
                format!("needs at least 1 x 1 entries, got {n_elevation} x {n_azimuth}"),
            ));
        }
        if values.len() != n_elevation * n_azimuth {
            return Err(Error::parameter(
                "sky_table",
                format!(
                    "must have {n_elevation} x {n_azimuth} entries, got {}",
                    values.len()
                ),
            ));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(Error::parameter(
                "sky_table",
                format!("entry {i} is not finite: {}", values[i]),
            ));
        }
        Ok(SkyTable {
            n_elevation,
            n_azimuth,
            values,
        })
    }

    /// The radiance in unit direction `d`.
    pub fn lookup(&self, d: DVec3) -> DVec3 {
        let el = d.z.clamp(-1.0, 1.0).asin().to_degrees();
        let az = d.x.atan2(d.y).to_degrees().rem_euclid(360.0);
        // Continuous grid coordinates: entry i sits at i + 0.5.
        let fi =
            (el / 90.0 * self.n_elevation as f64 - 0.5).clamp(0.0, (self.n_elevation - 1) as f64);
        let fj = az / 360.0 * self.n_azimuth as f64 - 0.5;
        let i0 = fi.floor() as usize;
        let i1 = (i0 + 1).min(self.n_elevation - 1);
        let wi = fi - i0 as f64;
        let j0f = fj.floor();
        let wj = fj - j0f;
        let n = self.n_azimuth as i64;
        let j0 = (j0f as i64).rem_euclid(n) as usize;
        let j1 = (j0 + 1) % self.n_azimuth;
        let at = |i: usize, j: usize| self.values[i * self.n_azimuth + j];
        let lo = at(i0, j0) * (1.0 - wj) + at(i0, j1) * wj;
        let hi = at(i1, j0) * (1.0 - wj) + at(i1, j1) * wj;
        lo * (1.0 - wi) + hi * wi
    }
}

/// A colour that is either one value for all or one per item.
#[derive(Debug, Clone, PartialEq)]
pub enum Albedo {
    Uniform(DVec3),
    PerItem(Vec<DVec3>),
}

impl Albedo {
    fn get(&self, i: usize) -> DVec3 {
        match self {
            Albedo::Uniform(a) => *a,
            Albedo::PerItem(v) => v[i],
        }
    }

    fn mean(&self) -> DVec3 {
        match self {
            Albedo::Uniform(a) => *a,
            Albedo::PerItem(v) if v.is_empty() => DVec3::ZERO,
            Albedo::PerItem(v) => v.iter().copied().sum::<DVec3>() / v.len() as f64,
        }
    }

    fn check(&self, name: &str, n: usize) -> Result<()> {
        let values: &[DVec3] = match self {
            Albedo::Uniform(a) => std::slice::from_ref(a),
            Albedo::PerItem(v) => {
                if v.len() != n {
                    return Err(Error::parameter(
                        name,
                        format!("must have 1 or {n} entries, got {}", v.len()),
                    ));
                }
                v
            }
        };
        check_colours(name, values, true)
    }
}

/// Albedos must lie in [0, 1]; illuminances and radiances need only be finite:
/// the core's channels are the caller's linear RGB, where a colour outside its
/// gamut has a negative channel (python/polarplane/render.py refuses negative
/// CIE XYZ, the space the user gives, before converting).
fn check_colours(name: &str, v: &[DVec3], albedo: bool) -> Result<()> {
    for (i, c) in v.iter().enumerate() {
        let bad = !c.is_finite() || (albedo && (c.min_element() < 0.0 || c.max_element() > 1.0));
        if bad {
            let range = if albedo { "in [0, 1]" } else { "finite" };
            return Err(Error::parameter(
                name,
                format!("entry {i} must be {range}, got {c}"),
            ));
        }
    }
    Ok(())
}

/// The ground mesh as the renderer needs it: vertex indices of each ground
/// triangle (a ground primitive's id indexes this list).
#[derive(Debug, Clone, PartialEq)]
pub struct GroundMesh {
    pub triangles: Vec<[u32; 3]>,
    pub vertex_count: usize,
}

/// Surface colours (reflectances in [0, 1] per channel).
#[derive(Debug, Clone, PartialEq)]
pub struct Materials {
    /// One for all leaves, or one per leaf.
    pub leaf: Albedo,
    pub bark: DVec3,
    /// One for all, or one per ground vertex (interpolated).
    pub ground: Albedo,
}

/// The illumination of one hour, all of it computed beforehand.
#[derive(Debug, Clone, PartialEq)]
pub struct Lighting {
    /// Per leaf, the illuminance on its front and on its back face [lux].
    pub leaf_front: Vec<DVec3>,
    pub leaf_back: Vec<DVec3>,
    /// Optional per-leaf unit normals deciding which face the camera sees
    /// (empty: the hit triangle's normal, from the vertex order).
    pub leaf_normals: Vec<DVec3>,
    /// Per ground vertex, the sky illuminance with the tree's occlusion [lux].
    pub ground_sky: Vec<DVec3>,
    /// Sky illuminance on an open horizontal plane [lux]: the branches'
    /// ambient term and the open ground beyond the mesh.
    pub ambient: DVec3,
    /// Unit direction towards the sun (z <= 0: no sunlight).
    pub sun_direction: DVec3,
    /// Direct beam illuminance on a plane facing the sun [lux].
    pub sun_illuminance: DVec3,
    pub sky: SkyTable,
    /// Whether rays that reach the sky inside the sun's disc see the sun.
    pub sun_disc: bool,
    /// Whether rays missing the scene downwards hit the plane `z = 0`.
    pub ground_plane: bool,
}

/// Anti-aliasing: `spp` samples per pixel, stratified. When `spp` is a
/// square `n²` they are one per cell of an `n × n` grid; otherwise one per
/// row and per column of an `spp × spp` grid (N-rooks: a Latin hypercube,
/// with columns shuffled). With `jitter` each sample is uniform in its cell,
/// else at the cell's centre (spp = 1: the pixel centre).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sampling {
    pub spp: usize,
    pub seed: u64,
    pub jitter: bool,
}

/// A rendered frame: `height × width` row-major, top row first.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    /// Mean radiance of each pixel's samples [cd/m^2 per channel].
    pub pixels: Vec<[f32; 3]>,
    /// What most of each pixel's samples hit (ties: the lower code).
    pub kinds: Vec<PixelKind>,
}

/// One row of an image: the pixels' radiance and kinds.
type ImageRow = (Vec<[f32; 3]>, Vec<PixelKind>);

/// The sample positions within a pixel, in [0, 1)².
fn pixel_samples(s: Sampling, rng: &mut Pcg64, out: &mut Vec<(f64, f64)>) {
    out.clear();
    let n = (s.spp as f64).sqrt().round() as usize;
    let xi = |rng: &mut Pcg64| -> f64 {
        if s.jitter {
            rng.random::<f64>()
        } else {
            0.5
        }
    };
    if n * n == s.spp {
        for a in 0..n {
            for b in 0..n {
                let x = (b as f64 + xi(rng)) / n as f64;
                let y = (a as f64 + xi(rng)) / n as f64;
                out.push((x, y));
            }
        }
    } else {
        let m = s.spp;
        let mut cols: Vec<usize> = (0..m).collect();
        if s.jitter {
            for i in (1..m).rev() {
                cols.swap(i, rng.random_range(0..=i));
            }
        }
        for (k, &c) in cols.iter().enumerate() {
            let y = (k as f64 + xi(rng)) / m as f64;
            let x = (c as f64 + xi(rng)) / m as f64;
            out.push((x, y));
        }
    }
}

struct Shader<'a> {
    scene: &'a RayScene,
    ground: &'a GroundMesh,
    light: &'a Lighting,
    mats: &'a Materials,
    /// Cosine of the sun's angular radius.
    cos_sun: f64,
    /// Radiance of the sun's disc.
    sun_radiance: DVec3,
    /// Radiance × π of the open ground that the branches see below them,
    /// `ρ_g ⊙ (E_amb + E_sun max(0, s_z))` (zero without a ground).
    ground_exitance: DVec3,
    sunlit: bool,
    camera_z: f64,
}

impl Shader<'_> {
    /// The sun's contribution `E_sun max(0, n·s) V_sun` at `point` of normal `n`.
    fn sun(&self, point: DVec3, n: DVec3, own: Option<crate::raycast::PrimitiveKey>) -> DVec3 {
        if !self.sunlit {
            return DVec3::ZERO;
        }
        let s = self.light.sun_direction;
        let cos = n.dot(s);
        if cos <= 0.0 {
            return DVec3::ZERO;
        }
        let o = point + n * RECEIVER_OFFSET;
        if self.scene.occluded_unit(o, s, 0.0, f64::INFINITY, own) {
            DVec3::ZERO
        } else {
            self.light.sun_illuminance * cos
        }
    }

    /// The radiance seen along unit direction `d` from `o`, given the ray's
    /// nearest hit `hit` (None: it hits nothing), and what it shows.
    fn shade(&self, o: DVec3, d: DVec3, hit: Option<&Hit>) -> Result<(DVec3, PixelKind)> {
        let inv_pi = std::f64::consts::FRAC_1_PI;
        let Some(h) = hit else {
            // Open ground beyond the mesh, then the sky.
            if self.light.ground_plane && d.z < 0.0 && self.camera_z > 0.0 {
                let p = o + d * (-self.camera_z / d.z);
                let p = DVec3::new(p.x, p.y, 0.0);
                let e = self.light.ambient + self.sun(p, DVec3::Z, None);
                return Ok((self.mats.ground.mean() * e * inv_pi, PixelKind::GroundPlane));
            }
            let mut l = self.light.sky.lookup(d);
            if self.light.sun_disc && self.sunlit && d.dot(self.light.sun_direction) >= self.cos_sun
            {
                l += self.sun_radiance;
            }
            return Ok((l, PixelKind::Sky));
        };
        let id = h.key.id as usize;
        match h.key.kind {
            PrimitiveKind::Leaf => {
                let n = self.light.leaf_normals.get(id).copied().unwrap_or(h.normal);
                let table = if d.dot(n) < 0.0 {
                    &self.light.leaf_front
                } else {
                    &self.light.leaf_back
                };
                let e = *table.get(id).ok_or_else(|| {
                    Error::parameter(
                        "leaf_front",
                        format!("has {} leaves but the scene has leaf id {id}", table.len()),
                    )
                })?;
                let rho = match &self.mats.leaf {
                    Albedo::PerItem(v) if id >= v.len() => {
                        return Err(Error::parameter(
                            "leaf_albedo",
                            format!("has {} leaves but the scene has leaf id {id}", v.len()),
                        ))
                    }
                    a => a.get(id),
                };
                Ok((rho * e * inv_pi, PixelKind::Leaf))
            }
            PrimitiveKind::Branch => {
                // The outward normal; an open cone seen from inside shows its inner face.
                let n = if d.dot(h.normal) > 0.0 {
                    -h.normal
                } else {
                    h.normal
                };
                let e = self.light.ambient * (0.5 * (1.0 + n.z))
                    + self.ground_exitance * (0.5 * (1.0 - n.z))
                    + self.sun(h.point, n, Some(h.key));
                Ok((self.mats.bark * e * inv_pi, PixelKind::Branch))
            }
            PrimitiveKind::Ground => {
                let tri = *self.ground.triangles.get(id).ok_or_else(|| {
                    Error::parameter(
                        "ground_triangles",
                        format!(
                            "has {} triangles but the scene has ground id {id}",
                            self.ground.triangles.len()
                        ),
                    )
                })?;
                // Barycentric weights of (v0, v1, v2) from hit = v0 + u e1 + v e2.
                let (u, v) = (h.uv[0], h.uv[1]);
                let w = [1.0 - u - v, u, v];
                let mut e_sky = DVec3::ZERO;
                let mut rho = DVec3::ZERO;
                for k in 0..3 {
                    let vi = tri[k] as usize;
                    e_sky += self.light.ground_sky[vi] * w[k];
                    rho += self.mats.ground.get(vi) * w[k];
                }
                // The face the camera sees.
                let n = if d.dot(h.normal) > 0.0 {
                    -h.normal
                } else {
                    h.normal
                };
                let e = e_sky + self.sun(h.point, n, Some(h.key));
                Ok((rho * e * inv_pi, PixelKind::Ground))
            }
        }
    }
}

/// Checks one hour's lighting against the scene's counts and returns it with
/// unit leaf normals and sun direction.
fn prepare(l: &Lighting, ground: &GroundMesh, materials: &Materials) -> Result<Lighting> {
    if l.leaf_back.len() != l.leaf_front.len() {
        return Err(Error::parameter(
            "leaf_back",
            format!(
                "must have one entry per leaf ({}), got {}",
                l.leaf_front.len(),
                l.leaf_back.len()
            ),
        ));
    }
    if !l.leaf_normals.is_empty() && l.leaf_normals.len() != l.leaf_front.len() {
        return Err(Error::parameter(
            "leaf_normals",
            format!(
                "must be empty or have one entry per leaf ({}), got {}",
                l.leaf_front.len(),
                l.leaf_normals.len()
            ),
        ));
    }
    if l.ground_sky.len() != ground.vertex_count {
        return Err(Error::parameter(
            "ground_sky",
            format!(
                "must have one entry per ground vertex ({}), got {}",
                ground.vertex_count,
                l.ground_sky.len()
            ),
        ));
    }
    check_colours("leaf_front", &l.leaf_front, false)?;
    check_colours("leaf_back", &l.leaf_back, false)?;
    check_colours("ground_sky", &l.ground_sky, false)?;
    check_colours("ambient", &[l.ambient], false)?;
    check_colours("sun_illuminance", &[l.sun_illuminance], false)?;
    let leaf_normals = l
        .leaf_normals
        .iter()
        .enumerate()
        .map(|(i, &n)| {
            unit_direction(n).ok_or_else(|| {
                Error::parameter(
                    "leaf_normals",
                    format!("entry {i} must be a finite non-zero vector, got {n}"),
                )
            })
        })
        .collect::<Result<Vec<DVec3>>>()?;
    let sun_direction = unit_direction(l.sun_direction).ok_or_else(|| {
        Error::parameter(
            "sun_direction",
            format!("must be a finite non-zero vector, got {}", l.sun_direction),
        )
    })?;
    materials.leaf.check("leaf_albedo", l.leaf_front.len())?;
    Ok(Lighting {
        leaf_normals,
        sun_direction,
        ..l.clone()
    })
}

/// Renders one frame of `scene` (leaves with ids indexing `lighting`'s leaf
/// lists, branches, and ground triangles with ids indexing `ground`) seen by
/// `camera`, in parallel over rows.
pub fn render(
    scene: &RayScene,
    ground: &GroundMesh,
    lighting: &Lighting,
    materials: &Materials,
    camera: &Camera,
    sampling: Sampling,
) -> Result<Image> {
    let mut frames = render_hours(
        scene,
        ground,
        std::slice::from_ref(lighting),
        materials,
        camera,
        sampling,
    )?;
    Ok(frames.pop().expect("one frame per lighting"))
}

/// Renders one frame per hour's `lightings`, all seen by `camera` with the
/// same samples: each camera ray is traced once and its nearest hit shaded
/// for every hour (the hit does not depend on the hour; the sun's shadow
/// rays and the sky do). Frame `k` equals `render(.., &lightings[k], ..)`
/// bit for bit.
pub fn render_hours(
    scene: &RayScene,
    ground: &GroundMesh,
    lightings: &[Lighting],
    materials: &Materials,
    camera: &Camera,
    sampling: Sampling,
) -> Result<Vec<Image>> {
    if !(1..=4096).contains(&sampling.spp) {
        return Err(Error::parameter(
            "spp",
            format!(
                "must lie in [1, 4096] samples per pixel, got {}",
                sampling.spp
            ),
        ));
    }
    for (i, t) in ground.triangles.iter().enumerate() {
        if t.iter().any(|&v| v as usize >= ground.vertex_count) {
            return Err(Error::geometry(
                "ground triangle",
                i,
                format!(
                    "has a vertex index out of [0, {}): {t:?}",
                    ground.vertex_count
                ),
            ));
        }
    }
    materials
        .ground
        .check("ground_albedo", ground.vertex_count)?;
    check_colours("bark_albedo", &[materials.bark], true)?;
    let lights = lightings
        .iter()
        .map(|l| prepare(l, ground, materials))
        .collect::<Result<Vec<Lighting>>>()?;
    let cos_sun = SUN_ANGULAR_RADIUS.cos();
    let omega_sun = std::f64::consts::TAU * (1.0 - cos_sun);
    let has_ground = !ground.triangles.is_empty();
    let shaders: Vec<Shader> = lights
        .iter()
        .map(|light| {
            let sunlit = light.sun_direction.z > 0.0 && light.sun_illuminance.max_element() > 0.0;
            let open_ground = if sunlit {
                light.ambient + light.sun_illuminance * light.sun_direction.z
            } else {
                light.ambient
            };
            let ground_exitance = if has_ground || light.ground_plane {
                materials.ground.mean() * open_ground
            } else {
                DVec3::ZERO
            };
            Shader {
                scene,
                ground,
                light,
                mats: materials,
                cos_sun,
                sun_radiance: light.sun_illuminance / omega_sun,
                ground_exitance,
                sunlit,
                camera_z: camera.position.z,
            }
        })
        .collect();
    let n_hours = shaders.len();

    let (w, h) = (camera.width, camera.height);
    let kinds_of = [
        PixelKind::Sky,
        PixelKind::Leaf,
        PixelKind::Branch,
        PixelKind::Ground,
        PixelKind::GroundPlane,
    ];
    let rows: Vec<Result<Vec<ImageRow>>> = (0..h)
        .into_par_iter()
        .map(|row| {
            let mut out: Vec<ImageRow> = (0..n_hours)
                .map(|_| (Vec::with_capacity(w), Vec::with_capacity(w)))
                .collect();
            let mut samples = Vec::with_capacity(sampling.spp);
            let mut sums = vec![DVec3::ZERO; n_hours];
            let mut counts = vec![[0usize; 5]; n_hours];
            for col in 0..w {
                let mut rng = receiver_rng(sampling.seed, (row * w + col) as u64);
                pixel_samples(sampling, &mut rng, &mut samples);
                sums.fill(DVec3::ZERO);
                counts.fill([0; 5]);
                for &(sx, sy) in &samples {
                    let d = camera.direction(col as f64 + sx, row as f64 + sy);
                    let o = camera.position;
                    let hit = scene.closest_hit_unit(o, d, 0.0, f64::INFINITY, None);
                    for (k, shader) in shaders.iter().enumerate() {
                        let (lum, kind) = shader.shade(o, d, hit.as_ref())?;
                        sums[k] += lum;
                        counts[k][(kind as i8 + 1) as usize] += 1;
                    }
                }
                for k in 0..n_hours {
                    let mean = sums[k] / samples.len() as f64;
                    out[k].0.push([mean.x as f32, mean.y as f32, mean.z as f32]);
                    let c = &counts[k];
                    let best = (0..5).fold(0, |b, j| if c[j] > c[b] { j } else { b });
                    out[k].1.push(kinds_of[best]);
                }
            }
            Ok(out)
        })
        .collect();
    let mut frames: Vec<Image> = (0..n_hours)
        .map(|_| Image {
            width: w,
            height: h,
            pixels: Vec::with_capacity(w * h),
            kinds: Vec::with_capacity(w * h),
        })
        .collect();
    for r in rows {
        for (frame, (p, k)) in frames.iter_mut().zip(r?) {
            frame.pixels.extend(p);
            frame.kinds.extend(k);
        }
    }
    Ok(frames)
}

#[cfg(test)]
mod tests;
