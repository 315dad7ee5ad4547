"""polarplane: natural illumination of plants and trees with the polar-plane method.

After Vicent, Rosell and Vivó, "A polar-plane-based method for natural
illumination of plants and trees". See ``docs/`` for the method, its formulas
and its measured accuracy.
"""

from __future__ import annotations

from . import errors
from ._core import __version__
from .dome import SkyDome
from .errors import (
    GeometryError,
    LimitError,
    LSystemSyntaxError,
    ParameterError,
    PolarPlaneError,
)
from .orientation import OrientationTable
from .polar_plane import PolarPlane, polygon_form_factor

__all__ = [
    "GeometryError",
    "LSystemSyntaxError",
    "LimitError",
    "OrientationTable",
    "ParameterError",
    "PolarPlane",
    "PolarPlaneError",
    "SkyDome",
    "__version__",
    "errors",
    "polygon_form_factor",
]
