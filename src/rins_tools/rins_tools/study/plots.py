"""Plots of a study (matplotlib, Agg, no pyplot state; helpers of :mod:`rins_tools.plots`).

* :func:`bands_figure`: radial error percentile bands (p50, p95, p99 over runs) against
  time, with the INS's own radial 1-sigma and 2-sigma from its covariance overlaid. The
  radial sigma is the DRMS ``sqrt(sigma_E^2 + sigma_N^2)``; for a Gaussian horizontal
  error, ``r <= DRMS`` holds with 63-68 % and ``r <= 2 DRMS`` with 95-98 % probability.
* :func:`histogram_figure`: the final radial error over runs.
* :func:`sweep_figures`: a metric (final radial p50 and p95) against each varied key,
  one line per combination of the other varied keys.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.ticker import MaxNLocator
from numpy.typing import NDArray

from ..plots import new_figure, save_figure, time_axis

#: Percentile bands of :func:`bands_figure`: (percentile, colour).
BANDS: tuple[tuple[float, str], ...] = ((50.0, "#1f77b4"), (95.0, "#ff7f0e"), (99.0, "#d62728"))


def bands_figure(t_s: NDArray, radial_m: NDArray, drms_m: NDArray | None, title: str,
                 path: str | Path) -> Path:
    """Radial error percentiles over runs against time, covariance overlaid.

    Parameters
    ----------
    t_s : (T,) ndarray
        Sample times [s].
    radial_m : (R, T) ndarray
        Radial error of R runs [m].
    drms_m : (T,) ndarray or None
        The INS's radial 1-sigma (DRMS) at ``t_s`` [m].
    """
    div, xlabel = time_axis(float(t_s[-1]) if len(t_s) else 1.0)
    fig, (ax,) = new_figure(1, row_height_in=4.5)
    x = np.asarray(t_s) / div
    lower = np.zeros(len(t_s))
    for pct, color in BANDS:
        upper = np.percentile(radial_m, pct, axis=0)
        ax.fill_between(x, lower, upper, color=color, alpha=0.18, lw=0)
        ax.plot(x, upper, color=color, lw=1.2, label=f"p{pct:g} over runs")
        lower = upper
    if drms_m is not None:
        ax.plot(x, drms_m, color="k", ls="--", lw=1.0, label="INS covariance 1-sigma (DRMS)")
        ax.plot(x, 2 * drms_m, color="k", ls=":", lw=1.2, label="INS covariance 2-sigma (2DRMS)")
    ax.set_title(f"{title}: {radial_m.shape[0]} runs")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("radial error [m]")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    return save_figure(fig, path)


def histogram_figure(final_radial_m: NDArray, title: str, path: str | Path) -> Path:
    """Histogram of the final radial error over runs, with its p50 and p95 marked."""
    fig, (ax,) = new_figure(1, row_height_in=4.0)
    v = np.asarray(final_radial_m, dtype=float)
    ax.hist(v, bins=max(5, min(50, int(np.sqrt(len(v))) * 2)), color="#1f77b4", alpha=0.8)
    for pct, ls in ((50.0, "--"), (95.0, ":")):
        q = float(np.percentile(v, pct))
        ax.axvline(q, color="k", ls=ls, lw=1.0, label=f"p{pct:g} = {q:.4g} m")
    ax.set_title(f"{title}: final radial error, {len(v)} runs")
    ax.set_xlabel("final radial error [m]")
    ax.set_ylabel("runs")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    return save_figure(fig, path)


def _axis_values(values: Sequence[Any]) -> tuple[NDArray, list[str] | None]:
    """Numeric x positions, or category positions with their labels."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return np.asarray(values, dtype=float), None
    return np.arange(len(values), dtype=float), [str(v) for v in values]


def sweep_figures(varies: Sequence[tuple[str, Sequence[Any]]],
                  points: Sequence[Mapping[str, Any]], title: str, out_dir: str | Path
                  ) -> list[Path]:
    """``sweep-<key>.png`` for each varied key: the final radial error p50 and p95 of
    each grid point against that key's values."""
    paths = []
    for key, values in varies:
        x, labels = _axis_values(list(values))
        others = [k for k, _ in varies if k != key]
        groups: dict[str, list[tuple[float, Mapping[str, Any]]]] = {}
        for p in points:
            idx = [i for i, v in enumerate(values) if v == p["set"][key]][0]
            tag = ", ".join(f"{k}={p['set'][k]}" for k in others)
            groups.setdefault(tag, []).append((x[idx], p))
        fig, (ax,) = new_figure(1, row_height_in=4.0)
        for tag, members in groups.items():
            xs = [m[0] for m in members]
            for pct, ls in (("p50", "-o"), ("p95", "--s")):
                ys = [m[1]["radial_error_m"][pct][-1] for m in members]
                ys = [np.nan if y is None else y for y in ys]
                ax.plot(xs, ys, ls, ms=4, label=f"{pct} {tag}".strip())
        if labels is not None:
            ax.set_xticks(x, labels)
        ax.set_xlabel(key)
        ax.set_ylabel("final radial error [m]")
        ax.set_title(f"{title}: final radial error against {key}")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=7)
        paths.append(save_figure(fig, Path(out_dir) / f"sweep-{key}.png"))
    return paths


__all__ = ["BANDS", "bands_figure", "histogram_figure", "sweep_figures"]
