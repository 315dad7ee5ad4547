//! The polar plane: form factors from rings and sectors of equal form factor
//! (paper §2.2, after Vivó et al. 2001).
//!
//! A plane at unit distance above a receiving point, parallel to it, is cut
//! into `n` rings and `m` equal-angle sectors per ring. The form factor from
//! the point to a disk of radius `r` on that plane is `r^2 / (1 + r^2)`, so
//! ring `k` (0-based) with outer radius `sqrt((k + 1) / (n - k - 1))` (the
//! last ring reaching to infinity) holds form factor exactly `1/n`, and each
//! of its sectors `1/(n m)`. A sector's centre lies on its mid-angle ray at
//! radius `sqrt((k + 1/2) / (n - k - 1/2))`, the circle that halves the
//! sector's form factor.
//!
//! Everything is expressed in the receiver's local frame: receiver at the
//! origin, normal `+z`, sector angles measured from local `+x` (the `t` of
//! [`crate::geometry::tangent_frame`]) towards local `+y` (its `b`).
//!
//! The form factor of a polygon is the number of sector centres inside its
//! central projection onto the plane, times `1/(n m)`, after clipping away
//! what lies behind the receiver's tangent plane. The test runs only over the
//! rings and sector angles that the projection can reach (the paper's ring
//! range, plus the angular range), and it is done in homogeneous coordinates
//! (signs of triple products) so that clipped vertices, whose projections go
//! towards infinity, never need dividing out.

use std::f64::consts::{PI, TAU};

use crate::error::{Error, Result};
use crate::geometry::DVec3;
use crate::plant::MAX_LEAF_WARP;

/// Largest ring and sector counts a plane may have.
pub const MAX_RINGS: usize = 4096;
/// See [`MAX_RINGS`].
pub const MAX_SECTORS: usize = 4096;
/// Largest total number of sectors (n * m): 2^22.
pub const MAX_CELLS: usize = 1 << 22;

/// Form factor from the receiver to a disk of radius `r` on the unit plane: `r^2 / (1 + r^2)`.
#[inline]
pub fn disk_form_factor(r: f64) -> f64 {
    if r.is_infinite() {
        1.0
    } else {
        r * r / (1.0 + r * r)
    }
}

/// The polar plane of `rings x sectors` cells of equal form factor.
#[derive(Debug, Clone)]
pub struct PolarPlane {
    rings: usize,
    sectors: usize,
    ring_radii: Vec<f64>,
    center_radii: Vec<f64>,
    /// Sector-centre points on the plane z = 1, ring-major: `(r cos a, r sin a, 1)`.
    centers: Vec<DVec3>,
}

/// Ring and angular ranges a projected polygon can reach.
struct Ranges {
    ring_lo: usize,
    ring_hi: usize,
    /// Sector indices `j_lo ..= j_hi`, taken modulo m (may start below 0).
    j_lo: i64,
    j_hi: i64,
}

impl PolarPlane {
    /// A plane of `rings` rings (1 ..= 4096) and `sectors` sectors per ring (1 ..= 4096),
    /// with at most 2^22 cells in all.
    pub fn new(rings: usize, sectors: usize) -> Result<Self> {
        if !(1..=MAX_RINGS).contains(&rings) {
            return Err(Error::parameter(
                "rings",
                format!("must lie in [1, {MAX_RINGS}], got {rings}"),
            ));
        }
        if !(1..=MAX_SECTORS).contains(&sectors) {
            return Err(Error::parameter(
                "sectors",
                format!("must lie in [1, {MAX_SECTORS}], got {sectors}"),
            ));
        }
        if rings * sectors > MAX_CELLS {
            return Err(Error::parameter(
                "rings",
                format!("rings * sectors must be at most {MAX_CELLS}, got {rings} * {sectors}"),
            ));
        }
        let n = rings as f64;
        // Ring k's outer radius: F(r) = (k+1)/n  =>  r = sqrt((k+1)/(n-k-1)).
        let ring_radii: Vec<f64> = (0..rings)
            .map(|k| {
                if k + 1 == rings {
                    f64::INFINITY
                } else {
                    ((k as f64 + 1.0) / (n - k as f64 - 1.0)).sqrt()
                }
            })
            .collect();
        // Centre circle: F(r) = (k + 1/2)/n.
        let center_radii: Vec<f64> = (0..rings)
            .map(|k| ((k as f64 + 0.5) / (n - k as f64 - 0.5)).sqrt())
            .collect();
        let mut centers = Vec::with_capacity(rings * sectors);
        for &r in &center_radii {
            for j in 0..sectors {
                let a = Self::mid_angle_of(j, sectors);
                centers.push(DVec3::new(r * a.cos(), r * a.sin(), 1.0));
            }
        }
        Ok(PolarPlane {
            rings,
            sectors,
            ring_radii,
            center_radii,
            centers,
        })
    }

