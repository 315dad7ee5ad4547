//! Shadows of the direct sun by parallel projection: the same answers as
//! [`RayScene::sun_visibility`](crate::raycast::RayScene::sun_visibility),
//! without a BVH.
//!
//! Every shadow ray of one hour has the same direction `s`, so which
//! primitives a ray can meet depends only on where its origin falls on the
//! plane perpendicular to `s`. For each hour, [`SunShadows`] projects every
//! occluder (a polygon's fan triangles together, each cone alone) onto that
//! plane (coordinates along `tangent_frame(s)`), bins the projections' boxes
//! into a uniform grid (square cells the mean box side), and
//! tests a ray only against the occluders of its origin's cell, with the ray
//! caster's own exact tests: [`Triangle::intersect`] (Möller and Trumbore,
//! split at [`Triangle::prepare`], its direction-only part, computed once
//! per triangle and hour) and [`TruncatedCone::intersect`]; a hit needs
//! `0 < t < inf`, and the receiver's own primitives are skipped. The grid only
//! chooses candidates: it is conservative (each box is padded by a bound on
//! the rounding of those tests, below), so every ray's answer equals the ray
//! caster's, whose BVH is conservative in the same way.
//!
//! Padding: a triangle's test solves for `(u, v, t)` with denominator `det =
//! e1 · (s × e2)`; rounding moves the point it decides on by about `ε S / r`,
//! with `S` the scene's size and `r = |det| / (|e1| |e2|)` (the sine of the
//! angle between `s` and the triangle's plane times that of its corner). The
//! box is padded by `1e-12 S / r`, a hundred times that. Triangles the test
//! can never hit (`|det|` at or below its own parallel threshold) are left
//! out; the few nearly edge-on ones (`r < 1e-9`) are tested by every ray.
//! A cone's projection is the convex hull of its two end discs' ellipses,
//! whose boxes are exact; it is padded by `1e-6 S`. Boxes are stored in f32,
//! rounded outwards.
//!
//! Cost per hour: O(P) to project, sort by depth (radix) and bin the P
//! occluders, then per ray the occluders of one cell, furthest towards the sun
//! first: the scan stops at the first one wholly behind the ray's origin, and
//! most are rejected by their box before the exact test. Rays run in the
//! order of their cells (neighbours share candidates and usually their
//! blocker, which is tried first). Hours run in parallel, and each hour's
//! rays in parallel chunks.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::geometry::{tangent_frame, DVec3};
use crate::raycast::{
    unit, Primitive, PrimitiveKey, SceneBuilder, Shape, Triangle, TruncatedCone, RECEIVER_OFFSET,
};

/// Relative size `r` (see the module notes) below which a triangle is tested
/// by every ray of the hour instead of being binned.
const GRAZING: f64 = 1e-9;
/// Mean side of the occluders' boxes, in grid cells.
const BOX_SIDE_IN_CELLS: f64 = 1.0;
/// Cells allowed per occluder (and at most `MAX_CELLS`).
const MAX_CELLS_PER_OCCLUDER: usize = 16;
const MAX_CELLS: usize = 1 << 24;
/// Cells along either side of the grid at most.
const MAX_SIDE_CELLS: usize = 1 << 15;
/// Cell entries allowed per binned occluder before the grid is coarsened.
const MAX_ENTRIES_PER_OCCLUDER: usize = 64;

/// The occluders of a scene (leaf triangles, branch cones), ready to cast
/// every hour's shadows by parallel projection.
pub struct SunShadows {
    prims: Vec<Primitive>,
    /// Occluders: runs of consecutive primitives of one object (a polygon's
    /// fan triangles; each cone alone), binned and tested together.
    occluders: Vec<(u32, u32)>,
    /// Per primitive: a triangle's [`Triangle::edge_lengths`] (0 for a cone).
    edges: Vec<f64>,
    /// Largest absolute coordinate of any primitive [m].
    max_abs: f64,
}

/// A padded box on the projection plane and the furthest depth along `s` [m].
#[derive(Debug, Clone, Copy)]
struct Footprint {
    lo: [f64; 2],
    hi: [f64; 2],
    depth_max: f64,
}

