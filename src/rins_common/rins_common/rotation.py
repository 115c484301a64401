"""Rotations: unit quaternions and rotation vectors, the one home for the project.

Conventions
-----------
* Quaternions are stored scalar-last ``[x, y, z, w]`` (the order of ROS
  ``geometry_msgs/Quaternion`` and of scipy), shape ``(..., 4)``.
* ``rot_ab`` / ``q_ab`` maps vectors from frame b into frame a: ``v_a = rot_ab v_b``;
  composition is ``q_ac = q_ab * q_bc``.
* A rotation vector ``phi`` (shape ``(..., 3)``, rad) is the axis times the angle.

Euler angles are deliberately absent for the gimbal: a 180 deg roll passes through
the pitch singularity. They appear only as vehicle roll/pitch/heading outputs.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .jit import njit

IDENTITY: NDArray = np.array([0.0, 0.0, 0.0, 1.0])


def quat_mul(p: ArrayLike, q: ArrayLike) -> NDArray:
    """Hamilton product ``p * q`` of quaternions, shape (..., 4)."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    px, py, pz, pw = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qx, qy, qz, qw = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
        pw * qw - px * qx - py * qy - pz * qz,
    ], axis=-1)


def quat_conj(q: ArrayLike) -> NDArray:
    """Conjugate (the inverse of a unit quaternion), shape (..., 4)."""
    q = np.array(q, dtype=float)
    q[..., :3] *= -1.0
    return q


