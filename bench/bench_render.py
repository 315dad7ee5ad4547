"""Render speed: a 1024 x 768 frame of the paper preset tree on its ground.

The scene is the demo's: ``pp.tree("paper", seed=1)`` (3268 leaves, 1356
branch cones) on ``pp.Ground()`` (20 m, 0.5 m cells: 3200 triangles), seen by
the camera of examples/demo.toml. Its illumination is a STAND-IN built from
the ray-casting API only (the renderer's cost does not depend on these
values): sky illuminance = the open sky's horizontal illuminance times each
receiver's sky view factor (4 x 8 samples), sun = beam x cos x one shadow ray
from each leaf centre. Timed: ``pp.render`` (the core's frame: camera rays,
shading, a sun shadow ray per ground/branch sample) at 1 and 4 samples per
pixel, ``pp.render_hours`` of the 14 hours 6-19 h (each camera ray traced once,
shaded 14 times), and ``RenderLight.from_sky`` (the sky table, per hour).

Run: ``.venv/bin/python bench/bench_render.py``. The figures of docs/render.md
come from the demo itself (docs/make_render_figures.py).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

import polarplane as pp
from polarplane.render import open_sky_xyz
from polarplane.scene_file import default_scene

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import best_of, report

SITE = pp.Site(latitude=39.28583, longitude=-0.26917)


def paper_tree() -> pp.RenderGeometry:
    """The paper preset (seed 1) on the default ground."""
    return pp.RenderGeometry.from_plant(pp.tree("paper", seed=1), pp.Ground())


def stand_in_light(geom: pp.RenderGeometry, solar_time: float, day: int = 175) -> pp.RenderLight:
    """A daylight-like illumination for the look (see the module docstring)."""
    sun = pp.sun_position(SITE, day_of_year=day, solar_time=solar_time)
    sky = pp.calibrate(pp.PreethamSky(sun, turbidity=3.0), SITE)
    ambient = open_sky_xyz(sky)
    s = np.asarray(sun.direction, dtype=float)
    sun_xyz = np.asarray(sky.sun_normal_xyz) if s[2] > 0 else np.zeros(3)
    scene = geom.scene
    leaves = np.asarray(geom.leaves)
    centres = leaves.mean(axis=1)
    normals = np.cross(leaves[:, 2] - leaves[:, 0], leaves[:, 3] - leaves[:, 1])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    ids = np.arange(len(leaves))
    svf_f = scene.sky_view_factor(centres, normals, 4, 8, ignore_id=ids)
    svf_b = scene.sky_view_factor(centres, -normals, 4, 8, ignore_id=ids)
    vis = scene.sun_visibility(centres, s, normals, ignore_id=ids)
    cos = normals @ s
    front = ambient * svf_f[:, None] + sun_xyz * (np.maximum(cos, 0) * vis)[:, None]
    back = ambient * svf_b[:, None] + sun_xyz * (np.maximum(-cos, 0) * vis)[:, None]
    gv = geom.ground_vertices + np.array([0, 0, 1e-4])
    up = np.tile([0.0, 0.0, 1.0], (len(gv), 1))
    ground_sky = ambient * scene.sky_view_factor(gv, up, 4, 8)[:, None]
    return pp.RenderLight.from_sky(sky, front, back, ground_sky)


def demo_camera() -> pp.Camera:
    """The camera of examples/demo.toml."""
    c = default_scene().camera
    assert c.position is not None and c.target is not None
    return pp.Camera(c.position, c.target, fov_deg=c.fov_deg, width=c.width, height=c.height)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="timed runs per setting")
    args = ap.parse_args()
    geom = paper_tree()
    camera = demo_camera()
    noon = stand_in_light(geom, 12.0)
    sun = pp.sun_position(SITE, day_of_year=175, solar_time=12.0)
    sky = pp.calibrate(pp.PreethamSky(sun, turbidity=3.0), SITE)
    n = geom.n_leaves
    rows = []
    for spp in (1, 4):
        sec = best_of(lambda spp=spp: pp.render(geom, noon, camera, spp=spp), repeat=args.repeat)
        rows.append(
            [
                "pp.render",
                f"{camera.width}x{camera.height}",
                spp,
                n,
                sec,
                camera.width * camera.height * spp / sec / 1e6,
            ]
        )
    day = [stand_in_light(geom, float(h)) for h in range(6, 20)]
    sec = best_of(
        lambda: pp.render_hours(geom, day, camera, spp=4), repeat=max(1, args.repeat // 2)
    )
    rows.append(
        [
            "pp.render_hours, 14 hours (per frame)",
            f"{camera.width}x{camera.height}",
            4,
            n,
            sec / len(day),
            camera.width * camera.height * 4 * len(day) / sec / 1e6,
        ]
    )
    z = np.zeros((n, 3))
    zg = np.zeros((geom.n_ground_vertices, 3))
    sec = best_of(lambda: pp.RenderLight.from_sky(sky, z, z, zg), repeat=args.repeat)
    rows.append(["RenderLight.from_sky (128 x 512 sky table)", "", "", n, sec, float("nan")])
    report(
        "bench_render",
        f"Render time of one frame of the paper tree on its ground ({os.cpu_count()} cores)",
        [
            "what",
            "image",
            "spp",
            "leaves",
            f"seconds (best of {args.repeat})",
            "Mrays/s (camera)",
        ],
        rows,
        branches=len(pp.tree("paper", seed=1).branch_ids),
        ground_triangles=len(geom.ground_triangles),
    )


if __name__ == "__main__":
    main()
