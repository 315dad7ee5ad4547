use polarplane_core::dome::SkyDome;
use polarplane_core::geometry::DVec3;
use polarplane_core::orientation::*;
use polarplane_core::polar_plane::PolarPlane;
use std::time::Instant;
fn main() {
    let dome = SkyDome::new(5).unwrap();
    let n = 1_400_000;
    let dirs: Vec<DVec3> = (0..n).map(|i| { let a = i as f64 * 0.001; let z = (i as f64 / n as f64); DVec3::new(a.cos()*(1.0-z*z).sqrt(), a.sin()*(1.0-z*z).sqrt(), z) }).collect();
    for _ in 0..3 {
        let t = Instant::now();
        let mut s = 0u64;
        for d in &dirs { s += dome.locate(*d).triangle as u64; }
        println!("serial locate {:?} {}", t.elapsed(), s);
    }
    let plane = PolarPlane::new(32, 64).unwrap();
    let grid = OrientationGrid::new(9, 36).unwrap();
    for _ in 0..3 {
        let t = Instant::now();
        let g = OrientationGeometry::build(dome.clone(), plane.clone(), grid).unwrap();
        println!("geometry {:?} {}", t.elapsed(), g.memory_bytes());
    }
}
