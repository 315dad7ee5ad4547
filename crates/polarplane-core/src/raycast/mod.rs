//! Ray casting against a plant's geometry: the reference for the visibility
//! methods (issue 5's `raycast`) and the core of the renderer.
//!
//! A [`RayScene`] holds primitives — triangles (leaves as quads or convex
//! polygons, the ground) and truncated cones (branches) — each carrying a
//! [`PrimitiveKind`] and a user id (leaf, branch or ground-triangle index).
//! The bounding volume hierarchy is the `obvhs` crate's (an eight-wide
//! compressed CWBVH by default, or its binary BVH2; docs/raycast.md has the
//! measurements behind that choice); the two intersectors in [`intersect`]
//! are ours.
//!
//! Precision: the BVH is built and traversed in f32 over boxes padded by
//! [`RayScene::box_padding`], so it only ever culls conservatively; every hit
//! distance, point and normal is computed in f64 from the scene's own
//! coordinates. Directions need not be unit: they are normalised, so every
//! `t` is a distance [m].
//!
//! Self-intersection: rays that start on a receiver (a leaf, a ground vertex)
//! leave from the point moved by [`RECEIVER_OFFSET`] along the receiver's
//! normal (towards the ray's side) and skip the receiver's own primitives,
//! named by a [`PrimitiveKey`]: both, because a quad leaf is two triangles
//! and a ground vertex touches several.

pub mod hemisphere;
pub mod intersect;

use std::time::Instant;

use glam_bvh::Vec3A;
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::cwbvh::CwBvh;
use obvhs::ray::{Ray, RayHit};
use obvhs::BvhBuildParams;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geometry::{tangent_frame, unit_direction, DVec3};
pub use intersect::{ConeHit, ConeSurface, Triangle, TruncatedCone};

/// Distance [m] by which a ray leaving a receiver is moved along the
/// receiver's normal before it is cast. With f64 intersection the residual
/// error at 100 m from the origin is ~1e-14 m, far below this; and 1 µm is far
/// below any leaf's size, so no real occluder is skipped.
pub const RECEIVER_OFFSET: f64 = 1e-6;

/// What a primitive stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum PrimitiveKind {
    Leaf = 0,
    Branch = 1,
    Ground = 2,
}

impl PrimitiveKind {
    /// The kind with numeric `code` (0 leaf, 1 branch, 2 ground).
    pub fn from_code(code: u8) -> Result<Self> {
        match code {
            0 => Ok(PrimitiveKind::Leaf),
            1 => Ok(PrimitiveKind::Branch),
            2 => Ok(PrimitiveKind::Ground),
            _ => Err(Error::parameter(
                "kind",
                format!("must be 0 (leaf), 1 (branch) or 2 (ground), got {code}"),
            )),
        }
    }
}

/// A (kind, user id) pair: every primitive with both equal belongs to the same
/// object (the two triangles of a quad leaf share their leaf's key).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PrimitiveKey {
    pub kind: PrimitiveKind,
    pub id: u32,
}

/// Which BVH layout of `obvhs` the scene uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BvhLayout {
    /// Compressed wide BVH8 (Ylitie et al. 2017), SIMD traversal: the default.
    Cwbvh,
    /// Binary BVH (PLOC build with reinsertion).
    Bvh2,
}

#[derive(Debug, Clone, Copy)]
pub(crate) enum Shape {
    Triangle(Triangle),
    Cone(TruncatedCone),
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct Primitive {
    pub(crate) shape: Shape,
    pub(crate) key: PrimitiveKey,
    /// Index in the input list of its shape (triangles and cones counted apart).
    source: u32,
}

impl Primitive {
    /// The primitive's axis-aligned box `(lo, hi)` [m] (a cone's, with its
    /// end discs, from [`TruncatedCone::bounds`]).
    pub(crate) fn bounds(&self) -> (DVec3, DVec3) {
        match self.shape {
            Shape::Triangle(t) => {
                let (b, c) = (t.v0 + t.e1, t.v0 + t.e2);
                (t.v0.min(b).min(c), t.v0.max(b).max(c))
            }
            Shape::Cone(c) => c.bounds(),
        }
    }
}

/// Collects the primitives of a scene, refusing bad geometry at the edge.
#[derive(Debug, Default, Clone)]
pub struct SceneBuilder {
    prims: Vec<Primitive>,
    triangles: u32,
    cones: u32,
}

fn finite(what: &str, index: usize, v: DVec3) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::geometry(
            what,
            index,
            format!("has a non-finite coordinate {v}"),
        ))
    }
}

