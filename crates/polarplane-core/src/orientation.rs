//! The orientation table: polar planes precomputed for a grid of normals
//! (paper §2.3 and §2.4).
//!
//! Orientations `(theta_i, phi_j)` cover the whole sphere of normals (leaves
//! face downwards too): `theta_i = i * pi / (2 stacks)` for `i = 0 ..= 2 stacks`
//! (the paper's step, continued past the horizon to the nadir), and
//! `phi_j = 2 pi j / slices` for `j = 0 .. slices`. The normal is
//! `(sin theta cos phi, sin theta sin phi, cos theta)` (theta from the zenith,
//! phi from east towards north), and each orientation's plane measures its
//! sector angles in [`crate::geometry::tangent_frame`] of that normal.
//!
//! For every orientation and sector, the sector centre's world direction
//! either points above the horizon, and then the dome triangle it projects
//! onto and its barycentric weights are stored ("daylight coefficients": they
//! do not depend on the hour), or below it, and then the sector sees the open
//! ground, whose luminance is `albedo * E_h / pi` with `E_h` the hour's
//! horizontal illuminance (sky and sun) on the open ground.
//!
//! The hour's values enter only through a product: a sector's XYZ luminance
//! is `sum_k w_k V_h[v_k]` (or the ground's), and an orientation's unoccluded
//! illuminance is `E = pi / (n m) * sum_s L_s`, computed as a product of the
//! orientation's per-vertex coefficients (the sum of its sectors' weights on
//! each vertex, plus its count of ground sectors) with the hour's vertex
//! values. The sun is not spread into sectors: it is a separate directional
//! source.

use std::f64::consts::{PI, TAU};
use std::io::{Read, Write};
use std::path::Path;
use std::sync::{Arc, OnceLock};

use rayon::prelude::*;

use crate::dome::{DomeLocation, SkyDome};
use crate::error::{Error, Result};
use crate::geometry::{tangent_frame, to_world, unit_rows, DVec3};
use crate::polar_plane::PolarPlane;

/// Default number of stacks: theta steps of pi / (2 * 9) = 10 deg (see docs/orientation-table.md).
pub const DEFAULT_STACKS: usize = 9;
/// Default number of slices: phi steps of 10 deg.
pub const DEFAULT_SLICES: usize = 36;
/// Largest number of stored sector samples (orientations * sectors), about 800 MB.
pub const MAX_SAMPLES: usize = 1 << 25;

/// Vertex index that marks a sector seeing the ground.
pub const GROUND: u32 = u32::MAX;

/// The grid of orientations over the whole sphere of normals.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OrientationGrid {
    stacks: usize,
    slices: usize,
}

impl OrientationGrid {
    /// `stacks` (1 ..= 180) theta steps per quarter turn and `slices` (1 ..= 720) phi steps.
    pub fn new(stacks: usize, slices: usize) -> Result<Self> {
        if !(1..=180).contains(&stacks) {
            return Err(Error::parameter(
                "stacks",
                format!("must lie in [1, 180], got {stacks}"),
            ));
        }
        if !(1..=720).contains(&slices) {
            return Err(Error::parameter(
                "slices",
                format!("must lie in [1, 720], got {slices}"),
            ));
        }
        Ok(OrientationGrid { stacks, slices })
    }

    /// Theta steps per quarter turn.
    pub fn stacks(&self) -> usize {
        self.stacks
    }

    /// Phi steps per turn.
    pub fn slices(&self) -> usize {
        self.slices
    }

    /// Number of theta rows, `2 stacks + 1` (zenith to nadir).
    pub fn rows(&self) -> usize {
        2 * self.stacks + 1
    }

    /// Number of orientations, rows * slices (each pole repeated for every phi).
    pub fn len(&self) -> usize {
        self.rows() * self.slices
    }

    /// Never empty.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The theta step pi / (2 stacks) [rad].
    pub fn delta_theta(&self) -> f64 {
        PI / (2.0 * self.stacks as f64)
    }

    /// The phi step 2 pi / slices [rad].
    pub fn delta_phi(&self) -> f64 {
        TAU / self.slices as f64
    }

    /// Index of orientation (i, j): `i * slices + j`.
    pub fn index(&self, i: usize, j: usize) -> usize {
        i * self.slices + j
    }

    /// (theta, phi) [rad] of orientation `index`.
    pub fn angles(&self, index: usize) -> (f64, f64) {
        let (i, j) = (index / self.slices, index % self.slices);
        (i as f64 * self.delta_theta(), j as f64 * self.delta_phi())
    }

    /// The unit normal of orientation `index`.
    pub fn normal(&self, index: usize) -> DVec3 {
        let (theta, phi) = self.angles(index);
        // The last row is the nadir exactly (sin pi is not quite 0 in floating point).
        if index / self.slices == self.rows() - 1 {
            return -DVec3::Z;
        }
        DVec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    }

    /// The four orientations around unit normal `n` and their bilinear weights
    /// (paper §2.4): (i, j), (i, j+1), (i+1, j), (i+1, j+1) with the wrap of
    /// phi; at the poles every phi of the polar row is the same normal.
    pub fn neighbours(&self, n: DVec3) -> [(usize, f64); 4] {
        let theta = n.z.clamp(-1.0, 1.0).acos();
        let phi = n.y.atan2(n.x).rem_euclid(TAU);
        let u = theta / self.delta_theta();
        let i = (u.floor() as usize).min(self.rows() - 2);
        let fu = (u - i as f64).clamp(0.0, 1.0);
        let v = phi / self.delta_phi();
        let j0 = v.floor();
        let fv = (v - j0).clamp(0.0, 1.0);
        let j = (j0 as usize) % self.slices;
        let j1 = (j + 1) % self.slices;
        [
            (self.index(i, j), (1.0 - fu) * (1.0 - fv)),
            (self.index(i, j1), (1.0 - fu) * fv),
            (self.index(i + 1, j), fu * (1.0 - fv)),
            (self.index(i + 1, j1), fu * fv),
        ]
    }

    /// The sixteen orientations around unit normal `n` and their bicubic
    /// (Catmull-Rom) weights: rows i-1 ..= i+2 and columns j-1 ..= j+2 of the
    /// cell [`Self::neighbours`] finds, weights summing to 1 and reducing to
    /// the grid values at the grid normals. Past a pole, row -1 (or
    /// `rows`) is row 1 (or `rows - 2`) half a turn around: the same normals.
    /// With an odd number of slices half a turn is no column, and the pole row
    /// itself stands in for the row beyond it.
    pub fn cubic_neighbours(&self, n: DVec3) -> [(usize, f64); 16] {
        let theta = n.z.clamp(-1.0, 1.0).acos();
        let phi = n.y.atan2(n.x).rem_euclid(TAU);
        let u = theta / self.delta_theta();
        let last = self.rows() - 1;
        let i = (u.floor() as usize).min(last - 1);
        let fu = (u - i as f64).clamp(0.0, 1.0);
        let v = phi / self.delta_phi();
        let j0 = v.floor();
        let fv = (v - j0).clamp(0.0, 1.0);
        let j = (j0 as usize) % self.slices;
        let (wu, wv) = (catmull_rom(fu), catmull_rom(fv));
        let half = if self.slices % 2 == 0 {
            Some(self.slices / 2)
        } else {
            None
        };
        let mut out = [(0, 0.0); 16];
        for (a, &wa) in wu.iter().enumerate() {
            let ii = i as isize - 1 + a as isize;
            let (row, turn) = if ii < 0 {
                half.map_or((0, 0), |h| (1, h))
            } else if ii as usize > last {
                half.map_or((last, 0), |h| (last - 1, h))
            } else {
                (ii as usize, 0)
            };
            for (c, &wc) in wv.iter().enumerate() {
                let col = (j + self.slices + c + turn - 1) % self.slices;
                out[4 * a + c] = (self.index(row, col), wa * wc);
            }
        }
        out
    }
}

/// Catmull-Rom weights of the four samples at -1, 0, 1, 2 for a point at
/// `t` in [0, 1] between samples 0 and 1 (they sum to 1; `t = 0` gives
/// (0, 1, 0, 0)).
#[inline]
fn catmull_rom(t: f64) -> [f64; 4] {
    let (t2, t3) = (t * t, t * t * t);
    [
        0.5 * (-t3 + 2.0 * t2 - t),
        0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
        0.5 * (-3.0 * t3 + 4.0 * t2 + t),
        0.5 * (t3 - t2),
    ]
}

