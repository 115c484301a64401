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
  ``(dtheta)^32 / 32!``-small);
* turns with the servo's rate ripple (:mod:`rins_kinematics.servo`): the same
  Gauss-Legendre panels, also at most 1 rad of ripple phase each (``theta`` is a
  polynomial plus ``A cos(w tau + phi)``, still entire).

The gimbal's own rate ``omega_vi_i = (q0* a) rate(tau)`` has a rate linear in
time, so its integral is exactly ``(q0* a) rate(tau_mid) T``; with the ripple it is
``(q0* a) (theta(tau_b) - theta(tau_a))`` (:meth:`Schedule.turn_increment`).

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

interpolated per block of absolute time between the breakpoints of the schedule and of
the vehicle's route and integrated exactly (:mod:`rins_kinematics.chebyshev`; degree from
an analytic error bound, in its Notes; a test holds it to 1e-12 rad and 1e-10 m/s of an
adaptive quadrature), with the lever arm's terms for the block's total inertial rate. The
static vehicle keeps the closed forms above (:class:`Truth`), bit for bit.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common import earth
from rins_common.errors import UserError
from rins_common.gravity_field import GravityField
from rins_common.jit import njit
from rins_common.rotation import axis_angle_dcm_s, quat_conj, quat_mul, quat_rotate, quat_to_dcm
from rins_common.site import Site
from rins_common.timing import sample_index, sample_times_ns, stamp_ns
from rins_common.units import NS
from rins_kinematics import chebyshev as cheb
from rins_kinematics.schedule import PHASE_TURN, Schedule

#: Gauss-Legendre order per panel for accelerating turn pieces.
GL_NODES: int = 16
#: Largest turn angle covered by one Gauss-Legendre panel [rad].
GL_PANEL_RAD: float = 0.5
#: Largest phase of the servo's rate ripple covered by one panel [rad].
GL_PANEL_RIPPLE_RAD: float = 1.0

_GL_X, _GL_W = np.polynomial.legendre.leggauss(GL_NODES)

