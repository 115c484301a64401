"""Gimbal and installation geometry errors: the real gimbal versus the nominal one (ROS-free).

The nominal gimbal (:mod:`rins_kinematics.schedule`, ``rins_turntable.encoder``) is
``rot_vehicle_imu = Rx(outer) Rz(inner)``: the outer axis along base_link x, the inner axis
exactly perpendicular to it and exactly along the IMU block's z, the block's axes the
inner gimbal's. The real one is

    rot_vehicle_imu = C_base Rx(outer) R(u, inner) C_mount                        (1)

* ``C_base`` (``turntable.geometry.base_misalignment_arcsec`` ``[x, y, z]``, a rotation
  vector): gimbal base -> base_link. Its x part is a rotation about the outer axis (the
  same as an outer encoder zero offset); y and z tilt the outer axis in base_link.
* ``u = (sin d, 0, cos d)`` in the outer gimbal frame (``turntable.geometry.
  nonorthogonality_arcsec`` = d): the inner axis tilted towards the outer axis (+x), the
  non-orthogonality of the two gimbal axes. (A tilt about x instead is an outer zero offset
  plus a mounting rotation, so this one angle is the whole non-orthogonality.)
* ``C_mount`` (``imu.mounting_misalignment_arcsec`` ``[x, y, z]``, a rotation vector): IMU
  block -> inner gimbal frame. Its x and y parts tilt the inner axis in block axes, which
  becomes ``C_mount^T u ~ (-m_y, m_x, 1)``: they *are* the non-orthogonality of the inner
  axis to the block (its xy-plane); z turns the block about the inner axis (the same as an
  inner encoder zero offset).

The joints still turn by the angles the encoders read, so the block's real motion is the
schedule's timing and turn angles with each piece's fixed axis and reference attitude taken
from (1) (:func:`true_schedule`): an outer turn from joints ``(o0, i0)`` is
``R(C_base x, s theta) q0`` and an inner one ``q0 R(C_mount^T u, s theta)`` with
``q0 = (1)`` at ``(o0, i0)`` and ``s`` the joint sign, which is exactly
``Schedule.eval_pieces``' form ``R(axis_v, theta) q_turn0 = q_turn0 R(axis_i, theta)``. Every
truth (moored, moving, with lever arm) reads only those fields, so it integrates the real
motion exactly.

What the INS sees: it navigates the block from the block's own increments
(``ins.nav_frame: block``) from the true block attitude (``ins.alignment: truth`` is a
perfect alignment of the navigated frame, :func:`rot_vehicle_imu_zero`), so no geometry error
reaches the position or velocity. It reports the vehicle attitude as the block's times the
*nominal* ``Rx(o) Rz(i)`` of the readings inverse, which is off by the small rotation
(vehicle axes, first order; :func:`attitude_error_vehicle`, the linear model term)

    phi_v = b + d Rx(o) [sin i, 1 - cos i, 0] + Rx(o) Rz(i) m                      (2)

with ``b``, ``m`` the base and mounting rotation vectors: the INS's ``rot_n_vehicle`` is the
true one times ``exp(phi_v)``. The base term is constant in the vehicle frame, the mounting
term constant in the block (it turns with it), the non-orthogonality term depends on both
joints and vanishes at inner = 0; no rotation sequence cancels any of them in the attitude
output (docs/gimbal.md, Installation geometry).
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common.errors import UserError
from rins_common.rotation import (
    quat_conj,
    quat_from_axis_angle,
    quat_from_rotvec,
    quat_mul,
    quat_rotate,
)
from rins_common.units import ARCSEC
from rins_kinematics.schedule import INNER, OUTER, Schedule

_X = np.array([1.0, 0.0, 0.0])


@dataclass(frozen=True)
class Installation:
    """The real gimbal and installation geometry (small angles, radians).

    Attributes
    ----------
    nonorthogonality_rad : float
        Tilt ``d`` of the inner axis towards the outer axis, in the outer frame [rad].
    base_rotvec_rad : (3,) tuple
        Rotation vector of ``C_base`` (gimbal base -> base_link) [rad], base_link axes.
    mount_rotvec_rad : (3,) tuple
        Rotation vector of ``C_mount`` (IMU block -> inner gimbal frame) [rad].
    """

    nonorthogonality_rad: float = 0.0
    base_rotvec_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mount_rotvec_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @classmethod
    def from_arcsec(cls, nonorthogonality_arcsec: float = 0.0,
                    base_misalignment_arcsec: ArrayLike = (0.0, 0.0, 0.0),
                    mounting_misalignment_arcsec: ArrayLike = (0.0, 0.0, 0.0)) -> Installation:
        """From the scenario keys' values [arcsec] (``turntable.geometry.*``,
        ``imu.mounting_misalignment_arcsec``)."""
        def vec(v: ArrayLike) -> tuple[float, float, float]:
            a = np.asarray(v, dtype=float).reshape(3) * ARCSEC
            return (float(a[0]), float(a[1]), float(a[2]))
        return cls(float(nonorthogonality_arcsec) * ARCSEC, vec(base_misalignment_arcsec),
                   vec(mounting_misalignment_arcsec))

    @property
    def nominal(self) -> bool:
        """True when every angle is zero (the real gimbal is the nominal one)."""
        return self.nonorthogonality_rad == 0.0 and not any(self.base_rotvec_rad) \
            and not any(self.mount_rotvec_rad)

    @property
    def inner_axis_outer(self) -> NDArray:
        """The inner axis ``u`` in the outer gimbal frame, (3,) unit."""
        d = self.nonorthogonality_rad
        return np.array([math.sin(d), 0.0, math.cos(d)])

    @property
    def q_base(self) -> NDArray:
        """``C_base`` as a quaternion (gimbal base -> base_link), (4,)."""
        return quat_from_rotvec(np.asarray(self.base_rotvec_rad))

    @property
    def q_mount(self) -> NDArray:
        """``C_mount`` as a quaternion (IMU block -> inner gimbal), (4,)."""
        return quat_from_rotvec(np.asarray(self.mount_rotvec_rad))


def rot_vehicle_imu(angles_rad: ArrayLike, inst: Installation) -> NDArray:
    """The real ``rot_vehicle_imu = C_base Rx(o) R(u, i) C_mount`` (eq. 1), (N, 4).

    Parameters
    ----------
    angles_rad : (N, 2)
        Outer, inner joint angles [rad].
    inst : Installation
    """
    a = np.atleast_2d(np.asarray(angles_rad, dtype=float))
    q_o = quat_from_axis_angle(_X, a[:, OUTER])
    q_i = quat_from_axis_angle(inst.inner_axis_outer, a[:, INNER])
    return quat_mul(quat_mul(inst.q_base, q_o), quat_mul(q_i, inst.q_mount))


def rot_vehicle_imu_zero(inst: Installation) -> NDArray:
    """The block's real attitude at gimbal zero, ``C_base C_mount`` (4,): where every schedule
    starts, so the INS's true initial block attitude is ``rot_n_vehicle`` times this."""
    return rot_vehicle_imu(np.zeros((1, 2)), inst)[0]


