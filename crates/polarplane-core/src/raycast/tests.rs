//! Scene-level tests: BVH traversal against brute force, analytic form
//! factors against the stratified integrator, determinism.

use super::hemisphere::{receiver_rng, Stratification};

fn st(n_theta: usize, n_phi: usize, seed: u64) -> Stratification {
    Stratification {
        n_theta,
        n_phi,
        seed,
    }
}
use super::*;
use rand::Rng;

fn leaf(key: u32) -> Option<PrimitiveKey> {
    Some(PrimitiveKey {
        kind: PrimitiveKind::Leaf,
        id: key,
    })
}

/// A square of half-width `a` at height `h`, centred above the origin, as a quad.
fn square(a: f64, h: f64) -> [DVec3; 4] {
    [
        DVec3::new(-a, -a, h),
        DVec3::new(a, -a, h),
        DVec3::new(a, a, h),
        DVec3::new(-a, a, h),
    ]
}

/// Analytic form factor from a differential area at the origin (normal +z) to
/// a coaxial parallel square of half-width `a` at height `h`: four corner
/// rectangles, each (Howell's catalogue, configuration B-3)
/// `F = 1/(2π) [X/√(1+X²) atan(Y/√(1+X²)) + Y/√(1+Y²) atan(X/√(1+Y²))]`, X = Y = a/h.
fn coaxial_square_form_factor(a: f64, h: f64) -> f64 {
    let x = a / h;
    let s = (1.0 + x * x).sqrt();
    4.0 / std::f64::consts::PI * (x / s) * (x / s).atan()
}

fn random_leaves(n: usize, seed: u64) -> SceneBuilder {
    let mut rng = receiver_rng(seed, 0);
    let mut b = SceneBuilder::new();
    for i in 0..n {
        let c = DVec3::new(
            rng.random::<f64>() * 2.0 - 1.0,
            rng.random::<f64>() * 2.0 - 1.0,
            rng.random::<f64>() * 2.0,
        );
        let n = DVec3::new(
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
        )
        .normalize();
        let (t, bb) = tangent_frame(n);
        let q = [
            c - t * 0.05 - bb * 0.05,
            c + t * 0.05 - bb * 0.05,
            c + t * 0.05 + bb * 0.05,
            c - t * 0.05 + bb * 0.05,
        ];
        b.add_polygon(&q, PrimitiveKind::Leaf, i as u32, i).unwrap();
    }
    for i in 0..20 {
        let f = i as f64;
        b.add_cone(
            TruncatedCone {
                base: DVec3::new((f * 0.9).sin() * 0.5, (f * 1.3).cos() * 0.5, f * 0.1),
                axis: DVec3::new((f * 0.4).cos(), (f * 0.7).sin(), 1.0),
                length: 0.4,
                base_radius: 0.04,
                top_radius: if i % 3 == 0 { 0.0 } else { 0.02 },
                caps: i % 2 == 0,
            },
            PrimitiveKind::Branch,
            i,
        )
        .unwrap();
    }
    b
}

