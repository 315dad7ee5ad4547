//! Levels of detail: coarser plants that keep the total leaf area.
//!
//! The paper's model is multiresolution (§1, §4, after Lluch, Camahort and
//! Vivó 2003): distant trees and fast previews use fewer leaves. Level k of a
//! plant is made in two steps.
//!
//! 1. Leaves are grouped by the branch k segments up the branch tree from the
//!    one bearing them (leaves without a branch: by cluster). Within each
//!    group of n leaves, m = ceil(n / 2^k) evenly spaced ones are kept and each
//!    is scaled about its centroid by sqrt(A_group / A_kept), so every group,
//!    and so the plant, keeps its leaf area exactly (up to rounding).
//! 2. Branches thinner than r_min 2^k (r_min the thinnest nonzero base radius
//!    of the plant) are dropped with everything they carry; a kept leaf whose branch
//!    was dropped moves to its nearest kept ancestor, and clusters are formed
//!    anew by branch.
//!
//! Level 0 is the plant itself.

use std::collections::HashMap;

use super::Plant;
use crate::error::{Error, Result};

/// The largest level accepted.
pub const MAX_LEVEL: usize = 16;

/// Level `k` of `plant` (see the module documentation).
pub fn level(plant: &Plant, k: usize) -> Result<Plant> {
    if k > MAX_LEVEL {
        return Err(Error::parameter(
            "level",
            format!("must lie in [0, {MAX_LEVEL}], got {k}"),
        ));
    }
    if k == 0 {
        return Ok(plant.clone());
    }
    let index: HashMap<usize, usize> = plant
        .branches
        .iter()
        .enumerate()
        .map(|(i, b)| (b.id, i))
        .collect();
    let parent = |id: usize| index.get(&id).and_then(|&i| plant.branches[i].parent);

    // Step 1: group leaves by their k-th ancestor branch (or cluster).
    #[derive(Hash, PartialEq, Eq, Clone, Copy)]
    enum Key {
        Branch(usize),
        Cluster(usize),
    }
    let mut groups: HashMap<Key, Vec<usize>> = HashMap::new();
    let mut order: Vec<Key> = Vec::new();
    for (i, leaf) in plant.leaves.iter().enumerate() {
        let key = match leaf.branch {
            Some(mut b) => {
                for _ in 0..k {
                    match parent(b) {
                        Some(p) => b = p,
                        None => break,
                    }
                }
                Key::Branch(b)
            }
            None => Key::Cluster(leaf.cluster),
        };
        groups
            .entry(key)
            .or_insert_with(|| {
                order.push(key);
                Vec::new()
            })
            .push(i);
    }
    let keep_fraction = 0.5_f64.powi(k as i32);
    let mut kept: Vec<(usize, f64)> = Vec::new(); // (leaf, scale)
    for key in &order {
        let members = &groups[key];
        let n = members.len();
        let m = ((n as f64 * keep_fraction).ceil() as usize).clamp(1, n);
        let chosen: Vec<usize> = (0..m)
            .map(|j| members[((2 * j + 1) * n) / (2 * m)])
            .collect();
        let total: f64 = members.iter().map(|&i| plant.leaves[i].area).sum();
        let kept_area: f64 = chosen.iter().map(|&i| plant.leaves[i].area).sum();
        let scale = (total / kept_area).sqrt();
        kept.extend(chosen.into_iter().map(|i| (i, scale)));
    }
    kept.sort_unstable_by_key(|&(i, _)| i);

    // Step 2: drop thin branches (and all they carry): thinner than 2^k
    // times the thinnest of their own tree, so each tree of a combined
    // plant is thinned as it would be on its own. The thinnest with some
    // thickness: a branch of radius 0 (a drawn petiole, say) would make the
    // threshold 0 and keep every branch at every level.
    let mut r_min: HashMap<usize, f64> = HashMap::new();
    for b in &plant.branches {
        let r = r_min.entry(b.tree).or_insert(f64::INFINITY);
        if b.base_radius > 0.0 {
            *r = r.min(b.base_radius);
        }
    }
    let threshold = |tree: usize| r_min[&tree] * 2f64.powi(k as i32);
    // A branch lives when it and all its ancestors are thick enough. Parents
    // precede children in turtle order but not always in given parts
    // (`Plant::from_parts`), so each walk climbs to a known branch or a root
    // and settles the verdicts on its way back down.
    let nb = plant.branches.len();
    let mut known: Vec<Option<bool>> = vec![None; nb];
    let mut walk: Vec<usize> = Vec::new();
    for start in 0..nb {
        walk.clear();
        let mut at = Some(start);
        let mut above = true;
        while let Some(i) = at {
            if let Some(a) = known[i] {
                above = a;
                break;
            }
            if walk.len() > nb {
                break; // a loop of parents (refused by `from_parts`)
            }
            walk.push(i);
            at = plant.branches[i]
                .parent
                .and_then(|p| index.get(&p).copied());
        }
        for &i in walk.iter().rev() {
            let b = &plant.branches[i];
            above = above && b.base_radius >= threshold(b.tree);
            known[i] = Some(above);
        }
    }
    let alive: Vec<bool> = known.into_iter().map(|a| a.unwrap_or(true)).collect();
    let nearest_alive = |mut b: Option<usize>| {
        while let Some(id) = b {
            match index.get(&id) {
                Some(&i) if alive[i] => return Some(id),
                Some(&i) => b = plant.branches[i].parent,
                None => return None,
            }
        }
        None
    };

    let kpl = plant.vertices_per_leaf;
    let mut out = Plant {
        branches: plant
            .branches
            .iter()
            .zip(&alive)
            .filter(|(_, &a)| a)
            .map(|(b, _)| b.clone())
            .collect(),
        leaves: Vec::with_capacity(kept.len()),
        vertices_per_leaf: kpl,
        leaf_vertices: Vec::with_capacity(kept.len() * kpl),
        tree_count: 0,
    };
    for (i, scale) in kept {
        let mut leaf = plant.leaves[i].clone();
        let c = leaf.center;
        let first = out.leaf_vertices.len();
        out.leaf_vertices
            .extend(plant.leaf_polygon(i).iter().map(|&v| c + (v - c) * scale));
        // The record of the scaled polygon itself, as `from_leaves` (and so a
        // saved and reloaded plant) gives it; the scaled area and kept normal
        // and centre differ from it in the last bits.
        match super::leaf_from_polygon(i, &out.leaf_vertices[first..], None) {
            Ok(scaled) => {
                (leaf.center, leaf.normal, leaf.area) = (scaled.center, scaled.normal, scaled.area)
            }
            Err(_) => leaf.area *= scale * scale,
        }
        if leaf.branch.is_some() {
            leaf.branch = nearest_alive(leaf.branch);
        }
        out.leaves.push(leaf);
    }
    // Every tree stays counted, even one left with nothing in it.
    let trees = plant.trees();
    if plant.branches.is_empty() {
        return Ok(out.keep_trees(trees));
    }
    out.cluster_by_branch();
    Ok(out.keep_trees(trees))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::Plant;

    const TREE: &str = "depth: 6\nangle: 35\nradius: 0.2\nradius_ratio: 0.75\n\
        axiom: A\nA -> ! F [ & L A ] [ ^ / L A ] L L\n";

    #[test]
    fn levels_keep_leaf_area_and_reduce_leaves() {
        let p = Plant::from_lsystem(TREE, 1, None).unwrap();
        let a0 = p.leaf_area();
        let mut previous = p.leaves.len();
        for k in 1..=4 {
            let q = level(&p, k).unwrap();
            let rel = (q.leaf_area() - a0).abs() / a0;
            assert!(rel < 1e-12, "level {k}: area off by {rel}");
            let direct: f64 = (0..q.leaves.len())
                .map(|i| {
                    crate::plant::polygon_area_centroid(q.leaf_polygon(i))
                        .0
                        .length()
                })
                .sum();
            assert!((direct - a0).abs() / a0 < 1e-12);
            assert!(q.leaves.len() < previous, "level {k}");
            assert!(q.branches.len() <= p.branches.len());
            previous = q.leaves.len();
        }
        assert!(level(&p, 2).unwrap().branches.len() < p.branches.len());
        assert_eq!(level(&p, 0).unwrap(), p);
        assert!(level(&p, 17).is_err());
    }

    #[test]
    fn a_thin_branch_drops_what_it_carries_whatever_the_order_of_the_parts() {
        // Children listed before their parents: trunk id 11 (r 0.1), on it a
        // twig id 10 (r 0.01), on that a limb id 12 (r 0.05). Level 1 drops
        // branches thinner than 2 x 0.01 m: the twig and so the limb it carries.
        use crate::plant::Branch;
        use glam::{DMat4, DVec3};
        let cone = |id: usize, parent: Option<usize>, z: f64, r: f64| Branch {
            id,
            parent,
            length: 0.5,
            base_radius: r,
            top_radius: r,
            transform: DMat4::from_translation(DVec3::new(0.0, 0.0, z)),
            bears_leaves: false,
            tree: 0,
        };
        let leaf = vec![
            DVec3::new(0.0, 0.0, 2.0),
            DVec3::new(0.1, 0.0, 2.0),
            DVec3::new(0.1, 0.1, 2.0),
            DVec3::new(0.0, 0.1, 2.0),
        ];
        let p = Plant::from_parts(
            leaf,
            4,
            None,
            None,
            Some(&[12]),
            vec![
                cone(12, Some(10), 1.5, 0.05),
                cone(10, Some(11), 1.0, 0.01),
                cone(11, None, 0.0, 0.1),
            ],
            None,
        )
        .unwrap();
        let q = level(&p, 1).unwrap();
        let ids: Vec<usize> = q.branches.iter().map(|b| b.id).collect();
        assert_eq!(ids, vec![11]);
        assert_eq!(q.leaves[0].branch, Some(11));
    }

    #[test]
    fn a_level_keeps_the_trees_it_leaves_empty() {
        // Two leafless one-branch trees: their only branches (radius 1 mm
        // and 1 m) are each its tree's thinnest, so level 1 drops both.
        let cone = |r: f64| super::super::Branch {
            id: 0,
            parent: None,
            length: 1.0,
            base_radius: r,
            top_radius: r,
            transform: crate::geometry::DMat4::IDENTITY,
            bears_leaves: false,
            tree: 0,
        };
        let tree = |r: f64| Plant::from_parts(Vec::new(), 4, None, None, None, vec![cone(r)], None);
        let (thin, thick) = (tree(0.001).unwrap(), tree(1.0).unwrap());
        let block = Plant::combine(&[
            (&thin, crate::geometry::DVec3::ZERO, 0.0),
            (&thick, crate::geometry::DVec3::X, 0.0),
        ])
        .unwrap();
        for k in [1, 12] {
            let q = level(&block, k).unwrap();
            assert!(q.branches.is_empty(), "level {k}");
            assert_eq!(q.trees(), 2, "level {k}");
            // And through the bytes a pickle stores.
            assert_eq!(Plant::from_bytes(&q.to_bytes()).unwrap().trees(), 2);
        }
        // Parts given with their count keep the indices: a leaf of tree 1
        // stays there (renumbered, it became tree 0 of 1); 3 is refused.
        let v = vec![
            crate::geometry::DVec3::ZERO,
            crate::geometry::DVec3::X,
            crate::geometry::DVec3::Y,
        ];
        let kept =
            Plant::from_parts(v.clone(), 3, None, Some(&[1]), None, vec![], Some(3)).unwrap();
        assert_eq!((kept.leaves[0].tree, kept.trees()), (1, 3));
        let again = Plant::from_parts(v.clone(), 3, None, Some(&[1]), None, vec![], None).unwrap();
        assert_eq!((again.leaves[0].tree, again.trees()), (0, 1));
        assert!(Plant::from_parts(v, 3, None, Some(&[3]), None, vec![], Some(3)).is_err());
    }
}
