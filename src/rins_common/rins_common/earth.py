"""WGS-84 Earth model: the one home of radii, normal gravity and Earth rate.

Frames: the navigation frame n is local-level East-North-Up (REP-103) at the
current position. Angles in radians, lengths in metres, SI throughout.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: WGS-84 semi-major axis [m].
A: float = 6378137.0
#: WGS-84 flattening.
F: float = 1.0 / 298.257223563
#: First eccentricity squared.
E2: float = F * (2.0 - F)
#: Semi-minor axis [m].
B: float = A * (1.0 - F)
#: Earth rotation rate [rad/s] (WGS-84).
OMEGA_IE: float = 7.292115e-5
#: Geocentric gravitational constant [m^3/s^2] (WGS-84).
GM: float = 3.986004418e14
#: Normal gravity at the equator [m/s^2] (WGS-84).
GAMMA_E: float = 9.7803253359
#: Somigliana constant k = (b gamma_p)/(a gamma_e) - 1.
K_SOMIGLIANA: float = 0.00193185265241
#: m = omega^2 a^2 b / GM.
M_RATIO: float = OMEGA_IE**2 * A**2 * B / GM


def principal_radii(lat_rad: ArrayLike, height_m: ArrayLike = 0.0) -> tuple[NDArray, NDArray]:
    """Meridian and transverse radii of curvature plus height.

    Parameters
    ----------
    lat_rad : array_like
        Geodetic latitude [rad].
    height_m : array_like
        Height above the ellipsoid [m].

    Returns
    -------
    rm_h, rn_h : ndarray
        ``M + h`` (north-south) and ``N + h`` (east-west) [m].
    """
    sin_lat = np.sin(lat_rad)
    w2 = 1.0 - E2 * sin_lat**2
    w = np.sqrt(w2)
    rn = A / w
    rm = rn * (1.0 - E2) / w2
    return rm + height_m, rn + height_m


def normal_gravity(lat_rad: ArrayLike, height_m: ArrayLike = 0.0) -> NDArray:
    """WGS-84 normal gravity magnitude with its height term [m/s^2].

    Somigliana's closed formula on the ellipsoid, and the second-order free-air
    expansion (NIMA TR8350.2 eq. 4-3) above it. Normal gravity includes the
    centrifugal acceleration of the rotating Earth, so a body at rest on the
    Earth measures the specific force ``-gravity_n`` with ``gravity_n = (0, 0, -g)``.
    """
    sin2 = np.sin(lat_rad) ** 2
    g0 = GAMMA_E * (1.0 + K_SOMIGLIANA * sin2) / np.sqrt(1.0 - E2 * sin2)
    h = np.asarray(height_m, dtype=float)
    return g0 * (1.0 - 2.0 / A * (1.0 + F + M_RATIO - 2.0 * F * sin2) * h + 3.0 * h**2 / A**2)


def gravity_n(lat_rad: ArrayLike, height_m: ArrayLike = 0.0) -> NDArray:
    """Normal gravity vector in ENU [m/s^2], shape (..., 3): ``(0, 0, -g)``."""
    g = np.asarray(normal_gravity(lat_rad, height_m))
    out = np.zeros(g.shape + (3,))
    out[..., 2] = -g
    return out


def earth_rate_n(lat_rad: ArrayLike) -> NDArray:
    """Earth rotation rate in ENU [rad/s], shape (..., 3): ``(0, W cos L, W sin L)``."""
    lat = np.asarray(lat_rad, dtype=float)
    out = np.zeros(lat.shape + (3,))
    out[..., 1] = OMEGA_IE * np.cos(lat)
    out[..., 2] = OMEGA_IE * np.sin(lat)
    return out


def transport_rate_n(lat_rad: ArrayLike, height_m: ArrayLike, vel_n: ArrayLike) -> NDArray:
    """Transport rate ``omega_en_n`` in ENU [rad/s], shape (..., 3).

    ``(-vN/(M+h), vE/(N+h), vE tan L/(N+h))`` for velocity ``vel_n`` = (vE, vN, vU) [m/s].
    """
    vel = np.asarray(vel_n, dtype=float)
    rm_h, rn_h = principal_radii(lat_rad, height_m)
    out = np.empty(np.broadcast_shapes(np.shape(rm_h) + (3,), vel.shape))
    out[..., 0] = -vel[..., 1] / rm_h
    out[..., 1] = vel[..., 0] / rn_h
    out[..., 2] = vel[..., 0] * np.tan(lat_rad) / rn_h
    return out


def position_error_m(lat_rad: ArrayLike, lon_rad: ArrayLike, height_m: ArrayLike,
                     lat_ref_rad: ArrayLike, lon_ref_rad: ArrayLike,
                     height_ref_m: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """Position error ``(estimate - reference)`` in metres, the contract's convention.

    Latitude error is ``dlat * (M + h)``, longitude error ``dlon * (N + h) cos(lat)``,
    with radii and height of the reference.

    Returns
    -------
    north_m, east_m, up_m : ndarray
    """
    rm_h, rn_h = principal_radii(lat_ref_rad, height_ref_m)
    dlon = np.asarray(lon_rad) - np.asarray(lon_ref_rad)
    dlon = (dlon + np.pi) % (2.0 * np.pi) - np.pi
    north = (np.asarray(lat_rad) - np.asarray(lat_ref_rad)) * rm_h
    east = dlon * rn_h * np.cos(lat_ref_rad)
    up = np.asarray(height_m) - np.asarray(height_ref_m)
    return north, east, up


def position_ecef(lat_rad: ArrayLike, lon_rad: ArrayLike, height_m: ArrayLike = 0.0) -> NDArray:
    """Earth-centred Earth-fixed position of a geodetic point on WGS-84 (N, 3) [m].

    ``x = (N + h) cos(lat) cos(lon)``, ``y = (N + h) cos(lat) sin(lon)``,
    ``z = (N (1 - e^2) + h) sin(lat)`` with N the transverse radius.
    """
    lat, lon, h = np.broadcast_arrays(np.asarray(lat_rad, float), np.asarray(lon_rad, float),
                                      np.asarray(height_m, float))
    _, rn_h = principal_radii(lat, 0.0)
    c = (rn_h + h) * np.cos(lat)
    return np.stack([c * np.cos(lon), c * np.sin(lon),
                     (rn_h * (1.0 - E2) + h) * np.sin(lat)], axis=-1)


def geodetic_from_ecef(pos_e: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """Geodetic latitude, longitude [rad] and height [m] of ECEF points (..., 3) [m].

    The inverse of :func:`position_ecef`: ``tan L = (z + e^2 N(L) sin L) / p`` with
    ``p = sqrt(x^2 + y^2)``, iterated from the geocentric latitude; near the surface each
    iteration gains a factor ``e^2 h / a`` and more, so six reach 1e-15 rad for heights
    below 100 km. The height is ``p cos L + (z + e^2 N sin L) sin L - N`` (stable at
    every latitude; 3e-9 m of rounding at 6400 km). Valid at the poles (``p = 0``: L = +-90 deg,
    longitude 0).
    """
    r = np.asarray(pos_e, dtype=float)
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    p = np.hypot(x, y)
    lat = np.arctan2(z, p * (1.0 - E2))
    for _ in range(6):
        sl = np.sin(lat)
        rn = A / np.sqrt(1.0 - E2 * sl * sl)
        lat = np.arctan2(z + E2 * rn * sl, p)
    sl, cl = np.sin(lat), np.cos(lat)
    rn = A / np.sqrt(1.0 - E2 * sl * sl)
    h = p * cl + (z + E2 * rn * sl) * sl - rn
    return lat, np.arctan2(y, x), h


def dcm_earth_n(lat_rad: ArrayLike, lon_rad: ArrayLike) -> NDArray:
    """Rotation matrices ENU -> ECEF (..., 3, 3): the columns are the E, N, U unit vectors
    in ECEF axes at the point."""
    lat, lon = np.broadcast_arrays(np.asarray(lat_rad, float), np.asarray(lon_rad, float))
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    z = np.zeros_like(lat)
    east = np.stack([-so, co, z], axis=-1)
    north = np.stack([-sl * co, -sl * so, cl], axis=-1)
    up = np.stack([cl * co, cl * so, sl], axis=-1)
    return np.stack([east, north, up], axis=-1)


def map_pose(lat0_rad: float, lon0_rad: float, h0_m: float, lat_rad: ArrayLike,
             lon_rad: ArrayLike, height_m: ArrayLike) -> tuple[NDArray, NDArray]:
    """Position and frame rotation of points in the ``map`` frame: local-level ENU fixed at
    the start point ``(lat0, lon0, h0)`` (REP-105), exact on the ellipsoid at any distance.

    Returns
    -------
    pos_map : (N, 3)
        ``C_n0^e' (r^e - r0^e)``: the point's ECEF offset in the start point's ENU axes [m].
    dcm_map_n : (N, 3, 3)
        Rotation from the local ENU frame at each point into ``map``; a body's attitude in
        ``map`` is ``dcm_map_n @ dcm_n_body`` (it differs from the ENU attitude by the
        meridian convergence of a distant point).
    """
    c0 = dcm_earth_n(lat0_rad, lon0_rad)
    r0 = position_ecef(lat0_rad, lon0_rad, h0_m)
    r = position_ecef(lat_rad, lon_rad, height_m).reshape(-1, 3)
    pos = (r - r0) @ c0
    dcm = np.swapaxes(c0, -1, -2) @ dcm_earth_n(np.ravel(lat_rad), np.ravel(lon_rad))
    return pos, dcm


def schuler_period_s(lat_rad: float = 0.0, height_m: float = 0.0) -> float:
    """Schuler period ``2 pi sqrt(R / g)`` with ``R = sqrt(M N)`` [s] (about 84.4 min)."""
    rm_h, rn_h = principal_radii(lat_rad, height_m)
    r = float(np.sqrt(rm_h * rn_h))
    return float(2.0 * np.pi * np.sqrt(r / normal_gravity(lat_rad, height_m)))


# ---------------------------------------------------------------------------
# Scalar forms for compiled sequential kernels (numba): the same formulas as
# principal_radii and normal_gravity above, on one latitude at a time.

from .jit import njit  # noqa: E402


@njit
def radii_of_sin_s(sin_lat: float, height_m: float) -> tuple[float, float]:
    """``(M + h, N + h)`` [m] from ``sin(lat)`` (kernels that carry the latitude as a
    direction, not an angle: the wander mechanization)."""
    w2 = 1.0 - E2 * sin_lat * sin_lat
    rn = A / np.sqrt(w2)
    rm = rn * (1.0 - E2) / w2
    return rm + height_m, rn + height_m


@njit
def gravity_parts_s(sin2: float) -> tuple[float, float]:
    """The latitude parts of :func:`gravity_of_sin2_s`: surface gravity ``g0`` [m/s^2] and
    the free-air coefficient ``c1`` [1/m], ``g = g0 (1 - c1 h + 3 h^2 / A^2)``."""
    g0 = GAMMA_E * (1.0 + K_SOMIGLIANA * sin2) / np.sqrt(1.0 - E2 * sin2)
    return g0, 2.0 / A * (1.0 + F + M_RATIO - 2.0 * F * sin2)


@njit
def gravity_at_height_s(g0: float, c1: float, height_m: float) -> float:
    """Normal gravity [m/s^2] at ``height_m`` from :func:`gravity_parts_s`."""
    h = height_m
    return g0 * (1.0 - c1 * h + 3.0 * h * h / A**2)


@njit
def gravity_of_sin2_s(sin2: float, height_m: float) -> float:
    """Normal gravity [m/s^2] from ``sin(lat)^2`` (the formula of :func:`normal_gravity`)."""
    g0, c1 = gravity_parts_s(sin2)
    return gravity_at_height_s(g0, c1, height_m)


@njit
def principal_radii_s(lat_rad: float, height_m: float) -> tuple[float, float]:
    """Scalar :func:`principal_radii`: ``(M + h, N + h)`` [m]."""
    return radii_of_sin_s(np.sin(lat_rad), height_m)


@njit
def normal_gravity_s(lat_rad: float, height_m: float) -> float:
    """Scalar :func:`normal_gravity` [m/s^2]."""
    return gravity_of_sin2_s(np.sin(lat_rad) ** 2, height_m)
