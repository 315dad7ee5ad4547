//! Bindings of `polarplane_core::plant`: L-system plants, leaves, levels of detail.
//!
//! `PlantCore` holds a core `Plant`; `arrays()` copies it out as numpy arrays
//! for `polarplane.plant.Plant`, which owns the public API.

use std::collections::BTreeMap;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use polarplane_core::geometry::{DMat4, DVec3};
use polarplane_core::plant::{derive, lod, usable_leaves, Branch, Grammar, Plant};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use crate::errors::PyResultExt;

/// Ctrl-C: long derivations ask Python for pending signals now and then.
fn interrupted() -> bool {
    Python::attach(|py| py.check_signals().is_err())
}

/// A plant of the core: branches, leaves and clusters.
#[pyclass(module = "polarplane._core", frozen)]
pub struct PlantCore {
    plant: Plant,
}

fn reshape<'py>(
    py: Python<'py>,
    v: Vec<f64>,
    shape: Vec<usize>,
) -> PyResult<Bound<'py, numpy::PyArrayDyn<f64>>> {
    PyArray1::from_vec(py, v).reshape(shape)
}

/// The vertices of (L, K, 3) polygons [m], flattened, and K.
fn polygons(vertices: &PyReadonlyArray3<'_, f64>) -> PyResult<(Vec<DVec3>, usize)> {
    let a = vertices.as_array();
    let (_, k, d) = a.dim();
    if d != 3 {
        return polarplane_core::Result::Err(polarplane_core::Error::parameter(
            "leaves",
            format!("must have shape (L, K, 3), got last axis {d}"),
        ))
        .py_err();
    }
    let v = a
        .outer_iter()
        .flat_map(|leaf| {
            leaf.outer_iter()
                .map(|p| DVec3::new(p[0], p[1], p[2]))
                .collect::<Vec<_>>()
        })
        .collect();
    Ok((v, k))
}

#[pymethods]
impl PlantCore {
    /// Derives `.lsys` text with `seed` and interprets it with the turtle;
    /// Ctrl-C stops a long derivation (KeyboardInterrupt).
    #[staticmethod]
    #[pyo3(signature = (text, seed, max_modules=None))]
    fn from_lsystem(
        py: Python<'_>,
        text: &str,
        seed: u64,
        max_modules: Option<usize>,
    ) -> PyResult<Self> {
        let plant = py
            .detach(|| {
                let grammar = Grammar::parse(text)?;
                Plant::from_grammar_interruptible(&grammar, seed, max_modules, &interrupted)
            })
            .py_err()?;
        Ok(PlantCore { plant })
    }

    /// Leaves only, from (L, K, 3) polygons [m] and optional (L,) cluster
    /// and tree labels.
    #[staticmethod]
    #[pyo3(signature = (vertices, clusters=None, trees=None))]
    fn from_leaves(
        vertices: PyReadonlyArray3<'_, f64>,
        clusters: Option<PyReadonlyArray1<'_, i64>>,
        trees: Option<PyReadonlyArray1<'_, i64>>,
    ) -> PyResult<Self> {
        let (v, k) = polygons(&vertices)?;
        let labels: Option<Vec<i64>> = clusters.map(|c| c.as_array().to_vec());
        let trees: Option<Vec<i64>> = trees.map(|t| t.as_array().to_vec());
        let plant =
            Plant::from_leaves_in_trees(v, k, labels.as_deref(), trees.as_deref()).py_err()?;
        Ok(PlantCore { plant })
    }

