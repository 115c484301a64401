"""INS outputs as plain data: navigation errors and message fields (ROS-free).

The node fills ROS messages from these nested dicts (their keys are the message
field names); the batch engine uses the same functions for its summary and its
bag, so the graph and the batch path cannot compute an output differently.

Conventions
-----------
* Errors are INS - truth. Latitude error m = ``dlat (M + h)``, longitude error m =
  ``dlon (N + h) cos(lat)``, radii and height of the truth
  (:func:`rins_common.earth.position_error_m`).
* Attitude errors: differences of the vehicle's roll, pitch and heading (REP-103
  ZYX of ``rot_n_vehicle``), each wrapped to [-pi, pi).
* ``/rins/ins/fix``: NavSatFix in base_link; latitude/longitude in degrees,
  altitude = height above the WGS-84 ellipsoid; ENU position covariance [m^2]
  when a covariance source gives one, else ``COVARIANCE_TYPE_UNKNOWN`` and zeros.
* ``/rins/ins/odom``: frame ``map`` (the local-level ENU frame with its origin at the
  site), child ``base_link``; pose position = (east, north, up) offset of the
  solution from the site [m], orientation ``rot_n_vehicle``; twist in base_link
  (REP-105 child frame): linear = ``rot_vehicle_n v_n``, angular = the vehicle's
  rate relative to ENU ``omega_iv_v - rot_vehicle_n (omega_ie_n + omega_en_n)``.
* ``/rins/ins/imu``: REP-145 ``imu/data`` style in base_link: orientation
  ``rot_n_vehicle``, angular velocity and linear acceleration the un-rotated
  interval means ``omega_iv_v``, ``f_v`` (inertial rate and specific force, as an IMU
  measures them); covariances unknown (zeros).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common import earth
from rins_common.conventions import (
    COVARIANCE_TYPE_APPROXIMATED,
    COVARIANCE_TYPE_DIAGONAL_KNOWN,
    COVARIANCE_TYPE_KNOWN,
    COVARIANCE_TYPE_UNKNOWN,
)
from rins_common.rotation import dcm_to_rpy, quat_conj, quat_rotate, quat_to_dcm
from rins_common.topics import FRAME_NAV, FRAME_VEHICLE
from rins_common.units import ARCSEC, DEG, NMI, NS

# NavError.status bit flags (mirrors rins_msgs/NavError; a node test checks they agree).
STATUS_OK = 0
STATUS_GIMBAL_MISSING = 1
STATUS_IMU_GAP = 2
STATUS_NONFINITE = 4
STATUS_DUPLICATE = 8
STATUS_BACKWARDS = 16
STATUS_CLOCK_JUMP = 32
STATUS_NO_TRUTH = 64

#: Names of the status bits, for diagnostics and logs.
STATUS_NAMES: dict[int, str] = {
    STATUS_GIMBAL_MISSING: "gimbal_missing", STATUS_IMU_GAP: "imu_gap",
    STATUS_NONFINITE: "nonfinite", STATUS_DUPLICATE: "duplicate",
    STATUS_BACKWARDS: "backwards", STATUS_CLOCK_JUMP: "clock_jump",
    STATUS_NO_TRUTH: "no_truth"}

# sensor_msgs/NavSatStatus constants (the NavSatFix COVARIANCE_TYPE_* are imported from
# rins_common.conventions, shared with the analytic error model).
NAVSAT_STATUS_NO_FIX = -1
NAVSAT_STATUS_FIX = 0


@dataclass
class Counters:
    """Event counters of the input streams since the start (NavError and /diagnostics)."""

    imu_samples: int = 0
    gaps: int = 0
    duplicates: int = 0
    nonfinite: int = 0
    backwards: int = 0
    gimbal_missing: int = 0
    clock_jumps: int = 0
    no_truth: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class TruthSample:
    """Truth at M stamps (arrays broadcastable to M).

    Attributes
    ----------
    lat_rad, lon_rad, height_m : (M,) or scalar
    vel_n : (M, 3) or (3,)
        ENU velocity [m/s].
    rot_n_vehicle : (M, 4) or (4,)
        Vehicle attitude base_link -> ENU.
    """

    lat_rad: Any
    lon_rad: Any
    height_m: Any
    vel_n: Any = field(default_factory=lambda: np.zeros(3))
    rot_n_vehicle: Any = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))


def _wrap(a: NDArray) -> NDArray:
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def nav_errors(lat_rad: ArrayLike, lon_rad: ArrayLike, height_m: ArrayLike, vel_n: ArrayLike,
               rot_n_vehicle: ArrayLike, truth: TruthSample) -> dict[str, NDArray]:
    """Navigation errors (INS - truth) at M stamps: the NavError fields as arrays.

    Parameters
    ----------
    lat_rad, lon_rad, height_m : (M,)
        INS position [rad, rad, m].
    vel_n : (M, 3)
        INS ENU velocity [m/s].
    rot_n_vehicle : (M, 4)
        INS vehicle attitude.
    truth : TruthSample

    Returns
    -------
    dict
        ``lat_error_m, lon_error_m, height_error_m, lat_error_arcsec, lon_error_arcsec``
        (M,), ``velocity_error_enu`` (M, 3), ``roll_error_rad, pitch_error_rad,
        heading_error_rad, radial_error_m, radial_error_nmi`` (M,).
    """
    lat = np.asarray(lat_rad, dtype=float)
    lon = np.asarray(lon_rad, dtype=float)
    north, east, up = earth.position_error_m(lat, lon, np.asarray(height_m, dtype=float),
                                             truth.lat_rad, truth.lon_rad, truth.height_m)
    dlon = _wrap(lon - np.asarray(truth.lon_rad))
    rpy = dcm_to_rpy(quat_to_dcm(rot_n_vehicle))
    rpy_true = dcm_to_rpy(quat_to_dcm(truth.rot_n_vehicle))
    d_rpy = _wrap(rpy - rpy_true)
    radial = np.hypot(north, east)
    shape = lat.shape

    def full(x: ArrayLike) -> NDArray:
        # an own float array of the stamps' shape (a copy when it already has it: cheap)
        a = np.asarray(x, dtype=float)
        return a.copy() if a.shape == shape else np.broadcast_to(a, shape).astype(float)

    return {
        "lat_error_m": full(north),
        "lon_error_m": full(east),
        "height_error_m": full(up),
        "lat_error_arcsec": full((lat - np.asarray(truth.lat_rad)) / ARCSEC),
        "lon_error_arcsec": full(dlon / ARCSEC),
        "velocity_error_enu": np.asarray(vel_n, dtype=float) - np.asarray(truth.vel_n),
        "roll_error_rad": full(d_rpy[..., 0]),
        "pitch_error_rad": full(d_rpy[..., 1]),
        "heading_error_rad": full(d_rpy[..., 2]),
        "radial_error_m": full(radial),
        "radial_error_nmi": full(radial / NMI),
    }


NAN_ERRORS: dict[str, Any] = {
    "lat_error_m": np.nan, "lon_error_m": np.nan, "height_error_m": np.nan,
    "lat_error_arcsec": np.nan, "lon_error_arcsec": np.nan,
    "velocity_error_enu": np.full(3, np.nan), "roll_error_rad": np.nan,
    "pitch_error_rad": np.nan, "heading_error_rad": np.nan, "radial_error_m": np.nan,
    "radial_error_nmi": np.nan}
"""The NavError fields when there is no truth (``STATUS_NO_TRUTH``)."""


# -- message fields -------------------------------------------------------------------

def stamp_fields(t_ns: int) -> dict[str, int]:
    """``builtin_interfaces/Time`` of an integer-ns stamp."""
    sec, nsec = divmod(int(t_ns), NS)
    return {"sec": int(sec), "nanosec": int(nsec)}


def header_fields(t_ns: int, frame_id: str) -> dict[str, Any]:
    return {"stamp": stamp_fields(t_ns), "frame_id": frame_id}


def _vec(v: ArrayLike) -> dict[str, float]:
    x, y, z = (float(a) for a in np.asarray(v, dtype=float))
    return {"x": x, "y": y, "z": z}


def _quat(q: ArrayLike) -> dict[str, float]:
    x, y, z, w = (float(a) for a in np.asarray(q, dtype=float))
    return {"x": x, "y": y, "z": z, "w": w}


def fix_fields(t_ns: int, lat_rad: float, lon_rad: float, height_m: float,
               covariance_enu_m2: ArrayLike | None = None,
               covariance_type: int = COVARIANCE_TYPE_UNKNOWN) -> dict[str, Any]:
    """``sensor_msgs/NavSatFix`` fields of one solution.

    ``covariance_enu_m2``: (3, 3) ENU position covariance [m^2] when known (with its
    ``COVARIANCE_TYPE_*``); None gives ``COVARIANCE_TYPE_UNKNOWN`` and zeros.
    A non-finite solution is reported as ``STATUS_NO_FIX``.
    """
    finite = bool(np.isfinite([lat_rad, lon_rad, height_m]).all())
    if covariance_enu_m2 is None:
        cov = [0.0] * 9
        ctype = COVARIANCE_TYPE_UNKNOWN
    else:
        cov = [float(c) for c in np.asarray(covariance_enu_m2, dtype=float).reshape(9)]
        ctype = int(covariance_type)
    lon_deg = float(_wrap(lon_rad)) / DEG
    return {"header": header_fields(t_ns, FRAME_VEHICLE),
            "status": {"status": NAVSAT_STATUS_FIX if finite else NAVSAT_STATUS_NO_FIX,
                       "service": 0},
            "latitude": float(lat_rad) / DEG, "longitude": lon_deg,
            "altitude": float(height_m), "position_covariance": cov,
            "position_covariance_type": ctype}


def local_enu_m(lat_rad: ArrayLike, lon_rad: ArrayLike, height_m: ArrayLike,
                origin_lat_rad: float, origin_lon_rad: float, origin_height_m: float
                ) -> NDArray:
    """(east, north, up) offset [m] from an origin, the position-error convention."""
    north, east, up = earth.position_error_m(lat_rad, lon_rad, height_m, origin_lat_rad,
                                             origin_lon_rad, origin_height_m)
    return np.stack(np.broadcast_arrays(east, north, up), axis=-1)


def odom_fields(t_ns: int, position_enu_m: ArrayLike, vel_n: ArrayLike,
                rot_n_vehicle: ArrayLike, omega_nv_v: ArrayLike) -> dict[str, Any]:
    """``nav_msgs/Odometry`` fields (see the module docstring for frames); the covariances
    are left at the messages' zeros."""
    q = np.asarray(rot_n_vehicle, dtype=float)
    v_v = quat_rotate(quat_conj(q), np.asarray(vel_n, dtype=float))
    return {"header": header_fields(t_ns, FRAME_NAV), "child_frame_id": FRAME_VEHICLE,
            "pose": {"pose": {"position": _vec(position_enu_m), "orientation": _quat(q)}},
            "twist": {"twist": {"linear": _vec(v_v), "angular": _vec(omega_nv_v)}}}


