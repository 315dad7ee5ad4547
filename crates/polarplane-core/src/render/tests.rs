//! Renderer tests against hand-computed values: camera geometry, Lambertian
//! radiance `ρ E / π`, the sky table's convention, crisp sun shadows, and
//! determinism across thread counts.

use super::*;
use crate::raycast::{BvhLayout, SceneBuilder, TruncatedCone};
use std::f64::consts::PI;

fn cam(pos: DVec3, target: DVec3, up: DVec3, fov: f64, w: usize, h: usize) -> Camera {
    Camera::new(pos, target, up, fov, w, h).unwrap()
}

fn flat_sky(v: DVec3) -> SkyTable {
    SkyTable::new(4, 8, vec![v; 32]).unwrap()
}

fn lighting(leaves: usize, ground_vertices: usize) -> Lighting {
    Lighting {
        leaf_front: vec![DVec3::splat(1000.0); leaves],
        leaf_back: vec![DVec3::splat(100.0); leaves],
        leaf_normals: Vec::new(),
        ground_sky: vec![DVec3::splat(5000.0); ground_vertices],
        ambient: DVec3::splat(10000.0),
        sun_direction: DVec3::Z,
        sun_illuminance: DVec3::ZERO,
        sky: flat_sky(DVec3::splat(3000.0)),
        sun_disc: false,
        ground_plane: false,
    }
}

fn materials() -> Materials {
    Materials {
        leaf: Albedo::Uniform(DVec3::new(0.1, 0.2, 0.05)),
        bark: DVec3::new(0.3, 0.2, 0.1),
        ground: Albedo::Uniform(DVec3::splat(0.2)),
    }
}

fn sampling(spp: usize, jitter: bool) -> Sampling {
    Sampling {
        spp,
        seed: 7,
        jitter,
    }
}

fn no_ground() -> GroundMesh {
    GroundMesh {
        triangles: Vec::new(),
        vertex_count: 0,
    }
}

/// A square ground of half-width `a` on z = 0: 4 vertices, 2 triangles (ids 0, 1).
fn ground_square(b: &mut SceneBuilder, a: f64) -> GroundMesh {
    let v = [
        DVec3::new(-a, -a, 0.0),
        DVec3::new(a, -a, 0.0),
        DVec3::new(a, a, 0.0),
        DVec3::new(-a, a, 0.0),
    ];
    let tris = [[0u32, 1, 2], [0, 2, 3]];
    for (i, t) in tris.iter().enumerate() {
        b.add_triangle(
            [v[t[0] as usize], v[t[1] as usize], v[t[2] as usize]],
            PrimitiveKind::Ground,
            i as u32,
        )
        .unwrap();
    }
    GroundMesh {
        triangles: tris.to_vec(),
        vertex_count: 4,
    }
}

/// `count` small quads (0.1 m, slightly warped) at random over a 1 m square,
/// 1 to 2 m up, ids 0.., from the receiver stream `seed`.
fn random_leaves(b: &mut SceneBuilder, count: u32, seed: u64) {
    let mut rng = receiver_rng(seed, 0);
    for i in 0..count {
        let c = DVec3::new(
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
            1.0 + rng.random::<f64>(),
        );
        let q = [
            c,
            c + DVec3::new(0.1, 0.0, 0.02),
            c + DVec3::new(0.1, 0.1, 0.0),
            c + DVec3::new(0.0, 0.1, 0.03),
        ];
        b.add_polygon(&q, PrimitiveKind::Leaf, i, i as usize)
            .unwrap();
    }
}

fn angle(a: DVec3, b: DVec3) -> f64 {
    a.normalize().dot(b.normalize()).clamp(-1.0, 1.0).acos()
}