impl Footprint {
    const EMPTY: Footprint = Footprint {
        lo: [f64::INFINITY; 2],
        hi: [f64::NEG_INFINITY; 2],
        depth_max: f64::NEG_INFINITY,
    };

    fn union(&mut self, o: &Footprint) {
        for k in 0..2 {
            self.lo[k] = self.lo[k].min(o.lo[k]);
            self.hi[k] = self.hi[k].max(o.hi[k]);
        }
        self.depth_max = self.depth_max.max(o.depth_max);
    }

    fn padded(mut self, pad: f64) -> Footprint {
        for k in 0..2 {
            self.lo[k] -= pad;
            self.hi[k] += pad;
        }
        self.depth_max += pad;
        self
    }
}

/// One cell entry: an occluder's footprint in f32, rounded outwards, so it
/// contains the f64 one.
#[derive(Debug, Clone, Copy)]
struct Entry {
    lo: [f32; 2],
    hi: [f32; 2],
    depth_max: f32,
    occluder: u32,
}

/// The largest f32 below the finite `f` (`f32::next_down`, stable only since 1.86).
fn step_down(f: f32) -> f32 {
    let b = f.to_bits();
    if f == 0.0 {
        -f32::from_bits(1)
    } else if f > 0.0 {
        f32::from_bits(b - 1)
    } else {
        f32::from_bits(b + 1)
    }
}

fn down(v: f64) -> f32 {
    let f = v as f32;
    if f64::from(f) > v {
        step_down(f)
    } else {
        f
    }
}

/// The indices of `keys` in ascending order of key (stable LSD radix sort,
/// three passes of 11 bits).
fn radix_order(keys: &[u32]) -> Vec<u32> {
    let mut order: Vec<u32> = (0..keys.len() as u32).collect();
    let mut next = vec![0u32; keys.len()];
    for shift in [0, 11, 22] {
        let mut start = [0u32; 2049];
        for &i in &order {
            start[((keys[i as usize] >> shift) & 2047) as usize + 1] += 1;
        }
        for b in 0..2048 {
            start[b + 1] += start[b];
        }
        for &i in &order {
            let b = ((keys[i as usize] >> shift) & 2047) as usize;
            next[start[b] as usize] = i;
            start[b] += 1;
        }
        std::mem::swap(&mut order, &mut next);
    }
    order
}

/// An integer key with the order of the finite f32 `v`.
fn depth_key(v: f32) -> u32 {
    let b = v.to_bits();
    if b >> 31 == 1 {
        !b
    } else {
        b | (1 << 31)
    }
}

fn up(v: f64) -> f32 {
    let f = v as f32;
    if f64::from(f) < v {
        -step_down(-f)
    } else {
        f
    }
}

/// One hour's projection: the frame, the grid and the candidates per cell.
struct HourGrid {
    s: DVec3,
    e1: DVec3,
    e2: DVec3,
    origin: [f64; 2],
    inv_cell: f64,
    nx: usize,
    ny: usize,
    /// `cell_start[c]..cell_start[c + 1]` indexes `entries` for cell `c`.
    cell_start: Vec<u32>,
    /// Each cell's occluders, furthest towards the sun first.
    entries: Vec<Entry>,
    /// Primitives every ray tests (nearly edge-on triangles).
    everywhere: Vec<u32>,
    /// Per primitive: [`Triangle::prepare`] for `s` (`inv = 0`: never hit).
    prep: Vec<(DVec3, f64)>,
}

fn disc_half_extent(axis: DVec3, r: f64, e: DVec3) -> f64 {
    // A disc of radius r, normal `axis`, spans r √(1 - (axis · e)²) along e.
    r * (1.0 - axis.dot(e).powi(2)).max(0.0).sqrt()
}

/// The exact box of a cone's projection (the hull of its end discs).
fn cone_footprint(c: &TruncatedCone, s: DVec3, e: [DVec3; 2]) -> Footprint {
    let top = c.base + c.axis * c.length;
    let mut f = Footprint::EMPTY;
    for (centre, r) in [(c.base, c.base_radius), (top, c.top_radius)] {
        let mut d = Footprint::EMPTY;
        for (k, &ek) in e.iter().enumerate() {
            let m = centre.dot(ek);
            let h = disc_half_extent(c.axis, r, ek);
            d.lo[k] = m - h;
            d.hi[k] = m + h;
        }
        d.depth_max = centre.dot(s) + disc_half_extent(c.axis, r, s);
        f.union(&d);
    }
    f
}