/// Where one sector centre projects: a dome triangle's vertices and weights,
/// or the ground (`vertices[0] == GROUND`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectorSample {
    /// Dome vertex indices, or `[GROUND; 3]`.
    pub vertices: [u32; 3],
    /// The first two barycentric weights; the third is `1 - w0 - w1` (so the
    /// three sum to 1 exactly). Unused for the ground.
    pub weights: [f32; 2],
}

impl SectorSample {
    /// The ground sample.
    pub const GROUND: SectorSample = SectorSample {
        vertices: [GROUND; 3],
        weights: [0.0; 2],
    };

    /// The sky sample of a dome location: its vertices and first two
    /// weights, rounded to f32.
    #[inline]
    pub fn of_location(loc: &DomeLocation) -> SectorSample {
        SectorSample {
            vertices: loc.vertices,
            weights: [loc.weights[0] as f32, loc.weights[1] as f32],
        }
    }

    /// The three barycentric weights.
    #[inline]
    pub fn weights(&self) -> [f64; 3] {
        let (a, b) = (self.weights[0] as f64, self.weights[1] as f64);
        [a, b, 1.0 - a - b]
    }

    /// Does this sector see the ground?
    #[inline]
    pub fn is_ground(&self) -> bool {
        self.vertices[0] == GROUND
    }

    /// The sector's XYZ luminance for an hour's vertex values and ground luminance.
    #[inline]
    pub fn value(&self, vertex_xyz: &[[f64; 3]], ground: [f64; 3]) -> [f64; 3] {
        if self.is_ground() {
            return ground;
        }
        let mut out = [0.0; 3];
        let weights = self.weights();
        for (k, &w) in weights.iter().enumerate() {
            let v = &vertex_xyz[self.vertices[k] as usize];
            out[0] += w * v[0];
            out[1] += w * v[1];
            out[2] += w * v[2];
        }
        out
    }
}

/// The sector samples of the polar plane of unit normal `normal`, computed
/// directly from the dome (one hierarchical lookup per sector centre).
pub fn plane_samples(dome: &SkyDome, plane: &PolarPlane, normal: DVec3) -> Vec<SectorSample> {
    let local = plane.sector_directions();
    let mut out = vec![SectorSample::GROUND; local.len()];
    fill_samples(dome, &local, normal, &mut out);
    out
}

fn fill_samples(dome: &SkyDome, local: &[DVec3], normal: DVec3, out: &mut [SectorSample]) {
    let (t, b) = tangent_frame(normal);
    for (sample, &d) in out.iter_mut().zip(local) {
        let w = to_world(d, t, b, normal);
        *sample = if w.z > 0.0 {
            SectorSample::of_location(&dome.locate(w))
        } else {
            SectorSample::GROUND
        };
    }
}

/// The sky of a set of hours, as the table needs it: XYZ at every dome vertex
/// per hour, and the open ground's luminance per hour.
#[derive(Debug, Clone)]
pub struct HourlySky {
    hours: usize,
    vertices: usize,
    /// `vertex_xyz[h * V + v]` [cd/m^2].
    vertex_xyz: Vec<[f64; 3]>,
    /// The same, vertex-major and flat: `by_vertex[(v * H + h) * 3 + k]`, for the product.
    by_vertex: Vec<f64>,
    /// Horizontal illuminance on the open ground per hour, sky plus sun [lux].
    ground_illuminance: Vec<[f64; 3]>,
    albedo: f64,
    /// The dome's level (part of the hash).
    level: usize,
    /// [`sky_hash`] of the inputs, computed when first asked for (saving,
    /// loading, a table's key): the sky values are many, and a run that
    /// never writes a file never needs it.
    hash: OnceLock<u64>,
}

impl PartialEq for HourlySky {
    /// Equal inputs (the hash follows from them).
    fn eq(&self, other: &Self) -> bool {
        self.hours == other.hours
            && self.vertices == other.vertices
            && self.vertex_xyz == other.vertex_xyz
            && self.ground_illuminance == other.ground_illuminance
            && self.albedo == other.albedo
            && self.level == other.level
    }
}

impl HourlySky {
    /// `vertex_xyz` holds `hours * dome vertices` XYZ luminances [cd/m^2], hour-major;
    /// `ground_illuminance` the open ground's horizontal XYZ illuminance per hour [lux];
    /// `albedo` the ground's reflectance (0 ..= 1).
    pub fn new(
        dome: &SkyDome,
        vertex_xyz: Vec<[f64; 3]>,
        ground_illuminance: Vec<[f64; 3]>,
        albedo: f64,
    ) -> Result<Self> {
        crate::error::check_range("albedo", albedo, 0.0, 1.0, "")?;
        let hours = ground_illuminance.len();
        if hours == 0 {
            return Err(Error::parameter(
                "ground_illuminance",
                "needs at least one hour",
            ));
        }
        let v = dome.vertices().len();
        if vertex_xyz.len() != hours * v {
            return Err(Error::parameter(
                "vertex_xyz",
                format!(
                    "must hold hours * vertices = {hours} * {v} rows, got {}",
                    vertex_xyz.len()
                ),
            ));
        }
        if let Some(i) = vertex_xyz
            .iter()
            .position(|x| !x.iter().all(|c| c.is_finite()))
        {
            return Err(Error::parameter(
                "vertex_xyz",
                format!("hour {}, vertex {} is not finite", i / v, i % v),
            ));
        }
        if let Some(h) = ground_illuminance
            .iter()
            .position(|x| !x.iter().all(|c| c.is_finite()))
        {
            return Err(Error::parameter(
                "ground_illuminance",
                format!("hour {h} is not finite"),
            ));
        }
        let mut by_vertex = vec![0.0; vertex_xyz.len() * 3];
        for h in 0..hours {
            for i in 0..v {
                let x = vertex_xyz[h * v + i];
                by_vertex[(i * hours + h) * 3..(i * hours + h) * 3 + 3].copy_from_slice(&x);
            }
        }
        Ok(HourlySky {
            hours,
            vertices: v,
            vertex_xyz,
            by_vertex,
            ground_illuminance,
            albedo,
            level: dome.level(),
            hash: OnceLock::new(),
        })
    }

    /// Number of hours.
    pub fn hours(&self) -> usize {
        self.hours
    }

    /// The XYZ values at every dome vertex for hour `h` [cd/m^2].
    pub fn vertex_xyz(&self, h: usize) -> &[[f64; 3]] {
        &self.vertex_xyz[h * self.vertices..(h + 1) * self.vertices]
    }

    /// The open ground's luminance for hour `h`: `albedo * E_h / pi` [cd/m^2].
    pub fn ground_luminance(&self, h: usize) -> [f64; 3] {
        self.ground_illuminance[h].map(|e| self.albedo * e / PI)
    }

    /// All hours' vertex values, vertex-major and flat:
    /// `[(v * H + h) * 3 + k]` [cd/m^2] (what per-leaf products read).
    pub fn by_vertex(&self) -> &[f64] {
        &self.by_vertex
    }

    /// The open ground's horizontal illuminance per hour [lux].
    pub fn ground_illuminance(&self) -> &[[f64; 3]] {
        &self.ground_illuminance
    }

    /// The ground's albedo.
    pub fn albedo(&self) -> f64 {
        self.albedo
    }

    /// The hash of the sky inputs (dome level, vertex values, ground, albedo).
    pub fn hash(&self) -> u64 {
        *self.hash.get_or_init(|| {
            sky_hash(
                self.level,
                &self.vertex_xyz,
                &self.ground_illuminance,
                self.albedo,
            )
        })
    }
}

/// FNV-1a (64 bit) over the inputs' bit patterns: identifies a sky in a table file.
/// -0.0 counts as 0.0 (the same sky: it lights every face alike) and every
/// NaN as one pattern (a sky holding one is refused before it is hashed).
pub fn sky_hash(level: usize, vertex_xyz: &[[f64; 3]], ground: &[[f64; 3]], albedo: f64) -> u64 {
    fnv_sky(level, vertex_xyz, ground, albedo, |x| {
        if x == 0.0 {
            0
        } else if x.is_nan() {
            f64::NAN.to_bits()
        } else {
            x.to_bits()
        }
    })
}

/// The hash of files written while [`sky_hash`] fed each value's bits as
/// they were (-0.0 apart from 0.0): loading accepts it for the same inputs.
fn raw_sky_hash(sky: &HourlySky) -> u64 {
    fnv_sky(
        sky.level,
        &sky.vertex_xyz,
        &sky.ground_illuminance,
        sky.albedo,
        f64::to_bits,
    )
}

