"""The site and the sun's position (paper §2.1: the sky "at any place, day and hour").

The sun's position comes from pvlib's implementation of the NREL Solar Position
Algorithm (Reda & Andreas 2004, *Solar Energy* 76, 577-589; pvlib's
``solarposition.spa_python``): topocentric apparent zenith (refraction included,
from the site's pressure and temperature) and azimuth, good to about 0.0003 deg.

Times are given either as the day of the year and the *local apparent solar
time* [h] (the paper's convention: 12 h is the sun's transit) or as timezone-aware
timestamps. Apparent solar time is converted to UTC with the SPA's own equation
of time, by a fixed-point iteration (see :func:`sun_position`).
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Generic, cast, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import days_in_year, number, whole
from .errors import ParameterError

# pandas and pvlib are imported where they are used: importing them costs
# about 1.8 s on a 2-core machine (pvlib imports scipy.integrate and
# requests), which `import polarplane` and `polarplane --help` would
# otherwise pay before doing anything.
if TYPE_CHECKING:
    import pandas as pd
    from typing_extensions import TypedDict, TypeVar, Unpack

    # What a Sun's angles are: a float for one time, an array for many. The
    # default (both) is what a bare ``Sun`` annotation means; type checkers
    # read this branch, and typing_extensions comes with them.
    _Angle = TypeVar(
        "_Angle",
        bound=float | NDArray[Any],
        default=float | NDArray[Any],
        covariant=True,
    )

    class _SpaOptions(TypedDict, total=False):
        """The SPA's keyword options of :func:`sun_position_at`, for its overloads."""

        pressure: float | None
        temperature: float
        delta_t: float | None

    class _DayOptions(_SpaOptions, total=False):
        """:func:`sun_position`'s keyword options, for its overloads."""

        year: int

else:
    from typing import TypeVar

    _Angle = TypeVar("_Angle", covariant=True)  # no default before Python 3.13

__all__ = ["Site", "Sun", "apparent_solar_time", "sun_position", "sun_position_at"]

#: Default calendar year for day-of-year inputs (a common, non-leap year).
DEFAULT_YEAR = 2025
#: Calendar years accepted with day-of-year inputs (pandas' nanosecond timestamps).
MIN_YEAR, MAX_YEAR = 1678, 2261
#: The TT - UT1 range [s] the SPA accepts (Reda & Andreas 2004, Table 1).
MAX_ABS_DELTA_T = 8000.0


def _numbers(name: str, values: ArrayLike, unit: str) -> np.ndarray:
    """``values`` as an at-least-1-d float array, or ParameterError naming them
    (booleans and text too, which numpy would read as 0 and 1 or parse)."""
    raw = np.asarray(values, dtype=object) if isinstance(values, list | tuple) else values
    kind = np.asarray(raw).dtype.kind
    if kind in "bSU" or (
        kind == "O" and any(isinstance(v, bool | np.bool_ | str | bytes) for v in np.ravel(raw))
    ):
        raise ParameterError(f"{name} must be numbers [{unit}], got {values!r}")
    try:
        return np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be numbers [{unit}], got {values!r}") from None


def _check_all(name: str, values: np.ndarray, low: float, high: float, unit: str) -> None:
    """Raise ParameterError naming the first value of ``values`` outside [low, high] (or NaN)."""
    bad = ~((values >= low) & (values <= high))
    if np.any(bad):
        first = float(values[np.argmax(bad)])
        raise ParameterError(f"{name} = {first!r} {unit} is outside [{low}, {high}] {unit}")


@dataclass(frozen=True)
class Site:
    """A place on the earth.

    Parameters
    ----------
    latitude : float
        Geographic latitude [deg], north positive, in [-90, 90].
    longitude : float
        Geographic longitude [deg], east positive, in [-180, 180].
    elevation : float, default 0
        Height above mean sea level [m], in [-500, 9000]. Sets the default
        atmospheric pressure (pvlib ``atmosphere.alt2pres``).

    Raises
    ------
    ParameterError
        A value that is not a finite number (NaN, text, a boolean) or lies
        outside its range; the message names it.
    """

    latitude: float
    longitude: float
    elevation: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "latitude", number("latitude", self.latitude, -90.0, 90.0, "deg"))
        object.__setattr__(
            self, "longitude", number("longitude", self.longitude, -180.0, 180.0, "deg")
        )
        object.__setattr__(
            self, "elevation", number("elevation", self.elevation, -500.0, 9000.0, "m")
        )

    @property
    def pressure(self) -> float:
        """Standard atmospheric pressure at the site's elevation [Pa]."""
        import pvlib

        return float(pvlib.atmosphere.alt2pres(self.elevation))


