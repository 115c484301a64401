"""The summary of a run: the contract's summary JSON from NavError records (ROS-free).

One implementation for ``./rins run``, ``replay``, ``report`` and ``batch``: each gets
its NavError records its own way (live subscription, bag, batch arrays) and calls
:func:`summarize`.

Fields (CONTRACT.md, "Summary JSON")::

    scenario, mode, duration_s, imu_rate_hz,
    samples {imu, gimbal, fix}     what the INS consumed (imu, gimbal) and produced (fix)
    lost_samples                   IMU samples produced but not consumed by the INS
    lat_error_m  {final, peak_abs} latitude error  dlat * (M + h) [m]
    lon_error_m  {final, peak_abs} longitude error dlon * (N + h) cos(lat) [m]
    radial_error_m   {final, peak} horizontal radial error [m]
    radial_error_nmi {final, peak} the same in nautical miles
    wall_s, speed_x                wall-clock seconds; simulated seconds per wall second
    alignment {duration_s, heading_error_arcmin, roll_error_arcsec, pitch_error_arcsec,
               heading_sigma_arcmin}   only with ins.alignment: gyrocompass

``final`` is the value of the last valid record, ``peak``/``peak_abs`` the largest
(absolute) value over all valid records; a record is valid when its status does not
carry STATUS_NO_TRUTH and its values are finite. Extra keys (``complete``, ``bag``) say
whether the run covered the whole duration and where its bag is.
"""
from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rins_common.units import ARCMIN, ARCSEC, NMI, NS

#: One arc minute [rad].

#: The keys every summary has (CONTRACT.md), in order.
CONTRACT_KEYS: tuple[str, ...] = (
    "scenario", "mode", "duration_s", "imu_rate_hz", "samples", "lost_samples",
    "lat_error_m", "lon_error_m", "radial_error_m", "radial_error_nmi", "wall_s", "speed_x")

#: Modes of the contract.
MODES: tuple[str, ...] = ("run", "batch", "replay", "report")

#: NavError.STATUS_NO_TRUTH: the record's errors are not valid.
STATUS_NO_TRUTH = 64


@dataclass(frozen=True, slots=True)
class NavErrorRow:
    """One NavError record: the fields the summary uses (a graph run collects these from
    its live ``/rins/ins/error`` subscription).

    Attributes
    ----------
    t_ns : int
        ``header.stamp``, simulated time [ns].
    lat_error_m, lon_error_m, radial_error_m : float
        Position errors INS - truth [m].
    status : int
        NavError status bit flags.
    imu_samples, gimbal_missing : int
        The INS's counters at this record.
    """

    t_ns: int
    lat_error_m: float
    lon_error_m: float
    radial_error_m: float
    status: int
    imu_samples: int
    gimbal_missing: int

    @classmethod
    def from_msg(cls, m: Any) -> NavErrorRow:
        """From a NavError message (rclpy or rosbags) or anything with its field names."""
        return cls(m.header.stamp.sec * NS + m.header.stamp.nanosec, m.lat_error_m,
                   m.lon_error_m, m.radial_error_m, m.status, m.imu_samples, m.gimbal_missing)

    def astuple(self) -> tuple[int, float, float, float, int, int, int]:
        """The fields in the order of :meth:`ErrorSeries.from_rows`."""
        return (self.t_ns, self.lat_error_m, self.lon_error_m, self.radial_error_m,
                self.status, self.imu_samples, self.gimbal_missing)


@dataclass(frozen=True)
class ErrorSeries:
    """NavError records as columns, shape (N,) each.

    Attributes
    ----------
    t_ns : int64
        Stamps, simulated time [ns].
    lat_error_m, lon_error_m, radial_error_m : float64
        Position errors INS - truth [m].
    status : uint16
        NavError status bit flags.
    imu_samples, gimbal_missing : int64
        Counters of the INS at each record (IMU samples consumed; IMU samples that found
        no gimbal state).
    """

    t_ns: NDArray
    lat_error_m: NDArray
    lon_error_m: NDArray
    radial_error_m: NDArray
    status: NDArray
    imu_samples: NDArray
    gimbal_missing: NDArray

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @classmethod
    def from_records(cls, records: Iterable[Any]) -> ErrorSeries:
        """Columns from NavError-like objects (rclpy or rosbags messages, or anything
        with the NavError field names and ``header.stamp``)."""
        return cls.from_nav_rows([NavErrorRow.from_msg(r) for r in records])

    @classmethod
    def from_nav_rows(cls, rows: Sequence[NavErrorRow]) -> ErrorSeries:
        """Columns from :class:`NavErrorRow` records."""
        return cls.from_rows([r.astuple() for r in rows])

    @classmethod
    def from_rows(cls, rows: list[tuple]) -> ErrorSeries:
        """Columns from ``(t_ns, lat_m, lon_m, radial_m, status, imu_samples,
        gimbal_missing)`` tuples."""
        if not rows:
            return cls.empty()
        cols = list(zip(*rows))
        return cls(t_ns=np.asarray(cols[0], dtype=np.int64),
                   lat_error_m=np.asarray(cols[1], dtype=np.float64),
                   lon_error_m=np.asarray(cols[2], dtype=np.float64),
                   radial_error_m=np.asarray(cols[3], dtype=np.float64),
                   status=np.asarray(cols[4], dtype=np.int64),
                   imu_samples=np.asarray(cols[5], dtype=np.int64),
                   gimbal_missing=np.asarray(cols[6], dtype=np.int64))

    @classmethod
    def empty(cls) -> ErrorSeries:
        z = np.zeros(0)
        zi = np.zeros(0, dtype=np.int64)
        return cls(zi, z, z, z, zi, zi, zi)

    def valid(self) -> NDArray:
        """Mask of records whose errors are valid (truth known, values finite)."""
        return (((self.status & STATUS_NO_TRUTH) == 0) & np.isfinite(self.lat_error_m)
                & np.isfinite(self.lon_error_m) & np.isfinite(self.radial_error_m))