/// Brute force over every primitive: the reference for the BVH traversal.
fn brute_closest(scene: &RayScene, o: DVec3, d: DVec3, ignore: Option<PrimitiveKey>) -> f64 {
    scene
        .prims
        .iter()
        .filter_map(|p| RayScene::intersect_prim(p, o, d, 0.0, f64::INFINITY, ignore))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn bvh_layouts_agree_with_brute_force() {
    let cw = random_leaves(400, 1).build(BvhLayout::Cwbvh);
    let b2 = random_leaves(400, 1).build(BvhLayout::Bvh2);
    assert_eq!(cw.len(), 820);
    let mut rng = receiver_rng(9, 9);
    let mut hits = 0;
    for k in 0..3000 {
        let o = DVec3::new(
            rng.random::<f64>() * 4.0 - 2.0,
            rng.random::<f64>() * 4.0 - 2.0,
            rng.random::<f64>() * 3.0 - 0.5,
        );
        let d = DVec3::new(
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
        )
        .normalize();
        let ig = if k % 2 == 0 { leaf(k % 400) } else { None };
        let want = brute_closest(&cw, o, d, ig);
        for scene in [&cw, &b2] {
            let h = scene.closest_hit_unit(o, d, 0.0, f64::INFINITY, ig);
            assert_eq!(h.map_or(f64::INFINITY, |h| h.t), want);
            assert_eq!(
                scene.occluded_unit(o, d, 0.0, f64::INFINITY, ig),
                want.is_finite()
            );
            // A t_max just short of the hit hides it; just beyond finds it.
            if want.is_finite() {
                assert!(!scene.occluded_unit(o, d, 0.0, want * (1.0 - 1e-9), ig));
                assert!(scene.occluded_unit(o, d, 0.0, want * (1.0 + 1e-9), ig));
                if let Some(ig) = ig {
                    assert_ne!(h.unwrap().key, ig);
                }
            }
        }
        hits += want.is_finite() as usize;
    }
    assert!(hits > 150, "{hits}");
}

#[test]
fn closest_hit_reports_kind_id_point_normal() {
    let mut b = SceneBuilder::new();
    b.add_polygon(&square(1.0, 2.0), PrimitiveKind::Leaf, 7, 0)
        .unwrap();
    b.add_triangle(
        [
            DVec3::new(-5.0, -5.0, 0.0),
            DVec3::new(5.0, -5.0, 0.0),
            DVec3::new(0.0, 5.0, 0.0),
        ],
        PrimitiveKind::Ground,
        3,
    )
    .unwrap();
    b.add_cone(
        TruncatedCone {
            base: DVec3::new(3.0, 0.0, 0.0),
            axis: DVec3::Z * 2.0,
            length: 1.0,
            base_radius: 0.2,
            top_radius: 0.1,
            caps: true,
        },
        PrimitiveKind::Branch,
        11,
    )
    .unwrap();
    let s = b.build(BvhLayout::Cwbvh);
    // Down from z = 5 through (0.5, 0.25): the leaf at t = 3, then the ground.
    let o = DVec3::new(0.5, 0.25, 5.0);
    let h = s
        .closest_hit_unit(o, -DVec3::Z, 0.0, f64::INFINITY, None)
        .unwrap();
    assert_eq!((h.t, h.key, h.is_cone), (3.0, leaf(7).unwrap(), false));
    assert!((h.point - DVec3::new(0.5, 0.25, 2.0)).length() < 1e-14);
    assert!(
        (h.normal - DVec3::Z).length() < 1e-14,
        "front normal by vertex order"
    );
    let h = s
        .closest_hit_unit(o, -DVec3::Z, 0.0, f64::INFINITY, leaf(7))
        .unwrap();
    assert_eq!(h.key.kind, PrimitiveKind::Ground);
    assert_eq!((h.t, h.key.id, h.source), (5.0, 3, 2));
    // Sideways into the branch at height 0.5 (r = 0.15): t = 3 - 0.15 from x = 0.
    let h = s
        .closest_hit_unit(
            DVec3::new(0.0, 0.0, 0.5),
            DVec3::X,
            0.0,
            f64::INFINITY,
            None,
        )
        .unwrap();
    assert_eq!(
        (h.key.kind, h.key.id, h.is_cone, h.source),
        (PrimitiveKind::Branch, 11, true, 0)
    );
    assert!((h.t - 2.85).abs() < 1e-12 && (h.uv[0] - 0.5).abs() < 1e-12);
    // Azimuth fraction: the hit is at -x of the axis; tangent_frame(+z) has t = +x.
    assert!((h.uv[1] - 0.5).abs() < 1e-12);
}

#[test]
fn cosine_weighted_visible_fraction_under_a_square_is_one_minus_form_factor() {
    assert!((coaxial_square_form_factor(1.0, 1.0) - 0.5541264).abs() < 1e-7);
    for (a, h) in [(1.0, 1.0), (0.5, 2.0), (3.0, 0.7)] {
        let mut b = SceneBuilder::new();
        b.add_polygon(&square(a, h), PrimitiveKind::Leaf, 1, 0)
            .unwrap();
        let s = b.build(BvhLayout::Cwbvh);
        // 16 receivers at the same point with different keys: the spread of
        // their estimates is the estimator's own noise.
        let r = 16;
        let res = s
            .hemisphere_visibility(
                &vec![DVec3::ZERO; r],
                &vec![DVec3::Z; r],
                &[],
                &(0..r as u64).collect::<Vec<_>>(),
                st(32, 64, 5),
            )
            .unwrap();
        let f = coaxial_square_form_factor(a, h);
        let mut mean = 0.0;
        for row in res.visible.chunks(res.samples_per_receiver) {
            let v = row.iter().filter(|&&x| x).count() as f64 / row.len() as f64;
            assert!(
                (v - (1.0 - f)).abs() < 1.2e-2,
                "a={a} h={h}: {v} vs {}",
                1.0 - f
            );
            mean += v / r as f64;
        }
        assert!(
            (mean - (1.0 - f)).abs() < 1e-3,
            "a={a} h={h}: {mean} vs {}",
            1.0 - f
        );
    }
}

#[test]
fn receiver_beside_a_long_vertical_wall() {
    // A wall x = d, height H from the receiver's plane, 2 km long: the 2D form
    // factor of a strip to a perpendicular strip, F = (1 - d/√(d² + H²)) / 2.
    let (d, h, l) = (1.0, 2.0, 1000.0);
    let mut b = SceneBuilder::new();
    b.add_polygon(
        &[
            DVec3::new(d, -l, 0.0),
            DVec3::new(d, l, 0.0),
            DVec3::new(d, l, h),
            DVec3::new(d, -l, h),
        ],
        PrimitiveKind::Ground,
        0,
        0,
    )
    .unwrap();
    let s = b.build(BvhLayout::Cwbvh);
    let r = 8;
    let res = s
        .hemisphere_visibility(
            &vec![DVec3::ZERO; r],
            &vec![DVec3::Z; r],
            &[],
            &(0..r as u64).collect::<Vec<_>>(),
            st(32, 64, 1),
        )
        .unwrap();
    let v = res.visible.iter().filter(|&&x| x).count() as f64 / res.visible.len() as f64;
    let f = 0.5 * (1.0 - d / (d * d + h * h).sqrt());
    assert!((v - (1.0 - f)).abs() < 1.5e-3, "{v} vs {}", 1.0 - f);
}

#[test]
fn vertical_receiver_above_ground_sees_half_sky() {
    let mut b = SceneBuilder::new();
    let g = 1e4;
    b.add_polygon(
        &[
            DVec3::new(-g, -g, 0.0),
            DVec3::new(g, -g, 0.0),
            DVec3::new(g, g, 0.0),
            DVec3::new(-g, g, 0.0),
        ],
        PrimitiveKind::Ground,
        0,
        0,
    )
    .unwrap();
    let s = b.build(BvhLayout::Bvh2);
    let res = s
        .hemisphere_visibility(
            &[DVec3::new(0.0, 0.0, 1.0)],
            &[DVec3::new(1.0, 1.0, 0.0)],
            &[],
            &[0],
            st(64, 64, 3),
        )
        .unwrap();
    let v = res.visible.iter().filter(|&&x| x).count() as f64 / res.visible.len() as f64;
    assert!((v - 0.5).abs() < 2e-3, "{v}");
    // Every sample is in the receiver's front hemisphere and unit.
    let n = DVec3::new(1.0, 1.0, 0.0).normalize();
    for d in &res.directions {
        let d = DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64);
        assert!(d.dot(n) >= -1e-7 && (d.length() - 1.0).abs() < 1e-6);
    }
}

