//! The reference integrator's geometry: stratified cosine-weighted hemisphere
//! sampling over each receiver and the visibility of every sample direction.
//!
//! The core never sees a sky model: it returns the sample directions and
//! which of them reach the sky; Python evaluates the sky radiance `L` on the
//! visible ones. Because the samples are cosine-distributed, the illuminance
//! on the receiver is `E = ∫ L cos θ dω ≈ (π / S) Σ_visible L(ω_s)` and the
//! cosine-weighted visible fraction (the sky view factor) is the mean of the
//! mask.

use rand::Rng;
use rand_pcg::Pcg64;
use rayon::prelude::*;

use super::{check_len, normalise_all, PrimitiveKey, RayScene, RECEIVER_OFFSET};
use crate::error::{Error, Result};
use crate::geometry::{tangent_frame, DVec3};

/// The random stream of receiver `key` under `seed`: PCG64 with the seed and
/// the key in its state and the key as its stream, so each receiver's jitter
/// is the same whatever the thread count or the chunking of receivers.
pub fn receiver_rng(seed: u64, key: u64) -> Pcg64 {
    Pcg64::new(((seed as u128) << 64) | key as u128, key as u128)
}

/// The `n_theta × n_phi` stratified cosine-weighted directions of one
/// receiver, in its local frame (z along the normal), row-major in
/// (theta stratum, phi stratum).
///
/// Malley's method (Pharr, Jakob, Humphreys, PBRT 3rd ed. §13.6.3): a uniform
/// point of the unit disc lifted to the hemisphere is cosine distributed. The
/// disc is stratified in equal areas: `u1 = (i + ξ1) / n_theta` gives
/// `sin²θ = u1` (equal `cos`-weighted solid angle per band) and
/// `u2 = (j + ξ2) / n_phi` gives `φ = 2π u2`.
pub fn cosine_stratified(n_theta: usize, n_phi: usize, rng: &mut Pcg64) -> Vec<DVec3> {
    let mut out = Vec::with_capacity(n_theta * n_phi);
    for i in 0..n_theta {
        for j in 0..n_phi {
            let u1 = (i as f64 + rng.random::<f64>()) / n_theta as f64;
            let u2 = (j as f64 + rng.random::<f64>()) / n_phi as f64;
            let r = u1.sqrt();
            let phi = std::f64::consts::TAU * u2;
            out.push(DVec3::new(
                r * phi.cos(),
                r * phi.sin(),
                (1.0 - u1).max(0.0).sqrt(),
            ));
        }
    }
    out
}

/// Most samples (receivers × strata) one [`RayScene::hemisphere_visibility`]
/// call returns: 2^26, about 0.9 GB of directions and flags. Past it a call is
/// refused rather than left to abort the process allocating; pass the
/// receivers in chunks instead.
pub const MAX_SAMPLES: usize = 1 << 26;

/// The sampling of [`RayScene::hemisphere_visibility`]: `n_theta × n_phi`
/// strata (one sample each) jittered by the stream of `seed`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stratification {
    pub n_theta: usize,
    pub n_phi: usize,
    pub seed: u64,
}

/// What [`RayScene::hemisphere_visibility`] returns for `R` receivers of `S`
/// samples each, receiver-major.
#[derive(Debug, Clone, PartialEq)]
pub struct HemisphereSamples {
    /// World directions of the samples, `R × S` (unit, f32).
    pub directions: Vec<[f32; 3]>,
    /// Whether each sample reaches the sky, `R × S`.
    pub visible: Vec<bool>,
    pub samples_per_receiver: usize,
}

impl RayScene {
    /// For each receiver (point [m], normal), `n_theta × n_phi` stratified
    /// cosine-weighted directions over its front hemisphere, jittered by
    /// [`receiver_rng`]`(seed, keys[r])`, each cast against the whole scene
    /// (skipping `ignore[r]`) from the point moved by [`RECEIVER_OFFSET`]
    /// along the normal. At most [`MAX_SAMPLES`] samples in all.
    pub fn hemisphere_visibility(
        &self,
        points: &[DVec3],
        normals: &[DVec3],
        ignore: &[Option<PrimitiveKey>],
        keys: &[u64],
        sampling: Stratification,
    ) -> Result<HemisphereSamples> {
        let Stratification {
            n_theta,
            n_phi,
            seed,
        } = sampling;
        let r = points.len();
        check_len("normals", normals.len(), r)?;
        check_len("keys", keys.len(), r)?;
        if !ignore.is_empty() {
            check_len("ignore_id", ignore.len(), r)?;
        }
        for (name, v) in [("n_theta", n_theta), ("n_phi", n_phi)] {
            if !(1..=4096).contains(&v) {
                return Err(Error::parameter(
                    name,
                    format!("must lie in [1, 4096], got {v}"),
                ));
            }
        }
        let normals = normalise_all("normals", normals)?;
        super::check_finite_points("points", points)?;
        let s = n_theta * n_phi;
        let total = r.saturating_mul(s);
        if total > MAX_SAMPLES {
            return Err(Error::Limit {
                message: format!(
                    "hemisphere visibility: {r} receivers * {s} samples = {total} samples \
                     exceeds {MAX_SAMPLES}; pass the receivers in chunks"
                ),
            });
        }
        let mut directions = vec![[0f32; 3]; r * s];
        let mut visible = vec![false; r * s];
        directions
            .par_chunks_mut(s)
            .zip(visible.par_chunks_mut(s))
            .enumerate()
            .for_each(|(i, (dir_row, vis_row))| {
                let n = normals[i];
                let (t, b) = tangent_frame(n);
                let o = points[i] + n * RECEIVER_OFFSET;
                let ig = ignore.get(i).copied().flatten();
                let mut rng = receiver_rng(seed, keys[i]);
                let local = cosine_stratified(n_theta, n_phi, &mut rng);
                for ((dcell, vcell), l) in dir_row.iter_mut().zip(vis_row.iter_mut()).zip(local) {
                    let d = (t * l.x + b * l.y + n * l.z).normalize();
                    *dcell = [d.x as f32, d.y as f32, d.z as f32];
                    *vcell = !self.occluded_unit(o, d, 0.0, f64::INFINITY, ig);
                }
            });
        Ok(HemisphereSamples {
            directions,
            visible,
            samples_per_receiver: s,
        })
    }
}
