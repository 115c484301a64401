"""Servo errors of the gimbal: the schedule the joints really follow (ROS-free).

The turntable commands the nominal schedule (:mod:`rins_kinematics.schedule`); its servo
loops follow it with errors. Two deterministic ones are modelled, each by a *servo
schedule*: the same steps and timing, with pieces whose angles are the joints' actual
motion. The truth (the block's real rate and specific force) and the encoders (which
measure the actual joint angles) both use it; the INS sees it only through the encoder
readings and its own increments.

Stop settling error (``turntable.servo.settling_arcsec``, ``turntable.servo.seed``)
    Each turn ends off its commanded angle: the joint that turns in step ``k`` settles at
    its commanded angle plus ``e_k`` and holds there, so the stops that follow (and the
    other joint's next turn) start from the offset attitude. A turn therefore covers its
    commanded angle plus ``e_k - e_prev`` (``e_prev`` the offset the same joint was left
    at), with its rate profile scaled by ``1 + sign (e_k - e_prev) / angle`` and its timing
    kept. ``e_k`` are drawn once, ``N(0, settling)`` from the seed, one per step of the
    cycle, and repeat every cycle (a repeatable, attitude-dependent servo error: the same
    position is reached the same way each cycle), so the truth stays periodic in the
    cycle and the one-cycle tables of the truth and of the encoder readings still apply.
    :func:`servo_schedule` also takes an explicit list. The run therefore starts with the
    joints at the offsets the cycle's last turns leave (:func:`start_rotation`): the INS is
    given that gimbal attitude at t = 0 (``BatchEngine.gimbal0``, the INS node's
    ``initial_gimbal.rotvec_rad``).

Rate ripple (``turntable.servo.ripple_percent``, ``ripple_cycles_per_turn``, ``ripple_phase_deg``)
    During each turn the rate carries ``r w_c sin(2 pi n u + phi)``, ``u`` the fraction of
    the turn elapsed, ``w_c`` the turn's cruise rate, ``n`` a whole number of ripple
    cycles per turn: the turn angle gains ``A (cos(phi) - cos(2 pi n u + phi))`` with
    ``A = r w_c T / (2 pi n)``, zero at both ends, so each turn still ends on its angle.
    For the constant-rate turns of the paper the rate is ``rate (1 + r sin(...))``. The
    angle is then not a polynomial in time: :class:`rins_kinematics.schedule.Pieces`
    carries the term (``ripple_*`` columns) and the truths integrate it exactly
    (Gauss-Legendre panels, :mod:`rins_kinematics.truth`).

Neither is modelled with simultaneous two-axis turns (refused). With the gimbal held (``turntable.sequence: none``)
there are no turns and the servo schedule *is* the held one.
"""
from __future__ import annotations

import copy
import math
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common.errors import UserError
from rins_common.rotation import quat_conj, quat_from_axis_angle, quat_mul, quat_rotate
from rins_common.units import NS
from rins_kinematics.schedule import AXES, INNER, OUTER, PHASE_TURN, Schedule


def settling_offsets(n_steps: int, sigma_rad: float, seed: int) -> NDArray:
    """Per-step settling offsets [rad], (n_steps,): ``N(0, sigma_rad)`` from ``seed``
    (``numpy.random.default_rng``); zeros when ``sigma_rad`` is 0."""
    if sigma_rad == 0.0:
        return np.zeros(n_steps)
    return np.random.default_rng(seed).standard_normal(n_steps) * sigma_rad


class ServoSchedule(Schedule):
    """A :class:`Schedule` whose pieces are the joints' actual motion (build with
    :func:`servo_schedule`). ``commanded`` is the nominal schedule; ``settling_rad`` (K,)
    the per-step offsets; ``ripple`` ``(fraction, cycles per turn, phase [rad])``."""

    commanded: Schedule
    settling_rad: NDArray
    ripple: tuple[float, int, float]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ServoSchedule):
            return False
        return (self.commanded == other.commanded and self.ripple == other.ripple
                and np.array_equal(self.settling_rad, other.settling_rad))

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return (f"ServoSchedule({self.name!r}, settling rms "
                f"{float(np.sqrt(np.mean(self.settling_rad ** 2))):.3g} rad, ripple "
                f"{self.ripple[0]:g} x {self.ripple[1]} per turn)")

    def summary(self) -> str:
        return self.commanded.summary() + " (with servo errors)"


