"""The actual gravity field in the truth against the INS's normal gravity (issue 14).

A deflection of the vertical (xi, eta) makes the INS see the horizontal components
``(gamma eta, gamma xi)`` as an acceleration it cannot tell from a real one: an
accelerometer bias fixed in the navigation frame, which the rotation cannot modulate.
"""
from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from rins_common import earth
from rins_common.units import ARCSEC, UG
from rins_tools.batch import simulate
from rins_tools.scenario import load_scenario

XI, ETA = 5.0, -3.0


def _run(sets, duration):
    return simulate(load_scenario("ideal", ["ins.output_rate_hz=0.1", *sets], duration))


def test_deflection_equals_a_navigation_frame_accelerometer_bias():
    # yuan16 with the deflection against the gimbal held at attitude A (block = ENU) with
    # the equivalent accelerometer bias: the same errors to the floor of the two runs
    sc = load_scenario("ideal", [], "1h")
    gamma = earth.normal_gravity(sc.site.lat_rad, sc.site.height_m)
    b_ug = [float(gamma * ETA * ARCSEC / UG), float(gamma * XI * ARCSEC / UG), 0.0]
    defl = _run([f"site.gravity.deflection_xi_arcsec={XI}",
                 f"site.gravity.deflection_eta_arcsec={ETA}"], "3h")
    bias = _run(["turntable.sequence=none", f"imu.accel.bias_ug={b_ug}"], "3h")
    peak = np.max(defl.errors.radial_error_m)
    assert peak > 100.0
    # the floors (mm) and the rotation's own tiny coupling differ; 1e-4 of the peak
    for key in ("lat_error_m", "lon_error_m"):
        assert_allclose(getattr(defl.errors, key), getattr(bias.errors, key), rtol=0,
                        atol=1e-4 * peak, err_msg=key)


def test_deflection_gives_the_schuler_swing():
    # a constant north acceleration error gamma xi: dL R = R xi (1 - cos ws t), peak 2 R xi
    # at half a Schuler period (42 min). Over 2 h the Foucault turn of the Schuler plane
    # (W sinL t <= 0.11 rad at the peak) costs < 0.6 %: allow 2 %.
    r = _run([f"site.gravity.deflection_xi_arcsec={XI}"], "2h")
    sc = r.scenario
    rm, rn = earth.principal_radii(sc.site.lat_rad, sc.site.height_m)
    assert_allclose(np.max(np.abs(r.errors.lat_error_m)), 2 * rm * XI * ARCSEC, rtol=0.02)


def test_anomaly_does_not_reach_a_held_vertical_channel():
    r = _run(["site.gravity.anomaly_mgal=50"], "2h")
    assert np.max(r.errors.radial_error_m) < 1e-3
