"""Exports of a lit scene: the tree and its ground as glTF with per-hour vertex colours.

:func:`save_lit_glb` writes one binary glTF (.glb, Y-up as glTF prescribes)
with up to four meshes:

- ``leaves``: each leaf its own 4 vertices (two triangles wound so their
  normal is the leaf's front normal), so each leaf has one colour;
  ``COLOR_0`` is the front faces' colour at the scene's brightest hour, and
  for every hour ``HH:MM`` the application-specific attributes
  ``_COLOR_HHMM`` (RGBA float, the colour at that hour) and ``_LUX_HHMM``
  (float, the leaf front face's total illuminance [lux]);
- ``leaf_backs``: the same leaves wound the other way, with the back faces'
  colours and illuminance in the same attributes (only when the lighting
  computed the back faces, ``pp.illuminate(..., back_faces=True)``, the
  default);
- ``branches``: cone meshes in the bark colour, with the branches' records
  in their ``extras`` (:func:`polarplane.mesh_io.branch_record`);
- ``ground``: the ground mesh, ``COLOR_0`` and ``_COLOR_HHMM`` from its
  vertices' illuminance (sky with occlusion plus sun with shadow).

A colour is the displayed value of a Lambertian surface under that hour's
illuminance with the day's single exposure (``rho E / pi * exposure``,
then the filmic curve of ``filmic`` (``from polarplane.render import filmic``), linear RGB as
glTF's COLOR_0 prescribes). Materials are white and unlit
(``KHR_materials_unlit``, with a matte fallback), so a viewer shows the
vertex colours as they are instead of shading them again: with ``leaf_backs``, ``leaves`` and
``leaf_backs`` are single-sided (material 1), so a viewer culls whichever
face looks away and each side of a leaf shows its own light; everything
else (and the leaves, when the backs were not computed) is double-sided
(material 0); a viewer that ignores ``doubleSided`` shows both coincident
faces and they flicker. In trimesh (``trimesh.load(path).geometry["leaves"]``)
COLOR_0 is ``mesh.visual.vertex_attributes["color"]`` and the hours'
attributes are ``mesh.vertex_attributes["_COLOR_1200"]``, ``["_LUX_1200"]``,
...; ``pp.Plant.load`` reads the file's leaves back (not their backs nor the
ground), leaf for leaf in the plant's order, as the ``leaves`` mesh's
``extras`` record them (key ``polarplane``: ``leaves``, each leaf's index,
``leaf_triangles``, its number of triangles, ``leaf_cluster``, its cluster,
for several trees ``leaf_tree``, and with branches ``leaf_branch``, its
branch's id; see :mod:`polarplane.mesh_io`), and the branches from theirs.
The scene's ``extras`` (key ``polarplane``) record the hours [h], exposure
[m^2/cd], method and what made it (the caller's ``metadata``; a NaN or
infinite number there is written as ``null``, so the file's JSON is strict).
The exposure must be a finite number >= 0.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from . import colour
from ._checks import check_hour_labels, hour_label, json_finite, number
from .mesh_io import RECORD, branch_record, leaf_record
from .render import BARK_ALBEDO, filmic, ground_colour, ground_outside_wood

if TYPE_CHECKING:
    import trimesh

__all__ = ["hour_label", "save_lit_glb", "surface_colours"]

# Z-up (ours) to Y-up (glTF): (x, y, z) -> (x, z, -y).
_Z_TO_Y = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])


def surface_colours(
    illuminance_xyz: NDArray[np.float64], albedo: Any, exposure: float
) -> NDArray[np.float32]:
    """Display colours (N, 4) RGBA in [0, 1] (linear) of Lambertian surfaces.

    ``illuminance_xyz`` (N, 3) [lux]; ``albedo`` linear sRGB (3,) or (N, 3)
    [-]; ``exposure`` [m^2/cd]. Radiance ``rho E / pi`` in linear sRGB,
    times the exposure, through ``polarplane.render``'s ``filmic``.
    """
    rgb_e = colour.xyz_to_linear_srgb(np.asarray(illuminance_xyz, dtype=np.float64))
    lin = filmic(np.asarray(albedo, dtype=np.float64) * np.maximum(rgb_e, 0.0) / np.pi * exposure)
    return np.concatenate([lin, np.ones((len(lin), 1))], axis=1).astype(np.float32)


def _mesh(vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> trimesh.Trimesh:
    import trimesh  # here, not at import: it takes 1.6 s

    return trimesh.Trimesh(vertices @ _Z_TO_Y.T, faces, process=False)


def _colour(mesh: trimesh.Trimesh, rgba: NDArray[np.float32]) -> None:
    """Sets ``COLOR_0`` of ``mesh``: (V, 4) RGBA in [0, 1] as 8 bits."""
    import trimesh

    mesh.visual = trimesh.visual.ColorVisuals(
        mesh, vertex_colors=np.round(rgba * 255).astype(np.uint8)
    )


def save_lit_glb(
    path: str | Path,
    light: Any,
    exposure: float,
    leaf_albedo: Any = None,
    ground_albedo: Any = None,
    bark_albedo: Any = BARK_ALBEDO,
    metadata: dict[str, Any] | None = None,
) -> Path:
    """Writes the lit plant and ground of ``light`` (a ``pp.illuminate`` result) to ``path``.

    ``exposure`` [m^2/cd] is the day's (the frames'); albedos are linear
    sRGB [-], the leaves' by default the scene's (``Scene.leaf_reflectance``),
    the ground's by default ``ground_colour(Scene.ground_albedo)`` (as the renders').
    See the module docstring for the file's layout.
    """
    # A NaN or infinite exposure made NaN colours and a NaN or Infinity token
    # in the file's JSON, which glTF's (strict) parsers refuse.
    exposure = number("exposure", exposure, 0.0, unit="[m^2/cd]")
    scene = light.scene
    if leaf_albedo is None:
        leaf_albedo = np.asarray(scene.leaf_reflectance, dtype=np.float64)
    if ground_albedo is None:
        ground_albedo = ground_colour(scene.ground_albedo)
    plant, ground = scene.plant, scene.ground
    hours = np.asarray(light.hours, dtype=np.float64)
    check_hour_labels("light.hours", hours)  # they name the per-hour attributes
    brightest = int(np.argmax(np.asarray(light.open_ground_illuminance)))
    front = np.asarray(light.front_xyz, dtype=np.float64)  # (L, H, 3)

    import trimesh

    out = trimesh.Scene()
    # Leaves: 4 own vertices each (a quad as triangles (0, 1, 2), (0, 2, 3)),
    # and their backs wound the other way.
    quads = np.asarray(plant.leaf_vertices, dtype=np.float64)
    n_leaves, k = quads.shape[:2]
    backs = bool(light.info.get("back_faces", True)) and n_leaves > 0
    if n_leaves:
        fan = np.array([[0, i, i + 1] for i in range(1, k - 1)])
        faces = (fan[None] + (k * np.arange(n_leaves))[:, None, None]).reshape(-1, 3)
        sides = [("leaves", faces, front)]
        if backs:
            back = np.asarray(light.back_xyz, dtype=np.float64)
            sides.append(("leaf_backs", faces[:, ::-1], back))
        for name, tris, xyz in sides:
            mesh = _mesh(quads.reshape(-1, 3), tris)
            if name == "leaves":
                # Which triangles make which leaf, so that Plant.load rebuilds them.
                record = leaf_record(np.arange(n_leaves), np.full(n_leaves, k - 2))
                # Its clusters and trees too, as save_plant's nodes name them.
                record["leaf_cluster"] = plant.leaf_cluster.tolist()
                if plant.trees > 1:
                    record["leaf_tree"] = plant.leaf_tree.tolist()
                if len(plant.branch_ids):
                    record["leaf_branch"] = plant.leaf_branch.tolist()
                mesh.metadata[RECORD] = record
            for h, hour in enumerate(hours):
                c = np.repeat(surface_colours(xyz[:, h], leaf_albedo, exposure), k, axis=0)
                mesh.vertex_attributes[f"_COLOR_{hour_label(hour)}"] = c
                mesh.vertex_attributes[f"_LUX_{hour_label(hour)}"] = np.repeat(
                    xyz[:, h, 1].astype(np.float32), k
                )
                if h == brightest:
                    _colour(mesh, c)
            out.add_geometry(mesh, node_name=name, geom_name=name)
    if len(plant.branch_ids):
        bv, bf = plant.branch_mesh(8)
        branches = _mesh(bv, bf)
        from .orientation import horizontal_illuminance

        # Bark: the open horizontal sky + sun of the brightest hour (no shading).
        e_open = horizontal_illuminance(scene.skies[brightest])[None, :]
        bark = surface_colours(e_open, bark_albedo, exposure)
        _colour(branches, np.repeat(bark, len(bv), axis=0))
        # The branches' records, so that Plant.load rebuilds the wood too.
        branches.metadata[RECORD] = {"branches": branch_record(plant, _Z_TO_Y)}
        out.add_geometry(branches, node_name="branches", geom_name="branches")
    if ground is not None:
        g = _mesh(np.asarray(ground.vertices, dtype=np.float64), np.asarray(ground.triangles))
        # (G, H, 3); under the trunk, the neighbours' light (render.ground_outside_wood).
        sky = ground_outside_wood(scene, np.asarray(light.ground_sky_xyz, dtype=np.float64))
        sun_y = np.asarray(light.ground_sun_illuminance, dtype=np.float64)  # (G, H)
        for h, hour in enumerate(hours):
            # The sun's beam in the sky model's sun colour, scaled to its luminance Y.
            sun_xyz = np.asarray(scene.skies[h].sun_normal_xyz, dtype=np.float64)
            chroma = sun_xyz / sun_xyz[1] if sun_xyz[1] > 0 else np.zeros(3)
            e = sky[:, h] + chroma[None, :] * sun_y[:, h : h + 1]
            c = surface_colours(e, ground_albedo, exposure)
            g.vertex_attributes[f"_COLOR_{hour_label(hour)}"] = c
            if h == brightest:
                _colour(g, c)
        out.add_geometry(g, node_name="ground", geom_name="ground")
    # Strict JSON: a caller's non-finite number in ``metadata`` as null.
    out.metadata["polarplane"] = json_finite(
        {
            "hours_h": [float(h) for h in hours],
            "exposure_m2_per_cd": float(exposure),
            "colour_attributes": [f"_COLOR_{hour_label(h)}" for h in hours],
            "illuminance_attributes": [f"_LUX_{hour_label(h)}" for h in hours],
            "COLOR_0_hour_h": float(hours[brightest]),
            **(metadata or {}),
        }
    )
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    single = {"leaves", "leaf_backs"} if backs else set()
    p.write_bytes(_materials(out.export(file_type="glb"), single))
    return p


def _materials(glb: bytes, single_sided: set[str]) -> bytes:
    """The GLB with matte white materials (glTF: base colour x COLOR_0, so the
    vertex colours show as they are): material 0 double-sided, on every mesh
    but those named in ``single_sided``, which get material 1 (single-sided)."""
    import json
    import struct

    magic, version, _ = struct.unpack("<4sII", glb[:12])
    json_len, json_type = struct.unpack("<II", glb[12:20])
    if magic != b"glTF" or json_type != 0x4E4F534A:
        return glb
    doc = json.loads(glb[20 : 20 + json_len])
    rest = glb[20 + json_len :]
    # Unlit (KHR_materials_unlit): the colours are the light already, so a
    # viewer that knows the extension adds no shading of its own; one that
    # does not falls back to the matte white material.
    matte = {"metallicFactor": 0.0, "roughnessFactor": 1.0}
    unlit: dict[str, dict[str, Any]] = {"KHR_materials_unlit": {}}
    doc["materials"] = [
        {
            "name": "vertex colour",
            "doubleSided": True,
            "pbrMetallicRoughness": matte,
            "extensions": unlit,
        },
        {
            "name": "vertex colour, one side",
            "doubleSided": False,
            "pbrMetallicRoughness": matte,
            "extensions": unlit,
        },
    ]
    used = doc.setdefault("extensionsUsed", [])
    if "KHR_materials_unlit" not in used:
        used.append("KHR_materials_unlit")
    for mesh in doc.get("meshes", []):
        for prim in mesh.get("primitives", []):
            prim["material"] = int(mesh.get("name") in single_sided)
    text = json.dumps(doc, separators=(",", ":"), allow_nan=False).encode()
    text += b" " * (-len(text) % 4)
    body = struct.pack("<II", len(text), 0x4E4F534A) + text + rest
    return struct.pack("<4sII", magic, version, 12 + len(body)) + body