    /// A plant from its parts (see `Plant::from_parts`): (L, K, 3) leaf
    /// polygons [m] (L may be 0), optional (L,) cluster and tree labels and
    /// branch id per leaf (-1: none), and the branch records as
    /// `arrays()` gives them (ids, parent ids with -1 for none, lengths and
    /// radii [m], row-major (B, 4, 4) transforms, bears_leaves, tree labels);
    /// with `tree_count`, the tree labels are the trees' indices, kept.
    #[staticmethod]
    #[pyo3(signature = (vertices, clusters, trees, leaf_branch, ids, parents, lengths, base_radii, top_radii, transforms, bears_leaves, branch_tree, tree_count=None))]
    #[allow(clippy::too_many_arguments)]
    fn from_parts(
        vertices: PyReadonlyArray3<'_, f64>,
        clusters: Option<PyReadonlyArray1<'_, i64>>,
        trees: Option<PyReadonlyArray1<'_, i64>>,
        leaf_branch: Option<PyReadonlyArray1<'_, i64>>,
        ids: PyReadonlyArray1<'_, i64>,
        parents: PyReadonlyArray1<'_, i64>,
        lengths: PyReadonlyArray1<'_, f64>,
        base_radii: PyReadonlyArray1<'_, f64>,
        top_radii: PyReadonlyArray1<'_, f64>,
        transforms: PyReadonlyArray3<'_, f64>,
        bears_leaves: PyReadonlyArray1<'_, bool>,
        branch_tree: PyReadonlyArray1<'_, i64>,
        tree_count: Option<usize>,
    ) -> PyResult<Self> {
        let (v, k) = polygons(&vertices)?;
        let b = ids.len()?;
        let m = transforms.as_array();
        let sizes = [
            parents.len()?,
            lengths.len()?,
            base_radii.len()?,
            top_radii.len()?,
            bears_leaves.len()?,
            branch_tree.len()?,
        ];
        let fail = |message: String| {
            polarplane_core::Result::<Self>::Err(polarplane_core::Error::parameter(
                "branches", message,
            ))
            .py_err()
        };
        if sizes.iter().any(|&n| n != b) || m.dim() != (b, 4, 4) {
            return fail(format!(
                "needs B values of each field and (B, 4, 4) transforms for B = {b} ids, got {sizes:?} and {:?}",
                m.dim()
            ));
        }
        let (ids, parents, trees_of) = (ids.as_array(), parents.as_array(), branch_tree.as_array());
        let (lengths, r0, r1) = (
            lengths.as_array(),
            base_radii.as_array(),
            top_radii.as_array(),
        );
        let bears = bears_leaves.as_array();
        let mut branches = Vec::with_capacity(b);
        for i in 0..b {
            let (Ok(id), Ok(tree)) = (usize::try_from(ids[i]), usize::try_from(trees_of[i])) else {
                return fail(format!(
                    "branch {i}: its id ({}) and tree ({}) must not be negative",
                    ids[i], trees_of[i]
                ));
            };
            let parent = match parents[i] {
                -1 => None,
                p => match usize::try_from(p) {
                    Ok(p) => Some(p),
                    Err(_) => return fail(format!("branch {i}: parent id {p} (-1: none)")),
                },
            };
            let mut cols = [0.0; 16];
            for c in 0..4 {
                for r in 0..4 {
                    cols[4 * c + r] = m[[i, r, c]];
                }
            }
            branches.push(Branch {
                id,
                parent,
                length: lengths[i],
                base_radius: r0[i],
                top_radius: r1[i],
                transform: DMat4::from_cols_array(&cols),
                bears_leaves: bears[i],
                tree,
            });
        }
        let labels: Option<Vec<i64>> = clusters.map(|c| c.as_array().to_vec());
        let trees: Option<Vec<i64>> = trees.map(|t| t.as_array().to_vec());
        let bearers: Option<Vec<i64>> = leaf_branch.map(|l| l.as_array().to_vec());
        let plant = Plant::from_parts(
            v,
            k,
            labels.as_deref(),
            trees.as_deref(),
            bearers.as_deref(),
            branches,
            tree_count,
        )
        .py_err()?;
        Ok(PlantCore { plant })
    }