def servo_schedule(schedule: Schedule, settling_rad: ArrayLike | None = None,
                   ripple_fraction: float = 0.0, ripple_cycles: int = 1,
                   ripple_phase_rad: float = 0.0, where: str = "turntable.servo") -> Schedule:
    """The schedule the joints follow when the servo settles off and ripples.

    Parameters
    ----------
    schedule : Schedule
        The commanded schedule.
    settling_rad : (K,) array_like, optional
        Offset of the moving joint at the end of each of the K steps' turns [rad]
        (:func:`settling_offsets`); None: none.
    ripple_fraction : float
        Rate ripple amplitude relative to the turn's cruise rate (0.01 = 1 %).
    ripple_cycles : int
        Whole ripple cycles per turn, >= 1.
    ripple_phase_rad : float
        Phase of the ripple at the start of each turn [rad].
    where : str
        Key prefix for error messages.

    Returns
    -------
    Schedule
        ``schedule`` itself when there is nothing to apply (no turns, every term zero: the
        results are then bit for bit the nominal ones), else a :class:`ServoSchedule`.
    """
    k = len(schedule.steps)
    e = np.zeros(k) if settling_rad is None else np.asarray(settling_rad, dtype=float)
    if e.shape != (k,):
        raise ValueError(f"settling_rad: expected {k} offsets (one per step), got {e.shape}")
    if k == 0 or (not np.any(e) and ripple_fraction == 0.0):
        return schedule
    if np.any(schedule.pieces.inner_ratio != 0.0):
        raise UserError(f"{where}.settling_arcsec, {where}.ripple_percent: nonzero is not "
                        f"allowed with turntable.sequence {schedule.name!r} (servo errors of "
                        "simultaneous two-axis turns are not modelled); allowed: 0, or a "
                        "sequence of single-axis turns")
    if isinstance(ripple_cycles, bool) or int(ripple_cycles) != ripple_cycles \
            or ripple_cycles < 1:
        raise UserError(f"{where}.ripple_cycles_per_turn: {ripple_cycles!r} is not allowed; "
                        "expected an integer >= 1")
    cols = _settled_columns(schedule, e)
    if ripple_fraction:
        _add_ripple(schedule, cols, float(ripple_fraction), int(ripple_cycles),
                    float(ripple_phase_rad))
    out = copy.copy(schedule)
    out.__class__ = ServoSchedule
    out.pieces = replace(schedule.pieces, **cols)
    out.commanded = schedule
    out.settling_rad = e.copy()
    out.ripple = (float(ripple_fraction), int(ripple_cycles), float(ripple_phase_rad))
    return out


def _step_joints(schedule: Schedule) -> tuple[NDArray, NDArray, NDArray]:
    """Joint, joint sign and turn angle [rad] (> 0) of each step, (K,) each."""
    p = schedule.pieces
    joint, sign, angle = [], [], []
    for i in range(len(schedule.steps)):
        turn = np.flatnonzero((p.step == i + 1) & (p.phase == PHASE_TURN))
        last = turn[-1]
        dur = (p.end_ns[last] - p.start_ns[last]) / NS
        joint.append(int(p.joint[turn[0]]))
        sign.append(float(p.joint_sign[turn[0]]))
        angle.append(float(p.theta0[last] + p.rate0[last] * dur
                           + 0.5 * p.accel[last] * dur * dur))
    return np.array(joint), np.array(sign), np.array(angle)


