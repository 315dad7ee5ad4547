//! Per-receiver sky and ground-reflected light through an occlusion mask
//! (paper §3: a leaf's polar plane, minus its occluded sectors, times the
//! hour's sky).
//!
//! For each receiver (a leaf face or a ground vertex) with unit normal `n`,
//! the visible sectors of its polar plane are turned into daylight
//! coefficients over the dome vertices (the barycentric weights of the dome
//! triangle each sector centre falls in) plus one coefficient for the ground;
//! the hours then cost one product with the vertex values:
//!
//! `E_sky,h = pi/(n m) * sum_v c_v L_v,h`,  `E_ground,h = pi/(n m) * c_g * albedo E_open,h / pi`.
//!
//! The mask is hour-independent (computed once per receiver by
//! [`crate::occlusion`]); so are the coefficients, and day-independent too:
//! [`face_light_keeping`] keeps them, and [`FaceCoefficients::light`] lights
//! another day with them.
//!
//! With the receiver's own plane only the sectors that are summed are located
//! in the dome: sky or ground comes from the world z of each sector centre,
//! open or occluded from the mask, and a receiver with fewer occluded than
//! open sky sectors sums its occluded ones and subtracts them from the
//! table's open sky interpolated at its normal (the complement; its accuracy
//! is measured in docs/illumination.md).

use std::f64::consts::PI;

use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::dome::{DomeLocation, SkyDome};
use crate::error::{Error, Result};
use crate::geometry::{tangent_frame, to_world, DVec3};
use crate::orientation::{unit_normals, OrientationTable, SectorSample};

/// How a receiver's sector samples are found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    /// The receiver's own polar plane: each sector centre located in the dome
    /// (exact directions; one dome lookup per sector).
    Own,
    /// The paper's interpolation: the samples of the four neighbouring table
    /// orientations, blended bilinearly sector by sector (no lookups; the
    /// sector directions are those of the neighbours, up to a grid step off).
    Neighbours,
}

/// Sky and ground light of many receivers over the table's hours.
#[derive(Debug, Clone, PartialEq)]
pub struct FaceLight {
    /// Hours.
    pub hours: usize,
    /// XYZ illuminance from the visible sky, `sky[r * H + h]` [lux].
    pub sky: Vec<[f64; 3]>,
    /// XYZ illuminance reflected by the open ground through visible
    /// below-horizon sectors, `ground[r * H + h]` [lux].
    pub ground: Vec<[f64; 3]>,
    /// Form factor to the visible sky (sectors above the horizon that the
    /// mask leaves open, over n m) [-].
    pub sky_view: Vec<f64>,
    /// Form factor to the visible ground, open or gridded [-].
    pub ground_view: Vec<f64>,
}

/// The ground's own luminance, for light reflected by the ground: a regular
/// grid of vertices on z = 0 (vertex `(i, j)` at `origin + cell * (i, j)`,
/// index `j * (cells + 1) + i`) with XYZ luminance per hour, vertex-major:
/// `luminance[(g * H + h) * 3 + k]` [cd/m^2]. A below-horizon sector of a
/// receiver above the ground sees the point where its centre ray meets z = 0,
/// bilinearly between the four vertices around it; outside the grid, the
/// open ground's luminance.
#[derive(Debug, Clone, Copy)]
pub struct GroundGrid<'a> {
    /// (x, y) of vertex (0, 0) [m].
    pub origin: [f64; 2],
    /// Side of a cell [m].
    pub cell: f64,
    /// Cells per side.
    pub cells: usize,
    /// XYZ luminance per vertex and hour [cd/m^2].
    pub luminance: &'a [f64],
}

impl GroundGrid<'_> {
    /// The grid coordinates `(u, v)` [cells] of the point where the ray from
    /// `p` along `d` meets z = 0; NaN unless `d` points down.
    #[inline(always)]
    fn hit(&self, p: DVec3, d: DVec3) -> (f64, f64) {
        if d.z < 0.0 {
            let k = p.z / -d.z;
            (
                (p.x + k * d.x - self.origin[0]) / self.cell,
                (p.y + k * d.y - self.origin[1]) / self.cell,
            )
        } else {
            (f64::NAN, f64::NAN)
        }
    }

    /// [`GroundGrid::hit`] of the sectors of one ring of the receiver at `p`
    /// with frame `(t, b, n)`: their local directions' coordinates `l` and
    /// world z `z` (as `to_world` gives them) in, grid coordinates `(u, v)`
    /// out. The same operations as `hit(p, to_world(..))` sector by sector,
    /// in lanes (every sector of the ring, the sky's too: cheaper than one
    /// at a time).
    fn hits(&self, ring: RingSectors<'_>, uv: [&mut [f64]; 2]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            unsafe { self.hits_avx2(ring, uv) };
            return;
        }
        self.hits_any(ring, uv);
    }

    /// [`GroundGrid::hits`] compiled for AVX2 (no fused multiply-add: the
    /// same arithmetic, four lanes at a time).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn hits_avx2(&self, ring: RingSectors<'_>, uv: [&mut [f64]; 2]) {
        self.hits_any(ring, uv);
    }

    #[inline(always)]
    fn hits_any(&self, (p, frame, l, z): RingSectors<'_>, uv: [&mut [f64]; 2]) {
        let [t, b, n] = frame;
        let [lx, ly, lz] = l;
        let [u, v] = uv;
        let len = z.len();
        let (lx, ly, lz, u, v) = (
            &lx[..len],
            &ly[..len],
            &lz[..len],
            &mut u[..len],
            &mut v[..len],
        );
        for j in 0..len {
            // `to_world(l, t, b, n)`'s x and y; its z is `z[j]`.
            let dx = t.x * lx[j] + b.x * ly[j] + n.x * lz[j];
            let dy = t.y * lx[j] + b.y * ly[j] + n.y * lz[j];
            let k = p.z / -z[j];
            let down = z[j] < 0.0;
            let gu = (p.x + k * dx - self.origin[0]) / self.cell;
            let gv = (p.y + k * dy - self.origin[1]) / self.cell;
            u[j] = if down { gu } else { f64::NAN };
            v[j] = if down { gv } else { f64::NAN };
        }
    }

    /// The four vertices and bilinear weights at grid coordinates `(u, v)`
    /// [cells], if inside (not for a NaN).
    #[inline]
    fn weights(&self, u: f64, v: f64) -> Option<[(usize, f64); 4]> {
        let n = self.cells as f64;
        let inside = (0.0..n).contains(&u) && (0.0..n).contains(&v);
        if !inside {
            return None;
        }
        // Through i32, whose conversions are one instruction each way (usize's
        // are several): the same whole parts, as 0 <= u, v < cells, and a grid
        // of 2^31 cells per side would need 2^62 luminances.
        let (i, j) = (u as i32, v as i32);
        let (fu, fv) = (u - f64::from(i), v - f64::from(j));
        let (i, j) = (i as usize, j as usize);
        let row = self.cells + 1;
        let g = j * row + i;
        Some([
            (g, (1.0 - fu) * (1.0 - fv)),
            (g + 1, fu * (1.0 - fv)),
            (g + row, (1.0 - fu) * fv),
            (g + row + 1, fu * fv),
        ])
    }
}

/// One ring of a receiver's sectors for [`GroundGrid::hits`]: the receiver's
/// point, its frame `[t, b, n]`, the sectors' local x, y, z and world z.
type RingSectors<'a> = (DVec3, [DVec3; 3], [&'a [f64]; 3], &'a [f64]);

/// The largest number of mask samples per sector along each axis.
pub const MAX_MASK_SAMPLES: usize = 4;

/// Words of one receiver's mask for a `rings` x `sectors` plane sampled
/// `k` x `k` per sector: `k rings` rings of `ceil(k sectors / 64)` words.
pub fn mask_words(rings: usize, sectors: usize, k: usize) -> usize {
    k * rings * (k * sectors).div_ceil(64)
}

/// The open share of each sector of a `rings` x `sectors` plane (ring-major,
/// in [0, 1]) from the mask of its `(k rings) x (k sectors)` sub-sectors, as
/// [`crate::occlusion::OcclusionScene::masks`] writes it for that layout.
/// Rings and sectors of equal form factor nest: sector (i, j) is made of the
/// sub-sectors (k i + a, k j + b), `a, b < k`, each 1/k² of its form factor.
pub fn open_shares(mask: &[u64], rings: usize, sectors: usize, k: usize, out: &mut [f64]) {
    let fine_words = (k * sectors).div_ceil(64);
    let inv = 1.0 / (k * k) as f64;
    for i in 0..rings {
        let row = &mut out[i * sectors..(i + 1) * sectors];
        row.fill(1.0);
        for a in 0..k {
            let fine = &mask[(k * i + a) * fine_words..(k * i + a + 1) * fine_words];
            for (j, share) in row.iter_mut().enumerate() {
                for b in 0..k {
                    let jj = k * j + b;
                    if fine[jj / 64] >> (jj % 64) & 1 == 1 {
                        *share -= inv;
                    }
                }
            }
        }
    }
}

/// Is sector `s` marked in a ring-major mask of `words` u64 per ring?
#[inline]
fn occluded(mask: &[u64], words: usize, sectors: usize, s: usize) -> bool {
    let (k, j) = (s / sectors, s % sectors);
    mask[k * words + j / 64] >> (j % 64) & 1 == 1
}

/// When a receiver's own plane sums its occluded sky sectors and subtracts
/// them from its interpolated open sky (the complement) instead of summing
/// its open sky sectors: only when fewer sky sectors are occluded than open,
/// and only for normals with `n.z` at least this. Below it the receiver's sky
/// is a thin band above its horizon, where the open sky interpolated from the
/// table and the receiver's own sum of sectors differ most (docs/illumination.md
/// gives the measured error); those receivers have few sky sectors to sum
/// anyway.
pub const COMPLEMENT_MIN_Z: f64 = -0.5;

/// Which of a receiver's own sectors are summed, and how.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Sum {
    /// The open sky sectors, directly (exact).
    Open,
    /// The occluded sky sectors, subtracted from the interpolated open sky.
    Complement,
}

/// The complement's rule: see [`COMPLEMENT_MIN_Z`].
#[inline]
fn choose(n: DVec3, open_sky: usize, occluded_sky: usize) -> Sum {
    if occluded_sky < open_sky && n.z >= COMPLEMENT_MIN_Z {
        Sum::Complement
    } else {
        Sum::Open
    }
}

