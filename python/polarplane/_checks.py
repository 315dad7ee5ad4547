"""Checks of scalar user input shared by the public API.

Each returns the value converted (``float`` or ``int``) or raises
:class:`~polarplane.errors.ParameterError` with a message that names the
parameter as the user spelled it, the value given and what is allowed, so a
bad value never surfaces as a bare ``ValueError`` from ``float()``, or as an
``OverflowError`` from the Rust core.
"""

from __future__ import annotations

import functools
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ParameterError


def _unit(unit: str) -> str:
    if not unit:
        return ""
    return f" {unit}" if unit.startswith("[") else f" [{unit}]"


def _range(low: float, high: float, above: bool = False) -> str:
    if math.isinf(low) and math.isinf(high):
        return "a finite number"
    if math.isinf(high):
        return f"a finite number {'>' if above else '>='} {low:g}"
    if math.isinf(low):
        return f"a finite number <= {high:g}"
    return f"a number in {'(' if above else '['}{low:g}, {high:g}]"


def number(
    name: str,
    value: Any,
    low: float = -math.inf,
    high: float = math.inf,
    unit: str = "",
    above: bool = False,
) -> float:
    """``value`` as a finite float in [low, high], or (low, high] with ``above``
    (refuses NaN, booleans and text); ``unit`` is named in the message ("m"
    or "[m]")."""
    want = f"{name}: must be {_range(low, high, above)}{_unit(unit)}, got {value!r}"
    if isinstance(value, bool | np.bool_ | str | bytes):
        raise ParameterError(want)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(want) from None
    if not math.isfinite(v) or not low <= v <= high or (above and v == low):
        raise ParameterError(want)
    return v