#[test]
fn sampling_is_cosine_distributed_and_stratified() {
    // E[cos θ] = 2/3 and E[cos² θ] = 1/2 for the density cos θ / π.
    let mut rng = receiver_rng(1, 2);
    let d = hemisphere::cosine_stratified(16, 32, &mut rng);
    let m1 = d.iter().map(|v| v.z).sum::<f64>() / d.len() as f64;
    let m2 = d.iter().map(|v| v.z * v.z).sum::<f64>() / d.len() as f64;
    assert!(
        (m1 - 2.0 / 3.0).abs() < 5e-3 && (m2 - 0.5).abs() < 5e-3,
        "{m1} {m2}"
    );
    // One sample per stratum: sin²θ in band i, φ in sector j.
    for (k, v) in d.iter().enumerate() {
        let (i, j) = (k / 32, k % 32);
        let s2 = 1.0 - v.z * v.z;
        assert!(s2 >= i as f64 / 16.0 - 1e-12 && s2 <= (i + 1) as f64 / 16.0 + 1e-12);
        let phi = v.y.atan2(v.x).rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU;
        assert!(phi >= j as f64 / 32.0 - 1e-12 && phi <= (j + 1) as f64 / 32.0 + 1e-12);
    }
}

#[test]
fn results_do_not_depend_on_thread_count_or_chunking() {
    let s = random_leaves(300, 4).build(BvhLayout::Cwbvh);
    let pts: Vec<DVec3> = (0..40)
        .map(|i| DVec3::new(0.02 * i as f64 - 0.4, 0.1, 0.5))
        .collect();
    let nrm: Vec<DVec3> = (0..40)
        .map(|i| DVec3::new(0.1, -0.2, 1.0 + i as f64 * 0.01))
        .collect();
    let keys: Vec<u64> = (0..40).collect();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                s.hemisphere_visibility(&pts, &nrm, &[], &keys, st(8, 16, 42))
                    .unwrap()
            })
    };
    let one = run(1);
    assert_eq!(one, run(3));
    let tail = s
        .hemisphere_visibility(&pts[25..], &nrm[25..], &[], &keys[25..], st(8, 16, 42))
        .unwrap();
    assert_eq!(tail.visible[..], one.visible[25 * 128..]);
    assert_eq!(tail.directions[..], one.directions[25 * 128..]);
    // Another seed gives other jitter.
    let other = s
        .hemisphere_visibility(&pts, &nrm, &[], &keys, st(8, 16, 43))
        .unwrap();
    assert_ne!(other.directions, one.directions);
}

