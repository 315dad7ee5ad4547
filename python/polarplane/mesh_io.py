"""Plant meshes in and out: .obj, .ply and .glb.

Writing (:func:`save_plant`): leaves are grouped by cluster: objects
``cluster_<i>`` in .obj, scene nodes ``cluster_<i>`` in .glb, a per-face
integer property ``cluster`` in .ply. A plant of several trees
(``Plant.combine``, ``orchard``) names them ``tree_<t>_cluster_<i>`` and
gives .ply faces a property ``tree`` as well, so that reading it back
restores ``Plant.leaf_tree``. Branches are written as truncated-cone
meshes in one more object or node named ``branches`` (.obj, .glb), with
their records beside them (:func:`branch_record`: in .glb the branch mesh's
``extras`` entry :data:`RECORD`, ``{"branches": ...}``, and a ``leaf_branch``
list in each leaf mesh's record; in .obj the comment lines
:data:`OBJ_LEAF_BRANCH` and :data:`OBJ_BRANCH`), so that a plant loads
back with its wood; a leafless plant is written too. .ply holds the leaves
only. In .obj each leaf is one polygon face (``f`` with K
vertices) with its own vertices, written with 17 significant digits (exact),
in the plant's leaf order (a cluster whose leaves are not consecutive is
several objects of its name). .ply and .glb, written through trimesh, hold
float32 coordinates (about 1e-7 relative; a .glb's leaves about their
nodes' origin, :func:`_node_origin`, so that a plant far from the origin
keeps its leaves' shape; a .ply warns, :func:`_warn_of_float32`) and each leaf as a fan of
triangles ((0, 1, 2), (0, 2, 3), ...) over its own vertices, without the
padding that repeats its last vertex; which triangles make which leaf is
recorded: a .ply face property :data:`LEAF` (the leaf's index in the plant,
faces in leaf order), and in .glb each mesh's ``extras`` entry
:data:`RECORD` (:func:`leaf_record`: ``leaves``, each leaf's index in the
plant, and ``leaf_triangles``, its number of triangles, in the mesh's order).
glTF is Y-up by specification, so .glb files are written Y-up; .obj and
.ply Z-up unless ``up="y"``. A .glb records the up axis it was written with
(scene ``extras``), and reading follows it unless ``up`` is given.

Reading (:func:`load_parts`): every face of every object except ``branches``,
``ground`` and ``leaf_backs`` (the ground and the leaves' back faces of a lit
scene's .glb, :mod:`polarplane.export`) is a leaf; the branches come from
their record, and a ``branches`` object without one (another tool's) is
warned of, since the loaded plant's leaves are then unshaded by wood. What
polarplane wrote comes back leaf for leaf: .obj objects of one
cluster name are one cluster, and .ply and .glb triangles are put together
as their record says, each leaf with its vertex order and padding, all in
the order of the plant saved (a record that does not describe the fans it
sits with, as after an edit in another tool, is warned of and set aside).
In files of other tools, and in .ply and .glb without the record, two
consecutive coplanar triangles that share an edge in opposite directions (a
quad's fan) are joined back into a quad, and leaves come back grouped by
cluster, in cluster order. If a
file mixes polygon sizes, smaller ones are padded by repeating their last
vertex (area and normal unchanged). Trees come from the names
``tree_<t>_cluster_<i>`` (when every leaf object is so named) or a .ply face
property ``tree`` (:func:`load_leaves_and_trees`), and from the branch
record. The files polarplane writes record the count of trees too
(:data:`TREES`: an .obj line :data:`OBJ_TREES`, a .ply header comment
:data:`PLY_TREES`, the .glb scene's ``extras``), with which the trees'
indices are kept as they are, so a tree with no leaves (even no branches:
a level of detail's) keeps its place and count; without it trees are
numbered again in the order they appear. A file with no faces (and no branch record), a
non-finite coordinate or a zero-area face raises GeometryError naming the
file, the object and the face.

.obj is read and written here with numpy (the format is a few line types:
``v``, ``f`` with ``i``, ``i/j``, ``i//k`` or ``i/j/k`` references, negative
ones counting back, ``o`` and ``g`` starting objects), because trimesh's
object-splitting OBJ path takes seconds per thousand clusters; .ply and .glb
go through trimesh.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple, cast

import numpy as np
from numpy.typing import NDArray

from . import _core
from .errors import GeometryError, ParameterError

if TYPE_CHECKING:
    from .plant import Plant

__all__ = [
    "FORMATS",
    "MeshParts",
    "load_leaves",
    "load_leaves_and_trees",
    "load_parts",
    "save_plant",
]

#: The file extensions read and written.
FORMATS = (".obj", ".ply", ".glb")

#: A leaf object's name in a file of several trees: tree, then cluster.
_TREE_CLUSTER = re.compile(r"^tree_(\d{1,9})_cluster_\d+$")
#: The names :func:`_group_name` gives: .obj objects so named are one cluster.
_CLUSTER_NAME = re.compile(r"^(?:tree_\d{1,9}_)?cluster_\d+$")


def _group_name(plant: Plant, cluster: int, tree: int) -> str:
    """The object or node name of one cluster's leaves."""
    return f"tree_{tree}_cluster_{cluster}" if plant.trees > 1 else f"cluster_{cluster}"


#: The object holding branch cones; skipped when reading leaves.
BRANCHES = "branches"
#: The object a lit scene's .glb holds its ground in (polarplane.export): not leaves either.
GROUND = "ground"
#: The object a lit scene's .glb holds its leaves' back faces in (the same
#: leaves as ``leaves``, reversed): skipped too.
LEAF_BACKS = "leaf_backs"
#: Objects that are not leaves: a plant's wood (warned of: it does not occlude
#: once loaded), a lit scene's ground and the leaves' back faces.
NOT_LEAVES = (BRANCHES, GROUND, LEAF_BACKS)