def imu_fields(t_ns: int, rot_n_vehicle: ArrayLike, omega_iv_v: ArrayLike,
               f_v: ArrayLike) -> dict[str, Any]:
    """``sensor_msgs/Imu`` fields of ``/rins/ins/imu`` (REP-145 imu/data, base_link); the
    covariances are left at the message's zeros."""
    return {"header": header_fields(t_ns, FRAME_VEHICLE),
            "orientation": _quat(rot_n_vehicle), "angular_velocity": _vec(omega_iv_v),
            "linear_acceleration": _vec(f_v)}


def nav_error_fields(t_ns: int, errors: Mapping[str, Any], status: int,
                     counters: Counters) -> dict[str, Any]:
    """``rins_msgs/NavError`` fields from one row of :func:`nav_errors` (or :data:`NAN_ERRORS`)."""
    out: dict[str, Any] = {"header": header_fields(t_ns, FRAME_NAV), "status": int(status)}
    for k, v in errors.items():
        out[k] = _vec(v) if k == "velocity_error_enu" else float(v)
    for k in ("imu_samples", "gaps", "duplicates", "nonfinite", "backwards", "gimbal_missing"):
        out[k] = int(getattr(counters, k))
    return out


def alignment_fields(report: Any) -> dict[str, Any]:
    """``rins_msgs/Alignment`` fields of a :class:`rins_ins.alignment.AlignmentReport`
    (stamped at the end of the alignment, frame ``map``)."""
    return {"header": header_fields(report.t_ns, FRAME_NAV),
            "duration_s": float(report.duration_s), "orientation": _quat(report.rot_n_vehicle),
            "roll_error_rad": float(report.roll_error_rad),
            "pitch_error_rad": float(report.pitch_error_rad),
            "heading_error_rad": float(report.heading_error_rad),
            "attitude_sigma_rad": [float(x) for x in report.sigma_psi_rad]}