    fn mid_angle_of(j: usize, m: usize) -> f64 {
        TAU * (j as f64 + 0.5) / m as f64
    }

    /// Number of rings n.
    pub fn rings(&self) -> usize {
        self.rings
    }

    /// Number of sectors per ring m.
    pub fn sectors(&self) -> usize {
        self.sectors
    }

    /// Number of cells n * m.
    pub fn len(&self) -> usize {
        self.rings * self.sectors
    }

    /// Always false: a plane has at least one cell.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Form factor of each cell, 1 / (n m).
    pub fn cell_form_factor(&self) -> f64 {
        1.0 / self.len() as f64
    }

    /// Outer radius of each ring on the unit plane; the last is infinite.
    pub fn ring_radii(&self) -> &[f64] {
        &self.ring_radii
    }

    /// Radius of each ring's centre circle on the unit plane.
    pub fn center_radii(&self) -> &[f64] {
        &self.center_radii
    }

    /// Mid angle of sector `j` [rad], from local +x towards +y.
    pub fn mid_angle(&self, j: usize) -> f64 {
        Self::mid_angle_of(j, self.sectors)
    }

    /// Unit direction (local frame) of the centre of cell `index` (ring-major: ring * m + sector).
    pub fn sector_direction(&self, index: usize) -> DVec3 {
        self.centers[index].normalize()
    }

    /// All sector-centre directions (local frame, unit vectors), ring-major.
    pub fn sector_directions(&self) -> Vec<DVec3> {
        self.centers.iter().map(|c| c.normalize()).collect()
    }

    /// The cell (ring, sector) that local direction `d` passes through, or
    /// `None` when `d` does not point above the tangent plane (`z <= 0`).
    pub fn sector_of(&self, d: DVec3) -> Option<(usize, usize)> {
        if d.z <= 0.0 || !d.is_finite() {
            return None;
        }
        // The same ray with its largest component in [1, 2), so that the
        // squares below neither underflow nor overflow.
        let d = d * power_of_two_unit(d.abs().max_element());
        // Form factor of the disk through d: r^2/(1+r^2) = sin^2 of the polar angle.
        let h2 = d.x * d.x + d.y * d.y;
        let f = h2 / (h2 + d.z * d.z);
        let ring = ((f * self.rings as f64) as usize).min(self.rings - 1);
        let a = d.y.atan2(d.x).rem_euclid(TAU);
        let sector = ((a / TAU * self.sectors as f64) as usize).min(self.sectors - 1);
        Some((ring, sector))
    }

    /// Marks into `mask` (one entry per cell, ring-major) every cell whose
    /// centre lies inside the central projection of `polygon` (local frame,
    /// receiver at the origin, normal +z), after clipping what lies behind the
    /// tangent plane. Returns how many cells were newly marked. The polygon
    /// may be given in either vertex order and need not be convex.
    pub fn cover(&self, polygon: &[DVec3], mask: &mut [bool]) -> Result<usize> {
        self.cover_with(polygon, mask, &mut CoverScratch::default())
    }

    /// [`PolarPlane::cover`] reusing `scratch`'s buffers: no allocation per
    /// polygon once they have grown (for the many occluders of many leaves).
    pub fn cover_with(
        &self,
        polygon: &[DVec3],
        mask: &mut [bool],
        scratch: &mut CoverScratch,
    ) -> Result<usize> {
        check_polygon(polygon)?;
        if mask.len() != self.len() {
            return Err(Error::parameter(
                "mask",
                format!(
                    "must have rings * sectors = {} entries, got {}",
                    self.len(),
                    mask.len()
                ),
            ));
        }
        clip_into(polygon, &mut scratch.clipped);
        if scratch.clipped.len() < 3 {
            return Ok(0);
        }
        let clipped = &scratch.clipped;
        edge_normals_into(clipped, &mut scratch.normals);
        let edges = Edges {
            vertices: clipped,
            normals: &scratch.normals,
        };
        let r = self.ranges(clipped, &edges);
        let m = self.sectors as i64;
        let mut marked = 0;
        for ring in r.ring_lo..=r.ring_hi {
            let row = ring * self.sectors;
            for j in r.j_lo..=r.j_hi {
                let cell = row + j.rem_euclid(m) as usize;
                if !mask[cell] && edges.winding(self.centers[cell]) != 0 {
                    mask[cell] = true;
                    marked += 1;
                }
            }
        }
        Ok(marked)
    }

