"""The Preetham clear-sky model (Preetham, Shirley & Smits 1999, "A practical
analytic model for daylight", SIGGRAPH 99, pp. 91-100).

The sky's luminance Y and chromaticity x, y in a direction at zenith angle theta
and angle gamma from the sun are Perez et al.'s (1993) all-weather distribution
scaled to the zenith value:

    Y(theta, gamma) = Y_z F(theta, gamma) / F(0, theta_s),
    F(theta, gamma) = (1 + A exp(B / cos theta)) (1 + C exp(D gamma) + E cos^2 gamma),

with A..E linear in the turbidity T (paper, Appendix A.2) and the zenith values

    Y_z = (4.0453 T - 4.9710) tan chi - 0.2155 T + 2.4192   [kcd/m^2],
    chi = (4/9 - T/120) (pi - 2 theta_s),
    x_z, y_z = [T^2 T 1] M [theta_s^3 theta_s^2 theta_s 1]^T  (theta_s in rad).

The sun's direct beam is the extraterrestrial solar spectrum attenuated along
the air mass (paper, Appendix A.3, after Iqbal 1983): Rayleigh scattering,
aerosols (Angstrom alpha = 1.3, beta = 0.04608 T - 0.04586), ozone (l = 0.35 cm),
uniformly mixed gases and water vapour (w = 2 cm).

The model is valid for the sun above the horizon and T in about [1.7, 10]; a
sun at or below the horizon gives a dark sky (zero luminance, zero sun).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property, lru_cache

import numpy as np

from .. import colour
from .._tables import read_table
from ..errors import ParameterError
from ..sun import Sun
from .base import SkyModel, as_directions

__all__ = ["PreethamSky", "checked_turbidity", "sun_spectral_transmittance"]

TURBIDITY_RANGE = (1.7, 10.0)
#: Why the range is what it is, for error messages.
TURBIDITY_RANGE_WHY = (
    "Preetham et al. fitted the model's coefficients for turbidities up to 10, "
    "and its luminance turns negative below about 1.64"
)


def checked_turbidity(turbidity: float, shown: str | None = None, prefix: str = "") -> float:
    """``turbidity`` if it lies in :data:`TURBIDITY_RANGE`, else ParameterError
    (``prefix`` before the message, e.g. an option's name; ``shown`` the value
    as the caller wrote it)."""
    lo, hi = TURBIDITY_RANGE
    if not lo <= turbidity <= hi:
        value = turbidity if shown is None else shown
        raise ParameterError(
            f"{prefix}turbidity = {value} is outside [{lo}, {hi}] ({TURBIDITY_RANGE_WHY})"
        )
    return turbidity


# Perez distribution coefficients, linear in T: rows A..E, columns (slope, intercept)
# (Preetham et al. 1999, Appendix A.2).
_PEREZ_Y = np.array(
    [
        [0.1787, -1.4630],
        [-0.3554, 0.4275],
        [-0.0227, 5.3251],
        [0.1206, -2.5771],
        [-0.0670, 0.3703],
    ]
)
_PEREZ_X = np.array(
    [
        [-0.0193, -0.2592],
        [-0.0665, 0.0008],
        [-0.0004, 0.2125],
        [-0.0641, -0.8989],
        [-0.0033, 0.0452],
    ]
)
_PEREZ_YCHROM = np.array(
    [
        [-0.0167, -0.2608],
        [-0.0950, 0.0092],
        [-0.0079, 0.2102],
        [-0.0441, -1.6537],
        [-0.0109, 0.0529],
    ]
)
# Zenith chromaticity matrices (rows T^2, T, 1; columns theta_s^3, ^2, ^1, ^0).
_ZENITH_X = np.array(
    [
        [0.00166, -0.00375, 0.00209, 0.0],
        [-0.02903, 0.06377, -0.03202, 0.00394],
        [0.11693, -0.21196, 0.06052, 0.25886],
    ]
)
_ZENITH_Y = np.array(
    [
        [0.00275, -0.00610, 0.00317, 0.0],
        [-0.04214, 0.08970, -0.04153, 0.00516],
        [0.15346, -0.26756, 0.06670, 0.26688],
    ]
)


def _perez_zenith(coeffs: np.ndarray, cos_theta: np.ndarray) -> np.ndarray:
    """The zenith-angle factor of F, 1 + A exp(B / cos theta); cos_theta > 0."""
    a, b, _, _, _ = coeffs
    return 1.0 + a * np.exp(b / cos_theta)


def _perez_sun(coeffs: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """The sun-angle factor of F, 1 + C exp(D gamma) + E cos^2 gamma."""
    _, _, c, d, e = coeffs
    return 1.0 + c * np.exp(d * gamma) + e * np.cos(gamma) ** 2


def _perez(coeffs: np.ndarray, cos_theta: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """F(theta, gamma) for coefficients (A, B, C, D, E); cos_theta > 0."""
    return _perez_zenith(coeffs, cos_theta) * _perez_sun(coeffs, gamma)


def zenith_luminance_kcd(turbidity: float, sun_zenith_rad: float) -> float:
    """Preetham's zenith luminance Y_z [kcd/m^2] (paper eq. A.2; as published)."""
    chi = (4.0 / 9.0 - turbidity / 120.0) * (np.pi - 2.0 * sun_zenith_rad)
    return float((4.0453 * turbidity - 4.9710) * np.tan(chi) - 0.2155 * turbidity + 2.4192)


