"""Plants and trees: random L-systems, leaf meshes, clusters and levels of detail.

The paper (§4) lights "multiresolution plant and tree models based on random
L-systems": for each branch it stores an identifier, a truncated cone (length
and cap radii), the transform placing it in the tree and whether it bears
leaves; for each leaf its position, normal and vertices; leaves are grouped in
clusters by branch, each with a bounding box. :class:`Plant` holds exactly that
as plain numpy arrays, so the visibility and rendering code consumes them
directly.

A plant comes from an L-system in the project's ``.lsys`` format
(``docs/lsystem.md``; :meth:`Plant.from_lsystem`, :func:`tree` for the presets
in ``polarplane/presets/``), from leaf polygons (:meth:`Plant.from_leaves`) or
from a mesh file (:meth:`Plant.load`, ``.obj`` ``.ply`` ``.glb``; see
:mod:`polarplane.mesh_io`). Several plants make one with
:meth:`Plant.combine` (each turned and moved; :attr:`Plant.leaf_tree` tells
them apart), and :func:`orchard` plants a block of preset trees, so that a
leaf is shaded by the neighbouring trees too. The derivation and the turtle run in the Rust core
(``crates/polarplane-core/src/plant/``) and are deterministic: the same grammar
and seed give the same plant bit for bit.

Frame: x east, y north, z up [m]; an L-system's trunk grows along +z from the
origin on the ground.
"""

from __future__ import annotations

import dataclasses
import difflib
import warnings
from collections.abc import Callable, Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _core
from ._checks import FixedInputs, flag, number, whole
from .errors import GeometryError, ParameterError

__all__ = [
    "MAX_ORCHARD_TREES",
    "Clusters",
    "Plant",
    "PlantStats",
    "orchard",
    "preset_text",
    "presets",
    "read_grammar",
    "tree",
]


def _preset_folder() -> Any:
    # A data folder, not a subpackage, so that ``pp.presets`` stays the function.
    return resources.files("polarplane").joinpath("presets")


def presets() -> list[str]:
    """The names of the preset plants (``polarplane/presets/<name>.lsys``), sorted."""
    folder = _preset_folder()
    return sorted(
        p.name.removesuffix(".lsys") for p in folder.iterdir() if p.name.endswith(".lsys")
    )


def preset_text(name: str) -> str:
    """The ``.lsys`` text of preset ``name``; unknown names raise ParameterError listing them."""
    names = presets()
    if name not in names:
        near = difflib.get_close_matches(str(name), names, n=1, cutoff=0.6)
        hint = f"; did you mean {near[0]!r}?" if near else ""
        raise ParameterError(
            f"preset: unknown tree {name!r}; the presets are {', '.join(names)}{hint}"
        )
    return _preset_folder().joinpath(f"{name}.lsys").read_text(encoding="utf-8")