#: The key of the leaf record that polarplane's .glb meshes carry in their
#: ``extras`` (:func:`leaf_record`).
RECORD = "polarplane"
#: The .ply face property that polarplane writes: the index of the face's leaf.
LEAF = "leaf"
#: The number of trees of a block, written in a .glb scene's ``extras`` entry
#: :data:`RECORD` and an .obj comment line :data:`OBJ_TREES`: with it the
#: trees' indices in the names are read as they are, so a tree with no
#: leaves and no branches (a level of detail's) keeps its place and count.
TREES = "trees"
#: The .obj comment line of :data:`TREES`.
OBJ_TREES = "#@trees"
#: A .ply header's comment of :data:`TREES`: ``comment polarplane_trees <n>``.
PLY_TREES = "polarplane_trees"
_PLY_TREES_LINE = re.compile(
    rb"^comment[ \t]+" + PLY_TREES.encode() + rb"[ \t]+(\d{1,9})[ \t]*\r?$", re.M
)


def _ply_tree_count(path: Path) -> int | None:
    """The :data:`PLY_TREES` count in a .ply's header, or None."""
    with path.open("rb") as f:
        head = f.read(1 << 16)
    found = _PLY_TREES_LINE.search(head.split(b"end_header", 1)[0])
    return int(found.group(1)) if found else None


# Z-up (ours) to Y-up (x, z, -y), and back.
_Z_TO_Y = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])
_Y_TO_Z = _Z_TO_Y.T


def _format(path: Path) -> str:
    ext = path.suffix.lower()
    if ext not in FORMATS:
        raise ParameterError(f"path: extension {ext!r} is not one of {', '.join(FORMATS)}")
    return ext


def _up(up: str | None, ext: str) -> str:
    if up is None:
        return "y" if ext == ".glb" else "z"
    if up not in ("y", "z"):
        raise ParameterError(f"up: must be 'z' or 'y', got {up!r}")
    return up


def _fan(
    polygons: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.int64]]:
    """Vertices, fan triangles ((0, 1, 2), (0, 2, 3), ... of each polygon) and
    the number of triangles of each polygon, of polygons (L, K, 3), each
    without its padding (the repeats of its last vertex that end it), which
    :func:`_recorded_leaves` puts back."""
    n, k, _ = polygons.shape
    differs = (polygons != polygons[:, -1:]).any(axis=2)  # (L, K); never the last
    last_other = k - 1 - np.argmax(differs[:, ::-1], axis=1)
    sizes = np.maximum(np.where(differs.any(axis=1), last_other + 2, 2), 3)
    vertices = polygons[np.arange(k)[None, :] < sizes[:, None]]
    counts = sizes - 2
    leaf = np.repeat(np.arange(n), counts)
    j = 1 + np.arange(len(leaf)) - np.repeat(np.cumsum(counts) - counts, counts)
    first = (np.cumsum(sizes) - sizes)[leaf]
    faces = np.stack([first, first + j, first + j + 1], axis=1)
    return vertices, faces.astype(np.int64), counts.astype(np.int64)


def leaf_record(leaves: NDArray[np.int64], triangles: NDArray[np.int64]) -> dict[str, Any]:
    """A glTF mesh's ``extras`` entry :data:`RECORD` for leaves written as fans:
    each leaf's index in the plant and its number of triangles, in the mesh's
    order (:mod:`polarplane.export` writes it too)."""
    return {"leaves": np.asarray(leaves).tolist(), "leaf_triangles": np.asarray(triangles).tolist()}


#: The branch record's fields, in the order of an .obj ``#@branch`` line
#: (:data:`OBJ_BRANCH`), with the transform's 16 values (row by row) after them.
BRANCH_KEYS = ("id", "parent", "tree", "bears_leaves", "length", "base_radius", "top_radius")
#: The .obj comment lines of the branch record: one per branch, and the
#: branch id of every leaf in leaf order (other tools skip comments).
OBJ_BRANCH, OBJ_LEAF_BRANCH = "#@branch", "#@leaf_branch"


def branch_record(plant: Plant, rot: NDArray[np.float64]) -> dict[str, Any]:
    """The branch records of ``plant`` as lists (the ``branches`` entry of a
    .glb's branch mesh :data:`RECORD`): :data:`BRANCH_KEYS` and ``transform``,
    each a row-major 4 x 4 in the file's frame (turned by ``rot`` as the
    vertices are: rows of 0, 1 and -1, so exactly)."""
    transforms = _turned(plant.branch_transforms, rot)
    return {
        "id": plant.branch_ids.tolist(),
        "parent": plant.branch_parents.tolist(),
        "tree": plant.branch_tree.tolist(),
        "bears_leaves": plant.branch_bears_leaves.tolist(),
        "length": plant.branch_lengths.tolist(),
        "base_radius": plant.branch_base_radii.tolist(),
        "top_radius": plant.branch_top_radii.tolist(),
        "transform": transforms.reshape(-1, 16).tolist(),
    }


