//! Visibility_PolarPlane (paper §3.2): exact occlusion masks on the polar plane.
//!
//! For a receiving point `p` with normal `n`, every occluder polygon in front of
//! the tangent plane is centrally projected onto the receiver's polar plane
//! (the plane `z = 1` of the local frame `tangent_frame(n)`), and a sector is
//! occluded when its centre lies inside a projection. This is exactly a ray
//! cast from `p` through every sector centre, so the mask equals ray casting
//! through the same directions up to ties on polygon edges.
//!
//! Two things make it fast enough to be the everyday method:
//!
//! * **Rings as words.** A ring's sectors are the bits of `ceil(m / 64)` words
//!   (one `u64` at the default m = 64). A projected convex polygon meets the
//!   circle of a ring's sector centres in a few arcs, found from the circle's
//!   crossings with the polygon's edges; each arc becomes a run of bits. The
//!   paper's ring range (only rings between the nearest and farthest projected
//!   point) and its sector range (only the arcs) follow from this directly.
//! * **Box-leaf culling.** Occluders sit in a bounding-volume hierarchy of
//!   boxes (the paper's cluster boxes, and its suggested "box-leaf" approach).
//!   The hierarchy is walked front to back; a box behind the tangent plane, or
//!   whose projection covers only sectors already occluded, is skipped whole.
//!   Inside a dense crown the mask fills quickly and the rest is skipped.
//!
//! The mask does not depend on the hour: it is computed once per receiver and
//! serves every hour. (The orientation table's hourly product,
//! `OrientationTable::illuminance_through`, takes one flag per cell,
//! ring-major, so a mask is unpacked to that form before it is applied.)

use crate::error::{Error, Result};
use crate::geometry::{tangent_frame, to_local, to_world, DVec3};
use std::f64::consts::{PI, TAU};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// Most lateral faces of a branch prism ([`Occluders::push_cone`]).
pub const MAX_CONE_SEGMENTS: usize = 1024;

/// Most mask words (receivers × words per receiver) one call returns: 2^30,
/// 8 GiB. Past it [`OcclusionScene::masks_counted`] is refused rather than
/// left to abort the process allocating them.
pub const MAX_MASK_WORDS: usize = 1 << 30;

/// Reach of the clip on the plane at unit height: a polygon is clipped to
/// the pyramid `|x|, |y| <= CLIP_REACH z` about the receiver's normal
/// before it is projected. The outermost sector centre lies at radius
/// `sqrt(2n - 1)`, at most 90.5 (n = 4096), well inside it, so the clip
/// hides no centre the polygon hides, and a vertex near or behind the
/// tangent plane projects to at most `CLIP_REACH` on each axis, where the
/// arcs keep their precision. Its four planes pass through the receiver,
/// so the clip has no length in it: the masks are the same at every scale
/// (a fixed clip height of 1e-9 m lost what a leaf passing a few nm from a
/// receiver hides, and let a 1e4 m leaf across the tangent plane project
/// out to 1e16, where its arcs hid sectors that no ray meets).
const CLIP_REACH: f64 = 1024.0;

/// Sine of the half-angle below which an inner node's cone is always
/// tested (see `MaskState::sphere_may_add`).
const SMALL_CONE: f64 = 0.11;

/// Occluder polygons per hierarchy leaf.
const LEAF_SIZE: usize = LEAF;
const LEAF: usize = 16;

/// The ring and sector layout of a polar plane, as the occlusion masks see it.
///
/// Ring `k` (0-based) covers `k/n <= r^2/(1+r^2) < (k+1)/n`; its sector centres
/// lie on the circle `r_c^2/(1+r_c^2) = (k+1/2)/n`, at angles `(j+1/2) 2π/m`
/// measured in [`tangent_frame`] (angle 0 along `t`).
#[derive(Debug, Clone, PartialEq)]
pub struct MaskLayout {
    /// Rings `n`.
    pub rings: usize,
    /// Sectors per ring `m`.
    pub sectors: usize,
    /// `u64` words per ring, `ceil(m / 64)`.
    pub words: usize,
    /// Radius of the circle of sector centres of each ring, on the plane at unit height.
    pub center_radii: Vec<f64>,
    /// Sector centres on the plane, ring-major: `(x, y)` of sector j of ring k at `k * m + j`.
    centers: Vec<(f64, f64)>,
    /// The same as unit directions in the receiver's frame.
    directions: Vec<DVec3>,
    /// Sectors per radian, `m / 2π`.
    inv_step: f64,
    /// [`pseudo_angle`] of each sector's centre direction (increasing in j).
    pseudo: Vec<f64>,
    /// For each of [`PSEUDO_BUCKETS`] `* m` equal steps of the pseudo-angle
    /// range [0, 4), the first sector whose pseudo-angle is at least the
    /// step's start: a search in `pseudo` starts there and moves at most a
    /// step or two.
    pseudo_first: Vec<u32>,
}

/// Pseudo-angle buckets per sector (see [`MaskLayout`]): more than the
/// largest ratio of sector spacings in pseudo-angle, so a bucket holds at
/// most one sector centre.
const PSEUDO_BUCKETS: usize = 4;

impl MaskLayout {
    /// The layout for `rings` x `sectors`; both must lie in [1, 4096].
    pub fn new(rings: usize, sectors: usize) -> Result<Self> {
        for (name, v) in [("rings", rings), ("sectors", sectors)] {
            if !(1..=4096).contains(&v) {
                return Err(Error::parameter(
                    name,
                    format!("must lie in [1, 4096], got {v}"),
                ));
            }
        }
        let n = rings as f64;
        let center_radii = (0..rings)
            .map(|k| {
                let f = (k as f64 + 0.5) / n;
                (f / (1.0 - f)).sqrt()
            })
            .collect::<Vec<f64>>();
        let step = TAU / sectors as f64;
        let centers: Vec<(f64, f64)> = center_radii
            .iter()
            .flat_map(|&r| {
                (0..sectors).map(move |j| {
                    let a = (j as f64 + 0.5) * step;
                    (r * a.cos(), r * a.sin())
                })
            })
            .collect();
        let directions = centers
            .iter()
            .map(|&(x, y)| DVec3::new(x, y, 1.0).normalize())
            .collect();
        Ok(MaskLayout {
            rings,
            sectors,
            words: sectors.div_ceil(64),
            center_radii,
            centers,
            directions,
            inv_step: sectors as f64 / TAU,
            pseudo_first: Vec::new(),
            pseudo: (0..sectors)
                .map(|j| {
                    let a = (j as f64 + 0.5) * step;
                    pseudo_angle(a.sin(), a.cos())
                })
                .collect(),
        }
        .with_buckets())
    }

    fn with_buckets(mut self) -> Self {
        let nb = PSEUDO_BUCKETS * self.sectors;
        self.pseudo_first = (0..=nb)
            .map(|b| {
                let start = 4.0 * b as f64 / nb as f64;
                self.pseudo.partition_point(|&x| x < start) as u32
            })
            .collect();
        self
    }

    /// The first sector whose pseudo-angle is at least `p` (`strict`:
    /// greater than `p`); `m` if none. Equals `partition_point` on `pseudo`.
    #[inline]
    fn pseudo_index(&self, p: f64, strict: bool) -> usize {
        let nb = PSEUDO_BUCKETS * self.sectors;
        let b = ((p * (nb as f64 / 4.0)) as usize).min(nb);
        // Bucket b starts at or below p (up to rounding): step back while
        // the sector before still belongs after p, then forward.
        let mut j = self.pseudo_first[b] as usize;
        let before = |x: f64| if strict { x <= p } else { x < p };
        while j > 0 && !before(self.pseudo[j - 1]) {
            j -= 1;
        }
        while j < self.sectors && before(self.pseudo[j]) {
            j += 1;
        }
        j
    }

    /// Words of one receiver's mask.
    pub fn mask_len(&self) -> usize {
        self.rings * self.words
    }

    /// The rings whose centre circle lies in `[r_min, r_max]`, given the
    /// squared radii on the plane.
    #[inline]
    fn ring_range(&self, r2_min: f64, r2_max: f64) -> Option<(usize, usize)> {
        let n = self.rings as f64;
        let f = |r2: f64| {
            if r2.is_infinite() {
                1.0
            } else {
                r2 / (1.0 + r2)
            }
        };
        let lo = (n * f(r2_min) - 0.5).ceil().max(0.0);
        let hi = (n * f(r2_max) - 0.5).floor().min(n - 1.0);
        (lo <= hi).then_some((lo as usize, hi as usize))
    }

    /// The local direction (unit, receiver frame) through the centre of sector
    /// `j` of ring `k`.
    pub fn center_direction(&self, k: usize, j: usize) -> DVec3 {
        self.directions[k * self.sectors + j]
    }

    /// The window of every sector of the plane.
    fn whole(&self) -> Window {
        Window {
            k0: 0,
            k1: self.rings - 1,
            runs: [Some((0, self.sectors - 1)), None],
        }
    }

    /// The rings and sector runs whose centre directions may lie within the
    /// cone of half-angle `asin(sin_a)` around local direction `c / |c|`
    /// (`c` of length `len`): a conservative window, `None` when it is empty.
    /// Ring k's centres lie at polar angle θ with sin²θ = (k + 1/2)/n.
    #[inline]
    fn cone_window(&self, c: DVec3, len: f64, radius: f64) -> Option<Window> {
        let n = self.rings as f64;
        let inv = 1.0 / len;
        let sin_a = radius * inv;
        let cos_a = (1.0 - sin_a * sin_a).max(0.0).sqrt();
        let cos_c = c.z * inv;
        let rho = (c.x * c.x + c.y * c.y).sqrt();
        let sin_c = rho * inv;
        // Polar angle range [θc - α, min(θc + α, π/2)], as sin² values.
        let cos_lo = cos_c * cos_a + sin_c * sin_a; // cos(θc - α)
        if cos_lo <= 0.0 {
            return None; // the whole cone lies behind the tangent plane
        }
        let around_axis = cos_c >= cos_a; // θc <= α: the cone holds the normal
        let s2_lo = if around_axis {
            0.0
        } else {
            let s = sin_c * cos_a - cos_c * sin_a;
            s * s
        };
        let s2_hi = if cos_c * cos_a - sin_c * sin_a <= 0.0 {
            1.0 // reaches the horizon
        } else {
            let s = sin_c * cos_a + cos_c * sin_a;
            s * s
        };
        let k0 = ceil_i(n * s2_lo - 0.5).max(0);
        let k1 = floor_i(n * s2_hi - 0.5).min(self.rings as i64 - 1);
        if k0 > k1 {
            return None;
        }
        // Azimuth range: half-width asin(sin α / sin θc), bounded above.
        let runs = if around_axis || sin_a >= sin_c {
            [Some((0, self.sectors - 1)), None]
        } else {
            let x = radius / rho;
            let half = asin_upper(x) + ANGLE_TOL;
            if half >= PI {
                [Some((0, self.sectors - 1)), None]
            } else {
                let phi = fast_atan2(c.y, c.x);
                let runs = self.sector_runs(phi - half, phi + half);
                runs[0]?;
                runs
            }
        };
        Some(Window {
            k0: k0 as usize,
            k1: k1 as usize,
            runs,
        })
    }

    /// The sector index ranges whose centres lie in the pseudo-angle interval
    /// `[p0, p1]` ([`pseudo_angle`], `0 <= p0 < 4`, `p0 <= p1 < p0 + 4`), as
    /// one or two non-wrapping runs: exact comparisons, no trigonometry.
    #[inline]
    fn pseudo_runs(&self, p0: f64, p1: f64) -> [Option<(usize, usize)>; 2] {
        let m = self.sectors;
        let j0 = self.pseudo_index(p0, false);
        if p1 < 4.0 {
            let j1 = self.pseudo_index(p1, true);
            return if j1 > j0 {
                [Some((j0, j1 - 1)), None]
            } else {
                [None, None]
            };
        }
        let j1 = self.pseudo_index(p1 - 4.0, true);
        let a = (j0 < m).then(|| (j0, m - 1));
        let b = (j1 > 0).then(|| (0, j1 - 1));
        match (a, b) {
            (None, b) => [b, None],
            (a, b) => [a, b],
        }
    }

    /// The sector index ranges whose centres lie in the angle interval
    /// `[a0, a1]` [rad], `a1 - a0 < 2π`, as one or two non-wrapping runs.
    #[inline]
    fn sector_runs(&self, a0: f64, a1: f64) -> [Option<(usize, usize)>; 2] {
        let m = self.sectors as i64;
        let j0 = ceil_i(a0 * self.inv_step - 0.5);
        let j1 = floor_i(a1 * self.inv_step - 0.5);
        if j1 < j0 {
            return [None, None];
        }
        if j1 - j0 + 1 >= m {
            return [Some((0, m as usize - 1)), None];
        }
        // Angles come within a few turns of zero: wrap without a division.
        let wrap = |mut j: i64| {
            while j < 0 {
                j += m;
            }
            while j >= m {
                j -= m;
            }
            j
        };
        let s0 = wrap(j0);
        let s1 = wrap(j1);
        if s0 <= s1 {
            [Some((s0 as usize, s1 as usize)), None]
        } else {
            [Some((s0 as usize, m as usize - 1)), Some((0, s1 as usize))]
        }
    }
}

/// A conservative set of sectors: rings `k0..=k1`, and in each the sector runs.
#[derive(Debug, Clone, Copy)]
struct Window {
    k0: usize,
    k1: usize,
    runs: [Option<(usize, usize)>; 2],
}

impl Window {
    /// Number of sectors in the window.
    fn count(&self) -> usize {
        let per_ring: usize = self.runs.iter().flatten().map(|&(a, b)| b - a + 1).sum();
        per_ring * (self.k1 - self.k0 + 1)
    }
}

/// The least `d . c` of a unit direction `d` inside the cone from the
/// receiver that touches the sphere of centre `c` (`|c| = len`) and
/// `radius`: `sqrt(len^2 - radius^2)`, 0 from inside the sphere.
#[inline]
fn cone_threshold(len: f64, radius: f64) -> f64 {
    (len * len - radius * radius).max(0.0).sqrt()
}

/// `floor(x)` as an integer, without a libm call.
#[inline]
fn floor_i(x: f64) -> i64 {
    let i = x as i64;
    if (i as f64) > x {
        i - 1
    } else {
        i
    }
}

/// `ceil(x)` as an integer, without a libm call.
#[inline]
fn ceil_i(x: f64) -> i64 {
    let i = x as i64;
    if (i as f64) < x {
        i + 1
    } else {
        i
    }
}

/// Occluders as convex polygons in world coordinates [m], each with an owner
/// id (the leaf or branch it belongs to) so a receiver can skip its own.
#[derive(Debug, Clone, Default)]
pub struct Occluders {
    verts: Vec<DVec3>,
    start: Vec<usize>,
    owner: Vec<u32>,
    /// For a face of a closed solid (a branch prism), its outward plane
    /// `(normal, offset)`: a receiver behind it (`normal . p <= offset`)
    /// skips it, since the solid's faces that look at the receiver already
    /// cover its whole silhouette. `None` for two-sided polygons (leaves).
    facing: Vec<Option<(DVec3, f64)>>,
}

impl Occluders {
    /// No occluders.
    pub fn new() -> Self {
        Occluders {
            verts: Vec::new(),
            start: vec![0],
            owner: Vec::new(),
            facing: Vec::new(),
        }
    }

    /// Number of polygons.
    pub fn len(&self) -> usize {
        self.owner.len()
    }

    /// Whether there are no polygons.
    pub fn is_empty(&self) -> bool {
        self.owner.is_empty()
    }

    /// Vertices of polygon `i`.
    pub fn polygon(&self, i: usize) -> &[DVec3] {
        &self.verts[self.start[i]..self.start[i + 1]]
    }

