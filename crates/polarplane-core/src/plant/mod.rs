//! Plants: random L-systems, their 3D turtle interpretation, clusters of
//! leaves and levels of detail (paper §4; Prusinkiewicz & Lindenmayer, "The
//! Algorithmic Beauty of Plants", 1990, "ABOP").
//!
//! - [`grammar`]: the `.lsys` text format (parser, expressions).
//! - [`derive`]: the stochastic parametric derivation, seeded and deterministic.
//! - [`turtle`]: the 3D turtle that turns a module string into branches and leaves.
//! - [`lod`]: clusters of leaves and coarser levels of detail.
//!
//! A [`Plant`] holds what the paper stores (§4): for each branch an
//! identifier, a truncated cone (length, base and top radius), the transform
//! placing it in the tree and whether it bears leaves; for each leaf its
//! polygon, position, normal and area, its branch and its cluster.

pub mod derive;
pub mod grammar;
pub mod lod;
pub mod state;
pub mod turtle;

use crate::error::{Error, Result};
use crate::geometry::{DMat3, DMat4, DVec3};

pub use grammar::Grammar;

/// One branch segment: a truncated cone along its local +z axis, from z = 0
/// (base) to z = `length` (top), placed in the tree by `transform`.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// The identifier (unique within the plant; kept across levels of detail).
    pub id: usize,
    /// The branch it grows from, if any (by id).
    pub parent: Option<usize>,
    /// [m]
    pub length: f64,
    /// [m]
    pub base_radius: f64,
    /// [m]
    pub top_radius: f64,
    /// Local to world: columns are the turtle's left L, up U, heading H and
    /// the base point, so local +z is the branch axis.
    pub transform: DMat4,
    pub bears_leaves: bool,
    /// Which plant of a [`Plant::combine`]d group the branch belongs to (0
    /// for a plant on its own).
    pub tree: usize,
}

/// One leaf: a planar polygon whose normal follows its vertex order
/// (counter-clockwise seen from the front).
#[derive(Debug, Clone, PartialEq)]
pub struct Leaf {
    /// Area-weighted centroid [m].
    pub center: DVec3,
    /// Unit normal of the front face.
    pub normal: DVec3,
    /// [m^2]
    pub area: f64,
    /// The branch (id) bearing the leaf, if known.
    pub branch: Option<usize>,
    /// Index into the plant's clusters.
    pub cluster: usize,
    /// Which plant of a [`Plant::combine`]d group the leaf belongs to (0 for
    /// a plant on its own).
    pub tree: usize,
}

/// Branches and leaves; all leaves have the same number of vertices.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    pub branches: Vec<Branch>,
    pub leaves: Vec<Leaf>,
    /// Vertices per leaf (4 for the turtle's quads).
    pub vertices_per_leaf: usize,
    /// Leaf i's vertices are `leaf_vertices[i * k..(i + 1) * k]`.
    pub leaf_vertices: Vec<DVec3>,
    /// The trees the plant holds when its last ones have no leaves and no
    /// branches (a level of detail of a block), else 0: as many as its
    /// leaves' and branches' tree indices say ([`Plant::keep_trees`]).
    pub tree_count: usize,
}

/// A cluster of leaves (the paper stores a bounding box for each).
#[derive(Debug, Clone, PartialEq)]
pub struct Cluster {
    /// The branch whose leaves these are, if the plant has branches.
    pub branch: Option<usize>,
    /// Number of leaves.
    pub leaves: usize,
    /// Axis-aligned bounding box of the leaves' vertices [m].
    pub min: DVec3,
    pub max: DVec3,
}

/// Area vector (Newell's method; half the sum of cross products), area-weighted
/// centroid of a polygon (fan from vertex 0).
///
/// The edges from vertex 0 are first multiplied by the power of two `s` that
/// brings their largest coordinate into [1, 2), and the area divided by `s`
/// twice at the end: exact, so where nothing underflowed or overflowed the
/// result is the unscaled sum's bit for bit, and a polygon of any size gets
/// its area while it is representable (a 1e100 m triangle's cross products
/// squared overflowed, a 1e-100 m one's underflowed to "zero area").
pub fn polygon_area_centroid(v: &[DVec3]) -> (DVec3, DVec3) {
    let (area2, s, centroid) = scaled_area_centroid(v);
    (area2 * 0.5 / s / s, centroid)
}

/// Twice the area vector of `v` in its edges scaled by `s` (the power of two
/// of [`polygon_area_centroid`]), `s`, and the area-weighted centroid.
fn scaled_area_centroid(v: &[DVec3]) -> (DVec3, f64, DVec3) {
    let reach = v
        .iter()
        .map(|p| (*p - v[0]).abs().max_element())
        .fold(0.0, f64::max);
    let s = crate::polar_plane::power_of_two_unit(reach);
    let edge = |i: usize| (v[i] - v[0]) * s;
    let mut area2 = DVec3::ZERO;
    let mut weighted = DVec3::ZERO;
    let mut total = 0.0;
    for i in 1..v.len().saturating_sub(1) {
        let c = edge(i).cross(edge(i + 1));
        area2 += c;
        let w = c.length();
        weighted += (v[0] + v[i] + v[i + 1]) * (w / 3.0);
        total += w;
    }
    let centroid = if total > 0.0 {
        weighted / total
    } else {
        v.iter().copied().sum::<DVec3>() / v.len().max(1) as f64
    };
    (area2, s, centroid)
}

/// A polygon's area [m^2] as text ("5.000e-601"), also where it is too
/// small or too large for a float: from its scaled area and the exponent.
fn area_text(v: &[DVec3]) -> String {
    let (area2, s, _) = scaled_area_centroid(v);
    let log = (0.5 * area2.length()).log10() - 2.0 * s.log10();
    let exponent = log.floor();
    format!("{:.3}e{exponent}", 10f64.powf(log - exponent))
}

/// Smallest leaf area accepted [m^2] (below it a leaf counts as degenerate).
pub const MIN_LEAF_AREA: f64 = 1e-12;

/// Largest distance of a given leaf's vertex from the leaf's plane, as a
/// fraction of the leaf's size, the square root of its area [-] (float32
/// files stay far below: 6e-7 m at 10 m from the origin).
pub const MAX_LEAF_WARP: f64 = 0.01;

/// Largest distance a given leaf's vertex may lie inside the chord of its two
/// neighbours (a dent), as a fraction of the leaf's size [-]: rounding of
/// three collinear vertices in float32 or six-decimal text stays below it.
pub const MAX_LEAF_DENT: f64 = 1e-3;

