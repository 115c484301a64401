"""The gravity field's input to the linear error model (ROS-free).

The truth carries the actual gravity, normal gravity plus the disturbance ``dg_n``
(:mod:`rins_common.gravity_field`, ``site.gravity.*``); the INS computes with normal
gravity. Its velocity equation therefore integrates ``f_true + g_normal = -dg_n`` where
the truth integrates zero: to the error model the disturbance is a specific-force error
of ``-dg_n = (gamma eta, gamma xi, dg)``, fixed in the navigation frame (ENU), whatever
the gimbal does (docs/gravity.md). This module forms its summed increments on the model's
grid, in the layout of :meth:`rins_analytic.inputs.NavErrorInputs.steps` (K, 6): zero
angle part, velocity part ``-dg_n h``.

On a moving vehicle the field is taken at the true position at each step's middle (the
midpoint rule on the step; the field's shortest wavelength, 10 km by default, is crossed
in about 20 min at 15 kn, so over a 1 s step the rule is exact to 1e-7 of the input).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rins_common import earth
from rins_common.gravity_field import GravityField
from rins_common.site import Site
from rins_common.timing import stamps_of


class GravityInput:
    """Summed specific-force error increments of the gravity disturbance per grid step.

    Parameters
    ----------
    site : Site
        The site (its ``gravity`` keys; the moored vehicle's position).
    rate_hz : float
        IMU rate [Hz] (the grid's stamps are those of every ``m``-th sample).
    m : int
        IMU samples per grid step.
    vehicle : rins_kinematics.vehicle.Vehicle, optional
        A moving vehicle: the field along its track.
    frame : {"enu", "ecef"}
        The increments' frame (``ecef`` with a vehicle: ``C_e_n dg_n`` at the step's middle,
        :mod:`rins_analytic.ecef`).
    """

    def __init__(self, site: Site, rate_hz: float, m: int, vehicle=None, frame: str = "enu"):
        if frame not in ("enu", "ecef") or (frame == "ecef" and vehicle is None):
            raise ValueError(f"frame must be 'enu', or 'ecef' with a vehicle, got {frame!r}")
        self.frame = frame
        self.field = GravityField(site.gravity)
        self.site = site
        self.rate_hz = float(rate_hz)
        self.m = int(m)
        self.vehicle = vehicle
        self._static = None
        if not self.field.normal and vehicle is None:
            self._static = -self.field.disturbance_n(site.lat_rad, site.lon_rad,
                                                     site.height_m)[0]

    @property
    def active(self) -> bool:
        """False with normal gravity (the input is zero)."""
        return not self.field.normal

    def _force_n(self, k0: NDArray, k1: NDArray) -> NDArray:
        """``-dg_n`` (K, 3) [m/s^2] over the sample ranges ``[k0, k1)`` (their middles)."""
        if self._static is not None:
            return np.broadcast_to(self._static, (len(k0), 3))
        t0, t1 = stamps_of(self.rate_hz, k0), stamps_of(self.rate_hz, k1)
        st = self.vehicle.state((t0 + t1) // 2)
        force_n = -self.field.disturbance_n(st.lat_rad, st.lon_rad, st.height_m)
        if self.frame == "enu":
            return force_n
        return np.einsum("kij,kj->ki", earth.dcm_earth_n(st.lat_rad, st.lon_rad), force_n)

    def _increments(self, k0: NDArray, k1: NDArray) -> NDArray:
        out = np.zeros((len(k0), 6))
        if self.active and len(k0):
            h = (stamps_of(self.rate_hz, k1) - stamps_of(self.rate_hz, k0)) / 1e9
            out[:, 3:] = self._force_n(k0, k1) * h[:, None]
        return out

    def steps(self, j0: int, j1: int) -> NDArray:
        """Increments (K, 6) of grid steps ``j0 .. j1 - 1`` (zero angle part)."""
        j = np.arange(j0, j1, dtype=np.int64)
        return self._increments(j * self.m, (j + 1) * self.m)

    def partial(self, j: int, r: int) -> NDArray:
        """Increments (1, 6) of the first ``r`` samples of step ``j``."""
        k0 = np.array([j * self.m], dtype=np.int64)
        return self._increments(k0, k0 + r)


__all__ = ["GravityInput"]
