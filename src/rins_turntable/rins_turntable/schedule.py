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
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray

from rins_common.errors import UserError
from rins_common.rotation import IDENTITY, quat_conj, quat_from_axis_angle, quat_mul, quat_rotate
from rins_common.units import DEG, NS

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

OUTER: int = 0
INNER: int = 1


@dataclass(frozen=True)
class Step:
    """One stop-then-turn step.

    Parameters
    ----------
    axis : str
        Signed vehicle axis of the turn: ``+U``, ``-E``, ``+x``... (sign mandatory).
    angle_deg : float
        Turn angle [deg], > 0 (the sense is the axis sign).
    rate_deg_s : float
        Turn rate [deg/s], > 0 (peak rate with an acceleration limit).
    stop_s : float
        Stop before the turn [s], >= 0.
    accel_deg_s2 : float or None
        Angular acceleration limit [deg/s^2]; None for constant-rate turns (the paper).
    label : str
        Name of the step (``"1"``..``"16"`` for yuan16).
    """

    axis: str
    angle_deg: float = 180.0
    rate_deg_s: float = 12.0
    stop_s: float = 30.0
    accel_deg_s2: float | None = None
    label: str = ""

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"label": self.label, "axis": self.axis,
                             "angle_deg": self.angle_deg, "rate_deg_s": self.rate_deg_s,
                             "stop_s": self.stop_s}
        if self.accel_deg_s2 is not None:
            d["accel_deg_s2"] = self.accel_deg_s2
        return d


@dataclass(frozen=True)
class Pieces:
    """A compiled cycle: smooth pieces, arrays of length P (one row per piece).

    Within piece p and local time ``tau`` [s] the turn angle about ``axis_v[p]`` is
    ``theta0 + rate0 tau + accel tau^2 / 2`` [rad] measured from the start of the
    turn, and ``rot_vehicle_imu = R(axis_v, theta) * q_turn0``.
    """

    start_ns: NDArray   # (P,) int64, offset within the cycle
    end_ns: NDArray     # (P,) int64
    step: NDArray       # (P,) int, 1-based step number (0 for the empty schedule)
    phase: NDArray      # (P,) PHASE_STOP | PHASE_TURN
    step_start_ns: NDArray  # (P,) int64, start of the step (its stop) within the cycle
    axis_v: NDArray     # (P, 3) turn axis in the vehicle frame (unit, signed)
    q_turn0: NDArray    # (P, 4) rot_vehicle_imu at the start of the turn (or the stop)
    theta0: NDArray     # (P,) rad at piece start
    rate0: NDArray      # (P,) rad/s at piece start (>= 0: sense is in axis_v)
    accel: NDArray      # (P,) rad/s^2 within the piece
    joint: NDArray      # (P,) OUTER | INNER: the joint that moves
    joint_sign: NDArray  # (P,) +1/-1: d(joint angle)/d(theta)
    joints0: NDArray    # (P, 2) outer, inner joint angles at the start of the turn [rad]


@dataclass(frozen=True)
class GimbalSample:
    """Gimbal state at N times (arrays of length N)."""

    t_ns: NDArray          # (N,) int64
    cycle: NDArray         # (N,) completed cycles
    step: NDArray          # (N,) 1-based step
    phase: NDArray         # (N,) PHASE_STOP | PHASE_TURN
    time_in_step_s: NDArray  # (N,)
    angles_rad: NDArray    # (N, 2) outer, inner joint angles (unwrapped)
    rates_rad_s: NDArray   # (N, 2) outer, inner joint rates
    rot_vehicle_imu: NDArray  # (N, 4) quaternion, IMU -> vehicle
    omega_vi_i: NDArray    # (N, 3) rate of the IMU block relative to the vehicle, IMU axes [rad/s]


def _ns(seconds: float) -> int:
    return int(round(seconds * NS))