/// Refuses a leaf given by the user (not grown: the turtle's polygons are
/// flat and convex by construction) that is warped out of its plane by more
/// than [`MAX_LEAF_WARP`], dented by more than [`MAX_LEAF_DENT`], or winds
/// round more than once (a star): the masks cover a leaf's projection with
/// the arcs of a convex polygon (docs/visibility.md).
pub fn check_flat_convex(index: usize, v: &[DVec3], leaf: &Leaf) -> Result<()> {
    let size = leaf.area.sqrt();
    for (j, p) in v.iter().enumerate() {
        let off = (*p - leaf.center).dot(leaf.normal);
        if off.abs() > MAX_LEAF_WARP * size {
            return Err(Error::geometry(
                "leaf",
                index,
                format!(
                    "is not flat: vertex {j} lies {:.3e} m from its plane, more than {} % of \
                     the leaf's size ({size:.3e} m); split it into flat polygons (triangles)",
                    off.abs(),
                    100.0 * MAX_LEAF_WARP
                ),
            ));
        }
    }
    let k = v.len();
    let mut turning = 0.0;
    for j in 0..k {
        let (a, b, c) = (v[j], v[(j + 1) % k], v[(j + 2) % k]);
        let (ab, bc) = (b - a, c - b);
        // cross . n is |c - a| times b's signed distance from the chord a-c
        // (positive: bulging out, as a counter-clockwise convex leaf does).
        let turn = ab.cross(bc).dot(leaf.normal);
        if turn < -MAX_LEAF_DENT * size * (c - a).length() {
            return Err(Error::geometry(
                "leaf",
                index,
                format!(
                    "is not convex at vertex {}; split it into convex polygons (triangles)",
                    (j + 1) % k
                ),
            ));
        }
        turning += turn.atan2(ab.dot(bc));
    }
    // A convex polygon turns once round (2 pi); a star that winds twice, 4 pi.
    if turning > 3.0 * std::f64::consts::PI {
        return Err(Error::geometry(
            "leaf",
            index,
            "crosses itself (its edges wind round more than once); split it into convex \
             polygons (triangles)",
        ));
    }
    Ok(())
}

/// Whether each polygon of `vertices` (k per polygon) is a leaf
/// [`Plant::from_leaves`] accepts: finite, of nonzero area, flat and convex.
pub fn usable_leaves(vertices: &[DVec3], k: usize) -> Vec<bool> {
    vertices
        .chunks_exact(k.max(1))
        .enumerate()
        .map(|(i, v)| {
            leaf_from_polygon(i, v, None)
                .and_then(|leaf| check_flat_convex(i, v, &leaf))
                .is_ok()
        })
        .collect()
}

/// The [`Leaf`] record of a polygon, refusing non-finite or zero-area ones.
pub fn leaf_from_polygon(index: usize, v: &[DVec3], branch: Option<usize>) -> Result<Leaf> {
    if v.len() < 3 {
        return Err(Error::geometry("leaf", index, "has fewer than 3 vertices"));
    }
    if let Some(j) = v.iter().position(|p| !p.is_finite()) {
        return Err(Error::geometry(
            "leaf",
            index,
            format!(
                "vertex {j} is not finite ({}, {}, {})",
                v[j].x, v[j].y, v[j].z
            ),
        ));
    }
    // The area from the scaled edges: the area vector's own length would
    // overflow or underflow again (a 1e100 m leaf's 5e199 m^2 squared).
    let (area2, s, center) = scaled_area_centroid(v);
    let area = 0.5 * area2.length() / s / s;
    if area <= MIN_LEAF_AREA {
        // A tiny leaf is named by its area, not called zero, even where the
        // area is below the smallest float (a 1e-300 m triangle's 5e-601 m^2).
        let what = if area > 0.0 {
            format!(
                "has nearly zero area: {area:e} m^2, at most the {MIN_LEAF_AREA:e} m^2 a leaf \
                 needs (are its coordinates in metres?)"
            )
        } else if area2 == DVec3::ZERO {
            // Zero itself (collinear or repeated vertices), not just too small.
            "has zero area".to_string()
        } else {
            format!(
                "has nearly zero area: {} m^2, too small to represent and under the \
                 {MIN_LEAF_AREA:e} m^2 a leaf needs (are its coordinates in metres?)",
                area_text(v)
            )
        };
        return Err(Error::geometry("leaf", index, what));
    }
    if !area.is_finite() {
        return Err(Error::geometry(
            "leaf",
            index,
            format!(
                "has an area of {} m^2, too large to represent (are its coordinates in metres?)",
                area_text(v)
            ),
        ));
    }
    Ok(Leaf {
        center,
        normal: area2 / area2.length(),
        area,
        branch,
        cluster: 0,
        tree: 0,
    })
}

/// The number of leaves in `vertices` at `k` per leaf, refusing k < 3 or a
/// count that is not a multiple of k.
fn leaf_count(vertices: &[DVec3], k: usize) -> Result<usize> {
    if k < 3 {
        return Err(Error::parameter(
            "leaves",
            format!("each leaf needs at least 3 vertices, got {k}"),
        ));
    }
    if vertices.len() % k != 0 {
        return Err(Error::parameter(
            "leaves",
            "the number of vertices is not a multiple of the vertices per leaf",
        ));
    }
    Ok(vertices.len() / k)
}

/// Refuses per-leaf labels `name` that are not one per leaf.
fn check_labels(name: &str, labels: &[i64], n: usize) -> Result<()> {
    if labels.len() != n {
        return Err(Error::parameter(
            name,
            format!("needs one label per leaf ({n}), got {}", labels.len()),
        ));
    }
    Ok(())
}

/// The leaf records of `vertices` (k per leaf), each checked as a given leaf
/// must be (finite, nonzero area, flat, convex), in the trees `tree_of`
/// (dense, default 0) and borne by the branches (ids) `bearers`, their
/// cluster labels renumbered densely per tree in order of first appearance.
fn leaves_of(
    vertices: &[DVec3],
    k: usize,
    labels: Option<&[i64]>,
    tree_of: Option<&[usize]>,
    bearers: Option<&[Option<usize>]>,
) -> Result<Vec<Leaf>> {
    let n = vertices.len() / k;
    if let Some(l) = labels {
        check_labels("clusters", l, n)?;
    }
    let mut leaves = Vec::with_capacity(n);
    let mut dense: std::collections::HashMap<(usize, i64), usize> = Default::default();
    for i in 0..n {
        let polygon = &vertices[i * k..(i + 1) * k];
        let mut leaf = leaf_from_polygon(i, polygon, bearers.and_then(|b| b[i]))?;
        check_flat_convex(i, polygon, &leaf)?;
        if let Some(t) = tree_of {
            leaf.tree = t[i];
        }
        if labels.is_some() || tree_of.is_some() {
            let label = labels.map_or(0, |l| l[i]);
            let next = dense.len();
            leaf.cluster = *dense.entry((leaf.tree, label)).or_insert(next);
        }
        leaves.push(leaf);
    }
    Ok(leaves)
}

/// Largest departure of a branch transform's rotation from orthonormal [-].
const ROTATION_TOL: f64 = 1e-6;

/// Largest branch length, radius or distance of its base from the origin
/// accepted [m] (1000 km: far past any plant; larger values, in other units
/// or corrupted, break the prisms' precision).
pub const MAX_BRANCH_EXTENT: f64 = 1e6;