@dataclass(frozen=True)
class Sun(Generic[_Angle]):
    """The sun's position seen from a site at one or many times.

    Generic in the type of its angles for type checkers: ``Sun[float]`` for
    one time (:func:`sun_position` of scalar inputs, :func:`sun_position_at`
    of one datetime, an item of a vectorised Sun), ``Sun[numpy.ndarray]`` for
    many; a bare ``Sun`` annotation means either.

    Attributes
    ----------
    zenith_deg : float or ndarray
        Topocentric apparent zenith angle [deg] (refraction included).
    azimuth_deg : float or ndarray
        Azimuth [deg] from north, clockwise (east = 90), in [0, 360): a
        given angle is wrapped into it, so -10 and 350 (or 370 and 10) make
        the same, equal Sun; a float when the zenith is one, an array of its
        shape otherwise.
    times_utc : pandas.DatetimeIndex or None
        The instants [UTC] of the positions, when known (used for the
        extraterrestrial irradiance of the calibration): timezone-aware, one
        per position (converted to UTC).

    Raises
    ------
    ParameterError
        A non-finite angle, a zenith outside [0, 180] deg, zenith and azimuth
        of different shapes, or ``times_utc`` that is not a timezone-aware
        ``DatetimeIndex`` of one instant per position.
    """

    zenith_deg: _Angle
    azimuth_deg: _Angle
    times_utc: pd.DatetimeIndex | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        for name in ("zenith_deg", "azimuth_deg"):
            value = getattr(self, name)
            if np.ndim(value):
                value = np.asarray(value, dtype=float)
                object.__setattr__(self, name, value)
            if not np.all(np.isfinite(value)):
                raise ParameterError(f"{name} must be finite [deg], got {value!r}")
        if np.shape(self.zenith_deg) != np.shape(self.azimuth_deg):
            raise ParameterError("zenith_deg and azimuth_deg must have the same shape")
        # Wrapped into [0, 360) (values in it unchanged, bit for bit); a tiny
        # negative angle's remainder rounds to 360 itself, which is 0.
        az = np.mod(np.asarray(self.azimuth_deg, dtype=float), 360.0)
        az = np.where(az >= 360.0, 0.0, az)
        object.__setattr__(self, "azimuth_deg", az if np.ndim(az) else float(az))
        if np.any(np.asarray(self.zenith_deg) < 0) or np.any(np.asarray(self.zenith_deg) > 180):
            raise ParameterError(f"zenith_deg = {self.zenith_deg!r} is outside [0, 180] deg")
        if self.times_utc is not None:
            object.__setattr__(self, "times_utc", self._checked_times(self.times_utc))

    def _checked_times(self, times: object) -> pd.DatetimeIndex:
        """``times`` as a UTC DatetimeIndex of one instant per position, or
        ParameterError: a shorter index gave NaN clear-sky targets for the
        positions it missed, and naive times an unknown day."""
        import pandas as pd

        if not isinstance(times, pd.DatetimeIndex):
            raise ParameterError(
                f"times_utc: must be a pandas.DatetimeIndex or None, got {type(times).__name__}"
            )
        if times.tz is None:
            raise ParameterError("times_utc: must be timezone-aware, got naive times")
        if len(times) != len(self):
            raise ParameterError(
                f"times_utc: must hold one instant per position ({len(self)}), got {len(times)}"
            )
        if times.hasnans:
            raise ParameterError("times_utc: NaT is not an instant")
        return times.tz_convert("UTC")

    @property
    def direction(self) -> np.ndarray:
        """Unit vector(s) [-] towards the sun, x east, y north, z up: (3,) or (N,3)."""
        theta = np.radians(self.zenith_deg)
        phi = np.radians(self.azimuth_deg)
        s = np.sin(theta)
        return np.stack([s * np.sin(phi), s * np.cos(phi), np.cos(theta)], axis=-1)

    @property
    def elevation_deg(self) -> _Angle:
        """Apparent elevation above the horizon [deg] (90 - zenith): a float
        for one time, an array of the zenith's shape for many."""
        return cast("_Angle", 90.0 - cast(Any, self.zenith_deg))

    @property
    def is_up(self) -> bool | np.ndarray:
        """Whether the sun's centre is above the horizon (zenith < 90 deg)."""
        if np.ndim(self.zenith_deg):
            return np.asarray(self.zenith_deg) < 90.0
        return float(self.zenith_deg) < 90.0

    @property
    def day_of_year(self) -> float | np.ndarray | None:
        """Day of the year [1..366] of each instant (UTC), or None if unknown."""
        if self.times_utc is None:
            return None
        doy = np.asarray(self.times_utc.day_of_year, dtype=float)
        return float(doy[0]) if np.ndim(self.zenith_deg) == 0 else doy

    def __len__(self) -> int:
        return int(np.size(self.zenith_deg)) if np.ndim(self.zenith_deg) else 1

    def __getitem__(self, i: int) -> Sun[float]:
        """The position at one time (index ``i`` of a vectorised Sun)."""
        if np.ndim(self.zenith_deg) == 0:
            if i in (0, -1):
                return cast("Sun[float]", self)  # one time: its angles are numbers
            raise IndexError(i)
        times = None if self.times_utc is None else self.times_utc[[i]]
        return Sun(
            float(np.asarray(self.zenith_deg)[i]), float(np.asarray(self.azimuth_deg)[i]), times
        )

    def __iter__(self) -> Iterator[Sun[float]]:
        for i in range(len(self)):
            yield self[i]


