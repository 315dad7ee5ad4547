//! Which BVH crate for the ray caster: `obvhs` (CWBVH and BVH2) against `bvh`
//! 0.13, on synthetic crowns of 3000 and 100k square leaves (0.1 m) at the
//! same leaf density (3000 leaves in a sphere of radius 1.5 m), casting the
//! 32 x 64 sector-centre directions of each receiver leaf (6.1M rays).
//!
//! Run: `cargo run --release -p polarplane-core --example bench_bvh`
//! (docs/raycast.md quotes its output). Intersection is ours in every case;
//! only the hierarchy differs.

use std::time::Instant;

use bvh::aabb::{Aabb, Bounded};
use bvh::bounding_hierarchy::{BHShape, BoundingHierarchy};
use nalgebra::{Point3, Vector3};
use polarplane_core::geometry::{tangent_frame, DVec3};
use polarplane_core::raycast::hemisphere::receiver_rng;
use polarplane_core::raycast::{BvhLayout, PrimitiveKey, PrimitiveKind, SceneBuilder, Triangle};
use rand::Rng;
use rayon::prelude::*;

/// `count` square leaves of side 0.1 m, centres uniform in a ball whose
/// radius keeps 3000 leaves per sphere of radius 1.5 m, normals uniform.
fn crown(count: usize, seed: u64) -> (Vec<[DVec3; 4]>, Vec<DVec3>, Vec<DVec3>) {
    let radius = 1.5 * (count as f64 / 3000.0).cbrt();
    let mut rng = receiver_rng(seed, 0);
    let mut quads = Vec::with_capacity(count);
    let (mut centres, mut normals) = (Vec::new(), Vec::new());
    while quads.len() < count {
        let c = DVec3::new(rng.random(), rng.random(), rng.random()) * 2.0 - 1.0;
        if c.length() > 1.0 {
            continue;
        }
        let n = loop {
            let v = DVec3::new(rng.random(), rng.random(), rng.random()) * 2.0 - 1.0;
            if v.length() <= 1.0 && v.length() > 1e-3 {
                break v.normalize();
            }
        };
        let c = c * radius + DVec3::new(0.0, 0.0, radius + 1.0);
        let (t, b) = tangent_frame(n);
        let h = 0.05;
        quads.push([
            c - t * h - b * h,
            c + t * h - b * h,
            c + t * h + b * h,
            c - t * h + b * h,
        ]);
        centres.push(c);
        normals.push(n);
    }
    (quads, centres, normals)
}

/// The polar plane's sector centres for n rings x m sectors of equal form
/// factor: sin²θ = (i + 1/2)/n, φ = 2π (j + 1/2)/m, in the local frame.
fn sector_centres(rings: usize, sectors: usize) -> Vec<DVec3> {
    let mut out = Vec::new();
    for i in 0..rings {
        let s2 = (i as f64 + 0.5) / rings as f64;
        for j in 0..sectors {
            let phi = std::f64::consts::TAU * (j as f64 + 0.5) / sectors as f64;
            let s = s2.sqrt();
            out.push(DVec3::new(s * phi.cos(), s * phi.sin(), (1.0 - s2).sqrt()));
        }
    }
    out
}

/// CPU time of this process so far (user + system, all threads) [s], from
/// /proc/self/stat: on a machine shared with other jobs, rays per CPU-second
/// are steadier than rays per wall-second.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat
        .rsplit(')')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    // After the command name: state is field 0, utime 11, stime 12 (clock ticks of 1/100 s).
    (ticks(11) + ticks(12)) / 100.0
}

/// Best of 3 runs of `f`: wall seconds, CPU seconds and result of the fastest.
fn timed<T>(mut f: impl FnMut() -> T) -> (f64, f64, T) {
    let mut best = (f64::INFINITY, 0.0);
    let mut out = None;
    for _ in 0..3 {
        let (w0, c0) = (Instant::now(), cpu_seconds());
        let r = f();
        let (w, c) = (w0.elapsed().as_secs_f64(), cpu_seconds() - c0);
        if w < best.0 {
            best = (w, c);
            out = Some(r);
        }
    }
    (best.0, best.1, out.unwrap())
}

struct BvhTri {
    tri: Triangle,
    leaf: u32,
    node: usize,
}

impl Bounded<f32, 3> for BvhTri {
    fn aabb(&self) -> Aabb<f32, 3> {
        let (a, b, c) = (
            self.tri.v0,
            self.tri.v0 + self.tri.e1,
            self.tri.v0 + self.tri.e2,
        );
        let lo = a.min(b).min(c) - 1e-5;
        let hi = a.max(b).max(c) + 1e-5;
        Aabb::with_bounds(
            Point3::new(lo.x as f32, lo.y as f32, lo.z as f32),
            Point3::new(hi.x as f32, hi.y as f32, hi.z as f32),
        )
    }
}

impl BHShape<f32, 3> for BvhTri {
    fn set_bh_node_index(&mut self, index: usize) {
        self.node = index;
    }
    fn bh_node_index(&self) -> usize {
        self.node
    }
}