/// What a triangle is this hour.
enum TriangleRole {
    /// Binned with this padded footprint.
    Binned(Footprint),
    /// Nearly edge-on: tested by every ray.
    Everywhere,
}

fn triangle_role(
    t: &Triangle,
    edges: f64,
    p: DVec3,
    s: DVec3,
    e: [DVec3; 2],
    size: f64,
) -> TriangleRole {
    let r = t.e1.dot(p).abs() / edges;
    if r < GRAZING {
        return TriangleRole::Everywhere;
    }
    let mut f = Footprint::EMPTY;
    for v in [t.v0, t.v0 + t.e1, t.v0 + t.e2] {
        let m = [v.dot(e[0]), v.dot(e[1])];
        f.union(&Footprint {
            lo: m,
            hi: m,
            depth_max: v.dot(s),
        });
    }
    TriangleRole::Binned(f.padded(1e-12 * size / r))
}

impl HourGrid {
    fn build(
        prims: &[Primitive],
        occluders: &[(u32, u32)],
        edges: &[f64],
        s: DVec3,
        size: f64,
    ) -> HourGrid {
        let (e1, e2) = tangent_frame(s);
        let e = [e1, e2];
        // Footprints of the occluders (union of their primitives').
        let mut everywhere = Vec::new();
        // Each triangle's direction-only part of the exact test, once per hour;
        // `inv = 0` marks one the test can never hit (parallel to `s`).
        let mut prep = vec![(DVec3::ZERO, 0.0); prims.len()];
        let mut foot: Vec<(Footprint, u32)> = Vec::with_capacity(occluders.len());
        for (o, &(first, end)) in occluders.iter().enumerate() {
            let mut f = Footprint::EMPTY;
            let mut binned = false;
            for i in first..end {
                match prims[i as usize].shape {
                    Shape::Triangle(t) => {
                        let edges = edges[i as usize];
                        let Some((p, inv)) = t.prepare_with(s, edges) else {
                            continue;
                        };
                        prep[i as usize] = (p, inv);
                        match triangle_role(&t, edges, p, s, e, size) {
                            TriangleRole::Everywhere => everywhere.push(i),
                            TriangleRole::Binned(g) => {
                                f.union(&g);
                                binned = true;
                            }
                        }
                    }
                    Shape::Cone(c) => {
                        f.union(&cone_footprint(&c, s, e).padded(1e-6 * size));
                        binned = true;
                    }
                }
            }
            if binned {
                foot.push((f, o as u32));
            }
        }
        let mut grid = HourGrid {
            s,
            e1,
            e2,
            origin: [0.0; 2],
            inv_cell: 0.0,
            nx: 0,
            ny: 0,
            cell_start: vec![0],
            entries: Vec::new(),
            everywhere,
            prep,
        };
        if foot.is_empty() {
            return grid;
        }
        // Furthest towards the sun first: the stable fill below keeps this
        // order in every cell, so a ray stops at the first occluder behind it.
        let keys: Vec<u32> = foot.iter().map(|f| !depth_key(up(f.0.depth_max))).collect();
        let foot: Vec<(Footprint, u32)> = radix_order(&keys)
            .iter()
            .map(|&i| foot[i as usize])
            .collect();
        let mut all = Footprint::EMPTY;
        let mut side = 0.0;
        for (f, _) in &foot {
            all.union(f);
            side += ((f.hi[0] - f.lo[0]) * (f.hi[1] - f.lo[1])).sqrt();
        }
        grid.origin = all.lo;
        // Square cells a fraction of the mean box side; coarser while the grid
        // or its entries (an occluder counts once per cell its box touches)
        // exceed their bounds.
        let n = foot.len();
        let w = (all.hi[0] - all.lo[0]).max(1e-300);
        let h = (all.hi[1] - all.lo[1]).max(1e-300);
        let max_cells = (MAX_CELLS_PER_OCCLUDER * n).min(MAX_CELLS) as f64;
        let mut cell = (side / n as f64 / BOX_SIDE_IN_CELLS)
            .max((w * h / max_cells).sqrt())
            .max(w.max(h) / MAX_SIDE_CELLS as f64)
            .max(1e-300);
        let limit = MAX_ENTRIES_PER_OCCLUDER * n + (1 << 16);
        let mut ranges;
        loop {
            grid.nx = ((w / cell).ceil() as usize).clamp(1, MAX_SIDE_CELLS);
            grid.ny = ((h / cell).ceil() as usize).clamp(1, MAX_SIDE_CELLS);
            grid.inv_cell = 1.0 / cell;
            ranges = foot
                .iter()
                .map(|(f, _)| grid.cell_range(f))
                .collect::<Vec<_>>();
            let total: usize = ranges
                .iter()
                .map(|((x0, y0), (x1, y1))| (x1 - x0 + 1) * (y1 - y0 + 1))
                .sum();
            if total <= limit || (grid.nx == 1 && grid.ny == 1) {
                break;
            }
            cell *= 2.0;
        }
        // Counting sort of the (cell, occluder) pairs, stable.
        let cells = grid.nx * grid.ny;
        let mut start = vec![0u32; cells + 1];
        for &((x0, y0), (x1, y1)) in &ranges {
            for y in y0..=y1 {
                for c in &mut start[y * grid.nx + x0 + 1..=y * grid.nx + x1 + 1] {
                    *c += 1;
                }
            }
        }
        for c in 0..cells {
            start[c + 1] += start[c];
        }
        let mut next = start.clone();
        let blank = Entry {
            lo: [0.0; 2],
            hi: [0.0; 2],
            depth_max: 0.0,
            occluder: 0,
        };
        let mut entries = vec![blank; start[cells] as usize];
        for ((f, o), &((x0, y0), (x1, y1))) in foot.iter().zip(&ranges) {
            let entry = Entry {
                lo: [down(f.lo[0]), down(f.lo[1])],
                hi: [up(f.hi[0]), up(f.hi[1])],
                depth_max: up(f.depth_max),
                occluder: *o,
            };
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let c = y * grid.nx + x;
                    entries[next[c] as usize] = entry;
                    next[c] += 1;
                }
            }
        }
        grid.cell_start = start;
        grid.entries = entries;
        grid
    }

    /// The cell of projected coordinate `v` along axis `k`, clamped to the grid.
    /// Monotone in `v`, so a point inside a box falls in one of the box's cells.
    #[inline]
    fn cell_of(&self, v: f64, k: usize) -> usize {
        let n = if k == 0 { self.nx } else { self.ny };
        // Truncation is the floor for c > 0 (and saturates); both monotone.
        let c = (v - self.origin[k]) * self.inv_cell;
        if c > 0.0 {
            (c as usize).min(n - 1)
        } else {
            0
        }
    }

    /// The cell holding projected point `(x, y)`.
    #[inline]
    fn cell(&self, x: f64, y: f64) -> usize {
        self.cell_of(y, 1) * self.nx + self.cell_of(x, 0)
    }

    fn cell_range(&self, f: &Footprint) -> ((usize, usize), (usize, usize)) {
        (
            (self.cell_of(f.lo[0], 0), self.cell_of(f.lo[1], 1)),
            (self.cell_of(f.hi[0], 0), self.cell_of(f.hi[1], 1)),
        )
    }

    /// Whether the ray from `o` towards the sun escapes every primitive; if
    /// not, the occluder that stops it (`u32::MAX` for an "everywhere"
    /// primitive). `first` is tried before the grid (the last occluder that
    /// stopped a neighbouring ray).
    #[inline]
    fn blocker(
        &self,
        prims: &[Primitive],
        occluders: &[(u32, u32)],
        o: DVec3,
        ignore: Option<PrimitiveKey>,
        first: Option<u32>,
    ) -> Option<u32> {
        // The exact test of primitive i: Triangle::intersect (split at its
        // direction-only part) or TruncatedCone::intersect, 0 < t < inf.
        let hit = |i: u32| match prims[i as usize].shape {
            Shape::Triangle(t) => {
                let (p, inv) = self.prep[i as usize];
                inv != 0.0
                    && t.intersect_prepared(o, self.s, p, inv, 0.0, f64::INFINITY)
                        .is_some()
            }
            Shape::Cone(c) => c.intersect(o, self.s, 0.0, f64::INFINITY).is_some(),
        };
        // An occluder's primitives share one key: the ray's own are skipped.
        let stops = |occ: u32| {
            let (a, b) = occluders[occ as usize];
            ignore != Some(prims[a as usize].key) && (a..b).any(hit)
        };
        if let Some(occ) = first {
            if stops(occ) {
                return Some(occ);
            }
        }
        if self
            .everywhere
            .iter()
            .any(|&i| ignore != Some(prims[i as usize].key) && hit(i))
        {
            return Some(u32::MAX);
        }
        if self.nx == 0 {
            return None;
        }
        let (x, y, z) = (o.dot(self.e1), o.dot(self.e2), o.dot(self.s));
        let c = self.cell(x, y);
        let list = &self.entries[self.cell_start[c] as usize..self.cell_start[c + 1] as usize];
        for en in list {
            // The rest lie wholly behind the origin: no hit with t > 0.
            if f64::from(en.depth_max) <= z {
                break;
            }
            if x >= f64::from(en.lo[0])
                && x <= f64::from(en.hi[0])
                && y >= f64::from(en.lo[1])
                && y <= f64::from(en.hi[1])
                && stops(en.occluder)
            {
                return Some(en.occluder);
            }
        }
        None
    }
}