/// The shared inputs of one call.
struct Inputs<'a> {
    table: &'a OrientationTable,
    points: &'a [DVec3],
    masks: Option<&'a [u64]>,
    ground: Option<GroundGrid<'a>>,
    /// The plane's sector centres in its local frame, and their coordinates
    /// apart (for the world z of every sector, vectorised).
    local: Vec<DVec3>,
    lx: Vec<f64>,
    ly: Vec<f64>,
    lz: Vec<f64>,
    rings: usize,
    sectors: usize,
    words: usize,
    /// Mask samples per sector along each axis (masks of `mask_words(rings, sectors, ks)`).
    ks: usize,
    /// Force the direct sum of open sectors (tests compare both).
    direct_only: bool,
    sampling: Sampling,
    /// The receivers' unit normals.
    normals: Vec<DVec3>,
}

/// Per-thread buffers: nothing is allocated per receiver.
struct Scratch {
    /// Daylight coefficients per dome vertex, and the open ground's count last.
    c: Vec<f64>,
    /// Which dome vertices `c` holds, and the set of them.
    touched: Vec<u32>,
    seen: Vec<bool>,
    /// Coefficients per ground-grid vertex, and which are nonzero.
    cg: Vec<f64>,
    gtouched: Vec<usize>,
    /// Grid coordinates where one ring's sectors meet the ground ([`GroundGrid::hits`]).
    gu: Vec<f64>,
    gv: Vec<f64>,
    /// The product of the coefficients with the hours' vertex values, `3 H`.
    acc: Vec<f64>,
    /// The interpolated open sky, `3 H` [lux].
    open: Vec<f64>,
    /// World z of every sector centre.
    z: Vec<f64>,
    /// Per mask word: open sky, occluded sky, open ground and partly open
    /// sky bits (the last with sub-sector masks only).
    bits: Vec<[u64; 4]>,
    /// Open share of every sector, with sub-sector masks.
    shares: Vec<f64>,
    /// The summed sky sectors' world directions and weights, in summing
    /// order, and their dome locations (located together: see
    /// [`SkyDome::locate_into`]).
    sky_dirs: Vec<DVec3>,
    sky_weights: Vec<f64>,
    sky_locs: Vec<DomeLocation>,
}

impl Scratch {
    fn new(
        vertices: usize,
        stride: usize,
        sectors: usize,
        ring_sectors: usize,
        words: usize,
        grid_vertices: usize,
    ) -> Self {
        Scratch {
            c: vec![0.0; vertices + 1],
            touched: Vec::new(),
            seen: vec![false; vertices],
            cg: vec![0.0; grid_vertices],
            gtouched: Vec::new(),
            gu: vec![0.0; ring_sectors],
            gv: vec![0.0; ring_sectors],
            acc: vec![0.0; stride],
            open: vec![0.0; stride],
            z: vec![0.0; sectors],
            bits: vec![[0; 4]; words],
            shares: vec![1.0; sectors],
            sky_dirs: Vec::with_capacity(sectors),
            sky_weights: Vec::with_capacity(sectors),
            sky_locs: Vec::with_capacity(sectors),
        }
    }

    /// Queues a sky sector of world direction `d` and weight `w` for
    /// [`Scratch::add_queued_sky`].
    #[inline]
    fn queue_sky(&mut self, d: DVec3, w: f64) {
        self.sky_dirs.push(d);
        self.sky_weights.push(w);
    }

    /// Locates the queued sky sectors and adds, in queue order, `w` times
    /// each one's barycentric weights (rounded to f32 as the table's samples
    /// store them) onto the dome vertices; empties the queue.
    fn add_queued_sky(&mut self, dome: &SkyDome) {
        // Taken out while `add_sample` borrows the rest, then put back.
        let (mut locs, mut weights) = (
            std::mem::take(&mut self.sky_locs),
            std::mem::take(&mut self.sky_weights),
        );
        dome.locate_into(&self.sky_dirs, &mut locs);
        for (loc, &w) in locs.iter().zip(&weights) {
            self.add_sample(&SectorSample::of_location(loc), w);
        }
        weights.clear();
        self.sky_dirs.clear();
        (self.sky_locs, self.sky_weights) = (locs, weights);
    }

    #[inline]
    fn add_sample(&mut self, sample: &SectorSample, w: f64) {
        for (k, b) in sample.weights().into_iter().enumerate() {
            let i = sample.vertices[k] as usize;
            if !self.seen[i] {
                self.seen[i] = true;
                self.touched.push(i as u32);
            }
            self.c[i] += w * b;
        }
    }

    /// Adds `w` of ground seen along world direction `d` from receiver point
    /// `p` above a ground grid: onto the grid's vertices where the ray meets
    /// z = 0 inside it, else onto the open ground's coefficient.
    #[inline]
    fn add_ground(&mut self, over: Option<(GroundGrid<'_>, DVec3)>, d: DVec3, w: f64) {
        match over {
            Some((g, p)) => self.add_ground_at(&g, g.hit(p, d), w),
            None => self.add_open_ground(w),
        }
    }

    /// [`Scratch::add_ground`] of a ray that meets the ground at grid
    /// coordinates `(u, v)` [cells] ([`GroundGrid::hit`]).
    #[inline]
    fn add_ground_at(&mut self, g: &GroundGrid<'_>, (u, v): (f64, f64), w: f64) {
        match g.weights(u, v) {
            Some(ws) => {
                for (gi, gw) in ws {
                    if self.cg[gi] == 0.0 {
                        self.gtouched.push(gi);
                    }
                    self.cg[gi] += w * gw;
                }
            }
            None => self.add_open_ground(w),
        }
    }

    #[inline]
    fn add_open_ground(&mut self, w: f64) {
        let v = self.c.len() - 1;
        self.c[v] += w;
    }
}

/// The ground grid a receiver at `points[r]` sees, if it is above the ground.
#[inline]
fn over<'a>(inp: &Inputs<'a>, r: usize) -> Option<(GroundGrid<'a>, DVec3)> {
    let p = *inp.points.get(r)?;
    inp.ground.filter(|_| p.z > 0.0).map(|g| (g, p))
}

/// Receiver `r`'s mask, if there are masks; with sub-sector masks its
/// sectors' open shares are left in `sc.shares`.
fn receiver_mask<'a>(inp: &Inputs<'a>, sc: &mut Scratch, r: usize) -> Option<&'a [u64]> {
    let per = mask_words(inp.rings, inp.sectors, inp.ks);
    let mask = inp.masks.map(|m| &m[r * per..(r + 1) * per]);
    if let Some(m) = mask.filter(|_| inp.ks > 1) {
        open_shares(m, inp.rings, inp.sectors, inp.ks, &mut sc.shares);
    }
    mask
}

/// The coefficients gathered in `sc` for one receiver, `complement` or not
/// (see [`Coefficients`]), cleared there for the next.
///
/// Each vector is allocated to its exact length (the nonzero coefficients
/// are counted first), so that what [`Coefficients::bytes`] charges to a
/// budget is what is held: grown by pushes, they held about 1.45 times that.
fn gather(sc: &mut Scratch, complement: bool) -> Coefficients {
    let sky = sc
        .touched
        .iter()
        .filter(|&&i| sc.c[i as usize] != 0.0)
        .count();
    let grid = sc.gtouched.iter().filter(|&&gi| sc.cg[gi] != 0.0).count();
    let mut out = Coefficients {
        vertices: Vec::with_capacity(sky),
        weights: Vec::with_capacity(sky),
        grid: Vec::with_capacity(grid),
        grid_weights: Vec::with_capacity(grid),
        open_ground: 0.0,
        complement,
    };
    for &i in &sc.touched {
        let i = i as usize;
        let ci = sc.c[i];
        sc.c[i] = 0.0;
        sc.seen[i] = false;
        if ci != 0.0 {
            out.vertices.push(i as u32);
            out.weights.push(ci);
        }
    }
    sc.touched.clear();
    let v = sc.c.len() - 1;
    out.open_ground = sc.c[v];
    sc.c[v] = 0.0;
    for &gi in &sc.gtouched {
        let w = sc.cg[gi];
        sc.cg[gi] = 0.0;
        if w != 0.0 {
            out.grid.push(gi as u32);
            out.grid_weights.push(w);
        }
    }
    sc.gtouched.clear();
    out
}

/// One receiver's daylight coefficients: what its visible sectors add up to
/// before any hour, so that every hour (and every day of the same table
/// geometry) is a product with that hour's values.
#[derive(Debug, Clone, Default, PartialEq)]
struct Coefficients {
    /// Dome vertices and their summed barycentric weights [sectors], in the
    /// order the sectors first touched them.
    vertices: Vec<u32>,
    weights: Vec<f64>,
    /// Ground-grid vertices and their summed bilinear weights [sectors].
    grid: Vec<u32>,
    grid_weights: Vec<f64>,
    /// Sectors that see the open ground (below the horizon, off the grid).
    open_ground: f64,
    /// The sky sum is of the occluded sectors, to subtract from the open sky
    /// interpolated at the normal (the complement), not of the open ones.
    complement: bool,
}

/// What one day adds to [`Coefficients`]: its table's hours.
struct Day<'a> {
    table: &'a OrientationTable,
    /// The ground grid's XYZ luminance per vertex and hour [cd/m^2], if any.
    grid_luminance: Option<&'a [f64]>,
    /// The open ground's XYZ luminance per hour [cd/m^2].
    ground_lum: Vec<[f64; 3]>,
    /// `pi / (n m)`.
    scale: f64,
}

impl Day<'_> {
    fn of<'a>(table: &'a OrientationTable, grid_luminance: Option<&'a [f64]>) -> Day<'a> {
        let sky = table.sky();
        let plane = table.plane();
        Day {
            table,
            grid_luminance,
            ground_lum: (0..sky.hours()).map(|h| sky.ground_luminance(h)).collect(),
            scale: PI / (plane.rings() * plane.sectors()) as f64,
        }
    }
}

impl Coefficients {
    /// The hours' sky and ground light [lux] of a receiver with normal `n`
    /// on `day`: the sum of the summed sectors (or the open sky at `n`
    /// minus it, for the complement), then the ground. `acc` and `open` hold
    /// `3 H` values each.
    fn light(
        &self,
        day: &Day<'_>,
        n: DVec3,
        (acc, open): (&mut [f64], &mut [f64]),
        sky: &mut [[f64; 3]],
        ground: &mut [[f64; 3]],
    ) {
        accumulate(
            acc,
            &self.vertices,
            &self.weights,
            day.table.sky().by_vertex(),
        );
        let scale = day.scale;
        if self.complement {
            day.table.interpolate_sky_into(n, open);
            for ((e, a), o) in sky
                .iter_mut()
                .zip(acc.chunks_exact(3))
                .zip(open.chunks_exact(3))
            {
                *e = [0, 1, 2].map(|k| o[k] - scale * a[k]);
            }
        } else {
            for (e, a) in sky.iter_mut().zip(acc.chunks_exact(3)) {
                *e = [0, 1, 2].map(|k| scale * a[k]);
            }
        }
        let cg0 = scale * self.open_ground;
        for (e, g) in ground.iter_mut().zip(&day.ground_lum) {
            *e = g.map(|x| cg0 * x);
        }
        if let Some(lum) = day.grid_luminance {
            let e = ground.as_flattened_mut();
            add_rows(e, &self.grid, &self.grid_weights, lum, scale);
        }
    }