/// Checks branch records as [`Plant::from_parts`] documents; returns the
/// index of each id.
fn check_branches(branches: &[Branch]) -> Result<std::collections::HashMap<usize, usize>> {
    let bad = |i: usize, why: String| Error::geometry("branch", i, why);
    let mut index: std::collections::HashMap<usize, usize> = Default::default();
    for (i, b) in branches.iter().enumerate() {
        if !(b.length.is_finite() && b.length > 0.0) {
            return Err(bad(
                i,
                format!("has length {} m; it must be positive", b.length),
            ));
        }
        for (what, r) in [("base", b.base_radius), ("top", b.top_radius)] {
            if !(r.is_finite() && r >= 0.0) {
                return Err(bad(
                    i,
                    format!("has {what} radius {r} m; it must be finite and not negative"),
                ));
            }
        }
        let base = b.transform.w_axis.truncate().length();
        let size = b.length.max(b.base_radius).max(b.top_radius).max(base);
        if size > MAX_BRANCH_EXTENT {
            return Err(bad(
                i,
                format!(
                    "has a length, radius or base {size:e} m from the origin, past \
                     {MAX_BRANCH_EXTENT:e} m (are its coordinates in metres?)"
                ),
            ));
        }
        let m = b.transform;
        let r = DMat3::from_cols(
            m.x_axis.truncate(),
            m.y_axis.truncate(),
            m.z_axis.truncate(),
        );
        let rigid = m.to_cols_array().iter().all(|x| x.is_finite())
            && [m.x_axis.w, m.y_axis.w, m.z_axis.w, m.w_axis.w] == [0.0, 0.0, 0.0, 1.0]
            && (r.transpose() * r - DMat3::IDENTITY).abs_diff_eq(DMat3::ZERO, ROTATION_TOL)
            && (r.determinant() - 1.0).abs() < ROTATION_TOL;
        if !rigid {
            return Err(bad(
                i,
                format!(
                    "has a transform that is not a rotation and a translation (columns L, U, H \
                     orthonormal and right-handed to {ROTATION_TOL}, bottom row 0 0 0 1)"
                ),
            ));
        }
        if index.insert(b.id, i).is_some() {
            return Err(bad(
                i,
                format!("has id {}, which an earlier branch has too", b.id),
            ));
        }
    }
    for (i, b) in branches.iter().enumerate() {
        let Some(p) = b.parent else { continue };
        match index.get(&p) {
            None => {
                return Err(bad(
                    i,
                    format!("has parent id {p}, which is not one of the branches"),
                ))
            }
            Some(&j) if branches[j].tree != b.tree => {
                return Err(bad(
                    i,
                    format!(
                        "is in tree {} but its parent (id {p}) in tree {}",
                        b.tree, branches[j].tree
                    ),
                ))
            }
            _ => {}
        }
    }
    // Chains of parents end (no loop): each walk stops at a root or at a
    // branch already known to reach one.
    let mut state = vec![0u8; branches.len()]; // 0 unknown, 1 on this walk, 2 reaches a root
    for start in 0..branches.len() {
        let mut walk = Vec::new();
        let mut at = Some(start);
        while let Some(i) = at {
            match state[i] {
                2 => break,
                1 => {
                    return Err(bad(
                        start,
                        "has a chain of parents that loops back on itself".to_string(),
                    ))
                }
                _ => {}
            }
            state[i] = 1;
            walk.push(i);
            at = branches[i].parent.map(|p| index[&p]);
        }
        for i in walk {
            state[i] = 2;
        }
    }
    Ok(index)
}

impl Plant {
    /// A plant of leaves only (no branches), from `vertices` (k per leaf) and
    /// an optional cluster label per leaf (any integers; renumbered densely in
    /// order of first appearance). Without labels all leaves form one cluster.
    pub fn from_leaves(
        vertices: Vec<DVec3>,
        vertices_per_leaf: usize,
        labels: Option<&[i64]>,
    ) -> Result<Plant> {
        Plant::from_leaves_in_trees(vertices, vertices_per_leaf, labels, None)
    }

    /// [`Plant::from_leaves`] with an optional tree label per leaf (any
    /// integers, renumbered densely in order of first appearance; without
    /// them every leaf is in tree 0), as a saved orchard block holds them.
    /// Clusters never cross trees: a cluster label met in two trees makes a
    /// cluster in each.
    pub fn from_leaves_in_trees(
        vertices: Vec<DVec3>,
        vertices_per_leaf: usize,
        labels: Option<&[i64]>,
        trees: Option<&[i64]>,
    ) -> Result<Plant> {
        let n = leaf_count(&vertices, vertices_per_leaf)?;
        let tree_of = match trees {
            Some(t) => {
                check_labels("trees", t, n)?;
                let mut dense: std::collections::HashMap<i64, usize> = Default::default();
                let ids: Vec<usize> = t
                    .iter()
                    .map(|&label| {
                        let next = dense.len();
                        *dense.entry(label).or_insert(next)
                    })
                    .collect();
                Some(ids)
            }
            None => None,
        };
        let leaves = leaves_of(
            &vertices,
            vertices_per_leaf,
            labels,
            tree_of.as_deref(),
            None,
        )?;
        Ok(Plant {
            branches: Vec::new(),
            leaves,
            vertices_per_leaf,
            leaf_vertices: vertices,
            tree_count: 0,
        })
    }

    /// A plant from its parts as [`Plant`] holds them: leaf polygons
    /// (`vertices`, k per leaf; none for a leafless plant) with optional
    /// cluster and tree labels and the id of the branch bearing each leaf
    /// (`leaf_branch`, -1 for none), and the branch records. This is how a
    /// plant that polarplane saved is read back whole, and how a measured
    /// tree's cylinders (a quantitative structure model) carry leaves.
    ///
    /// Tree labels, of the leaves (`trees`) and of the branches
    /// ([`Branch::tree`]), are numbered together in increasing order (so a
    /// tree with no leaves keeps its place); a leaf without a tree label is
    /// in its branch's tree (tree 0 if it has no branch). Clusters are
    /// numbered as in [`Plant::from_leaves`], never crossing trees. Leaves are
    /// checked as there; a branch is refused (naming its index) if its
    /// length is not positive, a radius is negative or not finite, its
    /// transform is not a rotation and a translation (columns L, U, H
    /// orthonormal and right-handed to 1e-6, bottom row 0 0 0 1), its id is
    /// met twice, its parent is not a branch of the same tree or its chain
    /// of parents loops; a leaf whose branch is not one of them, or is in
    /// another tree than the leaf's label says, is refused too. With
    /// `tree_count` n, the tree labels are the trees' indices 0..n as they
    /// are (a tree with nothing in it keeps its place and its count, as a
    /// saved level of detail of a block needs); a label outside is refused.
    pub fn from_parts(
        vertices: Vec<DVec3>,
        vertices_per_leaf: usize,
        labels: Option<&[i64]>,
        trees: Option<&[i64]>,
        leaf_branch: Option<&[i64]>,
        mut branches: Vec<Branch>,
        tree_count: Option<usize>,
    ) -> Result<Plant> {
        let n = leaf_count(&vertices, vertices_per_leaf)?;
        if let Some(t) = trees {
            check_labels("trees", t, n)?;
        }
        let index = check_branches(&branches)?;
        // Each leaf's branch (an index into `branches`), if any.
        let bearer: Option<Vec<Option<usize>>> = match leaf_branch {
            Some(lb) => {
                check_labels("leaf_branch", lb, n)?;
                let mut out = Vec::with_capacity(n);
                for (i, &id) in lb.iter().enumerate() {
                    if id == -1 {
                        out.push(None);
                        continue;
                    }
                    let found = usize::try_from(id)
                        .ok()
                        .and_then(|id| index.get(&id).copied());
                    let Some(b) = found else {
                        return Err(Error::parameter(
                            "leaf_branch",
                            format!("leaf {i} is borne by branch id {id}, which is not one of the branches (-1: none)"),
                        ));
                    };
                    out.push(Some(b));
                }
                Some(out)
            }
            None => None,
        };
        // The trees' labels, of leaves and branches together, in increasing order.
        let mut all: Vec<i64> = trees.map_or_else(Vec::new, <[i64]>::to_vec);
        for b in &branches {
            all.push(i64::try_from(b.tree).unwrap_or(i64::MAX));
        }
        all.sort_unstable();
        all.dedup();
        if let Some(count) = tree_count {
            // Labels that are the trees' indices already: kept, empty trees too.
            let top = i64::try_from(count).unwrap_or(i64::MAX);
            if let Some(&bad) = all.iter().find(|&&t| !(0..top).contains(&t)) {
                return Err(Error::parameter(
                    "trees",
                    format!("tree label {bad} is not one of the {count} trees 0..{count}"),
                ));
            }
        }
        let dense = |label: i64| match tree_count {
            Some(_) => usize::try_from(label).unwrap_or(0),
            None => all.binary_search(&label).unwrap_or(0),
        };
        let mut tree_of = vec![0usize; n];
        for (i, t) in tree_of.iter_mut().enumerate() {
            let own = bearer.as_ref().and_then(|b| b[i]).map(|b| branches[b].tree);
            *t = match (trees.map(|t| t[i]), own) {
                (Some(label), Some(bt)) if i64::try_from(bt).ok() != Some(label) => {
                    return Err(Error::parameter(
                        "leaf_branch",
                        format!(
                            "leaf {i} is in tree {label} but its branch (id {}) in tree {bt}",
                            leaf_branch.map_or(0, |lb| lb[i])
                        ),
                    ));
                }
                (Some(label), _) => dense(label),
                (None, Some(bt)) => dense(i64::try_from(bt).unwrap_or(i64::MAX)),
                (None, None) => 0,
            };
        }
        let ids: Vec<Option<usize>> = match &bearer {
            Some(b) => b.iter().map(|b| b.map(|b| branches[b].id)).collect(),
            None => vec![None; n],
        };
        let leaves = leaves_of(
            &vertices,
            vertices_per_leaf,
            labels,
            Some(&tree_of),
            Some(&ids),
        )?;
        for b in &mut branches {
            b.tree = dense(i64::try_from(b.tree).unwrap_or(i64::MAX));
        }
        Ok(Plant {
            branches,
            leaves,
            vertices_per_leaf,
            leaf_vertices: vertices,
            tree_count: 0,
        }
        .keep_trees(tree_count.unwrap_or(0)))
    }

