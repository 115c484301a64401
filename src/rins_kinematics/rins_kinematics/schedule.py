"""Indexing schedules of the dual-axis gimbal: the one source of truth for motion.

ROS-free. A schedule is data: a list of labelled :class:`Step` (stop, then a turn
about a vehicle axis). It is compiled into smooth *pieces* on an exact integer-
nanosecond time grid; every query (angles, rates, attitude, phase, the relative
rotation between two times) is a pure function of the time stamp.

Gimbal structure and frames
---------------------------
* vehicle frame ``base_link`` (x forward, y left, z up; moored heading east, so
  x = E, y = N, z = U at the built-in sites);
* outer joint ``rins_outer`` about vehicle x (roll), inner joint ``rins_inner``
  about IMU z (yaw): ``rot_vehicle_imu = Rx(outer) * Rz(inner)``;
* a turn is given as the *vehicle* axis the block turns about (``+U``, ``-E``, ...).
  A turn about vehicle x moves the outer joint; a turn about the current inner
  axis ``Rx(outer) e_z`` moves the inner joint (sign-corrected when the inner
  axis points down). Any other axis cannot be realised by this gimbal and is
  rejected.

Times: ``t_ns`` are integer nanoseconds of simulated time since the start (int64).
Every step boundary is an integer nanosecond; a turn whose nominal duration is
not, is stretched to the next nanosecond at a rate that keeps its angle exact.
The stop attitudes are snapped to their exact values (a 180 deg turn lands on
quaternion components 0, +-1/2, +-1/sqrt(2), +-1), so weeks of cycles never drift.

Quaternion sign: stop attitudes are stored with a non-negative scalar part, so the
quaternion (not the rotation) may change sign at the end of a turn. Compare
rotations (DCMs, products), never raw quaternion components across a turn end.

Paper mapping (Kim et al. 2018): ``rot_n_imu = rot_n_vehicle * rot_vehicle_imu``
is the paper's ``C_b^n``; its stop values are Table 1's, its columns during turns
the cosine/sine patterns of eqs. (5)-(13).
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray

from rins_common.errors import UserError
from rins_common.options import ament_prefixes
from rins_common.rotation import IDENTITY, quat_conj, quat_from_axis_angle, quat_mul, quat_rotate
from rins_common.topics import JOINT_INNER, JOINT_OUTER
from rins_common.units import DEG, NS
from rins_common.yamlio import load_strict

PHASE_STOP: int = 0
PHASE_TURN: int = 1

#: Vehicle-axis names accepted in schedules. At the built-in (moored, heading east)
#: sites E/N/U coincide with vehicle x/y/z.
AXES: dict[str, NDArray] = {
    "x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]),
    "z": np.array([0.0, 0.0, 1.0]),
    "E": np.array([1.0, 0.0, 0.0]), "N": np.array([0.0, 1.0, 0.0]),
    "U": np.array([0.0, 0.0, 1.0]),
}

#: The 16-step sequence of Yuan, Liao & Han (2012) as used by Kim et al. (2018):
#: signed vehicle axis of each turn; steps 9-16 repeat 1-8's attitudes reversed.
YUAN16_AXES: tuple[str, ...] = ("+U", "+E", "-U", "-E", "-E", "-U", "+E", "+U",
                                "-U", "-E", "+U", "+E", "+E", "+U", "-E", "-U")
#: Each of its steps (Kim et al. 2018): a 30 s stop, then 180 deg at 12 deg/s. Also the
#: defaults of :class:`Step`.
YUAN16_ANGLE_DEG: float = 180.0
YUAN16_RATE_DEG_S: float = 12.0
YUAN16_STOP_S: float = 30.0

OUTER: int = 0
INNER: int = 1
#: Joint names by index (``OUTER``, ``INNER``), as in sensor_msgs/JointState (the names
#: are :mod:`rins_common.topics`').
JOINT_NAMES: tuple[str, str] = (JOINT_OUTER, JOINT_INNER)

#: Keys of a step mapping (schedule YAML): required ones, then optional ones.
STEP_KEYS_REQUIRED: tuple[str, ...] = ("axis", "angle_deg", "rate_deg_s", "stop_s")
STEP_KEYS_OPTIONAL: tuple[str, ...] = ("accel_deg_s2", "inner_angle_deg", "label")

#: Top-level keys of a schedule YAML file.
SCHEDULE_KEYS: tuple[str, ...] = ("name", "description", "steps")

#: Largest turn angle of one step [deg] (ten revolutions: anything more is a typo).
MAX_ANGLE_DEG: float = 3600.0


@dataclass(frozen=True)
class Step:
    """One stop-then-turn step.

    Parameters
    ----------
    axis : str
        Signed vehicle axis of the turn: ``+U``, ``-E``, ``+x``... (sign mandatory).
    angle_deg : float
        Turn angle [deg], nonzero, ``|angle_deg| <= 3600``. The sense of the turn is
        the axis sign times the angle sign (``-U`` by 180 = ``+U`` by -180).
    rate_deg_s : float
        Turn rate [deg/s], > 0 (the cruise rate with an acceleration limit).
    stop_s : float
        Stop before the turn [s], >= 0.
    accel_deg_s2 : float or None
        Angular acceleration limit [deg/s^2], > 0; None for constant-rate turns (the paper).
    label : str
        Name of the step (``"1"``..``"16"`` for yuan16).
    inner_angle_deg : float or None
        A simultaneous two-axis step: while this step's outer turn (``axis`` ``+E``/``-E``,
        ``+x``/``-x``) runs, the inner joint turns by this signed joint angle [deg]
        (right-handed about ``rins_imu`` z), with the same profile scaled, so both end
        together. None (default): a single-axis step.
    """

    axis: str
    angle_deg: float = YUAN16_ANGLE_DEG
    rate_deg_s: float = YUAN16_RATE_DEG_S
    stop_s: float = YUAN16_STOP_S
    accel_deg_s2: float | None = None
    label: str = ""
    inner_angle_deg: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """The step as a YAML mapping (what :func:`loads` accepts)."""
        d: dict[str, Any] = {"label": self.label, "axis": self.axis,
                             "angle_deg": self.angle_deg, "rate_deg_s": self.rate_deg_s,
                             "stop_s": self.stop_s}
        if self.accel_deg_s2 is not None:
            d["accel_deg_s2"] = self.accel_deg_s2
        if self.inner_angle_deg is not None:
            d["inner_angle_deg"] = self.inner_angle_deg
        return d


@dataclass(frozen=True)
class Pieces:
    """A compiled cycle: smooth pieces, arrays of length P (one row per piece).

    Within piece p and local time ``tau`` [s] the turn angle about ``axis_v[p]`` is
    ``theta0 + rate0 tau + accel tau^2 / 2`` [rad] measured from the start of the
    turn, and ``rot_vehicle_imu = R(axis_v, theta) * q_turn0 = q_turn0 * R(axis_i, theta)``.
    Stop pieces have ``theta0 = rate0 = accel = 0`` and carry the axis and joint of the
    turn that follows them.

    Simultaneous two-axis turns (``inner_ratio != 0``, outer joint moving): the inner
    joint turns by ``inner_ratio * theta`` at the same time, so
    ``rot_vehicle_imu = R(axis_v, theta) * q_turn0 * R(e_z, inner_ratio * theta)``; the
    turn has no fixed axis in IMU axes and ``axis_i`` is NaN there (an integrator that
    assumes a fixed axis then fails loudly instead of silently).

    Servo rate ripple (:mod:`rins_kinematics.servo`; zero in every compiled schedule):
    the turn angle carries ``- ripple_amp cos(ripple_freq tau + ripple_phase)`` in
    addition (its constant part ``ripple_amp cos(phase at the turn start)`` is in
    ``theta0``), so the rate carries ``ripple_amp ripple_freq sin(...)``; a piece with
    ``ripple_amp == 0`` is the polynomial alone, bit for bit.
    """

    start_ns: NDArray   # (P,) int64, offset within the cycle
    end_ns: NDArray     # (P,) int64
    step: NDArray       # (P,) int, 1-based step number (0 for the empty schedule)
    phase: NDArray      # (P,) PHASE_STOP | PHASE_TURN
    step_start_ns: NDArray  # (P,) int64, start of the step (its stop) within the cycle
    axis_v: NDArray     # (P, 3) turn axis in the vehicle frame (unit, signed)
    axis_i: NDArray     # (P, 3) the same axis in IMU axes (constant during the turn)
    q_turn0: NDArray    # (P, 4) rot_vehicle_imu at the start of the turn (or the stop)
    theta0: NDArray     # (P,) rad at piece start
    rate0: NDArray      # (P,) rad/s at piece start (>= 0: sense is in axis_v)
    accel: NDArray      # (P,) rad/s^2 within the piece
    joint: NDArray      # (P,) OUTER | INNER: the joint that moves
    joint_sign: NDArray  # (P,) +1/-1: d(joint angle)/d(theta)
    joints0: NDArray    # (P, 2) outer, inner joint angles at the start of the turn [rad]
    inner_ratio: NDArray  # (P,) d(inner joint)/d(theta) of a simultaneous turn, else 0
    ripple_amp: NDArray   # (P,) rad, amplitude of the servo's angle ripple (else 0)
    ripple_freq: NDArray  # (P,) rad/s, its angular frequency
    ripple_phase: NDArray  # (P,) rad, its phase at the piece start


@dataclass(frozen=True)
class GimbalSample:
    """Gimbal state at N times (arrays of length N)."""

    t_ns: NDArray          # (N,) int64
    cycle: NDArray         # (N,) completed cycles
    step: NDArray          # (N,) 1-based step
    phase: NDArray         # (N,) PHASE_STOP | PHASE_TURN
    time_in_step_s: NDArray  # (N,) time since the start of the step (its stop) [s]
    angles_rad: NDArray    # (N, 2) outer, inner joint angles (unwrapped)
    rates_rad_s: NDArray   # (N, 2) outer, inner joint rates
    rot_vehicle_imu: NDArray  # (N, 4) quaternion, IMU -> vehicle
    omega_vi_i: NDArray    # (N, 3) rate of the IMU block relative to the vehicle, IMU axes [rad/s]


def _ns(seconds: float) -> int:
    return int(round(seconds * NS))


def _turn_profile(angle: float, rate: float, accel: float | None) -> tuple[int, list]:
    """Integer-ns duration and sub-pieces ``(dur_ns, rate0, accel)`` of one turn.

    ``angle`` [rad] > 0, ``rate`` [rad/s] > 0, ``accel`` [rad/s^2] > 0 or None.
    The profile is adjusted to the ns-rounded duration so that the angle is exact:
    the rate (constant turn) or the cruise rate (trapezoid) is recomputed from the
    rounded times, so ``sum(rate0 tau + accel tau^2 / 2) = angle`` to rounding.
    """
    if accel is None:
        dur = _ns(angle / rate)
        t = dur / NS
        return dur, [(dur, angle / t, 0.0)]
    if angle >= rate * rate / accel:   # trapezoid: ramp, cruise, ramp
        ta = rate / accel
        dur = _ns(angle / rate + ta)
        t = dur / NS
        ta_ns = _ns(ta)
        ta_s = ta_ns / NS
        if ta_ns == 0 or 2 * ta_ns >= dur:  # degenerate after rounding
            return _triangle(angle, dur) if ta_ns else (dur, [(dur, angle / t, 0.0)])
        # keep the ramp time, solve for the cruise rate giving the exact angle
        r = angle / (t - ta_s)
        a = r / ta_s
        return dur, [(ta_ns, 0.0, a), (dur - 2 * ta_ns, r, 0.0), (ta_ns, r, -a)]
    dur = _ns(2.0 * math.sqrt(angle / accel))
    return _triangle(angle, dur)


def _triangle(angle: float, dur: int) -> tuple[int, list]:
    half = dur // 2
    t1, t2 = half / NS, (dur - half) / NS
    # accelerate for t1, decelerate for t2 to rest: a1 t1 = a2 t2 = r, r (t1 + t2) / 2 = angle
    r = 2.0 * angle / (t1 + t2)
    return dur, [(half, 0.0, r / t1), (dur - half, r, -r / t2)]


def _parse_axis(axis: Any, where: str) -> NDArray:
    if not isinstance(axis, str) or len(axis) != 2 or axis[0] not in "+-" or axis[1] not in AXES:
        raise UserError(f"{where}: {axis!r} is not allowed; expected a signed vehicle axis "
                        "such as +U, -E, +x (axes E, N, U or x, y, z)")
    return AXES[axis[1]] * (1.0 if axis[0] == "+" else -1.0)


class Schedule:
    """A compiled, periodic indexing schedule.

    Build with :func:`builtin`, :func:`yuan16`, :func:`none`, :meth:`from_steps`,
    :func:`load` or :func:`loads`.

    Parameters
    ----------
    name : str
        Name shown to users (``yuan16``, the YAML ``name``).
    steps : sequence of Step
        The steps of one cycle (already validated: use :meth:`from_steps` for user data).
    where : str
        Where the steps came from, for error messages (a file, ``turntable.sequence``).
    description : str
        One line for humans (the YAML ``description``).

    Raises
    ------
    UserError
        A turn the gimbal cannot realise, or steps that do not return to the start.
    """

    def __init__(self, name: str, steps: Sequence[Step], where: str = "turntable schedule",
                 description: str = ""):
        self.name = name
        self.description = description
        self.steps: tuple[Step, ...] = tuple(steps)
        self.pieces, self.cycle_ns, self.end_q, self.end_joints = _compile(self.steps, where)

    # -- construction -----------------------------------------------------------------
    @classmethod
    def from_steps(cls, name: str, steps: Iterable[Step | Mapping[str, Any]],
                   where: str = "turntable schedule", description: str = "") -> Schedule:
        """Validated schedule from :class:`Step` objects or their mappings (YAML).

        Error messages read ``{where}: steps[i].key: value ...; expected ...``.
        """
        return cls(name, [_validate_step(s, where, i) for i, s in enumerate(steps)], where,
                   description)

    def to_yaml(self) -> str:
        """YAML text that :func:`loads` turns back into the same schedule."""
        data: dict[str, Any] = {"name": self.name}
        if self.description:
            data["description"] = self.description
        data["steps"] = [s.to_dict() for s in self.steps]
        return yaml.safe_dump(data, sort_keys=False)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Schedule):
            return NotImplemented
        return (self.name, self.description, self.steps) == (other.name, other.description,
                                                             other.steps)

    __hash__ = None  # type: ignore[assignment]  (mutable-looking; compare, don't hash)

    def __repr__(self) -> str:
        return f"Schedule({self.name!r}, {len(self.steps)} steps, cycle {self.cycle_s:g} s)"

    @property
    def cycle_s(self) -> float:
        """Cycle period [s] (0 for the empty schedule ``none``)."""
        return self.cycle_ns / NS

    def summary(self) -> str:
        """One line for humans."""
        if not self.steps:
            return f"{self.name}: gimbal held at zero (no rotation)"
        return f"{self.name}: {len(self.steps)} steps, {self.cycle_s:g} s cycle"

    # -- queries ----------------------------------------------------------------------
    def locate(self, t_ns: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Cycle count, piece index and time since the piece start [s] at each ``t_ns``.

        A time exactly on a boundary belongs to the later piece. The split is exact
        integer arithmetic, so a time weeks into the run lands on the same piece and
        local time as the same offset in the first cycle.

        Returns
        -------
        cycle : (N,) int64, piece : (N,) int, tau_s : (N,) float [s]
        """
        t = np.asarray(t_ns, dtype=np.int64)
        if self.cycle_ns == 0:
            return np.zeros_like(t), np.zeros_like(t), t / NS
        if np.any(t < 0):
            raise ValueError("schedule times must be >= 0")
        cycle, off = np.divmod(t, self.cycle_ns)
        idx = np.searchsorted(self.pieces.start_ns, off, side="right") - 1
        tau = (off - self.pieces.start_ns[idx]) / NS
        return cycle, idx, tau

    def eval_pieces(self, idx: ArrayLike, tau_s: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Turn angle [rad], its rate [rad/s] and ``rot_vehicle_imu`` at local times.

        ``tau_s`` may be any float time in the piece (quadrature nodes).

        Returns
        -------
        theta : (N,) rad from the start of the turn, rate : (N,) rad/s,
        rot_vehicle_imu : (N, 4)
        """
        p = self.pieces
        idx = np.asarray(idx)
        tau = np.asarray(tau_s, dtype=float)
        theta = p.theta0[idx] + p.rate0[idx] * tau + 0.5 * p.accel[idx] * tau * tau
        rate = p.rate0[idx] + p.accel[idx] * tau
        amp = p.ripple_amp[idx]
        rip = amp != 0.0
        if np.any(rip):     # the servo's rate ripple (rins_kinematics.servo)
            theta, rate = np.array(theta, dtype=float), np.array(rate, dtype=float)
            i, tr = np.broadcast_to(idx, rip.shape)[rip], np.broadcast_to(tau, rip.shape)[rip]
            arg = p.ripple_freq[i] * tr + p.ripple_phase[i]
            theta[rip] -= amp[rip] * np.cos(arg)
            rate[rip] += amp[rip] * p.ripple_freq[i] * np.sin(arg)
        q = quat_mul(quat_from_axis_angle(p.axis_v[idx], theta), p.q_turn0[idx])
        two = p.inner_ratio[idx] != 0.0
        if np.any(two):     # simultaneous inner turn, right of the reference attitude
            k = p.inner_ratio[idx][two]
            q[two] = quat_mul(q[two], quat_from_axis_angle(AXES["z"], k * theta[two]))
        return theta, rate, q

    def state(self, t_ns: ArrayLike) -> GimbalSample:
        """Gimbal state at the times ``t_ns`` (int64 ns, >= 0), vectorised."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        cycle, idx, tau = self.locate(t)
        p = self.pieces
        theta, rate, q = self.eval_pieces(idx, tau)
        # a schedule may end a cycle with joints advanced by whole turns
        joints = p.joints0[idx] + cycle[:, None] * self.end_joints[None, :]
        rows = np.arange(len(t))
        joints[rows, p.joint[idx]] += p.joint_sign[idx] * theta
        rates = np.zeros((len(t), 2))
        rates[rows, p.joint[idx]] = p.joint_sign[idx] * rate
        # the turn axis is fixed in both frames during a turn: in IMU axes it is
        # rot_vehicle_imu^-1 axis_v, constant; at stops the rate is zero.
        omega_vi_i = p.axis_i[idx] * rate[:, None]
        two = p.inner_ratio[idx] != 0.0
        if np.any(two):
            k = p.inner_ratio[idx][two]
            joints[two, INNER] += k * theta[two]
            rates[two, INNER] = k * rate[two]
            omega_vi_i[two] = self.omega_vi_i_two_axis(idx[two], q[two], rate[two])
        off = (t - cycle * self.cycle_ns) if self.cycle_ns else t
        return GimbalSample(
            t_ns=t, cycle=cycle, step=p.step[idx], phase=p.phase[idx],
            time_in_step_s=(off - p.step_start_ns[idx]) / NS, angles_rad=joints,
            rates_rad_s=rates, rot_vehicle_imu=q, omega_vi_i=omega_vi_i)

    def omega_vi_i_two_axis(self, idx: NDArray, q: NDArray, rate: NDArray) -> NDArray:
        """Rate of the block relative to the vehicle in IMU axes during simultaneous
        turns, (N, 3) [rad/s]: ``q^-1 axis_v rate + e_z inner_ratio rate`` (the outer
        axis is fixed in the vehicle, the inner one in the block); ``q`` (N, 4) is
        ``rot_vehicle_imu`` there."""
        p = self.pieces
        outer = quat_rotate(quat_conj(q), p.axis_v[idx]) * rate[:, None]
        return outer + AXES["z"][None, :] * (p.inner_ratio[idx] * rate)[:, None]

    def rot_vehicle_imu(self, t_ns: ArrayLike) -> NDArray:
        """``rot_vehicle_imu`` quaternions (N, 4) at the times ``t_ns``."""
        _, idx, tau = self.locate(np.atleast_1d(np.asarray(t_ns, dtype=np.int64)))
        return self.eval_pieces(idx, tau)[2]

    def relative_rotation(self, t0_ns: ArrayLike, t1_ns: ArrayLike) -> NDArray:
        """Rotation of the IMU block relative to the vehicle from ``t0`` to ``t1``.

        Returns ``q_{imu(t0) imu(t1)} = rot_vehicle_imu(t0)^-1 * rot_vehicle_imu(t1)``
        (maps IMU-frame vectors at t1 into IMU axes at t0), shape (N, 4).

        When both times are in the same piece (the usual IMU interval) the rotation is
        formed directly as ``R(axis_i, theta(t1) - theta(t0))`` with the angle
        difference computed from the time difference, so it carries no cancellation
        error from two large attitudes; across breakpoints the attitudes are composed.
        """
        t0 = np.atleast_1d(np.asarray(t0_ns, dtype=np.int64))
        t1 = np.atleast_1d(np.asarray(t1_ns, dtype=np.int64))
        t0, t1 = np.broadcast_arrays(t0, t1)
        c0, i0, tau0 = self.locate(t0)
        c1, i1, tau1 = self.locate(t1)
        q0 = self.eval_pieces(i0, tau0)[2]
        q1 = self.eval_pieces(i1, tau1)[2]
        q = quat_mul(quat_conj(q0), q1)
        same = (c0 == c1) & (i0 == i1) & (self.pieces.inner_ratio[i0] == 0.0)
        if np.any(same):
            p = self.pieces
            k = i0[same]
            dtau = (t1[same] - t0[same]) / NS
            dtheta = self.turn_increment(k, tau0[same], dtau)
            q[same] = quat_from_axis_angle(p.axis_i[k], dtheta)
        return q

    def turn_increment(self, idx: ArrayLike, tau_s: ArrayLike, dtau_s: ArrayLike) -> NDArray:
        """``theta(tau + dtau) - theta(tau)`` in pieces ``idx`` [rad], formed from the time
        difference (no cancellation of two large angles).

        Parameters
        ----------
        idx : (N,) int
            Piece of each interval (both ends inside it).
        tau_s, dtau_s : (N,) float
            Start of each interval in its piece and its length [s].
        """
        p = self.pieces
        idx = np.asarray(idx)
        tau = np.asarray(tau_s, dtype=float)
        dtau = np.asarray(dtau_s, dtype=float)
        # polynomial: dtau (rate0 + accel (tau0 + tau1) / 2)
        dtheta = dtau * (p.rate0[idx] + 0.5 * p.accel[idx] * (tau + (tau + dtau)))
        rip = p.ripple_amp[idx] != 0.0
        if np.any(rip):
            # -A (cos(w tau1 + ph) - cos(w tau0 + ph)) = 2 A sin(mid) sin(w dtau / 2)
            i, t0, dt = idx[rip], tau[rip], dtau[rip]
            w = p.ripple_freq[i]
            mid = w * (t0 + 0.5 * dt) + p.ripple_phase[i]
            dtheta = np.array(dtheta, dtype=float)
            dtheta[rip] += 2.0 * p.ripple_amp[i] * np.sin(mid) * np.sin(0.5 * w * dt)
        return dtheta

    def breakpoints(self, t0_ns: int, t1_ns: int) -> NDArray:
        """Absolute piece boundaries strictly inside ``(t0_ns, t1_ns)`` (sorted int64).

        The motion is smooth (polynomial turn angle) between consecutive breakpoints,
        which is where an exact integrator must split its intervals.
        """
        if self.cycle_ns == 0 or t1_ns <= t0_ns:
            return np.zeros(0, dtype=np.int64)
        c0 = t0_ns // self.cycle_ns
        c1 = t1_ns // self.cycle_ns
        starts = self.pieces.start_ns
        allb = (np.arange(c0, c1 + 1, dtype=np.int64)[:, None] * self.cycle_ns
                + starts[None, :]).ravel()
        return allb[(allb > t0_ns) & (allb < t1_ns)]

    def step_table(self) -> list[dict[str, Any]]:
        """One row per step of the first cycle, for documentation and ``--help`` texts.

        Keys: ``step`` (label), ``axis``, ``angle_deg``, ``joint`` (``rins_outer`` or
        ``rins_inner``), ``stop_start_s``, ``turn_start_s``, ``turn_end_s``,
        ``diag_stop`` (diagonal of ``rot_vehicle_imu`` during the stop before the turn,
        rounded to 12 digits), ``outer_deg``, ``inner_deg`` (joint angles after the turn).
        """
        from rins_common.rotation import quat_to_dcm

        p = self.pieces
        rows = []
        for i, s in enumerate(self.steps):
            turn = np.flatnonzero((p.step == i + 1) & (p.phase == PHASE_TURN))
            first, last = turn[0], turn[-1]
            after = p.joints0[first].copy()
            after[p.joint[first]] += p.joint_sign[first] * abs(s.angle_deg) * DEG
            after[INNER] += (s.inner_angle_deg or 0.0) * DEG
            rows.append({
                "step": s.label, "axis": s.axis, "angle_deg": s.angle_deg,
                "joint": JOINT_NAMES[int(p.joint[first])],
                "stop_start_s": int(p.step_start_ns[first]) / NS,
                "turn_start_s": int(p.start_ns[first]) / NS,
                "turn_end_s": int(p.end_ns[last]) / NS,
                "diag_stop": tuple(float(x) for x in np.round(np.diag(
                    quat_to_dcm(p.q_turn0[first])), 12) + 0.0),
                "outer_deg": float(after[OUTER] / DEG), "inner_deg": float(after[INNER] / DEG),
            })
        return rows


def _validate_step(s: Step | Mapping[str, Any], where: str, i: int) -> Step:
    """A validated :class:`Step` from a Step or a mapping; ``i`` is its 0-based index."""
    field = f"steps[{i}]"
    if isinstance(s, Step):
        d = s.to_dict()
    elif isinstance(s, Mapping):
        d = dict(s)
    else:
        raise UserError(f"{where}: {field}: {s!r} is not a step; expected a mapping with keys "
                        + ", ".join(STEP_KEYS_REQUIRED) + " (optional: "
                        + ", ".join(STEP_KEYS_OPTIONAL) + ")")
    allowed = STEP_KEYS_REQUIRED + STEP_KEYS_OPTIONAL
    for k in d:
        if k not in allowed:
            raise UserError(f"{where}: {field}: unknown step key {k!r}; allowed: "
                            + ", ".join(allowed))
    for k in STEP_KEYS_REQUIRED:
        if k not in d:
            raise UserError(f"{where}: {field}.{k}: missing; every step needs "
                            + ", ".join(STEP_KEYS_REQUIRED) + " (optional: "
                            + ", ".join(STEP_KEYS_OPTIONAL) + ")")
    _parse_axis(d["axis"], f"{where}: {field}.axis")

    def num(key: str, test, expect: str) -> float:
        v = d[key]
        bad = isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
        if bad or not test(float(v)):
            raise UserError(f"{where}: {field}.{key}: {v!r} is not allowed; expected {expect}")
        return float(v)

    angle = num("angle_deg", lambda v: v != 0.0 and abs(v) <= MAX_ANGLE_DEG,
                f"a finite nonzero number of degrees with |angle| <= {MAX_ANGLE_DEG:g} "
                "(the sign, with the axis sign, gives the sense)")
    rate = num("rate_deg_s", lambda v: v > 0.0, "a finite number > 0 [deg/s]")
    stop = num("stop_s", lambda v: v >= 0.0, "a finite number >= 0 [s]")
    accel = None
    if d.get("accel_deg_s2") is not None:
        accel = num("accel_deg_s2", lambda v: v > 0.0,
                    "a finite number > 0 [deg/s^2] (omit it for constant-rate turns)")
    inner = None
    if d.get("inner_angle_deg") is not None:
        inner = num("inner_angle_deg", lambda v: v != 0.0 and abs(v) <= MAX_ANGLE_DEG,
                    f"a finite nonzero joint angle [deg] with |angle| <= {MAX_ANGLE_DEG:g} "
                    "(omit it for a single-axis step)")
        if d["axis"][1] not in "Ex":
            raise UserError(f"{where}: {field}.inner_angle_deg: {inner!r} is not allowed with "
                            f"axis {d['axis']!r}; a simultaneous two-axis step turns the outer "
                            "joint (allowed axes: +E, -E, +x, -x)")
    label = d.get("label")
    label = str(i + 1) if label is None or label == "" else str(label)
    return Step(axis=d["axis"], angle_deg=angle, rate_deg_s=rate, stop_s=stop,
                accel_deg_s2=accel, label=label, inner_angle_deg=inner)


def _compile(steps: Sequence[Step], where: str):
    """Pieces of one cycle, its period, and the attitude/joints at the cycle's end.

    Each piece is a mapping keyed by the :class:`Pieces` field names (:func:`_pieces`
    turns the rows into its columns by the same names).
    """
    rows: list[dict[str, Any]] = []
    q = IDENTITY.copy()
    joints = np.zeros(2)
    t = 0
    if not steps:
        rows.append(dict(start_ns=0, end_ns=0, step=0, phase=PHASE_STOP, step_start_ns=0,
                         axis_v=AXES["z"], axis_i=AXES["z"], q_turn0=q, theta0=0.0,
                         rate0=0.0, accel=0.0, joint=INNER, joint_sign=1.0,
                         joints0=joints.copy(), inner_ratio=0.0, **NO_RIPPLE))
    for i, s in enumerate(steps):
        axis = _parse_axis(s.axis, f"{where}: steps[{i}].axis")
        if s.angle_deg < 0:  # a negative angle reverses the sense of the axis
            axis = -axis
        joint, sign = _joint_for(axis, q, s, f"{where}: steps[{i}].axis")
        axis_i = quat_rotate(quat_conj(q), axis)
        angle = abs(s.angle_deg) * DEG
        ratio = (s.inner_angle_deg or 0.0) * DEG / angle
        # what every piece of the step shares: the turn that follows its stop
        step = dict(step=i + 1, step_start_ns=t, axis_v=axis,
                    axis_i=np.where(np.abs(axis_i) < 1e-15, 0.0, axis_i), q_turn0=q.copy(),
                    joint=joint, joint_sign=sign, joints0=joints.copy())
        stop_ns = _ns(s.stop_s)
        if stop_ns > 0:
            rows.append(dict(step, start_ns=t, end_ns=t + stop_ns, phase=PHASE_STOP,
                             theta0=0.0, rate0=0.0, accel=0.0, inner_ratio=0.0, **NO_RIPPLE))
        t += stop_ns
        if ratio:    # a simultaneous turn has no fixed axis in IMU axes
            step["axis_i"] = np.full(3, np.nan)
        accel = None if s.accel_deg_s2 is None else s.accel_deg_s2 * DEG
        _, subs = _turn_profile(angle, s.rate_deg_s * DEG, accel)
        theta = 0.0
        for sub_ns, r0, a in subs:
            rows.append(dict(step, start_ns=t, end_ns=t + sub_ns, phase=PHASE_TURN,
                             theta0=theta, rate0=r0, accel=a, inner_ratio=ratio, **NO_RIPPLE))
            tau = sub_ns / NS
            theta = theta + r0 * tau + 0.5 * a * tau * tau
            t += sub_ns
        # land exactly on the commanded angle (no accumulation of rounding over cycles)
        q = quat_mul(quat_from_axis_angle(axis, angle), q)
        if ratio:
            q = quat_mul(q, quat_from_axis_angle(AXES["z"], ratio * angle))
            joints[INNER] += ratio * angle
        q = _snap(q)
        joints[joint] += sign * angle
    if steps and np.max(np.abs(q - IDENTITY)) > 1e-12:
        # a schedule that does not return to its start attitude would not be periodic:
        # the pieces of the next cycle would start from the wrong attitude.
        raise UserError(
            f"{where}: steps: the steps must bring the IMU block back to its start "
            f"attitude at the end of the cycle; they end at outer={joints[0] / DEG:g} deg, "
            f"inner={joints[1] / DEG:g} deg (allowed: each joint a multiple of 360 deg)")
    return _pieces(rows), t, q, joints


#: The ripple columns of a compiled piece (:mod:`rins_kinematics.servo` sets them).
NO_RIPPLE: dict[str, float] = {"ripple_amp": 0.0, "ripple_freq": 0.0, "ripple_phase": 0.0}

#: dtype of each :class:`Pieces` column that is not float.
_PIECE_INT = ("start_ns", "end_ns", "step", "phase", "step_start_ns", "joint")


def _pieces(rows: Sequence[Mapping[str, Any]]) -> Pieces:
    """The :class:`Pieces` of rows keyed by its field names (every row has every field)."""
    names = [f.name for f in fields(Pieces)]
    for r in rows:
        if set(r) != set(names):
            raise ValueError(f"a piece row needs exactly the fields {names}; got {sorted(r)}")
    return Pieces(**{name: np.array([r[name] for r in rows],
                                    dtype=np.int64 if name in _PIECE_INT else float)
                     for name in names})


def _joint_for(axis: NDArray, q: NDArray, s: Step, where: str) -> tuple[int, float]:
    """The joint that realises a turn about vehicle ``axis`` with the gimbal at ``q``, and
    the sign of its angle per turn angle."""
    inner_axis_v = quat_rotate(q, AXES["z"])
    if abs(abs(axis[0]) - 1.0) < 1e-12:
        return OUTER, float(np.sign(axis[0]))
    if abs(abs(float(inner_axis_v @ axis)) - 1.0) < 1e-9:
        return INNER, float(np.sign(inner_axis_v @ axis))
    raise UserError(
        f"{where}: {s.axis!r} cannot be realised by the gimbal at that point: a turn about "
        f"it needs the inner (yaw) axis along it, but the inner axis is along "
        f"{np.round(inner_axis_v, 6).tolist()} in the vehicle frame; allowed: a turn about "
        "vehicle x (E) or about the current inner axis")


def _snap(q: NDArray) -> NDArray:
    """Remove rounding from quaternions whose components are multiples of 1/2 or
    1/sqrt(2) (the attitudes reached by 90/180 deg turns), then normalise, with a
    canonical sign (scalar part > 0, or the first nonzero component > 0)."""
    out = q.copy()
    for c in (0.0, 0.5, 1.0, math.sqrt(0.5)):
        for sgn in (1.0, -1.0):
            close = np.abs(out - sgn * c) < 1e-12
            out[close] = sgn * c
    out = out / np.linalg.norm(out)
    return -out if out[3] < 0 or (out[3] == 0 and _first_nonzero_negative(out)) else out


def _first_nonzero_negative(q: NDArray) -> bool:
    nz = q[np.abs(q) > 0]
    return bool(nz.size and nz[0] < 0)


def yuan16(rate_deg_s: float = YUAN16_RATE_DEG_S, stop_s: float = YUAN16_STOP_S,
           accel_deg_s2: float | None = None) -> Schedule:
    """The 16-step sequence (Yuan et al. 2012; Kim et al. 2018 Fig. 1, Table 1).

    Each step: stop ``stop_s``, then 180 deg about the axis of :data:`YUAN16_AXES`
    at ``rate_deg_s`` (optionally with an acceleration limit). With the defaults turn
    k (1..16) runs over ``[45 k - 15, 45 k]`` s of each 720 s cycle.
    """
    return Schedule.from_steps("yuan16", [
        Step(axis=a, angle_deg=YUAN16_ANGLE_DEG, rate_deg_s=rate_deg_s, stop_s=stop_s,
             accel_deg_s2=accel_deg_s2, label=str(i + 1)) for i, a in enumerate(YUAN16_AXES)],
        where="turntable.sequence yuan16")


def none() -> Schedule:
    """No rotation: the gimbal is held at zero (a conventional strapdown INS)."""
    return Schedule("none", [])


#: Step order of ``yuan16-improved``: yuan16's steps 1-8, then 9-16 swapped in pairs
#: (the order of PSINS' dual-axis rotation demo), as 1-based yuan16 step numbers.
YUAN16_IMPROVED_ORDER: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 7, 8,
                                          10, 9, 12, 11, 14, 13, 16, 15)
