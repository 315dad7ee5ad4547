"""Gap fraction of random canopies against Beer's law (docs/gaps.md).

The canopies of tests/test_canopy_gaps.py (a 12 x 12 x 1 m slab of 5 cm
square leaves, LAI 1.5, centres uniform in it) for three leaf angle
distributions, 8 canopies each, seen from 25 points on the ground 1.25 m
apart through the default 64 x 128 polar plane with ``pp.gap_fraction``.
Per ring: the mean gap fraction, its standard error over the 200 points,
and Beer's law exp(-G(theta) LAI / cos(theta)). Also each distribution's
LAI recovered from the rings (their mean of -ln(gap) cos(theta) / G(theta),
knowing G), the bias over the rings in standard errors, and the effective
LAI ``GapFraction.effective_lai`` reads without knowing G from the rings
below 70 deg (those that cross the slab's depth): pooled over the points,
the mean of the points' own values and its standard error, against the
expectation 2 sum_k w_k G(theta_k) LAI. Writes docs/figures/canopy_gaps.png
and .json. Run: ``.venv/bin/python docs/scripts/canopy_gaps.py`` (about 15 s).
"""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "tests"))
from test_canopy_gaps import (  # noqa: E402
    DEPTH,
    LAI,
    LAI_MAX_DEG,
    POINTS,
    SIDE,
    WIDTH,
    crosses_the_depth,
    expected_lai,
    g_function,
    slab_gaps,
)

KINDS = {
    "spherical": "spherical",
    "horizontal": "horizontal",
    "vertical": "vertical, random azimuth",
}
SEEDS = 8
RINGS, SECTORS = 64, 128


def main() -> None:
    fig, ax = plt.subplots(figsize=(7.0, 4.4))
    out: dict[str, object] = {
        "slab_m": [WIDTH, WIDTH, DEPTH],
        "leaf_side_m": SIDE,
        "lai": LAI,
        "plane": [RINGS, SECTORS],
        "canopies": SEEDS,
        "points": len(POINTS) * SEEDS,
        "lai_max_angle_deg": LAI_MAX_DEG,
    }
    for colour, (kind, label) in zip(("C0", "C1", "C2"), KINDS.items(), strict=True):
        found = slab_gaps(kind, SEEDS, RINGS, SECTORS)
        gaps = found.gap
        theta = np.radians(found.angle_deg)
        inside = crosses_the_depth(theta)
        g = g_function(kind, theta)
        want = np.exp(-g * LAI / np.cos(theta))
        got = gaps.mean(axis=0)
        se = gaps.std(axis=0, ddof=1) / np.sqrt(len(gaps))
        each = (gaps[:, inside] - want[inside]).mean(axis=1)
        lai = (-np.log(got) * np.cos(theta) / g)[inside]
        z = ((got - want) / se)[inside]
        with warnings.catch_warnings(record=True) as saturated:
            warnings.simplefilter("always")
            per_point = found.effective_lai(LAI_MAX_DEG)
        out[kind] = {
            "rings_compared": int(inside.sum()),
            "max_zenith_deg": float(np.degrees(theta[inside].max())),
            "max_abs_z": float(np.abs(z).max()),
            "bias": float(each.mean()),
            "bias_z": float(each.mean() / (each.std(ddof=1) / np.sqrt(len(each)))),
            "mean_abs_relative_error": float(np.abs(got / want - 1)[inside].mean()),
            "lai_recovered": float(lai.mean()),
            "effective_lai_pooled": found.effective_lai(LAI_MAX_DEG, pooled=True),
            "effective_lai_mean_of_points": float(per_point.mean()),
            "effective_lai_se": float(per_point.std(ddof=1) / np.sqrt(len(per_point))),
            "effective_lai_expected": expected_lai(kind, found.angle_deg, LAI_MAX_DEG),
            "effective_lai_saturation_warnings": [str(w.message) for w in saturated],
        }
        deg = np.degrees(theta)
        ax.plot(deg, want, color=colour, lw=1.2, label=f"Beer's law, {label}")
        ax.errorbar(
            deg[inside],
            got[inside],
            yerr=2 * se[inside],
            fmt="o",
            ms=2.5,
            color=colour,
            elinewidth=0.8,
        )
        ax.plot(deg[~inside], got[~inside], "x", ms=3, color=colour, alpha=0.5)
        print(kind, out[kind])
    ax.set_xlabel("zenith angle of the ring [deg]")
    ax.set_ylabel("gap fraction [-]")
    ax.set_ylim(0, 1)
    ax.set_xlim(0, 90)
    ax.set_title(
        f"Random canopies, LAI {LAI}: polar_plane masks (dots, +-2 s.e.) against Beer's law",
        fontsize=9,
    )
    ax.legend(fontsize=8, loc="upper right")
    ax.text(
        0.01,
        0.02,
        "crosses: rings whose rays leave the slab's side before crossing its depth (not compared)",
        transform=ax.transAxes,
        fontsize=7,
    )
    fig.tight_layout()
    figures = HERE.parent / "figures"
    fig.savefig(figures / "canopy_gaps.png", dpi=130)
    (figures / "canopy_gaps.json").write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