#: Most samples per schedule cycle that :meth:`Truth.cache_cycle` tabulates (160 bytes each
#: with their offsets, lengths and repeated rows: 170 MB at this bound, 720 s at 1 kHz
#: 130 MB; 720 s at 100 Hz is 72 000 samples, 30 MB).
CYCLE_CACHE_MAX_SAMPLES: int = 1 << 20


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
    """Specific force of the moored vehicle in its frame [m/s^2], (3,): ``-gravity``.

    The actual gravity: normal gravity plus the site's disturbance
    (:mod:`rins_common.gravity_field`, ``site.gravity.*``; none by default, and then the
    value is the normal one bit for bit).
    """
    g_n = earth.gravity_n(site.lat_rad, site.height_m)
    if not site.gravity.normal:
        g_n = g_n + GravityField(site.gravity).disturbance_n(
            site.lat_rad, site.lon_rad, site.height_m)[0]
    return quat_rotate(quat_conj(site.rot_n_vehicle), -g_n)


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
        self._ripple = np.asarray(p.ripple_amp, dtype=float) != 0.0
        # Gauss-Legendre rows: acceleration-limited turns and rippling ones
        self._accel = (np.asarray(p.accel, dtype=float) != 0.0) | self._ripple
        # (P, 4, 3): rows multiply T, Ic, Is and the gimbal angle increment
        self._cw = self._coefficients(q0_inv, a, earth_rate_vehicle(site), self._axis_i)
        self._cf = self._coefficients(q0_inv, a, specific_force_vehicle(site),
                                      np.zeros_like(a))
        self._table: _CycleTable | None = None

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
        if self._table is not None:
            hit = self._tabulated(t)
            if hit is not None:
                return hit
        return self._direct(t)

    def _direct(self, t: NDArray) -> tuple[NDArray, NDArray]:
        """The increments computed from the schedule's pieces (no table)."""
        dth, dv = _split_at_pieces(self.schedule, t, self._smooth)
        if self._lever:
            self._add_rate_steps(t, dv)
        return dth, dv

    def cache_cycle(self, rate_hz: float) -> bool:
        """Tabulate one schedule cycle of increments on the sample grid of ``rate_hz``.

        The moored truth is periodic in the schedule's cycle: every integral depends on a
        sample interval only through its offset in the cycle (exact integer ns,
        :meth:`Schedule.locate`) and its length (the Earth rate and gravity are constant in
        the vehicle frame). When the stamps repeat after a whole number ``n`` of samples
        per cycle, ``t_{k+n} = t_k + cycle`` exactly, a later cycle's increments are the
        table's bit for bit. The table is computed once over the second cycle
        ``[cycle, 2 cycle]``: the first lacks the lever arm's rate step at ``t = 0``
        (the run starts at rest). :meth:`increments` takes intervals that start at or
        after ``cycle`` from it when their offsets and lengths equal the table's
        (checked on the integers at every call), and computes everything directly
        otherwise; what it returns from the table is a read-only view of it.

        Parameters
        ----------
        rate_hz : float
            IMU sample rate [Hz] (stamps of :func:`rins_common.timing.sample_times_ns`).

        Returns
        -------
        bool
            Whether a table was built (no cycle, a grid that does not close on the
            cycle, or more than :data:`CYCLE_CACHE_MAX_SAMPLES` samples: no table).
        """
        self._table = None
        c = int(self.schedule.cycle_ns)
        n = sample_index(rate_hz, c) if c > 0 else 0
        if not 0 < n <= CYCLE_CACHE_MAX_SAMPLES or stamp_ns(rate_hz, n) != c:
            return False
        t = sample_times_ns(rate_hz, n, 2 * n + 1)
        if int(t[-1]) != 2 * c:
            return False
        # the runs of a Monte Carlo study share their truth: one table per process
        key = (type(self).__qualname__, self.schedule.to_yaml(), _pieces_bytes(self.schedule),
               self._cw.tobytes(), self._cf.tobytes(), self.lever_arm_m.tobytes(),
               float(rate_hz))
        self._table = _TABLES.get(key)
        if self._table is None:
            dth, dv = self._direct(t)
            # the rows repeated past the cycle's end by a default chunk, so that a chunk is
            # a slice of them (no copy)
            more = np.arange(n + _TABLE_SPILL_ROWS) % n
            self._table = _CycleTable(off_ns=t[:-1] - c, span_ns=np.diff(t), dth=dth, dv=dv,
                                      dth_rows=dth[more], dv_rows=dv[more])
            for a in (self._table.off_ns, self._table.span_ns, dth, dv, self._table.dth_rows,
                      self._table.dv_rows):
                a.flags.writeable = False
            if len(_TABLES) >= _TABLES_KEPT:
                _TABLES.pop(next(iter(_TABLES)))
            _TABLES[key] = self._table
        return True

    def _tabulated(self, t: NDArray) -> tuple[NDArray, NDArray] | None:
        """The increments with the intervals from the second cycle on taken from the
        table (:meth:`cache_cycle`); None when those do not match it exactly."""
        tab = self._table
        c = int(self.schedule.cycle_ns)
        head = int(np.searchsorted(t[:-1], c))          # intervals starting before `cycle`
        if head == len(t) - 1:
            return None
        off = int(t[head]) % c
        j0 = int(np.searchsorted(tab.off_ns, off))
        # the first offset and every length equal: then every offset does (both grids
        # advance by the same lengths, and the table's closes on the cycle)
        if j0 == len(tab.off_ns) or int(tab.off_ns[j0]) != off or not np.array_equal(
                _cyclic_rows(tab.span_ns, j0, len(t) - 1 - head), np.diff(t[head:])):
            return None
        m = len(t) - 1 - head
        if j0 + m <= len(tab.dth_rows):     # read-only views of the repeated table
            dth, dv = tab.dth_rows[j0:j0 + m], tab.dv_rows[j0:j0 + m]
        else:
            dth, dv = _cyclic_rows(tab.dth, j0, m), _cyclic_rows(tab.dv, j0, m)
        if head:
            dth0, dv0 = self._direct(t[:head + 1])
            dth, dv = np.concatenate([dth0, dth]), np.concatenate([dv0, dv])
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
            rip = np.nonzero(self._ripple[it])[0]
            if len(rip):                      # not with the servo's ripple
                gimbal[turn[rip]] = self.schedule.turn_increment(it[rip], tau_a[turn][rip],
                                                                 Tt[rip])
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
        dtheta`` makes the last integral exact for any profile. Rows with the servo's
        ripple (rate not linear): ``int rate^2`` by Gauss-Legendre, the tangential term
        ``(rate_b - rate_a) (a_i x r)`` and ``dtheta`` from :meth:`Schedule.turn_increment`.
        """
        r = self.lever_arm_m
        a_i = self._axis_i[idx]
        accel = self.schedule.pieces.accel[idx]
        theta_a, _, _ = self.schedule.eval_pieces(idx, tau_a)
        theta_b, _, _ = self.schedule.eval_pieces(idx, tau_a + T)
        dtheta = rate_mid * T                                  # exact (linear rate)
        a_x_r = np.cross(a_i, r)
        int_rate2 = T * (rate_mid * rate_mid + (accel * T) ** 2 / 12.0)
        d_rate = accel * T
        rip = np.nonzero(self._ripple[idx])[0]
        if len(rip):
            dtheta = dtheta.copy()
            dtheta[rip] = self.schedule.turn_increment(idx[rip], tau_a[rip], T[rip])
            tau, w, ii = self._gl_nodes(idx[rip], tau_a[rip], T[rip])
            _, rate, _ = self.schedule.eval_pieces(ii, tau)
            int_rate2[rip] = T[rip] * np.sum(rate * rate * w, axis=1)
            _, rate_a, _ = self.schedule.eval_pieces(idx[rip], tau_a[rip])
            _, rate_b, _ = self.schedule.eval_pieces(idx[rip], tau_a[rip] + T[rip])
            d_rate[rip] = rate_b - rate_a
        centripetal = np.cross(a_i, a_x_r) * int_rate2[:, None]
        tangential = a_x_r * d_rate[:, None]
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
        tau, w, ii = self._gl_nodes(idx, tau_a, T)
        theta, _, _ = self.schedule.eval_pieces(ii, tau)
        # a row-wise sum, not a matrix product: BLAS rounds a row differently by where it
        # falls in the batch, and each row's increment must not depend on its neighbours
        # (chunking, the cycle table)
        ic = T * np.sum(np.cos(theta) * w, axis=1)
        is_ = T * np.sum(np.sin(theta) * w, axis=1)
        return ic, is_

    def _gl_nodes(self, idx: NDArray, tau_a: NDArray, T: NDArray
                  ) -> tuple[NDArray, NDArray, NDArray]:
        """Composite Gauss-Legendre nodes ``tau`` (K, Q) [s] over ``[tau_a, tau_a + T]``,
        their weights (Q,) on [0, 1] and the piece of each node (K, Q)."""
        _, rate_a, _ = self.schedule.eval_pieces(idx, tau_a)
        _, rate_b, _ = self.schedule.eval_pieces(idx, tau_a + T)
        p = self.schedule.pieces
        rip = p.ripple_amp[idx] * p.ripple_freq[idx]       # ripple rate amplitude (0: none)
        sweep = np.max((np.maximum(np.abs(rate_a), np.abs(rate_b)) + 2.0 * rip) * T)
        panels = max(1, int(np.ceil(sweep / GL_PANEL_RAD)),
                     int(np.ceil(np.max(p.ripple_freq[idx] * T) / GL_PANEL_RIPPLE_RAD)))
        # node offsets within [0, 1] for `panels` equal panels, and their weights
        edges = np.arange(panels)[:, None]
        u = ((edges + 0.5 * (_GL_X[None, :] + 1.0)) / panels).ravel()
        w = np.tile(_GL_W, panels) / (2.0 * panels)
        tau = tau_a[:, None] + T[:, None] * u[None, :]
        return tau, w, np.repeat(idx, len(u)).reshape(tau.shape)


@dataclass(frozen=True)
class _CycleTable:
    """Increments of one schedule cycle on a sample grid (:meth:`Truth.cache_cycle`).

    Attributes
    ----------
    off_ns : (n,) int64
        Interval starts within the cycle [ns], increasing from 0.
    span_ns : (n,) int64
        Interval lengths [ns].
    dth, dv : (n, 3) float
        ``dtheta_b`` [rad] and ``dv_b`` [m/s] of each interval, IMU block axes.
    dth_rows, dv_rows : (n + _TABLE_SPILL_ROWS, 3) float
        The same, repeated cyclically past the cycle's end.
    """

    off_ns: NDArray
    span_ns: NDArray
    dth: NDArray
    dv: NDArray
    dth_rows: NDArray
    dv_rows: NDArray


#: Tables of :meth:`Truth.cache_cycle` by everything that determines them (the Truth
#: class, the schedule, the per-piece Earth-rate and gravity vectors, the lever arm, the
#: rate), the oldest dropped beyond :data:`_TABLES_KEPT`; read-only once made.
_TABLES: dict[tuple, _CycleTable] = {}
_TABLES_KEPT = 4
#: Rows a table repeats past its cycle: a batch chunk (2^17 samples) starting anywhere in
#: the cycle is then one slice of them [samples].
_TABLE_SPILL_ROWS = 1 << 17


def _pieces_bytes(schedule: Schedule) -> bytes:
    """Every column of the schedule's pieces as bytes (a cache key: a servo or geometry
    schedule has the nominal steps but other pieces)."""
    p = schedule.pieces
    return b"".join(np.ascontiguousarray(getattr(p, f.name)).tobytes() for f in fields(p))


def _cyclic_rows(a: NDArray, j0: int, m: int) -> NDArray:
    """Rows ``j0, j0 + 1, ..., j0 + m - 1`` of ``a``, indices taken modulo ``len(a)``
    (a new array; copied slice by slice)."""
    out = np.empty((m,) + a.shape[1:], dtype=a.dtype)
    n = len(a)
    pos, j = 0, j0
    while pos < m:
        k = min(n - j, m - pos)
        out[pos:pos + k] = a[j:j + k]
        pos += k
        j = 0
    return out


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


class CycleStamps:
    """A function of the schedule's cycle offset, tabulated at the sample stamps of a cycle.

    Whatever depends on a stamp only through its offset in the schedule's cycle (exact
    integer ns, :meth:`Schedule.locate`), such as the gimbal attitude the schedule gives or
    that exact encoders report, is the same at ``t`` and ``t + cycle``: evaluated once at
    the stamps of one cycle, it is read back for any later stamp on the same grid, bit for
    bit (the same operations on the same operands). Build with :meth:`build`.

    Attributes
    ----------
    off_ns : (n,) int64
        The stamps' offsets in the cycle [ns], increasing from 0.
    values : (n, ...) ndarray
        ``fn`` at those stamps (read-only).
    """

    def __init__(self, cycle_ns: int, off_ns: NDArray, values: NDArray):
        self.cycle_ns = int(cycle_ns)
        self.off_ns = off_ns
        self.values = values
        self.values.flags.writeable = False
        # the stamps and values continued cyclically past the cycle's end by a batch
        # chunk, offsets unwrapped: a run of consecutive stamps is one slice of them
        n = len(off_ns)
        j = np.arange(n + _TABLE_SPILL_ROWS)
        self._unwrapped = off_ns[j % n] + (j // n) * self.cycle_ns
        self._rows = values[j % n]

    @classmethod
    def build(cls, cycle_ns: int, rate_hz: float, fn, max_samples: int = CYCLE_CACHE_MAX_SAMPLES
              ) -> CycleStamps | None:
        """``fn`` (int64 stamps (n,) -> (n, ...) array) at the stamps of the second cycle,
        or None when the sample grid of ``rate_hz`` does not repeat with the cycle exactly
        (or needs more than ``max_samples`` samples per cycle)."""
        c = int(cycle_ns)
        n = sample_index(rate_hz, c) if c > 0 else 0
        if not 0 < n <= max_samples or stamp_ns(rate_hz, n) != c:
            return None
        t = sample_times_ns(rate_hz, n, 2 * n + 1)
        if int(t[-1]) != 2 * c:
            return None
        return cls(c, t[:-1] - c, np.ascontiguousarray(fn(t[:-1])))

    def lookup(self, t_ns: ArrayLike) -> NDArray | None:
        """``fn`` at the stamps ``t_ns`` (M,) from the table (a new array), or None when
        one of them is not on the table's grid (then evaluate ``fn`` itself)."""
        t = np.atleast_1d(np.asarray(t_ns, dtype=np.int64))
        if len(t) == 0 or np.any(t < 0):
            return None
        n, m = len(self.off_ns), len(t)
        off0 = int(t[0]) % self.cycle_ns
        j0 = int(np.searchsorted(self.off_ns, off0))
        if j0 < n and int(self.off_ns[j0]) == off0 and j0 + m <= len(self._unwrapped) and \
                np.array_equal(t - t[0], self._unwrapped[j0:j0 + m] - self._unwrapped[j0]):
            return self._rows[j0:j0 + m].copy()          # consecutive stamps (the usual)
        off = t % self.cycle_ns
        rows = np.minimum(np.searchsorted(self.off_ns, off), n - 1)
        if not np.array_equal(self.off_ns[rows], off):
            return None
        return self.values[rows]