    /// Derives `grammar` with `seed` and interprets the string with the turtle.
    pub fn from_grammar(grammar: &Grammar, seed: u64, max_modules: Option<usize>) -> Result<Plant> {
        Plant::from_grammar_interruptible(grammar, seed, max_modules, &|| false)
    }

    /// [`Plant::from_grammar`], stopping with [`Error::Interrupted`] when
    /// `interrupted` says so (asked every 65536 modules of the derivation).
    pub fn from_grammar_interruptible(
        grammar: &Grammar,
        seed: u64,
        max_modules: Option<usize>,
        interrupted: &dyn Fn() -> bool,
    ) -> Result<Plant> {
        let string = derive::derive_interruptible(grammar, seed, None, max_modules, interrupted)?;
        turtle::interpret(&string, &grammar.turtle)
    }

    /// Parses `.lsys` text, derives it with `seed` and interprets it.
    pub fn from_lsystem(text: &str, seed: u64, max_modules: Option<usize>) -> Result<Plant> {
        Plant::from_grammar(&Grammar::parse(text)?, seed, max_modules)
    }

    /// Several plants as one, each turned by `yaw` [rad] about the vertical
    /// axis through its own origin and then moved by `offset` [m]: an orchard
    /// row, a hedge, a plant and its neighbours. Branch ids, clusters and
    /// trees are renumbered so that they stay distinct (part `i`'s trees
    /// follow those of the parts before it); leaves with fewer vertices than
    /// the most of any part are padded by repeating their last vertex (area
    /// and normal unchanged). Levels of detail of the result thin each tree
    /// on its own, as branch groups never cross trees.
    pub fn combine(parts: &[(&Plant, DVec3, f64)]) -> Result<Plant> {
        if parts.is_empty() {
            return Err(Error::parameter("plants", "needs at least one plant"));
        }
        // An empty plant among others would be a tree of nothing: counted by
        // `trees` when a plant follows it, not when it comes last, and all
        // empty they made one tree of none. Alone it is itself (one tree).
        if parts.len() > 1 {
            let empty = |p: &Plant| p.leaves.is_empty() && p.branches.is_empty();
            if let Some(i) = parts.iter().position(|(p, ..)| empty(p)) {
                return Err(Error::parameter(
                    "plants",
                    format!(
                        "plant {i} of {} has no leaves and no branches (an empty plant); \
                         combined, it would be a tree with nothing in it: leave it out",
                        parts.len()
                    ),
                ));
            }
        }
        for (i, &(_, offset, yaw)) in parts.iter().enumerate() {
            if !offset.is_finite() || !yaw.is_finite() {
                return Err(Error::parameter(
                    "plants",
                    format!(
                        "part {i}: offset ({}, {}, {}) m and rotation {yaw} rad must be finite",
                        offset.x, offset.y, offset.z
                    ),
                ));
            }
        }
        let k = parts
            .iter()
            .map(|(p, ..)| p.vertices_per_leaf)
            .max()
            .unwrap_or(4);
        let mut out = Plant {
            branches: Vec::new(),
            leaves: Vec::new(),
            vertices_per_leaf: k,
            leaf_vertices: Vec::new(),
            tree_count: 0,
        };
        let (mut ids, mut clusters, mut trees) = (0usize, 0usize, 0usize);
        for (part, &(plant, offset, yaw)) in parts.iter().enumerate() {
            // Part i's ids follow those before it; past i64 they would wrap
            // (as numpy's int64 holds them) into others' ids or -1 (none).
            let top = plant.branches.iter().map(|b| b.id).max().unwrap_or(0);
            if top.checked_add(ids).is_none_or(|t| t > i64::MAX as usize) {
                return Err(Error::parameter(
                    "plants",
                    format!(
                        "part {part}: its branch ids (up to {top}) after the {ids} of the parts \
                         before it pass 2^63 - 1; number each plant's branches from 0"
                    ),
                ));
            }
            let place = DMat4::from_translation(offset) * DMat4::from_rotation_z(yaw);
            let turn = DMat3::from_rotation_z(yaw);
            for b in &plant.branches {
                // The limit given branches have (`check_branches`).
                let base = (place * b.transform).w_axis.truncate().length();
                if base > MAX_BRANCH_EXTENT {
                    return Err(Error::parameter(
                        "offsets",
                        format!(
                            "part {part}: moved by ({}, {}, {}) m, a branch's base lies {base:e} \
                             m from the origin, past {MAX_BRANCH_EXTENT:e} m (are the offsets \
                             in metres?)",
                            offset.x, offset.y, offset.z
                        ),
                    ));
                }
                out.branches.push(Branch {
                    id: b.id + ids,
                    parent: b.parent.map(|p| p + ids),
                    transform: place * b.transform,
                    tree: b.tree + trees,
                    ..b.clone()
                });
            }
            for (i, leaf) in plant.leaves.iter().enumerate() {
                let v = plant.leaf_polygon(i);
                let first = out.leaf_vertices.len();
                for j in 0..k {
                    out.leaf_vertices
                        .push(place.transform_point3(v[j.min(v.len() - 1)]));
                }
                // The record of the moved polygon itself, as `from_leaves`
                // (and so a saved and reloaded plant) gives it: the turned
                // normal and moved centre differ from it in the last bits.
                let moved = leaf_from_polygon(i, &out.leaf_vertices[first..], None);
                let (center, normal, area) = match moved {
                    Ok(m) => (m.center, m.normal, m.area),
                    Err(_) => (
                        place.transform_point3(leaf.center),
                        turn * leaf.normal,
                        leaf.area,
                    ),
                };
                out.leaves.push(Leaf {
                    center,
                    normal,
                    area,
                    branch: leaf.branch.map(|b| b + ids),
                    cluster: leaf.cluster + clusters,
                    tree: leaf.tree + trees,
                });
            }
            ids += plant.branches.iter().map(|b| b.id + 1).max().unwrap_or(0);
            clusters += plant
                .leaves
                .iter()
                .map(|l| l.cluster + 1)
                .max()
                .unwrap_or(0);
            trees += plant.trees();
        }
        Ok(out.keep_trees(trees))
    }

