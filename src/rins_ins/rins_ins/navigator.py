"""Un-rotation by the gimbal angles, and the navigator the node and the batch engine call.

ROS-free. :class:`Navigator` wraps :class:`~rins_ins.strapdown.Strapdown` for either
navigated frame and returns the vehicle solution at the output stamps.

Un-rotation (frames: n = ENU, v = vehicle ``base_link``, b = IMU block ``rins_imu``;
``q_vb = rot_vehicle_imu`` from the gimbal angles):

* attitude: ``rot_n_vehicle = rot_n_imu * rot_vehicle_imu^-1``                     (U1)
* measurements: the vehicle's inertial rate is the block's minus the gimbal's,
  resolved in the vehicle frame, ``omega_iv_v = q_vb (omega_ib_b - omega_vb_b)``;
  the specific force ``f_v = q_vb f_b``. Over a sample interval, with
  ``r = rotvec(q_vb(k-1)^-1 q_vb(k))`` the gimbal's rotation in block axes and the
  mid-interval gimbal attitude ``q_m = q_vb(k-1) exp(r / 2)``:

      dtheta_v = S_r q_m (dtheta_b - r),     dv_v = S_r q_m dv_b               (U2)

  where ``S_r`` divides the components perpendicular to the turn axis ``q_m r`` by
  ``sinc(|r| / 2)`` (``sinc x = sin x / x``): the mean over the interval of a
  vector turning at a constant rate is shortened by exactly that factor, so (U2)
  is exact for a constant-rate turn about a fixed axis (the gimbal's pieces) when
  the angles are exact. The interval means ``dtheta_v / dt`` and ``dv_v / dt`` are
  what ``/rins/ins/imu`` carries, and what ``nav_frame: vehicle`` navigates from.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common.jit import njit
from rins_common.rotation import (
    IDENTITY,
    qmul_s,
    qnormalize_s,
    qrotate_s,
    qrotvec_s,
    qtorotvec_s,
    quat_conj,
    quat_from_rotvec,
    quat_mul,
    quat_normalize,
    quat_to_rotvec,
)
from rins_common.site import Site
from rins_common.units import NS

from .alignment import Aligner, AlignmentReport, AlignmentResult, aligned_state, alignment_report
from .config import NAV_FRAME_BLOCK, InsConfig
from .lever_arm import LeverArmCompensator
from .strapdown import NavOutputs, NavState, Strapdown, initial_state, output_times_ns

#: Gimbal attitudes: an (N, 4) array of ``rot_vehicle_imu`` at the sample stamps, or a
#: function of int64 stamps returning (M, 4) (e.g. ``Schedule.rot_vehicle_imu``).
GimbalSource = NDArray | Callable[[NDArray], NDArray]


def vehicle_attitude(rot_n_imu: ArrayLike, rot_vehicle_imu: ArrayLike) -> NDArray:
    """``rot_n_vehicle = rot_n_imu * rot_vehicle_imu^-1`` (U1), shapes (..., 4)."""
    return quat_mul(rot_n_imu, quat_conj(rot_vehicle_imu))


def gimbal_interval(rot_vehicle_imu_a: ArrayLike, rot_vehicle_imu_b: ArrayLike
                    ) -> tuple[NDArray, NDArray]:
    """Gimbal rotation over intervals and the mid-interval gimbal attitude.

    Returns
    -------
    r_b : (..., 3)
        ``rotvec(q_a^-1 q_b)`` [rad]: the block's rotation relative to the vehicle, in
        block axes (the same in the axes of either end for a fixed-axis turn).
    rot_vehicle_imu_mid : (..., 4)
        ``q_a exp(r_b / 2)``.
    """
    qa = np.asarray(rot_vehicle_imu_a, dtype=float)
    r = quat_to_rotvec(quat_mul(quat_conj(qa), rot_vehicle_imu_b))
    return r, quat_mul(qa, quat_from_rotvec(0.5 * r))


@njit
def _unrotate_one(dth: NDArray, dv: NDArray, qa: NDArray, qb: NDArray, frac: float,
                  out_dth: NDArray, out_dv: NDArray, out_q: NDArray) -> None:
    """(U2) for one interval, and the gimbal at fraction ``frac`` of it (slerp).

    ``dth``, ``dv`` (3,) block increments; ``qa``, ``qb`` (4,) unit gimbal attitudes at
    the interval ends; writes the vehicle increments to ``out_dth``, ``out_dv`` (3,) and
    ``q_a exp(frac r)`` to ``out_q`` (4,).
    """
    # r = rotvec(q_a^-1 q_b): the gimbal's rotation over the interval, block axes
    qc = np.empty(4)
    qc[0], qc[1], qc[2], qc[3] = -qa[0], -qa[1], -qa[2], qa[3]
    d = np.empty(4)
    qmul_s(qc, qb, d)
    r = np.empty(3)
    qtorotvec_s(d, r)
    rx, ry, rz = r[0], r[1], r[2]
    angle = np.sqrt(rx * rx + ry * ry + rz * rz)
    # mid-interval attitude q_m = q_a exp(r / 2)
    e = np.empty(4)
    qrotvec_s(0.5 * rx, 0.5 * ry, 0.5 * rz, e)
    qm = np.empty(4)
    qmul_s(qa, e, qm)
    ax = np.empty(3)
    safe = angle if angle > 0.0 else 1.0
    qrotate_s(qm, rx / safe, ry / safe, rz / safe, ax)
    qrotate_s(qm, dth[0] - rx, dth[1] - ry, dth[2] - rz, out_dth)
    qrotate_s(qm, dv[0], dv[1], dv[2], out_dv)
    # the mean of a vector turning at a constant rate is shortened by sinc(angle / 2)
    # perpendicular to the axis: divide that part back out
    h = 0.5 * angle
    sinc = np.sin(h) / h if h != 0.0 else 1.0
    for v in (out_dth, out_dv):
        dot = ax[0] * v[0] + ax[1] * v[1] + ax[2] * v[2]
        for i in range(3):
            par = ax[i] * dot
            v[i] = par + (v[i] - par) / sinc
    if frac == 1.0:
        out_q[:] = qb
    else:
        qrotvec_s(frac * rx, frac * ry, frac * rz, e)
        qmul_s(qa, e, out_q)


@njit
def gimbal_rotations_of(q_prev: NDArray, q: NDArray) -> NDArray:
    """``r_k = rotvec(q_{k-1}^-1 q_k)`` (N, 3) [rad], block axes, for the gimbal attitudes
    ``q`` (N, 4) at the sample stamps after ``q_prev`` (4,): the gimbal's rotation over
    each sample (what :func:`gimbal_interval` gives, one compiled loop, normalising)."""
    n = q.shape[0]
    r = np.empty((n, 3))
    a = np.empty(4)
    b = np.empty(4)
    d = np.empty(4)
    a[:] = q_prev
    qnormalize_s(a)
    prev = np.empty(4)
    prev[:] = q_prev
    for i in range(n):
        if q[i, 0] == prev[0] and q[i, 1] == prev[1] and q[i, 2] == prev[2] and \
                q[i, 3] == prev[3]:
            # a stop (most samples): conj(a) a has an exactly zero vector part, so the
            # rotation is exactly 0 either way; skip the arithmetic
            r[i, 0] = r[i, 1] = r[i, 2] = 0.0
            continue
        prev[:] = q[i]
        b[:] = q[i]
        qnormalize_s(b)
        a[0], a[1], a[2] = -a[0], -a[1], -a[2]
        qmul_s(a, b, d)
        qtorotvec_s(d, r[i])
        a[:] = b
    return r


@njit
def _unrotate_kernel(dth: NDArray, dv: NDArray, qa: NDArray, qb: NDArray, frac: NDArray
                     ) -> tuple[NDArray, NDArray, NDArray]:
    n = dth.shape[0]
    out_dth, out_dv, out_q = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 4))
    for i in range(n):
        _unrotate_one(dth[i], dv[i], qa[i], qb[i], frac[i], out_dth[i], out_dv[i], out_q[i])
    return out_dth, out_dv, out_q


def unrotate_increments(dtheta_b: ArrayLike, dv_b: ArrayLike, rot_vehicle_imu_a: ArrayLike,
                        rot_vehicle_imu_b: ArrayLike, frac: ArrayLike | None = None
                        ) -> tuple[NDArray, NDArray] | tuple[NDArray, NDArray, NDArray]:
    """Block increments to vehicle increments with the gimbal motion removed (U2).

    One compiled loop (:mod:`rins_common.jit`), so a single output costs microseconds:
    the node calls it for every output.

    Parameters
    ----------
    dtheta_b, dv_b : (N, 3)
        Block increments over the intervals [rad], [m/s] (IMU axes).
    rot_vehicle_imu_a, rot_vehicle_imu_b : (N, 4)
        Gimbal attitude (unit quaternions) at the start and the end of each interval.
    frac : (N,) float, optional
        Also return the gimbal attitude at these fractions of the intervals (the slerp
        ``q_a exp(frac rotvec(q_a^-1 q_b))``, exact for a fixed-axis turn; ``q_b`` where
        ``frac == 1``).

    Returns
    -------
    dtheta_v, dv_v : (N, 3)
        The vehicle's inertial angle increment and specific-force increment in
        base_link axes [rad], [m/s].
    rot_vehicle_imu : (N, 4)
        Only with ``frac``: the gimbal attitude there.
    """
    dth = np.ascontiguousarray(dtheta_b, dtype=float).reshape(-1, 3)
    dv = np.ascontiguousarray(dv_b, dtype=float).reshape(-1, 3)
    qa = np.ascontiguousarray(rot_vehicle_imu_a, dtype=float).reshape(-1, 4)
    qb = np.ascontiguousarray(rot_vehicle_imu_b, dtype=float).reshape(-1, 4)
    f = np.ones(len(dth)) if frac is None else \
        np.ascontiguousarray(np.broadcast_to(np.asarray(frac, dtype=float), len(dth)))
    dth_v, dv_v, q = _unrotate_kernel(dth, dv, qa, qb, f)
    return (dth_v, dv_v) if frac is None else (dth_v, dv_v, q)


@dataclass(frozen=True)
class NavSolution:
    """The vehicle solution at M output stamps (what the INS outputs carry).

    Attributes
    ----------
    t_ns : (M,) int64
        Output stamps [ns].
    lat_rad, lon_rad, height_m : (M,)
        Geodetic position (WGS-84) [rad, rad, m].
    vel_n : (M, 3)
        ENU velocity [m/s].
    rot_n_vehicle : (M, 4)
        Vehicle attitude base_link -> ENU (un-rotated).
    rot_n_imu : (M, 4)
        IMU block attitude rins_imu -> ENU.
    rot_vehicle_imu : (M, 4)
        Gimbal attitude used at the stamp.
    omega_iv_v : (M, 3)
        Un-rotated angular rate, interval mean of the sample at the stamp [rad/s], base_link.
    f_v : (M, 3)
        Un-rotated specific force, interval mean of the sample at the stamp [m/s^2].
    sample : (M,) int64
        Index, in the chunk, of the sample whose interval holds the stamp.
    """

    t_ns: NDArray
    lat_rad: NDArray
    lon_rad: NDArray
    height_m: NDArray
    vel_n: NDArray
    rot_n_vehicle: NDArray
    rot_n_imu: NDArray
    rot_vehicle_imu: NDArray
    omega_iv_v: NDArray
    f_v: NDArray
    sample: NDArray

    def __len__(self) -> int:
        return len(self.t_ns)


class Navigator:
    """Strapdown navigation of the rotational INS with un-rotated outputs.

    Parameters
    ----------
    site : Site
        The moored site: initial truth and the height reference of ``vertical: hold``.
    config : InsConfig
        ``nav_frame``, ``vertical``, ``output_rate_hz`` and the initial errors.
    t0_ns : int
        Start time [ns] (0 for a run; the gimbal is at zero then).
    rot_vehicle_imu0 : (4,) array_like
        Gimbal attitude at ``t0_ns``.
    vehicle0 : NavState, optional
        The vehicle's true initial state on a moving vehicle (position, ENU velocity,
        ``rot_n_b`` = base_link -> ENU); default the site at rest.

    Notes
    -----
    Chunking invariance: any split of the sample stream gives bit-identical results
    (the strapdown kernel carries its state; the un-rotation is per sample, with the
    last gimbal attitude of a chunk carried to the next).
    """

    def __init__(self, site: Site, config: InsConfig, t0_ns: int = 0,
                 rot_vehicle_imu0: ArrayLike = IDENTITY, vehicle0: NavState | None = None):
        self.site = site
        self.config = config
        self.vehicle0 = vehicle0
        self.block = config.nav_frame == NAV_FRAME_BLOCK
        # ins.lever_arm_compensation: each accelerometer moved to the navigation point
        self.lever = LeverArmCompensator(config.accel_positions_m) \
            if getattr(config, "lever_arm_compensation", False) else None
        self.reset(t0_ns, rot_vehicle_imu0)

    def reset(self, t0_ns: int, rot_vehicle_imu0: ArrayLike = IDENTITY) -> None:
        """Restart from the initial state at ``t0_ns`` (e.g. after a clock jump); with
        ``alignment: gyrocompass`` the alignment starts again there."""
        self.aligner: Aligner | None = None
        #: the gimbal reading at the end of the alignment (what it was un-rotated with)
        self.alignment_rot_vehicle_imu: NDArray | None = None
        self._t0_ns = int(t0_ns)
        if self.lever is not None:
            self.lever.reset()
        if self.config.gyrocompass:
            self.aligner = Aligner(self.site, self.config, t0_ns, self._known_position())
            self.core = None
        else:
            self.core = Strapdown(initial_state(self.site, self.config, rot_vehicle_imu0,
                                                t0_ns, self.vehicle0),
                                  self.config, height_ref_m=self.site.height_m)
        self._q_prev = quat_normalize(np.asarray(rot_vehicle_imu0, dtype=float))
        self._t_ns = int(t0_ns)

    def _known_position(self) -> tuple[float, float, float]:
        """The position an aligning INS is given (the site, or the vehicle's at t0)."""
        v = self.vehicle0
        return (self.site.lat_rad, self.site.lon_rad, self.site.height_m) if v is None \
            else (float(v.lat_rad), float(v.lon_rad), float(v.height_m))

    @property
    def alignment(self) -> AlignmentResult | None:
        """The self-alignment's result once it has ended (None with ``alignment: truth``
        or while aligning)."""
        return None if self.aligner is None else self.aligner.result

    def alignment_report(self, rot_n_vehicle_true: ArrayLike | None) -> AlignmentReport | None:
        """The alignment's :class:`rins_ins.alignment.AlignmentReport` against the true
        vehicle attitude at its end (None: unknown, NaN errors); None before it ends."""
        result = self.alignment
        if result is None:
            return None
        return alignment_report(result, self.alignment_rot_vehicle_imu, rot_n_vehicle_true,
                                self._t0_ns)

    @property
    def aligning(self) -> bool:
        """True while the INS aligns itself (it produces no outputs then)."""
        return self.aligner is not None and not self.aligner.done

    def _align(self, t: NDArray, dth: NDArray, dv: NDArray, q_all: NDArray | None,
               fn: Callable[[NDArray], NDArray] | None) -> int:
        """Feed the aligner; at its end start the strapdown there. Returns the samples
        used (all of them while it is still aligning)."""
        used = self.aligner.update(t, dth, dv)
        if fn is not None:
            q_end = quat_normalize(fn(t[used:used + 1]))[0]
        else:
            q_end = q_all[used - 1] if used else self._q_prev
        self._q_prev = q_end
        self._t_ns = int(t[used])
        if self.aligner.done:
            self.alignment_rot_vehicle_imu = np.array(q_end, dtype=float)
            state = aligned_state(self.aligner.result, self.config, q_end,
                                  self._known_position())
            self.core = Strapdown(state, self.config, height_ref_m=self.site.height_m)
        return used

    @property
    def t_ns(self) -> int:
        """Time of the current state [ns]."""
        return self._t_ns

    def update(self, t_ns: ArrayLike, dtheta_b: ArrayLike, dv_b: ArrayLike,
               rot_vehicle_imu: GimbalSource, height_ref_m: ArrayLike | None = None,
               gimbal_rotations: Callable[[NDArray], NDArray | None] | None = None
               ) -> NavSolution:
        """Navigate N block samples; return the vehicle solution at the output stamps.

        Parameters
        ----------
        t_ns : (N+1,) int64
            Interval boundaries [ns], ``t_ns[0]`` = the current time.
        dtheta_b, dv_b : (N, 3)
            Measured block increments [rad], [m/s] (IMU axes).
        rot_vehicle_imu : (N, 4) array or callable
            Gimbal attitude at ``t_ns[1:]`` (the reported angles), or a function of
            stamps giving it (evaluated only where needed: at the output stamps in
            block mode, at every stamp in vehicle mode).
        height_ref_m : (N,) array, optional
            The external height reference at ``t_ns[1:]`` [m], a measurement stream
            from outside the INS (``ins.height_reference: external``; NaN where there is
            no reading: the loop coasts). None with ``external``: the height is held at
            ``site.height_m`` (as ``height_reference: site``); ignored otherwise.
        gimbal_rotations : callable, optional
            ``f(t_ns (N+1,))`` -> the gimbal's rotation over each interval (N, 3) [rad],
            block axes, as :func:`gimbal_rotations_of` gives from the attitudes (e.g. read
            from a one-cycle table), or None where it has none; block mode only. Default:
            computed from ``rot_vehicle_imu``.
        """
        t, dth, dv = self._samples(t_ns, dtheta_b, dv_b)
        n = len(dth)
        if n == 0:
            return _EMPTY
        fn = rot_vehicle_imu if callable(rot_vehicle_imu) else None
        if fn is None:
            q_all = quat_normalize(np.asarray(rot_vehicle_imu, dtype=float).reshape(n, 4))
        else:
            # block mode needs the gimbal only at the output samples
            q_all = None if self.block else quat_normalize(fn(t[1:]))
        if self.aligning:
            used = self._align(t, dth, dv, q_all, fn)
            if used == n:
                return _EMPTY
            t, dth, dv = t[used:], dth[used:], dv[used:]
            q_all = None if q_all is None else q_all[used:]
            height_ref_m = None if height_ref_m is None else height_ref_m[used:]
        self._gimbal_fn = fn
        self._rotations_fn = gimbal_rotations
        href = None if height_ref_m is None or not self.config.external_height else \
            np.asarray(height_ref_m, dtype=float).reshape(len(dth))
        o = self._integrate(t, dth, dv, q_all, href)
        if len(o) == 0:
            # no output stamp in these samples (most calls of the node at 1 Hz outputs):
            # carry the gimbal attitude and skip the output arithmetic
            self._q_prev = q_all[-1] if q_all is not None else quat_normalize(fn(t[-1:]))[0]
            self._t_ns = int(t[-1])
            return _EMPTY
        sol = self._solution(t, dth, dv, o, q_all, fn)
        self._t_ns = int(t[-1])
        return sol

    def _samples(self, t_ns: ArrayLike, dtheta_b: ArrayLike, dv_b: ArrayLike
                 ) -> tuple[NDArray, NDArray, NDArray]:
        """The checked stamps (N+1,) and increments (N, 3) of :meth:`update`, the
        accelerometers' moved to the navigation point with ``ins.lever_arm_compensation``
        (:mod:`rins_ins.lever_arm`; before the alignment and the strapdown)."""
        t = np.ascontiguousarray(t_ns, dtype=np.int64)
        dth = np.asarray(dtheta_b, dtype=float).reshape(-1, 3)
        dv = np.asarray(dv_b, dtype=float).reshape(-1, 3)
        if len(t) != len(dth) + 1:
            raise ValueError(f"t_ns needs N+1 = {len(dth) + 1} boundaries, got {len(t)}")
        if self.lever is not None and len(dth):
            dv = self.lever.apply(t, dth, dv)
        return t, dth, dv

    def _integrate(self, t: NDArray, dth: NDArray, dv: NDArray, q_all: NDArray | None,
                   href: NDArray | None = None) -> NavOutputs:
        """The strapdown over the chunk, in the navigated frame, to the output stamps
        (``href``: the external height reference at ``t[1:]``, or None)."""
        out_t = output_times_ns(self.config.output_rate_hz, int(t[0]), int(t[-1]))
        if self.block:
            # the gimbal's rotation over every sample, for the turn boundaries (S4a, W5)
            r_b = None if self._rotations_fn is None else self._rotations_fn(t)
            if r_b is None:
                q_b = q_all if q_all is not None else self._gimbal_fn(t[1:])
                r_b = gimbal_rotations_of(np.ascontiguousarray(self._q_prev, dtype=float),
                                        np.ascontiguousarray(q_b, dtype=float))
            return self.core.update(t, dth, dv, out_t, gimbal_b=r_b, height_ref_m=href)
        q_a_all = np.concatenate([self._q_prev[None, :], q_all[:-1]])
        dth_v, dv_v = unrotate_increments(dth, dv, q_a_all, q_all)
        return self.core.update(t, dth_v, dv_v, out_t, height_ref_m=href)

    def _solution(self, t: NDArray, dth: NDArray, dv: NDArray, o: NavOutputs,
                  q_all: NDArray | None, fn: Callable[[NDArray], NDArray] | None
                  ) -> NavSolution:
        """The vehicle solution at the output stamps ``o`` (and the gimbal carried on)."""
        k = o.sample
        # gimbal at both ends of each output's sample interval, and at the stamp
        if q_all is not None:
            qa = np.concatenate([self._q_prev[None, :], q_all[:-1]])[k]
            qb = q_all[k]
            q_end = q_all[-1]
        else:
            qa = quat_normalize(fn(t[k]))
            qa[k == 0] = self._q_prev           # the carried attitude at t_ns[0]
            qb = quat_normalize(fn(t[k + 1]))
            q_end = quat_normalize(fn(t[-1:]))[0]
        # a stamp inside an interval: the gimbal turns about a fixed axis there (slerp)
        dth_v, dv_v, q_out = unrotate_increments(dth[k], dv[k], qa, qb, o.frac)
        if fn is not None:
            q_out = quat_normalize(fn(o.t_ns))  # exact at any stamp
        dt_s = (t[k + 1] - t[k]) / NS
        if self.block:
            rot_n_imu = o.rot_n_b
            rot_n_vehicle = vehicle_attitude(o.rot_n_b, q_out)
        else:
            rot_n_vehicle = o.rot_n_b
            rot_n_imu = quat_mul(o.rot_n_b, q_out)
        self._q_prev = q_end
        return NavSolution(t_ns=o.t_ns, lat_rad=o.lat_rad, lon_rad=o.lon_rad,
                           height_m=o.height_m, vel_n=o.vel_n, rot_n_vehicle=rot_n_vehicle,
                           rot_n_imu=rot_n_imu, rot_vehicle_imu=q_out,
                           omega_iv_v=dth_v / dt_s[:, None], f_v=dv_v / dt_s[:, None],
                           sample=k)


def _make_empty_solution() -> NavSolution:
    z1, z3, z4 = np.zeros(0), np.zeros((0, 3)), np.zeros((0, 4))
    zi = np.zeros(0, dtype=np.int64)
    for a in (z1, z3, z4, zi):
        a.flags.writeable = False
    return NavSolution(t_ns=zi, lat_rad=z1, lon_rad=z1, height_m=z1, vel_n=z3,
                       rot_n_vehicle=z4, rot_n_imu=z4, rot_vehicle_imu=z4, omega_iv_v=z3,
                       f_v=z3, sample=zi)


#: The solution of a chunk without an output stamp (most calls of the node): one shared,
#: read-only instance.
_EMPTY = _make_empty_solution()


__all__ = ["Navigator", "NavSolution", "GimbalSource", "vehicle_attitude", "gimbal_rotations_of",
           "unrotate_increments", "gimbal_interval"]