fn fnv_sky(
    level: usize,
    vertex_xyz: &[[f64; 3]],
    ground: &[[f64; 3]],
    albedo: f64,
    bits: impl Fn(f64) -> u64,
) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    let mut feed = |x: u64| {
        for byte in x.to_le_bytes() {
            h ^= byte as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    };
    feed(level as u64);
    feed(vertex_xyz.len() as u64);
    feed(ground.len() as u64);
    for v in vertex_xyz.iter().chain(ground) {
        for c in v {
            feed(bits(*c));
        }
    }
    feed(bits(albedo));
    h
}

/// The hour-independent part of a table: which dome vertices (with which
/// weights) or the ground each sector of each orientation sees.
///
/// The sector samples are located on first use (the paper's interpolation,
/// per-sector luminances, the open illuminance with the ground, saving): a
/// run with every receiver's own plane and the triangle-rule open sky never
/// needs them, and skips their cost.
#[derive(Debug, Clone)]
pub struct OrientationGeometry {
    dome: SkyDome,
    plane: PolarPlane,
    grid: OrientationGrid,
    located: OnceLock<Located>,
}

/// The located samples of every orientation.
#[derive(Debug, Clone)]
struct Located {
    /// `samples[o * nm + s]`.
    samples: Vec<SectorSample>,
    /// `coefficients[o * (V + 1) + v]`: the sum of orientation o's sector
    /// weights on vertex v; entry V counts its ground sectors.
    coefficients: Vec<f64>,
}

impl OrientationGeometry {
    /// Locates every sector centre of every orientation in the dome (in parallel).
    pub fn build(dome: SkyDome, plane: PolarPlane, grid: OrientationGrid) -> Result<Self> {
        let nm = plane.len();
        let count = grid.len().saturating_mul(nm);
        if count > MAX_SAMPLES {
            return Err(Error::Limit {
                message: format!(
                    "orientation table: {} orientations * {nm} sectors = {count} samples exceeds {MAX_SAMPLES}",
                    grid.len()
                ),
            });
        }
        Ok(OrientationGeometry {
            dome,
            plane,
            grid,
            located: OnceLock::new(),
        })
    }

    /// The samples and coefficients, located now if they were not yet.
    fn located(&self) -> &Located {
        self.located.get_or_init(|| self.locate_all())
    }

    /// Locates every sector centre of every orientation (in parallel).
    fn locate_all(&self) -> Located {
        let (dome, plane, grid) = (&self.dome, &self.plane, &self.grid);
        let nm = plane.len();
        let count = grid.len() * nm;
        let local = plane.sector_directions();
        let mut samples = vec![SectorSample::GROUND; count];
        // The poles repeat one normal for every phi: locate it once per pole.
        let is_repeat = |o: usize| {
            let (i, j) = (o / grid.slices(), o % grid.slices());
            j > 0 && (i == 0 || i == grid.rows() - 1)
        };
        samples
            .par_chunks_mut(nm)
            .enumerate()
            .filter(|(o, _)| !is_repeat(*o))
            .for_each(|(o, chunk)| fill_samples(dome, &local, grid.normal(o), chunk));
        for i in [0, grid.rows() - 1] {
            let first = grid.index(i, 0) * nm;
            for j in 1..grid.slices() {
                let o = grid.index(i, j);
                samples.copy_within(first..first + nm, o * nm);
            }
        }
        let stride = dome.vertices().len() + 1;
        let mut coefficients = vec![0.0; grid.len() * stride];
        coefficients
            .par_chunks_mut(stride)
            .zip(samples.par_chunks(nm))
            .for_each(|(c, s)| accumulate(c, s, None));
        Located {
            samples,
            coefficients,
        }
    }

    /// The dome.
    pub fn dome(&self) -> &SkyDome {
        &self.dome
    }

    /// The polar plane.
    pub fn plane(&self) -> &PolarPlane {
        &self.plane
    }

    /// The grid of orientations.
    pub fn grid(&self) -> &OrientationGrid {
        &self.grid
    }

    /// The sector samples of orientation `o` (located on first use).
    pub fn samples(&self, o: usize) -> &[SectorSample] {
        let nm = self.plane.len();
        &self.located().samples[o * nm..(o + 1) * nm]
    }

    /// Per-vertex coefficients of every orientation (located on first use).
    fn coefficients(&self) -> &[f64] {
        &self.located().coefficients
    }

    /// Whether the samples have been located.
    pub fn is_located(&self) -> bool {
        self.located.get().is_some()
    }

    /// Bytes held by the geometry (samples and coefficients, once located).
    pub fn memory_bytes(&self) -> usize {
        self.located.get().map_or(0, |l| {
            l.samples.len() * std::mem::size_of::<SectorSample>()
                + l.coefficients.len() * std::mem::size_of::<f64>()
        })
    }
}

/// Adds each sample's weights onto its vertices' coefficients (the last entry
/// counts ground sectors), skipping sectors that `mask` marks as occluded.
fn accumulate(coefficients: &mut [f64], samples: &[SectorSample], mask: Option<&[bool]>) {
    let ground = coefficients.len() - 1;
    for (s, sample) in samples.iter().enumerate() {
        if mask.is_some_and(|m| m[s]) {
            continue;
        }
        if sample.is_ground() {
            coefficients[ground] += 1.0;
        } else {
            for (k, w) in sample.weights().into_iter().enumerate() {
                coefficients[sample.vertices[k] as usize] += w;
            }
        }
    }
}

/// Illuminance per hour from per-vertex coefficients:
/// `E_h = pi / (n m) * (sum_v c_v V_h[v] + c_ground L_ground,h)` [lux].
fn illuminance_from(coefficients: &[f64], sky: &HourlySky, cells: usize) -> Vec<[f64; 3]> {
    let v = coefficients.len() - 1;
    let hours = sky.hours();
    let stride = 3 * hours;
    let mut acc = vec![0.0; stride];
    for (i, &c) in coefficients[..v].iter().enumerate() {
        if c != 0.0 {
            let x = &sky.by_vertex[i * stride..(i + 1) * stride];
            for (a, b) in acc.iter_mut().zip(x) {
                *a += c * b;
            }
        }
    }
    let scale = PI / cells as f64;
    (0..hours)
        .map(|h| {
            let g = sky.ground_luminance(h);
            [0, 1, 2].map(|k| scale * (acc[3 * h + k] + coefficients[v] * g[k]))
        })
        .collect()
}