#[test]
fn centre_ray_hits_the_target_and_edges_make_half_the_fov() {
    let pos = DVec3::new(3.0, -4.0, 1.5);
    let target = DVec3::new(0.0, 0.0, 2.5);
    let c = cam(pos, target, DVec3::Z, 40.0, 640, 480);
    let f = (target - pos).normalize();
    assert!((c.direction(320.0, 240.0) - f).length() < 1e-12);
    // Top and bottom edges: fov / 2 from the centre ray.
    let half = 20f64.to_radians();
    assert!((angle(c.direction(320.0, 0.0), f) - half).abs() < 1e-12);
    assert!((angle(c.direction(320.0, 480.0), f) - half).abs() < 1e-12);
    // Left and right edges: atan(aspect tan(fov / 2)).
    let hx = (640.0 / 480.0 * half.tan()).atan();
    assert!((angle(c.direction(0.0, 240.0), f) - hx).abs() < 1e-12);
    // Up in the image is up in the world, right is right: the top ray rises,
    // and with the camera looking north-west-ish, right of centre is east of it.
    assert!(c.direction(320.0, 0.0).z > f.z);
    let right = c.direction(640.0, 240.0) - f;
    assert!(right.dot(f.cross(DVec3::Z)) > 0.0);
}

#[test]
fn camera_refuses_bad_input() {
    let p = DVec3::ZERO;
    assert!(Camera::new(p, p, DVec3::Z, 40.0, 10, 10).is_err());
    assert!(Camera::new(p, DVec3::Z, DVec3::Z, 40.0, 10, 10).is_err());
    assert!(Camera::new(p, DVec3::X, DVec3::Z, 0.0, 10, 10).is_err());
    assert!(Camera::new(p, DVec3::X, DVec3::Z, 40.0, 0, 10).is_err());
}

#[test]
fn sky_table_follows_its_grid_convention() {
    // Values linear in elevation (degrees), which bilinear interpolation keeps exact.
    let (ne, na) = (9, 12);
    let mut v = Vec::new();
    for i in 0..ne {
        for j in 0..na {
            let el = (i as f64 + 0.5) * 90.0 / ne as f64;
            let az = (j as f64 + 0.5) * 360.0 / na as f64;
            v.push(DVec3::new(el, az, 1.0));
        }
    }
    let t = SkyTable::new(ne, na, v).unwrap();
    let dir = |az: f64, el: f64| {
        let (a, e) = (az.to_radians(), el.to_radians());
        DVec3::new(a.sin() * e.cos(), a.cos() * e.cos(), e.sin())
    };
    for (az, el) in [(100.0, 33.0), (200.0, 60.0), (47.0, 12.0)] {
        let got = t.lookup(dir(az, el));
        assert!((got.x - el).abs() < 1e-9, "{got} at {az} {el}");
        assert!((got.y - az).abs() < 1e-9, "{got} at {az} {el}");
    }
    // East is azimuth 90: (1, 0, 0) at elevation 0 takes the first row.
    let e = t.lookup(DVec3::X);
    assert!((e.y - 90.0).abs() < 1e-9 && (e.x - 5.0).abs() < 1e-9);
    // Below the horizon: the horizon row; at the zenith: the last row.
    assert!((t.lookup(-DVec3::Z).x - 5.0).abs() < 1e-9);
    assert!((t.lookup(DVec3::Z).x - 85.0).abs() < 1e-9);
}

#[test]
fn sky_pixels_equal_the_table() {
    let scene = SceneBuilder::new().build(BvhLayout::Cwbvh);
    let mut l = lighting(0, 0);
    let (ne, na) = (6, 16);
    l.sky = SkyTable::new(
        ne,
        na,
        (0..ne * na)
            .map(|k| DVec3::new(k as f64, 2.0 * k as f64, 1.0))
            .collect(),
    )
    .unwrap();
    let c = cam(
        DVec3::ZERO,
        DVec3::new(1.0, 1.0, 1.0),
        DVec3::Z,
        60.0,
        32,
        24,
    );
    let img = render(
        &scene,
        &no_ground(),
        &l,
        &materials(),
        &c,
        sampling(1, false),
    )
    .unwrap();
    for i in 0..24 {
        for j in 0..32 {
            let want = l.sky.lookup(c.direction(j as f64 + 0.5, i as f64 + 0.5));
            let got = img.pixels[i * 32 + j];
            assert!((got[0] as f64 - want.x).abs() < 1e-4 * want.x.max(1.0));
            assert_eq!(img.kinds[i * 32 + j], PixelKind::Sky);
        }
    }
}