fn main() {
    println!("threads: {}", rayon::current_num_threads());
    println!("Best of 3 by wall time; Mrays/s per wall second, and per CPU second in brackets.");
    println!("| leaves | triangles | BVH | build [ms] | rays | any-hit [Mrays/s] | occluded | closest-hit [Mrays/s] |");
    println!("|---|---|---|---|---|---|---|---|");
    let local = sector_centres(32, 64);
    for leaves in [3000usize, 100_000] {
        let (quads, centres, normals) = crown(leaves, 1);
        // Receivers: every leaf of the small crown; 3000 spread over the large one.
        let step = (leaves / 3000).max(1);
        let receivers: Vec<usize> = (0..leaves).step_by(step).take(3000).collect();
        let rays: Vec<(DVec3, DVec3, u32)> = receivers
            .iter()
            .flat_map(|&r| {
                let n = normals[r];
                let (t, b) = tangent_frame(n);
                let o = centres[r] + n * 1e-6;
                local
                    .iter()
                    .map(move |l| (o, t * l.x + b * l.y + n * l.z, r as u32))
            })
            .collect();
        let nrays = rays.len() as f64;
        let rate =
            |w: f64, c: f64| format!("{:.2} [{:.2}]", nrays / w / 1e6, nrays / c.max(1e-9) / 1e6);

        for layout in [BvhLayout::Cwbvh, BvhLayout::Bvh2] {
            let (_, _, (build, scene)) = timed(|| {
                let mut sb = SceneBuilder::new();
                for (i, q) in quads.iter().enumerate() {
                    sb.add_polygon(q, PrimitiveKind::Leaf, i as u32, i).unwrap();
                }
                let s = sb.build(layout);
                (s.build_seconds(), s)
            });
            let (wa, ca, occ) = timed(|| {
                rays.par_iter()
                    .with_min_len(64)
                    .map(|&(o, d, r)| {
                        let key = PrimitiveKey {
                            kind: PrimitiveKind::Leaf,
                            id: r,
                        };
                        scene.occluded_unit(o, d, 0.0, f64::INFINITY, Some(key)) as usize
                    })
                    .sum::<usize>()
            });
            let (wc, cc, hits) = timed(|| {
                rays.par_iter()
                    .with_min_len(64)
                    .map(|&(o, d, r)| {
                        let key = PrimitiveKey {
                            kind: PrimitiveKind::Leaf,
                            id: r,
                        };
                        scene
                            .closest_hit_unit(o, d, 0.0, f64::INFINITY, Some(key))
                            .is_some() as usize
                    })
                    .sum::<usize>()
            });
            assert_eq!(occ, hits);
            println!(
                "| {leaves} | {} | obvhs {layout:?} | {:.1} | {} | {} | {:.3} | {} |",
                scene.len(),
                build * 1e3,
                rays.len(),
                rate(wa, ca),
                occ as f64 / nrays,
                rate(wc, cc)
            );
        }

        // The `bvh` crate: its SAH build and its traversal iterator, our intersector.
        let mut shapes: Vec<BvhTri> = quads
            .iter()
            .enumerate()
            .flat_map(|(i, q)| {
                [
                    BvhTri {
                        tri: Triangle::new(q[0], q[1], q[2]),
                        leaf: i as u32,
                        node: 0,
                    },
                    BvhTri {
                        tri: Triangle::new(q[0], q[2], q[3]),
                        leaf: i as u32,
                        node: 0,
                    },
                ]
            })
            .collect();
        let (build, _, bvh) = timed(|| bvh::bvh::Bvh::build_par(&mut shapes));
        let cast = |o: DVec3, d: DVec3| {
            bvh::ray::Ray::new(
                Point3::new(o.x as f32, o.y as f32, o.z as f32),
                Vector3::new(d.x as f32, d.y as f32, d.z as f32),
            )
        };
        let (wa, ca, occ) = timed(|| {
            rays.par_iter()
                .with_min_len(64)
                .map(|&(o, d, r)| {
                    let ray = cast(o, d);
                    bvh.traverse_iterator(&ray, &shapes)
                        .any(|s| s.leaf != r && s.tri.intersect(o, d, 0.0, f64::INFINITY).is_some())
                        as usize
                })
                .sum::<usize>()
        });
        // Its iterator yields every box the ray crosses, without pruning by the
        // nearest hit so far: closest hit is only timed on the small crown.
        let closest = if leaves <= 3000 {
            let (wc, cc, hits) = timed(|| {
                rays.par_iter()
                    .with_min_len(64)
                    .map(|&(o, d, r)| {
                        let ray = cast(o, d);
                        bvh.traverse_iterator(&ray, &shapes)
                            .filter(|s| s.leaf != r)
                            .filter_map(|s| s.tri.intersect(o, d, 0.0, f64::INFINITY))
                            .map(|h| h.0)
                            .fold(f64::INFINITY, f64::min)
                            .is_finite() as usize
                    })
                    .sum::<usize>()
            });
            assert_eq!(occ, hits);
            rate(wc, cc)
        } else {
            "not run (no pruning)".to_string()
        };
        println!(
            "| {leaves} | {} | bvh 0.13 (SAH, iterator) | {:.1} | {} | {} | {:.3} | {closest} |",
            shapes.len(),
            build * 1e3,
            rays.len(),
            rate(wa, ca),
            occ as f64 / nrays,
        );
    }
}
