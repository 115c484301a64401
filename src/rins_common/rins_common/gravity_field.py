"""The Earth's actual gravity field against the normal field the INS uses (ROS-free).

A real INS computes gravity from the normal (ellipsoidal) formula
(:func:`rins_common.earth.normal_gravity`). The Earth's actual gravity differs from it by
the *gravity disturbance*: the plumb line is tilted against the ellipsoid normal by the
deflection of the vertical (xi north-south, eta east-west), and its magnitude differs by
the gravity anomaly. The simulator's truth carries the actual field; the INS does not
know it. The error enters like an accelerometer bias fixed in the navigation frame, so
the rotation does not modulate it away. It is a classic long-endurance limit of a RINS
(docs/gravity.md).

Keys (``site.gravity.*``, :data:`SECTION`)
-----------------------------------------
``deflection_xi_arcsec``, ``deflection_eta_arcsec``, ``anomaly_mgal``: a constant
disturbance, the values at a surveyed site. ``random_anomaly_mgal`` > 0 adds a seeded,
spatially varying field, for a transit (below).

Conventions
-----------
``xi`` is positive when the astronomic zenith lies north of the ellipsoid normal, and
``eta`` when it lies east of it. The disturbance vector (actual minus normal gravity,
ENU, m/s^2) is then::

    dg_n = (-gamma eta, -gamma xi, -dg)

with ``gamma`` the normal gravity and ``dg`` the anomaly (a larger pull points further
down). The simulated specific force at rest is ``f = -(g_normal + dg_n)``.

Random field
------------
The field is the gradient of a disturbing potential ``T``, realised as a sum of ``K``
plane waves in ECEF::

    T(p) = sum_k a cos(k_k . p + phi_k)

The wave vectors ``k_k`` have isotropic directions and lengths ``2 pi / lambda``, with
``lambda`` log-uniform in ``[random_wavelength_min_km, random_wavelength_max_km]``. The
phases ``phi_k`` are uniform. Everything is drawn from ``random_seed``, so the field is
a fixed, smooth function of position that does not depend on time or on where a run
ran. The deflections are the horizontal gradient, ``(eta, xi) = -(dT/dE, dT/dN) /
gamma``. The anomaly is the upward-decay relation of each wave, ``dg = sum_k a |k_k|
cos(...)``. Both come from one ``T``, so deflection and anomaly are mutually consistent,
as they are on the real Earth. Each wave has the same ``a |k_k|``, chosen so that the
anomaly's RMS is ``random_anomaly_mgal``. The isotropic directions then give
``sigma_xi = sigma_eta = sigma_dg / (gamma sqrt(3))``: about 3.6 arcsec for 30 mGal,
typical of the open ocean (Jekeli, "Inertial Navigation Systems with Geodetic
Applications", ch. 6). Any finite ``K`` gives a Gaussian field only approximately;
``K = 64`` is the default.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import earth
from .config import Key, Section
from .units import ARCSEC

#: 1 mGal in m/s^2.
MGAL: float = 1e-5

SECTION = Section("gravity", (
    Key("deflection_xi_arcsec", 0.0, "deflection of the vertical, north-south component (the "
        "astronomic zenith north of the ellipsoid normal) [arcsec]", lo=-300.0, hi=300.0),
    Key("deflection_eta_arcsec", 0.0, "deflection of the vertical, east-west component (the "
        "astronomic zenith east of the ellipsoid normal) [arcsec]", lo=-300.0, hi=300.0),
    Key("anomaly_mgal", 0.0, "gravity anomaly: actual minus normal gravity magnitude [mGal]",
        lo=-1000.0, hi=1000.0),
    Key("random_anomaly_mgal", 0.0, "RMS anomaly of the seeded random field added along the "
        "track (0 = none) [mGal]; its deflections have RMS sigma / (gamma sqrt 3)",
        lo=0.0, hi=1000.0),
    Key("random_wavelength_min_km", 10.0, "shortest wavelength of the random field [km]",
        lo=0.1, hi=1e4),
    Key("random_wavelength_max_km", 500.0, "longest wavelength of the random field [km]",
        lo=0.1, hi=1e5),
    Key("random_waves", 64, "number of plane waves of the random field", kind="int", lo=1,
        hi=4096),
    Key("random_seed", 0, "seed of the random field", kind="int", lo=0, hi=2**31 - 1),
), doc="The actual gravity field in the truth (the INS uses normal gravity): deflection of "
       "the vertical, anomaly, and a seeded random field; docs/gravity.md.")


@dataclass(frozen=True)
class GravityConfig:
    """Validated ``site.gravity.*`` keys (see :data:`SECTION` for units)."""

    deflection_xi_arcsec: float = 0.0
    deflection_eta_arcsec: float = 0.0
    anomaly_mgal: float = 0.0
    random_anomaly_mgal: float = 0.0
    random_wavelength_min_km: float = 10.0
    random_wavelength_max_km: float = 500.0
    random_waves: int = 64
    random_seed: int = 0

    @property
    def normal(self) -> bool:
        """True when the actual field is the normal one (all terms zero)."""
        return not (self.deflection_xi_arcsec or self.deflection_eta_arcsec
                    or self.anomaly_mgal or self.random_anomaly_mgal)

    def check(self, prefix: str = "site.gravity") -> GravityConfig:
        """Cross-key checks; return self."""
        from .errors import UserError  # a leaf module: no import cycle
        if self.random_wavelength_min_km > self.random_wavelength_max_km:
            raise UserError(
                f"{prefix}.random_wavelength_min_km: {self.random_wavelength_min_km!r} is not "
                f"allowed; expected at most {prefix}.random_wavelength_max_km "
                f"({self.random_wavelength_max_km!r})")
        return self

    @classmethod
    def from_values(cls, values: Mapping[str, Any], prefix: str = "site.gravity"
                    ) -> GravityConfig:
        """From the parsed ``site.gravity`` mapping."""
        return cls(**values).check(prefix)


class GravityField:
    """The gravity disturbance of a :class:`GravityConfig` at any position.

    Parameters
    ----------
    config : GravityConfig
        The keys.
    """

    def __init__(self, config: GravityConfig):
        self.config = config
        self.xi_rad = config.deflection_xi_arcsec * ARCSEC
        self.eta_rad = config.deflection_eta_arcsec * ARCSEC
        self.anomaly_m_s2 = config.anomaly_mgal * MGAL
        self.k_e, self.phase, self.a_k = _waves(config)

    @property
    def normal(self) -> bool:
        """True when there is no disturbance at all."""
        return self.config.normal

    def potential(self, lat_rad: ArrayLike, lon_rad: ArrayLike, height_m: ArrayLike = 0.0
                  ) -> NDArray:
        """Disturbing potential ``T`` of the random field [m^2/s^2], (N,) (0 without one)."""
        p = earth.position_ecef(*np.broadcast_arrays(
            *(np.atleast_1d(np.asarray(v, dtype=float)) for v in (lat_rad, lon_rad, height_m))))
        return np.cos(p @ self.k_e.T + self.phase) @ self.a_k

    def deflection_anomaly(self, lat_rad: ArrayLike, lon_rad: ArrayLike,
                           height_m: ArrayLike = 0.0) -> tuple[NDArray, NDArray, NDArray]:
        """Deflections ``xi``, ``eta`` [rad] and anomaly [m/s^2] at positions, each (N,)."""
        lat, lon, h = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, dtype=float))
                                            for v in (lat_rad, lon_rad, height_m)))
        xi = np.full(lat.shape, self.xi_rad)
        eta = np.full(lat.shape, self.eta_rad)
        dg = np.full(lat.shape, self.anomaly_m_s2)
        if self.a_k.size:
            p = earth.position_ecef(lat, lon, h)                      # (N, 3)
            arg = p @ self.k_e.T + self.phase                         # (N, K)
            grad = -(np.sin(arg) * self.a_k) @ self.k_e               # dT/dp, (N, 3)
            c_en = earth.dcm_earth_n(lat, lon)                        # (N, 3, 3) ENU -> ECEF
            grad_n = np.einsum("nij,ni->nj", c_en, grad)              # dT/d(E, N, U)
            gamma = earth.normal_gravity(lat, h)
            eta = eta - grad_n[:, 0] / gamma
            xi = xi - grad_n[:, 1] / gamma
            dg = dg + np.cos(arg) @ (self.a_k * np.linalg.norm(self.k_e, axis=1))
        return xi, eta, dg

    def disturbance_n(self, lat_rad: ArrayLike, lon_rad: ArrayLike,
                      height_m: ArrayLike = 0.0) -> NDArray:
        """Actual minus normal gravity, ENU [m/s^2], (N, 3): ``(-gamma eta, -gamma xi, -dg)``."""
        lat, lon, h = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, dtype=float))
                                            for v in (lat_rad, lon_rad, height_m)))
        xi, eta, dg = self.deflection_anomaly(lat, lon, h)
        gamma = earth.normal_gravity(lat, h)
        return np.stack([-gamma * eta, -gamma * xi, -dg], axis=-1)


def _waves(config: GravityConfig) -> tuple[NDArray, NDArray, NDArray]:
    """Wave vectors (K, 3) [rad/m], phases (K,) [rad], potential amplitudes (K,) [m^2/s^2]."""
    if not config.random_anomaly_mgal:
        return np.zeros((0, 3)), np.zeros(0), np.zeros(0)
    rng = np.random.default_rng(np.random.SeedSequence([config.random_seed, 0x67726176]))
    n = config.random_waves
    v = rng.standard_normal((n, 3))
    direction = v / np.linalg.norm(v, axis=1, keepdims=True)
    lo, hi = (math.log(config.random_wavelength_min_km * 1e3),
              math.log(config.random_wavelength_max_km * 1e3))
    wavelength_m = np.exp(rng.uniform(lo, hi, n))
    k = 2.0 * math.pi / wavelength_m
    phase = rng.uniform(0.0, 2.0 * math.pi, n)
    # each wave's anomaly amplitude a |k| = sigma sqrt(2 / K): the RMS over phases is sigma
    a_k = config.random_anomaly_mgal * MGAL * math.sqrt(2.0 / n) / k
    return direction * k[:, None], phase, a_k


__all__ = ["MGAL", "SECTION", "GravityConfig", "GravityField"]