#: Largest interpolation error of the moving vehicle's angular rate [rad/s] and specific
#: force [m/s^2] (VehicleTruth): 1e-14 rad and 1e-12 m/s over a 1 s sample.
VEHICLE_TOL_RAD_S: float = 1e-14
VEHICLE_TOL_M_S2: float = 1e-12


class VehicleTruth:
    """Exact truth increments of the IMU block on a moving vehicle (module doc, last part).

    Parameters
    ----------
    schedule : Schedule
        The turntable schedule (``rot_vehicle_imu`` is unchanged by the vehicle).
    vehicle : rins_kinematics.vehicle.Vehicle
        The vehicle's trajectory; its ``site`` is the start.
    lever_arm_m : (3,) array_like
        Position of the accelerometers relative to the gimbal's rotation centre (which
        rides the vehicle's reference point), IMU block axes [m] (``imu.lever_arm_m``).

    Notes
    -----
    ``dtheta_b = int omega_ib_b dt`` with ``omega_ib_b = C_b_v omega_iv_v + omega_vb_b`` and
    ``dv_b = int f_b dt`` with ``f_b = C_b_v f_v + omega_ib_b x (omega_ib_b x r)`` plus
    ``(omega_ib_b(t_k^-) - omega_ib_b(t_{k-1}^-)) x r`` (the tangential term
    ``int alpha x r`` in closed form, including the velocity steps where the gimbal rate
    jumps; left limits put a step on a stamp into the interval it starts, as
    :class:`Truth` does). ``C_b_v = rot_vehicle_imu^-1`` comes from the schedule's pieces,
    ``omega_iv_v`` and ``f_v`` from the vehicle's trajectory. The integrand is smooth between
    the breakpoints of the schedule and of the vehicle; it is interpolated per block of
    absolute time and integrated exactly (:mod:`rins_kinematics.chebyshev`), with the
    degree and block length chosen from the analytic bound of the integrand on a strip of
    complex time (:meth:`strip_bounds`): interpolation error below :data:`VEHICLE_TOL_RAD_S`
    and :data:`VEHICLE_TOL_M_S2`, so an increment over ``T <= 1 s`` is within 1e-14 rad and
    1e-12 m/s of the exact integral (tested against ``scipy.integrate.quad``).
    """

    def __init__(self, schedule: Schedule, vehicle, lever_arm_m: ArrayLike = (0.0, 0.0, 0.0)):
        self.schedule = schedule
        self.vehicle = vehicle
        self.site = vehicle.site
        self.lever_arm_m = np.array(lever_arm_m, dtype=float).reshape(3)
        self._lever = bool(np.any(self.lever_arm_m != 0.0))
        p = schedule.pieces
        self._gimbal = (np.ascontiguousarray(p.axis_v, dtype=float),
                        np.ascontiguousarray(quat_to_dcm(p.q_turn0)),
                        *(np.ascontiguousarray(a, dtype=float)
                          for a in (p.theta0, p.rate0, p.accel, p.inner_ratio, p.ripple_amp,
                                    p.ripple_freq, p.ripple_phase)))
        dur = (p.end_ns - p.start_ns) / NS
        spin = 1.0 + np.abs(p.inner_ratio)
        self._gimbal_rate = float(np.max(spin * (np.abs(p.rate0) + np.abs(p.accel) * dur),
                                         initial=0.0))
        self._gimbal_accel = float(np.max(spin * np.abs(p.accel), initial=0.0))
        # the servo's ripple A cos(w tau + phi): |Im| <= A sinh(w y), rate A w cosh(w y)
        self._ripple_amp = float(np.max(np.abs(p.ripple_amp), initial=0.0))
        self._ripple_freq = float(np.max(np.abs(p.ripple_freq), initial=0.0))
        bw, bf = self.strip_bounds()
        try:
            self.block_ns, self.degree = cheb.choose_degree((bw, bf), (VEHICLE_TOL_RAD_S,
                                                                       VEHICLE_TOL_M_S2))
        except ValueError:
            raise UserError("vehicle.*_period_s, vehicle.*_amplitude_*: the sea-state motion "
                            "is too fast for the exact truth (no Chebyshev block of "
                            f">= {cheb.BLOCK_NS_CANDIDATES[0] / NS:g} s and degree <= "
                            f"{cheb.MAX_DEGREE} meets the bound); allowed: longer periods or "
                            "smaller amplitudes") from None
        self._x = cheb.chebyshev_points(self.degree)
        # T_k on the 1 ms grid of a block, for the antiderivative at the sample stamps
        self._grid = cheb.grid_table(self.block_ns, cheb.GRID_NS, self.degree + 2)
        self._v2c = cheb.values_to_coefficients(self.degree)

    def strip_bounds(self):
        """Bounds of ``|omega_ib_b|`` [rad/s] and ``|f_b|`` [m/s^2] on ``|Im t| <= y``.

        Returns two vectorised callables of ``y`` [s]: the vehicle's bounds
        (:meth:`rins_kinematics.vehicle.Vehicle.strip_bound`) times the growth
        ``exp(rate_max y)`` of the gimbal's rotation, plus the gimbal's own rate
        (``rate + accel y`` at complex time) and the lever arm's centripetal term.
        """
        r = float(np.linalg.norm(self.lever_arm_m))

        a, w = self._ripple_amp, self._ripple_freq

        def growth(y):
            return np.exp(self._gimbal_rate * y + (a * np.sinh(w * y) if a else 0.0))

        def bw(y):
            _, mw, _ = self.vehicle.strip_bound(y)
            ripple = a * w * np.cosh(w * y) if a else 0.0
            return growth(y) * (mw + self._gimbal_rate + self._gimbal_accel * y + ripple)

        def bf(y):
            _, _, mf = self.vehicle.strip_bound(y)
            return growth(y) * mf + r * bw(y) ** 2

        return bw, bf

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
        t0, t1 = int(t[0]), int(t[-1])
        lo = max(t0 - self.block_ns, 0)
        bps = np.concatenate([self.schedule.breakpoints(lo, t1 + 1),
                              self.vehicle.breakpoints(lo, t1 + 1)])
        edges = cheb.block_edges(t0, t1, self.block_ns, bps)
        coef = self._coefficients(edges)                        # (B, 6, n+1)
        anti, h1 = cheb.antiderivative(coef)
        half = (0.5 * np.diff(edges) / NS)[:, None]
        mean = np.ascontiguousarray(coef[:, :, 0])
        total = mean * (2.0 * half) + half * h1
        dth, dv = np.empty((len(t) - 1, 3)), np.empty((len(t) - 1, 3))
        cheb.sample_integrals(t, edges, mean, np.ascontiguousarray(anti.transpose(0, 2, 1)),
                              total, dth, dv, self.block_ns, self._grid)
        if self._lever:
            w = np.empty((len(t), 3))
            cheb.left_values(t, edges, np.ascontiguousarray(coef[:, :3].transpose(0, 2, 1)), w)
            dv += np.cross(np.diff(w, axis=0), self.lever_arm_m)
        return dth, dv

    def _coefficients(self, edges: NDArray) -> NDArray:
        """Chebyshev coefficients (B, 6, n+1) of ``(omega_ib_b, f_b)`` in each block."""
        start = edges[:-1]
        half = 0.5 * np.diff(edges) / NS                        # (B,) s
        offs = half[:, None] * (1.0 + self._x[None, :])         # (B, n+1) s from block start
        _, idx, tau_a = self.schedule.locate(start)
        seg = self.vehicle.segment_index(start)[:, None]         # the block's own segment
        w_iv_v, f_v = self.vehicle.rates_forces_blocks(start / NS, half, self._x, seg)
        vals = np.empty((len(start), 6, len(self._x)))
        _compose_gimbal(idx, tau_a[:, None] + offs, w_iv_v, f_v, *self._gimbal,
                        self.lever_arm_m, vals)
        coef = np.empty_like(vals)
        cheb.transform(vals, self._v2c, coef)       # fixed summation order: chunk invariant
        return coef


