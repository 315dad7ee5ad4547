"""Cost of the sky: Preetham XYZ per direction, the calibration quadrature, the sun's
position and one day of ``polarplane sky`` skies (no images)."""

from __future__ import annotations

import numpy as np

import polarplane as pp
from common import best_of, report
from polarplane.commands.sky import compute_sky_day

SITE = pp.Site(39.28583, -0.26917)


def main() -> None:
    sky = pp.PreethamSky(pp.sun_position(SITE, 175, 12.0), 3.0)
    rng = np.random.default_rng(0)
    d = rng.normal(size=(1_000_000, 3))
    d[:, 2] = np.abs(d[:, 2])
    rows = []
    t = best_of(lambda: sky.xyz(d), repeat=3)
    rows.append(["PreethamSky.xyz, 1e6 directions", t, 1e6 / t])
    for n in (32, 96):
        t = best_of(lambda n=n: pp.diffuse_horizontal_illuminance(sky, n=n))
        rows.append([f"diffuse_horizontal_illuminance n={n} ({2 * n * n} dirs)", t, 1 / t])
    t = best_of(lambda: pp.calibrate(pp.PreethamSky(sky.sun, 3.0), SITE))
    rows.append(["calibrate (clearsky, incl. sun spectrum)", t, 1 / t])
    hours = np.arange(0.0, 24.0, 0.25)
    t = best_of(lambda: pp.sun_position(SITE, 175, hours), repeat=3)
    rows.append(["sun_position, 96 solar times (EoT iteration)", t, 96 / t])
    t = best_of(
        lambda: compute_sky_day(SITE, 175, [float(h) for h in range(6, 20)], 3.0, "clearsky"),
        repeat=1,
        warmup=0,
    )
    rows.append(["compute_sky_day 6-19 h (+ 0.25 h series)", t, 1 / t])
    report("sky", "Sky model costs", ["what", "best time [s]", "per second"], rows)


if __name__ == "__main__":
    main()