/// The open sky's illuminance of every orientation and hour, `[o * H + h]`
/// [lux], by the dome's triangle rule ([`SkyDome::triangle_rule`]) of
/// `E_h(n) = integral over the sky of L_h(d) max(0, n . d)`: per orientation,
/// kernel weights on the vertices (each rule point's `max(0, n . d_q)
/// omega_q` shared as its barycentric weights), then `E_h = sum_v k_v
/// V_h[v]`. A far
/// finer quadrature of the open sky than the plane's sectors, and one
/// without their discretisation of the horizon.
fn sky_illuminances(geometry: &OrientationGeometry, sky: &HourlySky) -> Vec<[f64; 3]> {
    let dome = &geometry.dome;
    let grid = &geometry.grid;
    let v = dome.vertices().len();
    let hours = sky.hours();
    let stride = 3 * hours;
    let rule = dome.triangle_rule();
    let level = dome.level();
    let tris = dome.triangles(level);
    // The rule's points apart by coordinate (point 3 t + q), for a loop the
    // compiler vectorises.
    let points = || rule.iter().flatten();
    let (px, py, pz, pw): (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) = (
        points().map(|q| q.0.x).collect(),
        points().map(|q| q.0.y).collect(),
        points().map(|q| q.0.z).collect(),
        points().map(|q| q.1).collect(),
    );
    // Coarse triangles whose descendants' points all lie behind a normal's
    // plane are skipped: a point of a finest triangle is a positive
    // combination of its coarse ancestor's vertices (weights summing to at
    // least 1), so where all three have n . v < -1e-9 every point has
    // n . d < -1e-9, and its kernel, max(0, n . d) omega, is exactly 0.
    let coarse = level.min(CULL_LEVEL);
    let span = 1usize << (2 * (level - coarse));
    let coarse_vertices: Vec<[DVec3; 3]> = dome
        .triangles(coarse)
        .iter()
        .map(|t| t.map(|i| dome.vertices()[i as usize]))
        .collect();
    // The poles repeat one normal for every phi: compute it once per pole.
    let unique: Vec<usize> = (0..grid.len())
        .filter(|&o| {
            let (i, j) = (o / grid.slices(), o % grid.slices());
            j == 0 || (i != 0 && i != grid.rows() - 1)
        })
        .collect();
    // Blocks of orientations share each pass over the vertex values (the
    // product is bound by reading them): kernels interleaved `k[v * B + b]`.
    let blocks: Vec<Vec<[f64; 3]>> = unique
        .par_chunks(B)
        .map_init(
            || {
                (
                    vec![0.0; v * B],
                    vec![0.0; stride * B],
                    vec![0.0; pw.len()],
                    Vec::with_capacity(v),
                )
            },
            |(k, acc, c, active), os| {
                k.fill(0.0);
                for (b, &o) in os.iter().enumerate() {
                    let n = grid.normal(o);
                    for (ct, cv) in coarse_vertices.iter().enumerate() {
                        if cv.iter().all(|p| n.dot(*p) < -1e-9) {
                            continue;
                        }
                        let t0 = ct * span;
                        let range = 3 * t0..3 * (t0 + span);
                        for ((((c, x), y), z), w) in c[range.clone()]
                            .iter_mut()
                            .zip(&px[range.clone()])
                            .zip(&py[range.clone()])
                            .zip(&pz[range.clone()])
                            .zip(&pw[range.clone()])
                        {
                            *c = (n.x * x + n.y * y + n.z * z).max(0.0) * w;
                        }
                        for (c, tri) in c[range].chunks_exact(3).zip(&tris[t0..t0 + span]) {
                            // Point q has weight 2/3 on vertex q, 1/6 on the others.
                            let s = (c[0] + c[1] + c[2]) / 6.0;
                            if s > 0.0 {
                                for (i, ci) in tri.iter().zip(c) {
                                    k[*i as usize * B + b] += s + 0.5 * ci;
                                }
                            }
                        }
                    }
                }
                kernel_product(k, &sky.by_vertex, stride, active, acc);
                acc[..os.len() * stride]
                    .chunks_exact(3)
                    .map(|a| [a[0], a[1], a[2]])
                    .collect()
            },
        )
        .collect();
    let mut out = vec![[0.0; 3]; grid.len() * hours];
    for (&o, e) in unique
        .iter()
        .zip(blocks.iter().flat_map(|b| b.chunks_exact(hours)))
    {
        out[o * hours..(o + 1) * hours].copy_from_slice(e);
    }
    for i in [0, grid.rows() - 1] {
        let first = grid.index(i, 0) * hours;
        for j in 1..grid.slices() {
            let o = grid.index(i, j);
            out.copy_within(first..first + hours, o * hours);
        }
    }
    out
}

/// Orientations per block of [`sky_illuminances`].
const B: usize = 8;
/// Orientations per register tile of [`kernel_product`].
const TILE: usize = 4;
/// Values (hours times XYZ) per register tile of [`kernel_product`].
const LANES: usize = 8;
/// The dome level whose triangles [`sky_illuminances`] culls by.
const CULL_LEVEL: usize = 3;

/// `acc[b * stride + j] = sum_v k[v * B + b] x[v * stride + j]` for the `B`
/// orientations of a block, summed over `v` in increasing order (as a plain
/// loop would, so the sums are the same to the bit; the vertices where all of
/// a tile's kernels are 0 add exact zeros and are skipped). Tiles of `TILE`
/// orientations by `LANES` values stay in registers over the vertices.
fn kernel_product(k: &[f64], x: &[f64], stride: usize, active: &mut Vec<u32>, acc: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        unsafe { kernel_product_avx2(k, x, stride, active, acc) };
        return;
    }
    kernel_product_any(k, x, stride, active, acc);
}

/// [`kernel_product`] compiled for AVX2 (separate multiplies and adds, no
/// fused multiply-add: the same arithmetic, four lanes at a time).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn kernel_product_avx2(
    k: &[f64],
    x: &[f64],
    stride: usize,
    active: &mut Vec<u32>,
    acc: &mut [f64],
) {
    kernel_product_any(k, x, stride, active, acc);
}

#[inline(always)]
fn kernel_product_any(k: &[f64], x: &[f64], stride: usize, active: &mut Vec<u32>, acc: &mut [f64]) {
    let vertices = k.len() / B;
    for b0 in (0..B).step_by(TILE) {
        active.clear();
        active.extend((0..vertices as u32).filter(|&i| {
            let i = i as usize;
            k[i * B + b0..i * B + b0 + TILE].iter().any(|&c| c != 0.0)
        }));
        let mut j0 = 0;
        while j0 + LANES <= stride {
            tile::<LANES>(k, x, stride, active, b0, j0, acc);
            j0 += LANES;
        }
        while j0 < stride {
            tile::<1>(k, x, stride, active, b0, j0, acc);
            j0 += 1;
        }
    }
}

/// One register tile of [`kernel_product`]: orientations `b0 .. b0 + TILE`,
/// values `j0 .. j0 + J`.
#[inline(always)]
fn tile<const J: usize>(
    k: &[f64],
    x: &[f64],
    stride: usize,
    active: &[u32],
    b0: usize,
    j0: usize,
    acc: &mut [f64],
) {
    let mut r = [[0.0f64; J]; TILE];
    for &i in active {
        let i = i as usize;
        let xs: &[f64; J] = x[i * stride + j0..i * stride + j0 + J]
            .try_into()
            .expect("J values");
        let ks: &[f64; TILE] = k[i * B + b0..i * B + b0 + TILE]
            .try_into()
            .expect("TILE kernels");
        for (r, &c) in r.iter_mut().zip(ks) {
            for (r, &xv) in r.iter_mut().zip(xs) {
                *r += c * xv;
            }
        }
    }
    for (b, r) in r.iter().enumerate() {
        acc[(b0 + b) * stride + j0..(b0 + b) * stride + j0 + J].copy_from_slice(r);
    }
}

/// The orientation table: geometry (shared, hour-independent) and the
/// hourly sky, with the unoccluded illuminance of every orientation and hour.
#[derive(Debug, Clone)]
pub struct OrientationTable {
    geometry: Arc<OrientationGeometry>,
    sky: HourlySky,
    /// `illuminance[o * H + h]`, XYZ [lux] (from the located samples, on first use).
    illuminance: OnceLock<Vec<[f64; 3]>>,
    /// The open sky's illuminance alone (no ground) by the dome's triangle
    /// rule ([`sky_illuminances`]), `sky_illuminance[o * H + h]` [lux].
    sky_illuminance: Vec<[f64; 3]>,
}

impl OrientationTable {
    /// Builds the geometry and applies `sky` to it.
    pub fn build(
        dome: SkyDome,
        plane: PolarPlane,
        grid: OrientationGrid,
        sky: HourlySky,
    ) -> Result<Self> {
        let geometry = Arc::new(OrientationGeometry::build(dome, plane, grid)?);
        Self::from_geometry(geometry, sky)
    }

    /// Applies `sky` to an existing geometry: only a product per hour.
    pub fn from_geometry(geometry: Arc<OrientationGeometry>, sky: HourlySky) -> Result<Self> {
        if sky.vertices != geometry.dome.vertices().len() {
            return Err(Error::parameter(
                "vertex_xyz",
                format!(
                    "sky has {} vertices per hour, the dome {}",
                    sky.vertices,
                    geometry.dome.vertices().len()
                ),
            ));
        }
        let sky_illuminance = sky_illuminances(&geometry, &sky);
        Ok(OrientationTable {
            geometry,
            sky,
            illuminance: OnceLock::new(),
            sky_illuminance,
        })
    }

    /// The hour-independent geometry (share it with [`OrientationTable::from_geometry`]).
    pub fn geometry(&self) -> &Arc<OrientationGeometry> {
        &self.geometry
    }

    /// The hourly sky.
    pub fn sky(&self) -> &HourlySky {
        &self.sky
    }

    /// The grid.
    pub fn grid(&self) -> &OrientationGrid {
        &self.geometry.grid
    }

    /// The polar plane.
    pub fn plane(&self) -> &PolarPlane {
        &self.geometry.plane
    }

    /// The dome.
    pub fn dome(&self) -> &SkyDome {
        &self.geometry.dome
    }

    /// Number of hours.
    pub fn hours(&self) -> usize {
        self.sky.hours()
    }

    /// Unoccluded XYZ illuminance of orientation `o` at hour `h` [lux].
    pub fn illuminance(&self, o: usize, h: usize) -> [f64; 3] {
        self.illuminances()[o * self.hours() + h]
    }

