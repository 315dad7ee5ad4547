"""Make the sky figures of docs/sky.md and README.md (python docs/make_sky_figures.py).

- docs/figures/sky_strip.png: fisheye skies of the default scene at 7, 12, 18 h
  (true colour, one exposure for the three), seen from below, north up, east left.
- docs/figures/sky_day.png: zenith luminance, diffuse horizontal and direct
  normal illuminance over the default day, model and calibrated.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from polarplane.commands.sky import (
    _decorate,
    _plot_day,
    compute_sky_day,
    day_exposure,
    render_true_colour,
)
from polarplane.scene_file import default_scene
from polarplane.sun import Site

FIGURES = Path(__file__).resolve().parent / "figures"


def main() -> None:
    FIGURES.mkdir(exist_ok=True)
    scene = default_scene()
    site = Site(scene.latitude, scene.longitude)
    day_of_year = scene.day_of_year
    turbidity = scene.sky.turbidity
    strip = compute_sky_day(site, day_of_year, [7.0, 12.0, 18.0], turbidity, "clearsky")
    exposure = day_exposure(strip)
    fig, axes = plt.subplots(1, 3, figsize=(10.5, 3.9), dpi=110)
    for ax, h, sky in zip(axes, strip.hours, strip.skies, strict=True):
        render_true_colour(ax, sky, 300, exposure)
        _decorate(
            ax,
            f"{h:g} h solar time\nsun elevation {90 - float(sky.sun.zenith_deg):.0f} deg, "
            f"azimuth {float(sky.sun.azimuth_deg):.0f} deg",
        )
    fig.suptitle(
        "Preetham sky (T=3, calibrated to pvlib clear sky), Valencia, day 175\n"
        "fisheye looking up: north top, east LEFT; one exposure for the three",
        fontsize=10,
        y=1.06,
    )
    fig.tight_layout()
    fig.savefig(FIGURES / "sky_strip.png", bbox_inches="tight")
    plt.close(fig)

    day = compute_sky_day(site, day_of_year, list(scene.solar_times), turbidity, "clearsky")
    path = _plot_day(day, FIGURES, plt)
    path.replace(FIGURES / "sky_day.png")


if __name__ == "__main__":
    main()
