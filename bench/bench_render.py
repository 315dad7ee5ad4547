"""Render speed: a 1024 x 768 frame of a ~3000-leaf tree above a ground mesh.

The scene is synthetic (until the plant presets are on main): 3000 random
square leaves of side 0.1 m in a sphere of radius 1.5 m on a trunk cone and a
few branch cones, over a 20 m ground of 0.5 m cells (3200 triangles). Its
illumination is a STAND-IN for the project's pipeline, only so the frame looks
like daylight: sky illuminance = the sky's open horizontal illuminance times
each receiver's sky view factor (ray cast, 4 x 8 samples), sun = beam x cos x
one shadow ray from each leaf centre. The renderer's cost does not depend on
these values.

Run: ``.venv/bin/python bench/bench_render.py [--figures]``; with --figures
it also writes docs/figures/render_*.png (noon and 7:00 with the noon exposure).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

import polarplane as pp
from polarplane.render import branch_cones

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import best_of, report

FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"
SITE = pp.Site(latitude=39.28583, longitude=-0.26917)


def synthetic_tree(n_leaves: int = 3000, seed: int = 1) -> pp.RenderGeometry:
    """Random square leaves in a sphere on a trunk, over a ground grid."""
    rng = np.random.default_rng(seed)
    centre = np.array([0.0, 0.0, 3.0])
    u = rng.normal(size=(n_leaves, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    c = centre + u * 1.5 * rng.uniform(0, 1, (n_leaves, 1)) ** (1 / 3)
    n = rng.normal(size=(n_leaves, 3)) + np.array([0, 0, 1.5])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t = np.cross(n, rng.normal(size=(n_leaves, 3)))
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(n, t)
    h = 0.05
    leaves = np.stack(
        [c - h * t - h * b, c + h * t - h * b, c + h * t + h * b, c - h * t + h * b], 1
    )
    # The trunk, then six limbs from its top towards the crown.
    base = [[0.0, 0.0, 0.0]]
    axis = [[0.0, 0.0, 1.0]]
    length, r0, r1 = [2.4], [0.15], [0.09]
    for k in range(6):
        a = 2 * np.pi * k / 6
        d = np.array([np.cos(a) * 0.7, np.sin(a) * 0.7, 0.7])
        base.append([0.0, 0.0, 2.3])
        axis.append(list(d))
        length.append(1.3)
        r0.append(0.07)
        r1.append(0.02)
    cones = branch_cones(base, axis, length, r0, r1)
    g = np.linspace(-10, 10, 41)
    x, y = np.meshgrid(g, g)
    verts = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    i = np.arange(40)
    jj, ii = np.meshgrid(i, i, indexing="ij")
    v00 = (jj * 41 + ii).ravel()
    tris = np.concatenate(
        [np.stack([v00, v00 + 1, v00 + 42], 1), np.stack([v00, v00 + 42, v00 + 41], 1)]
    )
    return pp.RenderGeometry(
        leaves=leaves, branches=cones, ground_vertices=verts, ground_triangles=tris
    )


def stand_in_light(geom: pp.RenderGeometry, solar_time: float, day: int = 175) -> pp.RenderLight:
    """A daylight-like illumination for the look (see the module docstring)."""
    sun = pp.sun_position(SITE, day_of_year=day, solar_time=solar_time)
    sky = pp.calibrate(pp.PreethamSky(sun, turbidity=3.0), SITE)
    table = pp.SkyTable.from_sky(sky)
    # Open horizontal sky illuminance of the table: sum of L cos(theta) dOmega.
    ne, na = table.xyz.shape[:2]
    el = np.radians((np.arange(ne) + 0.5) * 90 / ne)
    w = np.sin(el) * np.cos(el) * (np.pi / 2 / ne) * (2 * np.pi / na)
    ambient = np.einsum("ijk,i->k", table.xyz, w)
    s = np.asarray(sun.direction, dtype=float)
    sun_xyz = np.asarray(sky.sun_normal_xyz) if s[2] > 0 else np.zeros(3)
    scene = geom.scene
    leaves = np.asarray(geom.leaves)
    centres = leaves.mean(axis=1)
    normals = np.cross(leaves[:, 1] - leaves[:, 0], leaves[:, 2] - leaves[:, 0])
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
    return pp.RenderLight(
        leaf_front_xyz=front,
        leaf_back_xyz=back,
        ground_sky_xyz=ground_sky,
        sky_illuminance_xyz=ambient,
        sun_direction=s,
        sun_normal_xyz=sun_xyz,
        sky=table,
    )


CAMERA = pp.Camera(position=(2.5, -9.0, 1.8), target=(0.0, 0.0, 2.2), fov_deg=50.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figures", action="store_true", help="write docs/figures/render_*.png")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per setting")
    args = ap.parse_args()
    geom = synthetic_tree()
    noon = stand_in_light(geom, 12.0)
    rows = []
    for spp in (1, 4):
        sec = best_of(lambda spp=spp: pp.render(geom, noon, CAMERA, spp=spp), repeat=args.repeat)
        rows.append(["1024x768", spp, geom.n_leaves, sec, 1024 * 768 * spp / sec / 1e6])
    report(
        "bench_render",
        f"Render time of one frame ({os.cpu_count()} cores)",
        ["image", "spp", "leaves", "seconds", "Mrays/s (camera)"],
        rows,
    )
    if args.figures:
        frame = pp.render(geom, noon, CAMERA, spp=4)
        exposure = pp.exposure_for(frame)
        pp.save_png(FIGURES / "render_noon.png", pp.tone_map(frame, exposure))
        dawn = pp.render(geom, stand_in_light(geom, 7.0), CAMERA, spp=4)
        pp.save_png(FIGURES / "render_0700.png", pp.tone_map(dawn, exposure))
        print(f"exposure {exposure:.3g} m^2/cd; wrote {FIGURES}/render_noon.png, render_0700.png")


if __name__ == "__main__":
    main()
