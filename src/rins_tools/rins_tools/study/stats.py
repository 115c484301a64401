"""Statistics over the runs of a study: the contract's ``montecarlo`` summary (ROS-free).

Per checkpoint, over the successful runs of a grid point (in run order, so the numbers
never depend on the order in which runs finished):

* ``radial_error_m``: the 50th and 95th percentiles (numpy's default, linear
  interpolation between order statistics) and the maximum of the radial error;
* ``north_error_sigma_m``, ``east_error_sigma_m``: the sample standard deviation
  (``ddof=1``, about the sample mean: the deterministic part of the error is common to
  every run) of the north and east errors; null with fewer than two runs;
* ``covariance_sigma_north_m``, ``covariance_sigma_east_m``: the INS's own 1-sigma from
  its covariance tracker at the same times, for comparison.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .definition import Point, StudyDefinition, checkpoints_s, jsonable
from .task import RunResult

#: Failed runs listed with their reason in a summary (the count is always complete).
MAX_LISTED_FAILURES = 20


def _num(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _nums(a: NDArray | Sequence[float] | None, n: int) -> list[float | None]:
    if a is None:
        return [None] * n
    return [_num(x) for x in a]


def at_times(t_s: NDArray, values: NDArray, want_s: Sequence[float]) -> NDArray:
    """``values`` at the sample times ``want_s`` (each among ``t_s``, to rounding)."""
    t = np.asarray(t_s, dtype=float)
    idx = np.abs(t[None, :] - np.asarray(want_s, dtype=float)[:, None]).argmin(axis=1)
    return np.asarray(values)[idx]


def checkpoint_matrix(results: Sequence[RunResult], column: str, want_s: Sequence[float]
                      ) -> NDArray:
    """``(runs, checkpoints)`` array of a series column over successful runs."""
    if not results:
        return np.zeros((0, len(want_s)))
    return np.stack([at_times(r.series["t_s"], r.series[column], want_s) for r in results])


def checkpoint_statistics(north_m: NDArray, east_m: NDArray, radial_m: NDArray
                          ) -> dict[str, Any]:
    """Statistics over runs (axis 0) at each checkpoint (axis 1).

    Parameters
    ----------
    north_m, east_m, radial_m : (R, C) ndarray
        North, east and radial errors of R runs at C checkpoints [m].

    Returns
    -------
    dict
        ``radial_error_m`` {p50, p95, max}, ``north_error_sigma_m``,
        ``east_error_sigma_m`` (lists of C; null where undefined).
    """
    r, c = radial_m.shape
    if r == 0:
        none = [None] * c
        return {"radial_error_m": {"p50": none, "p95": none, "max": none},
                "north_error_sigma_m": none, "east_error_sigma_m": none}
    sig_n = np.std(north_m, axis=0, ddof=1) if r > 1 else None
    sig_e = np.std(east_m, axis=0, ddof=1) if r > 1 else None
    return {"radial_error_m": {"p50": _nums(np.percentile(radial_m, 50, axis=0), c),
                               "p95": _nums(np.percentile(radial_m, 95, axis=0), c),
                               "max": _nums(np.max(radial_m, axis=0), c)},
            "north_error_sigma_m": _nums(sig_n, c), "east_error_sigma_m": _nums(sig_e, c)}


def failure_list(failures: Sequence[RunResult]) -> list[dict[str, Any]]:
    """The first :data:`MAX_LISTED_FAILURES` failed runs with their reason."""
    return [{"point": f.point, "run": f.run, "seed": f.seed, "reason": f.error}
            for f in sorted(failures, key=lambda f: (f.point, f.run))[:MAX_LISTED_FAILURES]]


def point_summary(definition: StudyDefinition, point: Point, ok: Sequence[RunResult],
                  failed: Sequence[RunResult], covariance: Mapping[str, Any] | None,
                  engine: Mapping[str, Any], wall_s: float) -> dict[str, Any]:
    """The ``montecarlo`` summary of one grid point (CONTRACT.md, Additions)."""
    ok = sorted(ok, key=lambda r: r.run)
    duration_s = point.duration_s if point.duration_s is not None else definition.duration_s
    cps = checkpoints_s(duration_s)
    stats = checkpoint_statistics(*(checkpoint_matrix(ok, k, cps) for k in
                                    ("north_error_m", "east_error_m", "radial_error_m")))
    cov_n = cov_e = None
    if covariance is not None and covariance.get("ok"):
        cov_n = at_times(covariance["t_s"], covariance["sigma_north_m"], cps)
        cov_e = at_times(covariance["t_s"], covariance["sigma_east_m"], cps)
    run_walls = [r.wall_s for r in ok]
    run_cpus = [r.cpu_s for r in ok]
    out: dict[str, Any] = {
        "scenario": definition.scenario_name, "mode": "montecarlo",
        "runs": definition.runs, "runs_failed": len(failed),
        "duration_s": float(duration_s), "seed": definition.seed, "checkpoints_s": cps,
        **stats,
        "covariance_sigma_north_m": _nums(cov_n, len(cps)),
        "covariance_sigma_east_m": _nums(cov_e, len(cps)),
        "engine": dict(engine), "wall_s": _num(wall_s),
        "imu_rate_hz": None if point.scenario is None else point.scenario.imu.rate_hz,
        "runs_ok": len(ok),
        "run_wall_s": {"mean": _num(np.mean(run_walls)) if run_walls else None,
                       "max": _num(np.max(run_walls)) if run_walls else None},
        "run_cpu_s": {"mean": _num(np.mean(run_cpus)) if run_cpus else None,
                      "max": _num(np.max(run_cpus)) if run_cpus else None},
        "failures": failure_list(failed)}
    if covariance is not None and not covariance.get("ok"):
        out["covariance_error"] = covariance.get("error")
    return out


def sweep_summary(definition: StudyDefinition, points: Sequence[dict[str, Any]],
                  engine: Mapping[str, Any], wall_s: float) -> dict[str, Any]:
    """The ``sweep`` summary: the study, then ``points`` (each a point summary with its
    ``set`` values first)."""
    return {"scenario": definition.scenario_name, "mode": "sweep", "runs": definition.runs,
            "runs_failed": sum(p["runs_failed"] for p in points),
            "duration_s": definition.duration_s, "seed": definition.seed,
            "vary": {v.key: [jsonable(x) for x in v.values] for v in definition.varies},
            "points": list(points), "engine": dict(engine), "wall_s": _num(wall_s)}


def format_time(t_s: float) -> str:
    """``600`` -> ``600 s``; ``86400`` -> ``24 h``; ``1209600`` -> ``14 d``."""
    if t_s < 3600:
        return f"{t_s:g} s"
    if t_s < 4 * 86400:
        return f"{t_s / 3600:g} h"
    return f"{t_s / 86400:g} d"


def format_point(s: Mapping[str, Any]) -> str:
    """A few human lines of a point summary (what the commands print)."""
    def f(x: Any) -> str:
        return "n/a" if x is None else f"{x:.3f}"

    lines = [f"  runs {s['runs_ok']} ok, {s['runs_failed']} failed; seed {s['seed']}"]
    lines.append("  checkpoint      radial p50      p95      max   sigma N/E (runs)"
                 "    sigma N/E (covariance) [m]")
    for i, t in enumerate(s["checkpoints_s"]):
        rad = s["radial_error_m"]
        lines.append(f"  {format_time(t):>10}  {f(rad['p50'][i]):>12} {f(rad['p95'][i]):>8} "
                     f"{f(rad['max'][i]):>8}   {f(s['north_error_sigma_m'][i])}/"
                     f"{f(s['east_error_sigma_m'][i])}    {f(s['covariance_sigma_north_m'][i])}/"
                     f"{f(s['covariance_sigma_east_m'][i])}")
    return "\n".join(lines)


__all__ = ["MAX_LISTED_FAILURES", "checkpoint_statistics", "checkpoint_matrix", "at_times",
           "point_summary", "sweep_summary", "failure_list", "format_point"]