#[test]
fn a_leaf_seen_head_on_has_radiance_rho_e_over_pi() {
    let mut b = SceneBuilder::new();
    // A 2 m square leaf in the plane y = 0, front normal -y (towards the camera at y = -1).
    let q = [
        DVec3::new(-1.0, 0.0, -1.0),
        DVec3::new(1.0, 0.0, -1.0),
        DVec3::new(1.0, 0.0, 1.0),
        DVec3::new(-1.0, 0.0, 1.0),
    ];
    b.add_polygon(&q, PrimitiveKind::Leaf, 0, 0).unwrap();
    let scene = b.build(BvhLayout::Cwbvh);
    let tri = crate::raycast::Triangle::new(q[0], q[1], q[2]);
    assert!((tri.normal() - DVec3::new(0.0, -1.0, 0.0)).length() < 1e-12);
    let mut l = lighting(1, 0);
    l.leaf_front = vec![DVec3::new(20000.0, 30000.0, 10000.0)];
    l.leaf_back = vec![DVec3::new(1.0, 2.0, 3.0)];
    let m = materials();
    let rho = DVec3::new(0.1, 0.2, 0.05);
    for (y, e) in [(-1.0, l.leaf_front[0]), (1.0, l.leaf_back[0])] {
        let c = cam(DVec3::new(0.0, y, 0.0), DVec3::ZERO, DVec3::Z, 60.0, 16, 16);
        let img = render(&scene, &no_ground(), &l, &m, &c, sampling(4, true)).unwrap();
        let want = rho * e / PI;
        for (p, k) in img.pixels.iter().zip(&img.kinds) {
            assert_eq!(*k, PixelKind::Leaf);
            for ch in 0..3 {
                assert!((p[ch] as f64 - want[ch]).abs() <= 1e-6 * want[ch]);
            }
        }
    }
}

/// A square occluder of half-width 0.2 m at z = 1 over a ground of half-width
/// 3 m; a camera at z = 0.5 under it looks straight down. Returns the ground
/// x [m] of each image column along the centre row and the pixel luminance.
fn shadow_profile(sun: DVec3) -> Vec<(f64, f64, PixelKind)> {
    let mut b = SceneBuilder::new();
    let ground = ground_square(&mut b, 3.0);
    let a = 0.2;
    let occ = [
        DVec3::new(-a, -a, 1.0),
        DVec3::new(a, -a, 1.0),
        DVec3::new(a, a, 1.0),
        DVec3::new(-a, a, 1.0),
    ];
    b.add_polygon(&occ, PrimitiveKind::Leaf, 0, 0).unwrap();
    let scene = b.build(BvhLayout::Cwbvh);
    let mut l = lighting(1, 4);
    l.sun_direction = sun;
    l.sun_illuminance = DVec3::splat(80000.0);
    let n = 201;
    let c = cam(
        DVec3::new(0.0, 0.0, 0.5),
        DVec3::ZERO,
        DVec3::Y,
        120.0,
        n,
        n,
    );
    let img = render(&scene, &ground, &l, &materials(), &c, sampling(1, false)).unwrap();
    let row = n / 2;
    (0..n)
        .map(|j| {
            let d = c.direction(j as f64 + 0.5, row as f64 + 0.5);
            let x = d.x * (0.5 / -d.z);
            let p = img.pixels[row * n + j];
            (x, p[1] as f64, img.kinds[row * n + j])
        })
        .collect()
}

#[test]
fn the_shadow_lies_exactly_under_the_occluder_for_an_overhead_sun() {
    let lit = 0.2 * (5000.0 + 80000.0) / PI;
    let dark = 0.2 * 5000.0 / PI;
    for (x, y, k) in shadow_profile(DVec3::Z) {
        assert_eq!(k, PixelKind::Ground);
        if x.abs() < 0.19 {
            assert!((y - dark).abs() < 1e-3 * dark, "x = {x}: {y}");
        } else if x.abs() > 0.21 {
            assert!((y - lit).abs() < 1e-3 * lit, "x = {x}: {y}");
        }
    }
}

