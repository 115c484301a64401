"""Encoder model of the gimbal joints: reported angles from true ones (ROS-free).

The IMU simulator moves the sensor block with the *true* schedule; the gimbal state
the INS receives (``/rins/gimbal/state``) carries what the joint encoders *report*.
This model makes the difference explicit so that it can be studied:

* quantization: the reported angle is the true angle rounded to the nearest multiple
  of ``resolution_arcsec`` (a 2^n-count encoder has a step of 1296000 / 2^n arcsec);
* latency: the reported angle at stamp t is the true angle at ``t - latency_s``
  (before the start the gimbal rests at zero, so the reading is 0 there);
* angle errors of each joint (:class:`JointErrors`, ``turntable.encoder.outer.*`` and
  ``.inner.*``), applied to the true angle ``a`` the encoder sees (before quantization)::

      a_read = a + s a + A1 sin(a + p1) + A2 sin(2 a + p2) + w(t)

  ``s`` the scale error (``scale_ppm``: of the joint angle counted from the zero index,
  as the controller accumulates it), ``A1, A2`` the once- and twice-per-revolution
  harmonics (eccentricity and ellipticity of the code disc / inductosyn; ``harmonic1_arcsec``,
  ``harmonic1_phase_deg``, ...), ``w`` white noise of ``noise_arcsec`` 1-sigma, a pure
  function of the stamp, the joint and ``turntable.encoder.seed`` (so a reading never
  depends on how the stream is chunked, which process made it, or the run's other noise).

Reported rates are the true joint rates at ``t - latency_s`` times the derivative of the
deterministic angle error, ``(1 + s + A1 cos(a + p1) + 2 A2 cos(2 a + p2))`` (not
quantized, no white noise: a tachometer or interpolated rate); ``rot_vehicle_imu =
Rx(outer) * Rz(inner)`` and ``omega_vi_i`` are recomputed from the reported angles and
rates. With every parameter 0 (the default) the reading *is* the true state, bit for bit.

What the errors do: the INS navigates the block from its own increments
(``ins.nav_frame: block``), so an encoder error never enters the position or velocity;
it is an error of the reported vehicle attitude only, the small rotation
``x da_outer + Rx(outer) z da_inner`` (vehicle axes) of :func:`attitude_error_vehicle`,
which the rotation does not average (docs/gimbal.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common.errors import UserError
from rins_common.rotation import quat_from_axis_angle, quat_mul
from rins_common.units import ARCSEC, DEG, NS, PPM
from rins_kinematics.schedule import INNER, OUTER, GimbalSample, Schedule

_X = np.array([1.0, 0.0, 0.0])
_Z = np.array([0.0, 0.0, 1.0])
_JOINTS = ("outer", "inner")   # index OUTER, INNER of the angle columns


@dataclass(frozen=True)
class JointErrors:
    """Angle errors of one joint's encoder (``turntable.encoder.outer.*`` / ``.inner.*``).

    Attributes
    ----------
    scale_ppm : float
        Scale error of the reported angle [ppm of the joint angle].
    harmonic1_arcsec, harmonic1_phase_deg : float
        Once-per-revolution error amplitude [arcsec] and phase [deg].
    harmonic2_arcsec, harmonic2_phase_deg : float
        Twice-per-revolution error amplitude [arcsec] and phase [deg].
    noise_arcsec : float
        White reading noise, 1-sigma [arcsec].
    """

    scale_ppm: float = 0.0
    harmonic1_arcsec: float = 0.0
    harmonic1_phase_deg: float = 0.0
    harmonic2_arcsec: float = 0.0
    harmonic2_phase_deg: float = 0.0
    noise_arcsec: float = 0.0

    @property
    def deterministic(self) -> bool:
        """Whether any scale or harmonic error is set."""
        return any((self.scale_ppm, self.harmonic1_arcsec, self.harmonic2_arcsec))

    def angle_error(self, a_rad: NDArray) -> NDArray:
        """Deterministic angle error [rad] at true joint angles ``a_rad`` [rad], any shape."""
        p1, p2 = self.harmonic1_phase_deg * DEG, self.harmonic2_phase_deg * DEG
        return (self.scale_ppm * PPM * a_rad + self.harmonic1_arcsec * ARCSEC * np.sin(a_rad + p1)
                + self.harmonic2_arcsec * ARCSEC * np.sin(2.0 * a_rad + p2))

    def rate_factor(self, a_rad: NDArray) -> NDArray:
        """``d a_read / d a`` of the deterministic error at ``a_rad`` (dimensionless)."""
        p1, p2 = self.harmonic1_phase_deg * DEG, self.harmonic2_phase_deg * DEG
        return (1.0 + self.scale_ppm * PPM + self.harmonic1_arcsec * ARCSEC * np.cos(a_rad + p1)
                + 2.0 * self.harmonic2_arcsec * ARCSEC * np.cos(2.0 * a_rad + p2))


def _check(key: str, v: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise UserError(f"turntable.encoder.{key}: {v!r} is not allowed; expected a finite number")
    return float(v)


def stamp_normal(t_ns: NDArray, seed: int, stream: int) -> NDArray:
    """Standard normal draws that are a pure function of (stamp, seed, stream).

    SplitMix64 of the stamp mixed with the seed and the stream number gives two
    independent uniforms per stamp, Box-Muller the normal. Counter-based, so the draw of
    a stamp is the same whichever chunk, process or order produced it.

    Parameters
    ----------
    t_ns : (N,) int64
        Stamps [ns].
    seed, stream : int
        The scenario's seed and a per-use stream number (>= 0).
    """
    def mix(z: NDArray) -> NDArray:
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return z ^ (z >> np.uint64(31))

    golden = np.uint64(0x9E3779B97F4A7C15)
    with np.errstate(over="ignore"):
        base = (np.asarray(t_ns, dtype=np.int64).astype(np.uint64)
                + np.uint64((seed * 1_000_003 + stream * 7919) & 0xFFFFFFFFFFFFFFFF) * golden)
        u1 = (mix(base * golden) >> np.uint64(11)).astype(float) * 2.0**-53
        u2 = (mix(base * golden + golden) >> np.uint64(11)).astype(float) * 2.0**-53
    return np.sqrt(-2.0 * np.log1p(-u1)) * np.cos(2.0 * math.pi * u2)


class EncoderModel:
    """Quantization and latency of the two joint encoders (the same for both joints).

    Parameters
    ----------
    resolution_arcsec : float
        Quantization step [arcsec], >= 0; 0 reports exact angles.
    latency_s : float
        Reading latency [s], >= 0; rounded to the integer-ns time grid.
    outer, inner : JointErrors, optional
        Angle errors of each joint's encoder (none by default).
    seed : int
        Seed of the white reading noise (``turntable.encoder.seed``).

    Raises
    ------
    UserError
        A negative or non-finite parameter (the message names the ``turntable.encoder`` key).
    """

    def __init__(self, resolution_arcsec: float = 0.0, latency_s: float = 0.0,
                 outer: JointErrors | None = None, inner: JointErrors | None = None,
                 seed: int = 0):
        for key, v in (("resolution_arcsec", resolution_arcsec), ("latency_s", latency_s)):
            if _check(key, v) < 0:
                raise UserError(f"turntable.encoder.{key}: {v!r} is not allowed; expected a "
                                "finite number >= 0")
        self.joints = (outer or JointErrors(), inner or JointErrors())
        for name, j in zip(_JOINTS, self.joints):
            for f in fields(j):
                _check(f"{name}.{f.name}", getattr(j, f.name))
            if j.noise_arcsec < 0:
                raise UserError(f"turntable.encoder.{name}.noise_arcsec: {j.noise_arcsec!r} is "
                                "not allowed; expected a finite number >= 0")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise UserError(f"turntable.encoder.seed: {seed!r} is not allowed; expected an "
                            "integer >= 0")
        self.seed = seed
        self.resolution_arcsec = float(resolution_arcsec)
        self.latency_s = float(latency_s)
        #: quantization step [rad] (0: none)
        self.step_rad: float = self.resolution_arcsec * ARCSEC
        #: latency on the integer-ns grid [ns]
        self.latency_ns: int = int(round(self.latency_s * NS))

    @property
    def exact(self) -> bool:
        """True when the reading equals the true state (no quantization, latency or error)."""
        return self.step_rad == 0.0 and self.latency_ns == 0 and not self._has_errors

    @property
    def _has_errors(self) -> bool:
        return any(j.deterministic or j.noise_arcsec for j in self.joints)

    def __repr__(self) -> str:
        extra = "".join(f", {n}={j!r}" for n, j in zip(_JOINTS, self.joints)
                        if j != JointErrors())
        return (f"EncoderModel(resolution_arcsec={self.resolution_arcsec:g}, "
                f"latency_s={self.latency_s:g}{extra})")

    def reading_errors(self, t_ns: NDArray, angles_rad: NDArray, rates_rad_s: NDArray
                       ) -> tuple[NDArray, NDArray]:
        """Angles and rates as read from the true ``angles_rad``, ``rates_rad_s`` (N, 2).

        The joint errors of the module docstring, without quantization or latency;
        ``t_ns`` (N,) are the stamps the white noise is drawn for.
        """
        a, r = angles_rad.copy(), rates_rad_s.copy()
        for col, j in enumerate(self.joints):
            if j.deterministic:
                a[:, col] = angles_rad[:, col] + j.angle_error(angles_rad[:, col])
                r[:, col] = rates_rad_s[:, col] * j.rate_factor(angles_rad[:, col])
            if j.noise_arcsec:
                a[:, col] += j.noise_arcsec * ARCSEC * stamp_normal(t_ns, self.seed, col)
        return a, r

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
        if self._has_errors:
            angles, rates = self.reading_errors(t, angles, rates)
        if self.step_rad or self._has_errors:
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


def attitude_error_vehicle(angles_rad: ArrayLike, dangles_rad: ArrayLike) -> NDArray:
    """Small rotation (vehicle axes) by which reported angles misplace the block.

    With the reported ``rot_vehicle_imu = Rx(o + do) Rz(i + di)`` against the true
    ``Rx(o) Rz(i)``, the reported block sits rotated by ``x do + Rx(o) z di`` (to first
    order) in the vehicle frame; the INS's vehicle attitude (block attitude times the
    reported ``rot_vehicle_imu`` inverse) is then off by minus this rotation.

    Parameters
    ----------
    angles_rad : (N, 2)
        True outer, inner joint angles [rad].
    dangles_rad : (N, 2)
        Reported minus true angles [rad].

    Returns
    -------
    (N, 3) small rotation vector [rad], vehicle axes.
    """
    a = np.asarray(angles_rad, dtype=float)
    d = np.asarray(dangles_rad, dtype=float)
    c, s = np.cos(a[:, OUTER]), np.sin(a[:, OUTER])
    return np.stack([d[:, OUTER], -s * d[:, INNER], c * d[:, INNER]], axis=-1)


__all__ = ["EncoderModel", "JointErrors", "attitude_error_vehicle", "gimbal_kinematics",
           "joint_rotations", "stamp_normal"]