def _turn_profile(angle: float, rate: float, accel: float | None) -> tuple[int, list]:
    """Integer-ns duration and sub-pieces ``(dur_ns, rate0, accel)`` of one turn.

    The profile is adjusted to the ns-rounded duration so that the angle is exact.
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
        if 2 * ta_ns >= dur:      # degenerate after rounding: fall back to a triangle
            return _triangle(angle, dur)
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


def _parse_axis(axis: str, where: str) -> NDArray:
    if not isinstance(axis, str) or len(axis) != 2 or axis[0] not in "+-" or axis[1] not in AXES:
        raise UserError(f"{where}.axis: {axis!r} is not allowed; expected a signed vehicle axis "
                        "such as +U, -E, +x (axes E, N, U or x, y, z)")
    return AXES[axis[1]] * (1.0 if axis[0] == "+" else -1.0)


class Schedule:
    """A compiled, periodic indexing schedule.

    Build with :func:`builtin`, :meth:`from_steps` or :func:`load`.
    """

    def __init__(self, name: str, steps: Sequence[Step]):
        self.name = name
        self.steps: tuple[Step, ...] = tuple(steps)
        self.pieces, self.cycle_ns, self.end_q, self.end_joints = _compile(self.steps)

    # -- construction -----------------------------------------------------------------
    @classmethod
    def from_steps(cls, name: str, steps: Iterable[Step | Mapping[str, Any]],
                   where: str = "turntable.schedule") -> "Schedule":
        """Validated schedule from :class:`Step` objects or their mappings (YAML)."""
        return cls(name, [_validate_step(s, f"{where}[{i}]", i + 1) for i, s in enumerate(steps)])

    def to_yaml(self) -> str:
        """YAML text that :func:`loads` turns back into the same schedule."""
        return yaml.safe_dump({"name": self.name, "steps": [s.to_dict() for s in self.steps]},
                              sort_keys=False)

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

        A time exactly on a boundary belongs to the later piece.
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
        q = quat_mul(quat_from_axis_angle(p.axis_v[idx], theta), p.q_turn0[idx])
        return theta, rate, q

    def state(self, t_ns: ArrayLike) -> GimbalSample:
        """Gimbal state at the times ``t_ns`` (int64 ns), vectorised."""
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
        axis_i = quat_rotate(quat_conj(p.q_turn0[idx]), p.axis_v[idx])
        omega_vi_i = axis_i * rate[:, None]
        off = (t - cycle * self.cycle_ns) if self.cycle_ns else t
        return GimbalSample(
            t_ns=t, cycle=cycle, step=p.step[idx], phase=p.phase[idx],
            time_in_step_s=(off - p.step_start_ns[idx]) / NS, angles_rad=joints,
            rates_rad_s=rates, rot_vehicle_imu=q, omega_vi_i=omega_vi_i)

    def rot_vehicle_imu(self, t_ns: ArrayLike) -> NDArray:
        """``rot_vehicle_imu`` quaternions (N, 4) at the times ``t_ns``."""
        _, idx, tau = self.locate(np.atleast_1d(np.asarray(t_ns, dtype=np.int64)))
        return self.eval_pieces(idx, tau)[2]

    def relative_rotation(self, t0_ns: ArrayLike, t1_ns: ArrayLike) -> NDArray:
        """Rotation of the IMU block relative to the vehicle from ``t0`` to ``t1``.

        Returns ``q_{imu(t0) imu(t1)} = rot_vehicle_imu(t0)^-1 * rot_vehicle_imu(t1)``
        (maps IMU-frame vectors at t1 into IMU axes at t0), shape (N, 4).
        """
        return quat_mul(quat_conj(self.rot_vehicle_imu(t0_ns)), self.rot_vehicle_imu(t1_ns))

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


def _validate_step(s: Step | Mapping[str, Any], where: str, number: int) -> Step:
    if isinstance(s, Step):
        d = s.to_dict()
    elif isinstance(s, Mapping):
        d = dict(s)
    else:
        raise UserError(f"{where}: {s!r} is not a step; expected a mapping with keys "
                        "axis, angle_deg, rate_deg_s, stop_s[, accel_deg_s2, label]")
    allowed = {"label", "axis", "angle_deg", "rate_deg_s", "stop_s", "accel_deg_s2"}
    for k in d:
        if k not in allowed:
            raise UserError(f"{where}: unknown step key {k!r}; allowed: " + ", ".join(sorted(allowed)))
    if "axis" not in d:
        raise UserError(f"{where}: a step needs an 'axis' (e.g. +U, -E)")
    _parse_axis(d["axis"], where)

    def num(key: str, default: float | None, positive: bool, allow_zero: bool = False):
        v = d.get(key, default)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise UserError(f"{where}.{key}: {v!r} is not allowed; expected a finite number"
                            + (" > 0" if positive and not allow_zero else " >= 0"))
        if v < 0 or (v == 0 and not allow_zero):
            raise UserError(f"{where}.{key}: {v!r} is not allowed; expected a finite number"
                            + (" >= 0" if allow_zero else " > 0"))
        return float(v)

    angle = num("angle_deg", 180.0, True)
    rate = num("rate_deg_s", 12.0, True)
    stop = num("stop_s", 30.0, True, allow_zero=True)
    accel = num("accel_deg_s2", None, True)
    if angle > 3600.0:
        raise UserError(f"{where}.angle_deg: {angle!r} is not allowed; expected 0 < angle <= 3600")
    label = str(d.get("label") or number)
    return Step(axis=d["axis"], angle_deg=angle, rate_deg_s=rate, stop_s=stop,
                accel_deg_s2=accel, label=label)


def _compile(steps: Sequence[Step]):
    """Pieces of one cycle, its period, and the attitude/joints at the cycle's end."""
    rows: list[tuple] = []
    q = IDENTITY.copy()
    joints = np.zeros(2)
    t = 0
    if not steps:
        rows.append((0, 0, 0, PHASE_STOP, 0, np.array([0.0, 0.0, 1.0]), q, 0.0, 0.0, 0.0,
                     INNER, 1.0, joints.copy()))
    for number, s in enumerate(steps, start=1):
        axis = _parse_axis(s.axis, f"step {s.label or number}")
        step_start = t
        stop_ns = _ns(s.stop_s)
        # which joint realises a turn about this vehicle axis?
        inner_axis_v = quat_rotate(q, np.array([0.0, 0.0, 1.0]))
        if abs(abs(axis[0]) - 1.0) < 1e-12:
            joint, sign = OUTER, float(np.sign(axis[0]))
        elif abs(abs(float(inner_axis_v @ axis)) - 1.0) < 1e-9:
            joint, sign = INNER, float(np.sign(inner_axis_v @ axis))
        else:
            raise UserError(
                f"turntable schedule step {s.label or number}: a turn about {s.axis} needs the "
                "inner (yaw) axis along it, but at that point the inner axis is along "
                f"{np.round(inner_axis_v, 6).tolist()} in the vehicle frame; allowed: a turn "
                "about vehicle x (E) or about the current inner axis")
        if stop_ns > 0:
            rows.append((step_start, step_start + stop_ns, number, PHASE_STOP, step_start,
                         axis, q.copy(), 0.0, 0.0, 0.0, joint, sign, joints.copy()))
        t = step_start + stop_ns
        angle = s.angle_deg * DEG
        accel = None if s.accel_deg_s2 is None else s.accel_deg_s2 * DEG
        dur, subs = _turn_profile(angle, s.rate_deg_s * DEG, accel)
        theta = 0.0
        for sub_ns, r0, a in subs:
            rows.append((t, t + sub_ns, number, PHASE_TURN, step_start, axis, q.copy(),
                         theta, r0, a, joint, sign, joints.copy()))
            tau = sub_ns / NS
            theta = theta + r0 * tau + 0.5 * a * tau * tau
            t += sub_ns
        # land exactly on the commanded angle (no accumulation of rounding over cycles)
        q = quat_mul(quat_from_axis_angle(axis, angle), q)
        q = _snap(q)
        joints[joint] += sign * angle
    cycle_ns = t
    cols = list(zip(*rows))
    pieces = Pieces(
        start_ns=np.array(cols[0], dtype=np.int64), end_ns=np.array(cols[1], dtype=np.int64),
        step=np.array(cols[2], dtype=np.int64), phase=np.array(cols[3], dtype=np.int64),
        step_start_ns=np.array(cols[4], dtype=np.int64), axis_v=np.array(cols[5]),
        q_turn0=np.array(cols[6]), theta0=np.array(cols[7], dtype=float),
        rate0=np.array(cols[8], dtype=float), accel=np.array(cols[9], dtype=float),
        joint=np.array(cols[10], dtype=np.int64), joint_sign=np.array(cols[11], dtype=float),
        joints0=np.array(cols[12]))
    if steps and np.max(np.abs(_snap(q) - IDENTITY)) > 1e-12:
        # a schedule that does not return to its start attitude would not be periodic:
        # the pieces of the next cycle would start from the wrong attitude.
        raise UserError(
            "turntable schedule: the steps must bring the IMU block back to its start "
            f"attitude at the end of the cycle; they end at outer={joints[0] / DEG:g} deg, "
            f"inner={joints[1] / DEG:g} deg (allowed: multiples of 360 deg)")
    return pieces, cycle_ns, q, joints