    /// The plant counting `n` trees at least: those past its last leaf's and
    /// branch's tree stay counted, with nothing in them ([`Plant::tree_count`]
    /// is 0 when its indices count them all, so equal plants compare equal).
    pub fn keep_trees(mut self, n: usize) -> Plant {
        self.tree_count = 0;
        self.tree_count = if n > self.trees() { n } else { 0 };
        self
    }

    /// How many plants were combined into this one (1 for a plant on its
    /// own, leafless or not; a level of detail keeps them all).
    pub fn trees(&self) -> usize {
        let leaves = self.leaves.iter().map(|l| l.tree + 1);
        let branches = self.branches.iter().map(|b| b.tree + 1);
        leaves
            .chain(branches)
            .fold(self.tree_count.max(1), usize::max)
    }

    /// The vertices of leaf `i`.
    pub fn leaf_polygon(&self, i: usize) -> &[DVec3] {
        let k = self.vertices_per_leaf;
        &self.leaf_vertices[i * k..(i + 1) * k]
    }

    /// The clusters, indexed by `Leaf::cluster`.
    pub fn clusters(&self) -> Vec<Cluster> {
        let n = self.leaves.iter().map(|l| l.cluster + 1).max().unwrap_or(0);
        let mut out = vec![
            Cluster {
                branch: None,
                leaves: 0,
                min: DVec3::splat(f64::INFINITY),
                max: DVec3::splat(f64::NEG_INFINITY),
            };
            n
        ];
        for (i, leaf) in self.leaves.iter().enumerate() {
            let c = &mut out[leaf.cluster];
            c.branch = leaf.branch;
            c.leaves += 1;
            for v in self.leaf_polygon(i) {
                c.min = c.min.min(*v);
                c.max = c.max.max(*v);
            }
        }
        out
    }

    /// Total one-sided leaf area [m^2].
    pub fn leaf_area(&self) -> f64 {
        self.leaves.iter().map(|l| l.area).sum()
    }