def read_grammar(path: str | Path, name: str = "grammar") -> str:
    """The text of the ``.lsys`` file ``path`` (UTF-8); a file that cannot be
    read, or is not UTF-8 text, raises ParameterError naming option ``name``."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError as err:
        raise ParameterError(f"{name}: cannot read {str(path)!r}: {err.strerror or err}") from None
    except UnicodeDecodeError as err:
        raise ParameterError(
            f"{name}: {str(path)!r} is not UTF-8 text (byte 0x{err.object[err.start]:02x} at "
            f"position {err.start}); an .lsys grammar is a text file (docs/lsystem.md)"
        ) from None


@dataclasses.dataclass(frozen=True)
class Clusters:
    """Clusters of leaves (the paper groups leaves by branch), one row each.

    Attributes:
        bbox_min, bbox_max: (C, 3) corners of each cluster's axis-aligned bounding box [m].
        sizes: (C,) number of leaves.
        branch: (C,) id of the branch whose leaves these are (-1 when unknown).
    """

    bbox_min: NDArray[np.float64]
    bbox_max: NDArray[np.float64]
    sizes: NDArray[np.int64]
    branch: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.sizes)


@dataclasses.dataclass(frozen=True)
class PlantStats:
    """Summary of a plant.

    Attributes:
        leaves: number of leaves.
        branches: number of branch segments.
        clusters: number of leaf clusters (groups of leaves on one twig or mesh object).
        leaf_area_m2: total one-sided leaf area [m^2].
        height_m: highest point of leaves and branches above the ground [m].
        crown_min, crown_max: (3,) corners of the leaves' bounding box [m].
    """

    leaves: int
    branches: int
    clusters: int
    leaf_area_m2: float
    height_m: float
    crown_min: NDArray[np.float64]
    crown_max: NDArray[np.float64]


def _frozen(a: NDArray[Any]) -> NDArray[Any]:
    a.flags.writeable = False
    return a


#: The keys :meth:`Plant.from_leaves` takes in ``branches``.
BRANCH_FIELDS = (
    "base",
    "top",
    "transform",
    "length",
    "base_radius",
    "top_radius",
    "id",
    "parent",
    "tree",
    "bears_leaves",
)


#: The core's eight branch arrays (:func:`_branch_fields`).
_BranchArrays = tuple[Any, Any, Any, Any, Any, Any, Any, Any]


def _branch_fields(branches: Mapping[str, Any], bearers: NDArray[np.int64] | None) -> _BranchArrays:
    """The core's branch arrays (ids, parents, lengths, base and top radii,
    transforms, bears_leaves, trees) from :meth:`Plant.from_leaves`'s
    ``branches`` mapping (see there)."""
    if not isinstance(branches, Mapping):
        raise ParameterError(
            f"branches: must be a mapping of arrays, got {type(branches).__name__}"
        )
    unknown = sorted(set(branches) - set(BRANCH_FIELDS))
    if unknown:
        raise ParameterError(
            f"branches: unknown field(s) {unknown}; known: {', '.join(BRANCH_FIELDS)}"
        )

    def field(name: str, width: tuple[int, ...] = (), dtype: Any = np.float64) -> Any:
        try:
            a = np.asarray(branches[name], dtype=np.float64 if dtype is np.float64 else None)
        except (TypeError, ValueError):
            raise ParameterError(f"branches: {name!r} must be numbers") from None
        if a.ndim != 1 + len(width) or a.shape[1:] != width:
            shape = ", ".join(["B", *map(str, width)])
            raise ParameterError(f"branches: {name!r} must have shape ({shape}), got {a.shape}")
        if dtype is np.int64 and not np.issubdtype(a.dtype, np.integer):
            raise ParameterError(f"branches: {name!r} must be integers, got {a.dtype}")
        return np.ascontiguousarray(a, dtype=dtype)

    if "transform" in branches:
        if {"base", "top"} & set(branches) or "length" not in branches:
            raise ParameterError("branches: give 'transform' with 'length', or 'base' and 'top'")
        transforms, lengths = field("transform", (4, 4)), field("length")
    elif {"base", "top"} <= set(branches) and "length" not in branches:
        base, top = field("base", (3,)), field("top", (3,))
        if len(top) != len(base):
            raise ParameterError(f"branches: {len(base)} bases but {len(top)} tops")
        bad = np.flatnonzero(~(np.isfinite(base).all(axis=1) & np.isfinite(top).all(axis=1)))
        if len(bad):
            raise GeometryError(f"branch {int(bad[0])}: its base or top is not finite")
        with np.errstate(over="ignore"):
            axis = top - base
            lengths = np.linalg.norm(axis, axis=1)
        huge = np.flatnonzero(~np.isfinite(lengths))
        if len(huge):
            raise GeometryError(
                f"branch {int(huge[0])}: its length is too large to represent "
                "(are its coordinates in metres?)"
            )
        short = np.flatnonzero(~(lengths > 0))
        if len(short):
            raise GeometryError(
                f"branch {int(short[0])}: its top is its base (length {lengths[short[0]]} m); "
                "a branch needs a positive length"
            )
        h = axis / lengths[:, None]
        l_axis, u_axis = _core.tangent_frames(np.ascontiguousarray(h))
        transforms = np.zeros((len(base), 4, 4))
        transforms[:, :3, 0], transforms[:, :3, 1], transforms[:, :3, 2] = l_axis, u_axis, h
        transforms[:, :3, 3], transforms[:, 3, 3] = base, 1.0
    else:
        raise ParameterError(
            "branches: give 'base' and 'top' (B, 3) [m], or 'transform' and 'length'"
        )
    if "base_radius" not in branches:
        raise ParameterError("branches: needs 'base_radius' (B,) [m]")
    b = len(lengths)
    base_r = field("base_radius")
    top_r = field("top_radius") if "top_radius" in branches else base_r.copy()
    ids = field("id", dtype=np.int64) if "id" in branches else np.arange(b, dtype=np.int64)
    parents = field("parent", dtype=np.int64) if "parent" in branches else np.full(b, -1, np.int64)
    trees = field("tree", dtype=np.int64) if "tree" in branches else np.zeros(b, np.int64)
    if "bears_leaves" in branches:
        bears = field("bears_leaves", dtype=np.bool_)
    else:
        bears = np.isin(ids, bearers) if bearers is not None else np.zeros(b, dtype=np.bool_)
    sizes = {len(a) for a in (transforms, base_r, top_r, ids, parents, trees, bears)}
    if sizes != {b}:
        raise ParameterError(
            f"branches: every field needs one row per branch, got lengths {sorted(sizes | {b})}"
        )
    return (ids, parents, lengths, base_r, top_r, transforms, bears, trees)


class Plant(FixedInputs):
    """Branches and leaves of a plant, as numpy arrays in metres (z up).

    Make one with :meth:`from_lsystem`, :func:`tree`, :meth:`from_leaves` or
    :meth:`load`. Every array is read-only.

    Attributes (L leaves of K vertices, B branches):
        leaf_vertices: (L, K, 3) polygon vertices [m], counter-clockwise seen
            from the front (K = 4 for L-system leaves).
        leaf_normals: (L, 3) unit normals of the front faces (from vertex order).
        leaf_centers: (L, 3) area-weighted centroids [m].
        leaf_areas: (L,) one-sided areas [m^2].
        leaf_branch: (L,) id of the bearing branch (-1 if none, as for meshes).
        leaf_cluster: (L,) index into :attr:`clusters`.
        leaf_tree: (L,) which plant of a group made by :meth:`combine` (or
            :func:`orchard`) each leaf belongs to; 0 for a plant on its own.
        branch_ids: (B,) identifiers (kept across levels of detail).
        branch_parents: (B,) id of the branch each grows from (-1 for the root).
        branch_lengths: (B,) cone lengths [m].
        branch_base_radii, branch_top_radii: (B,) cone cap radii [m].
        branch_transforms: (B, 4, 4) local-to-world matrices; the cone runs
            along local +z from z = 0 to z = length.
        branch_bears_leaves: (B,) whether any leaf hangs on the branch.
        branch_tree: (B,) the tree of each branch, as ``leaf_tree``.
        clusters: the leaf clusters (:class:`Clusters`: per cluster its
            bounding box [m], leaf count and branch id).
        source: what made the plant (preset name, "lsystem", a file, "leaves";
            for :func:`orchard` the block's trees, spacing, rows and turns).
        seed: the L-system seed, or None.

    The geometry is fixed once made (the arrays above and :attr:`clusters`:
    setting one raises AttributeError), as the occlusion masks and daylight
    coefficients kept on the plant (``illuminate``'s ``reuse_masks``) are
    those of its leaves and branches; ``source`` and ``seed``, which only
    name what made it, may be set. A plant pickles and copies (``pickle``,
    ``copy.deepcopy``; so a process pool can be sent one) bit for bit,
    without the masks and coefficients kept on it (docs/lsystem.md).
    """

    #: The geometry, fixed once made: the core plant and the arrays made from
    #: it. A subclass's own attributes (set before or after ``__init__``) stay
    #: free; one of these names stays fixed even when a subclass set it first.
    _fixed = frozenset(
        "_core _trees clusters leaf_vertices leaf_normals leaf_centers leaf_areas leaf_branch "
        "leaf_cluster leaf_tree branch_ids branch_parents branch_lengths branch_base_radii "
        "branch_top_radii branch_transforms branch_bears_leaves branch_tree".split()
    )

    #: What ``illuminate`` keeps on a plant (masks, daylight coefficients and
    #: their lock), left out of a pickle or copy, which starts without them.
    _caches = frozenset(("_mask_cache", "_mask_lock", "_light_unkept"))

    def __init__(self, core: _core.PlantCore, source: str = "", seed: int | None = None):
        self._core = core
        self.source = source
        self.seed = seed
        a = core.arrays()
        self.leaf_vertices: NDArray[np.float64] = _frozen(a["leaf_vertices"])
        self.leaf_normals: NDArray[np.float64] = _frozen(a["leaf_normals"])
        self.leaf_centers: NDArray[np.float64] = _frozen(a["leaf_centers"])
        self.leaf_areas: NDArray[np.float64] = _frozen(a["leaf_areas"])
        self.leaf_branch: NDArray[np.int64] = _frozen(a["leaf_branch"])
        self.leaf_cluster: NDArray[np.int64] = _frozen(a["leaf_cluster"])
        self.leaf_tree: NDArray[np.int64] = _frozen(a["leaf_tree"])
        self.branch_tree: NDArray[np.int64] = _frozen(a["branch_tree"])
        self._trees = int(a["trees"])
        self.branch_ids: NDArray[np.int64] = _frozen(a["branch_ids"])
        self.branch_parents: NDArray[np.int64] = _frozen(a["branch_parents"])
        self.branch_lengths: NDArray[np.float64] = _frozen(a["branch_lengths"])
        self.branch_base_radii: NDArray[np.float64] = _frozen(a["branch_base_radii"])
        self.branch_top_radii: NDArray[np.float64] = _frozen(a["branch_top_radii"])
        self.branch_transforms: NDArray[np.float64] = _frozen(a["branch_transforms"])
        self.branch_bears_leaves: NDArray[np.bool_] = _frozen(a["branch_bears_leaves"])
        self.clusters = Clusters(
            bbox_min=_frozen(a["cluster_min"]),
            bbox_max=_frozen(a["cluster_max"]),
            sizes=_frozen(a["cluster_sizes"]),
            branch=_frozen(a["cluster_branch"]),
        )
        self._made(self._fixed | Plant._fixed)  # a subclass's _fixed adds to the geometry

    def _state_skips(self) -> frozenset[str]:
        """Beside the caches, the geometry (made again from the core) and the
        mark of a made plant (``__init__`` makes it again)."""
        return super()._state_skips() | self._fixed | {"_fixed", "_inputs_fixed"}

    def __getstate__(self) -> dict[str, Any]:
        """What pickling and ``copy`` keep: the core plant, whose pickle holds
        every record bit for bit, ``source``, ``seed`` and a subclass's own
        attributes; not the arrays made from the core, nor the caches
        (:attr:`_caches`: a pickled or copied plant starts without them)."""
        state = super().__getstate__()
        state["_core"] = self._core
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """The plant of :meth:`__getstate__`'s ``state``: its arrays made anew
        from the core, read-only and fixed as a new plant's."""
        super().__setstate__({k: v for k, v in state.items() if k not in Plant._fixed})
        Plant.__init__(self, state["_core"], state.get("source", ""), state.get("seed"))

    # --- making plants ---

    @classmethod
    def from_lsystem(cls, text: str, seed: int = 1, max_modules: int | None = None) -> Plant:
        """Derives the ``.lsys`` grammar ``text`` with ``seed`` and interprets it in 3D.

        Lengths and radii in the grammar are metres [m] (docs/lsystem.md), so
        the plant's arrays are too, z up, the turtle starting at the origin.
        ``max_modules`` overrides the grammar's limit on the derived string
        (default 5,000,000 modules; at most 1e9, as for the grammar's own
        ``max_modules``); a derivation that would exceed it raises
        LimitError. A grammar that does not parse raises LSystemSyntaxError
        with line and column; ``text`` not a str, a ``seed`` that is not a
        whole number in [0, 2^64), or a module with a negative leaf size or a
        length, radius or position past 1e6 m raises ParameterError.
        """
        if not isinstance(text, str):
            raise ParameterError(
                f"text: must be the grammar as a str (the .lsys file's text), got "
                f"{type(text).__name__}"
            )
        seed = _check_seed(seed)
        if max_modules is not None:
            max_modules = whole("max_modules", max_modules, 1, _core.MAX_MODULES)
        core = _core.PlantCore.from_lsystem(text, seed, max_modules)
        return cls(core, source="lsystem", seed=seed)

    @classmethod
    def from_leaves(
        cls,
        leaves: Any,
        clusters: Any = None,
        source: str = "leaves",
        trees: Any = None,
        branches: Mapping[str, Any] | None = None,
        leaf_branch: Any = None,
    ) -> Plant:
        """A plant from leaf polygons ``leaves`` (L, K, 3) [m], K >= 3, and
        optionally branches (truncated cones).

        Each polygon's normal follows its vertex order (counter-clockwise seen
        from the front). ``clusters`` gives an integer label per leaf (L,);
        labels are renumbered 0, 1, ... in order of first appearance. Without
        it all leaves form one cluster. ``trees`` (L,) likewise says which
        tree of a group each leaf belongs to (:attr:`leaf_tree`, renumbered
        the same way; default: all in tree 0); clusters never cross trees, so
        a cluster label met in two trees makes a cluster in each. A
        non-finite vertex, a zero-area leaf, a leaf that is not convex, or
        one warped out of its plane by more than 1 % of its size (the square
        root of its area) raises GeometryError naming the leaf: the masks
        cover each leaf's projection as a convex polygon, so split such leaves
        into triangles first.

        ``branches`` (B of them; a measured tree's cylinders, say) is a
        mapping of arrays: ``base`` and ``top`` (B, 3), the centres of each
        cone's caps [m], or instead ``transform`` (B, 4, 4) and ``length``
        (B,) as :attr:`branch_transforms` and :attr:`branch_lengths` hold
        them; ``base_radius`` (B,) [m] and optionally ``top_radius`` (B,)
        [m] (default: ``base_radius``, a cylinder), ``id`` (B,) (default 0,
        1, ...), ``parent`` (B,) (the id each grows from, -1 for none, the
        default), ``tree`` (B,) (default 0; needed when ``trees`` is given)
        and ``bears_leaves`` (B,) (default: whether ``leaf_branch`` names it). ``leaf_branch`` (L,)
        is the id of each leaf's branch (-1: none, the default); it sets the
        leaf's tree when ``trees`` is not given, and groups leaves for the
        levels of detail (:meth:`level`). With branches, tree labels of
        leaves and branches are numbered together in increasing order, so a
        tree without leaves keeps its place; ``leaves`` may then be empty,
        shape (0, K, 3). A branch whose length is not positive, whose radius
        is negative, whose id is met twice or whose parent is not a branch of
        its tree (or loops back), and a leaf whose branch is not one of them,
        raise an error naming it.
        """
        return cls._from_parts(leaves, clusters, source, trees, branches, leaf_branch)

    @classmethod
    def _from_parts(
        cls,
        leaves: Any,
        clusters: Any,
        source: str,
        trees: Any,
        branches: Mapping[str, Any] | None,
        leaf_branch: Any,
        tree_count: int | None = None,
    ) -> Plant:
        """:meth:`from_leaves`; with ``tree_count`` (a file's, :meth:`load`),
        the tree labels are the trees' indices 0 .. tree_count - 1, kept as
        they are, and the plant counts that many trees, even ones with
        nothing in them."""
        if tree_count is not None and branches is None:
            branches = {"base": np.zeros((0, 3)), "top": np.zeros((0, 3))}
            branches |= {"base_radius": np.zeros(0), "tree": np.zeros(0, np.int64)}
        try:
            v = np.asarray(leaves, dtype=np.float64)
        except (TypeError, ValueError):
            raise ParameterError(
                "leaves: must be numbers [m] of shape (L, K, 3), K >= 3 vertices per leaf "
                f"(pad mixed polygons by repeating a vertex), got {type(leaves).__name__}"
            ) from None
        if v.ndim != 3 or v.shape[2] != 3 or v.shape[1] < 3:
            raise ParameterError(f"leaves: must have shape (L, K, 3) with K >= 3, got {v.shape}")

        def integer_labels(name: str, given: Any) -> NDArray[np.int64] | None:
            if given is None:
                return None
            a = np.asarray(given)
            if a.shape != (v.shape[0],) or not np.issubdtype(a.dtype, np.integer):
                raise ParameterError(
                    f"{name}: must be {v.shape[0]} integer labels, got shape {a.shape} of {a.dtype}"
                )
            return np.ascontiguousarray(a, dtype=np.int64)

        labels, tree_labels = integer_labels("clusters", clusters), integer_labels("trees", trees)
        bearers = integer_labels("leaf_branch", leaf_branch)
        if branches is None:
            if bearers is not None:
                raise ParameterError("leaf_branch: needs branches")
            core = _core.PlantCore.from_leaves(np.ascontiguousarray(v), labels, tree_labels)
        else:
            if tree_labels is not None and isinstance(branches, Mapping) and "tree" not in branches:
                raise ParameterError(
                    "branches: give each branch's 'tree' too when the leaves' trees are given"
                )
            core = _core.PlantCore.from_parts(
                np.ascontiguousarray(v),
                labels,
                tree_labels,
                bearers,
                *_branch_fields(branches, bearers),
                tree_count,
            )
        return cls(core, source=source)

    @classmethod
    def load(cls, path: str | Path, up: str | None = None) -> Plant:
        """Reads a plant from a mesh file (.obj, .ply, .glb, by extension).

        Every face is a leaf; objects, groups or nodes become clusters. A
        plant that :meth:`save` wrote loads back whole: its leaves, leaf for
        leaf (as many, in its order, each with its vertices and cluster: .ply
        and .glb record which triangles make which leaf), its trees
        (:meth:`combine`, :func:`orchard`; :attr:`leaf_tree`) and, from .obj
        and .glb, its branches (the record of each truncated cone beside the
        ``branches`` object's cone meshes; a leafless plant too), so that they
        occlude as before. .ply holds the leaves only. Another tool's
        ``branches`` object, without the record, is skipped with a warning;
        its triangles are joined in pairs where they make flat convex quads.
        ``up`` is the file's up axis, "z" or "y" (default: the one a .glb
        that polarplane wrote records, else "y" for .glb, as glTF
        prescribes, and "z" for the others). See :func:`polarplane.mesh_io.load_parts`.

        Coordinates are read as metres [m], unscaled (glTF's unit; give an
        .obj or .ply in another unit scaled first). A missing file, an
        extension other than .obj, .ply, .glb or an ``up`` other than "z"
        or "y" raises ParameterError; a file that cannot be read as a mesh,
        has no faces, or holds a leaf that :meth:`from_leaves` refuses
        (non-finite, zero area, not convex, warped) raises GeometryError
        naming the file.
        """
        from .mesh_io import load_parts

        parts = load_parts(path, up=up)
        if parts.branches is not None:
            try:
                return cls._from_parts(
                    parts.leaves,
                    parts.clusters,
                    str(path),
                    parts.trees,
                    parts.branches,
                    parts.leaf_branch,
                    parts.tree_count,
                )
            except (GeometryError, ParameterError) as err:
                # An edited record (the leaves' own faults are raised below).
                if len(parts.leaves) == 0:
                    raise GeometryError(f"{path}: its branch record: {err}") from None
                warnings.warn(
                    f"{path}: its branch record does not make branches ({err}), so the "
                    "loaded plant is its leaves only and no wood occludes them",
                    stacklevel=2,
                )
        try:
            return cls._from_parts(
                parts.leaves, parts.clusters, str(path), parts.trees, None, None, parts.tree_count
            )
        except GeometryError as err:
            raise GeometryError(
                f"{path}: {err} (leaves counted as read: by object, and where the file does "
                f"not say which triangles make which leaf, faces joined in pairs where they "
                f"form flat convex quads)"
            ) from None

    def save(self, path: str | Path, up: str | None = None, branch_segments: int = 8) -> Path:
        """Writes the plant to ``path`` (.obj, .ply, .glb by extension) and returns it.

        Leaves are faces grouped by cluster (objects ``cluster_<i>`` in .obj
        and nodes in .glb; a face property ``cluster`` in .ply; for a group of
        several trees ``tree_<t>_cluster_<i>`` and a property ``tree``, so
        :meth:`load` gives back :attr:`leaf_tree`; .ply and .glb record
        which triangles make which leaf, so :meth:`load` gives back each
        leaf, in order); branches are
        cone meshes of ``branch_segments`` sides in a separate ``branches``
        object with the record of each truncated cone beside it, which
        :meth:`load` reads back (.obj, .glb; .ply holds leaves only, and
        refuses a leafless plant). See :func:`polarplane.mesh_io.save_plant`.

        Coordinates are written in metres [m], as the plant holds them
        (rotated to y up where ``up="y"``, the default for .glb); missing
        folders of ``path`` are created. An extension other than .obj, .ply,
        .glb, an ``up`` other than "z" or "y", or ``branch_segments`` outside
        [3, 1024] raises ParameterError; a plant with nothing
        to write (no leaves and no branches, or no leaves for .ply) raises
        GeometryError.
        """
        from .mesh_io import save_plant

        branch_segments = whole("branch_segments", branch_segments, 3, MAX_BRANCH_SEGMENTS)
        return save_plant(self, path, up=up, branch_segments=branch_segments)

    @classmethod
    def combine(cls, plants: Sequence[Plant], offsets: Any = None, rotations: Any = None) -> Plant:
        """Several plants as one, so that each shades the others: plant ``i`` is
        turned by ``rotations[i]`` [deg, counter-clockwise seen from above]
        about the vertical axis through its own origin (an L-system tree's
        trunk base), then moved by ``offsets[i]`` (N, 3) [m] (default: no
        turn, no move). Branch ids, clusters and :attr:`leaf_tree` are
        renumbered so they stay distinct (the trees of ``plants[1]`` follow
        those of ``plants[0]``, ...); leaves with fewer vertices than the
        largest are padded by repeating their last vertex. Levels of detail
        of the result thin each tree on its own. A branch moved past 1e6 m
        from the origin (the limit every branch has), or, of several plants,
        one with no leaves and no branches (it would be a tree of nothing)
        raises ParameterError. See :func:`orchard`.
        """
        parts = list(plants)
        if not parts or not all(isinstance(p, Plant) for p in parts):
            raise ParameterError(f"plants: must be a non-empty list of Plant, got {plants!r}")
        n = len(parts)
        try:
            off = np.zeros((n, 3)) if offsets is None else np.asarray(offsets, dtype=np.float64)
        except (TypeError, ValueError):
            raise ParameterError(
                f"offsets: must be {n} (x, y[, z]) in metres, got {offsets!r}"
            ) from None
        if off.shape == (n, 2):
            off = np.concatenate([off, np.zeros((n, 1))], axis=1)
        try:
            rot = np.zeros(n) if rotations is None else np.asarray(rotations, dtype=np.float64)
        except (TypeError, ValueError):
            raise ParameterError(
                f"rotations: must be {n} angles in degrees, got {rotations!r}"
            ) from None
        if off.shape != (n, 3):
            raise ParameterError(
                f"offsets: must be {n} (x, y[, z]) in metres, got shape {off.shape}"
            )
        if rot.shape != (n,):
            raise ParameterError(f"rotations: must be {n} angles in degrees, got shape {rot.shape}")
        if not (np.all(np.isfinite(off)) and np.all(np.isfinite(rot))):
            raise ParameterError("offsets and rotations must be finite")
        core = _core.PlantCore.combine(
            [p._core for p in parts], np.ascontiguousarray(off), np.radians(rot)
        )
        seeds = {p.seed for p in parts}
        names = ", ".join(dict.fromkeys(p.source for p in parts))
        return cls(
            core, source=f"combined ({names})", seed=seeds.pop() if len(seeds) == 1 else None
        )

    def placed(self, offset: Any = (0.0, 0.0, 0.0), rotation: float = 0.0) -> Plant:
        """This plant turned by ``rotation`` [deg] about the vertical axis
        through its origin, then moved by ``offset`` (x, y[, z]) [m]."""
        plant = Plant.combine([self], [offset], [rotation])
        plant.source = self.source
        return plant

    @property
    def trees(self) -> int:
        """How many plants were combined into this one (1 for a plant on its own);
        a level of detail (:meth:`level`) and a saved and reloaded plant keep
        it, even for a tree left with no leaves and no branches."""
        return self._trees

    # --- derived plants and quantities ---

    def level(self, k: int) -> Plant:
        """Level of detail ``k`` (0 = this plant): about 2^-k of the leaves per
        group, scaled to keep the total leaf area, and branches thinner than
        2^k times the thinnest (of nonzero radius) dropped (``docs/lsystem.md``,
        levels of detail). Each kept leaf keeps its tree (:attr:`leaf_tree`),
        and the plant its :attr:`trees`, even where a tree is left empty."""
        k = _check_level(k)
        return Plant(self._core.level(k), source=f"{self.source} level {k}", seed=self.seed)

    def stats(self) -> PlantStats:
        """Counts, leaf area [m^2], height [m] and crown bounding box [m]."""
        lo, hi = self.crown_bounds()
        tops = self.branch_tops()
        height = max(
            float(self.leaf_vertices[..., 2].max(initial=0.0)),
            float(tops[:, 2].max(initial=0.0)),
        )
        return PlantStats(
            leaves=len(self.leaf_areas),
            branches=len(self.branch_ids),
            clusters=len(self.clusters),
            leaf_area_m2=float(self.leaf_areas.sum()),
            height_m=height,
            crown_min=lo,
            crown_max=hi,
        )

    def crown_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(min, max) corners of the leaves' bounding box [m]; of the branches if leafless."""
        if len(self.leaf_areas):
            pts = self.leaf_vertices.reshape(-1, 3)
        else:
            pts = np.concatenate([self.branch_transforms[:, :3, 3], self.branch_tops()])
        if len(pts) == 0:
            return np.zeros(3), np.zeros(3)
        return pts.min(axis=0), pts.max(axis=0)

    @property
    def center(self) -> NDArray[np.float64]:
        """The tree's centre [m]: the centre of the crown's bounding box (3,)."""
        lo, hi = self.crown_bounds()
        return 0.5 * (lo + hi)

    def branch_tops(self) -> NDArray[np.float64]:
        """(B, 3) centre of each branch's top cap [m]."""
        m = self.branch_transforms
        return m[:, :3, 3] + m[:, :3, 2] * self.branch_lengths[:, None]

    def branch_mesh(self, segments: int = 8) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """The branches as open truncated-cone meshes: vertices (V, 3) [m] and
        triangles (T, 3), ``segments`` sides each (3 to 1024), outward-facing."""
        segments = whole("segments", segments, 3, MAX_BRANCH_SEGMENTS)
        n = len(self.branch_ids)
        phi = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
        ring = np.stack([np.cos(phi), np.sin(phi)], axis=1)  # (S, 2)
        local = np.zeros((n, 2, segments, 4))
        local[:, 0, :, :2] = ring * self.branch_base_radii[:, None, None]
        local[:, 1, :, :2] = ring * self.branch_top_radii[:, None, None]
        local[:, 1, :, 2] = self.branch_lengths[:, None]
        local[..., 3] = 1.0
        world = np.einsum("bij,bksj->bksi", self.branch_transforms, local)[..., :3]
        vertices = world.reshape(-1, 3)
        s = np.arange(segments)
        s1 = (s + 1) % segments
        quad = np.stack(
            [
                np.stack([s, s1, segments + s1], axis=1),
                np.stack([s, segments + s1, segments + s], axis=1),
            ],
            axis=1,
        ).reshape(-1, 3)
        triangles = (quad[None, :, :] + (2 * segments * np.arange(n))[:, None, None]).reshape(-1, 3)
        return vertices, triangles.astype(np.int64)

    def __len__(self) -> int:
        return len(self.leaf_areas)

    def __repr__(self) -> str:
        return (
            f"Plant({self.source!r}, seed={self.seed}, leaves={len(self.leaf_areas)}, "
            f"branches={len(self.branch_ids)}, clusters={len(self.clusters)})"
        )


#: The most sides a branch's cone mesh may have (:meth:`Plant.branch_mesh`).
MAX_BRANCH_SEGMENTS = 1024


#: The coarsest level of detail :meth:`Plant.level` makes.
MAX_LEVEL = 16


def _check_level(level: Any) -> int:
    """A level of detail, a whole number in [0, MAX_LEVEL] (``2`` or ``2.0``)."""
    return whole("level", level, 0, MAX_LEVEL)


def _check_seed(seed: int) -> int:
    """A seed in [0, 2^64), as every seed of the API takes it (``3`` or ``3.0``)."""
    return whole("seed", seed, 0, 2**64 - 1)


#: The most trees :func:`orchard` plants.
MAX_ORCHARD_TREES = 400


def orchard(
    preset: str | Plant | Callable[[int], Plant] = "paper",
    rows: int = 3,
    columns: int = 3,
    spacing: Any = (5.0, 5.0),
    seed: int = 1,
    level: int = 0,
    turn: bool = True,
    row_azimuth: float = 90.0,
) -> Plant:
    """A block of ``rows`` x ``columns`` preset trees, so that each leaf is shaded
    by its neighbours as in an orchard.

    Tree ``(r, c)`` (``leaf_tree = r * columns + c``) is ``tree(preset, seed +
    r * columns + c)`` at ``level`` of detail (``preset`` may also be a
    Plant, used for every tree, such as a loaded mesh, or a function of that
    seed returning a Plant, such as a grammar of one's own), turned about its
    trunk by an angle drawn from ``seed`` (uniform in [0, 360) deg; none with
    ``turn=False``), with its trunk at u = (c - (columns - 1) / 2) *
    spacing[0] along the row and v = (r - (rows - 1) / 2) * spacing[1]
    across it [m]. Rows run towards the compass direction ``row_azimuth``
    [deg, clockwise from north]: 90 (the
    default) is east-west, along x (u = x, v = y); 0 is north-south (u = y,
    v = -x), the whole block (and every tree with it) turned about the
    origin. The block is centred on the origin; when rows and columns are
    both odd the middle tree ``(rows // 2) * columns + columns // 2`` stands
    at the origin, surrounded. ``spacing`` (within a row, between rows) [m]
    > 0, or one number for both. Mind the crowns' width: the paper tree's is
    about 6.1 m, so at 5 m neighbours' crowns interlock (a hedgerow). The
    block's ``source`` (which the tables' metadata give as ``plant``) names
    its layout: ``"orchard of 3 x 3 paper, 5 m x 5 m apart, rows towards 90
    deg, each turned at random"``.

    Raises ParameterError for an unknown preset, ``rows`` or ``columns``
    not a whole number >= 1, a ``spacing`` not one or two distances > 0
    [m], a bad level or seed, or (of several trees) a tree with no leaves
    and no branches.
    """
    turn = flag("turn", turn)
    for name, v in (("rows", rows), ("columns", columns)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
            raise ParameterError(f"{name}: must be a whole number >= 1, got {v!r}")
    if rows * columns > MAX_ORCHARD_TREES:
        raise ParameterError(
            f"rows x columns: at most {MAX_ORCHARD_TREES} trees, got {rows} x {columns}"
        )
    bad = f"spacing: must be one or two distances > 0 [m], got {spacing!r}"
    try:
        sp = np.atleast_1d(np.asarray(spacing, dtype=np.float64))
    except (TypeError, ValueError):
        raise ParameterError(bad) from None
    if sp.shape not in ((1,), (2,)) or not np.all(np.isfinite(sp) & (sp > 0)):
        raise ParameterError(bad)
    sp = np.broadcast_to(sp, (2,))
    az = number("row_azimuth", row_azimuth, -360.0, 360.0, "deg")
    # The block's counter-clockwise turn from x (east) to the rows' direction.
    turn_all = 90.0 - az
    cos_b, sin_b = np.cos(np.radians(turn_all)), np.sin(np.radians(turn_all))
    if not (isinstance(preset, str | Plant) or callable(preset)):
        raise ParameterError(
            f"preset: must be a preset name ({', '.join(presets())}), a Plant or a function "
            f"of the seed returning a Plant, got {preset!r}"
        )
    seed = _check_seed(seed)
    level = _check_level(level)
    n = rows * columns
    if not isinstance(preset, Plant) and seed + n - 1 >= 2**64:  # one seed per tree grown
        raise ParameterError(
            f"seed: {seed} and the next {n - 1} seeds (one per tree) must stay below 2^64"
        )
    rng = np.random.default_rng(seed)
    angles = rng.uniform(0.0, 360.0, n) if turn else np.zeros(n)
    plants, offsets, names = [], [], []
    for r in range(rows):
        for c in range(columns):
            s = seed + r * columns + c
            if isinstance(preset, Plant):
                plant = preset
            else:
                plant = tree(preset, s) if isinstance(preset, str) else preset(s)
            if not isinstance(plant, Plant):
                raise ParameterError(f"preset: the function returned {plant!r}, not a Plant")
            if plant.trees > 1:
                raise ParameterError(
                    f"preset: {plant.source!r} holds {plant.trees} trees; an orchard places one "
                    "tree at each position (leaf_tree = row * columns + column)"
                )
            if n > 1 and len(plant) == 0 and len(plant.branch_ids) == 0:
                raise ParameterError(
                    f"preset: tree ({r}, {c}) (seed {s}), {plant.source!r}, has no leaves and "
                    "no branches; an orchard of it would place trees with nothing in them"
                )
            names.append(plant.source)
            plants.append(plant.level(level) if level else plant)
            u, v = (c - (columns - 1) / 2) * sp[0], (r - (rows - 1) / 2) * sp[1]
            offsets.append((cos_b * u - sin_b * v, sin_b * u + cos_b * v, 0.0))
    # Crowns that would mostly stand inside each other: a likely slip of units
    # or of rows and columns; neighbouring crowns that interlock are a hedgerow.
    width = float(np.median([_crown_width(p) for p in plants]))
    close = [
        f"{d:g} m apart {what}"
        for d, what, many in (
            (sp[0], "within a row", columns > 1),
            (sp[1], "between rows", rows > 1),
        )
        if many and d < 0.5 * width
    ]
    if close:
        warnings.warn(
            f"orchard: the trees stand {' and '.join(close)}, under half the crowns' "
            f"width ({width:.1f} m wide, so {width / 2:.2f} m): the crowns stand mostly inside "
            "each other",
            stacklevel=2,
        )
    out = Plant.combine(plants, offsets, np.mod(angles + turn_all, 360.0))
    # What made the block, for the tables' metadata: the trees (their source
    # before the level, which is named once), the spacing, the rows and turns.
    name = preset if isinstance(preset, str) else names[0]
    out.source = (
        f"orchard of {rows} x {columns} {name}"
        + (f" level {level}" if level else "")
        + f", {sp[0]:g} m x {sp[1]:g} m apart, rows towards {az:g} deg, "
        + ("each turned at random" if turn else "unturned")
    )
    out.seed = seed
    return out


def _crown_width(plant: Plant) -> float:
    """The crown's width [m]: the mean of its leaves' extents along x and y
    (a round crown's diameter; for a crown much longer one way, such as a
    hedge's, between its length and its width)."""
    v = np.asarray(plant.leaf_vertices, dtype=np.float64).reshape(-1, 3)
    if len(v) == 0:
        return 0.0
    span = v[:, :2].max(axis=0) - v[:, :2].min(axis=0)
    return float(span.mean())


def tree(name: str, seed: int = 1, level: int = 0) -> Plant:
    """The preset tree ``name`` (see :func:`presets`: "paper", "conifer",
    "shrub", "big") grown with ``seed``, at ``level`` of detail
    (:meth:`Plant.level`; 0, the default, is the tree as grown).

    The plant's arrays are in metres [m], z up, the trunk growing from the
    origin (docs/lsystem.md gives each preset's size). An unknown ``name``,
    a ``seed`` that is not a whole number in [0, 2^64) or a ``level`` outside
    [0, 16] raises ParameterError."""
    level = _check_level(level)
    plant = Plant.from_lsystem(preset_text(name), seed=seed)
    plant.source = name
    return plant.level(level) if level else plant
