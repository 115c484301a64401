"""Exact increments over simultaneous two-axis turns of the gimbal (ROS-free).

A simultaneous turn (a schedule step with ``inner_angle_deg``, see
:class:`rins_kinematics.schedule.Pieces`) moves both joints at once::

    rot_vehicle_imu(tau) = R(axis_v, theta) q0 R(e_z, k theta),   theta = theta(tau)

so the block has no fixed rotation axis and the closed-form ``cos/sin(theta)``
integrals of :mod:`rins_kinematics.truth` do not apply. Here the integrals of the
true angular rate and specific force over a sub-interval inside one such piece are
taken by composite Gauss-Legendre quadrature of the exact attitude from
``Schedule.eval_pieces``: the integrand is an entire function of ``tau`` (products of
sines and cosines of a polynomial of degree <= 2), and :data:`GL_NODES` nodes per panel
of at most :data:`GL_PANEL_RAD` of combined joint angle leave a remainder of order
``0.5^32 / 32!`` (below 1e-40 relative): exact to rounding.

``omega_vi_i = q^-1 axis_v theta' + e_z k theta'`` (the outer axis is fixed in the
vehicle, the inner one in the block): its inner part integrates exactly to
``e_z k dtheta``; the outer part is quadrature like the rest.

:class:`TwoAxisTruth` is :class:`rins_kinematics.truth.Truth` with these rows replaced
(:func:`truth_for` picks it when a schedule has such turns); the analytic model's inputs
use it. Folding it into ``Truth`` itself (so the nodes and the batch engine use it too) is
a small change of ``truth.py``'s owner: the rows of ``inner_ratio != 0`` pieces in
``Truth._smooth``.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rins_common.rotation import quat_conj, quat_rotate
from rins_common.units import NS
from rins_kinematics.truth import Truth, earth_rate_vehicle, specific_force_vehicle

#: Gauss-Legendre order per panel.
GL_NODES: int = 16
#: Largest combined joint angle covered by one panel [rad].
GL_PANEL_RAD: float = 0.5

_GL_X, _GL_W = np.polynomial.legendre.leggauss(GL_NODES)


def _nodes(schedule, idx: NDArray, tau_a: NDArray, T: NDArray
           ) -> tuple[NDArray, NDArray, NDArray]:
    """Quadrature nodes ``tau`` (K, Q), weights (Q,) on [0, 1] and the piece index (K, Q)."""
    p = schedule.pieces
    _, rate_a, _ = schedule.eval_pieces(idx, tau_a)
    _, rate_b, _ = schedule.eval_pieces(idx, tau_a + T)
    spin = 1.0 + np.abs(p.inner_ratio[idx])
    sweep = float(np.max(np.maximum(np.abs(rate_a), np.abs(rate_b)) * spin * T, initial=0.0))
    panels = max(1, int(np.ceil(sweep / GL_PANEL_RAD)))
    edges = np.arange(panels)[:, None]
    u = ((edges + 0.5 * (_GL_X[None, :] + 1.0)) / panels).ravel()
    w = np.tile(_GL_W, panels) / (2.0 * panels)
    tau = tau_a[:, None] + T[:, None] * u[None, :]
    return tau, w, np.repeat(idx, len(u)).reshape(tau.shape)


def two_axis_increments(schedule, idx: NDArray, tau_a: NDArray, T: NDArray,
                        omega_ie_v: NDArray, f_v: NDArray) -> tuple[NDArray, NDArray]:
    """``(dtheta_b, dv_b)`` over sub-intervals inside simultaneous two-axis turn pieces.

    Parameters
    ----------
    schedule : rins_kinematics.schedule.Schedule
    idx : (K,) int
        Piece index of each sub-interval (pieces with ``inner_ratio != 0``).
    tau_a : (K,) float
        Start of each sub-interval, local time in its piece [s].
    T : (K,) float
        Length of each sub-interval [s] (it must end inside the piece).
    omega_ie_v : (3,) float
        Earth rate in the vehicle frame [rad/s] (``truth.earth_rate_vehicle``).
    f_v : (3,) float
        Specific force in the vehicle frame [m/s^2] (``truth.specific_force_vehicle``).

    Returns
    -------
    dtheta_b : (K, 3)
        Integral of ``rot_imu_vehicle omega_ie_v + omega_vi_i`` [rad], IMU block axes.
    dv_b : (K, 3)
        Integral of ``rot_imu_vehicle f_v`` [m/s], IMU block axes.
    """
    idx = np.asarray(idx)
    tau_a = np.asarray(tau_a, dtype=float)
    T = np.asarray(T, dtype=float)
    if len(idx) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3))
    p = schedule.pieces
    if np.any(p.inner_ratio[idx] == 0.0):
        raise ValueError("two_axis_increments: every piece must be a simultaneous turn")
    tau, w, ii = _nodes(schedule, idx, tau_a, T)
    _, rate, q = schedule.eval_pieces(ii.ravel(), tau.ravel())
    q_inv = quat_conj(q)
    outer = quat_rotate(q_inv, p.axis_v[ii.ravel()]) * rate[:, None]
    shape = tau.shape + (3,)
    w_b = (quat_rotate(q_inv, np.broadcast_to(omega_ie_v, q.shape[:-1] + (3,))) + outer
           ).reshape(shape)
    f_b = quat_rotate(q_inv, np.broadcast_to(f_v, q.shape[:-1] + (3,))).reshape(shape)
    dth = T[:, None] * np.einsum("kqj,q->kj", w_b, w)
    dv = T[:, None] * np.einsum("kqj,q->kj", f_b, w)
    theta_a, _, _ = schedule.eval_pieces(idx, tau_a)
    theta_b, _, _ = schedule.eval_pieces(idx, tau_a + T)
    dth[:, 2] += p.inner_ratio[idx] * (theta_b - theta_a)     # e_z k dtheta, exact
    return dth, dv


class TwoAxisTruth(Truth):
    """:class:`rins_kinematics.truth.Truth` that also integrates simultaneous two-axis
    turns exactly (:func:`two_axis_increments` on those rows; every other row is
    Truth's own, bit for bit). A lever arm with two-axis turns is refused."""

    def __init__(self, schedule, site, lever_arm_m=(0.0, 0.0, 0.0)):
        super().__init__(schedule, site, lever_arm_m)
        self._two = np.asarray(schedule.pieces.inner_ratio) != 0.0
        if self._lever and np.any(self._two):
            raise ValueError("a lever arm with simultaneous two-axis turns is not modelled")
        self._w_v = earth_rate_vehicle(site)
        self._f_v = specific_force_vehicle(site)

    def _smooth(self, grid: NDArray) -> tuple[NDArray, NDArray]:
        dth, dv = super()._smooth(grid)
        _, idx, tau_a = self.schedule.locate(grid[:-1])
        rows = np.nonzero(self._two[idx])[0]
        if len(rows):
            T = np.diff(grid)[rows] / NS
            dth[rows], dv[rows] = two_axis_increments(self.schedule, idx[rows], tau_a[rows],
                                                      T, self._w_v, self._f_v)
        return dth, dv


def truth_for(schedule, site, lever_arm_m=(0.0, 0.0, 0.0)) -> Truth:
    """The exact truth of a schedule: :class:`Truth`, or :class:`TwoAxisTruth` when the
    schedule has simultaneous two-axis turns."""
    if np.any(np.asarray(schedule.pieces.inner_ratio) != 0.0):
        return TwoAxisTruth(schedule, site, lever_arm_m)
    return Truth(schedule, site, lever_arm_m)


__all__ = ["two_axis_increments", "TwoAxisTruth", "truth_for", "GL_NODES", "GL_PANEL_RAD"]
