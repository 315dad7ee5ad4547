//! A [`Plant`] as bytes and back, record for record: what pickling a plant
//! (and deep-copying it) stores in Python.
//!
//! The records are kept as they are, not rebuilt from the polygons: a
//! rebuild by [`Plant::from_parts`] renumbers trees and recomputes each
//! leaf's record, which is not the identity for every plant (a level of
//! detail of a block whose first tree lost all its branches and has no
//! leaves keeps its second tree's number 1, where `from_parts` makes it 0).
//!
//! Layout, little-endian: the magic `PPPLANT2`; the vertices per leaf and the
//! counts of leaves, branches and vertices, and the plant's
//! [`Plant::tree_count`] (u64; `PPPLANT1` states, without it, read as 0); each vertex (3 f64); each
//! leaf (centre and normal, 3 f64 each, area f64, branch id u64 with
//! `u64::MAX` for none, cluster and tree u64); each branch (id, parent as
//! the leaf's branch, length, base and top radius, the transform's 16
//! column-major f64, bears_leaves one byte, tree u64).

use super::{Branch, Leaf, Plant};
use crate::error::{Error, Result};
use crate::geometry::{DMat4, DVec3};

const MAGIC: &[u8; 8] = b"PPPLANT2";
/// The layout before [`Plant::tree_count`] was stored.
const MAGIC_1: &[u8; 8] = b"PPPLANT1";
const NONE: u64 = u64::MAX;
/// Bytes of a vertex, a leaf's and a branch's record.
const VERTEX_BYTES: usize = 3 * 8;
const LEAF_BYTES: usize = 7 * 8 + 3 * 8;
const BRANCH_BYTES: usize = 2 * 8 + 3 * 8 + 16 * 8 + 1 + 8;

fn put_u64(out: &mut Vec<u8>, x: u64) {
    out.extend_from_slice(&x.to_le_bytes());
}

fn put_f64s(out: &mut Vec<u8>, xs: &[f64]) {
    for x in xs {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

fn put_option(out: &mut Vec<u8>, x: Option<usize>) {
    put_u64(out, x.map_or(NONE, |x| x as u64));
}

/// Reads the bytes in order, refusing a short or malformed state.
struct Reader<'a> {
    bytes: &'a [u8],
}

fn damaged(why: impl std::fmt::Display) -> Error {
    Error::parameter("state", format!("not a plant's state: {why}"))
}

impl Reader<'_> {
    fn u64(&mut self) -> Result<u64> {
        let Some((head, rest)) = self.bytes.split_first_chunk::<8>() else {
            return Err(damaged("it ends too soon"));
        };
        self.bytes = rest;
        Ok(u64::from_le_bytes(*head))
    }

    fn f64(&mut self) -> Result<f64> {
        Ok(f64::from_bits(self.u64()?))
    }

    fn vec3(&mut self) -> Result<DVec3> {
        Ok(DVec3::new(self.f64()?, self.f64()?, self.f64()?))
    }

    fn usize(&mut self) -> Result<usize> {
        usize::try_from(self.u64()?).map_err(|_| damaged("a count or index past usize"))
    }

    fn option(&mut self) -> Result<Option<usize>> {
        match self.u64()? {
            NONE => Ok(None),
            x => usize::try_from(x)
                .map(Some)
                .map_err(|_| damaged("an id past usize")),
        }
    }

    fn byte(&mut self) -> Result<u8> {
        let Some((&b, rest)) = self.bytes.split_first() else {
            return Err(damaged("it ends too soon"));
        };
        self.bytes = rest;
        Ok(b)
    }
}