    /// Owner id of polygon `i`.
    pub fn owner(&self, i: usize) -> u32 {
        self.owner[i]
    }

    /// Adds a planar convex polygon (at least 3 finite vertices) owned by `owner`.
    pub fn push_polygon(&mut self, vertices: &[DVec3], owner: u32) -> Result<()> {
        if vertices.len() < 3 {
            return Err(Error::geometry(
                "occluder",
                self.len(),
                format!("needs at least 3 vertices, got {}", vertices.len()),
            ));
        }
        if vertices.iter().any(|v| !v.is_finite()) {
            return Err(Error::geometry(
                "occluder",
                self.len(),
                "has a non-finite vertex",
            ));
        }
        self.verts.extend_from_slice(vertices);
        self.start.push(self.verts.len());
        self.owner.push(owner);
        self.facing.push(None);
        Ok(())
    }

    /// Adds a face of a closed convex solid with outward unit normal `outward`.
    fn push_face(&mut self, vertices: &[DVec3], owner: u32, outward: DVec3) -> Result<()> {
        self.push_polygon(vertices, owner)?;
        let n = outward.normalize();
        if let Some(f) = self.facing.last_mut() {
            *f = Some((n, n.dot(vertices[0])));
        }
        Ok(())
    }

    /// Adds a truncated cone (a branch) from `base` along `axis` (unit), of
    /// `length` [m] and radii `base_radius`, `top_radius` [m], as `segments`
    /// lateral quads and two caps: a convex prism whose projection is the
    /// cone's up to the polygonisation (relative error of the silhouette
    /// width about `1 - cos(π/segments)`). `segments` lies in
    /// [3, [`MAX_CONE_SEGMENTS`]] (fewer count as 3).
    #[allow(clippy::too_many_arguments)]
    pub fn push_cone(
        &mut self,
        base: DVec3,
        axis: DVec3,
        length: f64,
        base_radius: f64,
        top_radius: f64,
        segments: usize,
        owner: u32,
    ) -> Result<()> {
        if segments > MAX_CONE_SEGMENTS {
            return Err(Error::parameter(
                "cone_segments",
                format!("must lie in [3, {MAX_CONE_SEGMENTS}], got {segments}"),
            ));
        }
        // A NaN cone made only NaN faces, all dropped: it hid nothing, silently.
        let sizes = length > 0.0 && base_radius >= 0.0 && top_radius >= 0.0;
        let finite = [base, axis].iter().all(|v| v.is_finite())
            && [length, base_radius, top_radius]
                .iter()
                .all(|x| x.is_finite());
        if !(finite && sizes && axis != DVec3::ZERO) {
            return Err(Error::geometry(
                "cone of owner",
                owner as usize,
                format!(
                    "needs a finite base, a non-zero axis, a length > 0 and radii >= 0 [m], \
                     got base {base}, axis {axis}, length {length}, radii {base_radius} and \
                     {top_radius}"
                ),
            ));
        }
        let segments = segments.max(3);
        let axis = axis.normalize();
        let (u, v) = tangent_frame(axis);
        let top = base + axis * length;
        let ring = |c: DVec3, r: f64| -> Vec<DVec3> {
            (0..segments)
                .map(|s| {
                    let a = TAU * s as f64 / segments as f64;
                    c + (u * a.cos() + v * a.sin()) * r
                })
                .collect()
        };
        let lower = ring(base, base_radius);
        let upper = ring(top, top_radius);
        let mid = base + axis * (0.5 * length);
        for s in 0..segments {
            let s1 = (s + 1) % segments;
            let quad = [lower[s], lower[s1], upper[s1], upper[s]];
            let mut out = (quad[1] - quad[0]).cross(quad[3] - quad[0]);
            if out.length_squared() == 0.0 {
                // A pointed end (radius 0): the face is a triangle with a
                // repeated vertex, its normal that of its diagonals.
                out = (quad[2] - quad[0]).cross(quad[3] - quad[1]);
            }
            let centre = (quad[0] + quad[1] + quad[2] + quad[3]) * 0.25;
            if out.dot(centre - mid) < 0.0 {
                out = -out;
            }
            // A face of zero area (both radii 0: the branch is a line)
            // hides nothing, and a receiver on its line would find every
            // direction on the positive side of its zero edge planes.
            if out.length_squared() > 0.0 {
                self.push_face(&quad, owner, out)?;
            }
        }
        if base_radius > 0.0 {
            self.push_face(&lower, owner, -axis)?;
        }
        if top_radius > 0.0 {
            self.push_face(&upper, owner, axis)?;
        }
        Ok(())
    }
}

/// An axis-aligned box [m].
#[derive(Debug, Clone, Copy)]
struct Aabb {
    lo: DVec3,
    hi: DVec3,
}

impl Aabb {
    fn empty() -> Self {
        Aabb {
            lo: DVec3::splat(f64::INFINITY),
            hi: DVec3::splat(f64::NEG_INFINITY),
        }
    }
    fn grow(&mut self, p: DVec3) {
        self.lo = self.lo.min(p);
        self.hi = self.hi.max(p);
    }
    fn merge(&mut self, o: &Aabb) {
        self.lo = self.lo.min(o.lo);
        self.hi = self.hi.max(o.hi);
    }
    fn center(&self) -> DVec3 {
        (self.lo + self.hi) * 0.5
    }
}

/// A node of the box hierarchy: an inner node has two children, a leaf a run
/// of `order`.
#[derive(Debug, Clone, Copy)]
struct Node {
    bounds: Aabb,
    /// Inner: index of the first child (the second is `first + 1`). Leaf: its first polygon.
    first: u32,
    /// 0 for an inner node, else the number of polygons.
    count: u32,
}

/// Occluders with their box hierarchy, ready to compute masks for any receiver.
#[derive(Debug, Clone)]
pub struct OcclusionScene {
    occluders: Occluders,
    /// The hierarchy, root first, as the walk reads it.
    nodes: Vec<WalkNode>,
    /// Per polygon, what every visit reads first, in one place.
    polys: Vec<PolyHot>,
    /// Per leaf node (indexed by [`WalkNode::spheres`]), its polygons'
    /// bounding spheres as lanes, for the listed path's cone tests.
    leaf_spheres: Vec<LeafSpheres>,
    /// Each solid's distinct vertices (slot `s`: `hull_verts[hull_start[s]..
    /// hull_start[s + 1]]`, none for polygons), for its silhouette.
    hull_verts: Vec<DVec3>,
    hull_start: Vec<u32>,
    /// The closed solids (branch prisms), for receivers inside one.
    solids: Solids,
}

/// A hierarchy node as the walk reads it, in one record (a visit reads one
/// or two cache lines, not a box, a sphere and an index from three
/// arrays): its bounding sphere, and its children or polygons.
#[derive(Debug, Clone, Copy)]
struct WalkNode {
    /// Bounding sphere: centre [m] and radius [m].
    center: DVec3,
    radius: f64,
    /// Inner: index of the first child (the second is `first + 1`). Leaf:
    /// its first polygon slot.
    first: u32,
    /// 0 for an inner node, else the number of polygons.
    count: u32,
    /// Leaf: its entry in [`OcclusionScene::leaf_spheres`]; inner: `u32::MAX`.
    spheres: u32,
}

/// A primitive's bounding sphere (centre and radius [m]), owner, and faces:
/// a two-sided polygon (`solid_faces == 0`, face `first` of the sorted
/// occluders) or a closed convex solid (faces `first..first +
/// solid_faces`, each with its outward plane in `Occluders::facing`).
#[derive(Debug, Clone, Copy)]
struct PolyHot {
    center: DVec3,
    radius: f64,
    owner: u32,
    first: u32,
    solid_faces: u32,
    /// Whether it is a sliver (see [`is_thin`]): tested ray by ray, never
    /// by arcs.
    thin: bool,
}

impl PolyHot {
    /// Whether a receiver skipping owner `skip` may see this primitive.
    #[inline]
    fn visible(&self, skip: Option<u32>) -> bool {
        skip != Some(self.owner)
    }

    /// Its faces' indices in the sorted occluders.
    #[inline]
    fn faces(&self) -> std::ops::Range<usize> {
        let first = self.first as usize;
        first..first + (self.solid_faces as usize).max(1)
    }
}

/// The bounding spheres of a leaf node's polygons ([`PolyHot`]'s centre and
/// squared radius), one lane per polygon in slot order: so the cone tests of
/// all of them against the listed sectors run as one loop the compiler
/// vectorises. Lanes past the node's count have centre 0 and squared radius
/// -inf: no direction is ever in their cone.
#[derive(Debug, Clone, Copy)]
struct LeafSpheres {
    x: [f64; LEAF],
    y: [f64; LEAF],
    z: [f64; LEAF],
    r2: [f64; LEAF],
}

/// The closed convex solids among the occluders (the faces pushed by
/// [`Occluders::push_cone`]), grouped by owner, with a uniform grid of
/// their boxes: a receiver inside one sees nothing, as a ray leaving from
/// inside the wood would not.
#[derive(Debug, Clone, Default)]
struct Solids {
    /// Outward face planes `(normal, offset)` of each solid, and its box.
    planes: Vec<Vec<(DVec3, f64)>>,
    boxes: Vec<Aabb>,
    /// Grid cell side [m] and, per cell, the solids whose box meets it.
    cell: f64,
    grid: std::collections::HashMap<(i64, i64, i64), Vec<u32>>,
}

impl Solids {
    fn new(occ: &Occluders) -> Self {
        let mut by_owner: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
        let mut out = Solids::default();
        for i in 0..occ.len() {
            let Some(plane) = occ.facing[i] else {
                continue;
            };
            let k = *by_owner.entry(occ.owner[i]).or_insert_with(|| {
                out.planes.push(Vec::new());
                out.boxes.push(Aabb::empty());
                out.planes.len() - 1
            });
            out.planes[k].push(plane);
            for &v in occ.polygon(i) {
                out.boxes[k].grow(v);
            }
        }
        if out.boxes.is_empty() {
            return out;
        }
        // Cells about the median solid's longest side.
        let mut sides: Vec<f64> = out
            .boxes
            .iter()
            .map(|b| {
                let e = b.hi - b.lo;
                e.x.max(e.y).max(e.z)
            })
            .collect();
        let mid = sides.len() / 2;
        sides.select_nth_unstable_by(mid, f64::total_cmp);
        out.cell = sides[mid].max(1e-6);
        for (k, b) in out.boxes.iter().enumerate() {
            let (lo, hi) = (out.key(b.lo), out.key(b.hi));
            for x in lo.0..=hi.0 {
                for y in lo.1..=hi.1 {
                    for z in lo.2..=hi.2 {
                        out.grid.entry((x, y, z)).or_default().push(k as u32);
                    }
                }
            }
        }
        out
    }

    #[inline]
    fn key(&self, p: DVec3) -> (i64, i64, i64) {
        let f = |x: f64| (x / self.cell).floor() as i64;
        (f(p.x), f(p.y), f(p.z))
    }

    /// Whether `p` lies inside some solid: behind all its faces by more than
    /// [`NEAR_SURFACE`] times its box's half-diagonal (nearer the surface,
    /// inside or out, the masks test that solid ray by ray: `cover_one`).
    fn contains(&self, p: DVec3) -> bool {
        if self.planes.is_empty() {
            return false;
        }
        let Some(list) = self.grid.get(&self.key(p)) else {
            return false;
        };
        list.iter().any(|&k| {
            let k = k as usize;
            let b = &self.boxes[k];
            let tol = NEAR_SURFACE * 0.5 * (b.hi - b.lo).length();
            p.cmpge(b.lo).all()
                && p.cmple(b.hi).all()
                && self.planes[k].iter().all(|&(n, d)| n.dot(p) < d - tol)
        })
    }
}

impl OcclusionScene {
    /// Builds the hierarchy over `occluders` by binned least-cost splits
    /// ([`cost_split`]), down to nodes of at most [`LEAF_SIZE`] polygons.
    pub fn new(occluders: Occluders) -> Self {
        // The hierarchy's primitives: each two-sided polygon on its own, and
        // each closed solid (a branch prism: the faces with an outward plane,
        // grouped by owner) as one, tested whole (see `slab_hit`).
        let mut prims: Vec<Vec<u32>> = Vec::new();
        let mut solid_of: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
        for i in 0..occluders.len() {
            if occluders.facing[i].is_some() {
                let k = *solid_of.entry(occluders.owner[i]).or_insert_with(|| {
                    prims.push(Vec::new());
                    prims.len() - 1
                });
                prims[k].push(i as u32);
            } else {
                prims.push(vec![i as u32]);
            }
        }
        let n = prims.len();
        let vertices_of = |k: usize| {
            prims[k]
                .iter()
                .flat_map(|&i| occluders.polygon(i as usize).iter().copied())
        };
        let mut boxes = Vec::with_capacity(n);
        let mut centers = Vec::with_capacity(n);
        for k in 0..n {
            let mut b = Aabb::empty();
            for p in vertices_of(k) {
                b.grow(p);
            }
            centers.push(b.center());
            boxes.push(b);
        }
        let mut order: Vec<u32> = (0..n as u32).collect();
        let mut nodes = vec![Node {
            bounds: Aabb::empty(),
            first: 0,
            count: 0,
        }];
        if n > 0 {
            build(&mut nodes, 0, &mut order, 0, &boxes, &centers);
        }
        let mut ranges = vec![(0usize, 0usize); nodes.len()];
        if n > 0 {
            node_ranges(&nodes, 0, &mut ranges);
        }
        // Faces stored in hierarchy order, so a leaf node's primitives (and
        // their vertices) are contiguous in memory, a solid's faces together.
        let mut sorted = Occluders::new();
        let (mut hull_verts, mut hull_start) = (Vec::new(), vec![0u32]);
        let polys: Vec<PolyHot> = order
            .iter()
            .map(|&k| {
                let k = k as usize;
                let (mut sum, mut count) = (DVec3::ZERO, 0usize);
                for v in vertices_of(k) {
                    sum += v;
                    count += 1;
                }
                let c = sum / count as f64;
                let r = vertices_of(k).map(|v| (v - c).length()).fold(0.0, f64::max);
                let first = sorted.len() as u32;
                for &i in &prims[k] {
                    let i = i as usize;
                    sorted.verts.extend_from_slice(occluders.polygon(i));
                    sorted.start.push(sorted.verts.len());
                    sorted.owner.push(occluders.owner[i]);
                    sorted.facing.push(occluders.facing[i]);
                }
                let i0 = prims[k][0] as usize;
                let solid = occluders.facing[i0].is_some();
                if solid {
                    let at = hull_verts.len();
                    for v in vertices_of(k) {
                        if !hull_verts[at..].contains(&v) {
                            hull_verts.push(v);
                        }
                    }
                }
                hull_start.push(hull_verts.len() as u32);
                PolyHot {
                    center: c,
                    radius: r * (1.0 + 1e-9) + 1e-12,
                    owner: occluders.owner[i0],
                    first,
                    solid_faces: if solid { prims[k].len() as u32 } else { 0 },
                    thin: prims[k]
                        .iter()
                        .any(|&i| is_thin(occluders.polygon(i as usize))),
                }
            })
            .collect();
        let solids = Solids::new(&sorted);
        let mut leaf_spheres = Vec::new();
        let walk = nodes
            .iter()
            .zip(&ranges)
            .map(|(nd, &(lo, hi))| {
                // Its sphere: centred on its box, with the radius of its
                // farthest vertex (tighter than the box's half-diagonal, so
                // fewer nodes pass the cone tests).
                let center = nd.bounds.center();
                let radius = order[lo..hi]
                    .iter()
                    .flat_map(|&k| vertices_of(k as usize))
                    .map(|v| (v - center).length_squared())
                    .fold(0.0, f64::max)
                    .sqrt();
                let mut w = WalkNode {
                    center,
                    radius: radius * (1.0 + 1e-9) + 1e-12,
                    first: nd.first,
                    count: nd.count,
                    spheres: u32::MAX,
                };
                if nd.count == 0 {
                    return w;
                }
                let mut l = LeafSpheres {
                    x: [0.0; LEAF],
                    y: [0.0; LEAF],
                    z: [0.0; LEAF],
                    r2: [f64::NEG_INFINITY; LEAF],
                };
                let first = nd.first as usize;
                for (lane, h) in polys[first..first + nd.count as usize].iter().enumerate() {
                    (l.x[lane], l.y[lane], l.z[lane]) = (h.center.x, h.center.y, h.center.z);
                    l.r2[lane] = h.radius * h.radius;
                }
                leaf_spheres.push(l);
                w.spheres = (leaf_spheres.len() - 1) as u32;
                w
            })
            .collect();
        OcclusionScene {
            solids,
            occluders: sorted,
            nodes: walk,
            polys,
            leaf_spheres,
            hull_verts,
            hull_start,
        }
    }

