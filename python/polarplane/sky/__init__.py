"""Sky models: CIE XYZ of the sky in any direction and the sun's direct beam.

- :class:`PreethamSky` (Preetham, Shirley & Smits 1999), the paper's sky.
- :func:`calibrate` scales a sky to a diffuse horizontal and a direct normal
  illuminance (pvlib's clear sky by default, or the user's values).
"""

from __future__ import annotations

from .base import SkyModel, as_directions
from .calibration import (
    CalibratedSky,
    calibrate,
    clearsky_illuminance,
    diffuse_horizontal_illuminance,
    perez_luminous_efficacy,
)
from .preetham import PreethamSky, sun_spectral_transmittance

__all__ = [
    "CalibratedSky",
    "PreethamSky",
    "SkyModel",
    "as_directions",
    "calibrate",
    "clearsky_illuminance",
    "diffuse_horizontal_illuminance",
    "perez_luminous_efficacy",
    "sun_spectral_transmittance",
]