def _branches_of_record(record: Any, rot: NDArray[np.float64]) -> dict[str, Any] | str:
    """:meth:`Plant.from_leaves`'s ``branches`` from a :func:`branch_record`
    read from a file (its transforms turned back by ``rot``), or the reason
    it cannot be read."""
    if not isinstance(record, dict) or not set(BRANCH_KEYS) | {"transform"} <= set(record):
        return "its branch record lacks fields"
    try:
        out: dict[str, Any] = {
            key: np.asarray(record[key], dtype=np.int64) for key in ("id", "parent", "tree")
        }
        out["bears_leaves"] = np.asarray(record["bears_leaves"], dtype=np.bool_)
        for key in ("length", "base_radius", "top_radius"):
            out[key] = np.asarray(record[key], dtype=np.float64)
        m = np.asarray(record["transform"], dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        return "its branch record is not lists of numbers"
    b = len(out["id"])
    if m.shape != (b, 16) or any(a.shape != (b,) for a in out.values()):
        return "its branch record's fields are not one value (a 4 x 4 transform) per branch"
    out["transform"] = _turned(m.reshape(b, 4, 4), rot)
    return out


def _turned(transforms: NDArray[np.float64], rot: NDArray[np.float64]) -> NDArray[np.float64]:
    """(B, 4, 4) local-to-world ``transforms`` turned by the 3 x 3 ``rot``
    (the file's frame and back: rows of 0, 1 and -1, so exactly)."""
    r4 = np.eye(4)
    r4[:3, :3] = rot
    return np.asarray(np.einsum("ij,bjk->bik", r4, transforms), dtype=np.float64)


def _runs(labels: NDArray[np.int64]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Starts and ends of the runs of equal ``labels`` (none for no labels:
    a leafless plant)."""
    if len(labels) == 0:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    starts = np.flatnonzero(np.r_[True, labels[1:] != labels[:-1]])
    return starts, np.r_[starts[1:], len(labels)]


def save_plant(
    plant: Plant, path: str | Path, up: str | None = None, branch_segments: int = 8
) -> Path:
    """Writes ``plant`` to ``path`` (see the module documentation; missing
    folders are created); returns the path."""
    import trimesh  # here, not at import: it takes 1.6 s, and most commands need none

    path = Path(path)
    ext = _format(path)
    rot = _Z_TO_Y if _up(up, ext) == "y" else np.eye(3)
    if len(plant.leaf_areas) == 0 and (ext == ".ply" or len(plant.branch_ids) == 0):
        why = "" if len(plant.branch_ids) == 0 else " (.ply holds leaves only)"
        raise GeometryError(f"{path}: the plant has no leaves to write{why}")
    path.parent.mkdir(parents=True, exist_ok=True)
    if ext == ".obj":
        _write_obj(plant, path, rot, branch_segments)
        return path
    if ext == ".ply":
        _warn_of_float32(plant, path)
        vertices, faces, counts = _fan(np.asarray(plant.leaf_vertices))
        mesh = trimesh.Trimesh(vertices @ rot.T, faces, process=False)
        mesh.face_attributes["cluster"] = np.repeat(plant.leaf_cluster, counts).astype(np.int64)
        if plant.trees > 1:
            mesh.face_attributes["tree"] = np.repeat(plant.leaf_tree, counts).astype(np.int64)
        mesh.face_attributes[LEAF] = np.repeat(np.arange(len(counts)), counts).astype(np.int64)
        data = cast(bytes, mesh.export(file_type="ply"))  # binary .ply
        if plant.trees > 1:
            # The count in a header comment (trimesh writes none; readers skip them).
            head = data.index(b"\n") + 1  # after "ply"
            data = data[:head] + f"comment {PLY_TREES} {plant.trees}\n".encode() + data[head:]
        path.write_bytes(data)
        return path
    from . import __version__

    scene = trimesh.Scene()
    # What made the file (glTF "extras").
    scene.metadata["polarplane"] = {
        "version": __version__,
        "source": plant.source,
        "seed": plant.seed,
        "up": "y" if rot is _Z_TO_Y else "z",
    }
    if plant.trees > 1:
        scene.metadata["polarplane"][TREES] = plant.trees
    order = np.argsort(plant.leaf_cluster, kind="stable")
    clusters = plant.leaf_cluster[order]
    starts, ends = _runs(clusters)
    # All fans at once, then a cluster's slice of them (its vertices from 0).
    vertices, faces, counts = _fan(np.asarray(plant.leaf_vertices[order]))
    vertices = vertices @ rot.T
    # About the origin of the leaves' nodes (exact in their translation):
    # float32 positions keep a leaf's shape near it, however far it lies.
    origin = _node_origin(vertices)
    place = np.eye(4)
    place[:3, 3] = origin
    vertices = vertices - origin
    tri_ends = np.cumsum(counts)
    vertex_ends = tri_ends + 2 * np.arange(1, len(counts) + 1)
    for s, e in zip(starts, ends, strict=True):
        v0, t0 = (vertex_ends[s - 1], tri_ends[s - 1]) if s else (0, 0)
        name = _group_name(plant, int(clusters[s]), int(plant.leaf_tree[order[s]]))
        mesh = trimesh.Trimesh(
            vertices[v0 : vertex_ends[e - 1]], faces[t0 : tri_ends[e - 1]] - v0, process=False
        )
        record = leaf_record(order[s:e], counts[s:e])
        if len(plant.branch_ids):
            record["leaf_branch"] = plant.leaf_branch[order[s:e]].tolist()
        mesh.metadata[RECORD] = record
        scene.add_geometry(mesh, geom_name=name, node_name=name, transform=place)
    if len(plant.branch_ids):
        vertices, faces = plant.branch_mesh(branch_segments)
        mesh = trimesh.Trimesh(vertices @ rot.T, faces, process=False)
        mesh.metadata[RECORD] = {"branches": branch_record(plant, rot)}
        scene.add_geometry(mesh, geom_name=BRANCHES, node_name=BRANCHES)
    scene.export(path)
    return path


#: The largest rounding of a .ply's float32 coordinates, as a share of the
#: smallest leaf's size (the square root of its area), saved without a warning.
PLY_ROUNDING = 1e-3


def _warn_of_float32(plant: Plant, path: Path) -> None:
    """Warns when a .ply's float32 coordinates (trimesh writes no others, and
    .ply places no node) would round the leaves by more than
    :data:`PLY_ROUNDING` of the smallest one's size: a plant some kilometres
    from the origin, in map coordinates say."""
    far = float(np.abs(plant.leaf_vertices).max(initial=0.0))
    rounding = 0.5 * float(np.spacing(np.float32(far)))
    size = float(np.sqrt(plant.leaf_areas.min(initial=np.inf)))
    if rounding > PLY_ROUNDING * size:
        warnings.warn(
            f"{path}: .ply stores float32 coordinates, which {far:.4g} m from the origin "
            f"keep a leaf's corners to {rounding:.2g} m, {rounding / size:.1%} of the "
            f"smallest leaf's size ({size:.3g} m), so leaves lose their shape (area, "
            "normal); save as .obj (exact) or .glb (its leaves placed about a node), or "
            "move the plant near the origin (Plant.placed)",
            stacklevel=3,
        )


#: The grid [m] whose nearest point to a .glb's leaves is their nodes' origin.
NODE_GRID = 64.0


def _node_origin(vertices: NDArray[np.float64]) -> NDArray[np.float64]:
    """The point of the :data:`NODE_GRID` grid nearest the centre of
    ``vertices``' bounding box (0 for a plant near the origin, whose float32
    positions are then the vertices rounded): glTF positions are float32, so
    leaves 100 km from the origin, written as they are, would keep their
    corners to about 8 mm and lose their shape; about this origin, which the
    nodes' translation (JSON numbers) holds exactly, they keep them to about
    4 micrometres (a whole multiple of the grid, so the subtraction is exact)."""
    if len(vertices) == 0:
        return np.zeros(3)
    centre = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
    return np.asarray(NODE_GRID * np.round(centre / NODE_GRID) + 0.0, dtype=np.float64)


def _vertex_lines(v: NDArray[np.float64], fmt: str = "%r") -> str:
    """``v x y z`` lines of (N, 3) vertices, formatted in one C-level % operation."""
    line = f"v {fmt} {fmt} {fmt}\n"
    return (line * len(v)) % tuple(v.ravel().tolist())


def _face_lines(faces: NDArray[np.int64]) -> str:
    """``f a b ...`` lines of (F, K) 1-based vertex indices."""
    line = "f" + " %d" * faces.shape[1] + "\n"
    return (line * len(faces)) % tuple(faces.ravel().tolist())


def _write_obj(plant: Plant, path: Path, rot: NDArray[np.float64], branch_segments: int) -> None:
    """Objects ``cluster_<i>`` of polygon faces (exact coordinates) in leaf
    order, then ``branches``."""
    from . import __version__

    parts = [f"# polarplane {__version__}: plant {plant.source!r}, seed {plant.seed}\n"]
    if plant.trees > 1:
        parts.append(f"{OBJ_TREES} {plant.trees}\n")
    if len(plant.branch_ids):
        parts.append(
            f"# the branches' records (for polarplane): {OBJ_LEAF_BRANCH} the id of each "
            f"leaf's branch, {OBJ_BRANCH} {' '.join(BRANCH_KEYS)} and the transform row by row\n"
        )
        parts.append(" ".join([OBJ_LEAF_BRANCH, *map(str, plant.leaf_branch.tolist())]) + "\n")
    clusters = plant.leaf_cluster
    n, k, _ = plant.leaf_vertices.shape
    vertices = plant.leaf_vertices.reshape(-1, 3) @ rot.T
    faces = 1 + np.arange(n * k, dtype=np.int64).reshape(n, k)
    # In the plant's leaf order: a cluster whose leaves are not consecutive is
    # several objects of one name, which reading joins again.
    starts, ends = _runs(clusters)
    for s, e in zip(starts, ends, strict=True):
        parts.append(f"o {_group_name(plant, int(clusters[s]), int(plant.leaf_tree[s]))}\n")
        parts.append(_vertex_lines(vertices[s * k : e * k]))
        parts.append(_face_lines(faces[s:e]))
    if len(plant.branch_ids):
        cone_vertices, cone_faces = plant.branch_mesh(branch_segments)
        parts.append(f"o {BRANCHES}\n")
        record = branch_record(plant, rot)
        rows = zip(*(record[key] for key in BRANCH_KEYS), record["transform"], strict=True)
        parts.extend(
            " ".join(
                [
                    OBJ_BRANCH,
                    *(repr(x) for x in (*row[:3], int(row[3]), *row[4:7])),
                    *map(repr, row[7]),
                ]
            )
            + "\n"
            for row in rows
        )
        parts.append(_vertex_lines(cone_vertices @ rot.T, "%.7g"))
        parts.append(_face_lines(cone_faces + 1 + n * k))
    path.write_text("".join(parts), encoding="utf-8")


_OBJECT = re.compile(r"^[og](?:[ \t]+(.*))?$", re.MULTILINE)
_VERTEX = re.compile(r"^v[ \t]", re.MULTILINE)


_OBJ_TREES_LINE = re.compile(rf"^{OBJ_TREES}[ \t]+(\d{{1,9}})[ \t]*$", re.MULTILINE)
_OBJ_BRANCH_LINE = re.compile(rf"^{OBJ_BRANCH}[ \t]+(.*)$", re.MULTILINE)
_OBJ_LEAF_BRANCH_LINE = re.compile(rf"^{OBJ_LEAF_BRANCH}(?:[ \t]+(.*))?$", re.MULTILINE)


def _obj_branch_record(text: str) -> tuple[dict[str, Any] | None, list[int] | None] | str:
    """The branch record of .obj text (its :data:`OBJ_BRANCH` lines, as
    :func:`branch_record`'s lists) and the leaves' branch ids
    (:data:`OBJ_LEAF_BRANCH`); None for what it lacks, or the reason a line
    cannot be read."""
    rows = [m.group(1).split() for m in _OBJ_BRANCH_LINE.finditer(text)]
    record: dict[str, Any] | None = None
    if rows:
        width = len(BRANCH_KEYS) + 16
        if any(len(r) != width for r in rows):
            return f"a {OBJ_BRANCH} line does not hold {width} numbers"
        try:
            ints = [[int(x) for x in r[:4]] for r in rows]
            floats = [[float(x) for x in r[4:]] for r in rows]
        except ValueError:
            return f"a {OBJ_BRANCH} line holds something other than numbers"
        record = {key: [r[i] for r in ints] for i, key in enumerate(BRANCH_KEYS[:4])}
        for i, key in enumerate(BRANCH_KEYS[4:]):
            record[key] = [r[i] for r in floats]
        record["transform"] = [r[3:] for r in floats]
    found = list(_OBJ_LEAF_BRANCH_LINE.finditer(text))
    leaf_branch = None
    if found:
        try:
            leaf_branch = [int(x) for x in (found[0].group(1) or "").split()]
        except ValueError:
            return f"its {OBJ_LEAF_BRANCH} line holds something other than whole numbers"
    return record, leaf_branch


def _read_obj(
    path: Path,
) -> tuple[NDArray[np.float64], list[tuple[str, Any]], bool, Any, int | None]:
    """Vertices and, per object but :data:`NOT_LEAVES`, (name, faces): faces as
    an (F, K) array of 0-based vertex indices, or a list of index arrays of
    any lengths; whether it has a ``branches`` object, its branch record
    (:func:`_obj_branch_record`) and its :data:`OBJ_TREES` count (None
    without)."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as err:
        raise GeometryError(f"{path}: cannot read the mesh ({err})") from err
    # Chunks between object (o) and group (g) lines.
    heads = list(_OBJECT.finditer(text))
    has_branches = False
    bounds = [(0, "default")] + [
        (m.end() + 1, (m.group(1) or "").strip() or "object") for m in heads
    ]
    ends = [m.start() for m in heads] + [len(text)]
    blocks: list[NDArray[np.float64]] = []
    defined = 0
    objects: list[tuple[str, list[NDArray[np.int64]]]] = []
    for (begin, name), stop in zip(bounds, ends, strict=True):
        body = text[begin:stop]
        if name in NOT_LEAVES:
            # Count its vertices (later objects' indices count them), parse nothing.
            has_branches |= name == BRANCHES
            n = len(_VERTEX.findall(body))
            blocks.append(np.zeros((n, 3)))
            defined += n
            continue
        lines = body.splitlines()
        v_rows = [line.split(None, 4)[1:4] for line in lines if line[:2] in ("v ", "v\t")]
        try:
            v = np.array(v_rows, dtype=np.float64).reshape(-1, 3)
        except ValueError:
            bad = next((r for r in v_rows if len(r) != 3), None)
            what = (
                f"a vertex needs 3 coordinates, got {bad}"
                if bad
                else "a coordinate is not a number"
            )
            raise GeometryError(f"{path}: object {name!r}: {what}") from None
        blocks.append(v)
        # A comment may end a face line ("f 1 2 3 # a leaf", as some tools write).
        f_lines = [
            (i, line[2:].split("#", 1)[0])
            for i, line in enumerate(lines)
            if line[:2] in ("f ", "f\t")
        ]
        faces: Any = []
        joined = " ".join(f for _, f in f_lines)
        counts = {len(f.split()) for _, f in f_lines}
        fast = "/" not in joined and "-" not in joined and len(counts) == 1 and min(counts) >= 3
        if f_lines and fast:
            # The common case (and what this module writes): positive plain indices.
            try:
                idx = np.array(joined.split(), dtype=np.int64).reshape(len(f_lines), -1) - 1
            except ValueError:  # not whole numbers: the slow path names the line
                fast = False
            else:
                if idx.min() >= 0 and idx.max() < defined + len(v):
                    faces = idx
                else:
                    fast = False
        if f_lines and not fast:
            v_before = np.cumsum([line[:2] in ("v ", "v\t") for line in lines])
            first_line = text.count("\n", 0, begin) + 1  # only on this slow path
            for i, f in f_lines:
                where = f"{path}: line {first_line + i}"
                try:
                    face = np.array([int(t.split("/", 1)[0]) for t in f.split()], dtype=np.int64)
                except ValueError:
                    raise GeometryError(
                        f"{where}: a face index is not a whole number: 'f {f.strip()}'"
                    ) from None
                # Negative indices count back from the last vertex defined so far.
                face = np.where(face > 0, face - 1, defined + int(v_before[i]) + face)
                if len(face) < 3 or face.min() < 0 or face.max() >= defined + len(v):
                    raise GeometryError(
                        f"{where}: a face needs 3 or more defined vertices: 'f {f.strip()}'"
                    )
                faces.append(face)
        defined += len(v)
        if len(faces):
            objects.append((name, faces))
    vertices = np.concatenate(blocks) if blocks else np.zeros((0, 3))
    trees = _OBJ_TREES_LINE.search(text)
    count = int(trees.group(1)) if trees else None
    return vertices, objects, has_branches, _obj_branch_record(text), count


def _branches_not_read(path: Path, why: str = "it carries no branch record") -> None:
    """Warns that the file's ``branches`` object is not read back, and why."""
    warnings.warn(
        f"{path}: its {BRANCHES!r} object is not read ({why}: the cone meshes of "
        "another tool, or an edited file), so the loaded plant is its leaves only and "
        "no wood occludes them: the sky it hid is counted as open",
        stacklevel=4,
    )


def _natural_key(name: str) -> tuple[Any, ...]:
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name))


