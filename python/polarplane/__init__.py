"""polarplane: natural illumination of plants and trees with the polar-plane method.

After Vicent, Rosell and Vivó, "A polar-plane-based method for natural
illumination of plants and trees". See ``docs/`` for the method, its formulas
and its measured accuracy.
"""

from __future__ import annotations

from . import errors
from ._core import __version__
from .errors import (
    GeometryError,
    LimitError,
    LSystemSyntaxError,
    ParameterError,
    PolarPlaneError,
)
from .ground import Ground
from .plant import Plant, presets, tree

__all__ = [
    "GeometryError",
    "Ground",
    "LSystemSyntaxError",
    "LimitError",
    "ParameterError",
    "Plant",
    "PolarPlaneError",
    "__version__",
    "errors",
    "presets",
    "tree",
]
