"""The exceptions polarplane raises.

Every error caused by bad input is a :class:`ValueError` subclass whose message
names the parameter (as the user spelled it), the value and what is allowed.
Errors from the Rust core map onto these same classes (one exhaustive mapping
in ``crates/polarplane-py/src/errors.rs``), so a Rust panic never reaches a user.
"""

from __future__ import annotations

__all__ = [
    "GeometryError",
    "LSystemSyntaxError",
    "LimitError",
    "ParameterError",
    "PolarPlaneError",
]


class PolarPlaneError(Exception):
    """Base class of every exception raised by polarplane."""


class ParameterError(PolarPlaneError, ValueError):
    """A parameter is out of range, of the wrong shape, or of the wrong kind."""


class GeometryError(PolarPlaneError, ValueError):
    """Geometry the method cannot use: a zero-area leaf, a non-finite vertex,
    a mesh with no faces. The message says which element."""


class LSystemSyntaxError(PolarPlaneError, ValueError):
    """An L-system grammar that does not parse; the message gives line and column."""


class LimitError(PolarPlaneError, ValueError):
    """A computation would exceed a stated limit (for example the number of
    modules an L-system derivation may produce)."""