    /// The occluders, in the hierarchy's order (owners unchanged).
    pub fn occluders(&self) -> &Occluders {
        &self.occluders
    }

    /// Whether `p` lies inside a solid occluder (a branch prism), deeper than
    /// [`NEAR_SURFACE`] of its size (a point on the bark is not): a receiver
    /// there gets a fully occluded mask.
    pub fn inside_solid(&self, p: DVec3) -> bool {
        self.solids.contains(p)
    }

    /// The occlusion mask of one receiver at `p` with unit normal `n`, ignoring
    /// polygons owned by `skip` (its own leaf). Writes `layout.mask_len()` words
    /// into `mask` (bit j of word `k * words + j / 64` is sector j of ring k;
    /// set = occluded).
    pub fn mask_into(
        &self,
        layout: &MaskLayout,
        p: DVec3,
        n: DVec3,
        skip: Option<u32>,
        mask: &mut [u64],
    ) -> MaskStats {
        mask.fill(0);
        let mut scratch = Scratch::default();
        if self.solids.contains(p) {
            // Inside a branch: every direction meets its wood.
            let full = MaskState::new(layout, mask).tail;
            for k in 0..layout.rings {
                let row = &mut mask[k * layout.words..(k + 1) * layout.words];
                row.fill(u64::MAX);
                row[layout.words - 1] = full;
            }
            return scratch.stats;
        }
        let mut list = OpenList::default();
        if !self.occluders.is_empty() {
            self.fill_mask(layout, p, n, skip, mask, &mut scratch, &mut list);
        }
        scratch.stats
    }

    #[allow(clippy::too_many_arguments)]
    fn fill_mask(
        &self,
        layout: &MaskLayout,
        p: DVec3,
        n: DVec3,
        skip: Option<u32>,
        mask: &mut [u64],
        scratch: &mut Scratch,
        list: &mut OpenList,
    ) {
        let (t, b) = tangent_frame(n);
        let frame = Frame { p, t, b, n };
        let mut state = MaskState::new(layout, mask);
        let mut stack: Vec<u32> = Vec::with_capacity(64);
        stack.push(0);
        while let Some(ni) = stack.pop() {
            if state.full() {
                return;
            }
            let node = self.nodes[ni as usize];
            scratch.stats.nodes += 1;
            let (sc, sr) = (node.center, node.radius);
            if node.count == 0 {
                if !state.sphere_may_add(&frame, sc, sr) {
                    continue;
                }
                // Front to back: pop the nearer child first.
                let (c0, c1) = (node.first, node.first + 1);
                let d0 = (self.nodes[c0 as usize].center - p).length_squared();
                let d1 = (self.nodes[c1 as usize].center - p).length_squared();
                if d0 <= d1 {
                    stack.push(c1);
                    stack.push(c0);
                } else {
                    stack.push(c0);
                    stack.push(c1);
                }
                continue;
            }
            let slots = node.first as usize..(node.first + node.count) as usize;
            // A leaf node seen from outside its sphere: list once the open
            // sector centres inside its cone, and test its polygons against
            // those only.
            let c = frame.local(sc);
            if c.z <= -sr {
                continue;
            }
            let len = c.length();
            if len > sr {
                let Some(w) = layout.cone_window(c, len, sr) else {
                    continue;
                };
                let listed = state.open_in_cone_list(&frame, &w, c, len, sr, list);
                // An empty list leaves nothing for the node's polygons to cover.
                if listed && list.alive != 0 {
                    scratch.stats.listed_nodes += 1;
                    scratch.stats.listed_sectors += list.len as u64;
                    let spheres = &self.leaf_spheres[node.spheres as usize];
                    let (hits, near) = list.cone_hits(&frame, spheres);
                    for (lane, slot) in slots.clone().enumerate() {
                        if list.alive == 0 {
                            break;
                        }
                        let near = near >> lane & 1 == 1;
                        self.cover_listed(
                            &frame, &mut state, slot, skip, list, scratch, hits[lane], near,
                        );
                    }
                }
                if listed {
                    continue;
                }
            }
            for slot in slots {
                self.cover_one(&frame, &mut state, slot, skip, scratch);
            }
        }
    }

    /// Covers primitive `slot` for the listed open sectors only: those of
    /// `hits` (the entries inside its bounding-sphere cone, from
    /// [`OpenList::cone_hits`]) still open, tested exactly; or on its own
    /// when the receiver is `near` (inside its bounding sphere).
    #[allow(clippy::too_many_arguments)]
    fn cover_listed(
        &self,
        frame: &Frame,
        state: &mut MaskState,
        slot: usize,
        skip: Option<u32>,
        list: &mut OpenList,
        scratch: &mut Scratch,
        hits: u64,
        near: bool,
    ) {
        let hot = self.polys[slot];
        if !hot.visible(skip) {
            return;
        }
        if near {
            self.cover_one(frame, state, slot, skip, scratch);
            // Entries it covered are no longer open.
            let mut alive = list.alive;
            while alive != 0 {
                let i = alive.trailing_zeros() as usize;
                alive &= alive - 1;
                if state.mask[list.word[i] as usize] & list.bit[i] != 0 {
                    list.alive &= !(1u64 << i);
                }
            }
            return;
        }
        let candidates = hits & list.alive;
        if candidates == 0 {
            return;
        }
        scratch.stats.exact += 1;
        if hot.solid_faces > 0 {
            // A solid: the list's world directions against its face planes.
            scratch.slab.clear();
            scratch.slab.extend(
                self.occluders.facing[hot.faces()]
                    .iter()
                    .flatten()
                    .map(|&(n, o)| (n, o - n.dot(frame.p))),
            );
            let slab = &scratch.slab;
            state.test_listed_with(list, candidates, |d| slab_hit(slab, d));
            return;
        }
        scratch.local.clear();
        scratch.local.extend(
            self.occluders
                .polygon(hot.first as usize)
                .iter()
                .map(|&v| v - frame.p),
        );
        state.test_listed(list, candidates, &scratch.local);
    }

    /// Covers primitive `slot` on its own: its bounding-sphere window, then
    /// exact tests of the candidate sectors, or arcs for large projections
    /// (of a solid, those of each face in front of the receiver: their
    /// union is the solid's projection).
    fn cover_one(
        &self,
        frame: &Frame,
        state: &mut MaskState,
        slot: usize,
        skip: Option<u32>,
        scratch: &mut Scratch,
    ) {
        let hot = self.polys[slot];
        if !hot.visible(skip) {
            return;
        }
        let layout = state.layout;
        let (sc, sr) = (hot.center, hot.radius);
        let c = frame.local(sc);
        let len = c.length();
        let window = if len > sr {
            match layout.cone_window(c, len, sr) {
                Some(w) if state.open_in_cone(&w, c, len, sr) => Some(w),
                _ => return,
            }
        } else {
            None // the receiver is inside the sphere
        };
        if hot.solid_faces == 0 {
            let f = hot.first as usize;
            self.cover_face(frame, state, f, window, hot.thin, scratch);
            return;
        }
        // A receiver on the solid's surface, or within a hair of it (a
        // point the user put on the bark), sees no face from in front, or
        // one so close that its projection spans the plane's far field:
        // each open sector is tested against the solid, ray by ray.
        // So is a solid with few open sectors in its window.
        let by_rays = window
            .filter(|w| state.open_count(w) <= SOLID_POINT_MAX)
            .or_else(|| {
                (hot.thin || (len <= sr * (1.0 + NEAR_SURFACE) && self.touches(slot, frame.p)))
                    .then(|| window.unwrap_or_else(|| layout.whole()))
            });
        if let Some(w) = by_rays {
            scratch.stats.exact += 1;
            // The same planes as in `cover_listed`, normals in local axes. (A
            // shared helper for both measured 1.4 % more mask instructions on
            // the paper tree: the inliner then laid out the walk differently.)
            scratch.slab.clear();
            scratch.slab.extend(
                self.occluders.facing[hot.faces()]
                    .iter()
                    .flatten()
                    .map(|&(n, o)| (frame.local_dir(n), o - n.dot(frame.p))),
            );
            let slab = &scratch.slab;
            // The window is the cone's bounding box in rings and sectors:
            // its corners lie outside the cone, and the cone test costs one
            // dot product where the slab costs one per face.
            // (Inside the sphere every direction may meet the solid.)
            let threshold = if window.is_some() {
                cone_threshold(len, sr)
            } else {
                -1.0
            };
            state.test_candidates_with(&w, |d| d.dot(c) >= threshold && slab_hit(slab, d));
            return;
        }
        self.cover_solid(frame, state, slot, window, scratch);
    }

    /// Whether `p` lies on solid `slot`'s surface or within
    /// [`NEAR_SURFACE`] times its bounding radius outside it: behind, on or
    /// barely in front of every face's plane. (Deeper inside is
    /// [`Solids::contains`]'s case, caught before any walk.)
    fn touches(&self, slot: usize, p: DVec3) -> bool {
        let hot = self.polys[slot];
        let tol = NEAR_SURFACE * hot.radius;
        self.occluders.facing[hot.faces()]
            .iter()
            .flatten()
            .all(|&(n, o)| n.dot(p) - o <= tol)
    }

    /// Covers solid `slot` by arcs: wholly in front of the receiver, its
    /// projection is the convex hull of its vertices' projections, covered
    /// once; across the tangent plane, each face that looks at the receiver,
    /// clipped on its own. (Not inlined: the polygons' path keeps its own
    /// copy of [`MaskState::cover`].)
    #[inline(never)]
    fn cover_solid(
        &self,
        frame: &Frame,
        state: &mut MaskState,
        slot: usize,
        window: Option<Window>,
        scratch: &mut Scratch,
    ) {
        let hot = self.polys[slot];
        let Scratch {
            local,
            plane,
            hull,
            crossings,
            edges,
            stats,
            ..
        } = scratch;
        let hull_verts =
            &self.hull_verts[self.hull_start[slot] as usize..self.hull_start[slot + 1] as usize];
        local.clear();
        local.extend(hull_verts.iter().map(|&v| frame.local(v)));
        if local.iter().all(|&v| in_reach(v)) {
            stats.exact += 1;
            stats.arcs += 1;
            plane.clear();
            plane.extend(local.iter().map(|v| (v.x / v.z, v.y / v.z)));
            convex_hull(plane, hull);
            if hull.len() >= 3 {
                state.cover(hull, crossings, edges);
            }
            return;
        }
        if local.iter().all(|v| v.z <= 0.0) {
            return;
        }
        for f in hot.faces() {
            let (n, o) = self.occluders.facing[f].expect("a solid's face has an outward plane");
            if n.dot(frame.p) > o {
                self.cover_face(frame, state, f, window, false, scratch);
            }
        }
    }

    /// Covers face `f` of the sorted occluders, within `window` (the
    /// bounding-sphere window of its primitive; `None` when the receiver is
    /// inside that sphere); a `thin` one (a sliver) ray by ray.
    #[inline(always)]
    fn cover_face(
        &self,
        frame: &Frame,
        state: &mut MaskState,
        f: usize,
        window: Option<Window>,
        thin: bool,
        scratch: &mut Scratch,
    ) {
        let Scratch {
            local,
            clipped,
            spare,
            plane,
            crossings,
            edges,
            stats,
            ..
        } = scratch;
        stats.exact += 1;
        local.clear();
        local.extend(self.occluders.polygon(f).iter().map(|&v| frame.local(v)));
        // Behind the tangent plane, or in it.
        if local.iter().all(|v| v.z <= 0.0) {
            return;
        }
        if let Some(w) = window.filter(|w| w.count() <= POINT_TEST_MAX) {
            state.test_candidates(&w, local);
            return;
        }
        // A receiver on (or within a hair of) the polygon's plane sees it
        // edge-on: its projection reaches the plane's far field, where the
        // arcs lose precision (a receiver 1e-12 m off a leaf's plane, 0.1 m
        // from its edge, had 1216 of 2048 sectors occluded, none truly);
        // each open sector is tested against it, ray by ray.
        // So is a sliver (a leaf of zero or nearly zero width): its
        // projection's two long edges cross a ring's circle so close
        // together that rounding can swap the crossings, and the arc
        // between them then runs the wrong way round the ring (a zero-area
        // quad hid 1856 of 2048 sectors).
        if thin || near_plane(local) {
            let w = window.unwrap_or_else(|| state.layout.whole());
            state.test_candidates(&w, local);
            return;
        }
        let poly: &[DVec3] = if local.iter().all(|&v| in_reach(v)) {
            local
        } else {
            clip_to_reach(local, clipped, spare);
            clipped
        };
        if poly.len() < 3 {
            return;
        }
        stats.arcs += 1;
        plane.clear();
        plane.extend(poly.iter().map(|v| (v.x / v.z, v.y / v.z)));
        state.cover(plane, crossings, edges);
    }

    /// Masks of many receivers, in parallel: `points`, unit `normals` and the
    /// owner each receiver skips (`u32::MAX` for none). Returns
    /// `receivers * layout.mask_len()` words, receiver-major.
    pub fn masks(
        &self,
        layout: &MaskLayout,
        points: &[DVec3],
        normals: &[DVec3],
        skip: &[u32],
    ) -> Result<Vec<u64>> {
        self.masks_with_stats(layout, points, normals, skip)
            .map(|(m, _)| m)
    }

    /// [`Self::masks`], with the work done summed over receivers.
    pub fn masks_with_stats(
        &self,
        layout: &MaskLayout,
        points: &[DVec3],
        normals: &[DVec3],
        skip: &[u32],
    ) -> Result<(Vec<u64>, MaskStats)> {
        self.masks_counted(layout, points, normals, skip, &Progress::new())
    }

