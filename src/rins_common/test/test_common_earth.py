"""ECEF positions and the map frame (earth.position_ecef, dcm_earth_n, map_pose) against
properties that do not use the code under test: the ellipsoid equation, its normal, the
radii of curvature."""
from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from rins_common import earth
from rins_common.units import DEG


def test_ecef_of_special_points():
    assert_allclose(earth.position_ecef(0.0, 0.0, 10.0), [earth.A + 10.0, 0.0, 0.0], atol=1e-9)
    assert_allclose(earth.position_ecef(0.0, 90 * DEG), [0.0, earth.A, 0.0], atol=1e-9)
    assert_allclose(earth.position_ecef(90 * DEG, 0.0, 5.0), [0.0, 0.0, earth.B + 5.0], atol=1e-9)


def test_points_lie_on_the_ellipsoid_and_up_is_its_normal():
    lat = np.array([-80.0, -36.0, 0.0, 36.0, 89.0]) * DEG
    lon = np.array([10.0, 127.0, -170.0, 200.0, 45.0]) * DEG
    r = earth.position_ecef(lat, lon, 0.0)
    assert_allclose((r[:, 0] ** 2 + r[:, 1] ** 2) / earth.A ** 2 + r[:, 2] ** 2 / earth.B ** 2,
                    1.0, atol=1e-15)
    normal = r / np.array([earth.A ** 2, earth.A ** 2, earth.B ** 2])
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    c = earth.dcm_earth_n(lat, lon)
    assert_allclose(c[..., 2], normal, atol=1e-15)
    assert_allclose(c @ np.swapaxes(c, -1, -2), np.broadcast_to(np.eye(3), c.shape), atol=1e-15)
    assert_allclose(np.linalg.det(c), 1.0, atol=1e-15)
    assert_allclose(c[..., 1, 0], np.cos(lon), atol=1e-15)   # east has no z and is horizontal


def test_map_pose_at_and_near_the_start_point():
    lat0, lon0, h0 = 36 * DEG, 127 * DEG, 12.0
    pos, dcm = earth.map_pose(lat0, lon0, h0, [lat0, lat0], [lon0, lon0], [h0, h0 + 100.0])
    assert_allclose(pos, [[0, 0, 0], [0, 0, 100.0]], atol=1e-8)
    assert_allclose(dcm, np.broadcast_to(np.eye(3), (2, 3, 3)), atol=1e-15)
    # small steps: north = (M + h) dlat, east = (N + h) cos(lat) dlon to second order
    d = 1e-6
    rm_h, rn_h = earth.principal_radii(lat0, h0)
    pos, _ = earth.map_pose(lat0, lon0, h0, [lat0 + d, lat0], [lon0, lon0 + d], [h0, h0])
    assert_allclose(pos[0, :2], [0.0, rm_h * d], atol=1e-4)
    assert_allclose(pos[1, :2], [rn_h * np.cos(lat0) * d, 0.0], atol=1e-4)


def test_map_axes_across_the_pole():
    """A point beyond the pole on the opposite meridian: its local east and north are the
    start point's west and south."""
    lat0 = 89.9 * DEG
    _, dcm = earth.map_pose(lat0, 0.0, 0.0, [lat0], [np.pi], [0.0])
    assert_allclose(dcm[0], np.diag([-1.0, -1.0, 1.0]), atol=4e-3)   # 0.2 deg of arc apart
    assert_allclose(dcm[0] @ dcm[0].T, np.eye(3), atol=1e-15)


def test_site_pose_in_map_and_earth_to_map():
    from rins_common.rotation import quat_from_axis_angle, quat_rotate
    from rins_common.site import Site
    site = Site(latitude_deg=36.0, longitude_deg=127.0, height_m=3.0)
    q = quat_from_axis_angle([0.0, 0.0, 1.0], np.array([0.0, 0.3, -2.0]))
    pos, rot = site.pose_in_map(site.lat_rad, site.lon_rad, site.height_m, q)
    assert pos.shape == (3, 3) and rot.shape == (3, 4)
    assert_allclose(pos, 0.0, atol=1e-8)
    assert_allclose(np.abs(np.sum(rot * q, axis=-1)), 1.0, atol=1e-15)   # same attitude
    r0, q_em = site.earth_to_map()
    assert_allclose(r0, earth.position_ecef(site.lat_rad, site.lon_rad, 3.0))
    # map's up axis in ECEF is the ellipsoid normal at the site
    assert_allclose(quat_rotate(q_em, [0.0, 0.0, 1.0]),
                    earth.dcm_earth_n(site.lat_rad, site.lon_rad)[:, 2], atol=1e-15)


def test_geodetic_from_ecef_inverts_position_ecef():
    """Round trip over random points from -10 km to 100 km and at both poles: latitude and
    longitude (times cos L) to 1e-15 rad, height to 1e-8 m (rounding at 6400 km)."""
    rng = np.random.default_rng(3)
    lat = rng.uniform(-np.pi / 2, np.pi / 2, 20000)
    lon = rng.uniform(-np.pi, np.pi, 20000)
    h = rng.uniform(-1e4, 1e5, 20000)
    lat[:2], lon[:2] = (np.pi / 2, -np.pi / 2), 0.0
    L, lam, H = earth.geodetic_from_ecef(earth.position_ecef(lat, lon, h))
    assert np.abs(L - lat).max() < 1e-15
    assert np.abs(np.angle(np.exp(1j * (lam - lon))) * np.cos(lat)).max() < 1e-15
    assert np.abs(H - h).max() < 1e-8