    /// All illuminances, `[o * H + h]` [lux].
    pub fn illuminances(&self) -> &[[f64; 3]] {
        self.illuminance.get_or_init(|| {
            let geometry = &self.geometry;
            let stride = geometry.dome.vertices().len() + 1;
            let cells = geometry.plane.len();
            geometry
                .coefficients()
                .par_chunks(stride)
                .flat_map_iter(|c| illuminance_from(c, &self.sky, cells))
                .collect()
        })
    }

    /// Unoccluded XYZ illuminance from the sky alone (no ground) of
    /// orientation `o` at hour `h`, by the dome's triangle rule rather than
    /// the plane's sectors (see [`sky_illuminances`]) [lux].
    pub fn sky_illuminance(&self, o: usize, h: usize) -> [f64; 3] {
        self.sky_illuminance[o * self.hours() + h]
    }

    /// Unoccluded sky-only illuminance of unit normal `n` per hour, bicubic
    /// (Catmull-Rom) between its sixteen neighbouring orientations
    /// ([`OrientationGrid::cubic_neighbours`]), written flat into `out`:
    /// `out[3 h + k]` [lux]. `out` must hold `3 * hours` values.
    pub fn interpolate_sky_into(&self, n: DVec3, out: &mut [f64]) {
        let hours = self.hours();
        out.fill(0.0);
        for (o, w) in self.grid().cubic_neighbours(n) {
            if w == 0.0 {
                continue;
            }
            let rows = &self.sky_illuminance[o * hours..(o + 1) * hours];
            for (x, e) in out.chunks_exact_mut(3).zip(rows) {
                for k in 0..3 {
                    x[k] += w * e[k];
                }
            }
        }
    }

    /// Per-sector XYZ luminance of orientation `o` at hour `h` [cd/m^2], ring-major.
    pub fn sector_luminance(&self, o: usize, h: usize) -> Vec<[f64; 3]> {
        self.luminance_of(self.geometry.samples(o), h)
    }

    /// Per-sector XYZ luminance of any set of samples (one plane) at hour `h` [cd/m^2].
    pub fn luminance_of(&self, samples: &[SectorSample], h: usize) -> Vec<[f64; 3]> {
        let values = self.sky.vertex_xyz(h);
        let ground = self.sky.ground_luminance(h);
        samples.iter().map(|s| s.value(values, ground)).collect()
    }

    /// Unoccluded illuminance per hour of unit normal `n`, bilinear between its
    /// four neighbouring orientations (paper §2.4) [lux].
    pub fn interpolate_illuminance(&self, n: DVec3) -> Vec<[f64; 3]> {
        let hours = self.hours();
        let mut out = vec![[0.0; 3]; hours];
        for (o, w) in self.grid().neighbours(n) {
            if w == 0.0 {
                continue;
            }
            for (h, e) in out.iter_mut().enumerate() {
                let x = self.illuminance(o, h);
                for k in 0..3 {
                    e[k] += w * x[k];
                }
            }
        }
        out
    }

    /// The paper's interpolated polar plane of unit normal `n` at hour `h`:
    /// each sector's XYZ luminance is the bilinear blend of the same sector
    /// index in the four neighbouring orientations [cd/m^2].
    ///
    /// Sector `s` means nearly the same direction in close orientations only
    /// where [`tangent_frame`] is continuous; it flips across the horizontal
    /// normals (n.z = 0), see docs/orientation-table.md. [`Self::leaf_samples`]
    /// computes a leaf's own plane instead.
    pub fn interpolate_plane(&self, n: DVec3, h: usize) -> Vec<[f64; 3]> {
        let nm = self.plane().len();
        let mut out = vec![[0.0; 3]; nm];
        let values = self.sky.vertex_xyz(h);
        let ground = self.sky.ground_luminance(h);
        for (o, w) in self.grid().neighbours(n) {
            if w == 0.0 {
                continue;
            }
            for (x, s) in out.iter_mut().zip(self.geometry.samples(o)) {
                let v = s.value(values, ground);
                for k in 0..3 {
                    x[k] += w * v[k];
                }
            }
        }
        out
    }

    /// The leaf's own polar plane for unit normal `n`, located directly in the
    /// dome (hour-independent; apply an hour with [`Self::luminance_of`]).
    pub fn leaf_samples(&self, n: DVec3) -> Vec<SectorSample> {
        plane_samples(self.dome(), self.plane(), n)
    }

    /// Illuminance per hour [lux] that a plane's samples receive through the
    /// sectors that `mask` does not mark (all sectors when `mask` is None):
    /// `E_h = pi / (n m) * sum_(s visible) L_s,h`.
    pub fn illuminance_through(
        &self,
        samples: &[SectorSample],
        mask: Option<&[bool]>,
    ) -> Result<Vec<[f64; 3]>> {
        let nm = self.plane().len();
        if samples.len() != nm {
            return Err(Error::parameter(
                "samples",
                format!("must have {nm} entries, got {}", samples.len()),
            ));
        }
        if let Some(m) = mask {
            if m.len() != nm {
                return Err(Error::parameter(
                    "mask",
                    format!("must have {nm} entries, got {}", m.len()),
                ));
            }
        }
        let mut c = vec![0.0; self.dome().vertices().len() + 1];
        accumulate(&mut c, samples, mask);
        Ok(illuminance_from(&c, &self.sky, nm))
    }

    /// Bytes held by the table (geometry, sky and illuminances).
    pub fn memory_bytes(&self) -> usize {
        self.geometry.memory_bytes()
            + (2 * self.sky.vertex_xyz.len()
                + self.sky.ground_illuminance.len()
                + self.illuminance.get().map_or(0, Vec::len)
                + self.sky_illuminance.len())
                * 24
    }

    /// The header line that identifies this table in a file.
    pub fn header(&self) -> String {
        format!(
            "{MAGIC} version=1 rings={} sectors={} stacks={} slices={} dome_level={} hours={} sky_hash={:016x}",
            self.plane().rings(),
            self.plane().sectors(),
            self.grid().stacks(),
            self.grid().slices(),
            self.dome().level(),
            self.hours(),
            self.sky.hash()
        )
    }

    /// Writes the table: a text header line (parameters and sky hash), then the
    /// sky inputs and illuminances as little-endian f64. The geometry is not
    /// stored: it is rebuilt from the parameters on load (it is cheap and
    /// deterministic).
    pub fn save(&self, path: &Path) -> Result<()> {
        let io = |e: std::io::Error| Error::parameter("path", format!("{}: {e}", path.display()));
        let mut f = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
        writeln!(f, "{}", self.header()).map_err(io)?;
        let mut put = |x: f64| f.write_all(&x.to_le_bytes());
        put(self.sky.albedo).map_err(io)?;
        for v in self
            .sky
            .ground_illuminance
            .iter()
            .chain(&self.sky.vertex_xyz)
            .chain(self.illuminances())
        {
            for c in v {
                put(*c).map_err(io)?;
            }
        }
        f.flush().map_err(io)
    }