    /// [`Self::masks_with_stats`], adding to `progress` the receivers
    /// finished as it goes (blocks of a few at a time), so another thread can
    /// show the progress of a long run; when that thread calls
    /// [`Progress::stop`], the threads stop after their current block and
    /// the call returns [`Error::Interrupted`].
    pub fn masks_counted(
        &self,
        layout: &MaskLayout,
        points: &[DVec3],
        normals: &[DVec3],
        skip: &[u32],
        progress: &Progress,
    ) -> Result<(Vec<u64>, MaskStats)> {
        if points.len() != normals.len() || points.len() != skip.len() {
            let wrong = if points.len() != normals.len() {
                "normals"
            } else {
                "skip"
            };
            return Err(Error::parameter(
                wrong,
                format!(
                    "needs one normal and one skip id per point: {} points, {} normals, {} ids",
                    points.len(),
                    normals.len(),
                    skip.len()
                ),
            ));
        }
        for (i, nrm) in normals.iter().enumerate() {
            if !nrm.is_finite() || (nrm.length() - 1.0).abs() > 1e-6 {
                return Err(Error::geometry(
                    "receiver",
                    i,
                    "normal is not a unit vector",
                ));
            }
            if !points[i].is_finite() {
                return Err(Error::geometry("receiver", i, "has a non-finite position"));
            }
        }
        let len = layout.mask_len();
        let words = points.len().saturating_mul(len);
        if words > MAX_MASK_WORDS {
            return Err(Error::Limit {
                message: format!(
                    "occlusion masks: {} receivers * {len} words ({} rings, {} words a ring) \
                     = {words} words exceeds {MAX_MASK_WORDS} (8 GiB); use fewer rings, \
                     sectors or mask samples, or fewer receivers",
                    points.len(),
                    layout.rings,
                    layout.words
                ),
            });
        }
        let mut out = vec![0u64; words];
        // Receivers in space-filling-curve order, so the ones a thread does
        // in turn are neighbours and find the same nodes in cache.
        let mut work: Vec<Work<'_>> = out
            .chunks_mut(len)
            .enumerate()
            .map(|(i, m)| (0, i, m))
            .collect();
        let keys = morton_keys(points);
        for w in work.iter_mut() {
            w.0 = keys[w.1];
        }
        work.sort_unstable_by_key(|w| w.0);
        // Blocks of neighbours handed out in curve order from one cursor, so
        // that the threads work side by side along the curve and share the
        // last-level cache's nodes, instead of each walking its own half.
        const BLOCK: usize = 8;
        let blocks: Vec<Mutex<&mut [Work<'_>]>> = work.chunks_mut(BLOCK).map(Mutex::new).collect();
        let next = AtomicUsize::new(0);
        let per_thread = rayon::broadcast(|_| {
            let mut stats = MaskStats::default();
            loop {
                if progress.stopped() {
                    break;
                }
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(block) = blocks.get(k) else { break };
                let mut block = block.lock().unwrap_or_else(|e| e.into_inner());
                for (_, i, m) in block.iter_mut() {
                    let i = *i;
                    let s = (skip[i] != u32::MAX).then_some(skip[i]);
                    stats.add(&self.mask_into(layout, points[i], normals[i], s, m));
                }
                progress.done.fetch_add(block.len(), Ordering::Relaxed);
            }
            stats
        });
        if progress.stopped() {
            return Err(Error::Interrupted);
        }
        let mut stats = MaskStats::default();
        for s in &per_thread {
            stats.add(s);
        }
        Ok((out, stats))
    }
}

/// One receiver's work in [`OcclusionScene::masks_with_stats`]: its curve
/// key, its index and its mask.
type Work<'a> = (u64, usize, &'a mut [u64]);

/// A 63-bit Morton (Z-order) key of each point within the points' box.
fn morton_keys(points: &[DVec3]) -> Vec<u64> {
    let mut b = Aabb::empty();
    for &p in points {
        b.grow(p);
    }
    let ext = (b.hi - b.lo).max_element().max(1e-300);
    let spread = |v: u64| {
        // Interleave the low 21 bits of v with two zero bits between each.
        let mut x = v & 0x1f_ffff;
        x = (x | x << 32) & 0x1f00000000ffff;
        x = (x | x << 16) & 0x1f0000ff0000ff;
        x = (x | x << 8) & 0x100f00f00f00f00f;
        x = (x | x << 4) & 0x10c30c30c30c30c3;
        (x | x << 2) & 0x1249249249249249
    };
    let scale = ((1u64 << 21) - 1) as f64 / ext;
    points
        .iter()
        .map(|&p| {
            let q = (p - b.lo) * scale;
            spread(q.x as u64) | spread(q.y as u64) << 1 | spread(q.z as u64) << 2
        })
        .collect()
}

/// The range of `order` under each node, from node `ni` down.
fn node_ranges(nodes: &[Node], ni: usize, out: &mut [(usize, usize)]) -> (usize, usize) {
    let nd = nodes[ni];
    let r = if nd.count > 0 {
        (nd.first as usize, (nd.first + nd.count) as usize)
    } else {
        let a = node_ranges(nodes, nd.first as usize, out);
        let b = node_ranges(nodes, nd.first as usize + 1, out);
        (a.0, b.1)
    };
    out[ni] = r;
    r
}

/// Bins per axis of [`cost_split`].
const SPLIT_BINS: usize = 32;

/// The squared diagonal of a box: a node's cost in [`cost_split`]. The walk
/// tests a node's bounding sphere, whose cone from a receiver at distance d
/// has solid angle about π r² / d², so a node is entered about in
/// proportion to r², the box's squared half-diagonal. (Cachegrind over the
/// masks at 32 x 64: 6.6 % fewer instructions on the paper preset and 4.1 %
/// on every 50th receiver of the big preset's 103k leaves than median
/// splits of the longest axis; the surface area, the ray tracers' measure,
/// gave 5.2 % and 2.8 % with 16 bins.)
fn split_cost(b: &Aabb) -> f64 {
    (b.hi - b.lo).length_squared()
}

/// Partitions `order` (polygons under one node, centroids' box `cb`) at
/// the split of least cost `n_left * cost(left box) + n_right *
/// cost(right box)` among [`SPLIT_BINS`] equal bins of the centroids
/// along each axis ([`split_cost`]); returns the size of the left part, or
/// `None` when every centroid falls in one bin.
fn cost_split(order: &mut [u32], cb: &Aabb, boxes: &[Aabb], centers: &[DVec3]) -> Option<usize> {
    let bin_of = |axis: usize, i: u32| {
        let (lo, ext) = (cb.lo[axis], cb.hi[axis] - cb.lo[axis]);
        (((centers[i as usize][axis] - lo) / ext * SPLIT_BINS as f64) as usize).min(SPLIT_BINS - 1)
    };
    // (cost, axis, last bin of the left part)
    let mut best: Option<(f64, usize, usize)> = None;
    for axis in 0..3 {
        if cb.hi[axis] - cb.lo[axis] <= 0.0 {
            continue;
        }
        let mut bins = [(Aabb::empty(), 0usize); SPLIT_BINS];
        for &i in order.iter() {
            let b = &mut bins[bin_of(axis, i)];
            b.0.merge(&boxes[i as usize]);
            b.1 += 1;
        }
        // right[b]: the cost of bins b.. as one part.
        let mut right = [0.0; SPLIT_BINS];
        let (mut acc, mut n) = (Aabb::empty(), 0usize);
        for b in (1..SPLIT_BINS).rev() {
            acc.merge(&bins[b].0);
            n += bins[b].1;
            right[b] = if n > 0 {
                split_cost(&acc) * n as f64
            } else {
                0.0
            };
        }
        let (mut acc, mut n) = (Aabb::empty(), 0usize);
        for s in 0..SPLIT_BINS - 1 {
            acc.merge(&bins[s].0);
            n += bins[s].1;
            if n == 0 || n == order.len() {
                continue;
            }
            let cost = split_cost(&acc) * n as f64 + right[s + 1];
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, s));
            }
        }
    }
    let (_, axis, s) = best?;
    let mut mid = 0;
    for k in 0..order.len() {
        if bin_of(axis, order[k]) <= s {
            order.swap(k, mid);
            mid += 1;
        }
    }
    Some(mid)
}

/// Recursively splits `order[lo..]` under node `ni`.
fn build(
    nodes: &mut Vec<Node>,
    ni: usize,
    order: &mut [u32],
    offset: usize,
    boxes: &[Aabb],
    centers: &[DVec3],
) {
    let mut bounds = Aabb::empty();
    let mut cb = Aabb::empty();
    for &i in order.iter() {
        bounds.merge(&boxes[i as usize]);
        cb.grow(centers[i as usize]);
    }
    if order.len() <= LEAF_SIZE {
        nodes[ni] = Node {
            bounds,
            first: offset as u32,
            count: order.len() as u32,
        };
        return;
    }
    let mid = match cost_split(order, &cb, boxes, centers) {
        Some(mid) => mid,
        None => {
            // Centroids too close to bin: the median of the longest axis.
            let ext = cb.hi - cb.lo;
            let axis = if ext.x >= ext.y && ext.x >= ext.z {
                0
            } else if ext.y >= ext.z {
                1
            } else {
                2
            };
            let mid = order.len() / 2;
            order.select_nth_unstable_by(mid, |&a, &b| {
                centers[a as usize][axis].total_cmp(&centers[b as usize][axis])
            });
            mid
        }
    };
    let first = nodes.len();
    nodes.push(Node {
        bounds: Aabb::empty(),
        first: 0,
        count: 0,
    });
    nodes.push(Node {
        bounds: Aabb::empty(),
        first: 0,
        count: 0,
    });
    nodes[ni] = Node {
        bounds,
        first: first as u32,
        count: 0,
    };
    let (left, right) = order.split_at_mut(mid);
    build(nodes, first, left, offset, boxes, centers);
    build(nodes, first + 1, right, offset + mid, boxes, centers);
}

/// Buffers reused across the polygons of one receiver.
#[derive(Default)]
struct Scratch {
    local: Vec<DVec3>,
    /// A solid's face planes for the receiver: normal and `offset - n . p`.
    slab: Vec<(DVec3, f64)>,
    /// A solid's projected silhouette.
    hull: Vec<(f64, f64)>,
    clipped: Vec<DVec3>,
    /// The clip's other buffer.
    spare: Vec<DVec3>,
    plane: Vec<(f64, f64)>,
    crossings: Vec<(f64, bool)>,
    edges: Vec<Edge>,
    stats: MaskStats,
}

/// A projected edge's line: unit direction (x, y), signed distance from the
/// centre, `a . e` of its start `a`, its length, and the squared distances
/// from the centre of its start and end.
type Edge = (f64, f64, f64, f64, f64, f64, f64);

/// The open sector centres listed for one leaf node, structure of arrays so
/// a polygon's cone test runs over all of them at once: unit directions in
/// world axes (so the polygons and spheres they are tested against need
/// only be moved to the receiver, not rotated into its frame: 3 % fewer
/// mask instructions at 103k leaves, 0.6 % on the paper tree), the sector
/// (`ring * words + j / 64`, `1 << j % 64`) of each, and which entries are
/// still open.
struct OpenList {
    x: [f64; LIST_MAX],
    y: [f64; LIST_MAX],
    z: [f64; LIST_MAX],
    xf: [f32; LIST_MAX],
    yf: [f32; LIST_MAX],
    zf: [f32; LIST_MAX],
    word: [u32; LIST_MAX],
    bit: [u64; LIST_MAX],
    len: usize,
    /// Bit i set: entry i is still open.
    alive: u64,
}

impl Default for OpenList {
    fn default() -> Self {
        OpenList {
            x: [0.0; LIST_MAX],
            y: [0.0; LIST_MAX],
            z: [0.0; LIST_MAX],
            xf: [0.0; LIST_MAX],
            yf: [0.0; LIST_MAX],
            zf: [0.0; LIST_MAX],
            word: [0; LIST_MAX],
            bit: [0; LIST_MAX],
            len: 0,
            alive: 0,
        }
    }
}

impl OpenList {
    /// Per lane of `spheres` (a leaf node's polygons, centre `c` from the
    /// receiver in world axes, radius r): the entries whose direction `d`
    /// lies in the cone from the receiver that touches the sphere,
    /// `d . c >= sqrt(t2)` with `t2 = |c|^2 - r^2`, tested squared; and, as
    /// bits, the lanes whose sphere holds the receiver (`t2 <= 0`, where
    /// the test means nothing). Entries in the outer loop, the node's
    /// polygons in the inner one, so the tests run a node's lanes at once.
    ///
    /// In single precision (four lanes per SSE2 operation instead of two;
    /// 5 % fewer mask instructions on the paper tree, 0.8 % at 103k leaves)
    /// and conservative, so every entry the double-precision test admits is
    /// kept and the exact edge-plane test that follows decides as before:
    /// the f32 dot product errs by under 6 * 2^-24 |c|_1, so it is raised
    /// by a slack of 1e-6 |c|_1 (then `d >= 0` is kept), and t2 is lowered
    /// by a factor 1 - 1e-6, more than the squaring's rounding (a lane whose
    /// sphere is within 1e-12 m of the receiver is `near`, so no value
    /// comes near f32's underflow).
    #[inline]
    fn cone_hits(&self, f: &Frame, spheres: &LeafSpheres) -> ([u64; LEAF], u32) {
        // Centres from the receiver, slack and t2, in f32.
        let mut cx = [0f32; LEAF];
        let mut cy = [0f32; LEAF];
        let mut cz = [0f32; LEAF];
        let mut slack = [0f32; LEAF];
        let mut t2 = [0f32; LEAF];
        let mut near = 0u32;
        for p in 0..LEAF {
            let c = DVec3::new(spheres.x[p], spheres.y[p], spheres.z[p]) - f.p;
            let t = c.length_squared() - spheres.r2[p];
            near |= u32::from(t <= 0.0) << p;
            (cx[p], cy[p], cz[p]) = (c.x as f32, c.y as f32, c.z as f32);
            slack[p] = (1e-6 * (c.x.abs() + c.y.abs() + c.z.abs())) as f32;
            t2[p] = (t * (1.0 - 1e-6)) as f32;
        }
        // The hits of entries `from..to` (at most 32) as bits `e - from`:
        // 32-bit words, so the lanes' bits pack four to an SSE2 register
        // like their f32 tests.
        let word = |from: usize, to: usize| {
            let mut bits = [0u32; LEAF];
            for e in from..to {
                let (ex, ey, ez) = (self.xf[e], self.yf[e], self.zf[e]);
                let bit = 1u32 << (e - from);
                for p in 0..LEAF {
                    let u = ex * cx[p] + ey * cy[p] + ez * cz[p] + slack[p];
                    let inside = (u >= 0.0) & (u * u >= t2[p]);
                    bits[p] |= bit & (inside as u32).wrapping_neg();
                }
            }
            bits
        };
        let half = self.len.min(32);
        let (lo, hi) = (word(0, half), word(half, self.len));
        let mut hits = [0u64; LEAF];
        for p in 0..LEAF {
            hits[p] = u64::from(lo[p]) | u64::from(hi[p]) << 32;
        }
        (hits, near)
    }
}

/// Work shared with another thread: the receivers finished so far (for a
/// progress bar), and a request to stop (Ctrl-C), both read and written
/// without locks.
#[derive(Debug, Default)]
pub struct Progress {
    done: AtomicUsize,
    stop: AtomicBool,
}

impl Progress {
    /// Nothing done, not stopped.
    pub fn new() -> Self {
        Self::default()
    }

    /// Receivers finished so far.
    pub fn done(&self) -> usize {
        self.done.load(Ordering::Relaxed)
    }

    /// Asks the computation to stop as soon as its threads finish their
    /// current block of receivers.
    pub fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// Whether [`Self::stop`] was called.
    pub fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

/// What the mask computation did, summed over receivers: how much of the
/// tree each receiver had to look at (docs/visibility.md reports these).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MaskStats {
    /// Hierarchy nodes visited.
    pub nodes: u64,
    /// Leaf nodes whose open in-cone sectors were listed (at least one).
    pub listed_nodes: u64,
    /// Open sectors listed, summed over listed nodes.
    pub listed_sectors: u64,
    /// Polygons whose vertices were transformed (exact tests).
    pub exact: u64,
    /// Polygons covered by arcs (large projections).
    pub arcs: u64,
}

impl MaskStats {
    fn add(&mut self, o: &MaskStats) {
        self.nodes += o.nodes;
        self.listed_nodes += o.listed_nodes;
        self.listed_sectors += o.listed_sectors;
        self.exact += o.exact;
        self.arcs += o.arcs;
    }
}

/// A receiver's frame: origin and axes.
struct Frame {
    p: DVec3,
    t: DVec3,
    b: DVec3,
    n: DVec3,
}

impl Frame {
    /// A world point in the frame's local axes, from its origin.
    #[inline]
    fn local(&self, v: DVec3) -> DVec3 {
        to_local(v - self.p, self.t, self.b, self.n)
    }

    /// A world direction in the frame's local axes.
    #[inline]
    fn local_dir(&self, d: DVec3) -> DVec3 {
        to_local(d, self.t, self.b, self.n)
    }

