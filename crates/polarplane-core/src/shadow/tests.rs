//! The projected shadows against the ray caster's shadow rays (the reference),
//! and scenes whose shadow is known.

use super::*;
use crate::raycast::hemisphere::receiver_rng;
use crate::raycast::{BvhLayout, PrimitiveKind};
use rand::Rng;

fn leaf(id: u32) -> Option<PrimitiveKey> {
    Some(PrimitiveKey {
        kind: PrimitiveKind::Leaf,
        id,
    })
}

/// `n` random square leaves (half-width `a`) in a 2 x 2 x 2 m box, plus
/// `cones` branches, plus (if `ground`) one large ground triangle under it
/// all; returns the builder and the leaves' corners.
fn random_scene(
    n: usize,
    a: f64,
    cones: usize,
    ground: bool,
    seed: u64,
) -> (SceneBuilder, Vec<[DVec3; 4]>) {
    let mut rng = receiver_rng(seed, 0);
    let mut b = SceneBuilder::new();
    let mut quads = Vec::new();
    for i in 0..n {
        let c = DVec3::new(
            rng.random::<f64>() * 2.0 - 1.0,
            rng.random::<f64>() * 2.0 - 1.0,
            rng.random::<f64>() * 2.0 + 0.5,
        );
        let nrm = DVec3::new(
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
            rng.random::<f64>() - 0.5,
        )
        .normalize();
        let (t, bt) = tangent_frame(nrm);
        let q = [
            c - t * a - bt * a,
            c + t * a - bt * a,
            c + t * a + bt * a,
            c - t * a + bt * a,
        ];
        b.add_polygon(&q, PrimitiveKind::Leaf, i as u32, i).unwrap();
        quads.push(q);
    }
    for i in 0..cones {
        let f = i as f64;
        b.add_cone(
            TruncatedCone {
                base: DVec3::new((f * 0.9).sin() * 0.8, (f * 1.3).cos() * 0.8, 0.2 + f * 0.07),
                axis: DVec3::new((f * 0.4).cos(), (f * 0.7).sin(), 1.0),
                length: 0.6,
                base_radius: 0.05,
                top_radius: if i % 3 == 0 { 0.0 } else { 0.025 },
                caps: i % 2 == 0,
            },
            PrimitiveKind::Branch,
            i as u32,
        )
        .unwrap();
    }
    if ground {
        b.add_triangle(
            [
                DVec3::new(-20.0, -20.0, 0.0),
                DVec3::new(20.0, -20.0, 0.0),
                DVec3::new(0.0, 20.0, 0.0),
            ],
            PrimitiveKind::Ground,
            0,
        )
        .unwrap();
    }
    (b, quads)
}

/// Receivers on every leaf: the centres of a 2 x 2 grid of its bilinear patch,
/// with the leaf's (unnormalised) normal and its own key; then `free` random
/// points with no normal and nothing skipped.
#[allow(clippy::type_complexity)]
fn receivers(
    quads: &[[DVec3; 4]],
    free: usize,
    seed: u64,
) -> (Vec<DVec3>, Vec<DVec3>, Vec<Option<PrimitiveKey>>) {
    let (mut p, mut n, mut ig) = (Vec::new(), Vec::new(), Vec::new());
    for (i, q) in quads.iter().enumerate() {
        let nrm = (q[2] - q[0]).cross(q[3] - q[1]);
        for (u, v) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
            p.push(
                q[0] * ((1.0 - u) * (1.0 - v))
                    + q[1] * (u * (1.0 - v))
                    + q[2] * (u * v)
                    + q[3] * ((1.0 - u) * v),
            );
            n.push(nrm);
            ig.push(leaf(i as u32));
        }
    }
    let mut rng = receiver_rng(seed, 1);
    for _ in 0..free {
        let x = DVec3::new(
            rng.random::<f64>() * 3.0 - 1.5,
            rng.random::<f64>() * 3.0 - 1.5,
            rng.random::<f64>() * 3.0,
        );
        p.push(x);
        n.push(DVec3::new(0.0, 0.0, 1.0));
        ig.push(None);
    }
    (p, n, ig)
}

/// Suns: random ones over the sphere (below the horizon too), low ones, and
/// ones in, nearly in and just off the plane of leaf 0 (edge-on triangles:
/// never hit, tested everywhere, binned with a wide pad).
fn suns(quads: &[[DVec3; 4]], count: usize, seed: u64) -> Vec<DVec3> {
    let mut rng = receiver_rng(seed, 2);
    let mut out: Vec<DVec3> = (0..count)
        .map(|_| {
            DVec3::new(
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
            )
            .normalize()
        })
        .collect();
    out.push(DVec3::new(1.0, 0.2, 1e-3).normalize());
    out.push(DVec3::new(-0.3, 1.0, 0.02).normalize());
    out.push(DVec3::Z);
    let q = quads[0];
    let (e, n) = (q[1] - q[0], (q[1] - q[0]).cross(q[3] - q[0]).normalize());
    let e = e.normalize();
    for off in [0.0, 1e-11, 1e-7, 1e-4] {
        out.push((e + n * off).normalize());
    }
    out
}