def _checked_delta_t(delta_t: float | None) -> float | None:
    """``delta_t`` [s] as a float in the SPA's [-8000, 8000] s, None kept, or ParameterError."""
    if delta_t is None:
        return None
    return number("delta_t", delta_t, -MAX_ABS_DELTA_T, MAX_ABS_DELTA_T, "s")


def _spa(
    site: Site,
    times: pd.DatetimeIndex,
    pressure: float | None,
    temperature: float,
    delta_t: float | np.ndarray | None,
) -> pd.DataFrame:
    """pvlib's SPA at ``times`` (tz-aware) for the site.

    With ``delta_t`` None, pvlib's own estimate for each instant's year and
    month (``pvlib.spa.calculate_deltat``), computed here on plain arrays:
    pvlib computes it on a pandas index, which cost 60 ms of the 70 ms of
    each call (cProfile, 14 hours).
    """
    import pvlib

    if delta_t is None:
        delta_t = pvlib.spa.calculate_deltat(
            times.year.to_numpy(dtype=float), times.month.to_numpy(dtype=float)
        )
    return pvlib.solarposition.spa_python(
        times,
        site.latitude,
        site.longitude,
        altitude=site.elevation,
        pressure=site.pressure if pressure is None else float(pressure),
        temperature=float(temperature),
        delta_t=delta_t,
    )


def _as_sun(frame: pd.DataFrame, scalar: bool) -> Sun:
    import pandas as pd

    zen = frame["apparent_zenith"].to_numpy(dtype=float)
    az = frame["azimuth"].to_numpy(dtype=float)
    times = pd.DatetimeIndex(frame.index).tz_convert("UTC")
    if scalar:
        return Sun(float(zen[0]), float(az[0]), times)
    return Sun(zen, az, times)


