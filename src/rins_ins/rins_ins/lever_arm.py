"""Lever-arm compensation: each accelerometer's increment moved to the navigation point.

ROS-free. The INS navigates the gimbal's rotation centre (the navigation point), but
accelerometer ``i`` sits at ``p_i`` (block axes) from it: the IMU simulator's
``imu.lever_arm_m`` plus the size effect ``imu.accel.position_i_m``. Besides the specific
force of the centre it feels the lever-arm terms of its point (a rigid block turning at
``omega = omega_ib_b``, ``alpha`` its derivative)

    f_i = f_centre + omega x (omega x p_i) + alpha x p_i                       (L1)

whose integral over a sample ``[t_{k-1}, t_k]`` is

    dv_i = dv_centre + int omega x (omega x p_i) dt + (omega(t_k) - omega(t_{k-1})) x p_i

(the tangential term integrates to the change of the sensor's velocity ``omega x p_i``,
including the steps where the gimbal's rate jumps at a turn's start and end). The INS
knows ``p_i`` as a real one knows its block's geometry (its own configuration,
``ins.accel_position_{x,y,z}_m``; ``ins.lever_arm_compensation`` switches this on) and
``omega`` only from its own gyros: per sample ``w_k = dtheta_k / dt_k``. It removes, from
component ``i`` of each increment,

    c_k,i = [ w_k x (w_k x p_i) dt_k + (w_k - w_{k-1}) x p_i ]_i               (L2)

Why the residual stays bounded: the tangential part of (L2) telescopes, its sum over any
run of samples is ``(w_last - w_first) x p_i``, the exact change up to the difference
between an interval-mean rate and the rate at a stamp; so the only errors are (i) a rate
jump inside a sample is split over that sample and the next (a velocity impulse moved by
at most one sample: a position error of ``|d omega| |p| dt``, 2e-6 m for 5 cm at 12 deg/s
and 100 Hz, undone at the turn's end) and (ii) the centripetal term of a sample straddling
a turn boundary, ``rate^2 tau (1 - tau/T) |p|`` (zero when the boundaries fall on stamps,
as the built-in schedules' at 100 Hz). The INS's rate includes the Earth's rate, so the
Coriolis term of the truth (``2 omega_ie x (omega_vi x p)``) is compensated too (the block's
total inertial rate in (L1) contains it, see docs/imu.md). The first sample after a
(re)start has no previous rate: it takes its own (no step), as the truth starts at rest.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common.jit import njit
from rins_common.units import NS


@njit
def _compensate(t_ns: NDArray, dth: NDArray, dv: NDArray, pos: NDArray, w_prev: NDArray,
                have_prev: bool, out: NDArray) -> None:
    """(L2) on every sample: ``out = dv - c`` (N, 3); ``w_prev`` (3,) is updated in place
    to the last sample's rate [rad/s]. ``pos`` (3, 3): row i, accelerometer i [m]."""
    wpx, wpy, wpz = w_prev[0], w_prev[1], w_prev[2]
    for k in range(dth.shape[0]):
        dt = (t_ns[k + 1] - t_ns[k]) / NS
        wx = dth[k, 0] / dt
        wy = dth[k, 1] / dt
        wz = dth[k, 2] / dt
        if not have_prev:
            wpx, wpy, wpz = wx, wy, wz
            have_prev = True
        dx, dy, dz = wx - wpx, wy - wpy, wz - wpz
        for i in range(3):
            px, py, pz = pos[i, 0], pos[i, 1], pos[i, 2]
            cx = wy * pz - wz * py                  # w x p
            cy = wz * px - wx * pz
            cz = wx * py - wy * px
            if i == 0:
                cen = wy * cz - wz * cy             # (w x (w x p))_x
                tan = dy * pz - dz * py             # (dw x p)_x
            elif i == 1:
                cen = wz * cx - wx * cz
                tan = dz * px - dx * pz
            else:
                cen = wx * cy - wy * cx
                tan = dx * py - dy * px
            out[k, i] = dv[k, i] - (cen * dt + tan)
        wpx, wpy, wpz = wx, wy, wz
    w_prev[0], w_prev[1], w_prev[2] = wpx, wpy, wpz


class LeverArmCompensator:
    """Removes the lever-arm terms (L2) of each accelerometer's known position.

    Parameters
    ----------
    accel_positions_m : (3, 3) array_like
        Row ``i``: accelerometer ``i``'s position relative to the navigation point (the
        gimbal's rotation centre), block axes [m] (``ins.accel_position_{x,y,z}_m``).

    Notes
    -----
    Sequential (the previous sample's rate is carried): consecutive calls give the same
    numbers as one call over the whole stream, bit for bit. :meth:`reset` forgets it.
    """

    def __init__(self, accel_positions_m: ArrayLike):
        self.positions_m = np.ascontiguousarray(accel_positions_m, dtype=float).reshape(3, 3)
        self._w_prev = np.zeros(3)
        self._have_prev = False

    def reset(self) -> None:
        """Forget the previous sample (after a restart of the INS)."""
        self._w_prev[:] = 0.0
        self._have_prev = False

    def apply(self, t_ns: ArrayLike, dtheta_b: ArrayLike, dv_b: ArrayLike) -> NDArray:
        """The accelerometer increments moved to the navigation point.

        Parameters
        ----------
        t_ns : (N+1,) int64
            Interval boundaries [ns].
        dtheta_b : (N, 3)
            Measured gyro increments [rad], block axes.
        dv_b : (N, 3)
            Measured accelerometer increments [m/s], block axes (component i from
            accelerometer i).

        Returns
        -------
        (N, 3) ndarray
            ``dv_b - c`` (L2) [m/s], a new array.
        """
        t = np.ascontiguousarray(t_ns, dtype=np.int64)
        dth = np.ascontiguousarray(dtheta_b, dtype=float).reshape(-1, 3)
        dv = np.ascontiguousarray(dv_b, dtype=float).reshape(-1, 3)
        out = np.empty_like(dv)
        if len(dv):
            _compensate(t, dth, dv, self.positions_m, self._w_prev, self._have_prev, out)
            self._have_prev = True
        return out


__all__ = ["LeverArmCompensator"]