def _settled_columns(schedule: Schedule, e: NDArray) -> dict[str, NDArray]:
    """Piece columns with the settling offsets ``e`` (K,) [rad] applied.

    The offsets ``d`` (outer, inner) the joints hold at the start of step k are those of
    each joint's latest turn (of the previous cycle for its first one); with
    ``Rx(o + do) Rz(i + di) = Rx(do) Rx(o) Rz(i) Rz(di)`` the reference attitude is the
    nominal one between the two offset rotations and an inner turn's vehicle axis is the
    nominal one turned by ``Rx(do)``.
    """
    p = schedule.pieces
    joint, sign, angle = _step_joints(schedule)
    held = np.zeros(2)
    for j in (OUTER, INNER):      # left by the joint's last turn of the cycle
        mine = np.flatnonzero(joint == j)
        if len(mine):
            held[j] = e[mine[-1]]
    d_step = np.empty((len(e), 2))
    scale = np.empty(len(e))
    for s in range(len(e)):
        d_step[s] = held
        j = joint[s]
        scale[s] = 1.0 + sign[s] * (e[s] - held[j]) / angle[s]
        held[j] = e[s]
    d = d_step[p.step - 1]                                  # (P, 2) held at the step start
    rx = quat_from_axis_angle(AXES["x"], d[:, OUTER])
    rz = quat_from_axis_angle(AXES["z"], d[:, INNER])
    q0 = quat_mul(quat_mul(rx, p.q_turn0), rz)
    axis_v = np.where((p.joint == INNER)[:, None], quat_rotate(rx, p.axis_v), p.axis_v)
    axis_i = quat_rotate(quat_conj(q0), axis_v)
    c = np.where(p.phase == PHASE_TURN, scale[p.step - 1], 1.0)
    return dict(q_turn0=q0, axis_v=axis_v, axis_i=np.where(np.abs(axis_i) < 1e-15, 0.0, axis_i),
                joints0=p.joints0 + d, theta0=p.theta0 * c, rate0=p.rate0 * c, accel=p.accel * c)


def _add_ripple(schedule: Schedule, cols: dict[str, NDArray], fraction: float, cycles: int,
                phase: float) -> None:
    """Set the ripple columns of every turn piece (``cols`` updated in place)."""
    p = schedule.pieces
    amp = np.zeros(len(p.start_ns))
    freq = np.zeros_like(amp)
    ph = np.zeros_like(amp)
    theta0 = cols["theta0"].copy()
    for i in range(len(schedule.steps)):
        turn = np.flatnonzero((p.step == i + 1) & (p.phase == PHASE_TURN))
        t_start = int(p.start_ns[turn[0]])
        dur = (p.end_ns[turn] - p.start_ns[turn]) / NS
        span = (int(p.end_ns[turn[-1]]) - t_start) / NS
        cruise = float(np.max(np.maximum(np.abs(cols["rate0"][turn]),
                                         np.abs(cols["rate0"][turn] + cols["accel"][turn] * dur))))
        w = 2.0 * math.pi * cycles / span
        a = fraction * cruise / w
        amp[turn] = a
        freq[turn] = w
        ph[turn] = w * (p.start_ns[turn] - t_start) / NS + phase
        theta0[turn] += a * math.cos(phase)
    cols.update(ripple_amp=amp, ripple_freq=freq, ripple_phase=ph, theta0=theta0)


def start_rotation(schedule: Schedule) -> NDArray | None:
    """``rot_vehicle_imu`` (4,) where the joints of a servo schedule start the run (t = 0: the
    offsets the cycle's last turns leave, the cycle being periodic), or None when they
    start at zero (every other schedule). An INS started from the true state
    (``ins.alignment: truth``) starts its block there."""
    if not isinstance(schedule, ServoSchedule):
        return None
    q = schedule.rot_vehicle_imu(np.zeros(1, dtype=np.int64))[0]
    return None if np.array_equal(np.abs(q), [0.0, 0.0, 0.0, 1.0]) else q


def commanded_offsets(schedule: Schedule, t_ns: ArrayLike) -> NDArray:
    """Actual minus commanded joint angles [rad] at ``t_ns``, (N, 2) (outer, inner): zero
    for a schedule without servo errors."""
    if not isinstance(schedule, ServoSchedule):
        return np.zeros((len(np.atleast_1d(t_ns)), 2))
    return schedule.state(t_ns).angles_rad - schedule.commanded.state(t_ns).angles_rad


__all__ = ["ServoSchedule", "servo_schedule", "settling_offsets", "commanded_offsets",
           "start_rotation"]