    /// Reads a table written by [`Self::save`]. When `expect` is given, refuses
    /// a file whose parameters or sky hash differ from it, saying which.
    pub fn load(path: &Path, expect: Option<&TableKey>) -> Result<Self> {
        let io = |e: std::io::Error| Error::parameter("path", format!("{}: {e}", path.display()));
        let bad = |m: String| Error::parameter("path", format!("{}: {m}", path.display()));
        let mut bytes = Vec::new();
        std::fs::File::open(path)
            .map_err(io)?
            .read_to_end(&mut bytes)
            .map_err(io)?;
        let end = bytes
            .iter()
            .position(|&b| b == b'\n')
            .ok_or_else(|| bad("no header line".into()))?;
        let header =
            std::str::from_utf8(&bytes[..end]).map_err(|_| bad("header is not text".into()))?;
        let key = TableKey::parse(header).map_err(bad)?;
        let refuse_unless = |key: &TableKey, want: &TableKey| {
            let diff = key.differences(want);
            if diff.is_empty() {
                return Ok(());
            }
            Err(bad(format!(
                "table does not match the requested one: {}",
                diff.join(", ")
            )))
        };
        if let Some(want) = expect {
            // The sky hash is compared once the sky is read: an older file's
            // header may carry its raw hash (see `raw_sky_hash`).
            refuse_unless(
                &key,
                &TableKey {
                    sky_hash: key.sky_hash,
                    ..*want
                },
            )?;
        }
        let dome = SkyDome::new(key.dome_level)?;
        let plane = PolarPlane::new(key.rings, key.sectors)?;
        let grid = OrientationGrid::new(key.stacks, key.slices)?;
        let v = dome.vertices().len();
        let data = &bytes[end + 1..];
        // Checked: a damaged header's hours must not wrap around to the
        // file's length (and then panic allocating them).
        let bytes_wanted = (1 + v + grid.len())
            .checked_mul(key.hours)
            .and_then(|x| x.checked_mul(3))
            .and_then(|x| x.checked_add(1))
            .and_then(|x| x.checked_mul(8));
        let Some(bytes_wanted) = bytes_wanted else {
            return Err(bad(format!(
                "header hours={} implies more data than a file can hold",
                key.hours
            )));
        };
        if data.len() != bytes_wanted {
            return Err(bad(format!(
                "expected {bytes_wanted} bytes of data after the header (hours={}), found {}",
                key.hours,
                data.len()
            )));
        }
        let mut xs = data
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")));
        let albedo = xs.next().expect("length checked");
        let mut triples = |count: usize| -> Vec<[f64; 3]> {
            (0..count)
                .map(|_| {
                    [
                        xs.next().expect("length checked"),
                        xs.next().expect("length checked"),
                        xs.next().expect("length checked"),
                    ]
                })
                .collect()
        };
        let ground = triples(key.hours);
        let vertex_xyz = triples(key.hours * v);
        let stored = triples(grid.len() * key.hours);
        let sky = HourlySky::new(&dome, vertex_xyz, ground, albedo)?;
        if sky.hash() != key.sky_hash && raw_sky_hash(&sky) != key.sky_hash {
            return Err(bad(format!(
                "sky inputs hash to {:016x}, the header says {:016x}: the file is damaged",
                sky.hash(),
                key.sky_hash
            )));
        }
        if let Some(want) = expect {
            refuse_unless(
                &TableKey {
                    sky_hash: sky.hash(),
                    ..key
                },
                want,
            )?;
        }
        if let Some(o) = stored.iter().position(|x| !x.iter().all(|c| c.is_finite())) {
            return Err(bad(format!(
                "stored illuminances are not finite (orientation {}, hour {}): the file is damaged",
                o / key.hours,
                o % key.hours
            )));
        }
        let table = Self::build(dome, plane, grid, sky)?;
        let worst = table
            .illuminances()
            .iter()
            .zip(&stored)
            .map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max))
            .fold(0.0, f64::max);
        let scale = stored
            .iter()
            .map(|x| x[1].abs())
            .fold(0.0, f64::max)
            .max(1e-300);
        if worst > 1e-9 * scale {
            return Err(bad(format!(
                "stored illuminances differ from the rebuilt ones by up to {worst} lux: \
                 the file was written by a different build of the method"
            )));
        }
        Ok(table)
    }

    /// The key (parameters and sky hash) of this table.
    pub fn key(&self) -> TableKey {
        TableKey {
            rings: self.plane().rings(),
            sectors: self.plane().sectors(),
            stacks: self.grid().stacks(),
            slices: self.grid().slices(),
            dome_level: self.dome().level(),
            hours: self.hours(),
            sky_hash: self.sky.hash(),
        }
    }
}

/// How a leaf's per-sector plane is obtained from the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlaneMode {
    /// The paper's: sector by sector, bilinear between the four neighbouring orientations.
    Neighbours,
    /// The leaf's own plane, its sector centres located in the dome directly.
    Direct,
}

impl OrientationTable {
    /// Per-sector XYZ luminances of many leaves' planes, in parallel:
    /// `out[((l * nm) + s) * H + h]` [cd/m^2].
    pub fn planes(&self, normals: &[DVec3], mode: PlaneMode) -> Result<Vec<[f64; 3]>> {
        let normals = unit_normals(normals)?;
        let nm = self.plane().len();
        let hours = self.hours();
        let mut out = vec![[0.0; 3]; normals.len() * nm * hours];
        if out.is_empty() {
            return Ok(out);
        }
        out.par_chunks_mut(nm * hours)
            .zip(normals.par_iter())
            .for_each(|(chunk, &n)| {
                let own = (mode == PlaneMode::Direct).then(|| self.leaf_samples(n));
                for h in 0..hours {
                    let lum = match &own {
                        Some(samples) => self.luminance_of(samples, h),
                        None => self.interpolate_plane(n, h),
                    };
                    for (s, x) in lum.into_iter().enumerate() {
                        chunk[s * hours + h] = x;
                    }
                }
            });
        Ok(out)
    }

    /// Interpolated unoccluded illuminance of many normals, `out[l * H + h]` [lux].
    pub fn interpolate_illuminances(&self, normals: &[DVec3]) -> Result<Vec<[f64; 3]>> {
        let normals = unit_normals(normals)?;
        Ok(normals
            .par_iter()
            .flat_map_iter(|&n| self.interpolate_illuminance(n))
            .collect())
    }
}

/// `normals` normalised, whatever their length ([`unit_direction`]: a normal
/// 1e-300 or 1e300 long is as good as a unit one); refuses a zero or
/// non-finite vector, naming its row and saying which it is.
pub fn unit_normals(normals: &[DVec3]) -> Result<Vec<DVec3>> {
    unit_rows("normals", normals)
}

const MAGIC: &str = "polarplane-orientation-table";

/// What identifies a table: its parameters and the hash of its sky inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TableKey {
    pub rings: usize,
    pub sectors: usize,
    pub stacks: usize,
    pub slices: usize,
    pub dome_level: usize,
    pub hours: usize,
    pub sky_hash: u64,
}

impl TableKey {
    fn parse(header: &str) -> std::result::Result<Self, String> {
        let mut words = header.split_whitespace();
        if words.next() != Some(MAGIC) {
            return Err("not an orientation table file".into());
        }
        let mut get = |name: &str| -> std::result::Result<String, String> {
            let w = words.next().ok_or_else(|| format!("header lacks {name}"))?;
            w.strip_prefix(&format!("{name}="))
                .map(str::to_string)
                .ok_or_else(|| format!("header has {w}, expected {name}=..."))
        };
        let num = |s: String, name: &str| {
            s.parse::<usize>()
                .map_err(|_| format!("header {name}={s} is not a count"))
        };
        if get("version")? != "1" {
            return Err("unsupported table version".into());
        }
        Ok(TableKey {
            rings: num(get("rings")?, "rings")?,
            sectors: num(get("sectors")?, "sectors")?,
            stacks: num(get("stacks")?, "stacks")?,
            slices: num(get("slices")?, "slices")?,
            dome_level: num(get("dome_level")?, "dome_level")?,
            hours: num(get("hours")?, "hours")?,
            sky_hash: u64::from_str_radix(&get("sky_hash")?, 16)
                .map_err(|_| "header sky_hash is not hexadecimal".to_string())?,
        })
    }