def zenith_chromaticity(turbidity: float, sun_zenith_rad: float) -> tuple[float, float]:
    """Preetham's zenith chromaticity (x_z, y_z) (paper, Appendix A.2)."""
    t = np.array([turbidity**2, turbidity, 1.0])
    th = np.array([sun_zenith_rad**3, sun_zenith_rad**2, sun_zenith_rad, 1.0])
    return float(t @ _ZENITH_X @ th), float(t @ _ZENITH_Y @ th)


@lru_cache(maxsize=1)
def _spectral_tables() -> dict[str, np.ndarray]:
    """Wavelength grid [nm] (1 nm, 360-830), extraterrestrial irradiance
    [W m^-2 nm^-1] and the absorption coefficients on it."""
    from pvlib.spectrum import get_reference_spectra

    wl = np.arange(360.0, 831.0, 1.0)
    ref = get_reference_spectra(standard="ASTM G173-03")["extraterrestrial"]
    e0 = np.interp(wl, ref.index.to_numpy(dtype=float), ref.to_numpy(dtype=float))
    out = {"wavelength": wl, "extraterrestrial": e0}
    for key, name in (("k_o", "iqbal_ozone.csv"), ("k_g", "iqbal_mixed_gases.csv")):
        t = read_table(name)
        out[key] = np.interp(wl, t[:, 0], t[:, 1], left=0.0, right=0.0)
    t = read_table("iqbal_water_vapour.csv")
    out["k_wa"] = np.interp(wl, t[:, 0], t[:, 1], left=0.0, right=0.0)
    return out


def relative_air_mass(sun_zenith_deg: float) -> float:
    """Kasten's (1966) relative optical air mass [-] used by Preetham, for zenith <= 90 deg."""
    z = float(sun_zenith_deg)
    return 1.0 / (np.cos(np.radians(z)) + 0.15 * (93.885 - z) ** -1.253)


def sun_spectral_transmittance(
    turbidity: float,
    sun_zenith_deg: float,
    wavelengths_nm: np.ndarray,
    *,
    ozone_cm: float = 0.35,
    water_cm: float = 2.0,
) -> np.ndarray:
    """Spectral transmittance [-] of the atmosphere for the sun's direct beam.

    Preetham et al. (1999), Appendix A.3 (after Iqbal 1983), with lambda in um
    and m the relative air mass (:func:`relative_air_mass`):

    - Rayleigh: exp(-0.008735 lambda^-4.08 m)
    - aerosol (Angstrom): exp(-beta lambda^-alpha m), alpha = 1.3,
      beta = 0.04608365822050 T - 0.04586025928522
    - ozone: exp(-k_o l m), l = ``ozone_cm`` [cm]
    - mixed gases: exp(-1.41 k_g m / (1 + 118.93 k_g m)^0.45)
    - water vapour: exp(-0.2385 k_wa w m / (1 + 20.07 k_wa w m)^0.45), w = ``water_cm`` [cm]
    """
    tab = _spectral_tables()
    wl = np.asarray(wavelengths_nm, dtype=float)
    k_o = np.interp(wl, tab["wavelength"], tab["k_o"])
    k_g = np.interp(wl, tab["wavelength"], tab["k_g"])
    k_wa = np.interp(wl, tab["wavelength"], tab["k_wa"])
    m = relative_air_mass(sun_zenith_deg)
    lam = wl / 1000.0
    beta = 0.04608365822050 * turbidity - 0.04586025928522
    t_r = np.exp(-0.008735 * lam**-4.08 * m)
    t_a = np.exp(-beta * lam**-1.3 * m)
    t_o = np.exp(-k_o * ozone_cm * m)
    t_g = np.exp(-1.41 * k_g * m / (1.0 + 118.93 * k_g * m) ** 0.45)
    t_w = np.exp(-0.2385 * k_wa * water_cm * m / (1.0 + 20.07 * k_wa * water_cm * m) ** 0.45)
    return t_r * t_a * t_o * t_g * t_w


