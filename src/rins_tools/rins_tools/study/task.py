"""The tasks of a study, as they run on a Dask worker (ROS-free, no Dask import).

:func:`run_task` is one run: the point's resolved scenario with the run's ``imu.seed``,
:func:`rins_tools.batch.simulate` (the batch engine's code, nothing else), the per-run
summary row and the error series at the study's sample times. A run that raises is a
*result* (``ok=False`` with the reason), not a task error, so Dask's retries are spent
only on lost workers, never on a run that would fail again.

:func:`covariance_task` is the INS's own covariance at the same times, once per grid
point: the covariance tracker depends on the scenario's 1-sigma values and noise
densities, not on the seed, so every run of a point shares it.

Every task first calls :func:`tune_allocator`: a Dask nanny starts its worker with
``MALLOC_TRIM_THRESHOLD_=65536``, which also freezes glibc's mmap threshold at 128 KiB,
so each of the batch engine's chunk-sized temporaries (a few MB) is mmap'ed, page-faulted
and unmapped again: measured, navgrade 24 h at 100 Hz costs 7.8 s of CPU that way
against 5.3 s in a plain process. Restoring the thresholds glibc's own dynamic rule would
reach (32 MiB mmap, 64 MiB trim) gives the plain process's speed back.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import socket
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rins_common.errors import UserError
from rins_common.units import NMI, NS

from .definition import RunSpec

#: Per-run summary columns (besides point, run, seed, ok, error, wall_s, worker).
ROW_METRICS: tuple[str, ...] = (
    "lat_error_final_m", "lat_error_peak_abs_m", "lon_error_final_m", "lon_error_peak_abs_m",
    "radial_error_final_m", "radial_error_peak_m", "radial_error_final_nmi")

#: Per-run series columns (besides point, run, t_s).
SERIES_COLUMNS: tuple[str, ...] = ("north_error_m", "east_error_m", "radial_error_m")


@dataclass
class RunResult:
    """What one run returns to the client.

    Attributes
    ----------
    point, run, seed : int
        Grid point, run index, the run's ``imu.seed``.
    ok : bool
        False when the run raised; ``error`` then says why.
    metrics : dict
        :data:`ROW_METRICS` plus ``imu_samples`` and ``fix_samples`` (empty when failed).
    series : dict of ndarray
        ``t_s`` and :data:`SERIES_COLUMNS` at the study's sample times (empty when failed).
    wall_s, cpu_s : float
        Wall-clock and CPU seconds of the run on its worker (CPU of the worker process,
        so a run that waited for a core shows ``cpu_s < wall_s``).
    worker : str
        Host name and process id of the worker (information only).
    """

    point: int
    run: int
    seed: int
    ok: bool
    error: str = ""
    metrics: dict[str, float] = field(default_factory=dict)
    series: dict[str, NDArray] = field(default_factory=dict)
    wall_s: float = 0.0
    worker: str = ""
    cpu_s: float = 0.0


#: glibc ``mallopt`` parameters and the values :func:`tune_allocator` sets [bytes].
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
TRIM_THRESHOLD_BYTES = 64 << 20
MMAP_THRESHOLD_BYTES = 32 << 20


def tune_allocator() -> bool:
    """Set glibc's mmap and trim thresholds of this process to the values of its dynamic
    rule's ceiling (see the module docstring); False where there is no glibc."""
    try:
        mallopt = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").mallopt
    except (OSError, AttributeError):
        return False
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
                and mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))


def worker_name() -> str:
    import os
    return f"{socket.gethostname()}:{os.getpid()}"


def scenario_for_run(spec: RunSpec):
    """The run's scenario: the point's resolved keys with ``imu.seed`` = the run's seed."""
    from ..scenario import from_dict
    values = {k: (dict(v) if isinstance(v, dict) else v) for k, v in spec.values.items()}
    values["imu"] = {**values["imu"], "seed": int(spec.seed)}
    return from_dict(spec.name, values)


def sample_at(t_ns: NDArray, values: NDArray, at_ns: NDArray) -> NDArray:
    """``values`` at the last stamp ``<= at_ns`` (NaN before the first stamp).

    Parameters
    ----------
    t_ns : (M,) int64 ndarray
        Increasing output stamps [ns].
    values : (M,) ndarray
    at_ns : (K,) int64 ndarray
        Sample times [ns].
    """
    idx = np.searchsorted(t_ns, at_ns, side="right") - 1
    out = np.full(len(at_ns), np.nan)
    ok = idx >= 0
    out[ok] = values[idx[ok]]
    return out


