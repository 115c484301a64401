"""Navigation errors and message fields (ROS-free)."""
from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from rins_common import earth
from rins_common.rotation import IDENTITY, quat_from_axis_angle
from rins_common.units import ARCSEC, DEG, NMI
from rins_ins.outputs import (
    COVARIANCE_TYPE_DIAGONAL_KNOWN,
    COVARIANCE_TYPE_UNKNOWN,
    NAVSAT_STATUS_FIX,
    NAVSAT_STATUS_NO_FIX,
    STATUS_GIMBAL_MISSING,
    STATUS_IMU_GAP,
    Counters,
    TruthSample,
    diagnostic_fields,
    fix_fields,
    imu_fields,
    nav_error_fields,
    nav_errors,
    odom_fields,
    omega_nv_v,
    status_text,
)

LAT, LON, H = 36.0 * DEG, 127.0 * DEG, 10.0
TRUTH = TruthSample(LAT, LON, H)


def test_position_errors_follow_the_contract():
    lat = np.array([LAT + 2 * ARCSEC, LAT])
    lon = np.array([LON, LON - 3 * ARCSEC])
    e = nav_errors(lat, lon, [H + 1.5, H], np.zeros((2, 3)), np.tile(IDENTITY, (2, 1)), TRUTH)
    rm_h, rn_h = earth.principal_radii(LAT, H)
    assert_allclose(e["lat_error_m"], [2 * ARCSEC * rm_h, 0.0], rtol=1e-9, atol=1e-9)
    assert_allclose(e["lon_error_m"], [0.0, -3 * ARCSEC * rn_h * np.cos(LAT)], rtol=1e-9,
                    atol=1e-9)
    assert_allclose(e["lat_error_arcsec"], [2.0, 0.0], atol=1e-9)
    assert_allclose(e["lon_error_arcsec"], [0.0, -3.0], atol=1e-9)
    assert_allclose(e["height_error_m"], [1.5, 0.0])
    assert_allclose(e["radial_error_nmi"] * NMI, e["radial_error_m"])
    assert_allclose(e["radial_error_m"], np.abs(e["lat_error_m"] + e["lon_error_m"]))


def test_longitude_error_wraps_at_the_antimeridian():
    t = TruthSample(0.0, np.pi - 1e-7, 0.0)
    e = nav_errors(np.array([0.0]), np.array([-np.pi + 1e-7]), [0.0], np.zeros((1, 3)),
                   IDENTITY[None], t)
    assert_allclose(e["lon_error_arcsec"], [2e-7 / ARCSEC], rtol=1e-6)


def test_attitude_errors_are_wrapped_rpy_differences():
    q = np.stack([quat_from_axis_angle([0, 0, 1.0], 179.0 * DEG),
                  quat_from_axis_angle([1.0, 0, 0], 0.01)])
    truth = TruthSample(LAT, LON, H, rot_n_vehicle=quat_from_axis_angle([0, 0, 1.0], -179.0 * DEG))
    e = nav_errors(np.full(2, LAT), np.full(2, LON), np.full(2, H), np.zeros((2, 3)), q, truth)
    assert_allclose(e["heading_error_rad"][0], -2.0 * DEG, rtol=1e-9)
    assert_allclose(e["roll_error_rad"][1], 0.01, rtol=1e-9)
    v = nav_errors([LAT], [LON], [H], [[0.1, -0.2, 0.3]], IDENTITY[None], TRUTH)
    assert_allclose(v["velocity_error_enu"], [[0.1, -0.2, 0.3]])


def test_fix_fields():
    f = fix_fields(1_500_000_001, LAT, LON, H)
    assert f["header"]["stamp"] == {"sec": 1, "nanosec": 500_000_001}
    assert f["header"]["frame_id"] == "base_link"
    assert_allclose([f["latitude"], f["longitude"], f["altitude"]], [36.0, 127.0, 10.0])
    assert f["position_covariance_type"] == COVARIANCE_TYPE_UNKNOWN
    assert f["status"]["status"] == NAVSAT_STATUS_FIX
    cov = np.diag([4.0, 9.0, 1.0])
    g = fix_fields(0, LAT, LON, H, cov, COVARIANCE_TYPE_DIAGONAL_KNOWN)
    assert g["position_covariance"] == [4.0, 0, 0, 0, 9.0, 0, 0, 0, 1.0]
    assert g["position_covariance_type"] == COVARIANCE_TYPE_DIAGONAL_KNOWN
    assert fix_fields(0, np.nan, LON, H)["status"]["status"] == NAVSAT_STATUS_NO_FIX
    assert_allclose(fix_fields(0, LAT, 200.0 * DEG, H)["longitude"], -160.0)


def test_odom_twist_is_in_the_child_frame():
    q = quat_from_axis_angle([0, 0, 1.0], 90.0 * DEG)      # vehicle heading north
    o = odom_fields(0, [1.0, 2.0, 3.0], [0.0, 1.0, 0.0], q, [0.0, 0.0, 0.0])
    assert o["child_frame_id"] == "base_link" and o["header"]["frame_id"] == "map"
    lin = o["twist"]["twist"]["linear"]
    assert_allclose([lin["x"], lin["y"], lin["z"]], [1.0, 0.0, 0.0], atol=1e-15)
    assert o["pose"]["pose"]["position"] == {"x": 1.0, "y": 2.0, "z": 3.0}


def test_vehicle_rate_relative_to_enu_removes_earth_rate():
    w = omega_nv_v(LAT, H, np.zeros(3), IDENTITY, earth.earth_rate_n(LAT))
    assert_allclose(w, 0.0, atol=1e-20)


def test_imu_and_error_fields():
    i = imu_fields(10, IDENTITY, [1, 2, 3], [4, 5, 6])
    assert i["angular_velocity"] == {"x": 1.0, "y": 2.0, "z": 3.0}
    assert i["orientation"]["w"] == 1.0 and i["header"]["frame_id"] == "base_link"
    c = Counters(imu_samples=5, gaps=1)
    e = nav_errors([LAT], [LON], [H], np.zeros((1, 3)), IDENTITY[None], TRUTH)
    m = nav_error_fields(10, {k: v[0] for k, v in e.items()}, STATUS_IMU_GAP, c)
    assert m["status"] == STATUS_IMU_GAP and m["imu_samples"] == 5 and m["gaps"] == 1
    assert m["velocity_error_enu"] == {"x": 0.0, "y": 0.0, "z": 0.0}
    d = diagnostic_fields(10, "ins", c, STATUS_GIMBAL_MISSING | STATUS_IMU_GAP)
    st = d["status"][0]
    assert st["level"] == 1 and "gimbal_missing" in st["message"]
    assert {"key": "gaps", "value": "1"} in st["values"]
    assert status_text(0) == "ok"
