//! Speed of the exact occlusion masks on a synthetic crown:
//! `cargo run --release -p polarplane-core --example occlusion_speed -- 3000`
use polarplane_core::geometry::DVec3;
use polarplane_core::occlusion::{occluded_count, MaskLayout, Occluders, OcclusionScene};
use std::time::Instant;

fn main() {
    let leaves: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3000);
    let mut seed = 0x9E3779B97F4A7C15u64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    // Leaves of 0.1 m in a crown of radius 1.5 m * (leaves/3000)^(1/3), centred at 3 m.
    let radius = 1.5 * (leaves as f64 / 3000.0).cbrt();
    let mut occ = Occluders::new();
    let mut pts = Vec::new();
    let mut nrms = Vec::new();
    while pts.len() < leaves {
        let c = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 2.0 * radius;
        if c.length() > radius {
            continue;
        }
        let c = c + DVec3::new(0.0, 0.0, 3.0);
        let n = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() * 0.8).normalize();
        let (t, b) = polarplane_core::geometry::tangent_frame(n);
        let (u, w) = (t * 0.05, b * 0.05);
        occ.push_polygon(
            &[c - u - w, c + u - w, c + u + w, c - u + w],
            pts.len() as u32,
        )
        .unwrap();
        pts.push(c);
        nrms.push(n);
    }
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