    /// A local direction in world axes.
    #[inline]
    fn world(&self, d: DVec3) -> DVec3 {
        to_world(d, self.t, self.b, self.n)
    }
}

/// Whether local point `v` lies strictly inside the clip's pyramid
/// (see [`CLIP_REACH`]).
#[inline]
fn in_reach(v: DVec3) -> bool {
    v.x.abs().max(v.y.abs()) < CLIP_REACH * v.z
}

/// Sutherland–Hodgman clip of a polygon (local frame) to the pyramid
/// `|x|, |y| <= CLIP_REACH z` (see [`CLIP_REACH`]), one side plane at a
/// time, skipping the planes no vertex is outside; `spare` is scratch.
/// Every plane passes through the receiver, so the clip is the same at
/// every scale.
fn clip_to_reach(poly: &[DVec3], out: &mut Vec<DVec3>, spare: &mut Vec<DVec3>) {
    out.clear();
    out.extend_from_slice(poly);
    for (sx, sy) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
        // Signed distance (times a constant) inside the side plane.
        let inside = |v: DVec3| CLIP_REACH * v.z - (sx * v.x + sy * v.y);
        if out.iter().all(|&v| inside(v) >= 0.0) {
            continue;
        }
        std::mem::swap(out, spare);
        out.clear();
        let k = spare.len();
        for i in 0..k {
            let (a, b) = (spare[i], spare[(i + 1) % k]);
            let (da, db) = (inside(a), inside(b));
            if da >= 0.0 {
                out.push(a);
            }
            if (da >= 0.0) != (db >= 0.0) {
                out.push(a + (b - a) * (da / (da - db)));
            }
        }
        if out.len() < 3 {
            out.clear();
            return;
        }
    }
}

/// One receiver's mask while it is being filled.
struct MaskState<'a> {
    layout: &'a MaskLayout,
    mask: &'a mut [u64],
    /// Occluded sectors so far.
    set: usize,
    /// Bits of the last word of a ring.
    tail: u64,
}

/// The words of a ring's sectors `j0..=j1` (`j0 <= j1`): each word's index
/// within the ring and the bits of the run in it.
#[inline]
fn run_words(j0: usize, j1: usize) -> impl Iterator<Item = (usize, u64)> {
    let (w0, w1) = (j0 / 64, j1 / 64);
    (w0..=w1).map(move |wi| {
        let lo = if wi == w0 { j0 % 64 } else { 0 };
        let hi = if wi == w1 { j1 % 64 } else { 63 };
        (wi, (u64::MAX >> (63 - hi)) & (u64::MAX << lo))
    })
}

impl<'a> MaskState<'a> {
    fn new(layout: &'a MaskLayout, mask: &'a mut [u64]) -> Self {
        let rem = layout.sectors % 64;
        let tail = if rem == 0 {
            u64::MAX
        } else {
            (1u64 << rem) - 1
        };
        MaskState {
            layout,
            mask,
            set: 0,
            tail,
        }
    }

    fn full(&self) -> bool {
        self.set == self.layout.rings * self.layout.sectors
    }

    /// Sets bits `j0..=j1` (no wrap, `j1 < m`) of ring `k`.
    fn set_run(&mut self, k: usize, j0: usize, j1: usize) {
        let w = self.layout.words;
        let base = k * w;
        for (wi, bits) in run_words(j0, j1) {
            let old = self.mask[base + wi];
            let new = old | bits;
            self.set += (new ^ old).count_ones() as usize;
            self.mask[base + wi] = new;
        }
    }

    /// Whether some sector of the `runs` of ring `k` is not yet occluded.
    #[inline]
    fn any_open(&self, k: usize, runs: &[Option<(usize, usize)>; 2]) -> bool {
        let base = k * self.layout.words;
        runs.iter()
            .flatten()
            .any(|&(j0, j1)| run_words(j0, j1).any(|(wi, run)| !self.mask[base + wi] & run != 0))
    }

    /// Whether ring `k` is fully occluded.
    fn ring_full(&self, k: usize) -> bool {
        let w = self.layout.words;
        let row = &self.mask[k * w..(k + 1) * w];
        row[..w - 1].iter().all(|&x| x == u64::MAX) && row[w - 1] & self.tail == self.tail
    }

    #[inline]
    fn sector_runs(&self, a0: f64, a1: f64) -> [Option<(usize, usize)>; 2] {
        self.layout.sector_runs(a0, a1)
    }

    /// Whether a bounding sphere (world centre, radius [m]) could occlude a
    /// sector not yet occluded (true may be wrong; false never is).
    ///
    /// While fewer than half the sectors are occluded, only the tangent
    /// plane is tested: on the paper preset the cone of an inner node
    /// held an open sector in 94 % of the tests, so the window and its
    /// scan cost more than they culled. Counted by cachegrind over the
    /// masks at 32 x 64: 3.9 % fewer instructions on the paper preset, 0.4 %
    /// more on the big preset at 13k leaves (never testing inner nodes would
    /// save 5.2 % on the first but cost 10.6 % on the second). Small
    /// cones (radius under 0.11 of the distance, half-angle under about
    /// 6 deg) are tested anyway: their window is a few sectors, cheap to
    /// scan and likelier to be covered (no change on the paper preset,
    /// 0.15 % fewer instructions at 13k leaves, 2.6 % at 103k; at 0.15:
    /// +0.4 % and -3.4 %, at 0.25: +1.6 % and -4.0 % on the paper preset
    /// and 103k; testing every inner node once a quarter of the sectors is
    /// occluded: +1.1 % and -2.6 %).
    #[inline]
    fn sphere_may_add(&self, f: &Frame, center: DVec3, radius: f64) -> bool {
        let c = f.local(center);
        if c.z <= -radius {
            return false; // wholly behind the tangent plane
        }
        let len = c.length();
        if len <= radius {
            return !self.full(); // the receiver is inside
        }
        if 2 * self.set < self.layout.rings * self.layout.sectors && radius > SMALL_CONE * len {
            return true;
        }
        match self.layout.cone_window(c, len, radius) {
            Some(w) => self.open_in_cone(&w, c, len, radius),
            None => false,
        }
    }

    /// Lists the not yet occluded sectors of window `w` whose centre
    /// direction lies inside the cone around the sphere of local centre `c`
    /// and `radius`; stops (returning false) past [`LIST_MAX`] of them. The
    /// listed directions are written in world axes (frame `f`).
    #[inline]
    fn open_in_cone_list(
        &self,
        f: &Frame,
        w: &Window,
        c: DVec3,
        len: f64,
        radius: f64,
        out: &mut OpenList,
    ) -> bool {
        let threshold = cone_threshold(len, radius);
        let (m, words) = (self.layout.sectors, self.layout.words);
        let dirs = &self.layout.directions;
        // Every open sector is written at the end of the list, which grows
        // only for those inside the cone: no branch on the cone test.
        let mut n = 0usize;
        let mut fits = true;
        'rings: for ring in w.k0..=w.k1 {
            for &(j0, j1) in w.runs.iter().flatten() {
                for (wi, run) in run_words(j0, j1) {
                    let mut open = !self.mask[ring * words + wi] & run;
                    while open != 0 {
                        let j = wi * 64 + open.trailing_zeros() as usize;
                        open &= open - 1;
                        if n == LIST_MAX {
                            if dirs[ring * m + j].dot(c) >= threshold {
                                fits = false;
                                break 'rings;
                            }
                            continue;
                        }
                        let d = dirs[ring * m + j];
                        (out.x[n], out.y[n], out.z[n]) = (d.x, d.y, d.z);
                        out.word[n] = (ring * words + wi) as u32;
                        out.bit[n] = 1u64 << (j % 64);
                        n += (d.dot(c) >= threshold) as usize;
                    }
                }
            }
        }
        out.len = n;
        // The listed directions in world axes, for the tests that follow.
        for i in 0..n {
            let e = f.world(DVec3::new(out.x[i], out.y[i], out.z[i]));
            (out.x[i], out.y[i], out.z[i]) = (e.x, e.y, e.z);
            (out.xf[i], out.yf[i], out.zf[i]) = (e.x as f32, e.y as f32, e.z as f32);
        }
        out.alive = if out.len == 64 {
            u64::MAX
        } else {
            (1u64 << out.len) - 1
        };
        fits
    }

    /// Tests the `candidates` entries of `list` (still open) exactly against
    /// the convex polygon `v` (from the receiver, in world axes like the
    /// list's directions), as [`Self::test_candidates`] does, and marks
    /// those covered occluded.
    fn test_listed(&mut self, list: &mut OpenList, candidates: u64, v: &[DVec3]) {
        with_edge_planes(v, |planes| {
            self.test_listed_with(list, candidates, |d| inside(planes, d))
        });
    }

    /// Marks occluded the `candidates` entries of `list` whose direction
    /// (world axes) `hit` holds, and drops them from the list.
    #[inline]
    fn test_listed_with(
        &mut self,
        list: &mut OpenList,
        candidates: u64,
        hit: impl Fn(DVec3) -> bool,
    ) {
        let mut todo = candidates;
        while todo != 0 {
            let i = todo.trailing_zeros() as usize;
            todo &= todo - 1;
            let d = DVec3::new(list.x[i], list.y[i], list.z[i]);
            // Without branches: whether a candidate is covered is hard to
            // predict.
            let hit = hit(d) as u64;
            list.alive &= !(hit << i);
            let wi = list.word[i] as usize;
            let old = self.mask[wi];
            let new = old | (list.bit[i] & hit.wrapping_neg());
            self.set += (new != old) as usize;
            self.mask[wi] = new;
        }
    }

    /// The number of not yet occluded sectors of window `w`.
    #[inline]
    fn open_count(&self, w: &Window) -> usize {
        let words = self.layout.words;
        let mut n = 0;
        for ring in w.k0..=w.k1 {
            for &(j0, j1) in w.runs.iter().flatten() {
                for (wi, run) in run_words(j0, j1) {
                    n += (!self.mask[ring * words + wi] & run).count_ones() as usize;
                }
            }
        }
        n
    }

    /// Whether some not yet occluded sector of window `w` has its centre
    /// direction inside the cone from the receiver around the sphere of
    /// local centre `c` (`|c| = len`) and `radius`: exactly whether an open
    /// sector-centre ray can meet the sphere.
    #[inline]
    fn open_in_cone(&self, w: &Window, c: DVec3, len: f64, radius: f64) -> bool {
        let threshold = cone_threshold(len, radius);
        let (m, words) = (self.layout.sectors, self.layout.words);
        for ring in w.k0..=w.k1 {
            for &(j0, j1) in w.runs.iter().flatten() {
                for (wi, run) in run_words(j0, j1) {
                    let mut open = !self.mask[ring * words + wi] & run;
                    while open != 0 {
                        let j = wi * 64 + open.trailing_zeros() as usize;
                        if self.layout.directions[ring * m + j].dot(c) >= threshold {
                            return true;
                        }
                        open &= open - 1;
                    }
                }
            }
        }
        false
    }

    /// Tests each not yet occluded sector of window `w` exactly against the
    /// convex polygon `v` (local frame): the sector's centre direction is
    /// occluded when it lies on the inner side of every edge plane
    /// `v_i x v_(i+1)` through the receiver. Rays with z > 0 only, so no
    /// clipping is needed.
    fn test_candidates(&mut self, w: &Window, v: &[DVec3]) {
        with_edge_planes(v, |planes| {
            self.test_candidates_with(w, |d| inside(planes, d))
        });
    }

    /// Marks occluded the not yet occluded sectors of window `w` whose
    /// centre direction (local frame) `hit` holds.
    #[inline]
    fn test_candidates_with(&mut self, w: &Window, hit: impl Fn(DVec3) -> bool) {
        let (m, words) = (self.layout.sectors, self.layout.words);
        for ring in w.k0..=w.k1 {
            for &(j0, j1) in w.runs.iter().flatten() {
                for (wi, run) in run_words(j0, j1) {
                    let at = ring * words + wi;
                    let mut open = !self.mask[at] & run;
                    let mut hits = 0u64;
                    while open != 0 {
                        let b = open.trailing_zeros() as usize;
                        open &= open - 1;
                        let d = self.layout.directions[ring * m + wi * 64 + b];
                        hits |= (hit(d) as u64) << b;
                    }
                    self.set += hits.count_ones() as usize;
                    self.mask[at] |= hits;
                }
            }
        }
    }

    /// Marks the sectors whose centres lie inside the convex projected polygon
    /// `q` (plane coordinates, either orientation).
    fn cover(&mut self, q: &[(f64, f64)], crossings: &mut Vec<(f64, bool)>, edges: &mut Vec<Edge>) {
        let k = q.len();
        let mut area2 = 0.0;
        for i in 0..k {
            let (a, b) = (q[i], q[(i + 1) % k]);
            area2 += a.0 * b.1 - a.1 * b.0;
        }
        if area2 == 0.0 || !area2.is_finite() {
            return;
        }
        let ccw = area2 > 0.0;
        let r2_max = q.iter().fold(0.0f64, |m, p| m.max(p.0 * p.0 + p.1 * p.1));
        let span = angular_span(q);
        let r2_min = match span {
            None => 0.0,
            Some(_) => (0..k)
                .map(|i| segment_distance2(q[i], q[(i + 1) % k]))
                .fold(f64::INFINITY, f64::min),
        };
        let Some((k0, k1)) = self.layout.ring_range(r2_min, r2_max) else {
            return;
        };
        // Small projections (most occluders: far leaves) cover few candidate
        // sectors: test each candidate centre exactly. Large ones: arcs.
        let mut span_runs = None;
        if let Some((a0, a1)) = span {
            let runs = self.sector_runs(a0 - ANGLE_TOL, a1 + ANGLE_TOL);
            span_runs = Some(runs);
            let per_ring: usize = runs.iter().flatten().map(|&(j0, j1)| j1 - j0 + 1).sum();
            if per_ring * (k1 - k0 + 1) <= POINT_TEST_MAX {
                let m = self.layout.sectors;
                for ring in k0..=k1 {
                    for &(j0, j1) in runs.iter().flatten() {
                        for j in j0..=j1 {
                            let wi = ring * self.layout.words + j / 64;
                            let bit = 1u64 << (j % 64);
                            if self.mask[wi] & bit == 0
                                && point_in_convex(q, ccw, self.layout.centers[ring * m + j])
                            {
                                self.mask[wi] |= bit;
                                self.set += 1;
                            }
                        }
                    }
                }
                return;
            }
        }
        // Each edge's line, once for all rings: unit direction e, distance h
        // from the centre (signed), the foot of the perpendicular, and a . e.
        // The line meets a ring's circle at foot ± w e, w = sqrt(c² - h²):
        // stable even when clipped vertices project very far out.
        edges.clear();
        for i in 0..k {
            let (a, b) = if ccw {
                (q[i], q[(i + 1) % k])
            } else {
                (q[(i + 1) % k], q[i])
            };
            let d = (b.0 - a.0, b.1 - a.1);
            let len = (d.0 * d.0 + d.1 * d.1).sqrt();
            if len == 0.0 {
                continue;
            }
            let e = (d.0 / len, d.1 / len);
            let h = a.1 * e.0 - a.0 * e.1; // a · (-e.y, e.x)
            let r2 = (a.0 * a.0 + a.1 * a.1, b.0 * b.0 + b.1 * b.1);
            edges.push((e.0, e.1, h, a.0 * e.0 + a.1 * e.1, len, r2.0, r2.1));
        }
        for ring in k0..=k1 {
            // Nothing to add where every sector of the polygon's angular
            // span (or, around the centre, the whole ring) is occluded.
            let open = match span_runs {
                Some(runs) => self.any_open(ring, &runs),
                None => !self.ring_full(ring),
            };
            if !open {
                continue;
            }
            let c = self.layout.center_radii[ring];
            let c2 = c * c;
            crossings.clear();
            for &(ex, ey, h, ae, len, ra2, rb2) in edges.iter() {
                let w2 = c2 - h * h;
                let (a_in, b_in) = (ra2 < c2, rb2 < c2);
                if w2 <= 0.0 && a_in == b_in {
                    continue;
                }
                let w = w2.max(0.0).sqrt();
                let foot = (-h * ey, h * ex);
                // The line meets the circle at foot ∓ w e, at `t = ∓w - a.e`
                // along the edge from a. Moving counter-clockwise on the
                // circle from a crossing x, we enter the polygon when the
                // circle's tangent (-x.y, x.x) points to the left of the
                // (counter-clockwise) edge, that is when e . x = ±w > 0: at
                // foot + w e. Which crossings lie on the edge follows from
                // whether its ends are inside the circle, each vertex decided
                // once for both its edges (from t, rounding could drop a
                // crossing at a vertex on the circle from both edges, or
                // keep it on both): the first where the edge comes in, the
                // second where it goes out, both where it passes from
                // outside to outside through the circle.
                let through = !a_in && !b_in && (0.0..=len).contains(&-ae);
                let first = (!a_in && b_in) || through;
                let second = (a_in && !b_in) || through;
                for (sgn, enter, on) in [(-1.0, false, first), (1.0, true, second)] {
                    if on {
                        let x = (foot.0 + sgn * w * ex, foot.1 + sgn * w * ey);
                        crossings.push((pseudo_angle(x.1, x.0), enter));
                    }
                }
            }
            if !crossings.is_empty() {
                crossings.sort_by(|a, b| a.0.total_cmp(&b.0));
                cancel_touches(crossings);
            }
            if crossings.is_empty() {
                // The circle is wholly inside or wholly outside.
                if point_in_convex(q, ccw, (c, 0.0)) {
                    self.set_run(ring, 0, self.layout.sectors - 1);
                }
                continue;
            }
            let nc = crossings.len();
            // Arcs run from each entering crossing to the next exit.
            for i in 0..nc {
                let (a0, enter) = crossings[i];
                if !enter {
                    continue;
                }
                let mut jdx = i + 1;
                while jdx < i + nc && crossings[jdx % nc].1 {
                    jdx += 1;
                }
                let mut a1 = crossings[jdx % nc].0;
                if a1 <= a0 {
                    a1 += 4.0;
                }
                for (j0, j1) in self.layout.pseudo_runs(a0, a1).into_iter().flatten() {
                    self.set_run(ring, j0, j1);
                }
            }
        }
    }
}

