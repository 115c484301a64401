"""Strapdown mechanization in geodetic latitude, longitude and height on WGS-84 (ROS-free).

Chunk-oriented: :class:`Strapdown` carries every piece of state between calls
(position, velocity, attitude and the previous increments used by the coning and
sculling terms), so the result does not depend on how the samples are chunked. The
sequential inner loop is one compiled kernel (:func:`rins_common.jit.njit`; set
``RINS_NO_JIT=1`` for the interpreted reference).

Frames and symbols
------------------
* ``n``: local-level ENU at the current position; ``b``: the frame being navigated,
  either the IMU block ``rins_imu`` (``ins.nav_frame: block``) or the vehicle
  ``base_link`` (``ins.nav_frame: vehicle``, from un-rotated increments).
* ``q_nb`` (``rot_n_b``): quaternion b -> n, scalar last (:mod:`rins_common.rotation`).
* Sample k covers ``[t_{k-1}, t_k]``, ``dt = t_k - t_{k-1}``; ``dtheta_k`` and
  ``dv_k`` are the integrals of the measured angular rate and specific force over it
  (what an RLG/accelerometer pulse counter delivers), in b axes.

Equations (one update per sample, k-1 -> k)
-------------------------------------------
Earth model at the position of k-1 (``rins_common.earth``):
``M + h, N + h`` principal radii, ``g`` normal gravity, and

    omega_ie_n = (0, W cos L, W sin L)                                      (S1)
    omega_en_n = (-vN / (M + h), vE / (N + h), vE tan L / (N + h))          (S2)
    zeta       = (omega_ie_n + omega_en_n) dt                               (S3)

Attitude, rotation vector with two-sample (previous-sample) coning correction:

    phi_k = dtheta_k + dtheta_{k-1} x dtheta_k / 12                         (S4)
    q_nb(k) = exp(-zeta) * q_nb(k-1) * exp(phi_k)                           (S5)

Turn boundaries (S4a; W5 of :mod:`rins_ins.wander`, the same function): the two-sample
terms (S4, S7) take the rate's change from the previous increments, but where the
gimbal starts or stops a turn its rate steps, and the step times the Earth rate (the
vehicle's rate on a ship) and the specific force gives false first-order terms
``r x (W T) / 12`` and ``r x dv / 12`` per boundary (0.11 m of error-free floor in 2 h at
10 Hz). With the gimbal's rotation over each sample from the encoders, ``r_k``
(``Strapdown.update(gimbal_b=...)``; the Navigator passes it in block mode), the
previous increments are taken as the block would have measured them turning as it
does now, with ``d = r_k - r_{k-1}``:

    dtheta_{k-1} <- r_k + (I + [d x] / 2) (dtheta_{k-1} - r_{k-1})
    dv_{k-1}     <- (I + [d x] / 2) dv_{k-1}                                (S4a)

unchanged within a turn or a stop (d = 0); exact to second order at both boundaries.
What is left is third order, the in-turn residual (docs/navigation.md, "Floor against
the IMU rate").

Velocity, with the rotation and sculling compensation of the specific-force
increment resolved in b(k-1), then in n(k-1), then rotated to n(k) to first order:

    dv_rot  = dtheta_k x dv_k / 2 + dtheta_k x (dtheta_k x dv_k) / 6        (S6)
    dv_scul = (dtheta_{k-1} x dv_k + dv_{k-1} x dtheta_k) / 12              (S7)
    dv_sf_n = (I - [zeta x] / 2) C_nb(k-1) (dv_k + dv_rot + dv_scul)        (S8)
    v(k) = v(k-1) + dv_sf_n + (g_n - (2 omega_ie_n + omega_en_n) x v(k-1)) dt   (S9)

with ``g_n = (0, 0, -g)``. The second term of (S6) is the second-order part of
the rotation correction (Savage 1998): without it a block turning at 12 deg/s
about a horizontal axis sees a specific-force scale error of ``theta^2 / 6``
(7e-7 g at 100 Hz) along gravity. Position, trapezoidal in velocity:

    L(k) = L(k-1) + (vN(k-1) + vN(k)) dt / (2 (M + h))                      (S10)
    l(k) = l(k-1) + (vE(k-1) + vE(k)) dt / (2 (N + h) cos L)                (S11)
    h(k) = h(k-1) + (vU(k-1) + vU(k)) dt / 2    (vertical: free)            (S12)

Vertical channel: ``ins.vertical: hold`` (default) sets ``h = height_ref_m`` and
``vU = 0`` after every update, the way a moored ship's INS is aided by its known
height (sea level); ``ins.height_reference: external`` instead holds it to a measured
height stream through a damping loop (H1-H3, wander kernel only: :mod:`rins_ins.wander`).
``free`` integrates (S12); it is unstable (the gravity
gradient ``2 g / R`` gives a divergence time constant ``sqrt(R / 2g)`` of about
570 s), so free-inertial height is only meaningful for minutes.

``ins.mechanization: wander`` runs the same algorithm in a wander-azimuth frame
(:mod:`rins_ins.wander`), valid at the poles; the default ``geodetic`` is this kernel.

Outputs: the state at the output stamps (``ins.output_rate_hz``), decimated inside
the kernel. An output stamp that falls inside a sample interval is interpolated
linearly (position, velocity) and by normalised linear blend (attitude) between
the states at the interval's ends; a stamp on a sample stamp is copied exactly.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common import earth
from rins_common.earth import OMEGA_IE, normal_gravity_s, principal_radii_s
from rins_common.jit import njit
from rins_common.rotation import (
    IDENTITY,
    qmul_s,
    qnormalize_s,
    qrotate_s,
    qrotvec_s,
    quat_from_rotvec,
    quat_mul,
)
from rins_common.site import Site
from rins_common.timing import sample_index, sample_times_ns
from rins_common.units import ARCSEC

from .config import MECHANIZATION_WANDER, InsConfig
from .wander import carried_from_geodetic, geodetic_state, gimbal_step_s, wander_kernel

# The records crossing the kernel boundary: numpy structured arrays, read and written by
# field name on both sides (numba compiles field access to fixed offsets: no cost).

#: The state the kernel carries between calls (a record array of length 1).
CARRIED = np.dtype([
    ("lat_rad", np.float64), ("lon_rad", np.float64), ("height_m", np.float64),
    ("vel_n", np.float64, (3,)),        # ENU [m/s]
    ("rot_n_b", np.float64, (4,)),      # q_nb (x, y, z, w)
    ("prev_dtheta", np.float64, (3,)),  # the previous sample's increments, for the coning
    ("prev_dv", np.float64, (3,)),      # and sculling terms [rad], [m/s]
    ("has_prev", np.bool_),             # a previous sample exists
    ("prev_gimbal", np.float64, (3,)),  # the previous sample's gimbal rotation (S4a) [rad]
], align=True)

#: The kernel's settings (a record array of length 1): the vertical channel.
SETTINGS = np.dtype([
    ("hold_height", np.bool_),          # ins.vertical: hold to the site height
    ("height_ref_m", np.float64),       # the height it is held at [m]
    ("external_height", np.bool_),      # hold to the external reference (wander kernel, H1-H3)
    ("height_gains", np.float64, (3,)),  # its loop gains k1, k2, k3 [1/s, 1/s^2, 1/s^3]
], align=True)

#: One output of the kernel, at an output stamp: the fields of :class:`NavOutputs`
#: but the stamp, by the same names (an (M,) record array; NavOutputs holds its fields).
OUTPUT = np.dtype([
    ("lat_rad", np.float64), ("lon_rad", np.float64), ("height_m", np.float64),
    ("vel_n", np.float64, (3,)), ("rot_n_b", np.float64, (4,)),
    ("sample", np.int64),               # index in the chunk of the sample holding the stamp
    ("frac", np.float64),               # position of the stamp in its interval
], align=True)


@dataclass(frozen=True)
class NavState:
    """Navigation state at one instant.

    Attributes
    ----------
    t_ns : int
        Time [ns] of simulated time.
    lat_rad, lon_rad, height_m : float
        Geodetic latitude, longitude [rad] and height above the ellipsoid [m] (WGS-84).
    vel_n : (3,) ndarray
        Velocity over the Earth in ENU [m/s].
    rot_n_b : (4,) ndarray
        Attitude quaternion b -> ENU of the navigated frame (block or vehicle).
    """

    t_ns: int
    lat_rad: float
    lon_rad: float
    height_m: float
    vel_n: NDArray = field(default_factory=lambda: np.zeros(3))
    rot_n_b: NDArray = field(default_factory=lambda: IDENTITY.copy())


@dataclass(frozen=True)
class NavOutputs:
    """Navigation state at M output stamps.

    Attributes
    ----------
    t_ns : (M,) int64
        Output stamps [ns].
    lat_rad, lon_rad, height_m : (M,)
        Geodetic position [rad, rad, m].
    vel_n : (M, 3)
        ENU velocity [m/s].
    rot_n_b : (M, 4)
        Attitude quaternion b -> ENU of the navigated frame.
    sample : (M,) int64
        Index, within the chunk, of the sample whose interval ``(t_ns[i], t_ns[i+1]]``
        contains the stamp.
    frac : (M,) float
        Position of the stamp in that interval (1.0 on the sample stamp itself).

    Notes
    -----
    All but ``t_ns`` are fields of the kernel's one :data:`OUTPUT` record array (views,
    so not contiguous); the outputs of a chunk without an output stamp are one shared,
    read-only instance.
    """

    t_ns: NDArray
    lat_rad: NDArray
    lon_rad: NDArray
    height_m: NDArray
    vel_n: NDArray
    rot_n_b: NDArray
    sample: NDArray
    frac: NDArray

    def __len__(self) -> int:
        return len(self.t_ns)


def initial_state(site: Site, config: InsConfig, rot_vehicle_imu0: ArrayLike = IDENTITY,
                  t0_ns: int = 0, vehicle0: NavState | None = None) -> NavState:
    """Initial state from truth (the moored site) plus the configured initial errors.

    Truth: the site's position, zero velocity, ``rot_n_vehicle`` of the site and the
    gimbal at ``rot_vehicle_imu0`` (identity at t = 0: every schedule starts at zero);
    on a moving vehicle, ``vehicle0`` instead (its position, velocity and
    ``rot_n_b = rot_n_vehicle``: what a real INS is initialised with).

    Parameters
    ----------
    site : Site
        The moored vehicle's site.
    config : InsConfig
        ``nav_frame`` selects the navigated frame; ``initial_*_error_*`` the errors:
        attitude as small ENU rotation angles ``psi`` with ``q_est = exp(psi) q_true``
        (the convention of :func:`rins_common.rotation.small_angle_error`), velocity
        ENU [m/s], position E, N, U [m] (U is ignored with ``vertical: hold``).
    rot_vehicle_imu0 : (4,) array_like
        Gimbal attitude at ``t0_ns`` (block mode only).
    t0_ns : int
        Time of the state [ns].
    vehicle0 : NavState, optional
        The vehicle's true state at ``t0_ns`` (navigated frame = base_link).
    """
    if vehicle0 is None:
        vehicle0 = NavState(t_ns=int(t0_ns), lat_rad=site.lat_rad, lon_rad=site.lon_rad,
                            height_m=site.height_m, vel_n=np.zeros(3),
                            rot_n_b=np.asarray(site.rot_n_vehicle, dtype=float))
    rot_n_b = np.asarray(vehicle0.rot_n_b, dtype=float)
    if config.nav_frame == "block":
        rot_n_b = quat_mul(rot_n_b, np.asarray(rot_vehicle_imu0, dtype=float))
    psi_n = np.asarray(config.initial_attitude_error_arcsec, dtype=float) * ARCSEC
    rot_n_b = quat_mul(quat_from_rotvec(psi_n), rot_n_b)
    de, dn, du = (float(x) for x in config.initial_position_error_m)
    lat0, h0 = vehicle0.lat_rad, vehicle0.height_m
    rm_h, rn_h = earth.principal_radii(lat0, h0)
    lat = lat0 + dn / float(rm_h)
    lon = vehicle0.lon_rad + de / (float(rn_h) * np.cos(lat0))
    height = h0 + (0.0 if config.hold_height else du)
    # (the velocity's U part is the true heave rate with height_reference: external)
    vel = np.asarray(config.initial_velocity_error_m_s, dtype=float) + vehicle0.vel_n
    if config.hold_height:
        vel[2] = 0.0
    return NavState(t_ns=int(t0_ns), lat_rad=float(lat), lon_rad=float(lon),
                    height_m=float(height), vel_n=vel, rot_n_b=rot_n_b / np.linalg.norm(rot_n_b))


def output_times_ns(rate_hz: float, t0_ns: int, t1_ns: int) -> NDArray:
    """Output stamps ``t_j = round(j * 1e9 / rate_hz)``, j >= 1, with ``t0 < t_j <= t1``.

    Uses :func:`rins_common.timing.sample_times_ns`, so output stamps are exactly
    the truth topics' stamps.
    """
    if t1_ns <= t0_ns:
        return np.zeros(0, dtype=np.int64)
    # integer index arithmetic first: most chunks of the node (one sample) hold no output
    j0 = max(0, sample_index(rate_hz, t0_ns)) + 1
    j1 = sample_index(rate_hz, t1_ns) + 1
    return sample_times_ns(rate_hz, j0, j1) if j1 > j0 else np.zeros(0, dtype=np.int64)


@njit
def _kernel(t_ns, dth, dv, out_t, settings, carried, out, gimbal):
    """Sequential strapdown over N samples (equations S1-S12 of the module docstring).

    ``settings`` (:data:`SETTINGS`) and ``carried`` (:data:`CARRIED`, updated in place)
    are record arrays of length 1; the state at the ``out_t`` stamps is written to ``out``
    (:data:`OUTPUT`, at least as long as ``out_t``); ``gimbal`` (N, 3) the gimbal's
    rotation over each sample in b axes (S4a), or (0, 3) without. Returns the number of
    outputs written.
    """
    st = carried[0]
    hold = settings[0]["hold_height"]
    h_ref = settings[0]["height_ref_m"]
    n = dth.shape[0]
    n_out = out_t.shape[0]
    m = 0
    q = np.empty(4)
    qa = np.empty(4)
    qb = np.empty(4)
    qt = np.empty(4)
    rv = np.empty(3)
    lat = st["lat_rad"]
    lon = st["lon_rad"]
    h = st["height_m"]
    vel = st["vel_n"]
    ve = vel[0]
    vn = vel[1]
    vu = vel[2]
    q[:] = st["rot_n_b"]
    pdth = st["prev_dtheta"]
    p0 = pdth[0]
    p1 = pdth[1]
    p2 = pdth[2]
    pdv = st["prev_dv"]
    u0 = pdv[0]
    u1 = pdv[1]
    u2 = pdv[2]
    has_prev = st["has_prev"]
    pg = st["prev_gimbal"]
    g0, g1, g2 = pg[0], pg[1], pg[2]
    use_gimbal = gimbal.shape[0] == n
    # skip output stamps at or before the chunk start (written by the previous chunk)
    while m < n_out and out_t[m] <= t_ns[0]:
        m += 1
    n_written = 0
    for k in range(n):
        dt = (t_ns[k + 1] - t_ns[k]) * 1e-9
        a0 = dth[k, 0]
        a1 = dth[k, 1]
        a2 = dth[k, 2]
        b0 = dv[k, 0]
        b1 = dv[k, 1]
        b2 = dv[k, 2]
        # Earth model at k-1 (S1-S3)
        sl = np.sin(lat)
        cl = np.cos(lat)
        rm_h, rn_h = principal_radii_s(lat, h)
        g = normal_gravity_s(lat, h)
        wie1 = OMEGA_IE * cl
        wie2 = OMEGA_IE * sl
        wen0 = -vn / rm_h
        wen1 = ve / rn_h
        wen2 = ve * sl / (cl * rn_h)
        z0 = wen0 * dt
        z1 = (wie1 + wen1) * dt
        z2 = (wie2 + wen2) * dt
        # specific-force increment in b(k-1) (S6, S7)
        c0 = a1 * b2 - a2 * b1
        c1 = a2 * b0 - a0 * b2
        c2 = a0 * b1 - a1 * b0
        s0 = b0 + 0.5 * c0 + (a1 * c2 - a2 * c1) / 6.0
        s1 = b1 + 0.5 * c1 + (a2 * c0 - a0 * c2) / 6.0
        s2 = b2 + 0.5 * c2 + (a0 * c1 - a1 * c0) / 6.0
        ph0 = a0
        ph1 = a1
        ph2 = a2
        if use_gimbal:
            # (S4a) the previous increments as if the gimbal had turned as it does now
            r0, r1, r2 = gimbal[k, 0], gimbal[k, 1], gimbal[k, 2]
            p0, p1, p2, u0, u1, u2 = gimbal_step_s(p0, p1, p2, u0, u1, u2, g0, g1, g2,
                                                   r0, r1, r2)
            g0, g1, g2 = r0, r1, r2
        if has_prev:
            s0 += ((p1 * b2 - p2 * b1) + (u1 * a2 - u2 * a1)) / 12.0
            s1 += ((p2 * b0 - p0 * b2) + (u2 * a0 - u0 * a2)) / 12.0
            s2 += ((p0 * b1 - p1 * b0) + (u0 * a1 - u1 * a0)) / 12.0
            # coning (S4)
            ph0 += (p1 * a2 - p2 * a1) / 12.0
            ph1 += (p2 * a0 - p0 * a2) / 12.0
            ph2 += (p0 * a1 - p1 * a0) / 12.0
        # to n(k-1), then n(k) to first order (S8)
        qrotate_s(q, s0, s1, s2, rv)
        f0 = rv[0] - 0.5 * (z1 * rv[2] - z2 * rv[1])
        f1 = rv[1] - 0.5 * (z2 * rv[0] - z0 * rv[2])
        f2 = rv[2] - 0.5 * (z0 * rv[1] - z1 * rv[0])
        # Coriolis and gravity (S9): (2 omega_ie + omega_en) x v
        w0 = wen0
        w1 = 2.0 * wie1 + wen1
        w2 = 2.0 * wie2 + wen2
        ve1 = ve + f0 - (w1 * vu - w2 * vn) * dt
        vn1 = vn + f1 - (w2 * ve - w0 * vu) * dt
        vu1 = vu + f2 - (w0 * vn - w1 * ve) * dt - g * dt
        # attitude (S5): q = exp(-zeta) * q * exp(phi)
        qrotvec_s(ph0, ph1, ph2, qa)
        qmul_s(q, qa, qt)
        qrotvec_s(-z0, -z1, -z2, qb)
        lat_old = lat
        lon_old = lon
        h_old = h
        ve_old = ve
        vn_old = vn
        vu_old = vu
        q_old0 = q[0]
        q_old1 = q[1]
        q_old2 = q[2]
        q_old3 = q[3]
        qmul_s(qb, qt, q)
        qnormalize_s(q)
        # position (S10-S12)
        if hold:
            vu1 = 0.0
        lat = lat_old + 0.5 * (vn_old + vn1) * dt / rm_h
        lon = lon_old + 0.5 * (ve_old + ve1) * dt / (rn_h * cl)
        if hold:
            h = h_ref
        else:
            h = h_old + 0.5 * (vu_old + vu1) * dt
        ve = ve1
        vn = vn1
        vu = vu1
        p0 = a0
        p1 = a1
        p2 = a2
        u0 = b0
        u1 = b1
        u2 = b2
        has_prev = True
        # outputs at the stamps inside (t_{k-1}, t_k]
        t_end = t_ns[k + 1]
        while m < n_out and out_t[m] <= t_end:
            o = out[n_written]
            o_vel = o["vel_n"]
            o_q = o["rot_n_b"]
            if out_t[m] == t_end:
                o["lat_rad"] = lat
                o["lon_rad"] = lon
                o["height_m"] = h
                o_vel[0] = ve
                o_vel[1] = vn
                o_vel[2] = vu
                for i in range(4):
                    o_q[i] = q[i]
                o["frac"] = 1.0
            else:
                fr = (out_t[m] - t_ns[k]) / (t_end - t_ns[k])
                o["lat_rad"] = lat_old + fr * (lat - lat_old)
                o["lon_rad"] = lon_old + fr * (lon - lon_old)
                o["height_m"] = h_old + fr * (h - h_old)
                o_vel[0] = ve_old + fr * (ve - ve_old)
                o_vel[1] = vn_old + fr * (vn - vn_old)
                o_vel[2] = vu_old + fr * (vu - vu_old)
                dot = q_old0 * q[0] + q_old1 * q[1] + q_old2 * q[2] + q_old3 * q[3]
                sg = 1.0 if dot >= 0.0 else -1.0
                qt[0] = (1.0 - fr) * q_old0 + fr * sg * q[0]
                qt[1] = (1.0 - fr) * q_old1 + fr * sg * q[1]
                qt[2] = (1.0 - fr) * q_old2 + fr * sg * q[2]
                qt[3] = (1.0 - fr) * q_old3 + fr * sg * q[3]
                qnormalize_s(qt)
                for i in range(4):
                    o_q[i] = qt[i]
                o["frac"] = fr
            o["sample"] = k
            n_written += 1
            m += 1
    st["lat_rad"] = lat
    st["lon_rad"] = lon
    st["height_m"] = h
    vel[0] = ve
    vel[1] = vn
    vel[2] = vu
    st["rot_n_b"][:] = q
    pdth[0] = p0
    pdth[1] = p1
    pdth[2] = p2
    pdv[0] = u0
    pdv[1] = u1
    pdv[2] = u2
    st["has_prev"] = has_prev
    pg[0], pg[1], pg[2] = g0, g1, g2
    return n_written


class Strapdown:
    """Chunk-oriented strapdown navigator of one frame (block or vehicle).

    Parameters
    ----------
    state : NavState
        Initial state (e.g. :func:`initial_state`).
    config : InsConfig
        ``vertical`` and ``output_rate_hz`` are used.
    height_ref_m : float, optional
        Reference height for ``vertical: hold`` [m]; default the initial height.

    Notes
    -----
    :meth:`update` may be called with any chunking of the sample stream: the result
    is bit-identical (the kernel is the same sequential loop; only its arguments
    are split).
    """

    def __init__(self, state: NavState, config: InsConfig, height_ref_m: float | None = None):
        self.config = config
        self._wander = config.mechanization == MECHANIZATION_WANDER
        self.height_ref_m = float(state.height_m if height_ref_m is None else height_ref_m)
        self._settings = np.zeros(1, dtype=SETTINGS)
        self._settings["hold_height"] = config.hold_height
        self._settings["height_ref_m"] = self.height_ref_m
        self._settings["external_height"] = config.external_height
        self._settings["height_gains"] = config.height_loop_gains()
        self.reset(state)

    def reset(self, state: NavState) -> None:
        """Restart from ``state`` (forgets the previous increments)."""
        height = self.height_ref_m if self.config.hold_height else state.height_m
        if self._wander:
            self._carried = carried_from_geodetic(state.lat_rad, state.lon_rad, height,
                                                  state.vel_n, state.rot_n_b)
            self._t_ns = int(state.t_ns)
            return
        st = np.zeros(1, dtype=CARRIED)
        st["lat_rad"], st["lon_rad"] = state.lat_rad, state.lon_rad
        st["height_m"] = height
        st["vel_n"] = state.vel_n
        q = np.asarray(state.rot_n_b, dtype=float)
        st["rot_n_b"] = q / np.linalg.norm(q)
        self._carried = st
        self._t_ns = int(state.t_ns)

    @property
    def t_ns(self) -> int:
        """Time of the current state [ns]."""
        return self._t_ns

    @property
    def state(self) -> NavState:
        """The current state (a copy)."""
        if self._wander:
            lat, lon, h, vel, q = geodetic_state(self._carried)
            return NavState(t_ns=self._t_ns, lat_rad=lat, lon_rad=lon, height_m=h, vel_n=vel,
                            rot_n_b=q)
        st = self._carried[0]
        return NavState(t_ns=self._t_ns, lat_rad=float(st["lat_rad"]),
                        lon_rad=float(st["lon_rad"]), height_m=float(st["height_m"]),
                        vel_n=st["vel_n"].copy(), rot_n_b=st["rot_n_b"].copy())

    def update(self, t_ns: ArrayLike, dtheta_b: ArrayLike, dv_b: ArrayLike,
               out_t_ns: ArrayLike | None = None, gimbal_b: ArrayLike | None = None,
               height_ref_m: ArrayLike | None = None) -> NavOutputs:
        """Integrate N samples; return the state at the output stamps they cover.

        Parameters
        ----------
        t_ns : (N+1,) int64
            Interval boundaries [ns]; ``t_ns[0]`` must be the current state's time.
        dtheta_b : (N, 3)
            Angle increments over the intervals [rad], b axes.
        dv_b : (N, 3)
            Velocity increments over the intervals [m/s], b axes.
        out_t_ns : (M,) int64, optional
            Output stamps; default :func:`output_times_ns` at ``output_rate_hz``.
            Only those in ``(t_ns[0], t_ns[-1]]`` are produced.
        gimbal_b : (N, 3), optional
            The gimbal's rotation over each sample in b axes [rad] (from the encoders),
            for the coning and sculling terms at turn boundaries (S4a; W5 of
            :mod:`rins_ins.wander`); None: the plain two-sample terms.
        height_ref_m : (N,), optional
            External height reference at ``t_ns[1:]`` [m] (``height_reference: external``;
            NaN: no reading, the loop coasts); None: held at the constructor's height.
        """
        t = np.ascontiguousarray(t_ns, dtype=np.int64)
        dth = np.ascontiguousarray(dtheta_b, dtype=float).reshape(-1, 3)
        dv = np.ascontiguousarray(dv_b, dtype=float).reshape(-1, 3)
        n = dth.shape[0]
        if t.shape != (n + 1,) or dv.shape != (n, 3):
            raise ValueError(f"expected t_ns (N+1,), dtheta_b and dv_b (N, 3); got "
                             f"{t.shape}, {dth.shape}, {dv.shape}")
        if int(t[0]) != self._t_ns:
            raise ValueError(f"t_ns[0] = {int(t[0])} is not the state time {self._t_ns}")
        if n and (t[1] <= t[0] if n == 1 else np.any(np.diff(t) <= 0)):
            raise ValueError("t_ns must be strictly increasing")
        if out_t_ns is None:
            out_t = output_times_ns(self.config.output_rate_hz, int(t[0]), int(t[-1]))
        else:
            out_t = np.ascontiguousarray(out_t_ns, dtype=np.int64)
        out = np.empty(len(out_t), dtype=OUTPUT) if len(out_t) else _NO_ROOM
        w = 0
        if n:
            gim = _NO_GIMBAL if gimbal_b is None else \
                np.ascontiguousarray(gimbal_b, dtype=float).reshape(n, 3)
            if self._wander:
                href = _NO_HEIGHT if height_ref_m is None else \
                    np.ascontiguousarray(height_ref_m, dtype=float).reshape(n)
                w = wander_kernel(t, dth, dv, out_t, self._settings, self._carried, out, gim,
                                  href)
            else:
                w = _kernel(t, dth, dv, out_t, self._settings, self._carried, out, gim)
            self._t_ns = int(t[-1])
        if w == 0:
            return _NO_OUTPUTS
        first = int(np.searchsorted(out_t, t[0], side="right"))
        o = out[:w]
        return NavOutputs(t_ns=out_t[first:first + w].copy(), lat_rad=o["lat_rad"],
                          lon_rad=o["lon_rad"], height_m=o["height_m"], vel_n=o["vel_n"],
                          rot_n_b=o["rot_n_b"], sample=o["sample"], frac=o["frac"])


#: No gimbal rotations given (the wander kernel's one compiled signature).
_NO_GIMBAL = np.zeros((0, 3))
#: No external height reference given.
_NO_HEIGHT = np.zeros(0)

#: Room for no output (most chunks of the node): shared, and writable, so that the kernel
#: keeps one compiled signature (nothing is ever written to it).
_NO_ROOM = np.empty(0, dtype=OUTPUT)


def _no_outputs() -> NavOutputs:
    fields = {name: np.zeros(0, dtype=OUTPUT)[name] for name in OUTPUT.names}
    fields["t_ns"] = np.zeros(0, dtype=np.int64)
    for a in fields.values():
        a.flags.writeable = False
    return NavOutputs(**fields)


#: The outputs of a chunk without an output stamp: one shared, read-only instance.
_NO_OUTPUTS = _no_outputs()


__all__ = ["NavState", "NavOutputs", "Strapdown", "initial_state", "output_times_ns"]
