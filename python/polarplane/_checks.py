"""Checks of scalar user input shared by the public API.

Each returns the value converted (``float`` or ``int``) or raises
:class:`~polarplane.errors.ParameterError` with a message that names the
parameter as the user spelled it, the value given and what is allowed, so a
bad value never surfaces as a bare ``ValueError`` from ``float()``, or as an
``OverflowError`` from the Rust core.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import ParameterError


def _unit(unit: str) -> str:
    if not unit:
        return ""
    return f" {unit}" if unit.startswith("[") else f" [{unit}]"


def _range(low: float, high: float) -> str:
    if math.isinf(low) and math.isinf(high):
        return "a finite number"
    if math.isinf(high):
        return f"a finite number >= {low:g}"
    if math.isinf(low):
        return f"a finite number <= {high:g}"
    return f"a number in [{low:g}, {high:g}]"


def number(
    name: str, value: Any, low: float = -math.inf, high: float = math.inf, unit: str = ""
) -> float:
    """``value`` as a finite float in [low, high] (refuses NaN, booleans and text);
    ``unit`` is named in the message ("m" or "[m]")."""
    want = f"{name}: must be {_range(low, high)}{_unit(unit)}, got {value!r}"
    if isinstance(value, bool | np.bool_ | str | bytes):
        raise ParameterError(want)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(want) from None
    if not math.isfinite(v) or not low <= v <= high:
        raise ParameterError(want)
    return v


def whole(name: str, value: Any, low: int, high: int | None = None) -> int:
    """``value`` as an int in [low, high] (``high`` None: no upper bound).

    Accepts Python and numpy integers and floats with no fractional part
    (``3.0``); refuses booleans, ``2.7`` and text."""
    if high is None:
        bound = f">= {low}"
    elif high == 2**64 - 1:
        bound = f"in [{low}, 2^64)"
    else:
        bound = f"in [{low}, {high}]"
    if isinstance(value, bool | np.bool_ | str | bytes):
        raise ParameterError(f"{name}: must be a whole number {bound}, got {value!r}")
    if isinstance(value, int | np.integer):
        v = int(value)
    else:
        try:
            f = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"{name}: must be a whole number {bound}, got {value!r}") from None
        if not math.isfinite(f) or f != int(f):
            raise ParameterError(f"{name}: must be a whole number {bound}, got {value!r}")
        v = int(f)
    if v < low or (high is not None and v > high):
        raise ParameterError(f"{name}: must be a whole number {bound}, got {value!r}")
    return v


def days_in_year(year: int) -> int:
    """365 or 366 (Gregorian calendar)."""
    return 366 if (year % 4 == 0 and year % 100 != 0) or year % 400 == 0 else 365