def _geometries(
    path: Path, ext: str
) -> tuple[
    list[
        tuple[str, NDArray[np.float64], NDArray[np.int64], dict[str, Any], Any, NDArray[np.float64]]
    ],
    bool,
    Any,
    Any,
]:
    """(name, world vertices, triangles, integer face properties, leaf record,
    the node's origin in the world) per object of the file: the properties a
    .ply's ``cluster``, ``tree`` and :data:`LEAF` ones it has, the record a
    .glb mesh's ``extras`` entry :data:`RECORD` (None without); whether it
    has a ``branches`` object, that object's record (None without), and
    what a polarplane .glb records in its scene's ``extras`` (a dict: the up
    axis, the trees; empty without)."""
    import trimesh

    try:
        kwargs: dict[str, Any] = {"process": False}
        if ext == ".obj":
            kwargs.update(
                split_objects=True, split_groups=True, group_material=False, maintain_order=True
            )
        scene: Any = trimesh.load(path, force="scene", **kwargs)
    except (ValueError, IndexError, KeyError, OSError) as err:
        raise GeometryError(f"{path}: cannot read the mesh ({err})") from err
    out = []
    has_branches, branches_record = False, None
    for node in scene.graph.nodes_geometry:
        transform, geom_name = scene.graph[node]
        geom = scene.geometry[geom_name]
        if BRANCHES in (node, geom_name):
            has_branches = True
            record = geom.metadata.get(RECORD) if ext == ".glb" else None
            if isinstance(record, dict) and np.allclose(transform, np.eye(4)):
                branches_record = record.get("branches")
        if not isinstance(geom, trimesh.Trimesh) or {node, geom_name} & set(NOT_LEAVES):
            continue
        v = np.asarray(geom.vertices, dtype=np.float64)
        if not np.allclose(transform, np.eye(4)):
            v = v @ transform[:3, :3].T + transform[:3, 3]
        raw = geom.metadata.get("_ply_raw", {}).get("face", {}).get("data")
        # A structured array from binary .ply, a dict of arrays from ASCII .ply.
        if isinstance(raw, dict):
            names: tuple[str, ...] = tuple(raw)
        else:
            names = (raw.dtype.names or ()) if raw is not None else ()
        props = {
            p: np.asarray(raw[p], dtype=np.int64).reshape(-1)
            for p in ("cluster", "tree", LEAF)
            if p in names
        }
        record = geom.metadata.get(RECORD) if ext == ".glb" else None
        faces = np.asarray(geom.faces, dtype=np.int64)
        out.append((str(node), v, faces, props, record, np.asarray(transform[:3, 3], np.float64)))
    out.sort(key=lambda t: _natural_key(t[0]))
    made = scene.metadata.get(RECORD) if isinstance(scene.metadata, dict) else None
    return out, has_branches, branches_record, made if isinstance(made, dict) else {}