    /// Bytes held, inline and on the heap (the vectors' capacities) [B].
    fn bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + std::mem::size_of::<u32>() * (self.vertices.capacity() + self.grid.capacity())
            + std::mem::size_of::<f64>() * (self.weights.capacity() + self.grid_weights.capacity())
    }
}

/// `acc = sum_i weights[i] * by_vertex[vertices[i]]` (rows of `acc.len()`).
fn accumulate(acc: &mut [f64], vertices: &[u32], weights: &[f64], by_vertex: &[f64]) {
    acc.fill(0.0);
    add_rows(acc, vertices, weights, by_vertex, 1.0);
}

/// `acc += sum_i (scale weights[i]) * rows[vertices[i]]`, in the order of
/// `vertices` (rows of `acc.len()`; a `scale` of 1 leaves the weights as
/// they are, to the bit).
fn add_rows(acc: &mut [f64], vertices: &[u32], weights: &[f64], rows: &[f64], scale: f64) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        unsafe { add_rows_avx2(acc, vertices, weights, rows, scale) };
        return;
    }
    add_rows_any(acc, vertices, weights, rows, scale);
}

/// [`add_rows`] compiled for AVX2 (separate multiplies and adds, no fused
/// multiply-add: the same arithmetic, four lanes at a time).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn add_rows_avx2(
    acc: &mut [f64],
    vertices: &[u32],
    weights: &[f64],
    rows: &[f64],
    scale: f64,
) {
    add_rows_any(acc, vertices, weights, rows, scale);
}

/// Rows ahead of the one being added whose memory is prefetched: a ground
/// grid's rows (a few thousand vertices of `3 H` values) outgrow the cache,
/// and the vertices come in no order the hardware can guess.
const PREFETCH_ROWS: usize = 4;

#[inline(always)]
fn add_rows_any(acc: &mut [f64], vertices: &[u32], weights: &[f64], rows: &[f64], scale: f64) {
    let stride = acc.len();
    for (k, (&i, &ci)) in vertices.iter().zip(weights).enumerate() {
        #[cfg(target_arch = "x86_64")]
        if let Some(&ahead) = vertices.get(k + PREFETCH_ROWS) {
            let row = &rows[ahead as usize * stride..(ahead as usize + 1) * stride];
            for line in row.chunks(8) {
                // SAFETY: a prefetch only hints the cache; the address is in `rows`.
                unsafe {
                    std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                        line.as_ptr().cast(),
                    )
                };
            }
        }
        let ci = scale * ci;
        let i = i as usize;
        let x = &rows[i * stride..(i + 1) * stride];
        for (a, b) in acc.iter_mut().zip(x) {
            *a += ci * b;
        }
    }
}

/// One receiver through its own plane: its coefficients, and its sky and
/// ground view factors [-].
///
/// Every sector is classified by the world z of its centre (no lookup) and
/// by the mask; only the sectors that are summed are located in the dome.
fn own_receiver(
    inp: &Inputs<'_>,
    sc: &mut Scratch,
    r: usize,
    n: DVec3,
) -> (Coefficients, f64, f64) {
    let table = inp.table;
    let (t, b) = tangent_frame(n);
    // The same operations, in the same order, as `to_world(..).z`, so that
    // the sky and ground sectors are those the table's samples would give.
    for (((z, x), y), w) in sc.z.iter_mut().zip(&inp.lx).zip(&inp.ly).zip(&inp.lz) {
        *z = t.z * x + b.z * y + n.z * w;
    }
    let (sectors, words) = (inp.sectors, inp.words);
    // With sub-sector masks, each sector's open share; a sector is then
    // occluded (share 0), open (1) or partly open.
    let mask = receiver_mask(inp, sc, r);
    let partial = inp.ks > 1 && mask.is_some();
    let share_bits = |shares: &[f64], k: usize, lo: usize, hi: usize| {
        let (mut shut, mut part) = (0u64, 0u64);
        for (j, &s) in shares[k * sectors + lo..k * sectors + hi]
            .iter()
            .enumerate()
        {
            shut |= u64::from(s <= 0.0) << j;
            part |= u64::from(s > 0.0 && s < 1.0) << j;
        }
        (shut, part)
    };
    // Per mask word: open sky, occluded sky, open ground and partly open sky.
    let (mut open_sky, mut occ_sky, mut open_ground) = (0usize, 0usize, 0usize);
    let (mut part_sky, mut ground_share) = (0.0f64, 0.0f64);
    for k in 0..inp.rings {
        for wi in 0..words {
            let lo = wi * 64;
            let hi = (lo + 64).min(sectors);
            let mut up = 0u64;
            for (j, &z) in sc.z[k * sectors + lo..k * sectors + hi].iter().enumerate() {
                up |= u64::from(z > 0.0) << j;
            }
            let valid = if hi - lo == 64 {
                u64::MAX
            } else {
                (1u64 << (hi - lo)) - 1
            };
            let (m, part) = if partial {
                share_bits(&sc.shares, k, lo, hi)
            } else {
                (mask.map_or(0, |m| m[k * words + wi]) & valid, 0)
            };
            let bits = [up & !m & !part, up & m, !up & !m & valid, up & part];
            open_sky += bits[0].count_ones() as usize;
            occ_sky += bits[1].count_ones() as usize;
            open_ground += bits[2].count_ones() as usize;
            if partial {
                let base = k * sectors + lo;
                let mut b = bits[3];
                while b != 0 {
                    part_sky += sc.shares[base + b.trailing_zeros() as usize];
                    b &= b - 1;
                }
                let mut b = bits[2];
                while b != 0 {
                    ground_share += sc.shares[base + b.trailing_zeros() as usize];
                    b &= b - 1;
                }
            }
            sc.bits[k * words + wi] = bits;
        }
    }
    let how = if inp.direct_only {
        Sum::Open
    } else {
        choose(n, open_sky, occ_sky)
    };
    let dome = table.dome();
    let local = &inp.local;
    let over = over(inp, r);
    for k in 0..inp.rings {
        let ring_start = k * sectors;
        let ring = ring_start..ring_start + sectors;
        // This ring's ground hits, all at once, if it has open ground sectors.
        let grid = over.filter(|_| {
            sc.bits[k * words..(k + 1) * words]
                .iter()
                .any(|w| w[2] != 0)
        });
        if let Some((g, p)) = grid {
            let l = [
                &inp.lx[ring.clone()],
                &inp.ly[ring.clone()],
                &inp.lz[ring.clone()],
            ];
            g.hits((p, [t, b, n], l, &sc.z[ring]), [&mut sc.gu, &mut sc.gv]);
        }
        for wi in 0..words {
            let [os, cs, og, ps] = sc.bits[k * words + wi];
            let mut bits = if how == Sum::Open { os } else { cs };
            let base = k * sectors + wi * 64;
            while bits != 0 {
                let s = base + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                sc.queue_sky(to_world(local[s], t, b, n), 1.0);
            }
            // Partly open sky sectors: their open share summed, or their
            // hidden share subtracted.
            let mut bits = ps;
            while bits != 0 {
                let s = base + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let w = if how == Sum::Open {
                    sc.shares[s]
                } else {
                    1.0 - sc.shares[s]
                };
                sc.queue_sky(to_world(local[s], t, b, n), w);
            }
            if let Some((g, _)) = grid {
                let mut bits = og;
                while bits != 0 {
                    let j = wi * 64 + bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    let w = if partial {
                        sc.shares[ring_start + j]
                    } else {
                        1.0
                    };
                    let uv = (sc.gu[j], sc.gv[j]);
                    sc.add_ground_at(&g, uv, w);
                }
            }
        }
    }
    sc.add_queued_sky(dome);
    let ground_open = if partial {
        ground_share
    } else {
        open_ground as f64
    };
    if over.is_none() {
        let v = sc.c.len() - 1;
        sc.c[v] = ground_open;
    }
    let coefficients = gather(sc, how == Sum::Complement);
    let nm = (inp.rings * sectors) as f64;
    (
        coefficients,
        (open_sky as f64 + part_sky) / nm,
        if partial {
            ground_share / nm
        } else {
            open_ground as f64 / nm
        },
    )
}

/// One receiver through the four neighbouring orientations' samples, blended
/// (the paper's interpolation; every sector of every neighbour is summed).
fn neighbour_receiver(
    inp: &Inputs<'_>,
    sc: &mut Scratch,
    r: usize,
    n: DVec3,
) -> (Coefficients, f64, f64) {
    let table = inp.table;
    let (words, sectors, ks) = (inp.words, inp.sectors, inp.ks);
    let mask = receiver_mask(inp, sc, r);
    let shares = std::mem::take(&mut sc.shares);
    let share = |s: usize| match mask {
        None => 1.0,
        Some(_) if ks > 1 => shares[s],
        Some(m) => f64::from(u8::from(!occluded(m, words, sectors, s))),
    };
    let over = over(inp, r);
    let frame = over.map(|_| tangent_frame(n));
    let (mut sky_cells, mut ground_cells) = (0.0, 0.0);
    for (o, w) in table.grid().neighbours(n) {
        if w == 0.0 {
            continue;
        }
        for (s, sample) in table.geometry().samples(o).iter().enumerate() {
            let ws = w * share(s);
            if ws <= 0.0 {
                continue;
            }
            if sample.is_ground() {
                ground_cells += ws;
                // The receiver's own direction of the sector finds its ground point.
                let d = frame.map_or(-DVec3::Z, |(t, b)| to_world(inp.local[s], t, b, n));
                sc.add_ground(over, d, ws);
            } else {
                sky_cells += ws;
                sc.add_sample(sample, ws);
            }
        }
    }
    sc.shares = shares;
    let nm = (inp.rings * inp.sectors) as f64;
    (gather(sc, false), sky_cells / nm, ground_cells / nm)
}

/// How [`face_light`] lights its receivers, besides the table, the normals
/// and the masks. `LightOptions::default()`: each receiver's own plane, no
/// ground grid, one mask sample per sector, the complement where it applies.
#[derive(Debug, Clone, Copy)]
pub struct LightOptions<'a> {
    /// Whose sector samples a receiver sums ([`Sampling`]).
    pub sampling: Sampling,
    /// The receivers' positions [m]; needed (one per normal) with `ground`.
    pub points: &'a [DVec3],
    /// The ground's own luminance: receivers at `points` see, through their
    /// visible below-horizon sectors, the luminance of the ground point each
    /// sector's centre ray meets (see [`GroundGrid`]); `None`: the open
    /// ground's.
    pub ground: Option<GroundGrid<'a>>,
    /// Sub-sector masks: each mask covers the `(k n) x (k m)` sub-sectors of
    /// the table's n x m plane (`k`, 1 to [`MAX_MASK_SAMPLES`]), and a
    /// sector counts with its open share ([`open_shares`]); the complement
    /// then subtracts each sector's hidden share.
    pub mask_samples: usize,
    /// With [`Sampling::Own`], sum every receiver's open sectors directly,
    /// never the complement: the reference the complement is measured
    /// against.
    pub direct_only: bool,
}