#[test]
fn a_low_sun_moves_the_shadow_away_from_the_sun() {
    // Sun in the east at 60 deg elevation: the shadow's centre moves west by
    // h / tan(60 deg) = 0.577 m, and the ground is lit at sin(60 deg).
    let el = 60f64.to_radians();
    let sun = DVec3::new(el.cos(), 0.0, el.sin());
    let shift = 1.0 / el.tan();
    let lit = 0.2 * (5000.0 + 80000.0 * el.sin()) / PI;
    let dark = 0.2 * 5000.0 / PI;
    let mut seen_dark = 0;
    for (x, y, _) in shadow_profile(sun) {
        let u = x + shift;
        if u.abs() < 0.19 {
            assert!((y - dark).abs() < 1e-3 * dark, "x = {x}: {y}");
            seen_dark += 1;
        } else if u.abs() > 0.21 {
            assert!((y - lit).abs() < 1e-3 * lit, "x = {x}: {y}");
        }
    }
    assert!(seen_dark > 10);
}

#[test]
fn a_branch_is_lit_by_ambient_view_factor_and_the_sun() {
    // A vertical cylinder seen from the east; the sun in the east at 30 deg.
    let mut b = SceneBuilder::new();
    let cone = TruncatedCone {
        base: DVec3::new(0.0, 0.0, -2.0),
        axis: DVec3::Z,
        length: 4.0,
        base_radius: 0.5,
        top_radius: 0.5,
        caps: false,
    };
    b.add_cone(cone, PrimitiveKind::Branch, 0).unwrap();
    let scene = b.build(BvhLayout::Cwbvh);
    let el = 30f64.to_radians();
    let mut l = lighting(0, 0);
    l.sun_direction = DVec3::new(el.cos(), 0.0, el.sin());
    l.sun_illuminance = DVec3::splat(60000.0);
    let c = cam(DVec3::new(5.0, 0.0, 0.0), DVec3::ZERO, DVec3::Z, 1.0, 3, 3);
    // The centre pixel sees normal (1, 0, 0): view factor 1/2, cos = cos(30 deg).
    let e = 10000.0 * 0.5 + 60000.0 * el.cos();
    let want = 0.2 * e / PI;
    let got = centre_branch_radiance(&scene, &l, &c);
    assert!((got - want).abs() < 1e-3 * want, "{got} vs {want}");
}

/// The green radiance of the centre pixel of a 3 x 3 frame of `scene` (no
/// ground mesh, one sample at each pixel's centre), which must see a branch.
fn centre_branch_radiance(scene: &RayScene, l: &Lighting, c: &Camera) -> f64 {
    let img = render(scene, &no_ground(), l, &materials(), c, sampling(1, false)).unwrap();
    assert_eq!(img.kinds[4], PixelKind::Branch);
    img.pixels[4][1] as f64
}