#: ``single4``: four-position single-axis indexing about U (signed turn angles, deg).
SINGLE4_ANGLES_DEG: tuple[float, ...] = (180.0, 180.0, -180.0, -180.0)
#: ``dual8``: the eight-position dual-axis scheme, yuan16's first half (steps 1-8).
DUAL8_AXES: tuple[str, ...] = YUAN16_AXES[:8]


def _indexed(name: str, axes: Sequence[str], angles: Sequence[float], labels: Sequence[str],
             rate_deg_s: float, stop_s: float, accel_deg_s2: float | None) -> Schedule:
    """A built-in stop-then-turn schedule: one step per (axis, angle, label)."""
    return Schedule.from_steps(name, [
        Step(axis=a, angle_deg=ang, rate_deg_s=rate_deg_s, stop_s=stop_s,
             accel_deg_s2=accel_deg_s2, label=lab) for a, ang, lab in zip(axes, angles, labels)],
        where=f"turntable.sequence {name}")


def _joint_moves(schedule: Schedule) -> list[tuple[int, float]]:
    """``(joint, signed joint angle [deg])`` of each step of a compiled schedule."""
    p = schedule.pieces
    out = []
    for i, s in enumerate(schedule.steps):
        first = np.flatnonzero((p.step == i + 1) & (p.phase == PHASE_TURN))[0]
        out.append((int(p.joint[first]), float(p.joint_sign[first]) * abs(s.angle_deg)))
    return out