def json_finite(v: Any) -> Any:
    """``v`` with NaN and infinities as None and numpy scalars as Python ones
    (and paths as text): what ``json.dumps(..., allow_nan=False)`` writes as
    strict JSON, a non-finite number as ``null``."""
    if isinstance(v, dict):
        return {str(k): json_finite(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [json_finite(x) for x in v]
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not np.isfinite(v):
        return None
    if isinstance(v, Path):
        return str(v)
    return v


#: Row lengths whose squares neither underflow nor overflow: there ``v / |v|``
#: is the unit row (see :func:`unit_rows`).
_PLAIN_NORMS = (1e-150, 1e150)


def row_norms(v: Any) -> tuple[Any, Any]:
    """Lengths (..., 1) of the rows of ``v`` (..., 3) float64, and which lie
    in the plain range (..., 1) (those rows are finite and not zero, and
    ``v / norm`` is :func:`unit_rows` of them)."""
    with np.errstate(over="ignore", under="ignore"):
        norm = np.linalg.norm(v, axis=-1, keepdims=True)
    lo, hi = _PLAIN_NORMS
    return norm, (norm >= lo) & (norm <= hi)


def unit_rows(v: Any) -> Any:
    """Rows of ``v`` (..., 3), finite, scaled to unit length whatever their
    length (0 rows stay 0, for the caller to refuse): ``v / |v|`` bit for bit
    where ``|v|`` is in [1e-150, 1e150], else ``v`` is first divided by its
    largest component, so that a row 1e-200 or 1e200 long keeps its
    direction instead of its squares underflowing (a zero vector) or
    overflowing (a direction of 0)."""
    v = np.asarray(v, dtype=np.float64)
    norm, plain = row_norms(v)
    if plain.all():  # the usual case: one norm and one division
        return v / norm
    out = v / np.where(plain, norm, 1.0)
    far = ~plain[..., 0]
    rows = v[far]
    big = np.abs(rows).max(axis=-1, keepdims=True)
    scaled = rows / np.where(big > 0.0, big, 1.0)
    slow = np.linalg.norm(scaled, axis=-1, keepdims=True)
    out[far] = scaled / np.where(slow > 0.0, slow, 1.0)
    return out


def flag(name: str, value: Any) -> bool:
    """``value`` as a bool, refusing anything but ``True`` or ``False``
    (numpy's too): ``"no"``, ``0`` or ``None`` would read as a truth value."""
    if not isinstance(value, bool | np.bool_):
        raise ParameterError(f"{name}: must be True or False, got {value!r}")
    return bool(value)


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


_NUMBER = r"\d+(?:\.\d*)?"


def _whole(x: float) -> bool:
    return abs(x - round(x)) <= 1e-6


def hour_label(hour: float) -> str:
    """``HHMM`` of a solar time [h] (e.g. 7.5 -> ``0730``): the hours' names in
    files (the sky's images, the lit glb's attributes)."""
    minutes = round(float(hour) * 60.0)
    return f"{minutes // 60:02d}{minutes % 60:02d}"


def check_hour_labels(name: str, hours: Any) -> list[str]:
    """The :func:`hour_label` of each solar time in ``hours`` [h], or
    ParameterError naming ``name`` when two round to the same minute: the
    files (and glTF attributes) named by them would overwrite each other."""
    labels: dict[str, float] = {}
    for h in (float(x) for x in np.atleast_1d(np.asarray(hours, dtype=float))):
        label = hour_label(h)
        if label in labels:
            raise ParameterError(
                f"{name}: {labels[label]:g} h and {h:g} h round to the same minute of solar "
                f"time ({label}), which names their files; give hours at least a minute apart"
            )
        labels[label] = h
    return list(labels)


def parse_hours(text: str, name: str = "hours") -> list[float]:
    """Solar hours [h] from text: a range "6-19" (every whole hour, both ends
    included), a range with a step "6-19/0.5" [h], a list "7,12,18", or all
    of them "6-9,12,17.5"; sorted, repeats dropped (the text names a set of
    hours). A range whose end is not a whole number of steps from its start
    ("6.5-9") is refused rather than cut short. Errors name ``name`` (the
    option or field the text came from)."""
    hours: set[float] = set()
    for part in str(text).split(","):
        part = part.strip()
        m = re.fullmatch(rf"({_NUMBER})\s*-\s*({_NUMBER})(?:\s*/\s*({_NUMBER}))?", part)
        if m:
            lo, hi = float(m.group(1)), float(m.group(2))
            step = 1.0 if m.group(3) is None else float(m.group(3))
            if max(lo, hi) > 24.0:
                raise ParameterError(
                    f"{name}: range {part!r} goes past 24 h (local apparent solar time)"
                )
            if hi < lo:
                raise ParameterError(f"{name}: range {part!r} goes backwards")
            if not step > 0.0:
                raise ParameterError(f"{name}: range {part!r} needs a step > 0 h")
            whole = round((hi - lo) / step)
            # The last step must land on the end (to 1e-4 h, 0.36 s): never cut short.
            if abs(lo + whole * step - hi) > 1e-4:
                last = lo + int((hi - lo) / step + 1e-9) * step
                fits = [f for f in (0.5, 0.25, 0.1) if f < step and _whole((hi - lo) / f)]
                other = f", or {lo:g}-{hi:g}/{fits[0]:g}" if fits else ""
                raise ParameterError(
                    f"{name}: range {part!r} does not end a whole number of {step:g} h steps "
                    f"from {lo:g}; give {lo:g}-{last:g}{other}"
                )
            if whole > 24 * 60:
                raise ParameterError(
                    f"{name}: range {part!r} makes {whole + 1} hours; at most 1441"
                )
            # Evenly from the start to the end itself, so the end is exact.
            span = hi - lo
            hours.update(
                hi if k == whole else round(lo + k * span / whole, 9) for k in range(whole + 1)
            )
        elif re.fullmatch(_NUMBER, part):
            hours.add(float(part))
        else:
            raise ParameterError(
                f"{name}: cannot read {part!r}; use a range like 6-19 (or 6-19/0.5), "
                "or a list like 7,12,18"
            )
    out = sorted(hours)
    bad = [h for h in out if not 0.0 <= h <= 24.0]
    if bad:
        raise ParameterError(f"{name}: {bad} outside [0, 24] h (local apparent solar time)")
    return out


def parse_days(text: str, last: int, option: str = "--days") -> list[int]:
    """Days of the year from text, as :func:`parse_hours` reads hours: a range
    "80-264" (every day), a range with a step "80-262/7" [days], a list
    "172,355", or all of them; sorted, repeats dropped. Each must lie in [1,
    ``last``] (365, or 366 in a leap year); a range whose end is not a whole
    number of steps from its start is refused, naming the one that fits."""
    days: set[int] = set()
    for part in str(text).split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d+)\s*-\s*(\d+)(?:\s*/\s*(\d+))?", part)
        if m:
            lo, hi = int(m.group(1)), int(m.group(2))
            step = 1 if m.group(3) is None else int(m.group(3))
            if hi < lo:
                raise ParameterError(f"{option}: range {part!r} goes backwards")
            if step < 1:
                raise ParameterError(f"{option}: range {part!r} needs a step of 1 day or more")
            if (hi - lo) % step:
                fit = lo + (hi - lo) // step * step
                raise ParameterError(
                    f"{option}: range {part!r} does not end a whole number of {step}-day "
                    f"steps from {lo}; give {lo}-{fit}/{step}"
                )
            days.update(range(lo, hi + 1, step))
        elif re.fullmatch(r"\d+", part):
            days.add(int(part))
        else:
            raise ParameterError(
                f"{option}: cannot read {part!r}; use days of the year: a range like 80-264 "
                "(or 80-262/7), or a list like 172,355"
            )
    out = sorted(days)
    bad = [d for d in out if not 1 <= d <= last]
    if bad:
        leap = " (not a leap year: --year)" if bad == [366] and last == 365 else ""
        raise ParameterError(f"{option}: days {bad} outside [1, {last}] (days of the year){leap}")
    return out


def writable(option: str, path: Path, folder: bool = False) -> Path:
    """``path`` if it can be written where it is named: ParameterError naming
    ``option`` when it names an existing folder where a file is wanted (or,
    with ``folder``, an existing file), or lies under a file."""
    if path.exists() and path.is_dir() != folder:
        kind = "a folder" if path.is_dir() else "a file"
        raise ParameterError(
            f"{option}: {str(path)!r} is {kind}; name {'a folder' if folder else 'a file'} to write"
        )
    for above in path.parents:
        if above.exists():
            if not above.is_dir():
                raise ParameterError(
                    f"{option}: {str(path)!r} cannot be written: {str(above)!r} is a file"
                )
            break
    return path


class FixedInputs:
    """A value whose inputs are fixed once it is made: what it computes from
    them (a mesh, suns, skies, tables) is made or cached once, so setting one
    of ``_fixed`` after ``__init__`` has called :meth:`_made` (or deleting
    one) raises AttributeError naming it; other attributes stay free."""

    _fixed: frozenset[str] = frozenset()

    #: Attributes a pickle or copy leaves out: caches, made again when next
    #: asked for (``functools.cached_property`` values are left out too).
    _caches: frozenset[str] = frozenset()

    def _made(self, fixed: Any = None) -> None:
        """Called at the end of ``__init__``: from now on the inputs (``_fixed``,
        or the names ``fixed`` if given) are fixed."""
        if fixed is not None:
            object.__setattr__(self, "_fixed", frozenset(fixed))
        object.__setattr__(self, "_inputs_fixed", True)

    def _check_free(self, name: str) -> None:
        if name in self._fixed and self.__dict__.get("_inputs_fixed", False):
            kind = type(self).__name__
            raise AttributeError(
                f"{name}: a {kind}'s inputs are fixed once it is made (what it computes from "
                f"them is made once and kept); make another {kind} with the new value"
            )

    def __setattr__(self, name: str, value: Any) -> None:
        self._check_free(name)
        super().__setattr__(name, value)

    def __delattr__(self, name: str) -> None:
        self._check_free(name)
        super().__delattr__(name)

    def _state_skips(self) -> frozenset[str]:
        """The attributes :meth:`__getstate__` leaves out: the caches."""
        cached = {
            name
            for cls in type(self).__mro__
            for name, value in vars(cls).items()
            if isinstance(value, functools.cached_property)
        }
        return self._caches | cached

    def __getstate__(self) -> dict[str, Any]:
        """What pickling and ``copy`` keep: the attributes but the caches, and
        which of them are read-only arrays (numpy's pickles and deep copies of
        an array are writeable), made read-only again by :meth:`__setstate__`."""
        skip = self._state_skips()
        state = {k: v for k, v in self.__dict__.items() if k not in skip}
        state[_READ_ONLY] = tuple(
            k for k, v in state.items() if isinstance(v, np.ndarray) and not v.flags.writeable
        )
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """The value of :meth:`__getstate__`'s ``state``, its arrays read-only
        where the original's were."""
        state = dict(state)
        for name in state.pop(_READ_ONLY, ()):
            state[name].flags.writeable = False
        self.__dict__.update(state)


#: The key of a pickled :class:`FixedInputs`'s state naming its read-only arrays.
_READ_ONLY = "__read_only_arrays__"