class PreethamSky(SkyModel):
    """The Preetham, Shirley & Smits (1999) clear sky for one sun position.

    Parameters
    ----------
    sun : Sun
        The sun at one time (use ``sun[i]`` for one of many).
    turbidity : float
        Atmospheric turbidity T [-] in [1.7, 10] (2 very clear, 3 clear, 6 hazy).

    Absolute values are the model's own, as published (known to be 2-3x too
    bright in diffuse light); :func:`polarplane.sky.calibrate` rescales them.

    Raises
    ------
    ParameterError
        ``sun`` not a :class:`~polarplane.Sun` or holding more than one
        position; ``turbidity`` not a number or outside [1.7, 10].
    """

    def __init__(self, sun: Sun, turbidity: float = 3.0) -> None:
        if not isinstance(sun, Sun):
            raise ParameterError(f"sun must be a polarplane.Sun, got {type(sun).__name__}")
        if len(sun) != 1:
            raise ParameterError(
                f"sun holds {len(sun)} positions; a PreethamSky takes one (use sun[i])"
            )
        try:
            t = float(turbidity)
        except (TypeError, ValueError):
            raise ParameterError(f"turbidity must be a number, got {turbidity!r}") from None
        checked_turbidity(t, repr(turbidity))
        self._sun = sun[0]
        self.turbidity = t
        theta_s = np.radians(float(self._sun.zenith_deg))
        self._up = bool(self._sun.is_up)
        # The chromaticity formulas are evaluated with the sun clamped to the horizon,
        # so that a dark sky still has finite (if meaningless) chromaticities.
        self._theta_s = min(theta_s, np.pi / 2)
        self._coeffs = {
            "Y": _PEREZ_Y[:, 0] * t + _PEREZ_Y[:, 1],
            "x": _PEREZ_X[:, 0] * t + _PEREZ_X[:, 1],
            "y": _PEREZ_YCHROM[:, 0] * t + _PEREZ_YCHROM[:, 1],
        }

    @property
    def sun(self) -> Sun:
        """The sun this sky is lit by."""
        return self._sun

    @property
    def zenith_luminance(self) -> float:
        """Luminance at the zenith [cd/m^2] (Preetham's Y_z, given in kcd/m^2, x 1000);
        0 when the sun is below the horizon."""
        if not self._up:
            return 0.0
        return 1000.0 * zenith_luminance_kcd(self.turbidity, self._theta_s)

    @property
    def zenith_chromaticity(self) -> tuple[float, float]:
        """CIE 1931 (x, y) at the zenith."""
        return zenith_chromaticity(self.turbidity, self._theta_s)

    def _angles(self, directions: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(above the horizon, cos theta (1 where below), gamma [rad]) of directions."""
        d = as_directions(directions)
        cos_theta = d[..., 2]
        above = cos_theta > 0.0
        cos_t = np.where(above, cos_theta, 1.0)
        # gamma from the sun's true direction; only the zenith values and the
        # normalisation F(0, theta_s) use the zenith angle clamped to the horizon.
        gamma = np.arccos(np.clip(d @ self._sun.direction, -1.0, 1.0))
        return above, cos_t, gamma

    def _luminance_at(self, above: np.ndarray, cos_t: np.ndarray, gamma: np.ndarray) -> np.ndarray:
        if not self._up:
            return np.zeros(above.shape)
        c = self._coeffs["Y"]
        f0 = _perez(c, np.array(1.0), np.array(self._theta_s))
        return np.where(above, self.zenith_luminance * _perez(c, cos_t, gamma) / f0, 0.0)

    def _chromaticity_at(self, cos_t: np.ndarray, gamma: np.ndarray) -> np.ndarray:
        xz, yz = self.zenith_chromaticity
        out = []
        for key, z in (("x", xz), ("y", yz)):
            c = self._coeffs[key]
            f0 = _perez(c, np.array(1.0), np.array(self._theta_s))
            out.append(z * _perez(c, cos_t, gamma) / f0)
        return np.stack(out, axis=-1)

    def luminance(self, directions: object) -> np.ndarray:
        """Sky luminance [cd/m^2] in the given directions (..., 3) -> (...);
        0 below the horizon and when the sun is down.

        ``directions`` [-] (x east, y north, z up) need not be unit vectors:
        they are normalised. A last axis other than 3, a NaN or infinite
        component, or a zero-length vector raises ParameterError."""
        return self._luminance_at(*self._angles(directions))

    def chromaticity(self, directions: object) -> np.ndarray:
        """CIE 1931 (x, y) [-] of the sky in the given directions (..., 3) -> (..., 2).

        Finite everywhere; below the horizon, where the luminance is 0, the
        value is a placeholder (the model evaluated as if at the zenith).
        ``directions`` are taken as :meth:`luminance` takes them (normalised;
        a wrong shape, NaN or a zero-length vector raises ParameterError)."""
        _, cos_t, gamma = self._angles(directions)
        return self._chromaticity_at(cos_t, gamma)

    def xyz(self, directions: object) -> np.ndarray:
        """CIE XYZ [cd/m^2] (photometric: Y = luminance) in the directions (..., 3) -> (..., 3)."""
        above, cos_t, gamma = self._angles(directions)
        return colour.xyY_to_xyz(
            self._chromaticity_at(cos_t, gamma), self._luminance_at(above, cos_t, gamma)
        )

    @staticmethod
    def xyz_of_many(skies: Sequence[PreethamSky], directions: object) -> np.ndarray:
        """CIE XYZ [cd/m^2] of several skies of one turbidity in the same
        directions (N, 3) -> (H, N, 3): row h is ``skies[h].xyz(directions)``
        up to rounding.

        The Perez factor of the zenith angle, ``1 + A exp(B / cos theta)``,
        depends on the turbidity alone, so it is evaluated once for all the
        skies; only the factor of the angle to the sun is evaluated per sky.
        (For the 14 hours of a day at the 2113 vertices of a level-5 dome:
        5-6 ms instead of 16-20 ms.)
        """
        if not skies:
            raise ParameterError("skies: needs at least one sky")
        t = skies[0].turbidity
        if any(s.turbidity != t for s in skies):
            raise ParameterError("skies: must share one turbidity")
        d = as_directions(directions)
        if d.ndim != 2:
            raise ParameterError(f"directions: must have shape (N, 3), got {d.shape}")
        cos_theta = d[:, 2]
        above = cos_theta > 0.0
        cos_t = np.where(above, cos_theta, 1.0)
        suns = np.stack([s._sun.direction for s in skies])  # (H, 3)
        gamma = np.arccos(np.clip(suns @ d.T, -1.0, 1.0))  # (H, N)
        theta_s = np.array([s._theta_s for s in skies])
        up = np.array([s._up for s in skies])
        coeffs = skies[0]._coeffs

        def relative(key: str) -> np.ndarray:
            """F(theta, gamma) / F(0, theta_s) of channel ``key``, (H, N)."""
            c = coeffs[key]
            f0 = _perez(c, np.ones_like(theta_s), theta_s)  # (H,)
            return _perez_zenith(c, cos_t)[None, :] * _perez_sun(c, gamma) / f0[:, None]

        y_z = np.array([s.zenith_luminance for s in skies])  # 0 for a dark sky
        lum = np.where(above[None, :] & up[:, None], y_z[:, None] * relative("Y"), 0.0)
        chroma = np.array([s.zenith_chromaticity for s in skies])  # (H, 2)
        xy = np.stack([chroma[:, 0:1] * relative("x"), chroma[:, 1:2] * relative("y")], axis=-1)
        return colour.xyY_to_xyz(xy, lum)

    @cached_property
    def _sun_xyz(self) -> np.ndarray:
        if not self._up:
            return np.zeros(3)
        tab = _spectral_tables()
        tau = sun_spectral_transmittance(
            self.turbidity, float(self._sun.zenith_deg), tab["wavelength"]
        )
        return colour.spectrum_to_xyz(tab["wavelength"], tab["extraterrestrial"] * tau)

    @property
    def sun_normal_illuminance(self) -> float:
        """Illuminance of the sun's direct beam on a surface facing the sun [lux]
        (at the mean earth-sun distance); 0 when the sun is below the horizon."""
        return float(self._sun_xyz[1])

    @property
    def sun_chromaticity(self) -> tuple[float, float]:
        """CIE 1931 (x, y) of the direct sunlight (D65 white point when the sun is down)."""
        x, y = colour.xyz_to_chromaticity(self._sun_xyz)
        return float(x), float(y)