    /// The polar-plane form factor of `polygon`: cells covered times 1/(n m).
    pub fn form_factor(&self, polygon: &[DVec3]) -> Result<f64> {
        let mut mask = vec![false; self.len()];
        let count = self.cover(polygon, &mut mask)?;
        Ok(count as f64 / self.len() as f64)
    }

    /// The ring and angular ranges a clipped polygon's projection can reach.
    fn ranges(&self, clipped: &[DVec3], edges: &Edges) -> Ranges {
        let n = self.rings as f64;
        let m = self.sectors as f64;
        let all = Ranges {
            ring_lo: 0,
            ring_hi: self.rings - 1,
            j_lo: 0,
            j_hi: self.sectors as i64 - 1,
        };
        // Outermost ring: the farthest projected vertex (by its disk form factor).
        let f_max = clipped
            .iter()
            .map(|v| {
                let h2 = v.x * v.x + v.y * v.y;
                h2 / (h2 + v.z * v.z)
            })
            .fold(0.0, f64::max);
        let ring_hi = ((f_max * n) as usize).min(self.rings - 1);
        // A projection that contains the centre reaches ring 0 and all angles.
        if edges.winding(DVec3::Z) != 0 {
            return Ranges { ring_hi, ..all };
        }
        // Innermost ring: the boundary's nearest point to the centre (on an
        // edge, not necessarily at a vertex), on the plane z = 1.
        let mut r_min = f64::INFINITY;
        for (i, a) in clipped.iter().enumerate() {
            let b = clipped[(i + 1) % clipped.len()];
            let pa = (a.x / a.z, a.y / a.z);
            let pb = (b.x / b.z, b.y / b.z);
            let e = (pb.0 - pa.0, pb.1 - pa.1);
            let len2 = e.0 * e.0 + e.1 * e.1;
            let t = if len2 > 0.0 {
                (-(pa.0 * e.0 + pa.1 * e.1) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let p = (pa.0 + t * e.0, pa.1 + t * e.1);
            r_min = r_min.min((p.0 * p.0 + p.1 * p.1).sqrt());
        }
        // The centre on the boundary itself: angles are ambiguous, take all.
        if r_min < 1e-12 {
            return Ranges { ring_hi, ..all };
        }
        let f_min = disk_form_factor(r_min);
        let ring_lo = ((f_min * n - 1e-9).max(0.0) as usize).min(ring_hi);
        // Angular range: unwrap the vertices' angles edge by edge (each edge of
        // a projection that misses the centre turns by less than pi).
        let a0 = clipped[0].y.atan2(clipped[0].x);
        let (mut acc, mut lo, mut hi) = (0.0_f64, 0.0_f64, 0.0_f64);
        for (i, a) in clipped.iter().enumerate() {
            let b = clipped[(i + 1) % clipped.len()];
            acc += (a.x * b.y - a.y * b.x).atan2(a.x * b.x + a.y * b.y);
            lo = lo.min(acc);
            hi = hi.max(acc);
        }
        if hi - lo >= TAU - 1e-9 {
            return Ranges {
                ring_lo,
                ring_hi,
                ..all
            };
        }
        // Sectors whose mid angle 2 pi (j + 1/2)/m lies in [a0 + lo, a0 + hi],
        // widened by one on each side against rounding.
        let j_lo = (((a0 + lo) / TAU * m - 0.5).ceil() as i64) - 1;
        let j_hi = (((a0 + hi) / TAU * m - 0.5).floor() as i64) + 1;
        if j_hi - j_lo + 1 >= self.sectors as i64 {
            return Ranges {
                ring_lo,
                ring_hi,
                ..all
            };
        }
        Ranges {
            ring_lo,
            ring_hi,
            j_lo,
            j_hi,
        }
    }

    /// Every cell tested, no range restriction: the reference for the ranges.
    #[cfg(test)]
    fn cover_all_cells(&self, polygon: &[DVec3]) -> Vec<bool> {
        let clipped = clip_to_front(polygon);
        if clipped.len() < 3 {
            return vec![false; self.len()];
        }
        let mut normals = Vec::new();
        edge_normals_into(&clipped, &mut normals);
        let edges = Edges {
            vertices: &clipped,
            normals: &normals,
        };
        self.centers
            .iter()
            .map(|&c| edges.winding(c) != 0)
            .collect()
    }
}

/// The edges of a clipped polygon (all vertices with z > 0), prepared for the
/// homogeneous point-in-projection test.
struct Edges<'a> {
    vertices: &'a [DVec3],
    /// `a x b` for each edge a -> b: the sign of `c . (a x b)` is the side of the
    /// projected point c relative to the projected edge.
    normals: &'a [DVec3],
}

/// Reusable buffers of [`PolarPlane::cover_with`].
#[derive(Debug, Clone, Default)]
pub struct CoverScratch {
    clipped: Vec<DVec3>,
    normals: Vec<DVec3>,
}

/// `a x b` of every edge a -> b of `vertices` into `out`.
fn edge_normals_into(vertices: &[DVec3], out: &mut Vec<DVec3>) {
    let k = vertices.len();
    out.clear();
    out.extend((0..k).map(|i| vertices[i].cross(vertices[(i + 1) % k])));
}

impl Edges<'_> {
    /// Winding number of the projection around the projection of point `c` (c.z > 0).
    ///
    /// The crossing rule on the plane z = 1 (a' = a / a.z), written without
    /// the division: `a'.y <= c'.y` becomes `a.y * c.z <= c.y * a.z`, and the
    /// orientation of (a', b', c') has the sign of `c . (a x b)` because every
    /// z is positive.
    #[inline]
    fn winding(&self, c: DVec3) -> i32 {
        let k = self.vertices.len();
        let mut w = 0;
        for i in 0..k {
            let a = self.vertices[i];
            let b = self.vertices[(i + 1) % k];
            let a_below = a.y * c.z <= c.y * a.z;
            let b_below = b.y * c.z <= c.y * b.z;
            if a_below != b_below {
                let side = c.dot(self.normals[i]);
                if a_below && side > 0.0 {
                    w += 1;
                } else if !a_below && side < 0.0 {
                    w -= 1;
                }
            }
        }
        w
    }
}

