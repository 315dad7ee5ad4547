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
use crate::geometry::DVec3;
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
    /// Form factor to the visible ground [-].
    pub ground_view: Vec<f64>,
}

/// One receiver's sky and ground light per hour, and its two view factors.
type Row = (Vec<[f64; 3]>, Vec<[f64; 3]>, f64, f64);

/// Is sector `s` marked in a ring-major mask of `words` u64 per ring?
#[inline]
fn occluded(mask: &[u64], words: usize, sectors: usize, s: usize) -> bool {
    let (k, j) = (s / sectors, s % sectors);
    mask[k * words + j / 64] >> (j % 64) & 1 == 1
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
    let normals = unit_normals(normals)?;
    let plane = table.plane();
    let (rings, sectors) = (plane.rings(), plane.sectors());
    let nm = rings * sectors;
    let words = sectors.div_ceil(64);
    let per = rings * words;
    if let Some(m) = masks {
        if m.len() != normals.len() * per {
            return Err(Error::parameter(
                "masks",
                format!(
                    "must hold {per} words per receiver for {} receivers, got {}",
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

    let rows: Vec<Row> = normals
        .par_iter()
        .enumerate()
        .map_init(
            || (vec![0.0; v + 1], vec![0.0; stride]),
            |(c, acc), (r, &n)| {
                c.fill(0.0);
                let mask = masks.map(|m| &m[r * per..(r + 1) * per]);
                let open = |s: usize| mask.is_none_or(|m| !occluded(m, words, sectors, s));
                let mut sky_cells = 0.0;
                let mut add = |c: &mut [f64], sample: &SectorSample, w: f64| {
                    if sample.is_ground() {
                        c[v] += w;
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
                            if open(s) {
                                add(c, sample, 1.0);
                            }
                        }
                    }
                    Sampling::Neighbours => {
                        for (o, w) in table.grid().neighbours(n) {
                            if w == 0.0 {
                                continue;
                            }
                            for (s, sample) in table.geometry().samples(o).iter().enumerate() {
                                if open(s) {
                                    add(c, sample, w);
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
                let ground_e: Vec<[f64; 3]> = ground_lum
                    .iter()
                    .map(|g| g.map(|x| scale * c[v] * x))
                    .collect();
                (sky_e, ground_e, sky_cells / nm as f64, c[v] / nm as f64)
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
    fn wrong_mask_length_is_refused() {
        let t = uniform_table(1.0, 0.0, 0.0);
        let err = face_light(&t, &[DVec3::Z], Some(&[0u64; 3]), Sampling::Own).unwrap_err();
        assert!(err.to_string().contains("masks"), "{err}");
    }
}