/// Farthest a primitive may reach from the origin along any axis [m]: the
/// BVH's boxes are f32 (largest 3.4e38), and a box that overflows to infinity
/// breaks the BVH build (the CWBVH's indexes it out of bounds).
pub const MAX_EXTENT: f64 = 1e30;

/// Refuses a primitive with a point of `corners` (its vertices, or its box's
/// corners) past [`MAX_EXTENT`].
fn within_extent(what: &str, index: usize, corners: &[DVec3]) -> Result<()> {
    let reach = corners
        .iter()
        .map(|p| p.abs().max_element())
        .fold(0.0, f64::max);
    if reach <= MAX_EXTENT {
        Ok(())
    } else {
        Err(Error::geometry(
            what,
            index,
            format!(
                "reaches {reach:e} m from the origin, past {MAX_EXTENT:e} m \
                 (are its coordinates in metres?)"
            ),
        ))
    }
}

impl SceneBuilder {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds triangle `(a, b, c)`; its front side is counter-clockwise.
    pub fn add_triangle(&mut self, v: [DVec3; 3], kind: PrimitiveKind, id: u32) -> Result<()> {
        let index = self.triangles as usize;
        for p in v {
            finite("triangle", index, p)?;
        }
        within_extent("triangle", index, &v)?;
        let tri = Triangle::new(v[0], v[1], v[2]);
        let scale = (v[1] - v[0])
            .length_squared()
            .max((v[2] - v[0]).length_squared());
        if tri.double_area() <= 1e-12 * scale || tri.double_area().is_nan() {
            return Err(Error::geometry("triangle", index, "has zero area"));
        }
        self.push(Shape::Triangle(tri), kind, id);
        Ok(())
    }

    /// Adds a planar convex polygon (a leaf, vertices counter-clockwise from the
    /// front) as the fan of triangles `(v0, v_i, v_i+1)`. Fan triangles of zero
    /// area (a triangle given as a quad with a repeated vertex) are skipped; a
    /// polygon with no area at all is refused. `index` names it in errors.
    pub fn add_polygon(
        &mut self,
        v: &[DVec3],
        kind: PrimitiveKind,
        id: u32,
        index: usize,
    ) -> Result<()> {
        if v.len() < 3 {
            return Err(Error::geometry(
                "polygon",
                index,
                "needs at least 3 vertices",
            ));
        }
        for &p in v {
            finite("polygon", index, p)?;
        }
        within_extent("polygon", index, v)?;
        let scale = v
            .iter()
            .map(|p| (*p - v[0]).length_squared())
            .fold(0.0, f64::max);
        let mut added = 0;
        for i in 1..v.len() - 1 {
            let tri = Triangle::new(v[0], v[i], v[i + 1]);
            if tri.double_area() > 1e-12 * scale {
                self.push(Shape::Triangle(tri), kind, id);
                added += 1;
            }
        }
        if added == 0 {
            return Err(Error::geometry("polygon", index, "has zero area"));
        }
        Ok(())
    }

    /// Adds a truncated cone (a branch). The axis is normalised; both radii
    /// must be >= 0 and not both 0, the length > 0.
    pub fn add_cone(&mut self, cone: TruncatedCone, kind: PrimitiveKind, id: u32) -> Result<()> {
        let index = self.cones as usize;
        finite("cone", index, cone.base)?;
        finite("cone", index, cone.axis)?;
        let ok = |x: f64| x.is_finite() && x >= 0.0;
        if !(ok(cone.length) && cone.length > 0.0) {
            return Err(Error::geometry(
                "cone",
                index,
                format!("length must be > 0 m, got {}", cone.length),
            ));
        }
        if !(ok(cone.base_radius) && ok(cone.top_radius))
            || cone.base_radius + cone.top_radius <= 0.0
        {
            return Err(Error::geometry(
                "cone",
                index,
                format!(
                    "radii must be >= 0 m and not both 0, got {} and {}",
                    cone.base_radius, cone.top_radius
                ),
            ));
        }
        let len = cone.axis.length();
        if len <= 0.0 || len.is_nan() {
            return Err(Error::geometry("cone", index, "has a zero axis"));
        }
        let cone = TruncatedCone {
            axis: cone.axis / len,
            ..cone
        };
        let (lo, hi) = cone.bounds();
        within_extent("cone", index, &[lo, hi])?;
        self.push(Shape::Cone(cone), kind, id);
        Ok(())
    }