#[test]
fn a_branch_over_open_ground_also_sees_the_light_the_ground_reflects() {
    // An unobstructed plane of normal n over an open Lambertian ground of
    // albedo a lit by E_g (sky E_amb on the horizontal plus the sun) sees the
    // ground's radiance a E_g / pi over the view factor (1 - n_z) / 2: a side
    // of a vertical trunk gets a E_g / 2 from below, the underside of a
    // horizontal branch a E_g (and no sky).
    let el = 30f64.to_radians();
    let (e_amb, e_sun, a) = (10000.0, 60000.0, 0.2);
    let e_g = e_amb + e_sun * el.sin();
    let sun = DVec3::new(el.cos(), 0.0, el.sin());
    // The centre pixel's radiance of an open cylinder of `radius` along `axis`
    // from `base`, 4 m long, seen from `eye` looking at `look`.
    let shade = |base: DVec3, axis: DVec3, radius: f64, eye: DVec3, look: DVec3, up: DVec3| {
        let mut b = SceneBuilder::new();
        let cone = TruncatedCone {
            base,
            axis,
            length: 4.0,
            base_radius: radius,
            top_radius: radius,
            caps: false,
        };
        b.add_cone(cone, PrimitiveKind::Branch, 0).unwrap();
        let scene = b.build(BvhLayout::Cwbvh);
        let mut l = lighting(0, 0);
        l.sun_direction = sun;
        l.sun_illuminance = DVec3::splat(e_sun);
        l.ground_plane = true;
        centre_branch_radiance(&scene, &l, &cam(eye, look, up, 1.0, 3, 3))
    };
    // A vertical trunk seen from the east, its face towards the sun.
    let (z0, mid) = (DVec3::new(0.0, 0.0, 0.5), DVec3::new(0.0, 0.0, 2.5));
    let side = shade(z0, DVec3::Z, 0.5, DVec3::new(5.0, 0.0, 2.5), mid, DVec3::Z);
    let want = 0.2 * (e_amb * 0.5 + a * e_g * 0.5 + e_sun * el.cos()) / PI;
    assert!((side - want).abs() < 1e-3 * want, "{side} vs {want}");
    // A horizontal branch along y seen from straight below: n = -z, no sky, no sun.
    let (y0, above) = (DVec3::new(0.0, -2.0, 3.0), DVec3::new(0.0, 0.0, 3.0));
    let under = shade(
        y0,
        DVec3::Y,
        0.2,
        DVec3::new(0.0, 0.0, 1.0),
        above,
        DVec3::Y,
    );
    let want = 0.2 * a * e_g / PI;
    assert!((under - want).abs() < 1e-3 * want, "{under} vs {want}");
}

#[test]
fn render_hours_equals_one_render_per_hour() {
    let mut b = SceneBuilder::new();
    let ground = ground_square(&mut b, 3.0);
    random_leaves(&mut b, 100, 5);
    let scene = b.build(BvhLayout::Cwbvh);
    // Three hours: low sun in the east, high sun, no sun; different skies and leaves.
    let hours: Vec<Lighting> = [
        (0.8, 0.0, 0.3, 20000.0),
        (0.1, -0.3, 0.9, 80000.0),
        (0.0, 0.0, -1.0, 0.0),
    ]
    .iter()
    .enumerate()
    .map(|(k, &(x, y, z, e))| {
        let mut l = lighting(100, 4);
        l.sun_direction = DVec3::new(x, y, z);
        l.sun_illuminance = DVec3::splat(e);
        l.sky = flat_sky(DVec3::splat(1000.0 * (k + 1) as f64));
        l.leaf_front = (0..100)
            .map(|i| DVec3::splat(100.0 * (i + k) as f64))
            .collect();
        l.ground_plane = true;
        l.sun_disc = true;
        l
    })
    .collect();
    let c = cam(
        DVec3::new(4.0, -3.0, 2.0),
        DVec3::new(0.0, 0.0, 1.0),
        DVec3::Z,
        60.0,
        48,
        36,
    );
    let all = render_hours(&scene, &ground, &hours, &materials(), &c, sampling(4, true)).unwrap();
    assert_eq!(all.len(), 3);
    for (k, l) in hours.iter().enumerate() {
        let one = render(&scene, &ground, l, &materials(), &c, sampling(4, true)).unwrap();
        assert_eq!(all[k], one, "hour {k}");
    }
    assert_ne!(all[0].pixels, all[1].pixels);
    // A bad hour is refused with its field's name.
    let mut bad = hours.clone();
    bad[1].leaf_back.pop();
    let err = render_hours(&scene, &ground, &bad, &materials(), &c, sampling(1, false));
    assert!(format!("{}", err.unwrap_err()).contains("leaf_back"));
}