@overload
def sun_position(
    site: Site, day_of_year: float, solar_time: float, **options: Unpack[_DayOptions]
) -> Sun[float]: ...
@overload
def sun_position(
    site: Site, day_of_year: ArrayLike, solar_time: ArrayLike, **options: Unpack[_DayOptions]
) -> Sun[NDArray[np.float64]]: ...
def sun_position(
    site: Site,
    day_of_year: ArrayLike,
    solar_time: ArrayLike,
    *,
    year: int = DEFAULT_YEAR,
    pressure: float | None = None,
    temperature: float = 12.0,
    delta_t: float | None = None,
) -> Sun:
    """The sun's position at a day of the year and local apparent solar time.

    Parameters
    ----------
    site : Site
    day_of_year : int or array
        Whole day of the year [1..365/366] of the calendar ``year`` (the hour is
        ``solar_time``'s: a fractional day is refused); broadcast against
        ``solar_time``.
    solar_time : float or array
        Local apparent (true) solar time [h], in [0, 24]: 12 h is the sun's
        transit across the local meridian.
    year : int
        Calendar year (for the SPA's ephemeris and the length of the year),
        in [1678, 2261]; default 2025.
    pressure : float, optional
        Atmospheric pressure [Pa] for refraction, in [10000, 120000]; default
        from the elevation.
    temperature : float
        Air temperature [degC] for refraction, in [-90, 60], default 12.
    delta_t : float, optional
        TT - UT1 [s], in [-8000, 8000] (the SPA's range); default: pvlib's
        estimate for the year.

    Returns
    -------
    Sun
        Scalar fields for scalar inputs (``Sun[float]`` to a type checker, for
        Python numbers), arrays of the broadcast shape (flattened) otherwise
        (``Sun[numpy.ndarray]``): zenith and azimuth [deg].

    Raises
    ------
    ParameterError
        ``site`` not a :class:`Site`; a value that is not a number or lies
        outside its range (a fractional or out-of-year ``day_of_year``, a
        ``solar_time`` outside [0, 24] h, ``year``, ``pressure``,
        ``temperature`` or ``delta_t`` out of range); ``day_of_year`` and
        ``solar_time`` that do not broadcast.

    Notes
    -----
    Apparent solar time is mean solar time plus the equation of time E:
    ``UTC = AST - longitude/15 - E/60`` [h, E in min]. E itself depends on the
    instant, so the conversion iterates: start with E = 0, compute the UTC
    instant, take E from the SPA at that instant (pvlib returns it as
    ``equation_of_time``), and repeat. E changes by at most 0.021 min per
    hour (late December), so the iteration converges to below a millisecond in
    three steps; it runs until the instants move by less than 1 ms (at most 6
    steps).
    """
    import pandas as pd

    if not isinstance(site, Site):
        raise ParameterError(f"site: must be a polarplane.Site, got {type(site).__name__}")
    year = whole("year", year, MIN_YEAR, MAX_YEAR)
    scalar = np.ndim(day_of_year) == 0 and np.ndim(solar_time) == 0
    days = _numbers("day_of_year", day_of_year, "day")
    hours = _numbers("solar_time", solar_time, "h")
    for name, values, what in (("day_of_year", days, "day"), ("solar_time", hours, "hour [h]")):
        if values.size == 0:
            raise ParameterError(f"{name}: needs at least one {what}, got {values.tolist()!r}")
    try:
        doy, ast = np.broadcast_arrays(days, hours)
    except ValueError:
        raise ParameterError(
            f"day_of_year {days.shape} and solar_time {hours.shape}: shapes that do not "
            "broadcast; give one day for many hours, or as many days as hours"
        ) from None
    doy = doy.ravel()
    ast = ast.ravel()
    _check_all("day_of_year", doy, 1, days_in_year(year), "day")
    if np.any(doy != np.floor(doy)):
        first = float(doy[np.argmax(doy != np.floor(doy))])
        raise ParameterError(
            f"day_of_year = {first!r} is not a whole day (the hour is solar_time's)"
        )
    _check_all("solar_time", ast, 0.0, 24.0, "h")
    if pressure is not None:
        number("pressure", pressure, 1.0e4, 1.2e5, "Pa")
    number("temperature", temperature, -90.0, 60.0, "degC")
    delta_t = _checked_delta_t(delta_t)

    # Apparent solar time -> UTC, iterating on the SPA's equation of time.
    start = pd.Timestamp(year=int(year), month=1, day=1, tz="UTC")
    hours_local_mean = (doy - 1.0) * 24.0 + ast - site.longitude / 15.0
    eot_min = np.zeros_like(ast)
    for _ in range(6):
        offset = pd.to_timedelta(hours_local_mean - eot_min / 60.0, unit="h")
        times = pd.DatetimeIndex(start + offset)
        frame = _spa(site, times, pressure, temperature, delta_t)
        new_eot = frame["equation_of_time"].to_numpy(dtype=float)
        converged = np.max(np.abs(new_eot - eot_min)) * 60.0 < 1e-3
        eot_min = new_eot
        if converged:
            break
    return _as_sun(frame, scalar)


