"""Colour and spectra: CIE XYZ, sRGB, CIE daylight spectra, PAR and radiometric values.

- XYZ -> linear sRGB -> display sRGB follows IEC 61966-2-1:1999 (the sRGB
  standard): its matrix for D65-white XYZ and its piecewise transfer function.
- A daylight spectrum of chromaticity (x, y) is the CIE daylight
  S = S0 + M1 S1 + M2 S2 (CIE 15:2004, eq. 3.5-3.6), with the basis functions
  S0, S1, S2 shipped in ``sky/data/cie_daylight_basis.csv``.
- Photometric <-> radiometric conversions use the CIE 1931 2-degree observer's
  ybar (``sky/data/cie1931_2deg_cmf.csv``) and K_m = 683 lm/W (CIE 15:2004).

PAR is the photon flux density between 400 and 700 nm (McCree 1972):
PAR = int_400^700 E(l) l / (h c N_A) dl [umol m^-2 s^-1] with E in W m^-2 nm^-1.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike

from ._checks import number
from ._tables import read_table
from .errors import ParameterError

__all__ = [
    "K_M",
    "cie_cmfs",
    "daylight_spectrum",
    "illuminance_to_par_umol",
    "illuminance_to_w_m2",
    "linear_srgb_to_srgb",
    "spectrum_to_xyz",
    "xyY_to_xyz",
    "xyz_to_chromaticity",
    "xyz_to_linear_srgb",
    "xyz_to_srgb",
]

#: Maximum luminous efficacy of radiation for photopic vision [lm/W] (CIE 15:2004).
K_M = 683.0
#: Planck constant [J s], speed of light [m/s], Avogadro constant [1/mol] (SI 2019, exact).
_H, _C, _NA = 6.62607015e-34, 299792458.0, 6.02214076e23


#: sRGB (IEC 61966-2-1) matrix from CIE XYZ (D65 white, Y = 1) to linear RGB.
_XYZ_TO_SRGB = np.array(
    [
        [3.2406, -1.5372, -0.4986],
        [-0.9689, 1.8758, 0.0415],
        [0.0557, -0.2040, 1.0570],
    ]
)


@lru_cache(maxsize=1)
def cie_cmfs() -> tuple[np.ndarray, np.ndarray]:
    """The CIE 1931 2-degree colour-matching functions.

    Returns
    -------
    wavelengths : ndarray (K,)
        [nm], 360 to 830 in 5 nm steps.
    cmfs : ndarray (K, 3)
        xbar, ybar, zbar [dimensionless] (CIE 15:2004).
    """
    t = read_table("cie1931_2deg_cmf.csv")
    return t[:, 0], t[:, 1:4]


@lru_cache(maxsize=1)
def _daylight_basis() -> tuple[np.ndarray, np.ndarray]:
    t = read_table("cie_daylight_basis.csv")
    return t[:, 0], t[:, 1:4]


def _chromaticity_array(chromaticity: object, name: str = "chromaticity") -> np.ndarray:
    xy = np.asarray(chromaticity, dtype=float)
    if xy.shape[-1:] != (2,):
        raise ParameterError(f"{name} must have shape (..., 2) (CIE x, y), got {xy.shape}")
    if not np.all(np.isfinite(xy)) or np.any(xy <= 0) or np.any(xy.sum(axis=-1) >= 1):
        raise ParameterError(f"{name} must satisfy 0 < x, 0 < y, x + y < 1; got {xy.tolist()}")
    return xy


def daylight_spectrum(
    chromaticity: object, wavelengths: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The CIE daylight spectrum of a chromaticity, S(560 nm) = 100.

    Parameters
    ----------
    chromaticity : array (..., 2)
        CIE 1931 (x, y), near the daylight locus (CCT 4000 to 25000 K).
    wavelengths : array (K,), optional
        [nm] in [300, 830]; default the basis table's 5 nm grid.

    Returns
    -------
    wavelengths : ndarray (K,) [nm]
    spectrum : ndarray (..., K)
        Relative spectral power [-], normalised to 100 at 560 nm; negative
        values (possible far from the daylight locus) are clipped to 0.

    Notes
    -----
    M1 = (-1.3515 - 1.7703 x + 5.9114 y) / M, M2 = (0.0300 - 31.4424 x + 30.0717 y) / M,
    M = 0.0241 + 0.2562 x - 0.7341 y (CIE 15:2004 eq. 3.6). S1 and S2 vanish at
    560 nm, so S(560) = S0(560) = 100 for any chromaticity.
    """
    xy = _chromaticity_array(chromaticity)
    wl0, basis = _daylight_basis()
    if wavelengths is None:
        wl = wl0
    else:
        wl = np.asarray(wavelengths, dtype=float)
        if wl.ndim != 1 or np.any(wl < wl0[0]) or np.any(wl > wl0[-1]):
            raise ParameterError(f"wavelengths must be a 1-D array in [{wl0[0]}, {wl0[-1]}] nm")
        basis = np.stack([np.interp(wl, wl0, basis[:, k]) for k in range(3)], axis=1)
    x, y = xy[..., 0], xy[..., 1]
    m = 0.0241 + 0.2562 * x - 0.7341 * y
    m1 = (-1.3515 - 1.7703 * x + 5.9114 * y) / m
    m2 = (0.0300 - 31.4424 * x + 30.0717 * y) / m
    s = basis[:, 0] + m1[..., None] * basis[:, 1] + m2[..., None] * basis[:, 2]
    return wl, np.maximum(s, 0.0)