def summary_metrics(result) -> dict[str, float]:
    """The per-run row of a :class:`rins_tools.batch.BatchResult` (the batch summary's
    finals and peaks, flattened)."""
    from .. import summary as _summary

    sc = result.scenario
    e = result.errors
    zeros = np.zeros(len(e.t_ns), dtype=np.int64)
    series = _summary.ErrorSeries(t_ns=e.t_ns, lat_error_m=e.lat_error_m, lon_error_m=e.lon_error_m,
                                  radial_error_m=e.radial_error_m, status=zeros,
                                  imu_samples=e.imu_samples.astype(np.int64), gimbal_missing=zeros)
    s = _summary.summarize(series, scenario=sc.name, mode="batch",
                           duration_s=sc.duration_s, imu_rate_hz=sc.imu.rate_hz,
                           wall_s=result.wall_s, lost_samples=0)
    final_m = s["radial_error_m"]["final"]
    return {"lat_error_final_m": s["lat_error_m"]["final"],
            "lat_error_peak_abs_m": s["lat_error_m"]["peak_abs"],
            "lon_error_final_m": s["lon_error_m"]["final"],
            "lon_error_peak_abs_m": s["lon_error_m"]["peak_abs"],
            "radial_error_final_m": final_m,
            "radial_error_peak_m": s["radial_error_m"]["peak"],
            "radial_error_final_nmi": None if final_m is None else final_m / NMI,
            "imu_samples": int(result.imu_samples), "fix_samples": int(len(result.t_ns))}


def run_task(spec: RunSpec) -> RunResult:
    """One run of a study (the unit of work of the cluster)."""
    from ..batch import simulate

    tune_allocator()
    wall0, cpu0 = time.perf_counter(), time.process_time()
    try:
        result = simulate(scenario_for_run(spec))
        at_ns = np.asarray(spec.series_t_ns, dtype=np.int64)
        err = result.errors
        series = {"t_s": at_ns / NS,
                  "north_error_m": sample_at(err.t_ns, err.lat_error_m, at_ns),
                  "east_error_m": sample_at(err.t_ns, err.lon_error_m, at_ns),
                  "radial_error_m": sample_at(err.t_ns, err.radial_error_m, at_ns)}
        metrics = summary_metrics(result)
    except UserError as exc:
        return RunResult(spec.point, spec.run, spec.seed, False, str(exc),
                         wall_s=time.perf_counter() - wall0, worker=worker_name(),
                         cpu_s=time.process_time() - cpu0)
    except Exception as exc:  # the boundary of one run: a failure is its result
        return RunResult(spec.point, spec.run, spec.seed, False, f"{type(exc).__name__}: {exc}",
                         wall_s=time.perf_counter() - wall0, worker=worker_name(),
                         cpu_s=time.process_time() - cpu0)
    return RunResult(spec.point, spec.run, spec.seed, True, "", metrics, series,
                     time.perf_counter() - wall0, worker_name(), time.process_time() - cpu0)


def covariance_task(point: int, name: str, values: dict[str, Any],
                    t_ns: tuple[int, ...]) -> dict[str, Any]:
    """The INS's own position covariance at ``t_ns`` for one grid point.

    Returns
    -------
    dict
        ``point``, ``ok``, ``error`` and, when ok, ``t_s`` and the ENU 1-sigmas
        ``sigma_east_m``, ``sigma_north_m`` and the covariance ``cov_en_m2`` (arrays).
    """
    from ..scenario import from_dict
    tune_allocator()
    try:
        # what the INS publishes (the moving-base dynamics on a ship, a self-alignment's seed)
        from ..alignment_seed import scenario_tracker
        tracker = scenario_tracker(from_dict(name, values))
        at = np.asarray(t_ns, dtype=np.int64)
        cov = tracker.position_covariances_enu(at)
    except Exception as exc:  # a missing covariance leaves the runs valid
        return {"point": point, "ok": False, "error": f"{type(exc).__name__}: {exc}"}
    return {"point": point, "ok": True, "error": "", "t_s": at / NS,
            "sigma_east_m": np.sqrt(np.maximum(cov[:, 0, 0], 0.0)),
            "sigma_north_m": np.sqrt(np.maximum(cov[:, 1, 1], 0.0)),
            "cov_en_m2": cov[:, 0, 1].copy()}


def probe_task() -> str:
    """What a worker runs first: proves it can import the study code; returns its name."""
    tune_allocator()
    return worker_name()


__all__ = ["ROW_METRICS", "SERIES_COLUMNS", "RunResult", "run_task", "covariance_task",
           "scenario_for_run", "sample_at", "summary_metrics",
           "probe_task", "tune_allocator"]