def quat_normalize(q: ArrayLike) -> NDArray:
    """Unit quaternion with non-negative scalar part, shape (..., 4)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0.0, -q, q)


def _half_sinc(angle: NDArray) -> NDArray:
    """``sin(angle/2) / angle`` with its Taylor series near zero."""
    small = np.abs(angle) < 1e-4
    a2 = angle * angle
    safe = np.where(small, 1.0, angle)
    return np.where(small, 0.5 - a2 / 48.0 + a2 * a2 / 3840.0, np.sin(0.5 * safe) / safe)


def quat_from_rotvec(phi: ArrayLike) -> NDArray:
    """Quaternion of rotation vector ``phi`` [rad], shape (..., 3) -> (..., 4)."""
    phi = np.asarray(phi, dtype=float)
    angle = np.linalg.norm(phi, axis=-1)
    k = _half_sinc(angle)
    return np.concatenate([phi * k[..., None], np.cos(0.5 * angle)[..., None]], axis=-1)


def quat_to_rotvec(q: ArrayLike) -> NDArray:
    """Rotation vector [rad] of a unit quaternion, angle in [0, pi], shape (..., 3)."""
    q = quat_normalize(q)
    s = np.linalg.norm(q[..., :3], axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 3])
    k = _half_sinc(angle)
    return q[..., :3] / k[..., None]


def slerp(q_a: ArrayLike, q_b: ArrayLike, frac: ArrayLike) -> NDArray:
    """Spherical linear interpolation between unit quaternions.

    Parameters
    ----------
    q_a, q_b : (..., 4) array_like
        Unit quaternions at ``frac = 0`` and ``frac = 1``.
    frac : (...) array_like
        Fraction of the way from ``q_a`` to ``q_b`` (any real: outside [0, 1] it
        extrapolates along the same rotation).

    Returns
    -------
    (..., 4) ndarray
        ``q_a exp(frac rotvec(q_a^-1 q_b))``: the rotation a constant-rate turn about a
        fixed axis has reached at ``frac`` (the shorter way: the relative rotation's
        angle is in [0, pi], whatever the sign of ``q_b``).
    """
    qa = np.asarray(q_a, dtype=float)
    r = quat_to_rotvec(quat_mul(quat_conj(qa), q_b))
    return quat_mul(qa, quat_from_rotvec(np.asarray(frac, dtype=float)[..., None] * r))


def quat_from_axis_angle(axis: ArrayLike, angle_rad: ArrayLike) -> NDArray:
    """Quaternion of a rotation by ``angle_rad`` about unit vector ``axis``, shape (..., 4)."""
    axis = np.asarray(axis, dtype=float)
    half = 0.5 * np.asarray(angle_rad, dtype=float)
    return np.concatenate([axis * np.sin(half)[..., None],
                           np.broadcast_to(np.cos(half), np.broadcast_shapes(
                               np.shape(half), axis.shape[:-1]))[..., None]], axis=-1)


def quat_to_dcm(q: ArrayLike) -> NDArray:
    """Direction cosine matrix of a unit quaternion, shape (..., 4) -> (..., 3, 3)."""
    q = np.asarray(q, dtype=float)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.empty(q.shape[:-1] + (3, 3))     # filled in place: nested np.stack costs 3x
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - z * w)
    m[..., 0, 2] = 2 * (x * z + y * w)
    m[..., 1, 0] = 2 * (x * y + z * w)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - x * w)
    m[..., 2, 0] = 2 * (x * z - y * w)
    m[..., 2, 1] = 2 * (y * z + x * w)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def dcm_to_quat(mat: ArrayLike) -> NDArray:
    """Unit quaternion (scalar part >= 0) of a rotation matrix, (..., 3, 3) -> (..., 4).

    Shepperd's method: the largest of the four candidate pivots keeps it exact
    for 180 deg rotations (the gimbal's stop attitudes).
    """
    m = np.asarray(mat, dtype=float)
    tr = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    cand = np.stack([m[..., 0, 0], m[..., 1, 1], m[..., 2, 2], tr], axis=-1)
    i = np.argmax(cand, axis=-1)
    out = np.empty(m.shape[:-2] + (4,))
    # w pivot
    s = np.sqrt(np.maximum(1.0 + tr, 0.0)) * 2.0
    sel = i == 3
    safe = np.where(s == 0, 1.0, s)
    qw = np.stack([(m[..., 2, 1] - m[..., 1, 2]) / safe, (m[..., 0, 2] - m[..., 2, 0]) / safe,
                   (m[..., 1, 0] - m[..., 0, 1]) / safe, 0.25 * s], -1)
    out[sel] = qw[sel]
    for k in range(3):
        a, b = (k + 1) % 3, (k + 2) % 3
        s = np.sqrt(np.maximum(1.0 + m[..., k, k] - m[..., a, a] - m[..., b, b], 0.0)) * 2.0
        safe = np.where(s == 0, 1.0, s)
        q = np.empty(m.shape[:-2] + (4,))
        q[..., k] = 0.25 * s
        q[..., a] = (m[..., a, k] + m[..., k, a]) / safe
        q[..., b] = (m[..., b, k] + m[..., k, b]) / safe
        q[..., 3] = (m[..., b, a] - m[..., a, b]) / safe
        sel = i == k
        out[sel] = q[sel]
    return quat_normalize(out)


def quat_rotate(q: ArrayLike, v: ArrayLike) -> NDArray:
    """Rotate vectors: ``q v q*``, shapes (..., 4), (..., 3) -> (..., 3)."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    # t = 2 u x v, v + w t + u x t, written out (np.cross costs 10 us even on one row)
    ux, uy, uz, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    vx, vy, vz = v[..., 0], v[..., 1], v[..., 2]
    tx = 2.0 * (uy * vz - uz * vy)
    ty = 2.0 * (uz * vx - ux * vz)
    tz = 2.0 * (ux * vy - uy * vx)
    return np.stack(np.broadcast_arrays(vx + w * tx + (uy * tz - uz * ty),
                                        vy + w * ty + (uz * tx - ux * tz),
                                        vz + w * tz + (ux * ty - uy * tx)), axis=-1)


def skew(v: ArrayLike) -> NDArray:
    """Cross-product matrix ``[v x]``, shape (..., 3) -> (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    z = np.zeros(v.shape[:-1])
    return np.stack([np.stack([z, -v[..., 2], v[..., 1]], -1),
                     np.stack([v[..., 2], z, -v[..., 0]], -1),
                     np.stack([-v[..., 1], v[..., 0], z], -1)], axis=-2)


def dcm_to_rpy(mat: ArrayLike) -> NDArray:
    """Vehicle roll, pitch, yaw [rad] of ``rot_n_base`` (ENU, REP-103 ZYX), shape (..., 3).

    Output only (heading for a display); never used to represent the gimbal.
    """
    m = np.asarray(mat, dtype=float)
    roll = np.arctan2(m[..., 2, 1], m[..., 2, 2])
    pitch = -np.arcsin(np.clip(m[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(m[..., 1, 0], m[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def small_angle_error(rot_est: ArrayLike, rot_true: ArrayLike) -> NDArray:
    """Attitude error vector ``psi`` with ``rot_est = exp([psi x]) rot_true``, shape (..., 3).

    Both arguments are quaternions ``q_nb``; psi is resolved in the n frame.
    """
    return quat_to_rotvec(quat_mul(rot_est, quat_conj(rot_true)))


# ---------------------------------------------------------------------------
# Scalar forms for compiled sequential kernels (numba). Same conventions.

@njit
def qmul_s(p: NDArray, q: NDArray, out: NDArray) -> None:
    """``out = p * q`` for single quaternions (out may not alias p or q)."""
    px, py, pz, pw = p[0], p[1], p[2], p[3]
    qx, qy, qz, qw = q[0], q[1], q[2], q[3]
    out[0] = pw * qx + px * qw + py * qz - pz * qy
    out[1] = pw * qy - px * qz + py * qw + pz * qx
    out[2] = pw * qz + px * qy - py * qx + pz * qw
    out[3] = pw * qw - px * qx - py * qy - pz * qz


@njit
def qrotvec_s(phi0: float, phi1: float, phi2: float, out: NDArray) -> None:
    """``out`` = quaternion of rotation vector ``(phi0, phi1, phi2)`` [rad]."""
    a2 = phi0 * phi0 + phi1 * phi1 + phi2 * phi2
    if a2 < 1e-8:
        k = 0.5 - a2 / 48.0 + a2 * a2 / 3840.0
        c = 1.0 - a2 / 8.0 + a2 * a2 / 384.0
    else:
        a = np.sqrt(a2)
        k = np.sin(0.5 * a) / a
        c = np.cos(0.5 * a)
    out[0] = phi0 * k
    out[1] = phi1 * k
    out[2] = phi2 * k
    out[3] = c


#: Largest squared angle [rad^2] of :func:`qrotvec_series_s`'s series branch (0.01 rad):
#: the first term left out is ``a^10 / (2^10 10!)`` relative, below 1e-26 there.
SERIES_A2_MAX: float = 1e-4


@njit
def qrotvec_series_s(phi0: float, phi1: float, phi2: float, out: NDArray) -> None:
    """:func:`qrotvec_s` with its series carried to ``a^8``, so the sines are needed only
    above 0.01 rad (:data:`SERIES_A2_MAX`): a sample's rotation on a rolling ship or a
    turning gimbal costs no libm call. Equal to the closed form to rounding (1 ulp)."""
    a2 = phi0 * phi0 + phi1 * phi1 + phi2 * phi2
    if a2 < SERIES_A2_MAX:
        # sin(a/2)/a and cos(a/2) by Horner in a^2 (Taylor to a^8)
        k = 0.5 + a2 * (-1.0 / 48.0 + a2 * (1.0 / 3840.0 + a2 * (-1.0 / 645120.0
                                                               + a2 / 185794560.0)))
        c = 1.0 + a2 * (-0.125 + a2 * (1.0 / 384.0 + a2 * (-1.0 / 46080.0
                                                         + a2 / 10321920.0)))
    else:
        a = np.sqrt(a2)
        k = np.sin(0.5 * a) / a
        c = np.cos(0.5 * a)
    out[0] = phi0 * k
    out[1] = phi1 * k
    out[2] = phi2 * k
    out[3] = c


@njit
def qtorotvec_s(q: NDArray, out: NDArray) -> None:
    """``out`` = rotation vector [rad] of a single quaternion, angle in [0, pi] (the scalar
    form of :func:`quat_to_rotvec`: normalised, sign made scalar-part >= 0)."""
    n = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    sgn = -1.0 if q[3] < 0.0 else 1.0
    x, y, z, w = sgn * q[0] / n, sgn * q[1] / n, sgn * q[2] / n, sgn * q[3] / n
    angle = 2.0 * np.arctan2(np.sqrt(x * x + y * y + z * z), w)
    if abs(angle) < 1e-4:
        a2 = angle * angle
        k = 0.5 - a2 / 48.0 + a2 * a2 / 3840.0
    else:
        k = np.sin(0.5 * angle) / angle
    out[0] = x / k
    out[1] = y / k
    out[2] = z / k


@njit
def qrotate_s(q: NDArray, v0: float, v1: float, v2: float, out: NDArray) -> None:
    """``out = q v q*`` for a single quaternion and vector."""
    ux, uy, uz, w = q[0], q[1], q[2], q[3]
    tx = 2.0 * (uy * v2 - uz * v1)
    ty = 2.0 * (uz * v0 - ux * v2)
    tz = 2.0 * (ux * v1 - uy * v0)
    out[0] = v0 + w * tx + (uy * tz - uz * ty)
    out[1] = v1 + w * ty + (uz * tx - ux * tz)
    out[2] = v2 + w * tz + (ux * ty - uy * tx)


@njit
def axis_angle_dcm_s(axis: NDArray, c: float, s: float, out: NDArray) -> None:
    """Rotation matrix of ``cos = c``, ``sin = s`` about the unit ``axis`` (3,), into
    ``out`` (3, 3): ``R = c I + s [axis x] + (1 - c) axis axis^T`` (Rodrigues)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = (1.0 - c) * axis[i] * axis[j] + (c if i == j else 0.0)
    out[0, 1] -= s * axis[2]
    out[0, 2] += s * axis[1]
    out[1, 0] += s * axis[2]
    out[1, 2] -= s * axis[0]
    out[2, 0] -= s * axis[1]
    out[2, 1] += s * axis[0]


@njit
def qnormalize_s(q: NDArray) -> None:
    """Normalize a single quaternion in place."""
    n = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    q[0] /= n
    q[1] /= n
    q[2] /= n
    q[3] /= n
