"""Many skies in the same directions at once (the hours of a day on the dome)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .base import SkyModel, as_directions
from .calibration import CalibratedSky
from .preetham import PreethamSky

__all__ = ["skies_xyz"]


def skies_xyz(skies: Sequence[SkyModel], directions: object) -> np.ndarray:
    """CIE XYZ [cd/m^2] of every sky in the same directions (N, 3) -> (H, N, 3):
    row h is ``skies[h].xyz(directions)`` up to rounding.

    Preetham skies, calibrated or not, that share a turbidity are evaluated
    together (:meth:`PreethamSky.xyz_of_many`), their calibration scales
    applied after; any other sky model on its own.
    """
    d = as_directions(directions)
    out = np.empty((len(skies), *d.shape[:-1], 3))
    groups: dict[float, list[tuple[int, PreethamSky, float]]] = {}
    together = d.ndim == 2  # xyz_of_many takes (N, 3) directions
    for h, sky in enumerate(skies):
        model, scale = (sky.model, sky.sky_scale) if isinstance(sky, CalibratedSky) else (sky, 1.0)
        if together and type(model) is PreethamSky:
            groups.setdefault(model.turbidity, []).append((h, model, scale))
        else:
            out[h] = sky.xyz(d)
    for members in groups.values():
        rows = [h for h, _, _ in members]
        scales = np.array([s for _, _, s in members])
        xyz = PreethamSky.xyz_of_many([m for _, m, _ in members], d)
        out[rows] = scales[:, None, None] * xyz
    return out