def _aware_index(times: object) -> pd.DatetimeIndex:
    """``times`` (one instant or many, possibly in several time zones) as a
    non-empty timezone-aware DatetimeIndex, or ParameterError."""
    import pandas as pd

    naive = ParameterError(
        "times must be timezone-aware (e.g. pandas.Timestamp(..., tz='UTC')); got naive times"
    )
    if isinstance(times, pd.DatetimeIndex):
        if times.tz is None:
            raise naive
        index = times
    else:
        one = isinstance(times, _dt.datetime | str | np.datetime64)
        try:
            items = [times] if one else list(times)  # type: ignore[call-overload]
        except TypeError:
            raise ParameterError(f"times: must be timezone-aware instants, got {times!r}") from None
        stamps = []
        for t in items:
            try:
                ts = pd.Timestamp(t)
            except (TypeError, ValueError) as e:
                raise ParameterError(f"times: {t!r} is not an instant ({e})") from None
            if ts is pd.NaT:
                raise ParameterError("times: NaT is not an instant")
            if ts.tz is None:
                raise naive
            stamps.append(ts.tz_convert("UTC"))
        index = pd.DatetimeIndex(stamps, tz="UTC")
    if len(index) == 0:
        raise ParameterError("times: must hold at least one instant")
    if index.hasnans:
        raise ParameterError("times: NaT is not an instant")
    return index


def apparent_solar_time(
    site: Site, times: _dt.datetime | pd.DatetimeIndex | Iterable[_dt.datetime]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Calendar year, day of the year and local apparent solar time [h] of
    timezone-aware instants at the site: ``AST = UTC + longitude/15 + E/60``
    with E the SPA's equation of time [min] at each instant (the inverse of
    :func:`sun_position`'s conversion), to the millisecond. Returns three
    (N,) arrays; the day and year are those of the apparent solar date, which
    near midnight can differ from the civil one."""
    if not isinstance(site, Site):
        raise ParameterError(f"site: must be a polarplane.Site, got {type(site).__name__}")
    import pandas as pd

    index = _aware_index(times).tz_convert("UTC")
    eot_min = _spa(site, index, None, 12.0, None)["equation_of_time"].to_numpy(dtype=float)
    shift = pd.to_timedelta(site.longitude / 15.0 + eot_min / 60.0, unit="h")
    # To the millisecond, sun_position's own precision: unrounded, solar
    # midnight from sun_position came back microseconds early, as 24 h of
    # the day before.
    local = (index.tz_localize(None) + shift).round("ms")
    midnight = local.normalize()
    hours = (local - midnight) / pd.Timedelta(hours=1)
    return (
        local.year.to_numpy(dtype=int),
        local.day_of_year.to_numpy(dtype=int),
        np.asarray(hours, dtype=float),
    )


@overload
def sun_position_at(
    site: Site, times: _dt.datetime, **options: Unpack[_SpaOptions]
) -> Sun[float]: ...
@overload
def sun_position_at(
    site: Site, times: pd.DatetimeIndex | Iterable[_dt.datetime], **options: Unpack[_SpaOptions]
) -> Sun[NDArray[np.float64]]: ...
def sun_position_at(
    site: Site,
    times: _dt.datetime | pd.Timestamp | pd.DatetimeIndex | Iterable[_dt.datetime],
    *,
    pressure: float | None = None,
    temperature: float = 12.0,
    delta_t: float | None = None,
) -> Sun:
    """The sun's position at timezone-aware instants.

    Parameters
    ----------
    site : Site
    times : datetime, pandas.Timestamp, DatetimeIndex or list of datetimes
        Timezone-aware instants; naive ones raise ParameterError.
    pressure : float, optional
        Atmospheric pressure [Pa]; default from the site's elevation.
    temperature : float
        Air temperature [degC], default 12.
    delta_t : float, optional
        TT - UT1 [s], in [-8000, 8000] (the SPA's range); default pvlib's
        estimate for the year.
    """
    if not isinstance(site, Site):
        raise ParameterError(f"site: must be a polarplane.Site, got {type(site).__name__}")
    scalar = isinstance(times, _dt.datetime)
    index = _aware_index(times)
    if pressure is not None:
        number("pressure", pressure, 1.0e4, 1.2e5, "Pa")
    number("temperature", temperature, -90.0, 60.0, "degC")
    delta_t = _checked_delta_t(delta_t)
    return _as_sun(_spa(site, index, pressure, temperature, delta_t), scalar)