    fn push(&mut self, shape: Shape, kind: PrimitiveKind, id: u32) {
        let source = match shape {
            Shape::Triangle(_) => {
                self.triangles += 1;
                self.triangles - 1
            }
            Shape::Cone(_) => {
                self.cones += 1;
                self.cones - 1
            }
        };
        self.prims.push(Primitive {
            shape,
            key: PrimitiveKey { kind, id },
            source,
        });
    }

    /// Builds the BVH over everything added.
    pub fn build(self, layout: BvhLayout) -> RayScene {
        RayScene::build(self.prims, layout)
    }

    /// The primitives added, in the order they were added (no BVH).
    pub(crate) fn into_primitives(self) -> Vec<Primitive> {
        self.prims
    }
}

enum Accel {
    Empty,
    Cwbvh(CwBvh),
    Bvh2(Bvh2),
}

/// A ray-casting scene: primitives in BVH order and the BVH over them.
pub struct RayScene {
    prims: Vec<Primitive>,
    accel: Accel,
    padding: f64,
    build_seconds: f64,
}

/// The nearest hit of a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the (normalised) ray [m].
    pub t: f64,
    pub key: PrimitiveKey,
    /// Whether a cone (else a triangle) was hit.
    pub is_cone: bool,
    /// Index of the triangle or cone in the order they were added.
    pub source: u32,
    /// Triangles: barycentrics (u, v) of the hit in `v0 + u e1 + v e2`.
    /// Cones: (height fraction along the axis, azimuth fraction in
    /// `tangent_frame(axis)`, in [0, 1)).
    pub uv: [f64; 2],
    /// Hit point [m].
    pub point: DVec3,
    /// Unit geometric normal: a triangle's front normal (by vertex order, not
    /// flipped towards the ray), a cone's outward normal.
    pub normal: DVec3,
}

fn to_f32(v: DVec3) -> Vec3A {
    Vec3A::new(v.x as f32, v.y as f32, v.z as f32)
}

fn check_len(name: &str, got: usize, want: usize) -> Result<()> {
    if got == want {
        Ok(())
    } else {
        Err(Error::parameter(
            name,
            format!("must have {want} entries (one per ray or receiver), got {got}"),
        ))
    }
}

/// Normalises direction `d` of ray `i`, refusing zero or non-finite ones.
pub(crate) fn unit(name: &str, i: usize, d: DVec3) -> Result<DVec3> {
    unit_direction(d).ok_or_else(|| {
        Error::parameter(
            name,
            format!("entry {i} must be a finite non-zero vector, got {d}"),
        )
    })
}