def _axes_for_joint_moves(moves: Sequence[tuple[int, float]]) -> list[tuple[str, float]]:
    """``(vehicle axis, signed angle)`` of each joint move, starting at gimbal zero: an outer
    move is about +E; an inner move about the inner axis ``Rx(outer) e_z`` where it points
    (outer a multiple of 90 deg, as in every built-in)."""
    outer = 0.0
    out = []
    for joint, angle in moves:
        if joint == OUTER:
            out.append(("+E", angle))
            outer += angle
            continue
        c, s = round(math.cos(outer * DEG)), round(math.sin(outer * DEG))
        axis = {(1, 0): "+U", (-1, 0): "-U", (0, 1): "-N", (0, -1): "+N"}[(c, s)]
        out.append((axis, angle))
    return out


def yuan16_improved(rate_deg_s: float = YUAN16_RATE_DEG_S, stop_s: float = YUAN16_STOP_S,
                    accel_deg_s2: float | None = None) -> Schedule:
    """yuan16 with steps 9-16 in the order 10, 9, 12, 11, 14, 13, 16, 15.

    Each step keeps its *joint move* (which joint, by how much in which sense) from
    yuan16; only the order of steps 9-16 changes (swapped in pairs, as PSINS' dual-axis
    demo does), so each joint still turns by 0 net over the cycle. Labels keep yuan16's
    step numbers; the vehicle axes follow from the gimbal attitude at each step.
    """
    moves = _joint_moves(yuan16(rate_deg_s, stop_s, accel_deg_s2))
    axes = _axes_for_joint_moves([moves[k - 1] for k in YUAN16_IMPROVED_ORDER])
    # written as yuan16 is: the sense in the axis sign, the angle positive
    flip = {"+": "-", "-": "+"}
    axes = [(a if g > 0 else flip[a[0]] + a[1], abs(g)) for a, g in axes]
    return _indexed("yuan16-improved", [a for a, _ in axes], [g for _, g in axes],
                    [str(k) for k in YUAN16_IMPROVED_ORDER], rate_deg_s, stop_s, accel_deg_s2)