def _record_labels(record: Any, key: str, n: int) -> NDArray[np.int64] | None:
    """The whole numbers a .glb leaf record keeps under ``key``, one per leaf
    of its ``n`` (``leaf_branch``, ``leaf_cluster``, ``leaf_tree``), or None
    when it has none or they do not fit."""
    if not isinstance(record, dict) or key not in record:
        return None
    try:
        a = np.asarray(record[key], dtype=np.int64)
    except (TypeError, ValueError, OverflowError):
        return None
    return a if a.shape == (n,) else None


def _recorded_leaves(
    faces: NDArray[np.int64], props: dict[str, Any], record: Any
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]] | str | None:
    """The leaves that polarplane wrote as fans, from a .ply's :data:`LEAF`
    property or a .glb's record: the vertex indices of each leaf's polygon (L, K)
    (padded with its last one), the index of its first triangle and its index
    in the plant it was saved from. None without a record; the reason, if the
    record does not describe these triangles (the file was edited)."""
    if LEAF in props:
        leaf = props[LEAF]
        firsts = np.flatnonzero(np.r_[True, leaf[1:] != leaf[:-1]])
        counts = np.diff(np.r_[firsts, len(leaf)])
        keys = leaf[firsts]
    elif isinstance(record, dict) and "leaf_triangles" in record:
        try:
            counts = np.asarray(record["leaf_triangles"], dtype=np.int64)
            keys = np.asarray(record.get("leaves", []), dtype=np.int64)
        except (TypeError, ValueError, OverflowError):
            return "its leaf record is not lists of whole numbers"
        if counts.ndim != 1 or keys.shape != counts.shape or counts.min(initial=1) < 1:
            return "its leaf record is not a count of triangles and an index per leaf"
        if counts.sum() != len(faces):
            return f"its leaf record does not add up to its {len(faces)} triangles"
        firsts = np.cumsum(counts) - counts
    else:
        return None
    # A fan: every triangle starts at its leaf's first vertex and goes on
    # from the previous triangle's last one.
    leaf_of = np.repeat(np.arange(len(counts)), counts)
    later = np.ones(len(faces), dtype=bool)
    later[firsts] = False
    fan = (faces[:, 0] == faces[firsts[leaf_of], 0]).all() and np.array_equal(
        faces[later, 1], faces[np.flatnonzero(later) - 1, 2]
    )
    if not fan:
        return "its triangles are not the fans its leaf record describes"
    k = int(counts.max()) + 2
    # Vertex m >= 2 of a leaf is the last of its triangle m - 2 (its last, past the end).
    tri = firsts[:, None] + np.minimum(np.arange(k - 2)[None, :], counts[:, None] - 1)
    polygon = np.concatenate([faces[firsts, :2], faces[tri, 2]], axis=1)
    return polygon, firsts, keys