def _snap(q: NDArray) -> NDArray:
    """Remove rounding from quaternions whose components are multiples of 1/2 or
    1/sqrt(2) (the attitudes reached by 90/180 deg turns), then normalise."""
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


def yuan16(rate_deg_s: float = 12.0, stop_s: float = 30.0,
           accel_deg_s2: float | None = None) -> Schedule:
    """The 16-step sequence (Yuan et al. 2012; Kim et al. 2018 Fig. 1, Table 1)."""
    return Schedule.from_steps("yuan16", [
        Step(axis=a, angle_deg=180.0, rate_deg_s=rate_deg_s, stop_s=stop_s,
             accel_deg_s2=accel_deg_s2, label=str(i + 1)) for i, a in enumerate(YUAN16_AXES)])


def none() -> Schedule:
    """No rotation: the gimbal is held at zero (a conventional strapdown INS)."""
    return Schedule("none", [])


#: Built-in schedules with one line each (``./rins scenarios``).
BUILTIN: dict[str, str] = {
    "yuan16": "16-step dual-axis indexing (Yuan 2012 / Kim 2018): 180 deg turns about U and E, "
              "30 s stops, 12 deg/s, 720 s cycle",
    "none": "no rotation: the IMU block is held at gimbal zero (attitude A)",
}


