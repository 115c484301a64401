"""The linear error model on a moving vehicle: time-varying dynamics per grid step (ROS-free).

On the static test stand the error dynamics are constant (:mod:`rins_analytic.dynamics`,
one ``Phi`` for the whole run, propagated mode by mode). On a ship (``vehicle.motion``
moored or transit, :mod:`rins_kinematics.vehicle`) they depend on the truth: the
velocity (Coriolis and transport-rate terms), the latitude and height along the track and
the specific force in the navigation frame, which the sea state makes oscillate
(:func:`rins_analytic.dynamics.moving_error_dynamics`). Here the model is
``x' = F(t) x + G u``, discretised per grid step ``k`` of ``h`` seconds with ``F_k``:

* the latitude, height and velocity of the vehicle at the step's middle;
* the specific force ``f_n = C_n_v f_v`` averaged over the step (4-node Gauss-Legendre
  of the vehicle's exact state: the sea-state periods are 3.7 s and up, so the
  quadrature error is below 1e-5 of the oscillating part; the velocity-error term it
  multiplies, ``f_n x phi``, changes at the Schuler rate only);

and ``Phi_k = exp(F_k h)``, ``Psi_k = int_0^h exp(F_k s) ds`` by their Taylor series
(:func:`step_matrices`: ``|F h|`` is the Schuler angle of a step, 1.2e-3 rad once the
states are scaled, so 12 terms are exact to rounding; a test holds it to
``scipy.linalg.expm``). ``x_{k+1} = Phi_k x_k + Psi_k (G u_k / h + w_k)``, where ``w_k``
is the held vertical channel's own error entering the other rows: with ``ins.vertical:
hold`` the INS keeps ``h = site.height_m`` and ``v_U = 0``, so on a heaving ship
``dh = h_ref - h(t)`` and ``dv_U = -v_U(t)`` exactly (known, not states), and
``w_k = F_k[:, held] (dv_U, dh)``. Freezing ``F`` within a step errs by the commutator
``[F_k, F(t)] h^2 / 12``: ``F`` changes with the sea state only in ``f_n`` (heave
acceleration, 0.5 m/s^2), which multiplies the slow attitude error: relative
``h^2 |f'| w_s / (12 g)`` < 1e-5, not secular.

The static vehicle never comes here: :class:`rins_analytic.dynamics.LinearErrorModel`
stays exactly today's model (the paper's figures are bit-identical).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common import earth
from rins_common.conventions import VERTICAL_HOLD
from rins_common.jit import njit
from rins_common.rotation import quat_rotate
from rins_common.site import Site
from rins_common.units import NS

from .dynamics import HELD_STATES, I_DH, I_DLAT, I_DLON, I_DVU, active_states, error_dynamics, moving_error_dynamics

#: Taylor terms of ``exp(F h)`` per step (module doc).
TAYLOR_TERMS: int = 12
#: Gauss-Legendre nodes per grid step for the mean specific force.
FORCE_NODES: int = 4

_GL_X, _GL_W = np.polynomial.legendre.leggauss(FORCE_NODES)


@dataclass(frozen=True)
class BaseSteps:
    """The vehicle's truth per grid step, what the moving-base dynamics need.

    Attributes
    ----------
    lat_rad, height_m : (K,)
        At the step's middle [rad, m].
    vel_n : (K, 3)
        ENU velocity at the step's middle [m/s].
    f_n : (K, 3)
        Step-mean ENU specific force [m/s^2].
    held : (K, 2)
        The held vertical channel's error ``(dv_U, dh)`` at the step's middle (zero with
        ``vertical: free``).
    """

    lat_rad: NDArray
    height_m: NDArray
    vel_n: NDArray
    f_n: NDArray
    held: NDArray


def vehicle_base_steps(vehicle, t_ns: NDArray, vertical: str, height_ref_m: float
                       ) -> BaseSteps:
    """:class:`BaseSteps` of the grid steps ``[t_ns[k], t_ns[k+1]]`` (K+1 boundaries)."""
    t = np.asarray(t_ns, dtype=np.int64)
    mid = t[:-1] + (t[1:] - t[:-1]) // 2
    s = vehicle.state(mid)
    f_mean = step_mean_force(vehicle, t)
    held = np.zeros((len(mid), 2))
    if vertical == VERTICAL_HOLD:
        held[:, 0] = -s.vel_n[:, 2]
        held[:, 1] = height_ref_m - s.height_m
    return BaseSteps(s.lat_rad, s.height_m, s.vel_n, f_mean, held)


def step_mean_force(vehicle, t_ns: NDArray, frame: str = "enu") -> NDArray:
    """Mean specific force (K, 3) [m/s^2] over the steps ``[t_ns[k], t_ns[k+1]]`` (K+1
    boundaries), :data:`FORCE_NODES`-node Gauss-Legendre of the vehicle's exact state: in
    ENU at the position (``frame="enu"``) or ECEF (``"ecef"``, :mod:`rins_analytic.ecef`)."""
    t = np.asarray(t_ns, dtype=np.int64)
    T = np.diff(t) / NS
    nodes = t[:-1, None] / NS + T[:, None] * (0.5 * (_GL_X[None, :] + 1.0))
    sn = vehicle.state(np.round(nodes.ravel() * NS).astype(np.int64))
    f = quat_rotate(sn.rot_n_vehicle, sn.f_v)
    if frame == "ecef":
        f = np.einsum("kij,kj->ki", earth.dcm_earth_n(sn.lat_rad, sn.lon_rad), f)
    return 0.5 * np.einsum("kqj,q->kj", f.reshape(len(T), FORCE_NODES, 3), _GL_W)


def step_matrices(Fa: NDArray, h: float) -> tuple[NDArray, NDArray]:
    """``Phi = exp(F h)`` and ``Psi = int_0^h exp(F s) ds`` for a stack ``Fa`` (K, n, n).

    Horner form of the Taylor series, :data:`TAYLOR_TERMS` terms (module doc).
    """
    A = Fa * h
    n = A.shape[-1]
    eye = np.eye(n)
    S = np.broadcast_to(eye, A.shape).copy()          # sum A^k / (k+1)!
    for k in range(TAYLOR_TERMS, 0, -1):
        S = eye + np.matmul(A, S) / (k + 1)
    return eye + np.matmul(A, S), S * h


def noise_steps(Fa: NDArray, Qc: NDArray, h: float) -> NDArray:
    """``Qd = int_0^h exp(F s) Qc exp(F' s) ds`` for a stack ``Fa`` (K, n, n) (white noise
    of spectral density ``Qc`` (n, n) over a step of ``h`` s): the series
    ``sum_j M_j h^(j+1) / (j+1)!``, ``M_0 = Qc``, ``M_(j+1) = F M_j + M_j F'`` (the
    derivatives of the integrand at 0), :data:`TAYLOR_TERMS` terms (as
    :func:`step_matrices`; a test holds it to Van Loan's)."""
    M = np.broadcast_to(Qc, Fa.shape).copy()
    out = M * h
    c = h
    for j in range(1, TAYLOR_TERMS + 1):
        FM = np.matmul(Fa, M)
        M = FM + np.swapaxes(FM, -1, -2)
        c = c * h / (j + 1)
        out = out + M * c
    return 0.5 * (out + np.swapaxes(out, -1, -2))


def step_length_s(t_ns: NDArray) -> float:
    """The common length [s] of the steps ``[t_ns[k], t_ns[k+1]]`` (grid stamps are whole
    samples, rounded to the nanosecond: equal to within a few ns, 1e-9 relative)."""
    t = np.asarray(t_ns, dtype=np.int64)
    d = np.diff(t)
    if len(d) == 0 or d.max() - d.min() > 8:
        raise ValueError("grid steps must have one length (to the ns of stamp rounding)")
    return float(t[-1] - t[0]) / len(d) / NS


@njit
def _recursion(Phi, b, x0, out):
    """``x_{k+1} = Phi[k] x_k + b[k]`` for columns: ``x0`` (n, C), ``b`` (K, n, C); writes
    the states after each step to ``out`` (K, n, C)."""
    n, C = x0.shape
    x = x0.copy()
    y = np.empty((n, C))
    for k in range(Phi.shape[0]):
        for i in range(n):
            for c in range(C):
                s = b[k, i, c]
                for j in range(n):
                    s += Phi[k, i, j] * x[j, c]
                y[i, c] = s
        x[:, :] = y
        out[k] = x


def recursion(Phi: NDArray, b: NDArray, x0: NDArray) -> NDArray:
    """States after each step of ``x <- Phi[k] x + b[k]`` (K, n, C) from ``x0`` (n, C)."""
    out = np.empty(b.shape)
    if len(b):
        _recursion(np.ascontiguousarray(Phi), np.ascontiguousarray(b),
                   np.ascontiguousarray(x0, dtype=float), out)
    return out


class MovingErrorModel:
    """The linear error model on a moving vehicle, stepped chunk by chunk (module doc).

    Parameters
    ----------
    vehicle : rins_kinematics.vehicle.Vehicle
        The trajectory (its ``site`` is the start).
    rate_hz : float
        IMU rate [Hz] (the grid is whole samples).
    samples_per_step : int
    vertical : {"hold", "free"}
    x0 : (9,) array_like, optional
        Initial error state.
    held_to_site : bool
        With ``vertical: hold``: True when the INS holds ``h = site.height_m`` and
        ``v_U = 0`` (``ins.height_reference: site``), so the held channel's error is the
        heave (``w_k``, module doc); False when it follows an external height reference
        (``ins.height_reference: external``): its residual (the reference's noise through
        its damping loop) is not modelled and the held channel's error is taken as zero.

    Attributes
    ----------
    G : (9, 6) ndarray
        Input matrix (as :func:`rins_analytic.dynamics.error_dynamics`).
    active : (n,) ndarray
    x : (9,) ndarray
        State after the last step (the held entries: their forced values).
    """

    def __init__(self, vehicle, rate_hz: float, samples_per_step: int,
                 vertical: str = VERTICAL_HOLD, x0: ArrayLike | None = None,
                 held_to_site: bool = True):
        self.vehicle = vehicle
        self.site: Site = vehicle.site
        self.rate_hz = float(rate_hz)
        self.m = int(samples_per_step)
        self.vertical = vertical
        self.G = error_dynamics(self.site.lat_rad, self.site.height_m, vertical)[1]
        self.active = active_states(vertical)
        self._held = np.array(HELD_STATES) if vertical == VERTICAL_HOLD and held_to_site \
            else np.zeros(0, int)
        self.x = np.zeros(9) if x0 is None else np.array(x0, dtype=float)
        if vertical == VERTICAL_HOLD:
            self.x[list(HELD_STATES)] = 0.0

    @property
    def forced_vertical(self) -> bool:
        """True when the held vertical channel's error is the heave (``held_to_site``)."""
        return bool(len(self._held))

    def transitions(self, t_ns: NDArray) -> tuple[NDArray, NDArray, NDArray, BaseSteps]:
        """``(Phi, Psi, F_held, base)`` of the steps ``[t_ns[k], t_ns[k+1]]``.

        ``Phi``, ``Psi`` (K, n, n) on the active states; ``F_held`` (K, n, 2) the active
        rows of the held columns (``w_k = F_held held_k``); ``base`` the truth per step.
        """
        base = vehicle_base_steps(self.vehicle, t_ns, self.vertical, self.site.height_m)
        F = moving_error_dynamics(base.lat_rad, base.height_m, base.vel_n, base.f_n,
                                  self.vertical)
        a = self.active
        h = step_length_s(t_ns)
        Phi, Psi = step_matrices(F[:, a[:, None], a[None, :]], h)
        F_held = F[:, a[:, None], list(HELD_STATES)] if len(self._held) else \
            np.zeros((len(F), len(a), 2))
        return Phi, Psi, F_held, base

    def discrete(self, t_ns: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """``(Phi, Gamma, Fa)`` of the steps ``[t_ns[k], t_ns[k+1]]`` on the active states:
        the transition (K, n, n), the mean-input matrix ``Psi G`` (K, n, 6) and ``F``
        itself (K, n, n) (the covariance tracker's per-step model)."""
        base = vehicle_base_steps(self.vehicle, t_ns, self.vertical, self.site.height_m)
        F = moving_error_dynamics(base.lat_rad, base.height_m, base.vel_n, base.f_n,
                                  self.vertical)
        a = self.active
        Fa = F[:, a[:, None], a[None, :]]
        Phi, Psi = step_matrices(Fa, step_length_s(t_ns))
        return Phi, np.matmul(Psi, self.G[a]), Fa

    def step(self, incr: ArrayLike, t_ns: NDArray) -> NDArray:
        """Advance over the K steps ``[t_ns[k], t_ns[k+1]]`` with the summed inputs
        ``incr`` (K, 6) (gyro angle [rad], accelerometer velocity [m/s], ENU); returns
        the states (K, 9) at the ends of the steps."""
        incr = np.asarray(incr, dtype=float)
        t = np.asarray(t_ns, dtype=np.int64)
        out = np.zeros((len(incr), 9))
        if not len(incr):
            return out
        h = step_length_s(t)
        Phi, Psi, F_held, base = self.transitions(t)
        a = self.active
        drive = incr @ self.G[a].T / h                              # (K, n)
        if len(self._held):
            # the held channel's error at the step's middle drives the other rows
            drive = drive + np.einsum("kij,kj->ki", F_held, base.held)
        b = np.einsum("kij,kj->ki", Psi, drive)[:, :, None]
        out[:, a] = recursion(Phi, b, self.x[a][:, None])[:, :, 0]
        if len(self._held):
            end = self.vehicle.state(t[1:])
            out[:, I_DVU] = -end.vel_n[:, 2]
            out[:, I_DH] = self.site.height_m - end.height_m
        self.x = out[-1].copy()
        return out


def position_errors_along(vehicle, t_ns: NDArray, states: NDArray
                          ) -> tuple[NDArray, NDArray, NDArray]:
    """North, east, up errors [m] of ``states`` (K, 9) at ``t_ns`` (K,) with the radii of
    the vehicle's true position (the contract's convention, as the INS's errors)."""
    s = vehicle.state(np.asarray(t_ns, dtype=np.int64))
    rm_h, rn_h = earth.principal_radii(s.lat_rad, s.height_m)
    return (states[:, I_DLAT] * rm_h, states[:, I_DLON] * rn_h * np.cos(s.lat_rad),
            states[:, I_DH])


__all__ = ["BaseSteps", "vehicle_base_steps", "step_mean_force", "step_length_s", "step_matrices", "noise_steps",
           "recursion", "MovingErrorModel", "position_errors_along", "TAYLOR_TERMS",
           "FORCE_NODES"]