impl RayScene {
    fn build(mut prims: Vec<Primitive>, layout: BvhLayout) -> RayScene {
        let start = Instant::now();
        // Pad every box by a few f32 ulps of the scene's largest coordinate, so
        // f32 rounding of boxes, origins and slab distances never culls a hit.
        let mut max_abs = 0.0_f64;
        let bounds: Vec<(DVec3, DVec3)> = prims
            .iter()
            .map(|p| {
                let (lo, hi) = p.bounds();
                max_abs = max_abs
                    .max(lo.abs().max_element())
                    .max(hi.abs().max_element());
                (lo, hi)
            })
            .collect();
        let padding = 1e-5 * (max_abs + 1.0);
        let aabbs: Vec<Aabb> = bounds
            .iter()
            .map(|(lo, hi)| {
                Aabb::new(
                    to_f32(*lo - DVec3::splat(padding)),
                    to_f32(*hi + DVec3::splat(padding)),
                )
            })
            .collect();
        let params = BvhBuildParams::medium_build();
        let mut core_time = std::time::Duration::default();
        let (accel, order) = if prims.is_empty() {
            (Accel::Empty, Vec::new())
        } else {
            match layout {
                BvhLayout::Cwbvh => {
                    let bvh = obvhs::cwbvh::builder::build_cwbvh(&aabbs, params, &mut core_time);
                    let order = bvh.primitive_indices.clone();
                    (Accel::Cwbvh(bvh), order)
                }
                BvhLayout::Bvh2 => {
                    let bvh = obvhs::bvh2::builder::build_bvh2(&aabbs, params, &mut core_time);
                    let order = bvh.primitive_indices.clone();
                    (Accel::Bvh2(bvh), order)
                }
            }
        };
        // Store the primitives in BVH order: a leaf's index is then the primitive.
        if !order.is_empty() {
            prims = order.iter().map(|&i| prims[i as usize]).collect();
        }
        RayScene {
            prims,
            accel,
            padding,
            build_seconds: start.elapsed().as_secs_f64(),
        }
    }

    /// Number of primitives (a quad leaf counts as two triangles).
    pub fn len(&self) -> usize {
        self.prims.len()
    }

    pub fn is_empty(&self) -> bool {
        self.prims.is_empty()
    }

    /// Wall-clock time the BVH build took [s].
    pub fn build_seconds(&self) -> f64 {
        self.build_seconds
    }

    /// The padding added to every f32 box [m].
    pub fn box_padding(&self) -> f64 {
        self.padding
    }

    /// The f32 ray the BVH traverses: t range widened so culling stays conservative.
    fn traversal_ray(&self, o: DVec3, d: DVec3, t_max: f64) -> Ray {
        let tmax = if t_max.is_finite() {
            (t_max * (1.0 + 1e-5) + self.padding) as f32
        } else {
            f32::INFINITY
        };
        // `+ 0.0` turns -0.0 into +0.0: obvhs' CWBVH orders slabs by `d < 0`
        // but inverts -0.0 to -1/ε, and the mismatch would miss every box.
        Ray::new(to_f32(o), to_f32(d) + Vec3A::ZERO, 0.0, tmax)
    }

    /// The exact test of one primitive: its hit distance on `o + t d`,
    /// `t_min < t < t_max`, unless it belongs to `ignore`. Every query of the
    /// scene, and [`crate::shadow`]'s parallel projection, decide by this.
    #[inline]
    pub(crate) fn intersect_prim(
        p: &Primitive,
        o: DVec3,
        d: DVec3,
        t_min: f64,
        t_max: f64,
        ignore: Option<PrimitiveKey>,
    ) -> Option<f64> {
        if ignore == Some(p.key) {
            return None;
        }
        match p.shape {
            Shape::Triangle(t) => t.intersect(o, d, t_min, t_max).map(|h| h.0),
            Shape::Cone(c) => c.intersect(o, d, t_min, t_max).map(|h| h.t),
        }
    }

    /// Whether anything lies on the ray `o + t d`, `t_min < t < t_max` [m]
    /// (any hit, stops at the first). `d` must be a unit vector.
    pub fn occluded_unit(
        &self,
        o: DVec3,
        d: DVec3,
        t_min: f64,
        t_max: f64,
        ignore: Option<PrimitiveKey>,
    ) -> bool {
        let ray = self.traversal_ray(o, d, t_max);
        let test = |_: &Ray, i: usize| match Self::intersect_prim(
            &self.prims[i],
            o,
            d,
            t_min,
            t_max,
            ignore,
        ) {
            Some(_) => 0.0,
            None => f32::INFINITY,
        };
        match &self.accel {
            Accel::Empty => false,
            Accel::Cwbvh(b) => !b.ray_traverse_miss(ray, test),
            Accel::Bvh2(b) => !b.ray_traverse_miss(ray, test),
        }
    }