def omega_nv_v(lat_rad: ArrayLike, height_m: ArrayLike, vel_n: ArrayLike,
               rot_n_vehicle: ArrayLike, omega_iv_v: ArrayLike) -> NDArray:
    """Vehicle rate relative to ENU in base_link: ``omega_iv_v - C_vn omega_in_n`` [rad/s]."""
    w_in = earth.earth_rate_n(lat_rad) + earth.transport_rate_n(lat_rad, height_m, vel_n)
    return np.asarray(omega_iv_v, dtype=float) - quat_rotate(quat_conj(rot_n_vehicle), w_in)


def diagnostic_fields(t_ns: int, name: str, counters: Counters, status: int,
                      extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``diagnostic_msgs/DiagnosticArray`` fields with one status carrying the counters.

    Level OK (0) with no event since the last report, WARN (1) otherwise.
    """
    flags = [n for bit, n in STATUS_NAMES.items() if status & bit]
    values = [{"key": k, "value": str(v)} for k, v in counters.as_dict().items()]
    for k, v in (extra or {}).items():
        values.append({"key": str(k), "value": str(v)})
    return {"header": header_fields(t_ns, ""),
            "status": [{"level": 0 if not flags else 1, "name": name,
                        "message": "ok" if not flags else "events: " + ", ".join(flags),
                        "hardware_id": "rins", "values": values}]}


def status_text(status: int) -> str:
    """Human form of a NavError status word."""
    names: Sequence[str] = [n for bit, n in STATUS_NAMES.items() if status & bit]
    return ", ".join(names) if names else "ok"


__all__ = ["Counters", "TruthSample", "nav_errors", "NAN_ERRORS", "fix_fields", "odom_fields",
           "imu_fields", "nav_error_fields", "alignment_fields", "diagnostic_fields", "local_enu_m", "omega_nv_v",
           "stamp_fields", "header_fields", "status_text", "COVARIANCE_TYPE_UNKNOWN",
           "COVARIANCE_TYPE_APPROXIMATED", "COVARIANCE_TYPE_DIAGONAL_KNOWN",
           "COVARIANCE_TYPE_KNOWN"] + [n for n in dir() if n.startswith("STATUS_")]
