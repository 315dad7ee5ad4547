"""What every sky model offers: CIE XYZ of the sky in any direction and the sun's beam.

The rest of polarplane (the sky dome, the orientation table, the illumination)
uses only this interface, so a new sky model is a new subclass and nothing else.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from .. import colour
from .._checks import row_norms, unit_rows
from ..errors import ParameterError
from ..sun import Sun

__all__ = ["SkyModel", "as_directions"]


def as_directions(directions: object, name: str = "directions") -> np.ndarray:
    """Directions (..., 3) of any length as unit vectors (x east, y north, z
    up); non-finite or zero vectors raise ParameterError."""
    d = np.asarray(directions, dtype=float)
    if d.shape[-1:] != (3,):
        raise ParameterError(f"{name} must have shape (..., 3), got {d.shape}")
    norm, plain = row_norms(d)
    if plain.all():  # finite and not zero, the usual case: one pass and a division
        return d / norm
    if not np.all(np.isfinite(d)):
        raise ParameterError(f"{name} must be finite (found NaN or inf)")
    if np.any(np.all(d == 0.0, axis=-1)):
        raise ParameterError(f"{name} contains a zero-length vector")
    return unit_rows(d)  # of any length: 1e-200 or 1e200 keeps its direction


class SkyModel(ABC):
    """A sky lit by one sun position: radiance of the sky and the sun's direct beam.

    Subclasses provide :meth:`luminance`, :meth:`chromaticity`,
    :attr:`zenith_luminance`, :attr:`sun_normal_illuminance`,
    :attr:`sun_chromaticity` and :attr:`sun`.
    """

    @property
    @abstractmethod
    def sun(self) -> Sun:
        """The sun (one position) lighting this sky."""

    @abstractmethod
    def luminance(self, directions: object) -> np.ndarray:
        """Sky luminance [cd/m^2] in directions (..., 3) -> (...); 0 below the horizon."""

    @abstractmethod
    def chromaticity(self, directions: object) -> np.ndarray:
        """CIE 1931 (x, y) in directions (..., 3) -> (..., 2)."""

    @property
    @abstractmethod
    def zenith_luminance(self) -> float:
        """Luminance at the zenith [cd/m^2]."""

    @property
    @abstractmethod
    def sun_normal_illuminance(self) -> float:
        """Direct beam illuminance on a surface facing the sun [lux]."""

    @property
    @abstractmethod
    def sun_chromaticity(self) -> tuple[float, float]:
        """CIE 1931 (x, y) of the direct sunlight."""

    def xyz(self, directions: object) -> np.ndarray:
        """CIE XYZ [cd/m^2] (Y = luminance) in directions (..., 3) -> (..., 3)."""
        return colour.xyY_to_xyz(self.chromaticity(directions), self.luminance(directions))

    @property
    def sun_normal_xyz(self) -> np.ndarray:
        """CIE XYZ [lux] of the direct beam on a surface facing the sun, (3,)."""
        return colour.xyY_to_xyz(np.array(self.sun_chromaticity), self.sun_normal_illuminance)