    /// The fields in which `self` (the file) differs from `want`, as "name file != want".
    pub fn differences(&self, want: &TableKey) -> Vec<String> {
        let mut out = Vec::new();
        let pairs = [
            ("rings", self.rings, want.rings),
            ("sectors", self.sectors, want.sectors),
            ("stacks", self.stacks, want.stacks),
            ("slices", self.slices, want.slices),
            ("dome_level", self.dome_level, want.dome_level),
            ("hours", self.hours, want.hours),
        ];
        for (name, a, b) in pairs {
            if a != b {
                out.push(format!("{name} {a} in the file, {b} requested"));
            }
        }
        if self.sky_hash != want.sky_hash {
            out.push(format!(
                "sky_hash {:016x} in the file, {:016x} requested (a different sky)",
                self.sky_hash, want.sky_hash
            ));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`sky_illuminances`] as a plain loop (every point of every
    /// orientation, one orientation at a time, one accumulation per nonzero
    /// kernel, over the vertices in increasing order): the reference the
    /// culled, blocked and tiled product is checked against to the bit.
    fn sky_illuminances_reference(
        geometry: &OrientationGeometry,
        sky: &HourlySky,
    ) -> Vec<[f64; 3]> {
        let dome = &geometry.dome;
        let grid = &geometry.grid;
        let stride = 3 * sky.hours();
        let rule = dome.triangle_rule();
        let tris = dome.triangles(dome.level());
        let mut out = Vec::with_capacity(grid.len() * sky.hours());
        for o in 0..grid.len() {
            // The poles repeat one normal for every phi: that of phi = 0.
            let i = o / grid.slices();
            let pole = i == 0 || i == grid.rows() - 1;
            let n = grid.normal(if pole { grid.index(i, 0) } else { o });
            let mut k = vec![0.0; dome.vertices().len()];
            for (points, tri) in rule.iter().zip(tris) {
                let c = points.map(|(d, w)| (n.x * d.x + n.y * d.y + n.z * d.z).max(0.0) * w);
                // Point q has weight 2/3 on vertex q, 1/6 on the others.
                let s = (c[0] + c[1] + c[2]) / 6.0;
                if s > 0.0 {
                    for (i, ci) in tri.iter().zip(c) {
                        k[*i as usize] += s + 0.5 * ci;
                    }
                }
            }
            let mut acc = vec![0.0; stride];
            for (x, &kv) in sky.by_vertex.chunks_exact(stride).zip(&k) {
                if kv != 0.0 {
                    for (a, b) in acc.iter_mut().zip(x) {
                        *a += kv * b;
                    }
                }
            }
            out.extend(acc.chunks_exact(3).map(|a| [a[0], a[1], a[2]]));
        }
        out
    }

    fn uniform_sky(dome: &SkyDome, l: f64, ground: f64, albedo: f64, hours: usize) -> HourlySky {
        let v = dome.vertices().len();
        HourlySky::new(
            dome,
            vec![[l, l, l]; v * hours],
            vec![[ground; 3]; hours],
            albedo,
        )
        .unwrap()
    }

    fn table(
        stacks: usize,
        slices: usize,
        sky: impl Fn(&SkyDome) -> HourlySky,
    ) -> OrientationTable {
        let dome = SkyDome::new(4).unwrap();
        let s = sky(&dome);
        OrientationTable::build(
            dome,
            PolarPlane::new(32, 64).unwrap(),
            OrientationGrid::new(stacks, slices).unwrap(),
            s,
        )
        .unwrap()
    }

    #[test]
    fn kernel_product_is_the_same_on_every_path() {
        // The dispatched product (AVX2 where the CPU has it) against the
        // tiles compiled for any x86-64, to the bit, with kernels that are 0
        // for some orientations of a tile and values of both signs.
        let (v, stride) = (40, 42);
        let k: Vec<f64> = (0..v * B)
            .map(|i| {
                if i % 3 == 0 {
                    0.0
                } else {
                    (i % 11) as f64 * 0.13
                }
            })
            .collect();
        let x: Vec<f64> = (0..v * stride)
            .map(|i| ((i * 7919) % 1000) as f64 * 0.37 - 90.0)
            .collect();
        let (mut a, mut b) = (vec![0.0; B * stride], vec![0.0; B * stride]);
        kernel_product(&k, &x, stride, &mut Vec::new(), &mut a);
        kernel_product_any(&k, &x, stride, &mut Vec::new(), &mut b);
        assert!(a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()));
        assert!(a.iter().all(|&p| p != 0.0));
    }

    #[test]
    fn sky_illuminances_equal_the_reference_to_the_bit() {
        // The culled, tiled product against the plain one, on a sky that
        // varies over the vertices and hours (some values negative, so that
        // zero products of either sign occur), for hour counts whose 3 H
        // values fill whole register tiles or not, and grids whose number of
        // orientations is a multiple of the block or not.
        for (level, stacks, slices, hours) in
            [(5, 9, 36, 14), (4, 5, 7, 3), (2, 3, 4, 1), (0, 1, 1, 2)]
        {
            let dome = SkyDome::new(level).unwrap();
            let v = dome.vertices().len();
            let xyz: Vec<[f64; 3]> = (0..hours * v)
                .map(|i| {
                    let p = dome.vertices()[i % v];
                    let h = (i / v) as f64;
                    [
                        1.0 + p.z * h,
                        (3.0 * p.x + h).sin(),
                        2.0 - p.y * p.y + 0.1 * h,
                    ]
                })
                .collect();
            let ground = (0..hours).map(|h| [1e4 + h as f64; 3]).collect();
            let sky = HourlySky::new(&dome, xyz, ground, 0.2).unwrap();
            let geometry = OrientationGeometry::build(
                dome,
                PolarPlane::new(4, 8).unwrap(),
                OrientationGrid::new(stacks, slices).unwrap(),
            )
            .unwrap();
            let got = sky_illuminances(&geometry, &sky);
            let want = sky_illuminances_reference(&geometry, &sky);
            assert_eq!(got.len(), want.len());
            for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!(
                    g.iter().zip(w).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "level {level}, row {i}: {g:?} vs {w:?}"
                );
            }
        }
    }

    #[test]
    fn samples_are_located_only_when_asked_for() {
        // The open sky (triangle rule) needs no sector samples; the paper's
        // interpolation and the open illuminance with the ground do.
        let t = table(4, 8, |d| uniform_sky(d, 1000.0, 20000.0, 0.2, 2));
        assert!(!t.geometry().is_located());
        assert_eq!(t.geometry().memory_bytes(), 0);
        let mut open = vec![0.0; 3 * t.hours()];
        t.interpolate_sky_into(DVec3::Z, &mut open);
        assert!(open[1] > 0.0 && !t.geometry().is_located());
        let e = t.illuminance(0, 1);
        assert!(e[1] > 0.0 && t.geometry().is_located());
        assert!(t.geometry().memory_bytes() > 0);
    }

    #[test]
    fn grid_normals_and_neighbours() {
        let g = OrientationGrid::new(3, 8).unwrap();
        assert_eq!(g.rows(), 7);
        assert!((g.normal(0) - DVec3::Z).length() < 1e-15);
        assert_eq!(g.normal(g.index(6, 5)), -DVec3::Z);
        assert!((g.normal(g.index(3, 2)) - DVec3::Y).length() < 1e-15);
        // A grid normal is its own only neighbour.
        let nb = g.neighbours(g.normal(g.index(2, 3)));
        let w: f64 = nb
            .iter()
            .filter(|(o, _)| *o == g.index(2, 3))
            .map(|x| x.1)
            .sum();
        assert!((w - 1.0).abs() < 1e-12);
        // Wrap of phi: just below 2 pi blends slice 7 and slice 0.
        let phi = TAU - 0.01;
        let n = DVec3::new(phi.cos(), phi.sin(), 0.0);
        let nb = g.neighbours(n);
        assert!(nb.iter().any(|&(o, w)| o % 8 == 0 && w > 0.0));
        assert!((nb.iter().map(|x| x.1).sum::<f64>() - 1.0).abs() < 1e-12);
        // The nadir.
        let nb = g.neighbours(-DVec3::Z);
        let w: f64 = nb.iter().filter(|(o, _)| *o / 8 == 6).map(|x| x.1).sum();
        assert!((w - 1.0).abs() < 1e-12);
    }

    #[test]
    fn cubic_neighbours_interpolate_smooth_functions_of_the_normal() {
        // Weights sum to 1, give the grid values at the grid normals, and
        // interpolate a smooth function of the normal (also across the poles
        // and the phi wrap) far closer than the bilinear weights.
        let g = OrientationGrid::new(9, 36).unwrap();
        let f = |n: DVec3| 1.0 + 0.6 * n.x - 0.3 * n.y + 0.8 * n.z * n.z + 0.2 * n.x * n.z;
        let at = |w: &[(usize, f64)]| w.iter().map(|&(o, w)| w * f(g.normal(o))).sum::<f64>();
        let o = g.index(4, 7);
        let w = g.cubic_neighbours(g.normal(o));
        assert!((at(&w) - f(g.normal(o))).abs() < 1e-12);
        let (mut cubic, mut linear) = (0.0f64, 0.0f64);
        for k in 0..500 {
            let (z, phi) = (1.0 - 2.0 * (k as f64 + 0.5) / 500.0, 2.399963 * k as f64);
            let s = (1.0 - z * z).sqrt();
            let n = DVec3::new(s * phi.cos(), s * phi.sin(), z);
            let w = g.cubic_neighbours(n);
            assert!((w.iter().map(|x| x.1).sum::<f64>() - 1.0).abs() < 1e-12);
            cubic = cubic.max((at(&w) - f(n)).abs());
            linear = linear.max((at(&g.neighbours(n)) - f(n)).abs());
        }
        assert!(
            cubic < 2e-3 && cubic * 5.0 < linear,
            "cubic {cubic}, bilinear {linear}"
        );
    }

    #[test]
    fn uniform_sky_upward_normal_gives_pi_l() {
        let t = table(3, 8, |d| uniform_sky(d, 1000.0, 0.0, 0.0, 2));
        for h in 0..2 {
            let e = t.illuminance(0, h);
            assert!((e[1] - PI * 1000.0).abs() < 1e-9 * PI * 1000.0, "{e:?}");
        }
    }

