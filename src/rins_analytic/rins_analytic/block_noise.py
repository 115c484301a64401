"""Coloured sensor noise carried in the IMU block frame, driven through C(t) (ROS-free).

A gyro or accelerometer Gauss-Markov bias and the gyro rate random walk live in the
sensor block: each axis is a scalar process of its sensor, and the navigation error
sees it only through the block attitude ``C(t) = rot_n_imu`` of the schedule. Under a
rotation sequence ``C`` turns the low-frequency power of these processes into the
modulation frequencies, where the Schuler loop barely responds, so propagating them as
if fixed in ENU (what the tracker did before issue 15) overstates their effect by
orders of magnitude under ``yuan16``.

Discretisation
--------------
The simulator (:mod:`rins_imu_sim.model`) draws each process per IMU sample of length
``dt`` in block axes and adds its trapezoid increment::

    b_k = phi b_{k-1} + q n_k,   e_k = (b_{k-1} + b_k) dt / 2,   n_k ~ N(0, I3)

(Gauss-Markov: ``phi = exp(-dt/tau)``, ``q = sigma sqrt(1 - phi^2)``, ``b_0 ~ N(0,
sigma^2 I)``; rate random walk: ``phi = 1``, ``q = K sqrt(dt)``, ``b_0 = 0``). The
linear model takes each grid step's ENU sum ``u = sum_k C_k e_k`` with ``C_k`` at the
sample's middle (:mod:`rins_analytic.inputs`). Over one grid step of ``m`` samples,
with ``D_i = sum_{k>=i} C_k phi^(k-i)`` (``D_{m+1} = 0``), exactly::

    u     = A b_0 + sum_i L_i n_i,   A = dt (1 + phi) / 2 D_1,   L_i = q dt / 2 (D_i + D_{i+1})
    b_m   = phi^m b_0 + sum_i c_i n_i,   c_i = q phi^(m-i)

so the augmented state ``(x, b)`` moves per grid step as
``z_{j+1} = Phi_j z_j + w_j`` with ``Phi_j = [[Phi, Gamma A_j / h], [0, phi^m I]]`` and
``cov(w_j)`` from ``W_uu = sum L_i L_i'``, ``W_ub = sum c_i L_i``, ``w_bb = sum c_i^2``
(:func:`step_terms`). Nothing is averaged: the block attitude enters sample by sample,
as in the simulation, and only the linear model's own approximation (the grid step's
input replaced by its mean, relative ``|F| h / 12 ~ 1e-4`` per step, not secular)
remains. The tables repeat with the schedule's cycle when it is a whole number of grid
steps (:func:`period_steps`), so one cycle is computed once.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from rins_common.jit import njit
from rins_common.rotation import quat_mul, quat_to_dcm
from rins_common.site import Site
from rins_common.timing import sample_times_ns
from rins_common.units import NS
from rins_imu_sim.config import GAUSS_MARKOV, NOISE_TERMS, RANDOM_WALK, ImuConfig

#: Columns of the model input ``u = (eps_n, nabla_n)`` that each sensor's errors enter.
INPUT_COLUMNS = {"gyro": slice(0, 3), "accel": slice(3, 6)}


class ColouredTerm(NamedTuple):
    """One coloured noise term of :data:`rins_imu_sim.config.NOISE_TERMS`, per sample."""

    label: str
    #: Columns of the model input it enters (gyro 0:3, accelerometer 3:6).
    cols: slice
    #: Per-sample transition ``exp(-dt/tau)`` (1 for a random walk).
    phi: float
    #: Per-sample driving standard deviation [rad/s or m/s^2].
    q: float
    #: Initial variance per axis (stationary Gauss-Markov; 0 for a random walk).
    var0: float


def coloured_terms(imu: ImuConfig) -> list[ColouredTerm]:
    """The Gauss-Markov and random-walk terms of ``imu`` that are on, as the simulator
    draws them at ``dt = 1 / imu.rate_hz`` (:mod:`rins_imu_sim.model`)."""
    dt = 1.0 / float(imu.rate_hz)
    out = []
    for term in NOISE_TERMS:
        size = term.si(imu)
        if size <= 0.0:
            continue
        cols = INPUT_COLUMNS[term.sensor]
        if term.process == GAUSS_MARKOV:
            tau = term.tau_s(imu)
            out.append(ColouredTerm(term.label, cols, math.exp(-dt / tau),
                                    size * math.sqrt(-math.expm1(-2.0 * dt / tau)), size * size))
        elif term.process == RANDOM_WALK:
            out.append(ColouredTerm(term.label, cols, 1.0, size * math.sqrt(dt), 0.0))
    return out


def block_attitudes(schedule, site: Site, rate_hz: float, k0: int, k1: int,
                    vehicle=None) -> NDArray:
    """``C = rot_n_imu`` at the middles of samples ``k0+1 .. k1``, (k1 - k0, 3, 3).

    The same mid-sample attitude :class:`rins_analytic.inputs.TruthSamples` rotates the
    deterministic errors with: ``rot_n_vehicle rot_vehicle_imu(t)``, the vehicle's attitude
    that of the site (static) or of ``vehicle`` (a moving
    :class:`rins_kinematics.vehicle.Vehicle`) at the same instant.
    """
    t = sample_times_ns(rate_hz, k0, k1 + 1)
    tm = t[:-1] + (t[1:] - t[:-1]) // 2
    q_vi = schedule.rot_vehicle_imu(tm)
    q_nv = np.broadcast_to(site.rot_n_vehicle, q_vi.shape) if vehicle is None else \
        vehicle.state(tm).rot_n_vehicle
    q = quat_mul(q_nv, q_vi)
    return quat_to_dcm(q)


def period_steps(schedule, rate_hz: float, m: int) -> int | None:
    """Grid steps of ``m`` samples after which the block attitudes repeat exactly
    (1 with the gimbal held), or None when the cycle is not a whole number of them."""
    if schedule.cycle_ns == 0:
        return 1
    ps = schedule.cycle_ns * rate_hz / NS
    if abs(ps - round(ps)) > 1e-9 or int(round(ps)) % m:
        return None
    n = int(round(ps))
    t = sample_times_ns(rate_hz, 0, 2 * n + 1)
    if not np.all(t[n:] - t[:n + 1] == schedule.cycle_ns):
        return None
    return n // m


@njit
def step_terms(C, phi, q, dt):
    """Per-grid-step terms of one coloured process (module doc).

    Parameters
    ----------
    C : (K, m, 3, 3) float
        Block attitudes ``rot_n_imu`` at the middles of the ``m`` samples of K steps.
    phi, q : float
        Per-sample transition and driving standard deviation.
    dt : float
        Sample length [s].

    Returns
    -------
    A : (K, 3, 3)
        ``u = A b_0 + ...``: the step's ENU increment per unit block-frame state [s].
    W_uu, W_ub : (K, 3, 3)
        Covariance of the noise part of ``u`` and its covariance with that of ``b_m``.
    w_bb : (K,)
        Variance per axis of the noise part of ``b_m``.
    """
    K, m = C.shape[0], C.shape[1]
    A = np.zeros((K, 3, 3))
    Wuu = np.zeros((K, 3, 3))
    Wub = np.zeros((K, 3, 3))
    wbb = np.zeros(K)
    hq = 0.5 * q * dt
    D = np.zeros((3, 3))
    Dn = np.zeros((3, 3))
    L = np.zeros((3, 3))
    for j in range(K):
        D[:, :] = 0.0
        Dn[:, :] = 0.0
        c = q
        for i in range(m - 1, -1, -1):
            for a in range(3):
                for b in range(3):
                    D[a, b] = C[j, i, a, b] + phi * Dn[a, b]
                    L[a, b] = hq * (D[a, b] + Dn[a, b])
            for a in range(3):
                for b in range(3):
                    s = 0.0
                    for e in range(3):
                        s += L[a, e] * L[b, e]
                    Wuu[j, a, b] += s
                    Wub[j, a, b] += c * L[a, b]
            wbb[j] += c * c
            c *= phi
            Dn[:, :] = D
        for a in range(3):
            for b in range(3):
                A[j, a, b] = 0.5 * dt * (1.0 + phi) * D[a, b]
    return A, Wuu, Wub, wbb


def augmented_steps(terms: list[ColouredTerm], C: NDArray, dt: float, phi_x: NDArray,
                    gamma: NDArray, h: float, qd_x: NDArray) -> tuple[NDArray, NDArray]:
    """Transition and noise covariance of the augmented state over K grid steps.

    Parameters
    ----------
    terms : list of ColouredTerm
    C : (K, m, 3, 3)
        Mid-sample block attitudes of each step.
    dt : float
        Sample length [s].
    phi_x, gamma : (na, na), (na, 6)
        The error model's transition and mean-input matrix over a step of ``h`` s (or
        one per step, (K, na, na) and (K, na, 6): the moving vehicle).
    qd_x : (na, na) or (K, na, na)
        Discrete covariance of the white noise terms over the step.

    Returns
    -------
    Phi, Qd : (K, n, n)
        With ``n = na + 3 len(terms)``, states ``(x, b_1, b_2, ...)``, ``b`` in block axes.
    """
    na = phi_x.shape[-1]
    K = C.shape[0]
    n = na + 3 * len(terms)
    Phi = np.zeros((K, n, n))
    Qd = np.zeros((K, n, n))
    Phi[:, :na, :na] = phi_x
    Qd[:, :na, :na] = qd_x
    eye = np.eye(3)
    for i, term in enumerate(terms):
        r = slice(na + 3 * i, na + 3 * i + 3)
        A, Wuu, Wub, wbb = step_terms(C, term.phi, term.q, dt)
        g = gamma[..., term.cols] / h                                 # ([K,] na, 3)
        Phi[:, :na, r] = np.matmul(g, A)
        Phi[:, r, r] = term.phi ** C.shape[1] * eye
        Qd[:, :na, :na] += np.matmul(np.matmul(g, Wuu), np.swapaxes(g, -1, -2))
        gW = np.matmul(g, Wub)
        Qd[:, :na, r] = gW
        Qd[:, r, :na] = np.swapaxes(gW, 1, 2)
        Qd[:, r, r] = wbb[:, None, None] * eye
    return Phi, Qd


@njit
def propagate(P, Phi, Qd, idx, record, na, out):
    """``P <- Phi[idx[k]] P Phi[idx[k]]' + Qd[idx[k]]`` for k = 0..len(idx)-1, in place.

    ``record[k]`` >= 0: the active-state block ``P[:na, :na]`` after step k is written to
    ``out[record[k]]``. ``P`` (n, n), ``Phi``/``Qd`` (T, n, n), ``out`` (R, na, na).
    """
    n = P.shape[0]
    T = np.empty((n, n))
    for k in range(idx.shape[0]):
        F = Phi[idx[k]]
        Q = Qd[idx[k]]
        T[:, :] = 0.0
        for a in range(n):                  # T = F P (F is sparse: skip its zeros)
            for e in range(n):
                f = F[a, e]
                if f != 0.0:
                    for b in range(n):
                        T[a, b] += f * P[e, b]
        for b in range(n):                  # P = T F' + Q, symmetric
            for a in range(b + 1):
                P[a, b] = Q[a, b]
            for e in range(n):
                f = F[b, e]
                if f != 0.0:
                    for a in range(b + 1):
                        P[a, b] += T[a, e] * f
            for a in range(b):
                P[b, a] = P[a, b]
        if record[k] >= 0:
            out[record[k]] = P[:na, :na]


__all__ = ["INPUT_COLUMNS", "ColouredTerm", "coloured_terms", "block_attitudes", "period_steps",
           "step_terms", "augmented_steps", "propagate"]