/// Refuses polygons with fewer than 3 vertices, a non-finite coordinate, or
/// a vertex farther from the polygon's best-fit plane than [`MAX_LEAF_WARP`]
/// of its size (the flatness a plant's given leaves must have).
///
/// The plane is the one through the vertices' mean normal to their Newell
/// vector area `A`; the size is `sqrt(|A|)`. Under the limit the form factor
/// is that of the surface the polygon's edges bound, however it is filled in
/// (Lambert's contour integral depends on the boundary only, Stokes), as
/// long as the receiver sees no part of it from behind: either triangulation
/// of a warped quad gives the same. Past it, which surface is meant becomes
/// a guess, so it is refused. Rounding (float32 coordinates, a rotation)
/// stays far below. A polygon of no area has no plane and is not checked.
pub fn check_polygon(polygon: &[DVec3]) -> Result<()> {
    if polygon.len() < 3 {
        return Err(Error::parameter(
            "polygon",
            format!("needs at least 3 vertices, got {}", polygon.len()),
        ));
    }
    if let Some(i) = polygon.iter().position(|v| !v.is_finite()) {
        return Err(Error::parameter(
            "polygon",
            format!("vertex {i} is not finite: {:?}", polygon[i].to_array()),
        ));
    }
    check_flat(polygon)
}

/// The flatness part of [`check_polygon`], in coordinates scaled by a power
/// of two (exact) so that a polygon of any length unit is judged alike.
fn check_flat(polygon: &[DVec3]) -> Result<()> {
    let scale = polygon
        .iter()
        .map(|v| v.abs().max_element())
        .fold(0.0, f64::max);
    let unit = power_of_two_unit(scale);
    let k = polygon.len();
    let mean = polygon.iter().map(|&v| v * unit).sum::<DVec3>() / k as f64;
    let at = |i: usize| polygon[i % k] * unit - mean;
    let area = (0..k).map(|i| at(i).cross(at(i + 1))).sum::<DVec3>() * 0.5;
    let size2 = area.length();
    if size2 == 0.0 {
        return Ok(());
    }
    let (normal, size) = (area / size2, size2.sqrt());
    for i in 0..k {
        let off = at(i).dot(normal).abs();
        if off > MAX_LEAF_WARP * size {
            return Err(Error::parameter(
                "polygon",
                format!(
                    "is not flat: vertex {i} lies {:.3e} from its best-fit plane, more than {} % \
                     of its size ({:.3e}; lengths in the polygon's unit); split it into flat \
                     polygons (triangles)",
                    off / unit,
                    100.0 * MAX_LEAF_WARP,
                    size / unit
                ),
            ));
        }
    }
    Ok(())
}

/// The part of `polygon` strictly in front of the receiver's tangent plane:
/// Sutherland-Hodgman clipping against `z >= eps`, with `eps` a tiny fraction
/// (1e-9) of the polygon's size, so every kept vertex projects to a finite point.
///
/// The vertices come back multiplied by a power of two that brings the
/// largest coordinate into [1, 2): exact, the same rays, and it keeps the
/// products of coordinates (cross products, lengths) from underflowing or
/// overflowing, so a form factor does not depend on the length unit.
pub fn clip_to_front(polygon: &[DVec3]) -> Vec<DVec3> {
    let mut out = Vec::with_capacity(polygon.len() + 2);
    clip_into(polygon, &mut out);
    out
}