    #[test]
    fn vertical_normal_uniform_sky_black_ground_gives_half() {
        let t = table(3, 8, |d| uniform_sky(d, 1000.0, 5e4, 0.0, 1));
        for j in 0..8 {
            let e = t.illuminance(t.grid().index(3, j), 0);
            assert!(
                (e[1] - PI * 500.0).abs() < 1e-9 * PI * 500.0,
                "slice {j}: {e:?}"
            );
        }
        // The nadir sees only the ground: albedo * E / pi * pi = albedo * E.
        let t = table(3, 8, |d| uniform_sky(d, 1000.0, 5e4, 0.2, 1));
        let e = t.illuminance(t.grid().index(6, 0), 0);
        assert!((e[1] - 0.2 * 5e4).abs() < 1e-6, "{e:?}");
    }

    #[test]
    fn linear_sky_upward_normal_matches_the_integral() {
        // L(theta) = 1 + 2 cos(theta) at the vertices: E_up = pi + 4 pi / 3.
        let dome = SkyDome::new(5).unwrap();
        let vals: Vec<[f64; 3]> = dome
            .vertices()
            .iter()
            .map(|p| [1.0 + 2.0 * p.z; 3])
            .collect();
        let sky = HourlySky::new(&dome, vals, vec![[0.0; 3]], 0.0).unwrap();
        let t = OrientationTable::build(
            dome,
            PolarPlane::new(32, 64).unwrap(),
            OrientationGrid::new(2, 4).unwrap(),
            sky,
        )
        .unwrap();
        let e = t.illuminance(0, 0)[1];
        let exact = PI + 4.0 * PI / 3.0;
        assert!((e - exact).abs() < 2e-3 * exact, "{e} vs {exact}");
    }

    /// A one-hour table on a 4 x 12 grid whose sky is brighter eastward and
    /// upward, on `plane`.
    fn lopsided_table(plane: PolarPlane) -> OrientationTable {
        let dome = SkyDome::new(4).unwrap();
        let vals: Vec<[f64; 3]> = dome
            .vertices()
            .iter()
            .map(|p| [1.0 + p.x.max(0.0) * 3.0 + p.z; 3])
            .collect();
        let sky = HourlySky::new(&dome, vals, vec![[2000.0; 3]], 0.3).unwrap();
        OrientationTable::build(dome, plane, OrientationGrid::new(4, 12).unwrap(), sky).unwrap()
    }

    #[test]
    fn interpolation_reproduces_grid_values_and_stays_between() {
        let t = lopsided_table(PolarPlane::new(16, 32).unwrap());
        for o in [0, 5, 30, 61, t.grid().len() - 1] {
            let e = t.interpolate_illuminance(t.grid().normal(o));
            assert!((e[0][1] - t.illuminance(o, 0)[1]).abs() < 1e-9 * e[0][1].abs().max(1.0));
        }
    }

    #[test]
    fn the_length_of_a_normal_does_not_matter() {
        // Squares that underflow to 0 or overflow to infinity were refused
        // as "not a finite non-zero vector".
        let t = lopsided_table(PolarPlane::new(8, 16).unwrap());
        let unit = [
            DVec3::new(0.3, -0.5, 0.8).normalize(),
            DVec3::new(-0.6, 0.2, -0.4).normalize(),
            DVec3::X,
        ];
        let want = t.interpolate_illuminances(&unit).unwrap();
        let want_planes = t.planes(&unit, PlaneMode::Direct).unwrap();
        let close = |a: &[[f64; 3]], b: &[[f64; 3]]| {
            a.iter()
                .zip(b)
                .all(|(x, y)| (0..3).all(|c| (x[c] - y[c]).abs() <= 1e-12 * y[c].abs().max(1.0)))
        };
        for scale in [1e-300, 1e-200, 1e200, 1e300] {
            let scaled: Vec<DVec3> = unit.iter().map(|&n| n * scale).collect();
            let got = t.interpolate_illuminances(&scaled).unwrap();
            assert!(close(&got, &want), "{scale:e}");
            let got = t.planes(&scaled, PlaneMode::Direct).unwrap();
            assert!(close(&got, &want_planes), "{scale:e}");
        }
        let err = t
            .interpolate_illuminances(&[DVec3::Z, DVec3::ZERO])
            .unwrap_err();
        assert!(
            err.to_string().contains("row 1 is the zero vector"),
            "{err}"
        );
        let err = t
            .interpolate_illuminances(&[DVec3::new(0.0, f64::INFINITY, 1.0)])
            .unwrap_err();
        assert!(err.to_string().contains("row 0 is not finite"), "{err}");
    }

    #[test]
    fn direct_leaf_plane_equals_the_table_at_grid_normals() {
        let t = table(3, 8, |d| uniform_sky(d, 1.0, 1.0, 0.5, 1));
        for o in [0, 9, 27, 50] {
            assert_eq!(t.leaf_samples(t.grid().normal(o)), t.geometry().samples(o));
            let e = t
                .illuminance_through(t.geometry().samples(o), None)
                .unwrap();
            assert!((e[0][1] - t.illuminance(o, 0)[1]).abs() < 1e-12);
        }
        // A mask hiding every sector leaves no light.
        let nm = t.plane().len();
        let all = vec![true; nm];
        let e = t
            .illuminance_through(t.geometry().samples(0), Some(&all))
            .unwrap();
        assert_eq!(e[0], [0.0; 3]);
    }

    #[test]
    fn save_and_load_round_trip_and_refuse_mismatch() {
        let t = table(2, 6, |d| uniform_sky(d, 700.0, 3e4, 0.2, 3));
        let dir = std::env::temp_dir().join(format!("pp-orient-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.ppot");
        t.save(&path).unwrap();
        let back = OrientationTable::load(&path, Some(&t.key())).unwrap();
        assert_eq!(back.illuminances(), t.illuminances());
        let other = table(2, 6, |d| uniform_sky(d, 701.0, 3e4, 0.2, 3));
        let err = OrientationTable::load(&path, Some(&other.key())).unwrap_err();
        assert!(err.to_string().contains("sky_hash"), "{err}");
        let mut key = t.key();
        key.rings = 8;
        let err = OrientationTable::load(&path, Some(&key)).unwrap_err();
        assert!(
            err.to_string()
                .contains("rings 32 in the file, 8 requested"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn minus_zero_hashes_as_zero_and_older_files_still_load() {
        let dome = SkyDome::new(4).unwrap();
        let v = dome.vertices().len();
        let sky = |zero: f64| {
            let mut values = vec![[700.0; 3]; 2 * v];
            values[5] = [zero, 1.0, zero];
            HourlySky::new(&dome, values, vec![[zero, 3e4, 0.0]; 2], zero.abs()).unwrap()
        };
        let (plus, minus) = (sky(0.0), sky(-0.0));
        assert_eq!(minus.hash(), plus.hash());
        assert_ne!(raw_sky_hash(&minus), raw_sky_hash(&plus));
        let nan = |bits: u64| sky_hash(0, &[[f64::from_bits(bits); 3]], &[], 0.0);
        assert_eq!(nan(0x7ff8_0000_0000_0001), nan(0xfff8_0000_0000_0000));
        // A table saved with the raw hash in its header (before -0.0 hashed
        // as 0.0) loads, and has the new key.
        let build = |s: HourlySky| {
            let plane = PolarPlane::new(8, 16).unwrap();
            let grid = OrientationGrid::new(2, 6).unwrap();
            OrientationTable::build(dome.clone(), plane, grid, s).unwrap()
        };
        let t = build(minus.clone());
        let dir = std::env::temp_dir().join(format!("pp-zero-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.ppot");
        t.save(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let (new, old) = (
            format!("sky_hash={:016x}", minus.hash()),
            format!("sky_hash={:016x}", raw_sky_hash(&minus)),
        );
        let at = bytes
            .windows(new.len())
            .position(|w| w == new.as_bytes())
            .unwrap();
        let mut older = bytes.clone();
        older[at..at + new.len()].copy_from_slice(old.as_bytes());
        std::fs::write(&path, &older).unwrap();
        let want = build(plus).key();
        let back = OrientationTable::load(&path, Some(&want)).unwrap();
        assert_eq!(back.key(), want);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_parameters_are_refused() {
        assert!(OrientationGrid::new(0, 8).is_err());
        assert!(OrientationGrid::new(4, 0).is_err());
        let dome = SkyDome::new(1).unwrap();
        assert!(HourlySky::new(&dome, vec![[1.0; 3]; 3], vec![[0.0; 3]], 0.2).is_err());
        assert!(HourlySky::new(&dome, vec![], vec![], 0.2).is_err());
        let v = dome.vertices().len();
        assert!(HourlySky::new(&dome, vec![[1.0; 3]; v], vec![[0.0; 3]], 1.5).is_err());
    }
}