impl Plant {
    /// The plant as bytes, every record as it is (see the module's layout).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(MAGIC);
        put_u64(&mut out, self.vertices_per_leaf as u64);
        put_u64(&mut out, self.leaves.len() as u64);
        put_u64(&mut out, self.branches.len() as u64);
        put_u64(&mut out, self.leaf_vertices.len() as u64);
        put_u64(&mut out, self.tree_count as u64);
        for v in &self.leaf_vertices {
            put_f64s(&mut out, &v.to_array());
        }
        for l in &self.leaves {
            put_f64s(&mut out, &l.center.to_array());
            put_f64s(&mut out, &l.normal.to_array());
            put_f64s(&mut out, &[l.area]);
            put_option(&mut out, l.branch);
            put_u64(&mut out, l.cluster as u64);
            put_u64(&mut out, l.tree as u64);
        }
        for b in &self.branches {
            put_u64(&mut out, b.id as u64);
            put_option(&mut out, b.parent);
            put_f64s(&mut out, &[b.length, b.base_radius, b.top_radius]);
            put_f64s(&mut out, &b.transform.to_cols_array());
            out.push(u8::from(b.bears_leaves));
            put_u64(&mut out, b.tree as u64);
        }
        out
    }

    /// The plant [`Plant::to_bytes`] wrote, bit for bit; bytes it did not
    /// write (another magic, counts that do not match, bytes left over)
    /// raise a parameter error naming `state`.
    pub fn from_bytes(bytes: &[u8]) -> Result<Plant> {
        let (rest, counted) = match (bytes.strip_prefix(MAGIC), bytes.strip_prefix(MAGIC_1)) {
            (Some(rest), _) => (rest, true),
            (None, Some(rest)) => (rest, false),
            (None, None) => return Err(damaged("it does not start with the magic PPPLANT2")),
        };
        let mut r = Reader { bytes: rest };
        let vertices_per_leaf = r.usize()?;
        let (leaves, branches) = (r.usize()?, r.usize()?);
        let vertices = r.usize()?;
        let tree_count = if counted { r.usize()? } else { 0 };
        if leaves.checked_mul(vertices_per_leaf) != Some(vertices) {
            return Err(damaged(format!(
                "{vertices} vertices for {leaves} leaves of {vertices_per_leaf}"
            )));
        }
        let need = [
            (vertices, VERTEX_BYTES),
            (leaves, LEAF_BYTES),
            (branches, BRANCH_BYTES),
        ]
        .iter()
        .try_fold(0usize, |sum, &(n, size)| {
            sum.checked_add(n.checked_mul(size)?)
        });
        if need != Some(r.bytes.len()) {
            return Err(damaged(format!(
                "{} bytes for {vertices} vertices, {leaves} leaves and {branches} branches",
                r.bytes.len()
            )));
        }
        let leaf_vertices = (0..vertices).map(|_| r.vec3()).collect::<Result<_>>()?;
        let leaves = (0..leaves).map(|_| leaf(&mut r)).collect::<Result<_>>()?;
        let branches = (0..branches)
            .map(|_| branch(&mut r))
            .collect::<Result<_>>()?;
        Ok(Plant {
            branches,
            leaves,
            vertices_per_leaf,
            leaf_vertices,
            tree_count: 0,
        }
        .keep_trees(tree_count))
    }
}

/// Reads one leaf record.
fn leaf(r: &mut Reader<'_>) -> Result<Leaf> {
    Ok(Leaf {
        center: r.vec3()?,
        normal: r.vec3()?,
        area: r.f64()?,
        branch: r.option()?,
        cluster: r.usize()?,
        tree: r.usize()?,
    })
}

/// Reads one branch record.
fn branch(r: &mut Reader<'_>) -> Result<Branch> {
    let id = r.usize()?;
    let parent = r.option()?;
    let (length, base_radius, top_radius) = (r.f64()?, r.f64()?, r.f64()?);
    let mut cols = [0.0; 16];
    for c in &mut cols {
        *c = r.f64()?;
    }
    let bears_leaves = match r.byte()? {
        0 => false,
        1 => true,
        b => return Err(damaged(format!("bears_leaves byte {b}"))),
    };
    Ok(Branch {
        id,
        parent,
        length,
        base_radius,
        top_radius,
        transform: DMat4::from_cols_array(&cols),
        bears_leaves,
        tree: r.usize()?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grown plant with branches and leaves.
    fn grown() -> Plant {
        let text = "depth: 4\naxiom: A(1)\n\
                    A(s) -> F(s) [&(40) L(0.2, 0.1) A(s * 0.7)] /(137) [^(30) A(s * 0.6) L]\n";
        Plant::from_lsystem(text, 7, None).unwrap()
    }

    #[test]
    fn a_plant_comes_back_from_its_bytes_bit_for_bit() {
        let p = grown();
        assert!(!p.leaves.is_empty() && !p.branches.is_empty());
        let back = Plant::from_bytes(&p.to_bytes()).unwrap();
        assert_eq!(back, p);
        // Every float bit for bit (PartialEq would take -0.0 for 0.0).
        let bits = |q: &Plant| -> Vec<u64> {
            let leaves = q.leaves.iter().flat_map(|l| {
                [l.center.to_array(), l.normal.to_array(), [l.area, 0.0, 0.0]].concat()
            });
            let branches = q.branches.iter().flat_map(|b| b.transform.to_cols_array());
            let vertices = q.leaf_vertices.iter().flat_map(|v| v.to_array());
            leaves
                .chain(branches)
                .chain(vertices)
                .map(f64::to_bits)
                .collect()
        };
        assert_eq!(bits(&back), bits(&p));
        // A state of the layout before the tree count (PPPLANT1: no count
        // after the vertices' count) reads as the same plant.
        let new = p.to_bytes();
        let old = [b"PPPLANT1".as_slice(), &new[8..40], &new[48..]].concat();
        assert_eq!(Plant::from_bytes(&old).unwrap(), p);
    }

    #[test]
    fn bytes_it_did_not_write_are_refused() {
        let bytes = grown().to_bytes();
        for bad in [
            &bytes[..bytes.len() - 1],
            &bytes[1..],
            &[bytes.as_slice(), &[0]].concat()[..],
            &bytes[..MAGIC.len() + 16],
        ] {
            let err = Plant::from_bytes(bad).unwrap_err();
            assert!(
                err.to_string().starts_with("state: not a plant's state"),
                "{err}"
            );
        }
    }
}