/// The reference: one `sun_visibility` call of the ray caster per sun.
fn ray_visibility(
    b: &SceneBuilder,
    p: &[DVec3],
    n: &[DVec3],
    ig: &[Option<PrimitiveKey>],
    suns: &[DVec3],
) -> Vec<f64> {
    let scene = b.clone().build(BvhLayout::Cwbvh);
    let h = suns.len();
    let mut out = vec![0.0; p.len() * h];
    for (k, &s) in suns.iter().enumerate() {
        let vis = scene.sun_visibility(p, n, s, ig).unwrap();
        for (i, v) in vis.into_iter().enumerate() {
            out[i * h + k] = f64::from(u8::from(v));
        }
    }
    out
}

#[test]
fn projection_equals_the_ray_caster_on_random_scenes() {
    for (seed, leaves, a, cones, ground) in [
        (1, 600, 0.06, 0, false),
        (2, 300, 0.12, 12, false),
        (3, 2000, 0.03, 25, true),
        (4, 5, 0.5, 3, false),
    ] {
        let (b, quads) = random_scene(leaves, a, cones, ground, seed);
        let (p, n, ig) = receivers(&quads, 400, seed);
        let suns = suns(&quads, 24, seed);
        let want = ray_visibility(&b, &p, &n, &ig, &suns);
        let shadows = SunShadows::new(b);
        let cast = vec![true; p.len() * suns.len()];
        let got = shadows
            .sunlit_fraction(&p, &n, &ig, 1, &suns, &cast)
            .unwrap();
        let diff = got.iter().zip(&want).filter(|(x, y)| x != y).count();
        assert_eq!(diff, 0, "seed {seed}: {diff} of {} rays differ", got.len());
        // Both answers occur plenty, so the comparison means something.
        let lit = want.iter().filter(|&&v| v == 1.0).count();
        assert!(
            lit > want.len() / 10 && lit < want.len() * 9 / 10,
            "seed {seed}: {lit} lit"
        );
    }
}

#[test]
fn own_leaf_is_skipped_only_for_its_own_rays() {
    // Two coplanar-stacked squares: the upper one's own rays ignore it, the
    // lower one is shaded by it from overhead; with nothing skipped, a
    // receiver on the upper leaf is still lit (the offset puts it above).
    let sq = |h: f64| {
        [
            DVec3::new(-0.05, -0.05, h),
            DVec3::new(0.05, -0.05, h),
            DVec3::new(0.05, 0.05, h),
            DVec3::new(-0.05, 0.05, h),
        ]
    };
    let mut b = SceneBuilder::new();
    b.add_polygon(&sq(1.0), PrimitiveKind::Leaf, 0, 0).unwrap();
    b.add_polygon(&sq(2.0), PrimitiveKind::Leaf, 1, 1).unwrap();
    let sh = SunShadows::new(b);
    let p = [
        DVec3::new(0.0, 0.0, 1.0),
        DVec3::new(0.0, 0.0, 2.0),
        DVec3::new(0.01, 0.0, 2.0),
        DVec3::new(0.0, 0.0, 0.5),
    ];
    // Normals down on leaf 1's receivers: the offset goes to the sun's side anyway.
    let n = [DVec3::Z, -DVec3::Z, -DVec3::Z, DVec3::Z];
    let ig = [leaf(0), leaf(1), None, None];
    let f = sh
        .sunlit_fraction(&p, &n, &ig, 1, &[DVec3::Z], &[true; 4])
        .unwrap();
    assert_eq!(f, vec![0.0, 1.0, 1.0, 0.0]);
    // Rays from below the upper leaf, skipping nothing: the leaf shades them.
    let f = sh
        .sunlit_fraction(&p[1..2], &[DVec3::Z], &[], 1, &[-DVec3::Z], &[true])
        .unwrap();
    assert_eq!(f, vec![0.0]);
}

