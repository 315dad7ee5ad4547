"""Sky calibration: scale a sky model to a diffuse and a direct illuminance.

A sky model's own absolute values are kept as published; Preetham's are known to
be 2-3x too bright in diffuse light (about 32.7 klx diffuse horizontal at T = 3,
sun zenith 20 deg, where clear skies measure 10-19 klx). A scene therefore keeps
the model's *distribution* and scales

- the sky so that its diffuse horizontal illuminance (the integral of
  L cos(theta) over the hemisphere, :func:`diffuse_horizontal_illuminance`)
  equals a target E_dh [lux], and
- the sun so that its direct normal illuminance equals a target E_bn [lux].

The targets come from pvlib's clear-sky model (Ineichen & Perez 2002, with a
Linke turbidity) converted from W/m^2 to lux with Perez et al.'s (1990) luminous
efficacy models, or are given by the user (measured data, a weather file).
See docs/sky.md.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .._checks import number, whole
from ..errors import ParameterError
from ..sun import Site, Sun
from .base import SkyModel

__all__ = [
    "CalibratedSky",
    "calibrate",
    "clearsky_illuminance",
    "diffuse_horizontal_illuminance",
    "perez_luminous_efficacy",
    "unmet_targets",
]

#: Solar constant [W/m^2] when the date is unknown (Gueymard 2004, as in ASTM E-490).
SOLAR_CONSTANT = 1366.1

#: The most precipitable water accepted [cm] (the wettest atmospheres hold about 7).
MAX_PRECIPITABLE_WATER_CM = 10.0

#: The most a user's diffuse horizontal or direct normal target may be [lux]:
#: the sun's whole illuminance above the atmosphere is about 133 klx at the
#: mean distance (137 klx at perihelion), so more is no daylight (a unit slip).
MAX_TARGET_LUX = 2.0e5

# Perez, Ineichen, Seals, Michalsky & Stewart (1990), "Modeling daylight
# availability and irradiance components from direct and global irradiance",
# Solar Energy 44(5), 271-289, Table 4: coefficients a, b, c, d per sky-clearness bin.
_EPSILON_BINS = np.array([1.065, 1.230, 1.500, 1.950, 2.800, 4.500, 6.200])
_DIFFUSE_EFFICACY = np.array(
    [
        [97.24, -0.46, 12.00, -8.91],
        [107.22, 1.15, 0.59, -3.95],
        [104.97, 2.96, -5.53, -8.77],
        [102.39, 5.59, -13.95, -13.90],
        [100.71, 5.94, -22.75, -23.74],
        [106.42, 3.83, -36.15, -28.83],
        [141.88, 1.90, -53.24, -14.03],
        [152.23, 0.35, -45.27, -7.98],
    ]
)
_DIRECT_EFFICACY = np.array(
    [
        [57.20, -4.55, -2.98, 117.12],
        [98.99, -3.46, -1.21, 12.38],
        [109.83, -4.90, -1.71, -8.81],
        [110.34, -5.84, -1.99, -4.56],
        [106.36, -3.97, -1.75, -6.16],
        [107.19, -1.25, -1.51, -26.73],
        [105.75, 0.77, -1.26, -34.44],
        [101.18, 1.58, -1.10, -8.29],
    ]
)


def diffuse_horizontal_illuminance(sky: SkyModel, n: int = 96) -> float:
    """Diffuse horizontal illuminance of a sky [lux]: int L(w) cos(theta) dw over the
    upper hemisphere (the sun's disc excluded).

    Quadrature: Gauss-Legendre with ``n`` nodes in mu = cos(theta) on [0, 1] times
    the midpoint rule with 2n nodes in azimuth (exact for a uniform sky: pi L).
    """
    n = whole("n", n, 4, 4096)
    d, mu_w = _horizontal_quadrature(n)
    lum = sky.luminance(d).reshape(n, 2 * n)
    return float(np.sum(lum * mu_w[:, None]) * (2.0 * np.pi / (2 * n)))


@lru_cache(maxsize=8)
def _horizontal_quadrature(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The nodes of :func:`diffuse_horizontal_illuminance` (``(2 n^2, 3)`` unit
    directions) and each mu row's weight ``mu w_mu``, built once per ``n``
    (the Gauss-Legendre nodes alone took 4 ms a call) and read-only."""
    nodes, weights = np.polynomial.legendre.leggauss(n)
    mu = 0.5 * (nodes + 1.0)
    w_mu = 0.5 * weights
    phi = (np.arange(2 * n) + 0.5) * (2.0 * np.pi / (2 * n))
    s = np.sqrt(1.0 - mu**2)
    d = np.stack(
        [
            s[:, None] * np.sin(phi)[None, :],
            s[:, None] * np.cos(phi)[None, :],
            np.broadcast_to(mu[:, None], (n, 2 * n)),
        ],
        axis=-1,
    ).reshape(-1, 3)
    mu_w = mu * w_mu
    d.flags.writeable = False
    mu_w.flags.writeable = False
    return d, mu_w


def perez_luminous_efficacy(
    dhi_w_m2: object,
    dni_w_m2: object,
    sun_zenith_deg: object,
    dni_extra_w_m2: object = SOLAR_CONSTANT,
    precipitable_water_cm: float = 2.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Perez et al. (1990) luminous efficacies of diffuse and direct light [lm/W].

    With Z the sun's zenith [rad], m Kasten's (1966) relative air mass, W the
    precipitable water [cm], the sky clearness
    eps = ((E_dh + E_bn)/E_dh + 1.041 Z^3) / (1 + 1.041 Z^3) selecting one of 8
    bins and the sky brightness Delta = E_dh m / E_0n:

    - diffuse: K_d = a + b W + c cos Z + d ln Delta
    - direct:  K_b = max(0, a + b W + c exp(5.73 Z - 5) + d Delta)

    Coefficients: Perez et al. 1990, Solar Energy 44(5) 271-289, Table 4.
    Where the sun is down or there is no diffuse light the efficacies are 0.
    """
    dhi = np.asarray(dhi_w_m2, dtype=float)
    dni = np.asarray(dni_w_m2, dtype=float)
    zen = np.asarray(sun_zenith_deg, dtype=float)
    e0 = np.asarray(dni_extra_w_m2, dtype=float)
    ok = (zen < 90.0) & (dhi > 0.0)
    z = np.radians(np.where(ok, zen, 0.0))
    dhi_s = np.where(ok, dhi, 1.0)
    m = 1.0 / (np.cos(z) + 0.15 * (93.885 - np.degrees(z)) ** -1.253)
    kz3 = 1.041 * z**3
    eps = ((dhi_s + np.maximum(dni, 0.0)) / dhi_s + kz3) / (1.0 + kz3)
    delta = dhi_s * m / e0
    k = np.digitize(eps, _EPSILON_BINS)
    w = number("precipitable_water_cm", precipitable_water_cm, 0.0, MAX_PRECIPITABLE_WATER_CM, "cm")
    a, b, c, d = _DIFFUSE_EFFICACY[k].T
    k_d = a + b * w + c * np.cos(z) + d * np.log(delta)
    a, b, c, d = _DIRECT_EFFICACY[k].T
    k_b = np.maximum(0.0, a + b * w + c * np.exp(5.73 * z - 5.0) + d * delta)
    return np.where(ok, k_d, 0.0), np.where(ok, k_b, 0.0)


def clearsky_illuminance(
    site: Site,
    sun: Sun,
    linke_turbidity: float,
    precipitable_water_cm: float = 2.0,
) -> tuple[float | np.ndarray, float | np.ndarray]:
    """Clear-sky diffuse horizontal and direct normal illuminance [lux].

    pvlib's Ineichen-Perez clear sky (``pvlib.clearsky.ineichen``) gives the
    irradiances [W/m^2] for the sun's apparent zenith, the site's elevation and
    pressure-corrected air mass, the extraterrestrial irradiance of the day
    (pvlib ``irradiance.get_extra_radiation``; the solar constant when the Sun
    carries no date) and the Linke turbidity; Perez et al.'s (1990) efficacies
    (:func:`perez_luminous_efficacy`) convert them to lux. Zero when the sun is down.
    A UserWarning says when the clear sky passes more light than the
    extraterrestrial (global horizontal above E0 cos Z, or direct normal above
    E0): pvlib's model does so above about 4.1 to 4.6 km elevation (the
    lower the clearer the air: 4.1 km at T_L = 1.7, 4.6 km at 10).

    Parameters
    ----------
    site : Site
        Its elevation [m] and pressure [Pa] set the air mass.
    sun : Sun
        One or many positions (zenith [deg], and the UTC instants when known).
    linke_turbidity : float
        Linke turbidity T_L [-], in [1, 10].
    precipitable_water_cm : float
        Precipitable water W [cm], in [0, 10], for the Perez efficacies.

    Returns
    -------
    (dhi_lux, dni_lux) : floats for a single-time Sun, arrays otherwise.
    """
    # Imported here, as in polarplane.sun: their import is slow.
    import pandas as pd
    import pvlib

    if not isinstance(site, Site):
        raise ParameterError(f"site: must be a polarplane.Site, got {type(site).__name__}")
    if not isinstance(sun, Sun):
        raise ParameterError(f"sun: must be a polarplane.Sun, got {type(sun).__name__}")
    t_l = number("linke_turbidity", linke_turbidity, 1.0, 10.0, "[-]")
    number("precipitable_water_cm", precipitable_water_cm, 0.0, MAX_PRECIPITABLE_WATER_CM, "cm")
    zen = np.atleast_1d(np.asarray(sun.zenith_deg, dtype=float))
    up = zen < 90.0
    zen_up = np.where(up, zen, 0.0)
    am_rel = pvlib.atmosphere.get_relative_airmass(zen_up)
    am_abs = pvlib.atmosphere.get_absolute_airmass(am_rel, pressure=site.pressure)
    if sun.times_utc is not None:
        doy = np.asarray(sun.times_utc.day_of_year, dtype=float)
        e0 = np.asarray(pvlib.irradiance.get_extra_radiation(doy), dtype=float)
    else:
        e0 = np.full(zen.shape, SOLAR_CONSTANT)
    cs = pvlib.clearsky.ineichen(
        pd.Series(zen_up),
        pd.Series(np.asarray(am_abs)),
        t_l,
        altitude=site.elevation,
        dni_extra=pd.Series(e0),
    )
    dhi = np.where(up, cs["dhi"].to_numpy(dtype=float), 0.0)
    dni = np.where(up, cs["dni"].to_numpy(dtype=float), 0.0)
    ghi = np.where(up, cs["ghi"].to_numpy(dtype=float), 0.0)
    # No clear sky passes more light than reaches the top of the atmosphere;
    # Ineichen-Perez's altitude factors do above about 4.1 km (pvlib issue 285).
    if np.any((ghi > e0 * np.cos(np.radians(zen_up))) | (dni > e0)):
        warnings.warn(
            f"clearsky: pvlib's Ineichen-Perez clear sky at elevation {site.elevation:g} m "
            f"(Linke turbidity {t_l:g}) passes more light than reaches the top of the "
            "atmosphere (global horizontal or direct normal above the extraterrestrial): "
            "its altitude correction is outside its range there, and the calibrated sky "
            "too bright; give measured (dhi_lux, dni_lux) targets instead",
            UserWarning,
            stacklevel=2,
        )
    k_d, k_b = perez_luminous_efficacy(dhi, dni, zen, e0, precipitable_water_cm)
    dhi_lux, dni_lux = dhi * k_d, dni * k_b
    if np.ndim(sun.zenith_deg) == 0:
        return float(dhi_lux[0]), float(dni_lux[0])
    return dhi_lux, dni_lux


@dataclass(frozen=True)
class _Scales:
    sky: float
    sun: float


class CalibratedSky(SkyModel):
    """A sky model whose sky and sun are scaled to target illuminances.

    Same interface as the model it wraps; ``model`` is the uncalibrated sky.

    Attributes
    ----------
    sky_scale, sun_scale : float
        Factors [-] applied to the model's sky luminance and sun illuminance.
    target_dhi_lux, target_dni_lux : float
        The diffuse horizontal and direct normal illuminance [lux] it was scaled to.
    model_dhi_lux : float
        The model's own diffuse horizontal illuminance [lux].
    mode : str
        "clearsky", "none" or "user".
    """

    def __init__(
        self,
        model: SkyModel,
        sky_scale: float,
        sun_scale: float,
        *,
        target_dhi_lux: float,
        target_dni_lux: float,
        model_dhi_lux: float,
        mode: str,
    ) -> None:
        self.model = model
        self._scales = _Scales(float(sky_scale), float(sun_scale))
        self.target_dhi_lux = float(target_dhi_lux)
        self.target_dni_lux = float(target_dni_lux)
        self.model_dhi_lux = float(model_dhi_lux)
        self.mode = mode

    @property
    def sky_scale(self) -> float:
        """Factor [-] on the model's sky luminance."""
        return self._scales.sky

    @property
    def sun_scale(self) -> float:
        """Factor [-] on the model's direct sun illuminance."""
        return self._scales.sun

    @property
    def sun(self) -> Sun:
        """The sun lighting this sky."""
        return self.model.sun

    @property
    def turbidity(self) -> float:
        """The model's turbidity [-] (if it has one)."""
        return float(getattr(self.model, "turbidity", float("nan")))

    def luminance(self, directions: object) -> np.ndarray:
        """Calibrated sky luminance [cd/m^2] in directions (..., 3) -> (...)."""
        return self.sky_scale * self.model.luminance(directions)

    def chromaticity(self, directions: object) -> np.ndarray:
        """CIE 1931 (x, y) (unchanged by calibration)."""
        return self.model.chromaticity(directions)

    def xyz(self, directions: object) -> np.ndarray:
        """Calibrated CIE XYZ [cd/m^2] in directions (..., 3) -> (..., 3): the
        model's, scaled (calibration leaves the chromaticity alone), so a model
        that evaluates XYZ in one pass (as :class:`PreethamSky` does) is not
        evaluated twice."""
        return self.sky_scale * self.model.xyz(directions)

    @property
    def zenith_luminance(self) -> float:
        """Calibrated luminance at the zenith [cd/m^2]."""
        return self.sky_scale * self.model.zenith_luminance

    @property
    def sun_normal_illuminance(self) -> float:
        """Calibrated direct normal illuminance of the sun [lux]."""
        return self.sun_scale * self.model.sun_normal_illuminance

    @property
    def sun_chromaticity(self) -> tuple[float, float]:
        """CIE 1931 (x, y) of the sun (unchanged by calibration)."""
        return self.model.sun_chromaticity


def calibrate(
    sky: SkyModel,
    site: Site,
    mode: str | tuple[float, float] = "clearsky",
    *,
    linke_turbidity: float | None = None,
    precipitable_water_cm: float = 2.0,
    n: int = 96,
    clearsky_targets: tuple[float, float] | None = None,
    warn: bool = True,
) -> CalibratedSky:
    """Scale a sky so its diffuse horizontal and direct normal illuminance hit targets.

    Parameters
    ----------
    sky : SkyModel
        E.g. a :class:`~polarplane.sky.PreethamSky` (one sun position).
    site : Site
        For the clear-sky model (elevation, pressure).
    mode : "clearsky", "none" or (dhi_lux, dni_lux)
        "clearsky": targets from :func:`clearsky_illuminance`; "none": the
        model's own values (scales 1); a pair: the user's diffuse horizontal and
        direct normal illuminance [lux].
    linke_turbidity : float, optional
        Linke turbidity at air mass 2 [-] for "clearsky"; default the sky's
        turbidity T (both are the ratio of the total optical thickness to that
        of a clean dry atmosphere; see docs/sky.md).
    precipitable_water_cm : float
        Precipitable water [cm] for the luminous efficacies, default 2 (as the
        Preetham sun model's water vapour).
    n : int
        Quadrature order for the model's diffuse horizontal illuminance.
    clearsky_targets : (dhi_lux, dni_lux), optional
        For "clearsky": the targets :func:`clearsky_illuminance` gives for
        this sky's sun, site, Linke turbidity and water, already computed
        (one vectorised call serves many hours, as :class:`~polarplane.Scene`
        does); the sky is then labelled "clearsky" as if they were computed here.
    warn : bool
        Whether a user target the model cannot meet warns (below); False
        leaves it to the caller (a :class:`~polarplane.Scene` gives one
        warning for all its hours).

    Returns
    -------
    CalibratedSky
        sky_scale = target_dhi / model_dhi (0 if the model sky is dark),
        sun_scale = target_dni / model_dni (0 if the model sun is 0). A user
        target > 0 that a dark model sky or sun cannot meet (the sun below
        the horizon) gives a UserWarning: that light stays 0.

    Raises
    ------
    ParameterError
        For a ``sky`` or ``site`` of the wrong type, a ``mode`` other than
        "clearsky", "none" or two targets [lux] in [0, 200000], a Linke
        turbidity outside [1, 10] [-] or an ``n`` outside [4, 4096].
    """
    if not isinstance(sky, SkyModel):
        raise ParameterError(
            f"sky: must be a sky model (e.g. polarplane.PreethamSky), got {type(sky).__name__}"
        )
    model_dhi = diffuse_horizontal_illuminance(sky, n=n)
    model_dni = sky.sun_normal_illuminance
    if isinstance(mode, str):
        if mode == "none":
            return CalibratedSky(
                sky,
                1.0,
                1.0,
                target_dhi_lux=model_dhi,
                target_dni_lux=model_dni,
                model_dhi_lux=model_dhi,
                mode="none",
            )
        if mode != "clearsky":
            raise ParameterError(
                f"mode = {mode!r}; expected 'clearsky', 'none' or (dhi_lux, dni_lux)"
            )
        t_l = linke_turbidity
        if t_l is None:
            t_l = float(getattr(sky, "turbidity", 3.0))
        if clearsky_targets is None:
            dhi, dni = clearsky_illuminance(site, sky.sun, t_l, precipitable_water_cm)
        else:
            dhi, dni = clearsky_targets
        label = "clearsky"
    else:
        try:
            dhi, dni = (float(v) for v in mode)
        except (TypeError, ValueError):
            raise ParameterError(
                f"mode = {mode!r}; expected 'clearsky', 'none' or (dhi_lux, dni_lux)"
            ) from None
        for name, v in (("dhi_lux", dhi), ("dni_lux", dni)):
            if not (np.isfinite(v) and 0.0 <= v <= MAX_TARGET_LUX):
                raise ParameterError(
                    f"{name} = {v!r} lux must be finite and in [0, {MAX_TARGET_LUX:g}] "
                    "(daylight above the atmosphere is about 133 klx)"
                )
        label = "user"
    dhi_f, dni_f = float(dhi), float(dni)
    sky_scale = dhi_f / model_dhi if model_dhi > 0 else 0.0
    sun_scale = dni_f / model_dni if model_dni > 0 else 0.0
    cal = CalibratedSky(
        sky,
        sky_scale,
        sun_scale,
        target_dhi_lux=dhi_f,
        target_dni_lux=dni_f,
        model_dhi_lux=model_dhi,
        mode=label,
    )
    unmet = unmet_targets(cal)
    if warn and unmet:
        # A measured value no scale can meet (a dark model sky or sun: the
        # sun below the horizon, at twilight) would vanish without a word.
        zenith = float(np.asarray(sky.sun.zenith_deg))
        where = "below" if zenith >= 90.0 else "above"
        warnings.warn(
            f"calibrate: {' and '.join(unmet)} cannot be met: the model is dark there (0 lux) "
            f"with the sun {where} the horizon (apparent zenith {zenith:.4g} deg); this "
            "light stays 0",
            UserWarning,
            stacklevel=2,
        )
    return cal


def unmet_targets(sky: CalibratedSky) -> list[str]:
    """The user targets [lux] of ``sky`` that its model cannot meet, as
    ``"dhi_lux = 300 lux"``: those > 0 where the model's sky (or sun) is
    dark, as it is with the sun below the horizon; empty for other modes."""
    if sky.mode != "user":
        return []
    pairs = (
        ("dhi_lux", sky.target_dhi_lux, sky.model_dhi_lux),
        ("dni_lux", sky.target_dni_lux, sky.model.sun_normal_illuminance),
    )
    return [f"{name} = {t:g} lux" for name, t, m in pairs if t > 0.0 and not m > 0.0]