#[test]
fn own_leaf_is_skipped_and_sun_shadows_fall_below() {
    let mut b = SceneBuilder::new();
    b.add_polygon(&square(0.05, 1.0), PrimitiveKind::Leaf, 0, 0)
        .unwrap();
    b.add_polygon(&square(0.05, 2.0), PrimitiveKind::Leaf, 1, 1)
        .unwrap();
    let s = b.build(BvhLayout::Cwbvh);
    let pts = [
        DVec3::new(0.0, 0.0, 1.0),
        DVec3::new(0.0, 0.0, 2.0),
        DVec3::new(0.2, 0.0, 1.0),
    ];
    let nrm = [DVec3::Z, -DVec3::Z, DVec3::Z];
    let ig = [leaf(0), leaf(1), None];
    // Leaf 0's centre is shaded by leaf 1 from overhead; leaf 1 is lit; the point aside is lit.
    let vis = s.sun_visibility(&pts, &nrm, DVec3::Z, &ig).unwrap();
    assert_eq!(vis, vec![false, true, true]);
    // A low sun: nobody shades anybody.
    let vis = s
        .sun_visibility(&pts, &nrm, DVec3::new(1.0, 0.0, 0.3), &ig)
        .unwrap();
    assert_eq!(vis, vec![true, true, true]);
    // Directions and normals of any finite non-zero length are their unit
    // vectors (1e-200 squared underflows and 1e200 squared overflows).
    for scale in [1e-200, 1e200] {
        let scaled: Vec<DVec3> = nrm.iter().map(|&n| n * scale).collect();
        let vis = s
            .sun_visibility(&pts, &scaled, DVec3::Z * scale, &ig)
            .unwrap();
        assert_eq!(vis, vec![false, true, true], "{scale}");
    }
    for bad in [DVec3::ZERO, DVec3::new(f64::NAN, 0.0, 1.0)] {
        let e = s
            .sun_visibility(&pts, &nrm, bad, &ig)
            .unwrap_err()
            .to_string();
        assert!(e.contains("finite non-zero"), "{e}");
    }
    // Without skipping its own leaf, a ray from the centre of leaf 0 along the
    // plane-offset side still escapes: the offset puts it above the leaf.
    let vis = s
        .sun_visibility(&pts[1..2], &[DVec3::Z], DVec3::Z, &[])
        .unwrap();
    assert_eq!(vis, vec![true]);
    // Leaf 1 (normal down) looking down through its own hemisphere sees leaf 0:
    // F = coaxial square a = 0.05 at h = 1.
    let res = s
        .hemisphere_visibility(&pts[1..2], &[-DVec3::Z], &ig[1..2], &[0], st(64, 64, 0))
        .unwrap();
    let v = res.visible.iter().filter(|&&x| x).count() as f64 / res.visible.len() as f64;
    assert!(
        (v - (1.0 - coaxial_square_form_factor(0.05, 1.0))).abs() < 1.5e-3,
        "{v}"
    );
}

#[test]
fn sector_occlusion_casts_local_directions_in_the_tangent_frame() {
    // A small triangle around the world point p = (0.3, -0.2, 1): hidden exactly
    // for the local direction that maps to p in the receiver's tangent frame.
    let n = DVec3::new(0.2, -0.1, 1.0).normalize();
    let (t, b) = tangent_frame(n);
    let target = DVec3::new(0.3, -0.2, 1.0);
    let w = target.normalize();
    let l_hit = DVec3::new(w.dot(t), w.dot(b), w.dot(n));
    let (u, v) = tangent_frame(w);
    let mut sb = SceneBuilder::new();
    sb.add_triangle(
        [
            target + u * 0.01,
            target + v * 0.01,
            target - u * 0.01 - v * 0.01,
        ],
        PrimitiveKind::Leaf,
        5,
    )
    .unwrap();
    let s = sb.build(BvhLayout::Cwbvh);
    let dirs = [
        l_hit,
        DVec3::new(0.0, 0.0, 1.0),
        DVec3::new(-l_hit.x, -l_hit.y, l_hit.z),
    ];
    let mask = s
        .sector_occlusion(&[DVec3::ZERO], &[n], &[], &dirs, false)
        .unwrap();
    assert_eq!(mask, vec![true, false, false]);
    // Per-receiver directions, and skipping the triangle's own key.
    let mask = s
        .sector_occlusion(
            &[DVec3::ZERO, DVec3::ZERO],
            &[n, n],
            &[None, leaf(5)],
            &[dirs, dirs].concat(),
            true,
        )
        .unwrap();
    assert_eq!(mask, vec![true, false, false, false, false, false]);
}