def _join_quads(tri: NDArray[np.float64]) -> NDArray[np.float64] | list[NDArray[np.float64]]:
    """Polygons from triangles (T, 3, 3): consecutive coplanar pairs sharing an
    edge in opposite directions become one quad, if that quad is a leaf the
    plant accepts (flat and convex: ``_core.PlantCore.usable_leaves``);
    otherwise the pair stays two triangles."""
    if len(tri) % 2 == 0 and len(tri):
        a, b = tri[0::2], tri[1::2]
        # The fans this module writes, (0, 1, 2) (0, 2, 3), and trimesh's OBJ
        # quads, (0, 1, 2) (2, 3, 0): all pairs at once.
        for first, second, third in ((0, 1, 2), (2, 0, 1)):
            if np.array_equal(b[:, first], a[:, 0]) and np.array_equal(b[:, second], a[:, 2]):
                quads = np.concatenate([a, b[:, third : third + 1]], axis=1)
                ok = _core.PlantCore.usable_leaves(np.ascontiguousarray(quads))
                if ok.all():
                    return quads
                # A dart or a bent card: those pairs stay triangles, in order.
                out: list[NDArray[np.float64]] = []
                for k in range(len(quads)):
                    out.extend([quads[k]] if ok[k] else [a[k], b[k]])
                return out
    polys: list[NDArray[np.float64]] = []
    d, _ = _scaled_edges(tri)
    normals = np.cross(d[:, 1], d[:, 2])
    lengths = np.linalg.norm(normals, axis=1)
    unit = normals / np.maximum(lengths, 1e-300)[:, None]
    i = 0
    while i < len(tri):
        if i + 1 < len(tri) and float(unit[i] @ unit[i + 1]) > 1.0 - 1e-9:
            a, b = tri[i], tri[i + 1]
            quad = None
            for r in range(3):
                # Rotate triangle a so that the candidate shared edge is a[2] -> a[0].
                p = np.roll(a, -r, axis=0)
                for s in range(3):
                    q = np.roll(b, -s, axis=0)
                    if np.array_equal(q[0], p[0]) and np.array_equal(q[1], p[2]):
                        quad = np.stack([p[0], p[1], p[2], q[2]])
                        break
                if quad is not None:
                    break
            if quad is not None and _core.PlantCore.usable_leaves(quad[None])[0]:
                polys.append(quad)
                i += 2
                continue
        polys.append(tri[i])
        i += 1
    return polys


def _pad(polygons: list[NDArray[np.float64]], k: int | None = None) -> NDArray[np.float64]:
    """(N, K, 3) from polygons of up to K vertices, repeating each one's last vertex."""
    k = k or max(len(p) for p in polygons)
    out = np.empty((len(polygons), k, 3))
    for i, p in enumerate(polygons):
        out[i, : len(p)] = p
        out[i, len(p) :] = p[-1]
    return out


def _pad_to(a: NDArray[np.float64], k: int) -> NDArray[np.float64]:
    """(N, k, 3) from (N, K <= k, 3), repeating the last vertex."""
    if a.shape[1] == k:
        return a
    return np.concatenate([a, np.repeat(a[:, -1:], k - a.shape[1], axis=1)], axis=1)


