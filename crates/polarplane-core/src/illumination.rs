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
//! [`crate::occlusion`]); so are the coefficients.

use std::f64::consts::PI;

use rayon::prelude::*;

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
    /// The four vertices and bilinear weights at ground point (x, y), if inside.
    #[inline]
    fn weights(&self, x: f64, y: f64) -> Option<[(usize, f64); 4]> {
        let u = (x - self.origin[0]) / self.cell;
        let v = (y - self.origin[1]) / self.cell;
        let n = self.cells as f64;
        let inside = (0.0..n).contains(&u) && (0.0..n).contains(&v);
        if !inside {
            return None;
        }
        let (i, j) = (u as usize, v as usize);
        let (fu, fv) = (u - i as f64, v - j as f64);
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

/// One receiver's sky and ground light per hour, and its two view factors.
type Row = (Vec<[f64; 3]>, Vec<[f64; 3]>, f64, f64);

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

/// Sky and ground light of receivers with unit `normals`, each through its
/// mask in `masks` (receiver-major, `rings * ceil(sectors / 64)` words each,
/// as [`crate::occlusion::OcclusionScene::masks`] writes them), or open when
/// `masks` is `None`. Runs in parallel over receivers.
pub fn face_light(
    table: &OrientationTable,
    normals: &[DVec3],
    masks: Option<&[u64]>,
    sampling: Sampling,
) -> Result<FaceLight> {
    face_light_over(table, &[], normals, masks, sampling, None)
}

/// [`face_light_sampled`] with one mask sample per sector.
pub fn face_light_over(
    table: &OrientationTable,
    points: &[DVec3],
    normals: &[DVec3],
    masks: Option<&[u64]>,
    sampling: Sampling,
    ground: Option<GroundGrid<'_>>,
) -> Result<FaceLight> {
    face_light_sampled(table, points, normals, masks, 1, sampling, ground)
}

/// [`face_light`] with the ground's own luminance and sub-sector masks:
/// receivers at `points` [m] see, through their visible below-horizon
/// sectors, the luminance of the ground point each sector's centre ray meets
/// (see [`GroundGrid`]); each mask covers the `(k n) x (k m)` sub-sectors of
/// the table's n x m plane (`k = mask_samples`, 1 to [`MAX_MASK_SAMPLES`]),
/// and a sector counts with its open share ([`open_shares`]).
#[allow(clippy::too_many_arguments)]
pub fn face_light_sampled(
    table: &OrientationTable,
    points: &[DVec3],
    normals: &[DVec3],
    masks: Option<&[u64]>,
    mask_samples: usize,
    sampling: Sampling,
    ground: Option<GroundGrid<'_>>,
) -> Result<FaceLight> {
    if !(1..=MAX_MASK_SAMPLES).contains(&mask_samples) {
        return Err(Error::parameter(
            "mask_samples",
            format!("must lie in [1, {MAX_MASK_SAMPLES}], got {mask_samples}"),
        ));
    }
    let ks = mask_samples;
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
        let want = (g.cells + 1) * (g.cells + 1) * 3 * table.sky().hours();
        if g.luminance.len() != want || g.cell.is_nan() || g.cell <= 0.0 || g.cells == 0 {
            return Err(Error::parameter(
                "ground_luminance",
                format!(
                    "must hold (cells + 1)^2 * hours * 3 = {want} values with a positive cell, got {} (cell {})",
                    g.luminance.len(),
                    g.cell
                ),
            ));
        }
    }
    let plane = table.plane();
    let (rings, sectors) = (plane.rings(), plane.sectors());
    let nm = rings * sectors;
    let per = mask_words(rings, sectors, ks);
    if let Some(m) = masks {
        if m.len() != normals.len() * per {
            return Err(Error::parameter(
                "masks",
                format!(
                    "must hold {per} words per receiver ({ks} x {ks} samples per sector) for {} receivers, got {}",
                    normals.len(),
                    m.len()
                ),
            ));
        }
    }
    let sky = table.sky();
    let hours = sky.hours();
    let v = table.dome().vertices().len();
    let by_vertex = sky.by_vertex();
    let stride = 3 * hours;
    let scale = PI / nm as f64;
    let ground_lum: Vec<[f64; 3]> = (0..hours).map(|h| sky.ground_luminance(h)).collect();
    let local = table.plane().sector_directions();
    let grid_vertices = ground.map_or(0, |g| (g.cells + 1) * (g.cells + 1));

    let rows: Vec<Row> = normals
        .par_iter()
        .enumerate()
        .map_init(
            || {
                (
                    vec![0.0; v + 1],
                    vec![0.0; stride],
                    vec![0.0; grid_vertices],
                    Vec::<usize>::new(),
                    vec![1.0; nm],
                )
            },
            |(c, acc, cg, touched, shares), (r, &n)| {
                c.fill(0.0);
                touched.clear();
                // Where a ground sector's centre ray meets the ground grid.
                let over = ground.filter(|_| points.get(r).is_some_and(|p| p.z > 0.0));
                let frame = over.map(|_| tangent_frame(n));
                let mut to_ground = |c: &mut [f64], s: usize, w: f64| {
                    if let (Some(g), Some((t, b))) = (over, frame) {
                        let d = to_world(local[s], t, b, n);
                        if d.z < 0.0 {
                            let p = points[r];
                            let k = p.z / -d.z;
                            if let Some(ws) = g.weights(p.x + k * d.x, p.y + k * d.y) {
                                for (gi, gw) in ws {
                                    if cg[gi] == 0.0 {
                                        touched.push(gi);
                                    }
                                    cg[gi] += w * gw;
                                }
                                return;
                            }
                        }
                    }
                    c[v] += w;
                };
                match masks {
                    Some(m) => open_shares(&m[r * per..(r + 1) * per], rings, sectors, ks, shares),
                    None => shares.fill(1.0),
                }
                let shares = &*shares;
                let mut sky_cells = 0.0;
                let mut ground_cells = 0.0;
                let mut add = |c: &mut [f64], s: usize, sample: &SectorSample, w: f64| {
                    if sample.is_ground() {
                        ground_cells += w;
                        to_ground(c, s, w);
                    } else {
                        sky_cells += w;
                        for (k, b) in sample.weights().into_iter().enumerate() {
                            c[sample.vertices[k] as usize] += w * b;
                        }
                    }
                };
                match sampling {
                    Sampling::Own => {
                        let samples = table.leaf_samples(n);
                        for (s, sample) in samples.iter().enumerate() {
                            if shares[s] > 0.0 {
                                add(c, s, sample, shares[s]);
                            }
                        }
                    }
                    Sampling::Neighbours => {
                        for (o, w) in table.grid().neighbours(n) {
                            if w == 0.0 {
                                continue;
                            }
                            for (s, sample) in table.geometry().samples(o).iter().enumerate() {
                                if shares[s] > 0.0 {
                                    add(c, s, sample, w * shares[s]);
                                }
                            }
                        }
                    }
                }
                acc.fill(0.0);
                for (i, &ci) in c[..v].iter().enumerate() {
                    if ci != 0.0 {
                        let x = &by_vertex[i * stride..(i + 1) * stride];
                        for (a, b) in acc.iter_mut().zip(x) {
                            *a += ci * b;
                        }
                    }
                }
                let sky_e: Vec<[f64; 3]> = (0..hours)
                    .map(|h| [0, 1, 2].map(|k| scale * acc[3 * h + k]))
                    .collect();
                let mut ground_e: Vec<[f64; 3]> = ground_lum
                    .iter()
                    .map(|g| g.map(|x| scale * c[v] * x))
                    .collect();
                if let Some(g) = over {
                    for &gi in touched.iter() {
                        let w = scale * cg[gi];
                        cg[gi] = 0.0;
                        let x = &g.luminance[gi * stride..(gi + 1) * stride];
                        for (h, e) in ground_e.iter_mut().enumerate() {
                            for k in 0..3 {
                                e[k] += w * x[3 * h + k];
                            }
                        }
                    }
                }
                (
                    sky_e,
                    ground_e,
                    sky_cells / nm as f64,
                    ground_cells / nm as f64,
                )
            },
        )
        .collect();
    let mut out = FaceLight {
        hours,
        sky: Vec::with_capacity(normals.len() * hours),
        ground: Vec::with_capacity(normals.len() * hours),
        sky_view: Vec::with_capacity(normals.len()),
        ground_view: Vec::with_capacity(normals.len()),
    };
    for (s, g, fs, fg) in rows {
        out.sky.extend(s);
        out.ground.extend(g);
        out.sky_view.push(fs);
        out.ground_view.push(fg);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dome::SkyDome;
    use crate::occlusion::{MaskLayout, Occluders, OcclusionScene};
    use crate::orientation::{HourlySky, OrientationGrid};
    use crate::polar_plane::PolarPlane;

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
    fn open_receivers_under_a_uniform_sky() {
        // Upward: pi L exactly. Vertical: exactly half the sector centres lie
        // above the horizon (the plane is symmetric under the half turn about
        // its normal, which swaps up and down), so the sky gives pi L / 2 and
        // the ground (luminance a E / pi) a E / 2. Downward: all ground, a E.
        let (l, e, a) = (1000.0, 20000.0, 0.2);
        let t = uniform_table(l, e, a);
        let normals = [DVec3::Z, DVec3::X, -DVec3::Z];
        for sampling in [Sampling::Own, Sampling::Neighbours] {
            let f = face_light(&t, &normals, None, sampling).unwrap();
            // Rows: receiver r, hour h at r * 2 + h; hour 1 is twice hour 0.
            assert!((f.sky[0][1] - PI * l).abs() < 1e-9 * l, "{:?}", f.sky[0]);
            assert!((f.sky[1][1] - 2.0 * PI * l).abs() < 1e-9 * l);
            assert!((f.sky_view[0] - 1.0).abs() < 1e-12 && f.ground_view[0] == 0.0);
            assert!((f.sky_view[1] - 0.5).abs() < 1e-12, "{}", f.sky_view[1]);
            assert!((f.ground_view[1] - 0.5).abs() < 1e-12);
            assert!((f.sky[2][1] - PI * l / 2.0).abs() < 1e-9 * l);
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
        let f = face_light(&t, &[DVec3::Z], Some(&masks), Sampling::Own).unwrap();
        assert!((f.sky_view[0] - (1.0 - closed)).abs() < 1e-12);
        assert!((f.sky[0][1] - PI * l * (1.0 - closed)).abs() < 1e-9 * l);
    }

    /// Is sector `s` marked in a ring-major mask of `words` u64 per ring?
    fn occluded(mask: &[u64], words: usize, sectors: usize, s: usize) -> bool {
        let (k, j) = (s / sectors, s % sectors);
        mask[k * words + j / 64] >> (j % 64) & 1 == 1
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
                let f =
                    face_light_sampled(&t, &[], &[DVec3::Z], Some(&masks), k, Sampling::Own, None)
                        .unwrap();
                assert!((f.sky[0][1] - PI * l * f.sky_view[0]).abs() < 1e-9 * l);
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
        let one = face_light(&t, &[n], Some(&coarse), Sampling::Own).unwrap();
        let two = face_light_sampled(&t, &[], &[n], Some(&fine), 2, Sampling::Own, None).unwrap();
        assert!(one.sky_view[0] < 0.9);
        assert!((one.sky_view[0] - two.sky_view[0]).abs() < 1e-12);
        assert!((one.sky[0][1] - two.sky[0][1]).abs() < 1e-9 * one.sky[0][1]);
        assert!(face_light_sampled(&t, &[], &[n], Some(&fine), 5, Sampling::Own, None).is_err());
        assert!(face_light_sampled(&t, &[], &[n], Some(&coarse), 2, Sampling::Own, None).is_err());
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
        let p = [DVec3::new(0.0, 0.0, 1.0)];
        let table = uniform_table(1.0, 0.0, 0.0);
        let f = face_light_over(&table, &p, &[-DVec3::Z], None, Sampling::Own, Some(grid)).unwrap();
        let want = PI * l0 * (1.0 - 0.5541264);
        let got = f.ground[0][1];
        assert!((got / want - 1.0).abs() < 0.04, "{got} vs {want}");
        assert!((f.ground_view[0] - 1.0).abs() < 1e-12);
        // Beyond the grid the open ground (here black) takes over: a receiver
        // far outside sees nothing.
        let q = [DVec3::new(50.0, 0.0, 1.0)];
        let f = face_light_over(&table, &q, &[-DVec3::Z], None, Sampling::Own, Some(grid)).unwrap();
        assert!(f.ground[0][1].abs() < 1e-9);
    }

    #[test]
    fn wrong_mask_length_is_refused() {
        let t = uniform_table(1.0, 0.0, 0.0);
        let err = face_light(&t, &[DVec3::Z], Some(&[0u64; 3]), Sampling::Own).unwrap_err();
        assert!(err.to_string().contains("masks"), "{err}");
    }
}