    /// The nearest hit on `o + t d`, `t_min < t < t_max` [m]; `d` a unit vector.
    pub fn closest_hit_unit(
        &self,
        o: DVec3,
        d: DVec3,
        t_min: f64,
        t_max: f64,
        ignore: Option<PrimitiveKey>,
    ) -> Option<Hit> {
        let ray = self.traversal_ray(o, d, t_max);
        let mut best_t = t_max;
        let mut best: Option<usize> = None;
        let test = |_: &Ray, i: usize| {
            match Self::intersect_prim(&self.prims[i], o, d, t_min, best_t, ignore) {
                Some(t) => {
                    best_t = t;
                    best = Some(i);
                    // Rounded up: the traversal's f32 t_max never falls below the hit.
                    (t * (1.0 + 1e-5) + self.padding) as f32
                }
                None => f32::INFINITY,
            }
        };
        let mut rh = RayHit::none();
        match &self.accel {
            Accel::Empty => {}
            Accel::Cwbvh(b) => {
                b.ray_traverse(ray, &mut rh, test);
            }
            Accel::Bvh2(b) => {
                b.ray_traverse(ray, &mut rh, test);
            }
        }
        let p = self.prims[best?];
        let (t, uv, normal) = match p.shape {
            Shape::Triangle(tri) => {
                let (t, u, v) = tri.intersect(o, d, t_min, t_max)?;
                (t, [u, v], tri.normal())
            }
            Shape::Cone(c) => {
                let h = c.intersect(o, d, t_min, t_max)?;
                let q = o + d * h.t - c.base;
                let (ta, tb) = tangent_frame(c.axis);
                let phi = q.dot(tb).atan2(q.dot(ta)).rem_euclid(std::f64::consts::TAU);
                (h.t, [h.height, phi / std::f64::consts::TAU], h.normal)
            }
        };
        Some(Hit {
            t,
            key: p.key,
            is_cone: matches!(p.shape, Shape::Cone(_)),
            source: p.source,
            uv,
            point: o + d * t,
            normal,
        })
    }

    /// Any-hit test of each ray `origins[i] + t directions[i]`,
    /// `t_min < t < t_max` [m] (directions are normalised). `ignore` is empty
    /// or has one entry per ray: the object whose primitives that ray skips.
    pub fn occluded(
        &self,
        origins: &[DVec3],
        directions: &[DVec3],
        t_min: f64,
        t_max: f64,
        ignore: &[Option<PrimitiveKey>],
    ) -> Result<Vec<bool>> {
        let n = origins.len();
        check_len("directions", directions.len(), n)?;
        if !ignore.is_empty() {
            check_len("ignore_id", ignore.len(), n)?;
        }
        check_t_range(t_min, t_max)?;
        let dirs = normalise_all("directions", directions)?;
        check_finite_points("origins", origins)?;
        Ok((0..n)
            .into_par_iter()
            .with_min_len(64)
            .map(|i| {
                let ig = ignore.get(i).copied().flatten();
                self.occluded_unit(origins[i], dirs[i], t_min, t_max, ig)
            })
            .collect())
    }

    /// The nearest hit of each ray (`None` for a miss), `t_min < t < t_max` [m].
    pub fn closest_hit(
        &self,
        origins: &[DVec3],
        directions: &[DVec3],
        t_min: f64,
        t_max: f64,
        ignore: &[Option<PrimitiveKey>],
    ) -> Result<Vec<Option<Hit>>> {
        let n = origins.len();
        check_len("directions", directions.len(), n)?;
        if !ignore.is_empty() {
            check_len("ignore_id", ignore.len(), n)?;
        }
        check_t_range(t_min, t_max)?;
        let dirs = normalise_all("directions", directions)?;
        check_finite_points("origins", origins)?;
        Ok((0..n)
            .into_par_iter()
            .with_min_len(64)
            .map(|i| {
                let ig = ignore.get(i).copied().flatten();
                self.closest_hit_unit(origins[i], dirs[i], t_min, t_max, ig)
            })
            .collect())
    }