/// An upper bound of `asin(x)` [rad] for `0 <= x <= 1`, equal at both ends
/// and within 0.2 rad: `x + (π/2 - 1) x³`. The difference g from asin has
/// g(0) = g'(0) = 0 and is convex up to x ≈ 0.75 (so positive there) and
/// concave beyond, down to g(1) = 0.
#[inline]
fn asin_upper(x: f64) -> f64 {
    x + (PI / 2.0 - 1.0) * x * x * x
}

/// Crossings closer than this on a ring's circle (pseudo-angle, about
/// 1.6e-9 rad) are one point.
const TOUCH_TOL: f64 = 1e-9;

/// Removes from a ring's crossings (sorted by pseudo-angle, cyclically) each
/// pair of opposite kinds at one point: where the circle passes through a
/// vertex that the polygon touches it with from outside (or an edge tangent
/// from inside), the two edges' crossings come at the same angle up to
/// rounding, in either order. Left in, the pair would either cover nothing
/// or, in the wrong order, the whole ring; removed, the arcs are those of
/// the rest. (A sector centre would have to lie within the tolerance of the
/// touching point to be affected: a tie.)
fn cancel_touches(crossings: &mut Vec<(f64, bool)>) {
    let mut i = 0;
    while crossings.len() >= 2 && i < crossings.len() {
        let n = crossings.len();
        let j = (i + 1) % n;
        let gap = if j == 0 {
            crossings[0].0 + 4.0 - crossings[i].0
        } else {
            crossings[j].0 - crossings[i].0
        };
        if gap < TOUCH_TOL && crossings[i].1 != crossings[j].1 {
            crossings.remove(i.max(j));
            crossings.remove(i.min(j));
            i = i.saturating_sub(1);
        } else {
            i += 1;
        }
    }
}

/// A monotone stand-in for the angle of `(x, y)` in `[0, 2π)`: a value in
/// `[0, 4)` that orders directions exactly as their angles do, from one
/// division (the "diamond angle").
#[inline]
fn pseudo_angle(y: f64, x: f64) -> f64 {
    if y >= 0.0 {
        if x >= 0.0 {
            y / (x + y)
        } else {
            1.0 - x / (y - x)
        }
    } else if x < 0.0 {
        2.0 - y / (-x - y)
    } else {
        3.0 + x / (x - y)
    }
}

/// Widening of approximate angular ranges [rad]; [`fast_atan2`] errs by
/// less than 2e-5 rad, and every candidate sector is then tested exactly.
const ANGLE_TOL: f64 = 1e-4;

/// Above this many candidate sectors a polygon is covered by arcs instead of
/// point tests.
const POINT_TEST_MAX: usize = 24;

/// A solid (branch prism) whose window holds at most this many open
/// sectors has each tested on its own ([`slab_hit`]); with more, its
/// silhouette is covered by arcs.
const SOLID_POINT_MAX: usize = 48;

/// A receiver this close to a solid's surface, relative to its bounding
/// radius, has that solid tested ray by ray (see `cover_one`): nearer, its
/// faces' projections reach coordinates of 1e5 and more, and the arcs lose
/// precision (a point 1e-9 m off a branch's edge saw 13 % more sky than one
/// 1e-6 m off; one on the edge saw it all).
const NEAR_SURFACE: f64 = 1e-5;

/// At most this many open candidate sectors are listed for a leaf node;
/// beyond, its polygons are handled one by one.
const LIST_MAX: usize = 64;

