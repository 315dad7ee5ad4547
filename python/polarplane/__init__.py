"""polarplane: natural illumination of plants and trees with the polar-plane method.

After Vicent, Rosell and Vivó, "A polar-plane-based method for natural
illumination of plants and trees". See ``docs/`` for the method, its formulas
and its measured accuracy.
"""

from __future__ import annotations

from . import colour, errors, raycast, sky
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
from .gaps import GapFraction, gap_fraction
from .ground import Ground
from .illuminate import METHODS, Illumination, illuminate
from .orientation import OrientationTable
from .plant import Plant, orchard, presets, tree
from .polar_plane import PolarPlane, polygon_form_factor
from .raycast import RayHits, RayScene
from .render import (
    Camera,
    RenderGeometry,
    Rendering,
    RenderLight,
    SkyTable,
    exposure_for,
    render,
    render_hours,
    save_png,
    tone_map,
)
from .scene import Scene
from .sky import (
    CalibratedSky,
    PreethamSky,
    SkyModel,
    calibrate,
    clearsky_illuminance,
    diffuse_horizontal_illuminance,
)
from .sun import Site, Sun, apparent_solar_time, sun_position, sun_position_at

__all__ = [
    "METHODS",
    "CalibratedSky",
    "Camera",
    "GapFraction",
    "GeometryError",
    "Ground",
    "Illumination",
    "LSystemSyntaxError",
    "LimitError",
    "OrientationTable",
    "ParameterError",
    "Plant",
    "PolarPlane",
    "PolarPlaneError",
    "PreethamSky",
    "RayHits",
    "RayScene",
    "RenderGeometry",
    "RenderLight",
    "Rendering",
    "Scene",
    "Site",
    "SkyDome",
    "SkyModel",
    "SkyTable",
    "Sun",
    "__version__",
    "apparent_solar_time",
    "calibrate",
    "clearsky_illuminance",
    "colour",
    "daylight_spectrum",
    "diffuse_horizontal_illuminance",
    "errors",
    "exposure_for",
    "gap_fraction",
    "illuminance_to_par_umol",
    "illuminance_to_w_m2",
    "illuminate",
    "orchard",
    "polygon_form_factor",
    "presets",
    "raycast",
    "render",
    "render_hours",
    "save_png",
    "sky",
    "sun_position",
    "sun_position_at",
    "tone_map",
    "tree",
    "xyz_to_srgb",
]
