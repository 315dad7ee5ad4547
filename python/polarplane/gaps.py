"""Gap fractions: what a point sees of the sky through a plant, ring by ring.

The occlusion masks of ``polar_plane`` (docs/visibility.md) at any points,
read as a virtual hemispherical photograph or plant canopy analyser: for each
ring of the polar plane (equal form factor, so rings are not equally wide in
angle) the share of its sector-centre rays that leave the plant without
meeting a leaf or a branch. Under a random canopy it follows Beer's
law, which is how it is checked (docs/gaps.md),
and inverted it gives the effective leaf area index, as hemispherical
photographs and the LAI-2000/2200 canopy analysers read it.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from itertools import pairwise
from pathlib import Path
from typing import Any, Literal, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._checks import flag, number, unit_rows, whole
from ._progress import counted, progress_calls
from .errors import ParameterError
from .illuminate import DEFAULT_RINGS, DEFAULT_SECTORS, branch_cones
from .plant import Plant
from .polar_plane import PolarPlane

__all__ = [
    "BANDS_DEG",
    "LAI_MAX_ANGLE_DEG",
    "MAX_PHOTOS",
    "GapFraction",
    "gap_fraction",
    "lai_weights",
    "looks_up",
    "view_cap_sectors",
]

#: Edges of the default bands of angle from the normal [deg]: 15 degrees each.
BANDS_DEG = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0)
#: Rings whose centre lies below this zenith angle make the effective LAI by
#: default [deg] (the LAI-2000's fifth and lowest ring ends at 74 deg).
LAI_MAX_ANGLE_DEG = 75.0
#: Normals within this angle of the zenith count as looking up [deg].
UP_TOLERANCE_DEG = 1.0
#: Points drawn in one photographs file by default.
MAX_PHOTOS = 6
#: Points unpacked at a time.
BLOCK = 1024


@dataclass(frozen=True, eq=False)  # arrays: compared by identity, not elementwise
class GapFraction:
    """Gap fractions at P points through a plant, on an n x m polar plane.

    Attributes
    ----------
    angle_deg : (n,) float
        Each ring's centre angle from the points' normal [deg],
        ``asin(sqrt((k + 1/2) / n))``: the zenith angle when the normal is up.
    open : (P, n, m) bool
        Whether the ray through each sector centre meets no leaf or branch
        (whatever it reaches beyond: sky, or ground for a tilted normal).
        Sector j's centre lies ``(j + 1/2) 360 / m`` degrees round from the
        point's local +x axis towards its +y (docs/polar-plane.md); for an
        upward normal those are east (+x) and north (+y), so the angle runs
        counter-clockwise seen from above.
    above_horizon : (P, n, m) bool
        Whether each sector centre's direction points above the horizon
        (world z > 0); all True for an upward normal.
    normals : (P, 3) float
        The unit normal of each point.
    points : (P, 3) float
        The points [m].
    made_by : dict
        What made the gaps, for the tables' metadata (``gap_fraction`` gives
        the plant's source, seed and leaves and whether branches occluded;
        empty by default).
    """

    angle_deg: NDArray[np.float64]
    open: NDArray[np.bool_]
    above_horizon: NDArray[np.bool_]
    normals: NDArray[np.float64]
    points: NDArray[np.float64]
    made_by: dict[str, Any] = field(default_factory=dict)

    @property
    def gap(self) -> NDArray[np.float64]:
        """(P, n) share of each ring's sector-centre rays that meet nothing [-]
        (the gap fraction of the plant, below the horizon too)."""
        return np.asarray(self.open.mean(axis=2), dtype=np.float64)

    @property
    def sky_view_factor(self) -> NDArray[np.float64]:
        """(P,) form factor from the point to the sky the plant leaves open [-]:
        the share of sector centres open and above the horizon, as every
        sector holds the same share of the cosine-weighted hemisphere (1 in
        the open looking up, 0.5 for a vertical normal, as ``pp.illuminate``'s
        ``sky_view_factor``)."""
        sky = self.open & self.above_horizon
        return np.asarray(sky.mean(axis=(1, 2)), dtype=np.float64)

    @property
    def looking_up(self) -> NDArray[np.bool_]:
        """(P,) whether each point looks up: its normal within 1 deg of +z, so
        the rings' angles are zenith angles (what ``effective_lai`` needs)."""
        return looks_up(self.normals)

    def bands(self, edges_deg: ArrayLike = BANDS_DEG) -> NDArray[np.float64]:
        """(P, B) gap fraction [-] in each band between ``edges_deg`` (B + 1
        increasing angles from the normal, in [0, 90] [deg]; default 15-degree
        bands), each ring weighted by the solid angle it shares with the band
        (a ring wider than a band counts in every band it reaches)."""
        try:
            e = np.asarray(edges_deg, dtype=np.float64)
        except (TypeError, ValueError):
            e = np.zeros(0)
        if e.ndim != 1 or len(e) < 2 or not (np.diff(e) > 0).all() or e[0] < 0 or e[-1] > 90:
            raise ParameterError(
                "edges_deg: must be two or more increasing angles in [0, 90] deg, "
                f"got {edges_deg!r}"
            )
        n = len(self.angle_deg)
        ring = np.degrees(np.arcsin(np.sqrt(np.arange(n + 1) / n)))  # the rings' edges
        out = np.empty((self.open.shape[0], len(e) - 1))
        for b, (lo, hi) in enumerate(pairwise(e)):
            a = np.radians(np.clip(ring[:-1], lo, hi))
            z = np.radians(np.clip(ring[1:], lo, hi))
            w = np.cos(a) - np.cos(z)  # each ring's solid angle inside the band / 2 pi [sr]
            out[:, b] = self.gap @ w / w.sum()
        return out

    @overload
    def effective_lai(
        self,
        max_angle_deg: float = ...,
        *,
        pooled: Literal[False] = ...,
        view_cap: tuple[float, float] | None = ...,
    ) -> NDArray[np.float64]: ...
    @overload
    def effective_lai(
        self,
        max_angle_deg: float = ...,
        *,
        pooled: Literal[True],
        view_cap: tuple[float, float] | None = ...,
    ) -> float: ...
    @overload
    def effective_lai(
        self,
        max_angle_deg: float = ...,
        *,
        pooled: bool,
        view_cap: tuple[float, float] | None = ...,
    ) -> NDArray[np.float64] | float: ...

    def effective_lai(
        self,
        max_angle_deg: float = LAI_MAX_ANGLE_DEG,
        *,
        pooled: bool = False,
        view_cap: tuple[float, float] | None = None,
    ) -> NDArray[np.float64] | float:
        """The effective leaf area index above the points [m² m⁻²], read from
        the gaps as hemispherical photographs and the LAI-2000/2200 read it:
        Miller's (1967) integral truncated at ``max_angle_deg`` (zenith
        angle [deg], in (0, 90]), as the LAI-2000's (Welles & Norman 1991).

        Each ring k whose centre angle θ_k (``angle_deg``) lies below
        ``max_angle_deg`` gives a contact number K_k = -ln(gap_k) cos θ_k,
        and LAI = 2 Σ K_k w_k with w_k = cos θ_lo - cos θ_hi of the ring's
        own edges (sin² θ in [k/n, (k+1)/n)), normalised to sum 1 over the
        rings used (:func:`lai_weights`). Under a random canopy K(θ) =
        G(θ) LAI and ∫ G sin θ dθ = 1/2 over the hemisphere, so to 90 deg it
        holds for any leaf angle distribution (to the rings' quadrature:
        horizontal leaves read +0.7 % at 64 rings); truncated, only for
        leaves spread over the sphere (G = 1/2). Truncation biases the rest:
        at 75 deg and 64 rings horizontal leaves read 1.250 times their LAI
        (1 + cos 75° = 1.259 in the limit of fine rings) and vertical ones
        0.913 times (0.910). Rings are taken whole, by their centre, so the
        integral ends at the outer edge of the last ring used: 75.5 deg for
        75 at 16 to 64 rings, but 69.3 deg at 8 rings (horizontal leaves
        then read 1.36 times their LAI); coarse planes truncate where their
        rings fall.

        ``pooled=False`` gives one value per point, (P,), each from its own
        rings; ``pooled=True`` one float, the log of each ring's gap averaged
        over all points first (the "log of the mean" over readings: the
        LAI-2200's effective LAI, the LAI it reports, from the mean of the
        logs, times its ACF; see :meth:`clumping_index`), so the gaps between
        points' views count and clumping between them lowers it. The mean
        of the per-point values lies above it even under a random canopy:
        minus the log of a ring's sampled gap is biased up by about its
        variance / (2 gap²) (1-3 % for the random canopies of docs/gaps.md).

        It is the effective LAI: clumping is not corrected for (see
        :meth:`clumping_index`), and branches
        count as leaves when they occlude (a plant area index). For an
        isolated plant it is the LAI of the view, the sky past the crown
        counting as gap, not the plant's leaf area over its ground area:
        that needs a canopy wider than the view (or a view cap).

        ``view_cap=(azimuth_deg, width_deg)`` reads only the sectors whose
        centre lies within ``width_deg / 2`` of the compass azimuth
        ``azimuth_deg`` (clockwise from north), as the LAI-2000/2200's view
        caps restrict its view (to keep out the operator, a gap or, under a
        lone tree, the open sky past it): e.g. ``(270, 90)`` looks west over
        a quarter of the azimuths. Under a random canopy every cap reads the
        same LAI, with the noise of fewer rays (docs/gaps.md).

        A ring with no open ray (of its m, or of the P m of all points when
        pooled; of those in the view cap) saturates: its gap is taken as half
        a ray (0.5 / m or 0.5 / (P m), m the sectors read) and a warning says
        how many, the LAI being then a lower bound. Raises ParameterError
        unless every normal lies within 1 deg of +z (the zenith angles are
        the rings' angles only looking up), for
        ``max_angle_deg`` outside (0, 90] or when no ring's centre lies
        below it.
        """
        pooled = flag("pooled", pooled)
        p, n, m = self.open.shape
        w = lai_weights(n, max_angle_deg)
        self._check_up("the effective LAI")
        seen = self.open if view_cap is None else self.open[..., view_cap_sectors(m, view_cap)]
        k = seen.shape[2]
        if pooled:
            gap = np.asarray(seen.mean(axis=(0, 2)), dtype=np.float64)
            rays = p * k
        else:
            gap = np.asarray(seen.mean(axis=2), dtype=np.float64)
            rays = k
        used = w > 0
        saturated = gap[..., used] == 0.0
        if saturated.any():
            below = f"below {float(max_angle_deg):g} deg"
            if pooled:
                which = (
                    f"{int(saturated.sum())} of {int(used.sum())} rings {below} have no open "
                    f"ray among the {rays} of all points"
                )
            else:
                points = int(saturated.any(axis=1).sum())
                which = (
                    f"{int(saturated.sum())} ring(s) {below} at {points} of {p} points have no "
                    f"open ray among their {rays}"
                )
            warnings.warn(
                f"effective_lai: {which}; their gap is taken as half a ray, so the LAI is a "
                "lower bound",
                stacklevel=2,
            )
        contact = -np.log(np.maximum(gap, 0.5 / rays)) * np.cos(np.radians(self.angle_deg))
        lai = 2.0 * contact @ w
        return float(lai) if pooled else np.asarray(lai, dtype=np.float64)

    @overload
    def clumping_index(
        self,
        max_angle_deg: float = ...,
        *,
        segments: int = ...,
        view_cap: tuple[float, float] | None = ...,
        by_ring: Literal[False] = ...,
    ) -> float: ...
    @overload
    def clumping_index(
        self,
        max_angle_deg: float = ...,
        *,
        segments: int = ...,
        view_cap: tuple[float, float] | None = ...,
        by_ring: Literal[True],
    ) -> NDArray[np.float64]: ...

    def clumping_index(
        self,
        max_angle_deg: float = LAI_MAX_ANGLE_DEG,
        *,
        segments: int = 1,
        view_cap: tuple[float, float] | None = None,
        by_ring: bool = False,
    ) -> float | NDArray[np.float64]:
        """Lang & Xiang's (1986) clumping index Ω [-] of the foliage the points
        see, from the logarithmic average of their gaps: the effective LAI of
        the gaps pooled over every segment (the log of the mean, as
        ``effective_lai(pooled=True)``) over the LAI of the segments' own gaps
        averaged (the mean of the logs), with the rings and weights of
        :meth:`effective_lai`. 1 for foliage spread at random over the
        segments, below 1 when it is clumped between them; the LAI corrected
        for that clumping is ``effective_lai(pooled=True) / Ω``, which the
        LAI-2200 reports as its LAI and calls Ω its apparent clumping factor.

        A segment is one point's ring with ``segments = 1`` (each reading a
        segment, as the LAI-2200 averages readings), or each of ``segments``
        equal runs of azimuth in every point's ring (the Lang & Xiang method
        of hemispherical photographs; ``segments`` must divide the sectors
        read). ``by_ring=True`` gives (n,) Ω per ring instead, ln of the mean
        gap over the mean of the ln, NaN for the rings not used. ``view_cap``
        as in :meth:`effective_lai`: its sectors only, segments running
        round its azimuths.

        Ω is NaN where the view holds no foliage (every gap 1). A segment with
        no open ray is taken as half a ray open (0.5 over its rays), with a
        warning, and so is a pooled gap below that: Ω is then an upper bound
        (1 for a ring shut everywhere); use fewer, longer segments. Each
        segment's gap is a sample of few rays, and the log of a sample is
        biased down by about its variance / (2 gap²), so even a random canopy
        reads Ω a little under 1 (0.979 under the random canopy of LAI 1.5 in
        docs/gaps.md at 32 x 64, 0.984 expected of binomial sampling). ParameterError as for
        :meth:`effective_lai`, or for ``segments`` not a whole number
        dividing the sectors read.
        """
        by_ring = flag("by_ring", by_ring)
        p, n, m = self.open.shape
        w = lai_weights(n, max_angle_deg)
        self._check_up("the clumping index")
        if view_cap is None:
            seen = self.open
        else:
            inside = view_cap_sectors(m, view_cap)
            # Round the cap's azimuths from its first sector, so a segment is
            # a run of neighbours even when the cap spans sector 0.
            start = int(np.flatnonzero(inside & ~np.roll(inside, 1))[0]) if not inside.all() else 0
            order = (np.arange(m) + start) % m
            seen = self.open[..., order[inside[order]]]
        k = seen.shape[2]
        s = whole("segments", segments, 1)
        if k % s:
            raise ParameterError(
                f"segments: must divide the {k} sectors read per ring into equal runs, got {s}"
            )
        rays = k // s
        gap = seen.reshape(p, n, s, rays).mean(axis=3).transpose(0, 2, 1).reshape(p * s, n)
        used = w > 0
        shut = gap[:, used] == 0.0
        if shut.any():
            warnings.warn(
                f"clumping_index: {int(shut.sum())} of {shut.size} segment rings below "
                f"{float(max_angle_deg):g} deg have no open ray among their {rays}; their gap "
                "is taken as half a ray, so the index is an upper bound (use fewer segments)",
                stacklevel=2,
            )
        pooled = gap.mean(axis=0)
        # The pooled gap is floored where the segments are (half a ray of a
        # segment), so a ring shut everywhere reads 1 (no clumping seen), not
        # more: finer floors above than below made it read up to 1.4.
        log_mean = np.log(np.maximum(pooled, 0.5 / rays))
        mean_log = np.log(np.maximum(gap, 0.5 / rays)).mean(axis=0)
        if by_ring:
            ring = np.full(n, np.nan)
            with np.errstate(invalid="ignore", divide="ignore"):
                ring[used] = log_mean[used] / mean_log[used]
            return ring
        cos = np.cos(np.radians(self.angle_deg))
        effective = float(-(log_mean * cos) @ w)
        averaged = float(-(mean_log * cos) @ w)
        return effective / averaged if averaged > 0.0 else float("nan")

    def _check_up(self, what: str) -> None:
        """ParameterError unless every point looks up (for ``what``)."""
        up = self.looking_up
        if not up.all():
            i = int(np.argmin(up))
            raise ParameterError(
                f"normals: {what} needs points looking up (normal within "
                f"{UP_TOLERANCE_DEG:g} deg of +z); point {i} looks along {self.normals[i]}"
            )

    def to_dataframe(
        self,
        lai_max_angle_deg: float = LAI_MAX_ANGLE_DEG,
        view_cap: tuple[float, float] | None = None,
    ) -> Any:
        """One row per point and ring: ``point``, its position ``x_m``, ``y_m``,
        ``z_m`` [m] and normal ``normal_x``, ``normal_y``, ``normal_z``, the
        point's ``sky_view_factor`` [-] and ``effective_lai`` [m² m⁻²]
        (:meth:`effective_lai` from the rings centred below
        ``lai_max_angle_deg`` [deg], through ``view_cap`` if given; empty,
        NaN, for a point not looking up)
        repeated on its rows, the ``ring``, its centre ``angle_deg`` from the
        normal [deg] and its ``gap_fraction`` [-]. Its ``attrs`` (kept in a
        Parquet file's metadata) say what made it: :attr:`made_by`, the
        plane, the LAI's angle and view cap, and the version."""
        import pandas as pd

        p, n = self.gap.shape
        up = self.looking_up
        lai = np.full(p, np.nan)
        if up.any():
            some = self if up.all() else self._subset(up)
            lai[up] = some.effective_lai(lai_max_angle_deg, view_cap=view_cap)
        else:
            lai_weights(n, lai_max_angle_deg)  # its argument checked all the same
            if view_cap is not None:
                view_cap_sectors(self.open.shape[2], view_cap)
        i = np.repeat(np.arange(p), n)
        df = pd.DataFrame(
            {
                "point": i,
                "x_m": self.points[i, 0],
                "y_m": self.points[i, 1],
                "z_m": self.points[i, 2],
                "normal_x": self.normals[i, 0],
                "normal_y": self.normals[i, 1],
                "normal_z": self.normals[i, 2],
                "sky_view_factor": self.sky_view_factor[i],
                "effective_lai": lai[i],
                "ring": np.tile(np.arange(n), p),
                "angle_deg": np.tile(self.angle_deg, p),
                "gap_fraction": self.gap.ravel(),
            }
        )
        # What made it, kept by Parquet (pandas writes ``attrs`` in its metadata).
        df.attrs.update(
            {
                **self.made_by,
                "rings": int(n),
                "sectors": int(self.open.shape[2]),
                "lai_max_angle_deg": float(lai_max_angle_deg),
                "view_cap_deg": None if view_cap is None else [float(x) for x in view_cap],
                "polarplane": _core.__version__,
            }
        )
        return df

    def _subset(self, rows: NDArray[np.bool_]) -> GapFraction:
        """The points where ``rows`` (P,) is True."""
        return replace(
            self,
            open=self.open[rows],
            above_horizon=self.above_horizon[rows],
            normals=self.normals[rows],
            points=self.points[rows],
        )

    def save_photos(self, path: str | Path, max_points: int = MAX_PHOTOS) -> Path:
        """The first ``max_points`` points' planes as fisheye pictures in one PNG
        at ``path``, seen from behind the plane, looking along the normal:
        plant black, open sky white, open directions below the horizon grey
        (the distance from the centre is the sine of the angle from the
        normal). For an upward normal north is at the top and east on the
        left, as a camera on the ground sees the sky; otherwise the plane's
        local axes are labelled with their world directions (compass azimuth
        and elevation)."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.colors import ListedColormap

        shown = min(len(self.points), whole("max_points", max_points, 1))
        fig, axes = plt.subplots(
            1,
            shown,
            figsize=(max(3.4 * shown, 5.0), 4.1),
            subplot_kw={"projection": "polar"},
            squeeze=False,
        )
        _, n, m = self.open.shape
        radius = np.sqrt(np.arange(n + 1) / n)
        # Sector j's edges, from local +x counter-clockwise seen from the front,
        # placed so that looking along the normal +x is on the left and +y at
        # the top (for an upward normal: east left, north up).
        theta = np.radians(90.0 - np.arange(m + 1) * 360.0 / m)
        colours = ListedColormap(["black", "0.62", "white"])
        t, b = _core.tangent_frames(np.ascontiguousarray(self.normals[:shown]))
        for ax, i in zip(axes[0], range(shown), strict=True):
            ax.set_theta_zero_location("N")
            ax.set_theta_direction(1)
            seen = np.where(self.open[i], np.where(self.above_horizon[i], 2, 1), 0)
            ax.pcolormesh(theta, radius, seen, cmap=colours, vmin=-0.5, vmax=2.5, shading="flat")
            ax.set_ylim(0, 1)
            ax.set_yticks([np.sin(np.radians(a)) for a in (30, 60)])
            ax.set_yticklabels(["30°", "60°"], fontsize=7, color="tab:red")
            ax.set_xticks(np.radians([0, 90, 180, 270]))
            if self.looking_up[i]:  # within 1 deg of the zenith, as effective_lai
                ax.set_xticklabels(["N", "E", "S", "W"], fontsize=8)
            else:
                axes_world = (b[i], t[i], -b[i], -t[i])  # at the top, left, bottom, right
                ax.set_xticklabels([_direction_name(v) for v in axes_world], fontsize=6)
            ax.grid(color="tab:red", alpha=0.4, lw=0.5)
            x, y, z = self.points[i]
            nx, ny, nz = self.normals[i]
            ax.set_title(
                f"({x:.2f}, {y:.2f}, {z:.2f}) m, looking along ({nx:.2f}, {ny:.2f}, {nz:.2f})\n"
                f"sky view factor {self.sky_view_factor[i]:.3f}",
                fontsize=7,
            )
        fig.suptitle("plant black, open sky white, open below the horizon grey", fontsize=8)
        fig.tight_layout()
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=110)
        plt.close(fig)
        return out

    def __repr__(self) -> str:
        p, n, m = self.open.shape
        svf = self.sky_view_factor.mean()
        return f"GapFraction({p} points, {n} x {m} plane, mean sky view factor {svf:.3f})"


def gap_fraction(
    plant: Plant,
    points: ArrayLike,
    normals: ArrayLike = (0.0, 0.0, 1.0),
    *,
    rings: int = DEFAULT_RINGS,
    sectors: int = DEFAULT_SECTORS,
    branches: bool = True,
    progress: Callable[..., Any] | None = None,
) -> GapFraction:
    """The plant's gap fraction seen from ``points`` (P, 3) [m], ring by ring.

    ``normals`` is one direction, (3,) or (1, 3) (default straight up, a
    camera looking at the zenith), or one per point (P, 3), normalised here; each point sees
    the hemisphere on its normal's side, through the sector centres of a
    ``rings`` x ``sectors`` polar plane. The rays are exact (the
    ``polar_plane`` masks, equal to ray casting through the same centres);
    leaves and, unless ``branches=False``, branches occlude, and a point
    skips nothing, so put it off the leaves (a point inside a branch sees
    nothing, as a ray leaving the wood would, and a warning names it). The
    ground does not occlude: rays below the horizon (for a tilted normal)
    are open unless the plant hides them, and do not count as sky. The
    result holds ``rings * sectors`` bytes per point (8 kB at 64 x 128;
    twice that when some normal is not straight up), so a million points
    take 8 GB: light them in parts. The rays take about 1 ms per point
    under the paper tree at 64 x 128 on 2 cores.

    ``progress``, if given, is called as :func:`polarplane.illuminate`'s:
    with a message, and, if it has a parameter named ``done``, about ten
    times a second with the message and the share of the points done in
    [0, 1]. Ctrl-C stops the rays within a few points.

    Raises ParameterError for ``points`` not of shape (P, 3) with P >= 1
    [m], normals not one direction or one per point, or zero or not
    finite, and a plane outside the polar plane's bounds.
    """
    if not isinstance(plant, Plant):
        raise ParameterError(f"plant: must be a Plant, got {type(plant).__name__}")
    rings = whole("rings", rings, 1)
    sectors = whole("sectors", sectors, 1)
    branches = flag("branches", branches)
    plane = PolarPlane(rings, sectors)  # refuses a plane the masks cannot take
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 1 and p.shape == (3,):
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0:
        raise ParameterError(f"points: must have shape (P, 3) with P >= 1 [m], got {p.shape}")
    if not np.isfinite(p).all():
        raise ParameterError(f"points: must be finite, got {p[~np.isfinite(p).all(axis=1)][0]}")
    n = np.asarray(normals, dtype=np.float64)
    if n.shape in ((3,), (1, 3)):
        n = np.broadcast_to(n.reshape(3), p.shape)
    if n.shape != p.shape:
        raise ParameterError(
            f"normals: must be one direction (3,) or (1, 3), or one per point {p.shape}, "
            f"got {n.shape}"
        )
    # Of any length: 1e-200 or 1e200 long normals keep their direction (the
    # squares of the one underflowed, refused as zero; the other overflowed).
    bad = ~np.isfinite(n).all(axis=1) | (n == 0.0).all(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise ParameterError(f"normals: must be finite and not zero, got {n[i]} at point {i}")
    n = np.ascontiguousarray(unit_rows(n))
    cones = branch_cones(plant) if branches else np.zeros((0, 9))
    polygons = np.ascontiguousarray(plant.leaf_vertices, dtype=np.float64)
    occ = _core.OcclusionScene(polygons, np.ascontiguousarray(cones), len(plant))
    pts = np.ascontiguousarray(p)
    if branches:
        wood = np.flatnonzero(occ.inside(pts))  # as inside_branches, on this scene's prisms
        if len(wood):
            shown = ", ".join(str(i) for i in wood[:5]) + (", ..." if len(wood) > 5 else "")
            warnings.warn(
                f"points: {len(wood)} of {len(p)} lie inside a branch (point {shown}) and "
                "see nothing; move them out of the wood",
                stacklevel=2,
            )
    skip = np.full(len(p), np.iinfo(np.uint32).max, np.uint32)
    say, tick = progress_calls(progress)
    stage = f"gaps seen from {len(p)} point(s)"
    say(stage)
    masks, _ = counted(
        lambda counter: occ.masks(pts, n, skip, rings, sectors, counter),
        tick,
        stage,
        0,
        len(p),
    )
    # Unpacked by blocks of points into one array (one byte per ray), so no
    # (P, n, m) temporaries; the masks' bit set means hidden.
    words = -(-sectors // 64)
    open_ = np.empty((len(p), rings, sectors), bool)
    for i in range(0, len(p), BLOCK):
        bits = np.unpackbits(masks[i : i + BLOCK].view(np.uint8), axis=1, bitorder="little")
        open_[i : i + BLOCK] = bits.reshape(-1, rings, 64 * words)[:, :, :sectors] == 0
    del masks
    # Each sector centre's height in the world: local (x, y, z) along the
    # core's tangent frame (t, b) and the normal. All above the horizon for
    # upward normals, which share one read-only array of the plane's shape.
    if np.all(n[:, 2] == 1.0):
        above = np.broadcast_to(np.ones((1, rings, sectors), bool), open_.shape)
    else:
        local = plane.sector_directions  # (n m, 3)
        t, b = _core.tangent_frames(n)
        heights = np.column_stack([t[:, 2], b[:, 2], n[:, 2]])  # each local axis' world z
        above = np.empty((len(p), rings * sectors), bool)
        for i in range(0, len(p), BLOCK):
            above[i : i + BLOCK] = heights[i : i + BLOCK] @ local.T > 0.0
        above = above.reshape(len(p), rings, sectors)
    made_by = {
        "plant": str(plant.source),
        "plant_seed": plant.seed,
        "leaves": len(plant),
        "trees": int(plant.trees),
        "branches": bool(branches),
    }
    return GapFraction(
        angle_deg=_ring_centres_deg(rings),
        open=open_,
        above_horizon=above,
        normals=n,
        points=p,
        made_by=made_by,
    )


def looks_up(normals: ArrayLike) -> NDArray[np.bool_]:
    """(P,) whether each of the normals (P, 3), of any length, lies within
    :data:`UP_TOLERANCE_DEG` of +z (so the rings' angles are zenith angles)."""
    n = np.atleast_2d(np.asarray(normals, dtype=np.float64))
    cos = np.cos(np.radians(UP_TOLERANCE_DEG))
    return np.asarray(n[:, 2] >= cos * np.linalg.norm(n, axis=1), dtype=np.bool_)


def view_cap_sectors(sectors: int, view_cap: Any) -> NDArray[np.bool_]:
    """(m,) the sectors of an upward plane inside ``view_cap`` = (compass
    azimuth [deg], width [deg]): sector j's centre lies (j + 1/2) 360 / m
    deg counter-clockwise from east, compass azimuth 90 deg minus that."""
    try:
        azimuth, width = (float(x) for x in view_cap)
    except (TypeError, ValueError):
        raise ParameterError(
            f"view_cap: must be (azimuth_deg, width_deg), got {view_cap!r}"
        ) from None
    if not (np.isfinite(azimuth) and np.isfinite(width) and 0.0 < width <= 360.0):
        raise ParameterError(
            f"view_cap: needs a finite azimuth and a width in (0, 360] deg, got {view_cap!r}"
        )
    phi = (np.arange(sectors) + 0.5) * 360.0 / sectors
    compass = (90.0 - phi) % 360.0
    off = np.abs((compass - azimuth + 180.0) % 360.0 - 180.0)  # [0, 180] deg
    inside = off <= 0.5 * width + 1e-9
    if not inside.any():
        raise ParameterError(
            f"view_cap: a width of {width:g} deg holds no sector centre of the "
            f"{sectors}-sector plane ({360.0 / sectors:g} deg apart); widen it"
        )
    return np.asarray(inside, dtype=np.bool_)


def lai_weights(rings: int, max_angle_deg: float = LAI_MAX_ANGLE_DEG) -> NDArray[np.float64]:
    """(rings,) weight of each ring of the polar plane in the effective LAI
    [-] (``GapFraction.effective_lai``): cos θ_lo - cos θ_hi of its edges
    (ring k spans sin² θ in [k/n, (k+1)/n)) for the rings whose centre
    angle lies below ``max_angle_deg`` [deg], in (0, 90], zero beyond,
    normalised to sum 1. ParameterError when no ring's centre lies below it."""
    n = whole("rings", rings, 1)
    top = number("max_angle_deg", max_angle_deg, 0.0, 90.0, "deg", above=True)
    centre = _ring_centres_deg(n)
    used = centre < top
    if not used.any():
        raise ParameterError(
            f"max_angle_deg: no ring of a {n}-ring plane has its centre below {top:g} deg "
            f"(the first is at {centre[0]:.1f} deg); raise it or use more rings"
        )
    cos_edges = np.sqrt(1.0 - np.arange(n + 1) / n)
    w = np.where(used, cos_edges[:-1] - cos_edges[1:], 0.0)
    return np.asarray(w / w.sum(), dtype=np.float64)


def _ring_centres_deg(rings: int) -> NDArray[np.float64]:
    """(rings,) each ring's centre angle from the normal [deg]: asin(sqrt((k + 1/2) / n))."""
    return np.degrees(np.arcsin(np.sqrt((np.arange(rings) + 0.5) / rings)))


def _direction_name(v: NDArray[np.float64]) -> str:
    """A world direction as compass azimuth and elevation, or up / down."""
    elevation = np.degrees(np.arcsin(np.clip(v[2], -1.0, 1.0)))
    if abs(elevation) > 85.0:
        return "up" if elevation > 0 else "down"
    azimuth = np.degrees(np.arctan2(v[0], v[1])) % 360.0
    return f"az {round(azimuth) % 360}°, el {round(elevation)}°"
