"""Reports of rins bags: the summary and PNG plots (``./rins report``; also after a run).

Works on any rins bag: one recorded by ``./rins run`` or ``./rins replay``, or the batch
engine's outputs bag (no IMU topic: the plots of what exists are drawn). The summary
needs only ``/rins/ins/error``; a bag without it is an error naming what is missing.

Plots (``<out>/``):

* ``position_error.png``: latitude and longitude error in m and in arcsec;
* ``radial_error.png``: horizontal radial error in nmi;
* ``track.png`` (vehicle scenarios: ``vehicle.motion`` not ``static``, or, without a
  scenario, a truth that moves): the track of ``/rins/truth/fix`` and ``/rins/ins/fix``
  on a latitude/longitude plot (about the pole for a polar track) beside the latitude,
  longitude and radial errors -- needs both fix topics;
* ``gimbal.png``: outer and inner gimbal angles [deg] with the step timeline
  (step number; turns shaded) -- needs ``/rins/gimbal/state``;
* ``imu_rates.png``: the raw IMU angular rates [deg/s] and specific force [m/s^2] of
  ``/rins/imu/data_raw`` -- needs that topic.

Long bags stay cheap: at most :data:`MAX_POINTS` messages per topic are decoded.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rins_common import topics as T
from rins_common.units import DEG, NS

from . import bag as B
from .summary import ErrorSeries, alignment_block, alignment_report_of_msg, summarize

#: Messages per topic decoded for the IMU and gimbal plots.
MAX_POINTS = 20000


def scenario_of(bag: B.Bag) -> tuple[str, dict[str, Any]]:
    """(name, values) of the scenario stored on /rins/scenario (empty when absent)."""
    text = bag.scenario_yaml()
    if not text:
        return bag.custom_data.get("rins.scenario", bag.path.name), {}
    try:
        data = yaml.safe_load(text) or {}
    except yaml.YAMLError:
        data = {}
    if not isinstance(data, dict):
        data = {}
    name = str(data.get("name") or bag.custom_data.get("rins.scenario") or bag.path.name)
    return name, data


def load_errors(bag: B.Bag) -> tuple[ErrorSeries, dict[str, np.ndarray]]:
    """NavError records of the bag: the summary columns and the plot columns
    (``t_s``, ``lat_m``, ``lon_m``, ``lat_arcsec``, ``lon_arcsec``, ``radial_m``)."""
    bag.require(T.INS_ERROR, what="the INS errors the summary is made of")
    msgs = [m for _t, _ns, m in bag.messages([T.INS_ERROR])]
    errors = ErrorSeries.from_records(msgs)
    cols = {
        "t_s": errors.t_ns / NS,
        "lat_m": errors.lat_error_m, "lon_m": errors.lon_error_m,
        "lat_arcsec": np.array([m.lat_error_arcsec for m in msgs], dtype=float),
        "lon_arcsec": np.array([m.lon_error_arcsec for m in msgs], dtype=float),
        "radial_m": errors.radial_error_m,
    }
    return errors, cols


def _alignment_of(bag: B.Bag) -> dict[str, Any]:
    """``{"alignment": ...}`` from the bag's ``/rins/ins/alignment`` (its last), or {}."""
    if not bag.count(T.INS_ALIGNMENT):
        return {}
    *_, (_t, _ns, msg) = bag.messages([T.INS_ALIGNMENT])
    return {"alignment": alignment_block(alignment_report_of_msg(msg))}


def bag_summary(bag_path: str | Path) -> dict[str, Any]:
    """The contract's summary of a bag (mode ``report``)."""
    with B.Bag(bag_path) as bag:
        errors, _cols = load_errors(bag)
        name, values = scenario_of(bag)
        rate = (values.get("imu") or {}).get("rate_hz") if values else None
        if rate is None and bag.count(T.IMU_RAW) > 1:
            stamps = [t for _tp, t, _d in bag.messages([T.IMU_RAW], raw=True)]
            rate = NS / float(np.median(np.diff(stamps)))
        fix = bag.count(T.INS_FIX) or len(errors)
        consumed = int(errors.imu_samples[-1]) if len(errors) else 0
        missing = int(errors.gimbal_missing[-1]) if len(errors) else 0
        n_imu = bag.count(T.IMU_RAW)
        # samples on the IMU topic that the INS did not count as consumed (only when the
        # bag has the IMU topic: the batch bag has none, and no transport to lose them)
        lost = max(0, n_imu - consumed) if n_imu else 0
        wall = bag.custom_data.get("rins.wall_s")
        end_ns = max(bag.end_ns, int(errors.t_ns[-1]) if len(errors) else 0)
        duration = values.get("duration_s") if values else None
        covered = end_ns / NS
        return summarize(
            errors, scenario=name, mode="report",
            duration_s=covered if covered > 0 else float(duration or 0.0),
            imu_rate_hz=float(rate) if rate else None,
            wall_s=float(wall) if wall else None, lost_samples=lost,
            samples={"imu": consumed, "gimbal": max(0, consumed - missing), "fix": fix},
            extra={"bag": str(bag.path), **_alignment_of(bag)})


