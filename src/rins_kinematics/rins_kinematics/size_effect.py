"""The size effect: each accelerometer at its own position in the block (ROS-free).

A real IMU block cannot put its three accelerometers at one point: accelerometer ``i``
(x, y, z) sits at its own position ``r_i`` (block axes) relative to the IMU's reference
point, which is itself at ``imu.lever_arm_m`` (``l``) from the gimbal's rotation centre.
Accelerometer ``i`` therefore feels the lever-arm specific force of the point ``l + r_i``,
and reads its component ``i`` only:

    dv_i = [ int f_b dt + lever(l + r_i) ]_i                                   (S1)

with ``lever(p)`` the lever-arm increment of a point ``p`` of the turning block
(:mod:`rins_kinematics.truth`, "Lever arm": centripetal ``omega x (omega x p)``,
tangential ``alpha x p``, the Coriolis term over the rotating Earth and the velocity steps
``d(omega) x p`` where the gimbal rate jumps). The gyro increments do not depend on where
a point of the rigid block is.

:class:`SizeEffectTruth` holds one exact truth (:class:`~rins_kinematics.truth.Truth`,
:class:`~rins_kinematics.two_axis.TwoAxisTruth` or
:class:`~rins_kinematics.truth.VehicleTruth`) per *distinct* position ``l + r_i`` and takes
component ``i`` of ``dv`` from truth ``i`` (S1): the truths' kernels are untouched, so every
number is theirs; with all ``r_i`` equal it *is* the single-lever-arm truth, bit for bit
(one truth, every component from it). It costs only when set: :func:`size_effect_truth`
returns the plain truth when every ``r_i`` is zero (the default), and each moored truth keeps
its own one-cycle table (:meth:`cache_cycle`).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_kinematics.truth import VehicleTruth
from rins_kinematics.two_axis import truth_for


def accel_positions(lever_arm_m: ArrayLike, size_effect_m: ArrayLike) -> NDArray:
    """Positions of the three accelerometers relative to the rotation centre, (3, 3) [m].

    Parameters
    ----------
    lever_arm_m : (3,) array_like
        The IMU's reference point relative to the rotation centre, block axes
        (``imu.lever_arm_m``).
    size_effect_m : (3, 3) array_like
        Row ``i``: accelerometer ``i``'s position relative to that point, block axes
        (``imu.accel.position_{x,y,z}_m``).

    Returns
    -------
    (3, 3) ndarray
        Row ``i``: ``lever_arm_m + size_effect_m[i]``.
    """
    return (np.asarray(lever_arm_m, dtype=float).reshape(1, 3)
            + np.asarray(size_effect_m, dtype=float).reshape(3, 3))


class SizeEffectTruth:
    """Exact truth increments with each accelerometer at its own position (S1).

    Parameters
    ----------
    truths : sequence of truths
        One exact truth per distinct position (each with the interface of
        :class:`~rins_kinematics.truth.Truth`: ``increments``, ``cache_cycle`` where it
        has one, ``_add_rate_steps`` for the moored ones).
    axis_truth : (3,) sequence of int
        For accelerometer ``i``, the index in ``truths`` of the truth at its position.
    positions_m : (3, 3) array_like
        Row ``i``: accelerometer ``i``'s position relative to the rotation centre [m].

    Build with :func:`size_effect_truth`.
    """

    def __init__(self, truths, axis_truth, positions_m: ArrayLike):
        self.truths = list(truths)
        self.axis_truth = tuple(int(j) for j in axis_truth)
        self.positions_m = np.array(positions_m, dtype=float).reshape(3, 3)
        first = self.truths[0]
        self.schedule = first.schedule
        self.site = first.site
        #: The common lever arm, when the three positions are one point (else None).
        self.lever_arm_m = first.lever_arm_m if len(self.truths) == 1 else None
        self._lever = bool(np.any(self.positions_m != 0.0))

    def increments(self, t_ns: ArrayLike) -> tuple[NDArray, NDArray]:
        """Exact ``(dtheta_b, dv_b)`` (N, 3) over ``[t_ns[i], t_ns[i+1]]`` (S1).

        ``dtheta_b`` [rad] is the first truth's (the same for every point of the block);
        ``dv_b[:, i]`` [m/s] is component ``i`` of the truth at accelerometer ``i``.
        """
        parts = [tr.increments(t_ns) for tr in self.truths]
        if len(parts) == 1:
            return parts[0]
        dth = parts[0][0]
        dv = np.empty_like(parts[0][1])
        for i, j in enumerate(self.axis_truth):
            dv[:, i] = parts[j][1][:, i]
        return dth, dv

    def cache_cycle(self, rate_hz: float) -> bool:
        """:meth:`rins_kinematics.truth.Truth.cache_cycle` of every truth; True when all
        of them built a table."""
        return all([tr.cache_cycle(rate_hz) for tr in self.truths])

    def _add_rate_steps(self, t: NDArray, dv: NDArray) -> None:
        """The velocity steps of each accelerometer at the gimbal's rate jumps, component
        ``i`` from the truth at accelerometer ``i`` (:meth:`Truth._add_rate_steps`; a
        :class:`~rins_kinematics.truth.VehicleTruth` has its steps only within ``dv``)."""
        for i, j in enumerate(self.axis_truth):
            if not hasattr(self.truths[j], "_add_rate_steps"):
                continue
            steps = np.zeros_like(dv)
            self.truths[j]._add_rate_steps(t, steps)
            dv[:, i] += steps[:, i]


def size_effect_truth(schedule, site, lever_arm_m: ArrayLike = (0.0, 0.0, 0.0),
                      size_effect_m: ArrayLike | None = None, vehicle=None):
    """The exact truth of the block with its accelerometers where they are.

    Parameters
    ----------
    schedule : rins_kinematics.schedule.Schedule
    site : rins_common.site.Site
        The static site (ignored with ``vehicle``: the vehicle's own site).
    lever_arm_m : (3,) array_like
        ``imu.lever_arm_m`` [m, block axes].
    size_effect_m : (3, 3) array_like, optional
        ``imu.accel.position_{x,y,z}_m`` rows [m, block axes]; None or all zero: the plain
        single-lever-arm truth (:func:`rins_kinematics.two_axis.truth_for` or
        :class:`~rins_kinematics.truth.VehicleTruth`), the same object as before.
    vehicle : rins_kinematics.vehicle.Vehicle, optional
        A moving vehicle: the truths are :class:`~rins_kinematics.truth.VehicleTruth`.

    Returns
    -------
    Truth, TwoAxisTruth, VehicleTruth or SizeEffectTruth
    """
    def make(p):
        return truth_for(schedule, site, p) if vehicle is None else \
            VehicleTruth(schedule, vehicle, p)

    lever = np.asarray(lever_arm_m, dtype=float).reshape(3)
    if size_effect_m is None or not np.any(np.asarray(size_effect_m, dtype=float) != 0.0):
        return make(lever)
    pos = accel_positions(lever, size_effect_m)
    distinct: list[NDArray] = []
    axis_truth = []
    for p in pos:
        for j, q in enumerate(distinct):
            if np.array_equal(p, q):
                axis_truth.append(j)
                break
        else:
            distinct.append(p)
            axis_truth.append(len(distinct) - 1)
    return SizeEffectTruth([make(p) for p in distinct], axis_truth, pos)


__all__ = ["SizeEffectTruth", "size_effect_truth", "accel_positions"]
