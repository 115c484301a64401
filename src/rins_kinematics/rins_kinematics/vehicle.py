"""The vehicle the gimbal sits on: a ship moored or under way, with sea-state motion (ROS-free).

The one home of the vehicle's motion: the IMU truth (:mod:`rins_kinematics.truth`),
the truth topics and the batch engine take the vehicle's position, velocity, attitude,
angular rate and specific force from here. All of them come from one analytic
trajectory, so they are mutually consistent to rounding (a test differentiates the
position and the attitude numerically).

Keys (``vehicle.*``, :data:`SECTION`)
-------------------------------------
``motion``: ``static`` (the test stand of the paper: at the site, level, heading east,
at rest; the default, and the exact moored truth of :class:`rins_kinematics.truth.Truth`),
``moored`` (at the site with sea-state motion) or ``transit`` (under way at
``speed_kn`` on a great circle or, ``track: rhumb``, a rhumb line, or along the waypoints
of a ``route_file`` (:mod:`rins_kinematics.route`), with the sea-state motion on top).
``sea_state`` names the default amplitudes and periods (:data:`SEA_STATES`); each axis's
three sinusoids can be overridden by the ``*_amplitude_*``, ``*_period_s`` and
``*_phase_deg`` keys, or replaced by a seeded random sea (``random_sea``,
:mod:`rins_kinematics.sea`).

Frames
------
``e``: ECEF (WGS-84); ``n``: local-level ENU at the vehicle's position; ``t``: the
track frame (x along the track, y to port, z up along the geodetic normal); ``v``:
``base_link`` (x forward, y left, z up).

Trajectory
----------
The geodetic normal (n-vector) ``u`` turns uniformly on a great circle of the unit
sphere, from the site's normal ``u0`` towards the initial course ``d0`` (``heading_deg``,
clockwise from true North)::

    sigma = sigma_dot t,   u = cos(sigma) u0 + sin(sigma) d0,   d = -sin(sigma) u0 + cos(sigma) d0
    y = u0 x d0 (constant: the great circle's pole),  C_e_t = [d, y, u],  omega_et_t = (0, sigma_dot, 0)

with ``sigma_dot = v / R`` and ``R`` Euler's radius of curvature of the course at the
start, ``1 / R = cos^2(a) / (M + h) + sin^2(a) / (N + h)``. Along a meridian (the
pole-crossing ``polar-transit``) the track is the meridian ellipse itself; elsewhere
it is the curve whose geodetic normals lie on a great circle (within the flattening of
the great ellipse), and the ground speed stays within the flattening (0.34 %) of
``speed_kn``. The position is ``p = N(u) D u + h u`` with ``D = diag(1, 1, 1 - e^2)``,
``N(u) = a / sqrt(1 - e^2 u_z^2)`` (so the geodetic latitude of ``p`` is ``asin(u_z)``
exactly) and ``h = site.height_m + heave(t)``; velocity and acceleration are its exact
time derivatives. The specific force is

    f_e = d2p/dt2 + 2 omega_ie x dp/dt + gamma(L, h) u

(normal gravity ``gamma`` contains the centrifugal term and points along ``-u``).

Segments: the track is a table of segments (start ``t_k``, integer ns). A *rotation*
segment turns the track frame at a constant-direction rate relative to the Earth,
``C_e_t(t) = C_k R(a_k, phi(t - t_k))`` with ``phi = w_k tau + b_k tau^2 / 2``, so
``omega_et_t = a_k phi'``, ``u' = C_e_t (omega x e_z)`` and
``u'' = C_e_t (omega x (omega x e_z) + omega' x e_z)``: the great circle above is one
segment (``a = e_y``, ``phi' = sigma_dot``); a route's cruise legs, speed ramps
(``phi`` quadratic) and coordinated turns (``omega_et_t = (0, v / R, r)``: the course turns
at ``r``, the lateral acceleration is ``v r``) are others. A *rhumb* segment keeps the
course ``a`` relative to ENU: latitude at the constant rate ``v cos(a) / (M0 + h)``,
longitude ``lon0 + tan(a) (psi(L) - psi(L0))`` with the ellipsoid's isometric latitude
``psi`` (east-west: along the parallel), ``C_e_t = C_e_n Rz(90 deg - a)`` and
``omega_et = lon' k - lat' e`` (the transport rate). The motion is analytic within each
segment; the segments' starts are the breakpoints (:meth:`Vehicle.breakpoints`) where the
angular rate and the specific force may step (velocity and attitude are continuous).

Sea-state motion
----------------
Roll ``phi``, pitch ``theta`` and yaw ``psi`` of ``base_link`` relative to the track
frame, and heave (added to the height), each a sum of sinusoids
``sum_k A_k sin(2 pi t / T_k + p_k)`` (three, or ``sea_components`` of a random sea);
``C_t_v = Rz(psi) Ry(theta) Rx(phi)`` (the vehicle's attitude is described by Euler
angles, as ship motion is; the gimbal never is), and

    omega_tv_v = (phi' - psi' sin(theta), theta' cos(phi) + psi' sin(phi) cos(theta),
                  -theta' sin(phi) + psi' cos(phi) cos(theta))
    omega_iv_v = C_v_e omega_ie_e + C_v_t omega_et_t + omega_tv_v,   f_v = C_v_e f_e.

Sea states that tip the ship past 90 deg (the roll or pitch amplitudes summing to 90 deg
or more) are bad input (exit 2); see docs/vehicle.md.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common import earth
from rins_common.config import Key, Section, parse
from rins_common.earth import OMEGA_IE, gravity_of_sin2_s
from rins_common.errors import UserError
from rins_common.gravity_field import GravityField
from rins_common.jit import njit
from rins_common.rotation import axis_angle_dcm_s, dcm_to_quat
from rins_common.site import Site
from rins_common.units import DEG, KNOT, NS
from rins_kinematics.route import Route
from rins_kinematics.route import load as load_route
from rins_kinematics.sea import random_components

#: Normal gravity at the poles [m/s^2] (WGS-84), the largest on the ellipsoid's surface.
GAMMA_POLE: float = 9.8321849378

#: Highest latitude a rhumb line may reach [deg] (it spirals into the pole).
RHUMB_MAX_LAT_DEG: float = 89.0
TRACK_GREAT_CIRCLE = "great_circle"
TRACK_RHUMB = "rhumb"

MOTION_STATIC = "static"
MOTION_MOORED = "moored"
MOTION_TRANSIT = "transit"

#: The four motion axes, in the order of the amplitude/period/phase tables.
AXES: tuple[str, ...] = ("roll", "pitch", "yaw", "heave")

#: Named sea states: per axis (roll, pitch, yaw [deg]; heave [m]) the amplitudes and
#: periods [s] of three sinusoids. Representative motions of a ~100 m ship in the WMO
#: sea states 3 (slight, significant wave height 0.5-1.25 m), 4 (moderate, 1.25-2.5 m)
#: and 5 (rough, 2.5-4 m); the periods are those of the roll, pitch and heave
#: resonances and of the wave encounter, the same in every sea state.
SEA_STATES: dict[str, dict[str, tuple[tuple[float, ...], tuple[float, ...]]]] = {
    "none": {a: ((0.0, 0.0, 0.0), (10.0, 6.5, 4.3)) for a in AXES},
    "slight": {"roll": ((2.0, 0.6, 0.2), (10.0, 6.5, 4.3)),
               "pitch": ((0.6, 0.25, 0.1), (7.0, 5.1, 3.7)),
               "yaw": ((0.4, 0.15, 0.05), (12.0, 7.3, 5.2)),
               "heave": ((0.3, 0.12, 0.05), (8.0, 5.6, 4.1))},
    "moderate": {"roll": ((5.0, 1.5, 0.5), (10.0, 6.5, 4.3)),
                 "pitch": ((1.5, 0.6, 0.2), (7.0, 5.1, 3.7)),
                 "yaw": ((1.0, 0.4, 0.15), (12.0, 7.3, 5.2)),
                 "heave": ((0.8, 0.3, 0.12), (8.0, 5.6, 4.1))},
    "rough": {"roll": ((10.0, 3.0, 1.0), (10.0, 6.5, 4.3)),
              "pitch": ((3.0, 1.2, 0.4), (7.0, 5.1, 3.7)),
              "yaw": ((2.0, 0.8, 0.3), (12.0, 7.3, 5.2)),
              "heave": ((1.6, 0.6, 0.25), (8.0, 5.6, 4.1))},
}
#: Default phases of the three sinusoids per axis [deg] (fixed, so a scenario repeats).
SEA_PHASES_DEG: dict[str, tuple[float, float, float]] = {
    "roll": (0.0, 40.0, 110.0), "pitch": (30.0, 75.0, 160.0),
    "yaw": (60.0, 130.0, 200.0), "heave": (15.0, 95.0, 250.0)}


def _axis_keys(axis: str) -> tuple[Key, ...]:
    unit, what = ("m", "heave (added to the height)") if axis == "heave" else \
        ("deg", f"{axis} of base_link relative to the track")
    return (
        Key(f"{axis}_amplitude_{unit}", None, f"amplitudes of the three sinusoids of the {what} "
            f"[{unit}]; default: the sea state's", kind="vec3", lo=0.0,
            hi=30.0 if axis == "heave" else 89.0),
        Key(f"{axis}_period_s", None, f"periods of the three {axis} sinusoids [s]; default: the "
            "sea state's", kind="vec3", lo=0.5, hi=1000.0),
        Key(f"{axis}_phase_deg", None, f"phases of the three {axis} sinusoids at t = 0 [deg]; "
            "default: " + ", ".join(f"{p:g}" for p in SEA_PHASES_DEG[axis]),
            kind="vec3", lo=-360.0, hi=360.0),
    )


SECTION = Section("vehicle", (
    Key("motion", MOTION_STATIC, "static (at the site, level, heading east, at rest: the test "
        "stand), moored (at the site with sea-state motion) or transit (under way on a great "
        "circle, a rhumb line or a route, with sea-state motion)", kind="choice",
        choices=(MOTION_STATIC, MOTION_MOORED, MOTION_TRANSIT)),
    Key("sea_state", "moderate", "named sea state giving the default amplitudes and periods "
        "(docs/vehicle.md); ignored by static", kind="choice", choices=tuple(SEA_STATES)),
    Key("heading_deg", 90.0, "mean heading, and initial course of a transit, clockwise from "
        "true North [deg] (90: east, the static vehicle's)", lo=-360.0, hi=360.0),
    Key("speed_kn", 15.0, "speed over ground of a transit [kn] (1 kn = 1852 m/h)",
        lo=0.0, hi=60.0),
    Key("track", TRACK_GREAT_CIRCLE, "path of a transit: great_circle or rhumb (constant "
        "course; refused where it would pass latitude 89 deg within the duration)",
        kind="choice", choices=(TRACK_GREAT_CIRCLE, TRACK_RHUMB)),
    Key("route_file", "", "YAML route of a transit (waypoints, speed per leg, turn radius or "
        "rate; docs/vehicle.md): great-circle legs joined by coordinated turns, replacing "
        "heading_deg, speed_kn and track; empty: none", kind="str"),
    *(k for axis in AXES for k in _axis_keys(axis)),
    Key("random_sea", False, "seeded random sea: each axis a sum of sea_components sinusoids "
        "of a response spectrum (ITTC waves through a resonance; docs/vehicle.md) with the "
        "sea state's RMS, instead of its three sinusoids", kind="bool"),
    Key("sea_seed", 0, "seed of the random sea's phases and frequencies", kind="int", lo=0,
        hi=2**31 - 1),
    Key("sea_components", 32, "sinusoids per axis of the random sea", kind="int", lo=4,
        hi=256),
), doc="The vehicle the gimbal sits on (docs/vehicle.md): static, moored with sea-state "
       "motion, or under way. The site is where it is at t = 0.")


def _sinusoids(v: Mapping[str, Any]) -> tuple[NDArray, NDArray, NDArray]:
    """Amplitudes (rad, m), periods [s] and phases [rad] (4, 3) of the named sea state with
    the per-axis overrides of the parsed keys ``v``."""
    amp, per, pha = np.zeros((4, 3)), np.zeros((4, 3)), np.zeros((4, 3))
    for i, axis in enumerate(AXES):
        unit = "m" if axis == "heave" else "deg"
        sea_amp, sea_per = SEA_STATES[v["sea_state"]][axis]
        a = v[f"{axis}_amplitude_{unit}"]
        amp[i] = sea_amp if a is None else a
        p = v[f"{axis}_period_s"]
        per[i] = sea_per if p is None else p
        ph = v[f"{axis}_phase_deg"]
        pha[i] = np.asarray(SEA_PHASES_DEG[axis] if ph is None else ph) * DEG
        if unit == "deg":
            amp[i] *= DEG
    return amp, per, pha


@dataclass(frozen=True)
class VehicleConfig:
    """Validated vehicle keys (see :data:`SECTION`).

    Attributes
    ----------
    motion : str
        ``static``, ``moored`` or ``transit``.
    heading_deg, speed_kn : float
        Mean heading (clockwise from North) [deg]; transit speed [kn].
    track : str
        ``great_circle`` or ``rhumb``.
    route_file, route : str, Route or None
        The route file and the validated route (transit only).
    amplitude, period_s, phase_rad : (4, K) ndarray
        Per axis (roll, pitch, yaw [rad], heave [m]) the sinusoids (K = 3, or
        ``sea_components`` of a random sea).
    random_sea : bool
        Whether the sinusoids are a seeded random sea (:mod:`rins_kinematics.sea`).
    """

    motion: str = MOTION_STATIC
    sea_state: str = "moderate"
    heading_deg: float = 90.0
    speed_kn: float = 15.0
    track: str = TRACK_GREAT_CIRCLE
    route_file: str = ""
    route: Route | None = None
    random_sea: bool = False
    amplitude: NDArray = None  # type: ignore[assignment]
    period_s: NDArray = None  # type: ignore[assignment]
    phase_rad: NDArray = None  # type: ignore[assignment]

    @property
    def moving(self) -> bool:
        """True unless the vehicle is the static test stand."""
        return self.motion != MOTION_STATIC

    @property
    def speed_m_s(self) -> float:
        """Speed over ground [m/s] (zero unless in transit)."""
        return self.speed_kn * KNOT if self.motion == MOTION_TRANSIT else 0.0

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None, prefix: str = "vehicle") -> VehicleConfig:
        """Validate ``data`` (the scenario's ``vehicle`` mapping).

        Raises
        ------
        rins_common.errors.UserError
            Naming the key, the value and what is allowed; also for a sea state that would
            tip the ship past 90 deg (the sum of the roll or pitch amplitudes).
        """
        v = parse(SECTION, data, prefix)
        amp, per, pha = _sinusoids(v)
        if v["random_sea"]:
            amp, per, pha = random_components(v["sea_state"], amp, v["sea_seed"],
                                              v["sea_components"])
        for i, axis in enumerate(("roll", "pitch")):
            if np.sum(amp[i]) >= 90.0 * DEG:
                raise UserError(
                    f"{prefix}.{axis}_amplitude_deg: {[float(x) for x in np.round(amp[i] / DEG, 6)]} tips the "
                    "ship past 90 deg" + (" (the random sea's components)" if v["random_sea"]
                                          else "") + "; allowed: amplitudes summing to less "
                    "than 90 deg")
        for arr in (amp, per, pha):
            arr.flags.writeable = False
        route = None
        if v["route_file"]:
            if v["motion"] != MOTION_TRANSIT or v["track"] != TRACK_GREAT_CIRCLE:
                raise UserError(f"{prefix}.route_file: {v['route_file']!r} with motion: "
                                f"{v['motion']}, track: {v['track']}; allowed: only with "
                                "motion: transit and track: great_circle (the legs are great "
                                "circles)")
            route = load_route(v["route_file"])
        return cls(motion=v["motion"], sea_state=v["sea_state"], heading_deg=v["heading_deg"],
                   speed_kn=v["speed_kn"], track=v["track"], route_file=v["route_file"],
                   route=route, random_sea=v["random_sea"], amplitude=amp, period_s=per,
                   phase_rad=pha)

    def check_duration(self, site: Site, duration_s: float, prefix: str = "vehicle") -> None:
        """Refuse a rhumb line that would pass :data:`RHUMB_MAX_LAT_DEG` within the run.

        Raises
        ------
        rins_common.errors.UserError
        """
        if self.motion != MOTION_TRANSIT or self.track != TRACK_RHUMB:
            return
        t = rhumb_latitude_limit_s(site.lat_rad, site.height_m, self.heading_deg * DEG,
                                   self.speed_kn * KNOT)
        if t < duration_s:
            raise UserError(
                f"{prefix}.track: rhumb with heading_deg {self.heading_deg:g} from latitude "
                f"{site.lat_rad / DEG:g} reaches {RHUMB_MAX_LAT_DEG:g} deg after {t / 3600:.2f} h "
                f"(duration {duration_s / 3600:.2f} h); allowed: great_circle (crosses the "
                "pole), or a course or duration staying below that latitude")


@dataclass(frozen=True)
class VehicleState:
    """The vehicle's exact state at N times.

    Attributes
    ----------
    t_ns : (N,) int64
    lat_rad, lon_rad, height_m : (N,)
        Geodetic position (WGS-84) [rad, rad, m].
    vel_n : (N, 3)
        Velocity over the Earth in ENU at the position [m/s].
    rot_n_vehicle : (N, 4)
        Attitude quaternion base_link -> ENU.
    omega_nv_v : (N, 3)
        Angular rate of base_link relative to ENU, base_link axes [rad/s].
    omega_iv_v : (N, 3)
        Inertial angular rate of base_link, base_link axes [rad/s].
    f_v : (N, 3)
        Specific force, base_link axes [m/s^2].
    pos_e : (N, 3)
        ECEF position [m].
    """

    t_ns: NDArray
    lat_rad: NDArray
    lon_rad: NDArray
    height_m: NDArray
    vel_n: NDArray
    rot_n_vehicle: NDArray
    omega_nv_v: NDArray
    omega_iv_v: NDArray
    f_v: NDArray
    pos_e: NDArray


def rotation_floats(rate0: float, accel: float, duration_s: float, speed_m_s: float
                    ) -> NDArray:
    """The float row of a rotation segment: rate0 [rad/s], acceleration [rad/s^2], speed
    bound [m/s] (column 10) and rate bound [rad/s] (column 11) over ``duration_s``."""
    f = np.zeros(12)
    f[0], f[1] = rate0, accel
    f[10] = speed_m_s
    f[11] = abs(rate0) + abs(accel) * duration_s
    return f


def rhumb_segment(lat0: float, lon0: float, h0: float, course_rad: float, speed_m_s: float):
    """Segment row of a rhumb line (constant course) from ``(lat0, lon0)`` at ``speed_m_s``.

    The latitude changes at the constant rate ``v cos(a) / (M0 + h)`` (so the ground
    speed stays within the flattening of ``v``, as on a great circle) and the longitude
    follows the ellipsoid's isometric latitude ``psi``, ``lon = lon0 + tan(a) (psi(lat) -
    psi(lat0))``: the course is exactly ``a`` everywhere. East-west (``cos a = 0``): along
    the parallel at ``v / ((N0 + h) cos lat0)``.
    """
    rm_h, rn_h = earth.principal_radii_s(lat0, h0)
    sa, ca = math.sin(course_rad), math.cos(course_rad)
    ew = abs(ca) < 1e-12
    f = np.zeros(12)
    lat_dot = 0.0 if ew else speed_m_s * ca / rm_h
    es = math.sqrt(earth.E2) * math.sin(lat0)
    psi0 = math.log(math.tan(0.25 * math.pi + 0.5 * lat0)) - 0.5 * math.sqrt(earth.E2) * \
        math.log((1.0 + es) / (1.0 - es))
    f[:9] = (lat0, lon0, lat_dot, speed_m_s * sa / (rn_h * math.cos(lat0)) if ew else 0.0,
             0.0 if ew else sa / ca, sa, ca, psi0, 1.0 if ew else 0.0)
    f[10] = speed_m_s
    # the transport rate grows as 1 / cos(lat): bounded at RHUMB_MAX_LAT_DEG
    f[11] = speed_m_s * 1.01 / (min(rm_h, rn_h) * math.cos(RHUMB_MAX_LAT_DEG * DEG))
    c_et = np.eye(3)
    return (0, SEG_RHUMB, c_et, np.zeros(3), f)


def rhumb_latitude_limit_s(lat0: float, h0: float, course_rad: float, speed_m_s: float
                           ) -> float:
    """Time [s] at which a rhumb line from ``lat0`` reaches ``RHUMB_MAX_LAT_DEG`` (inf if
    it never does: east-west, or at rest)."""
    rm_h, _ = earth.principal_radii_s(lat0, h0)
    lat_dot = speed_m_s * math.cos(course_rad) / rm_h
    if abs(math.cos(course_rad)) < 1e-12 or lat_dot == 0.0:
        return math.inf
    target = math.copysign(RHUMB_MAX_LAT_DEG * DEG, lat_dot)
    return max(0.0, (target - lat0) / lat_dot)


class Vehicle:
    """The vehicle's trajectory (module doc): exact state at any time.

    Parameters
    ----------
    config : VehicleConfig
        The validated ``vehicle.*`` keys.
    site : Site
        Where the vehicle is at t = 0 (the track's start; the mooring).
    """

    def __init__(self, config: VehicleConfig, site: Site):
        self.config = config
        self.site = site
        lat0, lon0, h0 = site.lat_rad, site.lon_rad, site.height_m
        c_e_n0 = earth.dcm_earth_n(lat0, lon0)                # columns E, N, U in ECEF
        a = config.heading_deg * DEG
        self.u0_e = c_e_n0[:, 2].copy()
        self.d0_e = math.sin(a) * c_e_n0[:, 0] + math.cos(a) * c_e_n0[:, 1]
        rm_h, rn_h = (float(r) for r in earth.principal_radii(lat0, h0))
        inv_r = math.cos(a) ** 2 / rm_h + math.sin(a) ** 2 / rn_h
        #: Rate of the great-circle angle sigma [rad/s] (of the first segment).
        self.sigma_dot = config.speed_m_s * inv_r
        amp = np.array(config.amplitude, dtype=float)
        # heave is relative to the site height; the attitude angles relative to the track
        self._params = np.ascontiguousarray(np.stack(
            [amp, 2.0 * math.pi / np.array(config.period_s), np.array(config.phase_rad)]))
        self._h0 = h0
        #: the actual gravity's disturbance along the track (None: normal gravity)
        self.gravity = None if site.gravity.normal else GravityField(site.gravity)
        if config.route is not None:
            table = config.route.segments(self.u0_e, h0)
        elif config.motion == MOTION_TRANSIT and config.track == TRACK_RHUMB:
            table = [rhumb_segment(lat0, lon0, h0, a, config.speed_m_s)]
        else:
            c0 = np.column_stack([self.d0_e, np.cross(self.u0_e, self.d0_e), self.u0_e])
            table = [(0, SEG_ROTATION, c0, np.array([0.0, 1.0, 0.0]),
                      rotation_floats(self.sigma_dot, 0.0, 0.0, config.speed_m_s))]
        self._set_segments(table)

    def _set_segments(self, table) -> None:
        """Store the segment table: rows ``(start_ns, kind, C_e_t at start, axis, floats)``."""
        self.seg_t0_ns = np.array([r[0] for r in table], dtype=np.int64)
        self._seg_kind = np.array([r[1] for r in table], dtype=np.int64)
        self._seg_t0 = self.seg_t0_ns / NS
        self._seg_c0 = np.ascontiguousarray(np.stack([r[2] for r in table]), dtype=float)
        self._seg_axis = np.ascontiguousarray(np.stack([r[3] for r in table]), dtype=float)
        f = np.zeros((len(table), 12))
        for i, r in enumerate(table):
            f[i, :len(r[4])] = r[4]
        self._seg_f = f
        rot = self._seg_kind == SEG_ROTATION
        #: Largest angular rate of the track frame over the Earth [rad/s] (column 11 of the
        #: floats: each segment's own bound), its largest angular acceleration [rad/s^2]
        #: and the largest speed [m/s] (for the strip bounds).
        self.track_rate_max = float(np.max(f[:, 11]))
        self.track_accel_max = float(np.max(np.where(rot, np.abs(f[:, 1]), 0.0)))
        self.max_speed_m_s = float(np.max(f[:, 10]))

    def segment_index(self, t_ns: ArrayLike) -> NDArray:
        """Index of the track segment holding each ``t_ns`` (a boundary belongs to the later)."""
        return np.searchsorted(self.seg_t0_ns, np.asarray(t_ns, dtype=np.int64), side="right") - 1

    @property
    def max_rate_rad_s(self) -> float:
        """Highest angular frequency of the sea-state motion [rad/s]."""
        w = self._params[1][self._params[0] != 0.0]
        return float(np.max(w)) if len(w) else 0.0

    def kinematics(self, t_s: ArrayLike, segment: ArrayLike | None = None,
                   trig: tuple[NDArray, NDArray, NDArray] | None = None
                   ) -> tuple[NDArray, ...]:
        """Raw trajectory at float times ``t_s`` (M,) [s] (the quadrature nodes).

        ``segment`` (M,) forces the track segment of each time (its law continued past its
        ends: an integrator's nodes on a segment's end); default the one holding ``t_s``.
        ``trig``: for times that are the nodes of blocks, the sea-state sinusoids' parts
        for angle addition (``blk_sc, row_sc, blk_row`` of :func:`_trajectory`;
        :meth:`rates_forces_blocks`).

        Returns
        -------
        pos_e, vel_e, omega_iv_v, f_v : (M, 3)
            ECEF position [m] and velocity [m/s]; inertial rate [rad/s] and specific
            force [m/s^2] in base_link.
        dcm_e_v : (M, 3, 3)
            base_link -> ECEF.
        up_e : (M, 3)
            The geodetic normal ``u`` (n-vector) of the position.
        """
        t = np.ascontiguousarray(np.atleast_1d(np.asarray(t_s, dtype=float)))
        m = len(t)
        if segment is None:
            seg = np.searchsorted(self._seg_t0, t, side="right") - 1
        else:
            seg = np.broadcast_to(np.asarray(segment, dtype=np.int64), t.shape)
        seg = np.ascontiguousarray(np.maximum(seg, 0), dtype=np.int64)
        out3 = np.empty((5, m, 3))
        dcm = np.empty((m, 3, 3))
        if trig is None:
            q = self._params.shape[2]
            trig = (np.zeros((2, 0, 4, q)), np.zeros((2, 1, 1, 4, q)), np.zeros(0, np.int64))
        _trajectory(t, seg, self._seg_kind, self._seg_t0, self._seg_c0, self._seg_axis,
                    self._seg_f, self._h0, self._params, out3, dcm, *trig)
        if self.gravity is not None:
            # f = a - g_actual: the disturbance (actual minus normal) at each position
            up = out3[4]
            lat = np.arctan2(up[:, 2], np.hypot(up[:, 0], up[:, 1]))
            lon = np.arctan2(up[:, 1], up[:, 0])
            dg_e = np.einsum("mij,mj->mi", earth.dcm_earth_n(lat, lon),
                             self.gravity.disturbance_n(lat, lon, self._h0 + self.heave_m(t)))
            out3[3] -= np.einsum("mji,mj->mi", dcm, dg_e)
        return out3[0], out3[1], out3[2], out3[3], dcm, out3[4]

    def rates_forces(self, t_s: ArrayLike, segment: ArrayLike | None = None
                     ) -> tuple[NDArray, NDArray]:
        """``omega_iv_v`` [rad/s] and ``f_v`` [m/s^2] at float times ``t_s`` (any shape S),
        each of shape S + (3,) (the quadrature's integrand); ``segment`` as for
        :meth:`kinematics` (broadcast to S)."""
        t = np.asarray(t_s, dtype=float)
        seg = None if segment is None else np.broadcast_to(segment, t.shape).ravel()
        _, _, w, f, _, _ = self.kinematics(t.ravel(), seg)
        return w.reshape(t.shape + (3,)), f.reshape(t.shape + (3,))

    def rates_forces_blocks(self, start_s: NDArray, half_s: NDArray, x: NDArray,
                            segment: NDArray) -> tuple[NDArray, NDArray]:
        """:meth:`rates_forces` at the nodes ``start_s[b] + half_s[b] (1 + x[j])`` (B, K)
        [s] of blocks (the Chebyshev nodes of :class:`rins_kinematics.truth.VehicleTruth`),
        with the sea-state sinusoids by angle addition, ``sin(w (s + o) + p) = sin(w s +
        p) cos(w o) + cos(w s + p) sin(w o)``: one sine and cosine per block and
        sinusoid, and per node of each distinct block length, a tenth of the libm calls;
        the same values to rounding (an argument ``w t`` of 1e5 rad is itself known to
        1e-11 rad only)."""
        _amp, w, ph = self._params                                  # (4, Q) each
        start = np.asarray(start_s, dtype=float)
        a = w[None] * start[:, None, None] + ph[None]               # (B, 4, Q)
        halves, blk_row = np.unique(np.asarray(half_s, dtype=float), return_inverse=True)
        offs_u = halves[:, None] * (1.0 + np.asarray(x, dtype=float))[None, :]   # (U, K)
        b = w[None, None] * offs_u[:, :, None, None]                 # (U, K, 4, Q)
        trig = (np.stack([np.sin(a), np.cos(a)]), np.stack([np.sin(b), np.cos(b)]),
                blk_row.astype(np.int64).ravel())
        offs = np.asarray(half_s, dtype=float)[:, None] * (1.0 + np.asarray(x)[None, :])
        shape = offs.shape
        t = (start[:, None] + offs).ravel()
        seg = np.ascontiguousarray(np.broadcast_to(segment, shape).ravel(), dtype=np.int64)
        _, _, wv, fv, _, _ = self.kinematics(t, seg, trig)
        return wv.reshape(shape + (3,)), fv.reshape(shape + (3,))

    def breakpoints(self, t0_ns: int, t1_ns: int) -> NDArray:
        """Instants strictly inside ``(t0_ns, t1_ns)`` where the motion is not smooth (the
        segment boundaries of a route: turn starts and ends, speed ramps), sorted int64
        [ns]; none on a great circle or a rhumb line."""
        b = self.seg_t0_ns[1:]
        return b[(b > t0_ns) & (b < t1_ns)]

    def strip_bound(self, y_s: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Bounds of the trajectory continued to complex time ``t + i y``, ``|y| <= y_s``.

        ``y_s`` [s] any shape; returns ``(S, M_w, M_f)`` of that shape: ``S`` bounds the
        imaginary parts of the attitude's angles (``sum A_k sinh(w_k y)`` of roll, pitch
        and yaw, plus ``sigma_dot y`` of the track), so ``exp(S)`` bounds the operator norm
        of the complexified ``C_v_e``; ``M_w`` bounds ``|omega_iv_v|`` [rad/s] and ``M_f``
        bounds ``|f_v|`` [m/s^2] there (each sinusoid by ``cosh(w y)``; gravity and the
        curvature terms with a 1 % margin). Used to choose the truth's interpolation
        degree (:mod:`rins_kinematics.chebyshev`); overflow gives ``inf``.
        """
        amp, w = self._params[0], self._params[1]
        y = np.abs(np.asarray(y_s, dtype=float))[..., None, None]
        with np.errstate(over="ignore", invalid="ignore"):
            ch = np.cosh(w * y)
            yy = y[..., 0, 0]
            trk = self.track_rate_max + self.track_accel_max * yy
            s = np.sum(amp[:3] * np.sinh(w[:3] * y), axis=(-2, -1)) + trk * yy
            rates = np.sum(amp[:3] * w[:3] * ch[..., :3, :], axis=(-2, -1))
            g = np.exp(s)
            m_w = g * (OMEGA_IE + trk + rates)
            hv = np.sum(amp[3] * w[3] * ch[..., 3, :], axis=-1)
            ha = np.sum(amp[3] * w[3] ** 2 * ch[..., 3, :], axis=-1)
            v = self.config.speed_m_s
            v = max(v, self.max_speed_m_s)
            acc = 1.01 * (GAMMA_POLE + v * trk) + ha + 2.0 * trk * hv + 2.0 * OMEGA_IE * (v + hv) \
                + self.track_accel_max * 6.4e6
            m_f = g * acc * np.cosh(trk * yy)
            if self.gravity is not None:
                m_f = m_f + g * self._gravity_strip_bound(yy)
        return s, m_w, m_f

    def _gravity_strip_bound(self, y: NDArray) -> NDArray:
        """Bound of the gravity disturbance [m/s^2] at complex time ``t + i y``: each wave
        ``cos(k . p(t))`` grows at most as ``cosh(|k| v y)`` with ``v`` the top speed plus
        10 m/s for the heave, the constant part not at all; a 2x margin on the sum."""
        gf = self.gravity
        k = np.linalg.norm(gf.k_e, axis=1)
        v = max(self.config.speed_m_s, self.max_speed_m_s) + 10.0
        const = math.hypot(GAMMA_POLE * math.hypot(gf.xi_rad, gf.eta_rad), gf.anomaly_m_s2)
        amp = 2.0 * gf.a_k * k      # per wave: horizontal gradient a|k| plus anomaly a|k|
        return 2.0 * (const + np.sum(amp * np.cosh(np.multiply.outer(y, k) * v), axis=-1))

    def state(self, t_ns: ArrayLike) -> VehicleState:
        """The vehicle's state at integer stamps ``t_ns`` (N,) [ns]."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        pos_e, vel_e, w_iv_v, f_v, dcm_e_v, up_e = self.kinematics(t / NS,
                                                                   self.segment_index(t))
        # the trajectory knows its geodetic normal: latitude and longitude in closed form
        lat = np.arctan2(up_e[:, 2], np.hypot(up_e[:, 0], up_e[:, 1]))
        lon = np.arctan2(up_e[:, 1], up_e[:, 0])
        h = self._h0 + self.heave_m(t / NS)
        c_e_n = earth.dcm_earth_n(lat, lon)
        c_n_e = np.swapaxes(c_e_n, -1, -2)
        vel_n = np.einsum("nij,nj->ni", c_n_e, vel_e)
        dcm_n_v = c_n_e @ dcm_e_v
        w_en_n = earth.transport_rate_n(lat, h, vel_n)
        w_in_n = earth.earth_rate_n(lat) + w_en_n
        w_nv_v = w_iv_v - np.einsum("nji,nj->ni", dcm_n_v, w_in_n)
        return VehicleState(t_ns=t, lat_rad=lat, lon_rad=lon, height_m=h, vel_n=vel_n,
                            rot_n_vehicle=dcm_to_quat(dcm_n_v), omega_nv_v=w_nv_v,
                            omega_iv_v=w_iv_v, f_v=f_v, pos_e=pos_e)

    def heave_m(self, t_s: ArrayLike) -> NDArray:
        """Heave (height above ``site.height_m``) at ``t_s`` [m]."""
        t = np.asarray(t_s, dtype=float)[..., None]
        a, w, p = self._params[:, 3]
        out = np.zeros(t.shape[:-1])
        for k in range(a.shape[0]):      # the kernel's order of summation: the same bits
            out = out + a[k] * np.sin(w[k] * t[..., 0] + p[k])
        return out


#: Segment kinds of the track (:class:`Vehicle` segment table).
SEG_ROTATION: int = 0      # track frame turning about a fixed axis: great circles, turns
SEG_RHUMB: int = 1         # constant course (loxodrome)


@njit
def _track_rotation(c0, axis, rate0, acc, tau, c_et, w_et, w_et_dot):
    """Track frame ``C_e_t = C_0 R(axis, phi)``, ``phi = rate0 tau + acc tau^2 / 2``; its
    rate ``omega_et_t = axis phi'`` and derivative (track axes)."""
    phi = rate0 * tau + 0.5 * acc * tau * tau
    c = np.cos(phi)
    s = np.sin(phi)
    r = np.empty((3, 3))
    axis_angle_dcm_s(axis, c, s, r)
    for i in range(3):
        for j in range(3):
            c_et[i, j] = c0[i, 0] * r[0, j] + c0[i, 1] * r[1, j] + c0[i, 2] * r[2, j]
    rate = rate0 + acc * tau
    for i in range(3):
        w_et[i] = axis[i] * rate
        w_et_dot[i] = axis[i] * acc


@njit
def _track_rhumb(prm, tau, c_et, u1, u2, w_et):
    """Rhumb line (module doc): ``prm`` = (lat0, lon0, lat_dot, lon_dot_ew, tan_course,
    sin_course, cos_course, psi0, ew); writes ``C_e_t``, ``u'``, ``u''`` (ECEF) and
    ``omega_et_t = C_t_e (lon' k - lat' e)`` (the transport rate: the track keeps its
    course relative to ENU)."""
    e2 = earth.E2
    lat0, lon0, lat_dot, lon_dot_ew, tan_a, sa, ca, psi0, ew = prm[:9]
    lat = lat0 + lat_dot * tau
    sl = np.sin(lat)
    cl = np.cos(lat)
    if ew != 0.0:
        lon = lon0 + lon_dot_ew * tau
        lon_d = lon_dot_ew
        lon_dd = 0.0
    else:
        es = np.sqrt(e2) * sl
        psi = np.log(np.tan(0.25 * np.pi + 0.5 * lat)) - 0.5 * np.sqrt(e2) * np.log(
            (1.0 + es) / (1.0 - es))
        w = 1.0 - e2 * sl * sl
        dpsi = (1.0 - e2) / (w * cl)
        ddpsi = (1.0 - e2) * (2.0 * e2 * sl * cl * cl + w * sl) / (w * w * cl * cl)
        lon = lon0 + tan_a * (psi - psi0)
        lon_d = tan_a * dpsi * lat_dot
        lon_dd = tan_a * ddpsi * lat_dot * lat_dot
    so = np.sin(lon)
    co = np.cos(lon)
    east = np.array([-so, co, 0.0])
    north = np.array([-sl * co, -sl * so, cl])
    up = np.array([cl * co, cl * so, sl])
    horiz = np.array([co, so, 0.0])
    for j in range(3):
        # u' = lat' n + lon' cos(lat) e;  n' = -lat' u - lon' sin(lat) e;
        # e' = -lon' (cos(lat) u - sin(lat) n) = -lon' h
        u1[j] = lat_dot * north[j] + lon_d * cl * east[j]
        n1 = -lat_dot * up[j] - lon_d * sl * east[j]
        e1 = -lon_d * horiz[j]
        u2[j] = (lat_dot * n1 + lon_dd * cl * east[j] - lon_d * sl * lat_dot * east[j]
                 + lon_d * cl * e1)
        c_et[j, 0] = sa * east[j] + ca * north[j]
        c_et[j, 1] = sa * north[j] - ca * east[j]
        c_et[j, 2] = up[j]
    for j in range(3):
        w_et[j] = (c_et[2, j] * lon_d - lat_dot * (c_et[0, j] * east[0] + c_et[1, j] * east[1]
                                                   + c_et[2, j] * east[2]))


@njit
def _trajectory(t, seg, seg_kind, seg_t0, seg_c0, seg_axis, seg_f, h0, params, out3, dcm,
                blk_sc, row_sc, blk_row):
    """The trajectory of the module doc at the times ``t`` (M,) [s] on segments ``seg`` (M,).

    Segment tables: ``seg_kind`` (S,), ``seg_t0`` (S,) start [s], ``seg_c0`` (S, 3, 3) track
    frame at the start, ``seg_axis`` (S, 3), ``seg_f`` (S, 12) (rate0, acc of a rotation;
    the rhumb parameters of :func:`_track_rhumb`). ``params`` (3, 4, 3): amplitudes,
    angular frequencies [rad/s] and phases [rad] of the three sinusoids of roll, pitch,
    yaw [rad] and heave [m]. Writes ``out3[0..4]`` (M, 3): ECEF position, ECEF velocity,
    ``omega_iv_v``, ``f_v``, the normal ``u``; ``dcm`` (M, 3, 3): ``C_e_v``.

    The sinusoids' ``sin``/``cos(w t + phase)`` are computed here, or, for times that are
    K nodes of each of B blocks (``t[b K + j] = s_b + o_{u j}``,
    :meth:`Vehicle.rates_forces_blocks`), by angle addition from ``blk_sc`` (2, B, 4, 3):
    sin, cos of ``w s_b + phase``, ``row_sc`` (2, U, K, 4, 3): sin, cos of ``w o_{u j}``,
    and ``blk_row`` (B,): each block's row ``u``; ``blk_sc`` (2, 0, 4, 3) otherwise.
    """
    n_blk = blk_sc.shape[1]
    kk = row_sc.shape[2]
    e2 = earth.E2
    a_eq = earth.A
    ang = np.empty((4, 3))      # value, rate, second derivative of roll, pitch, yaw, heave
    u = np.empty(3)
    u1 = np.empty(3)
    u2 = np.empty(3)
    c_et = np.empty((3, 3))
    w_et = np.empty(3)
    w_dot = np.empty(3)
    c_ev = np.empty((3, 3))
    c_tv = np.empty((3, 3))
    for i in range(t.shape[0]):
        ti = t[i]
        k = seg[i]
        tau = ti - seg_t0[k]
        for ax in range(4):
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            for q in range(params.shape[2]):
                amp = params[0, ax, q]
                w = params[1, ax, q]
                if n_blk > 0:
                    bb = i // kk
                    ur, jj = blk_row[bb], i - bb * kk
                    s_b, c_b = blk_sc[0, bb, ax, q], blk_sc[1, bb, ax, q]
                    s_o, c_o = row_sc[0, ur, jj, ax, q], row_sc[1, ur, jj, ax, q]
                    sa = s_b * c_o + c_b * s_o
                    ca = c_b * c_o - s_b * s_o
                else:
                    arg = w * ti + params[2, ax, q]
                    sa = np.sin(arg)
                    ca = np.cos(arg)
                s0 += amp * sa
                s1 += amp * w * ca
                s2 -= amp * w * w * sa
            ang[ax, 0] = s0
            ang[ax, 1] = s1
            ang[ax, 2] = s2
        if seg_kind[k] == SEG_RHUMB:
            _track_rhumb(seg_f[k], tau, c_et, u1, u2, w_et)
            for j in range(3):
                u[j] = c_et[j, 2]
        else:
            _track_rotation(seg_c0[k], seg_axis[k], seg_f[k, 0], seg_f[k, 1], tau, c_et,
                            w_et, w_dot)
            for j in range(3):
                u[j] = c_et[j, 2]
            # u' = C (w x e3), u'' = C (w x (w x e3) + w' x e3)
            a0 = w_et[1]
            a1 = -w_et[0]
            b0 = -w_et[2] * a1 + w_dot[1]
            b1 = w_et[2] * a0 - w_dot[0]
            b2 = w_et[0] * a1 - w_et[1] * a0
            for j in range(3):
                u1[j] = c_et[j, 0] * a0 + c_et[j, 1] * a1
                u2[j] = c_et[j, 0] * b0 + c_et[j, 1] * b1 + c_et[j, 2] * b2
        uz = u[2]
        uzd = u1[2]
        uzdd = u2[2]
        s = 1.0 - e2 * uz * uz
        sq = np.sqrt(s)
        s15 = s * sq                    # s^1.5, s^2.5 without pow()
        rn = a_eq / sq
        rnd = a_eq * e2 * uz * uzd / s15
        rndd = a_eq * e2 * ((uzd * uzd + uz * uzdd) / s15
                            + 3.0 * e2 * uz * uz * uzd * uzd / (s15 * s))
        h = h0 + ang[3, 0]
        hd = ang[3, 1]
        hdd = ang[3, 2]
        for j in range(3):
            dj = 1.0 - e2 if j == 2 else 1.0
            out3[0, i, j] = rn * dj * u[j] + h * u[j]
            out3[1, i, j] = rnd * dj * u[j] + rn * dj * u1[j] + hd * u[j] + h * u1[j]
            out3[3, i, j] = (rndd * dj * u[j] + 2.0 * rnd * dj * u1[j] + rn * dj * u2[j]
                             + hdd * u[j] + 2.0 * hd * u1[j] + h * u2[j])
            out3[4, i, j] = u[j]
        # u is the ellipsoid's unit normal: sin(lat) = u_z
        g = gravity_of_sin2_s(uz * uz / (u[0] * u[0] + u[1] * u[1] + uz * uz), h)
        vx = out3[1, i, 0]
        vy = out3[1, i, 1]
        # f_e = p'' + 2 omega_ie x p' + gamma u  (stored in out3[3] for now)
        out3[3, i, 0] += -2.0 * OMEGA_IE * vy + g * u[0]
        out3[3, i, 1] += 2.0 * OMEGA_IE * vx + g * u[1]
        out3[3, i, 2] += g * u[2]
        # sea-state attitude C_t_v = Rz(psi) Ry(theta) Rx(phi)
        cr = np.cos(ang[0, 0])
        sr = np.sin(ang[0, 0])
        cp = np.cos(ang[1, 0])
        sp = np.sin(ang[1, 0])
        cy = np.cos(ang[2, 0])
        sy = np.sin(ang[2, 0])
        c_tv[0, 0] = cy * cp
        c_tv[0, 1] = cy * sp * sr - sy * cr
        c_tv[0, 2] = cy * sp * cr + sy * sr
        c_tv[1, 0] = sy * cp
        c_tv[1, 1] = sy * sp * sr + cy * cr
        c_tv[1, 2] = sy * sp * cr - cy * sr
        c_tv[2, 0] = -sp
        c_tv[2, 1] = cp * sr
        c_tv[2, 2] = cp * cr
        for r in range(3):
            for c in range(3):
                c_ev[r, c] = (c_et[r, 0] * c_tv[0, c] + c_et[r, 1] * c_tv[1, c]
                              + c_et[r, 2] * c_tv[2, c])
                dcm[i, r, c] = c_ev[r, c]
        rd = ang[0, 1]
        pd = ang[1, 1]
        yd = ang[2, 1]
        w_tv0 = rd - yd * sp
        w_tv1 = pd * cr + yd * sr * cp
        w_tv2 = -pd * sr + yd * cr * cp
        for c in range(3):
            # C_v_e omega_ie_e + C_v_t omega_et_t + omega_tv_v
            w = (c_ev[2, c] * OMEGA_IE + c_tv[0, c] * w_et[0] + c_tv[1, c] * w_et[1]
                 + c_tv[2, c] * w_et[2])
            w += w_tv0 if c == 0 else (w_tv1 if c == 1 else w_tv2)
            out3[2, i, c] = w
        f0 = out3[3, i, 0]
        f1 = out3[3, i, 1]
        f2 = out3[3, i, 2]
        for c in range(3):
            out3[3, i, c] = c_ev[0, c] * f0 + c_ev[1, c] * f1 + c_ev[2, c] * f2


__all__ = ["SECTION", "SEA_STATES", "SEA_PHASES_DEG", "AXES", "VehicleConfig", "Vehicle",
           "VehicleState", "MOTION_STATIC", "MOTION_MOORED", "MOTION_TRANSIT",
           "TRACK_GREAT_CIRCLE", "TRACK_RHUMB", "RHUMB_MAX_LAT_DEG", "SEG_ROTATION", "SEG_RHUMB",
           "rotation_floats", "rhumb_segment", "rhumb_latitude_limit_s"]
