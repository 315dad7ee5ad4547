"""Orientation table build time and memory (issue 3: n=32, m=64, defaults, 14 hours < 0.2 s).

"seconds" is the best wall-clock time of 5; "CPU s" the process CPU time of one
call (all threads), which does not depend on the other jobs on the machine.
"""

from __future__ import annotations

import os
import time

import numpy as np

import polarplane as pp
from common import best_of, report
from polarplane.orientation import DEFAULT_SLICES, DEFAULT_STACKS


def cpu_seconds(fn) -> float:
    """Process CPU time [s] (all threads) of one call of ``fn``."""
    t0 = time.process_time()
    fn()
    return time.process_time() - t0


def main() -> None:
    dome = pp.SkyDome()
    hours = 14
    # A smooth anisotropic sky (the build cost does not depend on the values).
    base = 2000.0 + 6000.0 * dome.vertices[:, 2] ** 2 + 3000.0 * np.clip(dome.vertices[:, 0], 0, 1)
    values = np.ascontiguousarray(np.repeat((base[:, None] * np.ones(3))[None], hours, axis=0))
    ground = np.full((hours, 3), 6e4)
    rows = []
    table = None
    for stacks, slices in [(DEFAULT_STACKS, DEFAULT_SLICES), (18, 72)]:

        def build(stacks=stacks, slices=slices):
            t = pp.OrientationTable(dome, values, ground, 0.2, stacks=stacks, slices=slices)
            _ = t.illuminance  # the sector samples are located on first use: include them
            return t

        t = best_of(build, repeat=5)
        cpu = cpu_seconds(build)
        table = build()
        t_sky = best_of(
            lambda table=table: table.with_sky(values, ground, 0.2).illuminance, repeat=5
        )
        cpu_sky = cpu_seconds(lambda table=table: table.with_sky(values, ground, 0.2).illuminance)
        rows.append(
            [
                f"build {stacks}x{slices} ({table.normals.shape[0]} orientations)",
                t,
                cpu,
                table.memory_bytes / 1e6,
            ]
        )
        rows.append([f"with_sky {stacks}x{slices} (hourly product only)", t_sky, cpu_sky, "-"])
        if (stacks, slices) == (DEFAULT_STACKS, DEFAULT_SLICES):
            default_build = t
    # The whole path from 14 Preetham skies: sampling at the dome vertices and the
    # open ground's illuminance (numpy), then the build.
    site = pp.Site(39.28583, -0.26917)
    skies = [pp.PreethamSky(s, 3.0) for s in pp.sun_position(site, 175, np.arange(6.0, 20.0))]
    t = best_of(lambda: pp.OrientationTable.from_skies(skies), repeat=3)
    cpu = cpu_seconds(lambda: pp.OrientationTable.from_skies(skies))
    rows.append(["from_skies, 14 Preetham skies (sampling + build)", t, cpu, "-"])
    table = pp.OrientationTable(dome, values, ground, 0.2)
    normals = np.random.default_rng(1).normal(size=(3000, 3))
    t = best_of(lambda: table.interpolate_illuminance(normals), repeat=5)
    rows.append(["interpolate_illuminance, 3000 normals", t, "-", "-"])
    t = best_of(lambda: table.interpolate_plane(normals[:300], mode="direct"), repeat=3)
    rows.append(["interpolate_plane direct, 300 normals x 14 h", t, "-", "-"])
    t = best_of(lambda: table.interpolate_plane(normals[:300], mode="neighbours"), repeat=3)
    rows.append(["interpolate_plane neighbours, 300 normals x 14 h", t, "-", "-"])
    report(
        "orientation",
        f"Orientation table, n=32 m=64, dome level {dome.level}, {hours} hours "
        f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)",
        ["what", "seconds", "CPU s", "memory MB"],
        rows,
        load_average=os.getloadavg()[0],
        requirement="build 9x36 (defaults), n=32, m=64, 14 hours: < 0.2 s",
        requirement_met=bool(default_build < 0.2),
    )


if __name__ == "__main__":
    main()