@njit
def _compose_gimbal(idx, tau, w_iv_v, f_v, axis_v, c_turn0, theta0, rate0, accel, ratio,
                    ramp, rfreq, rphase, lever, out):
    """``omega_ib_b``, ``f_b`` (VehicleTruth Notes) at the nodes: ``out`` (B, 6, K).

    Piece ``idx[b]`` at local times ``tau[b]`` (B, K) [s]; ``w_iv_v``, ``f_v`` (B, K, 3);
    ``C_v_b = R(axis_v, theta) C_turn0 R(e_z, ratio theta)``,
    ``omega_vb_b = C_b_v axis_v rate + e_z ratio rate``; ``theta`` the polynomial minus
    the servo ripple ``ramp cos(rfreq tau + rphase)`` (Pieces).
    """
    cvb = np.empty((3, 3))
    m1 = np.empty((3, 3))
    for b in range(tau.shape[0]):
        p = idx[b]
        ax = axis_v[p]
        k = ratio[p]
        for j in range(tau.shape[1]):
            tt = tau[b, j]
            th = theta0[p] + rate0[p] * tt + 0.5 * accel[p] * tt * tt
            rate = rate0[p] + accel[p] * tt
            if ramp[p] != 0.0:
                arg = rfreq[p] * tt + rphase[p]
                th -= ramp[p] * np.cos(arg)
                rate += ramp[p] * rfreq[p] * np.sin(arg)
            c = np.cos(th)
            s = np.sin(th)
            axis_angle_dcm_s(ax, c, s, m1)
            for r in range(3):
                for q in range(3):
                    cvb[r, q] = (m1[r, 0] * c_turn0[p, 0, q] + m1[r, 1] * c_turn0[p, 1, q]
                                 + m1[r, 2] * c_turn0[p, 2, q])
            if k != 0.0:                  # simultaneous inner turn, right of C_turn0
                ci = np.cos(k * th)
                si = np.sin(k * th)
                for r in range(3):
                    x0 = cvb[r, 0]
                    x1 = cvb[r, 1]
                    cvb[r, 0] = x0 * ci + x1 * si
                    cvb[r, 1] = -x0 * si + x1 * ci
            wx = w_iv_v[b, j, 0] + ax[0] * rate
            wy = w_iv_v[b, j, 1] + ax[1] * rate
            wz = w_iv_v[b, j, 2] + ax[2] * rate
            fx = f_v[b, j, 0]
            fy = f_v[b, j, 1]
            fz = f_v[b, j, 2]
            w = np.empty(3)
            for q in range(3):            # C_b_v = C_v_b^T
                w[q] = cvb[0, q] * wx + cvb[1, q] * wy + cvb[2, q] * wz
                out[b, 3 + q, j] = cvb[0, q] * fx + cvb[1, q] * fy + cvb[2, q] * fz
            w[2] += k * rate
            for q in range(3):
                out[b, q, j] = w[q]
            if lever[0] != 0.0 or lever[1] != 0.0 or lever[2] != 0.0:
                c0 = w[1] * lever[2] - w[2] * lever[1]      # w x r
                c1 = w[2] * lever[0] - w[0] * lever[2]
                c2 = w[0] * lever[1] - w[1] * lever[0]
                out[b, 3, j] += w[1] * c2 - w[2] * c1       # w x (w x r)
                out[b, 4, j] += w[2] * c0 - w[0] * c2
                out[b, 5, j] += w[0] * c1 - w[1] * c0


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
           "earth_rate_vehicle", "specific_force_vehicle", "CYCLE_CACHE_MAX_SAMPLES",
           "CycleStamps"]