def true_schedule(schedule: Schedule, inst: Installation) -> Schedule:
    """The schedule the block really follows: the same timing, turn angles and joint angles,
    each piece's ``axis_v``, ``axis_i`` and ``q_turn0`` from the real geometry (module doc).

    Parameters
    ----------
    schedule : Schedule
        The schedule the joints follow (the nominal one, or a servo schedule: any
        :class:`Schedule` whose ``pieces`` carry ``joints0`` at each turn's start).
    inst : Installation

    Returns
    -------
    Schedule
        ``schedule`` itself when ``inst`` is nominal (bit-identical results); otherwise a
        shallow copy with new ``pieces`` (every other column shared) and the attribute
        ``installation``.

    Raises
    ------
    UserError
        Simultaneous two-axis turns (``inner_ratio != 0``): their inner rotation is applied
        about the block's z, which the real geometry moves; not modelled.
    """
    if inst.nominal:
        return schedule
    p = schedule.pieces
    if np.any(np.asarray(p.inner_ratio) != 0.0):
        raise UserError(
            f"turntable.geometry / imu.mounting_misalignment_arcsec: not allowed with "
            f"turntable.sequence {schedule.name!r}, which turns both joints at once "
            "(simultaneous two-axis steps are not modelled with geometry errors); allowed: "
            "all geometry angles 0, or a sequence of single-axis turns")
    q0 = rot_vehicle_imu(p.joints0, inst)                       # (P, 4) at theta = 0
    sign = np.asarray(p.joint_sign, dtype=float)[:, None]
    outer = (np.asarray(p.joint) == OUTER)[:, None]
    axis_outer_v = np.broadcast_to(quat_rotate(inst.q_base, _X), q0.shape[:-1] + (3,))
    axis_inner_i = np.broadcast_to(quat_rotate(quat_conj(inst.q_mount),
                                               inst.inner_axis_outer), axis_outer_v.shape)
    axis_v = np.where(outer, sign * axis_outer_v, quat_rotate(q0, sign * axis_inner_i))
    axis_i = np.where(outer, quat_rotate(quat_conj(q0), sign * axis_outer_v),
                      sign * axis_inner_i)
    out = copy.copy(schedule)
    out.pieces = replace(p, axis_v=np.ascontiguousarray(axis_v),
                         axis_i=np.ascontiguousarray(axis_i), q_turn0=np.ascontiguousarray(q0))
    out.installation = inst
    return out


def attitude_error_vehicle(angles_rad: ArrayLike, inst: Installation) -> NDArray:
    """First-order rotation ``phi_v`` (eq. 2) by which the nominal gimbal misplaces the block,
    vehicle axes, (N, 3) [rad]: ``Q_true Q_nominal^T = exp([phi_v x])`` to first order, so
    the INS's reported ``rot_n_vehicle`` is the true one times ``exp(phi_v)``: its attitude
    error (vehicle axes) is ``+phi_v`` (the linear model of these terms).

    Parameters
    ----------
    angles_rad : (N, 2)
        Outer, inner joint angles [rad] (what the encoders read).
    inst : Installation

    Notes
    -----
    Tilting the axis of ``R(z, i)`` by ``dz = d x`` moves it by ``sin(i) dz + (1 - cos i)
    z x dz`` (left rotation), here ``d [sin i, 1 - cos i, 0]`` in the outer frame; the mount
    rotation ``m`` on the right is ``Rx(o) Rz(i) m`` on the left; the base one is ``b``.
    The neglected terms are of second order in the angles (below ``|angle|^2``).
    """
    a = np.atleast_2d(np.asarray(angles_rad, dtype=float))
    o, i = a[:, OUTER], a[:, INNER]
    d = inst.nonorthogonality_rad
    psi = d * np.stack([np.sin(i), 1.0 - np.cos(i), np.zeros_like(i)], axis=-1)
    q_o = quat_from_axis_angle(_X, o)
    q_oi = quat_mul(q_o, quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), i))
    m = np.broadcast_to(np.asarray(inst.mount_rotvec_rad), psi.shape)
    return np.asarray(inst.base_rotvec_rad) + quat_rotate(q_o, psi) + quat_rotate(q_oi, m)


__all__ = ["Installation", "rot_vehicle_imu", "rot_vehicle_imu_zero", "true_schedule",
           "attitude_error_vehicle"]