def _num(x: float | None) -> float | None:
    """JSON-safe float: None for missing or non-finite."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _final_peak(values: NDArray, absolute: bool) -> dict[str, float | None]:
    if values.size == 0:
        return {"final": None, ("peak_abs" if absolute else "peak"): None}
    peak = float(np.max(np.abs(values))) if absolute else float(np.max(values))
    return {"final": _num(values[-1]), ("peak_abs" if absolute else "peak"): _num(peak)}


def summarize(errors: ErrorSeries, *, scenario: str, mode: str, duration_s: float,
              imu_rate_hz: float | None, wall_s: float | None, lost_samples: int,
              samples: Mapping[str, int] | None = None,
              extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The contract's summary of a run.

    Parameters
    ----------
    errors : ErrorSeries
        The INS's NavError records of the run, in time order.
    scenario, mode : str
        Scenario name; ``run``, ``batch``, ``replay`` or ``report``.
    duration_s : float
        Simulated seconds the run covered [s].
    imu_rate_hz : float or None
        IMU sample rate [Hz] (None when unknown, e.g. a bag without IMU data).
    wall_s : float or None
        Wall-clock seconds of the run (None when unknown, e.g. a bag without it).
    lost_samples : int
        IMU samples produced but not consumed by the INS (counted by the caller).
    samples : mapping, optional
        ``imu``/``gimbal``/``fix`` counts; missing entries are taken from the records
        (imu: the INS's last ``imu_samples``; gimbal: that minus ``gimbal_missing``;
        fix: the number of records).
    extra : mapping, optional
        Further keys appended after the contract's.
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    n = len(errors)
    last_imu = int(errors.imu_samples[-1]) if n else 0
    last_missing = int(errors.gimbal_missing[-1]) if n else 0
    counts = {"imu": last_imu, "gimbal": max(0, last_imu - last_missing), "fix": n}
    counts.update({k: int(v) for k, v in (samples or {}).items()})
    ok = errors.valid() if n else np.zeros(0, dtype=bool)
    lat = errors.lat_error_m[ok]
    lon = errors.lon_error_m[ok]
    rad = errors.radial_error_m[ok]
    rad_nmi = _final_peak(rad / NMI, absolute=False)
    speed = (float(duration_s) / wall_s) if wall_s and wall_s > 0 else None
    out: dict[str, Any] = {
        "scenario": scenario,
        "mode": mode,
        "duration_s": float(duration_s),
        "imu_rate_hz": _num(imu_rate_hz),
        "samples": {"imu": counts["imu"], "gimbal": counts["gimbal"], "fix": counts["fix"]},
        "lost_samples": int(lost_samples),
        "lat_error_m": _final_peak(lat, absolute=True),
        "lon_error_m": _final_peak(lon, absolute=True),
        "radial_error_m": _final_peak(rad, absolute=False),
        "radial_error_nmi": rad_nmi,
        "wall_s": _num(wall_s),
        "speed_x": _num(speed),
    }
    out.update(extra or {})
    return out


def alignment_block(report: Any) -> dict[str, float | None]:
    """The summary's ``alignment`` entry of a self-aligned run.

    Parameters
    ----------
    report : rins_ins.alignment.AlignmentReport
        The alignment against the truth at its end (:meth:`rins_ins.navigator.Navigator.
        alignment_report`; or :func:`alignment_report_of_msg` of a recorded
        ``/rins/ins/alignment``).

    Returns
    -------
    dict
        ``duration_s`` (the alignment's length [s]), ``heading_error_arcmin``,
        ``roll_error_arcsec``, ``pitch_error_arcsec`` (aligned vehicle attitude - truth at
        the end of the alignment) and ``heading_sigma_arcmin`` (the filter's 1-sigma).
    """
    return {"duration_s": float(report.duration_s),
            "heading_error_arcmin": _num(report.heading_error_rad / ARCMIN),
            "roll_error_arcsec": _num(report.roll_error_rad / ARCSEC),
            "pitch_error_arcsec": _num(report.pitch_error_rad / ARCSEC),
            "heading_sigma_arcmin": _num(float(report.sigma_psi_rad[2]) / ARCMIN)}


def alignment_report_of_msg(msg: Any) -> Any:
    """The :class:`rins_ins.alignment.AlignmentReport` a ``rins_msgs/Alignment`` message
    carries (rclpy or rosbags message)."""
    from rins_ins.alignment import AlignmentReport
    q = msg.orientation
    return AlignmentReport(
        t_ns=int(msg.header.stamp.sec) * NS + int(msg.header.stamp.nanosec),
        duration_s=float(msg.duration_s), rot_n_vehicle=np.array([q.x, q.y, q.z, q.w]),
        roll_error_rad=float(msg.roll_error_rad), pitch_error_rad=float(msg.pitch_error_rad),
        heading_error_rad=float(msg.heading_error_rad),
        sigma_psi_rad=np.asarray(msg.attitude_sigma_rad, dtype=float))


def format_summary(s: Mapping[str, Any]) -> str:
    """The summary as a few human lines (what the commands print)."""
    def f(x: Any, spec: str) -> str:
        return "n/a" if x is None else format(x, spec)

    smp = s["samples"]
    lines = [
        f"{s['mode']} {s['scenario']}: {f(s['duration_s'], '.1f')} s simulated at "
        f"{f(s['imu_rate_hz'], 'g')} Hz"
        + (f" in {f(s['wall_s'], '.1f')} s wall ({f(s['speed_x'], '.1f')}x)"
           if s.get("wall_s") is not None else "")
        + ("" if s.get("complete", True) else "  [INCOMPLETE]"),
        f"  samples: imu {smp['imu']}, gimbal {smp['gimbal']}, fix {smp['fix']}; "
        f"lost {s['lost_samples']}",
        f"  lat error    final {f(s['lat_error_m']['final'], '+.3f')} m, "
        f"peak |{f(s['lat_error_m']['peak_abs'], '.3f')}| m",
        f"  lon error    final {f(s['lon_error_m']['final'], '+.3f')} m, "
        f"peak |{f(s['lon_error_m']['peak_abs'], '.3f')}| m",
        f"  radial error final {f(s['radial_error_m']['final'], '.3f')} m "
        f"({f(s['radial_error_nmi']['final'], '.4f')} nmi), peak "
        f"{f(s['radial_error_m']['peak'], '.3f')} m "
        f"({f(s['radial_error_nmi']['peak'], '.4f')} nmi)",
    ]
    al = s.get("alignment")
    if al:
        lines.append(f"  alignment    {f(al['duration_s'], '.0f')} s: heading error "
                     f"{f(al['heading_error_arcmin'], '+.3f')}' (filter 1-sigma "
                     f"{f(al['heading_sigma_arcmin'], '.3f')}'), roll "
                     f"{f(al['roll_error_arcsec'], '+.2f')}\", pitch "
                     f"{f(al['pitch_error_arcsec'], '+.2f')}\"")
    if s.get("bag"):
        lines.append(f"  bag: {s['bag']}")
    return "\n".join(lines)


def write_json(s: Mapping[str, Any], target: str | Path) -> None:
    """Write the summary as JSON to ``target`` (``-`` for stdout)."""
    text = json.dumps(s, indent=2, allow_nan=False) + "\n"
    if str(target) == "-":
        import sys
        sys.stdout.write(text)
        sys.stdout.flush()
    else:
        try:
            Path(target).write_text(text)
        except OSError as exc:
            from rins_common.errors import UserError
            raise UserError(f"--json: cannot write {str(target)!r} ({exc.strerror})") from None


def check_json_target(target: str | None) -> None:
    """Fail early (before a long run) when ``--json FILE`` cannot be written."""
    if target is None or str(target) == "-":
        return
    from rins_common.errors import UserError
    p = Path(target)
    if p.is_dir():
        raise UserError(f"--json: {str(target)!r} is a directory; expected a file name")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise UserError(f"--json: directory {str(parent)!r} of {str(target)!r} does not exist")


__all__ = ["CONTRACT_KEYS", "MODES", "NavErrorRow", "ErrorSeries", "summarize",
           "alignment_block", "alignment_report_of_msg", "format_summary", "write_json", "check_json_target"]