/// `atan2(y, x)` [rad] to within 2e-5 rad: a degree-11 odd polynomial for
/// atan on [0, 1] (Abramowitz & Stegun 4.4.49 form) with octant reduction.
/// Only used to choose candidate sectors, never to decide one.
#[inline]
fn fast_atan2(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let (mx, mn) = if ax > ay { (ax, ay) } else { (ay, ax) };
    if mx == 0.0 {
        return 0.0;
    }
    let t = mn / mx;
    let t2 = t * t;
    let mut r = t
        * (0.999_977_26
            + t2 * (-0.332_623_47
                + t2 * (0.193_543_46
                    + t2 * (-0.116_432_87 + t2 * (0.052_653_32 + t2 * -0.011_721_20)))));
    if ay > ax {
        r = std::f64::consts::FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 {
        -r
    } else {
        r
    }
}

/// The angular range `[a0, a1]` [rad] of a convex set given by points `q`
/// (its hull), or `None` when the hull may contain the centre (span near or
/// above π): then every angle, from radius 0.
fn angular_span(q: &[(f64, f64)]) -> Option<(f64, f64)> {
    let a_ref = fast_atan2(q[0].1, q[0].0);
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for p in &q[1..] {
        let mut d = fast_atan2(p.1, p.0) - a_ref;
        if d > PI {
            d -= TAU;
        } else if d < -PI {
            d += TAU;
        }
        lo = lo.min(d);
        hi = hi.max(d);
    }
    (hi - lo < PI * 0.99).then_some((a_ref + lo, a_ref + hi))
}

/// Squared distance from the origin to segment `a`-`b` in the plane.
#[inline]
fn segment_distance2(a: (f64, f64), b: (f64, f64)) -> f64 {
    let d = (b.0 - a.0, b.1 - a.1);
    let dd = d.0 * d.0 + d.1 * d.1;
    let s = if dd > 0.0 {
        (-(a.0 * d.0 + a.1 * d.1) / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (x, y) = (a.0 + s * d.0, a.1 + s * d.1);
    x * x + y * y
}

/// Whether point `p` lies inside the convex polygon `q`.
#[inline]
fn point_in_convex(q: &[(f64, f64)], ccw: bool, p: (f64, f64)) -> bool {
    let k = q.len();
    (0..k).all(|i| {
        let (a, b) = (q[i], q[(i + 1) % k]);
        let c = (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0);
        if ccw {
            c >= 0.0
        } else {
            c <= 0.0
        }
    })
}

/// Calls `f` with the edge planes `v_i x v_(i+1)` of the convex polygon `v`
/// (seen from the receiver at the origin, in any axes), oriented so that a
/// direction inside it is on the positive side of every one (with the
/// polygon's normal pointing away from the receiver): on the stack for up to
/// 12 vertices, quads without zeroing an array first, more in a vector.
#[inline(always)]
fn with_edge_planes<R>(v: &[DVec3], f: impl FnOnce(&[DVec3]) -> R) -> R {
    let k = v.len();
    let normal = polygon_normal(v);
    let sign = if normal.dot(v[0]) > 0.0 { 1.0 } else { -1.0 };
    let plane = |i: usize| v[i].cross(v[if i + 1 == k { 0 } else { i + 1 }]) * sign;
    match k {
        4 => f(&[plane(0), plane(1), plane(2), plane(3)]),
        0..=12 => {
            let mut planes = [DVec3::ZERO; 12];
            for (i, p) in planes.iter_mut().enumerate().take(k) {
                *p = plane(i);
            }
            f(&planes[..k])
        }
        _ => f(&(0..k).map(plane).collect::<Vec<_>>()),
    }
}

/// Whether the receiver (the origin of `v`'s axes) lies within
/// [`NEAR_SURFACE`] of the polygon's size (the square root of twice the
/// area of [`polygon_normal`]'s triangle) from its plane.
#[inline]
fn near_plane(v: &[DVec3]) -> bool {
    let n = polygon_normal(v);
    let twice_area = n.length();
    n.dot(v[0]).abs() < NEAR_SURFACE * twice_area * twice_area.sqrt()
}

/// Width over length below which a polygon is a sliver (see [`is_thin`]).
const THIN: f64 = 1e-6;

/// Whether polygon `v` is a sliver: twice its area (Newell's sum about its
/// first vertex) at most [`THIN`] times its longest edge squared, so its
/// width is at most about `THIN` of its length (a leaf or a branch face of
/// zero width among them). Rays are the only test it gets (see
/// `cover_face`); from the arcs, the crossings of its two long edges with a
/// ring's circle can come in the wrong order.
fn is_thin(v: &[DVec3]) -> bool {
    let k = v.len();
    let o = v[0];
    let twice_area = (1..k)
        .fold(DVec3::ZERO, |acc, i| {
            acc + (v[i] - o).cross(v[(i + 1) % k] - o)
        })
        .length();
    let longest2 = (0..k)
        .map(|i| (v[(i + 1) % k] - v[i]).length_squared())
        .fold(0.0, f64::max);
    twice_area <= THIN * longest2
}

/// A normal of the convex polygon `v` (length twice the area of a triangle
/// of it): its first triangle's, or, when the first three vertices are
/// collinear (a pentagon with a vertex on an edge, a padded polygon),
/// Newell's over all its vertices (twice the polygon's area).
#[inline(always)]
fn polygon_normal(v: &[DVec3]) -> DVec3 {
    let (a, b) = (v[1] - v[0], v[2] - v[0]);
    let n = a.cross(b);
    if n.length_squared() > 1e-12 * a.length_squared() * b.length_squared() {
        return n;
    }
    let k = v.len();
    (0..k).fold(DVec3::ZERO, |acc, i| acc + v[i].cross(v[(i + 1) % k]))
}

/// Whether direction `d` lies on the positive side of every plane (through
/// the receiver) of `planes`; quads, the usual leaf, without branches.
#[inline]
fn inside(planes: &[DVec3], d: DVec3) -> bool {
    if let [a, b, c, e] = planes {
        (a.dot(d) >= 0.0) & (b.dot(d) >= 0.0) & (c.dot(d) >= 0.0) & (e.dot(d) >= 0.0)
    } else {
        planes.iter().all(|pl| pl.dot(d) >= 0.0)
    }
}

/// The convex hull of `points` (sorted in place) into `out`,
/// counter-clockwise, without collinear points (Andrew's monotone chain).
fn convex_hull(points: &mut [(f64, f64)], out: &mut Vec<(f64, f64)>) {
    out.clear();
    points.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    for &p in points.iter() {
        while out.len() >= 2 && cross(out[out.len() - 2], out[out.len() - 1], p) <= 0.0 {
            out.pop();
        }
        out.push(p);
    }
    let lower = out.len() + 1;
    for &p in points.iter().rev().skip(1) {
        while out.len() >= lower && cross(out[out.len() - 2], out[out.len() - 1], p) <= 0.0 {
            out.pop();
        }
        out.push(p);
    }
    out.pop(); // the first point again
}

/// Whether the ray from the receiver along `d` (`t > 0`) meets the convex
/// solid of `planes` (each face's outward normal `n` and `offset - n . p`
/// for receiver `p`, so the solid is `n . (x - p) <= offset - n . p` for
/// every face): the interval of `t` inside every face's half-space is not
/// empty. A ray meets a closed convex solid exactly where it meets one of
/// the faces that look at the receiver, so this equals testing those faces
/// one by one, up to ties on edges.
#[inline]
fn slab_hit(planes: &[(DVec3, f64)], d: DVec3) -> bool {
    let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
    let mut parallel_out = false;
    for &(n, r) in planes {
        let s = n.dot(d);
        if s > 0.0 {
            hi = hi.min(r / s);
        } else if s < 0.0 {
            lo = lo.max(r / s);
        } else {
            parallel_out |= r < 0.0;
        }
    }
    // A ray from a receiver on the surface that leaves the solid at once
    // (`hi` zero, to rounding) only touches it there.
    !parallel_out && lo <= hi && hi > SLAB_T_MIN
}

/// The least distance [m] a ray must run inside a solid to meet it (see
/// [`slab_hit`]): far below any plant's size, far above rounding.
const SLAB_T_MIN: f64 = 1e-12;

/// Number of occluded sectors in a mask.
pub fn occluded_count(mask: &[u64]) -> usize {
    mask.iter().map(|w| w.count_ones() as usize).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(center: DVec3, half: f64) -> Vec<DVec3> {
        vec![
            center + DVec3::new(-half, -half, 0.0),
            center + DVec3::new(half, -half, 0.0),
            center + DVec3::new(half, half, 0.0),
            center + DVec3::new(-half, half, 0.0),
        ]
    }

    /// A deterministic stream in [0, 1) from `seed` (xorshift64).
    fn xorshift(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The single-precision cone test of [`OpenList::cone_hits`] admits
    /// every entry the double-precision one does (`d >= 0`, `d^2 >= t2`),
    /// on random spheres from 1 mm to 100 m away and on directions placed
    /// exactly on (and a hair inside) a sphere's tangent cone.
    #[test]
    fn single_precision_cone_hits_keep_every_double_precision_hit() {
        let mut rnd = xorshift(0x5eed_c0de);
        let unit = |rnd: &mut dyn FnMut() -> f64| loop {
            let v = DVec3::new(2.0 * rnd() - 1.0, 2.0 * rnd() - 1.0, 2.0 * rnd() - 1.0);
            if v.length_squared() > 1e-6 && v.length_squared() <= 1.0 {
                return v.normalize();
            }
        };
        let (mut exact_hits, mut kept) = (0u64, 0u64);
        for _ in 0..4000 {
            let p = DVec3::new(rnd() * 40.0 - 20.0, rnd() * 40.0 - 20.0, rnd() * 30.0);
            let frame = Frame {
                p,
                t: DVec3::X,
                b: DVec3::Y,
                n: DVec3::Z,
            };
            let mut spheres = LeafSpheres {
                x: [0.0; LEAF],
                y: [0.0; LEAF],
                z: [0.0; LEAF],
                r2: [f64::NEG_INFINITY; LEAF],
            };
            let mut list = OpenList {
                len: LIST_MAX,
                ..Default::default()
            };
            let lanes = 1 + (rnd() * LEAF as f64) as usize;
            for lane in 0..lanes {
                let dist = 1e-3 * 10f64.powf(5.0 * rnd());
                let c = unit(&mut rnd) * dist;
                let q = p + c;
                (spheres.x[lane], spheres.y[lane], spheres.z[lane]) = (q.x, q.y, q.z);
                spheres.r2[lane] = (dist * rnd() * 0.9).powi(2);
            }
            for e in 0..LIST_MAX {
                let lane = e % lanes;
                let c = DVec3::new(spheres.x[lane], spheres.y[lane], spheres.z[lane]) - p;
                let d = if e % 3 == 0 {
                    unit(&mut rnd)
                } else {
                    // On the tangent cone of the lane's sphere: the angle
                    // asin(r / |c|) from its axis, then nudged by one ulp-ish.
                    let axis = c.normalize();
                    let (t, b) = tangent_frame(axis);
                    let sin_a = spheres.r2[lane].sqrt() / c.length();
                    let cos_a = (1.0 - sin_a * sin_a).sqrt();
                    let phi = rnd() * std::f64::consts::TAU;
                    let nudge = if e % 3 == 1 { 0.0 } else { -1e-15 };
                    let s = sin_a + nudge;
                    (axis * cos_a + (t * phi.cos() + b * phi.sin()) * s).normalize()
                };
                (list.x[e], list.y[e], list.z[e]) = (d.x, d.y, d.z);
                (list.xf[e], list.yf[e], list.zf[e]) = (d.x as f32, d.y as f32, d.z as f32);
            }
            let (hits, near) = list.cone_hits(&frame, &spheres);
            for (lane, &lane_hits) in hits.iter().enumerate() {
                let c = DVec3::new(spheres.x[lane], spheres.y[lane], spheres.z[lane]) - p;
                let t2 = c.length_squared() - spheres.r2[lane];
                assert_eq!(near >> lane & 1 == 1, t2 <= 0.0);
                if t2 <= 0.0 {
                    continue;
                }
                for e in 0..LIST_MAX {
                    let d = DVec3::new(list.x[e], list.y[e], list.z[e]).dot(c);
                    if d >= 0.0 && d * d >= t2 {
                        exact_hits += 1;
                        kept += lane_hits >> e & 1;
                    }
                }
            }
        }
        assert!(exact_hits > 100_000, "too few hits to test: {exact_hits}");
        assert_eq!(kept, exact_hits);
    }

    /// Brute force: a ray through each sector centre against each polygon.
    fn brute_mask(layout: &MaskLayout, occ: &Occluders, p: DVec3, n: DVec3) -> Vec<u64> {
        let (t, b) = tangent_frame(n);
        let mut mask = vec![0u64; layout.mask_len()];
        for k in 0..layout.rings {
            for j in 0..layout.sectors {
                let dl = layout.center_direction(k, j);
                let d = t * dl.x + b * dl.y + n * dl.z;
                let hit = (0..occ.len()).any(|i| ray_hits_polygon(p, d, occ.polygon(i)));
                if hit {
                    mask[k * layout.words + j / 64] |= 1 << (j % 64);
                }
            }
        }
        mask
    }

    /// The sectors where a receiver's mask and [`brute_mask`] differ, and
    /// the sectors the rays find occluded.
    fn against_rays(
        scene: &OcclusionScene,
        layout: &MaskLayout,
        occ: &Occluders,
        p: DVec3,
        n: DVec3,
    ) -> (usize, usize) {
        let mut mask = vec![0u64; layout.mask_len()];
        scene.mask_into(layout, p, n, None, &mut mask);
        let want = brute_mask(layout, occ, p, n);
        let differ = mask
            .iter()
            .zip(&want)
            .map(|(a, b)| (a ^ b).count_ones() as usize);
        (differ.sum(), occluded_count(&want))
    }

    /// [`against_rays`] summed over `count` receivers at points drawn by
    /// `point`, each with a random normal, skipping points inside a cone's
    /// bounding cylinder (`axes`: base, unit axis, length, radius).
    #[allow(clippy::too_many_arguments)]
    fn against_rays_outside(
        scene: &OcclusionScene,
        layout: &MaskLayout,
        occ: &Occluders,
        axes: &[(DVec3, DVec3, f64, f64)],
        count: usize,
        rnd: &mut impl FnMut() -> f64,
        point: impl Fn(&mut dyn FnMut() -> f64) -> DVec3,
    ) -> (usize, usize) {
        let (mut differ, mut covered, mut tested) = (0usize, 0usize, 0usize);
        while tested < count {
            let p = point(rnd);
            let inside = axes.iter().any(|&(b, a, l, r)| {
                let t = (p - b).dot(a);
                (-r..=l + r).contains(&t) && (p - b - a * t).length() < 1.5 * r
            });
            if inside {
                continue;
            }
            tested += 1;
            let nrm = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
            let (d, o) = against_rays(scene, layout, occ, p, nrm);
            differ += d;
            covered += o;
        }
        (differ, covered)
    }

    fn ray_hits_polygon(o: DVec3, d: DVec3, poly: &[DVec3]) -> bool {
        // Newell's normal, so a polygon with a repeated vertex counts (a
        // pointed cone's faces); one of zero area never does.
        let k = poly.len();
        let nrm = (0..k).fold(DVec3::ZERO, |acc, i| acc + poly[i].cross(poly[(i + 1) % k]));
        let den = nrm.dot(d);
        // Edge-on (relative to the normal's length, so at any scale).
        if den.abs() <= 1e-15 * nrm.length() {
            return false;
        }
        let s = nrm.dot(poly[0] - o) / den;
        if s <= 0.0 {
            return false;
        }
        let x = o + d * s;
        let signs: Vec<f64> = (0..k)
            .map(|i| (poly[(i + 1) % k] - poly[i]).cross(x - poly[i]).dot(nrm))
            .collect();
        signs.iter().all(|&v| v >= 0.0) || signs.iter().all(|&v| v <= 0.0)
    }

    #[test]
    fn layout_rings_have_equal_form_factor() {
        let l = MaskLayout::new(32, 64).unwrap();
        assert_eq!(l.words, 1);
        for (k, &r) in l.center_radii.iter().enumerate() {
            let f = r * r / (1.0 + r * r);
            assert!((f - (k as f64 + 0.5) / 32.0).abs() < 1e-12);
        }
        assert!(MaskLayout::new(0, 64).is_err());
        assert_eq!(MaskLayout::new(8, 100).unwrap().words, 2);
    }

    #[test]
    fn coaxial_square_count_approaches_analytic_form_factor() {
        // Half-width 1 at unit height: F = 0.5541264 (analytic).
        let layout = MaskLayout::new(256, 256).unwrap();
        let mut occ = Occluders::new();
        occ.push_polygon(&square(DVec3::new(0.0, 0.0, 1.0), 1.0), 0)
            .unwrap();
        let scene = OcclusionScene::new(occ);
        let mut mask = vec![0u64; layout.mask_len()];
        scene.mask_into(&layout, DVec3::ZERO, DVec3::Z, None, &mut mask);
        let f = occluded_count(&mask) as f64 / (256.0 * 256.0);
        assert!((f - 0.5541264).abs() < 2e-3, "F = {f}");
    }

    #[test]
    fn masks_equal_sector_centre_ray_casting() {
        // Random quads around random receivers, several layouts, incl. m > 64.
        let mut rnd = xorshift(0x2545F4914F6CDD1Du64);
        for &(n, m) in &[(8usize, 16usize), (32, 64), (12, 100)] {
            let layout = MaskLayout::new(n, m).unwrap();
            let mut occ = Occluders::new();
            for i in 0..60 {
                let c = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 2.0;
                let u = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize() * 0.15;
                let w =
                    u.cross(DVec3::new(rnd(), rnd(), rnd())).normalize() * (0.05 + 0.15 * rnd());
                occ.push_polygon(&[c - u - w, c + u - w, c + u + w, c - u + w], i)
                    .unwrap();
            }
            let scene = OcclusionScene::new(occ.clone());
            let mut differ = 0usize;
            for _ in 0..20 {
                let p = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 1.5;
                let nrm = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
                differ += against_rays(&scene, &layout, &occ, p, nrm).0;
            }
            // Ties on polygon edges only: essentially never for random input.
            assert!(differ <= 2, "{n}x{m}: {differ} sectors differ");
        }
    }

    #[test]
    fn counted_masks_count_every_receiver_and_equal_the_others() {
        let mut rnd = xorshift(0x9E3779B97F4A7C15u64);
        let layout = MaskLayout::new(16, 32).unwrap();
        let mut occ = Occluders::new();
        for i in 0..200 {
            let c = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 2.0;
            let u = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize() * 0.1;
            let w = u.cross(DVec3::new(rnd(), rnd(), rnd())).normalize() * 0.1;
            occ.push_polygon(&[c - u - w, c + u - w, c + u + w, c - u + w], i)
                .unwrap();
        }
        let scene = OcclusionScene::new(occ);
        let n = 101; // not a multiple of the blocks
        let pts: Vec<DVec3> = (0..n)
            .map(|_| DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 2.0)
            .collect();
        let nrm: Vec<DVec3> = (0..n)
            .map(|_| DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize())
            .collect();
        let skip: Vec<u32> = (0..n as u32).collect();
        let progress = Progress::new();
        progress.done.store(5, Ordering::Relaxed);
        let (counted, _) = scene
            .masks_counted(&layout, &pts, &nrm, &skip, &progress)
            .unwrap();
        assert_eq!(progress.done(), 5 + n);
        let (plain, _) = scene.masks_with_stats(&layout, &pts, &nrm, &skip).unwrap();
        assert_eq!(counted, plain);
        // Stopped before it starts: no receiver done, and the call says so.
        let stopped = Progress::new();
        stopped.stop();
        let r = scene.masks_counted(&layout, &pts, &nrm, &skip, &stopped);
        assert_eq!(r.map(|_| ()), Err(Error::Interrupted));
        assert_eq!(stopped.done(), 0);
    }

    #[test]
    fn bad_cones_are_refused() {
        let mut occ = Occluders::new();
        let (b, z) = (DVec3::ZERO, DVec3::Z);
        for (base, axis, length, r0, r1) in [
            (DVec3::NAN, DVec3::NAN, f64::NAN, f64::NAN, f64::NAN),
            (b, DVec3::ZERO, 1.0, 0.1, 0.1),
            (b, z, -1.0, 0.1, 0.1),
            (b, z, f64::INFINITY, 0.1, 0.1),
            (b, z, 1.0, -0.1, 0.1),
        ] {
            let e = occ.push_cone(base, axis, length, r0, r1, 6, 3).unwrap_err();
            assert!(
                e.to_string().starts_with("cone of owner 3: needs a finite"),
                "{e}"
            );
        }
        let e = occ.push_cone(b, z, 1.0, 0.1, 0.1, 1 << 40, 3).unwrap_err();
        assert!(
            e.to_string().starts_with("cone_segments: must lie in"),
            "{e}"
        );
        assert_eq!(occ.len(), 0);
        // A line (both radii 0) stays allowed: it hides nothing.
        occ.push_cone(b, z, 1.0, 0.0, 0.0, 6, 3).unwrap();
    }

    #[test]
    fn a_skip_list_of_the_wrong_length_is_named() {
        let layout = MaskLayout::new(4, 8).unwrap();
        let scene = OcclusionScene::new(Occluders::new());
        let (p, n) = ([DVec3::ZERO; 2], [DVec3::Z; 2]);
        let e = scene.masks(&layout, &p, &n, &[0; 3]).unwrap_err();
        assert!(e.to_string().starts_with("skip: needs one normal"), "{e}");
        let e = scene.masks(&layout, &p, &n[..1], &[0; 2]).unwrap_err();
        assert!(
            e.to_string().starts_with("normals: needs one normal"),
            "{e}"
        );
    }

    #[test]
    fn masks_past_the_word_limit_are_refused_before_allocating() {
        // 2^20 receivers of 4096 x 4096 sectors are 2^38 words (2 TiB): the
        // allocation failed and aborted the process.
        let layout = MaskLayout::new(4096, 4096).unwrap();
        let scene = OcclusionScene::new(Occluders::new());
        let n = 1 << 20;
        let (pts, nrm, skip) = (vec![DVec3::ZERO; n], vec![DVec3::Z; n], vec![u32::MAX; n]);
        let e = scene.masks(&layout, &pts, &nrm, &skip).unwrap_err();
        assert!(matches!(e, Error::Limit { .. }), "{e}");
        assert!(
            e.to_string().contains("1048576 receivers * 262144 words"),
            "{e}"
        );
        // Within the limit the same layout goes through (one receiver).
        let one = scene
            .masks(&layout, &pts[..1], &nrm[..1], &skip[..1])
            .unwrap();
        assert_eq!(one.len(), layout.mask_len());
    }

    #[test]
    fn polygons_of_any_vertex_count_equal_ray_casting() {
        // Regular k-gons, k = 3 to 16, near and far (the listed path and
        // the windowed one), of random size and tilt around random receivers.
        let mut rnd = xorshift(0x9E3779B97F4A7C15u64);
        let layout = MaskLayout::new(16, 32).unwrap();
        for k in 3..=16usize {
            let mut occ = Occluders::new();
            for i in 0..32 {
                // Half in a far cluster (small cones: listed), half near.
                let c = if i % 2 == 0 {
                    DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 0.6
                        + DVec3::new(0.0, 0.0, 4.0)
                } else {
                    DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 3.0
                };
                let nrm = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
                let (t, b) = tangent_frame(nrm);
                let r = if i % 2 == 0 {
                    0.05 + 0.1 * rnd()
                } else {
                    0.05 + 0.25 * rnd()
                };
                let poly: Vec<DVec3> = (0..k)
                    .map(|j| {
                        let a = std::f64::consts::TAU * j as f64 / k as f64;
                        c + (t * a.cos() + b * a.sin()) * r
                    })
                    .collect();
                occ.push_polygon(&poly, i).unwrap();
            }
            let scene = OcclusionScene::new(occ.clone());
            let (mut differ, mut hit) = (0usize, 0usize);
            for _ in 0..12 {
                let p = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 2.0;
                let nrm = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd()).normalize();
                let (d, o) = against_rays(&scene, &layout, &occ, p, nrm);
                differ += d;
                hit += o;
            }
            assert!(
                hit > 50,
                "{k}-gons: too few occluded sectors ({hit}) to test"
            );
            assert!(differ <= 2, "{k}-gons: {differ} of {hit} sectors differ");
        }
    }

    #[test]
    fn asin_upper_bounds_asin() {
        assert_eq!(asin_upper(0.0), 0.0);
        assert!((asin_upper(1.0) - PI / 2.0).abs() < 1e-15);
        for i in 0..=100_000 {
            let x = i as f64 / 100_000.0;
            let (b, a) = (asin_upper(x), x.asin());
            assert!(b >= a - 1e-15 && b - a < 0.2, "x = {x}: {b} vs asin {a}");
        }
    }

    #[test]
    fn pseudo_index_is_the_sorted_search() {
        let mut rnd = xorshift(0x1234_5678_9ABC_DEF1u64);
        for m in [1usize, 3, 16, 64, 100, 257] {
            let l = MaskLayout::new(4, m).unwrap();
            // Random values, the centres themselves and the range's ends.
            let mut ps: Vec<f64> = (0..2000).map(|_| 4.0 * rnd()).collect();
            ps.extend(l.pseudo.iter().copied());
            ps.extend([0.0, 4.0 - 1e-15]);
            for p in ps {
                assert_eq!(
                    l.pseudo_index(p, false),
                    l.pseudo.partition_point(|&x| x < p)
                );
                assert_eq!(
                    l.pseudo_index(p, true),
                    l.pseudo.partition_point(|&x| x <= p)
                );
            }
        }
    }

    #[test]
    fn batch_masks_land_at_their_receivers() {
        // `masks` works through receivers in space-filling-curve order; each
        // mask must still be written at its receiver's index.
        let mut rnd = xorshift(0x9E3779B97F4A7C15u64);
        let layout = MaskLayout::new(8, 16).unwrap();
        let mut occ = Occluders::new();
        let (mut pts, mut nrm, mut skip) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..200u32 {
            let c = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 2.0;
            let n = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
            let (t, b) = tangent_frame(n);
            let (u, w) = (t * 0.1, b * 0.1);
            occ.push_polygon(&[c - u - w, c + u - w, c + u + w, c - u + w], i)
                .unwrap();
            pts.push(c);
            nrm.push(n);
            skip.push(if i % 7 == 0 { u32::MAX } else { i });
        }
        let scene = OcclusionScene::new(occ);
        let all = scene.masks(&layout, &pts, &nrm, &skip).unwrap();
        let len = layout.mask_len();
        let mut occluded = 0;
        for i in 0..pts.len() {
            let mut one = vec![0u64; len];
            let s = (skip[i] != u32::MAX).then_some(skip[i]);
            scene.mask_into(&layout, pts[i], nrm[i], s, &mut one);
            assert_eq!(&all[i * len..(i + 1) * len], &one[..], "receiver {i}");
            occluded += occluded_count(&one);
        }
        assert!(occluded > 0, "the crown occludes something");
    }

    #[test]
    fn a_receiver_inside_a_branch_sees_nothing() {
        // A branch along z (radius 0.1 m, 1 m long): a receiver on its axis
        // is inside its prism, behind every face, and sees wood everywhere,
        // as rays leaving from inside would; one just outside its wall, or
        // beyond its end, sees the sky except the branch.
        let layout = MaskLayout::new(16, 32).unwrap();
        let mut occ = Occluders::new();
        occ.push_cone(DVec3::ZERO, DVec3::Z, 1.0, 0.1, 0.08, 6, 7)
            .unwrap();
        let scene = OcclusionScene::new(occ);
        let all = 16 * 32;
        for (p, inside) in [
            (DVec3::new(0.0, 0.0, 0.5), true),
            (DVec3::new(0.05, 0.02, 0.9), true),
            (DVec3::new(0.12, 0.0, 0.5), false),
            (DVec3::new(0.0, 0.0, 1.05), false),
        ] {
            for n in [DVec3::Z, DVec3::X, -DVec3::Y] {
                let mut mask = vec![0u64; layout.mask_len()];
                scene.mask_into(&layout, p, n, None, &mut mask);
                let shut = occluded_count(&mask);
                if inside {
                    assert_eq!(shut, all, "{p:?} {n:?}");
                } else {
                    assert!(shut < all, "{p:?} {n:?}: {shut}");
                }
            }
        }
    }

    #[test]
    fn cone_masks_equal_ray_casting_against_all_their_faces() {
        // Branch prisms keep only the faces that look at the receiver; the
        // mask must still equal rays through every sector centre against all
        // faces (front and back) of every prism, for receivers outside them.
        let mut rnd = xorshift(0x9E3779B97F4A7C15u64);
        let layout = MaskLayout::new(32, 64).unwrap();
        let mut occ = Occluders::new();
        let mut axes = Vec::new();
        for i in 0..25 {
            let base = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 2.0;
            let axis = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
            let (len, r0) = (0.3 + 0.7 * rnd(), 0.02 + 0.08 * rnd());
            occ.push_cone(base, axis, len, r0, r0 * rnd(), 6, i)
                .unwrap();
            axes.push((base, axis, len, r0));
        }
        let scene = OcclusionScene::new(occ.clone());
        let (differ, covered) =
            against_rays_outside(&scene, &layout, &occ, &axes, 20, &mut rnd, |r| {
                DVec3::new(r() - 0.5, r() - 0.5, r() - 0.5) * 2.0
            });
        assert!(covered > 200, "the cones must hide something: {covered}");
        assert!(differ <= 4, "{differ} of {covered} sectors differ");
    }

    #[test]
    fn leaves_among_twigs_equal_ray_casting() {
        // A crown-like cloud: small leaves and long thin twigs through it, so
        // that the solids are met on every path (listed with leaves, on their
        // own with few or many candidate sectors, near, and across the
        // receiver's tangent plane), against rays through every sector centre.
        let mut rnd = xorshift(0x7716_5eed);
        let layout = MaskLayout::new(32, 64).unwrap();
        let mut occ = Occluders::new();
        for i in 0..400 {
            let c = DVec3::new(rnd(), rnd(), rnd()) - 0.5;
            let (u, v) =
                tangent_frame(DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize());
            let h = 0.01 + 0.03 * rnd();
            let quad = [
                c - u * h - v * h,
                c + u * h - v * h,
                c + u * h + v * h,
                c - u * h + v * h,
            ];
            occ.push_polygon(&quad, i).unwrap();
        }
        let mut axes = Vec::new();
        for i in 0..30 {
            let base = DVec3::new(rnd(), rnd(), rnd()) - 0.5;
            let axis = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
            let (len, r0) = (0.3 + 0.6 * rnd(), 0.003 + 0.02 * rnd());
            occ.push_cone(
                base - axis * 0.5 * len,
                axis,
                len,
                r0,
                r0 * rnd(),
                6,
                400 + i,
            )
            .unwrap();
            axes.push((base - axis * 0.5 * len, axis, len, r0));
        }
        let scene = OcclusionScene::new(occ.clone());
        let (differ, covered) =
            against_rays_outside(&scene, &layout, &occ, &axes, 40, &mut rnd, |r| {
                DVec3::new(r(), r(), r()) - 0.5
            });
        assert!(covered > 20_000, "the cloud must hide much: {covered}");
        assert!(differ <= 8, "{differ} of {covered} sectors differ");
    }

    #[test]
    fn polygons_touching_a_ring_at_a_vertex_cover_only_what_they_hide() {
        // A triangle whose vertex lies on a ring's circle of sector centres
        // and which lies outside that circle: its two edges cross the circle
        // at that vertex, in either order after rounding; the ring must not
        // be covered whole (it was, before touching crossings cancelled).
        let mut rnd = xorshift(0x0070_c4e5);
        let layout = MaskLayout::new(64, 128).unwrap();
        let (mut differ, mut covered) = (0usize, 0usize);
        for _ in 0..400 {
            let k = (rnd() * 64.0) as usize;
            let c = layout.center_radii[k];
            let a = rnd() * std::f64::consts::TAU;
            let at = |r: f64, a: f64| DVec3::new(r * a.cos(), r * a.sin(), 1.0);
            let tri = [at(c, a), at(1.8 * c, a + 0.15), at(1.8 * c, a - 0.15)];
            let mut occ = Occluders::new();
            occ.push_polygon(&tri, 0).unwrap();
            let scene = OcclusionScene::new(occ.clone());
            let (d, o) = against_rays(&scene, &layout, &occ, DVec3::ZERO, DVec3::Z);
            differ += d;
            covered += o;
        }
        assert!(
            covered > 1000,
            "the triangles must hide something: {covered}"
        );
        assert!(differ <= 4, "{differ} of {covered} sectors differ");
    }

    #[test]
    fn convex_hull_of_points() {
        let mut pts = vec![
            (0.0, 0.0),
            (1.0, 0.0),
            (0.5, 0.5),
            (1.0, 1.0),
            (0.0, 1.0),
            (0.5, 0.0),
            (1.0, 0.0),
        ];
        let mut hull = Vec::new();
        convex_hull(&mut pts, &mut hull);
        assert_eq!(hull, vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
    }

    #[test]
    fn occluder_behind_is_ignored_and_own_leaf_skipped() {
        let layout = MaskLayout::new(16, 32).unwrap();
        let mut occ = Occluders::new();
        occ.push_polygon(&square(DVec3::new(0.0, 0.0, -1.0), 5.0), 0)
            .unwrap();
        occ.push_polygon(&square(DVec3::ZERO, 0.1), 1).unwrap();
        let scene = OcclusionScene::new(occ);
        let mut mask = vec![0u64; layout.mask_len()];
        scene.mask_into(&layout, DVec3::ZERO, DVec3::Z, Some(1), &mut mask);
        assert_eq!(occluded_count(&mask), 0);
    }

    #[test]
    fn straddling_occluder_is_clipped() {
        // A vertical wall through the receiver's tangent plane on the +x side
        // hides exactly the sectors with centre x > 0.5 (their rays hit x = 0.5).
        let layout = MaskLayout::new(16, 32).unwrap();
        let mut occ = Occluders::new();
        occ.push_polygon(
            &[
                DVec3::new(0.5, -1e3, -1.0),
                DVec3::new(0.5, 1e3, -1.0),
                DVec3::new(0.5, 1e3, 1e3),
                DVec3::new(0.5, -1e3, 1e3),
            ],
            0,
        )
        .unwrap();
        let scene = OcclusionScene::new(occ.clone());
        let mut mask = vec![0u64; layout.mask_len()];
        scene.mask_into(&layout, DVec3::ZERO, DVec3::Z, None, &mut mask);
        let want = brute_mask(&layout, &occ, DVec3::ZERO, DVec3::Z);
        assert_eq!(mask, want);
        assert!(occluded_count(&mask) > 0);
    }

    #[test]
    fn masks_are_the_same_at_every_scale() {
        // A leaf tilted across the tangent plane, its lowest corner a few
        // nm above the receiver at the 1e-5 m scale (what a clip height of
        // 1e-9 m cut away) and 1e4 m wide at the 1e4 m one (what projected
        // out to 1e16): scaled by powers of two, every coordinate scales
        // exactly, so the rays through the sector centres meet the same
        // points and the masks must be equal bit for bit, and equal to
        // brute-force rays.
        let layout = MaskLayout::new(16, 32).unwrap();
        let (p0, u, v) = (
            DVec3::new(-0.3, -0.5, 1.4e-4),
            DVec3::new(1.2, 0.1, -0.2),
            DVec3::new(0.1, 1.0, 0.7),
        );
        let quad = [p0, p0 + u, p0 + u + v, p0 + v];
        let mask_at = |s: f64| {
            let mut occ = Occluders::new();
            occ.push_polygon(&quad.map(|v| v * s), 0).unwrap();
            let scene = OcclusionScene::new(occ.clone());
            let mut mask = vec![0u64; layout.mask_len()];
            scene.mask_into(&layout, DVec3::ZERO, DVec3::Z, None, &mut mask);
            assert_eq!(
                mask,
                brute_mask(&layout, &occ, DVec3::ZERO, DVec3::Z),
                "scale {s}"
            );
            mask
        };
        let want = mask_at(1.0);
        assert!(occluded_count(&want) > 16 * 32 / 4);
        for k in [-30, -17, -10, 10, 13, 30] {
            assert_eq!(mask_at(2f64.powi(k)), want, "scale 2^{k}");
        }
    }

    #[test]
    fn cone_occludes_like_its_prism() {
        let layout = MaskLayout::new(16, 32).unwrap();
        let mut occ = Occluders::new();
        occ.push_cone(DVec3::new(-1.0, 0.0, 1.0), DVec3::X, 2.0, 0.3, 0.1, 8, 0)
            .unwrap();
        let scene = OcclusionScene::new(occ.clone());
        let mut mask = vec![0u64; layout.mask_len()];
        scene.mask_into(&layout, DVec3::ZERO, DVec3::Z, None, &mut mask);
        assert_eq!(mask, brute_mask(&layout, &occ, DVec3::ZERO, DVec3::Z));
        assert!(occluded_count(&mask) > 0);
    }

    #[test]
    fn needles_slivers_and_pointed_cones_hide_only_what_they_cover() {
        // A branch of zero radius (a line), a needle 1e-9 m thick, a cone
        // whose base radius is 0 (its lateral faces are triangles with a
        // repeated vertex), a leaf 1e-10 m wide and one of zero area, each
        // alone, seen from points around it (most inside its bounding
        // sphere), against rays through every sector centre. A line hid up
        // to 1856 of 2048 sectors (the arcs of a sliver's projection, whose
        // two long edges' crossings with a ring's circle can come in the
        // wrong order), and the pointed cone's triangles were pushed as
        // two-sided polygons, leaving a solid of one face (its top cap).
        let layout = MaskLayout::new(32, 64).unwrap();
        type Build = fn(&mut Occluders);
        let cases: [(&str, Build); 6] = [
            ("line branch", |o| {
                o.push_cone(DVec3::ZERO, DVec3::Z, 1.0, 0.0, 0.0, 6, 0)
                    .unwrap()
            }),
            ("needle branch", |o| {
                o.push_cone(DVec3::ZERO, DVec3::Z, 1.0, 1e-9, 1e-9, 6, 0)
                    .unwrap()
            }),
            ("pointed branch", |o| {
                o.push_cone(DVec3::ZERO, DVec3::Z, 1.0, 0.0, 0.05, 6, 0)
                    .unwrap()
            }),
            ("tipped branch", |o| {
                o.push_cone(DVec3::ZERO, DVec3::Z, 1.0, 0.05, 0.0, 6, 0)
                    .unwrap()
            }),
            ("sliver leaf", |o| {
                let (a, b, x) = (DVec3::ZERO, DVec3::Z, DVec3::X * 1e-10);
                o.push_polygon(&[a, b, b + x, a + x], 0).unwrap()
            }),
            ("zero-area leaf", |o| {
                let (a, b) = (DVec3::ZERO, DVec3::Z);
                o.push_polygon(&[a, a, b, b], 0).unwrap()
            }),
        ];
        let mut rnd = xorshift(0x5EED_511C);
        let mut wrong = Vec::new();
        for (name, build) in cases {
            let mut occ = Occluders::new();
            build(&mut occ);
            let scene = OcclusionScene::new(occ.clone());
            let (mut differ, mut covered) = (0usize, 0usize);
            for _ in 0..60 {
                let p = DVec3::new(0.3 * (rnd() - 0.5), 0.3 * (rnd() - 0.5), 1.2 * rnd() - 0.1);
                if (p.x * p.x + p.y * p.y).sqrt() < 0.07 {
                    continue; // in or by the pointed cones: not this test's case
                }
                let n = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
                let (t, bt) = tangent_frame(n);
                let mut mask = vec![0u64; layout.mask_len()];
                scene.mask_into(&layout, p, n, None, &mut mask);
                for k in 0..layout.rings {
                    for j in 0..layout.sectors {
                        let dl = layout.center_direction(k, j);
                        let d = t * dl.x + bt * dl.y + n * dl.z;
                        let want = (0..occ.len()).any(|i| ray_hits_polygon(p, d, occ.polygon(i)));
                        let got = mask[k * layout.words + j / 64] >> (j % 64) & 1 == 1;
                        differ += (want != got) as usize;
                        covered += want as usize;
                    }
                }
            }
            if differ > 2 {
                wrong.push(format!(
                    "{name}: {differ} sectors differ ({covered} hidden by rays)"
                ));
            }
        }
        assert!(wrong.is_empty(), "{}", wrong.join("; "));
        // A receiver on a branch of zero radius (at its base, on its axis)
        // sees all the sky: the line hides nothing.
        let mut occ = Occluders::new();
        occ.push_cone(DVec3::ZERO, DVec3::Z, 1.0, 0.0, 0.0, 6, 0)
            .unwrap();
        let scene = OcclusionScene::new(occ);
        for p in [DVec3::ZERO, DVec3::Z * 0.5] {
            let mut mask = vec![0u64; layout.mask_len()];
            let n = DVec3::new(0.3, 0.2, 0.9).normalize();
            scene.mask_into(&layout, p, n, None, &mut mask);
            assert_eq!(occluded_count(&mask), 0, "on the line at {p}");
        }
    }
}
