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
``speed_kn`` on a great circle with the sea-state motion on top). ``sea_state``
names the default amplitudes and periods (:data:`SEA_STATES`); each axis's three
sinusoids can be overridden by the ``*_amplitude_*``, ``*_period_s`` and
``*_phase_deg`` keys.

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

Sea-state motion
----------------
Roll ``phi``, pitch ``theta`` and yaw ``psi`` of ``base_link`` relative to the track
frame, and heave (added to the height), each a sum of three sinusoids
``sum_k A_k sin(2 pi t / T_k + p_k)``; ``C_t_v = Rz(psi) Ry(theta) Rx(phi)`` (the vehicle's
attitude is described by Euler angles, as ship motion is; the gimbal never is), and

    omega_tv_v = (phi' - psi' sin(theta), theta' cos(phi) + psi' sin(phi) cos(theta),
                  -theta' sin(phi) + psi' cos(phi) cos(theta))
    omega_iv_v = C_v_e omega_ie_e + C_v_t omega_et_t + omega_tv_v,   f_v = C_v_e f_e.

A random sea (seeded, with a spectrum) and waypoint routes are not built yet; see
docs/vehicle.md.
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
from rins_common.earth import OMEGA_IE, normal_gravity_s
from rins_common.errors import UserError
from rins_common.jit import njit
from rins_common.rotation import dcm_to_quat
from rins_common.site import Site
from rins_common.units import DEG, KNOT, NS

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
        "circle with sea-state motion)", kind="choice",
        choices=(MOTION_STATIC, MOTION_MOORED, MOTION_TRANSIT)),
    Key("sea_state", "moderate", "named sea state giving the default amplitudes and periods "
        "(docs/vehicle.md); ignored by static", kind="choice", choices=tuple(SEA_STATES)),
    Key("heading_deg", 90.0, "mean heading, and initial course of a transit, clockwise from "
        "true North [deg] (90: east, the static vehicle's)", lo=-360.0, hi=360.0),
    Key("speed_kn", 15.0, "speed over ground of a transit [kn] (1 kn = 1852 m/h)",
        lo=0.0, hi=60.0),
    *(k for axis in AXES for k in _axis_keys(axis)),
), doc="The vehicle the gimbal sits on (docs/vehicle.md): static, moored with sea-state "
       "motion, or under way. The site is where it is at t = 0.")


@dataclass(frozen=True)
class VehicleConfig:
    """Validated vehicle keys (see :data:`SECTION`).

    Attributes
    ----------
    motion : str
        ``static``, ``moored`` or ``transit``.
    heading_deg, speed_kn : float
        Mean heading (clockwise from North) [deg]; transit speed [kn].
    amplitude, period_s, phase_rad : (4, 3) ndarray
        Per axis (roll, pitch, yaw [rad], heave [m]) the three sinusoids.
    """

    motion: str = MOTION_STATIC
    sea_state: str = "moderate"
    heading_deg: float = 90.0
    speed_kn: float = 15.0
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
        for i, axis in enumerate(("roll", "pitch")):
            if np.sum(amp[i]) >= 90.0 * DEG:
                raise UserError(
                    f"{prefix}.{axis}_amplitude_deg: {list(np.round(amp[i] / DEG, 6))} tips the "
                    "ship past 90 deg; allowed: amplitudes summing to less than 90 deg")
        for arr in (amp, per, pha):
            arr.flags.writeable = False
        return cls(motion=v["motion"], sea_state=v["sea_state"], heading_deg=v["heading_deg"],
                   speed_kn=v["speed_kn"], amplitude=amp, period_s=per, phase_rad=pha)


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
        #: Rate of the great-circle angle sigma [rad/s].
        self.sigma_dot = config.speed_m_s * inv_r
        # yaw of the track frame in ENU at the start: x along the course
        self._yaw0 = 0.5 * math.pi - a
        amp = np.array(config.amplitude, dtype=float)
        # heave is relative to the site height; the attitude angles relative to the track
        self._params = np.ascontiguousarray(np.stack(
            [amp, 2.0 * math.pi / np.array(config.period_s), np.array(config.phase_rad)]))
        self._h0 = h0

    @property
    def max_rate_rad_s(self) -> float:
        """Highest angular frequency of the sea-state motion [rad/s] (for quadrature)."""
        w = self._params[1][self._params[0] != 0.0]
        return float(np.max(w)) if len(w) else 0.0

    def kinematics(self, t_s: ArrayLike) -> tuple[NDArray, ...]:
        """Raw trajectory at float times ``t_s`` (M,) [s] (the quadrature nodes).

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
        out3 = np.empty((5, m, 3))
        dcm = np.empty((m, 3, 3))
        _trajectory(t, self.u0_e, self.d0_e, self.sigma_dot, self._h0, self._params,
                    out3, dcm)
        return out3[0], out3[1], out3[2], out3[3], dcm, out3[4]

    def state(self, t_ns: ArrayLike) -> VehicleState:
        """The vehicle's state at integer stamps ``t_ns`` (N,) [ns]."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        pos_e, vel_e, w_iv_v, f_v, dcm_e_v, up_e = self.kinematics(t / NS)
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
        for k in range(3):      # the kernel's order of summation: the same bits
            out = out + a[k] * np.sin(w[k] * t[..., 0] + p[k])
        return out


