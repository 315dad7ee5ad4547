//! The two exact intersectors of the ray caster: ray/triangle and ray/truncated cone.
//!
//! Both work in f64 on the scene's own coordinates (the BVH traverses in f32
//! with padded boxes and only culls; every hit distance comes from here).
//! A hit is reported only for `t_min < t < t_max`.

use crate::geometry::DVec3;

/// A triangle stored as a vertex and two edges (Möller and Trumbore's form).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle {
    pub v0: DVec3,
    pub e1: DVec3,
    pub e2: DVec3,
}

impl Triangle {
    /// The triangle with vertices `a`, `b`, `c` (counter-clockwise seen from its front).
    pub fn new(a: DVec3, b: DVec3, c: DVec3) -> Self {
        Triangle {
            v0: a,
            e1: b - a,
            e2: c - a,
        }
    }

    /// Its unit geometric normal `e1 x e2 / |e1 x e2|` (the front side).
    pub fn normal(&self) -> DVec3 {
        self.e1.cross(self.e2).normalize()
    }

    /// Twice its area [m^2].
    pub fn double_area(&self) -> f64 {
        self.e1.cross(self.e2).length()
    }

    /// Möller and Trumbore, "Fast, minimum storage ray-triangle intersection",
    /// J. Graphics Tools 2(1), 1997: solves `o + t d = v0 + u e1 + v e2` by
    /// Cramer's rule. Returns `(t, u, v)`; rays parallel to the plane (and so
    /// grazing rays in it) miss. Edges are inclusive (`u, v >= 0`, `u + v <= 1`),
    /// so a ray through a shared edge hits at least one of the two triangles.
    #[inline]
    pub fn intersect(&self, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<(f64, f64, f64)> {
        let (p, inv) = self.prepare(d)?;
        self.intersect_prepared(o, d, p, inv, t_min, t_max)
    }

    /// The part of [`Triangle::intersect`] that depends on the direction
    /// alone: `(d × e2, 1 / det)`, or `None` when `d` is parallel to the
    /// plane. Rays sharing `d` (a sun's shadow rays) compute it once.
    #[inline]
    pub fn prepare(&self, d: DVec3) -> Option<(DVec3, f64)> {
        self.prepare_with(d, self.edge_lengths())
    }

    /// `|e1| |e2|` [m^2], the direction-free factor of [`Triangle::prepare`]'s
    /// parallel threshold.
    #[inline]
    pub fn edge_lengths(&self) -> f64 {
        self.e1.length() * self.e2.length()
    }

    /// [`Triangle::prepare`] given `edges = self.edge_lengths()` (computed once
    /// for many directions).
    #[inline]
    pub fn prepare_with(&self, d: DVec3, edges: f64) -> Option<(DVec3, f64)> {
        let p = d.cross(self.e2);
        let det = self.e1.dot(p);
        // Parallel to the plane: relative to |e1||e2||d| so the test is scale free.
        let scale = edges * d.length();
        if det.abs() <= 1e-14 * scale {
            return None;
        }
        Some((p, 1.0 / det))
    }

    /// The rest of [`Triangle::intersect`], from [`Triangle::prepare`]'s `(p, inv)` for `d`.
    #[inline]
    pub fn intersect_prepared(
        &self,
        o: DVec3,
        d: DVec3,
        p: DVec3,
        inv: f64,
        t_min: f64,
        t_max: f64,
    ) -> Option<(f64, f64, f64)> {
        let s = o - self.v0;
        let u = s.dot(p) * inv;
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let q = s.cross(self.e1);
        let v = d.dot(q) * inv;
        if v < 0.0 || u + v > 1.0 {
            return None;
        }
        let t = self.e2.dot(q) * inv;
        (t > t_min && t < t_max).then_some((t, u, v))
    }
}

/// Which surface of a truncated cone a ray hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConeSurface {
    Lateral,
    BaseCap,
    TopCap,
}

/// A truncated cone (a branch segment): base centre, unit axis, length and the
/// radii at the base and the top. Equal radii make a cylinder, a top radius of
/// 0 a cone. The caps (discs at both ends) are optional.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruncatedCone {
    pub base: DVec3,
    pub axis: DVec3,
    pub length: f64,
    pub base_radius: f64,
    pub top_radius: f64,
    pub caps: bool,
}

