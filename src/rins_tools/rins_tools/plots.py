"""Shared plotting helpers (matplotlib, Agg backend, no pyplot state) for analyze/report.

A :class:`Series` is one named error history (latitude/longitude error in metres, with
its arc-second and radial forms derived from the site). :func:`error_figure` draws any
set of series as stacked panels of the chosen quantities against a time axis in
sensible units; :func:`comparison_figure` draws one quantity with optional markers at
given sample times (the paper's once-per-cycle symbols). :func:`track_figure` draws a
vehicle's track (truth and INS, latitude against longitude; an azimuthal view about the
pole for a polar track) beside its errors.

Example
-------
>>> s = Series.from_metres("M&S", t_s, north_m, east_m, site)
>>> error_figure([s], ("lat_m", "lon_m", "radial_nmi"), "paper-fig3", "out/position.png")
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from rins_common import earth
from rins_common.units import ARCSEC, DAY, DEG, HOUR, NMI

#: Tracks reaching beyond this latitude [deg] are drawn about the pole (no lat/lon chart).
POLAR_VIEW_LAT_DEG = 80.0

#: Quantities a panel can show: key -> axis label.
QUANTITIES: dict[str, str] = {
    "lat_m": "latitude error [m]",
    "lon_m": "longitude error [m]",
    "lat_arcsec": "latitude error [arcsec]",
    "lon_arcsec": "longitude error [arcsec]",
    "radial_m": "radial error [m]",
    "radial_nmi": "radial error [nmi]",
}


@dataclass
class Series:
    """One error history (errors are INS - truth).

    Attributes
    ----------
    label : str
        Legend text.
    t_s : (N,) ndarray
        Times [s].
    north_m, east_m : (N,) ndarray or None
        Latitude and longitude errors in metres (``dlat (M + h)``, ``dlon (N + h) cos L``).
    lat_arcsec, lon_arcsec : (N,) ndarray or None
        The same in arc seconds.
    style : dict
        Matplotlib line keyword arguments (color, ls, lw, marker, ...).
    """

    label: str
    t_s: NDArray
    north_m: NDArray | None = None
    east_m: NDArray | None = None
    lat_arcsec: NDArray | None = None
    lon_arcsec: NDArray | None = None
    style: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_metres(cls, label: str, t_s: ArrayLike, north_m: ArrayLike | None,
                    east_m: ArrayLike | None, site=None, **style: Any) -> Series:
        """Series from metre errors; arc seconds derived with the site's radii."""
        n = None if north_m is None else np.asarray(north_m, dtype=float)
        e = None if east_m is None else np.asarray(east_m, dtype=float)
        la = lo = None
        if site is not None:
            rm_h, rn_h = (float(r) for r in earth.principal_radii(site.lat_rad, site.height_m))
            la = None if n is None else n / rm_h / ARCSEC
            lo = None if e is None else e / (rn_h * np.cos(site.lat_rad)) / ARCSEC
        return cls(label, np.asarray(t_s, dtype=float), n, e, la, lo, dict(style))

    def values(self, quantity: str) -> NDArray | None:
        """The array of ``quantity`` (a key of :data:`QUANTITIES`), None if unknown."""
        if quantity == "lat_m":
            return self.north_m
        if quantity == "lon_m":
            return self.east_m
        if quantity == "lat_arcsec":
            return self.lat_arcsec
        if quantity == "lon_arcsec":
            return self.lon_arcsec
        if quantity in ("radial_m", "radial_nmi"):
            if self.north_m is None or self.east_m is None:
                return None
            r = np.hypot(self.north_m, self.east_m)
            return r / NMI if quantity == "radial_nmi" else r
        raise ValueError(f"unknown quantity {quantity!r}; known: {', '.join(QUANTITIES)}")


def time_axis(t_end_s: float) -> tuple[float, str]:
    """``(divisor, label)`` for a time axis spanning ``t_end_s`` seconds."""
    if t_end_s <= 600.0:
        return 1.0, "time [s]"
    if t_end_s <= 3 * HOUR:
        return 60.0, "time [min]"
    if t_end_s <= 3 * DAY:
        return HOUR, "time [h]"
    return DAY, "time [days]"