def single4(rate_deg_s: float = YUAN16_RATE_DEG_S, stop_s: float = YUAN16_STOP_S,
            accel_deg_s2: float | None = None) -> Schedule:
    """Single-axis four-position indexing about U: +180, +180, -180, -180 deg, each
    after a stop (inner joint 0 -> 180 -> 360 -> 180 -> 0 deg)."""
    return _indexed("single4", ["+U"] * 4, SINGLE4_ANGLES_DEG, ["1", "2", "3", "4"],
                    rate_deg_s, stop_s, accel_deg_s2)


def single_continuous(rate_deg_s: float = YUAN16_RATE_DEG_S, stop_s: float = YUAN16_STOP_S,
                      accel_deg_s2: float | None = None) -> Schedule:
    """Continuous rotation about U at ``rate_deg_s``, reversing every revolution:
    +360 deg then -360 deg with no stop (``stop_s`` is not used)."""
    del stop_s  # continuous: no stops
    return _indexed("single-continuous", ["+U", "+U"], (360.0, -360.0), ["+rev", "-rev"],
                    rate_deg_s, 0.0, accel_deg_s2)


def dual8(rate_deg_s: float = YUAN16_RATE_DEG_S, stop_s: float = YUAN16_STOP_S,
          accel_deg_s2: float | None = None) -> Schedule:
    """The eight-position dual-axis scheme: yuan16's steps 1-8 (+U +E -U -E -E -U +E +U).

    Every stop attitude A, B and the two upside-down ones twice, each axis turned twice
    in each sense, zero cycle mean attitude in half yuan16's cycle; what it lacks is the
    reversed half that cancels the first moment (docs/gimbal.md).
    """
    return _indexed("dual8", DUAL8_AXES, [YUAN16_ANGLE_DEG] * 8,
                    [str(i + 1) for i in range(8)], rate_deg_s, stop_s, accel_deg_s2)