def write_report(bag_path: str | Path, out_dir: str | Path) -> list[Path]:
    """Write the report plots of a bag into ``out_dir``; return the files written."""
    from . import plots

    out = Path(out_dir)
    files: list[Path] = []
    with B.Bag(bag_path) as bag:
        errors, cols = load_errors(bag)
        name, _values = scenario_of(bag)
        title = f"{name} ({bag.path.name})"
        series = plots.Series(label="INS - truth", t_s=cols["t_s"], north_m=cols["lat_m"],
                              east_m=cols["lon_m"], lat_arcsec=cols["lat_arcsec"],
                              lon_arcsec=cols["lon_arcsec"])
        files.append(plots.error_figure([series], ("lat_m", "lon_m", "lat_arcsec",
                                                   "lon_arcsec"),
                                        f"position error: {title}", out / "position_error.png"))
        files.append(plots.error_figure([series], ("radial_nmi",), f"radial error: {title}",
                                        out / "radial_error.png"))
        if _is_vehicle_run(bag, _values):
            files.append(_track_figure(bag, series, title, out / "track.png"))
        if bag.count(T.GIMBAL_STATE):
            files.append(_gimbal_figure(bag, title, out / "gimbal.png"))
        if bag.count(T.IMU_RAW):
            files.append(_imu_figure(bag, title, out / "imu_rates.png"))
    return files


def _fixes_deg(bag: B.Bag, topic: str) -> np.ndarray:
    """(latitude, longitude) [deg] of at most :data:`MAX_POINTS` fixes of ``topic``, (N, 2)."""
    rows = [(m.latitude, m.longitude) for _t, m in bag.sampled(topic, MAX_POINTS)]
    return np.array(rows, dtype=float).reshape(-1, 2)


def _is_vehicle_run(bag: B.Bag, values: dict[str, Any]) -> bool:
    """Whether the bag is of a vehicle scenario with both fix topics (the track plot)."""
    if not (bag.count(T.TRUTH_FIX) and bag.count(T.INS_FIX)):
        return False
    vehicle = values.get("vehicle") if values else None
    if isinstance(vehicle, dict) and "motion" in vehicle:
        return vehicle["motion"] != "static"
    truth = _fixes_deg(bag, T.TRUTH_FIX)       # no scenario stored: does the truth move?
    return bool(np.any(np.ptp(truth, axis=0) > 1e-5))


def _track_figure(bag: B.Bag, errors: Any, title: str, path: Path) -> Path:
    from . import plots

    truth, ins = _fixes_deg(bag, T.TRUTH_FIX), _fixes_deg(bag, T.INS_FIX)
    tracks = [plots.Track("truth", truth[:, 0], truth[:, 1], {"color": "k", "lw": 2.0}),
              plots.Track("INS", ins[:, 0], ins[:, 1], {"color": "tab:red", "lw": 1.0,
                                                        "ls": "--"})]
    return plots.track_figure(tracks, [errors], title, path)


def _gimbal_figure(bag: B.Bag, title: str, path: Path) -> Path:
    from . import plots

    rows = [(t, m.outer_angle_rad, m.inner_angle_rad, m.step, m.phase)
            for t, m in bag.sampled(T.GIMBAL_STATE, MAX_POINTS)]
    a = np.array(rows, dtype=float)
    t_s = a[:, 0] / NS
    div, xlabel = plots.time_axis(float(t_s[-1]) if len(t_s) else 1.0)
    fig, (ax1, ax2) = plots.new_figure(2)
    ax1.plot(t_s / div, a[:, 1] / DEG, lw=1.0, label="outer (roll axis, base_link x)")
    ax1.plot(t_s / div, a[:, 2] / DEG, lw=1.0, label="inner (yaw axis, rins_imu z)")
    ax1.set_ylabel("gimbal angle [deg]")
    ax1.grid(True, alpha=0.3)
    ax1.legend(loc="best", fontsize=8)
    ax1.set_title(f"gimbal: {title}")
    ax2.step(t_s / div, a[:, 3], where="post", lw=1.0, color="k")
    turning = a[:, 4] > 0.5
    if turning.any():
        top = max(1.0, float(np.max(a[:, 3])))
        ax2.fill_between(t_s / div, 0, top, where=turning, step="post", alpha=0.25,
                         color="tab:orange", label="turning")
        ax2.legend(loc="best", fontsize=8)
    ax2.set_ylabel("step")
    ax2.set_xlabel(xlabel)
    ax2.grid(True, alpha=0.3)
    return plots.save_figure(fig, path)


def _imu_figure(bag: B.Bag, title: str, path: Path) -> Path:
    from . import plots

    rows = [(t, m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z,
             m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z)
            for t, m in bag.sampled(T.IMU_RAW, MAX_POINTS)]
    a = np.array(rows, dtype=float)
    t_s = a[:, 0] / NS
    div, xlabel = plots.time_axis(float(t_s[-1]) if len(t_s) else 1.0)
    fig, (ax1, ax2) = plots.new_figure(2)
    for i, axis in enumerate("xyz"):
        ax1.plot(t_s / div, a[:, 1 + i] / DEG, lw=0.8, label=f"omega_{axis}")
        ax2.plot(t_s / div, a[:, 4 + i], lw=0.8, label=f"f_{axis}")
    ax1.set_ylabel("angular rate [deg/s]")
    ax2.set_ylabel("specific force [m/s^2]")
    ax1.set_title(f"raw IMU ({T.FRAME_IMU} axes): {title}")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    ax2.set_xlabel(xlabel)
    return plots.save_figure(fig, path)


def report(bag_path: str | Path, out_dir: str | Path | None = None
           ) -> tuple[dict[str, Any], list[Path], float]:
    """Summary and plots of a bag: ``(summary, files, wall_s)``. ``out_dir`` defaults to
    ``<bag>/report``."""
    t0 = time.monotonic()
    p = Path(bag_path)
    summary = bag_summary(p)
    out = Path(out_dir) if out_dir is not None else p / "report"
    files = write_report(p, out)
    return summary, files, time.monotonic() - t0


__all__ = ["MAX_POINTS", "scenario_of", "load_errors", "bag_summary", "write_report", "report"]