@njit
def _trajectory(t, u0, d0, sigma_dot, h0, params, out3, dcm):
    """The trajectory of the module doc at the times ``t`` (M,) [s].

    ``params`` (3, 4, 3): amplitudes, angular frequencies [rad/s] and phases [rad] of the
    three sinusoids of roll, pitch, yaw [rad] and heave [m]. Writes ``out3[0..3]`` (M, 3):
    ECEF position, ECEF velocity, ``omega_iv_v``, ``f_v``, the normal ``u``; ``dcm``
    (M, 3, 3): ``C_e_v``.
    """
    e2 = earth.E2
    a_eq = earth.A
    y0 = np.empty(3)
    y0[0] = u0[1] * d0[2] - u0[2] * d0[1]
    y0[1] = u0[2] * d0[0] - u0[0] * d0[2]
    y0[2] = u0[0] * d0[1] - u0[1] * d0[0]
    ang = np.empty((4, 3))      # value, rate, second derivative of roll, pitch, yaw, heave
    u = np.empty(3)
    d = np.empty(3)
    c_ev = np.empty((3, 3))
    for i in range(t.shape[0]):
        ti = t[i]
        for ax in range(4):
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            for k in range(3):
                amp = params[0, ax, k]
                w = params[1, ax, k]
                arg = w * ti + params[2, ax, k]
                sa = np.sin(arg)
                s0 += amp * sa
                s1 += amp * w * np.cos(arg)
                s2 -= amp * w * w * sa
            ang[ax, 0] = s0
            ang[ax, 1] = s1
            ang[ax, 2] = s2
        sig = sigma_dot * ti
        cs = np.cos(sig)
        sn = np.sin(sig)
        for j in range(3):
            u[j] = cs * u0[j] + sn * d0[j]
            d[j] = -sn * u0[j] + cs * d0[j]
        # u' = sigma_dot d, u'' = -sigma_dot^2 u
        uz = u[2]
        uzd = sigma_dot * d[2]
        uzdd = -sigma_dot * sigma_dot * uz
        s = 1.0 - e2 * uz * uz
        rn = a_eq / np.sqrt(s)
        rnd = a_eq * e2 * uz * uzd / s ** 1.5
        rndd = a_eq * e2 * ((uzd * uzd + uz * uzdd) / s ** 1.5
                            + 3.0 * e2 * uz * uz * uzd * uzd / s ** 2.5)
        h = h0 + ang[3, 0]
        hd = ang[3, 1]
        hdd = ang[3, 2]
        for j in range(3):
            dj = 1.0 - e2 if j == 2 else 1.0
            ud = sigma_dot * d[j]
            udd = -sigma_dot * sigma_dot * u[j]
            out3[0, i, j] = rn * dj * u[j] + h * u[j]
            out3[1, i, j] = rnd * dj * u[j] + rn * dj * ud + hd * u[j] + h * ud
            out3[3, i, j] = (rndd * dj * u[j] + 2.0 * rnd * dj * ud + rn * dj * udd
                             + hdd * u[j] + 2.0 * hd * ud + h * udd)
        lat = np.arctan2(uz, np.sqrt(u[0] * u[0] + u[1] * u[1]))
        for j in range(3):
            out3[4, i, j] = u[j]
        g = normal_gravity_s(lat, h)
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
        c_tv = np.empty((3, 3))
        c_tv[0, 0] = cy * cp
        c_tv[0, 1] = cy * sp * sr - sy * cr
        c_tv[0, 2] = cy * sp * cr + sy * sr
        c_tv[1, 0] = sy * cp
        c_tv[1, 1] = sy * sp * sr + cy * cr
        c_tv[1, 2] = sy * sp * cr - cy * sr
        c_tv[2, 0] = -sp
        c_tv[2, 1] = cp * sr
        c_tv[2, 2] = cp * cr
        # C_e_v = [d y u] C_t_v
        for r in range(3):
            for c in range(3):
                c_ev[r, c] = d[r] * c_tv[0, c] + y0[r] * c_tv[1, c] + u[r] * c_tv[2, c]
                dcm[i, r, c] = c_ev[r, c]
        rd = ang[0, 1]
        pd = ang[1, 1]
        yd = ang[2, 1]
        w_tv0 = rd - yd * sp
        w_tv1 = pd * cr + yd * sr * cp
        w_tv2 = -pd * sr + yd * cr * cp
        for c in range(3):
            # C_v_e omega_ie_e + C_v_t (0, sigma_dot, 0) + omega_tv_v
            w = c_ev[2, c] * OMEGA_IE + c_tv[1, c] * sigma_dot
            w += w_tv0 if c == 0 else (w_tv1 if c == 1 else w_tv2)
            out3[2, i, c] = w
        f0 = out3[3, i, 0]
        f1 = out3[3, i, 1]
        f2 = out3[3, i, 2]
        for c in range(3):
            out3[3, i, c] = c_ev[0, c] * f0 + c_ev[1, c] * f1 + c_ev[2, c] * f2


__all__ = ["SECTION", "SEA_STATES", "SEA_PHASES_DEG", "AXES", "VehicleConfig", "Vehicle",
           "VehicleState", "MOTION_STATIC", "MOTION_MOORED", "MOTION_TRANSIT"]