    /// (L,) whether each of the (L, K, 3) polygons [m] is a leaf `from_leaves`
    /// accepts (finite, nonzero area, flat, convex, winding once).
    #[staticmethod]
    fn usable_leaves<'py>(
        py: Python<'py>,
        vertices: PyReadonlyArray3<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let (v, k) = polygons(&vertices)?;
        if k < 3 {
            // No polygon: none of them is a leaf (and chunks of 0 would lose L).
            return Ok(PyArray1::from_vec(
                py,
                vec![false; vertices.as_array().dim().0],
            ));
        }
        Ok(PyArray1::from_vec(py, usable_leaves(&v, k)))
    }

    /// Several plants as one: `parts[i]` turned by `yaws[i]` [rad] about the
    /// vertical axis through its origin, then moved by `offsets[i]` [m]
    /// (see `Plant::combine`).
    #[staticmethod]
    fn combine(
        parts: Vec<PyRef<'_, PlantCore>>,
        offsets: PyReadonlyArray2<'_, f64>,
        yaws: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Self> {
        let (o, y) = (offsets.as_array(), yaws.as_array());
        if o.dim() != (parts.len(), 3) || y.len() != parts.len() {
            return polarplane_core::Result::Err(polarplane_core::Error::parameter(
                "plants",
                format!(
                    "needs an (N, 3) offset and N rotations for N = {} plants, got {:?} and {}",
                    parts.len(),
                    o.dim(),
                    y.len()
                ),
            ))
            .py_err();
        }
        let list: Vec<(&Plant, DVec3, f64)> = parts
            .iter()
            .enumerate()
            .map(|(i, p)| (&p.plant, DVec3::new(o[[i, 0]], o[[i, 1]], o[[i, 2]]), y[i]))
            .collect();
        let plant = Plant::combine(&list).py_err()?;
        Ok(PlantCore { plant })
    }

    /// Level of detail `k` (0 = this plant).
    fn level(&self, py: Python<'_>, k: usize) -> PyResult<Self> {
        let plant = py.detach(|| lod::level(&self.plant, k)).py_err()?;
        Ok(PlantCore { plant })
    }

    /// The plant that `__reduce__`'s bytes hold, record for record
    /// (`Plant::from_bytes`).
    #[staticmethod]
    fn from_state(state: &[u8]) -> PyResult<Self> {
        let plant = Plant::from_bytes(state).py_err()?;
        Ok(PlantCore { plant })
    }

    /// Pickling (and `copy.deepcopy`): `from_state` and the plant's bytes,
    /// which give back every record bit for bit.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        let py = slf.py();
        let bytes = PyBytes::new(py, &slf.get().plant.to_bytes());
        Ok((slf.get_type().getattr("from_state")?, (bytes,)))
    }

    /// Every array of the plant, by name (see `polarplane.plant.Plant`).
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = &self.plant;
        let d = PyDict::new(py);
        let l = p.leaves.len();
        let k = p.vertices_per_leaf;
        let flat = |vs: &mut dyn Iterator<Item = DVec3>| -> Vec<f64> {
            vs.flat_map(|v| [v.x, v.y, v.z]).collect()
        };
        d.set_item(
            "leaf_vertices",
            reshape(
                py,
                flat(&mut p.leaf_vertices.iter().copied()),
                vec![l, k, 3],
            )?,
        )?;
        d.set_item(
            "leaf_normals",
            reshape(py, flat(&mut p.leaves.iter().map(|x| x.normal)), vec![l, 3])?,
        )?;
        d.set_item(
            "leaf_centers",
            reshape(py, flat(&mut p.leaves.iter().map(|x| x.center)), vec![l, 3])?,
        )?;
        d.set_item(
            "leaf_areas",
            PyArray1::from_vec(py, p.leaves.iter().map(|x| x.area).collect()),
        )?;
        let opt = |b: Option<usize>| b.map_or(-1, |b| b as i64);
        d.set_item(
            "leaf_branch",
            PyArray1::from_vec(py, p.leaves.iter().map(|x| opt(x.branch)).collect()),
        )?;
        d.set_item(
            "leaf_cluster",
            PyArray1::from_vec(py, p.leaves.iter().map(|x| x.cluster as i64).collect()),
        )?;
        d.set_item(
            "leaf_tree",
            PyArray1::from_vec(py, p.leaves.iter().map(|x| x.tree as i64).collect()),
        )?;
        d.set_item("trees", p.trees())?;
        let b = &p.branches;
        d.set_item(
            "branch_ids",
            PyArray1::from_vec(py, b.iter().map(|x| x.id as i64).collect()),
        )?;
        d.set_item(
            "branch_parents",
            PyArray1::from_vec(py, b.iter().map(|x| opt(x.parent)).collect()),
        )?;
        d.set_item(
            "branch_lengths",
            PyArray1::from_vec(py, b.iter().map(|x| x.length).collect()),
        )?;
        d.set_item(
            "branch_base_radii",
            PyArray1::from_vec(py, b.iter().map(|x| x.base_radius).collect()),
        )?;
        d.set_item(
            "branch_top_radii",
            PyArray1::from_vec(py, b.iter().map(|x| x.top_radius).collect()),
        )?;
        // Row-major 4x4: element [r][c] = column c, row r of the glam matrix.
        let mats: Vec<f64> = b
            .iter()
            .flat_map(|x| {
                let c = x.transform.to_cols_array_2d();
                (0..4).flat_map(move |r| (0..4).map(move |col| c[col][r]))
            })
            .collect();
        d.set_item("branch_transforms", reshape(py, mats, vec![b.len(), 4, 4])?)?;
        d.set_item(
            "branch_tree",
            PyArray1::from_vec(py, b.iter().map(|x| x.tree as i64).collect()),
        )?;
        d.set_item(
            "branch_bears_leaves",
            PyArray1::from_vec(py, b.iter().map(|x| x.bears_leaves).collect()),
        )?;
        let clusters = p.clusters();
        let n = clusters.len();
        d.set_item(
            "cluster_min",
            reshape(py, flat(&mut clusters.iter().map(|c| c.min)), vec![n, 3])?,
        )?;
        d.set_item(
            "cluster_max",
            reshape(py, flat(&mut clusters.iter().map(|c| c.max)), vec![n, 3])?,
        )?;
        d.set_item(
            "cluster_sizes",
            PyArray1::from_vec(py, clusters.iter().map(|c| c.leaves as i64).collect()),
        )?;
        d.set_item(
            "cluster_branch",
            PyArray1::from_vec(py, clusters.iter().map(|c| opt(c.branch)).collect()),
        )?;
        Ok(d)
    }
}

