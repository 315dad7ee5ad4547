//! Speed of the sky dome, the orientation table and the light stage on a
//! synthetic crown (the stages `illuminate` times as "table" and "light"):
//! `cargo run --release -p polarplane-core --example table_speed -- 3000 [repeats [stage]]`
//!
//! The sky is a smooth synthetic one (the cost does not depend on its values).
mod common;

use polarplane_core::dome::SkyDome;
use polarplane_core::illumination::{face_light, LightOptions};
use polarplane_core::occlusion::{MaskLayout, OcclusionScene};
use polarplane_core::orientation::{HourlySky, OrientationGrid, OrientationTable};
use polarplane_core::polar_plane::PolarPlane;
use std::time::Instant;

/// CPU time of all the process's threads so far [s] (Linux: the first field
/// of each thread's schedstat, in ns); 0 where there is none.
fn cpu_seconds() -> f64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0.0;
    };
    tasks
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .sum::<f64>()
        * 1e-9
}

/// The fastest of `repeats` runs of `f`: wall-clock and CPU seconds.
fn best<T>(repeats: usize, mut f: impl FnMut() -> T) -> ((f64, f64), T) {
    let mut out = None;
    let (mut wall, mut cpu) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..repeats {
        let (t0, c0) = (Instant::now(), cpu_seconds());
        let r = f();
        wall = wall.min(t0.elapsed().as_secs_f64());
        cpu = cpu.min(cpu_seconds() - c0);
        out = Some(r);
    }
    ((wall, cpu), out.expect("at least one run"))
}

fn main() {
    let mut args = std::env::args().skip(1);
    let leaves: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(3000);
    let repeats: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(10);
    // Repeats of one stage only, for a profiler: "dome", "table" or "light".
    let only = args.next();
    let runs = |stage: &str| match &only {
        Some(o) if o != stage => 1,
        _ => repeats,
    };
    let (occ, pts, nrms) = common::crown(leaves, (-0.3, 0.7));
    let skip: Vec<u32> = (0..leaves as u32).collect();
    let layout = MaskLayout::new(32, 64).unwrap();
    let masks = OcclusionScene::new(occ)
        .masks(&layout, &pts, &nrms, &skip)
        .unwrap();

    let (t_dome, dome) = best(runs("dome"), || SkyDome::new(5).unwrap());
    let hours = 14;
    let v = dome.vertices().len();
    let xyz: Vec<[f64; 3]> = (0..hours)
        .flat_map(|h| {
            dome.vertices()
                .iter()
                .map(move |p| [1.0 + p.z + 0.1 * h as f64, 2.0 + p.x, 3.0 - p.y])
        })
        .collect();
    let ground = vec![[1e4; 3]; hours];
    assert_eq!(xyz.len(), hours * v);
    let (t_table, table) = best(runs("table"), || {
        let dome = SkyDome::new(5).unwrap();
        let sky = HourlySky::new(&dome, xyz.clone(), ground.clone(), 0.2).unwrap();
        OrientationTable::build(
            dome,
            PolarPlane::new(32, 64).unwrap(),
            OrientationGrid::new(9, 36).unwrap(),
            sky,
        )
        .unwrap()
    });
    let (t_light, light) = best(runs("light"), || {
        face_light(&table, &nrms, Some(&masks), LightOptions::default()).unwrap()
    });
    let mean_view = light.sky_view.iter().sum::<f64>() / leaves as f64;
    println!(
        "{leaves} leaves, {hours} hours, 32 x 64, threads {}, best wall / CPU [s]: dome(5) {:.4} / {:.4}, table (dome included) {:.4} / {:.4}, light {:.4} / {:.4} (mean sky view {mean_view:.4})",
        rayon::current_num_threads(),
        t_dome.0,
        t_dome.1,
        t_table.0,
        t_table.1,
        t_light.0,
        t_light.1,
    );
}