    /// Groups leaves into clusters by branch: cluster ids dense in order of
    /// first appearance; leaves with no branch follow, one cluster per tree
    /// and former cluster.
    /// Also sets each branch's `bears_leaves`.
    pub(crate) fn cluster_by_branch(&mut self) {
        let mut dense: std::collections::HashMap<usize, usize> = Default::default();
        let index: std::collections::HashMap<usize, usize> = self
            .branches
            .iter()
            .enumerate()
            .map(|(i, b)| (b.id, i))
            .collect();
        for b in &mut self.branches {
            b.bears_leaves = false;
        }
        for leaf in &mut self.leaves {
            if let Some(b) = leaf.branch {
                let next = dense.len();
                leaf.cluster = *dense.entry(b).or_insert(next);
                if let Some(&i) = index.get(&b) {
                    self.branches[i].bears_leaves = true;
                }
            }
        }
        // Leaves without a branch keep their groups apart, per tree and
        // former cluster (one group for a plant of its own), after all others.
        let offset = dense.len();
        let mut loose: std::collections::HashMap<(usize, usize), usize> = Default::default();
        for leaf in &mut self.leaves {
            if leaf.branch.is_none() {
                let next = offset + loose.len();
                leaf.cluster = *loose.entry((leaf.tree, leaf.cluster)).or_insert(next);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn combined_branch_ids_that_would_pass_i64_are_refused() {
        // Ids 2^62: the second part's become 2^62 + 2^62 + 1 > 2^63 - 1.
        let big = 1usize << 62;
        let p = Plant {
            branches: vec![Branch {
                id: big,
                parent: None,
                length: 1.0,
                base_radius: 0.1,
                top_radius: 0.1,
                transform: DMat4::IDENTITY,
                bears_leaves: false,
                tree: 0,
            }],
            leaves: Vec::new(),
            vertices_per_leaf: 4,
            leaf_vertices: Vec::new(),
            tree_count: 0,
        };
        let one = Plant::combine(&[(&p, DVec3::ZERO, 0.0)]).unwrap();
        assert_eq!(one.branches[0].id, big);
        let e = Plant::combine(&[(&p, DVec3::ZERO, 0.0), (&p, DVec3::X, 0.0)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("part 1") && e.contains("pass 2^63 - 1"), "{e}");
    }

    #[test]
    fn polygon_area_normal_and_centroid() {
        // A 2 x 1 rectangle, counter-clockwise seen from +z.
        let v = [
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(2.0, 0.0, 1.0),
            DVec3::new(2.0, 1.0, 1.0),
            DVec3::new(0.0, 1.0, 1.0),
        ];
        let leaf = leaf_from_polygon(0, &v, None).unwrap();
        assert!((leaf.area - 2.0).abs() < 1e-12);
        assert!((leaf.normal - DVec3::Z).length() < 1e-12);
        assert!((leaf.center - DVec3::new(1.0, 0.5, 1.0)).length() < 1e-12);
        // Clockwise order flips the normal.
        let mut r = v;
        r.reverse();
        assert!((leaf_from_polygon(0, &r, None).unwrap().normal + DVec3::Z).length() < 1e-12);
    }

    #[test]
    fn degenerate_leaves_are_refused_with_their_index() {
        let p = DVec3::new(1.0, 2.0, 3.0);
        let mut v = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::ZERO];
        v.extend([p, p, p, p]);
        match Plant::from_leaves(v, 4, None) {
            Err(Error::Geometry { index, message, .. }) => {
                assert_eq!(index, 1);
                assert!(message.ends_with("has zero area"), "{message}");
            }
            other => panic!("{other:?}"),
        }
        let v = vec![DVec3::ZERO, DVec3::X, DVec3::new(0.0, f64::NAN, 0.0)];
        assert!(matches!(
            Plant::from_leaves(v, 3, None),
            Err(Error::Geometry { index: 0, .. })
        ));
    }

    #[test]
    fn a_leaf_under_the_least_area_is_named_by_its_area() {
        // A 5e-7 m square leaf (2.5e-13 m^2): nearly, not exactly, zero.
        let a = 5e-7;
        let v = [
            DVec3::ZERO,
            DVec3::new(a, 0.0, 0.0),
            DVec3::new(a, a, 0.0),
            DVec3::new(0.0, a, 0.0),
        ];
        let message = leaf_from_polygon(3, &v, None).unwrap_err().to_string();
        assert!(message.contains("has nearly zero area: 2.5"), "{message}");
        assert!(
            message.contains("at most the 1e-12 m^2 a leaf needs"),
            "{message}"
        );
    }

    #[test]
    fn warped_concave_and_huge_leaves_are_refused() {
        let geometry = |v: Vec<DVec3>, k: usize| match Plant::from_leaves(v, k, None) {
            Err(Error::Geometry { index, message, .. }) => (index, message),
            other => panic!("{other:?}"),
        };
        let square = vec![DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y];
        // A vertex lifted 5 % of the leaf's size out of the others' plane.
        let mut warped = square.clone();
        warped[2].z = 0.05;
        let mut two = square.clone();
        two.extend(warped);
        let (index, message) = geometry(two, 4);
        assert_eq!(index, 1);
        assert!(message.contains("not flat"), "{message}");
        // A dart: the fourth vertex pushed inside the triangle of the others.
        let dart = vec![
            DVec3::ZERO,
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(0.0, 2.0, 0.0),
            DVec3::new(0.5, 0.5, 0.0),
        ];
        let (_, message) = geometry(dart, 4);
        assert!(message.contains("not convex at vertex 3"), "{message}");
        let huge: Vec<DVec3> = square.iter().map(|p| *p * 1e200).collect();
        let (_, message) = geometry(huge, 4);
        assert!(message.contains("too large"), "{message}");
        // Within the tolerances: a square warped by 0.1 % of its size, and a
        // quad with three vertices in a line (a triangle), are leaves.
        let mut slight = square.clone();
        slight[2].z = 0.001;
        assert!(Plant::from_leaves(slight, 4, None).is_ok());
        let collinear = vec![DVec3::ZERO, DVec3::X, DVec3::new(2.0, 0.0, 0.0), DVec3::Y];
        assert!(Plant::from_leaves(collinear.clone(), 4, None).is_ok());
        // The same 5 cm quad 5 m from the origin with its coordinates
        // rounded to float32 (the middle vertex then leaves the line by a
        // rounding error): still a leaf.
        let far: Vec<DVec3> = collinear
            .iter()
            .map(|p| {
                let q = DVec3::new(5.0, 3.0, 2.0) + *p * 0.05;
                DVec3::new(
                    q.x as f32 as f64,
                    (q.y + 1e-7) as f32 as f64,
                    q.z as f32 as f64,
                )
            })
            .collect();
        assert!(Plant::from_leaves(far, 4, None).is_ok());
        // A pentagram: every turn to the left, yet it winds round twice.
        let star: Vec<DVec3> = (0..5)
            .map(|i| {
                let t = std::f64::consts::TAU * (2 * i) as f64 / 5.0;
                DVec3::new(t.cos(), t.sin(), 0.0)
            })
            .collect();
        let (_, message) = geometry(star.clone(), 5);
        assert!(message.contains("crosses itself"), "{message}");
        let mut flags = vec![DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y];
        flags.extend(star);
        flags.truncate(8);
        assert_eq!(usable_leaves(&flags, 4), vec![true, false]);
    }

    #[test]
    fn labels_become_dense_clusters_with_bounding_boxes() {
        let quad = |x: f64| {
            [
                DVec3::new(x, 0.0, 0.0),
                DVec3::new(x + 1.0, 0.0, 0.0),
                DVec3::new(x + 1.0, 1.0, 0.5),
                DVec3::new(x, 1.0, 0.5),
            ]
        };
        let mut v = Vec::new();
        for x in [0.0, 5.0, 2.0] {
            v.extend(quad(x));
        }
        let p = Plant::from_leaves(v, 4, Some(&[7, 3, 7])).unwrap();
        let c: Vec<usize> = p.leaves.iter().map(|l| l.cluster).collect();
        assert_eq!(c, vec![0, 1, 0]);
        let cl = p.clusters();
        assert_eq!(cl.len(), 2);
        assert_eq!(cl[0].leaves, 2);
        assert_eq!(cl[0].min, DVec3::new(0.0, 0.0, 0.0));
        assert_eq!(cl[0].max, DVec3::new(3.0, 1.0, 0.5));
    }

    #[test]
    fn tree_labels_become_dense_trees_and_split_clusters() {
        let mut v = Vec::new();
        for x in [0.0, 5.0, 2.0, 9.0] {
            v.extend([
                DVec3::new(x, 0.0, 0.0),
                DVec3::new(x + 1.0, 0.0, 0.0),
                DVec3::new(x + 1.0, 1.0, 0.0),
                DVec3::new(x, 1.0, 0.0),
            ]);
        }
        let p = Plant::from_leaves_in_trees(v.clone(), 4, Some(&[7, 7, 3, 7]), Some(&[4, 2, 4, 4]))
            .unwrap();
        let t: Vec<usize> = p.leaves.iter().map(|l| l.tree).collect();
        assert_eq!(t, vec![0, 1, 0, 0]);
        assert_eq!(p.trees(), 2);
        // Label 7 in tree 4 and in tree 2 are two clusters.
        let c: Vec<usize> = p.leaves.iter().map(|l| l.cluster).collect();
        assert_eq!(c, vec![0, 1, 2, 0]);
        // Trees alone: one cluster per tree.
        let q = Plant::from_leaves_in_trees(v.clone(), 4, None, Some(&[1, 0, 1, 0])).unwrap();
        let c: Vec<usize> = q.leaves.iter().map(|l| l.cluster).collect();
        assert_eq!(c, vec![0, 1, 0, 1]);
        // Levels of detail keep each tree's leaves in their tree.
        for k in 1..3 {
            let lod = crate::plant::lod::level(&p, k).unwrap();
            assert_eq!(lod.trees(), 2, "level {k}");
        }
        match Plant::from_leaves_in_trees(v, 4, None, Some(&[0, 1])) {
            Err(e) => assert!(e.to_string().contains("trees"), "{e}"),
            Ok(_) => panic!("a short tree list must be refused"),
        }
    }

    #[test]
    fn combined_plants_are_placed_and_renumbered() {
        const TREE: &str = "depth: 4\nangle: 35\nradius: 0.2\nradius_ratio: 0.75\n\
            axiom: A\nA -> ! F [ & L A ] [ ^ / L A ] L L\n";
        let a = Plant::from_lsystem(TREE, 1, None).unwrap();
        let b = Plant::from_lsystem(TREE, 2, None).unwrap();
        let tri = Plant::from_leaves(
            vec![DVec3::ZERO, DVec3::X, DVec3::new(0.0, 1.0, 1.0)],
            3,
            None,
        )
        .unwrap();
        let yaw = std::f64::consts::FRAC_PI_2;
        let offset = DVec3::new(5.0, -2.0, 0.0);
        let c = Plant::combine(&[
            (&a, DVec3::ZERO, 0.0),
            (&b, offset, yaw),
            (&tri, DVec3::new(0.0, 9.0, 0.0), 0.0),
        ])
        .unwrap();
        let (na, nb) = (a.leaves.len(), b.leaves.len());
        assert_eq!(c.leaves.len(), na + nb + 1);
        assert_eq!(c.branches.len(), a.branches.len() + b.branches.len());
        // Part b turned a quarter turn (x -> y, y -> -x), then moved.
        for i in 0..nb {
            let (p, q) = (&b.leaves[i], &c.leaves[na + i]);
            let want = DVec3::new(-p.center.y, p.center.x, p.center.z) + offset;
            assert!((q.center - want).length() < 1e-12);
            let n = DVec3::new(-p.normal.y, p.normal.x, p.normal.z);
            assert!((q.normal - n).length() < 1e-12);
            assert!((q.area - p.area).abs() < 1e-12 * p.area);
            // The record is the moved polygon's own, to the bit (as a plant
            // made from those polygons, or saved and loaded, has it).
            let own = leaf_from_polygon(0, c.leaf_polygon(na + i), None).unwrap();
            assert_eq!(
                (q.center, q.normal, q.area),
                (own.center, own.normal, own.area)
            );
        }
        // The triangle padded to a quad by repeating its last vertex.
        let last = c.leaf_polygon(na + nb);
        assert_eq!(last[3], last[2]);
        assert!((c.leaves[na + nb].area - tri.leaves[0].area).abs() < 1e-15);
        // Branch ids distinct, parents inside the same tree, trees in order.
        let ids: std::collections::HashSet<usize> = c.branches.iter().map(|b| b.id).collect();
        assert_eq!(ids.len(), c.branches.len());
        for (i, leaf) in c.leaves.iter().enumerate() {
            let want = usize::from(i >= na) + usize::from(i >= na + nb);
            assert_eq!(leaf.tree, want);
            if let Some(br) = leaf.branch {
                assert!(ids.contains(&br));
            }
        }
        // Clusters do not cross trees, and levels of detail keep each tree's leaves.
        let cl = c.clusters();
        assert_eq!(cl.len(), a.clusters().len() + b.clusters().len() + 1);
        let lod = crate::plant::lod::level(&c, 2).unwrap();
        for t in 0..3 {
            assert!(lod.leaves.iter().any(|l| l.tree == t), "tree {t} lost");
        }
        for leaf in &lod.leaves {
            if let Some(br) = leaf.branch {
                let tree_of_branch =
                    usize::from(br >= a.branches.iter().map(|b| b.id + 1).max().unwrap());
                assert_eq!(leaf.tree, tree_of_branch);
            }
        }
        // Combined again: the trees keep counting.
        let cc = Plant::combine(&[(&c, DVec3::ZERO, 0.0), (&a, DVec3::X * 20.0, 0.0)]).unwrap();
        assert_eq!(cc.leaves.last().unwrap().tree, 3);
        assert_eq!(cc.trees(), 4);
        // A leafless plant is a tree too.
        let bare = Plant {
            leaves: Vec::new(),
            leaf_vertices: Vec::new(),
            ..a.clone()
        };
        let with_bare = Plant::combine(&[(&a, DVec3::ZERO, 0.0), (&bare, DVec3::X, 0.0)]).unwrap();
        assert_eq!(with_bare.trees(), 2);
        let again = Plant::combine(&[(&with_bare, DVec3::ZERO, 0.0), (&a, DVec3::Y, 0.0)]).unwrap();
        assert_eq!(again.leaves.last().unwrap().tree, 2);
        assert!(Plant::combine(&[]).is_err());
        assert!(Plant::combine(&[(&a, DVec3::new(f64::NAN, 0.0, 0.0), 0.0)]).is_err());
    }

    /// The parts of `p` as a file holds them: vertices, cluster and tree
    /// labels and the branch id of each leaf.
    fn parts_of(p: &Plant) -> (Vec<DVec3>, Vec<i64>, Vec<i64>, Vec<i64>) {
        let labels = p.leaves.iter().map(|l| l.cluster as i64).collect();
        let trees = p.leaves.iter().map(|l| l.tree as i64).collect();
        let bearers = p
            .leaves
            .iter()
            .map(|l| l.branch.map_or(-1, |b| b as i64))
            .collect();
        (p.leaf_vertices.clone(), labels, trees, bearers)
    }

    /// Panics unless `q` is `p`: the same branches, each leaf with the same
    /// branch, cluster and tree, its vertices, centre, normal and area to
    /// rounding (the centre recomputed from its polygon, where
    /// [`Plant::combine`] moves it; levels of detail scale leaves about it).
    fn assert_same_plant(q: &Plant, p: &Plant) {
        assert_eq!(q.branches, p.branches);
        assert_eq!(q.leaf_vertices.len(), p.leaf_vertices.len());
        for (a, b) in q.leaf_vertices.iter().zip(&p.leaf_vertices) {
            assert!((*a - *b).length() < 1e-12, "{a} {b}");
        }
        assert_eq!(q.vertices_per_leaf, p.vertices_per_leaf);
        assert_eq!(q.leaves.len(), p.leaves.len());
        for (i, (a, b)) in q.leaves.iter().zip(&p.leaves).enumerate() {
            assert_eq!(
                (a.branch, a.cluster, a.tree),
                (b.branch, b.cluster, b.tree),
                "leaf {i}"
            );
            assert!((a.center - b.center).length() < 1e-12, "leaf {i}");
            assert!((a.normal - b.normal).length() < 1e-12, "leaf {i}");
            assert!((a.area - b.area).abs() < 1e-15, "leaf {i}");
        }
    }

    #[test]
    fn a_plant_from_its_parts_is_the_plant() {
        const TREE: &str = "depth: 4\nangle: 35\nradius: 0.2\nradius_ratio: 0.75\n\
            axiom: A\nA -> ! F [ & L A ] [ ^ / L A ] L L\n";
        let a = Plant::from_lsystem(TREE, 1, None).unwrap();
        let b = Plant::from_lsystem(TREE, 2, None).unwrap();
        // A leafless trunk between two trees: it keeps its place (tree 1).
        let bare = Plant::from_lsystem("axiom: !(0.1) F(2)\n", 1, None).unwrap();
        assert!(bare.leaves.is_empty() && bare.branches.len() == 1);
        let c = Plant::combine(&[
            (&a, DVec3::ZERO, 0.0),
            (&bare, DVec3::X * 4.0, 0.3),
            (&b, DVec3::X * 8.0, 1.0),
        ])
        .unwrap();
        for p in [&a, &bare, &c] {
            let (v, labels, trees, bearers) = parts_of(p);
            let k = p.vertices_per_leaf;
            let q = Plant::from_parts(
                v,
                k,
                Some(&labels),
                Some(&trees),
                Some(&bearers),
                p.branches.clone(),
                None,
            )
            .unwrap();
            assert_same_plant(&q, p);
            // Without tree labels each leaf is in its branch's tree.
            let (v, labels, _, bearers) = parts_of(p);
            let q = Plant::from_parts(
                v,
                k,
                Some(&labels),
                None,
                Some(&bearers),
                p.branches.clone(),
                None,
            )
            .unwrap();
            assert_same_plant(&q, p);
            assert_same_plant(&lod::level(&q, 2).unwrap(), &lod::level(p, 2).unwrap());
        }
        assert_eq!(c.trees(), 3);
        // Labels far apart are numbered in increasing order, a leafless tree
        // (label 7) in between keeping its place.
        let (v, labels, trees, bearers) = parts_of(&c);
        let relabel = |t: usize| [3usize, 7, 40][t];
        let far: Vec<i64> = trees.iter().map(|&t| relabel(t as usize) as i64).collect();
        let mut branches = c.branches.clone();
        for br in &mut branches {
            br.tree = relabel(br.tree);
        }
        let q = Plant::from_parts(
            v,
            4,
            Some(&labels),
            Some(&far),
            Some(&bearers),
            branches,
            None,
        )
        .unwrap();
        assert_same_plant(&q, &c);
    }

    /// A change to a plant's branches, leaf branch ids and leaf tree labels.
    type Edit = dyn Fn(&mut Vec<Branch>, &mut Vec<i64>, &mut Vec<i64>);

    #[test]
    fn parts_that_do_not_make_a_plant_are_refused() {
        const TREE: &str = "depth: 3\nangle: 35\nradius: 0.2\nradius_ratio: 0.75\n\
            axiom: A\nA -> ! F [ & L A ] [ ^ / L A ] L L\n";
        let a = Plant::from_lsystem(TREE, 1, None).unwrap();
        let (v, labels, trees, bearers) = parts_of(&a);
        let try_with = |edit: &Edit| {
            let (mut br, mut bl, mut tl) = (a.branches.clone(), bearers.clone(), trees.clone());
            edit(&mut br, &mut bl, &mut tl);
            Plant::from_parts(v.clone(), 4, Some(&labels), Some(&tl), Some(&bl), br, None)
                .unwrap_err()
                .to_string()
        };
        let root = a.branches.iter().position(|b| b.parent.is_none()).unwrap();
        let child = a.branches.iter().position(|b| b.parent.is_some()).unwrap();
        let cases: Vec<(&str, Box<Edit>)> = vec![
            ("length 0 m", Box::new(|b, _, _| b[1].length = 0.0)),
            (
                "base radius -0.1",
                Box::new(|b, _, _| b[1].base_radius = -0.1),
            ),
            (
                "top radius NaN",
                Box::new(|b, _, _| b[1].top_radius = f64::NAN),
            ),
            (
                "not a rotation",
                Box::new(|b, _, _| b[1].transform.x_axis.x *= 1.01),
            ),
            (
                "not a rotation",
                Box::new(|b, _, _| b[1].transform.x_axis *= -1.0),
            ),
            (
                "not a rotation",
                Box::new(|b, _, _| b[1].transform.w_axis.w = 2.0),
            ),
            ("past 1e6 m", Box::new(|b, _, _| b[1].base_radius = 1e50)),
            (
                "past 1e6 m",
                Box::new(|b, _, _| b[1].transform.w_axis.x = 1e308),
            ),
            (
                "which an earlier branch has too",
                Box::new(|b, _, _| b[2].id = b[1].id),
            ),
            ("parent id 999", Box::new(|b, _, _| b[1].parent = Some(999))),
            ("its parent (id", Box::new(move |b, _, _| b[child].tree = 1)),
            (
                "loops back",
                Box::new(move |b, _, _| b[root].parent = Some(b[child].id)),
            ),
            ("branch id 999", Box::new(|_, l, _| l[0] = 999)),
            ("branch id -2", Box::new(|_, l, _| l[0] = -2)),
            (
                "in tree 1 but its branch",
                Box::new(|_, l, t| {
                    t[0] = 1;
                    assert!(l[0] >= 0);
                }),
            ),
        ];
        for (want, edit) in cases {
            let msg = try_with(&*edit);
            assert!(msg.contains(want), "{want:?} not in {msg:?}");
        }
        // One label per leaf.
        let short = &bearers[1..];
        assert!(Plant::from_parts(
            v.clone(),
            4,
            None,
            None,
            Some(short),
            a.branches.clone(),
            None
        )
        .is_err());
        // A loop that does not pass through the first branch walked.
        let mut br = a.branches.clone();
        let (x, y) = (br[child].id, br[child].parent.unwrap());
        let py = br.iter().position(|b| b.id == y).unwrap();
        br[py].parent = Some(x);
        let msg = Plant::from_parts(v, 4, None, None, None, br, None)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("loops back"), "{msg}");
    }

    #[test]
    fn levels_of_a_combined_plant_are_those_of_its_parts() {
        // Two grammars of different thinnest branches, and two leaf-only plants.
        let tree = |radius: f64| {
            format!(
                "depth: 5\nangle: 35\nradius: {radius}\nradius_ratio: 0.75\n\
                 axiom: A\nA -> ! F [ & L A ] [ ^ / L A ] L L\n"
            )
        };
        let a = Plant::from_lsystem(&tree(0.2), 1, None).unwrap();
        let b = Plant::from_lsystem(&tree(0.03), 2, None).unwrap();
        let quads = |n: usize, x: f64| {
            let mut v = Vec::new();
            for i in 0..n {
                let y = i as f64;
                v.extend([
                    DVec3::new(x, y, 1.0),
                    DVec3::new(x + 0.5, y, 1.0),
                    DVec3::new(x + 0.5, y + 0.5, 1.2),
                    DVec3::new(x, y + 0.5, 1.2),
                ]);
            }
            Plant::from_leaves(v, 4, None).unwrap()
        };
        let (m1, m2) = (quads(7, 0.0), quads(3, 4.0));
        let offsets = [DVec3::ZERO, DVec3::X * 6.0, DVec3::Y * 9.0, DVec3::Y * 12.0];
        let parts = [&a, &b, &m1, &m2];
        let whole = Plant::combine(
            &parts
                .iter()
                .zip(offsets)
                .map(|(p, o)| (*p, o, 0.3))
                .collect::<Vec<_>>(),
        )
        .unwrap();
        let per_tree = |p: &Plant, t: usize| {
            let leaves: Vec<&Leaf> = p.leaves.iter().filter(|l| l.tree == t).collect();
            let area: f64 = leaves.iter().map(|l| l.area).sum();
            let branches = p.branches.iter().filter(|b| b.tree == t).count();
            (leaves.len(), branches, area)
        };
        for k in 1..=3 {
            let thinned = crate::plant::lod::level(&whole, k).unwrap();
            for (t, part) in parts.iter().enumerate() {
                let own = crate::plant::lod::level(part, k).unwrap();
                let (n, nb, area) = per_tree(&thinned, t);
                assert_eq!(
                    (n, nb),
                    (own.leaves.len(), own.branches.len()),
                    "level {k}, tree {t}"
                );
                assert!((area - own.leaf_area()).abs() < 1e-12 * own.leaf_area().max(1.0));
            }
            // Levels of levels too: no leaf area moves between trees.
            let twice = crate::plant::lod::level(&thinned, 1).unwrap();
            for (t, part) in parts.iter().enumerate() {
                let want = part.leaf_area();
                assert!((per_tree(&twice, t).2 - want).abs() < 1e-12 * want.max(1.0));
            }
        }
        // The leaf-only trees keep clusters of their own.
        let thinned = crate::plant::lod::level(&whole, 1).unwrap();
        let cluster_of = |t: usize| {
            let c: std::collections::HashSet<usize> = thinned
                .leaves
                .iter()
                .filter(|l| l.tree == t)
                .map(|l| l.cluster)
                .collect();
            c
        };
        assert!(cluster_of(2).is_disjoint(&cluster_of(3)));
    }
}