impl SunShadows {
    /// The occluders added to `builder` (its triangles and cones, checked as
    /// for a [`RayScene`]).
    pub fn new(builder: SceneBuilder) -> SunShadows {
        let prims = builder.into_primitives();
        let max_abs = prims.iter().fold(0.0_f64, |m, p| {
            let (lo, hi) = p.bounds();
            m.max(lo.abs().max(hi.abs()).max_element())
        });
        let mut occluders: Vec<(u32, u32)> = Vec::new();
        for (i, p) in prims.iter().enumerate() {
            let i = i as u32;
            match occluders.last_mut() {
                Some((a, b))
                    if *b == i
                        && matches!(p.shape, Shape::Triangle(_))
                        && matches!(prims[*a as usize].shape, Shape::Triangle(_))
                        && prims[*a as usize].key == p.key =>
                {
                    *b = i + 1
                }
                _ => occluders.push((i, i + 1)),
            }
        }
        let edges = prims
            .iter()
            .map(|p| match p.shape {
                Shape::Triangle(t) => t.edge_lengths(),
                Shape::Cone(_) => 0.0,
            })
            .collect();
        SunShadows {
            prims,
            occluders,
            edges,
            max_abs,
        }
    }

    /// Number of primitives (a quad leaf counts as two triangles).
    pub fn len(&self) -> usize {
        self.prims.len()
    }