impl LightOptions<'_> {
    /// The defaults, as a constant (see [`LightOptions`]).
    pub const DEFAULT: LightOptions<'static> = LightOptions {
        sampling: Sampling::Own,
        points: &[],
        ground: None,
        mask_samples: 1,
        direct_only: false,
    };
}

impl Default for LightOptions<'_> {
    fn default() -> Self {
        LightOptions::DEFAULT
    }
}

/// Sky and ground light of receivers with unit `normals`, each through its
/// mask in `masks` (receiver-major, `rings * ceil(sectors / 64)` words each
/// for one mask sample, as [`crate::occlusion::OcclusionScene::masks`]
/// writes them), or open when `masks` is `None`, as `options` says. Runs in
/// parallel over receivers.
///
/// With [`Sampling::Own`], a receiver whose occluded sky sectors are fewer
/// than its open ones (and whose normal is not far downward, see
/// [`COMPLEMENT_MIN_Z`]) gets its sky as the table's open sky interpolated
/// at its normal minus its occluded sectors (unless `direct_only`); the
/// others, and its ground and view factors always, come from its own
/// sectors exactly.
pub fn face_light(
    table: &OrientationTable,
    normals: &[DVec3],
    masks: Option<&[u64]>,
    options: LightOptions<'_>,
) -> Result<FaceLight> {
    face_light_keeping(table, normals, masks, options, 0).map(|(light, _)| light)
}

/// [`face_light`], keeping the receivers' daylight coefficients too, if they
/// fit in `budget` bytes ([`FaceCoefficients::memory_bytes`]; past it those
/// gathered so far are dropped and `None` is returned, so the call never
/// holds much more than `budget` besides its light). With them another
/// day's light, from a table of the same plane, orientation grid and dome
/// (any sky, day and hours) and its ground grid's luminance, costs only the
/// products ([`FaceCoefficients::light`]): the masks and sectors are walked
/// once.
pub fn face_light_keeping(
    table: &OrientationTable,
    normals: &[DVec3],
    masks: Option<&[u64]>,
    options: LightOptions<'_>,
    budget: usize,
) -> Result<(FaceLight, Option<FaceCoefficients>)> {
    if let Some(g) = &options.ground {
        check_grid_luminance(g.cells, g.luminance, table.sky().hours())?;
    }
    let inp = Inputs::new(table, normals, masks, options)?;
    let day = Day::of(table, options.ground.map(|g| g.luminance));
    let hours = table.sky().hours();
    let count = inp.normals.len();
    let mut out = FaceLight {
        hours,
        sky: vec![[0.0; 3]; count * hours],
        ground: vec![[0.0; 3]; count * hours],
        sky_view: vec![0.0; count],
        ground_view: vec![0.0; count],
    };
    let fixed = FaceCoefficients::fixed_bytes(count);
    let keep = fixed <= budget;
    let held = AtomicUsize::new(fixed);
    // One slot per receiver while keeping; each receiver fills its own.
    let mut kept: Vec<Option<Coefficients>> = if keep { vec![None; count] } else { Vec::new() };
    let mut slots: Vec<Option<&mut Option<Coefficients>>> = if keep {
        kept.iter_mut().map(Some).collect()
    } else {
        (0..count).map(|_| None).collect()
    };
    out.sky
        .par_chunks_mut(hours)
        .zip(out.ground.par_chunks_mut(hours))
        .zip(
            out.sky_view
                .par_iter_mut()
                .zip(out.ground_view.par_iter_mut()),
        )
        .zip(slots.par_iter_mut())
        .enumerate()
        .for_each_init(
            || inp.scratch(),
            |sc, (r, (((sky, ground), (fs, fg)), slot))| {
                let (c, a, b) = inp.receiver(sc, r);
                c.light(
                    &day,
                    inp.normals[r],
                    (&mut sc.acc, &mut sc.open),
                    sky,
                    ground,
                );
                (*fs, *fg) = (a, b);
                if let Some(slot) = slot.take() {
                    let bytes = c.bytes();
                    // Past the budget nothing more is kept (and all is dropped below).
                    if held.fetch_add(bytes, Ordering::Relaxed) + bytes <= budget {
                        *slot = Some(c);
                    }
                }
            },
        );
    drop(slots);
    let fits = keep && held.load(Ordering::Relaxed) <= budget;
    let coefficients = if fits {
        Some(FaceCoefficients {
            shape: TableShape::of(table),
            grid: options.ground.map(|g| (g.origin, g.cell, g.cells)),
            receivers: kept
                .into_iter()
                .map(|c| c.expect("kept within the budget"))
                .collect(),
            sky_view: out.sky_view.clone(),
            ground_view: out.ground_view.clone(),
            normals: inp.normals,
        })
    } else {
        None
    };
    Ok((out, coefficients))
}

/// What coefficients depend on in a table: its plane, orientation grid and
/// dome (not its sky).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct TableShape {
    rings: usize,
    sectors: usize,
    stacks: usize,
    slices: usize,
    dome_level: usize,
    dome_vertices: usize,
}

impl TableShape {
    fn of(table: &OrientationTable) -> Self {
        let (plane, grid, dome) = (table.plane(), table.grid(), table.dome());
        TableShape {
            rings: plane.rings(),
            sectors: plane.sectors(),
            stacks: grid.stacks(),
            slices: grid.slices(),
            dome_level: dome.level(),
            dome_vertices: dome.vertices().len(),
        }
    }
}

/// Receivers' daylight coefficients, kept by [`face_light_keeping`].
#[derive(Debug, Clone, PartialEq)]
pub struct FaceCoefficients {
    shape: TableShape,
    /// The ground grid's origin [m], cell [m] and cells, if gathered with one.
    grid: Option<([f64; 2], f64, usize)>,
    normals: Vec<DVec3>,
    receivers: Vec<Coefficients>,
    sky_view: Vec<f64>,
    ground_view: Vec<f64>,
}

impl FaceCoefficients {
    /// Receivers.
    pub fn len(&self) -> usize {
        self.receivers.len()
    }

    /// Whether there are no receivers.
    pub fn is_empty(&self) -> bool {
        self.receivers.is_empty()
    }

    /// Heap and inline bytes held [B].
    pub fn memory_bytes(&self) -> usize {
        Self::fixed_bytes(self.len())
            + self
                .receivers
                .iter()
                .map(Coefficients::bytes)
                .sum::<usize>()
    }

    /// The bytes held for `count` receivers besides their coefficients [B].
    fn fixed_bytes(count: usize) -> usize {
        let per_receiver = std::mem::size_of::<DVec3>() + 2 * std::mem::size_of::<f64>();
        std::mem::size_of::<Self>() + per_receiver * count
    }

    /// The receivers' light on the day of `table` (of the same plane,
    /// orientation grid and dome as the table they were gathered with), the
    /// ground grid having `grid_luminance` (as [`GroundGrid::luminance`];
    /// needed exactly when gathered with a ground grid): what [`face_light`]
    /// gives on that day, to the last bit.
    pub fn light(
        &self,
        table: &OrientationTable,
        grid_luminance: Option<&[f64]>,
    ) -> Result<FaceLight> {
        let shape = TableShape::of(table);
        if shape != self.shape {
            return Err(Error::parameter(
                "table",
                format!(
                    "must have the plane, orientation grid and dome the coefficients were gathered on ({:?}), got {:?}",
                    self.shape, shape
                ),
            ));
        }
        let hours = table.sky().hours();
        match (self.grid, grid_luminance) {
            (Some((_, _, cells)), Some(lum)) => check_grid_luminance(cells, lum, hours)?,
            (None, None) => {}
            (Some(_), None) => {
                return Err(Error::parameter(
                    "ground_luminance",
                    "is needed: the coefficients were gathered with a ground grid",
                ))
            }
            (None, Some(_)) => {
                return Err(Error::parameter(
                    "ground_luminance",
                    "has no grid to go with: the coefficients were gathered without one",
                ))
            }
        }
        let day = Day::of(table, grid_luminance);
        let count = self.len();
        let mut out = FaceLight {
            hours,
            sky: vec![[0.0; 3]; count * hours],
            ground: vec![[0.0; 3]; count * hours],
            sky_view: self.sky_view.clone(),
            ground_view: self.ground_view.clone(),
        };
        out.sky
            .par_chunks_mut(hours)
            .zip(out.ground.par_chunks_mut(hours))
            .enumerate()
            .for_each_init(
                || (vec![0.0; 3 * hours], vec![0.0; 3 * hours]),
                |(acc, open), (r, (sky, ground))| {
                    self.receivers[r].light(&day, self.normals[r], (acc, open), sky, ground);
                },
            );
        Ok(out)
    }
}

/// ParameterError unless a ground grid of `cells` per side has
/// `(cells + 1)^2 * hours * 3` luminance values, all finite.
fn check_grid_luminance(cells: usize, luminance: &[f64], hours: usize) -> Result<()> {
    let len = luminance.len();
    // Checked: a huge `cells` must not wrap around to the given length (and
    // then index the luminance out of bounds).
    let want = cells
        .checked_add(1)
        .and_then(|c| c.checked_mul(c))
        .and_then(|v| v.checked_mul(3 * hours));
    if want != Some(len) {
        let want = want.map_or(format!("more than memory holds for {cells} cells"), |w| {
            w.to_string()
        });
        return Err(Error::parameter(
            "ground_luminance",
            format!("must hold (cells + 1)^2 * hours * 3 values ({want}), got {len}"),
        ));
    }
    if let Some(i) = luminance.iter().position(|x| !x.is_finite()) {
        return Err(Error::parameter(
            "ground_luminance",
            format!(
                "vertex {}, hour {} is not finite: {}",
                i / (3 * hours),
                i / 3 % hours,
                luminance[i]
            ),
        ));
    }
    Ok(())
}

