"""The linear error model on a moving vehicle in the Earth frame: valid through the poles (ROS-free).

The ENU model (:func:`rins_analytic.dynamics.moving_error_dynamics`, the paper's eqs. (1)-(2)
on a moving truth) carries the position error as latitude and longitude errors and its
frame turns with the transport rate ``v_E tan L / N``: both are singular at a pole, which
``polar-transit`` crosses. Here the same first-order errors are carried in ECEF, where
nothing depends on the position but gravity::

    x = (phi_e, dv_e, dr_e)            C_hat_e_b = (I - [phi_e x]) C_e_b
    phi_e' = -w_ie x phi_e - eps_e
    dv_e'  = f_e x phi_e - 2 w_ie x dv_e + Gamma dr_e + nabla_e
    dr_e'  = dv_e

(``eps_e = C_e_b d_omega_b``, ``nabla_e = C_e_b d_f_b``: the sensor errors rotated with the
true attitude, :class:`rins_analytic.inputs.NavErrorInputs` with ``frame="ecef"``;
``w_ie`` is constant). ``Gamma`` is the gradient of the INS's gravity ``-gamma(L, h) u``
(normal gravity along the geodetic normal ``u``)::

    Gamma = -(dgamma/dh) u u' - (dgamma/dL / M) u n' - gamma K,   K = n n' / M + e e' / N

(``e, n``: the east and north unit vectors, ``M, N`` the radii plus height; ``K`` is the
normal's derivative along the surface, ``P / N + (1/M - 1/N) n n'`` with ``P`` the
horizontal projector, and both ``K`` and ``dgamma/dL ~ sin 2L`` are smooth at the pole,
so ``Gamma`` is). Discretised per grid step as :mod:`rins_analytic.moving`: ``f_e`` the
step-mean specific force (4-node Gauss-Legendre of the exact truth), ``Gamma`` at the
step's middle, ``Phi = exp(F h)`` and ``Psi`` by the same Taylor series.

The held vertical channel (``ins.vertical: hold``): the INS keeps its height and its up
velocity, so within a step the rows of ``u . dv`` and ``u . dr`` are removed from the
dynamics and the inputs (``F <- Q F``, ``G <- Q G``, ``Q = I - u u'`` on those rows, ``u``
at the step's middle; as the ENU model zeroes its ``dv_U, dh`` rows), and at each step's
end they are set to the held channel's error: ``u . dr = dh``, and, since the INS's up is
its own normal ``u_hat = u + K dr``, ``u . dv = dv_U - (K v) . dr`` (``dh = h_ref - h``,
``dv_U = -v_U`` with the height held to the site, both zero with an external reference,
whose residual the ENU model does not carry either). The error of starting each step
from the end values rather than the middle ones is one step of the heave's effect through
the Coriolis term, oscillating (the sea state), and below 1e-5 of the peak.

The output is the ENU model's state on the grid (:data:`rins_analytic.dynamics.STATE_NAMES`):
``phi_n = C_n_e phi_e + dtheta_n``, ``dv_n = C_n_e dv_e - dtheta_n x v_n``,
``dlat = dr_N / M``, ``dlon = dr_E / (N cos L)``, ``dh = dr_U`` with ``dtheta_n = (-dr_N /
M, dr_E / N, dr_E tan L / N)`` the computed navigation frame's tilt (the transport-rate
formula of the displacement, :func:`rins_common.earth.transport_rate_n`) (that is how the INS
reports attitude and velocity: in its own frame at its own position). Its latitude and
longitude forms and ``phi_U`` are singular at the pole itself (heading and longitude are
undefined there, for the INS too); the north, east and up errors are the displacement
``C_n_e dr_e``, which is not (:meth:`EcefErrorModel.contract_position` gives them in the
contract's convention).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rins_common import earth
from rins_common.conventions import VERTICAL_HOLD
from rins_common.rotation import skew

from .dynamics import DV, I_DH, I_DLAT, I_DLON, PHI, gravity_gradients_v
from .moving import recursion, step_length_s, step_matrices, step_mean_force

#: Slices of the ECEF state: attitude, velocity and position errors.
E_PHI, E_DV, E_DR = slice(0, 3), slice(3, 6), slice(6, 9)

_W_IE_E = np.array([0.0, 0.0, earth.OMEGA_IE])


def _frames(lat: NDArray, lon: NDArray, h: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """``C_e_n`` (K, 3, 3) and the curvature tensor ``K`` (K, 3, 3) [1/m], radii ``M, N``
    plus height (K,)."""
    c_en = earth.dcm_earth_n(lat, lon)
    rm_h, rn_h = earth.principal_radii(lat, h)
    east, north = c_en[..., 0], c_en[..., 1]
    K = (north[:, :, None] * north[:, None, :] / rm_h[:, None, None]
         + east[:, :, None] * east[:, None, :] / rn_h[:, None, None])
    return c_en, K, rm_h, rn_h


def gravity_gradient_e(lat_rad: ArrayLike, lon_rad: ArrayLike, height_m: ArrayLike) -> NDArray:
    """Gradient ``d g_e / d r_e`` (K, 3, 3) [1/s^2] of the INS's normal gravity vector
    ``-gamma(L, h) u`` in ECEF (module doc)."""
    lat = np.atleast_1d(np.asarray(lat_rad, dtype=float))
    lon = np.broadcast_to(np.asarray(lon_rad, dtype=float), lat.shape)
    h = np.broadcast_to(np.asarray(height_m, dtype=float), lat.shape)
    c_en, K, rm_h, _ = _frames(lat, lon, h)
    up, north = c_en[..., 2], c_en[..., 1]
    g = earth.normal_gravity(lat, h)
    dg_dh, dg_dlat = gravity_gradients_v(lat, h)
    return (-dg_dh[:, None, None] * up[:, :, None] * up[:, None, :]
            - (dg_dlat / rm_h)[:, None, None] * up[:, :, None] * north[:, None, :]
            - g[:, None, None] * K)


def ecef_error_dynamics(lat_rad: ArrayLike, lon_rad: ArrayLike, height_m: ArrayLike,
                        f_e: ArrayLike) -> NDArray:
    """State matrices ``F`` (K, 9, 9) of the ECEF error state (module doc) at K instants
    of the true position, with the true specific force ``f_e`` (K, 3) [m/s^2, ECEF]."""
    f = np.atleast_2d(np.asarray(f_e, dtype=float))
    F = np.zeros((len(f), 9, 9))
    W = skew(_W_IE_E)
    F[:, E_PHI, E_PHI] = -W
    F[:, E_DV, E_PHI] = skew(f)
    F[:, E_DV, E_DV] = -2.0 * W
    F[:, E_DV, E_DR] = gravity_gradient_e(lat_rad, lon_rad, height_m)
    F[:, E_DR, E_DV] = np.eye(3)
    return F


#: Input matrix of ``u = (eps_e [rad/s], nabla_e [m/s^2])``.
G_E = np.zeros((9, 6))
G_E[E_PHI, 0:3] = -np.eye(3)
G_E[E_DV, 3:6] = np.eye(3)


class EcefErrorModel:
    """The moving-base linear error model in ECEF, stepped chunk by chunk (module doc).

    The interface of :class:`rins_analytic.moving.MovingErrorModel` for
    :func:`rins_analytic.runner.run_linear_model`: inputs in ECEF (``frame="ecef"``),
    states returned in the ENU model's layout.

    Parameters
    ----------
    vehicle : rins_kinematics.vehicle.Vehicle
    vertical : {"hold", "free"}
    x0 : (9,) array_like, optional
        Initial error state in the ENU model's layout (:func:`rins_analytic.runner.initial_state`).
    held_to_site : bool
        As :class:`rins_analytic.moving.MovingErrorModel`: with ``vertical: hold``, True
        when the INS holds the site's height (the held error is the heave), False with
        an external height reference (taken as zero).
    """

    def __init__(self, vehicle, vertical: str = VERTICAL_HOLD, x0: ArrayLike | None = None,
                 held_to_site: bool = True):
        self.vehicle = vehicle
        self.site = vehicle.site
        self.vertical = vertical
        self.held = vertical == VERTICAL_HOLD
        self.held_to_site = bool(held_to_site)
        x_n = np.zeros(9) if x0 is None else np.asarray(x0, dtype=float)
        t0 = np.zeros(1, dtype=np.int64)
        self.x = self.from_enu(t0, x_n[None, :])[0]
        if self.held:
            R, c = self._held_reset(t0)
            self.x = R[0] @ self.x + c[0]

    # ---------------------------------------------------------------- conversions
    def _truth(self, t_ns: NDArray):
        s = self.vehicle.state(np.asarray(t_ns, dtype=np.int64))
        c_en, K, rm_h, rn_h = _frames(s.lat_rad, s.lon_rad, s.height_m)
        return s, c_en, K, rm_h, rn_h

    def from_enu(self, t_ns: NDArray, x_n: NDArray) -> NDArray:
        """ECEF states (K, 9) of ENU-layout states ``x_n`` (K, 9) at ``t_ns``."""
        s, c_en, _, rm_h, rn_h = self._truth(t_ns)
        dr_n = np.stack([x_n[:, I_DLON] * rn_h * np.cos(s.lat_rad), x_n[:, I_DLAT] * rm_h,
                         x_n[:, I_DH]], axis=-1)
        dth = earth.transport_rate_n(s.lat_rad, s.height_m, dr_n)   # dtheta_n (module doc)
        out = np.empty_like(x_n)
        out[:, E_PHI] = np.einsum("kij,kj->ki", c_en, x_n[:, PHI] - dth)
        out[:, E_DV] = np.einsum("kij,kj->ki", c_en,
                                 x_n[:, DV] + np.cross(dth, s.vel_n))
        out[:, E_DR] = np.einsum("kij,kj->ki", c_en, dr_n)
        return out

    def contract_position(self, t_ns: NDArray, x_e: NDArray
                          ) -> tuple[NDArray, NDArray, NDArray]:
        """North, east, up errors [m] (K,) in the contract's convention, as the INS's
        errors are computed (:func:`rins_common.earth.position_error_m`: latitude and
        longitude differences times the truth's radii): of the INS position
        ``r_e + dr_e``, converted exactly. Away from a pole this is the displacement
        ``C_n_e dr_e`` to second order in the error; within a few errors' distance of a
        pole the longitude difference is not small and the two part (docs/analytic.md).
        """
        s = self.vehicle.state(np.asarray(t_ns, dtype=np.int64))
        r = earth.position_ecef(s.lat_rad, s.lon_rad, s.height_m)
        lat, lon, h = earth.geodetic_from_ecef(r + x_e[:, E_DR])
        return earth.position_error_m(lat, lon, h, s.lat_rad, s.lon_rad, s.height_m)

    def to_enu(self, t_ns: NDArray, x_e: NDArray) -> NDArray:
        """ENU-layout states (K, 9) of ECEF states ``x_e`` (K, 9) (module doc; the latitude
        and longitude forms and ``phi_U`` are inf or nan exactly at a pole)."""
        s, c_en, _, rm_h, rn_h = self._truth(t_ns)
        dr_n = np.einsum("kji,kj->ki", c_en, x_e[:, E_DR])
        dth = earth.transport_rate_n(s.lat_rad, s.height_m, dr_n)   # dtheta_n (module doc)
        out = np.empty_like(x_e)
        out[:, PHI] = np.einsum("kji,kj->ki", c_en, x_e[:, E_PHI]) + dth
        out[:, DV] = np.einsum("kji,kj->ki", c_en, x_e[:, E_DV]) - np.cross(dth, s.vel_n)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[:, I_DLON] = dr_n[:, 0] / (rn_h * np.cos(s.lat_rad))
        out[:, I_DLAT] = dr_n[:, 1] / rm_h
        out[:, I_DH] = dr_n[:, 2]
        return out

    # ---------------------------------------------------------------- the held channel
    def _held_reset(self, t_ns: NDArray) -> tuple[NDArray, NDArray]:
        """``(R, c)``: ``x <- R x + c`` sets the held channel's errors at ``t_ns`` (K,)
        (module doc): R (K, 9, 9), c (K, 9)."""
        s, c_en, K, *_ = self._truth(t_ns)
        u = c_en[..., 2]
        uu = u[:, :, None] * u[:, None, :]
        v_e = np.einsum("kij,kj->ki", c_en, s.vel_n)
        R = np.broadcast_to(np.eye(9), (len(u), 9, 9)).copy()
        R[:, E_DV, E_DV] -= uu
        R[:, E_DR, E_DR] -= uu
        R[:, E_DV, E_DR] -= u[:, :, None] * np.einsum("kij,kj->ki", K, v_e)[:, None, :]
        c = np.zeros((len(u), 9))
        if self.held_to_site:
            c[:, E_DV] = -s.vel_n[:, 2:3] * u
            c[:, E_DR] = (self.site.height_m - s.height_m)[:, None] * u
        return R, c

    # ---------------------------------------------------------------- stepping
    def transitions(self, t_ns: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """``(Phi, Psi, G)`` of the steps ``[t_ns[k], t_ns[k+1]]``: (K, 9, 9), (K, 9, 9)
        and the (K, 9, 6) input matrices (projected with the height held)."""
        t = np.asarray(t_ns, dtype=np.int64)
        K = len(t) - 1
        s = self.vehicle.state(t[:-1] + (t[1:] - t[:-1]) // 2)
        F = ecef_error_dynamics(s.lat_rad, s.lon_rad, s.height_m,
                                step_mean_force(self.vehicle, t, "ecef"))
        G = np.broadcast_to(G_E, (K, 9, 6)).copy()
        if self.held:
            u = earth.dcm_earth_n(s.lat_rad, s.lon_rad)[..., 2]
            Q = np.broadcast_to(np.eye(9), (K, 9, 9)).copy()
            uu = u[:, :, None] * u[:, None, :]
            Q[:, E_DV, E_DV] -= uu
            Q[:, E_DR, E_DR] -= uu
            F = np.matmul(Q, F)
            G = np.matmul(Q, G)
        Phi, Psi = step_matrices(F, step_length_s(t))
        return Phi, Psi, G

    def step(self, incr: ArrayLike, t_ns: NDArray) -> NDArray:
        """Advance over the K steps ``[t_ns[k], t_ns[k+1]]`` with the summed inputs ``incr``
        (K, 6) (gyro angle [rad], accelerometer velocity [m/s], ECEF); returns the ECEF
        states (K, 9) at the ends of the steps."""
        incr = np.asarray(incr, dtype=float)
        t = np.asarray(t_ns, dtype=np.int64)
        if not len(incr):
            return np.zeros((0, 9))
        Phi, Psi, G = self.transitions(t)
        drive = np.einsum("kij,kj->ki", G, incr) / step_length_s(t)
        b = np.einsum("kij,kj->ki", Psi, drive)
        if self.held:
            R, c = self._held_reset(t[1:])
            Phi = np.matmul(R, Phi)
            b = np.einsum("kij,kj->ki", R, b) + c
        out = recursion(Phi, b[:, :, None], self.x[:, None])[:, :, 0]
        self.x = out[-1].copy()
        return out


__all__ = ["E_PHI", "E_DV", "E_DR", "G_E", "gravity_gradient_e", "ecef_error_dynamics",
           "EcefErrorModel"]