/// One intersection of a ray with a truncated cone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConeHit {
    pub t: f64,
    pub surface: ConeSurface,
    /// Height of the hit along the axis, as a fraction of the length (0 base, 1 top).
    pub height: f64,
    /// Outward unit normal of the surface at the hit.
    pub normal: DVec3,
}

impl TruncatedCone {
    /// Radius slope `k = (r1 - r0) / L`: `r(z) = r0 + k z`.
    #[inline]
    fn slope(&self) -> f64 {
        (self.top_radius - self.base_radius) / self.length
    }

    /// The nearest hit with `t_min < t < t_max`, lateral surface or caps.
    ///
    /// Lateral surface: with `w = o - c`, the axial coordinate `z(t) = w·a + t d·a`
    /// and the radial parts `w⊥ = w - (w·a) a`, `d⊥ = d - (d·a) a`, the points of
    /// the quadric `|w⊥ + t d⊥|² = (r0 + k z(t))²` give `A t² + B t + C = 0` with
    /// `A = d⊥·d⊥ - k² (d·a)²`, `B = 2 (w⊥·d⊥ - k (r0 + k w·a) d·a)`,
    /// `C = w⊥·w⊥ - (r0 + k w·a)²`; roots are kept when `0 <= z <= L` (which
    /// also drops the mirrored nappe of a cone: `r(z) >= 0` there).
    /// Caps: the discs `z = 0`, `|w⊥| <= r0` and `z = L`, `|w⊥| <= r1`.
    pub fn intersect(&self, o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<ConeHit> {
        let a = self.axis;
        let k = self.slope();
        let w = o - self.base;
        let (wz, dz) = (w.dot(a), d.dot(a));
        let wp = w - a * wz;
        let dp = d - a * dz;
        let rw = self.base_radius + k * wz;
        let qa = dp.dot(dp) - k * k * dz * dz;
        let qb = 2.0 * (wp.dot(dp) - k * rw * dz);
        let qc = wp.dot(wp) - rw * rw;

        let mut best: Option<ConeHit> = None;
        let mut consider = |t: f64| {
            if !(t > t_min && t < t_max) || best.is_some_and(|b| b.t <= t) {
                return;
            }
            let z = wz + t * dz;
            if !(0.0..=self.length).contains(&z) {
                return;
            }
            // Outward normal of |q| - r(z) = 0: gradient q̂ - k a.
            let q = wp + dp * t;
            let qn = q.length();
            let radial = if qn > 0.0 {
                q / qn
            } else {
                // Exactly on the axis (the apex of a cone): any radial direction.
                crate::geometry::tangent_frame(a).0
            };
            best = Some(ConeHit {
                t,
                surface: ConeSurface::Lateral,
                height: z / self.length,
                normal: (radial - a * k).normalize(),
            });
        };
        // Roots of the quadric, in the cancellation-free form q = -(B + sign(B)√Δ)/2.
        let scale = d.length_squared();
        if qa.abs() > 1e-14 * scale {
            let disc = qb * qb - 4.0 * qa * qc;
            if disc >= 0.0 {
                let sq = disc.sqrt();
                let q = -0.5 * (qb + sq.copysign(qb));
                if q != 0.0 {
                    consider(q / qa);
                    consider(qc / q);
                } else {
                    // B = 0 and Δ = 0: a double root at 0.
                    consider(0.0);
                }
            }
        } else if qb != 0.0 {
            // A ray parallel to a generator line of the cone meets it once.
            consider(-qc / qb);
        }

        if self.caps && dz != 0.0 {
            for (z, r, surface, n) in [
                (0.0, self.base_radius, ConeSurface::BaseCap, -a),
                (self.length, self.top_radius, ConeSurface::TopCap, a),
            ] {
                if r <= 0.0 {
                    continue;
                }
                let t = (z - wz) / dz;
                if !(t > t_min && t < t_max) || best.is_some_and(|b| b.t <= t) {
                    continue;
                }
                if (wp + dp * t).length_squared() <= r * r {
                    best = Some(ConeHit {
                        t,
                        surface,
                        height: z / self.length,
                        normal: n,
                    });
                }
            }
        }
        best
    }

    /// An axis-aligned box that contains the whole segment (min, max).
    pub fn bounds(&self) -> (DVec3, DVec3) {
        // Each end disc of radius r with normal a spans r·√(1 - a_i²) along axis i.
        let a = self.axis;
        let ext = |r: f64| {
            DVec3::new(
                r * (1.0 - a.x * a.x).max(0.0).sqrt(),
                r * (1.0 - a.y * a.y).max(0.0).sqrt(),
                r * (1.0 - a.z * a.z).max(0.0).sqrt(),
            )
        };
        let top = self.base + a * self.length;
        let (e0, e1) = (ext(self.base_radius), ext(self.top_radius));
        (
            (self.base - e0).min(top - e1),
            (self.base + e0).max(top + e1),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> Triangle {
        Triangle::new(
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(2.0, 0.0, 1.0),
            DVec3::new(0.0, 2.0, 1.0),
        )
    }

    #[test]
    fn triangle_hand_computed_hit() {
        // From (0.5, 0.5, 0) straight up: t = 1, u = v = 0.25.
        let (t, u, v) = tri()
            .intersect(DVec3::new(0.5, 0.5, 0.0), DVec3::Z, 0.0, f64::INFINITY)
            .unwrap();
        assert!((t - 1.0).abs() < 1e-15 && (u - 0.25).abs() < 1e-15 && (v - 0.25).abs() < 1e-15);
        // Oblique: from (0, 0, -1) towards (0.4, 0.2, 1), direction (0.2, 0.1, 1): t = 2.
        let d = DVec3::new(0.2, 0.1, 1.0);
        let (t, u, v) = tri()
            .intersect(DVec3::new(0.0, 0.0, -1.0), d, 0.0, f64::INFINITY)
            .unwrap();
        assert!((t - 2.0).abs() < 1e-14 && (u - 0.2).abs() < 1e-14 && (v - 0.1).abs() < 1e-14);
        assert!((tri().normal() - DVec3::Z).length() < 1e-15);
    }

    #[test]
    fn triangle_misses_outside_behind_and_out_of_range() {
        let t = tri();
        // Outside the hypotenuse u + v > 1.
        assert!(t
            .intersect(DVec3::new(1.1, 1.0, 0.0), DVec3::Z, 0.0, 10.0)
            .is_none());
        // Behind the origin.
        assert!(t
            .intersect(DVec3::new(0.5, 0.5, 2.0), DVec3::Z, 0.0, 10.0)
            .is_none());
        // Beyond t_max and before t_min.
        assert!(t
            .intersect(DVec3::new(0.5, 0.5, 0.0), DVec3::Z, 0.0, 0.99)
            .is_none());
        assert!(t
            .intersect(DVec3::new(0.5, 0.5, 0.0), DVec3::Z, 1.01, 9.0)
            .is_none());
        // Backface rays hit as well (leaves are two sided).
        assert!(t
            .intersect(DVec3::new(0.5, 0.5, 2.0), -DVec3::Z, 0.0, 10.0)
            .is_some());
    }

    #[test]
    fn triangle_grazing_rays() {
        let t = tri();
        // In the plane of the triangle: parallel, a miss rather than a spurious hit.
        assert!(t
            .intersect(DVec3::new(-1.0, 0.5, 1.0), DVec3::X, 0.0, 10.0)
            .is_none());
        // Just above the plane, parallel: a miss.
        assert!(t
            .intersect(DVec3::new(-1.0, 0.5, 1.0 + 1e-9), DVec3::X, 0.0, 10.0)
            .is_none());
        // Nearly parallel (1e-6 rad) and crossing the plane inside: a hit at the exact t.
        let d = DVec3::new(1.0, 0.0, 1e-6);
        let (tt, _, _) = t
            .intersect(DVec3::new(-0.5, 0.5, 1.0 - 1e-6), d, 0.0, 10.0)
            .unwrap();
        assert!((tt - 1.0).abs() < 1e-9);
        // Through a vertex and along an edge are hits (inclusive edges).
        assert!(t
            .intersect(DVec3::new(2.0, 0.0, 0.0), DVec3::Z, 0.0, 10.0)
            .is_some());
        assert!(t
            .intersect(DVec3::new(1.0, 1.0, 0.0), DVec3::Z, 0.0, 10.0)
            .is_some());
    }

    fn cone(r0: f64, r1: f64, caps: bool) -> TruncatedCone {
        TruncatedCone {
            base: DVec3::new(0.0, 0.0, 1.0),
            axis: DVec3::Z,
            length: 2.0,
            base_radius: r0,
            top_radius: r1,
            caps,
        }
    }

    #[test]
    fn cylinder_hand_computed_hits() {
        let c = cone(0.5, 0.5, false);
        // From x = -2 at height z = 2 along +x: enters at x = -0.5 (t = 1.5), normal -x.
        let h = c
            .intersect(DVec3::new(-2.0, 0.0, 2.0), DVec3::X, 0.0, f64::INFINITY)
            .unwrap();
        assert!((h.t - 1.5).abs() < 1e-14);
        assert!((h.normal + DVec3::X).length() < 1e-14);
        assert!((h.height - 0.5).abs() < 1e-14 && h.surface == ConeSurface::Lateral);
        // Off-centre chord y = 0.3: x = -0.4, t = 1.6.
        let h = c
            .intersect(DVec3::new(-2.0, 0.3, 2.0), DVec3::X, 0.0, f64::INFINITY)
            .unwrap();
        assert!((h.t - 1.6).abs() < 1e-14);
        // Above the top (z = 3.5) and below the base: a miss, the quadric is clipped.
        assert!(c
            .intersect(DVec3::new(-2.0, 0.0, 3.5), DVec3::X, 0.0, 9.0)
            .is_none());
        assert!(c
            .intersect(DVec3::new(-2.0, 0.0, 0.5), DVec3::X, 0.0, 9.0)
            .is_none());
        // Along the axis without caps the open tube is not hit; with caps it is.
        let o = DVec3::new(0.0, 0.0, -1.0);
        assert!(c.intersect(o, DVec3::Z, 0.0, 9.0).is_none());
        let h = cone(0.5, 0.5, true)
            .intersect(o, DVec3::Z, 0.0, 9.0)
            .unwrap();
        assert!((h.t - 2.0).abs() < 1e-14 && h.surface == ConeSurface::BaseCap);
        assert!((h.normal + DVec3::Z).length() < 1e-15);
    }

    #[test]
    fn cone_with_zero_top_radius() {
        // Base radius 1 at z = 1, apex at z = 3: r(z') = 1 - z'/2.
        let c = cone(1.0, 0.0, false);
        // Horizontal ray at z = 2 (r = 0.5) from x = -3: t = 2.5.
        let h = c
            .intersect(DVec3::new(-3.0, 0.0, 2.0), DVec3::X, 0.0, f64::INFINITY)
            .unwrap();
        assert!((h.t - 2.5).abs() < 1e-14);
        // Outward normal of the cone side: (-1, 0, k_perp) with slope 1/2 -> (-2, 0, 1)/√5.
        let expect = DVec3::new(-2.0, 0.0, 1.0).normalize();
        assert!((h.normal - expect).length() < 1e-14);
        // Above the apex: the mirrored nappe of the quadric is not a hit.
        assert!(c
            .intersect(DVec3::new(-3.0, 0.0, 3.5), DVec3::X, 0.0, 9.0)
            .is_none());
        // Straight down the axis from above, onto the apex: t = 1 (the apex, z = 3).
        let h = c
            .intersect(DVec3::new(0.0, 0.0, 4.0), -DVec3::Z, 0.0, 9.0)
            .unwrap();
        assert!((h.t - 1.0).abs() < 1e-7);
        // A ray parallel to a generator line (A = 0, the linear case): the
        // generator runs from (1, 0, 1) to (0, 0, 3), direction g = (-1, 0, 2)/√5.
        // From (0.5, 0, 1) along g, x = 0.5 - s, z' = 2 s meets the opposite
        // generator x = -(1 - s) at s = 0.75: t = 0.75 √5, point (-0.25, 0, 2.5).
        let g = DVec3::new(-1.0, 0.0, 2.0).normalize();
        let h = c.intersect(DVec3::new(0.5, 0.0, 1.0), g, 0.0, 9.0).unwrap();
        assert!((h.t - 0.75 * 5f64.sqrt()).abs() < 1e-12, "{}", h.t);
    }

    #[test]
    fn rays_from_inside_cones_hit_the_exit_wall() {
        // From the axis of a truncated cone r0 = 1, r1 = 0.5 at z' = 1 (r = 0.75).
        let c = cone(1.0, 0.5, true);
        let h = c
            .intersect(DVec3::new(0.0, 0.0, 2.0), DVec3::Y, 0.0, f64::INFINITY)
            .unwrap();
        assert!((h.t - 0.75).abs() < 1e-14 && h.surface == ConeSurface::Lateral);
        // Up the axis from inside: the top cap at z = 3, t = 1.
        let h = c
            .intersect(DVec3::new(0.0, 0.0, 2.0), DVec3::Z, 0.0, f64::INFINITY)
            .unwrap();
        assert!((h.t - 1.0).abs() < 1e-14 && h.surface == ConeSurface::TopCap);
        // An oblique ray from inside meets exactly one wall point on the surface.
        let d = DVec3::new(0.3, -0.8, 0.2).normalize();
        let h = c.intersect(DVec3::new(0.1, 0.2, 1.5), d, 0.0, 9.0).unwrap();
        let p = DVec3::new(0.1, 0.2, 1.5) + d * h.t;
        let rz = 1.0 - 0.25 * (p.z - 1.0);
        assert!(((p.x * p.x + p.y * p.y).sqrt() - rz).abs() < 1e-12);
    }

    #[test]
    fn tilted_cone_agrees_with_its_implicit_equation() {
        let axis = DVec3::new(0.3, -0.2, 0.9).normalize();
        let c = TruncatedCone {
            base: DVec3::new(0.5, -1.0, 0.2),
            axis,
            length: 1.7,
            base_radius: 0.4,
            top_radius: 0.15,
            caps: true,
        };
        let mut hits = 0;
        for i in 0..200 {
            let f = i as f64;
            let o = DVec3::new(
                3.0 * (f * 0.7).cos(),
                3.0 * (f * 0.3).sin(),
                1.0 + (f * 1.3).sin(),
            );
            let target = c.base + axis * (c.length * ((f * 0.37).sin() * 0.5 + 0.5));
            let target = target + DVec3::new((f * 2.1).cos(), (f * 1.7).sin(), 0.0) * 0.3;
            let d = (target - o).normalize();
            if let Some(h) = c.intersect(o, d, 0.0, f64::INFINITY) {
                hits += 1;
                let p = o + d * h.t;
                let z = (p - c.base).dot(axis);
                let r = (p - c.base - axis * z).length();
                if h.surface == ConeSurface::Lateral {
                    assert!((r - (0.4 + (0.15 - 0.4) * z / 1.7)).abs() < 1e-12);
                } else {
                    assert!(r <= 0.4 && (z.abs() < 1e-12 || (z - 1.7).abs() < 1e-12));
                }
                assert!((-1e-12..=1.7 + 1e-12).contains(&z));
                assert!(
                    h.normal.dot(d) < 0.0,
                    "the first hit from outside faces the ray"
                );
            }
        }
        assert!(hits > 50, "{hits}");
        let (lo, hi) = c.bounds();
        for z in [0.0, 1.7] {
            for k in 0..16 {
                let (t, b) = crate::geometry::tangent_frame(axis);
                let ang = k as f64 * std::f64::consts::TAU / 16.0;
                let r = if z == 0.0 { 0.4 } else { 0.15 };
                let p = c.base + axis * z + (t * ang.cos() + b * ang.sin()) * r;
                assert!(p.cmpge(lo - 1e-12).all() && p.cmple(hi + 1e-12).all());
            }
        }
    }
}