def builtin(name: str, rate_deg_s: float = 12.0, stop_s: float = 30.0,
            accel_deg_s2: float | None = None) -> Schedule:
    """A built-in schedule by name."""
    if name == "yuan16":
        return yuan16(rate_deg_s, stop_s, accel_deg_s2)
    if name == "none":
        return none()
    raise UserError(f"turntable.sequence: {name!r} is not a known sequence; allowed: "
                    + ", ".join(BUILTIN) + ", or a schedule YAML file (*.yaml)")


def loads(text: str, where: str = "schedule") -> Schedule:
    """Schedule from YAML text: ``{name: ..., steps: [{axis, angle_deg, rate_deg_s, stop_s}]}``."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise UserError(f"{where}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, Mapping) or "steps" not in data:
        raise UserError(f"{where}: expected a mapping with 'steps' (a list of steps) and "
                        "optionally 'name'")
    extra = set(data) - {"name", "steps"}
    if extra:
        raise UserError(f"{where}: unknown key {sorted(extra)[0]!r}; allowed: name, steps")
    steps = data["steps"]
    if not isinstance(steps, list) or not steps:
        raise UserError(f"{where}.steps: {steps!r} is not allowed; expected a non-empty list")
    return Schedule.from_steps(str(data.get("name", "custom")), steps, where=f"{where}.steps")


def load(path: str | Path) -> Schedule:
    """Schedule from a YAML file (see :func:`loads`)."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise UserError(f"schedule file {str(p)!r}: cannot be read ({exc.strerror})") from None
    return loads(text, where=str(p))


__all__ = ["Step", "Schedule", "GimbalSample", "Pieces", "yuan16", "none", "builtin", "load",
           "loads", "BUILTIN", "YUAN16_AXES", "PHASE_STOP", "PHASE_TURN"]