#[test]
fn shadow_of_a_square_and_a_cylinder_on_the_ground() {
    // A horizontal square leaf of half-width 0.5 at height 1 and a vertical
    // cylinder (radius 0.1, height 2) at x = 3, under a sun at zenith angle
    // 30 degrees in the x-z plane. A ground point (x, y, 0) is under the
    // leaf's shadow iff |x + tan(30°) - 0| < 0.5 and |y| < 0.5 (the ray meets
    // z = 1 at x + tan 30°); under the cylinder's iff |y| < 0.1 and the ray
    // passes the axis (at x = 3, height (3 - x) / tan 30°) below 2 m.
    let tan = (30f64).to_radians().tan();
    let s = DVec3::new(tan, 0.0, 1.0).normalize();
    let mut b = SceneBuilder::new();
    let q = [
        DVec3::new(-0.5, -0.5, 1.0),
        DVec3::new(0.5, -0.5, 1.0),
        DVec3::new(0.5, 0.5, 1.0),
        DVec3::new(-0.5, 0.5, 1.0),
    ];
    b.add_polygon(&q, PrimitiveKind::Leaf, 0, 0).unwrap();
    b.add_cone(
        TruncatedCone {
            base: DVec3::new(3.0, 0.0, 0.0),
            axis: DVec3::Z,
            length: 2.0,
            base_radius: 0.1,
            top_radius: 0.1,
            caps: false,
        },
        PrimitiveKind::Branch,
        0,
    )
    .unwrap();
    let sh = SunShadows::new(b);
    let mut p = Vec::new();
    let mut want = Vec::new();
    for i in 0..80 {
        for j in 0..40 {
            let (x, y) = (
                -2.0 + i as f64 * 0.0625 + 0.01,
                -1.0 + j as f64 * 0.05 + 0.013,
            );
            let leaf = (x + tan).abs() < 0.5 && y.abs() < 0.5;
            let along = (3.0 - x) / tan; // height where the ray crosses x = 3
            let wood = y.abs() < 0.1 && x < 3.0 && along < 2.0;
            // Skip points within 2 cm of a shadow's edge (the cylinder's is curved).
            let near_edge = ((x + tan).abs() - 0.5).abs() < 0.02
                || (y.abs() - 0.5).abs() < 0.02
                || (y.abs() - 0.1).abs() < 0.02
                || (x - 3.0).abs() < 0.15
                || (along - 2.0).abs() < 0.2;
            if !near_edge {
                p.push(DVec3::new(x, y, 0.0));
                want.push(if leaf || wood { 0.0 } else { 1.0 });
            }
        }
    }
    let got = sh
        .sunlit_fraction(&p, &[], &[], 1, &[s], &vec![true; p.len()])
        .unwrap();
    assert_eq!(got, want);
    assert!(want.iter().filter(|&&v| v == 0.0).count() > 300);
}

#[test]
fn groups_give_fractions_and_uncast_entries_stay_zero() {
    // One leaf at z = 1 covering x in [-0.5, 0.5]; a group of 4 ground points
    // at x = -0.9, -0.3, 0.3, 0.9 under an overhead sun: half of them shaded.
    let mut b = SceneBuilder::new();
    let q = [
        DVec3::new(-0.5, -0.5, 1.0),
        DVec3::new(0.5, -0.5, 1.0),
        DVec3::new(0.5, 0.5, 1.0),
        DVec3::new(-0.5, 0.5, 1.0),
    ];
    b.add_polygon(&q, PrimitiveKind::Leaf, 0, 0).unwrap();
    let sh = SunShadows::new(b);
    let p: Vec<DVec3> = [-0.9, -0.3, 0.3, 0.9, -0.9, -0.3, 0.3, 0.9]
        .iter()
        .map(|&x| DVec3::new(x, 0.0, 0.0))
        .collect();
    let suns = [
        DVec3::Z,
        DVec3::new(0.0, 0.0, 2.0),
        DVec3::new(1.0, 0.0, 0.0),
    ];
    // Group 0 cast at hours 0 and 2; group 1 at hour 1 only.
    let cast = [true, false, true, false, true, false];
    let f = sh.sunlit_fraction(&p, &[], &[], 4, &suns, &cast).unwrap();
    assert_eq!(f, vec![0.5, 0.0, 1.0, 0.0, 0.5, 0.0]);
}

#[test]
fn bad_input_is_refused_with_its_name() {
    let (b, _) = random_scene(3, 0.1, 0, false, 5);
    let sh = SunShadows::new(b);
    let p = [DVec3::ZERO, DVec3::X];
    let err = |r: Result<Vec<f64>>| match r.unwrap_err() {
        Error::Parameter { name, .. } => name,
        e => panic!("{e}"),
    };
    assert_eq!(
        err(sh.sunlit_fraction(&p, &[], &[], 0, &[DVec3::Z], &[])),
        "group"
    );
    assert_eq!(
        err(sh.sunlit_fraction(&p, &[], &[], 3, &[DVec3::Z], &[true])),
        "points"
    );
    assert_eq!(
        err(sh.sunlit_fraction(&p, &[DVec3::Z], &[], 1, &[DVec3::Z], &[true; 2])),
        "normals"
    );
    assert_eq!(
        err(sh.sunlit_fraction(&p, &[], &[], 1, &[DVec3::Z], &[true])),
        "cast"
    );
    assert_eq!(
        err(sh.sunlit_fraction(&p, &[], &[], 1, &[DVec3::ZERO], &[true; 2])),
        "suns"
    );
    let nan = [DVec3::new(f64::NAN, 0.0, 0.0)];
    assert_eq!(
        err(sh.sunlit_fraction(&nan, &[], &[], 1, &[DVec3::Z], &[true])),
        "points"
    );
}