impl<'a> Inputs<'a> {
    /// The checked inputs of [`face_light_keeping`].
    fn new(
        table: &'a OrientationTable,
        normals: &[DVec3],
        masks: Option<&'a [u64]>,
        options: LightOptions<'a>,
    ) -> Result<Self> {
        let LightOptions {
            sampling,
            points,
            ground,
            mask_samples: ks,
            direct_only,
        } = options;
        if !(1..=MAX_MASK_SAMPLES).contains(&ks) {
            return Err(Error::parameter(
                "mask_samples",
                format!("must lie in [1, {MAX_MASK_SAMPLES}], got {ks}"),
            ));
        }
        let normals = unit_normals(normals)?;
        if ground.is_some() && points.len() != normals.len() {
            return Err(Error::parameter(
                "points",
                format!(
                    "needs one point per normal with a ground grid: {} points, {} normals",
                    points.len(),
                    normals.len()
                ),
            ));
        }
        if let Some(g) = &ground {
            let finite = g.origin.iter().all(|x| x.is_finite()) && g.cell.is_finite();
            if !finite || g.cell <= 0.0 || g.cells == 0 {
                return Err(Error::parameter(
                    "ground",
                    format!(
                        "needs a finite origin, a finite positive cell and at least one cell, \
                         got origin {:?}, cell {} and {} cells",
                        g.origin, g.cell, g.cells
                    ),
                ));
            }
        }
        let plane = table.plane();
        let (rings, sectors) = (plane.rings(), plane.sectors());
        let mask_len = mask_words(rings, sectors, ks);
        if let Some(m) = masks {
            if m.len() != normals.len() * mask_len {
                return Err(Error::parameter(
                    "masks",
                    format!(
                        "must hold {mask_len} words per receiver ({ks} x {ks} samples per sector) for {} receivers, got {}",
                        normals.len(),
                        m.len()
                    ),
                ));
            }
        }
        let local = plane.sector_directions();
        Ok(Inputs {
            table,
            points,
            masks,
            ground,
            lx: local.iter().map(|d| d.x).collect(),
            ly: local.iter().map(|d| d.y).collect(),
            lz: local.iter().map(|d| d.z).collect(),
            local,
            rings,
            sectors,
            words: sectors.div_ceil(64),
            ks,
            direct_only,
            sampling,
            normals,
        })
    }

    /// A thread's buffers.
    fn scratch(&self) -> Scratch {
        let grid_vertices = self.ground.map_or(0, |g| (g.cells + 1) * (g.cells + 1));
        Scratch::new(
            self.table.dome().vertices().len(),
            3 * self.table.sky().hours(),
            self.rings * self.sectors,
            self.sectors,
            self.rings * self.words,
            grid_vertices,
        )
    }

    /// Receiver `r`'s coefficients and view factors.
    fn receiver(&self, sc: &mut Scratch, r: usize) -> (Coefficients, f64, f64) {
        let n = self.normals[r];
        match self.sampling {
            Sampling::Own => own_receiver(self, sc, r, n),
            Sampling::Neighbours => neighbour_receiver(self, sc, r, n),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dome::SkyDome;
    use crate::occlusion::{MaskLayout, Occluders, OcclusionScene};
    use crate::orientation::{HourlySky, OrientationGrid};
    use crate::polar_plane::PolarPlane;

    /// The default options, summing open sectors directly.
    const DIRECT: LightOptions<'static> = LightOptions {
        direct_only: true,
        ..LightOptions::DEFAULT
    };

    /// A table under a uniform sky of luminance `l` (XYZ = l each) for two
    /// hours (l and 2 l), with open-ground illuminance `e` and albedo `a`.
    fn uniform_table(l: f64, e: f64, a: f64) -> OrientationTable {
        let dome = SkyDome::new(3).unwrap();
        let v = dome.vertices().len();
        let mut xyz = vec![[l; 3]; v];
        xyz.extend(vec![[2.0 * l; 3]; v]);
        let sky = HourlySky::new(&dome, xyz, vec![[e; 3], [2.0 * e; 3]], a).unwrap();
        OrientationTable::build(
            dome,
            PolarPlane::new(16, 32).unwrap(),
            OrientationGrid::new(6, 12).unwrap(),
            sky,
        )
        .unwrap()
    }

    #[test]
    fn coefficient_product_is_the_same_on_every_path() {
        // The dispatched product (AVX2 where the CPU has it) against the
        // plain loop compiled for any x86-64, to the bit.
        let (v, stride) = (50, 42);
        let x: Vec<f64> = (0..v * stride)
            .map(|i| ((i * 7919) % 1000) as f64 * 0.37 - 90.0)
            .collect();
        let vertices = [3u32, 17, 0, 49, 22, 8];
        let weights: Vec<f64> = (0..vertices.len()).map(|k| 0.3 + k as f64 * 1.7).collect();
        let (mut a, mut b) = (vec![1.0; stride], vec![0.0; stride]);
        accumulate(&mut a, &vertices, &weights, &x);
        add_rows_any(&mut b, &vertices, &weights, &x, 1.0);
        assert!(a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()));
        // The ground hits too, dispatched against the plain lanes.
        let g = GroundGrid {
            origin: [-2.0, -3.0],
            cell: 0.3,
            cells: 20,
            luminance: &[],
        };
        let l: Vec<f64> = (0..8).map(|i| (i as f64 * 0.61).sin()).collect();
        let z: Vec<f64> = (0..8).map(|i| (i as f64 * 0.37).cos() - 0.5).collect();
        let frame = [DVec3::X, DVec3::Y, DVec3::Z];
        let p = DVec3::new(0.3, -0.2, 1.7);
        let (mut u, mut w) = (vec![0.0; 8], vec![0.0; 8]);
        let (mut u0, mut w0) = (vec![0.0; 8], vec![0.0; 8]);
        g.hits((p, frame, [&l, &l, &l], &z), [&mut u, &mut w]);
        g.hits_any((p, frame, [&l, &l, &l], &z), [&mut u0, &mut w0]);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!((bits(&u), bits(&w)), (bits(&u0), bits(&w0)));
        assert!(a.iter().any(|&p| p != 0.0));
        // And the gathering clears the scratch for the next receiver.
        let mut sc = Scratch::new(v, stride, 8, 8, 1, 0);
        for (&i, &w) in vertices.iter().zip(&weights) {
            sc.touched.push(i);
            sc.seen[i as usize] = true;
            sc.c[i as usize] = w;
        }
        let c = gather(&mut sc, false);
        assert_eq!(
            (c.vertices.as_slice(), c.weights.as_slice()),
            (&vertices[..], &weights[..])
        );
        assert!(
            sc.touched.is_empty() && sc.c.iter().all(|&c| c == 0.0) && !sc.seen.contains(&true)
        );
    }