/// `2^-e` with `e` the exponent of `scale` (> 0; clamped so that `2^-e` is
/// finite), 1 for 0: multiplying by it is exact and brings `scale` into [1, 2).
pub(crate) fn power_of_two_unit(scale: f64) -> f64 {
    if scale > 0.0 {
        2f64.powi(-(scale.log2().floor().clamp(-1022.0, 1023.0) as i32))
    } else {
        1.0
    }
}

/// [`clip_to_front`] into a reused buffer.
fn clip_into(polygon: &[DVec3], out: &mut Vec<DVec3>) {
    out.clear();
    let scale = polygon
        .iter()
        .map(|v| v.abs().max_element())
        .fold(0.0, f64::max);
    let unit = power_of_two_unit(scale);
    let eps = 1e-9 * (scale * unit);
    let k = polygon.len();
    for i in 0..k {
        let a = polygon[i] * unit;
        let b = polygon[(i + 1) % k] * unit;
        let a_in = a.z >= eps;
        let b_in = b.z >= eps;
        if a_in {
            out.push(a);
        }
        if a_in != b_in {
            let t = (eps - a.z) / (b.z - a.z);
            let mut p = a + (b - a) * t;
            p.z = eps;
            out.push(p);
        }
    }
}

/// The exact point-to-polygon form factor (Lambert's formula) of `polygon`
/// (local frame, receiver at the origin, normal +z), after the same clipping
/// as [`PolarPlane::form_factor`]:
/// `F = 1/(2 pi) |sum_i beta_i (n . (r_i x r_{i+1}) / |r_i x r_{i+1}|)|`,
/// with `beta_i` the angle between `r_i` and `r_{i+1}`. Either vertex order
/// gives the same value.
pub fn polygon_form_factor(polygon: &[DVec3]) -> Result<f64> {
    check_polygon(polygon)?;
    let clipped = clip_to_front(polygon);
    if clipped.len() < 3 {
        return Ok(0.0);
    }
    let k = clipped.len();
    let mut sum = 0.0;
    for i in 0..k {
        let a = clipped[i];
        let b = clipped[(i + 1) % k];
        let c = a.cross(b);
        let len = c.length();
        if len > 0.0 {
            let beta = len.atan2(a.dot(b));
            sum += beta * c.z / len;
        }
    }
    Ok((sum / (2.0 * PI)).abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniform numbers in [0, 1) from a small deterministic generator.
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn square(cx: f64, cy: f64, h: f64, half: f64) -> Vec<DVec3> {
        vec![
            DVec3::new(cx - half, cy - half, h),
            DVec3::new(cx + half, cy - half, h),
            DVec3::new(cx + half, cy + half, h),
            DVec3::new(cx - half, cy + half, h),
        ]
    }

    fn disk(r: f64, k: usize) -> Vec<DVec3> {
        (0..k)
            .map(|i| {
                let a = TAU * i as f64 / k as f64;
                DVec3::new(r * a.cos(), r * a.sin(), 1.0)
            })
            .collect()
    }

    /// A random planar quad: a rectangle of random size, orientation and position.
    fn random_quad(rng: &mut Lcg, size: f64) -> Vec<DVec3> {
        let centre = DVec3::new(
            4.0 * rng.next() - 2.0,
            4.0 * rng.next() - 2.0,
            2.0 * rng.next() - 0.3,
        );
        let u = DVec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5).normalize();
        let w = DVec3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5);
        let v = (w - u * w.dot(u)).normalize();
        let (a, b) = (size * (0.5 + rng.next()), size * (0.5 + rng.next()));
        vec![
            centre - u * a - v * b,
            centre + u * a - v * b,
            centre + u * a + v * b,
            centre - u * a + v * b,
        ]
    }

    /// Does the ray from the origin along `d` hit the planar convex `polygon`?
    fn ray_hits(d: DVec3, polygon: &[DVec3]) -> bool {
        let n = (polygon[1] - polygon[0]).cross(polygon[2] - polygon[0]);
        let denom = n.dot(d);
        if denom.abs() < 1e-300 {
            return false;
        }
        let t = n.dot(polygon[0]) / denom;
        if t <= 0.0 {
            return false;
        }
        let p = d * t;
        let k = polygon.len();
        let signs: Vec<f64> = (0..k)
            .map(|i| {
                (polygon[(i + 1) % k] - polygon[i])
                    .cross(p - polygon[i])
                    .dot(n)
            })
            .collect();
        signs.iter().all(|&s| s >= 0.0) || signs.iter().all(|&s| s <= 0.0)
    }

    /// Monte Carlo form factor: the fraction of cosine-weighted directions
    /// (Malley's method) whose ray hits the polygon, unclipped.
    fn monte_carlo(polygon: &[DVec3], samples: usize, seed: u64) -> f64 {
        let mut rng = Lcg(seed);
        let mut hits = 0;
        for _ in 0..samples {
            let r = rng.next().sqrt();
            let a = TAU * rng.next();
            let d = DVec3::new(r * a.cos(), r * a.sin(), (1.0 - r * r).max(0.0).sqrt());
            if ray_hits(d, polygon) {
                hits += 1;
            }
        }
        hits as f64 / samples as f64
    }

    #[test]
    fn rings_have_equal_form_factor_and_centres_halve_them() {
        let plane = PolarPlane::new(32, 64).unwrap();
        let mut inner = 0.0;
        for k in 0..32 {
            let outer = disk_form_factor(plane.ring_radii()[k]);
            assert!((outer - inner - 1.0 / 32.0).abs() < 1e-14, "ring {k}");
            let centre = disk_form_factor(plane.center_radii()[k]);
            assert!((centre - inner - 0.5 / 32.0).abs() < 1e-14);
            inner = outer;
        }
        assert!(plane.ring_radii()[31].is_infinite());
        assert!((inner - 1.0).abs() < 1e-15);
    }

    #[test]
    fn cosine_weighted_directions_fill_cells_evenly() {
        // Independent check of equal form factors: cosine-weighted directions
        // land in each ring with probability 1/n and each sector 1/m.
        let plane = PolarPlane::new(8, 16).unwrap();
        let mut rng = Lcg(3);
        let samples = 400_000;
        let mut rings = [0usize; 8];
        let mut sectors = [0usize; 16];
        for _ in 0..samples {
            let r = rng.next().sqrt();
            let a = TAU * rng.next();
            let d = DVec3::new(r * a.cos(), r * a.sin(), (1.0 - r * r).sqrt());
            let (ring, s) = plane.sector_of(d).unwrap();
            rings[ring] += 1;
            sectors[s] += 1;
        }
        for c in rings {
            let p = c as f64 / samples as f64;
            assert!((p - 1.0 / 8.0).abs() < 4.0 * (0.125 * 0.875 / samples as f64).sqrt() + 1e-4);
        }
        for c in sectors {
            let p = c as f64 / samples as f64;
            assert!(
                (p - 1.0 / 16.0).abs() < 4.0 * (0.0625 * 0.9375 / samples as f64).sqrt() + 1e-4
            );
        }
    }

    #[test]
    fn sector_centres_lie_in_their_own_cells() {
        let plane = PolarPlane::new(16, 24).unwrap();
        for i in 0..plane.len() {
            let d = plane.sector_direction(i);
            assert!((d.length() - 1.0).abs() < 1e-14);
            assert_eq!(plane.sector_of(d), Some((i / 24, i % 24)));
        }
        assert_eq!(plane.sector_of(DVec3::new(1.0, 0.0, 0.0)), None);
        assert_eq!(plane.sector_of(DVec3::new(0.0, 0.0, -1.0)), None);
    }

    #[test]
    fn whole_plane_sums_to_one() {
        // A square reaching far beyond the outermost centre covers every cell,
        // and the analytic value of a huge square tends to 1.
        let plane = PolarPlane::new(32, 64).unwrap();
        let big = square(0.0, 0.0, 1.0, 1e6);
        assert_eq!(plane.form_factor(&big).unwrap(), 1.0);
        assert!((polygon_form_factor(&big).unwrap() - 1.0).abs() < 1e-6);
        let mut mask = vec![false; plane.len()];
        assert_eq!(plane.cover(&big, &mut mask).unwrap(), plane.len());
        // Covering again marks nothing new.
        assert_eq!(plane.cover(&big, &mut mask).unwrap(), 0);
    }

    #[test]
    fn coaxial_unit_square_has_the_analytic_value() {
        // Half-width 1 at unit height: 4 * (1/(2 pi)) * 2 * atan(1/sqrt 2)/sqrt 2 = 0.5541264.
        let exact = 2.0 / (PI * 2f64.sqrt()) * (1.0 / 2f64.sqrt()).atan() * 2.0;
        assert!((exact - 0.5541264).abs() < 1e-7);
        let sq = square(0.0, 0.0, 1.0, 1.0);
        assert!((polygon_form_factor(&sq).unwrap() - 0.5541264).abs() < 1e-7);
        let plane = PolarPlane::new(256, 512).unwrap();
        assert!((plane.form_factor(&sq).unwrap() - 0.5541264).abs() < 2e-3);
    }

    #[test]
    fn form_factor_does_not_depend_on_the_length_unit() {
        // A unit square at unit height with a corner above the receiver:
        // the corner formula of a parallel rectangle with X = Y = 1 gives
        // F = 2 * (1/(2 pi)) * atan(1/sqrt 2)/sqrt 2 = 0.1385316060.
        let s2 = 2f64.sqrt();
        let exact = 2.0 / (2.0 * PI) * (1.0 / s2).atan() / s2;
        assert!((exact - 0.138_531_606).abs() < 1e-9);
        let corner = [
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(1.0, 0.0, 1.0),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(0.0, 1.0, 1.0),
        ];
        let plane = PolarPlane::new(32, 64).unwrap();
        let at_one = plane.form_factor(&corner).unwrap();
        // Cross products of vertices square the coordinates: without a
        // rescaling they underflow below about 1e-77 and overflow above 1e77.
        for scale in [
            1e-300, 1e-160, 1e-100, 1e-80, 1e-3, 1e3, 1e80, 1e100, 1e154, 1e300,
        ] {
            let q: Vec<DVec3> = corner.iter().map(|v| *v * scale).collect();
            let got = polygon_form_factor(&q).unwrap();
            assert!(
                (got - exact).abs() < 1e-12,
                "scale {scale:e}: {got} vs {exact}"
            );
            assert_eq!(plane.form_factor(&q).unwrap(), at_one, "scale {scale:e}");
        }
    }

    #[test]
    fn sector_of_does_not_depend_on_the_length_of_the_direction() {
        // (0.9, -0.2, 0.3): sin^2 theta = 0.85/0.94, ring floor(4 * 0.904) = 3;
        // angle -12.5 deg = 347.5 deg, sector floor(8 * 347.5 / 360) = 7.
        let plane = PolarPlane::new(4, 8).unwrap();
        let d = DVec3::new(0.9, -0.2, 0.3);
        for scale in [1.0, 1e-300, 1e-200, 1e-160, 1e160, 1e200, 1e300] {
            assert_eq!(plane.sector_of(d * scale), Some((3, 7)), "scale {scale:e}");
        }
    }

    #[test]
    fn disk_has_the_analytic_value() {
        for r in [0.2, 1.0, 3.0] {
            let exact = r * r / (1.0 + r * r);
            let poly = disk(r, 4096);
            let got = polygon_form_factor(&poly).unwrap();
            assert!(
                (got - exact).abs() < 1e-5 * exact,
                "r = {r}: {got} vs {exact}"
            );
            let plane = PolarPlane::new(128, 256).unwrap();
            let pp = plane.form_factor(&poly).unwrap();
            // A coaxial disk covers whole rings: only the boundary ring is partial.
            assert!(
                (pp - exact).abs() <= 1.0 / 128.0,
                "r = {r}: {pp} vs {exact}"
            );
        }
    }

    #[test]
    fn reversed_order_gives_the_same_value() {
        let mut rng = Lcg(5);
        let plane = PolarPlane::new(32, 64).unwrap();
        for _ in 0..50 {
            let q = random_quad(&mut rng, 0.8);
            let mut r = q.clone();
            r.reverse();
            let (a, b) = (
                polygon_form_factor(&q).unwrap(),
                polygon_form_factor(&r).unwrap(),
            );
            assert!((a - b).abs() < 1e-14 && a >= 0.0);
            assert_eq!(
                plane.form_factor(&q).unwrap(),
                plane.form_factor(&r).unwrap()
            );
        }
    }

    #[test]
    fn lambert_matches_monte_carlo_for_polygons_crossing_the_tangent_plane() {
        // The Monte Carlo rays hit the unclipped polygon: an independent check
        // of the clipping and of Lambert's formula.
        let polygons = [
            // A wall standing on the tangent plane and reaching below it.
            vec![
                DVec3::new(-1.0, 1.0, -1.0),
                DVec3::new(1.0, 1.0, -1.0),
                DVec3::new(1.0, 1.0, 1.0),
                DVec3::new(-1.0, 1.0, 1.0),
            ],
            // A tilted rectangle crossing the plane at an angle.
            {
                let c = DVec3::new(0.8, 0.3, 0.4);
                let u = DVec3::new(1.0, 0.0, 0.6).normalize() * 1.2;
                let v = DVec3::new(0.0, 1.0, -0.3).normalize() * 0.9;
                vec![c - u - v, c + u - v, c + u + v, c - u + v]
            },
        ];
        for poly in &polygons {
            let exact = polygon_form_factor(poly).unwrap();
            let mc = monte_carlo(poly, 400_000, 17);
            let sigma = (exact * (1.0 - exact) / 400_000.0).sqrt();
            assert!((exact - mc).abs() < 4.0 * sigma, "{exact} vs MC {mc}");
            let plane = PolarPlane::new(128, 256).unwrap();
            assert!((plane.form_factor(poly).unwrap() - exact).abs() < 5e-3);
        }
        // Entirely behind: nothing.
        let behind = square(0.0, 0.0, -1.0, 1.0);
        assert_eq!(polygon_form_factor(&behind).unwrap(), 0.0);
        assert_eq!(
            PolarPlane::new(8, 8).unwrap().form_factor(&behind).unwrap(),
            0.0
        );
    }

    #[test]
    fn range_restriction_loses_no_cell() {
        // The ring/angle ranges must give exactly the mask of testing every cell,
        // including projections that wrap around angle 0, contain the centre,
        // or reach the horizon.
        let plane = PolarPlane::new(32, 64).unwrap();
        let mut rng = Lcg(9);
        let mut polys: Vec<Vec<DVec3>> = (0..400)
            .map(|i| random_quad(&mut rng, [0.05, 0.3, 1.5][i % 3]))
            .collect();
        polys.push(square(2.0, 0.0, 1.0, 0.5)); // straddles angle 0
        polys.push(square(0.0, 0.0, 1.0, 0.3)); // contains the centre
        polys.push(square(0.3, -0.2, 1.0, 0.5)); // contains the centre off-axis
        polys.push(vec![
            DVec3::new(1.0, -0.1, 0.0),
            DVec3::new(1.0, 0.1, 0.0),
            DVec3::new(1.0, 0.1, 0.5),
            DVec3::new(1.0, -0.1, 0.5),
        ]); // standing on the horizon across angle 0
        let mut straddling = 0;
        for poly in &polys {
            let mut mask = vec![false; plane.len()];
            plane.cover(poly, &mut mask).unwrap();
            assert_eq!(mask, plane.cover_all_cells(poly), "{poly:?}");
            if mask[0] && mask[63] {
                straddling += 1;
            }
        }
        assert!(straddling >= 2, "too few tests across angle 0");
    }

    #[test]
    fn cover_with_a_reused_scratch_equals_cover() {
        let plane = PolarPlane::new(16, 32).unwrap();
        let mut rng = Lcg(13);
        let mut scratch = CoverScratch::default();
        let mut reused = vec![false; plane.len()];
        let mut fresh = vec![false; plane.len()];
        for i in 0..100 {
            let q = random_quad(&mut rng, [0.1, 0.5, 1.2][i % 3]);
            let a = plane.cover_with(&q, &mut reused, &mut scratch).unwrap();
            let b = plane.cover(&q, &mut fresh).unwrap();
            assert_eq!(a, b);
        }
        assert_eq!(reused, fresh);
    }

    #[test]
    fn wrap_around_angle_zero_and_centre_have_the_analytic_value() {
        let plane = PolarPlane::new(128, 256).unwrap();
        for poly in [square(2.0, 0.0, 1.0, 0.5), square(0.2, 0.1, 1.0, 0.4)] {
            let exact = polygon_form_factor(&poly).unwrap();
            assert!((plane.form_factor(&poly).unwrap() - exact).abs() < 3e-3);
        }
    }

    #[test]
    fn coverage_error_shrinks_as_the_plane_refines() {
        let mut rng = Lcg(21);
        let polys: Vec<Vec<DVec3>> = (0..60).map(|_| random_quad(&mut rng, 0.4)).collect();
        let mut previous = f64::INFINITY;
        for (n, m) in [(8, 16), (32, 64), (128, 256)] {
            let plane = PolarPlane::new(n, m).unwrap();
            let err: f64 = polys
                .iter()
                .map(|p| (plane.form_factor(p).unwrap() - polygon_form_factor(p).unwrap()).abs())
                .sum::<f64>()
                / polys.len() as f64;
            assert!(err < 0.5 * previous, "({n}, {m}): {err} vs {previous}");
            previous = err;
        }
    }

    #[test]
    fn bad_input_is_refused() {
        assert!(PolarPlane::new(0, 8).is_err());
        assert!(PolarPlane::new(8, 0).is_err());
        assert!(PolarPlane::new(5000, 8).is_err());
        assert!(PolarPlane::new(4096, 4096).is_err());
        let plane = PolarPlane::new(4, 4).unwrap();
        let two = [DVec3::Z, DVec3::X];
        assert!(plane.form_factor(&two).is_err());
        let nan = [DVec3::Z, DVec3::X, DVec3::new(f64::NAN, 0.0, 1.0)];
        assert!(polygon_form_factor(&nan).is_err());
        let mut short = vec![false; 3];
        assert!(plane
            .cover(&square(0.0, 0.0, 1.0, 1.0), &mut short)
            .is_err());
    }
}