#: Built-in schedules with one line each (``./rins scenarios``).
BUILTIN: dict[str, str] = {
    "yuan16": "16-step dual-axis indexing (Yuan 2012 / Kim 2018): 180 deg turns about U and E, "
              "30 s stops, 12 deg/s, 720 s cycle",
    "none": "no rotation: the IMU block is held at gimbal zero (attitude A)",
    "yuan16-improved": "yuan16 with steps 9-16 reordered 10,9,12,11,14,13,16,15 (PSINS' "
                       "dual-axis demo), 720 s cycle",
    "single4": "single-axis four-position indexing about U: +180, +180, -180, -180 deg with "
               "stops, 180 s cycle",
    "single-continuous": "continuous rotation about U at turntable.rate_deg_s, reversing "
                         "every revolution (no stops), 60 s cycle",
    "dual8": "eight-position dual-axis indexing: yuan16's steps 1-8, 360 s cycle",
    "dual-continuous": "both axes turning at once: outer 1 rev while inner 2 revs, then both "
                       "reversed (simultaneous two-axis steps), 60 s cycle",
}

#: Inner joint revolutions per outer revolution of ``dual-continuous``.
DUAL_CONTINUOUS_INNER_PER_OUTER: float = 2.0


def dual_continuous(rate_deg_s: float = YUAN16_RATE_DEG_S, stop_s: float = YUAN16_STOP_S,
                    accel_deg_s2: float | None = None) -> Schedule:
    """Both joints turning at once: the outer joint one revolution at ``rate_deg_s``
    while the inner joint turns two (twice the rate), then both reversed; no stops
    (``stop_s`` is not used). Simultaneous two-axis steps (``inner_angle_deg``)."""
    del stop_s  # continuous: no stops
    inner = 360.0 * DUAL_CONTINUOUS_INNER_PER_OUTER
    return Schedule.from_steps("dual-continuous", [
        Step(axis="+E", angle_deg=360.0, rate_deg_s=rate_deg_s, stop_s=0.0,
             accel_deg_s2=accel_deg_s2, label="+rev", inner_angle_deg=inner),
        Step(axis="+E", angle_deg=-360.0, rate_deg_s=rate_deg_s, stop_s=0.0,
             accel_deg_s2=accel_deg_s2, label="-rev", inner_angle_deg=-inner)],
        where="turntable.sequence dual-continuous")