def spectrum_to_xyz(wavelengths: np.ndarray, spectrum: np.ndarray) -> np.ndarray:
    """Photometric CIE XYZ of a spectral quantity.

    Parameters
    ----------
    wavelengths : (K,) [nm], increasing, within [360, 830]
    spectrum : (..., K) spectral irradiance [W m^-2 nm^-1] (or radiance [W m^-2 sr^-1 nm^-1])

    Returns
    -------
    (..., 3) X, Y, Z with Y in [lux] (or [cd/m^2]): K_m * int S xbar/ybar/zbar dl,
    trapezoidal rule on the given wavelengths.
    """
    wl = np.asarray(wavelengths, dtype=float)
    s = np.asarray(spectrum, dtype=float)
    wl_c, cmf = cie_cmfs()
    bars = np.stack([np.interp(wl, wl_c, cmf[:, k], left=0.0, right=0.0) for k in range(3)])
    return K_M * np.trapezoid(s[..., None, :] * bars, wl, axis=-1)


def xyz_to_chromaticity(xyz: np.ndarray) -> np.ndarray:
    """CIE (x, y) of XYZ values (..., 3) -> (..., 2); where X+Y+Z = 0 returns the
    D65 white point (0.3127, 0.3290) instead of NaN."""
    xyz = np.asarray(xyz, dtype=float)
    total = xyz.sum(axis=-1)
    ok = total > 0
    safe = np.where(ok, total, 1.0)
    xy = xyz[..., :2] / safe[..., None]
    return np.where(ok[..., None], xy, np.array([0.3127, 0.3290]))


def xyY_to_xyz(chromaticity: ArrayLike, luminance: ArrayLike) -> np.ndarray:
    """CIE XYZ (..., 3) from chromaticity (..., 2) and Y (...), in Y's unit
    ([cd/m^2] or [lux]): X = x Y / y, Z = (1 - x - y) Y / y."""
    xy = np.asarray(chromaticity, dtype=float)
    big_y = np.asarray(luminance, dtype=float)
    x, y = xy[..., 0], xy[..., 1]
    safe_y = np.where(y > 0, y, 1.0)
    scale = np.where(y > 0, big_y / safe_y, 0.0)
    return np.stack([x * scale, big_y, (1.0 - x - y) * scale], axis=-1)


def xyz_to_linear_srgb(xyz: np.ndarray) -> np.ndarray:
    """Linear sRGB (..., 3) of CIE XYZ (..., 3) (IEC 61966-2-1 matrix, D65 white);
    same scale as the input (XYZ with Y = 1 -> white (1, 1, 1)); not clipped."""
    return np.asarray(xyz, dtype=float) @ _XYZ_TO_SRGB.T


