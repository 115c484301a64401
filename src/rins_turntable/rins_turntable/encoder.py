"""Encoder model of the gimbal joints: reported angles from true ones (ROS-free).

The IMU simulator moves the sensor block with the *true* schedule; the gimbal state
the INS receives (``/rins/gimbal/state``) carries what the joint encoders *report*.
This model makes the difference explicit so that it can be studied:

* quantization: the reported angle is the true angle rounded to the nearest multiple
  of ``resolution_arcsec`` (a 2^n-count encoder has a step of 1296000 / 2^n arcsec);
* latency: the reported angle at stamp t is the true angle at ``t - latency_s``
  (before the start the gimbal rests at zero, so the reading is 0 there).

Reported rates are the true joint rates at ``t - latency_s`` (not quantized: a
tachometer or interpolated rate); ``rot_vehicle_imu = Rx(outer) * Rz(inner)`` and
``omega_vi_i`` are recomputed from the reported angles and rates. With both parameters
0 (the default) the reading *is* the true state, bit for bit.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common.errors import UserError
from rins_common.rotation import quat_from_axis_angle, quat_mul
from rins_common.units import ARCSEC, NS
from rins_kinematics.schedule import INNER, OUTER, GimbalSample, Schedule

_X = np.array([1.0, 0.0, 0.0])
_Z = np.array([0.0, 0.0, 1.0])


class EncoderModel:
    """Quantization and latency of the two joint encoders (the same for both joints).

    Parameters
    ----------
    resolution_arcsec : float
        Quantization step [arcsec], >= 0; 0 reports exact angles.
    latency_s : float
        Reading latency [s], >= 0; rounded to the integer-ns time grid.

    Raises
    ------
    UserError
        A negative or non-finite parameter (the message names the ``turntable.encoder`` key).
    """

    def __init__(self, resolution_arcsec: float = 0.0, latency_s: float = 0.0):
        for key, v in (("resolution_arcsec", resolution_arcsec), ("latency_s", latency_s)):
            if (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                    or v < 0):
                raise UserError(f"turntable.encoder.{key}: {v!r} is not allowed; expected a "
                                "finite number >= 0")
        self.resolution_arcsec = float(resolution_arcsec)
        self.latency_s = float(latency_s)
        #: quantization step [rad] (0: none)
        self.step_rad: float = self.resolution_arcsec * ARCSEC
        #: latency on the integer-ns grid [ns]
        self.latency_ns: int = int(round(self.latency_s * NS))

    @property
    def exact(self) -> bool:
        """True when the reading equals the true state (no quantization, no latency)."""
        return self.step_rad == 0.0 and self.latency_ns == 0

    def __repr__(self) -> str:
        return (f"EncoderModel(resolution_arcsec={self.resolution_arcsec:g}, "
                f"latency_s={self.latency_s:g})")

    def quantize(self, angles_rad: ArrayLike) -> NDArray:
        """Reported angles [rad] for true angles [rad], any shape: nearest multiple of the
        step (ties to even); unchanged when the resolution is 0."""
        a = np.asarray(angles_rad, dtype=float)
        if self.step_rad == 0.0:
            return a
        return np.round(a / self.step_rad) * self.step_rad

    def read(self, schedule: Schedule, t_ns: ArrayLike) -> GimbalSample:
        """What the encoders report at stamps ``t_ns`` (int64 ns), vectorised.

        ``cycle``, ``step``, ``phase`` and ``time_in_step_s`` are the controller's own
        (true, at ``t_ns``); angles, rates, ``rot_vehicle_imu`` and ``omega_vi_i`` are
        the encoder readings. With :attr:`exact` this is ``schedule.state(t_ns)``.
        """
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        true_now = schedule.state(t)
        if self.exact:
            return true_now
        if self.latency_ns:
            # before the start the gimbal rests at zero: read the state at t = 0, zero rates
            t_read = t - self.latency_ns
            before = t_read < 0
            seen = schedule.state(np.maximum(t_read, 0))
            rates = np.where(before[:, None], 0.0, seen.rates_rad_s)
            omega = np.where(before[:, None], 0.0, seen.omega_vi_i)
            angles, q = seen.angles_rad, seen.rot_vehicle_imu
        else:
            rates, omega = true_now.rates_rad_s, true_now.omega_vi_i
            angles, q = true_now.angles_rad, true_now.rot_vehicle_imu
        if self.step_rad:
            angles = self.quantize(angles)
            q, omega = gimbal_kinematics(angles, rates)
        return replace(true_now, angles_rad=angles, rates_rad_s=rates, rot_vehicle_imu=q,
                       omega_vi_i=omega)


def joint_rotations(angles_rad: ArrayLike) -> tuple[NDArray, NDArray]:
    """The rotation of each joint: ``rot_vehicle_outer = Rx(outer)``, ``rot_outer_imu =
    Rz(inner)`` (scalar-last, each (N, 4)); their product is ``rot_vehicle_imu``.

    These are the transforms ``base_link -> rins_outer -> rins_imu`` of /tf and the URDF.

    Parameters
    ----------
    angles_rad : (N, 2)
        Outer (about vehicle x), inner (about the outer frame's z) joint angles [rad].
    """
    a = np.asarray(angles_rad, dtype=float)
    return quat_from_axis_angle(_X, a[:, OUTER]), quat_from_axis_angle(_Z, a[:, INNER])


def gimbal_kinematics(angles_rad: ArrayLike, rates_rad_s: ArrayLike) -> tuple[NDArray, NDArray]:
    """``rot_vehicle_imu`` and ``omega_vi_i`` from joint angles and rates.

    Parameters
    ----------
    angles_rad : (N, 2)
        Outer (about vehicle x), inner (about IMU z) joint angles [rad].
    rates_rad_s : (N, 2)
        Their rates [rad/s].

    Returns
    -------
    rot_vehicle_imu : (N, 4)
        ``Rx(outer) * Rz(inner)`` (IMU -> vehicle), scalar-last.
    omega_vi_i : (N, 3)
        Rate of the IMU block relative to the vehicle in IMU axes [rad/s]:
        ``Rz(inner)^T [outer_rate, 0, 0] + [0, 0, inner_rate]``.
    """
    a = np.asarray(angles_rad, dtype=float)
    r = np.asarray(rates_rad_s, dtype=float)
    q = quat_mul(*joint_rotations(a))
    c, s = np.cos(a[:, INNER]), np.sin(a[:, INNER])
    omega = np.stack([c * r[:, OUTER], -s * r[:, OUTER], r[:, INNER]], axis=-1)
    return q, omega


__all__ = ["EncoderModel", "gimbal_kinematics", "joint_rotations"]
