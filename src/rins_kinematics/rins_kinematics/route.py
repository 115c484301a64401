"""Waypoint routes of the vehicle: great-circle legs joined by coordinated turns (ROS-free).

A route file (``vehicle.route_file``, YAML, read with
:func:`rins_common.yamlio.load_strict`)::

    name: patrol                       # optional
    description: "..."                 # optional
    waypoints:                         # >= 1; the route starts at the scenario's site
      - {lat_deg: 36.2, lon_deg: 127.3}
      - [36.5, 127.1]                  # [lat_deg, lon_deg] also accepted
    speed_kn: [15, 12]                 # one per leg (site -> waypoint 1 is leg 1), or one number
    turn_radius_m: 800                 # or turn_rate_deg_s: 0.5 (exactly one of the two)
    speed_change_m_s2: 0.05            # optional, along-track acceleration between speeds

The vehicle leaves the site towards the first waypoint on a great circle. Before each
waypoint it turns at a constant rate ``r`` (``v / turn_radius_m`` or ``turn_rate_deg_s``)
onto the great circle towards the next one, starting the turn at ``R tan(|D| / 2)`` before
the waypoint (``D`` the change of course); a change of speed is a ramp at
``speed_change_m_s2`` at the start of a leg. After the last waypoint it holds its course.

Every segment (cruise, ramp, turn) turns the track frame at a constant angular rate relative
to the Earth about a fixed axis, ``C_e_t(t) = C_k R(a_k, phi(t - t_k))`` with ``phi``
linear (cruise, turn: ``omega_et_t = (0, v / R_E, r)``) or quadratic (ramp) in time, so the
motion is analytic within each segment and the segments' starts are the breakpoints an
exact integrator splits at (:meth:`rins_kinematics.vehicle.Vehicle.breakpoints`).

Physically impossible routes are bad input (exit 2): a turn whose lateral acceleration
``v^2 / R`` exceeds :data:`MAX_LATERAL_ACCEL_M_S2`, a reversal (``|D|`` above
:data:`MAX_TURN_DEG`), and waypoints too close for the turns and speed ramps between them.
The turns' geometry is planar (``R << Earth radius``): the track passes the waypoints'
great circles within ``R^2 / R_E`` (0.1 m for a 800 m turn), and every state stays exactly
consistent because the segments, not the waypoints, define the motion.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rins_common import earth
from rins_common.errors import UserError
from rins_common.units import DEG, KNOT, NS
from rins_common.yamlio import load_strict
from rins_kinematics.schedule import find_schedule_file

#: Largest lateral acceleration of a coordinated turn [m/s^2] (0.2 g: a ship's hard
#: turn heels it by about 10 deg; more would need a model of the heel).
MAX_LATERAL_ACCEL_M_S2: float = 2.0
#: Largest change of course at one waypoint [deg] (a reversal has no tangent turn).
MAX_TURN_DEG: float = 170.0
#: Speed range of a leg [kn] (the vehicle.speed_kn range; > 0 so that it can turn).
SPEED_KN_RANGE: tuple[float, float] = (0.5, 60.0)
ROUTE_KEYS: tuple[str, ...] = ("name", "description", "waypoints", "speed_kn", "turn_radius_m",
                               "turn_rate_deg_s", "speed_change_m_s2")


@dataclass(frozen=True)
class Route:
    """A validated route (module doc).

    Attributes
    ----------
    name, where : str
        Its name and where it came from (for messages).
    lat_rad, lon_rad : (W,) ndarray
        Waypoints [rad].
    speed_m_s : (W,) ndarray
        Speed of each leg (leg i ends at waypoint i) [m/s].
    turn_radius_m, turn_rate_rad_s : float
        Exactly one is nonzero.
    speed_change_m_s2 : float
        Along-track acceleration of the speed ramps [m/s^2].
    """

    name: str
    where: str
    lat_rad: NDArray
    lon_rad: NDArray
    speed_m_s: NDArray
    turn_radius_m: float
    turn_rate_rad_s: float
    speed_change_m_s2: float

    def radius_m(self, i: int) -> float:
        """Turn radius at waypoint ``i`` (from the rate and the speed of leg ``i + 1``)."""
        v = float(self.speed_m_s[min(i + 1, len(self.speed_m_s) - 1)])
        return self.turn_radius_m if self.turn_radius_m else v / self.turn_rate_rad_s

    def segments(self, u0_e: NDArray, h0: float) -> list[tuple]:
        """The segment table of :class:`rins_kinematics.vehicle.Vehicle` from ``u0_e``."""
        return _Builder(self, u0_e, h0).build()


def _num(data: Mapping[str, Any], key: str, where: str, lo: float, hi: float,
         lo_open: bool = False) -> float:
    v = data[key]
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and \
        (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        raise UserError(f"{where}: {key}: {v!r} is not allowed; allowed: a number "
                        f"{'>' if lo_open else '>='} {lo:g} and <= {hi:g}")
    return float(v)


def _waypoint(w: Any, where: str, i: int) -> tuple[float, float]:
    path = f"{where}: waypoints[{i}]"
    if isinstance(w, Mapping):
        extra = sorted(set(w) - {"lat_deg", "lon_deg"})
        if extra or "lat_deg" not in w or "lon_deg" not in w:
            raise UserError(f"{path}: {dict(w)!r} is not allowed; allowed: a mapping with "
                            "lat_deg and lon_deg (only), or a list [lat_deg, lon_deg]")
        vals = {"lat_deg": w["lat_deg"], "lon_deg": w["lon_deg"]}
    elif isinstance(w, (list, tuple)) and len(w) == 2:
        vals = {"lat_deg": w[0], "lon_deg": w[1]}
    else:
        raise UserError(f"{path}: {w!r} is not allowed; allowed: {{lat_deg: .., lon_deg: ..}} "
                        "or [lat_deg, lon_deg]")
    return (_num(vals, "lat_deg", path, -90.0, 90.0), _num(vals, "lon_deg", path, -180.0, 360.0))


def loads(text: str, where: str = "route", name: str = "route") -> Route:
    """Validated :class:`Route` from YAML text (module doc).

    Raises
    ------
    UserError
        Naming the file, the key, the value and what is allowed.
    """
    data = load_strict(text, where)
    if not isinstance(data, Mapping):
        raise UserError(f"{where}: {type(data).__name__} is not allowed; allowed: a mapping "
                        "with " + ", ".join(ROUTE_KEYS))
    unknown = sorted(set(data) - set(ROUTE_KEYS))
    if unknown:
        raise UserError(f"{where}: {unknown[0]}: unknown key; allowed: " + ", ".join(ROUTE_KEYS))
    wps = data.get("waypoints")
    if not isinstance(wps, list) or not wps:
        raise UserError(f"{where}: waypoints: {wps!r} is not allowed; allowed: a list of at "
                        "least one waypoint")
    ll = np.array([_waypoint(w, where, i) for i, w in enumerate(wps)]) * DEG
    speeds = data.get("speed_kn", 15.0)
    lst = speeds if isinstance(speeds, list) else [speeds] * len(wps)
    if len(lst) != len(wps):
        raise UserError(f"{where}: speed_kn: {speeds!r} is not allowed; allowed: one number, "
                        f"or a list of {len(wps)} (one per leg, leg i ends at waypoint i)")
    v = np.array([_num({"speed_kn": s}, "speed_kn", where, *SPEED_KN_RANGE) for s in lst]) * KNOT
    has_r, has_w = "turn_radius_m" in data, "turn_rate_deg_s" in data
    if has_r == has_w:
        raise UserError(f"{where}: turn_radius_m / turn_rate_deg_s: "
                        f"{'both' if has_r else 'neither'} given; allowed: exactly one")
    radius = _num(data, "turn_radius_m", where, 0.0, 1e5, lo_open=True) if has_r else 0.0
    rate = _num(data, "turn_rate_deg_s", where, 0.0, 30.0, lo_open=True) * DEG if has_w else 0.0
    accel = _num(data, "speed_change_m_s2", where, 0.0, 1.0, lo_open=True) \
        if "speed_change_m_s2" in data else 0.05
    route = Route(name=str(data.get("name", name)), where=where, lat_rad=ll[:, 0],
                  lon_rad=ll[:, 1], speed_m_s=v, turn_radius_m=radius, turn_rate_rad_s=rate,
                  speed_change_m_s2=accel)
    _check_lateral(route, has_r)
    return route


def _check_lateral(route: Route, has_radius: bool) -> None:
    """Refuse turns whose lateral acceleration ``v^2 / R = v r`` exceeds the limit."""
    v = float(np.max(route.speed_m_s))
    lat = v * v / route.turn_radius_m if has_radius else v * route.turn_rate_rad_s
    if lat > MAX_LATERAL_ACCEL_M_S2:
        if has_radius:
            raise UserError(
                f"{route.where}: turn_radius_m: {route.turn_radius_m:g} is not allowed at "
                f"{v / KNOT:g} kn (lateral acceleration {lat:.3g} m/s^2); allowed: >= "
                f"{v * v / MAX_LATERAL_ACCEL_M_S2:.4g} m (lateral acceleration <= "
                f"{MAX_LATERAL_ACCEL_M_S2:g} m/s^2)")
        raise UserError(
            f"{route.where}: turn_rate_deg_s: {route.turn_rate_rad_s / DEG:g} is not allowed "
            f"at {v / KNOT:g} kn (lateral acceleration {lat:.3g} m/s^2); allowed: <= "
            f"{MAX_LATERAL_ACCEL_M_S2 / v / DEG:.4g} deg/s (lateral acceleration <= "
            f"{MAX_LATERAL_ACCEL_M_S2:g} m/s^2)")


def load(path: str | Path) -> Route:
    """Validated :class:`Route` from a file (see :func:`loads`); a bare file name is also
    looked up among the installed examples (``route-patrol.yaml``), as schedules are."""
    where = f"route file {str(path)!r}"
    try:
        text = find_schedule_file(path).read_text()
    except OSError as exc:
        raise UserError(f"vehicle.route_file: {str(path)!r} cannot be read ({exc.strerror}); "
                        "allowed: a readable YAML route file (docs/vehicle.md)") from None
    return loads(text, where=where, name=Path(path).stem)


def _unit(v: NDArray) -> NDArray:
    return v / np.linalg.norm(v)


def _rot(axis: NDArray, ang: float) -> NDArray:
    """Rotation matrix ``R(axis, ang)`` (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(ang) * k + (1.0 - math.cos(ang)) * (k @ k)


class _Builder:
    """Walks the route, emitting segments ``(start_ns, kind, C_e_t, axis, floats)``."""

    def __init__(self, route: Route, u0_e: NDArray, h0: float):
        self.r = route
        self.h0 = h0
        self.wp = np.column_stack([np.cos(route.lat_rad) * np.cos(route.lon_rad),
                                   np.cos(route.lat_rad) * np.sin(route.lon_rad),
                                   np.sin(route.lat_rad)])
        u = np.asarray(u0_e, dtype=float)
        first = self.wp[0]
        if np.linalg.norm(np.cross(u, first)) < 1e-9:
            raise UserError(f"{route.where}: waypoints[0]: is the start (the site) or its "
                            "antipode; allowed: a first waypoint away from site.latitude_deg/"
                            "longitude_deg (the route starts at the site)")
        y = _unit(np.cross(u, first))
        self.c = np.column_stack([np.cross(y, u), y, u])     # [d y u]
        self.t_ns = 0
        self.v = float(route.speed_m_s[0])
        self.rows: list[tuple] = []

    def _radius_e(self) -> float:
        """Earth radius of the current course at the current point (Euler's formula)."""
        d, u = self.c[:, 0], self.c[:, 2]
        lat = math.asin(max(-1.0, min(1.0, u[2])))
        rm_h, rn_h = earth.principal_radii_s(lat, self.h0)
        north = _unit(np.array([-u[2] * u[0], -u[2] * u[1], 1.0 - u[2] * u[2]])) \
            if abs(u[2]) < 1.0 - 1e-12 else d
        cos_a = float(d @ north)
        return 1.0 / (cos_a * cos_a / rm_h + (1.0 - cos_a * cos_a) / rn_h)

    def _emit(self, axis: NDArray, rate0: float, acc: float, dur_s: float | None) -> None:
        from rins_kinematics.vehicle import SEG_ROTATION, rotation_floats
        dur_ns = None if dur_s is None else int(round(dur_s * NS))
        if dur_ns is not None and dur_ns <= 0:
            return
        speed = max(self.v, float(np.max(self.r.speed_m_s)))
        f = rotation_floats(rate0, acc, 0.0 if dur_ns is None else dur_ns / NS, speed)
        self.rows.append((self.t_ns, SEG_ROTATION, self.c.copy(), axis.copy(), f))
        if dur_ns is not None:
            tau = dur_ns / NS
            self.c = self.c @ _rot(axis, rate0 * tau + 0.5 * acc * tau * tau)
            self.t_ns += dur_ns

    def _turn_angle(self, i: int) -> float:
        """Signed change of course at waypoint ``i`` (+ to port) [rad]."""
        y_in = self.c[:, 1]
        w = _unit(self.wp[i] - (self.wp[i] @ y_in) * y_in)
        d_in = np.cross(y_in, w)
        y_out = np.cross(w, self.wp[i + 1])
        if np.linalg.norm(y_out) < 1e-9:
            raise UserError(f"{self.r.where}: waypoints[{i + 1}]: the same as (or opposite "
                            f"to) waypoints[{i}]; allowed: distinct waypoints")
        d_out = np.cross(_unit(y_out), w)
        return math.atan2(float(np.cross(d_in, d_out) @ w), float(d_in @ d_out))

    def build(self) -> list[tuple]:
        r = self.r
        ey = np.array([0.0, 1.0, 0.0])
        n = len(self.wp)
        before = 0.0                       # distance of the previous turn past its waypoint
        for i in range(n):
            v1 = float(r.speed_m_s[i])
            ramp_t = abs(v1 - self.v) / r.speed_change_m_s2
            ramp_d = 0.5 * (self.v + v1) * ramp_t
            radius_e = self._radius_e()
            turn = self._turn_angle(i) if i + 1 < n else 0.0
            if abs(turn) > MAX_TURN_DEG * DEG:
                raise UserError(f"{r.where}: waypoints[{i}]: a change of course of "
                                f"{abs(turn) / DEG:.1f} deg is not allowed; allowed: <= "
                                f"{MAX_TURN_DEG:g} deg (no reversals)")
            rad = r.radius_m(i)
            tangent = rad * math.tan(0.5 * abs(turn))
            w = self.wp[i]
            leg = math.atan2(float(w @ self.c[:, 0]), float(w @ self.c[:, 2])) * radius_e
            if i + 1 < n and leg < tangent + ramp_d:
                raise UserError(
                    f"{r.where}: waypoints[{i}]: {leg + before:.1f} m from the previous point "
                    f"is too close for the turns and speed change (they need "
                    f"{tangent + ramp_d + before:.1f} m); allowed: waypoints farther apart, a "
                    "smaller turn_radius_m or a larger turn_rate_deg_s")
            if ramp_t > 0.0:
                a = math.copysign(r.speed_change_m_s2, v1 - self.v) / radius_e
                self._emit(ey, self.v / radius_e, a, ramp_t)
                self.v = v1
            if i + 1 == n:
                self._emit(ey, self.v / radius_e, 0.0, None)
                break
            self._emit(ey, self.v / radius_e, 0.0, (leg - tangent - ramp_d) / self.v)
            rate = math.copysign(self.v / rad, turn)
            sig = self.v / self._radius_e()
            om = np.array([0.0, sig, rate])
            self._emit(om / np.linalg.norm(om), float(np.linalg.norm(om)), 0.0,
                       abs(turn) / abs(rate))
            before = tangent
        return self.rows


__all__ = ["Route", "load", "loads", "MAX_LATERAL_ACCEL_M_S2", "MAX_TURN_DEG", "ROUTE_KEYS"]