def linear_srgb_to_srgb(rgb: np.ndarray) -> np.ndarray:
    """Display (gamma-encoded) sRGB in [0, 1] of linear sRGB, clipped to [0, 1] first
    (IEC 61966-2-1: 12.92 c for c <= 0.0031308, else 1.055 c^(1/2.4) - 0.055)."""
    c = np.clip(np.asarray(rgb, dtype=float), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1.0 / 2.4) - 0.055)


def xyz_to_srgb(xyz: np.ndarray, exposure: float = 1.0) -> np.ndarray:
    """Display sRGB in [0, 1] of XYZ [cd/m^2]: the XYZ are multiplied by ``exposure``
    [m^2/cd] (so Y * exposure = 1 is full white), converted and gamma-encoded.
    Colours out of the sRGB gamut are clipped per channel."""
    exposure = number("exposure", exposure, 0.0, unit="m^2/cd", above=True)
    return linear_srgb_to_srgb(xyz_to_linear_srgb(np.asarray(xyz, dtype=float) * exposure))


def _absolute_daylight(illuminance: object, chromaticity: object) -> tuple[np.ndarray, np.ndarray]:
    """Daylight spectral irradiance [W m^-2 nm^-1] (..., K) with the given illuminance [lux]."""
    wl, rel = daylight_spectrum(chromaticity)
    try:
        lux = np.asarray(illuminance, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"illuminance: must be numbers [lux], got {illuminance!r}") from None
    if not np.all(np.isfinite(lux)) or np.any(lux < 0):
        raise ParameterError("illuminance must be finite and >= 0 lux")
    per_unit = spectrum_to_xyz(wl, rel)[..., 1]  # lux of the relative spectrum
    try:
        scale = lux / per_unit
    except ValueError:
        raise ParameterError(
            f"illuminance, chromaticity: shapes {lux.shape} and {(*per_unit.shape, 2)} "
            "do not broadcast (one (x, y) pair per illuminance, or one for all)"
        ) from None
    return wl, rel * scale[..., None]


def _band(wl: np.ndarray, values: np.ndarray, band_nm: tuple[float, float]) -> float | np.ndarray:
    lo, hi = band_nm
    if not (wl[0] <= lo < hi <= wl[-1]):
        raise ParameterError(f"band_nm = {band_nm!r} must lie within [{wl[0]}, {wl[-1]}] nm")
    fine = np.arange(lo, hi + 0.5, 1.0)
    interp = np.stack([np.interp(fine, wl, v) for v in values.reshape(-1, wl.size)])
    out = np.trapezoid(interp, fine, axis=-1).reshape(values.shape[:-1])
    return float(out) if out.ndim == 0 else out


def illuminance_to_par_umol(illuminance: object, chromaticity: object) -> float | np.ndarray:
    """Photosynthetic photon flux density [umol m^-2 s^-1] (400-700 nm) of daylight.

    Parameters
    ----------
    illuminance : float or array
        Illuminance [lux] (or luminance [cd/m^2], giving [umol m^-2 s^-1 sr^-1]).
    chromaticity : array (..., 2)
        CIE 1931 (x, y) of the light; its spectrum is taken as the CIE daylight
        of that chromaticity (:func:`daylight_spectrum`).
    """
    wl, e = _absolute_daylight(illuminance, chromaticity)
    photons = e * (wl * 1e-9) / (_H * _C * _NA) * 1e6  # [umol m^-2 s^-1 nm^-1]
    return _band(wl, photons, (400.0, 700.0))


def illuminance_to_w_m2(
    illuminance: object, chromaticity: object, band_nm: tuple[float, float] = (300.0, 830.0)
) -> float | np.ndarray:
    """Irradiance [W/m^2] of daylight in a wavelength band, from its illuminance.

    Parameters
    ----------
    illuminance : float or array
        [lux] (or [cd/m^2], giving [W m^-2 sr^-1]).
    chromaticity : array (..., 2)
        CIE 1931 (x, y); spectrum = CIE daylight of that chromaticity.
    band_nm : (float, float)
        Wavelength band [nm], within the daylight basis's 300-830 nm; default the
        whole 300-830 nm (use (400, 700) for PAR in W/m^2). Solar energy outside
        300-830 nm (about 40 % of the broadband irradiance, mostly infrared) is
        not included.
    """
    wl, e = _absolute_daylight(illuminance, chromaticity)
    return _band(wl, e, band_nm)