    /// Whether each point sees the sun (direction `sun_direction`, towards the
    /// sun): a shadow ray to infinity. With `normals` (one per point, or
    /// empty) the ray leaves from the point moved by [`RECEIVER_OFFSET`] along
    /// the normal on the sun's side, so a leaf lit on its back is handled too.
    pub fn sun_visibility(
        &self,
        points: &[DVec3],
        normals: &[DVec3],
        sun_direction: DVec3,
        ignore: &[Option<PrimitiveKey>],
    ) -> Result<Vec<bool>> {
        let n = points.len();
        if !normals.is_empty() {
            check_len("normals", normals.len(), n)?;
        }
        if !ignore.is_empty() {
            check_len("ignore_id", ignore.len(), n)?;
        }
        let s = unit("sun_direction", 0, sun_direction)?;
        let normals = normalise_all("normals", normals)?;
        check_finite_points("points", points)?;
        Ok((0..n)
            .into_par_iter()
            .with_min_len(64)
            .map(|i| {
                let o = match normals.get(i) {
                    Some(&nrm) => points[i] + nrm * RECEIVER_OFFSET.copysign(nrm.dot(s)),
                    None => points[i],
                };
                let ig = ignore.get(i).copied().flatten();
                !self.occluded_unit(o, s, 0.0, f64::INFINITY, ig)
            })
            .collect())
    }

    /// Sector-centre ray casting: for receiver `r` (point, unit normal), casts
    /// the directions `local_directions` given in the frame
    /// `(t, b, n) = (tangent_frame(n), n)` — one set of `S` shared by every
    /// receiver, or `R × S` (receiver-major) — and returns the occlusion mask,
    /// `R × S` receiver-major, `true` where something hides that direction.
    /// Rays leave from the point moved by [`RECEIVER_OFFSET`] along `+n`.
    pub fn sector_occlusion(
        &self,
        points: &[DVec3],
        normals: &[DVec3],
        ignore: &[Option<PrimitiveKey>],
        local_directions: &[DVec3],
        per_receiver: bool,
    ) -> Result<Vec<bool>> {
        let r = points.len();
        check_len("normals", normals.len(), r)?;
        if !ignore.is_empty() {
            check_len("ignore_id", ignore.len(), r)?;
        }
        let s = if per_receiver {
            if r == 0 {
                0
            } else if local_directions.len() % r != 0 {
                return Err(Error::parameter(
                    "directions",
                    format!(
                        "per-receiver directions must be R x S with R = {r}, got {} in all",
                        local_directions.len()
                    ),
                ));
            } else {
                local_directions.len() / r
            }
        } else {
            local_directions.len()
        };
        let local = normalise_all("directions", local_directions)?;
        let normals = normalise_all("normals", normals)?;
        check_finite_points("points", points)?;
        let mut out = vec![false; r * s];
        out.par_chunks_mut(s.max(1))
            .enumerate()
            .take(r)
            .for_each(|(i, row)| {
                let n = normals[i];
                let (t, b) = tangent_frame(n);
                let o = points[i] + n * RECEIVER_OFFSET;
                let ig = ignore.get(i).copied().flatten();
                let dirs = if per_receiver {
                    &local[i * s..(i + 1) * s]
                } else {
                    &local[..]
                };
                for (cell, l) in row.iter_mut().zip(dirs) {
                    let d = t * l.x + b * l.y + n * l.z;
                    *cell = self.occluded_unit(o, d, 0.0, f64::INFINITY, ig);
                }
            });
        Ok(out)
    }
}

fn check_t_range(t_min: f64, t_max: f64) -> Result<()> {
    if !(t_min >= 0.0 && t_min.is_finite()) {
        return Err(Error::parameter(
            "t_min",
            format!("must be a finite value >= 0 m, got {t_min}"),
        ));
    }
    if t_max <= t_min || t_max.is_nan() {
        return Err(Error::parameter(
            "t_max",
            format!("must be > t_min = {t_min} m (inf allowed), got {t_max}"),
        ));
    }
    Ok(())
}

fn normalise_all(name: &str, v: &[DVec3]) -> Result<Vec<DVec3>> {
    v.iter()
        .enumerate()
        .map(|(i, &d)| unit(name, i, d))
        .collect()
}

fn check_finite_points(name: &str, v: &[DVec3]) -> Result<()> {
    match v.iter().position(|p| !p.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::parameter(
            name,
            format!("entry {i} has a non-finite coordinate {}", v[i]),
        )),
    }
}

#[cfg(test)]
mod tests;
