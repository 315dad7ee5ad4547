"""polarplane: natural illumination of plants and trees with the polar-plane method.

After Vicent, Rosell and Vivó, "A polar-plane-based method for natural
illumination of plants and trees". See ``docs/`` for the method, its formulas
and its measured accuracy.
"""

from __future__ import annotations

from . import colour, errors, sky
from ._core import __version__
from .colour import (
    daylight_spectrum,
    illuminance_to_par_umol,
    illuminance_to_w_m2,
    xyz_to_srgb,
)
from .dome import SkyDome
from .errors import (
    GeometryError,
    LimitError,
    LSystemSyntaxError,
    ParameterError,
    PolarPlaneError,
)
from .sky import (
    CalibratedSky,
    PreethamSky,
    SkyModel,
    calibrate,
    clearsky_illuminance,
    diffuse_horizontal_illuminance,
)
from .sun import Site, Sun, sun_position, sun_position_at
from .orientation import OrientationTable
from .polar_plane import PolarPlane, polygon_form_factor
from .ground import Ground
from .plant import Plant, presets, tree

__all__ = [
    "CalibratedSky",
    "GeometryError",
    "Ground",
    "LSystemSyntaxError",
    "LimitError",
    "OrientationTable",
    "ParameterError",
    "PolarPlane",
    "Plant",
    "PolarPlaneError",
    "PreethamSky",
    "Site",
    "SkyModel",
    "Sun",
    "SkyDome",
    "__version__",
    "calibrate",
    "clearsky_illuminance",
    "colour",
    "daylight_spectrum",
    "diffuse_horizontal_illuminance",
    "errors",
    "illuminance_to_par_umol",
    "illuminance_to_w_m2",
    "sky",
    "sun_position",
    "sun_position_at",
    "xyz_to_srgb",
    "polygon_form_factor",
    "presets",
    "tree",
]