def new_figure(rows: int = 1, width_in: float = 9.0, row_height_in: float = 3.2
               ) -> tuple[Figure, list]:
    """A figure with ``rows`` stacked axes sharing x (no global pyplot state)."""
    fig = Figure(figsize=(width_in, row_height_in * rows + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    return fig, list(axes)


def save_figure(fig: Figure, path: str | Path, dpi: int = 110) -> Path:
    """Write ``fig`` as PNG (parent directories created); return the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=dpi, format="png")
    return p


def plot_series(ax, series: Sequence[Series], quantity: str, divisor: float,
                markers: dict[str, tuple[NDArray, NDArray]] | None = None) -> None:
    """Draw ``quantity`` of each series on ``ax`` (time divided by ``divisor``).

    ``markers`` maps a series label to ``(t_s, values)`` drawn as symbols only.
    """
    for s in series:
        v = s.values(quantity)
        if v is None:
            continue
        ax.plot(s.t_s / divisor, v, label=s.label, **({"lw": 1.0} | s.style))
    for label, (t, v) in (markers or {}).items():
        ax.plot(np.asarray(t) / divisor, v, ls="none", label=label,
                **_marker_style(label, series))
    ax.set_ylabel(QUANTITIES[quantity])
    ax.grid(True, alpha=0.3)


def _marker_style(label: str, series: Sequence[Series]) -> dict[str, Any]:
    for s in series:
        if label.startswith(s.label):
            return {"marker": s.style.get("marker", "o"), "color": s.style.get("color"),
                    "ms": 5, "mfc": "none"}
    return {"marker": "o", "ms": 5, "mfc": "none"}


def error_figure(series: Sequence[Series], quantities: Sequence[str], title: str,
                 path: str | Path) -> Path:
    """Stacked panels, one per quantity, of every series; written as PNG."""
    t_end = max((float(s.t_s[-1]) for s in series if len(s.t_s)), default=1.0)
    div, xlabel = time_axis(t_end)
    fig, axes = new_figure(len(quantities))
    for ax, q in zip(axes, quantities):
        plot_series(ax, series, q, div)
    axes[0].set_title(title)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel(xlabel)
    return save_figure(fig, path)


def comparison_figure(series: Sequence[Series], quantity: str, title: str,
                      path: str | Path,
                      samples: Sequence[tuple[str, NDArray, NDArray, dict]] = ()) -> Path:
    """One panel of ``quantity`` for every series plus sample symbols.

    ``samples`` are ``(label, t_s, values, style)``: symbols (joined by a line when the
    style says so), e.g. the paper's once-per-cycle "M&S" squares and "Equation"
    triangles.
    """
    t_end = max([float(s.t_s[-1]) for s in series if len(s.t_s)]
                + [float(np.max(t)) for _, t, _, _ in samples if len(t)] + [1.0])
    div, xlabel = time_axis(t_end)
    fig, (ax,) = new_figure(1, row_height_in=4.5)
    plot_series(ax, series, quantity, div)
    for label, t, v, style in samples:
        ax.plot(np.asarray(t) / div, v, label=label, **({"ls": "none", "ms": 5} | style))
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.legend(loc="best", fontsize=8)
    return save_figure(fig, path)


@dataclass
class Track:
    """A geodetic track: one position history for :func:`track_figure`.

    Attributes
    ----------
    label : str
        Legend text.
    lat_deg, lon_deg : (N,) ndarray
        Geodetic latitude and longitude (WGS-84) [deg].
    style : dict
        Matplotlib line keyword arguments.
    """

    label: str
    lat_deg: NDArray
    lon_deg: NDArray
    style: dict[str, Any] = field(default_factory=dict)


def track_coordinates(tracks: Sequence[Track]) -> tuple[list[tuple[NDArray, NDArray]],
                                                        tuple[str, str], float]:
    """Plane coordinates of every track and the axis labels and aspect ratio.

    A track within :data:`POLAR_VIEW_LAT_DEG` of the equator is drawn as longitude
    (unwrapped, so a track across the antimeridian stays whole) against latitude, with the
    aspect ``1 / cos(mean latitude)`` so a degree of either is drawn at its length on the
    ground; one beyond it about the nearer pole, the polar angle ``90 - |lat|`` [deg] as
    the radius and the longitude as the azimuth (0 deg down for the north pole), since
    longitude means nothing there.
    """
    lat_all = np.concatenate([np.asarray(t.lat_deg, float) for t in tracks])
    if np.max(np.abs(lat_all)) > POLAR_VIEW_LAT_DEG:
        sign = 1.0 if np.mean(lat_all) >= 0.0 else -1.0
        out = []
        for t in tracks:
            r = 90.0 - sign * np.asarray(t.lat_deg, float)
            lon = np.asarray(t.lon_deg, float) * DEG
            out.append((r * np.sin(lon), -sign * r * np.cos(lon)))
        pole = "north" if sign > 0 else "south"
        return out, (f"x: from the {pole} pole towards lon 90 deg [deg]",
                     f"y: from the {pole} pole [deg]"), 1.0
    lon0 = float(np.asarray(tracks[0].lon_deg, float)[0])
    out = []
    for t in tracks:
        lon = np.asarray(t.lon_deg, float)
        # unwrap about the first track's start: no jump at the antimeridian
        lon = lon0 + np.degrees(np.unwrap(np.radians(lon - lon0)))
        out.append((lon, np.asarray(t.lat_deg, float)))
    aspect = 1.0 / max(np.cos(np.mean(lat_all) * DEG), 1e-3)
    return out, ("longitude [deg]", "latitude [deg]"), float(aspect)


def track_figure(tracks: Sequence[Track], errors: Sequence[Series], title: str,
                 path: str | Path,
                 quantities: Sequence[str] = ("lat_m", "lon_m", "radial_m")) -> Path:
    """The track (every :class:`Track`, start and end marked) beside stacked panels of
    the errors ``quantities``; written as PNG."""
    fig = Figure(figsize=(13.0, 2.8 * len(quantities) + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(len(quantities), 2, width_ratios=(1.0, 1.2))
    ax_t = fig.add_subplot(grid[:, 0])
    coords, (xlabel, ylabel), aspect = track_coordinates(tracks)
    for tr, (x, y) in zip(tracks, coords):
        line, = ax_t.plot(x, y, label=tr.label, **({"lw": 1.2} | tr.style))
        if len(x):
            ax_t.plot(x[:1], y[:1], marker="o", ls="none", color=line.get_color(), ms=6)
            ax_t.plot(x[-1:], y[-1:], marker="s", ls="none", color=line.get_color(), ms=6)
    if xlabel.startswith("x: from"):           # the polar view: mark the pole
        ax_t.plot([0.0], [0.0], marker="+", ls="none", color="k", ms=12, label="pole")
    ax_t.set_aspect(aspect, adjustable="datalim")
    ax_t.ticklabel_format(useOffset=False)
    ax_t.set_xlabel(xlabel)
    ax_t.set_ylabel(ylabel)
    ax_t.grid(True, alpha=0.3)
    ax_t.legend(loc="best", fontsize=8, title="o start, [] end", title_fontsize=8)
    ax_t.set_title(f"track: {title}")
    t_end = max((float(s.t_s[-1]) for s in errors if len(s.t_s)), default=1.0)
    div, tlabel = time_axis(t_end)
    axes = [fig.add_subplot(grid[0, 1])]
    axes += [fig.add_subplot(grid[i, 1], sharex=axes[0]) for i in range(1, len(quantities))]
    for ax, q in zip(axes, quantities):
        plot_series(ax, errors, q, div)
    axes[0].set_title("errors (INS - truth)")
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel(tlabel)
    return save_figure(fig, path)


__all__ = ["Series", "Track", "POLAR_VIEW_LAT_DEG", "track_coordinates", "track_figure",
           "QUANTITIES", "time_axis", "new_figure", "save_figure", "plot_series",
           "error_figure", "comparison_figure"]
