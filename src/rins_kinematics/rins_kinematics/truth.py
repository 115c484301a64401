"""Exact truth increments of the IMU block of the moored RINS (ROS-free).

The vehicle is moored at a site on the rotating WGS-84 Earth (level, at rest), and
the gimbal turns the IMU block relative to the vehicle as the turntable schedule
says. The true angular rate of the block and the true specific force it feels are

    omega_ib_b(t) = rot_imu_n(t) omega_ie_n + omega_vi_i(t)          (rad/s)
    f_b(t)        = rot_imu_n(t) (0, 0, +g)                          (m/s^2)

with ``rot_n_imu = rot_n_vehicle * rot_vehicle_imu(t)``, ``omega_ie_n`` the Earth
rate in ENU and ``g`` WGS-84 normal gravity with its height term (normal gravity
already contains the centrifugal acceleration, so the specific force of a body at
rest is ``-gravity_n``). A real RLG counts angle, so each IMU sample is the
*integral* of these over its interval ``[t_{k-1}, t_k]`` (delta-theta, delta-v),
never a rotation vector: coning is the INS's business.

How the integrals are exact
---------------------------
The motion comes from :mod:`rins_kinematics.schedule` only (``breakpoints``,
``locate``, ``eval_pieces``): intervals are split at the schedule's piece
boundaries, so each sub-interval lies in one smooth piece where the block turns
about a fixed vehicle axis ``a`` by ``theta(tau)`` from the piece's reference
attitude ``q0``: ``rot_vehicle_imu = R(a, theta) q0``. For any vector ``v``
fixed in the vehicle frame (Earth rate, gravity),

    rot_imu_vehicle v = q0* [ a (a.v) + (v - a (a.v)) cos(theta) - (a x v) sin(theta) ]

so the integral needs only ``Ic = int cos(theta) dtau`` and ``Is = int sin(theta) dtau``:

* stops: ``theta`` is constant zero, ``Ic = T``, ``Is = 0`` (handled in bulk);
* constant-rate turns: ``Ic + i Is = T sinc(rate T / 2) exp(i theta_mid)`` in
  closed form (``theta_mid`` from ``eval_pieces`` at the interval middle);
* accelerating turns (acceleration-limited profiles): composite Gauss-Legendre
  on ``theta`` from ``eval_pieces`` at the nodes; ``theta`` is quadratic in time,
  the integrand entire, and 16 nodes per panel of at most 0.5 rad of turn angle
  give an error below 1e-30 relative (the remainder term is
  ``(dtheta)^32 / 32!``-small).

The gimbal's own rate ``omega_vi_i = (q0* a) rate(tau)`` has a rate linear in
time, so its integral is exactly ``(q0* a) rate(tau_mid) T``.

Lever arm (``imu.lever_arm_m``, zero by default: the paper's IMU sits at the rotation
centre): accelerometers offset by ``r`` (block axes) from the rotation centre feel, in
addition to ``-gravity``,

    omega x (omega x r) + alpha x r + 2 omega_ie_b x (omega x r)

(``omega = omega_vi_i``, ``alpha`` its derivative; centripetal, tangential, Coriolis of the
sensor's velocity over the rotating Earth), integrated in closed form within each piece,
plus the velocity *step* ``d(omega) x r`` wherever the gimbal rate jumps (the start and end
of a constant-rate turn). Neglected, and documented: the Earth's centrifugal term on the
offset (``|omega_ie|^2 r`` = 5e-10 m/s^2 for 0.1 m) and the gravity gradient over it
(3e-7 m/s^2 for 0.1 m). The angular rates do not depend on the lever arm (rigid block).

A moving vehicle (``vehicle.motion`` moored or transit)
-------------------------------------------------------
:class:`VehicleTruth` integrates the composition of the vehicle's motion
(:mod:`rins_kinematics.vehicle`) with the gimbal's,

    omega_ib_b(t) = rot_imu_vehicle(t) omega_iv_v(t) + omega_vi_i(t),   f_b(t) = rot_imu_vehicle(t) f_v(t),

by composite Gauss-Legendre quadrature within each schedule piece (error bound in its
Notes; a test holds it to 1e-12 rad and 1e-10 m/s of an adaptive quadrature). The
static vehicle keeps the closed forms above (:class:`Truth`), bit for bit.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common import earth
from rins_common.jit import njit
from rins_common.rotation import quat_conj, quat_mul, quat_rotate
from rins_common.site import Site
from rins_common.units import NS
from rins_kinematics.schedule import PHASE_TURN, Schedule

#: Gauss-Legendre order per panel for accelerating turn pieces.
GL_NODES: int = 16
#: Largest turn angle covered by one Gauss-Legendre panel [rad].
GL_PANEL_RAD: float = 0.5

_GL_X, _GL_W = np.polynomial.legendre.leggauss(GL_NODES)


@dataclass(frozen=True)
class TruthState:
    """Truth of the moored vehicle at N times (what the truth topics carry).

    Attributes
    ----------
    t_ns : (N,) int64
    lat_rad, lon_rad, height_m : float
        Geodetic position of the site (constant: moored).
    vel_n : (N, 3)
        Velocity over the Earth in ENU [m/s] (zero).
    rot_n_vehicle : (N, 4)
        Vehicle attitude, quaternion base_link -> ENU.
    omega_nv_v : (N, 3)
        Angular rate of the vehicle relative to ENU in base_link [rad/s] (zero).
    """

    t_ns: NDArray
    lat_rad: float
    lon_rad: float
    height_m: float
    vel_n: NDArray
    rot_n_vehicle: NDArray
    omega_nv_v: NDArray


def truth_state(site: Site, t_ns: ArrayLike) -> TruthState:
    """Position, velocity and vehicle attitude of the moored vehicle at ``t_ns``."""
    t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
    n = len(t)
    return TruthState(t_ns=t, lat_rad=site.lat_rad, lon_rad=site.lon_rad,
                      height_m=site.height_m, vel_n=np.zeros((n, 3)),
                      rot_n_vehicle=np.broadcast_to(site.rot_n_vehicle, (n, 4)).copy(),
                      omega_nv_v=np.zeros((n, 3)))


def earth_rate_vehicle(site: Site) -> NDArray:
    """Earth rate in the vehicle frame [rad/s], (3,): ``rot_vehicle_n omega_ie_n``."""
    return quat_rotate(quat_conj(site.rot_n_vehicle), earth.earth_rate_n(site.lat_rad))


def specific_force_vehicle(site: Site) -> NDArray:
    """Specific force of the moored vehicle in its frame [m/s^2], (3,): ``-gravity``."""
    return quat_rotate(quat_conj(site.rot_n_vehicle),
                       -earth.gravity_n(site.lat_rad, site.height_m))


class Truth:
    """Exact truth increments for one schedule and site (precomputed per piece).

    Parameters
    ----------
    schedule : Schedule
        The turntable schedule (the one source of truth for the motion).
    site : Site
        Where the vehicle is moored.
    lever_arm_m : (3,) array_like
        Position of the accelerometers' common centre relative to the gimbal's rotation
        centre, in IMU block axes [m] (``imu.lever_arm_m``); zero by default (the paper).
        See the module doc for the terms it adds to ``dv``.
    """

    def __init__(self, schedule: Schedule, site: Site,
                 lever_arm_m: ArrayLike = (0.0, 0.0, 0.0)):
        self.schedule = schedule
        self.site = site
        self.lever_arm_m = np.array(lever_arm_m, dtype=float).reshape(3)
        self._lever = bool(np.any(self.lever_arm_m != 0.0))
        p = schedule.pieces
        q0_inv = quat_conj(p.q_turn0)                          # (P, 4): vehicle -> IMU at theta=0
        a = p.axis_v                                           # (P, 3) unit turn axes (vehicle)
        self._axis_i = np.asarray(p.axis_i, dtype=float)       # turn axis in IMU axes (constant)
        self._is_turn = np.asarray(p.phase) == PHASE_TURN
        self._accel = np.asarray(p.accel, dtype=float) != 0.0
        # (P, 4, 3): rows multiply T, Ic, Is and the gimbal angle increment
        self._cw = self._coefficients(q0_inv, a, earth_rate_vehicle(site), self._axis_i)
        self._cf = self._coefficients(q0_inv, a, specific_force_vehicle(site),
                                      np.zeros_like(a))

    def _coefficients(self, q0_inv: NDArray, a: NDArray, v: NDArray, gimbal: NDArray
                      ) -> NDArray:
        """Per piece, the IMU-frame vectors multiplying ``T``, ``Ic``, ``Is``, ``dtheta``.

        At stops the first two are replaced by their sum over ``T`` (theta = 0 there):
        the whole vector ``q0* v`` rotated once, so a stop is a single product.
        """
        v = np.broadcast_to(v, a.shape)
        par = a * np.sum(a * v, axis=-1, keepdims=True)
        c_par = quat_rotate(q0_inv, par)
        c_cos = quat_rotate(q0_inv, v - par)
        c_sin = quat_rotate(q0_inv, -np.cross(a, v))
        stop = ~self._is_turn
        c_par[stop] = quat_rotate(q0_inv[stop], v[stop])
        c_cos[stop] = 0.0
        c_sin[stop] = 0.0
        return np.ascontiguousarray(np.stack([c_par, c_cos, c_sin, gimbal], axis=1))

    def increments(self, t_ns: ArrayLike) -> tuple[NDArray, NDArray]:
        """Exact ``(dtheta_b, dv_b)`` over the intervals ``[t_ns[i], t_ns[i+1]]``.

        Parameters
        ----------
        t_ns : (N+1,) int64
            Increasing interval boundaries [ns] (e.g. :func:`sample_times_ns`).

        Returns
        -------
        dtheta_b : (N, 3)
            Integral of ``omega_ib_b`` over each interval [rad], IMU block axes.
        dv_b : (N, 3)
            Integral of ``f_b`` over each interval [m/s], IMU block axes.
        """
        t = np.asarray(t_ns, dtype=np.int64)
        if t.ndim != 1 or len(t) < 1:
            raise ValueError("t_ns must be a 1-D array of N+1 interval boundaries")
        if len(t) == 1:
            return np.zeros((0, 3)), np.zeros((0, 3))
        if np.any(np.diff(t) <= 0):
            raise ValueError("t_ns must be strictly increasing")
        dth, dv = _split_at_pieces(self.schedule, t, self._smooth)
        if self._lever:
            self._add_rate_steps(t, dv)
        return dth, dv

    def _add_rate_steps(self, t: NDArray, dv: NDArray) -> None:
        """Velocity steps of the offset accelerometers where the gimbal rate jumps.

        A constant-rate turn starts and ends with a rate step: the sensor's velocity
        ``omega_vb x r`` jumps there, an impulse of specific force. The step at a piece
        boundary ``b`` belongs to the sample whose interval ``[t_{k-1}, t_k)`` holds b
        (a boundary belongs to the later piece), so chunking cannot move it.
        """
        t0, t1 = int(t[0]), int(t[-1])
        b = self.schedule.breakpoints(t0 - 1, t1)          # boundaries in [t0, t1)
        b = b[b > 0]                                       # the run starts at rest
        if not len(b):
            return
        _, i_after, tau_after = self.schedule.locate(b)
        _, i_before, _ = self.schedule.locate(b - 1)
        p = self.schedule.pieces
        dur_before = (p.end_ns[i_before] - p.start_ns[i_before]) / NS
        _, rate_before, _ = self.schedule.eval_pieces(i_before, dur_before)
        _, rate_after, _ = self.schedule.eval_pieces(i_after, tau_after)
        jump = (self._axis_i[i_after] * rate_after[:, None]
                - self._axis_i[i_before] * rate_before[:, None])   # block axes, continuous
        step = np.cross(jump, self.lever_arm_m)
        k = np.searchsorted(t, b, side="right") - 1
        np.add.at(dv, k, step)

    def _smooth(self, grid: NDArray) -> tuple[NDArray, NDArray]:
        """Increments over sub-intervals that each lie within one schedule piece."""
        span_ns = np.diff(grid)
        T = span_ns / NS                                       # (M,) s
        _, idx, tau_a = self.schedule.locate(grid[:-1])
        # stops (the bulk): theta = 0 so Ic = T, Is = 0 and no gimbal rate
        ic = T.copy()
        is_ = np.zeros_like(T)
        gimbal = np.zeros_like(T)
        turn = np.nonzero(self._is_turn[idx])[0]
        if len(turn):
            it = idx[turn]
            Tt = T[turn]
            tau_mid = tau_a[turn] + 0.5 * Tt
            theta_mid, rate_mid, _ = self.schedule.eval_pieces(it, tau_mid)
            # constant-rate closed form: Ic + i Is = T sinc(rate T / 2) e^{i theta_mid}
            k = Tt * np.sinc(rate_mid * Tt / (2.0 * np.pi))
            ict = k * np.cos(theta_mid)
            ist = k * np.sin(theta_mid)
            acc = np.nonzero(self._accel[it])[0]
            if len(acc):
                ict[acc], ist[acc] = self._gauss_legendre(it[acc], tau_a[turn][acc], Tt[acc])
            ic[turn] = ict
            is_[turn] = ist
            gimbal[turn] = rate_mid * Tt      # exact: the rate is linear in time
        dth = np.empty((len(T), 3))
        dv = np.empty((len(T), 3))
        _combine(idx, T, ic, is_, gimbal, self._cw, self._cf, dth, dv)
        if self._lever and len(turn):
            dv[turn] += self._lever_turn(it, tau_a[turn], Tt, rate_mid)
        return dth, dv

    def _lever_turn(self, idx: NDArray, tau_a: NDArray, T: NDArray, rate_mid: NDArray
                    ) -> NDArray:
        """Lever-arm terms of ``dv`` over turn sub-intervals (module doc), (K, 3).

        With ``omega = a_i rate(tau)`` (fixed axis in the block, rate linear in time):
        centripetal ``a_i x (a_i x r) int rate^2``, tangential ``accel (a_i x r) T`` and
        Coriolis ``2 (int rate omega_ie_b dtau) x (a_i x r)``, where ``rate dtau =
        dtheta`` makes the last integral exact for any profile.
        """
        r = self.lever_arm_m
        a_i = self._axis_i[idx]
        accel = self.schedule.pieces.accel[idx]
        theta_a, _, _ = self.schedule.eval_pieces(idx, tau_a)
        theta_b, _, _ = self.schedule.eval_pieces(idx, tau_a + T)
        dtheta = rate_mid * T                                  # exact (linear rate)
        a_x_r = np.cross(a_i, r)
        int_rate2 = T * (rate_mid * rate_mid + (accel * T) ** 2 / 12.0)
        centripetal = np.cross(a_i, a_x_r) * int_rate2[:, None]
        tangential = a_x_r * (accel * T)[:, None]
        # int cos(theta) dtheta and int sin(theta) dtheta, well conditioned
        mean = 0.5 * (theta_a + theta_b)
        half = np.sin(0.5 * dtheta)
        c_par, c_cos, c_sin = self._cw[idx, 0], self._cw[idx, 1], self._cw[idx, 2]
        j = (c_par * dtheta[:, None] + c_cos * (2.0 * np.cos(mean) * half)[:, None]
             + c_sin * (2.0 * np.sin(mean) * half)[:, None])
        coriolis = 2.0 * np.cross(j, a_x_r)
        return centripetal + tangential + coriolis

    def _gauss_legendre(self, idx: NDArray, tau_a: NDArray, T: NDArray
                        ) -> tuple[NDArray, NDArray]:
        """``int cos(theta)``, ``int sin(theta)`` over ``[tau_a, tau_a + T]`` per piece."""
        _, rate_a, _ = self.schedule.eval_pieces(idx, tau_a)
        _, rate_b, _ = self.schedule.eval_pieces(idx, tau_a + T)
        sweep = np.max(np.maximum(np.abs(rate_a), np.abs(rate_b)) * T)
        panels = max(1, int(np.ceil(sweep / GL_PANEL_RAD)))
        # node offsets within [0, 1] for `panels` equal panels, and their weights
        edges = np.arange(panels)[:, None]
        u = ((edges + 0.5 * (_GL_X[None, :] + 1.0)) / panels).ravel()
        w = np.tile(_GL_W, panels) / (2.0 * panels)
        tau = tau_a[:, None] + T[:, None] * u[None, :]
        theta, _, _ = self.schedule.eval_pieces(np.repeat(idx, len(u)).reshape(tau.shape), tau)
        ic = T * (np.cos(theta) @ w)
        is_ = T * (np.sin(theta) @ w)
        return ic, is_


def _split_at_pieces(schedule: Schedule, t: NDArray, smooth) -> tuple[NDArray, NDArray]:
    """``smooth`` over the intervals of ``t`` split at the schedule's piece boundaries.

    ``smooth(grid)`` integrates over sub-intervals that each lie in one piece; the parts
    of an interval are summed back (a boundary on a stamp needs no split).
    """
    bps = schedule.breakpoints(int(t[0]), int(t[-1]))
    if len(bps):
        pos = np.searchsorted(t, bps)          # t[pos - 1] < bps <= t[pos]
        new = t[pos] != bps                    # a boundary on a stamp needs no split
        bps, pos = bps[new], pos[new]
    if not len(bps):
        return smooth(t)
    grid = np.insert(t, pos, bps)
    dth, dv = smooth(grid)
    starts = np.searchsorted(grid, t[:-1])
    return np.add.reduceat(dth, starts, axis=0), np.add.reduceat(dv, starts, axis=0)


@njit
def _combine(idx: NDArray, T: NDArray, ic: NDArray, is_: NDArray, gimbal: NDArray,
             cw: NDArray, cf: NDArray, dth: NDArray, dv: NDArray) -> None:
    """``dth[m] = cw[p] . (T, Ic, Is, dtheta)`` and the same for ``dv`` (p = idx[m]).

    Pure linear combination of the per-piece vectors (no physics here): one pass
    instead of a dozen temporary (M, 3) arrays.
    """
    for m in range(len(idx)):
        p = idx[m]
        s0, s1, s2, s3 = T[m], ic[m], is_[m], gimbal[m]
        for j in range(3):
            dth[m, j] = cw[p, 0, j] * s0 + cw[p, 1, j] * s1 + cw[p, 2, j] * s2 + cw[p, 3, j] * s3
            dv[m, j] = cf[p, 0, j] * s0 + cf[p, 1, j] * s1 + cf[p, 2, j] * s2 + cf[p, 3, j] * s3


def truth_increments(schedule: Schedule, site: Site, t_ns: ArrayLike
                     ) -> tuple[NDArray, NDArray]:
    """Exact truth increments over ``[t_ns[i], t_ns[i+1]]`` (see :class:`Truth`).

    Returns ``(dtheta_b (N, 3) rad, dv_b (N, 3) m/s)`` in IMU block axes. Build a
    :class:`Truth` once when calling this repeatedly (the per-piece tables are
    then computed once).
    """
    return Truth(schedule, site).increments(t_ns)


#: Gauss-Legendre nodes per panel for the increments of a moving vehicle.
VEHICLE_GL_NODES: int = 4
#: Largest phase advance of the fastest motion (gimbal plus sea state) over one panel [rad].
VEHICLE_PANEL_RAD: float = 0.3

_VGL_X, _VGL_W = np.polynomial.legendre.leggauss(VEHICLE_GL_NODES)


class VehicleTruth:
    """Exact truth increments of the IMU block on a moving vehicle (module doc, last part).

    Parameters
    ----------
    schedule : Schedule
        The turntable schedule (``rot_vehicle_imu`` is unchanged by the vehicle).
    vehicle : rins_kinematics.vehicle.Vehicle
        The vehicle's trajectory; its ``site`` is the start.
    lever_arm_m : (3,) array_like
        Must be zero: the lever-arm terms of a moving vehicle are not modelled yet.

    Notes
    -----
    ``dtheta_b = int (C_b_v omega_iv_v + omega_vb_b) dt`` and ``dv_b = int C_b_v f_v dt``
    with ``C_b_v = rot_vehicle_imu^-1`` from the schedule's pieces: intervals are split at
    the piece boundaries (the gimbal rate may jump there), and each part is integrated by
    composite Gauss-Legendre, 4 nodes per panel, panels of at most 0.3 rad of the fastest
    phase (gimbal rate plus twice the highest sea-state frequency): the remainder
    ``(n!)^4 / ((2n+1) ((2n)!)^3) (w T)^(2n)`` is below 4e-14 of the increment. The
    gimbal's own rate integrates exactly, ``(q0* a) rate(tau_mid) T`` (linear in time).
    """

    def __init__(self, schedule: Schedule, vehicle, lever_arm_m: ArrayLike = (0.0, 0.0, 0.0)):
        if np.any(np.asarray(lever_arm_m, dtype=float) != 0.0):
            raise ValueError("imu.lever_arm_m must be zero on a moving vehicle")
        self.schedule = schedule
        self.vehicle = vehicle
        self.site = vehicle.site
        p = schedule.pieces
        self._axis_i = np.asarray(p.axis_i, dtype=float)
        dur = (p.end_ns - p.start_ns) / NS
        gimbal = float(np.max(np.abs(p.rate0) + np.abs(p.accel) * dur)) if len(dur) else 0.0
        self._w_max = gimbal + 2.0 * vehicle.max_rate_rad_s + vehicle.sigma_dot

    def increments(self, t_ns: ArrayLike) -> tuple[NDArray, NDArray]:
        """Exact ``(dtheta_b, dv_b)`` (N, 3) over ``[t_ns[i], t_ns[i+1]]`` (see
        :meth:`Truth.increments`)."""
        t = np.asarray(t_ns, dtype=np.int64)
        if t.ndim != 1 or len(t) < 1:
            raise ValueError("t_ns must be a 1-D array of N+1 interval boundaries")
        if len(t) == 1:
            return np.zeros((0, 3)), np.zeros((0, 3))
        if np.any(np.diff(t) <= 0):
            raise ValueError("t_ns must be strictly increasing")
        return _split_at_pieces(self.schedule, t, self._smooth)

    def _smooth(self, grid: NDArray) -> tuple[NDArray, NDArray]:
        """Composite Gauss-Legendre over sub-intervals that each lie in one piece."""
        T = np.diff(grid) / NS
        _, idx, tau_a = self.schedule.locate(grid[:-1])
        panels = max(1, int(np.ceil(self._w_max * float(np.max(T)) / VEHICLE_PANEL_RAD)))
        u = ((np.arange(panels)[:, None] + 0.5 * (_VGL_X[None, :] + 1.0)) / panels).ravel()
        w = np.tile(_VGL_W, panels) / (2.0 * panels)               # sums to 1
        offs = T[:, None] * u[None, :]                             # (M, K) s
        k = len(u)
        _, _, q_vb = self.schedule.eval_pieces(np.repeat(idx, k), (tau_a[:, None] + offs).ravel())
        t_abs = ((grid[:-1] / NS)[:, None] + offs).ravel()
        _, _, w_iv_v, f_v, _, _ = self.vehicle.kinematics(t_abs)
        q_bv = quat_conj(q_vb)
        w_b = quat_rotate(q_bv, w_iv_v).reshape(len(T), k, 3)
        f_b = quat_rotate(q_bv, f_v).reshape(len(T), k, 3)
        dth = T[:, None] * np.einsum("mkj,k->mj", w_b, w)
        dv = T[:, None] * np.einsum("mkj,k->mj", f_b, w)
        _, rate_mid, _ = self.schedule.eval_pieces(idx, tau_a + 0.5 * T)
        dth += self._axis_i[idx] * (rate_mid * T)[:, None]        # exact: rate linear in time
        return dth, dv


def vehicle_truth_state(vehicle, t_ns: ArrayLike) -> TruthState:
    """:class:`TruthState` of a moving vehicle at ``t_ns`` (position fields are (N,) arrays)."""
    s = vehicle.state(t_ns)
    return TruthState(t_ns=s.t_ns, lat_rad=s.lat_rad, lon_rad=s.lon_rad, height_m=s.height_m,
                      vel_n=s.vel_n, rot_n_vehicle=s.rot_n_vehicle, omega_nv_v=s.omega_nv_v)


def rot_n_imu(schedule: Schedule, site: Site, t_ns: ArrayLike) -> NDArray:
    """True attitude of the IMU block, quaternion IMU -> ENU, (N, 4)."""
    q_vi = schedule.rot_vehicle_imu(t_ns)
    return quat_mul(np.broadcast_to(site.rot_n_vehicle, q_vi.shape), q_vi)


__all__ = ["Truth", "TruthState", "VehicleTruth", "vehicle_truth_state", "truth_increments", "truth_state", "rot_n_imu",
           "earth_rate_vehicle", "specific_force_vehicle"]