/// The module string of `.lsys` text after `depth` steps (the grammar's own
/// depth if None), e.g. "F(1)[+A(0.5)]"; for tests and debugging.
#[pyfunction]
#[pyo3(signature = (text, seed, depth=None, max_modules=None))]
fn lsystem_derive(
    py: Python<'_>,
    text: &str,
    seed: u64,
    depth: Option<usize>,
    max_modules: Option<usize>,
) -> PyResult<String> {
    py.detach(|| {
        let g = Grammar::parse(text)?;
        Ok(derive::derive_interruptible(&g, seed, depth, max_modules, &interrupted)?.to_text())
    })
    .py_err()
}

/// Counts of each module symbol in the derived string, cheaper than the text,
/// by symbol in byte order (a `BTreeMap`: the same dict order in every
/// process, where a `HashMap`'s was seeded anew per process).
#[pyfunction]
#[pyo3(signature = (text, seed, depth=None, max_modules=None))]
fn lsystem_symbol_counts(
    py: Python<'_>,
    text: &str,
    seed: u64,
    depth: Option<usize>,
    max_modules: Option<usize>,
) -> PyResult<BTreeMap<String, usize>> {
    py.detach(|| {
        let g = Grammar::parse(text)?;
        let s = derive::derive_interruptible(&g, seed, depth, max_modules, &interrupted)?;
        let mut counts: BTreeMap<String, usize> = BTreeMap::new();
        for &c in &s.symbols {
            *counts.entry((c as char).to_string()).or_default() += 1;
        }
        Ok(counts)
    })
    .py_err()
}

/// Adds `PlantCore`, the L-system functions and `MAX_MODULES` (the largest
/// `max_modules` a derivation takes) to `_core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PlantCore>()?;
    m.add("MAX_MODULES", polarplane_core::plant::grammar::MAX_MODULES)?;
    m.add_function(wrap_pyfunction!(lsystem_derive, m)?)?;
    m.add_function(wrap_pyfunction!(lsystem_symbol_counts, m)?)?;
    Ok(())
}
