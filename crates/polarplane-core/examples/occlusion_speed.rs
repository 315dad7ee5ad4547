//! Speed of the exact occlusion masks on a synthetic crown:
//! `cargo run --release -p polarplane-core --example occlusion_speed -- 3000`
mod common;

use polarplane_core::occlusion::{occluded_count, MaskLayout, OcclusionScene};
use std::time::Instant;

fn main() {
    let leaves: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3000);
    let (occ, pts, nrms) = common::crown(leaves, (0.0, 0.8));
    let skip: Vec<u32> = (0..leaves as u32).collect();
    let layout = MaskLayout::new(32, 64).unwrap();
    let t0 = Instant::now();
    let scene = OcclusionScene::new(occ);
    let t_build = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let masks = scene.masks(&layout, &pts, &nrms, &skip).unwrap();
    let t_mask = t1.elapsed().as_secs_f64();
    let occluded: usize = masks.chunks(layout.mask_len()).map(occluded_count).sum();
    println!(
        "{leaves} leaves: build {:.4} s, masks {:.4} s, mean occluded fraction {:.3}, threads {}",
        t_build,
        t_mask,
        occluded as f64 / (leaves * 2048) as f64,
        rayon::current_num_threads()
    );
}