#[test]
fn the_image_does_not_depend_on_the_thread_count() {
    let mut b = SceneBuilder::new();
    let ground = ground_square(&mut b, 3.0);
    random_leaves(&mut b, 200, 3);
    let scene = b.build(BvhLayout::Cwbvh);
    let mut l = lighting(200, 4);
    l.sun_direction = DVec3::new(0.3, 0.2, 0.9);
    l.sun_illuminance = DVec3::splat(50000.0);
    let c = cam(
        DVec3::new(4.0, -3.0, 2.0),
        DVec3::new(0.0, 0.0, 1.0),
        DVec3::Z,
        50.0,
        64,
        48,
    );
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render(&scene, &ground, &l, &materials(), &c, sampling(5, true)).unwrap())
    };
    let one = run(1);
    assert_eq!(one, run(3));
    // A different seed changes the jitter, and so some pixels.
    let other = render(
        &scene,
        &ground,
        &l,
        &materials(),
        &c,
        Sampling {
            seed: 8,
            ..sampling(5, true)
        },
    )
    .unwrap();
    assert_ne!(one.pixels, other.pixels);
}

#[test]
fn samples_are_stratified() {
    for spp in [1, 4, 9, 5, 7] {
        let mut rng = receiver_rng(1, 2);
        let mut out = Vec::new();
        pixel_samples(sampling(spp, true), &mut rng, &mut out);
        assert_eq!(out.len(), spp);
        let n = (spp as f64).sqrt().round() as usize;
        let cells = if n * n == spp { n } else { spp };
        // Each row and each column of the stratification holds spp / cells samples.
        for axis in 0..2 {
            let mut count = vec![0; cells];
            for s in &out {
                let v = if axis == 0 { s.0 } else { s.1 };
                assert!((0.0..1.0).contains(&v));
                count[(v * cells as f64) as usize] += 1;
            }
            assert!(count.iter().all(|&c| c == spp / cells), "{spp}: {count:?}");
        }
    }
}

#[test]
fn bad_lighting_is_refused() {
    let scene = SceneBuilder::new().build(BvhLayout::Cwbvh);
    let c = cam(DVec3::ZERO, DVec3::X, DVec3::Z, 60.0, 4, 4);
    let mut l = lighting(2, 0);
    l.leaf_back.pop();
    assert!(render(
        &scene,
        &no_ground(),
        &l,
        &materials(),
        &c,
        sampling(1, false)
    )
    .is_err());
    let l = lighting(0, 0);
    assert!(render(
        &scene,
        &no_ground(),
        &l,
        &materials(),
        &c,
        sampling(0, false)
    )
    .is_err());
    let bad = GroundMesh {
        triangles: vec![[0, 1, 9]],
        vertex_count: 3,
    };
    let l = lighting(0, 3);
    assert!(render(&scene, &bad, &l, &materials(), &c, sampling(1, false)).is_err());
}

#[test]
fn normals_and_the_sun_of_any_finite_non_zero_length_are_their_directions() {
    // 1e-200 squared underflows and 1e200 squared overflows: both are still
    // directions, as their unit vectors.
    let mut unit = lighting(2, 0);
    unit.leaf_normals = vec![DVec3::new(0.0, 0.6, 0.8), -DVec3::Z];
    unit.sun_direction = DVec3::new(0.3, 0.0, 0.4);
    let want = prepare(&unit, &no_ground(), &materials()).unwrap();
    for scale in [1e-200, 1e200] {
        let mut l = unit.clone();
        l.leaf_normals = unit.leaf_normals.iter().map(|&n| n * scale).collect();
        l.sun_direction = unit.sun_direction * scale;
        let got = prepare(&l, &no_ground(), &materials()).unwrap();
        assert!(
            (got.sun_direction - want.sun_direction).length() < 1e-15,
            "{scale}"
        );
        for (a, b) in got.leaf_normals.iter().zip(&want.leaf_normals) {
            assert!((*a - *b).length() < 1e-15, "{scale}");
        }
    }
    let mut bad = unit.clone();
    bad.leaf_normals[1] = DVec3::ZERO;
    let e = prepare(&bad, &no_ground(), &materials())
        .unwrap_err()
        .to_string();
    assert!(e.contains("leaf_normals") && e.contains("entry 1"), "{e}");
    bad = unit;
    bad.sun_direction = DVec3::new(f64::INFINITY, 0.0, 1.0);
    let e = prepare(&bad, &no_ground(), &materials())
        .unwrap_err()
        .to_string();
    assert!(e.contains("sun_direction"), "{e}");
}