def _scaled_edges(faces: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The edges from each face's first vertex (F, K, 3) divided by their
    largest coordinate m, and m (F,) (0 for a face of one point, whose
    edges stay 0): products of them neither overflow nor underflow."""
    d = faces - faces[:, :1]
    m = np.abs(d).max(axis=(1, 2), initial=0.0)
    return d / np.where(m > 0.0, m, 1.0)[:, None, None], m


def _check_faces(
    path: Path,
    parts: list[tuple[str, NDArray[np.float64], NDArray[np.float64]]],
    exact: bool = False,
) -> None:
    """GeometryError for the first face, of (object name, (N, K, 3) faces,
    the object's origin (3,)) parts, with a non-finite coordinate or zero
    area; the message names object and face.

    Zero area: at most 1e-12 m^2 (as :meth:`Plant.from_leaves` has it) or,
    unless the coordinates are ``exact`` (an .obj's float64 text), at most
    1e-14 of the face's largest coordinate about its object's origin
    squared, the rounding of float32 files (whose positions are about it)."""
    k = max(a.shape[1] for _, a, _ in parts)
    faces = np.concatenate([_pad_to(a, k) for _, a, _ in parts])
    offsets = np.cumsum([0] + [len(a) for _, a, _ in parts])

    def where(g: int) -> str:
        o = int(np.searchsorted(offsets, g, side="right")) - 1
        return f"{path}: face {g - int(offsets[o])} of object {parts[o][0]!r}"

    bad = ~np.isfinite(faces).all(axis=(1, 2))
    if bad.any():
        raise GeometryError(f"{where(int(np.flatnonzero(bad)[0]))} has a non-finite coordinate")
    # Vector area (Newell): half the sum of the fan's cross products, of the
    # edges divided by their largest coordinate m (the area is m^2 times
    # it), so that a face 1e300 m or 1e-100 m wide is judged by its own
    # area, not one that overflowed (called zero) or underflowed.
    d, m = _scaled_edges(faces)
    area = 0.5 * np.linalg.norm(np.cross(d[:, 1:-1], d[:, 2:]).sum(axis=1), axis=1)
    origins = np.concatenate([np.broadcast_to(o, (len(a), 3)) for _, a, o in parts])
    scale = np.abs(faces - origins[:, None, :]).max(axis=(1, 2), initial=1.0)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        least = 1e-12 / m**2 if exact else np.maximum(1e-12 / m**2, 1e-14 * (scale / m) ** 2)
    zero = (m == 0.0) | (area <= least)
    if zero.any():
        raise GeometryError(f"{where(int(np.flatnonzero(zero)[0]))} has zero area")


def load_leaves(
    path: str | Path, up: str | None = None
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Leaf polygons (L, K, 3) [m] and cluster labels (L,) read from ``path``."""
    parts = load_parts(path, up)
    return parts.leaves, parts.clusters


def load_leaves_and_trees(
    path: str | Path, up: str | None = None
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.int64] | None]:
    """:func:`load_leaves` and the tree label of each leaf (L,), or None when
    the file does not say (no ``tree`` .ply property; some leaf object not
    named ``tree_<t>_cluster_<i>``)."""
    parts = load_parts(path, up)
    return parts.leaves, parts.clusters, parts.trees


class MeshParts(NamedTuple):
    """What :func:`load_parts` reads: the arguments of
    :meth:`polarplane.Plant.from_leaves`."""

    #: (L, K, 3) leaf polygons [m] (L = 0 for a saved leafless plant).
    leaves: NDArray[np.float64]
    #: (L,) cluster labels.
    clusters: NDArray[np.int64]
    #: (L,) tree labels, or None when the file does not say.
    trees: NDArray[np.int64] | None
    #: The branches of polarplane's branch record (``from_leaves``'s
    #: ``branches``), or None when the file has none.
    branches: dict[str, Any] | None
    #: (L,) the id of each leaf's branch (-1: none), or None.
    leaf_branch: NDArray[np.int64] | None
    #: The file's count of trees (:data:`TREES`), when it records one that
    #: its tree labels fit: the labels are then the trees' indices, kept.
    tree_count: int | None = None


def load_parts(path: str | Path, up: str | None = None) -> MeshParts:
    """The leaves of ``path`` with their clusters and trees, and the branches
    and each leaf's branch where the file holds polarplane's branch record
    (.obj and .glb that :func:`save_plant` wrote); a ``branches`` object
    without it is warned of and skipped (see the module documentation)."""
    path = Path(path)
    ext = _format(path)
    if not path.is_file():
        raise ParameterError(f"path: no such file {str(path)!r}")
    rot = _Y_TO_Z if _up(up, ext) == "y" else np.eye(3)
    # Per object: (name, polygons (N, K, 3), cluster labels (N,), tree labels
    # (N,) or None, indices in the plant saved (N,) or None, branch ids (N,) or None).
    parts: list[tuple[str, NDArray[np.float64], NDArray[np.int64], Any, Any, Any]] = []
    raw_branches: Any = None
    obj_leaf_branch: list[int] | None = None
    tree_count: Any = None
    if ext == ".obj":
        v, objects, has_branches, obj_record, tree_count = _read_obj(path)
        if isinstance(obj_record, str):
            if has_branches:
                _branches_not_read(path, obj_record)
                has_branches = False
        else:
            raw_branches, obj_leaf_branch = obj_record
        v = v @ rot.T
        first: dict[str, int] = {}
        for index, (name, faces) in enumerate(objects):
            # Objects of one of our cluster names are that cluster (in leaf order).
            label = first.setdefault(name, index) if _CLUSTER_NAME.match(name) else index
            a = v[faces] if isinstance(faces, np.ndarray) else _pad([v[f] for f in faces])
            parts.append((name, a, np.full(len(a), label, dtype=np.int64), None, None, None))
        if parts:
            _check_faces(path, [(name, a, np.zeros(3)) for name, a, *_ in parts], exact=True)
    else:
        checks: list[tuple[str, NDArray[np.float64], NDArray[np.float64]]] = []
        # As parts, but for another tool's triangles, still to be joined in
        # pairs: (True, name, triangles, cluster, tree or None, None, None).
        read: list[tuple[bool, str, NDArray[np.float64], Any, Any, Any, Any]] = []
        geometries, has_branches, raw_branches, made = _geometries(path, ext)
        file_up, tree_count = made.get("up"), made.get(TREES)
        if ext == ".ply":
            tree_count = _ply_tree_count(path)
        if up is None and file_up in ("y", "z"):
            # The up axis the file says it was written with (save_plant's up=).
            rot = _Y_TO_Z if file_up == "y" else np.eye(3)
        for index, (name, v, faces, props, record, origin) in enumerate(geometries):
            if len(faces) == 0:
                continue
            v, origin = v @ rot.T, origin @ rot.T
            labelled = "cluster" in props or "tree" in props
            clusters = props.get("cluster", np.zeros(len(faces), dtype=np.int64))
            trees = props.get("tree")
            leaves = _recorded_leaves(faces, props, record)
            if isinstance(leaves, str):
                warnings.warn(
                    f"{path}: object {name!r}: {leaves} (edited by another tool?), so its "
                    "leaves are read as another tool's: triangles joined in pairs where they "
                    "form flat convex quads",
                    stacklevel=3,
                )
            elif leaves is not None:
                # Written by polarplane: each leaf as it was.
                polygon, firsts, keys = leaves
                a = v[polygon]
                checks.append((name, a, origin))
                labels = clusters[firsts] if labelled else np.full(len(a), index, dtype=np.int64)
                tree_labels = None if trees is None else trees[firsts]
                # A lit scene's one leaves mesh records its leaves' clusters and trees.
                own = _record_labels(record, "leaf_cluster", len(keys))
                labels = labels if own is None else own
                own_trees = _record_labels(record, "leaf_tree", len(keys))
                tree_labels = tree_labels if own_trees is None else own_trees
                bearers = _record_labels(record, "leaf_branch", len(keys))
                read.append((False, name, a, labels, tree_labels, keys, bearers))
                continue
            tri = v[faces]  # (T, 3, 3)
            checks.append((name, tri, origin))
            if labelled:
                # One cluster per run of equal labels (PLY: face properties).
                change = clusters[1:] != clusters[:-1]
                if trees is not None:
                    change |= trees[1:] != trees[:-1]
                starts = np.flatnonzero(np.r_[True, change])
                ends = np.r_[starts[1:], len(clusters)]
                for s, e in zip(starts, ends, strict=True):
                    tree = None if trees is None else int(trees[s])
                    read.append((True, name, tri[s:e], int(clusters[s]), tree, None, None))
            else:
                read.append((True, name, tri, index, None, None, None))
        if checks:
            _check_faces(path, checks)
        for join, name, a, labels, tree_labels, keys, bearers in read:
            if join:
                joined = _join_quads(a)
                a = joined if isinstance(joined, np.ndarray) else _pad(joined)
                labels = np.full(len(a), labels, dtype=np.int64)
                tree_labels = None if tree_labels is None else np.full(len(a), tree_labels)
            parts.append((name, a, labels, tree_labels, keys, bearers))
    branches: dict[str, Any] | None = None
    if raw_branches is not None:
        decoded = _branches_of_record(raw_branches, rot)
        if isinstance(decoded, str):
            _branches_not_read(path, decoded)
        else:
            branches = decoded
    elif has_branches:
        _branches_not_read(path)
    if not parts:
        if branches is None:
            raise GeometryError(f"{path}: the file has no faces (leaves)")
        none = np.zeros(0, dtype=np.int64)
        count = _tree_count(tree_count, branches["tree"], path)
        return MeshParts(np.zeros((0, 3, 3)), none, None, branches, none, count)
    k = max(a.shape[1] for _, a, *_ in parts)
    polygons = np.concatenate([_pad_to(a, k) for _, a, *_ in parts])
    labels = np.concatenate([c for _, _, c, *_ in parts])
    # Trees: from the .ply property, else from the names when all carry one.
    trees_read: NDArray[np.int64] | None = None
    if all(t is not None for *_, t, _, _ in parts):
        trees_read = np.concatenate([t for *_, t, _, _ in parts]).astype(np.int64)
    else:
        named = [_TREE_CLUSTER.match(name) for name, *_ in parts]
        if all(named):
            counts = [len(a) for _, a, *_ in parts]
            trees_read = np.repeat([int(m.group(1)) for m in named if m], counts).astype(np.int64)
    leaf_branch: NDArray[np.int64] | None = None
    if branches is not None:
        if ext == ".obj":
            if obj_leaf_branch is not None and len(obj_leaf_branch) == len(polygons):
                leaf_branch = np.asarray(obj_leaf_branch, dtype=np.int64)
        elif all(b is not None for *_, b in parts):
            leaf_branch = np.concatenate([b for *_, b in parts])
        if leaf_branch is None:
            warnings.warn(
                f"{path}: its record of which branch bears each leaf is missing or does not "
                f"fit its {len(polygons)} leaves (an edited file?), so the leaves load without "
                "their branches: the wood still occludes, but levels of detail group the "
                "leaves by cluster",
                stacklevel=3,
            )
    # Leaves polarplane wrote come back in the order of the plant saved.
    if all(keys is not None for *_, keys, _ in parts):
        order = np.argsort(np.concatenate([keys for *_, keys, _ in parts]), kind="stable")
        polygons, labels = polygons[order], labels[order]
        trees_read = None if trees_read is None else trees_read[order]
        leaf_branch = None if leaf_branch is None else leaf_branch[order]
    count = None
    if trees_read is not None:
        wood = np.zeros(0, np.int64) if branches is None else branches["tree"]
        count = _tree_count(tree_count, np.concatenate([trees_read, wood]), path)
    return MeshParts(polygons, labels, trees_read, branches, leaf_branch, count)


#: Most trees a file's :data:`TREES` count may claim beyond those its
#: records name: the empty trees after the last one with leaves or branches
#: (a level of detail's). More is an edited file's, refused, since per-tree
#: arrays (Visibility_1's crowns) would be allocated for every one.
MAX_EMPTY_TREES = 65536


def _tree_count(count: Any, labels: NDArray[np.int64], path: Path) -> int | None:
    """The :data:`TREES` count a file records, if it is a whole number that
    its tree ``labels`` fit (0 <= label < count; else an edited file's, and
    None: the labels are then numbered again in order). GeometryError if it
    claims more than :data:`MAX_EMPTY_TREES` trees past its labels."""
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        return None
    named = int(labels.max()) + 1 if len(labels) else 0
    if count - named > MAX_EMPTY_TREES:
        raise GeometryError(
            f"{path}: records {count} trees, {count - named} of them with no leaf or "
            f"branch in the file; at most {MAX_EMPTY_TREES} such are read"
        )
    return count if len(labels) == 0 or 0 <= labels.min() <= labels.max() < count else None