#: The built-ins' constructors, each taking ``(rate_deg_s, stop_s, accel_deg_s2)``.
_BUILDERS = {"yuan16": yuan16, "yuan16-improved": yuan16_improved, "single4": single4,
             "single-continuous": single_continuous, "dual8": dual8,
             "dual-continuous": dual_continuous}


def builtin(name: str, rate_deg_s: float = YUAN16_RATE_DEG_S, stop_s: float = YUAN16_STOP_S,
            accel_deg_s2: float | None = None) -> Schedule:
    """A built-in schedule by name (see :data:`BUILTIN`).

    ``rate_deg_s``, ``stop_s`` and ``accel_deg_s2`` apply to every built-in with turns
    (the continuous ones have no stops); ``none`` has no turns.
    """
    if name in _BUILDERS:
        return _BUILDERS[name](rate_deg_s, stop_s, accel_deg_s2)
    if name == "none":
        return none()
    raise UserError(f"turntable.sequence: {name!r} is not a known sequence; allowed: "
                    + ", ".join(BUILTIN) + ", or a schedule YAML file (*.yaml)")


def loads(text: str, where: str = "schedule", name: str = "custom") -> Schedule:
    """Schedule from YAML text.

    Format::

        name: my-scheme            # optional (default ``name``)
        description: "one line"    # optional
        steps:                     # one cycle; must return to the start attitude
          - {label: "1", axis: +U, angle_deg: 180, rate_deg_s: 12, stop_s: 30}
          - {axis: +E, angle_deg: 180, rate_deg_s: 12, stop_s: 30, accel_deg_s2: 6}

    ``where`` names the source in error messages (``{where}: steps[1].rate_deg_s: ...``).
    """
    data = load_strict(text, where)
    if not isinstance(data, Mapping) or "steps" not in data:
        raise UserError(f"{where}: steps: missing; expected a mapping with 'steps' (a list of "
                        "steps) and optionally 'name' and 'description'")
    extra = set(data) - set(SCHEDULE_KEYS)
    if extra:
        raise UserError(f"{where}: unknown key {sorted(map(str, extra))[0]!r}; allowed: "
                        + ", ".join(SCHEDULE_KEYS))
    steps = data["steps"]
    if not isinstance(steps, list) or not steps:
        raise UserError(f"{where}: steps: {steps!r} is not allowed; expected a non-empty list "
                        "of steps")
    desc = data.get("description") or ""
    if not isinstance(desc, str):
        raise UserError(f"{where}: description: {desc!r} is not allowed; expected a string")
    return Schedule.from_steps(str(data.get("name") or name), steps, where=where,
                               description=desc)


