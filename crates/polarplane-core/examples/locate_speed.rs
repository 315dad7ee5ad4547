//! Time per direction of `SkyDome::locate` called one direction after
//! another against `SkyDome::locate_into` (groups whose memory reads
//! overlap), on a level-5 dome, for random directions (a fifth of them below
//! the horizon) and for ring sweeps like a polar plane's; checks that both
//! give the same locations.
//!
//! `cargo run --release -p polarplane-core --example locate_speed`

use polarplane_core::dome::{DomeLocation, SkyDome};
use polarplane_core::geometry::DVec3;
use std::f64::consts::TAU;
use std::time::Instant;

fn main() {
    let dome = SkyDome::new(5).expect("level 5 exists");
    let mut state: u64 = 12345;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let on_circle = |z: f64, phi: f64| {
        let r = (1.0 - z * z).sqrt();
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    };
    let n = 1_000_000;
    let random: Vec<DVec3> = (0..n)
        .map(|_| {
            let z = 1.2 * uniform() - 0.2;
            on_circle(z, TAU * uniform())
        })
        .collect();
    // 64 sectors per ring, the rings rising and turning.
    let sweeps: Vec<DVec3> = (0..n)
        .map(|i| {
            let z = (i / 64) as f64 / (n / 64) as f64;
            on_circle(z, TAU * (i % 64) as f64 / 64.0 + 7.0 * z)
        })
        .collect();
    for (name, dirs) in [("random", &random), ("ring sweeps", &sweeps)] {
        let one: Vec<DomeLocation> = dirs.iter().map(|&d| dome.locate(d)).collect();
        let mut grouped = Vec::new();
        dome.locate_into(dirs, &mut grouped);
        assert!(one == grouped, "locate_into differs from locate");
        let (mut best_one, mut best_grouped) = (f64::MAX, f64::MAX);
        let mut out = Vec::with_capacity(dirs.len());
        for _ in 0..7 {
            let t = Instant::now();
            out.clear();
            out.extend(dirs.iter().map(|&d| dome.locate(d)));
            std::hint::black_box(&out);
            best_one = best_one.min(t.elapsed().as_secs_f64());
            let t = Instant::now();
            // In receiver-sized pieces, as the light stage calls it.
            for piece in dirs.chunks(780) {
                dome.locate_into(piece, &mut out);
                std::hint::black_box(&out);
            }
            best_grouped = best_grouped.min(t.elapsed().as_secs_f64());
        }
        let per = |s: f64| s / dirs.len() as f64 * 1e9;
        println!(
            "{name}: one by one {:.1} ns, grouped {:.1} ns per direction (best of 7)",
            per(best_one),
            per(best_grouped)
        );
    }
}
