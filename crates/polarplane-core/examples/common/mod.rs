//! The synthetic crown the speed examples share.
use polarplane_core::geometry::{tangent_frame, DVec3};
use polarplane_core::occlusion::Occluders;

/// A crown of `leaves` square leaves 0.1 m wide, uniform in a ball of radius
/// 1.5 m * (leaves / 3000)^(1/3) centred 3 m up, each facing a random normal
/// whose unnormalised z is uniform in `normal_z` (x and y in [-0.5, 0.5)):
/// the occluders, the leaf centres [m] and the unit normals. Deterministic
/// (xorshift64 from a fixed seed).
pub fn crown(leaves: usize, normal_z: (f64, f64)) -> (Occluders, Vec<DVec3>, Vec<DVec3>) {
    let mut seed = 0x9E3779B97F4A7C15u64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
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
        let n = DVec3::new(
            rnd() - 0.5,
            rnd() - 0.5,
            normal_z.0 + (normal_z.1 - normal_z.0) * rnd(),
        )
        .normalize();
        let (t, b) = tangent_frame(n);
        let (u, w) = (t * 0.05, b * 0.05);
        occ.push_polygon(
            &[c - u - w, c + u - w, c + u + w, c - u + w],
            pts.len() as u32,
        )
        .expect("a square leaf");
        pts.push(c);
        nrms.push(n);
    }
    (occ, pts, nrms)
}