    #[test]
    fn open_receivers_under_a_uniform_sky() {
        // Upward: pi L exactly. Vertical: exactly half the sector centres lie
        // above the horizon (the plane is symmetric under the half turn about
        // its normal, which swaps up and down), so the sky gives pi L / 2 and
        // the ground (luminance a E / pi) a E / 2. Downward: all ground, a E.
        // The direct sums of sectors give these to rounding; the complement
        // (an open receiver has nothing occluded) takes the sky from the
        // table's triangle rule, pi L (1 + cos theta) / 2 to its accuracy on
        // this level-3 dome, and the rest from the sectors exactly.
        let (l, e, a) = (1000.0, 20000.0, 0.2);
        let t = uniform_table(l, e, a);
        let normals = [DVec3::Z, DVec3::X, -DVec3::Z];
        let runs = [
            (
                face_light(
                    &t,
                    &normals,
                    None,
                    LightOptions {
                        sampling: Sampling::Neighbours,
                        ..Default::default()
                    },
                )
                .unwrap(),
                1e-9,
            ),
            (face_light(&t, &normals, None, DIRECT).unwrap(), 1e-9),
            (
                face_light(&t, &normals, None, LightOptions::default()).unwrap(),
                2e-4,
            ),
        ];
        for (f, tol) in runs {
            // Rows: receiver r, hour h at r * 2 + h; hour 1 is twice hour 0.
            assert!((f.sky[0][1] - PI * l).abs() < tol * l, "{:?}", f.sky[0]);
            assert!((f.sky[1][1] - 2.0 * PI * l).abs() < tol * l);
            assert!((f.sky_view[0] - 1.0).abs() < 1e-12 && f.ground_view[0] == 0.0);
            assert!((f.sky_view[1] - 0.5).abs() < 1e-12, "{}", f.sky_view[1]);
            assert!((f.ground_view[1] - 0.5).abs() < 1e-12);
            assert!(
                (f.sky[2][1] - PI * l / 2.0).abs() < tol * l,
                "{:?}",
                f.sky[2]
            );
            assert!((f.ground[2][1] - a * e / 2.0).abs() < 1e-9 * e);
            assert!(f.sky[4][1].abs() < 1e-12 && (f.ground[4][1] - a * e).abs() < 1e-9 * e);
            assert!((f.ground[5][1] - 2.0 * a * e).abs() < 1e-9 * e);
            assert!((f.sky_view[2]).abs() < 1e-12 && (f.ground_view[2] - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn masked_sectors_remove_their_share() {
        // A coaxial square of half-width 1 at unit height over an upward
        // receiver: the open sky is what its mask leaves, and under a uniform
        // sky E = pi L (1 - occluded / nm); the occluded share approaches the
        // analytic form factor 0.5541 of the square.
        let l = 500.0;
        let t = uniform_table(l, 0.0, 0.0);
        let layout = MaskLayout::new(16, 32).unwrap();
        let mut occ = Occluders::new();
        let sq = [
            DVec3::new(-1.0, -1.0, 1.0),
            DVec3::new(1.0, -1.0, 1.0),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(-1.0, 1.0, 1.0),
        ];
        occ.push_polygon(&sq, 0).unwrap();
        let scene = OcclusionScene::new(occ);
        let masks = scene
            .masks(&layout, &[DVec3::ZERO], &[DVec3::Z], &[u32::MAX])
            .unwrap();
        let closed = crate::occlusion::occluded_count(&masks) as f64 / 512.0;
        assert!((closed - 0.5541).abs() < 0.03, "{closed}");
        let f = face_light(&t, &[DVec3::Z], Some(&masks), LightOptions::default()).unwrap();
        assert!((f.sky_view[0] - (1.0 - closed)).abs() < 1e-12);
        assert!((f.sky[0][1] - PI * l * (1.0 - closed)).abs() < 1e-9 * l);
    }

    /// Form factor from a point to a rectangle [0, a] x [0, b] in the plane
    /// at height h above it, one corner over the point (Howell B-3) [-].
    fn corner_rectangle(a: f64, b: f64, h: f64) -> f64 {
        let (x, y) = (a / h, b / h);
        let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
        (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
    }

    #[test]
    fn open_shares_count_sub_sectors() {
        // k = 2 on a 3 x 5 plane: occlude the first sub-ring of every ring
        // (share 1/2 left), and in ring 1 also the second sub-sector of
        // sector 4 on its other sub-ring (share 1/4 left).
        let (rings, sectors, k): (usize, usize, usize) = (3, 5, 2);
        let fw = (k * sectors).div_ceil(64);
        let mut mask = vec![0u64; mask_words(rings, sectors, k)];
        for i in 0..rings {
            mask[(k * i) * fw] = (1u64 << (k * sectors)) - 1;
        }
        mask[(k + 1) * fw] |= 1u64 << (k * 4 + 1);
        let mut out = vec![0.0; rings * sectors];
        open_shares(&mask, rings, sectors, k, &mut out);
        for (s, &v) in out.iter().enumerate() {
            let want = if s == sectors + 4 { 0.25 } else { 0.5 };
            assert!((v - want).abs() < 1e-15, "sector {s}: {v}");
        }
        // k = 1 is the plain mask.
        let mut one = vec![0u64; mask_words(rings, sectors, 1)];
        one[1] = 0b10010;
        let mut out = vec![0.0; rings * sectors];
        open_shares(&one, rings, sectors, 1, &mut out);
        let shut: Vec<usize> = (0..15).filter(|&s| out[s] == 0.0).collect();
        assert_eq!(shut, vec![6, 9]);
    }

    #[test]
    fn sub_sector_masks_approach_the_analytic_form_factor() {
        // Small horizontal squares (half-width 0.15 m) at unit height, at 200
        // places over an upward receiver: their form factors are sums of
        // signed corner rectangles. Under a uniform sky E = pi L (1 - F);
        // with k x k samples per sector the mean error of F falls about as 1/k.
        let l = 500.0;
        let t = uniform_table(l, 0.0, 0.0);
        let g = |x: f64, y: f64| x.signum() * y.signum() * corner_rectangle(x.abs(), y.abs(), 1.0);
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let places: Vec<(f64, f64)> = (0..200)
            .map(|_| (3.0 * next() - 1.5, 3.0 * next() - 1.5))
            .collect();
        let w = 0.15;
        let mut mean = Vec::new();
        for k in 1..=MAX_MASK_SAMPLES {
            let layout = MaskLayout::new(16 * k, 32 * k).unwrap();
            let mut sum = 0.0;
            for &(cx, cy) in &places {
                let (x0, x1, y0, y1) = (cx - w, cx + w, cy - w, cy + w);
                let want = g(x1, y1) - g(x0, y1) - g(x1, y0) + g(x0, y0);
                let mut occ = Occluders::new();
                let sq = [
                    DVec3::new(x0, y0, 1.0),
                    DVec3::new(x1, y0, 1.0),
                    DVec3::new(x1, y1, 1.0),
                    DVec3::new(x0, y1, 1.0),
                ];
                occ.push_polygon(&sq, 0).unwrap();
                let scene = OcclusionScene::new(occ);
                let masks = scene
                    .masks(&layout, &[DVec3::ZERO], &[DVec3::Z], &[u32::MAX])
                    .unwrap();
                let light = |direct_only| {
                    let options = LightOptions {
                        mask_samples: k,
                        direct_only,
                        ..Default::default()
                    };
                    face_light(&t, &[DVec3::Z], Some(&masks), options).unwrap()
                };
                let f = light(false);
                // The complement's open sky is the table's triangle rule, pi L
                // to its accuracy on this level-3 dome; the rest is exact.
                assert!((f.sky[0][1] - PI * l * f.sky_view[0]).abs() < 2e-3 * PI * l);
                let d = light(true);
                assert!((d.sky[0][1] - PI * l * d.sky_view[0]).abs() < 1e-9 * l);
                assert_eq!(d.sky_view[0], f.sky_view[0]);
                sum += ((1.0 - f.sky_view[0]) - want).abs() / want;
            }
            mean.push(sum / places.len() as f64);
        }
        assert!(mean[0] < 0.3, "{mean:?}");
        // Measured: 26 %, 8.7 %, 4.5 %, 3.1 % for k = 1 to 4.
        assert!(
            mean[1] < 0.5 * mean[0] && mean[3] < 0.2 * mean[0],
            "{mean:?}"
        );
    }

    #[test]
    fn upsampled_masks_give_the_plain_result() {
        // Replicating each bit of a 16 x 32 mask over its 2 x 2 sub-sectors
        // must give exactly the one-sample result.
        let t = uniform_table(700.0, 0.0, 0.0);
        let layout = MaskLayout::new(16, 32).unwrap();
        let mut occ = Occluders::new();
        let sq = [
            DVec3::new(0.2, -0.5, 0.6),
            DVec3::new(1.0, -0.5, 0.6),
            DVec3::new(1.0, 0.4, 0.9),
            DVec3::new(0.2, 0.4, 0.9),
        ];
        occ.push_polygon(&sq, 0).unwrap();
        let n = DVec3::new(0.3, 0.1, 0.9).normalize();
        let scene = OcclusionScene::new(occ);
        let coarse = scene
            .masks(&layout, &[DVec3::ZERO], &[n], &[u32::MAX])
            .unwrap();
        let mut fine = vec![0u64; mask_words(16, 32, 2)];
        for s in 0..512 {
            if occluded(&coarse, 1, 32, s) {
                let (i, j) = (s / 32, s % 32);
                for a in 0..2 {
                    for b in 0..2 {
                        fine[2 * i + a] |= 1u64 << (2 * j + b);
                    }
                }
            }
        }
        let one = face_light(&t, &[n], Some(&coarse), LightOptions::default()).unwrap();
        let two = face_light(
            &t,
            &[n],
            Some(&fine),
            LightOptions {
                mask_samples: 2,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(one.sky_view[0] < 0.9);
        assert!((one.sky_view[0] - two.sky_view[0]).abs() < 1e-12);
        assert!((one.sky[0][1] - two.sky[0][1]).abs() < 1e-9 * one.sky[0][1]);
        assert!(face_light(
            &t,
            &[n],
            Some(&fine),
            LightOptions {
                mask_samples: 5,
                ..Default::default()
            }
        )
        .is_err());
        assert!(face_light(
            &t,
            &[n],
            Some(&coarse),
            LightOptions {
                mask_samples: 2,
                ..Default::default()
            }
        )
        .is_err());
    }

    #[test]
    fn mask_bits_and_samples_index_the_same_sectors() {
        // An occluder only due east of a horizontal receiver at 45 deg
        // elevation: the masked sectors' samples must point east and up,
        // which ties the mask's ring-major bit order to the sample order.
        let t = uniform_table(1.0, 0.0, 0.0);
        let layout = MaskLayout::new(16, 32).unwrap();
        let mut occ = Occluders::new();
        let sq = [
            DVec3::new(1.0, -0.2, 0.8),
            DVec3::new(1.0, 0.2, 0.8),
            DVec3::new(1.0, 0.2, 1.2),
            DVec3::new(1.0, -0.2, 1.2),
        ];
        occ.push_polygon(&sq, 0).unwrap();
        let scene = OcclusionScene::new(occ);
        let masks = scene
            .masks(&layout, &[DVec3::ZERO], &[DVec3::Z], &[u32::MAX])
            .unwrap();
        let samples = t.leaf_samples(DVec3::Z);
        let dirs = t.plane().sector_directions();
        let mut marked = 0;
        for s in 0..512 {
            if occluded(&masks, layout.words, 32, s) {
                marked += 1;
                let d = dirs[s];
                assert!(
                    d.x > 0.6 && d.y.abs() < 0.25 && !samples[s].is_ground(),
                    "{d:?}"
                );
            }
        }
        assert!(marked > 0);
    }

    /// The ground hits computed a ring at a time, in lanes, are the scalar
    /// ray-plane formula's to the bit (`to_world`, then `k = p.z / -d.z`,
    /// then the grid's coordinates), and NaN for the sectors not pointing
    /// down; the bilinear weights take the whole part `floor(u)`.
    #[test]
    fn ring_ground_hits_are_the_scalar_formula() {
        let g = GroundGrid {
            origin: [-10.0, -10.0],
            cell: 0.4,
            cells: 50,
            luminance: &[],
        };
        let plane = PolarPlane::new(16, 40).expect("plane");
        let local = plane.sector_directions();
        let l: Vec<Vec<f64>> = (0..3)
            .map(|a| local.iter().map(|d| d.to_array()[a]).collect())
            .collect();
        let mut next = stream(7);
        for _ in 0..50 {
            let n = DVec3::new(next() - 0.5, next() - 0.5, next() - 0.5).normalize();
            let p = DVec3::new(12.0 * next() - 6.0, 12.0 * next() - 6.0, 3.0 * next());
            let (t, b) = tangent_frame(n);
            for ring in local.chunks(40).enumerate() {
                let r = ring.0 * 40..ring.0 * 40 + 40;
                let z: Vec<f64> = ring.1.iter().map(|&d| to_world(d, t, b, n).z).collect();
                let (mut u, mut v) = (vec![0.0; 40], vec![0.0; 40]);
                let lr = [&l[0][r.clone()], &l[1][r.clone()], &l[2][r.clone()]];
                g.hits((p, [t, b, n], lr, &z), [&mut u, &mut v]);
                for (j, &dl) in ring.1.iter().enumerate() {
                    let d = to_world(dl, t, b, n);
                    let want = if d.z < 0.0 {
                        let k = p.z / -d.z;
                        (
                            ((p.x + k * d.x) - (-10.0)) / 0.4,
                            ((p.y + k * d.y) - (-10.0)) / 0.4,
                        )
                    } else {
                        (f64::NAN, f64::NAN)
                    };
                    assert_eq!(
                        (u[j].to_bits(), v[j].to_bits()),
                        (want.0.to_bits(), want.1.to_bits())
                    );
                    if let Some(ws) = g.weights(u[j], v[j]) {
                        let (i, jj) = (u[j].floor(), v[j].floor());
                        assert_eq!(ws[0].0, jj as usize * 51 + i as usize);
                        assert_eq!(ws[3].1, (u[j] - i) * (v[j] - jj));
                    }
                }
            }
        }
    }

    /// Rows added with a scale are the plain sum `acc += (scale w) row`,
    /// row after row, to the bit, and a scale of 1 the weights themselves.
    #[test]
    fn added_rows_are_the_plain_sum() {
        let mut next = stream(3);
        let stride = 42;
        let rows: Vec<f64> = (0..60 * stride).map(|_| 1e3 * next()).collect();
        let vertices: Vec<u32> = (0..37).map(|_| (60.0 * next()) as u32).collect();
        let weights: Vec<f64> = vertices.iter().map(|_| next()).collect();
        for scale in [1.0, std::f64::consts::PI / 4096.0] {
            let start: Vec<f64> = (0..stride).map(|_| next()).collect();
            let mut want = start.clone();
            for (&i, &w) in vertices.iter().zip(&weights) {
                for (k, e) in want.iter_mut().enumerate() {
                    *e += (scale * w) * rows[i as usize * stride + k];
                }
            }
            let mut got = start;
            add_rows(&mut got, &vertices, &weights, &rows, scale);
            assert_eq!(got, want);
        }
    }

    #[test]
    fn a_shadowed_square_of_ground_removes_its_form_factor() {
        // A downward receiver 1 m above a ground of luminance L0 except a dark
        // square of half-width 1 m right below it: the reflected illuminance
        // is pi L0 (1 - F) with F = 0.5541264 the square's analytic form
        // factor (Lambert), up to the sectors' quadrature and the bilinear
        // blur of the square's edge over one 0.05 m cell.
        let (cells, cell) = (400usize, 0.05);
        let origin = [-10.0, -10.0];
        let hours = 2;
        let mut lum = vec![0.0; (cells + 1) * (cells + 1) * hours * 3];
        let l0 = 1000.0;
        for j in 0..=cells {
            for i in 0..=cells {
                let (x, y) = (origin[0] + cell * i as f64, origin[1] + cell * j as f64);
                let dark = x.abs() < 1.0 && y.abs() < 1.0;
                let g = j * (cells + 1) + i;
                for h in 0..hours {
                    for k in 0..3 {
                        lum[(g * hours + h) * 3 + k] = if dark { 0.0 } else { l0 };
                    }
                }
            }
        }
        let grid = GroundGrid {
            origin,
            cell,
            cells,
            luminance: &lum,
        };
        let table = uniform_table(1.0, 0.0, 0.0);
        // A downward receiver at `p` over the grid.
        let below = |p: DVec3| {
            let options = LightOptions {
                points: &[p],
                ground: Some(grid),
                ..Default::default()
            };
            face_light(&table, &[-DVec3::Z], None, options).unwrap()
        };
        let f = below(DVec3::new(0.0, 0.0, 1.0));
        let want = PI * l0 * (1.0 - 0.5541264);
        let got = f.ground[0][1];
        assert!((got / want - 1.0).abs() < 0.04, "{got} vs {want}");
        assert!((f.ground_view[0] - 1.0).abs() < 1e-12);
        // Beyond the grid the open ground (here black) takes over: a receiver
        // far outside sees nothing.
        let f = below(DVec3::new(50.0, 0.0, 1.0));
        assert!(f.ground[0][1].abs() < 1e-9);
    }

    /// A deterministic stream in [0, 1) (a linear congruential generator).
    fn stream(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The default table (level-5 dome, 32 x 64 plane, 9 x 36 orientations)
    /// under a sky with structure: a gradient towards the zenith, an
    /// east-west term and a bright circumsolar spot, low in the west at hour
    /// 0 and high in the south at hour 1 [cd/m^2].
    fn structured_table() -> OrientationTable {
        let suns = [
            DVec3::new(-0.9, 0.1, 0.15).normalize(),
            DVec3::new(0.1, -0.5, 0.85).normalize(),
        ];
        structured_table_of(suns, PolarPlane::new(32, 64).unwrap())
    }

    /// A sky of two hours with these suns on `plane`.
    fn structured_table_of(suns: [DVec3; 2], plane: PolarPlane) -> OrientationTable {
        let dome = SkyDome::new(5).unwrap();
        let mut xyz = Vec::new();
        for s in suns {
            for d in dome.vertices() {
                let a = d.dot(s).clamp(-1.0, 1.0).acos();
                let y = 2000.0 * (1.0 + 2.0 * d.z + d.x * d.x) + 40000.0 * (-a * a / 0.02).exp();
                xyz.push([0.95 * y, y, 1.1 * y]);
            }
        }
        let sky = HourlySky::new(&dome, xyz, vec![[30000.0; 3], [90000.0; 3]], 0.2).unwrap();
        OrientationTable::build(dome, plane, OrientationGrid::new(9, 36).unwrap(), sky).unwrap()
    }

    #[test]
    fn kept_coefficients_light_another_day_as_face_light_does() {
        // Gathered on one day's table, the coefficients light another day's
        // (other suns, another ground luminance) to the last bit of what
        // face_light gives on that day, on every path: own plane with and
        // without the complement, the neighbours, with a ground grid.
        let first = structured_table();
        let plane = PolarPlane::new(32, 64).unwrap();
        let other = [
            DVec3::new(0.3, 0.8, 0.5).normalize(),
            DVec3::new(0.7, 0.0, 0.7).normalize(),
        ];
        let second = structured_table_of(other, plane);
        let (normals, masks) = receivers(300, 11);
        let mut next = stream(5);
        let points = points_over(&mut next, normals.len(), 3.0, 0.0);
        let (cells, hours) = (20usize, 2);
        let day_lum = |scale: f64, next: &mut dyn FnMut() -> f64| -> Vec<f64> {
            (0..(cells + 1) * (cells + 1) * hours * 3)
                .map(|_| scale * next())
                .collect()
        };
        let (lum1, lum2) = (day_lum(3000.0, &mut next), day_lum(5000.0, &mut next));
        fn options<'a>(
            (sampling, direct_only): (Sampling, bool),
            points: &'a [DVec3],
            luminance: &'a [f64],
            cells: usize,
        ) -> LightOptions<'a> {
            LightOptions {
                sampling,
                points,
                ground: Some(GroundGrid {
                    origin: [-2.0, -2.0],
                    cell: 0.2,
                    cells,
                    luminance,
                }),
                mask_samples: 1,
                direct_only,
            }
        }
        for how in [
            (Sampling::Own, false),
            (Sampling::Own, true),
            (Sampling::Neighbours, false),
        ] {
            let (sampling, direct_only) = how;
            let options = |lum| options(how, &points, lum, cells);
            let (first_day, kept) =
                face_light_keeping(&first, &normals, Some(&masks), options(&lum1), usize::MAX)
                    .unwrap();
            let kept = kept.unwrap();
            assert_eq!(kept.len(), normals.len());
            assert!(kept.memory_bytes() > 12 * normals.len());
            // Kept only within the budget; the light is the same either way.
            let bytes = kept.memory_bytes();
            for (budget, keeps) in [(bytes, true), (bytes - 1, false), (0, false)] {
                let (light, k) =
                    face_light_keeping(&first, &normals, Some(&masks), options(&lum1), budget)
                        .unwrap();
                assert_eq!(k.is_some(), keeps, "{budget} of {bytes}");
                assert_eq!(light, first_day);
            }
            let want = face_light(&second, &normals, Some(&masks), options(&lum2)).unwrap();
            let got = kept.light(&second, Some(&lum2)).unwrap();
            let bits = |v: &[[f64; 3]]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                bits(&got.sky),
                bits(&want.sky),
                "{sampling:?} {direct_only}"
            );
            assert_eq!(bits(&got.ground), bits(&want.ground));
            assert_eq!(got.sky_view, want.sky_view);
            assert_eq!(got.ground_view, want.ground_view);
            // And the first day's own light, to the bit, from the same coefficients.
            assert_eq!(
                first_day,
                face_light(&first, &normals, Some(&masks), options(&lum1)).unwrap()
            );
            assert_eq!(kept.light(&first, Some(&lum1)).unwrap(), first_day);
            assert_ne!(first_day.sky, want.sky);
            // What they cannot light: another plane, a missing or wrong-sized
            // ground luminance.
            let coarse = structured_table_of(other, PolarPlane::new(16, 64).unwrap());
            let e = kept.light(&coarse, Some(&lum2)).unwrap_err().to_string();
            assert!(e.contains("table") && e.contains("gathered on"), "{e}");
            let e = kept.light(&second, None).unwrap_err().to_string();
            assert!(
                e.contains("ground_luminance") && e.contains("ground grid"),
                "{e}"
            );
            let e = kept
                .light(&second, Some(&lum2[1..]))
                .unwrap_err()
                .to_string();
            assert!(e.contains("(cells + 1)^2 * hours * 3"), "{e}");
        }
        // Without a ground grid, no luminance is taken.
        let open = face_light_keeping(&first, &normals, None, LightOptions::DEFAULT, usize::MAX)
            .unwrap()
            .1
            .unwrap();
        let e = open.light(&second, Some(&lum2)).unwrap_err().to_string();
        assert!(e.contains("without one"), "{e}");
        let want = face_light(&second, &normals, None, LightOptions::DEFAULT).unwrap();
        assert_eq!(open.light(&second, None).unwrap(), want);
    }

    #[test]
    fn kept_coefficients_charge_the_budget_what_they_hold() {
        // memory_bytes, what a budget is charged, counts every receiver's
        // vectors at their capacity (the bytes they hold), and they hold no
        // more than their coefficients: a budget bounds the memory kept.
        let t = structured_table();
        let (normals, masks) = receivers(300, 11);
        let points = points_over(&mut stream(5), normals.len(), 2.0, 0.0);
        let cells = 20usize;
        let lum = vec![100.0; (cells + 1) * (cells + 1) * 2 * 3];
        for sampling in [Sampling::Own, Sampling::Neighbours] {
            let options = LightOptions {
                sampling,
                points: &points,
                ground: Some(GroundGrid {
                    origin: [-2.0, -2.0],
                    cell: 0.2,
                    cells,
                    luminance: &lum,
                }),
                ..LightOptions::DEFAULT
            };
            let kept = face_light_keeping(&t, &normals, Some(&masks), options, usize::MAX)
                .unwrap()
                .1
                .unwrap();
            let (mut held, mut coefficients) = (FaceCoefficients::fixed_bytes(kept.len()), 0);
            for c in &kept.receivers {
                held += std::mem::size_of::<Coefficients>()
                    + 4 * (c.vertices.capacity() + c.grid.capacity())
                    + 8 * (c.weights.capacity() + c.grid_weights.capacity());
                coefficients += c.vertices.len() + c.grid.len();
            }
            assert!(kept.receivers.iter().any(|c| !c.grid.is_empty()));
            assert_eq!(kept.memory_bytes(), held, "{sampling:?}");
            let least = FaceCoefficients::fixed_bytes(kept.len())
                + kept.len() * std::mem::size_of::<Coefficients>()
                + 12 * coefficients;
            assert_eq!(held, least, "{sampling:?}");
        }
    }

    /// `count` random receiver points over a ground grid, drawn from `next`:
    /// x and y uniform in [-half, half) [m], z in [low, low + 2) [m].
    fn points_over(
        next: &mut impl FnMut() -> f64,
        count: usize,
        half: f64,
        low: f64,
    ) -> Vec<DVec3> {
        (0..count)
            .map(|_| {
                let (x, y) = (2.0 * half * next() - half, 2.0 * half * next() - half);
                DVec3::new(x, y, low + 2.0 * next())
            })
            .collect()
    }

    /// Random unit normals (a third of them pointing below the horizon) and
    /// masks of every kind: open, fully occluded, half and a tenth at
    /// random, and a contiguous patch of rings and sectors.
    fn receivers(count: usize, seed: u64) -> (Vec<DVec3>, Vec<u64>) {
        let mut next = stream(seed);
        let (rings, words) = (32, 1);
        let mut normals = Vec::new();
        let mut masks = vec![0u64; count * rings * words];
        for r in 0..count {
            let z = 2.0 * next() - 1.0;
            let phi = std::f64::consts::TAU * next();
            let s = (1.0 - z * z).sqrt();
            normals.push(DVec3::new(s * phi.cos(), s * phi.sin(), z));
            let m = &mut masks[r * rings..(r + 1) * rings];
            match r % 5 {
                0 => {}
                1 => m.fill(u64::MAX),
                kind @ (2 | 3) => {
                    let p = if kind == 2 { 0.5 } else { 0.1 };
                    for w in m.iter_mut() {
                        for j in 0..64 {
                            if next() < p {
                                *w |= 1 << j;
                            }
                        }
                    }
                }
                _ => {
                    let (k0, j0) = ((next() * 24.0) as usize, (next() * 40.0) as usize);
                    for w in &mut m[k0..k0 + 8] {
                        *w |= ((1u64 << 20) - 1) << j0;
                    }
                }
            }
        }
        (normals, masks)
    }

    #[test]
    fn the_direct_sum_is_the_tables_own_quadrature() {
        // The direct path against the table's independent sum over a plane's
        // samples (`illuminance_through`: every visible sector's luminance,
        // sky or open ground): sky plus ground, to rounding.
        let t = structured_table();
        let (normals, masks) = receivers(60, 3);
        let f = face_light(&t, &normals, Some(&masks), DIRECT).unwrap();
        for (r, &n) in normals.iter().enumerate() {
            let samples = t.leaf_samples(n);
            let hidden: Vec<bool> = (0..2048)
                .map(|s| occluded(&masks[r * 32..(r + 1) * 32], 1, 64, s))
                .collect();
            let want = t.illuminance_through(&samples, Some(&hidden)).unwrap();
            for (h, w) in want.iter().enumerate() {
                for (k, w) in w.iter().enumerate() {
                    let got = f.sky[r * 2 + h][k] + f.ground[r * 2 + h][k];
                    assert!((got - w).abs() < 1e-9 * w.max(1.0), "{r} {h}");
                }
            }
        }
    }

    #[test]
    fn the_complement_stays_within_its_bound_of_the_direct_sum() {
        // Random normals and masks (open, fully occluded, half, a tenth, a
        // patch), with and without a ground grid: the view factors and the
        // ground light are the direct path's exactly; the sky is too wherever
        // the direct sum is chosen, and where the complement is, it differs
        // from the direct sum by no more than the plane's quadrature error of
        // the open sky (docs/illumination.md; the next test shows which of the
        // two is the better quadrature): at most 3 % of that open sky for any
        // receiver and hour (a vertical receiver facing the low, sharp
        // circumsolar spot of hour 0), and 0.3 % on average.
        let t = structured_table();
        let (normals, masks) = receivers(400, 7);
        let points = points_over(&mut stream(9), normals.len(), 2.0, 0.2);
        let (cells, hours) = (40usize, 2);
        let lum: Vec<f64> = (0..(cells + 1) * (cells + 1) * hours * 3)
            .map(|i| 500.0 + 400.0 * ((i / 6) as f64 * 0.37).sin())
            .collect();
        let grid = GroundGrid {
            origin: [-4.0, -4.0],
            cell: 0.2,
            cells,
            luminance: &lum,
        };
        let open = face_light(&t, &normals, None, DIRECT).unwrap();
        for ground in [None, Some(grid)] {
            let light = |direct_only| {
                let options = LightOptions {
                    points: &points,
                    ground,
                    direct_only,
                    ..Default::default()
                };
                face_light(&t, &normals, Some(&masks), options).unwrap()
            };
            let (new, old) = (light(false), light(true));
            assert_eq!(new.sky_view, old.sky_view);
            assert_eq!(new.ground_view, old.ground_view);
            let (mut sum, mut used) = (0.0, 0);
            for (r, n) in normals.iter().enumerate() {
                let occluded_sky = ((open.sky_view[r] - old.sky_view[r]) * 2048.0).round() as usize;
                let open_sky = (old.sky_view[r] * 2048.0).round() as usize;
                let complement = choose(*n, open_sky, occluded_sky) == Sum::Complement;
                for i in r * hours..(r + 1) * hours {
                    for k in 0..3 {
                        let (a, b) = (new.ground[i][k], old.ground[i][k]);
                        assert!(
                            (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                            "ground {r}: {a} vs {b}"
                        );
                        let (a, b, o) = (new.sky[i][k], old.sky[i][k], open.sky[i][k]);
                        if complement {
                            let d = (a - b).abs() / o;
                            assert!(d < 0.03, "receiver {r} {n:?}: {a} vs {b} (open {o})");
                            sum += d;
                            used += 1;
                        } else {
                            assert!(
                                (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                                "sky {r}: {a} vs {b}"
                            );
                        }
                    }
                }
            }
            assert!(used > 300, "{used}");
            assert!(sum / (used as f64) < 0.003, "mean {}", sum / used as f64);
        }
    }

    #[test]
    fn the_complement_is_the_better_quadrature_of_the_open_sky() {
        // Open receivers under the structured sky against a fine quadrature
        // of the same dome-interpolated sky (512 x 2048 cells of equal solid
        // angle in the world frame, each at its centre): the complement (the
        // table's triangle rule, interpolated) within 0.2 % at every receiver
        // and hour, and on average at least five times closer than the
        // receiver's own 32 x 64 sectors.
        let t = structured_table();
        let dome = t.dome();
        let (nz, na) = (512usize, 2048usize);
        let mut cells = Vec::with_capacity(nz * na);
        for i in 0..nz {
            let z = (i as f64 + 0.5) / nz as f64;
            for j in 0..na {
                let a = std::f64::consts::TAU * (j as f64 + 0.5) / na as f64;
                let r = (1.0 - z * z).sqrt();
                let d = DVec3::new(r * a.cos(), r * a.sin(), z);
                let y = [0, 1]
                    .map(|h| crate::dome::interpolate(&dome.locate(d), t.sky().vertex_xyz(h))[1]);
                cells.push((d, y));
            }
        }
        let dw = std::f64::consts::TAU / (nz * na) as f64;
        let mut next = stream(21);
        let mut normals: Vec<DVec3> = (0..24)
            .map(|_| {
                let z = COMPLEMENT_MIN_Z + (1.0 - COMPLEMENT_MIN_Z) * next();
                let phi = std::f64::consts::TAU * next();
                let s = (1.0 - z * z).sqrt();
                DVec3::new(s * phi.cos(), s * phi.sin(), z)
            })
            .collect();
        normals.push(DVec3::new(-0.99, 0.1, 0.1).normalize()); // facing the low spot
        let new = face_light(&t, &normals, None, LightOptions::default()).unwrap();
        let old = face_light(&t, &normals, None, DIRECT).unwrap();
        let (mut e_new, mut e_old) = (0.0, 0.0);
        for (r, n) in normals.iter().enumerate() {
            for h in 0..2 {
                let fine: f64 = cells
                    .iter()
                    .map(|(d, y)| y[h] * n.dot(*d).max(0.0))
                    .sum::<f64>()
                    * dw;
                let a = (new.sky[r * 2 + h][1] / fine - 1.0).abs();
                assert!(
                    a < 2e-3,
                    "{n:?} hour {h}: {} vs fine {fine}",
                    new.sky[r * 2 + h][1]
                );
                e_new += a;
                e_old += (old.sky[r * 2 + h][1] / fine - 1.0).abs();
            }
        }
        assert!(
            5.0 * e_new < e_old,
            "complement {e_new}, own sectors {e_old} (sums)"
        );
    }

    #[test]
    fn open_receivers_get_the_analytic_open_sky() {
        // Under a uniform sky L an open plane tilted theta from the zenith
        // receives pi L (1 + cos theta) / 2 from the sky (its sky view factor
        // times pi L): the complement's interpolated open sky, for random
        // normals not far below the horizon, within 0.05 %.
        let l = 1000.0;
        let dome = SkyDome::new(5).unwrap();
        let v = dome.vertices().len();
        let sky = HourlySky::new(&dome, vec![[l; 3]; v], vec![[0.0; 3]], 0.0).unwrap();
        let t = OrientationTable::build(
            dome,
            PolarPlane::new(32, 64).unwrap(),
            OrientationGrid::new(9, 36).unwrap(),
            sky,
        )
        .unwrap();
        let (normals, _) = receivers(300, 5);
        let normals: Vec<DVec3> = normals
            .into_iter()
            .filter(|n| n.z >= COMPLEMENT_MIN_Z)
            .collect();
        let f = face_light(&t, &normals, None, LightOptions::default()).unwrap();
        for (r, n) in normals.iter().enumerate() {
            let want = PI * l * (1.0 + n.z) / 2.0;
            assert!(
                (f.sky[r][1] / want - 1.0).abs() < 5e-4,
                "{n:?}: {} vs {want}",
                f.sky[r][1]
            );
        }
    }

    #[test]
    fn wrong_mask_length_is_refused() {
        let t = uniform_table(1.0, 0.0, 0.0);
        let err =
            face_light(&t, &[DVec3::Z], Some(&[0u64; 3]), LightOptions::default()).unwrap_err();
        assert!(err.to_string().contains("masks"), "{err}");
    }

    #[test]
    fn a_bad_ground_grid_is_refused() {
        let t = uniform_table(1.0, 0.0, 0.0);
        let hours = t.sky().hours();
        let lum = vec![1.0; 9 * hours * 3];
        let refusal = |origin: [f64; 2], cell: f64, cells: usize, luminance: &[f64]| {
            let options = LightOptions {
                points: &[DVec3::new(0.5, 0.5, 1.0)],
                ground: Some(GroundGrid {
                    origin,
                    cell,
                    cells,
                    luminance,
                }),
                ..Default::default()
            };
            face_light(&t, &[-DVec3::Z], None, options)
                .unwrap_err()
                .to_string()
        };
        // (cells + 1)^2 * hours * 3 wrapped to the given length (here 0 and
        // 3 * hours values), and the light then indexed past it: a panic.
        let e = refusal([0.0; 2], 1.0, (1 << 32) - 1, &[]);
        assert!(e.contains("more than memory holds"), "{e}");
        let e = refusal([0.0; 2], 1.0, 1 << 63, &lum[..3 * hours]);
        assert!(e.contains("more than memory holds"), "{e}");
        // A non-finite luminance made NaN light; a non-finite origin or cell
        // put every receiver off the grid.
        let mut nan = lum.clone();
        nan[3 * hours + 4] = f64::NAN;
        let e = refusal([0.0; 2], 1.0, 2, &nan);
        assert!(
            e.contains("ground_luminance: vertex 1, hour 1 is not finite"),
            "{e}"
        );
        for (origin, cell) in [([f64::NAN, 0.0], 1.0), ([0.0; 2], f64::INFINITY)] {
            let e = refusal(origin, cell, 2, &lum);
            assert!(e.starts_with("ground: needs a finite origin"), "{e}");
        }
    }
}