#[test]
fn bad_input_is_refused_with_its_name() {
    let mut b = SceneBuilder::new();
    let e = b
        .add_triangle(
            [DVec3::ZERO, DVec3::X, DVec3::X * 2.0],
            PrimitiveKind::Leaf,
            0,
        )
        .unwrap_err();
    assert_eq!(e.to_string(), "triangle 0: has zero area");
    let e = b
        .add_polygon(
            &[DVec3::ZERO, DVec3::X, DVec3::NAN],
            PrimitiveKind::Leaf,
            0,
            4,
        )
        .unwrap_err();
    assert!(e.to_string().starts_with("polygon 4: has a non-finite"));
    let cone = TruncatedCone {
        base: DVec3::ZERO,
        axis: DVec3::Z,
        length: 1.0,
        base_radius: 0.0,
        top_radius: 0.0,
        caps: false,
    };
    assert!(b.add_cone(cone, PrimitiveKind::Branch, 0).is_err());
    assert!(b
        .add_cone(
            TruncatedCone {
                length: -1.0,
                base_radius: 1.0,
                ..cone
            },
            PrimitiveKind::Branch,
            0
        )
        .is_err());
    assert!(PrimitiveKind::from_code(3).is_err());
    let s = SceneBuilder::new().build(BvhLayout::Cwbvh);
    assert!(s.is_empty());
    assert_eq!(
        s.occluded(&[DVec3::ZERO], &[DVec3::Z], 0.0, f64::INFINITY, &[])
            .unwrap(),
        vec![false]
    );
    let e = s
        .occluded(&[DVec3::ZERO], &[DVec3::ZERO], 0.0, 1.0, &[])
        .unwrap_err();
    assert!(e.to_string().starts_with("directions: entry 0"));
    assert!(s
        .occluded(&[DVec3::ZERO], &[DVec3::Z, DVec3::Z], 0.0, 1.0, &[])
        .is_err());
    assert!(s
        .occluded(&[DVec3::ZERO], &[DVec3::Z], 1.0, 1.0, &[])
        .is_err());
    assert!(s
        .hemisphere_visibility(&[DVec3::ZERO], &[DVec3::Z], &[], &[0], st(0, 4, 0))
        .is_err());
}

#[test]
fn primitives_past_the_f32_range_of_the_boxes_are_refused() {
    // A box past f32::MAX became infinite and the CWBVH build panicked.
    let far = 1e39;
    let mut b = SceneBuilder::new();
    let e = b
        .add_triangle(
            [DVec3::ZERO, DVec3::X * far, DVec3::Y * far],
            PrimitiveKind::Leaf,
            0,
        )
        .unwrap_err();
    assert!(
        e.to_string().starts_with("triangle 0: reaches 1e39 m"),
        "{e}"
    );
    let e = b
        .add_polygon(&square(1.0, far), PrimitiveKind::Leaf, 0, 2)
        .unwrap_err();
    assert!(
        e.to_string().starts_with("polygon 2: reaches 1e39 m"),
        "{e}"
    );
    let cone = TruncatedCone {
        base: DVec3::ZERO,
        axis: DVec3::Z,
        length: 1.0,
        base_radius: far,
        top_radius: 0.0,
        caps: false,
    };
    let e = b.add_cone(cone, PrimitiveKind::Branch, 0).unwrap_err();
    assert!(e.to_string().starts_with("cone 0: reaches 1e39 m"), "{e}");
    // Up to the limit the scene builds and is cast against in both layouts.
    let near = TruncatedCone {
        length: MAX_EXTENT,
        base_radius: 0.1,
        ..cone
    };
    b.add_cone(near, PrimitiveKind::Branch, 0).unwrap();
    for layout in [BvhLayout::Cwbvh, BvhLayout::Bvh2] {
        let s = b.clone().build(layout);
        let hit = s
            .occluded(&[DVec3::X], &[-DVec3::X], 0.0, f64::INFINITY, &[])
            .unwrap();
        assert_eq!(hit, vec![true]);
    }
}