def schedule_dirs(prefixes: Sequence[str | Path] | None = None) -> list[Path]:
    """Directories searched for a schedule given by bare file name, in order.

    ``share/rins_kinematics/config`` under every install prefix (the colcon install), then
    this package's source ``config/`` directory. ``prefixes``: the install prefixes
    (``RuntimeOptions.ament_prefixes``); None: this process's ``$AMENT_PREFIX_PATH``,
    through :func:`rins_common.options.ament_prefixes` (the one reader of the environment).
    """
    if prefixes is None:
        prefixes = ament_prefixes()
    dirs = [Path(prefix) / "share" / "rins_kinematics" / "config" for prefix in prefixes]
    dirs.append(Path(__file__).resolve().parents[1] / "config")
    return dirs


def find_schedule_file(path: str | Path) -> Path:
    """The file a ``turntable.sequence`` value names.

    A path that exists (absolute, or relative to the current directory) is used as it
    is; a bare file name that does not is looked up in :func:`schedule_dirs` (the
    installed examples). Otherwise the path is returned unchanged (reading it fails
    with a clear message).
    """
    p = Path(path)
    if p.exists() or p.parent != Path("."):
        return p
    for d in schedule_dirs():
        if (d / p).is_file():
            return d / p
    return p


def load(path: str | Path, where: str | None = None) -> Schedule:
    """Schedule from a YAML file (see :func:`loads`); its name defaults to the file stem.

    A bare file name is also looked up among the installed examples
    (:func:`find_schedule_file`).
    """
    where = where or f"schedule file {str(path)!r}"
    p = find_schedule_file(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise UserError(f"{where}: cannot be read ({exc.strerror}); allowed: a built-in "
                        "sequence (" + ", ".join(BUILTIN) + "), a YAML file path, or one of "
                        + ", ".join(examples()) + " (installed examples)") from None
    return loads(text, where=where, name=p.stem)


def examples() -> dict[str, str]:
    """Example schedule files shipped with the package: file name -> description."""
    out: dict[str, str] = {}
    for d in reversed(schedule_dirs()):   # installed copies win over the source tree
        if d.is_dir():
            for f in sorted(d.glob("*.yaml")):
                try:
                    data = yaml.safe_load(f.read_text()) or {}
                except (OSError, yaml.YAMLError):
                    continue
                if isinstance(data, Mapping) and "steps" in data:
                    out[f.name] = str(data.get("description", ""))
    return dict(sorted(out.items()))


__all__ = ["Step", "Schedule", "GimbalSample", "Pieces", "yuan16", "none", "builtin", "load",
           "yuan16_improved", "single4", "single_continuous", "dual8", "dual_continuous",
           "YUAN16_IMPROVED_ORDER", "SINGLE4_ANGLES_DEG", "DUAL8_AXES",
           "DUAL_CONTINUOUS_INNER_PER_OUTER",
           "loads", "BUILTIN", "YUAN16_AXES", "YUAN16_ANGLE_DEG", "YUAN16_RATE_DEG_S",
           "YUAN16_STOP_S", "PHASE_STOP", "PHASE_TURN", "OUTER", "INNER",
           "JOINT_NAMES", "STEP_KEYS_REQUIRED", "STEP_KEYS_OPTIONAL", "SCHEDULE_KEYS",
           "examples", "find_schedule_file", "schedule_dirs"]