    pub fn is_empty(&self) -> bool {
        self.prims.is_empty()
    }

    /// Sunlit fraction of each group of receivers for each sun.
    ///
    /// `points` [m] are `G × group` receivers, group-major (a leaf's sample
    /// points together); `normals` one per point or empty; `ignore` one key
    /// per point (the object its ray skips) or empty; `suns` the H directions
    /// towards the sun (normalised here); `cast` is `G × H` (group-major):
    /// whether group `g` is tested for hour `h`. Returns `G × H` fractions
    /// (group-major): the share of the group's rays that reach the sun, 0
    /// where not cast. Each ray is exactly [`RayScene::sun_visibility`]'s:
    /// from the point moved [`RECEIVER_OFFSET`] along the unit normal on the
    /// sun's side, to infinity.
    pub fn sunlit_fraction(
        &self,
        points: &[DVec3],
        normals: &[DVec3],
        ignore: &[Option<PrimitiveKey>],
        group: usize,
        suns: &[DVec3],
        cast: &[bool],
    ) -> Result<Vec<f64>> {
        if group == 0 {
            return Err(Error::parameter("group", "must be >= 1, got 0"));
        }
        let n = points.len();
        if n % group != 0 {
            return Err(Error::parameter(
                "points",
                format!("must be a whole number of groups of {group}, got {n}"),
            ));
        }
        if n > u32::MAX as usize {
            return Err(Error::Limit {
                message: format!("sun shadows take at most 2^32 - 1 points, got {n}"),
            });
        }
        let g = n / group;
        let h = suns.len();
        for (name, got) in [("normals", normals.len()), ("ignore_id", ignore.len())] {
            if got != 0 && got != n {
                return Err(Error::parameter(
                    name,
                    format!("must have {n} entries (one per point) or none, got {got}"),
                ));
            }
        }
        if cast.len() != g * h {
            return Err(Error::parameter(
                "cast",
                format!("must have G x H = {g} x {h} entries, got {}", cast.len()),
            ));
        }
        let suns: Vec<DVec3> = suns
            .iter()
            .enumerate()
            .map(|(i, &s)| unit("suns", i, s))
            .collect::<Result<_>>()?;
        let normals: Vec<DVec3> = normals
            .iter()
            .enumerate()
            .map(|(i, &d)| unit("normals", i, d))
            .collect::<Result<_>>()?;
        let mut max_abs = self.max_abs;
        for (i, p) in points.iter().enumerate() {
            if !p.is_finite() {
                return Err(Error::parameter(
                    "points",
                    format!("entry {i} has a non-finite coordinate {p}"),
                ));
            }
            max_abs = max_abs.max(p.abs().max_element());
        }
        let size = max_abs + 1.0;
        let columns: Vec<Vec<f64>> = (0..h)
            .into_par_iter()
            .map(|hour| {
                let mut col = vec![0.0; g];
                if (0..g).all(|i| !cast[i * h + hour]) {
                    return col;
                }
                let s = suns[hour];
                let grid = HourGrid::build(&self.prims, &self.occluders, &self.edges, s, size);
                // This hour's rays, from the points moved along the normal on
                // the sun's side, in the order of their grid cells (neighbours
                // share candidates: fewer cache misses, and the last blocker is
                // the best guess for the next ray).
                let rays: Vec<u32> = (0..g)
                    .filter(|&i| cast[i * h + hour])
                    .flat_map(|i| (i * group) as u32..((i + 1) * group) as u32)
                    .collect();
                let origin = |k: usize| match normals.get(k) {
                    Some(&nrm) => points[k] + nrm * RECEIVER_OFFSET.copysign(nrm.dot(s)),
                    None => points[k],
                };
                let order = if grid.nx == 0 {
                    rays
                } else {
                    let cell_of = |k: u32| {
                        let o = origin(k as usize);
                        grid.cell(o.dot(grid.e1), o.dot(grid.e2)) as u32
                    };
                    let cells: Vec<u32> = rays.iter().map(|&k| cell_of(k)).collect();
                    let mut start = vec![0u32; grid.nx * grid.ny + 1];
                    for &c in &cells {
                        start[c as usize + 1] += 1;
                    }
                    for c in 1..start.len() {
                        start[c] += start[c - 1];
                    }
                    let mut order = vec![0u32; rays.len()];
                    for (&k, &c) in rays.iter().zip(&cells) {
                        order[start[c as usize] as usize] = k;
                        start[c as usize] += 1;
                    }
                    order
                };
                let lit: Vec<Vec<bool>> = order
                    .par_chunks(1024)
                    .map(|chunk| {
                        let mut last = None;
                        chunk
                            .iter()
                            .map(|&k| {
                                let k = k as usize;
                                let ig = ignore.get(k).copied().flatten();
                                match grid.blocker(
                                    &self.prims,
                                    &self.occluders,
                                    origin(k),
                                    ig,
                                    last,
                                ) {
                                    None => true,
                                    Some(occ) => {
                                        if occ != u32::MAX {
                                            last = Some(occ);
                                        }
                                        false
                                    }
                                }
                            })
                            .collect()
                    })
                    .collect();
                let mut count = vec![0u32; g];
                for (&k, v) in order.iter().zip(lit.iter().flatten()) {
                    count[k as usize / group] += u32::from(*v);
                }
                for (i, f) in col.iter_mut().enumerate() {
                    if cast[i * h + hour] {
                        *f = count[i] as f64 / group as f64;
                    }
                }
                col
            })
            .collect();
        let mut out = vec![0.0; g * h];
        for (hour, col) in columns.iter().enumerate() {
            for (i, &f) in col.iter().enumerate() {
                out[i * h + hour] = f;
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests;
